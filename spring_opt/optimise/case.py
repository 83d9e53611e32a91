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
from dataclasses import dataclass, field, replace

import casadi as ca
import numpy as np

from ..errors import SpringOptError, check_number
from ..model import buffered
from ..model.period import (
    batched_period,
    design_split_period,
    exact_samples,
    interpreted_function,
    kernel_period,
    rows_read,
    split_function,
)
from ..model.problem import Problem
from ..model.topology import TOPOLOGY_SPECS
from ..model.trajectory import Trajectory
from ..model.variables import MODEL_VARIABLES, Layout
from ..model.vectorised import BatchedPeriod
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
    under ``limits``, over the box of ``bounds`` with the ``fixed`` values (by name k_p, theta_nl_rad,
    k_s) held.

    Derived: ``layout``, the design vector's names (variables.py: k_p, m_p = k_p θ_nl, c_s = 1/k_s, and
    the gear ratio n where ``bounds.gear_ratio`` makes it a variable); ``lower`` ≤ x ≤ ``upper`` on it,
    fixed values as lower = upper; and ``theta_range`` = (θ_lo, θ_hi) [rad], the cone
    θ_lo k_p ≤ m_p ≤ θ_hi k_p."""

    problem: Problem
    task: Trajectory | TaskSet
    topology: str
    objective: str = "energy_elec"
    limits: Limits = Limits()
    bounds: Bounds = Bounds()
    fixed: dict = field(default_factory=dict)
    layout: Layout = field(init=False)
    lower: np.ndarray = field(init=False, repr=False)
    upper: np.ndarray = field(init=False, repr=False)
    theta_range: np.ndarray = field(init=False, repr=False)

    def __post_init__(self):
        layout = TOPOLOGY_SPECS[self.topology].layout(gear=self.bounds.gear_ratio is not None)
        lower, upper, theta_range = _variable_box(layout, self.bounds, self.fixed)
        for name, value in (("layout", layout), ("lower", lower), ("upper", upper), ("theta_range", theta_range)):
            object.__setattr__(self, name, value)

    def with_gear_ratio(self, gear_ratio: float) -> Case:
        """The same search at the fixed gear ratio ``gear_ratio`` (still a variable of the layout)."""
        return replace(self, bounds=replace(self.bounds, gear_ratio=(gear_ratio, gear_ratio)))

    @property
    def free(self) -> np.ndarray:
        """Indices of the variables the search moves."""
        return np.flatnonzero(self.lower < self.upper)

    def is_free(self, name: str) -> bool:
        """Whether the search moves variable ``name``."""
        return name in self.layout.names and self.lower[self.layout.index(name)] < self.upper[self.layout.index(name)]

    @property
    def gear_ratio(self) -> float | None:
        """The gear ratio of the box's lower end where it is a variable (its value where fixed), else None."""
        return float(self.lower[self.layout.index("gear_ratio")]) if self.layout.gear else None

    def point(self, model_variables=None, **values) -> np.ndarray:
        """A design vector from model variables (the MODEL_VARIABLES vector a Design gives, or by name),
        the gear ratio at the box's lower end where it is a variable (its fixed value when fixed)."""
        named = dict(zip(MODEL_VARIABLES, np.asarray(model_variables, float), strict=True)) if model_variables is not None else {}
        named.update(values)
        if self.layout.gear:
            named.setdefault("gear_ratio", self.gear_ratio)
        return self.layout.vector(named)

    def clip(self, x) -> np.ndarray:
        """``x`` moved into the box, m_p into the θ_nl cone of its k_p; ``x`` may be one point or rows
        of points."""
        x = np.clip(np.asarray(x, float), self.lower, self.upper)
        k, m = self.layout.index("k_p"), self.layout.index("m_p")
        x[..., m] = np.clip(x[..., m], self.theta_range[0] * x[..., k], self.theta_range[1] * x[..., k])
        return x

    def values(self, variables: np.ndarray) -> np.ndarray:
        """Exact objective of each column of a (layout size)×M array of design vectors."""
        return exact_objective_batch(self.problem, self.task, self.topology, self.objective, variables,
                                     self.limits, self.layout.gear)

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


