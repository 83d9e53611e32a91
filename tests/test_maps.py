"""Topology-selection maps (maps.py, map_store.py), ranges, the PEA/SEA threshold, and their commands."""

import csv
import io
import json
import math
import os
import shutil
import signal
import subprocess
import sys
import time
from importlib.metadata import version
from pathlib import Path

import numpy as np
import pytest
from cli_runner import run

import spring_opt as so
from spring_opt.cli.ranges import parse_interval, parse_range
from spring_opt.maps.map_store import MAP_CSV, MAP_JSON, TopologyMap, map_columns, read_map
from spring_opt.maps.threshold import pea_sea_threshold
from spring_opt.maps.topology_map import Progress, chains, serpentine_order, topology_map
from spring_opt.optimise.design import design

#: Map values against design(): a cell continues from its chain neighbours' optima (predictor–corrector,
#: optimise.optimise_design), so it agrees with design() within the accuracy both promise, 1e-3 relative
#: (measured ≤ 3.5e-4 on 11 × 41 cells), either way.
MAP_RTOL = 1e-3




def assert_one_error_line(result, *phrases):
    assert result.exit_code == 2, (result.stdout, result.stderr)
    assert result.stdout == ""
    assert result.stderr.startswith("error: ") and result.stderr.count("\n") == 1, result.stderr
    for phrase in phrases:
        assert phrase in result.stderr


def console_script() -> str:
    beside = Path(sys.executable).parent / "spring-opt"
    found = str(beside) if beside.exists() else shutil.which("spring-opt")
    assert found, "spring-opt console script not installed (pip install . first)"
    return found


def csv_rows(path) -> list[tuple]:
    with open(path, newline="", encoding="utf-8") as f:
        return [tuple(r) for r in csv.reader(f)]


# --- ranges --------------------------------------------------------------------------------------------

@pytest.mark.parametrize("text, expected", [
    ("0:60:1.5", np.arange(41) * 1.5),
    ("2:12:0.25", 2 + np.arange(41) * 0.25),
    ("0:1:0.1", [0.0, 0.1, 0.2, 0.3, 0.4, 0.5, 0.6, 0.7, 0.8, 0.9, 1.0]),  # STOP on the step: included
    ("0:10:3", [0.0, 3.0, 6.0, 9.0]),                                       # STOP off the step: not
    ("0:0.3:0.1", [0.0, 0.1, 0.2, 0.3]),                                    # 0.3/0.1 = 2.9999999999999996
    ("15", [15.0]),
    ("5:5:1", [5.0]),
    ("-10:10:5", [-10.0, -5.0, 0.0, 5.0, 10.0]),
    (" 1 : 2 : 0.5 ", [1.0, 1.5, 2.0]),
])
def test_range_values(text, expected):
    values = parse_range(text, "--offset")
    assert values.tolist() == pytest.approx(list(expected), abs=1e-12)
    assert values[-1] == expected[-1]  # exactly the STOP typed, not STOP ± rounding
    assert "0.30000000000000004" not in repr(values.tolist())


@pytest.mark.parametrize("text, phrase", [
    ("", "empty range"),
    ("   ", "empty range"),
    ("60:0:1.5", "empty range, STOP 0 is below START 60"),
    ("10:9.99:1", "below START"),
    ("0:60:0", "STEP must be positive, got 0"),
    ("0:60:-1.5", "STEP must be positive, got -1.5"),
    ("60:0:-1.5", "STEP must be positive"),
    ("a:b:c", "START 'a' is not a number"),
    ("0:x:1", "STOP 'x' is not a number"),
    ("0:1:", "STEP '' is not a number"),
    ("ten", "value 'ten' is not a number"),
    ("nan", "must be finite"),
    ("0:inf:1", "must be finite"),
    ("0:60", "START:STOP:STEP"),
    ("0:60:1:2", "START:STOP:STEP"),
    ("0:1e9:1e-3", "more than"),
])
def test_bad_range(text, phrase):
    with pytest.raises(so.SpringOptError, match="--offset") as info:
        parse_range(text, "--offset")
    assert phrase in str(info.value)
    assert "\n" not in str(info.value)


