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
from .drive import drive, reversal_energy
from .metrics import METRIC_NAMES, SERIES_NAMES, period_metrics
from .nonsmooth import EXACT, Smooth
from .problem import Problem, load_problem
from .topology import TOPOLOGY, Design
from .trajectory import N_DERIVATIVES, Trajectory, phases, symbolic_samples

#: Samples per period for a trajectory of one or two harmonics. Exact metrics converge to ~1e-4
#: relative at this N (docs/model.md).
DEFAULT_SAMPLES = 256


def exact_samples(harmonics: int) -> int:
    """Samples per period of the exact model for a K-harmonic trajectory: DEFAULT_SAMPLES per two
    harmonics, so each harmonic keeps as many samples per cycle (the 7-harmonic gait example is then
    within 4e-5 of N = 4096, where 256 samples leave 2e-3)."""
    return DEFAULT_SAMPLES * max(1, math.ceil(harmonics / 2))


def instant_quantities(problem: Problem, derivatives, variables, ops) -> ca.SX:
    """The SERIES_NAMES quantities at one instant, stacked (variables = (k_p, m_p, c_s), or
    (k_p, m_p, c_s, n) with the gear ratio n as a design variable)."""
    k_p, m_p, c_s = variables[0], variables[1], variables[2]
    out = gearbox_output(problem, derivatives, k_p, m_p, c_s, ops)
    motor = drive(problem, out, ops, gear_ratio=variables[3] if variables.numel() == 4 else None)
    return ca.vertcat(motor.elec_power, motor.mech_power, motor.current, motor.voltage, motor.speed,
                      out.torque, out.series_spring_torque, out.parallel_spring_torque,
                      derivatives[1], out.speed, out.link_load, out.link_load_rate)


@dataclass(frozen=True)
class SymbolicPeriod:
    """Symbols and expressions of one period: for building NLPs and exact objectives on top (nlp.py, case.py)."""

    trajectory: ca.SX   # [ω, c_0, a_1..a_K, b_1..b_K]
    variables: ca.SX    # (k_p, m_p, c_s), and the gear ratio n when it is a design variable
    widths: ca.SX       # (speed width [rad/s], power width [W]); empty for the exact model
    series: dict        # SERIES_NAMES -> 1×N expressions
    metrics: dict       # METRIC_NAMES -> scalar expressions
    drive: ca.SX        # DRIVE_FIELDS values when the motor and gearbox are inputs; else empty


#: Problem fields of the motor and the gearbox, in the order of the ``drive`` input of a model built
#: with ``drive_inputs`` (a catalogue's motor–gearhead pairs share one build).
DRIVE_FIELDS = ("gear_ratio", "eta_tr", "J_tr_kg_m2", "J_m_kg_m2", "k_t_Nm_A", "R_ohm", "L_H", "I_nl_A",
                "omega_nl_rpm")


def drive_values(problem: Problem) -> np.ndarray:
    """The DRIVE_FIELDS values of a problem."""
    return np.array([getattr(problem, name) for name in DRIVE_FIELDS], float)


def _with_drive(problem: Problem, drive):
    """The problem with its DRIVE_FIELDS replaced by the entries of a symbol (no checks: symbols)."""
    return dataclasses.replace(problem, **{name: drive[i] for i, name in enumerate(DRIVE_FIELDS)})


FULL_STRUCTURE = (True, True, True)


def variable_structure(topology: str, gear: bool = False) -> tuple[bool, ...]:
    """Which of (k_p, m_p, c_s) a topology has (topology.Topology.structure; the others are the constant
    0, which CasADi folds away), with a fourth entry (the gear ratio n) when n is a design variable."""
    return TOPOLOGY[topology].structure + ((True,) if gear else ())


