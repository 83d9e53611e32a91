"""The rows of the verdict table, in its order, as specs (rows.py), and ``table``, the loop that turns
them into rows. A row added to the paper's comparison is one entry here.
"""

from __future__ import annotations

from .data import EXPERIMENT_TOL, FIG4_FREQS, FLAT_TOL, MINIMUM_TOL, NATURAL_TOL, PAPER, POWER_TOL, THRESHOLD_TOL_DEG, paper
from .grid import grid_min
from .rows import Cells, Facts, Row, Statement, Value, num, optimum_text, rel


def _natural(eq: int):
    return lambda f: f"eq. ({eq}) with Table I and k_p = {f.a['k_p']:g}; within 2 % (the paper rounds to 0.1)"


def _inconsistent(f: Facts, verdict: str) -> str:
    return "paper inconsistent"


def _caption_reason(key: str):
    return lambda f: f"k_p = {f.b['k_p']:g} gives {f.b[key]:.3f} rad/s; the paper's value fits k_p = 6"


NATURAL = (
    Value("theta_nl", "θ_nl for θ_o = 10°, eq. (7)", "theta_nl_deg", lambda f: f.a["theta_nl_deg"], "deg",
          NATURAL_TOL, _natural(7)),
    Value("theta_nl_caption", "θ_nl with the caption's k_p = 4.5", "theta_nl_deg", lambda f: f.b["theta_nl_deg"],
          "deg", NATURAL_TOL, lambda f: f"the caption's k_p = {f.b['k_p']:g} gives {f.b['theta_nl_deg']:.2f}°; 17.3° "
          f"implies k_p = {f.implied['theta']:.2f} N·m/rad: the caption contradicts its own numbers",
          where="Fig. 2 caption", verdict=_inconsistent),
    Value("omega_rs", "ω_rs,PEA at 10°, eq. (5)", "omega_rs", lambda f: f.a["omega_rs"], "rad/s", NATURAL_TOL,
          lambda f: _natural(5)(f) + f" (J_m of the DCX 35 L; implies k_p = {f.implied['rs']:.2f})"),
    Value("omega_rl", "ω_rl,PEA at 10°, eq. (6)", "omega_rl", lambda f: f.a["omega_rl"], "rad/s", NATURAL_TOL,
          lambda f: _natural(6)(f) + f" (implies k_p = {f.implied['rl']:.2f})"),
) + tuple(
    Value(f"{key}_caption", f"{name} with the caption's k_p = 4.5", key, lambda f, key=key: f.b[key], "rad/s",
          NATURAL_TOL, _caption_reason(key), where="Fig. 2 caption", verdict=_inconsistent)
    for key, name in (("omega_rs", "ω_rs,PEA"), ("omega_rl", "ω_rl,PEA")))


def _peak_power(line: str):
    """Peak mechanical power at ω_{line},PEA at the tuned offset."""
    def cells(f: Facts) -> Cells:
        ref, proj = paper(f"peak_power_{line}_W"), f.a["peak_power_at"][line]
        o_min, p_min = f.a["peak_power_line_min"][line]
        return Cells(num(ref), num(proj), proj, rel(proj, ref),
                     "agrees" if abs(proj / ref - 1) <= POWER_TOL else "disagrees",
                     f"P_mech = T_g q̇ at the gearbox output (docs/model.md); least along the ω_{line} line "
                     f"{p_min:.3g} W at {o_min:g}°; k_p = 4.5: {f.b['peak_power_at'][line]:.3g} W; motor shaft "
                     f"T_m θ̇_m: {f.a['motor_power_at'][line]:.3g} W; the paper ('about') does not define its power")
    return cells


def _slightly_above(w: float, w_rs: float) -> bool:
    """'slightly above ω_rs': above it, and nearer to it than 10 % of it."""
    return w_rs < w < 1.1 * w_rs


