"""Spring tolerance (optimise.tolerance): the band's worst and mean against a dense brute force on the
exact model (evaluate_many, not the Case's objective Function), tolerance 0 against today's design, and
the notch case of issue 23 (30°, 15°, 6 rad/s: the SEA's optimum on a reversal kink at k_s ≈ 2.0615)."""

import json
import math

import numpy as np
import pytest

import spring_opt as so
from spring_opt.model.period import evaluate_many
from spring_opt.optimise.case import Case
from spring_opt.optimise.tolerance import Band, Tolerance, band_values, robust_design

NOTCH = so.Trajectory.sinusoid(offset_rad=math.radians(30), amplitude_rad=math.radians(15), freq_rad_s=6.0)
NOTCH_KS = 2.0615  # N·m/rad, the SEA optimum on the reversal kink (issue 23)


def brute_energy(k_p, m_p, c_s, task=NOTCH):
    """Exact electrical energy [J] of each (k_p, m_p, c_s) (broadcast arrays), one evaluate_many call."""
    k_p, m_p, c_s = np.broadcast_arrays(*(np.asarray(v, float).ravel() for v in (k_p, m_p, c_s)))
    return evaluate_many(np.vstack([k_p, m_p, c_s]), task)["energy_elec_J"]


@pytest.fixture(scope="module")
def notch_study():
    return so.design(NOTCH, topologies=("pea", "sea"))


@pytest.fixture(scope="module")
def robust_study():
    return so.design(NOTCH, topologies=("pea", "sea"), tolerance=Tolerance(0.05, math.radians(2.0)))


def test_zero_tolerance_is_todays_design(notch_study):
    zero = so.design(NOTCH, topologies=("pea", "sea"), tolerance=Tolerance(0.0))
    for t, d in notch_study.designs.items():
        z = zero.designs[t]
        assert z.design == d.design and z.fun == d.fun  # bit-identical: the search is skipped
        assert z.tolerance.worst == z.tolerance.mean == d.fun  # a band of one point
        assert "tolerance" not in d.to_dict() and "tolerance" in z.to_dict()


def test_sea_notch_moves_off_and_lowers_the_worst_case(notch_study, robust_study):
    nominal, robust = notch_study.designs["sea"], robust_study.designs["sea"]
    assert nominal.design.k_s == pytest.approx(NOTCH_KS, rel=1e-4)
    r = robust.tolerance
    assert r.nominal_design == nominal.design
    # off the notch: the ±5 % band's worst case balances its two ends (measured k_s 2.076, +0.7 %)
    assert abs(robust.design.k_s / NOTCH_KS - 1) > 3e-3
    assert r.worst < r.nominal_worst * (1 - 2e-3)  # measured −0.29 %
    assert robust.fun >= nominal.fun  # what the robustness costs at the nominal spring (+0.18 %)
    lo, hi = r.band["k_s"]
    assert lo == pytest.approx(robust.design.k_s * 0.95, rel=1e-12) and hi == pytest.approx(robust.design.k_s * 1.05,
                                                                                             rel=1e-12)


@pytest.mark.parametrize("topology", ["sea", "pea"])
def test_band_against_dense_brute_force(robust_study, topology):
    """Worst and mean of the robust design's band against 4001 (SEA) or 101 × 41 (PEA) evenly spaced
    points of the band, at 1e-3: the sampled model's micro-kinks (0.2 % apart, ~1e-4 deep) lie between the
    band's nodes, measured 1.1e-4 in the SEA's worst, 2e-4 in the PEA's mean (5 × 5 trapezoid nodes)."""
    d = robust_study.designs[topology]
    r = d.tolerance
    if topology == "sea":
        k_s = np.linspace(*r.band["k_s"], 4001)
        values = brute_energy(0.0, 0.0, 1 / k_s)
        mean = np.trapezoid(values, k_s) / (k_s[-1] - k_s[0])
    else:
        k_p, theta = np.meshgrid(np.linspace(*r.band["k_p"], 101), np.linspace(*r.band["theta_nl_rad"], 41))
        values = brute_energy(k_p, k_p * theta, 0.0)
        mean = values.mean()  # evenly spaced: the plain mean is the midpoint rule's
    assert r.worst == pytest.approx(values.max(), rel=1e-3)
    assert r.mean == pytest.approx(mean, rel=1e-3)
    assert r.worst <= values.max() * (1 + 1e-9)  # nodes are points of the band: never above its max


