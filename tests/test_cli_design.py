"""`spring-opt design` through click's runner (and once as the installed console script)."""

import json
import math
import re
import shutil
import subprocess
import sys
from pathlib import Path

import pytest
from cli_runner import assert_one_error_line, run

import spring_opt as so
from spring_opt.optimise.design import design
from spring_opt.optimise.objectives import OBJECTIVES

TASK_ARGS = ["design", "--offset", "30", "--freq", "6"]
TASK = so.Trajectory.sinusoid(math.radians(30), math.radians(15), 6.0)
DESIGN_KEYS = {"pea": {"k_p", "theta_nl_deg"}, "sea": {"k_s"}, "spea": {"k_s", "k_p", "theta_nl_deg"},
               "rigid": set()}




def run_json(args) -> dict:
    result = run([*args, "--json"])
    assert result.exit_code == 0, result.stderr
    assert result.stderr == ""
    return json.loads(result.stdout)  # exactly one JSON object, nothing else on stdout


def by_topology(out: dict) -> dict:
    return {d["topology"]: d for d in out["designs"]}


@pytest.fixture(scope="module")
def study():
    """The API's answer for the CLI's default task (all four topologies)."""
    return design(TASK)


@pytest.fixture(scope="module")
def default_json():
    return run_json(TASK_ARGS)


@pytest.fixture(scope="module")
def default_text():
    result = run(TASK_ARGS)
    assert result.exit_code == 0, result.stderr
    assert result.stderr == ""
    return result.stdout


# --- the default task ----------------------------------------------------------------------------------

def test_json_keys_and_one_design_per_topology(default_json):
    out = default_json
    assert {"task", "problem", "objective", "designs", "best"} <= set(out)
    assert out["task"] == {"offset_deg": 30.0, "amplitude_deg": 15.0, "freq_rad_s": 6.0}
    assert out["problem"] == "beckerle2017"
    assert out["objective"] == "energy_elec"
    assert [d["topology"] for d in out["designs"]] == ["pea", "sea", "spea", "rigid"]
    for d in out["designs"]:
        assert {"topology", "design", "metrics", "solver"} <= set(d)
        assert set(d["design"]) - {"preload_Nm"} == DESIGN_KEYS[d["topology"]]
        assert {"status", "iterations", "wall_s"} <= set(d["solver"])
        assert isinstance(d["solver"]["iterations"], int) and d["solver"]["wall_s"] >= 0
        assert d["solver"]["status"] == ("fixed" if d["topology"] == "rigid" else "optimal")
        assert {"energy_elec_J", "current_peak_A", "voltage_peak_V"} <= set(d["metrics"])
    assert out["best"] in {"pea", "sea", "spea", "rigid"}


def test_json_matches_the_api(default_json, study):
    out = by_topology(default_json)
    assert default_json["best"] == study.best
    for name, d in study.designs.items():
        # the same deterministic optimiser on the same input in the same process: equal to round-off
        assert out[name]["metrics"]["energy_elec_J"] == pytest.approx(d.fun, rel=1e-9)
        assert out[name]["design"] == pytest.approx(d.design.to_dict(), rel=1e-9)
    best = min((d for d in default_json["designs"]), key=lambda d: d["metrics"]["energy_elec_J"])
    assert default_json["best"] == best["topology"]


def test_text_rows_rules_and_best_sentence(default_text, study):
    lines = default_text.splitlines()
    assert lines[0].startswith("Optimal designs on beckerle2017: offset 30 deg, amplitude 15 deg, 6 rad/s")
    assert lines[0].endswith("minimising energy_elec_J")
    assert lines[1].split()[:2] == ["topology", "design"]
    rows = {}
    for line in lines[2:-1]:
        if line.startswith(("theta_nl at a bound:", "On a bound:")):  # a bound's note (test_on_bound.py)
            continue
        name = re.match(r"(\w+(?: \(paper rule\))?)\s{2,}", line)
        assert name, line
        rows[name.group(1)] = line
    assert list(rows) == ["pea", "sea", "spea", "rigid", "pea (paper rule)", "sea (paper rule)"]
    for name, d in study.designs.items():
        assert f"  {d.fun:.5g}  " in rows[name]  # the energy column, as printed (5 digits)
        assert ("fixed" if name == "rigid" else "optimal") in rows[name]
    assert "k_p 3.3" in rows["pea"] and "theta_nl" in rows["pea"] and "N·m/rad" in rows["pea"]
    assert "w_a " in rows["sea"] and "w_rs " in rows["pea"]  # natural frequencies
    assert "100.0" in rows["rigid"]  # % of rigid
    best = lines[-1]
    assert best.startswith(f"Best: {study.best.upper()} (")
    assert best.endswith("."), best
    assert " J per period" in best