def _variable_box(layout: Layout, bounds: Bounds, fixed: dict):
    """Bounds on the design vector of ``layout`` and the θ_nl range, with fixed values as lbx = ubx;
    the variables a topology lacks are held at 0."""
    k_lo, k_hi = bounds.k_p if fixed.get("k_p") is None else (fixed["k_p"],) * 2
    th_lo, th_hi = bounds.theta_nl_rad if fixed.get("theta_nl_rad") is None else (fixed["theta_nl_rad"],) * 2
    ks_lo, ks_hi = bounds.k_s if fixed.get("k_s") is None else (fixed["k_s"],) * 2
    if "k_p" not in layout:
        k_lo = k_hi = 0.0
    lower = {"k_p": k_lo, "m_p": min(th_lo * k_lo, th_lo * k_hi)}
    upper = {"k_p": k_hi, "m_p": max(th_hi * k_lo, th_hi * k_hi)}
    if "c_s" in layout:
        lower["c_s"], upper["c_s"] = 1.0 / ks_hi, 1.0 / ks_lo
    if layout.gear:
        lower["gear_ratio"], upper["gear_ratio"] = bounds.gear_ratio
    return layout.vector(lower), layout.vector(upper), np.array([th_lo, th_hi])


def objective_expressions(problem: Problem, topology: str, objective: str, harmonics: int,
                          limit_kinds: tuple[str, ...] = (), gear: bool = False,
                          n_samples: int | None = None) -> ca.Function:
    """The exact objective metric, then the metrics of the given limits, with the topology's absent
    variables folded away, for one design: a kernel-form MX Function (model/period.py) of
    (trajectory, variables, problem), ``problem`` the PROBLEM_FIELDS vector, so that one build and one
    compiled library serve every problem; only ``problem.sea_reversal`` is read. ``gear``: the gear
    ratio is a fourth variable. ``n_samples``: per period (default ``exact_samples``; select's screen
    takes fewer)."""
    return _objective_kernel(problem.sea_reversal, topology, objective, harmonics, tuple(limit_kinds), gear,
                             n_samples or exact_samples(harmonics))


def _objective_rows(objective: str, limit_kinds: tuple[str, ...], layout: Layout):
    """``rows(sym)``: the objective's exact metric, then the metrics of the limits, of a SymbolicPeriod."""

    def rows(sym):
        return [sym.metrics[OBJECTIVES[objective].metric]] + [limit_metric(k, sym, layout) for k in limit_kinds]

    return rows


@functools.lru_cache(maxsize=64)
def _objective_kernel(sea_reversal: str, topology: str, objective: str, harmonics: int,
                      limit_kinds: tuple[str, ...], gear: bool, n_samples: int) -> ca.Function:
    layout = TOPOLOGY_SPECS[topology].layout(gear)
    rows = _objective_rows(objective, limit_kinds, layout)
    sym = kernel_period(harmonics, n_samples, False, layout, sea_reversal,  # only the rows it reads
                        rows_read(rows, harmonics, False, layout, sea_reversal))
    return ca.Function("objective", [sym.trajectory, sym.variables, sym.problem], [ca.vertcat(*rows(sym))],
                       ["trajectory", "variables", "problem"], ["objective"])


def objective_split(problem: Problem, topology: str, objective: str, harmonics: int, limit_kinds: tuple[str, ...] = (),
                    gear: bool = False) -> tuple[ca.Function, ca.Function]:
    """``objective_expressions`` split for a batch of designs (period.design_split_period): (common,
    design), ``common(trajectory, problem)`` the values no design variable enters, at every sample,
    and ``design(trajectory, variables, common, problem)`` the objective and limit rows of one design.
    What the compile cache compiles for the objective: a batch of ten PEA designs ran 1.6× faster than
    on the whole kernel compiled, of 29 SEA designs 1.4× (2026-12-21, docs/map.md)."""
    return _objective_split(problem.sea_reversal, topology, objective, harmonics, tuple(limit_kinds), gear,
                            exact_samples(harmonics))


@functools.lru_cache(maxsize=64)
def _objective_split(sea_reversal: str, topology: str, objective: str, harmonics: int, limit_kinds: tuple[str, ...],
                     gear: bool, n_samples: int) -> tuple[ca.Function, ca.Function]:
    layout = TOPOLOGY_SPECS[topology].layout(gear)
    rows = _objective_rows(objective, limit_kinds, layout)
    common, sym, common_symbol = design_split_period(harmonics, n_samples, layout, sea_reversal,
                                                     rows_read(rows, harmonics, False, layout, sea_reversal))
    design = ca.Function("objective", [sym.trajectory, sym.variables, common_symbol, sym.problem],
                         [ca.vertcat(*rows(sym))], ["trajectory", "variables", "common", "problem"], ["objective"])
    return common, design


