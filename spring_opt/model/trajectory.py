"""Periodic link trajectories as truncated Fourier series, and their samples over one period.

θ(t) = c_0 + Σ_h [a_h cos(h ω t) + b_h sin(h ω t)],  h = 1..K.

The paper's task, eq. (15), θ = θ_a sin(ωt) + θ_o, is the one-harmonic case (c_0 = θ_o, b_1 = θ_a).
Any periodic trajectory given by its Fourier coefficients fits the same representation, so one built
model function (per number of harmonics K) serves every task: the coefficients and ω are its inputs.
"""

from __future__ import annotations

import functools
import math
from dataclasses import dataclass

import casadi as ca
import numpy as np

from ..errors import SpringOptError, check_number

#: Time derivatives sampled per point: θ, θ̇, …, θ⁽⁵⁾. The SEA motor angle needs θ⁗ (eq. 8 differentiated
#: twice); the inductive voltage L·dI/dt needs one order more.
N_DERIVATIVES = 6
#: Most harmonics a trajectory has (fitted or given): the model samples derivatives up to θ⁽⁵⁾, which
#: weigh harmonic h by h⁵, builds one model function per K, and samples 128 points per harmonic (50
#: given harmonics took 30 s to design, 1000 over 200 s).
MAX_HARMONICS = 20


@dataclass(frozen=True)
class Trajectory:
    """A periodic link trajectory: fundamental ``freq_rad_s`` and Fourier coefficients in radians."""

    freq_rad_s: float
    mean_rad: float
    cos_rad: tuple[float, ...]
    sin_rad: tuple[float, ...]

    def __post_init__(self):
        freq = check_number(self.freq_rad_s, "frequency")
        if freq <= 0:
            raise SpringOptError(f"frequency must be positive, got {freq} rad/s")
        check_number(self.mean_rad, "mean angle")
        if len(self.cos_rad) != len(self.sin_rad) or not self.cos_rad:
            raise SpringOptError("a trajectory needs as many cosine as sine coefficients, at least one")
        if len(self.cos_rad) > MAX_HARMONICS:
            raise SpringOptError(f"a trajectory has at most {MAX_HARMONICS} harmonics, got {len(self.cos_rad)} "
                                 "(docs/inputs.md)")
        for c in (*self.cos_rad, *self.sin_rad):
            check_number(c, "Fourier coefficient")

    @classmethod
    def sinusoid(cls, offset_rad: float, amplitude_rad: float, freq_rad_s: float) -> Trajectory:
        """The paper's task, eq. (15): θ = θ_a sin(ωt) + θ_o (angles in rad, ω in rad/s)."""
        amplitude = check_number(amplitude_rad, "amplitude")
        if amplitude < 0:
            raise SpringOptError(f"amplitude must not be negative, got {math.degrees(amplitude):g} deg")
        return cls(freq_rad_s, offset_rad, (0.0,), (amplitude,))

    @property
    def harmonics(self) -> int:
        return len(self.cos_rad)

    @property
    def period_s(self) -> float:
        return 2.0 * math.pi / self.freq_rad_s

    @property
    def is_sinusoid(self) -> bool:
        return self.harmonics == 1 and self.cos_rad[0] == 0.0

    @property
    def offset_rad(self) -> float:
        """Mean angle θ_o of the trajectory [rad]."""
        return self.mean_rad

    @property
    def amplitude_rad(self) -> float:
        """θ_a of a sinusoid; for a general trajectory half its peak-to-peak range [rad]."""
        if self.is_sinusoid:
            return self.sin_rad[0]
        theta = sample_numeric(self, 512)[0]
        return 0.5 * float(theta.max() - theta.min())

    def reshaped(self, offset_rad: float | None = None, amplitude_rad: float | None = None,
                 freq_rad_s: float | None = None) -> Trajectory:
        """The same shape moved to another mean angle [rad], scaled to another half peak-to-peak range
        [rad] and played at another fundamental frequency [rad/s] (None keeps each as it is)."""
        scale = 1.0
        if amplitude_rad is not None:
            own = self.amplitude_rad
            if own <= 0:
                raise SpringOptError("a trajectory without motion cannot be scaled to an amplitude")
            scale = check_number(amplitude_rad, "amplitude") / own
            if scale < 0:
                raise SpringOptError(f"amplitude must not be negative, got {math.degrees(amplitude_rad):g} deg")
        return Trajectory(self.freq_rad_s if freq_rad_s is None else freq_rad_s,
                          self.mean_rad if offset_rad is None else offset_rad,
                          tuple(scale * c for c in self.cos_rad), tuple(scale * s for s in self.sin_rad))

    def parameters(self) -> np.ndarray:
        """The model's trajectory input: [ω, c_0, a_1..a_K, b_1..b_K]."""
        return np.array([self.freq_rad_s, self.mean_rad, *self.cos_rad, *self.sin_rad])

    def to_dict(self) -> dict:
        """JSON form, degrees at the edge."""
        if self.is_sinusoid:
            return {"offset_deg": _deg(self.mean_rad), "amplitude_deg": _deg(self.sin_rad[0]),
                    "freq_rad_s": self.freq_rad_s}
        return {"freq_rad_s": self.freq_rad_s, "mean_deg": _deg(self.mean_rad),
                "cos_deg": [_deg(c) for c in self.cos_rad], "sin_deg": [_deg(s) for s in self.sin_rad]}


