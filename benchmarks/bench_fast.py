"""Issue 22's speed targets, each beside its baseline, cold and warm, in one run (2 cores, shared).

    python benchmarks/bench_fast.py [--quick] [--workers 2] [--accuracy-cells 40] [--baseline-cells 60]

Every time is printed as wall and CPU (time.process_time, or the children's rusage for subprocesses):
the machine is shared, and CPU time is what other load disturbs least. *Cold* is a fresh process
with an empty compile cache of its own (SPRING_OPT_CACHE a new temporary folder, spring_opt/compiled.py),
as on a new machine; *warm* is a fresh process whose cache holds what ``precompile`` compiles. Each
line shows the target, the figure issue 22 measured on main 8bc7607 (the baseline as the target was
set), and the brute force (a grid + scipy polish of the same exact model, bench_design.py
GridPolishBaseline) where the target is a ratio to it, measured in the same run.

1. Cold commands (median of ``--runs``, each with its own empty cache): ``spring-opt design --offset 30
   --freq 6`` (≤ 1 s), ``design --trajectory gait_knee`` and ``design --tasks problems/knee_tasks.toml``
   (≤ 3 s), the whole-catalogue ``select --offset 30 --freq 6`` (≤ 10 s), and the same warm (its first run's
   libraries in the cache).
2. ``spring-opt map --offset 0:60:1.5 --freq 2:12:0.25 --topology pea,sea,rigid --workers 2`` (41 × 41):
   cold (median of ``--map-runs``, each with an empty cache: it compiles in the background while its
   cells run) ≤ 1.3 × warm; cold ≥ 4 × the brute force, warm ≥ 5 × (aim 10 ×); the brute force on a
   sample of cells on as many worker processes, extrapolated to the whole map, on the interpreted
   exact model (as the target was set) and on the same model compiled.
   Then the same map with a second problem file (another load mass) after the first: no new
   compile (the libraries in the cache counted before and after).
3. Accuracy of the map: on ``--accuracy-cells`` sampled cells (40), the PEA and SEA of map.csv at
   4096 samples against tests/bruteforce.py's dense_reference (its grids and notch scan, then
   Nelder–Mead at 4096 samples): every cell within 1e-3.
4. The 3-D map 41 × 41 × 6 (amplitude 5:30:5), warm cache: ≤ 60 s.
5. design(), four topologies, on varied tasks (offsets, amplitudes, frequencies): in a fresh process
   with an empty cache, after its first call, ≤ 1.5 × the same in a fresh process with a warm cache;
   in this process, warm, PEA + SEA ≥ 2 × the brute force's PEA + SEA on the same tasks, and
   interpreted (SPRING_OPT_COMPILE=0) beside compiled.
6. SPEA alone against a 3-D grid + scipy polish of the same exact model (≥ 20×, equal accuracy).
7. Floors: one IPOPT solve, one exact point interpreted and compiled, one Newton step, and how a map
   cell's time splits between them (the evidence for the targets this does not meet).

``--quick``: a 21 × 11 map (231 cells: enough to compile), 12 accuracy cells, one run of each command,
parts 1, 2, 3 and 5; for a check in a few minutes (the figures are then rougher: one run each).
``--parts``: a subset (the 3-D map needs the map's part). A benchmark, not a test: it reports and never fails.
"""

from __future__ import annotations

import argparse
import json
import math
import os
import resource
import shutil
import statistics
import subprocess
import sys
import tempfile
import time
import warnings
from concurrent.futures import ProcessPoolExecutor
from pathlib import Path

import numpy as np
from _common import console_script, load_module

HERE = Path(__file__).resolve().parent
ROOT = HERE.parent
FULL = {"offset": "0:60:1.5", "freq": "2:12:0.25", "amplitude3d": "5:30:5"}
QUICK = {"offset": "0:60:3", "freq": "2:12:1", "amplitude3d": "5:30:25"}
TARGETS = {"cli": 1.0, "cli_fit": 3.0, "select": 10.0, "map3d": 60.0, "cold_warm": 1.3, "cold_ratio": 4.0,
           "warm_ratio": 5.0, "new_compiles": 0, "design_cold_warm": 1.5, "design2_ratio": 2.0, "spea_ratio": 20.0,
           "rtol": 1e-3}
#: Issue 22's figures on main 8bc7607 (this machine, 2 cores): the baselines the targets were set against.
ISSUE = {"map_cold_s": 50.1, "map_warm_s": 14.2, "map_cold_ratio": 1.3, "map_warm_ratio": 4.6, "tasks_s": 6.3,
         "select_s": "16-17 s warm", "design4_cold_ms": 474, "design4_mapcache_ms": "137-243",
         "design4_warm_ms": "71-127"}
DESIGN_TASKS = ((30.0, 15.0, 6.0), (0.0, 15.0, 7.0), (60.0, 30.0, 6.0), (10.0, 5.0, 2.0), (20.0, 25.0, 12.0),
                (45.0, 30.0, 10.0), (50.0, 10.0, 1.0), (5.0, 20.0, 8.0), (40.0, 5.0, 11.0), (15.0, 30.0, 3.0))
