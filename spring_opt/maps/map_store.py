"""A topology map's result and its files: the :class:`TopologyMap` arrays, map.csv and map.json.

The grid is offsets θ_o [rad] × amplitudes θ_a [rad] × frequencies ω [rad/s] (map.csv and map.json
write the angles in degrees, ``file_degrees``); every array of a :class:`TopologyMap` is shaped
``(n_offset, n_amplitude, n_freq)``, the order of map.csv's first three columns.

This module owns map.csv's columns and how a value is written there (reading back to the same float),
map.json's settings (what a resumed run must share with the first) and its running record (state,
cells done, wall and CPU time over the sessions), and resuming: the settings check, dropping a last
row cut by a kill, keeping the first row of a cell written twice, parsing the rows back into a map.
:class:`MapStore` is one run's view of a folder; :func:`read_map` reads a folder back. What is
computed, and in which order, is ``maps.py``'s.
"""

from __future__ import annotations

import contextlib
import csv
import io
import json
import math
import os
import re
import tempfile
import time
import warnings
from dataclasses import dataclass, field, fields
from importlib.metadata import PackageNotFoundError, version
from pathlib import Path

import numpy as np

from ..errors import SpringOptError, read_input_file, read_input_text
from ..model.problem import Problem
from ..model.topology import TOPOLOGY_SPECS
from ..model.trajectory import Trajectory
from ..optimise.objectives import OBJECTIVES, Limits
from ..optimise.tolerance import Tolerance
from .folder_lock import FolderLock, is_locked

MAP_CSV = "map.csv"
MAP_JSON = "map.json"
_AXES = ("offset_deg", "amplitude_deg", "freq_rad_s")


def file_degrees(angle_rad: float) -> float:
    """An angle [rad] in degrees as the files and figures write it [deg]: rounded to 12 significant
    digits, as cli/ranges.py rounds a range, so that the degrees a range gave come back exactly (a bare
    degrees(radians(x)) differs from x in the last bit for about one value in eight)."""
    return float(f"{math.degrees(angle_rad):.12g}") + 0.0  # + 0.0: no negative zero


# --- columns -------------------------------------------------------------------------------------------

def design_columns(topology: str) -> tuple[str, ...]:
    """Design value columns of one topology, without its prefix: k_p, theta_nl_deg, k_s as it has them."""
    return tuple("theta_nl_deg" if k == "theta_nl_rad" else k for k in TOPOLOGY_SPECS[topology].design_keys)


def map_columns(topologies, objective: str, tolerance: bool = False, on_bound: bool = True) -> list[str]:
    """map.csv's header: the task, then per topology its objective metric (with a spring ``tolerance``
    also its band's worst and mean), design values, status and the bounds its design sits on ("; "-joined
    phrases of optimise.design.bound_flags, empty if none), then best and margin (second best ÷ best).
    ``on_bound=False``: the header of a map written before the on_bound columns existed (its rows still
    carry the phrases in the status, ``status_bounds``)."""
    metric = OBJECTIVES[objective].metric
    columns = list(_AXES)
    for t in topologies:
        band = [f"{t}_worst_{metric}", f"{t}_mean_{metric}"] if tolerance else []
        columns += [f"{t}_{metric}"] + band + [f"{t}_{c}" for c in design_columns(t)] + [f"{t}_status"]
        columns += [f"{t}_on_bound"] if on_bound else []
    return columns + ["best", "margin"]


def status_bounds(status: str) -> str:
    """The bound phrases a cell's status carries, "; "-joined ("" if none): the status is the solver's
    with " (phrase; phrase)" for the bounds and " (infeasible: …)" for the limits (maps._cell_entry)."""
    groups = re.findall(r" \(([^()]*)\)", status or "")
    return "; ".join(g for g in groups if not g.startswith("infeasible:") and " bound" in g)


# --- the result ------------------------------------------------------------------------------------------

