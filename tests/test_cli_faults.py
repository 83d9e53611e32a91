"""Bad input and faults at the command line: one `error: ...` line naming the flag or file and exit 2,
no traceback, nothing on stdout; solver output kept off stdout; results finite; `--json` parses."""

import json
import math
import os
import re
import subprocess

import pytest
from cli_runner import run
from test_cli import console_script

SEA = ["evaluate", "--topology", "sea", "--ks", "4"]
DESIGN = ["design", "--offset", "30", "--freq", "6"]
SIMULATE_SEA = ["simulate", "--topology", "sea", "--ks", "4", "--offset", "0", "--freq", "7"]


def assert_refused(result, *words):
    """Exit 2, empty stdout, one stderr line `error: ...` that holds each of ``words``."""
    assert result.exit_code == 2, (result.exit_code, result.stderr)
    assert result.stdout == ""
    lines = result.stderr.splitlines()
    assert len(lines) == 1, result.stderr
    assert lines[0].startswith("error: ") and "Traceback" not in lines[0]
    for word in words:
        assert word in lines[0], lines[0]


def finite_numbers(value) -> bool:
    """Every number in a parsed JSON value is finite."""
    if isinstance(value, dict):
        return all(finite_numbers(v) for v in value.values())
    if isinstance(value, list):
        return all(finite_numbers(v) for v in value)
    if isinstance(value, float):
        return math.isfinite(value)
    return True


def assert_json_ok(result) -> dict:
    """Exit 0, stdout one JSON object with finite numbers only."""
    assert result.exit_code == 0, result.stderr
    out = json.loads(result.stdout)
    assert finite_numbers(out)
    return out


# --- solver output stays off stdout ---------------------------------------------------------------------

def test_c_level_and_python_output_go_to_stderr_inside_the_block(capfd):
    from spring_opt.cli.streams import solver_output_to_stderr

    with solver_output_to_stderr():
        os.write(1, b"from C\n")
        print("from Python")
    print("after")
    out, err = capfd.readouterr()
    assert out == "after\n"
    assert "from C" in err and "from Python" in err


@pytest.mark.parametrize("args", [
    [*DESIGN, "--amplitude", "0", "--json"],
    ["threshold", "--freq", "6", "--amplitude", "0", "--json"],
    ["sensitivity", "--topology", "pea", "--optimal", "--offset", "30", "--freq", "6", "--amplitude", "0",
     "--freq-drift", "0", "--offset-drift", "0", "--json"],
], ids=["design", "threshold", "sensitivity"])
def test_osqp_polish_message_does_not_reach_stdout_of_json(args):
    # amplitude 0, a degenerate task (it once sent the PEA start through cvxpy/OSQP, which printed from C
    # on fd 1): whatever a solver prints must stay off stdout
    completed = subprocess.run([console_script(), *args], capture_output=True, text=True, timeout=120,
                               check=False)
    assert completed.returncode == 0, completed.stderr
    assert finite_numbers(json.loads(completed.stdout))


def test_osqp_polish_message_does_not_reach_stdout_of_a_map(tmp_path):
    completed = subprocess.run([console_script(), "map", "--offset", "0:20:10", "--freq", "6", "--amplitude", "0",
                                "--topology", "pea", "--workers", "1", "--out", str(tmp_path / "m")],
                               capture_output=True, text=True, timeout=120, check=False)
    assert completed.returncode == 0, completed.stderr
    lines = completed.stdout.splitlines()
    assert [line.split()[0] for line in lines] == ["Map", "Best:", "Written"], completed.stdout


# --- inputs outside the ranges the model is valid for ---------------------------------------------------

