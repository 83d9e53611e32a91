"""The actuators under the paper's controllers, run from rest to periodic steady state.

The inverse model (model.py) assumes perfect tracking. Here the plant (forward_dynamics.py) is driven
by a motor current that a controller (controllers.py, eqs. 16-18) computes from measured states,
integrated from rest until the motion is periodic; the electrical energy per period is then measured as
the experiment measured it: start-up periods dropped, the rest averaged (docs/simulate.md). This module
owns the sensors, the reference, the two integrations of the loop and the Simulation result;
bandwidth.py repeats the run at several controller bandwidths.

Integrators. Continuous (ideal) feedback: CVODES (BDF, stiff-capable: the smoothing makes the plant
stiff near every reversal) over the whole run, energies as quadratures. Sampled feedback (2 kHz, zero
order hold): one fixed-step Radau IIA collocation step (order 3, A- and L-stable) per sampling interval, the
sampled controller and sensors in between, chained by CasADi's mapaccum.
"""

from __future__ import annotations

import contextlib
import io
import math
import time
import warnings
from dataclasses import dataclass, field

import casadi as ca
import numpy as np

from .. import validate
from ..errors import SpringOptError, check_number
from ..model.checks import check_design, check_task
from ..model.period import Evaluation, evaluate, topology_metrics
from ..model.problem import SEA_REVERSALS, Problem, load_problem
from ..model.topology import TOPOLOGY_SPECS, Design
from ..model.trajectory import Trajectory
from .controllers import pea_current, pole_placement_gains, sea_current
from .forward_dynamics import (
    ABS_TOL,
    DEFAULT_SPEED_WIDTH_RAD_S,
    REL_TOL,
    PlantOutput,
    plant,
    plant_springs,
    rest_state,
    stored_energy,
)

#: Default error-dynamics pole ω_c (all poles at −ω_c) as a multiple of the task frequency ω: the
#: loop's rejection of the periodic disturbances (friction, gearbox losses) goes with (ω/ω_c)^r, so a fixed
#: ratio tracks every task about equally well (docs/simulate.md: tracking and energy against ω_c).
DEFAULT_BANDWIDTH_PER_FREQ = 8.0
#: Periods averaged, as the experiment (at least ten), and start-up periods dropped before them.
DEFAULT_PERIODS = 10
DEFAULT_STARTUP_PERIODS = 5
#: The reference's oscillation ramps up from zero over this many periods (C⁴ smooth): a start from rest.
RAMP_PERIODS = 2
#: Output samples per period in continuous mode (peaks and plots; energies are exact quadratures).
SAMPLES_PER_PERIOD = 512
#: Sampling intervals per mapaccum call in sampled mode (one Function, called block by block).
CHUNK_STEPS = 2048
#: With a series spring, exact tracking costs at least the quasi_static inverse energy (docs/model.md:
#: the reversal move made quasi-statically is its cheapest). The closed loop may fall below it by the
#: tracking lag of the uncompensated losses, which costs up to −1.6 % against the inverse model at the
#: default bandwidth where nothing else separates them (PEA, rigid, no link Coulomb friction); further
#: below, the loop does not track exactly through the reversals (docs/simulate.md).
LOWER_BOUND_TOLERANCE = 0.03
#: The loop follows the task when its RMS tracking error is at most this fraction of the task's
#: amplitude (half its peak-to-peak range; at least 1° for a task that holds still). A link that
#: sticks (the rigid actuator at 30°, 15°, 0.1 rad/s stays put: 11.4° RMS, 76 % of its 15°) or lags
#: that much does not do the task, and its energy says nothing about the task's; a tracking loop at
#: the default bandwidth stays below 1 % of the amplitude on the paper's tasks.
TRACKING_LIMIT = 0.2

