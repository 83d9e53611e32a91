"""Issue 24, rows D1-D7: files and data caps. Each row's command refused in one `error:` line that names
the file (and the row and column where there is one), exit 2, nothing on stdout, no traceback."""

import gzip
import math
import os
import stat

import numpy as np
import pytest
from cli_runner import run
from test_catalogue import GEAR_HEADER, GEAR_ROW, MOTOR_HEADER, MOTOR_ROW, write_catalogue
from test_cli_faults import assert_refused

from spring_opt import SpringOptError
from spring_opt.errors import read_input_file
from spring_opt.model.trajectory import MAX_HARMONICS, Trajectory
from spring_opt.selection.catalogue import load_catalogue
from spring_opt.tasks.taskset import MAX_TASKS, TaskSet, load_task_set
from spring_opt.tasks.trajectory_fit import MAX_SAMPLES, fit_trajectory

DESIGN = ["design", "--offset", "30", "--freq", "6", "--topology", "rigid"]
SELECT = ["select", "--offset", "30", "--freq", "6", "--topology", "rigid", "--workers", "1"]


# --- D1: only regular files are read -------------------------------------------------------------------

@pytest.fixture
def fifo(tmp_path):
    def make(name):
        path = tmp_path / name
        os.mkfifo(path)
        return path
    return make


@pytest.mark.parametrize("flag, name, what", [
    ("--problem", "p.toml", "problem file"),
    ("--trajectory", "t.toml", "task file"),
    ("--trajectory", "t.csv", "trajectory file"),
    ("--tasks", "set.toml", "task set"),
])
def test_d1_a_fifo_is_refused_at_once_and_never_blocks(fifo, flag, name, what):
    # a FIFO nobody writes to: the old read blocked forever; the test's own timeout would hang, so the
    # proof that nothing blocks is that this returns at all
    path = fifo(name)
    args = ["design", "--topology", "rigid", flag, str(path)]
    if flag == "--problem":
        args = [*DESIGN, flag, str(path)]
    assert_refused(run(args), str(path), "FIFO", what)


@pytest.mark.parametrize("kind", ["folder", "device"])
def test_d1_a_folder_or_a_device_as_problem_is_refused(tmp_path, kind):
    path = tmp_path / "p.toml" if kind == "folder" else "/dev/null"
    if kind == "folder":
        path.mkdir()
    assert_refused(run([*DESIGN, "--problem", str(path)]), str(path), kind, "only regular files are read")


def test_d1_a_catalogue_file_that_is_a_fifo(tmp_path, fifo):
    folder = write_catalogue(tmp_path / "cat")
    (folder / "combos.txt").unlink()
    fifo("cat/combos.txt")
    assert_refused(run([*SELECT, "--catalogue", str(folder)]), "combos.txt", "FIFO")


def test_d1_the_one_reader_checks_the_open_descriptor(tmp_path):
    """read_input_file on each kind (the one helper every reader uses): regular files are read, others
    refused, and a size cap holds."""
    regular = tmp_path / "a.toml"
    regular.write_bytes(b"x = 1\n")
    assert read_input_file(regular, "problem file") == b"x = 1\n"
    assert stat.S_ISREG(os.stat(regular).st_mode)
    with pytest.raises(SpringOptError, match="more than a problem file may have"):
        read_input_file(regular, "problem file", max_bytes=3)
    with pytest.raises(SpringOptError, match="cannot read problem file"):
        read_input_file(tmp_path / "missing.toml", "problem file")


# --- D2: harmonics of a coefficient file, rows of a CSV ----------------------------------------------

def test_d2_a_coefficient_file_with_too_many_harmonics(tmp_path):
    path = tmp_path / "many.toml"
    values = ", ".join(["0.1"] * 1000)
    path.write_text(f"[trajectory]\nmean_deg = 30\nfreq_rad_s = 6\ncos_deg = [{values}]\nsin_deg = [{values}]\n")
    assert_refused(run(["design", "--trajectory", str(path)]), str(path), "1000 values",
                   f"more than {MAX_HARMONICS} harmonics")
    with pytest.raises(SpringOptError, match=f"at most {MAX_HARMONICS} harmonics"):  # the API's own check
        Trajectory(6.0, 0.5, (0.0,) * (MAX_HARMONICS + 1), (0.0,) * (MAX_HARMONICS + 1))
    Trajectory(6.0, 0.5, (0.0,) * MAX_HARMONICS, (0.01,) * MAX_HARMONICS)  # the cap itself is accepted


