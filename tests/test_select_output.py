"""What select writes (issue 23): a runaway winding as JSON null, motors with integrated electronics left
out unless asked, descriptions that tell motors apart, masses and prices without float noise."""

import csv
import gzip
import io
import json
import math

import pytest
from cli_runner import run
from test_catalogue import MOTOR_ROW, write_catalogue

import spring_opt as so
from spring_opt.cli.text import print_selection
from spring_opt.model.problem import shipped_file
from spring_opt.model.thermal import ALPHA_CU_PER_K
from spring_opt.optimise.case import Case
from spring_opt.optimise.design import optimise_topology
from spring_opt.selection.catalogue import load_catalogue, short_description
from spring_opt.selection.select import Rated, Selection, pair_problem, rate, select

TASK = so.Trajectory.sinusoid(math.radians(30), math.radians(15), 6.0)
TASK_ARGS = ["--offset", "30", "--freq", "6"]
#: The test motor with a housing that hardly cools (R_ha 6980 K/W instead of 6.98): its winding runs away.
HOT_ROW = MOTOR_ROW.replace(",2.1,6.98,", ",2.1,6980,")
ELECTRONICS_ROW = MOTOR_ROW.replace('m1,"Test motor"', 'm2,"EC 20 flat Ø20 mm, brushless, 5 Watt, with integrated '
                                    'electronics, with cover"')


def rated(problem, motor, gear, task=TASK):
    """A pair's rigid design, rated (cheap: nothing to optimise)."""
    pair = pair_problem(problem, motor, gear)
    result = optimise_topology(Case(pair, task, "rigid"))
    return Rated(motor, gear, result, *rate(pair, motor, gear, result, task))


# --- a runaway winding ------------------------------------------------------------------------------------

def test_runaway_winding_is_null_in_json(tmp_path):
    folder = write_catalogue(tmp_path / "hot", motors=(HOT_ROW,))
    result = run(["select", *TASK_ARGS, "--catalogue", str(folder), "--topology", "rigid", "--show-infeasible",
                  "--json"])
    assert result.exit_code == 0, result.stderr
    (entry,) = json.loads(result.stdout)["ranked"]
    # by hand: the steady state T = T_a + R_th R_25 (1 + α (T − 25)) I² has no solution where
    # α R_th R_25 I² ≥ 1 (the copper loss grows faster with T than the cooling)
    r_th, r_25 = 2.1 + 6980, 1.76
    assert ALPHA_CU_PER_K * r_th * r_25 * entry["metrics"]["current_rms_A"] ** 2 > 1
    assert entry["ratings"]["winding_temp_C"] is None and entry["ratings"]["runaway"] is True
    assert not entry["feasible"] and any(v.startswith("winding_temperature runaway") for v in entry["violations"])
    text = run(["select", *TASK_ARGS, "--catalogue", str(folder), "--topology", "rigid", "--show-infeasible"])
    assert text.exit_code == 0 and "runaway" in text.stdout and "inf" not in text.stdout
    cool = json.loads(run(["select", *TASK_ARGS, "--catalogue", str(write_catalogue(tmp_path / "cool")),
                           "--topology", "rigid", "--json"]).stdout)["ranked"][0]["ratings"]
    assert cool["runaway"] is False and 25 < cool["winding_temp_C"] < 125


@pytest.mark.slow
@pytest.mark.parametrize("args", [
    ["--offset", "30", "--freq", "6", "--family", "EC 20 flat", "--top", "10"],
    ["--offset", "90", "--freq", "8", "--amplitude", "45", "--family", "A-max 12", "--top", "3"],
], ids=["EC 20 flat", "A-max 12"])
def test_issue_reproductions_print_json(args):
    """The issue's two command lines failed with "not a finite number"; about 30 and 70 s."""
    result = run(["select", *args, "--show-infeasible", "--json"])
    assert result.exit_code == 0, result.stderr
    out = json.loads(result.stdout)
    runaway = [e for e in out["ranked"] if e["ratings"]["runaway"]]
    assert runaway and all(e["ratings"]["winding_temp_C"] is None for e in runaway)


# --- integrated electronics -----------------------------------------------------------------------------

def test_builtin_catalogue_marks_integrated_electronics():
    """Exactly the motors whose maxon description says so (read here from the raw file)."""
    text = gzip.decompress(shipped_file("catalogues/maxon2019/motors.csv.gz").read_bytes()).decode("utf-8-sig")
    expected = {row["Product_Number"] for row in csv.DictReader(io.StringIO(text))
                if "integrated electronics" in row["Description"]}
    catalogue = load_catalogue()
    assert {"370416", "350909", "370418", "370427"} <= expected
    assert {m.part for m in catalogue.motors.values() if m.integrated_electronics} == expected


