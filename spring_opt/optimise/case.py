"""One topology's design search as a frozen object (``Case``), and the exact objective it is judged by.

A case is what every step of the optimiser (starts.py, the smooth NLP, polish.py) shares: the problem,
the task (a Trajectory or a TaskSet), the topology, the objective, the limits and the box of the model
variables (k_p, m_p = k_p θ_nl, c_s = 1/k_s[, n]) with the θ_nl range. Its exact values are one mapped
CasADi call per task (compiled.py compiles the Function when the cache holds it), +inf where a limit
breaks; docs/model.md defines the model, docs/design.md the search.
"""

from __future__ import annotations

import functools
import math
from dataclasses import dataclass

import casadi as ca
import numpy as np

from ..errors import SpringOptError, check_number
from ..model import buffered, compiled
from ..model.period import exact_samples, symbolic_period, variable_structure
from ..model.problem import Problem
from ..model.topology import TOPOLOGY
from ..model.trajectory import Trajectory
from ..tasks.taskset import TaskSet, members
from .nlp import limit_metric
from .objectives import OBJECTIVES, Limits

#: Relative slack on a limit in the exact polish (the same as the infeasibility report's).
LIMIT_RTOL = 1e-3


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
            for value in (lo, hi):
                check_number(value, f"bounds of {name}")
            if lo > hi:
                raise SpringOptError(f"bounds of {name} must be finite with low <= high, got {lo}:{hi}")
        check_number(self.k_p[0], "k_p bounds", "nonneg")
        check_number(self.k_s[0], "k_s bounds", "positive")
        if self.gear_ratio is not None:
            check_number(self.gear_ratio[0], "gear ratio bounds", "positive")


@dataclass(frozen=True, eq=False)
class Case:
    """One topology's search: the exact ``objective`` of ``topology`` for ``task`` on ``problem``
    under ``limits``, over the box ``lower`` ≤ (k_p, m_p, c_s[, n]) ≤ ``upper`` with
    θ_lo k_p ≤ m_p ≤ θ_hi k_p, ``theta_range`` = (θ_lo, θ_hi) [rad]. Fixed values are lower = upper;
    a fourth variable is the gear ratio."""

    problem: Problem
    task: Trajectory | TaskSet
    topology: str
    objective: str
    limits: Limits
    lower: np.ndarray
    upper: np.ndarray
    theta_range: np.ndarray

    @classmethod
    def in_bounds(cls, problem, task, topology, objective, limits, bounds: Bounds, fixed: dict) -> Case:
        """The case of ``bounds`` with the ``fixed`` values (by name k_p, theta_nl_rad, k_s) held."""
        lower, upper, theta_range = _variable_box(topology, bounds, fixed)
        return cls(problem, task, topology, objective, limits, lower, upper, theta_range)

    @property
    def free(self) -> np.ndarray:
        """Indices of the variables the search moves."""
        return np.flatnonzero(self.lower < self.upper)

    @property
    def gear(self) -> bool:
        """Whether the gear ratio is a (fourth) variable, fixed or free."""
        return self.lower.size == 4

    def clip(self, x) -> np.ndarray:
        """``x`` moved into the box, m_p into the θ_nl cone of its k_p; ``x`` may be one point or rows
        of points."""
        x = np.clip(np.asarray(x, float), self.lower, self.upper)
        x[..., 1] = np.clip(x[..., 1], self.theta_range[0] * x[..., 0], self.theta_range[1] * x[..., 0])
        return x

    def values(self, variables: np.ndarray) -> np.ndarray:
        """Exact objective of each column of a 3×M (4×M) array of model variables."""
        return exact_objective_batch(self.problem, self.task, self.topology, self.objective, variables,
                                     self.limits)

    def value(self, x) -> float:
        return float(self.values(np.asarray(x, float).reshape(-1, 1))[0])


