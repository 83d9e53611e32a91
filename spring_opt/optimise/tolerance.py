"""Spring tolerance as a design option: the springs a builder can buy are made to ± a few per cent.

A ``Tolerance`` says how far a built spring may be from its nominal value: every stiffness of the
topology (k_p, k_s) anywhere in k·(1 ± ``spring_rel``), the no-load angle θ_nl anywhere in
θ_nl ± ``preload_rad``. The *band* of a nominal design is that box. A robust design minimises the
band's worst case (``objective="worst"``) or its mean over a uniform distribution of each value in its
interval (``objective="mean"``) of the exact objective, over the nominal springs.

The band's values (``band_values``), all on the exact model (``Case.values``, one batched call):
  * SEA (k_s alone): the interval [k_lo, k_hi] in k_s, at both ends, at ``SEA_SAMPLES`` evenly spaced
    points and at both sides of every motor-reversal kink inside it (polish._reversal_kinks: the c_s at
    which the energy has its V-shaped notches, found in closed form). On each smooth piece between
    kinks the energy is convex in these tests, so its maximum over the interval is at an end or a kink;
    the evenly spaced points are for the mean (trapezoid rule over all the nodes) and a safeguard.
  * PEA (k_p, θ_nl): the tensor grid of ``PEA_SAMPLES`` points per interval (both ends included: the
    box's corners are in it), one θ_nl without a preload tolerance. The energy is a smooth quadratic-like
    function of (k_p, m_p) there, so its maximum over the box is at a corner where it is convex
    (tests/test_tolerance.py checks the worst against a dense grid). The mean: the tensor trapezoid
    rule. A constant-torque PEA (k_p ≈ 0, θ_nl undefined) varies its preload torque m_p by ± spring_rel.
  * SPEA: the (k_p, θ_nl) grid of ``SPEA_PARALLEL_SAMPLES`` a side, each with the SEA's k_s nodes and
    the reversal kinks at its own (k_p, m_p).
Band points are not clipped to the search's bounds: a built spring is what it is.

The robust search (``robust_design``) starts from the nominal optimum. SEA: a scan of the nominal
log k_s over ± ``SCAN_WIDTH`` band widths, with the nominal values that put a band end on a kink as
candidates, then a 1-D bracketing refinement. PEA and SPEA: a compass search over (log k_p, θ_nl
[, log k_s]). Every trial's band goes into one exact batch.
"""

from __future__ import annotations

import functools
import math
from dataclasses import dataclass, field

import numpy as np

from ..errors import SpringOptError, check_number
from ..model.topology import K_P_NEGLIGIBLE, TOPOLOGY_SPECS, Design
from .case import Case
from .polish import _kink_compliances, _reversal_kinks

#: Tolerance objectives: what the band is summarised by.
TOLERANCE_OBJECTIVES = ("worst", "mean")
#: Evenly spaced k_s nodes of an SEA band (ends included), beside its kinks.
SEA_SAMPLES = 17
#: Nodes per interval of a PEA band (ends included), 2-D with a preload tolerance.
PEA_SAMPLES_1D = 9
PEA_SAMPLES_2D = 5
#: SPEA: nodes per parallel interval (ends included) and k_s nodes per parallel node.
SPEA_PARALLEL_SAMPLES = 3
SPEA_SERIES_SAMPLES = 9
#: SEA scan of the nominal k_s: points, over ± SCAN_WIDTH band half-widths (log).
SCAN_POINTS = 41
SCAN_WIDTH = 3.0
#: The searches stop when the step is below this (relative in k, rad in θ_nl).
STEP_RTOL = 1e-5
MAX_ITERATIONS = 80


