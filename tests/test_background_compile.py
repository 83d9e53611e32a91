"""Compiling without waiting (issue 22 part 3, issue 24 A3/A4): a compile runs in the background, the
callers go on interpreted and switch to the library when it appears, with the same results; a killed
or hanging compile costs nothing. The compiled Functions are checked against the interpreted ones
(the independent reference): the same operations compiled without -ffast-math, so the results must
agree to round-off (1e-12 relative; in practice bit for bit)."""

import csv
import math
import os
import shutil
import signal
import subprocess
import sys
import time

import casadi as ca
import numpy as np
import pytest

import spring_opt as so
from spring_opt.maps import topology_map as maps
from spring_opt.model import compiled
from spring_opt.optimise import case, design

PROBLEM = so.load_problem()
#: Relative agreement of every result, interpreted against compiled: the same IEEE operations in the
#: same order, so round-off at most (bit for bit in practice).
RTOL = 1e-12


def _square():
    x = ca.SX.sym("x")
    return ca.Function("square", [x], [x ** 2 + 1])


def _script(path, body: str) -> str:
    path.write_text("#!/bin/sh\n" + body + "\n")
    path.chmod(0o755)
    return str(path)


def test_start_returns_at_once_and_lookup_switches_when_the_library_appears(compile_cache, tmp_path, monkeypatch):
    slow_cc = _script(tmp_path / "slow-cc", f'sleep 3; exec {compiled._compiler()} "$@"')
    monkeypatch.setattr(compiled, "_compiler", lambda: slow_cc)
    fn = _square()
    t0 = time.monotonic()
    pending = compiled.start([(fn, "background")])
    assert time.monotonic() - t0 < 2.0  # the compiler sleeps 3 s first: start did not wait for it
    assert pending.count == 1 and not pending.ready()
    assert compiled.lookup(fn, "background") is fn and compiled.interpreted() == 1
    assert not compiled.refresh()  # nothing appeared yet
    assert pending.wait(120) == 1 and pending.ready()
    assert compiled.refresh()  # the library appeared: the registered caches are cleared
    fast = compiled.lookup(fn, "background")
    assert fast.is_a("External") and compiled.interpreted() == 0
    assert float(fast(3.0)) == float(fn(3.0)) == 10.0
    assert not list(compile_cache.glob(f"{compiled.BUILD_PREFIX}*"))  # the build folder went with the compile


def test_a_compile_in_flight_is_not_started_twice(compile_cache, tmp_path, monkeypatch):
    slow_cc = _script(tmp_path / "slow-cc", f'sleep 2; exec {compiled._compiler()} "$@"')
    monkeypatch.setattr(compiled, "_compiler", lambda: slow_cc)
    first = compiled.start([(_square(), "once")])
    again = compiled.start([(_square(), "once")])
    assert again.jobs == first.jobs and len(list(compile_cache.glob(f"{compiled.BUILD_PREFIX}*"))) == 1
    assert first.wait(120) == 1
    assert compiled.start([(_square(), "once")]).count == 0  # cached now


def _hanging_compiler(tmp_path, pid_file) -> str:
    return _script(tmp_path / "cc-hangs", f"echo $$ > {pid_file}; sleep 600")


def _gone(pid: int, within_s: float) -> bool:
    deadline = time.monotonic() + within_s
    while time.monotonic() < deadline:
        try:
            os.kill(pid, 0)
        except ProcessLookupError:
            return True
        time.sleep(0.1)
    return False


