"""Metrics and series read by name, the topology registries, the objectives' registry.

Tasks are (offset [deg], amplitude [deg], frequency [rad/s]).
"""

import math
import re

import casadi as ca
import numpy as np
import pytest
from cli_runner import run
from scipy.optimize import minimize_scalar

import spring_opt as so
from spring_opt.cli.options import parse_topologies
from spring_opt.model.metrics import METRIC_NAMES, SERIES_NAMES, named_rows, period_metrics, stack_rows
from spring_opt.model.nonsmooth import EXACT
from spring_opt.model.period import DEFAULT_SAMPLES, period_functions
from spring_opt.model.topology import DEFAULT_TOPOLOGIES, TOPOLOGY_SPECS, Topology, check_topology
from spring_opt.optimise.nlp import design_nlp
from spring_opt.optimise.objectives import OBJECTIVES

PROBLEM = so.load_problem()


def task(offset_deg, amplitude_deg, freq):
    return so.Trajectory.sinusoid(math.radians(offset_deg), math.radians(amplitude_deg), freq)


DESIGNS = {
    "pea": so.Design.from_values("pea", k_p=6.0, theta_nl_rad=math.radians(17.3)),
    "sea": so.Design.from_values("sea", k_s=4.0),
    "spea": so.Design.from_values("spea", k_p=3.0, theta_nl_rad=math.radians(20.0), k_s=6.0),
    "rigid": so.Design("rigid"),
}

#: Each peak metric and the series row it is the maximum of: True where it is max |row|, False where
#: it is max row (signed: only what is drawn counts).
PEAKS = {
    "peak_mech_power_W": ("mech_power_W", True), "peak_elec_power_W": ("elec_power_W", False),
    "current_peak_A": ("current_A", True), "voltage_peak_V": ("voltage_V", True),
    "motor_speed_peak_rad_s": ("motor_speed_rad_s", True), "gearbox_torque_peak_Nm": ("gearbox_torque_Nm", True),
    "series_spring_torque_peak_Nm": ("series_spring_torque_Nm", True),
    "parallel_spring_torque_peak_Nm": ("parallel_spring_torque_Nm", True),
}


# --- metrics and series by name ---------------------------------------------------------------------

def test_stacked_rows_read_back_by_name_in_any_order():
    """stack_rows / named_rows round-trip a dict whatever the order of the names: a metric inserted
    mid-list moves every row after it, and each must keep its name."""
    named = {name: float(i) for i, name in enumerate(METRIC_NAMES)}
    shuffled = tuple(reversed(METRIC_NAMES[:5])) + ("inserted_J",) + METRIC_NAMES[5:]
    named_with = named | {"inserted_J": -1.0}
    back = named_rows(np.asarray(stack_rows(named_with, shuffled)).ravel(), shuffled)
    assert back == named_with  # exact: the same floats, moved, never computed
    rows = named_rows(stack_rows({"b": np.arange(3.0)[None, :], "a": -np.ones((1, 3))}, ("a", "b")), ("a", "b"))
    assert np.asarray(rows["b"]).ravel().tolist() == [0.0, 1.0, 2.0]  # exact: CasADi rows split by name


def test_a_row_without_a_name_or_a_name_without_a_row_is_refused():
    with pytest.raises(ValueError, match="inserted_J"):
        stack_rows({name: 0.0 for name in METRIC_NAMES} | {"inserted_J": 0.0}, METRIC_NAMES)
    with pytest.raises(ValueError, match="rows for"):
        named_rows(np.zeros(len(METRIC_NAMES) - 1), METRIC_NAMES)


@pytest.mark.parametrize("topology", DESIGNS)
def test_every_peak_metric_is_the_peak_of_its_own_series_row(topology):
    """evaluate()'s peaks (metrics Function, read by name) against time_series() (series Function,
    read by name) recomputed with NumPy: a metric or a row labelled with its neighbour's name fails by
    far more than the tolerance (1e-12 relative: the same samples, one max each)."""
    design, t = DESIGNS[topology], task(20, 15, 6.5)
    metrics = so.evaluate(design, t, problem=PROBLEM).metrics
    rows = so.time_series(design, t, problem=PROBLEM)
    checked = 0
    for metric, (row, two_sided) in PEAKS.items():
        if metric not in metrics:  # the springs the topology does not have
            continue
        expected = np.max(np.abs(rows[row]) if two_sided else rows[row])
        assert metrics[metric] == pytest.approx(expected, rel=1e-12, abs=1e-15), metric
        checked += 1
    assert checked == len(PEAKS) - {"pea": 1, "sea": 1, "spea": 0, "rigid": 2}[topology]
    assert metrics["energy_elec_J"] <= metrics["peak_elec_power_W"] * t.period_s  # E = ∫P ≤ T max P


