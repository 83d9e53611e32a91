"""Inverse dynamics of the elastic actuators at one instant, on CasADi symbols.

One structure covers all four topologies (Fig. 1 of the paper, and SPEA beyond it):

    frame ──k_p, θ_nl── link (J_l2, T_c,l2, ν_l2, pendulum) ──k_s── gearbox shaft (J_l1, T_c,l1, ν_l1) ── gearbox ── motor

with the design entering as (k_p, m_p = k_p·θ_nl, c_s = 1/k_s):
  PEA: c_s = 0 (rigid series link, the gearbox shaft turns with the link), SEA: k_p = m_p = 0,
  SPEA: all three, rigid: all zero. In these variables the gearbox torque of the PEA is affine in
  (k_p, m_p) and the SEA motor angle is affine in c_s, and k_s → ∞ is the finite point c_s = 0.

With c_s = 0 the equations below are exactly docs/model.md's PEA: T_g = J_l θ̈ + T_c sign θ̇ + ν θ̇ + Mgl sin θ
+ k_p (θ − θ_nl), with J_l = J_l1 + J_l2, T_c = T_c,l1 + T_c,l2, ν = ν_l1 + ν_l2 (eqs. 1-2).
"""

from __future__ import annotations

from dataclasses import dataclass

import casadi as ca

from .problem import Problem
from .trajectory import N_DERIVATIVES


@dataclass(frozen=True)
class GearboxOutput:
    """What the gearbox output shaft must do at one instant (symbols)."""

    speed: object          # q̇ [rad/s]
    acceleration: object   # q̈ [rad/s²]
    jerk: object           # q⃛ [rad/s³], jump-free
    torque: object         # T_g [N·m]
    torque_rate: object    # dT_g/dt [N·m/s], jump-free (Coulomb steps excluded)
    series_spring_torque: object    # T_s [N·m]
    parallel_spring_torque: object  # k_p (θ − θ_nl) [N·m]
    link_load: object               # T_s without its Coulomb step [N·m], continuous at θ̇ = 0
    link_load_rate: object          # d(link_load)/dt [N·m/s]


def time_derivative(expr, derivatives):
    """d/dt of an expression of (θ, θ̇, …): Σ_k ∂expr/∂θ⁽ᵏ⁾ · θ⁽ᵏ⁺¹⁾ (chain rule, CasADi forward mode)."""
    return ca.jtimes(expr, derivatives[:N_DERIVATIVES - 1], derivatives[1:])


def gearbox_output(problem: Problem, derivatives, springs: dict, ops) -> GearboxOutput:
    """Inverse dynamics from the link motion θ⁽ᵏ⁾ (a 6-vector symbol) to the gearbox output shaft.

    ``springs`` by name (variables.VARIABLES, 0 where a topology has none): k_p [N·m/rad],
    m_p = k_p θ_nl [N·m], c_s = 1/k_s [rad/(N·m)]; ``ops`` chooses exact or smooth discontinuities
    (nonsmooth.py).
    """
    p = problem
    k_p, m_p, c_s = springs["k_p"], springs["m_p"], springs["c_s"]
    theta, theta_d, theta_dd = derivatives[0], derivatives[1], derivatives[2]

    parallel_spring = k_p * theta - m_p                                        # k_p (θ − θ_nl)
    # Link load carried by the series spring, eq. (9) first line (eq. 2 for the PEA), Coulomb term apart:
    link_load = (p.J_l2_kg_m2 * theta_dd + p.nu_l2_Nms_rad * theta_d
                 + p.Mgl_Nm * ca.sin(theta) + parallel_spring)
    return series_and_gearbox(problem, derivatives, link_load, parallel_spring, c_s, ops,
                              lambda expr: time_derivative(expr, derivatives))


