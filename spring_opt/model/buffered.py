"""Calling a CasADi Function on numpy arrays without CasADi's Python conversions.

``fn(a, b)`` from Python turns every argument into a DM and every result back into one, about 35–40 µs
a call: more than the compiled 256-sample exact objective costs itself (about 12 µs a design), and the
polish makes thousands of such calls in a map. ``call(fn, a, b)`` runs the same Function through a
FunctionBuffer whose inputs and outputs are numpy arrays, kept per Function and thread: the same
numbers (the same Function runs), for about 12 µs in all (measured 2026-12-15, benchmarks/bench_fast.py).
"""

from __future__ import annotations

import threading

import casadi as ca
import numpy as np

#: Buffers kept per thread before the oldest are dropped (each holds its Function alive).
MAX_BUFFERS = 256
_local = threading.local()


class _Buffer:
    """One Function's FunctionBuffer, its numpy inputs (dense) and outputs (their nonzeros)."""

    def __init__(self, fn: ca.Function):
        self.fn = fn
        self.buffer, self.evaluate = fn.buffer()
        self.inputs = [np.zeros(fn.nnz_in(i)) for i in range(fn.n_in())]
        self.outputs = [np.zeros(fn.nnz_out(j)) for j in range(fn.n_out())]
        for i, array in enumerate(self.inputs):
            self.buffer.set_arg(i, memoryview(array))
        for j, array in enumerate(self.outputs):
            self.buffer.set_res(j, memoryview(array))
        self.dense_in = all(fn.sparsity_in(i).is_dense() for i in range(fn.n_in()))
        self.shapes = [fn.size_out(j) for j in range(fn.n_out())]
        self.triplets = [None if fn.sparsity_out(j).is_dense() else fn.sparsity_out(j).get_triplet()
                         for j in range(fn.n_out())]

    def __call__(self, args) -> list[np.ndarray]:
        for array, arg in zip(self.inputs, args, strict=True):
            values = np.asarray(arg, float).ravel(order="F")
            if values.size == array.size:
                array[:] = values
            elif values.size and array.size % values.size == 0:  # one column for a mapped input: repeated
                array[:] = np.tile(values, array.size // values.size)
            else:
                raise ValueError(f"{self.fn.name()}: an input of {values.size} values where {array.size} are expected")
        self.evaluate()
        out = []
        for values, shape, triplet in zip(self.outputs, self.shapes, self.triplets, strict=True):
            if triplet is None:
                out.append(values.reshape(shape, order="F").copy())
            else:
                dense = np.zeros(shape)
                dense[triplet[0], triplet[1]] = values
                out.append(dense)
        return out


def call(fn: ca.Function, *args) -> list[np.ndarray]:
    """The outputs of ``fn`` at ``args`` (array-likes; one column where a mapped input wants several
    is repeated, as CasADi does), as 2-D float arrays; as ``[np.asarray(o) for o in fn(*args)]``. A
    ``fn`` that is not a CasADi Function is a callable of one output (vectorised.BatchedPeriod): called."""
    if not isinstance(fn, ca.Function):
        return [np.asarray(fn(*args), float)]
    buffers = getattr(_local, "buffers", None)
    if buffers is None:
        buffers = _local.buffers = {}
    entry = buffers.get(id(fn))
    if entry is None or entry.fn is not fn:
        if len(buffers) >= MAX_BUFFERS:
            buffers.clear()
        entry = buffers[id(fn)] = _Buffer(fn)
    if not entry.dense_in:
        result = fn(*args)
        return [np.asarray(r, float) for r in (result if isinstance(result, (list, tuple)) else [result])]
    return entry(args)
