"""Hot windings (model/thermal.py): the winding temperature's fixed point and the energy at R(T_w), in
design (--thermal) and select."""

import json
import math

import pytest
from cli_runner import assert_one_error_line, run
from test_catalogue import MOTOR_ROW, write_catalogue

import spring_opt as so
from spring_opt.model.problem import THERMAL_KEYS
from spring_opt.model.thermal import ALPHA_CU_PER_K, hot_winding, resistance_ohm
from spring_opt.optimise.design import RUNAWAY

TASK = so.Trajectory.sinusoid(math.radians(30), math.radians(15), 6.0)
TASK_ARGS = ["--offset", "30", "--freq", "6"]
#: The DCX 35 L (48 V) of the default problem, as the maxon 2019 catalogue lists it: R_wh, R_ha [K/W].
R_WH, R_HA = 2.1, 6.98
SEA = so.Design.from_values("sea", k_s=2.0)


def hand_iteration(R_25, current_rms, R_th, ambient, steps=2000):
    """T ← T_a + R_th R_25 (1 + α (T − 25)) I², a plain loop from T_a (converges while α R_th R_25 I² < 1)."""
    t = ambient
    for _ in range(steps):
        t = ambient + R_th * R_25 * (1 + 0.0039 * (t - 25.0)) * current_rms**2
    return t


def thermal_file(tmp_path, extra_lines=(f"thermal_resistance_winding_housing_K_W = {R_WH}",
                                         f"thermal_resistance_housing_ambient_K_W = {R_HA}")):
    """beckerle2017.toml with its thermal keys replaced by ``extra_lines`` in its [motor] section (none:
    a problem without the thermal data)."""
    text = so.model.problem.shipped_file("beckerle2017.toml").read_text(encoding="utf-8")
    text = "".join(line for line in text.splitlines(keepends=True) if not line.startswith("thermal_resistance_"))
    path = tmp_path / "hot.toml"
    path.write_text(text.replace("[motor]\n", "[motor]\n" + "".join(f"{line}\n" for line in extra_lines)),
                    encoding="utf-8")
    return path


@pytest.mark.parametrize("R_th, ambient", [(R_WH + R_HA, 25.0), (60.0, 40.0), (150.0, -10.0)])
def test_fixed_point_is_the_hand_iteration(problem, R_th, ambient):
    """T_w against a plain loop on the formula, and the energy at R(T_w) against the model's energy being
    linear in R: ∫U I dt gains (R − R_25) ∫I² dt, since the current does not depend on R (eq. 13)."""
    cold = so.evaluate(SEA, TASK, problem=problem).metrics
    hot = hot_winding(SEA, TASK, problem=problem, ambient_C=ambient, thermal_resistance=R_th)
    expected_T = hand_iteration(problem.R_ohm, cold["current_rms_A"], R_th, ambient)
    assert ALPHA_CU_PER_K * R_th * problem.R_ohm * cold["current_rms_A"]**2 < 0.8  # the loop has converged
    # the same fixed point two ways: only round-off apart
    assert hot.winding_temp_C == pytest.approx(expected_T, rel=1e-12, abs=1e-12)
    R_hot = problem.R_ohm * (1 + 0.0039 * (expected_T - 25.0))
    assert hot.R_ohm == pytest.approx(R_hot, rel=1e-12)
    expected_E = cold["energy_elec_J"] + (R_hot - problem.R_ohm) * cold["current_rms_A"]**2 * TASK.period_s
    # sums over 256 samples: round-off only (measured 1e-15)
    assert hot.metrics["energy_elec_J"] == pytest.approx(expected_E, rel=1e-12)
    assert hot.iterations == 1 and not hot.runaway
    assert (hot.winding_temp_C < 25.0) == (ambient < 0)  # the −10 °C case has R < R_25


def test_at_25_C_without_thermal_resistance_it_is_todays_energy(problem):
    """R_th = 0 at 25 °C: T_w = 25 °C, R = R_25, and every metric exactly today's."""
    for design in (SEA, so.Design("rigid"), so.Design.from_values("pea", k_p=3.0, theta_nl_rad=1.0)):
        today = so.evaluate(design, TASK, problem=problem).metrics
        hot = hot_winding(design, TASK, problem=problem, ambient_C=25.0, thermal_resistance=0.0)
        assert hot.winding_temp_C == 25.0 and hot.R_ohm == problem.R_ohm
        assert hot.metrics == today
        warm = hot_winding(design, TASK, problem=problem, ambient_C=25.0, thermal_resistance=R_WH + R_HA)
        assert warm.metrics["energy_elec_J"] > today["energy_elec_J"]  # the comparison can fail


