"""Reproduction of the paper's sections III and IV: every number it reports beside this model's.

``run(out_dir, quick)`` computes the Fig. 2, 3, 4, 6/7 equivalents, the topology map and a
sensitivity study of the PEA/SEA threshold, and writes ``reproduction.md`` (the table of every number
the paper reports: paper, project, difference, verdict and its reason), ``reproduction.json`` (the same
numbers, for the test that checks the committed report) and the figures (PNG, through plots.py).

Every project number is computed here at report time. The only literals are the paper's quoted values
(``PAPER``, the "paper" column) and the grids the study is evaluated on (``Settings``). The default
problem is never tuned: every variant of the sensitivity study is a ``Problem.replace`` copy, named.

Readings this module has to choose, each shown, none hidden:
  * Fig. 2's stiffness: the caption says k_p = 4.5 N·m/rad, its θ_nl = 17.3°, ω_rs = 6.0 and ω_rl = 8.1 rad/s
    follow from k_p = 6.0. Both are computed (``FIG2_STIFFNESSES``).
  * Fig. 4 has no frequency in the paper. "PEA tuned to ω_rs,PEA, SEA operating at antiresonance"
    is read as (F) the Fig. 2/3 springs, each run at its own natural frequency at every offset
    (θ_nl by eq. 7), the paper's procedure as printed; and (R) one task frequency, both springs sized by
    the paper's rules (``design.tuning_rule_designs``); and (O) the same task, both truly optimal
    (``design.design``), which the paper does not have.
  * The SEA's link reversals (docs/model.md, "Reversals of the link"): the table of the paper's
    numbers uses the reading ``paper`` (the printed approximation, which the paper's numbers come from)
    and shows the default ``quasi_static`` beside it (``READINGS``); everything with an SEA in it
    (Figs. 3, 4, the threshold, the experiment, the map) is computed in both. The PEA has no series
    spring and no reversal term: its results are the same in both.
  * "Mechanical power": docs/model.md's P_mech = T_g·q̇ at the gearbox output (the torque sensor); the
    motor-shaft power T_m·θ̇_m (eq. 1) is computed beside it where the paper's statements fit it better.
"""

from __future__ import annotations

import functools
import json
import math
import sys
import time
import warnings
from dataclasses import asdict, dataclass, field
from pathlib import Path

import numpy as np

from . import natural
from .design import design, tuning_rule_designs
from .errors import SpringOptError
from .metrics import METRIC_NAMES, SERIES_NAMES
from .model import DEFAULT_SAMPLES, period_functions
from .problem import SEA_REVERSALS, Problem, load_problem
from .threshold import Comparison, compare_curves, optimal_energies, scan
from .trajectory import Trajectory

# --- the paper's quoted values: the only numbers typed in -----------------------------------------------


@dataclass(frozen=True)
class Quote:
    value: object          # a number, or (low, high)
    unit: str
    where: str             # where the paper says it


PAPER = {
    "amplitude_deg": Quote(15.0, "deg", "III, eq. (15)"),
    "tuned_offset_deg": Quote(10.0, "deg", "III-A, Fig. 2"),
    "fig23_offsets_deg": Quote((0.0, 25.0), "deg", "III ('offset values of 0° to 25°')"),
    "k_p_caption": Quote(4.5, "N·m/rad", "Fig. 2 caption"),
    "k_s_fig3": Quote(4.0, "N·m/rad", "Fig. 3 caption"),
    "theta_nl_deg": Quote(17.3, "deg", "III-A"),
    "omega_rs": Quote(6.0, "rad/s", "III-A"),
    "omega_rl": Quote(8.1, "rad/s", "III-A"),
    "peak_power_rs_W": Quote(0.6, "W", "III-A ('reduced to about 0.6 W ... at ω_rs')"),
    "peak_power_rl_W": Quote(2.8, "W", "III-A ('... and 2.8 W at ω_rl')"),
    "mech_energy_opt": Quote(7.9, "rad/s", "III-A"),
    "elec_energy_opt": Quote(7.0, "rad/s", "III-A"),
    "sea_power_min_range": Quote((7.1, 7.3), "rad/s", "III-B ('between 7.3 and 7.1 rad/s')"),
    "sea_weak_min": Quote(3.7, "rad/s", "III-B ('less distinct minimum ... 3.7 rad/s')"),
    "fit_offsets_deg": Quote((0.0, 15.0, 30.0, 45.0), "deg", "III-C"),
    "threshold_deg": Quote(36.0, "deg", "III-C, V"),
    "omega_rs_exp": Quote(5.6, "rad/s", "IV-B"),
    "omega_a_exp": Quote(7.4, "rad/s", "IV-B"),
    "exp_pea_a": Quote((10.0, 5.0, 0.89), "deg, rad/s, J", "IV-B (0.89 J at 5 rad/s, 10°)"),
    "exp_pea_b": Quote((15.0, 6.0, 0.86), "deg, rad/s, J", "IV-B (0.86 J at 6 rad/s, 15°)"),
    "exp_sea": Quote((0.0, 7.0, 0.25), "deg, rad/s, J", "IV-B (0.25 J at 7 rad/s, 0°)"),
    "exp_sea_min_J": Quote(0.24, "J", "IV-B ('minimum of the SEA (0.24 J)')"),
    "exp_pea_min_J": Quote(0.9, "J", "IV-B ('... that of the PEA (0.9 J)')"),
    "pea_stiffness_range_exp": Quote((0.3, 2.3), "N·m/rad", "IV (PEA springs)"),
    "sea_stiffness_range_exp": Quote((2.0, 10.0), "N·m/rad", "IV (SEA springs)"),
}


def paper(key: str):
    return PAPER[key].value


#: The readings of the SEA's link reversals, the table's first: the paper's numbers come from its own
#: approximation; the default (docs/model.md) is shown beside them.
TABLE_READING = "paper"
READINGS = (TABLE_READING,) + tuple(r for r in SEA_REVERSALS if r != TABLE_READING)

#: Fig. 2 is drawn for both readings of its stiffness: what its numbers imply, and the caption's.
FIG2_STIFFNESSES = (6.0, paper("k_p_caption"))
#: Fig. 4's fixed-task reading at these frequencies: the paper's ω_rs,PEA of Fig. 2 and its electrical
#: optimum (also the SEA's experimental minimum).
FIG4_FREQS = (paper("omega_rs"), paper("elec_energy_opt"))
#: The experimental grid (Figs. 6, 7) is not printed: the Fig. 2/3 offsets in 5° steps and the
#: integer frequencies around the quoted minima. An assumption, stated in the report.
EXPERIMENT_OFFSETS_DEG = (0.0, 5.0, 10.0, 15.0, 20.0, 25.0)
EXPERIMENT_FREQS = (4.0, 5.0, 6.0, 7.0, 8.0)


@dataclass(frozen=True)
class Settings:
    """Grids of one run. ``quick``: coarser everywhere, same quantities."""

    quick: bool
    grid_offset_step_deg: float      # Figs. 2, 3 surfaces
    grid_freq_step: float
    scan_freq_step: float            # 1-D frequency scans for the argmins (refined by a parabola)
    sea_offset_step_deg: float       # SEA power minimum against offset
    curve_offset_step_deg: float     # Fig. 4 fine curves (fixed springs, rules)
    optimal_offset_step_deg: float   # Fig. 4 optimal designs: scan, then Brent's method
    optimal_xtol_deg: float
    threshold_freqs: tuple           # threshold against task frequency, optimal designs
    rule_threshold_freq_step: float
    map_offset_step_deg: float
    map_freq_step: float
    sensitivity_optimal: bool        # optimal designs for every variant (else for the two readings only)
    freq_range: tuple = (2.0, 10.0)
    map_offsets: tuple = (0.0, 60.0)
    curve_offsets: tuple = (0.0, 90.0)


def settings(quick: bool = False) -> Settings:
    if quick:
        return Settings(True, 2.5, 0.2, 0.02, 5.0, 2.0, 15.0, 0.1, (5.25, 5.5, 6.0, 7.0), 0.25, 15.0, 2.0, False)
    return Settings(False, 1.0, 0.05, 0.005, 1.0, 0.5, 7.5, 0.01,
                    (4.5, 5.0, 5.25, 5.5, 5.75, 6.0, 6.5, 7.0, 7.5, 8.0), 0.05, 5.0, 0.5, True)


# --- evaluation on the exact model --------------------------------------------------------------------------

def metrics_grid(problem: Problem, freqs, offsets_rad, variables, amplitude_rad: float) -> dict:
    """Exact metrics (METRIC_NAMES -> array) for tasks and designs broadcast together.

    ``freqs`` and ``offsets_rad`` broadcast to one shape S; ``variables`` is (k_p, m_p, c_s), each a
    scalar or broadcastable to S. One mapped CasADi call.
    """
    arrays = np.broadcast_arrays(np.asarray(freqs, float), np.asarray(offsets_rad, float),
                                 *[np.asarray(v, float) for v in variables])
    shape, m = arrays[0].shape, arrays[0].size
    fn, _ = period_functions(problem, 1, DEFAULT_SAMPLES, False)
    traj = np.vstack([arrays[0].ravel(), arrays[1].ravel(), np.zeros(m), np.full(m, amplitude_rad)])
    out = np.asarray(fn.map(m)(traj, np.vstack([a.ravel() for a in arrays[2:]])))
    return {name: out[i].reshape(shape) for i, name in enumerate(METRIC_NAMES)}


def motor_power_peak(problem: Problem, freqs, offset_rad: float, variables, amplitude_rad: float) -> np.ndarray:
    """max over the period of abs(T_m θ̇_m), the motor-shaft mechanical power of eq. (1)
    (T_m = k_t I − ν_m θ̇_m, eq. 13), for each frequency of a 1-D scan."""
    freqs = np.asarray(freqs, float)
    m = freqs.size
    _, fn = period_functions(problem, 1, DEFAULT_SAMPLES, False)
    traj = np.vstack([freqs, np.full(m, offset_rad), np.zeros(m), np.full(m, amplitude_rad)])
    var = np.tile(np.asarray(variables, float).reshape(3, 1), (1, m))
    rows = np.asarray(fn.map(m)(traj, var))
    current = rows[SERIES_NAMES.index("current_A")].reshape(m, -1)
    speed = rows[SERIES_NAMES.index("motor_speed_rad_s")].reshape(m, -1)
    torque = problem.k_t_Nm_A * current - problem.nu_m_Nms_rad * speed
    return np.abs(torque * speed).max(axis=1)


def pea_variables(k_p: float, theta_nl_rad) -> tuple:
    return (k_p, k_p * np.asarray(theta_nl_rad), 0.0)


def sea_variables(k_s) -> tuple:
    return (0.0, 0.0, 1.0 / np.asarray(k_s, float))


def _axis(lo: float, hi: float, step: float) -> np.ndarray:
    return np.linspace(lo, hi, int(round((hi - lo) / step)) + 1)


def refined_argmin(x: np.ndarray, y: np.ndarray, index: int | None = None) -> float:
    """The grid minimum (or ``index``), moved to the vertex of the parabola through it and its
    neighbours (uniform grid)."""
    i = int(np.nanargmin(y)) if index is None else index
    if 0 < i < len(x) - 1:
        den = y[i - 1] - 2 * y[i] + y[i + 1]
        if den > 0:
            return float(x[i] + 0.5 * (x[1] - x[0]) * (y[i - 1] - y[i + 1]) / den)
    return float(x[i])


def local_minima(x: np.ndarray, y: np.ndarray, rel_prominence: float = 2e-3) -> list[float]:
    """Refined positions of the local minima of y whose prominence exceeds ``rel_prominence`` of the
    curve's own value there (sampling ripples of peak values are smaller)."""
    from scipy.signal import find_peaks

    idx, props = find_peaks(-np.asarray(y), prominence=0.0)
    keep = [i for i, p in zip(idx, props["prominences"]) if p > rel_prominence * abs(y[i])]
    return [refined_argmin(x, y, i) for i in keep]


# --- threshold: where E_PEA − E_SEA changes sign -------------------------------------------------------------

