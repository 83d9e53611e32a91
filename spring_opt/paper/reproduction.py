"""One reproduction run: ``compute`` runs every study in both readings of the SEA's link reversals and
builds the verdict table; ``run`` adds the figures and the reports and writes them to a folder.

Readings the reproduction has to choose, each shown, none hidden:
  * Fig. 2's stiffness: the caption says k_p = 4.5 N·m/rad, its θ_nl = 17.3°, ω_rs = 6.0 and ω_rl = 8.1 rad/s
    follow from k_p = 6.0. Both are computed (``FIG2_STIFFNESSES``).
  * Fig. 4 has no frequency in the paper. "PEA tuned to ω_rs,PEA, SEA operating at antiresonance"
    is read as (F) the Fig. 2/3 springs, each run at its own natural frequency at every offset
    (θ_nl by eq. 7), the paper's procedure as printed; and (R) one task frequency, both springs sized by
    the paper's rules (``starts.tuning_rule_designs``); and (O) the same task, both truly optimal
    (``optimise.design``), which the paper does not have.
  * The SEA's link reversals (docs/model.md, "Reversals of the link"): the table of the paper's
    numbers uses the reading ``paper`` (the printed approximation, which the paper's numbers come from)
    and shows the default ``quasi_static`` beside it (``READINGS``); everything with an SEA in it
    (Figs. 3, 4, the threshold, the experiment, the map) is computed in both. The PEA has no series
    spring and no reversal term: its results are the same in both.
  * "Mechanical power": docs/model.md's P_mech = T_g·q̇ at the gearbox output (the torque sensor); the
    motor-shaft power T_m·θ̇_m (eq. 1) is computed beside it where the paper's statements fit it better.
"""

from __future__ import annotations

import dataclasses
import sys
import time
from dataclasses import dataclass, field
from pathlib import Path

from ..errors import SpringOptError
from ..model.problem import load_problem
from .assumptions import threshold_sensitivity, variants
from .data import FIG2_STIFFNESSES, READINGS, TABLE_READING, Settings, paper, settings
from .offsets import offsets_study, sea_optima, threshold_against_frequency
from .rows import implied_stiffnesses
from .specs import table
from .studies import experiment_study, map_study, optima_variants, pea_study, sea_study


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


def _reading_studies(v, s: Settings, timed, say, with_map: bool) -> dict:
    """The studies with an SEA in them, for the reading of Variant ``v``."""
    reading = v.sea.sea_reversal
    say(f"{reading} reading: Fig. 3, SEA k_s = {paper('k_s_fig3'):g} N·m/rad")
    r = {"problem": v.sea}
    r["sea"] = timed(f"fig3 {reading}", sea_study, v.sea, paper("k_s_fig3"), s)
    say(f"{reading} reading: Fig. 4, offsets")
    r["offsets"] = timed(f"fig4 {reading}", offsets_study, v, s, say)
    r["threshold_freq"] = timed(f"threshold_freq {reading}", threshold_against_frequency, v, s, say)
    r["experiment"] = timed(f"experiment {reading}", experiment_study, v.sea)
    r["sea_optima"] = timed(f"sea_optima {reading}", sea_optima, v)
    if with_map:
        r["map"] = timed(f"map {reading}", map_study, v.sea, s, say)
    return r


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
    results = {"pea": {}, "problem": problem, "quick": quick, "readings": {},
               "implied": implied_stiffnesses(problem)}
    for k_p in FIG2_STIFFNESSES:
        say(f"Fig. 2: PEA k_p = {k_p:g} N·m/rad")
        results["pea"][k_p] = timed(f"fig2_{k_p:g}", pea_study, problem, k_p, s)
    results["optima_variants"] = timed("optima_variants", optima_variants, problem, s)
    for reading, v in base.items():
        results["readings"][reading] = _reading_studies(v, s, timed, say, with_map)
    results.update(results["readings"][TABLE_READING])
    say("sensitivity of the threshold")
    results["sensitivity"] = timed("sensitivity", threshold_sensitivity, problem, s, say)
    rows = [dataclasses.replace(row, other=other) for row, other in
            zip(table(problem, results), table(base[READINGS[1]].sea, reading_view(results, READINGS[1])),
                strict=True)]
    assert all(row.key == row.other.key for row in rows)
    timings["total"] = time.perf_counter() - t0
    say("computed")
    return Reproduction(s, rows, results, timings)


def reading_view(results: dict, reading: str) -> dict:
    """compute()'s results with the parts that depend on the reading taken from ``reading``'s."""
    return {**results, **results["readings"][reading]}


def run(out_dir="reports", problem=None, quick: bool = False, progress=_stderr_progress) -> Reproduction:
    """Compute everything and write the figures, reproduction.md and reproduction.json to ``out_dir``."""
    from .figures import reproduction_figures
    from .report_json import write_json
    from .report_md import write_markdown

    out = Path(out_dir)
    if out.exists() and not out.is_dir():
        raise SpringOptError(f"{out} exists and is not a folder")
    out.mkdir(parents=True, exist_ok=True)
    t0 = time.perf_counter()
    rep = compute(problem, quick, progress)
    if progress:
        progress("writing figures")
    rep.figures = reproduction_figures(rep, out)
    rep.timings["wall"] = time.perf_counter() - t0
    write_json(rep, out / "reproduction.json")
    write_markdown(rep, out / "reproduction.md")
    if progress:
        progress(f"written to {out}: reproduction.md, reproduction.json, {len(rep.figures)} figures "
                 f"({rep.timings['wall']:.0f} s)")
    return rep
