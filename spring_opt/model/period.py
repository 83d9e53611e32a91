"""The actuator model assembled and locked into CasADi Functions, and ``evaluate``.

Build once per (problem, number of harmonics, number of samples); the trajectory coefficients and the
design variables are inputs, so one Function serves every task and every spring. The exact and the
smooth Function come from the same expressions (actuators.py, drive.py, metrics.py) with different
``ops`` (nonsmooth.py).
"""

from __future__ import annotations

import dataclasses
import functools
import math
from dataclasses import dataclass, field

import casadi as ca
import numpy as np

from . import buffered, compiled
from .actuators import gearbox_output, reversal_work
from .checks import check_design, check_task
from .drive import drive, reversal_energy
from .metrics import METRIC_NAMES, SERIES_NAMES, named_rows, period_metrics, stack_rows
from .nonsmooth import EXACT, Smooth
from .problem import Problem, load_problem
from .topology import TOPOLOGY_SPECS, Design
from .trajectory import N_DERIVATIVES, Trajectory, phases, symbolic_samples
from .variables import Layout, layout

#: Every model variable present, no gear ratio: the layout of the model Functions users call.
FULL_LAYOUT = layout()

#: Samples per period for a trajectory of one or two harmonics. Exact metrics converge to ~1e-4
#: relative at this N (docs/model.md).
DEFAULT_SAMPLES = 256


def exact_samples(harmonics: int) -> int:
    """Samples per period of the exact model for a K-harmonic trajectory: DEFAULT_SAMPLES per two
    harmonics, so each harmonic keeps as many samples per cycle (the 7-harmonic gait example is then
    within 4e-5 of N = 4096, where 256 samples leave 2e-3)."""
    return DEFAULT_SAMPLES * max(1, math.ceil(harmonics / 2))


def instant_quantities(problem: Problem, derivatives, variables: dict, ops) -> ca.SX:
    """The SERIES_NAMES quantities at one instant, stacked; ``variables`` by name (variables.VARIABLES:
    k_p, m_p, c_s, and the gear ratio n where it is a design variable)."""
    out = gearbox_output(problem, derivatives, variables, ops)
    motor = drive(problem, out, ops, gear_ratio=variables.get("gear_ratio"))
    return stack_rows({
        "elec_power_W": motor.elec_power, "mech_power_W": motor.mech_power, "current_A": motor.current,
        "voltage_V": motor.voltage, "motor_speed_rad_s": motor.speed, "gearbox_torque_Nm": out.torque,
        "series_spring_torque_Nm": out.series_spring_torque, "parallel_spring_torque_Nm": out.parallel_spring_torque,
        "link_speed_rad_s": derivatives[1], "gearbox_speed_rad_s": out.speed, "link_load_Nm": out.link_load,
        "link_load_rate_Nm_s": out.link_load_rate,
    }, SERIES_NAMES)


@dataclass(frozen=True)
class SymbolicPeriod:
    """Symbols and expressions of one period: for building NLPs and exact objectives on top (nlp.py, case.py)."""

    trajectory: ca.SX   # [ω, c_0, a_1..a_K, b_1..b_K]
    variables: ca.SX    # the design vector of ``layout``: (k_p, m_p, c_s), and the gear ratio n where it is one
    widths: ca.SX       # (speed width [rad/s], power width [W]); empty for the exact model
    series: dict        # SERIES_NAMES -> 1×N expressions
    metrics: dict       # METRIC_NAMES -> scalar expressions
    drive: ca.SX        # DRIVE_FIELDS values when the motor and gearbox are inputs; else empty


#: Problem fields of the motor and the gearbox, in the order of the ``drive`` input of a model built
#: with ``drive_inputs`` (a catalogue's motor–gearhead pairs share one build).
DRIVE_FIELDS = ("gear_ratio", "eta_tr", "J_tr_kg_m2", "J_m_kg_m2", "k_t_Nm_A", "R_ohm", "L_H", "I_nl_A",
                "omega_nl_rpm")


def _with_drive(problem: Problem, drive):
    """The problem with its DRIVE_FIELDS replaced by the entries of a symbol (no checks: symbols)."""
    return dataclasses.replace(problem, **{name: drive[i] for i, name in enumerate(DRIVE_FIELDS)})