def test_runaway_is_flagged(problem):
    """α R_th R_25 I² ≥ 1: no fixed point; T_w = inf, no metrics, JSON null."""
    current = so.evaluate(SEA, TASK, problem=problem).metrics["current_rms_A"]
    R_th = 1.01 / (ALPHA_CU_PER_K * problem.R_ohm * current**2)
    hot = hot_winding(SEA, TASK, problem=problem, thermal_resistance=R_th)
    assert hot.runaway and hot.winding_temp_C == math.inf and hot.metrics is None and hot.R_ohm is None
    out = json.loads(json.dumps(hot.to_dict(), allow_nan=False))
    assert out["winding_temp_C"] is None and out["runaway"] is True
    below = hot_winding(SEA, TASK, problem=problem, thermal_resistance=0.99 * R_th / 1.01)
    assert not below.runaway and below.winding_temp_C > 1000  # just below: hot, but steady


def test_resistance_law():
    assert resistance_ohm(2.0, 25.0) == 2.0
    assert resistance_ohm(2.0, 125.0) == pytest.approx(2.0 * 1.39, rel=1e-15)


def test_problem_thermal_keys(tmp_path):
    """The optional [motor] keys: read, checked, and absent as None."""
    p = so.load_problem(thermal_file(tmp_path))
    assert (p.R_wh_K_W, p.R_ha_K_W) == (R_WH, R_HA)
    assert so.load_problem(thermal_file(tmp_path, ())).R_wh_K_W is None  # optional: absent is None
    assert (so.load_problem().R_wh_K_W, so.load_problem().R_ha_K_W) == (2.1, 6.98)  # the catalogue's DCX 35 L
    bad = thermal_file(tmp_path, (f"{THERMAL_KEYS[0]} = -2.1",))
    with pytest.raises(so.SpringOptError, match=f"hot.toml: motor.{THERMAL_KEYS[0]}: must be positive"):
        so.load_problem(bad)
    with pytest.raises(so.SpringOptError, match="R_ha_K_W: must be positive"):
        p.replace(R_ha_K_W=0.0)


def test_problem_parameters_keep_old_maps_resumable(tmp_path):
    """A map's stored problem (map.json) has no file path and no thermal keys unless given: a map made
    before they existed, or from another path to the same file, is the same problem on --resume."""
    default = so.load_problem()
    assert default.source == "beckerle2017.toml" and default.source not in str(default)
    without = so.load_problem(thermal_file(tmp_path, ()))  # a problem file made before the keys existed
    assert set(without.parameters()) == {f for f in so.Problem.__dataclass_fields__} - {"source", "R_wh_K_W", "R_ha_K_W"}
    assert default.parameters()["R_wh_K_W"] == 2.1  # the default problem gives the catalogue's since 2026-12
    assert so.load_problem(thermal_file(tmp_path)).parameters()["R_wh_K_W"] == R_WH


def test_design_thermal_api(tmp_path):
    """design(thermal=True): each design at its fixed point; a runaway one infeasible."""
    p = so.load_problem(thermal_file(tmp_path))
    study = so.design(TASK, problem=p, topologies=("sea", "rigid"), thermal=True, ambient_C=40.0)
    for t, d in study.designs.items():
        hot = study.hot[t]
        expected = hand_iteration(p.R_ohm, d.metrics["current_rms_A"], R_WH + R_HA, 40.0)
        assert hot.winding_temp_C == pytest.approx(expected, rel=1e-12)  # round-off apart
        assert hot.metrics["energy_elec_J"] > d.fun                      # hotter than 25 °C: more copper loss
    assert study.best == "sea"
    runaway = so.design(TASK, problem=p.replace(R_wh_K_W=1e4), topologies=("rigid",), thermal=True)
    assert runaway.hot["rigid"].runaway and runaway.designs["rigid"].violations == (RUNAWAY,)
    assert runaway.best is None


def test_design_thermal_refused_without_the_keys(tmp_path):
    with pytest.raises(so.SpringOptError, match=f"hot.toml: .*missing \\[motor\\] {THERMAL_KEYS[0]} and "
                                                f"\\[motor\\] {THERMAL_KEYS[1]}"):
        so.design(TASK, problem=thermal_file(tmp_path, ()), thermal=True)
    one = thermal_file(tmp_path, (f"{THERMAL_KEYS[0]} = 2.1",))
    with pytest.raises(so.SpringOptError, match=f"hot.toml: .*missing \\[motor\\] {THERMAL_KEYS[1]}$"):
        so.design(TASK, problem=one, thermal=True)


# --- CLI ---------------------------------------------------------------------------------------------