def series_and_gearbox(problem: Problem, link, link_load, parallel_spring, c_s, ops, rate) -> GearboxOutput:
    """From the link load to the gearbox output, for one joint: the series spring (eq. 8) and the
    gearbox shaft's inertia and friction. Shared by the single joint (``gearbox_output``) and each joint
    of a robot (robot/model.py), whose link load holds the rigid-body dynamics of the whole chain.

    ``link``: this joint's θ, θ̇, θ̈, θ⃛ (indexable); ``link_load``: the load without its Coulomb step
    [N·m]; ``rate``: d/dt of an expression of the trajectory (the chain rule over every joint's
    derivatives); ``c_s`` = 1/k_s [rad/(N·m)].
    """
    p = problem
    theta_d, theta_dd = link[1], link[2]
    series_spring = link_load + p.T_c_l2_Nm * ops.sign_speed(theta_d)

    # Gearbox output angle q = θ + T_s / k_s, eq. (8), differentiated with the Coulomb steps neglected
    # (as the paper does: their derivatives are Dirac pulses).
    load_rate = rate(link_load)
    load_rate2 = rate(load_rate)
    load_rate3 = rate(load_rate2)
    q_d = theta_d + c_s * load_rate
    q_dd = theta_dd + c_s * load_rate2
    q_ddd = link[3] + c_s * load_rate3

    # Gearbox output torque: spring torque plus the gearbox shaft's inertia and friction (docs/model.md, SEA).
    torque = (series_spring + p.J_l1_kg_m2 * q_dd
              + p.T_c_l1_Nm * ops.sign_speed(q_d) + p.nu_l1_Nms_rad * q_d)
    torque_rate = load_rate + p.J_l1_kg_m2 * q_ddd + p.nu_l1_Nms_rad * q_dd
    return GearboxOutput(q_d, q_dd, q_ddd, torque, torque_rate, series_spring, parallel_spring, link_load,
                         load_rate)


def _next(row):
    """The row shifted by one sample, cyclically: x_{i+1} (1×N)."""
    return ca.horzcat(row[:, 1:], row[:, :1])


def _running_sum(row):
    """Σ_{j ≤ i} x_j along a 1×N row. An MX row (the kernel form) by doubling: log2 N shifted adds of
    the whole row, where CasADi's cumsum is N calls of a scalar add, which cost the interpreted kernel
    form's reductions 0.3 ms a design at 1024 samples, five times the rest of them (2026-12-20,
    docs/map.md); an SX row in order (the unrolled form's graph stays N adds)."""
    if not isinstance(row, ca.MX):
        return ca.cumsum(row, 1)
    n, shift = row.numel(), 1
    while shift < n:
        row = row + ca.horzcat(ca.MX.zeros(1, shift), row[:, :n - shift])
        shift *= 2
    return row


def reversal_intervals(link_speed):
    """1 on the sample intervals [t_i, t_i+1] where sign θ̇ changes (a reversal of the link), else 0."""
    return ca.sign(_next(link_speed)) != ca.sign(link_speed)


def reversal_work(problem: Problem, link_speed, link_load, link_load_rate, c_s, dt):
    """Work W_r [J] the gearbox output does at each reversal of the link, one entry per sample
    interval [t_i, t_i+1] (0 where θ̇ keeps its sign): docs/model.md, "Reversals of the link".

    At a zero of θ̇ the Coulomb term steps T_s by ΔT_s = T_c,l2 (sign θ̇_i+1 − sign θ̇_i) while the link
    stands, so the gearbox output moves by Δq = c_s ΔT_s (eq. 8) quasi-statically and does
    W_r = Δq (T_s⁻ + T_s⁺)/2 on the spring plus T_c,l1 |Δq| against its own Coulomb friction. The
    reversals depend on the task only, so W_r is affine in c_s and, through the load, in (k_p, m_p).

    The load at the reversal is the running rectangle sum of the sampled d(load)/dt up to the cell
    boundary between t_i and t_i+1, moved to the zero of θ̇ (at the fraction α of the interval, by linear
    interpolation of θ̇) as the jump correction of the exact integrator moves it; the constant of the
    running sum puts it on the sampled load. On these terms the spring's work at the reversals is
    exactly minus the model's own c_s T_c,l2 ∫ sign(θ̇) d(load)/dt, so the energy balance closes to
    round-off at any number of samples.
    """
    p = problem
    speed_next, rate_next = _next(link_speed), _next(link_load_rate)
    sign, sign_next = ca.sign(link_speed), ca.sign(speed_next)
    reverses = reversal_intervals(link_speed)
    alpha = ca.if_else(reverses, link_speed / ca.if_else(reverses, link_speed - speed_next, 1), 0.5)
    running = dt * _running_sum(link_load_rate)                             # ∫ d(load)/dt to t_i + dt/2
    boundary_load = running + ca.sum2(0.5 * (link_load + _next(link_load)) - running) / link_load.numel()
    load = boundary_load + (alpha - 0.5) * dt * 0.5 * (link_load_rate + rate_next)   # at θ̇ = 0
    step = p.T_c_l2_Nm * (sign_next - sign)                                 # ΔT_s
    mean_torque = load + 0.5 * p.T_c_l2_Nm * (sign + sign_next)             # (T_s⁻ + T_s⁺)/2
    deflection = c_s * step                                                 # Δq
    return deflection * mean_torque + p.T_c_l1_Nm * ca.fabs(deflection)
