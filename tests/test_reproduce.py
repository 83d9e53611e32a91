"""The paper's numbers this model reproduces (each with its tolerance and the reason for it), the pieces
of the reproduction (threshold search, the two readings of the link reversals, the printed-eq.-9
variant), and the committed reports/ against a fresh --quick run.

What does not agree with the paper is not asserted here; reports/reproduction.md says so, with reasons.
"""

import dataclasses
import json
import math
from pathlib import Path

import numpy as np
import pytest
from click.testing import CliRunner

import spring_opt as so
from spring_opt.cli.main import cli
from spring_opt.maps.threshold import Crossing, compare, compare_curves
from spring_opt.model import natural
from spring_opt.paper import SPECS, assumptions, compute, data, grid, offsets, studies, table
from spring_opt.paper.rows import Cells, Statement, Value

REPORTS = Path(__file__).resolve().parent.parent / "reports"
AMP = math.radians(data.paper("amplitude_deg"))
TUNED = math.radians(data.paper("tuned_offset_deg"))
K_S = data.paper("k_s_fig3")


def _scan(problem, variables, offset_rad, lo, hi, step=0.005):
    freqs = np.arange(lo, hi + step / 2, step)
    return freqs, grid.metrics_grid(problem, freqs, offset_rad, variables, AMP)


def _pea(problem, k_p):
    return grid.pea_variables(k_p, natural.no_load_angle(problem, k_p, TUNED))


# --- natural dynamics: 2 % (the paper prints one decimal: 0.05/6.0 ≈ 1 %, plus its rounding of inputs)

@pytest.mark.parametrize("key, value", [
    ("theta_nl_deg", lambda p: math.degrees(natural.no_load_angle(p, 6.0, TUNED))),
    ("omega_rs", lambda p: natural.pea_system_resonance(p, 6.0, TUNED)),
    ("omega_rl", lambda p: natural.pea_link_resonance(p, 6.0, TUNED)),
    ("omega_a_exp", lambda p: natural.sea_antiresonance(p, K_S, 0.0)),
    # the experimental ω_rs,PEA fits the caption's k_p = 4.5 (5.513 rad/s)
    ("omega_rs_exp", lambda p: natural.pea_system_resonance(p, data.paper("k_p_caption"), TUNED)),
])
def test_natural_dynamics_agree_within_2_percent(problem, key, value):
    assert value(problem) == pytest.approx(data.paper(key), rel=0.02)


def test_fig3_antiresonance_spans_the_papers_range(problem):
    """'between 7.3 and 7.1 rad/s' over 0–25°: ω_a(0°) = 7.303, ω_a(25°) = 7.122 (to 0.05 rad/s, half
    the paper's last digit)."""
    lo, hi = data.paper("sea_power_min_range")
    assert natural.sea_antiresonance(problem, K_S, 0.0) == pytest.approx(hi, abs=0.05)
    assert natural.sea_antiresonance(problem, K_S, math.radians(25.0)) == pytest.approx(lo, abs=0.05)


def test_caption_stiffness_contradicts_the_figures_numbers(problem):
    """The paper's inconsistency, pinned: k_p = 4.5 misses θ_nl = 17.3° by 13.7 %, k_p = 6 hits it."""
    theta_45 = math.degrees(natural.no_load_angle(problem, data.paper("k_p_caption"), TUNED))
    assert abs(theta_45 / data.paper("theta_nl_deg") - 1) > 0.1


# --- frequency optima and minima --------------------------------------------------------------------------

@pytest.mark.parametrize("k_p", data.FIG2_STIFFNESSES)
def test_pea_electrical_optimum_between_system_and_link_resonance(problem, k_p):
    """III-A: 'in between the system and link resonances, which is typical for PEA' (both readings of
    the caption; measured 6.34 in 5.96–8.10 and 5.62 in 5.51–7.49 rad/s)."""
    freqs, m = _scan(problem, _pea(problem, k_p), TUNED, 3.0, 11.0)
    w = grid.refined_argmin(freqs, m["energy_elec_J"])
    assert natural.pea_system_resonance(problem, k_p, TUNED) < w < natural.pea_link_resonance(problem, k_p, TUNED)


