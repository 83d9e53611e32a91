"""Topology-selection maps: the optimal design of each topology over a grid of tasks, in parallel,
written row by row as cells finish, and resumable.

This module owns the map's computation: :func:`topology_map` (check the arguments, open or resume the
files, run the chains of cells on an executor, finish), one cell (:class:`CellJob`, :func:`solve_cell`),
the order of the cells and its chains, the progress line, and the map's figures. The result and its
files (map.csv, map.json, resuming) are ``map_store.py``'s; where the cells run is ``executors.py``'s.

Each cell is what ``optimise.design`` gives for that task (the same optimiser, ``optimise_topology``,
with the same starts), plus one warm start per topology: the optimum of a neighbouring cell.

Reproducibility. The cells are visited in a serpentine order (frequency up at the first offset, down
at the next, …; the offsets likewise turn at each amplitude), cut into chains of ``chain_cells``
consecutive cells. The first cell of a chain has no warm start; each later one is warm-started from
its predecessor in the chain. A cell's result therefore depends on its chain only: not on the number
of workers, on the scheduler (local processes or Dask), on the order in which chains finish, nor on
where a run was interrupted. A resumed run recomputes the finished part of an interrupted chain,
without writing it again, to hand the next cell the same warm start.

Nothing lost. A chain is one job (``solve_chain``), there are as many chains in flight as workers,
and a finished chain's cells are appended to map.csv and flushed at once. A kill loses at most the
chains in flight (``chain_cells`` cells each); Ctrl-C in a one-worker map keeps every finished cell.
``resume=True`` reads map.csv back (dropping a row cut by the kill), checks map.json for the same
problem, objective, topologies, bounds, ranges and chain length, and computes the missing cells only.
"""

from __future__ import annotations

import math
import os
import shutil
import sys
import threading
import time
import warnings
from concurrent.futures import FIRST_COMPLETED, CancelledError, wait
from concurrent.futures.process import BrokenProcessPool
from dataclasses import dataclass, replace
from pathlib import Path

import numpy as np

from .. import validate
from ..errors import SolverWarning, SpringOptError
from ..executors import (
    capped_workers,
    check_reachable,
    close_client,
    dask_executor,
    default_workers,
    local_executor,
    stop_executor,
)
from ..model.problem import Problem, load_problem
from ..model.topology import check_topology
from ..model.trajectory import Trajectory
from ..optimise.objectives import OBJECTIVES, Limits, check_objective
from ..optimise.tolerance import Tolerance, check_tolerance
from .map_store import MapStore, TopologyMap, design_columns, map_settings, stored_chain_cells

#: Cells per warm-start chain (module doc). A resumed run must use the value of the first run: without
#: one given, it takes map.json's (``map_store.stored_chain_cells``). Each chain's first cell costs
#: 3-4× a continued one (its PEA and SEA take the smooth NLP from the default starts): 32 instead of
#: 16 took 2-4 % off the 41 × 41 map's cell CPU and about 0.3 s off its wall (2026-12-21), while a
#: kill still loses at most 32 cells a worker and two workers still end within a chain of each other.
CHAIN_CELLS = 32
#: A map's topologies when none are named (without SPEA, which costs most; topology.DEFAULT_TOPOLOGIES is
#: design()'s default).
MAP_TOPOLOGIES = ("pea", "sea", "rigid")
#: The amplitude of a map without one: the paper's 15° [rad].
DEFAULT_AMPLITUDE_RAD = math.radians(15.0)
#: Maps with at least this many cells to compute compile the exact objectives in the background
#: (optimise.compile_in_background: a few seconds of CPU a Function once per machine, then ~10 ms a
#: cell less), the cells running interpreted meanwhile; smaller maps would spend more on the compiler
#: than they save. Compiled and interpreted values are identical.
PRECOMPILE_CELLS = 200
#: A map of more than twice this many cells to compute writes one estimate of its time once this many are
#: in (in practice after its first chain: a chain is one job, maps.CellRate).
ESTIMATE_AFTER_CELLS = 8
#: map.json is rewritten as chains finish, and at least this often while a map runs [s].
JSON_EVERY_S = 10.0
_stop_requested = threading.Event()  # set by request_stop, cleared when a map starts


# --- one cell (runs in a worker) -------------------------------------------------------------------------

