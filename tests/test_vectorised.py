"""The interpreted exact objective run by NumPy (model/vectorised.py: the kernel's per-sample
instructions on all samples of all designs at once) against the kernel-form CasADi Function it
replaces, and the unrolled form behind that."""

import math

import casadi as ca
import numpy as np
import pytest
from test_kernels import LIMIT_KINDS, PROBLEM, TASKS, assert_close, designs

import spring_opt as so
from spring_opt.model import compiled, period, vectorised
from spring_opt.model.invariant import split_invariant
from spring_opt.model.period import FULL_LAYOUT, bind_problem, exact_samples, instant_kernel, problem_vector, symbolic_period
from spring_opt.model.topology import TOPOLOGY_SPECS
from spring_opt.optimise import case
from spring_opt.optimise.nlp import limit_metric
from spring_opt.optimise.objectives import OBJECTIVES

#: The same IEEE operations in the same order as CasADi's interpreter: equal to the last bit where
#: only + − × ÷ and comparisons run; NumPy's sin, cos and tanh may differ from the C library's by an
#: ulp, which the kernel's arithmetic carries to a few 1e-16 relative.
ULP_RTOL = 1e-13


@pytest.mark.parametrize("smooth", [False, True], ids=["exact", "smooth"])
@pytest.mark.parametrize("harmonics", [1, 3])
def test_numpy_form_runs_the_kernel_instructions(harmonics, smooth):
    """The per-sample kernel of the full layout (every row) on 64 phases × 5 designs' invariants, in
    one NumPy call, against CasADi's own evaluation at each (phase, design)."""
    prelude, per_sample = split_invariant(instant_kernel(harmonics, smooth, FULL_LAYOUT))
    run = vectorised.numpy_function(per_sample)
    rng = np.random.default_rng(harmonics)
    shared = [np.concatenate([[6.0, 0.4], rng.normal(0, 0.3, 2 * harmonics), x, problem_vector(PROBLEM),
                              [0.05, 0.5] if smooth else []]) for x in designs(FULL_LAYOUT, 5).T]
    invariants = np.hstack([np.asarray(prelude(s)) for s in shared])            # I × 5
    angles = rng.uniform(0, 2 * math.pi, 64)
    (rows,) = run([[np.cos(angles)[None, :], np.sin(angles)[None, :]], [v[:, None] for v in invariants]])
    ours = np.stack([np.broadcast_to(r, (5, 64)) for r in rows])               # rows × designs × phases
    for j in range(5):
        reference = np.hstack([np.asarray(per_sample([math.cos(a), math.sin(a)], invariants[:, j])) for a in angles])
        np.testing.assert_allclose(ours[:, j, :], reference, rtol=ULP_RTOL, atol=1e-300)


@pytest.mark.parametrize("limits", [LIMIT_KINDS, ()], ids=["limits", "no limits"])
@pytest.mark.parametrize("reading", ["quasi_static", "paper"])
@pytest.mark.parametrize("topology", ["pea", "sea", "spea"])
@pytest.mark.parametrize("objective", ["energy_elec", "current_rms", "peak_mech_power"])
def test_batched_objective_equals_the_kernel_function(topology, reading, objective, limits):
    """What ``objective_function`` runs where no library is compiled: the same rows as the kernel-form
    Function mapped over the batch (RTOL of test_kernels: the same operations, NumPy's transcendental
    functions aside), and as the unrolled form's; for one design and for a batch, gear ratio included."""
    problem = PROBLEM.replace(sea_reversal=reading)
    for gear, trajectory in ((False, TASKS["reversing"]), (True, TASKS["3 harmonics"])):
        layout = TOPOLOGY_SPECS[topology].layout(gear)
        n = exact_samples(trajectory.harmonics)
        batched = case._objective_batched(reading, topology, objective, trajectory.harmonics, limits, gear, n)
        assert isinstance(batched, vectorised.BatchedPeriod)
        points = designs(layout, 7)
        kernel = bind_problem(case.objective_expressions(problem, topology, objective, trajectory.harmonics, limits,
                                                         gear), problem)
        sym = symbolic_period(problem, trajectory.harmonics, n, False, layout)
        rows = [sym.metrics[OBJECTIVES[objective].metric]] + [limit_metric(k, sym, layout) for k in limits]
        unrolled = ca.Function("reference", [sym.trajectory, sym.variables], [ca.vertcat(*rows)]).map(7)
        ours = batched(trajectory.parameters(), points, problem_vector(problem))
        assert ours.shape == (1 + len(limits), 7)
        assert_close(ours, kernel.map(7)(trajectory.parameters(), points))
        assert_close(ours, unrolled(trajectory.parameters(), points))
        one = batched(trajectory.parameters(), points[:, 2], problem_vector(problem))
        np.testing.assert_array_equal(one[:, 0], ours[:, 2])  # a design's value does not depend on its batch