def quadratic_fit_crossing(fit_offsets, e_pea, e_sea, hi: float = 90.0):
    """The paper's procedure (III-C): second-order fits through the values at ``fit_offsets`` and the
    crossing of the fits in [0, hi]. Returns (pea coefficients, sea coefficients, Comparison)."""
    cp = np.polyfit(fit_offsets, e_pea, 2)
    cs = np.polyfit(fit_offsets, e_sea, 2)
    grid = np.linspace(0.0, hi, 1801)

    def refine(a, b):
        from scipy.optimize import brentq

        return brentq(lambda x: np.polyval(cp - cs, x), a, b, xtol=1e-9)

    return cp, cs, compare_curves(grid, np.polyval(cp, grid), np.polyval(cs, grid), refine)


# --- Figs. 2 and 3 ------------------------------------------------------------------------------------------

def _curve_offsets(s: Settings, step: float) -> np.ndarray:
    """Offsets of the Fig. 4 curves, the paper's fit offsets always among them."""
    return np.union1d(_axis(*s.curve_offsets, step), paper("fit_offsets_deg"))


def _scan_freqs(s: Settings) -> np.ndarray:
    return _axis(s.freq_range[0], s.freq_range[1] + 1.0, s.scan_freq_step)


def pea_study(problem: Problem, k_p: float, s: Settings) -> dict:
    """Fig. 2 for one stiffness: θ_nl by eq. (7) for the tuned offset, the three surfaces, the natural
    lines, and the frequency minima and line values at the tuned offset."""
    amp = math.radians(paper("amplitude_deg"))
    tuned = math.radians(paper("tuned_offset_deg"))
    theta_nl = natural.no_load_angle(problem, k_p, tuned)
    variables = pea_variables(k_p, theta_nl)
    offsets = _axis(*paper("fig23_offsets_deg"), s.grid_offset_step_deg)
    freqs = _axis(*s.freq_range, s.grid_freq_step)
    grid = metrics_grid(problem, freqs[None, :], np.radians(offsets)[:, None], variables, amp)
    w_rs = natural.pea_system_resonance(problem, k_p, tuned)
    w_rl = natural.pea_link_resonance(problem, k_p, tuned)
    scan = _scan_freqs(s)
    line = metrics_grid(problem, scan, tuned, variables, amp)
    motor = motor_power_peak(problem, scan, tuned, variables, amp)
    at = metrics_grid(problem, np.array([w_rs, w_rl]), tuned, variables, amp)
    motor_at = motor_power_peak(problem, np.array([w_rs, w_rl]), tuned, variables, amp)
    argmin = {}
    for key in ("energy_elec_J", "energy_mech_J", "energy_elec_noregen_J"):
        w = refined_argmin(scan, line[key])
        argmin[key] = (w, float(metrics_grid(problem, w, tuned, variables, amp)[key]))
    # the offset at which each line (ω_rs(θ_o), ω_rl(θ_o)) has the least peak power
    rad = np.radians(offsets)
    lines_power = {}
    for name, fn in (("rs", natural.pea_system_resonance), ("rl", natural.pea_link_resonance)):
        w_line = np.array([fn(problem, k_p, o) for o in rad])
        p = metrics_grid(problem, w_line, rad, variables, amp)["peak_mech_power_W"]
        lines_power[name] = (float(offsets[np.argmin(p)]), float(p.min()))
    return {
        "k_p": k_p, "theta_nl_deg": math.degrees(theta_nl), "omega_rs": w_rs, "omega_rl": w_rl,
        "offsets_deg": offsets, "freqs": freqs, "grid": grid,
        "lines": {"offsets_deg": offsets,
                  "omega_rs": np.array([natural.pea_system_resonance(problem, k_p, o) for o in rad]),
                  "omega_rl": np.array([natural.pea_link_resonance(problem, k_p, o) for o in rad])},
        "scan_freqs": scan, "scan": line, "scan_motor_power": motor,
        "argmin": argmin,
        "peak_power_local_minima": local_minima(scan, line["peak_mech_power_W"]),
        "motor_power_local_minima": local_minima(scan, motor),
        "peak_power_at": {"rs": float(at["peak_mech_power_W"][0]), "rl": float(at["peak_mech_power_W"][1])},
        "motor_power_at": {"rs": float(motor_at[0]), "rl": float(motor_at[1])},
        "peak_power_line_min": lines_power,
    }


def optima_variants(problem: Problem, s: Settings) -> list[dict]:
    """The Fig. 2 PEA's (k_p = 6) mechanical- and electrical-energy optima over frequency at the tuned
    offset, with the speed-proportional losses removed one at a time: the paper explains its 7.9 rad/s
    by 'friction losses proportional to speed'."""
    amp = math.radians(paper("amplitude_deg"))
    tuned = math.radians(paper("tuned_offset_deg"))
    k_p = FIG2_STIFFNESSES[0]
    scan = _scan_freqs(s)
    out = []
    for label, pr in (("model", problem),
                      ("no viscous friction (ν_l1 = ν_l2 = 0)", problem.replace(nu_l1_Nms_rad=0.0, nu_l2_Nms_rad=0.0)),
                      ("ν_m = 0 (I_nl = 0)", problem.replace(I_nl_A=0.0)),
                      ("no friction at all", problem.replace(nu_l1_Nms_rad=0.0, nu_l2_Nms_rad=0.0, T_c_l1_Nm=0.0,
                                                             T_c_l2_Nm=0.0, I_nl_A=0.0))):
        m = metrics_grid(pr, scan, tuned, pea_variables(k_p, natural.no_load_angle(pr, k_p, tuned)), amp)
        row = {"label": label, "omega_rl": natural.pea_link_resonance(pr, k_p, tuned)}
        for key, metric in (("mech", "energy_mech_J"), ("elec", "energy_elec_J")):
            e = m[metric]
            flat = scan[e <= e.min() * (1 + FLAT_MINIMUM_REL)]
            row[key] = refined_argmin(scan, e)
            row[f"{key}_flat"] = (float(flat.min()), float(flat.max()))
        out.append(row)
    return out


#: A minimum is "flat" over the frequencies whose value is within this of it (a plateau: without viscous
#: friction the PEA's positive mechanical work is Coulomb work alone over a band of frequencies).
FLAT_MINIMUM_REL = 1e-6


def optimum_text(row: dict, key: str, step: float) -> str:
    """The optimum of optima_variants, or its flat range where it is a plateau."""
    lo, hi = row[f"{key}_flat"]
    return f"{lo:.2f}–{hi:.2f} (flat)" if hi - lo > 2.5 * step else f"{row[key]:.3f}"


#: Metrics searched for a minimum near ω_r1 (the paper's "less distinct minimum at 3.7 rad/s").
WEAK_MINIMUM_METRICS = ("peak_mech_power_W", "energy_mech_J", "energy_elec_J", "current_rms_A", "current_peak_A")


def sea_study(problem: Problem, k_s: float, s: Settings) -> dict:
    """Fig. 3: the three surfaces with ω_r1, ω_r2, ω_a; the peak-power and energy minima near the
    antiresonance against offset; and every minimum near ω_r1 at 0°."""
    amp = math.radians(paper("amplitude_deg"))
    variables = sea_variables(k_s)
    lo, hi = paper("fig23_offsets_deg")
    offsets = _axis(lo, hi, s.grid_offset_step_deg)
    freqs = _axis(*s.freq_range, s.grid_freq_step)
    grid = metrics_grid(problem, freqs[None, :], np.radians(offsets)[:, None], variables, amp)
    rad = np.radians(offsets)
    r12 = [natural.sea_resonances(problem, k_s, o) for o in rad]
    lines = {"offsets_deg": offsets,
             "omega_a": np.array([natural.sea_antiresonance(problem, k_s, o) for o in rad]),
             "omega_r1": np.array([r[0] for r in r12]), "omega_r2": np.array([r[1] for r in r12])}
    scan = _scan_freqs(s)
    minima_offsets = np.unique(np.concatenate([_axis(lo, hi, s.sea_offset_step_deg), [lo, 10.0, hi]]))
    near_a = {key: [] for key in ("peak_mech_power_W", "energy_mech_J", "energy_elec_J")}
    omega_a = []
    for o in minima_offsets:
        w_a = natural.sea_antiresonance(problem, k_s, math.radians(o))
        omega_a.append(w_a)
        window = scan[(scan > w_a - 1.5) & (scan < w_a + 1.5)]
        m = metrics_grid(problem, window, math.radians(o), variables, amp)
        for key in near_a:
            near_a[key].append(refined_argmin(window, m[key]))
    r1, r2 = natural.sea_resonances(problem, k_s, 0.0)
    window = scan[(scan > r1 - 1.0) & (scan < r1 + 1.0)]
    m = metrics_grid(problem, window, 0.0, variables, amp)
    weak = {key: local_minima(window, m[key]) for key in WEAK_MINIMUM_METRICS}
    weak["motor_power_W"] = local_minima(window, motor_power_peak(problem, window, 0.0, variables, amp))
    return {"k_s": k_s, "offsets_deg": offsets, "freqs": freqs, "grid": grid, "lines": lines,
            "omega_a0": natural.sea_antiresonance(problem, k_s, 0.0), "omega_r1": r1, "omega_r2": r2,
            "omega_r_printed": natural.sea_resonances_printed(problem, k_s, 0.0),
            "minima_offsets_deg": minima_offsets, "minima_omega_a": np.array(omega_a),
            "minima": {k: np.array(v) for k, v in near_a.items()},
            "weak_window": (float(window[0]), float(window[-1])), "weak_minima": weak}


# --- Fig. 4: offsets ----------------------------------------------------------------------------------------

def _natural_frequency_metrics(problem_pea: Problem, problem_sea: Problem, offsets_deg, k_p: float, k_s: float):
    """(F): the PEA k_p at ω_rs,PEA(θ_o) with θ_nl by eq. (7), the SEA k_s at ω_a,SEA(θ_o): (PEA metrics,
    SEA metrics, ω_rs, ω_a) over the offsets."""
    amp = math.radians(paper("amplitude_deg"))
    rad = np.radians(np.asarray(offsets_deg, float))
    w_p = np.array([natural.pea_system_resonance(problem_pea, k_p, o) for o in rad])
    theta = np.array([natural.no_load_angle(problem_pea, k_p, o) for o in rad])
    w_s = np.array([natural.sea_antiresonance(problem_sea, k_s, o) for o in rad])
    return (metrics_grid(problem_pea, w_p, rad, pea_variables(k_p, theta), amp),
            metrics_grid(problem_sea, w_s, rad, sea_variables(k_s), amp), w_p, w_s)


def _natural_frequency_energies(problem_pea: Problem, problem_sea: Problem, offsets_deg, k_p: float, k_s: float,
                                metric: str) -> tuple[np.ndarray, np.ndarray]:
    """(F) energies (``metric``) of the PEA and the SEA."""
    m_p, m_s, _, _ = _natural_frequency_metrics(problem_pea, problem_sea, offsets_deg, k_p, k_s)
    return m_p[metric], m_s[metric]


def copper_losses(problem: Problem, offsets_deg, k_p: float, k_s: float) -> dict:
    """(F): copper loss ∫R I² dt = R I_rms² T and net energy of PEA and SEA at the offsets."""
    m_p, m_s, w_p, w_s = _natural_frequency_metrics(problem, problem, offsets_deg, k_p, k_s)
    return {"offsets_deg": np.asarray(offsets_deg, float),
            "pea": problem.R_ohm * m_p["current_rms_A"] ** 2 * 2 * np.pi / w_p, "pea_energy": m_p["energy_elec_J"],
            "sea": problem.R_ohm * m_s["current_rms_A"] ** 2 * 2 * np.pi / w_s, "sea_energy": m_s["energy_elec_J"]}


