"""Trajectories from data (spring_opt.tasks.trajectory_fit): the Fourier fit recovers known trajectories,
the period and the number of harmonics are found, the energy on a fitted trajectory agrees with an
independent numpy evaluation of docs/model.md, bad data and files are refused in one line, and the shipped
gait example loads."""

import itertools
import json
import math
from pathlib import Path

import numpy as np
import pytest
from scipy import optimize

import spring_opt as so
from spring_opt import SpringOptError
from spring_opt.tasks.trajectory_fit import (
    FittedTrajectory,
    builtin_trajectory_path,
    fit_trajectory,
    load_trajectory_csv,
    load_trajectory_file,
)

deg = math.radians

# The two-harmonic trajectory of problems/two_harmonics.toml: 17° + Σ a_h cos(hωt) + b_h sin(hωt).
OMEGA = 6.0
PERIOD = 2 * math.pi / OMEGA
MEAN = deg(17.0)
COS = (deg(11.5), deg(2.3))
SIN = (deg(14.3), deg(-3.4))


def two_harmonics(t):
    return (MEAN + COS[0] * np.cos(OMEGA * t) + SIN[0] * np.sin(OMEGA * t)
            + COS[1] * np.cos(2 * OMEGA * t) + SIN[1] * np.sin(2 * OMEGA * t))


def uniform_times(periods, per_period=64, endpoint=False):
    """Samples t_i = i T/N over a number of periods, with or without the end point t = periods·T."""
    count = round(periods * per_period) + (1 if endpoint else 0)
    return np.arange(count) * PERIOD / per_period


def assert_one_line(exc_info, *words):
    message = str(exc_info.value)
    assert "\n" not in message, message
    for word in words:
        assert word in message, message


# --- known trajectories are recovered -------------------------------------------------------------

@pytest.mark.parametrize("given", [False, True], ids=["detected", "given"])
def test_sinusoid_recovered(given):
    """θ = 30° + 15° sin(6t) over 3.3 periods (not a whole number) at 50 samples per period."""
    t = uniform_times(3.3, 50)
    fit = fit_trajectory(t, deg(30) + deg(15) * np.sin(OMEGA * t), period_s=PERIOD if given else None)
    assert fit.period_detected is not given
    assert fit.harmonics == 1                                   # noise-free: the residual rule stops at 1
    # Noise-free data: least squares and the Gauss-Newton polish of ω are exact to round-off (measured
    # ~1e-15); 1e-10 leaves room for it.
    assert fit.trajectory.freq_rad_s == pytest.approx(OMEGA, rel=1e-10)
    assert fit.trajectory.offset_rad == pytest.approx(deg(30), abs=1e-10)
    assert fit.trajectory.sin_rad[0] == pytest.approx(deg(15), abs=1e-10)
    assert fit.trajectory.cos_rad[0] == pytest.approx(0.0, abs=1e-10)
    assert fit.periods_covered == pytest.approx(3.3, rel=1e-9)
    assert fit.residual_rms_rad < 1e-12                         # round-off
    assert not fit.uneven


def test_two_harmonics_coefficients_and_k():
    t = uniform_times(3)
    fit = fit_trajectory(t, two_harmonics(t))
    assert fit.harmonics == 2                                   # K = 1 leaves the 2nd harmonic (4.1°)
    traj = fit.trajectory
    # Noise-free: exact to round-off (measured < 1e-15 rad); 1e-9 rad is far inside the brief's 1e-6.
    assert traj.freq_rad_s == pytest.approx(OMEGA, rel=1e-10)
    assert traj.mean_rad == pytest.approx(MEAN, abs=1e-9)
    np.testing.assert_allclose(traj.cos_rad, COS, atol=1e-9)
    np.testing.assert_allclose(traj.sin_rad, SIN, atol=1e-9)


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_two_harmonics_with_noise_still_k2(seed):
    """0.1° of white noise on 3 periods of 64 samples: the rule must not take harmonics that fit noise."""
    sigma = deg(0.1)
    t = uniform_times(3)
    y = two_harmonics(t) + np.random.default_rng(seed).normal(0.0, sigma, t.size)
    fit = fit_trajectory(t, y)
    assert fit.harmonics == 2
    # Each coefficient's standard error is σ·√(2/N) = 0.0102° (N = 192); the period's error adds
    # little at 3 periods. 6 standard errors: 0.06°.
    tol = 6 * sigma * math.sqrt(2 / t.size)
    np.testing.assert_allclose(fit.trajectory.cos_rad, COS, atol=tol)
    np.testing.assert_allclose(fit.trajectory.sin_rad, SIN, atol=tol)
    assert fit.trajectory.freq_rad_s == pytest.approx(OMEGA, rel=1e-3)   # measured ≤ 6e-5
    # The RMS residual estimates σ (with 2K + 1 = 5 of 192 degrees of freedom used): within 20 %.
    assert fit.residual_rms_rad == pytest.approx(sigma, rel=0.2)


