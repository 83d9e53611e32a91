"""Issue 24, rows C1-C3: a lock on a map's folder, a Dask cluster that loses its workers or its
scheduler, and the cap on local worker processes. Network only on 127.0.0.1, every wait bounded."""

import json
import subprocess
import sys
import threading
import time

import pytest
from cli_runner import run
from test_cli import console_script

from spring_opt import executors
from spring_opt.maps.folder_lock import LOCK_NAME, FolderLock, is_locked

# 13 × 11 = 143 SEA cells, under maps.PRECOMPILE_CELLS (no compile first): ~1 s a chain of 16 cells
SEA_MAP = ["map", "--quiet", "--offset", "0:60:5", "--freq", "2:12:1", "--topology", "sea"]
RIGID_MAP = ["map", "--quiet", "--offset", "0:40:10", "--freq", "2:10:2", "--topology", "rigid"]


def wait_for(condition, timeout_s: float, what: str, proc=None) -> None:
    deadline = time.monotonic() + timeout_s
    while not condition():
        if proc is not None and proc.poll() is not None:
            raise AssertionError(f"ended before {what}: {proc.communicate()}")
        assert time.monotonic() < deadline, f"no {what} within {timeout_s} s"
        time.sleep(0.1)


def cells_done(out) -> int:
    try:
        return json.loads((out / "map.json").read_text())["cells_done"]
    except (OSError, ValueError, KeyError):
        return 0


def csv_rows(out) -> list[str]:
    return (out / "map.csv").read_text().splitlines()


# --- C1: one map at a time in a folder -------------------------------------------------------------------