OUT_OF_RANGE = {
    "design-freq-1e9": ([*DESIGN[:3], "--freq", "1e9"], ["--freq 1e+09", "0.01 to 100 rad/s"]),
    "design-freq-1e-6": ([*DESIGN[:3], "--freq", "1e-6"], ["--freq 1e-06", "0.01 to 100 rad/s"]),
    "evaluate-freq-1e9": ([*SEA, "--offset", "10", "--freq", "1e9"], ["--freq", "0.01 to 100 rad/s"]),
    "evaluate-offset-1e6": ([*SEA, "--offset", "1e6", "--freq", "7"], ["--offset", "-180 to 180 deg"]),
    "design-offset-1e6": (["design", "--offset", "1e6", "--freq", "6"], ["--offset", "-180 to 180 deg"]),
    "amplitude-200": ([*SEA, "--offset", "0", "--freq", "7", "--amplitude", "200"], ["--amplitude", "0 to 180 deg"]),
    "kp-1e300": (["evaluate", "--topology", "pea", "--kp", "1e300", "--theta-nl", "17", "--offset", "10",
                  "--freq", "7"], ["--kp", "0 to 10000 N·m/rad"]),
    "ks-1e-300-json": (["evaluate", "--topology", "sea", "--ks", "1e-300", "--offset", "10", "--freq", "7",
                        "--json"], ["--ks", "0.01 to 10000 N·m/rad"]),
    "theta-nl-1e4": (["evaluate", "--topology", "pea", "--kp", "3", "--theta-nl", "1e4", "--offset", "10",
                      "--freq", "7"], ["--theta-nl", "-360 to 360 deg"]),
    "natural-ks-1e-300": (["natural", "--ks", "1e-300", "--offset", "0"], ["--ks", "0.01 to"]),
    "design-ks-range": ([*DESIGN, "--ks-range", "1e-9:10"], ["--ks-range", "0.01 to"]),
    "design-theta-nl-range": ([*DESIGN, "--theta-nl-range", "-400:0"], ["--theta-nl-range", "-360 to 360"]),
    "map-freq": (["map", "--offset", "0", "--freq", "1:1000:100", "--out", "OUT"], ["--freq", "0.01 to 100"]),
    "threshold-freq": (["threshold", "--freq", "1e9"], ["--freq", "0.01 to 100"]),
    "threshold-offset-range": (["threshold", "--freq", "6", "--offset-range", "0:400"], ["--offset-range"]),
    "sensitivity-freq-drift": (["sensitivity", "--topology", "sea", "--ks", "4", "--offset", "0", "--freq", "7",
                                "--freq-drift", "-200:0:50"], ["--freq-drift -200:0:50", "-7 rad/s"]),
    "sensitivity-offset-drift": (["sensitivity", "--topology", "sea", "--ks", "4", "--offset", "170",
                                  "--freq", "7", "--offset-drift", "0:20:10"], ["--offset-drift", "190 deg"]),
    "offset-nan": ([*SEA, "--offset", "nan", "--freq", "7"], ["--offset nan"]),
    "sensitivity-cells": (["sensitivity", "--topology", "sea", "--ks", "4", "--offset", "0", "--freq", "7",
                           "--freq-drift", "-30:30:0.01", "--offset-drift", "-15:15:0.5"],
                          ["366061 drifted tasks", "more than 250000"]),
    "sensitivity-reoptimise": (["sensitivity", "--topology", "sea", "--ks", "4", "--offset", "0", "--freq", "7",
                                "--freq-drift", "-30:30:0.1", "--reoptimise"], ["--reoptimise over 614"]),
}


@pytest.mark.parametrize("args, words", list(OUT_OF_RANGE.values()), ids=list(OUT_OF_RANGE))
def test_out_of_range_refused_naming_flag_and_range(args, words, tmp_path):
    args = [str(tmp_path / "map") if a == "OUT" else a for a in args]
    assert_refused(run(args), *words)
    assert not (tmp_path / "map").exists()


