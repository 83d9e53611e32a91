"""The kernel form of the model (model/period.py: one per-sample kernel mapped over the period, the
problem's values an input) against the unrolled form (N copies of the same arithmetic in one SX
graph, the problem's values constants), and the compile cache's one library for every problem."""

import dataclasses
import math

import casadi as ca
import numpy as np
import pytest

import spring_opt as so
from spring_opt.model import compiled
from spring_opt.model.invariant import split_invariant
from spring_opt.model.metrics import METRIC_NAMES, SERIES_NAMES
from spring_opt.model.period import (
    FULL_LAYOUT,
    PROBLEM_FIELDS,
    UNROLLED_AFTER_CALLS,
    bind_problem,
    common_values,
    derivatives_function,
    design_period,
    exact_samples,
    instant_kernel,
    metric_derivatives,
    period_expressions,
    period_functions,
    period_identity,
    problem_vector,
    rows_read,
    symbolic_period,
    unrolled_derivatives,
    unrolled_derivatives_first,
    unrolled_expressions,
)
from spring_opt.model.problem import Problem
from spring_opt.model.topology import TOPOLOGY_SPECS
from spring_opt.optimise.case import (
    objective_expressions,
    objective_function,
    objective_identity,
    objective_split,
    objective_split_identities,
)
from spring_opt.optimise.nlp import limit_metric
from spring_opt.optimise.objectives import OBJECTIVES

PROBLEM = so.load_problem()
#: Both forms do the same operations, but in another order in places (the kernel builds the problem's
#: derived values per sample, the harmonics by angle addition): round-off, measured up to 7e-15.
RTOL = 1e-12

TASKS = {
    "sinusoid": so.Trajectory.sinusoid(math.radians(30.0), math.radians(15.0), 6.0),
    "reversing": so.Trajectory.sinusoid(0.0, math.radians(40.0), 8.0),    # the link stands at θ = ±40°
    "2 harmonics": so.Trajectory(5.0, 0.3, (0.1, -0.05), (0.4, 0.08)),
    "3 harmonics": so.Trajectory(4.0, -0.2, (0.2, 0.05, -0.03), (0.3, -0.1, 0.04)),
}


def designs(layout, count=6, seed=1):
    """Design vectors (columns) of ``layout``: springs from soft to stiff, with preloads."""
    rng = np.random.default_rng(seed)
    k_p = rng.uniform(0.0, 20.0, count)
    columns = {"k_p": k_p, "m_p": k_p * rng.uniform(-1.0, 1.5, count), "c_s": 10.0 ** rng.uniform(-3, 0, count),
               "gear_ratio": np.linspace(40.0, 160.0, count)}
    out = np.zeros((layout.size, count))
    for name in layout.present:
        out[layout.index(name)] = columns[name]
    return out


def assert_close(ours, reference, per_row=False):
    """|ours − reference| ≤ RTOL of each value's magnitude (``per_row``: of its row's largest, for
    series, whose samples pass through zero), plus 1e-15 of the largest value (a quantity that is
    exactly zero, e.g. a PEA's reversal energy, must stay zero to round-off)."""
    ours, reference = np.asarray(ours, float), np.asarray(reference, float)
    scale = np.max(np.abs(reference), axis=1, keepdims=True) if per_row else np.abs(reference)
    tolerance = RTOL * scale + 1e-15 * np.max(np.abs(reference)) + 1e-300
    np.testing.assert_array_less(np.abs(ours - reference), np.broadcast_to(tolerance, ours.shape))


