"""Forward simulation under the paper's controllers, checked against the inverse model.

The independent checks: the plant driven open loop by the inverse model's current follows the task;
on a loss-free plant feedback linearisation is exact, so the closed loop reproduces inverse dynamics;
with losses the controller's steady-state energy is compared with ``evaluate``. With a series spring
and link Coulomb friction the quasi_static inverse energy is a lower bound for exact tracking
(docs/model.md, reversals of the link): the closed loop must not fall below it by more than 3 %, and
where it does (a loop too slow to track through the reversals) the tests pin the reason.
"""

import json
import math

import numpy as np
import pytest
from click.testing import CliRunner

import spring_opt as so
from spring_opt.cli.main import cli
from spring_opt.closed_loop.bandwidth import bandwidth_sweep, scaled_to_range
from spring_opt.closed_loop.controllers import pole_placement_gains
from spring_opt.closed_loop.forward_dynamics import open_loop
from spring_opt.closed_loop.simulate import Sensors, simulate
from spring_opt.model.natural import no_load_angle
from spring_opt.model.trajectory import sample_numeric
from spring_opt.plots import bandwidth_sweep_panels, plot_bandwidth_sweep
from spring_opt.tasks.trajectory_fit import builtin_trajectory_path, load_trajectory_file

deg = math.radians
PROBLEM = so.load_problem()
TWO_HARMONICS = load_trajectory_file(builtin_trajectory_path("two_harmonics")).trajectory
#: The default problem without the link's Coulomb friction T_c,l2: the inverse model then has no
#: neglected Coulomb step in the SEA spring deflection (docs/model.md, departure 5).
NO_LINK_COULOMB = PROBLEM.replace(T_c_l2_Nm=0.0)
LOSSLESS = PROBLEM.replace(T_c_l1_Nm=0.0, T_c_l2_Nm=0.0, nu_l1_Nms_rad=0.0, nu_l2_Nms_rad=0.0,
                           I_nl_A=0.0, eta_tr=1.0)


def task(offset_deg, freq, amplitude_deg=15.0):
    return so.Trajectory.sinusoid(deg(offset_deg), deg(amplitude_deg), freq)


PEA_PAPER = so.Design.from_values("pea", k_p=4.5, theta_nl_rad=no_load_angle(PROBLEM, 4.5, deg(10)))  # eq. (7)
SEA_PAPER = so.Design.from_values("sea", k_s=4.0)
DESIGNS = {
    "pea-paper": PEA_PAPER,
    "pea-6": so.Design.from_values("pea", k_p=6.0, theta_nl_rad=deg(17.3)),
    "pea-detuned": so.Design.from_values("pea", k_p=4.5, theta_nl_rad=deg(10.0)),
    "rigid": so.Design.from_values("rigid"),
    "sea-paper": SEA_PAPER,
    "sea-stiff": so.Design.from_values("sea", k_s=25.0),
    "spea": so.Design.from_values("spea", k_s=4.0, k_p=3.0, theta_nl_rad=deg(28.6)),
    # the quasi_static optima at 6 rad/s, 15 deg (docs/model.md, reversals of the link)
    "sea-1.37": so.Design.from_values("sea", k_s=1.37),
    "sea-2.04": so.Design.from_values("sea", k_s=2.04),
    "sea-3.18": so.Design.from_values("sea", k_s=3.18),
}

_CACHE = {}


def run(design_name, offset_deg, freq, amplitude_deg=15.0, problem=PROBLEM, **options):
    """simulate() with the defaults (8 × ω bandwidth, 5 + 10 periods), cached across tests."""
    key = (design_name, offset_deg, freq, amplitude_deg, problem.T_c_l2_Nm, problem.eta_tr,
           tuple(sorted(options.items())))
    if key not in _CACHE:
        _CACHE[key] = simulate(DESIGNS[design_name], task(offset_deg, freq, amplitude_deg), problem=problem, **options)
    return _CACHE[key]


# --- gains -------------------------------------------------------------------------------------------

@pytest.mark.parametrize("order", [2, 4])
def test_pole_placement_puts_every_pole_at_minus_bandwidth(order):
    gains = pole_placement_gains(order, 30.0)
    roots = np.roots([1.0, *reversed(gains)])
    np.testing.assert_allclose(roots, -30.0, rtol=1e-3)  # a repeated root: numpy's roots split it by ~eps^(1/r)
    assert gains == pytest.approx([30.0**2, 60.0] if order == 2 else [30.0**4, 4 * 30.0**3, 6 * 30.0**2, 120.0])


# --- plant against inverse dynamics, no controller ----------------------------------------------------

OPEN_LOOP = {
    "pea-paper": ("pea-paper", task(10, 5), PROBLEM),
    "rigid": ("rigid", task(20, 9, 10), PROBLEM),
    "sea-paper-no-link-coulomb": ("sea-paper", task(0, 7), NO_LINK_COULOMB),
    "spea-no-link-coulomb": ("spea", task(30, 5), NO_LINK_COULOMB),
}