def _peak_power_minimum(f: Facts) -> Cells:
    pm, mm, a = f.a["peak_power_local_minima"], f.a["motor_power_local_minima"], f.a
    return Cells(f"> {num(paper('omega_rs'))}", ", ".join(num(w, 4) for w in pm) or "none", pm[0] if pm else None,
                 "—", "agrees" if any(_slightly_above(w, a["omega_rs"]) for w in pm) else
                 "partly" if any(_slightly_above(w, a["omega_rs"]) for w in mm) else "disagrees",
                 f"gearbox-output power has its only minimum at {', '.join(f'{w:.2f}' for w in pm)} rad/s, near "
                 f"ω_rl = {a['omega_rl']:.2f}; the motor-shaft power T_m θ̇_m has it at "
                 f"{', '.join(f'{w:.2f}' for w in mm)} rad/s, slightly above ω_rs = {a['omega_rs']:.2f}, "
                 "as the paper says ('the torque of the motor is minimal')")


def _mech_reason(f: Facts) -> str:
    a, w = f.a, f.a["argmin"]["energy_mech_J"][0]
    return (f"below ω_rl = {a['omega_rl']:.2f} for the paper's reason (speed-proportional "
            f"friction), by {a['omega_rl'] - w:.2f} rad/s, not "
            f"{paper('omega_rl') - paper('mech_energy_opt'):.1f}: without viscous friction "
            f"{optimum_text(f.visc, 'mech', f.step)}, without any friction "
            f"{optimum_text(f.free, 'mech', f.step)} (ω_rl = {f.free['omega_rl']:.3f}); k_p = 4.5: "
            f"{f.b['argmin']['energy_mech_J'][0]:.2f} rad/s")


def _mech_verdict(f: Facts, verdict: str) -> str:
    """Below ω_rl, the paper's explanation holds: partly."""
    return "partly" if verdict == "disagrees" and f.a["argmin"]["energy_mech_J"][0] < f.a["omega_rl"] else verdict


def _elec_reason(f: Facts) -> str:
    w, e = f.a["argmin"]["energy_elec_J"]
    b = f.b["argmin"]["energy_elec_J"]
    return (f"{e:.3f} J at {w:.2f} rad/s, closer to ω_rs = {f.a['omega_rs']:.2f} than to the "
            f"paper's 7.0; it moves up with less speed-proportional loss (no viscous friction "
            f"{optimum_text(f.visc, 'elec', f.step)}, ν_m = 0 "
            f"{optimum_text(f.optima['ν_m = 0 (I_nl = 0)'], 'elec', f.step)} rad/s); k_p = 4.5: "
            f"{b[0]:.2f} rad/s, {b[1]:.3f} J")


def _elec_between(f: Facts) -> Cells:
    a, b, w = f.a, f.b, f.a["argmin"]["energy_elec_J"][0]
    between = a["omega_rs"] <= w <= a["omega_rl"] and b["omega_rs"] <= b["argmin"]["energy_elec_J"][0] <= b["omega_rl"]
    return Cells(f"{num(paper('omega_rs'))} < ω < {num(paper('omega_rl'))}",
                 f"{a['omega_rs']:.2f} < {w:.2f} < {a['omega_rl']:.2f}", w, "—", "agrees" if between else "disagrees",
                 "holds for both k_p readings" if between else "does not hold")


FIG2 = tuple(
    Statement(f"peak_power_{line}_W", f"peak mech. power at ω_{line},PEA (10°)", PAPER[f"peak_power_{line}_W"].where,
              "W", _peak_power(line), quick_tol=lambda value: 1e-3 * value)
    for line in ("rs", "rl")) + (
    Statement("peak_power_minimum", "PEA peak-power minimum 'slightly above ω_rs' (10°)", "III-A", "rad/s",
              _peak_power_minimum, 0.05),
    Value("mech_energy_opt", "mech. energy optimum (10°)", "mech_energy_opt",
          lambda f: f.a["argmin"]["energy_mech_J"][0], "rad/s", MINIMUM_TOL, _mech_reason, 0.03,
          verdict=_mech_verdict),
    Value("elec_energy_opt", "elec. energy optimum (10°)", "elec_energy_opt",
          lambda f: f.a["argmin"]["energy_elec_J"][0], "rad/s", MINIMUM_TOL, _elec_reason, 0.03),
    Statement("elec_between", "elec. optimum between ω_rs and ω_rl", "III-A", "rad/s", _elec_between, 0.03),
)