@dataclass(frozen=True)
class Tolerance:
    """Manufacturing tolerance of the springs: k·(1 ± ``spring_rel``) for every stiffness of a topology
    and θ_nl ± ``preload_rad`` [rad]; the robust design minimises the band's ``objective`` ("worst" or
    "mean") of the objective."""

    spring_rel: float = 0.05
    preload_rad: float = 0.0
    objective: str = "worst"

    def __post_init__(self):
        check_number(self.spring_rel, "spring tolerance", "nonneg")
        check_number(self.preload_rad, "preload tolerance", "nonneg")
        if self.spring_rel >= 0.5:
            raise SpringOptError(f"spring tolerance must be below 50 %, got {100 * self.spring_rel:g} %")
        if self.objective not in TOLERANCE_OBJECTIVES:
            raise SpringOptError(f"unknown tolerance objective '{self.objective}' "
                                 f"(choose from {', '.join(TOLERANCE_OBJECTIVES)})")

    @property
    def active(self) -> bool:
        """Whether any value has a tolerance (without one the robust design is the nominal)."""
        return self.spring_rel > 0 or self.preload_rad > 0

    @property
    def significant_digits(self) -> int:
        """Digits a spring value is worth printing at this tolerance: one more than the tolerance's first
        (±10 %: 2, ±5 % and ±1 %: 3, finer: 4)."""
        if self.spring_rel <= 0:
            return 4
        return int(min(4, max(2, math.ceil(-math.log10(self.spring_rel)) + 1)))

    def to_dict(self) -> dict:
        """Degrees at the edge."""
        return {"spring_rel": self.spring_rel, "preload_deg": math.degrees(self.preload_rad),
                "objective": self.objective}

    @classmethod
    def from_dict(cls, data: dict) -> Tolerance:
        return cls(float(data["spring_rel"]), math.radians(float(data["preload_deg"])), str(data["objective"]))


def check_tolerance(tolerance) -> Tolerance | None:
    """``tolerance`` if it is None or a Tolerance; a one-line error otherwise."""
    if tolerance is not None and not isinstance(tolerance, Tolerance):
        raise SpringOptError(f"tolerance must be an optimise.tolerance.Tolerance, got {type(tolerance).__name__}")
    return tolerance


@dataclass(frozen=True)
class ToleranceResult:
    """A robust design's band: its ``worst`` and ``mean`` exact objective, the band's values, and the
    nominal optimum's own band beside it (what the robust choice buys)."""

    tolerance: Tolerance
    worst: float
    mean: float
    band: dict                  # "k_p" | "theta_nl_rad" | "k_s" | "preload_Nm" -> (low, high)
    nominal_design: Design
    nominal_fun: float          # the nominal optimum's objective
    nominal_worst: float
    nominal_mean: float
    points: int = 0             # band points of the robust design
    evaluations: int = field(default=0, compare=False)  # exact points the search evaluated

    @property
    def value(self) -> float:
        """What the robust design minimises: the band's worst or mean."""
        return self.worst if self.tolerance.objective == "worst" else self.mean

    @property
    def nominal_value(self) -> float:
        """The same for the nominal optimum."""
        return self.nominal_worst if self.tolerance.objective == "worst" else self.nominal_mean

    def to_dict(self) -> dict:
        band = {("theta_nl_deg" if k == "theta_nl_rad" else k): [math.degrees(v) if k == "theta_nl_rad" else v
                                                                for v in lo_hi]
                for k, lo_hi in self.band.items()}
        return {**self.tolerance.to_dict(), "worst": _finite(self.worst), "mean": _finite(self.mean),
                "band": band, "band_points": self.points,
                "nominal": {"design": self.nominal_design.to_dict(), "value": _finite(self.nominal_fun),
                            "worst": _finite(self.nominal_worst), "mean": _finite(self.nominal_mean)},
                "evaluations": self.evaluations}


def _finite(value: float):
    return float(value) if math.isfinite(value) else None


# --- the band ------------------------------------------------------------------------------------------

