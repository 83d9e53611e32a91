"""The inputs the model is valid for (docs/inputs.md gives the reason for each range).

An input outside its range is refused in one line that names the flag and the range. The ranges are
in the units of the command line (degrees, rad/s, N·m/rad); the model inside is SI.
"""

from __future__ import annotations

# The accepted ranges: one table for the CLI and the Python API (spring_opt/validate.py).
from ..validate import (  # noqa: E402, F401  (re-exported: the CLI's names for them)
    AMPLITUDE,
    FREQ,
    GAINS_BANDWIDTH,
    K_P,
    K_S,
    OFFSET,
    SIMULATED_FREQ,
    THETA_NL,
    Accepted,
)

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