def test_peak_elec_power_is_the_power_drawn_not_the_power_regenerated():
    """period_metrics on rows made up: regenerating 5 W and drawing at most 2 W, the peak electrical
    power is 2 W (exact: one max), where the two-sided peak of the mechanical power is 5 W."""
    power = ca.DM([[1.0, 2.0, -5.0, 0.5]])
    rows = {name: ca.DM.ones(1, 4) for name in SERIES_NAMES} | {"elec_power_W": power, "mech_power_W": power}
    metrics = period_metrics(rows, 1.0, EXACT)
    assert float(metrics["peak_elec_power_W"]) == 2.0  # exact: the largest sample
    assert float(metrics["peak_mech_power_W"]) == 5.0  # exact: the largest |sample|


@pytest.mark.parametrize("topology", ["pea", "sea"])
def test_closed_loop_metrics_agree_with_the_exact_model_name_by_name(topology, lossless):
    """The closed loop builds its metrics by name, the exact model reads its Function's rows by name:
    without losses, where the loop tracks exactly (docs/simulate.md), every shared metric agrees within
    2e-3 relative (measured at most 3e-4: the loop's finer sampling of the peaks); a metric labelled
    with another's name (an energy as a power, a current as a voltage) is off by far more."""
    design, t = DESIGNS[topology], task(10, 15, 4.0)
    closed = so.simulate(design, t, problem=lossless).metrics
    exact = so.evaluate(design, t, problem=lossless).metrics
    assert set(closed) == set(exact) - {"energy_reversal_J"}  # every metric but the reversals' own
    for name in closed:
        if exact[name] is not None:
            assert closed[name] == pytest.approx(exact[name], rel=2e-3), name


# --- the topology registries -------------------------------------------------------------------------

def test_a_topology_registered_only_in_the_specs_is_valid_but_not_run_by_default(monkeypatch):
    """TOPOLOGY_SPECS says which names exist, DEFAULT_TOPOLOGIES which design() and the CLI's ``all``
    run: a fifth topology in the specs alone is accepted by name and never run unasked."""
    monkeypatch.setitem(TOPOLOGY_SPECS, "dual", Topology("dual", ("k_p", "m_p", "c_s")))
    assert check_topology("dual") == "dual"
    assert "dual" in parse_topologies("pea,dual")
    assert parse_topologies("all") == DEFAULT_TOPOLOGIES == ("pea", "sea", "spea", "rigid")
    study = so.design(task(30, 15, 6.0), problem=PROBLEM)
    assert tuple(study.designs) == DEFAULT_TOPOLOGIES
    with pytest.raises(so.SpringOptError, match="unknown topology 'quad'"):
        check_topology("quad")


def test_the_public_names_of_the_registries():
    assert so.DEFAULT_TOPOLOGIES is DEFAULT_TOPOLOGIES and so.TOPOLOGY_SPECS is TOPOLOGY_SPECS
    assert set(DEFAULT_TOPOLOGIES) <= set(TOPOLOGY_SPECS)
    assert not hasattr(so, "TOPOLOGIES")


def test_series_names_name_every_row_once():
    assert len(set(SERIES_NAMES)) == len(SERIES_NAMES) and len(set(METRIC_NAMES)) == len(METRIC_NAMES)


# --- objectives ----------------------------------------------------------------------------------------

def exact_metric(metric, t, k_s, problem=PROBLEM):
    """The exact metric of an SEA with stiffness k_s [N·m/rad] on task t (DEFAULT_SAMPLES per period)."""
    fn, _ = period_functions(problem, t.harmonics, DEFAULT_SAMPLES, False)
    return float(named_rows(np.asarray(fn(t.parameters(), [0.0, 0.0, 1.0 / k_s])).ravel(), METRIC_NAMES)[metric])


def brute_force_sea(metric, t, k_lo=0.5, k_hi=50.0, points=801, problem=PROBLEM):
    """min over k_s of the exact metric: a log grid, then Brent's method between the grid neighbours
    of its minimum (1-D: the grid's basin is the global one at this spacing, 0.6 %)."""
    grid = np.geomspace(k_lo, k_hi, points)
    values = [exact_metric(metric, t, k, problem) for k in grid]
    i = int(np.argmin(values))
    lo, hi = math.log(grid[max(i - 1, 0)]), math.log(grid[min(i + 1, points - 1)])
    best = minimize_scalar(lambda lk: exact_metric(metric, t, math.exp(lk), problem), bounds=(lo, hi), method="bounded",
                           options={"xatol": 1e-10})
    return math.exp(best.x), float(best.fun)


