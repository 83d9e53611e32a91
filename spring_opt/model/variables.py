"""The model's design variables by name, and the layout of the vector a search moves.

The model takes its springs as (k_p, m_p = k_p θ_nl, c_s = 1/k_s): the gearbox torque is affine in
(k_p, m_p), the motor angle in c_s, a stiff series spring is c_s → 0 and a constant-torque parallel
spring k_p → 0 at finite m_p (actuators.py). The gear ratio n joins them when a search optimises it.

``VARIABLES`` says what each one is (unit, nominal scale for the NLP); a ``Layout`` is the vector of one
search: every model variable in the order of ``VARIABLES`` (a topology's absent ones held at 0, so one
vector serves every topology and the PEA's and SEA's optima combine into the SPEA's starts), plus the
gear ratio last where it is a design variable. Everything that slices, measures or scales a design
vector asks its layout; the compile cache's identity of a Function includes it (``Layout.key``).
"""

from __future__ import annotations

import functools
from dataclasses import dataclass

import casadi as ca
import numpy as np


@dataclass(frozen=True)
class Variable:
    """One design variable of the model: its unit and its nominal scale (the NLP's variables are the
    values divided by it, rockit/do-mpc style)."""

    name: str
    unit: str
    scale: float
    meaning: str


#: The model's spring variables, in the order of every design vector, then the gear ratio.
VARIABLES = {v.name: v for v in (
    Variable("k_p", "N·m/rad", 10.0, "parallel spring stiffness"),
    Variable("m_p", "N·m", 1.0, "parallel spring preload k_p θ_nl"),
    Variable("c_s", "rad/(N·m)", 0.1, "series spring compliance 1/k_s"),
    Variable("gear_ratio", "1", 100.0, "gear ratio n (motor turns per link turn)"),
)}
#: The variables every model Function takes (the gear ratio only where a layout adds it).
MODEL_VARIABLES = tuple(name for name in VARIABLES if name != "gear_ratio")


@dataclass(frozen=True)
class Layout:
    """The design vector of one search: ``names`` in order, of which ``present`` are the topology's own
    (the others are held at 0 and folded away in the expressions)."""

    names: tuple[str, ...]
    present: frozenset

    @property
    def size(self) -> int:
        return len(self.names)

    def __contains__(self, name: str) -> bool:
        return name in self.present

    def index(self, name: str) -> int:
        """Position of variable ``name`` in the vector."""
        return self.names.index(name)

    @property
    def gear(self) -> bool:
        """Whether the gear ratio is a design variable (fixed or free)."""
        return "gear_ratio" in self.names

    @functools.cached_property
    def scales(self) -> np.ndarray:
        """Nominal scale of each entry (VARIABLES)."""
        return np.array([VARIABLES[name].scale for name in self.names])

    @property
    def key(self) -> tuple:
        """What the layout is, for the compile cache's identity of a Function built on it."""
        return (self.names, tuple(sorted(self.present)))

    def vector(self, values: dict | None = None, **named) -> np.ndarray:
        """The vector with the named values, 0 elsewhere (names not in the layout are refused)."""
        values = {**(values or {}), **named}
        unknown = set(values) - set(self.names)
        if unknown:
            raise KeyError(f"not variables of this layout: {', '.join(sorted(unknown))}")
        return np.array([float(values.get(name, 0.0)) for name in self.names])

    def columns(self, **rows) -> np.ndarray:
        """Design vectors as columns (size × M) with the named rows (each M long), 0 elsewhere."""
        m = len(next(iter(rows.values())))
        out = np.zeros((self.size, m))
        for name, row in rows.items():
            out[self.index(name)] = row
        return out

    def values(self, x) -> dict:
        """``x`` by name."""
        return dict(zip(self.names, np.asarray(x, float), strict=True))

    def symbols(self, x) -> dict:
        """Entries of a symbolic vector by name, the absent variables as the constant 0 (which CasADi
        folds away)."""
        held = ca.vertcat(*[x[i] if name in self.present else 0 for i, name in enumerate(self.names)])
        return {name: held[i] for i, name in enumerate(self.names)}

    def model_part(self, x) -> np.ndarray:
        """The entries of MODEL_VARIABLES (what the model Functions take), without the gear ratio."""
        return np.asarray(x, float)[..., :len(MODEL_VARIABLES)]


@functools.cache
def layout(present: tuple[str, ...] = MODEL_VARIABLES, gear: bool = False) -> Layout:
    """The layout with the model variables ``present`` (a topology's, topology.Topology.variables) and,
    with ``gear``, the gear ratio as a last variable."""
    names = MODEL_VARIABLES + (("gear_ratio",) if gear else ())
    return Layout(names, frozenset(present) | ({"gear_ratio"} if gear else set()))
