"""The actuator model: limits between topologies, the energy balance over a period, the smooth model's
convergence to the exact one, and the metrics' convergence with the number of samples."""

import math

import numpy as np
import pytest

import spring_opt as so
from spring_opt.model import natural
from spring_opt.model.metrics import METRIC_NAMES, SERIES_NAMES
from spring_opt.model.period import DRIVE_FIELDS, evaluate_many, exact_samples, period_functions
from spring_opt.model.trajectory import sample_numeric

deg = math.radians


def pea(k_p, theta_nl_deg):
    return so.Design.from_values("pea", k_p=k_p, theta_nl_rad=deg(theta_nl_deg))


def sea(k_s):
    return so.Design.from_values("sea", k_s=k_s)


def spea(k_s, k_p, theta_nl_deg):
    return so.Design.from_values("spea", k_s=k_s, k_p=k_p, theta_nl_rad=deg(theta_nl_deg))


def rigid():
    return so.Design.from_values("rigid")


def task(offset_deg, freq, amplitude_deg=15.0):
    return so.Trajectory.sinusoid(deg(offset_deg), deg(amplitude_deg), freq)


# Designs and tasks used below: the paper's tuned PEA and SEA, detuned ones, an SPEA and the rigid drive.
CASES = {
    "pea-tuned-10deg-7": (pea(6.0, 17.3), task(10, 7)),
    "pea-detuned-30deg-4": (pea(4.5, 10.0), task(30, 4)),
    "sea-antires-0deg-7": (sea(4.0), task(0, 7)),
    "sea-30deg-5": (sea(4.0), task(30, 5)),
    "sea-stiff-10deg-12": (sea(25.0), task(10, 12, 20)),
    "spea-30deg-5": (spea(4.0, 3.0, 28.6), task(30, 5)),
    "rigid-20deg-9": (rigid(), task(20, 9, 10)),
}
case_params = pytest.mark.parametrize(("design", "trajectory"), list(CASES.values()), ids=list(CASES))
task_params = pytest.mark.parametrize("trajectory", [t for _, t in CASES.values()],
                                      ids=[name.split("-", 1)[1] for name in CASES])


# --- the model's equations written out independently ------------------------------------------------

def link_load_and_rate(problem, design, d):
    """Series-spring torque without its Coulomb step, eq. (9) first line (+ the SPEA's parallel spring),
    and its time derivative, from the trajectory samples d = (θ, θ̇, θ̈, θ⃛, …)."""
    k_p, m_p, _ = design.model_variables()
    load = (problem.J_l2_kg_m2 * d[2] + problem.nu_l2_Nms_rad * d[1]
            + problem.Mgl_Nm * np.sin(d[0]) + k_p * d[0] - m_p)
    rate = (problem.J_l2_kg_m2 * d[3] + problem.nu_l2_Nms_rad * d[2]
            + (problem.Mgl_Nm * np.cos(d[0]) + k_p) * d[1])
    return load, rate


@case_params
def test_rows_match_equations_written_out(problem, design, trajectory):
    """Gearbox torque (eqs. 1-2, 8-9 as docs/model.md reads them) and current (eqs. 3, 13) against numpy."""
    n_samples = 128
    rows = so.time_series(design, trajectory, problem=problem, n_samples=n_samples)
    d = sample_numeric(trajectory, n_samples)
    c_s = design.model_values()["c_s"]
    load, rate = link_load_and_rate(problem, design, d)
    rate2 = (problem.J_l2_kg_m2 * d[4] + problem.nu_l2_Nms_rad * d[3]
             + (problem.Mgl_Nm * np.cos(d[0]) + design.k_p) * d[2] - problem.Mgl_Nm * np.sin(d[0]) * d[1]**2)
    q_d, q_dd = d[1] + c_s * rate, d[2] + c_s * rate2
    spring = load + problem.T_c_l2_Nm * np.sign(d[1])
    torque = spring + problem.J_l1_kg_m2 * q_dd + problem.T_c_l1_Nm * np.sign(q_d) + problem.nu_l1_Nms_rad * q_d
    n = problem.gear_ratio
    c = np.where(torque * q_d > 0, 1 / problem.eta_tr, problem.eta_tr)
    motor_torque = problem.J_mt_kg_m2 * n * q_dd + c * torque / n
    current = (motor_torque + problem.nu_m_Nms_rad * n * q_d) / problem.k_t_Nm_A
    scale = np.abs(torque).max()
    assert np.abs(rows["gearbox_torque_Nm"] - torque).max() < 1e-12 * scale  # same formula, round-off
    assert np.abs(rows["current_A"] - current).max() < 1e-12 * np.abs(current).max()  # round-off
    assert np.abs(rows["motor_speed_rad_s"] - n * q_d).max() < 1e-12 * n * np.abs(q_d).max()  # round-off
    assert np.abs(rows["series_spring_torque_Nm"] - spring).max() < 1e-12 * scale  # round-off


# --- static torque and limits between topologies -----------------------------------------------------