@dataclass
class TopologyMap:
    """Optimal designs over a grid of tasks; arrays shaped (n_offset, n_amplitude, n_freq), NaN (and
    '' in the string arrays) where a cell is not done."""

    offsets_rad: np.ndarray
    amplitudes_rad: np.ndarray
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
    tolerance: Tolerance | None = None    # the springs' tolerance: each cell's designs are the robust ones
    worst: dict = field(repr=False, default_factory=dict)  # with a tolerance: topology -> the band's worst
    mean: dict = field(repr=False, default_factory=dict)   # with a tolerance: topology -> the band's mean
    #: topology -> str array: the bounds its design sits on, "; "-joined phrases ("" if none or not done)
    on_bound: dict = field(repr=False, default_factory=dict)
    #: map.json's state as read back (``map_state``: a "running" map whose process is gone reads "killed");
    #: None for a map computed here
    state: str | None = None

    @classmethod
    def empty(cls, offsets_rad, amplitudes_rad, freqs_rad_s, topologies, objective, problem, limits=Limits(),
              task_shape=None, tolerance=None):
        shape = (len(offsets_rad), len(amplitudes_rad), len(freqs_rad_s))

        def nan():
            return np.full(shape, np.nan)

        return cls(np.asarray(offsets_rad, float), np.asarray(amplitudes_rad, float),
                   np.asarray(freqs_rad_s, float), tuple(topologies), objective, problem,
                   values={t: nan() for t in topologies},
                   designs={t: {c: nan() for c in design_columns(t)} for t in topologies},
                   status={t: np.full(shape, "", dtype=object) for t in topologies},
                   best=np.full(shape, "", dtype=object), margin=nan(), limits=limits, task_shape=task_shape,
                   tolerance=tolerance, worst={t: nan() for t in topologies} if tolerance else {},
                   mean={t: nan() for t in topologies} if tolerance else {},
                   on_bound={t: np.full(shape, "", dtype=object) for t in topologies})

    @property
    def offsets_deg(self) -> np.ndarray:
        """The offsets as map.csv and the figures write them [deg] (``file_degrees``)."""
        return np.array([file_degrees(v) for v in self.offsets_rad])

    @property
    def amplitudes_deg(self) -> np.ndarray:
        """The amplitudes as map.csv and the figures write them [deg] (``file_degrees``)."""
        return np.array([file_degrees(v) for v in self.amplitudes_rad])

    @property
    def metric(self) -> str:
        return OBJECTIVES[self.objective].metric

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

    def bound_cells(self, topology: str) -> np.ndarray:
        """Boolean array: the cells where ``topology``'s design sits on a bound of the search."""
        return self.on_bound[topology] != ""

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
            if self.tolerance is not None:
                row += [self.worst[t][index], self.mean[t][index]]
            row += [self.designs[t][c][index] for c in design_columns(t)]
            row += [self.status[t][index], self.on_bound[t][index]]
        return row + [self.best[index], self.margin[index]]

    def set_cell(self, index, per_topology: dict) -> None:
        """Store one cell's results (``per_topology``: topology -> {value, design values, status[,
        on_bound]}, with a tolerance also worst and mean; without on_bound, the phrases the status carries)
        and derive best and margin from them: by the objective, with a tolerance by the band's worst (or
        mean) that the robust designs minimise."""
        for t in self.topologies:
            r = per_topology[t]
            self.values[t][index] = _float(r["value"])
            if self.tolerance is not None:
                self.worst[t][index], self.mean[t][index] = _float(r.get("worst")), _float(r.get("mean"))
            for c in design_columns(t):
                self.designs[t][c][index] = _float(r[c])
            self.status[t][index] = r["status"]
            self.on_bound[t][index] = r.get("on_bound", status_bounds(r["status"]))
        by = self.values if self.tolerance is None else getattr(self, self.tolerance.objective)
        ranked = sorted((by[t][index], i, t) for i, t in enumerate(self.topologies)
                        if math.isfinite(by[t][index]) and _feasible_status(self.status[t][index]))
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
        from ..model import natural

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
    """A done cell whose design solved without error and meets the limits (see ``maps._cell_entry``)."""
    return bool(status) and not status.startswith("error") and "(infeasible:" not in status


# --- one run's files ---------------------------------------------------------------------------------------

