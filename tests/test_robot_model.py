"""The robot model (spring_opt/robot/): its rigid-body dynamics against MuJoCo and a closed-form two-link
model, the one-joint robot against the single-joint model, the series spring's time derivatives along
the trajectory against spectral differentiation, the biarticular torques against the spring's energy,
the supply policies, the joint tasks, and every bad input in one line."""

from __future__ import annotations

import math

import numpy as np
import pytest

import spring_opt as so
from spring_opt.errors import SpringOptError
from spring_opt.model.problem import load_problem, shipped_file
from spring_opt.model.trajectory import sample_numeric
from spring_opt.robot.evaluate import evaluate_robot, robot_time_series
from spring_opt.robot.model import robot_period_function
from spring_opt.robot.springs import Biarticular, spring_energy
from spring_opt.robot.task import JointTask, load_joint_trajectory
from spring_opt.robot.urdf import load_robot

#: Samples per period where a test does not compare with a default-sized model (faster builds).
N_TEST = 128


def _mujoco_model(robot_name: str):
    """MuJoCo's model of a shipped URDF, bodies kept apart, no joint damping or armature (none in the
    URDF), gravity as the robot's."""
    mujoco = pytest.importorskip("mujoco")
    text = shipped_file(f"robots/{robot_name}.urdf").read_text(encoding="utf-8")
    compiler = '<mujoco><compiler discardvisual="true" fusestatic="false" balanceinertia="false"/></mujoco>'
    text = text.replace(f'<robot name="{robot_name}">', f'<robot name="{robot_name}">{compiler}', 1)
    model = mujoco.MjModel.from_xml_string(text)
    robot = load_robot(robot_name)
    model.opt.gravity[:] = robot.gravity_m_s2
    assert np.all(model.dof_damping == 0) and np.all(model.dof_armature == 0)
    names = [mujoco.mj_id2name(model, mujoco.mjtObj.mjOBJ_JOINT, i) for i in range(model.njnt)]
    assert tuple(names) == robot.joints       # the same joints in the same order
    return mujoco, model


@pytest.mark.parametrize("robot_name", ["pendulum", "leg", "arm3"])
def test_inverse_dynamics_equals_mujoco(robot_name):
    """τ = M q̈ + h at 20 random states equals MuJoCo's mj_inverse to 1e-9 of the torques' scale
    (both evaluate the same rigid-body model in double precision: round-off ~1e-15)."""
    mujoco, model = _mujoco_model(robot_name)
    robot = load_robot(robot_name)
    data = mujoco.MjData(model)
    rng = np.random.default_rng(20)
    for _ in range(20):
        q, qd, qdd = rng.uniform(-np.pi, np.pi, (3, robot.n_joints)) * np.array([[1], [3], [10]])
        data.qpos[:], data.qvel[:], data.qacc[:] = q, qd, qdd
        mujoco.mj_inverse(model, data)
        ours = robot.torques(q, qd, qdd)
        scale = max(1.0, float(np.max(np.abs(data.qfrc_inverse))))
        assert np.max(np.abs(ours - data.qfrc_inverse)) <= 1e-9 * scale


def test_inverse_dynamics_equals_closed_form_two_link():
    """The leg against the two-link pendulum's Lagrange equations written here, with the absolute
    angles φ1 = q_hip (about +y), φ2 = q_hip − q_knee (the knee turns about −y): τ_hip = Q1 + Q2,
    τ_knee = −Q2. Link data as in leg.urdf. To 1e-12 of the torques' scale (round-off)."""
    robot = load_robot("leg")
    m1, c1, l1, i1 = 1.2, 0.13, 0.30, 0.009
    m2, c2, i2, g = 0.8, 0.17, 0.006, 9.81
    rng = np.random.default_rng(2)
    for _ in range(20):
        q, qd, qdd = rng.uniform(-np.pi, np.pi, (3, 2)) * np.array([[1], [3], [10]])
        p1, p2 = q[0], q[0] - q[1]
        v1, v2 = qd[0], qd[0] - qd[1]
        a1, a2 = qdd[0], qdd[0] - qdd[1]
        cross = m2 * l1 * c2
        q1 = ((i1 + m1 * c1**2 + m2 * l1**2) * a1 + cross * (math.cos(p1 - p2) * a2 + math.sin(p1 - p2) * v2**2)
              + (m1 * c1 + m2 * l1) * g * math.sin(p1))
        q2 = ((i2 + m2 * c2**2) * a2 + cross * (math.cos(p1 - p2) * a1 - math.sin(p1 - p2) * v1**2)
              + m2 * g * c2 * math.sin(p2))
        expected = np.array([q1 + q2, -q2])
        ours = robot.torques(q, qd, qdd)
        assert np.max(np.abs(ours - expected)) <= 1e-12 * max(1.0, float(np.max(np.abs(expected))))


