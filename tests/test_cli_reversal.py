"""The model reading of the link reversals at the CLI: --sea-reversal, the file key, JSON and text."""

import json
import math

import pytest
from cli_runner import assert_one_error_line, run

import spring_opt as so
from spring_opt.cli.main import cli
from spring_opt.model.problem import shipped_file

SEA_ARGS = ["--topology", "sea", "--ks", "4", "--offset", "0", "--freq", "7"]


def commands_with_problem():
    return [name for name, command in cli.commands.items()
            if any(p.name == "problem_file" for p in command.params)]


def test_every_command_with_problem_takes_sea_reversal():
    names = commands_with_problem()
    assert {"evaluate", "design", "map", "threshold", "simulate", "sensitivity", "reproduce"} <= set(names)
    for name in names:
        option = next(p for p in cli.commands[name].params if p.name == "sea_reversal")
        assert list(option.type.choices) == ["quasi_static", "paper"]


@pytest.mark.parametrize("reading", ["quasi_static", "paper"])
def test_evaluate_json_states_the_reading(reading):
    result = run(["evaluate", *SEA_ARGS, "--sea-reversal", reading, "--json"])
    assert result.exit_code == 0, result.stderr
    out = json.loads(result.stdout)
    assert out["model"] == {"sea_reversal": reading}
    problem = so.load_problem().replace(sea_reversal=reading)
    expected = so.evaluate(so.Design("sea", k_s=4.0), so.Trajectory.sinusoid(0, math.radians(15), 7.0), problem=problem)
    assert out["metrics"] == pytest.approx(expected.metrics, rel=1e-15)


def test_text_names_a_reading_that_is_not_the_default():
    default = run(["evaluate", *SEA_ARGS]).stdout.splitlines()
    paper = run(["evaluate", *SEA_ARGS, "--sea-reversal", "paper"]).stdout.splitlines()
    assert "sea_reversal" not in default[0]
    assert "sea_reversal = paper" in paper[0]


@pytest.mark.parametrize("topology, args, shown", [
    ("sea", ["--ks", "4"], True), ("spea", ["--ks", "4", "--kp", "3", "--theta-nl", "20"], True),
    ("pea", ["--kp", "6", "--theta-nl", "17.3"], False), ("rigid", [], False)])
def test_evaluate_shows_the_reversal_energy_line(topology, args, shown):
    result = run(["evaluate", "--topology", topology, *args, "--offset", "10", "--freq", "7"])
    lines = [line for line in result.stdout.splitlines() if "link reversals" in line]
    assert len(lines) == (1 if shown else 0)
    if shown:
        value = float(lines[0].split()[-2])
        design = so.Design.from_values(topology, k_p=float(args[3]) if topology == "spea" else None,
                                       theta_nl_rad=math.radians(20) if topology == "spea" else None,
                                       k_s=4.0)
        task = so.Trajectory.sinusoid(math.radians(10), math.radians(15), 7.0)
        assert value == pytest.approx(so.evaluate(design, task).metrics["energy_reversal_J"], rel=1e-3)  # 4 digits


def test_flag_overrides_the_file(tmp_path):
    text = shipped_file("beckerle2017.toml").read_text("utf-8")
    path = tmp_path / "paper.toml"
    path.write_text(text.replace('sea_reversal = "quasi_static"', 'sea_reversal = "paper"'), encoding="utf-8")
    from_file = json.loads(run(["evaluate", *SEA_ARGS, "--problem", str(path), "--json"]).stdout)
    overridden = json.loads(run(["evaluate", *SEA_ARGS, "--problem", str(path), "--sea-reversal",
                                 "quasi_static", "--json"]).stdout)
    assert from_file["model"] == {"sea_reversal": "paper"}
    # the two readings' energies at k_s = 4 N·m/rad, 0°, 7 rad/s (catalogue no-load values since 2026-12;
    # 0.19803 and 0.37209 J with the earlier estimates), to the 5 digits README quotes
    assert from_file["metrics"]["energy_elec_J"] == pytest.approx(0.19722, abs=5e-6)  # the paper reading
    assert overridden["model"] == {"sea_reversal": "quasi_static"}
    assert overridden["metrics"]["energy_elec_J"] == pytest.approx(0.37128, abs=5e-6)


def test_design_json_states_the_reading():
    result = run(["design", "--offset", "30", "--freq", "6", "--topology", "sea", "--json"])
    assert result.exit_code == 0, result.stderr
    assert json.loads(result.stdout)["model"] == {"sea_reversal": "quasi_static"}


def test_natural_json_states_the_reading():
    out = json.loads(run(["natural", "--offset", "10", "--sea-reversal", "paper", "--json"]).stdout)
    assert out["model"] == {"sea_reversal": "paper"}


def test_unknown_reading_on_the_flag_is_one_line():
    result = run(["evaluate", *SEA_ARGS, "--sea-reversal", "exact"])
    assert_one_error_line(result)
    assert result.exit_code == 2
    assert "quasi_static" in result.stderr and "paper" in result.stderr and "--sea-reversal" in result.stderr


def test_unknown_reading_in_the_file_is_one_line(tmp_path):
    text = shipped_file("beckerle2017.toml").read_text("utf-8")
    path = tmp_path / "bad.toml"
    path.write_text(text.replace('sea_reversal = "quasi_static"', 'sea_reversal = "exact"'), encoding="utf-8")
    result = run(["evaluate", *SEA_ARGS, "--problem", str(path)])
    assert_one_error_line(result)
    assert result.exit_code == 2
    assert str(path) in result.stderr and "model.sea_reversal" in result.stderr
    assert "quasi_static, paper" in result.stderr
