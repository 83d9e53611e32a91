"""Hot windings: the winding's steady temperature, and the metrics at the resistance it has there.

maxon's steady-state thermal model (docs/select.md, "The rating model"): the copper loss heats the
winding through the thermal resistances winding–housing R_wh and housing–ambient R_ha,

  T_w = T_a + (R_wh + R_ha) · R(T_w) · I_rms²,    R(T) = R_25 (1 + α_Cu (T − 25 °C)),

with α_Cu = 0.0039 /K (copper) and R_25 the catalogue's (the problem's) resistance at 25 °C. The
motor current of the model does not depend on R (eq. 13: it is set by the torque the task asks for),
so for one I_rms this is linear in T_w and solves in closed form (``winding_temperature_C``); where
α_Cu (R_wh + R_ha) R_25 I_rms² ≥ 1 the copper loss grows faster than the cooling: thermal runaway,
T_w = ∞. ``hot_winding`` solves the fixed point at one design: the closed form at the current of the
last evaluation, the design evaluated again at R(T_w), until the temperature reproduces itself (one
step while the current does not depend on R; the check makes it hold if the model ever changes that).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

from ..errors import SpringOptError
from .period import evaluate
from .problem import THERMAL_KEYS, Problem, load_problem, problem_label
from .topology import Design
from .trajectory import Trajectory

#: Copper's temperature coefficient of resistance [1/K] and the reference temperature of R_25 [°C].
ALPHA_CU_PER_K = 0.0039
R_REFERENCE_C = 25.0
DEFAULT_AMBIENT_C = 25.0
#: The fixed point has converged when T_w reproduces itself to this, relative to max(1 K, T_w [°C]); at
#: most this many evaluations.
FIXED_POINT_TOL = 1e-9
FIXED_POINT_MAX_ITERATIONS = 50


def resistance_ohm(R_25_ohm: float, temperature_C: float) -> float:
    """Copper winding resistance R(T) = R_25 (1 + α_Cu (T − 25 °C)) [Ω] at ``temperature_C`` [°C]."""
    return R_25_ohm * (1.0 + ALPHA_CU_PER_K * (temperature_C - R_REFERENCE_C))


def winding_temperature_C(R_25_ohm: float, current_rms_A: float, R_th_K_W: float,
                          ambient_C: float = DEFAULT_AMBIENT_C) -> float:
    """Steady winding temperature [°C]: T_w = T_a + R_th R(T_w) I², R(T) = R_25 (1 + α (T − 25 °C)),
    solved in closed form; inf where the copper loss outgrows the cooling (thermal runaway)."""
    loss = R_th_K_W * R_25_ohm * current_rms_A**2           # K per unit resistance ratio
    denominator = 1.0 - ALPHA_CU_PER_K * loss
    if denominator <= 0:
        return math.inf
    return (ambient_C + loss * (1.0 - ALPHA_CU_PER_K * R_REFERENCE_C)) / denominator


def check_temperature_C(value, name: str) -> float:
    """A temperature [°C] named ``name`` (a flag or an argument): a number above absolute zero and
    below 1000 °C; the one check of the CLI's and the API's temperatures."""
    if isinstance(value, bool) or not isinstance(value, (int, float)) or not math.isfinite(value) \
            or not -273.15 < value < 1000:
        shown = f"{value:g}" if isinstance(value, (int, float)) and not isinstance(value, bool) else repr(value)
        raise SpringOptError(f"{name} {shown}: a temperature must lie in -273.15 to 1000 °C (both excluded)")
    return float(value)


def check_ambient_C(ambient_C: float) -> float:
    """An ambient temperature [°C] of the API (``check_temperature_C``)."""
    return check_temperature_C(ambient_C, "ambient_C")


def thermal_resistance_K_W(problem: Problem, source: str | None = None) -> float:
    """R_wh + R_ha [K/W] of the problem's motor; a SpringOptError naming the missing keys and the file
    (``source``, default the problem's name) where the problem does not give them."""
    missing = [key for key, name in zip(THERMAL_KEYS, ("R_wh_K_W", "R_ha_K_W"), strict=True)
               if getattr(problem, name) is None]
    if missing:
        raise SpringOptError(f"{source or problem.name}: the hot winding needs the motor's thermal resistances: "
                             f"missing {' and '.join(f'[motor] {key}' for key in missing)}")
    return problem.R_wh_K_W + problem.R_ha_K_W


@dataclass(frozen=True)
class HotWinding:
    """A design at its steady winding temperature: T_w [°C], R(T_w) [Ω] and the exact metrics there
    (``R_ohm`` and ``metrics`` None where the winding runs away, T_w = inf)."""

    ambient_C: float
    thermal_resistance_K_W: float    # R_wh + R_ha
    winding_temp_C: float            # inf: thermal runaway (no fixed point)
    R_ohm: float | None
    metrics: dict | None = field(repr=False)
    iterations: int                  # evaluations at a hot resistance

    @property
    def runaway(self) -> bool:
        return not math.isfinite(self.winding_temp_C)

    def to_dict(self) -> dict:
        """JSON-ready: a runaway winding's temperature is null, with ``runaway`` true."""
        return {"ambient_C": self.ambient_C, "thermal_resistance_K_W": self.thermal_resistance_K_W,
                "winding_temp_C": None if self.runaway else self.winding_temp_C, "runaway": self.runaway,
                "R_ohm": self.R_ohm, "metrics": self.metrics, "iterations": self.iterations}


def hot_winding(design: Design, task: Trajectory, *, problem=None, ambient_C: float = DEFAULT_AMBIENT_C,
                thermal_resistance: float | None = None, gear_ratio: float | None = None,
                metrics: dict | None = None) -> HotWinding:
    """``design`` on ``task`` at its steady winding temperature: the fixed point T_w = T_a + R_th R(T_w)
    I_rms(R(T_w))², then the exact metrics (``evaluate``) on the problem with R_ohm = R(T_w).

    ``problem``: its R_ohm is R_25 [Ω]; ``thermal_resistance`` [K/W]: R_wh + R_ha, default the problem's
    (``thermal_resistance_K_W``); ``ambient_C`` [°C]; ``gear_ratio``: the design's n where it was a
    design variable; ``metrics``: the design's metrics at R_25, when already known (saves one evaluation).
    """
    label, problem = problem_label(problem), load_problem(problem)
    if gear_ratio is not None:
        problem = problem.replace(gear_ratio=gear_ratio)
    R_th = thermal_resistance_K_W(problem, label) if thermal_resistance is None else thermal_resistance
    check_ambient_C(ambient_C)
    R_25 = problem.R_ohm
    if metrics is None:
        metrics = evaluate(design, task, problem=problem).metrics
    current = metrics["current_rms_A"]
    for iteration in range(1, FIXED_POINT_MAX_ITERATIONS + 1):
        temperature = winding_temperature_C(R_25, current, R_th, ambient_C)
        if not math.isfinite(temperature):
            return HotWinding(ambient_C, R_th, math.inf, None, None, iteration - 1)
        R_hot = resistance_ohm(R_25, temperature)
        hot = evaluate(design, task, problem=problem.replace(R_ohm=R_hot)).metrics
        residual = temperature - (ambient_C + R_th * R_hot * hot["current_rms_A"]**2)
        if abs(residual) <= FIXED_POINT_TOL * max(1.0, abs(temperature)):
            return HotWinding(ambient_C, R_th, temperature, R_hot, hot, iteration)
        current = hot["current_rms_A"]
    raise SpringOptError(f"the winding temperature did not settle in {FIXED_POINT_MAX_ITERATIONS} evaluations "
                         f"(last step {residual:.3g} K)")
