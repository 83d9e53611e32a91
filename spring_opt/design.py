"""Optimal spring per topology for one task: the global strategy on top of the NLP (nlp.py).

For each topology the springs are found by IPOPT on the smooth model from several starts, the width of
the smoothing shrinking in stages (continuation), then polished by IPOPT on the exact model; the
reported metrics are always the exact model's at the reported design.

Why the answer is global within the bounds (docs/design.md has the argument and the tests):
  * PEA: in (k_p, m_p = k_p θ_nl) the gearbox torque is affine, and with η = 1 the net electrical
    energy is a convex quadratic. Its minimiser (a QP over the feasible cone θ_lo k_p ≤ m_p ≤ θ_hi k_p,
    solved on the polygon's edges when a bound is active, ``cone_qp``) and the paper's tuning rule are the starts.
  * SEA: one variable, c_s = 1/k_s. An exact scan over log k_s supplies a start in every basin it sees,
    plus the antiresonance rule and the η = 1 quadratic's minimiser (the motor angle is affine in c_s);
    the polish tries the motor-reversal kinks, where the exact energy has narrow notches
    (``reversal_compliances``).
A map cell continues from its neighbours' optima (``optimise_design``'s predictors).
  * SPEA: started from the optimal PEA and SEA and their combination.
The degenerate PEA direction (k_p → 0, θ_nl → ±∞) is the finite point k_p = 0 in these variables; a
design there reports θ_nl as None.
"""

from __future__ import annotations

import functools
import math
import time
import warnings
from dataclasses import dataclass, field, replace

import casadi as ca
import numpy as np

from . import compiled, natural
from .errors import SolverWarning, SpringOptError
from .metrics import SERIES_NAMES
from .model import DEFAULT_SAMPLES, evaluate, exact_samples, period_functions, symbolic_period, variable_structure
from .nlp import VARIABLE_SCALES, NLPSolution, design_nlp, limit_metric
from .objectives import OBJECTIVES, Limits, check_objective
from .problem import Problem, load_problem
from .taskset import TaskSet, members
from .topology import TOPOLOGIES, TOPOLOGY, Design, check_topology
from .trajectory import Trajectory

#: Samples per period in the smooth NLP for a task of up to four harmonics (``_smooth_samples``); the exact
#: polish and all reported metrics use model.exact_samples.
OPT_SAMPLES = 64
#: Smoothing widths relative to the task's speed and power scales, one IPOPT stage each, per topology.
#: PEA and SEA: one stage at 0.02 from the best exact start; a 0.1 stage before it cost one more IPOPT
#: solve (≈ 2.5 ms, IPOPT's floor per solve here) and changed no result by more than 6e-4 after the
#: exact polish (50 tasks, 2026-12-15). The SPEA's starts all go through 0.1 first: it is what picks
#: its basin (at 15.5°, 8.4°, 8.87 rad/s a lone 0.02 stage ended 8.7 % high).
WIDTH_SCHEDULE = {"pea": (2e-2,), "sea": (2e-2,), "spea": (1e-1, 2e-2), "rigid": (2e-2,)}  # rigid: n alone
#: log-spaced exact scan of k_s that seeds the SEA starts.
SEA_SCAN_POINTS = 16
#: Relative slack on a limit in the exact polish (the same as the infeasibility report's).
LIMIT_RTOL = 1e-3
#: IPOPT starts per topology: the candidates with the lowest exact objective. The PEA and SEA are
#: nearly unimodal from their surrogate and scan starts; the SPEA is not (its basins differ by up to 10×).
MAX_STARTS = {"pea": 1, "sea": 1, "spea": 4, "rigid": 1}
#: An objective within this fraction of the rigid actuator's of zero is a (degenerate) optimum, whatever
#: IPOPT's status: every objective is ≥ 0.
DEGENERATE_REL = 1e-6
#: An objective below this fraction of the rigid actuator's is polished again with NEAR_ZERO_EFFORT
#: (as POLISH_EFFORT), whatever the topology: near zero it is a cone (e.g. the RMS current of a
#: loss-free SEA at resonance, ∝ |k_s − k_s*|), whose value falls with the step all the way down.
NEAR_ZERO_REL = 1e-3
NEAR_ZERO_EFFORT = (4, 1e-8, None)
#: (relative spread, exact points) of the two local scans that follow the reversal kinks in the polish
#: of a one-variable design (1 % and 0.2 % apart): the SEA's minima can lie 12–15 % apart in k_s (30°,
#: 15°, 10.25 rad/s; 60°, 15°, 5 rad/s) and its micro-kinks 0.2 % apart (20°, 25°, 12 rad/s). Its
#: notches, 0.2–0.7 % wide, no scan of this size resolves: ``reversal_compliances`` finds them.
LOCAL_SCANS = ((1.15, 29), (1.012, 13))
#: Topologies whose map cells skip the smooth NLP when a neighbour's optimum is their best start
#: (``_optimise_box``). The SEA's guard against a notch that moved is its reversal kinks, tried in every
#: polish: with local scans alone (2 % steps) continued cells missed by up to 1.5 % (11 × 41 cells).
PREDICTOR_CORRECTOR = ("pea", "sea", "spea")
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


@dataclass(frozen=True)
class Bounds:
    """Box of the design search: k_p [N·m/rad], θ_nl [rad], k_s [N·m/rad], each (low, high), and the
    gear ratio n (motor turns per link turn): None keeps the problem's n, a (low, high) range makes n
    a design variable of every topology."""

    k_p: tuple[float, float] = (0.0, 100.0)
    theta_nl_rad: tuple[float, float] = (-math.pi, math.pi)
    k_s: tuple[float, float] = (0.1, 1000.0)
    gear_ratio: tuple[float, float] | None = None

    def __post_init__(self):
        for name in ("k_p", "theta_nl_rad", "k_s") + (("gear_ratio",) if self.gear_ratio is not None else ()):
            lo, hi = getattr(self, name)
            if not (math.isfinite(lo) and math.isfinite(hi)) or lo > hi:
                raise SpringOptError(f"bounds of {name} must be finite with low <= high, got {lo}:{hi}")
        if self.k_p[0] < 0:
            raise SpringOptError("k_p bounds must not be negative")
        if self.k_s[0] <= 0:
            raise SpringOptError("k_s bounds must be positive")
        if self.gear_ratio is not None and self.gear_ratio[0] <= 0:
            raise SpringOptError("gear ratio bounds must be positive")


