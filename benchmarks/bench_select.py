"""Catalogue selection speed: the whole built-in catalogue, and pruning against exhaustive screening.

    python benchmarks/bench_select.py [--quick] [--workers N]

Prints, in one run on this machine:
  1. the whole maxon2019 catalogue (every pair × PEA, SEA, rigid) for the paper's task (30°, 15°,
     6 rad/s) with --workers N (default 2): wall and CPU time, what was screened, pruned, designed,
     against the 60 s target;
  2. a sub-catalogue of ≥ 300 pairs (motors "EC 45 flat", 432 pairs): pruned and exhaustive
     (prune=False) selection side by side, their times, and whether their top 10 agree.
--quick skips part 1.
"""

from __future__ import annotations

import argparse
import json
import math
import subprocess
import sys
import time

import spring_opt as so
from spring_opt.selection.select import select

TASK = so.Trajectory.sinusoid(math.radians(30), math.radians(15), 6.0)
TARGET_S = 60.0


def timed(**options):
    wall, cpu = time.perf_counter(), time.process_time()
    selection = select(TASK, **options)
    return selection, time.perf_counter() - wall, time.process_time() - cpu


def main() -> None:
    parser = argparse.ArgumentParser()
    parser.add_argument("--quick", action="store_true")
    parser.add_argument("--workers", type=int, default=2)
    args = parser.parse_args()
    select(TASK, family="RE 40", top=1)  # warm: imports and the first builds
    if not args.quick:
        whole, wall, cpu = timed(top=10, workers=args.workers)
        c = whole.counts
        print(f"## Whole catalogue ({c['pairs_total']} pairs × 3 topologies), --workers {args.workers}\n")
        print("| wall [s] | CPU of this process [s] | screened | pruned | over speed rating | designed | target |")
        print("|---:|---:|---:|---:|---:|---:|---|")
        print(f"| {wall:.1f} | {cpu:.1f} | {c['pairs_evaluated']} | {c['pairs_pruned']} | {c['pairs_prefiltered']} "
              f"| {c['pairs_designed']} | ≤ {TARGET_S:.0f} s: {'PASS' if wall <= TARGET_S else 'MISS'} |")
        best = whole.ranked[0]
        print(f"\nBest: {best.motor.part} {best.motor.description} + {best.gear.part} (n = {best.gear.ratio:.4g}), "
              f"{best.topology.upper()} {best.result.design.to_dict()}, {best.result.fun:.4f} J\n")
    family = "EC 45 flat"
    runs = {name: _fresh_run(family, prune) for name, prune in (("pruned", True), ("exhaustive", False))}
    print(f"## Sub-catalogue '{family}' ({runs['pruned']['pairs_filtered']} pairs), one worker, each in a fresh "
          f"process\n")
    print("| | wall [s] | screening [s] | full designs [s] | screened | pruned | designed |")
    print("|---|---:|---:|---:|---:|---:|---:|")
    for name, r in runs.items():
        print(f"| {name} | {r['wall_s']:.1f} | {r['screen_s']:.1f} | {r['design_s']:.1f} | {r['pairs_evaluated']} "
              f"| {r['pairs_pruned']} | {r['pairs_designed']} |")
    same = runs["pruned"]["ranked"] == runs["exhaustive"]["ranked"]
    print(f"\nSame top 10 (parts, topology, energy): {'yes' if same else 'NO'}; pruned/exhaustive screening "
          f"time {runs['pruned']['screen_s'] / runs['exhaustive']['screen_s']:.2f}")


def _fresh_run(family: str, prune: bool) -> dict:
    """select() in a new process (no model builds cached from the other run): its counts and top 10."""
    code = (
        "import json, math, spring_opt as so\n"
        "task = so.Trajectory.sinusoid(math.radians(30), math.radians(15), 6.0)\n"
        f"s = so.select(task, family={family!r}, top=10, prune={prune})\n"
        "print(json.dumps(s.counts | {'wall_s': s.wall_s, 'ranked': [[r.motor.part, r.gear.part, r.topology,"
        " r.result.fun] for r in s.ranked]}))\n")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    return json.loads(out.stdout.splitlines()[-1])


if __name__ == "__main__":
    main()