# --- the single joint is a one-joint robot ---------------------------------------------------------------

DESIGNS = [so.Design.from_values("pea", k_p=5.0, theta_nl_rad=0.4), so.Design.from_values("sea", k_s=4.0),
           so.Design.from_values("spea", k_p=3.0, theta_nl_rad=0.2, k_s=6.0), so.Design("rigid")]
TASKS = [so.Trajectory.sinusoid(math.radians(10), math.radians(15), 7.0),
         so.Trajectory(6.0, 0.3, (0.05, 0.01), (0.26, 0.02))]


@pytest.mark.parametrize("reading", ["quasi_static", "paper"])
@pytest.mark.parametrize("task", TASKS, ids=["sinusoid", "two_harmonics"])
def test_pendulum_robot_equals_the_single_joint(task, reading):
    """evaluate_robot of the pendulum URDF (I_com = J_l2 − M l²) equals so.evaluate of beckerle2017 in
    every metric, for PEA, SEA (both readings of the link reversals), SPEA and rigid, to 1e-9 relative
    (the two differ only in how M(q) q̈ + h is summed: round-off, 1e-16 measured)."""
    robot = load_robot("pendulum").replace_drives(sea_reversal=reading)
    problem = load_problem().replace(sea_reversal=reading)
    for design in DESIGNS:
        single = so.evaluate(design, task, problem=problem).metrics
        robot_eval = so.evaluate_robot(robot, task, {"joint": design})   # a one-joint robot takes a Trajectory
        ours = robot_eval.joints["joint"].metrics
        assert set(ours) == set(single)
        for name, value in single.items():
            if value is None:
                assert ours[name] is None
                continue
            assert ours[name] == pytest.approx(value, rel=1e-9, abs=1e-12), (design.topology, name)
        assert robot_eval.metrics["energy_elec_J"] == pytest.approx(single["energy_elec_J"], rel=1e-9)
        assert robot_eval.metrics["energy_elec_noregen_J"] == pytest.approx(single["energy_elec_noregen_J"], rel=1e-9)


def test_pendulum_robot_series_equal_the_single_joint():
    """The time series too (SEA: its gearbox speed holds the directional derivatives), to 1e-9 of each
    row's scale."""
    robot = load_robot("pendulum")
    task = TASKS[1]
    design = DESIGNS[2]
    single = so.time_series(design, task)
    ours = robot_time_series(robot, JointTask({"joint": task}, task.freq_rad_s, 2, {"joint": 0.0}), {"joint": design})
    for name, row in ours["joint"].items():
        assert np.max(np.abs(row - single[name])) <= 1e-9 * max(1e-9, float(np.max(np.abs(single[name])))), name


# --- the chain: series springs, biarticular springs, the bus ---------------------------------------------

@pytest.fixture(scope="module")
def leg():
    return load_robot("leg")


@pytest.fixture(scope="module")
def walk(leg):
    return load_joint_trajectory("leg_walk", robot=leg)


def _spectral_derivative(row: np.ndarray, freq_rad_s: float) -> np.ndarray:
    """d/dt of a periodic row sampled uniformly over one period (FFT)."""
    n = row.size
    h = np.fft.rfftfreq(n, 1.0 / n)
    spectrum = np.fft.rfft(row) * 1j * h * freq_rad_s
    if n % 2 == 0:
        spectrum[-1] = 0.0
    return np.fft.irfft(spectrum, n)


def test_series_spring_derivatives_along_the_chain(leg, walk):
    """SEA at both joints: the gearbox speed q̇_m = q̇ + c_s dL/dt, with dL/dt CasADi's directional
    derivative over both joints' derivatives, equals the spectral derivative of the sampled q + c_s L
    (L's time dependence through both joints' q, q̇, q̈), to 1e-7 of the speed's scale (L is a smooth
    periodic function with fast-decaying harmonics; 512 samples resolve it to ~1e-10)."""
    designs = {"hip": so.Design.from_values("sea", k_s=30.0), "knee": so.Design.from_values("sea", k_s=20.0)}
    series = robot_time_series(leg, walk, designs, n_samples=512)
    time = series["time_s"]
    for joint, design in designs.items():
        rows = series[joint]
        trajectory = walk.trajectories[joint]
        samples = sample_numeric(trajectory, time.size)
        motor_angle = samples[0] + rows["link_load_Nm"] / design.k_s
        expected = _spectral_derivative(motor_angle, walk.freq_rad_s)
        scale = float(np.max(np.abs(rows["gearbox_speed_rad_s"])))
        assert np.max(np.abs(rows["gearbox_speed_rad_s"] - expected)) <= 1e-7 * scale, joint
        # and the link load's rate is the spectral derivative of the load itself
        rate = _spectral_derivative(rows["link_load_Nm"], walk.freq_rad_s)
        assert np.max(np.abs(rows["link_load_rate_Nm_s"] - rate)) <= 1e-7 * float(np.max(np.abs(rate)))


