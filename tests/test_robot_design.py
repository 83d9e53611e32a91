"""design_robot (robot/design.py) against independent answers on the two-joint leg.

* Global optimality: a grid over every free variable (k_p on a square-root scale, θ_nl, log k_s, k_b,
  x_0) on the same exact model, then scipy's Nelder–Mead from the best grid points (``brute_force``);
  ours must be at least as good to 1e-3 relative (issue 20, section 10).
* Decoupled = coupled: the assembled per-joint optima against one search over all the
  configuration's variables.
* The convex start: the exact η = 1 energy is a quadratic (checked at random points), and the cvxpy
  minimiser equals the exact η = 1 model's optimum found by scipy from elsewhere.
* The CLI: one-line errors and parseable --json.
"""

from __future__ import annotations

import itertools
import json
import math
import warnings

import numpy as np
import pytest
from cli_runner import assert_one_error_line, run
from scipy.optimize import minimize

from spring_opt.robot import design as rd
from spring_opt.robot.springs import Biarticular
from spring_opt.robot.task import load_joint_trajectory
from spring_opt.robot.urdf import load_robot

#: Relative accuracy against the brute force: the issue's target; the brute force itself stops at
#: Nelder–Mead's fatol 1e-9 of the energy, well below it.
RTOL = 1e-3


#: A two-harmonic gait of the leg's shape (hip −15..25°, knee −5..53°, 1.1 s): 256 samples a period
#: instead of the walking cycle's 512, so the brute forces stay in the default run.
LEG_GAIT_K2 = """name = "two-harmonic gait"
period_s = 1.1
[joint.hip]
mean_deg = 5.0
cos_deg = [20.0, 0.0]
sin_deg = [0.0, -2.0]
[joint.knee]
mean_deg = 25.0
cos_deg = [-10.0, 8.0]
sin_deg = [-22.0, 5.0]
"""


@pytest.fixture(scope="module")
def leg(tmp_path_factory):
    """The leg on the two-harmonic gait."""
    robot = load_robot("leg")
    path = tmp_path_factory.mktemp("gait") / "gait.toml"
    path.write_text(LEG_GAIT_K2)
    return robot, load_joint_trajectory(str(path), robot=robot)


@pytest.fixture(scope="module")
def walk():
    """The leg on its walking cycle (problems/robots/leg_walk.csv, K = 4)."""
    robot = load_robot("leg")
    return robot, load_joint_trajectory("leg_walk", robot=robot)


# --- the brute force: grid + scipy on the same exact model -------------------------------------------------

def _grids(model: rd._Model, box: rd.Box, points: dict) -> list:
    """Per free "group" (a stiffness with its preload ratio, or a compliance) the grid of its values in
    the user's variables: (indices, list of value tuples)."""
    groups = []
    free = set(box.free.tolist())
    for k, m, lo, hi in box.cones:
        if k in free:
            k_hi = box.upper[k]
            # 0 and log-spaced up to the bound: soft springs need detail (the leg's k_b ~ 1e3 of 1e5 N/m)
            stiffness = np.concatenate([[0.0], k_hi * np.geomspace(1e-4, 1.0, points["stiffness"] - 1)])
            ratio = np.linspace(lo, hi, points["ratio"])
            groups.append(((k, m), [(s, s * r) for s in stiffness for r in ratio]))
    for i, name in enumerate(box.names):
        if name.endswith(".c_s") and i in free:
            groups.append(((i,), [(c,) for c in np.geomspace(box.lower[i], box.upper[i], points["compliance"])]))
    return groups


