"""Task sets: one spring per topology for several tasks with duty fractions.

Checked against independent facts: a one-task set is design(); the shared design is no worse than a
brute-force search of the weighted exact objective; and for global optima of w·f_1 + (1 − w)·f_2 each
task's value can only fall as its weight grows (add the two optimality inequalities of two weights),
so a design that breaks that order is not the global optimum.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

import spring_opt as so
from spring_opt.model.metrics import METRIC_NAMES
from spring_opt.model.period import DEFAULT_SAMPLES, period_functions
from spring_opt.optimise.objectives import Limits
from spring_opt.optimise.taskset_design import design_task_set
from spring_opt.tasks.taskset import TaskSet

PROBLEM = so.load_problem()


def sinusoid(offset_deg, amplitude_deg, freq_rad_s):
    return so.Trajectory.sinusoid(math.radians(offset_deg), math.radians(amplitude_deg), freq_rad_s)


WALK, RUN = sinusoid(30, 15, 6), sinusoid(10, 15, 9)


def pair(weight_walk):
    return TaskSet((WALK, RUN), (weight_walk, 1 - weight_walk), ("walk", "run"))


def weighted_exact(task_set, variables, metric="energy_elec_J"):
    """Σ w_i metric_i for a 3×M array of model variables (the model Function, not the optimiser)."""
    total = np.zeros(variables.shape[1])
    for task, weight in task_set.members:
        fn, _ = period_functions(PROBLEM, task.harmonics, DEFAULT_SAMPLES, False)
        m = variables.shape[1]
        out = np.asarray(fn.map(m)(np.tile(task.parameters()[:, None], (1, m)), variables))
        total += weight * out[METRIC_NAMES.index(metric)]
    return total


@pytest.fixture(scope="module")
def studies():
    return {w: design_task_set(pair(w), problem=PROBLEM, topologies=("pea", "sea", "spea", "rigid")) for w in (0.9, 0.5, 0.1)}


def test_one_task_set_is_design():
    study = design_task_set(TaskSet((WALK,), (1.0,), ("walk",)), problem=PROBLEM)
    alone = so.design(WALK, problem=PROBLEM)
    assert study.best == alone.best
    for t, d in study.designs.items():
        # the set's optimiser is design()'s with the task's own optimum as one more start: equal within
        # the accuracy both promise, 1e-3 (the polish stops at 1e-3 steps; measured 3.5e-6 apart)
        assert d.fun == pytest.approx(alone.designs[t].fun, rel=1e-3)
        assert d.shares[0].penalty == pytest.approx(0.0, abs=1e-3)


def test_weighted_value_is_the_sum_of_the_tasks(studies):
    for study in studies.values():
        for d in study.designs.values():
            assert d.fun == pytest.approx(sum(s.weight * s.value for s in d.shares), rel=1e-12)
            for s, (task, _) in zip(d.shares, study.task_set.members, strict=True):
                assert s.value == so.evaluate(d.design, task, problem=PROBLEM).metrics["energy_elec_J"]
                assert s.value >= s.own_value * (1 - 1e-6)  # no task beats its own optimum


@pytest.mark.parametrize("topology", ["pea", "sea", "spea"])
def test_weights_move_each_task_toward_its_own_optimum(studies, topology):
    # global optima: a task's value does not rise when its weight rises (module doc), and the shared
    # optimum lies between the extremes of the weighted sum; 1e-6 allows the polish's tolerance
    walk = [studies[w].designs[topology].shares[0].value for w in (0.1, 0.5, 0.9)]
    run = [studies[w].designs[topology].shares[1].value for w in (0.1, 0.5, 0.9)]
    assert walk[0] >= walk[1] * (1 - 1e-6) >= walk[2] * (1 - 1e-6)
    assert run[0] <= run[1] * (1 + 1e-6) <= run[2] * (1 + 1e-6)


def test_sea_stiffness_moves_between_the_tasks_optima(studies):
    own_walk = studies[0.5].own[0].designs["sea"].design.k_s
    own_run = studies[0.5].own[1].designs["sea"].design.k_s
    k_s = [studies[w].designs["sea"].design.k_s for w in (0.9, 0.5, 0.1)]   # weight moving to the run
    assert own_walk < own_run
    assert own_walk <= k_s[0] <= k_s[1] <= k_s[2] <= own_run * (1 + 1e-6)


def brute_force_pea(task_set, points=(81, 241)):
    """Best weighted energy of a k_p × θ_nl grid, then a 41 × 41 grid over ±1 cell of its best point."""
    k_axis = np.linspace(0.0, 20.0, points[0])
    t_axis = np.radians(np.linspace(-90.0, 180.0, points[1]))
    best, best_point = math.inf, None
    for _ in range(3):  # the coarse grid, then two zooms
        k_p, theta = (m.ravel() for m in np.meshgrid(k_axis, t_axis, indexing="ij"))
        values = weighted_exact(task_set, np.vstack([k_p, k_p * theta, 0 * k_p]))
        i = int(np.argmin(values))
        if values[i] < best:
            best, best_point = float(values[i]), (k_p[i], theta[i])
        dk, dt = k_axis[1] - k_axis[0], t_axis[1] - t_axis[0]
        k_axis = np.linspace(max(best_point[0] - dk, 0.0), best_point[0] + dk, 41)
        t_axis = np.linspace(best_point[1] - dt, best_point[1] + dt, 41)
    return best


def brute_force_sea(task_set, points=4001):
    k_s = np.geomspace(0.1, 1000.0, points)
    return weighted_exact(task_set, np.vstack([0 * k_s, 0 * k_s, 1 / k_s])).min()


# 4001 log-spaced k_s are 0.23 % apart and the PEA grid is zoomed twice; the optimiser polishes on the
# same exact model, so it must be at least as good up to the polish's tolerance
BRUTE_RTOL = 1e-4


def test_no_worse_than_a_brute_force_of_the_weighted_energy(studies):
    study = studies[0.5]
    assert study.designs["sea"].fun <= brute_force_sea(study.task_set) * (1 + BRUTE_RTOL)
    assert study.designs["pea"].fun <= brute_force_pea(study.task_set) * (1 + BRUTE_RTOL)


@pytest.mark.slow
@pytest.mark.parametrize("weight", [0.9, 0.1])
def test_no_worse_than_a_brute_force_of_the_weighted_energy_other_weights(studies, weight):
    study = studies[weight]
    assert study.designs["sea"].fun <= brute_force_sea(study.task_set, 16001) * (1 + BRUTE_RTOL)
    assert study.designs["pea"].fun <= brute_force_pea(study.task_set, (161, 481)) * (1 + BRUTE_RTOL)


def test_spea_never_worse_than_pea_or_sea(studies):
    for study in studies.values():
        d = study.designs
        assert d["spea"].fun <= min(d["pea"].fun, d["sea"].fun) * (1 + 1e-6)


def test_limit_on_one_task_names_that_task():
    # 150 rad/s at the motor: the rigid actuator follows the link, 177 rad/s peak on the walk
    # (6 rad/s × 15° × n) and 265 rad/s on the run: both break it, each named
    study = design_task_set(pair(0.5), problem=PROBLEM, topologies=("rigid",), limits=Limits(motor_speed_rad_s=150.0))
    d = study.designs["rigid"]
    assert not d.feasible and study.best is None
    assert [v.split(":")[0] for v in d.violations] == ["walk", "run"]
    study = design_task_set(pair(0.5), problem=PROBLEM, topologies=("rigid",), limits=Limits(motor_speed_rad_s=200.0))
    assert [v.split(":")[0] for v in study.designs["rigid"].violations] == ["run"]


@pytest.mark.parametrize("make, message", [
    (lambda: TaskSet((), (), ()), "at least one task"),
    (lambda: TaskSet((WALK,), (0.0,), ("a",)), "task 'a': the weight must be a positive number"),
    (lambda: TaskSet((WALK,), (math.nan,), ("a",)), "weight must be a positive number"),
    (lambda: TaskSet((WALK, RUN), (1.0, 1.0), ("a", "a")), "task names must differ"),
    (lambda: TaskSet((WALK,), (1.0, 2.0), ("a",)), "one weight and one name per task"),
    (lambda: design_task_set(WALK), "design_task_set needs a TaskSet"),
])
def test_bad_task_set(make, message):
    with pytest.raises(so.SpringOptError, match=message):
        make()


def test_weights_are_normalised():
    ts = TaskSet((WALK, RUN), (3.0, 1.0), ("walk", "run"))
    assert ts.weights == (0.75, 0.25)
    assert ts.heaviest is WALK


@pytest.mark.parametrize("objective, kinds, topology", [
    ("energy_elec", (), "pea"), ("energy_elec", (), "sea"), ("energy_elec", (), "spea"),
    ("peak_elec_power", (), "sea"), ("energy_elec", ("voltage_V",), "spea")])
def test_assembled_task_set_nlp_is_the_unrolled_one(objective, kinds, topology):
    """The task set's smooth NLP assembled from its tasks' own solvers (their objectives, constraint
    rows and SX derivatives summed: nlp._task_set_solver) has the optimum of the same NLP written as
    one unrolled graph and differentiated by nlpsol (nlp.unrolled_solver): the same x to 1e-10 of its
    scale (measured ≤ 7e-15: the same sums in another order) and the same iterations. Three tasks of
    1, 3 and 1 harmonics; an epigraph per task for the peak objective; a voltage limit on every task."""
    from spring_opt.model.topology import TOPOLOGY_SPECS
    from spring_opt.optimise import nlp

    tasks = [WALK, so.Trajectory(4.0, -0.2, (0.2, 0.05, -0.03), (0.3, -0.1, 0.04)), sinusoid(5, 5, 2)]
    harmonics = tuple(t.harmonics for t in tasks)
    samples = tuple(nlp.smooth_samples(k) for k in harmonics)
    layout, peak = TOPOLOGY_SPECS[topology].layout(), nlp.OBJECTIVES[objective].peak
    lower, upper = layout.vector(k_p=0.0, m_p=-10.0, c_s=1e-3), layout.vector(k_p=100.0, m_p=100.0, c_s=10.0)
    start = layout.vector(k_p=4.0, m_p=1.0, c_s=0.05)
    extra = len(tasks) if peak else 0
    args = dict(x0=np.concatenate([start / layout.scales, np.ones(extra)]),
                lbx=np.concatenate([lower / layout.scales, np.zeros(extra)]),
                ubx=np.concatenate([upper / layout.scales, np.full(extra, np.inf)]),
                p=nlp.design_nlp(PROBLEM, topology, objective, kinds, harmonics, samples).parameters(
                    [t.parameters() for t in tasks], [[0.15, 0.5]] * 3, [0.6, 0.3, 0.1], [-math.pi, math.pi], 2.0,
                    [20.0] * len(kinds)))
    found = []
    for build in (nlp._task_set_solver, nlp.unrolled_solver):
        solver, n_g = build(PROBLEM.sea_reversal, topology, objective, kinds, harmonics, samples, True, False)
        out = solver(**args, lbg=np.zeros(n_g), ubg=np.full(n_g, np.inf))
        assert solver.stats()["success"], solver.stats()["return_status"]
        found.append((np.asarray(out["x"]).ravel(), solver.stats()["iter_count"]))
    (ours, our_iterations), (reference, iterations) = found
    np.testing.assert_allclose(ours, reference, rtol=0, atol=1e-10 * max(1.0, np.abs(reference).max()))
    assert our_iterations == iterations
