"""The PEA/SEA threshold studies of the paper: Fig. 4 (energy against offset, in the three readings of
its missing task frequency) and the threshold against the task frequency.

(F) fixed springs at their natural frequencies, (R) the paper's tuning rules for one task, (O) both
actuators optimal (threshold.optimal_energies). Every crossing is found by threshold.py's one routine
(``compare_curves`` on sampled curves, ``scan`` with Brent's method on the optimal designs). A
``Variant`` is the pair of problems and the metric one study is run on (``assumptions.py`` makes them).
"""

from __future__ import annotations

import functools
import math
import warnings
from dataclasses import dataclass

import numpy as np

from ..errors import SolverWarning
from ..maps.threshold import compare_curves, optimal_energies, scan
from ..model import natural
from ..model.period import FULL_LAYOUT
from ..model.problem import Problem
from ..model.trajectory import Trajectory
from ..optimise.design import design
from ..optimise.starts import tuning_rule_designs
from .data import FIG2_STIFFNESSES, FIG4_FREQS, RULE_THRESHOLD_FREQS, Settings, paper
from .grid import axis, metrics_grid, pea_variables, sea_variables
from .studies import curve_offsets


def natural_frequency_metrics(problem_pea: Problem, problem_sea: Problem, offsets_deg, k_p: float, k_s: float):
    """(F): the PEA k_p at ω_rs,PEA(θ_o) with θ_nl by eq. (7), the SEA k_s at ω_a,SEA(θ_o): (PEA metrics,
    SEA metrics, ω_rs, ω_a) over the offsets."""
    amp = math.radians(paper("amplitude_deg"))
    rad = np.radians(np.asarray(offsets_deg, float))
    w_p = np.array([natural.pea_system_resonance(problem_pea, k_p, o) for o in rad])
    theta = np.array([natural.no_load_angle(problem_pea, k_p, o) for o in rad])
    w_s = np.array([natural.sea_antiresonance(problem_sea, k_s, o) for o in rad])
    return (metrics_grid(problem_pea, w_p, rad, pea_variables(k_p, theta), amp),
            metrics_grid(problem_sea, w_s, rad, sea_variables(k_s), amp), w_p, w_s)


def natural_frequency_energies(problem_pea: Problem, problem_sea: Problem, offsets_deg, k_p: float, k_s: float,
                                metric: str) -> tuple[np.ndarray, np.ndarray]:
    """(F) energies (``metric``) of the PEA and the SEA."""
    m_p, m_s, _, _ = natural_frequency_metrics(problem_pea, problem_sea, offsets_deg, k_p, k_s)
    return m_p[metric], m_s[metric]


def copper_losses(problem: Problem, offsets_deg, k_p: float, k_s: float) -> dict:
    """(F): copper loss ∫R I² dt = R I_rms² T and net energy of PEA and SEA at the offsets."""
    m_p, m_s, w_p, w_s = natural_frequency_metrics(problem, problem, offsets_deg, k_p, k_s)
    return {"offsets_deg": np.asarray(offsets_deg, float),
            "pea": problem.R_ohm * m_p["current_rms_A"] ** 2 * 2 * np.pi / w_p, "pea_energy": m_p["energy_elec_J"],
            "sea": problem.R_ohm * m_s["current_rms_A"] ** 2 * 2 * np.pi / w_s, "sea_energy": m_s["energy_elec_J"]}


def rule_energies(problem_pea: Problem, problem_sea: Problem, freq: float, offsets_deg,
                   metric: str) -> tuple[np.ndarray, np.ndarray]:
    """(R): the paper's rules at one task frequency (starts.tuning_rule_designs), NaN where a rule asks
    for a non-positive stiffness."""
    amp = math.radians(paper("amplitude_deg"))
    pv, sv, ok_p, ok_s = [], [], [], []
    for o in np.radians(np.asarray(offsets_deg, float)):
        task = Trajectory.sinusoid(o, amp, freq)
        rp = tuning_rule_designs(task, problem_pea)["pea"]
        rs = tuning_rule_designs(task, problem_sea)["sea"]
        pv.append(rp.model_variables() if rp else FULL_LAYOUT.vector())
        sv.append(rs.model_variables() if rs else FULL_LAYOUT.vector(c_s=1.0))
        ok_p.append(rp is not None)
        ok_s.append(rs is not None)
    rad = np.radians(np.asarray(offsets_deg, float))
    pv, sv = np.array(pv).T, np.array(sv).T
    e_p = metrics_grid(problem_pea, freq, rad, FULL_LAYOUT.values(pv), amp)[metric]
    e_s = metrics_grid(problem_sea, freq, rad, FULL_LAYOUT.values(sv), amp)[metric]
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