def test_harmonics_given_are_used():
    t = uniform_times(3)
    fit = fit_trajectory(t, two_harmonics(t), harmonics=5)
    assert fit.harmonics == 5
    # The extra harmonics of a noise-free two-harmonic fit are zero to round-off:
    np.testing.assert_allclose(fit.trajectory.cos_rad[2:] + fit.trajectory.sin_rad[2:], 0.0, atol=1e-9)


# --- energy on a fitted trajectory against docs/model.md in plain numpy --------------------------------

def fourier_derivatives(t, omega, mean, cos, sin, orders=4):
    """θ, θ̇, θ̈, θ⃛ of the Fourier series at times t, differentiated analytically."""
    out = []
    for k in range(orders):
        total = np.full_like(t, mean) if k == 0 else np.zeros_like(t)
        for h, (a, b) in enumerate(zip(cos, sin, strict=True), start=1):
            w = h * omega
            # d^k/dt^k cos(wt) = w^k cos(wt + kπ/2), likewise sin
            total += w**k * (a * np.cos(w * t + k * np.pi / 2) + b * np.sin(w * t + k * np.pi / 2))
        out.append(total)
    return out


def elec_power_pea(problem, t, k_p, theta_nl, traj):
    """P_elec = U·I of a PEA (k_p = 0: rigid), docs/model.md: eqs. (2), (1), (3), (13), (14); the inductive
    voltage L·dI/dt with C held and the Coulomb step left out, as docs/model.md pins it."""
    p = problem
    th, th_d, th_dd, th_ddd = fourier_derivatives(t, traj["omega"], traj["mean"], traj["cos"], traj["sin"])
    j_l = p.J_l1_kg_m2 + p.J_l2_kg_m2
    t_c = p.T_c_l1_Nm + p.T_c_l2_Nm
    nu = p.nu_l1_Nms_rad + p.nu_l2_Nms_rad
    mgl = p.mass_kg * p.gravity_m_s2 * p.com_distance_m
    torque = j_l * th_dd + t_c * np.sign(th_d) + nu * th_d + mgl * np.sin(th) + k_p * (th - theta_nl)
    torque_rate = j_l * th_ddd + nu * th_dd + (mgl * np.cos(th) + k_p) * th_d
    c = np.where(torque * th_d > 0, 1 / p.eta_tr, p.eta_tr)                      # eq. (3)
    n = p.gear_ratio
    j_mt = p.J_m_kg_m2 + p.J_tr_kg_m2
    nu_m = p.k_t_Nm_A * p.I_nl_A / (p.omega_nl_rpm * 2 * math.pi / 60)            # eq. (14)
    motor_torque = j_mt * n * th_dd + c * torque / n                               # eq. (1)
    current = (motor_torque + nu_m * n * th_d) / p.k_t_Nm_A                        # eq. (13)
    current_rate = (j_mt * n * th_ddd + c * torque_rate / n + nu_m * n * th_dd) / p.k_t_Nm_A
    voltage = p.L_H * current_rate + p.R_ohm * current + p.k_t_Nm_A * n * th_d
    return voltage * current