@pytest.mark.parametrize("offset_deg", [-20.0, 0.0, 10.0, 30.0, 60.0])
@pytest.mark.parametrize("k_p", [2.0, 6.0, 20.0])
def test_static_gearbox_torque_zero_at_eq7_angle(frictionless, k_p, offset_deg):
    """Holding θ_o (amplitude → 0, slow) with θ_nl from eq. (7) needs no gearbox torque."""
    amplitude, freq = 1e-9, 0.1
    offset = deg(offset_deg)
    theta_nl = natural.no_load_angle(frictionless, k_p, offset)
    design = so.Design.from_values("pea", k_p=k_p, theta_nl_rad=theta_nl)
    holding = so.time_series(design, so.Trajectory.sinusoid(offset, amplitude, freq), problem=frictionless, n_samples=64)
    # What is left is the linear response to the 1e-9 rad motion, (k_p + Mgl cos θ_o + J_l ω²) θ_a
    # ≤ 3e-8 N·m, plus round-off of the ~1 N·m spring and gravity torques that cancel.
    assert np.abs(holding["gearbox_torque_Nm"]).max() < 1e-7
    # Contrast: a no-load angle 1° off eq. (7) needs k_p·1° of holding torque.
    off = so.Design.from_values("pea", k_p=k_p, theta_nl_rad=theta_nl + deg(1))
    off_torque = so.time_series(off, so.Trajectory.sinusoid(offset, amplitude, freq), problem=frictionless, n_samples=64)
    # rel: the same ≤ 3e-8 N·m response against k_p·1° ≥ 0.035 N·m.
    assert np.abs(off_torque["gearbox_torque_Nm"]) == pytest.approx(k_p * deg(1), rel=1e-5)


def common_metrics(a: dict, b: dict) -> list[str]:
    return [k for k in a if k in b and a[k] is not None and b[k] is not None]


@task_params
def test_pea_without_spring_is_rigid(problem, trajectory):
    without = so.evaluate(so.Design.from_values("pea", k_p=0.0, theta_nl_rad=0.3), trajectory, problem=problem).metrics
    reference = so.evaluate(rigid(), trajectory, problem=problem).metrics
    for key in common_metrics(without, reference):
        assert without[key] == pytest.approx(reference[key], rel=1e-14, abs=1e-15), key  # same expressions


@task_params
def test_spea_without_parallel_spring_is_sea(problem, trajectory):
    without = so.evaluate(spea(4.0, 0.0, 25.0), trajectory, problem=problem).metrics
    reference = so.evaluate(sea(4.0), trajectory, problem=problem).metrics
    for key in common_metrics(without, reference):
        assert without[key] == pytest.approx(reference[key], rel=1e-14, abs=1e-15), key  # same expressions


@pytest.mark.parametrize("trajectory", [task(0, 7), task(30, 5), task(10, 12)], ids=["0deg-7", "30deg-5", "10deg-12"])
def test_sea_approaches_rigid_as_1_over_ks(problem, trajectory):
    """The model is smooth in c_s = 1/k_s and c_s = 0 is the rigid drive: the difference is ~ c_s."""
    reference = so.evaluate(rigid(), trajectory, problem=problem).metrics
    keys = ["energy_elec_J", "energy_elec_noregen_J", "energy_mech_J", "peak_mech_power_W", "current_rms_A",
            "current_peak_A", "voltage_peak_V"]  # the first seven of docs/model.md's metrics table
    stiffnesses = [1e3, 1e4, 1e5, 1e6]
    differences = np.array([[abs(so.evaluate(sea(k_s), trajectory, problem=problem).metrics[k] - reference[k])
                             for k in keys] for k_s in stiffnesses])
    ratios = differences[:-1] / differences[1:]
    # First order: each tenfold k_s divides the difference by 10 (1 + O(c_s)); measured 9.99-10.0
    # from 1e3 on (at 1e2 the O(c_s²) term still shows: 9.3-11).
    assert np.all((ratios > 9.5) & (ratios < 10.5)), ratios
    limit = so.evaluate(sea(1e12), trajectory, problem=problem).metrics
    for key in keys:
        assert limit[key] == pytest.approx(reference[key], rel=1e-9), key  # c_s = 1e-12: first order ~1e-11


@case_params
def test_metric_consistency(problem, design, trajectory):
    m = so.evaluate(design, trajectory, problem=problem).metrics
    assert m["energy_elec_noregen_J"] >= m["energy_elec_J"]
    assert m["energy_mech_J"] >= 0 and m["peak_mech_power_W"] >= 0
    assert m["current_rms_A"] <= m["current_peak_A"]
    assert m["energy_mech_J"] <= m["peak_mech_power_W"] * trajectory.period_s
    if "series_spring_deflection_peak_rad" in m:
        assert m["series_spring_deflection_peak_rad"] == pytest.approx(
            m["series_spring_torque_peak_Nm"] / design.k_s, rel=1e-15)  # one division
    if m.get("parallel_spring_deflection_peak_rad") is not None:
        assert m["parallel_spring_deflection_peak_rad"] == pytest.approx(
            m["parallel_spring_torque_peak_Nm"] / design.k_p, rel=1e-15)  # one division


# --- energy balance ----------------------------------------------------------------------------------

def jump_corrected_weights(switching_rows):
    """The exact integrator's jump correction written out (docs/model.md, "Sampling and quadrature"):
    on an interval where a switching row changes sign at the fraction α, sample i's value holds for α·dt,
    i.e. weight (α − ½) on (f_i − f_i+1); two rows crossing in one interval share their mean α."""
    count, alpha_sum = 0, 0
    for row in switching_rows:
        nxt = np.roll(row, -1)
        crosses = row * nxt < 0
        count = count + crosses
        alpha_sum = alpha_sum + np.where(crosses, row / np.where(crosses, row - nxt, 1), 0)
    return np.where(count > 0, alpha_sum / np.maximum(count, 1) - 0.5, 0)


