"""Hoisting out of a per-sample kernel what is the same for every sample (loop-invariant code motion).

The kernel form (period.py) maps one SX kernel of (phase, shared) over the N sample phases. Much of
its arithmetic reads the shared input only (the problem's derived values, the trajectory's ω², the
spring's constants): the unrolled form computes it once, the mapped kernel N times, and CasADi does
not move it out of the loop. ``split_invariant`` does, on the kernel's own instructions:
``prelude(shared)`` computes once the invariant values the varying part reads, and
``per_sample(phase, invariants)`` is the rest, so that ``per_sample(phase, prelude(shared))`` is
``kernel(phase, shared)`` operation for operation (the same values to the last bit:
tests/test_kernels.py).
"""

from __future__ import annotations

import casadi as ca


def _apply(op: int, args: list):
    """The SX operation ``op`` (a CasADi op code) on one or two SX arguments."""
    if len(args) == 1:
        return ca.SX.unary(op, args[0])
    if len(args) == 2:
        return ca.SX.binary(op, args[0], args[1])
    raise ValueError(f"split_invariant: an SX operation ({op}) of {len(args)} arguments")


def split_invariant(kernel: ca.Function) -> tuple[ca.Function, ca.Function]:
    """(prelude, per_sample) of an SX Function ``kernel(varying, shared)`` of dense outputs:
    ``prelude(shared)`` -> the column of invariant values, ``per_sample(varying, invariants)`` -> the
    outputs of ``kernel``. An invariant value is hoisted where an operation that depends on
    ``varying`` reads it, or an output is invariant; constants stay in ``per_sample``."""
    inputs = [ca.SX.sym(kernel.name_in(i), kernel.sparsity_in(i)) for i in range(2)]
    original, rebuilt, varies = {}, {}, {}  # per work slot: in terms of the inputs, in per_sample's terms
    hoisted, symbols = [], []
    outputs = [ca.SX.zeros(kernel.sparsity_out(j)) for j in range(kernel.n_out())]

    def in_per_sample(slot):
        """The work slot's value as ``per_sample`` reads it: a hoisted symbol where it is invariant."""
        if rebuilt[slot] is None:
            symbols.append(ca.SX.sym(f"invariant_{len(symbols)}"))
            hoisted.append(original[slot])
            rebuilt[slot] = symbols[-1]
        return rebuilt[slot]

    for k in range(kernel.n_instructions()):
        op, args, res = kernel.instruction_id(k), kernel.instruction_input(k), kernel.instruction_output(k)
        if op == ca.OP_INPUT:
            value = inputs[args[0]].nz[args[1]]
            original[res[0]], varies[res[0]] = value, args[0] == 0
            rebuilt[res[0]] = value if args[0] == 0 else None
        elif op == ca.OP_CONST:
            value = ca.SX(kernel.instruction_constant(k))
            original[res[0]], varies[res[0]], rebuilt[res[0]] = value, False, value
        elif op == ca.OP_OUTPUT:
            outputs[res[0]].nz[res[1]] = in_per_sample(args[0])
        else:
            varying = any(varies[slot] for slot in args)
            # read the arguments before writing the result: a slot may be both
            new = _apply(op, [in_per_sample(slot) for slot in args]) if varying else None
            original[res[0]] = _apply(op, [original[slot] for slot in args])
            varies[res[0]], rebuilt[res[0]] = varying, new
    invariants = ca.vertcat(*symbols) if symbols else ca.SX(0, 1)
    prelude = ca.Function(f"{kernel.name()}_prelude", [inputs[1]], [ca.vertcat(*hoisted) if hoisted else ca.SX(0, 1)],
                          [kernel.name_in(1)], ["invariants"])
    per_sample = ca.Function(f"{kernel.name()}_per_sample", [inputs[0], invariants], outputs,
                             [kernel.name_in(0), "invariants"], [kernel.name_out(j) for j in range(kernel.n_out())])
    return prelude, per_sample
