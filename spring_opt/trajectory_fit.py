"""Periodic trajectories from data: a truncated Fourier least-squares fit, and the task files.

``fit_trajectory`` fits θ(t) = c_0 + Σ_h [a_h cos(hωt) + b_h sin(hωt)], h = 1..K, to samples
(time [s], angle [rad]); it detects the period and chooses K when they are not given, and refuses,
in one line, data it cannot turn into a periodic trajectory. ``load_trajectory_csv`` reads
``time_s,angle_deg`` files, ``load_trajectory_file`` those and TOML task files (a sinusoid, Fourier
coefficients, or a CSV file), or a built-in task by name (``"gait_knee"``). SI inside, degrees only in
files and in ``FittedTrajectory.to_dict``. docs/trajectories.md gives the rules and their reasons.

Time origin: the fitted trajectory's t = 0 is the first sample, so its phase is that of the data.
"""

from __future__ import annotations

import csv
import math
import tomllib
from dataclasses import dataclass
from pathlib import Path

import numpy as np
from scipy import optimize, stats

from .errors import SpringOptError
from .problem import shipped_file
from .trajectory import Trajectory

#: Fewest samples accepted, and fewest samples per period (a period shorter than this is not detected).
MIN_SAMPLES = 8
#: Most harmonics a fit uses (automatic or given): the model samples derivatives up to θ⁽⁵⁾, which
#: weigh harmonic h by h⁵, and builds one model function per K.
MAX_HARMONICS = 20
#: Data are refused as not periodic when the RMS residual, or the spread of the residual's mean between
#: whole periods, exceeds this fraction of the peak-to-peak range, or the peak residual PEAK_LIMIT.
PERIODIC_LIMIT = 0.05
PEAK_LIMIT = 0.25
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
#: Records of fewer than two periods must continue from the end of the first period into their start:
#: angle within PERIODIC_LIMIT of the range and speed within WRAP_SLOPE_LIMIT of the peak speed, from
#: quadratics over WRAP_WINDOW of a period on each side; checked from WRAP_MIN_SAMPLES per period.
WRAP_SLOPE_LIMIT = 0.5
WRAP_WINDOW = 1 / 16
WRAP_MIN_SAMPLES = 32
#: A step between samples longer than this many median steps is a gap that is refused.
MAX_GAP_STEPS = 10.0
#: Steps that differ from the median step by more than this fraction mark the sampling as uneven.
UNEVEN_TOL = 0.01
#: Task files shipped with the package (problems/NAME.toml).
BUILTIN_TRAJECTORIES = ("gait_knee", "two_harmonics")
#: Top-level keys a task file may have.
TASK_KEYS = ("name", "description", "trajectory")
CSV_COLUMNS = ("time_s", "angle_deg")


@dataclass(frozen=True)
class FittedTrajectory:
    """A trajectory and how it was obtained.

    ``form`` is "data" (fitted to samples), "sinusoid" or "coefficients" (given in a task file; then
    the residuals are 0, ``samples`` 0 and ``periods_covered`` None). ``periods_covered`` is
    (span + one median step) / period: N uniform samples of one period without its end point cover 1.
    Angles in rad, times in s.
    """

    trajectory: Trajectory
    period_s: float
    harmonics: int
    residual_rms_rad: float
    residual_peak_rad: float
    periods_covered: float | None
    samples: int
    period_detected: bool
    uneven: bool
    source: str
    form: str = "data"

    def to_dict(self) -> dict:
        """JSON form, degrees at the edge."""
        return {"source": self.source, "form": self.form, "period_s": self.period_s,
                "freq_rad_s": self.trajectory.freq_rad_s, "harmonics": self.harmonics,
                "residual_rms_deg": math.degrees(self.residual_rms_rad),
                "residual_peak_deg": math.degrees(self.residual_peak_rad),
                "periods_covered": self.periods_covered, "samples": self.samples,
                "period_detected": self.period_detected, "uneven": self.uneven,
                "trajectory": self.trajectory.to_dict()}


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