@pytest.mark.parametrize("text, expected", [("0:90", (0.0, 90.0)), ("-5:5", (-5.0, 5.0))])
def test_interval(text, expected):
    assert parse_interval(text, "--offset-range") == expected


@pytest.mark.parametrize("text, phrase", [("90:0", "LO must be below HI"), ("5:5", "LO must be below HI"),
                                          ("0:90:1", "two numbers"), ("0:x", "not a number"), ("", "two numbers")])
def test_bad_interval(text, phrase):
    with pytest.raises(so.SpringOptError, match=phrase):
        parse_interval(text, "--offset-range")


@pytest.mark.parametrize("flag, text, phrase", [
    ("--offset", "60:0:1", "empty range"),
    ("--offset", "0:60:0", "STEP must be positive"),
    ("--freq", "2:12:-1", "STEP must be positive"),
    ("--freq", "0:4:2", "frequencies must be positive"),
    ("--amplitude", "-5:5:5", "amplitudes must not be negative"),
    ("--amplitude", "x", "not a number"),
    ("--topology", "pea,nope", "unknown topology 'nope'"),
])
def test_map_command_bad_input(tmp_path, flag, text, phrase):
    args = {"--offset": "0:10:10", "--freq": "4", "--amplitude": "15", "--topology": "pea,sea"}
    args[flag] = text
    result = run(["map", *[a for kv in args.items() for a in kv], "--out", str(tmp_path / "m")])
    assert_one_error_line(result, phrase)
    assert not (tmp_path / "m" / MAP_CSV).exists()


def test_map_help_documents_ranges():
    text = run(["map", "--help"]).stdout
    assert "START:STOP:STEP" in " ".join(text.split()) and "STOP included when it lies on the step" in " ".join(text.split())


# --- layout ----------------------------------------------------------------------------------------------

def test_columns_as_the_issue_lists_them():
    assert map_columns(("pea", "sea", "spea", "rigid"), "energy_elec") == [
        "offset_deg", "amplitude_deg", "freq_rad_s",
        "pea_energy_elec_J", "pea_k_p", "pea_theta_nl_deg", "pea_status", "pea_on_bound",
        "sea_energy_elec_J", "sea_k_s", "sea_status", "sea_on_bound",
        "spea_energy_elec_J", "spea_k_s", "spea_k_p", "spea_theta_nl_deg", "spea_status", "spea_on_bound",
        "rigid_energy_elec_J", "rigid_status", "rigid_on_bound", "best", "margin"]
    assert map_columns(("sea",), "current_rms")[3] == "sea_current_rms_A"


@pytest.mark.parametrize("shape", [(3, 1, 4), (4, 2, 3), (1, 1, 1), (1, 3, 1)])
def test_serpentine_visits_every_cell_once_through_neighbours(shape):
    order = serpentine_order(shape)
    assert sorted(order) == sorted(np.ndindex(*shape))
    for a, b in zip(order, order[1:]):  # noqa: B905 (consecutive pairs)
        assert sum(abs(i - j) for i, j in zip(a, b, strict=True)) == 1  # each cell a grid neighbour of the one before
    assert [c for chain in chains(shape, 5) for c in chain] == order
    assert all(len(chain) == 5 for chain in chains(shape, 5)[:-1])


def test_progress_bar_only_when_enabled():
    stream = io.StringIO()
    bar = Progress(10, True, stream, every_s=0.0)
    bar.update(0)
    bar.update(4, force=True)
    bar.close()
    text = stream.getvalue()
    assert "4/10 cells" in text and "cells/s" in text and "left" in text and text.endswith("\n")
    quiet = io.StringIO()
    bar = Progress(10, False, quiet)
    bar.update(5, force=True)
    bar.close()
    assert quiet.getvalue() == ""