@pytest.mark.parametrize("smooth", [False, True], ids=["exact", "smooth"])
@pytest.mark.parametrize("reading", ["quasi_static", "paper"])
@pytest.mark.parametrize("task", list(TASKS), ids=str)
def test_kernel_metrics_and_series_equal_unrolled(task, reading, smooth):
    problem = PROBLEM.replace(sea_reversal=reading)
    trajectory = TASKS[task]
    n = exact_samples(trajectory.harmonics)
    widths = [[0.05, 0.5]] if smooth else []
    kernel = [bind_problem(fn, problem) for fn in period_expressions(problem, trajectory.harmonics, n, smooth)]
    unrolled = unrolled_expressions(problem, trajectory.harmonics, n, smooth)
    for spec in TOPOLOGY_SPECS.values():   # each topology's springs, the others at zero
        points = designs(spec.layout())
        for ours, reference in zip(kernel, unrolled, strict=True):
            for x in points.T:
                assert_close(ours(trajectory.parameters(), x, *widths), reference(trajectory.parameters(), x, *widths),
                             per_row=ours.name() == "series")


@pytest.mark.parametrize("smooth", [False, True], ids=["exact", "smooth"])
@pytest.mark.parametrize("reading", ["quasi_static", "paper"])
@pytest.mark.parametrize("topology", ["pea", "sea", "spea"])
def test_design_period_equals_unrolled(topology, reading, smooth):
    """The NLPs' period (design_period: only the arithmetic that reads the design unrolled, the rest of
    every sample an input that common_values computes) against the unrolled form: every metric and
    series row (RTOL), and the gradient and Hessian of the energy in the design variables, which nlpsol
    takes of it (RTOL of the Hessian's largest entry: sums of N terms of both signs), on a reversing
    task and a 3-harmonic one, the gear ratio a variable on the second."""
    problem = PROBLEM.replace(sea_reversal=reading)
    widths = [0.05, 0.5] if smooth else []
    for gear, trajectory in ((False, TASKS["reversing"]), (True, TASKS["3 harmonics"])):
        layout, k, n = TOPOLOGY_SPECS[topology].layout(gear), trajectory.harmonics, 64
        ours_sym, common_sym = design_period(reading, k, n, smooth, layout)
        built = []
        for sym in (ours_sym, symbolic_period(problem, k, n, smooth, layout)):
            energy = sym.metrics["energy_elec_J"]
            hessian, gradient = ca.hessian(energy, sym.variables)
            outputs = [ca.vertcat(*[sym.metrics[m] for m in METRIC_NAMES]), ca.vertcat(*[sym.series[r] for r in SERIES_NAMES]),
                       gradient, hessian]
            built.append((sym, outputs))
        (_, ours), (reference_sym, reference) = built
        common = common_values(k, n, smooth, layout)(trajectory.parameters(), widths, problem_vector(problem))
        ours_fn = ca.Function("ours", [ours_sym.variables, ours_sym.trajectory, ours_sym.widths,
                                       ca.vec(common_sym), ours_sym.problem], ours)
        reference_fn = ca.Function("reference", [reference_sym.variables, reference_sym.trajectory, reference_sym.widths],
                                   reference)
        for x in designs(layout, 4).T:
            got = ours_fn(x, trajectory.parameters(), widths, ca.vec(common), problem_vector(problem))
            want = reference_fn(x, trajectory.parameters(), widths)
            finite = np.isfinite(np.asarray(want[0]).ravel())
            assert np.array_equal(finite, np.isfinite(np.asarray(got[0]).ravel()))
            assert_close(np.asarray(got[0])[finite], np.asarray(want[0])[finite])
            assert_close(got[1], want[1], per_row=True)
            assert_close(got[2].T, want[2].T, per_row=True)
            hess_scale = np.abs(np.asarray(want[3])).max()
            np.testing.assert_allclose(np.asarray(got[3]), np.asarray(want[3]), rtol=0, atol=RTOL * hess_scale)


LIMIT_KINDS = ("voltage_V", "current_rms_A", "spring_torque_Nm", "spring_deflection_rad")