def _rule_energies(problem_pea: Problem, problem_sea: Problem, freq: float, offsets_deg,
                   metric: str) -> tuple[np.ndarray, np.ndarray]:
    """(R): the paper's rules at one task frequency (design.tuning_rule_designs), NaN where a rule asks
    for a non-positive stiffness."""
    amp = math.radians(paper("amplitude_deg"))
    pv, sv, ok_p, ok_s = [], [], [], []
    for o in np.radians(np.asarray(offsets_deg, float)):
        task = Trajectory.sinusoid(o, amp, freq)
        rp = tuning_rule_designs(task, problem_pea)["pea"]
        rs = tuning_rule_designs(task, problem_sea)["sea"]
        pv.append(rp.model_variables() if rp else np.zeros(3))
        sv.append(rs.model_variables() if rs else np.array([0.0, 0.0, 1.0]))
        ok_p.append(rp is not None)
        ok_s.append(rs is not None)
    rad = np.radians(np.asarray(offsets_deg, float))
    pv, sv = np.array(pv).T, np.array(sv).T
    e_p = metrics_grid(problem_pea, freq, rad, pv, amp)[metric]
    e_s = metrics_grid(problem_sea, freq, rad, sv, amp)[metric]
    return np.where(ok_p, e_p, np.nan), np.where(ok_s, e_s, np.nan)


@dataclass(frozen=True)
class Variant:
    """One assumption changed: the problems the PEA and the SEA are evaluated on, and the metric
    compared (and minimised by the optimal designs)."""

    key: str
    label: str
    why: str
    pea: Problem
    sea: Problem
    objective: str = "energy_elec"

    @property
    def metric(self) -> str:
        return "energy_elec_noregen_J" if self.objective == "energy_elec_noregen" else "energy_elec_J"


@functools.lru_cache(maxsize=None)
def _optimal_energies(variant: Variant, freq: float, offset_deg: float) -> tuple[float, float]:
    """(O): threshold.optimal_energies of the PEA and the SEA for one task (kept for the run)."""
    task = Trajectory.sinusoid(math.radians(offset_deg), math.radians(paper("amplitude_deg")), freq)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", RuntimeWarning)
        return optimal_energies(task, variant.pea, variant.objective, sea_problem=variant.sea)


def optimal_offsets(variant: Variant, freq: float, s: Settings, offsets=None) -> dict:
    """Optimal PEA and SEA over the offsets (threshold.scan: Brent's method on every sign change)."""
    offsets = _curve_offsets(s, s.optimal_offset_step_deg) if offsets is None else np.asarray(offsets)
    pairs, crossing = scan(lambda o: _optimal_energies(variant, freq, o), offsets, s.optimal_xtol_deg)
    pairs = np.array(pairs)
    return {"offsets_deg": offsets, "pea": pairs[:, 0], "sea": pairs[:, 1], "crossing": crossing}


def sea_optima(variant: Variant, freqs=FIG4_FREQS) -> dict:
    """{ω: [(k_s, value)] at the paper's fit offsets}: design() of the SEA (the (O) curves' points, with
    their stiffness)."""
    amp = math.radians(paper("amplitude_deg"))
    out = {}
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", RuntimeWarning)
        for f in freqs:
            sea = [design(Trajectory.sinusoid(math.radians(o), amp, f), variant.sea, ("sea",),
                          variant.objective).designs["sea"] for o in paper("fit_offsets_deg")]
            out[f] = [(float(d.design.k_s), float(d.fun)) for d in sea]
    return out


def fit_points(curve_offsets, e_pea, e_sea):
    """Values at the paper's fit offsets (0°, 15°, 30°, 45°), taken from curves that contain them."""
    idx = [int(np.argmin(np.abs(np.asarray(curve_offsets) - o))) for o in paper("fit_offsets_deg")]
    return np.asarray(e_pea)[idx], np.asarray(e_sea)[idx]


def offsets_study(base: Variant, s: Settings, progress) -> dict:
    """Fig. 4: (F) fixed springs at their natural frequencies, (R) the rules and (O) the optimal designs
    at FIG4_FREQS; points at the paper's fit offsets, fits, crossings; threshold against frequency."""
    offsets = _curve_offsets(s, s.curve_offset_step_deg)
    fit_o = np.asarray(paper("fit_offsets_deg"))
    out = {"offsets_deg": offsets, "fit_offsets_deg": fit_o, "fixed": {}, "rules": {}, "optimal": {}}
    k_s = paper("k_s_fig3")
    for k_p in FIG2_STIFFNESSES:
        e_p, e_s = _natural_frequency_energies(base.pea, base.sea, offsets, k_p, k_s, base.metric)
        fp, fs = fit_points(offsets, e_p, e_s)
        cp, cs, fit = quadratic_fit_crossing(fit_o, fp, fs)
        out["fixed"][k_p] = {"pea": e_p, "sea": e_s, "fit_pea": cp, "fit_sea": cs, "fit_crossing": fit,
                             "crossing": compare_curves(offsets, e_p, e_s), "points": (fp, fs)}
    for freq in FIG4_FREQS:
        e_p, e_s = _rule_energies(base.pea, base.sea, freq, offsets, base.metric)
        fp, fs = fit_points(offsets, e_p, e_s)
        cp, cs, fit = quadratic_fit_crossing(fit_o, fp, fs)
        out["rules"][freq] = {"pea": e_p, "sea": e_s, "fit_pea": cp, "fit_sea": cs, "fit_crossing": fit,
                              "crossing": compare_curves(offsets, e_p, e_s), "points": (fp, fs)}
        progress(f"Fig. 4: optimal PEA and SEA over offsets at {freq:g} rad/s")
        opt = optimal_offsets(base, freq, s)
        fp, fs = fit_points(opt["offsets_deg"], opt["pea"], opt["sea"])
        cp, cs, fit = quadratic_fit_crossing(fit_o, fp, fs)
        out["optimal"][freq] = dict(opt, fit_pea=cp, fit_sea=cs, fit_crossing=fit, points=(fp, fs))
    return out


def threshold_against_frequency(base: Variant, s: Settings, progress) -> dict:
    """The PEA/SEA threshold against the task frequency (Fig. 4 has none): rules on a fine ω grid, the
    optimal designs on ``s.threshold_freqs``; and the frequency at which each gives the paper's 36°."""
    from scipy.optimize import brentq

    hi = s.curve_offsets[1]
    target = paper("threshold_deg")
    offsets = _curve_offsets(s, s.curve_offset_step_deg)
    rule_freqs = _axis(4.0, 9.0, s.rule_threshold_freq_step)
    rules = [compare_curves(offsets, *_rule_energies(base.pea, base.sea, f, offsets, base.metric))
             for f in rule_freqs]
    progress(f"threshold against frequency: optimal designs at {len(s.threshold_freqs)} frequencies")
    optimal = [optimal_offsets(base, f, s)["crossing"] for f in s.threshold_freqs]

    def frequency_for(freqs, crossings, evaluate=None):
        v = np.array([c.value_for_frequency_search(hi) for c in crossings]) - target
        for i in range(len(v) - 1):
            if v[i] * v[i + 1] < 0:
                if evaluate is None:
                    return float(freqs[i] - v[i] * (freqs[i + 1] - freqs[i]) / (v[i + 1] - v[i]))
                return float(brentq(evaluate, freqs[i], freqs[i + 1], xtol=0.01))
        return None

    def optimal_at(f):
        return optimal_offsets(base, f, s)["crossing"].value_for_frequency_search(hi) - target

    def regime_edges(freqs, crossings):
        pea = [f for f, c in zip(freqs, crossings) if c.regime == "pea_everywhere"]
        sea = [f for f, c in zip(freqs, crossings) if c.regime == "sea_everywhere"]
        return (float(max(pea)) if pea else None), (float(min(sea)) if sea else None)

    edges = {"rule": regime_edges(rule_freqs, rules), "optimal": regime_edges(s.threshold_freqs, optimal)}
    progress("threshold against frequency: the frequency of a 36° threshold (optimal designs)")
    return {**{f"{k}_pea_everywhere_up_to": v[0] for k, v in edges.items()},
            **{f"{k}_sea_everywhere_from": v[1] for k, v in edges.items()},"rule_freqs": rule_freqs, "rules": rules, "optimal_freqs": np.array(s.threshold_freqs),
            "optimal": optimal, "rule_freq_for_target": frequency_for(rule_freqs, rules),
            "optimal_freq_for_target": frequency_for(np.array(s.threshold_freqs), optimal,
                                                     None if s.quick else optimal_at)}


# --- Figs. 6 and 7: the experimental grid -------------------------------------------------------------------

def experiment_study(problem: Problem) -> dict:
    """The model's electrical energy on the experimental grid: PEA tuned for 10° (both stiffness
    readings), SEA with the Fig. 3 stiffness; its values at the quoted points, and its grid minima."""
    amp = math.radians(paper("amplitude_deg"))
    tuned = math.radians(paper("tuned_offset_deg"))
    offsets = np.array(EXPERIMENT_OFFSETS_DEG)
    freqs = np.array(EXPERIMENT_FREQS)
    out = {"offsets_deg": offsets, "freqs": freqs, "pea": {}, "points": {}}
    for k_p in FIG2_STIFFNESSES:
        variables = pea_variables(k_p, natural.no_load_angle(problem, k_p, tuned))
        out["pea"][k_p] = metrics_grid(problem, freqs[None, :], np.radians(offsets)[:, None], variables,
                                       amp)["energy_elec_J"]
        for key in ("exp_pea_a", "exp_pea_b"):
            o, w, _ = paper(key)
            out["points"][(key, k_p)] = float(metrics_grid(problem, w, math.radians(o), variables,
                                                           amp)["energy_elec_J"])
    k_s = paper("k_s_fig3")
    out["sea"] = metrics_grid(problem, freqs[None, :], np.radians(offsets)[:, None], sea_variables(k_s),
                              amp)["energy_elec_J"]
    o, w, _ = paper("exp_sea")
    out["points"]["exp_sea"] = float(metrics_grid(problem, w, math.radians(o), sea_variables(k_s), amp)["energy_elec_J"])
    # the reversal energy of the quasi_static reading there (docs/model.md), in either reading
    out["points"]["exp_sea_reversal"] = float(metrics_grid(problem.replace(sea_reversal="quasi_static"), w,
                                                           math.radians(o), sea_variables(k_s), amp)["energy_reversal_J"])
    return out


def _grid_min(values: np.ndarray, offsets, freqs) -> tuple[float, float, float]:
    i, j = np.unravel_index(int(np.nanargmin(values)), values.shape)
    return float(values[i, j]), float(offsets[i]), float(freqs[j])


# --- sensitivity of the threshold -------------------------------------------------------------------------

def variants(problem: Problem) -> list[Variant]:
    """The assumptions the study changes, one at a time (Problem.replace copies; defaults untouched),
    on the table's reading of the link reversals; the other reading is one of them."""
    p = problem.replace(sea_reversal=TABLE_READING)
    r = p.R_ohm

    def motor(factor):
        return p.replace(R_ohm=r * factor)

    printed_eq9 = p.replace(J_m_kg_m2=p.J_m_kg_m2 + p.J_l1_kg_m2 / p.gear_ratio, J_l1_kg_m2=1e-12)
    friction = dict(T_c_l1_Nm=p.T_c_l1_Nm, T_c_l2_Nm=p.T_c_l2_Nm, nu_l1_Nms_rad=p.nu_l1_Nms_rad,
                    nu_l2_Nms_rad=p.nu_l2_Nms_rad)
    out = [Variant("base", f"the project's model, {TABLE_READING} reading (docs/model.md)", "", p, p)]
    for factor in (0.25, 0.5, 2.0, 4.0):
        pf = motor(factor)
        out.append(Variant(f"R_x{factor:g}", f"R × {factor:g} (k_t/√R × {1 / math.sqrt(factor):.2f})",
                           "motor constant: copper loss ∝ R/k_t²", pf, pf))
    pn = p.replace(I_nl_A=0.0)
    out.append(Variant("nu_m_0", "ν_m = 0 (I_nl = 0)", "the motor's no-load loss is an estimate", pn, pn))
    out.append(Variant("noregen", "no regeneration (energy_elec_noregen)",
                       "the supply does not take energy back", p, p, objective="energy_elec_noregen"))
    out.append(Variant("printed_eq9", "J_l1 as printed in eq. (9) (SEA)",
                       "J_l1 outside C/n on the motor side: J_m + J_l1/n, J_l1 → 0 (exactly the printed motor line)",
                       p, printed_eq9))
    for reading in READINGS[1:]:
        pr = p.replace(sea_reversal=reading)
        out.append(Variant(reading, f"{reading} reading of the link reversals (the default)"
                           if reading == SEA_REVERSALS[0] else f"{reading} reading of the link reversals",
                           "the gearbox output pays for the link's Coulomb step at each reversal (docs/model.md)",
                           pr, pr))
    out.append(Variant("T_c_l2_0", "T_c,l2 = 0", "the link's Coulomb friction (and the SEA's step) removed",
                       p.replace(T_c_l2_Nm=0.0), p.replace(T_c_l2_Nm=0.0)))
    pc = p.replace(T_c_l1_Nm=0.0, T_c_l2_Nm=0.0)
    out.append(Variant("coulomb_0", "no Coulomb friction", "T_c,l1 = T_c,l2 = 0", pc, pc))
    pv = p.replace(nu_l1_Nms_rad=0.0, nu_l2_Nms_rad=0.0)
    out.append(Variant("viscous_0", "no viscous friction", "ν_l1 = ν_l2 = 0", pv, pv))
    p2 = p.replace(**{k: 2 * v for k, v in friction.items()})
    out.append(Variant("friction_x2", "friction × 2", "all four Table I friction values doubled", p2, p2))
    pe = p.replace(eta_tr=1.0)
    out.append(Variant("eta_1", "η_tr = 1 (ideal gearbox)", f"instead of eq. (3) with η_tr = {p.eta_tr:g}", pe, pe))
    return out


