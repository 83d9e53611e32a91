"""Speed and accuracy of the optimal design, printed side by side in one run.

    python benchmarks/bench_design.py [--repeat 11] [--runs 5] [--reps 3]

Prints, each next to its target with PASS or MISS:
  1. in-process ``spring_opt.design(task)``, all four topologies: the first call of the process
     (it builds the NLPs), then the median and interquartile range of repeated calls after it, for the
     paper's task (offset 30°, amplitude 15°, 6 rad/s) and a few others; target ≤ 30 ms;
  2. ``spring-opt design --offset 30 --freq 6`` as a fresh subprocess (interpreter start, imports and
     NLP builds included), median of ``--runs``; target ≤ 1.5 s;
  3. against the baseline a competent user would write with the exact model and scipy (below), PEA +
     SEA on BASELINE_TASKS: both times (median over the tasks of each task's median over ``--reps``
     interleaved repetitions), both exact energies per task with ours' relative difference (target:
     ours equal or better to 1e-4), and the speed ratio (target: ours ≥ 10× faster).

The baseline (``GridPolishBaseline``), written here and not in the package on purpose, uses only the
exact CasADi metrics Function of ``spring_opt.model.period.unrolled_expressions`` (interpreted; ``compiled=True``:
``period_functions``, C where the compile cache holds it):
  * PEA: a 9 × 13 grid over k_p × θ_nl in the default bounds, k_p on a square-root scale (0, 1.56,
    6.25, …, 100 N·m/rad: soft springs are where the grid needs detail, and a log grid cannot hold
    k_p = 0), θ_nl every 30°, evaluated in one mapped call; then bounded Nelder–Mead on (k_p, θ_nl) from the best grid
    point, its first simplex one grid cell wide, stopped at xatol 1e-4 and fatol 1e-7 of the energy
    (converged well below the 1e-4 accuracy being compared);
  * SEA: a grid of log10 k_s over [-1, 3] every 0.1 decade in one mapped call, then scipy's bounded
    scalar minimiser on log10 k_s between the best grid point's neighbours (xatol 1e-6 decade).
Its sizes are options. The PEA default is the smallest grid tried (6×7, 8×9, 9×13, 11×13, 15×17)
whose polish reached the best known energy on all of BASELINE_TASKS; 8×9 let Nelder–Mead collapse at
k_p = 0 on two of them (15 % worse). The SEA's occasional misses (up to ~4e-4) are between kinked local
minima a few thousandths of a decade apart, which no grid size tried (21, 41, 61 points) removed.
This is a benchmark, not a test: it reports and never fails.
"""

from __future__ import annotations

import argparse
import math
import statistics
import subprocess
import sys
import time
import warnings
from importlib.metadata import version
from pathlib import Path

import numpy as np
from _common import console_script

TARGET_IN_PROCESS_S = 30e-3
TARGET_CLI_S = 1.5
TARGET_SPEEDUP = 10.0
TARGET_REL_ACCURACY = 1e-4
CLI_ARGS = ["design", "--offset", "30", "--freq", "6"]

#: (offset °, amplitude °, frequency rad/s). The first is the paper's task.
MAIN_TASK = (30.0, 15.0, 6.0)
OTHER_TASKS = ((0.0, 15.0, 7.0), (60.0, 30.0, 6.0), (10.0, 5.0, 2.0), (20.0, 25.0, 12.0))
BASELINE_TASKS = (MAIN_TASK, (0.0, 15.0, 7.0), (60.0, 15.0, 4.0), (10.0, 5.0, 2.0), (45.0, 30.0, 10.0),
                  (20.0, 25.0, 12.0), (50.0, 10.0, 1.0), (5.0, 20.0, 8.0), (40.0, 5.0, 11.0),
                  (15.0, 30.0, 3.0), (60.0, 30.0, 6.0), (0.0, 5.0, 12.0))
#: Warm-up task for part 3 (not among BASELINE_TASKS).
WARMUP_TASK = (25.0, 12.0, 5.0)


def quartiles(samples: list[float]) -> tuple[float, float, float]:
    if len(samples) == 1:
        return samples[0], samples[0], samples[0]
    q1, median, q3 = statistics.quantiles(samples, n=4, method="inclusive")
    return q1, median, q3


def verdict(ok: bool) -> str:
    return "PASS" if ok else "MISS"