@pytest.mark.parametrize("field, value, words", [
    ("freq_rad_s", "1e9", ["its frequency 1e+09", "0.01 to 100 rad/s"]),
    ("mean_deg", "1e6", ["its mean 1e+06", "-180 to 180 deg"]),
    ("sin_deg", "[1e5]", ["its half range 99998.2", "0 to 180 deg"]),  # half peak-to-peak with cos 11.5
], ids=["frequency", "mean", "half-range"])
def test_trajectory_outside_the_accepted_ranges(field, value, words, tmp_path):
    table = {"freq_rad_s": "6", "mean_deg": "17.0", "cos_deg": "[11.5]", "sin_deg": "[14.3]", field: value}
    path = tmp_path / "task.toml"
    path.write_text("[trajectory]\n" + "".join(f"{k} = {v}\n" for k, v in table.items()), encoding="utf-8")
    assert_refused(run(["evaluate", "--topology", "rigid", "--trajectory", str(path)]),
                   f"--trajectory {path}", *words)


def test_task_set_outside_the_accepted_ranges(tmp_path):
    path = tmp_path / "set.toml"
    path.write_text('[[task]]\nname = "fast"\nweight = 1\n[task.trajectory]\noffset_deg = 10\n'
                    'amplitude_deg = 15\nfreq_rad_s = 1e9\n', encoding="utf-8")
    assert_refused(run(["design", "--tasks", str(path)]), f"--tasks {path}: task 'fast': its frequency 1e+09")


@pytest.mark.parametrize("args", [
    [*SEA, "--offset", "180", "--freq", "100", "--amplitude", "180", "--ks", "0.01"],
    ["evaluate", "--topology", "spea", "--ks", "1e4", "--kp", "1e4", "--theta-nl", "-360", "--offset", "-180",
     "--freq", "0.01", "--amplitude", "180"],
    ["evaluate", "--topology", "pea", "--kp", "0", "--theta-nl", "360", "--offset", "180", "--freq", "100",
     "--amplitude", "0"],
], ids=["sea-corner", "spea-corner", "pea-corner"])
def test_corners_of_the_accepted_ranges_give_finite_results(args):
    out = assert_json_ok(run([*args, "--json"]))
    assert all(v is None or math.isfinite(v) for v in out["metrics"].values())


# --- fixed values the topology cannot take ---------------------------------------------------------------

@pytest.mark.parametrize("extra, words", [
    (["--kp", "5", "--topology", "sea"], ["--kp", "topology sea takes no kp", "pea,spea"]),
    (["--ks", "3", "--topology", "pea"], ["--ks", "topology pea takes no ks", "sea,spea"]),
    (["--ks", "3", "--topology", "rigid"], ["--ks", "topology rigid"]),
    (["--theta-nl", "10", "--topology", "sea,pea"], ["--theta-nl", "topology sea"]),
    (["--kp", "5"], ["--kp", "topology sea"]),  # --topology all: SEA and rigid cannot take it
], ids=["kp-sea", "ks-pea", "ks-rigid", "theta-nl-sea", "kp-all"])
def test_fixed_value_the_topology_cannot_take_is_refused(extra, words):
    assert_refused(run([*DESIGN, *extra]), *words)


# --- simulate ------------------------------------------------------------------------------------------

@pytest.mark.parametrize("hz", ["200", "10"])
def test_sampling_rate_too_low_is_one_line(hz):
    assert_refused(run([*SIMULATE_SEA, "--sampling-hz", hz, "--periods", "1"]), f"at {hz} Hz",
                   "higher --sampling-hz")


@pytest.mark.parametrize("extra, words", [
    (["--periods", "100000"], ["--periods 100000", "at most 1000 periods"]),
    (["--sampling-hz", "1e6", "--periods", "100"], ["--sampling-hz 1e+06", "controller steps"]),
    (["--velocity-filter-ms", "-1", "--sampling-hz", "2000"], ["--velocity-filter-ms", "-1 ms"]),
    (["--gains-bandwidth", "1e4"], ["--gains-bandwidth 10000", "0.01 to 1000 rad/s"]),
    (["--freq", "0.01"], ["--freq 0.01", "simulation", "0.1 to 100 rad/s"]),
], ids=["periods", "steps", "filter-in-ms", "bandwidth", "slow-task"])
def test_simulate_refusals(extra, words):
    assert_refused(run([*SIMULATE_SEA, *extra]), *words)


