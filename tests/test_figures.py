"""What the figures say: labels in words with units, even colour-bar steps, panels that hold the
designs they mark, titles and legends that match what is drawn, legends large enough to read."""

import math
from types import SimpleNamespace

import matplotlib
import numpy as np
import pytest

import spring_opt as so
from spring_opt import plots
from spring_opt.maps.map_store import TopologyMap
from spring_opt.optimise.design import Bounds, design
from spring_opt.paper import figures

TASK = so.Trajectory.sinusoid(math.radians(30), math.radians(15), 6.0)


@pytest.fixture(scope="module")
def study():
    return design(TASK)  # all four topologies; the SPEA wins here


def colour_bar(fig):
    return next(ax for ax in fig.axes if ax.get_label() == "<colorbar>")


def test_landscape_labels_in_words_and_even_colour_bar_ticks(study, tmp_path):
    fig = plots.plot_design_landscape(study, tmp_path / "l.png")
    bar = colour_bar(fig)
    assert bar.get_ylabel() == "electrical energy per period [J]"
    assert fig.axes[1].get_ylabel() == "electrical energy per period [J]"  # the SEA panel
    ticks = [t for t in bar.get_yticks() if bar.get_ylim()[0] <= t <= bar.get_ylim()[1]]
    assert len(ticks) >= 3
    steps = np.diff(ticks)
    np.testing.assert_allclose(steps, steps[0], rtol=1e-9)


def test_landscape_title_says_the_winner_is_not_drawn(study, tmp_path):
    assert study.best not in ("pea", "sea")  # the premise of this task
    title = plots.plot_design_landscape(study, tmp_path / "l.png")._suptitle.get_text()
    assert f"{study.best.upper()} at {study.designs[study.best].fun:.4g}, not drawn here" in title
    assert "PEA and SEA landscapes" in title


def test_landscape_title_of_a_drawn_winner(tmp_path):
    pea_sea = design(TASK, topologies=("pea", "sea"))
    title = plots.plot_design_landscape(pea_sea, tmp_path / "l.png")._suptitle.get_text()
    assert f"{pea_sea.best.upper()} at " in title and "not drawn" not in title


def test_pea_panel_holds_the_optimum_and_the_rule_beyond_the_default_window(tmp_path):
    far = design(TASK, topologies=("pea", "sea"), bounds=Bounds(k_p=(30.0, 60.0)))
    pea = far.designs["pea"].design
    assert pea.k_p >= 30.0  # the premise: outside the 0-20 N·m/rad default window
    fig = plots.plot_design_landscape(far, tmp_path / "l.png")
    ax = fig.axes[0]
    lo, hi = ax.get_ylim()
    assert ax.get_xlim()[1] >= 1.3 * pea.k_p - 1e-9
    for d in (pea, far.rules["pea_rule"].design):
        assert lo <= math.degrees(d.theta_nl_rad) <= hi


def springless_pea_map(problem):
    """2 × 2 cells: the PEA wins everywhere, with k_p = 0 in the first offset's cells."""
    tmap = TopologyMap.empty(np.radians([0.0, 40.0]), np.radians([15.0]), [4.0, 8.0], ("pea", "sea", "rigid"), "energy_elec",
                             problem)
    for io, ia, jf in np.ndindex(*tmap.shape):
        k_p = 0.0 if io == 0 else 6.0
        tmap.set_cell((io, ia, jf), {
            "pea": {"value": 1.0, "k_p": k_p, "theta_nl_deg": None if k_p == 0 else 20.0, "status": "optimal"},
            "sea": {"value": 2.0, "k_s": 4.0, "status": "optimal"},
            "rigid": {"value": 1.0 + 1e-9, "status": "fixed"}})
    return tmap


def test_map_shows_a_springless_pea_as_rigid(problem):
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots()
    plots.topology_selection(springless_pea_map(problem), 0, ax)
    labels = [t.get_text() for t in ax.get_legend().get_texts()]
    plt.close(fig)
    assert "RIGID best (or a PEA with k_p = 0)" in labels
    assert "PEA best" in labels  # the cells at 40° have a real spring


def synthetic_offsets_data():
    """reproduce.offsets_study's shape with made-up curves (no solving): Fig. 4's layout only."""
    o = np.linspace(0, 60, 13)
    fits = (np.array([1e-4, 0, 0.5]), np.array([0, 1e-3, 0.6]))
    curves = {"pea": 0.5 + 1e-4 * o**2, "sea": 0.6 + 1e-3 * o, "points": ([0.5, 0.52, 0.59, 0.7], [0.6] * 4),
              "fit_pea": fits[0], "fit_sea": fits[1], "fit_crossing": SimpleNamespace(threshold_deg=30.0)}
    optimal = {"pea": 0.4 + 1e-4 * o**2, "sea": 0.5 + 1e-3 * o, "offsets_deg": o,
               "crossing": SimpleNamespace(threshold_deg=35.0)}
    return {"offsets_deg": o, "fit_offsets_deg": [0, 15, 30, 45], "fixed": {6.0: curves, 10.0: curves},
            "rules": {6.0: curves, 10.0: curves}, "optimal": {6.0: optimal, 10.0: optimal}}


