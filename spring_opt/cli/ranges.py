"""Ranges on the command line: ``START:STOP:STEP`` (or one number) and ``LO:HI`` intervals.

``START:STOP:STEP`` gives START, START + STEP, … up to STOP, STOP included when it lies on the step
(within a millionth of a step, so ``0:1:0.1`` ends at 1). Values are rounded to 12 significant digits
so that ``0:1:0.1`` gives 0.3, not 0.30000000000000004, in files and messages.
"""

from __future__ import annotations

import math

import numpy as np

from ..errors import SpringOptError

#: STOP counts as on the step when it is within this fraction of a step of it.
STOP_TOLERANCE = 1e-6
#: More values than this in one range is almost certainly a typo (e.g. a step in the wrong unit).
MAX_VALUES = 100_000


def _number(text: str, option: str, whole: str, what: str) -> float:
    try:
        value = float(text)
    except ValueError:
        raise SpringOptError(f"{option} {whole}: {what} '{text}' is not a number") from None
    if not math.isfinite(value):
        raise SpringOptError(f"{option} {whole}: {what} must be finite, got '{text}'")
    return value


def _tidy(value: float) -> float:
    return float(f"{value:.12g}") + 0.0  # + 0.0: no negative zero


def parse_range(text: str, option: str = "RANGE") -> np.ndarray:
    """``START:STOP:STEP`` or a single number -> the values, ascending (``option`` names the flag in
    messages). An empty or reversed range and a zero or negative step are errors."""
    whole = f"'{text}'"
    text = text.strip()
    if not text:
        raise SpringOptError(f"{option}: empty range (give START:STOP:STEP or one number)")
    parts = text.split(":")
    if len(parts) == 1:
        return np.array([_tidy(_number(parts[0], option, whole, "value"))])
    if len(parts) != 3:
        raise SpringOptError(f"{option} {whole}: give START:STOP:STEP (three numbers) or one number")
    start, stop, step = (_number(p.strip(), option, whole, name)
                         for p, name in zip(parts, ("START", "STOP", "STEP"), strict=True))
    if step == 0:
        raise SpringOptError(f"{option} {whole}: STEP must be positive, got 0")
    if step < 0:
        raise SpringOptError(f"{option} {whole}: STEP must be positive, got {step:g} "
                             f"(ranges run upwards: START:STOP:STEP with START <= STOP)")
    if stop < start:
        raise SpringOptError(f"{option} {whole}: empty range, STOP {stop:g} is below START {start:g} "
                             f"(ranges run upwards)")
    steps = (stop - start) / step
    if steps + 1 > MAX_VALUES:
        raise SpringOptError(f"{option} {whole}: {math.floor(steps) + 1} values, more than {MAX_VALUES}")
    n = math.floor(steps + STOP_TOLERANCE)
    values = [_tidy(start + i * step) for i in range(n + 1)]
    if abs(steps - n) <= STOP_TOLERANCE:
        values[-1] = _tidy(stop)  # STOP on the step: exactly STOP, not STOP ± rounding
    return np.array(values)


def parse_interval(text: str, option: str = "LO:HI", allow_equal: bool = False) -> tuple[float, float]:
    """``LO:HI`` with LO < HI (``allow_equal``: LO <= HI, a bound that fixes a value) -> (lo, hi)."""
    whole = f"'{text}'"
    parts = text.strip().split(":")
    if len(parts) != 2:
        raise SpringOptError(f"{option} {whole}: give LO:HI (two numbers)")
    lo, hi = (_number(p.strip(), option, whole, name) for p, name in zip(parts, ("LO", "HI"), strict=True))
    if hi < lo or (hi == lo and not allow_equal):
        raise SpringOptError(f"{option} {whole}: empty interval, LO must be below HI"
                             + (" (or equal to it)" if allow_equal else ""))
    return lo, hi
