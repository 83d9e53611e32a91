"""The ``spring-opt`` command: a thin click layer over the Python API.

Degrees at this edge, SI inside. Every bad input ends as one line on stderr and a non-zero exit.
"""

from __future__ import annotations

import functools
import json
import math
import os
import sys
import warnings

import click
import numpy as np

from . import inputs
from .errors import SolverWarning, SpringOptError, check_number
from .model import evaluate
from .natural import (
    k_p_for_link_resonance,
    k_p_for_system_resonance,
    k_s_for_antiresonance,
    k_s_for_resonance,
    natural_frequencies,
)
from .objectives import OBJECTIVES
from .problem import SEA_REVERSALS, load_problem
from .streams import solver_output_to_stderr, still_running
from .topology import TOPOLOGIES, TOPOLOGY, Design
from .trajectory import Trajectory

EXIT_BAD_INPUT = 2


class _OneLineErrors(click.Group):
    """Turns usage errors and SpringOptError into ``error: ...`` on one line, exit code 2."""

    def main(self, args=None, prog_name=None, complete_var=None, standalone_mode=True, **extra):
        try:
            with warnings.catch_warnings():
                warnings.showwarning = _one_line_warning
                rv = super().main(args, prog_name, complete_var, standalone_mode=False, **extra)
        except click.exceptions.Abort:
            click.echo("error: interrupted", err=True)
            sys.exit(130)
        except click.ClickException as exc:
            no_args = getattr(click.exceptions, "NoArgsIsHelpError", ())
            if no_args and isinstance(exc, no_args):  # bare `spring-opt`: the help, not an error
                click.echo(exc.ctx.get_help())
                sys.exit(0)
            click.echo(f"error: {exc.format_message()}", err=True)
            sys.exit(exc.exit_code)
        except SpringOptError as exc:
            click.echo(f"error: {exc}", err=True)
            sys.exit(EXIT_BAD_INPUT)
        if isinstance(rv, int) and standalone_mode:  # click returns the exit code of --help etc.
            sys.exit(rv)
        return rv


def _one_line_warning(message, category, filename, lineno, file=None, line=None) -> None:
    """A warning as one line on stderr: ``warning: ...``."""
    click.echo(f"warning: {' '.join(str(message).split())}", err=True)


@click.group(cls=_OneLineErrors)
@click.version_option(package_name="spring_opt")
def cli():
    """Choose between parallel (PEA) and series (SEA) elastic actuation and size the spring."""


def main():
    # figures go to files: matplotlib's file backend, chosen here and not by the library (a notebook
    # that imports spring_opt keeps its own); the variable costs nothing until matplotlib is imported
    os.environ.setdefault("MPLBACKEND", "Agg")
    cli(prog_name="spring-opt")


# --- shared options ----------------------------------------------------------------------------------

def _task_options(f):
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
        return Trajectory.sinusoid(_radians(offset_deg), _radians(amplitude), freq_rad_s), None
    for flag, value in (("--offset", offset_deg), ("--freq", freq_rad_s), ("--amplitude", amplitude_deg)):
        if value is not None:
            raise SpringOptError(f"give either --trajectory or {flag} (the trajectory sets the whole task)")
    from .trajectory_fit import load_trajectory_file

    fit = load_trajectory_file(trajectory_file, period_s, harmonics)
    _check_shape(f"--trajectory {trajectory_file}:", fit.trajectory)
    return fit.trajectory, fit


def _check_shape(where: str, task: Trajectory) -> None:
    """A periodic task's frequency, mean and half range, each in its accepted range."""
    inputs.FREQ.check(f"{where} its frequency", task.freq_rad_s)
    inputs.OFFSET.check(f"{where} its mean", math.degrees(task.mean_rad))
    inputs.AMPLITUDE.check(f"{where} its half range", math.degrees(task.amplitude_rad))


def _need_task(task):
    if task is None:
        raise SpringOptError("give the task: --offset DEG --freq RAD_S [--amplitude DEG], or --trajectory FILE")
    return task


def _task_text(task, fit=None) -> str:
    """One line describing the task, degrees at the edge."""
    if task.is_sinusoid and (fit is None or fit.form == "sinusoid"):
        t = task.to_dict()
        return f"offset {t['offset_deg']:g} deg, amplitude {t['amplitude_deg']:g} deg, {t['freq_rad_s']:g} rad/s"
    text = (f"trajectory{' ' + fit.source if fit else ''}: {task.harmonics} harmonic"
            f"{'s' if task.harmonics > 1 else ''}, mean {math.degrees(task.mean_rad):.4g} deg, "
            f"half range {math.degrees(task.amplitude_rad):.4g} deg, period {task.period_s:.4g} s "
            f"({task.freq_rad_s:.4g} rad/s)")
    if fit is not None and fit.form == "data":
        text += f", fit residual {math.degrees(fit.residual_rms_rad):.2g} deg RMS"
    return text


def _task_json(out: dict, fit) -> dict:
    if fit is not None:
        out["trajectory_fit"] = {k: v for k, v in fit.to_dict().items() if k != "trajectory"}
    return out


def _problem_option(f):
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


def _problem_text(problem) -> str:
    """The problem's name, and its model reading where that is not the default."""
    if problem.sea_reversal == SEA_REVERSALS[0]:
        return problem.name
    return f"{problem.name} (sea_reversal = {problem.sea_reversal})"


def _design_options(f):
    """--topology and the spring values of one design."""
    f = click.option("--ks", "k_s", type=float, help="Series stiffness k_s [N·m/rad].")(f)
    f = click.option("--theta-nl", "theta_nl_deg", type=float,
                     help="No-load angle θ_nl of the parallel spring [deg].")(f)
    f = click.option("--kp", "k_p", type=float, help="Parallel stiffness k_p [N·m/rad].")(f)
    return click.option("--topology", type=click.Choice(TOPOLOGIES), required=True,
                        help="Actuator topology.")(f)


def _limit_options(f):
    """Actuator limits (objectives.Limits); ``_limits`` turns them into one."""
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


def _limits(problem, max_voltage_V=None, within_supply=False, max_current_A=None, max_current_rms_A=None,
            max_motor_speed_rad_s=None, max_spring_torque_Nm=None, max_spring_deflection_deg=None):
    """The Limits the limit flags ask for (degrees in, radians inside)."""
    from .objectives import Limits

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
                  spring_deflection_rad=_radians(max_spring_deflection_deg))


def _check_finite_springs(k_p, k_s, theta_nl_deg) -> None:
    """--kp, --ks, --theta-nl, where given, must be finite and in their accepted ranges."""
    for name, value in (("--kp", k_p), ("--ks", k_s), ("--theta-nl", theta_nl_deg)):
        if value is not None:
            check_number(value, name)
    inputs.check_springs(k_p, k_s, theta_nl_deg)


def _json_option(f):
    return click.option("--json", "as_json", is_flag=True, help="Print one JSON object.")(f)


def _radians(value_deg):
    return None if value_deg is None else math.radians(value_deg)


def _print_json(obj) -> None:
    try:
        text = json.dumps(obj, allow_nan=False)
    except ValueError:  # a NaN or infinity: the accepted ranges (docs/inputs.md) should prevent it
        raise SpringOptError("the result holds a number that is not finite; nothing printed "
                             "(please report the command line)") from None
    click.echo(text)


def _format(value, digits=4) -> str:
    """A value for a text table: "-" for None, a float to ``digits`` significant digits."""
    if value is None:
        return "-"
    if isinstance(value, float):
        return f"{value:.{digits}g}"
    return str(value)


