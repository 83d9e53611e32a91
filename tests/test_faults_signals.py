"""Issue 24, row G: Ctrl-C and SIGTERM in every command give one line `error: interrupted` and exit
130 / 143 (worker pools cleaned up: no "leaked semaphore"); a SIGKILLed map leaves map.json truthful;
messages that name the flag and the range; a closed stdout is an error, not a silent exit 0."""

import json
import os
import signal
import subprocess
import time

import pytest
from cli_runner import run
from test_cli import console_script

SIMULATE_SEA = ["simulate", "--topology", "sea", "--ks", "4", "--offset", "0", "--freq", "7"]


def handles_sigterm(pid: int) -> bool:
    """The process has installed its SIGTERM handler (cli/interrupts.py): bit 15 of SigCgt."""
    try:
        with open(f"/proc/{pid}/status") as f:
            caught = next(line for line in f if line.startswith("SigCgt:"))
    except (OSError, StopIteration):
        return False
    return bool(int(caught.split()[1], 16) & (1 << (signal.SIGTERM - 1)))


def start(args, **kwargs) -> subprocess.Popen:
    return subprocess.Popen([console_script(), *args], stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
                            **kwargs)


def signalled(args, sig, busy_s: float, timeout_s: float = 60.0):
    """Run ``args``, send ``sig`` ``busy_s`` after its handlers are in place (so: inside the computation),
    and return (exit code, stdout, stderr)."""
    proc = start(args)
    deadline = time.monotonic() + timeout_s
    while not handles_sigterm(proc.pid):
        assert proc.poll() is None, proc.communicate()
        assert time.monotonic() < deadline, "no SIGTERM handler installed"
        time.sleep(0.05)
    time.sleep(busy_s)
    assert proc.poll() is None, "the command ended before the signal: make it longer"
    proc.send_signal(sig)
    out, err = proc.communicate(timeout=timeout_s)
    return proc.returncode, out, err


# (command, seconds after the handlers are installed: inside the solver or the integrator)
LONG = {
    "simulate": ([*SIMULATE_SEA, "--periods", "400"], 4.0),
    # the gait's screen: ~14 s warm (the sinusoid's whole select is 2.5 s warm, and ended before the signal)
    "select": (["select", "--trajectory", "gait_knee", "--workers", "2"], 2.5),
    # the gait's robust design: 4-5 s warm (knee_tasks, 1-4 s warm, once ended before the signal)
    "design": (["design", "--trajectory", "gait_knee", "--spring-tolerance", "10"], 1.0),
}


@pytest.mark.parametrize("name, sig, code", [
    ("simulate", signal.SIGINT, 130),   # once "the closed-loop simulation failed (… CV_RHSFUNC_FAIL …)", exit 2
    ("select", signal.SIGTERM, 143),    # once no message and "leaked semaphore" warnings
    ("design", signal.SIGTERM, 143),
    ("design", signal.SIGINT, 130),
], ids=["simulate-ctrl-c", "select-sigterm", "design-sigterm", "design-ctrl-c"])
def test_signal_during_a_command_is_one_line_and_its_exit_code(name, sig, code):
    args, busy_s = LONG[name]
    returncode, out, err = signalled(args, sig, busy_s)
    assert returncode == code, err
    assert err.strip().splitlines() == ["error: interrupted"], err
    assert "leaked semaphore" not in err and "Traceback" not in err
    assert out == ""


def test_interrupt_after_the_solver_swallowed_it_is_still_interrupted(monkeypatch):
    # IPOPT and CVODES turn an interrupt into a status or a failure: the recorded signal decides
    from spring_opt.cli import interrupts, main

    def swallowed(*args, **kwargs):
        interrupts._received.append(signal.SIGTERM)  # as the handler does, without raising into the solver
        raise main.SpringOptError("the closed-loop simulation failed (CV_RHSFUNC_FAIL)")

    import spring_opt.closed_loop.simulate as simulate_module

    monkeypatch.setattr(simulate_module, "simulate", swallowed)
    result = run(SIMULATE_SEA)
    assert result.exit_code == 143
    assert result.stderr.splitlines() == ["error: interrupted"]