#: Rows of ``Simulation.series`` besides time_s (the first ten named as model.SERIES_NAMES).
SERIES_ROWS = (
    "elec_power_W", "mech_power_W", "current_A", "voltage_V", "motor_speed_rad_s",
    "gearbox_torque_Nm", "series_spring_torque_Nm", "parallel_spring_torque_Nm",
    "link_speed_rad_s", "gearbox_speed_rad_s", "theta_rad", "theta_ref_rad",
)
#: Energy per period of each term of the balance ∫U I = Σ losses + Δ(stored) [J].
BALANCE_TERMS = (
    "copper_J", "motor_viscous_J", "gearbox_loss_J", "gearbox_shaft_friction_J", "link_friction_J",
    "inductance_J",
)
_QUADRATURES = ("energy_elec_J", "energy_elec_noregen_J", "energy_mech_J", "current_sq_A2s",
                "tracking_sq_rad2s") + BALANCE_TERMS


# --- sensors -----------------------------------------------------------------------------------------

@dataclass(frozen=True)
class Sensors:
    """What the controller measures. The default is ideal: the true state, continuously.

    ``sampling_hz``: the controller runs at this rate and holds its current in between (zero-order
    hold); the paper's board runs at 2000 Hz. ``encoder_cpt``: counts per turn of the two incremental
    encoders, one on the link (output) shaft for θ and one on the motor shaft for θ_m (so q = θ_m/n is
    resolved n times finer); angles are rounded to the nearest count. The PEA's θ is read from the
    motor encoder (θ = θ_m/n there). ``velocity_filter_s``: the speeds θ̇ and θ̇_m are first-order
    backward differences of the sampled angles, then, if this time constant is > 0, low-passed by a
    first-order filter (backward Euler). Quantisation and filtering need ``sampling_hz``.
    """

    sampling_hz: float | None = None
    encoder_cpt: int | None = None
    velocity_filter_s: float = 0.0

    def __post_init__(self):
        if self.sampling_hz is not None:
            check_number(self.sampling_hz, "sampling rate", "positive", "Hz")
        cpt = self.encoder_cpt
        if cpt is not None and (isinstance(cpt, bool) or not isinstance(cpt, (int, np.integer)) or cpt < 1):
            raise SpringOptError(f"encoder counts per turn must be a positive integer, got {self.encoder_cpt!r}")
        check_number(self.velocity_filter_s, "velocity filter time constant", "nonneg", "s")
        if self.sampling_hz is None and (self.encoder_cpt is not None or self.velocity_filter_s > 0):
            raise SpringOptError("encoder quantisation and the velocity filter need a sampling rate")

    @property
    def ideal(self) -> bool:
        return self.sampling_hz is None

    def to_dict(self) -> dict:
        return {"sampling_hz": self.sampling_hz, "encoder_cpt": self.encoder_cpt,
                "velocity_filter_s": self.velocity_filter_s}


# --- the reference ---------------------------------------------------------------------------------

def _smoothstep(x, continuity: int = 4):
    """0 → 1 on [0, 1] with the first ``continuity`` derivatives zero at both ends (polynomial)."""
    m = continuity
    s = 0
    for k in range(m + 1):
        s = s + math.comb(m + k, k) * math.comb(2 * m + 1, m - k) * (-x) ** k
    return s * x ** (m + 1)


def reference(trajectory_params, harmonics: int, t, order: int, ramp_s: float) -> list:
    """θ_d and its first ``order`` time derivatives at time t (symbols).

    θ_d = c_0 + s(t) (θ_task(t) − c_0): the task's oscillation faded in by a C⁴ smoothstep s over
    ``ramp_s`` seconds (s = 1 after), so that the plant starts at rest at c_0 with a consistent reference.
    """
    omega, mean = trajectory_params[0], trajectory_params[1]
    a = trajectory_params[2:2 + harmonics]
    b = trajectory_params[2 + harmonics:2 + 2 * harmonics]
    oscillation = 0
    for h in range(1, harmonics + 1):
        oscillation = oscillation + a[h - 1] * ca.cos(h * omega * t) + b[h - 1] * ca.sin(h * omega * t)
    if ramp_s > 0:
        fade = ca.if_else(t < ramp_s, _smoothstep(ca.fmin(ca.fmax(t / ramp_s, 0), 1)), 1)
    else:
        fade = 1
    derivatives = [mean + fade * oscillation]
    for _ in range(order):
        derivatives.append(ca.jacobian(derivatives[-1], t))
    return derivatives


