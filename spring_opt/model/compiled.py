"""Exact-model Functions compiled to C once and kept in an on-disk cache: an optional speed-up.

CasADi's virtual machines evaluate one exact design point of 256 samples in about 55–180 µs; the
same Function generated as C by CasADi and compiled runs several times faster (docs/map.md). The
expressions are the same (model/period.py); only who runs them changes. The Functions compiled are the
kernel form (model/period.py): a loop over one per-sample kernel, with the problem's values an input,
so one library per (model version, topology, objective, samples) serves every problem.

* ``lookup(fn, identity)``: the compiled twin of ``fn`` if the cache holds it, else ``fn`` itself.
  Nothing is compiled here, so a cold ``spring-opt design`` never waits for a compiler.
* ``ensure_compiled([(fn, identity), ...])``: compile those not yet in the cache (a few seconds
  each, in parallel), e.g. at the start of a map, whose thousands of cells then all gain.

``identity`` is what the caller built ``fn`` from (structural choices only: topology, objective, ...).
The cache key hashes it with the source of the package's model modules, CasADi's version and the
compiler flags, so another problem or another model gets its own entry (hashing the Function's own
serialisation instead costs 0.1 s a Function, a tenth of a cold design). The folder is
``$SPRING_OPT_CACHE`` or ``~/.cache/spring_opt``; ``SPRING_OPT_COMPILE=0`` turns
the whole mechanism off (everything interpreted). Without a C compiler, or when a compile fails,
everything stays interpreted, silently: results are the same either way to round-off (tested).

The cache can never take the program down (issue 24): a library is loaded only when its size and
checksum (``<key>.sum``, written when it was compiled) match and a child process has loaded it once on
this machine (``<key>.ok``); a bad one is renamed to ``.bad`` with one warning. A cache folder that
cannot be written means interpreted, with one warning. The compiler is killed after
``COMPILE_TIMEOUT_S`` and with the process that started it, and a build folder a killed compile left
behind is removed by the next compile.
"""

from __future__ import annotations

import ctypes
import functools
import hashlib
import os
import shutil
import signal
import subprocess
import sys
import tempfile
import time
import warnings
from pathlib import Path

import casadi as ca

#: Compiler flags. The kernel-form Functions (model/period.py) are 30-55 KB of C: -O3 compiles one in
#: 0.4-0.8 s of CPU and runs it 1.5-2× faster than -O1 (its vector steps are vectorised); measured
#: 2026-12-20, docs/map.md. (The unrolled form's 0.6-1.2 MB of C took 4 s at -O1 on a quiet core.)
FLAGS = ("-O3", "-fPIC", "-shared")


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


#: A compile that takes longer than this [s] is killed and its Function stays interpreted (a
#: 256-sample objective takes 4 s on a quiet core, 20-45 s on a loaded one).
COMPILE_TIMEOUT_S = 300.0
#: A build folder (``BUILD_PREFIX``) older than this [s] belongs to no running compile: one killed with
#: its process leaves it behind, and the next compile removes it.
STALE_BUILD_S = 2 * COMPILE_TIMEOUT_S
BUILD_PREFIX = "build_"
#: How long the child process that test-loads a library the first time may take [s].
TEST_LOAD_TIMEOUT_S = 60.0

_warned: set = set()


def _warn(text: str) -> None:
    """One warning line per distinct text and process (stderr; never stdout)."""
    if text not in _warned:
        _warned.add(text)
        warnings.warn(text, CacheWarning, stacklevel=3)


class CacheWarning(UserWarning):
    """The compile cache could not be used: the run goes on interpreted, with the same results."""


def _checksum(path: Path) -> str:
    """Size and SHA-256 of a file, as written beside each library (``.sum``)."""
    data = path.read_bytes()
    return f"{len(data)} {hashlib.sha256(data).hexdigest()}"


def _quarantine(path: Path, why: str) -> None:
    """Rename a bad library away (``.bad``), with one warning; the run goes on interpreted."""
    try:
        os.replace(path, path.with_name(path.name + ".bad"))
    except OSError:
        pass
    _warn(f"compile cache: {path} {why}; renamed to {path.name}.bad, running interpreted")


def _trusted(path: Path, key: str) -> bool:
    """Whether the library at ``path`` may be loaded into this process: its size and checksum are the
    ones written when it was compiled, and a child process has loaded it once on this machine (a
    truncated or foreign library can crash the process that loads it, e.g. with a bus error)."""
    stamp, tested = path.with_suffix(".sum"), path.with_suffix(".ok")
    try:
        checksum = stamp.read_text(encoding="ascii").strip()
        if checksum != _checksum(path):
            _quarantine(path, "does not match its checksum")
            return False
    except FileNotFoundError:
        _quarantine(path, "has no checksum")
        return False
    except (OSError, UnicodeDecodeError):
        return False
    try:
        if tested.read_text(encoding="ascii").strip() == checksum:  # this very library loaded before
            return True
    except (OSError, UnicodeDecodeError):
        pass
    code = f"import casadi; casadi.external({key!r}, {str(path)!r})"
    try:
        ok = subprocess.run([sys.executable, "-c", code], stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL,
                            timeout=TEST_LOAD_TIMEOUT_S).returncode == 0
    except (OSError, subprocess.TimeoutExpired):
        ok = False
    if not ok:
        _quarantine(path, "cannot be loaded")
        return False
    try:
        tested.write_text(checksum, encoding="ascii")
    except OSError:
        pass
    return True


