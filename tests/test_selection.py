"""Catalogue selection: the one-pair catalogue is design(), the ratings, the lower bound, safe pruning, CLI."""

import json
import math

import numpy as np
import pytest
from cli_runner import assert_one_error_line, run
from test_catalogue import GEAR_ROW, MOTOR_ROW, write_catalogue

import spring_opt as so
from spring_opt.model.period import DRIVE_FIELDS, period_functions
from spring_opt.selection.catalogue import load_catalogue
from spring_opt.selection.select import drive_matrix, energy_lower_bound, pair_problem, select, winding_temperature_C

TASK = so.Trajectory.sinusoid(math.radians(30), math.radians(15), 6.0)
TASK_ARGS = ["--offset", "30", "--freq", "6"]


@pytest.fixture(scope="module")
def one_pair(tmp_path_factory):
    return write_catalogue(tmp_path_factory.mktemp("one") / "cat")


def test_parametric_model_is_the_problem_model(problem):
    """The model with the drive as an input equals the model built for each problem, to round-off."""
    fn, _ = period_functions(problem, 1, 256, False, True)
    other = problem.replace(k_t_Nm_A=0.05, gear_ratio=60.0, eta_tr=0.8, R_ohm=1.0, J_m_kg_m2=2e-5, I_nl_A=0.1,
                            omega_nl_rpm=5000.0, L_H=1e-3, J_tr_kg_m2=1e-6)
    for design in (so.Design("sea", k_s=2.0), so.Design.from_values("pea", k_p=3.0, theta_nl_rad=1.0),
                   so.Design("spea", k_s=3.0, k_p=1.0, theta_nl_rad=0.3)):
        for p in (problem, other):
            drive = np.array([getattr(p, name) for name in DRIVE_FIELDS], float)
            a = np.asarray(fn(TASK.parameters(), design.model_variables(), drive)).ravel()
            b = np.asarray(period_functions(p, 1, 256, False)[0](TASK.parameters(), design.model_variables())).ravel()
            assert a == pytest.approx(b, rel=1e-13, abs=1e-15)


def test_one_pair_catalogue_is_design(problem, one_pair):
    """The default problem's own motor and gearhead as a catalogue: the same designs and energies as
    design() on beckerle2017 (the screened start can only lower them; measured equal to 1e-9)."""
    selection = select(TASK, catalogue=one_pair, top=3)
    reference = so.design(TASK, problem=problem, topologies=("pea", "sea", "rigid"))
    assert {r.topology for r in selection.ranked} == {"pea", "sea", "rigid"}
    for entry in selection.ranked:
        expected = reference.designs[entry.topology]
        # equal within the 1e-3 designs promise (the polish stops at 1e-3 steps, docs/design.md; the
        # screened start may land elsewhere in the PEA's flat valley along eq. (7): measured 3.5e-6 in
        # energy, and k_p 1.6 % apart)
        assert entry.result.fun == pytest.approx(expected.fun, rel=1e-3)
        for key, value in expected.design.to_dict().items():
            assert entry.result.design.to_dict()[key] == pytest.approx(value, rel=3e-2, abs=1e-6)
    assert [r.topology for r in selection.ranked] == sorted(
        ("pea", "sea", "rigid"), key=lambda t: reference.designs[t].fun)
    assert selection.best_rigid.result.fun == pytest.approx(reference.designs["rigid"].fun, rel=1e-12)


def test_winding_temperature_by_hand():
    """T = T_a + R_th R_25 (1 + α (T − 25)) I², iterated to its fixed point by hand here."""
    r25, current, r_th, ambient = 1.76, 1.5, 9.08, 30.0
    t = ambient
    for _ in range(200):
        t = ambient + r_th * r25 * (1 + 0.0039 * (t - 25.0)) * current**2
    assert winding_temperature_C(r25, current, r_th, ambient) == pytest.approx(t, rel=1e-12)
    assert winding_temperature_C(r25, 0.0, r_th, ambient) == ambient
    assert winding_temperature_C(r25, 10.0, r_th, ambient) == math.inf  # the copper loss outruns the cooling


@pytest.mark.parametrize("rating, changes", [
    ("supply_voltage", {"supply_V": 0.5}),
    ("motor_speed", {"motor": (",1300,", ",30,")}),
    ("winding_temperature", {"max_winding_temp_C": 25.01}),
    ("gear_continuous_torque", {"gear": (",10,15,", ",0.2,15,")}),
    ("gear_intermittent_torque", {"gear": (",10,15,", ",10,0.3,")}),
    ("stall_torque", {"motor": (",1300,10,", ",1300,0.001,")}),
])
def test_every_rating_binds_and_is_named(tmp_path, rating, changes):
    motor, gear = MOTOR_ROW, GEAR_ROW
    if "motor" in changes:
        motor = motor.replace(*changes["motor"])
    if "gear" in changes:
        gear = gear.replace(*changes["gear"])
    folder = write_catalogue(tmp_path / "c", motors=(motor,), gears=(gear,))
    options = {k: v for k, v in changes.items() if k in ("supply_V", "max_winding_temp_C")}
    shown = select(TASK, catalogue=folder, topologies=("sea",), top=1, show_infeasible=True, **options)
    hidden = select(TASK, catalogue=folder, topologies=("sea",), top=1, **options)
    assert not hidden.ranked  # a pair that breaks a rating is not ranked ...
    (entry,) = shown.ranked   # ... but shown with show_infeasible, naming the rating
    assert not entry.feasible and any(v.startswith(rating) for v in entry.violations), entry.violations
    assert select(TASK, catalogue=write_catalogue(tmp_path / "ok"), topologies=("sea",), top=1).ranked[0].feasible