@dataclass(frozen=True)
class SolverInfo:
    """What the optimiser did for one topology."""

    status: str           # "optimal", "fixed" (nothing to optimise), or IPOPT's status of a failure
    success: bool
    iterations: int       # IPOPT iterations over all starts and stages
    wall_s: float
    starts: int = 0
    polished: bool = False  # the exact-model polish improved on the smooth optimum
    message: str = ""
    continued: bool = False  # continued from a predictor (a neighbour's optimum): exact polish only

    def to_dict(self) -> dict:
        return {"status": self.status, "iterations": self.iterations, "wall_s": self.wall_s,
                "starts": self.starts, "polished": self.polished, "continued": self.continued,
                "message": self.message}


@dataclass(frozen=True)
class TopologyDesign:
    """The best design of one topology for one task (exact metrics), like scipy's OptimizeResult."""

    topology: str
    design: Design
    objective: str
    fun: float                     # exact value of the objective's metric
    metrics: dict = field(repr=False)
    ratio_to_rigid: float | None
    natural: natural.NaturalFrequencies = field(repr=False)
    solver: SolverInfo
    on_bound: tuple[str, ...] = ()
    violations: tuple[str, ...] = ()
    gear_ratio: float | None = None   # the optimal n when it is a design variable (metrics at this n)
    gear_scan: tuple = ()             # ((n, objective at the best springs for that n), ...) over a scan

    @property
    def success(self) -> bool:
        return self.solver.success and not self.violations

    @property
    def feasible(self) -> bool:
        return not self.violations

    def to_dict(self) -> dict:
        return {"topology": self.topology, "design": self.design.to_dict(), "metrics": self.metrics,
                "ratio_to_rigid": self.ratio_to_rigid, "natural": self.natural.to_dict(),
                "on_bound": list(self.on_bound), "feasible": self.feasible,
                **({"gear_ratio": self.gear_ratio,
                    "gear_scan": [{"gear_ratio": n, "value": v} for n, v in self.gear_scan]}
                   if self.gear_ratio is not None else {}),
                "violations": list(self.violations), "solver": self.solver.to_dict()}


@dataclass(frozen=True)
class DesignStudy:
    """Optimal designs of several topologies for one task, the paper's tuning rules beside them."""

    task: Trajectory
    problem: Problem
    objective: str
    designs: dict          # topology -> TopologyDesign
    rules: dict            # "pea_rule", "sea_rule" -> TopologyDesign (not optimised)
    limits: Limits = Limits()

    @property
    def best(self) -> str | None:
        """The feasible topology with the lowest objective (None if none is feasible)."""
        return best_feasible(self.designs)

    def to_dict(self) -> dict:
        return {"task": self.task.to_dict(), "problem": self.problem.name,
                "model": self.problem.model_dict(), "objective": self.objective,
                "designs": [d.to_dict() for d in self.designs.values()],
                "rules": [dict(d.to_dict(), rule=name) for name, d in self.rules.items()],
                "best": self.best}


def best_feasible(designs: dict) -> str | None:
    """The topology whose design meets the limits with the lowest ``fun`` (None if none does)."""
    feasible = [d for d in designs.values() if d.feasible]
    return min(feasible, key=lambda d: d.fun).topology if feasible else None


# --- helpers -------------------------------------------------------------------------------------------

def _speed_scale(task: Trajectory) -> float:
    """Peak link speed bound Σ h ω (|a_h| + |b_h|) [rad/s]: the scale of the speed smoothing width."""
    total = sum(h * (abs(a) + abs(b)) for h, (a, b) in enumerate(zip(task.cos_rad, task.sin_rad), 1))
    return max(total * task.freq_rad_s, 1e-9)


def _variable_box(topology: str, bounds: Bounds, fixed: dict):
    """Bounds on (k_p, m_p, c_s[, n]) and the θ_nl range for one topology, with fixed values as
    lbx = ubx; the gear ratio n is a fourth variable when ``bounds.gear_ratio`` is set."""
    parallel, series = TOPOLOGY[topology].parallel_spring, TOPOLOGY[topology].series_spring
    k_lo, k_hi = bounds.k_p if fixed.get("k_p") is None else (fixed["k_p"],) * 2
    th_lo, th_hi = bounds.theta_nl_rad if fixed.get("theta_nl_rad") is None else (fixed["theta_nl_rad"],) * 2
    ks_lo, ks_hi = bounds.k_s if fixed.get("k_s") is None else (fixed["k_s"],) * 2
    if not parallel:
        k_lo = k_hi = 0.0
    m_lo = min(th_lo * k_lo, th_lo * k_hi)
    m_hi = max(th_hi * k_lo, th_hi * k_hi)
    c_lo, c_hi = (1.0 / ks_hi, 1.0 / ks_lo) if series else (0.0, 0.0)
    lower, upper = [k_lo, m_lo, c_lo], [k_hi, m_hi, c_hi]
    if bounds.gear_ratio is not None:
        lower.append(bounds.gear_ratio[0])
        upper.append(bounds.gear_ratio[1])
    return np.array(lower), np.array(upper), np.array([th_lo, th_hi])


def _clip_start(x, lower, upper, theta_range):
    x = np.clip(np.asarray(x, float), lower, upper)
    x[1] = np.clip(x[1], theta_range[0] * x[0], theta_range[1] * x[0])
    return x


def _smooth_samples(harmonics: int) -> int:
    """Samples per period of the smooth NLP for a K-harmonic task: OPT_SAMPLES up to 4 harmonics, then
    16 per harmonic. The NLP only has to land in the right basin for the exact polish, and its build
    time grows with the samples (7 harmonics: 3 s cold at 64, 10 s at 256)."""
    return max(OPT_SAMPLES, 16 * harmonics)


