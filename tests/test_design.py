"""design(): the optimiser against eq. (7), a brute force of the exact model, the paper's tuning rules,
its own bounds, fixed values, objectives and limits, and its error messages.

The default run checks a representative subset; ``pytest -m slow`` runs the whole 31-task sweep against
the brute force. Tasks are (offset [deg], amplitude [deg], frequency [rad/s]).
"""

import functools
import math
import warnings

import numpy as np
import pytest
from bruteforce import brute_force, exact_values
from scipy.optimize import minimize

import spring_opt as so
from spring_opt.errors import SolverWarning
from spring_opt.model import natural
from spring_opt.model.metrics import METRIC_NAMES
from spring_opt.model.period import DEFAULT_SAMPLES, period_functions
from spring_opt.model.topology import K_P_NEGLIGIBLE
from spring_opt.optimise.design import Bounds, design
from spring_opt.optimise.objectives import OBJECTIVES, Limits

PROBLEM = so.load_problem()
SPRINGS = ("pea", "sea", "spea")

#: The accuracy designs promise: no worse than a dense brute force's energy by more than 1e-3
#: relative, both evaluated at DENSE_SAMPLES. (1e-4 cannot be certified: the 256-sample exact model has
#: steps of its own of ~1.5e-4; the smallest basin error seen, the SEA's narrow minima, was 4.9 %, far
#: above 1e-3.) The comparisons of a design with another point of its box (a rule, a fixed value, the
#: SEA inside the SPEA) are bounded by the same accuracy.
GLOBAL_RTOL = 1e-3
#: Samples per period at which the brute-force comparison is made (at least 4096, so that the
#: 256-sample model's own steps cannot decide it).
DENSE_SAMPLES = 4096

#: A 22-point Latin hypercube over offsets 0–60°, amplitudes 5–30°, 1–12 rad/s (scipy.stats.qmc,
#: seed 20240603, rounded to 0.01), the 8 corners of that box and the CLI's example task.
LHS_TASKS = [
    (28.61, 11.6, 11.07), (31.95, 20.04, 4.92), (34.03, 5.68, 2.19), (6.67, 29.46, 8.0),
    (41.03, 28.72, 6.37), (48.53, 8.19, 9.03), (45.76, 12.17, 3.83), (35.94, 23.23, 11.96),
    (15.47, 19.12, 10.47), (24.41, 25.96, 8.88), (18.74, 18.56, 10.76), (13.23, 6.21, 2.56),
    (50.18, 24.86, 7.54), (26.36, 8.55, 5.38), (10.67, 21.17, 1.62), (4.49, 15.76, 4.25),
    (19.78, 10.15, 6.87), (52.24, 13.39, 7.14), (57.71, 14.26, 9.9), (38.78, 17.49, 3.37),
    (56.8, 22.45, 1.05), (2.39, 26.63, 5.83),
]
CORNERS = [(o, a, f) for o in (0.0, 60.0) for a in (5.0, 30.0) for f in (1.0, 12.0)]
CLI_TASK = (30.0, 15.0, 6.0)
ALL_TASKS = LHS_TASKS + CORNERS + [CLI_TASK]
#: The default run's subset: the CLI task, two corners, a PEA on the θ_nl = 180° bound (narrow valley
#: along it) and an SPEA with a second basin.
DEFAULT_TASKS = [CLI_TASK, (0.0, 30.0, 12.0), (60.0, 5.0, 1.0), (45.76, 12.17, 3.83), (6.67, 29.46, 8.0)]

#: Optimiser misses measured on this sweep (design worse than the reference by more than GLOBAL_RTOL):
#: (task, topology) -> what goes wrong. Strict xfail: a fix makes them pass and the marker must go.
KNOWN_MISSES = {}
# (50.18°, 24.86°, 7.54 rad/s, SPEA) was one at 1e-4: 1.3e-4 above the reference at 256 samples, across
# one of that model's small steps; the 1e-3 at DENSE_SAMPLES does not see it.


def sinusoid(offset_deg, amplitude_deg, freq_rad_s) -> so.Trajectory:
    return so.Trajectory.sinusoid(math.radians(offset_deg), math.radians(amplitude_deg), freq_rad_s)


def task_id(task) -> str:
    return "{:g}-{:g}-{:g}".format(*task)


@functools.cache
def study(task, topologies=SPRINGS + ("rigid",), objective="energy_elec"):
    """design() of one task, computed once per test session."""
    return design(sinusoid(*task), problem=PROBLEM, topologies=topologies, objective=objective)