def test_sigterm_during_a_map_is_143_and_says_what_was_kept(tmp_path):
    out = tmp_path / "m"
    # 147 cells: a warm machine makes ~35 a second, so the map is still running when the signal comes
    returncode, _, err = signalled(["map", "--offset", "0:60:10", "--freq", "2:12:0.5", "--topology", "sea",
                                    "--workers", "1", "--out", str(out)], signal.SIGTERM, 1.0)
    assert returncode == 143, err
    lines = err.strip().splitlines()
    # the last line says what was kept; before it only the map's own estimate may have been printed
    # (a warm machine reaches the estimate within the 1 s before the signal)
    assert lines[-1].startswith("error: interrupted; "), err
    assert all(line.startswith("estimate:") for line in lines[:-1]), err
    if out.exists():
        meta = json.loads((out / "map.json").read_text())
        # truthful either way: interrupted amid the cells, or complete when the signal came after the
        # last cell (while the figures were drawn), and then the line says every cell was kept
        assert meta["state"] == "interrupted" or (
            meta["state"] == "complete" and f"{meta['cells_done']} of {meta['cells_done']} cells" in lines[-1]), err


def test_sigkilled_map_leaves_map_json_truthful(tmp_path):
    from spring_opt.maps.folder_lock import FolderLock, is_locked
    from spring_opt.maps.map_store import read_map

    out = tmp_path / "m"
    proc = start(["map", "--quiet", "--offset", "0:60:5", "--freq", "2:12:1", "--topology", "sea", "--workers", "1",
                  "--out", str(out)])
    deadline = time.monotonic() + 120
    while not (out / "map.json").exists() or json.loads((out / "map.json").read_text())["cells_done"] == 0:
        assert proc.poll() is None and time.monotonic() < deadline, proc.communicate()
        time.sleep(0.1)
    assert is_locked(out)  # the running map holds its folder
    proc.kill()
    proc.communicate()
    meta = json.loads((out / "map.json").read_text())
    rows = len((out / "map.csv").read_text().splitlines()) - 1
    assert meta["state"] == "running" and meta["pid"] == proc.pid  # what the killed process last wrote
    assert meta["cells_done"] == rows >= 16  # written as the chains finish (16 cells each), not every 10 s
    assert not is_locked(out)  # the kernel dropped the lock with the process
    tmap = read_map(out)
    assert tmap.state == "killed" and tmap.cells_done == rows
    FolderLock.acquire(out).release()  # the next map takes the folder (a --resume)


# --- messages ------------------------------------------------------------------------------------------

def assert_refused(result, *words):
    assert result.exit_code == 2, (result.exit_code, result.stderr)
    lines = result.stderr.splitlines()
    assert len(lines) == 1 and lines[0].startswith("error: "), result.stderr
    for word in words:
        assert word in lines[0], lines[0]


@pytest.mark.parametrize("args, words", [
    (["design", "--offset", "30", "--freq", "6", "--ks-range", "0:10"], ["--ks-range 0: k_s must lie in 0.01 to 10000"]),
    (["natural", "--offset", "30", "--freq", "0"], ["--freq 0", "0.01 to 100 rad/s"]),
    ([*SIMULATE_SEA, "--startup-periods", "0"], ["--startup-periods 0", "at least 2"]),
    ([*SIMULATE_SEA, "--periods", "0"], ["--periods 0", "at least 1"]),
    (["select", "--offset", "30", "--freq", "6", "--ambient", "1000"], ["--ambient 1000", "-273.15", "1000 °C"]),
], ids=["ks-range-0", "natural-freq-0", "startup-periods-0", "periods-0", "ambient-1000"])
def test_message_names_the_flag_and_the_accepted_range(args, words):
    result = run(args)
    assert_refused(result, *words)
    assert "absolute zero" not in result.stderr


def test_coarse_encoder_failure_does_not_suggest_a_higher_sampling_rate():
    # measured: --encoder-cpt 1 and 16 fail at 2000 Hz and at 20 000 Hz alike; 256 runs at both
    result = run([*SIMULATE_SEA, "--sampling-hz", "2000", "--encoder-cpt", "1"])
    assert_refused(result, "--encoder-cpt 1", "counts per turn")
    assert "use a higher --sampling-hz" not in result.stderr and "does not help" in result.stderr