def report(label: str, samples: list[float], target: float | None, unit: float = 1e3,
           unit_name: str = "ms") -> bool | None:
    if target is None:
        print(f"  {label:<46} {samples[0] * unit:9.1f} {unit_name} (once; a one-time cost, no target)")
        return None
    q1, median, q3 = quartiles(samples)
    ok = median <= target
    digits = 1 if unit_name == "ms" else 3
    print(f"  {label:<46} median {median * unit:9.{digits}f} {unit_name}  IQR {(q3 - q1) * unit:7.{digits}f} {unit_name}"
          f"  (n={len(samples)})  target <= {target * unit:g} {unit_name}: {verdict(ok)}")
    return ok


def source_revision(package_dir: Path) -> str:
    """Short commit of the package's git checkout, '+dirty' if it has uncommitted changes."""
    try:
        run = {"cwd": package_dir, "capture_output": True, "text": True, "timeout": 10}
        head = subprocess.run(["git", "rev-parse", "--short", "HEAD"], check=False, **run).stdout.strip()
        dirty = subprocess.run(["git", "status", "--porcelain", "--", "."], check=False, **run).stdout.strip()
        return f"{head}{'+dirty' if dirty else ''}" if head else "unknown"
    except (OSError, subprocess.SubprocessError):
        return "unknown"


def make_task(so, spec):
    offset_deg, amplitude_deg, freq = spec
    return so.Trajectory.sinusoid(math.radians(offset_deg), math.radians(amplitude_deg), freq)


def task_label(spec) -> str:
    return f"{spec[0]:g}°±{spec[1]:g}° {spec[2]:g} rad/s"


