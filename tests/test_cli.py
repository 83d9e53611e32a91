"""The ``spring-opt`` command through click's runner (and once as the installed console script)."""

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
from spring_opt.model.problem import shipped_file

SEVEN_METRICS = {"energy_elec_J", "energy_elec_noregen_J", "energy_mech_J", "peak_mech_power_W",
                 "current_rms_A", "current_peak_A", "voltage_peak_V"}

DESIGN_ARGS = {
    "pea": (["--kp", "6", "--theta-nl", "17.3"], {"k_p", "theta_nl_deg"}),
    "sea": (["--ks", "4"], {"k_s"}),
    "spea": (["--ks", "4", "--kp", "3", "--theta-nl", "20"], {"k_s", "k_p", "theta_nl_deg"}),
    "rigid": ([], set()),
}
TASK_ARGS = ["--offset", "10", "--freq", "7"]




def api_design(topology):
    return {
        "pea": so.Design.from_values("pea", k_p=6.0, theta_nl_rad=math.radians(17.3)),
        "sea": so.Design.from_values("sea", k_s=4.0),
        "spea": so.Design.from_values("spea", k_s=4.0, k_p=3.0, theta_nl_rad=math.radians(20)),
        "rigid": so.Design.from_values("rigid"),
    }[topology]


TASK = so.Trajectory.sinusoid(math.radians(10), math.radians(15), 7.0)


# --- evaluate ----------------------------------------------------------------------------------------

@pytest.mark.parametrize("topology", list(DESIGN_ARGS))
def test_evaluate_json(topology):
    args, design_keys = DESIGN_ARGS[topology]
    result = run(["evaluate", "--topology", topology, *args, *TASK_ARGS, "--json"])
    assert result.exit_code == 0, result.stderr
    assert result.stderr == ""
    out = json.loads(result.stdout)  # exactly one JSON object, nothing else on stdout
    assert set(out) == {"topology", "design", "task", "problem", "model", "metrics"}
    assert out["topology"] == topology
    assert set(out["design"]) == design_keys
    assert out["task"] == {"offset_deg": 10.0, "amplitude_deg": 15.0, "freq_rad_s": 7.0}
    assert out["problem"] == "beckerle2017"
    assert SEVEN_METRICS <= set(out["metrics"])
    expected = so.evaluate(api_design(topology), TASK).metrics
    assert out["metrics"] == pytest.approx(expected, rel=1e-15)  # JSON floats round-trip exactly


def test_evaluate_json_design_values():
    out = json.loads(run(["evaluate", "--topology", "spea", *DESIGN_ARGS["spea"][0], *TASK_ARGS, "--json"]).stdout)
    assert out["design"] == pytest.approx({"k_s": 4.0, "k_p": 3.0, "theta_nl_deg": 20.0}, rel=1e-14)  # deg→rad→deg


@pytest.mark.parametrize("topology", list(DESIGN_ARGS))
def test_evaluate_text_table(topology):
    args, _ = DESIGN_ARGS[topology]
    result = run(["evaluate", "--topology", topology, *args, *TASK_ARGS])
    assert result.exit_code == 0, result.stderr
    lines = result.stdout.splitlines()
    assert lines[0].startswith(topology.upper())
    table = [re.fullmatch(r"(.+?)\s{2,}(\S+)  (\S+)", line) for line in lines[1:]]
    assert all(table), lines
    value_ends = {m.end(2) for m in table}
    assert len(value_ends) == 1  # values right-aligned in one column
    energy = so.evaluate(api_design(topology), TASK).metrics["energy_elec_J"]
    row = next(m for m in table if m.group(1).startswith("electrical energy (net"))
    assert row.group(2) == f"{energy:.4g}" and row.group(3) == "J"


def test_evaluate_default_amplitude_and_explicit_problem(tmp_path):
    path = tmp_path / "copy.toml"
    shipped = shipped_file("beckerle2017.toml")
    path.write_text(shipped.read_text(encoding="utf-8"), encoding="utf-8")
    a = json.loads(run(["evaluate", "--topology", "sea", "--ks", "4", *TASK_ARGS, "--json"]).stdout)
    b = json.loads(run(["evaluate", "--topology", "sea", "--ks", "4", *TASK_ARGS, "--amplitude", "15",
                        "--problem", str(path), "--json"]).stdout)
    assert a["metrics"] == b["metrics"]
    assert b["problem"] == "beckerle2017"


# --- natural -----------------------------------------------------------------------------------------

def test_natural_json_pea():
    result = run(["natural", "--kp", "6", "--offset", "10", "--json"])
    assert result.exit_code == 0, result.stderr
    out = json.loads(result.stdout)
    assert out["problem"] == "beckerle2017" and out["offset_deg"] == 10.0
    assert out["natural"] == so.natural_frequencies(math.radians(10), problem=so.load_problem(), k_p=6.0).to_dict()