def _lstsq(t, y, omega, harmonics, exact=False):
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
        return float(np.sum(_lstsq(t, y, omega, harmonics, exact=True)[1] ** 2))
    coef = np.linalg.solve(lower.T, np.linalg.solve(lower, rhs))
    return max(float(y @ y - rhs @ coef), 0.0)


def _polish(t, y, omega, harmonics, lo, hi, ssr):
    """Gauss-Newton steps in ω on the variable-projection residual (coefficients re-solved each step),
    kept within [lo, hi] [rad/s] and only while the residual falls: brings Brent's answer to round-off."""
    scale = np.arange(1, harmonics + 1)
    for _ in range(8):
        coef, resid = _lstsq(t, y, omega, harmonics)
        a, b = coef[1:1 + harmonics], coef[1 + harmonics:]
        phase = omega * t[:, None] * scale
        d_omega = (t[:, None] * scale * (-np.sin(phase) * a + np.cos(phase) * b)).sum(axis=1)
        norm = float(np.linalg.norm(d_omega)) / math.sqrt(t.size) or 1.0
        jac = np.hstack([d_omega[:, None] / norm, _basis(t, omega, harmonics)])
        step = _solve(jac, resid)[0] / norm
        trial = min(max(omega + step, lo), hi)
        trial_ssr = float(np.sum(_lstsq(t, y, trial, harmonics)[1] ** 2))
        if not trial_ssr < ssr:
            break
        converged = abs(trial - omega) <= 1e-14 * omega
        omega, ssr = trial, trial_ssr
        if converged:
            break
    return omega, ssr


def _refine(t, y, harmonics, lo, hi, span):
    """Best ω in [lo, hi] [rad/s] by least squares: a scan fine enough to land in the basin of the
    minimum (the K-th harmonic's phase drifts by π/2 over the span per step), then bounded Brent
    (scipy.optimize.minimize_scalar) between the best point's neighbours. Returns (ω, ssr)."""
    step = math.pi / (2.0 * harmonics * span)
    grid = np.linspace(lo, hi, max(5, math.ceil((hi - lo) / step) + 1))
    values = np.array([_ssr(t, y, w, harmonics) for w in grid])
    i = int(np.argmin(values))
    a, b = grid[max(i - 1, 0)], grid[min(i + 1, grid.size - 1)]
    res = optimize.minimize_scalar(lambda w: _ssr(t, y, w, harmonics), bounds=(a, b), method="bounded",
                                   options={"xatol": 1e-12 * b})
    return (float(res.x), float(res.fun)) if res.fun < values[i] else (float(grid[i]), float(values[i]))


# --- sampling, period detection and harmonics ---------------------------------------------------------

