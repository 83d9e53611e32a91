"""Actuator limits beyond voltage and current: motor speed, spring torque, spring deflection.

Each limit is checked against an independent filtered search of the exact model (the model's metrics
Function on a grid, never the optimiser's limit expressions): the design must be feasible and no worse
than the best feasible grid point, and where the limit binds the design must sit on it.
"""

from __future__ import annotations

import json
import math

import numpy as np
import pytest

import spring_opt as so
from spring_opt.errors import SolverWarning
from spring_opt.model.metrics import METRIC_NAMES, named_rows
from spring_opt.model.period import DEFAULT_SAMPLES, FULL_LAYOUT, period_functions
from spring_opt.optimise.objectives import Limits

PROBLEM = so.load_problem()
TASK = so.Trajectory.sinusoid(math.radians(30.0), math.radians(15.0), 6.0)
#: the optimiser's result against the best feasible grid point: the grid is finite, the optimiser is
#: polished on the exact model, so it must be at least as good up to that polish's tolerance
GRID_RTOL = 1e-4
#: Limits.violations tolerates 1e-3 over a limit (the smooth NLP's samples are not the exact ones)
LIMIT_RTOL = 1e-3


def metrics_grid(variables: np.ndarray, task=TASK) -> dict:
    """Exact metrics for a 3×M array of (k_p, m_p, c_s)."""
    fn, _ = period_functions(PROBLEM, task.harmonics, DEFAULT_SAMPLES, False)
    m = variables.shape[1]
    out = np.asarray(fn.map(m)(np.tile(task.parameters()[:, None], (1, m)), variables))
    return named_rows(out, METRIC_NAMES)


def sea_grid(points=4001, task=TASK):
    k_s = np.geomspace(0.1, 1000.0, points)
    return k_s, metrics_grid(FULL_LAYOUT.columns(c_s=1 / k_s), task)


def pea_grid():
    k_p, theta = np.meshgrid(np.linspace(0.0, 20.0, 201), np.radians(np.linspace(-60, 180, 481)), indexing="ij")
    k_p, theta = k_p.ravel(), theta.ravel()
    return k_p, theta, metrics_grid(FULL_LAYOUT.columns(k_p=k_p, m_p=k_p * theta))


def designed(topology, limits, task=TASK):
    return so.design(task, problem=PROBLEM, topologies=(topology,), limits=limits).designs[topology]


@pytest.fixture(scope="module")
def free():
    return so.design(TASK, problem=PROBLEM, topologies=("pea", "sea"))


def test_sea_deflection_limit_is_the_analytic_stiffness(free):
    # the SEA spring carries the link load whatever k_s is (eq. 9), so |T_s / k_s| <= δ is k_s >= T_peak / δ:
    # with the free optimum softer than that, the limited optimum is exactly on it
    torque = free.designs["sea"].metrics["series_spring_torque_peak_Nm"]
    delta = 0.5 * free.designs["sea"].metrics["series_spring_deflection_peak_rad"]
    d = designed("sea", Limits(spring_deflection_rad=delta))
    assert d.feasible and d.solver.success
    assert d.design.k_s == pytest.approx(torque / delta, rel=LIMIT_RTOL)
    k_s, m = sea_grid()
    ok = m["series_spring_torque_peak_Nm"] / k_s <= delta
    assert d.fun <= m["energy_elec_J"][ok].min() * (1 + GRID_RTOL)


def test_sea_motor_speed_limit_binds():
    # at 0°, 15°, 8 rad/s the energy-optimal SEA (k_s 5.27) turns the motor at 26.5 rad/s peak and the
    # slowest SEA (k_s 5.83) at 14.6 rad/s (on the TASK the two coincide near the antiresonance)
    task = so.Trajectory.sinusoid(0.0, math.radians(15.0), 8.0)
    unlimited = designed("sea", Limits(), task)
    limit = 20.0
    assert unlimited.metrics["motor_speed_peak_rad_s"] > limit
    d = designed("sea", Limits(motor_speed_rad_s=limit), task)
    assert d.feasible and d.solver.success
    assert d.fun > unlimited.fun  # it binds: it costs energy
    assert d.metrics["motor_speed_peak_rad_s"] == pytest.approx(limit, rel=LIMIT_RTOL)
    _, m = sea_grid(task=task)
    ok = m["motor_speed_peak_rad_s"] <= limit
    assert d.fun <= m["energy_elec_J"][ok].min() * (1 + GRID_RTOL)


