"""The command line's options and their parsing: the click decorators the commands share (the task, the
problem, one design's spring values, the limits, --json) and the checks that turn option values into
the library's objects (a Trajectory, Limits, Bounds, topologies, a map's axes, drifts, sensors).

Degrees and milliseconds in, SI out; a value outside its accepted range (inputs.py) is a
SpringOptError naming the flag. Nothing here computes a result or prints one.
"""

from __future__ import annotations

import functools
import math

import click
import numpy as np

from ..errors import SpringOptError, check_number
from ..model.problem import SEA_REVERSALS, load_problem, problem_label
from ..model.thermal import DEFAULT_AMBIENT_C, check_temperature_C, thermal_resistance_K_W
from ..model.topology import DEFAULT_TOPOLOGIES, TOPOLOGY_SPECS
from ..model.trajectory import Trajectory
from ..optimise.objectives import OBJECTIVES
from . import inputs

#: The help text of a START:STOP:STEP option (ranges.parse_range).
RANGE_HELP = ("START:STOP:STEP (STOP included when it lies on the step) or one number")


# --- shared options ----------------------------------------------------------------------------------

def task_options(f):
    """The task: a sinusoid (--offset, --freq, --amplitude) or a periodic trajectory from a file
    (--trajectory, --period, --harmonics). The command receives ``task`` (a Trajectory, None when
    neither is given) and ``fit`` (trajectory_fit.FittedTrajectory of a file, else None)."""

    @functools.wraps(f)
    def wrapper(*args, offset_deg, freq_rad_s, amplitude_deg, trajectory_file, period_s, harmonics, **kwargs):
        task, fit = _task(offset_deg, freq_rad_s, amplitude_deg, trajectory_file, period_s, harmonics)
        return f(*args, task=task, fit=fit, **kwargs)

    for option in reversed((
            click.option("--offset", "offset_deg", type=float, help="Offset θ_o of the sinusoid [deg]."),
            click.option("--freq", "freq_rad_s", type=float, help="Frequency ω [rad/s] (not Hz)."),
            click.option("--amplitude", "amplitude_deg", type=float,
                         help="Amplitude θ_a [deg]  [default: 15]."),
            click.option("--trajectory", "trajectory_file", metavar="FILE",
                         help="A periodic task instead of the sinusoid: a time_s,angle_deg CSV, a task "
                              "TOML, or a built-in name (gait_knee, two_harmonics); docs/trajectories.md."),
            click.option("--period", "period_s", type=float,
                         help="Period of the --trajectory data [s]  [default: detected]."),
            click.option("--harmonics", type=int,
                         help="Fourier harmonics fitted to the --trajectory data  [default: chosen by "
                              "the fit residual]."))):
        wrapper = option(wrapper)
    return wrapper


def _task(offset_deg, freq_rad_s, amplitude_deg, trajectory_file, period_s, harmonics):
    """(Trajectory or None, FittedTrajectory or None) from the task options."""
    if trajectory_file is None:
        if period_s is not None or harmonics is not None:
            raise SpringOptError("--period and --harmonics apply to --trajectory data")
        if offset_deg is None and freq_rad_s is None:
            if amplitude_deg is not None:
                raise SpringOptError("--amplitude needs --offset and --freq")
            return None, None
        if offset_deg is None or freq_rad_s is None:
            raise SpringOptError(f"a sinusoidal task needs {'--offset' if offset_deg is None else '--freq'} "
                                 "(or give --trajectory FILE)")
        amplitude = 15.0 if amplitude_deg is None else amplitude_deg
        inputs.check_task(offset_deg, freq_rad_s, amplitude)
        return Trajectory.sinusoid(radians(offset_deg), radians(amplitude), freq_rad_s), None
    for flag, value in (("--offset", offset_deg), ("--freq", freq_rad_s), ("--amplitude", amplitude_deg)):
        if value is not None:
            raise SpringOptError(f"give either --trajectory or {flag} (the trajectory sets the whole task)")
    from ..tasks.trajectory_fit import load_trajectory_file

    fit = load_trajectory_file(trajectory_file, period_s, harmonics)
    check_shape(f"--trajectory {trajectory_file}:", fit.trajectory)
    return fit.trajectory, fit


