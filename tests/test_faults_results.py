"""Issue 24, rows E1-E6: results that mislead. Each row's command now says what happened: a warning or
a field in JSON where the result stands, one `error:` line where there is no result."""

import json

import pytest
from cli_runner import run
from test_catalogue import GEAR_ROW, MOTOR_ROW, write_catalogue
from test_cli_faults import assert_refused

# --- E1: a closed loop that does not follow its task ----------------------------------------------------

@pytest.mark.parametrize("design, freq, follows", [
    (["--topology", "rigid"], "0.1", False),                       # the link sticks (static friction)
    (["--topology", "pea", "--kp", "6", "--theta-nl", "17"], "0.1", False),
    (["--topology", "rigid"], "6", True),
    (["--topology", "sea", "--ks", "4"], "7", True),
], ids=["rigid-slow", "pea-slow", "rigid", "sea"])
def test_e1_tracking_beyond_a_fifth_of_the_amplitude_is_flagged(design, freq, follows):
    from spring_opt.closed_loop.simulate import TRACKING_LIMIT

    result = run(["simulate", *design, "--offset", "30", "--freq", freq, "--json"])
    assert result.exit_code == 0, result.stderr
    out = json.loads(result.stdout)
    # the flag is the stated rule on the reported numbers: RMS error against 20 % of the 15° amplitude
    assert out["tracking_ok"] is (out["tracking_rms_deg"] <= TRACKING_LIMIT * 15.0)
    assert out["tracking_ok"] is follows
    warned = [line for line in result.stderr.splitlines() if "does not follow the task" in line]
    assert len(warned) == (0 if follows else 1), result.stderr
    if not follows:
        assert warned[0].startswith("warning: ") and "20 % of the amplitude" in warned[0]
        assert out["tracking_rms_deg"] > 10  # the 11.4° RMS on a 15° task: the link barely moves


# --- E2: --top beyond the cap, and the best rigid pair always designed ----------------------------------

def _gear_rows(ratios):
    return [GEAR_ROW.replace("g1,", f"g{i},", 1).replace(f",{338 / 3!r},", f",{n!r},", 1)
            for i, n in enumerate(ratios, 1)]


def test_e2_top_beyond_the_cap_is_said_and_the_best_rigid_pair_designed(tmp_path, monkeypatch):
    """Caps made small (2 ranked, 3 designed) on four pairs: the full-size case (200 designs of the
    maxon catalogue) takes minutes. The PEA and SEA of every pair beat its rigid drive at 30°, 6 rad/s,
    so the three designs the cap allows are springs; the rigid pair must still be designed."""
    from spring_opt.selection import select as select_module

    monkeypatch.setattr(select_module, "MAX_DESIGNED", 3)
    monkeypatch.setattr(select_module, "MAX_TOP", 2)
    ratios = [338 / 3, 100.0, 130.0, 90.0]
    folder = write_catalogue(tmp_path / "cat", gears=_gear_rows(ratios),
                             combos=["m1; " + "; ".join(f"g{i}" for i in range(1, 5))])
    result = run(["select", "--offset", "30", "--freq", "6", "--catalogue", str(folder), "--workers", "1",
                  "--top", "100000", "--json"])
    assert result.exit_code == 0, result.stderr
    capped = [line for line in result.stderr.splitlines() if "top 100000" in line]
    assert len(capped) == 1 and capped[0].startswith("warning: ") and "at most 2 entries" in capped[0]
    out = json.loads(result.stdout)
    assert out["top"] == 2 and out["top_requested"] == 100000 and len(out["ranked"]) <= 2
    assert out["best_rigid"] is not None and out["best_rigid"]["topology"] == "rigid"
    assert all(r["relative_to_best_rigid"] is not None for r in out["ranked"])
    # the springs beat the rigid reference (what makes the rigid pair the last designed)
    assert all(r["fun"] < out["best_rigid"]["fun"] for r in out["ranked"] if r["topology"] != "rigid")


# --- E4: an empty candidate set says why -----------------------------------------------------------------

@pytest.mark.parametrize("case, words", [
    ("empty", ["catalogue cat", "no motor–gearhead pair with data", "0 motors"]),
    ("placeholders", ["catalogue cat", "no motor–gearhead pair with data", "1 pairs dropped for a placeholder"]),
    ("family", ["family 'nonesuch' (--family) matches no motor description", "of 1 pairs"]),
    ("mass", ["no pair left weighs at most 0.01 kg (--max-mass)"]),
])
def test_e4_no_candidate_says_why(tmp_path, case, words):
    motors = {"empty": [], "placeholders": [MOTOR_ROW.replace(",1.76,", ",,", 1)]}.get(case, [MOTOR_ROW])
    folder = write_catalogue(tmp_path / "cat", motors=motors, gears=[] if case == "empty" else [GEAR_ROW],
                             combos=[] if case == "empty" else ["m1; g1"])
    extra = {"family": ["--family", "nonesuch"], "mass": ["--max-mass", "0.01"]}.get(case, [])
    result = run(["select", "--offset", "30", "--freq", "6", "--catalogue", str(folder), "--workers", "1", *extra])
    assert_refused(result, *words)
    assert "No pair meets every rating" not in result.stderr


# --- E5: threshold over a range where a rule exists at one offset only ------------------------------------