def inverse_initial_state(design, trajectory, problem, series):
    d = sample_numeric(trajectory, series["time_s"].size)
    if design.topology in ("sea", "spea"):
        return [d[0, 0], d[1, 0], d[0, 0] + series["series_spring_torque_Nm"][0] / design.k_s,
                series["gearbox_speed_rad_s"][0]]
    return [d[0, 0], d[1, 0]]


@pytest.mark.parametrize(("name", "trajectory", "problem"), list(OPEN_LOOP.values()), ids=list(OPEN_LOOP))
def test_inverse_current_open_loop_follows_the_task(name, trajectory, problem):
    """The inverse model's current, fed to the forward plant without feedback, reproduces the task."""
    design = DESIGNS[name]
    n = 2048
    series = so.time_series(design, trajectory, problem=problem, n_samples=n)
    x0 = inverse_initial_state(design, trajectory, problem, series)
    out = open_loop(design, problem, trajectory.period_s, series["time_s"], series["current_A"], x0,
                    trajectory.period_s, n_out=n + 1)
    error = out["states"][0, :-1] - sample_numeric(trajectory, n)[0]
    # Measured over one period: 2e-5 .. 4e-3 deg, varying with N and the smoothing width without a
    # trend: at every reversal the friction step makes the open loop sensitive to where the linearly
    # interpolated current's jump (one sample wide) falls. 0.02 deg is 1e-3 of the amplitude and 150
    # times below the miss when the inverse model neglects the link's Coulomb step (next test).
    assert np.max(np.abs(np.degrees(error))) < 0.02


def test_inverse_current_misses_the_task_when_the_link_has_coulomb_friction():
    """With T_c,l2 > 0 the inverse model's current assumes a spring deflection without the Coulomb step
    (docs/model.md, departure 5); the physical plant does not follow it."""
    trajectory = task(0, 7)
    series = so.time_series(SEA_PAPER, trajectory, problem=PROBLEM, n_samples=2048)
    x0 = inverse_initial_state(SEA_PAPER, trajectory, PROBLEM, series)
    out = open_loop(SEA_PAPER, PROBLEM, trajectory.period_s, series["time_s"], series["current_A"], x0,
                    trajectory.period_s, n_out=2049)
    error = out["states"][0, :-1] - sample_numeric(trajectory, 2048)[0]
    assert np.max(np.abs(np.degrees(error))) > 1.0  # measured 2.9 deg after one period


# --- closed loop: exact where the controller's model is the plant -------------------------------------

LOSSLESS_CASES = {"pea-paper": (10, 5), "sea-paper": (0, 7), "spea": (30, 5), "rigid": (20, 9)}


@pytest.mark.parametrize("name", list(LOSSLESS_CASES))
def test_lossless_closed_loop_is_inverse_dynamics(name):
    """No friction, C = 1, ν_m = 0: eqs. (16)-(17) linearise the plant exactly, so the loop tracks perfectly
    and the energy is the inverse model's."""
    s = run(name, *LOSSLESS_CASES[name], problem=LOSSLESS)
    assert math.degrees(s.tracking_rms_rad) < 1e-5      # measured 4e-8 .. 2e-7 deg (CVODES tolerances)
    assert s.energy_relative_to_inverse == pytest.approx(0, abs=5e-5)  # measured 4e-8 .. 9e-6


# --- closed loop with the losses: the paper's operating points and others ------------------------------

# (design, offset, freq, amplitude, problem): within 3 % of inverse dynamics and tracking below 0.5 deg.
AGREEING = {
    "pea-paper-10deg-5": ("pea-paper", 10, 5, 15, PROBLEM),
    "pea-6-10deg-7": ("pea-6", 10, 7, 15, PROBLEM),
    "pea-detuned-30deg-4": ("pea-detuned", 30, 4, 15, PROBLEM),
    "rigid-20deg-9": ("rigid", 20, 9, 10, PROBLEM),
    "sea-paper-0deg-7-no-link-coulomb": ("sea-paper", 0, 7, 15, NO_LINK_COULOMB),
    "sea-paper-30deg-5-no-link-coulomb": ("sea-paper", 30, 5, 15, NO_LINK_COULOMB),
    "sea-stiff-10deg-12-no-link-coulomb": ("sea-stiff", 10, 12, 20, NO_LINK_COULOMB),
    "spea-30deg-5-no-link-coulomb": ("spea", 30, 5, 15, NO_LINK_COULOMB),
}


@pytest.mark.parametrize(("name", "offset", "freq", "amplitude", "problem"), list(AGREEING.values()),
                         ids=list(AGREEING))