# --- the reference: brute force of the exact model ---------------------------------------------------
# Coarse grid over the user's values (k_p on a square-root scale, θ_nl, log10 k_s; the default bounds),
# Nelder–Mead (scipy) on the exact model from the grid's best local minima; for the SEA and in the slow
# sweep also tests/bruteforce.py's zooming grid, and Nelder–Mead from its best point. Only the exact
# model Function is called, never the optimiser. Nelder–Mead follows the narrow valleys the grids step
# over (the PEA's along θ_nl = 180°, the SPEA's oblique one in (k_p, θ_nl, k_s)); the zooming grid
# finds the SEA's kinks, where Nelder–Mead stalls.

GRID_BOUNDS = {"pea": ((0.0, 100.0), (-math.pi, math.pi)), "sea": ((-1.0, 3.0),),
               "spea": ((0.0, 100.0), (-math.pi, math.pi), (-1.0, 3.0))}
GRID_POINTS = {"pea": (41, 121), "sea": (401,), "spea": (17, 33, 17)}


def to_variables(topology, coords) -> np.ndarray:
    """User coordinates (k_p, θ_nl[, log10 k_s]) or (log10 k_s,), one row each -> (k_p, m_p, c_s)."""
    if topology == "sea":
        (log_ks,) = coords
        return np.vstack([0 * log_ks, 0 * log_ks, 10.0 ** -log_ks])
    k_p, theta = coords[0], coords[1]
    c_s = 10.0 ** -coords[2] if topology == "spea" else 0 * k_p
    return np.vstack([k_p, k_p * theta, c_s])


def grid_basins(task, topology, count):
    """The ``count`` best local minima of the coarse grid: [(value, user coordinates)]."""
    bounds, points = GRID_BOUNDS[topology], GRID_POINTS[topology]
    axes = [np.linspace(lo, hi, n) for (lo, hi), n in zip(bounds, points, strict=True)]
    if topology != "sea":
        axes[0] = np.linspace(0.0, math.sqrt(bounds[0][1]), points[0]) ** 2
    mesh = np.meshgrid(*axes, indexing="ij")
    values = exact_values(PROBLEM, task, to_variables(topology, [m.ravel() for m in mesh]))
    values = values.reshape(mesh[0].shape)
    if topology != "sea":
        values[0, 1:] = np.inf  # k_p = 0: every θ_nl is the same design, one basin is enough
    is_min = np.ones(values.shape, bool)
    for axis in range(values.ndim):
        padded = np.pad(values, [(1, 1) if d == axis else (0, 0) for d in range(values.ndim)],
                        constant_values=np.inf)
        before = np.take(padded, range(0, values.shape[axis]), axis=axis)
        after = np.take(padded, range(2, values.shape[axis] + 2), axis=axis)
        is_min &= (values <= before) & (values <= after)
    minima = sorted(map(tuple, np.argwhere(is_min & np.isfinite(values))), key=lambda i: values[i])
    return [(float(values[i]), np.array([a[j] for a, j in zip(axes, i, strict=True)])) for i in minima[:count]]


def robust_energy(task, topology, x, samples=DEFAULT_SAMPLES) -> float:
    """The exact energy near ``x``: the lowest at eight points 1e-9 away, not at ``x`` itself.

    The sampled exact model has isolated low values where a sample sits exactly on a switching
    instant: at 48.53°/8.19°/9.03 rad/s Nelder–Mead found an SPEA point 3.4e-4 below all its
    neighbours 1e-9 away. No spring can be built to hit one, so the reference does not count them; a
    point on the edge of one of the model's small steps keeps the lower side's value."""
    lo, hi = np.array(GRID_BOUNDS[topology]).T
    jitter = 1e-9 * np.maximum(np.abs(x), 1.0)[:, None] * np.random.default_rng(0).standard_normal((len(x), 8))
    points = np.clip(x[:, None] + jitter, lo[:, None], hi[:, None])
    return float(exact_values(PROBLEM, task, to_variables(topology, points), samples=samples).min())


def nelder_mead(task, topology, start, samples=DEFAULT_SAMPLES, maxfev=4000):
    """(value, coordinates) of scipy's Nelder–Mead on the exact energy (``samples`` per period) within
    the default bounds."""
    metrics, _ = period_functions(PROBLEM, task.harmonics, samples, False)
    row, trajectory = METRIC_NAMES.index("energy_elec_J"), task.parameters()
    lo, hi = np.array(GRID_BOUNDS[topology]).T

    def energy(x):
        return float(metrics(trajectory, to_variables(topology, np.clip(x, lo, hi)[:, None]))[row])

    result = minimize(energy, np.asarray(start, float), method="Nelder-Mead", bounds=GRID_BOUNDS[topology],
                      options={"xatol": 1e-9, "fatol": 1e-13, "maxfev": maxfev, "adaptive": True})
    x = np.clip(result.x, lo, hi)
    return robust_energy(task, topology, x, samples), x


