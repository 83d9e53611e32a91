"""Issue 24, rows F1–F3: the Python API has the CLI's checks (one shared table, spring_opt/validate.py),
a topology is a string or a list everywhere; and seeded fuzzers of problem-file values and of the
public functions: every case ends in a clean result or one SpringOptError line, never another
exception, never a non-finite number in a result."""

import math
import random

import numpy as np
import pytest
from test_problem import shipped_data, to_toml

import spring_opt as so
from spring_opt import SpringOptError
from spring_opt.model.problem import _OPTIONAL, _SCHEMA, RANGES, problem_from_dict

TASK = so.Trajectory.sinusoid(offset_rad=math.radians(30.0), amplitude_rad=math.radians(15.0), freq_rad_s=6.0)


def assert_one_line(exc: BaseException, *words: str) -> None:
    message = str(exc)
    assert isinstance(exc, SpringOptError), (type(exc).__name__, message)
    assert message and "\n" not in message, message
    for word in words:
        assert word in message, (word, message)


# --- F1: a wrong argument is one line, not an AttributeError from deep inside -------------------------

@pytest.mark.parametrize(("call", "words"), [
    (lambda: so.design(None), ("task must be a Trajectory", "NoneType")),
    (lambda: so.evaluate("pea", TASK), ("design must be a Design", "str")),
    (lambda: so.evaluate(so.Design("rigid"), "task"), ("task must be a Trajectory",)),
    (lambda: so.select(TASK, family=5), ("family must be a non-empty string",)),
    (lambda: so.natural_frequencies("nope", k_p=5.0), ("offset_rad must be a number", "'nope'")),
    (lambda: so.topology_map("0:10:5", [6.0]), ("offsets must be numbers", "'0:10:5'")),
    (lambda: so.topology_map([0.0], ["six"]), ("frequencies must be numbers",)),
    (lambda: so.simulate(so.Design.from_values("sea", k_s=4.0), None), ("task must be a Trajectory",)),
    (lambda: so.time_series(None, TASK), ("design must be a Design",)),
    (lambda: so.design(TASK, bounds=(0, 100)), ("bounds must be a spring_opt.Bounds",)),
])
def test_wrong_argument_is_one_line(call, words):
    with pytest.raises(SpringOptError) as info:
        call()
    assert_one_line(info.value, *words)


# --- F2: a topology is a string or a list everywhere --------------------------------------------------

def test_topology_as_a_string_everywhere(tmp_path):
    """topologies="pea" is ("pea",) in design and in the map (it was 'p', 'e', 'a' there); the map's
    one cell equals design()'s optimum on the same task (the same optimiser; 1e-9 relative: the value
    goes through the map's CSV with 12 digits)."""
    study = so.design(TASK, topologies="pea")
    assert tuple(study.designs) == ("pea",)
    tmap = so.topology_map([TASK.offset_rad], [TASK.freq_rad_s], amplitudes_rad=[TASK.amplitude_rad],
                           topologies="pea", progress=False)
    assert tmap.topologies == ("pea",)
    assert float(np.ravel(tmap.values["pea"])[0]) == pytest.approx(study["pea"].fun, rel=1e-9)
    assert tuple(so.design(TASK, topologies=["rigid"]).designs) == ("rigid",)


# --- F3: the CLI's ranges hold in the API ---------------------------------------------------------------

@pytest.mark.parametrize(("call", "words"), [
    (lambda: so.topology_map([0.0], [1e9], amplitudes_rad=[0.26]), ("frequencies = 1e+09", "0.01 to 100 rad/s")),
    (lambda: so.topology_map([0.0], [6.0], amplitudes_rad=[15.0]), ("amplitudes = 15", "0 to 180 deg")),
    (lambda: so.topology_map([10.0], [6.0]), ("offsets = 10", "-180 to 180 deg")),
    (lambda: so.evaluate(so.Design("sea", k_s=1e-300), TASK), ("k_s = 1e-300", "at least 0.01 N·m/rad")),
    (lambda: so.evaluate(so.Design("pea", k_p=1e300, theta_nl_rad=0.0), TASK), ("k_p = 1e+300",)),
    (lambda: so.evaluate(so.Design.from_values("rigid"), so.Trajectory.sinusoid(0.0, 0.1, 1e9)),
     ("task.freq_rad_s = 1e+09", "0.01 to 100 rad/s")),
    (lambda: so.natural_frequencies(0.0, k_s=1e-300), ("k_s = 1e-300",)),
    (lambda: so.select(TASK, max_mass_kg=-1), ("max_mass_kg must be positive",)),
    (lambda: so.select(TASK, max_price=0), ("max_price must be positive",)),
    (lambda: so.select(TASK, ambient_C=200), ("ambient_C 200 must lie below max_winding_temp_C 125",)),
    (lambda: so.select(TASK, ambient_C=2000), ("ambient_C", "-273.15 to 1000 °C")),
    (lambda: so.select(TASK, supply_V=1e9), ("supply_V", "0.1 to 10000 V")),
    (lambda: so.design(TASK, bounds=so.Bounds(k_s=(1e-300, 1.0))), ("bounds.k_s", "0.01 to 10000")),
    (lambda: so.design(TASK, bounds=so.Bounds(k_p=(0.0, 1e9))), ("bounds.k_p", "0 to 10000")),
])
def test_api_holds_the_cli_ranges(call, words):
    with pytest.raises(SpringOptError) as info:
        call()
    assert_one_line(info.value, *words)


