"""The design NLP on the smooth (or exact) model, built once and re-solved with the task as parameters.

Decision variables are the model's (k_p, m_p = k_p θ_nl, c_s = 1/k_s), each with a nominal scale
(rockit/do-mpc style), plus an epigraph variable for peak objectives. A fixed value is a bound only
(lbx = ubx), and the θ_nl range is the pair of linear constraints
θ_lo k_p ≤ m_p ≤ θ_hi k_p with θ_lo, θ_hi as parameters; the problem's values are parameters too; so
one NLP per (objective, limit kinds, trajectory size, topology, sea_reversal reading) serves every task,
every fixing and every problem; absent variables of a topology are folded to zero in the expressions
(the topology's variables.Layout), which keeps the PEA's NLP small (the SEA solves the SPEA's, its
k_p and m_p held at 0 by their bounds: optimise.design.NLP_OF).
"""

from __future__ import annotations

import contextlib
import functools
import time
from dataclasses import dataclass

import casadi as ca
import numpy as np

from ..model import buffered
from ..model.period import PROBLEM_FIELDS, common_values, design_period, problem_vector
from ..model.problem import Problem
from ..model.topology import TOPOLOGY_SPECS
from ..model.variables import Layout
from .objectives import OBJECTIVES

#: Samples per period in the smooth NLP for a task of up to four harmonics (``smooth_samples``); the exact
#: polish and all reported metrics use model.exact_samples.
OPT_SAMPLES = 64


def smooth_samples(harmonics: int) -> int:
    """Samples per period of the smooth NLP for a K-harmonic task: OPT_SAMPLES up to 4 harmonics, then
    16 per harmonic. The NLP only has to land in the right basin for the exact polish, and its build
    time grows with the samples (7 harmonics: 3 s cold at 64, 10 s at 256)."""
    return max(OPT_SAMPLES, 16 * harmonics)


#: IPOPT solves running in this process (``solving``), and whether an interrupt waits for them.
_solves = {"running": 0, "interrupted": False}


@contextlib.contextmanager
def solving():
    """Around an IPOPT solve (milliseconds): an interrupt handler that asks ``defer_interrupt`` during
    it has its KeyboardInterrupt raised here once the solve returns. Raised inside the solve, it makes
    CasADi print a warning line of its own and stop IPOPT, where the command line promises one line
    (cli/interrupts.py)."""
    _solves["running"] += 1
    try:
        yield
    finally:
        _solves["running"] -= 1
        if _solves["interrupted"] and _solves["running"] == 0:
            _solves["interrupted"] = False
            raise KeyboardInterrupt


def defer_interrupt() -> bool:
    """Whether an interrupt arriving now waits for the running IPOPT solve (``solving``), which then
    raises it; False when no solve runs (the caller raises it itself)."""
    if _solves["running"]:
        _solves["interrupted"] = True
        return True
    return False


#: ``no_nlp_grad`` (with ``calc_lam_p`` off, which needs it): nlpsol does not build the gradient of the
#: Lagrangian in x and p, which only serves the multipliers of the parameters, never read here. It is
#: a second full derivative of the unrolled model: without it the six smooth NLPs of the knee_tasks
#: set build in 0.44 s instead of 0.93 s, and a task set's assembled solver in 5 ms instead of 0.15 s
#: (its MX gradient differentiated the tasks' SX gradients again). IPOPT's iterates are the same.
IPOPT_OPTIONS = {
    "ipopt.print_level": 0, "ipopt.sb": "yes", "print_time": False,
    "ipopt.tol": 1e-8, "ipopt.acceptable_tol": 1e-6, "ipopt.max_iter": 100,
    "ipopt.mu_strategy": "adaptive",
    "no_nlp_grad": True, "calc_lam_p": False,
}


@dataclass(frozen=True)
class NLPSolution:
    variables: np.ndarray   # (k_p, m_p, c_s[, n]), unscaled
    objective: float        # smooth objective, unscaled
    status: str
    success: bool
    iterations: int
    wall_s: float
    x_scaled: np.ndarray