def energy_terms(problem, design, trajectory, n_samples, corrected=False):
    """Net electrical energy and every loss, from the time-series rows and the trajectory samples, by the
    rectangle rule (``corrected``: with the exact integrator's jump correction).

    ∫ U I = ∫ R I² + L∫ I İ + ∫ k_t θ̇_m I, and k_t θ̇_m I = θ̇_m T_m + ν_m θ̇_m²,
    θ̇_m T_m = J_mt n² q̇ q̈ + P_mech + (C − 1) P_mech, and P_mech = T_g q̇ splits into friction at q̇
    and θ̇ plus time derivatives of kinetic, gravity and spring energy, which integrate to zero — except
    c_s T_c,l2 sign(θ̇) d(link load)/dt: the spring torque has the Coulomb step, its deflection
    (q − θ = c_s · load) does not (the paper's neglected Coulomb derivatives).
    """
    rows = so.time_series(design, trajectory, problem=problem, n_samples=n_samples)
    d = sample_numeric(trajectory, n_samples)
    dt = trajectory.period_s / n_samples
    c_s = design.model_values()["c_s"]
    _, rate = link_load_and_rate(problem, design, d)
    link_speed, shaft_speed = d[1], d[1] + c_s * rate
    current, mech_power = rows["current_A"], rows["mech_power_W"]
    c = np.where(mech_power > 0, 1 / problem.eta_tr, problem.eta_tr)                       # eq. (3)
    inductive_voltage = rows["voltage_V"] - problem.R_ohm * current - problem.k_t_Nm_A * rows["motor_speed_rad_s"]

    weights = jump_corrected_weights((link_speed, shaft_speed)) if corrected else 0

    def integral(values):
        return float((np.sum(values) + np.sum(weights * (values - np.roll(values, -1)))) * dt)

    return {
        "elec": integral(rows["elec_power_W"]),
        "copper": integral(problem.R_ohm * current**2),
        "motor_viscous": integral(problem.nu_m_Nms_rad * (problem.gear_ratio * shaft_speed) ** 2),
        "shaft_friction": integral(problem.T_c_l1_Nm * np.abs(shaft_speed) + problem.nu_l1_Nms_rad * shaft_speed**2),
        "link_friction": integral(problem.T_c_l2_Nm * np.abs(link_speed) + problem.nu_l2_Nms_rad * link_speed**2),
        "gearbox": integral((c - 1) * mech_power),
        "coulomb_deflection": integral(c_s * problem.T_c_l2_Nm * np.sign(link_speed) * rate),
        "inductance": integral(inductive_voltage * current),
    }


@pytest.mark.parametrize("n_samples", [64, 256])
@case_params
def test_energy_balance_closes(problem, design, trajectory, n_samples):
    """Net electrical energy = copper + motor viscous + friction + gearbox loss (+ the two model terms)."""
    t = energy_terms(problem, design, trajectory, n_samples)
    losses = t["copper"] + t["motor_viscous"] + t["shaft_friction"] + t["link_friction"] + t["gearbox"]
    residual = t["elec"] - losses - t["coulomb_deflection"] - t["inductance"]
    # Pointwise identities; what is integrated is d/dt of smooth periodic energies, which the rectangle
    # rule sums to round-off (measured ≤ 1.4e-15 J) at any N.
    assert abs(residual) < 1e-12 * t["elec"]
    assert t["copper"] > 0 and t["gearbox"] > 0 and t["link_friction"] > 0


def jump_energy(problem, design, trajectory, n_samples):
    """Σ L Δ(I²)/2 over the current's jumps, found independently of the model's rows: at the zeros of
    θ̇ and q̇ (Coulomb steps, the gearbox switch), located by linear interpolation, with I extrapolated
    linearly to the jump from each side."""
    rows = so.time_series(design, trajectory, problem=problem, n_samples=n_samples)
    d = sample_numeric(trajectory, n_samples)
    _, rate = link_load_and_rate(problem, design, d)
    current = rows["current_A"]
    total, magnitude, done = 0.0, 0.0, set()
    for s in (d[1], d[1] + design.model_values()["c_s"] * rate):
        for i in np.flatnonzero(np.sign(s) != np.sign(np.roll(s, -1))):
            if i in done:  # θ̇ and q̇ cross in the same interval (always in a PEA): one jump
                continue
            done.add(i)
            before, at, after, later = (current[(i + k) % n_samples] for k in (-1, 0, 1, 2))
            alpha = s[i] / (s[i] - s[(i + 1) % n_samples])
            left = at + alpha * (at - before)
            right = after - (1 - alpha) * (later - after)
            total += (right**2 - left**2) / 2
            magnitude += abs(right**2 - left**2) / 2
    return problem.L_H * total, problem.L_H * magnitude


