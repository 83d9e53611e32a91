"""Where the optimiser starts: the convex η = 1 surrogates, the paper's tuning rules and an exact k_s scan.

  * PEA: in (k_p, m_p = k_p θ_nl) the gearbox torque is affine, and with η = 1 the net electrical
    energy is a convex quadratic. Its minimiser over the feasible cone θ_lo k_p ≤ m_p ≤ θ_hi k_p
    (``cone_qp``) and the rule of eqs. (5) and (7) are the starts.
  * SEA: one variable, c_s = 1/k_s. An exact scan over log k_s supplies a start in every basin it sees,
    plus the antiresonance rule (eq. 12) and the η = 1 quadratic's minimiser (the motor angle is affine
    in c_s).
  * SPEA: the PEA's starts each with the best series seed, the series seeds alone, and (``spea_starts``)
    the optimal PEA and SEA combined.
docs/design.md has the argument and the tests.
"""

from __future__ import annotations

import functools

import numpy as np

from .. import validate
from ..model import natural
from ..model.period import FULL_LAYOUT, derivatives_function
from ..model.problem import Problem
from ..model.topology import TOPOLOGY_SPECS, Design
from ..model.trajectory import Trajectory
from ..tasks.taskset import TaskSet, members
from .case import Bounds, Case, exact_objective_batch, weighted_derivatives
from .nlp import smooth_samples

#: log-spaced exact scan of k_s that seeds the SEA starts.
SEA_SCAN_POINTS = 16
#: log-spaced c_s of the SPEA's joint scan (``_spea_scan_starts``): 8 put a point 20 % from the
#: optimum's k_s at 60°, 5°, 12 rad/s (k_s 5.2 against 6.3).
SPEA_SCAN_POINTS = 8


def _ideal_gearbox_quadratic(problem: Problem, harmonics: int, gear: bool = False):
    """Energy, gradient and Hessian in the SPEA's design vector (k_p, m_p, c_s[, n]) of the net
    electrical energy with η = 1 and no gearbox-shaft Coulomb friction: a convex quadratic in (k_p, m_p)
    for c_s = 0, and in c_s alone (at any fixed n). Inputs (trajectory, variables)."""
    return derivatives_function(_ideal(problem), "energy_elec_J", harmonics, smooth_samples(harmonics),
                                TOPOLOGY_SPECS["spea"].layout(gear))


@functools.lru_cache(maxsize=16)
def _ideal(problem: Problem) -> Problem:
    """The problem with η = 1 and no gearbox-shaft Coulomb friction (one object per problem, so that
    its derivatives' builds are found again)."""
    return problem.replace(eta_tr=1.0, T_c_l1_Nm=0.0)


def _ideal_quadratic(case: Case, x) -> tuple[np.ndarray, np.ndarray]:
    """Gradient and Hessian at ``x`` of the η = 1 energy (weighted over a task set's tasks)."""
    return weighted_derivatives(functools.partial(_ideal_gearbox_quadratic, case.problem, gear=case.layout.gear),
                                case.task, x)


