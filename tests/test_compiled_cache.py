"""The compile cache's source hash covers every file the compiled expressions are built from."""

from __future__ import annotations

import ast
import os
import subprocess
import sys
import time
import warnings
from pathlib import Path

import casadi as ca
import pytest

from spring_opt.model import compiled

PACKAGE = Path(compiled.__file__).resolve().parent.parent
#: Modules that build the expressions compiled Functions hold (model.period: the period; optimise.case:
#: the objective Functions; optimise.nlp: the limit rows).
BUILDERS = ("model/period.py", "optimise/case.py", "optimise/nlp.py")
#: Modules the builders import that shape no expression: errors, and the task-set container (its
#: trajectories are inputs of the Functions, not part of them).
NOT_EXPRESSIONS = {"errors.py", "validate.py", "tasks/taskset.py", "tasks/trajectory_fit.py", "tasks/fourier_fit.py"}


def _imports(path: Path) -> set[Path]:
    """The package's modules ``path`` imports (relative imports, at any depth of the file)."""
    out = set()
    for node in ast.walk(ast.parse(path.read_text(encoding="utf-8"))):
        if not (isinstance(node, ast.ImportFrom) and node.level > 0):
            continue
        base = path.parents[node.level - 1]
        target = base.joinpath(*node.module.split(".")) if node.module else base
        if target.with_suffix(".py").is_file():  # from .module import name
            out.add(target.with_suffix(".py"))
        else:  # from . import module / from ..package import module
            out |= {target / f"{a.name}.py" for a in node.names if (target / f"{a.name}.py").is_file()}
    return out


def _closure(starts) -> set[Path]:
    seen, todo = set(), [PACKAGE / s for s in starts]
    while todo:
        path = todo.pop()
        if path in seen:
            continue
        seen.add(path)
        todo += sorted(_imports(path) - seen)
    return seen


def test_every_module_the_expressions_come_from_is_hashed():
    """A change to any module the compiled Functions are built from must change the cache key, or a
    stale library would be loaded for a changed model. Fails when a builder imports a module that
    compiled.MODEL_SOURCES leaves out."""
    hashed = {p.relative_to(PACKAGE).as_posix() for p in compiled.model_source_files()}
    needed = {p.relative_to(PACKAGE).as_posix() for p in _closure(BUILDERS)} - NOT_EXPRESSIONS
    assert needed <= hashed, f"not in compiled.MODEL_SOURCES: {sorted(needed - hashed)}"
    assert {"model/actuators.py", "model/drive.py", "model/metrics.py", "model/variables.py",
            "optimise/objectives.py"} <= needed  # the closure walk itself finds the physics


def test_source_hash_changes_with_a_model_file(tmp_path, monkeypatch):
    """The hash is over the files' paths and contents: a copy of the package with one model file
    changed hashes differently."""
    import shutil

    copy = tmp_path / "spring_opt"
    shutil.copytree(PACKAGE, copy, ignore=shutil.ignore_patterns("__pycache__"))
    monkeypatch.setattr(compiled, "__file__", str(copy / "model" / "compiled.py"))
    compiled._source_hash.cache_clear()
    before = compiled._source_hash()
    (copy / "model" / "drive.py").write_text((copy / "model" / "drive.py").read_text() + "\n# changed\n")
    compiled._source_hash.cache_clear()
    after = compiled._source_hash()
    compiled._source_hash.cache_clear()
    assert before != after


@pytest.mark.skipif(not compiled.NATIVE, reason="-march=native only on x86-64")
def test_the_key_names_the_processor_a_native_library_is_for(monkeypatch):
    """A library compiled with -march=native may not run on another processor: another model or
    feature set gives another key, this machine's the same one again."""
    compiled._source_hash.cache_clear()
    here = compiled._key("objective")
    assert "flags" in compiled._processor() or compiled._processor().strip()
    monkeypatch.setattr(compiled, "_processor", lambda: "vendor_id : other\nflags : sse2")
    compiled._source_hash.cache_clear()
    elsewhere = compiled._key("objective")
    monkeypatch.undo()
    compiled._source_hash.cache_clear()
    assert elsewhere != here and compiled._key("objective") == here


# --- a cache that can never take the program down (issue 24, A) --------------------------------------


def _square():
    x = ca.SX.sym("x")
    return ca.Function("square", [x], [x ** 2 + 1])


def _compiled(identity: str):
    fn = _square()
    assert compiled.ensure_compiled([(fn, identity)]) == 1
    return fn, compiled._library(identity)


