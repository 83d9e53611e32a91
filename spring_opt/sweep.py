"""Topology-selection maps: the optimal design of each topology over a grid of tasks, in parallel,
written row by row as cells finish, and resumable.

The grid is offsets θ_o [deg] × amplitudes θ_a [deg] × frequencies ω [rad/s]; every array of a
:class:`TopologyMap` is shaped ``(n_offset, n_amplitude, n_freq)``, the order of map.csv's first
three columns.

Each cell is what ``design.design`` gives for that task (the same optimiser, ``optimise_topology``,
with the same starts), plus one warm start per topology: the optimum of a neighbouring cell.

Reproducibility. The cells are visited in a serpentine order (frequency up at the first offset, down
at the next, …; the offsets likewise turn at each amplitude), cut into chains of ``chain_cells``
consecutive cells. The first cell of a chain has no warm start; each later one is warm-started from
its predecessor in the chain. A cell's result therefore depends on its chain only: not on the number
of workers, on the scheduler (local processes or Dask), on the order in which chains finish, nor on
where a run was interrupted. A resumed run recomputes the finished part of an interrupted chain,
without writing it again, to hand the next cell the same warm start.

Nothing lost. One chain has at most one cell in flight, and there are as many chains in flight as
workers; every finished cell is appended to map.csv and flushed at once. A kill loses at most the
cells in flight; ``resume=True`` reads map.csv back (dropping a row cut by the kill), checks map.json
for the same problem, objective, topologies, bounds, ranges and chain length, and computes the
missing cells only.
"""

from __future__ import annotations

import csv
import io
import json
import math
import os
import sys
import threading
import time
import warnings
from concurrent.futures import FIRST_COMPLETED, wait
from concurrent.futures.process import BrokenProcessPool
from dataclasses import asdict, dataclass, field, fields
from importlib.metadata import PackageNotFoundError, version
from pathlib import Path

import numpy as np

from .errors import SolverWarning, SpringOptError
from .executors import check_reachable, dask_executor, default_workers, local_executor, stop_executor
from .objectives import OBJECTIVES, Limits, check_objective
from .problem import Problem, load_problem
from .topology import TOPOLOGY, check_topology
from .trajectory import Trajectory

MAP_CSV = "map.csv"
MAP_JSON = "map.json"
#: Cells per warm-start chain (module doc). A resumed run must use the value of the first run.
CHAIN_CELLS = 16
DEFAULT_TOPOLOGIES = ("pea", "sea", "rigid")
#: Maps with at least this many cells to compute first compile the exact objectives (design.precompile:
#: about 4 s a Function once per machine and problem, then ~10 ms a cell less); smaller maps would
#: spend more on the compiler than they save. Compiled and interpreted values are identical.
PRECOMPILE_CELLS = 200
#: A map of more than twice this many cells to compute writes one estimate of its time after them.
ESTIMATE_AFTER_CELLS = 8
#: map.json is rewritten at most this often while a map runs [s].
JSON_EVERY_S = 10.0
_AXES = ("offset_deg", "amplitude_deg", "freq_rad_s")
_stop_requested = threading.Event()  # set by request_stop, cleared when a map starts


# --- columns -------------------------------------------------------------------------------------------

def design_columns(topology: str) -> tuple[str, ...]:
    """Design value columns of one topology, without its prefix: k_p, theta_nl_deg, k_s as it has them."""
    return tuple("theta_nl_deg" if k == "theta_nl_rad" else k for k in TOPOLOGY[topology].design_keys)


def map_columns(topologies, objective: str) -> list[str]:
    """map.csv's header: the task, then per topology its objective metric, design values and status,
    then best and margin (second best ÷ best)."""
    metric = OBJECTIVES[objective]
    columns = list(_AXES)
    for t in topologies:
        columns += [f"{t}_{metric}"] + [f"{t}_{c}" for c in design_columns(t)] + [f"{t}_status"]
    return columns + ["best", "margin"]


# --- the result ------------------------------------------------------------------------------------------

