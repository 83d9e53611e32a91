"""The design variables by name (model/variables.py): every layout, the box a Case derives from it, and
the model's treatment of a topology's absent variables."""

from __future__ import annotations

import math

import casadi as ca
import numpy as np
import pytest

import spring_opt as so
from spring_opt.model.period import FULL_LAYOUT, symbolic_period
from spring_opt.model.topology import TOPOLOGY_SPECS
from spring_opt.model.variables import MODEL_VARIABLES, VARIABLES, layout
from spring_opt.optimise.case import Bounds, Case, objective_identity

PROBLEM = so.load_problem()
TASK = so.Trajectory.sinusoid(offset_rad=math.radians(30), amplitude_rad=math.radians(15), freq_rad_s=6.0)


@pytest.mark.parametrize("gear", [False, True])
@pytest.mark.parametrize("topology", list(TOPOLOGY_SPECS))
def test_layout_names_scales_and_presence(topology, gear):
    """One vector for every topology (so PEA and SEA optima combine into SPEA starts), the gear ratio
    last where it is a variable; the scales are the registry's."""
    lay = TOPOLOGY_SPECS[topology].layout(gear)
    assert lay.names == MODEL_VARIABLES + (("gear_ratio",) if gear else ())
    assert set(lay.present) == set(TOPOLOGY_SPECS[topology].variables) | ({"gear_ratio"} if gear else set())
    assert lay.scales.tolist() == [VARIABLES[n].scale for n in lay.names]
    assert lay.gear is gear
    x = lay.vector(c_s=0.25, gear_ratio=80.0) if gear else lay.vector(c_s=0.25)
    assert lay.values(x)["c_s"] == 0.25 and lay.values(x)["k_p"] == 0.0
    with pytest.raises(KeyError):
        layout().vector(gear_ratio=3.0)  # not a variable of a layout without the gear ratio


@pytest.mark.parametrize("design", [so.Design.from_values("pea", k_p=6.0, theta_nl_rad=0.3),
                                    so.Design.from_values("sea", k_s=4.0),
                                    so.Design.from_values("spea", k_p=2.0, theta_nl_rad=-0.4, k_s=9.0)],
                         ids=["pea", "sea", "spea"])
def test_design_round_trip_through_the_model_variables(design):
    """User values → model variables by name → user values: exact up to the 1/k_s and k_p θ_nl round
    trip (1e-15 relative, two roundings)."""
    back = so.Design.from_model_variables(design.topology, FULL_LAYOUT.values(design.model_variables()))
    assert back.topology == design.topology
    assert back.k_p == design.k_p
    assert math.isclose(back.k_s, design.k_s, rel_tol=1e-15) or back.k_s == design.k_s
    if design.theta_nl_rad is not None:
        assert math.isclose(back.theta_nl_rad, design.theta_nl_rad, rel_tol=1e-15)


def test_absent_variables_are_held_at_zero():
    """A PEA's layout folds c_s away: its period metrics do not move with the c_s input, while the full
    layout's do (the SEA compliance then changes the energy by far more than round-off)."""
    pea = symbolic_period(PROBLEM, 1, 64, False, TOPOLOGY_SPECS["pea"].layout())
    full = symbolic_period(PROBLEM, 1, 64, False, FULL_LAYOUT)
    def energy(sym, c_s):
        fn = ca.Function("e", [sym.trajectory, sym.variables], [sym.metrics["energy_elec_J"]])
        return float(fn(TASK.parameters(), FULL_LAYOUT.vector(k_p=5.0, m_p=1.0, c_s=c_s)))

    assert energy(pea, 0.3) == energy(pea, 0.0)  # exactly: the input is not in the expression
    assert abs(energy(full, 0.3) - energy(full, 0.0)) > 1e-3


def test_case_box_by_name():
    """The box a Case derives: each variable's bounds where the topology has it (k_s as 1/k_s, θ_nl as
    the cone on m_p), 0 where it does not, the gear ratio's where it is a variable, fixed values as
    lower = upper."""
    bounds = Bounds(k_p=(1.0, 50.0), theta_nl_rad=(-1.0, 2.0), k_s=(0.5, 200.0), gear_ratio=(20.0, 300.0))
    sea = Case(PROBLEM, TASK, "sea", bounds=bounds)
    lo, hi = sea.layout.values(sea.lower), sea.layout.values(sea.upper)
    assert (lo["k_p"], hi["k_p"], lo["m_p"], hi["m_p"]) == (0.0, 0.0, 0.0, 0.0)
    assert (lo["c_s"], hi["c_s"]) == (1 / 200.0, 1 / 0.5)
    assert (lo["gear_ratio"], hi["gear_ratio"]) == (20.0, 300.0)
    assert sea.is_free("c_s") and sea.is_free("gear_ratio") and not sea.is_free("k_p")
    pea = Case(PROBLEM, TASK, "pea", bounds=bounds, fixed={"k_p": 10.0})
    lo, hi = pea.layout.values(pea.lower), pea.layout.values(pea.upper)
    assert (lo["k_p"], hi["k_p"]) == (10.0, 10.0)
    assert (lo["m_p"], hi["m_p"]) == (-10.0, 20.0)
    assert (lo["c_s"], hi["c_s"]) == (0.0, 0.0)
    fixed_n = sea.with_gear_ratio(80.0)
    assert fixed_n.gear_ratio == 80.0 and not fixed_n.is_free("gear_ratio")
    assert fixed_n.point(c_s=0.1).tolist() == fixed_n.layout.vector(c_s=0.1, gear_ratio=80.0).tolist()


def test_compile_identity_follows_the_layout():
    """Another layout is another compiled library: the identity names the layout, so a topology's
    Function with the gear ratio as a variable never loads the one without."""
    ids = {objective_identity(PROBLEM, t, "energy_elec", 1, (), gear) for t in TOPOLOGY_SPECS for gear in (False, True)}
    assert len(ids) == 2 * len(TOPOLOGY_SPECS)
    assert repr(TOPOLOGY_SPECS["sea"].layout(True).key) in objective_identity(PROBLEM, "sea", "energy_elec", 1, (), True)


def test_design_values_unchanged_through_a_layout_with_gear():
    """The optimiser's vector with the gear ratio fixed at the problem's n gives the same exact
    objective as the plain model at that n (the gear ratio enters as a variable, not a constant):
    equal to 1e-12 relative, round-off of one division."""
    design = so.Design.from_values("sea", k_s=4.0)
    plain = so.evaluate(design, TASK, problem=PROBLEM).metrics["energy_elec_J"]
    case = Case(PROBLEM, TASK, "sea", bounds=Bounds(gear_ratio=(PROBLEM.gear_ratio, PROBLEM.gear_ratio)))
    value = case.value(case.point(design.model_variables()))
    assert value == pytest.approx(plain, rel=1e-12)
    assert np.isfinite(value)
