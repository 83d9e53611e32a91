"""The period model of a robot, locked into CasADi Functions: each joint driven as the single joint is
(model/actuators.py, drive.py, metrics.py), its link load from the chain's rigid-body dynamics.

Per joint j, at one instant (docs/robots.md):

    link load   L_j = RBD_j(q, q̇, q̈) + J_l2,j q̈_j + ν_l2,j q̇_j + k_p,j q_j − m_p,j + Σ_b r_b,j F_b
    series      T_s,j = L_j + T_c,l2,j sign(q̇_j),   q_m,j = q_j + c_s,j L_j   (eq. 8, Coulomb step apart)

RBD_j is the joint torque of M(q) q̈ + h(q, q̇) (Robot.inverse_dynamics, adam); F_b the biarticular
springs' forces (springs.py). The time derivatives of q_m,j are CasADi directional derivatives along
the trajectory over every joint's derivatives (the chain rule: L_j depends on all joints' q, q̇, q̈).
From q_m,j on, each joint is the single joint: the gearbox shaft, the gearbox (eq. 3), the motor
(eqs. 1, 13, 14), the link-reversal term per SEA joint, and its per-period metrics (METRIC_NAMES).

Totals: the energies summed over the joints, and the supply (``bus``): "separate" keeps each motor's
regeneration in its own budget (the no-regeneration energy clips each joint), "shared" sums the motors'
instantaneous electrical powers before the clip, so what one joint brakes another uses.

Build once per (robot, configuration {joint: topology}, biarticular springs, bus, samples, harmonics,
smooth); the trajectory coefficients, the springs and the smoothing widths are inputs.
"""

from __future__ import annotations

import functools
import math
from dataclasses import dataclass

import casadi as ca
import numpy as np

from ..errors import SpringOptError
from ..model.actuators import series_and_gearbox
from ..model.drive import drive
from ..model.metrics import METRIC_NAMES, SERIES_NAMES, instant_series, named_rows, stack_rows
from ..model.nonsmooth import EXACT, Smooth
from ..model.period import exact_samples, reversal_and_metrics
from ..model.topology import TOPOLOGY_SPECS, check_topology
from ..model.trajectory import N_DERIVATIVES, sample
from ..model.variables import MODEL_VARIABLES, VARIABLES, Layout
from .springs import BIARTICULAR_VARIABLES, Biarticular, biarticular_torques
from .urdf import Robot

#: Supply policies (module docstring).
BUSES = ("separate", "shared")
#: Totals over the joints, before the per-joint metrics ("<joint>.<METRIC_NAMES>") in ``metric_names``.
TOTAL_METRICS = ("energy_elec_J", "energy_elec_noregen_J", "energy_mech_J", "energy_reversal_J", "peak_elec_power_W")
#: The per-joint smoothing widths (speed [rad/s], power [W]), then the bus's power width [W] (the shared
#: bus's clip) and the cables' force width [N] (springs.tension).
JOINT_WIDTHS = ("speed_rad_s", "power_W")
SHARED_WIDTHS = ("bus.power_W", "cable.force_N")
#: Task rows per joint: the rigid-body torque and its first three time derivatives where a joint has a
#: series spring (its motor angle needs the link load's third), else the torque and its first (the
#: inductive voltage needs dT_g/dt).
TASK_ORDERS = 4
TASK_ORDERS_RIGID = 2


def check_bus(bus: str) -> str:
    if bus not in BUSES:
        raise SpringOptError(f"unknown bus '{bus}' (choose from {', '.join(BUSES)})")
    return bus


@dataclass(frozen=True)
class RobotLayout(Layout):
    """The design vector of a robot: per joint "<joint>.k_p", "<joint>.m_p", "<joint>.c_s" (every
    joint has all three; those its topology lacks are held at 0, as model.variables.Layout does), then
    per biarticular spring "<name>.k_b", "<name>.m_b". A Layout whose names carry their owner."""

    @functools.cached_property
    def scales(self) -> np.ndarray:
        """Nominal scale of each entry (model.variables.VARIABLES, springs.BIARTICULAR_VARIABLES)."""
        table = {**VARIABLES, **BIARTICULAR_VARIABLES}
        return np.array([table[name.rsplit(".", 1)[1]].scale for name in self.names])