def sensitivity_study(problem: Problem, s: Settings, progress) -> dict:
    """The threshold under each variant by (F) fixed springs (fit as the paper, and fine curves),
    (R) rules at FIG4_FREQS and (O) optimal designs at FIG4_FREQS (all variants in a full run)."""
    offsets = _curve_offsets(s, s.curve_offset_step_deg)
    fit_o = np.asarray(paper("fit_offsets_deg"))
    k_p, k_s = FIG2_STIFFNESSES[0], paper("k_s_fig3")
    rows = []
    every = variants(problem)
    for v in every:
        row = {"key": v.key, "label": v.label, "why": v.why}
        e_p, e_s = _natural_frequency_energies(v.pea, v.sea, offsets, k_p, k_s, v.metric)
        row["fixed_fit"] = quadratic_fit_crossing(fit_o, *fit_points(offsets, e_p, e_s))[2]
        row["fixed_curve"] = compare_curves(offsets, e_p, e_s)
        row["fixed_at_0"] = (float(e_p[0]), float(e_s[0]))
        for freq in FIG4_FREQS:
            row[f"rules_{freq:g}"] = compare_curves(
                offsets, *_rule_energies(v.pea, v.sea, freq, offsets, v.metric))
            if s.sensitivity_optimal or v.key in ("base",) + READINGS:  # the readings' are Fig. 4's (cached)
                progress(f"sensitivity: {v.key}, optimal designs at {freq:g} rad/s")
                row[f"optimal_{freq:g}"] = optimal_offsets(v, freq, s)["crossing"]
        rows.append(row)
    fit_ends = [paper("fit_offsets_deg")[0], paper("fit_offsets_deg")[-1]]
    by_reading = {v.sea.sea_reversal: v.sea for v in every if v.key in ("base",) + READINGS[1:]}
    return {"rows": rows, "k_p": k_p, "k_s": k_s,
            "what_it_takes": {reading: what_it_takes(pr, offsets) for reading, pr in by_reading.items()},
            "copper": copper_losses(by_reading[TABLE_READING], fit_ends, k_p, k_s)}


def what_it_takes(problem: Problem, offsets) -> dict:
    """What would put the (F) fit threshold at 36° in ``problem``'s reading: the factor on R (k_t/√R),
    and the SEA energy that would have to be added at 36° (beside the reversal energy there, which the
    quasi_static reading adds and the paper's leaves out)."""
    from scipy.optimize import brentq

    fit_o = np.asarray(paper("fit_offsets_deg"))
    k_p, k_s = FIG2_STIFFNESSES[0], paper("k_s_fig3")
    target = paper("threshold_deg")

    def threshold(factor):
        pr = problem.replace(R_ohm=problem.R_ohm * factor)
        e = _natural_frequency_energies(pr, pr, offsets, k_p, k_s, "energy_elec_J")
        c = quadratic_fit_crossing(fit_o, *fit_points(offsets, *e))[2]
        return c.value_for_frequency_search(offsets[-1]) - target

    try:
        r_factor = brentq(threshold, 0.25, 16.0, xtol=1e-4)
    except ValueError:
        r_factor = None
    m_p, m_s, _, _ = _natural_frequency_metrics(problem, problem, [target], k_p, k_s)
    reversal = _natural_frequency_metrics(problem, problem.replace(sea_reversal="quasi_static"), [target],
                                          k_p, k_s)[1]["energy_reversal_J"]
    e_p, e_s = float(m_p["energy_elec_J"][0]), float(m_s["energy_elec_J"][0])
    return {"r_factor": r_factor, "k_m_factor": None if r_factor is None else 1 / math.sqrt(r_factor),
            "sea_gap_J": e_p - e_s, "reversal_J": float(reversal[0]), "e_pea_J": e_p, "e_sea_J": e_s}


# --- topology map -------------------------------------------------------------------------------------------

def map_study(problem: Problem, s: Settings, progress) -> dict:
    """The topology-selection map (PEA, SEA, rigid) over 0–60° × the frequency range: sweep.py's when it
    is there and works, else a small map of design() calls (said so in the report)."""
    offsets = _axis(*s.map_offsets, s.map_offset_step_deg)
    freqs = _axis(*s.freq_range, s.map_freq_step)
    try:
        from .sweep import topology_map

        progress(f"map: {offsets.size} × {freqs.size} cells with sweep.topology_map")
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", RuntimeWarning)
            tmap = topology_map(offsets, freqs, (paper("amplitude_deg"),), ("pea", "sea", "rigid"),
                                "energy_elec", problem, progress=False)
        return {"source": "sweep", "tmap": tmap, "offsets_deg": offsets, "freqs": freqs,
                "best": tmap.best[:, 0, :], "pea": tmap.values["pea"][:, 0, :], "sea": tmap.values["sea"][:, 0, :]}
    except (ImportError, AttributeError, TypeError, SpringOptError) as exc:
        progress(f"map: sweep.topology_map unavailable ({type(exc).__name__}: {exc}); own coarse map")
    offsets, freqs = offsets[::2], freqs[::2]
    amp = math.radians(paper("amplitude_deg"))
    best = np.empty((offsets.size, freqs.size), dtype=object)
    values = {t: np.full(best.shape, np.nan) for t in ("pea", "sea", "rigid")}
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", RuntimeWarning)
        for i, o in enumerate(offsets):
            for j, f in enumerate(freqs):
                study = design(Trajectory.sinusoid(math.radians(o), amp, f), problem, ("pea", "sea", "rigid"))
                for t in values:
                    values[t][i, j] = study.designs[t].fun
                best[i, j] = study.best
    return {"source": "design", "tmap": None, "offsets_deg": offsets, "freqs": freqs, "best": best,
            "pea": values["pea"], "sea": values["sea"], "rigid": values["rigid"]}


def map_boundary(m: dict) -> list[tuple[float, Comparison]]:
    """Per map frequency, where optimal PEA and SEA cross over offset (the map's boundary)."""
    return [(float(f), compare_curves(m["offsets_deg"], m["pea"][:, j], m["sea"][:, j]))
            for j, f in enumerate(m["freqs"])]


# --- the table --------------------------------------------------------------------------------------------

@dataclass
class Row:
    """One number of the paper beside the project's, in the table's reading (TABLE_READING); ``other``:
    the same row in the other reading (READINGS[1]). ``value`` is numeric where it can be (the test
    compares a fresh --quick run with the committed report within ``quick_tol``)."""

    key: str
    quantity: str
    where: str
    paper: str
    project: str
    value: float | None
    unit: str
    difference: str
    verdict: str          # agrees | partly | disagrees | paper inconsistent
    reason: str
    quick_tol: float | None = None
    other: Row | None = None


def _num(x, digits=3) -> str:
    if x is None or (isinstance(x, float) and not math.isfinite(x)):
        return "—"
    return f"{x:.{digits}g}" if abs(x) < 1000 else f"{x:.0f}"


def _rel(project: float, ref: float) -> str:
    return f"{project - ref:+.3g} ({(project - ref) / ref:+.1%})"


def _value_row(key, quantity, where, ref, project, unit, tol_rel, reason_ok, reason_bad, quick_tol,
               digits=4) -> Row:
    """A numeric row: "agrees" within ``tol_rel`` of the paper, else "disagrees"; the reason for the
    verdict reached (or the other one where only one is given)."""
    ok = abs(project - ref) <= tol_rel * abs(ref)
    reason = (reason_ok if ok else reason_bad) or reason_ok or reason_bad
    return Row(key, quantity, where, _num(ref, 3), _num(project, digits), project, unit, _rel(project, ref),
               "agrees" if ok else "disagrees", reason, quick_tol)


#: Natural frequencies and angles agree within this (the paper prints one decimal, ~1 %, of rounded inputs).
NATURAL_TOL = 0.02
#: Frequencies of minima agree within this (the paper reads them off plotted surfaces with flat valleys).
MINIMUM_TOL = 0.05
#: Experimental energies agree within this (the paper calls its model 'in good accordance').
EXPERIMENT_TOL = 0.15
#: "about 0.6 W": a peak power within this relative distance agrees.
POWER_TOL = 0.2
#: A threshold within this distance of the paper's 36° agrees (its fits are through four points).
THRESHOLD_TOL_DEG = 3.0
#: "roughly constant": (max − min) / mean below this.
FLAT_TOL = 0.1


def _slightly_above(w: float, w_rs: float) -> bool:
    """'slightly above ω_rs': above it, and nearer to it than 10 % of it."""
    return w_rs < w < 1.1 * w_rs