def test_pea_mechanical_optimum_below_link_resonance_because_of_friction(problem):
    """III-A: the mechanical-energy optimum lies below ω_rl 'due to friction losses proportional to
    speed'. Measured: 7.34 rad/s; without viscous friction the minimum is a plateau, 7.80–8.36 rad/s,
    holding ω_rl = 8.099 (and the paper's 7.9); without any friction it sits at ω_rl to the scan's
    resolution (0.5 %)."""
    w_rl = natural.pea_link_resonance(problem, 6.0, TUNED)
    freqs, m = _scan(problem, _pea(problem, 6.0), TUNED, 6.0, 9.0)
    assert grid.refined_argmin(freqs, m["energy_mech_J"]) < w_rl
    inviscid = problem.replace(nu_l1_Nms_rad=0.0, nu_l2_Nms_rad=0.0)
    freqs, m = _scan(inviscid, _pea(inviscid, 6.0), TUNED, 6.0, 9.0)
    e = m["energy_mech_J"]
    flat = freqs[e <= e.min() * (1 + data.FLAT_MINIMUM_REL)]
    assert flat.min() < w_rl < flat.max()
    free = inviscid.replace(T_c_l1_Nm=0.0, T_c_l2_Nm=0.0, I_nl_A=0.0)
    freqs, m = _scan(free, _pea(free, 6.0), TUNED, 6.0, 9.0)
    assert grid.refined_argmin(freqs, m["energy_mech_J"]) == pytest.approx(w_rl, rel=0.005)


@pytest.mark.parametrize("offset_deg", [0.0, 10.0, 25.0])
def test_sea_electrical_minimum_within_0_3_rad_s_of_antiresonance(problem, offset_deg):
    """III-B: 'energy consumption is minimal around antiresonance'; measured 7.41, 7.39, 7.08 against
    ω_a 7.30, 7.27, 7.12 rad/s: within 0.3 rad/s (the paper's own ω_a values differ by 0.1)."""
    o = math.radians(offset_deg)
    w_a = natural.sea_antiresonance(problem, K_S, o)
    freqs, m = _scan(problem, grid.sea_variables(K_S), o, w_a - 1.5, w_a + 1.5)
    assert grid.refined_argmin(freqs, m["energy_elec_J"]) == pytest.approx(w_a, abs=0.3)


def test_sea_peak_power_minimum_in_papers_range_and_flatter_than_antiresonance(problem):
    """III-B: the peak-power minimum lies 'between 7.3 and 7.1 rad/s' and curves less over offset than
    ω_a (measured 7.22–7.29 rad/s, spread 0.07 against ω_a's 0.18)."""
    minima, anti = [], []
    for offset_deg in range(0, 26, 5):
        o = math.radians(offset_deg)
        w_a = natural.sea_antiresonance(problem, K_S, o)
        freqs, m = _scan(problem, grid.sea_variables(K_S), o, w_a - 1.0, w_a + 1.0)
        minima.append(grid.refined_argmin(freqs, m["peak_mech_power_W"]))
        anti.append(w_a)
    lo, hi = data.paper("sea_power_min_range")
    assert lo <= min(minima) and max(minima) <= hi
    assert np.ptp(minima) < np.ptp(anti)


def test_sea_current_minimum_near_first_resonance(problem):
    """III-B's 'less distinct minimum at 3.7 rad/s near ω_r1': the motor current has it (3.72 rad/s rms),
    to 0.1 rad/s (the paper's last digit); gearbox-output peak power has none (report)."""
    r1, _ = natural.sea_resonances(problem, K_S, 0.0)
    freqs, m = _scan(problem, grid.sea_variables(K_S), 0.0, r1 - 1.0, r1 + 1.0, 0.01)
    assert grid.local_minima(freqs, m["current_rms_A"]) == [pytest.approx(data.paper("sea_weak_min"), abs=0.1)]


