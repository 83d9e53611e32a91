"""Evaluation of fixed springs on the exact model over grids of tasks, and the reading of minima off
sampled curves: the few operations every study of the paper is made of.
"""

from __future__ import annotations

import numpy as np

from ..model.metrics import SERIES_NAMES
from ..model.period import DEFAULT_SAMPLES, FULL_LAYOUT, evaluate_many, period_functions
from ..model.problem import Problem


def metrics_grid(problem: Problem, freqs, offsets_rad, springs: dict, amplitude_rad: float) -> dict:
    """Exact metrics (METRIC_NAMES -> array) for tasks and designs broadcast together.

    ``freqs`` and ``offsets_rad`` broadcast to one shape S; ``springs`` are model variables by name
    (k_p, m_p, c_s; 0 where not given), each a scalar or broadcastable to S. One mapped CasADi call.
    """
    names = tuple(springs)
    arrays = np.broadcast_arrays(np.asarray(freqs, float), np.asarray(offsets_rad, float),
                                 *[np.asarray(springs[name], float) for name in names])
    shape, m = arrays[0].shape, arrays[0].size
    traj = np.vstack([arrays[0].ravel(), arrays[1].ravel(), np.zeros(m), np.full(m, amplitude_rad)])
    columns = FULL_LAYOUT.columns(**{name: a.ravel() for name, a in zip(names, arrays[2:], strict=True)})
    out = evaluate_many(columns, traj, problem=problem, n_samples=DEFAULT_SAMPLES)
    return {name: values.reshape(shape) for name, values in out.items()}


def motor_power_peak(problem: Problem, freqs, offset_rad: float, springs: dict, amplitude_rad: float) -> np.ndarray:
    """max over the period of abs(T_m θ̇_m), the motor-shaft mechanical power of eq. (1)
    (T_m = k_t I − ν_m θ̇_m, eq. 13), for each frequency of a 1-D scan; ``springs``: model variables
    by name (scalars; 0 where not given)."""
    freqs = np.asarray(freqs, float)
    m = freqs.size
    _, fn = period_functions(problem, 1, DEFAULT_SAMPLES, False)
    traj = np.vstack([freqs, np.full(m, offset_rad), np.zeros(m), np.full(m, amplitude_rad)])
    var = np.tile(FULL_LAYOUT.vector({name: float(v) for name, v in springs.items()})[:, None], (1, m))
    rows = np.asarray(fn.map(m)(traj, var))
    current = rows[SERIES_NAMES.index("current_A")].reshape(m, -1)
    speed = rows[SERIES_NAMES.index("motor_speed_rad_s")].reshape(m, -1)
    torque = problem.k_t_Nm_A * current - problem.nu_m_Nms_rad * speed
    return np.abs(torque * speed).max(axis=1)


def pea_variables(k_p: float, theta_nl_rad) -> dict:
    """A PEA's model variables by name: k_p [N·m/rad], m_p = k_p θ_nl [N·m]."""
    return {"k_p": k_p, "m_p": k_p * np.asarray(theta_nl_rad)}


def sea_variables(k_s) -> dict:
    """An SEA's model variables by name: c_s = 1/k_s [rad/(N·m)]."""
    return {"c_s": 1.0 / np.asarray(k_s, float)}


def axis(lo: float, hi: float, step: float) -> np.ndarray:
    """lo, lo + step, …, hi (the step rounded so that hi is on the grid)."""
    return np.linspace(lo, hi, int(round((hi - lo) / step)) + 1)


def refined_argmin(x: np.ndarray, y: np.ndarray, index: int | None = None) -> float:
    """The grid minimum (or ``index``), moved to the vertex of the parabola through it and its
    neighbours (uniform grid)."""
    i = int(np.nanargmin(y)) if index is None else index
    if 0 < i < len(x) - 1:
        den = y[i - 1] - 2 * y[i] + y[i + 1]
        if den > 0:
            return float(x[i] + 0.5 * (x[1] - x[0]) * (y[i - 1] - y[i + 1]) / den)
    return float(x[i])


def local_minima(x: np.ndarray, y: np.ndarray, rel_prominence: float = 2e-3) -> list[float]:
    """Refined positions of the local minima of y whose prominence exceeds ``rel_prominence`` of the
    curve's own value there (sampling ripples of peak values are smaller)."""
    from scipy.signal import find_peaks

    idx, props = find_peaks(-np.asarray(y), prominence=0.0)
    keep = [i for i, p in zip(idx, props["prominences"], strict=True) if p > rel_prominence * abs(y[i])]
    return [refined_argmin(x, y, i) for i in keep]


def grid_min(values: np.ndarray, offsets, freqs) -> tuple[float, float, float]:
    """(least value, its offset, its frequency) of a grid over offsets × frequencies."""
    i, j = np.unravel_index(int(np.nanargmin(values)), values.shape)
    return float(values[i, j]), float(offsets[i]), float(freqs[j])