@case_params
def test_inductance_term_is_the_dropped_jump_energy(problem, design, trajectory):
    """L∫I İ over the smooth stretches = −Σ L Δ(I²)/2 over the jumps (I²/2 is periodic); tiny."""
    n_samples = 1024
    t = energy_terms(problem, design, trajectory, n_samples)
    jumps, jumps_magnitude = jump_energy(problem, design, trajectory, n_samples)
    # Jumps located and extrapolated to O(dt²); the jumps of one period partly cancel (SPEA: to 2 %), so
    # compare with their summed magnitude: measured ≤ 1.3e-3 of it at N = 1024.
    assert abs(t["inductance"] + jumps) < 5e-3 * jumps_magnitude
    # Measured |L∫I İ| / E ≤ 6.1e-4 (stiff SEA, 20°, 12 rad/s), typically 1e-5..1e-4.
    assert abs(t["inductance"]) < 1e-3 * t["elec"]


@case_params
def test_coulomb_deflection_term_closed_form(problem, design, trajectory):
    """For θ = θ_a sin ωt + θ_o: c_s T_c,l2 ∫ sign(θ̇) dLoad = 2 c_s T_c,l2 (Load(top) − Load(bottom)),
    at the turning points θ_o ± θ_a where θ̇ = 0 and θ̈ = ∓θ_a ω²."""
    t = energy_terms(problem, design, trajectory, 256)
    k_p, m_p, c_s = design.model_variables()
    a, o, w = trajectory.amplitude_rad, trajectory.offset_rad, trajectory.freq_rad_s

    def load(theta, theta_dd):
        return problem.J_l2_kg_m2 * theta_dd + problem.Mgl_Nm * math.sin(theta) + k_p * theta - m_p

    expected = 2 * c_s * problem.T_c_l2_Nm * (load(o + a, -a * w**2) - load(o - a, a * w**2))
    # The jumps of sign(θ̇) fall on cell boundaries of the midpoint grid, so the rectangle rule of the
    # jumping integrand is second order: measured ≤ 3.7e-5 relative at N = 256.
    assert t["coulomb_deflection"] == pytest.approx(expected, rel=1e-4, abs=1e-15)


def test_coulomb_deflection_term_size(problem):
    """How much the neglected Coulomb derivatives matter (docs/model.md): for the paper's SEA at its
    antiresonance (k_s = 4, 0°, 7 rad/s) the model's net energy is 0.115 J lower than its losses,
    about 58 % of the net energy; with T_c,l2 = 0 the term vanishes."""
    design, trajectory = CASES["sea-antires-0deg-7"]
    t = energy_terms(problem, design, trajectory, 256)
    assert t["coulomb_deflection"] == pytest.approx(-0.1147, abs=5e-4)  # pinned to the 4 digits quoted
    assert t["coulomb_deflection"] / t["elec"] == pytest.approx(-0.58, abs=0.01)  # pinned to 2 digits
    no_step = energy_terms(problem.replace(T_c_l2_Nm=0.0), design, trajectory, 256)
    assert no_step["coulomb_deflection"] == 0.0


# --- reversals of the link (docs/model.md, "Reversals of the link") --------------------------------

def reversal_work(problem, design, trajectory, n_samples):
    """W_r per sample interval, written out in numpy from the trajectory samples: at a change of
    sign(θ̇) between samples i and i+1, ΔT_s = T_c,l2 Δsign and Δq = c_s ΔT_s, and
    W = Δq (load_r + T_c,l2 (s_i + s_i+1)/2) + T_c,l1 |Δq|, with load_r the running rectangle sum of
    d(load)/dt at the cell boundary, put on the sampled load, and moved to the zero of θ̇."""
    d = sample_numeric(trajectory, n_samples)
    dt = trajectory.period_s / n_samples
    c_s = design.model_values()["c_s"]
    load, rate = link_load_and_rate(problem, design, d)
    speed, speed_next = d[1], np.roll(d[1], -1)
    s, s_next = np.sign(speed), np.sign(speed_next)
    running = dt * np.cumsum(rate)
    boundary = running + np.mean(0.5 * (load + np.roll(load, -1)) - running)
    with np.errstate(invalid="ignore", divide="ignore"):
        alpha = np.where(s != s_next, speed / (speed - speed_next), 0.5)
    load_r = boundary + (alpha - 0.5) * dt * 0.5 * (rate + np.roll(rate, -1))
    deflection = c_s * problem.T_c_l2_Nm * (s_next - s)
    return deflection * (load_r + 0.5 * problem.T_c_l2_Nm * (s + s_next)) + problem.T_c_l1_Nm * np.abs(deflection)


def gearbox_factor(problem, work):
    return np.where(work > 0, 1 / problem.eta_tr, problem.eta_tr)  # eq. (3) on the reversal's work


def two_harmonics():
    """An asymmetric periodic task (harmonics 1 and 2): its reversals fall off the cell boundaries."""
    return so.Trajectory(4.0, deg(10), (deg(3.0), deg(-2.0)), (deg(15.0), deg(4.0)))


REVERSAL_CASES = {
    "sea-antires-0deg-7": CASES["sea-antires-0deg-7"],
    "sea-30deg-5": CASES["sea-30deg-5"],
    "sea-stiff-10deg-12": CASES["sea-stiff-10deg-12"],
    "sea-soft-45deg-3": (sea(0.5), task(45, 3, 25)),
    "spea-30deg-5": CASES["spea-30deg-5"],
    "spea-60deg-8": (spea(2.0, 8.0, 70.0), task(60, 8, 10)),
}
reversal_params = pytest.mark.parametrize(("design", "trajectory"), list(REVERSAL_CASES.values()),
                                          ids=list(REVERSAL_CASES))