def test_integrated_electronics_left_out_unless_asked(tmp_path):
    folder = write_catalogue(tmp_path / "two", motors=(MOTOR_ROW, ELECTRONICS_ROW), combos=("m1; g1", "m2; g1"))
    default = select(TASK, catalogue=folder, topologies=("rigid",), top=2, show_infeasible=True)
    assert {e.motor.part for e in default.ranked} == {"m1"}
    assert default.counts["pairs_filtered"] == 1 and default.counts["pairs_integrated_electronics"] == 1
    both = select(TASK, catalogue=folder, topologies=("rigid",), top=2, show_infeasible=True,
                  include_integrated_electronics=True)
    assert {e.motor.part for e in both.ranked} == {"m1", "m2"}
    assert both.counts["pairs_filtered"] == 2 and both.counts["pairs_integrated_electronics"] == 0
    text = run(["select", *TASK_ARGS, "--catalogue", str(folder), "--topology", "rigid"])
    assert text.exit_code == 0 and "1 pairs with a motor \"with integrated electronics\" left out" in text.stdout
    flagged = json.loads(run(["select", *TASK_ARGS, "--catalogue", str(folder), "--topology", "rigid",
                              "--include-integrated-electronics", "--json"]).stdout)
    assert {e["motor"]["part"] for e in flagged["ranked"]} == {"m1", "m2"}
    assert {e["motor"]["part"]: e["motor"]["integrated_electronics"] for e in flagged["ranked"]} == {"m1": False,
                                                                                                    "m2": True}


# --- presentation ---------------------------------------------------------------------------------------

def test_short_descriptions_keep_what_tells_parts_apart():
    assert short_description("EC-i 52 Ø52 mm, brushless, 200 W, with Hall sensors") == "EC-i 52, 200 W, with Hall sensors"
    assert (short_description("EC 20 flat Ø20 mm, brushless, 5 Watt, with integrated electronics, with cover")
            == "EC 20 flat, 5 Watt, with integrated electronics, with cover")
    twice = "EC 90 flat Ø90 mm, brushless, 360 W, with Hall sensors"
    assert short_description(f"{twice} {twice}") == "EC 90 flat, 360 W, with Hall sensors"
    assert short_description("Planetary Gearhead GP 32 A Ø32 mm, 0.75 - 4.5 Nm, Metal Version") == \
        "GP 32 A, 0.75 - 4.5 Nm, Metal Version"


def gear_of(catalogue, motor_part):
    return catalogue.gears[next(g for m, g in catalogue.pairs if m == motor_part)]


def test_634043_and_606793_print_apart(problem, capsys):
    """Both are "EC-i 52 Ø52 mm, brushless, 200 W, with Hall sensors": the winding column tells them apart."""
    catalogue = load_catalogue()
    a, b = catalogue.motors["634043"], catalogue.motors["606793"]
    assert a.description == b.description  # the catalogue's own text does not
    entries = tuple(rated(problem, m, gear_of(catalogue, m.part)) for m in (a, b))
    counts = dict(pairs_total=2, pairs_filtered=2, pairs_evaluated=2, pairs_pruned=0, pairs_prefiltered=0,
                  pairs_designed=2)
    print_selection(Selection(TASK, problem, "maxon2019", "energy_elec", ("rigid",), entries, None, counts, 0.0), None,
                    False)
    lines = capsys.readouterr().out.splitlines()
    first, second = (next(line for line in lines if line.startswith(f"{rank} ")) for rank in (1, 2))
    cells = [line.split("  ")[1:3] for line in (first, second)]  # "part description", "winding"
    assert [c[0].split(" ", 1)[1] for c in cells] == ["EC-i 52, 200 W, with Hall sensors"] * 2
    assert {c[1] for c in cells} == {"48 V, 0.115 N·m/A", "24 V, 0.068 N·m/A"}
    assert "EC-i 52 Ø52 mm, brushless, 2" not in "\n".join(lines)


def test_masses_and_prices_without_float_noise(problem):
    catalogue = load_catalogue()
    noisy = next(i for i in range(len(catalogue.pairs))
                 if (m := catalogue.pair(i))[0].mass_kg and m[1].mass_kg
                 and len(repr(m[0].mass_kg + m[1].mass_kg)) > 12 and len(repr(m[0].price_usd + m[1].price_usd)) > 12)
    motor, gear = catalogue.pair(noisy)
    entry = rated(problem, motor, gear)
    out = entry.to_dict()
    # the sums by hand, to 4 significant digits and to the cent; and written so in the JSON text
    assert out["mass_kg"] == float(f"{motor.mass_kg + gear.mass_kg:.4g}") != motor.mass_kg + gear.mass_kg
    assert out["price_usd"] == round(motor.price_usd + gear.price_usd, 2) != motor.price_usd + gear.price_usd
    text = json.dumps(out)
    assert repr(motor.mass_kg + gear.mass_kg) not in text and repr(motor.price_usd + gear.price_usd) not in text
    assert f'"mass_kg": {out["mass_kg"]!r}' in text and len(repr(out["mass_kg"])) <= 6