def robot_layout(joints: tuple[str, ...], configuration: dict, springs: tuple[Biarticular, ...]) -> RobotLayout:
    names, present = [], set()
    for joint in joints:
        for var in MODEL_VARIABLES:
            names.append(f"{joint}.{var}")
            if var in TOPOLOGY_SPECS[configuration[joint]].variables:
                present.add(f"{joint}.{var}")
    for spring in springs:
        for var in BIARTICULAR_VARIABLES:
            names.append(f"{spring.name}.{var}")
            present.add(f"{spring.name}.{var}")
    return RobotLayout(tuple(names), frozenset(present))


def check_configuration(robot: Robot, configuration) -> dict:
    """{joint: topology} for every joint of the robot, in its order; a single topology name applies
    to every joint."""
    if isinstance(configuration, str):
        configuration = dict.fromkeys(robot.joints, configuration)
    if not isinstance(configuration, dict):
        raise SpringOptError(f"a configuration is a {{joint: topology}} table, got {configuration!r}")
    for joint in configuration:
        if joint not in robot.joints:
            raise SpringOptError(f"configuration: '{joint}' is not a joint of {robot.name} "
                                 f"(joints: {', '.join(robot.joints)})")
    missing = [j for j in robot.joints if j not in configuration]
    if missing:
        raise SpringOptError(f"configuration: no topology for joint '{missing[0]}' of {robot.name}")
    return {j: check_topology(configuration[j]) for j in robot.joints}


def check_springs(robot: Robot, springs) -> tuple[Biarticular, ...]:
    """The biarticular springs as a tuple, each spanning two joints of the robot, names unique."""
    springs = tuple(springs or ())
    for spring in springs:
        if not isinstance(spring, Biarticular):
            raise SpringOptError(f"a biarticular spring must be a Biarticular, got {spring!r}")
        for joint in spring.joints:
            if joint not in robot.joints:
                raise SpringOptError(f"biarticular '{spring.name}': joint '{joint}' is not a joint of {robot.name} "
                                     f"(joints: {', '.join(robot.joints)})")
    names = [s.name for s in springs]
    if len(set(names)) != len(names):
        raise SpringOptError(f"biarticular springs must have different names, got {', '.join(names)}")
    return springs


def _structure(spring: Biarticular) -> Biarticular:
    """What a built model depends on: geometry, kind and name, not the values (they are inputs)."""
    return Biarticular(spring.joints, r_m=spring.r_m, unilateral=spring.unilateral, name=spring.name)


@dataclass(frozen=True)
class SymbolicRobotPeriod:
    """Symbols and expressions of one period, for NLPs built on top (robot/design.py). The expressions
    depend on the trajectory and, for the rigid-body part, on ``task_rows`` (RobotPeriod.task_rows)."""

    trajectory: ca.SX   # per joint [ω, c_0, a_1..a_K, b_1..b_K], stacked in joint order
    task_rows: ca.SX    # (orders · n) × N: the rigid-body torques and their time derivatives (task_row_names)
    variables: ca.SX    # the layout's vector
    widths: ca.SX       # width_names entries; empty for the exact model
    series: dict        # "<joint>.<SERIES_NAMES>" and "total.elec_power_W" -> 1×N
    metrics: dict       # metric_names -> scalar