def _trapezoid_weights(nodes: np.ndarray) -> np.ndarray:
    """Weights of the trapezoid rule on sorted ``nodes`` for the mean over [nodes[0], nodes[-1]]
    (one node: weight 1)."""
    if nodes.size == 1 or nodes[-1] == nodes[0]:
        return np.full(nodes.size, 1.0 / nodes.size)
    gaps = np.diff(nodes)
    w = np.zeros(nodes.size)
    w[:-1] += gaps / 2
    w[1:] += gaps / 2
    return w / w.sum()


def _interval(value: float, rel: float, samples: int) -> np.ndarray:
    """``samples`` evenly spaced nodes of value·(1 ± rel) (one node without a tolerance)."""
    if rel <= 0 or samples == 1 or value == 0:
        return np.array([value])
    return np.linspace(value * (1 - rel), value * (1 + rel), samples)


def _series_nodes(case: Case, k_s: float, rel: float, samples: int, kinks: list) -> np.ndarray:
    """k_s nodes of the interval k_s·(1 ± rel): evenly spaced ones and both sides of every kink inside."""
    nodes = _interval(k_s, rel, samples)
    if nodes.size > 1:
        lo, hi = nodes[0], nodes[-1]
        at = 1.0 / _kink_compliances(kinks, 1.0 / hi, 1.0 / lo)  # both sides of each kink, as the polish tries
        nodes = np.unique(np.clip(np.concatenate([nodes, at]), lo, hi))
    return nodes


class Band:
    """The band of one nominal design vector ``x`` of ``case``: its nodes as design vectors (columns),
    the weights of the mean over them and the band's intervals."""

    def __init__(self, case: Case, x, tolerance: Tolerance):
        spec = TOPOLOGY_SPECS[case.topology]
        layout = case.layout
        values = layout.values(x)
        rel, dtheta = tolerance.spring_rel, tolerance.preload_rad
        self.intervals = {}
        parallel = [(values["k_p"], values["m_p"], 1.0)]
        if spec.parallel_spring:
            k_p, m_p = values["k_p"], values["m_p"]
            samples = SPEA_PARALLEL_SAMPLES if spec.series_spring else (PEA_SAMPLES_2D if dtheta > 0 else PEA_SAMPLES_1D)
            if k_p > K_P_NEGLIGIBLE:
                theta = m_p / k_p
                ks = _interval(k_p, rel, samples)
                thetas = (np.linspace(theta - dtheta, theta + dtheta, samples) if dtheta > 0 else np.array([theta]))
                wk, wt = _trapezoid_weights(ks), _trapezoid_weights(thetas)
                parallel = [(k, k * t, a * b) for k, a in zip(ks, wk, strict=True) for t, b in zip(thetas, wt, strict=True)]
                self.intervals["k_p"] = (float(ks[0]), float(ks[-1]))
                self.intervals["theta_nl_rad"] = (float(thetas[0]), float(thetas[-1]))
            else:  # a constant torque m_p: its torque has the tolerance
                ms = _interval(m_p, rel, samples)
                parallel = [(k_p, m, w) for m, w in zip(ms, _trapezoid_weights(ms), strict=True)]
                self.intervals["preload_Nm"] = (float(min(ms[0], ms[-1])), float(max(ms[0], ms[-1])))
        columns, weights = [], []
        i_k, i_m, i_c = layout.index("k_p"), layout.index("m_p"), layout.index("c_s")
        for k_p, m_p, w_parallel in parallel:
            if spec.series_spring:
                k_s = 1.0 / values["c_s"]
                kinks = _kinks(case, float(k_p), float(m_p)) if case.problem.T_c_l1_Nm > 0 and rel > 0 else []
                nodes = _series_nodes(case, k_s, rel, SPEA_SERIES_SAMPLES if spec.parallel_spring else SEA_SAMPLES,
                                      kinks)
                self.intervals["k_s"] = (float(nodes[0]), float(nodes[-1]))
                w_series = _trapezoid_weights(nodes)
            else:
                nodes, w_series = np.array([math.inf]), np.array([1.0])
            for k_s, w in zip(nodes, w_series, strict=True):
                column = np.array(x, float).copy()
                column[i_k], column[i_m] = k_p, m_p
                column[i_c] = 0.0 if math.isinf(k_s) else 1.0 / k_s
                columns.append(column)
                weights.append(w_parallel * w)
        self.columns = np.array(columns).T
        self.weights = np.array(weights)

    @property
    def size(self) -> int:
        return self.weights.size

    def summary(self, values: np.ndarray) -> tuple[float, float]:
        """(worst, mean) of the band from the exact values at its columns (+inf if any is infinite)."""
        if not np.all(np.isfinite(values)):
            return math.inf, math.inf
        return float(values.max()), float(values @ self.weights)


