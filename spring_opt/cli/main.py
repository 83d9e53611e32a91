"""The ``spring-opt`` command: a thin click layer over the Python API.

This file owns the click group, its one-line errors and warnings, and one ``*_command`` per command,
each parsing its options (cli_options.py), calling the library and handing the result to its
renderer (cli_text.py). Degrees at this edge, SI inside. Every bad input ends as one line on stderr
and a non-zero exit.
"""

from __future__ import annotations

import atexit
import os
import sys
import threading
import warnings
from typing import NoReturn

import click

from ..errors import SolverWarning, SpringOptError
from ..model.natural import (
    k_p_for_link_resonance,
    k_p_for_system_resonance,
    k_s_for_antiresonance,
    k_s_for_resonance,
    natural_frequencies,
)
from ..model.period import evaluate
from ..model.topology import TOPOLOGY_SPECS, Design
from . import inputs, interrupts
from .options import (
    RANGE_HELP,
    check_csv_path,
    check_finite_springs,
    check_fixed_topologies,
    check_plot_path,
    check_select_numbers,
    check_shape,
    check_simulation_length,
    design_bounds,
    design_options,
    json_option,
    limit_options,
    map_axes,
    map_shape,
    natural_offset,
    need_task,
    objective_option,
    parse_limits,
    parse_topologies,
    problem_option,
    radians,
    sensitivity_drifts,
    simulation_sensors,
    task_options,
    thermal_options,
    tolerance_options,
)
from .streams import solver_output_to_stderr, still_running
from .text import (
    kept_cells,
    print_bandwidth_sweep,
    print_evaluation,
    print_map_summary,
    print_natural,
    print_reproduction,
    print_selection,
    print_sensitivity,
    print_simulation,
    print_study,
    print_task_set_study,
    print_threshold,
    write_plot,
    write_selection_csv,
)

EXIT_BAD_INPUT = 2


class _Interrupted(Exception):
    """A command ended by Ctrl-C or SIGTERM (cli/interrupts.py); not a KeyboardInterrupt, which click
    would answer with a blank line of its own."""


class _OneLineErrors(click.Group):
    """Turns usage errors and SpringOptError into ``error: ...`` on one line, exit code 2; Ctrl-C and
    SIGTERM into ``error: interrupted``, exit 130 and 143."""

    def main(self, args=None, prog_name=None, complete_var=None, standalone_mode=True, **extra):
        if sys.stdout is None:  # started with stdout closed (`>&-`): every result would be lost unseen
            click.echo("error: standard output is closed: the results would be lost; redirect it to a file "
                       "(or to /dev/null)", err=True)
            sys.exit(EXIT_BAD_INPUT)
        previous = interrupts.install()
        try:
            with warnings.catch_warnings():
                warnings.showwarning = _one_line_warning
                rv = super().main(args, prog_name, complete_var, standalone_mode=False, **extra)
        except (_Interrupted, click.exceptions.Abort):
            click.echo("error: interrupted", err=True)
            sys.exit(interrupts.exit_code())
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
        finally:
            interrupts.restore(previous)
        if isinstance(rv, int) and standalone_mode:  # click returns the exit code of --help etc.
            sys.exit(rv)
        return rv

    def invoke(self, ctx):
        """The command; interrupted (a signal, or a KeyboardInterrupt) however it then ended: with the
        KeyboardInterrupt, with the error or the result a solver made of it."""
        try:
            rv = super().invoke(ctx)
        except KeyboardInterrupt:
            raise _Interrupted from None
        except Exception:
            if interrupts.received() is None:
                raise
            raise _Interrupted from None
        if interrupts.received() is not None:
            raise _Interrupted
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
    try:
        cli(prog_name="spring-opt")
    except SystemExit as exc:
        _leave(exc.code)
    _leave(0)