def table(problem: Problem, r: dict) -> list[Row]:
    """Every number the paper reports (sections III, IV) with the project's value and a verdict."""
    rows: list[Row] = []
    tuned = math.radians(paper("tuned_offset_deg"))
    a, b = (r["pea"][k] for k in FIG2_STIFFNESSES)          # k_p = 6 and the caption's 4.5
    sea = r["sea"]
    implied = {
        "theta": problem.Mgl_Nm * math.sin(tuned) / (math.radians(paper("theta_nl_deg")) - tuned),
        "rs": natural.k_p_for_system_resonance(problem, paper("omega_rs"), tuned),
        "rl": natural.k_p_for_link_resonance(problem, paper("omega_rl"), tuned),
        "rs_exp": natural.k_p_for_system_resonance(problem, paper("omega_rs_exp"), tuned),
        "a_exp": natural.k_s_for_antiresonance(problem, paper("omega_a_exp"), 0.0),
    }
    r["implied"] = implied
    tol = NATURAL_TOL
    nat_reason = "eq. ({eq}) with Table I and k_p = {kp:g}; within 2 % (the paper rounds to 0.1)"
    rows.append(_value_row("theta_nl", "θ_nl for θ_o = 10°, eq. (7)", PAPER["theta_nl_deg"].where,
                           paper("theta_nl_deg"), a["theta_nl_deg"], "deg", tol,
                           nat_reason.format(eq=7, kp=a["k_p"]), "", 1e-9))
    rows.append(_value_row("theta_nl_caption", "θ_nl with the caption's k_p = 4.5", "Fig. 2 caption",
                           paper("theta_nl_deg"), b["theta_nl_deg"], "deg", tol, "",
                           f"the caption's k_p = {b['k_p']:g} gives {b['theta_nl_deg']:.2f}°; 17.3° implies "
                           f"k_p = {implied['theta']:.2f} N·m/rad: the caption contradicts its own numbers", 1e-9))
    rows[-1].verdict = "paper inconsistent"
    rows.append(_value_row("omega_rs", "ω_rs,PEA at 10°, eq. (5)", PAPER["omega_rs"].where, paper("omega_rs"),
                           a["omega_rs"], "rad/s", tol, nat_reason.format(eq=5, kp=a["k_p"]) +
                           f" (J_m of the DCX 35 L; implies k_p = {implied['rs']:.2f})", "", 1e-9))
    rows.append(_value_row("omega_rl", "ω_rl,PEA at 10°, eq. (6)", PAPER["omega_rl"].where, paper("omega_rl"),
                           a["omega_rl"], "rad/s", tol, nat_reason.format(eq=6, kp=a["k_p"]) +
                           f" (implies k_p = {implied['rl']:.2f})", "", 1e-9))
    for key, name in (("omega_rs", "ω_rs,PEA"), ("omega_rl", "ω_rl,PEA")):
        row = _value_row(f"{key}_caption", f"{name} with the caption's k_p = 4.5", "Fig. 2 caption",
                         paper(key), b[key], "rad/s", tol, "", "", 1e-9)
        row.verdict = "paper inconsistent"
        row.reason = f"k_p = {b['k_p']:g} gives {b[key]:.3f} rad/s; the paper's value fits k_p = 6"
        rows.append(row)
    # peak mechanical power at the resonances, tuned offset
    for key, line in (("peak_power_rs_W", "rs"), ("peak_power_rl_W", "rl")):
        ref = paper(key)
        proj = a["peak_power_at"][line]
        o_min, p_min = a["peak_power_line_min"][line]
        motor = a["motor_power_at"][line]
        alt = b["peak_power_at"][line]
        rows.append(Row(key, f"peak mech. power at ω_{line},PEA (10°)", PAPER[key].where, _num(ref),
                        _num(proj), proj, "W", _rel(proj, ref),
                        "agrees" if abs(proj / ref - 1) <= POWER_TOL else "disagrees",
                        f"P_mech = T_g q̇ at the gearbox output (docs/model.md); least along the ω_{line} line "
                        f"{p_min:.3g} W at {o_min:g}°; k_p = 4.5: {alt:.3g} W; motor shaft T_m θ̇_m: "
                        f"{motor:.3g} W; the paper ('about') does not define its power", 1e-3 * proj))
    pm = a["peak_power_local_minima"]
    mm = a["motor_power_local_minima"]
    rows.append(Row("peak_power_minimum", "PEA peak-power minimum 'slightly above ω_rs' (10°)", "III-A",
                    f"> {_num(paper('omega_rs'))}", ", ".join(_num(w, 4) for w in pm) or "none",
                    pm[0] if pm else None, "rad/s", "—",
                    "agrees" if any(_slightly_above(w, a["omega_rs"]) for w in pm) else
                    "partly" if any(_slightly_above(w, a["omega_rs"]) for w in mm) else "disagrees",
                    f"gearbox-output power has its only minimum at {', '.join(f'{w:.2f}' for w in pm)} rad/s, near "
                    f"ω_rl = {a['omega_rl']:.2f}; the motor-shaft power T_m θ̇_m has it at "
                    f"{', '.join(f'{w:.2f}' for w in mm)} rad/s, slightly above ω_rs = {a['omega_rs']:.2f}, "
                    "as the paper says ('the torque of the motor is minimal')", 0.05))
    w_mech = a["argmin"]["energy_mech_J"][0]
    ov = {v["label"]: v for v in r["optima_variants"]}
    visc, free = ov["no viscous friction (ν_l1 = ν_l2 = 0)"], ov["no friction at all"]
    step = _scan_freqs(settings(r["quick"]))[1] - _scan_freqs(settings(r["quick"]))[0]
    rows.append(_value_row("mech_energy_opt", "mech. energy optimum (10°)", PAPER["mech_energy_opt"].where,
                           paper("mech_energy_opt"), w_mech, "rad/s", MINIMUM_TOL,
                           "", f"below ω_rl = {a['omega_rl']:.2f} for the paper's reason (speed-proportional "
                           f"friction), by {a['omega_rl'] - w_mech:.2f} rad/s, not "
                           f"{paper('omega_rl') - paper('mech_energy_opt'):.1f}: without viscous friction "
                           f"{optimum_text(visc, 'mech', step)}, without any friction "
                           f"{optimum_text(free, 'mech', step)} (ω_rl = {free['omega_rl']:.3f}); k_p = 4.5: "
                           f"{b['argmin']['energy_mech_J'][0]:.2f} rad/s", 0.03))
    if rows[-1].verdict == "disagrees" and w_mech < a["omega_rl"]:  # the paper's explanation holds
        rows[-1].verdict = "partly"
    w_el, e_el = a["argmin"]["energy_elec_J"]
    rows.append(_value_row("elec_energy_opt", "elec. energy optimum (10°)", PAPER["elec_energy_opt"].where,
                           paper("elec_energy_opt"), w_el, "rad/s", MINIMUM_TOL, "",
                           f"{e_el:.3f} J at {w_el:.2f} rad/s, closer to ω_rs = {a['omega_rs']:.2f} than to the "
                           f"paper's 7.0; it moves up with less speed-proportional loss (no viscous friction "
                           f"{optimum_text(visc, 'elec', step)}, ν_m = 0 "
                           f"{optimum_text(ov['ν_m = 0 (I_nl = 0)'], 'elec', step)} rad/s); k_p = 4.5: "
                           f"{b['argmin']['energy_elec_J'][0]:.2f} rad/s, {b['argmin']['energy_elec_J'][1]:.3f} J", 0.03))
    between = a["omega_rs"] <= w_el <= a["omega_rl"] and b["omega_rs"] <= b["argmin"]["energy_elec_J"][0] <= b["omega_rl"]
    rows.append(Row("elec_between", "elec. optimum between ω_rs and ω_rl", "III-A",
                    f"{_num(paper('omega_rs'))} < ω < {_num(paper('omega_rl'))}",
                    f"{a['omega_rs']:.2f} < {w_el:.2f} < {a['omega_rl']:.2f}", w_el, "rad/s", "—",
                    "agrees" if between else "disagrees",
                    "holds for both k_p readings" if between else "does not hold", 0.03))
    # SEA
    mins = sea["minima"]["peak_mech_power_W"]
    lo_w, hi_w = float(mins.min()), float(mins.max())
    wa = sea["minima_omega_a"]
    inside = paper("sea_power_min_range")[0] <= lo_w and hi_w <= paper("sea_power_min_range")[1]
    rows.append(Row("sea_power_min", "SEA peak-power minimum over 0–25°", PAPER["sea_power_min_range"].where,
                    "7.1–7.3", f"{lo_w:.2f}–{hi_w:.2f}", hi_w - lo_w, "rad/s", "—",
                    "agrees" if inside else "disagrees",
                    f"minimum at {mins[0]:.2f} (0°) … {mins[-1]:.2f} (25°) rad/s, ω_a,SEA (eq. 12) "
                    f"{wa[0]:.2f} … {wa[-1]:.2f}: the minimum bends less than ω_a, as the paper says "
                    f"(spread {hi_w - lo_w:.2f} against {wa.max() - wa.min():.2f} rad/s); the paper's range "
                    "also matches ω_a itself", 0.05))
    rows.append(_value_row("omega_a_fig3", "ω_a,SEA at 0°, eq. (12) (Fig. 3's white line)", "III-B",
                           paper("sea_power_min_range")[1], sea["omega_a0"], "rad/s", tol,
                           "eq. (12) with k_s = 4 and Table I; within 2 %", "", 1e-9))
    weak = sea["weak_minima"]
    found = {k: v for k, v in weak.items() if v}
    names = {"peak_mech_power_W": "peak mech. power", "energy_mech_J": "mech. energy", "energy_elec_J": "elec. energy",
             "current_rms_A": "rms current", "current_peak_A": "peak current", "motor_power_W": "motor-shaft power"}
    has = [names[k] for k in names if weak.get(k)]
    lacks = [names[k] for k in names if not weak.get(k)]
    rows.append(Row("sea_weak_min", "SEA weaker minimum near ω_r1 (0°)", PAPER["sea_weak_min"].where,
                    _num(paper("sea_weak_min")),
                    "; ".join(f"{names[k]} {', '.join(f'{w:.2f}' for w in v)}" for k, v in found.items()) or "none",
                    found.get("current_rms_A", [None])[0], "rad/s", "—",
                    "partly" if found else "disagrees",
                    f"ω_r1 = {sea['omega_r1']:.2f} rad/s (two-inertia model; printed eq. 11: "
                    f"{sea['omega_r_printed'][0]:.2f}). Local minima over {sea['weak_window'][0]:.2f}–"
                    f"{sea['weak_window'][1]:.2f} rad/s: in {', '.join(has) or 'nothing'}; none in "
                    f"{', '.join(lacks) or '—'}. The paper's minimum is in a peak-power plot; here only the "
                    "motor-side quantities have one", 0.05))
    rows.append(_value_row("omega_a_exp", "ω_a,SEA 'theoretical' (section IV)", PAPER["omega_a_exp"].where,
                           paper("omega_a_exp"), sea["omega_a0"], "rad/s", tol,
                           f"eq. (12) gives {sea['omega_a0']:.3f} (the paper's own Fig. 3 value 7.3); 7.4 would "
                           f"need k_s = {implied['a_exp']:.2f} N·m/rad", "", 1e-9))
    rows.append(Row("omega_rs_exp", "ω_rs,PEA = 5.6 (section IV)", PAPER["omega_rs_exp"].where,
                    _num(paper("omega_rs_exp")), f"{b['omega_rs']:.3f} (k_p 4.5), {a['omega_rs']:.3f} (k_p 6)",
                    b["omega_rs"], "rad/s", _rel(b["omega_rs"], paper("omega_rs_exp")),
                    "agrees" if abs(b["omega_rs"] / paper("omega_rs_exp") - 1) <= tol else "disagrees",
                    f"eq. (5) with the caption's k_p = 4.5 (within 2 %); 5.6 implies k_p = {implied['rs_exp']:.2f} "
                    "N·m/rad — outside the 0.3–2.3 N·m/rad the paper gives for its PEA springs", 1e-9))
    # experiment
    e = r["experiment"]
    for key in ("exp_pea_a", "exp_pea_b"):
        o, w, ref = paper(key)
        proj = e["points"][(key, b["k_p"])]
        alt = e["points"][(key, a["k_p"])]
        rows.append(_value_row(key, f"PEA experiment, {w:g} rad/s, {o:g}° (tuned for 10°)", PAPER[key].where,
                               ref, proj, "J", EXPERIMENT_TOL,
                               f"model with k_p = 4.5 (θ_nl {b['theta_nl_deg']:.2f}°) within 15 % (the paper: "
                               f"'in good accordance'); k_p = 6: {alt:.3f} J", "", 1e-9))
    o, w, ref = paper("exp_sea")
    proj = e["points"]["exp_sea"]
    rev = e["points"]["exp_sea_reversal"]
    lo_e, hi_e = (proj, proj + rev) if problem.sea_reversal == "paper" else (proj - rev, proj)
    rows.append(_value_row("exp_sea", f"SEA experiment, {w:g} rad/s, {o:g}°", PAPER["exp_sea"].where, ref, proj,
                           "J", EXPERIMENT_TOL, "",
                           f"the paper reading gives {lo_e:.3f} J ({(lo_e - ref) / ref:+.0%}), below the sum of its "
                           f"own losses; the quasi_static reading adds {rev:.3f} J for the link's reversals, "
                           f"{hi_e:.3f} J ({(hi_e - ref) / ref:+.0%}) (docs/model.md, 'Reversals of the link')"
                           + ("; the measurement lies between the two" if lo_e < ref < hi_e else ""), 1e-9))
    pea_min = _grid_min(e["pea"][b["k_p"]], e["offsets_deg"], e["freqs"])
    sea_min = _grid_min(e["sea"], e["offsets_deg"], e["freqs"])
    rows.append(_value_row("exp_pea_min", "PEA minimum on the experimental grid", PAPER["exp_pea_min_J"].where,
                           paper("exp_pea_min_J"), pea_min[0], "J", EXPERIMENT_TOL,
                           f"model minimum at {pea_min[2]:g} rad/s, {pea_min[1]:g}° (k_p = 4.5); the experiment "
                           f"has its minima at {paper('exp_pea_a')[1]:g} rad/s, {paper('exp_pea_a')[0]:g}° and "
                           f"{paper('exp_pea_b')[1]:g} rad/s, {paper('exp_pea_b')[0]:g}°", "", 1e-9))
    rows.append(_value_row("exp_sea_min", "SEA minimum on the experimental grid", PAPER["exp_sea_min_J"].where,
                           paper("exp_sea_min_J"), sea_min[0], "J", EXPERIMENT_TOL, "",
                           f"model minimum at {sea_min[2]:g} rad/s, {sea_min[1]:g}° (the experiment: "
                           f"{paper('exp_sea')[1]:g} rad/s, {paper('exp_sea')[0]:g}°); the SEA < PEA ordering "
                           f"{'holds' if sea_min[0] < pea_min[0] else 'does not hold'}", 1e-9))
    # threshold
    f = r["offsets"]
    fixed = f["fixed"][a["k_p"]]
    thr = fixed["fit_crossing"].threshold_deg
    rows.append(Row("threshold", "PEA better than SEA above (Fig. 4, fits through 0/15/30/45°)",
                    PAPER["threshold_deg"].where, _num(paper("threshold_deg")), fixed["fit_crossing"].text(),
                    thr, "deg", "—" if thr is None else _rel(thr, paper("threshold_deg")), "disagrees",
                    f"(F) k_p = 6 at ω_rs, k_s = 4 at ω_a per offset, the paper's fits; fine curves "
                    f"{fixed['crossing'].text()}; k_p = 4.5: {f['fixed'][b['k_p']]['fit_crossing'].text()}. "
                    "See the sensitivity section", 0.5))
    if thr is not None and abs(thr - paper("threshold_deg")) <= THRESHOLD_TOL_DEG:
        rows[-1].verdict, rows[-1].reason = "agrees", f"within {THRESHOLD_TOL_DEG:g}°; " + rows[-1].reason
    for freq in FIG4_FREQS:
        rc = f["rules"][freq]["crossing"]
        oc = f["optimal"][freq]["crossing"]
        rows.append(Row(f"threshold_{freq:g}", f"threshold, task at {freq:g} rad/s: rules / optimal",
                        "III-C (frequency not given)", _num(paper("threshold_deg")), f"{rc.text()} / {oc.text()}",
                        oc.threshold_deg, "deg", "—" if oc.threshold_deg is None else
                        _rel(oc.threshold_deg, paper("threshold_deg")),
                        "agrees" if oc.threshold_deg is not None and abs(oc.threshold_deg - paper("threshold_deg"))
                        <= THRESHOLD_TOL_DEG else "disagrees",
                        "(R) k_p at ω_rs with eq. (7), k_s at ω_a, for this task; (O) design() for both. "
                        "The threshold depends strongly on the task frequency (figure below)", 1.0))
    t = r["threshold_freq"]
    rows.append(Row("threshold_freq36", "task frequency that gives 36°: rules / optimal", "(derived)",
                    "—", f"{_num(t['rule_freq_for_target'])} / {_num(t['optimal_freq_for_target'])}",
                    t["optimal_freq_for_target"], "rad/s", "—", "derived",
                    "the paper states no frequency for Fig. 4; a 36° threshold is what the model gives at "
                    "this task frequency", 0.15))
    # PEA roughly constant 0–45° (the fit offsets), SEA rises
    e_p = fixed["pea"]
    o = f["offsets_deg"]
    sel = o <= paper("fit_offsets_deg")[-1]
    spread = float((e_p[sel].max() - e_p[sel].min()) / e_p[sel].mean())
    rows.append(Row("pea_flat", "PEA (tuned) roughly constant over 0–45°", "V", "roughly constant",
                    f"±{spread / 2:.1%}", spread, "", "—", "agrees" if spread < FLAT_TOL else "disagrees",
                    f"(F) k_p = 6: {e_p[sel].max():.3f}–{e_p[sel].min():.3f} J; the SEA rises from "
                    f"{fixed['sea'][0]:.3f} to {fixed['sea'][sel][-1]:.3f} J", 0.01))
    lo, hi = paper("pea_stiffness_range_exp")
    rows.append(Row("pea_springs", "PEA spring range of the experiment", PAPER["pea_stiffness_range_exp"].where,
                    f"{lo:g}–{hi:g}", f"{b['k_p']:g} and {a['k_p']:g} (Figs. 2, 6)", None, "N·m/rad", "—",
                    "paper inconsistent" if not any(lo <= k <= hi for k in (a["k_p"], b["k_p"], implied["rs_exp"]))
                    else "agrees",
                    f"the stiffness of Fig. 2 ({b['k_p']:g} or {a['k_p']:g}) and the {paper('omega_rs_exp'):g} rad/s "
                    f"of section IV (k_p = {implied['rs_exp']:.2f}) against the PEA range the paper gives", None))
    return rows


