"""Choose the motor and gearhead too: rank a catalogue's pairs, each with its optimal spring.

For a task, every compatible motor–gearhead pair of a catalogue (catalogue.py) and every topology gets
the spring that minimises the objective, and the pair is rated at that design on the exact model
(docs/select.md):

1. **Screen** every pair in one batched CasADi call per step, on one model build whose motor and
   gearbox values are inputs (``screen_metrics``, ``screen_objective``: compiled kernel libraries,
   started before anything evaluates and taken over by each batch once they land; the unrolled form
   interpreted until then): the rigid drive directly; the PEA by exact Newton steps in (k_p, m_p) from
   the load problem's optimum; the SEA by a log-spaced scan of k_s and two zooms, at half the exact
   model's samples. Each screened value is the energy of a real design.
2. **Prune safely** (energy objectives, ``quasi_static`` reading, where the net energy is the sum of
   the dissipations): a pair whose lower bound (``energy_lower_bound``) exceeds the (``top`` + 5)-th
   best screened value of a design that surely meets every rating cannot enter the ranking and is not
   screened.
3. **Design** the best screened candidates with ``optimise.optimise_topology`` on the pair's own problem
   (the screened design as one more start, so never worse), and **rate** them: supply voltage, motor
   speed, winding temperature, gearhead continuous and intermittent torque, stall torque.
"""

from __future__ import annotations

import functools
import math
import time
import warnings
from dataclasses import dataclass, field

import casadi as ca
import numpy as np

from .. import validate
from ..errors import SpringOptError, check_number
from ..executors import watched_result
from ..model import compiled
from ..model.checks import check_task
from ..model.metrics import METRIC_NAMES, named_rows
from ..model.period import (
    DRIVE_FIELDS,
    FULL_LAYOUT,
    bind_problem,
    exact_samples,
    library_function,
    period_expressions,
    period_identity,
    symbolic_period,
    time_series,
    unrolled_expressions,
)
from ..model.problem import RANGES, Problem, load_problem
from ..model.thermal import DEFAULT_AMBIENT_C, HotWinding, check_temperature_C, hot_winding, winding_temperature_C
from ..model.topology import TOPOLOGY_SPECS, Design, check_topologies
from ..model.trajectory import Trajectory
from ..optimise.case import Case, objective_expressions, objective_identity
from ..optimise.design import (
    Bounds,
    TopologyDesign,
    compile_in_background,
    compiled_identities,
    optimise_topology,
    refresh_compiled,
)
from ..optimise.objectives import OBJECTIVES, Limits, check_objective
from ..optimise.tolerance import Tolerance, check_tolerance
from .catalogue import Catalogue, Gearhead, Motor, load_catalogue, rounded_mass_kg, rounded_price_usd

DEFAULT_MAX_WINDING_C = 125.0
#: Screening of the SEA: SEA_LOCAL_POINTS log-spaced k_s [N·m/rad] over ±SEA_LOCAL_DEX decades around
#: the load problem's own optimum (the SEA's optimal spring is set mostly by the link side), and
#: SEA_SCREEN_POINTS over the whole bounds where the best of those is on the window's edge; then two
#: zooms of SEA_ZOOM_POINTS over ±1 cell around the best point.
SEA_SCREEN_POINTS = 10
SEA_LOCAL_POINTS = 9
SEA_LOCAL_DEX = 0.25
SEA_ZOOM_POINTS = 7
PEA_NEWTON_STEPS = 5
#: Pairs per screening job at most (more jobs than workers, so that progress shows as they finish).
SCREEN_CHUNK = 1000
#: Samples per period of the screening: half the exact model's (its energies converge as 1/N², so they
#: are within ~3e-4 of the exact ones; the full designs use the exact model).
SCREEN_MIN_SAMPLES = 128
#: The bound's margin for what the sum of dissipations leaves out: the inductance term L∫I İ (measured
#: ≤ 2.9e-3 of the net energy over the catalogue's pairs, docs/model.md) and the quadrature's jump
#: correction.
LOWER_BOUND_MARGIN = 1e-2
#: Log-spaced cells of c_s = 1/k_s over the bounds on which the SEA's bound is taken.
LOWER_BOUND_CELLS = 400
#: Candidates designed in full beyond ``top``: screened values are within about 1e-3 of the optimum.
EXTRA_CANDIDATES = 5
#: At most this many candidates are designed in full (each builds the pair's own model), besides the
#: best rigid pairs, which are designed until one meets every rating (the "% rigid" reference).
MAX_DESIGNED = 200
#: The most entries ranked (``top``): each needs a full design, and EXTRA_CANDIDATES more are designed
#: to be sure of the order, all within MAX_DESIGNED. A larger ``top`` is capped, with a warning.
MAX_TOP = MAX_DESIGNED - EXTRA_CANDIDATES
#: Rigid pairs designed, once the ranking is full, in search of the best feasible rigid one: the
#: screening's order is the rigid designs' own (a rigid design has nothing to optimise), so the first
#: feasible one is found early unless every rigid pair breaks a rating.
RIGID_SEARCH = 50


def drive_fields(motor: Motor, gear: Gearhead) -> dict:
    """The Problem fields (model.DRIVE_FIELDS) a motor and a gearhead give; the no-load speed in rpm, as
    the problem file has it."""
    return {"gear_ratio": gear.ratio, "eta_tr": gear.efficiency, "J_tr_kg_m2": gear.J_tr_kg_m2,
            "J_m_kg_m2": motor.J_m_kg_m2, "k_t_Nm_A": motor.k_t_Nm_A, "R_ohm": motor.R_ohm, "L_H": motor.L_H,
            "I_nl_A": motor.I_nl_A, "omega_nl_rpm": motor.omega_nl_rad_s * 60.0 / (2.0 * math.pi)}


def pair_problem(load: Problem, motor: Motor, gear: Gearhead, supply_V: float | None = None) -> Problem:
    """The load's link side (mass, lever, shafts, friction) driven by this motor and gearhead, with the
    supply voltage given or the load's, and the motor's thermal resistances (a gearhead inertia listed
    as 0 becomes the least a problem accepts, model/problem.py RANGES)."""
    fields = drive_fields(motor, gear)
    fields["J_tr_kg_m2"] = max(fields["J_tr_kg_m2"], RANGES["J_tr_kg_m2"].low)
    return load.replace(name=f"{load.name}+{motor.part}+{gear.part}",
                        description=f"{motor.description} / {gear.description}",
                        U_supply_V=load.U_supply_V if supply_V is None else supply_V,
                        R_wh_K_W=motor.R_wh_K_W, R_ha_K_W=motor.R_ha_K_W, **fields)