@dataclass
class SearchLog:
    """What the search of one case did so far (filled in by its steps, read by the SolverInfo)."""

    iterations: int = 0      # IPOPT iterations over all starts and stages
    starts: int = 0          # IPOPT starts
    status: str = ""         # IPOPT's status of the smooth optimum kept
    success: bool = True
    polished: bool = False   # the exact polish improved on its start
    continued: bool = False  # the polish started from a predictor, without the smooth NLP
    capped: bool = False     # the last compass search stopped at its iteration cap, still moving
    full_polish: bool = False  # polish.NEAR_ZERO_EFFORT whatever the topology (near-zero objectives)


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


@functools.lru_cache(maxsize=64)
def objective_expressions(problem: Problem, topology: str, objective: str, harmonics: int,
                          limit_kinds: tuple[str, ...] = (), gear: bool = False) -> ca.Function:
    """The exact objective metric, then the metrics of the given limits, with the topology's absent
    variables folded away, for one design (an SX Function). ``gear``: the gear ratio is a fourth
    variable."""
    structure = variable_structure(topology, gear)
    sym = symbolic_period(problem, harmonics, exact_samples(harmonics), smooth=False, structure=structure)
    outputs = [sym.metrics[OBJECTIVES[objective]]] + [limit_metric(k, sym, structure) for k in limit_kinds]
    return ca.Function("objective", [sym.trajectory, sym.variables], [ca.vertcat(*outputs)])


@functools.lru_cache(maxsize=64)
def objective_function(problem: Problem, topology: str, objective: str, harmonics: int,
                       limit_kinds: tuple[str, ...] = (), batch: int = 1, gear: bool = False):
    """``objective_expressions`` mapped over ``batch`` designs, compiled when the cache holds it
    (compiled.py): what the scan, the start selection and the polish call many times."""
    if batch > 1:  # the trajectory (input 0) is shared by the batch's designs, not repeated
        return objective_function(problem, topology, objective, harmonics, limit_kinds, 1, gear).map(
            f"map{batch}", "serial", batch, [0], [])
    return compiled.lookup(objective_expressions(problem, topology, objective, harmonics, limit_kinds, gear),
                           objective_identity(problem, topology, objective, harmonics, limit_kinds, gear))


def objective_identity(problem, topology, objective, harmonics, limit_kinds, gear=False) -> str:
    """What ``objective_expressions`` builds from, as text: the compile cache's key (compiled.py)."""
    return repr(("objective", problem, topology, objective, harmonics, tuple(limit_kinds), gear))


def exact_objective_batch(problem, task, topology, objective, variables: np.ndarray,
                          limits: Limits = Limits()) -> np.ndarray:
    """Exact objective for a 3×M (or 4×M with the gear ratio) batch of model variables (one mapped call
    per task; weighted over a task set's tasks); +inf where a limit breaks on any task."""
    values = np.zeros(variables.shape[1])
    for trajectory, weight in members(task):
        fn = objective_function(problem, topology, objective, trajectory.harmonics, limits.active,
                                variables.shape[1], variables.shape[0] == 4)
        (out,) = buffered.call(fn, trajectory.parameters(), variables)
        out = out.reshape(1 + len(limits.active), -1)
        values += weight * out[0]
        for row, kind in zip(out[1:], limits.active):
            values[row > getattr(limits, kind) * (1 + LIMIT_RTOL)] = np.inf
    return values


def weighted_derivatives(function_for, task, x) -> tuple[np.ndarray, np.ndarray]:
    """Gradient and Hessian at ``x``, weighted over a task set's tasks, of the (value, gradient, Hessian)
    Functions ``function_for(harmonics, gear)`` gives (one task: its own)."""
    size = len(x)
    g, h = np.zeros(size), np.zeros((size, size))
    for trajectory, weight in members(task):
        _, grad, hess = buffered.call(function_for(trajectory.harmonics, size == 4), trajectory.parameters(), x)
        g += weight * grad.ravel()
        h += weight * hess
    return g, h


def dedupe(points, rtol=1e-3) -> list:
    """``points`` without those within ``rtol`` (relative) of an earlier one."""
    out = []
    for p in points:
        if all(np.linalg.norm(p - q) > rtol * (1 + np.linalg.norm(q)) for q in out):
            out.append(p)
    return out
