"""The catalogue screen on its compiled libraries (issue 22): ``select`` starts compiling the screen's
two Functions (the full metrics and the objective alone, at the screen's samples), and each batch of
a screening job, in whatever process it runs, switches to them once they land. The reference is the
interpreted unrolled form, another build of the same model (model/period.py): compiled without
-ffast-math, the kernel form gives the same values to round-off, so 1e-12 relative."""

import math
import multiprocessing
from concurrent.futures import ProcessPoolExecutor

import numpy as np
import pytest

import spring_opt as so
from spring_opt.model import compiled
from spring_opt.model.period import FULL_LAYOUT, evaluate_many
from spring_opt.optimise.design import Bounds
from spring_opt.selection import select
from spring_opt.selection.catalogue import load_catalogue

TASK = so.Trajectory.sinusoid(math.radians(30), math.radians(15), 6.0)
#: Interpreted against compiled, and the objective alone against the full metrics: the same operations
#: in another order or form at most, so round-off (measured ≤ 1.4e-15).
RTOL = 1e-12
#: Starts of the PEA's Newton steps and the SEA's scan (model variables), near the load's optima.
STARTS = {"rigid": None, "pea": so.Design.from_values("pea", k_p=3.0, theta_nl_rad=0.5).model_variables(),
          "sea": so.Design("sea", k_s=2.0).model_variables()}


@pytest.fixture(scope="module")
def pairs():
    """30 pairs spread over the catalogue (small and large motors, low and high ratios)."""
    catalogue = load_catalogue()
    return [catalogue.pair(int(i)) for i in np.linspace(0, len(catalogue.pairs) - 1, 30)]


def _screen(problem, topology, pairs):
    return select.screen_pairs(problem, TASK, "energy_elec", topology, Bounds(), STARTS[topology], pairs,
                               select.DEFAULT_MAX_WINDING_C, 25.0)


def _runs_compiled(problem, topology: str) -> tuple[bool, bool]:
    """Whether this process's screen (after its refresh) runs its metrics and objective compiled."""
    screen = select._Screen(problem, TASK, "energy_elec", topology)
    return compiled.runs_compiled(screen.metrics_function()), compiled.runs_compiled(screen.objective_function())


def _assert_same(ours, reference):
    values, variables, surely = ours
    assert values == pytest.approx(reference[0], rel=RTOL, abs=0.0)
    assert variables == pytest.approx(reference[1], rel=RTOL, abs=1e-300)
    assert np.array_equal(surely, reference[2])


def test_the_screen_gives_the_same_designs_interpreted_and_compiled(compile_cache, problem, pairs):
    interpreted = {t: _screen(problem, t, pairs) for t in STARTS}
    assert _runs_compiled(problem, "sea") == (False, False)
    pending = compiled.start(select.screen_compiles(problem, TASK, "energy_elec"))
    assert pending.count == 2 and pending.wait() == 2
    assert _runs_compiled(problem, "sea") == (True, True)  # the screen's refresh found them
    assert select.screen_compiles(problem, TASK, "energy_elec") == []  # nothing left to build
    for topology, reference in interpreted.items():
        _assert_same(_screen(problem, topology, pairs), reference)
    # the screen's objective alone against the model's full metrics at the screened designs
    values, variables, _ = interpreted["sea"]
    drive = select.drive_matrix(problem, pairs)
    full = evaluate_many(variables, TASK, problem=problem, n_samples=select.screen_samples(TASK), drive=drive)
    assert values == pytest.approx(full["energy_elec_J"], rel=RTOL, abs=0.0)
    assert np.any(variables[FULL_LAYOUT.index("c_s")] != STARTS["sea"][FULL_LAYOUT.index("c_s")])  # it moved


def test_one_library_serves_every_problem(problem):
    """The identities read the problem's reading only: another load and another drive compile nothing new."""
    other = problem.replace(mass_kg=2.1, gear_ratio=51.0, R_ohm=1.3)
    assert select.screen_identities(other, 1, 128, "energy_elec") == select.screen_identities(problem, 1, 128,
                                                                                               "energy_elec")
    assert select.screen_identities(problem, 1, 128, "energy_elec") != select.screen_identities(
        problem, 1, 128, "energy_elec_noregen")


