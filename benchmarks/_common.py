"""Helpers shared by the benchmark scripts (run as `python benchmarks/NAME.py`)."""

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