def reference_energy(problem, k_p, theta_nl, traj, points=20000):
    """∫_T P_elec dt: the period cut at the zeros of θ̇ (found by brentq: P jumps there with the
    Coulomb step), each piece by the midpoint rule, `points` in all (second order on each piece)."""
    period = 2 * math.pi / traj["omega"]

    def speed(x):
        return fourier_derivatives(np.atleast_1d(x), traj["omega"], traj["mean"], traj["cos"], traj["sin"])[1]

    grid = np.linspace(0.0, period, 4001)
    values = speed(grid)
    cuts = [optimize.brentq(lambda x: speed(x)[0], grid[i], grid[i + 1], xtol=1e-15)
            for i in range(grid.size - 1) if values[i] * values[i + 1] < 0]
    bounds = [0.0, *cuts, period]
    total = 0.0
    for a, b in itertools.pairwise(bounds):
        m = max(8, round(points * (b - a) / period))
        mid = a + (np.arange(m) + 0.5) * (b - a) / m
        total += elec_power_pea(problem, mid, k_p, theta_nl, traj).sum() * (b - a) / m
    return total


@pytest.mark.parametrize(("k_p", "theta_nl_deg"), [(6.0, 25.0), (0.0, None)], ids=["pea", "rigid"])
def test_energy_on_fitted_trajectory_matches_numpy(problem, k_p, theta_nl_deg):
    t = uniform_times(3)
    fitted = fit_trajectory(t, two_harmonics(t))
    if theta_nl_deg is None:
        design = so.Design.from_values("rigid")
        theta_nl = 0.0
    else:
        theta_nl = deg(theta_nl_deg)
        design = so.Design.from_values("pea", k_p=k_p, theta_nl_rad=theta_nl)
    model = so.evaluate(design, fitted.trajectory, problem=problem).metrics["energy_elec_J"]
    truth = {"omega": OMEGA, "mean": MEAN, "cos": COS, "sin": SIN}   # the true series, not the fit
    reference = reference_energy(problem, k_p, theta_nl, truth)
    # The model samples 256 midpoints with the jump correction (second order where the zeros of θ̇
    # fall inside a cell, as here): docs/model.md measures 1.4e-5 (PEA) to 8.5e-5 (SEA) relative at
    # 256. The fit's error (< 1e-15 rad) and the reference's (20000 points, exact cuts: 4e-9 from
    # 200000) are far below. Measured: 3.9e-5 (PEA), 2.2e-6 (rigid); the model at 16384 samples
    # agrees with the reference to 4e-8 and 8e-8, so the gap is the model's sampling. Bound 1e-4.
    assert model == pytest.approx(reference, rel=1e-4)


# --- period detection -----------------------------------------------------------------------------

@pytest.mark.parametrize("periods", [1, 2, 3, 4])  # 2: its one-period lag is just past half the record
@pytest.mark.parametrize("endpoint", [False, True], ids=["no-endpoint", "endpoint"])
def test_period_detected_whole_periods(periods, endpoint):
    """t_i = i T/64 for i < 64·periods, and with the end point t = periods·T added: both give T."""
    t = uniform_times(periods, endpoint=endpoint)
    fit = fit_trajectory(t, two_harmonics(t))
    assert fit.period_detected
    assert fit.period_s == pytest.approx(PERIOD, rel=1e-10)     # noise-free: exact to round-off
    # span + one step: 64·periods steps without the end point, one more with it
    assert fit.periods_covered == pytest.approx(periods + (1 / 64 if endpoint else 0), rel=1e-9)
    assert fit.harmonics == 2
    assert not fit.uneven


def test_mild_jitter_still_fits():
    """Sample times jittered by up to ±10 % of the step: least squares needs no uniform grid."""
    rng = np.random.default_rng(7)
    t = uniform_times(3) + rng.uniform(-0.1, 0.1, 192) * PERIOD / 64
    fit = fit_trajectory(t - t[0], two_harmonics(t - t[0]))
    assert fit.uneven                                            # reported
    assert fit.period_s == pytest.approx(PERIOD, rel=1e-10)      # noise-free: exact to round-off
    np.testing.assert_allclose(fit.trajectory.cos_rad, COS, atol=1e-9)
    np.testing.assert_allclose(fit.trajectory.sin_rad, SIN, atol=1e-9)


