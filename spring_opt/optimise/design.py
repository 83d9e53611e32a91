"""Optimal spring per topology for one task: the global strategy on top of the NLP (nlp.py).

For each topology (one ``case.Case`` each) the springs are found by IPOPT on the smooth model from the
best of several starts (starts.py), the width of the smoothing shrinking in stages (continuation),
then polished on the exact model (polish.py); the reported metrics are always the exact model's at the
reported design. A map cell continues from its neighbours' optima (``optimise_design``'s predictors):
when one of them is better than every default start, only the exact polish runs.

Why the answer is global within the bounds: docs/design.md has the argument and the tests. The
degenerate PEA direction (k_p → 0, θ_nl → ±∞) is the finite point k_p = 0 in these variables; a design
there reports θ_nl as None.
"""

from __future__ import annotations

import math
import time
import warnings
from dataclasses import dataclass, field, replace

import numpy as np

from .. import validate
from ..errors import SolverWarning, SpringOptError, check_number
from ..model import compiled, natural
from ..model.checks import check_task
from ..model.period import evaluate, exact_samples, period_expressions, period_functions, period_identity
from ..model.problem import RANGES, Problem, load_problem, problem_label
from ..model.thermal import DEFAULT_AMBIENT_C, check_ambient_C, hot_winding, thermal_resistance_K_W
from ..model.topology import DEFAULT_TOPOLOGIES, TOPOLOGY_SPECS, Design, check_topologies
from ..model.trajectory import Trajectory
from ..tasks.taskset import members
from .case import Bounds, Case, SearchLog, dedupe, objective_function, objective_split, objective_split_identities
from .nlp import NLPSolution, design_nlp, smooth_samples
from .objectives import OBJECTIVES, Limits, check_objective
from .polish import POLISH_EFFORT, polish_exact
from .starts import default_starts, spea_starts, tuning_rule_designs
from .tolerance import Tolerance, ToleranceResult, check_tolerance, robust_design

#: Smoothing widths relative to the task's speed and power scales, one IPOPT stage each, per topology.
#: PEA and SEA: one stage at 0.02 from the best exact start; a 0.1 stage before it cost one more IPOPT
#: solve (≈ 2.5 ms, IPOPT's floor per solve here) and changed no result by more than 6e-4 after the
#: exact polish (50 tasks, 2026-12-15). The SPEA's starts all go through 0.1 first: it is what picks
#: its basin (at 15.5°, 8.4°, 8.87 rad/s a lone 0.02 stage ended 8.7 % high).
WIDTH_SCHEDULE = {"pea": (2e-2,), "sea": (2e-2,), "spea": (1e-1, 2e-2), "rigid": (2e-2,)}  # rigid: n alone
#: The smooth NLP each topology solves, by the topology it is built for: the SEA's is the SPEA's, its
#: k_p and m_p held at 0 by the box (IPOPT takes fixed variables as parameters). The same solutions
#: and iterations, no slower a solve (4.9 against 5.4 ms, 30°, 15°, 6 rad/s), and one NLP build fewer
#: per task size (the gait's SEA NLP took 0.31 s to build, a one-harmonic one 0.10 s). Not the PEA's:
#: on the SPEA's NLP its solves took 1.7× as long (7.1 against 4.1 ms), as its own NLP folds the series
#: spring away.
NLP_OF = {"sea": "spea"}
#: IPOPT starts per topology: the candidates with the lowest exact objective. The PEA and SEA are
#: nearly unimodal from their surrogate and scan starts; the SPEA is not (its basins differ by up to 10×).
MAX_STARTS = {"pea": 1, "sea": 1, "spea": 4, "rigid": 1}
#: An objective within this fraction of the rigid actuator's of zero is a (degenerate) optimum, whatever
#: IPOPT's status: every objective is ≥ 0.
DEGENERATE_REL = 1e-6
#: An objective below this fraction of the rigid actuator's is polished again with
#: polish.NEAR_ZERO_EFFORT, whatever the topology.
NEAR_ZERO_REL = 1e-3
#: Topologies whose map cells skip the smooth NLP when a neighbour's optimum is their best start
#: (``_optimise_box``). The SEA's guard against a notch that moved is its reversal kinks, tried in every
#: polish: with local scans alone (2 % steps) continued cells missed by up to 1.5 % (11 × 41 cells).
PREDICTOR_CORRECTOR = ("pea", "sea", "spea")
#: Topologies whose predictor is polished before the guard compares it with the default starts. The
#: SEA's: its optimum sits in a notch that moves from cell to cell, so the neighbour's optimum is often
#: worse than the exact k_s scan's best point until polished (72 of 345 continued SEA cells, 9 × 41
#: cells, 2026-12-15); polished, it won in 61 of them, each within 1e-4 of the full way (IPOPT then the
#: polish), which the others took. Not the PEA's: there a polished predictor that beat every default
#: start still missed a better basin by 12–27 % (4 of 16 cells).
GUARD_AFTER_POLISH = ("sea",)
#: Gear ratios of the scan that starts the joint optimisation of springs and n (log-spaced over the range).
GEAR_SCAN_POINTS = 7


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
    tolerance: ToleranceResult | None = None  # with a spring tolerance: the robust design's band

    @property
    def rank_value(self) -> float:
        """What designs are compared by: ``fun``, or with a tolerance the band's worst (or mean)."""
        return self.fun if self.tolerance is None else self.tolerance.value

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
                "violations": list(self.violations), "solver": self.solver.to_dict(),
                **({"tolerance": self.tolerance.to_dict()} if self.tolerance is not None else {})}