# --- against design() ------------------------------------------------------------------------------------

SMALL_OFFSETS_DEG = [0.0, 30.0, 60.0]
SMALL = dict(offsets_rad=np.radians(SMALL_OFFSETS_DEG), freqs_rad_s=[3.0, 6.5, 10.0], amplitudes_rad=[math.radians(15.0)])


@pytest.fixture(scope="module")
def small_map(tmp_path_factory):
    """A 3 × 3 map on two local worker processes, written to a folder."""
    out = tmp_path_factory.mktemp("small") / "map"
    tmap = topology_map(**SMALL, workers=2, out_dir=out, chain_cells=4, progress=False)
    return tmap, out


def test_small_map_equals_design_cell_by_cell(small_map, problem):
    tmap, _ = small_map
    assert tmap.complete and tmap.shape == (3, 1, 3)
    for io_, offset in enumerate(SMALL_OFFSETS_DEG):
        for jf, freq in enumerate(SMALL["freqs_rad_s"]):
            task = so.Trajectory.sinusoid(math.radians(offset), math.radians(15.0), freq)
            study = design(task, problem=problem, topologies=("pea", "sea", "rigid"))
            index = (io_, 0, jf)
            for topo, d in study.designs.items():
                value = tmap.values[topo][index]
                assert value == pytest.approx(d.fun, rel=MAP_RTOL), (topo, offset, freq)
            assert tmap.best[index] == study.best
            assert tmap.status["pea"][index].startswith(study.designs["pea"].solver.status)
            runner_up = sorted(d.fun for d in study.designs.values())[1]
            # a ratio of two values, each within MAP_RTOL of design()'s
            assert tmap.margin[index] == pytest.approx(runner_up / study.designs[study.best].fun, rel=2 * MAP_RTOL)


def test_small_map_against_dense_brute_force(small_map, problem):
    """The accuracy designs promise: every cell's PEA and SEA within 1e-3 of a dense brute force, both at 4096
    samples (tests/bruteforce.py)."""
    from bruteforce import DENSE_SAMPLES, dense_reference

    tmap, _ = small_map
    for io_, offset in enumerate(SMALL_OFFSETS_DEG):
        for jf, freq in enumerate(SMALL["freqs_rad_s"]):
            task = so.Trajectory.sinusoid(math.radians(offset), math.radians(15.0), freq)
            for topo in ("pea", "sea"):
                values = {k: float(v[io_, 0, jf]) for k, v in tmap.designs[topo].items()}
                theta = values.get("theta_nl_deg")
                design_values = so.Design.from_values(
                    topo, k_p=values.get("k_p"), k_s=values.get("k_s"),
                    theta_nl_rad=None if theta is None else (0.0 if math.isnan(theta) else math.radians(theta)))
                ours = so.evaluate(design_values, task, problem=problem, n_samples=DENSE_SAMPLES).metrics["energy_elec_J"]
                best = dense_reference(problem, task, topo)
                assert ours <= best * (1 + 1e-3), (topo, offset, freq, ours, best)
                assert best <= ours * (1 + 1e-3), (topo, offset, freq)  # the reference means something