def test_time_origin_is_the_first_sample():
    """Data starting at t = 5 s: the trajectory's t = 0 is the first sample (phase of the data)."""
    t = uniform_times(3)
    fit = fit_trajectory(t + 5.0, two_harmonics(t))
    np.testing.assert_allclose(fit.trajectory.sin_rad, SIN, atol=1e-9)


# --- refusals ---------------------------------------------------------------------------------------

def _data(times, values):
    return lambda: (times, values)


T3 = uniform_times(3, 100)
Y3 = two_harmonics(T3)

REFUSALS = {
    "too-few-samples": (lambda: (T3[:7], Y3[:7]), {}, "too short"),
    "shorter-than-period-given": (lambda: (T3, Y3), {"period_s": 4 * PERIOD}, "too short"),
    "shorter-than-period-detected": (lambda: (T3[:90], Y3[:90]), {}, "shorter than one period"),
    "half-sine": (lambda: (np.linspace(0, PERIOD / 2, 50), np.sin(OMEGA * np.linspace(0, PERIOD / 2, 50))),
                  {}, "shorter than one period"),
    "ramp": (lambda: (T3, 0.1 * T3), {}, "not periodic"),
    "step": (lambda: (T3, Y3 + 0.15 * (T3 > 1.5 * PERIOD)), {}, "not periodic"),
    "drift": (lambda: (T3, Y3 + 0.03 * T3), {}, "drift"),
    "noise-only": (lambda: (T3, np.random.default_rng(0).normal(0, 0.1, T3.size)), {}, "not periodic"),
    "constant": (lambda: (T3, np.full(T3.size, 0.3)), {}, "no motion"),
    "gap": (lambda: (np.r_[T3[:100], T3[120:]], np.r_[Y3[:100], Y3[120:]]), {}, "gap"),
    "duplicate-time": (lambda: (np.r_[T3[:10], T3[9:]], np.r_[Y3[:10], Y3[9:]]), {}, "time_s[10]"),
    "decreasing-time": (lambda: (np.r_[T3[:10], T3[8], T3[11:]], np.r_[Y3[:10], Y3[8], Y3[11:]]), {},
                        "time_s[10]"),
    "nan": (lambda: (T3, np.where(np.arange(T3.size) == 5, np.nan, Y3)), {}, "angle_rad[5]"),
    "lengths": (lambda: (T3, Y3[:-1]), {}, "300 times but 299 angles"),
    "period-negative": (lambda: (T3, Y3), {"period_s": -1.0}, "period_s must be positive"),
    "period-nan": (lambda: (T3, Y3), {"period_s": float("nan")}, "period_s must be positive"),
    "harmonics-zero": (lambda: (T3, Y3), {"harmonics": 0}, "harmonics must lie in 1..20"),
    "harmonics-21": (lambda: (T3, Y3), {"harmonics": 21}, "harmonics must lie in 1..20"),
    "harmonics-float": (lambda: (T3, Y3), {"harmonics": 2.0}, "whole number"),
    "harmonics-beyond-sampling": (lambda: (uniform_times(3, 40), two_harmonics(uniform_times(3, 40))),
                                  {"harmonics": 12}, "more than the sampling determines"),
}


@pytest.mark.parametrize(("make", "options", "words"), list(REFUSALS.values()), ids=list(REFUSALS))
def test_refusals_one_line(make, options, words):
    times, values = make()
    with pytest.raises(SpringOptError) as exc_info:
        fit_trajectory(times, values, **options)
    assert_one_line(exc_info, words)


def test_refusal_names_the_source():
    with pytest.raises(SpringOptError) as exc_info:
        fit_trajectory(T3, 0.1 * T3, source="knee.csv")
    assert str(exc_info.value).startswith("knee.csv: not periodic")


# --- CSV files --------------------------------------------------------------------------------------

def write_csv(path: Path, times, angles_deg, header="time_s,angle_deg", sep=",", tail="") -> Path:
    rows = "".join(f"{t:.9f}{sep}{a:.9f}\n" for t, a in zip(times, angles_deg, strict=True))
    path.write_text(header + "\n" + rows + tail, encoding="utf-8")
    return path