@dataclass(frozen=True)
class DesignStudy:
    """Optimal designs of several topologies for one task, the paper's tuning rules beside them."""

    task: Trajectory
    problem: Problem
    objective: str
    designs: dict          # topology -> TopologyDesign
    rules: dict            # "pea_rule", "sea_rule" -> TopologyDesign (not optimised)
    limits: Limits = Limits()
    tolerance: Tolerance | None = None  # the springs' tolerance the designs are robust to
    #: topology -> the design at its steady winding temperature (design(thermal=True)); else empty
    hot: dict = field(default_factory=dict)

    def __getitem__(self, topology: str) -> TopologyDesign:
        """The optimal design of ``topology``: ``study["sea"].design.k_s``."""
        return self.designs[topology]

    @property
    def best(self) -> str | None:
        """The feasible topology with the lowest objective, with a tolerance the lowest band worst (or
        mean); None if none is feasible."""
        return best_feasible(self.designs)

    def to_dict(self) -> dict:
        return {"task": self.task.to_dict(), "problem": self.problem.name,
                "model": self.problem.model_dict(), "objective": self.objective,
                "designs": [dict(d.to_dict(), **({"hot_winding": self.hot[t].to_dict()} if t in self.hot else {}))
                            for t, d in self.designs.items()],
                "rules": [dict(d.to_dict(), rule=name) for name, d in self.rules.items()],
                "best": self.best, **({"tolerance": self.tolerance.to_dict()} if self.tolerance is not None else {})}


def best_feasible(designs: dict) -> str | None:
    """The topology whose design meets the limits with the lowest ``fun`` (with a tolerance: the lowest
    band worst or mean, ``TopologyDesign.rank_value``; None if none does)."""
    feasible = [d for d in designs.values() if d.feasible]
    return min(feasible, key=lambda d: d.rank_value).topology if feasible else None


def nominal_results(designs: dict) -> dict:
    """``designs`` with each robust design replaced by its nominal optimum (what SPEA starts and a map's
    warm starts continue from, as without a tolerance)."""
    return {t: replace(d, design=d.tolerance.nominal_design) if d.tolerance is not None else d
            for t, d in designs.items()}


# --- one topology ---------------------------------------------------------------------------------------

@dataclass(frozen=True)
class Optimum:
    """What ``optimise_design`` finds (no metrics)."""

    design: Design
    solver: SolverInfo
    variables: np.ndarray = field(repr=False)  # the design vector of the case's layout
    gear_ratio: float | None = None            # the optimal n when it is a design variable
    gear_scan: tuple = ()                      # ((n, objective of the best springs at that n), ...)