def _leave(code) -> NoReturn:
    """Exit with ``code`` (as SystemExit takes it) without the interpreter's teardown, which frees every
    CasADi graph the command built one node at a time: 0.15-0.2 s of a cold knee_tasks design's 3 s
    (2026-12-21). What of the teardown matters is done first: the atexit handlers (a background
    compile stopped and its folder removed, child processes joined, temporary folders removed) and
    the standard streams flushed. Where another thread still runs, or a stream cannot be flushed (a
    closed pipe), the ordinary exit, which handles those as it always has."""
    status = 0 if code is None else code if isinstance(code, int) else 1
    if threading.active_count() > 1:
        sys.exit(code)
    atexit._run_exitfuncs()
    try:
        if not isinstance(code, int | None):
            print(code, file=sys.stderr)  # what SystemExit does with a message
        for stream in (sys.stdout, sys.stderr):
            if stream is not None:
                stream.flush()
    except (OSError, ValueError):
        sys.exit(code)
    os._exit(status)


# --- evaluate and natural ------------------------------------------------------------------------------

@cli.command("evaluate", short_help="Energy, current and voltage per period of one design.")
@design_options
@task_options
@problem_option
@json_option
def evaluate_command(topology, k_p, theta_nl_deg, k_s, task, fit, problem, as_json):
    """Energy, power, current and voltage per period of one design on a task (a sinusoid or a periodic
    trajectory)."""
    task = need_task(task)
    design = Design.from_values(topology, k_p=k_p, theta_nl_rad=radians(theta_nl_deg), k_s=k_s)
    check_finite_springs(k_p, k_s, theta_nl_deg)
    with solver_output_to_stderr():
        result = evaluate(design, task, problem=problem)
    print_evaluation(result, topology, problem, task, fit, as_json)


@cli.command("natural", short_help="Resonances and tuning stiffnesses, eqs. (5)-(12).")
@click.option("--kp", "k_p", type=float, help="Parallel stiffness k_p [N·m/rad].")
@click.option("--theta-nl", "theta_nl_deg", type=float,
              help="No-load angle θ_nl [deg], shown beside the eq. (7) angle for the offset.")
@click.option("--ks", "k_s", type=float, help="Series stiffness k_s [N·m/rad].")
@click.option("--offset", "offset_deg", type=float, required=True, help="Operating offset θ_o [deg].")
@click.option("--freq", "freq_rad_s", type=float, default=None,
              help="Also give the stiffnesses that put each resonance at this frequency [rad/s].")
@problem_option
@json_option
def natural_command(k_p, theta_nl_deg, k_s, offset_deg, freq_rad_s, problem, as_json):
    """Natural frequencies of the linearised actuator (eqs. 5, 6, 7, 11, 12) and tuning stiffnesses."""
    offset = natural_offset(offset_deg, theta_nl_deg, freq_rad_s)
    check_finite_springs(k_p, k_s, theta_nl_deg)
    nat = natural_frequencies(offset, problem=problem, k_p=k_p, k_s=k_s)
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
    print_natural(out, problem, k_p, k_s, theta_nl_deg, freq_rad_s, as_json)


# --- design --------------------------------------------------------------------------------------------

@cli.command("design", short_help="The optimal spring per topology for a task; the winner.")
@task_options
@click.option("--topology", "topology_text", default="all", show_default=True,
              help="all, or a comma list of pea, sea, spea, rigid.")
@objective_option("What to minimise per period.")
@click.option("--kp", "k_p", type=float, help="Fix k_p [N·m/rad] (θ_nl still optimised).")
@click.option("--ks", "k_s", type=float, help="Fix k_s [N·m/rad].")
@click.option("--theta-nl", "theta_nl_deg", type=float, help="Fix θ_nl [deg] (k_p still optimised).")
@click.option("--kp-range", metavar="LO:HI", help="Bounds of k_p [N·m/rad] (default 0:100, or more for a fast "
                                                  "task: docs/inputs.md).")