def test_a_killed_run_leaves_no_compiler_and_its_build_folder_goes_at_the_next_start(compile_cache, tmp_path):
    """SIGKILL during a background compile: the compiler dies with its process (its supervisor kills
    the whole group, cc1 included), and the next start removes the build folder the kill left."""
    pid_file = tmp_path / "compiler.pid"
    code = ("import os, sys, time, casadi as ca; import spring_opt.model.compiled as c\n"
            f"c._compiler = lambda: {_hanging_compiler(tmp_path, pid_file)!r}\n"
            "x = ca.SX.sym('x'); c.start([(ca.Function('f', [x], [x + 1]), 'killed')])\n"
            "print('started', flush=True); time.sleep(600)\n")
    child = subprocess.Popen([sys.executable, "-c", code], stdout=subprocess.PIPE, text=True,
                             env={**os.environ, "SPRING_OPT_CACHE": str(compile_cache)})
    try:
        assert child.stdout.readline().strip() == "started"
        deadline = time.monotonic() + 60
        while not pid_file.is_file() or not pid_file.read_text().strip():
            assert time.monotonic() < deadline, "the compiler never started"
            time.sleep(0.1)
        assert len(list(compile_cache.glob(f"{compiled.BUILD_PREFIX}*"))) == 1
    finally:
        child.send_signal(signal.SIGKILL)
        child.wait()
    assert _gone(int(pid_file.read_text()), 10.0)  # the supervisor polls every 0.2 s
    assert compiled.start([(_square(), "already-there")]).wait(120) == 1  # the next start
    assert not list(compile_cache.glob(f"{compiled.BUILD_PREFIX}*"))


def test_exit_does_not_wait_for_a_compile(compile_cache, tmp_path):
    """A process that ends while its compile runs exits at once, the compiler stopped, no build folder."""
    pid_file = tmp_path / "compiler.pid"
    code = ("import time, casadi as ca; import spring_opt.model.compiled as c\n"
            f"c._compiler = lambda: {_hanging_compiler(tmp_path, pid_file)!r}\n"
            "x = ca.SX.sym('x'); c.start([(ca.Function('f', [x], [x + 1]), 'at-exit')])\n"
            "while not __import__('os').path.exists(" + repr(str(pid_file)) + "): time.sleep(0.05)\n")
    t0 = time.monotonic()
    subprocess.run([sys.executable, "-c", code], check=True, timeout=120,
                   env={**os.environ, "SPRING_OPT_CACHE": str(compile_cache)})
    assert time.monotonic() - t0 < 60  # the compiler sleeps 600 s
    assert _gone(int(pid_file.read_text()), 5.0)
    assert not list(compile_cache.glob(f"{compiled.BUILD_PREFIX}*"))


# --- the same results, interpreted, compiled, and switching mid-run ------------------------------------

MAP = dict(offsets_rad=np.radians([10.0, 40.0]), freqs_rad_s=[4.0, 6.5, 9.0], topologies=("pea", "sea", "rigid"),
           workers=1, progress=False, chain_cells=3)
TASKS = [so.Trajectory.sinusoid(math.radians(o), math.radians(a), w) for o, a, w in ((30, 15, 6), (5, 25, 9.5))]


@pytest.fixture(scope="module")
def library(tmp_path_factory):
    """A cache holding the SEA objective's library, compiled once (the Function the map and design
    call most; the others stay interpreted, which a cell with both kinds also tests)."""
    if not compiled.enabled():
        pytest.skip("no C compiler")
    folder = tmp_path_factory.mktemp("library")
    saved = os.environ.get("SPRING_OPT_CACHE")
    os.environ["SPRING_OPT_CACHE"] = str(folder)
    try:
        sea = design.compiled_functions(PROBLEM, ("sea",), "energy_elec", 1)[:2]  # its common and design parts
        assert compiled.ensure_compiled(sea) == 2
    finally:
        if saved is None:
            os.environ.pop("SPRING_OPT_CACHE")
        else:
            os.environ["SPRING_OPT_CACHE"] = saved
    return folder, sea[0]


def _sea_is_compiled() -> bool:
    return compiled.runs_compiled(case.objective_function(PROBLEM, "sea", "energy_elec", 1, ()))