@pytest.mark.parametrize("unilateral", [False, True])
def test_biarticular_torques_are_minus_the_energy_gradient(leg, walk, unilateral):
    """The link load the spring adds at each joint (rigid designs, with minus without the spring)
    equals ∂V/∂q_j of its energy V = ½ k_b x² by central finite differences at every sample, to 1e-6
    of the load's scale (step 1e-6 rad: truncation ~1e-12, round-off ~1e-10 relative). A cable's kink
    is skipped (samples within 1e-4 rad·r of it)."""
    spring = Biarticular(("hip", "knee"), k_b=3000.0, r_m=(-0.04, 0.04), x0_m=-0.005, unilateral=unilateral)
    rigid = {j: so.Design("rigid") for j in leg.joints}
    with_spring = robot_time_series(leg, walk, rigid, biarticular=[spring], n_samples=N_TEST)
    without = robot_time_series(leg, walk, rigid, n_samples=N_TEST)
    q = {j: sample_numeric(walk.trajectories[j], N_TEST)[0] for j in leg.joints}
    m_b = spring.k_b * spring.x0_m
    step = 1e-6
    grads = {"hip": [], "knee": []}
    keep = []
    for i in range(N_TEST):
        qh, qk = q["hip"][i], q["knee"][i]
        grads["hip"].append((spring_energy(spring, qh + step, qk, spring.k_b, m_b)
                             - spring_energy(spring, qh - step, qk, spring.k_b, m_b)) / (2 * step))
        grads["knee"].append((spring_energy(spring, qh, qk + step, spring.k_b, m_b)
                              - spring_energy(spring, qh, qk - step, spring.k_b, m_b)) / (2 * step))
        stretch = spring.r_m[0] * qh + spring.r_m[1] * qk - spring.x0_m
        keep.append(abs(stretch) > 1e-4 * 0.04)
    keep = np.array(keep)
    assert keep.sum() > N_TEST * 0.9
    if unilateral:   # the cable is slack on part of the cycle and pulls on the rest: both are tested
        stretch = spring.r_m[0] * q["hip"] + spring.r_m[1] * q["knee"] - spring.x0_m
        assert (stretch > 0).any() and (stretch < 0).any()
    for joint in leg.joints:
        added = with_spring[joint]["link_load_Nm"] - without[joint]["link_load_Nm"]
        grad = np.array(grads[joint])
        scale = float(np.max(np.abs(grad)))
        assert scale > 0.1                                # the spring does act
        assert np.max(np.abs(added - grad)[keep]) <= 1e-6 * scale, joint


SPRING_SETS = [
    {"hip": so.Design("rigid"), "knee": so.Design("rigid")},
    {"hip": so.Design.from_values("pea", k_p=8.0, theta_nl_rad=0.1), "knee": so.Design("rigid")},
    {"hip": so.Design.from_values("pea", k_p=4.0, theta_nl_rad=-0.2),
     "knee": so.Design.from_values("sea", k_s=15.0)},
    {"hip": so.Design.from_values("sea", k_s=40.0), "knee": so.Design.from_values("spea", k_p=2.0,
                                                                                  theta_nl_rad=0.5, k_s=25.0)},
]


@pytest.mark.parametrize("designs", SPRING_SETS, ids=["rigid", "pea_rigid", "pea_sea", "sea_spea"])
def test_shared_bus_saves_and_agrees_with_the_sampled_power(leg, walk, designs):
    """shared ≤ separate in the no-regeneration energy (the only total that differs), and each equals
    the rectangle rule on the sampled powers: Σ_j ∫ max(P_j, 0) and ∫ max(Σ_j P_j, 0), to 2e-3 relative
    (the model's exact integrator corrects the jumps at the zeros of q̇ and q̇_m, the plain rule does
    not: its error is O(dt) there, ~1e-3 at 512 samples)."""
    separate = evaluate_robot(leg, walk, designs, bus="separate", n_samples=512)
    shared = evaluate_robot(leg, walk, designs, bus="shared", n_samples=512)
    assert shared.metrics["energy_elec_noregen_J"] <= separate.metrics["energy_elec_noregen_J"]
    assert shared.metrics["energy_elec_J"] == separate.metrics["energy_elec_J"]
    series = robot_time_series(leg, walk, designs, n_samples=512)
    dt = walk.period_s / 512
    powers = [series[j]["elec_power_W"] for j in leg.joints]
    separate_sum = sum(np.sum(np.maximum(p, 0)) * dt for p in powers)
    shared_sum = np.sum(np.maximum(sum(powers), 0)) * dt
    reversal = sum(max(e.metrics.get("energy_reversal_J", 0.0), 0.0) for e in separate.joints.values())
    assert separate.metrics["energy_elec_noregen_J"] == pytest.approx(separate_sum + reversal, rel=2e-3)
    assert shared.metrics["energy_elec_noregen_J"] == pytest.approx(shared_sum + reversal, rel=2e-3)
    # the totals are the sums of the joints'
    for name in ("energy_elec_J", "energy_mech_J"):
        assert separate.metrics[name] == pytest.approx(sum(e.metrics[name] for e in separate.joints.values()),
                                                       rel=1e-12)