@click.option("--ks-range", metavar="LO:HI", help="Bounds of k_s [N·m/rad] (default 0.1:1000, or more for a fast "
                                                  "task).")
@click.option("--theta-nl-range", metavar="LO:HI", help="Bounds of θ_nl [deg] (default -180:180).")
@click.option("--gear-range", metavar="LO:HI",
              help="Optimise the gear ratio n (motor turns per link turn) within LO:HI too "
                   "[default: the problem's n, fixed].")
@click.option("--tasks", "tasks_file", metavar="FILE",
              help="A task set (TOML: tasks with weights, or the built-in knee_tasks): one spring per "
                   "topology for all of them, instead of one task.")
@limit_options
@tolerance_options
@click.option("--thermal", is_flag=True,
              help="Also each design at its steady winding temperature (the problem's [motor] thermal resistances).")
@click.option("--ambient", "ambient_C", type=float, default=None,
              help="Ambient temperature for --thermal [°C]  [default: 25].")
@problem_option
@json_option
@click.option("--plot", "plot_file", metavar="FILE", help="Write the energy landscape (PNG/PDF/SVG).")
def design_command(task, fit, topology_text, objective, k_p, k_s, theta_nl_deg, kp_range, ks_range, theta_nl_range,
           gear_range, tasks_file, thermal, ambient_C, problem, as_json, plot_file, tolerance, **limit_values):
    """Optimal spring per topology for a task (a sinusoid or a periodic trajectory) or a task set, and
    which topology wins."""
    from ..optimise.design import design  # the optimiser loads only when asked for

    if tasks_file is not None and task is not None:
        raise SpringOptError("give either --tasks or one task (--offset/--freq or --trajectory)")
    if tasks_file is None:
        task = need_task(task)
    topologies = parse_topologies(topology_text)
    bounds = design_bounds(kp_range, ks_range, theta_nl_range, gear_range, problem, task)
    check_finite_springs(k_p, k_s, theta_nl_deg)
    limits = parse_limits(problem, **limit_values)
    fixed = {"k_p": k_p, "k_s": k_s, "theta_nl_rad": radians(theta_nl_deg)}
    check_fixed_topologies(topologies, fixed)
    if plot_file is not None:
        if tasks_file is not None:
            raise SpringOptError("--plot draws one task's landscape: not with --tasks")
        check_plot_path(plot_file)
    if tasks_file is not None and tolerance is not None:
        raise SpringOptError("--spring-tolerance and --preload-tolerance design one task: not with --tasks")
    thermal_kwargs = thermal_options(thermal, ambient_C, tasks_file, problem)
    if tasks_file is not None:
        ranges = (kp_range, ks_range, theta_nl_range, gear_range)
        _design_task_set(tasks_file, problem, topologies, objective, ranges, fixed, limits, as_json)
        return
    with warnings.catch_warnings(), solver_output_to_stderr(), still_running("design"):
        warnings.simplefilter("ignore", SolverWarning)  # a failed solve shows in the status column
        study = design(task, problem=problem, topologies=topologies, objective=objective, bounds=bounds, fixed=fixed,
                       limits=limits, tolerance=tolerance, **thermal_kwargs)
    print_study(study, fit, as_json)
    if plot_file is not None:
        from ..plots import plot_design_landscape
        write_plot(plot_file, plot_design_landscape, study, as_json=as_json, what="Landscape")


def _design_task_set(tasks_file, problem, topologies, objective, ranges, fixed, limits, as_json) -> None:
    """design --tasks: the shared design per topology, each task's value and penalty (``ranges``: the
    texts of --kp-range, --ks-range, --theta-nl-range, --gear-range)."""
    from ..optimise.taskset_design import design_task_set
    from ..tasks.taskset import load_task_set

    task_set = load_task_set(tasks_file)
    bounds = design_bounds(*ranges, problem, task_set)
    for name, task in zip(task_set.names, task_set.tasks, strict=True):
        check_shape(f"--tasks {tasks_file}: task '{name}':", task)
    with warnings.catch_warnings(), solver_output_to_stderr(), still_running("design"):
        warnings.simplefilter("ignore", SolverWarning)  # a failed solve shows in the status column
        study = design_task_set(task_set, problem=problem, topologies=topologies, objective=objective, bounds=bounds,
                                fixed=fixed, limits=limits)
    print_task_set_study(study, task_set, problem, objective, as_json)