@functools.lru_cache(maxsize=16)
def _ideal_gearbox_quadratic(problem: Problem, harmonics: int, gear: bool = False):
    """Energy, gradient and Hessian in (k_p, m_p, c_s[, n]) of the net electrical energy with η = 1 and
    no gearbox-shaft Coulomb friction: a convex quadratic in (k_p, m_p) for c_s = 0, and in c_s alone
    (at any fixed n)."""
    ideal = problem.replace(eta_tr=1.0, T_c_l1_Nm=0.0)
    sym = symbolic_period(ideal, harmonics, _smooth_samples(harmonics), smooth=False,
                          structure=variable_structure("spea", gear))
    energy = sym.metrics["energy_elec_J"]
    hess, grad = ca.hessian(energy, sym.variables)
    return ca.Function("ideal", [sym.trajectory, sym.variables], [energy, grad, hess])


def _weighted_derivatives(function_for, task, x) -> tuple[np.ndarray, np.ndarray]:
    """Gradient and Hessian at ``x``, weighted over a task set's tasks, of the (value, gradient, Hessian)
    Functions ``function_for(harmonics, gear)`` gives (one task: its own)."""
    size = len(x)
    g, h = np.zeros(size), np.zeros((size, size))
    for trajectory, weight in members(task):
        _, grad, hess = function_for(trajectory.harmonics, size == 4)(trajectory.parameters(), x)
        g += weight * np.asarray(grad, float).ravel()
        h += weight * np.asarray(hess, float)
    return g, h


def _ideal_quadratic(problem, task, x) -> tuple[np.ndarray, np.ndarray]:
    """Gradient and Hessian at ``x`` of the η = 1 energy (weighted over a task set's tasks)."""
    return _weighted_derivatives(functools.partial(_ideal_gearbox_quadratic, problem), task, x)


def _pea_surrogate_start(problem, task, lower, upper, theta_range):
    """Minimiser of the η = 1 convex quadratic over the feasible (k_p, m_p) set (at the box's n)."""
    grad, hess = _ideal_quadratic(problem, task, [0, 0, 0, *lower[3:]])
    k, m = cone_qp(hess[:2, :2], grad[:2], (lower[0], upper[0]), theta_range)
    return np.array([k, m, 0.0])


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
    for p, q in zip(corners, corners[1:] + corners[:1]):
        d = q - p
        curvature, slope = d @ h @ d, (h @ p + g) @ d
        t = np.clip(-slope / curvature, 0.0, 1.0) if curvature > 0 else (1.0 if slope < 0 else 0.0)
        x = p + t * d
        if value(x) < best_value:
            best, best_value = x, value(x)
    return best


def _sea_surrogate_start(problem, task, c_guess, gear=()):
    """One Newton step of the η = 1 energy in c_s from ``c_guess`` (exact where the quadratic holds);
    ``gear``: () or the fixed (n,)."""
    grad, hess = _ideal_quadratic(problem, task, [0, 0, c_guess, *gear])
    g, h = float(grad[2]), float(hess[2, 2])
    return np.array([0.0, 0.0, c_guess - g / h if h > 0 else c_guess])


def _scan_starts(problem, task, objective, lower, upper, keep=2):
    """Starts at the best local minima of an exact scan of log k_s (k_p = m_p = 0)."""
    if upper[2] <= lower[2]:
        return [np.array([0.0, 0.0, lower[2]])]
    c = np.geomspace(max(lower[2], 1e-12), upper[2], SEA_SCAN_POINTS)
    rows = [0 * c, 0 * c, c] + [0 * c + n for n in lower[3:]]  # at the box's fixed n, if any
    values = _exact_objective_batch(problem, task, "sea", objective, np.vstack(rows))
    idx = [i for i in range(len(c)) if (i == 0 or values[i] <= values[i - 1])
           and (i == len(c) - 1 or values[i] <= values[i + 1])]
    idx = sorted(idx, key=lambda i: values[i])[:keep]
    return [np.array([0.0, 0.0, c[i]]) for i in idx]


@functools.lru_cache(maxsize=64)
def _objective_expressions(problem: Problem, topology: str, objective: str, harmonics: int,
                           limit_kinds: tuple[str, ...] = (), gear: bool = False) -> ca.Function:
    """The exact objective metric, then the metrics of the given limits, with the topology's absent
    variables folded away, for one design (an SX Function). ``gear``: the gear ratio is a fourth
    variable."""
    structure = variable_structure(topology, gear)
    sym = symbolic_period(problem, harmonics, exact_samples(harmonics), smooth=False, structure=structure)
    outputs = [sym.metrics[OBJECTIVES[objective]]] + [limit_metric(k, sym, structure) for k in limit_kinds]
    return ca.Function("objective", [sym.trajectory, sym.variables], [ca.vertcat(*outputs)])


@functools.lru_cache(maxsize=64)
def _objective_function(problem: Problem, topology: str, objective: str, harmonics: int,
                        limit_kinds: tuple[str, ...] = (), batch: int = 1, gear: bool = False):
    """``_objective_expressions`` mapped over ``batch`` designs, compiled when the cache holds it
    (compiled.py): what the scan, the start selection and the polish call many times."""
    if batch > 1:
        return _objective_function(problem, topology, objective, harmonics, limit_kinds, 1, gear).map(batch)
    return compiled.lookup(_objective_expressions(problem, topology, objective, harmonics, limit_kinds, gear),
                           _objective_identity(problem, topology, objective, harmonics, limit_kinds, gear))


def _objective_identity(problem, topology, objective, harmonics, limit_kinds, gear=False) -> str:
    """What ``_objective_expressions`` builds from, as text: the compile cache's key (compiled.py)."""
    return repr(("objective", problem, topology, objective, harmonics, tuple(limit_kinds), gear))