def optimise_design(case: Case, starts: list | None = None, predictors: list | None = None,
                    full_polish: bool = False) -> Optimum:
    """The optimal design of one case (a topology for one task, a Trajectory, or for the weighted
    objective of a TaskSet, limits held on every task) and what the solver did (see
    ``optimise_topology`` and taskset_design for the results around it). With ``bounds.gear_ratio``
    the gear ratio is optimised too: the best springs at each n of a log scan of the range, then all
    variables together from the best of them.

    ``starts``: extra starts, model variables (variables.MODEL_VARIABLES; what Design.model_variables
    gives). ``predictors`` (model variables too, e.g. the optima of a map's neighbouring cells,
    extrapolated): continuation as predictor–corrector. They are evaluated with the default starts in
    one exact batch; when one of them is the best, the smooth NLP is skipped and the exact polish
    starts from it (the default starts are the guard: a better basin elsewhere shows in their exact
    values). Otherwise they are starts like the others."""
    t0 = time.perf_counter()
    if case.is_free("gear_ratio"):
        return _optimise_with_gear(case, list(starts or []) + list(predictors or []), t0)
    if not TOPOLOGY_SPECS[case.topology].springs:
        return Optimum(Design("rigid"), SolverInfo("fixed", True, 0, time.perf_counter() - t0,
                                                   message="nothing to optimise"), case.lower, case.gear_ratio)
    candidates = [case.point(c) for c in (starts or [])] + default_starts(case)
    predicted = [case.point(c) for c in (predictors or [])]
    log = SearchLog(full_polish=full_polish)
    x = _optimise_box(case, candidates, log, predicted)
    return Optimum(_design_of(case, x), _solver_info(case.topology, log, t0), x, case.gear_ratio)


def _design_of(case: Case, x) -> Design:
    """The design of the case's topology at the design vector ``x``, its θ_nl within the case's range:
    on the range's edge m_p / k_p can leave it by an ulp (360.00000000000006° for a range to 360°)."""
    design = Design.from_model_variables(case.topology, case.layout.values(x))
    if design.theta_nl_rad is None:
        return design
    return replace(design, theta_nl_rad=min(max(design.theta_nl_rad, case.theta_range[0]), case.theta_range[1]))


def _optimise_with_gear(case: Case, starts: list, t0: float) -> Optimum:
    """Springs and gear ratio together: the optimal springs at each n of a log scan over the range
    (each scan point warm-started from the one before), then all variables from the best two."""
    lo, hi = case.bounds.gear_ratio
    ratios = set(np.geomspace(lo, hi, GEAR_SCAN_POINTS).tolist())
    if lo <= case.problem.gear_ratio <= hi:
        ratios.add(case.problem.gear_ratio)
    scan, previous = [], []
    iterations = 0
    for n in sorted(ratios):
        with warnings.catch_warnings():  # a failed scan point is only a start
            warnings.simplefilter("ignore", SolverWarning)
            opt = optimise_design(case.with_gear_ratio(n), starts + previous)
        iterations += opt.solver.iterations
        previous = [case.layout.model_part(opt.variables)]
        scan.append((n, case.value(opt.variables), opt))
    best = sorted(scan, key=lambda item: item[1])[:2]
    log = SearchLog(iterations=iterations)
    x = _optimise_box(case, [opt.variables for _, _, opt in best], log)
    return Optimum(_design_of(case, x), _solver_info(case.topology, log, t0), x,
                   float(x[case.layout.index("gear_ratio")]), tuple((n, value) for n, value, _ in scan))


def _optimise_box(case: Case, candidates: list, log: SearchLog, predicted=()) -> np.ndarray:
    """The best variables in the box from the candidate starts: the best starts by exact value through
    the smooth continuation, then the exact polish; never worse than the best start. When one of the
    ``predicted`` points is better than every candidate, only the exact polish runs, from it."""
    if predicted and case.topology not in PREDICTOR_CORRECTOR:
        candidates, predicted = list(predicted) + list(candidates), ()  # plain starts
    if predicted:
        predicted = dedupe([case.clip(c) for c in predicted])
        values = case.values(np.array(predicted + [case.clip(c) for c in candidates]).T)
        n = len(predicted)
        best = int(np.argmin(values[:n]))
        guard = values[n:].min(initial=math.inf)  # the best default start's value
        if math.isfinite(values[best]) and (values[best] <= guard or case.topology in GUARD_AFTER_POLISH):
            x = polish_exact(case, predicted[best], log)
            if not log.capped and (values[best] <= guard or case.value(x) < guard):
                log.continued = True  # converged near the predictor: the corrector is done
                return x
            predicted = [x] + predicted  # still moving (e.g. onto a bound) or beaten: the full way, from here too
        candidates = predicted + list(candidates)
    candidates = dedupe([case.clip(c) for c in candidates])
    candidates, start_values = _best_starts(case, candidates, MAX_STARTS[case.topology])
    smooth = _solve_smooth(case, candidates, log)
    x = polish_exact(case, smooth.variables, log)
    if case.value(x) > start_values[0]:
        # IPOPT left the best start's basin for a worse one: polish the start itself instead, so the
        # result is never worse than a start (the SPEA is then never worse than the SEA it started from)
        x = polish_exact(case, candidates[0], log)
    return x