@dataclass(frozen=True)
class CellJob:
    """Everything a worker needs for one cell; pickled to local processes or Dask workers."""

    problem: Problem
    objective: str
    topologies: tuple[str, ...]
    bounds: object            # optimise.Bounds
    index: tuple[int, int, int]
    offset_rad: float
    amplitude_rad: float
    freq_rad_s: float
    warm: dict | None = None  # topology -> [(k_p, m_p, c_s) of the chain's previous cell, of the one before]
    limits: Limits = Limits()
    task_shape: Trajectory | None = None
    tolerance: Tolerance | None = None


def solve_cell(job: CellJob) -> dict:
    """The optimal design of each topology for one cell, as ``optimise.design`` computes it, continued
    from the chain's previous cells: their optima, and the linear extrapolation of the last two, are
    the predictors of ``optimise.optimise_design`` (a predictor–corrector step where one of them beats
    the default starts). Returns {"index", "wall_s", "cpu_s" (the worker's CPU time), "topologies":
    {topology: {value, design values, status}}, "warm": {topology: [model variables of this cell, of
    the previous one]}, "interpreted": whether a Function it ran still awaited its library}. An
    exception in one topology is that topology's status. Each cell first switches to the libraries
    compiled in the background since the last one (``refresh_compiled``): the same values either way."""
    from ..model import compiled
    from ..model.period import evaluate, unrolled_derivatives_first
    from ..model.topology import Design
    from ..optimise.case import Case
    from ..optimise.design import nominal_results, optimise_topology, refresh_compiled

    refresh_compiled()  # a library compiled in the background since the last cell (here or in the parent)
    t0, cpu0 = time.perf_counter(), time.process_time()
    task = cell_task(job.task_shape, job.offset_rad, job.amplitude_rad, job.freq_rad_s)
    metric = OBJECTIVES[job.objective].metric
    warm = job.warm or {}
    out, variables, done = {}, {}, {}
    # a map makes many calls of the polish's derivatives: their cheap-to-call form from the first cell,
    # so that a cell's values do not depend on the cells its worker ran before
    with warnings.catch_warnings(), unrolled_derivatives_first():  # a failed solve shows in the status column
        warnings.simplefilter("ignore", SolverWarning)
        rigid_value = evaluate(Design("rigid"), task, problem=job.problem).metrics[metric]
        for t in sorted(job.topologies, key=lambda name: name == "spea"):  # SPEA last, as design()
            starts = _design_starts(t, nominal_results(done), job.bounds)  # as without a tolerance
            history = [np.array(x, float) for x in warm.get(t) or []]
            predictors = None
            if history and (t != "spea" or starts):  # design() gives SPEA no default starts beside given ones
                predictors = history[:1] + ([2 * history[0] - history[1]] if len(history) > 1 else [])
            try:
                d = optimise_topology(Case(job.problem, task, t, job.objective, job.limits, job.bounds),
                                      rigid_value, starts, predictors, job.tolerance)
            except Exception as exc:  # noqa: BLE001 - one bad cell must not end a long map
                out[t] = {"value": None, **{c: None for c in design_columns(t)},
                          "status": " ".join(f"error: {type(exc).__name__}: {exc}".split())}
                continue
            done[t] = d
            nominal = d.design if d.tolerance is None else d.tolerance.nominal_design  # the chain continues it
            variables[t] = [tuple(float(v) for v in nominal.model_variables())] + [
                tuple(x) for x in history[:1]]
            out[t] = _cell_entry(t, d)
    return {"index": job.index, "wall_s": time.perf_counter() - t0, "cpu_s": time.process_time() - cpu0,
            "worker": os.getpid(), "topologies": out, "warm": variables, "interpreted": compiled.interpreted() > 0}


def solve_chain(jobs: list[CellJob]) -> list[dict]:
    """The cells of one chain in order (``solve_cell``), each warm-started from the one before, the
    first from its own ``warm``: one job, so that a worker does not wait for the parent between cells
    (a round trip per cell cost the 41 × 41 map about 1.4 s of its 8.4 s, 2026-12-15). Where the chain
    runs in this process (one worker), Ctrl-C or a stop request (``request_stop``) ends it early: the
    cells finished before are returned, the one in flight is dropped (a solver may have swallowed the
    interrupt in it)."""
    results, warm = [], jobs[0].warm if jobs else None
    for job in jobs:
        try:
            result = solve_cell(replace(job, warm=warm))
        except KeyboardInterrupt:
            _stop_requested.set()
        if _stop_requested.is_set():
            break
        results.append(result)
        warm = result["warm"]
    return results