def test_natural_json_sea_with_tuning():
    out = json.loads(run(["natural", "--ks", "4", "--offset", "0", "--freq", "7", "--json"]).stdout)
    assert out["natural"]["sea_antiresonance_rad_s"] == pytest.approx(7.303, abs=5e-4)  # 4 digits pinned
    assert out["natural"]["sea_resonance_1_printed_rad_s"] is not None
    assert set(out["tuning"]) == {"freq_rad_s", "k_p_system_resonance", "k_p_link_resonance",
                                  "k_s_antiresonance", "k_s_resonance"}


def test_natural_text():
    result = run(["natural", "--kp", "6", "--offset", "10"])
    assert result.exit_code == 0, result.stderr
    text = result.stdout
    assert re.search(r"omega_rs,PEA, eq\. \(5\)\s+5\.964\s+rad/s", text)
    assert re.search(r"omega_rl,PEA, eq\. \(6\)\s+8\.099\s+rad/s", text)
    assert re.search(r"theta_nl, eq\. \(7\)\s+17\.25\s+deg", text)
    sea = run(["natural", "--ks", "4", "--offset", "0"]).stdout
    assert "eq. 11 as printed" in sea and "two-inertia" in sea


# --- bad input ---------------------------------------------------------------------------------------

EVAL = ["evaluate", "--topology", "sea", "--ks", "4"]
PEA = ["evaluate", "--topology", "pea", "--kp", "6", "--theta-nl", "17.3"]
BAD_INPUTS = {
    "zero-frequency": [*EVAL, "--offset", "0", "--freq", "0"],
    "negative-frequency": [*EVAL, "--offset", "0", "--freq", "-7"],
    "negative-amplitude": [*EVAL, "--offset", "0", "--freq", "7", "--amplitude", "-5"],
    "nan-frequency": [*EVAL, "--offset", "0", "--freq", "nan"],
    "inf-frequency": [*EVAL, "--offset", "0", "--freq", "inf"],
    "nan-offset": [*EVAL, "--offset", "nan", "--freq", "7"],
    "inf-offset": [*EVAL, "--offset", "-inf", "--freq", "7"],
    "nan-amplitude": [*EVAL, "--offset", "0", "--freq", "7", "--amplitude", "nan"],
    "inf-amplitude": [*EVAL, "--offset", "0", "--freq", "7", "--amplitude", "inf"],
    "nan-ks": ["evaluate", "--topology", "sea", "--ks", "nan", "--offset", "0", "--freq", "7"],
    "inf-ks": ["evaluate", "--topology", "sea", "--ks", "inf", "--offset", "0", "--freq", "7"],
    "nan-kp": ["evaluate", "--topology", "pea", "--kp", "nan", "--theta-nl", "17", "--offset", "0", "--freq", "7"],
    "inf-kp": ["evaluate", "--topology", "pea", "--kp", "inf", "--theta-nl", "17", "--offset", "0", "--freq", "7"],
    "nan-theta-nl": ["evaluate", "--topology", "pea", "--kp", "6", "--theta-nl", "nan", "--offset", "0", "--freq", "7"],
    "negative-ks": ["evaluate", "--topology", "sea", "--ks", "-4", "--offset", "0", "--freq", "7"],
    "negative-kp": ["evaluate", "--topology", "pea", "--kp", "-6", "--theta-nl", "17", "--offset", "0", "--freq", "7"],
    "zero-ks": ["evaluate", "--topology", "sea", "--ks", "0", "--offset", "0", "--freq", "7"],
    "zero-ks-spea": ["evaluate", "--topology", "spea", "--ks", "0", "--kp", "6", "--theta-nl", "17",
                     "--offset", "0", "--freq", "7"],
    "unknown-topology": ["evaluate", "--topology", "vsa", "--offset", "0", "--freq", "7"],
    "missing-ks": ["evaluate", "--topology", "sea", "--offset", "0", "--freq", "7"],
    "missing-theta-nl": ["evaluate", "--topology", "pea", "--kp", "6", "--offset", "0", "--freq", "7"],
    "missing-kp": ["evaluate", "--topology", "pea", "--theta-nl", "17", "--offset", "0", "--freq", "7"],
    "missing-spea-ks": ["evaluate", "--topology", "spea", "--kp", "6", "--theta-nl", "17", "--offset", "0",
                        "--freq", "7"],
    "unwanted-ks": ["evaluate", "--topology", "rigid", "--ks", "4", "--offset", "0", "--freq", "7"],
    "missing-freq": [*EVAL, "--offset", "0"],
    "missing-offset": [*EVAL, "--freq", "7"],
    "not-a-number": [*EVAL, "--offset", "0", "--freq", "seven"],
    "unknown-option": [*EVAL, "--offset", "0", "--freq", "7", "--hz", "1"],
    "missing-problem-file": [*EVAL, "--offset", "0", "--freq", "7", "--problem", "/nonexistent/p.toml"],
    "unknown-problem-name": [*EVAL, "--offset", "0", "--freq", "7", "--problem", "nonesuch"],
    "natural-nan-offset": ["natural", "--ks", "4", "--offset", "nan"],
    "natural-zero-ks": ["natural", "--ks", "0", "--offset", "0"],
    "natural-negative-ks": ["natural", "--ks", "-1", "--offset", "0"],
    "natural-negative-kp": ["natural", "--kp", "-1", "--offset", "0"],
    "natural-inf-kp": ["natural", "--kp", "inf", "--offset", "0"],
    "natural-zero-freq": ["natural", "--ks", "4", "--offset", "0", "--freq", "0"],
    "natural-nan-freq": ["natural", "--ks", "4", "--offset", "0", "--freq", "nan"],
    "natural-nan-theta-nl": ["natural", "--kp", "4", "--theta-nl", "nan", "--offset", "0"],
    "natural-missing-offset": ["natural", "--ks", "4"],
    "unknown-command": ["optimise"],
}


