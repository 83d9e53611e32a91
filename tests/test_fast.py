"""The pieces of the fast optimiser, each against something independent: the compiled exact
model against the interpreted one, the motor-reversal kinks against the sampled motor speed, and the
SEA's narrow notches against a dense scan at 4096 samples."""

import math

import numpy as np
import pytest

import spring_opt as so
from spring_opt.model import compiled
from spring_opt.model.metrics import SERIES_NAMES, named_rows
from spring_opt.model.period import exact_samples, period_expressions, period_functions, period_identity, problem_vector
from spring_opt.optimise.case import (
    objective_expressions,
    objective_function,
    objective_identity,
    objective_split,
    objective_split_identities,
)
from spring_opt.optimise.design import design
from spring_opt.optimise.polish import _kink_compliances, _reversal_kinks

PROBLEM = so.load_problem()


def sinusoid(offset_deg, amplitude_deg, freq_rad_s) -> so.Trajectory:
    return so.Trajectory.sinusoid(math.radians(offset_deg), math.radians(amplitude_deg), freq_rad_s)


def test_compiled_objective_equals_interpreted(tmp_path, monkeypatch):
    monkeypatch.setenv("SPRING_OPT_CACHE", str(tmp_path))
    if not compiled.enabled():
        pytest.skip("no C compiler")
    fn = objective_expressions(PROBLEM, "sea", "energy_elec", 1)
    identity = objective_identity(PROBLEM, "sea", "energy_elec", 1, ())
    assert compiled.lookup(fn, identity) is fn  # not in this empty cache: interpreted, nothing compiled
    assert compiled.ensure_compiled([(fn, identity)]) == 1
    assert compiled.ensure_compiled([(fn, identity)]) == 0  # cached
    fast = compiled.lookup(fn, identity)
    assert fast is not fn and fast.is_a("External")
    rng = np.random.default_rng(3)
    points = np.vstack([np.zeros(50), np.zeros(50), 10.0 ** rng.uniform(-3, 1, 50)])
    task = sinusoid(30.0, 15.0, 6.0).parameters()
    ours, theirs = (np.asarray(f.map(50)(task, points, problem_vector(PROBLEM))) for f in (fast, fn))
    # the same operations in the same order, compiled without -ffast-math: bit for bit
    np.testing.assert_array_equal(ours, theirs)


def test_compiled_split_objective_equals_interpreted(tmp_path, monkeypatch):
    """What the polish calls once precompile has run: the objective's common and design parts
    compiled (case.objective_split), the common values once for a batch, against the same pair
    interpreted, bit for bit."""
    monkeypatch.setenv("SPRING_OPT_CACHE", str(tmp_path))
    if not compiled.enabled():
        pytest.skip("no C compiler")
    common, design = objective_split(PROBLEM, "pea", "energy_elec", 1)
    pairs = list(zip((common, design), objective_split_identities(PROBLEM, "pea", "energy_elec", 1, ()), strict=True))
    objective_function.cache_clear()
    try:
        assert compiled.ensure_compiled(pairs) == 2
        fast = objective_function(PROBLEM, "pea", "energy_elec", 1, (), 30)
        assert compiled.runs_compiled(fast)
        rng = np.random.default_rng(4)
        k_p = rng.uniform(0, 30, 30)
        points = np.vstack([k_p, k_p * rng.uniform(-1, 1, 30), np.zeros(30)])
        task = sinusoid(20.0, 25.0, 9.0).parameters()
        values = problem_vector(PROBLEM)
        slow = design.map(30, [True, False, True, True], [False])(task, points, common(task, values), values)
        np.testing.assert_array_equal(np.asarray(fast(task, points)), np.asarray(slow))
    finally:
        objective_function.cache_clear()


