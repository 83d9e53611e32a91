"""Problem files: the built-in default, user copies, and one-line validation errors naming file and key."""

import json
import math
import tomllib

import pytest

from spring_opt import SpringOptError, load_problem
from spring_opt.model.problem import shipped_file


def shipped_text() -> str:
    return shipped_file("beckerle2017.toml").read_text(encoding="utf-8")


def shipped_data() -> dict:
    return tomllib.loads(shipped_text())


def _toml_value(value) -> str:
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, str):
        return json.dumps(value)  # a JSON string of plain text is a TOML basic string
    if isinstance(value, float) and math.isnan(value):
        return "nan"
    if isinstance(value, float) and math.isinf(value):
        return "inf" if value > 0 else "-inf"
    return repr(value)


def to_toml(data: dict) -> str:
    """A minimal TOML writer for the flat two-level layout of a problem file."""
    lines = [f"{k} = {_toml_value(v)}" for k, v in data.items() if not isinstance(v, dict)]
    for section, table in data.items():
        if isinstance(table, dict):
            lines.append(f"\n[{section}]")
            lines += [f"{k} = {_toml_value(v)}" for k, v in table.items()]
    return "\n".join(lines) + "\n"


def assert_one_line_naming(exc: SpringOptError, *names: str) -> None:
    message = str(exc)
    assert "\n" not in message, message
    for name in names:
        assert name in message, f"{name!r} not in {message!r}"


# --- the default and copies of it -------------------------------------------------------------------

