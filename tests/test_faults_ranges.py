"""Issue 24, rows B1–B3: problem values have physical ranges (checked at load, in the catalogue too),
the valid corners (no gravity, no friction) work in every command, and the design box scales with the
task so that a rule-based design is never better than the optimum."""

import math

import pytest
from cli_runner import run
from test_cli_faults import assert_refused
from test_problem import shipped_data, to_toml

import spring_opt as so
from spring_opt import SpringOptError
from spring_opt.model.problem import RANGES, _OPTIONAL, _SCHEMA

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
