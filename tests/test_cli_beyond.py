"""The options beyond the paper's sinusoid: --trajectory, --tasks, --gear-range, the new limits, `sensitivity`.

Each compares the command with the Python API or with an independent way to the same answer (a sampled
sinusoid against the analytic one), and checks that bad input is one error line.
"""

import json
import math
import re

import numpy as np
import pytest
from cli_runner import assert_one_error_line, run

import spring_opt as so
from spring_opt.optimise.design import Bounds
from spring_opt.optimise.sensitivity import off_design
from spring_opt.optimise.taskset_design import design_task_set
from spring_opt.tasks.taskset import load_task_set

PROBLEM = so.load_problem()
SINE = ["--offset", "30", "--amplitude", "15", "--freq", "6"]


def run_json(args) -> dict:
    result = run([*args, "--json"])
    assert result.exit_code == 0, result.stderr
    return json.loads(result.stdout)


def energies(out: dict) -> dict:
    return {d["topology"]: d["metrics"]["energy_elec_J"] for d in out["designs"]}


@pytest.fixture(scope="module")
def sampled_sine(tmp_path_factory):
    """The task 30° + 15° sin(6 t) sampled at 100 Hz over two periods, to 4 decimals of a degree."""
    path = tmp_path_factory.mktemp("traj") / "sine.csv"
    t = np.arange(0.0, 2 * 2 * math.pi / 6.0, 0.01)
    rows = ["time_s,angle_deg"] + [f"{ti:.4f},{30 + 15 * math.sin(6 * ti):.4f}" for ti in t]
    path.write_text("\n".join(rows) + "\n")
    return path


def test_sampled_sinusoid_designs_as_the_sinusoid(sampled_sine):
    # a sampled sinusoid in CSV gives the same result as the flags, to 0.5 %
    # (the fit recovers ω from the samples, its residual is the 1e-4° rounding)
    from_csv = run_json(["design", "--trajectory", str(sampled_sine), "--topology", "pea,sea,rigid"])
    from_flags = run_json(["design", *SINE, "--topology", "pea,sea,rigid"])
    assert from_csv["trajectory_fit"]["harmonics"] == 1
    assert from_csv["trajectory_fit"]["freq_rad_s"] == pytest.approx(6.0, rel=1e-5)
    for t, e in energies(from_flags).items():
        assert energies(from_csv)[t] == pytest.approx(e, rel=5e-3)
    assert from_csv["best"] == from_flags["best"]


def test_evaluate_trajectory_equals_the_api():
    out = run_json(["evaluate", "--topology", "pea", "--kp", "4", "--theta-nl", "20", "--trajectory", "two_harmonics"])
    from spring_opt.tasks.trajectory_fit import load_trajectory_file

    task = load_trajectory_file("two_harmonics").trajectory
    api = so.evaluate(so.Design("pea", k_p=4.0, theta_nl_rad=math.radians(20)), task, problem=PROBLEM)
    assert out["metrics"] == pytest.approx(api.metrics, rel=1e-12)
    assert out["trajectory_fit"]["form"] == "coefficients"


def test_evaluate_trajectory_text_names_the_file():
    result = run(["evaluate", "--topology", "rigid", "--trajectory", "gait_knee"])
    assert result.exit_code == 0, result.stderr
    assert "trajectory gait_knee.csv: 7 harmonics" in result.stdout.splitlines()[0]