SPEA_TASKS = ((30.0, 15.0, 6.0), (10.0, 5.0, 12.0), (45.0, 12.0, 3.8), (6.7, 29.5, 8.0), (60.0, 30.0, 6.0),
              (25.0, 20.0, 8.2))


def verdict(ok) -> str:
    return "PASS" if ok else "MISS"


def children_cpu() -> float:
    usage = resource.getrusage(resource.RUSAGE_CHILDREN)
    return usage.ru_utime + usage.ru_stime


def run_command(args: list[str], env: dict) -> tuple[float, float]:
    """(wall, CPU) of one fresh ``spring-opt`` process and its workers."""
    cpu0, t0 = children_cpu(), time.perf_counter()
    done = subprocess.run([console_script(), *args], capture_output=True, text=True, env=env, check=False,
                          cwd=ROOT)
    wall, cpu = time.perf_counter() - t0, children_cpu() - cpu0
    if done.returncode != 0:
        sys.exit(f"spring-opt {' '.join(args)} failed: {done.stderr.strip()}")
    return wall, cpu


def fresh_cache(env: dict, tmp: Path) -> dict:
    """``env`` with an empty compile cache of its own (a new folder under ``tmp``)."""
    return {**env, "SPRING_OPT_CACHE": tempfile.mkdtemp(prefix="cache_", dir=tmp)}


def libraries(env: dict) -> int:
    """Compiled libraries in the cache of ``env``."""
    return len(list(Path(env["SPRING_OPT_CACHE"]).glob("*.so")))


def precompile_in(env: dict, problem: str | None = None, topologies=("pea", "sea", "spea")) -> tuple[int, float]:
    """(libraries compiled, wall) of ``precompile`` in a fresh process with ``env``'s cache."""
    code = (f"import spring_opt as so; print(so.precompile(problem={problem!r}, topologies={tuple(topologies)!r}))")
    t0 = time.perf_counter()
    done = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, env=env, check=True)
    return int(done.stdout.split()[-1]), time.perf_counter() - t0


def median_runs(args: list[str], env: dict, tmp: Path, runs: int, cold: bool) -> tuple[float, float, list]:
    """Median (wall, CPU) of ``runs`` fresh processes, each with an empty cache of its own if ``cold``."""
    results = [run_command(args, fresh_cache(env, tmp) if cold else env) for _ in range(runs)]
    walls, cpus = zip(*results, strict=True)
    return statistics.median(walls), statistics.median(cpus), list(walls)


def report(results: dict, label: str, ok: bool, line: str) -> None:
    print(f"   {line}: {verdict(ok)}")
    results[label] = ok


def load_average() -> str:
    try:
        return " ".join(f"{x:.2f}" for x in os.getloadavg())
    except OSError:
        return "unknown"


def machine_speed_ms() -> float:
    """CPU time of a fixed pure-Python and numpy workload, median of 5 [ms]: this shared machine's speed
    changes by a third from hour to hour (steal, frequency), and so does every figure here; the
    baselines measured in the same run share it, the absolute targets do not."""
    a = np.random.default_rng(0).random(100_000)

    def work():  # single-threaded: no BLAS
        total = 0
        for i in range(300_000):
            total += i * i % 7
        for _ in range(20):
            np.sin(a).sum()
        return total

    return timed(work, 5)[1] * 1e3


def sinusoid(so, spec):
    return so.Trajectory.sinusoid(math.radians(spec[0]), math.radians(spec[1]), spec[2])


# --- worker-side jobs (spawned processes) ------------------------------------------------------------------

_STATE = {}


def grid_cell(offset_deg: float, freq: float, compiled: bool) -> tuple[float, float]:
    """(wall, CPU) of GridPolishBaseline (PEA + SEA) on one map cell, on the interpreted or the
    compiled exact model."""
    import spring_opt as so

    key = ("grid", compiled)
    if key not in _STATE:  # built once per worker and warmed, as a user would keep it; not timed
        bench = load_module("bench_design", HERE / "bench_design.py")
        _STATE[key] = bench.GridPolishBaseline(so.load_problem(), compiled=compiled)
        _STATE[key](sinusoid(so, (25.0, 12.0, 5.0)))
    task = sinusoid(so, (offset_deg, 15.0, freq))
    t0, cpu0 = time.perf_counter(), time.process_time()
    _STATE[key](task)
    return time.perf_counter() - t0, time.process_time() - cpu0


def dense_cell(offset_deg: float, freq: float, designs: dict) -> dict:
    """For one cell: topology -> (ours at 4096 samples, dense brute force at 4096 samples)."""
    import spring_opt as so

    brute = _STATE.setdefault("brute", load_module("bruteforce", ROOT / "tests" / "bruteforce.py"))
    problem = so.load_problem()
    task = sinusoid(so, (offset_deg, 15.0, freq))
    out = {}
    for topology, values in designs.items():
        design = so.Design.from_values(topology, **values)
        ours = so.evaluate(design, task, problem=problem, n_samples=brute.DENSE_SAMPLES).metrics["energy_elec_J"]
        out[topology] = (ours, brute.dense_reference(problem, task, topology))
    return out