@functools.lru_cache(maxsize=256)
def _kinks(case: Case, k_p: float, m_p: float) -> list:
    """polish._reversal_kinks of the case at (k_p, m_p) (they do not depend on c_s), once per case and point."""
    return _reversal_kinks(case.problem, case.task, k_p, m_p)


def _kinks_for(case: Case, tolerance: Tolerance):
    """The SEA's reversal kinks (k_p = m_p = 0)."""
    if TOPOLOGY_SPECS[case.topology].variables != ("c_s",) or case.problem.T_c_l1_Nm <= 0:
        return []
    return _kinks(case, 0.0, 0.0)


def band_values(case: Case, points: list, tolerance: Tolerance) -> list[tuple[float, float, Band]]:
    """(worst, mean, band) of each nominal design vector of ``points``, all bands in one exact batch."""
    bands = [Band(case, x, tolerance) for x in points]
    values = case.values(np.concatenate([b.columns for b in bands], axis=1))
    out, start = [], 0
    for b in bands:
        out.append((*b.summary(values[start:start + b.size]), b))
        start += b.size
    return out


# --- the robust search ---------------------------------------------------------------------------------

class _Search:
    """The band objective of nominal springs in search coordinates u: log k_p, θ_nl (or the constant
    torque m_p), log k_s, as the topology has them free; each batch of trials is one exact call."""

    def __init__(self, case: Case, x0, tolerance: Tolerance):
        self.case, self.x0, self.tolerance = case, case.clip(x0), tolerance
        layout = case.layout
        v = layout.values(self.x0)
        self.coordinates = []  # (name, scale of the first step)
        self.constant_torque = v["k_p"] <= K_P_NEGLIGIBLE
        if case.is_free("k_p") and not self.constant_torque:
            self.coordinates.append(("log_k_p", max(tolerance.spring_rel, 1e-3)))
        if case.is_free("m_p"):
            self.coordinates.append(("m_p" if self.constant_torque else "theta_nl",
                                     max(abs(v["m_p"]), 1.0) * max(tolerance.spring_rel, 1e-3)
                                     if self.constant_torque else max(tolerance.preload_rad, 0.01)))
        if case.is_free("c_s"):
            self.coordinates.append(("log_k_s", max(tolerance.spring_rel, 1e-3)))
        self.evaluations = 0

    def u0(self) -> np.ndarray:
        v = self.case.layout.values(self.x0)
        out = []
        for name, _ in self.coordinates:
            out.append({"log_k_p": lambda: math.log(v["k_p"]), "theta_nl": lambda: v["m_p"] / v["k_p"],
                        "m_p": lambda: v["m_p"], "log_k_s": lambda: -math.log(v["c_s"])}[name]())
        return np.array(out)

    def point(self, u) -> np.ndarray:
        """The design vector (clipped into the box) at search coordinates ``u``."""
        layout = self.case.layout
        x = self.x0.copy()
        named = dict(zip([n for n, _ in self.coordinates], u, strict=True))
        v = layout.values(x)
        k_p = math.exp(named["log_k_p"]) if "log_k_p" in named else v["k_p"]
        theta = named.get("theta_nl", v["m_p"] / v["k_p"] if v["k_p"] > K_P_NEGLIGIBLE else 0.0)
        x[layout.index("k_p")] = k_p
        if "m_p" in named:
            x[layout.index("m_p")] = named["m_p"]
        elif not self.constant_torque and "k_p" in layout:
            x[layout.index("m_p")] = k_p * theta
        if "log_k_s" in named:
            x[layout.index("c_s")] = math.exp(-named["log_k_s"])
        return self.case.clip(x)

    def evaluate(self, us: list) -> list[tuple[float, float, Band, np.ndarray]]:
        """(worst, mean, band, design vector) of each trial."""
        xs = [self.point(u) for u in us]
        out = band_values(self.case, xs, self.tolerance)
        self.evaluations += sum(b.size for _, _, b in out)
        return [(*r, x) for r, x in zip(out, xs, strict=True)]

    def key(self, result) -> float:
        return result[0] if self.tolerance.objective == "worst" else result[1]