@functools.cache
def reference(task_key, topology, dense=False) -> float:
    """Lowest exact energy at DENSE_SAMPLES the brute force finds for one task and topology: the
    basins are found on the 256-sample model (grids and Nelder–Mead above), and the best three of
    them are minimised again by Nelder–Mead on the DENSE_SAMPLES model."""
    task = sinusoid(*task_key)
    found = [nelder_mead(task, topology, x) for _, x in grid_basins(task, topology, 8 if dense else 4)]
    if topology == "sea" or dense:
        _, coords = brute_force(PROBLEM, task, topology)
        found += [(robust_energy(task, topology, coords), coords), nelder_mead(task, topology, coords)]
    found.sort(key=lambda item: item[0])
    return min(nelder_mead(task, topology, x, DENSE_SAMPLES, maxfev=600)[0] for _, x in found[:3])


def dense_energy(design_values, task) -> float:
    """The exact energy of a design at DENSE_SAMPLES."""
    return so.evaluate(design_values, task, problem=PROBLEM, n_samples=DENSE_SAMPLES).metrics["energy_elec_J"]


def check_against_reference(task, topology, dense, record_property):
    d = study(task).designs[topology]
    best = reference(task, topology, dense)
    ours = dense_energy(d.design, sinusoid(*task))
    record_property("relative_gap", (ours - best) / best)  # for --junitxml: the sweep's numbers
    assert best > 0
    assert ours <= best * (1 + GLOBAL_RTOL), f"{topology} {d.design.to_dict()}: {ours} J vs {best} J"
    # the reference must mean something (a broken grid or metric would be far off): within 1e-3 of
    # the optimiser. Measured on the default tasks: never above the design by more than 1e-6
    assert best <= ours * (1 + 1e-3)


def reference_params(tasks, topologies=SPRINGS):
    return [pytest.param(t, topology, id=f"{topology}-{task_id(t)}",
                         marks=[pytest.mark.xfail(strict=True, reason=KNOWN_MISSES[(t, topology)])]
                         if (t, topology) in KNOWN_MISSES else [])
            for t in tasks for topology in topologies]


@pytest.mark.parametrize("task, topology", reference_params(DEFAULT_TASKS) + reference_params(
    [(60.0, 30.0, 12.0)], ["sea"]) + reference_params([(0.0, 15.0, 7.0)], ["spea"]))
# (0°, 15°, 7 rad/s) SPEA: the compass search along its kinked valley stops on a stall
# (polish.STALL_RTOL): 34 exact batches in all where its walk alone took 1813
def test_no_worse_than_brute_force(task, topology, record_property):
    check_against_reference(task, topology, False, record_property)


@pytest.mark.slow
@pytest.mark.parametrize("task, topology", reference_params(ALL_TASKS))
# Measured (design − reference) / reference, worst per topology: PEA +3.8e-5 (60°/5°/12 rad/s), SEA
# +1.9e-5 (60°/30°/12 rad/s), SPEA +1.7e-5 (6.67°/29.46°/8 rad/s) besides the known miss; ~19 min
def test_no_worse_than_brute_force_sweep(task, topology, record_property):
    check_against_reference(task, topology, True, record_property)


# --- static limit: eq. (7) -------------------------------------------------------------------------------

@pytest.mark.parametrize("coulomb", [True, False], ids=["coulomb", "no-coulomb"])
@pytest.mark.parametrize("k_p", [2.0, 6.0, 20.0])
@pytest.mark.parametrize("offset_deg", [-20.0, 0.0, 10.0, 30.0, 60.0])
def test_static_limit_theta_nl_is_eq7(problem, coulomb, k_p, offset_deg):
    """At 0.01° and 0.05 rad/s inertia, viscous and inductive torques vanish and gravity is
    Mgl sin θ_o (to 1e-8); the best spring then carries it alone, which is eq. (7).

    The Coulomb terms leave a square wave ±T_c in the gearbox torque, exact at any amplitude. It does
    not move the optimum: while the static torque s stays below T_c the motor always drives (C = 1/η),
    and the energy is (1/η)² R ∫(s ± T_c)² / (n k_t)² plus terms that do not depend on s, symmetric in
    s because the square wave has zero mean; so s = 0 exactly. Both readings are checked."""
    if not coulomb:
        problem = problem.replace(T_c_l1_Nm=0.0, T_c_l2_Nm=0.0)
    offset = math.radians(offset_deg)
    task = so.Trajectory.sinusoid(offset, math.radians(0.01), 0.05)
    d = design(task, problem=problem, topologies=("pea",), fixed={"k_p": k_p}).designs["pea"]
    assert d.design.k_p == k_p
    expected = natural.no_load_angle(problem, k_p, offset)
    # 0.01° asked; measured 5e-7° (the gravity torque's mean is Mgl sin θ_o J_0(θ_a))
    assert math.degrees(d.design.theta_nl_rad) == pytest.approx(math.degrees(expected), abs=0.01)