def _best_starts(case: Case, starts: list, keep: int):
    """The ``keep`` starts with the lowest exact objective (one batched evaluation), best first, and
    their values (+inf where a limit breaks)."""
    values = case.values(np.array(starts).T)
    order = np.argsort(values, kind="stable")[:keep]
    return [starts[i] for i in order], values[order]


def _speed_scale(task: Trajectory) -> float:
    """Peak link speed bound Σ h ω (|a_h| + |b_h|) [rad/s]: the scale of the speed smoothing width."""
    total = sum(h * (abs(a) + abs(b)) for h, (a, b) in enumerate(zip(task.cos_rad, task.sin_rad, strict=True), 1))
    return max(total * task.freq_rad_s, 1e-9)


def _solve_smooth(case: Case, starts: list, log: SearchLog) -> NLPSolution:
    """Continuation from several starts: all starts through the first width, the best on through the
    rest. The objective is scaled by the rigid actuator's, the widths by each task's speed and power."""
    tasks = members(case.task)
    scale, power_scale = 0.0, []
    for trajectory, weight in tasks:
        rigid_metrics = evaluate(Design("rigid"), trajectory, problem=case.problem).metrics
        scale += weight * rigid_metrics[OBJECTIVES[case.objective].metric]
        power_scale.append(max(rigid_metrics["peak_mech_power_W"], 1e-9))
    nlp = design_nlp(case.problem, NLP_OF.get(case.topology, case.topology), case.objective, case.limits.active,
                     tuple(t.harmonics for t, _ in tasks), tuple(smooth_samples(t.harmonics) for t, _ in tasks),
                     True, case.layout.gear)
    params = dict(trajectories=[t.parameters() for t, _ in tasks], weights=[w for _, w in tasks],
                  theta_range=case.theta_range, scale=max(scale, 1e-9),
                  limit_values=[getattr(case.limits, k) for k in case.limits.active],
                  lower=case.lower, upper=case.upper)

    def widths(w):
        return [[w * _speed_scale(t), w * p] for (t, _), p in zip(tasks, power_scale, strict=True)]

    schedule = WIDTH_SCHEDULE[case.topology]
    best: NLPSolution | None = None
    best_value = math.inf
    for start in starts:
        sol = nlp.solve(widths=widths(schedule[0]), start=start, peak_start=1.0, **params)
        log.iterations += sol.iterations
        log.starts += 1
        value = case.value(sol.variables)
        if sol.success and value < best_value or best is None:
            best, best_value = sol, value
    for w in schedule[1:]:
        sol = nlp.solve(widths=widths(w), start=best.variables, warm=best, **params)
        log.iterations += sol.iterations
        if sol.success or not best.success:
            best = sol
    log.status, log.success = best.status, best.success
    return best


def _solver_info(topology: str, log: SearchLog, t0: float) -> SolverInfo:
    status = "optimal" if log.success else log.status
    message = "" if log.success else f"IPOPT: {log.status}; the last iterate is kept"
    if not log.success:
        warnings.warn(f"{topology}: {message}", SolverWarning, stacklevel=4)
    return SolverInfo(status, log.success, log.iterations, time.perf_counter() - t0, log.starts,
                      log.polished, message, log.continued)


# --- results --------------------------------------------------------------------------------------------

def bound_flags(case: Case, design: Design, gear_ratio=None) -> tuple[str, ...]:
    """Phrases for the case's free design values (and the optimised gear ratio) that sit on a bound."""
    bounds, fixed = case.bounds, case.fixed
    flags = []

    def near(a, b):
        return abs(a - b) <= 1e-6 * max(1.0, abs(b))

    def at_bounds(label, value, box):
        lo, hi = box
        flags.extend(f"{label} at {side} bound {bound:g}" for side, bound in (("lower", lo), ("upper", hi))
                     if near(value, bound))

    spec = TOPOLOGY_SPECS[case.topology]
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