def _print_table(rows: list[tuple[str, object, str]]) -> None:
    """Aligned 'name  value  unit' lines."""
    width = max(len(r[0]) for r in rows)
    values = [_format(r[1]) for r in rows]
    vwidth = max(len(v) for v in values)
    for (name, _, unit), value in zip(rows, values):
        click.echo(f"{name:<{width}}  {value:>{vwidth}}  {unit}".rstrip())


# --- evaluate ----------------------------------------------------------------------------------------

@cli.command("evaluate", short_help="Energy, current and voltage per period of one design.")
@_design_options
@_task_options
@_problem_option
@_json_option
def evaluate_command(topology, k_p, theta_nl_deg, k_s, task, fit, problem, as_json):
    """Energy, power, current and voltage per period of one design on a task (a sinusoid or a periodic
    trajectory)."""
    task = _need_task(task)
    design = Design.from_values(topology, k_p=k_p, theta_nl_rad=_radians(theta_nl_deg), k_s=k_s)
    _check_finite_springs(k_p, k_s, theta_nl_deg)
    with solver_output_to_stderr():
        result = evaluate(design, task, problem)
    if not all(v is None or math.isfinite(v) for v in result.metrics.values()):
        raise SpringOptError("the result holds a number that is not finite; nothing printed "
                             "(please report the command line)")
    if as_json:
        _print_json(_task_json(result.to_dict(), fit))
        return
    click.echo(f"{topology.upper()} on {_problem_text(problem)}: {_task_text(task, fit)}")
    _print_table(_metric_rows(result.metrics))


_METRIC_LABELS = {
    "energy_elec_J": ("electrical energy (net, regen.)", "J"),
    "energy_elec_noregen_J": ("electrical energy (no regen.)", "J"),
    "energy_mech_J": ("mechanical energy", "J"),
    "energy_reversal_J": ("  of the net: link reversals", "J"),
    "peak_mech_power_W": ("peak mechanical power", "W"),
    "current_rms_A": ("current RMS", "A"),
    "current_peak_A": ("current peak", "A"),
    "voltage_peak_V": ("voltage peak", "V"),
    "motor_speed_peak_rad_s": ("motor speed peak", "rad/s"),
    "gearbox_torque_peak_Nm": ("gearbox torque peak", "N·m"),
    "series_spring_torque_peak_Nm": ("series spring torque peak", "N·m"),
    "series_spring_deflection_peak_rad": ("series spring deflection peak", "deg"),
    "parallel_spring_torque_peak_Nm": ("parallel spring torque peak", "N·m"),
    "parallel_spring_deflection_peak_rad": ("parallel spring deflection peak", "deg"),
}


def _metric_rows(metrics: dict) -> list:
    rows = []
    for key, (label, unit) in _METRIC_LABELS.items():
        if key not in metrics:
            continue
        value = metrics[key]
        if unit == "deg" and value is not None:
            value = math.degrees(value)
        rows.append((label, value, unit))
    return rows


# --- natural -----------------------------------------------------------------------------------------

@cli.command("natural", short_help="Resonances and tuning stiffnesses, eqs. (5)-(12).")
@click.option("--kp", "k_p", type=float, help="Parallel stiffness k_p [N·m/rad].")
@click.option("--theta-nl", "theta_nl_deg", type=float,
              help="No-load angle θ_nl [deg], shown beside the eq. (7) angle for the offset.")
@click.option("--ks", "k_s", type=float, help="Series stiffness k_s [N·m/rad].")
@click.option("--offset", "offset_deg", type=float, required=True, help="Operating offset θ_o [deg].")
@click.option("--freq", "freq_rad_s", type=float, default=None,
              help="Also give the stiffnesses that put each resonance at this frequency [rad/s].")
@_problem_option
@_json_option
def natural_command(k_p, theta_nl_deg, k_s, offset_deg, freq_rad_s, problem, as_json):
    """Natural frequencies of the linearised actuator (eqs. 5, 6, 7, 11, 12) and tuning stiffnesses."""
    offset = _radians(offset_deg)
    if not math.isfinite(offset):
        raise SpringOptError("offset must be finite")
    if theta_nl_deg is not None and not math.isfinite(theta_nl_deg):
        raise SpringOptError("theta_nl must be finite")
    if freq_rad_s is not None and not (math.isfinite(freq_rad_s) and freq_rad_s > 0):
        raise SpringOptError(f"frequency must be positive and finite, got {freq_rad_s}")
    inputs.check_task(offset_deg, freq_rad_s)
    _check_finite_springs(k_p, k_s, theta_nl_deg)
    nat = natural_frequencies(problem, offset, k_p=k_p, k_s=k_s)
    out = {"problem": problem.name, "model": problem.model_dict(), "offset_deg": offset_deg, "natural": nat.to_dict()}
    if theta_nl_deg is not None:
        out["theta_nl_deg"] = theta_nl_deg
    if freq_rad_s is not None:
        out["tuning"] = {
            "freq_rad_s": freq_rad_s,
            "k_p_system_resonance": k_p_for_system_resonance(problem, freq_rad_s, offset),
            "k_p_link_resonance": k_p_for_link_resonance(problem, freq_rad_s, offset),
            "k_s_antiresonance": k_s_for_antiresonance(problem, freq_rad_s, offset),
            "k_s_resonance": k_s_for_resonance(problem, freq_rad_s, offset),
        }
    if as_json:
        _print_json(out)
        return
    n = nat.to_dict()
    click.echo(f"Natural dynamics on {_problem_text(problem)} at offset {offset_deg:g} deg")
    rows = [("k_p", k_p, "N·m/rad"), ("k_s", k_s, "N·m/rad"),
            ("theta_nl, eq. (7)", n["theta_nl_eq7_deg"], "deg")]
    if theta_nl_deg is not None:
        rows.append(("theta_nl given", theta_nl_deg, "deg"))
    rows += [("omega_rs,PEA, eq. (5)", n["pea_system_resonance_rad_s"], "rad/s"),
             ("omega_rl,PEA, eq. (6)", n["pea_link_resonance_rad_s"], "rad/s"),
             ("omega_a,SEA, eq. (12)", n["sea_antiresonance_rad_s"], "rad/s"),
             ("omega_r1,SEA (two-inertia)", n["sea_resonance_1_rad_s"], "rad/s"),
             ("omega_r2,SEA (two-inertia)", n["sea_resonance_2_rad_s"], "rad/s"),
             ("omega_r1,SEA (eq. 11 as printed)", n["sea_resonance_1_printed_rad_s"], "rad/s"),
             ("omega_r2,SEA (eq. 11 as printed)", n["sea_resonance_2_printed_rad_s"], "rad/s")]
    if freq_rad_s is not None:
        t = out["tuning"]
        rows += [(f"k_p for omega_rs = {freq_rad_s:g}", t["k_p_system_resonance"], "N·m/rad"),
                 (f"k_p for omega_rl = {freq_rad_s:g}", t["k_p_link_resonance"], "N·m/rad"),
                 (f"k_s for omega_a = {freq_rad_s:g}", t["k_s_antiresonance"], "N·m/rad"),
                 (f"k_s for a resonance at {freq_rad_s:g}", t["k_s_resonance"], "N·m/rad")]
    _print_table([r for r in rows if r[1] is not None or r[0].startswith("k_")])


# --- design ------------------------------------------------------------------------------------------

def _parse_range(text: str | None, name: str):
    """'LO:HI' with LO <= HI -> (lo, hi) floats, or None (ranges.parse_interval)."""
    from .ranges import parse_interval

    return None if text is None else parse_interval(text, name, allow_equal=True)


