"""Bounds said everywhere (issue 23): select, map and design_task_set flag a design on a bound as design
does, and a θ_nl on its bound says that the optimum wants more preload than the bound allows."""

import csv
import json
import math

import numpy as np
import pytest
from cli_runner import run
from test_catalogue import write_catalogue

import spring_opt as so
from spring_opt.cli.text import THETA_NL_BOUND_NOTE
from spring_opt.maps.map_store import MAP_CSV, MAP_JSON, TopologyMap, map_columns, read_map, status_bounds
from spring_opt.maps.topology_map import topology_map
from spring_opt.optimise.case import Bounds
from spring_opt.optimise.taskset_design import design_task_set
from spring_opt.selection.select import pair_problem, select
from spring_opt.tasks.taskset import TaskSet

#: A task whose optimal PEA has θ_nl = 66.9° (design(), default bounds), so a θ_nl bound of ±60° holds it.
TASK = so.Trajectory.sinusoid(math.radians(30), math.radians(15), 6.0)
NARROW_DEG = 60.0
NARROW = Bounds(theta_nl_rad=(-math.radians(NARROW_DEG), math.radians(NARROW_DEG)))


ONE_DEGREE = math.radians(1.0)


def lower_beyond_the_bound(problem, design, task, step_rad=ONE_DEGREE) -> bool:
    """Whether the energy drops when θ_nl moves past its upper bound at the same k_p: the bound holds
    the optimum back (an independent check of the flag, on the exact model)."""
    here = so.evaluate(design, task, problem=problem).metrics["energy_elec_J"]
    beyond = so.Design.from_values("pea", k_p=design.k_p, theta_nl_rad=design.theta_nl_rad + step_rad)
    return so.evaluate(beyond, task, problem=problem).metrics["energy_elec_J"] < here


@pytest.fixture(scope="module")
def one_pair(tmp_path_factory):
    return write_catalogue(tmp_path_factory.mktemp("one") / "cat")


# --- select ------------------------------------------------------------------------------------------

def test_select_flags_theta_nl_on_its_bound(problem, one_pair):
    selection = select(TASK, catalogue=one_pair, topologies=("pea", "rigid"), top=2, bounds=NARROW)
    (pea,) = [e for e in selection.ranked if e.topology == "pea"]
    # on the bound to bound_flags' 1e-6, and the bound binds: past it the energy is lower
    assert pea.result.design.theta_nl_rad == pytest.approx(NARROW.theta_nl_rad[1], rel=1e-6)
    assert lower_beyond_the_bound(pair_problem(problem, pea.motor, pea.gear), pea.result.design, TASK)
    assert pea.on_bound == ("theta_nl at a bound",)
    entry = selection.to_dict()["ranked"][[e.topology for e in selection.ranked].index("pea")]
    assert entry["on_bound"] == ["theta_nl at a bound"]
    rigid = [e for e in selection.to_dict()["ranked"] if e["topology"] == "rigid"]
    assert rigid and rigid[0]["on_bound"] == []  # nothing to be on


def test_select_cli_says_the_bound(one_pair):
    args = ["select", "--offset", "30", "--freq", "6", "--catalogue", str(one_pair), "--topology", "pea",
            "--top", "1", "--theta-nl-range", f"-{NARROW_DEG:g}:{NARROW_DEG:g}"]
    text = run(args)
    assert text.exit_code == 0, text.stderr
    assert "on a bound: theta_nl at a bound" in text.stdout
    assert "wants more preload than the bound allows" in text.stdout and "--theta-nl-range" in text.stdout
    assert "Bounds(theta_nl_rad=" in text.stdout
    out = json.loads(run([*args, "--json"]).stdout)
    assert out["ranked"][0]["on_bound"] == ["theta_nl at a bound"]
    assert out["ranked"][0]["design"]["theta_nl_deg"] == pytest.approx(NARROW_DEG, rel=1e-6)
    free = run(args[:-2])  # the default ±180°: the same task's PEA is inside it, nothing said
    assert free.exit_code == 0 and "on a bound" not in free.stdout and "preload" not in free.stdout


# --- design_task_set ------------------------------------------------------------------------------------

def test_task_set_flags_theta_nl_on_its_bound(problem, tmp_path):
    other = so.Trajectory.sinusoid(math.radians(40), math.radians(10), 5.0)
    study = design_task_set(TaskSet((TASK, other), (0.5, 0.5), ("a", "b")), problem=problem, topologies=("pea",),
                            bounds=NARROW)
    d = study.designs["pea"]
    assert d.design.theta_nl_rad == pytest.approx(NARROW.theta_nl_rad[1], rel=1e-6)
    assert "theta_nl at a bound" in d.on_bound and study.to_dict()["designs"][0]["on_bound"] == list(d.on_bound)
    # the bound binds for the weighted objective: past it, the set's mean energy is lower
    beyond = so.Design.from_values("pea", k_p=d.design.k_p, theta_nl_rad=d.design.theta_nl_rad + math.radians(1))
    mean = 0.5 * sum(so.evaluate(beyond, t, problem=problem).metrics["energy_elec_J"] for t in (TASK, other))
    assert mean < d.fun
    tasks = tmp_path / "set.toml"
    tasks.write_text('name = "two"\n'
                     '[[task]]\nname = "a"\nweight = 1\n[task.trajectory]\noffset_deg = 30.0\namplitude_deg = 15.0\n'
                     'freq_rad_s = 6.0\n'
                     '[[task]]\nname = "b"\nweight = 1\n[task.trajectory]\noffset_deg = 40.0\namplitude_deg = 10.0\n'
                     'freq_rad_s = 5.0\n', encoding="utf-8")
    text = run(["design", "--tasks", str(tasks), "--topology", "pea", "--theta-nl-range", "-60:60"])
    assert text.exit_code == 0, text.stderr
    assert "theta_nl at a bound" in text.stdout and THETA_NL_BOUND_NOTE in text.stdout