def _sea_power_min(f: Facts) -> Cells:
    mins, wa = f.sea["minima"]["peak_mech_power_W"], f.sea["minima_omega_a"]
    lo, hi = float(mins.min()), float(mins.max())
    inside = paper("sea_power_min_range")[0] <= lo and hi <= paper("sea_power_min_range")[1]
    return Cells("7.1–7.3", f"{lo:.2f}–{hi:.2f}", hi - lo, "—", "agrees" if inside else "disagrees",
                 f"minimum at {mins[0]:.2f} (0°) … {mins[-1]:.2f} (25°) rad/s, ω_a,SEA (eq. 12) "
                 f"{wa[0]:.2f} … {wa[-1]:.2f}: the minimum bends less than ω_a, as the paper says "
                 f"(spread {hi - lo:.2f} against {wa.max() - wa.min():.2f} rad/s); the paper's range "
                 "also matches ω_a itself")


#: The quantities searched for the SEA's weaker minimum, as the table names them.
WEAK_NAMES = {"peak_mech_power_W": "peak mech. power", "energy_mech_J": "mech. energy", "energy_elec_J": "elec. energy",
              "current_rms_A": "rms current", "current_peak_A": "peak current", "motor_power_W": "motor-shaft power"}


def _sea_weak_min(f: Facts) -> Cells:
    sea, weak = f.sea, f.sea["weak_minima"]
    found = {k: v for k, v in weak.items() if v}
    has = [WEAK_NAMES[k] for k in WEAK_NAMES if weak.get(k)]
    lacks = [WEAK_NAMES[k] for k in WEAK_NAMES if not weak.get(k)]
    return Cells(num(paper("sea_weak_min")),
                 "; ".join(f"{WEAK_NAMES[k]} {', '.join(f'{w:.2f}' for w in v)}" for k, v in found.items()) or "none",
                 found.get("current_rms_A", [None])[0], "—", "partly" if found else "disagrees",
                 f"ω_r1 = {sea['omega_r1']:.2f} rad/s (two-inertia model; printed eq. 11: "
                 f"{sea['omega_r_printed'][0]:.2f}). Local minima over {sea['weak_window'][0]:.2f}–"
                 f"{sea['weak_window'][1]:.2f} rad/s: in {', '.join(has) or 'nothing'}; none in "
                 f"{', '.join(lacks) or '—'}. The paper's minimum is in a peak-power plot; here only the "
                 "motor-side quantities have one")


def _omega_rs_exp(f: Facts) -> Cells:
    ref, b = paper("omega_rs_exp"), f.b["omega_rs"]
    return Cells(num(ref), f"{b:.3f} (k_p 4.5), {f.a['omega_rs']:.3f} (k_p 6)", b, rel(b, ref),
                 "agrees" if abs(b / ref - 1) <= NATURAL_TOL else "disagrees",
                 f"eq. (5) with the caption's k_p = 4.5 (within 2 %); 5.6 implies k_p = {f.implied['rs_exp']:.2f} "
                 "N·m/rad — outside the 0.3–2.3 N·m/rad the paper gives for its PEA springs")


FIG3 = (
    Statement("sea_power_min", "SEA peak-power minimum over 0–25°", PAPER["sea_power_min_range"].where, "rad/s",
              _sea_power_min, 0.05),
    Value("omega_a_fig3", "ω_a,SEA at 0°, eq. (12) (Fig. 3's white line)", "sea_power_min_range",
          lambda f: f.sea["omega_a0"], "rad/s", NATURAL_TOL,
          lambda f: "eq. (12) with k_s = 4 and Table I; within 2 %", index=1, where="III-B"),
    Statement("sea_weak_min", "SEA weaker minimum near ω_r1 (0°)", PAPER["sea_weak_min"].where, "rad/s",
              _sea_weak_min, 0.05),
    Value("omega_a_exp", "ω_a,SEA 'theoretical' (section IV)", "omega_a_exp", lambda f: f.sea["omega_a0"], "rad/s",
          NATURAL_TOL, lambda f: f"eq. (12) gives {f.sea['omega_a0']:.3f} (the paper's own Fig. 3 value 7.3); 7.4 "
          f"would need k_s = {f.implied['a_exp']:.2f} N·m/rad"),
    Statement("omega_rs_exp", "ω_rs,PEA = 5.6 (section IV)", PAPER["omega_rs_exp"].where, "rad/s", _omega_rs_exp,
              1e-9),
)