@functools.lru_cache(maxsize=64)
def symbolic_period(problem: Problem, harmonics: int, n_samples: int, smooth: bool,
                    layout: Layout = FULL_LAYOUT, drive_inputs: bool = False) -> SymbolicPeriod:
    """The whole-period model as SX expressions of (trajectory, variables, widths).

    ``layout`` (variables.py) names the entries of ``variables``: the model variables a topology lacks
    are held at zero in the expressions (smaller NLPs for PEA and SEA), though they stay inputs; with
    the gear ratio in it, n is a design variable (the problem's n is then not used). ``drive_inputs``:
    the motor and gearbox values (DRIVE_FIELDS) are the symbol ``drive`` instead of the problem's.
    Cached: the metrics Functions, the NLPs and the polish's derivatives share one construction.
    """
    drive = ca.SX.sym("drive", len(DRIVE_FIELDS) if drive_inputs else 0)
    point_drive = ca.SX.sym("point_drive", drive.numel())
    point_problem = _with_drive(problem, point_drive) if drive_inputs else problem
    period_problem = _with_drive(problem, drive) if drive_inputs else problem
    traj, samples = symbolic_samples(harmonics, n_samples)                # 6 × N, shared
    variables = ca.SX.sym("variables", layout.size)
    widths = ca.SX.sym("widths", 2) if smooth else ca.SX.sym("widths", 0)
    ops = Smooth(widths[0], widths[1]) if smooth else EXACT

    point_derivatives = ca.SX.sym("theta_derivatives", N_DERIVATIVES)
    point_variables = ca.SX.sym("point_variables", layout.size)
    point_widths = ca.SX.sym("point_widths", widths.numel())
    point_ops = Smooth(point_widths[0], point_widths[1]) if smooth else EXACT
    instant = ca.Function("instant", [point_derivatives, point_variables, point_widths, point_drive],
                          [instant_quantities(point_problem, point_derivatives, layout.symbols(point_variables),
                                              point_ops)])

    rows_matrix = instant.map(n_samples)(samples, ca.repmat(variables, 1, n_samples),
                                         ca.repmat(widths, 1, n_samples), ca.repmat(drive, 1, n_samples))
    series = named_rows(rows_matrix, SERIES_NAMES)
    period_s = 2 * math.pi / traj[0]
    reversal = None
    if problem.sea_reversal == "quasi_static" and "c_s" in layout:  # a series spring: docs/model.md
        link_speed = series["link_speed_rad_s"]
        work = reversal_work(problem, link_speed, series["link_load_Nm"], series["link_load_rate_Nm_s"],
                             variables[layout.index("c_s")], period_s / n_samples)
        reversal = (work, reversal_energy(period_problem, work, period_s, ops))
    metrics = period_metrics(series, period_s, ops, reversal)
    return SymbolicPeriod(traj, variables, widths, series, metrics, drive)


@functools.lru_cache(maxsize=64)
def period_expressions(problem: Problem, harmonics: int, n_samples: int, smooth: bool,
                       drive_inputs: bool = False):
    """(metrics Function, series Function) with inputs (trajectory, variables[, widths][, drive]), as
    SX Functions (interpreted)."""
    sym = symbolic_period(problem, harmonics, n_samples, smooth, drive_inputs=drive_inputs)
    inputs = [sym.trajectory, sym.variables] + ([sym.widths] if smooth else []) + (
        [sym.drive] if drive_inputs else [])
    names = ["trajectory", "variables"] + (["widths"] if smooth else []) + (["drive"] if drive_inputs else [])
    metrics = ca.Function("metrics", inputs, [stack_rows(sym.metrics, METRIC_NAMES)], names, ["metrics"])
    series = ca.Function("series", inputs, [stack_rows(sym.series, SERIES_NAMES)], names, ["series"])
    return metrics, series


def period_identity(problem: Problem, harmonics: int, n_samples: int, which: str) -> str:
    """What the exact ``which`` ("metrics" or "series") Function of ``period_expressions`` is built
    from, as text: its compile cache key (compiled.py)."""
    return repr(("period", which, problem, FULL_LAYOUT.key, harmonics, n_samples))


@functools.lru_cache(maxsize=64)
def period_functions(problem: Problem, harmonics: int, n_samples: int, smooth: bool,
                     drive_inputs: bool = False):
    """``period_expressions``, the exact ones compiled where the cache holds them (compiled.py;
    ``optimise.precompile`` compiles them): the same values, several times faster."""
    metrics, series = period_expressions(problem, harmonics, n_samples, smooth, drive_inputs)
    if smooth or drive_inputs:
        return metrics, series
    return (compiled.lookup(metrics, period_identity(problem, harmonics, n_samples, "metrics")),
            compiled.lookup(series, period_identity(problem, harmonics, n_samples, "series")))


@dataclass(frozen=True)
class Evaluation:
    """Exact metrics of one design on one task."""

    design: Design
    task: Trajectory
    problem: Problem
    metrics: dict = field(repr=False)

    def to_dict(self) -> dict:
        return {"topology": self.design.topology, "design": self.design.to_dict(),
                "task": self.task.to_dict(), "problem": self.problem.name, "model": self.problem.model_dict(),
                "metrics": self.metrics}