# --- the experiment: the PEA within 15 % ("good accordance"; the model's inputs are partly estimates)

@pytest.mark.parametrize("key", ["exp_pea_a", "exp_pea_b"])
def test_experimental_pea_energies_within_15_percent(problem, key):
    """Measured 0.829 J (−7 %) and 0.947 J (+10 %) with k_p = 4.5 tuned for 10°."""
    offset_deg, freq, energy = data.paper(key)
    model = grid.metrics_grid(problem, freq, math.radians(offset_deg), _pea(problem, data.paper("k_p_caption")),
                            AMP)["energy_elec_J"]
    assert float(model) == pytest.approx(energy, rel=0.15)


def test_model_sea_minimum_below_pea_minimum_as_in_the_experiment(problem):
    """IV-B: 'the minimum of the SEA (0.24 J) is lower than that of the PEA (0.9 J)', on the grid."""
    e = studies.experiment_study(problem)
    assert np.nanmin(e["sea"]) < np.nanmin(e["pea"][data.paper("k_p_caption")])


# --- Fig. 4 machinery ----------------------------------------------------------------------------------

def test_crossing_of_known_curves():
    o = np.linspace(0, 90, 91)
    c = compare_curves(o, 1.0 + 0 * o, 0.2 + 0.02 * o)       # SEA line crosses at 40°
    assert c.regime == "crossing" and c.threshold_deg == pytest.approx(40.0)
    assert compare_curves(o, 0 * o, 1 + 0 * o).regime == "pea_everywhere"
    assert compare_curves(o, 1 + 0 * o, 0 * o).regime == "sea_everywhere"
    _, _, fit = offsets.quadratic_fit_crossing([0, 15, 30, 45], [1, 1, 1, 1], [0.1 + 5e-4 * x * x for x in (0, 15, 30, 45)])
    assert fit.threshold_deg == pytest.approx(math.sqrt(0.9 / 5e-4), rel=1e-6)


def test_compare_skips_undefined_pairs_and_counts_a_root_on_a_sample():
    """threshold.compare, the one sign-change routine: a zero on a sample is a crossing where its
    neighbours differ in sign, a pair with a NaN (no rule design there) is skipped."""
    o = np.arange(6.0)
    c = compare(o, [1.0, 0.0, -1.0, np.nan, -2.0, -3.0])
    assert c.crossings == (Crossing(1.0, True),) and c.pea_at_top
    assert (c.regime, c.threshold_deg, c.text()) == ("crossing", 1.0, "1.0°")
    c = compare(o, [1.0, -1.0, -1.0, 1.0, 1.0, -1.0])  # three crossings, the last with the PEA better above
    assert [x.offset_deg for x in c.crossings] == [0.5, 2.5, 4.5] and c.text() == "4.5° (also 0.5, 2.5°)"
    c = compare(o, [-1.0, 1.0, 1.0, 1.0, 1.0, 1.0])  # the SEA better above the only crossing
    assert (c.regime, c.threshold_deg, c.value_for_frequency_search(90.0)) == ("sea_everywhere", None, 90.0)
    assert compare(o, [-1.0] * 6).value_for_frequency_search(90.0) == 0.0
    assert compare(o, [np.nan] * 6).regime == "undefined"


@pytest.mark.parametrize("reading", data.READINGS)
def test_paper_procedure_sea_better_at_low_offsets_pea_at_high(problem, reading):
    """III-C's qualitative result, in both readings of the link reversals: SEA better at low offsets, PEA
    above a threshold (here 55.6° with the fits in `paper`, 42.7° in `quasi_static`, not 36°: see the report)."""
    problem = problem.replace(sea_reversal=reading)
    o = np.linspace(0, 90, 181)
    e_p, e_s = offsets.natural_frequency_energies(problem, problem, o, 6.0, K_S, "energy_elec_J")
    assert e_s[0] < e_p[0] and e_p[-1] < e_s[-1]
    c = compare_curves(o, e_p, e_s)
    assert c.regime == "crossing" and len(c.crossings) == 1