def _parse_topologies(text: str) -> tuple[str, ...]:
    if text == "all":
        return TOPOLOGIES
    names = tuple(t.strip() for t in text.split(",") if t.strip())
    for name in names:
        if name not in TOPOLOGIES:
            raise SpringOptError(f"unknown topology '{name}' (choose from all, {', '.join(TOPOLOGIES)})")
    if not names:
        raise SpringOptError("no topology given")
    return names


def _design_text(design: Design, gear_ratio: float | None = None) -> str:
    """The design values (and an optimised gear ratio), with units."""
    values = design.to_dict()
    parts = [] if gear_ratio is None else [f"n {gear_ratio:.4g}"]
    if "k_p" in values:
        parts.append(f"k_p {values['k_p']:.4g} N·m/rad")
        theta = values.get("theta_nl_deg")
        parts.append("theta_nl -" if theta is None else f"theta_nl {theta:.4g} deg")
    if "k_s" in values:
        parts.append(f"k_s {values['k_s']:.4g} N·m/rad")
    return ", ".join(parts) or "no spring"


def _design_cells(d) -> tuple[str, str]:
    """(design values, natural frequencies) of one TopologyDesign, for the text table."""
    n = d.natural
    freqs = []
    for label, value in (("w_rs", n.pea_system_resonance_rad_s), ("w_rl", n.pea_link_resonance_rad_s),
                         ("w_a", n.sea_antiresonance_rad_s), ("w_r1", n.sea_resonance_1_rad_s),
                         ("w_r2", n.sea_resonance_2_rad_s)):
        if value is not None:
            freqs.append(f"{label} {value:.3g}")
    return _design_text(d.design, d.gear_ratio), " ".join(freqs)


def _print_columns(rows: list[tuple[str, ...]]) -> None:
    """Text rows as left-aligned columns."""
    widths = [max(len(r[i]) for r in rows) for i in range(len(rows[0]))]
    for r in rows:
        click.echo("  ".join(c.ljust(w) for c, w in zip(r, widths)).rstrip())


def _print_best(study, metric: str, lead: str, per: str, where: str = "") -> None:
    """The winner in one sentence, with its margin over the runner-up."""
    best = study.best
    if best is None:
        click.echo(f"No topology meets the limits{' ' + where if where else ''}.")
        return
    d = study.designs[best]
    others = [o for o in study.designs.values() if o.topology != best and o.feasible]
    runner = min(others, key=lambda o: o.fun) if others else None
    margin = ""
    if runner and d.fun > 0:
        ratio = runner.fun / d.fun
        margin = (f", tied with {runner.topology.upper()} (within 0.5 %)" if ratio < 1.005
                  else f", {runner.topology.upper()} needs {ratio:.2f}x as much")
    click.echo(f"{lead}: {best.upper()} ({_design_text(d.design, d.gear_ratio)}) with {d.fun:.4g} "
               f"{metric.rsplit('_', 1)[1]} {per}{margin}.")


def _design_task_set(tasks_file, problem, topologies, objective, bounds, fixed, limits, as_json) -> None:
    """design --tasks: the shared design per topology, each task's value and penalty."""
    from .taskset import load_task_set
    from .taskset_design import design_task_set

    task_set = load_task_set(tasks_file)
    for name, task in zip(task_set.names, task_set.tasks):
        _check_shape(f"--tasks {tasks_file}: task '{name}':", task)
    with warnings.catch_warnings(), solver_output_to_stderr(), still_running("design"):
        warnings.simplefilter("ignore", SolverWarning)  # a failed solve shows in the status column
        study = design_task_set(task_set, problem, topologies, objective, bounds, fixed, limits)
    if as_json:
        _print_json(study.to_dict())
        return
    metric = OBJECTIVES[objective]
    click.echo(f"One spring per topology for the task set {task_set.name} on {_problem_text(problem)}, minimising the "
               f"weighted {metric}:")
    for name, weight, task in zip(task_set.names, task_set.weights, task_set.tasks):
        click.echo(f"  {name} (weight {weight:.3g}): {_task_text(task)}")
    rows = [("topology", "design", f"weighted {metric}", "% rigid", "per task: value (own optimum, penalty)",
             "status")]
    for d in study.designs.values():
        design_text = _design_text(d.design, d.gear_ratio)
        shares = "; ".join(f"{s.name} {s.value:.4g} ({s.own_value:.4g}, "
                           f"{'-' if s.penalty is None else f'{100 * s.penalty:+.1f} %'})" for s in d.shares)
        percent = "-" if d.ratio_to_rigid is None else f"{100 * d.ratio_to_rigid:.1f}"
        status = d.solver.status + "".join("; " + b for b in d.on_bound)
        if d.violations:
            status += "; INFEASIBLE: " + "; ".join(d.violations)
        rows.append((d.topology, design_text, f"{d.fun:.5g}", percent, shares, status))
    _print_columns(rows)
    _print_best(study, metric, "Best over the set", "per period on average", "on every task")


@cli.command("design", short_help="The optimal spring per topology for a task; the winner.")
@_task_options
@click.option("--topology", "topology_text", default="all", show_default=True,
              help="all, or a comma list of pea, sea, spea, rigid.")
@click.option("--objective", type=click.Choice(list(OBJECTIVES)), default="energy_elec", show_default=True,
              help="What to minimise per period.")
@click.option("--kp", "k_p", type=float, help="Fix k_p [N·m/rad] (θ_nl still optimised).")
@click.option("--ks", "k_s", type=float, help="Fix k_s [N·m/rad].")
@click.option("--theta-nl", "theta_nl_deg", type=float, help="Fix θ_nl [deg] (k_p still optimised).")
@click.option("--kp-range", metavar="LO:HI", help="Bounds of k_p [N·m/rad] (default 0:100).")
@click.option("--ks-range", metavar="LO:HI", help="Bounds of k_s [N·m/rad] (default 0.1:1000).")
@click.option("--theta-nl-range", metavar="LO:HI", help="Bounds of θ_nl [deg] (default -180:180).")
@click.option("--gear-range", metavar="LO:HI",
              help="Optimise the gear ratio n (motor turns per link turn) within LO:HI too "
                   "[default: the problem's n, fixed].")
@click.option("--tasks", "tasks_file", metavar="FILE",
              help="A task set (TOML: tasks with weights, or the built-in knee_tasks): one spring per "
                   "topology for all of them, instead of one task.")
