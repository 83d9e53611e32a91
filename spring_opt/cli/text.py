"""What the command line prints: each command's result as text tables and sentences, or as one JSON
object (--json), and the files written after it (a figure, the selection CSV), each said in one line.

The number formatter of the text tables, ``_format``, lives here and only here. Degrees at this edge:
the results are SI, the text and JSON say degrees. Nothing here computes a result.
"""

from __future__ import annotations

import json
import math

import click

from ..errors import SpringOptError
from ..model.metrics import METRIC_LABELS
from ..model.problem import SEA_REVERSALS
from ..model.topology import TOPOLOGY_SPECS, Design
from ..optimise.objectives import OBJECTIVES
from ..selection.catalogue import rounded_mass_kg, rounded_price_usd

# --- shared pieces ------------------------------------------------------------------------------------

def _infinities_as_null(obj):
    """``obj`` with every ±inf float as None (JSON null); a NaN stays (and is refused)."""
    if isinstance(obj, float):
        return None if math.isinf(obj) else obj
    if isinstance(obj, dict):
        return {k: _infinities_as_null(v) for k, v in obj.items()}
    if isinstance(obj, (list, tuple)):
        return [_infinities_as_null(v) for v in obj]
    return obj


def print_json(obj) -> None:
    """``obj`` as one line of JSON on stdout, an infinity as null (a runaway winding's temperature, say,
    beside what it means); refused (a SpringOptError) when it holds a NaN."""
    try:
        text = json.dumps(_infinities_as_null(obj), allow_nan=False)
    except ValueError:  # a NaN: the accepted ranges (docs/inputs.md) should prevent it
        raise SpringOptError("the result holds a number that is not finite; nothing printed "
                             "(please report the command line)") from None
    click.echo(text)


def task_json(out: dict, fit) -> dict:
    """A result's JSON with the trajectory fit of a --trajectory file beside it."""
    if fit is not None:
        out["trajectory_fit"] = {k: v for k, v in fit.to_dict().items() if k != "trajectory"}
    return out


def _format(value, digits=4) -> str:
    """A value for a text table: "-" for None, a float to ``digits`` significant digits."""
    if value is None:
        return "-"
    if isinstance(value, float):
        return f"{value:.{digits}g}"
    return str(value)


def _print_table(rows: list[tuple[str, object, str]]) -> None:
    """Aligned 'name  value  unit' lines."""
    width = max(len(r[0]) for r in rows)
    values = [_format(r[1]) for r in rows]
    vwidth = max(len(v) for v in values)
    for (name, _, unit), value in zip(rows, values, strict=True):
        click.echo(f"{name:<{width}}  {value:>{vwidth}}  {unit}".rstrip())


def _print_columns(rows: list[tuple[str, ...]]) -> None:
    """Text rows as left-aligned columns."""
    widths = [max(len(r[i]) for r in rows) for i in range(len(rows[0]))]
    for r in rows:
        click.echo("  ".join(c.ljust(w) for c, w in zip(r, widths, strict=True)).rstrip())


def _task_text(task, fit=None) -> str:
    """One line describing the task, degrees at the edge."""
    if task.is_sinusoid and (fit is None or fit.form == "sinusoid"):
        t = task.to_dict()
        return f"offset {t['offset_deg']:g} deg, amplitude {t['amplitude_deg']:g} deg, {t['freq_rad_s']:g} rad/s"
    text = (f"trajectory{' ' + fit.source if fit else ''}: {task.harmonics} harmonic"
            f"{'s' if task.harmonics > 1 else ''}, mean {math.degrees(task.mean_rad):.4g} deg, "
            f"half range {math.degrees(task.amplitude_rad):.4g} deg, period {task.period_s:.4g} s "
            f"({task.freq_rad_s:.4g} rad/s)")
    if fit is not None and fit.form == "data":
        text += f", fit residual {math.degrees(fit.residual_rms_rad):.2g} deg RMS"
    return text


def _problem_text(problem) -> str:
    """The problem's name, and its model reading where that is not the default."""
    if problem.sea_reversal == SEA_REVERSALS[0]:
        return problem.name
    return f"{problem.name} (sea_reversal = {problem.sea_reversal})"