def test_lower_bound_is_below_the_exact_energy(problem):
    """energy_lower_bound ≤ the exact energy of random designs on random catalogue pairs."""
    catalogue = load_catalogue()
    rng = np.random.default_rng(7)
    pairs = [catalogue.pair(i) for i in rng.choice(len(catalogue.pairs), 60, replace=False)]
    fn, _ = period_functions(problem, 1, 256, False, True)
    drive = drive_matrix(problem, pairs)
    for topology in ("rigid", "pea", "sea"):
        bound = energy_lower_bound(problem, TASK, topology, [m for m, _ in pairs], [g for _, g in pairs])
        for k in range(8):
            k_p = rng.uniform(0, 10) if topology == "pea" else 0.0
            theta = rng.uniform(-1, 2)
            # over the default k_s bounds (0.1-1000 N·m/rad), and near the SEA optimum (k_s ≈ 2), where
            # the bound is tightest
            log_c = rng.uniform(-3, 1) if k % 2 else rng.uniform(-0.5, -0.1)
            c_s = 10**log_c if topology == "sea" else 0.0
            variables = np.tile(np.array([k_p, k_p * theta, c_s])[:, None], (1, len(pairs)))
            energy = np.asarray(fn.map(len(pairs))(np.tile(TASK.parameters()[:, None], (1, len(pairs))),
                                                   variables, drive))[0]
            assert np.all(bound <= energy), (topology, np.min(energy - bound))


@pytest.mark.parametrize("family", ["RE 40", pytest.param("A-max 32", marks=pytest.mark.slow),
                                    pytest.param("EC 45 flat", marks=pytest.mark.slow)])
def test_pruning_keeps_the_exhaustive_top(family):
    """Pruned and exhaustive selection on a sub-catalogue: the same top entries, the same energies."""
    pruned = select(TASK, family=family, top=5)
    full = select(TASK, family=family, top=5, prune=False)
    assert pruned.counts["pairs_pruned"] > 0 and full.counts["pairs_pruned"] == 0
    key = [(r.motor.part, r.gear.part, r.topology) for r in full.ranked]
    assert [(r.motor.part, r.gear.part, r.topology) for r in pruned.ranked] == key
    assert [r.result.fun for r in pruned.ranked] == pytest.approx([r.result.fun for r in full.ranked], rel=1e-12)


def test_pair_problem_reads_the_catalogue(problem):
    motor, gear = load_catalogue().pair(0)
    p = pair_problem(problem, motor, gear)
    assert (p.gear_ratio, p.eta_tr, p.k_t_Nm_A, p.R_ohm) == (gear.ratio, gear.efficiency, motor.k_t_Nm_A, motor.R_ohm)
    assert p.omega_nl_rpm * 2 * math.pi / 60 == pytest.approx(motor.omega_nl_rad_s, rel=1e-15)
    assert (p.mass_kg, p.J_l2_kg_m2) == (problem.mass_kg, problem.J_l2_kg_m2)  # the link side is the load's


# --- CLI ---------------------------------------------------------------------------------------------

def test_cli_json_schema(one_pair):
    result = run(["select", *TASK_ARGS, "--catalogue", str(one_pair), "--json", "--workers", "1"])
    assert result.exit_code == 0, result.stderr
    out = json.loads(result.stdout)
    assert {"task", "problem", "model", "catalogue", "objective", "pairs_total", "pairs_evaluated",
            "ranked"} <= set(out)
    entry = out["ranked"][0]
    assert {"motor", "gearhead", "topology", "design", "metrics", "ratings", "feasible"} <= set(entry)
    assert {"part", "description"} <= set(entry["motor"])
    assert {"part", "description", "ratio"} <= set(entry["gearhead"])
    assert "winding_temp_C" in entry["ratings"] and "energy_elec_J" in entry["metrics"]


def test_cli_text_csv_and_plot(one_pair, tmp_path):
    csv_path, plot_path = tmp_path / "rank.csv", tmp_path / "pareto.png"
    result = run(["select", *TASK_ARGS, "--catalogue", str(one_pair), "--csv", str(csv_path), "--plot",
                  str(plot_path), "--workers", "1"])
    assert result.exit_code == 0, result.stderr
    assert "m1 Test motor" in result.stdout and "Best rigid pair: m1 + g1" in result.stdout
    lines = csv_path.read_text(encoding="utf-8").splitlines()
    assert lines[0].startswith("rank,motor,motor_description,gearhead") and len(lines) == 4
    assert plot_path.stat().st_size > 10_000


@pytest.mark.parametrize("args, words", [
    (["--catalogue", "nope"], "no catalogue folder or built-in catalogue named 'nope'"),
    (["--supply", "-1"], "--supply must be positive"),
    (["--ambient", "130"], "--ambient 130 must lie below --max-winding-temp 125"),
    (["--topology", "spea"], "select designs pea, sea and rigid, not spea"),
    (["--csv", "x.txt"], "--csv x.txt: use a .csv file name"),
    (["--plot", "x.gif"], "use a .png, .pdf or .svg"),
])
def test_cli_bad_input_is_one_line(args, words):
    result = run(["select", *TASK_ARGS, *args])
    assert_one_error_line(result)
    assert words in result.stderr