def _run_with(mode: str, folder, library, monkeypatch, run):
    """``run()`` with the library absent (compiling off), present, or appearing after the first
    refresh (its files copied in, as a background compile puts them); returns (result, whether the
    SEA objective ran compiled, per refresh)."""
    monkeypatch.setenv("SPRING_OPT_CACHE", str(folder))
    monkeypatch.setenv("SPRING_OPT_COMPILE", "0" if mode == "absent" else "1")
    monkeypatch.setattr(design, "DESIGN_COMPILE_AFTER_S", math.inf)  # nothing compiles here but the copy below
    folder.mkdir(parents=True, exist_ok=True)
    source, _ = library
    if mode == "present":
        for path in source.iterdir():
            shutil.copy(path, folder / path.name)
    seen, refresh = [], compiled.refresh

    def copying_refresh():
        if mode == "switch" and len(seen) == 1:
            for path in sorted(source.iterdir(), key=lambda p: p.suffix == ".so"):  # the library last
                shutil.copy(path, folder / path.name)
        changed = refresh()
        seen.append(_sea_is_compiled())
        return changed

    monkeypatch.setattr(compiled, "refresh", copying_refresh)
    case.objective_function.cache_clear()
    design.period_functions.cache_clear()
    try:
        return run(), seen
    finally:
        case.objective_function.cache_clear()
        design.period_functions.cache_clear()


def _rows(path) -> list[dict]:
    with open(path, newline="", encoding="utf-8") as f:
        return list(csv.DictReader(f))


def _assert_same_rows(ours: list[dict], reference: list[dict]) -> None:
    assert len(ours) == len(reference)
    for row, ref in zip(ours, reference, strict=True):
        assert row.keys() == ref.keys()
        for column, text in ref.items():
            try:
                expected = float(text)
            except ValueError:
                assert row[column] == text, column
                continue
            assert float(row[column]) == pytest.approx(expected, rel=RTOL, abs=0.0, nan_ok=True), column


def test_a_map_gives_the_same_cells_interpreted_compiled_and_switching(library, tmp_path, monkeypatch):
    out = {}
    for mode in ("absent", "present", "switch"):
        _, seen = _run_with(mode, tmp_path / mode, library, monkeypatch,
                            lambda m=mode: maps.topology_map(**MAP, out_dir=tmp_path / f"map_{m}", plots=False))
        out[mode] = _rows(tmp_path / f"map_{mode}" / "map.csv")
        if mode == "absent":
            assert not any(seen)
        elif mode == "present":
            assert all(seen)
        else:  # the first cell interpreted, the library taken over from the second on
            assert seen[0] is False and all(seen[1:]) and len(seen) == 6
    _assert_same_rows(out["present"], out["absent"])
    _assert_same_rows(out["switch"], out["absent"])


def _study_numbers(studies) -> dict:
    numbers = {}
    for k, study in enumerate(studies):
        for t, d in {**study.designs, **study.rules}.items():
            numbers[(k, t, "fun")] = d.fun
            numbers |= {(k, t, name): value for name, value in d.design.to_dict().items() if value is not None}
            numbers |= {(k, t, name): value for name, value in d.metrics.items()}
    return numbers


def test_design_gives_the_same_designs_interpreted_compiled_and_switching(library, tmp_path, monkeypatch):
    def run():
        return [so.design(task, problem=PROBLEM) for task in TASKS]

    results = {}
    for mode in ("absent", "present", "switch"):
        studies, seen = _run_with(mode, tmp_path / mode, library, monkeypatch, run)
        results[mode] = _study_numbers(studies)
        assert seen == {"absent": [False, False], "present": [True, True], "switch": [False, True]}[mode]
    for mode in ("present", "switch"):
        assert results[mode].keys() == results["absent"].keys()
        for key, expected in results["absent"].items():
            assert results[mode][key] == pytest.approx(expected, rel=RTOL, abs=0.0, nan_ok=True), key


