"""Issue 24, rows B1–B3: problem values have physical ranges (checked at load, in the catalogue too),
the valid corners (no gravity, no friction) work in every command, and the design box scales with the
task so that a rule-based design is never better than the optimum."""

import math

import numpy as np
import pytest
from cli_runner import run
from test_cli_faults import assert_refused
from test_problem import shipped_data, to_toml

import spring_opt as so
from spring_opt import SpringOptError
from spring_opt.model.problem import _OPTIONAL, _SCHEMA, RANGES

# --- B1: every problem value has a range -------------------------------------------------------------

#: The issue's extreme but finite values: (section, key, value).
EXTREMES = [
    ("motor", "no_load_speed_rpm", 1e-300),
    ("gearbox", "ratio", 1e200),
    ("gearbox", "ratio", 1e100),
    ("load", "mass_kg", 1e200),
    ("load", "gravity_m_s2", 1e30),
    ("load", "com_distance_m", 1e30),
    ("gearbox", "efficiency", 1e-300),
]


def write_problem(tmp_path, section, key, value, name="edge.toml"):
    data = shipped_data()
    data[section][key] = value
    path = tmp_path / name
    path.write_text(to_toml(data), encoding="utf-8")
    return path


def test_every_value_has_a_range():
    """Each key of the schema (and the optional ones) carries a finite range with low <= high, and the
    shipped problem lies inside every one."""
    problem = so.load_problem()
    for field_name, accepted in (*_SCHEMA.values(), *_OPTIONAL.values()):
        assert math.isfinite(accepted.low) and math.isfinite(accepted.high) and accepted.low < accepted.high
        assert RANGES[field_name] is accepted
        value = getattr(problem, field_name)
        assert accepted.low <= value <= accepted.high, field_name


@pytest.mark.parametrize(("section", "key", "value"), EXTREMES)
def test_extreme_value_refused_at_load(tmp_path, section, key, value):
    path = write_problem(tmp_path, section, key, value)
    with pytest.raises(SpringOptError) as info:
        so.load_problem(path)
    message = str(info.value)
    field_name = _SCHEMA[(section, key)][0]
    for word in (str(path), f"{section}.{key}", f"{value:g}", RANGES[field_name].text()):
        assert word in message, (word, message)
    assert "\n" not in message


@pytest.mark.parametrize("command", [
    ["design", "--offset", "30", "--freq", "6"],
    ["natural", "--offset", "30", "--kp", "5"],
    ["evaluate", "--topology", "sea", "--ks", "4", "--offset", "30", "--freq", "6"],
])
@pytest.mark.parametrize(("section", "key", "value"), EXTREMES[:2])
def test_extreme_value_refused_by_commands(tmp_path, command, section, key, value):
    path = write_problem(tmp_path, section, key, value)
    assert_refused(run([*command, "--problem", str(path)]), str(path), f"{section}.{key}", f"{value:g}")


@pytest.mark.parametrize("field_name", sorted(RANGES))
def test_replace_holds_the_ranges(field_name):
    """Problem.replace (the API's way to change a value) refuses just outside each range and accepts
    its ends."""
    problem = so.load_problem()
    accepted = RANGES[field_name]
    for inside in (accepted.low, accepted.high):
        assert getattr(problem.replace(**{field_name: inside}), field_name) == inside
    for outside in (accepted.low - max(abs(accepted.low), 1.0) * 1e-3, accepted.high * 1.001):
        with pytest.raises(SpringOptError, match=field_name):
            problem.replace(**{field_name: outside})


MOTOR_HEADER = ("Product_Number,Description,V,R,L,inertia,mass,k_t,I_nl,omega_nl,R_wh,R_ha,omega_max,"
                "Stall_torque,Price")
MOTOR_ROW = "m1,Test motor,24,1.76,0.000658,9.95e-6,0.39,0.0683,0.0586,698.48,2.1,6.98,1200,1.2,300"
GEAR_HEADER = "Product_Number,Description,alpha,eta,inertia,Max_cont_torque,Max_int_torque,mass,Price"
GEAR_ROW = "g1,Test gear,112.67,0.72,5e-7,30,45,0.5,200"


def write_catalogue(folder, motor_row=MOTOR_ROW, gear_row=GEAR_ROW):
    folder.mkdir()
    (folder / "motors.csv").write_text(f"{MOTOR_HEADER}\n{motor_row}\n", encoding="utf-8")
    (folder / "gears.csv").write_text(f"{GEAR_HEADER}\n{gear_row}\n", encoding="utf-8")
    (folder / "combos.txt").write_text("m1;g1\n", encoding="utf-8")
    return folder