def reversal_balance(problem, design, trajectory, n_samples, corrected=False):
    """(net, Σ dissipations) per period on the samples: the rectangle rule of the rows (whose
    pointwise decomposition test_energy_balance_closes checks) plus the model's reversal energy on the
    net side, and its gearbox loss (C − 1) W and gearbox-shaft friction T_c,l1 |Δq| on the other."""
    t = energy_terms(problem, design, trajectory, n_samples, corrected)
    m = so.evaluate(design, trajectory, problem=problem, n_samples=n_samples).metrics
    work = reversal_work(problem, design, trajectory, n_samples)
    c_s = design.model_values()["c_s"]
    moves = c_s * problem.T_c_l2_Nm * np.abs(np.sign(np.roll(trajectory_speed(trajectory, n_samples), -1))
                                           - np.sign(trajectory_speed(trajectory, n_samples)))
    dissipations = (t["copper"] + t["motor_viscous"] + t["shaft_friction"] + t["link_friction"] + t["gearbox"]
                    + t["inductance"] + np.sum((gearbox_factor(problem, work) - 1) * work)
                    + problem.T_c_l1_Nm * np.sum(moves))
    return t["elec"] + m.get("energy_reversal_J", 0.0), dissipations, m, work


def trajectory_speed(trajectory, n_samples):
    return sample_numeric(trajectory, n_samples)[1]


@pytest.mark.parametrize("n_samples", [64, 256])
@reversal_params
def test_reversal_term_written_out(problem, design, trajectory, n_samples):
    """The model's reversal energy is Σ C W over the reversals of the numpy version, and it is the
    whole difference between the two readings of the net electrical energy."""
    _, _, m, work = reversal_balance(problem, design, trajectory, n_samples)
    paper = so.evaluate(design, trajectory, problem=problem.replace(sea_reversal="paper"), n_samples=n_samples).metrics
    assert np.count_nonzero(work) == 2  # one rise and one fall per period
    assert m["energy_reversal_J"] == pytest.approx(np.sum(gearbox_factor(problem, work) * work), rel=1e-12)
    assert m["energy_elec_J"] - paper["energy_elec_J"] == pytest.approx(m["energy_reversal_J"], rel=1e-12)
    positive = np.maximum(gearbox_factor(problem, work) * work, 0).sum()
    assert m["energy_elec_noregen_J"] - paper["energy_elec_noregen_J"] == pytest.approx(positive, rel=1e-12)
    assert m["energy_mech_J"] - paper["energy_mech_J"] == pytest.approx(np.maximum(work, 0).sum(), rel=1e-12)
    for peak in ("peak_mech_power_W", "current_peak_A", "voltage_peak_V", "current_rms_A"):
        # the move has no duration: peaks and RMS unchanged, to round-off (the two readings are two
        # Functions, and either may run compiled or interpreted once a background compile lands)
        assert m[peak] == pytest.approx(paper[peak], rel=1e-13)


@pytest.mark.parametrize("n_samples", [64, 256])
@reversal_params
def test_energy_balance_closes_with_the_reversal_term(problem, design, trajectory, n_samples):
    """Net energy = Σ dissipations: the spring's work at the reversals is minus the model's
    c_s T_c,l2 ∫ sign(θ̇) d(load)/dt. On a sinusoid the reversals sit on cell boundaries of the midpoint
    grid and the running sum of d(load)/dt is the rectangle rule's own, so the identity is discrete:
    measured ≤ 3e-16 relative."""
    net, dissipations, _, _ = reversal_balance(problem, design, trajectory, n_samples)
    assert abs(net - dissipations) <= 1e-12 * net


def test_energy_balance_with_the_reversal_term_on_two_harmonics(problem):
    """Off the cell boundaries the reversal's load is moved to the zero of θ̇ as the exact integrator
    moves the jumps, so the balance is taken with that integrator (the model's own, whose net is
    ``energy_elec_J``). It also corrects the smooth c_s T_c,l2 sign(θ̇) d(load)/dt where q̇ crosses zero,
    which the reversals do not see: the balance closes to that second-order term, not to round-off."""
    residuals = []
    for n_samples in (256, 1024):
        for design in (sea(4.0), spea(3.0, 5.0, 20.0)):
            net, dissipations, m, _ = reversal_balance(problem, design, two_harmonics(), n_samples, True)
            assert net == pytest.approx(m["energy_elec_J"], rel=1e-12)  # the model's integrator, written out
            residuals.append(abs(net - dissipations) / net)
    residuals = np.array(residuals).reshape(2, 2)
    # measured 7.8e-5 (SEA) and 5.5e-6 (SPEA) of the net at N = 256, 2.4e-6 and 2.3e-7 at 1024
    assert np.all(residuals[0] < 2e-4), residuals
    assert np.all(residuals[1] < residuals[0] / 8), residuals  # second order: ÷16 expected per ×4 in N