def precompile(problem=None, topologies=TOPOLOGIES, objective: str = "energy_elec", harmonics: int = 1,
               limits: Limits | None = None) -> int:
    """Compile the exact objective Functions the optimiser calls most (compiled.py) for these
    topologies, once per machine and problem: about 4 s each, in parallel, for a 5-8× faster exact
    evaluation afterwards in every process. Returns how many were compiled (0: all cached, or no C
    compiler, in which case everything stays interpreted)."""
    problem = load_problem(problem)
    kinds = (limits or Limits()).active
    check_objective(objective)
    done = compiled.ensure_compiled([(_objective_expressions(problem, t, objective, harmonics, kinds),
                                      _objective_identity(problem, t, objective, harmonics, kinds))
                                     for t in check_topologies(topologies) if t != "rigid"])
    if done:
        _objective_function.cache_clear()  # lookups made before now found no library
    return done


def _exact_objective_batch(problem, task, topology, objective, variables: np.ndarray,
                           limits: Limits = Limits()) -> np.ndarray:
    """Exact objective for a 3×M (or 4×M with the gear ratio) batch of model variables (one mapped call
    per task; weighted over a task set's tasks); +inf where a limit breaks on any task."""
    values = np.zeros(variables.shape[1])
    for trajectory, weight in members(task):
        fn = _objective_function(problem, topology, objective, trajectory.harmonics, limits.active,
                                 variables.shape[1], variables.shape[0] == 4)
        out = np.asarray(fn(trajectory.parameters(), variables)).reshape(1 + len(limits.active), -1)
        values += weight * out[0]
        for row, kind in zip(out[1:], limits.active):
            values[row > getattr(limits, kind) * (1 + LIMIT_RTOL)] = np.inf
    return values


def _exact_objective(problem, task, topology, objective, variables, limits: Limits = Limits()) -> float:
    return float(_exact_objective_batch(problem, task, topology, objective,
                                        np.asarray(variables, float).reshape(-1, 1), limits)[0])


# --- the optimiser -------------------------------------------------------------------------------------

@dataclass
class _Run:
    """Book-keeping of one topology's optimisation."""

    iterations: int = 0
    starts: int = 0
    status: str = ""
    success: bool = True
    polished: bool = False
    continued: bool = False  # the polish started from a predictor, without the smooth NLP
    capped: bool = False     # the last compass search stopped at its iteration cap, still moving
    full_polish: bool = False  # NEAR_ZERO_EFFORT whatever the topology (near-zero objectives)


def _limit_values(limits: Limits) -> list:
    return [getattr(limits, k) for k in limits.active]


def _solve_smooth(problem, task, topology, objective, limits, lower, upper, theta_range, starts, scale, power_scale, run):
    """Continuation from several starts: all starts through the first width, the best on through the rest."""
    tasks = members(task)
    nlp = design_nlp(problem, topology, objective, limits.active, tuple(t.harmonics for t, _ in tasks),
                     max(_smooth_samples(t.harmonics) for t, _ in tasks), True, lower.size == 4)
    params = dict(trajectories=[t.parameters() for t, _ in tasks], weights=[w for _, w in tasks],
                  theta_range=theta_range, scale=scale, limit_values=_limit_values(limits),
                  lower=lower, upper=upper)

    def widths(w):
        return [[w * _speed_scale(t), w * p] for (t, _), p in zip(tasks, power_scale)]

    best: NLPSolution | None = None
    best_value = math.inf
    for start in starts:
        sol = nlp.solve(widths=widths(WIDTH_SCHEDULE[topology][0]), start=start, peak_start=1.0, **params)
        run.iterations += sol.iterations
        run.starts += 1
        value = _exact_objective(problem, task, topology, objective, sol.variables, limits)
        if sol.success and value < best_value or best is None:
            best, best_value = sol, value
    for w in WIDTH_SCHEDULE[topology][1:]:
        sol = nlp.solve(widths=widths(w), start=best.variables, warm=best, **params)
        run.iterations += sol.iterations
        if sol.success or not best.success:
            best = sol
    run.status, run.success = best.status, best.success
    return best


@functools.lru_cache(maxsize=32)
def _exact_derivatives(problem: Problem, objective: str, harmonics: int, gear: bool = False):
    """Exact objective metric with its gradient and Hessian in (k_p, m_p, c_s[, n]): those of the active
    branch of every switch (CasADi differentiates if_else branch-wise and sign() as 0). On at most
    DEFAULT_SAMPLES samples: they only choose the Newton steps, whose value the polish checks on the
    full exact model (and an SX Hessian of 1024 samples takes seconds to build). One Function for all
    topologies (the SPEA's: the others are its points with absent springs at zero), as the symbolic
    Hessian is the costliest build of a cold design (about 0.1 s per topology)."""
    sym = symbolic_period(problem, harmonics, min(exact_samples(harmonics), DEFAULT_SAMPLES), smooth=False,
                          structure=variable_structure("spea", gear))
    value = sym.metrics[OBJECTIVES[objective]]
    hess, grad = ca.hessian(value, sym.variables)
    return ca.Function("exact_newton", [sym.trajectory, sym.variables], [value, grad, hess])