def cell_task(shape, offset_rad: float, amplitude_rad: float, freq_rad_s: float) -> Trajectory:
    """A cell's task: the sinusoid of eq. (15), or ``shape`` moved to the offset (its mean), scaled to
    the amplitude (its half peak-to-peak range) and played at the frequency (its fundamental)."""
    if shape is None:
        return Trajectory.sinusoid(offset_rad, amplitude_rad, freq_rad_s)
    return shape.reshaped(offset_rad, amplitude_rad, freq_rad_s)


def _design_starts(topology, done: dict, bounds) -> list | None:
    """The starts optimise.design() gives the SPEA from the PEA and SEA optima (None for the others)."""
    from ..optimise.starts import spea_starts

    return spea_starts(done, bounds) if topology == "spea" else None


def _cell_entry(topology: str, d) -> dict:
    values = d.design.to_dict()
    status = d.solver.status
    if d.on_bound:
        status += " (" + "; ".join(d.on_bound) + ")"
    if d.violations:
        status += " (infeasible: " + "; ".join(d.violations) + ")"
    band = {} if d.tolerance is None else {"worst": d.tolerance.worst, "mean": d.tolerance.mean}
    return {"value": float(d.fun), **band, **{c: values.get(c) for c in design_columns(topology)},
            "status": status, "on_bound": "; ".join(d.on_bound)}


def _cell_job(tmap: TopologyMap, bounds, index) -> CellJob:
    """The job of the cell at ``index`` of ``tmap``, without a warm start (``solve_chain`` hands each
    cell its predecessor's)."""
    return CellJob(tmap.problem, tmap.objective, tmap.topologies, bounds, index,
                   float(tmap.offsets_rad[index[0]]), float(tmap.amplitudes_rad[index[1]]),
                   float(tmap.freqs_rad_s[index[2]]), None, tmap.limits, tmap.task_shape, tmap.tolerance)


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


def _missing_work(tmap: TopologyMap, chain_cells: int) -> list[list[tuple[tuple, bool]]]:
    """Per chain with a missing cell, its cells up to the last missing one, each with whether it is
    missing: only the missing ones are written, the others are recomputed for their warm starts."""
    work = []
    for chain in chains(tmap.shape, chain_cells):
        missing = [not tmap.done[c] for c in chain]
        if any(missing):
            last = max(i for i, m in enumerate(missing) if m)
            work.append([(c, m) for c, m in zip(chain[:last + 1], missing)])  # noqa: B905 (the chain up to its last missing cell)
    return work


# --- progress --------------------------------------------------------------------------------------------

#: The progress bar's width at most [characters]; narrower where the terminal is (``Progress``).
BAR_WIDTH = 24


def _columns(stream) -> int:
    """The width of the terminal ``stream`` writes to [characters]: $COLUMNS if set, else the terminal's,
    else shutil.get_terminal_size's fallback of 80."""
    if "COLUMNS" not in os.environ:
        try:
            columns = os.get_terminal_size(stream.fileno()).columns
        except (OSError, ValueError):  # not a terminal (io.UnsupportedOperation is both)
            columns = 0
        if columns > 0:
            return columns
    return shutil.get_terminal_size().columns


