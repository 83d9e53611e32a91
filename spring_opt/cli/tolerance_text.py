"""Text of a spring tolerance (optimise.tolerance): one table of the robust designs' bands beside their
nominal optima's, springs printed to the digits the tolerance justifies (``Tolerance.significant_digits``)."""

from __future__ import annotations

import math

import click


def _g(value: float, digits: int) -> str:
    return "inf" if not math.isfinite(value) else f"{value:.{digits}g}"


def band_text(band: dict, digits: int) -> str:
    """The band's intervals with units, θ_nl in degrees."""
    parts = []
    for key, label, unit in (("k_p", "k_p", "N·m/rad"), ("theta_nl_rad", "theta_nl", "deg"),
                             ("preload_Nm", "preload", "N·m"), ("k_s", "k_s", "N·m/rad")):
        if key in band:
            lo, hi = band[key]
            if key == "theta_nl_rad":
                if lo == hi:
                    continue  # no preload tolerance
                lo, hi = math.degrees(lo), math.degrees(hi)
                parts.append(f"{label} {lo:.1f}..{hi:.1f} {unit}")
            else:
                parts.append(f"{label} {_g(lo, digits)}..{_g(hi, digits)} {unit}")
    return ", ".join(parts) or "no spring"


def print_tolerance(designs, metric: str, design_text, labels=None) -> None:
    """The tolerance table of ``designs`` (TopologyDesign with ``tolerance``): robust design, its nominal
    value, worst and mean over the band, the band, and the nominal optimum's worst case.
    ``design_text(design, gear_ratio, digits)``: the design cell; ``labels``: the first column (default
    the topologies)."""
    designs = list(designs)
    labels = [d.topology for d in designs] if labels is None else list(labels)
    kept = [(label, d) for label, d in zip(labels, designs, strict=True) if d.tolerance is not None and d.tolerance.band]
    results = [d for _, d in kept]
    if not results:
        return
    tol = results[0].tolerance.tolerance
    digits = tol.significant_digits
    preload = f", theta_nl ± {math.degrees(tol.preload_rad):g} deg" if tol.preload_rad > 0 else ""
    click.echo(f"\nSprings within ± {100 * tol.spring_rel:g} %{preload}; designs minimise the band's {tol.objective} "
               f"{metric} (springs to {digits} significant digits):")
    rows = [("topology", "robust design", "nominal", "band worst", "band mean", "band",
             "nominal optimum: worst", "robust saves")]
    for label, d in kept:
        r = d.tolerance
        saves = (f"{100 * (1 - r.value / r.nominal_value):.2f} %"
                 if math.isfinite(r.value) and math.isfinite(r.nominal_value) and r.nominal_value > 0 else "-")
        rows.append((label, design_text(d.design, d.gear_ratio, digits), f"{d.fun:.4g}", _g(r.worst, 4),
                     _g(r.mean, 4), band_text(r.band, digits), _g(r.nominal_worst, 4), saves))
    widths = [max(len(row[i]) for row in rows) for i in range(len(rows[0]))]
    for row in rows:
        click.echo("  ".join(cell.ljust(w) for cell, w in zip(row, widths, strict=True)).rstrip())