def test_closed_loop_energy_matches_inverse_dynamics(name, offset, freq, amplitude, problem):
    s = run(name, offset, freq, amplitude, problem)
    # The agreement asked of the closed loop. Measured at the default bandwidth 8ω: tracking 0.03-0.32 deg, energy
    # −1.6 % .. −0.04 %; the closed loop is below inverse dynamics because the uncompensated losses
    # leave a small lag and amplitude loss (docs/simulate.md has the trend with the bandwidth).
    assert math.degrees(s.tracking_rms_rad) < 0.5
    assert abs(s.energy_relative_to_inverse) < 0.03


@pytest.mark.parametrize(("name", "offset", "freq"), [("pea-paper", 10, 5), ("sea-paper", 0, 7)],
                         ids=["pea-paper", "sea-paper"])
def test_periodic_steady_state(name, offset, freq):
    s = run(name, offset, freq)
    assert s.energy_change < 1e-3  # 0.1 %; measured 3e-7 (PEA), 5e-7 (SEA)
    assert s.period_energy_elec_J.size == s.startup_periods + s.periods == 15


def test_energy_balance_closes():
    """∫U I = copper + motor viscous + gearbox + shaft and link friction + L∫I İ + Δ(stored), per period."""
    for s in (run("pea-paper", 10, 5), run("sea-paper", 0, 7), run("spea", 30, 5)):
        scale = sum(abs(v) for k, v in s.balance_J.items() if k != "residual_J")
        assert abs(s.balance_J["residual_J"]) < 1e-5 * scale  # measured < 1e-6: CVODES tolerances 1e-8


def test_sea_paper_tracks_but_its_energy_parts_from_inverse_dynamics():
    """The paper's SEA at antiresonance tracks within 0.5 deg, but needs more than either inverse reading:
    at each link reversal the Coulomb step 2 T_c,l2 must pass the spring, so the gearbox shaft moves
    2 T_c,l2 / k_s = 3.7 deg; quasi_static books that move at its cheapest (slowly, while the link
    stands), paper not at all, and a loop that tracks makes it quickly. The excess grows with the
    loop's bandwidth."""
    s = run("sea-paper", 0, 7)
    assert math.degrees(s.tracking_rms_rad) < 0.5                  # measured 0.12 deg
    quasi_static, paper = (s.inverse_readings[r].metrics for r in ("quasi_static", "paper"))
    assert s.inverse is s.inverse_readings["quasi_static"]         # the default problem's reading
    # docs/model.md's table (the catalogue's no-load values since 2026-12; 0.3721 and 0.19803 J before)
    assert quasi_static["energy_elec_J"] == pytest.approx(0.3713, abs=1e-4)
    assert paper["energy_elec_J"] == pytest.approx(0.19722, abs=1e-5)
    # the readings differ by the reversal term alone (round-off of two evaluations)
    assert quasi_static["energy_elec_J"] - paper["energy_elec_J"] == pytest.approx(
        quasi_static["energy_reversal_J"], abs=1e-12)
    assert s.metrics["energy_elec_J"] > quasi_static["energy_elec_J"]  # 0.84 J against 0.37 J
    energies = [run("sea-paper", 0, 7, bandwidth_rad_s=w).metrics["energy_elec_J"] for w in (20.0, 30.0, 56.0)]
    assert energies[0] < energies[1] < energies[2]                # measured 0.376, 0.451, 0.841 J
    # Without the link's Coulomb friction the same loop agrees (test above: −0.3 %).


#: Series-spring cases with the link's Coulomb friction, at the default bandwidth 8ω:
#: (design, offset, freq, amplitude) and the measured closed loop against the quasi_static inverse.
BOUND_CASES = {
    "sea-paper-0deg-7": ("sea-paper", 0, 7, 15),       # +126 %
    "sea-paper-30deg-5": ("sea-paper", 30, 5, 15),     # +10.1 %
    "sea-stiff-10deg-12": ("sea-stiff", 10, 12, 20),   # +3.4 %
    "spea-30deg-5": ("spea", 30, 5, 15),               # +4.8 %
    "sea-1.37-0deg-6": ("sea-1.37", 0, 6, 15),         # +765 %
    "sea-2.04-30deg-6": ("sea-2.04", 30, 6, 15),       # +155 %
    "sea-3.18-50deg-6": ("sea-3.18", 50, 6, 15),       # +50 %
}