class Progress:
    """'  412/1681 cells  [####......]  3.1 cells/s  7m05s left' on one line of ``stream``. The rate is
    the caller's (``update(done, rate=...)``), or counts from the first finished cell (worker start-up
    and NLP builds are not a per-cell cost). ``note`` is shown after the bar (e.g. "compiling");
    ``say`` writes one line of its own where ``messages``. The one estimate line (``estimate_after``)
    names the rate's ``mode`` where the caller gives one, and is written again when the mode turns
    from "interpreted" to "compiled" (the compiled library took over: a new rate)."""

    def __init__(self, total: int, enabled: bool, stream=None, every_s: float = 0.2,
                 estimate_after: int | None = None, unit: str = "cells", messages: bool = False):
        self.total, self.enabled, self.stream, self.unit = total, enabled, stream or sys.stderr, unit
        self.every_s, self.last, self.done = every_s, 0.0, 0
        self.first = None  # (time, cells) at the first finished cell
        self.given_rate = None  # the caller's rate [unit/s], if any
        self.estimate_after = estimate_after  # cells after which one estimate line is written (None: never)
        self.estimated_mode = None  # the mode of the estimate line written, if any
        self.messages, self.note = messages, ""

    def say(self, text: str) -> None:
        """One line of its own (where ``messages``), the bar continuing below it."""
        if self.messages:
            self.stream.write(f"\r  {text}\n")
            self.stream.flush()

    def update(self, done: int, force: bool = False, rate: float | None = None, mode: str | None = None) -> None:
        now = time.perf_counter()
        if self.first is None and done > 0:
            self.first = (now, done)
        self.done = done
        self.given_rate = rate if rate is not None else self.given_rate
        again = self.estimated_mode == "interpreted" and mode == "compiled" and done < self.total
        if (again or self.estimate_after is not None and done >= self.estimate_after) and self._rate(now) > 0:
            rate, self.estimate_after, self.estimated_mode = self._rate(now), None, mode
            how = {None: f"from the first {done}", "interpreted": f"from the first {done}, interpreted",
                   "compiled": f"compiled, after {done}"}[mode]
            self.stream.write(f"\r  estimate: {self.total} {self.unit} at {rate:.3g} {self.unit}/s ({how}): "
                              f"{_duration(self.total / rate)} in all, "
                              f"{_duration((self.total - done) / rate)} left\n")
            self.stream.flush()
        if not self.enabled or (not force and now - self.last < self.every_s):
            return
        self.last = now
        rate = self._rate(now)
        left = (self.total - done) / rate if rate > 0 else math.nan
        note = f" {self.note}".replace("{", "{{").replace("}", "}}") if self.note else ""
        line = f"  {done}/{self.total} {self.unit}  [{{bar}}]  {rate:.2f} {self.unit}/s  {_duration(left)} left{note} "
        columns = _columns(self.stream)
        width = max(0, min(BAR_WIDTH, columns - 1 - (len(line) - len("{bar}"))))  # a line that never wraps
        filled = int(width * done / self.total) if self.total else width
        bar = "#" * filled + "." * (width - filled)
        self.stream.write("\r" + line.format(bar=bar)[:columns - 1])
        self.stream.flush()

    def _rate(self, now: float) -> float:
        """The caller's rate, else cells per second since the first finished cell (0 before a second one)."""
        if self.given_rate is not None:
            return self.given_rate
        if self.first is not None and now > self.first[0] and self.done > self.first[1]:
            return (self.done - self.first[1]) / (now - self.first[0])
        return 0.0

    def close(self) -> None:
        if self.enabled:
            self.update(self.done, force=True)
            self.stream.write("\n")
            self.stream.flush()


class CellRate:
    """Cells per second of ``slots`` workers, from the cells' own wall times: a chain's cells arrive
    together, so their arrival times say little. The first cell of each worker process is left out
    (it builds the NLPs and Functions that the others reuse). Cells that ran interpreted while their
    library was compiling, and compiled ones, are counted apart: the rate is the compiled cells' once
    there are any (``mode``)."""

    def __init__(self, slots: int):
        self.slots, self.workers = slots, set()
        self.wall_s = {"interpreted": 0.0, "compiled": 0.0}
        self.count = {"interpreted": 0, "compiled": 0}
        self.cells = 0

    def add(self, result: dict) -> None:
        worker = result.get("worker")
        if worker not in self.workers:
            self.workers.add(worker)
            return
        mode = "interpreted" if result.get("interpreted") else "compiled"
        self.wall_s[mode] += result.get("wall_s", 0.0)
        self.count[mode] += 1
        self.cells += 1

    @property
    def mode(self) -> str:
        """"compiled" once a cell ran on every library it looked up, else "interpreted"."""
        return "compiled" if self.count["compiled"] else "interpreted"

    def cells_per_s(self) -> float | None:
        wall = self.wall_s[self.mode]
        return self.slots * self.count[self.mode] / wall if wall > 0 else None