def test_csv_fits_with_whitespace_and_trailing_blank_lines(tmp_path):
    t = uniform_times(3)
    path = write_csv(tmp_path / "knee.csv", t, np.degrees(two_harmonics(t)), header=" time_s ,  angle_deg ",
                     sep=" ,  ", tail="\n  \n\n")
    fit = load_trajectory_csv(path)
    assert fit.source == str(path) and fit.samples == 192 and fit.form == "data"
    # 9 decimals of degrees in the file: 1e-9 deg ≈ 2e-11 rad of rounding per value
    np.testing.assert_allclose(fit.trajectory.sin_rad, SIN, atol=1e-9)
    assert fit.period_s == pytest.approx(PERIOD, rel=1e-9)


def _csv_text(lines):
    return "\n".join(lines) + "\n"


GOOD_ROWS = [f"{t:.6f},{a:.6f}"
             for t, a in zip(uniform_times(3), np.degrees(two_harmonics(uniform_times(3))), strict=True)]

CSV_ERRORS = {
    "non-numeric": (["time_s,angle_deg", *GOOD_ROWS[:5], "0.5,abc", *GOOD_ROWS[6:]], ("line 7", "'abc'")),
    "non-numeric-time": (["time_s,angle_deg", *GOOD_ROWS[:2], "x,1.0", *GOOD_ROWS[3:]], ("line 4", "time_s 'x'")),
    "missing-column": (["time_s", *[r.split(",")[0] for r in GOOD_ROWS]], ("line 1", "missing column 'angle_deg'")),
    "extra-column": (["time_s,angle_deg,hip_deg", *[r + ",1" for r in GOOD_ROWS]], ("unexpected column 'hip_deg'",)),
    "swapped-columns": (["angle_deg,time_s", *GOOD_ROWS], ("out of order",)),
    "three-values": (["time_s,angle_deg", GOOD_ROWS[0] + ",3", *GOOD_ROWS[1:]], ("line 2", "expected 2 values")),
    "blank-inside": (["time_s,angle_deg", *GOOD_ROWS[:3], "", *GOOD_ROWS[3:]], ("line 5", "blank line")),
    "header-only": (["time_s,angle_deg"], ("no data",)),
    "repeated-time": (["time_s,angle_deg", *GOOD_ROWS[:4], GOOD_ROWS[3], *GOOD_ROWS[5:]],
                      ("line 6", "line 5", "increase strictly")),
    "nan-cell": (["time_s,angle_deg", *GOOD_ROWS[:3], "0.05,nan", *GOOD_ROWS[4:]], ("line 5", "not finite")),
}


@pytest.mark.parametrize(("lines", "words"), list(CSV_ERRORS.values()), ids=list(CSV_ERRORS))
def test_csv_errors_name_file_and_line(tmp_path, lines, words):
    path = tmp_path / "bad.csv"
    path.write_text(_csv_text(lines), encoding="utf-8")
    with pytest.raises(SpringOptError) as exc_info:
        load_trajectory_file(path)
    assert_one_line(exc_info, str(path), *words)


def test_csv_missing_file(tmp_path):
    with pytest.raises(SpringOptError) as exc_info:
        load_trajectory_csv(tmp_path / "nothere.csv")
    assert_one_line(exc_info, "nothere.csv", "cannot read")


# --- TOML task files --------------------------------------------------------------------------------

def test_toml_sinusoid(tmp_path):
    path = tmp_path / "task.toml"
    path.write_text("[trajectory]\noffset_deg = 30\namplitude_deg = 15\nfreq_rad_s = 6\n", encoding="utf-8")
    fit = load_trajectory_file(path)
    assert fit.form == "sinusoid" and fit.trajectory == so.Trajectory.sinusoid(deg(30), deg(15), 6.0)
    assert fit.residual_rms_rad == 0.0 and fit.periods_covered is None and fit.samples == 0