# --- confusing outputs ---------------------------------------------------------------------------------

def test_design_of_one_topology_shows_its_own_rule_only():
    result = run([*DESIGN, "--topology", "pea"])
    assert result.exit_code == 0, result.stderr
    assert "pea (paper rule)" in result.stdout and "sea (paper rule)" not in result.stdout
    out = assert_json_ok(run([*DESIGN, "--topology", "pea", "--json"]))
    assert [r["rule"] for r in out["rules"]] == ["pea_rule"]


def test_tie_is_called_a_tie():
    # at 0.1 rad/s the SPEA's optimum is the PEA with a stiff series spring: energies within 0.1 %
    out = assert_json_ok(run(["design", "--offset", "30", "--freq", "0.1", "--topology", "pea,spea", "--json"]))
    values = {d["topology"]: d["metrics"]["energy_elec_J"] for d in out["designs"]}
    assert abs(values["spea"] / values["pea"] - 1) < 5e-3  # the premise: a tie
    best = run(["design", "--offset", "30", "--freq", "0.1", "--topology", "pea,spea"]).stdout.splitlines()[-1]
    assert "tied with" in best and "x less" not in best, best


def test_margin_says_how_much_more_the_runner_up_needs():
    out = assert_json_ok(run([*DESIGN, "--topology", "pea,rigid", "--json"]))
    values = {d["topology"]: d["metrics"]["energy_elec_J"] for d in out["designs"]}
    best = run([*DESIGN, "--topology", "pea,rigid"]).stdout.splitlines()[-1]
    assert f"RIGID needs {values['rigid'] / values['pea']:.2f}x as much" in best, best


# --- output paths, checked before any computing --------------------------------------------------------

def unwritable_paths(tmp_path, name):
    """Paths that fail the write check even for root: under /proc, a folder of that name, below a file."""
    (tmp_path / name).mkdir()
    (tmp_path / "file").write_text("")
    return {"proc": f"/proc/{name}", "folder": str(tmp_path / name), "below-a-file": str(tmp_path / "file" / name)}


@pytest.mark.parametrize("where", ["proc", "folder", "below-a-file"])
@pytest.mark.parametrize("command", [
    [*DESIGN, "--topology", "rigid"],
    ["sensitivity", "--topology", "sea", "--ks", "4", "--offset", "0", "--freq", "7"],
    [*SIMULATE_SEA, "--periods", "1"],
    ["select", "--offset", "30", "--freq", "6"],
], ids=["design", "sensitivity", "simulate", "select"])
def test_plot_path_checked_before_computing(command, where, tmp_path):
    path = unwritable_paths(tmp_path, "x.png")[where]
    assert_refused(run([*command, "--plot", path]), f"--plot {path}")


@pytest.mark.parametrize("where", ["proc", "folder", "below-a-file"])
def test_csv_path_checked_before_computing(where, tmp_path):
    path = unwritable_paths(tmp_path, "x.csv")[where]
    assert_refused(run(["select", "--offset", "30", "--freq", "6", "--csv", path]), f"--csv {path}")


@pytest.mark.parametrize("where", ["proc", "below-a-file"])
@pytest.mark.parametrize("command", [
    ["map", "--offset", "0", "--freq", "6", "--topology", "rigid", "--workers", "1"],
    ["reproduce", "--quick"],
], ids=["map", "reproduce"])
def test_out_folder_checked_before_computing(command, where, tmp_path):
    path = unwritable_paths(tmp_path, "x")[where]
    assert_refused(run([*command, "--out", path]), f"--out {path}")