@pytest.mark.parametrize(("name", "offset", "freq", "amplitude"), list(BOUND_CASES.values()), ids=list(BOUND_CASES))
def test_series_spring_closed_loop_is_not_below_the_quasi_static_inverse(name, offset, freq, amplitude):
    """Exact tracking through a link reversal costs at least the quasi_static inverse energy (the move
    of the gearbox output made quasi-statically is its cheapest); a loop that tracks well pays more."""
    s = run(name, offset, freq, amplitude)
    assert math.degrees(s.tracking_rms_rad) < 0.25   # it tracks: measured 0.06 .. 0.22 deg
    # 3 %: the tracking lag of the uncompensated losses lowers the closed loop's energy by up to 1.6 %
    # where nothing else separates it from inverse dynamics (PEA, rigid, no link Coulomb friction, above)
    assert s.energy_relative_to("quasi_static") > -0.03
    # paper books no reversal move at all, so it lies further below (exactly: it is the same loop)
    assert s.energy_relative_to("paper") >= s.energy_relative_to("quasi_static")


@pytest.fixture(scope="module")
def sweep_sea_30deg():
    # 2 averaged periods after 3: the loop settles within the 2-period ramp (energy change 5e-7)
    return bandwidth_sweep(SEA_PAPER, task(30, 5), problem=PROBLEM, ratios=(2.0, 4.0, 8.0), periods=2, startup_periods=3)


def test_bandwidth_sweep_is_simulate(sweep_sea_30deg):
    sweep = sweep_sea_30deg
    s = simulate(SEA_PAPER, task(30, 5), problem=PROBLEM, bandwidth_rad_s=20.0, periods=2, startup_periods=3)
    assert sweep.bandwidth_rad_s.tolist() == [10.0, 20.0, 40.0]
    assert sweep.energy_elec_J[1] == s.metrics["energy_elec_J"]            # the same run
    assert sweep.tracking_rms_rad[1] == s.tracking_rms_rad
    assert sweep.inverse_J == {r: e.metrics["energy_elec_J"] for r, e in s.inverse_readings.items()}
    rows = json.loads(json.dumps(sweep.to_dict()))["bandwidths"]
    assert [r["ratio"] for r in rows] == [2.0, 4.0, 8.0]
    assert rows[1]["relative_to_quasi_static"] == s.energy_relative_to("quasi_static")


def test_a_slow_loop_falls_below_the_bound_by_not_tracking_the_task(sweep_sea_30deg):
    """Below about 6ω the loop no longer tracks through the reversals: it lags and moves less than the
    task's amplitude (11.3 deg of 15 at 2ω), and with less motion it needs less than the quasi_static
    inverse of the task. Against the quasi_static inverse of the sinusoid it actually moved (its mean
    and amplitude) the deficit nearly vanishes: the bound is one for exact tracking."""
    sweep = sweep_sea_30deg
    relative = sweep.relative_to("quasi_static")
    tracking = np.degrees(sweep.tracking_rms_rad)
    assert relative[0] < relative[1] < -0.03 < relative[2]       # measured −28.4 %, −6.1 %, +10.1 %
    assert tracking[0] > tracking[1] > 0.5 > tracking[2]         # measured 2.6, 0.81, 0.22 deg
    amplitude = np.degrees(sweep.amplitude_rad)
    assert amplitude[0] < amplitude[1] < amplitude[2] < 15.0     # measured 11.3, 14.0, 14.8 deg
    # The amplitude it moved explains the deficit: measured 80 % of it at 2ω, 99.5 % at 4ω (the rest
    # at 2ω is the shape: a 2.6 deg RMS error leaves the motion no sinusoid).
    quasi_static = sweep.inverse_J["quasi_static"]
    explained = (quasi_static - sweep.moved_inverse_J[:2]) / (quasi_static - sweep.energy_elec_J[:2])
    assert explained[0] > 0.7 and explained[1] > 0.9
    # 3 %: the same tracking-lag allowance as the bound itself (measured −0.0 % at 4ω)
    assert sweep.energy_elec_J[1] > (1 - 0.03) * sweep.moved_inverse_J[1]


def test_forcing_exact_tracking_through_the_reversals_costs_energy():
    """The paper's SEA at 0 deg, 7 rad/s, 2ω .. 16ω: tracking improves as (ω/ω_c)^1, the energy rises
    from about the quasi_static inverse to ten times it."""
    sweep = bandwidth_sweep(SEA_PAPER, task(0, 7), problem=PROBLEM, ratios=(2.0, 4.0, 16.0), periods=2,
                            startup_periods=3)
    assert np.all(np.diff(sweep.energy_elec_J) > 0)              # measured 0.339, 0.434, 3.80 J
    assert np.all(np.diff(sweep.tracking_rms_rad) < 0)           # measured 1.23, 0.43, 0.031 deg
    assert sweep.relative_to("quasi_static")[-1] > 5             # measured +920 %
    assert np.all(sweep.relative_to("paper") > sweep.relative_to("quasi_static"))
    axes = bandwidth_sweep_panels(sweep)
    assert len(axes) == 2 and len(axes[0].lines) == 4 and len(axes[1].lines) == 2  # loop, 2 readings, moved