@_limit_options
@_problem_option
@_json_option
@click.option("--plot", "plot_file", metavar="FILE", help="Write the energy landscape (PNG/PDF/SVG).")
def design_command(task, fit, topology_text, objective, k_p, k_s, theta_nl_deg, kp_range, ks_range, theta_nl_range,
           gear_range, tasks_file, problem, as_json, plot_file, **limit_values):
    """Optimal spring per topology for a task (a sinusoid or a periodic trajectory) or a task set, and
    which topology wins."""
    from .design import Bounds, design  # the optimiser loads only when asked for

    if tasks_file is not None and task is not None:
        raise SpringOptError("give either --tasks or one task (--offset/--freq or --trajectory)")
    if tasks_file is None:
        task = _need_task(task)
    topologies = _parse_topologies(topology_text)
    defaults = Bounds()
    gear = _parse_range(gear_range, "--gear-range")
    if gear is not None and gear[0] <= 0:
        raise SpringOptError(f"--gear-range must be positive, got '{gear_range}'")
    bounds = Bounds(k_p=_parse_range(kp_range, "--kp-range") or defaults.k_p,
                    k_s=_parse_range(ks_range, "--ks-range") or defaults.k_s,
                    theta_nl_rad=_theta_nl_range(theta_nl_range) or defaults.theta_nl_rad, gear_ratio=gear)
    inputs.K_P.check_span("--kp-range", bounds.k_p)
    inputs.K_S.check_span("--ks-range", bounds.k_s)
    _check_finite_springs(k_p, k_s, theta_nl_deg)
    limits = _limits(problem, **limit_values)
    fixed = {"k_p": k_p, "k_s": k_s, "theta_nl_rad": _radians(theta_nl_deg)}
    _check_fixed_topologies(topologies, fixed)
    if plot_file is not None:
        if tasks_file is not None:
            raise SpringOptError("--plot draws one task's landscape: not with --tasks")
        _check_plot_path(plot_file)
    if tasks_file is not None:
        _design_task_set(tasks_file, problem, topologies, objective, bounds, fixed, limits, as_json)
        return
    with warnings.catch_warnings(), solver_output_to_stderr(), still_running("design"):
        warnings.simplefilter("ignore", SolverWarning)  # a failed solve shows in the status column
        study = design(task, problem, topologies, objective, bounds, fixed, limits)
    if as_json:
        _print_json(_task_json(_study_json(study), fit))
    else:
        _print_study(study, fit)
    if plot_file is not None:
        from .plots import plot_design_landscape
        _write_plot(plot_file, plot_design_landscape, study)
        if not as_json:
            click.echo(f"Landscape written to {plot_file}")


def _check_fixed_topologies(topologies, fixed: dict) -> None:
    """Every topology designed takes each fixed value given, as ``evaluate`` asks of a design."""

    for key, flag in (("k_p", "--kp"), ("theta_nl_rad", "--theta-nl"), ("k_s", "--ks")):
        if fixed.get(key) is None:
            continue
        cannot = [t for t in topologies if key not in TOPOLOGY[t].design_keys]
        if cannot:
            takers = ",".join(t for t in TOPOLOGIES if key in TOPOLOGY[t].design_keys)
            raise SpringOptError(f"{flag}: topology {cannot[0]} takes no {flag[2:].replace('-', '_')} "
                                 f"(choose --topology among {takers})")


def _theta_nl_range(text: str | None):
    """--theta-nl-range LO:HI [deg] -> (lo, hi) [rad], each in the accepted θ_nl range, or None."""
    interval = _parse_range(text, "--theta-nl-range")
    if interval is None:
        return None
    inputs.THETA_NL.check_span("--theta-nl-range", interval)
    return math.radians(interval[0]), math.radians(interval[1])


def _check_plot_path(path: str) -> None:
    """--plot: a .png, .pdf or .svg file that can be written, checked before any computing."""
    from .outputs import check_file

    check_file("--plot", path, (".png", ".pdf", ".svg"))


def _write_plot(plot_file, draw, *args, **kwargs) -> None:
    """``draw(*args, plot_file, **kwargs)`` after the results are printed; a failure is one line."""
    from .outputs import writing

    with writing("--plot", plot_file):
        draw(*args, plot_file, **kwargs)


def _study_json(study) -> dict:
    out = study.to_dict()
    out["rules"] = [r for r in out["rules"] if r["topology"] in study.designs]
    for d in out["designs"] + out["rules"]:
        d["solver"] = {k: d["solver"][k] for k in ("status", "iterations", "wall_s", "starts",
                                                    "polished", "message")}
    return out


def _print_study(study, fit=None) -> None:
    metric = OBJECTIVES[study.objective]
    click.echo(f"Optimal designs on {_problem_text(study.problem)}: {_task_text(study.task, fit)}; minimising {metric}")
    rows = [("topology", "design", metric, "% rigid", "natural freq. [rad/s]", "status")]
    rules = [r for r in study.rules.values() if r.topology in study.designs]  # only the topologies asked for
    for d in list(study.designs.values()) + rules:
        name = d.topology if d.solver.status != "rule" else f"{d.topology} (paper rule)"
        design_text, freq_text = _design_cells(d)
        percent = "-" if d.ratio_to_rigid is None else f"{100 * d.ratio_to_rigid:.1f}"
        status = d.solver.status
        if d.on_bound:
            status += "; " + "; ".join(d.on_bound)
        if d.violations:
            status += "; INFEASIBLE: " + "; ".join(d.violations)
        rows.append((name, design_text, f"{d.fun:.5g}", percent, freq_text, status))
    _print_columns(rows)
    _print_best(study, metric, "Best", "per period")


# --- map and threshold ---------------------------------------------------------

_RANGE_HELP = ("START:STOP:STEP (STOP included when it lies on the step) or one number")


@cli.command("map", short_help="Which topology wins where over a grid of tasks.")
@click.option("--offset", "offset_text", required=True, metavar="RANGE",
              help=f"Offsets θ_o [deg]: {_RANGE_HELP}.")
@click.option("--freq", "freq_text", required=True, metavar="RANGE",
              help=f"Frequencies ω [rad/s, not Hz]: {_RANGE_HELP}.")
@click.option("--amplitude", "amplitude_text", default=None, metavar="RANGE",
              help=f"Amplitudes θ_a [deg]: {_RANGE_HELP}  [default: 15, or the --trajectory's own half "
                   f"range].")
@click.option("--trajectory", "trajectory_file", metavar="FILE",
              help="Map this periodic trajectory's shape instead of the sinusoid: each cell moves its mean "
                   "to the offset, scales its half range to the amplitude and plays it at the frequency "
                   "(CSV, task TOML or built-in name; docs/trajectories.md).")
@click.option("--period", "period_s", type=float, help="Period of the --trajectory data [s]  [default: detected].")
@click.option("--harmonics", type=int, help="Fourier harmonics fitted to the --trajectory data.")
@click.option("--topology", "topology_text", default="pea,sea,rigid", show_default=True,
              help="all, or a comma list of pea, sea, spea, rigid.")
@click.option("--objective", type=click.Choice(list(OBJECTIVES)), default="energy_elec", show_default=True,
              help="What each design minimises per period.")
@_problem_option
@click.option("--out", "out_dir", required=True, metavar="DIR",
              help="Folder for map.csv, map.json, map.png and map.pdf (created if missing).")
@click.option("--workers", type=click.IntRange(min=1), default=None,
              help="Local worker processes [default: the number of cores]; with --scheduler, the "
                   "cells in flight [default: the cluster's threads].")
@click.option("--resume", is_flag=True, help="Continue the map in DIR: only its missing cells are computed.")
@click.option("--scheduler", metavar="ADDRESS",
              help="Send the cells to this Dask distributed scheduler (pip install 'spring_opt[dask]').")
