"""Natural dynamics: eqs. (5), (6), (7), (11), (12) against the linearised CasADi model, the paper's
printed values, and the inverse tuning rules."""

import math

import casadi as ca
import numpy as np
import pytest

import spring_opt as so
from spring_opt.model import natural
from spring_opt.model.metrics import SERIES_NAMES, named_rows
from spring_opt.model.nonsmooth import EXACT
from spring_opt.model.period import FULL_LAYOUT, instant_quantities
from spring_opt.model.trajectory import N_DERIVATIVES

deg = math.radians


def linear_coefficients(problem, row: str, variables, offset_rad: float) -> np.ndarray:
    """∂(row)/∂θ⁽ᵏ⁾, k = 0..5, of the instantaneous model at the static point θ = θ_o, θ⁽ᵏ⁾ = 0 (k ≥ 1).

    The row is then, to first order, Σ_k c_k Δθ⁽ᵏ⁾; with Δθ = e^{st} it is e^{st} Σ_k c_k s^k.
    """
    derivatives = ca.SX.sym("theta_derivatives", N_DERIVATIVES)
    expr = named_rows(instant_quantities(problem, derivatives, FULL_LAYOUT.values(variables), EXACT), SERIES_NAMES)[row]
    jacobian = ca.Function("jacobian", [derivatives], [ca.jacobian(expr, derivatives)])
    point = np.zeros(N_DERIVATIVES)
    point[0] = offset_rad
    return np.asarray(jacobian(point)).ravel()


def oscillation_frequencies(coefficients: np.ndarray) -> list[float]:
    """The ω > 0 of the purely imaginary roots s = ±iω of Σ c_k s^k (companion-matrix eigenvalues)."""
    roots = np.roots(coefficients[::-1])  # np.roots wants the highest power first, drops leading zeros
    scale = max(1.0, float(np.max(np.abs(roots))))
    assert np.all(np.abs(roots.real) < 1e-9 * scale), roots  # loss-free: no damping, roots on the axis
    return sorted(float(r.imag) for r in roots if r.imag > 1e-9 * scale)


def variables(k_p=0.0, k_s=math.inf):
    """(k_p, m_p, c_s); m_p does not enter the linearisation (it only shifts the static torque)."""
    return [k_p, 0.3 * k_p, 1.0 / k_s]


# --- the formulas against the eigenvalues of the linearised model ------------------------------------

OFFSETS = [0.0, 10.0, 30.0, 60.0]


@pytest.mark.parametrize("offset_deg", OFFSETS)
@pytest.mark.parametrize("k_p", [0.0, 1.5, 6.0, 20.0])
def test_pea_system_resonance_eq5(lossless, k_p, offset_deg):
    """Zero motor current (torque) with the link moving: the motor-plus-link resonance, eq. (5)."""
    c = linear_coefficients(lossless, "current_A", variables(k_p), deg(offset_deg))
    expected = natural.pea_system_resonance(lossless, k_p, deg(offset_deg))
    assert oscillation_frequencies(c) == pytest.approx([expected], rel=1e-9)  # algebra, round-off only


@pytest.mark.parametrize("offset_deg", OFFSETS)
@pytest.mark.parametrize("k_p", [0.0, 1.5, 6.0, 20.0])
def test_pea_link_resonance_eq6(lossless, k_p, offset_deg):
    """Zero gearbox output torque with the link moving: the link resonance, eq. (6)."""
    c = linear_coefficients(lossless, "gearbox_torque_Nm", variables(k_p), deg(offset_deg))
    expected = natural.pea_link_resonance(lossless, k_p, deg(offset_deg))
    assert oscillation_frequencies(c) == pytest.approx([expected], rel=1e-9)  # algebra, round-off only


