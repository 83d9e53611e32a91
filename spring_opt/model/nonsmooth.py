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

    def integrator(self, dt, switching_rows):
        """∫ over the period, as a function of a sampled integrand that jumps where a switching row
        changes sign.

        The rectangle rule on the midpoint grid splits each interval [t_i, t_i+1] half to sample i and
        half to sample i+1. Where a switching row s (a continuous speed: every jump of the exact model
        sits at a zero of θ̇ or q̇) changes sign inside the interval, at the fraction α = s_i/(s_i − s_i+1)
        found by linear interpolation, sample i's branch holds for α·dt: the correction
        (α − ½)(f_i − f_i+1)·dt makes the jump's quadrature error O(dt²) instead of O(dt). Where two
        rows cross in the same interval (they coincide in a PEA), their mean α is used. The crossing
        weights are computed once and shared by every integrand.
        """
        count, alpha_sum = 0, 0
        for s in switching_rows:
            s_next = ca.horzcat(s[:, 1:], s[:, :1])
            crosses = s * s_next < 0
            alpha = s / ca.if_else(crosses, s - s_next, 1)
            count = count + crosses
            alpha_sum = alpha_sum + ca.if_else(crosses, alpha, 0)
        weight = ca.if_else(count > 0, alpha_sum / ca.fmax(count, 1) - 0.5, 0)

        def integral(row):
            nxt = ca.horzcat(row[:, 1:], row[:, :1])
            return dt * (ca.sum2(row) + ca.sum2(weight * (row - nxt)))

        return integral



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

    def integrator(self, dt, switching_rows):
        """Rectangle rule: spectrally accurate for the smooth periodic integrands of this model."""
        return lambda row: dt * ca.sum2(row)


EXACT = Exact()