# --- options ---------------------------------------------------------------------------------------------

def test_topology_list():
    out = run_json([*TASK_ARGS, "--topology", "pea,sea"])
    assert [d["topology"] for d in out["designs"]] == ["pea", "sea"]
    assert out["best"] in {"pea", "sea"}
    assert [r["rule"] for r in out["rules"]] == ["pea_rule", "sea_rule"]


def test_topology_list_text():
    result = run([*TASK_ARGS, "--topology", "sea,rigid"])
    assert result.exit_code == 0, result.stderr
    names = [line.split("  ")[0] for line in result.stdout.splitlines()[2:-1]]
    assert names == ["sea", "rigid", "sea (paper rule)"]  # the rules of the topologies asked for only


@pytest.mark.parametrize("args, topologies, expected", [
    (["--kp", "3"], "pea,spea", {"pea": {"k_p": 3.0}, "spea": {"k_p": 3.0}}),
    (["--ks", "2"], "sea,spea", {"sea": {"k_s": 2.0}, "spea": {"k_s": 2.0}}),
    (["--theta-nl", "60"], "pea", {"pea": {"theta_nl_deg": 60.0}}),
    (["--kp", "4", "--theta-nl", "50"], "pea", {"pea": {"k_p": 4.0, "theta_nl_deg": 50.0}}),
], ids=["kp", "ks", "theta-nl", "kp-and-theta-nl"])
def test_fixed_values(args, topologies, expected):
    out = by_topology(run_json([*TASK_ARGS, *args, "--topology", topologies]))
    for topology, values in expected.items():
        for key, value in values.items():
            assert out[topology]["design"][key] == pytest.approx(value, rel=1e-12)  # deg→rad→deg round trip


def test_ranges_bound_the_design_and_flag_it():
    # free optimum at this task: k_p 3.3 (PEA), k_s 1.95 (SEA); the ranges below exclude both
    out = by_topology(run_json([*TASK_ARGS, "--topology", "pea,sea", "--kp-range", "4:8", "--ks-range", "2.5:9"]))
    assert out["pea"]["design"]["k_p"] == pytest.approx(4.0, rel=1e-6)  # on the bound, to _on_bound's 1e-6
    assert "k_p at lower bound 4" in out["pea"]["on_bound"]
    assert out["sea"]["design"]["k_s"] == pytest.approx(2.5, rel=1e-6)
    assert "k_s at lower bound 2.5" in out["sea"]["on_bound"]


def test_ranges_text_status():
    result = run([*TASK_ARGS, "--topology", "sea", "--ks-range", "2.5:9"])
    assert result.exit_code == 0, result.stderr
    sea = next(line for line in result.stdout.splitlines() if line.startswith("sea  "))
    assert "k_s 2.5 N·m/rad" in sea and "k_s at lower bound 2.5" in sea


@pytest.mark.parametrize("objective", list(OBJECTIVES))
def test_objective(objective):
    metric = OBJECTIVES[objective].metric
    out = run_json([*TASK_ARGS, "--topology", "pea,sea", "--objective", objective])
    assert out["objective"] == objective
    values = {d["topology"]: d["metrics"][metric] for d in out["designs"]}
    assert out["best"] == min(values, key=values.get)
    text = run([*TASK_ARGS, "--topology", "sea", "--objective", objective]).stdout
    assert text.splitlines()[0].endswith(f"minimising {metric}")


def test_infeasible_limit_text():
    result = run([*TASK_ARGS, "--topology", "pea,sea", "--max-current", "0.01"])
    assert result.exit_code == 0, result.stderr
    rows = result.stdout.splitlines()
    assert all("INFEASIBLE: current_peak_A" in line for line in rows[2:-1])
    assert rows[-1] == "No topology meets the limits."


def test_plot_writes_png(tmp_path):
    path = tmp_path / "landscape.png"
    result = run([*TASK_ARGS, "--topology", "pea,sea", "--plot", str(path)])
    assert result.exit_code == 0, result.stderr
    assert path.stat().st_size > 1000
    assert path.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    assert result.stdout.splitlines()[-1] == f"Landscape written to {path}"


def test_plot_with_json_keeps_stdout_one_object(tmp_path):
    path = tmp_path / "landscape.png"
    out = run_json([*TASK_ARGS, "--topology", "sea", "--plot", str(path)])
    assert out["best"] == "sea"
    assert path.stat().st_size > 1000