def test_bandwidth_sweep_plot_file(tmp_path, sweep_sea_30deg):
    path = tmp_path / "sweep.png"
    plot_bandwidth_sweep(sweep_sea_30deg, str(path))
    assert path.stat().st_size > 10_000


def test_scaled_to_range():
    sinusoid = scaled_to_range(task(30, 5), deg(18), deg(40))
    expected = task(29, 5, 11)
    assert sinusoid.mean_rad == pytest.approx(expected.mean_rad, rel=1e-14)
    assert sinusoid.sin_rad[0] == pytest.approx(expected.sin_rad[0], rel=1e-14) and sinusoid.cos_rad == (0.0,)
    scaled = scaled_to_range(TWO_HARMONICS, deg(0), deg(30))
    angle, original = sample_numeric(scaled, 4096)[0], sample_numeric(TWO_HARMONICS, 4096)[0]
    assert [angle.min(), angle.max()] == pytest.approx([0.0, deg(30)], abs=1e-12)   # the same samples
    shape = (original - original.min()) / np.ptp(original)
    np.testing.assert_allclose((angle - angle.min()) / np.ptp(angle), shape, atol=1e-12)


def test_two_harmonics_break_the_bound_at_six_times_the_frequency():
    """The one case that falls below the bound with a small tracking error (docs/simulate.md): a hard
    task whose uncompensated losses leave a larger lag. At the default 8ω it keeps the bound."""
    sweep = bandwidth_sweep(SEA_PAPER, TWO_HARMONICS, problem=PROBLEM, ratios=(6.0, 8.0), periods=2, startup_periods=3)
    relative = sweep.relative_to("quasi_static")
    assert relative[0] < -0.03 < relative[1]                    # measured −5.3 %, +2.1 %
    assert math.degrees(sweep.tracking_rms_rad[0]) < 0.3        # measured 0.29 deg
    # against the task scaled to the range it moved (18.51 of 18.82 deg) the deficit is within the 3 %
    # lag allowance of the bound: measured −2.8 %
    assert sweep.energy_elec_J[0] > (1 - 0.03) * sweep.moved_inverse_J[0]


#: The sweeps of docs/simulate.md (2ω .. 16ω, default periods), and the stiff SEA on two harmonics.
SWEEP_CASES = {
    "sea-paper-0deg-7": ("sea-paper", task(0, 7)),
    "sea-paper-30deg-5": ("sea-paper", task(30, 5)),
    "sea-3.18-50deg-6": ("sea-3.18", task(50, 6)),
    "spea-30deg-5": ("spea", task(30, 5)),
    "sea-paper-two-harmonics": ("sea-paper", TWO_HARMONICS),
    "sea-stiff-two-harmonics": ("sea-stiff", TWO_HARMONICS),
}


@pytest.mark.slow
@pytest.mark.parametrize(("name", "trajectory"), list(SWEEP_CASES.values()), ids=list(SWEEP_CASES))
def test_bound_across_the_bandwidths(name, trajectory):
    sweep = bandwidth_sweep(DESIGNS[name], trajectory, problem=PROBLEM)
    relative = sweep.relative_to("quasi_static")
    # From the default 8ω on every case keeps the bound, with the 3 % tracking-lag allowance of the
    # bound tests above (measured ≥ −1.6 %, the stiff SEA on two harmonics at 8ω)
    assert np.all(relative[sweep.ratios >= 8] > -0.03)
    # A faster loop tracks better and costs more: measured monotonic from 2ω on in every case
    assert np.all(np.diff(sweep.tracking_rms_rad) < 0)
    assert np.all(np.diff(sweep.energy_elec_J) > 0)
    moved = sweep.energy_elec_J / sweep.moved_inverse_J - 1
    # Against the task scaled to the range it moved: within 5 % from 3ω on (measured ≥ −4.8 %, two
    # harmonics at 4ω) and 8 % at 2ω (measured ≥ −7.3 %, SEA 30° at 2ω), the remainder being a slow
    # loop's late, rounded turn at the reversals (docs/simulate.md)
    assert np.all(moved[sweep.ratios >= 3] > -0.05)
    assert np.all(moved > -0.08)


@pytest.mark.parametrize("ratios", [(), (0.0,), (float("nan"),), (-2.0, 4.0)],
                         ids=["empty", "zero", "nan", "negative"])
def test_bandwidth_sweep_bad_ratios(ratios):
    with pytest.raises(so.SpringOptError) as info:
        bandwidth_sweep(SEA_PAPER, task(0, 7), problem=PROBLEM, ratios=ratios)
    assert "\n" not in str(info.value)


# --- the feed-forward ---------------------------------------------------------------------------------