def robust_design(case: Case, x0, tolerance: Tolerance):
    """The nominal design vector whose band has the least worst (or mean) exact objective, searched from
    the nominal optimum ``x0``; returns (x, worst, mean, band, evaluations, (worst, mean) of x0's band)."""
    search = _Search(case, x0, tolerance)
    worst, mean, band = band_values(case, [search.x0], tolerance)[0]
    start = (worst, mean, band, search.x0)
    nominal = (worst, mean)
    if not search.coordinates or not tolerance.active:
        return search.x0, worst, mean, band, band.size, nominal
    best_u, best = search.u0(), start
    names = [n for n, _ in search.coordinates]
    if names == ["log_k_s"]:
        best_u, best = _sea_scan(case, search, best_u, best, tolerance)
    steps = np.array([s for _, s in search.coordinates])
    iterations = 0
    while iterations < MAX_ITERATIONS and np.any(steps > STEP_RTOL):
        iterations += 1
        trials = []
        for i in range(len(steps)):
            for sign in (1.0, -1.0):
                for scale in (1.0, 0.5):
                    u = best_u.copy()
                    u[i] += sign * scale * steps[i]
                    trials.append(u)
        results = search.evaluate(trials)
        keys = [search.key(r) for r in results]
        j = int(np.argmin(keys))
        if keys[j] < search.key(best):
            best_u, best = trials[j], results[j]
        else:
            steps = steps / 4
    return best[3], best[0], best[1], best[2], search.evaluations, nominal


def _sea_scan(case: Case, search: _Search, u0, start, tolerance: Tolerance):
    """The SEA's nominal log k_s: a scan over ± SCAN_WIDTH band half-widths and the nominal values that
    put an end of the band on a reversal kink (where the band's worst case can change branch)."""
    rel = tolerance.spring_rel
    half = math.log((1 + rel) / (1 - rel)) / 2 if rel > 0 else 1e-3
    candidates = list(u0 + np.linspace(-SCAN_WIDTH, SCAN_WIDTH, SCAN_POINTS) * half)
    for c, _ in _kinks_for(case, tolerance):
        if c > 0:
            k = 1 / c
            for factor in (1 / (1 - rel), 1 / (1 + rel), 1.0):
                for side in (1 - 1e-9, 1 + 1e-9):
                    candidate = math.log(k * factor * side)
                    if abs(candidate - u0[0]) <= (SCAN_WIDTH + 1) * half:
                        candidates.append(np.array([candidate]))
    lo, hi = -math.log(case.upper[case.layout.index("c_s")]), -math.log(max(case.lower[case.layout.index("c_s")],
                                                                              1e-300))
    candidates = [np.clip(np.atleast_1d(u), lo, hi) for u in candidates]
    results = search.evaluate(candidates)
    keys = [search.key(r) for r in results]
    j = int(np.argmin(keys))
    if keys[j] < search.key(start):
        return candidates[j], results[j]
    return u0, start
