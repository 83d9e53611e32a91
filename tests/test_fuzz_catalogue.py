"""Catalogue files fuzzed (issue 24): 200 seeded damaged catalogues, each either loaded whole (every
pair's parts present, every value as the column's rule allows) or refused by one SpringOptError line that
names the damaged file. Never another exception, never a part silently lost (a short row is an error)."""

import gzip
import math
import random

import pytest
from test_catalogue import GEAR_HEADER, GEAR_ROW, MOTOR_HEADER, MOTOR_ROW

from spring_opt import SpringOptError
from spring_opt.selection.catalogue import GEAR_COLUMNS, MOTOR_COLUMNS, load_catalogue

CASES = 200
SEED = 20261220
FILES = ("motors.csv", "gears.csv", "combos.txt")
#: Cell values a mutation may write: numbers in and out of every rule, and text that is none.
CELLS = ["", "0", "-1", "1e308", "inf", "-inf", "nan", "NaN", "x", "1,5", '"', "1e-300", " 2 ", "0x10", "١"]


def _tables():
    motors = [MOTOR_HEADER] + [MOTOR_ROW.replace("m1,", f"m{i},", 1) for i in range(1, 4)]
    gears = [GEAR_HEADER] + [GEAR_ROW.replace("g1,", f"g{i},", 1) for i in range(1, 4)]
    combos = ["m1; g1; g2", "m2; g3", "m3; g1"]
    return {"motors.csv": motors, "gears.csv": gears, "combos.txt": combos}


def _mutate(rng: random.Random, lines: list[str], name: str) -> list[str]:
    """One textual damage to one file's lines."""
    kind = rng.choice(["cut", "extra", "cell", "dup_column", "drop_column", "long", "blank", "dup_row",
                       "unknown_part", "swap_header", "quote", "empty"])
    lines = list(lines)
    if not lines:  # emptied by an earlier damage
        return lines
    row = rng.randrange(1, len(lines)) if len(lines) > 1 else 0
    cells = lines[row].split(",")
    if kind == "cut" and len(cells) > 1:
        lines[row] = ",".join(cells[:rng.randrange(1, len(cells))])
    elif kind == "extra":
        lines[row] += "," + rng.choice(CELLS)
    elif kind == "cell" and len(cells) > 2:
        cells[rng.randrange(2, len(cells))] = rng.choice(CELLS)
        lines[row] = ",".join(cells)
    elif kind == "dup_column" and name != "combos.txt":
        header = lines[0].split(",")
        column = rng.choice(header)
        lines = [lines[0] + "," + column] + [line + ",1" for line in lines[1:]]
    elif kind == "drop_column" and name != "combos.txt":
        k = rng.randrange(len(lines[0].split(",")))
        lines = [",".join(c for i, c in enumerate(line.split(",")) if i != k) for line in lines]
    elif kind == "long":
        cells[min(1, len(cells) - 1)] = "y" * rng.choice([1000, 131_073, 200_000])
        lines[row] = ",".join(cells)
    elif kind == "blank":
        lines.insert(rng.randrange(1, len(lines) + 1), "")
    elif kind == "dup_row":
        lines.append(lines[row])
    elif kind == "unknown_part" and name == "combos.txt":
        lines.append(f"m1; nonesuch{rng.randrange(10)}")
    elif kind == "swap_header" and name != "combos.txt":
        header = lines[0].split(",")
        i, j = rng.randrange(len(header)), rng.randrange(len(header))
        header[i], header[j] = header[j], header[i]
        lines[0] = ",".join(header)
    elif kind == "quote":
        lines[row] = lines[row].replace(",", ',"', 1)
    elif kind == "empty":
        lines = []
    return lines


def _write(rng: random.Random, folder, name: str, lines: list[str]) -> None:
    """One file, plain or gzip, and perhaps damaged as bytes (cut gzip, flipped bytes, not UTF-8, BOM)."""
    data = ("\n".join(lines) + ("\n" if lines else "")).encode("utf-8")
    damage = rng.choices(["none", "bom", "latin1", "nul"], weights=[8, 1, 1, 1])[0]
    if damage == "bom":
        data = b"\xef\xbb\xbf" + data
    elif damage == "latin1":
        data = data.replace(b"Test", "Tést".encode("latin-1"), 1) if b"Test" in data else data + b"\xe9"
    elif damage == "nul":
        data = data[:len(data) // 2] + b"\0" + data[len(data) // 2:]
    if rng.random() < 0.4:
        packed = gzip.compress(data)
        how = rng.choice(["whole", "cut", "flip", "crc"])
        if how == "cut":
            packed = packed[:rng.randrange(1, len(packed))]
        elif how == "flip" and len(packed) > 20:
            i = rng.randrange(10, len(packed) - 8)
            packed = packed[:i] + bytes([packed[i] ^ 0xFF]) + packed[i + 1:]
        elif how == "crc":
            packed = packed[:-8] + bytes([packed[-8] ^ 1]) + packed[-7:]
        (folder / (name + ".gz")).write_bytes(packed)
    else:
        (folder / name).write_bytes(data)


def _valid(catalogue) -> None:
    """What a loaded catalogue promises: pairs of known parts, values as each column's rule allows."""
    for motor, gear in catalogue.pairs:
        assert motor in catalogue.motors and gear in catalogue.gears
    for parts, columns in ((catalogue.motors, MOTOR_COLUMNS), (catalogue.gears, GEAR_COLUMNS)):
        for part in parts.values():
            for field_name, rule in columns.values():
                value = getattr(part, field_name)
                if rule == "opt":
                    assert value is None or (math.isfinite(value) and value > 0)
                elif rule == "nonneg":
                    assert math.isfinite(value) and value >= 0
                else:
                    assert math.isfinite(value) and value > 0 and (rule != "eff" or value <= 1)


@pytest.mark.parametrize("index", range(CASES))
def test_a_damaged_catalogue_loads_whole_or_names_the_file(tmp_path, index):
    rng = random.Random(SEED * 1000 + index)
    folder = tmp_path / "cat"
    folder.mkdir()
    tables = _tables()
    damaged = rng.sample(FILES, rng.choice([1, 1, 2]))
    for name in FILES:
        lines = tables[name]
        if name in damaged:
            for _ in range(rng.choice([1, 1, 2])):
                lines = _mutate(rng, lines, name)
        _write(rng, folder, name, lines)
    try:
        catalogue = load_catalogue(folder)
    except SpringOptError as exc:
        message = str(exc)
        assert "\n" not in message and message
        assert any(name in message for name in FILES), message
        return
    _valid(catalogue)
    # nothing silently lost: a motor row of the undamaged motors.csv is either used or counted skipped
    if "motors.csv" not in damaged:
        assert len(catalogue.motors) + catalogue.skipped["motor_rows"] == 3