def _design_text(design: Design, gear_ratio: float | None = None, digits: int = 4) -> str:
    """The design values (and an optimised gear ratio), with units, springs to ``digits`` significant
    digits (fewer where a tolerance makes more meaningless)."""
    values = design.to_dict()
    parts = [] if gear_ratio is None else [f"n {gear_ratio:.4g}"]
    if "k_p" in values:
        parts.append(f"k_p {values['k_p']:.{digits}g} N·m/rad")
        theta = values.get("theta_nl_deg")
        parts.append("theta_nl -" if theta is None else f"theta_nl {theta:.{digits}g} deg")
    if "k_s" in values:
        parts.append(f"k_s {values['k_s']:.{digits}g} N·m/rad")
    return ", ".join(parts) or "no spring"


#: What a θ_nl on its bound means (optimise.design.bound_flags' "theta_nl at a bound").
THETA_NL_BOUND_NOTE = ("theta_nl at a bound: the optimum wants more preload than the bound allows; widen it "
                       "with --theta-nl-range LO:HI [deg] (in Python: Bounds(theta_nl_rad=(lo, hi)) [rad]).")
#: Bound phrases that need no explaining: k_p ≥ 0 is what a spring is (the PEA that wants none).
NATURAL_BOUNDS = ("k_p at lower bound 0",)
#: What any other value on its bound means.
BOUND_NOTE = "On a bound: the optimum may lie beyond it; the search was held there."


def bound_notes(flags) -> list[str]:
    """The sentences that explain the bound phrases ``flags`` (optimise.design.bound_flags, of one or
    several designs): the θ_nl one where θ_nl is on its bound, the general one otherwise; [] if none
    (k_p at 0 is no spring, not a bound the optimum would pass: NATURAL_BOUNDS)."""
    flags = [f for f in flags if f not in NATURAL_BOUNDS]
    if not flags:
        return []
    return [THETA_NL_BOUND_NOTE] if all(f.startswith("theta_nl") for f in flags) else (
        [BOUND_NOTE] + ([THETA_NL_BOUND_NOTE] if any(f.startswith("theta_nl") for f in flags) else []))


def write_plot(plot_file, draw, *args, as_json: bool, what: str = "Plot", **kwargs) -> None:
    """``draw(*args, plot_file, **kwargs)`` after the results are printed, a failure in one line; then
    '<what> written to FILE' unless the output is JSON."""
    from .outputs import writing

    with writing("--plot", plot_file):
        draw(*args, plot_file, **kwargs)
    if not as_json:
        click.echo(f"{what} written to {plot_file}")


# --- evaluate and natural -----------------------------------------------------------------------------

def _metric_rows(metrics: dict) -> list:
    rows = []
    for key, label in METRIC_LABELS.items():
        if key not in metrics:
            continue
        value = metrics[key]
        if label.unit == "deg" and value is not None:
            value = math.degrees(value)
        rows.append((label.text, value, label.unit))
    return rows


def print_evaluation(result, topology, problem, task, fit, as_json: bool) -> None:
    """evaluate: the metrics of one design, refused when one is not finite."""
    if not all(v is None or math.isfinite(v) for v in result.metrics.values()):
        raise SpringOptError("the result holds a number that is not finite; nothing printed "
                             "(please report the command line)")
    if as_json:
        print_json(task_json(result.to_dict(), fit))
        return
    click.echo(f"{topology.upper()} on {_problem_text(problem)}: {_task_text(task, fit)}")
    _print_table(_metric_rows(result.metrics))