def test_pea_worst_case_is_at_a_corner(robust_study):
    """The PEA's energy is a smooth convex-like function of (k_p, m_p): its maximum over the band is at a
    corner of the box; a 101 × 41 grid finds nothing above the corners' max (rel 1e-9)."""
    r = robust_study.designs["pea"].tolerance
    (k0, k1), (t0, t1) = r.band["k_p"], r.band["theta_nl_rad"]
    corners = brute_energy([k0, k0, k1, k1], [k0 * t0, k0 * t1, k1 * t0, k1 * t1], 0.0)
    k_p, theta = np.meshgrid(np.linspace(k0, k1, 101), np.linspace(t0, t1, 41))
    dense = brute_energy(k_p, k_p * theta, 0.0)
    assert dense.max() <= corners.max() * (1 + 1e-9)


@pytest.mark.slow
def test_sea_robust_optimum_against_brute_force_minimax():
    """The robust SEA's worst case against a brute-force minimax: 121 nominal k_s over ±6 % of the notch,
    each band sampled at 801 points. Ours must not be above the brute force's best (beyond 1e-4, its
    sampling) and is its own band's exact worst (within the band nodes' 1.1e-4)."""
    tol = Tolerance(0.05)
    case = Case(so.load_problem(None), NOTCH, "sea")
    nominal = case.point(c_s=1 / NOTCH_KS)
    x, worst, _, _, _, _ = robust_design(case, nominal, tol)
    grid = NOTCH_KS * np.linspace(0.94, 1.06, 121)
    band = np.linspace(0.95, 1.05, 801)
    worst_of = brute_energy(0.0, 0.0, 1 / np.outer(grid, band)).reshape(grid.size, band.size).max(axis=1)
    assert worst <= worst_of.min() * (1 + 1e-4)
    own = brute_energy(0.0, 0.0, 1 / ((1 / x[case.layout.index("c_s")]) * band)).max()
    assert worst == pytest.approx(own, rel=1e-3)


def test_band_nodes_hold_the_kink():
    """An SEA band across the notch holds both sides of the reversal kink, where the energy is lowest."""
    case = Case(so.load_problem(None), NOTCH, "sea")
    band = Band(case, case.point(c_s=1 / 2.1), Tolerance(0.05))
    k_s = 1 / band.columns[case.layout.index("c_s")]
    assert np.min(np.abs(k_s / NOTCH_KS - 1)) < 1e-4
    ((worst, mean, _),) = band_values(case, [case.point(c_s=1 / 2.1)], Tolerance(0.05))
    assert mean < worst


def test_mean_objective_and_bad_input():
    study = so.design(NOTCH, topologies=("sea",), tolerance=Tolerance(0.05, objective="mean"))
    r = study.designs["sea"].tolerance
    assert r.mean <= r.nominal_mean and r.value == r.mean
    for bad in (dict(spring_rel=-0.01), dict(spring_rel=0.6), dict(objective="max"), dict(preload_rad=math.nan)):
        with pytest.raises(so.SpringOptError):
            Tolerance(**bad)
    with pytest.raises(so.SpringOptError, match="Tolerance"):
        so.design(NOTCH, topologies=("sea",), tolerance=0.05)


