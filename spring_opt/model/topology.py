"""Topologies and their design values, and the change to the model's design variables.

Users give k_p [N·m/rad], θ_nl [rad] and k_s [N·m/rad]. The model takes (k_p, m_p = k_p·θ_nl [N·m],
c_s = 1/k_s [rad/(N·m)]): see actuators.py for why.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from ..errors import SpringOptError, check_number
from .variables import Layout, layout


@dataclass(frozen=True)
class Topology:
    """What a topology is made of: the model variables (variables.VARIABLES) of its springs, a parallel
    spring (frame to link: k_p, m_p = k_p θ_nl) and/or a series spring (gearbox output to link:
    c_s = 1/k_s). Everything else that differs between topologies follows from these."""

    name: str
    variables: tuple[str, ...]

    @property
    def parallel_spring(self) -> bool:
        return "k_p" in self.variables

    @property
    def series_spring(self) -> bool:
        return "c_s" in self.variables

    @property
    def design_keys(self) -> tuple[str, ...]:
        """The design values a user gives (SI names; θ_nl in rad)."""
        return (("k_s",) if self.series_spring else ()) + (("k_p", "theta_nl_rad") if self.parallel_spring else ())

    def layout(self, gear: bool = False) -> Layout:
        """The design vector of a search of this topology (with the gear ratio as a variable: ``gear``)."""
        return layout(self.variables, gear)

    @property
    def springs(self) -> bool:
        return bool(self.variables)


#: Every known topology by name, in the order outputs list them: PEA and SEA (Fig. 1 of the paper),
#: SPEA (both springs, beyond the paper) and the rigid drive (no spring, the baseline). A name is valid
#: (``check_topology``) when it is here.
TOPOLOGY_SPECS = {t.name: t for t in (Topology("pea", ("k_p", "m_p")), Topology("sea", ("c_s",)),
                                      Topology("spea", ("k_p", "m_p", "c_s")), Topology("rigid", ()))}
#: The topologies designed when none are named: ``design()``'s and ``precompile()``'s default and the
#: CLI's ``all``. A topology added to TOPOLOGY_SPECS is not run by default until it is added here.
DEFAULT_TOPOLOGIES = ("pea", "sea", "spea", "rigid")

#: Below this k_p [N·m/rad] a parallel spring's no-load angle is not meaningful (it acts as a
#: constant torque m_p = k_p θ_nl).
K_P_NEGLIGIBLE = 1e-6


def check_topology(topology: str) -> str:
    if topology not in TOPOLOGY_SPECS:
        raise SpringOptError(f"unknown topology '{topology}' (choose from {', '.join(TOPOLOGY_SPECS)})")
    return topology


def check_topologies(topologies) -> tuple[str, ...]:
    """A topology name or a sequence of them, checked; at least one."""
    if isinstance(topologies, str):
        topologies = (topologies,)
    topologies = tuple(check_topology(t) for t in topologies)
    if not topologies:
        raise SpringOptError("no topology to design")
    return topologies


@dataclass(frozen=True)
class Design:
    """One actuator design: topology and spring values (SI; θ_nl in rad).

    ``k_s = inf`` is a rigid series link; ``theta_nl_rad`` is None where the parallel spring is absent
    or too soft for its no-load angle to mean anything (then ``preload_Nm`` = k_p θ_nl carries it).
    """

    topology: str
    k_p: float = 0.0
    theta_nl_rad: float | None = None
    k_s: float = math.inf
    preload_Nm: float | None = None

    def __post_init__(self):
        check_topology(self.topology)
        check_number(self.k_p, "k_p", "nonneg", "N·m/rad")
        check_number(self.k_s, "k_s", "nonneg", "N·m/rad", allow_inf=True)  # inf: a rigid series link
        if self.k_s == 0:
            raise SpringOptError("k_s must be positive (k_s = 0 disconnects the link)")
        if self.theta_nl_rad is not None:
            check_number(self.theta_nl_rad, "theta_nl")
        has_parallel = TOPOLOGY_SPECS[self.topology].parallel_spring
        has_series = TOPOLOGY_SPECS[self.topology].series_spring
        if not has_parallel and self.k_p != 0:
            raise SpringOptError(f"a {self.topology} design has no parallel spring (k_p given)")
        if not has_series and not math.isinf(self.k_s):
            raise SpringOptError(f"a {self.topology} design has no series spring (k_s given)")
        if has_series and math.isinf(self.k_s):
            raise SpringOptError(f"a {self.topology} design needs a finite k_s")
        if has_parallel and self.theta_nl_rad is None and self.preload_Nm is None and self.k_p > 0:
            raise SpringOptError(f"a {self.topology} design needs theta_nl with k_p")

    @classmethod
    def from_values(cls, topology: str, k_p=None, theta_nl_rad=None, k_s=None) -> Design:
        """A design from the values a user gives; says which one is missing or not wanted."""
        check_topology(topology)
        given = {"k_p": k_p, "theta_nl_rad": theta_nl_rad, "k_s": k_s}
        for key in TOPOLOGY_SPECS[topology].design_keys:
            if given[key] is None:
                label = "theta_nl" if key == "theta_nl_rad" else key
                raise SpringOptError(f"topology {topology} needs {label}")
        for key, value in given.items():
            if value is not None and key not in TOPOLOGY_SPECS[topology].design_keys:
                label = "theta_nl" if key == "theta_nl_rad" else key
                raise SpringOptError(f"topology {topology} takes no {label}")
        return cls(topology, k_p=0.0 if k_p is None else k_p, theta_nl_rad=theta_nl_rad,
                   k_s=math.inf if k_s is None else k_s)

    @classmethod
    def from_model_variables(cls, topology: str, variables: dict) -> Design:
        """Back from the model variables by name (k_p, m_p, c_s; others, such as the gear ratio, are
        not the springs'); θ_nl is None where k_p is negligible."""
        spec = TOPOLOGY_SPECS[topology]
        k_p = max(float(variables["k_p"]), 0.0) if spec.parallel_spring else 0.0
        theta_nl = variables["m_p"] / k_p if spec.parallel_spring and k_p > K_P_NEGLIGIBLE else None
        preload = float(variables["m_p"]) if spec.parallel_spring else None
        k_s = 1.0 / variables["c_s"] if spec.series_spring else math.inf
        return cls(topology, k_p=k_p, theta_nl_rad=theta_nl, k_s=k_s, preload_Nm=preload)

    def model_values(self) -> dict:
        """The model's variables by name: k_p [N·m/rad], m_p = k_p θ_nl [N·m], c_s = 1/k_s [rad/(N·m)]."""
        if self.theta_nl_rad is not None:
            m_p = self.k_p * self.theta_nl_rad
        else:
            m_p = self.preload_Nm or 0.0
        return {"k_p": self.k_p, "m_p": m_p, "c_s": 1.0 / self.k_s}

    def model_variables(self) -> np.ndarray:
        """The model's variables as the vector the model Functions take (variables.MODEL_VARIABLES)."""
        return layout().vector(self.model_values())

    def to_dict(self) -> dict:
        """JSON form with the keys of the topology (θ_nl in degrees, null when not meaningful)."""
        out = {}
        for key in TOPOLOGY_SPECS[self.topology].design_keys:
            if key == "theta_nl_rad":
                out["theta_nl_deg"] = None if self.theta_nl_rad is None else math.degrees(self.theta_nl_rad)
            else:
                out[key] = float(getattr(self, key))
        if TOPOLOGY_SPECS[self.topology].parallel_spring and self.theta_nl_rad is None:
            out["preload_Nm"] = self.preload_Nm or 0.0
        return out
