"""Off-design sensitivity (sensitivity.off_design): the grid against separate exact evaluations, the
re-optimised cuts against the fixed design and against fresh designs, a resonance-tuned PEA's frequency
cut, the +10 % bands against a root search on the exact model, the outputs, bad input and the plot.

The example is the CLI's task: offset 30°, amplitude 15°, 6 rad/s, with its optimal PEA.
"""

import json
import math

import numpy as np
import pytest
from scipy.optimize import brentq

import spring_opt as so
from spring_opt.model import natural
from spring_opt.model.metrics import METRIC_NAMES
from spring_opt.optimise.sensitivity import BAND_REL, drifted_task, off_design
from spring_opt.plots import plot_off_design

TASK = so.Trajectory.sinusoid(math.radians(30), math.radians(15), 6.0)


@pytest.fixture(scope="module")
def optimal_pea(problem) -> so.Design:
    return so.design(TASK, problem=problem, topologies="pea").designs["pea"].design


@pytest.fixture(scope="module")
def study(problem, optimal_pea):
    """The optimal PEA on the default grid (±30 %, ±15°, 13 × 13), re-optimised along the cuts."""
    return off_design(optimal_pea, TASK, problem=problem, reoptimise=True)


def energy(design, task, problem) -> float:
    return so.evaluate(design, task, problem=problem).metrics["energy_elec_J"]


# --- the grid is the exact model --------------------------------------------------------------------

def test_design_point_is_evaluate(study, optimal_pea, problem):
    i0, j0 = study.design_index
    assert (study.freq_drift_rel[i0], study.offset_drift_rad[j0]) == (0.0, 0.0)
    reference = so.evaluate(optimal_pea, TASK, problem=problem).metrics
    assert set(study.metrics) == set(reference) & set(METRIC_NAMES)  # the same names as evaluate()
    for name in study.metrics:
        # exact equality: the same Function on the same floats (the mapped call evaluates the same
        # expression graph per column)
        assert study.metrics[name][i0, j0] == reference[name], name
    assert study.design_value == reference["energy_elec_J"]
    assert study.rigid_value[i0, j0] == energy(so.Design("rigid"), TASK, problem)


@pytest.mark.parametrize(("i", "j"), [(0, 0), (12, 12), (0, 12), (3, 8), (9, 6)])
def test_grid_point_is_evaluate_of_the_drifted_task(study, optimal_pea, problem, i, j):
    task = drifted_task(TASK, study.freq_drift_rel[i], study.offset_drift_rad[j])
    assert task.freq_rad_s == study.freq_rad_s[i] and task.mean_rad == study.offset_rad[j]
    reference = so.evaluate(optimal_pea, task, problem=problem).metrics
    for name in study.metrics:
        # exact equality, as at the design point: same Function, same input floats
        assert study.metrics[name][i, j] == reference[name], name
    assert study.rigid_value[i, j] == energy(so.Design("rigid"), task, problem)


def test_fourier_task_drifts_every_harmonic(problem):
    """A two-harmonic task: ω scales the fundamental (and so the second harmonic with it), Δ moves only
    the mean; the Fourier coefficients stay."""
    task = so.Trajectory(5.0, math.radians(20), (0.05, -0.02), (0.2, 0.04))
    design = so.Design.from_values("sea", k_s=5.0)
    result = off_design(design, task, problem=problem, freq_drift_rel=[-0.2, 0.1], offset_drift_rad=[math.radians(5)])
    np.testing.assert_array_equal(result.freq_drift_rel, [-0.2, 0.0, 0.1])  # sorted, 0 added
    np.testing.assert_array_equal(result.offset_drift_rad, [0.0, math.radians(5)])
    drifted = drifted_task(task, 0.1, math.radians(5))
    assert (drifted.cos_rad, drifted.sin_rad) == (task.cos_rad, task.sin_rad)
    # exact equality: the same Function on the same floats
    assert result.value[2, 1] == energy(design, drifted, problem)


# --- re-optimised cuts ------------------------------------------------------------------------------

@pytest.mark.parametrize("cut", ["frequency", "offset"])
def test_reoptimised_never_worse_and_equal_at_the_design_point(study, cut):
    fixed, _, reoptimised, designs = study.cut(cut)
    assert len(reoptimised) == len(fixed) == len(designs)
    # 1e-6 relative: the re-optimisation starts from the fixed design too and the exact polish only takes
    # descending steps, so re-tuning can only gain (up to the polish's last-digit noise)
    assert np.all(reoptimised <= fixed * (1 + 1e-6))
    k = study.design_index[0 if cut == "frequency" else 1]
    # 1e-4: the design is design()'s optimum at this task; a fresh optimisation agrees to the optimiser's
    # tolerance (docs/design.md: within 1e-4 of a brute force)
    assert reoptimised[k] == pytest.approx(fixed[k], rel=1e-4)
    assert study.penalty(cut)[k] == pytest.approx(0.0, abs=1e-4)