@pytest.mark.parametrize(("name", "offset", "freq", "problem", "bandwidth", "factor"), [
    ("pea-paper", 10, 5, PROBLEM, None, 2.0),        # measured 2.5x worse
    ("rigid", 20, 9, PROBLEM, None, 1.5),            # measured 1.9x
    ("sea-paper", 0, 7, PROBLEM, 10.0, 1.3),         # measured 1.5x at 10 rad/s (1.01x at the default 56)
    ("sea-paper", 0, 7, LOSSLESS, None, 1e3),        # measured 8e4x: the model terms make the loop exact
], ids=["pea-paper", "rigid", "sea-paper-bandwidth-10", "sea-lossless"])
def test_without_feedforward_tracking_is_worse(name, offset, freq, problem, bandwidth, factor):
    options = {} if bandwidth is None else {"bandwidth_rad_s": bandwidth}
    with_ff = run(name, offset, freq, problem=problem, **options)
    without = run(name, offset, freq, problem=problem, feedforward=False, **options)
    assert without.tracking_rms_rad > factor * with_ff.tracking_rms_rad


# --- numerics: smoothing, sampling, sensors -----------------------------------------------------------

@pytest.mark.parametrize(("name", "offset", "freq"), [("pea-paper", 10, 5), ("sea-paper", 0, 7)],
                         ids=["pea-paper", "sea-paper"])
def test_smoothing_width_does_not_change_the_energy(name, offset, freq):
    default = run(name, offset, freq)                                  # w = 1e-3 rad/s
    finer = run(name, offset, freq, speed_width_rad_s=1e-5)
    # measured 1e-5 (PEA) and 1.1e-4 (SEA) relative to w = 1e-5; CVODES needs no wider smoothing.
    # (Wider does matter for the SEA: w = 0.1 rad/s softens the link's friction reversal, −17 %.)
    assert finer.metrics["energy_elec_J"] == pytest.approx(default.metrics["energy_elec_J"], rel=2e-4)


@pytest.mark.parametrize(("name", "offset", "freq", "rtol"), [
    ("pea-paper", 10, 5, 5e-3),   # measured −4e-4
    ("sea-paper", 0, 7, 3e-2),    # measured +1.4 %: the fast gearbox-shaft transient at each reversal
], ids=["pea-paper", "sea-paper"])
def test_sampling_at_2khz_changes_little(name, offset, freq, rtol):
    """Zero-order hold at 2 kHz with exact angles: the continuous loop delayed by half a sample
    (phase ω_c T_s / 2 = 0.014 rad at 56 rad/s)."""
    continuous = run(name, offset, freq, periods=3)
    sampled = run(name, offset, freq, periods=3, sensors=Sensors(sampling_hz=2000.0))
    assert sampled.metrics["energy_elec_J"] == pytest.approx(continuous.metrics["energy_elec_J"], rel=rtol)
    assert sampled.tracking_rms_rad == pytest.approx(continuous.tracking_rms_rad, rel=0.1)
    assert sampled.energy_change < 1e-3  # quasi-periodic (2 kHz is not a multiple of ω/2π); measured 6e-5


def test_pea_with_encoders_and_differentiator():
    """The paper's sensors: 1000 counts per turn (the PEA reads θ = θ_m/n through the gear: steps of
    5.6e-5 rad), 2 kHz, first-order differentiation. A bare backward difference turns one count per
    sample into 0.11 rad/s of speed noise and R_1 into 0.3 A of current noise; with a 1 ms first-order
    filter on the speeds tracking and energy survive."""
    bare = run("pea-paper", 10, 5, periods=3, sensors=Sensors(2000.0, 1000))
    filtered = run("pea-paper", 10, 5, periods=3, sensors=Sensors(2000.0, 1000, 1e-3))
    assert math.degrees(filtered.tracking_rms_rad) < 0.5              # measured 0.094 deg
    assert abs(filtered.energy_relative_to_inverse) < 0.03            # measured −0.8 %
    assert bare.energy_relative_to_inverse > 0.05                     # measured +9 %: copper loss of the noise
    assert bare.metrics["current_rms_A"] > 1.3 * filtered.metrics["current_rms_A"]  # 0.183 against 0.119 A


def test_sea_link_encoder_quantisation_is_amplified():
    """The SEA's θ̇ comes from the link encoder; eq. (17) multiplies its noise by J_dr J_l2 R_1 /(k_s k_t)
    (73 A per rad/s at ω_c = 30 rad/s). With 2000 counts per turn and backward differences the current
    noise dominates the energy: a limit of the paper's sensor set with this controller, reported here."""
    s = run("sea-paper", 0, 7, periods=2, bandwidth_rad_s=30.0, sensors=Sensors(2000.0, 2000))
    ideal = run("sea-paper", 0, 7, bandwidth_rad_s=30.0)
    assert s.metrics["current_rms_A"] > 10 * ideal.metrics["current_rms_A"]   # measured 0.23 -> 166 A