def test_same_check_same_message_in_cli_and_api():
    """select's numbers: one check (selection.select.check_select_values) behind both, naming the flag
    at the command line and the argument in Python."""
    from cli_runner import run

    result = run(["select", "--offset", "30", "--freq", "6", "--ambient", "200"])
    assert result.exit_code == 2
    with pytest.raises(SpringOptError) as info:
        so.select(TASK, ambient_C=200)
    cli_line = result.stderr.strip().removeprefix("error: ")
    assert cli_line.replace("--ambient", "ambient_C").replace("--max-winding-temp", "max_winding_temp_C") == str(info.value)


def test_accepted_edges_pass():
    """The ends of the ranges are accepted (the SI conversion of 180° passes)."""
    edge = so.Trajectory.sinusoid(math.radians(180.0), math.radians(180.0), 100.0)
    assert so.evaluate(so.Design.from_values("rigid"), edge).metrics["energy_elec_J"] > 0
    so.natural_frequencies(-math.pi, k_p=1e4, k_s=1e4)
    so.evaluate(so.Design("sea", k_s=0.01), TASK)
    # stiffer than the CLI's 10⁴ is the model's exact limit c_s → 0 (test_model holds it to 10¹²)
    assert math.isfinite(so.evaluate(so.Design("sea", k_s=1e12), TASK).metrics["energy_elec_J"])


# --- the fuzzers --------------------------------------------------------------------------------------

SEED = 20261220
KEYS = [*_SCHEMA, *_OPTIONAL]


def finite_numbers(value) -> bool:
    if isinstance(value, dict):
        return all(finite_numbers(v) for v in value.values())
    if isinstance(value, (list, tuple)):
        return all(finite_numbers(v) for v in value)
    return not isinstance(value, float) or math.isfinite(value)


def problem_value(rng: random.Random, field_name: str):
    """A value for one problem key: inside its range (log-uniform, or an end), just outside, extreme,
    not finite, or not a number."""
    accepted = RANGES[field_name]
    low = max(accepted.low, 1e-300)
    kind = rng.random()
    if kind < 0.45:
        return 10 ** rng.uniform(math.log10(low), math.log10(accepted.high))
    if kind < 0.55:
        return rng.choice([accepted.low, accepted.high])
    if kind < 0.7:
        return rng.choice([accepted.high * 1.01, accepted.low - max(abs(accepted.low), 1.0) * 0.01])
    if kind < 0.9:
        return rng.choice([1e-300, 1e300, 1e200, -1e-300, 0.0, -1.0, 1e30])
    return rng.choice([math.nan, math.inf, -math.inf, "1.0", True, [1.0]])


def problem_case(rng: random.Random) -> dict:
    data = shipped_data()
    for section, key in rng.sample(KEYS, rng.choice([1, 1, 1, 2, 3])):
        field_name = (_SCHEMA.get((section, key)) or _OPTIONAL[(section, key)])[0]
        data[section][key] = problem_value(rng, field_name)
    return data


PROBLEM_CASES = 200
PROBLEM_RNG = random.Random(SEED)
PROBLEMS = [problem_case(PROBLEM_RNG) for _ in range(PROBLEM_CASES)]
#: Cases that also evaluate an SEA on the loaded problem (≈ 0.5 s each: a new problem builds its Functions).
EVALUATED = 12


def check_problem_case(data: dict, evaluate: bool) -> None:
    import tomllib

    text = to_toml(data)
    try:
        problem = problem_from_dict(tomllib.loads(text), "fuzz.toml")
    except SpringOptError as exc:
        assert_one_line(exc, "fuzz.toml")
        return
    for field_name, accepted in RANGES.items():
        value = getattr(problem, field_name)
        assert value is None or accepted.low <= value <= accepted.high
    assert math.isfinite(problem.Mgl_Nm) and math.isfinite(problem.nu_m_Nms_rad)
    nat = so.natural_frequencies(TASK.offset_rad, problem=problem, k_p=5.0, k_s=4.0)
    assert finite_numbers(nat.to_dict())
    if evaluate:
        metrics = so.evaluate(so.Design("sea", k_s=4.0), TASK, problem=problem).metrics
        assert finite_numbers(metrics), metrics