class GridPolishBaseline:
    """Vectorised grid on the exact model, then a scipy polish on the exact model (module doc)."""

    def __init__(self, problem, kp_points: int = 9, theta_points: int = 13, ks_points: int = 41,
                 compiled: bool = False):
        """``compiled``: the exact model as spring_opt.model.period.period_functions gives it after
        ``optimise.precompile`` (C), else its SX Function as built (interpreted, the baseline as the
        speed targets were set)."""
        from spring_opt.model.metrics import METRIC_NAMES
        from spring_opt.model.period import DEFAULT_SAMPLES, FULL_LAYOUT, period_functions, unrolled_expressions

        self.fn, _ = (period_functions if compiled else unrolled_expressions)(problem, 1, DEFAULT_SAMPLES, False)
        self.energy = METRIC_NAMES.index("energy_elec_J")
        self.kp_axis = np.linspace(0.0, 10.0, kp_points) ** 2
        self.theta_axis = np.linspace(-math.pi, math.pi, theta_points)
        k, th = np.meshgrid(self.kp_axis, self.theta_axis, indexing="ij")
        self.grid_kp, self.grid_theta = k.ravel(), th.ravel()
        self.pea_variables = FULL_LAYOUT.columns(k_p=self.grid_kp, m_p=self.grid_kp * self.grid_theta)
        self.log_ks_axis = np.linspace(-1.0, 3.0, ks_points)
        self.sea_variables = FULL_LAYOUT.columns(c_s=10.0 ** -self.log_ks_axis)
        # built once, like any user would keep them
        self.pea_map = self.fn.map(self.grid_kp.size)
        self.sea_map = self.fn.map(self.log_ks_axis.size)
        self.evaluations = 0

    def _one(self, params, variables) -> float:
        self.evaluations += 1
        return float(self.fn(params, variables)[self.energy])

    def pea(self, task) -> tuple[float, float, float]:
        """(energy, k_p, θ_nl) of the best PEA."""
        from scipy.optimize import minimize

        params = task.parameters()
        m = self.grid_kp.size
        values = np.asarray(self.pea_map(np.tile(params[:, None], (1, m)), self.pea_variables))[self.energy]
        self.evaluations += m
        i = int(np.argmin(values))
        x0 = np.array([self.grid_kp[i], self.grid_theta[i]])
        ik = int(np.searchsorted(self.kp_axis, x0[0]))
        n_k = self.kp_axis.size
        dk = 0.5 * (self.kp_axis[min(ik + 1, n_k - 1)] - self.kp_axis[max(ik - 1, 0)])
        dth = self.theta_axis[1] - self.theta_axis[0]
        simplex = np.array([x0, x0 + [dk if ik < n_k - 1 else -dk, 0.0],
                            x0 + [0.0, dth if x0[1] < math.pi else -dth]])
        res = minimize(lambda x: self._one(params, [x[0], x[0] * x[1], 0.0]), x0, method="Nelder-Mead",
                       bounds=[(0.0, 100.0), (-math.pi, math.pi)],
                       options={"initial_simplex": simplex, "xatol": 1e-4, "fatol": 1e-7 * abs(values[i]),
                                "maxiter": 2000})
        if res.fun < values[i]:
            return float(res.fun), float(res.x[0]), float(res.x[1])
        return float(values[i]), float(x0[0]), float(x0[1])

    def sea(self, task) -> tuple[float, float]:
        """(energy, k_s) of the best SEA."""
        from scipy.optimize import minimize_scalar

        params = task.parameters()
        m = self.log_ks_axis.size
        values = np.asarray(self.sea_map(np.tile(params[:, None], (1, m)), self.sea_variables))[self.energy]
        self.evaluations += m
        j = int(np.argmin(values))
        lo, hi = self.log_ks_axis[max(j - 1, 0)], self.log_ks_axis[min(j + 1, m - 1)]
        res = minimize_scalar(lambda s: self._one(params, [0.0, 0.0, 10.0 ** -s]), bounds=(lo, hi),
                              method="bounded", options={"xatol": 1e-6})
        if res.fun < values[j]:
            return float(res.fun), float(10.0 ** res.x)
        return float(values[j]), float(10.0 ** self.log_ks_axis[j])

    def __call__(self, task) -> dict:
        self.evaluations = 0
        pea, k_p, theta = self.pea(task)
        sea, k_s = self.sea(task)
        return {"pea": pea, "sea": sea, "k_p": k_p, "theta_nl_rad": theta, "k_s": k_s,
                "evaluations": self.evaluations}


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeat", type=int, default=11, help="warm in-process design calls per task")
    parser.add_argument("--runs", type=int, default=5, help="cold command-line runs to time")
    parser.add_argument("--reps", type=int, default=3, help="repetitions per task in the baseline comparison")
    parser.add_argument("--kp-points", type=int, default=9, help="baseline grid: k_p points")
    parser.add_argument("--theta-points", type=int, default=13, help="baseline grid: theta_nl points")
    parser.add_argument("--ks-points", type=int, default=41, help="baseline grid: log k_s points")
    args = parser.parse_args()

    t0 = time.perf_counter()
    import spring_opt as so
    from spring_opt.optimise.design import design
    import_s = time.perf_counter() - t0

    verdicts: dict[str, bool] = {}
    problem = so.load_problem()
    package_dir = Path(so.__file__).parent
    print(f"spring_opt {version('spring_opt')} from {package_dir} (commit {source_revision(package_dir)});"
          f" python {sys.version.split()[0]}")
    print(f"import spring_opt + spring_opt.optimise.design: {import_s * 1e3:.0f} ms")

    # --- 1. in-process, all four topologies ------------------------------------------------------------
    print(f"\n1. In-process design(task), all four topologies (problem {problem.name}, energy_elec):")
    task = make_task(so, MAIN_TASK)
    t0 = time.perf_counter()
    study = design(task, problem=problem)
    report(f"first call, {task_label(MAIN_TASK)} (builds the NLPs)", [time.perf_counter() - t0], None)
    for spec in (MAIN_TASK, *OTHER_TASKS):
        task = make_task(so, spec)
        times, walls = [], {}
        for _ in range(args.repeat):
            t0 = time.perf_counter()
            study = design(task, problem=problem)
            times.append(time.perf_counter() - t0)
            for name, d in study.designs.items():
                walls.setdefault(name, []).append(d.solver.wall_s)
        ok = report(f"warm, {task_label(spec)}", times, TARGET_IN_PROCESS_S)
        verdicts[f"design() 4 topologies, {task_label(spec)} <= 30 ms"] = ok
        parts = "  ".join(f"{name} {statistics.median(w) * 1e3:.1f}" for name, w in walls.items())
        status = ", ".join(f"{name} {d.solver.status}" for name, d in study.designs.items())
        print(f"      per topology (solver wall_s, median, ms): {parts};  status: {status}")

    # --- 2. cold command line ----------------------------------------------------------------------------
    script = console_script()
    print(f"\n2. Cold command line, process start included: {Path(script).name} {' '.join(CLI_ARGS)}")
    cli = []
    for _ in range(args.runs):
        t0 = time.perf_counter()
        completed = subprocess.run([script, *CLI_ARGS], capture_output=True, text=True, check=False)
        cli.append(time.perf_counter() - t0)
        if completed.returncode != 0:
            sys.exit(f"spring-opt failed: {completed.stderr.strip()}")
    verdicts["spring-opt design --offset 30 --freq 6 cold <= 1.5 s"] = report(
        "spring-opt design --offset 30 --freq 6", cli, TARGET_CLI_S, 1.0, "s")

    # --- 3. against the competent baseline ---------------------------------------------------------------
    baseline = GridPolishBaseline(problem, args.kp_points, args.theta_points, args.ks_points)
    print(f"\n3. PEA + SEA against the grid + scipy polish baseline on {len(BASELINE_TASKS)} tasks"
          f" (grid {args.kp_points}×{args.theta_points} k_p×θ_nl, {args.ks_points} log k_s;"
          f" {args.reps} interleaved reps per task, per-task median):")
    warm = make_task(so, WARMUP_TASK)
    baseline(warm)
    design(warm, problem=problem, topologies=("pea", "sea"))
    header = (f"  {'task':<22} {'base ms':>8} {'ours ms':>8} {'ratio':>6} {'evals':>6}  "
              f"{'PEA base J':>11} {'PEA ours J':>11} {'rel':>9}  {'SEA base J':>11} {'SEA ours J':>11} {'rel':>9}")
    print(header)
    base_times, our_times, ratios, worst_rel = [], [], [], -math.inf
    accuracy_misses = []
    for spec in BASELINE_TASKS:
        task = make_task(so, spec)
        bt, ot = [], []
        with warnings.catch_warnings(record=True) as caught:
            warnings.simplefilter("always")
            for _ in range(args.reps):
                t0 = time.perf_counter()
                base = baseline(task)
                bt.append(time.perf_counter() - t0)
                t0 = time.perf_counter()
                ours = design(task, problem=problem, topologies=("pea", "sea"))
                ot.append(time.perf_counter() - t0)
        b, o = statistics.median(bt), statistics.median(ot)
        base_times.append(b)
        our_times.append(o)
        ratios.append(b / o)
        cells = []
        for topo in ("pea", "sea"):
            e_base, e_ours = base[topo], ours.designs[topo].fun
            rel = (e_ours - e_base) / abs(e_base)
            worst_rel = max(worst_rel, rel)
            if rel > TARGET_REL_ACCURACY:
                accuracy_misses.append(f"{topo} {task_label(spec)}")
            cells.append(f"{e_base:11.6f} {e_ours:11.6f} {rel:+9.1e}")
        note = "" if not caught else f"  ({len(caught)} warning(s): {caught[0].message})"
        print(f"  {task_label(spec):<22} {b * 1e3:8.1f} {o * 1e3:8.1f} {b / o:6.2f} {base['evaluations']:6d}  "
              f"{cells[0]}  {cells[1]}{note}")
    b_med, o_med = statistics.median(base_times), statistics.median(our_times)
    speedup = b_med / o_med
    print("  rel = (ours - baseline) / baseline exact energy; negative: ours lower (better)")
    print(f"  baseline PEA+SEA per task: median {b_med * 1e3:.1f} ms (the issue quotes about 60 ms)")
    print(f"  spring_opt.design(task, topologies=('pea', 'sea')) per task: median {o_med * 1e3:.1f} ms")
    ok_speed = speedup >= TARGET_SPEEDUP
    print(f"  speed ratio baseline/ours (medians): {speedup:.2f}x  (per-task ratios: median "
          f"{statistics.median(ratios):.2f}x, min {min(ratios):.2f}x)  target >= {TARGET_SPEEDUP:g}x: "
          f"{verdict(ok_speed)}")
    ok_acc = not accuracy_misses
    print(f"  accuracy: worst rel {worst_rel:+.1e} over {2 * len(BASELINE_TASKS)} designs; ours equal or "
          f"better to {TARGET_REL_ACCURACY:g}: {verdict(ok_acc)}"
          + ("" if ok_acc else f" (worse on: {', '.join(accuracy_misses)})"))
    verdicts[f"vs baseline: >= {TARGET_SPEEDUP:g}x faster (median)"] = ok_speed
    verdicts[f"vs baseline: equal or better energy to {TARGET_REL_ACCURACY:g}"] = ok_acc

    print("\nSummary:")
    for label, ok in verdicts.items():
        print(f"  {verdict(bool(ok))}  {label}")


if __name__ == "__main__":
    main()