# --- map and threshold ---------------------------------------------------------------------------------

@cli.command("map", short_help="Which topology wins where over a grid of tasks.")
@click.option("--offset", "offset_text", required=True, metavar="RANGE",
              help=f"Offsets θ_o [deg]: {RANGE_HELP}.")
@click.option("--freq", "freq_text", required=True, metavar="RANGE",
              help=f"Frequencies ω [rad/s, not Hz]: {RANGE_HELP}.")
@click.option("--amplitude", "amplitude_text", default=None, metavar="RANGE",
              help=f"Amplitudes θ_a [deg]: {RANGE_HELP}  [default: 15, or the --trajectory's own half "
                   f"range].")
@click.option("--trajectory", "trajectory_file", metavar="FILE",
              help="Map this periodic trajectory's shape instead of the sinusoid: each cell moves its mean "
                   "to the offset, scales its half range to the amplitude and plays it at the frequency "
                   "(CSV, task TOML or built-in name; docs/trajectories.md).")
@click.option("--period", "period_s", type=float, help="Period of the --trajectory data [s]  [default: detected].")
@click.option("--harmonics", type=int, help="Fourier harmonics fitted to the --trajectory data.")
@click.option("--topology", "topology_text", default="pea,sea,rigid", show_default=True,
              help="all, or a comma list of pea, sea, spea, rigid.")
@objective_option("What each design minimises per period.")
@problem_option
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
@click.option("--theta-nl-range", metavar="LO:HI", help="Bounds of θ_nl [deg] (default -180:180).")
@limit_options
@tolerance_options
def map_command(offset_text, freq_text, amplitude_text, trajectory_file, period_s, harmonics, topology_text,
                objective, problem, out_dir, workers, resume, scheduler, quiet, yes, tolerance, theta_nl_range,
                **limit_values):
    """Topology-selection map: the optimal design of each topology on every cell of offsets ×
    amplitudes × frequencies, and which topology wins where.

    Rows are appended to DIR/map.csv as cells finish, so an interrupted map loses only the cells in
    flight; --resume continues it with the same values as an uninterrupted run. With limits, a design
    that breaks one is marked infeasible (hatched in map.png) and cannot win its cell.
    """

    from .outputs import check_folder

    shape = map_shape(trajectory_file, period_s, harmonics)
    offsets, freqs, amplitudes, specs = map_axes(offset_text, freq_text, amplitude_text, shape, yes)
    if scheduler is not None:
        from ..executors import quiet_dask_logs, scheduler_address
        scheduler_address(scheduler)
        quiet_dask_logs()
    topologies = parse_topologies(topology_text)
    limits = parse_limits(problem, **limit_values)
    bounds = design_bounds(None, None, theta_nl_range, None, problem, float(max(freqs)))  # one box: every cell's
    check_folder("--out", out_dir)
    tmap = _run_map(offsets, freqs, amplitudes_rad=amplitudes, topologies=topologies, objective=objective, bounds=bounds,
                    problem=problem, out_dir=out_dir, workers=workers, resume=resume, scheduler=scheduler,
                    progress=False if quiet else None, specs=specs, limits=limits, task_shape=shape,
                    tolerance=tolerance)
    print_map_summary(tmap, out_dir)