class DesignNLP:
    """IPOPT for one (problem, objective, limit kinds, tasks' harmonics, samples), on the smooth model
    or, for the final polish, on the exact one (whose derivatives are those of the active branch).

    ``harmonics`` holds one entry per task: a single task is ``(K,)``; a task set minimises the
    weighted sum of the tasks' objectives (weights are parameters) with the limits on every task.
    ``gear``: the gear ratio n is a fourth variable. The problem's values are parameters of the
    solver (``_solver``), so one build serves every problem and every catalogue pair (a whole-catalogue
    ``select`` designs 16 pairs); this object holds the problem's values for it.
    """

    def __init__(self, problem: Problem, topology: str, objective: str, limit_kinds: tuple[str, ...],
                 harmonics: tuple[int, ...], n_samples, smooth: bool, gear: bool = False):
        samples = tuple(n_samples) if isinstance(n_samples, tuple | list) else (n_samples,) * len(harmonics)
        self.solver, self.n_g = _solver(problem.sea_reversal, topology, objective, tuple(limit_kinds),
                                        tuple(harmonics), samples, smooth, gear)
        layout = TOPOLOGY_SPECS[topology].layout(gear)
        self.peak = OBJECTIVES[objective].peak
        self.n_tasks = len(harmonics)
        self.n_model = layout.size
        self.scales = layout.scales
        self.n_var = self.n_model + (self.n_tasks if self.peak else 0)
        self.problem_values = problem_vector(problem)
        self._common = [common_values(k, n, smooth, layout) for k, n in zip(harmonics, samples, strict=True)]

    def parameters(self, trajectories: list, widths: list, weights, theta_range, scale: float,
                   limit_values) -> np.ndarray:
        """The solver's parameter vector p (``_solver``): one trajectory parameter vector and one pair
        of widths per task, and the common values of each task's samples computed from them
        (period.common_values: the arithmetic no design variable enters, outside the NLP's graph)."""
        common = [buffered.call(fn, trajectory, width, self.problem_values)[0].ravel(order="F")
                  for fn, trajectory, width in zip(self._common, trajectories, widths, strict=True)]
        return np.concatenate([*trajectories, *widths, *common, weights, theta_range, [scale], limit_values,
                               self.problem_values])

    def solve(self, trajectories: list, widths: list, weights, theta_range, scale: float, limit_values,
              lower: np.ndarray, upper: np.ndarray, start: np.ndarray,
              warm: NLPSolution | None = None, peak_start: float | None = None) -> NLPSolution:
        """Minimise from ``start`` (unscaled (k_p, m_p, c_s[, n])), or from ``warm``'s solution, within
        [lower, upper]; one trajectory parameter vector and one pair of widths per task."""
        n_peak = self.n_tasks if self.peak else 0
        lbx = np.concatenate([lower / self.scales, np.zeros(n_peak)])
        ubx = np.concatenate([upper / self.scales, np.full(n_peak, np.inf)])
        if warm is not None:
            x0 = warm.x_scaled
        else:
            x0 = np.concatenate([start / self.scales, np.full(n_peak, peak_start or 1.0)])
        x0 = np.clip(x0, lbx, ubx)
        p = self.parameters(trajectories, widths, weights, theta_range, scale, limit_values)
        args = dict(x0=x0, p=p, lbx=lbx, ubx=ubx, lbg=np.zeros(self.n_g), ubg=np.full(self.n_g, np.inf))
        t0 = time.perf_counter()
        with solving():
            out = self.solver(**args)
        wall = time.perf_counter() - t0
        stats = self.solver.stats()
        x_scaled = np.asarray(out["x"]).ravel()
        return NLPSolution(
            variables=x_scaled[:self.n_model] * self.scales, objective=float(out["f"]) * scale,
            status=stats["return_status"], success=bool(stats["success"]),
            iterations=int(stats["iter_count"]), wall_s=wall, x_scaled=x_scaled)