def test_pea_beyond_balance_has_no_resonance(lossless):
    """k_p + Mgl cos θ_o < 0 (pendulum above the horizontal, no spring): real roots, and None."""
    c = linear_coefficients(lossless, "current_A", variables(0.0), deg(120))
    assert np.all(np.abs(np.roots(c[::-1]).imag) == 0)
    assert natural.pea_system_resonance(lossless, 0.0, deg(120)) is None
    assert natural.pea_link_resonance(lossless, 0.0, deg(120)) is None


SERIES_CASES = [(k_s, k_p) for k_s in (1.0, 4.0, 10.0, 50.0) for k_p in (0.0, 3.0)]


@pytest.mark.parametrize("offset_deg", OFFSETS)
@pytest.mark.parametrize(("k_s", "k_p"), SERIES_CASES)
def test_sea_resonances_two_inertia(lossless, k_s, k_p, offset_deg):
    """Zero motor current with the link moving: the two poles of eq. (11), from the two-inertia model
    (k_p > 0: the SPEA, parallel spring in the link's stiffness)."""
    c = linear_coefficients(lossless, "current_A", variables(k_p, k_s), deg(offset_deg))
    expected = natural.sea_resonances(lossless, k_s, deg(offset_deg), k_p=k_p)
    assert oscillation_frequencies(c) == pytest.approx(list(expected), rel=1e-9)  # algebra, round-off


@pytest.mark.parametrize("offset_deg", OFFSETS)
@pytest.mark.parametrize(("k_s", "k_p"), SERIES_CASES)
def test_sea_antiresonance_eq12(lossless, k_s, k_p, offset_deg):
    """Gearbox output standing still (q = θ + T_s/k_s constant) with the link moving: eq. (12)."""
    c = linear_coefficients(lossless, "motor_speed_rad_s", variables(k_p, k_s), deg(offset_deg))
    expected = natural.sea_antiresonance(lossless, k_s, deg(offset_deg), k_p=k_p)
    assert oscillation_frequencies(c) == pytest.approx([expected], rel=1e-9)  # algebra, round-off only


def test_printed_eq11_coefficients_transcribed(problem):
    """sea_resonances_printed is eq. (11) exactly as printed (c_d4, c_d2, c_d0 under the equation)."""
    n, j_mt, j_l1, j_l2 = problem.gear_ratio, problem.J_mt_kg_m2, problem.J_l1_kg_m2, problem.J_l2_kg_m2
    k_s, k_g = 4.0, problem.Mgl_Nm  # offset 0: Mgl cos θ_o = Mgl
    c_d4 = (n * j_mt + j_l1) * j_l2
    c_d2 = -(n * j_mt + j_l1) * (k_g + k_s) - k_s / n * j_l2
    c_d0 = k_s / n * k_g
    omega_squared = sorted(np.roots([c_d4, c_d2, c_d0]).real)
    expected = np.sqrt(omega_squared)
    assert natural.sea_resonances_printed(problem, k_s, 0.0) == pytest.approx(expected, rel=1e-12)  # round-off


def test_printed_eq11_differs_from_two_inertia(problem):
    """For the paper's k_s = 4 N·m/rad at 0°: two-inertia 3.42 / 8.47 rad/s, as printed 3.30 / 8.34."""
    two_inertia = natural.sea_resonances(problem, 4.0, 0.0)
    printed = natural.sea_resonances_printed(problem, 4.0, 0.0)
    assert two_inertia == pytest.approx((3.42, 8.47), abs=0.005)  # pinned to 2 decimals
    assert printed == pytest.approx((3.30, 8.34), abs=0.005)  # pinned to 2 decimals
    for a, b in zip(two_inertia, printed, strict=True):
        assert abs(a - b) / a > 0.01  # a 1.5-3.6 % difference, far beyond round-off


# --- values printed in the paper ---------------------------------------------------------------------

# The paper prints one decimal: a value that rounds to the printed one lies within half a unit of the
# last digit, 0.05 (plus 1e-9 so that an exact half does not fail on round-off).
PAPER_ROUNDING = 0.05 + 1e-9