def _result(case: Case, design: Design, rigid_value, solver_info: SolverInfo, on_bound=(), gear_ratio=None,
            gear_scan=()) -> TopologyDesign:
    """``design`` of the case's topology with its exact metrics (at ``gear_ratio`` if given)."""
    problem = case.problem if gear_ratio is None else case.problem.replace(gear_ratio=gear_ratio)
    task, spec = case.task, TOPOLOGY_SPECS[case.topology]
    ev = evaluate(design, task, problem=problem)
    value = ev.metrics[OBJECTIVES[case.objective].metric]
    nat = natural.natural_frequencies(
        task.offset_rad, problem=problem,
        k_p=None if spec.series_spring and not spec.parallel_spring else design.k_p,
        k_s=design.k_s if spec.series_spring else None)
    ratio = value / rigid_value if rigid_value else None
    return TopologyDesign(case.topology, design, case.objective, value, ev.metrics, ratio, nat, solver_info,
                          tuple(on_bound), tuple(case.limits.violations(ev.metrics)), gear_ratio, tuple(gear_scan))


def optimise_topology(case: Case, rigid_value: float | None = None, starts: list | None = None,
                      predictors: list | None = None, tolerance: Tolerance | None = None) -> TopologyDesign:
    """Best design of one case, a topology for one task (see the module doc for the strategy), with its
    exact metrics; ``rigid_value``: the rigid actuator's objective, for the ratio and the near-zero
    checks. ``starts``: extra starts in model variables (variables.MODEL_VARIABLES); ``predictors``:
    neighbouring tasks' optima to continue from (``optimise_design``). ``tolerance``: the springs'
    manufacturing tolerance (optimise.tolerance): the robust design is searched from the nominal
    optimum, and the result's ``tolerance`` holds its band and the nominal optimum's."""

    def optimised(full_polish: bool) -> TopologyDesign:
        opt = optimise_design(case, starts, predictors, full_polish)
        return _result(case, opt.design, rigid_value, opt.solver, bound_flags(case, opt.design, opt.gear_ratio),
                       opt.gear_ratio, opt.gear_scan)

    result = optimised(False)
    if rigid_value and abs(result.fun) <= NEAR_ZERO_REL * abs(rigid_value) and POLISH_EFFORT[case.topology][2]:
        # an objective near zero is a cone there (e.g. the RMS current of a loss-free actuator at
        # resonance): the capped polish leaves it relative steps of 1e-3 away, so walk on
        result = optimised(True)
    if not result.solver.success and rigid_value and abs(result.fun) <= DEGENERATE_REL * abs(rigid_value):
        # every objective is ≥ 0, so a zero one is the optimum; IPOPT stalls there (e.g. the RMS
        # current's square root has no derivative at zero) and reports a failure
        result = replace(result, solver=replace(
            result.solver, status="optimal", success=True,
            message=f"degenerate optimum: the objective is zero to {DEGENERATE_REL:g} of the rigid "
                    f"actuator's (IPOPT stopped with {result.solver.status})"))
    if tolerance is not None:
        result = _robust_result(case, result, rigid_value, tolerance)
    return result


def _robust_result(case: Case, nominal: TopologyDesign, rigid_value, tolerance: Tolerance) -> TopologyDesign:
    """The robust design (optimise.tolerance.robust_design) from the nominal optimum ``nominal``, with
    its exact metrics and its band beside the nominal optimum's."""
    gear = {"gear_ratio": nominal.gear_ratio} if case.layout.gear else {}
    x0 = case.point(nominal.design.model_variables(), **gear)
    x, worst, mean, band, evaluations, (nominal_worst, nominal_mean) = robust_design(case, x0, tolerance)
    result = nominal
    if tolerance.active and not np.array_equal(x, case.clip(x0)):
        design = _design_of(case, x)
        result = _result(case, design, rigid_value, nominal.solver, bound_flags(case, design, nominal.gear_ratio),
                         nominal.gear_ratio, nominal.gear_scan)
    return replace(result, tolerance=ToleranceResult(tolerance, worst, mean, band.intervals, nominal.design,
                                                     nominal.fun, nominal_worst, nominal_mean, band.size,
                                                     evaluations))


# --- all topologies -------------------------------------------------------------------------------------

def validated_fixed(fixed: dict | None) -> dict:
    """The fixed values given (None entries dropped), checked: k_p ≥ 0, θ_nl finite, k_s > 0."""
    fixed = {k: v for k, v in (fixed or {}).items() if v is not None}
    rules = {"k_p": "nonneg", "theta_nl_rad": "finite", "k_s": "positive"}
    for key, value in fixed.items():
        if key not in rules:
            raise SpringOptError(f"cannot fix '{key}' (k_p, theta_nl_rad or k_s)")
        check_number(value, f"a fixed {key}", rules[key])
    return fixed