@functools.lru_cache(maxsize=64)
def _solver(sea_reversal: str, topology: str, objective: str, limit_kinds: tuple[str, ...], harmonics: tuple[int, ...],
            n_samples: tuple[int, ...], smooth: bool, gear: bool) -> tuple[ca.Function, int]:
    """(the IPOPT solver, its number of constraints) of DesignNLP: the decision variables x (scaled
    model variables, then an epigraph variable per task for a peak objective), the parameters p =
    (trajectories, widths, the tasks' common values, weights, θ_lo, θ_hi, scale, limit values,
    PROBLEM_FIELDS values: ``DesignNLP.parameters``). A task set is assembled from its tasks' own
    solvers (``_task_set_solver``)."""
    if len(harmonics) > 1:
        return _task_set_solver(sea_reversal, topology, objective, limit_kinds, harmonics, n_samples, smooth, gear)
    return unrolled_solver(sea_reversal, topology, objective, limit_kinds, harmonics, n_samples, smooth, gear)


def unrolled_solver(sea_reversal: str, topology: str, objective: str, limit_kinds: tuple[str, ...],
                    harmonics: tuple[int, ...], n_samples: tuple[int, ...], smooth: bool,
                    gear: bool) -> tuple[ca.Function, int]:
    """``_solver`` as one SX graph of all tasks (period.design_period: the arithmetic that reads the
    design variables), differentiated by nlpsol: a single task's, and the reference the assembled
    task-set solver is tested against (tests/test_taskset.py)."""
    spec = OBJECTIVES[objective]
    n_tasks = len(harmonics)
    layout = TOPOLOGY_SPECS[topology].layout(gear)
    n_model = layout.size
    x = ca.SX.sym("x", n_model + (n_tasks if spec.peak else 0))
    variables = x[:n_model] * layout.scales
    theta_lo, theta_hi, scale = ca.SX.sym("theta_lo"), ca.SX.sym("theta_hi"), ca.SX.sym("scale")
    weights = ca.SX.sym("weights", n_tasks)
    limit_values = ca.SX.sym("limits", len(limit_kinds))
    values = ca.SX.sym("problem", len(PROBLEM_FIELDS))
    k_p, m_p = variables[layout.index("k_p")], variables[layout.index("m_p")]
    g = [m_p - theta_lo * k_p, theta_hi * k_p - m_p]
    f = 0
    trajectories, widths, commons = [], [], []
    for i, (k, n) in enumerate(zip(harmonics, n_samples, strict=True)):
        sym, sym_common = design_period(sea_reversal, k, n, smooth, layout)
        trajectory, width = ca.SX.sym(f"trajectory_{i}", sym.trajectory.numel()), ca.SX.sym(
            f"widths_{i}", sym.widths.numel())
        common = ca.SX.sym(f"common_{i}", sym_common.numel())
        trajectories.append(trajectory)
        widths.append(width)
        commons.append(common)
        # this task's objective and constraints on the model's own symbols, then substituted once
        if spec.peak:
            epigraph = x[n_model + i] * scale
            row = sym.series[spec.peak_row]
            task_f = weights[i] * x[n_model + i]
            # epigraph ≥ row (and ≥ −row when two-sided) at every sample
            task_g = [ca.vec(epigraph - row)] + ([ca.vec(epigraph + row)] if spec.two_sided else [])
        else:
            task_f = weights[i] * sym.metrics[spec.metric] / scale
            task_g = []
        for j, kind in enumerate(limit_kinds):
            if kind == "current_rms_A":
                task_g.append(limit_values[j] ** 2 - sym.metrics["current_rms_A"] ** 2)
                continue
            for row, factor in bounded_rows(kind, sym.series, sym.variables, layout):
                task_g += [ca.vec(factor - row / limit_values[j]), ca.vec(factor + row / limit_values[j])]
        task_f, *task_g = ca.substitute([task_f, *task_g],
                                        [ca.vertcat(sym.variables, sym.trajectory, sym.widths, ca.vec(sym_common),
                                                    sym.problem)],
                                        [ca.vertcat(variables, trajectory, width, common, values)])
        f += task_f
        g += task_g
    g = ca.vertcat(*g)
    p = ca.vertcat(*trajectories, *widths, *commons, weights, theta_lo, theta_hi, scale, limit_values, values)
    return ca.nlpsol("design", "ipopt", {"x": x, "p": p, "f": f, "g": g}, IPOPT_OPTIONS), g.numel()


