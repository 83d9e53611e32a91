"""Natural dynamics of the linearised actuators and the paper's tuning rules, eqs. (5)-(7), (11), (12).

Frequencies in rad/s, angles in rad, stiffnesses in N·m/rad. Friction and gearbox losses are neglected
(C = 1), as in the paper's linear analysis. The linearised gravity stiffness is K_g = Mgl cos θ_o.
"""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass

from ..errors import SpringOptError
from .checks import check_offset, check_spring_values
from .problem import Problem, load_problem


def gravity_stiffness(problem: Problem, offset_rad: float) -> float:
    """K_g = Mgl cos θ_o [N·m/rad]: the pendulum's linearised stiffness at the offset."""
    return problem.Mgl_Nm * math.cos(offset_rad)


def motor_side_inertia(problem: Problem) -> float:
    """n² J_mt + J_l1 [kg·m²]: what the link sees behind the series spring of an SEA."""
    return problem.gear_ratio**2 * problem.J_mt_kg_m2 + problem.J_l1_kg_m2


def _sqrt_or_none(value: float) -> float | None:
    return math.sqrt(value) if value > 0 else None


# --- PEA -------------------------------------------------------------------------------------------

def pea_system_resonance(problem: Problem, k_p: float, offset_rad: float) -> float | None:
    """ω_rs,PEA = √((k_p + Mgl cos θ_o) / (J_l + n² J_mt)), eq. (5); None if not oscillatory."""
    return _sqrt_or_none((k_p + gravity_stiffness(problem, offset_rad))
                         / (problem.J_l_kg_m2 + problem.gear_ratio**2 * problem.J_mt_kg_m2))


def pea_link_resonance(problem: Problem, k_p: float, offset_rad: float) -> float | None:
    """ω_rl,PEA = √((k_p + Mgl cos θ_o) / J_l), eq. (6)."""
    return _sqrt_or_none((k_p + gravity_stiffness(problem, offset_rad)) / problem.J_l_kg_m2)


def no_load_angle(problem: Problem, k_p: float, offset_rad: float) -> float:
    """θ_nl = θ_o + Mgl sin θ_o / k_p, eq. (7): the spring alone holds the pendulum at θ_o [rad]."""
    if k_p <= 0:
        raise SpringOptError("eq. (7) needs k_p > 0")
    return offset_rad + problem.Mgl_Nm * math.sin(offset_rad) / k_p


def k_p_for_system_resonance(problem: Problem, freq_rad_s: float, offset_rad: float) -> float | None:
    """k_p that puts ω_rs,PEA (eq. 5) at ``freq_rad_s``; None where no positive stiffness does."""
    k = freq_rad_s**2 * (problem.J_l_kg_m2 + problem.gear_ratio**2 * problem.J_mt_kg_m2) \
        - gravity_stiffness(problem, offset_rad)
    return k if k > 0 else None


def k_p_for_link_resonance(problem: Problem, freq_rad_s: float, offset_rad: float) -> float | None:
    """k_p that puts ω_rl,PEA (eq. 6) at ``freq_rad_s``; None where no positive stiffness does."""
    k = freq_rad_s**2 * problem.J_l_kg_m2 - gravity_stiffness(problem, offset_rad)
    return k if k > 0 else None


# --- SEA -------------------------------------------------------------------------------------------

def sea_antiresonance(problem: Problem, k_s: float, offset_rad: float, k_p: float = 0.0) -> float | None:
    """ω_a,SEA = √((k_s + Mgl cos θ_o) / J_l2), eq. (12) (k_p: the SPEA's parallel spring)."""
    return _sqrt_or_none((k_s + k_p + gravity_stiffness(problem, offset_rad)) / problem.J_l2_kg_m2)


def _quartic_roots(c4: float, c2: float, c0: float) -> tuple[float | None, float | None]:
    """The two ω > 0 with c4 ω⁴ + c2 ω² + c0 = 0 (c2 < 0 convention of eq. 11), ascending."""
    disc = c2 * c2 - 4 * c4 * c0
    if disc < 0:
        return None, None
    roots = sorted(((-c2 - math.sqrt(disc)) / (2 * c4), (-c2 + math.sqrt(disc)) / (2 * c4)))
    return tuple(_sqrt_or_none(r) for r in roots)


def sea_resonances(problem: Problem, k_s: float, offset_rad: float, k_p: float = 0.0):
    """(ω_r1, ω_r2) of the linearised two-inertia model, the poles of eq. (11).

    In gearbox-output coordinates: motor side J_q = n² J_mt + J_l1, link J_l2, spring k_s, gravity
    (and parallel spring) K = Mgl cos θ_o + k_p. Characteristic polynomial
    J_q J_l2 ω⁴ − (J_q (k_s + K) + J_l2 k_s) ω² + k_s K = 0.
    """
    j_q, j_2 = motor_side_inertia(problem), problem.J_l2_kg_m2
    k = gravity_stiffness(problem, offset_rad) + k_p
    return _quartic_roots(j_q * j_2, -(j_q * (k_s + k) + j_2 * k_s), k_s * k)


