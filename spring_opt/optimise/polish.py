"""The exact polish: from the smooth optimum to the exact model's, never to a worse exact value.

The exact energy is piecewise smooth: kinks where the switching pattern of eq. (3) and of the Coulomb
terms changes are real (they persist as N grows), and an optimum may sit on one. So, on a Case:
  1. one variable: local exact scans (``LOCAL_SCANS``), and for c_s alone first the motor-reversal
     kinks (``_reversal_kinks``), where the SEA's energy has narrow notches;
  2. safeguarded Newton steps on the active branch (fast where it is smooth);
  3. a compass search along the free axes and the Hessian's eigenvectors that settles on kinks;
  4. an SEA design at a sampled kink moved with it to where the kink lies in continuous time.
With limits a trial that breaks one on the exact model (beyond case.LIMIT_RTOL) counts as +inf, so the
polish stays feasible. docs/design.md has the measurements behind the efforts below.
"""

from __future__ import annotations

import functools

import numpy as np

from ..model import buffered
from ..model.metrics import SERIES_NAMES
from ..model.period import DEFAULT_SAMPLES, FULL_LAYOUT, derivatives_function, exact_samples, period_functions
from ..model.problem import Problem
from ..model.topology import TOPOLOGY_SPECS
from ..tasks.taskset import members
from .case import Case, SearchLog, weighted_derivatives
from .objectives import OBJECTIVES

#: (relative spread, exact points) of the two local scans that follow the reversal kinks in the polish
#: of a one-variable design (1 % and 0.2 % apart): the SEA's minima can lie 12–15 % apart in k_s (30°,
#: 15°, 10.25 rad/s; 60°, 15°, 5 rad/s) and its micro-kinks 0.2 % apart (20°, 25°, 12 rad/s). Its
#: notches, 0.2–0.7 % wide, no scan of this size resolves: ``_reversal_kinks`` finds them.
LOCAL_SCANS = ((1.15, 29), (1.012, 13))
_LOCAL_SCAN_FACTORS = tuple(np.geomspace(1 / spread, spread, points) for spread, points in LOCAL_SCANS)
#: Exact-polish effort per topology: (Newton steps on the active branch, relative step of the compass
#: search at which it stops, its most batched iterations). PEA and SEA: at a kink the energy error is
#: about the step times the slope, so steps of 1e-3 leave ≲ 1e-4 in energy, and the earlier 1e-5
#: without a cap spent ~100 exact points a topology for gains below 1e-4 (50 tasks, 2026-12-15). The
#: SPEA keeps the long walk: its smooth optimum can sit 15 % above the exact one along a kinked valley
#: that only the uncapped compass search follows (25°, 20°, 8.16 rad/s).
#: The SEA needs no Newton step after its local scans (0.2 % apart): the compass search finishes.
#: With limits every topology takes the SPEA's: the walk along a binding limit is long (a capped one
#: ended 2.6e-3 below a voltage limit, test_design.py::test_binding_voltage_limit).
POLISH_EFFORT = {"pea": (2, 1e-3, 8), "sea": (0, 1e-3, 8), "spea": (4, 1e-5, None), "rigid": (2, 1e-3, 8)}
#: The compass search stops when its last STALL_ITERATIONS iterations gained less than STALL_RTOL of the
#: value: along a kinked valley it can otherwise crawl for thousands of iterations at 1e-9 each
#: (0°, 15°, 7 rad/s, SPEA: 1813 iterations, 0.58 s, for 1e-5 after its first 10; with the stop, 2.7e-6
#: above that walk's end, and no change on 17 other tasks, 2026-12-15).
STALL_ITERATIONS = 20
STALL_RTOL = 1e-6
#: The effort for an objective near zero, whatever the topology (optimise.NEAR_ZERO_REL): there it is a
#: cone (e.g. the RMS current of a loss-free SEA at resonance, ∝ |k_s − k_s*|), whose value falls with
#: the step all the way down.
NEAR_ZERO_EFFORT = (4, 1e-8, None)


def polish_exact(case: Case, x0, log: SearchLog) -> np.ndarray:
    """The smooth optimum ``x0`` polished on the exact model (steps 1–4 of the module doc)."""
    x = case.clip(x0)
    free = case.free
    if free.size == 0:
        return x
    value = case.value(x)
    # c_s alone: the motor-reversal kinks, at the fixed k_p, m_p (one series evaluation per task)
    at = case.layout.values(x)
    kinks = (_reversal_kinks(case.problem, case.task, at["k_p"], at["m_p"])
             if list(free) == [case.layout.index("c_s")] and case.problem.T_c_l1_Nm > 0 else [])
    if free.size == 1:
        x, value = _local_scans(case, x, value, log, kinks)
    newton_steps, step_rtol, max_iterations = (NEAR_ZERO_EFFORT if log.full_polish else
                                               POLISH_EFFORT["spea" if case.limits.active else case.topology])
    x, value, hess = _newton_steps(case, x, value, log, newton_steps)
    x = _compass_search(case, x, value, hess, log, step_rtol, max_iterations)
    if kinks and not case.limits.active:
        x = _to_continuous_kink(case, x, kinks)  # the kinks are the shaft's Coulomb term's
    return x


