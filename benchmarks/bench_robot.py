"""Speed and accuracy of ``design_robot`` (issue 20, section 9), each beside a brute force in one run.

    python benchmarks/bench_robot.py [--repeat 3] [--skip-arm]

Prints, each next to its target with PASS or MISS:
  1. the two-joint leg on its walking cycle (problems/robots/leg_walk.csv), all 9 monoarticular
     configurations: the first call (it builds the models), then the median of ``--repeat`` warm calls;
     target ≤ 1 s warm;
  2. the same with and without the leg's biarticular spring (18 configurations): target ≤ 3 s warm;
  3. the three-joint arm (arm3, 27 configurations): target ≤ 15 s warm;
  4. accuracy: per configuration of 1 (and the biarticular PEA+PEA and rigid+rigid of 2), ours against a
     brute force on the same exact model: a grid over every free variable (k_p and k_b at 0 and
     log-spaced, θ_nl or x_0 linear, k_s log-spaced), then bounded Nelder–Mead from the best two grid
     points (tests/test_robot_design.py's ``brute_force``); target: ours ≤ brute force · (1 + 1e-3).
     The brute force's own time is printed beside ours.
This is a benchmark, not a test: it reports and never fails.
"""

from __future__ import annotations

import argparse
import statistics
import sys
import time
import warnings
from pathlib import Path

from _common import load_module

import spring_opt.robot.design as rd
from spring_opt.robot.task import load_joint_trajectory
from spring_opt.robot.urdf import load_robot

TARGET_LEG_S = 1.0
TARGET_LEG_BIARTICULAR_S = 3.0
TARGET_ARM_S = 15.0
TARGET_REL_ACCURACY = 1e-3


def verdict(ok: bool) -> str:
    return "PASS" if ok else "MISS"


def timed(call, repeat: int) -> tuple[float, float, object]:
    """(first call's time, median of ``repeat`` further calls, the last result)."""
    t0 = time.perf_counter()
    result = call()
    first = time.perf_counter() - t0
    samples = []
    for _ in range(repeat):
        t0 = time.perf_counter()
        result = call()
        samples.append(time.perf_counter() - t0)
    return first, statistics.median(samples), result


def speed(label: str, call, repeat: int, target: float):
    first, warm, study = timed(call, repeat)
    print(f"  {label:<52} first {first:6.2f} s, warm {warm:6.2f} s (target ≤ {target:g} s)  {verdict(warm <= target)}")
    return study


def accuracy(study, robot, task, brute_force, points: dict | None = None, only=None) -> bool:
    """Each configuration's optimum against the brute force on the same exact model; True if all pass."""
    ok_all = True
    for entry in study.ranked:
        if only is not None and (entry.label not in only):
            continue
        structure = tuple(robot.biarticular[s.name] for s in entry.biarticular)  # k_b, x0 free again
        model = rd._model(robot, task, tuple(entry.configuration.items()), structure, study.bus)
        goal = rd._Objective(rd.OBJECTIVES[study.objective].metric, ())
        box = rd._box(model.names, entry.configuration, structure)
        if box.free.size == 0:
            continue
        t0 = time.perf_counter()
        brute, _ = brute_force(model, goal, box, points=points)
        wall = time.perf_counter() - t0
        rel = (entry.fun - brute) / abs(brute)
        ok = rel <= TARGET_REL_ACCURACY
        ok_all &= ok
        print(f"    {entry.label:<34} ours {entry.fun:.6f}  brute force {brute:.6f} ({wall:5.1f} s)  "
              f"rel {rel:+.1e}  {verdict(ok)}")
    return ok_all


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--repeat", type=int, default=3)
    parser.add_argument("--skip-arm", action="store_true")
    args = parser.parse_args()
    tests_dir = Path(__file__).resolve().parent.parent / "tests"
    sys.path.insert(0, str(tests_dir))             # the test module imports its neighbour cli_runner
    tests = load_module("test_robot_design", tests_dir / "test_robot_design.py")
    warnings.simplefilter("ignore")
    robot = load_robot("leg")
    task = load_joint_trajectory("leg_walk", robot=robot)
    print(f"leg ({', '.join(robot.joints)}) on leg_walk: K = {task.harmonics}, period {task.period_s:.3g} s")
    mono = speed("1. 9 monoarticular configurations", lambda: rd.design_robot(robot, task, biarticular=[]),
                 args.repeat, TARGET_LEG_S)
    both = speed("2. 18 configurations, with and without hip_knee", lambda: rd.design_robot(robot, task),
                 args.repeat, TARGET_LEG_BIARTICULAR_S)
    print(f"  best without the biarticular spring: {mono.best.label} {mono.best.fun:.5g} J; with it allowed: "
          f"{both.best.label} {both.best.fun:.5g} J; rigid {mono.baseline.fun:.5g} J")
    if not args.skip_arm:
        arm = load_robot("arm3")
        arm_task = load_joint_trajectory("arm3_task", robot=arm)
        study = speed("3. arm3, 27 configurations", lambda: rd.design_robot(arm, arm_task, biarticular=[]),
                      args.repeat, TARGET_ARM_S)
        print(f"  arm3 best: {study.best.label} {study.best.fun:.5g} J; rigid {study.baseline.fun:.5g} J")
    print("4. accuracy against the brute force (target rel ≤ 1e-3)")
    ok = accuracy(mono, robot, task, tests.brute_force)
    ok &= accuracy(both, robot, task, tests.brute_force, points={"stiffness": 5, "ratio": 5, "compliance": 11},
                   only=("hip=pea, knee=pea + hip_knee", "hip=rigid, knee=rigid + hip_knee"))
    print(f"  all {verdict(ok)}")
    sys.stdout.flush()


if __name__ == "__main__":
    main()