@dataclass(frozen=True, eq=False)
class RobotPeriod:
    """The locked model of one robot configuration.

    ``function``: (trajectory, variables[, widths]) -> the metric vector (``metric_names`` order);
    ``series_function``: the same inputs -> the rows of ``series_names`` over the period (1 × N each).
    Trajectory input: JointTask.parameters(robot.joints); variables: ``layout``; widths:
    ``width_names`` (smooth model only).

    The rigid-body part depends on the task alone: ``task_function`` (trajectory) -> the rows
    ``task_row_names`` (per joint RBD_j and its first time derivative, and its second and third where
    a joint has a series spring; N samples each), and ``design_function`` (trajectory, task rows,
    variables[, widths]) -> the metric vector without recomputing them (``function`` is the two
    composed). For many designs on one task use ``for_task`` (the rows computed once and held).
    """

    robot: Robot
    configuration: dict
    springs: tuple[Biarticular, ...]
    bus: str
    smooth: bool
    n_samples: int
    harmonics: int
    layout: RobotLayout
    metric_names: tuple[str, ...]
    series_names: tuple[str, ...]
    width_names: tuple[str, ...]
    task_row_names: tuple[str, ...]
    function: ca.Function
    task_function: ca.Function
    design_function: ca.Function
    symbolic: SymbolicRobotPeriod

    @functools.cached_property
    def series_function(self) -> ca.Function:
        """(trajectory, variables[, widths]) -> the ``series_names`` rows; built on first use."""
        sym = self.symbolic
        extra = [sym.widths] if self.smooth else []
        names = ["trajectory", "variables"] + (["widths"] if self.smooth else [])
        design = ca.Function("robot_design_series", [sym.trajectory, sym.task_rows, sym.variables, *extra],
                             [stack_rows(sym.series, self.series_names)], ["trajectory", "task_rows", *names[1:]],
                             ["series"])
        return _composed("robot_series", self.task_function, design, names)

    def task_rows(self, trajectory) -> np.ndarray:
        """The task rows (``task_row_names`` × N) of a trajectory input (numbers)."""
        return np.asarray(self.task_function(np.asarray(trajectory, float)))

    def for_task(self, trajectory) -> ca.Function:
        """(variables[, widths]) -> the metric vector on one task (a trajectory input, numbers): the
        design_function with the trajectory and its task rows held as constants, so a search calls
        only the design-dependent part. Kept per task (the last few)."""
        trajectory = np.asarray(trajectory, float).ravel()
        key = trajectory.tobytes()
        cache = self._task_cache
        if key not in cache:
            rows = self.task_rows(trajectory)
            inputs = [ca.MX.sym("variables", self.layout.size)]
            if self.smooth:
                inputs.append(ca.MX.sym("widths", len(self.width_names)))
            out = self.design_function(ca.DM(trajectory), ca.DM(rows), *inputs)
            names = ["variables"] + (["widths"] if self.smooth else [])
            if len(cache) >= 8:
                cache.pop(next(iter(cache)))
            cache[key] = ca.Function("robot_task_metrics", inputs, [out], names, ["metrics"])
        return cache[key]

    @functools.cached_property
    def _task_cache(self) -> dict:
        return {}

    def variables(self, designs: dict, springs=()) -> np.ndarray:
        """The design vector of per-joint so.Design values and biarticular springs with their values."""
        values = {}
        for joint, design in designs.items():
            for key, value in design.model_values().items():
                values[f"{joint}.{key}"] = value
        for spring in springs:
            for key, value in spring.model_values().items():
                values[f"{spring.name}.{key}"] = value
        return self.layout.vector(values)

    def widths(self, relative: float, speed_scales: dict, power_scales: dict, force_scale_N: float = 1.0) -> np.ndarray:
        """The widths input: ``relative`` times each joint's speed [rad/s] and power [W] scale, the
        bus's power width relative times the joints' summed power scales, the cables' force width
        relative times ``force_scale_N``."""
        out = []
        for joint in self.robot.joints:
            out += [relative * speed_scales[joint], relative * power_scales[joint]]
        return np.array(out + [relative * sum(power_scales.values()), relative * force_scale_N])


def robot_period_function(robot: Robot, configuration, biarticular=(), *, bus: str = "separate", smooth: bool = False,
                          n_samples: int | None = None, harmonics: int = 1) -> RobotPeriod:
    """The period model of ``robot`` with topologies ``configuration`` ({joint: topology}) and the
    biarticular springs ``biarticular`` (their values are inputs), on the supply ``bus``; ``harmonics``
    K of every joint's trajectory, ``n_samples`` per period (default model.period.exact_samples(K)).
    Cached per robot object and structure."""
    configuration = check_configuration(robot, configuration)
    springs = tuple(_structure(s) for s in check_springs(robot, biarticular))
    check_bus(bus)
    if isinstance(harmonics, bool) or not isinstance(harmonics, int) or harmonics < 1:
        raise SpringOptError(f"harmonics must be a positive whole number, got {harmonics!r}")
    n_samples = n_samples or exact_samples(harmonics)
    return _build(robot, tuple(configuration.items()), springs, bus, bool(smooth), int(n_samples), harmonics)