def _run_map(*args, out_dir, **kwargs):
    """maps.topology_map(*args, out_dir=out_dir, **kwargs); a kill or Ctrl-C stops it at once and
    says which cells were kept, exit code 130."""
    import signal

    from ..maps.map_store import MAP_CSV, read_map
    from ..maps.topology_map import request_stop, topology_map

    def terminate(signum, frame):  # a kill or Ctrl-C: stop at once, so map.json says where the map stands
        request_stop()  # in case a solver swallows the KeyboardInterrupt (IPOPT turns it into a status)
        interrupts.handle(signum, frame)  # recorded, and KeyboardInterrupt raised

    previous = {sig: signal.signal(sig, terminate) for sig in (signal.SIGTERM, signal.SIGINT)}
    try:
        with solver_output_to_stderr():
            return topology_map(*args, out_dir=out_dir, **kwargs)
    except KeyboardInterrupt:
        click.echo(f"error: interrupted; {kept_cells(out_dir, MAP_CSV, read_map)}", err=True)
        sys.exit(interrupts.exit_code())
    finally:
        for sig, handler in previous.items():
            signal.signal(sig, handler)


@cli.command("threshold", short_help="The offset above which a PEA beats an SEA.")
@click.option("--freq", "freq_rad_s", type=float, required=True, help="Frequency ω [rad/s] (not Hz).")
@click.option("--amplitude", "amplitude_deg", type=float, default=15.0, show_default=True,
              help="Amplitude θ_a [deg].")
@click.option("--offset-range", "offset_range", default="0:90", show_default=True, metavar="LO:HI",
              help="Offsets θ_o searched [deg].")
@objective_option("What is compared (and what the optimal designs minimise).")
@problem_option
@json_option
@click.option("--kp-range", metavar="LO:HI", help="Bounds of k_p [N·m/rad] (default 0:100, or more for a fast "
                                                  "task: docs/inputs.md).")
@click.option("--ks-range", metavar="LO:HI", help="Bounds of k_s [N·m/rad] (default 0.1:1000, or more for a fast "
                                                  "task).")
@click.option("--theta-nl-range", metavar="LO:HI", help="Bounds of θ_nl [deg] (default -180:180).")
def threshold_command(freq_rad_s, amplitude_deg, offset_range, objective, problem, as_json, kp_range, ks_range,
                      theta_nl_range):
    """The offset above which a PEA uses less energy than an SEA: both optimal, and both tuned by the
    paper's rules (PEA at system resonance with the eq. (7) angle, SEA at antiresonance), beside the
    paper's 36°."""
    from ..maps.threshold import pea_sea_threshold
    from .ranges import parse_interval

    lo, hi = parse_interval(offset_range, "--offset-range")
    inputs.check_task(None, freq_rad_s, amplitude_deg)
    inputs.OFFSET.check_span("--offset-range", (lo, hi))
    bounds = design_bounds(kp_range, ks_range, theta_nl_range, None, problem, freq_rad_s)
    with warnings.catch_warnings(), solver_output_to_stderr(), still_running("threshold"):
        warnings.simplefilter("ignore", SolverWarning)  # a failed solve shows in the scan
        study = pea_sea_threshold(freq_rad_s, amplitude_rad=radians(amplitude_deg),
                                  offset_range_rad=(radians(lo), radians(hi)), problem=problem, objective=objective,
                                  bounds=bounds)
    print_threshold(study, problem, freq_rad_s, amplitude_deg, (lo, hi), objective, as_json)


# --- sensitivity ---------------------------------------------------------------------------------------

@cli.command("sensitivity", short_help="A design's energy as frequency and offset drift.")
@click.option("--topology", type=click.Choice(tuple(TOPOLOGY_SPECS)), required=True, help="Actuator topology.")
@click.option("--kp", "k_p", type=float, help="Parallel stiffness k_p [N·m/rad].")
@click.option("--theta-nl", "theta_nl_deg", type=float, help="No-load angle θ_nl of the parallel spring [deg].")
@click.option("--ks", "k_s", type=float, help="Series stiffness k_s [N·m/rad].")
@click.option("--optimal", is_flag=True,
              help="Use the topology's optimal design for the task (as `design` finds it) instead of given values.")