def test_cli_design_thermal_json_and_text(tmp_path):
    path = thermal_file(tmp_path)
    result = run(["design", *TASK_ARGS, "--topology", "sea", "--problem", str(path), "--thermal", "--ambient", "40",
                  "--json"])
    assert result.exit_code == 0, result.stderr
    (d,) = json.loads(result.stdout)["designs"]
    hot = d["hot_winding"]
    assert hot["ambient_C"] == 40.0 and hot["thermal_resistance_K_W"] == pytest.approx(R_WH + R_HA, rel=1e-15)
    expected = hand_iteration(1.76, d["metrics"]["current_rms_A"], R_WH + R_HA, 40.0)
    assert hot["winding_temp_C"] == pytest.approx(expected, rel=1e-12)
    assert hot["metrics"]["energy_elec_J"] > d["metrics"]["energy_elec_J"]
    text = run(["design", *TASK_ARGS, "--topology", "sea", "--problem", str(path), "--thermal"])
    assert text.exit_code == 0, text.stderr
    assert "energy_elec_J hot" in text.stdout and "winding °C" in text.stdout and "uses 25 °C" in text.stdout
    plain = run(["design", *TASK_ARGS, "--topology", "sea", "--problem", str(path), "--json"])
    assert "hot_winding" not in json.loads(plain.stdout)["designs"][0]  # only when asked


@pytest.mark.parametrize("args, words", [
    (["--thermal", "--problem", "WITHOUT"], f"hot.toml: the hot winding needs the motor's thermal resistances: "
                                            f"missing [motor] {THERMAL_KEYS[0]} and [motor] {THERMAL_KEYS[1]}"),
    (["--ambient", "40"], "--ambient is the ambient temperature of --thermal"),
    (["--thermal", "--tasks", "knee_tasks"], "--thermal rates one task's designs: not with --tasks"),
])
def test_cli_design_thermal_refusals(args, words, tmp_path):
    args = [str(thermal_file(tmp_path, ())) if a == "WITHOUT" else a for a in args]  # a problem without the keys
    result = run(["design", *(TASK_ARGS if "--tasks" not in args else []), *args])
    assert_one_error_line(result)
    assert words in result.stderr


def test_cli_design_thermal_bad_ambient(tmp_path):
    result = run(["design", *TASK_ARGS, "--problem", str(thermal_file(tmp_path)), "--thermal", "--ambient", "-300"])
    assert_one_error_line(result)
    assert "--ambient -300: a temperature must lie in -273.15 to 1000 °C" in result.stderr


def test_select_reports_the_hot_energy(tmp_path):
    """select: the winding temperature is the fixed point; the hot energy beside the 25 °C one, in the
    JSON, the table and the CSV."""
    folder = write_catalogue(tmp_path / "c")
    selection = so.select(TASK, catalogue=folder, topologies=("sea", "rigid"), top=2, ambient_C=40.0)
    for entry in selection.ranked:
        expected = hand_iteration(1.76, entry.result.metrics["current_rms_A"], R_WH + R_HA, 40.0)
        assert entry.ratings["winding_temp_C"] == pytest.approx(expected, rel=1e-12)
        assert entry.hot.winding_temp_C == entry.ratings["winding_temp_C"]
        R_hot = 1.76 * (1 + 0.0039 * (expected - 25.0))
        gain = (R_hot - 1.76) * entry.result.metrics["current_rms_A"]**2 * TASK.period_s
        assert entry.fun_hot == pytest.approx(entry.result.fun + gain, rel=1e-12)
        assert entry.to_dict()["fun_hot"] == entry.fun_hot
    csv_path = tmp_path / "rank.csv"
    result = run(["select", *TASK_ARGS, "--catalogue", str(folder), "--topology", "sea", "--workers", "1", "--csv",
                  str(csv_path)])
    assert result.exit_code == 0, result.stderr
    assert "at T_w" in result.stdout and "energy_elec_J_hot" in csv_path.read_text(encoding="utf-8").splitlines()[0]
    out = json.loads(run(["select", *TASK_ARGS, "--catalogue", str(folder), "--topology", "sea", "--workers", "1",
                          "--json"]).stdout)
    entry = out["ranked"][0]
    assert entry["hot_winding"]["winding_temp_C"] == entry["ratings"]["winding_temp_C"]
    assert entry["fun_hot"] == entry["hot_winding"]["metrics"]["energy_elec_J"] > entry["fun"]


def test_select_runaway_stays_infeasible(tmp_path):
    """A motor that cannot shed its copper loss: the winding runs away, the pair breaks its rating, and
    the entry reports no hot energy."""
    hot_motor = MOTOR_ROW.replace(",2.1,6.98,", ",2000,6980,")  # R_wh, R_ha 1000× the DCX 35 L's
    folder = write_catalogue(tmp_path / "c", motors=(hot_motor,))
    selection = so.select(TASK, catalogue=folder, topologies=("sea",), top=1, show_infeasible=True)
    (entry,) = selection.ranked
    assert entry.hot.runaway and entry.ratings["winding_temp_C"] == math.inf and entry.fun_hot is None
    assert not entry.feasible and any(v.startswith("winding_temperature runaway") for v in entry.violations)
    assert entry.to_dict()["hot_winding"]["winding_temp_C"] is None
