"""Speed of one exact evaluation: in-process and as a cold command-line call.

    python benchmarks/bench_evaluate.py [--repeat 300] [--runs 5]

Prints, each next to its target:
  * in-process ``spring_opt.evaluate`` of one design on one task: the first call of the process (which
    builds and caches the CasADi Function), then the median and interquartile range over repeated
    calls with the cache warm, for the same task and for a new task each call (one Function serves
    every task);
  * the wall time of ``spring-opt evaluate --topology sea --ks 4 --offset 0 --freq 7 --json`` as a
    fresh subprocess (interpreter start, imports and model build included), median of ``--runs``.
This is a benchmark, not a test: it reports and never fails.
"""

from __future__ import annotations

import argparse
import math
import statistics
import subprocess
import sys
import time
from importlib.metadata import version
from pathlib import Path

from _common import console_script

TARGET_IN_PROCESS_S = 2e-3
TARGET_CLI_S = 1.0
CLI_ARGS = ["evaluate", "--topology", "sea", "--ks", "4", "--offset", "0", "--freq", "7", "--json"]


def quartiles(samples: list[float]) -> tuple[float, float, float]:
    q1, median, q3 = statistics.quantiles(samples, n=4, method="inclusive")
    return q1, median, q3


def report(label: str, samples: list[float], target: float | None) -> None:
    if len(samples) == 1:
        print(f"  {label:<44} {samples[0] * 1e3:8.3f} ms (once; a one-time cost, no target)")
        return
    q1, median, q3 = quartiles(samples)
    verdict = "meets" if median < target else "MISSES"
    print(f"  {label:<44} median {median * 1e3:8.3f} ms  IQR {(q3 - q1) * 1e3:7.3f} ms"
          f"  (n={len(samples)})  target < {target * 1e3:g} ms: {verdict}")


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeat", type=int, default=300, help="warm in-process calls to time")
    parser.add_argument("--runs", type=int, default=5, help="cold command-line runs to time")
    args = parser.parse_args()

    t0 = time.perf_counter()
    import spring_opt as so
    import_s = time.perf_counter() - t0

    problem = so.load_problem()
    design = so.Design.from_values("sea", k_s=4.0)
    task = so.Trajectory.sinusoid(0.0, math.radians(15), 7.0)

    print(f"spring_opt {version('spring_opt')} from {Path(so.__file__).parent}; python {sys.version.split()[0]}")
    print(f"import spring_opt: {import_s * 1e3:.0f} ms")
    print("In-process exact evaluation, SEA k_s = 4 N·m/rad, offset 0°, amplitude 15°, 7 rad/s, N = 256:")
    t0 = time.perf_counter()
    first = so.evaluate(design, task, problem=problem)
    report("first call (builds + caches the Function)", [time.perf_counter() - t0], None)

    same = []
    for _ in range(args.repeat):
        t0 = time.perf_counter()
        so.evaluate(design, task, problem=problem)
        same.append(time.perf_counter() - t0)
    report("warm cache, same task", same, TARGET_IN_PROCESS_S)

    fresh = []
    for i in range(args.repeat):
        other = so.Trajectory.sinusoid(math.radians(i % 40), math.radians(15), 4.0 + 0.01 * i)
        t0 = time.perf_counter()
        so.evaluate(design, other, problem=problem)
        fresh.append(time.perf_counter() - t0)
    report("warm cache, a new task each call", fresh, TARGET_IN_PROCESS_S)
    pea = so.Design.from_values("pea", k_p=6.0, theta_nl_rad=math.radians(17.3))
    so.evaluate(pea, task, problem=problem)
    pea_times = []
    for _ in range(args.repeat):
        t0 = time.perf_counter()
        so.evaluate(pea, task, problem=problem)
        pea_times.append(time.perf_counter() - t0)
    report("warm cache, PEA k_p = 6, θ_nl = 17.3°", pea_times, TARGET_IN_PROCESS_S)

    script = console_script()
    print(f"Cold command line, process start included: {Path(script).name} {' '.join(CLI_ARGS)}")
    cli = []
    for _ in range(args.runs):
        t0 = time.perf_counter()
        completed = subprocess.run([script, *CLI_ARGS], capture_output=True, text=True)
        cli.append(time.perf_counter() - t0)
        if completed.returncode != 0:
            sys.exit(f"spring-opt failed: {completed.stderr.strip()}")
    report("spring-opt evaluate ... --json", cli, TARGET_CLI_S)
    print(f"  (energy_elec_J = {first.metrics['energy_elec_J']:.6f} J in-process)")


if __name__ == "__main__":
    main()