@pytest.mark.parametrize("limits", [LIMIT_KINDS, ()], ids=["limits", "no limits"])
@pytest.mark.parametrize("reading", ["quasi_static", "paper"])
@pytest.mark.parametrize("topology", ["pea", "sea", "spea", "rigid"])
@pytest.mark.parametrize("objective", ["energy_elec", "energy_mech", "peak_elec_power"])
def test_kernel_objective_equals_unrolled(topology, reading, objective, limits):
    """The objective and limit rows of each topology's layout (absent variables folded away, and the
    gear ratio as a variable) against the same rows built on the unrolled period; without limits the
    kernel computes fewer series rows (``rows_read``), and every value must still be finite and equal."""
    problem = PROBLEM.replace(sea_reversal=reading)
    for gear, trajectory in ((False, TASKS["reversing"]), (True, TASKS["3 harmonics"])):
        layout = TOPOLOGY_SPECS[topology].layout(gear)
        sym = symbolic_period(problem, trajectory.harmonics, exact_samples(trajectory.harmonics), False, layout)
        rows = [sym.metrics[OBJECTIVES[objective].metric]] + [limit_metric(k, sym, layout) for k in limits]
        reference = ca.Function("reference", [sym.trajectory, sym.variables], [ca.vertcat(*rows)])
        points = designs(layout)
        ours = bind_problem(objective_expressions(problem, topology, objective, trajectory.harmonics, limits, gear),
                            problem).map(points.shape[1])
        assert_close(ours(trajectory.parameters(), points), reference.map(points.shape[1])(trajectory.parameters(), points))


@pytest.mark.parametrize("limits", [LIMIT_KINDS, ()], ids=["limits", "no limits"])
@pytest.mark.parametrize("reading", ["quasi_static", "paper"])
@pytest.mark.parametrize("topology", ["pea", "sea", "spea", "rigid"])
@pytest.mark.parametrize("objective", ["energy_elec", "peak_elec_power"])
def test_split_objective_equals_kernel_and_unrolled(topology, reading, objective, limits):
    """The objective split for a batch (objective_split: the common values once, then the design's own
    arithmetic per design) against the whole kernel and the unrolled form: the same operations, so the
    same values as the kernel to the last bit, and as the unrolled form to RTOL."""
    problem = PROBLEM.replace(sea_reversal=reading)
    for gear, trajectory in ((False, TASKS["reversing"]), (True, TASKS["3 harmonics"])):
        layout, k = TOPOLOGY_SPECS[topology].layout(gear), trajectory.harmonics
        points, values = designs(layout), problem_vector(problem)
        common, design = objective_split(problem, topology, objective, k, limits, gear)
        shared = common(trajectory.parameters(), values)
        ours = np.asarray(design.map(points.shape[1], [True, False, True, True], [False])(
            trajectory.parameters(), points, shared, values))
        kernel = objective_expressions(problem, topology, objective, k, limits, gear).map(points.shape[1])
        np.testing.assert_array_equal(ours, np.asarray(kernel(trajectory.parameters(), points, values)))
        sym = symbolic_period(problem, k, exact_samples(k), False, layout)
        rows = [sym.metrics[OBJECTIVES[objective].metric]] + [limit_metric(kind, sym, layout) for kind in limits]
        reference = ca.Function("reference", [sym.trajectory, sym.variables], [ca.vertcat(*rows)])
        assert_close(ours, reference.map(points.shape[1])(trajectory.parameters(), points))


@pytest.mark.parametrize("topology", ["pea", "sea", "spea"])
def test_split_objective_computes_the_common_values_once(topology):
    """The design's part reads no trajectory derivative, rigid torque or sign: it has fewer operations a
    sample than the whole kernel's per-sample part (PEA 59 against 106 at one harmonic)."""
    from spring_opt.model.period import design_split, split_kernel

    layout = TOPOLOGY_SPECS[topology].layout(False)
    rows = rows_read(lambda sym: [sym.metrics["energy_elec_J"]], 1, False, layout, "quasi_static")
    common, per_design = design_split(1, False, layout, rows)
    _, per_sample = split_kernel(1, False, layout, rows)
    assert per_design.n_instructions() < 0.7 * per_sample.n_instructions()
    assert common.n_instructions() > 0 and per_design.nnz_in(1) > 10


