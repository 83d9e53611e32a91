"""The gear ratio as a design variable.

Checked against separate builds of the model: design() on a problem whose gear ratio is fixed at the
found optimum gives the same energy (the n-as-variable model is the same physics), and no fixed gear
ratio around it or on a coarse grid over the range gives a lower one (so n is optimal within the range).
"""

from __future__ import annotations

import math

import numpy as np
import pytest

import spring_opt as so
from spring_opt.optimise.design import Bounds

PROBLEM = so.load_problem()
TASK = so.Trajectory.sinusoid(math.radians(30.0), math.radians(15.0), 6.0)
RANGE = (20.0, 400.0)


@pytest.fixture(scope="module")
def study():
    return so.design(TASK, problem=PROBLEM, topologies=("pea", "sea", "rigid"), bounds=Bounds(gear_ratio=RANGE))


def fixed_ratio(topology, n):
    return so.design(TASK, problem=PROBLEM.replace(gear_ratio=n), topologies=(topology,)).designs[topology]


@pytest.mark.parametrize("topology", ["pea", "sea", "rigid"])
def test_energy_at_the_optimal_ratio_is_a_fixed_ratio_design(study, topology):
    d = study.designs[topology]
    assert d.solver.success and RANGE[0] < d.gear_ratio < RANGE[1]
    again = fixed_ratio(topology, d.gear_ratio)
    # the same physics built with n as a constant: the reported metrics are exact at that n, and the
    # springs optimal for it (design() there is the independent optimiser run); the joint optimum may be
    # lower (it is polished in the springs and n together), and the two agree within the 1e-3 designs
    # promise (the fixed-ratio SEA's polish stops at 1e-3 steps: measured 2.7e-5 above)
    assert d.fun <= again.fun * (1 + 1e-6)
    assert d.fun == pytest.approx(again.fun, rel=1e-3)
    assert d.metrics == pytest.approx(so.evaluate(d.design, TASK, problem=PROBLEM.replace(gear_ratio=d.gear_ratio)).metrics,
                                      rel=1e-12)


@pytest.mark.parametrize("topology", ["pea", "sea", "rigid"])
def test_no_fixed_ratio_does_better(study, topology):
    d = study.designs[topology]
    # ±5 % around the optimum and a coarse log grid over the range, each an independent design()
    ratios = [0.95 * d.gear_ratio, 1.05 * d.gear_ratio, *np.geomspace(*RANGE, 5)]
    for n in ratios:
        assert d.fun <= fixed_ratio(topology, n).fun * (1 + 1e-6), n


def test_the_best_ratio_moves_with_the_spring(study):
    # the SEA decouples the motor inertia (n² J_m) from the link: it affords a higher ratio than the
    # rigid actuator, the PEA's spring takes the load and leaves a lower one (measured 62, 128, 260)
    n = {t: d.gear_ratio for t, d in study.designs.items()}
    assert n["pea"] < n["rigid"] < n["sea"]
    assert all(d.fun <= fixed_ratio(t, PROBLEM.gear_ratio).fun * (1 + 1e-6) for t, d in study.designs.items())


def test_scan_is_reported_and_bounded(study):
    for d in study.designs.values():
        ratios = [n for n, _ in d.gear_scan]
        assert ratios == sorted(ratios) and ratios[0] == RANGE[0] and ratios[-1] == pytest.approx(RANGE[1])
        assert PROBLEM.gear_ratio in ratios
        assert d.fun <= min(v for _, v in d.gear_scan) * (1 + 1e-9)  # never worse than a scan point
        assert d.to_dict()["gear_ratio"] == d.gear_ratio


def test_ratio_on_its_bound_is_flagged():
    d = so.design(TASK, problem=PROBLEM, topologies=("sea",), bounds=Bounds(gear_ratio=(20.0, 60.0))).designs["sea"]
    assert d.gear_ratio == pytest.approx(60.0) and "gear ratio at upper bound 60" in d.on_bound


def test_without_a_range_the_problem_ratio_is_kept():
    d = so.design(TASK, problem=PROBLEM, topologies=("pea",)).designs["pea"]
    assert d.gear_ratio is None and "gear_ratio" not in d.to_dict()


@pytest.mark.parametrize("gear, message", [
    ((0.0, 100.0), "gear ratio bounds must be positive"),
    ((100.0, 10.0), "bounds of gear_ratio must be finite with low <= high"),
    ((10.0, math.inf), "bounds of gear_ratio must be finite"),
])
def test_bad_gear_range(gear, message):
    with pytest.raises(so.SpringOptError, match=message):
        Bounds(gear_ratio=gear)


def test_map_refuses_a_gear_range(tmp_path):
    from spring_opt.maps.topology_map import topology_map

    with pytest.raises(so.SpringOptError, match="maps keep the problem's gear ratio"):
        topology_map([math.radians(30.0)], [6.0], bounds=Bounds(gear_ratio=RANGE), out_dir=tmp_path, progress=False)