@pytest.mark.parametrize("kind", ["spring_torque_Nm", "spring_deflection_rad"])
def test_pea_spring_limits_bind(free, kind):
    pea = free.designs["pea"]
    metric = {"spring_torque_Nm": "parallel_spring_torque_peak_Nm",
              "spring_deflection_rad": "parallel_spring_deflection_peak_rad"}[kind]
    # a deflection below the task's amplitude leaves only k_p = 0: take 1.3 × the amplitude
    limit = 0.6 * pea.metrics[metric] if kind == "spring_torque_Nm" else 1.3 * TASK.amplitude_rad
    d = designed("pea", Limits(**{kind: limit}))
    assert d.feasible and d.solver.success
    assert d.fun > pea.fun
    assert d.metrics[metric] == pytest.approx(limit, rel=LIMIT_RTOL)
    k_p, _, m = pea_grid()
    torque = m["parallel_spring_torque_peak_Nm"]
    ok = torque <= limit if kind == "spring_torque_Nm" else torque <= limit * k_p
    assert d.fun <= m["energy_elec_J"][ok].min() * (1 + GRID_RTOL)


def test_spea_deflection_limit_holds_for_both_springs(free):
    delta = math.radians(40.0)
    d = designed("spea", Limits(spring_deflection_rad=delta))
    assert d.feasible
    for key in ("series_spring_deflection_peak_rad", "parallel_spring_deflection_peak_rad"):
        if d.metrics.get(key) is not None:
            assert d.metrics[key] <= delta * (1 + LIMIT_RTOL)


@pytest.mark.parametrize("topology, limits, phrase", [
    # the PEA's and the rigid actuator's motor follows the link: n·θ̇ is fixed by the task
    ("pea", Limits(motor_speed_rad_s=100.0), "motor_speed_peak_rad_s 177 rad/s > limit 100 rad/s"),
    ("rigid", Limits(motor_speed_rad_s=100.0), "motor_speed_peak_rad_s 177 rad/s > limit 100 rad/s"),
    # the SEA spring carries the whole link load (2.748 N·m peak) whatever its stiffness
    ("sea", Limits(spring_torque_Nm=1.0), "spring_torque_peak_Nm 2.748 N·m > limit 1 N·m"),
    # a parallel spring deflects at least by the amplitude (15°) unless it has no stiffness: k_p = 0
    # is then the only feasible PEA and it is the rigid actuator
], ids=["pea-speed", "rigid-speed", "sea-torque"])
def test_infeasible_limit_says_which(topology, limits, phrase):
    with pytest.warns(SolverWarning, match="IPOPT") if topology != "rigid" else _no_warning():
        d = designed(topology, limits)
    assert not d.feasible
    assert d.violations == (phrase,)


def test_deflection_below_amplitude_leaves_the_pea_rigid(free):
    d = designed("pea", Limits(spring_deflection_rad=math.radians(10.0)))
    assert d.feasible and d.design.k_p == pytest.approx(0.0, abs=1e-9)
    rigid = so.design(TASK, problem=PROBLEM, topologies=("rigid",)).designs["rigid"]
    assert d.fun == pytest.approx(rigid.fun, rel=1e-9)


def test_deflection_violation_in_degrees():
    text = Limits(spring_deflection_rad=math.radians(10.0)).violations(
        {"series_spring_torque_peak_Nm": 1.0, "series_spring_deflection_peak_rad": math.radians(20.0),
         "voltage_peak_V": 1.0})
    assert text == ["spring_deflection_peak_deg 20 deg > limit 10 deg"]


def test_loose_new_limits_change_nothing(free):
    loose = Limits(motor_speed_rad_s=1e4, spring_torque_Nm=1e3, spring_deflection_rad=10.0)
    s = so.design(TASK, problem=PROBLEM, topologies=("pea", "sea"), limits=loose)
    for t, d in s.designs.items():
        assert d.feasible
        # the same optimum, to the accuracy designs promise (1e-3): with limits the polish walks on to
        # 1e-5 steps, without them it stops at 1e-3 (docs/design.md); measured 8.7e-6 apart
        assert d.fun == pytest.approx(free.designs[t].fun, rel=1e-3)


@pytest.mark.parametrize("kind", ["motor_speed_rad_s", "spring_torque_Nm", "spring_deflection_rad"])
@pytest.mark.parametrize("value", [0.0, -1.0, math.inf, math.nan])
def test_bad_limit_value(kind, value):
    with pytest.raises(so.SpringOptError, match=f"limit {kind} must be positive and finite"):
        Limits(**{kind: value})