@dataclass
class TopologyMap:
    """Optimal designs over a grid of tasks; arrays shaped (n_offset, n_amplitude, n_freq), NaN (and
    '' in the string arrays) where a cell is not done."""

    offsets_deg: np.ndarray
    amplitudes_deg: np.ndarray
    freqs_rad_s: np.ndarray
    topologies: tuple[str, ...]
    objective: str
    problem: Problem
    values: dict = field(repr=False)     # topology -> objective metric
    designs: dict = field(repr=False)    # topology -> {"k_p" | "theta_nl_deg" | "k_s": array}
    status: dict = field(repr=False)     # topology -> str array ("optimal", IPOPT's status, "error: …",
    #                                      with " (infeasible: …)" where the design breaks a limit)
    best: np.ndarray = field(repr=False)    # str array: the winning feasible topology, "none" if none is
    margin: np.ndarray = field(repr=False)  # second best ÷ best (NaN with one topology)
    wall_s: float = 0.0
    limits: Limits = Limits()
    task_shape: Trajectory | None = None  # the periodic shape each cell scales (None: the sinusoid, eq. 15)

    @classmethod
    def empty(cls, offsets_deg, amplitudes_deg, freqs_rad_s, topologies, objective, problem, limits=Limits(),
              task_shape=None):
        shape = (len(offsets_deg), len(amplitudes_deg), len(freqs_rad_s))

        def nan():
            return np.full(shape, np.nan)

        return cls(np.asarray(offsets_deg, float), np.asarray(amplitudes_deg, float),
                   np.asarray(freqs_rad_s, float), tuple(topologies), objective, problem,
                   values={t: nan() for t in topologies},
                   designs={t: {c: nan() for c in design_columns(t)} for t in topologies},
                   status={t: np.full(shape, "", dtype=object) for t in topologies},
                   best=np.full(shape, "", dtype=object), margin=nan(), limits=limits, task_shape=task_shape)

    @property
    def metric(self) -> str:
        return OBJECTIVES[self.objective]

    @property
    def shape(self) -> tuple[int, int, int]:
        return self.margin.shape

    @property
    def done(self) -> np.ndarray:
        """Boolean array: the cells computed."""
        return self.best != ""

    def feasible(self, topology: str) -> np.ndarray:
        """Boolean array: the cells where ``topology``'s design meets the limits (False where not done)."""
        return np.vectorize(_feasible_status, otypes=[bool])(self.status[topology])

    @property
    def cells_done(self) -> int:
        return int(self.done.sum())

    @property
    def complete(self) -> bool:
        return bool(self.done.all())

    def cell_values(self, index) -> list:
        """One map.csv row (floats, strings, None for empty) of the cell at ``index``."""
        row = [self.offsets_deg[index[0]], self.amplitudes_deg[index[1]], self.freqs_rad_s[index[2]]]
        for t in self.topologies:
            row.append(self.values[t][index])
            row += [self.designs[t][c][index] for c in design_columns(t)]
            row.append(self.status[t][index])
        return row + [self.best[index], self.margin[index]]

    def set_cell(self, index, per_topology: dict) -> None:
        """Store one cell's results (``per_topology``: topology -> {value, design values, status})
        and derive best and margin from them."""
        for t in self.topologies:
            r = per_topology[t]
            self.values[t][index] = _float(r["value"])
            for c in design_columns(t):
                self.designs[t][c][index] = _float(r[c])
            self.status[t][index] = r["status"]
        ranked = sorted((self.values[t][index], i, t) for i, t in enumerate(self.topologies)
                        if math.isfinite(self.values[t][index]) and _feasible_status(self.status[t][index]))
        self.best[index] = ranked[0][2] if ranked else "none"
        self.margin[index] = (ranked[1][0] / ranked[0][0] if len(ranked) > 1 and ranked[0][0] > 0
                              else np.nan)

    def reference_stiffnesses(self) -> dict:
        """k_p and k_s for the natural-frequency lines: the median optimal PEA k_p and SEA k_s over the
        map (2 significant digits), else the paper's Fig. 2 values (k_p 6 N·m/rad, k_s 4 N·m/rad)."""
        out = {"k_p": 6.0, "k_s": 4.0}
        for key, topo in (("k_p", "pea"), ("k_s", "sea")):
            if topo in self.topologies:
                v = self.designs[topo][key]
                v = v[np.isfinite(v) & (v > 1e-6)]
                if v.size:
                    out[key] = float(f"{np.median(v):.2g}")
        return out

    def natural_lines(self, k_p: float, k_s: float, points: int = 200) -> dict:
        """ω_rs,PEA and ω_rl,PEA (eqs. 5, 6) at ``k_p`` and ω_a,SEA (eq. 12) at ``k_s`` against the
        offset [deg] over the map's range: label -> (offsets_deg, ω [rad/s], NaN where none)."""
        from . import natural

        offsets = np.linspace(self.offsets_deg[0], self.offsets_deg[-1], points)
        lines = {}
        for label, fn, k in (
                (f"ω_rs,PEA (k_p = {k_p:g})", natural.pea_system_resonance, k_p),
                (f"ω_rl,PEA (k_p = {k_p:g})", natural.pea_link_resonance, k_p),
                (f"ω_a,SEA (k_s = {k_s:g})", natural.sea_antiresonance, k_s)):
            w = [fn(self.problem, k, math.radians(o)) for o in offsets]
            lines[label] = (offsets, np.array([np.nan if x is None else x for x in w]))
        return lines


