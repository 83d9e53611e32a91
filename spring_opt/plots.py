"""Figures: computing stays elsewhere (the paper's own figures are in paper/figures.py).

Each plot function takes ``ax=None`` (or writes a file) and returns what it drew. The backend is the
caller's: a notebook keeps its own, and the command line chooses the file backend (cli.main).
"""

from __future__ import annotations

import math
import os
import threading

import matplotlib.pyplot as plt
import numpy as np

from .model.metrics import axis_label
from .model.period import FULL_LAYOUT, evaluate_many
from .optimise.objectives import OBJECTIVES


def laid_out(fig):
    """``fig`` after one tight layout, without a layout engine left on it: ``tight_layout`` leaves a
    placeholder engine behind, and with any engine matplotlib's savefig draws the whole figure once
    more before it writes (0.2-0.3 s of the 41 × 41 map's two files, 2026-12-21); the same pixels."""
    fig.tight_layout()
    fig.set_layout_engine(None)
    return fig


def _written(fig, path, dpi: int = 110):
    """``fig`` laid out, written to ``path`` and closed; returns it (the end of every plot_* here)."""
    laid_out(fig)
    fig.savefig(path, dpi=dpi)
    plt.close(fig)
    return fig


def save_figure(fig, paths, dpi: int = 110) -> None:
    """``fig`` written to each of ``paths`` (one path or several, e.g. map.png and map.pdf). Several are
    written at once where the platform forks and this process runs no other thread: each file but the
    first from a forked copy of the process, as rendering is single-threaded Python (both files of the
    41 × 41 map: 1.7 s one after the other, 1.0 s at once, 2026-12-15)."""
    paths = [paths] if isinstance(paths, (str, bytes)) or hasattr(paths, "suffix") else list(paths)
    if len(paths) < 2 or not hasattr(os, "fork") or threading.active_count() > 1:
        for path in paths:
            fig.savefig(path, dpi=dpi)
        return
    children = {}
    try:
        for path in paths[1:]:
            pid = os.fork()
            if pid == 0:  # the copy: write one file, then leave at once, whatever happens
                code = 1
                try:
                    fig.savefig(path, dpi=dpi)
                    code = 0
                finally:
                    os._exit(code)
            children[pid] = path
        fig.savefig(paths[0], dpi=dpi)
    finally:
        failed = [path for pid, path in children.items() if os.waitpid(pid, 0)[1] != 0]
    if failed:
        raise OSError(f"could not write {', '.join(map(str, failed))}")


def pea_landscape(study, ax=None, points: int = 61):
    """Contours of the exact objective over k_p × θ_nl for the PEA, optimum and paper rule marked."""
    ax = ax or plt.gca()
    metric = OBJECTIVES[study.objective].metric
    best = study.designs.get("pea")
    rule = study.rules.get("pea_rule")
    k_hi, theta_lo, theta_hi = _pea_window(study, best, rule)
    k_p = np.linspace(0.0, k_hi, points)
    theta = np.linspace(theta_lo, theta_hi, points)
    kk, tt = np.meshgrid(k_p, np.radians(theta))
    values = evaluate_many(FULL_LAYOUT.columns(k_p=kk.ravel(), m_p=(kk * tt).ravel()), study.task,
                           problem=study.problem)[metric].reshape(kk.shape)
    from matplotlib.ticker import MaxNLocator

    levels = MaxNLocator(14).tick_values(np.nanmin(values), np.nanquantile(values, 0.9))  # even steps
    cs = ax.contourf(k_p, theta, values, levels=levels, cmap="viridis", extend="both")
    plt.colorbar(cs, ax=ax, label=axis_label(metric), ticks=levels[::2])
    if best is not None and best.design.theta_nl_rad is not None:
        ax.plot(best.design.k_p, math.degrees(best.design.theta_nl_rad), "r*", ms=14, label="optimum")
    if rule is not None:
        ax.plot(rule.design.k_p, math.degrees(rule.design.theta_nl_rad), "wo", mec="k",
                label="paper rule (eq. 5, eq. 7)")
        eq7 = [math.degrees(study.task.offset_rad + study.problem.Mgl_Nm * math.sin(study.task.offset_rad) / k)
               if k > 0 else np.nan for k in k_p]
        ax.plot(k_p, eq7, "w--", lw=1, label="eq. (7) angle")
    ax.set_xlabel("k_p [N·m/rad]")
    ax.set_ylabel("θ_nl [deg]")
    ax.set_ylim(theta[0], theta[-1])
    ax.set_title("PEA")
    ax.legend(loc="best", fontsize=8)
    return cs


def _pea_window(study, best, rule) -> tuple[float, float, float]:
    """(k_p high [N·m/rad], θ_nl low, high [deg]) of the PEA panel: the ±90° band around the offset
    and 0-20 N·m/rad, widened to hold the optimum and the rule with a margin, within θ_nl ±180°."""
    k_hi, theta_c = 20.0, math.degrees(study.task.offset_rad)
    theta_lo, theta_hi = theta_c - 90.0, theta_c + 90.0
    for d in (best, rule):
        if d is None:
            continue
        k_hi = max(k_hi, 1.3 * d.design.k_p)
        if d.design.theta_nl_rad is not None:
            theta = math.degrees(d.design.theta_nl_rad)
            theta_lo, theta_hi = min(theta_lo, theta - 20.0), max(theta_hi, theta + 20.0)
    return k_hi, max(theta_lo, -180.0), min(theta_hi, 180.0)