def test_design_tasks_equals_the_api(tmp_path):
    path = tmp_path / "two.toml"
    path.write_text('name = "two"\n'
                    '[[task]]\nname = "walk"\nweight = 3\n'
                    '[task.trajectory]\noffset_deg = 30\namplitude_deg = 15\nfreq_rad_s = 6\n'
                    '[[task]]\nname = "run"\nweight = 1\n'
                    '[task.trajectory]\noffset_deg = 10\namplitude_deg = 15\nfreq_rad_s = 9\n')
    out = run_json(["design", "--tasks", str(path), "--topology", "pea,sea"])
    api = design_task_set(load_task_set(path), problem=PROBLEM, topologies=("pea", "sea"))
    assert out["best"] == api.best
    for d in out["designs"]:
        assert d["value"] == pytest.approx(api.designs[d["topology"]].fun, rel=1e-9)
        assert [t["name"] for t in d["tasks"]] == ["walk", "run"]
        assert [t["weight"] for t in d["tasks"]] == [0.75, 0.25]
    text = run(["design", "--tasks", str(path), "--topology", "pea,sea"]).stdout
    assert "walk (weight 0.75)" in text and text.splitlines()[-1].startswith("Best over the set:")


def test_design_gear_range_json():
    out = run_json(["design", *SINE, "--topology", "sea", "--gear-range", "30:300"])
    d = out["designs"][0]
    api = so.design(so.Trajectory.sinusoid(math.radians(30), math.radians(15), 6.0), problem=PROBLEM, topologies=("sea",),
                    bounds=Bounds(gear_ratio=(30.0, 300.0))).designs["sea"]
    assert d["gear_ratio"] == pytest.approx(api.gear_ratio, rel=1e-9)
    assert len(d["gear_scan"]) >= 7


def test_design_new_limits_text():
    result = run(["design", *SINE, "--topology", "pea", "--max-motor-speed", "100"])
    assert result.exit_code == 0
    assert "INFEASIBLE: motor_speed_peak_rad_s 177 rad/s > limit 100 rad/s" in result.stdout


def test_map_trajectory_cells_are_the_scaled_shape(tmp_path):
    from spring_opt.maps.topology_map import cell_task
    from spring_opt.tasks.trajectory_fit import load_trajectory_file

    result = run(["map", "--offset", "10:20:10", "--freq", "6", "--amplitude", "12", "--trajectory", "two_harmonics",
                  "--topology", "sea", "--out", str(tmp_path), "--workers", "1", "--quiet"])
    assert result.exit_code == 0, result.stderr
    meta = json.loads((tmp_path / "map.json").read_text())
    shape = load_trajectory_file("two_harmonics").trajectory
    assert meta["task_shape"] == shape.to_dict()
    rows = (tmp_path / "map.csv").read_text().splitlines()[1:]
    for row, offset in zip(rows, (10.0, 20.0), strict=True):
        task = cell_task(shape, math.radians(offset), math.radians(12.0), 6.0)
        assert math.degrees(task.mean_rad) == pytest.approx(offset) and math.degrees(task.amplitude_rad) == pytest.approx(12.0)
        value = float(row.split(",")[3])
        # the second cell continues from the first (predictor–corrector, docs/map.md): its polish may stop a
        # step of the SEA's notch from design()'s own (8.3e-6 at 20°, measured; the maps promise 1e-3)
        assert value == pytest.approx(so.design(task, problem=PROBLEM, topologies=("sea",)).designs["sea"].fun, rel=2e-5)


def test_sensitivity_json_equals_the_api():
    out = run_json(["sensitivity", "--topology", "sea", "--ks", "2", *SINE, "--freq-drift", "-10:10:10",
                    "--offset-drift", "-5:5:5"])
    task = so.Trajectory.sinusoid(math.radians(30), math.radians(15), 6.0)
    api = off_design(so.Design("sea", k_s=2.0), task, problem=PROBLEM, freq_drift_rel=[-0.1, 0.0, 0.1],
                     offset_drift_rad=np.radians([-5.0, 0.0, 5.0]))
    assert np.array(out["value"]) == pytest.approx(api.value, rel=1e-12)
    assert out["design_value"] == pytest.approx(api.design_value, rel=1e-12)