def test_cli_design_tolerance_table_and_json():
    from cli_runner import run

    text = run(["design", "--offset", "30", "--freq", "6", "--topology", "sea", "--spring-tolerance", "5"])
    assert text.exit_code == 0, text.stderr
    assert "Springs within ± 5 %" in text.stdout and "k_s 2.08 N·m/rad" in text.stdout  # 3 digits at ±5 %
    out = run(["design", "--offset", "30", "--freq", "6", "--topology", "sea", "--spring-tolerance", "5", "--json"])
    data = json.loads(out.stdout)
    r = data["designs"][0]["tolerance"]
    assert data["tolerance"] == {"spring_rel": 0.05, "preload_deg": 0.0, "objective": "worst"}
    assert r["worst"] < r["nominal"]["worst"] and r["nominal"]["design"]["k_s"] == pytest.approx(NOTCH_KS, rel=1e-4)
    nominal = json.loads(run(["design", "--offset", "30", "--freq", "6", "--topology", "sea", "--json"]).stdout)
    assert "tolerance" not in nominal and "tolerance" not in nominal["designs"][0]


@pytest.mark.parametrize("args", [["--spring-tolerance", "-1"], ["--spring-tolerance", "50"],
                                  ["--preload-tolerance", "nan"], ["--tolerance-objective", "mean"]])
def test_cli_bad_tolerance_is_one_line(args):
    from cli_runner import assert_one_error_line, run

    assert_one_error_line(run(["design", "--offset", "30", "--freq", "6", "--topology", "sea", *args]))


def test_map_with_tolerance_columns_resume_and_refusal(tmp_path):
    """A 1 × 2 map with a ±5 % tolerance: its first cell (no warm start) is design()'s robust result
    exactly; map.csv gains the band columns; a resume with another tolerance is refused in one line."""
    from spring_opt.maps.map_store import read_map
    from spring_opt.maps.topology_map import topology_map

    tol = Tolerance(0.05)
    out = tmp_path / "m"
    tmap = topology_map([math.radians(30)], [6.0, 7.0], topologies=("pea", "sea"), out_dir=out, workers=1,
                        plots=False, progress=False, tolerance=tol)
    study = so.design(NOTCH, topologies=("pea", "sea"), tolerance=tol)
    for t in ("pea", "sea"):
        r = study.designs[t]
        assert tmap.values[t][0, 0, 0] == r.fun and tmap.worst[t][0, 0, 0] == r.tolerance.worst
        assert tmap.mean[t][0, 0, 0] == r.tolerance.mean
    assert tmap.best[0, 0, 0] == study.best
    header = (out / "map.csv").read_text().splitlines()[0].split(",")
    assert "sea_worst_energy_elec_J" in header and "pea_mean_energy_elec_J" in header
    back = read_map(out)
    assert back.tolerance == tol and np.array_equal(back.worst["sea"], tmap.worst["sea"])
    again = topology_map([math.radians(30)], [6.0, 7.0], topologies=("pea", "sea"), out_dir=out, workers=1,
                         plots=False, progress=False, tolerance=tol, resume=True)
    assert np.array_equal(again.values["sea"], tmap.values["sea"])
    with pytest.raises(so.SpringOptError, match="another tolerance"):
        topology_map([math.radians(30)], [6.0, 7.0], topologies=("pea", "sea"), out_dir=out, workers=1,
                     plots=False, progress=False, tolerance=Tolerance(0.10), resume=True)
    with pytest.raises(so.SpringOptError, match="another tolerance"):
        topology_map([math.radians(30)], [6.0, 7.0], topologies=("pea", "sea"), out_dir=out, workers=1,
                     plots=False, progress=False, resume=True)


@pytest.mark.slow
def test_select_with_tolerance_ranks_robust_designs():
    """select's full designs use the tolerance: each ranked SEA is off the notch with a lower band
    worst than its nominal optimum, and the ranking is by the band's worst case."""
    selection = so.select(NOTCH, family="RE 40", top=3, topologies=("sea",), tolerance=Tolerance(0.05))
    worsts = [r.result.tolerance.worst for r in selection.ranked]
    assert worsts == sorted(worsts) and len(worsts) == 3
    for r in selection.ranked:
        assert r.result.tolerance.worst < r.result.tolerance.nominal_worst
        assert r.to_dict()["tolerance"]["worst"] == r.result.tolerance.worst
    assert json.loads(json.dumps(selection.to_dict(), allow_nan=False))["tolerance"]["spring_rel"] == 0.05