def test_general_periodic_trajectory():
    """Two harmonics: the reference and the controller take any Fourier trajectory."""
    trajectory = so.Trajectory(6.0, deg(5), (deg(2), 0.0), (deg(12), deg(3)))
    s = simulate(PEA_PAPER, trajectory, problem=PROBLEM, periods=3)
    assert math.degrees(s.tracking_rms_rad) < 0.5
    assert abs(s.energy_relative_to_inverse) < 0.03   # measured −0.6 %, tracking 0.07 deg


# --- bad input ------------------------------------------------------------------------------------

@pytest.mark.parametrize("options", [
    {"bandwidth_rad_s": 0.0}, {"bandwidth_rad_s": float("nan")}, {"bandwidth_rad_s": -5.0},
    {"periods": 0}, {"periods": 2.5}, {"startup_periods": 1}, {"speed_width_rad_s": 0.0},
], ids=["zero-bandwidth", "nan-bandwidth", "negative-bandwidth", "zero-periods", "fractional-periods",
        "startup-shorter-than-ramp", "zero-width"])
def test_bad_options_raise_one_line(options):
    with pytest.raises(so.SpringOptError) as info:
        simulate(SEA_PAPER, task(0, 7), problem=PROBLEM, **options)
    assert "\n" not in str(info.value)


@pytest.mark.parametrize("kwargs", [
    {"sampling_hz": 0.0}, {"sampling_hz": float("inf")}, {"encoder_cpt": 1000},
    {"sampling_hz": 2000.0, "encoder_cpt": 0}, {"sampling_hz": 2000.0, "encoder_cpt": 10.5},
    {"sampling_hz": 2000.0, "velocity_filter_s": -1e-3}, {"velocity_filter_s": 1e-3},
], ids=["zero-rate", "inf-rate", "encoder-without-rate", "zero-counts", "fractional-counts",
        "negative-filter", "filter-without-rate"])
def test_bad_sensors_raise(kwargs):
    with pytest.raises(so.SpringOptError):
        Sensors(**kwargs)


# --- command line -------------------------------------------------------------------------------------

def invoke(args):
    try:
        runner = CliRunner(mix_stderr=False)
    except TypeError:
        runner = CliRunner()
    return runner.invoke(cli, args, catch_exceptions=False)


SEA_ARGS = ["simulate", "--topology", "sea", "--ks", "4", "--offset", "0", "--freq", "7"]


def test_cli_json_is_the_api_result():
    result = invoke([*SEA_ARGS, "--periods", "10", "--json"])
    assert result.exit_code == 0, result.stderr
    out = json.loads(result.stdout)
    assert {"topology", "design", "task", "metrics", "tracking_rms_deg", "inverse_dynamics"} <= set(out)
    assert out["topology"] == "sea" and out["design"] == {"k_s": 4.0}
    assert out["task"] == {"offset_deg": 0.0, "amplitude_deg": 15.0, "freq_rad_s": 7.0}
    api = run("sea-paper", 0, 7)
    # evaluate's names, but for the inverse model's reversal term: the closed-loop plant makes that move
    assert set(out["metrics"]) == set(so.evaluate(SEA_PAPER, task(0, 7)).metrics) - {"energy_reversal_J"}
    assert out["metrics"]["energy_elec_J"] == pytest.approx(api.metrics["energy_elec_J"], rel=1e-9)  # same run
    assert out["tracking_rms_deg"] == pytest.approx(math.degrees(api.tracking_rms_rad), rel=1e-9)
    assert out["inverse_dynamics"]["energy_elec_J"] == so.evaluate(SEA_PAPER, task(0, 7)).metrics["energy_elec_J"]
    assert out["controller"]["bandwidth_rad_s"] == 56.0  # default 8 × --freq
    inverse = out["inverse_dynamics"]
    assert inverse["sea_reversal"] == out["model"]["sea_reversal"] == "quasi_static"
    for reading in ("quasi_static", "paper"):
        evaluation = so.evaluate(SEA_PAPER, task(0, 7), problem=PROBLEM.replace(sea_reversal=reading)).metrics
        assert inverse["readings"][reading]["energy_elec_J"] == evaluation["energy_elec_J"]
        assert inverse["readings"][reading]["relative_difference"] == pytest.approx(
            api.energy_relative_to(reading), rel=1e-9)
    assert inverse["readings"]["paper"]["energy_reversal_J"] == 0.0
    assert inverse["readings"]["quasi_static"]["energy_reversal_J"] == pytest.approx(0.1741, abs=1e-4)


def test_cli_sea_text_shows_both_readings():
    result = invoke([*SEA_ARGS, "--periods", "2", "--sea-reversal", "paper"])
    assert result.exit_code == 0, result.stderr
    lines = result.stdout.splitlines()
    assert "(sea_reversal = paper)" in lines[0]
    header = next(line for line in lines if line.startswith("quantity"))
    assert "inverse, quasi_static" in header and "inverse, paper" in header
    reversals = next(line for line in lines if "link reversals" in line).split()
    assert reversals[-4:] == ["-", "0.1741", "0", "J"]
    assert any(line.startswith("Electrical energy +") and "against the quasi_static inverse" in line
               and "against paper" in line for line in lines)
    assert "Below that bound" not in result.stdout  # measured +126 %