# --- the closed loop ------------------------------------------------------------------------------

def _control(problem, topology, k_p, m_p, k_s, desired, measured, gains, feedforward):
    if TOPOLOGY_SPECS[topology].series_spring:
        return sea_current(problem, k_s, k_p, m_p, desired, *measured, gains, feedforward)
    return pea_current(problem, k_p, m_p, desired, *measured, gains, feedforward)


def _instant_rows(problem, out: PlantOutput, current, voltage, theta, theta_ref):
    """SERIES_ROWS at one instant (symbols)."""
    n = problem.gear_ratio
    return ca.vertcat(voltage * current, out.gearbox_torque * out.gearbox_speed, current, voltage,
                      n * out.gearbox_speed, out.gearbox_torque, out.series_spring_torque,
                      out.parallel_spring_torque, out.link_speed, out.gearbox_speed, theta, theta_ref)


def _quadrature_rates(problem, out: PlantOutput, current, voltage, inductive_power, theta, theta_ref):
    """Integrands of _QUADRATURES (symbols)."""
    p_elec = voltage * current
    p_mech = out.gearbox_torque * out.gearbox_speed
    losses = out.losses
    return ca.vertcat(p_elec, ca.fmax(p_elec, 0), ca.fmax(p_mech, 0), current**2, (theta_ref - theta) ** 2,
                      problem.R_ohm * current**2, losses["motor_viscous"], losses["gearbox_loss"],
                      losses["gearbox_shaft_friction"], losses["link_friction"], inductive_power)


@dataclass(frozen=True)
class _ClosedLoopRecord:
    """What one closed-loop run (continuous or sampled) records, before simulate() averages it into a
    Simulation."""

    boundaries: np.ndarray    # cumulative quadratures at the period boundaries, (n_quad, periods + 1)
    time_s: np.ndarray        # output times
    rows: np.ndarray          # SERIES_ROWS at the output times
    stored_J: np.ndarray      # stored energy (kinetic, springs, gravity) at the period boundaries


def _run_continuous(problem, design, task, gains, feedforward, width, n_periods, ramp_s) -> _ClosedLoopRecord:
    topology = design.topology
    k_p, m_p, k_s = plant_springs(design)
    nx = 4 if TOPOLOGY_SPECS[topology].series_spring else 2
    order = len(gains)
    x = ca.SX.sym("x", nx)
    t = ca.SX.sym("t")
    traj = ca.SX.sym("trajectory", task.parameters().size)
    desired = reference(traj, task.harmonics, t, order, ramp_s)
    measured = [x[i] for i in range(nx)]
    law = _control(problem, topology, k_p, m_p, k_s, desired, measured, gains, feedforward)
    current = law.current
    out = plant(problem, topology, x, current, k_p, m_p, k_s, width)
    current_rate = ca.jtimes(current, x, out.state_rate) + ca.jacobian(current, t)
    n = problem.gear_ratio
    inductive = problem.L_H * current_rate
    voltage = inductive + problem.R_ohm * current + problem.k_t_Nm_A * n * out.gearbox_speed  # eq. (13)
    quad = _quadrature_rates(problem, out, current, voltage, inductive * current, x[0], desired[0])
    rows = ca.Function("rows", [x, t, traj], [_instant_rows(problem, out, current, voltage, x[0], desired[0])])

    period = task.period_s
    grid = np.linspace(0.0, n_periods * period, n_periods * SAMPLES_PER_PERIOD + 1)
    integrator = ca.integrator("closed_loop", "cvodes", {"x": x, "p": traj, "t": t, "ode": out.state_rate,
                                                          "quad": quad}, 0.0, grid[1:],
                               {"abstol": ABS_TOL, "reltol": REL_TOL, "max_num_steps": 200000,
                                "quad_err_con": True})
    x0 = rest_state(problem, topology, task.mean_rad, k_p, m_p, k_s)
    try:  # CVODES logs its failures line by line; the message below says it in one
        with contextlib.redirect_stdout(io.StringIO()), contextlib.redirect_stderr(io.StringIO()):
            result = integrator(x0=x0, p=task.parameters())
    except RuntimeError as exc:  # CVODES gave up: report it as one line
        raise SpringOptError(f"the closed-loop simulation failed ({str(exc).splitlines()[-1]})") from None
    states = np.hstack([np.array(x0)[:, None], np.asarray(result["xf"])])
    quads = np.hstack([np.zeros((len(_QUADRATURES), 1)), np.asarray(result["qf"])])
    values = np.asarray(rows.map(grid.size)(states, grid[None, :], np.tile(task.parameters()[:, None],
                                                                          (1, grid.size))))
    at = np.arange(0, grid.size, SAMPLES_PER_PERIOD)
    return _ClosedLoopRecord(quads[:, at], grid, values,
                             stored_energy(problem, topology, k_p, m_p, k_s, states[:, at]))