def cached(identity: str) -> bool:
    """Whether the cache holds a library for ``identity`` (not yet checked: ``lookup`` checks it), so
    that a caller builds the Function to look up only where one may be found."""
    if not enabled():
        return False
    try:
        return _library(identity).is_file()
    except OSError:
        return False


def lookup(fn: ca.Function, identity: str) -> ca.Function:
    """``fn`` compiled, if its library is in the cache and trusted (``_trusted``); else ``fn``."""
    if not enabled():
        return fn
    try:
        path = _library(identity)
        if not path.is_file() or not _trusted(path, _key(identity)):
            return fn
        return ca.external(_key(identity), str(path))
    except (OSError, RuntimeError):  # an unreadable cache or a library CasADi refuses: interpret instead
        return fn


def _usable_cache() -> Path | None:
    """The cache folder, made if needed and writable; None (with one warning) where it cannot be."""
    folder = cache_dir()
    try:
        folder.mkdir(parents=True, exist_ok=True)
        with tempfile.TemporaryFile(dir=folder):
            pass
    except OSError as exc:
        _warn(f"compile cache: {folder} is not a writable folder ({exc.strerror or exc}); running interpreted")
        return None
    return folder


def _remove_stale_builds(folder: Path) -> None:
    """Build folders left by a compile that was killed (older than STALE_BUILD_S)."""
    now = time.time()
    for build in folder.glob(f"{BUILD_PREFIX}*"):
        try:
            if build.is_dir() and now - build.stat().st_mtime > STALE_BUILD_S:
                shutil.rmtree(build, ignore_errors=True)
        except OSError:
            pass


def _die_with_parent() -> None:
    """In the compiler's process before exec: killed when the process that started it dies (Linux)."""
    try:
        ctypes.CDLL(None, use_errno=True).prctl(1, signal.SIGKILL)  # PR_SET_PDEATHSIG
    except (OSError, AttributeError):
        pass


#: CasADi's code generator options: no header, no comments (they print every constant matrix again).
CODEGEN_OPTIONS = {"with_header": False, "verbose": False}


def _named(fn: ca.Function, key: str) -> ca.Function:
    """``fn`` under the library's symbol name ``key``: an SX Function inlined into one, an MX Function
    (the kernel form: a map over one per-sample kernel, model/period.py) called from one, so that its
    map stays a loop in the C instead of being unrolled."""
    inputs = fn.mx_in() if fn.is_a("MXFunction") else fn.sx_in()
    return ca.Function(key, inputs, fn.call(inputs))


def generated_source(fn: ca.Function, key: str = "so_source") -> str:
    """The C that ``ensure_compiled`` compiles for ``fn`` (deterministic: its size is tested)."""
    with tempfile.TemporaryDirectory() as tmp:
        generator = ca.CodeGenerator(f"{key}.c", CODEGEN_OPTIONS)
        generator.add(_named(fn, key))
        generator.generate(tmp + os.sep)
        return (Path(tmp) / f"{key}.c").read_text(encoding="ascii")


def ensure_compiled(functions) -> int:
    """Compile the (Function, identity) pairs whose library is not in the cache yet, all compilers at
    once, each killed after COMPILE_TIMEOUT_S and with this process; returns how many were compiled. A
    failing compile, or a cache folder that cannot be written, leaves the Functions interpreted."""
    if not enabled():
        return 0
    todo = {_key(identity): fn for fn, identity in functions if not _library(identity).is_file()}
    if not todo:
        return 0
    folder = _usable_cache()
    if folder is None:
        return 0
    _remove_stale_builds(folder)
    done = 0
    with tempfile.TemporaryDirectory(dir=folder, prefix=BUILD_PREFIX) as tmp:
        jobs = []
        for key, fn in todo.items():
            named = _named(fn, key)
            generator = ca.CodeGenerator(f"{key}.c", CODEGEN_OPTIONS)
            generator.add(named)
            generator.generate(tmp + os.sep)
            source = Path(tmp) / f"{key}.c"
            target = Path(tmp) / f"{key}.so"
            try:
                process = subprocess.Popen([_compiler(), *FLAGS, str(source), "-o", str(target), "-lm"],
                                           stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL,
                                           preexec_fn=_die_with_parent if sys.platform == "linux" else None)
            except OSError:
                continue
            jobs.append((process, target, key))
        deadline = time.monotonic() + COMPILE_TIMEOUT_S
        for process, target, key in jobs:
            try:
                status = process.wait(timeout=max(0.0, deadline - time.monotonic()))
            except subprocess.TimeoutExpired:
                process.kill()
                process.wait()
                _warn(f"compile cache: the compiler took over {COMPILE_TIMEOUT_S:g} s and was stopped; "
                      f"running interpreted")
                continue
            if status == 0 and target.is_file():
                library = folder / f"{key}.so"
                try:
                    # the checksum first: a reader that sees the library also finds its checksum
                    library.with_suffix(".sum").write_text(_checksum(target), encoding="ascii")
                    os.replace(target, library)  # atomic: a reader sees all or nothing
                    done += 1
                except OSError as exc:
                    _warn(f"compile cache: cannot write {library} ({exc.strerror}); running interpreted")
    return done