def test_one_joint_shared_equals_separate():
    """With one joint there is nothing to exchange: the two buses agree exactly."""
    robot = load_robot("pendulum")
    task = JointTask({"joint": TASKS[1]}, 6.0, 2, {"joint": 0.0})
    design = {"joint": DESIGNS[1]}
    a = evaluate_robot(robot, task, design, bus="separate", n_samples=N_TEST).metrics
    b = evaluate_robot(robot, task, design, bus="shared", n_samples=N_TEST).metrics
    assert a["energy_elec_noregen_J"] == b["energy_elec_noregen_J"]


def test_period_function_layout_and_names(leg, walk):
    """The contract R2 builds on: named variables, totals then per-joint metrics, absent variables
    inert (changing them changes nothing)."""
    spring = leg.biarticular["hip_knee"]
    rp = robot_period_function(leg, {"hip": "pea", "knee": "sea"}, [spring], n_samples=N_TEST,
                               harmonics=walk.harmonics)
    assert rp.layout.names == ("hip.k_p", "hip.m_p", "hip.c_s", "knee.k_p", "knee.m_p", "knee.c_s",
                               "hip_knee.k_b", "hip_knee.m_b")
    assert "hip.c_s" not in rp.layout and "knee.c_s" in rp.layout
    assert rp.metric_names[0] == "energy_elec_J" and "knee.energy_elec_J" in rp.metric_names
    x = rp.layout.vector({"hip.k_p": 5.0, "hip.m_p": 0.5, "knee.c_s": 0.05, "hip_knee.k_b": 1e3})
    base = np.asarray(rp.function(walk.parameters(leg.joints), x)).ravel()
    x_absent = x.copy()
    x_absent[rp.layout.index("hip.c_s")] = 0.3
    assert np.array_equal(np.asarray(rp.function(walk.parameters(leg.joints), x_absent)).ravel(), base)
    # the task rows computed once give the same metrics; a configuration's model equals the full one on
    # its designs (the PEA-only model carries fewer derivatives of the rigid-body torques): to round-off
    rows = rp.task_rows(walk.parameters(leg.joints))
    assert rows.shape == (len(rp.task_row_names), N_TEST)
    split = np.asarray(rp.design_function(walk.parameters(leg.joints), rows, x)).ravel()
    assert np.array_equal(split, base)
    assert np.array_equal(np.asarray(rp.for_task(walk.parameters(leg.joints))(x)).ravel(), base)
    pea = robot_period_function(leg, "pea", [spring], n_samples=N_TEST, harmonics=walk.harmonics)
    full = robot_period_function(leg, "spea", [spring], n_samples=N_TEST, harmonics=walk.harmonics)
    assert len(pea.task_row_names) == 4 and len(full.task_row_names) == 8
    x_pea = pea.layout.vector({"hip.k_p": 5.0, "hip.m_p": 0.5, "knee.k_p": 2.0, "hip_knee.k_b": 1e3,
                               "hip_knee.m_b": 3.0})
    a = np.asarray(pea.function(walk.parameters(leg.joints), x_pea)).ravel()
    b = np.asarray(full.function(walk.parameters(leg.joints), x_pea)).ravel()
    assert np.allclose(a, b, rtol=1e-12, atol=1e-12)
    smooth = robot_period_function(leg, {"hip": "pea", "knee": "sea"}, [spring], smooth=True, n_samples=N_TEST,
                                   harmonics=walk.harmonics)
    widths = smooth.widths(1e-3, {"hip": 3.0, "knee": 6.0}, {"hip": 5.0, "knee": 5.0})
    values = np.asarray(smooth.function(walk.parameters(leg.joints), x, widths)).ravel()
    net = rp.metric_names.index("energy_elec_J")
    assert values[net] == pytest.approx(base[net], rel=1e-2)   # narrow widths: near the exact model


# --- tasks ----------------------------------------------------------------------------------------------

def test_leg_walk_task_shape(walk):
    """The shipped walking cycle: one 1.1 s fundamental for both joints, four harmonics, residual of the
    3-decimal rounding only, hip −15..+25°, knee 0..60° with its swing peak at about 72 % of the cycle."""
    assert walk.period_s == pytest.approx(1.1, rel=1e-5)   # detected from data rounded to 1e-3 deg
    assert walk.harmonics == 4
    assert all(math.degrees(r) < 1e-3 for r in walk.residual_rad.values())
    hip = np.degrees(sample_numeric(walk.trajectories["hip"], 1100)[0])
    knee = np.degrees(sample_numeric(walk.trajectories["knee"], 1100)[0])
    assert hip.min() == pytest.approx(-15, abs=0.05) and hip.max() == pytest.approx(25, abs=0.05)
    assert knee.min() == pytest.approx(0, abs=0.05) and knee.max() == pytest.approx(60, abs=0.05)
    assert abs(np.argmax(knee) / 1100 - 0.72) < 0.02