def _quantise(angle, cpt):
    if cpt is None:
        return angle
    step = 2 * math.pi / cpt
    return ca.floor(angle / step + 0.5) * step


def _held_current_interval(problem, topology, springs, width, harmonics, n_par, ramp_s, dt):
    """The plant over one sampling interval with the current held, local time τ ∈ [0, dt]: one Radau
    IIA collocation step, parameters (I, t_k, trajectory), with the quadratures of _QUADRATURES."""
    k_p, m_p, k_s = springs
    x = ca.SX.sym("x", 4 if TOPOLOGY_SPECS[topology].series_spring else 2)
    held = ca.SX.sym("I")
    t_k = ca.SX.sym("t_k")
    tau = ca.SX.sym("tau")
    traj = ca.SX.sym("trajectory", n_par)
    out = plant(problem, topology, x, held, k_p, m_p, k_s, width)
    voltage = problem.R_ohm * held + problem.k_t_Nm_A * problem.gear_ratio * out.gearbox_speed  # L dI/dt = 0 between samples
    theta_ref = reference(traj, harmonics, t_k + tau, 0, ramp_s)[0]
    quad = _quadrature_rates(problem, out, held, voltage, 0, x[0], theta_ref)
    return ca.integrator("hold", "collocation",
                         {"x": x, "p": ca.vertcat(held, t_k, traj), "t": tau, "ode": out.state_rate,
                          "quad": quad}, 0.0, dt,
                         {"number_of_finite_elements": 1, "interpolation_order": 2,
                          "collocation_scheme": "radau", "rootfinder": "fast_newton",
                          "simplify": True})


def _run_sampled(problem, design, task, gains, feedforward, width, n_periods, ramp_s, sensors) -> _ClosedLoopRecord:
    topology = design.topology
    springs = k_p, m_p, k_s = plant_springs(design)
    series = TOPOLOGY_SPECS[topology].series_spring
    nx = 4 if series else 2
    na = nx // 2        # measured angles: θ (PEA: from θ_m); SEA: θ and q = θ_m / n
    order = len(gains)
    n = problem.gear_ratio
    dt = 1.0 / sensors.sampling_hz
    n_par = task.parameters().size
    interval = _held_current_interval(problem, topology, springs, width, task.harmonics, n_par, ramp_s, dt)

    # The controller at the sample instant t_k: sensors, differentiation, eq. (16) or (17).
    memory = ca.SX.sym("memory", nx + 2 * na)   # plant state, previous measured angles, filtered speeds
    t_k = ca.SX.sym("t_k")
    traj = ca.SX.sym("trajectory", n_par)
    xs, previous, speeds = memory[:nx], memory[nx:nx + na], memory[nx + na:]
    if series:
        angles = ca.vertcat(_quantise(xs[0], sensors.encoder_cpt),
                            _quantise(n * xs[2], sensors.encoder_cpt) / n)
    else:
        angles = ca.vertcat(_quantise(n * xs[0], sensors.encoder_cpt) / n)
    raw = (angles - previous) / dt
    alpha = dt / (sensors.velocity_filter_s + dt)
    speeds_next = speeds + alpha * (raw - speeds)
    desired = reference(traj, task.harmonics, t_k, order, ramp_s)
    measured = [angles[0], speeds_next[0]] + ([angles[1], speeds_next[1]] if series else [])
    law = _control(problem, topology, k_p, m_p, k_s, desired, measured, gains, feedforward)
    out_k = plant(problem, topology, xs, law.current, k_p, m_p, k_s, width)
    voltage_k = problem.R_ohm * law.current + problem.k_t_Nm_A * n * out_k.gearbox_speed
    rows_k = _instant_rows(problem, out_k, law.current, voltage_k, xs[0], desired[0])
    controller = ca.Function("controller", [memory, t_k, traj],
                             [law.current, ca.vertcat(angles, speeds_next), rows_k])

    # One sampling interval: the controller at t_k, then the plant with its current held.
    mem = ca.MX.sym("memory", nx + 2 * na)
    tk = ca.MX.sym("t_k")
    par = ca.MX.sym("trajectory", n_par)
    current_k, sensed, rows_mx = controller(mem, tk, par)
    step_out = interval(x0=mem[:nx], p=ca.vertcat(current_k, tk, par))
    step = ca.Function("step", [mem, tk, par],
                       [ca.vertcat(step_out["xf"], sensed), ca.vertcat(rows_mx, step_out["qf"])])

    n_steps = math.ceil(n_periods * task.period_s / dt) + 1
    x0 = rest_state(problem, topology, task.mean_rad, k_p, m_p, k_s)
    angles0 = [x0[0], x0[2]] if series else [x0[0]]
    start = np.array(x0 + angles0 + [0.0] * na)
    memories, outputs = _chain_steps(step, start, n_steps, dt, task.parameters(), sensors.sampling_hz,
                                     sensors.encoder_cpt)
    return _sampled_record(problem, topology, springs, memories, outputs, np.arange(n_steps) * dt, dt,
                           n_periods, task.period_s)


