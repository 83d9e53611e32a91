"""``spring-opt robot evaluate`` and ``spring-opt robot design``: multi-joint robots (issue 20).

ROBOT is a URDF path or a built-in robot's name (pendulum, leg, arm3); ``--problem`` gives the drives'
problem TOML (optional for a built-in). Degrees at this edge, SI inside; every bad input is one line.
"""

from __future__ import annotations

import math
import tomllib
import warnings
from pathlib import Path

import click

from ..errors import SolverWarning, SpringOptError, check_number
from ..model.topology import TOPOLOGY_SPECS, Design
from ..optimise.objectives import OBJECTIVES
from .options import check_plot_path, json_option, limit_options, parse_limits
from .streams import solver_output_to_stderr, still_running
from .text import _design_text, _print_columns, print_json, write_plot

#: Keys of a joint's table in a --springs file, by topology (degrees at the edge).
_SPRING_KEYS = ("topology", "k_p", "theta_nl_deg", "k_s")
_BIARTICULAR_KEYS = ("k_b", "x0_m", "joints", "r_m", "unilateral")


@click.group("robot", short_help="Springs for every joint of a robot from a URDF.")
def robot_group():
    """Multi-joint robots (a fixed-base chain of revolute joints from a URDF): per-joint rigid, PEA,
    SEA or SPEA, biarticular springs, and a separate or shared supply bus."""


def _robot_arguments(f):
    f = click.option("--bus", type=click.Choice(("separate", "shared")), default="separate", show_default=True,
                     help="separate: each motor's regeneration stays its own; shared: the motors' powers are "
                          "summed before the no-regeneration clip.")(f)
    f = click.option("--trajectory", "trajectory_file", required=True, metavar="FILE",
                     help="Joint trajectory: CSV time_s,<joint>_deg,... (whole periods) or TOML Fourier "
                          "coefficients per joint.")(f)
    f = click.option("--problem", "problem_file", default=None, metavar="FILE",
                     help="The drives' problem TOML (optional for a built-in robot).")(f)
    return click.argument("robot_name", metavar="ROBOT")(f)


def _load(robot_name: str, problem_file, trajectory_file):
    """The robot and its task, each refused in one line."""
    from ..robot.task import load_joint_trajectory
    from ..robot.urdf import load_robot

    robot = load_robot(robot_name, problem_file)
    task = load_joint_trajectory(trajectory_file, robot=robot)
    return robot, task


def _title(robot, task, bus: str) -> str:
    return (f"{robot.name} ({', '.join(robot.joints)}), {2 * math.pi / task.freq_rad_s:.4g} s period, "
            f"bus {bus}, sea_reversal {robot.sea_reversal}")


# --- evaluate ---------------------------------------------------------------------------------------------

@robot_group.command("evaluate", short_help="Energy and peaks per period of fixed springs on every joint.")
@_robot_arguments
@click.option("--springs", "springs_file", required=True, metavar="FILE",
              help="TOML: [joint.<name>] topology = ..., k_p [N·m/rad], theta_nl_deg, k_s [N·m/rad] "
                   "(a joint not named is rigid); [biarticular.<name>] k_b [N/m], x0_m [m].")
@json_option
def evaluate_command(robot_name, problem_file, trajectory_file, bus, springs_file, as_json):
    """Exact per-period metrics of fixed springs: per joint and in total."""
    from ..robot.evaluate import evaluate_robot

    robot, task = _load(robot_name, problem_file, trajectory_file)
    designs, biarticular = read_springs(springs_file, robot)
    with solver_output_to_stderr():
        result = evaluate_robot(robot, task, designs, biarticular=biarticular, bus=bus)
    if as_json:
        print_json({**result.to_dict(), "bus": bus, "sea_reversal": robot.sea_reversal})
        return
    click.echo(_title(robot, task, bus))
    rows = [("joint", "topology", "design", "energy_elec_J", "energy_elec_noregen_J", "current_peak_A",
             "voltage_peak_V")]
    for joint in robot.joints:
        m = result.joints[joint].metrics
        rows.append((joint, designs[joint].topology, _design_text(designs[joint]), f"{m['energy_elec_J']:.5g}",
                     f"{m['energy_elec_noregen_J']:.5g}", f"{m['current_peak_A']:.4g}", f"{m['voltage_peak_V']:.4g}"))
    total = result.metrics
    rows.append(("total", "", _springs_text(biarticular), f"{total['energy_elec_J']:.5g}",
                 f"{total['energy_elec_noregen_J']:.5g}", "", ""))
    _print_columns(rows)