@pytest.mark.parametrize("args", list(BAD_INPUTS.values()), ids=list(BAD_INPUTS))
def test_bad_input_one_error_line(args):
    assert_one_error_line(run(args))


@pytest.mark.parametrize("command", [[*EVAL, "--offset", "0", "--freq", "7"], ["natural", "--kp", "4", "--offset", "0"]])
@pytest.mark.parametrize("content", ["this is [not toml\n", "[load]\nmass_kg = 1.85\n", "[load]\nmass_kg = nan\n"],
                         ids=["not-toml", "incomplete", "nan"])
def test_broken_problem_file_one_error_line(tmp_path, command, content):
    path = tmp_path / "broken.toml"
    path.write_text(content, encoding="utf-8")
    result = run([*command, "--problem", str(path)])
    assert_one_error_line(result)
    assert str(path) in result.stderr


# --- the installed console script --------------------------------------------------------------------

def console_script() -> str:
    """`spring-opt` of the environment running the tests (installed next to its python)."""
    beside = Path(sys.executable).parent / "spring-opt"
    found = str(beside) if beside.exists() else shutil.which("spring-opt")
    assert found, "spring-opt console script not installed (pip install . first)"
    return found


def test_console_script_from_another_directory(tmp_path):
    completed = subprocess.run(
        [console_script(), "evaluate", "--topology", "sea", "--ks", "4", "--offset", "0", "--freq", "7", "--json"],
        cwd=tmp_path, capture_output=True, text=True, timeout=60)
    assert completed.returncode == 0, completed.stderr
    out = json.loads(completed.stdout)
    expected = so.evaluate(so.Design.from_values("sea", k_s=4.0), so.Trajectory.sinusoid(0.0, math.radians(15), 7.0))
    assert out["metrics"] == pytest.approx(expected.metrics, rel=1e-15)  # same model; JSON floats round-trip exactly

    bad = subprocess.run([console_script(), "evaluate", "--topology", "sea", "--ks", "0", "--offset", "0",
                          "--freq", "7"], cwd=tmp_path, capture_output=True, text=True, timeout=60)
    assert bad.returncode != 0 and bad.stdout == ""
    assert bad.stderr.count("\n") == 1 and bad.stderr.startswith("error: ") and "Traceback" not in bad.stderr


def test_objective_option_is_one_declaration():
    """--objective, declared once (cli.options.objective_option): on the five commands that optimise
    or compare, the same choices (OBJECTIVES, in order) and default; only the help says what it is for."""
    from spring_opt.cli.main import cli
    from spring_opt.optimise.objectives import OBJECTIVES

    helps = set()
    for name in ("design", "map", "threshold", "sensitivity", "select"):
        (option,) = [p for p in cli.commands[name].params if p.name == "objective"]
        assert list(option.type.choices) == list(OBJECTIVES), name  # exact: the one list of objectives
        assert option.default == "energy_elec" and option.show_default, name  # exact: the one default
        helps.add(option.help)
    assert len(helps) == 5  # each command's own help kept (the --help text was compared before and after)
    assert not [n for n, c in cli.commands.items() if n not in ("design", "map", "threshold", "sensitivity", "select")
                and any(p.name == "objective" for p in c.params)]  # exact: no other command takes it
