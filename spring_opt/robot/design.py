"""Jointly optimal springs for every configuration of a multi-joint robot (issue 20, section 6).

A configuration gives each actuated joint a topology ({joint: "rigid" | "pea" | "sea" | "spea"}) and
names the biarticular springs it carries. The structure of the problem decides how it is searched:

* **Decoupled.** The link trajectory is prescribed, so with monoarticular springs only, joint j's
  metrics depend on joint j's springs only. When the objective is a sum over the joints (the
  energies) and the bus does not couple it, the optimum of a configuration is each joint's own
  optimum for its topology: n·|topologies| small searches, and every configuration is assembled from
  them (not 3ⁿ NLPs). The net electrical energy is the same on both buses (the bus sums powers that
  are integrated anyway); only the shared bus's no-regeneration clip couples the joints.
* **Coupled.** A biarticular spring, or the shared bus's clip: one search over all the
  configuration's variables, from the decoupled optimum and the convex start.
* **Convex start.** With η = 1 and no series spring the motor torques are affine in
  (k_p, m_p = k_p θ_nl, k_b, m_b = k_b x_0), so the net electrical energy is a convex quadratic in
  them: R∫I² dt (the copper losses) plus a term linear in the design. Its gradient and Hessian are
  taken by central differences of the exact η = 1 model (exact for a quadratic) and it is minimised
  with cvxpy over the box and the cones θ_lo k_p ≤ m_p ≤ θ_hi k_p, −R k_b ≤ m_b ≤ R k_b.

Each search (``_search``): the starts ranked by their exact value, IPOPT on the smooth model from the
best of them, then a compass polish on the exact model; the result is never worse than its best start.
All reported metrics are ``evaluate_robot``'s, the exact model's.
"""

from __future__ import annotations

import dataclasses
import functools
import itertools
import math
import time
import warnings
from dataclasses import dataclass, field

import casadi as ca
import numpy as np

from ..errors import SolverWarning, SpringOptError
from ..model.period import exact_samples
from ..model.topology import TOPOLOGY_SPECS, Design, check_topologies
from ..model.trajectory import sample_numeric
from ..model.variables import VARIABLES
from ..optimise.case import LIMIT_RTOL, Bounds, dedupe
from ..optimise.nlp import IPOPT_OPTIONS, smooth_samples, solving
from ..optimise.objectives import LIMIT_KINDS, OBJECTIVES, Limits, check_objective
from .evaluate import evaluate_robot
from .model import robot_period_function
from .springs import BIARTICULAR_VARIABLES, K_B_BOUNDS_N_M, Biarticular

#: Objectives that are sums over the joints of a joint's own metric (what decoupling needs).
SEPARABLE = ("energy_elec", "energy_elec_noregen", "energy_mech")
#: Objectives the robot design offers: the separable ones (the per-joint peaks are not one number).
ROBOT_OBJECTIVES = SEPARABLE
#: Topologies designed per joint when none are named.
ROBOT_TOPOLOGIES = ("rigid", "pea", "sea")
BUSES = ("separate", "shared")
#: Default monoarticular box (optimise.case.Bounds' defaults): k_p [N·m/rad], θ_nl [rad], k_s [N·m/rad].
K_P_RANGE, THETA_NL_RANGE, K_S_RANGE = Bounds().k_p, Bounds().theta_nl_rad, Bounds().k_s  # the single joint's box
#: Default biarticular stiffness range [N/m] (issue 20, section 8).
K_B_RANGE = K_B_BOUNDS_N_M
#: Per search kind (a joint's topology alone, or "coupled"): the smoothing widths relative to each
#: joint's peak link speed and rigid peak mechanical power, one IPOPT stage each, and how many of the
#: best starts (by exact value) go through them. As optimise.design's WIDTH_SCHEDULE and MAX_STARTS: the
#: PEA and SEA are nearly unimodal from their convex and scan starts; the SPEA is not. The coupled
#: searches start from the decoupled optimum and the convex start: on the leg (its 9 configurations with
#: hip_knee) the best of them alone gave the same optima to 1e-5 as the best two, in half the time.
WIDTH_SCHEDULE = {"pea": (2e-2,), "sea": (2e-2,), "spea": (1e-1, 2e-2), "coupled": (1e-1, 2e-2)}
MAX_STARTS = {"pea": 1, "sea": 1, "spea": 3, "coupled": 1}
#: Log-spaced exact scan of k_s that seeds each series spring's starts.
SEA_SCAN_POINTS = 16
#: The compass polish starts with steps of POLISH_FIRST_STEP relative to each value (or 1 % of its
#: scale) and stops when they are below POLISH_STEP_RTOL: on the leg the polish gains 1e-6 to 2e-4
#: over IPOPT's smooth optimum, so steps of 1e-5 leave well under the 1e-3 the design is held to.
POLISH_FIRST_STEP = 1e-3
POLISH_STEP_RTOL = 1e-5
#: Iterations of the polish per search kind: the coupled searches (up to 2 + 2 per joint variables,
#: 2 (variables + cones) trial points an iteration) start from IPOPT's smooth optimum, which the polish
#: improves by 1e-5 to 2e-4 on the leg.
POLISH_MAX_ITERATIONS = {"pea": 20, "sea": 20, "spea": 30, "coupled": 8}
#: ... or when its last POLISH_STALL iterations gained less than POLISH_STALL_RTOL together (crawling
#: along a valley: as optimise.polish's STALL_ITERATIONS).
POLISH_STALL, POLISH_STALL_RTOL = 4, 1e-6


# --- the search box ---------------------------------------------------------------------------------------