# --- the paper's tuning rules, SPEA against PEA and SEA, rigid -----------------------------------------

@pytest.mark.parametrize("task", [(0.0, 15.0, 8.0), (10.0, 30.0, 10.0), CLI_TASK, (45.0, 5.0, 12.0),
                                  (60.0, 15.0, 6.0)], ids=task_id)
def test_sea_near_antiresonance(task):
    """The optimal SEA puts its antiresonance (eq. 12) near the task frequency.

    The rule comes from the loss-free linear model; the exact optimum also weighs the copper loss of
    the motor-side inertia torque, friction and the gearbox losses, which move it by a few percent.
    Measured |ω_a/ω − 1| on 60 tasks (offsets 0–60°, amplitudes 5–30°, 6–12 rad/s): 0.008 %–5.1 %
    (k_s itself up to 20 % off where the antiresonance stiffness is small); on these five 0.7 %–3.8 %."""
    d = study(task).designs["sea"]
    offset = math.radians(task[0])
    k_anti = natural.k_s_for_antiresonance(PROBLEM, task[2], offset)
    assert k_anti is not None
    omega_a = natural.sea_antiresonance(PROBLEM, d.design.k_s, offset)
    assert d.natural.sea_antiresonance_rad_s == pytest.approx(omega_a, rel=1e-12)  # the same formula
    assert omega_a / task[2] == pytest.approx(1.0, abs=0.06)  # see the docstring


def rule_params(tasks):
    return [pytest.param(t, topology, id=f"{topology}-{task_id(t)}",
                         marks=[pytest.mark.xfail(strict=True, reason=KNOWN_MISSES[(t, topology)])]
                         if (t, topology) in KNOWN_MISSES else [])
            for t in tasks for topology in ("pea", "sea")]


def check_no_worse_than_rule(task, topology):
    s = study(task)
    rule = s.rules.get(f"{topology}_rule")
    if rule is None:
        pytest.skip("the rule asks for a non-positive stiffness here")
    bounds = Bounds()
    values = rule.design
    if not (bounds.theta_nl_rad[0] <= (values.theta_nl_rad or 0.0) <= bounds.theta_nl_rad[1]
            and bounds.k_p[0] <= values.k_p <= bounds.k_p[1]
            and (math.isinf(values.k_s) or bounds.k_s[0] <= values.k_s <= bounds.k_s[1])):
        pytest.skip("the rule's design is outside the default bounds")
    assert s.designs[topology].fun <= rule.fun * (1 + GLOBAL_RTOL)  # the rule is a point in the box


@pytest.mark.parametrize("task, topology", rule_params(DEFAULT_TASKS + [(60.0, 30.0, 12.0)]))
def test_no_worse_than_the_papers_rule(task, topology):
    check_no_worse_than_rule(task, topology)


@pytest.mark.slow
@pytest.mark.parametrize("task, topology", rule_params(ALL_TASKS))
def test_no_worse_than_the_papers_rule_sweep(task, topology):
    check_no_worse_than_rule(task, topology)


def spea_params(tasks):
    return [pytest.param(t, id=task_id(t),
                         marks=[pytest.mark.xfail(strict=True, reason=SPEA_MISSES[t])] if t in SPEA_MISSES else [])
            for t in tasks]


#: Tasks where the SPEA, designed together with PEA and SEA, ends worse than one of them.
SPEA_MISSES = {}


def check_spea_never_worse(task):
    s = study(task)
    pea, sea, spea = (s.designs[t] for t in SPRINGS)
    # SEA is SPEA with k_p = 0, a point of the SPEA's box: only the solver's accuracy in between
    assert spea.fun <= sea.fun * (1 + GLOBAL_RTOL)
    # PEA is not: the SPEA's k_s stops at 1000 N·m/rad. The PEA's springs with that series spring:
    stiff = so.Design("spea", k_p=pea.design.k_p, theta_nl_rad=pea.design.theta_nl_rad,
                      preload_Nm=pea.design.preload_Nm, k_s=Bounds().k_s[1])
    stiff_energy = so.evaluate(stiff, sinusoid(*task), problem=PROBLEM).metrics["energy_elec_J"]
    assert spea.fun <= stiff_energy * (1 + GLOBAL_RTOL)
    # ... which costs more than the PEA: the series spring's resonance sqrt(k_s / (n² J_mt)) ≈ 87 rad/s
    # is not far above the task. Measured over the 31 sweep tasks: +0.14 % to +0.65 %, the most at
    # 12 rad/s and 5° amplitude; 1 % bounds it
    assert stiff_energy <= pea.fun * (1 + 1e-2)
    assert spea.fun <= pea.fun * (1 + 1e-2)