def test_d2_a_csv_of_a_million_rows_is_refused_fast(tmp_path):
    import time

    path = tmp_path / "long.csv"
    t = np.arange(1_000_000) * 1e-3
    with open(path, "w") as f:
        f.write("time_s,angle_deg\n")
        f.writelines(f"{ti:.3f},{30 + 15 * math.sin(6 * ti):.4f}\n" for ti in t)
    start = time.perf_counter()
    result = run(["design", "--topology", "rigid", "--trajectory", str(path)])
    elapsed = time.perf_counter() - start
    assert_refused(result, str(path), "1000000 rows", f"more than {MAX_SAMPLES}")
    assert elapsed < 30, elapsed  # 202 s before; reading and counting 16 MB takes a second or two (shared CPU)


def test_d2_the_fit_takes_the_cap_and_refuses_one_more():
    t = np.arange(MAX_SAMPLES + 1) * 1e-3
    y = 0.3 * np.sin(2 * np.pi * t)
    with pytest.raises(SpringOptError, match=f"{MAX_SAMPLES + 1} samples, more than {MAX_SAMPLES}"):
        fit_trajectory(t, y)
    # at the cap with a known period: accepted, and the sinusoid recovered (least squares on exact data:
    # the coefficient to round-off, 1e-9 rad leaves room for the conditioning of 50 000 rows)
    fit = fit_trajectory(t[:-1], y[:-1], period_s=1.0, harmonics=1)
    assert abs(fit.trajectory.sin_rad[0] - 0.3) < 1e-9


# --- D3: task sets -----------------------------------------------------------------------------------

def test_d3_a_task_set_beyond_the_cap(tmp_path):
    path = tmp_path / "big.toml"
    path.write_text("".join(f'[[task]]\nname = "t{i}"\nweight = 1\n[task.trajectory]\noffset_deg = 30\n'
                            f"amplitude_deg = 15\nfreq_rad_s = 6\n" for i in range(MAX_TASKS + 1)))
    assert_refused(run(["design", "--tasks", str(path)]), str(path), f"{MAX_TASKS + 1} tasks", str(MAX_TASKS))
    task = Trajectory.sinusoid(0.5, 0.25, 6.0)
    with pytest.raises(SpringOptError, match=f"at most {MAX_TASKS} tasks"):
        TaskSet((task,) * (MAX_TASKS + 1), (1.0,) * (MAX_TASKS + 1), tuple(f"t{i}" for i in range(MAX_TASKS + 1)))


def test_d3_huge_weights_are_normalised_without_overflow(tmp_path):
    path = tmp_path / "heavy.toml"
    path.write_text("".join(f'[[task]]\nname = "t{i}"\nweight = {w}\n[task.trajectory]\noffset_deg = 30\n'
                            f"amplitude_deg = 15\nfreq_rad_s = {6 + i}\n" for i, w in enumerate(["1e308", "1e308",
                                                                                                  "5e307"])))
    weights = load_task_set(path).weights
    # 1e308 : 1e308 : 5e307 is 2 : 2 : 1, so 0.4, 0.4, 0.2 (to round-off: two divisions, 1e-15)
    assert weights == pytest.approx((0.4, 0.4, 0.2), rel=1e-15)
    assert math.fsum(weights) == pytest.approx(1.0, abs=1e-15)
    tiny = TaskSet((Trajectory.sinusoid(0.5, 0.25, 6.0),) * 2, (5e-324, 5e-324), ("a", "b")).weights
    assert tiny == (0.5, 0.5)  # subnormal weights: scaled by the largest they are 1 : 1 exactly


# --- D4, D5: catalogue files ---------------------------------------------------------------------------

def _gzipped(folder, name="motors.csv"):
    raw = (folder / name).read_bytes()
    (folder / name).unlink()
    (folder / (name + ".gz")).write_bytes(gzip.compress(raw))
    return folder / (name + ".gz")