def print_natural(out: dict, problem, k_p, k_s, theta_nl_deg, freq_rad_s, as_json: bool) -> None:
    """natural: the resonances of ``out["natural"]`` and the tuning stiffnesses of ``out["tuning"]``."""
    if as_json:
        print_json(out)
        return
    n = out["natural"]
    click.echo(f"Natural dynamics on {_problem_text(problem)} at offset {out['offset_deg']:g} deg")
    rows = [("k_p", k_p, "N·m/rad"), ("k_s", k_s, "N·m/rad"),
            ("theta_nl, eq. (7)", n["theta_nl_eq7_deg"], "deg")]
    if theta_nl_deg is not None:
        rows.append(("theta_nl given", theta_nl_deg, "deg"))
    rows += [("omega_rs,PEA, eq. (5)", n["pea_system_resonance_rad_s"], "rad/s"),
             ("omega_rl,PEA, eq. (6)", n["pea_link_resonance_rad_s"], "rad/s"),
             ("omega_a,SEA, eq. (12)", n["sea_antiresonance_rad_s"], "rad/s"),
             ("omega_r1,SEA (two-inertia)", n["sea_resonance_1_rad_s"], "rad/s"),
             ("omega_r2,SEA (two-inertia)", n["sea_resonance_2_rad_s"], "rad/s"),
             ("omega_r1,SEA (eq. 11 as printed)", n["sea_resonance_1_printed_rad_s"], "rad/s"),
             ("omega_r2,SEA (eq. 11 as printed)", n["sea_resonance_2_printed_rad_s"], "rad/s")]
    if freq_rad_s is not None:
        t = out["tuning"]
        rows += [(f"k_p for omega_rs = {freq_rad_s:g}", t["k_p_system_resonance"], "N·m/rad"),
                 (f"k_p for omega_rl = {freq_rad_s:g}", t["k_p_link_resonance"], "N·m/rad"),
                 (f"k_s for omega_a = {freq_rad_s:g}", t["k_s_antiresonance"], "N·m/rad"),
                 (f"k_s for a resonance at {freq_rad_s:g}", t["k_s_resonance"], "N·m/rad")]
    _print_table([r for r in rows if r[1] is not None or r[0].startswith("k_")])


# --- design -------------------------------------------------------------------------------------------

def _design_cells(d, tolerance=None) -> tuple[str, str]:
    """(design values, natural frequencies) of one TopologyDesign, for the text table (springs to the
    digits a ``tolerance`` justifies)."""
    n = d.natural
    freqs = []
    for label, value in (("w_rs", n.pea_system_resonance_rad_s), ("w_rl", n.pea_link_resonance_rad_s),
                         ("w_a", n.sea_antiresonance_rad_s), ("w_r1", n.sea_resonance_1_rad_s),
                         ("w_r2", n.sea_resonance_2_rad_s)):
        if value is not None:
            freqs.append(f"{label} {value:.3g}")
    digits = 4 if tolerance is None else tolerance.significant_digits
    return _design_text(d.design, d.gear_ratio, digits), " ".join(freqs)


def _print_best(study, unit: str, lead: str, where: str = "") -> None:
    """The winner in one sentence, its value in ``unit`` (the objective's, e.g. "J per period"), with its
    margin over the runner-up."""
    best = study.best
    if best is None:
        click.echo(f"No topology meets the limits{' ' + where if where else ''}.")
        return
    d = study.designs[best]
    others = [o for o in study.designs.values() if o.topology != best and o.feasible]
    value = d.rank_value  # with a spring tolerance: the band's worst (or mean)
    runner = min(others, key=lambda o: o.rank_value) if others else None
    margin = ""
    if runner and value > 0:
        ratio = runner.rank_value / value
        margin = (f", tied with {runner.topology.upper()} (within 0.5 %)" if ratio < 1.005
                  else f", {runner.topology.upper()} needs {ratio:.2f}x as much")
    tolerance = getattr(study, "tolerance", None)
    digits, band = (4, "") if tolerance is None else (tolerance.significant_digits, f" (band {tolerance.objective})")
    click.echo(f"{lead}: {best.upper()} ({_design_text(d.design, d.gear_ratio, digits)}) with {value:.4g} {unit}"
               f"{band}{margin}.")


def _study_json(study) -> dict:
    out = study.to_dict()
    out["rules"] = [r for r in out["rules"] if r["topology"] in study.designs]
    for d in out["designs"] + out["rules"]:
        d["solver"] = {k: d["solver"][k] for k in ("status", "iterations", "wall_s", "starts",
                                                    "polished", "message")}
    return out