class _no_warning:
    def __enter__(self):
        return self

    def __exit__(self, *exc):
        return False


# --- limits in maps ----------------------------------------------------------------------------------

def test_map_with_limits_marks_infeasible_cells_and_equals_design(tmp_path):
    from spring_opt.maps.map_store import read_map
    from spring_opt.maps.topology_map import topology_map

    # 100 rad/s at the motor: the PEA and the rigid actuator follow the link (n·θ̇ = 177 rad/s peak at
    # 6 rad/s) and break it everywhere at ω = 6, but not at ω = 3 (88 rad/s); the SEA can stay below it
    limits = Limits(motor_speed_rad_s=100.0)
    tmap = topology_map([math.radians(30.0)], [3.0, 6.0], amplitudes_rad=[math.radians(15.0)],
                        topologies=("pea", "sea", "rigid"), problem=PROBLEM, workers=1,
                        out_dir=tmp_path, progress=False, limits=limits)
    assert tmap.feasible("pea")[0, 0].tolist() == [True, False]
    assert tmap.feasible("rigid")[0, 0].tolist() == [True, False]
    assert tmap.best[0, 0, 1] == "sea"           # the only feasible topology wins
    for j, freq in enumerate((3.0, 6.0)):        # each cell is design()'s with the same limits
        with pytest.warns() if j else _no_warning():
            s = so.design(so.Trajectory.sinusoid(math.radians(30.0), math.radians(15.0), freq), problem=PROBLEM,
                          topologies=("pea", "sea", "rigid"), limits=limits)
        assert s.best == tmap.best[0, 0, j]
        for t in ("pea", "sea", "rigid"):
            assert tmap.feasible(t)[0, 0, j] == s.designs[t].feasible
            if s.designs[t].feasible:  # an infeasible design's last iterate depends on its start
                assert tmap.values[t][0, 0, j] == pytest.approx(s.designs[t].fun, rel=1e-6)
    again = read_map(tmp_path)                   # the limits survive in map.json
    assert again.limits == limits and again.best.tolist() == tmap.best.tolist()
    assert json.loads((tmp_path / "map.json").read_text())["limits"] == {"motor_speed_rad_s": 100.0}
    assert (tmp_path / "map.png").stat().st_size > 0


def test_map_cell_without_feasible_topology_is_none(tmp_path):
    from spring_opt.maps.topology_map import topology_map

    tmap = topology_map([math.radians(30.0)], [6.0], topologies=("pea", "rigid"), problem=PROBLEM, workers=1,
                        out_dir=tmp_path, progress=False, limits=Limits(motor_speed_rad_s=100.0))
    assert tmap.best[0, 0, 0] == "none" and math.isnan(tmap.margin[0, 0, 0])


def test_resume_with_other_limits_is_refused(tmp_path):
    from spring_opt.maps.topology_map import topology_map

    topology_map([math.radians(30.0)], [6.0], topologies=("rigid",), problem=PROBLEM, workers=1, out_dir=tmp_path,
                 progress=False, limits=Limits(motor_speed_rad_s=100.0))
    with pytest.raises(so.SpringOptError, match="another limits"):
        topology_map([math.radians(30.0)], [6.0], topologies=("rigid",), problem=PROBLEM, workers=1, out_dir=tmp_path,
                     progress=False, resume=True)


@pytest.mark.parametrize("kind, metric", [("current_peak_A", "current_peak_A"), ("current_rms_A", "current_rms_A")])
def test_sea_current_limits_bind(kind, metric):
    # at 0°, 15°, 8 rad/s the energy-optimal SEA (k_s 5.27) draws 0.284 A peak, 0.174 A RMS; softer
    # springs draw down to 0.096 A and 0.080 A: a limit between them binds
    task = so.Trajectory.sinusoid(0.0, math.radians(15.0), 8.0)
    unlimited = designed("sea", Limits(), task)
    _, m = sea_grid(task=task)
    limit = 0.5 * (unlimited.metrics[metric] + m[metric].min())
    d = designed("sea", Limits(**{kind: limit}), task)
    assert d.feasible and d.solver.success
    assert d.fun > unlimited.fun
    assert d.metrics[metric] == pytest.approx(limit, rel=LIMIT_RTOL)
    ok = m[metric] <= limit
    assert d.fun <= m["energy_elec_J"][ok].min() * (1 + GRID_RTOL)