@pytest.mark.parametrize("k_s", [0.3, 1.0, 3.0, 10.0, 30.0, 300.0])
@pytest.mark.parametrize("offset_deg, freq", [(0, 7), (30, 6), (50, 3), (10, 12)])
def test_net_energy_never_below_the_losses(problem, k_s, offset_deg, freq):
    """quasi_static: net − Σ dissipations ≥ −1e-12 J everywhere (here it is round-off)."""
    net, dissipations, _, _ = reversal_balance(problem, sea(k_s), task(offset_deg, freq), 256)
    assert net - dissipations >= -1e-12


def test_paper_reading_falls_below_its_losses(problem):
    """The defect the reversal term mends: without it (``paper``), the SEA at its antiresonance
    (k_s = 4, 0°, 7 rad/s) draws 0.115 J less than it dissipates (docs/model.md)."""
    design, trajectory = CASES["sea-antires-0deg-7"]
    t = energy_terms(problem, design, trajectory, 256)
    losses = t["copper"] + t["motor_viscous"] + t["shaft_friction"] + t["link_friction"] + t["gearbox"]
    assert t["elec"] - losses - t["inductance"] == pytest.approx(-0.1147, abs=5e-4)  # the 4 digits quoted


@pytest.mark.parametrize("offset_deg, freq, k_s", [(0, 7, 4.0), (30, 6, 2.04), (50, 6, 3.18), (20, 2, 1.0)])
def test_reversal_closed_form_on_a_sinusoid(problem, offset_deg, freq, k_s):
    """θ = θ_o + θ_a sin ωt reverses at θ_o ± θ_a (θ̈ = ∓θ_a ω²):
    W_top + W_bot = −2 c_s T_c,l2 (load(top) − load(bottom)) + 4 T_c,l1 T_c,l2 c_s, and the energy is
    C(W_top) W_top + C(W_bot) W_bot. With η = 1 the model's reversal energy is the sum itself."""
    trajectory = task(offset_deg, freq)
    a, o, w, c_s = trajectory.amplitude_rad, trajectory.offset_rad, freq, 1 / k_s
    p = problem

    def load(theta, theta_dd):
        return p.J_l2_kg_m2 * theta_dd + p.Mgl_Nm * math.sin(theta)

    w_top = -2 * c_s * p.T_c_l2_Nm * load(o + a, -a * w**2) + 2 * c_s * p.T_c_l1_Nm * p.T_c_l2_Nm
    w_bot = 2 * c_s * p.T_c_l2_Nm * load(o - a, a * w**2) + 2 * c_s * p.T_c_l1_Nm * p.T_c_l2_Nm
    assert w_top + w_bot == pytest.approx(
        -2 * c_s * p.T_c_l2_Nm * (load(o + a, -a * w**2) - load(o - a, a * w**2))
        + 4 * p.T_c_l1_Nm * p.T_c_l2_Nm * c_s, rel=1e-14)
    ideal = so.evaluate(sea(k_s), trajectory, problem=p.replace(eta_tr=1.0)).metrics["energy_reversal_J"]
    real = so.evaluate(sea(k_s), trajectory, problem=p).metrics["energy_reversal_J"]
    expected = float(np.sum(gearbox_factor(p, np.array([w_top, w_bot])) * np.array([w_top, w_bot])))
    # The model's load at the reversal is the running rectangle sum of d(load)/dt, second order in
    # 1/N: measured ≤ 4e-5 relative at N = 256 against the closed form.
    assert ideal == pytest.approx(w_top + w_bot, rel=1e-4)
    assert real == pytest.approx(expected, rel=1e-4)


#: Values of the current code before the reversal term (main 7e0bfdb), pinned at full precision: the
#: ``paper`` reading must keep them (energy_elec, energy_elec_noregen, energy_mech, current_rms). They
#: were computed with the motor's no-load values estimated (I_nl 0.070 A, 6690 rpm), which the test
#: sets again: the default problem has the catalogue's since 2026-12 (issue 23).
ESTIMATED_NO_LOAD = {"I_nl_A": 0.070, "omega_nl_rpm": 6690.0}
PAPER_PINNED = {
    "sea-ks4-0deg-7": (sea(4.0), task(0, 7.0),
                       (0.1980267448654667, 0.20762524918472414, 0.11621647245133734, 0.15000636179728855)),
    "sea-ks2-30deg-6": (sea(2.0), task(30, 6.0),
                        (0.45092156822223084, 0.5467932132404344, 0.26475499125007107, 0.33402731575805783)),
    "spea-40deg-5": (spea(3.0, 5.0, 20.0), task(40, 5.0),
                     (7.224957222119012, 10.390781512285718, 6.5793051691131526, 0.7107945258341393)),
    "sea-two-harmonics": (sea(6.0), two_harmonics(),
                          (1.204304387111156, 1.3440329676424503, 0.9140904386334651, 0.15510445975585666)),
}


@pytest.mark.parametrize("design, trajectory, values", list(PAPER_PINNED.values()), ids=list(PAPER_PINNED))
def test_paper_reading_keeps_the_values_before_the_reversal_term(problem, design, trajectory, values):
    m = so.evaluate(design, trajectory, problem=problem.replace(sea_reversal="paper", **ESTIMATED_NO_LOAD)).metrics
    names = ("energy_elec_J", "energy_elec_noregen_J", "energy_mech_J", "current_rms_A")
    assert [m[n] for n in names] == pytest.approx(values, rel=1e-12)  # the same arithmetic: round-off
    assert m["energy_reversal_J"] == 0.0