def sea_landscape(study, ax=None, points: int = 400):
    """Exact objective against k_s (log axis) for the SEA, optimum and antiresonance rule marked."""
    ax = ax or plt.gca()
    metric = OBJECTIVES[study.objective].metric
    best, rule = study.designs.get("sea"), study.rules.get("sea_rule")
    reach = [d.design.k_s for d in (best, rule) if d is not None]
    k_s = np.geomspace(min([0.1] + [k / 2 for k in reach]), max([1000.0] + [2 * k for k in reach]), points)
    values = evaluate_many(FULL_LAYOUT.columns(c_s=1 / k_s), study.task, problem=study.problem)[metric]
    (line,) = ax.loglog(k_s, values, "b-", label="SEA")
    if best is not None:
        ax.plot(best.design.k_s, best.fun, "r*", ms=14, label="optimum")
    if rule is not None:
        ax.axvline(rule.design.k_s, color="grey", ls="--", label="antiresonance rule (eq. 12)")
    rigid = study.designs.get("rigid")
    if rigid is not None:
        ax.axhline(rigid.fun, color="k", ls=":", label="rigid")
    ax.set_xlabel("k_s [N·m/rad]")
    ax.set_ylabel(axis_label(metric))
    ax.set_title("SEA")
    ax.legend(loc="best", fontsize=8)
    return line


def plot_design_landscape(study, path: str):
    """Both landscapes side by side, written to ``path``; returns the figure."""
    fig, (left, right) = plt.subplots(1, 2, figsize=(12, 4.8))
    pea_landscape(study, left)
    sea_landscape(study, right)
    t = study.task.to_dict()
    best = study.best
    drawn = "" if best in ("pea", "sea") else ", not drawn here"
    winner = (f"best of the topologies designed: {best.upper()} at {study.designs[best].fun:.4g}{drawn}"
              if best else "no topology meets the limits")
    fig.suptitle(f"{study.problem.name}: offset {t.get('offset_deg', 0):g} deg, {t['freq_rad_s']:g} rad/s — "
                 f"PEA and SEA landscapes; {winner}")
    return _written(fig, path)


# --- topology-selection maps (map_store.TopologyMap) --------------------------------------------------

#: Colour of each topology in the maps.
#: "none": no topology solved, or none meets the limits: white under the cross-hatching.
TOPOLOGY_COLOURS = {"pea": "#e66101", "sea": "#2b83ba", "spea": "#4dac26", "rigid": "#7f7f7f",
                    "none": "#ffffff"}
#: Winners' colours are full at this margin (second best ÷ best) and fade towards white as it → 1.
FULL_MARGIN = 2.0


def _edges(centres: np.ndarray) -> np.ndarray:
    """Cell edges around the grid values (±½ unit around a single value)."""
    c = np.asarray(centres, float)
    if c.size == 1:
        return np.array([c[0] - 0.5, c[0] + 0.5])
    mid = 0.5 * (c[1:] + c[:-1])
    return np.concatenate([[2 * c[0] - mid[0]], mid, [2 * c[-1] - mid[-1]]])


def _nice_levels(values: np.ndarray, log: bool, count: int = 6) -> np.ndarray:
    """About ``count`` round contour levels inside the 2-98 % range of the finite ``values``."""
    v = values[np.isfinite(values)]
    if log:
        v = v[v > 0]
    if v.size < 4:
        return np.array([])
    lo, hi = np.quantile(v, [0.02, 0.98])
    if not hi > lo:
        return np.array([])
    if log:
        candidates = np.array([m * 10.0**e for e in range(-3, 5) for m in (1, 2, 5)])
        levels = candidates[(candidates > lo) & (candidates < hi)]
        if levels.size > count:
            levels = levels[::int(math.ceil(levels.size / count))]
        return levels
    from matplotlib.ticker import MaxNLocator

    levels = MaxNLocator(count).tick_values(lo, hi)
    return levels[(levels > lo) & (levels < hi)]


def _pea_sea_boundary(tmap, amplitude_index: int, ax, **style):
    """Contour where the optimal PEA and SEA use the same (objective); None without both or too few cells."""
    if not {"pea", "sea"} <= set(tmap.topologies) or min(len(tmap.offsets_deg), len(tmap.freqs_rad_s)) < 2:
        return None
    ratio = np.log(tmap.values["pea"][:, amplitude_index, :] / tmap.values["sea"][:, amplitude_index, :])
    if not (np.nanmin(ratio) < 0 < np.nanmax(ratio)):
        return None
    return ax.contour(tmap.offsets_deg, tmap.freqs_rad_s, ratio.T, levels=[0.0], **style)