def _float(value) -> float:
    return np.nan if value is None else float(value)


def _feasible_status(status: str) -> bool:
    """A done cell whose design solved without error and meets the limits (see ``_cell_entry``)."""
    return bool(status) and not status.startswith("error") and "(infeasible:" not in status


# --- one cell (runs in a worker) -------------------------------------------------------------------------

@dataclass(frozen=True)
class CellJob:
    """Everything a worker needs for one cell; pickled to local processes or Dask workers."""

    problem: Problem
    objective: str
    topologies: tuple[str, ...]
    bounds: object            # design.Bounds
    index: tuple[int, int, int]
    offset_deg: float
    amplitude_deg: float
    freq_rad_s: float
    warm: dict | None = None  # topology -> [(k_p, m_p, c_s) of the chain's previous cell, of the one before]
    limits: Limits = Limits()
    task_shape: Trajectory | None = None


def solve_cell(job: CellJob) -> dict:
    """The optimal design of each topology for one cell, as ``design.design`` computes it, continued
    from the chain's previous cells: their optima, and the linear extrapolation of the last two, are
    the predictors of ``design.optimise_design`` (a predictor–corrector step where one of them beats
    the default starts). Returns {"index", "wall_s", "cpu_s" (the worker's CPU time), "topologies":
    {topology: {value, design values, status}}, "warm": {topology: [model variables of this cell, of
    the previous one]}}. An exception in one topology is that topology's status."""
    from .design import optimise_topology
    from .model import evaluate
    from .topology import Design

    t0, cpu0 = time.perf_counter(), time.process_time()
    task = cell_task(job.task_shape, job.offset_deg, job.amplitude_deg, job.freq_rad_s)
    metric = OBJECTIVES[job.objective]
    warm = job.warm or {}
    out, variables, done = {}, {}, {}
    with warnings.catch_warnings():  # a failed solve shows in the status column
        warnings.simplefilter("ignore", SolverWarning)
        rigid_value = evaluate(Design("rigid"), task, job.problem).metrics[metric]
        for t in sorted(job.topologies, key=lambda name: name == "spea"):  # SPEA last, as design()
            starts = _design_starts(t, done, job.bounds)
            history = [np.array(x, float) for x in warm.get(t) or []]
            predictors = None
            if history and (t != "spea" or starts):  # design() gives SPEA no default starts beside given ones
                predictors = history[:1] + ([2 * history[0] - history[1]] if len(history) > 1 else [])
            try:
                d = optimise_topology(task, t, job.problem, job.objective, job.bounds, {}, job.limits,
                                      rigid_value, starts, predictors)
            except Exception as exc:  # noqa: BLE001 - one bad cell must not end a long sweep
                out[t] = {"value": None, **{c: None for c in design_columns(t)},
                          "status": " ".join(f"error: {type(exc).__name__}: {exc}".split())}
                continue
            done[t] = d
            variables[t] = [tuple(float(v) for v in d.design.model_variables())] + [
                tuple(x) for x in history[:1]]
            out[t] = _cell_entry(t, d)
    return {"index": job.index, "wall_s": time.perf_counter() - t0, "cpu_s": time.process_time() - cpu0,
            "topologies": out, "warm": variables}


def cell_task(shape, offset_deg: float, amplitude_deg: float, freq_rad_s: float) -> Trajectory:
    """A cell's task: the sinusoid of eq. (15), or ``shape`` moved to the offset (its mean), scaled to
    the amplitude (its half peak-to-peak range) and played at the frequency (its fundamental)."""
    offset, amplitude = math.radians(offset_deg), math.radians(amplitude_deg)
    if shape is None:
        return Trajectory.sinusoid(offset, amplitude, freq_rad_s)
    return shape.reshaped(offset, amplitude, freq_rad_s)


def _design_starts(topology, done: dict, bounds) -> list | None:
    """The starts design.design() gives SPEA from the PEA and SEA optima (None for the others)."""
    from .design import spea_starts

    return spea_starts(done, bounds) if topology == "spea" else None


def _cell_entry(topology: str, d) -> dict:
    values = d.design.to_dict()
    status = d.solver.status
    if d.on_bound:
        status += " (" + "; ".join(d.on_bound) + ")"
    if d.violations:
        status += " (infeasible: " + "; ".join(d.violations) + ")"
    return {"value": float(d.fun), **{c: values.get(c) for c in design_columns(topology)},
            "status": status}