def test_toml_coefficients_builtin_two_harmonics():
    fit = load_trajectory_file("two_harmonics")
    assert fit.form == "coefficients" and fit.source == "two_harmonics.toml"
    traj = fit.trajectory
    assert traj.freq_rad_s == OMEGA
    # degrees → radians once: exact to round-off
    assert traj.mean_rad == pytest.approx(MEAN, rel=1e-15)
    np.testing.assert_allclose(traj.cos_rad, COS, rtol=1e-15)
    np.testing.assert_allclose(traj.sin_rad, SIN, rtol=1e-15)


def test_toml_coefficients_with_period(tmp_path):
    path = tmp_path / "task.toml"
    path.write_text("[trajectory]\nperiod_s = 2.0\nmean_deg = 5\ncos_deg = [1.0]\nsin_deg = [2.0]\n",
                    encoding="utf-8")
    assert load_trajectory_file(path).trajectory.freq_rad_s == pytest.approx(math.pi, rel=1e-15)


def test_toml_data_file_relative_and_overrides(tmp_path):
    t = uniform_times(3)
    (tmp_path / "data").mkdir()
    write_csv(tmp_path / "data" / "knee.csv", t, np.degrees(two_harmonics(t)))
    task = tmp_path / "task.toml"
    task.write_text(f'name = "knee"\n[trajectory]\nfile = "data/knee.csv"\nperiod_s = {PERIOD!r}\n'
                    "harmonics = 3\n", encoding="utf-8")
    fit = load_trajectory_file(task)
    assert fit.harmonics == 3 and not fit.period_detected and fit.source.endswith("knee.csv")
    fit = load_trajectory_file(task, harmonics=4)                 # the caller's values win
    assert fit.harmonics == 4
    fit = load_trajectory_file(task, period_s=PERIOD * (1 + 1e-6))
    assert fit.period_s == pytest.approx(PERIOD * (1 + 1e-6), rel=1e-15)


TOML_ERRORS = {
    "mixed-forms": ('[trajectory]\nfile = "x.csv"\namplitude_deg = 3\n', ("mixes forms", "'file'", "'amplitude_deg'")),
    "unknown-key": ("[trajectory]\noffset_deg = 30\namplitude_deg = 15\nfreq_rad_s = 6\nphase_deg = 3\n",
                    ("unknown key 'trajectory.phase_deg'",)),
    "unknown-top-key": ("foo = 1\n[trajectory]\noffset_deg = 30\namplitude_deg = 15\nfreq_rad_s = 6\n",
                        ("unknown key 'foo'",)),
    "no-table": ('name = "x"\n', ("no [trajectory] table",)),
    "no-form": ("[trajectory]\nfreq_rad_s = 6\n", ("needs",)),
    "missing-key": ("[trajectory]\noffset_deg = 30\nfreq_rad_s = 6\n", ("missing key 'trajectory.amplitude_deg'",)),
    "no-frequency": ("[trajectory]\noffset_deg = 30\namplitude_deg = 15\n", ("freq_rad_s or period_s",)),
    "frequency-and-period": ("[trajectory]\nfreq_rad_s = 6\nperiod_s = 1\nmean_deg = 1\ncos_deg = [1]\nsin_deg = [1]\n",
                             ("not both",)),
    "lengths-differ": ("[trajectory]\nfreq_rad_s = 6\nmean_deg = 10\ncos_deg = [1, 2]\nsin_deg = [3]\n",
                       ("cos_deg has 2 values but sin_deg 1",)),
    "string-value": ('[trajectory]\noffset_deg = "30"\namplitude_deg = 15\nfreq_rad_s = 6\n',
                     ("trajectory.offset_deg must be a finite number",)),
    "negative-amplitude": ("[trajectory]\noffset_deg = 30\namplitude_deg = -15\nfreq_rad_s = 6\n",
                           ("amplitude_deg must not be negative",)),
    "negative-frequency": ("[trajectory]\noffset_deg = 30\namplitude_deg = 15\nfreq_rad_s = -6\n",
                           ("freq_rad_s must be positive",)),
    "data-file-missing": ('[trajectory]\nfile = "nothere.csv"\n', ("trajectory.file", "nothere.csv")),
    "data-file-not-csv": ('[trajectory]\nfile = "other.toml"\n', ("must name a .csv file",)),
    "harmonics-not-integer": ('[trajectory]\nfile = "x.csv"\nharmonics = 2.5\n', ("whole number",)),
    "broken-toml": ("[trajectory\n", ("not valid TOML",)),
}