@pytest.mark.parametrize("task", spea_params(DEFAULT_TASKS + [(35.94, 23.23, 11.96)]))
def test_spea_never_worse_than_pea_or_sea(task):
    check_spea_never_worse(task)


@pytest.mark.slow
@pytest.mark.parametrize("task", spea_params(ALL_TASKS))
def test_spea_never_worse_than_pea_or_sea_sweep(task):
    check_spea_never_worse(task)


@pytest.mark.parametrize("task", DEFAULT_TASKS[:3], ids=task_id)
def test_rigid_is_pea_without_spring(task):
    s = study(task)
    rigid = s.designs["rigid"]
    pea0 = so.evaluate(so.Design("pea", k_p=0.0), sinusoid(*task), problem=PROBLEM).metrics
    for name, value in rigid.metrics.items():
        if value is not None:
            assert value == pytest.approx(pea0[name], rel=1e-12, abs=1e-15)  # the same expressions
    assert rigid.ratio_to_rigid == 1.0
    assert rigid.solver.status == "fixed"
    for topology in SPRINGS:
        assert s.designs[topology].ratio_to_rigid == pytest.approx(s.designs[topology].fun / rigid.fun,
                                                                   rel=1e-12)  # one division


# --- fixed values and bounds -----------------------------------------------------------------------------

def free(topology):
    return study(CLI_TASK).designs[topology]


@pytest.mark.parametrize("fixed, topologies, key, value", [
    ({"k_s": 2.0}, ("sea", "spea"), "k_s", 2.0),
    ({"k_p": 3.0}, ("pea", "spea"), "k_p", 3.0),
    ({"theta_nl_rad": math.radians(60)}, ("pea", "spea"), "theta_nl_rad", math.radians(60)),
], ids=["k_s", "k_p", "theta_nl"])
def test_fixed_value_is_kept(fixed, topologies, key, value):
    s = design(sinusoid(*CLI_TASK), problem=PROBLEM, topologies=topologies, fixed=fixed)
    for topology in topologies:
        d = s.designs[topology]
        assert getattr(d.design, key) == pytest.approx(value, rel=1e-12)  # through 1/k_s or m_p/k_p
        assert not any(flag.startswith(key.split("_rad")[0]) for flag in d.on_bound)  # not a bound
        # fixing cannot beat the free optimum (both within the solver's accuracy)
        assert free(topology).fun <= d.fun * (1 + GLOBAL_RTOL)


def test_fixed_value_leaves_other_topologies_alone():
    s = design(sinusoid(*CLI_TASK), problem=PROBLEM, topologies=("pea", "rigid"), fixed={"k_s": 2.0})
    assert s.designs["pea"].design == free("pea").design
    assert s.designs["pea"].fun == free("pea").fun


def test_everything_fixed_is_the_evaluation():
    fixed = {"k_p": 6.0, "theta_nl_rad": math.radians(17.3)}
    d = design(sinusoid(*CLI_TASK), problem=PROBLEM, topologies=("pea",), fixed=fixed).designs["pea"]
    expected = so.evaluate(so.Design("pea", k_p=6.0, theta_nl_rad=math.radians(17.3)), sinusoid(*CLI_TASK))
    assert d.fun == pytest.approx(expected.metrics["energy_elec_J"], rel=1e-12)  # same design, same model
    assert d.success


def test_bounds_respected_and_flagged():
    # free optimum at this task: k_p 3.31, θ_nl 66.9° (PEA), k_s 1.95 (SEA)
    bounds = Bounds(k_p=(1.0, 2.0), k_s=(3.0, 5.0))
    s = design(sinusoid(*CLI_TASK), problem=PROBLEM, topologies=SPRINGS, bounds=bounds)
    for topology, d in s.designs.items():
        assert bounds.k_p[0] <= d.design.k_p <= bounds.k_p[1] or topology == "sea"
        assert bounds.k_s[0] <= d.design.k_s <= bounds.k_s[1] or topology == "pea"
    assert s.designs["pea"].design.k_p == pytest.approx(2.0, rel=1e-6)  # _on_bound's 1e-6
    assert "k_p at upper bound 2" in s.designs["pea"].on_bound
    assert s.designs["sea"].design.k_s == pytest.approx(3.0, rel=1e-6)
    assert "k_s at lower bound 3" in s.designs["sea"].on_bound
    assert free("pea").on_bound == () and free("sea").on_bound == ()