class MapStore:
    """map.csv and map.json of one run of a map in ``folder`` (None: no files, the map stays in memory).

    ``open`` checks the folder and, to resume, fills the map from map.csv; ``start`` writes map.json
    ("running") and starts the session's clock; ``open_rows`` opens map.csv for appending; ``append``
    writes one cell and flushes it; ``save`` rewrites map.json; ``close`` ends the run with its state
    and removes what the run created if it ends before any cell is done."""

    def __init__(self, folder, settings: dict):
        self.folder = None if folder is None else Path(folder)
        self.settings = settings
        self.columns = settings["columns"]
        self.csv_path = self.json_path = None
        self.previous_wall_s, self.previous_cpu_s, self.sessions, self.new_file = 0.0, 0.0, 1, True
        self.created = []  # what this session creates: removed again if it ends before any cell is done
        self.meta = {}
        self.cpu_s = 0.0  # CPU seconds of the workers in the cells of this session (recomputed ones included)
        self._t_start = time.perf_counter()
        self._file = self._writer = None
        self.lock = None  # the folder's FolderLock while the run holds it

    @classmethod
    def open(cls, folder, settings: dict, tmap: TopologyMap, resume: bool) -> MapStore:
        """The store of a run in ``folder``: an existing map.csv is an error unless ``resume``, which
        reads it into ``tmap`` after checking map.json's settings against ``settings``."""
        if folder is not None and not str(folder).strip():  # Path("") would be the current folder
            raise SpringOptError("out_dir is empty: give a folder name")
        store = cls(folder, settings)
        if folder is None:
            return store
        out = store.folder
        if out.exists() and not out.is_dir():
            raise SpringOptError(f"{out} exists and is not a folder")
        store.csv_path, store.json_path = out / MAP_CSV, out / MAP_JSON
        new_folder = [out] if not out.exists() else []
        try:
            out.mkdir(parents=True, exist_ok=True)
        except OSError as exc:
            raise SpringOptError(f"{out}: cannot create the folder ({exc.strerror})") from None
        store.lock = FolderLock.acquire(out)  # before anything is read: one map at a time in a folder
        store.created = [p for p in (store.csv_path, store.json_path) if not p.exists()] + new_folder
        try:
            if store.csv_path.exists() and not resume:
                raise SpringOptError(f"{store.csv_path} exists: continue it with --resume, or choose another folder")
            _check_writable(store.csv_path, store.json_path)
            if resume and store.csv_path.exists():
                store._resume(tmap)
        except BaseException:
            store.lock.release()
            _remove_created(new_folder)
            raise
        return store

    def _resume(self, tmap: TopologyMap) -> None:
        """Check map.json, fill ``tmap`` from map.csv (the first row of a cell written twice wins, the
        others are removed from the file with one warning) and carry on the sessions' record."""
        csv_path, json_path = self.csv_path, self.json_path
        if not json_path.exists():
            raise SpringOptError(f"--resume: {json_path} is missing, cannot check {csv_path}")
        previous = _read_json(json_path)
        _check_same(previous, self.settings, json_path)
        legacy = map_columns(tmap.topologies, tmap.objective, tmap.tolerance is not None, on_bound=False)
        header, rows = _read_csv(csv_path, self.columns, legacy)
        kept = _load_rows(tmap, rows, csv_path, header)
        if len(kept) < len(rows):
            warnings.warn(f"--resume: {csv_path} had {len(rows) - len(kept)} duplicated rows; kept the "
                          f"first of each cell and removed the others from the file",
                          stacklevel=4)  # the caller of maps.topology_map (through open)
        if header != self.columns:  # written before the on_bound columns: rewritten with them
            kept = [[_csv_cell(v) for v in tmap.cell_values(_row_index(tmap, row, csv_path, line))]
                    for line, row in enumerate(kept, 2)]
        if len(kept) < len(rows) or header != self.columns:
            _rewrite_csv(csv_path, self.columns, kept)
            rows = kept
        self.previous_wall_s, self.sessions = float(previous.get("wall_s", 0.0)), int(previous.get("sessions", 0)) + 1
        self.previous_cpu_s = float(previous.get("cell_cpu_s", 0.0))
        self.new_file = not rows and csv_path.stat().st_size == 0

    def start(self, tmap: TopologyMap, workers, scheduler) -> None:
        """Start the session's clock and write map.json, state "running"."""
        self._t_start = time.perf_counter()
        self.meta = dict(self.settings, version=_package_version(), cells_total=int(np.prod(tmap.shape)),
                         cells_done=tmap.cells_done, complete=tmap.complete, state="running",
                         wall_s=self.previous_wall_s, cell_cpu_s=self.previous_cpu_s, sessions=self.sessions,
                         workers=workers, scheduler=scheduler if isinstance(scheduler, str) else None,
                         pid=os.getpid())
        self.save(tmap, "running")

    def wall_s(self) -> float:
        """The map's wall time over all its sessions, this one until now [s]."""
        return self.previous_wall_s + time.perf_counter() - self._t_start

    def save(self, tmap: TopologyMap, state: str) -> None:
        """Rewrite map.json (at once: a kill leaves the old file or the new) with ``state``."""
        if self.json_path is not None:
            self.meta.update(state=state, cells_done=tmap.cells_done, complete=tmap.complete,
                             wall_s=round(self.previous_wall_s + time.perf_counter() - self._t_start, 3),
                             cell_cpu_s=round(self.previous_cpu_s + self.cpu_s, 3))
            _write_json(self.json_path, self.meta)

    def open_rows(self) -> None:
        """Open map.csv for appending (its header first if the file is new)."""
        if self.csv_path is not None:
            self._file = open(self.csv_path, "a", newline="", encoding="utf-8")
            self._writer = csv.writer(self._file, lineterminator="\n")
            if self.new_file:
                self._writer.writerow(self.columns)
                self._file.flush()

    def append(self, tmap: TopologyMap, index) -> None:
        """Append the cell at ``index`` to map.csv and flush it."""
        if self._file is not None:
            self._writer.writerow([_csv_cell(v) for v in tmap.cell_values(index)])
            self._file.flush()

    def close(self, tmap: TopologyMap, state: str) -> None:
        """End the run: close map.csv, set the map's wall time, write map.json with ``state`` and, if the
        run failed or was interrupted before any cell was done, remove what it created."""
        if self._file is not None:
            self._file.close()
        tmap.wall_s = self.wall_s()
        self.save(tmap, state)
        if self.lock is not None:
            self.lock.release()
        if state in ("failed", "interrupted") and tmap.cells_done == 0:
            _remove_created(self.created)  # a failed start leaves nothing behind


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


