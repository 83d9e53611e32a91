"""Closed-loop energy and tracking against the controller's bandwidth (docs/simulate.md).

``bandwidth_sweep`` runs closed_loop.simulate at ω_c = ratio × the task frequency for several ratios
and sets each run's energy beside the inverse model's, in both readings of the link reversals, and
beside the quasi_static inverse energy of the task scaled to the range the loop actually moved
(``scaled_to_range``): a loop too slow to track moves less, and needs less energy than exact tracking.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from ..errors import SpringOptError, check_number
from ..model.period import evaluate
from ..model.problem import Problem, load_problem
from ..model.topology import Design
from ..model.trajectory import Trajectory, sample_numeric
from .simulate import simulate

#: Default bandwidths of bandwidth_sweep, as multiples ω_c / ω of the task frequency.
SWEEP_RATIOS = (2.0, 3.0, 4.0, 6.0, 8.0, 12.0, 16.0)


@dataclass(frozen=True)
class BandwidthSweep:
    """Closed-loop energy and tracking of one design and task at several controller bandwidths, beside
    the inverse model's energy in both readings of the link reversals (docs/simulate.md).

    Per bandwidth (arrays in the order of ``ratios``): the closed loop's ``energy_elec_J``, tracking
    error RMS and peak, ``amplitude_rad`` (half the peak-to-peak of the link angle the loop actually
    moved), ``moved_inverse_J`` (the quasi_static inverse energy of the task scaled to the range the
    loop moved: for a sinusoid, the sinusoid with the loop's mean and amplitude), and peaks of motor
    speed and voltage.
    """

    design: Design
    task: Trajectory
    problem: Problem
    ratios: np.ndarray
    bandwidth_rad_s: np.ndarray
    energy_elec_J: np.ndarray
    tracking_rms_rad: np.ndarray
    tracking_peak_rad: np.ndarray
    amplitude_rad: np.ndarray
    moved_inverse_J: np.ndarray
    motor_speed_peak_rad_s: np.ndarray
    voltage_peak_V: np.ndarray
    inverse_J: dict            # {reading: inverse-dynamics energy_elec_J of the task}

    def relative_to(self, reading: str) -> np.ndarray:
        """(closed loop − inverse) / inverse energy at each bandwidth, inverse in ``reading``."""
        inv = self.inverse_J[reading]
        return (self.energy_elec_J - inv) / abs(inv)

    def rows(self) -> list[dict]:
        """One dict per bandwidth (the table of docs/simulate.md), angles in degrees."""
        out = []
        for i, ratio in enumerate(self.ratios):
            row = {"ratio": float(ratio), "bandwidth_rad_s": float(self.bandwidth_rad_s[i]),
                   "tracking_rms_deg": math.degrees(self.tracking_rms_rad[i]),
                   "tracking_peak_deg": math.degrees(self.tracking_peak_rad[i]),
                   "amplitude_deg": math.degrees(self.amplitude_rad[i]),
                   "energy_elec_J": float(self.energy_elec_J[i])}
            for reading in self.inverse_J:
                row[f"relative_to_{reading}"] = float(self.relative_to(reading)[i])
            moved = float(self.moved_inverse_J[i])
            row["moved_inverse_J"] = moved if math.isfinite(moved) else None
            row["motor_speed_peak_rad_s"] = float(self.motor_speed_peak_rad_s[i])
            row["voltage_peak_V"] = float(self.voltage_peak_V[i])
            out.append(row)
        return out

    def to_dict(self) -> dict:
        return {"topology": self.design.topology, "design": self.design.to_dict(), "task": self.task.to_dict(),
                "problem": self.problem.name, "model": self.problem.model_dict(),
                "inverse_dynamics": {reading: {"energy_elec_J": value} for reading, value in self.inverse_J.items()},
                "bandwidths": self.rows()}


def scaled_to_range(task: Trajectory, low_rad: float, high_rad: float, n_samples: int = 4096) -> Trajectory:
    """``task`` scaled about its mid-range so that it spans [low_rad, high_rad]: θ' = mid' + s (θ − mid),
    s the ratio of the ranges. For a sinusoid, the sinusoid of mean (low + high)/2 and amplitude
    (high − low)/2."""
    angle = sample_numeric(task, n_samples)[0]
    task_low, task_high = float(np.min(angle)), float(np.max(angle))
    if task.harmonics == 1 and task.cos_rad[0] == 0.0:   # the paper's sinusoid: its turning points exactly
        task_low, task_high = task.mean_rad - abs(task.sin_rad[0]), task.mean_rad + abs(task.sin_rad[0])
    span = task_high - task_low
    scale = (high_rad - low_rad) / span if span > 0 else 0.0
    mean = 0.5 * (low_rad + high_rad) + scale * (task.mean_rad - 0.5 * (task_low + task_high))
    return Trajectory(task.freq_rad_s, mean, tuple(scale * c for c in task.cos_rad),
                      tuple(scale * c for c in task.sin_rad))


def bandwidth_sweep(design: Design, task: Trajectory, *, problem=None, ratios=SWEEP_RATIOS,
                    **options) -> BandwidthSweep:
    """simulate() at ω_c = ratio × the task frequency for each of ``ratios``; ``options`` are passed on
    (periods, startup_periods, sensors, feedforward, speed_width_rad_s)."""
    problem = load_problem(problem)
    if "bandwidth_rad_s" in options:
        raise SpringOptError("bandwidth_sweep sets the bandwidth itself: give ratios, not bandwidth_rad_s")
    ratios = np.array([check_number(r, "bandwidth ratio", "positive", "× the task frequency") for r in ratios], dtype=float)
    if ratios.size == 0:
        raise SpringOptError("bandwidth_sweep needs at least one bandwidth ratio")
    runs = [simulate(design, task, problem=problem, bandwidth_rad_s=r * task.freq_rad_s, **options) for r in ratios]
    amplitude, moved = [], []
    for s in runs:
        theta = s.series["theta_rad"]
        low, high = float(np.min(theta)), float(np.max(theta))
        amplitude.append(0.5 * (high - low))
        moved.append(evaluate(design, scaled_to_range(task, low, high), problem=problem.replace(sea_reversal="quasi_static"))
                     .metrics["energy_elec_J"])
    readings = runs[0].inverse_readings
    return BandwidthSweep(
        design=design, task=task, problem=problem, ratios=ratios,
        bandwidth_rad_s=np.array([s.bandwidth_rad_s for s in runs]),
        energy_elec_J=np.array([s.metrics["energy_elec_J"] for s in runs]),
        tracking_rms_rad=np.array([s.tracking_rms_rad for s in runs]),
        tracking_peak_rad=np.array([s.tracking_peak_rad for s in runs]),
        amplitude_rad=np.array(amplitude), moved_inverse_J=np.array(moved),
        motor_speed_peak_rad_s=np.array([s.metrics["motor_speed_peak_rad_s"] for s in runs]),
        voltage_peak_V=np.array([s.metrics["voltage_peak_V"] for s in runs]),
        inverse_J={reading: e.metrics["energy_elec_J"] for reading, e in readings.items()})