def test_second_map_into_a_running_maps_folder_is_refused_in_one_line(tmp_path):
    out = tmp_path / "m"
    first = subprocess.Popen([console_script(), *SEA_MAP, "--workers", "1", "--out", str(out)],
                             stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    try:
        wait_for(lambda: is_locked(out), 60, "lock on the folder", first)
        for extra in ([], ["--resume"]):  # a resume beside a running map would rewrite map.csv under it
            second = subprocess.run([console_script(), *SEA_MAP, "--workers", "1", "--out", str(out), *extra],
                                    capture_output=True, text=True, timeout=120, check=False)
            assert second.returncode == 2 and second.stdout == ""
            assert second.stderr.strip().splitlines() == [
                f"error: --out {out}: another map is writing there (pid {first.pid}); wait for it to end, "
                f"or choose another folder"]
    finally:
        first.terminate()
        first.communicate(timeout=60)
    rows = csv_rows(out)
    assert rows[0].startswith("offset_deg,") and not any(r.startswith("offset_deg,") for r in rows[1:])
    assert len({tuple(r.split(",")[:3]) for r in rows[1:]}) == len(rows) - 1  # every cell once


@pytest.mark.slow  # 15 s; the lock itself is held to the message by the test above
def test_two_maps_started_together_write_one_map(tmp_path):
    # the reproduction: both exited 0, map.csv had two headers and every cell twice
    out = tmp_path / "m"
    procs = [subprocess.Popen([console_script(), *RIGID_MAP, "--workers", "1", "--out", str(out)],
                              stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True) for _ in range(2)]
    results = [(p.wait(timeout=120), *p.communicate()) for p in procs]
    codes = sorted(code for code, _, _ in results)
    assert codes == [0, 2], results  # one map, and one refusal: the lock, or "map.csv exists" after it
    refused = next(err for code, _, err in results if code == 2)
    assert len(refused.strip().splitlines()) == 1 and refused.startswith("error: ")
    rows = csv_rows(out)
    assert len(rows) == 1 + 25 and sum(r.startswith("offset_deg,") for r in rows) == 1
    assert not (out / LOCK_NAME).exists()  # removed by the map that held it


def test_lock_is_released_by_the_kernel_when_its_process_is_killed(tmp_path):
    holder = subprocess.Popen([sys.executable, "-c",
                               "import sys, time; from spring_opt.maps.folder_lock import FolderLock; "
                               "FolderLock.acquire(sys.argv[1]); print('locked', flush=True); time.sleep(60)",
                               str(tmp_path)], stdout=subprocess.PIPE, text=True)
    assert holder.stdout.readline().strip() == "locked"
    assert is_locked(tmp_path)
    with pytest.raises(executors.SpringOptError, match=f"another map is writing there \\(pid {holder.pid}\\)"):
        FolderLock.acquire(tmp_path)
    holder.kill()
    holder.wait(timeout=30)
    assert (tmp_path / LOCK_NAME).exists() and not is_locked(tmp_path)  # the file stays, its lock does not
    lock = FolderLock.acquire(tmp_path)
    assert is_locked(tmp_path)
    lock.release()
    assert not (tmp_path / LOCK_NAME).exists() and not is_locked(tmp_path)


def test_lock_is_released_when_a_map_fails_before_its_first_cell(tmp_path):
    import math

    from spring_opt.maps.topology_map import topology_map

    def failing(pending):
        raise RuntimeError("on_start failed")

    out = tmp_path / "m"
    grid = dict(offsets_rad=[0.0, math.radians(20.0)], freqs_rad_s=[4.0], topologies=("rigid",), out_dir=out,
                workers=1, progress=False, plots=False)
    with pytest.raises(RuntimeError, match="on_start failed"):
        topology_map(**grid, on_start=failing)
    assert not is_locked(out)  # in this process too: the next map is not refused
    assert topology_map(**grid).complete


# --- C2: a Dask cluster on 127.0.0.1 that loses its workers or its scheduler -----------------------------

@pytest.fixture
def dask_cluster(tmp_path):
    """(address, scheduler process, worker process): a scheduler and one worker without a nanny (a killed
    worker stays dead), separate processes on 127.0.0.1."""
    distributed = pytest.importorskip("distributed")
    file = tmp_path / "scheduler.json"
    quiet = {"stdout": subprocess.DEVNULL, "stderr": subprocess.DEVNULL, "cwd": tmp_path}
    scheduler = subprocess.Popen([sys.executable, "-m", "distributed.cli.dask_scheduler", "--host", "127.0.0.1",
                                  "--port", "0", "--no-dashboard", "--scheduler-file", str(file)], **quiet)
    worker = None
    try:
        wait_for(lambda: file.exists() and file.stat().st_size > 0, 60, "scheduler file", scheduler)
        time.sleep(0.2)  # written at once, but read it whole
        address = json.loads(file.read_text())["address"]
        assert address.startswith("tcp://127.0.0.1:")
        worker = subprocess.Popen([sys.executable, "-m", "distributed.cli.dask_worker", address, "--no-nanny",
                                   "--nthreads", "1", "--no-dashboard", "--host", "127.0.0.1"], **quiet)
        with distributed.Client(address, timeout="30s") as client:
            client.wait_for_workers(1, timeout=60)
        yield address, scheduler, worker
    finally:
        for proc in (worker, scheduler):
            if proc is not None:
                proc.kill()
                proc.wait(timeout=30)


def map_on_dask(address, out, kill, monkeypatch, capfd):
    """The SEA map on ``address`` at the command line (in this process); ``kill`` once its first chain is
    in map.csv. (seconds from the kill to the end, the result, fd 2 as written)."""
    monkeypatch.setattr(executors, "WORKERLESS_S", 3.0)  # the default 15 s, shortened for the test
    killed = {}

    def killer():
        deadline = time.monotonic() + 120
        while cells_done(out) == 0 and time.monotonic() < deadline:
            time.sleep(0.1)
        killed["at"] = time.monotonic()
        kill()

    thread = threading.Thread(target=killer, daemon=True)
    thread.start()
    result = run([*SEA_MAP, "--scheduler", address, "--out", str(out)])
    ended = time.monotonic()
    thread.join(10)
    assert "at" in killed, result.stderr
    return ended - killed["at"], result, capfd.readouterr().err


def assert_kept(result, out, phrase):
    assert result.exit_code == 2 and result.stdout == ""
    lines = result.stderr.splitlines()
    assert len(lines) == 1 and phrase in lines[0], result.stderr
    rows = len(csv_rows(out)) - 1
    assert rows >= 16 and lines[0].endswith(f"; {rows} of 143 cells kept in {out / 'map.csv'}: continue with --resume")
    meta = json.loads((out / "map.json").read_text())
    assert meta["state"] == "failed" and meta["cells_done"] == rows
    assert not is_locked(out)


def test_map_whose_dask_workers_are_killed_fails_in_bounded_time_and_keeps_its_cells(dask_cluster, tmp_path,
                                                                                      monkeypatch, capfd):
    address, _, worker = dask_cluster
    out = tmp_path / "m"
    after_s, result, _ = map_on_dask(address, out, worker.kill, monkeypatch, capfd)
    # once > 140 s with no message. Bound: WORKERLESS_S + WATCH_EVERY_S + the cell in flight's RPC
    # (SCHEDULER_TIMEOUT_S at most); the default 15 s gives <= 24 s
    assert after_s <= 3.0 + executors.WATCH_EVERY_S + executors.SCHEDULER_TIMEOUT_S
    assert_kept(result, out, f"the Dask cluster at {address} has had no worker for 3 s")


def test_map_whose_dask_scheduler_is_killed_is_one_line(dask_cluster, tmp_path, monkeypatch, capfd):
    address, scheduler, _ = dask_cluster
    out = tmp_path / "m"
    after_s, result, err = map_on_dask(address, out, scheduler.kill, monkeypatch, capfd)
    assert after_s <= executors.WATCH_EVERY_S + executors.SCHEDULER_TIMEOUT_S + 1.0  # 1 s: the loop's own wait
    assert_kept(result, out, f"the Dask scheduler at {address} was lost")
    assert "Traceback" not in err and "CancelledError" not in err  # Dask's reconnect log stays off stderr


# --- C3: local worker processes capped ------------------------------------------------------------------

def test_workers_are_capped_with_one_warning_line(tmp_path, monkeypatch):
    cap = executors.WORKERS_PER_CORE * executors.default_workers()
    warning = (f"warning: 1000 worker processes are more than {executors.WORKERS_PER_CORE} per core "
               f"({executors.default_workers()} cores here): using {cap} (docs/inputs.md)")
    small = ["map", "--quiet", "--offset", "0:30:10", "--freq", "2:6:2", "--topology", "rigid"]  # one chain
    result = run([*small, "--workers", "1000", "--out", str(tmp_path / "m")])
    assert result.exit_code == 0
    assert result.stderr.splitlines() == [warning]
    assert json.loads((tmp_path / "m" / "map.json").read_text())["workers"] == 1  # 12 cells: one chain, no pool

    import spring_opt.executors

    started = []

    def recorded(workers):  # the pool select would start, run here instead
        started.append(workers)
        return executors._InlineExecutor()

    monkeypatch.setattr(spring_opt.executors, "local_executor", recorded)
    result = run(["select", "--offset", "30", "--freq", "6", "--family", "RE 40", "--topology", "rigid",
                  "--workers", "1000", "--json"])
    assert result.exit_code == 0, result.stderr
    assert started == [cap]
    assert result.stderr.splitlines() == [warning]


def test_capped_workers_keeps_a_number_within_the_cap():
    cap = executors.WORKERS_PER_CORE * executors.default_workers()
    assert [executors.capped_workers(n) for n in range(1, cap + 1)] == list(range(1, cap + 1))  # no warning
    with pytest.warns(UserWarning, match=f"using {cap}"):
        assert executors.capped_workers(cap + 1) == cap