@functools.lru_cache(maxsize=64)
def symbolic_period(problem: Problem, harmonics: int, n_samples: int, smooth: bool,
                    structure: tuple[bool, ...] = FULL_STRUCTURE, drive_inputs: bool = False) -> SymbolicPeriod:
    """The whole-period model as SX expressions of (trajectory, variables, widths).

    ``structure`` marks which of the variables (k_p, m_p, c_s) are present; absent ones are held at
    zero in the expressions (smaller NLPs for PEA and SEA), though they stay inputs. A fourth entry
    makes the gear ratio n a fourth variable (the problem's n is then not used). ``drive_inputs``:
    the motor and gearbox values (DRIVE_FIELDS) are the symbol ``drive`` instead of the problem's.
    Cached: the metrics Functions, the NLPs and the polish's derivatives share one construction.
    """
    drive = ca.SX.sym("drive", len(DRIVE_FIELDS) if drive_inputs else 0)
    point_drive = ca.SX.sym("point_drive", drive.numel())
    point_problem = _with_drive(problem, point_drive) if drive_inputs else problem
    period_problem = _with_drive(problem, drive) if drive_inputs else problem
    traj, samples = symbolic_samples(harmonics, n_samples)                # 6 × N, shared
    variables = ca.SX.sym("variables", len(structure))
    widths = ca.SX.sym("widths", 2) if smooth else ca.SX.sym("widths", 0)
    ops = Smooth(widths[0], widths[1]) if smooth else EXACT

    point_derivatives = ca.SX.sym("theta_derivatives", N_DERIVATIVES)
    point_variables = ca.SX.sym("point_variables", len(structure))
    point_widths = ca.SX.sym("point_widths", widths.numel())
    point_ops = Smooth(point_widths[0], point_widths[1]) if smooth else EXACT
    present = ca.vertcat(*[point_variables[i] if on else 0 for i, on in enumerate(structure)])
    instant = ca.Function("instant", [point_derivatives, point_variables, point_widths, point_drive],
                          [instant_quantities(point_problem, point_derivatives, present, point_ops)])

    rows_matrix = instant.map(n_samples)(samples, ca.repmat(variables, 1, n_samples),
                                         ca.repmat(widths, 1, n_samples), ca.repmat(drive, 1, n_samples))
    series = {name: rows_matrix[i, :] for i, name in enumerate(SERIES_NAMES)}
    period_s = 2 * math.pi / traj[0]
    reversal = None
    if problem.sea_reversal == "quasi_static" and structure[2]:  # a series spring: docs/model.md
        link_speed = series["link_speed_rad_s"]
        work = reversal_work(problem, link_speed, series["link_load_Nm"], series["link_load_rate_Nm_s"],
                             variables[2], period_s / n_samples)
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
    metrics = ca.Function("metrics", inputs, [ca.vertcat(*[sym.metrics[m] for m in METRIC_NAMES])],
                          names, ["metrics"])
    series = ca.Function("series", inputs, [ca.vertcat(*[sym.series[s] for s in SERIES_NAMES])],
                         names, ["series"])
    return metrics, series


def period_identity(problem: Problem, harmonics: int, n_samples: int, which: str) -> str:
    """What the exact ``which`` ("metrics" or "series") Function of ``period_expressions`` is built
    from, as text: its compile cache key (compiled.py)."""
    return repr(("period", which, problem, harmonics, n_samples))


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
    """Named metrics from a metrics vector, without the springs a topology does not have, plus the
    parallel spring's peak deflection (peak torque / k_p) where it has one."""
    metrics = {name: float(v) for name, v in zip(METRIC_NAMES, np.asarray(values).ravel())}
    if TOPOLOGY[design.topology].series_spring:
        metrics["series_spring_deflection_peak_rad"] = metrics["series_spring_torque_peak_Nm"] / design.k_s
    else:
        del metrics["series_spring_torque_peak_Nm"]
        metrics.pop("energy_reversal_J", None)  # absent from the closed loop's own metrics
    if TOPOLOGY[design.topology].parallel_spring:
        metrics["parallel_spring_deflection_peak_rad"] = (
            metrics["parallel_spring_torque_peak_Nm"] / design.k_p if design.k_p > 0 else None)
    else:
        del metrics["parallel_spring_torque_peak_Nm"]
    return metrics


def evaluate(design: Design, task: Trajectory, *, problem=None, n_samples: int | None = None) -> Evaluation:
    """Exact per-period metrics (docs/model.md names) of ``design`` tracking ``task`` perfectly, on
    ``n_samples`` per period (default ``exact_samples(task.harmonics)``)."""
    problem = load_problem(problem)
    n_samples = n_samples or exact_samples(task.harmonics)
    metrics_fn, _ = period_functions(problem, task.harmonics, n_samples, False)
    (values,) = buffered.call(metrics_fn, task.parameters(), design.model_variables())
    return Evaluation(design, task, problem, metrics_dict(design, values))


def time_series(design: Design, task: Trajectory, *, problem=None, n_samples: int | None = None) -> dict:
    """Instantaneous quantities over one period (exact model): ``time_s`` plus SERIES_NAMES rows."""
    problem = load_problem(problem)
    n_samples = n_samples or exact_samples(task.harmonics)
    _, series_fn = period_functions(problem, task.harmonics, n_samples, False)
    (rows,) = buffered.call(series_fn, task.parameters(), design.model_variables())
    out = {"time_s": phases(n_samples) / task.freq_rad_s}
    out.update({name: rows[i] for i, name in enumerate(SERIES_NAMES)})
    return out