# --- the variants of the sensitivity study -------------------------------------------------------------

def test_printed_eq9_variant_is_the_printed_motor_line(problem):
    """J_m + J_l1/n with J_l1 → 0 puts J_l1 θ̈_m/n on the motor side outside C/n, as printed; its
    resonances are those of the printed eq. (11) to 1e-9."""
    variant = next(v for v in assumptions.variants(problem) if v.key == "printed_eq9")
    got = natural.sea_resonances(variant.sea, K_S, 0.0)
    want = natural.sea_resonances_printed(problem, K_S, 0.0)
    assert got == pytest.approx(want, rel=1e-9)
    assert variant.pea == problem.replace(sea_reversal=data.TABLE_READING)


def test_variants_leave_the_default_problem_alone(problem):
    every = assumptions.variants(problem)
    base = every[0]
    assert base.key == "base" and base.pea == base.sea == problem.replace(sea_reversal=data.TABLE_READING)
    for v in every[1:]:
        assert (v.pea, v.sea, v.objective) != (base.pea, base.sea, base.objective), v.key
    assert so.load_problem() == problem


def test_the_other_reading_is_a_variant_that_changes_only_the_reading(problem):
    """The sensitivity study's row for the default reading is the base with sea_reversal changed, nothing else."""
    other = next(v for v in assumptions.variants(problem) if v.key == data.READINGS[1])
    assert other.sea == other.pea == problem.replace(sea_reversal=data.READINGS[1]) == problem
    assert data.READINGS == (data.TABLE_READING, "quasi_static")


# --- the committed report ------------------------------------------------------------------------------

@pytest.fixture(scope="module")
def committed():
    path = REPORTS / "reproduction.json"
    if not path.exists():
        pytest.skip("reports/reproduction.json not committed yet")
    return json.loads(path.read_text(encoding="utf-8"))


def test_committed_report_is_a_full_run_and_its_markdown_shows_its_numbers(committed):
    assert committed["mode"] == "full"
    md = (REPORTS / "reproduction.md").read_text(encoding="utf-8")
    for row in committed["rows"]:
        quantity, project = (row[k].replace("|", "\\|") for k in ("quantity", "project"))
        line = next(t for t in md.splitlines() if t.startswith("| ") and f"| {quantity} |" in t)
        assert f"| {project} |" in line and f"**{row['verdict']}**" in line
    for name in ("fig2_pea_kp6.png", "fig2_pea_kp4.5.png", "fig4_offsets.png", "fig6_7_experiment.png",
                 "threshold_frequency.png", "sensitivity.png") + tuple(
                     f"{fig}_{reading}.png" for fig in ("fig3_sea_ks4", "map") for reading in data.READINGS):
        assert (REPORTS / name).is_file() and f"]({name})" in md
    assert sum(p.stat().st_size for p in REPORTS.iterdir()) < 3e6


@pytest.fixture(scope="module")
def quick(problem):
    """A fresh --quick computation without the map."""
    return compute(problem, quick=True, with_map=False)


def test_committed_table_matches_a_fresh_quick_run(committed, quick):
    """Each number of the committed (full) table against a fresh --quick computation, within the
    row's quick_tol (what the coarser grids can move it; exact evaluations: 1e-9), and the same verdict."""
    fresh = {row.key: row for row in quick.rows}
    assert set(fresh) == {row["key"] for row in committed["rows"]}
    for row in committed["rows"]:
        # the table's reading, then the other one beside it: each within the row's quick_tol
        for new, old in ((fresh[row["key"]], row), (fresh[row["key"]].other, row["other"])):
            assert new.verdict == old["verdict"], row["key"]
            if old["value"] is None or row["quick_tol"] is None:
                assert new.value is None or row["quick_tol"] is None, row["key"]
                continue
            assert new.value == pytest.approx(old["value"], abs=row["quick_tol"] + 1e-12), row["key"]


