"""The paper's feedback-linearisation controllers, eqs. (16)-(18), on CasADi symbols.

Both command the motor current I. Each is the sum of a *feed-forward* part, the model terms of
eq. (1) (PEA) or eq. (10) (SEA), and a part linear in the auxiliary input y of eq. (18), which carries
the feedback. With the model's friction, gearbox losses and motor damping left out (as the paper
leaves them out of its controllers), and with the true state measured, the closed loop obeys
θ⁽ʳ⁾ = y exactly (r = 2 for the PEA, 4 for the SEA), so the tracking error e = θ_d − θ obeys

    PEA:  ë + R_1 ė + R_0 e = 0
    SEA:  e⁗ + R_3 e⃛ + R_2 ë + R_1 ė + R_0 e = 0.

``pole_placement_gains`` puts every root of that polynomial at s = −ω_c, ω_c being the bandwidth
parameter: (s + ω_c)^r, critically damped, no overshoot. What the controllers leave out of the plant
(Coulomb and viscous friction, C ≠ 1, ν_m) acts as a disturbance the feedback rejects.

The SEA law needs θ̈ and θ⃛. As in the paper they come from the model and the measured state
(θ, θ̇, q = θ_m/n, q̇), not from differentiating θ three times:

    θ̈ = (k_s (q − θ) − G(θ)) / J_l2,   θ⃛ = (k_s (q̇ − θ̇) − G'(θ) θ̇) / J_l2,

with G(θ) = Mgl sin θ + k_p (θ − θ_nl) the gravity (and, for the SPEA, parallel-spring) torque.

Eq. (17) as printed writes the drive-side inertia J_dr = n J_mt + J_l1, the misplaced J_l1 of
eq. (9) (docs/model.md, departure 1). Here J_dr = n J_mt + J_l1/n, so that the law inverts the plant
that docs/model.md defines. The SPEA uses eq. (17) with G including the parallel spring; the rigid drive
uses eq. (16) with k_p = 0.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import casadi as ca

from ..errors import SpringOptError
from ..model.problem import Problem


def pole_placement_gains(order: int, bandwidth_rad_s: float) -> tuple[float, ...]:
    """(R_0, …, R_{order−1}) with s^order + R_{order−1} s^{order−1} + … + R_0 = (s + ω_c)^order."""
    if isinstance(bandwidth_rad_s, bool) or not isinstance(bandwidth_rad_s, (int, float)):
        raise SpringOptError(f"gains bandwidth must be a number, got {bandwidth_rad_s!r}")
    if not math.isfinite(bandwidth_rad_s) or bandwidth_rad_s <= 0:
        raise SpringOptError(f"gains bandwidth must be a positive number, got {bandwidth_rad_s} rad/s")
    return tuple(math.comb(order, k) * bandwidth_rad_s ** (order - k) for k in range(order))


@dataclass(frozen=True)
class ControlLaw:
    """A controller's current and its two parts (symbols): ``current = feedforward + feedback``."""

    current: object       # I [A]
    feedforward: object   # model terms of eq. (16) or (17) [A]
    feedback: object      # the term in y [A]
    y: object             # auxiliary input, eq. (18) [rad/s^r]


def _auxiliary_input(desired, measured, gains):
    """y = θ_d⁽ʳ⁾ + Σ_k R_k (θ_d⁽ᵏ⁾ − θ⁽ᵏ⁾), eq. (18); ``desired`` has r + 1 entries, ``measured`` r."""
    order = len(gains)
    y = desired[order]
    for k in range(order):
        y = y + gains[k] * (desired[k] - measured[k])
    return y


def pea_current(problem: Problem, k_p, m_p, desired, theta, theta_d, gains,
                feedforward: bool = True) -> ControlLaw:
    """Eq. (16): I = [(n J_mt + J_l/n) y + Mgl sin θ / n + k_p (θ − θ_nl) / n] / k_t.

    ``desired`` = (θ_d, θ̇_d, θ̈_d); (θ, θ̇) measured; m_p = k_p θ_nl. ``feedforward=False`` drops the
    model terms (gravity and spring), leaving I = (n J_mt + J_l/n) y / k_t.
    """
    p = problem
    n, k_t = p.gear_ratio, p.k_t_Nm_A
    y = _auxiliary_input(desired, (theta, theta_d), gains)
    feedback = (n * p.J_mt_kg_m2 + p.J_l_kg_m2 / n) * y / k_t
    model = (p.Mgl_Nm * ca.sin(theta) + k_p * theta - m_p) / (n * k_t)
    ff = model if feedforward else 0
    return ControlLaw(ff + feedback, ff, feedback, y)


def sea_link_derivatives(problem: Problem, k_s, k_p, m_p, theta, theta_d, q, q_d):
    """(θ̈, θ⃛) of the frictionless link model from the state (θ, θ̇, q, q̇), as the controller uses them."""
    p = problem
    gravity = p.Mgl_Nm * ca.sin(theta) + k_p * theta - m_p           # G(θ)
    gravity_slope = p.Mgl_Nm * ca.cos(theta) + k_p                    # G'(θ)
    theta_dd = (k_s * (q - theta) - gravity) / p.J_l2_kg_m2
    theta_ddd = (k_s * (q_d - theta_d) - gravity_slope * theta_d) / p.J_l2_kg_m2
    return theta_dd, theta_ddd


def sea_current(problem: Problem, k_s, k_p, m_p, desired, theta, theta_d, q, q_d, gains,
                feedforward: bool = True) -> ControlLaw:
    """Eq. (17), with J_dr = n J_mt + J_l1/n and G(θ) = Mgl sin θ + k_p (θ − θ_nl):

        I = [T_s / n + J_dr (θ̈ + (J_l2 y + G'(θ) θ̈ + G''(θ) θ̇²) / k_s)] / k_t,  T_s = J_l2 θ̈ + G(θ),

    G'' = −Mgl sin θ. ``desired`` = (θ_d, …, θ_d⁗); the state (θ, θ̇, q, q̇) measured.
    ``feedforward=False`` drops the model terms, leaving I = J_dr J_l2 y / (k_s k_t).
    """
    p = problem
    n, k_t = p.gear_ratio, p.k_t_Nm_A
    j_dr = n * p.J_mt_kg_m2 + p.J_l1_kg_m2 / n
    theta_dd, theta_ddd = sea_link_derivatives(p, k_s, k_p, m_p, theta, theta_d, q, q_d)
    y = _auxiliary_input(desired, (theta, theta_d, theta_dd, theta_ddd), gains)
    feedback = j_dr * p.J_l2_kg_m2 * y / (k_s * k_t)
    spring_torque = p.J_l2_kg_m2 * theta_dd + p.Mgl_Nm * ca.sin(theta) + k_p * theta - m_p
    curvature = (p.Mgl_Nm * ca.cos(theta) + k_p) * theta_dd - p.Mgl_Nm * ca.sin(theta) * theta_d**2
    model = (spring_torque / n + j_dr * (theta_dd + curvature / k_s)) / k_t
    ff = model if feedforward else 0
    return ControlLaw(ff + feedback, ff, feedback, y)