def test_theta_nl_bounds_respected_and_flagged():
    d = design(sinusoid(*CLI_TASK), problem=PROBLEM, topologies=("pea",), bounds=Bounds(theta_nl_rad=(0.0, 1.0))).designs["pea"]
    assert d.design.theta_nl_rad == pytest.approx(1.0, rel=1e-6)  # the free optimum is at 1.17 rad
    assert "theta_nl at a bound" in d.on_bound


@pytest.mark.parametrize("task", [(30.0, 15.0, 2.0), (0.0, 15.0, 1.0), (0.0, 15.0, 4.0)], ids=task_id)
def test_sea_below_lowest_antiresonance_wants_to_be_rigid(task):
    assert natural.k_s_for_antiresonance(PROBLEM, task[2], math.radians(task[0])) is None
    d = design(sinusoid(*task), problem=PROBLEM, topologies=("sea",)).designs["sea"]
    assert d.design.k_s == pytest.approx(Bounds().k_s[1], rel=1e-6)
    assert "k_s at upper bound 1000" in d.on_bound


def test_pea_without_spring_has_no_theta_nl():
    # at 0°, 4 rad/s (below the pendulum's own resonance, 4.9 rad/s) any parallel spring costs energy
    d = design(sinusoid(0.0, 15.0, 4.0), problem=PROBLEM, topologies=("pea",)).designs["pea"]
    assert d.design.k_p <= K_P_NEGLIGIBLE
    assert d.design.theta_nl_rad is None
    assert d.design.to_dict()["theta_nl_deg"] is None
    assert "k_p at lower bound 0" in d.on_bound


def test_pea_with_k_p_bounds_zero_is_rigid():
    task = sinusoid(*CLI_TASK)
    d = design(task, problem=PROBLEM, topologies=("pea",), bounds=Bounds(k_p=(0.0, 0.0))).designs["pea"]
    assert d.design.k_p == 0.0 and d.design.theta_nl_rad is None
    assert d.to_dict()["design"]["theta_nl_deg"] is None
    rigid = so.evaluate(so.Design("rigid"), task).metrics["energy_elec_J"]
    assert d.fun == pytest.approx(rigid, rel=1e-12)  # with m_p = 0 it is the rigid actuator


# --- objectives ------------------------------------------------------------------------------------------

OBJECTIVE_TASKS = [CLI_TASK, (10.0, 20.0, 9.0)]
#: (task, objective, topology) where the design is worse in its own metric than the energy_elec design.
OBJECTIVE_MISSES = {
    (CLI_TASK, "current_rms", "spea"):
        "SPEA for current_rms ends on the PEA-like corner k_s = 1000, k_p 5.1: 0.0980 A RMS, while the "
        "energy_elec design (k_s 1.10, k_p 0.75, θ_nl 180°) has 0.0881 A (+11 %)",
}


def objective_params():
    return [pytest.param(t, objective, topology, id=f"{objective}-{topology}-{task_id(t)}",
                         marks=[pytest.mark.xfail(strict=True, reason=OBJECTIVE_MISSES[(t, objective, topology)])]
                         if (t, objective, topology) in OBJECTIVE_MISSES else [])
            for t in OBJECTIVE_TASKS for objective in OBJECTIVES for topology in SPRINGS]


@pytest.mark.parametrize("task, objective, topology", objective_params())
def test_objective_no_worse_in_its_own_metric(task, objective, topology):
    metric = OBJECTIVES[objective].metric
    s = study(task, SPRINGS, objective)
    d = s.designs[topology]
    assert s.objective == objective and d.objective == objective
    assert d.fun == d.metrics[metric]
    assert s.best == min(s.designs, key=lambda t: s.designs[t].fun)
    # the energy design is a point of the same box: only the solver's accuracy in between
    assert d.fun <= study(task, SPRINGS).designs[topology].metrics[metric] * (1 + GLOBAL_RTOL)


# --- limits ------------------------------------------------------------------------------------------

@pytest.mark.parametrize("limits, metric", [
    (Limits(current_peak_A=0.01), "current_peak_A"),
    (Limits(current_rms_A=0.001), "current_rms_A"),
    (Limits(voltage_V=0.5), "voltage_peak_V"),
], ids=["current-peak", "current-rms", "voltage"])
def test_infeasible_limit_is_reported(limits, metric):
    with pytest.warns(SolverWarning, match="IPOPT"):  # a failed solve never passes silently
        s = design(sinusoid(*CLI_TASK), problem=PROBLEM, topologies=SPRINGS + ("rigid",), limits=limits)
    for d in s.designs.values():
        assert not d.feasible and not d.success
        assert len(d.violations) == 1 and d.violations[0].startswith(metric)
    assert s.best is None


