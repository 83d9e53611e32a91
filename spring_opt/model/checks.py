"""The public functions' checks of the model's own objects: a task and a design, by type and by the
accepted ranges of the CLI (spring_opt/validate.py, docs/inputs.md), each refusal one SpringOptError
line naming the argument."""

from __future__ import annotations

import math

from .. import validate
from ..errors import SpringOptError
from .topology import Design
from .trajectory import Trajectory


def check_task(task, name: str = "task") -> Trajectory:
    """``task`` when it is a Trajectory whose frequency, mean and half range lie in the accepted
    ranges (the CLI's --freq, --offset and --amplitude, in SI)."""
    if not isinstance(task, Trajectory):
        raise SpringOptError(f"{name} must be a Trajectory (e.g. spring_opt.Trajectory.sinusoid(offset_rad, "
                             f"amplitude_rad, freq_rad_s)), got {type(task).__name__}")
    validate.FREQ.check_si(f"{name}.freq_rad_s", task.freq_rad_s)
    validate.OFFSET.check_si(f"{name}'s mean angle [rad]", task.mean_rad)
    validate.AMPLITUDE.check_si(f"{name}'s half range [rad]", task.amplitude_rad)
    return task


def check_design(design, name: str = "design") -> Design:
    """``design`` when it is a Design whose springs lie in the accepted ranges (k_p, k_s, θ_nl of the
    CLI; a rigid series link k_s = inf passes)."""
    if not isinstance(design, Design):
        raise SpringOptError(f"{name} must be a Design (e.g. spring_opt.Design.from_values('sea', k_s=4.0)), "
                             f"got {type(design).__name__}")
    validate.check_springs_si(design.k_p, design.k_s, design.theta_nl_rad)
    return design


def check_offset(offset_rad, name: str = "offset_rad") -> float:
    """An offset θ_o [rad] in the accepted range (a number: None is refused too)."""
    if offset_rad is None:
        raise SpringOptError(f"{name} must be a number, got None")
    return validate.OFFSET.check_si(name, offset_rad)


def check_spring_values(k_p=None, k_s=None) -> None:
    """Stiffnesses given to natural_frequencies (None passes): the accepted ranges, k_s finite."""
    if k_s is not None and isinstance(k_s, float) and math.isinf(k_s):
        raise SpringOptError("k_s must be finite (leave it out for no series spring)")
    validate.check_springs_si(k_p=k_p, k_s=k_s)