@dataclass(frozen=True)
class Box:
    """The design vector of one search: ``names`` (the model's layout), ``lower`` ≤ x ≤ ``upper`` (a
    fixed or absent variable has lower = upper), ``scales``, and the cones lo·x[k] ≤ x[m] ≤ hi·x[k] of
    each preload (m_p = k_p θ_nl within the θ_nl range, m_b = k_b x_0 within the x_0 range)."""

    names: tuple[str, ...]
    lower: np.ndarray
    upper: np.ndarray
    scales: np.ndarray
    cones: tuple  # ((index of the stiffness, index of the preload, lo, hi), ...)

    @property
    def free(self) -> np.ndarray:
        return np.flatnonzero(self.lower < self.upper)

    def index(self, name: str) -> int:
        return self.names.index(name)

    def clip(self, x) -> np.ndarray:
        """``x`` (one point or rows of points) moved into the box, each preload into its cone."""
        x = np.clip(np.asarray(x, float), self.lower, self.upper)
        for k, m, lo, hi in self.cones:
            x[..., m] = np.clip(x[..., m], lo * x[..., k], hi * x[..., k])
        return x

    def values(self, x) -> dict:
        return dict(zip(self.names, np.asarray(x, float), strict=True))


def _scale(name: str) -> float:
    """Nominal scale of a robot variable "joint.k_p" or "spring.k_b"."""
    kind = name.rsplit(".", 1)[-1]
    return VARIABLES[kind].scale if kind in VARIABLES else BIARTICULAR_VARIABLES[kind].scale


def _box(names, configuration: dict, biarticular: tuple, free_joints=None) -> Box:
    """The box of a configuration over the model's variable ``names``: each joint's topology's own
    variables free (only those of ``free_joints`` when given; the others held at 0), every
    biarticular spring's k_b and m_b within their bounds (fixed where the spring gives them)."""
    lower, upper = np.zeros(len(names)), np.zeros(len(names))
    cones = []
    index = {n: i for i, n in enumerate(names)}
    for joint, topology in configuration.items():
        if free_joints is not None and joint not in free_joints:
            continue
        spec = TOPOLOGY_SPECS[topology]
        if spec.parallel_spring:
            k, m = index[f"{joint}.k_p"], index[f"{joint}.m_p"]
            upper[k] = K_P_RANGE[1]
            lower[m], upper[m] = THETA_NL_RANGE[0] * K_P_RANGE[1], THETA_NL_RANGE[1] * K_P_RANGE[1]
            cones.append((k, m, *THETA_NL_RANGE))
        if spec.series_spring:
            c = index[f"{joint}.c_s"]
            lower[c], upper[c] = 1.0 / K_S_RANGE[1], 1.0 / K_S_RANGE[0]
    for spring in biarticular:
        k, m = index[f"{spring.name}.k_b"], index[f"{spring.name}.m_b"]
        k_lo, k_hi = K_B_RANGE if spring.k_b is None else (spring.k_b, spring.k_b)
        x_lo, x_hi = _x0_range(spring) if spring.x0_m is None else (spring.x0_m, spring.x0_m)
        lower[k], upper[k] = k_lo, k_hi
        lower[m], upper[m] = min(x_lo * k_lo, x_lo * k_hi), max(x_hi * k_lo, x_hi * k_hi)
        cones.append((k, m, x_lo, x_hi))
    scales = np.array([_scale(n) for n in names])
    return Box(tuple(names), lower, upper, scales, tuple(cones))


def _x0_range(spring: Biarticular) -> tuple[float, float]:
    """Default x_0 range [m]: ±(|r_i| + |r_j|)·π (issue 20, section 8)."""
    return spring.x0_bounds_m


# --- one compiled model -------------------------------------------------------------------------------------

class _Model:
    """The exact and the smooth period Function of one (robot, configuration, biarticular, bus) for
    one task, with batched exact evaluation (robot.model.RobotPeriod)."""

    def __init__(self, robot, task, configuration: dict, biarticular: tuple, bus: str):
        harmonics = task.harmonics
        self.robot, self.task = robot, task
        self.exact = robot_period_function(robot, configuration, biarticular, bus=bus, smooth=False,
                                           n_samples=exact_samples(harmonics), harmonics=harmonics)
        self.smooth = robot_period_function(robot, configuration, biarticular, bus=bus, smooth=True,
                                            n_samples=smooth_samples(harmonics), harmonics=harmonics)
        self.names = tuple(self.exact.layout.names)
        self.metric_names = tuple(self.exact.metric_names)
        self.parameters = np.asarray(task.parameters(robot.joints), float)
        # the rigid-body rows depend on the task alone: computed once, inputs of every evaluation
        self.rows = self.exact.task_rows(self.parameters)
        self.smooth_rows = self.smooth.task_rows(self.parameters)
        self._maps = {}
        self._scales = None
        self.convex_start = None   # convex_start's answer, on the η = 1 robot's models

    def metrics(self, x: np.ndarray) -> np.ndarray:
        """Exact metrics (rows ``metric_names``) of the design columns ``x`` (len(names) × M)."""
        m = x.shape[1]
        if m not in self._maps:
            self._maps[m] = self.exact.design_function.map(f"map{m}", "serial", m, [0, 1], [])
        return np.asarray(self._maps[m](self.parameters, self.rows, x)).reshape(len(self.metric_names), m)

    def row(self, name: str) -> int:
        return self.metric_names.index(name)

    def widths(self, relative: float) -> np.ndarray:
        """The smooth model's widths at ``relative`` times each joint's scales: its peak link speed
        bound Σ h ω (|a_h| + |b_h|) and the rigid robot's peak mechanical power; the cables' force
        width relative to the largest rigid gearbox torque over the largest lever radius."""
        if self._scales is None:
            rigid = np.zeros((len(self.names), 1))
            values = dict(zip(self.metric_names, self.metrics(rigid)[:, 0], strict=True))
            speeds = {j: _speed_scale(t) for j, t in self.task.trajectories.items()}
            powers = {j: max(values[f"{j}.peak_mech_power_W"], 1e-9) for j in self.robot.joints}
            radius = max((abs(r) for s in self.exact.springs for r in s.r_m), default=1.0)
            force = max(max(values[f"{j}.gearbox_torque_peak_Nm"] for j in self.robot.joints) / radius, 1e-9)
            self._scales = (speeds, powers, force)
        speeds, powers, force = self._scales
        return np.asarray(self.smooth.widths(relative, speeds, powers, force), float)


