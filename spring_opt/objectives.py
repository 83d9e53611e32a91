"""Design objectives and actuator limits: names shared by the optimiser, the CLI and the outputs."""

from __future__ import annotations

import math
from dataclasses import dataclass

from .errors import SpringOptError

#: objective name -> the metric it minimises (metrics.METRIC_NAMES).
OBJECTIVES = {
    "energy_elec": "energy_elec_J",
    "energy_elec_noregen": "energy_elec_noregen_J",
    "energy_mech": "energy_mech_J",
    "peak_mech_power": "peak_mech_power_W",
    "current_rms": "current_rms_A",
}

#: Objectives that are a maximum over the period: the NLP takes them in epigraph form.
PEAK_OBJECTIVES = ("peak_mech_power",)


def check_objective(objective: str) -> str:
    if objective not in OBJECTIVES:
        raise SpringOptError(f"unknown objective '{objective}' (choose from {', '.join(OBJECTIVES)})")
    return objective


@dataclass(frozen=True)
class Limits:
    """Optional actuator limits, as constraints on every sample of the period (None: no limit)."""

    voltage_V: float | None = None        # |U| ≤ voltage_V, e.g. the supply voltage
    current_peak_A: float | None = None   # |I| ≤ current_peak_A
    current_rms_A: float | None = None    # RMS current ≤ current_rms_A

    def __post_init__(self):
        for name in ("voltage_V", "current_peak_A", "current_rms_A"):
            value = getattr(self, name)
            if value is not None and not (math.isfinite(value) and value > 0):
                raise SpringOptError(f"limit {name} must be positive and finite, got {value}")

    @property
    def active(self) -> tuple[str, ...]:
        return tuple(n for n in ("voltage_V", "current_peak_A", "current_rms_A") if getattr(self, n) is not None)

    def violations(self, metrics: dict, rtol: float = 1e-3) -> list[str]:
        """One phrase per limit the exact metrics break (beyond ``rtol``, the solver's slack)."""
        checks = (("voltage_V", "voltage_peak_V", "V"), ("current_peak_A", "current_peak_A", "A"),
                  ("current_rms_A", "current_rms_A", "A"))
        out = []
        for limit, metric, unit in checks:
            bound = getattr(self, limit)
            if bound is not None and metrics[metric] > bound * (1 + rtol):
                out.append(f"{metric} {metrics[metric]:.4g} {unit} > limit {bound:.4g} {unit}")
        return out
