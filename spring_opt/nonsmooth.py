"""The model's discontinuities, written once and given two meanings.

The physics (actuators.py, drive.py, metrics.py) calls these operations instead of ``sign``,
``if_else`` and ``fmax`` directly. ``EXACT`` keeps them as they are, for evaluation; ``Smooth`` replaces
each by a differentiable approximation of a given width, for the optimiser. Both act on CasADi symbols,
so the same expressions yield both models. Peaks over the period (max |·|) are not smoothed: the
optimiser treats peak objectives and limits as constraints on every sample (epigraph form).
"""

from __future__ import annotations

from dataclasses import dataclass

import casadi as ca


class Exact:
    """sign(), the gearbox switch of eq. (3) and max() as they are."""

    smooth = False

    def sign_speed(self, speed):
        """sign of a speed [rad/s] (Coulomb friction)."""
        return ca.sign(speed)

    def switch_power(self, power, if_positive, otherwise):
        """``if_positive`` where a power [W] is > 0, else ``otherwise`` (gearbox power flow, eq. 3)."""
        return ca.if_else(power > 0, if_positive, otherwise)

    def positive_part(self, power):
        """max(P, 0) for a power [W]."""
        return ca.fmax(power, 0)



@dataclass(frozen=True)
class Smooth:
    """Differentiable stand-ins; widths are CasADi symbols or numbers.

    sign(v) → tanh(v / w_v); the switch → its two values blended by tanh(P / w_P);
    max(P, 0) → (P + √(P² + w_P²)) / 2. Each tends to its exact counterpart as the width → 0.
    """

    speed_width_rad_s: object
    power_width_W: object
    smooth = True

    def sign_speed(self, speed):
        return ca.tanh(speed / self.speed_width_rad_s)

    def switch_power(self, power, if_positive, otherwise):
        blend = 0.5 * (1 + ca.tanh(power / self.power_width_W))
        return otherwise + blend * (if_positive - otherwise)

    def positive_part(self, power):
        return 0.5 * (power + ca.sqrt(power**2 + self.power_width_W**2))


EXACT = Exact()