def _speed_scale(trajectory) -> float:
    """Peak link speed bound Σ h ω (|a_h| + |b_h|) [rad/s]: the scale of the speed smoothing width."""
    total = sum(h * (abs(a) + abs(b)) for h, (a, b) in enumerate(zip(trajectory.cos_rad, trajectory.sin_rad,
                                                                      strict=True), 1))
    return max(total * trajectory.freq_rad_s, 1e-9)


#: Built models: (robot, task's parameters, configuration, springs, bus) -> _Model (the robot by identity).
_MODELS: dict = {}


def _model(robot, task, configuration: tuple, biarticular: tuple, bus: str) -> _Model:
    key = (robot, task.harmonics, task.parameters(robot.joints).tobytes(), configuration,
           tuple((s.name, s.joints, s.r_m, s.unilateral) for s in biarticular), bus)
    if key not in _MODELS:
        if len(_MODELS) > 256:
            _MODELS.clear()
        _MODELS[key] = _Model(robot, task, dict(configuration), biarticular, bus)
    return _MODELS[key]


@dataclass(frozen=True)
class _Objective:
    """What one search minimises on a model: the metric ``metric`` (a total or "joint.metric") with
    ``limits`` {joint: Limits} on the joints' metrics (+inf where one breaks beyond LIMIT_RTOL)."""

    metric: str
    limits: tuple  # ((joint, Limits), ...)

    def rows(self, model: _Model) -> list:
        """(limit bound, function of the metrics matrix and the designs giving the limited value)."""
        out = []
        for joint, limits in self.limits:
            for kind in limits.active:
                out.append((getattr(limits, kind), functools.partial(_limit_value, model, joint, kind)))
        return out

    def values(self, model: _Model, x: np.ndarray) -> np.ndarray:
        metrics = model.metrics(x)
        values = metrics[model.row(self.metric)].copy()
        for bound, value_of in self.rows(model):
            values[value_of(metrics, x) > bound * (1 + LIMIT_RTOL)] = np.inf
        return values


def _limit_value(model: _Model, joint: str, kind: str, metrics: np.ndarray, x: np.ndarray) -> np.ndarray:
    """The value a limit kind bounds for ``joint`` (objectives.LIMIT_KINDS), one per design column: the
    spring torque and deflection are the largest over the springs the joint has."""
    def metric(name):
        full = f"{joint}.{name}"
        return metrics[model.row(full)] if full in model.metric_names else np.zeros(x.shape[1])

    if kind in ("spring_torque_Nm", "spring_deflection_rad"):
        series, parallel = metric("series_spring_torque_peak_Nm"), metric("parallel_spring_torque_peak_Nm")
        if kind == "spring_torque_Nm":
            return np.maximum(series, parallel)
        c_s = x[model.names.index(f"{joint}.c_s")] if f"{joint}.c_s" in model.names else np.zeros(x.shape[1])
        k_p = x[model.names.index(f"{joint}.k_p")] if f"{joint}.k_p" in model.names else np.zeros(x.shape[1])
        with np.errstate(divide="ignore", invalid="ignore"):
            parallel_deflection = np.where(k_p > 0, parallel / np.where(k_p > 0, k_p, 1.0),
                                           np.where(parallel > 0, np.inf, 0.0))
        return np.maximum(series * c_s, parallel_deflection)
    return metric(LIMIT_KINDS[kind][0])


# --- the search -----------------------------------------------------------------------------------------------

@dataclass
class _Log:
    iterations: int = 0
    starts: int = 0
    status: str = "fixed"
    success: bool = True


class _SmoothNLP:
    """IPOPT on the smooth model for one (model, objective): the scaled variables, the cones as linear
    constraints (their ranges are parameters), each joint limit as metric ≤ bound."""

    def __init__(self, model: _Model, objective: _Objective):
        fn = model.smooth.design_function
        n = len(model.names)
        self.scales = np.array([_scale(name) for name in model.names])
        x = ca.MX.sym("x", n)
        traj = ca.MX.sym("trajectory", model.parameters.size)
        task_rows = ca.MX.sym("task_rows", *model.smooth_rows.shape)
        widths = ca.MX.sym("widths", fn.size1_in(3))
        scale = ca.MX.sym("scale")
        variables = x * self.scales
        metrics = fn(traj, task_rows, variables, widths)
        names = model.smooth.metric_names
        f = metrics[names.index(objective.metric)] / scale
        cone_lo, cone_hi = ca.MX.sym("cone_lo", n), ca.MX.sym("cone_hi", n)  # per preload entry
        g = []
        for i, name in enumerate(model.names):
            kind = name.rsplit(".", 1)[-1]
            if kind in ("m_p", "m_b"):
                k = model.names.index(name.rsplit(".", 1)[0] + (".k_p" if kind == "m_p" else ".k_b"))
                g += [variables[i] - cone_lo[i] * variables[k], cone_hi[i] * variables[k] - variables[i]]
        bounds = []
        sym = model.smooth.symbolic
        for joint, limits in objective.limits:
            for kind in limits.active:
                bound = ca.MX.sym(f"limit_{len(bounds)}")
                bounds.append((bound, getattr(limits, kind)))
                if kind == "current_rms_A":
                    g.append(1 - metrics[names.index(f"{joint}.current_rms_A")] / bound)
                    continue
                # |row| ≤ factor · limit at every sample (optimise.nlp.bounded_rows, on the joint's rows)
                for row, factor in _limit_rows(sym, model.exact.layout, joint, kind):
                    fn_row = ca.Function("limit_row", [sym.trajectory, sym.task_rows, sym.variables, sym.widths],
                                         [ca.vertcat(ca.vec(row), ca.vec(factor * ca.DM.ones(row.shape)))])
                    out = fn_row(traj, task_rows, variables, widths)
                    size = row.numel()
                    value, scale_row = out[:size], out[size:]
                    g += [scale_row - value / bound, scale_row + value / bound]
        self.limit_values = [v for _, v in bounds]
        p = ca.vertcat(traj, ca.vec(task_rows), widths, scale, cone_lo, cone_hi, *[b for b, _ in bounds])
        g = ca.vertcat(*g)
        self.n_g = g.numel()
        self.solver = ca.nlpsol("robot_design", "ipopt", {"x": x, "p": p, "f": f, "g": g},
                                {**IPOPT_OPTIONS, "ipopt.max_iter": 200, "expand": True})

    def solve(self, model: _Model, box: Box, widths, scale: float, start: np.ndarray):
        lo, hi = np.zeros(len(box.names)), np.zeros(len(box.names))
        for _, m, c_lo, c_hi in box.cones:
            lo[m], hi[m] = c_lo, c_hi
        p = np.concatenate([model.parameters, np.ravel(model.smooth_rows, order="F"), widths, [scale], lo, hi,
                            self.limit_values])
        with solving():
            out = self.solver(x0=np.clip(start, box.lower, box.upper) / self.scales, p=p,
                              lbx=box.lower / self.scales, ubx=box.upper / self.scales,
                              lbg=np.zeros(self.n_g), ubg=np.full(self.n_g, np.inf))
        stats = self.solver.stats()
        return (np.asarray(out["x"]).ravel() * self.scales, stats["return_status"], bool(stats["success"]),
                int(stats["iter_count"]))