def _hatch_cells(ax, tmap, mask: np.ndarray, hatch: str = "xxx"):
    """Hatch the offset × frequency cells where ``mask`` (n_offset × n_freq) is True; True if any. Each
    run of such cells along a frequency column is one rectangle: the same hatching (its pattern is laid
    on the canvas, not per cell), a tenth of the paths to draw (430 cells of the 41 × 41 map)."""
    from matplotlib.collections import PatchCollection
    from matplotlib.patches import Rectangle

    if not mask.any():
        return False
    x, y = _edges(tmap.offsets_deg), _edges(tmap.freqs_rad_s)
    cells = []
    for i, column in enumerate(mask):
        bounds = np.flatnonzero(np.diff(np.concatenate([[False], column, [False]]).astype(int)))
        cells += [Rectangle((x[i], y[lo]), x[i + 1] - x[i], y[hi] - y[lo])
                  for lo, hi in zip(bounds[::2], bounds[1::2], strict=True)]
    ax.add_collection(PatchCollection(cells, facecolor="none", edgecolor="0.35", linewidth=0.0, hatch=hatch))
    return True


def _shown_best(tmap, amplitude_index: int) -> tuple[np.ndarray, bool]:
    """The winners to colour (n_offset × n_freq): a PEA whose optimal k_p is zero is a rigid actuator
    and is shown as one; and whether there are such cells."""
    from .model.topology import K_P_NEGLIGIBLE

    best = tmap.best[:, amplitude_index, :].copy()
    if "pea" not in tmap.topologies:
        return best, False
    k_p = tmap.designs["pea"]["k_p"][:, amplitude_index, :]
    springless = (best == "pea") & (np.nan_to_num(k_p, nan=np.inf) <= K_P_NEGLIGIBLE)
    best[springless] = "rigid"
    return best, bool(springless.any())


def _winner_on_bound(tmap, amplitude_index: int) -> np.ndarray:
    """The cells (n_offset × n_freq) whose winning design sits on a bound of the search (map.csv's
    <topology>_on_bound): its optimum may lie beyond the bounds. Not k_p at 0 alone: that PEA wants
    no spring, and is shown as the rigid actuator it is."""
    best = tmap.best[:, amplitude_index, :]
    mask = np.zeros(best.shape, bool)
    for t in tmap.topologies:
        flags = tmap.on_bound[t][:, amplitude_index, :]
        beyond = np.vectorize(lambda s: any(f and f != "k_p at lower bound 0" for f in s.split("; ")),
                              otypes=[bool])(flags) if flags.size else np.zeros(flags.shape, bool)
        mask |= (best == t) & beyond
    return mask


def topology_selection(tmap, amplitude_index: int = 0, ax=None, references: dict | None = None):
    """The winning topology per cell over offset × frequency (its colour, faded where the margin is
    small), the PEA/SEA boundary, and the natural-frequency lines at reference stiffnesses.
    Returns the image drawn."""
    from matplotlib.colors import to_rgb
    from matplotlib.lines import Line2D
    from matplotlib.patches import Patch

    ax = ax or plt.gca()
    best, springless = _shown_best(tmap, amplitude_index)
    margin = tmap.margin[:, amplitude_index, :]
    strength = np.clip(np.log(np.nan_to_num(margin, nan=FULL_MARGIN)) / math.log(FULL_MARGIN), 0.0, 1.0)
    strength = 0.2 + 0.8 * strength  # the grey scale of _margin_colourbar
    rgb = np.ones(best.shape + (3,))
    for topo, colour in TOPOLOGY_COLOURS.items():
        where = best == topo
        rgb[where] = 1 - strength[where][:, None] * (1 - np.array(to_rgb(colour)))
    image = ax.pcolormesh(_edges(tmap.offsets_deg), _edges(tmap.freqs_rad_s), np.transpose(rgb, (1, 0, 2)),
                          shading="flat", rasterized=True)  # one image in a PDF, not a path per cell
    handles = [Patch(color=TOPOLOGY_COLOURS[t], label=f"{t.upper()} best"
                     + (" (or a PEA with k_p = 0)" if t == "rigid" and springless else ""))
               for t in tuple(tmap.topologies) + (("rigid",) if "rigid" not in tmap.topologies else ())
               if np.any(best == t)]
    if _hatch_cells(ax, tmap, best == "none"):
        handles.append(Patch(facecolor="white", edgecolor="0.35", hatch="xxx", label="no topology within the limits"))
    if _hatch_cells(ax, tmap, _winner_on_bound(tmap, amplitude_index), hatch="///"):
        handles.append(Patch(facecolor="white", edgecolor="0.35", hatch="///", label="winner on a bound of the search"))
    if _pea_sea_boundary(tmap, amplitude_index, ax, colors="k", linewidths=2.0) is not None:
        handles.append(Line2D([], [], color="k", lw=2.0, label="PEA = SEA"))
    refs = references or tmap.reference_stiffnesses()
    styles = ({"color": "#5e3c99", "ls": "-"}, {"color": "#5e3c99", "ls": "--"},
              {"color": "#018571", "ls": "-."})
    lo, hi = _edges(tmap.freqs_rad_s)[[0, -1]]
    for (label, (x, w)), style in zip(tmap.natural_lines(refs["k_p"], refs["k_s"]).items(), styles, strict=True):
        w = np.where((w >= lo) & (w <= hi), w, np.nan)
        if np.any(np.isfinite(w)):
            (line,) = ax.plot(x, w, lw=1.6, **style, label=label)
            handles.append(line)
    ax.set_xlim(_edges(tmap.offsets_deg)[[0, -1]])
    ax.set_ylim(lo, hi)
    ax.set_xlabel("offset θ_o [deg]")
    ax.set_ylabel("frequency ω [rad/s]")
    ax.set_title(f"best topology, θ_a = {tmap.amplitudes_deg[amplitude_index]:g}°: colour = winner, "
                 f"pale = close call", fontsize=9)
    ax.legend(handles=handles, loc="upper center", bbox_to_anchor=(0.5, -0.13), ncol=3, fontsize=7,
              frameon=False)
    _margin_colourbar(ax)
    return image


