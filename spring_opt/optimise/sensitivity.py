"""Off-design sensitivity: what a chosen spring costs when the task drifts (docs/sensitivity.md).

The design is held fixed; the task is drifted in frequency (ω → ω(1 + δ), every harmonic with the
fundamental) and in offset (the mean c_0 → c_0 + Δ, the rest of the Fourier series unchanged). On the
full grid δ × Δ the exact model (model.py) gives the fixed design's metrics and the rigid actuator's,
each grid in one mapped call. Optionally, along the two cuts through the design point, the same
topology is re-optimised at every drifted task (optimise.optimise_topology), so that the loss of keeping
the spring against re-tuning it is seen.

Arrays are indexed [frequency, offset]. Angles in rad inside, degrees in ``to_dict`` and the table.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from ..errors import SpringOptError
from ..model.metrics import METRIC_NAMES
from ..model.period import evaluate_many, metrics_dict
from ..model.problem import load_problem
from ..model.topology import Design
from ..model.trajectory import Trajectory
from .case import Case
from .design import Bounds, default_bounds, optimise_topology
from .objectives import OBJECTIVES, check_objective

#: Default drifts: ±30 % in frequency and ±15° in offset, 13 points each, the design point in the middle.
FREQ_DRIFT_REL = tuple(np.linspace(-0.3, 0.3, 13))
OFFSET_DRIFT_RAD = tuple(np.radians(np.linspace(-15, 15, 13)))
#: Robustness band: the drift within which the objective stays below (1 + BAND_REL) × its design-point value.
BAND_REL = 0.10


def drifted_task(task: Trajectory, freq_drift_rel: float = 0.0, offset_drift_rad: float = 0.0) -> Trajectory:
    """``task`` at ω(1 + δ) with its mean shifted by Δ (harmonics and coefficients unchanged)."""
    return task.reshaped(offset_rad=task.mean_rad + offset_drift_rad,
                         freq_rad_s=task.freq_rad_s * (1.0 + freq_drift_rel))


@dataclass(frozen=True, eq=False)
class OffDesign:
    """A fixed design's exact objective over a grid of drifted tasks, the rigid actuator's beside it and,
    optionally, the re-optimised design's along the two cuts through the design point.

    2-D arrays are indexed [frequency, offset]; the design point is ``design_index``.
    """

    design: Design
    task: Trajectory
    problem: str
    objective: str
    metric: str                        # the objective's metric name, e.g. energy_elec_J
    freq_drift_rel: np.ndarray         # δ, sorted, containing 0
    offset_drift_rad: np.ndarray       # Δ [rad], sorted, containing 0
    freq_rad_s: np.ndarray             # ω (1 + δ)
    offset_rad: np.ndarray             # c_0 + Δ
    value: np.ndarray = field(repr=False)        # the fixed design's metric on the grid
    rigid_value: np.ndarray = field(repr=False)  # the rigid actuator's
    metrics: dict = field(repr=False)  # the fixed design's METRIC_NAMES metrics (as evaluate's) on the grid
    reoptimised_freq_cut: np.ndarray | None = None    # re-optimised metric along the frequency cut
    reoptimised_offset_cut: np.ndarray | None = None  # … along the offset cut
    reoptimised_freq_designs: tuple | None = field(default=None, repr=False)
    reoptimised_offset_designs: tuple | None = field(default=None, repr=False)
    model: dict = field(default_factory=dict)  # Problem.model_dict(): the model reading

    @property
    def design_index(self) -> tuple[int, int]:
        return int(np.flatnonzero(self.freq_drift_rel == 0)[0]), int(np.flatnonzero(self.offset_drift_rad == 0)[0])

    @property
    def design_value(self) -> float:
        return float(self.value[self.design_index])

    @property
    def offset_deg(self) -> np.ndarray:
        return np.degrees(self.offset_rad)

    @property
    def freq_cut(self) -> np.ndarray:
        """The fixed design along the frequency cut (at the design offset)."""
        return self.value[:, self.design_index[1]]

    @property
    def offset_cut(self) -> np.ndarray:
        """The fixed design along the offset cut (at the design frequency)."""
        return self.value[self.design_index[0], :]

    @property
    def rigid_freq_cut(self) -> np.ndarray:
        return self.rigid_value[:, self.design_index[1]]

    @property
    def rigid_offset_cut(self) -> np.ndarray:
        return self.rigid_value[self.design_index[0], :]

    @property
    def relative_increase(self) -> np.ndarray:
        """(value − design-point value) / |design-point value| on the grid."""
        v0 = self.design_value
        return (self.value - v0) / abs(v0)

    def penalty(self, cut: str) -> np.ndarray | None:
        """Relative extra objective of keeping the spring against re-tuning it, (fixed − re-optimised) /
        re-optimised, along ``cut`` ("frequency" or "offset"); None without re-optimisation."""
        fixed, _, reopt, _ = self.cut(cut)
        return None if reopt is None else fixed / reopt - 1.0

    def freq_band_rad_s(self, rel: float = BAND_REL) -> tuple[float | None, float | None]:
        """(low, high) frequency [rad/s] at which the fixed design's objective first exceeds (1 + rel) ×
        its design-point value, walking out from the design point along the frequency cut (linear
        interpolation between grid points); None on a side where it stays below within the grid."""
        return _band(self.freq_rad_s, self.freq_cut, self.design_index[0], rel)

    def offset_band_rad(self, rel: float = BAND_REL) -> tuple[float | None, float | None]:
        """As ``freq_band_rad_s``, along the offset cut [rad]."""
        return _band(self.offset_rad, self.offset_cut, self.design_index[1], rel)

    def offset_band_deg(self, rel: float = BAND_REL) -> tuple[float | None, float | None]:
        """As ``freq_band_rad_s``, along the offset cut, in degrees of offset (the tables and files)."""
        return _band(self.offset_deg, self.offset_cut, self.design_index[1], rel)

    def cut(self, cut: str):
        """(fixed, rigid, re-optimised or None, re-optimised designs or None) along ``cut``."""
        if cut == "frequency":
            return self.freq_cut, self.rigid_freq_cut, self.reoptimised_freq_cut, self.reoptimised_freq_designs
        if cut == "offset":
            return self.offset_cut, self.rigid_offset_cut, self.reoptimised_offset_cut, self.reoptimised_offset_designs
        raise SpringOptError(f"unknown cut '{cut}' (frequency or offset)")

    def table_rows(self) -> list[dict]:
        """One row per point of the two cuts (the design point in both): drift, drifted task value, the
        metric, its change against the design point [%], % of rigid, re-optimised value and the
        penalty of keeping the spring [%] (None without re-optimisation)."""
        rows = []
        i0, j0 = self.design_index
        for cut in ("frequency", "offset"):
            fixed, rigid, reopt, _ = self.cut(cut)
            penalty = self.penalty(cut)
            for k, value in enumerate(fixed):
                i, j = (k, j0) if cut == "frequency" else (i0, k)
                rows.append({
                    "cut": cut,
                    "freq_drift_pct": 100.0 * float(self.freq_drift_rel[i]),
                    "offset_drift_deg": math.degrees(float(self.offset_drift_rad[j])),
                    "freq_rad_s": float(self.freq_rad_s[i]),
                    "offset_deg": math.degrees(float(self.offset_rad[j])),
                    self.metric: float(value),
                    "change_pct": 100.0 * float(self.relative_increase[i, j]),
                    "pct_of_rigid": 100.0 * float(value / rigid[k]),
                    "reoptimised": None if reopt is None else float(reopt[k]),
                    "penalty_pct": None if penalty is None else 100.0 * float(penalty[k]),
                })
        return rows

    def format_table(self) -> str:
        """The table rows as aligned text, one block per cut."""
        lines = []
        unit = self.metric.rsplit("_", 1)[-1]
        for cut in ("frequency", "offset"):
            lines.append(f"{cut} drift at {'offset' if cut == 'frequency' else 'frequency'} of the design point:")
            lines.append(f"  {'drift':>9} {'task':>13} {self.metric:>14} {'vs design':>9} {'of rigid':>8} "
                         f"{'re-tuned':>10} {'penalty':>8}")
            for r in (r for r in self.table_rows() if r["cut"] == cut):
                drift, task = ((f"{r['freq_drift_pct']:+.1f} %", f"{r['freq_rad_s']:.3f} rad/s") if cut == "frequency"
                               else (f"{r['offset_drift_deg']:+.2f}°", f"{r['offset_deg']:.2f}°"))
                reopt = "—" if r["reoptimised"] is None else f"{r['reoptimised']:.4g} {unit}"
                penalty = "—" if r["penalty_pct"] is None else f"{r['penalty_pct']:+.1f} %"
                lines.append(f"  {drift:>9} {task:>13} {r[self.metric]:>12.4g} {unit} {r['change_pct']:>+7.1f} % "
                             f"{r['pct_of_rigid']:>6.1f} % {reopt:>10} {penalty:>8}")
        f_lo, f_hi = self.freq_band_rad_s()
        o_lo, o_hi = self.offset_band_deg()
        f, o = self.freq_rad_s, self.offset_deg
        lines.append(f"within +{100 * BAND_REL:g} % of the design point: frequency {_edge(f_lo, f[0], '<', '.3f')} "
                     f"to {_edge(f_hi, f[-1], '>', '.3f')} rad/s, offset {_edge(o_lo, o[0], '<', '.2f')} to "
                     f"{_edge(o_hi, o[-1], '>', '.2f')} deg")
        return "\n".join(lines)

    def to_dict(self) -> dict:
        """JSON form: degrees at the edges, NaN as None, 2-D lists indexed [frequency][offset]."""
        cuts = {}
        for cut in ("frequency", "offset"):
            fixed, rigid, reopt, designs = self.cut(cut)
            penalty = self.penalty(cut)
            cuts[cut] = {self.metric: _json(fixed), "rigid": _json(rigid), "reoptimised": _json(reopt),
                         "penalty_rel": _json(penalty),
                         "reoptimised_designs": None if designs is None else [d.to_dict() for d in designs]}
        return {
            "topology": self.design.topology, "design": self.design.to_dict(), "task": self.task.to_dict(),
            "problem": self.problem, "model": self.model, "objective": self.objective, "metric": self.metric,
            "freq_drift_rel": _json(self.freq_drift_rel), "freq_rad_s": _json(self.freq_rad_s),
            "offset_drift_deg": _json(np.degrees(self.offset_drift_rad)), "offset_deg": _json(self.offset_deg),
            "design_value": _json(self.design_value), "value": _json(self.value),
            "rigid_value": _json(self.rigid_value),
            "metrics": {name: _json(v) for name, v in self.metrics.items()},
            "cuts": cuts,
            "bands": {"rel": BAND_REL, "freq_rad_s": list(self.freq_band_rad_s()),
                      "offset_deg": list(self.offset_band_deg())},
        }


def off_design(design: Design, task: Trajectory, *, problem=None, freq_drift_rel=FREQ_DRIFT_REL,
               offset_drift_rad=OFFSET_DRIFT_RAD, objective: str = "energy_elec", reoptimise: bool = False,
               bounds: Bounds | None = None) -> OffDesign:
    """The fixed ``design`` on ``task`` drifted by every (δ, Δ) of the grid, exact model.

    ``freq_drift_rel``: relative frequency drifts δ (ω → ω(1 + δ)); ``offset_drift_rad``: offset drifts
    Δ [rad] (c_0 → c_0 + Δ). Both are sorted and 0 is added if missing (the design point). With
    ``reoptimise``, the design's topology is re-optimised (within ``bounds``) at every point of the two
    cuts through the design point, each warm-started from its neighbour nearer the design point and
    from the fixed design, so the re-optimised value is never above the fixed one (for a design within
    the bounds). Re-tuning has no actuator limits; ``metrics`` has the peaks to check them.
    """
    if not isinstance(design, Design):
        raise SpringOptError(f"design must be a spring_opt.Design, got {type(design).__name__}")
    if not isinstance(task, Trajectory):
        raise SpringOptError(f"task must be a spring_opt.Trajectory, got {type(task).__name__}")
    check_objective(objective)
    problem = load_problem(problem)
    metric = OBJECTIVES[objective].metric
    deltas = _drifts("frequency drift", freq_drift_rel)
    shifts = _drifts("offset drift", offset_drift_rad)
    if deltas[0] <= -1.0:
        raise SpringOptError(f"frequency drift {deltas[0]:g} makes the frequency "
                             f"{task.freq_rad_s * (1 + deltas[0]):g} rad/s (it must stay positive: drift > -1)")
    freqs = task.freq_rad_s * (1.0 + deltas)
    offsets = task.mean_rad + shifts

    grid = _grid_metrics(problem, task, (design, Design("rigid")), freqs, offsets)
    has = metrics_dict(design, np.ones(len(METRIC_NAMES)))  # the metrics evaluate() reports for this topology
    fixed = {name: _frozen(grid[name][0]) for name in METRIC_NAMES if name in has}
    rigid = _frozen(grid[metric][1])

    reopt = {}
    if reoptimise:
        bounds = bounds or default_bounds(problem, float(freqs.max()))  # the box of the fastest drifted task
        i0, j0 = int(np.flatnonzero(deltas == 0)[0]), int(np.flatnonzero(shifts == 0)[0])
        centre = optimise_topology(Case(problem, task, design.topology, objective, bounds=bounds),
                                   starts=[design.model_variables()])
        freq_tasks = [drifted_task(task, d, 0.0) for d in deltas]
        offset_tasks = [drifted_task(task, 0.0, s) for s in shifts]
        for name, tasks, i_centre in (("freq", freq_tasks, i0), ("offset", offset_tasks, j0)):
            results = _reoptimise_cut(tasks, i_centre, centre, design, problem, objective, bounds)
            reopt[f"reoptimised_{name}_cut"] = _frozen(np.array([r.fun for r in results]))
            reopt[f"reoptimised_{name}_designs"] = tuple(r.design for r in results)

    return OffDesign(design, task, problem.name, objective, metric, _frozen(deltas), _frozen(shifts),
                     _frozen(freqs), _frozen(offsets), fixed[metric], rigid, fixed, **reopt,
                     model=problem.model_dict())


# --- helpers -------------------------------------------------------------------------------------------

def _drifts(name: str, values) -> np.ndarray:
    """Sorted unique drifts with 0 included; one-line errors for anything else."""
    try:
        arr = np.asarray(values, dtype=float)
    except (TypeError, ValueError):
        raise SpringOptError(f"{name} must be numbers, got {values!r}") from None
    if arr.ndim > 1:
        raise SpringOptError(f"{name} must be a 1-D sequence of numbers, got shape {arr.shape}")
    arr = arr.reshape(-1)
    if arr.size == 0:
        raise SpringOptError(f"{name} is empty: give at least one value")
    if not np.all(np.isfinite(arr)):
        raise SpringOptError(f"{name} must be finite numbers, got {arr[~np.isfinite(arr)][0]}")
    return np.unique(np.append(arr, 0.0))


def _grid_metrics(problem, task: Trajectory, designs, freqs: np.ndarray, offsets: np.ndarray) -> dict:
    """Every metric of every design on the grid freqs × offsets, in one mapped call of the exact model:
    METRIC_NAMES -> an array [design, frequency, offset]."""
    ff, oo = np.meshgrid(freqs, offsets, indexing="ij")
    n = ff.size
    rest = task.parameters()[2:]
    params = np.vstack([ff.ravel(), oo.ravel(), np.tile(rest[:, None], (1, n))])
    variables = np.column_stack([d.model_variables() for d in designs])
    out = evaluate_many(np.repeat(variables, n, axis=1), np.tile(params, (1, len(designs))), problem=problem)
    return {name: values.reshape(len(designs), len(freqs), len(offsets)) for name, values in out.items()}


def _reoptimise_cut(tasks, i_centre, centre, design, problem, objective, bounds) -> list:
    """Optimal designs of ``design``'s topology at each task of a cut, walking outwards from the design
    point (``centre``, already solved) and warm-starting each from its inner neighbour and the fixed
    design."""
    results = [None] * len(tasks)
    results[i_centre] = centre
    for step in (1, -1):
        i = i_centre + step
        while 0 <= i < len(tasks):
            starts = [results[i - step].design.model_variables(), design.model_variables()]
            results[i] = optimise_topology(Case(problem, tasks[i], design.topology, objective, bounds=bounds),
                                           starts=starts)
            i += step
    return results


def _band(x: np.ndarray, y: np.ndarray, i0: int, rel: float) -> tuple[float | None, float | None]:
    """The x where y first rises above y[i0] + rel·|y[i0]| on each side of i0 (linear interpolation)."""
    threshold = y[i0] + rel * abs(y[i0])
    edges = []
    for step in (-1, 1):
        edge = None
        i = i0
        while 0 <= i + step < len(x):
            j = i + step
            if y[j] > threshold:
                edge = float(x[i] + (threshold - y[i]) / (y[j] - y[i]) * (x[j] - x[i]))
                break
            i = j
        edges.append(edge)
    return edges[0], edges[1]


def _frozen(a) -> np.ndarray:
    a = np.array(a, dtype=float)
    a.setflags(write=False)
    return a


def _json(a):
    """Floats and (nested) lists of floats with NaN and ±inf as None; None stays None."""
    if a is None:
        return None
    a = np.asarray(a, dtype=float)
    if a.ndim == 0:
        return float(a) if math.isfinite(a) else None
    return [_json(v) for v in a]


def _edge(value: float | None, grid_end: float, beyond: str, fmt: str) -> str:
    """A band edge, or where the grid ends when the band reaches beyond it."""
    return f"{beyond}{format(grid_end, fmt)} (grid end)" if value is None else format(value, fmt)