def _limit_rows(sym, layout, joint: str, kind: str) -> list:
    """(row, factor) pairs of a per-sample limit kind for ``joint`` on the symbolic model ``sym``: the
    limit holds when |row| ≤ factor · limit at every sample (as optimise.nlp.bounded_rows). The parallel
    spring's deflection |q − θ_nl| ≤ δ is written |k_p (q − θ_nl)| ≤ k_p δ, which stays smooth."""
    series = sym.series
    values = layout.symbols(sym.variables)
    k_p, c_s = values[f"{joint}.k_p"], values[f"{joint}.c_s"]
    has_parallel, has_series = f"{joint}.k_p" in layout, f"{joint}.c_s" in layout
    series_torque = series[f"{joint}.series_spring_torque_Nm"]
    parallel_torque = series[f"{joint}.parallel_spring_torque_Nm"]
    if kind == "voltage_V":
        return [(series[f"{joint}.voltage_V"], 1.0)]
    if kind == "current_peak_A":
        return [(series[f"{joint}.current_A"], 1.0)]
    if kind == "motor_speed_rad_s":
        return [(series[f"{joint}.motor_speed_rad_s"], 1.0)]
    if kind == "spring_torque_Nm":
        return [(series_torque, 1.0)] * has_series + [(parallel_torque, 1.0)] * has_parallel
    if kind == "spring_deflection_rad":
        return [(series_torque * c_s, 1.0)] * has_series + [(parallel_torque, k_p)] * has_parallel
    raise ValueError(f"no per-sample form for limit {kind}")


@functools.lru_cache(maxsize=256)
def _smooth_nlp(model: _Model, objective: _Objective) -> _SmoothNLP:
    return _SmoothNLP(model, objective)


def _search(model: _Model, objective: _Objective, box: Box, starts: list, log: _Log, kind: str) -> np.ndarray:
    """The best design in ``box`` from the ``starts``: the best MAX_STARTS[kind] by exact value through
    the smooth continuation WIDTH_SCHEDULE[kind], then the exact compass polish; never worse than the
    best start."""
    if box.free.size == 0:
        return box.clip(starts[0] if starts else box.lower)
    starts = dedupe([box.clip(s) for s in starts], rtol=1e-9)
    values = objective.values(model, np.array(starts).T)
    order = np.argsort(values, kind="stable")
    best_start, best_start_value = starts[order[0]], values[order[0]]
    scale = abs(best_start_value) if math.isfinite(best_start_value) and best_start_value != 0 else 1.0
    nlp = _smooth_nlp(model, objective)
    best, best_value = best_start, best_start_value
    log.status, log.success = "", False
    for i in order[:MAX_STARTS[kind]]:
        x = starts[i]
        ok, status = False, ""
        for w in WIDTH_SCHEDULE[kind]:
            x, status, ok, iterations = nlp.solve(model, box, model.widths(w), scale, x)
            log.iterations += iterations
        log.starts += 1
        x = box.clip(x)
        value = float(objective.values(model, x[:, None])[0])
        if value < best_value or (ok and not log.success and value <= best_value):
            best, best_value = x, value
        if ok:
            log.success = True
        log.status = log.status or status
    if log.success:
        log.status = "optimal"
    x = _polish(model, objective, box, best, best_value, POLISH_MAX_ITERATIONS[kind])
    if not log.success:
        warnings.warn(f"IPOPT: {log.status}; the best exact point is kept", SolverWarning, stacklevel=3)
    return x


def _central_differences(model: _Model, objective: _Objective, x: np.ndarray, free: list, steps: np.ndarray):
    """Gradient and Hessian of the exact objective at ``x`` on the ``free`` entries, by central
    differences with ``steps``: exact (to round-off) where the objective is a quadratic there."""
    n = len(free)
    points = [x]
    for a in range(n):
        for sa in (1, -1):
            p = x.copy()
            p[free[a]] += sa * steps[a]
            points.append(p)
    for a, b in itertools.combinations(range(n), 2):
        for sa, sb in ((1, 1), (1, -1), (-1, 1), (-1, -1)):
            p = x.copy()
            p[free[a]] += sa * steps[a]
            p[free[b]] += sb * steps[b]
            points.append(p)
    values = objective.values(model, np.array(points).T)
    f0 = values[0]
    plus, minus = values[1:1 + 2 * n:2], values[2:2 + 2 * n:2]
    g = (plus - minus) / (2 * steps)
    h = np.diag((plus - 2 * f0 + minus) / steps ** 2)
    for (a, b), quad in zip(itertools.combinations(range(n), 2), values[1 + 2 * n:].reshape(-1, 4), strict=True):
        h[a, b] = h[b, a] = (quad[0] - quad[1] - quad[2] + quad[3]) / (4 * steps[a] * steps[b])
    return g, h