def map_settings(tmap: TopologyMap, bounds, chain_cells: int, specs: dict) -> dict:
    """What a resumed run must share with the first (map.json)."""
    return {
        "problem": {"name": tmap.problem.name, "parameters": tmap.problem.parameters()},
        "model": tmap.problem.model_dict(),
        "objective": tmap.objective,
        "metric": tmap.metric,
        "topologies": list(tmap.topologies),
        "bounds": {"k_p": list(bounds.k_p), "theta_nl_deg": [math.degrees(b) for b in bounds.theta_nl_rad],
                   "k_s": list(bounds.k_s)},
        "ranges": {axis: {"spec": specs.get(axis), "values": [float(v) for v in values]}
                   for axis, values in zip(_AXES, (tmap.offsets_deg, tmap.amplitudes_deg, tmap.freqs_rad_s), strict=True)},
        "chain_cells": chain_cells,
        "limits": tmap.limits.to_dict(),
        "task_shape": None if tmap.task_shape is None else tmap.task_shape.to_dict(),
        "tolerance": None if tmap.tolerance is None else tmap.tolerance.to_dict(),
        "columns": map_columns(tmap.topologies, tmap.objective, tmap.tolerance is not None),
    }


def stored_chain_cells(out_dir) -> int | None:
    """The chain length map.json in ``out_dir`` records, if it is a file that reads (else None:
    opening the store then says what is wrong)."""
    path = Path(out_dir) / MAP_JSON
    try:
        value = _read_json(path).get("chain_cells") if path.is_file() else None
    except (OSError, SpringOptError, AttributeError):
        return None
    return value if isinstance(value, int) and not isinstance(value, bool) and value >= 1 else None


