"""buffered.call gives what calling the CasADi Function gives, bit for bit."""

import threading

import casadi as ca
import numpy as np
import pytest

from spring_opt.model import buffered
from spring_opt.model.problem import load_problem
from spring_opt.model.trajectory import Trajectory
from spring_opt.optimise.case import objective_function
from spring_opt.optimise.polish import _exact_derivatives

PROBLEM = load_problem(None)
TASK = Trajectory.sinusoid(0.5, 0.26, 6.0)


def plain(fn, *args):
    out = fn(*args)
    return [np.asarray(o, float) for o in (out if isinstance(out, (list, tuple)) else [out])]


def test_exact_objective_batch_equals_the_plain_call():
    fn = objective_function(PROBLEM, "spea", "energy_elec", 1, (), 5)
    x = np.array([[0.0, 1.0, 2.0, 3.0, 4.0], [0.0, 0.2, 0.5, 1.0, 1.5], [0.1, 0.2, 0.3, 0.4, 0.5]])
    (out,) = buffered.call(fn, TASK.parameters(), x)  # one trajectory, shared by the batch
    np.testing.assert_array_equal(out, plain(fn, TASK.parameters(), x)[0])
    assert out.shape == (1, 5)


def test_a_column_for_a_mapped_input_is_repeated():
    sym = ca.SX.sym("x", 2)
    fn = ca.Function("norm", [sym], [ca.sumsqr(sym)]).map(3)  # input 2 x 3
    np.testing.assert_array_equal(buffered.call(fn, [1.0, 2.0])[0], [[5.0, 5.0, 5.0]])
    np.testing.assert_array_equal(buffered.call(fn, np.array([[1.0, 0.0, 2.0], [0.0, 1.0, 2.0]]))[0],
                                  [[1.0, 1.0, 8.0]])


def test_sparse_hessian_equals_the_plain_call():
    fn = _exact_derivatives(PROBLEM, "energy_elec", "spea", 1)
    x = [2.0, 1.0, 0.3]
    for mine, theirs in zip(buffered.call(fn, TASK.parameters(), x), plain(fn, TASK.parameters(), x), strict=True):
        np.testing.assert_array_equal(mine, theirs)
    sym = ca.SX.sym("x", 2)
    diagonal = ca.Function("d", [sym], [ca.diag(sym)])  # structural zeros off the diagonal
    np.testing.assert_array_equal(buffered.call(diagonal, [3.0, 4.0])[0], [[3.0, 0.0], [0.0, 4.0]])


def test_results_are_copies_and_inputs_are_checked():
    sym = ca.SX.sym("x", 2)
    double = ca.Function("double", [sym], [2 * sym])
    first = buffered.call(double, [1.0, 2.0])[0]
    buffered.call(double, [5.0, 6.0])
    np.testing.assert_array_equal(first, [[2.0], [4.0]])  # not overwritten by the next call
    with pytest.raises(ValueError, match="3 values where 2"):
        buffered.call(double, [1.0, 2.0, 3.0])


def test_threads_have_their_own_buffers():
    sym = ca.SX.sym("x")
    slow = ca.Function("square", [sym], [sym ** 2])
    wrong = []

    def work(value):
        for _ in range(2000):
            if buffered.call(slow, [value])[0][0, 0] != value ** 2:
                wrong.append(value)

    threads = [threading.Thread(target=work, args=(v,)) for v in (3.0, 7.0)]
    for t in threads:
        t.start()
    for t in threads:
        t.join(timeout=60)
    assert not wrong
