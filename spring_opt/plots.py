"""Figures. The only module that imports matplotlib; computing stays elsewhere.

Each plot function takes ``ax=None`` (or writes a file) and returns what it drew.
"""

from __future__ import annotations

import math

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

from .metrics import METRIC_NAMES  # noqa: E402
from .model import DEFAULT_SAMPLES, period_functions  # noqa: E402
from .objectives import OBJECTIVES  # noqa: E402


def _exact_grid(problem, task, variables: np.ndarray, metric: str) -> np.ndarray:
    fn, _ = period_functions(problem, task.harmonics, DEFAULT_SAMPLES, False)
    m = variables.shape[1]
    values = np.asarray(fn.map(m)(np.tile(task.parameters()[:, None], (1, m)), variables))
    return values[METRIC_NAMES.index(metric)]


def pea_landscape(study, ax=None, points: int = 61):
    """Contours of the exact objective over k_p × θ_nl for the PEA, optimum and paper rule marked."""
    ax = ax or plt.gca()
    metric = OBJECTIVES[study.objective]
    best = study.designs.get("pea")
    rule = study.rules.get("pea_rule")
    k_hi = max(20.0, 2 * (best.design.k_p if best else 0), 1.3 * (rule.design.k_p if rule else 0))
    k_p = np.linspace(0.0, k_hi, points)
    theta_c = math.degrees(study.task.offset_rad)
    theta = np.linspace(theta_c - 90, theta_c + 90, points)
    kk, tt = np.meshgrid(k_p, np.radians(theta))
    values = _exact_grid(study.problem, study.task,
                         np.vstack([kk.ravel(), (kk * tt).ravel(), 0 * kk.ravel()]), metric).reshape(kk.shape)
    levels = np.quantile(values, np.linspace(0, 0.9, 15))
    cs = ax.contourf(k_p, theta, values, levels=np.unique(levels), cmap="viridis", extend="max")
    plt.colorbar(cs, ax=ax, label=metric)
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


def sea_landscape(study, ax=None, points: int = 400):
    """Exact objective against k_s (log axis) for the SEA, optimum and antiresonance rule marked."""
    ax = ax or plt.gca()
    metric = OBJECTIVES[study.objective]
    k_s = np.geomspace(0.1, 1000, points)
    values = _exact_grid(study.problem, study.task, np.vstack([0 * k_s, 0 * k_s, 1 / k_s]), metric)
    (line,) = ax.loglog(k_s, values, "b-", label=metric)
    best, rule = study.designs.get("sea"), study.rules.get("sea_rule")
    if best is not None:
        ax.plot(best.design.k_s, best.fun, "r*", ms=14, label="optimum")
    if rule is not None:
        ax.axvline(rule.design.k_s, color="grey", ls="--", label="antiresonance rule (eq. 12)")
    rigid = study.designs.get("rigid")
    if rigid is not None:
        ax.axhline(rigid.fun, color="k", ls=":", label="rigid")
    ax.set_xlabel("k_s [N·m/rad]")
    ax.set_ylabel(metric)
    ax.set_title("SEA")
    ax.legend(loc="best", fontsize=8)
    return line


def plot_design_landscape(study, path: str):
    """Both landscapes side by side, written to ``path``; returns the figure."""
    fig, (left, right) = plt.subplots(1, 2, figsize=(12, 4.8))
    pea_landscape(study, left)
    sea_landscape(study, right)
    t = study.task.to_dict()
    fig.suptitle(f"{study.problem.name}: offset {t.get('offset_deg', 0):g} deg, "
                 f"{t['freq_rad_s']:g} rad/s — best {study.best}")
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return fig


# --- topology-selection maps (sweep.TopologyMap) ------------------------------------------------------

#: Colour of each topology in the maps.
TOPOLOGY_COLOURS = {"pea": "#e66101", "sea": "#2b83ba", "spea": "#4dac26", "rigid": "#7f7f7f",
                    "none": "#000000"}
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