def _polish(model: _Model, objective: _Objective, box: Box, x: np.ndarray, value: float,
            max_iterations: int) -> np.ndarray:
    """Compass search on the exact model (all trial points in one batched evaluation; the step doubles
    after a success and shrinks fourfold after a failure) along the free axes and, for each preload,
    the stiffness at constant θ_nl (or x_0), which follows the cones' edges. (Central-difference
    Newton steps before it were tried: on the leg they ended the SEA in a worse notch of the exact
    energy and saved the PEA nothing.)"""
    free = box.free
    n = len(box.names)
    pairs = [(k, m) for k, m, _, _ in box.cones if k in free and m in free]
    directions = [np.eye(n)[i] for i in free] + [np.eye(n)[k] for k, _ in pairs]  # θ_nl filled in below
    moves = np.array([s * d for d in directions for s in (1.0, -1.0)])
    step = np.maximum(POLISH_FIRST_STEP * np.abs(x), 1e-4 * box.scales)
    first = step.copy()
    history = [value]
    for _ in range(max_iterations):
        if not np.any(step[free] > POLISH_STEP_RTOL * np.maximum(np.abs(x[free]), box.scales[free] * 1e-3)):
            break
        if len(history) > POLISH_STALL and history[-POLISH_STALL - 1] - value <= POLISH_STALL_RTOL * abs(value):
            break
        trial_moves = moves.copy()
        for p, (k, m) in enumerate(pairs):
            row = 2 * (len(free) + p)
            ratio = x[m] / x[k] if x[k] > 0 else 0.0    # the preload's ratio (θ_nl or x_0) held
            trial_moves[row, m] = ratio * step[k] / step[m]
            trial_moves[row + 1, m] = -ratio * step[k] / step[m]
        trials = box.clip(x + trial_moves * step)
        values = objective.values(model, trials.T)
        best = int(np.argmin(values))
        if values[best] < value:
            x, value = trials[best], float(values[best])
            step = np.minimum(2 * step, first)
        else:
            step = step / 4
        history.append(value)
    return x


# --- starts -------------------------------------------------------------------------------------------------------

def _sea_scan(model: _Model, objective: _Objective, box: Box, x: np.ndarray, joint: str, keep: int = 2) -> list:
    """``x`` with joint's c_s at the best local minima of an exact scan of log k_s over its box."""
    c = box.index(f"{joint}.c_s")
    grid = np.geomspace(box.lower[c], box.upper[c], SEA_SCAN_POINTS)
    points = np.repeat(x[:, None], grid.size, axis=1)
    points[c] = grid
    values = objective.values(model, points)
    minima = [i for i in range(grid.size) if (i == 0 or values[i] <= values[i - 1])
              and (i == grid.size - 1 or values[i] <= values[i + 1])]
    return [points[:, i] for i in sorted(minima, key=lambda i: values[i])[:keep]]


def convex_start(robot, task, configuration: dict, biarticular: tuple = ()) -> np.ndarray:
    """The minimiser of the net electrical energy at η = 1 over the configuration's parallel and
    biarticular springs (the series springs held at c_s = 0, i.e. as PEA or rigid): an exact convex
    QP in (k_p, m_p, k_b, m_b), solved with cvxpy. Returns the design vector of the η = 1 model's layout
    (cached per model: a joint's PEA and SPEA share it)."""
    ideal = _ideal_robot(robot)
    flat = {j: ("pea" if TOPOLOGY_SPECS[t].parallel_spring else "rigid") for j, t in configuration.items()}
    model = _model(ideal, task, tuple(flat.items()), tuple(biarticular), "separate")
    if model.convex_start is None:
        model.convex_start = _solve_qp(model, _box(model.names, flat, tuple(biarticular)))
    return model.convex_start.copy()


def _solve_qp(model: _Model, box: Box) -> np.ndarray:
    """The minimiser over ``box`` of the exact η = 1 energy's quadratic (``_quadratic``), by cvxpy."""
    import cvxpy as cp

    free = [i for i in box.free if box.names[i].rsplit(".", 1)[-1] in ("k_p", "m_p", "k_b", "m_b")]
    x0 = box.clip(box.lower)
    if not free:
        return x0
    g, h = _quadratic(model, box, x0, free)
    h = 0.5 * (h + h.T)
    eigenvalues, vectors = np.linalg.eigh(h)
    h = (vectors * np.maximum(eigenvalues, 0.0)) @ vectors.T     # round-off may leave it slightly indefinite
    y = cp.Variable(len(free))                                   # scaled: x = x0 + s·y on the free entries
    s = box.scales[free]
    xs = x0[free] + cp.multiply(s, y)
    constraints = [xs >= box.lower[free], xs <= box.upper[free]]
    position = {i: n for n, i in enumerate(free)}
    for k, m, lo, hi in box.cones:
        if k in position and m in position:
            constraints += [xs[position[m]] >= lo * xs[position[k]], xs[position[m]] <= hi * xs[position[k]]]
    hs = h * np.outer(s, s)
    problem = cp.Problem(cp.Minimize(0.5 * cp.quad_form(y, cp.psd_wrap(hs)) + (g * s) @ y), constraints)
    problem.solve(solver=cp.CLARABEL)
    x = x0.copy()
    if y.value is not None:
        x[free] = x0[free] + s * y.value
    return box.clip(x)


