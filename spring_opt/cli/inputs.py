"""The inputs the model is valid for (docs/inputs.md gives the reason for each range).

An input outside its range is refused in one line that names the flag and the range. The ranges are
in the units of the command line (degrees, rad/s, N·m/rad); the model inside is SI.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from ..errors import SpringOptError


@dataclass(frozen=True)
class Accepted:
    """A closed range ``low ≤ value ≤ high`` in ``unit``, named ``what`` in messages."""

    what: str
    low: float
    high: float
    unit: str

    def text(self) -> str:
        return f"{self.low:g} to {self.high:g} {self.unit}".rstrip()

    def check(self, flag: str, value: float | None) -> float | None:
        """``value`` (None passes), or SpringOptError naming ``flag`` and the accepted range."""
        if value is None:
            return None
        if not (math.isfinite(value) and self.low <= value <= self.high):
            raise SpringOptError(f"{flag} {value:g}: {self.what} must lie in {self.text()} (docs/inputs.md)")
        return value

    def check_span(self, flag: str, values) -> None:
        """Every value of a range (its smallest and its largest) accepted."""
        for value in (min(values), max(values)):
            self.check(flag, float(value))


#: ω of the task (its fundamental) [rad/s].
FREQ = Accepted("the frequency", 0.01, 100.0, "rad/s")
#: θ_o, the task's mean angle [deg].
OFFSET = Accepted("the offset", -180.0, 180.0, "deg")
#: θ_a, the task's amplitude (half its peak-to-peak range) [deg].
AMPLITUDE = Accepted("the amplitude", 0.0, 180.0, "deg")
#: k_p of the parallel spring [N·m/rad].
K_P = Accepted("k_p", 0.0, 1e4, "N·m/rad")
#: k_s of the series spring [N·m/rad].
K_S = Accepted("k_s", 0.01, 1e4, "N·m/rad")
#: θ_nl, the parallel spring's no-load angle [deg].
THETA_NL = Accepted("theta_nl", -360.0, 360.0, "deg")
#: ω of a closed-loop simulation [rad/s]: slower tasks outrun CVODES's step budget.
SIMULATED_FREQ = Accepted("the frequency of a simulation", 0.1, 100.0, "rad/s")
#: ω_c, the error-dynamics pole of the simulated controller [rad/s].
GAINS_BANDWIDTH = Accepted("the gains bandwidth", 0.01, 1000.0, "rad/s")
#: Periods of a closed-loop simulation (start-up and averaged together).
SIMULATED_PERIODS = 1000
#: Controller steps of a whole sampled simulation (about 50 s at 20 000 steps per second).
SIMULATED_STEPS = 1_000_000
#: Drifted tasks of one sensitivity map (about 90 s at 2700 evaluations per second).
SENSITIVITY_CELLS = 250_000
#: Tasks re-optimised by sensitivity --reoptimise (the two cuts; about a second per 25 for the SEA).
REOPTIMISED_TASKS = 500
#: Cells of a map that run without --yes.
MAP_CELLS = 200_000


def check_task(offset_deg=None, freq_rad_s=None, amplitude_deg=None, flags=("--offset", "--freq", "--amplitude")):
    """The sinusoid's values, each in its accepted range (None passes)."""
    OFFSET.check(flags[0], offset_deg)
    FREQ.check(flags[1], freq_rad_s)
    AMPLITUDE.check(flags[2], amplitude_deg)


def check_springs(k_p=None, k_s=None, theta_nl_deg=None) -> None:
    """--kp, --ks, --theta-nl, each in its accepted range (None passes)."""
    K_P.check("--kp", k_p)
    K_S.check("--ks", k_s)
    THETA_NL.check("--theta-nl", theta_nl_deg)