@task_options
@click.option("--freq-drift", "freq_drift_text", default="-30:30:5", show_default=True, metavar="RANGE",
              help=f"Frequency drifts [% of ω]: {RANGE_HELP}.")
@click.option("--offset-drift", "offset_drift_text", default="-15:15:2.5", show_default=True, metavar="RANGE",
              help=f"Offset drifts [deg]: {RANGE_HELP}.")
@click.option("--reoptimise", is_flag=True,
              help="Also re-optimise the springs at every drifted task of the two cuts (the cost of not re-tuning).")
@objective_option("What is compared (and what --optimal and --reoptimise minimise).")
@problem_option
@json_option
@click.option("--plot", "plot_file", metavar="FILE", help="Write the map and the two cuts (PNG/PDF/SVG).")
def sensitivity_command(topology, k_p, theta_nl_deg, k_s, optimal, task, fit, freq_drift_text, offset_drift_text,
                reoptimise, objective, problem, as_json, plot_file):
    """Off-design sensitivity: a fixed design's energy when the task's frequency and offset drift
    around the design point, as a table (the two cuts), a map and the +10 % band."""
    from ..optimise.sensitivity import off_design

    task = need_task(task)
    given = any(v is not None for v in (k_p, theta_nl_deg, k_s))
    if optimal and given:
        raise SpringOptError("give either --optimal or the design values (--kp, --theta-nl, --ks)")
    if plot_file is not None:
        check_plot_path(plot_file)
    freq_drifts, offset_drifts = sensitivity_drifts(task, freq_drift_text, offset_drift_text, reoptimise)
    with warnings.catch_warnings(), solver_output_to_stderr(), still_running("sensitivity"):
        warnings.simplefilter("ignore", SolverWarning)  # a failed re-optimisation shows in its values
        if optimal:
            from ..optimise.design import design as optimal_design

            design = optimal_design(task, problem=problem, topologies=(topology,), objective=objective).designs[topology].design
        else:
            check_finite_springs(k_p, k_s, theta_nl_deg)
            design = Design.from_values(topology, k_p=k_p, theta_nl_rad=radians(theta_nl_deg), k_s=k_s)
        result = off_design(design, task, problem=problem, freq_drift_rel=freq_drifts, offset_drift_rad=offset_drifts,
                            objective=objective, reoptimise=reoptimise)
    print_sensitivity(result, topology, design, problem, task, fit, as_json)
    if plot_file is not None:
        from ..plots import plot_off_design
        write_plot(plot_file, plot_off_design, result, as_json=as_json)


# --- simulate ------------------------------------------------------------------------------------------

@cli.command("simulate", short_help="Closed loop under the paper's controllers, eqs. (16)-(18).")
@design_options
@task_options
@problem_option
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
@json_option
@click.option("--plot", "plot_file", metavar="FILE",
              help="Write tracking, current, voltage and power over the last periods (PNG/PDF/SVG).")
def simulate_command(topology, k_p, theta_nl_deg, k_s, task, fit, problem,
             bandwidth_rad_s, periods, startup_periods, sampling_hz, encoder_cpt, velocity_filter_ms,
             no_feedforward, bandwidth_sweep, as_json, plot_file):
    """Closed loop: the design under the paper's controller (eqs. 16-18), from rest to periodic steady
    state; energy per period measured as the experiment does, beside inverse dynamics."""
    from ..closed_loop.simulate import simulate

    task = need_task(task)
    check_finite_springs(k_p, k_s, theta_nl_deg)
    design = Design.from_values(topology, k_p=k_p, theta_nl_rad=radians(theta_nl_deg), k_s=k_s)
    sensors = simulation_sensors(sampling_hz, encoder_cpt, velocity_filter_ms)
    check_simulation_length(task, periods, startup_periods, sampling_hz)
    inputs.GAINS_BANDWIDTH.check("--gains-bandwidth", bandwidth_rad_s)
    if plot_file is not None:
        check_plot_path(plot_file)
    if bandwidth_sweep:
        if bandwidth_rad_s is not None:
            raise SpringOptError("--bandwidth-sweep sets the bandwidth itself: leave out --gains-bandwidth")
        _simulate_bandwidths(design, task, fit, problem, periods, startup_periods, sensors, not no_feedforward,
                             as_json, plot_file)
        return
    with solver_output_to_stderr(), still_running("simulate"):
        sim = simulate(design, task, problem=problem, bandwidth_rad_s=bandwidth_rad_s, periods=periods,
                       startup_periods=startup_periods, sensors=sensors, feedforward=not no_feedforward)
    print_simulation(sim, fit, as_json)
    if plot_file is not None:
        from ..model.period import time_series
        from ..plots import plot_simulation
        write_plot(plot_file, plot_simulation, sim, inverse=time_series(design, task, problem=problem), as_json=as_json)