# --- run ----------------------------------------------------------------------------------------------------

@dataclass
class Reproduction:
    settings: Settings
    rows: list
    results: dict = field(repr=False)
    timings: dict = field(default_factory=dict)
    figures: dict = field(default_factory=dict)

    @property
    def quotes(self) -> dict:
        """The paper's values the figures mark: tuned offset, threshold, quoted experimental points."""
        return {"tuned_offset_deg": paper("tuned_offset_deg"), "threshold_deg": paper("threshold_deg"),
                "pea": [paper("exp_pea_a"), paper("exp_pea_b")], "sea": [paper("exp_sea")]}


def _stderr_progress(message: str) -> None:
    print(message, file=sys.stderr, flush=True)


def compute(problem=None, quick: bool = False, progress=None, with_map: bool = True) -> Reproduction:
    """Every computation of the report (no files)."""
    problem = load_problem(problem)
    s = settings(quick)
    t0 = time.perf_counter()
    timings = {}

    def say(message):
        if progress:
            progress(f"[{time.perf_counter() - t0:6.1f} s] {message}")

    def timed(name, fn, *args):
        t = time.perf_counter()
        out = fn(*args)
        timings[name] = time.perf_counter() - t
        return out

    every = {v.key: v for v in variants(problem)}
    base = {reading: every["base" if reading == TABLE_READING else reading] for reading in READINGS}
    problem = base[TABLE_READING].sea
    # the PEA has no series spring: its studies are the same in both readings
    results = {"pea": {}, "problem": problem, "quick": quick, "readings": {}}
    for k_p in FIG2_STIFFNESSES:
        say(f"Fig. 2: PEA k_p = {k_p:g} N·m/rad")
        results["pea"][k_p] = timed(f"fig2_{k_p:g}", pea_study, problem, k_p, s)
    results["optima_variants"] = timed("optima_variants", optima_variants, problem, s)
    for reading, v in base.items():
        say(f"{reading} reading: Fig. 3, SEA k_s = {paper('k_s_fig3'):g} N·m/rad")
        r = results["readings"][reading] = {"problem": v.sea}
        r["sea"] = timed(f"fig3 {reading}", sea_study, v.sea, paper("k_s_fig3"), s)
        say(f"{reading} reading: Fig. 4, offsets")
        r["offsets"] = timed(f"fig4 {reading}", offsets_study, v, s, say)
        r["threshold_freq"] = timed(f"threshold_freq {reading}", threshold_against_frequency, v, s, say)
        r["experiment"] = timed(f"experiment {reading}", experiment_study, v.sea)
        r["sea_optima"] = timed(f"sea_optima {reading}", sea_optima, v)
        if with_map:
            r["map"] = timed(f"map {reading}", map_study, v.sea, s, say)
    results.update(results["readings"][TABLE_READING])
    say("sensitivity of the threshold")
    results["sensitivity"] = timed("sensitivity", sensitivity_study, problem, s, say)
    rows = table(problem, results)
    for row, other in zip(rows, table(base[READINGS[1]].sea, reading_view(results, READINGS[1]))):
        assert row.key == other.key
        row.other = other
    timings["total"] = time.perf_counter() - t0
    say("computed")
    return Reproduction(s, rows, results, timings)


def reading_view(results: dict, reading: str) -> dict:
    """compute()'s results with the parts that depend on the reading taken from ``reading``'s."""
    return {**results, **results["readings"][reading]}


def run(out_dir="reports", problem=None, quick: bool = False, progress=_stderr_progress) -> Reproduction:
    """Compute everything and write the figures, reproduction.md and reproduction.json to ``out_dir``."""
    out = Path(out_dir)
    if out.exists() and not out.is_dir():
        raise SpringOptError(f"{out} exists and is not a folder")
    out.mkdir(parents=True, exist_ok=True)
    t0 = time.perf_counter()
    rep = compute(problem, quick, progress)
    from . import plots

    if progress:
        progress("writing figures")
    rep.figures = plots.reproduction_figures(rep, out)
    rep.timings["wall"] = time.perf_counter() - t0
    (out / "reproduction.json").write_text(json.dumps(to_json(rep), indent=1, allow_nan=False) + "\n",
                                           encoding="utf-8")
    (out / "reproduction.md").write_text(markdown(rep), encoding="utf-8")
    if progress:
        progress(f"written to {out}: reproduction.md, reproduction.json, {len(rep.figures)} figures "
                 f"({rep.timings['wall']:.0f} s)")
    return rep


def to_json(rep: Reproduction) -> dict:
    def clean(v):
        return None if isinstance(v, float) and not math.isfinite(v) else v

    def clean_row(row: Row, keys=None):
        return {k: clean(v) for k, v in asdict(row).items() if k != "other" and (keys is None or k in keys)}

    # the other reading's row: what differs from the table's (the rest is the same row)
    rows = [{**clean_row(row), "other": clean_row(row.other, ("project", "value", "difference", "verdict", "reason"))
             if row.other else None} for row in rep.rows]
    sens = [{"key": row["key"], **{k: c.threshold_deg for k, c in row.items() if isinstance(c, Comparison)}}
            for row in rep.results["sensitivity"]["rows"]]
    return {"mode": "quick" if rep.settings.quick else "full",
            "model": {"sea_reversal": TABLE_READING, "other": READINGS[1]}, "rows": rows, "sensitivity": sens,
            "timings_s": {k: round(v, 1) for k, v in rep.timings.items()}}


# --- Markdown -----------------------------------------------------------------------------------------------

def _md_escape(text: str) -> str:
    return str(text).replace("|", "\\|")


def _sensitivity_columns() -> list[tuple[str, str]]:
    cols = [("fixed_fit", "(F) fits 0/15/30/45°"), ("fixed_curve", "(F) fine curves")]
    cols += [(f"rules_{f:g}", f"(R) rules, {f:g} rad/s") for f in FIG4_FREQS]
    return cols + [(f"optimal_{f:g}", f"(O) optimal, {f:g} rad/s") for f in FIG4_FREQS]


def _frequency_span(t: dict, kind: str) -> str:
    """'PEA better at every offset up to a rad/s, SEA up to 90° from b rad/s' of threshold_against_frequency."""
    lo, hi = t[f"{kind}_pea_everywhere_up_to"], t[f"{kind}_sea_everywhere_from"]
    freqs = t["optimal_freqs" if kind == "optimal" else "rule_freqs"]
    parts = [f"PEA better at every offset up to {lo:g} rad/s" if lo is not None else
             f"a threshold above 0° from {freqs[0]:g} rad/s"]
    parts.append(f"SEA better up to 90° from {hi:g} rad/s" if hi is not None else
                 f"a threshold below 90° up to {freqs[-1]:g} rad/s")
    return ", ".join(parts)


def _sensitivity_table(sens: dict, s: Settings) -> list[str]:
    cols = _sensitivity_columns()
    lines = ["| variant | " + " | ".join(c[1] for c in cols) + " | (F) E_PEA, E_SEA at 0° [J] |",
             "|---|" + "---:|" * len(cols) + "---:|"]
    base = sens["rows"][0]
    for row in sens["rows"]:
        cells = []
        for key, _ in cols:
            c = row.get(key)
            if c is None:
                cells.append("(full run)")
                continue
            text = c.text()
            b = base.get(key)
            if row is not base and b is not None and c.threshold_deg is not None and b.threshold_deg is not None:
                text += f" ({c.threshold_deg - b.threshold_deg:+.1f})"
            cells.append(text)
        e0 = row["fixed_at_0"]
        lines.append(f"| {_md_escape(row['label'])} | " + " | ".join(cells) + f" | {e0[0]:.3f}, {e0[1]:.3f} |")
    return lines


def _verdict_counts(rows) -> dict:
    counts = {}
    for row in rows:
        counts[row.verdict] = counts.get(row.verdict, 0) + 1
    return counts