def _local_scans(case: Case, x, value: float, log: SearchLog, kinks: list) -> tuple[np.ndarray, float]:
    """One free variable: the motor-reversal ``kinks`` (c_s alone: ``_reversal_kinks``) first, wherever
    they are, then LOCAL_SCANS around the best."""
    i = case.free[0]
    lower, upper = case.lower, case.upper
    c = case.layout.index("c_s")
    compliances = _kink_compliances(kinks, lower[c], upper[c])
    if compliances.size:
        x, value = _best_along(case, x, value, i, compliances, log)
    for factors in _LOCAL_SCAN_FACTORS:
        line = np.clip(x[i] * factors, lower[i], upper[i])
        x, value = _best_along(case, x, value, i, line, log)
    return x, value


def _best_along(case: Case, x, value: float, i: int, line: np.ndarray, log: SearchLog):
    """``x`` with variable ``i`` moved to the best of ``line`` if that is better than ``value``."""
    grid = np.repeat(x[:, None], line.size, axis=1)
    grid[i] = line
    values = case.values(grid)
    if values.min() < value:
        x, value = grid[:, int(np.argmin(values))].copy(), float(values.min())
        log.polished = True
    return x, value


def _exact_derivatives(problem: Problem, objective: str, topology: str, harmonics: int, gear: bool = False):
    """Exact objective metric with its gradient and Hessian in (k_p, m_p, c_s[, n]) for one topology
    (its absent springs folded away), inputs (trajectory, variables): period.derivatives_function, the
    active branch's. On at most DEFAULT_SAMPLES samples: they choose the Newton steps and the compass
    search's oblique directions, whose values the polish checks on the full exact model. Not on fewer:
    at 64 or 128 samples the PEA of a map cell at 60°, 15°, 6.5 rad/s ended 1.26·10⁻³ and 1.03·10⁻³
    above the dense brute force (tests/test_maps.py), against 5.8·10⁻⁴ at 256."""
    return derivatives_function(problem, OBJECTIVES[objective].metric, harmonics,
                                min(exact_samples(harmonics), DEFAULT_SAMPLES), TOPOLOGY_SPECS[topology].layout(gear))


def _newton_steps(case: Case, x, value: float, log: SearchLog, max_steps: int = 4):
    """Safeguarded Newton on the exact model's active branch (regularised to positive definite,
    projected into the bounds, halved until the exact value decreases); returns the last Hessian."""
    free = case.lower < case.upper
    size = x.size
    hess = np.eye(size)
    derivatives = functools.partial(_exact_derivatives, case.problem, case.objective, case.topology,
                                    gear=case.layout.gear)
    for _ in range(max_steps):
        g, hess = weighted_derivatives(derivatives, case.task, x)
        g, h = g[free], hess[np.ix_(free, free)]
        shift = max(0.0, -np.linalg.eigvalsh(h).min()) * 1.01 + 1e-12 * max(1.0, np.abs(h).max())
        step = np.zeros(size)
        step[free] = -np.linalg.solve(h + shift * np.eye(len(g)), g)
        # the step and its halvings in one batched evaluation; the longest that lowers the value wins
        trials = [case.clip(x + alpha * step) for alpha in (1.0, 0.5, 0.25)]
        values = case.values(np.array(trials).T)
        lower_ones = np.flatnonzero(values < value)
        if lower_ones.size == 0:
            break
        x, value = trials[lower_ones[0]], float(values[lower_ones[0]])
        log.polished = True
    return x, value, hess


def _compass_search(case: Case, x, value: float, hess, log: SearchLog, step_rtol: float,
                    max_iterations: int | None) -> np.ndarray:
    """Compass search (± h along each direction, all trial points in one batched evaluation; h doubles
    after a success and shrinks fourfold after a failure) until the step is ``step_rtol`` relative or
    after ``max_iterations``. Directions: the free axes, the Hessian's eigenvectors (valleys along a
    kink are often oblique) and, for a parallel spring, k_p at constant θ_nl."""
    free = case.free
    size = x.size
    scales = case.layout.scales
    directions = [np.eye(size)[i] for i in free]
    if free.size > 1:
        _, vectors = np.linalg.eigh(hess[np.ix_(free, free)] / np.outer(1 / scales[free], 1 / scales[free]))
        for v in vectors.T:
            d = np.zeros(size)
            d[free] = v
            directions.append(d / np.abs(d).max())
    k, m = case.layout.index("k_p"), case.layout.index("m_p")
    if case.is_free("k_p") and x[k] > 0:  # k_p at constant θ_nl: along the θ_nl bounds' edges
        d = np.zeros(size)
        d[k], d[m] = 1.0, x[m] / x[k]
        directions.append(d)
    moves = np.array([sign * d for d in directions for sign in (1.0, -1.0)])
    first_step = 4e-3 * np.maximum(np.abs(x), scales * 1e-2)
    step = first_step
    iterations = 0
    history = [value]
    while np.any(step[free] > step_rtol * np.maximum(np.abs(x[free]), scales[free] * 1e-3)) \
            and (max_iterations is None or iterations < max_iterations):
        if len(history) > STALL_ITERATIONS and history[-STALL_ITERATIONS - 1] - value <= STALL_RTOL * abs(value):
            break  # crawling: the last STALL_ITERATIONS gained less than STALL_RTOL
        iterations += 1
        trials = case.clip(x + moves * step)
        values = case.values(trials.T)
        best = int(np.argmin(values))
        if values[best] < value:
            x, value = trials[best], float(values[best])
            log.polished = True
            step = np.minimum(2 * step, first_step)  # moving: lengthen the stride again
        else:
            step = step / 4
        history.append(value)
    log.capped = max_iterations is not None and iterations == max_iterations
    return x