def _deg(angle_rad: float) -> float:
    """Degrees for output, rounded to 12 digits so that 15 deg in is 15 deg out."""
    return round(math.degrees(angle_rad), 12)


def phases(n_samples: int) -> np.ndarray:
    """Sample phases ω t_i = 2π (i + ½) / N over one period (midpoints: no sample sits on θ̇ = 0 of a sinusoid)."""
    return 2.0 * np.pi * (np.arange(n_samples) + 0.5) / n_samples


def sample(params, harmonics: int, n_samples: int) -> list:
    """Derivatives θ⁽ᵏ⁾(t_i), k = 0..5, at the N sample points, as 1×N CasADi rows (SX or DM).

    ``params`` is the trajectory input [ω, c_0, a_1..a_K, b_1..b_K] (symbolic or numeric).
    d/dt of cos(hωt + φ) is hω cos(hωt + φ + π/2), so each order is a quarter-turn phase shift.
    """
    omega, mean = params[0], params[1]
    a = params[2:2 + harmonics]
    b = params[2 + harmonics:2 + 2 * harmonics]
    phi = phases(n_samples)
    derivatives = []
    for k in range(N_DERIVATIVES):
        total = mean * ca.DM.ones(1, n_samples) if k == 0 else 0
        for h in range(1, harmonics + 1):
            shift = h * phi + k * np.pi / 2
            gain = (h * omega) ** k
            cos_row, sin_row = ca.DM(np.cos(shift)).T, ca.DM(np.sin(shift)).T
            total = total + gain * (a[h - 1] * cos_row + b[h - 1] * sin_row)
        derivatives.append(total)
    return derivatives


def derivatives_at(params, harmonics: int, cos_phase, sin_phase) -> ca.SX:
    """θ⁽ᵏ⁾, k = 0..5, at one phase ω t given by its cosine and sine (symbols), as a 6-vector: ``sample``
    at a single point, for the per-sample kernel of model/period.py. The higher harmonics' cos hωt and
    sin hωt by the angle-addition formulas, and each quarter-turn shift by the identity
    cos(x + kπ/2) = cos x, −sin x, −cos x, sin x (k mod 4): no trigonometric call at all."""
    omega, mean = params[0], params[1]
    turns = [(cos_phase, sin_phase)]
    for _ in range(harmonics - 1):
        c, s = turns[-1]
        turns.append((c * cos_phase - s * sin_phase, s * cos_phase + c * sin_phase))
    derivatives = []
    for k in range(N_DERIVATIVES):
        total = mean if k == 0 else 0
        for h, (c, s) in enumerate(turns, start=1):
            cos_k, sin_k = ((c, s), (-s, c), (-c, -s), (s, -c))[k % 4]   # cos, sin of hωt + kπ/2
            total = total + (h * omega) ** k * (params[1 + h] * cos_k + params[1 + harmonics + h] * sin_k)
        derivatives.append(total)
    return ca.vertcat(*derivatives)


def sample_numeric(trajectory: Trajectory, n_samples: int) -> np.ndarray:
    """θ⁽ᵏ⁾ at the sample points as a (6, N) array [rad/sᵏ]: ``sample``'s sums in NumPy (its CasADi
    DM arithmetic took 0.1 s for 7 harmonics at 512 samples, once per ``evaluate``'s task check)."""
    phi = phases(n_samples)
    rows = np.zeros((N_DERIVATIVES, n_samples))
    rows[0] = trajectory.mean_rad
    for k in range(N_DERIVATIVES):
        for h, (a, b) in enumerate(zip(trajectory.cos_rad, trajectory.sin_rad, strict=True), start=1):
            shift = h * phi + k * np.pi / 2
            rows[k] = rows[k] + (h * trajectory.freq_rad_s) ** k * (a * np.cos(shift) + b * np.sin(shift))
    return rows


def symbolic_parameters(harmonics: int) -> ca.SX:
    return ca.SX.sym("trajectory", 2 + 2 * harmonics)


@functools.lru_cache(maxsize=32)
def symbolic_samples(harmonics: int, n_samples: int) -> tuple[ca.SX, ca.SX]:
    """(the trajectory input symbol, its 6 × N sampled derivatives ``sample``), built once per (K, N)
    and shared by every model of that size: building them is most of a model's construction (a cold
    7-harmonic design sampled 1024 points four times, 0.7 s of its 3.4 s, 2026-12-15)."""
    traj = symbolic_parameters(harmonics)
    return traj, ca.vertcat(*sample(traj, harmonics, n_samples))