def _map_text(c: Comparison) -> str:
    """Where the PEA is better than the SEA at one map frequency."""
    return f"above {c.text()}" if c.regime == "crossing" else c.text().replace("none: ", "")


def _other_cell(row: Row) -> str:
    """The table's cell for the other reading: 'same', or its number, difference and (if it changes) verdict."""
    o = row.other
    if o is None:
        return "—"
    if (o.project, o.verdict) == (row.project, row.verdict):
        return "same"
    return o.project + ("" if o.difference == "—" else f" ({o.difference})") + \
        ("" if o.verdict == row.verdict else f", *{o.verdict}*")


def _readings_summary(rep: Reproduction) -> list[str]:
    """The conclusions that depend on the reading, side by side."""
    rr = rep.results["readings"]
    k_p = FIG2_STIFFNESSES[0]
    lines = ["## The two readings side by side", "",
             "| | " + " | ".join(f"`{x}`" for x in READINGS) + " |", "|---|" + "---:|" * len(READINGS)]

    def line(label, fn):
        lines.append(f"| {label} | " + " | ".join(fn(rr[x]) for x in READINGS) + " |")

    line("PEA better above: (F) the paper's procedure, fits", lambda d: d["offsets"]["fixed"][k_p]["fit_crossing"].text())
    for f in FIG4_FREQS:
        line(f"PEA better above: (O) optimal designs, {f:g} rad/s",
             lambda d, f=f: d["offsets"]["optimal"][f]["crossing"].text())
        line(f"PEA better above: (R) the paper's rules, {f:g} rad/s",
             lambda d, f=f: d["offsets"]["rules"][f]["crossing"].text())
    line("task frequency of a 36° threshold: rules / optimal [rad/s]",
         lambda d: f"{_num(d['threshold_freq']['rule_freq_for_target'])} / "
                   f"{_num(d['threshold_freq']['optimal_freq_for_target'])}")
    o, w, ref = paper("exp_sea")
    line(f"SEA k_s = 4 at {w:g} rad/s, {o:g}° (measured {ref:g} J)", lambda d: f"{d['experiment']['points']['exp_sea']:.3f} J")
    for f in FIG4_FREQS:
        line(f"optimal SEA at {f:g} rad/s, 0/15/30/45°: k_s [N·m/rad], E [J]",
             lambda d, f=f: "; ".join(f"{k:.2f}, {e:.3f}" for k, e in d["sea_optima"][f]))
    if all("map" in d for d in rr.values()):
        for f in FIG4_FREQS:
            line(f"map at {f:g} rad/s: PEA better than SEA", lambda d, f=f: next(
                (_map_text(c) for fm, c in map_boundary(d["map"]) if abs(fm - f) < 1e-9), "—"))
    lines += ["", f"The paper: {paper('threshold_deg'):g}° (it gives no task frequency for Fig. 4). The PEA "
              "is the same in both readings (no series spring); the SEA's energy includes its reversal energy in "
              "`quasi_static` (metric `energy_reversal_J`).", ""]
    return lines