def test_fig4_legends_are_readable(tmp_path):
    by_reading = {"quasi_static": synthetic_offsets_data(), "paper": synthetic_offsets_data()}
    fig = figures.fig4_figure(by_reading, 36.0)
    sizes = [t.get_fontsize() for ax in fig.axes for t in ax.get_legend().get_texts()]
    matplotlib.pyplot.close(fig)
    assert len(sizes) > 20 and min(sizes) >= figures.WIDE_LEGEND_FONTSIZE >= 10
    path = figures.fig4_offsets(by_reading, tmp_path / "fig4.png", 36.0)
    width, height = matplotlib.image.imread(path).shape[1::-1]
    assert height >= 1600 and width >= 2500  # 150 dpi: the 10-point legends are ~21 px high


def test_save_figure_writes_every_file_and_reports_a_failed_one(tmp_path):
    """plots.save_figure writes several files at once (from forked copies where it can): each file is
    a complete image, and one that cannot be written is an error naming it."""
    import matplotlib.pyplot as plt

    from spring_opt.plots import save_figure

    fig, ax = plt.subplots()
    ax.plot([0, 1], [0, 1])
    paths = [tmp_path / "a.png", tmp_path / "a.pdf", tmp_path / "b.png"]
    save_figure(fig, paths)
    assert paths[0].read_bytes()[:4] == b"\x89PNG" and paths[2].read_bytes()[:4] == b"\x89PNG"
    assert paths[1].read_bytes()[:5] == b"%PDF-" and paths[1].read_bytes().rstrip().endswith(b"%%EOF")
    missing = tmp_path / "no such folder" / "c.pdf"
    with pytest.raises(OSError, match="c.pdf"):
        save_figure(fig, [tmp_path / "d.png", missing])
    assert (tmp_path / "d.png").exists()
    plt.close(fig)


def test_axis_labels_come_from_the_one_metric_table():
    """plots' axis labels, now read from model.metrics.METRIC_LABELS (the command line's table too):
    the words they had, with the unit; every metric of evaluate() has a label."""
    from spring_opt.model.metrics import METRIC_LABELS, METRIC_NAMES, axis_label

    expected = {"energy_elec_J": "electrical energy per period [J]",
                "energy_elec_noregen_J": "electrical energy per period, no regeneration [J]",
                "energy_mech_J": "mechanical energy per period [J]",
                "peak_mech_power_W": "peak mechanical power [W]",
                "current_rms_A": "RMS current [A]"}
    assert {m: axis_label(m) for m in expected} == expected  # exact: the labels plots.py wrote before
    assert axis_label("no_such_metric") == "no_such_metric"  # exact: an unknown name is shown as it is
    assert set(METRIC_NAMES) <= set(METRIC_LABELS)  # exact: no metric without its label


def test_hatched_runs_draw_the_same_pixels_as_hatched_cells(tmp_path):
    """_hatch_cells draws each run of masked cells along a frequency column as one rectangle: the
    same PNG, pixel for pixel, as one rectangle a cell (the hatch pattern lies on the canvas), and the
    rectangles cover exactly the masked cells."""
    from matplotlib.collections import PatchCollection
    from matplotlib.patches import Rectangle

    rng = np.random.default_rng(3)
    mask = rng.random((9, 13)) < 0.45
    tmap = SimpleNamespace(offsets_deg=np.linspace(0.0, 60.0, 9), freqs_rad_s=np.linspace(2.0, 12.0, 13))
    x, y = plots._edges(tmap.offsets_deg), plots._edges(tmap.freqs_rad_s)
    images = []
    for merged in (True, False):
        fig, ax = matplotlib.pyplot.subplots(figsize=(4, 3))
        ax.set_xlim(x[0], x[-1])
        ax.set_ylim(y[0], y[-1])
        if merged:
            assert plots._hatch_cells(ax, tmap, mask)
            rectangles = ax.collections[0].get_paths()
            area = sum(abs(np.prod(np.ptp(p.vertices, axis=0))) for p in rectangles)
            cells = np.outer(np.diff(x), np.diff(y))
            assert len(rectangles) < mask.sum()
            assert area == pytest.approx(cells[mask].sum(), rel=1e-12)
        else:
            cells = [Rectangle((x[i], y[j]), x[i + 1] - x[i], y[j + 1] - y[j]) for i, j in np.argwhere(mask)]
            ax.add_collection(PatchCollection(cells, facecolor="none", edgecolor="0.35", linewidth=0.0, hatch="xxx"))
        plots.laid_out(fig)
        fig.savefig(tmp_path / f"{merged}.png", dpi=80)
        matplotlib.pyplot.close(fig)
        images.append(matplotlib.image.imread(tmp_path / f"{merged}.png"))
    np.testing.assert_array_equal(images[0], images[1])


def test_a_laid_out_figure_is_drawn_once_when_saved(tmp_path, monkeypatch):
    """laid_out leaves no layout engine on the figure, so savefig draws it once, not twice (a
    tight_layout's placeholder engine makes matplotlib draw before it writes)."""
    import matplotlib.figure

    fig, ax = matplotlib.pyplot.subplots()
    matplotlib.pyplot.colorbar(ax.pcolormesh(np.arange(12.0).reshape(3, 4)), ax=ax)
    draws = []
    original = matplotlib.figure.Figure.draw
    monkeypatch.setattr(matplotlib.figure.Figure, "draw", lambda self, renderer: draws.append(1) or original(self, renderer))
    fig.tight_layout()
    fig.savefig(tmp_path / "twice.png")
    assert len(draws) == 2  # the premise: what tight_layout alone leaves
    draws.clear()
    plots.laid_out(fig)
    assert fig.get_layout_engine() is None
    fig.savefig(tmp_path / "once.png")
    assert len(draws) == 1
    matplotlib.pyplot.close(fig)