# --- order and chains ------------------------------------------------------------------------------------

def serpentine_order(shape) -> list[tuple[int, int, int]]:
    """All cells (i_offset, i_amplitude, i_freq), each a neighbour of the one before: frequency up and
    down in turn along each offset, the offsets turning at each amplitude."""
    n_off, n_amp, n_freq = shape
    order, row = [], 0
    for ia in range(n_amp):
        offsets = range(n_off) if ia % 2 == 0 else range(n_off - 1, -1, -1)
        for i_off in offsets:
            freqs = range(n_freq) if row % 2 == 0 else range(n_freq - 1, -1, -1)
            order += [(i_off, ia, jf) for jf in freqs]
            row += 1
    return order


def chains(shape, chain_cells: int = CHAIN_CELLS) -> list[list[tuple[int, int, int]]]:
    """The serpentine order cut into chains of ``chain_cells`` cells (the last may be shorter)."""
    order = serpentine_order(shape)
    return [order[i:i + chain_cells] for i in range(0, len(order), chain_cells)]


# --- progress --------------------------------------------------------------------------------------------

class Progress:
    """'  412/1681 cells  [####......]  3.1 cells/s  7m05s left' on one line of ``stream``. The rate
    counts from the first finished cell (worker start-up and NLP builds are not a per-cell cost)."""

    def __init__(self, total: int, enabled: bool, stream=None, every_s: float = 0.2,
                 estimate_after: int | None = None, unit: str = "cells"):
        self.total, self.enabled, self.stream, self.unit = total, enabled, stream or sys.stderr, unit
        self.every_s, self.last, self.done = every_s, 0.0, 0
        self.first = None  # (time, cells) at the first finished cell
        self.estimate_after = estimate_after  # cells after which one estimate line is written (None: never)

    def update(self, done: int, force: bool = False) -> None:
        now = time.perf_counter()
        if self.first is None and done > 0:
            self.first = (now, done)
        self.done = done
        if self.estimate_after is not None and done >= self.estimate_after and self._rate(now) > 0:
            rate, self.estimate_after = self._rate(now), None
            self.stream.write(f"\r  estimate: {self.total} {self.unit} at {rate:.3g} {self.unit}/s (from the first "
                              f"{done}): {_duration(self.total / rate)} in all, "
                              f"{_duration((self.total - done) / rate)} left\n")
            self.stream.flush()
        if not self.enabled or (not force and now - self.last < self.every_s):
            return
        self.last = now
        rate = self._rate(now)
        left = (self.total - done) / rate if rate > 0 else math.nan
        width = 24
        filled = int(width * done / self.total) if self.total else width
        bar = "#" * filled + "." * (width - filled)
        self.stream.write(f"\r  {done}/{self.total} {self.unit}  [{bar}]  {rate:.2f} {self.unit}/s  "
                          f"{_duration(left)} left ")
        self.stream.flush()

    def _rate(self, now: float) -> float:
        """Cells per second since the first finished cell (0 before a second one)."""
        if self.first is not None and now > self.first[0] and self.done > self.first[1]:
            return (self.done - self.first[1]) / (now - self.first[0])
        return 0.0

    def close(self) -> None:
        if self.enabled:
            self.update(self.done, force=True)
            self.stream.write("\n")
            self.stream.flush()


def _duration(seconds: float) -> str:
    if not math.isfinite(seconds):
        return "--"
    seconds = int(round(seconds))
    if seconds >= 3600:
        return f"{seconds // 3600}h{seconds % 3600 // 60:02d}m"
    return f"{seconds // 60}m{seconds % 60:02d}s" if seconds >= 60 else f"{seconds}s"


# --- files -----------------------------------------------------------------------------------------------

def _csv_cell(value) -> str:
    """A value as map.csv writes it: empty for None or NaN, repr for a float (reads back the same)."""
    if value is None:
        return ""
    if isinstance(value, str):
        return value
    value = float(value)
    return "" if math.isnan(value) else repr(value)  # repr: reads back to the same float


def _package_version() -> str:
    try:
        return version("spring_opt")
    except PackageNotFoundError:
        return "unknown"