def check_shape(where: str, task: Trajectory) -> None:
    """A periodic task's frequency, mean and half range, each in its accepted range."""
    inputs.FREQ.check(f"{where} its frequency", task.freq_rad_s)
    inputs.OFFSET.check(f"{where} its mean", math.degrees(task.mean_rad))
    inputs.AMPLITUDE.check(f"{where} its half range", math.degrees(task.amplitude_rad))


def need_task(task):
    if task is None:
        raise SpringOptError("give the task: --offset DEG --freq RAD_S [--amplitude DEG], or --trajectory FILE")
    return task


def problem_option(f):
    """--problem FILE and --sea-reversal READING; the command receives ``problem`` (a Problem)."""

    @functools.wraps(f)
    def wrapper(*args, problem_file, sea_reversal, **kwargs):
        problem = load_problem(problem_file)
        if sea_reversal is not None:
            problem = problem.replace(sea_reversal=sea_reversal)
        return f(*args, problem=problem, **kwargs)

    wrapper = click.option(
        "--sea-reversal", type=click.Choice(SEA_REVERSALS), default=None,
        help="Reading of the SEA/SPEA link reversals: quasi_static (the gearbox output pays for the "
             "spring's Coulomb step) or paper (the printed approximation)  [default: the problem "
             "file's, else quasi_static]; docs/model.md.")(wrapper)
    return click.option("--problem", "problem_file", default=None, metavar="FILE",
                        help="Problem TOML file (default: the built-in beckerle2017).")(wrapper)


def design_options(f):
    """--topology and the spring values of one design."""
    f = click.option("--ks", "k_s", type=float, help="Series stiffness k_s [N·m/rad].")(f)
    f = click.option("--theta-nl", "theta_nl_deg", type=float,
                     help="No-load angle θ_nl of the parallel spring [deg].")(f)
    f = click.option("--kp", "k_p", type=float, help="Parallel stiffness k_p [N·m/rad].")(f)
    return click.option("--topology", type=click.Choice(tuple(TOPOLOGY_SPECS)), required=True,
                        help="Actuator topology.")(f)


def limit_options(f):
    """Actuator limits (objectives.Limits); ``parse_limits`` turns them into one."""
    for flag, name, text in reversed((
            ("--max-voltage", "max_voltage_V", "Limit |U| ≤ V [V]."),
            ("--within-supply", "within_supply", "Limit |U| to the problem's supply voltage."),
            ("--max-current", "max_current_A", "Limit the peak current [A]."),
            ("--max-current-rms", "max_current_rms_A", "Limit the RMS current [A]."),
            ("--max-motor-speed", "max_motor_speed_rad_s", "Limit the motor shaft speed [rad/s]."),
            ("--max-spring-torque", "max_spring_torque_Nm", "Limit the torque of each spring [N·m]."),
            ("--max-spring-deflection", "max_spring_deflection_deg",
             "Limit the deflection of each spring [deg]."))):
        if name == "within_supply":
            f = click.option(flag, name, is_flag=True, help=text)(f)
        else:
            f = click.option(flag, name, type=float, help=text)(f)
    return f


def tolerance_options(f):
    """--spring-tolerance PCT, --preload-tolerance DEG, --tolerance-objective; the command receives
    ``tolerance`` (an optimise.tolerance.Tolerance, or None without either tolerance)."""

    @functools.wraps(f)
    def wrapper(*args, spring_tolerance_pct, preload_tolerance_deg, tolerance_objective, **kwargs):
        return f(*args, tolerance=parse_tolerance(spring_tolerance_pct, preload_tolerance_deg, tolerance_objective),
                 **kwargs)

    wrapper = click.option("--tolerance-objective", type=click.Choice(("worst", "mean")), default=None,
                           help="What a tolerance band is summarised by, and minimised  [default: worst].")(wrapper)
    wrapper = click.option("--preload-tolerance", "preload_tolerance_deg", type=float, default=None, metavar="DEG",
                           help="θ_nl of a built parallel spring within ± DEG [deg]  [default: 0].")(wrapper)
    return click.option("--spring-tolerance", "spring_tolerance_pct", type=float, default=None, metavar="PCT",
                        help="Every stiffness of a built spring within ± PCT %: design the springs whose "
                             "band has the least worst case (or mean); docs/design.md.")(wrapper)


