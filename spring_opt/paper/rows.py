"""The verdict table: every number the paper reports beside the model's, as data.

A row is described once, by a spec: ``Value`` for a number the paper prints ("agrees" within a
tolerance of it, else "disagrees"), ``Statement`` for a statement whose cells its wording shapes (a
range, an ordering, a threshold). Each spec turns ``Facts`` (what the studies found, in one reading)
into a ``Row``. The specs themselves, in the table's order, are in ``specs.py``; the tolerances and
quoted values in ``data.py``.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass
from typing import NamedTuple

from ..model import natural
from ..model.problem import Problem
from .data import FIG2_STIFFNESSES, PAPER, paper, settings
from .studies import scan_freqs


@dataclass(frozen=True)
class Row:
    """One number of the paper beside the project's, in the table's reading (TABLE_READING); ``other``:
    the same row in the other reading (READINGS[1]). ``value`` is numeric where it can be (the test
    compares a fresh --quick run with the committed report within ``quick_tol``)."""

    key: str
    quantity: str
    where: str
    paper: str
    project: str
    value: float | None
    unit: str
    difference: str
    verdict: str          # agrees | partly | disagrees | paper inconsistent | derived
    reason: str
    quick_tol: float | None = None
    other: Row | None = None


def num(x, digits=3) -> str:
    """A number as the table prints it ("—" for None and non-finite)."""
    if x is None or (isinstance(x, float) and not math.isfinite(x)):
        return "—"
    return f"{x:.{digits}g}" if abs(x) < 1000 else f"{x:.0f}"


def rel(project: float, ref: float) -> str:
    return f"{project - ref:+.3g} ({(project - ref) / ref:+.1%})"


def optimum_text(row: dict, key: str, step: float) -> str:
    """An optimum of studies.optima_variants, or its flat range where it is a plateau."""
    lo, hi = row[f"{key}_flat"]
    return f"{lo:.2f}–{hi:.2f} (flat)" if hi - lo > 2.5 * step else f"{row[key]:.3f}"


def implied_stiffnesses(problem: Problem) -> dict:
    """The stiffnesses the paper's printed natural values imply (eqs. 7, 5, 6, 12 inverted)."""
    tuned = math.radians(paper("tuned_offset_deg"))
    return {
        "theta": problem.Mgl_Nm * math.sin(tuned) / (math.radians(paper("theta_nl_deg")) - tuned),
        "rs": natural.k_p_for_system_resonance(problem, paper("omega_rs"), tuned),
        "rl": natural.k_p_for_link_resonance(problem, paper("omega_rl"), tuned),
        "rs_exp": natural.k_p_for_system_resonance(problem, paper("omega_rs_exp"), tuned),
        "a_exp": natural.k_s_for_antiresonance(problem, paper("omega_a_exp"), 0.0),
    }


@dataclass(frozen=True)
class Facts:
    """What the rows read, for one reading: the Fig. 2 PEAs (``a``: k_p = 6, ``b``: the caption's 4.5),
    the Fig. 3 SEA, the experiment, Fig. 4, the threshold against frequency, the optima of Fig. 2's
    variants by label, the implied stiffnesses and the frequency scan's step."""

    problem: Problem
    a: dict
    b: dict
    sea: dict
    experiment: dict
    offsets: dict
    threshold_freq: dict
    optima: dict
    implied: dict
    step: float

    @classmethod
    def of(cls, problem: Problem, r: dict) -> Facts:
        a, b = (r["pea"][k] for k in FIG2_STIFFNESSES)
        scan = scan_freqs(settings(r["quick"]))
        return cls(problem, a, b, r["sea"], r["experiment"], r["offsets"], r["threshold_freq"],
                   {v["label"]: v for v in r["optima_variants"]}, implied_stiffnesses(problem), scan[1] - scan[0])

    @property
    def visc(self) -> dict:
        return self.optima["no viscous friction (ν_l1 = ν_l2 = 0)"]

    @property
    def free(self) -> dict:
        return self.optima["no friction at all"]

    @property
    def fixed(self) -> dict:
        """Fig. 4 (F) with k_p = 6."""
        return self.offsets["fixed"][self.a["k_p"]]


class Cells(NamedTuple):
    paper: str
    project: str
    value: float | None
    difference: str
    verdict: str
    reason: str


@dataclass(frozen=True)
class Value:
    """A number the paper prints (``quote``, its element ``index`` for a tuple) against the model's
    ``project``: "agrees" within ``tol`` of it (relative), else "disagrees", unless ``verdict``
    (facts, verdict) says otherwise."""

    key: str
    quantity: str
    quote: str
    project: Callable[[Facts], float]
    unit: str
    tol: float
    reason: Callable[[Facts], str]
    quick_tol: float | None = 1e-9
    index: int | None = None
    where: str | None = None
    verdict: Callable[[Facts, str], str] | None = None

    def row(self, f: Facts) -> Row:
        ref = paper(self.quote) if self.index is None else paper(self.quote)[self.index]
        project = self.project(f)
        verdict = "agrees" if abs(project - ref) <= self.tol * abs(ref) else "disagrees"
        if self.verdict is not None:
            verdict = self.verdict(f, verdict)
        return Row(self.key, self.quantity, self.where or PAPER[self.quote].where, num(ref, 3), num(project, 4),
                   project, self.unit, rel(project, ref), verdict, self.reason(f), self.quick_tol)


@dataclass(frozen=True)
class Statement:
    """A statement of the paper whose cells its wording shapes: ``cells(facts)`` gives them.
    ``quick_tol``: a number, or a function of the row's value."""

    key: str
    quantity: str
    where: str
    unit: str
    cells: Callable[[Facts], Cells]
    quick_tol: float | Callable[[float], float] | None = None

    def row(self, f: Facts) -> Row:
        c = self.cells(f)
        tol = self.quick_tol(c.value) if callable(self.quick_tol) else self.quick_tol
        return Row(self.key, self.quantity, self.where, c.paper, c.project, c.value, self.unit, c.difference,
                   c.verdict, c.reason, tol)