def _settings(tmap: TopologyMap, bounds, chain_cells: int, specs: dict) -> dict:
    """What a resumed run must share with the first (map.json)."""
    return {
        "problem": {"name": tmap.problem.name, "parameters": asdict(tmap.problem)},
        "model": tmap.problem.model_dict(),
        "objective": tmap.objective,
        "metric": tmap.metric,
        "topologies": list(tmap.topologies),
        "bounds": {"k_p": list(bounds.k_p), "theta_nl_deg": [math.degrees(b) for b in bounds.theta_nl_rad],
                   "k_s": list(bounds.k_s)},
        "ranges": {axis: {"spec": specs.get(axis), "values": [float(v) for v in values]}
                   for axis, values in zip(_AXES, (tmap.offsets_deg, tmap.amplitudes_deg, tmap.freqs_rad_s))},
        "chain_cells": chain_cells,
        "limits": tmap.limits.to_dict(),
        "task_shape": None if tmap.task_shape is None else tmap.task_shape.to_dict(),
        "columns": map_columns(tmap.topologies, tmap.objective),
    }


def _check_same(previous: dict, settings: dict, path: Path) -> None:
    for key in ("problem", "objective", "topologies", "bounds", "chain_cells", "limits", "task_shape"):
        if previous.get(key, {} if key == "limits" else None) != settings[key]:
            raise SpringOptError(f"--resume: {path} was made with another {key.replace('_', ' ')}; "
                                 f"use the same options or another output folder")
    for axis in _AXES:
        old = previous.get("ranges", {}).get(axis, {}).get("values")
        new = settings["ranges"][axis]["values"]
        if old is None or len(old) != len(new) or not np.allclose(old, new, rtol=1e-12, atol=1e-12):
            raise SpringOptError(f"--resume: {path} was made with another {axis} range; "
                                 f"use the same ranges or another output folder")


def _write_json(path: Path, data: dict) -> None:
    tmp = path.with_name(path.name + ".tmp")
    tmp.write_text(json.dumps(data, indent=1, allow_nan=False) + "\n", encoding="utf-8")
    os.replace(tmp, path)


def _read_csv(path: Path, columns: list[str]) -> list[list[str]]:
    """The rows of map.csv (header checked); a last row cut by a kill is dropped from the file."""
    raw = path.read_bytes()
    if raw and not raw.endswith(b"\n"):
        cut = raw.rfind(b"\n") + 1
        with open(path, "r+b") as f:
            f.truncate(cut)
        raw = raw[:cut]
    try:
        text = raw.decode("utf-8")
    except UnicodeDecodeError as exc:
        line = raw[:exc.start].count(b"\n") + 1
        raise SpringOptError(f"{path}, line {line}: not UTF-8 text (byte {exc.start}); remove that row, "
                             f"or start the map in another folder") from None
    reader = csv.reader(io.StringIO(text))
    header = next(reader, None)
    if header is None:
        return []
    if header != columns:
        raise SpringOptError(f"--resume: {path} has other columns than this map "
                             f"(another objective or topologies?)")
    rows = []
    for line, row in enumerate(reader, 2):
        if len(row) != len(columns):
            raise SpringOptError(f"{path}, line {line}: {len(row)} fields, expected {len(columns)}")
        rows.append(row)
    return rows


def _rewrite_csv(path: Path, columns: list[str], rows: list[list[str]]) -> None:
    """map.csv with exactly these rows (replaced at once: a kill leaves the old file or the new)."""
    tmp = path.with_name(path.name + ".tmp")
    with open(tmp, "w", newline="", encoding="utf-8") as f:
        writer = csv.writer(f, lineterminator="\n")
        writer.writerow(columns)
        writer.writerows(rows)
    os.replace(tmp, path)


def _remove_created(paths) -> None:
    """Remove the files and (empty) folders of ``paths`` that exist, files first."""
    for p in paths:
        try:
            if p.is_dir():
                p.rmdir()
            else:
                p.unlink()
        except OSError:
            pass  # not there, or not empty: nothing of ours to remove


def _axis_index(values: np.ndarray, text: str, path: Path, line: int, axis: str) -> int:
    try:
        x = float(text)
    except ValueError:
        raise SpringOptError(f"{path}, line {line}: {axis} '{text}' is not a number") from None
    hits = np.flatnonzero(np.isclose(values, x, rtol=1e-9, atol=1e-12))
    if hits.size != 1:
        raise SpringOptError(f"{path}, line {line}: {axis} {x:g} is not on this map's grid")
    return int(hits[0])


