"""The folders of spring_opt/ are the steps of the pipeline: each imports only the steps before it
(docs/architecture.md), so the model never depends on a solver and nothing but the CLI on click."""

from __future__ import annotations

import ast
from pathlib import Path

PACKAGE = Path(__file__).resolve().parent.parent / "spring_opt"
#: folder -> the package's top-level names it may import (besides itself).
ALLOWED = {
    "model": {"errors", "validate"},
    "tasks": {"errors", "model", "validate"},
    "closed_loop": {"errors", "model", "validate"},
    "optimise": {"errors", "model", "tasks", "validate"},
    "maps": {"errors", "executors", "model", "optimise", "plots", "tasks", "validate"},
    "selection": {"errors", "executors", "model", "optimise", "validate"},
    "robot": {"errors", "model", "tasks", "optimise", "validate"},
}


def _package_imports(path: Path, root: Path = PACKAGE) -> set[str]:
    """The top-level names of the package at ``root`` that ``path`` imports (relative imports at any
    depth, and absolute ``spring_opt.`` ones)."""
    folder = path.parent.relative_to(root).parts
    out = set()
    for node in ast.walk(ast.parse(path.read_text(encoding="utf-8"))):
        if isinstance(node, ast.ImportFrom) and node.level > 0:
            base = list(folder[:len(folder) - (node.level - 1)])
            parts = base + (node.module.split(".") if node.module else [])
            names = parts[:1] if parts else [alias.name for alias in node.names]
            out.update(names)
        elif isinstance(node, ast.Import | ast.ImportFrom):
            module = node.module if isinstance(node, ast.ImportFrom) else None
            for name in ([module] if module else [a.name for a in node.names]):
                if name.startswith("spring_opt."):
                    out.add(name.split(".")[1])
    return out


def test_each_folder_imports_only_the_steps_before_it():
    """Fails on an import against the pipeline's direction (e.g. model/ importing optimise/)."""
    wrong = []
    for folder, allowed in ALLOWED.items():
        for path in sorted((PACKAGE / folder).glob("*.py")):
            for name in _package_imports(path) - allowed - {folder}:
                wrong.append(f"{path.relative_to(PACKAGE)} imports {name}")
    assert not wrong, wrong


def test_only_the_cli_imports_click():
    users = {p.relative_to(PACKAGE).parts[0] for p in PACKAGE.rglob("*.py")
             if any(isinstance(n, ast.Import) and any(a.name == "click" for a in n.names)
                    or isinstance(n, ast.ImportFrom) and n.module == "click"
                    for n in ast.walk(ast.parse(p.read_text(encoding="utf-8"))))}
    assert users == {"cli"}


def test_the_check_sees_a_wrong_import(tmp_path):
    """The walk itself: a model module importing the optimiser is found."""
    (tmp_path / "model").mkdir()
    bad = tmp_path / "model" / "bad.py"
    bad.write_text("from ..optimise.design import design\nfrom . import metrics\n")
    assert _package_imports(bad, tmp_path) == {"optimise", "model"}