def _chain_steps(step, start: np.ndarray, n_steps: int, dt: float, parameters: np.ndarray, sampling_hz: float,
                 encoder_cpt: int | None = None):
    """``step`` chained ``n_steps`` times from the memory ``start``, CHUNK_STEPS intervals per mapaccum
    call: (memories at the n_steps + 1 sample instants, outputs over each interval: SERIES_ROWS at its
    start, then its quadrature increments). ``encoder_cpt`` only words the message of a failed step."""
    chunk = min(n_steps, CHUNK_STEPS)
    run = step.mapaccum("run", chunk)
    memory_parts, output_parts = [start[:, None]], []
    par_block = np.tile(parameters[:, None], (1, chunk))
    for first in range(0, n_steps, chunk):
        block_times = first * dt + np.arange(chunk) * dt
        try:  # on a failure CasADi prints the inputs of every call on the stack; the message below says it
            with contextlib.redirect_stdout(io.StringIO()), contextlib.redirect_stderr(io.StringIO()):
                mem_block, out_block = run(memory_parts[-1][:, -1], block_times[None, :], par_block)
        except RuntimeError:  # the implicit step over dt did not converge: one line, not CasADi's trace
            if encoder_cpt is not None:  # a coarse encoder fails at any rate (1 and 16 counts at 2 and 20 kHz)
                raise SpringOptError(f"the sampled closed loop failed with --encoder-cpt {encoder_cpt} "
                                     f"({360 / encoder_cpt:.3g}° a count): one step of {1e3 * dt:.3g} ms does not "
                                     f"converge, and a higher --sampling-hz does not help so coarse an encoder; "
                                     f"give more counts per turn (e.g. 4096)") from None
            raise SpringOptError(f"the sampled closed loop failed at {sampling_hz:g} Hz: one step of "
                                 f"{1e3 * dt:.3g} ms does not converge on this stiff plant; use a higher "
                                 f"--sampling-hz (the paper's 2000 Hz, more for stiff springs at high "
                                 f"frequency)") from None
        memory_parts.append(np.asarray(mem_block))
        output_parts.append(np.asarray(out_block))
    memories = np.hstack(memory_parts)[:, :n_steps + 1]
    outputs = np.hstack(output_parts)[:, :n_steps]
    if not np.all(np.isfinite(outputs)):
        raise SpringOptError("the sampled closed loop diverged (try a lower --gains-bandwidth)")
    return memories, outputs