def _kink_compliances(kinks: list, c_lo: float, c_hi: float) -> np.ndarray:
    """Each side (relative 1e-9) of each sampled kink of ``_reversal_kinks`` within [c_lo, c_hi]."""
    out = [k * f for k, _ in kinks if c_lo <= k <= c_hi for f in (1 - 1e-9, 1 + 1e-9)]
    return np.clip(np.array(sorted(out)), c_lo, c_hi)


def _reversal_kinks(problem, task, k_p: float, m_p: float) -> list[tuple[float, float]]:
    """(sampled, continuous) compliance of each motor-reversal kink, for every task of a task set: the
    series compliances c_s at which the gearbox-shaft speed q̇ = θ̇ + c_s ℓ̇ (eq. 8 differentiated, ℓ
    the link load: affine in c_s at the fixed ``k_p``, ``m_p``) gains or loses a pair of zeros on the
    exact model's samples. There the shaft's Coulomb term T_c,l1 sign(q̇) changes pattern, and the exact
    energy has a V-shaped notch, up to 0.5 % deep and 0.2 % wide (54°, 15°, 8.25 rad/s: k_s 8.439
    N·m/rad), which no affordable scan resolves; found this way, each costs one exact point.

    Sampled: the extremum of −θ̇/ℓ̇ over the samples; continuous: the vertex of the parabola through it
    and its two neighbours, which is where the kink lies in continuous time (at 256 samples within 3e-6
    of where 16384 samples put it, where the extremum itself is up to 6e-5 off; tests/test_fast.py)."""
    out = []
    for trajectory, _ in members(task):
        _, series_fn = period_functions(problem, trajectory.harmonics, exact_samples(trajectory.harmonics), False)
        unit_compliance = FULL_LAYOUT.vector(k_p=k_p, m_p=m_p, c_s=1.0)  # θ̇ and ℓ̇ at the fixed k_p, m_p
        (rows,) = buffered.call(series_fn, trajectory.parameters(), unit_compliance)
        theta_d = rows[SERIES_NAMES.index("link_speed_rad_s")]
        load_d = rows[SERIES_NAMES.index("link_load_rate_Nm_s")]
        with np.errstate(divide="ignore", invalid="ignore"):
            c = np.where(load_d != 0, -theta_d / load_d, np.nan)
        before, after = np.roll(c, 1), np.roll(c, -1)
        no_pole = (np.sign(load_d) == np.sign(np.roll(load_d, 1))) & (np.sign(load_d) == np.sign(np.roll(load_d, -1)))
        for i in np.flatnonzero(no_pole & (((c >= before) & (c >= after)) | ((c <= before) & (c <= after)))):
            curvature = after[i] - 2 * c[i] + before[i]
            vertex = c[i] - (after[i] - before[i]) ** 2 / (8 * curvature) if curvature != 0 else c[i]
            out.append((float(c[i]), float(vertex)))
    return out


def _to_continuous_kink(case: Case, x, kinks: list) -> np.ndarray:
    """An SEA design at a sampled motor-reversal kink (within 1e-3 relative), moved with the kink to
    where it lies in continuous time. The sampled model puts the kink where a sample's q̇ changes sign,
    up to ~1e-4 relative in c_s from the continuous one, and the energy there can fall by 1e-3 across
    that gap (57°, 15°, 5.5 rad/s: k_s 2.85208 against 2.85223 N·m/rad, 1.1e-3 at 4096 samples); the
    sampled model's own value there is within its discretisation error of the sampled kink's."""
    c = case.layout.index("c_s")
    for sampled, continuous in kinks:
        if sampled > 0 and abs(x[c] / sampled - 1) <= 1e-3:
            x = x.copy()
            x[c] = float(np.clip(x[c] * continuous / sampled, case.lower[c], case.upper[c]))
            break
    return x