def _task_set_solver(sea_reversal: str, topology: str, objective: str, limit_kinds: tuple[str, ...],
                     harmonics: tuple[int, ...], n_samples: tuple[int, ...], smooth: bool,
                     gear: bool) -> tuple[ca.Function, int]:
    """``_solver`` of a task set, from its tasks' own single-task solvers, which the tasks' own designs
    built already: the objective is the sum of theirs (each with its weight), the constraints the θ_nl
    cone once and then each task's rows, and IPOPT's gradient, constraint Jacobian and Hessian of the
    Lagrangian are the sums of the tasks' own SX ones (the cone is linear: its Hessian is zero). Nothing
    is differentiated again: the knee_tasks set's three NLPs took 1.9 s to build as one unrolled graph.
    A task's x is the model variables and, for a peak objective, its own epigraph variable."""
    spec = OBJECTIVES[objective]
    layout = TOPOLOGY_SPECS[topology].layout(gear)
    n_model, n_tasks = layout.size, len(harmonics)
    n_width = 2 if smooth else 0
    parts = [_solver(sea_reversal, topology, objective, limit_kinds, (k,), (n,), smooth, gear)[0]
             for k, n in zip(harmonics, n_samples, strict=True)]
    x = ca.MX.sym("x", n_model + (n_tasks if spec.peak else 0))
    trajectories = [ca.MX.sym(f"trajectory_{i}", 2 + 2 * k) for i, k in enumerate(harmonics)]
    widths = [ca.MX.sym(f"widths_{i}", n_width) for i in range(n_tasks)]
    commons = [ca.MX.sym(f"common_{i}", design_period(sea_reversal, k, n, smooth, layout)[1].numel())
               for i, (k, n) in enumerate(zip(harmonics, n_samples, strict=True))]
    weights = ca.MX.sym("weights", n_tasks)
    rest = ca.MX.sym("rest", 3 + len(limit_kinds) + len(PROBLEM_FIELDS))  # θ_lo, θ_hi, scale, limits, problem
    p = ca.vertcat(*trajectories, *widths, *commons, weights, rest)
    # task i's own x is the rows ``picks[i]`` of the set's x, its p its own trajectory, widths, common values, weight
    picks = [ca.DM(ca.Sparsity.triplet(n_model + spec.peak, x.numel(), list(range(n_model + spec.peak)),
                                       list(range(n_model)) + ([n_model + i] if spec.peak else [])), 1.0)
             for i in range(n_tasks)]
    pieces = [(pick, pick @ x, ca.vertcat(trajectories[i], widths[i], commons[i], weights[i], rest), part)
              for i, (pick, part) in enumerate(zip(picks, parts, strict=True))]
    g_rows = [part.get_function("nlp_g").numel_out(0) - 2 for part in parts]  # each task's rows after the cone
    lam_f, lam_g = ca.MX.sym("lam_f"), ca.MX.sym("lam_g", 2 + sum(g_rows))
    f, g, grad, jac, hess = 0, [], 0, [], 0
    start = 2
    for (pick, x_i, p_i, part), rows in zip(pieces, g_rows, strict=True):
        f_i, grad_i = part.get_function("nlp_grad_f")(x_i, p_i)
        g_i, jac_i = part.get_function("nlp_jac_g")(x_i, p_i)
        hess_i = part.get_function("nlp_hess_l")(x_i, p_i, lam_f, ca.vertcat(lam_g[:2], lam_g[start:start + rows]))
        f, grad, hess = f + f_i, grad + pick.T @ grad_i, hess + pick.T @ hess_i @ pick
        g += [g_i[:2]] * (not g) + [g_i[2:]]
        jac += [jac_i[:2, :] @ pick] * (not jac) + [jac_i[2:, :] @ pick]
        start += rows
    g, jac = ca.vertcat(*g), ca.vertcat(*jac)
    options = dict(IPOPT_OPTIONS,
                   grad_f=ca.Function("grad_f", [x, p], [f, grad], ["x", "p"], ["f", "grad_f_x"]),
                   jac_g=ca.Function("jac_g", [x, p], [g, jac], ["x", "p"], ["g", "jac_g_x"]),
                   hess_lag=ca.Function("hess_lag", [x, p, lam_f, lam_g], [ca.triu(hess)],
                                        ["x", "p", "lam_f", "lam_g"], ["triu_hess_gamma_x_x"]))
    return ca.nlpsol("design", "ipopt", {"x": x, "p": p, "f": f, "g": g}, options), g.numel()