def test_loose_limit_changes_nothing():
    loose = Limits(voltage_V=1000.0, current_peak_A=1000.0, current_rms_A=1000.0)
    s = design(sinusoid(*CLI_TASK), problem=PROBLEM, topologies=SPRINGS, limits=loose)
    assert s.best == study(CLI_TASK).best
    for topology, d in s.designs.items():
        assert d.feasible and d.success
        # the same optimum as without limits, to the optimiser's accuracy (before 0336da9 a limit
        # skipped the exact polish and cost up to +4.8e-4)
        assert d.fun == pytest.approx(free(topology).fun, rel=GLOBAL_RTOL)


#: (task, topology, fraction of the unconstrained design's voltage peak); at 0°, 15°, 8 rad/s no SEA
#: gets below 0.843 of its optimum's peak (k_s = 5.84 N·m/rad; a 3000-point scan), so 0.87 is the
#: tight case there
BINDING = [(CLI_TASK, "sea", 0.95), (CLI_TASK, "spea", 0.9), ((0.0, 15.0, 8.0), "sea", 0.87),
           ((0.0, 15.0, 8.0), "spea", 0.95), ((0.0, 15.0, 8.0), "sea", 0.9), ((45.0, 10.0, 9.0), "spea", 0.9)]
BINDING_MISSES = {
    ((45.0, 10.0, 9.0), "spea", 0.9):
        "the exact voltage peak ends 2.8e-3 below the 2.559 V limit, not on it, while the energy rises "
        "+0.52 % over the unconstrained 0.07487 J (before 0336da9: 2.2e-3 above it, reported infeasible)",
}


@pytest.mark.parametrize("task, topology, fraction", [
    pytest.param(*b, id=f"{b[1]}-{task_id(b[0])}-{b[2]:g}",
                 marks=[pytest.mark.xfail(strict=True, reason=BINDING_MISSES[b])] if b in BINDING_MISSES else [])
    for b in BINDING])
def test_binding_voltage_limit(task, topology, fraction):
    unconstrained = design(sinusoid(*task), problem=PROBLEM, topologies=(topology,)).designs[topology]
    limit = fraction * unconstrained.metrics["voltage_peak_V"]
    d = design(sinusoid(*task), problem=PROBLEM, topologies=(topology,), limits=Limits(voltage_V=limit)).designs[topology]
    assert d.solver.success and d.feasible
    assert d.fun > unconstrained.fun  # the limit costs energy: it binds
    # the NLP holds |U| ≤ limit on the smooth model's samples; the exact peak over 256 exact samples
    # may differ by the smoothing and sampling error; Limits.violations allows 1e-3, so must this.
    # Measured: +2e-4 to +4e-4 on these cases
    assert d.metrics["voltage_peak_V"] == pytest.approx(limit, rel=1e-3)


# --- the PEA surrogate's QP ------------------------------------------------------------------------

@pytest.mark.parametrize("seed", range(40))
def test_cone_qp_equals_cvxpy(seed):
    """The η = 1 PEA start's QP over k_lo ≤ k ≤ k_hi, θ_lo k ≤ m ≤ θ_hi k against cvxpy on random
    convex problems (about half with the unconstrained minimiser outside, some on a singular H)."""
    import cvxpy as cp

    from spring_opt.optimise.starts import cone_qp

    rng = np.random.default_rng(seed)
    a = rng.normal(size=(2, 2))
    h = a @ a.T if seed % 7 else np.outer(a[0], a[0])  # every 7th: positive semidefinite only
    g = rng.normal(size=2) * 10
    k_range = tuple(sorted(rng.uniform(0, 10, 2) * [1, 1 if seed % 3 else 0]))
    theta_range = tuple(sorted(rng.uniform(-math.pi, math.pi, 2)))
    x = cone_qp(h, g, k_range, theta_range)
    v = cp.Variable(2)
    cons = [v[0] >= k_range[0], v[0] <= k_range[1], v[1] >= theta_range[0] * v[0], v[1] <= theta_range[1] * v[0]]
    objective = 0.5 * cp.quad_form(v, cp.psd_wrap(h + 1e-12 * np.eye(2))) + g @ v
    problem = cp.Problem(cp.Minimize(objective), cons)
    problem.solve()
    ours = 0.5 * x @ h @ x + g @ x
    assert k_range[0] - 1e-9 <= x[0] <= k_range[1] + 1e-9
    assert theta_range[0] * x[0] - 1e-9 <= x[1] <= theta_range[1] * x[0] + 1e-9
    # cvxpy's default solver stops at about 1e-8 relative; ours is exact
    assert ours <= problem.value + 1e-6 * max(1.0, abs(problem.value))