def _load_rows(tmap: TopologyMap, rows: list[list[str]], path: Path) -> list[list[str]]:
    """Fill ``tmap`` from map.csv rows; the rows used (the first of duplicated cells wins)."""
    columns = map_columns(tmap.topologies, tmap.objective)
    position = {c: i for i, c in enumerate(columns)}
    axes = (tmap.offsets_deg, tmap.amplitudes_deg, tmap.freqs_rad_s)
    kept = []
    for line, row in enumerate(rows, 2):
        index = tuple(_axis_index(a, row[i], path, line, axis) for i, (a, axis) in enumerate(zip(axes, _AXES)))
        if tmap.done[index]:
            continue
        kept.append(row)
        per_topology = {}
        try:
            for t in tmap.topologies:
                entry = {"value": _parse(row[position[f"{t}_{tmap.metric}"]]),
                         "status": row[position[f"{t}_status"]]}
                for c in design_columns(t):
                    entry[c] = _parse(row[position[f"{t}_{c}"]])
                per_topology[t] = entry
        except ValueError as exc:
            raise SpringOptError(f"{path}, line {line}: {exc}") from None
        tmap.set_cell(index, per_topology)
    return kept


def _parse(text: str) -> float | None:
    return None if text == "" else float(text)


def read_map(out_dir) -> TopologyMap:
    """The map in ``out_dir`` (map.json and map.csv), complete or not."""
    out = Path(out_dir)
    try:
        meta = json.loads((out / MAP_JSON).read_text(encoding="utf-8"))
    except OSError as exc:
        raise SpringOptError(f"{out / MAP_JSON}: cannot read ({exc.strerror})") from None
    except UnicodeDecodeError:
        raise SpringOptError(f"{out / MAP_JSON}: not a text file (UTF-8)") from None
    except json.JSONDecodeError as exc:
        raise SpringOptError(f"{out / MAP_JSON}: not valid JSON ({exc})") from None
    parameters = meta["problem"]["parameters"]
    # a map made before the reversal term existed has no sea_reversal: it was the paper's reading
    problem = Problem(**{f.name: parameters.get(f.name, "paper" if f.name == "sea_reversal" else None)
                         for f in fields(Problem)})
    axes = [np.array(meta["ranges"][axis]["values"], float) for axis in _AXES]
    shape = meta.get("task_shape")
    if shape is not None:  # Trajectory.to_dict is a task file's sinusoid or coefficient form
        from .trajectory_fit import trajectory_from_table

        shape = trajectory_from_table(shape, f"{out / MAP_JSON}: task_shape", None).trajectory
    tmap = TopologyMap.empty(*axes, meta["topologies"], meta["objective"], problem,
                             Limits.from_dict(meta.get("limits", {})), shape)
    tmap.wall_s = float(meta.get("wall_s", 0.0))
    if (out / MAP_CSV).exists():
        _load_rows(tmap, _read_csv(out / MAP_CSV, meta["columns"]), out / MAP_CSV)
    return tmap


# --- the sweep -------------------------------------------------------------------------------------------

def _axis(values, name: str, positive=False, nonnegative=False) -> np.ndarray:
    a = np.atleast_1d(np.asarray(values, dtype=float))
    if a.ndim != 1 or a.size == 0:
        raise SpringOptError(f"{name}: give at least one value")
    if not np.all(np.isfinite(a)):
        raise SpringOptError(f"{name}: values must be finite")
    if a.size > 1 and not np.all(np.diff(a) > 0):
        raise SpringOptError(f"{name}: values must be strictly increasing")
    if positive and a[0] <= 0:
        raise SpringOptError(f"{name}: values must be positive, got {a[0]:g}")
    if nonnegative and a[0] < 0:
        raise SpringOptError(f"{name}: values must not be negative, got {a[0]:g}")
    return a