def _polish_exact(problem, task, topology, objective, limits, lower, upper, theta_range, x0, run):
    """Polish the smooth optimum ``x0`` on the exact model; never returns a worse exact value.

    The exact energy is piecewise smooth: kinks where the switching pattern of eq. (3) and of the
    Coulomb terms changes are real (they persist as N grows), and an optimum may sit on one. So:
    Newton steps on the active branch first (fast where it is smooth), then a compass search along
    the free axes and the Hessian's eigenvectors (± h, all trial points in one batched evaluation; h
    doubles after a success and shrinks fourfold after a failure) that settles on kinks. With limits,
    a trial that breaks one on the exact model (beyond LIMIT_RTOL) counts as +inf, so the polish stays
    feasible; peak objectives are polished the same way (only the exact values are compared; the
    Newton steps then just rarely succeed).
    """
    x = _clip_start(x0, lower, upper, theta_range)
    free = np.flatnonzero(lower < upper)
    if free.size == 0:
        return x
    value = _exact_objective(problem, task, topology, objective, x, limits)
    if free.size == 1:  # one variable: local exact scans first (LOCAL_SCANS): kinked minima lie close
        i = free[0]      # together
        if i == 2 and problem.T_c_l1_Nm > 0:  # c_s alone: the motor-reversal kinks first, wherever they are
            kinks = reversal_compliances(problem, task, x, lower[2], upper[2])
            if kinks.size:
                grid = np.repeat(x[:, None], kinks.size, axis=1)
                grid[2] = kinks
                values = _exact_objective_batch(problem, task, topology, objective, grid, limits)
                if values.min() < value:
                    x, value = grid[:, int(np.argmin(values))].copy(), float(values.min())
                    run.polished = True
        for spread, points in LOCAL_SCANS:
            grid = np.repeat(x[:, None], points, axis=1)
            grid[i] = np.clip(x[i] * np.geomspace(1 / spread, spread, points), lower[i], upper[i])
            values = _exact_objective_batch(problem, task, topology, objective, grid, limits)
            if values.min() < value:
                x, value = grid[:, int(np.argmin(values))].copy(), float(values.min())
                run.polished = True
    newton_steps, step_rtol, max_iterations = (NEAR_ZERO_EFFORT if run.full_polish else
                                               POLISH_EFFORT["spea" if limits.active else topology])
    x, value, hess = _newton_steps(problem, task, topology, objective, limits, lower, upper,
                                   theta_range, x, value, run, newton_steps)
    # directions: the free axes, the Hessian's eigenvectors (valleys along a kink are often oblique)
    # and, for a parallel spring, k_p at constant θ_nl
    size = x.size
    scales = VARIABLE_SCALES[:size]
    directions = [np.eye(size)[i] for i in free]
    if free.size > 1:
        _, vectors = np.linalg.eigh(hess[np.ix_(free, free)] / np.outer(1 / scales[free], 1 / scales[free]))
        for v in vectors.T:
            d = np.zeros(size)
            d[free] = v
            directions.append(d / np.abs(d).max())
    if lower[0] < upper[0] and x[0] > 0:  # k_p at constant θ_nl: along the θ_nl bounds' edges
        directions.append(np.concatenate([[1.0, x[1] / x[0]], np.zeros(size - 2)]))
    first_step = 4e-3 * np.maximum(np.abs(x), scales * 1e-2)
    step = first_step
    iterations = 0
    while np.any(step[free] > step_rtol * np.maximum(np.abs(x[free]), scales[free] * 1e-3)) \
            and (max_iterations is None or iterations < max_iterations):
        iterations += 1
        trials = [_clip_start(x + sign * step * d, lower, upper, theta_range)
                  for d in directions for sign in (1.0, -1.0)]
        values = _exact_objective_batch(problem, task, topology, objective, np.array(trials).T, limits)
        best = int(np.argmin(values))
        if values[best] < value:
            x, value = trials[best], float(values[best])
            run.polished = True
            step = np.minimum(2 * step, first_step)  # moving: lengthen the stride again
        else:
            step = step / 4
    run.capped = max_iterations is not None and iterations == max_iterations
    if list(free) == [2] and not limits.active and problem.T_c_l1_Nm > 0:  # the kinks are the shaft's Coulomb term's
        x = _to_continuous_kink(problem, task, x, lower, upper)
    return x


def reversal_compliances(problem, task, x, c_lo: float, c_hi: float) -> np.ndarray:
    """The series compliances c_s in [c_lo, c_hi] at which the gearbox-shaft speed q̇ = θ̇ + c_s ℓ̇
    (eq. 8 differentiated, ℓ the link load: affine in c_s at the fixed k_p, m_p of ``x``) gains or
    loses a pair of zeros on the exact model's samples: the local extrema over the samples of
    −θ̇/ℓ̇. There the shaft's Coulomb term T_c,l1 sign(q̇) changes pattern, and the exact energy has a
    V-shaped notch, up to 0.5 % deep and 0.2 % wide (54°, 15°, 8.25 rad/s: k_s 8.439 N·m/rad), which
    no affordable scan resolves; found this way, each costs one exact point. Each side of a kink
    (relative 1e-9) is returned, for every task of a task set."""
    out = [k * f for k, _ in _reversal_kinks(problem, task, x) if c_lo <= k <= c_hi for f in (1 - 1e-9, 1 + 1e-9)]
    return np.clip(np.array(sorted(out)), c_lo, c_hi)


def _reversal_kinks(problem, task, x) -> list[tuple[float, float]]:
    """(sampled, continuous) compliance of each motor-reversal kink (``reversal_compliances``): the
    extremum of −θ̇/ℓ̇ over the samples, and the vertex of the parabola through it and its two
    neighbours, which is where the kink lies in continuous time (at 256 samples within 3e-6 of where
    16384 samples put it, where the extremum itself is up to 6e-5 off; tests/test_fast.py)."""
    out = []
    for trajectory, _ in members(task):
        _, series_fn = period_functions(problem, trajectory.harmonics, exact_samples(trajectory.harmonics), False)
        rows = np.asarray(series_fn(trajectory.parameters(), [x[0], x[1], 1.0]))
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


def _to_continuous_kink(problem, task, x, lower, upper) -> np.ndarray:
    """An SEA design at a sampled motor-reversal kink (within 1e-3 relative), moved with the kink to
    where it lies in continuous time. The sampled model puts the kink where a sample's q̇ changes sign,
    up to ~1e-4 relative in c_s from the continuous one, and the energy there can fall by 1e-3 across
    that gap (57°, 15°, 5.5 rad/s: k_s 2.85208 against 2.85223 N·m/rad, 1.1e-3 at 4096 samples); the
    sampled model's own value there is within its discretisation error of the sampled kink's."""
    for sampled, continuous in _reversal_kinks(problem, task, x):
        if sampled > 0 and abs(x[2] / sampled - 1) <= 1e-3:
            x = x.copy()
            x[2] = float(np.clip(x[2] * continuous / sampled, lower[2], upper[2]))
            break
    return x