def _margin_colourbar(ax):
    """A grey scale of the fading: margin 1 (pale) to FULL_MARGIN (full colour)."""
    from matplotlib.cm import ScalarMappable
    from matplotlib.colors import LinearSegmentedColormap, LogNorm

    grey = LinearSegmentedColormap.from_list("fade", [(0.8, 0.8, 0.8), (0.0, 0.0, 0.0)])
    ticks = [t for t in (1.0, 1.1, 1.25, 1.5, 2.0, 3.0) if t <= FULL_MARGIN]
    bar = plt.colorbar(ScalarMappable(LogNorm(1.0, FULL_MARGIN), grey), ax=ax, ticks=ticks,
                       label="margin: second best ÷ best")
    bar.solids.set_rasterized(False)  # see energy_heatmap
    bar.ax.set_yticklabels([f"{t:g}" + ("+" if t == FULL_MARGIN else "") for t in ticks])
    return bar


def energy_heatmap(tmap, topology: str, amplitude_index: int = 0, ax=None, norm=None):
    """The optimal (objective) of one topology over offset × frequency, with its optimal stiffness as
    labelled contours (k_p solid, k_s dashed) and the PEA/SEA boundary dotted. Returns the mesh."""
    ax = ax or plt.gca()
    values = tmap.values[topology][:, amplitude_index, :]
    mesh = ax.pcolormesh(_edges(tmap.offsets_deg), _edges(tmap.freqs_rad_s), values.T, cmap="viridis",
                         norm=norm, shading="flat", rasterized=True)
    bar = plt.colorbar(mesh, ax=ax, label=tmap.metric)
    # a bar's few hundred quads stay vectors: every rasterized artist costs the PDF a buffer of the whole
    # figure (the 3-D map's 57.6-inch figure: 48 rasterized meshes, 6 s of its PDF's 8 s, 2026-12-15)
    bar.solids.set_rasterized(False)
    if norm is not None and norm.vmin and norm.vmax and norm.vmin > 0:  # plain 1-2-5 numbers, not 10^k
        from matplotlib.ticker import NullFormatter

        ticks = [m * 10.0**e for e in range(-4, 6) for m in (1, 2, 5) if norm.vmin <= m * 10.0**e <= norm.vmax]
        if len(ticks) >= 2:
            bar.set_ticks(ticks, labels=[f"{t:g}" for t in ticks])
            bar.ax.yaxis.set_minor_formatter(NullFormatter())
    stiffness, notes = [], []
    status = tmap.status[topology][:, amplitude_index, :]
    if min(len(tmap.offsets_deg), len(tmap.freqs_rad_s)) >= 2:
        for key, style, log in (("k_p", "solid", False), ("k_s", "dashed", True)):
            if key not in tmap.designs[topology]:
                continue
            k = tmap.designs[topology][key][:, amplitude_index, :].copy()
            # a stiffness on its bound (the SEA that wants to be rigid) jumps: hatch it, no contours
            on_bound = np.array([[f"{key} at" in s for s in row] for row in status])
            k[on_bound] = np.nan
            if on_bound.any():
                ax.contourf(tmap.offsets_deg, tmap.freqs_rad_s, on_bound.T.astype(float), levels=[0.5, 1.5],
                            colors="none", hatches=["//"])
                notes.append(f"hatched: {key} on its bound")
            levels = _nice_levels(k, log)
            if levels.size:
                cs = ax.contour(tmap.offsets_deg, tmap.freqs_rad_s, np.ma.masked_invalid(k.T), levels=levels,
                                colors="w", linestyles=style, linewidths=1.0)
                ax.clabel(cs, fmt=lambda v: f"{v:g}", fontsize=7)
                stiffness.append(f"{key} [N·m/rad] {'dashed' if log else 'solid'}")
        if _pea_sea_boundary(tmap, amplitude_index, ax, colors="k", linewidths=1.2, linestyles="dotted"):
            notes.append("dotted: PEA = SEA")
    infeasible = tmap.done[:, amplitude_index, :] & ~tmap.feasible(topology)[:, amplitude_index, :]
    if _hatch_cells(ax, tmap, infeasible):
        notes.append("cross-hatched: breaks a limit")
    bad = np.array([[s not in ("", "fixed") and not s.startswith("optimal") and "(infeasible:" not in s
                     for s in row] for row in status])
    if bad.any():
        oo, ff = np.meshgrid(tmap.offsets_deg, tmap.freqs_rad_s, indexing="ij")
        ax.plot(oo[bad], ff[bad], "rx", ms=5, label="solver did not converge")
        ax.legend(loc="upper left", fontsize=7)
    ax.set_xlabel("offset θ_o [deg]")
    ax.set_ylabel("frequency ω [rad/s]")
    title = f"{topology.upper()}: {'' if topology == 'rigid' else 'optimal '}{tmap.metric}"
    lines = (["contours: optimal " + ", ".join(stiffness)] if stiffness else []) + ([", ".join(notes)] if notes else [])
    ax.set_title("\n".join([title] + lines), fontsize=9)
    return mesh


