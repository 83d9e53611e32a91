"""The numerical method behind trajectory_fit.fit_trajectory: a truncated Fourier series fitted by
least squares, θ(t) = c_0 + Σ_h [a_h cos(hωt) + b_h sin(hωt)], h = 1..K, with the fundamental ω
detected and the number of harmonics K chosen when they are not given (docs/trajectories.md).

Pure numerics on samples (time [s] from the first sample, angle [rad]): nothing here refuses data or
reads files; trajectory_fit.py decides what is accepted and says why not.
"""

from __future__ import annotations

import math

import numpy as np

from ..model.trajectory import MAX_HARMONICS  # most harmonics a fit uses (automatic or given)

#: Fewest samples accepted, and fewest samples per period (a period shorter than this is not detected).
MIN_SAMPLES = 8
#: Harmonic selection: a residual below this fraction of the range is good enough (noise-free data).
HARMONIC_TOL_REL = 1e-3
#: ... or the harmonics above K lower the residual standard error by less than this factor ...
NOISE_FLOOR_FACTOR = 1.05
#: ... or, together, are not significant at this level (F-test against the largest K).
HARMONIC_SIGNIFICANCE = 1e-3
#: Period detection: the shortest candidate period whose residual standard error is within this
#: fraction of the range of the best candidate's is taken (a multiple of the period fits as well).
PERIOD_PREFERENCE = 0.01
#: An autocorrelation peak this high means the data repeat at that lag; at most MAX_CANDIDATES peaks
#: (the shortest) are refined.
CONVINCING_CORRELATION = 0.8
MAX_CANDIDATES = 3
#: The wrap of a record shorter than two periods is compared by quadratics over this fraction of a
#: period on each side.
WRAP_WINDOW = 1 / 16


# --- least squares at a fixed fundamental ------------------------------------------------------------

def _basis(t: np.ndarray, omega: float, harmonics: int) -> np.ndarray:
    """Columns [1, cos(hωt)..., sin(hωt)...], h = 1..K (t from the first sample) [N × (2K+1)]."""
    phase = omega * t[:, None] * np.arange(1, harmonics + 1)
    return np.hstack([np.ones((t.size, 1)), np.cos(phase), np.sin(phase)])


def _solve(matrix, y, exact=False):
    """Least-squares solution of matrix · x ≈ y. The scans use the normal equations (Cholesky, several
    times faster than an SVD on small problems; the sampling limits keep the Fourier basis well
    conditioned); the final coefficients, and any ill-conditioned case, use the SVD."""
    if not exact:
        gram = np.einsum("ij,ik->jk", matrix, matrix)       # einsum: no threaded BLAS for small sizes
        try:
            lower = np.linalg.cholesky(gram)
        except np.linalg.LinAlgError:
            pass
        else:
            diag = np.diag(lower)
            if diag.min() > 1e-6 * diag.max():
                return np.linalg.solve(lower.T, np.linalg.solve(lower, np.einsum("ij,i->j", matrix, y)))
    return np.linalg.lstsq(matrix, y, rcond=None)[0]


def least_squares(t, y, omega, harmonics, exact=False):
    """(coefficients [c_0, a_1..a_K, b_1..b_K], residual y − fit) at fixed ω."""
    basis = _basis(t, omega, harmonics)
    coef = _solve(basis, y, exact)
    return coef, y - basis @ coef


def _ssr(t, y, omega, harmonics) -> float:
    """Sum of squared residuals of the fit at fixed ω, from the normal equations assembled in
    O(N·K): the Gram matrix of the Fourier basis needs only Σ cos(mωt), Σ sin(mωt), m = 0..2K
    (product formulas), computed as powers of exp(iωt); no N × (2K+1) matrix products, which
    are slow on a shared machine. SSR = yᵀy − bᵀc, accurate to ~1e-14 yᵀy (enough to locate
    minima; the final fit solves the full system)."""
    k = harmonics
    z = np.exp(1j * omega * t)
    powers = np.empty((2 * k + 1, t.size), dtype=complex)
    powers[0] = 1.0
    for m in range(1, 2 * k + 1):
        powers[m] = powers[m - 1] * z
    sums = powers.sum(axis=1)
    c, s = sums.real, sums.imag
    h = np.arange(1, k + 1)
    diff, total = np.abs(h[:, None] - h[None, :]), h[:, None] + h[None, :]
    sign = np.sign(h[None, :] - h[:, None])
    gram = np.empty((2 * k + 1, 2 * k + 1))
    gram[0, 0] = t.size
    gram[0, 1:k + 1] = gram[1:k + 1, 0] = c[h]
    gram[0, k + 1:] = gram[k + 1:, 0] = s[h]
    gram[1:k + 1, 1:k + 1] = 0.5 * (c[diff] + c[total])                 # cos h · cos j
    gram[k + 1:, k + 1:] = 0.5 * (c[diff] - c[total])                   # sin h · sin j
    gram[1:k + 1, k + 1:] = 0.5 * (s[total] + sign * s[diff])           # cos h · sin j
    gram[k + 1:, 1:k + 1] = gram[1:k + 1, k + 1:].T
    projections = powers[1:k + 1] @ y
    rhs = np.concatenate([[y.sum()], projections.real, projections.imag])
    try:
        lower = np.linalg.cholesky(gram)
    except np.linalg.LinAlgError:
        lower = None
    if lower is None or np.diag(lower).min() <= 1e-6 * np.diag(lower).max():
        return float(np.sum(least_squares(t, y, omega, harmonics, exact=True)[1] ** 2))
    coef = np.linalg.solve(lower.T, np.linalg.solve(lower, rhs))
    return max(float(y @ y - rhs @ coef), 0.0)