def _newton_steps(problem, task, topology, objective, limits, lower, upper, theta_range, x, value, run,
                  max_steps: int = 4):
    """Safeguarded Newton on the exact model's active branch (regularised to positive definite,
    projected into the bounds, halved until the exact value decreases); returns the last Hessian."""
    free = lower < upper
    size = x.size
    hess = np.eye(size)
    for _ in range(max_steps):
        g, hess = _weighted_derivatives(functools.partial(_exact_derivatives, problem, objective), task, x)
        g, h = g[free], hess[np.ix_(free, free)]
        shift = max(0.0, -np.linalg.eigvalsh(h).min()) * 1.01 + 1e-12 * max(1.0, np.abs(h).max())
        step = np.zeros(size)
        step[free] = -np.linalg.solve(h + shift * np.eye(len(g)), g)
        # the step and its halvings in one batched evaluation; the longest that lowers the value wins
        trials = [_clip_start(x + alpha * step, lower, upper, theta_range) for alpha in (1.0, 0.5, 0.25)]
        values = _exact_objective_batch(problem, task, topology, objective, np.array(trials).T, limits)
        lower_ones = np.flatnonzero(values < value)
        if lower_ones.size == 0:
            break
        x, value = trials[lower_ones[0]], float(values[lower_ones[0]])
        run.polished = True
    return x, value, hess


def bound_flags(topology, design: Design, bounds: Bounds, fixed: dict, gear_ratio=None) -> tuple[str, ...]:
    """Phrases for the free design values (and the optimised gear ratio) that sit on a bound."""
    flags = []

    def near(a, b):
        return abs(a - b) <= 1e-6 * max(1.0, abs(b))

    def at_bounds(label, value, box):
        lo, hi = box
        flags.extend(f"{label} at {side} bound {bound:g}" for side, bound in (("lower", lo), ("upper", hi))
                     if near(value, bound))

    spec = TOPOLOGY[topology]
    if spec.parallel_spring and fixed.get("k_p") is None:
        at_bounds("k_p", design.k_p, bounds.k_p)
    if spec.parallel_spring and fixed.get("theta_nl_rad") is None and design.theta_nl_rad is not None:
        lo, hi = bounds.theta_nl_rad
        if near(design.theta_nl_rad, lo) or near(design.theta_nl_rad, hi):
            flags.append("theta_nl at a bound")
    if spec.series_spring and fixed.get("k_s") is None:
        at_bounds("k_s", design.k_s, bounds.k_s)
    if gear_ratio is not None and bounds.gear_ratio is not None and bounds.gear_ratio[0] < bounds.gear_ratio[1]:
        at_bounds("gear ratio", gear_ratio, bounds.gear_ratio)
    return tuple(flags)


def _result(problem, task, topology, design, objective, limits, rigid_value, solver_info, on_bound=(),
            gear_ratio=None, gear_scan=()):
    if gear_ratio is not None:
        problem = problem.replace(gear_ratio=gear_ratio)
    ev = evaluate(design, task, problem)
    value = ev.metrics[OBJECTIVES[objective]]
    nat = natural.natural_frequencies(
        problem, task.offset_rad,
        k_p=None if TOPOLOGY[topology].series_spring and not TOPOLOGY[topology].parallel_spring else design.k_p,
        k_s=design.k_s if TOPOLOGY[topology].series_spring else None)
    ratio = value / rigid_value if rigid_value else None
    return TopologyDesign(topology, design, objective, value, ev.metrics, ratio, nat, solver_info,
                          tuple(on_bound), tuple(limits.violations(ev.metrics)), gear_ratio, tuple(gear_scan))


def optimise_topology(task: Trajectory, topology: str, problem: Problem, objective: str = "energy_elec",
                      bounds: Bounds = Bounds(), fixed: dict | None = None, limits: Limits = Limits(),
                      rigid_value: float | None = None, starts: list | None = None,
                      predictors: list | None = None) -> TopologyDesign:
    """Best design of one topology (see the module doc for the strategy). ``starts``: extra starts in
    model variables (k_p, m_p, c_s); ``predictors``: neighbouring tasks' optima to continue from
    (``optimise_design``)."""
    fixed = fixed or {}
    opt = optimise_design(task, topology, problem, objective, bounds, fixed, limits, starts, predictors)
    result = _result(problem, task, topology, opt.design, objective, limits, rigid_value, opt.solver,
                     bound_flags(topology, opt.design, bounds, fixed, opt.gear_ratio), opt.gear_ratio,
                     opt.gear_scan)
    if rigid_value and abs(result.fun) <= NEAR_ZERO_REL * abs(rigid_value) and POLISH_EFFORT[topology][2]:
        # an objective near zero is a cone there (e.g. the RMS current of a loss-free actuator at
        # resonance): the capped polish leaves it relative steps of 1e-3 away, so walk on
        opt = optimise_design(task, topology, problem, objective, bounds, fixed, limits, starts, predictors, True)
        result = _result(problem, task, topology, opt.design, objective, limits, rigid_value, opt.solver,
                         bound_flags(topology, opt.design, bounds, fixed, opt.gear_ratio), opt.gear_ratio,
                         opt.gear_scan)
    if not result.solver.success and rigid_value and abs(result.fun) <= DEGENERATE_REL * abs(rigid_value):
        # every objective is ≥ 0, so a zero one is the optimum; IPOPT stalls there (e.g. the RMS
        # current's square root has no derivative at zero) and reports a failure
        result = replace(result, solver=replace(
            result.solver, status="optimal", success=True,
            message=f"degenerate optimum: the objective is zero to {DEGENERATE_REL:g} of the rigid "
                    f"actuator's (IPOPT stopped with {result.solver.status})"))
    return result


@dataclass(frozen=True)
class Optimum:
    """What ``optimise_design`` finds (no metrics)."""

    design: Design
    solver: SolverInfo
    variables: np.ndarray = field(repr=False)  # the model's (k_p, m_p, c_s[, n])
    gear_ratio: float | None = None            # the optimal n when it is a design variable
    gear_scan: tuple = ()                      # ((n, objective of the best springs at that n), ...)