def drive_matrix(load: Problem, pairs: list) -> np.ndarray:
    """DRIVE_FIELDS (rows) of each (Motor, Gearhead) pair (columns)."""
    columns = [[drive_fields(motor, gear)[name] for name in DRIVE_FIELDS] for motor, gear in pairs]
    return np.array(columns, float).T.reshape(len(DRIVE_FIELDS), len(pairs))


# --- results ---------------------------------------------------------------------------------------

@dataclass(frozen=True)
class Rated:
    """One pair and topology at its optimal spring, with its ratings."""

    motor: Motor
    gear: Gearhead
    result: TopologyDesign
    ratings: dict                 # winding_temp_C and the rated quantities, SI
    violations: tuple[str, ...]   # the ratings broken (rate()'s checks), with the values
    hot: HotWinding | None = None  # the design at its steady winding temperature (metrics at R(T_w))

    @property
    def topology(self) -> str:
        return self.result.topology

    @property
    def feasible(self) -> bool:
        return not self.violations and self.result.feasible

    @property
    def mass_kg(self) -> float | None:
        if self.motor.mass_kg is None or self.gear.mass_kg is None:
            return None
        return self.motor.mass_kg + self.gear.mass_kg

    @property
    def price_usd(self) -> float | None:
        if self.motor.price_usd is None or self.gear.price_usd is None:
            return None
        return self.motor.price_usd + self.gear.price_usd

    @property
    def on_bound(self) -> tuple[str, ...]:
        """The bounds of the search the design sits on (optimise.design.bound_flags)."""
        return self.result.on_bound

    def to_dict(self) -> dict:
        """JSON-ready: a runaway winding's temperature (inf) as None beside ``runaway`` True; the mass
        and price rounded (catalogue.rounded_mass_kg, rounded_price_usd)."""
        ratings = {k: (None if isinstance(v, float) and math.isinf(v) else v) for k, v in self.ratings.items()}
        return {"motor": self.motor.to_dict(), "gearhead": self.gear.to_dict(), "topology": self.topology,
                "design": self.result.design.to_dict(), "metrics": self.result.metrics,
                "ratings": ratings, "violations": list(self.violations), "feasible": self.feasible,
                "on_bound": list(self.on_bound), "mass_kg": rounded_mass_kg(self.mass_kg),
                "price_usd": rounded_price_usd(self.price_usd), "fun": self.result.fun,
                "hot_winding": None if self.hot is None else self.hot.to_dict(), "fun_hot": self.fun_hot,
                **({"tolerance": self.result.tolerance.to_dict()} if self.result.tolerance is not None else {})}

    @property
    def fun_hot(self) -> float | None:
        """The objective's metric at the steady winding temperature (None where the winding runs away)."""
        if self.hot is None or self.hot.metrics is None:
            return None
        return self.hot.metrics[OBJECTIVES[self.result.objective].metric]


@dataclass(frozen=True)
class Selection:
    """The ranked pairs of a catalogue for one task (``ranked``: feasible, best first; with
    ``show_infeasible`` the infeasible designed candidates follow)."""

    task: Trajectory
    problem: Problem
    catalogue: str
    objective: str
    topologies: tuple[str, ...]
    ranked: tuple
    best_rigid: Rated | None
    counts: dict          # pairs_total, pairs_filtered, pairs_prefiltered, pairs_pruned, ..., screen_s, design_s
    wall_s: float
    #: every screened design: (objective value, topology, motor part, gearhead part, mass [kg] or nan,
    #: surely feasible), best first
    screened: tuple = field(repr=False, default=())
    tolerance: Tolerance | None = None  # the springs' tolerance the full designs are robust to

    def screened_arrays(self, topology: str) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(values, masses [kg], surely feasible) of one topology's screened designs."""
        rows = [(v, mass, surely) for v, t, _, _, mass, surely in self.screened if t == topology]
        if not rows:
            return np.array([]), np.array([]), np.array([], bool)
        values, masses, surely = zip(*rows, strict=True)
        return np.array(values), np.array(masses, float), np.array(surely, bool)

    def relative_to_rigid(self, entry: Rated) -> float | None:
        if self.best_rigid is None:
            return None
        return entry.result.fun / self.best_rigid.result.fun

    def to_dict(self) -> dict:
        ranked = []
        for rank, entry in enumerate(self.ranked, start=1):
            ranked.append(dict(entry.to_dict(), rank=rank, relative_to_best_rigid=self.relative_to_rigid(entry)))
        return {"task": self.task.to_dict(), "problem": self.problem.name, "model": self.problem.model_dict(),
                "catalogue": self.catalogue, "objective": self.objective, "metric": OBJECTIVES[self.objective].metric,
                "topologies": list(self.topologies), **self.counts,
                "best_rigid": None if self.best_rigid is None else self.best_rigid.to_dict(),
                "ranked": ranked, "wall_s": self.wall_s,
                **({"tolerance": self.tolerance.to_dict()} if self.tolerance is not None else {})}


# --- screening -------------------------------------------------------------------------------------

def screen_pairs(problem: Problem, task: Trajectory, objective: str, topology: str, bounds: Bounds, start,
                 pairs: list, max_winding_temp_C: float, ambient_C: float):
    """(values, model variables 3 × P, surely feasible) of the screened design of each pair: one job
    (a worker process may run it; the parametric build is made once per process)."""
    screen = _Screen(problem, task, objective, topology)
    drive = drive_matrix(problem, pairs)
    if topology == "rigid":
        variables = np.zeros((FULL_LAYOUT.size, drive.shape[1]))
        rows = screen.values(variables, drive)
        values = rows[OBJECTIVES[objective].metric]
    else:
        if topology == "sea":
            values, variables = _screen_sea(screen, drive, bounds, start)
        else:
            values, variables = _screen_pea(screen, drive, start, bounds)
        rows = screen.values(variables, drive)
    return values, variables, _surely_feasible(rows, pairs, problem.U_supply_V, max_winding_temp_C, ambient_C)


#: Where the PEA's variables (k_p, m_p) sit in a model-variable vector: the screen's Newton steps move them.
_PEA = [FULL_LAYOUT.index("k_p"), FULL_LAYOUT.index("m_p")]