def test_a_hanging_compiler_does_not_delay_a_map(tmp_path, monkeypatch):
    """CC a script that sleeps: the map runs interpreted and ends in about the interpreted time, the
    compile left running in the background (and stopped here, its build folder removed)."""
    if not compiled.enabled():
        pytest.skip("no C compiler")
    monkeypatch.setattr(compiled, "_warned", set())
    monkeypatch.setattr(maps, "PRECOMPILE_CELLS", 0)  # this small map compiles too
    grid = dict(MAP, topologies=("sea", "rigid"))
    monkeypatch.setenv("SPRING_OPT_COMPILE", "0")
    maps.topology_map(**grid, out_dir=tmp_path / "warm_up", plots=False)  # the NLP builds, not timed
    t0 = time.perf_counter()
    maps.topology_map(**grid, out_dir=tmp_path / "interpreted", plots=False)
    interpreted_s = time.perf_counter() - t0
    monkeypatch.setenv("SPRING_OPT_COMPILE", "1")
    monkeypatch.setenv("SPRING_OPT_CACHE", str(tmp_path / "cache"))
    monkeypatch.setattr(compiled, "_compiler", lambda: _script(tmp_path / "cc-sleeps", "sleep 600"))
    try:
        t0 = time.perf_counter()
        maps.topology_map(**grid, out_dir=tmp_path / "hanging", plots=False)
        hanging_s = time.perf_counter() - t0
        assert list((tmp_path / "cache").glob(f"{compiled.BUILD_PREFIX}*"))  # the compile still runs
    finally:
        compiled.stop()
    assert not list((tmp_path / "cache").glob(f"{compiled.BUILD_PREFIX}*"))
    # the margin: generating the C code of three Functions in this thread (about 0.3 s each on a quiet
    # core) and a machine shared with other jobs
    assert hanging_s <= 1.5 * interpreted_s + 5.0, (hanging_s, interpreted_s)
    _assert_same_rows(_rows(tmp_path / "hanging" / "map.csv"), _rows(tmp_path / "interpreted" / "map.csv"))


# --- A4: the compile shows itself in the progress and the estimate ---------------------------------------

# 45 cells: chains of 32 and 13
RIGID_MAP = ["map", "--offset", "0:40:10", "--freq", "2:10:1", "--topology", "rigid", "--workers", "1"]


def test_a_map_says_it_compiles_and_when_the_library_took_over(compile_cache, tmp_path, monkeypatch):
    """The map's stderr (not a terminal: no bar, the message lines and the estimate): the compile is
    announced before the first cell, its end when the parent sees it, and the estimate names the
    interpreted rate it used. The compile here is of a small Function, and the third cell waits for
    it, so that it ends while the map runs; --quiet prints none of it."""
    from cli_runner import run

    monkeypatch.setattr(maps, "PRECOMPILE_CELLS", 0)
    box = {}

    def compile_small(**_):
        box["pending"] = compiled.start([(_square(), f"a4-{len(box)}")])
        return box["pending"]

    solve = maps.solve_cell

    def waiting_solve(job):
        if job.index == (0, 0, 2):
            box["pending"].wait(300)  # a loaded machine: the supervisor imports CasADi, then cc
        return solve(job)

    monkeypatch.setattr(design, "compile_in_background", compile_small)
    monkeypatch.setattr(maps, "solve_cell", waiting_solve)
    result = run([*RIGID_MAP, "--out", str(tmp_path / "m")])
    assert result.exit_code == 0, result.stderr
    lines = [line for line in result.stderr.splitlines() if line.strip()]
    assert [line.strip() for line in lines[:1]] == [
        "compiling 1 kernel in the background; the cells run interpreted meanwhile"]
    assert any(line.strip().startswith("compiled 1 of 1 kernel in ") and "switch to them" in line
               for line in lines[1:]), result.stderr
    estimate = [line for line in lines if "estimate:" in line]
    assert len(estimate) == 1 and "(from the first 32, interpreted)" in estimate[0], result.stderr
    quiet = run([*RIGID_MAP, "--out", str(tmp_path / "q"), "--quiet"])
    assert quiet.exit_code == 0 and quiet.stderr == ""


