"""An SX Function's instructions run by NumPy on whole arrays: the interpreted per-sample kernel.

Interpreted, CasADi runs the kernel form's per-sample arithmetic (period.py) one sample of one design
at a time, a few nanoseconds an operation: about 1.3 ms a design at 1024 samples. ``numpy_function``
turns the same instructions, in the same order, into one NumPy operation each on all the samples of
all the designs of a batch at once (the sample phases along one axis, the designs' invariants along
the other), so that the per-operation overhead is paid once per batch: the same IEEE operations, so
the same values to round-off (tests/test_vectorised.py): 3-4x faster on a batch of a polish at 256
samples, 7x for the SPEA on the 7-harmonic gait, where most of the arithmetic reads only what every
design of the batch shares (docs/map.md, "Cold builds, fourth round" and "fifth round"). It needs no
compiler; a compiled library, where the cache has one, is as fast at 256 samples or a little faster.
"""

from __future__ import annotations

import casadi as ca
import numpy as np

from . import buffered
from .trajectory import phases

#: The SX operations the generated code knows, as Python expressions of their arguments ``a`` and
#: ``b`` (np is NumPy). A Function with any other operation is not converted (``numpy_function``
#: raises ``Unsupported``): its caller keeps the CasADi Function.
_OPERATIONS = {
    ca.OP_ASSIGN: "{a}",
    ca.OP_ADD: "{a} + {b}",
    ca.OP_SUB: "{a} - {b}",
    ca.OP_MUL: "{a} * {b}",
    ca.OP_DIV: "{a} / {b}",
    ca.OP_NEG: "-{a}",
    ca.OP_TWICE: "2.0 * {a}",
    ca.OP_SQ: "{a} * {a}",
    ca.OP_INV: "1.0 / {a}",
    ca.OP_SQRT: "np.sqrt({a})",
    ca.OP_EXP: "np.exp({a})",
    ca.OP_LOG: "np.log({a})",
    ca.OP_POW: "np.power({a}, {b})",
    ca.OP_CONSTPOW: "np.power({a}, {b})",
    ca.OP_SIN: "np.sin({a})",
    ca.OP_COS: "np.cos({a})",
    ca.OP_TAN: "np.tan({a})",
    ca.OP_TANH: "np.tanh({a})",
    ca.OP_ATAN: "np.arctan({a})",
    ca.OP_ATAN2: "np.arctan2({a}, {b})",
    ca.OP_FABS: "np.abs({a})",
    ca.OP_SIGN: "np.sign({a})",
    ca.OP_FMIN: "np.fmin({a}, {b})",
    ca.OP_FMAX: "np.fmax({a}, {b})",
    ca.OP_LT: "np.less({a}, {b}) * 1.0",
    ca.OP_LE: "np.less_equal({a}, {b}) * 1.0",
    ca.OP_EQ: "np.equal({a}, {b}) * 1.0",
    ca.OP_NE: "np.not_equal({a}, {b}) * 1.0",
    ca.OP_NOT: "np.equal({a}, 0.0) * 1.0",
    ca.OP_AND: "np.logical_and({a} != 0.0, {b} != 0.0) * 1.0",
    ca.OP_OR: "np.logical_or({a} != 0.0, {b} != 0.0) * 1.0",
    ca.OP_IF_ELSE_ZERO: "np.where({a} != 0.0, {b}, 0.0)",
}


class Unsupported(ValueError):
    """An SX Function with an operation ``numpy_function`` does not convert."""


def numpy_source(fn: ca.Function, name: str = "evaluate") -> str:
    """Python source of ``def name(inputs): return outputs`` running the instructions of the SX Function
    ``fn`` on NumPy values: ``inputs`` one sequence per input of its nonzeros (each an array or a
    number; arrays broadcast against each other), the result one list per output of its nonzeros."""
    if not fn.is_a("SXFunction"):
        raise Unsupported(f"{fn.name()}: not an SX Function")
    lines = [f"def {name}(inputs):"]
    lines += [f"    in{i} = inputs[{i}]" for i in range(fn.n_in())]
    lines += [f"    out{j} = [0.0] * {fn.nnz_out(j)}" for j in range(fn.n_out())]
    for k in range(fn.n_instructions()):
        op, args, res = fn.instruction_id(k), fn.instruction_input(k), fn.instruction_output(k)
        if op == ca.OP_INPUT:
            lines.append(f"    w{res[0]} = in{args[0]}[{args[1]}]")
        elif op == ca.OP_OUTPUT:
            lines.append(f"    out{res[0]}[{res[1]}] = w{args[0]}")
        elif op == ca.OP_CONST:
            lines.append(f"    w{res[0]} = {float(fn.instruction_constant(k))!r}")
        elif op in _OPERATIONS:
            slots = {"a": f"w{args[0]}", "b": f"w{args[1]}" if len(args) > 1 else ""}
            lines.append(f"    w{res[0]} = {_OPERATIONS[op].format(**slots)}")
        else:
            raise Unsupported(f"{fn.name()}: SX operation {op} has no NumPy form here")
    lines.append(f"    return [{', '.join(f'out{j}' for j in range(fn.n_out()))}]")
    return "\n".join(lines) + "\n"