@pytest.mark.parametrize(("text", "words"), list(TOML_ERRORS.values()), ids=list(TOML_ERRORS))
def test_toml_errors_name_file_and_key(tmp_path, text, words):
    path = tmp_path / "task.toml"
    path.write_text(text, encoding="utf-8")
    with pytest.raises(SpringOptError) as exc_info:
        load_trajectory_file(path)
    assert_one_line(exc_info, str(path), *words)


def test_period_and_harmonics_refused_for_coefficient_forms():
    with pytest.raises(SpringOptError) as exc_info:
        load_trajectory_file("two_harmonics", harmonics=3)
    assert_one_line(exc_info, "two_harmonics.toml", "apply to data files")


@pytest.mark.parametrize(("name", "words"), [("task.txt", ("unknown trajectory file type '.txt'",)),
                                             ("no_such_builtin", ("no trajectory file or built-in", "gait_knee"))])
def test_bad_names(name, words):
    with pytest.raises(SpringOptError) as exc_info:
        load_trajectory_file(name)
    assert_one_line(exc_info, *words)


# --- the shipped gait example -----------------------------------------------------------------------

def knee_construction_deg(t):
    """The generator of problems/gait_knee.csv without its noise (docs/trajectories.md)."""
    phase = t / 1.1

    def bump(amplitude, centre, kappa):
        return amplitude * np.exp(kappa * (np.cos(2 * np.pi * (phase - centre)) - 1))

    return 2.0 + bump(14.0, 0.14, 6.0) + bump(57.0, 0.71, 2.8)


@pytest.fixture(scope="module")
def gait() -> FittedTrajectory:
    return load_trajectory_file("gait_knee")


def test_gait_loads_by_name_and_path(gait):
    by_path = load_trajectory_file(Path(str(builtin_trajectory_path("gait_knee"))))
    assert by_path.trajectory == gait.trajectory
    csv_path = Path(str(builtin_trajectory_path("gait_knee"))).with_suffix(".csv")
    assert load_trajectory_file(csv_path).trajectory == gait.trajectory


def test_gait_fit(gait):
    assert gait.samples == 330 and gait.period_detected and not gait.uneven
    # Three strides of 1.1 s with 0.1° noise: the stride to 2 ms (measured 0.01 ms).
    assert gait.period_s == pytest.approx(1.1, abs=2e-3)
    assert gait.periods_covered == pytest.approx(3.0, abs=0.01)
    # The construction's harmonics fall below the noise's standard error (0.008° per coefficient)
    # after the 7th-8th (0.08°, 0.02°): the rule takes 7; anything in 3..12 is sensible.
    assert 3 <= gait.harmonics <= 12
    # Residual: the 0.1° noise (and 0.01° rounding), nothing systematic: RMS below 0.12° (measured 0.094°).
    assert math.degrees(gait.residual_rms_rad) < 0.12
    # Against the noise-free construction: the fit averages the noise out, to 0.05° RMS (measured 0.029°).
    t = np.linspace(0, 1.1, 200, endpoint=False)
    fitted = np.degrees(_evaluate(gait.trajectory, t))
    assert np.sqrt(np.mean((fitted - knee_construction_deg(t)) ** 2)) < 0.05


def _evaluate(traj, t):
    return fourier_derivatives(t, traj.freq_rad_s, traj.mean_rad, traj.cos_rad, traj.sin_rad, orders=1)[0]


def test_gait_shape_is_knee_like(gait):
    """Heel strike near 5°, stance flexion 15-20°, swing peak near 60° (docs/trajectories.md)."""
    t = np.linspace(0, gait.period_s, 1000, endpoint=False)
    knee = np.degrees(_evaluate(gait.trajectory, t))
    assert knee[0] == pytest.approx(5.3, abs=0.5)
    stance = knee[t < 0.4 * gait.period_s]
    assert 15 < stance.max() < 20
    assert knee.max() == pytest.approx(59.0, abs=1.0)


