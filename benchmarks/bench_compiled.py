"""What the obvious speed-ups would buy (evidence for issues 3 and 4, not used by the package).

The design optimiser spends most of its time in batched calls of the exact model (the polish), which
CasADi evaluates in its SX virtual machine. This script
  1. times the same Function interpreted and compiled with CasADi's JIT (a C compiler at run time),
     per design point, and the compile time;
  2. splits one warm design() of the PEA into IPOPT and the exact polish;
  3. tries IPOPT on the 256-sample smoothed model with small widths in place of the exact polish
     (from the optimum perturbed by 2-3 %, as the 64-sample stage leaves it): time, iterations, and
     how far its exact energy ends above design()'s.

Run: python benchmarks/bench_compiled.py
"""

from __future__ import annotations

import cProfile
import math
import pstats
import shutil
import statistics
import time

import casadi as ca
import numpy as np

import spring_opt as so
from spring_opt.optimise.case import objective_function

POINTS = 20
REPEATS = 30


def per_point_us(fn, params, points) -> float:
    times = []
    for _ in range(REPEATS):
        t0 = time.perf_counter()
        fn(params, points)
        times.append(time.perf_counter() - t0)
    return statistics.median(times) / points.shape[1] * 1e6


def main() -> None:
    problem = so.load_problem()
    task = so.Trajectory.sinusoid(math.radians(30), math.radians(15), 6.0)
    points = np.vstack([np.linspace(1, 5, POINTS), np.linspace(1, 3, POINTS), np.zeros(POINTS)])
    exact = objective_function(problem, "pea", "energy_elec", 1)
    interpreted = per_point_us(exact.map(POINTS), task.parameters(), points)
    print(f"exact PEA energy, 256 samples, batches of {POINTS} points (median of {REPEATS}):")
    print(f"  interpreted (CasADi SX VM)   {interpreted:8.1f} us per point")
    if shutil.which("gcc") or shutil.which("cc"):
        inputs = exact.mx_in()
        t0 = time.perf_counter()
        compiled = ca.Function("objective", inputs, exact.call(inputs),
                               {"jit": True, "compiler": "shell", "jit_options": {"flags": ["-O2"]}})
        compile_s = time.perf_counter() - t0
        fast = per_point_us(compiled.map(POINTS), task.parameters(), points)
        same = float(np.max(np.abs(np.asarray(compiled.map(POINTS)(task.parameters(), points))
                                   - np.asarray(exact.map(POINTS)(task.parameters(), points)))))
        print(f"  compiled (JIT, gcc -O2)      {fast:8.1f} us per point  ({interpreted / fast:.1f}x), "
              f"compile {compile_s:.1f} s, max difference {same:.1e} J")
    else:
        print("  compiled: no C compiler on this machine")

    so.design(task, topologies=("pea",))  # warm
    profile = cProfile.Profile()
    profile.enable()
    runs = 20
    for _ in range(runs):
        so.design(task, topologies=("pea",))
    profile.disable()
    stats = pstats.Stats(profile).stats
    total = sum(v[3] for k, v in stats.items() if k[2] == "design" and k[0].endswith("optimise.py")) / runs
    polish = sum(v[3] for k, v in stats.items() if k[2] == "polish_exact") / runs
    smooth = sum(v[3] for k, v in stats.items() if k[2] == "_solve_smooth") / runs
    print(f"one warm PEA design() (mean of {runs}, under the profiler): {1e3 * total:.1f} ms, of which IPOPT "
          f"stages {1e3 * smooth:.1f} ms and the exact polish {1e3 * polish:.1f} ms")
    ipopt_instead_of_polish()


def ipopt_instead_of_polish() -> None:
    from spring_opt.optimise.case import Case
    from spring_opt.optimise.design import _speed_scale
    from spring_opt.optimise.nlp import design_nlp

    problem = so.load_problem()
    print("IPOPT on the smoothed 256-sample model instead of the exact polish (widths 1e-2, 2e-3, 5e-4 "
          "of the task's scales in turn):")
    for offset, amplitude, freq in ((30, 15, 6), (0, 15, 7), (60, 15, 4), (45, 30, 10)):
        task = so.Trajectory.sinusoid(math.radians(offset), math.radians(amplitude), freq)
        reference = so.design(task, problem=problem, topologies=("pea", "sea"))
        rigid = so.evaluate(so.Design("rigid"), task, problem=problem).metrics
        for topology in ("pea", "sea"):
            case = Case(problem, task, topology)
            lower, upper, theta = case.lower, case.upper, case.theta_range
            nlp = design_nlp(problem, topology, "energy_elec", (), (1,), 256, True)
            x = reference.designs[topology].design.model_variables() * np.array([1.03, 1.02, 1.03])
            t0, iterations = time.perf_counter(), 0
            for width in (1e-2, 2e-3, 5e-4):
                sol = nlp.solve([task.parameters()], [[width * _speed_scale(task), width * rigid["peak_mech_power_W"]]],
                                [1.0], theta, rigid["energy_elec_J"], [], lower, upper, x)
                x, iterations = sol.variables, iterations + sol.iterations
            wall = time.perf_counter() - t0
            exact = case.value(x)
            best = reference.designs[topology].fun
            print(f"  {offset:>2}°±{amplitude}° {freq:>2} rad/s {topology}: {1e3 * wall:6.1f} ms, {iterations:3d} "
                  f"iterations, exact energy {(exact - best) / best:+.1e} against design()")


if __name__ == "__main__":
    main()