def _simulate_bandwidths(design, task, fit, problem, periods, startup_periods, sensors, feedforward, as_json,
                         plot_file) -> None:
    """simulate --bandwidth-sweep: the closed loop at every bandwidth of 2-16 × ω."""
    from ..closed_loop.bandwidth import bandwidth_sweep

    with solver_output_to_stderr(), still_running("simulate"):
        sweep = bandwidth_sweep(design, task, problem=problem, periods=periods, startup_periods=startup_periods,
                                sensors=sensors, feedforward=feedforward)
    print_bandwidth_sweep(sweep, sensors, periods, startup_periods, feedforward, fit, as_json)
    if plot_file is not None:
        from ..plots import plot_bandwidth_sweep
        write_plot(plot_file, plot_bandwidth_sweep, sweep, as_json=as_json)


# --- select --------------------------------------------------------------------------------------------

@cli.command("select", short_help="Motor, gearhead and spring from a catalogue, ranked.")
@task_options
@click.option("--catalogue", default="maxon2019", show_default=True, metavar="NAME|DIR",
              help="A built-in catalogue, or a folder with motors.csv, gears.csv and combos.txt "
                   "(docs/select.md).")
@click.option("--topology", "topology_text", default="pea,sea,rigid", show_default=True,
              help="A comma list of pea, sea, rigid.")
@objective_option("What each design minimises per period, and what the ranking sorts by.")
@click.option("--supply", "supply_V", type=float, help="Supply voltage [V]  [default: the problem's].")
@click.option("--max-winding-temp", "max_winding_temp_C", type=float, default=125.0, show_default=True,
              help="Highest steady winding temperature [°C].")
@click.option("--ambient", "ambient_C", type=float, default=25.0, show_default=True,
              help="Ambient temperature [°C].")
@click.option("--max-mass", "max_mass_kg", type=float, help="Only pairs of at most this mass [kg].")
@click.option("--max-price", "max_price", type=float, help="Only pairs of at most this list price [USD].")
@click.option("--family", metavar="TEXT", help="Only motors whose description contains TEXT (e.g. 'RE 40').")
@click.option("--include-integrated-electronics", is_flag=True,
              help="Also the motors with integrated electronics (left out: their catalogue speed is the "
                   "electronics' limit and they run their own speed controller; docs/select.md).")
@click.option("--theta-nl-range", metavar="LO:HI", help="Bounds of θ_nl [deg] (default -180:180).")
@click.option("--top", type=click.IntRange(min=1), default=10, show_default=True, help="Entries ranked.")
@click.option("--show-infeasible", is_flag=True, help="Also list the designed pairs that break a rating.")
@click.option("--csv", "csv_file", metavar="FILE", help="Write the ranking as CSV.")
@click.option("--plot", "plot_file", metavar="FILE", help="Write the energy-against-mass plot (PNG/PDF/SVG).")
@click.option("--workers", type=click.IntRange(min=1), default=None,
              help="Local worker processes for the screening [default: the number of cores].")