@pytest.mark.parametrize("index", range(PROBLEM_CASES))
def test_fuzz_problem_values(index):
    check_problem_case(PROBLEMS[index], evaluate=index < EVALUATED)


@pytest.mark.slow
@pytest.mark.parametrize("index", range(EVALUATED, PROBLEM_CASES))
def test_fuzz_problem_values_evaluated(index):
    check_problem_case(PROBLEMS[index], evaluate=True)


def test_fuzz_problem_reaches_both_outcomes():
    import tomllib

    loaded = 0
    for data in PROBLEMS:
        try:
            problem_from_dict(tomllib.loads(to_toml(data)), "fuzz.toml")
            loaded += 1
        except SpringOptError:
            pass
    assert 0.2 * PROBLEM_CASES < loaded < 0.9 * PROBLEM_CASES  # the mix is neither all refusals nor all accepted


#: Argument values of the API fuzzer: mostly good, the rest outside the ranges or of the wrong type.
NUMBERS = {
    "offset_rad": ([0.5, -math.pi, math.pi, 0.0], [4.0, 1e6, math.nan, "0.5", None]),
    "amplitude_rad": ([0.26, 0.0, math.pi], [-0.1, 4.0, math.inf]),
    "freq_rad_s": ([6.0, 0.01, 100.0], [0.0, -1.0, 1e9, 1e-6, math.nan, "6"]),
    "k_p": ([5.0, 0.0, 1e4], [-1.0, 1e5, 1e300, math.nan, "5"]),
    "k_s": ([4.0, 0.01, 1e4], [0.0, 1e-300, -2.0, math.inf, [4.0]]),
    "theta_nl_rad": ([0.3, -2 * math.pi, 2 * math.pi], [1e4, math.nan]),
}
FUNCTIONS = ("evaluate", "natural", "design_rigid", "map_refused", "select_refused")


def draw(rng, name, good=0.8):
    accepted, refused = NUMBERS[name]
    return rng.choice(accepted if rng.random() < good else refused)


def api_case(rng: random.Random) -> tuple:
    function = rng.choices(FUNCTIONS, weights=[5, 3, 1, 1, 1])[0]
    values = {name: draw(rng, name) for name in NUMBERS}
    topology = rng.choice(["pea", "sea", "spea", "rigid", "vsa", "pea,sea", ["pea", "sea"], 5])
    return function, values, topology


API_CASES = 150
API_RNG = random.Random(SEED + 1)
API = [api_case(API_RNG) for _ in range(API_CASES)]


def run_api_case(function, values, topology):
    v = values
    if function == "evaluate":
        task = so.Trajectory.sinusoid(v["offset_rad"], v["amplitude_rad"], v["freq_rad_s"])
        name = topology if isinstance(topology, str) else "sea"
        springs = {"pea": {"k_p": v["k_p"], "theta_nl_rad": v["theta_nl_rad"]}, "sea": {"k_s": v["k_s"]},
                   "spea": {"k_p": v["k_p"], "theta_nl_rad": v["theta_nl_rad"], "k_s": v["k_s"]}}.get(name, {})
        return so.evaluate(so.Design.from_values(name, **springs), task).metrics
    if function == "natural":
        return so.natural_frequencies(v["offset_rad"], k_p=v["k_p"], k_s=v["k_s"]).to_dict()
    if function == "design_rigid":
        task = so.Trajectory.sinusoid(v["offset_rad"], v["amplitude_rad"], v["freq_rad_s"])
        study = so.design(task, topologies="rigid")
        return study["rigid"].metrics
    if function == "map_refused":  # one refused axis at least: the map never starts
        return so.topology_map([v["offset_rad"], 1e6], [v["freq_rad_s"]], amplitudes_rad=[v["amplitude_rad"]],
                               topologies=topology, progress=False)
    return so.select(TASK, family=topology if not isinstance(topology, str) else None,
                     max_mass_kg=-v["k_s"] if isinstance(v["k_s"], float) else v["k_s"], topologies="spea")


@pytest.mark.parametrize("index", range(API_CASES))
def test_fuzz_api(index):
    """A clean result with finite numbers, or one SpringOptError line; TypeError, AttributeError,
    ValueError from inside fail the test."""
    try:
        result = run_api_case(*API[index])
    except SpringOptError as exc:
        assert_one_line(exc)
        return
    assert finite_numbers(result), result
