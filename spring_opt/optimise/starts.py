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

import casadi as ca
import numpy as np

from ..model import natural
from ..model.period import symbolic_period, variable_structure
from ..model.problem import Problem
from ..model.topology import TOPOLOGY_SPECS, Design
from ..model.trajectory import Trajectory
from ..tasks.taskset import TaskSet
from .case import Bounds, Case, exact_objective_batch, weighted_derivatives
from .nlp import smooth_samples

#: log-spaced exact scan of k_s that seeds the SEA starts.
SEA_SCAN_POINTS = 16


@functools.lru_cache(maxsize=16)
def _ideal_gearbox_quadratic(problem: Problem, harmonics: int, gear: bool = False):
    """Energy, gradient and Hessian in (k_p, m_p, c_s[, n]) of the net electrical energy with η = 1 and
    no gearbox-shaft Coulomb friction: a convex quadratic in (k_p, m_p) for c_s = 0, and in c_s alone
    (at any fixed n)."""
    ideal = problem.replace(eta_tr=1.0, T_c_l1_Nm=0.0)
    sym = symbolic_period(ideal, harmonics, smooth_samples(harmonics), smooth=False,
                          structure=variable_structure("spea", gear))
    energy = sym.metrics["energy_elec_J"]
    hess, grad = ca.hessian(energy, sym.variables)
    return ca.Function("ideal", [sym.trajectory, sym.variables], [energy, grad, hess])


def _ideal_quadratic(case: Case, x) -> tuple[np.ndarray, np.ndarray]:
    """Gradient and Hessian at ``x`` of the η = 1 energy (weighted over a task set's tasks)."""
    return weighted_derivatives(functools.partial(_ideal_gearbox_quadratic, case.problem), case.task, x)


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
    grad, hess = _ideal_quadratic(case, [0, 0, 0, *case.lower[3:]])
    k, m = cone_qp(hess[:2, :2], grad[:2], (case.lower[0], case.upper[0]), case.theta_range)
    return np.array([k, m, 0.0])


def _sea_surrogate_start(case: Case, c_guess: float) -> np.ndarray:
    """One Newton step of the η = 1 energy in c_s from ``c_guess`` (exact where the quadratic holds),
    at the box's fixed n if any."""
    grad, hess = _ideal_quadratic(case, [0, 0, c_guess, *case.lower[3:]])
    g, h = float(grad[2]), float(hess[2, 2])
    return np.array([0.0, 0.0, c_guess - g / h if h > 0 else c_guess])


def _scan_starts(case: Case, keep: int = 2) -> list:
    """Starts at the best local minima of an exact scan of log k_s (k_p = m_p = 0, no limits)."""
    lower, upper = case.lower, case.upper
    if upper[2] <= lower[2]:
        return [np.array([0.0, 0.0, lower[2]])]
    c = np.geomspace(max(lower[2], 1e-12), upper[2], SEA_SCAN_POINTS)
    rows = [0 * c, 0 * c, c] + [0 * c + n for n in lower[3:]]  # at the box's fixed n, if any
    values = exact_objective_batch(case.problem, case.task, "sea", case.objective, np.vstack(rows))
    idx = [i for i in range(len(c)) if (i == 0 or values[i] <= values[i - 1])
           and (i == len(c) - 1 or values[i] <= values[i + 1])]
    idx = sorted(idx, key=lambda i: values[i])[:keep]
    return [np.array([0.0, 0.0, c[i]]) for i in idx]


def default_starts(case: Case) -> list:
    """Starts in (k_p, m_p, c_s[, n]): the convex surrogates, the paper's rules and the exact k_s scan
    (for a task set: the weighted surrogates and scan, the rules of its heaviest task), at the fixed
    gear ratio of the box when n is a variable."""
    tail = list(case.lower[3:])
    rule_problem = case.problem.replace(gear_ratio=float(tail[0])) if tail else case.problem
    task = case.task
    rules = tuning_rule_designs(task.heaviest if isinstance(task, TaskSet) else task, rule_problem)
    starts = []
    spec = TOPOLOGY_SPECS[case.topology]
    if spec.parallel_spring:
        starts.append(_pea_surrogate_start(case))
        if rules["pea"] is not None:
            starts.append(rules["pea"].model_variables())
    if spec.series_spring:
        seeds = _scan_starts(case, keep=1)
        c_anti = rules["sea"].model_variables()[2] if rules["sea"] is not None else seeds[0][2]
        seeds.append(_sea_surrogate_start(case, float(np.clip(c_anti, case.lower[2], case.upper[2]))))
        if not spec.parallel_spring:
            starts += seeds
        else:  # each parallel start with the best series seed, and the series seeds alone
            starts = [np.array([c[0], c[1], seeds[0][2]]) for c in starts] + seeds
    return [np.concatenate([np.asarray(c, float)[:3], tail]) for c in starts]


def tuning_rule_designs(task: Trajectory, problem: Problem) -> dict:
    """The paper's rules at the task's mean angle and fundamental frequency: PEA with k_p at system
    resonance (eq. 5) and θ_nl of eq. (7); SEA with k_s at antiresonance (eq. 12). None where the
    rule asks for a non-positive stiffness."""
    omega, offset = task.freq_rad_s, task.offset_rad
    k_p = natural.k_p_for_system_resonance(problem, omega, offset)
    k_s = natural.k_s_for_antiresonance(problem, omega, offset)
    return {
        "pea": None if k_p is None else Design("pea", k_p=k_p,
                                               theta_nl_rad=natural.no_load_angle(problem, k_p, offset)),
        "sea": None if k_s is None else Design("sea", k_s=k_s),
    }


def spea_starts(found: dict, bounds: Bounds) -> list | None:
    """The SPEA's starts from the optimal PEA and SEA among ``found`` (topology -> a result with a
    ``design``): the PEA with a stiff and with the SEA's series spring, and the SEA alone (None when
    neither is known: the SPEA's own defaults only)."""
    pea = found["pea"].design if "pea" in found else None
    sea = found["sea"].design if "sea" in found else None
    if pea is None and sea is None:
        return None
    c_stiff = 1.0 / bounds.k_s[1]
    c_sea = sea.model_variables()[2] if sea else c_stiff
    starts = []
    if pea:
        k_p, m_p, _ = pea.model_variables()
        starts += [np.array([k_p, m_p, c_stiff]), np.array([k_p, m_p, c_sea])]
    if sea:
        starts.append(np.array([0.0, 0.0, c_sea]))
    return starts