def parse_tolerance(spring_pct, preload_deg, objective):
    """The Tolerance of the tolerance options (None without --spring-tolerance and --preload-tolerance)."""
    from ..optimise.tolerance import Tolerance

    if spring_pct is None and preload_deg is None:
        if objective is not None:
            raise SpringOptError("--tolerance-objective needs --spring-tolerance or --preload-tolerance")
        return None
    spring_pct = check_number(0.0 if spring_pct is None else spring_pct, "--spring-tolerance [%]", "nonneg")
    if spring_pct >= 50:
        raise SpringOptError(f"--spring-tolerance must be below 50 %, got {spring_pct:g}")
    preload_deg = check_number(0.0 if preload_deg is None else preload_deg, "--preload-tolerance [deg]", "nonneg")
    return Tolerance(spring_pct / 100, math.radians(preload_deg), objective or "worst")


def json_option(f):
    return click.option("--json", "as_json", is_flag=True, help="Print one JSON object.")(f)


def objective_option(what: str):
    """--objective, one of optimise.objectives.OBJECTIVES (default energy_elec); ``what``: its help,
    what the command minimises or compares."""
    return click.option("--objective", type=click.Choice(list(OBJECTIVES)), default="energy_elec", show_default=True,
                        help=what)


# --- option values -> library objects ------------------------------------------------------------------

def radians(value_deg):
    """Degrees -> radians, None kept."""
    return None if value_deg is None else math.radians(value_deg)


def parse_limits(problem, max_voltage_V=None, within_supply=False, max_current_A=None, max_current_rms_A=None,
                 max_motor_speed_rad_s=None, max_spring_torque_Nm=None, max_spring_deflection_deg=None):
    """The Limits the limit flags ask for (degrees in, radians inside)."""
    from ..optimise.objectives import Limits

    if within_supply and max_voltage_V is not None:
        raise SpringOptError("give either --max-voltage or --within-supply")
    for flag, value in (("--max-voltage", max_voltage_V), ("--max-current", max_current_A),
                        ("--max-current-rms", max_current_rms_A), ("--max-motor-speed", max_motor_speed_rad_s),
                        ("--max-spring-torque", max_spring_torque_Nm),
                        ("--max-spring-deflection", max_spring_deflection_deg)):
        if value is not None:
            check_number(value, flag, "positive")
    return Limits(voltage_V=problem.U_supply_V if within_supply else max_voltage_V,
                  current_peak_A=max_current_A, current_rms_A=max_current_rms_A,
                  motor_speed_rad_s=max_motor_speed_rad_s, spring_torque_Nm=max_spring_torque_Nm,
                  spring_deflection_rad=radians(max_spring_deflection_deg))


def check_finite_springs(k_p, k_s, theta_nl_deg) -> None:
    """--kp, --ks, --theta-nl, where given, must be finite and in their accepted ranges."""
    for name, value in (("--kp", k_p), ("--ks", k_s), ("--theta-nl", theta_nl_deg)):
        if value is not None:
            check_number(value, name)
    inputs.check_springs(k_p, k_s, theta_nl_deg)


def parse_topologies(text: str) -> tuple[str, ...]:
    """'all' or a comma list of topology names -> the names."""
    if text == "all":
        return DEFAULT_TOPOLOGIES
    names = tuple(t.strip() for t in text.split(",") if t.strip())
    for name in names:
        if name not in TOPOLOGY_SPECS:
            raise SpringOptError(f"unknown topology '{name}' (choose from all, {', '.join(TOPOLOGY_SPECS)})")
    if not names:
        raise SpringOptError("no topology given")
    return names