# --- bad input -------------------------------------------------------------------------------------------

BAD_INPUTS = {
    "range-not-numbers": ["--kp-range", "a:b"],
    "range-reversed": ["--kp-range", "5:1"],
    "range-one-number": ["--ks-range", "5"],
    "range-three-numbers": ["--ks-range", "1:2:3"],
    "range-nan": ["--ks-range", "nan:5"],
    "ks-range-zero": ["--ks-range", "0:10"],
    "kp-range-negative": ["--kp-range", "-1:5"],
    "unknown-topology-in-list": ["--topology", "pea,vsa"],
    "empty-topology-list": ["--topology", ","],
    "unknown-objective": ["--objective", "energy"],
    "plot-missing-folder": ["--plot", "/nonexistent-folder/landscape.png"],
    "plot-txt": ["--plot", "PLOT_DIR/landscape.txt"],
    "negative-freq": ["--freq", "-6"],
    "zero-freq": ["--freq", "0"],
    "nan-freq": ["--freq", "nan"],
    "nan-offset": ["--offset", "nan"],
    "inf-amplitude": ["--amplitude", "inf"],
    "negative-amplitude": ["--amplitude", "-15"],
    "nan-kp": ["--kp", "nan"],
    "negative-kp": ["--kp", "-1"],
    "negative-ks": ["--ks", "-1"],
    "zero-ks": ["--ks", "0"],
    "inf-theta-nl": ["--theta-nl", "inf"],
    "zero-current-limit": ["--max-current", "0"],
    "nan-voltage-limit": ["--max-voltage", "nan"],
    "two-voltage-limits": ["--max-voltage", "12", "--within-supply"],
    "missing-problem-file": ["--problem", "/nonexistent/p.toml"],
}


@pytest.mark.parametrize("extra", list(BAD_INPUTS.values()), ids=list(BAD_INPUTS))
def test_bad_input_one_error_line(extra, tmp_path):
    extra = [a.replace("PLOT_DIR", str(tmp_path)) for a in extra]
    # later --offset/--freq/... win in click, so the bad value overrides the valid task
    result = run([*TASK_ARGS, *extra])
    assert_one_error_line(result)
    assert not list(tmp_path.iterdir())  # nothing written


@pytest.mark.parametrize("extra, words", [
    (["--kp-range", "a:b"], ["--kp-range", "'a:b'", "LO 'a' is not a number"]),
    (["--ks-range", "5:1"], ["--ks-range", "'5:1'"]),
    (["--topology", "pea,vsa"], ["'vsa'"]),
    (["--plot", "/nonexistent-folder/landscape.png"], ["does not exist"]),
    (["--plot", "landscape.txt"], [".png"]),
    (["--ks", "-1", "--topology", "sea"], ["--ks", "0.01 to 10000 N·m/rad"]),
], ids=["range-not-numbers", "range-reversed", "unknown-topology", "plot-folder", "plot-suffix", "negative-ks"])
def test_bad_input_message_names_the_problem(extra, words):
    message = run([*TASK_ARGS, *extra]).stderr
    for word in words:
        assert word in message, message


# --- the installed console script ------------------------------------------------------------------------

def console_script() -> str:
    """`spring-opt` of the environment running the tests (installed next to its python)."""
    beside = Path(sys.executable).parent / "spring-opt"
    found = str(beside) if beside.exists() else shutil.which("spring-opt")
    assert found, "spring-opt console script not installed (pip install . first)"
    return found


def test_console_script(tmp_path, study):
    completed = subprocess.run([console_script(), *TASK_ARGS, "--json"], cwd=tmp_path,
                               capture_output=True, text=True, timeout=120)
    assert completed.returncode == 0, completed.stderr
    out = json.loads(completed.stdout)
    assert out["best"] == study.best
    designs = by_topology(out)
    for name, d in study.designs.items():
        # another process, same deterministic optimiser and inputs: the same design to round-off
        assert designs[name]["metrics"]["energy_elec_J"] == pytest.approx(d.fun, rel=1e-9)

    bad = subprocess.run([console_script(), *TASK_ARGS, "--kp-range", "5:1"], cwd=tmp_path,
                         capture_output=True, text=True, timeout=120)
    assert bad.returncode != 0 and bad.stdout == ""
    assert bad.stderr.count("\n") == 1 and bad.stderr.startswith("error: ") and "Traceback" not in bad.stderr