def _sampled_record(problem, topology, springs, memories, outputs, times, dt, n_periods, period_s) -> _ClosedLoopRecord:
    """The record of a sampled run from its chained steps (``times``: the sample instants)."""
    n_steps = times.size
    rows = outputs[:len(SERIES_ROWS)]
    increments = outputs[len(SERIES_ROWS):]
    # Cumulative quadratures at the sample instants, then at the period boundaries (linear between).
    cumulative = np.hstack([np.zeros((increments.shape[0], 1)), np.cumsum(increments, axis=1)])
    edges = np.append(times, n_steps * dt)
    bounds = np.arange(n_periods + 1) * period_s
    at_bounds = np.vstack([np.interp(bounds, edges, c) for c in cumulative])
    # The held current jumps at every sample: each jump puts L Δ(I²)/2 into the inductance. Their sum
    # over a period telescopes to L (I_end² − I_start²)/2 (docs/simulate.md).
    current = rows[SERIES_ROWS.index("current_A")]
    held_at = np.interp(bounds, times, current)
    inductance = problem.L_H * 0.5 * (held_at**2 - held_at[0] ** 2)
    at_bounds[_QUADRATURES.index("energy_elec_J")] += inductance
    at_bounds[_QUADRATURES.index("inductance_J")] += inductance
    nx = 4 if TOPOLOGY_SPECS[topology].series_spring else 2
    states_at = np.vstack([np.interp(bounds, edges, memories[i]) for i in range(nx)])
    return _ClosedLoopRecord(at_bounds, times, rows, stored_energy(problem, topology, *springs, states_at))


# --- the result ------------------------------------------------------------------------------------

@dataclass(frozen=True)
class Simulation:
    """A design under its controller on a task, at periodic steady state.

    ``metrics`` has evaluate's names (without ``energy_reversal_J``: the plant makes that move itself),
    each the mean over the averaged periods. ``inverse_readings`` holds the exact inverse-dynamics
    evaluation of the same design and task in both readings of the link reversals (docs/model.md),
    keyed by reading; ``inverse`` is the one of the problem's reading.
    """

    design: Design
    task: Trajectory
    problem: Problem
    sensors: Sensors
    bandwidth_rad_s: float
    gains: tuple
    feedforward: bool
    startup_periods: int
    periods: int
    metrics: dict
    tracking_rms_rad: float
    tracking_peak_rad: float
    period_energy_elec_J: np.ndarray = field(repr=False)   # every period, start-up included
    balance_J: dict = field(repr=False)                    # per-period means of BALANCE_TERMS, stored, residual
    series: dict = field(repr=False)                       # over the averaged periods
    inverse_readings: dict = field(repr=False)             # {sea_reversal reading: Evaluation}
    wall_s: float = 0.0

    @property
    def tracking_limit_rad(self) -> float:
        """The largest RMS tracking error [rad] at which the link still follows the task (TRACKING_LIMIT)."""
        return TRACKING_LIMIT * max(self.task.amplitude_rad, math.radians(1.0))

    @property
    def tracking_ok(self) -> bool:
        """Whether the link follows the task: RMS tracking error within ``tracking_limit_rad``."""
        return self.tracking_rms_rad <= self.tracking_limit_rad

    @property
    def inverse(self) -> Evaluation:
        """The inverse-dynamics evaluation in the problem's reading of the link reversals."""
        return self.inverse_readings[self.problem.sea_reversal]

    @property
    def energy_change(self) -> float:
        """Largest period-to-period change of the electrical energy over the averaged periods, relative."""
        e = self.period_energy_elec_J[self.startup_periods:]
        if e.size < 2:
            return 0.0
        return float(np.max(np.abs(np.diff(e))) / max(abs(np.mean(e)), 1e-300))

    def energy_relative_to(self, reading: str) -> float:
        """(simulated − inverse-dynamics) / inverse-dynamics net electrical energy per period, with the
        inverse model in ``reading`` (quasi_static or paper)."""
        inv = self.inverse_readings[reading].metrics["energy_elec_J"]
        return (self.metrics["energy_elec_J"] - inv) / abs(inv)

    @property
    def energy_relative_to_inverse(self) -> float:
        """energy_relative_to the problem's reading."""
        return self.energy_relative_to(self.problem.sea_reversal)

    def to_dict(self) -> dict:
        readings = {}
        for reading, evaluation in self.inverse_readings.items():
            readings[reading] = {"energy_elec_J": evaluation.metrics["energy_elec_J"],
                                 "energy_reversal_J": evaluation.metrics.get("energy_reversal_J", 0.0),
                                 "relative_difference": self.energy_relative_to(reading)}
        return {
            "topology": self.design.topology,
            "design": self.design.to_dict(),
            "task": self.task.to_dict(),
            "problem": self.problem.name,
            "model": self.problem.model_dict(),
            "metrics": self.metrics,
            "tracking_rms_deg": math.degrees(self.tracking_rms_rad),
            "tracking_peak_deg": math.degrees(self.tracking_peak_rad),
            "tracking_ok": self.tracking_ok,
            "tracking_limit_deg": math.degrees(self.tracking_limit_rad),
            "inverse_dynamics": {
                "sea_reversal": self.problem.sea_reversal,
                "energy_elec_J": self.inverse.metrics["energy_elec_J"],
                "relative_difference": self.energy_relative_to_inverse,
                "readings": readings,
            },
            "controller": {"bandwidth_rad_s": self.bandwidth_rad_s,
                           "gains": {f"R{k}": g for k, g in enumerate(self.gains)},
                           "feedforward": self.feedforward},
            "sensors": self.sensors.to_dict(),
            "periods": {"startup": self.startup_periods, "averaged": self.periods,
                        "energy_change_max": self.energy_change},
            "energy_balance_J": self.balance_J,
            "wall_s": self.wall_s,
        }