@click.option("--quiet", is_flag=True, help="No progress bar (there is none either when stderr is not a terminal).")
@click.option("--yes", is_flag=True, help=f"Run a map of more than {inputs.MAP_CELLS} cells.")
@_limit_options
def map_command(offset_text, freq_text, amplitude_text, trajectory_file, period_s, harmonics, topology_text,
                objective, problem, out_dir, workers, resume, scheduler, quiet, yes, **limit_values):
    """Topology-selection map: the optimal design of each topology on every cell of offsets ×
    amplitudes × frequencies, and which topology wins where.

    Rows are appended to DIR/map.csv as cells finish, so an interrupted map loses only the cells in
    flight; --resume continues it with the same values as an uninterrupted run. With limits, a design
    that breaks one is marked infeasible (hatched in map.png) and cannot win its cell.
    """
    import signal

    from .map_store import MAP_CSV, read_map
    from .maps import request_stop, topology_map
    from .outputs import check_folder
    from .ranges import parse_range

    shape = None
    if trajectory_file is not None:
        from .trajectory_fit import load_trajectory_file

        shape = load_trajectory_file(trajectory_file, period_s, harmonics).trajectory
    elif period_s is not None or harmonics is not None:
        raise SpringOptError("--period and --harmonics apply to --trajectory data")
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
    if scheduler is not None:
        from .executors import scheduler_address
        scheduler_address(scheduler)
    topologies = _parse_topologies(topology_text)
    limits = _limits(problem, **limit_values)
    check_folder("--out", out_dir)
    specs = {"offset_deg": offset_text, "amplitude_deg": amplitude_text, "freq_rad_s": freq_text}

    def terminate(signum, frame):  # a kill or Ctrl-C: stop at once, so map.json says where the map stands
        request_stop()  # in case a solver swallows the KeyboardInterrupt (IPOPT turns it into a status)
        raise KeyboardInterrupt

    previous = {sig: signal.signal(sig, terminate) for sig in (signal.SIGTERM, signal.SIGINT)}
    try:
        with solver_output_to_stderr():
            tmap = topology_map(offsets, freqs, amplitudes, topologies, objective, problem, out_dir=out_dir,
                                workers=workers, resume=resume, scheduler=scheduler,
                                progress=False if quiet else None, specs=specs, limits=limits,
                                task_shape=shape)
    except KeyboardInterrupt:
        click.echo(f"error: interrupted; {_kept_cells(out_dir, MAP_CSV, read_map)}", err=True)
        sys.exit(130)
    finally:
        for sig, handler in previous.items():
            signal.signal(sig, handler)
    _print_map_summary(tmap, out_dir)


def _kept_cells(out_dir, csv_name, read_map) -> str:
    """Where an interrupted map's finished cells are, as the files say (not as hoped)."""
    from pathlib import Path

    try:
        done = read_map(out_dir)
    except SpringOptError:
        done = None
    if done is None or done.cells_done == 0 or not (Path(out_dir) / csv_name).exists():
        return "no cell had finished, nothing was kept"
    return (f"{done.cells_done} of {done.done.size} cells kept in {Path(out_dir) / csv_name}: "
            f"continue with --resume")


def _print_map_summary(tmap, out_dir) -> None:
    cells = tmap.done.size
    click.echo(f"Map of {cells} cells on {_problem_text(tmap.problem)} ({len(tmap.offsets_deg)} offsets × "
               f"{len(tmap.amplitudes_deg)} amplitudes × {len(tmap.freqs_rad_s)} frequencies), minimising "
               f"{tmap.metric}; {tmap.wall_s:.1f} s wall in all.")
    wins = [(t.upper(), int((tmap.best == t).sum())) for t in tmap.topologies]
    wins.append(("no topology within the limits", int((tmap.best == "none").sum())))
    click.echo("Best: " + ", ".join(f"{t} in {n} cells" for t, n in wins if n) + ".")
    for t in tmap.topologies:
        status = tmap.status[t]
        failed = int(sum(1 for s in status.ravel() if s not in ("fixed",) and not s.startswith("optimal")
                         and "(infeasible:" not in s))
        infeasible = int((~tmap.feasible(t) & tmap.done).sum())
        if failed:
            click.echo(f"{t.upper()}: the solver did not report optimal in {failed} cells (see {t}_status).")
        if infeasible:
            click.echo(f"{t.upper()}: breaks a limit in {infeasible} cells (see {t}_status).")
    click.echo(f"Written to {out_dir}: map.csv, map.json, map.png, map.pdf")


@cli.command("threshold", short_help="The offset above which a PEA beats an SEA.")
@click.option("--freq", "freq_rad_s", type=float, required=True, help="Frequency ω [rad/s] (not Hz).")
@click.option("--amplitude", "amplitude_deg", type=float, default=15.0, show_default=True,
              help="Amplitude θ_a [deg].")
@click.option("--offset-range", "offset_range", default="0:90", show_default=True, metavar="LO:HI",
              help="Offsets θ_o searched [deg].")
@click.option("--objective", type=click.Choice(list(OBJECTIVES)), default="energy_elec", show_default=True,
              help="What is compared (and what the optimal designs minimise).")
@_problem_option
@_json_option
def threshold_command(freq_rad_s, amplitude_deg, offset_range, objective, problem, as_json):
    """The offset above which a PEA uses less energy than an SEA: both optimal, and both tuned by the
    paper's rules (PEA at system resonance with the eq. (7) angle, SEA at antiresonance), beside the
    paper's 36°."""
    from .ranges import parse_interval
    from .threshold import pea_sea_threshold

    lo, hi = parse_interval(offset_range, "--offset-range")
    inputs.check_task(None, freq_rad_s, amplitude_deg)
    inputs.OFFSET.check_span("--offset-range", (lo, hi))
    with warnings.catch_warnings(), solver_output_to_stderr(), still_running("threshold"):
        warnings.simplefilter("ignore", SolverWarning)  # a failed solve shows in the scan
        study = pea_sea_threshold(freq_rad_s, amplitude_deg, (lo, hi), problem, objective)
    if as_json:
        _print_json(study.to_dict())
        return
    click.echo(f"PEA against SEA on {_problem_text(problem)}: {freq_rad_s:g} rad/s, amplitude {amplitude_deg:g} deg, "
               f"offsets {lo:g}-{hi:g} deg, comparing {OBJECTIVES[objective]}")
    rows = [("optimal designs", study.optimal), ("paper's tuning rules", study.rules)]
    for label, result in rows:
        text = (f"PEA uses less above {result.threshold_deg:.2f} deg" if result.verdict == "crossing"
                else result.message.split(": ", 1)[1])
        click.echo(f"  {label:<22} {text}")
    click.echo(f"  {'the paper':<22} PEA uses less above {study.paper_deg:g} deg")


# --- sensitivity ----------------------------------------------------------

@cli.command("sensitivity", short_help="A design's energy as frequency and offset drift.")
@click.option("--topology", type=click.Choice(TOPOLOGIES), required=True, help="Actuator topology.")
@click.option("--kp", "k_p", type=float, help="Parallel stiffness k_p [N·m/rad].")
@click.option("--theta-nl", "theta_nl_deg", type=float, help="No-load angle θ_nl of the parallel spring [deg].")
@click.option("--ks", "k_s", type=float, help="Series stiffness k_s [N·m/rad].")
@click.option("--optimal", is_flag=True,
              help="Use the topology's optimal design for the task (as `design` finds it) instead of given values.")
@_task_options
@click.option("--freq-drift", "freq_drift_text", default="-30:30:5", show_default=True, metavar="RANGE",
              help=f"Frequency drifts [% of ω]: {_RANGE_HELP}.")
@click.option("--offset-drift", "offset_drift_text", default="-15:15:2.5", show_default=True, metavar="RANGE",
              help=f"Offset drifts [deg]: {_RANGE_HELP}.")
@click.option("--reoptimise", is_flag=True,
              help="Also re-optimise the springs at every drifted task of the two cuts (the cost of not re-tuning).")
@click.option("--objective", type=click.Choice(list(OBJECTIVES)), default="energy_elec", show_default=True,
              help="What is compared (and what --optimal and --reoptimise minimise).")