def _exp_pea(key: str) -> Value:
    o, w, _ = paper(key)
    return Value(key, f"PEA experiment, {w:g} rad/s, {o:g}° (tuned for 10°)", key,
                 lambda f: f.experiment["points"][(key, f.b["k_p"])], "J", EXPERIMENT_TOL,
                 lambda f: f"model with k_p = 4.5 (θ_nl {f.b['theta_nl_deg']:.2f}°) within 15 % (the paper: "
                           f"'in good accordance'); k_p = 6: {f.experiment['points'][(key, f.a['k_p'])]:.3f} J",
                 index=2)


def _exp_sea_reason(f: Facts) -> str:
    ref = paper("exp_sea")[2]
    proj, rev = f.experiment["points"]["exp_sea"], f.experiment["points"]["exp_sea_reversal"]
    lo, hi = (proj, proj + rev) if f.problem.sea_reversal == "paper" else (proj - rev, proj)
    return (f"the paper reading gives {lo:.3f} J ({(lo - ref) / ref:+.0%}), below the sum of its "
            f"own losses; the quasi_static reading adds {rev:.3f} J for the link's reversals, "
            f"{hi:.3f} J ({(hi - ref) / ref:+.0%}) (docs/model.md, 'Reversals of the link')"
            + ("; the measurement lies between the two" if lo < ref < hi else ""))


def _exp_min(f: Facts, pea: bool) -> tuple:
    e = f.experiment
    return grid_min(e["pea"][f.b["k_p"]] if pea else e["sea"], e["offsets_deg"], e["freqs"])


def _exp_pea_min_reason(f: Facts) -> str:
    m = _exp_min(f, True)
    return (f"model minimum at {m[2]:g} rad/s, {m[1]:g}° (k_p = 4.5); the experiment "
            f"has its minima at {paper('exp_pea_a')[1]:g} rad/s, {paper('exp_pea_a')[0]:g}° and "
            f"{paper('exp_pea_b')[1]:g} rad/s, {paper('exp_pea_b')[0]:g}°")


def _exp_sea_min_reason(f: Facts) -> str:
    m = _exp_min(f, False)
    return (f"model minimum at {m[2]:g} rad/s, {m[1]:g}° (the experiment: "
            f"{paper('exp_sea')[1]:g} rad/s, {paper('exp_sea')[0]:g}°); the SEA < PEA ordering "
            f"{'holds' if m[0] < _exp_min(f, True)[0] else 'does not hold'}")


EXPERIMENT = (_exp_pea("exp_pea_a"), _exp_pea("exp_pea_b"), Value(
    "exp_sea", f"SEA experiment, {paper('exp_sea')[1]:g} rad/s, {paper('exp_sea')[0]:g}°", "exp_sea",
    lambda f: f.experiment["points"]["exp_sea"], "J", EXPERIMENT_TOL, _exp_sea_reason, index=2),
    Value("exp_pea_min", "PEA minimum on the experimental grid", "exp_pea_min_J", lambda f: _exp_min(f, True)[0],
          "J", EXPERIMENT_TOL, _exp_pea_min_reason),
    Value("exp_sea_min", "SEA minimum on the experimental grid", "exp_sea_min_J", lambda f: _exp_min(f, False)[0],
          "J", EXPERIMENT_TOL, _exp_sea_min_reason),
)


def _threshold(f: Facts) -> Cells:
    fixed, ref = f.fixed, paper("threshold_deg")
    thr = fixed["fit_crossing"].threshold_deg
    reason = (f"(F) k_p = 6 at ω_rs, k_s = 4 at ω_a per offset, the paper's fits; fine curves "
              f"{fixed['crossing'].text()}; k_p = 4.5: {f.offsets['fixed'][f.b['k_p']]['fit_crossing'].text()}. "
              "See the sensitivity section")
    agrees = thr is not None and abs(thr - ref) <= THRESHOLD_TOL_DEG
    return Cells(num(ref), fixed["fit_crossing"].text(), thr, "—" if thr is None else rel(thr, ref),
                 "agrees" if agrees else "disagrees",
                 f"within {THRESHOLD_TOL_DEG:g}°; " + reason if agrees else reason)