def test_a_map_says_when_the_compile_gave_nothing(compile_cache, tmp_path, monkeypatch):
    from cli_runner import run

    monkeypatch.setattr(maps, "PRECOMPILE_CELLS", 0)
    monkeypatch.setattr(compiled, "_compiler", lambda: _script(tmp_path / "cc-fails", "exit 1"))
    box = {}
    monkeypatch.setattr(design, "compile_in_background",
                        lambda **_: box.setdefault("pending", compiled.start([(_square(), "a4-fails")])))
    solve = maps.solve_cell
    monkeypatch.setattr(maps, "solve_cell", lambda job: (box["pending"].wait(120), solve(job))[1])
    result = run([*RIGID_MAP, "--out", str(tmp_path / "m")])
    assert result.exit_code == 0, result.stderr
    assert "the compile gave no library after" in result.stderr and "stays interpreted" in result.stderr


def test_the_estimate_is_redone_at_the_compiled_rate():
    """Progress: the one estimate at the interpreted rate, then one more when the mode turns compiled;
    the times are total / rate and left / rate (here 100 cells at 1 and at 4 cells/s)."""
    import io

    stream = io.StringIO()
    bar = maps.Progress(100, False, stream, estimate_after=8)
    bar.update(8, rate=1.0, mode="interpreted")
    bar.update(20, rate=1.0, mode="interpreted")
    bar.update(24, rate=4.0, mode="compiled")
    bar.update(40, rate=4.0, mode="compiled")
    lines = [line.strip() for line in stream.getvalue().splitlines() if line.strip()]  # "\r" starts each
    assert lines == [
        "estimate: 100 cells at 1 cells/s (from the first 8, interpreted): 1m40s in all, 1m32s left",
        "estimate: 100 cells at 4 cells/s (compiled, after 24): 25s in all, 19s left"]


def test_the_cell_rate_is_the_compiled_cells_once_there_are_any():
    rate = maps.CellRate(2)
    cells = [{"worker": 1, "wall_s": 9.0, "interpreted": True}]  # a worker's first cell: left out
    cells += [{"worker": 1, "wall_s": 0.5, "interpreted": True}] * 4
    rate_cells = list(cells)
    for result in rate_cells:
        rate.add(result)
    assert rate.mode == "interpreted" and rate.cells_per_s() == pytest.approx(2 * 4 / 2.0, rel=1e-12)
    for result in [{"worker": 1, "wall_s": 0.1, "interpreted": False}] * 3:
        rate.add(result)
    assert rate.mode == "compiled" and rate.cells_per_s() == pytest.approx(2 * 3 / 0.3, rel=1e-12)


def test_design_compiles_in_the_background_once_it_has_designed_long_enough(compile_cache, monkeypatch):
    """A design whose Functions have not yet had DESIGN_COMPILE_AFTER_CALLS calls and
    DESIGN_COMPILE_AFTER_S on them interpreted starts no compile (a one-shot CLI design; a task set's
    two one-harmonic members); the next call after that does, once; another problem counts apart."""
    started = []
    monkeypatch.setattr(design, "compile_in_background", lambda **kw: started.append(kw["problem"]))
    monkeypatch.setattr(design, "_design_time", {})
    monkeypatch.setattr(design, "_design_started", set())
    monkeypatch.setattr(design, "DESIGN_COMPILE_AFTER_S", 1e-9)  # any finished call is long enough
    task = TASKS[0]
    heavier = PROBLEM.replace(mass_kg=PROBLEM.mass_kg * 1.1)
    for _ in range(design.DESIGN_COMPILE_AFTER_CALLS):
        so.design(task, problem=PROBLEM, topologies=("rigid",))
    assert started == []
    so.design(task, problem=PROBLEM, topologies=("rigid",))
    so.design(task, problem=PROBLEM, topologies=("rigid",))
    assert started == [PROBLEM]
    for _ in range(design.DESIGN_COMPILE_AFTER_CALLS + 1):
        so.design(task, problem=heavier, topologies=("rigid",))
    assert started == [PROBLEM, heavier]
    monkeypatch.setattr(design, "DESIGN_COMPILE_AFTER_S", 1e9)  # the default's sense: a one-shot never compiles
    monkeypatch.setattr(design, "_design_time", {})
    monkeypatch.setattr(design, "_design_started", set())
    for _ in range(2):
        so.design(task, problem=PROBLEM, topologies=("rigid",))
    assert started == [PROBLEM, heavier]