def metrics_dict(design: Design, values) -> dict:
    """Named metrics from a metrics vector (row i is METRIC_NAMES[i]): ``topology_metrics`` of them."""
    return topology_metrics(design, named_rows(np.asarray(values).ravel(), METRIC_NAMES))


def topology_metrics(design: Design, named: dict) -> dict:
    """Metrics by name (METRIC_NAMES names; the closed loop has no ``energy_reversal_J``), in METRIC_NAMES
    order, without the springs a topology does not have, plus the series spring's peak deflection
    (peak torque / k_s) and the parallel spring's (peak torque / k_p) where it has them."""
    unknown = set(named) - set(METRIC_NAMES)
    if unknown:
        raise ValueError(f"unknown metrics {sorted(unknown)}")
    metrics = {name: float(named[name]) for name in METRIC_NAMES if name in named}
    if TOPOLOGY_SPECS[design.topology].series_spring:
        metrics["series_spring_deflection_peak_rad"] = metrics["series_spring_torque_peak_Nm"] / design.k_s
    else:
        del metrics["series_spring_torque_peak_Nm"]
        metrics.pop("energy_reversal_J", None)  # absent from the closed loop's own metrics
    if TOPOLOGY_SPECS[design.topology].parallel_spring:
        metrics["parallel_spring_deflection_peak_rad"] = (
            metrics["parallel_spring_torque_peak_Nm"] / design.k_p if design.k_p > 0 else None)
    else:
        del metrics["parallel_spring_torque_peak_Nm"]
    return metrics


def evaluate(design: Design, task: Trajectory, *, problem=None, n_samples: int | None = None) -> Evaluation:
    """Exact per-period metrics (docs/model.md names) of ``design`` tracking ``task`` perfectly, on
    ``n_samples`` per period (default ``exact_samples(task.harmonics)``)."""
    check_design(design), check_task(task)  # types and the accepted ranges (model/checks.py)
    problem = load_problem(problem)
    n_samples = n_samples or exact_samples(task.harmonics)
    metrics_fn, _ = period_functions(problem, task.harmonics, n_samples, False)
    (values,) = buffered.call(metrics_fn, task.parameters(), design.model_variables())
    return Evaluation(design, task, problem, metrics_dict(design, values))


def evaluate_many(variables, task, *, problem=None, n_samples: int | None = None, drive=None) -> dict:
    """Exact per-period metrics of M designs in one mapped call: METRIC_NAMES -> array of M.

    ``variables``: model-variable columns (variables.MODEL_VARIABLES × M: k_p [N·m/rad], m_p = k_p θ_nl
    [N·m], c_s [rad/(N·m)]; ``Layout.columns`` builds them by name).
    ``task``: a Trajectory (every design on it), or trajectory-parameter columns (Trajectory.parameters()
    rows, M columns: a task per design). ``n_samples``: per period (default ``exact_samples``).
    ``drive``: DRIVE_FIELDS columns (9 × M), a motor and gearbox per design, else the problem's own.
    """
    problem = load_problem(problem)
    variables = np.asarray(variables, float)
    m = variables.shape[1]
    if isinstance(task, Trajectory):
        harmonics, trajectory = task.harmonics, np.tile(task.parameters()[:, None], (1, m))
    else:
        trajectory = np.asarray(task, float)
        harmonics = (trajectory.shape[0] - 2) // 2               # rows [ω, c_0, a_1..a_K, b_1..b_K]
    n_samples = n_samples or exact_samples(harmonics)
    if drive is None:  # the argument lists of the other callers: one lru_cache entry each
        metrics_fn, _ = period_functions(problem, harmonics, n_samples, False)
        out = np.asarray(metrics_fn.map(m)(trajectory, variables))
    else:
        metrics_fn, _ = period_functions(problem, harmonics, n_samples, False, True)
        out = np.asarray(metrics_fn.map(m)(trajectory, variables, np.asarray(drive, float)))
    return named_rows(out, METRIC_NAMES)


def time_series(design: Design, task: Trajectory, *, problem=None, n_samples: int | None = None) -> dict:
    """Instantaneous quantities over one period (exact model): ``time_s`` plus SERIES_NAMES rows."""
    check_design(design), check_task(task)  # types and the accepted ranges (model/checks.py)
    problem = load_problem(problem)
    n_samples = n_samples or exact_samples(task.harmonics)
    _, series_fn = period_functions(problem, task.harmonics, n_samples, False)
    (rows,) = buffered.call(series_fn, task.parameters(), design.model_variables())
    out = {"time_s": phases(n_samples) / task.freq_rad_s}
    out.update(named_rows(rows, SERIES_NAMES))
    return out
