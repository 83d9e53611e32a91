"""The JSON report of a reproduction (reproduction.json): every row of the verdict table with the
other reading's cells beside it, the threshold-assumption study's thresholds, and the timings. The
tests compare a fresh run with the committed one through it.
"""

from __future__ import annotations

import json
import math
from dataclasses import asdict
from pathlib import Path

from ..maps.threshold import Comparison
from .data import READINGS, TABLE_READING
from .reproduction import Reproduction
from .rows import Row

#: The cells of the other reading's row the report keeps (the rest is the table's row).
OTHER_CELLS = ("project", "value", "difference", "verdict", "reason")


def _clean(v):
    return None if isinstance(v, float) and not math.isfinite(v) else v


def _row(row: Row, keys=None) -> dict:
    return {k: _clean(v) for k, v in asdict(row).items() if k != "other" and (keys is None or k in keys)}


def to_json(rep: Reproduction) -> dict:
    rows = [{**_row(row), "other": _row(row.other, OTHER_CELLS) if row.other else None} for row in rep.rows]
    sens = [{"key": row["key"], **{k: c.threshold_deg for k, c in row.items() if isinstance(c, Comparison)}}
            for row in rep.results["sensitivity"]["rows"]]
    return {"mode": "quick" if rep.settings.quick else "full",
            "model": {"sea_reversal": TABLE_READING, "other": READINGS[1]}, "rows": rows, "sensitivity": sens,
            "timings_s": {k: round(v, 1) for k, v in rep.timings.items()}}


def write_json(rep: Reproduction, path) -> None:
    Path(path).write_text(json.dumps(to_json(rep), indent=1, allow_nan=False) + "\n", encoding="utf-8")