def _duration(seconds: float) -> str:
    if not math.isfinite(seconds):
        return "--"
    seconds = int(round(seconds))
    if seconds >= 3600:
        return f"{seconds // 3600}h{seconds % 3600 // 60:02d}m"
    return f"{seconds // 60}m{seconds % 60:02d}s" if seconds >= 60 else f"{seconds}s"


# --- the map ---------------------------------------------------------------------------------------------

def _axis(values, name: str, accepted=None, positive=False, nonnegative=False) -> np.ndarray:
    """One axis of the map: numbers (not a range text: the CLI parses those), at least one, strictly
    increasing, each in the ``accepted`` range (validate.py, in SI)."""
    if isinstance(values, (str, bytes)):
        raise SpringOptError(f"{name} must be numbers (a list or array, SI), got the text {values!r}; "
                             f"spring_opt.cli.ranges.parse_range turns START:STOP:STEP into values")
    try:
        a = np.atleast_1d(np.asarray(values, dtype=float))
    except (TypeError, ValueError):
        raise SpringOptError(f"{name} must be numbers (a list or array, SI), got {type(values).__name__}") from None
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
    if accepted is not None:
        accepted.check_si_span(name, a)
    return a


def _checked_design_options(problem, objective: str, topologies, bounds, freq_rad_s: float) -> tuple:
    """(problem, topologies without repeats, bounds) checked for a map; one-line errors. Without
    ``bounds``, the box of the map's highest frequency ``freq_rad_s`` (one box for every cell:
    optimise.design.default_bounds)."""
    from ..optimise.design import check_bounds, default_bounds

    problem = load_problem(problem)
    check_objective(objective)
    if isinstance(topologies, str):  # one name, as design() takes it
        topologies = (topologies,)
    topologies = tuple(dict.fromkeys(check_topology(t) for t in topologies))
    if not topologies:
        raise SpringOptError("no topology to map")
    bounds = check_bounds(default_bounds(problem, freq_rad_s) if bounds is None else bounds)
    if bounds.gear_ratio is not None:
        raise SpringOptError("maps keep the problem's gear ratio (map.csv has no column for it): "
                             "give bounds without gear_ratio, or a problem with the ratio you want")
    return problem, topologies, bounds


def _check_run_options(chain_cells, workers, resume: bool, out_dir, scheduler, task_shape) -> None:
    """One-line errors for the options of the run, before any file is touched (a scheduler address is
    tried: nothing listening there is an error within seconds)."""
    if not (isinstance(chain_cells, int) and chain_cells >= 1):
        raise SpringOptError(f"chain_cells must be a positive whole number, got {chain_cells!r}")
    if workers is not None and not (isinstance(workers, int) and workers >= 1):
        raise SpringOptError(f"workers must be a positive whole number, got {workers!r}")
    if resume and out_dir is None:
        raise SpringOptError("resume needs an output folder")
    if isinstance(scheduler, str):
        check_reachable(scheduler)
    if task_shape is not None and not isinstance(task_shape, Trajectory):
        raise SpringOptError(f"task_shape must be a Trajectory, got {type(task_shape).__name__}")