def _quadratic(model: _Model, box: Box, x0: np.ndarray, free: list):
    """Gradient and Hessian at ``x0`` on the ``free`` entries of the exact net electrical energy, by
    central differences with steps of each variable's scale: exact (to round-off) for a quadratic."""
    return _central_differences(model, _Objective("energy_elec_J", ()), x0, free, box.scales[free])


@functools.lru_cache(maxsize=8)
def _ideal_robot(robot):
    """The robot with every gearbox ideal (η = 1); the drives have no pendulum, which Problem.replace's
    checks refuse, so the field is replaced directly."""
    drives = {j: dataclasses.replace(d, eta_tr=1.0) for j, d in robot.drives.items()}
    return type(robot)(**{**robot.__dict__, "drives": drives})


# --- results ------------------------------------------------------------------------------------------------------

@dataclass(frozen=True)
class RobotDesign:
    """The optimal springs of one configuration and their exact metrics (``evaluate_robot``'s).

    ``configuration`` {joint: topology}; ``designs`` {joint: Design}; ``biarticular`` the springs
    with k_b [N/m] and x0_m [m] found; ``metrics`` the totals; ``evaluation`` the RobotEvaluation
    (per-joint metrics in ``evaluation.joints``); ``fun`` the objective's exact value."""

    configuration: dict
    designs: dict
    biarticular: tuple
    objective: str
    fun: float
    metrics: dict = field(repr=False)
    evaluation: object = field(repr=False)
    on_bound: tuple[str, ...] = ()
    violations: tuple[str, ...] = ()
    status: str = "optimal"
    decoupled: bool = True
    ratio_to_rigid: float | None = None
    wall_s: float = 0.0

    @property
    def label(self) -> str:
        """"hip=pea, knee=sea [+ hip_knee]"."""
        text = ", ".join(f"{j}={t}" for j, t in self.configuration.items())
        return text + "".join(f" + {b.name}" for b in self.biarticular)

    @property
    def feasible(self) -> bool:
        return not self.violations

    def to_dict(self) -> dict:
        return {"configuration": dict(self.configuration), "label": self.label,
                "designs": {j: d.to_dict() for j, d in self.designs.items()},
                "biarticular": [b.to_dict() for b in self.biarticular], "objective": self.objective,
                "fun": self.fun, "ratio_to_rigid": self.ratio_to_rigid, "metrics": dict(self.metrics),
                "joints": {j: dict(self.evaluation.joints[j].metrics) for j in self.configuration},
                "on_bound": list(self.on_bound), "violations": list(self.violations),
                "feasible": self.feasible, "status": self.status, "decoupled": self.decoupled}


@dataclass(frozen=True)
class RobotDesignStudy:
    """Every configuration's optimum, ranked best first (feasible ones first), and the rigid baseline."""

    robot: object = field(repr=False)
    task: object = field(repr=False)
    objective: str
    bus: str
    ranked: tuple
    baseline: RobotDesign
    limits: dict = field(default_factory=dict)
    wall_s: float = 0.0

    @property
    def best(self) -> RobotDesign:
        return self.ranked[0]

    def to_dict(self) -> dict:
        return {"robot": self.robot.name, "joints": list(self.robot.joints), "objective": self.objective,
                "metric": OBJECTIVES[self.objective].metric, "bus": self.bus,
                "sea_reversal": self.robot.sea_reversal,
                "limits": {j: lim.to_dict() for j, lim in self.limits.items() if lim.active},
                "task": self.task.to_dict(), "best": self.best.label, "baseline": self.baseline.to_dict(),
                "ranked": [d.to_dict() for d in self.ranked], "wall_s": self.wall_s}


# --- the strategy -------------------------------------------------------------------------------------------------

def design_robot(robot, task, *, configurations="all", biarticular=None, objective: str = "energy_elec",
                 bus: str = "separate", limits=None, topologies=ROBOT_TOPOLOGIES) -> RobotDesignStudy:
    """Jointly optimal springs for each configuration of ``robot`` tracking ``task`` (a JointTask), ranked.

    ``configurations``: "all" (every assignment of ``topologies`` to the joints, each with and without
    each biarticular spring) or a list of {joint: topology}. ``biarticular``: the Biarticular springs
    to consider (None: the robot's declared ones; [] none); k_b [N/m] and x0_m [m] left None are
    designed. ``objective``: a separable energy (SEPARABLE). ``bus``: "separate" or "shared".
    ``limits``: a Limits for every joint, or {joint: Limits}.
    """
    t0 = time.perf_counter()
    check_objective(objective)
    if objective not in ROBOT_OBJECTIVES:
        raise SpringOptError(f"objective {objective}: a robot is designed for {', '.join(ROBOT_OBJECTIVES)}")
    if bus not in BUSES:
        raise SpringOptError(f"unknown bus '{bus}' (choose from {', '.join(BUSES)})")
    topologies = check_topologies(topologies)
    joints = tuple(robot.joints)
    limits = _joint_limits(limits, joints)
    springs = tuple(robot.biarticular.values() if biarticular is None else biarticular)
    for spring in springs:
        if not isinstance(spring, Biarticular):
            raise SpringOptError(f"biarticular: expected Biarticular springs, got {spring!r}")
        missing = [j for j in spring.joints if j not in joints]
        if missing:
            raise SpringOptError(f"biarticular {spring.name}: joint {missing[0]} is not an actuated joint of "
                                 f"{robot.name} ({', '.join(joints)})")
    cases = _cases(configurations, joints, topologies, springs)
    metric = OBJECTIVES[objective].metric
    per_joint = {}   # (joint, topology) -> (x of that joint's variables by name, status)
    results = []
    for configuration, with_springs in cases:
        t1 = time.perf_counter()
        coupled = bool(with_springs) or (bus == "shared" and objective == "energy_elec_noregen")
        joint_optima = {}
        for joint, topology in configuration.items():
            joint_optima[joint] = _joint_optimum(robot, task, joint, topology, objective, limits, per_joint)
        start = {name: v for values, _ in joint_optima.values() for name, v in values.items()}
        statuses = [s for _, s in joint_optima.values()]
        if coupled:
            values, status = _coupled_optimum(robot, task, configuration, with_springs, bus, objective, limits,
                                              start)
        else:
            values, status = start, _worst_status(statuses)
        results.append(_result(robot, task, configuration, with_springs, values, objective, metric, bus, limits,
                               status, not coupled, time.perf_counter() - t1))
    rigid = {j: "rigid" for j in joints}
    baseline = next((r for r in results if r.configuration == rigid and not r.biarticular), None)
    if baseline is None:
        baseline = _result(robot, task, rigid, (), {}, objective, metric, bus, limits, "fixed", True, 0.0)
    rigid_value = baseline.fun
    results = [dataclasses.replace(r, ratio_to_rigid=r.fun / rigid_value if rigid_value else None) for r in results]
    baseline = dataclasses.replace(baseline, ratio_to_rigid=1.0 if rigid_value else None)
    ranked = tuple(sorted(results, key=lambda r: (not r.feasible, r.fun)))
    return RobotDesignStudy(robot, task, objective, bus, ranked, baseline, limits, time.perf_counter() - t0)