def _parse_range(text: str | None, name: str):
    """'LO:HI' with LO <= HI -> (lo, hi) floats, or None (ranges.parse_interval)."""
    from .ranges import parse_interval

    return None if text is None else parse_interval(text, name, allow_equal=True)


def design_bounds(kp_range, ks_range, theta_nl_range, gear_range, problem=None, task=None):
    """optimise.Bounds from --kp-range, --ks-range, --theta-nl-range [deg] and --gear-range (the
    defaults where one is not given: with the ``task`` (a Trajectory, a TaskSet, or its highest
    frequency [rad/s]) on ``problem``, the box that scales with it, optimise.design.default_bounds)."""
    from ..optimise.design import Bounds, default_bounds, task_freq_rad_s

    gear = _parse_range(gear_range, "--gear-range")
    if gear is not None and gear[0] <= 0:
        raise SpringOptError(f"--gear-range must be positive, got '{gear_range}'")
    defaults = Bounds(gear_ratio=gear)
    if task is not None:
        freq = task if isinstance(task, (int, float)) else task_freq_rad_s(task)
        defaults = default_bounds(load_problem(problem), freq, defaults)
    k_p, k_s = _parse_range(kp_range, "--kp-range"), _parse_range(ks_range, "--ks-range")
    for flag, accepted, given in (("--kp-range", inputs.K_P, k_p), ("--ks-range", inputs.K_S, k_s)):
        if given is not None:  # before Bounds() checks them: the message names the flag and the range
            accepted.check_span(flag, given)
    return Bounds(k_p=k_p or defaults.k_p, k_s=k_s or defaults.k_s,
                  theta_nl_rad=_theta_nl_range(theta_nl_range) or defaults.theta_nl_rad, gear_ratio=gear)


def _theta_nl_range(text: str | None):
    """--theta-nl-range LO:HI [deg] -> (lo, hi) [rad], each in the accepted θ_nl range, or None."""
    interval = _parse_range(text, "--theta-nl-range")
    if interval is None:
        return None
    inputs.THETA_NL.check_span("--theta-nl-range", interval)
    return math.radians(interval[0]), math.radians(interval[1])


def check_fixed_topologies(topologies, fixed: dict) -> None:
    """Every topology designed takes each fixed value given, as ``evaluate`` asks of a design."""

    for key, flag in (("k_p", "--kp"), ("theta_nl_rad", "--theta-nl"), ("k_s", "--ks")):
        if fixed.get(key) is None:
            continue
        cannot = [t for t in topologies if key not in TOPOLOGY_SPECS[t].design_keys]
        if cannot:
            takers = ",".join(t for t in TOPOLOGY_SPECS if key in TOPOLOGY_SPECS[t].design_keys)
            raise SpringOptError(f"{flag}: topology {cannot[0]} takes no {flag[2:].replace('-', '_')} "
                                 f"(choose --topology among {takers})")


def thermal_options(thermal: bool, ambient_C, tasks_file, problem) -> dict:
    """design's --thermal and --ambient as design()'s keywords; refused in one line where the problem
    lacks the motor's thermal resistances (naming the file and the keys), with --tasks, or for an
    --ambient without --thermal."""
    if not thermal:
        if ambient_C is not None:
            raise SpringOptError("--ambient is the ambient temperature of --thermal: give --thermal too")
        return {}
    if tasks_file is not None:
        raise SpringOptError("--thermal rates one task's designs: not with --tasks")
    ambient_C = DEFAULT_AMBIENT_C if ambient_C is None else ambient_C
    check_temperature_C(ambient_C, "--ambient")
    thermal_resistance_K_W(load_problem(problem), problem_label(problem))
    return {"thermal": True, "ambient_C": ambient_C}


def check_plot_path(path: str) -> None:
    """--plot: a .png, .pdf or .svg file that can be written, checked before any computing."""
    from .outputs import check_file

    check_file("--plot", path, (".png", ".pdf", ".svg"))


def check_csv_path(path: str) -> None:
    """--csv: a .csv file that can be written, checked before any computing."""
    from .outputs import check_file

    check_file("--csv", path, (".csv",))