def markdown(rep: Reproduction) -> str:
    r, s = rep.results, rep.settings
    a, b = (r["pea"][k] for k in FIG2_STIFFNESSES)
    sea = r["sea"]
    fig = {k: Path(v).name for k, v in rep.figures.items()}
    other = READINGS[1]
    rr = r["readings"]
    counts = _verdict_counts(rep.rows)
    sens = r["sensitivity"]
    wit = sens["what_it_takes"]
    cu = sens["copper"]
    rows_by_key = {row["key"]: row for row in sens["rows"]}
    t = r["threshold_freq"]
    L = []
    L += ["# Reproduction of Beckerle et al., sections III and IV", "",
          "Generated by `spring-opt reproduce" + (" --quick" if s.quick else "") +
          f"` (spring_opt.reproduce) in {rep.timings.get('wall', rep.timings['total']):.0f} s"
          f" ({'quick: coarse grids' if s.quick else 'full run'}). Every project number below is computed "
          f"by that command from the problem `{r['problem'].name}`"
          + (" (Table I plus the maxon DCX 35 L, docs/model.md)" if r["problem"].name == "beckerle2017" else "")
          + "; only the paper's quoted values are typed in. Nothing was tuned to match.", "",
          f"Two readings of the SEA's link reversals (docs/model.md, 'Reversals of the link'): "
          f"**`{TABLE_READING}`**, the printed approximation, from which the paper's own numbers come, and in "
          "which an SEA's energy is not the sum of its own losses (near antiresonance it falls below them); "
          "and **`quasi_static`**, this model's "
          "default, in which the gearbox output makes the spring's Coulomb step at each reversal of the link "
          f"and pays for it. The table is in `{TABLE_READING}`, with `{other}` beside every number ('same' "
          "where the reading does not change it: the PEA has no series spring, and peak powers and natural "
          "frequencies do not depend on it); the figures with an SEA are drawn in both.", "",
          f"Verdicts (`{TABLE_READING}`): " + ", ".join(f"{n} {v}" for v, n in sorted(counts.items())) +
          f". In `{other}`: " + ", ".join(f"{n} {v}" for v, n in sorted(
              _verdict_counts([row.other or row for row in rep.rows]).items())) + ".", ""]
    L += _readings_summary(rep)
    L += ["## Every number the paper reports", "",
          f"| # | quantity | where | paper | model, `{TABLE_READING}` | model, `{other}` | unit | difference | "
          "verdict | reason |", "|---|---|---|---|---|---|---|---|---|---|"]
    for i, row in enumerate(rep.rows, 1):
        L.append(f"| {i} | {_md_escape(row.quantity)} | {_md_escape(row.where)} | {_md_escape(row.paper)} | "
                 f"{_md_escape(row.project)} | {_md_escape(_other_cell(row))} | {row.unit} | "
                 f"{_md_escape(row.difference)} | **{row.verdict}** | {_md_escape(row.reason)} |")
    differ = [(i, row) for i, row in enumerate(rep.rows, 1) if row.other and row.other.reason != row.reason]
    if differ:
        L += ["", f"The reasons in `{other}`, where they differ:", ""]
        L += [f"- {i} ({row.quantity}): {row.other.reason}" for i, row in differ]
    L += ["", f"Tolerances: natural frequencies and angles {NATURAL_TOL:.0%} (the paper rounds to 0.1), "
          f"frequencies of minima {MINIMUM_TOL:.0%}, the experiment {EXPERIMENT_TOL:.0%} (the paper calls its model "
          f"'in good accordance'), peak powers {POWER_TOL:.0%} ('about'), thresholds {THRESHOLD_TOL_DEG:g}°, "
          f"'roughly constant' a spread below {FLAT_TOL:.0%}.", ""]
    # Fig. 2
    L += ["## Fig. 2: PEA, and the two readings of its caption", "",
          f"The caption says k_p = {paper('k_p_caption'):g} N·m/rad. The figure's θ_nl = 17.3°, "
          f"ω_rs,PEA = 6.0 and ω_rl,PEA = 8.1 rad/s imply k_p = {r['implied']['theta']:.2f}, "
          f"{r['implied']['rs']:.2f} and {r['implied']['rl']:.2f} N·m/rad (eqs. 7, 5, 6 inverted); the "
          f"experimental ω_rs,PEA = 5.6 rad/s implies {r['implied']['rs_exp']:.2f}. Both are drawn:", ""]
    for p in (a, b):
        key = f"fig2_{p['k_p']:g}"
        L += [f"![Fig. 2, k_p = {p['k_p']:g}]({fig.get(key, '')})", "",
              f"k_p = {p['k_p']:g} N·m/rad, θ_nl = {p['theta_nl_deg']:.2f}° (eq. 7 for 10°): ω_rs = "
              f"{p['omega_rs']:.3f}, ω_rl = {p['omega_rl']:.3f} rad/s. At 10°: electrical energy least at "
              f"{p['argmin']['energy_elec_J'][0]:.2f} rad/s ({p['argmin']['energy_elec_J'][1]:.3f} J), mechanical "
              f"energy at {p['argmin']['energy_mech_J'][0]:.2f} rad/s; peak mechanical power (gearbox output) "
              f"{p['peak_power_at']['rs']:.2f} W at ω_rs and {p['peak_power_at']['rl']:.2f} W at ω_rl, local "
              f"minimum at {', '.join(f'{w:.2f}' for w in p['peak_power_local_minima']) or 'none'} rad/s; "
              f"motor-shaft power T_m θ̇_m {p['motor_power_at']['rs']:.2f} W at ω_rs, "
              f"{p['motor_power_at']['rl']:.2f} W at ω_rl, minimum at "
              f"{', '.join(f'{w:.2f}' for w in p['motor_power_local_minima']) or 'none'} rad/s.", ""]
    L += ["Energy optima over frequency at 10° (k_p = 6) with the speed-proportional losses removed, the "
          "paper's explanation of its 7.9 rad/s:", "", "| model | mech. energy optimum | elec. energy optimum | ω_rl,PEA |",
          "|---|---:|---:|---:|"]
    step = _scan_freqs(s)[1] - _scan_freqs(s)[0]
    L += [f"| {v['label']} | {optimum_text(v, 'mech', step)} | {optimum_text(v, 'elec', step)} | {v['omega_rl']:.3f} |"
          for v in r["optima_variants"]]
    L += ["", "The paper's peak powers (0.6 W at ω_rs, 2.8 W at ω_rl) are not reproduced by either definition; "
          "its description of the minimum ('slightly above ω_rs, since the torque of the motor is minimal') fits "
          "the motor-shaft power, whose minimum sits there, and not the gearbox-output power docs/model.md defines, "
          "whose minimum sits near ω_rl.", ""]
    # Fig. 3
    weak = sea["weak_minima"]
    L += ["## Fig. 3: SEA", ""]
    L += [f"![Fig. 3, {x} reading]({fig.get(f'fig3_{x}', '')})" for x in READINGS]
    L += ["", f"k_s = {sea['k_s']:g} N·m/rad: ω_r1 = {sea['omega_r1']:.3f}, ω_r2 = {sea['omega_r2']:.3f} rad/s "
          f"(two-inertia model; the printed eq. 11 gives {sea['omega_r_printed'][0]:.3f} and "
          f"{sea['omega_r_printed'][1]:.3f}), ω_a = {sea['omega_a0']:.3f} rad/s at 0°. Minima near ω_a "
          "(the peak power is the same in both readings: the reversal move has no duration):", "",
          "| offset [deg] | ω_a,SEA | peak-power min | " +
          " | ".join(f"{q} min, `{x}`" for q in ("mech-energy", "elec-energy") for x in READINGS) + " |",
          "|---:|---:|---:|" + "---:|" * 2 * len(READINGS)]
    for i, o in enumerate(sea["minima_offsets_deg"]):
        if o in (0.0, 5.0, 10.0, 15.0, 20.0, 25.0):
            L.append(f"| {o:g} | {sea['minima_omega_a'][i]:.3f} | {sea['minima']['peak_mech_power_W'][i]:.3f} | " +
                     " | ".join(f"{rr[x]['sea']['minima'][q][i]:.3f}" for q in ("energy_mech_J", "energy_elec_J")
                                for x in READINGS) + " |")
    L += ["", f"The paper's 'less distinct minimum around zero offset and 3.7 rad/s' near ω_r1: searched "
          f"{sea['weak_window'][0]:.2f}–{sea['weak_window'][1]:.2f} rad/s at 0° for local minima (prominence "
          "above 0.2 % of the value, to skip sampling ripples of peak values):", ""]
    for key in weak:
        L.append(f"- {key}: " + "; ".join(
            f"`{x}` " + (', '.join(f'{w:.3f} rad/s' for w in rr[x]['sea']['weak_minima'][key]) or 'none')
            for x in READINGS))
    have = {x: tuple(k for k, v in rr[x]["sea"]["weak_minima"].items() if v) for x in READINGS}
    where = [("In both readings", have[TABLE_READING])] if len(set(have.values())) == 1 else \
        [(f"In `{x}`", have[x]) for x in READINGS]
    L += [""] + [f"{w}, near ω_r1 this model has a minimum in {', '.join(h) or 'nothing'} and none in "
                 f"{', '.join(k for k in weak if k not in h) or 'nothing'}." for w, h in where]
    L += ["The paper's weaker peak-power minimum is not in the gearbox-output power P_mech = T_g q̇ of "
          "docs/model.md; the motor-side quantities, whose resonance ω_r1 is, show it.", ""]
    # Fig. 4
    L += ["## Fig. 4: electrical energy against offset, and the threshold", "",
          f"![Fig. 4]({fig.get('fig4', '')})", "",
          "The paper gives no task frequency for Fig. 4. Three interpretations:", "",
          "- **(F)** the paper's procedure as printed: the Fig. 2 PEA (k_p = 6, and 4.5) run at its ω_rs,PEA(θ_o) "
          "with θ_nl by eq. (7) for each offset, and the Fig. 3 SEA (k_s = 4) at its ω_a,SEA(θ_o); each at its "
          "own frequency;",
          f"- **(R)** one task at {' and '.join(f'{x:g}' for x in FIG4_FREQS)} rad/s, both springs sized by the "
          "paper's rules (k_p at ω_rs with eq. 7, k_s at ω_a);",
          "- **(O)** the same tasks with both actuators truly optimal (`design`), which the paper does not have.", "",
          "Each in both readings of the link reversals (the figure: one row each).", "",
          "| interpretation | link reversals | E_PEA at 0/15/30/45° [J] | E_SEA at 0/15/30/45° [J] | fits cross at | "
          "curves cross at |", "|---|---|---|---|---|---|"]
    for x in READINGS:
        f4 = rr[x]["offsets"]
        for label, d in ([(f"(F) k_p = {k:g}, k_s = 4", f4["fixed"][k]) for k in FIG2_STIFFNESSES]
                         + [(f"(R) {fq:g} rad/s", f4["rules"][fq]) for fq in FIG4_FREQS]
                         + [(f"(O) {fq:g} rad/s", f4["optimal"][fq]) for fq in FIG4_FREQS]):
            fp, fs = d["points"]
            L.append(f"| {label} | `{x}` | {', '.join(f'{v:.3f}' for v in fp)} | {', '.join(f'{v:.3f}' for v in fs)} | "
                     f"{d['fit_crossing'].text()} | {d['crossing'].text()} |")
    L += ["", f"![threshold against frequency]({fig.get('threshold_freq', '')})", "",
          "The threshold against the task frequency ((R) and (O)):", ""]
    for x in READINGS:
        tx = rr[x]["threshold_freq"]
        L.append(f"- `{x}`: optimal designs: {_frequency_span(tx, 'optimal')}; rules: {_frequency_span(tx, 'rule')}. "
                 f"The paper's 36° is reached at {_num(tx['rule_freq_for_target'])} rad/s with the rules and at "
                 f"{_num(tx['optimal_freq_for_target'])} rad/s with the optimal designs.")
    L.append("")
    # sensitivity
    L += ["## What moves the threshold", "",
          "Each row changes one assumption (a `Problem.replace` copy, or a different metric) of the "
          f"`{TABLE_READING}` reading, the table's; the row `{other}` is the other reading of the link "
          "reversals. The default problem is not changed. Differences to the base row in brackets [deg].", ""]
    L += _sensitivity_table(sens, s)
    L += ["", f"![sensitivity]({fig.get('sensitivity', '')})"]
    def shift(key, col="fixed_fit"):
        c, b_ = rows_by_key[key][col].threshold_deg, rows_by_key["base"][col].threshold_deg
        return None if c is None or b_ is None else c - b_

    def fmt_shift(key, col="fixed_fit"):
        d = shift(key, col)
        return "—" if d is None else f"{d:+.1f}°"

    L += ["", "Reading (F), the paper's procedure:", "",
          f"- **Motor constant k_t/√R**: R × 2 {fmt_shift('R_x2')}, R × 4 {fmt_shift('R_x4')}, "
          f"R × 0.5 {fmt_shift('R_x0.5')}. The SEA must hold the static torque with current: its copper loss grows "
          f"from {cu['sea'][0]:.3f} J at {cu['offsets_deg'][0]:g}° to {cu['sea'][1]:.3f} J at "
          f"{cu['offsets_deg'][1]:g}° ({(cu['sea'][1] - cu['sea'][0]) / (cu['sea_energy'][1] - cu['sea_energy'][0]):.0%} "
          f"of its energy's growth), the PEA's stays {cu['pea'][0]:.3f}–{cu['pea'][1]:.3f} J (its spring holds it).",
          f"- **Friction**: doubling it {fmt_shift('friction_x2')}; no viscous friction {fmt_shift('viscous_0')}, "
          f"no Coulomb friction {fmt_shift('coulomb_0')}, T_c,l2 = 0 {fmt_shift('T_c_l2_0')}.",
          f"- **Gearbox efficiency** η_tr = 1: {fmt_shift('eta_1')}. **Regeneration** off: {fmt_shift('noregen')}. "
          f"**ν_m = 0**: {fmt_shift('nu_m_0')}.",
          f"- **J_l1 as printed in eq. (9)**: {fmt_shift('printed_eq9')}. At antiresonance the motor hardly "
          "moves, so the motor-side inertia barely matters; the printed placement needs no model change: it is "
          "exactly the SEA with J_m + J_l1/n and J_l1 → 0.",
          f"- **The reading of the link reversals** (docs/model.md, 'Reversals of the link' and departure 5): "
          f"`{TABLE_READING}`, the printed approximation, leaves out the work the gearbox output does to make the "
          "spring's Coulomb step at each reversal of the link, and its SEA's energy near antiresonance falls "
          "below the sum of its own losses; "
          f"`quasi_static`, the default, books it. With it the SEA costs {wit['quasi_static']['reversal_J']:.3f} J "
          f"more at 36° and the threshold moves {fmt_shift(other)} ((O) at "
          + ", ".join(f"{f:g} rad/s {fmt_shift(other, f'optimal_{f:g}')}" for f in FIG4_FREQS) + ").",
          f"- **Rules against optimum** at the same task: see the (R) and (O) columns; the optimal PEA is nearly "
          "independent of offset (its spring compensates gravity), the optimal SEA rises with offset.", ""]
    L += ["What it would take to get 36°:", ""]
    for x in READINGS:
        w, tx = wit[x], rr[x]["threshold_freq"]
        if w["r_factor"] is not None:
            L.append(f"- (F), `{x}`: a winding resistance {w['r_factor']:.2f} × the DCX 35 L's, i.e. a motor "
                     f"constant k_t/√R {w['k_m_factor']:.2f} × the value used (docs/model.md: the motor data are "
                     "secondary sources, the paper prints none).")
        gap = w["sea_gap_J"]
        L.append(f"- (F), `{x}`: at 36° the SEA uses {w['e_sea_J']:.3f} J and the PEA {w['e_pea_J']:.3f} J; "
                 + (f"the SEA would need {gap:.3f} J more, {gap / w['reversal_J']:.1f} × the reversal energy of "
                    f"`quasi_static` there ({w['reversal_J']:.3f} J)." if gap > 0 else
                    f"the SEA costs {-gap:.3f} J more already."))
        L.append(f"- (R), (O), `{x}`: a task frequency of {_num(tx['rule_freq_for_target'])} / "
                 f"{_num(tx['optimal_freq_for_target'])} rad/s (the paper names none).")
    columns = dict(_sensitivity_columns())
    near = []
    for row in sens["rows"]:
        for key, value in row.items():
            if isinstance(value, Comparison) and value.threshold_deg is not None \
                    and abs(value.threshold_deg - paper("threshold_deg")) <= 5.0:
                near.append(f"{row['label']}, {columns[key]}: {value.threshold_deg:.1f}°")
    L += [f"- Within 5° of 36° anywhere in the table: " + ("; ".join(near) or "none") + ".", ""]
    ranked = sorted((r_ for r_ in sens["rows"] if r_["key"] != "base" and shift(r_["key"]) is not None),
                    key=lambda r_: -abs(shift(r_["key"])))
    if ranked:
        L += ["Ranked by how far they move (F): " + "; ".join(f"{r_['label']} {fmt_shift(r_['key'])}" for r_ in ranked)
              + ". Across (R) and (O), the task frequency of Fig. 4, which the paper does not state, moves the "
              f"threshold from 0° to beyond 90° (`{TABLE_READING}`, optimal designs: {_frequency_span(t, 'optimal')}; "
              f"rules: {_frequency_span(t, 'rule')}).", ""]
    # experiment
    L += ["## Figs. 6 and 7: the experimental grid", "", f"![Figs. 6 and 7]({fig.get('experiment', '')})", "",
          f"The paper does not print its grid; the model is evaluated at offsets "
          f"{', '.join(f'{o:g}' for o in EXPERIMENT_OFFSETS_DEG)}° and {', '.join(f'{w:g}' for w in EXPERIMENT_FREQS)} "
          f"rad/s, PEA tuned for 10° (k_p = 4.5, θ_nl = {b['theta_nl_deg']:.2f}°; and k_p = 6), SEA k_s = 4 in "
          f"both readings (`{TABLE_READING}` solid, `{other}` dashed). Markers: the experimental values the paper "
          "quotes.", ""]
    ex = {x: rr[x]["experiment"] for x in READINGS}
    below = [f"{ex[other]['freqs'][j]:g} rad/s, {ex[other]['offsets_deg'][i]:g}°"
             for i, j in np.argwhere(ex[other]["sea"] < ex[TABLE_READING]["sea"])]
    L += [f"The SEA's reversal energy is not always positive: `{other}` uses less than `{TABLE_READING}` at "
          f"{'; '.join(below)}: there the paper's own term c_s T_c,l2 ∫ sign(θ̇) d(load)/dt is positive and "
          "larger than the reversal's friction (docs/model.md)." if below else f"`{other}` uses more than `{TABLE_READING}` everywhere "
          "on this grid.", ""]
    # map
    m = r.get("map")
    if m is not None:
        src = ("`sweep.topology_map` (docs/map.md)" if m["source"] == "sweep" else
               "a small map of `design()` calls over a coarse grid (sweep.py was not available)")
        L += ["## Topology-selection map", ""] + [f"![map, {x} reading]({fig.get(f'map_{x}', '')})" for x in READINGS]
        L += ["", f"Optimal PEA, SEA and rigid actuator on every cell, from {src}, offsets "
              f"{m['offsets_deg'][0]:g}–{m['offsets_deg'][-1]:g}° × {m['freqs'][0]:g}–{m['freqs'][-1]:g} rad/s, "
              "amplitude 15°, in both readings of the link reversals. Where optimal PEA and SEA cross, per "
              "frequency (consecutive frequencies with the same answers merged):", "",
              "| ω [rad/s] | " + " | ".join(f"PEA better than SEA, `{x}`" for x in READINGS) + " |",
              "|---|" + "---|" * len(READINGS)]
        groups = []
        for f, *cs in zip(m["freqs"], *[[c for _, c in map_boundary(rr[x]["map"])] for x in READINGS]):
            texts = [_map_text(c) for c in cs]
            if groups and groups[-1][2] == texts and all(c.regime != "crossing" for c in cs):
                groups[-1][1] = f
            else:
                groups.append([f, f, texts])
        L += [f"| {lo:g}{'' if lo == hi else f'–{hi:g}'} | " + " | ".join(texts) + " |" for lo, hi, texts in groups]
        L.append("")
    L += ["## Other inconsistencies of the paper", "",
          f"- ω_a,SEA = 7.4 rad/s in section IV; eq. (12) gives {sea['omega_a0']:.3f} (as the paper's own Fig. 3).",
          f"- The printed eq. (11) coefficients mix gear-ratio factors: ω_r1, ω_r2 = {sea['omega_r_printed'][0]:.3f}, "
          f"{sea['omega_r_printed'][1]:.3f} rad/s against {sea['omega_r1']:.3f}, {sea['omega_r2']:.3f} "
          "(docs/model.md, departure 2).",
          "- The electrical optimum 'between ω_rs and ω_rl' (III-A) and 'below system resonance' (III-C, IV-B) "
          "cannot both hold.", ""]
    L += ["## Runtime", "", "| part | s |", "|---|---:|"]
    L += [f"| {k} | {v:.1f} |" for k, v in rep.timings.items()]
    L.append("")
    return "\n".join(L)