def optimise_design(task, topology: str, problem: Problem, objective: str = "energy_elec",
                    bounds: Bounds = Bounds(), fixed: dict | None = None, limits: Limits = Limits(),
                    starts: list | None = None, predictors: list | None = None,
                    full_polish: bool = False) -> Optimum:
    """The optimal design of one topology and what the solver did: for one task (a Trajectory) or
    for the weighted objective of a TaskSet, limits held on every task (see ``optimise_topology`` and
    taskset_design for the results around it). With ``bounds.gear_ratio`` the gear ratio is optimised
    too: the best springs at each n of a log scan of the range, then all variables together from the
    best of them.

    ``predictors`` (model variables, e.g. the optima of a map's neighbouring cells, extrapolated):
    continuation as predictor–corrector. They are evaluated with the default starts in one exact
    batch; when one of them is the best, the smooth NLP is skipped and the exact polish starts from
    it (the default starts are the guard: a better basin elsewhere shows in their exact values).
    Otherwise they are starts like the others."""
    fixed = fixed or {}
    t0 = time.perf_counter()
    lower, upper, theta_range = _variable_box(topology, bounds, fixed)
    if lower.size == 4 and lower[3] < upper[3]:
        return _optimise_with_gear(task, topology, problem, objective, bounds, fixed, limits,
                                   list(starts or []) + list(predictors or []), t0, (lower, upper, theta_range))
    gear_ratio = float(lower[3]) if lower.size == 4 else None
    if not TOPOLOGY[topology].springs:
        return Optimum(Design("rigid"), SolverInfo("fixed", True, 0, time.perf_counter() - t0,
                                                   message="nothing to optimise"), lower, gear_ratio)
    tail = [] if gear_ratio is None else [gear_ratio]  # the fixed n of every start
    candidates = [np.concatenate([np.asarray(c, float)[:3], tail]) for c in (starts or [])]
    candidates += _default_starts(problem, task, topology, objective, lower, upper, theta_range)
    predicted = [np.concatenate([np.asarray(c, float)[:3], tail]) for c in (predictors or [])]
    run = _Run(full_polish=full_polish)
    x = _optimise_box(problem, task, topology, objective, limits, lower, upper, theta_range, candidates, run,
                      predicted)
    return Optimum(Design.from_model_variables(topology, *x[:3]), _solver_info(topology, run, t0), x, gear_ratio)


#: Gear ratios of the scan that starts the joint optimisation of springs and n (log-spaced over the range).
GEAR_SCAN_POINTS = 7


def _optimise_with_gear(task, topology, problem, objective, bounds, fixed, limits, starts, t0, box) -> Optimum:
    """Springs and gear ratio together: the optimal springs at each n of a log scan over the range
    (each scan point warm-started from the one before), then all variables from the best two."""
    lo, hi = bounds.gear_ratio
    ratios = set(np.geomspace(lo, hi, GEAR_SCAN_POINTS).tolist())
    if lo <= problem.gear_ratio <= hi:
        ratios.add(problem.gear_ratio)
    scan, previous = [], []
    iterations = 0
    for n in sorted(ratios):
        with warnings.catch_warnings():  # a failed scan point is only a start
            warnings.simplefilter("ignore", SolverWarning)
            opt = optimise_design(task, topology, problem, objective, replace(bounds, gear_ratio=(n, n)),
                                  fixed, limits, list(starts or []) + previous)
        iterations += opt.solver.iterations
        previous = [opt.variables[:3]]
        scan.append((n, _exact_objective(problem, task, topology, objective, opt.variables, limits), opt))
    best = sorted(scan, key=lambda item: item[1])[:2]
    run = _Run(iterations=iterations)
    x = _optimise_box(problem, task, topology, objective, limits, *box, [opt.variables for _, _, opt in best], run)
    return Optimum(Design.from_model_variables(topology, *x[:3]), _solver_info(topology, run, t0), x, float(x[3]),
                   tuple((n, value) for n, value, _ in scan))


def _optimise_box(problem, task, topology, objective, limits, lower, upper, theta_range, candidates, run,
                  predicted=()):
    """The best variables in the box from the candidate starts: the best starts by exact value through
    the smooth continuation, then the exact polish; never worse than the best start. When one of the
    ``predicted`` points is better than every candidate, only the exact polish runs, from it."""
    if predicted and topology not in PREDICTOR_CORRECTOR:
        candidates, predicted = list(predicted) + list(candidates), ()  # plain starts
    if predicted:
        predicted = _dedupe([_clip_start(c, lower, upper, theta_range) for c in predicted])
        points = predicted + [_clip_start(c, lower, upper, theta_range) for c in candidates]
        values = _exact_objective_batch(problem, task, topology, objective, np.array(points).T, limits)
        best = int(np.argmin(values))
        if best < len(predicted) and math.isfinite(values[best]):
            x = _polish_exact(problem, task, topology, objective, limits, lower, upper, theta_range,
                              predicted[best], run)
            if not run.capped:  # converged near the predictor: the corrector is done
                run.continued = True
                return x
            predicted = [x] + predicted  # still moving (e.g. onto a bound): the full way, from here too
        candidates = predicted + list(candidates)
    scale, power_scale = 0.0, []
    for trajectory, weight in members(task):
        rigid_metrics = evaluate(Design("rigid"), trajectory, problem).metrics
        scale += weight * rigid_metrics[OBJECTIVES[objective]]
        power_scale.append(max(rigid_metrics["peak_mech_power_W"], 1e-9))
    scale = max(scale, 1e-9)
    candidates = _dedupe([_clip_start(c, lower, upper, theta_range) for c in candidates])
    candidates, start_values = _best_starts(problem, task, topology, objective, candidates,
                                            MAX_STARTS[topology], limits)
    smooth = _solve_smooth(problem, task, topology, objective, limits, lower, upper, theta_range,
                           candidates, scale, power_scale, run)
    x = _polish_exact(problem, task, topology, objective, limits, lower, upper, theta_range,
                      smooth.variables, run)
    if _exact_objective(problem, task, topology, objective, x, limits) > start_values[0]:
        # IPOPT left the best start's basin for a worse one: polish the start itself instead, so the
        # result is never worse than a start (the SPEA is then never worse than the SEA it started from)
        x = _polish_exact(problem, task, topology, objective, limits, lower, upper, theta_range,
                          candidates[0], run)
    return x