#: The default box's stiffness bounds reach this many times the task's own stiffness scale
#: (``default_bounds``; docs/inputs.md, "Design bounds").
BOUND_MARGIN = 2.0


def stiffness_scales(problem: Problem, freq_rad_s: float, gear_ratio: float | None = None) -> tuple[float, float]:
    """The task's own stiffness scales [N·m/rad] at ``freq_rad_s``: for the parallel spring the
    stiffness that cancels the inertia of link and motor, ω² (J_l + n² J_mt) (eq. 5), plus gravity's
    Mgl; for the series spring the link's ω² J_l2 (eq. 12) plus Mgl. The paper's rules ask for the
    first term less Mgl cos θ_o, so a rule never exceeds its scale. ``gear_ratio``: n (default the
    problem's)."""
    n = problem.gear_ratio if gear_ratio is None else gear_ratio
    w2 = freq_rad_s**2
    return (w2 * (problem.J_l_kg_m2 + n**2 * problem.J_mt_kg_m2) + problem.Mgl_Nm,
            w2 * problem.J_l2_kg_m2 + problem.Mgl_Nm)


def default_bounds(problem: Problem, freq_rad_s: float, base: Bounds | None = None) -> Bounds:
    """The design box for tasks up to the fundamental ``freq_rad_s`` [rad/s]: ``base`` (default
    Bounds()) with the upper k_p and k_s bounds raised to BOUND_MARGIN times the task's stiffness
    scales (``stiffness_scales``, at the top of a gear-ratio range) where those are larger, and no
    higher than the accepted k_p and k_s (validate.py). Below about 12 rad/s on the default problem the
    box is Bounds()'s own; at 100 rad/s it reaches 10⁴ N·m/rad for both."""
    base = base or Bounds()
    n = None if base.gear_ratio is None else base.gear_ratio[1]
    scale_p, scale_s = stiffness_scales(problem, float(freq_rad_s), n)
    k_p_high = max(base.k_p[1], min(validate.K_P.high, BOUND_MARGIN * scale_p))
    k_s_high = max(base.k_s[1], min(validate.K_S.high, BOUND_MARGIN * scale_s))
    return replace(base, k_p=(base.k_p[0], k_p_high), k_s=(base.k_s[0], k_s_high))


def task_freq_rad_s(task) -> float:
    """The fundamental [rad/s] of a Trajectory, the highest one of a TaskSet's tasks."""
    return max(trajectory.freq_rad_s for trajectory, _ in members(task))


def check_bounds(bounds) -> Bounds:
    """A Bounds whose stiffness and θ_nl boxes lie in the accepted ranges (validate.py, the CLI's)."""
    if not isinstance(bounds, Bounds):
        raise SpringOptError(f"bounds must be a spring_opt.Bounds, got {type(bounds).__name__}")
    validate.K_P.check_si_span("bounds.k_p", bounds.k_p)
    validate.K_S.check_si_span("bounds.k_s", bounds.k_s)
    validate.THETA_NL.check_si_span("bounds.theta_nl_rad", bounds.theta_nl_rad)
    if bounds.gear_ratio is not None:
        RANGES["gear_ratio"].check(bounds.gear_ratio[0], "bounds.gear_ratio low")
        RANGES["gear_ratio"].check(bounds.gear_ratio[1], "bounds.gear_ratio high")
    return bounds


def design_arguments(problem, objective, topologies, bounds, fixed, limits, task=None):
    """The arguments of design() (and of taskset_design.design_task_set) checked and with their
    defaults: (problem, topologies, bounds, fixed, limits); without ``bounds`` the box scales with
    ``task`` (``default_bounds``)."""
    check_objective(objective)
    problem = load_problem(problem)
    if bounds is None:
        bounds = Bounds() if task is None else default_bounds(problem, task_freq_rad_s(task))
    return (problem, check_topologies(topologies), check_bounds(bounds), validated_fixed(fixed),
            limits or Limits())


