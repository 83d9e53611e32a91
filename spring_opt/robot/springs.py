"""Biarticular parallel springs: one spring spanning two joints i, j (frame-free, link to link).

Geometry (issue 20, section 3): the spring's elongation is x = r_i q_i + r_j q_j − x_0 with signed lever
radii r_i, r_j [m]; its force is k_b x [N] (pulling where x > 0) and its torques on the joints are
τ_i = −k_b r_i x, τ_j = −k_b r_j x [N·m]: minus the gradient of its energy ½ k_b x². The model takes
(k_b, m_b = k_b x_0 [N]) as design variables, as it takes m_p = k_p θ_nl for the parallel spring: the
torques −r_i (k_b (r_i q_i + r_j q_j) − m_b) are then affine in the design. A ``unilateral`` spring is a
cable: its tension is max(k_b (r·q) − m_b, 0), smoothed in the smooth model (``tension``).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import casadi as ca
import numpy as np

from ..errors import SpringOptError, check_number
from ..model.variables import Variable

#: Default bounds (issue 20, section 8): k_b [N/m].
K_B_BOUNDS_N_M = (0.0, 1e5)

#: The biarticular spring's model variables, as model.variables.VARIABLES: unit and nominal scale.
BIARTICULAR_VARIABLES = {v.name: v for v in (
    Variable("k_b", "N/m", 1e3, "biarticular spring stiffness"),
    Variable("m_b", "N", 10.0, "biarticular spring preload k_b x_0"),
)}


@dataclass(frozen=True)
class Biarticular:
    """A biarticular parallel spring between ``joints = (i, j)`` with lever radii ``r_m = (r_i, r_j)``
    [m] (signed). ``k_b`` [N/m] and ``x0_m`` [m] are design variables where None, fixed where given.
    ``unilateral``: a cable that only pulls. ``name`` names its design variables (default "i_j")."""

    joints: tuple[str, str]
    k_b: float | None = None
    r_m: tuple[float, float] = (0.0, 0.0)
    x0_m: float | None = None
    unilateral: bool = False
    name: str | None = None

    def __post_init__(self):
        joints = tuple(self.joints)
        if len(joints) != 2 or not all(isinstance(j, str) for j in joints):
            raise SpringOptError(f"a biarticular spring needs two joint names, got {self.joints!r}")
        if joints[0] == joints[1]:
            raise SpringOptError(f"a biarticular spring spans two different joints, got {joints[0]!r} twice")
        r_m = tuple(self.r_m) if isinstance(self.r_m, list | tuple | np.ndarray) else ()
        if len(r_m) != 2:
            raise SpringOptError(f"r_m must be two lever radii [r_i, r_j] in m, got {self.r_m!r}")
        r_m = tuple(check_number(r, "r_m", unit="m") for r in r_m)
        if r_m[0] == 0 or r_m[1] == 0:
            raise SpringOptError(f"r_m must be non-zero at both joints (else the spring is monoarticular), got {r_m}")
        if self.k_b is not None:
            check_number(self.k_b, "k_b", "nonneg", "N/m")
        if self.x0_m is not None:
            check_number(self.x0_m, "x0_m", unit="m")
        if not isinstance(self.unilateral, bool):
            raise SpringOptError(f"unilateral must be True or False, got {self.unilateral!r}")
        object.__setattr__(self, "joints", joints)
        object.__setattr__(self, "r_m", r_m)
        object.__setattr__(self, "name", self.name or f"{joints[0]}_{joints[1]}")

    @property
    def x0_bounds_m(self) -> tuple[float, float]:
        """Default bounds of x_0 [m]: ±(|r_i| + |r_j|)·π, the elongation range over ±π at both joints."""
        reach = (abs(self.r_m[0]) + abs(self.r_m[1])) * math.pi
        return (-reach, reach)

    @property
    def k_b_bounds_N_m(self) -> tuple[float, float]:
        return K_B_BOUNDS_N_M

    @property
    def free(self) -> bool:
        """Whether any of its values is a design variable."""
        return self.k_b is None or self.x0_m is None

    def with_values(self, k_b: float, x0_m: float | None) -> Biarticular:
        """This spring with k_b [N/m] and x0_m [m] filled in (x0_m None where k_b is negligible)."""
        return Biarticular(self.joints, k_b=k_b, r_m=self.r_m, x0_m=x0_m, unilateral=self.unilateral, name=self.name)

    @classmethod
    def from_model_values(cls, spring: Biarticular, k_b: float, m_b: float) -> Biarticular:
        """Back from the model variables (k_b [N/m], m_b = k_b x_0 [N])."""
        k_b = max(float(k_b), 0.0)
        return spring.with_values(k_b, m_b / k_b if k_b > 1e-9 else 0.0)

    def model_values(self) -> dict:
        """{"k_b": k_b [N/m], "m_b": k_b x_0 [N]}; values not given count as 0."""
        k_b = self.k_b or 0.0
        return {"k_b": k_b, "m_b": k_b * (self.x0_m or 0.0)}

    def to_dict(self) -> dict:
        return {"name": self.name, "joints": list(self.joints), "r_m": list(self.r_m), "k_b_N_m": self.k_b,
                "x0_m": self.x0_m, "unilateral": self.unilateral}


def tension(spring: Biarticular, stretch_force, ops, force_width=None):
    """The spring's force [N] from k_b (r·q) − m_b: as it is for a bilateral spring; for a cable
    max(·, 0), exact in the exact model and (f + √(f² + w²))/2 with width ``force_width`` [N] in the
    smooth one (model/nonsmooth.py's positive part, on a force)."""
    if not spring.unilateral:
        return stretch_force
    if ops.smooth:
        return 0.5 * (stretch_force + ca.sqrt(stretch_force**2 + force_width**2))
    return ca.fmax(stretch_force, 0)


def biarticular_torques(springs, joints: tuple[str, ...], q, values: list, ops, force_width=None) -> list:
    """The load each joint's actuator carries from the biarticular springs [N·m], one entry per joint
    (``joints`` order): −τ_i = r_i · force, force = tension(k_b (r_i q_i + r_j q_j) − m_b).
    ``values``: (k_b, m_b) symbols per spring; ``q``: the joint angles (list, ``joints`` order)."""
    loads = [0] * len(joints)
    for spring, (k_b, m_b) in zip(springs, values, strict=True):
        i, j = joints.index(spring.joints[0]), joints.index(spring.joints[1])
        r_i, r_j = spring.r_m
        force = tension(spring, k_b * (r_i * q[i] + r_j * q[j]) - m_b, ops, force_width)
        loads[i] = loads[i] + r_i * force
        loads[j] = loads[j] + r_j * force
    return loads


def spring_energy(spring: Biarticular, q_i: float, q_j: float, k_b: float, m_b: float) -> float:
    """Potential energy [J] of the spring at joint angles q_i, q_j: ½ k_b x² with k_b x = k_b (r·q) − m_b
    (for a cable, of the stretched part only). For tests of the torques (minus its gradient)."""
    if k_b <= 0:
        return 0.0
    force = k_b * (spring.r_m[0] * q_i + spring.r_m[1] * q_j) - m_b
    if spring.unilateral:
        force = max(force, 0.0)
    return 0.5 * force**2 / k_b
