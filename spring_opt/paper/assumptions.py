"""What moves the PEA/SEA threshold: the paper's assumptions changed one at a time.

``variants`` lists them (each a ``Problem.replace`` copy, named, with the reason it is tried; the
default problem is never tuned), ``threshold_sensitivity`` runs the threshold of Fig. 4 under each, and
``what_it_takes`` says what would put the paper's procedure at its 36°. ("Sensitivity" elsewhere in
spring_opt means the off-design drift of sensitivity.py; here it is the threshold's assumptions.)
"""

from __future__ import annotations

import math

import numpy as np

from ..maps.threshold import compare_curves
from ..model.problem import SEA_REVERSALS, Problem
from .data import FIG2_STIFFNESSES, FIG4_FREQS, READINGS, TABLE_READING, Settings, paper
from .offsets import (
    Variant,
    copper_losses,
    fit_points,
    natural_frequency_energies,
    natural_frequency_metrics,
    optimal_offsets,
    quadratic_fit_crossing,
    rule_energies,
)
from .studies import curve_offsets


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


def threshold_sensitivity(problem: Problem, s: Settings, progress) -> dict:
    """The threshold under each variant by (F) fixed springs (fit as the paper, and fine curves),
    (R) rules at FIG4_FREQS and (O) optimal designs at FIG4_FREQS (all variants in a full run)."""
    offsets = curve_offsets(s, s.curve_offset_step_deg)
    fit_o = np.asarray(paper("fit_offsets_deg"))
    k_p, k_s = FIG2_STIFFNESSES[0], paper("k_s_fig3")
    rows = []
    every = variants(problem)
    for v in every:
        row = {"key": v.key, "label": v.label, "why": v.why}
        e_p, e_s = natural_frequency_energies(v.pea, v.sea, offsets, k_p, k_s, v.metric)
        row["fixed_fit"] = quadratic_fit_crossing(fit_o, *fit_points(offsets, e_p, e_s))[2]
        row["fixed_curve"] = compare_curves(offsets, e_p, e_s)
        row["fixed_at_0"] = (float(e_p[0]), float(e_s[0]))
        for freq in FIG4_FREQS:
            row[f"rules_{freq:g}"] = compare_curves(
                offsets, *rule_energies(v.pea, v.sea, freq, offsets, v.metric))
            if s.sensitivity_optimal or v.key in ("base",) + READINGS:  # the readings' are Fig. 4's (cached)
                progress(f"threshold assumptions: {v.key}, optimal designs at {freq:g} rad/s")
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
        e = natural_frequency_energies(pr, pr, offsets, k_p, k_s, "energy_elec_J")
        c = quadratic_fit_crossing(fit_o, *fit_points(offsets, *e))[2]
        return c.value_for_frequency_search(offsets[-1]) - target

    try:
        r_factor = brentq(threshold, 0.25, 16.0, xtol=1e-4)
    except ValueError:
        r_factor = None
    m_p, m_s, _, _ = natural_frequency_metrics(problem, problem, [target], k_p, k_s)
    reversal = natural_frequency_metrics(problem, problem.replace(sea_reversal="quasi_static"), [target],
                                          k_p, k_s)[1]["energy_reversal_J"]
    e_p, e_s = float(m_p["energy_elec_J"][0]), float(m_s["energy_elec_J"][0])
    return {"r_factor": r_factor, "k_m_factor": None if r_factor is None else 1 / math.sqrt(r_factor),
            "sea_gap_J": e_p - e_s, "reversal_J": float(reversal[0]), "e_pea_J": e_p, "e_sea_J": e_s}