def pool(workers: int):
    import multiprocessing

    return ProcessPoolExecutor(workers, mp_context=multiprocessing.get_context("spawn"))


# --- parts ---------------------------------------------------------------------------------------------------

def cold_commands(env: dict, tmp: Path, runs: int, results: dict) -> None:
    print(f"\n1. Cold commands: fresh processes, each with an empty compile cache (median of {runs}):")
    for label, args, target, baseline in (
            ("design --offset 30 --freq 6", ["design", "--offset", "30", "--freq", "6"], "cli", "-"),
            ("design --trajectory gait_knee", ["design", "--trajectory", "gait_knee"], "cli_fit", "-"),
            ("design --tasks problems/knee_tasks.toml", ["design", "--tasks", "problems/knee_tasks.toml"], "cli_fit",
             f"{ISSUE['tasks_s']} s"),
            ("select --offset 30 --freq 6", ["select", "--offset", "30", "--freq", "6"], "select", ISSUE["select_s"])):
        wall, cpu, walls = median_runs(args, env, tmp, runs, cold=True)
        report(results, f"cold spring-opt {label}: {wall:.2f} s <= {TARGETS[target]:g} s", wall <= TARGETS[target],
               f"spring-opt {label:<40} wall {wall:6.2f} s  CPU {cpu:6.2f} s (runs {', '.join(f'{w:.2f}' for w in walls)}); "
               f"issue 22: {baseline}; target <= {TARGETS[target]:g} s")
    # the select again with the libraries its first run compiled (the screen's two and the designs' four)
    args = ["select", "--offset", "30", "--freq", "6"]
    warm_env = fresh_cache(env, tmp)
    run_command(args, warm_env)
    wall, cpu, walls = median_runs(args, warm_env, tmp, runs, cold=False)
    print(f"   spring-opt {'select --offset 30 --freq 6, warm':<40} wall {wall:6.2f} s  CPU {cpu:6.2f} s (runs "
          f"{', '.join(f'{w:.2f}' for w in walls)}; {libraries(warm_env)} libraries); issue 22: {ISSUE['select_s']}")


def read_map_designs(path: Path) -> dict:
    """(offset, freq) -> {topology: design values} from map.csv (amplitude 15°)."""
    import csv

    out = {}
    with open(path, newline="", encoding="utf-8") as f:
        for row in csv.DictReader(f):
            theta = row["pea_theta_nl_deg"]
            out[(float(row["offset_deg"]), float(row["freq_rad_s"]))] = {
                "pea": {"k_p": float(row["pea_k_p"]), "theta_nl_rad": math.radians(float(theta)) if theta else 0.0},
                "sea": {"k_s": float(row["sea_k_s"])}}
    return out


def second_problem(tmp: Path) -> Path:
    """The default problem with another load mass: a second problem file, as a user would try."""
    text = (ROOT / "problems" / "beckerle2017.toml").read_text(encoding="utf-8")
    path = tmp / "heavier.toml"
    path.write_text(text.replace("mass_kg = 1.85 ", "mass_kg = 2.10 ", 1).replace('name = "beckerle2017"',
                                                                               'name = "heavier"', 1),
                    encoding="utf-8")
    return path


