"""Helpers shared by the benchmark scripts (run as `python benchmarks/NAME.py`)."""

import importlib.util
import shutil
import sys
from pathlib import Path


def console_script() -> str:
    """The installed `spring-opt` beside this Python, or on PATH."""
    beside = Path(sys.executable).parent / "spring-opt"
    found = str(beside) if beside.exists() else shutil.which("spring-opt")
    if not found:
        sys.exit("spring-opt console script not found; pip install . first")
    return found


def load_module(name: str, path: Path):
    """A module from a file of this repository (tests/ and benchmarks/ are not packages)."""
    spec = importlib.util.spec_from_file_location(name, path)
    module = importlib.util.module_from_spec(spec)
    sys.modules[name] = module
    spec.loader.exec_module(module)
    return module