def test_joint_task_csv_and_toml(tmp_path):
    """A CSV of two joints with different harmonics is fitted at one fundamental with the larger K;
    the TOML form gives the coefficients as they are (padded to one K)."""
    t = np.arange(0, 2.0, 0.01)
    a = 10 * np.sin(2 * np.pi * t / 0.5)
    b = 5 + 20 * np.cos(2 * np.pi * t / 0.5) + 3 * np.sin(6 * np.pi * t / 0.5)
    path = tmp_path / "two.csv"
    path.write_text("time_s,a_deg,b_deg\n" + "".join(f"{x:.2f},{y:.6f},{z:.6f}\n" for x, y, z in zip(t, a, b, strict=True)))
    task = load_joint_trajectory(path)
    assert task.joints == ("a", "b") and task.harmonics == 3
    assert task.freq_rad_s == pytest.approx(4 * np.pi, rel=1e-9)
    assert math.degrees(task.trajectories["b"].sin_rad[2]) == pytest.approx(3.0, abs=1e-5)
    toml = tmp_path / "two.toml"
    toml.write_text('period_s = 0.5\n[joint.a]\nmean_deg = 0\ncos_deg = [0]\nsin_deg = [10]\n'
                    '[joint.b]\nmean_deg = 5\ncos_deg = [20, 0, 0]\nsin_deg = [0, 0, 3]\n')
    given = load_joint_trajectory(toml)
    table = load_joint_trajectory(dict(given.trajectories))              # {joint: Trajectory} as it is
    assert table.trajectories == given.trajectories and table.harmonics == 3
    with pytest.raises(SpringOptError, match="'b'.*one period"):
        load_joint_trajectory({"a": given.trajectories["a"], "b": given.trajectories["b"].reshaped(freq_rad_s=1.0)})
    assert given.harmonics == 3 and given.trajectories["a"].sin_rad == (math.radians(10), 0.0, 0.0)
    assert given.to_dict()["joints"]["b"]["trajectory"]["sin_deg"][2] == pytest.approx(3.0)


# --- bad input, one line naming the file and the joint --------------------------------------------------

def _urdf(tmp_path, joints: str, name="r") -> str:
    text = f"""<robot name="{name}"><link name="base"/>
<link name="a"><inertial><mass value="1"/><inertia ixx="1" iyy="1" izz="1" ixy="0" ixz="0" iyz="0"/></inertial></link>
<link name="b"><inertial><mass value="1"/><inertia ixx="1" iyy="1" izz="1" ixy="0" ixz="0" iyz="0"/></inertial></link>
{joints}</robot>"""
    path = tmp_path / "r.urdf"
    path.write_text(text)
    return str(path)


def _joint(name, kind, parent, child):
    return (f'<joint name="{name}" type="{kind}"><parent link="{parent}"/><child link="{child}"/>'
            f'<axis xyz="0 1 0"/><limit lower="-1" upper="1" effort="1" velocity="1"/></joint>')


def _problem(tmp_path, joints, extra="") -> str:
    drive = shipped_file("robots/pendulum.toml").read_text().split("[joint.joint.shafts]")[1]
    text = 'name = "r"\n' + extra + '[supply]\nvoltage_V = 24.0\n'
    for joint in joints:
        text += f"[joint.{joint}.shafts]" + drive.replace("[joint.joint.", f"[joint.{joint}.")
    path = tmp_path / "r.toml"
    path.write_text(text)
    return str(path)


CHAIN = _joint("j1", "revolute", "base", "a") + _joint("j2", "continuous", "a", "b")


@pytest.mark.parametrize("case, joints_xml, drives, words", [
    ("prismatic", _joint("j1", "revolute", "base", "a") + _joint("j2", "prismatic", "a", "b"), ["j1", "j2"],
     ["r.urdf", "'j2'", "prismatic"]),
    ("floating", _joint("j1", "floating", "base", "a") + _joint("j2", "revolute", "a", "b"), ["j2"],
     ["r.urdf", "'j1'", "floating base"]),
    ("not in the URDF", CHAIN, ["j1", "j2", "j3"], ["r.toml", "'j3'", "not in", "r.urdf"]),
    ("no drive", CHAIN, ["j1"], ["r.urdf", "'j2'", "no drive", "r.toml"]),
    ("fixed joint driven", _joint("j1", "revolute", "base", "a") + _joint("j2", "fixed", "a", "b"), ["j1", "j2"],
     ["r.toml", "'j2'", "fixed"]),
])
def test_bad_robot_files_in_one_line(tmp_path, case, joints_xml, drives, words):
    urdf = _urdf(tmp_path, joints_xml)
    problem = _problem(tmp_path, drives)
    with pytest.raises(SpringOptError) as info:
        load_robot(urdf, problem)
    message = str(info.value)
    assert "\n" not in message
    for word in words:
        assert word in message, (case, message)