def test_problem_fields_are_every_value_the_model_reads():
    """Every numeric field of a Problem is an input of the kernel form except the supply voltage, which
    only limits read: changing it leaves the unrolled model's metrics as they are, bit for bit."""
    numeric = {f.name for f in dataclasses.fields(Problem) if f.type in ("float", float)}
    assert set(PROBLEM_FIELDS) == numeric - {"U_supply_V"} and len(set(PROBLEM_FIELDS)) == len(PROBLEM_FIELDS)
    assert problem_vector(PROBLEM)[PROBLEM_FIELDS.index("R_ohm")] == PROBLEM.R_ohm   # by name
    task, x = TASKS["sinusoid"], [1.0, 0.5, 0.05]
    a = unrolled_expressions(PROBLEM, 1, 256, False)[0](task.parameters(), x)
    b = unrolled_expressions(PROBLEM.replace(U_supply_V=2 * PROBLEM.U_supply_V), 1, 256, False)[0](task.parameters(), x)
    np.testing.assert_array_equal(np.asarray(a), np.asarray(b))


#: Another problem: other load, friction-free shafts (terms that vanish as constants in the unrolled
#: form and are multiplied by zero in the kernel form), another motor and gearbox.
OTHER = PROBLEM.replace(mass_kg=1.7 * PROBLEM.mass_kg, T_c_l1_Nm=0.0, T_c_l2_Nm=0.0, nu_l2_Nms_rad=0.0,
                        R_ohm=0.6 * PROBLEM.R_ohm, gear_ratio=0.7 * PROBLEM.gear_ratio, eta_tr=0.75, L_H=0.0)


def test_one_library_serves_every_problem(tmp_path, monkeypatch):
    """The objective compiled for the default problem gives another problem's exact values without a
    second compile: the cache holds one library, found under the other problem's identity."""
    monkeypatch.setenv("SPRING_OPT_CACHE", str(tmp_path))
    if not compiled.enabled():
        pytest.skip("no C compiler")
    args = ("sea", "energy_elec", 1, ("voltage_V",))
    assert objective_identity(PROBLEM, *args) == objective_identity(OTHER, *args)
    assert period_identity(PROBLEM, 1, 256, "metrics") == period_identity(OTHER, 1, 256, "metrics")
    assert objective_identity(PROBLEM, *args) != objective_identity(PROBLEM.replace(sea_reversal="paper"), *args)
    objective_function.cache_clear()
    try:
        def pair(problem):  # what the objective compiles: its common and design parts
            return list(zip(objective_split(problem, *args), objective_split_identities(problem, *args), strict=True))

        assert compiled.ensure_compiled(pair(PROBLEM)) == 2
        assert compiled.ensure_compiled(pair(OTHER)) == 0
        assert len(list(tmp_path.glob("*.so"))) == 2
        assert all(compiled.lookup(fn, identity).is_a("External") for fn, identity in pair(OTHER))
        ours = objective_function(OTHER, *args, 8)
        assert ours.is_a("MXFunction") and compiled.runs_compiled(ours)   # the pair bound, not the unrolled SX
        layout = TOPOLOGY_SPECS["sea"].layout()
        points = designs(layout, 8)
        for problem in (PROBLEM, OTHER):
            sym = symbolic_period(problem, 1, 256, False, layout)
            reference = ca.Function("r", [sym.trajectory, sym.variables],
                                    [ca.vertcat(sym.metrics["energy_elec_J"], limit_metric("voltage_V", sym, layout))])
            task = TASKS["reversing"].parameters()
            ours = objective_function(problem, *args, points.shape[1])(task, points)
            assert_close(ours, reference.map(points.shape[1])(task, points))
        # the exact metrics and series (evaluate, time_series) likewise: compiled once, any problem
        pairs = [(fn, period_identity(PROBLEM, 1, 256, which))
                 for fn, which in zip(period_expressions(PROBLEM, 1, 256, False), ("metrics", "series"), strict=True)]
        period_functions.cache_clear()
        assert compiled.ensure_compiled(pairs) == 2 and len(list(tmp_path.glob("*.so"))) == 4
        x = [4.0, 1.0, 0.02]
        for problem in (PROBLEM, OTHER):
            # 2 harmonics are not compiled: the kernel form interpreted
            assert not any(compiled.runs_compiled(fn) for fn in period_functions(problem, 2, 256, False))
            for ours, reference in zip(period_functions(problem, 1, 256, False), unrolled_expressions(problem, 1, 256, False),
                                       strict=True):
                assert compiled.runs_compiled(ours)   # the compiled kernel, the problem bound in
                assert_close(ours(TASKS["reversing"].parameters(), x), reference(TASKS["reversing"].parameters(), x),
                             per_row=ours.name() == "series")
    finally:
        objective_function.cache_clear()
        period_functions.cache_clear()