def test_sensitivity_optimal_text(tmp_path):
    plot = tmp_path / "s.png"
    result = run(["sensitivity", "--topology", "pea", "--optimal", *SINE, "--freq-drift", "-10:10:10",
                  "--offset-drift", "0", "--plot", str(plot)])
    assert result.exit_code == 0, result.stderr
    # the optimal PEA's valley is flat along eq. (7): the polish (steps down to 1e-3, docs/design.md)
    # leaves k_p within a per cent and θ_nl within 0.5° (measured 3.305/66.95 and 3.314/66.86; 1e-5 in energy)
    found = re.match(r"PEA \(k_p (\d+\.\d+) N·m/rad, theta_nl (\d+\.\d+) deg\)", result.stdout)
    assert found, result.stdout
    assert float(found[1]) == pytest.approx(3.31, rel=1e-2) and float(found[2]) == pytest.approx(66.9, abs=0.5)
    assert "within +10 % of the design point" in result.stdout and plot.stat().st_size > 0


@pytest.mark.parametrize("args, phrase", [
    (["evaluate", "--topology", "rigid", "--trajectory", "gait_knee", "--offset", "3"], "give either --trajectory or --offset"),
    (["evaluate", "--topology", "rigid", "--offset", "3"], "a sinusoidal task needs --freq"),
    (["evaluate", "--topology", "rigid"], "give the task"),
    (["evaluate", "--topology", "rigid", *SINE, "--period", "1"], "--period and --harmonics apply to --trajectory"),
    (["evaluate", "--topology", "rigid", "--trajectory", "nosuch"], "no trajectory file or built-in trajectory named 'nosuch'"),
    (["evaluate", "--topology", "rigid", "--trajectory", "x.txt"], "unknown trajectory file type '.txt'"),
    (["design", "--tasks", "knee_tasks", *SINE], "give either --tasks or one task"),
    (["design", "--tasks", "knee_tasks", "--plot", "x.png"], "--plot draws one task's landscape"),
    (["design", "--tasks", "nosuch"], "no task-set file or built-in task set named 'nosuch'"),
    (["design", *SINE, "--gear-range", "0:10"], "--gear-range must be positive"),
    (["design", *SINE, "--gear-range", "10"], "--gear-range '10': give LO:HI"),
    (["design", *SINE, "--max-spring-deflection", "-3"], "--max-spring-deflection must be positive and finite"),
    (["design", *SINE, "--max-motor-speed", "nan"], "--max-motor-speed must be positive and finite"),
    (["sensitivity", "--topology", "pea", "--optimal", "--kp", "3", *SINE], "give either --optimal or the design values"),
    (["sensitivity", "--topology", "pea", "--kp", "3", *SINE], "topology pea needs theta_nl"),
    (["sensitivity", "--topology", "sea", "--ks", "3", *SINE, "--freq-drift", "-120:0:10"],
     "--freq-drift -120:0:10 takes the frequency to -1.2 rad/s"),
    (["map", "--offset", "0", "--freq", "6", "--out", "x", "--period", "1"], "--period and --harmonics apply to --trajectory"),
])
def test_bad_input_one_error_line(args, phrase):
    result = run(args)
    assert_one_error_line(result)
    assert phrase in result.stderr, result.stderr


def test_bad_csv_one_error_line(tmp_path):
    path = tmp_path / "bad.csv"
    path.write_text("time_s,angle_deg\n0,1\n0.1,abc\n")
    result = run(["design", "--trajectory", str(path)])
    assert_one_error_line(result)
    assert f"{path}: line 3: angle_deg 'abc' is not a number" in result.stderr


def test_bad_task_set_one_error_line(tmp_path):
    path = tmp_path / "bad.toml"
    path.write_text('[[task]]\nname = "a"\nweight = 0\n[task.trajectory]\noffset_deg = 1\namplitude_deg = 1\nfreq_rad_s = 1\n')
    result = run(["design", "--tasks", str(path)])
    assert_one_error_line(result)
    assert "task 'a': weight must be a positive number" in result.stderr