def topology_map(offsets_rad, freqs_rad_s, *, amplitudes_rad=(DEFAULT_AMPLITUDE_RAD,), topologies=MAP_TOPOLOGIES,
                 objective: str = "energy_elec", problem=None, bounds=None, out_dir=None,
                 workers: int | None = None, resume: bool = False, scheduler=None, progress=None,
                 chain_cells: int | None = None, plots: bool = True, specs: dict | None = None,
                 on_start=None, limits: Limits | None = None, task_shape: Trajectory | None = None,
                 tolerance: Tolerance | None = None) -> TopologyMap:
    """The optimal design of each topology on every cell of offsets × amplitudes × frequencies
    (``offsets_rad``, ``amplitudes_rad`` [rad], ``freqs_rad_s`` [rad/s]; the files write degrees).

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
    ``tolerance``: the springs' manufacturing tolerance (optimise.tolerance): each cell stores the robust
    designs, their band's worst and mean (extra map.csv columns), and its best is by the band's worst
    (or mean); map.json records it, and a resume with another tolerance is refused.
    ``chain_cells``: cells per warm-start chain (default CHAIN_CELLS; a resume without it takes
    map.json's).
    Interrupting (KeyboardInterrupt) keeps every finished cell in map.csv and re-raises.
    """
    if chain_cells is None:  # a resumed map keeps the chains it was made with
        chain_cells = (resume and out_dir is not None and stored_chain_cells(out_dir)) or CHAIN_CELLS
    offsets = _axis(offsets_rad, "offsets", validate.OFFSET)
    freqs = _axis(freqs_rad_s, "frequencies", validate.FREQ, positive=True)
    amplitudes = _axis(amplitudes_rad, "amplitudes", validate.AMPLITUDE, nonnegative=True)
    problem, topologies, bounds = _checked_design_options(problem, objective, topologies, bounds, float(freqs[-1]))
    _check_run_options(chain_cells, workers, resume, out_dir, scheduler, task_shape)
    tmap = TopologyMap.empty(offsets, amplitudes, freqs, topologies, objective, problem, limits or Limits(),
                             task_shape, check_tolerance(tolerance))
    store = MapStore.open(out_dir, map_settings(tmap, bounds, chain_cells, specs or {}), tmap, resume)
    try:
        work = _missing_work(tmap, chain_cells)
        pending = sum(m for chain in work for _, m in chain)
        _stop_requested.clear()
        store.start(tmap, workers, scheduler)
        bar = _progress_bar(progress, pending)
        if on_start is not None:
            on_start(pending)
        _compute(tmap, bounds, work, pending, store, bar, workers, scheduler)
    finally:
        if store.lock is not None:  # released by store.close, unless the run failed before it
            store.lock.release()
    if store.folder is not None and plots and tmap.complete:
        write_map_plots(tmap, store.folder)
    return tmap


def _progress_bar(progress, pending: int) -> Progress:
    """The bar of ``pending`` cells (``progress`` None: when stderr is a terminal; False: neither bar
    nor the one estimate line)."""
    estimate = ESTIMATE_AFTER_CELLS if progress is not False and pending > 2 * ESTIMATE_AFTER_CELLS else None
    talk = progress is not False
    if progress is None:
        progress = sys.stderr.isatty()
    return Progress(pending, bool(progress) and pending > 0, estimate_after=estimate, messages=talk)


def _compute(tmap: TopologyMap, bounds, work: list, pending: int, store: MapStore, bar: Progress, workers,
             scheduler) -> None:
    """Run ``work`` on workers started for it, then, however the run ends, stop them and close the
    files with the run's state: complete, incomplete, interrupted (re-raised) or failed (raised)."""
    executor = client = None
    state = "failed"
    try:
        if work:
            executor, slots, client = _start_workers(tmap, pending, len(work), workers, scheduler)
            store.meta["workers"] = slots
        store.open_rows()
        if work:
            _run_chains(tmap, bounds, work, executor, slots, store, bar,
                        lambda: _compile_in_background(tmap, pending, bar), inline=client is None and slots == 1)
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
            close_client(client)
        store.close(tmap, state)


def _compile_in_background(tmap: TopologyMap, pending: int, bar: Progress):
    """A large map starts compiling its exact Functions in the background (optimise.compile_in_background)
    and says so; its cells run interpreted meanwhile and switch as they start (``solve_cell``). Returns
    the compiles' ``compiled.Pending``, or None."""
    if pending < PRECOMPILE_CELLS:
        return None
    from ..optimise.design import compile_in_background

    compiling = compile_in_background(problem=tmap.problem, topologies=tmap.topologies, objective=tmap.objective,
                                      harmonics=tmap.task_shape.harmonics if tmap.task_shape else 1,
                                      limits=tmap.limits)
    if not compiling.count:
        return None
    bar.say(f"compiling {_kernels(compiling.count)} in the background; the cells run interpreted meanwhile")
    bar.note = "(compiling)"
    return compiling


def _compile_news(compiling, bar: Progress):
    """Once the background compile ended: one line saying so; returns None then, else ``compiling``."""
    if compiling is None or not compiling.ready():
        return compiling
    took = time.monotonic() - compiling.started
    if compiling.compiled:
        bar.say(f"compiled {compiling.compiled} of {_kernels(compiling.count)} in {took:.0f} s: the cells switch "
                f"to them as they start")
    else:
        bar.say(f"the compile gave no library after {took:.0f} s: the map stays interpreted")
    bar.note = ""
    return None


def _kernels(count: int) -> str:
    return f"{count} kernel" + ("s" if count != 1 else "")