def test_continuous_counts_as_revolute(tmp_path):
    robot = load_robot(_urdf(tmp_path, CHAIN), _problem(tmp_path, ["j1", "j2"]))
    assert robot.joints == ("j1", "j2")


@pytest.mark.parametrize("edit, words", [
    (lambda s: s.replace("ratio = 112.66666666666667", "ratio = -3"), ["r.toml", "'j1'", "gearbox.ratio", "positive"]),
    (lambda s: s.replace("[joint.j2.motor]", "[joint.j2.motorr]"), ["r.toml", "'j2'", "motor"]),
    (lambda s: s.replace("resistance_ohm = 1.76", "resistance_ohmm = 1.76", 2), ["r.toml", "resistance_ohmm"]),
    (lambda s: s + "\n[load]\nmass_kg = 1\n", ["r.toml", "'load'"]),
    (lambda s: s.replace('name = "r"', 'name = "r"\ngravity_m_s2 = [0, 0]'), ["r.toml", "gravity_m_s2"]),
    (lambda s: s.replace("[supply]\nvoltage_V = 24.0", "[supply]\nvoltage_V = 0"), ["r.toml", "supply.voltage_V"]),
    (lambda s: s + '\n[biarticular.x]\njoints = ["j1", "j9"]\nr_m = [0.1, 0.1]\n', ["r.toml", "'x'", "'j9'"]),
    (lambda s: s + '\n[biarticular.x]\njoints = ["j1", "j2"]\nr_m = [0.1]\n', ["r.toml", "'x'", "r_m"]),
])
def test_bad_problem_files_in_one_line(tmp_path, edit, words):
    urdf = _urdf(tmp_path, CHAIN)
    path = _problem(tmp_path, ["j1", "j2"])
    with open(path) as f:
        text = f.read()
    with open(path, "w") as f:
        f.write(edit(text))
    with pytest.raises(SpringOptError) as info:
        load_robot(urdf, path)
    assert "\n" not in str(info.value)
    for word in words:
        assert word in str(info.value), str(info.value)


def test_bad_urdf_and_names_in_one_line(tmp_path):
    bad = tmp_path / "bad.urdf"
    bad.write_text("<robot><link")
    bad_number = tmp_path / "number.urdf"
    with open(_urdf(tmp_path, CHAIN)) as f:
        bad_number.write_text(f.read().replace('<mass value="1"/>', '<mass value="one"/>', 1))
    for call, words in [
        (lambda: load_robot(str(bad), _problem(tmp_path, ["j1"])), ["bad.urdf", "XML"]),
        (lambda: load_robot(str(bad_number), _problem(tmp_path, ["j1", "j2"])), ["number.urdf", "one"]),
        (lambda: load_robot("nosuchrobot"), ["nosuchrobot", "built-in"]),
        (lambda: load_robot(str(tmp_path / "missing.urdf"), _problem(tmp_path, ["j1"])), ["missing.urdf"]),
        (lambda: load_robot(_urdf(tmp_path, CHAIN)), ["r.urdf", "problem file"]),
    ]:
        with pytest.raises(SpringOptError) as info:
            call()
        assert "\n" not in str(info.value)
        for word in words:
            assert word in str(info.value), str(info.value)