@pytest.mark.parametrize(("table", "column", "row", "value"), [
    ("motors.csv", "omega_nl", MOTOR_ROW.replace(",698.48,", ",1e-300,"), "1e-300"),
    ("motors.csv", "k_t", MOTOR_ROW.replace(",0.0683,", ",1e200,"), "1e+200"),
    ("gears.csv", "alpha", GEAR_ROW.replace(",112.67,", ",1e200,"), "1e+200"),
    ("gears.csv", "eta", GEAR_ROW.replace(",0.72,", ",1e-300,"), "1e-300"),
])
def test_catalogue_values_hold_the_problem_ranges(tmp_path, table, column, row, value):
    """The catalogue's columns that are problem values go through the same table (a value the problem
    file refuses is refused in the catalogue, one line naming file, row and column)."""
    rows = {"motor_row": row} if table == "motors.csv" else {"gear_row": row}
    folder = write_catalogue(tmp_path / "cat", **rows)
    with pytest.raises(SpringOptError) as info:
        so.load_catalogue(folder)
    message = str(info.value)
    for word in (table, "row 2", f"column {column}", value):
        assert word in message, (word, message)


def test_catalogue_in_range_loads(tmp_path):
    catalogue = so.load_catalogue(write_catalogue(tmp_path / "cat"))
    assert len(catalogue.pairs) == 1
    # the no-load speed's range in rad/s is the problem's in rpm converted (one table)
    assert so.load_catalogue().motors  # the shipped catalogue lies inside every range


# --- B2: the valid corners work in every command -------------------------------------------------------

#: problem values of the corners: no gravity; no friction at all (shafts, motor, gearbox).
CORNERS = {
    "no_gravity": {("load", "gravity_m_s2"): 0.0},
    "no_friction": {("shafts", "gearbox_shaft_coulomb_Nm"): 0.0, ("shafts", "output_shaft_coulomb_Nm"): 0.0,
                    ("shafts", "gearbox_shaft_viscous_Nms_rad"): 0.0, ("shafts", "output_shaft_viscous_Nms_rad"): 0.0,
                    ("motor", "no_load_current_A"): 0.0, ("gearbox", "efficiency"): 1.0},
}


def corner_problem(tmp_path, corner):
    data = shipped_data()
    for (section, key), value in CORNERS[corner].items():
        data[section][key] = value
    path = tmp_path / f"{corner}.toml"
    path.write_text(to_toml(data), encoding="utf-8")
    return path


def corner_commands(tmp_path):
    """Every command on a small task (a one-cell map, a one-pair catalogue)."""
    task = ["--offset", "30", "--freq", "6"]
    return {
        "design": ["design", *task, "--json"],
        "evaluate": ["evaluate", "--topology", "sea", "--ks", "4", *task, "--json"],
        "natural": ["natural", "--offset", "30", "--kp", "5", "--ks", "4", "--json"],
        "map": ["map", "--offset", "30", "--freq", "6", "--workers", "1", "--quiet", "--out", str(tmp_path / "map")],
        "threshold": ["threshold", "--freq", "6", "--offset-range", "20:40", "--json"],
        "simulate": ["simulate", "--topology", "sea", "--ks", "4", *task, "--periods", "2",
                     "--startup-periods", "2", "--json"],
        "sensitivity": ["sensitivity", "--topology", "sea", "--ks", "4", *task, "--json"],
        "select": ["select", *task, "--catalogue", str(write_catalogue(tmp_path / "cat")), "--workers", "1", "--json"],
    }


#: The (corner, command) pairs of the default run (a few seconds each); the others are slow (a new
#: problem compiles its Functions afresh: the map took 17-31 s, design and threshold about 10 s).
QUICK_CORNERS = {("no_gravity", c) for c in ("design", "evaluate", "natural", "threshold", "simulate",
                                              "sensitivity", "select")} | {
    ("no_friction", c) for c in ("evaluate", "natural", "simulate", "sensitivity")}


@pytest.mark.parametrize(("corner", "command"), [
    pytest.param(corner, command, marks=() if (corner, command) in QUICK_CORNERS else pytest.mark.slow)
    for corner in sorted(CORNERS)
    for command in ("design", "evaluate", "natural", "map", "threshold", "simulate", "sensitivity", "select")])
def test_corner_works_in_every_command(tmp_path, corner, command):
    """Exit 0 (no TypeError or ZeroDivisionError); the JSON commands print finite numbers."""
    from test_cli_faults import finite_numbers

    args = corner_commands(tmp_path)[command]
    result = run([*args, "--problem", str(corner_problem(tmp_path, corner))])
    assert result.exit_code == 0, result.stderr
    if "--json" in args:
        import json

        assert finite_numbers(json.loads(result.stdout))


@pytest.mark.slow
@pytest.mark.parametrize("corner", sorted(CORNERS))
def test_corner_reproduce_quick(tmp_path, corner):
    """reproduce --quick on a corner writes its whole report (reproduction.md too; about 40 s each).
    Without gravity the SEA's first mode is the rigid-body one (ω_r1 = 0); without link friction the
    quasi_static reading books no reversal energy: both used to raise."""
    out = tmp_path / "report"
    result = run(["reproduce", "--quick", "--out", str(out), "--problem", str(corner_problem(tmp_path, corner))])
    assert result.exit_code == 0, result.stderr
    assert (out / "reproduction.md").is_file() and (out / "reproduction.json").is_file()