def _start_workers(tmap: TopologyMap, pending: int, n_chains: int, workers, scheduler) -> tuple:
    """(executor, slots, Dask client to close or None): on the scheduler, else at most one local
    process per chain."""
    if scheduler is not None:
        return dask_executor(scheduler, workers)
    slots = min(capped_workers(workers or default_workers()), n_chains)
    return local_executor(slots), slots, None


def _run_chains(tmap: TopologyMap, bounds, work: list, executor, slots: int, store: MapStore,
                bar: Progress, start_compile=lambda: None, inline: bool = False) -> None:
    """Run the chains of ``work`` on ``executor``, ``slots`` chains at a time, each chain one job
    (``solve_chain``); every missing cell of a chain goes into ``tmap`` and map.csv as the chain
    finishes. A stop request (``request_stop``) raises KeyboardInterrupt once the cells returned are
    written. ``start_compile()`` starts the background compile (or returns None): before the first
    chain where the chains run in this process (``inline``), else just after the first are submitted."""
    queue = iter(work)
    active = {}  # future -> chain

    def start_next_chain():
        chain = next(queue, None)
        if chain is not None:
            jobs = [_cell_job(tmap, bounds, cell) for cell, _ in chain]
            active[executor.submit(solve_chain, jobs)] = chain

    written, last_json = 0, time.perf_counter()
    rate = CellRate(slots)
    watch = getattr(executor, "watch", None)  # a Dask cluster's (executors.DaskWatch), set by dask_executor
    # the compile's C code is generated in this thread: where the chains run elsewhere, once they started
    compiling = start_compile() if inline else None
    for _ in range(slots):
        start_next_chain()
    if not inline:
        compiling = start_compile()
    watched = compiling is not None  # the estimate says which rate it uses, and is redone on the switch
    while active:
        compiling = _compile_news(compiling, bar)
        finished, _ = wait(list(active), timeout=0.5, return_when=FIRST_COMPLETED)
        for future in finished:
            chain = active.pop(future)
            try:
                results = future.result()
            except BrokenProcessPool:
                raise SpringOptError("a worker process died (out of memory?); the finished cells "
                                     "are kept: continue with --resume") from None
            except CancelledError:  # on Dask: the scheduler went away and cancelled it
                raise _cells_kept(watch.lost() if watch else SpringOptError("a chain was cancelled"),
                                  tmap, store) from None
            for (cell, emit), result in zip(chain, results):  # noqa: B905 (a stopped chain returns the cells it finished)
                store.cpu_s += result.get("cpu_s", 0.0)
                rate.add(result)
                if emit:
                    tmap.set_cell(cell, result["topologies"])
                    store.append(tmap, cell)
                    written += 1
            store.save(tmap, "running")  # cells_done as map.csv has it (before an inline executor's next chain)
            last_json = time.perf_counter()
            if _stop_requested.is_set():
                raise KeyboardInterrupt
            start_next_chain()
        if watch is not None and not finished:
            try:
                watch.check()
            except SpringOptError as exc:
                raise _cells_kept(exc, tmap, store) from None
        bar.update(written, rate=rate.cells_per_s(), mode=rate.mode if watched else None)
        if time.perf_counter() - last_json > JSON_EVERY_S:
            store.save(tmap, "running")
            last_json = time.perf_counter()


def _cells_kept(error: SpringOptError, tmap: TopologyMap, store: MapStore) -> SpringOptError:
    """``error`` with what the map keeps: the cells done and where."""
    where = f" kept in {store.csv_path}: continue with --resume" if store.csv_path is not None else " done"
    return SpringOptError(f"{error}; {tmap.cells_done} of {tmap.done.size} cells{where}")


def request_stop() -> None:
    """Ask the running map to stop (e.g. from a signal handler): it raises KeyboardInterrupt before
    the next cell is written, even where a solver swallowed the interrupt the handler raised."""
    _stop_requested.set()


def write_map_plots(tmap: TopologyMap, out_dir) -> list[Path]:
    """map.png and map.pdf in ``out_dir`` (plots.plot_topology_map)."""
    from ..plots import plot_topology_map

    paths = [Path(out_dir) / "map.png", Path(out_dir) / "map.pdf"]
    plot_topology_map(tmap, paths)
    return paths
