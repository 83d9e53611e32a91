"""README.md's Python API section runs as written, so that it cannot drift from the API (issue 21).

The ```python blocks run in order in one namespace (the later ones use the first one's ``task`` and
``study``). In the default suite the blocks of whole studies (a gait with limits, a task set, a map,
the threshold, off-design, catalogue selection: about 70 s) only bind their calls to the real
signatures; the slow test runs every block in full.
"""

from __future__ import annotations

import inspect
import re
from pathlib import Path
from unittest import mock

import pytest

import spring_opt

README = Path(__file__).resolve().parents[1] / "README.md"
#: Entry points the fast test binds instead of running (seconds to tens of seconds each).
SLOW_CALLS = ("design", "design_task_set", "topology_map", "pea_sea_threshold", "off_design", "select")


def readme_blocks() -> list[str]:
    text = README.read_text(encoding="utf-8")
    api = text.split("## Python API", 1)[1].split("\n## ", 1)[0]
    return re.findall(r"```python\n(.*?)```", api, re.S)


class BindOnly:
    """spring_opt with SLOW_CALLS replaced by a check that the call binds to the function's signature
    (a TypeError for a positional argument too many or a keyword it does not take)."""

    def __getattr__(self, name):
        real = getattr(spring_opt, name)
        if name not in SLOW_CALLS:
            return real

        def bound(*args, **kwargs):
            inspect.signature(real).bind(*args, **kwargs)
            return mock.MagicMock(name=name)

        return bound


def run_blocks(blocks, namespace: dict, bind_only: bool) -> None:
    for i, block in enumerate(blocks):
        if bind_only and "import spring_opt as so" not in block:  # a block on the first one's names
            namespace["so"] = BindOnly()
        exec(compile(block, f"README.md python block {i + 1}", "exec"), namespace)


def test_readme_has_its_python_blocks():
    # four blocks today: an extraction that finds none would let the tests below pass on nothing
    assert len(readme_blocks()) >= 4


def test_readme_python_calls_bind(tmp_path, monkeypatch):
    """Every call in the README's Python API section takes the arguments it is given (the whole
    studies bound to their signatures, the rest run); exact, no tolerance: a call binds or it raises."""
    monkeypatch.chdir(tmp_path)
    namespace = {}
    run_blocks(readme_blocks(), namespace, bind_only=True)
    assert namespace["result"].metrics["energy_elec_J"] > 0  # the last block ran for real


@pytest.mark.slow
def test_readme_python_blocks_run(tmp_path, monkeypatch):
    """The README's Python API section as a user runs it (a 3 × 3 map in tmp_path/out); the threshold
    it quotes (≈ 0.517 rad, 29.6°) to the 3 digits printed."""
    monkeypatch.chdir(tmp_path)
    namespace = {}
    run_blocks(readme_blocks(), namespace, bind_only=False)
    assert (tmp_path / "out" / "map.csv").exists()
    threshold = namespace["so"].pea_sea_threshold(6.0).optimal.threshold_rad
    assert threshold == pytest.approx(0.517, abs=5e-4)  # the README's 3 digits (0.5172 measured)