def test_small_map_files(small_map):
    tmap, out = small_map
    rows = csv_rows(out / MAP_CSV)
    assert list(rows[0]) == map_columns(("pea", "sea", "rigid"), "energy_elec")
    assert len(rows) == 1 + 9 and len(set(rows[1:])) == 9
    meta = json.loads((out / MAP_JSON).read_text())
    assert meta["problem"]["name"] == "beckerle2017" and meta["objective"] == "energy_elec"
    assert meta["cells_done"] == meta["cells_total"] == 9 and meta["complete"] and meta["state"] == "complete"
    assert meta["ranges"]["freq_rad_s"]["values"] == SMALL["freqs_rad_s"]
    # exactly the degrees the radians came from (file_degrees), in map.json and in map.csv's first columns
    assert meta["ranges"]["offset_deg"]["values"] == SMALL_OFFSETS_DEG
    assert meta["ranges"]["amplitude_deg"]["values"] == [15.0]
    assert {float(r[0]) for r in rows[1:]} == set(SMALL_OFFSETS_DEG) and {r[1] for r in rows[1:]} == {"15.0"}
    assert meta["version"] == version("spring_opt")
    assert meta["wall_s"] > 0
    for name in ("map.png", "map.pdf"):
        assert (out / name).stat().st_size > 10_000
    again = read_map(out)  # the file reads back to the same arrays, bit for bit (repr floats)
    for topo in tmap.topologies:
        np.testing.assert_array_equal(again.values[topo], tmap.values[topo])
        for key, values in tmap.designs[topo].items():
            np.testing.assert_array_equal(again.designs[topo][key], values)
    np.testing.assert_array_equal(again.margin, tmap.margin)
    assert (again.best == tmap.best).all()


def test_existing_map_needs_resume_and_the_same_settings(small_map):
    _, out = small_map
    with pytest.raises(so.SpringOptError, match="exists: continue it with --resume"):
        topology_map(**SMALL, out_dir=out, workers=1)
    changes = [dict(objective="energy_mech"), dict(freqs_rad_s=[3.0, 6.5]), dict(topologies=("pea", "sea")),
               dict(chain_cells=3), dict(problem=so.load_problem().replace(mass_kg=2.0))]
    for change in changes:
        with pytest.raises(so.SpringOptError, match="--resume"):
            topology_map(**(SMALL | {"chain_cells": 4} | change), out_dir=out, workers=1, resume=True)
    done = topology_map(**SMALL, out_dir=out, workers=1, resume=True, chain_cells=4, plots=False)
    assert done.complete and len(csv_rows(out / MAP_CSV)) == 10  # nothing to do, nothing written


def test_resume_keeps_the_chains_the_map_was_made_with(small_map, tmp_path):
    """A map made with chains of 4 cells (another version's default, say), cut to its first three
    rows, resumed without a chain length: it goes on with chains of 4, to the same values to the last
    digit as the uninterrupted map (a cell's warm start comes from its chain)."""
    tmap, out = small_map
    cut = tmp_path / "cut"
    shutil.copytree(out, cut)
    rows = (cut / MAP_CSV).read_text(encoding="utf-8").splitlines(keepends=True)
    (cut / MAP_CSV).write_text("".join(rows[:4]), encoding="utf-8")
    done = topology_map(**SMALL, out_dir=cut, workers=1, resume=True, plots=False)
    assert json.loads((cut / MAP_JSON).read_text())["chain_cells"] == 4
    for topo in tmap.topologies:
        np.testing.assert_array_equal(done.values[topo], tmap.values[topo])


# --- kill and resume -------------------------------------------------------------------------------------

KILL_ARGS = ["--offset", "0:45:15", "--freq", "3:10.5:0.375", "--topology", "pea,sea,rigid"]  # 4 × 21 cells
KILL_CELLS = 84  # three chains (32, 32, 20): two run at once, the kill comes before the third is done