def test_compiled_metrics_and_series_equal_interpreted(tmp_path, monkeypatch):
    """What evaluate() and the reversal kinks call (model.period_functions) once precompile has run."""
    monkeypatch.setenv("SPRING_OPT_CACHE", str(tmp_path))
    if not compiled.enabled():
        pytest.skip("no C compiler")
    samples = exact_samples(1)
    pairs = [(fn, period_identity(PROBLEM, 1, samples, which))
             for fn, which in zip(period_expressions(PROBLEM, 1, samples, False), ("metrics", "series"), strict=True)]
    period_functions.cache_clear()  # lookups made with another cache folder
    try:
        assert compiled.ensure_compiled(pairs) == 2
        fast = period_functions(PROBLEM, 1, samples, False)
        assert all(compiled.lookup(slow, identity).is_a("External") for slow, identity in pairs)
        rng = np.random.default_rng(5)
        points = np.vstack([rng.uniform(0, 10, 20), rng.uniform(-5, 5, 20), 10.0 ** rng.uniform(-3, 1, 20)])
        task = sinusoid(40.0, 20.0, 7.5).parameters()
        for quick, (slow, _) in zip(fast, pairs, strict=True):
            # the same operations in the same order, compiled without -ffast-math: bit for bit
            np.testing.assert_array_equal(np.asarray(quick.map(20)(task, points)),
                                          np.asarray(slow.map(20)(task, points, problem_vector(PROBLEM))))
    finally:
        period_functions.cache_clear()


def test_compiling_can_be_turned_off(tmp_path, monkeypatch):
    monkeypatch.setenv("SPRING_OPT_CACHE", str(tmp_path))
    monkeypatch.setenv("SPRING_OPT_COMPILE", "0")
    fn = objective_expressions(PROBLEM, "pea", "energy_elec", 1)
    identity = objective_identity(PROBLEM, "pea", "energy_elec", 1, ())
    assert compiled.ensure_compiled([(fn, identity)]) == 0 and compiled.lookup(fn, identity) is fn
    assert not list(tmp_path.iterdir())


def motor_speed_sign_changes(task, c_s) -> int:
    """Sign changes over the period of the sampled gearbox-shaft speed q̇ of an SEA."""
    _, series = period_functions(PROBLEM, task.harmonics, exact_samples(task.harmonics), False)
    q_d = named_rows(np.asarray(series(task.parameters(), [0.0, 0.0, c_s])), SERIES_NAMES)["gearbox_speed_rad_s"]
    return int(np.count_nonzero(np.sign(q_d) != np.sign(np.roll(q_d, 1))))


@pytest.mark.parametrize("task, count", [((54.0, 15.0, 8.25), 2), ((30.0, 15.0, 6.75), 2), ((60.0, 15.0, 5.0), 2),
                                         ((0.0, 30.0, 9.0), 0)],
                         ids=lambda t: "{:g}-{:g}-{:g}".format(*t) if isinstance(t, tuple) else str(t))
def test_reversal_kinks_are_where_the_motor_speed_zeros_change(task, count):
    """Independent of the formula: the number of zeros of the sampled q̇ changes across every kink
    returned (each is returned once on either side, 1e-9 apart) and nowhere between two kinks."""
    trajectory = sinusoid(*task)
    c_lo, c_hi = 1e-3, 10.0
    kinks = _kink_compliances(_reversal_kinks(PROBLEM, trajectory, 0.0, 0.0), c_lo, c_hi)
    assert kinks.size == 2 * count  # as found (k_s 0.1-1000 N·m/rad), so that the checks below see some
    edges = kinks[::2] * (1 + 0.5e-9)  # the kinks, between their two sides
    for c in edges:
        assert motor_speed_sign_changes(trajectory, c * (1 - 1e-7)) != motor_speed_sign_changes(trajectory, c * (1 + 1e-7))
    between = np.concatenate([[c_lo], edges, [c_hi]])
    for lo, hi in zip(between[:-1], between[1:], strict=True):
        probes = np.geomspace(lo * (1 + 1e-6), hi * (1 - 1e-6), 7)
        assert len({motor_speed_sign_changes(trajectory, c) for c in probes}) == 1


@pytest.mark.parametrize("task", [(57.0, 15.0, 5.5), (54.0, 15.0, 8.25), (30.0, 15.0, 6.75)],
                         ids=lambda t: "{:g}-{:g}-{:g}".format(*t))