def test_cli_says_when_the_loop_is_below_the_bound():
    # 2ω: tracking 2.6 deg RMS, −28 % against the quasi_static inverse
    result = invoke(["simulate", "--topology", "sea", "--ks", "4", "--offset", "30", "--freq", "5", "--periods", "2",
                     "--gains-bandwidth", "10"])
    assert result.exit_code == 0, result.stderr
    assert "Below that bound by more than 3 %: the loop does not track exactly" in result.stdout


def test_cli_bandwidth_sweep(tmp_path):
    path = tmp_path / "sweep.png"
    args = ["simulate", "--topology", "sea", "--ks", "4", "--offset", "30", "--freq", "5", "--periods", "2",
            "--startup-periods", "3", "--bandwidth-sweep"]
    result = invoke([*args, "--plot", str(path)])
    assert result.exit_code == 0, result.stderr
    lines = result.stdout.splitlines()
    # the catalogue's no-load values since 2026-12 (1.633 and 1.523 J with the earlier estimates)
    assert lines[1].startswith("Inverse dynamics: quasi_static 1.618 J, paper 1.508 J")
    assert lines[2].split()[:2] == ["ω_c/ω", "ω_c"]
    assert [line.split()[0] for line in lines[3:10]] == ["2", "3", "4", "6", "8", "12", "16"]
    assert path.stat().st_size > 10_000
    out = json.loads(invoke([*args, "--json"]).stdout)
    assert [row["ratio"] for row in out["bandwidths"]] == [2.0, 3.0, 4.0, 6.0, 8.0, 12.0, 16.0]
    assert set(out["inverse_dynamics"]) == {"quasi_static", "paper"}
    assert out["model"] == {"sea_reversal": "quasi_static"}
    assert out["bandwidths"][4]["relative_to_quasi_static"] == pytest.approx(0.10, abs=0.01)  # measured +10.1 %


def test_cli_text_and_plot(tmp_path):
    path = tmp_path / "pea.png"
    result = invoke(["simulate", "--topology", "pea", "--kp", "4.5", "--theta-nl", "19.67", "--offset", "10",
                     "--freq", "5", "--periods", "3", "--gains-bandwidth", "40", "--plot", str(path)])
    assert result.exit_code == 0, result.stderr
    text = result.stdout
    assert text.startswith("PEA on beckerle2017 under eq. (16)")
    assert "tracking error RMS" in text and "against inverse dynamics" in text
    assert path.stat().st_size > 10_000


def test_cli_sampled_options():
    result = invoke(["simulate", "--topology", "rigid", "--offset", "20", "--freq", "9", "--amplitude", "10",
                     "--periods", "1", "--sampling-hz", "2000", "--encoder-cpt", "1000",
                     "--velocity-filter-ms", "1", "--json"])
    assert result.exit_code == 0, result.stderr
    out = json.loads(result.stdout)
    assert out["sensors"] == {"sampling_hz": 2000.0, "encoder_cpt": 1000, "velocity_filter_s": 1e-3}


@pytest.mark.parametrize("extra", [
    ["--gains-bandwidth", "0"], ["--gains-bandwidth", "nan"], ["--periods", "0"], ["--startup-periods", "1"],
    ["--encoder-cpt", "1000"], ["--sampling-hz", "-2000"], ["--velocity-filter-ms", "nan"],
    ["--velocity-filter-ms", "-1", "--sampling-hz", "2000"], ["--plot", "out.txt"],
    ["--plot", "/nonexistent/dir/p.png"], ["--freq", "0"], ["--kp", "3"], ["--ks", "inf"],
    ["--bandwidth-sweep", "--gains-bandwidth", "20"],
], ids=["zero-bandwidth", "nan-bandwidth", "zero-periods", "short-startup", "encoder-without-rate",
        "negative-rate", "nan-filter", "negative-filter", "plot-suffix", "plot-folder", "zero-freq",
        "unwanted-kp", "inf-ks", "sweep-with-bandwidth"])
def test_cli_bad_input_one_error_line(extra):
    result = invoke([*SEA_ARGS, *extra])
    assert result.exit_code != 0
    assert result.stdout == ""
    lines = result.stderr.splitlines()
    assert len(lines) == 1 and lines[0].startswith("error: "), result.stderr


def test_cli_missing_design_value():
    result = invoke(["simulate", "--topology", "pea", "--kp", "4.5", "--offset", "10", "--freq", "5"])
    assert result.exit_code != 0 and result.stderr.startswith("error: topology pea needs theta_nl")
