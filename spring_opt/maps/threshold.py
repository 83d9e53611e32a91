"""The offset above which a PEA uses less energy than an SEA, for one frequency and amplitude.

Two answers: both actuators optimal (``optimise.design``), and both tuned by the paper's rules (PEA at
system resonance, eq. 5, with the eq. (7) angle; SEA at antiresonance, eq. 12). Each is a root of
the difference d(θ_o) = E_PEA(θ_o) − E_SEA(θ_o): a scan over the offset range brackets the sign
changes, and Brent's method (scipy.optimize.brentq) finds each root to ``xtol``. The arguments are
radians; the scan and its record (``Threshold``, ``Crossing``) run in degrees, the unit of the files
and of the paper's curves, on the degrees the files write (``map_store.file_degrees``). The paper reports
PEA better above about 36° (its Fig. 5 experiment); the tool prints its answers beside that number.

``compare`` is the one sign-change routine (a ``Comparison`` of ``Crossing``s): ``pea_sea_threshold``
uses it through ``scan``, and so does the paper reproduction (spring_opt.paper), on its own offsets
and on sampled curves.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from ..errors import SpringOptError, check_number
from ..model.problem import load_problem
from ..optimise.objectives import OBJECTIVES, check_objective
from .map_store import file_degrees

#: The paper's threshold: PEA uses less energy than SEA above about this offset [deg].
PAPER_THRESHOLD_DEG = 36.0
#: Offset scan step for the optimal designs [deg] (the rules are cheap: a finer scan).
SCAN_STEP_DEG = 5.0
RULE_SCAN_STEP_DEG = 0.5
#: Root tolerance [deg].
XTOL_DEG = 1e-3
#: The amplitude and offset range searched without them: the paper's 15°, and 0-90° [rad].
DEFAULT_AMPLITUDE_RAD = math.radians(15.0)
DEFAULT_OFFSET_RANGE_RAD = (0.0, math.radians(90.0))


@dataclass(frozen=True)
class Crossing:
    """A sign change of E_PEA − E_SEA at ``offset_deg``; ``pea_better_above``: PEA wins just above it."""

    offset_deg: float
    pea_better_above: bool

    def to_dict(self) -> dict:
        return {"offset_deg": self.offset_deg, "pea_better_above": self.pea_better_above}


@dataclass(frozen=True)
class Comparison:
    """E_PEA against E_SEA over sampled offsets: every sign change of the difference, and whether the
    PEA wins at the last offset compared (None: no offset could be compared)."""

    crossings: tuple[Crossing, ...]
    pea_at_top: bool | None

    @property
    def threshold_deg(self) -> float | None:
        """The last crossing if the PEA is better above it, else None."""
        last = self.crossings[-1] if self.crossings else None
        return last.offset_deg if last is not None and last.pea_better_above else None

    @property
    def regime(self) -> str:
        """"crossing" (the PEA better above the last crossing), "sea_everywhere" (the SEA better above
        it, or throughout), "pea_everywhere", or "undefined" (nothing compared)."""
        if self.crossings:
            return "crossing" if self.crossings[-1].pea_better_above else "sea_everywhere"
        if self.pea_at_top is None:
            return "undefined"
        return "pea_everywhere" if self.pea_at_top else "sea_everywhere"

    def text(self) -> str:
        if self.regime == "crossing":
            extra = (f" (also {', '.join(f'{c.offset_deg:.1f}' for c in self.crossings[:-1])}°)"
                     if len(self.crossings) > 1 else "")
            return f"{self.threshold_deg:.1f}°{extra}"
        return {"pea_everywhere": "none: PEA better throughout",
                "sea_everywhere": "none: SEA better throughout"}.get(self.regime, self.regime)

    def value_for_frequency_search(self, hi: float) -> float:
        """0 where the PEA wins everywhere, ``hi`` where the SEA does: monotone surrogate in ω."""
        if self.regime == "crossing":
            return self.threshold_deg
        return 0.0 if self.regime == "pea_everywhere" else hi


def compare(offsets, diff, root=None) -> Comparison:
    """The sign changes of ``diff`` = E_PEA − E_SEA sampled at ``offsets`` [deg], each located by
    ``root(lo, hi)`` (e.g. Brent's method on the bracket) or, without it, by linear interpolation.
    Pairs with a non-finite member are skipped; a zero on a sample counts where its neighbours differ
    in sign. The one routine every threshold of the package goes through."""
    offsets = np.asarray(offsets, float)
    diff = np.asarray(diff, float)
    crossings = []
    for i in range(len(diff) - 1):
        d0, d1 = diff[i], diff[i + 1]
        if not (np.isfinite(d0) and np.isfinite(d1)):
            continue
        if d0 == 0.0 and i > 0 and diff[i - 1] * d1 < 0:  # a root on a scan point
            crossings.append(Crossing(float(offsets[i]), bool(d1 < 0)))
        elif d0 * d1 < 0:
            lo, hi = offsets[i], offsets[i + 1]
            at = root(lo, hi) if root is not None else lo - d0 * (hi - lo) / (d1 - d0)
            crossings.append(Crossing(float(at), bool(d1 < 0)))
    finite = diff[np.isfinite(diff)]
    return Comparison(tuple(crossings), bool(finite[-1] < 0) if finite.size else None)


def compare_curves(offsets, e_pea, e_sea, root=None) -> Comparison:
    """``compare`` of two sampled curves."""
    return compare(offsets, np.asarray(e_pea, float) - np.asarray(e_sea, float), root)


def scan(energies, offsets, xtol: float) -> tuple[list, Comparison]:
    """``energies(offset_deg)`` -> (E_PEA, E_SEA) (None where a design does not exist) at ``offsets``,
    and their Comparison, every crossing refined by Brent's method to ``xtol`` [deg]."""
    from scipy.optimize import brentq

    pairs = [energies(float(o)) for o in offsets]
    diff = np.array([np.nan if a is None or b is None else a - b for a, b in pairs])

    def f(o):
        a, b = energies(float(o))
        if a is None or b is None:
            raise SpringOptError(f"no design at offset {o:g} deg")  # not reached in a bracket
        return a - b

    return pairs, compare(offsets, diff, lambda lo, hi: brentq(f, lo, hi, xtol=xtol))


@dataclass(frozen=True)
class Threshold:
    """One answer (optimal designs or the paper's rules) over the offset range."""

    method: str                         # "optimal" or "rules"
    threshold_deg: float | None         # PEA better from here to the top of the range; None if not so
    crossings: tuple[Crossing, ...]
    verdict: str                        # "crossing", "pea_everywhere", "sea_everywhere", "undefined", "mixed"
    message: str
    scan_offsets_deg: tuple[float, ...]
    scan_pea: tuple[float | None, ...]  # the objective's metric at the scan offsets (None: no rule there)
    scan_sea: tuple[float | None, ...]

    @property
    def threshold_rad(self) -> float | None:
        """``threshold_deg`` in radians."""
        return None if self.threshold_deg is None else math.radians(self.threshold_deg)

    def to_dict(self) -> dict:
        return {"method": self.method, "threshold_deg": self.threshold_deg,
                "crossings": [c.to_dict() for c in self.crossings], "verdict": self.verdict,
                "message": self.message,
                "scan": {"offset_deg": list(self.scan_offsets_deg), "pea": list(self.scan_pea),
                         "sea": list(self.scan_sea)}}


@dataclass(frozen=True)
class ThresholdStudy:
    problem: str
    objective: str
    freq_rad_s: float
    amplitude_rad: float
    offset_range_rad: tuple[float, float]
    optimal: Threshold
    rules: Threshold
    paper_deg: float = PAPER_THRESHOLD_DEG
    model: dict = field(default_factory=dict)  # Problem.model_dict(): the model reading

    def to_dict(self) -> dict:
        return {"problem": self.problem, "model": self.model, "objective": self.objective,
                "metric": OBJECTIVES[self.objective].metric,
                "freq_rad_s": self.freq_rad_s, "amplitude_deg": file_degrees(self.amplitude_rad),
                "offset_range_deg": [file_degrees(v) for v in self.offset_range_rad], "optimal": self.optimal.to_dict(),
                "rules": self.rules.to_dict(), "paper_threshold_deg": self.paper_deg}


def optimal_energies(task, problem, objective: str = "energy_elec", bounds=None,
                     sea_problem=None) -> tuple[float, float]:
    """(E_PEA, E_SEA) of the optimal designs (``optimise.design``) for one task; the SEA on
    ``sea_problem`` where it is another problem (an assumption changed for the SEA alone)."""
    from ..optimise.design import design

    if sea_problem is None or sea_problem == problem:
        study = design(task, problem=problem, topologies=("pea", "sea"), objective=objective, bounds=bounds)
        return float(study.designs["pea"].fun), float(study.designs["sea"].fun)
    return (float(design(task, problem=problem, topologies=("pea",), objective=objective, bounds=bounds).designs["pea"].fun),
            float(design(task, problem=sea_problem, topologies=("sea",), objective=objective, bounds=bounds).designs["sea"].fun))


def _energies(kind: str, problem, objective: str, freq: float, amplitude_rad: float, bounds):
    """offset [deg] -> (E_PEA, E_SEA) of the optimal designs or of the paper's rules (None: no rule)."""
    from ..model.period import evaluate
    from ..model.trajectory import Trajectory
    from ..optimise.starts import tuning_rule_designs

    metric = OBJECTIVES[objective].metric
    cache = {}

    def energies(offset_deg: float):
        if offset_deg not in cache:
            task = Trajectory.sinusoid(math.radians(offset_deg), amplitude_rad, freq)
            if kind == "optimal":
                cache[offset_deg] = optimal_energies(task, problem, objective, bounds)
            else:
                rules = tuning_rule_designs(task, problem)
                cache[offset_deg] = tuple(None if rules[t] is None else
                                          evaluate(rules[t], task, problem=problem).metrics[metric]
                                          for t in ("pea", "sea"))
        return cache[offset_deg]

    return energies


def _solve(kind: str, energies, lo: float, hi: float, step: float, xtol: float) -> Threshold:
    n = max(7, int(math.ceil((hi - lo) / step)) + 1)
    offsets = np.linspace(lo, hi, n)
    pairs, comparison = scan(energies, offsets, xtol)
    crossings = list(comparison.crossings)
    diff = np.array([np.nan if a is None or b is None else a - b for a, b in pairs])
    finite = diff[np.isfinite(diff)]
    label = "optimal PEA and SEA" if kind == "optimal" else "PEA and SEA tuned by the paper's rules"
    undefined = ""
    if finite.size < n:
        defined = offsets[np.isfinite(diff)]
        undefined = (" (a rule asks for a non-positive stiffness, or one outside the accepted ranges, at some "
                     f"offsets; compared over {defined.min():g}-{defined.max():g} deg)" if defined.size else "")
    if finite.size == 0:
        verdict, threshold, message = "undefined", None, f"{label}: no rule design in {lo:g}-{hi:g} deg"
    elif finite.size == 1:  # one offset compared: nothing to say of a range, no threshold
        at = float(offsets[np.isfinite(diff)][0])
        verdict, threshold = "undefined", None
        message = (f"{label}: compared at {at:g} deg only (a rule asks for a non-positive stiffness at every "
                   f"other offset of {lo:g}-{hi:g} deg), where {'PEA' if finite[0] < 0 else 'SEA'} uses less; "
                   "no threshold")
    elif not crossings:
        pea = bool(finite[-1] < 0)
        verdict = "pea_everywhere" if pea else "sea_everywhere"
        threshold = None
        message = (f"{label}: no crossing in {lo:g}-{hi:g} deg; "
                   f"{'PEA' if pea else 'SEA'} uses less {'wherever compared' if undefined else 'throughout'}"
                   f"{undefined}")
    else:
        threshold = crossings[-1].offset_deg if crossings[-1].pea_better_above else None
        verdict = "crossing" if len(crossings) == 1 and threshold is not None else "mixed"
        where = ", ".join(f"{c.offset_deg:.2f} deg ({'PEA' if c.pea_better_above else 'SEA'} better above)"
                          for c in crossings)
        message = (f"{label}: PEA uses less above {threshold:.2f} deg{undefined}" if verdict == "crossing"
                   else f"{label}: crossings at {where}{undefined}")
    pea = tuple(None if a is None else float(a) for a, _ in pairs)
    sea = tuple(None if b is None else float(b) for _, b in pairs)
    return Threshold(kind, threshold, tuple(crossings), verdict, message,
                     tuple(float(o) for o in offsets), pea, sea)


def pea_sea_threshold(freq_rad_s: float, *, amplitude_rad: float = DEFAULT_AMPLITUDE_RAD,
                      offset_range_rad=DEFAULT_OFFSET_RANGE_RAD, problem=None, objective: str = "energy_elec",
                      bounds=None, step_rad: float = math.radians(SCAN_STEP_DEG),
                      xtol_rad: float = math.radians(XTOL_DEG)) -> ThresholdStudy:
    """The offset above which PEA uses less than SEA (``objective``), both optimal and both by the
    paper's rules, over ``offset_range_rad`` [rad] at ``amplitude_rad`` [rad] and ``freq_rad_s``
    [rad/s]: the optimal designs scanned every ``step_rad``, the rules every 0.5° at most, each crossing
    to ``xtol_rad`` (the scan runs in degrees, module doc)."""
    problem = load_problem(problem)
    check_objective(objective)
    check_number(freq_rad_s, "frequency", "positive")
    check_number(amplitude_rad, "amplitude", "nonneg")
    lo_rad, hi_rad = (float(v) for v in offset_range_rad)
    if not (math.isfinite(lo_rad) and math.isfinite(hi_rad) and lo_rad < hi_rad):
        raise SpringOptError(f"offset range must be finite with LO < HI, got {lo_rad:g}:{hi_rad:g} rad")
    if not step_rad > 0:
        raise SpringOptError("step must be positive")
    lo, hi, step_deg, xtol_deg = (file_degrees(v) for v in (lo_rad, hi_rad, step_rad, xtol_rad))
    optimal = _solve("optimal", _energies("optimal", problem, objective, freq_rad_s, amplitude_rad, bounds),
                     lo, hi, step_deg, xtol_deg)
    rules = _solve("rules", _energies("rules", problem, objective, freq_rad_s, amplitude_rad, bounds),
                   lo, hi, min(step_deg, RULE_SCAN_STEP_DEG), xtol_deg)
    return ThresholdStudy(problem.name, objective, float(freq_rad_s), float(amplitude_rad), (lo_rad, hi_rad),
                          optimal, rules, model=problem.model_dict())