@functools.cache
def _optimal_energies(variant: Variant, freq: float, offset_deg: float) -> tuple[float, float]:
    """(O): threshold.optimal_energies of the PEA and the SEA for one task (kept for the run)."""
    task = Trajectory.sinusoid(math.radians(offset_deg), math.radians(paper("amplitude_deg")), freq)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", SolverWarning)
        return optimal_energies(task, variant.pea, variant.objective, sea_problem=variant.sea)


def optimal_offsets(variant: Variant, freq: float, s: Settings, offsets=None) -> dict:
    """Optimal PEA and SEA over the offsets (threshold.scan: Brent's method on every sign change)."""
    offsets = curve_offsets(s, s.optimal_offset_step_deg) if offsets is None else np.asarray(offsets)
    pairs, crossing = scan(lambda o: _optimal_energies(variant, freq, o), offsets, s.optimal_xtol_deg)
    pairs = np.array(pairs)
    return {"offsets_deg": offsets, "pea": pairs[:, 0], "sea": pairs[:, 1], "crossing": crossing}


def sea_optima(variant: Variant, freqs=FIG4_FREQS) -> dict:
    """{ω: [(k_s, value)] at the paper's fit offsets}: design() of the SEA (the (O) curves' points, with
    their stiffness)."""
    amp = math.radians(paper("amplitude_deg"))
    out = {}
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", SolverWarning)
        for f in freqs:
            sea = [design(Trajectory.sinusoid(math.radians(o), amp, f), problem=variant.sea, topologies=("sea",),
                          objective=variant.objective).designs["sea"] for o in paper("fit_offsets_deg")]
            out[f] = [(float(d.design.k_s), float(d.fun)) for d in sea]
    return out


def fit_points(curve_offsets, e_pea, e_sea):
    """Values at the paper's fit offsets (0°, 15°, 30°, 45°), taken from curves that contain them."""
    idx = [int(np.argmin(np.abs(np.asarray(curve_offsets) - o))) for o in paper("fit_offsets_deg")]
    return np.asarray(e_pea)[idx], np.asarray(e_sea)[idx]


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


def offsets_study(base: Variant, s: Settings, progress) -> dict:
    """Fig. 4: (F) fixed springs at their natural frequencies, (R) the rules and (O) the optimal designs
    at FIG4_FREQS; points at the paper's fit offsets, fits, crossings; threshold against frequency."""
    offsets = curve_offsets(s, s.curve_offset_step_deg)
    fit_o = np.asarray(paper("fit_offsets_deg"))
    out = {"offsets_deg": offsets, "fit_offsets_deg": fit_o, "fixed": {}, "rules": {}, "optimal": {}}
    k_s = paper("k_s_fig3")
    for k_p in FIG2_STIFFNESSES:
        e_p, e_s = natural_frequency_energies(base.pea, base.sea, offsets, k_p, k_s, base.metric)
        fp, fs = fit_points(offsets, e_p, e_s)
        cp, cs, fit = quadratic_fit_crossing(fit_o, fp, fs)
        out["fixed"][k_p] = {"pea": e_p, "sea": e_s, "fit_pea": cp, "fit_sea": cs, "fit_crossing": fit,
                             "crossing": compare_curves(offsets, e_p, e_s), "points": (fp, fs)}
    for freq in FIG4_FREQS:
        e_p, e_s = rule_energies(base.pea, base.sea, freq, offsets, base.metric)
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
    offsets = curve_offsets(s, s.curve_offset_step_deg)
    rule_freqs = axis(*RULE_THRESHOLD_FREQS, s.rule_threshold_freq_step)
    rules = [compare_curves(offsets, *rule_energies(base.pea, base.sea, f, offsets, base.metric))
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
        pea = [f for f, c in zip(freqs, crossings, strict=True) if c.regime == "pea_everywhere"]
        sea = [f for f, c in zip(freqs, crossings, strict=True) if c.regime == "sea_everywhere"]
        return (float(max(pea)) if pea else None), (float(min(sea)) if sea else None)

    edges = {"rule": regime_edges(rule_freqs, rules), "optimal": regime_edges(s.threshold_freqs, optimal)}
    progress("threshold against frequency: the frequency of a 36° threshold (optimal designs)")
    return {**{f"{k}_pea_everywhere_up_to": v[0] for k, v in edges.items()},
            **{f"{k}_sea_everywhere_from": v[1] for k, v in edges.items()},
            "rule_freqs": rule_freqs, "rules": rules, "optimal_freqs": np.array(s.threshold_freqs), "optimal": optimal,
            "rule_freq_for_target": frequency_for(rule_freqs, rules),
            "optimal_freq_for_target": frequency_for(np.array(s.threshold_freqs), optimal,
                                                     None if s.quick else optimal_at)}

