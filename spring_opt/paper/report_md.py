"""The Markdown report of a reproduction (reproduction.md): the verdict table with both readings of the
SEA's link reversals, and a section per figure of the paper, each with the numbers behind it.

``markdown(rep)`` is the text, ``write_markdown(rep, path)`` writes it; every section is its own
function returning its lines, in the report's order (``SECTIONS``).
"""

from __future__ import annotations

from collections import Counter
from pathlib import Path

import numpy as np

from ..maps.threshold import Comparison
from .data import (
    EXPERIMENT_FREQS,
    EXPERIMENT_OFFSETS_DEG,
    EXPERIMENT_TOL,
    FIG2_STIFFNESSES,
    FIG4_FREQS,
    FLAT_TOL,
    MINIMUM_TOL,
    NATURAL_TOL,
    POWER_TOL,
    READINGS,
    TABLE_READING,
    THRESHOLD_TOL_DEG,
    Settings,
    paper,
)
from .reproduction import Reproduction
from .rows import Row, num, optimum_text
from .studies import map_boundary, scan_freqs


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
    return dict(Counter(row.verdict for row in rows))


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
         lambda d: f"{num(d['threshold_freq']['rule_freq_for_target'])} / "
                   f"{num(d['threshold_freq']['optimal_freq_for_target'])}")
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



def _shifts(sens: dict):
    """(shift, fmt_shift): how far an assumption moves a threshold column from the base row [deg]."""
    rows_by_key = {row["key"]: row for row in sens["rows"]}

    def shift(key, col="fixed_fit"):
        c, b_ = rows_by_key[key][col].threshold_deg, rows_by_key["base"][col].threshold_deg
        return None if c is None or b_ is None else c - b_

    def fmt_shift(key, col="fixed_fit"):
        d = shift(key, col)
        return "—" if d is None else f"{d:+.1f}°"

    return shift, fmt_shift