@pytest.mark.parametrize("objective", ["peak_elec_power", "peak_mech_power"])
@pytest.mark.parametrize("offset, amplitude, freq", [(0, 15, 7), (45, 10, 8)])
def test_epigraph_optimum_is_the_brute_force_of_the_exact_metric(objective, offset, amplitude, freq):
    """The exact NLP (smooth=False) in epigraph form, SEA: its optimum value equals the brute-force
    minimum of the exact metric over k_s within 1e-6 relative (measured at most 1e-7: IPOPT's tol 1e-8
    on the scaled epigraph against Brent's 1e-10 in log k_s), and its k_s the brute force's within 1e-3."""
    t = task(offset, amplitude, freq)
    metric = OBJECTIVES[objective].metric
    k_best, value = brute_force_sea(metric, t)
    nlp = design_nlp(PROBLEM, "sea", objective, (), (t.harmonics,), DEFAULT_SAMPLES, smooth=False)
    rigid = so.evaluate(so.Design("rigid"), t, problem=PROBLEM).metrics[metric]
    sol = nlp.solve([t.parameters()], [[]], [1.0], [-math.pi, math.pi], rigid, [],
                    np.array([0.0, 0.0, 1 / 50.0]), np.array([0.0, 0.0, 1 / 0.5]), np.array([0.0, 0.0, 1 / 3.0]))
    assert sol.success, sol.status
    assert sol.objective == pytest.approx(value, rel=1e-6)
    assert exact_metric(metric, t, 1 / sol.variables[2]) == pytest.approx(value, rel=1e-6)  # the epigraph is tight
    assert 1 / sol.variables[2] == pytest.approx(k_best, rel=1e-3)  # the minimum is sharp (a max of rows)


def test_one_nlp_serves_every_problem():
    """The NLP's problem values are parameters: a heavier load with another motor and gearbox solves on
    the same IPOPT build, and its exact epigraph optimum is that problem's brute-force minimum (1e-6
    relative, as the test above)."""
    other = PROBLEM.replace(mass_kg=2.1 * PROBLEM.mass_kg, gear_ratio=0.7 * PROBLEM.gear_ratio,
                            k_t_Nm_A=1.3 * PROBLEM.k_t_Nm_A)
    t = task(45, 10, 8)
    nlp = design_nlp(other, "sea", "peak_elec_power", (), (1,), DEFAULT_SAMPLES, smooth=False)
    assert nlp.solver is design_nlp(PROBLEM, "sea", "peak_elec_power", (), (1,), DEFAULT_SAMPLES, smooth=False).solver
    _, value = brute_force_sea("peak_elec_power_W", t, problem=other)
    rigid = so.evaluate(so.Design("rigid"), t, problem=other).metrics["peak_elec_power_W"]
    sol = nlp.solve([t.parameters()], [[]], [1.0], [-math.pi, math.pi], rigid, [],
                    np.array([0.0, 0.0, 1 / 50.0]), np.array([0.0, 0.0, 1 / 0.5]), np.array([0.0, 0.0, 1 / 3.0]))
    assert sol.success, sol.status
    assert sol.objective == pytest.approx(value, rel=1e-6)
    assert value != pytest.approx(brute_force_sea("peak_elec_power_W", t)[1], rel=1e-3)  # another problem indeed


def test_design_minimises_the_peak_electrical_power():
    """design(objective="peak_elec_power") against the brute force: no worse by more than 1e-3 (the
    accuracy designs promise, tests/test_design.py) and never below it (1e-9: both are the exact metric)."""
    t = task(30, 15, 6)
    _, value = brute_force_sea("peak_elec_power_W", t)
    sea = so.design(t, problem=PROBLEM, topologies=("sea",), objective="peak_elec_power").designs["sea"]
    assert value * (1 - 1e-9) <= sea.fun <= value * (1 + 1e-3)
    assert sea.fun == pytest.approx(so.evaluate(sea.design, t, problem=PROBLEM).metrics["peak_elec_power_W"], rel=1e-12)


def test_one_sided_peak_has_one_epigraph_row_per_sample():
    """peak_elec_power bounds P_elec from above only: N constraints fewer than the two-sided
    peak_mech_power (exact: a count)."""
    two = design_nlp(PROBLEM, "sea", "peak_mech_power", (), (1,), 64, smooth=True)
    one = design_nlp(PROBLEM, "sea", "peak_elec_power", (), (1,), 64, smooth=True)
    assert two.n_g - one.n_g == 64


@pytest.mark.parametrize("objective, unit", [("energy_elec", "J per period"), ("peak_mech_power", "W"),
                                             ("peak_elec_power", "W"), ("current_rms", "A")])
def test_design_summary_names_the_objectives_unit(objective, unit):
    """The last line of `spring-opt design` gives the best value in the objective's own unit."""
    result = run(["design", "--offset", "30", "--amplitude", "15", "--freq", "6", "--topology", "sea",
                  "--objective", objective])
    assert result.exit_code == 0, result.stderr
    best = result.stdout.splitlines()[-1]
    assert re.fullmatch(rf"Best: SEA \(.*\) with [0-9.e+-]+ {unit}\.", best), best