def plot_topology_map(tmap, paths, references: dict | None = None, title: str | None = None):
    """The selection map and one heat map per topology, for each amplitude (a block of panels each),
    written to every file in ``paths`` (e.g. map.png and map.pdf), under ``title`` (default: the
    problem and the task). Returns the figure."""
    from matplotlib.colors import LogNorm, Normalize

    panels = 1 + len(tmap.topologies)
    ncols = 2 if panels <= 4 else 3
    rows_per_amplitude = math.ceil(panels / ncols)
    n_amp = len(tmap.amplitudes_deg)
    fig, axes = plt.subplots(rows_per_amplitude * n_amp, ncols, figsize=(6.0 * ncols, 4.8 * rows_per_amplitude * n_amp),
                             squeeze=False)
    every = np.concatenate([tmap.values[t].ravel() for t in tmap.topologies])
    every = every[np.isfinite(every)]
    if every.size and every.min() > 0 and every.max() / every.min() > 10:
        norm = LogNorm(every.min(), every.max())
    else:
        norm = Normalize(every.min(), every.max()) if every.size else None
    for ia in range(n_amp):
        block = axes[ia * rows_per_amplitude:(ia + 1) * rows_per_amplitude].ravel()
        topology_selection(tmap, ia, block[0], references)
        for ax, topo in zip(block[1:], tmap.topologies):  # noqa: B905 (spare axes stay empty)
            energy_heatmap(tmap, topo, ia, ax, norm)
            ax.set_title(ax.get_title().replace(":", f", θ_a = {tmap.amplitudes_deg[ia]:g}°:", 1), fontsize=9)
        for ax in block[panels:]:
            ax.set_visible(False)
    task = ("the task θ_o + θ_a sin(ωt)" if tmap.task_shape is None else
            f"a {tmap.task_shape.harmonics}-harmonic trajectory at mean θ_o, half range θ_a, fundamental ω")
    fig.suptitle(title or f"{tmap.problem.name}: which actuator for {task}, minimising {tmap.metric}")
    laid_out(fig)
    save_figure(fig, paths)
    plt.close(fig)
    return fig


def simulation_panels(sim, axes=None, periods: int = 2, inverse: dict | None = None):
    """Tracking, current, voltage and electrical power of a simulate.Simulation over its last ``periods``
    averaged periods, on four axes (made if None). ``inverse``, model.time_series of the same design and
    task (one period), is drawn over the current, voltage and power, repeated. Returns the axes."""
    if axes is None:
        _, axes = plt.subplots(4, 1, sharex=True, figsize=(8, 9))
    track, current, voltage, power = axes
    s = sim.series
    period = sim.task.period_s
    start = (sim.startup_periods + sim.periods - min(periods, sim.periods)) * period
    shown = s["time_s"] >= start - 1e-12
    t = s["time_s"][shown] - start
    track.plot(t, np.degrees(s["theta_ref_rad"][shown]), "k--", lw=1, label="θ_d (task)")
    track.plot(t, np.degrees(s["theta_rad"][shown]), "b-", lw=1, label="θ (simulated)")
    track.set_ylabel("link angle [deg]")
    error_ax = track.twinx()
    error_ax.plot(t, np.degrees(s["theta_ref_rad"][shown] - s["theta_rad"][shown]), "r-", lw=0.8,
                  label="θ_d − θ")
    error_ax.set_ylabel("tracking error [deg]", color="r")
    track.legend(loc="upper left", fontsize=8)
    error_ax.legend(loc="upper right", fontsize=8)
    rows = ((current, "current_A", "current [A]"), (voltage, "voltage_V", "voltage [V]"),
            (power, "elec_power_W", "electrical power [W]"))
    repeats = int(math.ceil(t[-1] / period)) if t.size else 0
    for ax, name, label in rows:
        ax.plot(t, s[name][shown], "b-", lw=1, label="closed loop")
        if inverse is not None:
            ti = np.concatenate([inverse["time_s"] + k * period for k in range(repeats)])
            vi = np.tile(inverse[name], repeats)
            ax.plot(ti, vi, "k:", lw=1.2, label="inverse dynamics")
        ax.set_ylabel(label)
        ax.legend(loc="best", fontsize=8)
    supply = sim.problem.U_supply_V
    voltage.axhline(supply, color="grey", lw=0.6, ls="--")
    voltage.axhline(-supply, color="grey", lw=0.6, ls="--")
    power.set_xlabel("time in the last periods [s]")
    return axes