#: design() starts compiling its Functions in the background (compile_in_background) once a process
#: has spent this long [s] in design() calls for the same problem, topologies, objective, harmonics and
#: limits on interpreted Functions in at least DESIGN_COMPILE_AFTER_CALLS such calls, at the start of
#: its next one. The libraries are once per
#: machine for every problem and under a second of CPU each, so a process that designs again soon
#: repays them: ten varied tasks three times after a first call ran 100 ms a design with 1 s, against
#: 188 ms with 2 s and 218 ms with 10 s (warm cache: 99 ms; bench_fast.py part 5, 2026-12-20). A
#: command that calls design() once or twice per key (``spring-opt design``, the gait, a task set's
#: designs of its members: knee_tasks has two one-harmonic tasks) compiles nothing, so its second core
#: stays with it. At most
#: DESIGN_COMPILE_SETS such sets a process, so that a loop over many problems (or a test suite) does not
#: fill the machine with compilers; a map or ``precompile`` has no such rule.
DESIGN_COMPILE_AFTER_S = 1.0
DESIGN_COMPILE_AFTER_CALLS = 3
DESIGN_COMPILE_SETS = 2
_design_time: dict = {}     # what -> [seconds spent in design() on interpreted Functions, calls]
_design_started: set = set()


def _design_key(problem, topologies, objective, task, limits, bounds):
    harmonics = getattr(task, "harmonics", None)
    return None if harmonics is None else (problem, tuple(topologies), objective, harmonics, limits.active,
                                           bounds.gear_ratio is not None)


def _compile_for_design(problem, topologies, objective, task, limits, bounds):
    """At the start of a design() call: switch to the libraries that appeared (refresh_compiled) and,
    once DESIGN_COMPILE_AFTER_S were spent on these Functions interpreted in DESIGN_COMPILE_AFTER_CALLS
    calls, start compiling them in the background. Returns what the call's time is counted against
    (None: nothing to count)."""
    refresh_compiled()
    what = _design_key(problem, topologies, objective, task, limits, bounds)
    if what is None or not compiled.interpreted():
        return None
    seconds, calls = _design_time.get(what, (0.0, 0))
    if (what not in _design_started and seconds >= DESIGN_COMPILE_AFTER_S and calls >= DESIGN_COMPILE_AFTER_CALLS
            and len(_design_started) < DESIGN_COMPILE_SETS):
        _design_started.add(what)
        compile_in_background(problem=problem, topologies=topologies, objective=objective, harmonics=what[3],
                              limits=limits, gear=what[5])
    return what


def _count_design_time(what, seconds: float) -> None:
    if what is not None and what not in _design_started and (what in _design_time or len(_design_time) < 64):
        spent, calls = _design_time.get(what, (0.0, 0))
        _design_time[what] = (spent + seconds, calls + 1)


#: The violation of a design whose winding runs away (design(thermal=True)).
RUNAWAY = "winding_temperature: thermal runaway (the copper loss outgrows the cooling)"


def design(task: Trajectory, *, problem=None, topologies=DEFAULT_TOPOLOGIES, objective: str = "energy_elec",
           bounds: Bounds | None = None, fixed: dict | None = None, limits: Limits | None = None,
           tolerance: Tolerance | None = None, thermal: bool = False,
           ambient_C: float = DEFAULT_AMBIENT_C) -> DesignStudy:
    """Optimal spring per topology for one task, and the paper's tuning rules beside them.

    ``fixed``: values held, by name ``k_p``, ``theta_nl_rad``, ``k_s`` (applied to the topologies that
    have them). ``limits``: optional actuator limits (objectives.Limits). ``tolerance``: the springs'
    manufacturing tolerance (optimise.tolerance.Tolerance): each design is then the robust one, and
    ``best`` the topology with the least band worst case (or mean). ``thermal``: also each design at
    its steady winding temperature at ``ambient_C`` [°C] (``DesignStudy.hot``; the problem must give the
    motor's thermal resistances); the optimisation stays on the 25 °C resistance, and a design whose
    winding runs away is infeasible (``RUNAWAY``).
    """
    label = problem_label(problem)
    check_task(task)
    problem, topologies, bounds, fixed, limits = design_arguments(problem, objective, topologies, bounds, fixed,
                                                                  limits, task)
    check_tolerance(tolerance)
    if thermal:
        thermal_resistance_K_W(problem, label)  # refused before the optimisation, naming the file
        check_ambient_C(ambient_C)
    counted, t0 = _compile_for_design(problem, topologies, objective, task, limits, bounds), time.perf_counter()
    rigid_value = evaluate(Design("rigid"), task, problem=problem).metrics[OBJECTIVES[objective].metric]
    designs = {}
    for t in sorted(topologies, key=lambda name: name == "spea"):  # SPEA last: it starts from PEA, SEA
        starts = spea_starts(nominal_results(designs), bounds) if t == "spea" else None
        designs[t] = optimise_topology(Case(problem, task, t, objective, limits, bounds, fixed), rigid_value, starts,
                                       tolerance=tolerance)
    designs = {t: designs[t] for t in topologies}
    rules = {f"{t}_rule": _result(Case(problem, task, t, objective, limits, bounds, fixed), d,
                                  rigid_value, SolverInfo("rule", True, 0, 0.0, message="paper's tuning rule"))
             for t, d in tuning_rule_designs(task, problem).items() if d is not None}
    hot = {t: hot_winding(d.design, task, problem=problem, ambient_C=ambient_C, gear_ratio=d.gear_ratio,
                          metrics=d.metrics) for t, d in designs.items()} if thermal else {}
    for t, h in hot.items():  # no steady temperature: the design cannot run the task, as select rates it
        if h.runaway:
            designs[t] = replace(designs[t], violations=designs[t].violations + (RUNAWAY,))
    _count_design_time(counted, time.perf_counter() - t0)
    return DesignStudy(task, problem, objective, designs, rules, limits, tolerance, hot)