@pytest.mark.parametrize(("cut", "end"), [("frequency", 0), ("frequency", -1), ("offset", 0), ("offset", -1)])
def test_reoptimised_cut_end_is_a_fresh_design(study, problem, cut, end):
    """The warm-started chain along a cut reaches the same optimum as design() from its own starts."""
    if cut == "frequency":
        task = drifted_task(TASK, study.freq_drift_rel[end], 0.0)
    else:
        task = drifted_task(TASK, 0.0, study.offset_drift_rad[end])
    fresh = so.design(task, problem=problem, topologies="pea").designs["pea"].fun
    # 1e-4 relative: both are global to the optimiser's tolerance (docs/design.md); the chain may only
    # be lower (it has the extra starts)
    assert study.cut(cut)[2][end] <= fresh * (1 + 1e-4)
    assert study.cut(cut)[2][end] == pytest.approx(fresh, rel=1e-4)


# --- physics along the frequency cut ----------------------------------------------------------------

def resonance_tuned_pea(problem, task) -> so.Design:
    """The paper's PEA rule: k_p with the system resonance (eq. 5) at the task's frequency, eq. (7) angle."""
    k_p = natural.k_p_for_system_resonance(problem, task.freq_rad_s, task.offset_rad)
    return so.Design("pea", k_p=k_p, theta_nl_rad=natural.no_load_angle(problem, k_p, task.offset_rad))


def test_resonance_tuned_pea_is_best_near_its_frequency(problem):
    """On the default problem the fixed, resonance-tuned PEA's energy along ω has its minimum inside the
    ±30 % cut, between its system resonance ω_rs (= the task's 6 rad/s: the motor current's inertial part
    vanishes) and its link resonance ω_rl (8.15 rad/s: the gearbox output torque, and with it the
    gearbox loss, vanishes), as the optimum lies between them in the paper. Measured: at 6.3 rad/s."""
    design = resonance_tuned_pea(problem, TASK)
    result = off_design(design, TASK, problem=problem, offset_drift_rad=[0.0])
    i = int(np.argmin(result.freq_cut))
    assert 0 < i < len(result.freq_cut) - 1  # not at an end of the cut
    omega_rl = natural.pea_link_resonance(problem, design.k_p, TASK.offset_rad)
    # no tolerance below ω_rs beyond the grid: the minimum is on a grid point at or above it
    assert TASK.freq_rad_s <= result.freq_rad_s[i] <= omega_rl
    assert result.freq_cut[i] < min(result.freq_cut[0], result.freq_cut[-1])


def test_resonance_tuned_pea_without_losses_is_best_at_resonance(lossless):
    """Without friction and gearbox loss (η = 1) the tuned PEA's motor torque vanishes at ω_rs up to the
    pendulum's sin θ nonlinearity, so the design point is the cut's minimum, on a 1 % grid."""
    design = resonance_tuned_pea(lossless, TASK)
    result = off_design(design, TASK, problem=lossless, freq_drift_rel=np.linspace(-0.3, 0.3, 61), offset_drift_rad=[0.0])
    assert int(np.argmin(result.freq_cut)) == result.design_index[0]


# --- robustness bands -------------------------------------------------------------------------------

def test_bands_agree_with_a_root_search_on_the_exact_model(study, optimal_pea, problem):
    threshold = (1 + BAND_REL) * study.design_value

    def excess_freq(delta):
        return energy(optimal_pea, drifted_task(TASK, delta, 0.0), problem) - threshold

    def excess_offset(shift_deg):
        return energy(optimal_pea, drifted_task(TASK, 0.0, math.radians(shift_deg)), problem) - threshold

    f_lo, f_hi = study.freq_band_rad_s()
    o_lo, o_hi = study.offset_band_deg()
    # tolerance 0.1 grid step (0.3 rad/s, 2.5°): the edges are where the chord between two grid points
    # crosses the level, off the curve's crossing by at most h² max|f''| / (8 |f'|) ≈ 0.02 step for the
    # frequency edge; measured 0.010, 0.011 and 0.048 step for the three edges below
    freq_step, offset_step = 0.05 * TASK.freq_rad_s, 2.5
    assert f_hi == pytest.approx(TASK.freq_rad_s * (1 + brentq(excess_freq, 0.0, 0.3)), abs=0.1 * freq_step)
    assert o_lo == pytest.approx(30 + brentq(excess_offset, -15, 0.0), abs=0.1 * offset_step)
    assert o_hi == pytest.approx(30 + brentq(excess_offset, 0.0, 15), abs=0.1 * offset_step)
    # the same edges in radians: one interpolation on proportional axes, equal but for rounding (1e-12)
    assert study.offset_band_rad() == pytest.approx((math.radians(o_lo), math.radians(o_hi)), rel=1e-12)
    # below the design frequency the energy stays inside the band down to -30 %: no lower edge, and a
    # dense scan of the exact model (0.25 % steps) agrees
    assert f_lo is None
    assert max(excess_freq(d) for d in np.linspace(-0.3, 0.0, 121)) < 0


