"""Exact per-period metrics of a robot with given springs: ``evaluate_robot`` and ``robot_time_series``.

Each configuration of topologies has its model (robot.model.robot_period_function, cached), so an
evaluation after a design search reuses the search's. A one-joint robot's metrics are those of the
single joint (tests/test_robot_model.py holds them to 1e-9).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from ..errors import SpringOptError
from ..model.metrics import METRIC_NAMES, SERIES_NAMES
from ..model.period import Evaluation, topology_metrics
from ..model.topology import Design
from ..model.trajectory import phases
from .model import TOTAL_METRICS, RobotPeriod, check_bus, check_springs, robot_period_function
from .springs import Biarticular
from .task import JointTask, load_joint_trajectory
from .urdf import Robot, load_robot


@dataclass(frozen=True)
class RobotEvaluation:
    """Exact metrics of one robot design on one task.

    ``metrics``: the totals (model.TOTAL_METRICS: ``energy_elec_J`` summed over the joints,
    ``energy_elec_noregen_J`` on the ``bus``, …); ``joints[name]``: that joint's model.period.Evaluation
    (its design, trajectory, drive and the single joint's metrics)."""

    robot: Robot
    task: JointTask
    designs: dict
    biarticular: tuple[Biarticular, ...]
    bus: str
    metrics: dict = field(repr=False)
    joints: dict = field(repr=False)

    @property
    def sea_reversal(self) -> str:
        return self.robot.sea_reversal

    def to_dict(self) -> dict:
        return {"robot": self.robot.name, "bus": self.bus, "model": {"sea_reversal": self.sea_reversal},
                "task": self.task.to_dict(), "metrics": _json_numbers(self.metrics),
                "joints": {j: {"topology": e.design.topology, "design": e.design.to_dict(),
                               "metrics": _json_numbers(e.metrics)} for j, e in self.joints.items()},
                "biarticular": [s.to_dict() for s in self.biarticular]}


def _json_numbers(metrics: dict) -> dict:
    """Infinities and NaN as None (JSON null)."""
    return {k: (None if v is None or not math.isfinite(v) else v) for k, v in metrics.items()}


def _checked(robot, task, designs, biarticular, bus):
    robot = load_robot(robot)
    task = load_joint_trajectory(task, robot=robot)
    if not isinstance(designs, dict):
        raise SpringOptError(f"designs must be a {{joint: Design}} table, got {designs!r}")
    for joint in designs:
        if joint not in robot.joints:
            raise SpringOptError(f"designs: '{joint}' is not a joint of {robot.name} (joints: {', '.join(robot.joints)})")
    for joint in robot.joints:
        if joint not in designs:
            raise SpringOptError(f"designs: no design for joint '{joint}' of {robot.name}")
        if not isinstance(designs[joint], Design):
            raise SpringOptError(f"designs: joint '{joint}' must have a Design, got {designs[joint]!r}")
    springs = check_springs(robot, biarticular)
    for spring in springs:
        if spring.k_b is None:
            raise SpringOptError(f"biarticular '{spring.name}': k_b is a design variable (None); evaluating needs its value")
        if spring.x0_m is None and spring.k_b > 0:
            raise SpringOptError(f"biarticular '{spring.name}': x0_m is a design variable (None); evaluating needs its value")
    return robot, task, {j: designs[j] for j in robot.joints}, springs, check_bus(bus)


def _model(robot, task, designs, springs, bus, n_samples) -> RobotPeriod:
    """The exact model of the designs' configuration: the one a design search of it has built (cached).
    A topology's absent variables are folded zeros there, where a model with every variable would add
    exact zeros (0 · x): the metrics are the same (the one-joint test holds them to so.evaluate's)."""
    configuration = {j: d.topology for j, d in designs.items()}
    return robot_period_function(robot, configuration, springs, bus=bus, smooth=False, n_samples=n_samples,
                                 harmonics=task.harmonics)


def evaluate_robot(robot, task, designs: dict, biarticular=None, bus: str = "separate", *,
                   n_samples: int | None = None) -> RobotEvaluation:
    """Exact per-period metrics of ``robot`` (a Robot, or load_robot's argument) with per-joint
    ``designs`` ({joint: so.Design}) and the biarticular springs ``biarticular`` (Biarticular values
    with k_b and x0_m given; None: none) tracking ``task`` (a JointTask or load_joint_trajectory's
    argument) on the supply ``bus`` ("separate" or "shared"), on ``n_samples`` per period (default
    model.period.exact_samples(K))."""
    robot, task, designs, springs, bus = _checked(robot, task, designs, biarticular, bus)
    model = _model(robot, task, designs, springs, bus, n_samples)
    values = np.asarray(model.function(task.parameters(robot.joints), model.variables(designs, springs))).ravel()
    named = dict(zip(model.metric_names, values.tolist(), strict=True))
    totals = {name: named[name] for name in TOTAL_METRICS}
    joints = {j: Evaluation(designs[j], task.trajectories[j], robot.drives[j],
                            topology_metrics(designs[j], {m: named[f"{j}.{m}"] for m in METRIC_NAMES}))
              for j in robot.joints}
    return RobotEvaluation(robot, task, designs, springs, bus, totals, joints)


def robot_time_series(robot, task, designs: dict, biarticular=None, bus: str = "separate", *,
                      n_samples: int | None = None) -> dict:
    """Instantaneous quantities over one period (exact model): {"time_s": …, <joint>: {SERIES_NAMES:
    row}, "total": {"elec_power_W": Σ_j P_elec,j}}."""
    robot, task, designs, springs, bus = _checked(robot, task, designs, biarticular, bus)
    model = _model(robot, task, designs, springs, bus, n_samples)
    rows = np.asarray(model.series_function(task.parameters(robot.joints), model.variables(designs, springs)))
    named = dict(zip(model.series_names, rows, strict=True))
    out = {"time_s": phases(model.n_samples) / task.freq_rad_s}
    for j in robot.joints:
        out[j] = {s: named[f"{j}.{s}"] for s in SERIES_NAMES}
    out["total"] = {"elec_power_W": named["total.elec_power_W"]}
    return out