def _rule_energies(defined):
    """offset -> (E_PEA, E_SEA): the PEA 1 J below the SEA where ``defined(offset)``, else no PEA rule."""
    return lambda offset: (1.0, 2.0) if defined(offset) else (None, 2.0)


def test_e5_one_offset_compared_is_no_claim_over_the_range():
    from spring_opt.maps.threshold import _solve

    one = _solve("rules", _rule_energies(lambda o: o == 90.0), 0.0, 90.0, 0.5, 1e-3)
    assert one.verdict == "undefined" and one.threshold_deg is None
    assert "throughout" not in one.message and "90-90" not in one.message
    assert "compared at 90 deg only" in one.message and "PEA uses less" in one.message
    part = _solve("rules", _rule_energies(lambda o: o >= 45.0), 0.0, 90.0, 0.5, 1e-3)
    assert part.verdict == "pea_everywhere" and "throughout" not in part.message
    assert "wherever compared" in part.message and "45-90 deg" in part.message
    full = _solve("rules", _rule_energies(lambda o: True), 0.0, 90.0, 0.5, 1e-3)
    assert full.message.endswith("PEA uses less throughout")


# --- E6: data that are not periodic, and eight samples of one period --------------------------------------

def _csv(path, times, angles_deg):
    path.write_text("time_s,angle_deg\n" + "".join(f"{t:.6g},{a:.6g}\n" for t, a in zip(times, angles_deg,
                                                                                         strict=True)))
    return path


@pytest.mark.parametrize("samples", [1000, 3101])
def test_e6_a_slow_ramp_is_not_periodic(tmp_path, samples):
    # 0 -> 31° over 3.1 s, logged to whole degrees (a staircase): what repeats best is a step of a few
    # samples, which used to be reported as "the samples do not determine even one harmonic"
    import numpy as np

    t = np.linspace(0.0, 3.1, samples)
    path = _csv(tmp_path / "ramp.csv", t, np.round(np.linspace(0.0, 31.0, samples)))
    assert_refused(run(["design", "--topology", "rigid", "--trajectory", str(path)]), str(path), "not periodic")


@pytest.mark.parametrize("step", [0.1, 0.3, 0.7])
def test_e6_eight_samples_of_one_period_are_eight(tmp_path, step):
    """Eight samples of a sinusoid with the period given: accepted (1 harmonic: 4K + 2 ≤ 8), the
    sinusoid recovered exactly (least squares on exact data: to round-off of the 6-digit file, 1e-5 deg).
    Times written to six digits made the ratio 7.9999999 and the message 'only 8.0 samples, at least
    8 needed'."""
    import numpy as np

    t = np.array([float(f"{i * step:.6g}") for i in range(8)])
    path = _csv(tmp_path / "eight.csv", t, 30 + 15 * np.sin(2 * np.pi * np.arange(8) / 8))
    result = run(["evaluate", "--topology", "rigid", "--trajectory", str(path), "--period", f"{8 * step:g}", "--json"])
    assert result.exit_code == 0, result.stderr
    out = json.loads(result.stdout)
    fit = out["trajectory_fit"]
    assert fit["harmonics"] == 1 and fit["samples"] == 8
    assert fit["residual_rms_deg"] < 1e-5
    seven = _csv(tmp_path / "seven.csv", t[:7], 30 + 15 * np.sin(2 * np.pi * np.arange(7) / 8))
    assert_refused(run(["evaluate", "--topology", "rigid", "--trajectory", str(seven)]), "7 samples",
                   "at least 8 needed")


# --- E3: a thermal runaway is a result, null with "runaway": true ----------------------------------------

def test_e3_a_runaway_winding_is_null_with_runaway_true(tmp_path):
    """The issue's case (A-max 12 at 90°, 45°, 8 rad/s) takes minutes; the same outcome on one pair: the
    default motor with a housing-to-ambient resistance of 10⁴ K/W, where α_Cu R_th R I² ≥ 1 for any
    current the task needs (model/thermal.py), so no steady winding temperature exists."""
    from spring_opt.model.thermal import ALPHA_CU_PER_K

    hot_row = MOTOR_ROW.replace(",2.1,6.98,", ",2.1,10000,", 1)
    folder = write_catalogue(tmp_path / "cat", motors=[hot_row])
    args = ["select", "--offset", "30", "--freq", "6", "--catalogue", str(folder), "--workers", "1",
            "--topology", "rigid", "--show-infeasible", "--top", "3"]
    result = run([*args, "--json"])
    assert result.exit_code == 0, result.stderr
    out = json.loads(result.stdout)
    (entry,) = out["ranked"]
    assert entry["ratings"]["runaway"] is True and entry["ratings"]["winding_temp_C"] is None
    assert entry["hot_winding"]["runaway"] is True and entry["hot_winding"]["winding_temp_C"] is None
    assert entry["fun_hot"] is None and not entry["feasible"]
    assert any("runaway" in v for v in entry["violations"])
    # the runaway itself, from the reported current: α R_th R_25 I_rms² ≥ 1 (the closed form's pole)
    current = entry["metrics"]["current_rms_A"]
    assert ALPHA_CU_PER_K * (2.1 + 10000) * 1.76 * current**2 >= 1
    text = run(args)
    assert text.exit_code == 0, text.stderr
    assert "runaway" in text.stdout