# --- failure paths ---------------------------------------------------------------------------------------

@pytest.mark.parametrize("make, message", [
    (lambda t: design(t, objective="energy"), "unknown objective 'energy' (choose from energy_elec, "),
    (lambda t: design(t, topologies=("pea", "vsa")), "unknown topology 'vsa' (choose from pea, sea, spea, rigid)"),
    (lambda t: design(t, topologies=()), "no topology to design"),
    (lambda t: design(t, bounds=Bounds(k_p=(5.0, 1.0))), "bounds of k_p must be finite with low <= high, got 5.0:1.0"),
    (lambda t: design(t, bounds=Bounds(k_s=(10.0, 1.0))), "bounds of k_s must be finite with low <= high"),
    (lambda t: design(t, bounds=Bounds(theta_nl_rad=(1.0, -1.0))), "bounds of theta_nl_rad must be finite"),
    (lambda t: design(t, bounds=Bounds(k_s=(0.0, 10.0))), "k_s bounds must be positive"),
    (lambda t: design(t, bounds=Bounds(k_p=(-1.0, 10.0))), "k_p bounds must not be negative"),
    (lambda t: design(t, fixed={"k_s": -1.0}), "a fixed k_s must be positive"),
    (lambda t: design(t, fixed={"k_s": 0.0}), "a fixed k_s must be positive"),
    (lambda t: design(t, fixed={"k_p": -1.0}), "a fixed k_p must not be negative"),
    (lambda t: design(t, fixed={"theta": 1.0}), "cannot fix 'theta' (k_p, theta_nl_rad or k_s)"),
    (lambda t: design(t, limits=Limits(current_peak_A=0.0)), "limit current_peak_A must be positive and finite"),
    (lambda t: design(t, limits=Limits(voltage_V=math.nan)), "limit voltage_V must be positive and finite"),
], ids=["objective", "topology", "no-topology", "kp-bounds-inverted", "ks-bounds-inverted",
        "theta-bounds-inverted", "ks-bounds-zero", "kp-bounds-negative", "fixed-ks-negative", "fixed-ks-zero",
        "fixed-kp-negative", "fixed-unknown-key", "limit-zero", "limit-nan"])
def test_failure_message(make, message):
    with pytest.raises(so.SpringOptError) as info:
        make(sinusoid(*CLI_TASK))
    text = str(info.value)
    assert text.startswith(message)
    assert "\n" not in text


@pytest.mark.parametrize("fixed", [{"theta_nl_rad": math.inf}, {"theta_nl_rad": math.nan}, {"k_p": math.inf}],
                         ids=["theta-inf", "theta-nan", "kp-inf"])
def test_non_finite_fixed_value_message(fixed):
    with pytest.raises(so.SpringOptError, match="finite"):
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            design(sinusoid(*CLI_TASK), problem=PROBLEM, topologies=("pea",), fixed=fixed)


# --- the reading of the link reversals ------------------------------------------------------------------

def test_reversal_term_makes_the_optimal_sea_stiffer():
    """At 30°, 15°, 6 rad/s the reversal term (∝ c_s) no longer rewards a soft spring: the optimal k_s
    rises from 1.945 (paper) to 2.061 N·m/rad (quasi_static, measured) and the energy from 0.449 to
    0.782 J (the catalogue's no-load values since 2026-12; 1.947 and 0.783 J with the earlier estimated
    ones). Both optima against the 1-D brute force of the same exact model (tests/bruteforce.py)."""
    task = sinusoid(*CLI_TASK)
    found = {}
    for reading in ("quasi_static", "paper"):
        problem = PROBLEM.replace(sea_reversal=reading)
        d = design(task, problem=problem, topologies=("sea",)).designs["sea"]
        best, (log_ks,) = brute_force(problem, task, "sea")
        assert d.fun <= best * (1 + GLOBAL_RTOL)
        # the grid may land a hair lower or higher on the kink; the design sits on the kink itself
        # (polish._reversal_kinks) and is measured 1.8e-6 below the grid's best
        assert best <= d.fun * (1 + 1e-5)
        # the minimum sits on a kink of the sampled model: its location agrees to 1 % (energy to 1e-3)
        assert d.design.k_s == pytest.approx(10.0**log_ks, rel=1e-2)
        found[reading] = d
    assert found["quasi_static"].design.k_s == pytest.approx(2.061, rel=5e-3)
    assert found["paper"].design.k_s == pytest.approx(1.945, rel=5e-3)
    assert found["quasi_static"].fun == pytest.approx(0.7821, rel=1e-3)
    assert found["paper"].fun == pytest.approx(0.4485, rel=1e-3)