def _solver_info(topology: str, run: _Run, t0: float) -> SolverInfo:
    status = "optimal" if run.success else run.status
    message = "" if run.success else f"IPOPT: {run.status}; the last iterate is kept"
    if not run.success:
        warnings.warn(f"{topology}: {message}", SolverWarning, stacklevel=4)
    return SolverInfo(status, run.success, run.iterations, time.perf_counter() - t0, run.starts,
                      run.polished, message, run.continued)


def _default_starts(problem, task, topology, objective, lower, upper, theta_range) -> list:
    """Starts in (k_p, m_p, c_s[, n]): the convex surrogates, the paper's rules and the exact k_s scan
    (for a task set: the weighted surrogates and scan, the rules of its heaviest task), at the fixed
    gear ratio of the box when n is a variable."""
    if lower.size == 4:
        tail = [lower[3]]
        rule_problem = problem.replace(gear_ratio=float(lower[3]))
    else:
        tail, rule_problem = [], problem
    rules = tuning_rule_designs(task.heaviest if isinstance(task, TaskSet) else task, rule_problem)
    starts = []
    spec = TOPOLOGY[topology]
    if spec.parallel_spring:
        starts.append(_pea_surrogate_start(problem, task, lower, upper, theta_range))
        if rules["pea"] is not None:
            starts.append(rules["pea"].model_variables())
    if spec.series_spring:
        seeds = _scan_starts(problem, task, objective, lower, upper, keep=1)
        c_anti = rules["sea"].model_variables()[2] if rules["sea"] is not None else seeds[0][2]
        seeds.append(_sea_surrogate_start(problem, task, float(np.clip(c_anti, lower[2], upper[2])), tail))
        if not spec.parallel_spring:
            starts += seeds
        else:  # each parallel start with the best series seed, and the series seeds alone
            starts = [np.array([c[0], c[1], seeds[0][2]]) for c in starts] + seeds
    return [np.concatenate([np.asarray(c, float)[:3], tail]) for c in starts]


def _best_starts(problem, task, topology, objective, starts, keep, limits):
    """The ``keep`` starts with the lowest exact objective (one batched evaluation), best first, and
    their values (+inf where a limit breaks)."""
    values = _exact_objective_batch(problem, task, topology, objective, np.array(starts).T, limits)
    order = np.argsort(values, kind="stable")[:keep]
    return [starts[i] for i in order], values[order]


def _dedupe(points, rtol=1e-3):
    out = []
    for p in points:
        if all(np.linalg.norm(p - q) > rtol * (1 + np.linalg.norm(q)) for q in out):
            out.append(p)
    return out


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


def check_topologies(topologies) -> tuple[str, ...]:
    """A topology name or a sequence of them, checked; at least one."""
    if isinstance(topologies, str):
        topologies = (topologies,)
    topologies = tuple(check_topology(t) for t in topologies)
    if not topologies:
        raise SpringOptError("no topology to design")
    return topologies


def validated_fixed(fixed: dict | None) -> dict:
    """The fixed values given (None entries dropped), checked: k_p ≥ 0, θ_nl finite, k_s > 0."""
    fixed = {k: v for k, v in (fixed or {}).items() if v is not None}
    for key, value in fixed.items():
        if key not in ("k_p", "theta_nl_rad", "k_s"):
            raise SpringOptError(f"cannot fix '{key}' (k_p, theta_nl_rad or k_s)")
        if isinstance(value, bool) or not isinstance(value, (int, float, np.floating, np.integer)) \
                or not math.isfinite(value):
            raise SpringOptError(f"a fixed {key} must be a finite number, got {value!r}")
    if fixed.get("k_s") is not None and not fixed["k_s"] > 0:
        raise SpringOptError("a fixed k_s must be positive")
    if fixed.get("k_p") is not None and not fixed["k_p"] >= 0:
        raise SpringOptError("a fixed k_p must not be negative")
    return fixed


def design_arguments(problem, objective, topologies, bounds, fixed, limits):
    """The arguments of design() (and of taskset_design.design_task_set) checked and with their
    defaults: (problem, topologies, bounds, fixed, limits)."""
    check_objective(objective)
    return (load_problem(problem), check_topologies(topologies), bounds or Bounds(), validated_fixed(fixed),
            limits or Limits())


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


def design(task: Trajectory, problem=None, topologies=TOPOLOGIES, objective: str = "energy_elec",
           bounds: Bounds | None = None, fixed: dict | None = None, limits: Limits | None = None) -> DesignStudy:
    """Optimal spring per topology for one task, and the paper's tuning rules beside them.

    ``fixed``: values held, by name ``k_p``, ``theta_nl_rad``, ``k_s`` (applied to the topologies that
    have them). ``limits``: optional actuator limits (objectives.Limits).
    """
    problem, topologies, bounds, fixed, limits = design_arguments(problem, objective, topologies, bounds, fixed,
                                                                  limits)
    rigid_value = evaluate(Design("rigid"), task, problem).metrics[OBJECTIVES[objective]]
    designs = {}
    for t in sorted(topologies, key=lambda name: name == "spea"):  # SPEA last: it starts from PEA, SEA
        starts = None
        if t == "spea":
            starts = spea_starts(designs, bounds)
        designs[t] = optimise_topology(task, t, problem, objective, bounds, fixed, limits, rigid_value, starts)
    designs = {t: designs[t] for t in topologies}
    rules = {f"{t}_rule": _result(problem, task, t, d, objective, limits, rigid_value,
                                  SolverInfo("rule", True, 0, 0.0, message="paper's tuning rule"))
             for t, d in tuning_rule_designs(task, problem).items() if d is not None}
    return DesignStudy(task, problem, objective, designs, rules, limits)