def topology_selection(tmap, amplitude_index: int = 0, ax=None, references: dict | None = None):
    """The winning topology per cell over offset × frequency (its colour, faded where the margin is
    small), the PEA/SEA boundary, and the natural-frequency lines at reference stiffnesses.
    Returns the image drawn."""
    from matplotlib.colors import to_rgb
    from matplotlib.lines import Line2D
    from matplotlib.patches import Patch

    ax = ax or plt.gca()
    best = tmap.best[:, amplitude_index, :]
    margin = tmap.margin[:, amplitude_index, :]
    strength = np.clip(np.log(np.nan_to_num(margin, nan=FULL_MARGIN)) / math.log(FULL_MARGIN), 0.0, 1.0)
    strength = 0.2 + 0.8 * strength  # the grey scale of _margin_colourbar
    rgb = np.ones(best.shape + (3,))
    for topo, colour in TOPOLOGY_COLOURS.items():
        where = best == topo
        rgb[where] = 1 - strength[where][:, None] * (1 - np.array(to_rgb(colour)))
    image = ax.pcolormesh(_edges(tmap.offsets_deg), _edges(tmap.freqs_rad_s), np.transpose(rgb, (1, 0, 2)),
                          shading="flat")
    handles = [Patch(color=TOPOLOGY_COLOURS[t], label=f"{t.upper()} best") for t in tmap.topologies
               if np.any(best == t)]
    if _pea_sea_boundary(tmap, amplitude_index, ax, colors="k", linewidths=2.0) is not None:
        handles.append(Line2D([], [], color="k", lw=2.0, label="PEA = SEA"))
    refs = references or tmap.reference_stiffnesses()
    styles = ({"color": "#5e3c99", "ls": "-"}, {"color": "#5e3c99", "ls": "--"},
              {"color": "#018571", "ls": "-."})
    lo, hi = _edges(tmap.freqs_rad_s)[[0, -1]]
    for (label, (x, w)), style in zip(tmap.natural_lines(refs["k_p"], refs["k_s"]).items(), styles):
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
    bar.ax.set_yticklabels([f"{t:g}" + ("+" if t == FULL_MARGIN else "") for t in ticks])
    return bar


def energy_heatmap(tmap, topology: str, amplitude_index: int = 0, ax=None, norm=None):
    """The optimal (objective) of one topology over offset × frequency, with its optimal stiffness as
    labelled contours (k_p solid, k_s dashed) and the PEA/SEA boundary dotted. Returns the mesh."""
    ax = ax or plt.gca()
    values = tmap.values[topology][:, amplitude_index, :]
    mesh = ax.pcolormesh(_edges(tmap.offsets_deg), _edges(tmap.freqs_rad_s), values.T, cmap="viridis",
                         norm=norm, shading="flat")
    bar = plt.colorbar(mesh, ax=ax, label=tmap.metric)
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
    bad = np.array([[s not in ("", "fixed") and not s.startswith("optimal") for s in row] for row in status])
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


def plot_topology_map(tmap, paths, references: dict | None = None):
    """The selection map and one heat map per topology, for each amplitude (a block of panels each),
    written to every file in ``paths`` (e.g. map.png and map.pdf). Returns the figure."""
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
        for ax, topo in zip(block[1:], tmap.topologies):
            energy_heatmap(tmap, topo, ia, ax, norm)
            ax.set_title(ax.get_title().replace(":", f", θ_a = {tmap.amplitudes_deg[ia]:g}°:", 1), fontsize=9)
        for ax in block[panels:]:
            ax.set_visible(False)
    fig.suptitle(f"{tmap.problem.name}: which actuator for the task θ_o + θ_a sin(ωt), minimising {tmap.metric}")
    fig.tight_layout()
    for path in [paths] if isinstance(paths, (str, bytes)) or hasattr(paths, "suffix") else paths:
        fig.savefig(path, dpi=110)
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
    title = (f"{sim.design.topology.upper()} on {sim.problem.name}: offset {t.get('offset_deg', 0):g} deg, "
             f"{t['freq_rad_s']:g} rad/s, bandwidth {sim.bandwidth_rad_s:g} rad/s — "
             f"{sim.metrics['energy_elec_J']:.4g} J per period "
             f"(inverse dynamics {sim.inverse.metrics['energy_elec_J']:.4g} J)")
    fig.suptitle(title, fontsize=9)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return fig
