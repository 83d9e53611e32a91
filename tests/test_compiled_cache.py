"""The compile cache's source hash covers every file the compiled expressions are built from."""

from __future__ import annotations

import ast
from pathlib import Path

from spring_opt.model import compiled

PACKAGE = Path(compiled.__file__).resolve().parent.parent
#: Modules that build the expressions compiled Functions hold (model.period: the period; optimise.case:
#: the objective Functions; optimise.nlp: the limit rows).
BUILDERS = ("model/period.py", "optimise/case.py", "optimise/nlp.py")
#: Modules the builders import that shape no expression: errors, and the task-set container (its
#: trajectories are inputs of the Functions, not part of them).
NOT_EXPRESSIONS = {"errors.py", "tasks/taskset.py", "tasks/trajectory_fit.py", "tasks/fourier_fit.py"}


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