def _joint_limits(limits, joints) -> dict:
    if limits is None:
        return {j: Limits() for j in joints}
    if isinstance(limits, Limits):
        return {j: limits for j in joints}
    unknown = set(limits) - set(joints)
    if unknown:
        raise SpringOptError(f"limits: {sorted(unknown)[0]} is not an actuated joint ({', '.join(joints)})")
    return {j: limits.get(j, Limits()) for j in joints}


def _cases(configurations, joints, topologies, springs) -> list:
    """(configuration {joint: topology}, biarticular tuple) pairs: each configuration without the
    biarticular springs and with each of them (only over joints it can act on: any)."""
    if isinstance(configurations, str):
        if configurations != "all":
            raise SpringOptError(f"configurations: 'all' or a list of {{joint: topology}}, got '{configurations}'")
        configurations = [dict(zip(joints, combo, strict=True)) for combo in itertools.product(topologies,
                                                                                               repeat=len(joints))]
    out = []
    for configuration in configurations:
        configuration = dict(configuration)
        unknown = set(configuration) - set(joints)
        if unknown:
            raise SpringOptError(f"configuration: {sorted(unknown)[0]} is not an actuated joint ({', '.join(joints)})")
        for joint in joints:
            if joint not in configuration:
                raise SpringOptError(f"configuration {configuration}: no topology for joint {joint}")
            if configuration[joint] not in TOPOLOGY_SPECS:
                raise SpringOptError(f"configuration: unknown topology '{configuration[joint]}' for joint {joint} "
                                     f"(choose from {', '.join(TOPOLOGY_SPECS)})")
        configuration = {j: configuration[j] for j in joints}
        out.append((configuration, ()))
        out.extend((configuration, (spring,)) for spring in springs)
    return out


def _worst_status(statuses) -> str:
    bad = [s for s in statuses if s not in ("optimal", "fixed")]
    return bad[0] if bad else ("optimal" if "optimal" in statuses else "fixed")


def _joint_optimum(robot, task, joint: str, topology: str, objective: str, limits: dict, known: dict):
    """Joint ``joint``'s own optimum for ``topology`` (the other joints rigid, which with monoarticular
    springs does not change its metrics): ({variable name: value}, status). ``known``: the optima
    found so far by (joint, topology), which this adds to; the SPEA starts from the joint's PEA and
    SEA optima combined (as optimise.starts.spea_starts)."""
    key = (joint, topology)
    if key in known:
        return known[key]
    if not TOPOLOGY_SPECS[topology].springs:
        known[key] = ({}, "fixed")
        return known[key]
    configuration = {j: (topology if j == joint else "rigid") for j in robot.joints}
    model = _model(robot, task, tuple(configuration.items()), (), "separate")
    goal = _Objective(f"{joint}.{OBJECTIVES[objective].metric}", ((joint, limits[joint]),))
    box = _box(model.names, configuration, ())
    previous = []
    if topology == "spea":
        pea, _ = _joint_optimum(robot, task, joint, "pea", objective, limits, known)
        sea, _ = _joint_optimum(robot, task, joint, "sea", objective, limits, known)
        previous = [{**pea, **sea}, sea, pea]
    starts = _starts(robot, task, model, goal, box, configuration, (), previous)
    log = _Log()
    x = _search(model, goal, box, starts, log, topology)
    known[key] = ({n: v for n, v in box.values(x).items() if n.startswith(f"{joint}.")}, log.status)
    return known[key]


def _starts(robot, task, model, goal, box, configuration, springs, previous: list) -> list:
    """Starts of one search: each of ``previous`` (designs by name, e.g. the decoupled optimum), the
    convex η = 1 start where there is a parallel or biarticular spring (series springs at their
    ``previous`` value), and the box's lower end; for a series spring that no ``previous`` gives, the
    best points of a k_s scan from each of these."""
    base = [box.clip(np.array([p.get(n, 0.0) for n in box.names])) for p in previous]
    given = previous[0] if previous else {}
    if any(TOPOLOGY_SPECS[t].parallel_spring for t in configuration.values()) or springs:
        ideal = convex_start(robot, task, configuration, springs)
        ideal_names = _model(_ideal_robot(robot), task, tuple(
            (j, "pea" if TOPOLOGY_SPECS[t].parallel_spring else "rigid") for j, t in configuration.items()),
            tuple(springs), "separate").names
        named = dict(zip(ideal_names, ideal, strict=True))
        base.append(box.clip(np.array([given.get(n, 0.0) if n.endswith(".c_s") else named.get(n, 0.0)
                                       for n in box.names])))
    for spring in springs:
        if spring.unilateral:
            base += _cable_starts(robot, task, model, goal, configuration, springs, spring, box, given)
    base.append(box.clip(box.lower))
    out = list(base)
    for joint, topology in configuration.items():
        c = box.index(f"{joint}.c_s")
        if TOPOLOGY_SPECS[topology].series_spring and box.lower[c] < box.upper[c] and f"{joint}.c_s" not in given:
            for x in base:
                out.extend(_sea_scan(model, goal, box, x, joint))
    return out