def test_a_large_batch_runs_in_chunks_of_the_same_values(monkeypatch):
    """More designs than MAX_ELEMENTS / N are evaluated in chunks of designs (memory stays bounded):
    the same values to the last bit as one batch, for a batch that does not divide evenly."""
    batched = case._objective_batched("quasi_static", "spea", "energy_elec", 1, (), False, 256)
    points = designs(TOPOLOGY_SPECS["spea"].layout(), 7)
    task = TASKS["reversing"].parameters()
    whole = batched(task, points, problem_vector(PROBLEM))
    monkeypatch.setattr(vectorised, "MAX_ELEMENTS", 3 * 256)  # chunks of 3, 3 and 1 designs
    np.testing.assert_array_equal(batched(task, points, problem_vector(PROBLEM)), whole)


@pytest.mark.parametrize("topology", ["pea", "sea", "spea"])
def test_invariants_shared_by_the_designs_are_those_the_design_leaves_alone(topology):
    """The invariants ``BatchedPeriod`` sends to the per-sample arithmetic once per batch are the
    same, to the bit, at two random designs; every other one changes with the design; and on a
    three-harmonic task most of them are shared (the trajectory's and the problem's values)."""
    batched = case._objective_batched("quasi_static", topology, "energy_elec", 3, (), False, 256)
    layout = TOPOLOGY_SPECS[topology].layout()
    task = TASKS["3 harmonics"].parameters()
    first, second = (np.asarray(batched.prelude(np.concatenate([task, x, problem_vector(PROBLEM)]))).ravel()
                     for x in designs(layout, 2).T)
    common = np.array(batched.common_invariants)
    np.testing.assert_array_equal(first[common], second[common])
    assert (~common).any() and np.all(first[~common] != second[~common])
    assert common.sum() > 2 * (~common).sum()


def test_objective_function_is_batched_without_a_library(compile_cache):
    """With an empty compile cache the exact objective is the NumPy form; once its library is there,
    the compiled Function, with the same values to round-off."""
    task = TASKS["sinusoid"]
    points = designs(TOPOLOGY_SPECS["spea"].layout(), 4)
    case.objective_function.cache_clear()
    interpreted = case.objective_function(PROBLEM, "spea", "energy_elec", 1, (), 4)
    assert not isinstance(interpreted, ca.Function)
    ours = case.exact_objective_batch(PROBLEM, task, "spea", "energy_elec", points)
    identities = case.objective_split_identities(PROBLEM, "spea", "energy_elec", 1, ())
    compiled.ensure_compiled(list(zip(case.objective_split(PROBLEM, "spea", "energy_elec", 1), identities, strict=True)))
    case.objective_function.cache_clear()
    assert isinstance(case.objective_function(PROBLEM, "spea", "energy_elec", 1, (), 4), ca.Function)
    assert_close(case.exact_objective_batch(PROBLEM, task, "spea", "energy_elec", points)[None, :], ours[None, :])
    case.objective_function.cache_clear()


def test_an_operation_without_a_numpy_form_is_refused():
    """An SX operation the table lacks is an ``Unsupported`` at conversion (the caller keeps the CasADi
    Function), never a wrong value; an MX Function is refused the same way."""
    x = ca.SX.sym("x")
    with pytest.raises(vectorised.Unsupported, match="no NumPy form"):
        vectorised.numpy_function(ca.Function("f", [x], [ca.erf(x)]))
    with pytest.raises(vectorised.Unsupported, match="not an SX Function"):
        y = ca.MX.sym("y")
        vectorised.numpy_function(ca.Function("g", [y], [2 * y]))
    both = vectorised.numpy_function(ca.Function("h", [x], [ca.vertcat(ca.fmax(x, 0.5), ca.if_else(x < 0, -x, 2 * x))]))
    (out,) = both([[np.array([-1.0, 0.25, 3.0])]])
    np.testing.assert_array_equal(np.stack(out), [[0.5, 0.5, 3.0], [1.0, 0.5, 6.0]])


@pytest.mark.parametrize("reading", ["quasi_static", "paper"])
@pytest.mark.parametrize("task", ["reversing", "3 harmonics"])
def test_evaluate_without_a_library_is_the_batched_metrics(task, reading, compile_cache):
    """``evaluate`` with an empty compile cache runs the NumPy form of the full metrics: every metric of
    every topology as the kernel-form Function gives it (RTOL of test_kernels)."""
    problem = PROBLEM.replace(sea_reversal=reading)
    trajectory = TASKS[task]
    n = exact_samples(trajectory.harmonics)
    period._metrics_function.cache_clear()
    assert not isinstance(period._metrics_function(problem, trajectory.harmonics, n), ca.Function)
    kernel = bind_problem(period.period_expressions(problem, trajectory.harmonics, n, False)[0], problem)
    for topology, x in (("pea", [4.0, 1.5, 0.0]), ("sea", [0.0, 0.0, 0.2]), ("spea", [3.0, -0.5, 0.05]),
                        ("rigid", [0.0, 0.0, 0.0])):
        design = so.Design.from_model_variables(topology, dict(zip(("k_p", "m_p", "c_s"), x, strict=True)))
        ours = so.evaluate(design, trajectory, problem=problem).metrics
        reference = period.metrics_dict(design, np.asarray(kernel(trajectory.parameters(), design.model_variables())))
        assert ours.keys() == reference.keys()
        values = [(ours[k], reference[k]) for k in ours if reference[k] is not None]
        assert_close([[a for a, _ in values]], [[b for _, b in values]])
    period._metrics_function.cache_clear()