def test_sigkill_then_resume_same_cells_same_values(tmp_path):
    out = tmp_path / "killed"
    proc = subprocess.Popen([console_script(), "map", *KILL_ARGS, "--out", str(out), "--workers", "2"],
                            stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, start_new_session=True)
    import psutil

    try:
        deadline = time.monotonic() + 180
        while time.monotonic() < deadline:  # kill once a chain is in, before the map is done
            if (out / MAP_CSV).exists() and len(csv_rows(out / MAP_CSV)) >= 1 + 3:
                break
            assert proc.poll() is None, proc.stderr.read().decode()
            time.sleep(0.02)
        workers = psutil.Process(proc.pid).children(recursive=True)
        proc.send_signal(signal.SIGKILL)
        proc.wait(timeout=10)
        gone, alive = psutil.wait_procs(workers, timeout=15)  # orphaned workers notice and exit
        assert not alive, alive
    finally:
        try:
            os.killpg(proc.pid, signal.SIGKILL)
        except ProcessLookupError:
            pass
    killed_rows = csv_rows(out / MAP_CSV)[1:]
    assert 3 <= len(killed_rows) < KILL_CELLS, "the map finished before the kill: make it larger"
    with open(out / MAP_CSV, "a", encoding="utf-8") as f:
        f.write("45.0,15.0,3.0,0.9")  # a row cut by the kill in mid-write

    resumed = subprocess.run([console_script(), "map", *KILL_ARGS, "--out", str(out), "--workers", "2",
                              "--resume", "--quiet"], capture_output=True, text=True, timeout=300)
    assert resumed.returncode == 0, resumed.stderr
    assert resumed.stderr == ""  # --quiet and not a terminal: no progress bar
    rows = csv_rows(out / MAP_CSV)
    assert rows[0] == tuple(map_columns(("pea", "sea", "rigid"), "energy_elec"))
    cells = [r[:3] for r in rows[1:]]
    assert len(cells) == KILL_CELLS and len(set(cells)) == KILL_CELLS  # every cell once: none lost, none twice
    assert rows[1:1 + len(killed_rows)] == killed_rows  # the rows before the kill are kept as they were
    meta = json.loads((out / MAP_JSON).read_text())
    assert meta["complete"] and meta["cells_done"] == KILL_CELLS and meta["sessions"] == 2

    # an uninterrupted run, in this process with one worker: the same values to the last digit (a
    # cell's warm start comes from its chain, whatever the workers, the order or the interruption)
    reference = tmp_path / "reference"
    topology_map(np.radians(parse_range("0:45:15")), parse_range("3:10.5:0.375"), out_dir=reference, workers=1,
                 progress=False, plots=False)
    assert sorted(rows[1:]) == sorted(csv_rows(reference / MAP_CSV)[1:])


def test_interrupt_keeps_finished_cells(tmp_path, monkeypatch):
    """KeyboardInterrupt (Ctrl-C) after two cells: both are in map.csv, map.json says interrupted."""
    import spring_opt.maps.topology_map as maps

    calls = []
    real = maps.solve_cell

    def interrupted_after_two(job):
        if len(calls) == 2:
            raise KeyboardInterrupt
        calls.append(job.index)
        return real(job)

    monkeypatch.setattr(maps, "solve_cell", interrupted_after_two)
    out = tmp_path / "m"
    with pytest.raises(KeyboardInterrupt):
        topology_map(np.radians([0.0, 20.0]), [4.0, 8.0], topologies=("sea",), out_dir=out, workers=1, progress=False)
    assert len(csv_rows(out / MAP_CSV)) == 1 + 2
    meta = json.loads((out / MAP_JSON).read_text())
    assert meta["state"] == "interrupted" and meta["cells_done"] == 2 and not meta["complete"]
    monkeypatch.setattr(maps, "solve_cell", real)
    done = topology_map(np.radians([0.0, 20.0]), [4.0, 8.0], topologies=("sea",), out_dir=out, workers=1, resume=True,
                        progress=False, plots=False)
    assert done.complete and len(csv_rows(out / MAP_CSV)) == 1 + 4


# --- Dask ------------------------------------------------------------------------------------------------

def test_dask_local_cluster_equals_local_run():
    distributed = pytest.importorskip("distributed")
    grid = dict(offsets_rad=np.radians([10.0, 50.0]), freqs_rad_s=[4.0, 9.0], topologies=("pea", "sea", "rigid"),
                chain_cells=3, progress=False)
    local = topology_map(**grid, workers=1)
    with distributed.LocalCluster(processes=False, n_workers=1, threads_per_worker=1,
                                  dashboard_address=None) as cluster:
        remote = topology_map(**grid, scheduler=cluster.scheduler_address)
    for topo in local.topologies:
        np.testing.assert_array_equal(remote.values[topo], local.values[topo])  # same cells, same chains
    assert (remote.best == local.best).all()