#: The cable scan: stiffness factors on the bilateral convex start's k_b, and x_0 values across the
#: elongation range over the period.
CABLE_SCAN_STIFFNESS = (0.3, 1.0, 3.0)
CABLE_SCAN_POINTS = 9


def _cable_starts(robot, task, model, goal, configuration, springs, cable, box: Box, given: dict,
                  keep: int = 2) -> list:
    """Starts for a cable (a unilateral spring), whose energy is not a quadratic and is flat wherever
    the cable stays slack: the best ``keep`` points of an exact scan around the convex start of the
    same springs made bilateral, its k_b times CABLE_SCAN_STIFFNESS and x_0 across the range of the
    elongation r·q over the period (from taut throughout to slack throughout)."""
    twins = tuple(dataclasses.replace(s, unilateral=False) if s.unilateral else s for s in springs)
    ideal = convex_start(robot, task, configuration, twins)
    ideal_names = _model(_ideal_robot(robot), task, tuple(
        (j, "pea" if TOPOLOGY_SPECS[t].parallel_spring else "rigid") for j, t in configuration.items()),
        twins, "separate").names
    named = dict(zip(ideal_names, ideal, strict=True))
    x = box.clip(np.array([given.get(n, 0.0) if n.endswith(".c_s") else named.get(n, 0.0) for n in box.names]))
    samples = [sample_numeric(task.trajectories[j], exact_samples(task.harmonics))[0] for j in cable.joints]
    stretch = cable.r_m[0] * samples[0] + cable.r_m[1] * samples[1]
    k, m = box.index(f"{cable.name}.k_b"), box.index(f"{cable.name}.m_b")
    k_b = max(x[k], 1e-3 * box.upper[k])
    points = []
    for factor in CABLE_SCAN_STIFFNESS:
        for x0 in np.linspace(stretch.min(), stretch.max(), CABLE_SCAN_POINTS):
            p = x.copy()
            p[k] = factor * k_b
            p[m] = p[k] * x0
            points.append(box.clip(p))
    values = goal.values(model, np.array(points).T)
    return [points[i] for i in np.argsort(values, kind="stable")[:keep]]


def _coupled_optimum(robot, task, configuration, springs, bus, objective, limits, start: dict):
    """All the configuration's variables together (a biarticular spring or the shared bus's clip)."""
    model = _model(robot, task, tuple(configuration.items()), tuple(springs), bus)
    goal = _Objective(OBJECTIVES[objective].metric, tuple(limits.items()))
    box = _box(model.names, configuration, tuple(springs))
    starts = _starts(robot, task, model, goal, box, configuration, tuple(springs), [start] if start else [])
    log = _Log()
    x = _search(model, goal, box, starts, log, "coupled")
    return box.values(x), log.status


def _result(robot, task, configuration, springs, values: dict, objective, metric, bus, limits, status,
            decoupled, wall_s) -> RobotDesign:
    """The configuration's designs at the variables ``values`` (by name), with evaluate_robot's metrics."""
    designs = {}
    for joint, topology in configuration.items():
        model_values = {v: values.get(f"{joint}.{v}", 0.0) for v in ("k_p", "m_p", "c_s")}
        designs[joint] = Design.from_model_variables(topology, model_values)
    found = []
    for spring in springs:
        k_b = float(values.get(f"{spring.name}.k_b", spring.k_b or 0.0))
        m_b = float(values.get(f"{spring.name}.m_b", 0.0))
        found.append(spring.with_values(max(k_b, 0.0), spring.x0_m) if spring.x0_m is not None
                     else Biarticular.from_model_values(spring, k_b, m_b))
    found = tuple(found)
    evaluation = evaluate_robot(robot, task, designs, biarticular=list(found), bus=bus)
    violations = tuple(f"{j}: {v}" for j in configuration for v in limits[j].violations(evaluation.joints[j].metrics))
    return RobotDesign(configuration, designs, found, objective, float(evaluation.metrics[metric]),
                       dict(evaluation.metrics), evaluation, _on_bound(designs, found, springs), violations,
                       status, decoupled, wall_s=wall_s)


def _on_bound(designs: dict, found: tuple, springs: tuple) -> tuple[str, ...]:
    """Phrases for the designed values that sit on a bound of their box."""
    flags = []

    def near(a, b):
        return abs(a - b) <= 1e-6 * max(1.0, abs(b))

    for joint, d in designs.items():
        spec = TOPOLOGY_SPECS[d.topology]
        if spec.parallel_spring:
            flags += [f"{joint}.k_p at {side} bound {b:g}" for side, b in zip(("lower", "upper"), K_P_RANGE,
                                                                              strict=True) if near(d.k_p, b)]
            if d.theta_nl_rad is not None and any(near(d.theta_nl_rad, b) for b in THETA_NL_RANGE):
                flags.append(f"{joint}.theta_nl at a bound")
        if spec.series_spring:
            flags += [f"{joint}.k_s at {side} bound {b:g}" for side, b in zip(("lower", "upper"), K_S_RANGE,
                                                                              strict=True) if near(d.k_s, b)]
    for spring, given in zip(found, springs, strict=True):
        if given.k_b is None:
            flags += [f"{spring.name}.k_b at {side} bound {b:g}" for side, b in zip(("lower", "upper"), K_B_RANGE,
                                                                                   strict=True) if near(spring.k_b, b)]
        if given.x0_m is None and spring.k_b > 0 and any(near(spring.x0_m, b) for b in _x0_range(spring)):
            flags.append(f"{spring.name}.x0 at a bound")
    return tuple(flags)
