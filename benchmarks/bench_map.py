"""Speed of a topology-selection map, against the baselines of bench_design.py, in one run.

    python benchmarks/bench_map.py [--quick] [--workers 2] [--brute-sample 16] [--grid-sample 120]

1. ``spring-opt map --offset 0:60:1.5 --freq 2:12:0.25 --topology pea,sea,rigid --workers 2`` as a
   fresh subprocess, 41 × 41 = 1681 cells: wall time, process start, worker start-up, NLP builds and
   the plots included (map.json's own wall time, without the interpreter start and the plots, is
   printed beside it); target ≤ 15 s on this 2-core machine.
2. The same cells by the baselines of the design issue, on the same number of worker processes:
   * the dense brute force of the exact model (tests/bruteforce.py, the test-suite's reference), PEA
     and SEA per cell; it takes seconds per cell, so it runs on a sample of cells (seeded, spread over
     the grid) and its time for the whole map is extrapolated: mean time per cell × cells ÷ workers
     (start-up excluded, which favours the baseline);
   * the grid + scipy polish a competent user would write (benchmarks/bench_design.py's
     GridPolishBaseline), likewise on a larger sample.
   For every sampled cell the map's PEA and SEA energies must be no worse than the baseline's
   (relative 1e-4). Prints both times and the ratio (target: map ≥ 10× faster than the brute force).

``--quick``: an 11 × 11 map (offset 0:60:6, freq 2:12:1) and small samples, for a check in a minute.
The machine's load average is printed at the start and the end: other work on the same cores
slows every number here. This is a benchmark, not a test: it reports and never fails.
"""

from __future__ import annotations

import argparse
import csv
import math
import os
import shutil
import statistics
import subprocess
import sys
import tempfile
import time
from concurrent.futures import ProcessPoolExecutor
from pathlib import Path

import numpy as np
from _common import console_script, load_module

HERE = Path(__file__).resolve().parent
ROOT = HERE.parent
FULL = {"offset": "0:60:1.5", "freq": "2:12:0.25"}
QUICK = {"offset": "0:60:6", "freq": "2:12:1"}
TARGET_WALL_S = 15.0
TARGET_SPEEDUP = 10.0
TARGET_REL = 1e-4
AMPLITUDE_DEG = 15.0


_BASELINES = {}


def baseline_cell(kind: str, offset_deg: float, freq: float) -> tuple[float, float, float, float]:
    """(PEA energy, SEA energy, wall s, CPU s) of one baseline on one cell (runs in a worker process)."""
    import spring_opt as so

    problem = so.load_problem()
    if kind not in _BASELINES:  # built once per worker, as a user would keep them; not timed
        if kind == "brute":
            _BASELINES[kind] = load_module("bruteforce", ROOT / "tests" / "bruteforce.py")
        else:
            _BASELINES[kind] = load_module("bench_design", HERE / "bench_design.py").GridPolishBaseline(problem)
        warm = so.Trajectory.sinusoid(math.radians(25.0), math.radians(12.0), 5.0)
        _run_baseline(kind, problem, warm)
    task = so.Trajectory.sinusoid(math.radians(offset_deg), math.radians(AMPLITUDE_DEG), freq)
    t0, cpu0 = time.perf_counter(), time.process_time()
    pea, sea = _run_baseline(kind, problem, task)
    return pea, sea, time.perf_counter() - t0, time.process_time() - cpu0


def _run_baseline(kind, problem, task):
    if kind == "brute":
        brute = _BASELINES[kind]
        return brute.brute_force(problem, task, "pea")[0], brute.brute_force(problem, task, "sea")[0]
    out = _BASELINES[kind](task)
    return out["pea"], out["sea"]


def load_average() -> str:
    try:
        return " ".join(f"{x:.2f}" for x in os.getloadavg())
    except OSError:
        return "unknown"