def maps(grid: dict, args, env: dict, tmp: Path, results: dict, map3d: bool = True) -> None:
    from spring_opt.cli.ranges import parse_range

    offsets, freqs = parse_range(grid["offset"]), parse_range(grid["freq"])
    n_cells = len(offsets) * len(freqs)
    base = ["map", "--offset", grid["offset"], "--freq", grid["freq"], "--topology", "pea,sea,rigid",
            "--workers", str(args.workers), "--quiet"]
    print(f"\n2. spring-opt {' '.join(base)} ({len(offsets)} × {len(freqs)} = {n_cells} cells)")
    cold = []
    for k in range(args.map_runs):
        cold_env = fresh_cache(env, tmp)
        cold.append((*run_command([*base, "--out", str(tmp / f"map_cold_{k}")], cold_env), libraries(cold_env)))
    cold_wall, cold_cpu = statistics.median(c[0] for c in cold), statistics.median(c[1] for c in cold)
    print(f"   cold (empty cache, compiling in the background), median of {args.map_runs}: wall {cold_wall:.1f} s "
          f"(runs {', '.join(f'{c[0]:.1f}' for c in cold)}), CPU {cold_cpu:.1f} s; libraries in the cache after each: "
          f"{', '.join(str(c[2]) for c in cold)}")
    warm_env = fresh_cache(env, tmp)
    compiled_now, pre_s = precompile_in(warm_env, topologies=("pea", "sea"))
    warm = [run_command([*base, "--out", str(tmp / f"map_warm_{k}")], warm_env) for k in range(args.map_runs)]
    walls = [w for w, _ in warm]
    wall, cpu = statistics.median(walls), statistics.median(c for _, c in warm)
    meta = json.loads((tmp / "map_warm_0" / "map.json").read_text())
    print(f"   warm (precompile: {compiled_now} libraries in {pre_s:.1f} s), median of {args.map_runs}: wall {wall:.1f} s "
          f"(runs {', '.join(f'{w:.1f}' for w in walls)}), CPU {cpu:.1f} s of which {meta['cell_cpu_s']:.1f} s in the "
          f"cells ({meta['cell_cpu_s'] / n_cells * 1e3:.1f} ms a cell)")

    print(f"   compiling first and waiting, as before the background compile: precompile {pre_s:.1f} s + warm map "
          f"{wall:.1f} s = {pre_s + wall:.1f} s, against {cold_wall:.1f} s cold")

    rng = np.random.default_rng(12)
    cells = [(float(o), float(f)) for o in offsets for f in freqs]
    sample = [cells[i] for i in sorted(rng.choice(len(cells), min(args.baseline_cells, len(cells)), replace=False))]
    brute, brute_cpu = {}, {}
    for compiled in (False, True):
        with pool(args.workers) as executor:
            timed_cells = list(executor.map(grid_cell, *zip(*sample, strict=True), [compiled] * len(sample)))
        brute[compiled] = statistics.mean(t[0] for t in timed_cells) * n_cells / args.workers
        brute_cpu[compiled] = statistics.mean(t[1] for t in timed_cells) * n_cells
        print(f"   brute force (grid + scipy polish, bench_design.py) on the {'compiled' if compiled else 'interpreted'} "
              f"exact model, {len(sample)} sampled cells on {args.workers} workers: "
              f"{statistics.mean(t[0] for t in timed_cells) * 1e3:.0f} ms wall, "
              f"{statistics.mean(t[1] for t in timed_cells) * 1e3:.0f} ms CPU a cell; for the map {brute[compiled]:.1f} s")
    report(results, f"map cold / warm: {cold_wall / wall:.2f} <= {TARGETS['cold_warm']:g}",
           cold_wall / wall <= TARGETS["cold_warm"],
           f"cold / warm {cold_wall / wall:.2f} wall, {cold_cpu / cpu:.2f} CPU (issue 22: "
           f"{ISSUE['map_cold_s'] / ISSUE['map_warm_s']:.2f}, "
           f"{ISSUE['map_cold_s']} s / {ISSUE['map_warm_s']} s); target <= {TARGETS['cold_warm']:g}")
    for label, ours, ours_cpu, target, issue in (("cold", cold_wall, cold_cpu, "cold_ratio", ISSUE["map_cold_ratio"]),
                                                 ("warm", wall, cpu, "warm_ratio", ISSUE["map_warm_ratio"])):
        ratio = brute[False] / ours
        report(results, f"map {label} vs brute force: {ratio:.1f}x >= {TARGETS[target]:g}x", ratio >= TARGETS[target],
               f"{label}: {ratio:.1f}x wall ({brute_cpu[False] / ours_cpu:.1f}x CPU, the whole command's) the brute "
               f"force on the interpreted model, as the target was set "
               f"({brute[True] / ours:.1f}x against it compiled; issue 22: {issue}x); target >= {TARGETS[target]:g}x"
               + (" (aim 10x)" if label == "warm" else ""))

    second = second_problem(tmp)
    before = libraries(warm_env)
    wall2, _ = run_command([*base, "--problem", str(second), "--out", str(tmp / "map_second")], warm_env)
    after = libraries(warm_env)
    needed, _ = precompile_in(warm_env, problem=str(second), topologies=("pea", "sea"))
    new = after - before + needed  # compiled during the map (in the background), and what it still lacked
    report(results, f"a second problem file: {new} new compiles (target 0)", new == TARGETS["new_compiles"],
           f"a second problem file after the first ({second.name}: load mass 2.10 kg): map {wall2:.1f} s, libraries "
           f"{before} before and {after} after it; precompile for it then compiled {needed} more: {new} new "
           f"(issue 22: one set of libraries per problem); target: no new compile")

    designs = read_map_designs(tmp / "map_warm_0" / "map.csv")
    picks = [cells[i] for i in sorted(rng.choice(len(cells), min(args.accuracy_cells, len(cells)), replace=False))]
    print(f"\n3. Accuracy of the map on {len(picks)} sampled cells: PEA and SEA at 4096 samples against the dense "
          f"brute force (tests/bruteforce.py dense_reference)")
    t0 = time.perf_counter()
    with pool(args.workers) as executor:
        checked = list(executor.map(dense_cell, *zip(*picks, strict=True), [designs[c] for c in picks]))
    gaps = sorted((((ours - best) / best, topology, cell) for cell, per in zip(picks, checked, strict=True)
                   for topology, (ours, best) in per.items()), reverse=True)
    ok_acc = gaps[0][0] <= TARGETS["rtol"]
    print(f"   ({time.perf_counter() - t0:.0f} s) worst (ours − brute) / brute: "
          + ", ".join(f"{g:+.1e} ({t} {c[0]:g}°, {c[1]:g} rad/s)" for g, t, c in gaps[:3])
          + f"; lowest {gaps[-1][0]:+.1e}; every cell within {TARGETS['rtol']:g}: {verdict(ok_acc)}")
    results[f"map accuracy, {len(picks)} cells: worst {gaps[0][0]:+.1e} <= {TARGETS['rtol']:g}"] = ok_acc

    if not map3d:
        return
    amplitudes = parse_range(grid["amplitude3d"])
    n3 = n_cells * len(amplitudes)
    print(f"\n4. 3-D map, amplitude {grid['amplitude3d']} ({n3} cells), warm cache:")
    wall3, cpu3 = run_command([*base, "--amplitude", grid["amplitude3d"], "--out", str(tmp / "map3d")], warm_env)
    ok3 = wall3 <= TARGETS["map3d"]
    print(f"   wall {wall3:.1f} s, CPU {cpu3:.1f} s ({cpu3 / n3 * 1e3:.1f} ms a cell); target <= {TARGETS['map3d']:g} s"
          f": {verdict(ok3)}")
    results[f"3-D map {n3} cells: {wall3:.1f} s <= {TARGETS['map3d']:g} s"] = ok3