def test_paper_pea_values_for_kp_6_at_10_deg(problem):
    """Fig. 2 and section III-A: θ_nl = 17.3°, ω_rs,PEA = 6.0 rad/s, ω_rl,PEA = 8.1 rad/s (k_p = 6)."""
    offset = deg(10)
    assert math.degrees(natural.no_load_angle(problem, 6.0, offset)) == pytest.approx(17.3, abs=PAPER_ROUNDING)
    assert natural.pea_system_resonance(problem, 6.0, offset) == pytest.approx(6.0, abs=PAPER_ROUNDING)
    assert natural.pea_link_resonance(problem, 6.0, offset) == pytest.approx(8.1, abs=PAPER_ROUNDING)


def test_fig2_caption_kp_4_5_does_not_give_the_printed_values(problem):
    """docs/model.md (departure 3): with the caption's k_p = 4.5 the values would be 19.7°, 5.5 and 7.5 rad/s."""
    offset = deg(10)
    assert math.degrees(natural.no_load_angle(problem, 4.5, offset)) == pytest.approx(19.7, abs=PAPER_ROUNDING)
    assert natural.pea_system_resonance(problem, 4.5, offset) == pytest.approx(5.5, abs=PAPER_ROUNDING)
    assert natural.pea_link_resonance(problem, 4.5, offset) == pytest.approx(7.5, abs=PAPER_ROUNDING)


def test_paper_sea_antiresonance_for_ks_4(problem):
    """Fig. 3, section III-B: ω_a,SEA = 7.3 rad/s for k_s = 4 N·m/rad at θ_o = 0."""
    assert natural.sea_antiresonance(problem, 4.0, 0.0) == pytest.approx(7.3, abs=PAPER_ROUNDING)


def test_eq7_angle_holds_the_offset_statically(problem):
    """Eq. (7) solves k_p (θ_o − θ_nl) + Mgl sin θ_o = 0 (checked by substitution)."""
    for k_p, offset in ((6.0, deg(10)), (2.0, deg(45)), (30.0, deg(-20))):
        theta_nl = natural.no_load_angle(problem, k_p, offset)
        residual = k_p * (offset - theta_nl) + problem.Mgl_Nm * math.sin(offset)
        assert abs(residual) < 1e-14  # N·m; terms of order 1 N·m, so round-off only


def test_eq7_needs_a_spring(problem):
    with pytest.raises(so.SpringOptError):
        natural.no_load_angle(problem, 0.0, deg(10))


# --- inverse tuning rules ----------------------------------------------------------------------------

ROUND_TRIP_TOL = 1e-12  # closed-form inversions: round-off only


@pytest.mark.parametrize("offset_deg", [0.0, 15.0, 30.0, 45.0])
@pytest.mark.parametrize("freq", [5.0, 7.0, 12.0])
def test_k_p_for_system_resonance_round_trip(problem, freq, offset_deg):
    k_p = natural.k_p_for_system_resonance(problem, freq, deg(offset_deg))
    assert k_p > 0
    assert natural.pea_system_resonance(problem, k_p, deg(offset_deg)) == pytest.approx(freq, rel=ROUND_TRIP_TOL)


@pytest.mark.parametrize("offset_deg", [0.0, 15.0, 30.0, 45.0])
@pytest.mark.parametrize("freq", [6.0, 8.1, 12.0])
def test_k_p_for_link_resonance_round_trip(problem, freq, offset_deg):
    k_p = natural.k_p_for_link_resonance(problem, freq, deg(offset_deg))
    assert k_p > 0
    assert natural.pea_link_resonance(problem, k_p, deg(offset_deg)) == pytest.approx(freq, rel=ROUND_TRIP_TOL)


@pytest.mark.parametrize("offset_deg", [0.0, 15.0, 30.0, 45.0])
@pytest.mark.parametrize("freq", [6.5, 7.3, 12.0])
@pytest.mark.parametrize("k_p", [0.0, 2.0])
def test_k_s_for_antiresonance_round_trip(problem, freq, offset_deg, k_p):
    k_s = natural.k_s_for_antiresonance(problem, freq, deg(offset_deg), k_p=k_p)
    assert k_s > 0
    assert natural.sea_antiresonance(problem, k_s, deg(offset_deg), k_p=k_p) == pytest.approx(
        freq, rel=ROUND_TRIP_TOL)


