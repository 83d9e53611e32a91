"""Per-period metrics (docs/model.md) from the sampled instantaneous quantities.

Integrals use the rectangle rule on the uniform periodic grid, spectrally accurate for smooth
integrands; the exact model corrects it where the integrand jumps (at the zeros of θ̇ and q̇, see
``Exact.integrator``), which makes the jumps' error second order. docs/model.md shows the convergence.
"""

from __future__ import annotations

from typing import NamedTuple

import casadi as ca
import numpy as np

#: Instantaneous quantities sampled over the period, in this row order.
SERIES_NAMES = (
    "elec_power_W", "mech_power_W", "current_A", "voltage_V", "motor_speed_rad_s",
    "gearbox_torque_Nm", "series_spring_torque_Nm", "parallel_spring_torque_Nm",
    "link_speed_rad_s", "gearbox_speed_rad_s", "link_load_Nm",
    "link_load_rate_Nm_s",
)

#: Period metrics, in this order.
METRIC_NAMES = (
    "energy_elec_J", "energy_elec_noregen_J", "energy_mech_J", "peak_mech_power_W",
    "current_rms_A", "current_peak_A", "voltage_peak_V", "motor_speed_peak_rad_s",
    "gearbox_torque_peak_Nm", "series_spring_torque_peak_Nm", "parallel_spring_torque_peak_Nm",
    "energy_reversal_J", "peak_elec_power_W",
)


def stack_rows(named: dict, names: tuple[str, ...]) -> ca.SX:
    """The entries of ``named`` (scalars or 1×N rows) stacked in the order of ``names``, which must be
    exactly its keys: a vector (or matrix) whose row i is ``names[i]``, read back by ``named_rows``."""
    if set(named) != set(names):
        raise ValueError(f"rows {sorted(set(named) ^ set(names))} are not both named and given")
    return ca.vertcat(*[named[name] for name in names])



def instant_series(gear, motor, link_speed) -> ca.SX:
    """The SERIES_NAMES quantities at one instant, stacked: from the gearbox output (actuators.py
    ``GearboxOutput``), the motor (drive.py) and the link speed θ̇ [rad/s]. The one place that names
    them, for the single joint and for each joint of a robot."""
    return stack_rows({
        "elec_power_W": motor.elec_power, "mech_power_W": motor.mech_power, "current_A": motor.current,
        "voltage_V": motor.voltage, "motor_speed_rad_s": motor.speed, "gearbox_torque_Nm": gear.torque,
        "series_spring_torque_Nm": gear.series_spring_torque,
        "parallel_spring_torque_Nm": gear.parallel_spring_torque, "link_speed_rad_s": link_speed,
        "gearbox_speed_rad_s": gear.speed, "link_load_Nm": gear.link_load,
        "link_load_rate_Nm_s": gear.link_load_rate,
    }, SERIES_NAMES)


def named_rows(stacked, names: tuple[str, ...]) -> dict:
    """Back from ``stack_rows``: {names[i]: row i of ``stacked``}, which must have one row per name (a
    CasADi matrix is split into 1×N rows; a NumPy array along its first axis, so a flat vector gives
    scalars)."""
    if isinstance(stacked, (ca.SX, ca.MX, ca.DM)):
        rows = ca.vertsplit(stacked, 1)
    else:
        rows = list(np.asarray(stacked))
    if len(rows) != len(names):
        raise ValueError(f"{len(rows)} rows for {len(names)} names")
    return dict(zip(names, rows, strict=True))