def _polish(t, y, omega, harmonics, lo, hi, ssr):
    """Gauss-Newton steps in ω on the variable-projection residual (coefficients re-solved each step),
    kept within [lo, hi] [rad/s] and only while the residual falls: brings Brent's answer to round-off."""
    scale = np.arange(1, harmonics + 1)
    for _ in range(8):
        coef, resid = least_squares(t, y, omega, harmonics)
        a, b = coef[1:1 + harmonics], coef[1 + harmonics:]
        phase = omega * t[:, None] * scale
        d_omega = (t[:, None] * scale * (-np.sin(phase) * a + np.cos(phase) * b)).sum(axis=1)
        norm = float(np.linalg.norm(d_omega)) / math.sqrt(t.size) or 1.0
        jac = np.hstack([d_omega[:, None] / norm, _basis(t, omega, harmonics)])
        step = _solve(jac, resid)[0] / norm
        trial = min(max(omega + step, lo), hi)
        trial_ssr = float(np.sum(least_squares(t, y, trial, harmonics)[1] ** 2))
        if not trial_ssr < ssr:
            break
        converged = abs(trial - omega) <= 1e-14 * omega
        omega, ssr = trial, trial_ssr
        if converged:
            break
    return omega, ssr


def _refine(t, y, harmonics, lo, hi, span):
    """Best ω in [lo, hi] [rad/s] by least squares: a scan fine enough to land in the basin of the
    minimum (the K-th harmonic's phase drifts by π/2 over the span per step), then a golden-section
    search between the best point's neighbours (``golden_minimum``). Returns (ω, ssr)."""
    step = math.pi / (2.0 * harmonics * span)
    grid = np.linspace(lo, hi, max(5, math.ceil((hi - lo) / step) + 1))
    values = np.array([_ssr(t, y, w, harmonics) for w in grid])
    i = int(np.argmin(values))
    a, b = grid[max(i - 1, 0)], grid[min(i + 1, grid.size - 1)]
    x, fun = golden_minimum(lambda w: _ssr(t, y, w, harmonics), a, b, 1e-12 * b)
    return (x, fun) if fun < values[i] else (float(grid[i]), float(values[i]))


def golden_minimum(f, a: float, b: float, xatol: float) -> tuple[float, float]:
    """(x, f(x)) at the minimum of a unimodal ``f`` on [a, b], by golden-section search down to a
    bracket of ``xatol``. Own code rather than scipy.optimize.minimize_scalar: importing scipy.optimize
    was 0.3 s of a cold ``spring-opt design --trajectory`` (2026-12-15), a tenth of it; its
    50-odd evaluations here cost milliseconds."""
    ratio = (math.sqrt(5.0) - 1.0) / 2.0
    c, d = b - ratio * (b - a), a + ratio * (b - a)
    fc, fd = f(c), f(d)
    while b - a > xatol:
        if fc <= fd:  # the minimum is in [a, d]
            b, d, fd = d, c, fc
            c = b - ratio * (b - a)
            fc = f(c)
        else:  # in [c, b]
            a, c, fc = c, d, fd
            d = a + ratio * (b - a)
            fd = f(d)
    return (float(c), float(fc)) if fc <= fd else (float(d), float(fd))


# --- sampling, period detection and harmonics ---------------------------------------------------------