@_problem_option
@_json_option
@click.option("--plot", "plot_file", metavar="FILE", help="Write the map and the two cuts (PNG/PDF/SVG).")
def sensitivity_command(topology, k_p, theta_nl_deg, k_s, optimal, task, fit, freq_drift_text, offset_drift_text,
                reoptimise, objective, problem, as_json, plot_file):
    """Off-design sensitivity: a fixed design's energy when the task's frequency and offset drift
    around the design point, as a table (the two cuts), a map and the +10 % band."""
    from .ranges import parse_range
    from .sensitivity import off_design

    task = _need_task(task)
    given = any(v is not None for v in (k_p, theta_nl_deg, k_s))
    if optimal and given:
        raise SpringOptError("give either --optimal or the design values (--kp, --theta-nl, --ks)")
    if plot_file is not None:
        _check_plot_path(plot_file)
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
    offset_drifts = np.radians(offset_drifts)
    with warnings.catch_warnings(), solver_output_to_stderr(), still_running("sensitivity"):
        warnings.simplefilter("ignore", SolverWarning)  # a failed re-optimisation shows in its values
        if optimal:
            from .design import design as optimal_design

            design = optimal_design(task, problem, (topology,), objective).designs[topology].design
        else:
            _check_finite_springs(k_p, k_s, theta_nl_deg)
            design = Design.from_values(topology, k_p=k_p, theta_nl_rad=_radians(theta_nl_deg), k_s=k_s)
        result = off_design(design, task, problem, freq_drifts, offset_drifts, objective, reoptimise)
    if as_json:
        _print_json(_task_json(result.to_dict(), fit))
    else:
        click.echo(f"{topology.upper()} ({_design_text(design)}) on {_problem_text(problem)}: "
                   f"{_task_text(task, fit)}; {result.metric} {result.design_value:.4g} at the design point")
        click.echo(result.format_table())
    if plot_file is not None:
        from .plots import plot_off_design
        _write_plot(plot_file, plot_off_design, result)
        if not as_json:
            click.echo(f"Plot written to {plot_file}")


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


# --- simulate --------------------------------------------------------------

_SIMULATE_ROWS = ("energy_elec_J", "energy_elec_noregen_J", "energy_mech_J", "peak_mech_power_W",
                  "current_rms_A", "current_peak_A", "voltage_peak_V", "motor_speed_peak_rad_s")


@cli.command("simulate", short_help="Closed loop under the paper's controllers, eqs. (16)-(18).")
@_design_options
@_task_options
@_problem_option
@click.option("--gains-bandwidth", "bandwidth_rad_s", type=float,
              help="Error-dynamics pole ω_c [rad/s]: every pole at −ω_c  [default: 8 × --freq].")
@click.option("--periods", type=int, default=10, show_default=True,
              help="Periods averaged after the start-up periods.")
@click.option("--startup-periods", type=int, default=5, show_default=True,
              help="Start-up periods dropped (the task fades in over the first 2).")
@click.option("--sampling-hz", "sampling_hz", type=float,
              help="Run the controller at this rate with a zero-order hold (the paper: 2000) "
                   "[default: continuous, ideal sensors].")
@click.option("--encoder-cpt", "encoder_cpt", type=int,
              help="Encoder counts per turn on the link and the motor shaft (needs --sampling-hz).")
@click.option("--velocity-filter-ms", "velocity_filter_ms", type=float, default=0.0, show_default=True,
              help="Time constant of a first-order low-pass after the backward-difference speeds [ms].")
@click.option("--no-feedforward", is_flag=True, help="Drop the model terms of eq. (16)/(17) (feedback only).")
@click.option("--bandwidth-sweep", is_flag=True,
              help="Run at every bandwidth of 2-16 × --freq instead of one, and print energy and tracking "
                   "against it beside inverse dynamics (--plot draws them).")
@_json_option
@click.option("--plot", "plot_file", metavar="FILE",
              help="Write tracking, current, voltage and power over the last periods (PNG/PDF/SVG).")
def simulate_command(topology, k_p, theta_nl_deg, k_s, task, fit, problem,
             bandwidth_rad_s, periods, startup_periods, sampling_hz, encoder_cpt, velocity_filter_ms,
             no_feedforward, bandwidth_sweep, as_json, plot_file):
    """Closed loop: the design under the paper's controller (eqs. 16-18), from rest to periodic steady
    state; energy per period measured as the experiment does, beside inverse dynamics."""
    from .closed_loop import Sensors, simulate

    task = _need_task(task)
    _check_finite_springs(k_p, k_s, theta_nl_deg)
    design = Design.from_values(topology, k_p=k_p, theta_nl_rad=_radians(theta_nl_deg), k_s=k_s)
    if not velocity_filter_ms >= 0:  # said in ms, the unit of the flag
        raise SpringOptError(f"--velocity-filter-ms must be finite and not negative, got {velocity_filter_ms:g} ms")
    sensors = Sensors(sampling_hz=sampling_hz, encoder_cpt=encoder_cpt,
                      velocity_filter_s=_simulate_number("--velocity-filter-ms", velocity_filter_ms) / 1e3)
    _check_simulation_length(task, periods, startup_periods, sampling_hz)
    inputs.GAINS_BANDWIDTH.check("--gains-bandwidth", bandwidth_rad_s)
    if plot_file is not None:
        _check_plot_path(plot_file)
    if bandwidth_sweep:
        if bandwidth_rad_s is not None:
            raise SpringOptError("--bandwidth-sweep sets the bandwidth itself: leave out --gains-bandwidth")
        from .closed_loop import bandwidth_sweep as run_sweep

        with solver_output_to_stderr(), still_running("simulate"):
            sweep = run_sweep(design, task, problem, periods=periods, startup_periods=startup_periods,
                              sensors=sensors, feedforward=not no_feedforward)
        if as_json:
            _print_json(_task_json(sweep.to_dict() | {"sensors": sensors.to_dict(),
                                                      "periods": {"startup": startup_periods, "averaged": periods},
                                                      "feedforward": not no_feedforward}, fit))
        else:
            _print_sweep(sweep, sensors, periods, startup_periods, not no_feedforward, fit)
        if plot_file is not None:
            from .plots import plot_bandwidth_sweep
            _write_plot(plot_file, plot_bandwidth_sweep, sweep)
            if not as_json:
                click.echo(f"Plot written to {plot_file}")
        return
    with solver_output_to_stderr(), still_running("simulate"):
        sim = simulate(design, task, problem, bandwidth_rad_s=bandwidth_rad_s, periods=periods,
                             startup_periods=startup_periods, sensors=sensors, feedforward=not no_feedforward)
    if as_json:
        _print_json(_task_json(sim.to_dict(), fit))
    else:
        _print_simulation(sim, fit)
    if plot_file is not None:
        from .model import time_series
        from .plots import plot_simulation
        _write_plot(plot_file, plot_simulation, sim, inverse=time_series(design, task, problem))
        if not as_json:
            click.echo(f"Plot written to {plot_file}")


def _check_simulation_length(task, periods: int, startup_periods: int, sampling_hz) -> None:
    """Refuse simulations that would run for minutes or outrun the integrator (inputs.SIMULATED_FREQ,
    SIMULATED_PERIODS, SIMULATED_STEPS)."""
    inputs.SIMULATED_FREQ.check("--freq", task.freq_rad_s)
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


def _simulate_number(name: str, value: float) -> float:
    if not math.isfinite(value):
        raise SpringOptError(f"{name} must be finite, got {value}")
    return value


