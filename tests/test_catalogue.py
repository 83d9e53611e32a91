"""Catalogues: the built-in maxon2019 and user folders, one-line errors naming file, row and column."""

import gzip
import math

import pytest

from spring_opt import SpringOptError
from spring_opt.selection.catalogue import load_catalogue

MOTOR_HEADER = ("Product_Number,Description,V,R,L,inertia,mass,k_t,k_e,I_nom,omega_nl,I_nl,R_wh,R_ha,"
                "omega_max,Stall_torque,Price")
GEAR_HEADER = ("Product_Number,Description,Gearhead_type,alpha,eta,inertia,Stages,Max_cont_torque,"
               "Max_int_torque,Direction,mass,Recommended,Price")
#: The default problem's motor (maxon DCX 35 L) and gearhead (338:3, 72 %), ratings generous.
#: The default problem's DCX 35 L as a catalogue row (its no-load values as in problems/beckerle2017.toml).
MOTOR_ROW = (f'm1,"Test motor",48,1.76,0.000658,9.95e-06,0.38,0.0683,0.0683,2,{6670 * 2 * math.pi / 60!r},'
             "0.0586,2.1,6.98,1300,10,261")
GEAR_ROW = f'g1,"Test gearhead",GPX ,{338 / 3!r},0.72,5e-07,3,10,15,= ,0.3,1,300'


def write_catalogue(folder, motors=(MOTOR_ROW,), gears=(GEAR_ROW,), combos=("m1; g1",), motor_header=MOTOR_HEADER,
                    gear_header=GEAR_HEADER):
    folder.mkdir(parents=True, exist_ok=True)
    (folder / "motors.csv").write_text("\n".join([motor_header, *motors]) + "\n", encoding="utf-8")
    (folder / "gears.csv").write_text("\n".join([gear_header, *gears]) + "\n", encoding="utf-8")
    (folder / "combos.txt").write_text("\n".join(combos) + "\n", encoding="utf-8")
    return folder


def test_builtin_catalogue():
    c = load_catalogue("maxon2019")
    assert (len(c.motors), len(c.gears), len(c.pairs)) == (640, 1884, 6948)
    assert c.skipped == {"motor_rows": 0, "gear_rows": 2, "pairs": 0}  # two gearheads with NaN ratings
    motor, gear = c.pair(0)
    assert motor.part == "606793" and gear.part == "223080" and gear.ratio == 3.5 and gear.efficiency == 0.91
    # the DCX 35 L 48 V winding of the default problem is listed, without a part number or gearheads
    dcx = c.motors["unknown_285"]
    assert "DCX 35 L" in dcx.description and dcx.k_t_Nm_A == 0.0683 and dcx.R_ohm == 1.76
    assert not any(m == "unknown_285" for m, _ in c.pairs)


def test_user_catalogue_and_gzip(tmp_path):
    c = load_catalogue(write_catalogue(tmp_path / "cat"))
    assert c.name == "cat" and c.pairs == (("m1", "g1"),)
    motor, gear = c.pair(0)
    assert motor.k_t_Nm_A == 0.0683 and gear.ratio == pytest.approx(338 / 3, rel=1e-15)
    for name in ("motors.csv", "gears.csv", "combos.txt"):
        path = tmp_path / "cat" / name
        (tmp_path / "gz").mkdir(exist_ok=True)
        (tmp_path / "gz" / (name + ".gz")).write_bytes(gzip.compress(path.read_bytes()))
    assert load_catalogue(tmp_path / "gz").pairs == c.pairs


def test_placeholders_are_skipped_and_counted(tmp_path):
    placeholder_motor = MOTOR_ROW.replace("m1,", "m2,").replace(",1.76,", ",0,")   # R = 0
    placeholder_gear = GEAR_ROW.replace("g1,", "g2,").replace(",10,15,", ",nan,15,")  # no rating
    c = load_catalogue(write_catalogue(tmp_path, motors=(MOTOR_ROW, placeholder_motor),
                                       gears=(GEAR_ROW, placeholder_gear), combos=("m1; g1; g2", "m2; g1")))
    assert c.pairs == (("m1", "g1"),)
    assert c.skipped == {"motor_rows": 1, "gear_rows": 1, "pairs": 2}


def bad(tmp_path, **changes):
    write_catalogue(tmp_path, **changes)
    with pytest.raises(SpringOptError) as info:
        load_catalogue(tmp_path)
    message = str(info.value)
    assert "\n" not in message
    return message


@pytest.mark.parametrize("changes, words", [
    ({"motor_header": MOTOR_HEADER.replace(",k_t,", ",kt,")}, ["motors.csv", "missing column 'k_t'"]),
    ({"motors": (MOTOR_ROW.replace(",1.76,", ",abc,"),)}, ["motors.csv", "row 2", "column R", "not a number"]),
    ({"motors": (MOTOR_ROW.replace(",1.76,", ",-1.76,"),)}, ["motors.csv", "row 2", "column R", "negative"]),
    ({"gears": (GEAR_ROW.replace(",0.72,", ",1.5,"),)}, ["gears.csv", "row 2", "column eta", "(0, 1]"]),
    ({"gears": (GEAR_ROW, GEAR_ROW)}, ["gears.csv", "row 3", "listed twice"]),
    ({"combos": ("m1; g9",)}, ["combos.txt", "row 1", "column 2", "unknown gearhead 'g9'"]),
    ({"combos": ("m1; g1", "m7; g1")}, ["combos.txt", "row 2", "column 1", "unknown motor 'm7'"]),
])
def test_bad_catalogue_is_one_line(tmp_path, changes, words):
    message = bad(tmp_path, **changes)
    for word in words:
        assert word in message, message


def test_missing_file_and_bad_bytes(tmp_path):
    folder = write_catalogue(tmp_path / "c")
    (folder / "combos.txt").unlink()
    with pytest.raises(SpringOptError, match=r"combos.txt: missing"):
        load_catalogue(folder)
    folder = write_catalogue(tmp_path / "d")
    (folder / "motors.csv").write_bytes(b"\xff\xfe\x00bad")
    with pytest.raises(SpringOptError, match=r"motors.csv: not UTF-8 text"):
        load_catalogue(folder)
    with pytest.raises(SpringOptError, match=r"no catalogue folder or built-in catalogue named 'nope' "
                                             r"\(built-in: maxon2019\)"):
        load_catalogue("nope")