def _header(rep: Reproduction) -> list[str]:
    """The title, how it was made, the two readings and the verdict counts."""
    r = rep.results
    s = rep.settings
    other = READINGS[1]
    counts = _verdict_counts(rep.rows)
    L = ["# Reproduction of Beckerle et al., sections III and IV", "",
         "Generated by `spring-opt reproduce" + (" --quick" if s.quick else "") +
         f"` (spring_opt.paper) in {rep.timings.get('wall', rep.timings['total']):.0f} s"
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
    return L


def _numbers(rep: Reproduction) -> list[str]:
    """The table of every number the paper reports."""
    other = READINGS[1]
    L = ["## Every number the paper reports", "",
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
    return L


def _fig2(rep: Reproduction) -> list[str]:
    """Fig. 2: the PEA in both readings of its caption."""
    r = rep.results
    s = rep.settings
    a = rep.results["pea"][FIG2_STIFFNESSES[0]]
    b = rep.results["pea"][FIG2_STIFFNESSES[1]]
    fig = {k: Path(v).name for k, v in rep.figures.items()}
    L = ["## Fig. 2: PEA, and the two readings of its caption", "",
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
    step = scan_freqs(s)[1] - scan_freqs(s)[0]
    L += [f"| {v['label']} | {optimum_text(v, 'mech', step)} | {optimum_text(v, 'elec', step)} | {v['omega_rl']:.3f} |"
          for v in r["optima_variants"]]
    L += ["", "The paper's peak powers (0.6 W at ω_rs, 2.8 W at ω_rl) are not reproduced by either definition; "
          "its description of the minimum ('slightly above ω_rs, since the torque of the motor is minimal') fits "
          "the motor-shaft power, whose minimum sits there, and not the gearbox-output power docs/model.md defines, "
          "whose minimum sits near ω_rl.", ""]
    return L


def _fig3(rep: Reproduction) -> list[str]:
    """Fig. 3: the SEA."""
    sea = rep.results["sea"]
    fig = {k: Path(v).name for k, v in rep.figures.items()}
    rr = rep.results["readings"]
    L = []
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
    return L


def _fig4(rep: Reproduction) -> list[str]:
    """Fig. 4 and the threshold against frequency."""
    fig = {k: Path(v).name for k, v in rep.figures.items()}
    rr = rep.results["readings"]
    L = ["## Fig. 4: electrical energy against offset, and the threshold", "",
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
                 f"The paper's 36° is reached at {num(tx['rule_freq_for_target'])} rad/s with the rules and at "
                 f"{num(tx['optimal_freq_for_target'])} rad/s with the optimal designs.")
    L.append("")
    return L


def _assumptions(rep: Reproduction) -> list[str]:
    """What moves the threshold: the assumptions one at a time."""
    s = rep.settings
    fig = {k: Path(v).name for k, v in rep.figures.items()}
    other = READINGS[1]
    sens = rep.results["sensitivity"]
    wit = rep.results["sensitivity"]["what_it_takes"]
    cu = rep.results["sensitivity"]["copper"]
    L = ["## What moves the threshold", "",
         "Each row changes one assumption (a `Problem.replace` copy, or a different metric) of the "
         f"`{TABLE_READING}` reading, the table's; the row `{other}` is the other reading of the link "
         "reversals. The default problem is not changed. Differences to the base row in brackets [deg].", ""]
    L += _sensitivity_table(sens, s)
    L += ["", f"![sensitivity]({fig.get('sensitivity', '')})"]
    shift, fmt_shift = _shifts(sens)
    L += ["", "Reading (F), the paper's procedure:", "",
          f"- **Motor constant k_t/√R**: R × 2 {fmt_shift('R_x2')}, R × 4 {fmt_shift('R_x4')}, "
          f"R × 0.5 {fmt_shift('R_x0.5')}. The SEA must hold the static torque with current: its copper loss grows "
          f"from {cu['sea'][0]:.3f} J at {cu['offsets_deg'][0]:g}° to {cu['sea'][1]:.3f} J at "
          f"{cu['offsets_deg'][1]:g}° ({_share(cu['sea'][1] - cu['sea'][0], cu['sea_energy'][1] - cu['sea_energy'][0])} "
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
          "- **Rules against optimum** at the same task: see the (R) and (O) columns; the optimal PEA is nearly "
          "independent of offset (its spring compensates gravity), the optimal SEA rises with offset.", ""]
    return L


def _share(part: float, whole: float) -> str:
    """``part`` as a percentage of ``whole``; "—" where the whole does not grow (e.g. without gravity)."""
    return f"{part / whole:.0%}" if whole != 0 and abs(part / whole) < float("inf") else "—"


def _what_it_takes(rep: Reproduction) -> list[str]:
    """What it would take to get the paper's 36°."""
    rr = rep.results["readings"]
    sens = rep.results["sensitivity"]
    wit = rep.results["sensitivity"]["what_it_takes"]
    t = rep.results["threshold_freq"]
    shift, fmt_shift = _shifts(sens)
    L = ["What it would take to get 36°:", ""]
    for x in READINGS:
        w, tx = wit[x], rr[x]["threshold_freq"]
        if w["r_factor"] is not None:
            L.append(f"- (F), `{x}`: a winding resistance {w['r_factor']:.2f} × the DCX 35 L's, i.e. a motor "
                     f"constant k_t/√R {w['k_m_factor']:.2f} × the value used (docs/model.md: the motor data are "
                     "secondary sources, the paper prints none).")
        gap = w["sea_gap_J"]
        L.append(f"- (F), `{x}`: at 36° the SEA uses {w['e_sea_J']:.3f} J and the PEA {w['e_pea_J']:.3f} J; "
                 + (f"the SEA would need {gap:.3f} J more, {gap / w['reversal_J']:.1f} × the reversal energy of "
                    f"`quasi_static` there ({w['reversal_J']:.3f} J)." if gap > 0 and w["reversal_J"] > 0 else
                    f"the SEA would need {gap:.3f} J more; `quasi_static` books no reversal energy there "
                    "(no link Coulomb friction)." if gap > 0 else
                    f"the SEA costs {-gap:.3f} J more already."))
        L.append(f"- (R), (O), `{x}`: a task frequency of {num(tx['rule_freq_for_target'])} / "
                 f"{num(tx['optimal_freq_for_target'])} rad/s (the paper names none).")
    columns = dict(_sensitivity_columns())
    near = []
    for row in sens["rows"]:
        for key, value in row.items():
            if isinstance(value, Comparison) and value.threshold_deg is not None \
                    and abs(value.threshold_deg - paper("threshold_deg")) <= 5.0:
                near.append(f"{row['label']}, {columns[key]}: {value.threshold_deg:.1f}°")
    L += ["- Within 5° of 36° anywhere in the table: " + ("; ".join(near) or "none") + ".", ""]
    ranked = sorted((r_ for r_ in sens["rows"] if r_["key"] != "base" and shift(r_["key"]) is not None),
                    key=lambda r_: -abs(shift(r_["key"])))
    if ranked:
        L += ["Ranked by how far they move (F): " + "; ".join(f"{r_['label']} {fmt_shift(r_['key'])}" for r_ in ranked)
              + ". Across (R) and (O), the task frequency of Fig. 4, which the paper does not state, moves the "
              f"threshold from 0° to beyond 90° (`{TABLE_READING}`, optimal designs: {_frequency_span(t, 'optimal')}; "
              f"rules: {_frequency_span(t, 'rule')}).", ""]
    return L


def _experiment(rep: Reproduction) -> list[str]:
    """Figs. 6 and 7: the experimental grid."""
    b = rep.results["pea"][FIG2_STIFFNESSES[1]]
    fig = {k: Path(v).name for k, v in rep.figures.items()}
    other = READINGS[1]
    rr = rep.results["readings"]
    L = ["## Figs. 6 and 7: the experimental grid", "", f"![Figs. 6 and 7]({fig.get('experiment', '')})", "",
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
          "larger than the reversal's friction (docs/model.md)." if below
          else f"`{other}` uses more than `{TABLE_READING}` everywhere on this grid.", ""]
    return L


def _map(rep: Reproduction) -> list[str]:
    """The topology-selection map and its PEA/SEA boundary."""
    r = rep.results
    fig = {k: Path(v).name for k, v in rep.figures.items()}
    rr = rep.results["readings"]
    L = []
    m = r.get("map")
    if m is not None:
        src = "`maps.topology_map` (docs/map.md)"
        L += ["## Topology-selection map", ""] + [f"![map, {x} reading]({fig.get(f'map_{x}', '')})" for x in READINGS]
        L += ["", f"Optimal PEA, SEA and rigid actuator on every cell, from {src}, offsets "
              f"{m['offsets_deg'][0]:g}–{m['offsets_deg'][-1]:g}° × {m['freqs'][0]:g}–{m['freqs'][-1]:g} rad/s, "
              "amplitude 15°, in both readings of the link reversals. Where optimal PEA and SEA cross, per "
              "frequency (consecutive frequencies with the same answers merged):", "",
              "| ω [rad/s] | " + " | ".join(f"PEA better than SEA, `{x}`" for x in READINGS) + " |",
              "|---|" + "---|" * len(READINGS)]
        groups = []
        for f, *cs in zip(m["freqs"], *[[c for _, c in map_boundary(rr[x]["map"])] for x in READINGS], strict=True):
            texts = [_map_text(c) for c in cs]
            if groups and groups[-1][2] == texts and all(c.regime != "crossing" for c in cs):
                groups[-1][1] = f
            else:
                groups.append([f, f, texts])
        L += [f"| {lo:g}{'' if lo == hi else f'–{hi:g}'} | " + " | ".join(texts) + " |" for lo, hi, texts in groups]
        L.append("")
    return L


def _inconsistencies(rep: Reproduction) -> list[str]:
    """The paper's other inconsistencies."""
    sea = rep.results["sea"]
    L = ["## Other inconsistencies of the paper", "",
         f"- ω_a,SEA = 7.4 rad/s in section IV; eq. (12) gives {sea['omega_a0']:.3f} (as the paper's own Fig. 3).",
         f"- The printed eq. (11) coefficients mix gear-ratio factors: ω_r1, ω_r2 = {sea['omega_r_printed'][0]:.3f}, "
         f"{sea['omega_r_printed'][1]:.3f} rad/s against {sea['omega_r1']:.3f}, {sea['omega_r2']:.3f} "
         "(docs/model.md, departure 2).",
         "- The electrical optimum 'between ω_rs and ω_rl' (III-A) and 'below system resonance' (III-C, IV-B) "
         "cannot both hold.", ""]
    return L


def _runtime(rep: Reproduction) -> list[str]:
    """The runtime of each part."""
    L = ["## Runtime", "", "| part | s |", "|---|---:|"]
    L += [f"| {k} | {v:.1f} |" for k, v in rep.timings.items()]
    L.append("")
    return L


#: The report's sections, in order.
SECTIONS = (_header, _readings_summary, _numbers, _fig2, _fig3, _fig4, _assumptions, _what_it_takes, _experiment,
            _map, _inconsistencies, _runtime)


def markdown(rep: Reproduction) -> str:
    return "\n".join(line for section in SECTIONS for line in section(rep))


def write_markdown(rep: Reproduction, path) -> None:
    Path(path).write_text(markdown(rep), encoding="utf-8")