def timed(fn, repeat: int) -> tuple[float, float]:
    """Median (wall, CPU) of ``repeat`` calls."""
    walls, cpus = [], []
    for _ in range(repeat):
        t0, c0 = time.perf_counter(), time.process_time()
        fn()
        walls.append(time.perf_counter() - t0)
        cpus.append(time.process_time() - c0)
    return statistics.median(walls), statistics.median(cpus)


#: A fresh process: design() once (its builds), then every task of DESIGN_TASKS ``repeat`` times, four
#: topologies; prints the first call's time and the median of the others [s] as JSON.
DESIGN_AFTER_FIRST = """
import json, math, statistics, sys, time, warnings
import spring_opt as so
from spring_opt.errors import SolverWarning
warnings.simplefilter("ignore", SolverWarning)
tasks, repeat = json.loads(sys.argv[1]), int(sys.argv[2])
t0 = time.perf_counter()
so.design(so.Trajectory.sinusoid(math.radians(25.0), math.radians(12.0), 5.0))
first = time.perf_counter() - t0
times = []
for _ in range(repeat):
    for offset, amplitude, freq in tasks:
        task = so.Trajectory.sinusoid(math.radians(offset), math.radians(amplitude), freq)
        t0 = time.perf_counter()
        so.design(task)
        times.append(time.perf_counter() - t0)
print(json.dumps({"first": first, "median": statistics.median(times)}))
"""


def design_after_first(env: dict, repeat: int) -> dict:
    done = subprocess.run([sys.executable, "-c", DESIGN_AFTER_FIRST, json.dumps(DESIGN_TASKS), str(repeat)],
                          capture_output=True, text=True, env=env, check=True)
    return json.loads(done.stdout.strip().splitlines()[-1])


def in_process(args, env: dict, tmp: Path, results: dict) -> None:
    import spring_opt as so
    from spring_opt.optimise import case
    from spring_opt.optimise import design as module

    print(f"\n5. design(), four topologies, {len(DESIGN_TASKS)} varied tasks × {args.design_repeat} in a fresh process "
          f"after its first call (median over the calls; median of {args.runs} processes):")
    cold = [design_after_first(fresh_cache(env, tmp), args.design_repeat) for _ in range(args.runs)]
    warm_env = fresh_cache(env, tmp)
    precompile_in(warm_env)
    warm = [design_after_first(warm_env, args.design_repeat) for _ in range(args.runs)]
    c_first, c_med = (statistics.median(r[k] for r in cold) for k in ("first", "median"))
    w_first, w_med = (statistics.median(r[k] for r in warm) for k in ("first", "median"))
    print(f"   empty cache: first call {c_first * 1e3:.0f} ms, then {c_med * 1e3:.1f} ms a design; warm cache: first call "
          f"{w_first * 1e3:.0f} ms, then {w_med * 1e3:.1f} ms")
    report(results, f"design() cold after the first call / warm: {c_med / w_med:.2f} <= {TARGETS['design_cold_warm']:g}",
           c_med / w_med <= TARGETS["design_cold_warm"],
           f"cold / warm {c_med / w_med:.2f} (issue 22: {ISSUE['design4_cold_ms']} ms with an empty cache, "
           f"{ISSUE['design4_mapcache_ms']} ms with the map's libraries, {ISSUE['design4_warm_ms']} ms warm); "
           f"target <= {TARGETS['design_cold_warm']:g}")

    problem = so.load_problem()
    baseline = load_module("bench_design", HERE / "bench_design.py").GridPolishBaseline(problem)
    t0 = time.perf_counter()
    compiled_now = module.precompile(problem=problem)
    print(f"   in this process, warm (precompile: {compiled_now} Functions in {time.perf_counter() - t0:.1f} s), median "
          f"over the tasks of each task's median of {args.repeat}:")
    rows = {}
    for mode in ("compiled", "interpreted"):
        os.environ["SPRING_OPT_COMPILE"] = "1" if mode == "compiled" else "0"
        case.objective_function.cache_clear()
        module.period_functions.cache_clear()
        module.design(sinusoid(so, (25.0, 12.0, 5.0)), problem=problem)  # warm: builds, lookups
        four, two = [], []
        for spec in DESIGN_TASKS:
            task = sinusoid(so, spec)
            four.append(timed(lambda: module.design(task, problem=problem), args.repeat))
            two.append(timed(lambda: module.design(task, problem=problem, topologies=("pea", "sea")), args.repeat))
        rows[mode] = [statistics.median(x[i] for x in four) for i in (0, 1)] + \
                     [statistics.median(x[i] for x in two) for i in (0, 1)]
    os.environ["SPRING_OPT_COMPILE"] = "1"
    case.objective_function.cache_clear()
    module.period_functions.cache_clear()
    base = [timed(lambda: baseline(sinusoid(so, spec)), args.repeat) for spec in DESIGN_TASKS]
    base_wall, base_cpu = statistics.median(b[0] for b in base), statistics.median(b[1] for b in base)
    for mode, (w4, c4, w2, c2) in rows.items():
        print(f"   {mode:<12} 4 topologies: wall {w4 * 1e3:6.1f} ms, CPU {c4 * 1e3:6.1f} ms;   PEA + SEA: wall "
              f"{w2 * 1e3:6.1f} ms, CPU {c2 * 1e3:6.1f} ms   (brute force PEA + SEA: wall {base_wall * 1e3:.1f} ms, "
              f"CPU {base_cpu * 1e3:.1f} ms: {base_cpu / c2:.1f}x)")
    w4, c4, w2, c2 = rows["compiled"]
    report(results, f"design() PEA + SEA warm vs brute force: {base_cpu / c2:.1f}x >= {TARGETS['design2_ratio']:g}x",
           base_cpu / c2 >= TARGETS["design2_ratio"],
           f"PEA + SEA warm {c2 * 1e3:.1f} ms CPU against the brute force's {base_cpu * 1e3:.1f} ms: "
           f"{base_cpu / c2:.1f}x; target >= {TARGETS['design2_ratio']:g}x")