#: Rows that hold an SEA energy [J]: the other reading's value is beside them.
SEA_ENERGY_ROWS = ("exp_sea", "exp_sea_min")
#: Rows without an SEA in them: the same in both readings, to the bit (the PEA has no series spring).
PEA_ROWS = ("theta_nl", "omega_rs", "omega_rl", "peak_power_rs_W", "mech_energy_opt", "elec_energy_opt",
            "exp_pea_a", "exp_pea_b", "exp_pea_min")


def test_committed_table_is_the_paper_reading_with_quasi_static_beside(committed, problem):
    """The table's rows are the `paper` reading of the model; the `quasi_static` SEA energies are beside
    them, in the Markdown row, and larger: at 7 rad/s, 0° the reversal energy is +0.174 J. (Not larger
    everywhere: below antiresonance, e.g. 4 rad/s, 0°, quasi_static is 0.037 J below paper; the report says so.)"""
    assert committed["model"] == {"sea_reversal": "paper", "other": "quasi_static"}
    rows = {row["key"]: row for row in committed["rows"]}
    md = (REPORTS / "reproduction.md").read_text(encoding="utf-8")
    offset_deg, freq, _ = data.paper("exp_sea")
    point = {reading: float(grid.metrics_grid(problem.replace(sea_reversal=reading), freq, math.radians(offset_deg),
                                            grid.sea_variables(K_S), AMP)["energy_elec_J"]) for reading in data.READINGS}
    minimum = {reading: float(np.min(studies.experiment_study(problem.replace(sea_reversal=reading))["sea"]))
               for reading in data.READINGS}
    # the same exact evaluation as the report's; 1e-9 leaves room for another machine's round-off
    for key, model in (("exp_sea", point), ("exp_sea_min", minimum)):
        row = rows[key]
        assert row["value"] == pytest.approx(model["paper"], rel=1e-9), key
        assert row["other"]["value"] == pytest.approx(model["quasi_static"], rel=1e-9), key
        assert row["other"]["value"] >= row["value"], key
        line = next(t for t in md.splitlines() if f"| {row['quantity']} |" in t)
        assert f"| {row['project']} | {row['other']['project']} (" in line, key
    # what the paper reading printed before the reversal term existed (docs/model.md pins 0.19722 J with the
    # catalogue's no-load values, 0.19803 J with the earlier estimates; 5e-6 is half its last digit)
    assert rows["exp_sea"]["value"] == pytest.approx(0.19722, abs=5e-6)
    for key in PEA_ROWS:
        assert rows[key]["other"]["value"] == rows[key]["value"] and rows[key]["other"]["project"] == \
            rows[key]["project"], key
        assert f"| {rows[key]['project']} | same |" in next(t for t in md.splitlines()
                                                           if f"| {rows[key]['quantity']} |" in t), key


def test_committed_thresholds_in_both_readings(committed):
    """Every threshold row has the other reading's beside it; quasi_static's is lower wherever both exist
    (measured: (F) fits 55.6° -> 42.7°, 6 rad/s optimal 53.2° -> about 31°, 7 rad/s 72.3° -> about 49°)."""
    rows = {row["key"]: row for row in committed["rows"]}
    for key in ("threshold",) + tuple(f"threshold_{f:g}" for f in data.FIG4_FREQS):
        paper_deg, qs_deg = rows[key]["value"], rows[key]["other"]["value"]
        assert paper_deg is not None and qs_deg is not None and qs_deg < paper_deg, key
    # measured 29.6° (full run; 30.8° with the earlier estimated no-load values); 1° is the row's quick_tol,
    # what the grids of a run can move it
    assert rows["threshold_6"]["other"]["value"] == pytest.approx(29.6, abs=1.0)