def test_reversal_term_absent_without_a_series_spring_or_link_coulomb(problem):
    trajectory = task(30, 6)
    for design in (pea(6.0, 17.3), rigid()):
        assert "energy_reversal_J" not in so.evaluate(design, trajectory, problem=problem).metrics
    no_coulomb = problem.replace(T_c_l2_Nm=0.0)
    assert so.evaluate(sea(4.0), trajectory, problem=no_coulomb).metrics["energy_reversal_J"] == 0.0


# --- smooth model -> exact model ---------------------------------------------------------------------

SMOOTH_SAMPLES = 256
WIDTHS = [1e-1, 1e-2, 1e-3, 1e-4]


def rectangle_metrics(rows: dict, period_s: float) -> np.ndarray:
    """The integral metrics of the exact rows by the plain rectangle rule (the smooth model's rule)."""
    dt = period_s / rows["elec_power_W"].size
    return np.array([
        rows["elec_power_W"].sum() * dt,
        np.maximum(rows["elec_power_W"], 0).sum() * dt,
        np.maximum(rows["mech_power_W"], 0).sum() * dt,
        math.sqrt(np.mean(rows["current_A"] ** 2)),
    ])


def reversal_terms(problem, design, trajectory, n_samples):
    """What the reversal term adds to each exact metric: the default reading less the paper's (the rows
    have no reversal term, so the rectangle rule of the rows does not see it)."""
    metrics_fn, _ = period_functions(problem, trajectory.harmonics, n_samples, False)
    paper_fn, _ = period_functions(problem.replace(sea_reversal="paper"), trajectory.harmonics, n_samples, False)
    args = (trajectory.parameters(), design.model_variables())
    return np.asarray(metrics_fn(*args)).ravel() - np.asarray(paper_fn(*args)).ravel()


@case_params
def test_smooth_converges_to_exact_as_width_shrinks(problem, design, trajectory):
    metrics_fn, series_fn = period_functions(problem, trajectory.harmonics, SMOOTH_SAMPLES, True)
    params, variables = trajectory.parameters(), design.model_variables()
    exact = rectangle_metrics(so.time_series(design, trajectory, problem=problem, n_samples=SMOOTH_SAMPLES), trajectory.period_s)
    names = ("energy_elec_J", "energy_elec_noregen_J", "energy_mech_J", "current_rms_A")
    index = [so.model.metrics.METRIC_NAMES.index(name) for name in names]
    exact += reversal_terms(problem, design, trajectory, SMOOTH_SAMPLES)[index]
    errors = []
    for width in WIDTHS:
        smooth = np.asarray(metrics_fn(params, variables, [width, width])).ravel()[index]
        errors.append(np.abs(smooth - exact) / np.abs(exact))
    errors = np.array(errors)
    # Non-increasing as the width shrinks from 1e-2 on (1e-15: equal at round-off once tanh has
    # saturated); from 1e-1 to 1e-2 the smoothing errors of opposite sign can cancel (stiff SEA) ...
    assert np.all(errors[2:] <= errors[1:-1] + 1e-15), errors
    # ... from 2e-4..2e-1 at width 0.1 down to ≤ 1.3e-6 measured at 1e-4 (the sample nearest a zero of
    # q̇ sits ~1e-4 rad/s from it in the SEA cases, so tanh has not quite saturated there).
    assert np.all(errors[-1] < 1e-5), errors[-1]
    assert np.all(errors[0] > 100 * errors[-1]), errors
    # The sampled rows themselves: equal to round-off once the widths are far below every sample.
    rows_smooth = np.asarray(series_fn(params, variables, [1e-8, 1e-8]))
    rows_exact = np.vstack([so.time_series(design, trajectory, problem=problem, n_samples=SMOOTH_SAMPLES)[name]
                            for name in SERIES_NAMES])
    scale = np.maximum(np.abs(rows_exact).max(axis=1, keepdims=True), 1e-300)
    assert np.all(np.abs(rows_smooth - rows_exact) <= 1e-12 * scale)  # tanh(x) = ±1 in double for |x| > 19


# --- convergence with the number of samples ----------------------------------------------------------

REFERENCE_SAMPLES = 16384
SAMPLE_COUNTS = [64, 128, 256, 512, 1024, 2048, 4096]
CONVERGENCE_CASES = ["pea-tuned-10deg-7", "sea-antires-0deg-7", "sea-30deg-5"]
# Relative error bound of energy_elec_J at the default N = 256 (model.DEFAULT_SAMPLES): measured 1.4e-5
# (PEA) and 8.5e-5, 8.0e-5 (SEA) against N = 16384; the bounds leave a factor ~2.5-3.5 for other tasks.
BOUND_AT_256 = {"pea-tuned-10deg-7": 5e-5, "sea-antires-0deg-7": 2e-4, "sea-30deg-5": 2e-4}


@pytest.fixture(scope="module")
def convergence(problem):
    """Relative errors of energy_elec_J against N = 16384, per case and N."""
    out = {}
    for name in CONVERGENCE_CASES:
        design, trajectory = CASES[name]
        reference = so.evaluate(design, trajectory, problem=problem, n_samples=REFERENCE_SAMPLES).metrics["energy_elec_J"]
        values = [so.evaluate(design, trajectory, problem=problem, n_samples=n).metrics["energy_elec_J"] for n in SAMPLE_COUNTS]
        out[name] = np.abs(np.array(values) / reference - 1)
    return out