def read_springs(path, robot) -> tuple[dict, list]:
    """{joint: Design} and the Biarticular springs of a --springs TOML file, refused in one line
    naming the file, the table and the key."""
    from ..robot.springs import Biarticular

    where = f"--springs {path}"
    try:
        data = tomllib.loads(Path(path).read_text(encoding="utf-8"))
    except FileNotFoundError:
        raise SpringOptError(f"{where}: no such file") from None
    except (OSError, UnicodeDecodeError) as exc:
        raise SpringOptError(f"{where}: cannot read it ({getattr(exc, 'strerror', None) or exc})") from None
    except tomllib.TOMLDecodeError as exc:
        raise SpringOptError(f"{where}: not valid TOML ({exc})") from None
    unknown = set(data) - {"joint", "biarticular"}
    if unknown:
        raise SpringOptError(f"{where}: unknown table '{sorted(unknown)[0]}' (use [joint.<name>] and "
                             f"[biarticular.<name>])")
    joints = data.get("joint", {})
    designs = {j: Design("rigid") for j in robot.joints}
    for joint, table in joints.items():
        label = f"{where}: [joint.{joint}]"
        if joint not in robot.joints:
            raise SpringOptError(f"{label}: {joint} is not an actuated joint of {robot.name} "
                                 f"({', '.join(robot.joints)})")
        if not isinstance(table, dict):
            raise SpringOptError(f"{label}: must be a table")
        bad = set(table) - set(_SPRING_KEYS)
        if bad:
            raise SpringOptError(f"{label}: unknown key '{sorted(bad)[0]}' (keys: {', '.join(_SPRING_KEYS)})")
        topology = table.get("topology")
        if topology not in TOPOLOGY_SPECS:
            raise SpringOptError(f"{label}: topology must be one of {', '.join(TOPOLOGY_SPECS)}, got {topology!r}")
        values = {}
        for key in ("k_p", "theta_nl_deg", "k_s"):
            if key in table:
                values[key] = check_number(table[key], f"{label}: {key}")
        try:
            designs[joint] = Design.from_values(topology, k_p=values.get("k_p"), k_s=values.get("k_s"),
                                                theta_nl_rad=None if "theta_nl_deg" not in values
                                                else math.radians(values["theta_nl_deg"]))
        except SpringOptError as exc:
            raise SpringOptError(f"{label}: {exc}") from None
    springs = []
    for name, table in data.get("biarticular", {}).items():
        label = f"{where}: [biarticular.{name}]"
        if not isinstance(table, dict):
            raise SpringOptError(f"{label}: must be a table")
        bad = set(table) - set(_BIARTICULAR_KEYS)
        if bad:
            raise SpringOptError(f"{label}: unknown key '{sorted(bad)[0]}' (keys: {', '.join(_BIARTICULAR_KEYS)})")
        declared = robot.biarticular.get(name)
        if declared is None and ("joints" not in table or "r_m" not in table):
            raise SpringOptError(f"{label}: not declared by the problem file; give joints = [i, j] and "
                                 f"r_m = [r_i, r_j]")
        for key in ("k_b", "x0_m"):
            if key not in table:
                raise SpringOptError(f"{label}: missing key '{key}' (fixed springs: k_b [N/m] and x0_m [m])")
        try:
            base = declared if declared is not None else Biarticular(
                joints=tuple(table["joints"]), r_m=tuple(table["r_m"]), name=name)
            k_b = check_number(table["k_b"], "k_b", "nonneg", "N/m")
            spring = base.with_values(k_b, check_number(table["x0_m"], "x0_m", unit="m"))
            if "unilateral" in table:
                spring = Biarticular(spring.joints, k_b=spring.k_b, r_m=spring.r_m, x0_m=spring.x0_m,
                                     unilateral=table["unilateral"], name=name)
        except SpringOptError as exc:
            raise SpringOptError(f"{label}: {exc}") from None
        for joint in spring.joints:
            if joint not in robot.joints:
                raise SpringOptError(f"{label}: joint {joint} is not an actuated joint of {robot.name}")
        springs.append(spring)
    return designs, springs


def _springs_text(springs) -> str:
    return ", ".join(f"{b.name}: k_b {b.k_b:.4g} N/m, x0 {1e3 * b.x0_m:.4g} mm" for b in springs)


# --- design ---------------------------------------------------------------------------------------------------

@robot_group.command("design", short_help="Every configuration's optimal springs, ranked; the rigid baseline.")
@_robot_arguments
@click.option("--configurations", "configurations_text", default="all", show_default=True, metavar="LIST",
              help="all, or configurations separated by ';', each joint=topology pairs separated by ',' "
                   "(e.g. 'hip=pea,knee=sea;hip=pea,knee=pea').")
@click.option("--topology", "topology_text", default="rigid,pea,sea", show_default=True,
              help="With --configurations all: the topologies each joint may take (rigid, pea, sea, spea).")