@pytest.mark.parametrize("as_json", [False, True], ids=["text", "json"])
def test_failure_while_writing_the_plot_keeps_the_printed_results(as_json, tmp_path, monkeypatch):
    import spring_opt.plots

    def full_disk(study, path):
        raise OSError(28, "No space left on device")

    monkeypatch.setattr(spring_opt.plots, "plot_design_landscape", full_disk)
    path = tmp_path / "landscape.png"
    result = run([*DESIGN, "--topology", "rigid", "--plot", str(path), *(["--json"] if as_json else [])])
    assert result.exit_code == 2
    assert result.stderr.splitlines() == [f"error: --plot {path}: writing failed (No space left on device)"]
    if as_json:
        assert json.loads(result.stdout)["designs"][0]["topology"] == "rigid"  # printed before the plot
    else:
        assert result.stdout.startswith("Optimal designs on beckerle2017") and "Best: RIGID" in result.stdout
    assert not path.exists()


# --- file encodings ------------------------------------------------------------------------------------

NOT_UTF8 = "offset_deg = 1\n# caf\xe9\n".encode("latin-1") + b"\x00\xff\xfe\n"


@pytest.mark.parametrize("flag, name, command", [
    ("--problem", "p.toml", [*SEA, "--offset", "0", "--freq", "7"]),
    ("--trajectory", "t.csv", ["evaluate", "--topology", "rigid"]),
    ("--trajectory", "t.toml", ["evaluate", "--topology", "rigid"]),
    ("--tasks", "s.toml", ["design"]),
], ids=["problem", "trajectory-csv", "trajectory-toml", "task-set"])
def test_file_with_bad_encoding_is_one_line_naming_it(flag, name, command, tmp_path):
    path = tmp_path / name
    path.write_bytes(NOT_UTF8)
    assert_refused(run([*command, flag, str(path)]), str(path), "UTF-8")


def small_map(out, *extra):
    return run(["map", "--offset", "0:10:10", "--freq", "6", "--topology", "rigid", "--workers", "1",
                "--out", str(out), *extra])


@pytest.mark.parametrize("name", ["map.csv", "map.json"])
def test_resume_with_bad_bytes_in_the_map_files_is_one_line(name, tmp_path):
    out = tmp_path / "m"
    assert small_map(out).exit_code == 0
    with open(out / name, "ab") as f:
        f.write(b"\xff\xfe\x00garbage\n")
    assert_refused(small_map(out, "--resume"), str(out / name), "UTF-8")


# --- maps: scheduler, failed starts, size, interrupts, resume -------------------------------------------

RIGID_MAP = ["map", "--offset", "0:40:10", "--freq", "2:10:2", "--topology", "rigid", "--workers", "1"]  # 25 cells


@pytest.fixture
def listener():
    """A non-Dask TCP service on 127.0.0.1: ``listener(reply)`` accepts connections, sends ``reply``
    (b"": nothing) and keeps them open; its address is returned."""
    import socket
    import threading

    servers = []

    def start(reply: bytes) -> str:
        server = socket.create_server(("127.0.0.1", 0))
        server.settimeout(30)
        servers.append(server)

        def serve():
            kept = []
            while True:
                try:
                    conn, _ = server.accept()
                except OSError:
                    break
                if reply:
                    conn.sendall(reply)
                kept.append(conn)
            for conn in kept:
                conn.close()

        threading.Thread(target=serve, daemon=True).start()
        return f"tcp://127.0.0.1:{server.getsockname()[1]}"

    yield start
    for server in servers:
        server.close()


