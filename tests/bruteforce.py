"""Dense brute-force search of the exact model, vectorised: the independent check of the optimiser (optimise.py).

Grid over the user's design values (k_p × θ_nl, log k_s, or all three), each level zooming on the best
cell of the previous one. It calls only the exact model Function (mapped over the grid), never the
optimiser, and it parametrises the PEA by (k_p, θ_nl), not by the optimiser's (k_p, k_p θ_nl).
"""

from __future__ import annotations

import math

import numpy as np

from spring_opt.model.period import DEFAULT_SAMPLES, evaluate_many


def exact_values(problem, task, variables: np.ndarray, metric="energy_elec_J",
                 samples: int = DEFAULT_SAMPLES) -> np.ndarray:
    """Exact metric for a 3×M array of (k_p, m_p, c_s), ``samples`` per period."""
    return evaluate_many(variables, task, problem=problem, n_samples=samples)[metric]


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


def brute_force(problem, task, topology, metric="energy_elec_J", points=None, levels=5, basins=3,
                bounds=((0.0, 100.0), (-math.pi, math.pi), (-1.0, 3.0))):
    """(best value, best grid coordinates) of the exact model over the default bounds.

    ``bounds``: k_p [N·m/rad], θ_nl [rad], log10 k_s. Level 0 is a uniform grid (k_p on a square-root
    scale, dense near 0 where soft springs live); its ``basins`` best grid-local minima are each refined
    by ``levels − 1`` grids (at most 41 points per axis) over ±2 cells of the previous best (so a narrow valley
    that is not the best cell of the coarse grid is still followed).
    """
    axes_bounds = {"pea": bounds[:2], "sea": bounds[2:], "spea": bounds}[topology]
    # per axis; θ_nl needs the finer grid: the PEA's valley follows the eq. (7) curve and is narrow in θ_nl
    points = points or {"pea": (41, 121), "sea": (401,), "spea": (17, 33, 17)}[topology]
    lo0 = np.array([b[0] for b in axes_bounds], float)
    hi0 = np.array([b[1] for b in axes_bounds], float)
    axes = [np.linspace(np.sqrt(lo0[0]), np.sqrt(hi0[0]), points[0]) ** 2 if topology != "sea" and d == 0
            else np.linspace(lo0[d], hi0[d], points[d]) for d in range(len(lo0))]
    grid = np.meshgrid(*axes, indexing="ij")
    values = exact_values(problem, task, _to_variables(topology, [m.ravel() for m in grid]), metric)
    values = values.reshape(grid[0].shape)
    best_value, best_coords = math.inf, None
    for index in _local_minima(values)[:basins]:
        coords = np.array([a[i] for a, i in zip(axes, index, strict=True)])
        value = float(values[index])
        spacing = np.array([(a[min(i + 1, len(a) - 1)] - a[max(i - 1, 0)]) for a, i in zip(axes, index, strict=True)])
        lo, hi = np.maximum(coords - spacing, lo0), np.minimum(coords + spacing, hi0)
        for _ in range(levels - 1):
            sub = [np.linspace(lo[d], hi[d], min(points[d], 41)) for d in range(len(lo))]
            mesh = [m.ravel() for m in np.meshgrid(*sub, indexing="ij")]
            sub_values = exact_values(problem, task, _to_variables(topology, mesh), metric)
            i = int(np.argmin(sub_values))
            if sub_values[i] < value:
                value, coords = float(sub_values[i]), np.array([m[i] for m in mesh])
            width = np.array([2 * (a[-1] - a[0]) / (len(a) - 1) for a in sub])
            lo, hi = np.maximum(coords - width, lo0), np.minimum(coords + width, hi0)
        if value < best_value:
            best_value, best_coords = value, coords
    return best_value, best_coords


def _local_minima(values: np.ndarray) -> list[tuple]:
    """Grid indices no higher than their axis neighbours, best first."""
    is_min = np.ones(values.shape, bool)
    for axis in range(values.ndim):
        for shift in (1, -1):
            neighbour = np.roll(values, shift, axis=axis)
            edge = [slice(None)] * values.ndim
            edge[axis] = 0 if shift == 1 else -1
            neighbour[tuple(edge)] = np.inf  # no wrap-around at the bounds
            is_min &= values <= neighbour
    indices = [tuple(i) for i in np.argwhere(is_min)]
    return sorted(indices, key=lambda i: values[i])


#: Samples per period of the dense comparison (at least 4096, so that the 256-sample model's own steps
#: cannot decide it).
DENSE_SAMPLES = 4096


def sea_notch_scan(problem, task, metric="energy_elec_J", points=4001, keep=5):
    """(best value, log10 k_s) of the SEA over 0.1-1000 N·m/rad on a log scan of ``points`` (0.23 %
    apart: the exact SEA energy has V-shaped notches 0.2-0.7 % wide), each of its ``keep`` best local
    minima zoomed three times by 201 points."""
    log_ks = np.linspace(-1.0, 3.0, points)
    values = exact_values(problem, task, _to_variables("sea", [log_ks]), metric)
    best_value, best = float(values.min()), float(log_ks[int(np.argmin(values))])
    minima = [j for j in range(1, points - 1) if values[j] <= values[j - 1] and values[j] <= values[j + 1]]
    for j in sorted(minima, key=lambda j: values[j])[:keep]:
        lo, hi = log_ks[j - 1], log_ks[j + 1]
        for _ in range(3):
            zoom = np.linspace(lo, hi, 201)
            v = exact_values(problem, task, _to_variables("sea", [zoom]), metric)
            i = int(np.argmin(v))
            if v[i] < best_value:
                best_value, best = float(v[i]), float(zoom[i])
            lo, hi = zoom[max(i - 1, 0)], zoom[min(i + 1, 200)]
    return best_value, np.array([best])


def dense_reference(problem, task, topology, samples=DENSE_SAMPLES, metric="energy_elec_J") -> float:
    """The lowest exact value at ``samples`` per period that the brute force finds: its basins on the
    256-sample model (``brute_force``, and for the SEA also ``sea_notch_scan``), then Nelder–Mead
    (scipy) on the ``samples`` model from the best of them."""
    from scipy.optimize import minimize

    candidates = [brute_force(problem, task, topology, metric)]
    if topology == "sea":
        candidates.append(sea_notch_scan(problem, task, metric))
    _, coords = min(candidates, key=lambda c: c[0])
    bounds = {"pea": [(0.0, 100.0), (-math.pi, math.pi)], "sea": [(-1.0, 3.0)],
              "spea": [(0.0, 100.0), (-math.pi, math.pi), (-1.0, 3.0)]}[topology]
    lo, hi = np.array(bounds).T

    def value(x):
        x = np.clip(x, lo, hi)
        return float(exact_values(problem, task, _to_variables(topology, [np.array([v]) for v in x]), metric,
                                  samples)[0])

    result = minimize(value, coords, method="Nelder-Mead", bounds=bounds,
                      options={"xatol": 1e-7, "fatol": 1e-12, "maxfev": 300, "adaptive": True})
    return min(value(coords), float(result.fun))