# --- the verdict table: specs -> rows ---------------------------------------------------------------

def test_value_spec_agrees_within_its_tolerance_of_the_quote():
    """A Value row: the quote's value and place, "agrees" within tol (relative), else "disagrees", unless
    its verdict function says otherwise; ``index`` picks an element of a tuple quote."""
    def spec(project, **kw):
        return Value("k", "ω_rs", "omega_rs", lambda f: project, "rad/s", 0.02, lambda f: "why", **kw)

    row = spec(6.1).row(None)
    assert (row.paper, row.project, row.value, row.where) == ("6", "6.1", 6.1, data.PAPER["omega_rs"].where)
    assert (row.verdict, row.difference, row.reason, row.quick_tol) == ("agrees", "+0.1 (+1.7%)", "why", 1e-9)
    assert spec(6.2).row(None).verdict == "disagrees"
    odd = spec(6.1, verdict=lambda f, v: "paper inconsistent", where="Fig. 2 caption").row(None)
    assert (odd.verdict, odd.where) == ("paper inconsistent", "Fig. 2 caption")
    exp = Value("e", "E", "exp_sea", lambda f: 0.26, "J", 0.15, lambda f: "", index=2).row(None)
    assert (exp.paper, exp.verdict) == ("0.25", "agrees")


def test_statement_spec_takes_its_cells_and_a_tolerance_of_its_value():
    cells = Cells("p", "m", 2.0, "—", "partly", "because")
    row = Statement("s", "a statement", "III-A", "W", lambda f: cells, quick_tol=lambda v: 1e-3 * v).row(None)
    assert (row.key, row.where, row.unit, row.paper, row.project, row.value, row.difference, row.verdict,
            row.reason, row.quick_tol) == ("s", "III-A", "W", "p", "m", 2.0, "—", "partly", "because", 2e-3)
    assert row.other is None


def test_specs_make_the_table_in_order_and_leave_the_results_alone(quick, problem):
    """One row per spec, keys unique, the other reading beside each; table() changes nothing it reads."""
    keys = [spec.key for spec in SPECS]
    assert len(set(keys)) == len(keys) and [row.key for row in quick.rows] == keys
    assert all(row.other is not None and row.other.key == row.key for row in quick.rows)
    r = quick.results
    before = {k: id(v) for k, v in r.items()}, {k: set(v) for k, v in r.items() if isinstance(v, dict)}
    again = table(r["problem"], r)
    assert ({k: id(v) for k, v in r.items()}, {k: set(v) for k, v in r.items() if isinstance(v, dict)}) == before
    assert again == [dataclasses.replace(row, other=None) for row in quick.rows]


# --- CLI ----------------------------------------------------------------------------------------------------

def test_cli_reproduce_help_and_bad_out(tmp_path):
    runner = CliRunner()
    result = runner.invoke(cli, ["reproduce", "--help"])
    assert result.exit_code == 0 and "--quick" in result.output and "reports" in result.output
    target = tmp_path / "a_file"
    target.write_text("x")
    result = runner.invoke(cli, ["reproduce", "--out", str(target)])
    assert result.exit_code == 2
    assert result.output.strip().splitlines()[-1] == f"error: --out {target}: exists and is not a folder"


@pytest.mark.slow
def test_cli_reproduce_quick_writes_the_report(tmp_path):
    result = CliRunner().invoke(cli, ["reproduce", "--quick", "--out", str(tmp_path)])
    assert result.exit_code == 0, result.output
    md = (tmp_path / "reproduction.md").read_text(encoding="utf-8")
    assert "--quick" in md
    for link in [t.split("](")[1].split(")")[0] for t in md.splitlines() if t.startswith("![")]:
        assert (tmp_path / link).is_file(), link
    assert json.loads((tmp_path / "reproduction.json").read_text())["mode"] == "quick"