@pytest.mark.parametrize("address, words", [
    ("nonsense", ["--scheduler nonsense", "tcp://HOST:PORT"]),
    ("tcp://127.0.0.1", ["--scheduler tcp://127.0.0.1:", "tcp://HOST:PORT"]),
    ("http://127.0.0.1:8786", ["--scheduler http://127.0.0.1:8786"]),
    ("127.0.0.1:99999", ["--scheduler 127.0.0.1:99999"]),
], ids=["word", "no-port", "http", "port-out-of-range"])
def test_bad_scheduler_address_is_one_line_and_leaves_no_files(address, words, tmp_path):
    out = tmp_path / "m"
    assert_refused(run([*RIGID_MAP, "--out", str(out), "--scheduler", address]), *words)
    assert not out.exists()


@pytest.mark.parametrize("reply, words", [
    (b"", ["no Dask scheduler answered within 7 s"]),
    (b"HTTP/1.1 400 Bad Request\r\n\r\n" * 8, ["not a Dask scheduler"]),
], ids=["silent-service", "http-service"])
def test_non_dask_service_is_one_line_within_10_s_and_leaves_no_files(reply, words, listener, tmp_path):
    import time

    pytest.importorskip("distributed")
    out = tmp_path / "m"
    address = listener(reply)
    started = time.monotonic()
    result = run([*RIGID_MAP, "--out", str(out), "--scheduler", address])
    assert time.monotonic() - started < 10.0
    assert_refused(result, f"--scheduler {address}", *words)
    assert not out.exists()  # no map.json, no map.csv, no folder


def test_map_over_the_cell_limit_needs_yes(tmp_path, monkeypatch):
    out = tmp_path / "m"
    big = ["map", "--offset", "-180:180:1", "--freq", "1:100:0.1", "--out", str(out)]  # 361 × 991 cells
    assert_refused(run(big), "357751 cells", "more than 200000", "--yes")
    assert not out.exists()
    import spring_opt.cli.inputs

    monkeypatch.setattr(spring_opt.cli.inputs, "MAP_CELLS", 10)
    assert_refused(run([*RIGID_MAP, "--out", str(out)]), "25 cells", "more than 10")
    result = run([*RIGID_MAP, "--out", str(out), "--yes"])
    assert result.exit_code == 0, result.stderr


def test_map_prints_an_estimate_after_the_first_cells(tmp_path):
    longer = ["map", "--offset", "0:40:10", "--freq", "2:10:1", "--topology", "rigid", "--workers", "1"]  # 45 cells
    result = run([*longer, "--out", str(tmp_path / "m")])
    assert result.exit_code == 0, result.stderr
    # after the first chain (32 cells: a chain is one job) at the rate of its cells (maps.CellRate)
    assert re.fullmatch(r"\s*estimate: 45 cells at \S+ cells/s \(from the first 32\): \S+ in all, \S+ left",
                        result.stderr.strip()), result.stderr
    quiet = run([*longer, "--out", str(tmp_path / "q"), "--quiet"])
    assert quiet.exit_code == 0 and quiet.stderr == ""


@pytest.mark.parametrize("after", [0, 3], ids=["before-any-cell", "after-three-cells"])
def test_interrupt_says_truthfully_what_was_kept(after, tmp_path, monkeypatch):
    from spring_opt.maps import topology_map as maps

    real, calls = maps.solve_cell, []

    def interrupted(job):
        if len(calls) == after:
            raise KeyboardInterrupt
        calls.append(job.index)
        return real(job)

    monkeypatch.setattr(maps, "solve_cell", interrupted)
    out = tmp_path / "m"
    result = run([*RIGID_MAP, "--out", str(out)])
    assert result.exit_code == 130 and result.stdout == ""
    if after == 0:
        assert result.stderr.splitlines() == ["error: interrupted; no cell had finished, nothing was kept"]
        assert not out.exists()
    else:
        assert result.stderr.splitlines() == [(f"error: interrupted; 3 of 25 cells kept in {out / 'map.csv'}: "
                                               f"continue with --resume")]
        assert len((out / "map.csv").read_text().splitlines()) == 1 + 3