# --- natural ----------------------------------------------------------------------------------------

def natural_offset(offset_deg, theta_nl_deg, freq_rad_s) -> float:
    """natural: the offset [rad], once the offset, θ_nl and frequency given are finite and accepted."""
    inputs.check_task(offset_deg, freq_rad_s)  # each message names its flag and the accepted range
    inputs.THETA_NL.check("--theta-nl", theta_nl_deg)
    return radians(offset_deg)


# --- map --------------------------------------------------------------------------------------------

def map_shape(trajectory_file, period_s, harmonics):
    """The Trajectory whose shape a map plays in every cell (None: the sinusoid)."""
    if trajectory_file is not None:
        from ..tasks.trajectory_fit import load_trajectory_file

        return load_trajectory_file(trajectory_file, period_s, harmonics).trajectory
    if period_s is not None or harmonics is not None:
        raise SpringOptError("--period and --harmonics apply to --trajectory data")
    return None


def map_axes(offset_text, freq_text, amplitude_text, shape, yes: bool):
    """(offsets [rad], freqs [rad/s], amplitudes [rad], specs) of a map: the three ranges given in
    degrees (and rad/s), each in its accepted range, and the range texts as given (amplitude defaulting
    to 15, or the shape's own half range)."""
    from .ranges import parse_range

    if amplitude_text is None:
        amplitude_text = "15" if shape is None else repr(round(math.degrees(shape.amplitude_rad), 9))
    offsets = parse_range(offset_text, "--offset")
    freqs = parse_range(freq_text, "--freq")
    amplitudes = parse_range(amplitude_text, "--amplitude")
    if freqs[0] <= 0:
        raise SpringOptError(f"--freq {freq_text}: frequencies must be positive")
    if amplitudes[0] < 0:
        raise SpringOptError(f"--amplitude {amplitude_text}: amplitudes must not be negative")
    for flag, accepted, values in (("--offset", inputs.OFFSET, offsets), ("--freq", inputs.FREQ, freqs),
                                   ("--amplitude", inputs.AMPLITUDE, amplitudes)):
        accepted.check_span(flag, values)
    cells = len(offsets) * len(freqs) * len(amplitudes)
    if cells > inputs.MAP_CELLS and not yes:
        raise SpringOptError(f"--offset × --freq × --amplitude make {cells} cells, more than {inputs.MAP_CELLS}: "
                             f"add --yes to run them (an estimate of the time follows the first cells)")
    specs = {"offset_deg": offset_text, "amplitude_deg": amplitude_text, "freq_rad_s": freq_text}
    return np.radians(offsets), freqs, np.radians(amplitudes), specs


# --- sensitivity ------------------------------------------------------------------------------------

def sensitivity_drifts(task, freq_drift_text: str, offset_drift_text: str, reoptimise: bool):
    """(frequency drifts [fraction of ω], offset drifts [rad]) from --freq-drift [%] and --offset-drift
    [deg], the drifted tasks in their accepted ranges and not too many of them."""
    from .ranges import parse_range

    freq_drifts = parse_range(freq_drift_text, "--freq-drift") / 100.0
    offset_drifts = parse_range(offset_drift_text, "--offset-drift")
    _check_drifts(task, freq_drift_text, freq_drifts, offset_drift_text, offset_drifts)
    cells, cuts = freq_drifts.size * offset_drifts.size, freq_drifts.size + offset_drifts.size
    if cells > inputs.SENSITIVITY_CELLS:
        raise SpringOptError(f"--freq-drift × --offset-drift make {cells} drifted tasks, more than "
                             f"{inputs.SENSITIVITY_CELLS} (docs/inputs.md): use larger steps")
    if reoptimise and cuts > inputs.REOPTIMISED_TASKS:
        raise SpringOptError(f"--reoptimise over {cuts} drifted tasks, more than {inputs.REOPTIMISED_TASKS} "
                             f"(docs/inputs.md): use larger --freq-drift and --offset-drift steps")
    return freq_drifts, np.radians(offset_drifts)