def test_unreachable_scheduler_is_one_line_error(tmp_path):
    pytest.importorskip("distributed")
    result = run(["map", "--offset", "0", "--freq", "4", "--topology", "rigid", "--out", str(tmp_path / "m"),
                  "--scheduler", "tcp://127.0.0.1:9"])
    assert_one_error_line(result, "Dask scheduler")


# --- plots -----------------------------------------------------------------------------------------------

def synthetic_map(n_off, n_amp, n_freq, problem) -> TopologyMap:
    """A map filled with made-up values (no solving): the plots' layout only."""
    off, amp, freq = np.linspace(0, 60, n_off), np.linspace(5, 25, n_amp), np.linspace(2, 12, n_freq)
    tmap = TopologyMap.empty(np.radians(off), np.radians(amp), freq, ("pea", "sea", "rigid"), "energy_elec", problem)
    for index in np.ndindex(*tmap.shape):
        o, w = off[index[0]], freq[index[2]]
        tmap.set_cell(index, {
            "pea": {"value": 0.8 + 0.01 * w, "k_p": 0.2 * w * w, "theta_nl_deg": o + 5, "status": "optimal"},
            "sea": {"value": 0.1 + 0.02 * o, "k_s": 1000.0 if w < 5 else 0.1 * w * w,
                    "status": "optimal (k_s at upper bound 1000)" if w < 5 else "optimal"},
            "rigid": {"value": 1.0 + 0.03 * o, "status": "fixed"}})
    return tmap


@pytest.mark.parametrize("shape", [(7, 1, 6), (1, 1, 1), (4, 2, 1)], ids=["grid", "one-cell", "amplitudes"])
def test_map_plots(tmp_path, problem, shape):
    from spring_opt.plots import plot_topology_map

    tmap = synthetic_map(*shape, problem)
    paths = [tmp_path / "map.png", tmp_path / "map.pdf"]
    fig = plot_topology_map(tmap, paths)
    assert all(p.stat().st_size > 5_000 for p in paths)
    assert len([ax for ax in fig.axes if ax.get_visible() and ax.get_label() != "<colorbar>"]) >= 4 * shape[1]


# --- threshold -------------------------------------------------------------------------------------------

@pytest.fixture(scope="module")
def threshold_6():
    """Offsets 15-50° at 6 rad/s: both crossings (optimal ~30.8°, rules ~34.0° with the default
    quasi_static reading of the link reversals) inside."""
    return pea_sea_threshold(6.0, amplitude_rad=math.radians(15.0), offset_range_rad=np.radians((15.0, 50.0)))


def test_threshold_root_agrees_with_a_scan_of_design(threshold_6, problem):
    root = threshold_6.optimal.threshold_deg
    assert threshold_6.optimal.verdict == "crossing" and 15 < root < 50

    def difference(offset_deg):
        study = design(so.Trajectory.sinusoid(math.radians(offset_deg), math.radians(15), 6.0), problem=problem,
                       topologies=("pea", "sea"))
        return study.designs["pea"].fun - study.designs["sea"].fun

    # a scan of design() 0.05° either side of the root changes sign there, PEA better above
    assert difference(root - 0.05) > 0 > difference(root + 0.05)
    # and the scan the root finder started from brackets it
    scan = np.array(threshold_6.optimal.scan_pea) - np.array(threshold_6.optimal.scan_sea)
    offsets = np.array(threshold_6.optimal.scan_offsets_deg)
    assert offsets[scan > 0].max() < root < offsets[scan < 0].min()