def test_design_says_what_theta_nl_on_its_bound_means():
    text = run(["design", "--offset", "30", "--freq", "6", "--topology", "pea", "--theta-nl-range", "-60:60"])
    assert text.exit_code == 0, text.stderr
    assert "theta_nl at a bound" in text.stdout and THETA_NL_BOUND_NOTE in text.stdout


# --- map -----------------------------------------------------------------------------------------------

MAP = dict(offsets_rad=np.radians([30.0]), freqs_rad_s=[5.0, 6.0], amplitudes_rad=[math.radians(15.0)],
           topologies=("pea", "rigid"), bounds=NARROW, workers=1, progress=False)


def csv_dicts(path):
    with open(path, newline="", encoding="utf-8") as f:
        return list(csv.DictReader(f))


def test_map_on_bound_column_and_an_old_map_resumes(problem, tmp_path):
    out = tmp_path / "m"
    tmap = topology_map(**MAP, out_dir=out, plots=False)
    rows = csv_dicts(out / MAP_CSV)
    assert [r["pea_on_bound"] for r in rows] == ["theta_nl at a bound"] * 2 and {r["rigid_on_bound"] for r in rows} == {""}
    for freq, row in zip(MAP["freqs_rad_s"], rows, strict=True):  # one chain: the frequencies in order
        assert float(row["pea_theta_nl_deg"]) == pytest.approx(NARROW_DEG, rel=1e-6)
        design = so.Design.from_values("pea", k_p=float(row["pea_k_p"]), theta_nl_rad=math.radians(NARROW_DEG))
        assert lower_beyond_the_bound(problem, design, so.Trajectory.sinusoid(math.radians(30), math.radians(15), freq))
    assert tmap.bound_cells("pea").all() and not tmap.bound_cells("rigid").any()

    # the same map as written before the on_bound columns, its second cell not yet done
    legacy = map_columns(("pea", "rigid"), "energy_elec", on_bound=False)
    with open(out / MAP_CSV, "w", newline="", encoding="utf-8") as f:
        writer = csv.DictWriter(f, fieldnames=legacy, extrasaction="ignore", lineterminator="\n")
        writer.writeheader()
        writer.writerow(rows[0])
    meta = json.loads((out / MAP_JSON).read_text())
    (out / MAP_JSON).write_text(json.dumps(meta | {"columns": legacy, "cells_done": 1, "complete": False}))
    old = read_map(out)  # reads: the bounds from the status
    assert old.cells_done == 1 and old.on_bound["pea"][0, 0, 0] == "theta_nl at a bound"
    done = topology_map(**MAP, out_dir=out, resume=True, plots=False)
    assert done.complete and done.bound_cells("pea").all()
    again = csv_dicts(out / MAP_CSV)
    assert list(again[0]) == map_columns(("pea", "rigid"), "energy_elec")  # rewritten with the columns
    assert again == rows  # and the same values as the uninterrupted run
    assert json.loads((out / MAP_JSON).read_text())["columns"] == list(again[0])


def test_status_bounds():
    assert status_bounds("optimal (k_p at lower bound 0; theta_nl at a bound)") == "k_p at lower bound 0; theta_nl at a bound"
    assert status_bounds("optimal (k_s at upper bound 1000) (infeasible: peak current 3 A > 2 A)") == \
        "k_s at upper bound 1000"
    assert status_bounds("optimal (infeasible: peak current 3 A > 2 A)") == ""
    assert status_bounds("error: SpringOptError: boom") == "" and status_bounds("fixed") == ""


def test_map_figure_hatches_a_winner_on_a_bound(problem, tmp_path):
    import matplotlib.pyplot as plt

    from spring_opt.plots import _winner_on_bound, topology_selection

    tmap = TopologyMap.empty(np.radians([0.0, 30.0]), [0.2], [4.0, 6.0], ("pea", "rigid"), "energy_elec", problem)
    for i in range(2):
        for j in range(2):
            pea_wins = (i, j) != (0, 0)
            tmap.set_cell((i, 0, j), {
                "pea": {"value": 1.0 if pea_wins else 3.0, "k_p": 2.0, "theta_nl_deg": 5.0,
                        "status": "optimal" + (" (theta_nl at a bound)" if i == 1 else " (k_p at lower bound 0)")},
                "rigid": {"value": 2.0, "status": "fixed"}})
    # the PEA wins three cells, its θ_nl on its bound in the two of offset 30°; k_p at 0 (offset 0°) is
    # no spring, not a bound the optimum would pass: not hatched
    np.testing.assert_array_equal(_winner_on_bound(tmap, 0), [[False, False], [True, True]])
    fig, ax = plt.subplots()
    topology_selection(tmap, 0, ax)
    labels = [t.get_text() for t in ax.get_legend().get_texts()]
    assert "winner on a bound of the search" in labels
    plt.close(fig)