def _ideal_quadratics(case: Case, points: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Gradients (n × M) and Hessians (M × n × n) of the η = 1 energy at the M columns of ``points``,
    in one mapped call per task (weighted over a task set's tasks)."""
    size, count = points.shape
    grads, hessians = np.zeros((size, count)), np.zeros((count, size, size))
    for trajectory, weight in members(case.task):
        fn = _ideal_gearbox_quadratic(case.problem, trajectory.harmonics, gear=case.layout.gear).map(count)
        _, grad, hess = fn(trajectory.parameters(), points)
        grads += weight * np.asarray(grad)
        hessians += weight * np.asarray(hess).reshape(size, count, size).transpose(1, 0, 2)
    return grads, hessians


def cone_qp(h: np.ndarray, g: np.ndarray, k_range, theta_range) -> np.ndarray:
    """Minimiser (k, m) of ½ xᵀ H x + gᵀ x, H positive semidefinite, over the polygon
    k_lo ≤ k ≤ k_hi, θ_lo k ≤ m ≤ θ_hi k (0 ≤ k_lo): the unconstrained minimiser when it lies inside,
    else the best of the minimisers along the four edges, where a convex function's minimum over a
    polygon lies when it is not inside. Exact, and about 100× cheaper than cvxpy for these two variables."""
    h = 0.5 * (h + h.T)
    (k_lo, k_hi), (th_lo, th_hi) = k_range, theta_range

    def value(x):
        return 0.5 * x @ h @ x + g @ x

    try:
        x = np.linalg.solve(h, -g)
        slack = 1e-12 * max(1.0, abs(x[0]))
        if k_lo - slack <= x[0] <= k_hi + slack and th_lo * x[0] - slack <= x[1] <= th_hi * x[0] + slack:
            return x
    except np.linalg.LinAlgError:
        pass
    corners = [np.array([k, th * k]) for k, th in ((k_lo, th_lo), (k_hi, th_lo), (k_hi, th_hi), (k_lo, th_hi))]
    best, best_value = corners[0], value(corners[0])
    for p, q in zip(corners, corners[1:] + corners[:1], strict=True):
        d = q - p
        curvature, slope = d @ h @ d, (h @ p + g) @ d
        t = np.clip(-slope / curvature, 0.0, 1.0) if curvature > 0 else (1.0 if slope < 0 else 0.0)
        x = p + t * d
        if value(x) < best_value:
            best, best_value = x, value(x)
    return best


def _pea_surrogate_start(case: Case) -> np.ndarray:
    """Minimiser of the η = 1 convex quadratic over the feasible (k_p, m_p) set (at the box's n)."""
    pk = [case.layout.index("k_p"), case.layout.index("m_p")]
    grad, hess = _ideal_quadratic(case, case.point())
    k = case.layout.index("k_p")
    k_p, m_p = cone_qp(hess[np.ix_(pk, pk)], grad[pk], (case.lower[k], case.upper[k]), case.theta_range)
    return case.point(k_p=k_p, m_p=m_p)


def _sea_surrogate_start(case: Case, c_guess: float) -> np.ndarray:
    """One Newton step of the η = 1 energy in c_s from ``c_guess`` (exact where the quadratic holds),
    at the box's fixed n if any."""
    c = case.layout.index("c_s")
    grad, hess = _ideal_quadratic(case, case.point(c_s=c_guess))
    g, h = float(grad[c]), float(hess[c, c])
    return case.point(c_s=c_guess - g / h if h > 0 else c_guess)


def _spea_scan_starts(case: Case, keep: int = 1) -> list:
    """The SPEA's joint starts: at each of SPEA_SCAN_POINTS log-spaced c_s over the box, the (k_p, m_p)
    minimising the η = 1 energy over the θ_nl cone (``cone_qp``; at a fixed c_s that energy is a
    quadratic in (k_p, m_p), the link load being affine in them), the ``keep`` best by exact value.
    Both springs can be softer together than either alone: at 60°, 5°, 12 rad/s the SPEA's optimum
    (k_p 14, θ_nl 75°, k_s 6.3: 0.101 J) is none of the PEA's (k_p 25: 0.218 J) or the SEA's (k_s 21:
    0.475 J) optima, and every other start led to the PEA's basin (0.219 J); this scan starts at 0.103 J."""
    i_c, k, m = case.layout.index("c_s"), case.layout.index("k_p"), case.layout.index("m_p")
    if case.lower[i_c] >= case.upper[i_c] or case.lower[k] >= case.upper[k]:
        return []
    c = np.geomspace(max(case.lower[i_c], 1e-12), case.upper[i_c], SPEA_SCAN_POINTS)
    points = np.column_stack([case.point(c_s=ci) for ci in c])
    grads, hessians = _ideal_quadratics(case, points)
    pk = [k, m]
    candidates = []
    for ci, g, h in zip(c, grads.T, hessians, strict=True):
        h = h[np.ix_(pk, pk)]
        if np.linalg.eigvalsh(0.5 * (h + h.T)).min() < 0:  # not convex here: cone_qp needs it
            continue
        k_p, m_p = cone_qp(h, g[pk], (case.lower[k], case.upper[k]), case.theta_range)
        candidates.append(case.point(k_p=k_p, m_p=m_p, c_s=ci))
    if not candidates:
        return []
    values = case.values(np.column_stack(candidates))
    return [candidates[i] for i in np.argsort(values, kind="stable")[:keep]]


def _scan_starts(case: Case, keep: int = 2) -> list:
    """Starts at the best local minima of an exact scan of log k_s (k_p = m_p = 0, no limits)."""
    i_c = case.layout.index("c_s")
    c_lo, c_hi = case.lower[i_c], case.upper[i_c]
    if c_hi <= c_lo:
        return [case.point(c_s=c_lo)]
    c = np.geomspace(max(c_lo, 1e-12), c_hi, SEA_SCAN_POINTS)
    points = np.column_stack([case.point(c_s=ci) for ci in c])  # at the box's fixed n, if any
    values = exact_objective_batch(case.problem, case.task, "sea", case.objective, points, gear=case.layout.gear)
    idx = [i for i in range(len(c)) if (i == 0 or values[i] <= values[i - 1])
           and (i == len(c) - 1 or values[i] <= values[i + 1])]
    idx = sorted(idx, key=lambda i: values[i])[:keep]
    return [case.point(c_s=c[i]) for i in idx]


def default_starts(case: Case) -> list:
    """Starts, design vectors of the case's layout: the convex surrogates, the paper's rules and the
    exact k_s scan (for a task set: the weighted surrogates and scan, the rules of its heaviest task), at
    the fixed gear ratio of the box when n is a variable."""
    rule_problem = case.problem if case.gear_ratio is None else case.problem.replace(gear_ratio=case.gear_ratio)
    task = case.task
    rules = tuning_rule_designs(task.heaviest if isinstance(task, TaskSet) else task, rule_problem)
    starts = []
    spec = TOPOLOGY_SPECS[case.topology]
    if spec.parallel_spring:
        starts.append(_pea_surrogate_start(case))
        if rules["pea"] is not None:
            starts.append(case.point(rules["pea"].model_variables()))
    if spec.series_spring:
        i_c = case.layout.index("c_s")
        seeds = _scan_starts(case, keep=1)
        c_anti = case.point(rules["sea"].model_variables())[i_c] if rules["sea"] is not None else seeds[0][i_c]
        seeds.append(_sea_surrogate_start(case, float(np.clip(c_anti, case.lower[i_c], case.upper[i_c]))))
        if not spec.parallel_spring:
            starts += seeds
        else:  # each parallel start with the best series seed, the series seeds alone, and the joint scan
            starts = [_with(start, i_c, seeds[0][i_c]) for start in starts] + seeds + _spea_scan_starts(case)
    return starts


def _with(x: np.ndarray, i: int, value: float) -> np.ndarray:
    """A copy of ``x`` with entry ``i`` set to ``value``."""
    x = np.array(x, float)
    x[i] = value
    return x


def tuning_rule_designs(task: Trajectory, problem: Problem) -> dict:
    """The paper's rules at the task's mean angle and fundamental frequency: PEA with k_p at system
    resonance (eq. 5) and θ_nl of eq. (7); SEA with k_s at antiresonance (eq. 12). None where the
    rule asks for a non-positive stiffness, or one outside the accepted ranges (validate.py)."""
    omega, offset = task.freq_rad_s, task.offset_rad
    k_p = natural.k_p_for_system_resonance(problem, omega, offset)
    k_s = natural.k_s_for_antiresonance(problem, omega, offset)
    # a spring beyond the accepted ranges (validate.py: a heavy problem's fast task, eq. 7's angle of a
    # very soft spring beyond a turn) is no design either
    theta = natural.no_load_angle(problem, k_p, offset) if k_p is not None else None
    if k_p is not None and not (k_p <= validate.K_P.high and abs(theta) <= validate.THETA_NL.high * validate.DEG):
        k_p = None
    k_s = k_s if k_s is not None and validate.K_S.low <= k_s <= validate.K_S.high else None
    return {
        "pea": None if k_p is None else Design("pea", k_p=k_p, theta_nl_rad=theta),
        "sea": None if k_s is None else Design("sea", k_s=k_s),
    }


def spea_starts(found: dict, bounds: Bounds) -> list | None:
    """The SPEA's starts (model variables, variables.MODEL_VARIABLES) from the optimal PEA and SEA among
    ``found`` (topology -> a result with a ``design``): the PEA with a stiff and with the SEA's series
    spring, and the SEA alone (None when neither is known: the SPEA's own defaults only)."""
    pea = found["pea"].design if "pea" in found else None
    sea = found["sea"].design if "sea" in found else None
    if pea is None and sea is None:
        return None
    c_stiff = 1.0 / bounds.k_s[1]
    c_sea = 1.0 / sea.k_s if sea else c_stiff
    starts = []
    if pea:
        k_p, m_p = pea.model_values()["k_p"], pea.model_values()["m_p"]
        starts += [FULL_LAYOUT.vector(k_p=k_p, m_p=m_p, c_s=c_stiff), FULL_LAYOUT.vector(k_p=k_p, m_p=m_p, c_s=c_sea)]
    if sea:
        starts.append(FULL_LAYOUT.vector(c_s=c_sea))
    return starts