def test_threshold_of_the_rules(threshold_6, problem):
    from spring_opt.optimise.starts import tuning_rule_designs

    root = threshold_6.rules.threshold_deg
    assert threshold_6.rules.verdict == "crossing"

    def difference(offset_deg):
        task = so.Trajectory.sinusoid(math.radians(offset_deg), math.radians(15), 6.0)
        rules = tuning_rule_designs(task, problem)
        return (so.evaluate(rules["pea"], task, problem=problem).metrics["energy_elec_J"]
                - so.evaluate(rules["sea"], task, problem=problem).metrics["energy_elec_J"])

    assert difference(root - 0.01) > 0 > difference(root + 0.01)  # brentq's xtol is 1e-3°
    assert root > threshold_6.optimal.threshold_deg  # tuned by the rules, PEA needs a larger offset to win


@pytest.mark.parametrize("freq, verdict", [(3.0, "pea_everywhere"), (10.0, "sea_everywhere")])
def test_threshold_no_crossing(freq, verdict):
    study = pea_sea_threshold(freq, offset_range_rad=np.radians((20.0, 40.0)), step_rad=math.radians(10.0))
    assert study.optimal.verdict == verdict and study.optimal.threshold_deg is None
    assert "no crossing in 20-40 deg" in study.optimal.message


def test_threshold_command(threshold_6):
    result = run(["threshold", "--freq", "6", "--offset-range", "15:50", "--json"])
    assert result.exit_code == 0, result.stderr
    out = json.loads(result.stdout)
    assert out["optimal"]["threshold_deg"] == pytest.approx(threshold_6.optimal.threshold_deg, abs=1e-9)
    assert out["rules"]["threshold_deg"] == pytest.approx(threshold_6.rules.threshold_deg, abs=1e-9)
    assert out["paper_threshold_deg"] == 36.0 and out["metric"] == "energy_elec_J"
    # exact: the study holds radians, its JSON the degrees typed (file_degrees), as before the change
    assert out["amplitude_deg"] == 15.0 and out["offset_range_deg"] == [15.0, 50.0]
    assert threshold_6.to_dict()["offset_range_deg"] == [15.0, 50.0]
    text = run(["threshold", "--freq", "6", "--offset-range", "15:50"]).stdout
    assert f"above {threshold_6.optimal.threshold_deg:.2f} deg" in text and "36 deg" in text
    assert "paper's tuning rules" in text


@pytest.mark.parametrize("args, phrase", [
    (["--freq", "0"], "--freq 0: the frequency must lie in 0.01 to 100 rad/s"),
    (["--freq", "6", "--offset-range", "90:0"], "LO must be below HI"),
    (["--freq", "6", "--offset-range", "0:90:5"], "two numbers"),
    (["--freq", "6", "--amplitude", "-1"], "amplitude"),
])
def test_threshold_command_bad_input(args, phrase):
    assert_one_error_line(run(["threshold", *args]), phrase)


# --- slow ------------------------------------------------------------------------------------------------

@pytest.mark.slow
def test_larger_map_with_spea_equals_design(problem):
    offsets, freqs = [0.0, 20.0, 40.0, 60.0], [2.0, 5.0, 8.0, 11.0]
    tmap = topology_map(np.radians(offsets), freqs, amplitudes_rad=[math.radians(10.0)],
                        topologies=("pea", "sea", "spea", "rigid"), workers=2,
                        progress=False)
    for (io_, _, jf) in np.ndindex(*tmap.shape):
        task = so.Trajectory.sinusoid(math.radians(offsets[io_]), math.radians(10.0), freqs[jf])
        study = design(task, problem=problem, topologies=("pea", "sea", "spea", "rigid"))
        for topo, d in study.designs.items():
            assert tmap.values[topo][io_, 0, jf] <= d.fun * (1 + MAP_RTOL), (topo, offsets[io_], freqs[jf])
            assert tmap.values[topo][io_, 0, jf] == pytest.approx(d.fun, rel=MAP_RTOL)