def _threshold_at(freq: float):
    def cells(f: Facts) -> Cells:
        rc, oc = f.offsets["rules"][freq]["crossing"], f.offsets["optimal"][freq]["crossing"]
        ref = paper("threshold_deg")
        thr = oc.threshold_deg
        return Cells(num(ref), f"{rc.text()} / {oc.text()}", thr, "—" if thr is None else rel(thr, ref),
                     "agrees" if thr is not None and abs(thr - ref) <= THRESHOLD_TOL_DEG else "disagrees",
                     "(R) k_p at ω_rs with eq. (7), k_s at ω_a, for this task; (O) design() for both. "
                     "The threshold depends strongly on the task frequency (figure below)")
    return cells


def _threshold_freq36(f: Facts) -> Cells:
    t = f.threshold_freq
    return Cells("—", f"{num(t['rule_freq_for_target'])} / {num(t['optimal_freq_for_target'])}",
                 t["optimal_freq_for_target"], "—", "derived",
                 "the paper states no frequency for Fig. 4; a 36° threshold is what the model gives at "
                 "this task frequency")


def _pea_flat(f: Facts) -> Cells:
    """PEA roughly constant over the fit offsets (0–45°), the SEA rises."""
    e_p, o = f.fixed["pea"], f.offsets["offsets_deg"]
    sel = o <= paper("fit_offsets_deg")[-1]
    spread = float((e_p[sel].max() - e_p[sel].min()) / e_p[sel].mean())
    return Cells("roughly constant", f"±{spread / 2:.1%}", spread, "—", "agrees" if spread < FLAT_TOL else "disagrees",
                 f"(F) k_p = 6: {e_p[sel].max():.3f}–{e_p[sel].min():.3f} J; the SEA rises from "
                 f"{f.fixed['sea'][0]:.3f} to {f.fixed['sea'][sel][-1]:.3f} J")


def _pea_springs(f: Facts) -> Cells:
    lo, hi = paper("pea_stiffness_range_exp")
    a, b = f.a["k_p"], f.b["k_p"]
    inside = any(lo <= k <= hi for k in (a, b, f.implied["rs_exp"]))
    return Cells(f"{lo:g}–{hi:g}", f"{b:g} and {a:g} (Figs. 2, 6)", None, "—",
                 "agrees" if inside else "paper inconsistent",
                 f"the stiffness of Fig. 2 ({b:g} or {a:g}) and the {paper('omega_rs_exp'):g} rad/s "
                 f"of section IV (k_p = {f.implied['rs_exp']:.2f}) against the PEA range the paper gives")


THRESHOLD = (
    Statement("threshold", "PEA better than SEA above (Fig. 4, fits through 0/15/30/45°)",
              PAPER["threshold_deg"].where, "deg", _threshold, 0.5),
) + tuple(
    Statement(f"threshold_{freq:g}", f"threshold, task at {freq:g} rad/s: rules / optimal",
              "III-C (frequency not given)", "deg", _threshold_at(freq), 1.0) for freq in FIG4_FREQS) + (
    Statement("threshold_freq36", "task frequency that gives 36°: rules / optimal", "(derived)", "rad/s",
              _threshold_freq36, 0.15),
    Statement("pea_flat", "PEA (tuned) roughly constant over 0–45°", "V", "", _pea_flat, 0.01),
    Statement("pea_springs", "PEA spring range of the experiment", PAPER["pea_stiffness_range_exp"].where,
              "N·m/rad", _pea_springs),
)

#: Every row of the table, in its order.
SPECS = NATURAL + FIG2 + FIG3 + EXPERIMENT + THRESHOLD


def table(problem, r: dict) -> list[Row]:
    """Every number the paper reports (sections III, IV) with the project's value and a verdict, in the
    reading of ``problem`` and ``r`` (compute()'s results, or reading_view of them). Changes neither."""
    f = Facts.of(problem, r)
    return [spec.row(f) for spec in SPECS]
