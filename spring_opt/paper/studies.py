"""The studies of the paper's figures on fixed springs: Fig. 2 (PEA), Fig. 3 (SEA), the experimental
grid of Figs. 6/7, and the topology-selection map with its PEA/SEA boundary.

Each study takes a Problem and the run's Settings and returns a dict of arrays and numbers; nothing
here formats or draws. The threshold studies (Fig. 4, threshold against frequency) are in
``offsets.py``, the threshold's assumptions in ``assumptions.py``.
"""

from __future__ import annotations

import math
import warnings

import numpy as np

from ..errors import SolverWarning
from ..maps.threshold import Comparison, compare_curves
from ..maps.topology_map import topology_map
from ..model import natural
from ..model.problem import Problem
from .data import (
    EXPERIMENT_FREQS,
    EXPERIMENT_OFFSETS_DEG,
    FIG2_STIFFNESSES,
    FLAT_MINIMUM_REL,
    WEAK_MINIMUM_METRICS,
    Settings,
    paper,
)
from .grid import axis, local_minima, metrics_grid, motor_power_peak, pea_variables, refined_argmin, sea_variables


def curve_offsets(s: Settings, step: float) -> np.ndarray:
    """Offsets of the Fig. 4 curves, the paper's fit offsets always among them."""
    return np.union1d(axis(*s.curve_offsets, step), paper("fit_offsets_deg"))


def scan_freqs(s: Settings) -> np.ndarray:
    return axis(s.freq_range[0], s.freq_range[1] + 1.0, s.scan_freq_step)


def pea_study(problem: Problem, k_p: float, s: Settings) -> dict:
    """Fig. 2 for one stiffness: θ_nl by eq. (7) for the tuned offset, the three surfaces, the natural
    lines, and the frequency minima and line values at the tuned offset."""
    amp = math.radians(paper("amplitude_deg"))
    tuned = math.radians(paper("tuned_offset_deg"))
    theta_nl = natural.no_load_angle(problem, k_p, tuned)
    variables = pea_variables(k_p, theta_nl)
    offsets = axis(*paper("fig23_offsets_deg"), s.grid_offset_step_deg)
    freqs = axis(*s.freq_range, s.grid_freq_step)
    grid = metrics_grid(problem, freqs[None, :], np.radians(offsets)[:, None], variables, amp)
    w_rs = natural.pea_system_resonance(problem, k_p, tuned)
    w_rl = natural.pea_link_resonance(problem, k_p, tuned)
    scan = scan_freqs(s)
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
    scan = scan_freqs(s)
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


def sea_study(problem: Problem, k_s: float, s: Settings) -> dict:
    """Fig. 3: the three surfaces with ω_r1, ω_r2, ω_a; the peak-power and energy minima near the
    antiresonance against offset; and every minimum near ω_r1 at 0°."""
    amp = math.radians(paper("amplitude_deg"))
    variables = sea_variables(k_s)
    lo, hi = paper("fig23_offsets_deg")
    offsets = axis(lo, hi, s.grid_offset_step_deg)
    freqs = axis(*s.freq_range, s.grid_freq_step)
    grid = metrics_grid(problem, freqs[None, :], np.radians(offsets)[:, None], variables, amp)
    rad = np.radians(offsets)
    r12 = [natural.sea_resonances(problem, k_s, o) for o in rad]
    lines = {"offsets_deg": offsets,
             "omega_a": np.array([natural.sea_antiresonance(problem, k_s, o) for o in rad]),
             "omega_r1": np.array([r[0] for r in r12]), "omega_r2": np.array([r[1] for r in r12])}
    scan = scan_freqs(s)
    minima_offsets = np.unique(np.concatenate([axis(lo, hi, s.sea_offset_step_deg), [lo, 10.0, hi]]))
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
    printed = natural.sea_resonances_printed(problem, k_s, 0.0)
    if r1 is None:  # no gravity (Mgl = 0): the first mode is the rigid-body one, ω_r1 = 0
        r1, printed = 0.0, (0.0, printed[1])
    window = scan[(scan > r1 - 1.0) & (scan < r1 + 1.0)]
    if window.size < 3:  # ω_r1 below the scan: its lowest 2 rad/s
        window = scan[scan < scan[0] + 2.0]
    m = metrics_grid(problem, window, 0.0, variables, amp)
    weak = {key: local_minima(window, m[key]) for key in WEAK_MINIMUM_METRICS}
    weak["motor_power_W"] = local_minima(window, motor_power_peak(problem, window, 0.0, variables, amp))
    return {"k_s": k_s, "offsets_deg": offsets, "freqs": freqs, "grid": grid, "lines": lines,
            "omega_a0": natural.sea_antiresonance(problem, k_s, 0.0), "omega_r1": r1, "omega_r2": r2,
            "omega_r_printed": printed,
            "minima_offsets_deg": minima_offsets, "minima_omega_a": np.array(omega_a),
            "minima": {k: np.array(v) for k, v in near_a.items()},
            "weak_window": (float(window[0]), float(window[-1])), "weak_minima": weak}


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


def map_study(problem: Problem, s: Settings, progress) -> dict:
    """The topology-selection map (PEA, SEA, rigid) over 0–60° × the frequency range, by
    maps.topology_map."""
    offsets = axis(*s.map_offsets, s.map_offset_step_deg)
    freqs = axis(*s.freq_range, s.map_freq_step)
    progress(f"map: {offsets.size} × {freqs.size} cells with maps.topology_map")
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", SolverWarning)
        tmap = topology_map(np.radians(offsets), freqs, amplitudes_rad=(math.radians(paper("amplitude_deg")),),
                            topologies=("pea", "sea", "rigid"), objective="energy_elec", problem=problem, progress=False)
    return {"tmap": tmap, "offsets_deg": offsets, "freqs": freqs, "best": tmap.best[:, 0, :],
            "pea": tmap.values["pea"][:, 0, :], "sea": tmap.values["sea"][:, 0, :]}


def map_boundary(m: dict) -> list[tuple[float, Comparison]]:
    """Per map frequency, where optimal PEA and SEA cross over offset (the map's boundary)."""
    return [(float(f), compare_curves(m["offsets_deg"], m["pea"][:, j], m["sea"][:, j]))
            for j, f in enumerate(m["freqs"])]