def test_bad_tasks_and_designs_in_one_line(tmp_path, leg, walk):
    csv = tmp_path / "t.csv"
    for text, words in [("time_s,hip\n0,1\n", ["t.csv", "line 1", "'hip'"]),
                        ("t,hip_deg\n0,1\n", ["t.csv", "time_s"]),
                        ("time_s,hip_deg\n0,1\n0.1,x\n", ["t.csv", "line 3", "'x'"]),
                        ("time_s,hip_deg\n" + "".join(f"{i / 100},{i}\n" for i in range(50)), ["t.csv", "'hip'"])]:
        csv.write_text(text)
        with pytest.raises(SpringOptError) as info:
            load_joint_trajectory(csv)
        assert "\n" not in str(info.value)
        for word in words:
            assert word in str(info.value), str(info.value)
    only_hip = JointTask({"hip": walk.trajectories["hip"]}, walk.freq_rad_s, walk.harmonics, {"hip": 0.0},
                         source="hip.csv")
    rigid = {j: so.Design("rigid") for j in leg.joints}
    for call, words in [
        (lambda: evaluate_robot(leg, only_hip, rigid), ["hip.csv", "'knee'"]),
        (lambda: evaluate_robot(leg, walk, {"hip": so.Design("rigid")}), ["designs", "'knee'"]),
        (lambda: evaluate_robot(leg, walk, {**rigid, "ankle": so.Design("rigid")}), ["'ankle'"]),
        (lambda: evaluate_robot(leg, walk, rigid, bus="common"), ["bus", "common"]),
        (lambda: evaluate_robot(leg, walk, rigid, biarticular=[Biarticular(("hip", "ankle"), k_b=1.0, r_m=(1, 1),
                                                                           x0_m=0.0)]), ["'ankle'"]),
        (lambda: evaluate_robot(leg, walk, rigid, biarticular=[leg.biarticular["hip_knee"]]), ["hip_knee", "k_b"]),
        (lambda: Biarticular(("hip", "knee"), r_m=(0.0, 0.1)), ["r_m"]),
        (lambda: Biarticular(("hip", "hip"), r_m=(0.1, 0.1)), ["'hip'"]),
    ]:
        with pytest.raises(SpringOptError) as info:
            call()
        assert "\n" not in str(info.value)
        for word in words:
            assert word in str(info.value), str(info.value)


def test_cable_smooth_model_is_within_its_width(leg, walk):
    """A unilateral spring (a cable, slack on part of the cycle): the smooth model's link loads differ
    from the exact model's by at most |r|·w/2 (the smooth positive part (f + √(f² + w²))/2 exceeds
    max(f, 0) by at most w/2, at f = 0), and by more than round-off (the smoothing is in use)."""
    cable = Biarticular(("hip", "knee"), r_m=(-0.04, 0.04), unilateral=True)
    conf = {"hip": "pea", "knee": "pea"}
    exact = robot_period_function(leg, conf, [cable], n_samples=N_TEST, harmonics=walk.harmonics)
    smooth = robot_period_function(leg, conf, [cable], smooth=True, n_samples=N_TEST, harmonics=walk.harmonics)
    x = exact.layout.vector({"hip.k_p": 2.0, "hip_knee.k_b": 3000.0, "hip_knee.m_b": -15.0})
    params = walk.parameters(leg.joints)
    force_width = 1.0                                             # [N]: relative 1e-2 of 100 N
    widths = smooth.widths(1e-2, {"hip": 3.0, "knee": 6.0}, {"hip": 5.0, "knee": 5.0}, force_scale_N=100.0)
    rows_exact = dict(zip(exact.series_names, np.asarray(exact.series_function(params, x)), strict=True))
    rows_smooth = dict(zip(smooth.series_names, np.asarray(smooth.series_function(params, x, widths)), strict=True))
    slack = False
    for joint in leg.joints:
        gap = np.abs(rows_smooth[f"{joint}.link_load_Nm"] - rows_exact[f"{joint}.link_load_Nm"])
        assert gap.max() <= 0.04 * force_width / 2 * (1 + 1e-9)
        assert gap.max() > 1e-6
        no_cable = robot_time_series(leg, walk, {"hip": so.Design.from_values("pea", k_p=2.0, theta_nl_rad=0.0),
                                                 "knee": so.Design("rigid")}, n_samples=N_TEST)[joint]
        slack |= bool(np.any(np.abs(rows_exact[f"{joint}.link_load_Nm"] - no_cable["link_load_Nm"]) < 1e-12))
    assert slack                                                  # the cable is slack somewhere


def test_evaluation_json_parses(leg, walk):
    """to_dict is JSON (no NaN or infinity: a PEA with k_p = 0 has no deflection, null)."""
    import json

    designs = {"hip": so.Design.from_values("pea", k_p=0.0, theta_nl_rad=0.0), "knee": so.Design("rigid")}
    text = json.dumps(evaluate_robot(leg, walk, designs, bus="shared", n_samples=N_TEST).to_dict(), allow_nan=False)
    data = json.loads(text)
    assert data["bus"] == "shared" and data["model"]["sea_reversal"] == "quasi_static"
    assert data["joints"]["hip"]["metrics"]["parallel_spring_deflection_peak_rad"] is None


