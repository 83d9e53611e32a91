"""The inputs the model is valid for, and the checks the CLI and the Python API share.

One table of accepted ranges (docs/inputs.md gives the reason for each), in the units of the command
line (degrees, rad/s, N·m/rad); the API's arguments are SI (radians), and ``Accepted.check_si`` checks
them against the same range converted. Every refusal is one SpringOptError line naming the flag or the
argument, the value and the range; the type checks below say what was expected instead of letting a
wrong object fail deep inside (an AttributeError from the model).
"""

from __future__ import annotations

import math
import numbers
from dataclasses import dataclass

from .errors import SpringOptError


def shown(value) -> str:
    """A value as messages show it: numbers with %g, anything else by repr."""
    if isinstance(value, numbers.Real) and not isinstance(value, bool):
        return f"{float(value):g}"
    return repr(value)


def _number(name: str, value) -> float | None:
    """``value`` as a float (None passes), or SpringOptError "NAME must be a number, got ..."."""
    if value is None:
        return None
    if isinstance(value, bool) or not isinstance(value, numbers.Real):
        raise SpringOptError(f"{name} must be a number, got {shown(value)}")
    return float(value)


@dataclass(frozen=True)
class Accepted:
    """A closed range ``low ≤ value ≤ high`` in ``unit``, named ``what`` in messages; ``si`` converts
    a value of ``unit`` to the API's SI unit ``si_unit`` (degrees → radians: π/180)."""

    what: str
    low: float
    high: float
    unit: str
    si: float = 1.0
    si_unit: str = ""

    def text(self) -> str:
        return f"{self.low:g} to {self.high:g} {self.unit}".rstrip()

    def check(self, flag: str, value) -> float | None:
        """``value`` (None passes), or SpringOptError naming ``flag`` and the accepted range."""
        value = _number(flag, value)
        if value is None:
            return None
        if not (math.isfinite(value) and self.low <= value <= self.high):
            raise SpringOptError(f"{flag} {value:g}: {self.what} must lie in {self.text()} (docs/inputs.md)")
        return value

    def check_span(self, flag: str, values) -> None:
        """Every value of a range (its smallest and its largest) accepted."""
        for value in (min(values), max(values)):
            self.check(flag, float(value))

    def check_si(self, name: str, value) -> float | None:
        """An API argument ``name`` in SI (None passes): the same range, said in SI where it differs."""
        value = _number(name, value)
        if value is None:
            return None
        low, high = self.low * self.si, self.high * self.si
        # the range converted, widened by rounding so that e.g. math.radians(180) passes
        slack = 1e-12 * max(abs(low), abs(high))
        if not (math.isfinite(value) and low - slack <= value <= high + slack):
            unit = self.si_unit or self.unit
            converted = f"{low:.6g} to {high:.6g} {unit}".rstrip()
            also = f" ({self.text()})" if self.si != 1.0 else ""
            raise SpringOptError(f"{name} = {value:g}: {self.what} must lie in {converted}{also} (docs/inputs.md)")
        return value

    def check_si_span(self, name: str, values) -> None:
        for value in (min(values), max(values)):
            self.check_si(name, float(value))


DEG = math.pi / 180.0

#: ω of the task (its fundamental) [rad/s].
FREQ = Accepted("the frequency", 0.01, 100.0, "rad/s")
#: θ_o, the task's mean angle [deg].
OFFSET = Accepted("the offset", -180.0, 180.0, "deg", DEG, "rad")
#: θ_a, the task's amplitude (half its peak-to-peak range) [deg].
AMPLITUDE = Accepted("the amplitude", 0.0, 180.0, "deg", DEG, "rad")
#: k_p of the parallel spring [N·m/rad].
K_P = Accepted("k_p", 0.0, 1e4, "N·m/rad")
#: k_s of the series spring [N·m/rad].
K_S = Accepted("k_s", 0.01, 1e4, "N·m/rad")
#: θ_nl, the parallel spring's no-load angle [deg].
THETA_NL = Accepted("theta_nl", -360.0, 360.0, "deg", DEG, "rad")
#: ω of a closed-loop simulation [rad/s]: slower tasks outrun CVODES's step budget.
SIMULATED_FREQ = Accepted("the frequency of a simulation", 0.1, 100.0, "rad/s")
#: ω_c, the error-dynamics pole of the simulated controller [rad/s].
GAINS_BANDWIDTH = Accepted("the gains bandwidth", 0.01, 1000.0, "rad/s")


def check_text(value, name: str) -> str:
    """A non-empty string argument (e.g. a motor family)."""
    if not isinstance(value, str) or not value.strip():
        raise SpringOptError(f"{name} must be a non-empty string, got {type(value).__name__} {shown(value)}")
    return value


def check_springs_si(k_p=None, k_s=None, theta_nl_rad=None) -> None:
    """The API's spring values (SI, None passes) in the CLI's accepted ranges, except that k_s may be
    stiffer than K_S.high, up to inf (a rigid series link): the model takes the compliance c_s = 1/k_s,
    whose limit 0 is exact (tests hold the SEA's approach to the rigid drive up to 10¹²); the CLI's cap
    is about a buildable spring. A softer k_s than K_S.low is refused (near 10⁻³⁰⁰, 1/k_s overflows)."""
    K_P.check_si("k_p", k_p)
    if k_s is not None:
        if isinstance(k_s, bool) or not isinstance(k_s, numbers.Real) or math.isnan(k_s):
            raise SpringOptError(f"k_s must be a number, got {shown(k_s)}")
        if not k_s >= K_S.low:
            raise SpringOptError(f"k_s = {float(k_s):g}: k_s must be at least {K_S.low:g} {K_S.unit} (docs/inputs.md)")
    THETA_NL.check_si("theta_nl_rad", theta_nl_rad)