def plot_simulation(sim, path: str, periods: int = 2, inverse: dict | None = None):
    """``simulation_panels`` written to ``path``; returns the figure."""
    fig, axes = plt.subplots(4, 1, sharex=True, figsize=(8, 9))
    simulation_panels(sim, axes, periods, inverse)
    t = sim.task.to_dict()
    inverses = {r: e.metrics["energy_elec_J"] for r, e in sim.inverse_readings.items()}
    if len(set(inverses.values())) > 1:  # a series spring: both readings of the link reversals
        inverse_text = "inverse dynamics " + ", ".join(f"{r} {e:.4g} J" for r, e in inverses.items())
    else:
        inverse_text = f"inverse dynamics {sim.inverse.metrics['energy_elec_J']:.4g} J"
    title = (f"{sim.design.topology.upper()} on {sim.problem.name}: offset {t.get('offset_deg', 0):g} deg, "
             f"{t['freq_rad_s']:g} rad/s, bandwidth {sim.bandwidth_rad_s:g} rad/s — "
             f"{sim.metrics['energy_elec_J']:.4g} J per period ({inverse_text})")
    fig.suptitle(title, fontsize=9)
    return _written(fig, path)


_READING_STYLES = {"quasi_static": ("k", "--"), "paper": ("0.5", ":")}


def bandwidth_sweep_panels(sweep, axes=None):
    """A bandwidth.BandwidthSweep against ω_c/ω: the closed loop's electrical energy per period with the
    inverse model's in both readings of the link reversals (horizontal lines) and the quasi_static
    energy of the task scaled to the range the loop moved (top), and the tracking error RMS and peak
    (bottom). Two axes (made if None); returns them."""
    if axes is None:
        _, axes = plt.subplots(2, 1, sharex=True, figsize=(7, 6))
    energy, tracking = axes
    r = sweep.ratios
    energy.plot(r, sweep.energy_elec_J, "bo-", lw=1.2, label="closed loop")
    for reading, value in sweep.inverse_J.items():
        colour, style = _READING_STYLES.get(reading, ("k", "-."))
        energy.axhline(value, color=colour, ls=style, lw=1.2, label=f"inverse, {reading}: {value:.3g} J")
    if np.all(np.isfinite(sweep.moved_inverse_J)):
        energy.plot(r, sweep.moved_inverse_J, "k.:", lw=0.8, label="quasi_static, range moved")
    energy.set_yscale("log")
    energy.set_ylabel("electrical energy per period [J]")
    energy.legend(loc="upper left", fontsize=8)
    tracking.plot(r, np.degrees(sweep.tracking_rms_rad), "ro-", lw=1.2, label="RMS")
    tracking.plot(r, np.degrees(sweep.tracking_peak_rad), "r^--", lw=0.8, label="peak")
    tracking.set_yscale("log")
    tracking.set_xscale("log")
    tracking.set_xticks(r)
    tracking.set_xticklabels([f"{x:g}" for x in r])
    tracking.minorticks_off()
    tracking.set_ylabel("tracking error θ_d − θ [deg]")
    tracking.set_xlabel("controller bandwidth ω_c / ω")
    tracking.legend(loc="upper right", fontsize=8)
    from matplotlib.ticker import FuncFormatter, LogLocator, NullFormatter

    for ax in axes:
        ax.yaxis.set_major_locator(LogLocator(base=10, subs=(1.0, 2.0, 5.0)))
        ax.yaxis.set_major_formatter(FuncFormatter(lambda y, _: f"{y:g}"))
        ax.yaxis.set_minor_formatter(NullFormatter())
        ax.grid(True, which="major", lw=0.3)
    return axes


def plot_bandwidth_sweep(sweep, path: str):
    """``bandwidth_sweep_panels`` written to ``path``; returns the figure."""
    fig, axes = plt.subplots(2, 1, sharex=True, figsize=(7, 6))
    bandwidth_sweep_panels(sweep, axes)
    t = sweep.task.to_dict()
    design = ", ".join(f"{k} = {v:g}" for k, v in sweep.design.to_dict().items())
    fig.suptitle(f"{sweep.design.topology.upper()} ({design}) on {sweep.problem.name}: "
                 f"offset {t.get('offset_deg', 0):g} deg, {t['freq_rad_s']:g} rad/s", fontsize=9)
    return _written(fig, path)


# --- off-design sensitivity (sensitivity.OffDesign) ------------------------------------------------------

def _off_design_map(result, ax, band_rel: float):
    """Filled contours of the fixed design's objective over offset × frequency, the +band contour, the two
    cuts (dotted) and the design point. Returns the contour set (None on a one-row grid)."""
    offsets, freqs = result.offset_deg, result.freq_rad_s
    i0, j0 = result.design_index
    v0 = result.design_value
    cs = None
    if min(len(offsets), len(freqs)) >= 2:
        cs = ax.contourf(offsets, freqs, result.value, levels=14, cmap="viridis")
        plt.colorbar(cs, ax=ax, label=f"{result.metric} (fixed design)")
        band = v0 + band_rel * abs(v0)
        if np.nanmin(result.value) < band < np.nanmax(result.value):
            lines = ax.contour(offsets, freqs, result.value, levels=[band], colors="w", linestyles="--")
            ax.clabel(lines, fmt={band: f"+{100 * band_rel:g} %"}, fontsize=8)
    else:
        ax.text(0.5, 0.5, "one-row grid: see the cuts", transform=ax.transAxes, ha="center")
    ax.axhline(freqs[i0], color="w", lw=0.8, ls=":")
    ax.axvline(offsets[j0], color="w", lw=0.8, ls=":")
    ax.plot(offsets[j0], freqs[i0], "r*", ms=14, mec="k", label="design point")
    ax.set_xlabel("offset θ_o [deg]")
    ax.set_ylabel("frequency ω [rad/s]")
    ax.set_title(f"{result.design.topology.upper()} held fixed, task drifted", fontsize=10)
    ax.legend(loc="upper right", fontsize=8)
    return cs


