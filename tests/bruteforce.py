"""Dense brute-force search of the exact model, vectorised: the independent check of design.py.

Grid over the user's design values (k_p × θ_nl, log k_s, or all three), each level zooming on the best
cell of the previous one. It calls only the exact model Function (mapped over the grid), never the
optimiser, and it parametrises the PEA by (k_p, θ_nl), not by the optimiser's (k_p, k_p θ_nl).
"""

from __future__ import annotations

import itertools
import math

import numpy as np

from spring_opt.metrics import METRIC_NAMES
from spring_opt.model import DEFAULT_SAMPLES, period_functions


def exact_values(problem, task, variables: np.ndarray, metric="energy_elec_J") -> np.ndarray:
    """Exact metric for a 3×M array of (k_p, m_p, c_s)."""
    fn, _ = period_functions(problem, task.harmonics, DEFAULT_SAMPLES, False)
    m = variables.shape[1]
    out = np.asarray(fn.map(m)(np.tile(task.parameters()[:, None], (1, m)), variables))
    return out[METRIC_NAMES.index(metric)]


def _to_variables(topology, axes_values):
    """Grid coordinates -> model variables. PEA/SPEA axes: k_p, θ_nl; SEA/SPEA axis: log10 k_s."""
    if topology == "pea":
        k_p, theta = axes_values
        return np.vstack([k_p, k_p * theta, 0 * k_p])
    if topology == "sea":
        (log_ks,) = axes_values
        return np.vstack([0 * log_ks, 0 * log_ks, 10.0 ** -log_ks])
    k_p, theta, log_ks = axes_values
    return np.vstack([k_p, k_p * theta, 10.0 ** -log_ks])


def brute_force(problem, task, topology, metric="energy_elec_J", points=None, levels=5,
                bounds=((0.0, 100.0), (-math.pi, math.pi), (-1.0, 3.0))):
    """(best value, best grid coordinates) of the exact model over the default bounds.

    ``bounds``: k_p [N·m/rad], θ_nl [rad], log10 k_s. Level 0 is a uniform grid (k_p on a square-root
    scale, dense near 0 where soft springs live); each later level is a grid of the same size over
    ±2 cells of the previous best.
    """
    axes_bounds = {"pea": bounds[:2], "sea": bounds[2:], "spea": bounds}[topology]
    points = points or {"pea": 41, "sea": 401, "spea": 17}[topology]
    lo = np.array([b[0] for b in axes_bounds], float)
    hi = np.array([b[1] for b in axes_bounds], float)
    best_value, best_coords = math.inf, None
    for level in range(levels):
        axes = []
        for d in range(len(lo)):
            if level == 0 and topology != "sea" and d == 0:
                axes.append(np.linspace(np.sqrt(lo[d]), np.sqrt(hi[d]), points) ** 2)
            else:
                axes.append(np.linspace(lo[d], hi[d], points))
        mesh = [m.ravel() for m in np.meshgrid(*axes, indexing="ij")]
        values = exact_values(problem, task, _to_variables(topology, mesh), metric)
        i = int(np.argmin(values))
        if values[i] < best_value:
            best_value, best_coords = float(values[i]), np.array([m[i] for m in mesh])
        # zoom: ±2 cells of this level around the best point, inside the bounds
        width = np.array([2 * (a[-1] - a[0]) / (points - 1) if points > 1 else 0 for a in axes])
        lo = np.maximum(best_coords - width, [b[0] for b in axes_bounds])
        hi = np.minimum(best_coords + width, [b[1] for b in axes_bounds])
    return best_value, best_coords