def topology_map(offsets_deg, freqs_rad_s, amplitudes_deg=(15.0,), topologies=DEFAULT_TOPOLOGIES,
                 objective: str = "energy_elec", problem=None, bounds=None, out_dir=None,
                 workers: int | None = None, resume: bool = False, scheduler=None, progress=None,
                 chain_cells: int = CHAIN_CELLS, plots: bool = True, specs: dict | None = None,
                 on_start=None, limits: Limits | None = None, task_shape: Trajectory | None = None) -> TopologyMap:
    """The optimal design of each topology on every cell of offsets × amplitudes × frequencies.

    ``out_dir``: write map.csv (row by row), map.json and, once complete and with ``plots``, map.png and
    map.pdf there. ``resume``: continue the map in ``out_dir`` (an existing map.csv is an error
    without it). ``workers``: local processes (default: the cores; 1 runs in this process).
    ``scheduler``: a Dask scheduler address (or ``distributed.Client``) instead of local processes;
    ``workers`` then caps the cells in flight (default: the cluster's threads). ``progress``: a bar
    on stderr (default: when stderr is a terminal). ``specs``: the range texts for map.json
    (e.g. {"offset_deg": "0:60:1.5"}). ``on_start(pending_cells)`` is called once the map is set up.
    ``limits``: actuator limits (objectives.Limits) every design must meet; a design that cannot is
    kept with "(infeasible: …)" in its status, and a cell without a feasible topology has best "none".
    ``task_shape``: a periodic trajectory whose shape every cell takes (``cell_task``) instead of the sinusoid.
    Interrupting (KeyboardInterrupt) keeps every finished cell in map.csv and re-raises.
    """
    from .design import Bounds

    offsets = _axis(offsets_deg, "offsets")
    freqs = _axis(freqs_rad_s, "frequencies", positive=True)
    amplitudes = _axis(amplitudes_deg, "amplitudes", nonnegative=True)
    problem = load_problem(problem)
    check_objective(objective)
    topologies = tuple(dict.fromkeys(check_topology(t) for t in topologies))
    if not topologies:
        raise SpringOptError("no topology to map")
    bounds = bounds or Bounds()
    if bounds.gear_ratio is not None:
        raise SpringOptError("maps keep the problem's gear ratio (map.csv has no column for it): "
                             "give bounds without gear_ratio, or a problem with the ratio you want")
    if not (isinstance(chain_cells, int) and chain_cells >= 1):
        raise SpringOptError(f"chain_cells must be a positive whole number, got {chain_cells!r}")
    if workers is not None and not (isinstance(workers, int) and workers >= 1):
        raise SpringOptError(f"workers must be a positive whole number, got {workers!r}")
    if resume and out_dir is None:
        raise SpringOptError("resume needs an output folder")
    if isinstance(scheduler, str):
        check_reachable(scheduler)  # before any file is touched
    if task_shape is not None and not isinstance(task_shape, Trajectory):
        raise SpringOptError(f"task_shape must be a Trajectory, got {type(task_shape).__name__}")
    tmap = TopologyMap.empty(offsets, amplitudes, freqs, topologies, objective, problem, limits or Limits(),
                             task_shape)
    settings = _settings(tmap, bounds, chain_cells, specs or {})
    columns = settings["columns"]

    out = csv_path = json_path = None
    previous_wall, previous_cpu, sessions, new_file = 0.0, 0.0, 1, True
    created = []  # what this session creates: removed again if it ends before any cell is done
    if out_dir is not None:
        out = Path(out_dir)
        if out.exists() and not out.is_dir():
            raise SpringOptError(f"{out} exists and is not a folder")
        csv_path, json_path = out / MAP_CSV, out / MAP_JSON
        created = [p for p in (csv_path, json_path, out) if not p.exists()]
        if csv_path.exists() and not resume:
            raise SpringOptError(f"{csv_path} exists: continue it with --resume, or choose another folder")
        if resume and csv_path.exists():
            if not json_path.exists():
                raise SpringOptError(f"--resume: {json_path} is missing, cannot check {csv_path}")
            try:
                previous = json.loads(json_path.read_text(encoding="utf-8"))
            except UnicodeDecodeError:
                raise SpringOptError(f"{json_path}: not a text file (UTF-8)") from None
            except json.JSONDecodeError as exc:
                raise SpringOptError(f"{json_path}: not valid JSON ({exc})") from None
            _check_same(previous, settings, json_path)
            rows = _read_csv(csv_path, columns)
            kept = _load_rows(tmap, rows, csv_path)
            if len(kept) < len(rows):
                _rewrite_csv(csv_path, columns, kept)
                warnings.warn(f"--resume: {csv_path} had {len(rows) - len(kept)} duplicated rows; kept the "
                              f"first of each cell and removed the others from the file", stacklevel=2)
                rows = kept
            previous_wall, sessions = float(previous.get("wall_s", 0.0)), int(previous.get("sessions", 0)) + 1
            previous_cpu = float(previous.get("cell_cpu_s", 0.0))
            new_file = not rows and csv_path.stat().st_size == 0
        try:
            out.mkdir(parents=True, exist_ok=True)
        except OSError as exc:
            raise SpringOptError(f"{out}: cannot create the folder ({exc.strerror})") from None

    # the work: per chain, the cells up to its last missing one; only the missing ones are written
    work = []
    for chain in chains(tmap.shape, chain_cells):
        missing = [not tmap.done[c] for c in chain]
        if any(missing):
            last = max(i for i, m in enumerate(missing) if m)
            work.append([(c, m) for c, m in zip(chain[:last + 1], missing)])
    pending = sum(m for chain in work for _, m in chain)

    _stop_requested.clear()
    t_start = time.perf_counter()
    cpu = [0.0]  # CPU seconds of the workers in the cells of this session (recomputed ones included)
    meta = dict(settings, version=_package_version(), cells_total=int(np.prod(tmap.shape)),
                cells_done=tmap.cells_done, complete=tmap.complete, state="running",
                wall_s=previous_wall, cell_cpu_s=previous_cpu, sessions=sessions,
                workers=workers, scheduler=scheduler if isinstance(scheduler, str) else None)

    def save_json(state):
        if json_path is not None:
            meta.update(state=state, cells_done=tmap.cells_done, complete=tmap.complete,
                        wall_s=round(previous_wall + time.perf_counter() - t_start, 3),
                        cell_cpu_s=round(previous_cpu + cpu[0], 3))
            _write_json(json_path, meta)

    save_json("running")
    estimate = ESTIMATE_AFTER_CELLS if progress is not False and pending > 2 * ESTIMATE_AFTER_CELLS else None
    if progress is None:
        progress = sys.stderr.isatty()
    bar = Progress(pending, bool(progress) and pending > 0, estimate_after=estimate)
    if on_start is not None:
        on_start(pending)

    client = None
    executor = None
    csv_file = None
    state = "failed"
    try:
        if work:
            if pending >= PRECOMPILE_CELLS:  # before the workers start, so that every worker loads them
                from .design import precompile

                precompile(problem, topologies, objective, task_shape.harmonics if task_shape else 1,
                           tmap.limits)
            if scheduler is not None:
                executor, slots, client = dask_executor(scheduler, workers)
            else:
                slots = min(workers or default_workers(), len(work))
                executor = local_executor(slots)
            meta["workers"] = slots
        if csv_path is not None:
            csv_file = open(csv_path, "a", newline="", encoding="utf-8")
            writer = csv.writer(csv_file, lineterminator="\n")
            if new_file:
                writer.writerow(columns)
                csv_file.flush()
        written, last_json = 0, time.perf_counter()
        queue = iter(work)
        active = {}  # future -> (chain, position in chain)

        def submit(chain, position, warm):
            cell = chain[position][0]
            job = CellJob(problem, objective, topologies, bounds, cell, float(offsets[cell[0]]),
                          float(amplitudes[cell[1]]), float(freqs[cell[2]]), warm, tmap.limits, task_shape)
            active[executor.submit(solve_cell, job)] = (chain, position)

        def start_next_chain():
            chain = next(queue, None)
            if chain is not None:
                submit(chain, 0, None)

        for _ in range(slots if work else 0):
            start_next_chain()
        while active:
            finished, _ = wait(list(active), timeout=0.5, return_when=FIRST_COMPLETED)
            for future in finished:
                if _stop_requested.is_set():  # before writing: this cell may hold a swallowed interrupt
                    raise KeyboardInterrupt
                chain, position = active.pop(future)
                try:
                    result = future.result()
                except BrokenProcessPool:
                    raise SpringOptError("a worker process died (out of memory?); the finished cells "
                                         "are kept: continue with --resume") from None
                cpu[0] += result.get("cpu_s", 0.0)
                cell, emit = chain[position]
                if emit:
                    tmap.set_cell(cell, result["topologies"])
                    if csv_file is not None:
                        writer.writerow([_csv_cell(v) for v in tmap.cell_values(cell)])
                        csv_file.flush()
                    written += 1
                if position + 1 < len(chain):
                    submit(chain, position + 1, result["warm"])
                else:
                    start_next_chain()
            bar.update(written)
            if time.perf_counter() - last_json > JSON_EVERY_S:
                save_json("running")
                last_json = time.perf_counter()
        state = "complete" if tmap.complete else "incomplete"
    except KeyboardInterrupt:
        state = "interrupted"
        raise
    finally:
        bar.close()
        if executor is not None:
            if state in ("complete", "incomplete"):
                executor.shutdown(wait=True)
            else:
                stop_executor(executor)
        if client is not None:
            client.close()
        if csv_file is not None:
            csv_file.close()
        tmap.wall_s = previous_wall + time.perf_counter() - t_start
        save_json(state)
        if state in ("failed", "interrupted") and tmap.cells_done == 0:
            _remove_created(created)  # a failed start leaves nothing behind
    if out is not None and plots and tmap.complete:
        write_map_plots(tmap, out)
    return tmap


def request_stop() -> None:
    """Ask the running map to stop (e.g. from a signal handler): it raises KeyboardInterrupt before
    the next cell is written, even where a solver swallowed the interrupt the handler raised."""
    _stop_requested.set()


def write_map_plots(tmap: TopologyMap, out_dir) -> list[Path]:
    """map.png and map.pdf in ``out_dir`` (plots.plot_topology_map)."""
    from .plots import plot_topology_map

    paths = [Path(out_dir) / "map.png", Path(out_dir) / "map.pdf"]
    plot_topology_map(tmap, paths)
    return paths