@click.option("--no-biarticular", is_flag=True, help="Ignore the biarticular springs the problem declares.")
@click.option("--objective", type=click.Choice(("energy_elec", "energy_elec_noregen", "energy_mech")),
              default="energy_elec", show_default=True, help="What to minimise per period (a sum over the joints).")
@limit_options
@json_option
@click.option("--plot", "plot_file", metavar="FILE",
              help="Write the figures: per-joint motor torque and power, rigid against best; energy per "
                   "configuration (PNG/PDF/SVG).")
def design_command(robot_name, problem_file, trajectory_file, bus, configurations_text, topology_text,
                   no_biarticular, objective, as_json, plot_file, **limit_values):
    """Jointly optimal springs for every configuration of the joints' topologies (with and without each
    declared biarticular spring), ranked; the rigid robot is the baseline."""
    from ..robot.design import design_robot

    robot, task = _load(robot_name, problem_file, trajectory_file)
    topologies = tuple(t.strip() for t in topology_text.split(",") if t.strip())
    for t in topologies:
        if t not in TOPOLOGY_SPECS:
            raise SpringOptError(f"--topology: unknown topology '{t}' (choose from {', '.join(TOPOLOGY_SPECS)})")
    configurations = parse_configurations(configurations_text, robot)
    limits = _limits(robot, limit_values)
    if plot_file is not None:
        check_plot_path(plot_file)
    with warnings.catch_warnings(), solver_output_to_stderr(), still_running("robot design"):
        warnings.simplefilter("ignore", SolverWarning)  # a failed solve shows in the status column
        study = design_robot(robot, task, configurations=configurations, biarticular=[] if no_biarticular else None,
                             objective=objective, bus=bus, limits=limits, topologies=topologies)
    print_robot_study(study, as_json)
    if plot_file is not None:
        from ..plots import plot_robot_design
        write_plot(plot_file, plot_robot_design, study, as_json=as_json, what="Figures")


def parse_configurations(text: str, robot):
    """"all", or a list of {joint: topology} from 'j=t,j=t;j=t,...' (joints not named are rigid)."""
    if text.strip() == "all":
        return "all"
    out = []
    for part in text.split(";"):
        if not part.strip():
            continue
        configuration = {j: "rigid" for j in robot.joints}
        for pair in part.split(","):
            joint, sep, topology = pair.partition("=")
            joint, topology = joint.strip(), topology.strip()
            if not sep:
                raise SpringOptError(f"--configurations: '{pair.strip()}' is not joint=topology")
            if joint not in robot.joints:
                raise SpringOptError(f"--configurations: {joint} is not an actuated joint of {robot.name} "
                                     f"({', '.join(robot.joints)})")
            if topology not in TOPOLOGY_SPECS:
                raise SpringOptError(f"--configurations: unknown topology '{topology}' for {joint} "
                                     f"(choose from {', '.join(TOPOLOGY_SPECS)})")
            configuration[joint] = topology
        out.append(configuration)
    if not out:
        raise SpringOptError("--configurations: no configuration given")
    return out


def _limits(robot, limit_values: dict) -> dict:
    """One Limits per joint; --within-supply takes the robot's supply voltage."""
    return {j: parse_limits(robot.drives[j], **limit_values) for j in robot.joints}


def print_robot_study(study, as_json: bool) -> None:
    """The ranked configurations, the best named, the rigid baseline."""
    if as_json:
        print_json(study.to_dict())
        return
    metric = OBJECTIVES[study.objective].metric
    click.echo(f"Optimal springs per configuration of {_title(study.robot, study.task, study.bus)}; minimising {metric}")
    rows = [("rank", "configuration", "springs", metric, "% rigid", "status")]
    for rank, d in enumerate(study.ranked, 1):
        springs = "; ".join(f"{j}: {_design_text(x)}" for j, x in d.designs.items() if x.topology != "rigid")
        if d.biarticular:
            springs = "; ".join(s for s in (springs, _springs_text(d.biarticular)) if s)
        percent = "-" if d.ratio_to_rigid is None else f"{100 * d.ratio_to_rigid:.1f}"
        status = d.status + ("" if d.decoupled else " (joint search)")
        if d.on_bound:
            status += "; " + "; ".join(d.on_bound)
        if d.violations:
            status += "; INFEASIBLE: " + "; ".join(d.violations)
        rows.append((str(rank), d.label, springs or "no spring", f"{d.fun:.5g}", percent, status))
    _print_columns(rows)
    best, base = study.best, study.baseline
    if not best.feasible:
        click.echo("No configuration meets the limits.")
        return
    unit = OBJECTIVES[study.objective].unit
    click.echo(f"Best: {best.label} at {best.fun:.5g} {unit}; the rigid robot (baseline) takes {base.fun:.5g} {unit}.")