def _off_design_cut(result, ax, cut: str, band_rel: float):
    """One cut through the design point: fixed design, re-optimised (if computed) and rigid, the +band
    level and its edges. Returns the fixed design's line."""
    fixed, rigid, reopt, _ = result.cut(cut)
    if cut == "frequency":
        x, x0, label = result.freq_rad_s, result.freq_rad_s[result.design_index[0]], "frequency ω [rad/s]"
        edges = result.freq_band_rad_s(band_rel)
    else:
        x, x0, label = result.offset_deg, result.offset_deg[result.design_index[1]], "offset θ_o [deg]"
        edges = result.offset_band_deg(band_rel)
    (line,) = ax.plot(x, fixed, "b-o", ms=3, label="fixed design")
    if reopt is not None:
        ax.plot(x, reopt, "g--s", ms=3, label=f"re-optimised {result.design.topology.upper()}")
    ax.plot(x, rigid, "k:", label="rigid")
    v0 = result.design_value
    ax.axhline(v0 + band_rel * abs(v0), color="grey", lw=0.7, ls="--", label=f"+{100 * band_rel:g} % of design point")
    for edge in edges:
        if edge is not None:
            ax.axvline(edge, color="grey", lw=0.7, ls="--")
    ax.plot(x0, v0, "r*", ms=12, mec="k")
    ax.set_xlabel(label)
    ax.set_ylabel(result.metric)
    ax.legend(loc="best", fontsize=7)
    return line


def plot_off_design(result, paths, band_rel: float | None = None):
    """An off-design study (sensitivity.OffDesign): left the fixed design's objective over offset ×
    frequency, right the frequency and the offset cut through the design point (fixed, re-optimised,
    rigid). Written to every file in ``paths`` (one path or several, e.g. .png and .pdf); returns the
    figure."""
    from .optimise.sensitivity import BAND_REL

    band_rel = BAND_REL if band_rel is None else band_rel
    fig = plt.figure(figsize=(13, 5.6))
    grid = fig.add_gridspec(2, 2, width_ratios=(1.15, 1))
    _off_design_map(result, fig.add_subplot(grid[:, 0]), band_rel)
    _off_design_cut(result, fig.add_subplot(grid[0, 1]), "frequency", band_rel)
    _off_design_cut(result, fig.add_subplot(grid[1, 1]), "offset", band_rel)
    springs = ", ".join(f"{k} {v:.4g}" for k, v in result.design.to_dict().items() if v is not None)
    fig.suptitle(f"{result.problem}: {result.design.topology.upper()} ({springs or 'no spring'}) designed for "
                 f"offset {math.degrees(result.task.mean_rad):g} deg, {result.task.freq_rad_s:g} rad/s — "
                 f"{result.metric} when the task drifts", fontsize=10)
    laid_out(fig)
    save_figure(fig, paths)
    plt.close(fig)
    return fig


# --- catalogue selection (selection.Selection) -----------------------------------------------------------

def selection_pareto(selection, ax=None):
    """Energy per period against motor + gearhead mass: every screened pair (dots by topology; crosses
    where a rating may be broken), the ranked designs (rings) and the Pareto front of the screened
    pairs that meet every rating (line); returns the axes."""
    if ax is None:
        _, ax = plt.subplots(figsize=(7, 4.8))
    front_mass, front_energy = [], []
    for topology in selection.topologies:
        energy, mass, surely = selection.screened_arrays(topology)
        ok = np.isfinite(mass) & np.isfinite(energy)
        rated = ok & surely
        ax.scatter(mass[rated], energy[rated], s=6, alpha=0.4, color=TOPOLOGY_COLOURS[topology],
                   label=f"{topology.upper()} (screened)")
        ax.scatter(mass[ok & ~rated], energy[ok & ~rated], s=6, alpha=0.15, marker="x",
                   color=TOPOLOGY_COLOURS[topology])
        front_mass += list(mass[rated])
        front_energy += list(energy[rated])
    for entry in selection.ranked:
        if entry.mass_kg is not None:
            ax.scatter([entry.mass_kg], [entry.result.fun], s=60, facecolors="none",
                       edgecolors=TOPOLOGY_COLOURS[entry.topology], linewidths=1.5)
    if front_mass:
        order = np.argsort(front_mass)
        mass, energy = np.array(front_mass)[order], np.array(front_energy)[order]
        best = np.minimum.accumulate(energy)
        keep = np.r_[True, best[1:] < best[:-1]]
        ax.step(mass[keep], best[keep], where="post", color="black", lw=1, label="Pareto front")
    metric = OBJECTIVES[selection.objective].metric
    ax.set_xlabel("motor + gearhead mass [kg]")
    ax.set_ylabel("electrical energy per period [J]" if metric == "energy_elec_J" else metric)
    ax.set_yscale("log")
    ax.set_title(f"{selection.catalogue}: ranked designs ringed, x = may break a rating")
    ax.legend(fontsize=8, loc="upper right")
    return ax