@pytest.mark.parametrize("reading", ["quasi_static", "paper"])
@pytest.mark.parametrize("task", ["sinusoid", "reversing", "2 harmonics"], ids=str)
@pytest.mark.parametrize("topology", ["pea", "sea", "spea"])
def test_kernel_derivatives_equal_unrolled(topology, task, reading):
    """The polish's and the starts' exact value, gradient and Hessian: the kernel form's MX Hessian
    equals the unrolled form's SX one (the same operations differentiated branch-wise): RTOL, the
    Hessian to RTOL of its largest entry (its entries span decades: k_p and c_s scale apart)."""
    problem = PROBLEM.replace(sea_reversal=reading)
    trajectory, layout = TASKS[task], TOPOLOGY_SPECS[topology].layout()
    ours = bind_problem(metric_derivatives("energy_elec_J", trajectory.harmonics, 256, layout, reading), problem)
    reference = unrolled_derivatives(problem, "energy_elec_J", trajectory.harmonics, 256, layout)
    for x in designs(layout, count=3).T:
        for mine, theirs in zip(ours(trajectory.parameters(), x), reference(trajectory.parameters(), x), strict=True):
            mine, theirs = np.asarray(mine).reshape(1, -1), np.asarray(theirs).reshape(1, -1)
            assert_close(mine, theirs, per_row=True)


def test_derivatives_switch_to_the_unrolled_form():
    """derivatives_function: the kernel form for UNROLLED_AFTER_CALLS calls of one key, then the
    unrolled one (cheaper to call), with the same values (RTOL)."""
    problem = PROBLEM.replace(mass_kg=PROBLEM.mass_kg * 1.01)  # a key no other test counted
    layout = TOPOLOGY_SPECS["pea"].layout()
    task, x = TASKS["sinusoid"].parameters(), [4.0, 1.0, 0.0]
    forms = [derivatives_function(problem, "energy_elec_J", 1, 256, layout) for _ in range(UNROLLED_AFTER_CALLS + 2)]
    assert all(fn.is_a("MXFunction") for fn in forms[:UNROLLED_AFTER_CALLS])
    assert all(fn.is_a("SXFunction") for fn in forms[UNROLLED_AFTER_CALLS:])
    for first, last in zip(forms[0](task, x), forms[-1](task, x), strict=True):
        assert_close(np.asarray(first).reshape(1, -1), np.asarray(last).reshape(1, -1), per_row=True)
    fresh = PROBLEM.replace(mass_kg=PROBLEM.mass_kg * 1.02)  # a map's cells: the unrolled form at once
    with unrolled_derivatives_first():
        assert derivatives_function(fresh, "energy_elec_J", 1, 256, layout).is_a("SXFunction")
    assert derivatives_function(fresh, "energy_elec_J", 1, 256, layout).is_a("MXFunction")  # and only within