@pytest.mark.parametrize("offset_deg", [0.0, 30.0])
@pytest.mark.parametrize(("freq", "which"), [(2.0, 0), (3.5, 0), (6.0, 1), (10.0, 1)])
def test_k_s_for_resonance_round_trip(problem, freq, which, offset_deg):
    """Below the rigid system resonance it is the first resonance, above ω_a(k_s → 0) the second."""
    k_s = natural.k_s_for_resonance(problem, freq, deg(offset_deg))
    assert k_s > 0
    resonances = natural.sea_resonances(problem, k_s, deg(offset_deg))
    assert resonances[which] == pytest.approx(freq, rel=1e-10)  # through a quadratic's root: round-off


def test_k_s_for_resonance_gap(problem):
    """Between √(K/(J_q + J_l2)) and √(K/J_l2) no series stiffness has a resonance (None): the first
    resonance rises to the former as k_s → ∞, the second falls to the latter as k_s → 0."""
    assert natural.k_s_for_resonance(problem, 4.5, 0.0) is None
    for k_s in np.logspace(-3, 4, 50):
        low, high = natural.sea_resonances(problem, k_s, 0.0)
        assert low < 4.5 < high


@pytest.mark.parametrize(("rule", "freq"), [
    (natural.k_p_for_system_resonance, 1.0),
    (natural.k_p_for_link_resonance, 1.0),
    (natural.k_s_for_antiresonance, 1.0),
])
def test_unreachable_frequency_gives_none(problem, rule, freq):
    """Below √(Mgl/J): gravity alone is already stiffer than the frequency asks."""
    assert rule(problem, freq, 0.0) is None


# --- the assembled table -----------------------------------------------------------------------------

def test_natural_frequencies_per_topology(problem):
    pea = so.natural_frequencies(deg(10), problem=problem, k_p=6.0)
    assert pea.pea_system_resonance_rad_s == natural.pea_system_resonance(problem, 6.0, deg(10))
    assert pea.pea_link_resonance_rad_s == natural.pea_link_resonance(problem, 6.0, deg(10))
    assert pea.theta_nl_eq7_rad == natural.no_load_angle(problem, 6.0, deg(10))
    assert pea.sea_antiresonance_rad_s is None and pea.sea_resonance_1_rad_s is None

    sea = so.natural_frequencies(0.0, problem=problem, k_s=4.0)
    assert sea.pea_system_resonance_rad_s is None and sea.theta_nl_eq7_rad is None
    assert (sea.sea_resonance_1_rad_s, sea.sea_resonance_2_rad_s) == natural.sea_resonances(problem, 4.0, 0.0)
    assert (sea.sea_resonance_1_printed_rad_s, sea.sea_resonance_2_printed_rad_s) == \
        natural.sea_resonances_printed(problem, 4.0, 0.0)

    spea = so.natural_frequencies(deg(20), problem=problem, k_p=3.0, k_s=4.0)
    assert spea.sea_antiresonance_rad_s == natural.sea_antiresonance(problem, 4.0, deg(20), k_p=3.0)
    assert spea.sea_resonance_1_printed_rad_s is None  # the printed eq. (11) has no parallel spring

    table = sea.to_dict()
    assert table["offset_deg"] == 0.0 and "offset_rad" not in table


@pytest.mark.parametrize("kwargs", [{"k_s": 0.0}, {"k_s": -1.0}, {"k_p": -1.0}, {"k_p": math.nan},
                                    {"k_s": math.inf}])
def test_natural_frequencies_rejects_bad_stiffness(problem, kwargs):
    with pytest.raises(so.SpringOptError):
        so.natural_frequencies(0.0, problem=problem, **kwargs)