def spea_grid_baseline(so, problem, task, fn_map, fn, points) -> float:
    """A 3-D grid over (√k_p, θ_nl, log10 k_s) in one mapped call, then Nelder–Mead (scipy) on the
    exact energy from its best point: the SPEA a competent user would write."""
    from scipy.optimize import minimize

    k, th, ls = points
    m = k.size
    values = np.asarray(fn_map(np.tile(task.parameters()[:, None], (1, m)), np.vstack([k, k * th, 10.0 ** -ls])))[0]
    i = int(np.argmin(values))
    lo, hi = np.array([0.0, -math.pi, -1.0]), np.array([100.0, math.pi, 3.0])

    def energy(x):
        x = np.clip(x, lo, hi)
        return float(np.asarray(fn(task.parameters(), [x[0], x[0] * x[1], 10.0 ** -x[2]])).ravel()[0])

    res = minimize(energy, [k[i], th[i], ls[i]], method="Nelder-Mead", bounds=list(zip(lo, hi, strict=True)),
                   options={"xatol": 1e-5, "fatol": 1e-9 * values[i], "maxfev": 3000, "adaptive": True})
    return min(float(values[i]), float(res.fun))


def spea(args, results: dict) -> None:
    import spring_opt as so
    from spring_opt.model.period import DEFAULT_SAMPLES, period_functions, unrolled_expressions

    problem = so.load_problem()
    models = {compiled: (period_functions if compiled else unrolled_expressions)(problem, 1, DEFAULT_SAMPLES, False)[0]
              for compiled in (False, True)}
    axes = np.meshgrid(np.linspace(0, 10, 9) ** 2, np.linspace(-math.pi, math.pi, 13), np.linspace(-1, 3, 17),
                       indexing="ij")
    points = [a.ravel() for a in axes]
    maps = {compiled: fn.map(points[0].size) for compiled, fn in models.items()}
    print(f"\n6. SPEA alone: design(task, topologies=('spea',)) against a {points[0].size}-point 3-D grid + "
          f"Nelder–Mead polish of the same exact model, {len(SPEA_TASKS)} tasks:")
    so.design(sinusoid(so, (25.0, 12.0, 5.0)), problem=problem, topologies=("spea",))
    ratios, compiled_ratios, gaps = [], [], []
    for spec in SPEA_TASKS:
        task = sinusoid(so, spec)
        found = {}
        ours = timed(lambda: found.update(d=so.design(task, problem=problem, topologies=("spea",)).designs["spea"]),
                     args.spea_repeat)
        base, base_value = {}, []
        for compiled in (False, True):
            base[compiled] = timed(lambda: base_value.append(
                spea_grid_baseline(so, problem, task, maps[compiled], models[compiled], points)), 1)
        gap = (found["d"].fun - base_value[-1]) / base_value[-1]
        ratios.append(base[False][1] / ours[1])
        compiled_ratios.append(base[True][1] / ours[1])
        gaps.append(gap)
        print(f"   {spec[0]:g}°±{spec[1]:g}° {spec[2]:g} rad/s: ours {ours[0] * 1e3:6.1f} ms wall {ours[1] * 1e3:6.1f} ms "
              f"CPU, baseline {base[False][1] * 1e3:7.1f} ms CPU interpreted ({ratios[-1]:.1f}x), "
              f"{base[True][1] * 1e3:7.1f} ms compiled ({compiled_ratios[-1]:.1f}x); (ours − baseline) / baseline {gap:+.1e}")
    ratio = statistics.median(ratios)
    ok = ratio >= TARGETS["spea_ratio"] and max(gaps) <= TARGETS["rtol"]
    print(f"   median ratio {ratio:.1f}x CPU against the interpreted baseline (as the target was set), "
          f"{statistics.median(compiled_ratios):.1f}x against the compiled one; worst gap {max(gaps):+.1e}: "
          f"target >= {TARGETS['spea_ratio']:g}x at equal accuracy: {verdict(ok)}")
    results[f"SPEA vs 3-D grid + scipy: {ratio:.1f}x, worst gap {max(gaps):+.1e}"] = ok