def brute_force(model: rd._Model, goal: rd._Objective, box: rd.Box, points=None, polish: int = 2):
    """The best exact value over the grid of every free variable, then bounded Nelder–Mead from the
    ``polish`` best grid points (k / its scale, θ = m/k, log c coordinates; distinct basins are rare on
    the leg). Returns (value, x)."""
    points = points or {"stiffness": 7, "ratio": 9, "compliance": 21}
    groups = _grids(model, box, points)
    designs = []
    for combo in itertools.product(*[values for _, values in groups]):
        x = box.clip(box.lower)
        for (indices, _), values in zip(groups, combo, strict=True):
            x[list(indices)] = values
        designs.append(x)
    designs = np.array(designs)
    values = np.concatenate([goal.values(model, chunk.T) for chunk in np.array_split(designs, max(1, len(designs) // 4000))])
    best_value, best_x = math.inf, None

    def unpack(y):
        x = box.clip(box.lower)
        j = 0
        for indices, _ in groups:
            if len(indices) == 2:
                k, m = indices
                x[k] = y[j] * box.scales[k]
                x[m] = x[k] * y[j + 1]
                j += 2
            else:
                x[indices[0]] = 10 ** y[j]
                j += 1
        return box.clip(x)

    def pack(x):
        y = []
        for indices, _ in groups:
            if len(indices) == 2:
                k, m = indices
                y += [x[k] / box.scales[k], x[m] / x[k] if x[k] > 0 else 0.0]
            else:
                y.append(math.log10(x[indices[0]]))
        return np.array(y)

    bounds = []
    for indices, _ in groups:
        if len(indices) == 2:
            k, m = indices
            cone = next(c for c in box.cones if c[0] == k)
            bounds += [(box.lower[k] / box.scales[k], box.upper[k] / box.scales[k]), (cone[2], cone[3])]
        else:
            bounds.append((math.log10(box.lower[indices[0]]), math.log10(box.upper[indices[0]])))
    for i in np.argsort(values)[:polish]:
        with np.errstate(invalid="ignore"):   # +inf where a limit breaks: Nelder–Mead's differences of them
            res = _nelder_mead(goal, model, unpack, pack(designs[i]), bounds, abs(values[i]))
        if res.fun < best_value:
            best_value, best_x = float(res.fun), unpack(res.x)
    return best_value, best_x


def _nelder_mead(goal, model, unpack, y0, bounds, value):
    return minimize(lambda y: float(goal.values(model, unpack(y)[:, None])[0]), y0,
                    method="Nelder-Mead", bounds=bounds,
                    options={"xatol": 1e-7, "fatol": 1e-9 * value, "maxfev": 4000})


def _study_entry(study, configuration, springs=()):
    return next(r for r in study.ranked if r.configuration == configuration
                and tuple(s.name for s in r.biarticular) == tuple(s.name for s in springs))


@pytest.mark.parametrize("configuration", [{"hip": "pea", "knee": "pea"}, {"hip": "pea", "knee": "sea"}])
def test_monoarticular_optimum_is_global(leg, configuration):
    robot, task = leg
    study = rd.design_robot(robot, task, configurations=[configuration], biarticular=[])
    ours = _study_entry(study, configuration)
    model = rd._model(robot, task, tuple(configuration.items()), (), "separate")
    goal = rd._Objective("energy_elec_J", ())
    box = rd._box(model.names, configuration, ())
    brute, _ = brute_force(model, goal, box, points={"stiffness": 6, "ratio": 7, "compliance": 17})
    assert ours.fun <= brute * (1 + RTOL) + 1e-12, (ours.fun, brute)


def test_biarticular_optimum_is_global(leg):
    robot, task = leg
    spring = next(iter(robot.biarticular.values()))
    configuration = {"hip": "pea", "knee": "pea"}
    study = rd.design_robot(robot, task, configurations=[configuration], biarticular=[spring])
    ours = _study_entry(study, configuration, (spring,))
    # k_b = 0 is in the box, so the spring can only help
    assert ours.fun <= _study_entry(study, configuration).fun * (1 + 1e-9)
    model = rd._model(robot, task, tuple(configuration.items()), (spring,), "separate")
    goal = rd._Objective("energy_elec_J", ())
    box = rd._box(model.names, configuration, (spring,))
    brute, _ = brute_force(model, goal, box, points={"stiffness": 5, "ratio": 5, "compliance": 11})
    assert ours.fun <= brute * (1 + RTOL) + 1e-12, (ours.fun, brute)
    assert not ours.decoupled


def test_cable_optimum_is_global(leg):
    """A unilateral hip_knee (a cable that only pulls: its energy is flat wherever it stays slack, and
    not a quadratic) on the rigid leg, against the brute force; it must also beat the rigid leg."""
    robot, task = leg
    cable = Biarticular(("hip", "knee"), r_m=(-0.04, 0.04), unilateral=True, name="cable")
    configuration = {"hip": "rigid", "knee": "rigid"}
    study = rd.design_robot(robot, task, configurations=[configuration], biarticular=[cable])
    ours = _study_entry(study, configuration, (cable,))
    model = rd._model(robot, task, tuple(configuration.items()), (cable,), "separate")
    brute, _ = brute_force(model, rd._Objective("energy_elec_J", ()), rd._box(model.names, configuration, (cable,)),
                           points={"stiffness": 7, "ratio": 9, "compliance": 2})
    assert ours.fun <= brute * (1 + RTOL), (ours.fun, brute)
    assert ours.fun < study.baseline.fun * (1 - 1e-3)


@pytest.mark.parametrize("configuration", [{"hip": "pea", "knee": "sea"}])
def test_decoupled_equals_coupled(leg, configuration):
    """The per-joint optima assembled against one search over all the configuration's variables from
    the box's lower end only (no decoupled start): the same energy to 1e-4 (the polish's resolution)."""
    robot, task = leg
    study = rd.design_robot(robot, task, configurations=[configuration], biarticular=[])
    decoupled = _study_entry(study, configuration)
    values, _ = rd._coupled_optimum(robot, task, configuration, (), "separate", "energy_elec",
                                    rd._joint_limits(None, robot.joints), {})
    model = rd._model(robot, task, tuple(configuration.items()), (), "separate")
    coupled = float(rd._Objective("energy_elec_J", ()).values(model, np.array([[values[n]] for n in model.names]))[0])
    assert decoupled.decoupled
    assert coupled == pytest.approx(decoupled.fun, rel=1e-4)


def test_ideal_energy_is_a_quadratic_and_the_qp_finds_its_minimum(leg):
    """At η = 1 with parallel and biarticular springs only, the exact net energy is a quadratic in
    (k_p, m_p, k_b, m_b): its central-difference model predicts random points to 1e-9 relative. The
    cvxpy minimiser is then the exact model's optimum: scipy from the box's centre reaches no lower
    (1e-7 relative: L-BFGS-B's tolerance on the exact values)."""
    robot, task = leg
    spring = next(iter(robot.biarticular.values()))
    configuration = {"hip": "pea", "knee": "pea"}
    ideal = rd._ideal_robot(robot)
    model = rd._model(ideal, task, tuple(configuration.items()), (spring,), "separate")
    box = rd._box(model.names, configuration, (spring,))
    free = list(box.free)
    x0 = box.clip(box.lower)
    g, h = rd._quadratic(model, box, x0, free)
    rng = np.random.default_rng(3)
    energy = rd._Objective("energy_elec_J", ())
    f0 = float(energy.values(model, x0[:, None])[0])
    for _ in range(5):
        x = x0.copy()
        x[free] = rng.uniform(box.lower[free], box.upper[free]) * 0.3
        d = x[free] - x0[free]
        predicted = f0 + g @ d + 0.5 * d @ h @ d
        exact = float(energy.values(model, x[:, None])[0])
        assert predicted == pytest.approx(exact, rel=1e-9, abs=1e-9 * abs(f0))

    qp = rd.convex_start(robot, task, configuration, (spring,))
    qp_value = float(energy.values(model, qp[:, None])[0])
    scales = box.scales[free]

    def f(y):
        x = x0.copy()
        x[free] = y * scales
        return float(energy.values(model, box.clip(x)[:, None])[0])

    centre = 0.5 * (box.lower[free] + box.upper[free]) / scales
    res = minimize(f, centre * 0.1, method="Powell", bounds=list(zip(box.lower[free] / scales,
                                                                        box.upper[free] / scales, strict=True)),
                   options={"xtol": 1e-10, "ftol": 1e-12, "maxfev": 20000})
    assert qp_value <= res.fun * (1 + 1e-7) + 1e-12, (qp_value, res.fun)


def test_shared_bus_no_regeneration_is_never_above_separate(leg):
    """The shared bus lets one joint use what another brakes: its optimal no-regeneration energy is at
    most the separate bus's, configuration by configuration (the separate optimum is feasible there)."""
    robot, task = leg
    configurations = [{"hip": "pea", "knee": "pea"}, {"hip": "rigid", "knee": "sea"}]
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        runs = {bus: rd.design_robot(robot, task, configurations=configurations, biarticular=[],
                                     objective="energy_elec_noregen", bus=bus) for bus in ("separate", "shared")}
    for configuration in configurations:
        shared = _study_entry(runs["shared"], configuration)
        separate = _study_entry(runs["separate"], configuration)
        assert shared.fun <= separate.fun * (1 + 1e-6)
        assert not shared.decoupled


def test_a_joint_limit_holds_and_the_optimum_is_the_constrained_one(leg):
    """Half the unconstrained knee PEA's peak spring torque as a limit: the design meets it (the
    solver's slack 1e-3), costs more, and is no worse than the brute force under the same limit."""
    from spring_opt.optimise.objectives import Limits

    robot, task = leg
    configuration = {"hip": "rigid", "knee": "pea"}
    free = _study_entry(rd.design_robot(robot, task, configurations=[configuration], biarticular=[]), configuration)
    peak = free.evaluation.joints["knee"].metrics["parallel_spring_torque_peak_Nm"]
    limits = {"knee": Limits(spring_torque_Nm=0.5 * peak)}
    held = _study_entry(rd.design_robot(robot, task, configurations=[configuration], biarticular=[], limits=limits),
                        configuration)
    assert held.feasible and held.evaluation.joints["knee"].metrics["parallel_spring_torque_peak_Nm"] <= 0.5 * peak * (1 + 1e-3)
    assert held.fun > free.fun
    model = rd._model(robot, task, tuple(configuration.items()), (), "separate")
    goal = rd._Objective("knee.energy_elec_J", tuple(limits.items()))
    brute, _ = brute_force(model, goal, rd._box(model.names, configuration, ()),
                           points={"stiffness": 7, "ratio": 9, "compliance": 2})
    assert held.fun <= brute * (1 + RTOL), (held.fun, brute)


def test_one_joint_robot_design_equals_the_single_joint_design(tmp_path):
    """The paper's pendulum as a one-joint robot: design_robot's optimum per topology equals today's
    so.design on the same task to 1e-4 (both searches stop at about 1e-5 of their exact optimum)."""
    import spring_opt as so

    path = tmp_path / "task.toml"
    path.write_text('name = "eq. 15"\nfreq_rad_s = 6.0\n[joint.joint]\nmean_deg = 30.0\ncos_deg = [0.0]\n'
                    'sin_deg = [15.0]\n')
    robot = load_robot("pendulum")
    study = rd.design_robot(robot, load_joint_trajectory(str(path), robot=robot), topologies=("rigid", "pea", "sea"))
    single = so.design(so.Trajectory.sinusoid(offset_rad=math.radians(30), amplitude_rad=math.radians(15),
                                              freq_rad_s=6.0), topologies=("pea", "sea", "rigid"))
    for topology in ("pea", "sea", "rigid"):
        ours = _study_entry(study, {"joint": topology})
        assert ours.fun == pytest.approx(single[topology].fun, rel=1e-4), topology


@pytest.fixture(scope="module")
def walk_study(walk):
    robot, task = walk
    return rd.design_robot(robot, task, biarticular=[])


def test_ranking_and_baseline(walk, walk_study):
    robot, task = walk
    study = walk_study
    assert len(study.ranked) == 9
    values = [r.fun for r in study.ranked]
    assert values == sorted(values)
    assert study.baseline.configuration == {"hip": "rigid", "knee": "rigid"}
    assert study.baseline.ratio_to_rigid == 1.0
    assert study.best.fun <= study.baseline.fun
    # every entry's metrics are evaluate_robot's at its designs
    from spring_opt.robot.evaluate import evaluate_robot

    best = study.best
    again = evaluate_robot(robot, task, best.designs, biarticular=list(best.biarticular))
    assert again.metrics["energy_elec_J"] == best.fun
    json.dumps(study.to_dict())


def test_energy_bars_stack_the_joints_energies(walk_study):
    """The bars drawn are each configuration's per-joint energies, stacked to its total (separate bus)."""
    import matplotlib

    matplotlib.use("Agg")
    from spring_opt.plots import robot_energy_bars, robot_joint_panels

    bars = robot_energy_bars(walk_study)
    heights = np.array([[b.get_height() for b in container] for container in bars])   # joints × configurations
    totals = np.array([r.fun for r in walk_study.ranked])
    np.testing.assert_allclose(heights.sum(axis=0), totals, rtol=1e-12)     # Σ_j of the joints' own energies
    axes = robot_joint_panels(walk_study)
    assert len(axes) == 2 and len(axes[0]) == 2 and all(len(ax.lines) == 3 for row in axes for ax in row)


def test_bad_inputs_are_one_line(leg):
    robot, task = leg
    from spring_opt.errors import SpringOptError

    with pytest.raises(SpringOptError, match="ankle"):
        rd.design_robot(robot, task, configurations=[{"hip": "pea", "ankle": "sea"}])
    with pytest.raises(SpringOptError, match="knee"):
        rd.design_robot(robot, task, configurations=[{"hip": "pea"}])
    with pytest.raises(SpringOptError, match="bus"):
        rd.design_robot(robot, task, bus="common")
    with pytest.raises(SpringOptError, match="objective"):
        rd.design_robot(robot, task, objective="peak_mech_power")
    with pytest.raises(SpringOptError, match="ankle"):
        rd.design_robot(robot, task, biarticular=[Biarticular(("hip", "ankle"), r_m=(0.05, 0.05))])


# --- the CLI -------------------------------------------------------------------------------------------------

def _cli(*args):
    return run(["robot", *args])


def test_cli_design_json_parses(tmp_path):
    plot = tmp_path / "leg.png"
    out = _cli("design", "leg", "--trajectory", "leg_walk", "--configurations", "hip=pea,knee=sea;hip=rigid",
               "--no-biarticular", "--json", "--plot", str(plot))
    assert out.exit_code == 0, out.stderr
    assert plot.stat().st_size > 10_000
    data = json.loads(out.stdout)
    assert data["bus"] == "separate" and data["sea_reversal"] in ("quasi_static", "paper")
    assert len(data["ranked"]) == 2 and data["baseline"]["configuration"] == {"hip": "rigid", "knee": "rigid"}


def test_cli_evaluate_json_parses(tmp_path):
    springs = tmp_path / "springs.toml"
    springs.write_text('[joint.hip]\ntopology = "pea"\nk_p = 20.0\ntheta_nl_deg = 5.0\n'
                       '[joint.knee]\ntopology = "sea"\nk_s = 80.0\n')
    out = _cli("evaluate", "leg", "--trajectory", "leg_walk", "--springs", str(springs), "--bus", "shared", "--json")
    assert out.exit_code == 0, out.stderr
    data = json.loads(out.stdout)
    assert data["bus"] == "shared" and math.isfinite(data["metrics"]["energy_elec_J"])


@pytest.mark.parametrize(("args", "springs", "needle"), [
    (("design", "leg", "--configurations", "hip=pea,ankle=sea"), None, "ankle"),
    (("design", "leg", "--configurations", "hip=spring"), None, "spring"),
    (("design", "leg", "--configurations", "hip:pea"), None, "joint=topology"),
    (("design", "leg", "--topology", "pea,foo"), None, "foo"),
    (("design", "leg", "--plot", "out.txt"), None, "--plot"),
    (("design", "leg", "--max-voltage", "-1"), None, "--max-voltage"),
    (("design", "leg", "--max-voltage", "0"), None, "--max-voltage"),
    (("design", "leg", "--max-voltage", "30", "--within-supply"), None, "--within-supply"),
    (("evaluate", "leg"), '[joint.ankle]\ntopology = "pea"\n', "ankle"),
    (("evaluate", "leg"), '[joint.hip]\ntopology = "pea"\n', "needs k_p"),
    (("evaluate", "leg"), '[joint.hip]\ntopology = "sea"\nk_s = -3\n', "k_s"),
    (("evaluate", "leg"), '[joint.hip]\ntopology = "sea"\nks = 3\n', "unknown key 'ks'"),
    (("evaluate", "leg"), '[biarticular.x]\nk_b = 10\n', "biarticular.x"),
    (("evaluate", "leg"), '[biarticular.hip_knee]\nk_b = 10\n', "x0_m"),
    (("evaluate", "leg"), 'joint = [', "not valid TOML"),
])
def test_cli_bad_input_is_one_line(tmp_path, args, springs, needle):
    gait = tmp_path / "gait.toml"
    gait.write_text(LEG_GAIT_K2)
    args = (*args, "--trajectory", str(gait))
    if springs is not None:
        path = tmp_path / "springs.toml"
        path.write_text(springs)
        args = (*args, "--springs", str(path))
    out = _cli(*args)
    assert_one_error_line(out)
    assert out.exit_code == 2 and needle in out.stderr, out.stderr