def test_sigterm_keeps_the_finished_cells_and_says_where(tmp_path):
    import signal
    import time

    out = tmp_path / "m"
    process = subprocess.Popen([console_script(), "map", "--offset", "0:60:5", "--freq", "3:9:1", "--topology",
                                "pea", "--workers", "1", "--quiet", "--out", str(out)],
                               stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    try:
        deadline = time.monotonic() + 60
        while time.monotonic() < deadline:
            csv = out / "map.csv"
            if csv.exists() and len(csv.read_text().splitlines()) >= 3:
                break
            time.sleep(0.1)
        process.send_signal(signal.SIGTERM)
        stdout, stderr = process.communicate(timeout=30)
    finally:
        process.kill()
    rows = len((out / "map.csv").read_text().splitlines()) - 1
    assert process.returncode == 143 and stdout == "" and "Traceback" not in stderr
    # 143: 128 + SIGTERM, as a shell reports it (Ctrl-C gives 130; cli/interrupts.py)
    # the last line (CasADi may log one line of its own when the signal lands inside IPOPT)
    assert stderr.splitlines()[-1] == (f"error: interrupted; {rows} of 91 cells kept in {out / 'map.csv'}: "
                                       f"continue with --resume")
    assert rows >= 2


def test_resume_drops_duplicated_rows_keeping_the_first(tmp_path):
    out = tmp_path / "m"
    assert run([*RIGID_MAP, "--out", str(out)]).exit_code == 0
    lines = (out / "map.csv").read_text().splitlines()
    fields = lines[1].split(",")
    fields[3] = "123.0"  # a different value for the same cell: the first row must win
    (out / "map.csv").write_text("\n".join([*lines, ",".join(fields)]) + "\n")
    result = run([*RIGID_MAP, "--out", str(out), "--resume"])
    assert result.exit_code == 0, result.stderr
    assert result.stderr.splitlines() == [(f"warning: --resume: {out / 'map.csv'} had 1 duplicated rows; kept the "
                                           f"first of each cell and removed the others from the file")]
    assert (out / "map.csv").read_text().splitlines() == lines


# --- a degenerate optimum ------------------------------------------------------------------------------

def ideal_problem_file(tmp_path):
    """The default bench with no gravity, no friction, no no-load current and an ideal gearbox: a
    pure-inertia task whose resonant spring needs no current at all."""
    from importlib import resources

    text = (resources.files("spring_opt.problems") / "beckerle2017.toml").read_text(encoding="utf-8")
    out = []
    for line in text.splitlines():
        key = line.split("=")[0].strip()
        if key in ("gravity_m_s2", "no_load_current_A") or key.endswith(("_coulomb_Nm", "_viscous_Nms_rad")):
            line = f"{key} = 0.0"
        elif key == "efficiency":
            line = "efficiency = 1.0"
        out.append(line)
    path = tmp_path / "ideal.toml"
    path.write_text("\n".join(out) + "\n", encoding="utf-8")
    return path


def test_zero_rms_current_optimum_reports_success(tmp_path):
    import spring_opt as so
    from spring_opt.model import natural

    path = ideal_problem_file(tmp_path)
    out = assert_json_ok(run(["design", "--offset", "0", "--freq", "6", "--objective", "current_rms",
                              "--problem", str(path), "--topology", "pea,sea,spea,rigid", "--json"]))
    designs = {d["topology"]: d for d in out["designs"]}
    rigid = designs["rigid"]["metrics"]["current_rms_A"]
    for topology in ("pea", "sea", "spea"):
        d = designs[topology]
        assert d["solver"]["status"] == "optimal", d["solver"]
        assert d["solver"]["message"].startswith("degenerate optimum")
        assert d["metrics"]["current_rms_A"] <= 1e-6 * rigid
    problem = so.load_problem(str(path))
    # independent: the springs that put a resonance at 6 rad/s (eq. 5; the SEA's two-inertia resonance)
    assert designs["pea"]["design"]["k_p"] == pytest.approx(natural.k_p_for_system_resonance(problem, 6.0, 0.0),
                                                           rel=1e-6)
    assert designs["sea"]["design"]["k_s"] == pytest.approx(natural.k_s_for_resonance(problem, 6.0, 0.0), rel=1e-3)


# --- help, θ_nl range ----------------------------------------------------------------------------------

def test_top_level_help_gives_each_command_a_whole_sentence():
    result = run(["--help"])
    assert result.exit_code == 0
    from spring_opt.cli.main import cli

    commands = result.stdout.split("Commands:\n", 1)[1].splitlines()
    assert len(commands) == len(cli.commands)  # one line each: nothing wrapped
    for line in commands:
        text = line.split(None, 1)[1]
        assert text.endswith(".") and not text.endswith(("...", "(eqs.", "Figs.")), line


def test_theta_nl_range_widens_the_search():
    def spea(*extra):
        out = assert_json_ok(run([*DESIGN, "--topology", "spea", *extra, "--json"]))
        return out["designs"][0]

    default, wide = spea(), spea("--theta-nl-range", "-360:360")
    assert default["design"]["theta_nl_deg"] == pytest.approx(180.0)  # the premise: on the default bound
    assert -360.0 <= wide["design"]["theta_nl_deg"] <= 360.0
    # a larger feasible set cannot do worse (0.1 % for the exact polish's tolerance)
    assert wide["metrics"]["energy_elec_J"] <= default["metrics"]["energy_elec_J"] * (1 + 1e-3)
    narrow = spea("--theta-nl-range", "0:40")  # no parallel spring pays here: k_p 0, θ_nl null
    theta = narrow["design"]["theta_nl_deg"]
    assert (theta is None and narrow["design"]["k_p"] < 1e-6) or 0.0 <= theta <= 40.0
    assert narrow["metrics"]["energy_elec_J"] >= default["metrics"]["energy_elec_J"] * (1 - 1e-3)


def test_reproduce_says_where_it_writes():
    from pathlib import Path

    help_text = " ".join(run(["reproduce", "--help"]).stdout.split())
    assert "relative to the current directory" in help_text and "[default: reports]" in help_text
    readme = " ".join((Path(__file__).parents[1] / "README.md").read_text(encoding="utf-8").split())
    assert "by default `reports/` in the current directory" in readme


@pytest.mark.parametrize("command", [
    ["design", "--offset", "20", "--freq", "5.5"],  # four topologies: a few tenths of a second even warm
    [*SIMULATE_SEA, "--periods", "1"],
], ids=["design", "simulate"])
def test_long_work_says_it_is_alive(command, monkeypatch):
    import spring_opt.cli.streams

    monkeypatch.setattr(spring_opt.cli.streams, "HEARTBEAT_S", 0.01)  # 20 s in use: every design here is faster
    result = run([*command, "--json"])
    assert_json_ok(result)
    lines = result.stderr.splitlines()
    assert lines, "no heartbeat"
    name = command[0]
    assert all(re.fullmatch(rf"  {name}: still running after \d+ s", line) for line in lines), lines


@pytest.mark.parametrize("as_json", [False, True], ids=["text", "json"])
def test_a_non_finite_result_is_refused_not_printed(as_json, monkeypatch):
    # the accepted ranges keep the model finite; should it still give a NaN, nothing is printed
    import spring_opt.cli.main

    real = spring_opt.cli.main.evaluate

    def with_a_nan(design, task, *, problem):
        result = real(design, task, problem=problem)
        result.metrics["current_rms_A"] = float("nan")
        return result

    monkeypatch.setattr(spring_opt.cli.main, "evaluate", with_a_nan)
    assert_refused(run([*SEA, "--offset", "0", "--freq", "7", *(["--json"] if as_json else [])]), "not finite")