def _check_same(previous: dict, settings: dict, path: Path) -> None:
    for key in ("problem", "objective", "topologies", "bounds", "chain_cells", "limits", "task_shape", "tolerance"):
        if previous.get(key, {} if key == "limits" else None) != settings[key]:
            raise SpringOptError(f"--resume: {path} was made with another {key.replace('_', ' ')}; "
                                 f"use the same options or another output folder")
    for axis in _AXES:
        old = previous.get("ranges", {}).get(axis, {}).get("values")
        new = settings["ranges"][axis]["values"]
        if old is None or len(old) != len(new) or not np.allclose(old, new, rtol=1e-12, atol=1e-12):
            raise SpringOptError(f"--resume: {path} was made with another {axis} range; "
                                 f"use the same ranges or another output folder")


def _read_json(path: Path) -> dict:
    """map.json's content; one-line errors for a file that is not UTF-8 or not JSON (OSError passes)."""
    try:
        return json.loads(read_input_text(path, "map file", encoding="utf-8"))
    except UnicodeDecodeError:
        raise SpringOptError(f"{path}: not a text file (UTF-8)") from None
    except json.JSONDecodeError as exc:
        raise SpringOptError(f"{path}: not valid JSON ({exc})") from None


def _check_writable(csv_path: Path, json_path: Path) -> None:
    """Before any computing: what the run will write can be written. An existing map.csv opens for
    appending and is not a folder; map.json is not a folder, and its temporary (map.json.tmp, replaced
    into map.json at each save) can be created in the folder, and is not a folder itself."""
    for path in (csv_path, json_path, _tmp_path(json_path), _tmp_path(csv_path)):
        if path.is_dir():
            raise SpringOptError(f"{path}: is a folder; the map writes a file there (remove it, or choose "
                                 "another folder)")
        if path.exists() and not path.is_file():  # a FIFO would block the read of --resume
            raise SpringOptError(f"{path}: is not a regular file; the map writes a file there")
    try:
        if csv_path.exists():
            with open(csv_path, "r+b"):
                pass
        if csv_path.parent.is_dir():  # map.json.tmp is made there; tried under another name, as another
            with tempfile.TemporaryFile(dir=csv_path.parent):  # run's own .tmp must not be touched
                pass
    except OSError as exc:
        where = exc.filename or csv_path
        raise SpringOptError(f"{where}: cannot write the map there ({exc.strerror or exc}); nothing was "
                             "computed") from None


def _tmp_path(path: Path) -> Path:
    return path.with_name(path.name + ".tmp")


def _write_json(path: Path, data: dict) -> None:
    tmp = _tmp_path(path)
    try:
        tmp.write_text(json.dumps(data, indent=1, allow_nan=False) + "\n", encoding="utf-8")
        os.replace(tmp, path)
    except OSError as exc:  # no .tmp left behind
        with contextlib.suppress(OSError):
            tmp.unlink()
        raise SpringOptError(f"{path}: cannot write ({exc.strerror or exc})") from None


def _read_csv(path: Path, columns: list[str], legacy: list[str] | None = None) -> tuple[list[str], list[list[str]]]:
    """(header, rows) of map.csv, the header ``columns`` or else ``legacy`` (a map written before the
    on_bound columns); a last row cut by a kill is dropped from the file."""
    raw = read_input_file(path, "map file")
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
        return columns, []
    if header != columns and header != legacy:
        raise SpringOptError(f"--resume: {path} has other columns than this map "
                             f"(another objective or topologies?)")
    rows = []
    for line, row in enumerate(reader, 2):
        if len(row) != len(header):
            raise SpringOptError(f"{path}, line {line}: {len(row)} fields, expected {len(header)}")
        rows.append(row)
    return header, rows


def _rewrite_csv(path: Path, columns: list[str], rows: list[list[str]]) -> None:
    """map.csv with exactly these rows (replaced at once: a kill leaves the old file or the new)."""
    tmp = _tmp_path(path)
    try:
        with open(tmp, "w", newline="", encoding="utf-8") as f:
            writer = csv.writer(f, lineterminator="\n")
            writer.writerow(columns)
            writer.writerows(rows)
        os.replace(tmp, path)
    except OSError as exc:  # no .tmp left behind
        with contextlib.suppress(OSError):
            tmp.unlink()
        raise SpringOptError(f"{path}: cannot write ({exc.strerror or exc})") from None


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