def print_study(study, fit, as_json: bool) -> None:
    """design: the optimal design per topology (and the paper's rules), and the winner."""
    if as_json:
        print_json(task_json(_study_json(study), fit))
        return
    metric = OBJECTIVES[study.objective].metric
    click.echo(f"Optimal designs on {_problem_text(study.problem)}: {_task_text(study.task, fit)}; minimising {metric}")
    rows = [("topology", "design", metric) + _hot_header(study, metric) + ("% rigid", "natural freq. [rad/s]", "status")]
    rules = [r for r in study.rules.values() if r.topology in study.designs]  # only the topologies asked for
    for d in list(study.designs.values()) + rules:
        name = d.topology if d.solver.status != "rule" else f"{d.topology} (paper rule)"
        design_text, freq_text = _design_cells(d, study.tolerance)
        percent = "-" if d.ratio_to_rigid is None else f"{100 * d.ratio_to_rigid:.1f}"
        status = d.solver.status
        if d.on_bound:
            status += "; " + "; ".join(d.on_bound)
        if d.violations:
            status += "; INFEASIBLE: " + "; ".join(d.violations)
        hot = _hot_cells(study.hot.get(d.topology) if d.solver.status != "rule" else None, metric) if study.hot else ()
        rows.append((name, design_text, f"{d.fun:.5g}") + hot + (percent, freq_text, status))
    _print_columns(rows)
    for note in bound_notes(b for d in study.designs.values() for b in d.on_bound):
        click.echo(note)
    if study.tolerance is not None:
        from .tolerance_text import print_tolerance

        print_tolerance(study.designs.values(), metric, _design_text)
    _print_best(study, OBJECTIVES[study.objective].unit, "Best")
    if study.hot:
        hot = next(iter(study.hot.values()))
        click.echo(f"{metric} at 25 °C and at the steady winding temperature T_w (ambient {hot.ambient_C:g} °C, "
                   f"R_wh + R_ha = {hot.thermal_resistance_K_W:.3g} K/W); the optimisation uses 25 °C.")


def _hot_header(study, metric: str) -> tuple[str, ...]:
    return (f"{metric} hot", "winding °C") if study.hot else ()


def _hot_cells(hot, metric: str) -> tuple[str, str]:
    """(the objective's metric at T_w, T_w) of a HotWinding; "runaway" where the winding runs away."""
    if hot is None:
        return "-", "-"
    if hot.runaway:
        return "-", "runaway"
    return f"{hot.metrics[metric]:.5g}", f"{hot.winding_temp_C:.3g}"


def print_task_set_study(study, task_set, problem, objective, as_json: bool) -> None:
    """design --tasks: the shared design per topology, each task's value and penalty, and the winner."""
    if as_json:
        print_json(study.to_dict())
        return
    metric = OBJECTIVES[objective].metric
    click.echo(f"One spring per topology for the task set {task_set.name} on {_problem_text(problem)}, minimising the "
               f"weighted {metric}:")
    for name, weight, task in zip(task_set.names, task_set.weights, task_set.tasks, strict=True):
        click.echo(f"  {name} (weight {weight:.3g}): {_task_text(task)}")
    rows = [("topology", "design", f"weighted {metric}", "% rigid", "per task: value (own optimum, penalty)",
             "status")]
    for d in study.designs.values():
        design_text = _design_text(d.design, d.gear_ratio)
        shares = "; ".join(f"{s.name} {s.value:.4g} ({s.own_value:.4g}, "
                           f"{'-' if s.penalty is None else f'{100 * s.penalty:+.1f} %'})" for s in d.shares)
        percent = "-" if d.ratio_to_rigid is None else f"{100 * d.ratio_to_rigid:.1f}"
        status = d.solver.status + "".join("; " + b for b in d.on_bound)
        if d.violations:
            status += "; INFEASIBLE: " + "; ".join(d.violations)
        rows.append((d.topology, design_text, f"{d.fun:.5g}", percent, shares, status))
    _print_columns(rows)
    for note in bound_notes(b for d in study.designs.values() for b in d.on_bound):
        click.echo(note)
    _print_best(study, f"{OBJECTIVES[objective].unit} on average", "Best over the set", "on every task")


# --- map and threshold --------------------------------------------------------------------------------