def test_no_gravity_sea_first_mode_is_rigid_body():
    """natural.sea_resonances without gravity: the characteristic polynomial's k_s K term is 0, so one
    root is ω = 0 (None: not oscillatory) and the other is √(k_s (J_q + J_l2) / (J_q J_l2)), the
    two-inertia formula by hand."""
    from spring_opt.model import natural

    p = so.load_problem().replace(gravity_m_s2=0.0)
    k_s = 4.0
    r1, r2 = natural.sea_resonances(p, k_s, 0.3)
    j_q, j_2 = natural.motor_side_inertia(p), p.J_l2_kg_m2
    assert r1 is None
    assert r2 == pytest.approx(math.sqrt(k_s * (j_q + j_2) / (j_q * j_2)), rel=1e-12)  # closed form, round-off


# --- B3: the design box scales with the task ---------------------------------------------------------

EXTREME_TASKS = [(-180.0, 100.0, 180.0), (90.0, 100.0, 15.0), (0.0, 60.0, 90.0)]


def rows_of(result) -> dict:
    import json

    out = json.loads(result.stdout)
    return {d["topology"]: d for d in out["designs"]}, {d["rule"]: d for d in out["rules"]}


@pytest.mark.parametrize("task", [EXTREME_TASKS[0],
                                  *(pytest.param(t, marks=pytest.mark.slow) for t in EXTREME_TASKS[1:])])
def test_rule_never_beats_the_optimum(task):
    """design on an extreme task: the optimal PEA (SEA) needs no more than the paper-rule PEA (SEA), so
    the best needs no more than any rule row (before the box scaled, the rule PEA needed 11744 J and
    the best SEA 13055 J at the first task). Tolerance: 1e-9 relative, the rounding of the JSON."""
    offset, freq, amplitude = task
    result = run(["design", "--offset", str(offset), "--freq", str(freq), "--amplitude", str(amplitude),
                  "--topology", "pea,sea,rigid", "--json"])
    assert result.exit_code == 0, result.stderr
    designs, rules = rows_of(result)
    for topology in ("pea", "sea"):
        rule = rules.get(f"{topology}_rule")
        if rule is not None:
            assert designs[topology]["metrics"]["energy_elec_J"] <= rule["metrics"]["energy_elec_J"] * (1 + 1e-9)
            assert not any("k_p at upper" in b or "k_s at upper" in b for b in designs[topology]["on_bound"])
    best = min(d["metrics"]["energy_elec_J"] for d in designs.values())
    assert all(best <= r["metrics"]["energy_elec_J"] * (1 + 1e-9) for r in rules.values())


def test_default_box_is_the_old_one_for_ordinary_tasks_and_covers_the_rules():
    """Below ~12 rad/s (default problem) the box is Bounds()'s; above, the upper k_p and k_s bounds are
    2 × the stiffness scales, which hold the paper's rules (eq. 5 and 12, by hand), and no more than the
    accepted 10⁴ N·m/rad."""
    from spring_opt.model import natural
    from spring_opt.optimise.design import BOUND_MARGIN, default_bounds

    p = so.load_problem()
    assert default_bounds(p, 6.0) == so.Bounds()
    for freq in (20.0, 50.0, 100.0):
        box = default_bounds(p, freq)
        j = p.J_l_kg_m2 + p.gear_ratio**2 * p.J_mt_kg_m2
        assert box.k_p[1] == pytest.approx(min(1e4, BOUND_MARGIN * (freq**2 * j + p.Mgl_Nm)), rel=1e-12)
        for offset in np.radians([-180.0, -90.0, 0.0, 45.0, 180.0]):
            assert natural.k_p_for_system_resonance(p, freq, offset) <= box.k_p[1]
            k_s = natural.k_s_for_antiresonance(p, freq, offset)
            assert k_s is None or k_s <= box.k_s[1]
    assert default_bounds(p, 100.0).k_p[1] <= 1e4 and default_bounds(p, 100.0).k_s[1] <= 1e4


def test_threshold_takes_the_range_flags():
    """threshold --kp-range/--ks-range: refused in one line outside the accepted range, as design's."""
    assert_refused(run(["threshold", "--freq", "6", "--kp-range", "0:1e9"]), "--kp-range", "k_p")
    assert_refused(run(["threshold", "--freq", "6", "--ks-range", "0:10"]), "--ks-range")


@pytest.mark.slow
def test_threshold_at_100_rad_s_agrees_with_its_rules():
    """threshold --freq 100 (about 25 s): the optimal designs and the rules no longer contradict each
    other (before: optimal 'SEA throughout' with the PEA held at k_p = 100, rules 'PEA throughout')."""
    import json

    result = run(["threshold", "--freq", "100", "--json"])
    assert result.exit_code == 0, result.stderr
    out = json.loads(result.stdout)
    assert out["optimal"]["verdict"] == out["rules"]["verdict"] == "pea_everywhere"