@functools.lru_cache(maxsize=64)
def _build(robot: Robot, configuration: tuple, springs: tuple, bus: str, smooth: bool, n_samples: int,
           harmonics: int) -> RobotPeriod:
    configuration = dict(configuration)
    joints, n = robot.joints, robot.n_joints
    layout = robot_layout(joints, configuration, springs)
    width_names = tuple(f"{j}.{w}" for j in joints for w in JOINT_WIDTHS) + SHARED_WIDTHS if smooth else ()

    traj, samples = _samples(n, harmonics, n_samples)
    variables = ca.SX.sym("variables", layout.size)
    widths = ca.SX.sym("widths", len(width_names))
    orders = TASK_ORDERS if any(f"{j}.c_s" in layout for j in joints) else TASK_ORDERS_RIGID
    task_rows = ca.SX.sym("task_rows", orders * n, n_samples)
    task_row_names = tuple(f"{j}.rigid_body_Nm" + ("" if k == 0 else f"_d{k}") for k in range(orders)
                           for j in joints)

    point_derivatives = ca.SX.sym("derivatives", N_DERIVATIVES * n)
    point_rows = ca.SX.sym("point_task_rows", orders * n)
    point_variables = ca.SX.sym("point_variables", layout.size)
    point_widths = ca.SX.sym("point_widths", len(width_names))
    task_function = _task_function(robot, harmonics, n_samples, orders)
    instant = ca.Function("instant", [point_derivatives, point_rows, point_variables, point_widths],
                          [_instant(robot, springs, layout, point_derivatives, point_rows, point_variables,
                                    point_widths, smooth)])
    rows = instant.map(n_samples)(samples, task_rows, ca.repmat(variables, 1, n_samples),
                                  ca.repmat(widths, 1, n_samples))

    period_s = 2 * math.pi / traj[0]
    dt = period_s / n_samples
    k = len(SERIES_NAMES)
    series, metrics, energy_rows, joint_ops = {}, {}, [], []
    for j, joint in enumerate(joints):
        problem = robot.drives[joint]
        ops = Smooth(widths[2 * j], widths[2 * j + 1]) if smooth else EXACT
        own = named_rows(rows[k * j:k * (j + 1), :], SERIES_NAMES)
        c_s = variables[layout.index(f"{joint}.c_s")] if f"{joint}.c_s" in layout else None
        own_metrics, reversal = reversal_and_metrics(problem, own, period_s, c_s, ops)
        for name, value in own_metrics.items():
            metrics[f"{joint}.{name}"] = value
        for name, row in own.items():
            series[f"{joint}.{name}"] = row
        energy_rows.append(reversal if reversal is not None else ca.DM.zeros(1, n_samples))
        joint_ops.append(ops)

    bus_ops = Smooth(1.0, widths[2 * n]) if smooth else EXACT     # only its power clip is used
    powers = [series[f"{j}.elec_power_W"] for j in joints]
    total_power = sum(powers[1:], powers[0])
    series["total.elec_power_W"] = total_power
    metrics.update(_totals(joints, metrics, series, powers, total_power, energy_rows, joint_ops, bus_ops, bus,
                           period_s, dt))
    metric_names = TOTAL_METRICS + tuple(f"{j}.{m}" for j in joints for m in METRIC_NAMES)
    series_names = tuple(f"{j}.{s}" for j in joints for s in SERIES_NAMES) + ("total.elec_power_W",)
    extra = [widths] if smooth else []
    names = ["trajectory", "variables"] + (["widths"] if smooth else [])
    design_function = ca.Function("robot_design_metrics", [traj, task_rows, variables, *extra],
                                  [stack_rows(metrics, metric_names)], ["trajectory", "task_rows", *names[1:]],
                                  ["metrics"])
    function = _composed("robot_metrics", task_function, design_function, names)
    symbolic = SymbolicRobotPeriod(traj, task_rows, variables, widths, series, metrics)
    return RobotPeriod(robot, configuration, springs, bus, smooth, n_samples, harmonics, layout, metric_names,
                       series_names, width_names, task_row_names, function, task_function, design_function,
                       symbolic)


