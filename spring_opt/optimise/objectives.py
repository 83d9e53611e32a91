"""Design objectives and actuator limits: names shared by the optimiser, the CLI and the outputs."""

from __future__ import annotations

import functools
import math
from dataclasses import dataclass

from ..errors import SpringOptError, check_number


@dataclass(frozen=True)
class Objective:
    """What an objective minimises: a period metric (metrics.METRIC_NAMES), whose unit outputs print.

    A peak objective is the maximum over the period of a series row (metrics.SERIES_NAMES), which the
    NLP takes in epigraph form: of |row| when ``two_sided``, of the row itself otherwise (one-sided:
    negative values, e.g. regenerated power, never count).
    """

    metric: str
    unit: str                   # of the metric: "J per period", "W", "A"
    peak_row: str | None = None
    two_sided: bool = True

    @property
    def peak(self) -> bool:
        return self.peak_row is not None


#: objective name -> what it minimises.
OBJECTIVES = {
    "energy_elec": Objective("energy_elec_J", "J per period"),
    "energy_elec_noregen": Objective("energy_elec_noregen_J", "J per period"),
    "energy_mech": Objective("energy_mech_J", "J per period"),
    "peak_mech_power": Objective("peak_mech_power_W", "W", peak_row="mech_power_W"),
    "current_rms": Objective("current_rms_A", "A"),
    "peak_elec_power": Objective("peak_elec_power_W", "W", peak_row="elec_power_W", two_sided=False),
}


def check_objective(objective: str) -> str:
    if objective not in OBJECTIVES:
        raise SpringOptError(f"unknown objective '{objective}' (choose from {', '.join(OBJECTIVES)})")
    return objective


#: Limit kinds: field of Limits -> (the period metric it bounds, unit, what it means).
#: ``spring_torque_peak_Nm`` and ``spring_deflection_peak_rad`` are the largest over the springs the
#: topology has (``limit_metric_values``); a rigid actuator has none, so those limits never bind it.
LIMIT_KINDS = {
    "voltage_V": ("voltage_peak_V", "V", "|U| <= limit"),
    "current_peak_A": ("current_peak_A", "A", "|I| <= limit"),
    "current_rms_A": ("current_rms_A", "A", "RMS current <= limit"),
    "motor_speed_rad_s": ("motor_speed_peak_rad_s", "rad/s", "|motor speed| <= limit"),
    "spring_torque_Nm": ("spring_torque_peak_Nm", "N·m", "|torque of each spring| <= limit"),
    "spring_deflection_rad": ("spring_deflection_peak_rad", "rad", "|deflection of each spring| <= limit"),
}


@dataclass(frozen=True)
class Limits:
    """Optional actuator limits, as constraints on every sample of the period (None: no limit).

    Units: V, A, A (RMS), rad/s at the motor shaft, N·m and rad for each spring present.
    """

    voltage_V: float | None = None        # |U| ≤ voltage_V, e.g. the supply voltage
    current_peak_A: float | None = None   # |I| ≤ current_peak_A
    current_rms_A: float | None = None    # RMS current ≤ current_rms_A
    motor_speed_rad_s: float | None = None      # |θ̇_m| ≤ motor_speed_rad_s (e.g. the rated speed)
    spring_torque_Nm: float | None = None       # |T_s|, |k_p (θ − θ_nl)| ≤ spring_torque_Nm
    spring_deflection_rad: float | None = None  # |T_s / k_s|, |θ − θ_nl| ≤ spring_deflection_rad

    def __post_init__(self):
        for name in LIMIT_KINDS:
            value = getattr(self, name)
            if value is not None:
                check_number(value, f"limit {name}", "positive")

    @functools.cached_property
    def active(self) -> tuple[str, ...]:
        """The kinds of the limits set (looked up on every exact evaluation: computed once)."""
        return tuple(n for n in LIMIT_KINDS if getattr(self, n) is not None)

    def to_dict(self) -> dict:
        """The limits set, degrees at the edge for the deflection."""
        out = {}
        for name in self.active:
            value = getattr(self, name)
            out["spring_deflection_deg" if name == "spring_deflection_rad" else name] = (
                math.degrees(value) if name == "spring_deflection_rad" else value)
        return out

    @classmethod
    def from_dict(cls, data: dict) -> Limits:
        """Back from ``to_dict``."""
        values = dict(data)
        if "spring_deflection_deg" in values:
            values["spring_deflection_rad"] = math.radians(values.pop("spring_deflection_deg"))
        return cls(**values)

    def violations(self, metrics: dict, rtol: float = 1e-3) -> list[str]:
        """One phrase per limit the exact metrics (model.metrics_dict) break beyond ``rtol``, the
        solver's slack."""
        values = limit_metric_values(metrics)
        out = []
        for limit in self.active:
            metric, unit, _ = LIMIT_KINDS[limit]
            bound, value = getattr(self, limit), values[metric]
            if value > bound * (1 + rtol):
                if unit == "rad":  # degrees at the edge
                    metric, value, bound, unit = ("spring_deflection_peak_deg", math.degrees(value),
                                                  math.degrees(bound), "deg")
                out.append(f"{metric} {value:.4g} {unit} > limit {bound:.4g} {unit}")
        return out


def limit_metric_values(metrics: dict) -> dict:
    """The metric each limit kind bounds, from a metrics dict (model.metrics_dict, which holds only the
    springs a topology has): the spring torque and deflection are the largest over its springs."""
    torques = [metrics[k] for k in ("series_spring_torque_peak_Nm", "parallel_spring_torque_peak_Nm")
               if metrics.get(k) is not None]
    deflections = [metrics[k] for k in ("series_spring_deflection_peak_rad",
                                        "parallel_spring_deflection_peak_rad") if metrics.get(k) is not None]
    out = {metric: metrics.get(metric) for metric, _, _ in LIMIT_KINDS.values()}
    out["spring_torque_peak_Nm"] = max(torques, default=0.0)
    out["spring_deflection_peak_rad"] = max(deflections, default=0.0)
    return out