def read_cells(path: Path) -> dict:
    """(offset, freq) -> (PEA, SEA energy) from map.csv."""
    with open(path, newline="", encoding="utf-8") as f:
        rows = list(csv.DictReader(f))
    return {(float(r["offset_deg"]), float(r["freq_rad_s"])): (float(r["pea_energy_elec_J"]),
                                                               float(r["sea_energy_elec_J"])) for r in rows}


def sample_cells(cells: list, n: int, seed: int = 0) -> list:
    """``n`` cells spread over the grid: one at random from each of ``n`` equal slices of its row-major order."""
    rng = np.random.default_rng(seed)
    n = min(n, len(cells))
    edges = np.linspace(0, len(cells), n + 1).astype(int)
    return [cells[int(rng.integers(lo, hi))] for lo, hi in zip(edges[:-1], edges[1:], strict=True)]


def run_baseline(kind: str, cells: list, workers: int) -> list:
    import multiprocessing

    with ProcessPoolExecutor(workers, mp_context=multiprocessing.get_context("spawn")) as pool:
        return list(pool.map(baseline_cell, [kind] * len(cells), [c[0] for c in cells], [c[1] for c in cells]))


def compare(label: str, kind: str, ours: dict, cells: list, workers: int, map_wall: float, n_cells: int,
            map_cpu: float):
    print(f"\n{label}: {len(cells)} sampled cells on {workers} worker processes")
    results = run_baseline(kind, cells, workers)
    times = [r[2] for r in results]
    cpu = [r[3] for r in results]
    estimate = statistics.mean(times) * n_cells / workers
    worst, misses = -math.inf, []
    for cell, (pea, sea, _, _) in zip(cells, results, strict=True):
        for topo, base, mine in (("PEA", pea, ours[cell][0]), ("SEA", sea, ours[cell][1])):
            rel = (mine - base) / abs(base)
            worst = max(worst, rel)
            if rel > TARGET_REL:
                misses.append(f"{topo} at {cell[0]:g} deg, {cell[1]:g} rad/s: {rel:+.1e}")
    ratio = estimate / map_wall
    print(f"  baseline per cell (PEA + SEA): median {statistics.median(times) * 1e3:.0f} ms, "
          f"mean {statistics.mean(times) * 1e3:.0f} ms")
    print(f"  baseline for all {n_cells} cells on {workers} cores (mean × cells ÷ workers): {estimate:.1f} s")
    print(f"  map, whole command: {map_wall:.1f} s;  ratio baseline / map: {ratio:.1f}x")
    cpu_ratio = statistics.mean(cpu) * n_cells / map_cpu
    print(f"  CPU time, less sensitive to other load on the cores: baseline {statistics.mean(cpu) * 1e3:.0f} ms"
          f" per cell, map {map_cpu / n_cells * 1e3:.0f} ms per cell; ratio {cpu_ratio:.1f}x")
    print(f"  accuracy: worst (map − baseline) / baseline over {2 * len(cells)} designs: {worst:+.1e};"
          f" every cell no worse than {TARGET_REL:g}: {'PASS' if not misses else 'MISS'}")
    for miss in misses:
        print(f"    worse: {miss}")
    return ratio, not misses


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--quick", action="store_true", help="11 × 11 map and small samples")
    parser.add_argument("--workers", type=int, default=2)
    parser.add_argument("--brute-sample", type=int, default=None, help="cells for the brute force (16; quick 4)")
    parser.add_argument("--grid-sample", type=int, default=None, help="cells for grid + scipy (120; quick 20)")
    parser.add_argument("--keep", action="store_true", help="keep the map folder (its path is printed)")
    args = parser.parse_args()
    grid = QUICK if args.quick else FULL
    brute_n = args.brute_sample or (4 if args.quick else 16)
    grid_n = args.grid_sample or (20 if args.quick else 120)

    import spring_opt as so
    from spring_opt.cli.ranges import parse_range

    offsets, freqs = parse_range(grid["offset"]), parse_range(grid["freq"])
    n_cells = len(offsets) * len(freqs)
    print(f"spring_opt from {Path(so.__file__).parent}; python {sys.version.split()[0]}; "
          f"{os.cpu_count()} cores; load average {load_average()}")

    out = Path(tempfile.mkdtemp(prefix="bench_map_"))
    command = [console_script(), "map", "--offset", grid["offset"], "--freq", grid["freq"],
               "--topology", "pea,sea,rigid", "--workers", str(args.workers), "--out", str(out / "map"), "--quiet"]
    print(f"\n1. {' '.join(['spring-opt', *command[1:]])}\n   ({len(offsets)} × {len(freqs)} = {n_cells} cells)")
    t0 = time.perf_counter()
    done = subprocess.run(command, capture_output=True, text=True, check=False)
    map_wall = time.perf_counter() - t0
    if done.returncode != 0:
        sys.exit(f"spring-opt map failed: {done.stderr.strip()}")
    import json

    meta = json.loads((out / "map" / "map.json").read_text())
    full_cells = len(parse_range(FULL["offset"])) * len(parse_range(FULL["freq"]))
    projected = map_wall * full_cells / n_cells  # start-up scaled too: an upper estimate
    idle = map_wall + (full_cells - n_cells) * meta["cell_cpu_s"] / n_cells / args.workers
    ok_wall = (projected if args.quick else map_wall) <= TARGET_WALL_S
    print(f"   wall {map_wall:.1f} s (map.json: {meta['wall_s']:.1f} s without interpreter start and plots), "
          f"{n_cells / map_wall:.1f} cells/s")
    print(f"   CPU in the cells: {meta['cell_cpu_s']:.1f} s ({meta['cell_cpu_s'] / n_cells * 1e3:.0f} ms per cell), "
          f"so >= {meta['cell_cpu_s'] / args.workers:.1f} s on {args.workers} idle cores before start-up")
    if args.quick:
        print(f"   projected for the full {full_cells}-cell map at this rate: {projected:.0f} s "
              f"(from the CPU per cell, on idle cores: {idle:.0f} s); "
              f"target <= {TARGET_WALL_S:g} s: {'PASS' if ok_wall else 'MISS'} (projected)")
    else:
        print(f"   target <= {TARGET_WALL_S:g} s: {'PASS' if ok_wall else 'MISS'}")
    ours = read_cells(out / "map" / "map.csv")
    cells = [(float(o), float(f)) for o in offsets for f in freqs]

    map_cpu = meta["cell_cpu_s"]
    ratio_brute, ok_brute = compare("2a. Brute force of the exact model (tests/bruteforce.py)", "brute", ours,
                                    sample_cells(cells, brute_n, 1), args.workers, map_wall, n_cells, map_cpu)
    ratio_grid, ok_grid = compare("2b. Grid + scipy polish (benchmarks/bench_design.py GridPolishBaseline)",
                                  "grid", ours, sample_cells(cells, grid_n, 2), args.workers, map_wall, n_cells,
                                  map_cpu)
    print(f"\nload average at the end: {load_average()}")
    print("Summary:")
    wall_text = (f"projected {projected:.0f} s for {full_cells} cells" if args.quick
                 else f"{map_wall:.1f} s for {n_cells} cells")
    verdicts = [(ok_wall, f"map, {args.workers} workers: {wall_text} <= {TARGET_WALL_S:g} s"),
                (ratio_brute >= TARGET_SPEEDUP, f"vs brute force: {ratio_brute:.1f}x >= {TARGET_SPEEDUP:g}x"),
                (ok_brute, f"vs brute force: every sampled cell no worse ({TARGET_REL:g})"),
                (ok_grid, f"vs grid + scipy: every sampled cell no worse ({TARGET_REL:g}); "
                          f"speed ratio {ratio_grid:.1f}x (no target)")]
    for ok, text in verdicts:
        print(f"  {'PASS' if ok else 'MISS'}  {text}")
    if args.keep:
        print(f"map kept in {out / 'map'}")
    else:
        shutil.rmtree(out, ignore_errors=True)


if __name__ == "__main__":
    main()