def _composed(name: str, task_function: ca.Function, design: ca.Function, names: list) -> ca.Function:
    """(trajectory, variables[, widths]) -> design(trajectory, task_function(trajectory), variables[,
    widths]), in MX: the two parts are called, not expanded into one graph."""
    inputs = [ca.MX.sym(n, design.sparsity_in(i if i == 0 else i + 1)) for i, n in enumerate(names)]
    out = design(inputs[0], task_function(inputs[0]), *inputs[1:])
    return ca.Function(name, inputs, [out], names, [design.name_out(0)])


@functools.lru_cache(maxsize=16)
def _samples(n: int, harmonics: int, n_samples: int) -> tuple[ca.SX, ca.SX]:
    """(the trajectory input of n joints, its 6n × N sampled derivatives, joint-major), shared by every
    model of that size (as model.trajectory.symbolic_samples for one joint)."""
    per_joint = 2 + 2 * harmonics
    traj = ca.SX.sym("trajectory", n * per_joint)
    samples = ca.vertcat(*[ca.vertcat(*sample(traj[j * per_joint:(j + 1) * per_joint], harmonics, n_samples))
                           for j in range(n)])
    return traj, samples


@functools.lru_cache(maxsize=32)
def _task_function(robot: Robot, harmonics: int, n_samples: int, orders: int) -> ca.Function:
    """trajectory -> the task rows (orders × n, N): shared by every configuration of the robot. An MX
    Function mapping the one-instant SX Function over the samples without expanding it into one graph:
    a tenth of a second to build where the expanded graph took seconds (the rows are computed once per
    task, so how fast they evaluate matters less)."""
    traj, samples = _samples(robot.n_joints, harmonics, n_samples)
    sampled = ca.Function("robot_samples", [traj], [samples])
    point = ca.SX.sym("derivatives", N_DERIVATIVES * robot.n_joints)
    task_instant = ca.Function("task_instant", [point], [_task_instant(robot, point, orders)])
    traj_mx = ca.MX.sym("trajectory", traj.numel())
    rows = task_instant.map(n_samples)(sampled(traj_mx))
    return ca.Function("robot_task_rows", [traj_mx], [rows], ["trajectory"], ["task_rows"])


def _time_derivative_vectors(d: list, n: int):
    """(lower, upper): every joint's q, …, q⁽⁴⁾ and q̇, …, q⁽⁵⁾, so that d/dt of an expression of the
    trajectory is jtimes(expr, lower, upper) (the chain rule over all joints)."""
    lower = [d[j][i] for j in range(n) for i in range(N_DERIVATIVES - 1)]
    upper = [d[j][i + 1] for j in range(n) for i in range(N_DERIVATIVES - 1)]
    return lower, upper


def _task_instant(robot: Robot, derivatives, orders: int) -> ca.SX:
    """The rigid-body joint torques RBD(q, q̇, q̈) and their first ``orders`` − 1 time derivatives along
    the trajectory at one instant: orders × n entries, order-major (all joints' RBD, then d/dt, …)."""
    n = robot.n_joints
    d = [[derivatives[N_DERIVATIVES * j + i] for i in range(N_DERIVATIVES)] for j in range(n)]
    q, qd, qdd = (ca.vertcat(*[d[j][i] for j in range(n)]) for i in range(3))
    lower, upper = _time_derivative_vectors(d, n)
    lower, upper = ca.vertcat(*lower), ca.vertcat(*upper)
    out = [robot.inverse_dynamics(q, qd, qdd)]
    for _ in range(orders - 1):
        out.append(ca.jtimes(out[-1], lower, upper))
    return ca.vertcat(*out)