def compiled_identities(problem: Problem, topologies, objective: str, harmonics: int, limit_kinds=(),
                        gear: bool = False) -> list[str]:
    """The compile identities of ``compiled_functions`` (cheap: nothing is built)."""
    samples = exact_samples(harmonics)
    return [identity for t in topologies if t != "rigid"
            for identity in objective_split_identities(problem, t, objective, harmonics, limit_kinds, gear)] + [
        period_identity(problem, harmonics, samples, which) for which in ("metrics", "series")]


def compiled_functions(problem: Problem, topologies, objective: str, harmonics: int, limit_kinds=(),
                       gear: bool = False) -> list:
    """The (Function, identity) pairs the optimiser calls most for these topologies (compiled.py): the
    objective of each topology with springs (its two parts, case.objective_split), and the exact
    metrics and series."""
    functions = [part for t in topologies if t != "rigid"
                 for part in objective_split(problem, t, objective, harmonics, limit_kinds, gear)]
    functions += period_expressions(problem, harmonics, exact_samples(harmonics), False)  # metrics, series
    return list(zip(functions, compiled_identities(problem, topologies, objective, harmonics, limit_kinds, gear),
                    strict=True))


def compile_in_background(*, problem=None, topologies=DEFAULT_TOPOLOGIES, objective: str = "energy_elec",
                          harmonics: int = 1, limits: Limits | None = None, gear: bool = False) -> compiled.Pending:
    """Start compiling what ``precompile`` compiles, without waiting (compiled.start): the caller goes
    on interpreted, and ``refresh_compiled()`` at its natural points switches to each library as it
    appears. Returns the compiles' ``compiled.Pending``."""
    problem = load_problem(problem)
    check_objective(objective)
    kinds = (limits or Limits()).active
    return compiled.start(compiled_functions(problem, check_topologies(topologies), objective, harmonics, kinds,
                                             gear))


#: The caches that hold looked-up Functions: cleared when an awaited library appears (compiled.refresh).
compiled.register_cache(objective_function.cache_clear)
compiled.register_cache(period_functions.cache_clear)


def refresh_compiled() -> bool:
    """Switch to the compiled libraries that appeared since the last call (compiled.refresh): cheap,
    called per design, per map cell and per batch. The results are the same either way, to round-off
    (tests/test_background_compile.py)."""
    return compiled.refresh()


def precompile(*, problem=None, topologies=DEFAULT_TOPOLOGIES, objective: str = "energy_elec", harmonics: int = 1,
               limits: Limits | None = None) -> int:
    """Compile the exact Functions the optimiser calls most (compiled.py), and wait: the objective of
    each of these topologies and the full metrics and series, once per machine: a few seconds each,
    in parallel, for a 5-8× faster exact evaluation afterwards in every process. Returns how many were
    compiled (0: all cached, or no C compiler, in which case everything stays interpreted).
    ``compile_in_background`` is the same without the wait."""
    done = compile_in_background(problem=problem, topologies=topologies, objective=objective, harmonics=harmonics,
                                 limits=limits).wait()
    if done:  # lookups made before now found no library
        objective_function.cache_clear()
        period_functions.cache_clear()
    refresh_compiled()
    return done