def _print_simulation(sim, fit=None) -> None:
    from .closed_loop import LOWER_BOUND_TOLERANCE

    s = sim.sensors
    feedback = ("ideal continuous feedback" if s.ideal else
                f"sampled at {s.sampling_hz:g} Hz" + (f", {s.encoder_cpt} counts per turn" if s.encoder_cpt else "")
                + (f", speed filter {1e3 * s.velocity_filter_s:g} ms" if s.velocity_filter_s else ""))
    click.echo(f"{sim.design.topology.upper()} on {_problem_text(sim.problem)} under eq. "
               f"{'(17)' if len(sim.gains) == 4 else '(16)'}{'' if sim.feedforward else ' without its model terms'}: "
               f"{_task_text(sim.task, fit)}; "
               f"bandwidth {sim.bandwidth_rad_s:g} rad/s, {feedback}")
    click.echo(f"{sim.periods} periods averaged after {sim.startup_periods} start-up periods; "
               f"period-to-period energy change {100 * sim.energy_change:.2g} %; {sim.wall_s:.2f} s")
    # A series spring: the inverse model in both readings of the link reversals (docs/model.md).
    readings = SEA_REVERSALS if TOPOLOGY[sim.design.topology].series_spring else (sim.problem.sea_reversal,)
    inverses = [sim.inverse_readings[r] for r in readings]
    header = [f"inverse, {r}" for r in readings] if len(readings) > 1 else ["inverse dyn."]
    rows = [("quantity", "closed loop", *header, "unit"),
            ("tracking error RMS", _format(math.degrees(sim.tracking_rms_rad)), *["0"] * len(inverses), "deg"),
            ("tracking error peak", _format(math.degrees(sim.tracking_peak_rad)), *["0"] * len(inverses), "deg")]
    for key in _SIMULATE_ROWS:
        label, unit = _METRIC_LABELS[key]
        rows.append((label, _format(sim.metrics[key]), *[_format(e.metrics[key]) for e in inverses], unit))
        if key == "energy_elec_J" and len(readings) > 1:
            rows.append(("  of the net: link reversals", "-",
                         *[_format(e.metrics["energy_reversal_J"]) for e in inverses], "J"))
    widths = [max(len(r[i]) for r in rows) for i in range(len(rows[0]))]
    for r in rows:
        cells = [f"{r[0]:<{widths[0]}}"] + [f"{c:>{w}}" for c, w in zip(r[1:-1], widths[1:-1])] + [r[-1]]
        click.echo("  ".join(cells).rstrip())
    if len(readings) == 1:
        click.echo(f"Electrical energy {100 * sim.energy_relative_to_inverse:+.2f} % against inverse dynamics.")
    else:
        below = sim.energy_relative_to("quasi_static")
        click.echo(f"Electrical energy {100 * below:+.2f} % against the quasi_static inverse (the lower bound "
                   f"for exact tracking), {100 * sim.energy_relative_to('paper'):+.2f} % against paper.")
        if below < -LOWER_BOUND_TOLERANCE:
            click.echo(f"Below that bound by more than {100 * LOWER_BOUND_TOLERANCE:g} %: the loop does not "
                       f"track exactly through the link's reversals (tracking error RMS "
                       f"{math.degrees(sim.tracking_rms_rad):.2g} deg; docs/simulate.md).")


def _print_sweep(sweep, sensors, periods, startup_periods, feedforward, fit=None) -> None:

    feedback = "ideal continuous feedback" if sensors.ideal else f"sampled at {sensors.sampling_hz:g} Hz"
    click.echo(f"{sweep.design.topology.upper()} on {_problem_text(sweep.problem)} under eq. "
               f"{'(17)' if TOPOLOGY[sweep.design.topology].series_spring else '(16)'}"
               f"{'' if feedforward else ' without its model terms'}: {_task_text(sweep.task, fit)}; {feedback}; "
               f"{periods} periods averaged after {startup_periods} start-up periods")
    series = TOPOLOGY[sweep.design.topology].series_spring
    readings = list(sweep.inverse_J) if series else [sweep.problem.sea_reversal]
    if series:
        click.echo("Inverse dynamics: " + ", ".join(f"{r} {_format(sweep.inverse_J[r])} J" for r in readings)
                   + "; quasi_static is the lower bound for exact tracking (docs/simulate.md).")
    else:
        click.echo(f"Inverse dynamics: {_format(sweep.inverse_J[readings[0]])} J.")
    vs = [f"vs {r}" for r in readings] if series else ["vs inverse"]
    rows = [("ω_c/ω", "ω_c [rad/s]", "tracking RMS [deg]", "tracking peak [deg]", "amplitude [deg]",
             "closed loop [J]", *vs, f"{'quasi_static' if series else 'inverse'} at amplitude [J]",
             "motor speed peak [rad/s]", "voltage peak [V]")]
    for row in sweep.rows():
        rows.append((f"{row['ratio']:g}", f"{row['bandwidth_rad_s']:g}", _format(row["tracking_rms_deg"], 3),
                     _format(row["tracking_peak_deg"], 3), _format(row["amplitude_deg"]),
                     _format(row["energy_elec_J"]),
                     *[f"{100 * row[f'relative_to_{r}']:+.1f} %" for r in readings],
                     _format(row["moved_inverse_J"]), _format(row["motor_speed_peak_rad_s"]),
                     _format(row["voltage_peak_V"])))
    widths = [max(len(r[i]) for r in rows) for i in range(len(rows[0]))]
    for r in rows:
        click.echo("  ".join(f"{c:>{w}}" for c, w in zip(r, widths)))
    click.echo("amplitude: half the peak-to-peak of the link angle the loop moved; at amplitude: the "
               "inverse energy of the task scaled to that range (a sinusoid: that mean and amplitude).")


# --- select ------------------------------------------------------------------------------------------

@cli.command("select", short_help="Motor, gearhead and spring from a catalogue, ranked.")
@_task_options
@click.option("--catalogue", default="maxon2019", show_default=True, metavar="NAME|DIR",
              help="A built-in catalogue, or a folder with motors.csv, gears.csv and combos.txt "
                   "(docs/select.md).")
@click.option("--topology", "topology_text", default="pea,sea,rigid", show_default=True,
              help="A comma list of pea, sea, rigid.")
@click.option("--objective", type=click.Choice(list(OBJECTIVES)), default="energy_elec", show_default=True,
              help="What each design minimises per period, and what the ranking sorts by.")
@click.option("--supply", "supply_V", type=float, help="Supply voltage [V]  [default: the problem's].")
@click.option("--max-winding-temp", "max_winding_temp_C", type=float, default=125.0, show_default=True,
              help="Highest steady winding temperature [°C].")
@click.option("--ambient", "ambient_C", type=float, default=25.0, show_default=True,
              help="Ambient temperature [°C].")
@click.option("--max-mass", "max_mass_kg", type=float, help="Only pairs of at most this mass [kg].")
@click.option("--max-price", "max_price", type=float, help="Only pairs of at most this list price [USD].")
@click.option("--family", metavar="TEXT", help="Only motors whose description contains TEXT (e.g. 'RE 40').")
@click.option("--top", type=click.IntRange(min=1), default=10, show_default=True, help="Entries ranked.")
@click.option("--show-infeasible", is_flag=True, help="Also list the designed pairs that break a rating.")
@click.option("--csv", "csv_file", metavar="FILE", help="Write the ranking as CSV.")
@click.option("--plot", "plot_file", metavar="FILE", help="Write the energy-against-mass plot (PNG/PDF/SVG).")
@click.option("--workers", type=click.IntRange(min=1), default=None,
              help="Local worker processes for the screening [default: the number of cores].")
