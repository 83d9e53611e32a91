"""The paper's figures, drawn from a reproduction's results: the Fig. 2 and Fig. 3 surfaces, Fig. 4
(energy against offset), the threshold against frequency, Figs. 6/7 (the experimental grid), the
threshold-assumption bars and the two topology maps (plots.plot_topology_map).

``reproduction_figures(rep, out_dir)`` writes them all as PNG; each function below draws one. The
colours, edges and levels, and matplotlib's backend, come from plots.py.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from ..plots import TOPOLOGY_COLOURS, _edges, _nice_levels, _written, laid_out, plot_topology_map, plt

#: Legend font size of the wide multi-panel figures (Fig. 4: 1800 px wide at 100 dpi made 7 points unreadable).
WIDE_LEGEND_FONTSIZE = 10

#: Line styles of the natural frequencies in the Fig. 2/3 equivalents (the paper: grey, black, white).
_NATURAL_STYLES = {"omega_rs": ("0.6", "-", "ω_rs,PEA"), "omega_rl": ("k", "-", "ω_rl,PEA"),
                   "omega_r1": ("0.6", "-", "ω_r1,SEA"), "omega_r2": ("k", "-", "ω_r2,SEA"),
                   "omega_a": ("w", "-", "ω_a,SEA")}


def metric_surface(offsets_deg, freqs, values, ax=None, label: str = "", log: bool = True, lines=None,
                   tuned_offset_deg=None, marks=()):
    """One metric over offset × frequency (x: offset, y: frequency), natural-frequency ``lines``
    ({key: ω(offset)} with key in _NATURAL_STYLES, plus "offsets_deg"), a vertical line at the tuned
    offset and ``marks`` [(offset, ω, text)]. Returns the mesh."""
    from matplotlib.colors import LogNorm

    ax = ax or plt.gca()
    v = np.asarray(values)
    norm = LogNorm(np.nanmin(v[v > 0]), np.nanmax(v)) if log and np.nanmin(v) > 0 else None
    mesh = ax.pcolormesh(_edges(offsets_deg), _edges(freqs), v.T, cmap="viridis", norm=norm, shading="flat")
    plt.colorbar(mesh, ax=ax, label=label)
    ax.contour(offsets_deg, freqs, v.T, levels=_nice_levels(v, log, 8), colors="w", linewidths=0.4, alpha=0.6)
    if lines is not None:
        for key, (colour, style, text) in _NATURAL_STYLES.items():
            if key in lines:
                ax.plot(lines["offsets_deg"], lines[key], color=colour, ls=style, lw=1.6, label=text)
    if tuned_offset_deg is not None:
        ax.axvline(tuned_offset_deg, color="w", ls="--", lw=1.4, label=f"tuned offset {tuned_offset_deg:g}°")
    for o, w, text in marks:
        ax.plot(o, w, "r*", ms=10, mec="k", mew=0.5)
        ax.annotate(text, (o, w), xytext=(4, 4), textcoords="offset points", color="r", fontsize=7)
    ax.set_xlim(_edges(offsets_deg)[[0, -1]])
    ax.set_ylim(_edges(freqs)[[0, -1]])
    ax.set_xlabel("offset θ_o [deg]")
    ax.set_ylabel("frequency ω [rad/s]")
    return mesh


_SURFACE_METRICS = (("peak_mech_power_W", "peak mech. power [W]"), ("energy_mech_J", "mech. energy [J]"),
                    ("energy_elec_J", "elec. energy [J]"))


def _three_surfaces(data, title, path, tuned_offset_deg=None, marks_at=None):
    fig, axes = plt.subplots(1, 3, figsize=(16, 4.6))
    for ax, (key, label) in zip(axes, _SURFACE_METRICS, strict=True):
        marks = marks_at(key) if marks_at else ()
        metric_surface(data["offsets_deg"], data["freqs"], data["grid"][key], ax, label, True, data["lines"],
                       tuned_offset_deg, marks)
        ax.set_title(label, fontsize=9)
    axes[0].legend(loc="upper left", fontsize=7, framealpha=0.6)
    fig.suptitle(title, fontsize=10)
    _written(fig, path, dpi=100)
    return path


def fig2_pea(data, path, tuned_offset_deg: float):
    """Fig. 2 equivalent for one PEA stiffness (studies.pea_study), written to ``path``."""
    def marks(key):
        if key == "peak_mech_power_W":
            return [(tuned_offset_deg, w, f"{w:.2f}") for w in data["peak_power_local_minima"]]
        w, _ = data["argmin"][key]
        return [(tuned_offset_deg, w, f"{w:.2f}")]

    title = (f"PEA, k_p = {data['k_p']:g} N·m/rad, θ_nl = {data['theta_nl_deg']:.2f}° (eq. 7 for "
             f"{tuned_offset_deg:g}°): ω_rs = {data['omega_rs']:.2f}, ω_rl = {data['omega_rl']:.2f} rad/s at "
             f"{tuned_offset_deg:g}°; stars: minima over frequency at the tuned offset")
    return _three_surfaces(data, title, path, tuned_offset_deg, marks)


def fig3_sea(data, path, reading: str = ""):
    """Fig. 3 equivalent (studies.sea_study), written to ``path``; ``reading`` of the link reversals
    named in the title."""
    def marks(key):
        o = data["minima_offsets_deg"]
        pick = [i for i, x in enumerate(o) if x in (0.0, 10.0, 25.0)]
        return [(o[i], data["minima"][key][i], f"{data['minima'][key][i]:.2f}") for i in pick] \
            if key in data["minima"] else ()

    title = (f"{reading + ' reading of the link reversals. ' if reading else ''}"
             f"SEA, k_s = {data['k_s']:g} N·m/rad: ω_r1 = {data['omega_r1']:.2f}, ω_r2 = {data['omega_r2']:.2f}, "
             f"ω_a = {data['omega_a0']:.2f} rad/s at 0°; stars: minima near ω_a")
    return _three_surfaces(data, title, path, None, marks)


def offsets_panel(offsets_deg, pea, sea, fit_offsets, points, fits, crossing, ax=None, title="", labels=("PEA", "SEA"),
                  threshold_deg=None):
    """Electrical energy against offset: curves, the points at the fit offsets, second-order fits and
    their crossing (a Crossing-like object with ``threshold_deg``). Returns the axes."""
    ax = ax or plt.gca()
    grid = np.linspace(0, max(offsets_deg), 400)
    for curve, pts, fit, colour, label in zip((pea, sea), points, fits, (TOPOLOGY_COLOURS["pea"],
                                                                        TOPOLOGY_COLOURS["sea"]), labels, strict=True):
        if curve is not None:
            ax.plot(offsets_deg, curve, color=colour, lw=1.0, alpha=0.7, label=f"{label}")
        ax.plot(fit_offsets, pts, "o", color=colour, mec="k")
        ax.plot(grid, np.polyval(fit, grid), "--", color=colour, lw=1.2, label=f"{label}: 2nd-order fit")
    if crossing is not None and crossing.threshold_deg is not None:
        ax.axvline(crossing.threshold_deg, color="k", ls=":", lw=1.2,
                   label=f"fits cross {crossing.threshold_deg:.1f}°")
    if threshold_deg is not None:
        ax.axvline(threshold_deg, color="r", ls="-", lw=0.8, alpha=0.6, label=f"paper {threshold_deg:g}°")
    ax.set_xlabel("offset θ_o [deg]")
    ax.set_ylabel("electrical energy per period [J]")
    ax.set_title(title, fontsize=9)
    ax.set_xlim(0, max(offsets_deg))
    ax.legend(fontsize=WIDE_LEGEND_FONTSIZE, loc="upper left")
    return ax


def fig4_offsets(by_reading: dict, path, threshold_deg: float):
    """Fig. 4 equivalent (fig4_figure) written to ``path``; returns ``path``."""
    fig = fig4_figure(by_reading, threshold_deg)
    fig.savefig(path, dpi=150)
    plt.close(fig)
    return path


def fig4_figure(by_reading: dict, threshold_deg: float):
    """Fig. 4 equivalent, one row per reading of the link reversals ({reading: offsets.offsets_study}):
    (F) fixed springs, then (R) and (O) per frequency; returns the figure."""
    readings = list(by_reading)
    freqs = list(by_reading[readings[0]]["rules"])
    fig, axes = plt.subplots(len(readings), 1 + len(freqs), figsize=(6.5 * (1 + len(freqs)), 6.0 * len(readings)),
                             squeeze=False)
    for row, reading in zip(axes, readings, strict=True):
        offsets_data = by_reading[reading]
        o = offsets_data["offsets_deg"]
        fo = offsets_data["fit_offsets_deg"]
        ks = list(offsets_data["fixed"])
        d = offsets_data["fixed"][ks[0]]
        offsets_panel(o, d["pea"], d["sea"], fo, d["points"], (d["fit_pea"], d["fit_sea"]), d["fit_crossing"],
                      row[0], f"{reading} reading: (F) PEA k_p = {ks[0]:g} at ω_rs(θ_o), SEA k_s = 4 at ω_a(θ_o)",
                      (f"PEA k_p = {ks[0]:g}", "SEA k_s = 4"), threshold_deg)
        for k in ks[1:]:
            e = offsets_data["fixed"][k]
            row[0].plot(o, e["pea"], color=TOPOLOGY_COLOURS["pea"], ls="-.", lw=1.0, label=f"PEA k_p = {k:g}")
        row[0].legend(fontsize=WIDE_LEGEND_FONTSIZE, loc="upper left")
        for ax, f in zip(row[1:], freqs, strict=True):
            r, opt = offsets_data["rules"][f], offsets_data["optimal"][f]
            offsets_panel(o, r["pea"], r["sea"], fo, r["points"], (r["fit_pea"], r["fit_sea"]), r["fit_crossing"],
                          ax, f"{reading} reading: task at {f:g} rad/s, (R) rules (thin) and (O) optimal (thick)",
                          ("PEA rule", "SEA rule"), threshold_deg)
            for curve, colour, label in ((opt["pea"], TOPOLOGY_COLOURS["pea"], "PEA optimal"),
                                         (opt["sea"], TOPOLOGY_COLOURS["sea"], "SEA optimal")):
                ax.plot(opt["offsets_deg"], curve, "-", color=colour, lw=2.4, label=label)
            if opt["crossing"].threshold_deg is not None:
                ax.axvline(opt["crossing"].threshold_deg, color="k", ls="-", lw=1.0,
                           label=f"optimal cross {opt['crossing'].threshold_deg:.1f}°")
            ax.legend(fontsize=WIDE_LEGEND_FONTSIZE, loc="upper left")
    top = max(ax.get_ylim()[1] for ax in axes.ravel())  # one energy scale: the readings compare
    for ax in axes.ravel():
        ax.set_ylim(0, top)
    fig.suptitle("Minimum electrical energy against offset (θ_a = 15°); points at 0/15/30/45° with the paper's "
                 "second-order fits; one row per reading of the link reversals (docs/model.md)", fontsize=12)
    laid_out(fig)
    return fig


def threshold_frequency(by_reading: dict, path, threshold_deg: float, hi: float = 90.0):
    """Threshold offset against task frequency, one pair of curves per reading of the link reversals
    ({reading: offsets.threshold_against_frequency})."""
    fig, ax = plt.subplots(figsize=(7.5, 4.6))
    for (reading, data), ls in zip(by_reading.items(), ("-", "--", ":")):  # noqa: B905 (up to three readings)
        for freqs, crossings, marker, colour, label in (
                (data["rule_freqs"], data["rules"], "", "C0", "(R) paper's rules"),
                (data["optimal_freqs"], data["optimal"], "o", "C1", "(O) optimal designs")):
            y = [c.value_for_frequency_search(hi) for c in crossings]
            ax.plot(freqs, y, marker=marker, ls=ls, color=colour, label=f"{label}, {reading} reading", lw=1.5, ms=4)
    ax.axhline(threshold_deg, color="r", lw=0.8, label=f"paper {threshold_deg:g}°")
    ax.set_ylim(-2, hi + 2)
    ax.set_xlabel("task frequency ω [rad/s]")
    ax.set_ylabel("PEA better above θ_o [deg]")
    ax.set_title(f"PEA/SEA threshold against frequency (0: PEA better everywhere, {hi:g}: SEA better up to {hi:g}°),\n"
                 "in each reading of the link reversals (docs/model.md)", fontsize=9)
    ax.legend(fontsize=8)
    _written(fig, path, dpi=100)
    return path


def experiment_grid(data, quotes, path, pea_k_p: float, sea_other: tuple | None = None):
    """Figs. 6/7 equivalent: model energy against frequency per offset (lines), the quoted experimental
    values as markers. ``quotes``: {"pea": [(offset, ω, J)], "sea": [...]}. ``sea_other``: (label, SEA
    grid) of another reading, dashed in the SEA panel (``data`` solid, labelled by ``data["reading"]``)."""
    fig, axes = plt.subplots(1, 2, figsize=(12, 4.4))
    cmap = plt.get_cmap("viridis")
    o, w = data["offsets_deg"], data["freqs"]
    for ax, values, key, title in ((axes[0], data["pea"][pea_k_p], "pea",
                                    f"PEA k_p = {pea_k_p:g}, tuned for 10° (Fig. 6)"),
                                   (axes[1], data["sea"], "sea", "SEA k_s = 4 (Fig. 7)" + (
                                       f": {data.get('reading')} solid, {sea_other[0]} dashed" if sea_other else ""))):
        for i, off in enumerate(o):
            ax.plot(w, values[i], "o-", color=cmap(i / max(len(o) - 1, 1)), ms=3, lw=1, label=f"model {off:g}°")
            if key == "sea" and sea_other:
                ax.plot(w, sea_other[1][i], "s--", color=cmap(i / max(len(o) - 1, 1)), ms=3, lw=1)
        for off, freq, energy in quotes[key]:
            i = int(np.argmin(np.abs(o - off)))
            ax.plot(freq, energy, "D", ms=9, color=cmap(i / max(len(o) - 1, 1)), mec="r", mew=1.5)
            ax.annotate(f"exp. {energy:g} J ({off:g}°)", (freq, energy), xytext=(6, -10), textcoords="offset points",
                        fontsize=7, color="r")
        ax.set_xlabel("frequency ω [rad/s]")
        ax.set_ylabel("electrical energy per period [J]")
        ax.set_title(title, fontsize=9)
        ax.legend(fontsize=6, ncol=2)
    _written(fig, path, dpi=100)
    return path


def sensitivity_bars(labels, series: dict, path, threshold_deg: float, title: str, hi: float = 90.0):
    """Grouped horizontal bars: the threshold under each variant, one bar per series ({name: values});
    None (no crossing, or not computed) drawn as a pale stub marked 'none'."""
    fig, ax = plt.subplots(figsize=(9, 0.45 * len(labels) + 1.6))
    y = np.arange(len(labels))[::-1].astype(float)
    height = 0.8 / max(len(series), 1)
    colours = (TOPOLOGY_COLOURS["sea"], TOPOLOGY_COLOURS["pea"], TOPOLOGY_COLOURS["spea"], "#7f7f7f")
    for k, ((name, values), colour) in enumerate(zip(series.items(), colours)):  # noqa: B905 (up to four series)
        yk = y + 0.4 - (k + 0.5) * height
        v = np.array([hi if x is None else x for x in values], float)
        ax.barh(yk, v, height=height * 0.95, color=[colour if x is not None else "#dddddd" for x in values],
                label=name)
        for yi, x in zip(yk, values, strict=True):
            ax.text((hi if x is None else x) + 0.5, yi, "none" if x is None else f"{x:.1f}°", va="center", fontsize=6)
    ax.axvline(threshold_deg, color="r", lw=1.0, label=f"paper {threshold_deg:g}°")
    ax.set_yticks(y, labels, fontsize=7)
    ax.set_xlim(0, hi + 10)
    ax.set_xlabel("PEA better than SEA above θ_o [deg] ('none': SEA better up to 90°)")
    ax.set_title(title, fontsize=9, loc="left")
    ax.legend(fontsize=7, loc="upper center", bbox_to_anchor=(0.4, -0.09), ncol=2, frameon=False)
    _written(fig, path, dpi=100)
    return path


def reproduction_figures(rep, out_dir) -> dict:
    """Every figure of the reproduction report (reproduction.Reproduction) as PNG in ``out_dir``; returns
    {name: path}."""
    out = Path(out_dir)
    r = rep.results
    figures = {}
    tuned = rep.quotes["tuned_offset_deg"]
    threshold = rep.quotes["threshold_deg"]
    for k_p, data in r["pea"].items():
        figures[f"fig2_{k_p:g}"] = fig2_pea(data, out / f"fig2_pea_kp{k_p:g}.png", tuned)
    rr = r["readings"]
    first, *others = rr
    for reading, d in rr.items():
        figures[f"fig3_{reading}"] = fig3_sea(d["sea"], out / f"fig3_sea_ks4_{reading}.png", reading)
    figures["fig4"] = fig4_offsets({x: d["offsets"] for x, d in rr.items()}, out / "fig4_offsets.png", threshold)
    figures["threshold_freq"] = threshold_frequency({x: d["threshold_freq"] for x, d in rr.items()},
                                                    out / "threshold_frequency.png", threshold)
    quotes = {"pea": rep.quotes["pea"], "sea": rep.quotes["sea"]}
    k_pea = list(r["experiment"]["pea"])[-1]
    figures["experiment"] = experiment_grid(
        dict(rr[first]["experiment"], reading=first), quotes, out / "fig6_7_experiment.png", k_pea,
        (others[0], rr[others[0]]["experiment"]["sea"]) if others else None)
    sens = r["sensitivity"]["rows"]
    def value(c):  # PEA better everywhere: 0; SEA better everywhere: None ('none')
        return None if c.regime == "sea_everywhere" else c.value_for_frequency_search(90.0)

    series = {"(F) fixed springs, the paper's fits": [value(row["fixed_fit"]) for row in sens]}
    for key in [k for k in sens[0] if k.startswith("optimal_") and all(k in row for row in sens)]:
        series[f"(O) optimal designs, {key.split('_')[1]} rad/s"] = [value(row[key]) for row in sens]
    figures["sensitivity"] = sensitivity_bars([row["label"] for row in sens], series, out / "sensitivity.png",
                                              threshold, "PEA/SEA threshold, one assumption changed at a time")
    for reading, d in rr.items():
        m = d.get("map")
        if m is None:
            continue
        path = out / f"map_{reading}.png"
        title = f"{reading} reading of the link reversals: which actuator, minimising energy_elec"
        plot_topology_map(m["tmap"], [path], title=f"{m['tmap'].problem.name}, {title}")
        figures[f"map_{reading}"] = path
    return figures