def numpy_function(fn: ca.Function):
    """``numpy_source(fn)`` compiled into a Python function (a few milliseconds for a kernel's ~400
    instructions): ``f(inputs) -> outputs`` as there."""
    namespace = {"np": np, "inf": np.inf, "nan": np.nan}
    exec(compile(numpy_source(fn), f"<numpy form of {fn.name()}>", "exec"), namespace)  # noqa: S102 - our own code
    return namespace["evaluate"]


#: Sample × design values per NumPy operation at most (``BatchedPeriod`` evaluates a larger batch in
#: chunks of designs): 2^16 doubles, 0.5 MB an array, so that the kernel's few dozen live arrays stay
#: within the caches and a batch of any size within a few tens of MB.
MAX_ELEMENTS = 1 << 16


class BatchedPeriod:
    """A kernel-form period (period.py) evaluated for a batch of designs: ``prelude`` (CasADi, per
    design: what every sample shares), the per-sample arithmetic ``per_sample(phase, invariants)`` by
    NumPy on all N sample phases × P designs at once (``numpy_function``), and ``reduction(series,
    trajectory, variables, problem)`` (CasADi, per design: the period's sums and peaks of the computed
    series rows, len(rows) × N). Called as ``(trajectory, variables P columns, problem values)`` ->
    the reduction's output, one column per design: what the kernel form's Function mapped over the
    designs gives, to round-off; a batch of more than MAX_ELEMENTS / N designs in chunks of that many.
    Raises ``Unsupported`` at construction for a kernel it cannot run.

    ``variable_rows``: the rows of the prelude's input (trajectory, variables, problem) that are the
    design variables. An invariant that does not depend on them is the same for every design of a
    batch, and goes to ``per_sample`` once, so that what reads only such values and the phase (the
    trajectory's samples, the rigid link's torque: 277 of the walk's 331 SPEA operations) runs on N
    values instead of N × P, with the same result.
    """

    def __init__(self, prelude: ca.Function, per_sample: ca.Function, reduction: ca.Function, n_samples: int,
                 variable_rows: range):
        self.per_sample = numpy_function(per_sample)
        self.prelude, self.reduction = prelude, reduction
        self.n_rows, self.n_samples = per_sample.nnz_out(0), n_samples
        rows, columns = prelude.sparsity_jac(0, 0).get_triplet()
        per_design = {row for row, column in zip(rows, columns, strict=True) if column in variable_rows}
        self.common_invariants = [i not in per_design for i in range(prelude.nnz_out(0))]
        phi = phases(n_samples)
        self.phase = [np.cos(phi), np.sin(phi)]
        self._mapped: dict = {}

    def _maps(self, designs: int) -> tuple[ca.Function, ca.Function]:
        """(prelude, reduction) mapped over ``designs`` (the reduction's trajectory and problem shared)."""
        maps = self._mapped.get(designs)
        if maps is None:
            if len(self._mapped) >= 64:
                self._mapped.clear()
            maps = self._mapped[designs] = (
                self.prelude.map(f"prelude{designs}", "serial", designs, [], []),
                self.reduction.map(f"reduction{designs}", "serial", designs, [1, 3], []))
        return maps

    def __call__(self, trajectory, variables, problem_values) -> np.ndarray:
        trajectory = np.asarray(trajectory, float).ravel()
        problem_values = np.asarray(problem_values, float).ravel()
        variables = np.asarray(variables, float)
        variables = variables if variables.ndim == 2 else variables.reshape(-1, 1)  # a vector: one design
        chunk = max(1, MAX_ELEMENTS // self.n_samples)
        if variables.shape[1] > chunk:
            return np.hstack([self._batch(trajectory, variables[:, i:i + chunk], problem_values)
                              for i in range(0, variables.shape[1], chunk)])
        return self._batch(trajectory, variables, problem_values)

    def _batch(self, trajectory: np.ndarray, variables: np.ndarray, problem_values: np.ndarray) -> np.ndarray:
        designs = variables.shape[1]
        prelude, reduction = self._maps(designs)
        shared = np.vstack([np.repeat(trajectory[:, None], designs, 1), variables,
                            np.repeat(problem_values[:, None], designs, 1)])
        (invariants,) = buffered.call(prelude, shared)
        (rows,) = self.per_sample([self.phase, [column[:1, None] if common else column[:, None]
                                                for column, common in zip(invariants, self.common_invariants,
                                                                          strict=True)]])
        series = np.empty((self.n_rows, designs, self.n_samples))
        for i, row in enumerate(rows):
            series[i] = row  # broadcast: a row may not vary with the sample, or with the design
        (out,) = buffered.call(reduction, series.reshape(self.n_rows, designs * self.n_samples), trajectory,
                               variables, problem_values)
        return out