@click.option("--scheduler", metavar="ADDRESS", help="Screen on this Dask distributed scheduler instead.")
@_problem_option
@_json_option
def select_command(task, fit, catalogue, topology_text, objective, supply_V, max_winding_temp_C, ambient_C,
                   max_mass_kg, max_price, family, top, show_infeasible, csv_file, plot_file, workers,
                   scheduler, problem, as_json):
    """Choose the motor and gearhead too: rank a catalogue's motor–gearhead pairs, each with its optimal
    spring per topology, rated for supply voltage, speed, winding temperature and torques."""
    from .executors import default_workers
    from .maps import Progress
    from .selection import select

    task = _need_task(task)
    for flag, value in (("--supply", supply_V), ("--max-mass", max_mass_kg), ("--max-price", max_price)):
        if value is not None:
            check_number(value, flag, "positive")
    for flag, value in (("--max-winding-temp", max_winding_temp_C), ("--ambient", ambient_C)):
        if not math.isfinite(value) or not -273.15 < value < 1000:
            raise SpringOptError(f"{flag} must be a temperature in °C above absolute zero, got {value:g}")
    if ambient_C >= max_winding_temp_C:
        raise SpringOptError(f"--ambient {ambient_C:g} must lie below --max-winding-temp {max_winding_temp_C:g}")
    if plot_file is not None:
        _check_plot_path(plot_file)
    if csv_file is not None:
        _check_csv_path(csv_file)
    if scheduler is not None:
        from .executors import scheduler_address
        scheduler_address(scheduler)
    bar = Progress(0, sys.stderr.isatty(), unit="steps")  # pairs screened × topologies, then designs

    def progress(done, total):
        bar.total = total
        bar.update(done)

    with warnings.catch_warnings(), solver_output_to_stderr():  # a failed solve shows in the results
        warnings.simplefilter("ignore", SolverWarning)
        selection = select(task, catalogue, _parse_topologies(topology_text), objective, supply_V=supply_V,
                           top=top, max_mass_kg=max_mass_kg, max_price=max_price, family=family, load=problem,
                           max_winding_temp_C=max_winding_temp_C, ambient_C=ambient_C,
                           show_infeasible=show_infeasible, workers=workers or default_workers(),
                           scheduler=scheduler, progress=progress)
    bar.close()
    if as_json:
        _print_json(_task_json(selection.to_dict(), fit))
    else:
        _print_selection(selection, fit)
    if csv_file is not None:  # after the results: a failed write costs the file only
        _write_selection_csv(selection, csv_file)
        if not as_json:
            click.echo(f"Ranking written to {csv_file}")
    if plot_file is not None:
        from .plots import plot_selection

        _write_plot(plot_file, plot_selection, selection)
        if not as_json:
            click.echo(f"Plot written to {plot_file}")


#: Columns of the selection table and CSV: header -> value of a ranked entry (and the Selection).
def _selection_rows(selection) -> list[dict]:
    rows = []
    for rank, entry in enumerate(selection.ranked, start=1):
        relative = selection.relative_to_rigid(entry)
        rows.append({
            "rank": rank, "motor": entry.motor.part, "motor_description": entry.motor.description,
            "gearhead": entry.gear.part, "gearhead_description": entry.gear.description,
            "ratio": entry.gear.ratio, "topology": entry.topology, "spring": _design_text(entry.result.design),
            OBJECTIVES[selection.objective]: entry.result.fun,
            "percent_of_best_rigid": None if relative is None else 100 * relative,
            "winding_temp_C": entry.ratings["winding_temp_C"], "mass_kg": entry.mass_kg,
            "price_usd": entry.price_usd, "feasible": entry.feasible, "violations": "; ".join(entry.violations),
        })
    return rows


def _write_selection_csv(selection, path: str) -> None:
    import csv

    from .outputs import writing

    rows = _selection_rows(selection)
    columns = list(rows[0]) if rows else ["rank"]
    with writing("--csv", path), open(path, "w", newline="", encoding="utf-8") as f:
        writer = csv.DictWriter(f, fieldnames=columns)
        writer.writeheader()
        for row in rows:
            writer.writerow({k: "" if v is None else v for k, v in row.items()})


def _check_csv_path(path: str) -> None:
    """--csv: a .csv file that can be written, checked before any computing."""
    from .outputs import check_file

    check_file("--csv", path, (".csv",))


def _print_selection(selection, fit) -> None:
    c = selection.counts
    metric = OBJECTIVES[selection.objective]
    click.echo(f"Motor + gearhead pairs of {selection.catalogue} on {_problem_text(selection.problem)}: "
               f"{_task_text(selection.task, fit)}; minimising {metric}")
    header = ("#", "motor", "gearhead", "n", "topology", "spring", metric, "% rigid", "winding °C", "kg", "USD")
    lines = [header]
    for row in _selection_rows(selection):
        lines.append((str(row["rank"]), f"{row['motor']} {row['motor_description'][:28]}",
                      f"{row['gearhead']} {row['gearhead_description'][:24]}", _format(row["ratio"]),
                      row["topology"].upper() + ("" if row["feasible"] else " (breaks: " + row["violations"] + ")"),
                      row["spring"], _format(row[metric]), _format(row["percent_of_best_rigid"], 3),
                      _format(row["winding_temp_C"], 3), _format(row["mass_kg"], 3), _format(row["price_usd"], 5)))
    widths = [max(len(line[i]) for line in lines) for i in range(len(header))]
    for line in lines:
        click.echo("  ".join(cell.ljust(w) for cell, w in zip(line, widths)).rstrip())
    if not selection.ranked:
        click.echo("No pair meets every rating (--show-infeasible lists the ones designed).")
    if selection.best_rigid is not None:
        b = selection.best_rigid
        click.echo(f"Best rigid pair: {b.motor.part} + {b.gear.part} (n = {b.gear.ratio:.4g}), {b.result.fun:.4g} J.")
    click.echo(f"{c['pairs_filtered']} of {c['pairs_total']} pairs considered; {c['pairs_evaluated']} screened "
               f"(pair × topology), {c['pairs_pruned']} pruned by the lower bound, {c['pairs_prefiltered']} over "
               f"their speed rating, {c['pairs_designed']} designed in full; {selection.wall_s:.1f} s.")


# --- reproduce: a thin shell over spring_opt.paper -------------------------------------------------------

@cli.command("reproduce", short_help="The paper's Figs. 2-7 and numbers, as a report.")
@click.option("--out", "out_dir", default="reports", show_default=True, metavar="DIR",
              help="Folder for reproduction.md, reproduction.json and the figures, relative to the current "
                   "directory (created if missing): run from a checkout's root to regenerate its reports/.")
@click.option("--quick", is_flag=True, help="Coarser grids: the same report in a fraction of the time.")
@_problem_option
def reproduce_command(out_dir, quick, problem):
    """Reproduce the paper's sections III and IV: Figs. 2, 3, 4, 6/7, the topology map, and a table of
    every number the paper reports beside this model's, with a verdict each (progress on stderr).
    Everything with an SEA is computed in both readings of the link reversals, whatever
    --sea-reversal says: the table in paper, quasi_static beside it (docs/model.md)."""
    from .outputs import check_folder, writing
    from .paper import run

    check_folder("--out", out_dir)
    with warnings.catch_warnings(), solver_output_to_stderr(), writing("--out", out_dir):
        warnings.simplefilter("ignore", SolverWarning)  # a failed solve shows in the results
        rep = run(out_dir, problem, quick=quick,
                  progress=lambda message: click.echo(message, err=True))
    counts = {}
    for row in rep.rows:
        counts[row.verdict] = counts.get(row.verdict, 0) + 1
    click.echo(f"{len(rep.rows)} numbers of the paper: " + ", ".join(f"{n} {v}" for v, n in sorted(counts.items()))
               + f". Report: {out_dir}/reproduction.md ({rep.timings['wall']:.0f} s).")