def period_metrics(rows: dict, period_s, ops, reversal=None) -> dict:
    """Metrics of one period from 1×N rows named as SERIES_NAMES; ``ops`` smooths max(P, 0).

    ``reversal``: (W_r, E_r), the 1×N rows of the gearbox-output work [J] at the link's reversals and
    the motor energy [J] it takes (actuators.reversal_work, drive.reversal_energy), added to the three
    energies with their own rules (docs/model.md, "Reversals of the link"); None adds nothing (the
    ``paper`` reading, and every actuator without a series spring).
    """
    n = rows["elec_power_W"].numel()
    dt = period_s / n

    integral = ops.integrator(dt, (rows["link_speed_rad_s"], rows["gearbox_speed_rad_s"]))

    def peak(row):
        return ca.mmax(ca.fabs(row))

    def signed_peak(row):
        """max over the period of the row itself: one-sided (negative values never count)."""
        return ca.mmax(row)

    work, energy = reversal if reversal is not None else (ca.DM.zeros(1, 1), ca.DM.zeros(1, 1))

    def positive_sum(row):
        """Σ max(E, 0) of energies [J]: E where the mean power E/T is positive (the smooth model blends
        E and 0, which leaves a vanishing term at 0 exactly)."""
        return ca.sum2(ops.switch_power(row / period_s, row, 0))

    return {
        "energy_elec_J": integral(rows["elec_power_W"]) + ca.sum2(energy),
        "energy_elec_noregen_J": integral(ops.positive_part(rows["elec_power_W"])) + positive_sum(energy),
        "energy_mech_J": integral(ops.positive_part(rows["mech_power_W"])) + positive_sum(work),
        "peak_mech_power_W": peak(rows["mech_power_W"]),
        "current_rms_A": ca.sqrt(integral(rows["current_A"] ** 2) / period_s),
        "current_peak_A": peak(rows["current_A"]),
        "voltage_peak_V": peak(rows["voltage_V"]),
        "motor_speed_peak_rad_s": peak(rows["motor_speed_rad_s"]),
        "gearbox_torque_peak_Nm": peak(rows["gearbox_torque_Nm"]),
        "series_spring_torque_peak_Nm": peak(rows["series_spring_torque_Nm"]),
        "parallel_spring_torque_peak_Nm": peak(rows["parallel_spring_torque_Nm"]),
        "energy_reversal_J": ca.sum2(energy),
        "peak_elec_power_W": signed_peak(rows["elec_power_W"]),  # drawn from the supply; regeneration < 0
    }


class MetricLabel(NamedTuple):
    """How outputs name a metric: ``text`` in the command line's tables, ``unit`` as shown (the spring
    deflections, rad inside, are shown in deg), ``axis`` on a figure's axis where it reads otherwise."""

    text: str
    unit: str
    axis: str | None = None


#: Labels of evaluate()'s metrics (METRIC_NAMES and the deflections metrics_dict adds), in table order.
METRIC_LABELS = {
    "energy_elec_J": MetricLabel("electrical energy (net, regen.)", "J", "electrical energy per period"),
    "energy_elec_noregen_J": MetricLabel("electrical energy (no regen.)", "J",
                                         "electrical energy per period, no regeneration"),
    "energy_mech_J": MetricLabel("mechanical energy", "J", "mechanical energy per period"),
    "energy_reversal_J": MetricLabel("  of the net: link reversals", "J"),
    "peak_mech_power_W": MetricLabel("peak mechanical power", "W"),
    "peak_elec_power_W": MetricLabel("peak electrical power drawn", "W"),
    "current_rms_A": MetricLabel("current RMS", "A", "RMS current"),
    "current_peak_A": MetricLabel("current peak", "A"),
    "voltage_peak_V": MetricLabel("voltage peak", "V"),
    "motor_speed_peak_rad_s": MetricLabel("motor speed peak", "rad/s"),
    "gearbox_torque_peak_Nm": MetricLabel("gearbox torque peak", "N·m"),
    "series_spring_torque_peak_Nm": MetricLabel("series spring torque peak", "N·m"),
    "series_spring_deflection_peak_rad": MetricLabel("series spring deflection peak", "deg"),
    "parallel_spring_torque_peak_Nm": MetricLabel("parallel spring torque peak", "N·m"),
    "parallel_spring_deflection_peak_rad": MetricLabel("parallel spring deflection peak", "deg"),
}


def axis_label(metric: str) -> str:
    """A figure axis's label of ``metric``: words and [unit]; the name itself where it has no label."""
    label = METRIC_LABELS.get(metric)
    return metric if label is None else f"{label.axis or label.text} [{label.unit}]"