def test_d4_a_truncated_gzip_is_corrupt_not_interrupted(tmp_path):
    folder = write_catalogue(tmp_path / "cat", motors=[MOTOR_ROW] * 1 + [MOTOR_ROW.replace("m1", f"m{i}")
                                                                        for i in range(2, 200)])
    path = _gzipped(folder)
    data = path.read_bytes()
    path.write_bytes(data[:len(data) // 2])
    result = run([*SELECT, "--catalogue", str(folder)])
    assert_refused(result, str(path), "corrupt or truncated gzip")
    assert "interrupted" not in result.stderr and result.exit_code != 130


@pytest.mark.parametrize("damage", ["bytes", "crc", "not gzip"])
def test_d4_a_corrupt_gzip(tmp_path, damage):
    folder = write_catalogue(tmp_path / "cat")
    path = _gzipped(folder)
    data = bytearray(path.read_bytes())
    if damage == "bytes":
        data[12:20] = b"\xff" * 8
    elif damage == "crc":
        data[-8] ^= 0xFF
    else:
        data = bytearray(b"plain text, no gzip")
    path.write_bytes(bytes(data))
    with pytest.raises(SpringOptError, match=r"motors\.csv\.gz: corrupt or truncated gzip"):
        load_catalogue(folder)


def test_d4_an_overlong_field_names_file_and_row(tmp_path):
    long_row = MOTOR_ROW.replace('"Test motor"', "x" * 200_000).replace("m1,", "m2,", 1)
    folder = write_catalogue(tmp_path / "cat", motors=[MOTOR_ROW, long_row])
    assert_refused(run([*SELECT, "--catalogue", str(folder)]), "motors.csv: row 3", "longer than")


def test_d5_a_column_twice_is_refused(tmp_path):
    folder = write_catalogue(tmp_path / "cat", motors=[MOTOR_ROW + ",1.0"], motor_header=MOTOR_HEADER + ",R")
    assert_refused(run([*SELECT, "--catalogue", str(folder)]), "motors.csv: row 1", "'R' appears twice")


@pytest.mark.parametrize("table", ["motors", "gears"])
def test_d5_a_short_row_is_refused_not_skipped_as_a_placeholder(tmp_path, table):
    rows = {"motors": MOTOR_ROW, "gears": GEAR_ROW}
    header = (MOTOR_HEADER if table == "motors" else GEAR_HEADER).split(",")
    cut = ",".join(rows[table].split(",")[:-3])  # the last three fields missing (Description holds no comma)
    folder = write_catalogue(tmp_path / "cat", **{table: [cut]})
    assert_refused(run([*SELECT, "--catalogue", str(folder)]), f"{table}.csv: row 2",
                   f"column {header[-3]}: missing")


def test_d5_a_real_placeholder_row_is_still_skipped(tmp_path):
    """A full row with an empty required value (the catalogue's placeholder) is skipped and counted,
    and a row with more fields than the header is refused."""
    placeholder = MOTOR_ROW.replace("m1,", "m2,", 1).replace(",1.76,", ",,", 1)  # R empty
    folder = write_catalogue(tmp_path / "cat", motors=[MOTOR_ROW, placeholder], combos=["m1; g1", "m2; g1"])
    catalogue = load_catalogue(folder)
    assert set(catalogue.motors) == {"m1"} and catalogue.skipped["motor_rows"] == 1
    folder = write_catalogue(tmp_path / "cat2", motors=[MOTOR_ROW + ",7"])
    with pytest.raises(SpringOptError, match="motors.csv: row 2: 18 fields, more than the header's 17"):
        load_catalogue(folder)


# --- D6, D7: what a map writes, checked before computing ----------------------------------------------

MAP = ["map", "--quiet", "--offset", "0:10:10", "--freq", "6", "--topology", "rigid", "--workers", "1"]


@pytest.fixture(scope="module")
def small_map(tmp_path_factory):
    """A finished two-cell rigid map (about a second), copied by each test that damages it."""
    out = tmp_path_factory.mktemp("map") / "M"
    result = run([*MAP, "--out", str(out)])
    assert result.exit_code == 0, result.stderr
    return out


def _copy(small_map, tmp_path):
    import shutil

    return shutil.copytree(small_map, tmp_path / "M")


@pytest.mark.parametrize("name", ["map.json.tmp", "map.json", "map.csv.tmp"])
def test_d6_resume_refuses_a_folder_where_a_file_is_written(small_map, tmp_path, name):
    out = _copy(small_map, tmp_path)
    if (out / name).exists():
        (out / name).unlink()
    (out / name).mkdir()
    before = (out / "map.csv").read_bytes() if (out / "map.csv").exists() else None
    assert_refused(run([*MAP, "--out", str(out), "--resume"]), f"{out / name}: is a folder")
    assert (out / "map.csv").read_bytes() == before
    assert sorted(p.name for p in out.iterdir() if p.name.endswith(".tmp") and p.is_file()) == []


def test_d6_resume_refuses_an_unwritable_map_csv_before_computing(small_map, tmp_path, monkeypatch):
    """map.csv that cannot be opened for appending. As root no permission bit refuses a write, so the
    refusal is made by the open itself: map_store's ``open`` raises PermissionError for map.csv in
    r+b or a mode (what a read-only file gives an ordinary user); also chmod 444 when not root."""
    import builtins

    from spring_opt.maps import map_store

    out = _copy(small_map, tmp_path)
    csv_path = out / "map.csv"
    before = csv_path.read_bytes()
    if os.geteuid() != 0:
        csv_path.chmod(0o444)
    else:
        def read_only_open(file, mode="r", *args, **kwargs):
            if os.fspath(file) == os.fspath(csv_path) and mode in ("r+b", "a"):
                raise PermissionError(13, "Permission denied", os.fspath(file))
            return builtins.open(file, mode, *args, **kwargs)
        monkeypatch.setattr(map_store, "open", read_only_open, raising=False)
    computed = []
    monkeypatch.setattr(map_store.MapStore, "start", lambda *a, **k: computed.append(1))
    assert_refused(run([*MAP, "--out", str(out), "--resume"]), str(csv_path), "cannot write",
                   "nothing was computed")
    assert computed == [] and csv_path.read_bytes() == before


def test_d6_a_failed_save_leaves_no_tmp(tmp_path):
    from spring_opt.maps.map_store import _write_json

    target = tmp_path / "map.json"
    target.mkdir()  # os.replace onto a folder fails after the .tmp is written
    with pytest.raises(SpringOptError, match="map.json: cannot write"):
        _write_json(target, {"a": 1})
    assert not (tmp_path / "map.json.tmp").exists()


def test_d7_an_empty_out_is_refused(tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    assert_refused(run([*MAP, "--out", ""]), "--out ''", "empty")
    assert list(tmp_path.iterdir()) == []  # nothing written into the current folder
    from spring_opt.maps.topology_map import topology_map

    with pytest.raises(SpringOptError, match="out_dir is empty"):
        topology_map([0.0], [6.0], amplitudes_rad=[0.2], topologies=("rigid",), out_dir="", workers=1)


@pytest.mark.parametrize("below", ["", "sub"])
def test_d7_out_through_a_dangling_symlink(tmp_path, below):
    link = tmp_path / "link"
    link.symlink_to(tmp_path / "gone")
    out = link / below if below else link
    assert_refused(run([*MAP, "--out", str(out)]), f"{link} is a symbolic link", "does not exist")


def test_d5_an_empty_value_where_zero_is_allowed_is_a_placeholder_too(tmp_path):
    """L (inductance, 0 allowed) left empty: the row is a placeholder, not a motor whose L is None
    (found by the catalogue fuzz test)."""
    cells = MOTOR_ROW.split(",")
    cells[MOTOR_HEADER.split(",").index("L")] = ""
    folder = write_catalogue(tmp_path / "cat", motors=[MOTOR_ROW, ",".join(cells).replace("m1,", "m2,", 1)],
                             combos=["m1; g1", "m2; g1"])
    catalogue = load_catalogue(folder)
    assert set(catalogue.motors) == {"m1"} and catalogue.skipped == {"motor_rows": 1, "gear_rows": 0, "pairs": 1}


def test_d6_resume_refuses_a_fifo_as_map_csv(small_map, tmp_path):
    out = _copy(small_map, tmp_path)
    (out / "map.csv").unlink()
    os.mkfifo(out / "map.csv")  # the read of --resume would wait for a writer forever
    assert_refused(run([*MAP, "--out", str(out), "--resume"]), "map.csv", "not a regular file")