def kept_cells(out_dir, csv_name, read_map) -> str:
    """Where an interrupted map's finished cells are, as the files say (not as hoped)."""
    from pathlib import Path

    try:
        done = read_map(out_dir)
    except SpringOptError:
        done = None
    if done is None or done.cells_done == 0 or not (Path(out_dir) / csv_name).exists():
        return "no cell had finished, nothing was kept"
    return (f"{done.cells_done} of {done.done.size} cells kept in {Path(out_dir) / csv_name}: "
            f"continue with --resume")


def print_map_summary(tmap, out_dir) -> None:
    """map: the grid, the wins per topology, the cells that failed or broke a limit, the files."""
    cells = tmap.done.size
    click.echo(f"Map of {cells} cells on {_problem_text(tmap.problem)} ({len(tmap.offsets_deg)} offsets × "
               f"{len(tmap.amplitudes_deg)} amplitudes × {len(tmap.freqs_rad_s)} frequencies), minimising "
               f"{tmap.metric}; {tmap.wall_s:.1f} s wall in all.")
    wins = [(t.upper(), int((tmap.best == t).sum())) for t in tmap.topologies]
    wins.append(("no topology within the limits", int((tmap.best == "none").sum())))
    click.echo("Best: " + ", ".join(f"{t} in {n} cells" for t, n in wins if n) + ".")
    for t in tmap.topologies:
        status = tmap.status[t]
        failed = int(sum(1 for s in status.ravel() if s not in ("fixed",) and not s.startswith("optimal")
                         and "(infeasible:" not in s))
        infeasible = int((~tmap.feasible(t) & tmap.done).sum())
        if failed:
            click.echo(f"{t.upper()}: the solver did not report optimal in {failed} cells (see {t}_status).")
        if infeasible:
            click.echo(f"{t.upper()}: breaks a limit in {infeasible} cells (see {t}_status).")
        on_bound = tmap.bound_cells(t) & tmap.done & (tmap.on_bound[t] != NATURAL_BOUNDS[0])
        if on_bound.any():
            wins = int((on_bound & (tmap.best == t)).sum())
            click.echo(f"{t.upper()}: the design sits on a bound in {int(on_bound.sum())} cells, {wins} of them "
                       f"where it wins (see {t}_on_bound; hatched in map.png).")
    flags = {f for t in tmap.topologies for cell in tmap.on_bound[t][tmap.done] for f in cell.split("; ") if f}
    for note in bound_notes(sorted(flags)):
        click.echo(note)
    click.echo(f"Written to {out_dir}: map.csv, map.json, map.png, map.pdf")


def print_threshold(study, problem, freq_rad_s, amplitude_deg, offsets_deg, objective, as_json: bool) -> None:
    """threshold: the crossing offset of the optimal designs and of the paper's rules, beside the paper's."""
    if as_json:
        print_json(study.to_dict())
        return
    lo, hi = offsets_deg
    click.echo(f"PEA against SEA on {_problem_text(problem)}: {freq_rad_s:g} rad/s, amplitude {amplitude_deg:g} deg, "
               f"offsets {lo:g}-{hi:g} deg, comparing {OBJECTIVES[objective].metric}")
    rows = [("optimal designs", study.optimal), ("paper's tuning rules", study.rules)]
    for label, result in rows:
        text = (f"PEA uses less above {result.threshold_deg:.2f} deg" if result.verdict == "crossing"
                else result.message.split(": ", 1)[1])
        click.echo(f"  {label:<22} {text}")
    click.echo(f"  {'the paper':<22} PEA uses less above {study.paper_deg:g} deg")


# --- sensitivity --------------------------------------------------------------------------------------

def print_sensitivity(result, topology, design, problem, task, fit, as_json: bool) -> None:
    """sensitivity: the design point, then the two cuts and the band (OffDesign.format_table)."""
    if as_json:
        print_json(task_json(result.to_dict(), fit))
        return
    click.echo(f"{topology.upper()} ({_design_text(design)}) on {_problem_text(problem)}: "
               f"{_task_text(task, fit)}; {result.metric} {result.design_value:.4g} at the design point")
    click.echo(result.format_table())


# --- simulate -----------------------------------------------------------------------------------------