def _instant(robot: Robot, springs, layout: RobotLayout, derivatives, task_rows, variables, widths,
             smooth: bool) -> ca.SX:
    """Every joint's SERIES_NAMES quantities at one instant, stacked joint by joint. ``derivatives``:
    per joint q, q̇, …, q⁽⁵⁾ (joint-major); ``task_rows``: the rigid-body torques and their time
    derivatives (``_task_instant``), symbols."""
    joints, n = robot.joints, robot.n_joints
    d = [[derivatives[N_DERIVATIVES * j + i] for i in range(N_DERIVATIVES)] for j in range(n)]
    rigid_body = [task_rows[j] for j in range(n)]
    # d/dt along the trajectory: Σ over every joint and order of ∂/∂q_j⁽ⁱ⁾ · q_j⁽ⁱ⁺¹⁾ (directional
    # derivative), and for the rigid-body torques their given derivatives: RBD⁽ᵏ⁾ → RBD⁽ᵏ⁺¹⁾ for the
    # orders given (without a series spring the link load's second and third derivatives are multiplied
    # by c_s = 0, and the derivative of the highest given order is then 0 to no effect).
    lower, upper = _time_derivative_vectors(d, n)
    orders = task_rows.numel() // n
    lower = ca.vertcat(*lower, task_rows[:(orders - 1) * n])
    upper = ca.vertcat(*upper, task_rows[n:])

    def rate(expr):
        return ca.jtimes(expr, lower, upper)

    values = layout.symbols(variables)
    force_width = widths[widths.numel() - 1] if smooth else None
    spring_ops = Smooth(1.0, 1.0) if smooth else EXACT       # the cables' positive part: their own width
    bi_loads = biarticular_torques(springs, joints, [d[j][0] for j in range(n)],
                                   [(values[f"{s.name}.k_b"], values[f"{s.name}.m_b"]) for s in springs],
                                   spring_ops, force_width)
    out = []
    for j, joint in enumerate(joints):
        p = robot.drives[joint]
        ops = Smooth(widths[2 * j], widths[2 * j + 1]) if smooth else EXACT
        k_p, m_p, c_s = (values[f"{joint}.{v}"] for v in MODEL_VARIABLES)
        parallel_spring = k_p * d[j][0] - m_p                                # k_p (q_j − θ_nl,j)
        link_load = (rigid_body[j] + p.J_l2_kg_m2 * d[j][2] + p.nu_l2_Nms_rad * d[j][1]
                     + parallel_spring + bi_loads[j])
        gear = series_and_gearbox(p, d[j], link_load, parallel_spring, c_s, ops, rate)
        motor = drive(p, gear, ops)
        out.append(instant_series(gear, motor, d[j][1]))
    return ca.vertcat(*out)


def _totals(joints, metrics, series, powers, total_power, energy_rows, joint_ops, bus_ops, bus, period_s, dt) -> dict:
    """TOTAL_METRICS from the joints' metrics and rows.

    The shared bus's no-regeneration energy is the separate one minus what the joints exchange:
    ∫ [Σ_j max(P_j, 0) − max(Σ_j P_j, 0)] dt ≥ 0 (pointwise), integrated with the exact integrator
    over every joint's switching rows (its weights are ≥ 0), and likewise for the reversal energies. So
    shared ≤ separate holds exactly on the grid, and one joint's shared equals its separate.
    """
    def total(name):
        return sum((metrics[f"{j}.{name}"] for j in joints[1:]), metrics[f"{joints[0]}.{name}"])

    positive = [ops.positive_part(p) for ops, p in zip(joint_ops, powers, strict=True)]
    separate_noregen = total("energy_elec_noregen_J")
    out = {"energy_elec_J": total("energy_elec_J"), "energy_mech_J": total("energy_mech_J"),
           "energy_reversal_J": total("energy_reversal_J")}
    if bus == "separate":
        out["energy_elec_noregen_J"] = separate_noregen
        out["peak_elec_power_W"] = ca.mmax(sum(positive[1:], positive[0]))
        return out
    rows = [series[f"{j}.{name}"] for j in joints for name in ("link_speed_rad_s", "gearbox_speed_rad_s")]
    integral = bus_ops.integrator(dt, rows)
    exchanged = integral(sum(positive[1:], positive[0]) - bus_ops.positive_part(total_power))

    def positive_sum(ops, row):      # as model.metrics.period_metrics: Σ max(E, 0) of energies [J]
        return ca.sum2(ops.switch_power(row / period_s, row, 0))

    energy_total = sum(energy_rows[1:], energy_rows[0])
    exchanged_reversal = (sum(positive_sum(ops, e) for ops, e in zip(joint_ops, energy_rows, strict=True))
                          - positive_sum(bus_ops, energy_total))
    out["energy_elec_noregen_J"] = separate_noregen - exchanged - exchanged_reversal
    out["peak_elec_power_W"] = ca.mmax(total_power)
    return out