@pytest.mark.parametrize("topology", ["pea", "sea", "spea"])
def test_generated_c_is_small(topology):
    """The C of a compiled objective (256 samples) is a loop over one block of BLOCK_SAMPLES kernels,
    ≤ 64 KB (32-47 KB measured; the unrolled form's was 570-1200 KB); the full metrics and series
    likewise (53 and 32 KB)."""
    assert len(compiled.generated_source(objective_expressions(PROBLEM, topology, "energy_elec", 1))) <= 64_000
    assert all(len(compiled.generated_source(part)) <= 64_000  # what the objective compiles: 14-31 KB each
               for part in objective_split(PROBLEM, topology, "energy_elec", 1))
    if topology == "spea":
        for fn in period_expressions(PROBLEM, 1, 256, False):
            assert len(compiled.generated_source(fn)) <= 64_000


def test_split_invariant_hoists_what_every_sample_shares():
    """On f(x, p) = sin(p0 p1) x0 + p0 x1: the prelude holds sin(p0 p1) and p0 (what the varying
    part reads), the per-sample part two products and a sum, and the two give f exactly (the same
    operations in the same order: equal to the last bit)."""
    x, p = ca.SX.sym("x", 2), ca.SX.sym("p", 2)
    f = ca.Function("f", [x, p], [ca.sin(p[0] * p[1]) * x[0] + p[0] * x[1]])
    prelude, per_sample = split_invariant(f)
    assert prelude.nnz_out(0) == 2
    assert {per_sample.instruction_id(k) for k in range(per_sample.n_instructions())} >= {ca.OP_MUL, ca.OP_ADD}
    assert not any(per_sample.instruction_id(k) == ca.OP_SIN for k in range(per_sample.n_instructions()))
    rng = np.random.default_rng(3)
    for _ in range(20):
        xv, pv = rng.normal(size=2), rng.normal(size=2)
        assert float(per_sample(xv, prelude(pv))) == float(f(xv, pv))


def test_rows_read_are_the_rows_an_objective_depends_on():
    """The PEA's net electrical energy reads the electrical power and the two switching speeds of the
    exact integrator, no reversal terms (no series spring); a SEA's, under the quasi-static reading,
    the link's load and its rate too (the reversal work, docs/model.md)."""
    def energy(sym):
        return [sym.metrics["energy_elec_J"]]
    pea, sea = (TOPOLOGY_SPECS[name].layout() for name in ("pea", "sea"))
    assert rows_read(energy, 1, False, pea, "quasi_static") == ("elec_power_W", "link_speed_rad_s", "gearbox_speed_rad_s")
    assert rows_read(energy, 1, False, sea, "quasi_static") == (
        "elec_power_W", "link_speed_rad_s", "gearbox_speed_rad_s", "link_load_Nm", "link_load_rate_Nm_s")
    assert rows_read(energy, 1, False, sea, "paper") == rows_read(energy, 1, False, pea, "quasi_static")


def test_model_kernel_split_is_exact_and_smaller():
    """The model's own kernel split: the same series to the last bit on random inputs, and fewer
    operations a sample than the kernel (the problem's derived values are computed once)."""
    kernel = instant_kernel(2, False, FULL_LAYOUT)
    prelude, per_sample = split_invariant(kernel)
    assert per_sample.n_instructions() < kernel.n_instructions()
    rng = np.random.default_rng(4)
    shared = np.concatenate([TASKS["2 harmonics"].parameters(), [5.0, 2.0, 0.01], problem_vector(PROBLEM)])
    for angle in rng.uniform(0.0, 2 * math.pi, 10):
        phase = [math.cos(angle), math.sin(angle)]
        np.testing.assert_array_equal(np.asarray(per_sample(phase, prelude(shared))), np.asarray(kernel(phase, shared)))


def test_kernel_form_is_not_unrolled():
    """What makes the C small: the period is a map over one kernel, so the exact Function's own
    instruction count does not grow with the samples (the unrolled one's grows N-fold), but for the
    running sum of the reversal terms: four instructions per doubling of N (actuators._running_sum)."""
    small, large = (period_expressions(PROBLEM, 1, n, False)[0] for n in (256, 1024))
    assert large.n_instructions() - small.n_instructions() == 4 * 2  # 1024 = 256 · 2²
    assert set(METRIC_NAMES) and set(SERIES_NAMES) and FULL_LAYOUT.size == 3