def screen_samples(task: Trajectory) -> int:
    """Samples per period of the screen: half the exact model's, at least SCREEN_MIN_SAMPLES."""
    return max(SCREEN_MIN_SAMPLES, exact_samples(task.harmonics) // 2)


#: The topology whose layout holds every model variable (model.period.FULL_LAYOUT): the screen's
#: objective library serves the PEA's Newton trials and the SEA's scans alike.
SCREEN_LAYOUT_TOPOLOGY = "spea"


def screen_objective_expressions(problem: Problem, harmonics: int, n_samples: int, objective: str) -> ca.Function:
    """The objective's metric alone at the screen's samples, inputs (trajectory, variables, problem):
    optimise.case.objective_expressions of a layout with every model variable an input, so that one
    library serves the PEA's Newton trials and the SEA's scans (the kernel computes only the rows the
    metric reads: 19.9 µs a design compiled, against the full metrics' 34.8 µs; a PEA-only one, 12.8
    µs, would cost a second compile of ~0.9 s CPU for ~0.2 s of PEA trials: measured 2026-12-20,
    docs/map.md). Only ``problem.sea_reversal`` is read."""
    return objective_expressions(problem, SCREEN_LAYOUT_TOPOLOGY, objective, harmonics, (), False, n_samples)


def screen_identities(problem: Problem, harmonics: int, n_samples: int, objective: str) -> tuple[str, str]:
    """(metrics, objective) compile identities of the screen's Functions (compiled.py): the model's
    full metrics (``period_identity``) and ``screen_objective_expressions``. Neither depends on the
    problem's values: one library each per machine serves every problem and every pair."""
    return (period_identity(problem, harmonics, n_samples, "metrics"),
            objective_identity(problem, SCREEN_LAYOUT_TOPOLOGY, objective, harmonics, (), False, n_samples))


def screen_compiles(problem: Problem, task: Trajectory, objective: str) -> list:
    """The (Function, identity) pairs of the screen (``compiled.start`` compiles them), those whose
    library is not in the cache yet (nothing is built for the others)."""
    if not compiled.enabled():
        return []
    n_samples = screen_samples(task)
    metrics_id, objective_id = screen_identities(problem, task.harmonics, n_samples, objective)
    builders = ((lambda: period_expressions(problem, task.harmonics, n_samples, False)[0], metrics_id),
                (lambda: screen_objective_expressions(problem, task.harmonics, n_samples, objective), objective_id))
    return [(build(), identity) for build, identity in builders if not compiled.cached(identity)]


def _compiled_bound(build, identity: str, problem: Problem):
    """The library of ``identity`` with the problem's values bound in and the drive an input
    (``bind_problem``), where the cache holds it (``build()`` gives the Function it was compiled
    from); else None, and the library is awaited (compiled.refresh)."""
    fast = library_function(build, identity)
    return None if fast is None else bind_problem(fast, problem, True)


@functools.lru_cache(maxsize=16)
def screen_metrics(problem: Problem, harmonics: int, n_samples: int) -> ca.Function:
    """The screen's full metrics, inputs (trajectory, variables, drive): the compiled kernel form where
    its library is cached (34.8 µs a design at 128 samples), else the unrolled form interpreted
    (109 µs; the kernel form interpreted: 130 µs). The same values to round-off."""
    fast = _compiled_bound(lambda: period_expressions(problem, harmonics, n_samples, False)[0],
                           period_identity(problem, harmonics, n_samples, "metrics"), problem)
    return fast if fast is not None else unrolled_expressions(problem, harmonics, n_samples, False, True)[0]


@functools.lru_cache(maxsize=16)
def screen_objective(problem: Problem, harmonics: int, n_samples: int, objective: str, topology: str) -> ca.Function:
    """The objective alone, inputs (trajectory, variables, drive): the compiled
    ``screen_objective_expressions`` where its library is cached (19.9 µs a design at 128 samples), else
    the unrolled form of the topology's layout interpreted, which drops what the metric does not read
    (PEA 52 µs, SEA 82 µs, against 109 µs for the full metrics). The same values to round-off."""
    identity = screen_identities(problem, harmonics, n_samples, objective)[1]
    fast = _compiled_bound(lambda: screen_objective_expressions(problem, harmonics, n_samples, objective), identity,
                           problem)
    if fast is not None:
        return fast
    sym = symbolic_period(problem, harmonics, n_samples, False, TOPOLOGY_SPECS[topology].layout(), drive_inputs=True)
    return ca.Function("objective", [sym.trajectory, sym.variables, sym.drive],
                       [sym.metrics[OBJECTIVES[objective].metric]], ["trajectory", "variables", "drive"], ["objective"])


@functools.lru_cache(maxsize=16)
def pea_newton(problem: Problem, harmonics: int, n_samples: int, objective: str) -> ca.Function:
    """(value, gradient, Hessian) of the objective in (k_p, m_p), branch-wise exact, inputs
    (trajectory, variables, drive): the unrolled SX form's Hessian, interpreted. The kernel form's MX
    Hessian (``ca.hessian`` through the mapped kernel, rows_read) builds in 0.012 s against 0.036 s
    here, but evaluates in 999 µs a design against 72 µs (compiled: 192 µs, for a 6.5 s compile):
    measured 2026-12-20 at 128 samples, 400 pairs, equal to 1.4e-15 relative."""
    sym = symbolic_period(problem, harmonics, n_samples, False, TOPOLOGY_SPECS["pea"].layout(), drive_inputs=True)
    f = sym.metrics[OBJECTIVES[objective].metric]
    hess, grad = ca.hessian(f, sym.variables[_PEA])
    return ca.Function("pea_newton", [sym.trajectory, sym.variables, sym.drive], [f, grad, hess])


#: A library of the screen's that appears clears these (compiled.refresh), in this process and in
#: each worker process (this module registers them when it is imported there).
compiled.register_cache(screen_metrics.cache_clear)
compiled.register_cache(screen_objective.cache_clear)


class _Screen:
    """Batched exact evaluation of designs × pairs on one parametric build: each batch first looks
    for the screen's libraries compiled since the last one (compiled.refresh: one stat each), so a job
    switches to them as soon as they land."""

    def __init__(self, problem: Problem, task: Trajectory, objective: str, topology: str):
        self.task = task
        self.n_samples = screen_samples(task)
        self.problem = problem
        self.objective = objective
        self.topology = topology

    def _call(self, fn: ca.Function, variables: np.ndarray, drive: np.ndarray) -> np.ndarray:
        m = variables.shape[1]
        trajectory = np.tile(self.task.parameters()[:, None], (1, m))
        return np.asarray(fn.map(m)(trajectory, np.asarray(variables, float), np.asarray(drive, float)))

    def metrics_function(self) -> ca.Function:
        compiled.refresh()
        return screen_metrics(self.problem, self.task.harmonics, self.n_samples)

    def objective_function(self) -> ca.Function:
        compiled.refresh()
        return screen_objective(self.problem, self.task.harmonics, self.n_samples, self.objective, self.topology)

    def values(self, variables: np.ndarray, drive: np.ndarray) -> dict:
        """Metrics (METRIC_NAMES -> array of M) for model-variable columns and drives (9 × M), column by column."""
        return named_rows(self._call(self.metrics_function(), variables, drive), METRIC_NAMES)

    def objective_values(self, variables, drive) -> np.ndarray:
        return self._call(self.objective_function(), variables, drive).ravel()

    def pea_newton(self) -> ca.Function:
        return pea_newton(self.problem, self.task.harmonics, self.n_samples, self.objective)


def _screen_sea(screen: _Screen, drive: np.ndarray, bounds: Bounds, start) -> tuple[np.ndarray, np.ndarray]:
    """Best k_s per pair: a log scan around the load's optimum (model variables ``start``), over the
    whole bounds where that one ends on its edge, then two zooms around the best point."""
    pairs = drive.shape[1]
    log_lo, log_hi = math.log10(bounds.k_s[0]), math.log10(bounds.k_s[1])
    centre = -math.log10(start[FULL_LAYOUT.index("c_s")])
    local = np.clip(np.linspace(centre - SEA_LOCAL_DEX, centre + SEA_LOCAL_DEX, SEA_LOCAL_POINTS), log_lo, log_hi)
    best_log, best = _scan_log_ks(screen, drive, np.tile(local[:, None], (1, pairs)))
    edge = (best_log <= local[0]) | (best_log >= local[-1])   # the optimum may lie outside the window
    if np.any(edge):
        wide = np.linspace(log_lo, log_hi, SEA_SCREEN_POINTS)
        log_ks, value = _scan_log_ks(screen, drive[:, edge], np.tile(wide[:, None], (1, int(edge.sum()))))
        better = value < best[edge]
        best_log[edge] = np.where(better, log_ks, best_log[edge])
        best[edge] = np.where(better, value, best[edge])
    width = local[1] - local[0]
    for _ in range(2):
        offsets = np.linspace(-width, width, SEA_ZOOM_POINTS)
        candidates = np.clip(best_log[None, :] + offsets[:, None], log_lo, log_hi)
        log_ks, value = _scan_log_ks(screen, drive, candidates)
        better = value < best
        best_log, best = np.where(better, log_ks, best_log), np.where(better, value, best)
        width = offsets[1] - offsets[0]
    return best, FULL_LAYOUT.columns(c_s=10.0 ** -best_log)


def _scan_log_ks(screen: _Screen, drive, log_ks: np.ndarray):
    """(best log10 k_s, its value) per pair over the rows of ``log_ks`` (points × pairs)."""
    points, pairs = log_ks.shape
    variables = FULL_LAYOUT.columns(c_s=10.0 ** -log_ks.ravel())
    values = screen.objective_values(variables, np.tile(drive, (1, points))).reshape(points, pairs)
    index = np.argmin(values, axis=0)
    return log_ks[index, np.arange(pairs)], values[index, np.arange(pairs)]


def _screen_pea(screen: _Screen, drive: np.ndarray, start: np.ndarray, bounds: Bounds):
    """Exact Newton steps in (k_p, m_p) from ``start`` for every pair, a step kept only where it
    lowers the exact value (halved once otherwise); k_p and θ_nl held in their bounds. A pair whose
    step was refused at both lengths would take the same step from the same point again: it is
    done (the same result as stepping it to the end, with fewer evaluations)."""
    pairs = drive.shape[1]
    x = FULL_LAYOUT.columns(k_p=np.full(pairs, start[_PEA[0]]), m_p=np.full(pairs, start[_PEA[1]]))
    value = screen.objective_values(x, drive)
    active = np.arange(pairs)
    for _ in range(PEA_NEWTON_STEPS):
        if not active.size:
            break
        count = active.size
        traj = np.tile(screen.task.parameters()[:, None], (1, count))
        _, grad, hess = screen.pea_newton().map(count)(traj, x[:, active], drive[:, active])
        grad = np.asarray(grad).reshape(2, count)
        h = np.asarray(hess).reshape(2, count, 2).transpose(1, 0, 2)  # count × 2 × 2, pair after pair
        convex = np.all(np.isfinite(h), axis=(1, 2))  # a Newton step only where the Hessian is positive definite
        convex[convex] = (np.linalg.det(h[convex]) > 0) & (h[convex, 0, 0] > 0)
        step = np.zeros((2, count))
        step[:, convex] = -np.linalg.solve(h[convex], grad[:, convex].T[:, :, None])[:, :, 0].T
        todo, moved = np.arange(count), np.zeros(count, bool)  # indices into active
        for scale in (1.0, 0.5):
            if not todo.size:  # every full step taken
                break
            columns = active[todo]
            trial = x[:, columns].copy()
            trial[_PEA] += scale * step[:, todo]
            trial = _clip_pea(trial, bounds)
            trial_value = screen.objective_values(trial, drive[:, columns])
            better = trial_value < value[columns]
            x[:, columns[better]], value[columns[better]] = trial[:, better], trial_value[better]
            moved[todo[better]] = True
            todo = todo[~better]
        active = active[moved]
    return value, x


def _clip_pea(x: np.ndarray, bounds: Bounds) -> np.ndarray:
    """Model-variable columns with k_p in its bounds and m_p in the θ_nl cone of its k_p."""
    k, m = _PEA
    x = x.copy()
    x[k] = np.clip(x[k], *bounds.k_p)
    x[m] = np.clip(x[m], bounds.theta_nl_rad[0] * x[k], bounds.theta_nl_rad[1] * x[k])
    return x


# --- the lower bound ---------------------------------------------------------------------------------

def energy_lower_bound(load: Problem, task: Trajectory, topology: str, motors, gears,
                       bounds: Bounds | None = None) -> np.ndarray:
    """A lower bound [J] on the net electrical energy per period of every spring of ``topology`` within
    ``bounds`` driven by each motor–gearhead pair, valid where the net energy is the sum of the
    dissipations (the ``quasi_static`` reading; docs/select.md). With q̇ = θ̇ + c_s d(load)/dt the
    gearbox speed (c_s = 0 without a series spring) and Q(c_s) = ∫q̇² dt:

    * the link's friction D_l = ∫(T_c,l2 |θ̇| + ν_l2 θ̇²), the same for every design;
    * the gearbox shaft's viscous loss ν_l1 Q and the motor's ν_m n² Q (eq. 14); without a series
      spring also the shaft's Coulomb loss T_c,l1 ∫|θ̇|, with one the shaft's Coulomb friction at the
      reversals, 2 T_c,l1 T_c,l2 c_s per reversal;
    * the copper loss R ∫I² ≥ R S² / (k_t² n² Q) by Cauchy–Schwarz, since the motor shaft delivers
      S = ∫k_t I θ̇_m ≥ ∫P_mech + ν_m n² Q, and ∫P_mech is the shaft's and the link's friction plus
      c_s T_c,l2 ∫sign(θ̇) d(load)/dt (docs/model.md, energy balance).

    With a series spring the bound is minimised over c_s in the bounds, cell by cell of a log grid:
    in each cell every term is bounded from below by its value at the cell's worst end (Q, a convex
    quadratic in c_s, by its least value on the cell where it is a sum and its largest where it
    divides), so the minimum over the cells is a bound for every c_s. The link speed and the load's
    rate come from the model's own rows (c_s = 0)."""
    bounds = bounds or Bounds()
    rows = time_series(Design("rigid"), task, problem=load)
    dt = task.period_s / rows["time_s"].size
    speed, rate = rows["link_speed_rad_s"], rows["link_load_rate_Nm_s"]
    link = float(np.sum(load.T_c_l2_Nm * np.abs(speed) + load.nu_l2_Nms_rad * speed**2) * dt)
    n = np.array([g.ratio for g in gears])[:, None]
    k_t = np.array([m.k_t_Nm_A for m in motors])[:, None]
    r = np.array([m.R_ohm for m in motors])[:, None]
    nu_m = np.array([m.nu_m_Nms_rad for m in motors])[:, None]                      # eq. (14)
    viscous = nu_m * n**2 + load.nu_l1_Nms_rad                    # per unit of Q = ∫q̇²
    q0, q1, q2 = (float(np.sum(x) * dt) for x in (speed**2, speed * rate, rate**2))  # Q = q0 + 2 q1 c + q2 c²
    if not TOPOLOGY_SPECS[topology].series_spring:  # Q = q0 whatever the spring
        delivered = link + load.T_c_l1_Nm * float(np.sum(np.abs(speed)) * dt) + viscous * q0
        bound = delivered + r * delivered**2 / (k_t**2 * n**2 * q0)
        return bound[:, 0] * (1.0 - LOWER_BOUND_MARGIN)
    reversals = int(np.count_nonzero(np.sign(np.roll(speed, -1)) != np.sign(speed)))
    step_term = load.T_c_l2_Nm * float(np.sum(np.sign(speed) * rate) * dt)   # ∫P_mech gains c_s · this
    c = np.concatenate([[0.0], np.geomspace(1.0 / bounds.k_s[1], 1.0 / bounds.k_s[0], LOWER_BOUND_CELLS)])
    lo, hi = c[None, :-1], c[None, 1:]
    q_lo, q_hi = q0 + 2 * q1 * lo + q2 * lo**2, q0 + 2 * q1 * hi + q2 * hi**2
    vertex = np.clip(-q1 / q2, lo, hi) if q2 > 0 else lo
    q_least = np.minimum(np.minimum(q_lo, q_hi), q0 + 2 * q1 * vertex + q2 * vertex**2)
    q_most = np.maximum(q_lo, q_hi)
    friction = 2 * reversals * load.T_c_l1_Nm * load.T_c_l2_Nm * lo
    delivered = link + viscous * q_least + np.minimum(step_term * lo, step_term * hi)
    copper = r * np.maximum(delivered, 0.0) ** 2 / (k_t**2 * n**2 * np.maximum(q_most, 1e-300))
    bound = link + viscous * q_least + friction + copper
    return bound.min(axis=1) * (1.0 - LOWER_BOUND_MARGIN)


# --- ratings -------------------------------------------------------------------------------------------

def rate(problem: Problem, motor: Motor, gear: Gearhead, result: TopologyDesign, task: Trajectory,
         max_winding_temp_C: float = DEFAULT_MAX_WINDING_C, ambient_C: float = DEFAULT_AMBIENT_C):
    """(ratings dict, violations, HotWinding) of a design on the pair's problem, from the exact model's
    rows; the winding temperature is the fixed point of the thermal model (model/thermal.py), where the
    metrics are evaluated again."""
    rows = time_series(result.design, task, problem=problem)
    metrics = result.metrics
    gear_torque = rows["gearbox_torque_Nm"]
    motor_torque = problem.k_t_Nm_A * rows["current_A"] - problem.nu_m_Nms_rad * rows["motor_speed_rad_s"]
    hot = hot_winding(result.design, task, problem=problem, ambient_C=ambient_C,
                      thermal_resistance=motor.R_wh_K_W + motor.R_ha_K_W, metrics=metrics)
    temperature = hot.winding_temp_C
    ratings = {
        "supply_voltage_V": problem.U_supply_V, "voltage_peak_V": metrics["voltage_peak_V"],
        "motor_speed_peak_rad_s": metrics["motor_speed_peak_rad_s"], "omega_max_rad_s": motor.omega_max_rad_s,
        "winding_temp_C": temperature, "runaway": math.isinf(temperature), "max_winding_temp_C": max_winding_temp_C,
        "gear_torque_rms_Nm": float(np.sqrt(np.mean(gear_torque**2))),
        "max_cont_torque_Nm": gear.max_cont_torque_Nm,
        "gear_torque_peak_Nm": float(np.max(np.abs(gear_torque))), "max_int_torque_Nm": gear.max_int_torque_Nm,
        "motor_torque_peak_Nm": float(np.max(np.abs(motor_torque))), "stall_torque_Nm": motor.stall_torque_Nm,
    }
    checks = (
        ("supply_voltage", ratings["voltage_peak_V"], problem.U_supply_V, "V"),
        ("motor_speed", ratings["motor_speed_peak_rad_s"], motor.omega_max_rad_s, "rad/s"),
        ("winding_temperature", temperature, max_winding_temp_C, "°C"),
        ("gear_continuous_torque", ratings["gear_torque_rms_Nm"], gear.max_cont_torque_Nm, "N·m"),
        ("gear_intermittent_torque", ratings["gear_torque_peak_Nm"], gear.max_int_torque_Nm, "N·m"),
        ("stall_torque", ratings["motor_torque_peak_Nm"], motor.stall_torque_Nm, "N·m"),
    )
    violations = tuple(f"{name} {_rated_text(value, unit)} > {limit:.4g} {unit}"
                       for name, value, limit, unit in checks if not value <= limit)
    return ratings, violations, hot


def _rated_text(value: float, unit: str) -> str:
    """A rated value in a violation: a runaway winding (inf °C) said as such."""
    if unit == "°C" and math.isinf(value):
        return "runaway (the copper loss outgrows the cooling)"
    return f"{value:.4g} {unit}"


# --- the whole selection ----------------------------------------------------------------------------

def _filtered_pairs(catalogue: Catalogue, max_mass_kg, max_price, family,
                    include_integrated_electronics: bool = False) -> list[int]:
    keep = []
    for i in range(len(catalogue.pairs)):
        motor, gear = catalogue.pair(i)
        if motor.integrated_electronics and not include_integrated_electronics:
            continue
        if family is not None and family.lower() not in motor.description.lower():
            continue
        if max_mass_kg is not None and (motor.mass_kg is None or gear.mass_kg is None
                                        or motor.mass_kg + gear.mass_kg > max_mass_kg):
            continue
        if max_price is not None and (motor.price_usd is None or gear.price_usd is None
                                      or motor.price_usd + gear.price_usd > max_price):
            continue
        keep.append(i)
    return keep


#: select()'s names of the values ``check_select_values`` checks; the CLI gives its flags instead.
SELECT_NAMES = {"supply_V": "supply_V", "max_mass_kg": "max_mass_kg", "max_price": "max_price",
                "max_winding_temp_C": "max_winding_temp_C", "ambient_C": "ambient_C"}


def check_select_values(supply_V, max_mass_kg, max_price, max_winding_temp_C, ambient_C,
                        names: dict = SELECT_NAMES) -> None:
    """The one check of select's numbers, for the API and the CLI (``names``: what each is called in
    messages, its argument or its flag): the supply [V] in a problem file's range, the mass [kg] and
    price [USD] caps positive where given, the two temperatures in °C (model.thermal), the ambient
    below the winding limit."""
    if supply_V is not None:
        check_number(supply_V, names["supply_V"], "positive")
        RANGES["U_supply_V"].check(supply_V, names["supply_V"])
    for key, value in (("max_mass_kg", max_mass_kg), ("max_price", max_price)):
        if value is not None:
            check_number(value, names[key], "positive")
    for key, value in (("max_winding_temp_C", max_winding_temp_C), ("ambient_C", ambient_C)):
        check_temperature_C(value, names[key])
    if ambient_C >= max_winding_temp_C:
        raise SpringOptError(f"{names['ambient_C']} {ambient_C:g} must lie below {names['max_winding_temp_C']} "
                             f"{max_winding_temp_C:g}")


def _why_no_pairs(catalogue: Catalogue, max_mass_kg, max_price, family, include_integrated_electronics) -> str:
    """Why no pair of ``catalogue`` is left to design: none with data, or the first filter (in the order
    family, integrated electronics, mass, price) after which none is left."""
    skipped = catalogue.skipped
    if not catalogue.pairs:
        placeholders = (f"; {skipped.get('pairs', 0)} pairs dropped for a placeholder part ("
                        f"{skipped.get('motor_rows', 0)} motor and {skipped.get('gear_rows', 0)} gearhead rows "
                        "without data)") if skipped.get("pairs") or skipped.get("motor_rows") or skipped.get(
                            "gear_rows") else ""
        return (f"catalogue {catalogue.name}: no motor–gearhead pair with data to select from "
                f"({len(catalogue.motors)} motors, {len(catalogue.gears)} gearheads with data{placeholders}; "
                "docs/select.md)")
    steps = [("family", dict(family=family), f"family '{family}' (--family) matches no motor description"),
             ("electronics", dict(family=family, include_integrated_electronics=include_integrated_electronics),
              "every pair left has a motor with integrated electronics (--include-integrated-electronics)"),
             ("mass", dict(family=family, include_integrated_electronics=include_integrated_electronics,
                           max_mass_kg=max_mass_kg), f"no pair left weighs at most {max_mass_kg} kg (--max-mass)"),
             ("price", dict(family=family, include_integrated_electronics=include_integrated_electronics,
                            max_mass_kg=max_mass_kg, max_price=max_price),
              f"no pair left costs at most {max_price} USD (--max-price)")]
    filters = dict(max_mass_kg=None, max_price=None, family=None, include_integrated_electronics=True)
    for _, given, reason in steps:
        if not _filtered_pairs(catalogue, **(filters | given)):
            return f"no pair to select from: {reason}, of {len(catalogue.pairs)} pairs in {catalogue.name}"
    return f"no pair to select from in {catalogue.name}"


def select(task: Trajectory, *, problem=None, catalogue="maxon2019", topologies=("pea", "sea", "rigid"),
           objective: str = "energy_elec", limits: Limits | None = None, supply_V: float | None = None,
           top: int = 10, max_mass_kg: float | None = None, max_price: float | None = None,
           family: str | None = None, max_winding_temp_C: float = DEFAULT_MAX_WINDING_C,
           ambient_C: float = DEFAULT_AMBIENT_C, show_infeasible: bool = False, prune: bool = True,
           bounds: Bounds | None = None, include_integrated_electronics: bool = False, workers: int = 1,
           scheduler=None, progress=None, tolerance: Tolerance | None = None) -> Selection:
    """Rank the catalogue's motor–gearhead pairs for ``task``, each with its optimal spring per topology.

    ``problem``: the link side (default ``beckerle2017``); ``supply_V``: the supply [V] (default the
    problem's); ``top``: how many feasible entries to rank; ``prune=False``: screen every pair
    (the exhaustive reference of the pruning); ``bounds``: the box of the springs (optimise.Bounds; a
    design on it says so in ``on_bound``); ``include_integrated_electronics``: also the motors "with
    integrated electronics", left out by default (their catalogue ω_nl is the electronics' speed limit
    and they run their own speed controller: docs/select.md); ``workers`` local processes or a Dask ``scheduler``
    share the screening. ``progress(done, total)`` is told how far it is: the screening counts
    pairs × topologies (a pruned or prefiltered pair counts as done), then each full design one.
    ``tolerance``: the springs' manufacturing tolerance (optimise.tolerance): the full designs are the
    robust ones and rank by their band's worst case (or mean); the screening stays nominal.
    """
    t0 = time.perf_counter()
    check_task(task)
    bounds = bounds or Bounds()
    load = load_problem(problem)
    catalogue = load_catalogue(catalogue)
    topologies = check_topologies(topologies)
    check_objective(objective)
    limits = limits or Limits()
    check_tolerance(tolerance)
    if not isinstance(top, int) or isinstance(top, bool) or top < 1:
        raise SpringOptError(f"top must be a whole number >= 1, got {top!r}")
    check_select_values(supply_V, max_mass_kg, max_price, max_winding_temp_C, ambient_C)
    if family is not None:
        validate.check_text(family, "family")
    top_requested = top
    if top > MAX_TOP:
        warnings.warn(f"top {top}: at most {MAX_TOP} entries are ranked (each is a full design of its pair); "
                      f"ranking {MAX_TOP}", stacklevel=2)
        top = MAX_TOP
    for topology in topologies:
        if topology not in ("pea", "sea", "rigid"):
            raise SpringOptError(f"select designs pea, sea and rigid, not {topology}")
    problem = load if supply_V is None else load.replace(U_supply_V=supply_V)
    kept = _filtered_pairs(catalogue, max_mass_kg, max_price, family, include_integrated_electronics)
    if not kept:
        raise SpringOptError(_why_no_pairs(catalogue, max_mass_kg, max_price, family, include_integrated_electronics))
    tick = _Ticker(progress, len(topologies) * len(kept) + top + EXTRA_CANDIDATES + 1)

    pairs = [catalogue.pair(i) for i in kept]
    # the pairs the other filters keep whose motor has integrated electronics: left out
    electronics = len(_filtered_pairs(catalogue, max_mass_kg, max_price, family, True)) - len(kept)
    counts = {"pairs_total": len(catalogue.pairs), "pairs_filtered": len(pairs),
              "pairs_integrated_electronics": electronics,
              "catalogue_skipped": catalogue.skipped}
    from ..executors import close_client, stop_executor

    # the screen's two libraries first: every pair's screen runs on them as soon as they land
    compiled.start(screen_compiles(problem, task, objective))
    _compile_for_pairs(problem, pairs, topologies, objective, task, limits)
    executor, slots, client = _executor(workers, scheduler)
    try:
        screened, screen_counts = _screen_catalogue(task, problem, objective, topologies, bounds, limits, pairs,
                                                    top, prune, max_winding_temp_C, ambient_C, executor, slots, tick)
    finally:
        stop_executor(executor)
        if client is not None:
            close_client(client)
    counts |= screen_counts
    t_screened = time.perf_counter()
    rated = _design_candidates(task, problem, pairs, screened, objective, bounds, limits, top,
                               max_winding_temp_C, ambient_C, tick, tolerance)
    counts |= {"screen_s": t_screened - t0, "design_s": time.perf_counter() - t_screened}
    feasible = [r for r in rated if r.feasible]
    ranked = feasible[:top] + ([r for r in rated if not r.feasible] if show_infeasible else [])
    rigid = [r for r in feasible if r.topology == "rigid"]
    counts["pairs_designed"] = len(rated)
    counts["top"], counts["top_requested"] = top, top_requested
    cloud = tuple(sorted((v, topology, pairs[j][0].part, pairs[j][1].part, _pair_mass(pairs[j]), surely)
                         for v, topology, j, _, surely in screened))
    return Selection(task, problem, catalogue.name, objective, topologies, tuple(ranked),
                     rigid[0] if rigid else None, counts, time.perf_counter() - t0, cloud, tolerance)


def _compile_for_pairs(problem: Problem, pairs: list, topologies, objective: str, task: Trajectory, limits) -> None:
    """Start compiling the full designs' Functions in the background while the catalogue is screened
    (refresh_compiled per design), where one set serves every pair: where the compile identities do
    not depend on the motor and gearbox values. Where they do, each pair would need its own compile,
    which its one design cannot repay (16 pairs cost a minute of CPU, measured 2026-12-20)."""
    if not pairs:
        return
    kinds = limits.active
    first = pair_problem(problem, *pairs[0], problem.U_supply_V)
    if (compiled_identities(problem, topologies, objective, task.harmonics, kinds)
            == compiled_identities(first, topologies, objective, task.harmonics, kinds)):
        compile_in_background(problem=problem, topologies=topologies, objective=objective, harmonics=task.harmonics,
                              limits=limits)


def _pair_mass(pair) -> float:
    motor, gear = pair
    return math.nan if motor.mass_kg is None or gear.mass_kg is None else motor.mass_kg + gear.mass_kg


def _executor(workers: int, scheduler):
    """(executor, slots, Dask client or None) as the maps use them."""
    from ..executors import capped_workers, dask_executor, local_executor

    if scheduler is not None:
        return dask_executor(scheduler, workers if workers > 1 else None)
    if not isinstance(workers, int) or isinstance(workers, bool) or workers < 1:
        raise SpringOptError(f"workers must be a whole number >= 1, got {workers!r}")
    workers = capped_workers(workers)
    return local_executor(workers), workers, None


def _screen_catalogue(task, problem, objective, topologies, bounds, limits, pairs, top, prune, max_winding_temp_C,
                      ambient_C, executor, slots, tick) -> tuple[list, dict]:
    """Screened candidates [(value, topology, pair index, variables, surely feasible)] and counts: rigid
    first (cheap, and its values set the first cutoff), then the PEA, then the SEA, each pruned by the
    lower bound against the best values screened before it. What a topology needs before its pruning
    (its lower bounds, and the load problem's own optimum as the screen's start) is computed here while
    the workers screen the topology before it."""
    # the bound holds where the net energy is the sum of the dissipations; a limit changes the optimum
    prunable = (prune and objective in ("energy_elec", "energy_elec_noregen") and limits == Limits()
                and problem.sea_reversal == "quasi_static")
    speed_peak = float(np.max(np.abs(time_series(Design("rigid"), task, problem=problem)["link_speed_rad_s"])))
    screened = []
    evaluated = pruned = prefiltered = 0
    running = None  # (topology, chunks, futures) of the jobs the workers run

    def collect(topology, chunks, futures):
        nonlocal screened
        for chunk, future in zip(chunks, futures, strict=True):
            values, variables, surely = watched_result(future, executor)
            screened += [(float(v), topology, int(j), variables[:, k].copy(), bool(surely[k]))
                         for k, (j, v) in enumerate(zip(chunk, values, strict=True))]
            tick(len(chunk))

    for topology in sorted(topologies, key=("rigid", "pea", "sea").index):
        keep = list(range(len(pairs)))
        if not TOPOLOGY_SPECS[topology].series_spring:  # the motor turns n θ̇ whatever the spring
            keep = [j for j in keep if pairs[j][1].ratio * speed_peak <= pairs[j][0].omega_max_rad_s]
            prefiltered += len(pairs) - len(keep)
        bound = start = None
        if keep and prunable and (screened or running):
            bound = energy_lower_bound(problem, task, topology, [pairs[j][0] for j in keep],
                                       [pairs[j][1] for j in keep], bounds)
        if keep and TOPOLOGY_SPECS[topology].springs:
            refresh_compiled()
            start = optimise_topology(Case(problem, task, topology, objective, bounds=bounds)).design.model_variables()
        if running is not None:
            collect(*running)
            running = None
        if bound is not None and screened:
            cutoff = _cutoff([s for s in screened if s[4]], top + EXTRA_CANDIDATES)
            survivors = [j for j, b in zip(keep, bound, strict=True) if b <= cutoff]
            pruned += len(keep) - len(survivors)
            keep = survivors
        tick(len(pairs) - len(keep))
        if not keep:
            continue
        # a whole number of jobs per slot: 3 jobs on 2 workers left one idle for a third of the PEA's screen
        jobs = slots * math.ceil(len(keep) / (SCREEN_CHUNK * slots))
        chunks = np.array_split(np.array(keep), min(len(keep), jobs))
        running = (topology, chunks, [executor.submit(screen_pairs, problem, task, objective, topology, bounds, start,
                                                      [pairs[j] for j in chunk], max_winding_temp_C, ambient_C)
                                      for chunk in chunks])
        evaluated += len(keep)
    if running is not None:
        collect(*running)
    return screened, {"pairs_evaluated": evaluated, "pairs_prefiltered": prefiltered, "pairs_pruned": pruned}


def _surely_feasible(row: dict, pairs, supply_V, max_winding_temp_C, ambient_C) -> np.ndarray:
    """Sufficient conditions for every rating at the screened designs, from their period metrics
    ``row`` (METRIC_NAMES -> one value a pair) alone: RMS gearhead torque ≤ its peak, and the motor
    torque's peak ≤ k_t |I|_peak + ν_m |θ̇_m|_peak. Only such designs set the pruning's cutoff, so that
    it stays below the ``top``-th feasible value."""
    out = np.zeros(len(pairs), bool)
    for k, (motor, gear) in enumerate(pairs):
        motor_torque = (motor.k_t_Nm_A * row["current_peak_A"][k]
                        + motor.nu_m_Nms_rad * row["motor_speed_peak_rad_s"][k])
        temperature = winding_temperature_C(motor.R_ohm, row["current_rms_A"][k], motor.R_wh_K_W + motor.R_ha_K_W,
                                            ambient_C)
        out[k] = (row["voltage_peak_V"][k] <= supply_V and row["motor_speed_peak_rad_s"][k] <= motor.omega_max_rad_s
                  and temperature <= max_winding_temp_C and motor_torque <= motor.stall_torque_Nm
                  and row["gearbox_torque_peak_Nm"][k] <= min(gear.max_cont_torque_Nm, gear.max_int_torque_Nm))
    return out


def _cutoff(screened: list, count: int) -> float:
    """The ``count``-th best screened value (inf while fewer are screened)."""
    if len(screened) < count:
        return math.inf
    return sorted(v for v, *_ in screened)[count - 1]


def _design_candidates(task, problem, pairs, screened, objective, bounds, limits, top, max_winding_temp_C,
                       ambient_C, tick, tolerance=None) -> list:
    """Design and rate the best screened candidates, best first, until ``top`` feasible ones (and the best
    rigid one) are found; each topology's design starts from its screened point too."""
    order = sorted(screened, key=lambda s: s[0])
    rated, feasible, rigid_found, searched = [], 0, False, 0
    for _, topology, j, variables, _ in order:
        if feasible >= top + EXTRA_CANDIDATES and rigid_found:
            break
        rigid_only = feasible >= top + EXTRA_CANDIDATES or len(rated) >= MAX_DESIGNED
        if rigid_only and topology != "rigid":
            continue  # only the best rigid pair is still looked for
        if len(rated) >= MAX_DESIGNED and rigid_found:
            break
        if rigid_only:
            searched += 1
            if searched > RIGID_SEARCH:
                break
        motor, gear = pairs[j]
        refresh_compiled()  # a library compiled in the background since the last design
        pair = pair_problem(problem, motor, gear, problem.U_supply_V)
        result = optimise_topology(Case(pair, task, topology, objective, limits, bounds),
                                   starts=[variables] if TOPOLOGY_SPECS[topology].springs else None,
                                   tolerance=tolerance)
        ratings, violations, hot = rate(pair, motor, gear, result, task, max_winding_temp_C, ambient_C)
        entry = Rated(motor, gear, result, ratings, violations, hot)
        rated.append(entry)
        tick(1)
        if entry.feasible:
            feasible += 1
            rigid_found = rigid_found or topology == "rigid"
    rated.sort(key=lambda r: r.result.rank_value)  # with a tolerance: the band's worst (or mean)
    tick.finish()
    return rated


class _Ticker:
    """Counts what is done and tells ``progress(done, total)`` (None: nobody listens)."""

    def __init__(self, progress, total: int):
        self.progress, self.total, self.done = progress, total, 0

    def __call__(self, count: int) -> None:
        self.done = min(self.done + count, self.total)
        if self.progress is not None:
            self.progress(self.done, self.total)

    def finish(self) -> None:
        self(self.total - self.done)