def _check_drifts(task, freq_text, freq_drifts, offset_text, offset_drifts) -> None:
    """The drifted tasks' frequencies and offsets stay in their accepted ranges."""
    freqs = task.freq_rad_s * (1.0 + freq_drifts)
    offsets = math.degrees(task.mean_rad) + offset_drifts
    for flag, text, accepted, values, unit in (("--freq-drift", freq_text, inputs.FREQ, freqs, "rad/s"),
                                               ("--offset-drift", offset_text, inputs.OFFSET, offsets, "deg")):
        for value in (float(np.min(values)), float(np.max(values))):
            if not accepted.low <= value <= accepted.high:
                raise SpringOptError(f"{flag} {text} takes {accepted.what} to {value:g} {unit}, outside "
                                     f"{accepted.text()} (docs/inputs.md)")


# --- simulate ---------------------------------------------------------------------------------------

def simulation_sensors(sampling_hz, encoder_cpt, velocity_filter_ms):
    """closed_loop.Sensors from --sampling-hz, --encoder-cpt and --velocity-filter-ms."""
    from ..closed_loop.simulate import Sensors

    if not velocity_filter_ms >= 0:  # said in ms, the unit of the flag
        raise SpringOptError(f"--velocity-filter-ms must be finite and not negative, got {velocity_filter_ms:g} ms")
    return Sensors(sampling_hz=sampling_hz, encoder_cpt=encoder_cpt,
                   velocity_filter_s=_simulate_number("--velocity-filter-ms", velocity_filter_ms) / 1e3)


def _simulate_number(name: str, value: float) -> float:
    if not math.isfinite(value):
        raise SpringOptError(f"{name} must be finite, got {value}")
    return value


def check_simulation_length(task, periods: int, startup_periods: int, sampling_hz) -> None:
    """Refuse simulations that would run for minutes or outrun the integrator (inputs.SIMULATED_FREQ,
    SIMULATED_PERIODS, SIMULATED_STEPS)."""
    from ..closed_loop.simulate import RAMP_PERIODS

    inputs.SIMULATED_FREQ.check("--freq", task.freq_rad_s)
    for flag, value, low, why in (("--periods", periods, 1, "period averaged"),
                                  ("--startup-periods", startup_periods, RAMP_PERIODS,
                                   f"start-up periods (the task fades in over the first {RAMP_PERIODS})")):
        if value < low:
            raise SpringOptError(f"{flag} {value}: at least {low} {why}, and at most {inputs.SIMULATED_PERIODS} "
                                 f"periods in all (docs/inputs.md)")
    total = periods + startup_periods
    if total > inputs.SIMULATED_PERIODS:
        raise SpringOptError(f"--periods {periods} with --startup-periods {startup_periods}: at most "
                             f"{inputs.SIMULATED_PERIODS} periods in all (docs/inputs.md)")
    if sampling_hz is not None and math.isfinite(sampling_hz) and sampling_hz > 0:
        steps = sampling_hz * task.period_s * total
        if steps > inputs.SIMULATED_STEPS:
            raise SpringOptError(f"--sampling-hz {sampling_hz:g} over {total} periods of {task.period_s:.3g} s is "
                                 f"{steps:.3g} controller steps, more than {inputs.SIMULATED_STEPS:.0e} "
                                 f"(docs/inputs.md): fewer periods or a lower rate")


# --- select -----------------------------------------------------------------------------------------

def check_select_numbers(supply_V, max_mass_kg, max_price, max_winding_temp_C, ambient_C) -> None:
    """--supply, --max-mass, --max-price, --max-winding-temp, --ambient: select's own check
    (selection.select.check_select_values), naming the flags."""
    from ..selection.select import check_select_values

    check_select_values(supply_V, max_mass_kg, max_price, max_winding_temp_C, ambient_C,
                        {"supply_V": "--supply", "max_mass_kg": "--max-mass", "max_price": "--max-price",
                         "max_winding_temp_C": "--max-winding-temp", "ambient_C": "--ambient"})