_SIMULATE_ROWS = ("energy_elec_J", "energy_elec_noregen_J", "energy_mech_J", "peak_mech_power_W",
                  "current_rms_A", "current_peak_A", "voltage_peak_V", "motor_speed_peak_rad_s")


def print_simulation(sim, fit, as_json: bool) -> None:
    """simulate: the closed loop's tracking and metrics beside inverse dynamics (both readings of the
    link reversals with a series spring)."""
    if as_json:
        print_json(task_json(sim.to_dict(), fit))
        return
    from ..closed_loop.simulate import LOWER_BOUND_TOLERANCE

    s = sim.sensors
    feedback = ("ideal continuous feedback" if s.ideal else
                f"sampled at {s.sampling_hz:g} Hz" + (f", {s.encoder_cpt} counts per turn" if s.encoder_cpt else "")
                + (f", speed filter {1e3 * s.velocity_filter_s:g} ms" if s.velocity_filter_s else ""))
    click.echo(f"{sim.design.topology.upper()} on {_problem_text(sim.problem)} under eq. "
               f"{'(17)' if len(sim.gains) == 4 else '(16)'}{'' if sim.feedforward else ' without its model terms'}: "
               f"{_task_text(sim.task, fit)}; "
               f"bandwidth {sim.bandwidth_rad_s:g} rad/s, {feedback}")
    click.echo(f"{sim.periods} periods averaged after {sim.startup_periods} start-up periods; "
               f"period-to-period energy change {100 * sim.energy_change:.2g} %; {sim.wall_s:.2f} s")
    # A series spring: the inverse model in both readings of the link reversals (docs/model.md).
    readings = SEA_REVERSALS if TOPOLOGY_SPECS[sim.design.topology].series_spring else (sim.problem.sea_reversal,)
    _print_simulation_table(sim, readings)
    if len(readings) == 1:
        click.echo(f"Electrical energy {100 * sim.energy_relative_to_inverse:+.2f} % against inverse dynamics.")
    else:
        below = sim.energy_relative_to("quasi_static")
        click.echo(f"Electrical energy {100 * below:+.2f} % against the quasi_static inverse (the lower bound "
                   f"for exact tracking), {100 * sim.energy_relative_to('paper'):+.2f} % against paper.")
        if below < -LOWER_BOUND_TOLERANCE:
            click.echo(f"Below that bound by more than {100 * LOWER_BOUND_TOLERANCE:g} %: the loop does not "
                       f"track exactly through the link's reversals (tracking error RMS "
                       f"{math.degrees(sim.tracking_rms_rad):.2g} deg; docs/simulate.md).")


def _print_simulation_table(sim, readings) -> None:
    """The closed loop's column beside one inverse-dynamics column per reading."""
    inverses = [sim.inverse_readings[r] for r in readings]
    header = [f"inverse, {r}" for r in readings] if len(readings) > 1 else ["inverse dyn."]
    rows = [("quantity", "closed loop", *header, "unit"),
            ("tracking error RMS", _format(math.degrees(sim.tracking_rms_rad)), *["0"] * len(inverses), "deg"),
            ("tracking error peak", _format(math.degrees(sim.tracking_peak_rad)), *["0"] * len(inverses), "deg")]
    for key in _SIMULATE_ROWS:
        label, unit = METRIC_LABELS[key].text, METRIC_LABELS[key].unit
        rows.append((label, _format(sim.metrics[key]), *[_format(e.metrics[key]) for e in inverses], unit))
        if key == "energy_elec_J" and len(readings) > 1:
            rows.append((METRIC_LABELS["energy_reversal_J"].text, "-",
                         *[_format(e.metrics["energy_reversal_J"]) for e in inverses], "J"))
    widths = [max(len(r[i]) for r in rows) for i in range(len(rows[0]))]
    for r in rows:
        cells = [f"{r[0]:<{widths[0]}}"] + [f"{c:>{w}}" for c, w in zip(r[1:-1], widths[1:-1], strict=True)] + [r[-1]]
        click.echo("  ".join(cells).rstrip())


