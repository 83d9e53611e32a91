"""Gearbox efficiency, eq. (3), and the DC motor, eqs. (1), (13) and (14), on CasADi symbols."""

from __future__ import annotations

from dataclasses import dataclass

from .actuators import GearboxOutput
from .problem import Problem


@dataclass(frozen=True)
class MotorState:
    """Electrical and mechanical state of the motor at one instant (symbols)."""

    mech_power: object   # P_mech = T_g q̇ at the gearbox output [W]
    speed: object        # θ̇_m [rad/s]
    current: object      # I [A]
    voltage: object      # U [V]
    elec_power: object   # P_elec = U I [W]


def drive(problem: Problem, out: GearboxOutput, ops, gear_ratio=None) -> MotorState:
    """Motor current, voltage and power that produce the gearbox output motion ``out``; ``gear_ratio``
    (a symbol when it is a design variable) replaces the problem's n."""
    p = problem
    n = p.gear_ratio if gear_ratio is None else gear_ratio
    mech_power = out.torque * out.speed
    # eq. (3): 1/η when the motor drives the load (power flows out of the gearbox), η otherwise.
    c = ops.switch_power(mech_power, 1.0 / p.eta_tr, p.eta_tr)
    # eq. (1): motor torque = motor-side inertia + reflected gearbox output torque.
    motor_torque = p.J_mt_kg_m2 * n * out.acceleration + c * out.torque / n
    speed = n * out.speed
    current = (motor_torque + p.nu_m_Nms_rad * speed) / p.k_t_Nm_A                    # eq. (13)
    # dI/dt with C held and the Coulomb steps excluded: the current's jumps store and return L·ΔI²/2
    # in the inductance, nothing over a period (docs/model.md).
    current_rate = (p.J_mt_kg_m2 * n * out.jerk + c * out.torque_rate / n
                    + p.nu_m_Nms_rad * n * out.acceleration) / p.k_t_Nm_A
    voltage = p.L_H * current_rate + p.R_ohm * current + p.k_t_Nm_A * speed            # eq. (13), k_b = k_t
    return MotorState(mech_power, speed, current, voltage, voltage * current)


def reversal_energy(problem: Problem, work, period_s, ops):
    """Energy [J] the motor delivers for gearbox-output work ``work`` done while the link stands at a
    reversal (actuators.reversal_work): W passes the gearbox like any other work, E_r = C·W with
    C = 1/η_tr for W > 0 and η_tr for W < 0 (eq. 3). The switch sees W as the mean power W/T over the
    period, so the smooth model's power width applies to it."""
    return ops.switch_power(work / period_s, 1.0 / problem.eta_tr, problem.eta_tr) * work
