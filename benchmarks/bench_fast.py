"""The fast optimiser's speed targets, each beside the baseline measured in the same run (2 cores, shared).

    python benchmarks/bench_fast.py [--quick] [--workers 2] [--accuracy-cells 40] [--baseline-cells 60]

Every time is printed as wall and CPU (time.process_time, or the children's rusage for subprocesses):
the machine is shared, and CPU time is what other load disturbs least. The run starts with an empty
compile cache of its own (SPRING_OPT_CACHE in a temporary folder, spring_opt/compiled.py), so the
first map pays the compiler and the cold commands run as on a new machine.

1. Cold commands (fresh processes, empty cache): ``spring-opt design --offset 30 --freq 6`` (≤ 1.0 s),
   ``design --trajectory gait_knee`` and ``design --tasks knee_tasks`` (≤ 3 s).
2. ``spring-opt map --offset 0:60:1.5 --freq 2:12:0.25 --topology pea,sea,rigid --workers 2``: once with
   the empty cache (it compiles), once with it warm (≤ 8 s); against GridPolishBaseline
   (bench_design.py, grid + scipy polish of the same exact model) on a sample of cells on as many
   worker processes, extrapolated to the whole map (≥ 5×, aim 10×): on the interpreted exact model, the
   baseline as the target was set, and on the same model compiled (compiled.py), which the package's
   own exact Functions use after ``precompile``.
3. Accuracy of the map: on ``--accuracy-cells`` sampled cells (≥ 40), the PEA and SEA of map.csv at
   4096 samples against tests/bruteforce.py's dense_reference (its grids and notch scan, then
   Nelder–Mead at 4096 samples): every cell within 1e-3.
4. The 3-D map 41 × 41 × 6 (amplitude 5:30:5), warm cache: ≤ 60 s.
5. In-process design(), warm: all four topologies ≤ 40 ms median, PEA + SEA ≤ 10 ms; beside the
   baseline on the same tasks, and interpreted (SPRING_OPT_COMPILE=0) beside compiled.
6. SPEA alone against a 3-D grid + scipy polish of the same exact model (≥ 20×, equal accuracy), the
   baseline interpreted and compiled as in 2.
7. Floors: one IPOPT solve, one exact point interpreted and compiled, one Newton step, and how a map
   cell's time splits between them (the evidence for the targets this does not meet).

``--quick``: an 11 × 11 map, a 11 × 11 × 2 3-D map, 12 accuracy cells; for a check in a few minutes.
``--parts``: a subset (the 3-D map needs the map's part).
A benchmark, not a test: it reports and never fails.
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
QUICK = {"offset": "0:60:6", "freq": "2:12:1", "amplitude3d": "5:30:25"}
TARGETS = {"cli": 1.0, "cli_fit": 3.0, "map": 8.0, "map_ratio": 5.0, "map3d": 60.0, "design4": 40e-3,
           "design2": 10e-3, "spea_ratio": 20.0, "rtol": 1e-3}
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
    done = subprocess.run([console_script(), *args], capture_output=True, text=True, env=env, check=False)
    wall, cpu = time.perf_counter() - t0, children_cpu() - cpu0
    if done.returncode != 0:
        sys.exit(f"spring-opt {' '.join(args)} failed: {done.stderr.strip()}")
    return wall, cpu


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

def cold_commands(env: dict, runs: int, results: dict) -> None:
    print(f"\n1. Cold commands, fresh processes, empty compile cache (median of {runs}):")
    for label, args, target in (("design --offset 30 --freq 6", ["design", "--offset", "30", "--freq", "6"], "cli"),
                                ("design --trajectory gait_knee", ["design", "--trajectory", "gait_knee"], "cli_fit"),
                                ("design --tasks knee_tasks", ["design", "--tasks", "knee_tasks"], "cli_fit")):
        walls, cpus = zip(*[run_command(args, env) for _ in range(runs)], strict=True)
        wall, cpu = statistics.median(walls), statistics.median(cpus)
        ok = wall <= TARGETS[target]
        print(f"   spring-opt {label:<32} wall {wall:6.2f} s  CPU {cpu:6.2f} s   target <= {TARGETS[target]:g} s: "
              f"{verdict(ok)}")
        results[f"cold spring-opt {label}: {wall:.2f} s wall, {cpu:.2f} s CPU <= {TARGETS[target]:g} s"] = ok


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


def maps(grid: dict, args, env: dict, tmp: Path, results: dict, map3d: bool = True) -> None:
    from spring_opt.cli.ranges import parse_range

    offsets, freqs = parse_range(grid["offset"]), parse_range(grid["freq"])
    n_cells = len(offsets) * len(freqs)
    base = ["map", "--offset", grid["offset"], "--freq", grid["freq"], "--topology", "pea,sea,rigid",
            "--workers", str(args.workers), "--quiet"]
    print(f"\n2. spring-opt {' '.join(base)} ({len(offsets)} × {len(freqs)} = {n_cells} cells)")
    first_wall, first_cpu = run_command([*base, "--out", str(tmp / "map1")], env)
    print("   empty compile cache (compiles the PEA and SEA objectives, the exact metrics and series first): "
          f"wall {first_wall:.1f} s, "
          f"CPU {first_cpu:.1f} s")
    walls, cpus = [], []
    for k in range(args.map_runs):
        wall, cpu = run_command([*base, "--out", str(tmp / f"map2_{k}")], env)
        walls.append(wall)
        cpus.append(cpu)
    wall, cpu = statistics.median(walls), statistics.median(cpus)
    meta = json.loads((tmp / "map2_0" / "map.json").read_text())
    ok_wall = wall <= TARGETS["map"]
    print(f"   warm cache, median of {args.map_runs}: wall {wall:.1f} s (runs {', '.join(f'{w:.1f}' for w in walls)}), "
          f"CPU {cpu:.1f} s of which {meta['cell_cpu_s']:.1f} s in the cells ({meta['cell_cpu_s'] / n_cells * 1e3:.1f} ms "
          f"a cell); target <= {TARGETS['map']:g} s: {verdict(ok_wall)}")
    results[f"map {n_cells} cells, {args.workers} workers, warm cache: {wall:.1f} s <= {TARGETS['map']:g} s"] = ok_wall

    rng = np.random.default_rng(12)
    cells = [(float(o), float(f)) for o in offsets for f in freqs]
    sample = [cells[i] for i in sorted(rng.choice(len(cells), min(args.baseline_cells, len(cells)), replace=False))]
    ratios = {}
    for compiled in (False, True):
        with pool(args.workers) as executor:
            timed = list(executor.map(grid_cell, *zip(*sample, strict=True), [compiled] * len(sample)))
        base_wall = statistics.mean(t[0] for t in timed) * n_cells / args.workers
        base_cpu = statistics.mean(t[1] for t in timed) * n_cells
        ratios[compiled] = base_wall / wall, base_cpu / meta["cell_cpu_s"]
        print(f"   baseline (grid + scipy polish, bench_design.py) on the {'compiled' if compiled else 'interpreted'} "
              f"exact model, {len(sample)} sampled cells on {args.workers} workers: "
              f"{statistics.mean(t[0] for t in timed) * 1e3:.0f} ms wall, {statistics.mean(t[1] for t in timed) * 1e3:.0f} ms "
              f"CPU a cell; for the map {base_wall:.1f} s on {args.workers} cores: ratio {ratios[compiled][0]:.1f}x wall "
              f"(whole command), {ratios[compiled][1]:.1f}x CPU (in the cells)")
    ratio, cpu_ratio = ratios[False]
    ok_ratio = ratio >= TARGETS["map_ratio"]
    print(f"   target >= {TARGETS['map_ratio']:g}x (aim 10x) against the interpreted baseline, as the target was set: "
          f"{verdict(ok_ratio)}; against the same model compiled {ratios[True][0]:.1f}x wall, {ratios[True][1]:.1f}x CPU")
    results[f"map vs grid + scipy: {ratio:.1f}x wall, {cpu_ratio:.1f}x CPU >= {TARGETS['map_ratio']:g}x"] = ok_ratio

    designs = read_map_designs(tmp / "map2_0" / "map.csv")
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
    wall3, cpu3 = run_command([*base, "--amplitude", grid["amplitude3d"], "--out", str(tmp / "map3d")], env)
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


def in_process(args, results: dict) -> None:
    import spring_opt as so
    from spring_opt.optimise import case
    from spring_opt.optimise import design as module

    problem = so.load_problem()
    baseline = load_module("bench_design", HERE / "bench_design.py").GridPolishBaseline(problem)
    t0 = time.perf_counter()
    compiled_now = module.precompile(problem=problem)
    print(f"\n5. In-process design(), warm, on {len(DESIGN_TASKS)} tasks (median over the tasks of each task's "
          f"median of {args.repeat}); precompile: {compiled_now} Functions in {time.perf_counter() - t0:.1f} s")
    rows = {}
    for mode in ("compiled", "interpreted"):
        os.environ["SPRING_OPT_COMPILE"] = "1" if mode == "compiled" else "0"
        case.objective_function.cache_clear()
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
    base = [timed(lambda: baseline(sinusoid(so, spec)), args.repeat) for spec in DESIGN_TASKS]
    base_wall, base_cpu = statistics.median(b[0] for b in base), statistics.median(b[1] for b in base)
    for mode, (w4, c4, w2, c2) in rows.items():
        print(f"   {mode:<12} 4 topologies: wall {w4 * 1e3:6.1f} ms, CPU {c4 * 1e3:6.1f} ms;   PEA + SEA: wall "
              f"{w2 * 1e3:6.1f} ms, CPU {c2 * 1e3:6.1f} ms   (baseline PEA + SEA: wall {base_wall * 1e3:.1f} ms, "
              f"CPU {base_cpu * 1e3:.1f} ms: {base_cpu / c2:.1f}x)")
    w4, c4, w2, c2 = rows["compiled"]
    ok4, ok2 = w4 <= TARGETS["design4"], w2 <= TARGETS["design2"]
    print(f"   targets (compiled): 4 topologies <= {TARGETS['design4'] * 1e3:g} ms: {verdict(ok4)};  PEA + SEA <= "
          f"{TARGETS['design2'] * 1e3:g} ms: {verdict(ok2)}")
    results[f"design() 4 topologies warm: {w4 * 1e3:.1f} ms wall, {c4 * 1e3:.1f} ms CPU <= 40 ms"] = ok4
    results[f"design() PEA + SEA warm: {w2 * 1e3:.1f} ms wall, {c2 * 1e3:.1f} ms CPU <= 10 ms"] = ok2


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
    from spring_opt.model.period import DEFAULT_SAMPLES, period_expressions, period_functions

    problem = so.load_problem()
    models = {compiled: (period_functions if compiled else period_expressions)(problem, 1, DEFAULT_SAMPLES, False)[0]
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
    from spring_opt.optimise import design as module
    from spring_opt.optimise.case import Case, objective_expressions, objective_function
    from spring_opt.optimise.nlp import design_nlp
    from spring_opt.optimise.polish import _exact_derivatives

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
        slow = objective_expressions(problem, topology, "energy_elec", 1).map(20)
        points = np.repeat(x[:, None], 20, axis=1)
        per_fast = timed(lambda: fast(task.parameters(), points), 50)[1] / 20
        per_slow = timed(lambda: slow(task.parameters(), points), 50)[1] / 20
        one = objective_function(problem, topology, "energy_elec", 1, (), 1)
        plain_call = timed(lambda: one(task.parameters(), x), 50)[1]
        buffer_call = timed(lambda: buffered.call(one, task.parameters(), x), 50)[1]
        print(f"   {topology}: one IPOPT solve from 1 % off the optimum {solve * 1e3:.2f} ms; one exact point (256 "
              f"samples, batches of 20) {per_slow * 1e6:.0f} µs interpreted, {per_fast * 1e6:.0f} µs compiled; "
              f"one call of one point {plain_call * 1e6:.0f} µs from Python, {buffer_call * 1e6:.0f} µs buffered")
    hessian = _exact_derivatives(problem, "energy_elec", "pea", 1)
    newton_s = timed(lambda: hessian(task.parameters(), [3.0, 3.0, 0.0]), 50)[1]
    print(f"   exact gradient + Hessian (Newton step) {newton_s * 1e3:.2f}"
          f" ms; full exact evaluate() "
          f"{timed(lambda: so.evaluate(so.Design('rigid'), task, problem=problem), 50)[1] * 1e3:.2f} ms")
    from spring_opt.cli.ranges import parse_range

    topology_map([math.radians(30.0)], [5.0], workers=1, progress=False)
    profile = cProfile.Profile()
    profile.enable()
    cells = topology_map(np.radians([28.5, 30.0]), parse_range("2:12:0.25"), workers=1, progress=False)
    profile.disable()
    stats = pstats.Stats(profile).stats
    total = sum(v[3] for k, v in stats.items() if k[2] == "solve_cell" and k[0].endswith("maps.py"))
    where = {"solve": "nlp.py", "exact_objective_batch": "case.py", "weighted_derivatives": "case.py",
             "evaluate": "model.py", "default_starts": "starts.py"}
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
    parser.add_argument("--map-runs", type=int, default=3, help="warm-cache runs of the 2-D map")
    parser.add_argument("--runs", type=int, default=3, help="runs of each cold command")
    parser.add_argument("--repeat", type=int, default=7)
    parser.add_argument("--spea-repeat", type=int, default=3)
    parser.add_argument("--parts", default="cold,map,map3d,design,spea,floors",
                        help="comma list of the parts to run: cold (1), map (2, 3), map3d (4), design (5), spea (6), "
                             "floors (7)")
    args = parser.parse_args()
    parts = set(args.parts.split(","))
    grid = QUICK if args.quick else FULL
    args.accuracy_cells = args.accuracy_cells or (12 if args.quick else 40)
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
            cold_commands(env, args.runs, results)
        if "map" in parts:
            maps(grid, args, env, tmp, results, "map3d" in parts)
        if "design" in parts:
            in_process(args, results)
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