def sea_resonances_printed(problem: Problem, k_s: float, offset_rad: float):
    """(ω_r1, ω_r2) from the coefficients exactly as printed under eq. (11), which mix the gear-ratio
    factors (c_d4 = (n J_mt + J_l1) J_l2, c_d2 = −(n J_mt + J_l1)(K + k_s) − k_s J_l2 / n,
    c_d0 = k_s K / n). Shown beside ``sea_resonances`` where they differ; not used for design."""
    n, j_2 = problem.gear_ratio, problem.J_l2_kg_m2
    j_dr = n * problem.J_mt_kg_m2 + problem.J_l1_kg_m2
    k = gravity_stiffness(problem, offset_rad)
    return _quartic_roots(j_dr * j_2, -j_dr * (k + k_s) - k_s * j_2 / n, k_s * k / n)


def k_s_for_antiresonance(problem: Problem, freq_rad_s: float, offset_rad: float,
                          k_p: float = 0.0) -> float | None:
    """k_s that puts ω_a,SEA (eq. 12) at ``freq_rad_s``; None below the lowest reachable antiresonance."""
    k = freq_rad_s**2 * problem.J_l2_kg_m2 - gravity_stiffness(problem, offset_rad) - k_p
    return k if k > 0 else None


def k_s_for_resonance(problem: Problem, freq_rad_s: float, offset_rad: float,
                      k_p: float = 0.0) -> float | None:
    """k_s that puts one of the SEA resonances at ``freq_rad_s`` (the characteristic polynomial of
    ``sea_resonances`` is affine in k_s); None where no positive stiffness does."""
    j_q, j_2 = motor_side_inertia(problem), problem.J_l2_kg_m2
    k = gravity_stiffness(problem, offset_rad) + k_p
    w2 = freq_rad_s**2
    denominator = k - (j_q + j_2) * w2
    if denominator == 0:
        return None
    k_s = j_q * w2 * (k - j_2 * w2) / denominator
    return k_s if k_s > 0 else None


# --- all at once -------------------------------------------------------------------------------------

@dataclass(frozen=True)
class NaturalFrequencies:
    """Natural frequencies [rad/s] of the given springs at one offset; None where not applicable."""

    offset_rad: float
    k_p: float | None
    theta_nl_eq7_rad: float | None
    pea_system_resonance_rad_s: float | None
    pea_link_resonance_rad_s: float | None
    k_s: float | None
    sea_antiresonance_rad_s: float | None
    sea_resonance_1_rad_s: float | None
    sea_resonance_2_rad_s: float | None
    sea_resonance_1_printed_rad_s: float | None
    sea_resonance_2_printed_rad_s: float | None

    def to_dict(self) -> dict:
        out = asdict(self)
        out["offset_deg"] = math.degrees(out.pop("offset_rad"))
        theta = out.pop("theta_nl_eq7_rad")
        out["theta_nl_eq7_deg"] = None if theta is None else math.degrees(theta)
        return out


def natural_frequencies(offset_rad: float, *, problem=None, k_p: float | None = None,
                        k_s: float | None = None) -> NaturalFrequencies:
    """Every natural frequency of eqs. (5), (6), (11), (12) and the eq. (7) angle for the springs given,
    at the offset ``offset_rad`` [rad] (k_p, k_s [N·m/rad]; default problem ``beckerle2017``).

    With k_p only: the PEA; with k_s only: the SEA; with both: the SPEA (parallel spring in the link's
    stiffness). The rigid actuator (k_p = 0) has ω_rs, ω_rl of eqs. (5)-(6) with k_p = 0.
    """
    problem = load_problem(problem)
    offset_rad = check_offset(offset_rad)  # a number in the accepted ranges (model/checks.py), as the CLI's
    check_spring_values(k_p, k_s)
    kp = 0.0 if k_p is None else k_p
    series = k_s is not None
    r1, r2 = sea_resonances(problem, k_s, offset_rad, kp) if series else (None, None)
    p1, p2 = sea_resonances_printed(problem, k_s, offset_rad) if series and k_p is None else (None, None)
    return NaturalFrequencies(
        offset_rad=offset_rad,
        k_p=k_p,
        theta_nl_eq7_rad=no_load_angle(problem, kp, offset_rad) if kp > 0 else None,
        pea_system_resonance_rad_s=None if series else pea_system_resonance(problem, kp, offset_rad),
        pea_link_resonance_rad_s=None if series else pea_link_resonance(problem, kp, offset_rad),
        k_s=k_s,
        sea_antiresonance_rad_s=sea_antiresonance(problem, k_s, offset_rad, kp) if series else None,
        sea_resonance_1_rad_s=r1,
        sea_resonance_2_rad_s=r2,
        sea_resonance_1_printed_rad_s=p1,
        sea_resonance_2_printed_rad_s=p2,
    )