def print_bandwidth_sweep(sweep, sensors, periods, startup_periods, feedforward, fit, as_json: bool) -> None:
    """simulate --bandwidth-sweep: energy and tracking per bandwidth, beside inverse dynamics."""
    if as_json:
        print_json(task_json(sweep.to_dict() | {"sensors": sensors.to_dict(),
                                                "periods": {"startup": startup_periods, "averaged": periods},
                                                "feedforward": feedforward}, fit))
        return
    feedback = "ideal continuous feedback" if sensors.ideal else f"sampled at {sensors.sampling_hz:g} Hz"
    click.echo(f"{sweep.design.topology.upper()} on {_problem_text(sweep.problem)} under eq. "
               f"{'(17)' if TOPOLOGY_SPECS[sweep.design.topology].series_spring else '(16)'}"
               f"{'' if feedforward else ' without its model terms'}: {_task_text(sweep.task, fit)}; {feedback}; "
               f"{periods} periods averaged after {startup_periods} start-up periods")
    series = TOPOLOGY_SPECS[sweep.design.topology].series_spring
    readings = list(sweep.inverse_J) if series else [sweep.problem.sea_reversal]
    if series:
        click.echo("Inverse dynamics: " + ", ".join(f"{r} {_format(sweep.inverse_J[r])} J" for r in readings)
                   + "; quasi_static is the lower bound for exact tracking (docs/simulate.md).")
    else:
        click.echo(f"Inverse dynamics: {_format(sweep.inverse_J[readings[0]])} J.")
    vs = [f"vs {r}" for r in readings] if series else ["vs inverse"]
    rows = [("ω_c/ω", "ω_c [rad/s]", "tracking RMS [deg]", "tracking peak [deg]", "amplitude [deg]",
             "closed loop [J]", *vs, f"{'quasi_static' if series else 'inverse'} at amplitude [J]",
             "motor speed peak [rad/s]", "voltage peak [V]")]
    for row in sweep.rows():
        rows.append((f"{row['ratio']:g}", f"{row['bandwidth_rad_s']:g}", _format(row["tracking_rms_deg"], 3),
                     _format(row["tracking_peak_deg"], 3), _format(row["amplitude_deg"]),
                     _format(row["energy_elec_J"]),
                     *[f"{100 * row[f'relative_to_{r}']:+.1f} %" for r in readings],
                     _format(row["moved_inverse_J"]), _format(row["motor_speed_peak_rad_s"]),
                     _format(row["voltage_peak_V"])))
    widths = [max(len(r[i]) for r in rows) for i in range(len(rows[0]))]
    for r in rows:
        click.echo("  ".join(f"{c:>{w}}" for c, w in zip(r, widths, strict=True)))
    click.echo("amplitude: half the peak-to-peak of the link angle the loop moved; at amplitude: the "
               "inverse energy of the task scaled to that range (a sinusoid: that mean and amplitude).")


# --- select -------------------------------------------------------------------------------------------

def _selection_rows(selection) -> list[dict]:
    """Columns of the selection table and CSV: header -> value, one dict per ranked entry."""
    rows = []
    for rank, entry in enumerate(selection.ranked, start=1):
        relative = selection.relative_to_rigid(entry)
        temperature = entry.ratings["winding_temp_C"]
        rows.append({
            "rank": rank, "motor": entry.motor.part, "motor_description": entry.motor.description,
            "gearhead": entry.gear.part, "gearhead_description": entry.gear.description,
            "ratio": entry.gear.ratio, "topology": entry.topology, "spring": _design_text(entry.result.design),
            OBJECTIVES[selection.objective].metric: entry.result.fun,
            "percent_of_best_rigid": None if relative is None else 100 * relative,
            f"{OBJECTIVES[selection.objective].metric}_hot": entry.fun_hot,
            "winding_temp_C": "runaway" if math.isinf(temperature) else temperature,
            "mass_kg": rounded_mass_kg(entry.mass_kg), "price_usd": rounded_price_usd(entry.price_usd),
            "feasible": entry.feasible, "violations": "; ".join(entry.violations),
            "winding": entry.motor.winding, "on_bound": "; ".join(entry.on_bound),
        })
    return rows