def _row_index(tmap: TopologyMap, row: list[str], path: Path, line: int) -> tuple[int, int, int]:
    """The cell (i_offset, i_amplitude, i_freq) of one map.csv row."""
    axes = (tmap.offsets_deg, tmap.amplitudes_deg, tmap.freqs_rad_s)
    return tuple(_axis_index(a, row[i], path, line, axis) for i, (a, axis) in enumerate(zip(axes, _AXES, strict=True)))


def _load_rows(tmap: TopologyMap, rows: list[list[str]], path: Path, header: list[str]) -> list[list[str]]:
    """Fill ``tmap`` from map.csv rows under ``header`` (without on_bound columns: the phrases of the
    status); the rows used (the first of duplicated cells wins)."""
    position = {c: i for i, c in enumerate(header)}
    kept = []
    for line, row in enumerate(rows, 2):
        index = _row_index(tmap, row, path, line)
        if tmap.done[index]:
            continue
        kept.append(row)
        per_topology = {}
        try:
            for t in tmap.topologies:
                entry = {"value": _parse(row[position[f"{t}_{tmap.metric}"]]),
                         "status": row[position[f"{t}_status"]]}
                if tmap.tolerance is not None:
                    entry["worst"] = _parse(row[position[f"{t}_worst_{tmap.metric}"]])
                    entry["mean"] = _parse(row[position[f"{t}_mean_{tmap.metric}"]])
                if f"{t}_on_bound" in position:
                    entry["on_bound"] = row[position[f"{t}_on_bound"]]
                for c in design_columns(t):
                    entry[c] = _parse(row[position[f"{t}_{c}"]])
                per_topology[t] = entry
        except ValueError as exc:
            raise SpringOptError(f"{path}, line {line}: {exc}") from None
        tmap.set_cell(index, per_topology)
    return kept


def _parse(text: str) -> float | None:
    return None if text == "" else float(text)


def map_state(out_dir, meta: dict) -> str | None:
    """map.json's state, truthful: "running" only while a map holds the folder's lock (folder_lock); the
    file of a map killed outright (SIGKILL, a power cut) still says "running", and reads "killed"."""
    state = meta.get("state")
    return "killed" if state == "running" and not is_locked(out_dir) else state


def read_map(out_dir) -> TopologyMap:
    """The map in ``out_dir`` (map.json and map.csv), complete or not."""
    out = Path(out_dir)
    try:
        meta = _read_json(out / MAP_JSON)
    except OSError as exc:
        raise SpringOptError(f"{out / MAP_JSON}: cannot read ({exc.strerror})") from None
    parameters = meta["problem"]["parameters"]
    # a map made before the reversal term existed has no sea_reversal: it was the paper's reading
    problem = Problem(**{f.name: parameters.get(f.name, "paper" if f.name == "sea_reversal" else None)
                         for f in fields(Problem)})
    offsets_deg, amplitudes_deg, freqs = (np.array(meta["ranges"][axis]["values"], float) for axis in _AXES)
    shape = meta.get("task_shape")
    if shape is not None:  # Trajectory.to_dict is a task file's sinusoid or coefficient form
        from ..tasks.trajectory_fit import trajectory_from_table

        shape = trajectory_from_table(shape, f"{out / MAP_JSON}: task_shape", None).trajectory
    tmap = TopologyMap.empty(np.radians(offsets_deg), np.radians(amplitudes_deg), freqs, meta["topologies"],
                             meta["objective"], problem,
                             Limits.from_dict(meta.get("limits", {})), shape,
                             Tolerance.from_dict(meta["tolerance"]) if meta.get("tolerance") else None)
    tmap.wall_s = float(meta.get("wall_s", 0.0))
    tmap.state = map_state(out, meta)
    if (out / MAP_CSV).exists():
        header, rows = _read_csv(out / MAP_CSV, meta["columns"])
        _load_rows(tmap, rows, out / MAP_CSV, header)
    return tmap