def bounded_rows(kind: str, series: dict, variables, layout: Layout) -> list:
    """(row, factor) pairs of a per-sample limit kind (objectives.LIMIT_KINDS): the limit holds when
    |row| ≤ factor · limit at every sample. ``layout`` names ``variables`` and says which springs the
    topology has; the
    parallel spring's deflection |θ − θ_nl| ≤ δ is written |k_p (θ − θ_nl)| ≤ k_p δ, so that it stays
    smooth (and binds the constant-torque spring k_p → 0 as it should)."""
    has_parallel, has_series = "k_p" in layout, "c_s" in layout
    k_p, c_s = variables[layout.index("k_p")], variables[layout.index("c_s")]
    series_torque, parallel_torque = series["series_spring_torque_Nm"], series["parallel_spring_torque_Nm"]
    if kind == "voltage_V":
        return [(series["voltage_V"], 1.0)]
    if kind == "current_peak_A":
        return [(series["current_A"], 1.0)]
    if kind == "motor_speed_rad_s":
        return [(series["motor_speed_rad_s"], 1.0)]
    if kind == "spring_torque_Nm":
        return [(series_torque, 1.0)] * has_series + [(parallel_torque, 1.0)] * has_parallel
    if kind == "spring_deflection_rad":
        return [(series_torque * c_s, 1.0)] * has_series + [(parallel_torque, k_p)] * has_parallel
    raise ValueError(f"no per-sample form for limit {kind}")


def limit_metric(kind: str, sym, layout: Layout):
    """The exact period metric a limit kind bounds (objectives.LIMIT_KINDS), on ``sym``'s variables:
    the peak of |row| / factor over ``bounded_rows``, +inf for a deflection of a constant-torque
    parallel spring (k_p = 0, m_p ≠ 0), 0 when the topology has no such spring."""
    if kind == "current_rms_A":
        return sym.metrics["current_rms_A"]
    peaks = []
    for row, factor in bounded_rows(kind, sym.series, sym.variables, layout):
        peak = ca.mmax(ca.fabs(row))
        if isinstance(factor, float):
            peaks.append(peak / factor)
        else:
            peaks.append(ca.if_else(factor > 0, peak / factor, ca.if_else(peak > 0, ca.inf, 0)))
    return ca.mmax(ca.vertcat(*peaks)) if peaks else ca.DM(0)  # DM: joins SX and MX expressions alike


@functools.lru_cache(maxsize=64)
def design_nlp(problem: Problem, topology: str, objective: str, limit_kinds: tuple[str, ...],
               harmonics: tuple[int, ...], n_samples, smooth: bool = True, gear: bool = False) -> DesignNLP:
    """The NLP for ``problem``, its solver built on first use and cached (one per structure: every
    problem shares it). ``n_samples``: samples per period, one for all tasks or a tuple, one per task."""
    return DesignNLP(problem, topology, objective, limit_kinds, harmonics, n_samples, smooth, gear)