def test_a_compiled_library_is_checked_then_used(compile_cache):
    """A fresh library has its checksum beside it, is test-loaded in a child once (``.ok``), and then
    gives the interpreted values exactly (the same operations, no -ffast-math)."""
    fn, path = _compiled("check-then-use")
    assert path.with_suffix(".sum").read_text().split()[0] == str(path.stat().st_size)
    fast = compiled.lookup(fn, "check-then-use")
    assert fast is not fn and path.with_suffix(".ok").is_file()
    assert float(fast(3.0)) == float(fn(3.0)) == 10.0


def test_a_truncated_library_is_renamed_away_not_loaded(compile_cache):
    """Issue 24 A1: a library cut to 1000 bytes used to crash the process that loaded it (bus error).
    Now its checksum fails: it is renamed to .bad with one warning, never loaded, and the run goes on
    interpreted."""
    fn, path = _compiled("truncated")
    with open(path, "r+b") as f:
        f.truncate(1000)
    with pytest.warns(compiled.CacheWarning, match="does not match its checksum"):
        assert compiled.lookup(fn, "truncated") is fn
    assert not path.exists() and path.with_name(path.name + ".bad").exists()


def test_a_library_that_cannot_load_is_caught_in_a_child(compile_cache):
    """A broken library whose checksum was rewritten to match (so only loading it shows it): the child
    process's test load fails, the library is renamed away, and this process never loads it."""
    fn, path = _compiled("broken")
    path.write_bytes(b"\x7fELF" + b"\0" * 996)
    path.with_suffix(".sum").write_text(compiled._checksum(path))
    with pytest.warns(compiled.CacheWarning, match="cannot be loaded"):
        assert compiled.lookup(fn, "broken") is fn
    assert not path.exists()


def test_a_fresh_process_survives_a_truncated_cache(compile_cache):
    """A1 end to end in a fresh process (before: killed by a bus error): exit 0, the interpreted value."""
    fn, path = _compiled("unused")
    with open(path, "r+b") as f:
        f.truncate(1000)
    code = ("import spring_opt.model.compiled as c, casadi as ca; x = ca.SX.sym('x');"
            "f = ca.Function('square', [x], [x ** 2 + 1]); print(float(c.lookup(f, 'unused')(3.0)))")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=120,
                         env={**os.environ, "SPRING_OPT_CACHE": str(compile_cache)})
    assert out.returncode == 0 and out.stdout.strip() == "10.0"
    assert "does not match its checksum" in out.stderr


@pytest.mark.parametrize("kind", ["file", "read-only"])
def test_an_unusable_cache_folder_means_interpreted(tmp_path, monkeypatch, kind):
    """Issue 24 A2: SPRING_OPT_CACHE naming a file or a read-only folder: one warning, nothing compiled,
    the Function interpreted (it used to raise FileExistsError / PermissionError)."""
    monkeypatch.setattr(compiled, "_warned", set())
    if not compiled.enabled():
        pytest.skip("no C compiler")
    target = tmp_path / "cache"
    if kind == "file":
        target.write_text("not a folder")
    else:
        target.mkdir()
        target.chmod(0o500)
        if os.access(target, os.W_OK):  # root may write anyway: nothing to test then
            pytest.skip("this user writes read-only folders")
    monkeypatch.setenv("SPRING_OPT_CACHE", str(target))
    fn = _square()
    with pytest.warns(compiled.CacheWarning, match="not a writable folder"):
        assert compiled.ensure_compiled([(fn, "unusable")]) == 0
    assert compiled.lookup(fn, "unusable") is fn


def test_a_hanging_compiler_is_stopped_and_its_build_folder_removed(compile_cache, tmp_path, monkeypatch):
    """Issue 24 A3: a compiler that never returns is killed after COMPILE_TIMEOUT_S, with one warning;
    nothing is cached, no build folder is left, and a stale one from a killed run is removed."""
    hang = tmp_path / "cc-hangs"
    hang.write_text("#!/bin/sh\nsleep 60\n")
    hang.chmod(0o755)
    monkeypatch.setenv("CC", str(hang))
    monkeypatch.setattr(compiled, "_compiler", lambda: str(hang))
    monkeypatch.setattr(compiled, "COMPILE_TIMEOUT_S", 1.0)
    compile_cache.mkdir(parents=True)
    stale = compile_cache / f"{compiled.BUILD_PREFIX}left_by_a_kill"
    stale.mkdir()
    os.utime(stale, (0, 0))  # older than STALE_BUILD_S
    t0 = time.monotonic()
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        assert compiled.ensure_compiled([(_square(), "hangs")]) == 0
    assert time.monotonic() - t0 < 30  # the 60 s sleep was cut at about 1 s (margin for a loaded machine)
    assert any("was stopped" in str(w.message) for w in caught)
    assert not list(compile_cache.glob(f"{compiled.BUILD_PREFIX}*"))  # neither the stale one nor this run's
    assert not list(compile_cache.glob("*.so"))