def test_a_worker_switches_to_the_libraries_when_they_land(compile_cache, problem, pairs):
    """A screening job in a worker process (spawned, as select's) runs interpreted while the libraries
    are compiling and compiled in its next job once they are in the cache, with the same designs."""
    reference = _screen(problem, "sea", pairs)
    with ProcessPoolExecutor(1, mp_context=multiprocessing.get_context("spawn")) as worker:
        assert worker.submit(_runs_compiled, problem, "sea").result() == (False, False)
        _assert_same(worker.submit(_screen, problem, "sea", pairs).result(), reference)
        assert compiled.start(select.screen_compiles(problem, TASK, "energy_elec")).wait() == 2
        assert worker.submit(_runs_compiled, problem, "sea").result() == (True, True)
        _assert_same(worker.submit(_screen, problem, "sea", pairs).result(), reference)


def _pea_by_hand(screen, drive, start, bounds):
    """The PEA screen's rule pair by pair, every one of the PEA_NEWTON_STEPS steps taken: the exact
    Newton step where the Hessian is positive definite, kept where it lowers the value, else the half
    step where that does."""
    k, m = select._PEA
    values, points = [], []
    for j in range(drive.shape[1]):
        column = drive[:, j:j + 1]
        x = FULL_LAYOUT.columns(k_p=[start[k]], m_p=[start[m]])
        value = screen.objective_values(x, column)[0]
        for _ in range(select.PEA_NEWTON_STEPS):
            _, grad, hess = screen.pea_newton()(TASK.parameters(), x, column)
            hess, grad = np.asarray(hess), np.asarray(grad).ravel()
            step = np.zeros(2)
            if np.all(np.isfinite(hess)) and np.linalg.det(hess) > 0 and hess[0, 0] > 0:
                step = -np.linalg.solve(hess, grad)
            for scale in (1.0, 0.5):
                trial = x.copy()
                trial[[k, m], 0] += scale * step
                trial = select._clip_pea(trial, bounds)
                trial_value = screen.objective_values(trial, column)[0]
                if trial_value < value:
                    x, value = trial, trial_value
                    break
        values.append(value)
        points.append(x[:, 0])
    return np.array(values), np.array(points).T


@pytest.mark.parametrize("start", [STARTS["pea"], so.Design.from_values("pea", k_p=30.0, theta_nl_rad=-0.5)
                                   .model_variables()], ids=["near", "far"])
def test_the_pea_screen_is_its_rule_pair_by_pair(problem, pairs, start):
    """The batched PEA screen (which stops a pair once its step is refused at both lengths) against
    the rule applied to each pair alone for all five steps: the same designs (the same operations on
    the same values; 1e-12 for the batch's other call shapes)."""
    screen = select._Screen(problem, TASK, "energy_elec", "pea")
    drive = select.drive_matrix(problem, pairs)
    values, variables = select._screen_pea(screen, drive, start, Bounds())
    expected_values, expected_variables = _pea_by_hand(screen, drive, start, Bounds())
    assert values == pytest.approx(expected_values, rel=RTOL, abs=0.0)
    assert variables == pytest.approx(expected_variables, rel=RTOL, abs=1e-300)
    assert np.all(values <= screen.objective_values(np.tile(start[:, None], (1, len(pairs))), drive))


def test_the_pea_screen_of_one_pair_at_a_time(problem, pairs):
    """One pair a batch: where its full step is taken, no half step is left to try (an empty batch)."""
    screen = select._Screen(problem, TASK, "energy_elec", "pea")
    drive = select.drive_matrix(problem, pairs[:6])
    for j in range(drive.shape[1]):
        column = drive[:, j:j + 1]
        values, variables = select._screen_pea(screen, column, STARTS["pea"], Bounds())
        expected_values, expected_variables = _pea_by_hand(screen, column, STARTS["pea"], Bounds())
        assert values == pytest.approx(expected_values, rel=RTOL, abs=0.0)
        assert variables == pytest.approx(expected_variables, rel=RTOL, abs=1e-300)