def _nyquist_harmonics(samples_per_period: float) -> int:
    """Largest K with 2K + 1 ≤ half the samples per period (well below the Nyquist limit), capped."""
    return max(0, min(MAX_HARMONICS, int((samples_per_period / 2.0 - 1.0) // 2)))


def _phase_gap(t, period) -> float:
    """Largest gap [s] between the sample times folded into one period (cyclically)."""
    folded = np.sort(np.mod(t, period))
    return float(max(np.max(np.diff(folded), initial=0.0), folded[0] + period - folded[-1]))


def _coverage_harmonics(t, period) -> int:
    """Largest K the folded samples determine: a phase gap δ < T/(2K) (Gröchenig's bound for
    trigonometric polynomials of degree K)."""
    gap = _phase_gap(t, period)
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


def _detect_period(t, y, step, harmonics, ptp):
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
        k = max(1, min(harmonics or MAX_HARMONICS, _nyquist_harmonics(short / step)))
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
    omega = _polish(t, y, omega, k, lo, hi, float(np.sum(_lstsq(t, y, omega, k)[1] ** 2)))[0]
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


def _choose_harmonics(t, y, omega, limit, ptp) -> int:
    """Smallest K (1..limit) that leaves only noise: its RMS residual is below HARMONIC_TOL_REL of the
    range, or the harmonics K+1..limit lower the residual standard error by less than 5 %, or an F-test
    finds them, together, not significant at the 0.1 % level."""
    n = t.size
    ssr = [_ssr(t, y, omega, k) for k in range(1, limit + 1)]
    ssr_max, dof_max = ssr[-1], n - 2 * limit - 1
    floor = _standard_error(ssr_max, n, limit)
    for k in range(1, limit):
        value = ssr[k - 1]
        if math.sqrt(value / n) <= HARMONIC_TOL_REL * ptp:
            return k
        if _standard_error(value, n, k) <= NOISE_FLOOR_FACTOR * floor:
            return k
        dof_extra = 2 * (limit - k)
        if ssr_max > 0 and dof_max > 0:
            f_value = ((value - ssr_max) / dof_extra) / (ssr_max / dof_max)
            if f_value <= stats.f.ppf(1.0 - HARMONIC_SIGNIFICANCE, dof_extra, dof_max):
                return k
    return limit


def _peak_speed(coef, omega, harmonics) -> float:
    """max |θ̇| [rad/s] of a fitted series, on 512 phases of its period."""
    h = np.arange(1, harmonics + 1)
    phase = 2 * np.pi * np.arange(512)[:, None] / 512 * h
    a, b = coef[1:1 + harmonics], coef[1 + harmonics:]
    speed = (h * omega * (np.cos(phase) * b - np.sin(phase) * a)).sum(axis=1)
    return float(np.max(np.abs(speed)))


def _wrap_jump(t, y, period, step):
    """(angle [rad], speed [rad/s]) of the data at the start (t = 0) minus those a period later, each
    from a quadratic through the WRAP_WINDOW-th of a period (at least 4 samples) next to that point,
    inside the record: zero, to noise and curvature, for a whole period."""
    m = max(4, round(WRAP_WINDOW * period / step))
    before = t < period * (1 - 1e-9)
    end = np.polyfit(t[before][-m:] - period, y[before][-m:], 2)
    start = np.polyfit(t[:m], y[:m], 2)
    return float(start[2] - end[2]), float(start[1] - end[1])


# --- the fit ----------------------------------------------------------------------------------------

def _number(value, name: str) -> float | None:
    if value is None:
        return None
    if isinstance(value, bool) or not isinstance(value, (int, float, np.integer, np.floating)):
        raise SpringOptError(f"{name} must be a number, got {value!r}")
    return float(value)


def fit_trajectory(time_s, angle_rad, period_s: float | None = None, harmonics: int | None = None, *,
                   source: str | None = None, rows=None) -> FittedTrajectory:
    """Fit a truncated Fourier series to samples of a periodic motion.

    ``time_s`` [s] strictly increasing, ``angle_rad`` [rad], same length, at least MIN_SAMPLES.
    ``period_s`` [s]: given (positive, at most the span plus one median step) or detected.
    ``harmonics``: given (1..MAX_HARMONICS, and at most what the sampling determines) or chosen by the
    residual rule (docs/trajectories.md). ``source`` prefixes error messages (a file name); ``rows``
    names the samples in messages (CSV line numbers) instead of array indices.
    Raises SpringOptError (one line) for data that are not a periodic motion.
    """
    prefix = f"{source}: " if source else ""

    def fail(message):
        raise SpringOptError(prefix + message)

    def row(i: int, column: str = "time_s") -> str:
        return f"line {rows[i]}" if rows is not None else f"{column}[{i}]"

    try:
        t = np.asarray(time_s, dtype=float).ravel()
        y = np.asarray(angle_rad, dtype=float).ravel()
    except (TypeError, ValueError):
        fail("time and angle must be arrays of numbers")
    if t.size != y.size:
        fail(f"{t.size} times but {y.size} angles")
    for values, column in ((t, "time_s"), (y, "angle_rad")):
        bad = np.flatnonzero(~np.isfinite(values))
        if bad.size:
            fail(f"{row(int(bad[0]), column)}: {column.split('_')[0]} is not finite ({values[bad[0]]})")
    if t.size < MIN_SAMPLES:
        fail(f"too short: {t.size} samples, at least {MIN_SAMPLES} needed")
    steps = np.diff(t)
    bad = np.flatnonzero(steps <= 0)
    if bad.size:
        i = int(bad[0]) + 1
        fail(f"{row(i)}: time {t[i]:g} s is not after {t[i - 1]:g} s ({row(i - 1)}): "
             "time must increase strictly")
    ptp = float(np.ptp(y))
    if ptp <= 1e-9 * max(1.0, float(np.max(np.abs(y)))):
        fail("no motion: the angle is constant, nothing periodic to fit")
    step = float(np.median(steps))
    i = int(np.argmax(steps))
    if steps[i] > MAX_GAP_STEPS * step:
        fail(f"gap of {steps[i]:g} s ({steps[i] / step:.0f} median steps of {step:g} s) between "
             f"{row(i)} and {row(i + 1)}: more than {MAX_GAP_STEPS:g} steps missing; fill or resample it")
    uneven = bool(np.max(np.abs(steps - step)) > UNEVEN_TOL * step)
    t0, t = t[0], t - t[0]
    span = float(t[-1])

    period = _number(period_s, "period_s")
    if period is not None:
        if not math.isfinite(period) or period <= 0:
            fail(f"period_s must be positive and finite, got {period}")
        if period > (span + step) * (1 + 1e-9):
            fail(f"too short: the data cover {span + step:g} s (span plus one step), less than one "
                 f"period of {period:g} s")
        if period < MIN_SAMPLES * step:
            fail(f"period {period:g} s has only {period / step:.1f} samples, at least {MIN_SAMPLES} needed")
    if harmonics is not None:
        if isinstance(harmonics, bool) or not isinstance(harmonics, (int, np.integer)):
            fail(f"harmonics must be a whole number, got {harmonics!r}")
        if not 1 <= harmonics <= MAX_HARMONICS:
            fail(f"harmonics must lie in 1..{MAX_HARMONICS}, got {harmonics}")
        harmonics = int(harmonics)

    detected = period is None
    omega = _detect_period(t, y, step, harmonics, ptp) if detected else 2 * math.pi / period
    if omega is None:
        fail(f"cannot detect a period in {t.size} samples (at least {MIN_SAMPLES} per period); give period_s")
    period = 2 * math.pi / omega
    limit = min(_nyquist_harmonics(period / step), _coverage_harmonics(t, period))
    if harmonics is not None and harmonics > limit:
        fail(f"harmonics={harmonics} is more than the sampling determines at a period of {period:g} s "
             f"(at most {limit}: 4K + 2 samples per period and no phase gap beyond T/(2K))")
    if limit < 1:
        fail(f"the samples do not determine even one harmonic at a period of {period:g} s "
             f"({period / step:.1f} samples per period, largest phase gap {_phase_gap(t, period):g} s)")
    # The period stays the one found with all the harmonics the sampling allows: with fewer, content
    # left out could pull it (data of one period determine it only through the wrap).
    k = harmonics or _choose_harmonics(t, y, omega, limit, ptp)
    coef, resid = _lstsq(t, y, omega, k, exact=True)
    rms, peak = float(np.sqrt(np.mean(resid**2))), float(np.max(np.abs(resid)))
    covered = (span + step) / period

    hint = f" (detected period {period:g} s; give period_s if it is known)" if detected else ""
    if rms > PERIODIC_LIMIT * ptp:
        fail(f"not periodic: the RMS residual of the periodic fit is {math.degrees(rms):.3g} deg, "
             f"{100 * rms / ptp:.1f} % of the range (limit {100 * PERIODIC_LIMIT:g} %){hint}")
    whole = math.floor(covered + 0.05)         # periods in the record, the last one 95 % complete
    if whole >= 2:
        index = np.minimum((t / period).astype(int), whole)
        means = np.array([resid[index == j].mean() for j in range(whole)])
        j_hi, j_lo = int(np.argmax(means)), int(np.argmin(means))
        if means[j_hi] - means[j_lo] > PERIODIC_LIMIT * ptp:
            fail(f"not periodic: period {j_hi + 1} lies {math.degrees(means[j_hi] - means[j_lo]):.3g} deg "
                 f"above period {j_lo + 1} on average, {100 * (means[j_hi] - means[j_lo]) / ptp:.1f} % "
                 f"of the range (limit {100 * PERIODIC_LIMIT:g} %): a drift or a step{hint}")
    if peak > PEAK_LIMIT * ptp:
        i = int(np.argmax(np.abs(resid)))
        fail(f"not periodic: at t = {t[i] + t0:g} s ({row(i)}) the data depart {math.degrees(peak):.3g} deg "
             f"from the periodic fit, {100 * peak / ptp:.0f} % of the range (limit {100 * PEAK_LIMIT:g} %): "
             f"a jump or a step{hint}")

    trajectory = Trajectory(float(omega), float(coef[0]), tuple(float(c) for c in coef[1:1 + k]),
                            tuple(float(c) for c in coef[1 + k:]))
    if covered < 2 and period / step >= WRAP_MIN_SAMPLES:
        jump = _wrap_jump(t, y, period, step)
        speed = _peak_speed(coef, omega, k)
        if abs(jump[0]) > PERIODIC_LIMIT * ptp or abs(jump[1]) > WRAP_SLOPE_LIMIT * speed:
            fail(f"shorter than one period? the record does not close: at its start the angle differs by "
                 f"{math.degrees(jump[0]):+.3g} deg and the speed by {math.degrees(jump[1]):+.3g} deg/s from "
                 f"a period later, t = {t0 + period:g} s (limits {100 * PERIODIC_LIMIT:g} % of the range, "
                 f"{100 * WRAP_SLOPE_LIMIT:g} % of the peak speed {math.degrees(speed):.3g} deg/s){hint}")
    return FittedTrajectory(trajectory, float(period), k, rms, peak, float(covered), int(t.size), detected,
                            uneven, source or "data")


# --- files --------------------------------------------------------------------------------------------

def _read_text(resource, source: str, what: str) -> str:
    try:
        return resource.read_text(encoding="utf-8-sig")
    except OSError as exc:
        raise SpringOptError(f"{source}: cannot read {what} ({exc.strerror or exc})") from None
    except UnicodeDecodeError:
        raise SpringOptError(f"{source}: not a text file (UTF-8)") from None


def _parse_csv(text: str, source: str):
    """(time [s], angle [rad], line numbers) of a ``time_s,angle_deg`` CSV text."""
    lines = text.splitlines()
    while lines and not lines[-1].strip():
        lines.pop()
    if not lines:
        raise SpringOptError(f"{source}: empty file, expected the header line 'time_s,angle_deg'")
    header = [cell.strip() for cell in next(csv.reader([lines[0]]))]
    for column in CSV_COLUMNS:
        if column not in header:
            raise SpringOptError(f"{source}: line 1: missing column '{column}' (the header must be "
                                 f"'time_s,angle_deg', got '{lines[0].strip()}')")
    if tuple(header) != CSV_COLUMNS:
        extra = [c for c in header if c not in CSV_COLUMNS]
        what = f"unexpected column '{extra[0]}'" if extra else "columns out of order"
        raise SpringOptError(f"{source}: line 1: {what} (the header must be exactly 'time_s,angle_deg', "
                             f"got '{lines[0].strip()}')")
    times, angles, numbers = [], [], []
    for number, line in enumerate(lines[1:], start=2):
        if not line.strip():
            raise SpringOptError(f"{source}: line {number}: blank line inside the data")
        cells = [cell.strip() for cell in next(csv.reader([line]))]
        if len(cells) != 2:
            raise SpringOptError(f"{source}: line {number}: expected 2 values (time_s, angle_deg), "
                                 f"got {len(cells)}")
        values = []
        for column, cell in zip(CSV_COLUMNS, cells):
            try:
                values.append(float(cell))
            except ValueError:
                raise SpringOptError(f"{source}: line {number}: {column} '{cell}' is not a number") from None
        times.append(values[0])
        angles.append(math.radians(values[1]))
        numbers.append(number)
    return np.array(times), np.array(angles), numbers


def load_trajectory_csv(path, period_s: float | None = None,
                        harmonics: int | None = None) -> FittedTrajectory:
    """Fit a trajectory to a CSV file with the header ``time_s,angle_deg`` (exactly these two columns,
    in this order; other columns are an error) and one sample per line: time [s], link angle [deg].
    Whitespace around values and blank lines at the end are accepted. ``period_s``, ``harmonics``: as
    in ``fit_trajectory``. Errors name the file and the line."""
    return _load_csv(Path(path), str(path), period_s, harmonics)


def _load_csv(resource, source, period_s, harmonics) -> FittedTrajectory:
    times, angles, numbers = _parse_csv(_read_text(resource, source, "trajectory file"), source)
    if times.size == 0:
        raise SpringOptError(f"{source}: no data below the header")
    return fit_trajectory(times, angles, period_s, harmonics, source=source, rows=numbers)


def _builtin(name: str):
    shipped = shipped_file(f"{name}.toml")
    if name not in BUILTIN_TRAJECTORIES or not shipped.is_file():
        raise SpringOptError(f"no trajectory file or built-in trajectory named '{name}' "
                             f"(built-in: {', '.join(BUILTIN_TRAJECTORIES)})")
    return shipped


def builtin_trajectory_path(name: str):
    """The shipped task file of a built-in trajectory (``"gait_knee"``, ``"two_harmonics"``), as an
    importlib.resources Traversable (a Path when the package is installed as files)."""
    return _builtin(name)


def load_trajectory_file(path, period_s: float | None = None,
                         harmonics: int | None = None) -> FittedTrajectory:
    """A trajectory from a file: ``.csv`` (``load_trajectory_csv``), ``.toml`` (a task file with a
    ``[trajectory]`` table: a sinusoid, Fourier coefficients, or ``file = "data.csv"``), or the bare
    name of a built-in task (BUILTIN_TRAJECTORIES). ``period_s`` and ``harmonics`` apply to data and
    override the task file's values."""
    path = Path(path)
    builtin = path.suffix == "" and not path.exists()
    if builtin:
        resource, source = _builtin(str(path)), f"{path}.toml"
    elif path.suffix == ".csv":
        return load_trajectory_csv(path, period_s, harmonics)
    elif path.suffix == ".toml":
        resource, source = path, str(path)
    else:
        raise SpringOptError(f"{path}: unknown trajectory file type '{path.suffix}' "
                             "(expected .csv or .toml, or a built-in name)")
    try:
        data = tomllib.loads(_read_text(resource, source, "task file"))
    except tomllib.TOMLDecodeError as exc:
        raise SpringOptError(f"{source}: not valid TOML ({exc})") from None
    return _task_from_dict(data, source, None if builtin else path, period_s, harmonics)


def trajectory_from_table(table, source: str, path: Path | None) -> FittedTrajectory:
    """The trajectory of one ``[trajectory]``-like table (any of the task file's three forms), e.g. of a
    task set's entry; a data file is resolved against ``path`` (None: a shipped file)."""
    return _task_from_dict({"trajectory": table}, source, path, None, None)


_FORMS = {  # form -> (keys that mark it, required keys, optional keys)
    "sinusoid": ({"offset_deg", "amplitude_deg"}, {"offset_deg", "amplitude_deg"}, set()),
    "coefficients": ({"mean_deg", "cos_deg", "sin_deg"}, {"mean_deg", "cos_deg", "sin_deg"}, set()),
    "file": ({"file"}, {"file"}, {"period_s", "harmonics"}),
}
_TIMING = {"freq_rad_s", "period_s"}


def _task_from_dict(data: dict, source: str, path: Path | None, period_s, harmonics) -> FittedTrajectory:
    """The trajectory of a parsed task file; ``path`` is the file (None for a built-in task), against
    which a data file is resolved."""
    if "trajectory" not in data:
        raise SpringOptError(f"{source}: no [trajectory] table (not a task file?)")
    for key in data:
        if key not in TASK_KEYS:
            raise SpringOptError(f"{source}: unknown key '{key}' (a task file has {', '.join(TASK_KEYS)})")
    table = data["trajectory"]
    if not isinstance(table, dict):
        raise SpringOptError(f"{source}: 'trajectory' must be a table [trajectory]")
    forms = [form for form, (marks, _, _) in _FORMS.items() if marks & table.keys()]
    if len(forms) > 1:
        keys = [min(_FORMS[f][0] & table.keys()) for f in forms]
        raise SpringOptError(f"{source}: [trajectory] mixes forms: '{keys[0]}' ({forms[0]}) and "
                             f"'{keys[1]}' ({forms[1]}); give one")
    if not forms:
        unknown = sorted(table.keys() - _TIMING)
        found = f" (unknown key 'trajectory.{unknown[0]}')" if unknown else ""
        raise SpringOptError(f"{source}: [trajectory] needs offset_deg/amplitude_deg/freq_rad_s, "
                             f"or mean_deg/cos_deg/sin_deg/freq_rad_s, or file{found}")
    form = forms[0]
    _, required, optional = _FORMS[form]
    allowed = required | optional | (set() if form == "file" else _TIMING)
    for key in table:
        if key not in allowed:
            raise SpringOptError(f"{source}: unknown key 'trajectory.{key}' for the {form} form "
                                 f"(allowed: {', '.join(sorted(allowed))})")
    for key in sorted(required):
        if key not in table:
            raise SpringOptError(f"{source}: missing key 'trajectory.{key}'")

    def number(key):
        value = table[key]
        if isinstance(value, bool) or not isinstance(value, (int, float)) or not math.isfinite(value):
            raise SpringOptError(f"{source}: trajectory.{key} must be a finite number, got {value!r}")
        return float(value)

    if form == "file":
        name = table["file"]
        if not isinstance(name, str) or not name.endswith(".csv"):
            raise SpringOptError(f"{source}: trajectory.file must name a .csv file, got {name!r}")
        if period_s is None and "period_s" in table:
            period_s = number("period_s")
            if period_s <= 0:
                raise SpringOptError(f"{source}: trajectory.period_s must be positive, got {period_s}")
        if harmonics is None and "harmonics" in table:
            harmonics = table["harmonics"]
            if isinstance(harmonics, bool) or not isinstance(harmonics, int):
                raise SpringOptError(f"{source}: trajectory.harmonics must be a whole number, "
                                     f"got {harmonics!r}")
        if path is not None:                              # relative to the task file
            csv_resource = path.parent / name
            csv_source = str(csv_resource)
        else:                                             # a built-in task: a shipped file
            csv_resource, csv_source = shipped_file(name), name
        if not csv_resource.is_file():
            raise SpringOptError(f"{source}: trajectory.file: no file {csv_source}")
        return _load_csv(csv_resource, csv_source, period_s, harmonics)

    if period_s is not None or harmonics is not None:
        raise SpringOptError(f"{source}: period_s and harmonics apply to data files, not to the {form} form")
    timing = sorted(_TIMING & table.keys())
    if len(timing) != 1:
        raise SpringOptError(f"{source}: [trajectory] needs one of freq_rad_s or period_s"
                             + (", not both" if timing else ""))
    value = number(timing[0])
    if value <= 0:
        raise SpringOptError(f"{source}: trajectory.{timing[0]} must be positive, got {value}")
    freq = value if timing[0] == "freq_rad_s" else 2 * math.pi / value
    if form == "sinusoid":
        offset, amplitude = number("offset_deg"), number("amplitude_deg")
        if amplitude < 0:
            raise SpringOptError(f"{source}: trajectory.amplitude_deg must not be negative, "
                                 f"got {amplitude:g}")
        trajectory = Trajectory.sinusoid(math.radians(offset), math.radians(amplitude), freq)
    else:
        cos, sin = table["cos_deg"], table["sin_deg"]
        for key, values in (("cos_deg", cos), ("sin_deg", sin)):
            if not isinstance(values, list) or not values:
                raise SpringOptError(f"{source}: trajectory.{key} must be a non-empty list of numbers")
            for v in values:
                if isinstance(v, bool) or not isinstance(v, (int, float)) or not math.isfinite(v):
                    raise SpringOptError(f"{source}: trajectory.{key} must hold finite numbers, got {v!r}")
        if len(cos) != len(sin):
            raise SpringOptError(f"{source}: trajectory.cos_deg has {len(cos)} values but sin_deg "
                                 f"{len(sin)}: give as many, one per harmonic")
        trajectory = Trajectory(freq, math.radians(number("mean_deg")),
                                tuple(math.radians(c) for c in cos), tuple(math.radians(s) for s in sin))
    return FittedTrajectory(trajectory, trajectory.period_s, trajectory.harmonics, 0.0, 0.0, None, 0,
                            False, False, source, form)
