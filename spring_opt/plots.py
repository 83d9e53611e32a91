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