def test_default_loads_from_any_directory(tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    default = load_problem()
    assert default == load_problem("beckerle2017")
    assert default.name == "beckerle2017"
    # Table I of the paper, read back through the file:
    assert default.mass_kg == 1.85
    assert default.J_l2_kg_m2 == 0.157
    assert default.eta_tr == 0.72
    assert default.gear_ratio == pytest.approx(338 / 3, rel=1e-15)  # the file prints 338/3 to 17 digits


def test_copy_of_the_default_loads(tmp_path, problem):
    path = tmp_path / "mine.toml"
    path.write_text(shipped_text(), encoding="utf-8")
    assert load_problem(path) == problem
    assert load_problem(str(path)) == problem


def test_rewritten_default_loads(tmp_path, problem):
    """The test's TOML writer reproduces the default (so the bad files below differ in one place only)."""
    path = tmp_path / "rewritten.toml"
    path.write_text(to_toml(shipped_data()), encoding="utf-8")
    assert load_problem(path) == problem


def test_problem_object_passes_through(problem):
    assert load_problem(problem) is problem


# --- bad files ---------------------------------------------------------------------------------------

def _set(section, key, value):
    def change(data):
        if section is None:
            data[key] = value
        else:
            data[section][key] = value
    return change


def _delete(section, key=None):
    def change(data):
        if key is None:
            del data[section]
        else:
            del data[section][key]
    return change


POSITIVE_KEYS = [
    ("load", "mass_kg"),
    ("shafts", "gearbox_shaft_inertia_kg_m2"),
    ("shafts", "output_shaft_inertia_kg_m2"),
    ("gearbox", "inertia_kg_m2"),
    ("motor", "rotor_inertia_kg_m2"),
    ("motor", "resistance_ohm"),
    ("motor", "torque_constant_Nm_A"),
    ("gearbox", "ratio"),
]

BAD_FILES = [
    pytest.param(_set("load", "masss_kg", 1.0), "masss_kg", id="unknown-key"),
    pytest.param(_set(None, "pendulum", 1.0), "pendulum", id="unknown-top-level-key"),
    pytest.param(_set(None, "pendulum", {"mass_kg": 1.0}), "pendulum", id="unknown-section"),
    pytest.param(_delete("motor", "resistance_ohm"), "resistance_ohm", id="missing-key"),
    pytest.param(_delete("gearbox"), "gearbox", id="missing-section"),
    pytest.param(_set(None, "gearbox", 3.0), "gearbox", id="section-not-a-table"),
    pytest.param(_set("load", "mass_kg", "1.85"), "mass_kg", id="string"),
    pytest.param(_set("gearbox", "ratio", True), "ratio", id="bool"),
    pytest.param(_set("motor", "torque_constant_Nm_A", math.nan), "torque_constant_Nm_A", id="nan"),
    pytest.param(_set("shafts", "output_shaft_coulomb_Nm", math.inf), "output_shaft_coulomb_Nm", id="inf"),
    pytest.param(_set("shafts", "gearbox_shaft_viscous_Nms_rad", -0.1), "gearbox_shaft_viscous_Nms_rad",
                 id="negative-friction"),
    pytest.param(_set("gearbox", "efficiency", 0.0), "efficiency", id="efficiency-0"),
    pytest.param(_set("gearbox", "efficiency", 1.2), "efficiency", id="efficiency-1.2"),
    pytest.param(_set("gearbox", "efficiency", -0.5), "efficiency", id="efficiency-negative"),
    pytest.param(_set(None, "name", 3), "name", id="name-not-a-string"),
    *[pytest.param(_set(section, key, value), key, id=f"{key}={value:g}")
      for section, key in POSITIVE_KEYS for value in (0.0, -1.0)],
]


@pytest.mark.parametrize(("change", "key"), BAD_FILES)
def test_bad_file_one_line_naming_file_and_key(tmp_path, change, key):
    data = shipped_data()
    change(data)
    path = tmp_path / "bad.toml"
    path.write_text(to_toml(data), encoding="utf-8")
    with pytest.raises(SpringOptError) as info:
        load_problem(path)
    assert_one_line_naming(info.value, str(path), key)


@pytest.mark.parametrize("text", [
    pytest.param("this is [not toml\n", id="garbage"),
    pytest.param(None, id="truncated-mid-value"),
    pytest.param("[load]\nmass_kg = 1.85\nmass_kg = 1.9\n", id="duplicate-key"),
])
def test_broken_toml_one_line_naming_file(tmp_path, text):
    if text is None:
        full = shipped_text()
        text = full[:full.index("0.241")] + "0.2.41\n"
    path = tmp_path / "broken.toml"
    path.write_text(text, encoding="utf-8")
    with pytest.raises(SpringOptError) as info:
        load_problem(path)
    assert_one_line_naming(info.value, str(path), "TOML")


def test_missing_file_one_line(tmp_path):
    path = tmp_path / "nowhere.toml"
    with pytest.raises(SpringOptError) as info:
        load_problem(path)
    assert_one_line_naming(info.value, str(path))


def test_unknown_builtin_name():
    with pytest.raises(SpringOptError) as info:
        load_problem("no_such_problem")
    assert_one_line_naming(info.value, "no_such_problem")


@pytest.mark.parametrize(("section", "key", "value"), [
    pytest.param("gearbox", "efficiency", 1.0, id="efficiency-1"),
    pytest.param("motor", "inductance_H", 0.0, id="no-inductance"),
    pytest.param("shafts", "output_shaft_coulomb_Nm", 0.0, id="no-coulomb"),
    pytest.param("load", "com_distance_m", 0.0, id="no-gravity-arm"),
])
def test_boundary_values_accepted(tmp_path, section, key, value):
    data = shipped_data()
    data[section][key] = value
    path = tmp_path / "edge.toml"
    path.write_text(to_toml(data), encoding="utf-8")
    assert load_problem(path) is not None


@pytest.mark.parametrize(("field", "value"), [
    ("mass_kg", 0.0), ("J_m_kg_m2", -1.0), ("gear_ratio", 0.0), ("eta_tr", 1.2), ("R_ohm", math.nan),
    ("k_t_Nm_A", "0.0683"),
])
def test_replace_validates(problem, field, value):
    with pytest.raises(SpringOptError) as info:
        problem.replace(**{field: value})
    assert_one_line_naming(info.value, field)


def test_derived_values(problem):
    """Mgl, J_mt, J_l and ν_m of eq. (14), from the file's values by hand."""
    assert problem.Mgl_Nm == pytest.approx(1.85 * 9.81 * 0.241, rel=1e-15)  # products of exact inputs
    assert problem.J_mt_kg_m2 == pytest.approx(9.95e-6 + 5e-7, rel=1e-15)
    assert problem.J_l_kg_m2 == pytest.approx(1.31e-4 + 0.157, rel=1e-15)
    omega_nl = 6670 * 2 * math.pi / 60  # the DCX 35 L's catalogue values since 2026-12 (issue 23)
    assert problem.nu_m_Nms_rad == pytest.approx(0.0683 * 0.0586 / omega_nl, rel=1e-14)  # eq. (14)


# --- the model reading, [model] sea_reversal ---------------------------------------------------------

def test_sea_reversal_default_and_from_file(tmp_path, problem):
    assert problem.sea_reversal == "quasi_static"
    data = shipped_data()
    del data["model"]
    path = tmp_path / "no_model.toml"
    path.write_text(to_toml(data), encoding="utf-8")
    assert load_problem(path) == problem  # the section is optional: the default reading
    data["model"] = {"sea_reversal": "paper"}
    path.write_text(to_toml(data), encoding="utf-8")
    assert load_problem(path) == problem.replace(sea_reversal="paper")
    assert load_problem(path).model_dict() == {"sea_reversal": "paper"}


@pytest.mark.parametrize("model, names", [
    ({"sea_reversal": "exact"}, ("model.sea_reversal", "quasi_static, paper", "'exact'")),
    ({"sea_reversal": 1}, ("model.sea_reversal", "quasi_static, paper")),
    ({"reversal": "paper"}, ("unknown key 'model.reversal'",)),
])
def test_bad_sea_reversal_is_one_line(tmp_path, model, names):
    data = shipped_data()
    data["model"] = model
    path = tmp_path / "bad.toml"
    path.write_text(to_toml(data), encoding="utf-8")
    with pytest.raises(SpringOptError) as info:
        load_problem(path)
    assert_one_line_naming(info.value, str(path), *names)


def test_replace_checks_the_reading(problem):
    with pytest.raises(SpringOptError) as info:
        problem.replace(sea_reversal="quasistatic")
    assert_one_line_naming(info.value, "sea_reversal", "quasi_static, paper")