# --- outputs ----------------------------------------------------------------------------------------

def test_to_dict_is_json_with_degrees_at_the_edges(study):
    out = json.loads(json.dumps(study.to_dict(), allow_nan=False))
    np.testing.assert_allclose(out["offset_deg"], np.linspace(15, 45, 13), rtol=0, atol=1e-12)  # float rounding
    np.testing.assert_allclose(out["freq_rad_s"], np.linspace(4.2, 7.8, 13), rtol=0, atol=1e-12)
    assert np.shape(out["value"]) == (13, 13) and out["design_value"] == study.design_value
    assert len(out["cuts"]["frequency"]["reoptimised"]) == 13
    assert out["bands"]["freq_rad_s"][0] is None  # no lower edge within the grid (NaN/None at the edge)
    assert out["design"] == study.design.to_dict()


def test_without_reoptimisation_the_reoptimised_fields_are_none(problem, optimal_pea):
    result = off_design(optimal_pea, TASK, problem=problem, freq_drift_rel=[0.1], offset_drift_rad=[0.1])
    assert result.reoptimised_freq_cut is None and result.penalty("offset") is None
    assert all(r["reoptimised"] is None and r["penalty_pct"] is None for r in result.table_rows())
    assert json.loads(json.dumps(result.to_dict(), allow_nan=False))["cuts"]["offset"]["reoptimised"] is None


def test_table_rows(study):
    rows = study.table_rows()
    assert len(rows) == 13 + 13  # every point of both cuts, the design point in each
    design_rows = [r for r in rows if r["freq_drift_pct"] == 0 and r["offset_drift_deg"] == 0]
    assert len(design_rows) == 2
    for r in design_rows:
        assert r["change_pct"] == 0.0
        assert r["penalty_pct"] == pytest.approx(0.0, abs=1e-2)  # 1e-4 relative, as the re-optimisation
        assert r["pct_of_rigid"] == pytest.approx(100 * study.design_value / study.rigid_value[study.design_index])
    text = study.format_table()
    assert "energy_elec_J" in text and "within +10 %" in text


# --- bad input --------------------------------------------------------------------------------------

@pytest.mark.parametrize(("kwargs", "message"), [
    ({"freq_drift_rel": [0.1, math.nan]}, "finite"),
    ({"offset_drift_rad": [math.inf]}, "finite"),
    ({"freq_drift_rel": []}, "empty"),
    ({"offset_drift_rad": np.array([])}, "empty"),
    ({"freq_drift_rel": [-1.0, 0.2]}, "positive"),
    ({"freq_drift_rel": [-1.5]}, "positive"),
    ({"freq_drift_rel": [[0.1, 0.2]]}, "1-D"),
    ({"offset_drift_rad": ["a lot"]}, "numbers"),
    ({"objective": "comfort"}, "objective"),
])
def test_bad_input_raises_one_line(problem, optimal_pea, kwargs, message):
    with pytest.raises(so.SpringOptError, match=message) as info:
        off_design(optimal_pea, TASK, problem=problem, **kwargs)
    assert "\n" not in str(info.value)


def test_bad_design_or_task_raises(problem, optimal_pea):
    with pytest.raises(so.SpringOptError, match="Design"):
        off_design("pea", TASK, problem=problem)
    with pytest.raises(so.SpringOptError, match="Trajectory"):
        off_design(optimal_pea, (30, 15, 6), problem=problem)


# --- plot -------------------------------------------------------------------------------------------

def test_plot_writes_png(study, tmp_path):
    path = tmp_path / "off_design.png"
    plot_off_design(study, path)
    assert path.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n" and path.stat().st_size > 10_000


def test_plot_one_row_grid_without_reoptimisation(problem, optimal_pea, tmp_path):
    result = off_design(optimal_pea, TASK, problem=problem, offset_drift_rad=[0.0])
    paths = [tmp_path / "cut.png", tmp_path / "cut.svg"]
    plot_off_design(result, paths)
    assert all(p.stat().st_size > 0 for p in paths)
