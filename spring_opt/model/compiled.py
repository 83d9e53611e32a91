"""Exact-model Functions compiled to C once and kept in an on-disk cache: an optional speed-up.

CasADi's SX virtual machine evaluates one exact design point of 256 samples in about 55–75 µs. The
same Function, generated as C by CasADi and compiled with ``cc -O1``, takes about 14 µs (measured on
2026-12-15, benchmarks/bench_fast.py). The expressions are the same (model.py); only who runs them
changes.

* ``lookup(fn, identity)``: the compiled twin of ``fn`` if the cache holds it, else ``fn`` itself.
  Nothing is compiled here, so a cold ``spring-opt design`` never waits for a compiler.
* ``ensure_compiled([(fn, identity), ...])``: compile those not yet in the cache (a few seconds
  each, in parallel), e.g. at the start of a map, whose thousands of cells then all gain.

``identity`` is what the caller built ``fn`` from (the problem's values, topology, objective, ...).
The cache key hashes it with the source of the package's model modules, CasADi's version and the
compiler flags, so another problem or another model gets its own entry (hashing the Function's own
serialisation instead costs 0.1 s a Function, a tenth of a cold design). The folder is
``$SPRING_OPT_CACHE`` or ``~/.cache/spring_opt``; ``SPRING_OPT_COMPILE=0`` turns
the whole mechanism off (everything interpreted). Without a C compiler, or when a compile fails,
everything stays interpreted, silently: results are the same either way to round-off (tested).
"""

from __future__ import annotations

import functools
import hashlib
import os
import shutil
import subprocess
import tempfile
from pathlib import Path

import casadi as ca

#: Compiler flags: -O1 compiles the 256-sample objective in about 4 s for a 5× faster evaluation;
#: -O0 takes 1.8 s for only 1.6×, -O2 about twice as long as -O1 for little more.
FLAGS = ("-O1", "-fPIC", "-shared")


def enabled() -> bool:
    return os.environ.get("SPRING_OPT_COMPILE", "1") != "0" and _compiler() is not None


@functools.lru_cache(maxsize=1)
def _compiler() -> str | None:
    return shutil.which(os.environ.get("CC", "cc")) or shutil.which("gcc")


def cache_dir() -> Path:
    return Path(os.environ.get("SPRING_OPT_CACHE") or Path.home() / ".cache" / "spring_opt")


#: The package's files the compiled expressions are built from, by path below ``spring_opt/``: every
#: module of model/ and the optimiser's modules that add expressions (the objective and limit rows).
#: tests/test_compiled_cache.py fails when a module these import is missing here.
MODEL_SOURCES = ("model/*.py", "optimise/case.py", "optimise/nlp.py", "optimise/objectives.py")


def model_source_files() -> list[Path]:
    """The files of MODEL_SOURCES, sorted (the hash's order)."""
    package = Path(__file__).resolve().parent.parent
    return sorted({f for pattern in MODEL_SOURCES for f in package.glob(pattern)})


@functools.lru_cache(maxsize=1)
def _source_hash() -> str:
    package = Path(__file__).resolve().parent.parent
    digest = hashlib.sha256(ca.__version__.encode() + " ".join(FLAGS).encode())
    for path in model_source_files():
        digest.update(path.relative_to(package).as_posix().encode() + b"\0" + path.read_bytes())
    return digest.hexdigest()


def _key(identity: str) -> str:
    return "so_" + hashlib.sha256((_source_hash() + identity).encode()).hexdigest()[:24]


def _library(identity: str) -> Path:
    return cache_dir() / f"{_key(identity)}.so"


def lookup(fn: ca.Function, identity: str) -> ca.Function:
    """``fn`` compiled, if its library is in the cache; else ``fn``."""
    if not enabled():
        return fn
    path = _library(identity)
    if not path.exists():
        return fn
    try:
        return ca.external(_key(identity), str(path))
    except RuntimeError:  # a library of another platform or a truncated file: interpret instead
        return fn


def ensure_compiled(functions) -> int:
    """Compile the (Function, identity) pairs whose library is not in the cache yet, all compilers at
    once; returns how many were compiled. A failing compile leaves that Function interpreted."""
    if not enabled():
        return 0
    todo = {_key(identity): fn for fn, identity in functions if not _library(identity).exists()}
    if not todo:
        return 0
    cache_dir().mkdir(parents=True, exist_ok=True)
    with tempfile.TemporaryDirectory(dir=cache_dir()) as tmp:
        jobs = []
        for key, fn in todo.items():
            named = ca.Function(key, fn.sx_in(), fn.call(fn.sx_in()))  # the library's symbol name
            generator = ca.CodeGenerator(f"{key}.c", {"with_header": False})
            generator.add(named)
            generator.generate(tmp + os.sep)
            source = Path(tmp) / f"{key}.c"
            target = Path(tmp) / f"{key}.so"
            jobs.append((subprocess.Popen([_compiler(), *FLAGS, str(source), "-o", str(target), "-lm"],
                                          stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL), target, key))
        done = 0
        for process, target, key in jobs:
            if process.wait() == 0 and target.exists():
                os.replace(target, cache_dir() / f"{key}.so")  # atomic: a reader sees all or nothing
                done += 1
    return done