def nyquist_harmonics(samples_per_period: float) -> int:
    """Largest K with 2K + 1 ≤ half the samples per period (well below the Nyquist limit), capped."""
    return max(0, min(MAX_HARMONICS, int((samples_per_period / 2.0 - 1.0) // 2)))


def phase_gap(t, period) -> float:
    """Largest gap [s] between the sample times folded into one period (cyclically)."""
    folded = np.sort(np.mod(t, period))
    return float(max(np.max(np.diff(folded), initial=0.0), folded[0] + period - folded[-1]))


def coverage_harmonics(t, period) -> int:
    """Largest K the folded samples determine: a phase gap δ < T/(2K) (Gröchenig's bound for
    trigonometric polynomials of degree K)."""
    gap = phase_gap(t, period)
    return MAX_HARMONICS if gap <= 0 else int(math.ceil(period / (2.0 * gap)) - 1)


def _autocorrelation_peaks(y_uniform: np.ndarray) -> list[tuple[float, float]]:
    """Candidate period lags [grid steps, interpolated] of uniformly resampled data, with their
    correlation: local maxima of the Pearson correlation between the data and their copy shifted by the
    lag, of at least 0.5, at lags of at least MIN_SAMPLES and at most half the record (so that at least
    one whole lag overlaps: shorter overlaps correlate by chance)."""
    m = y_uniform.size
    max_lag = (m - 1) // 2
    if max_lag < MIN_SAMPLES + 1:
        return []
    x = y_uniform - y_uniform.mean()
    size = 1 << math.ceil(math.log2(2 * m))
    spectrum = np.fft.rfft(x, size)
    cross = np.fft.irfft(spectrum * np.conj(spectrum), size)[:max_lag + 2]      # Σ x_i x_{i+L}
    lags = np.arange(max_lag + 2)
    n = m - lags
    c1, c2 = np.concatenate([[0.0], np.cumsum(x)]), np.concatenate([[0.0], np.cumsum(x * x)])
    sum_a, sum_b = c1[m - lags], c1[m] - c1[lags]                               # x[:m-L], x[L:]
    sq_a, sq_b = c2[m - lags], c2[m] - c2[lags]
    var_a, var_b = sq_a - sum_a**2 / n, sq_b - sum_b**2 / n
    with np.errstate(invalid="ignore", divide="ignore"):
        r = (cross - sum_a * sum_b / n) / np.sqrt(var_a * var_b)
    r = np.nan_to_num(r, nan=-1.0)
    peaks = []
    for lag in range(MIN_SAMPLES, max_lag + 1):
        if r[lag] > r[lag - 1] and r[lag] >= r[lag + 1] and r[lag] >= 0.5:
            curvature = r[lag - 1] - 2 * r[lag] + r[lag + 1]                     # parabola through 3 lags
            offset = 0.5 * (r[lag - 1] - r[lag + 1]) / curvature if curvature < 0 else 0.0
            peaks.append((lag + offset, float(r[lag])))
    return peaks


def _standard_error(ssr, samples, harmonics) -> float:
    """Residual standard error sqrt(SSR / (N − 2K − 1)) [rad]: a noise estimate that does not fall
    just because parameters are added."""
    return math.sqrt(ssr / max(samples - 2 * harmonics - 1, 1))


def detect_period(t, y, step, harmonics, ptp):
    """Fundamental ω [rad/s] of the samples (t from 0).

    Candidates: the peaks of the autocorrelation of the data resampled on the median step. If one
    correlates by at least CONVINCING_CORRELATION the data repeat, and only such peaks are candidates
    (a drift or a step then fails the periodicity checks instead of passing as one long period);
    otherwise the weaker peaks and the range of periods from half the span to the span plus one step
    (data of one to two periods, where the autocorrelation has too little overlap). Each candidate is
    refined by least squares; the shortest whose residual standard error is within PERIOD_PREFERENCE
    of the range of the best one's is taken (a multiple of the period fits as well).
    """
    span = float(t[-1])
    longest = span + step
    grid = np.arange(math.floor(span / step + 1e-9) + 1) * step
    peaks = _autocorrelation_peaks(np.interp(grid, t, y))
    convincing = [lag for lag, r in peaks if r >= CONVINCING_CORRELATION][:MAX_CANDIDATES]
    regions = [((lag - 1) * step, (lag + 1) * step) for lag in convincing]
    if not regions:
        weak = sorted(peaks, key=lambda p: -p[1])[:MAX_CANDIDATES]
        regions = [((lag - 1) * step, (lag + 1) * step) for lag, _ in weak]
        regions.append((span / 2.0, longest))
    found = []
    for short, long in regions:
        short, long = max(short, MIN_SAMPLES * step), min(long, longest)
        if short > long * (1 + 1e-9):
            continue
        k = max(1, min(harmonics or MAX_HARMONICS, nyquist_harmonics(short / step)))
        if short >= long:                       # a single period: MIN_SAMPLES samples of one period
            omega = 2 * math.pi / long
            ssr = _ssr(t, y, omega, k)
        else:
            omega, ssr = _refine(t, y, k, 2 * math.pi / long, 2 * math.pi / short, span)
        found.append((2 * math.pi / omega, _standard_error(ssr, t.size, k), omega, k, short, long))
    if not found:
        return None
    best = min(f[1] for f in found)
    _, _, omega, k, short, long = min((f for f in found if f[1] <= best + PERIOD_PREFERENCE * ptp),
                                      key=lambda f: f[0])
    lo, hi = 2 * math.pi / long, 2 * math.pi / short
    omega = _polish(t, y, omega, k, lo, hi, float(np.sum(least_squares(t, y, omega, k)[1] ** 2)))[0]
    return _fundamental(t, y, omega, k, ptp)


def _fundamental(t, y, omega, harmonics, ptp) -> float:
    """The fundamental behind a fitted ω: a period found as a whole multiple m of the true one (e.g. a
    record of exactly two periods, whose lag of one period lies just beyond the autocorrelation's
    reach) fits with only every m-th harmonic. The largest m ≤ ``harmonics`` whose fit at m ω, with
    harmonics // m harmonics, is as good (residual standard error within PERIOD_PREFERENCE of the
    range) gives the fundamental m ω."""
    base = _standard_error(_ssr(t, y, omega, harmonics), t.size, harmonics)
    for m in range(harmonics, 1, -1):
        k = harmonics // m
        if _standard_error(_ssr(t, y, m * omega, k), t.size, k) <= base + PERIOD_PREFERENCE * ptp:
            return m * omega
    return omega


def choose_harmonics(t, y, omega, limit, ptp) -> int:
    """Smallest K (1..limit) that leaves only noise: its RMS residual is below HARMONIC_TOL_REL of the
    range, or the harmonics K+1..limit lower the residual standard error by less than 5 %, or an F-test
    finds them, together, not significant at the 0.1 % level."""
    n = t.size
    ssr = [_ssr(t, y, omega, k) for k in range(1, limit + 1)]
    ssr_max, dof_max = ssr[-1], n - 2 * limit - 1
    floor = _standard_error(ssr_max, n, limit)
    f_bound = f_quantile_bound(dof_max, HARMONIC_SIGNIFICANCE)  # the same for every K
    for k in range(1, limit):
        value = ssr[k - 1]
        if math.sqrt(value / n) <= HARMONIC_TOL_REL * ptp:
            return k
        if _standard_error(value, n, k) <= NOISE_FLOOR_FACTOR * floor:
            return k
        dof_extra = 2 * (limit - k)
        if ssr_max > 0 and dof_max > 0:
            f_value = ((value - ssr_max) / dof_extra) / (ssr_max / dof_max)
            if f_value <= f_bound and f_value <= _f_quantile(dof_extra, dof_max, 1.0 - HARMONIC_SIGNIFICANCE):
                return k
    return limit


def f_quantile_bound(dof_denominator: int, alpha: float) -> float:
    """An upper bound of the F distribution's (1 − α) quantile for every even numerator degree of
    freedom ≥ 2 (the F-test's, 2 (limit − K)): with 3 or more denominator degrees of freedom, the
    quantile at 2, in closed form, as there the upper quantile falls as the numerator's degrees of
    freedom grow (tests/test_trajectory_fit.py checks it against scipy on a grid; at 1 or 2 it does
    not, and the bound is +inf). An F value above it is significant without the exact quantile, whose
    scipy.special import was 0.26 s of a cold trajectory design."""
    d2 = dof_denominator
    return d2 / 2.0 * (alpha ** (-2.0 / d2) - 1.0) if d2 >= 3 else math.inf


def _f_quantile(dof_numerator: int, dof_denominator: int, p: float) -> float:
    from scipy import special  # only where the bound cannot decide

    return float(special.fdtri(dof_numerator, dof_denominator, p))


# --- the wrap of a record shorter than two periods -----------------------------------------------------

def peak_speed(coef, omega, harmonics) -> float:
    """max |θ̇| [rad/s] of a fitted series, on 512 phases of its period."""
    h = np.arange(1, harmonics + 1)
    phase = 2 * np.pi * np.arange(512)[:, None] / 512 * h
    a, b = coef[1:1 + harmonics], coef[1 + harmonics:]
    speed = (h * omega * (np.cos(phase) * b - np.sin(phase) * a)).sum(axis=1)
    return float(np.max(np.abs(speed)))


def wrap_jump(t, y, period, step):
    """(angle [rad], speed [rad/s]) of the data at the start (t = 0) minus those a period later, each
    from a quadratic through the WRAP_WINDOW-th of a period (at least 4 samples) next to that point,
    inside the record: zero, to noise and curvature, for a whole period."""
    m = max(4, round(WRAP_WINDOW * period / step))
    before = t < period * (1 - 1e-9)
    end = np.polyfit(t[before][-m:] - period, y[before][-m:], 2)
    start = np.polyfit(t[:m], y[:m], 2)
    return float(start[2] - end[2]), float(start[1] - end[1])