def test_closed_stdout_is_an_error_not_a_silent_exit_0():
    completed = subprocess.run([console_script(), "natural", "--offset", "30", "--kp", "5"], stderr=subprocess.PIPE,
                               text=True, timeout=60, check=False, preexec_fn=lambda: os.close(1))
    assert completed.returncode == 2
    assert completed.stderr.strip().splitlines() == [
        "error: standard output is closed: the results would be lost; redirect it to a file (or to /dev/null)"]


@pytest.mark.parametrize("columns, bar", [(200, 24), (60, None), (30, 0), (12, 0)])
def test_progress_line_fits_the_terminal(columns, bar, monkeypatch):
    # once fixed at ~65 columns: it wrapped, a new line every update, in a narrow terminal
    import io

    from spring_opt.maps.topology_map import Progress

    monkeypatch.setenv("COLUMNS", str(columns))
    stream = io.StringIO()
    progress = Progress(1681, True, stream=stream)
    progress.update(412, force=True, rate=3.1)
    line = stream.getvalue()
    assert line.startswith("\r") and "\n" not in line
    assert len(line) - 1 <= columns - 1  # never the last column: no wrap
    inside = line[line.index("[") + 1:line.index("]")] if "]" in line else ""
    if bar is not None:
        assert len(inside) == bar
    else:
        assert 0 < len(inside) < 24 and len(line) - 1 == columns - 1  # the bar takes what is left
    if columns >= 60:
        assert line.endswith("left ") and "412/1681 cells" in line


def test_readme_says_what_plain_pytest_leaves_out():
    import tomllib
    from pathlib import Path

    root = Path(__file__).resolve().parents[1]
    addopts = tomllib.loads((root / "pyproject.toml").read_text())["tool"]["pytest"]["ini_options"]["addopts"]
    assert addopts == "-m 'not slow'"  # what the README's sentence describes
    readme = " ".join((root / "README.md").read_text(encoding="utf-8").split())
    near = readme[readme.index("&& pytest"):][:400]  # the sentence beside the test command
    assert "Plain `pytest` leaves out the long checks, marked `slow`" in near
    assert "`pytest -m slow`" in near and "`pytest -m ''`" in near


def test_an_interrupt_inside_an_ipopt_solve_waits_for_it():
    """optimise.nlp.solving: the command line's interrupt handler defers its KeyboardInterrupt while an
    IPOPT solve runs (raised inside, CasADi prints a warning line of its own and stops IPOPT); the
    solve raises it as it returns. Outside a solve, nothing is deferred."""
    from spring_opt.optimise.nlp import defer_interrupt, solving

    assert not defer_interrupt()
    with pytest.raises(KeyboardInterrupt):
        with solving():
            assert defer_interrupt()
            finished = True  # the solve's own work goes on to its end
    assert finished
    with solving():  # and the next solve starts clean
        pass


LEAVE = """
import atexit, sys, threading, time
from spring_opt.cli.main import _leave
atexit.register(lambda: print("atexit ran", flush=True))
print("x" * 1_000_000)  # a large result, still in the buffer of a file
if sys.argv[2] == "thread":  # a thread still running: the ordinary exit, which waits for it
    threading.Thread(target=lambda: (time.sleep(0.3), open(sys.argv[3], "w").write("done"))).start()
code = sys.argv[1]
_leave(None if code == "none" else int(code) if code.isdigit() else code)
"""


@pytest.mark.parametrize("code, status", [("none", 0), ("2", 2), ("143", 143), ("bye", 1)])
@pytest.mark.parametrize("thread", ["alone", "thread"])
def test_the_command_line_leaves_with_its_code_and_every_output(tmp_path, code, status, thread):
    """cli.main._leave skips the interpreter's teardown but not what it must do: the exit status of
    the SystemExit code, every byte written to a file, the atexit handlers, a SystemExit message on
    stderr; and with another thread running, the ordinary exit that waits for it."""
    import sys

    out, marker = tmp_path / "out.txt", tmp_path / "thread.txt"
    with open(out, "w") as stdout:
        done = subprocess.run([sys.executable, "-c", LEAVE, code, thread, str(marker)], stdout=stdout,
                              stderr=subprocess.PIPE, text=True, timeout=60)
    assert done.returncode == status, done.stderr
    assert out.read_text() == "x" * 1_000_000 + "\natexit ran\n"
    assert done.stderr == ("bye\n" if code == "bye" else "")
    assert marker.exists() == (thread == "thread") and (thread == "alone" or marker.read_text() == "done")