def test_to_dict_is_json_with_degrees(gait):
    data = json.loads(json.dumps(gait.to_dict()))
    assert data["residual_rms_deg"] == pytest.approx(math.degrees(gait.residual_rms_rad), rel=1e-15)
    assert data["harmonics"] == gait.harmonics and data["source"].endswith("gait_knee.csv")
    assert len(data["trajectory"]["cos_deg"]) == gait.harmonics


@pytest.mark.parametrize("periods", [2, 4])
def test_sinusoid_of_whole_periods_has_its_own_period(periods):
    """Exactly two (or four) periods of a sinusoid at 100 Hz, rounded to 1e-4 deg: the fit must find T,
    not the record's span with the sinusoid as its 2nd harmonic (found by the CLI's CSV-vs-flags check)."""
    t = np.arange(0.0, periods * 2 * math.pi / 6.0, 0.01)
    fit = fit_trajectory(t, np.radians(np.round(30 + 15 * np.sin(6 * t), 4)))
    assert fit.harmonics == 1
    assert fit.period_s == pytest.approx(2 * math.pi / 6.0, rel=1e-6)  # rounding noise of 1e-4 deg


# --- the fit's own numerics in place of scipy (its import was a third of a cold trajectory design) -------

@pytest.mark.parametrize("alpha", [1e-3, 1e-2, 0.05])
def test_f_quantile_bound_holds_for_every_even_numerator(alpha):
    """fourier_fit.f_quantile_bound (the quantile at 2 numerator degrees of freedom, closed form) is
    scipy's quantile at 2 and above it at every even numerator 4..200, on denominators 3..5000 (at 1
    and 2 the quantile grows with the numerator, and the bound is +inf)."""
    from scipy import special

    from spring_opt.tasks.fourier_fit import f_quantile_bound

    assert f_quantile_bound(1, alpha) == f_quantile_bound(2, alpha) == math.inf
    assert special.fdtri(4, 2, 1 - alpha) > special.fdtri(2, 2, 1 - alpha)  # why: no bound there
    for d2 in np.unique(np.geomspace(3, 5000, 40).astype(int)):
        bound = f_quantile_bound(int(d2), alpha)
        assert bound == pytest.approx(special.fdtri(2, d2, 1 - alpha), rel=1e-9)
        for d1 in range(4, 201, 2):
            assert special.fdtri(d1, d2, 1 - alpha) < bound, (d1, d2)


def test_golden_minimum_against_scipy_bounded_brent():
    from spring_opt.tasks.fourier_fit import golden_minimum

    x, fun = golden_minimum(lambda v: (v - 0.3) ** 2 + 1.0, 0.0, 1.0, 1e-12)
    # a quadratic's values tie within round-off √ε ≈ 1.5e-8 from its minimum: no search does better
    assert x == pytest.approx(0.3, abs=3e-8) and fun == pytest.approx(1.0, abs=1e-15)

    def wavy(v):
        return math.cos(3.0 * v) + 0.1 * v * v

    ours = golden_minimum(wavy, 0.5, 1.5, 1e-12)
    theirs = optimize.minimize_scalar(wavy, bounds=(0.5, 1.5), method="bounded", options={"xatol": 1e-12})
    assert ours[0] == pytest.approx(theirs.x, abs=3e-8) and ours[1] <= theirs.fun + 1e-14  # √ε apart at most


def test_a_trajectory_design_imports_no_scipy():
    """A cold ``spring-opt design --trajectory`` pays no scipy import (0.5 s before 2026-12-15): the
    period search and the harmonic choice of the gait need neither scipy.optimize nor scipy.special."""
    import subprocess
    import sys

    code = ("import sys; from spring_opt.tasks.trajectory_fit import load_trajectory_file; "
            "load_trajectory_file('gait_knee'); print(sorted(m for m in sys.modules if m.split('.')[0] == 'scipy'))")
    done = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=120,
                          cwd=Path(__file__).resolve().parents[1])
    assert done.returncode == 0, done.stderr
    assert done.stdout.strip() == "[]"