def objective_split_identities(problem, topology, objective, harmonics, limit_kinds, gear=False) -> tuple[str, str]:
    """The compile cache's keys of ``objective_split``'s two Functions (``objective_identity``'s, each
    part named)."""
    identity = objective_identity(problem, topology, objective, harmonics, limit_kinds, gear)
    return f"{identity} common", f"{identity} design"


@functools.lru_cache(maxsize=64)
def _objective_batched(sea_reversal: str, topology: str, objective: str, harmonics: int,
                       limit_kinds: tuple[str, ...], gear: bool, n_samples: int) -> BatchedPeriod | None:
    """``_objective_kernel`` as a vectorised.BatchedPeriod, inputs (trajectory, variables, problem):
    how a batch runs where no library is compiled (None: a kernel it cannot run; the Function then)."""
    layout = TOPOLOGY_SPECS[topology].layout(gear)
    rows = _objective_rows(objective, limit_kinds, layout)
    return batched_period(harmonics, n_samples, layout, sea_reversal,
                          rows_read(rows, harmonics, False, layout, sea_reversal), rows)


@functools.lru_cache(maxsize=64)
def objective_function(problem: Problem, topology: str, objective: str, harmonics: int,
                       limit_kinds: tuple[str, ...] = (), batch: int = 1, gear: bool = False):
    """The objective and limit rows of ``problem``, inputs (trajectory, variables), mapped over
    ``batch`` designs (columns of ``variables``): ``objective_split``'s pair compiled where the cache
    holds both libraries (compiled.py), the common values once for the batch, the problem's values
    bound in; else, a callable of the same inputs and output (for buffered.call) that runs the
    per-sample arithmetic of the whole batch at once by NumPy (vectorised.BatchedPeriod). What the
    scan, the start selection and the polish call many times."""
    compiled_pair = split_function(lambda: objective_split(problem, topology, objective, harmonics, limit_kinds, gear),
                                   objective_split_identities(problem, topology, objective, harmonics, limit_kinds,
                                                              gear), problem, batch)
    if compiled_pair is not None:
        return compiled_pair
    return interpreted_function(lambda: objective_expressions(problem, topology, objective, harmonics, limit_kinds,
                                                              gear),
                                lambda: _objective_batched(problem.sea_reversal, topology, objective, harmonics,
                                                           tuple(limit_kinds), gear, exact_samples(harmonics)),
                                problem, batch)


def objective_identity(problem, topology, objective, harmonics, limit_kinds, gear=False, n_samples=None) -> str:
    """What ``objective_expressions`` builds from, as text: the compile cache's key (compiled.py). Not
    the problem's values (an input), only its structural reading ``sea_reversal``."""
    layout = TOPOLOGY_SPECS[topology].layout(gear)
    return repr(("objective", problem.sea_reversal, topology, layout.key, objective, harmonics,
                 tuple(limit_kinds), n_samples or exact_samples(harmonics)))


def exact_objective_batch(problem, task, topology, objective, variables: np.ndarray,
                          limits: Limits = Limits(), gear: bool = False) -> np.ndarray:
    """Exact objective for a batch of design vectors (columns; the topology's layout, with the gear
    ratio where ``gear``): one mapped call per task, weighted over a task set's tasks; +inf where a
    limit breaks on any task."""
    values = np.zeros(variables.shape[1])
    for trajectory, weight in members(task):
        fn = objective_function(problem, topology, objective, trajectory.harmonics, limits.active,
                                variables.shape[1], gear)
        (out,) = buffered.call(fn, trajectory.parameters(), variables)
        out = out.reshape(1 + len(limits.active), -1)
        values += weight * out[0]
        for row, kind in zip(out[1:], limits.active, strict=True):
            values[row > getattr(limits, kind) * (1 + LIMIT_RTOL)] = np.inf
    return values


def weighted_derivatives(function_for, task, x) -> tuple[np.ndarray, np.ndarray]:
    """Gradient and Hessian at ``x``, weighted over a task set's tasks, of the (value, gradient, Hessian)
    Functions ``function_for(harmonics)`` gives (one task: its own)."""
    size = len(x)
    g, h = np.zeros(size), np.zeros((size, size))
    for trajectory, weight in members(task):
        _, grad, hess = buffered.call(function_for(trajectory.harmonics), trajectory.parameters(), x)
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