def write_selection_csv(selection, path: str, as_json: bool) -> None:
    """The ranking as CSV at ``path``, a failure in one line; then 'Ranking written to' unless JSON."""
    import csv

    from .outputs import writing

    rows = _selection_rows(selection)
    columns = list(rows[0]) if rows else ["rank"]
    with writing("--csv", path), open(path, "w", newline="", encoding="utf-8") as f:
        writer = csv.DictWriter(f, fieldnames=columns)
        writer.writeheader()
        for row in rows:
            writer.writerow({k: "" if v is None else v for k, v in row.items()})
    if not as_json:
        click.echo(f"Ranking written to {path}")


def print_selection(selection, fit, as_json: bool) -> None:
    """select: the ranked motor–gearhead pairs, the best rigid pair, and what was screened."""
    if as_json:
        print_json(task_json(selection.to_dict(), fit))
        return
    c = selection.counts
    metric = OBJECTIVES[selection.objective].metric
    click.echo(f"Motor + gearhead pairs of {selection.catalogue} on {_problem_text(selection.problem)}: "
               f"{_task_text(selection.task, fit)}; minimising {metric}")
    header = ("#", "motor", "winding", "gearhead", "n", "topology", "spring", metric, "% rigid", "at T_w",
              "winding °C", "kg", "USD")
    lines = [header]
    for entry, row in zip(selection.ranked, _selection_rows(selection), strict=True):
        notes = ([f"on a bound: {row['on_bound']}"] if row["on_bound"] else []) + (
            [] if row["feasible"] else ["breaks: " + row["violations"]])
        lines.append((str(row["rank"]), f"{row['motor']} {entry.motor.short_description}", row["winding"],
                      f"{row['gearhead']} {entry.gear.short_description}", _format(row["ratio"]),
                      row["topology"].upper() + "".join(f" ({n})" for n in notes),
                      row["spring"], _format(row[metric]), _format(row["percent_of_best_rigid"], 3),
                      _format(row[f"{metric}_hot"]),
                      _format(row["winding_temp_C"], 3), _format(row["mass_kg"], 3), _format(row["price_usd"], 5)))
    widths = [max(len(line[i]) for line in lines) for i in range(len(header))]
    for line in lines:
        click.echo("  ".join(cell.ljust(w) for cell, w in zip(line, widths, strict=True)).rstrip())
    if not selection.ranked:
        click.echo("No pair meets every rating (--show-infeasible lists the ones designed).")
    for note in bound_notes(b for entry in selection.ranked for b in entry.on_bound):
        click.echo(note)
    click.echo(f"{metric} at 25 °C, and at T_w: at the steady winding temperature (its resistance R(T_w)).")
    if selection.tolerance is not None:
        from .tolerance_text import print_tolerance

        print_tolerance([r.result for r in selection.ranked], metric, _design_text,
                        [f"#{i} {r.topology.upper()}" for i, r in enumerate(selection.ranked, 1)])
    if selection.best_rigid is not None:
        b = selection.best_rigid
        click.echo(f"Best rigid pair: {b.motor.part} + {b.gear.part} (n = {b.gear.ratio:.4g}), {b.result.fun:.4g} J.")
    click.echo(f"{c['pairs_filtered']} of {c['pairs_total']} pairs considered; {c['pairs_evaluated']} screened "
               f"(pair × topology), {c['pairs_pruned']} pruned by the lower bound, {c['pairs_prefiltered']} over "
               f"their speed rating, {c['pairs_designed']} designed in full; {selection.wall_s:.1f} s.")
    if c.get("pairs_integrated_electronics"):
        click.echo(f"{c['pairs_integrated_electronics']} pairs with a motor \"with integrated electronics\" left out "
                   f"(--include-integrated-electronics; docs/select.md).")


# --- reproduce ----------------------------------------------------------------------------------------

def print_reproduction(rep, out_dir) -> None:
    """reproduce: how many of the paper's numbers got each verdict, and where the report is."""
    counts = {}
    for row in rep.rows:
        counts[row.verdict] = counts.get(row.verdict, 0) + 1
    click.echo(f"{len(rep.rows)} numbers of the paper: " + ", ".join(f"{n} {v}" for v, n in sorted(counts.items()))
               + f". Report: {out_dir}/reproduction.md ({rep.timings['wall']:.0f} s).")
