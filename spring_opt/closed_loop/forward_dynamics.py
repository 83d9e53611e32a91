"""Forward dynamics of the actuators: the plant driven by a motor current, without a controller.

The inverse model (model.py) gives the current for a motion; here the motion follows from a current.
closed_loop.py closes the loop around this plant; ``open_loop`` drives it with a prescribed current.

Plant: the structure of docs/model.md, solved for the accelerations instead of the current.

    PEA, rigid  state (θ, θ̇); the gearbox shaft turns with the link (q = θ), J_out = J_l1 + J_l2,
                rest = T_c sign θ̇ + ν θ̇ + Mgl sin θ + k_p (θ − θ_nl)  (eq. 2 + spring, T_c, ν summed)
    SEA, SPEA   state (θ, θ̇, q, q̇); spring torque T_s = k_s (q − θ),
                J_l2 θ̈ = T_s − T_c,l2 sign θ̇ − ν_l2 θ̇ − Mgl sin θ − k_p (θ − θ_nl)   (eq. 9, first line)
                J_out = J_l1, rest = T_s + T_c,l1 sign q̇ + ν_l1 q̇

and for both, at the gearbox output (speed v = q̇, acceleration a = q̈):

    T_g = J_out a + rest,   J_mt n a + C T_g / n = k_t I − ν_m n v        (eqs. 1, 13)

C of eq. (3) depends on the sign of T_g v, and T_g on a. Eliminating a gives
T_g (1 + C J_out / (n² J_mt)) = T*, T* = J_out n (k_t I − ν_m n v) / (n² J_mt) + rest, so T_g has the
sign of T* whatever C is: C = 1/η_tr if T* v > 0, else η_tr, and then T_g and a follow in closed form.

Smoothing. sign(v) of the Coulomb terms becomes tanh(v / w); the gearbox switch is written
C = (1/η + η)/2 + (1/η − η)/2 · sign(T*) · tanh(v / w), which is eq. (3) for w → 0 and makes C·T_g a
smooth function of v (it stays continuous, with a kink, where T* crosses zero, so sign(T*) needs no
smoothing). One width w, in rad/s, DEFAULT_SPEED_WIDTH_RAD_S = 1e-3; docs/simulate.md shows the energy
converged to < 1e-4 at this width.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import casadi as ca
import numpy as np

from ..errors import SpringOptError
from ..model.problem import Problem, load_problem
from ..model.topology import TOPOLOGY_SPECS, Design

#: Width w of tanh(v / w) for sign(v) and the gearbox switch [rad/s].
DEFAULT_SPEED_WIDTH_RAD_S = 1e-3
#: CVODES tolerances; the energy per period is converged to ~1e-5 relative at these (docs/simulate.md).
ABS_TOL = 1e-10
REL_TOL = 1e-8


@dataclass(frozen=True)
class PlantOutput:
    """State derivative and instantaneous quantities of the forward model (symbols)."""

    state_rate: object
    gearbox_torque: object           # T_g [N·m]
    gearbox_speed: object            # v = q̇ [rad/s]
    link_speed: object               # θ̇ [rad/s]
    series_spring_torque: object     # T_s [N·m] (PEA: the torque the link takes, as in the inverse model)
    parallel_spring_torque: object   # k_p (θ − θ_nl) [N·m]
    losses: dict                     # motor_viscous, gearbox_loss, gearbox_shaft_friction, link_friction [W]


def _smooth_sign(speed, width):
    return ca.tanh(speed / width)


def plant(problem: Problem, topology: str, state, current, k_p, m_p, k_s, width) -> PlantOutput:
    """Forward dynamics: state derivative for the motor current ``current`` [A] (see the module text).

    ``state`` is (θ, θ̇) for PEA and rigid, (θ, θ̇, q, q̇) for SEA and SPEA; m_p = k_p θ_nl [N·m];
    ``width`` [rad/s] smooths sign(v) and the gearbox switch.
    """
    p = problem
    n = p.gear_ratio
    parallel = k_p * state[0] - m_p
    gravity = p.Mgl_Nm * ca.sin(state[0])
    if TOPOLOGY_SPECS[topology].series_spring:
        theta, theta_d, q, v = state[0], state[1], state[2], state[3]
        series = k_s * (q - theta)
        link_coulomb = p.T_c_l2_Nm * _smooth_sign(theta_d, width)
        theta_dd = (series - link_coulomb - p.nu_l2_Nms_rad * theta_d - gravity - parallel) / p.J_l2_kg_m2
        shaft_coulomb = p.T_c_l1_Nm * _smooth_sign(v, width)
        rest = series + shaft_coulomb + p.nu_l1_Nms_rad * v
        j_out = p.J_l1_kg_m2
        link_loss = (link_coulomb + p.nu_l2_Nms_rad * theta_d) * theta_d
        shaft_loss = (shaft_coulomb + p.nu_l1_Nms_rad * v) * v
    else:
        theta, v = state[0], state[1]
        theta_d = v
        sign_v = _smooth_sign(v, width)
        rest = ((p.T_c_l1_Nm + p.T_c_l2_Nm) * sign_v + (p.nu_l1_Nms_rad + p.nu_l2_Nms_rad) * v
                + gravity + parallel)
        j_out = p.J_l_kg_m2
        link_loss = (p.T_c_l2_Nm * sign_v + p.nu_l2_Nms_rad * v) * v
        shaft_loss = (p.T_c_l1_Nm * sign_v + p.nu_l1_Nms_rad * v) * v

    j_motor = n**2 * p.J_mt_kg_m2                              # motor + gearbox inertia at the output
    force = n * (p.k_t_Nm_A * current - p.nu_m_Nms_rad * n * v)  # n (k_t I − ν_m θ̇_m)
    t_star = j_out * force / j_motor + rest
    mid, half = 0.5 * (1 / p.eta_tr + p.eta_tr), 0.5 * (1 / p.eta_tr - p.eta_tr)
    c = mid + half * ca.sign(t_star) * _smooth_sign(v, width)
    torque = t_star / (1 + c * j_out / j_motor)
    acc = (force - c * torque) / j_motor

    if TOPOLOGY_SPECS[topology].series_spring:
        rate = ca.vertcat(theta_d, theta_dd, v, acc)
    else:
        rate = ca.vertcat(v, acc)
        series = (p.J_l2_kg_m2 * acc + p.T_c_l2_Nm * _smooth_sign(v, width)
                  + p.nu_l2_Nms_rad * v + gravity + parallel)
    losses = {"motor_viscous": p.nu_m_Nms_rad * (n * v) ** 2, "gearbox_loss": (c - 1) * torque * v,
              "gearbox_shaft_friction": shaft_loss, "link_friction": link_loss}
    return PlantOutput(rate, torque, v, theta_d, series, parallel, losses)


def rest_state(problem: Problem, topology: str, theta_rad: float, k_p, m_p, k_s) -> list[float]:
    """The plant at rest at θ (SEA: the spring holds gravity and the parallel spring)."""
    if not TOPOLOGY_SPECS[topology].series_spring:
        return [theta_rad, 0.0]
    hold = problem.Mgl_Nm * math.sin(theta_rad) + k_p * theta_rad - m_p
    return [theta_rad, 0.0, theta_rad + hold / k_s, 0.0]


def plant_springs(design: Design):
    """(k_p, m_p, k_s) of ``design`` as floats: m_p = k_p θ_nl [N·m], k_s = 1/c_s (0 without a series spring)."""
    k_p, m_p, c_s = (float(design.model_values()[name]) for name in ("k_p", "m_p", "c_s"))
    return k_p, m_p, (1.0 / c_s if c_s > 0 else 0.0)


def stored_energy(problem: Problem, topology: str, k_p, m_p, k_s, states: np.ndarray) -> np.ndarray:
    """Kinetic + spring + gravity energy of plant states (columns) [J], for the energy balance."""
    p = problem
    theta = states[0]
    j_motor = p.gear_ratio**2 * p.J_mt_kg_m2
    parallel = 0.5 * k_p * theta**2 - m_p * theta
    gravity = -p.Mgl_Nm * np.cos(theta)
    if TOPOLOGY_SPECS[topology].series_spring:
        theta_d, q, v = states[1], states[2], states[3]
        kinetic = 0.5 * p.J_l2_kg_m2 * theta_d**2 + 0.5 * (p.J_l1_kg_m2 + j_motor) * v**2
        return kinetic + 0.5 * k_s * (q - theta) ** 2 + parallel + gravity
    v = states[1]
    return 0.5 * (p.J_l_kg_m2 + j_motor) * v**2 + parallel + gravity


def open_loop(design: Design, problem, period_s: float, time_s, current_A, initial_state, duration_s: float,
              n_out: int = 257, speed_width_rad_s: float = DEFAULT_SPEED_WIDTH_RAD_S) -> dict:
    """The plant driven by a prescribed periodic current, no controller.

    ``current_A`` samples one period at ``time_s`` (in [0, period_s)); it is extended periodically and
    interpolated linearly. Integrates from ``initial_state`` at t = time_s[0] for ``duration_s`` and
    returns ``time_s`` and the plant ``states`` (rows θ, θ̇ [, q, q̇]) at ``n_out`` uniform times.
    Feeding it model.time_series' current checks forward against inverse dynamics without a controller.
    """
    problem = load_problem(problem)
    k_p, m_p, k_s = plant_springs(design)
    nx = 4 if TOPOLOGY_SPECS[design.topology].series_spring else 2
    samples_t = np.asarray(time_s, dtype=float)
    samples_i = np.asarray(current_A, dtype=float)
    if len(initial_state) != nx:
        raise SpringOptError(f"a {design.topology} plant has {nx} states, got {len(initial_state)}")
    grid = np.concatenate([samples_t[-1:] - period_s, samples_t, samples_t[:1] + period_s])
    values = np.concatenate([samples_i[-1:], samples_i, samples_i[:1]])
    table = ca.interpolant("current", "linear", [grid], values)
    x = ca.SX.sym("x", nx)
    t = ca.SX.sym("t")
    current = table(ca.fmod(t, period_s))
    out = plant(problem, design.topology, x, current, k_p, m_p, k_s, speed_width_rad_s)
    t0 = float(samples_t[0])
    times = t0 + np.linspace(0.0, duration_s, n_out)
    integrator = ca.integrator("open_loop", "cvodes", {"x": x, "t": t, "ode": out.state_rate}, t0, times[1:],
                               {"abstol": ABS_TOL, "reltol": REL_TOL, "max_num_steps": 200000})
    states = np.asarray(integrator(x0=list(initial_state))["xf"])
    return {"time_s": times, "states": np.hstack([np.asarray(initial_state, dtype=float)[:, None], states])}