@click.option("--scheduler", metavar="ADDRESS", help="Screen on this Dask distributed scheduler instead.")
@tolerance_options
@problem_option
@json_option
def select_command(task, fit, catalogue, topology_text, objective, supply_V, max_winding_temp_C, ambient_C,
                   max_mass_kg, max_price, family, include_integrated_electronics, theta_nl_range, top,
                   show_infeasible, csv_file, plot_file, workers, scheduler, problem, as_json, tolerance):
    """Choose the motor and gearhead too: rank a catalogue's motor–gearhead pairs, each with its optimal
    spring per topology, rated for supply voltage, speed, winding temperature and torques."""
    from ..executors import default_workers
    from ..maps.topology_map import Progress
    from ..selection.select import select

    task = need_task(task)
    check_select_numbers(supply_V, max_mass_kg, max_price, max_winding_temp_C, ambient_C)
    bounds = design_bounds(None, None, theta_nl_range, None)
    if plot_file is not None:
        check_plot_path(plot_file)
    if csv_file is not None:
        check_csv_path(csv_file)
    if scheduler is not None:
        from ..executors import quiet_dask_logs, scheduler_address
        scheduler_address(scheduler)
        quiet_dask_logs()
    bar = Progress(0, sys.stderr.isatty(), unit="steps")  # pairs screened × topologies, then designs

    def progress(done, total):
        bar.total = total
        bar.update(done)

    with warnings.catch_warnings(), solver_output_to_stderr():  # a failed solve shows in the results
        warnings.simplefilter("ignore", SolverWarning)
        selection = select(task, problem=problem, catalogue=catalogue, topologies=parse_topologies(topology_text),
                           objective=objective, supply_V=supply_V, top=top, max_mass_kg=max_mass_kg, max_price=max_price,
                           family=family, include_integrated_electronics=include_integrated_electronics,
                           bounds=bounds, max_winding_temp_C=max_winding_temp_C, ambient_C=ambient_C,
                           show_infeasible=show_infeasible, workers=workers or default_workers(),
                           scheduler=scheduler, progress=progress, tolerance=tolerance)
    bar.close()
    print_selection(selection, fit, as_json)
    if csv_file is not None:  # after the results: a failed write costs the file only
        write_selection_csv(selection, csv_file, as_json)
    if plot_file is not None:
        from ..plots import plot_selection

        write_plot(plot_file, plot_selection, selection, as_json=as_json)


# --- reproduce: a thin shell over spring_opt.paper -------------------------------------------------------

@cli.command("reproduce", short_help="The paper's Figs. 2-7 and numbers, as a report.")
@click.option("--out", "out_dir", default="reports", show_default=True, metavar="DIR",
              help="Folder for reproduction.md, reproduction.json and the figures, relative to the current "
                   "directory (created if missing): run from a checkout's root to regenerate its reports/.")
@click.option("--quick", is_flag=True, help="Coarser grids: the same report in a fraction of the time.")
@problem_option
def reproduce_command(out_dir, quick, problem):
    """Reproduce the paper's sections III and IV: Figs. 2, 3, 4, 6/7, the topology map, and a table of
    every number the paper reports beside this model's, with a verdict each (progress on stderr).
    Everything with an SEA is computed in both readings of the link reversals, whatever
    --sea-reversal says: the table in paper, quasi_static beside it (docs/model.md)."""
    from ..paper import run
    from .outputs import check_folder, writing

    check_folder("--out", out_dir)
    with warnings.catch_warnings(), solver_output_to_stderr(), writing("--out", out_dir):
        warnings.simplefilter("ignore", SolverWarning)  # a failed solve shows in the results
        rep = run(out_dir, problem, quick=quick,
                  progress=lambda message: click.echo(message, err=True))
    print_reproduction(rep, out_dir)


from .robot import robot_group  # noqa: E402  (the robot commands: a group of their own, cli/robot.py)

cli.add_command(robot_group)