def observed_order(errors) -> float:
    """Least-squares slope of −log(error) against log(N)."""
    return -np.polyfit(np.log(SAMPLE_COUNTS), np.log(errors), 1)[0]


@pytest.mark.parametrize("name", CONVERGENCE_CASES)
def test_metrics_converge_with_samples(convergence, name):
    model = convergence[name]
    # Second order: kinks (max(), the gearbox switch at T_g = 0) and the jump-corrected quadrature of
    # Exact.integrator; measured 1.98 (PEA), 1.99 and 2.28 (SEA). 1.5 leaves room for the scatter that
    # the position of the jumps relative to the grid causes.
    assert observed_order(model) > 1.5, model
    assert model[SAMPLE_COUNTS.index(256)] < BOUND_AT_256[name], model


# --- evaluate_many: M designs in one mapped call ------------------------------------------------------

MANY_DESIGNS = (so.Design("sea", k_s=2.0), pea(3.0, 57.0), spea(3.0, 1.0, 17.0), rigid())
GAIT = so.Trajectory(5.0, 0.1, (0.2, 0.05, 0.01), (0.3, -0.02, 0.01))


def _model_variables(designs) -> np.ndarray:
    return np.column_stack([d.model_variables() for d in designs])


@pytest.mark.parametrize("trajectory", [task(30, 6), GAIT], ids=["sinusoid", "three-harmonic"])
def test_evaluate_many_is_the_mapped_metrics_function(problem, trajectory):
    """The code it replaced (plots, sensitivity, paper.grid, selection, bruteforce mapped the Function
    themselves): the same Function on the same inputs, so equal bit for bit; and evaluate()'s values."""
    variables = _model_variables(MANY_DESIGNS)
    fn, _ = period_functions(problem, trajectory.harmonics, exact_samples(trajectory.harmonics), False)
    m = variables.shape[1]
    old = np.asarray(fn.map(m)(np.tile(trajectory.parameters()[:, None], (1, m)), variables))
    many = evaluate_many(variables, trajectory, problem=problem)
    assert list(many) == list(METRIC_NAMES)
    np.testing.assert_array_equal(np.array([many[name] for name in METRIC_NAMES]), old)  # 0: same computation
    for k, design in enumerate(MANY_DESIGNS):
        one = so.evaluate(design, trajectory, problem=problem).metrics
        # 0: evaluate calls the same Function unmapped; measured equal bit for bit
        assert {name: many[name][k] for name in one if name in many} == {name: one[name] for name in one if name in many}


def test_evaluate_many_takes_a_task_per_design(problem):
    """Trajectory-parameter columns: column k is the design k on task k, as evaluated alone."""
    tasks = [task(o, f) for o, f in ((5, 4.0), (30, 6.0), (-15, 9.0), (0, 2.0))]
    variables = _model_variables(MANY_DESIGNS)
    columns = evaluate_many(variables, np.column_stack([t.parameters() for t in tasks]), problem=problem)
    for k, trajectory in enumerate(tasks):
        alone = evaluate_many(variables[:, k:k + 1], trajectory, problem=problem)
        assert {n: columns[n][k] for n in METRIC_NAMES} == {n: alone[n][0] for n in METRIC_NAMES}  # 0: same Function


def test_evaluate_many_with_the_problems_own_drive_is_without_drive(problem):
    """``drive`` columns equal to the problem's own motor and gearbox: the values of the problem's build
    (another build of the same expressions: to 1e-13, as test_selection's check of the drive inputs)."""
    variables = _model_variables(MANY_DESIGNS)
    own = np.array([getattr(problem, name) for name in DRIVE_FIELDS], float)
    with_drive = evaluate_many(variables, task(30, 6), problem=problem, drive=np.tile(own[:, None], (1, variables.shape[1])))
    without = evaluate_many(variables, task(30, 6), problem=problem)
    for name in METRIC_NAMES:
        assert with_drive[name] == pytest.approx(without[name], rel=1e-13, abs=1e-15), name


@pytest.mark.parametrize("n_samples", [256, 1024])
def test_numeric_samples_are_the_symbolic_ones(n_samples):
    """sample_numeric (NumPy) gives what trajectory.sample (the CasADi rows the models are built on)
    gives on a 7-harmonic trajectory, every derivative: the same sums in the same order, so to
    round-off (1e-13 of each row's peak; measured 0.0)."""
    import casadi as ca

    from spring_opt.model.trajectory import Trajectory, sample

    task = Trajectory(5.3, 0.4, (0.1, -0.05, 0.02, 0.01, 0.003, -0.002, 0.001),
                      (0.2, 0.03, -0.01, 0.004, 0.002, 0.001, -0.0005))
    reference = np.vstack([np.asarray(ca.DM(row)).reshape(1, n_samples)
                           for row in sample(ca.DM(task.parameters()), task.harmonics, n_samples)])
    ours = sample_numeric(task, n_samples)
    assert ours.shape == reference.shape
    assert np.all(np.abs(ours - reference) <= 1e-13 * np.abs(reference).max(axis=1, keepdims=True))