def _random_chain_urdf(rng) -> str:
    """A URDF of three revolute joints with random axes, joint frames (rpy), masses, centres of mass
    and full inertia tensors, and a fixed joint carrying a mass between the second and the third."""
    def inertia():   # of a few point masses and a sphere: physical (A + B >= C), not diagonal
        points = rng.normal(size=(4, 3)) * 0.1
        tensor = sum(m * (p @ p * np.eye(3) - np.outer(p, p)) for m, p in zip(rng.uniform(0.1, 1, 4), points,
                                                                               strict=True)) + 1e-3 * np.eye(3)
        t = tensor.tolist()
        return (f'ixx="{t[0][0]!r}" ixy="{t[0][1]!r}" ixz="{t[0][2]!r}" '
                f'iyy="{t[1][1]!r}" iyz="{t[1][2]!r}" izz="{t[2][2]!r}"')

    def vec(scale):
        return " ".join(repr(float(v)) for v in rng.normal(size=3) * scale)

    links = ["base", "l1", "l2", "l2b", "l3"]
    text = '<robot name="chain"><link name="base"/>'
    for name in links[1:]:
        text += (f'<link name="{name}"><inertial><origin xyz="{vec(0.1)}" rpy="{vec(1.0)}"/>'
                 f'<mass value="{float(rng.uniform(0.2, 2.0))!r}"/><inertia {inertia()}/></inertial></link>')
    for i, (parent, child) in enumerate(zip(links[:-1], links[1:], strict=True)):
        kind = "fixed" if child == "l2b" else "revolute"
        axis = rng.normal(size=3)
        axis /= np.linalg.norm(axis)
        text += (f'<joint name="j{i}" type="{kind}"><parent link="{parent}"/><child link="{child}"/>'
                 f'<origin xyz="{vec(0.2)}" rpy="{vec(1.0)}"/><axis xyz="{" ".join(repr(float(a)) for a in axis)}"/>'
                 f'<limit lower="-3" upper="3" effort="1" velocity="1"/></joint>')
    return text + "</robot>"


def test_inverse_dynamics_of_a_general_chain_equals_mujoco(tmp_path):
    """Random axes, joint frames, full inertia tensors and a fixed joint in the chain: adam through
    load_robot against MuJoCo's mj_inverse at random states, to 1e-9 of the torques' scale."""
    mujoco = pytest.importorskip("mujoco")
    rng = np.random.default_rng(7)
    text = _random_chain_urdf(rng)
    urdf = tmp_path / "chain.urdf"
    urdf.write_text(text)
    robot = load_robot(str(urdf), _problem(tmp_path, ["j0", "j1", "j3"], extra="gravity_m_s2 = [0.5, -1.0, -9.7]\n"))
    assert robot.joints == ("j0", "j1", "j3")
    compiler = '<mujoco><compiler discardvisual="true" fusestatic="false" balanceinertia="false"/></mujoco>'
    model = mujoco.MjModel.from_xml_string(text.replace('<robot name="chain">', f'<robot name="chain">{compiler}'))
    model.opt.gravity[:] = robot.gravity_m_s2
    data = mujoco.MjData(model)
    for _ in range(20):
        q, qd, qdd = rng.uniform(-np.pi, np.pi, (3, 3)) * np.array([[1], [3], [10]])
        data.qpos[:], data.qvel[:], data.qacc[:] = q, qd, qdd
        mujoco.mj_inverse(model, data)
        scale = max(1.0, float(np.max(np.abs(data.qfrc_inverse))))
        assert np.max(np.abs(robot.torques(q, qd, qdd) - data.qfrc_inverse)) <= 1e-9 * scale


def test_lossless_robot_spends_only_copper_losses(leg, walk):
    """Without friction, with η_tr = 1 and no motor damping the robot, its springs (series, parallel,
    biarticular) and inertias are conservative: over a period the motors' mechanical work sums to zero,
    so Σ_j ∫ U_j I_j dt = Σ_j R_j ∫ I_j² dt (the inductance's ∫ L I İ dt is zero too). Checked with the
    rectangle rule on the sampled series (spectrally accurate for these smooth periodic integrands), to
    1e-8 of the losses: it fails if a rigid-body torque, a spring torque or a series spring's derivative
    along the chain were inconsistent with the motion (energy would appear or vanish)."""
    lossless = leg.replace_drives(T_c_l1_Nm=0.0, T_c_l2_Nm=0.0, nu_l1_Nms_rad=0.0, nu_l2_Nms_rad=0.0, eta_tr=1.0,
                                  I_nl_A=0.0)
    designs = {"hip": so.Design.from_values("sea", k_s=40.0),
               "knee": so.Design.from_values("spea", k_p=2.0, theta_nl_rad=0.5, k_s=25.0)}
    spring = Biarticular(("hip", "knee"), k_b=2000.0, r_m=(-0.04, 0.04), x0_m=0.01)
    series = robot_time_series(lossless, walk, designs, biarticular=[spring], n_samples=512)
    dt = walk.period_s / 512
    electrical = sum(np.sum(series[j]["elec_power_W"]) * dt for j in leg.joints)
    copper = sum(lossless.drives[j].R_ohm * np.sum(series[j]["current_A"] ** 2) * dt for j in leg.joints)
    mechanical = [abs(np.sum(series[j]["mech_power_W"]) * dt) for j in leg.joints]
    assert max(mechanical) > 0.1 * copper            # the joints do exchange work through the chain
    assert electrical == pytest.approx(copper, rel=1e-8)