def test_continuous_kinks_are_where_dense_sampling_puts_them(task):
    """The parabola's vertex through the 256-sample extremum and its neighbours against the extremum
    itself on 16384 samples: the kink in continuous time, to 5e-6 relative (measured ≤ 3e-6), and
    closer than the 256-sample extremum itself (up to 6e-5 off)."""
    trajectory = sinusoid(*task)
    kinks = sorted(_reversal_kinks(PROBLEM, trajectory, 0.0, 0.0), key=lambda k: k[1])
    coarse = [continuous for _, continuous in kinks]
    _, series = period_functions(PROBLEM, 1, 16384, False)
    rows = named_rows(np.asarray(series(trajectory.parameters(), [0.0, 0.0, 1.0])), SERIES_NAMES)
    c = -rows["link_speed_rad_s"] / rows["link_load_rate_Nm_s"]
    dense = sorted(k for k in c[((c >= np.roll(c, 1)) & (c >= np.roll(c, -1))) | ((c <= np.roll(c, 1))
                                                                                & (c <= np.roll(c, -1)))]
                   if any(abs(k / x - 1) < 1e-2 for x in coarse))
    assert len(coarse) >= 2 and len(dense) == len(coarse)
    np.testing.assert_allclose(coarse, dense, rtol=5e-6)
    assert all(abs(v / d - 1) < abs(sampled / d - 1) for (sampled, v), d in zip(kinks, dense, strict=True))


#: SEA tasks whose optimum is a narrow notch at a motor-reversal kink, 0.2–0.7 % wide, that the
#: smooth NLP and 2 % local scans missed by 0.4–1.8 % (measured 2026-12-15); and two where the
#: design sat on the 256-sample model's kink, 1.2e-3 (57°, 5.5 rad/s) and 8.6e-4 (54°, 7 rad/s) above
#: the dense optimum at 4096 samples, until it was moved to the kink's continuous position.
NOTCH_TASKS = [(54.0, 15.0, 8.25), (30.0, 15.0, 6.75), (60.0, 15.0, 5.0), (60.0, 15.0, 4.5), (57.0, 15.0, 5.5),
               (54.0, 15.0, 7.0)]


@pytest.mark.parametrize("task", NOTCH_TASKS, ids=lambda t: "{:g}-{:g}-{:g}".format(*t))
def test_sea_finds_narrow_notches(task):
    """design()'s SEA against tests/bruteforce.py's dense reference (a 4001-point log scan of k_s, its
    best local minima zoomed, and the brute-force grid, then Nelder–Mead at 4096 samples), both at
    4096 samples. The accuracy designs promise: within 1e-3."""
    from bruteforce import DENSE_SAMPLES, dense_reference

    trajectory = sinusoid(*task)
    reference = dense_reference(PROBLEM, trajectory, "sea")
    ours = so.evaluate(design(trajectory, problem=PROBLEM, topologies=("sea",)).designs["sea"].design, trajectory,
                       problem=PROBLEM, n_samples=DENSE_SAMPLES).metrics["energy_elec_J"]
    assert ours <= reference * (1 + 1e-3)
    assert reference <= ours * (1 + 1e-3)  # the reference means something (a broken one would be far off)


def test_continued_sea_row_against_dense_brute_force():
    """A map row's SEA continued cell to cell (the predictor–corrector of optimise.optimise_design: the
    previous optimum and the extrapolation of the last two), where the notches move between neighbours
    (15°, 15°, 5–9 rad/s): most cells skip IPOPT, and every one is within 1e-3 of the dense brute force,
    both at 4096 samples. There the raw predictor loses to the exact k_s scan in most cells (3 of 16
    continued before optimise.GUARD_AFTER_POLISH, 2026-12-15), so this tests the polished predictor as
    the guard compares it: the brute force says whether that guard holds."""
    from bruteforce import DENSE_SAMPLES, dense_reference

    from spring_opt.optimise.case import Case
    from spring_opt.optimise.design import optimise_topology

    history, continued = [], 0
    for freq in np.arange(5.0, 9.01, 0.25):
        task = sinusoid(15.0, 15.0, freq)
        predictors = history[:1] + ([2 * history[0] - history[1]] if len(history) > 1 else [])
        d = optimise_topology(Case(PROBLEM, task, "sea"), predictors=predictors or None)
        continued += d.solver.continued
        history = [d.design.model_variables()] + history[:1]
        ours = so.evaluate(d.design, task, problem=PROBLEM, n_samples=DENSE_SAMPLES).metrics["energy_elec_J"]
        reference = dense_reference(PROBLEM, task, "sea")
        assert ours <= reference * (1 + 1e-3), freq
        assert reference <= ours * (1 + 1e-3), freq  # the reference means something
    assert continued >= 12  # of the 16 cells after the first: the corrector path is what is tested