def inverse_readings(design: Design, task: Trajectory, problem: Problem) -> dict:
    """evaluate() of ``design`` on ``task`` in every reading of the link reversals, {reading: Evaluation}.
    Without a series spring the readings coincide and one evaluation serves both."""
    if not TOPOLOGY_SPECS[design.topology].series_spring:
        evaluation = evaluate(design, task, problem=problem)
        return {reading: evaluation for reading in SEA_REVERSALS}
    return {reading: evaluate(design, task, problem=problem.replace(sea_reversal=reading)) for reading in SEA_REVERSALS}


def simulate(design: Design, task: Trajectory, *, problem=None,
             bandwidth_rad_s: float | None = None, periods: int = DEFAULT_PERIODS,
             startup_periods: int = DEFAULT_STARTUP_PERIODS, sensors: Sensors | None = None,
             feedforward: bool = True, speed_width_rad_s: float = DEFAULT_SPEED_WIDTH_RAD_S) -> Simulation:
    """Run ``design`` under its controller (eq. 16 or 17 with eq. 18) on ``task`` to periodic steady state.

    The plant starts at rest at the task's mean angle; the reference's oscillation fades in over
    RAMP_PERIODS periods. ``startup_periods`` periods are dropped and the next ``periods`` averaged.
    Gains place every error-dynamics pole at −``bandwidth_rad_s``, by default
    DEFAULT_BANDWIDTH_PER_FREQ times the task's (fundamental) frequency.
    """
    started = time.perf_counter()
    check_design(design), check_task(task)  # types and the accepted ranges, as evaluate's
    validate.SIMULATED_FREQ.check_si("task.freq_rad_s", task.freq_rad_s)
    problem = load_problem(problem)
    sensors = Sensors() if sensors is None else sensors
    if bandwidth_rad_s is None:
        bandwidth_rad_s = DEFAULT_BANDWIDTH_PER_FREQ * task.freq_rad_s
    bandwidth = check_number(bandwidth_rad_s, "gains bandwidth", "positive", "rad/s")
    width = check_number(speed_width_rad_s, "speed width", "positive", "rad/s")
    for name, value, low in (("periods", periods, 1), ("start-up periods", startup_periods, RAMP_PERIODS)):
        if isinstance(value, bool) or not isinstance(value, (int, np.integer)) or value < low:
            raise SpringOptError(f"{name} must be an integer >= {low}, got {value!r}")
    order = 4 if TOPOLOGY_SPECS[design.topology].series_spring else 2
    gains = pole_placement_gains(order, bandwidth)
    ramp_s = RAMP_PERIODS * task.period_s
    total = startup_periods + periods
    if sensors.ideal:
        run = _run_continuous(problem, design, task, gains, feedforward, width, total, ramp_s)
    else:
        run = _run_sampled(problem, design, task, gains, feedforward, width, total, ramp_s, sensors)

    per_period = np.diff(run.boundaries, axis=1)          # (n_quad, total)
    kept = slice(startup_periods, total)
    mean = {name: float(np.mean(per_period[i, kept])) for i, name in enumerate(_QUADRATURES)}
    period_s = task.period_s
    in_kept = (run.time_s >= startup_periods * period_s - 1e-12) & (run.time_s < total * period_s - 1e-12)
    rows = {name: run.rows[i, in_kept] for i, name in enumerate(SERIES_ROWS)}
    times = run.time_s[in_kept]
    peaks = _period_peaks(rows, times, period_s, startup_periods, periods)
    signed_peaks = _period_peaks(rows, times, period_s, startup_periods, periods, signed=True)
    metrics = topology_metrics(design, {
        "energy_elec_J": mean["energy_elec_J"], "energy_elec_noregen_J": mean["energy_elec_noregen_J"],
        "energy_mech_J": mean["energy_mech_J"], "peak_mech_power_W": peaks["mech_power_W"],
        "current_rms_A": math.sqrt(max(mean["current_sq_A2s"], 0.0) / period_s),
        "current_peak_A": peaks["current_A"], "voltage_peak_V": peaks["voltage_V"],
        "motor_speed_peak_rad_s": peaks["motor_speed_rad_s"], "gearbox_torque_peak_Nm": peaks["gearbox_torque_Nm"],
        "series_spring_torque_peak_Nm": peaks["series_spring_torque_Nm"],
        "parallel_spring_torque_peak_Nm": peaks["parallel_spring_torque_Nm"],
        "peak_elec_power_W": signed_peaks["elec_power_W"],
    })

    stored = float(np.mean(np.diff(run.stored_J)[kept]))
    balance = {name: mean[name] for name in BALANCE_TERMS}
    balance["stored_change_J"] = stored
    balance["residual_J"] = mean["energy_elec_J"] - sum(balance.values())
    error = rows["theta_ref_rad"] - rows["theta_rad"]
    series = {"time_s": times} | rows
    sim = Simulation(
        design=design, task=task, problem=problem, sensors=sensors, bandwidth_rad_s=bandwidth,
        gains=gains, feedforward=feedforward, startup_periods=startup_periods, periods=periods,
        metrics=metrics, tracking_rms_rad=math.sqrt(max(mean["tracking_sq_rad2s"], 0.0) / period_s),
        tracking_peak_rad=float(np.max(np.abs(error))), period_energy_elec_J=per_period[0].copy(),
        balance_J=balance, series=series, inverse_readings=inverse_readings(design, task, problem),
        wall_s=time.perf_counter() - started)
    if not sim.tracking_ok:
        warnings.warn(f"the link does not follow the task: tracking error RMS {math.degrees(sim.tracking_rms_rad):.3g} "
                      f"deg, more than {100 * TRACKING_LIMIT:g} % of the amplitude "
                      f"({math.degrees(sim.tracking_limit_rad):.3g} deg); the energy is not the task's "
                      "(docs/simulate.md)", TrackingWarning, stacklevel=2)
    return sim


class TrackingWarning(RuntimeWarning):
    """A closed loop whose link does not follow its task (Simulation.tracking_ok is False)."""


def _period_peaks(rows: dict, times: np.ndarray, period_s: float, first: int, count: int,
                  signed: bool = False) -> dict:
    """max |row| (``signed``: max row) within each averaged period, averaged over the periods."""
    index = np.floor(times / period_s + 1e-9).astype(int) - first
    peaks = {}
    for name, row in rows.items():
        per = [np.max(row[index == k] if signed else np.abs(row[index == k])) for k in range(count)
               if np.any(index == k)]
        peaks[name] = float(np.mean(per))
    return peaks