def plot_selection(selection, path: str):
    """The Pareto plot written to ``path``; returns the figure."""
    fig, ax = plt.subplots(figsize=(7.5, 5))
    selection_pareto(selection, ax)
    return _written(fig, path)


# --- robots (robot/design.py) -----------------------------------------------------------------------------

def _motor_torque_Nm(drive, series: dict) -> np.ndarray:
    """The motor's torque T_m = k_t I − ν_m θ̇_m [N·m] (eq. 13 solved for T_m) from a joint's series."""
    return drive.k_t_Nm_A * np.asarray(series["current_A"]) - drive.nu_m_Nms_rad * np.asarray(series["motor_speed_rad_s"])


def robot_joint_panels(study, axes=None):
    """Per joint, the motor torque [N·m] and the electrical power [W] over one period, the rigid robot
    against the best configuration of a RobotDesignStudy, on a 2 × n grid of axes (made if None).
    Returns the axes."""
    from .robot.evaluate import robot_time_series

    robot, task = study.robot, study.task
    joints = robot.joints
    if axes is None:
        _, axes = plt.subplots(2, len(joints), sharex=True, figsize=(4.2 * len(joints), 6), squeeze=False)
    best, rigid = study.best, study.baseline
    drawn = ((rigid, "0.4", "--", "rigid"), (best, "C3", "-", f"best: {best.label}"))
    for design, colour, style, label in drawn:
        series = robot_time_series(robot, task, design.designs, biarticular=list(design.biarticular), bus=study.bus)
        t = series["time_s"]
        for column, joint in enumerate(joints):
            torque_ax, power_ax = axes[0][column], axes[1][column]
            torque_ax.plot(t, _motor_torque_Nm(robot.drives[joint], series[joint]), color=colour, ls=style, lw=1.2,
                           label=label)
            power_ax.plot(t, series[joint]["elec_power_W"], color=colour, ls=style, lw=1.2, label=label)
    for column, joint in enumerate(joints):
        axes[0][column].set_title(f"{joint}: {best.configuration[joint]} (best)", fontsize=9)
        axes[0][column].set_ylabel("motor torque T_m [N·m]")
        axes[1][column].set_ylabel("electrical power [W]")
        axes[1][column].set_xlabel("time in the period [s]")
        for row in (0, 1):
            axes[row][column].axhline(0.0, color="0.8", lw=0.6)
    axes[0][0].legend(loc="best", fontsize=7)
    return axes


def robot_energy_bars(study, ax=None, top: int | None = None):
    """The objective's energy per configuration of a RobotDesignStudy as bars stacked by joint (each
    joint's own energy), ranked best first, the total marked where the bus makes it differ from the
    joints' sum (the shared bus's no-regeneration energy). Returns the bar containers."""
    if ax is None:
        _, ax = plt.subplots(figsize=(10, 4))
    metric = OBJECTIVES[study.objective].metric
    ranked = list(study.ranked if top is None else study.ranked[:top])
    x = np.arange(len(ranked))
    bottom = np.zeros(len(ranked))
    bars = []
    for joint in study.robot.joints:
        heights = np.array([r.evaluation.joints[joint].metrics[metric] for r in ranked])
        bars.append(ax.bar(x, heights, bottom=bottom, label=joint))
        bottom = bottom + heights
    totals = np.array([r.fun for r in ranked])
    if np.any(np.abs(totals - bottom) > 1e-9 * np.maximum(1.0, np.abs(totals))):
        ax.plot(x, totals, "k_", markersize=14, label=f"total ({study.bus} bus)")
    ax.axhline(study.baseline.fun, color="0.3", ls="--", lw=0.8, label="rigid robot")
    labels = ["/".join(r.configuration.values()) + "".join(f" + {b.name}" for b in r.biarticular) for r in ranked]
    ax.set_xticks(x, labels, fontsize=7, rotation=40, ha="right")
    ax.set_xlabel(f"configuration ({'/'.join(study.robot.joints)}), best first")
    ax.set_ylabel(axis_label(metric))
    ax.legend(loc="best", fontsize=7)
    return bars


def plot_robot_design(study, path: str):
    """``robot_joint_panels`` above ``robot_energy_bars``, written to ``path``; returns the figure."""
    n = study.robot.n_joints
    fig = plt.figure(figsize=(max(4.2 * n, 10), 9.5))
    grid = fig.add_gridspec(3, n)
    axes = [[fig.add_subplot(grid[row, column]) for column in range(n)] for row in (0, 1)]
    robot_joint_panels(study, axes)
    robot_energy_bars(study, fig.add_subplot(grid[2, :]))
    best = study.best
    fig.suptitle(f"{study.robot.name}, {study.bus} bus: best {best.label} at {best.fun:.4g} J per period "
                 f"(rigid {study.baseline.fun:.4g} J)", fontsize=10)
    return _written(fig, path)