def floors(args, results: dict) -> None:
    """What one cell is made of: the unit costs that bound the targets, and a profile of one row of
    the map split into the optimiser's parts."""
    import cProfile
    import pstats

    import spring_opt as so
    from spring_opt.maps.topology_map import topology_map
    from spring_opt.model import buffered
    from spring_opt.model.period import (
        UNROLLED_AFTER_CALLS,
        bind_problem,
        exact_samples,
        metric_derivatives,
        problem_vector,
        unrolled_derivatives,
    )
    from spring_opt.model.topology import TOPOLOGY_SPECS
    from spring_opt.optimise import design as module
    from spring_opt.optimise.case import Case, _objective_batched, objective_expressions, objective_function
    from spring_opt.optimise.nlp import design_nlp

    problem = so.load_problem()
    module.precompile(problem=problem, topologies=("pea", "sea"))
    task = sinusoid(so, (30.0, 15.0, 6.0))
    print("\n7. Floors (unit costs, median of 50; CPU):")
    for topology in ("pea", "sea"):
        box = Case(problem, task, topology)
        x = module.optimise_design(box).variables
        lower, upper, theta = box.lower, box.upper, box.theta_range
        nlp = design_nlp(problem, topology, "energy_elec", (), (1,), 64, True)
        rigid = so.evaluate(so.Design("rigid"), task, problem=problem).metrics
        widths = [[0.02 * module._speed_scale(task), 0.02 * rigid["peak_mech_power_W"]]]
        solve = timed(lambda: nlp.solve([task.parameters()], widths, [1.0], theta, rigid["energy_elec_J"], [], lower,
                                        upper, x * 1.01), 50)[1]
        fast = objective_function(problem, topology, "energy_elec", 1, (), 20)
        slow = bind_problem(objective_expressions(problem, topology, "energy_elec", 1), problem).map(20)  # interpreted
        points = np.repeat(x[:, None], 20, axis=1)
        per_fast = timed(lambda: fast(task.parameters(), points), 50)[1] / 20
        per_slow = timed(lambda: slow(task.parameters(), points), 50)[1] / 20
        numpy_form = _objective_batched(problem.sea_reversal, topology, "energy_elec", 1, (), False, 256)
        per_numpy = timed(lambda: numpy_form(task.parameters(), points, problem_vector(problem)), 50)[1] / 20
        one = objective_function(problem, topology, "energy_elec", 1, (), 1)
        plain_call = timed(lambda: one(task.parameters(), x), 50)[1]
        buffer_call = timed(lambda: buffered.call(one, task.parameters(), x), 50)[1]
        print(f"   {topology}: one IPOPT solve from 1 % off the optimum {solve * 1e3:.2f} ms; one exact point (256 "
              f"samples, batches of 20) {per_slow * 1e6:.0f} µs interpreted by CasADi, {per_numpy * 1e6:.0f} µs "
              f"batched in NumPy (what runs without a library), {per_fast * 1e6:.0f} µs compiled; "
              f"one call of one point {plain_call * 1e6:.0f} µs from Python, {buffer_call * 1e6:.0f} µs buffered")
    gait = so.load_trajectory_file("gait_knee").trajectory
    points = np.array([[3.0, 0.5, 0.02]]).T * np.linspace(0.9, 1.1, 14)  # a compass search's batch
    casadi_form = bind_problem(objective_expressions(problem, "spea", "energy_elec", gait.harmonics),
                               problem).map(14)
    numpy_form = _objective_batched(problem.sea_reversal, "spea", "energy_elec", gait.harmonics, (), False,
                                    exact_samples(gait.harmonics))
    per = [timed(fn, 20)[1] / 14 for fn in (
        lambda: casadi_form(gait.parameters(), points),
        lambda: numpy_form(gait.parameters(), points, problem_vector(problem)))]
    print(f"   SPEA on the gait ({gait.harmonics} harmonics, {exact_samples(gait.harmonics)} samples), batches of "
          f"14: one exact point {per[0] * 1e3:.2f} ms interpreted by CasADi, {per[1] * 1e3:.2f} ms batched in "
          f"NumPy ({per[0] / per[1]:.1f}x)")
    layout = TOPOLOGY_SPECS["pea"].layout()
    kernel = bind_problem(metric_derivatives("energy_elec_J", 1, 256, layout, problem.sea_reversal), problem)
    unrolled = unrolled_derivatives(problem, "energy_elec_J", 1, 256, layout)
    kernel_s, unrolled_s = (timed(lambda fn=fn: fn(task.parameters(), [3.0, 3.0, 0.0]), 50)[1] for fn in (kernel, unrolled))
    print(f"   exact gradient + Hessian (Newton step) {kernel_s * 1e3:.2f} ms in the kernel form (a key's first "
          f"{UNROLLED_AFTER_CALLS} calls), {unrolled_s * 1e3:.2f} ms unrolled; full exact evaluate() "
          f"{timed(lambda: so.evaluate(so.Design('rigid'), task, problem=problem), 50)[1] * 1e3:.2f} ms")
    from spring_opt.cli.ranges import parse_range

    topology_map([math.radians(30.0)], [5.0], workers=1, progress=False)
    profile = cProfile.Profile()
    profile.enable()
    cells = topology_map(np.radians([28.5, 30.0]), parse_range("2:12:0.25"), workers=1, progress=False)
    profile.disable()
    stats = pstats.Stats(profile).stats
    total = sum(v[3] for k, v in stats.items() if k[2] == "solve_cell" and k[0].endswith("topology_map.py"))
    where = {"solve": "nlp.py", "exact_objective_batch": "case.py", "weighted_derivatives": "case.py",
             "evaluate": "period.py", "default_starts": "starts.py"}
    parts = {name: sum(v[3] for k, v in stats.items() if k[2] == name and k[0].endswith(module_file))
             for name, module_file in where.items()}
    n = int(np.prod(cells.shape))
    print(f"   a map row pair ({n} cells, one process, under the profiler): {total / n * 1e3:.1f} ms a cell, of which "
          f"IPOPT {parts['solve'] / total:.0%}, exact batches {parts['exact_objective_batch'] / total:.0%}, "
          f"Newton derivatives {parts['weighted_derivatives'] / total:.0%}, full evaluations {parts['evaluate'] / total:.0%}, "
          f"default starts {parts['default_starts'] / total:.0%}, the rest Python")


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--quick", action="store_true")
    parser.add_argument("--workers", type=int, default=2)
    parser.add_argument("--accuracy-cells", type=int, default=None, help="cells checked against the dense brute force")
    parser.add_argument("--baseline-cells", type=int, default=60)
    parser.add_argument("--map-runs", type=int, default=None, help="cold and warm runs of the 2-D map (3; --quick 1)")
    parser.add_argument("--runs", type=int, default=None, help="runs of each cold command and process (3; --quick 1)")
    parser.add_argument("--repeat", type=int, default=None, help="calls of each in-process design (7; --quick 3)")
    parser.add_argument("--design-repeat", type=int, default=None,
                        help="repeats of the tasks after a fresh process's first design (3; --quick 1)")
    parser.add_argument("--spea-repeat", type=int, default=3)
    parser.add_argument("--parts", default=None,
                        help="comma list of the parts to run: cold (1), map (2, 3), map3d (4), design (5), spea (6), "
                             "floors (7); default all of them (--quick: cold,map,design)")
    args = parser.parse_args()
    quick = args.quick
    parts = set((args.parts or ("cold,map,design" if quick else "cold,map,map3d,design,spea,floors")).split(","))
    grid = QUICK if quick else FULL
    args.accuracy_cells = args.accuracy_cells or (12 if quick else 40)
    args.map_runs = args.map_runs or (1 if quick else 3)
    args.runs = args.runs or (1 if quick else 3)
    args.repeat = args.repeat or (3 if quick else 7)
    args.design_repeat = args.design_repeat or (1 if quick else 3)
    import spring_opt as so
    from spring_opt.errors import SolverWarning

    warnings.simplefilter("ignore", SolverWarning)

    tmp = Path(tempfile.mkdtemp(prefix="bench_fast_"))
    os.environ["SPRING_OPT_CACHE"] = str(tmp / "cache")  # this run's own, empty at the start
    env = dict(os.environ)
    print(f"spring_opt from {Path(so.__file__).parent}; python {sys.version.split()[0]}; {os.cpu_count()} cores; "
          f"load average {load_average()}; {time.strftime('%Y-%m-%d %H:%M UTC', time.gmtime())}; "
          f"machine speed {machine_speed_ms():.0f} ms (a fixed workload: lower is faster)")
    results: dict[str, bool] = {}
    try:
        if "cold" in parts:
            cold_commands(env, tmp, args.runs, results)
        if "map" in parts:
            maps(grid, args, env, tmp, results, "map3d" in parts)
        if "design" in parts:
            in_process(args, env, tmp, results)
        if "spea" in parts:
            spea(args, results)
        if "floors" in parts:
            floors(args, results)
    finally:
        shutil.rmtree(tmp, ignore_errors=True)
    print(f"\nload average at the end: {load_average()}; machine speed {machine_speed_ms():.0f} ms")
    print("Summary:")
    for label, ok in results.items():
        print(f"  {verdict(ok)}  {label}")


if __name__ == "__main__":
    main()
