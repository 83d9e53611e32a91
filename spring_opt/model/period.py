"""The actuator model assembled and locked into CasADi Functions, and ``evaluate``.

Two forms of the same expressions (actuators.py, drive.py, metrics.py; exact or smooth by their
``ops``, nonsmooth.py):

* the kernel form (``kernel_period``, ``period_expressions``): the per-sample arithmetic once, as an SX
  Function of (phase, trajectory, variables, widths, problem values) (``instant_kernel``), mapped over
  the N sample phases inside an MX Function, the reductions (integrals, peaks, reversal terms) as
  separate vector steps on its rows. The problem's values are an input (PROBLEM_FIELDS), so one
  Function per (harmonics, samples, smooth, sea_reversal reading) serves every problem, and its
  generated C is a loop over one kernel (30-55 KB, compiled in about 1 s: docs/map.md); what every
  sample shares is computed once before the loop (invariant.py). Every exact evaluation runs it,
  compiled or interpreted, and so do the exact derivatives of the polish and the starts
  (``metric_derivatives``): it builds in a fraction of the unrolled form's time and interprets as fast.
* the unrolled form (``symbolic_period``): N copies of the per-sample arithmetic in one SX graph, with
  the problem's values as constants: the derivatives of a long run (``derivatives_function``), and the
  reference the kernel form is tested against. Its variant ``design_period`` unrolls only the
  arithmetic that reads the design variables, the rest of every sample an input computed beforehand
  (``common_values``), and the problem's values an input: what the smooth NLPs differentiate (nlp.py;
  an exact symbolic Hessian, with which IPOPT solves 2.5-8x faster than on the kernel form,
  docs/map.md).

The trajectory coefficients and the design variables are inputs of both, so one Function serves every
task and every spring; tests/test_kernels.py holds the two forms equal to 1e-12.
"""

from __future__ import annotations

import contextlib
import dataclasses
import functools
import math
import threading
from dataclasses import dataclass, field

import casadi as ca
import numpy as np

from . import buffered, compiled
from .actuators import gearbox_output, reversal_work
from .checks import check_design, check_task
from .drive import drive, reversal_energy
from .invariant import split_invariant
from .metrics import METRIC_NAMES, SERIES_NAMES, instant_series, named_rows, period_metrics, stack_rows
from .nonsmooth import EXACT, Smooth
from .problem import Problem, load_problem
from .topology import TOPOLOGY_SPECS, Design
from .trajectory import N_DERIVATIVES, Trajectory, derivatives_at, phases, symbolic_samples
from .variables import Layout, layout
from .vectorised import BatchedPeriod, Unsupported

#: Every model variable present, no gear ratio: the layout of the model Functions users call.
FULL_LAYOUT = layout()

#: Samples per period for a trajectory of one or two harmonics. Exact metrics converge to ~1e-4
#: relative at this N (docs/model.md).
DEFAULT_SAMPLES = 256


def exact_samples(harmonics: int) -> int:
    """Samples per period of the exact model for a K-harmonic trajectory: DEFAULT_SAMPLES per two
    harmonics, so each harmonic keeps as many samples per cycle (the 7-harmonic gait example is then
    within 4e-5 of N = 4096, where 256 samples leave 2e-3)."""
    return DEFAULT_SAMPLES * max(1, math.ceil(harmonics / 2))


def instant_quantities(problem: Problem, derivatives, variables: dict, ops) -> ca.SX:
    """The SERIES_NAMES quantities at one instant, stacked; ``variables`` by name (variables.VARIABLES:
    k_p, m_p, c_s, and the gear ratio n where it is a design variable)."""
    out = gearbox_output(problem, derivatives, variables, ops)
    motor = drive(problem, out, ops, gear_ratio=variables.get("gear_ratio"))
    return instant_series(out, motor, derivatives[1])


@dataclass(frozen=True)
class SymbolicPeriod:
    """Symbols and expressions of one period: for building NLPs and exact objectives on top (nlp.py,
    case.py). SX in the unrolled form (``symbolic_period``), MX in the kernel form (``kernel_period``)."""

    trajectory: object  # [ω, c_0, a_1..a_K, b_1..b_K]
    variables: object   # the design vector of ``layout``: (k_p, m_p, c_s), and the gear ratio n where it is one
    widths: object      # (speed width [rad/s], power width [W]); empty for the exact model
    series: dict        # SERIES_NAMES -> 1×N expressions
    metrics: dict       # METRIC_NAMES -> scalar expressions
    drive: object       # DRIVE_FIELDS values when the motor and gearbox are inputs; else empty
    problem: object = None  # the kernel form's PROBLEM_FIELDS input (None: the problem's values are constants)


#: The Problem fields the model's expressions read, by name: the ``problem`` input of the kernel-form
#: Functions (``problem_vector`` builds it). The supply voltage is not among them: only limits read it.
PROBLEM_FIELDS = ("mass_kg", "com_distance_m", "gravity_m_s2", "J_l1_kg_m2", "J_l2_kg_m2", "T_c_l1_Nm",
                  "T_c_l2_Nm", "nu_l1_Nms_rad", "nu_l2_Nms_rad", "gear_ratio", "J_tr_kg_m2", "eta_tr",
                  "J_m_kg_m2", "k_t_Nm_A", "R_ohm", "L_H", "I_nl_A", "omega_nl_rpm")

#: Problem fields of the motor and the gearbox (a subset of PROBLEM_FIELDS), in the order of the
#: ``drive`` input of a model built with ``drive_inputs`` (a catalogue's motor–gearhead pairs share one build).
DRIVE_FIELDS = ("gear_ratio", "eta_tr", "J_tr_kg_m2", "J_m_kg_m2", "k_t_Nm_A", "R_ohm", "L_H", "I_nl_A",
                "omega_nl_rpm")


def problem_vector(problem: Problem) -> np.ndarray:
    """The PROBLEM_FIELDS values of ``problem`` (SI), in that order: the kernel form's ``problem`` input."""
    return np.array([getattr(problem, name) for name in PROBLEM_FIELDS], float)


def problem_columns(problem: Problem, drive) -> np.ndarray:
    """PROBLEM_FIELDS columns (P × M): the problem's values with the DRIVE_FIELDS rows of ``drive``
    (9 × M, a motor and gearbox per column) in their places, by name."""
    drive = np.asarray(drive, float).reshape(len(DRIVE_FIELDS), -1)
    columns = np.tile(problem_vector(problem)[:, None], (1, drive.shape[1]))
    for row, name in zip(drive, DRIVE_FIELDS, strict=True):
        columns[PROBLEM_FIELDS.index(name)] = row
    return columns


def symbolic_problem(values, sea_reversal: str) -> Problem:
    """A Problem whose PROBLEM_FIELDS are the entries of the symbol ``values`` (no checks: symbols),
    read as ``sea_reversal``; its supply voltage is NaN (no expression reads it)."""
    return Problem(name="symbolic", description="", U_supply_V=math.nan, sea_reversal=sea_reversal,
                   **{name: values[i] for i, name in enumerate(PROBLEM_FIELDS)})


def _with_drive(problem: Problem, drive):
    """The problem with its DRIVE_FIELDS replaced by the entries of a symbol (no checks: symbols)."""
    return dataclasses.replace(problem, **{name: drive[i] for i, name in enumerate(DRIVE_FIELDS)})


def _period_metrics(problem: Problem, series: dict, trajectory, variables, layout: Layout, ops) -> dict:
    """METRIC_NAMES of one period from its sampled SERIES_NAMES rows (``reversal_and_metrics``), the
    series spring's c_s where the topology has one. Shared by both forms (SX rows or MX rows)."""
    c_s = variables[layout.index("c_s")] if "c_s" in layout else None
    return reversal_and_metrics(problem, series, 2 * math.pi / trajectory[0], c_s, ops)[0]


def reversal_and_metrics(problem: Problem, series: dict, period_s, c_s, ops) -> tuple[dict, object]:
    """(METRIC_NAMES of one period from its sampled SERIES_NAMES rows, the reversal energy per sample
    interval or None): the reversal terms where the problem's reading has them and there is a series
    spring (``c_s`` not None; docs/model.md), then the sums and peaks of metrics.period_metrics. For the
    single joint and for each joint of a robot."""
    reversal = None
    if problem.sea_reversal == "quasi_static" and c_s is not None:  # a series spring: docs/model.md
        n_samples = series["elec_power_W"].numel()
        work = reversal_work(problem, series["link_speed_rad_s"], series["link_load_Nm"],
                             series["link_load_rate_Nm_s"], c_s, period_s / n_samples)
        reversal = (work, reversal_energy(problem, work, period_s, ops))
    return period_metrics(series, period_s, ops, reversal), None if reversal is None else reversal[1]


@functools.lru_cache(maxsize=64)
def symbolic_period(problem: Problem, harmonics: int, n_samples: int, smooth: bool,
                    layout: Layout = FULL_LAYOUT, drive_inputs: bool = False) -> SymbolicPeriod:
    """The whole-period model as SX expressions of (trajectory, variables, widths): the unrolled form.

    ``layout`` (variables.py) names the entries of ``variables``: the model variables a topology lacks
    are held at zero in the expressions (smaller NLPs for PEA and SEA), though they stay inputs; with
    the gear ratio in it, n is a design variable (the problem's n is then not used). ``drive_inputs``:
    the motor and gearbox values (DRIVE_FIELDS) are the symbol ``drive`` instead of the problem's.
    Cached: the NLPs and the polish's derivatives share one construction.
    """
    if drive_inputs:
        sym, drive = _unrolled_period(lambda values: _with_drive(problem, values), len(DRIVE_FIELDS), harmonics,
                                      n_samples, smooth, layout)
        return dataclasses.replace(sym, drive=drive)
    return _unrolled_period(lambda values: problem, 0, harmonics, n_samples, smooth, layout)[0]


def _unrolled_period(problem_of, n_inputs: int, harmonics: int, n_samples: int, smooth: bool,
                     layout: Layout) -> tuple[SymbolicPeriod, ca.SX]:
    """(the unrolled period, its SX input of ``n_inputs`` problem values): the per-sample arithmetic of
    ``problem_of(symbol)`` (a Problem, some of whose values may be the symbol's entries) mapped over
    the N samples and expanded into one SX graph, then the period's metrics."""
    inputs = ca.SX.sym("inputs", n_inputs)
    point_inputs = ca.SX.sym("point_inputs", n_inputs)
    traj, samples = symbolic_samples(harmonics, n_samples)                # 6 × N, shared
    variables = ca.SX.sym("variables", layout.size)
    widths = ca.SX.sym("widths", 2) if smooth else ca.SX.sym("widths", 0)
    ops = Smooth(widths[0], widths[1]) if smooth else EXACT

    point_derivatives = ca.SX.sym("theta_derivatives", N_DERIVATIVES)
    point_variables = ca.SX.sym("point_variables", layout.size)
    point_widths = ca.SX.sym("point_widths", widths.numel())
    point_ops = Smooth(point_widths[0], point_widths[1]) if smooth else EXACT
    instant = ca.Function("instant", [point_derivatives, point_variables, point_widths, point_inputs],
                          [instant_quantities(problem_of(point_inputs), point_derivatives,
                                              layout.symbols(point_variables), point_ops)])

    rows_matrix = instant.map(n_samples)(samples, ca.repmat(variables, 1, n_samples),
                                         ca.repmat(widths, 1, n_samples), ca.repmat(inputs, 1, n_samples))
    series = named_rows(rows_matrix, SERIES_NAMES)
    metrics = _period_metrics(problem_of(inputs), series, traj, variables, layout, ops)
    return SymbolicPeriod(traj, variables, widths, series, metrics, ca.SX(0, 1)), inputs


#: The inputs of the kernel every sample shares, stacked into one (CasADi's map copies a shared input
#: once per sample; one input makes that one copy).
SHARED_INPUTS = ("trajectory", "variables", "problem", "widths")


@functools.lru_cache(maxsize=64)
def instant_kernel(harmonics: int, smooth: bool, layout: Layout = FULL_LAYOUT) -> ca.Function:
    """The per-sample arithmetic once: an SX Function (phase, shared) -> the SERIES_NAMES at that
    instant. ``phase`` is (cos ω t, sin ω t); ``shared`` stacks SHARED_INPUTS: the trajectory
    [ω, c_0, a_1..a_K, b_1..b_K], the layout's variables, the PROBLEM_FIELDS vector and (smooth
    model only) the two widths."""
    phase = ca.SX.sym("phase", 2)
    sizes = {"trajectory": 2 + 2 * harmonics, "variables": layout.size, "problem": len(PROBLEM_FIELDS),
             "widths": 2 if smooth else 0}
    parts = {name: ca.SX.sym(name, sizes[name]) for name in SHARED_INPUTS}
    derivatives = ca.SX.sym("theta_derivatives", N_DERIVATIVES)
    widths = parts["widths"]
    ops = Smooth(widths[0], widths[1]) if smooth else EXACT
    problem = symbolic_problem(parts["problem"], "paper")  # the reading does not enter an instant
    # on a derivatives symbol (time_derivative differentiates by it), then called on the sampled ones
    instant = ca.Function("instant", [derivatives, *parts.values()],
                          [instant_quantities(problem, derivatives, layout.symbols(parts["variables"]), ops)])
    rows = instant(derivatives_at(parts["trajectory"], harmonics, phase[0], phase[1]), *parts.values())
    shared = ca.vertcat(*parts.values())
    return ca.Function("kernel", [phase, shared], [rows], ["phase", "shared"], ["series"])


@functools.lru_cache(maxsize=64)
def design_split(harmonics: int, smooth: bool, layout: Layout,
                 rows: tuple[str, ...] = SERIES_NAMES) -> tuple[ca.Function, ca.Function]:
    """(common, per_design): ``instant_kernel`` restricted to the SERIES_NAMES ``rows``, split by what
    reads the design variables (invariant.split_invariant with the variables as the varying input).
    ``common(rest)``, rest the phase, trajectory, problem and widths of one sample, gives the values
    the design's arithmetic reads (the trajectory's derivatives, the rigid link's torque, ...) and the
    rows the design leaves alone; ``per_design(variables, common values)`` the ``rows``. The NLPs take
    the common values of every sample as parameters (``design_period``); a batch of exact designs
    computes them once (``design_split_period``)."""
    kernel = instant_kernel(harmonics, smooth, layout)
    phase, shared = kernel.sx_in()
    start, stop = 2 + 2 * harmonics, 2 + 2 * harmonics + layout.size  # the variables within ``shared``
    rest = ca.vertcat(phase, shared[:start], shared[stop:])
    kept = kernel(phase, shared)[[SERIES_NAMES.index(name) for name in rows], :]
    return split_invariant(ca.Function("instant", [shared[start:stop], rest], [kept], ["variables", "rest"],
                                       ["series"]))


@functools.lru_cache(maxsize=64)
def design_split_period(harmonics: int, n_samples: int, layout: Layout, sea_reversal: str,
                        rows: tuple[str, ...]) -> tuple[ca.Function, SymbolicPeriod, ca.MX]:
    """The exact kernel form for a batch of designs on one task, split by what reads the design
    variables (``design_split``): (common, sym, common_symbol). ``common(trajectory, problem)`` gives
    the common values of the N samples (one column a sample), which a batch computes once; ``sym`` is
    ``kernel_period``'s period of ``rows`` as MX expressions of (trajectory, variables, problem) and of
    ``common_symbol``, on the design's own arithmetic alone. Both map their per-sample part over the
    samples in blocks, with what every sample shares hoisted out first (as ``sample_blocks``).
    Together they give kernel_period's values to the last bit (tests/test_kernels.py)."""
    common, per_design = design_split(harmonics, False, layout, rows)
    block = math.gcd(n_samples, BLOCK_SAMPLES)
    trajectory, variables, widths, values = _kernel_symbols(harmonics, False, layout)
    phase, shared = ca.SX.sym("phase", 2), ca.SX.sym("shared", common.nnz_in(0) - 2)  # shared: trajectory, problem
    prelude, per_sample = split_invariant(ca.Function("common", [phase, shared], [common(ca.vertcat(phase, shared))]))
    columns = _in_blocks(per_sample, block).map("common", "serial", n_samples // block, [1], [])(
        _phase_table(n_samples), prelude(ca.vertcat(trajectory, values)))
    common_fn = ca.Function("common", [trajectory, values], [columns], ["trajectory", "problem"], ["common"])
    sample_common, own = ca.SX.sym("common", per_design.nnz_in(1)), ca.SX.sym("variables", layout.size)
    prelude, per_sample = split_invariant(ca.Function("design", [sample_common, own], [per_design(own, sample_common)]))
    common_symbol = ca.MX.sym("common", per_design.nnz_in(1), n_samples)
    computed = _in_blocks(per_sample, block).map("period", "serial", n_samples // block, [1], [])(
        common_symbol, prelude(variables))
    sym = _reduced(computed, trajectory, variables, widths, values, harmonics, False, layout, sea_reversal, rows)
    return common_fn, sym, common_symbol


def _phase_table(n_samples: int) -> ca.DM:
    """(cos ω t, sin ω t) at the N sample phases, one column a sample (as ``trajectory.sample``
    computes them): the kernel form's varying input."""
    phi = phases(n_samples)
    return ca.DM(np.vstack([np.cos(phi), np.sin(phi)]))


def _in_blocks(per_sample: ca.Function, block: int) -> ca.Function:
    """``per_sample(varying, invariants)`` on ``block`` columns of ``varying`` at once, the invariants
    shared: the unit the kernel form maps serially over the samples."""
    varying = ca.SX.sym("varying", per_sample.nnz_in(0), block)
    invariants = ca.SX.sym("invariants", per_sample.nnz_in(1))
    rows = per_sample.map(block)(varying, ca.repmat(invariants, 1, block))
    return ca.Function("block", [varying, invariants], [rows], ["varying", "invariants"], ["series"])


@functools.lru_cache(maxsize=64)
def design_period(sea_reversal: str, harmonics: int, n_samples: int, smooth: bool,
                  layout: Layout) -> tuple[SymbolicPeriod, ca.SX]:
    """(the unrolled period on the design's arithmetic alone, its input ``common``): SX expressions of
    the variables, of the common values of the N samples (``common``, ``design_split``'s, one column a
    sample: ``common_values`` computes them) and of the trajectory, widths and problem (the period's
    sums and peaks read those). What the smooth NLPs differentiate (nlp.py): nlpsol's derivatives then
    walk only what depends on the design (the walk's SPEA NLP builds in 0.15 s instead of 0.33 s);
    the same values as ``symbolic_period`` to round-off (tests/test_kernels.py)."""
    _, per_design = design_split(harmonics, smooth, layout)
    trajectory, variables, widths, values = _kernel_symbols(harmonics, smooth, layout, ca.SX)
    common = ca.SX.sym("common", per_design.nnz_in(1), n_samples)
    series = named_rows(per_design.map(n_samples)(ca.repmat(variables, 1, n_samples), common), SERIES_NAMES)
    ops = Smooth(widths[0], widths[1]) if smooth else EXACT
    metrics = _period_metrics(symbolic_problem(values, sea_reversal), series, trajectory, variables, layout, ops)
    return SymbolicPeriod(trajectory, variables, widths, series, metrics, ca.SX(0, 1), values), common


@functools.lru_cache(maxsize=64)
def common_values(harmonics: int, n_samples: int, smooth: bool, layout: Layout) -> ca.Function:
    """(trajectory, widths, problem) -> ``design_period``'s ``common`` input: ``design_split``'s common
    values at the N sample phases (one column a sample)."""
    common, _ = design_split(harmonics, smooth, layout)
    trajectory, _, widths, values = _kernel_symbols(harmonics, smooth, layout)
    rest = ca.vertcat(_phase_table(n_samples), ca.repmat(ca.vertcat(trajectory, values, widths), 1, n_samples))
    return ca.Function("common_values", [trajectory, widths, values], [common.map(n_samples)(rest)],
                       ["trajectory", "widths", "problem"], ["common"])


#: Samples per call of the mapped kernel (``sample_blocks``): 4 and 8 ran alike, 1 some 10 % slower
#: (the map's per-call copies); 16 and more, without the hoisting, no faster for 2-5× the C
#: (measured 2026-12-20, docs/map.md).
BLOCK_SAMPLES = 4


@functools.lru_cache(maxsize=64)
def split_kernel(harmonics: int, smooth: bool, layout: Layout,
                 rows: tuple[str, ...] = SERIES_NAMES) -> tuple[ca.Function, ca.Function]:
    """(prelude, per_sample) of ``instant_kernel`` restricted to the SERIES_NAMES ``rows`` (the others'
    arithmetic dropped), split by invariant.split_invariant: ``prelude(shared)`` the values every
    sample shares, ``per_sample(phase, invariants)`` the rest, one sample."""
    kernel = instant_kernel(harmonics, smooth, layout)
    phase, shared = kernel.sx_in()
    kept = kernel(phase, shared)[[SERIES_NAMES.index(name) for name in rows], :]
    return split_invariant(ca.Function("kernel", [phase, shared], [kept], ["phase", "shared"], ["series"]))


@functools.lru_cache(maxsize=64)
def sample_blocks(harmonics: int, smooth: bool, layout: Layout, block: int,
                  rows: tuple[str, ...] = SERIES_NAMES) -> tuple[ca.Function, ca.Function]:
    """(prelude, block) of ``instant_kernel`` restricted to the SERIES_NAMES ``rows``:
    ``prelude(shared)`` the values every sample shares, computed once (invariant.split_invariant: the
    problem's derived values, the trajectory's ω², ...); ``block(phases, invariants)`` the per-sample
    rest on ``block`` phases (2 × block) at once, the ``rows`` only (the others' arithmetic dropped)."""
    prelude, per_sample = split_kernel(harmonics, smooth, layout, rows)
    return prelude, _in_blocks(per_sample, block)


@functools.lru_cache(maxsize=64)
def metric_rows(harmonics: int, smooth: bool, layout: Layout, sea_reversal: str) -> dict:
    """METRIC_NAMES -> the SERIES_NAMES rows each reads (a frozenset), found on rows that are symbols."""
    probe, series = _row_probe(harmonics, smooth, layout, sea_reversal)
    return dict(zip(probe.metrics, _rows_read(series, list(probe.metrics.values())), strict=True))


@functools.lru_cache(maxsize=64)
def _row_probe(harmonics: int, smooth: bool, layout: Layout, sea_reversal: str) -> tuple[SymbolicPeriod, ca.MX]:
    """(a period in the kernel form's symbols whose SERIES_NAMES rows are the rows of one symbol, that
    symbol): 8 samples, since what reads what does not depend on N."""
    trajectory, variables, widths, values = _kernel_symbols(harmonics, smooth, layout)
    stacked = ca.MX.sym("series", len(SERIES_NAMES), 8)
    series = dict(zip(SERIES_NAMES, ca.vertsplit(stacked, 1), strict=True))
    ops = Smooth(widths[0], widths[1]) if smooth else EXACT
    metrics = _period_metrics(symbolic_problem(values, sea_reversal), series, trajectory, variables, layout, ops)
    return SymbolicPeriod(trajectory, variables, widths, series, metrics, ca.MX(0, 1), values), stacked


def _rows_read(stacked: ca.MX, expressions: list) -> list[frozenset]:
    """Per expression, the SERIES_NAMES rows of the probe's ``stacked`` symbol it depends on
    (structurally: a sign or a comparison counts), from one Jacobian sparsity pattern."""
    joined = ca.vertcat(*[ca.vec(ca.MX(e)) for e in expressions])
    pattern = ca.jacobian_sparsity(joined, ca.vec(stacked))
    rows, columns = pattern.get_triplet()
    read = [set() for _ in range(joined.numel())]
    for row, column in zip(rows, columns, strict=True):
        read[row].add(SERIES_NAMES[column % len(SERIES_NAMES)])  # vec() is column-major
    out, start = [], 0
    for e in expressions:
        size = ca.MX(e).numel()
        out.append(frozenset().union(*read[start:start + size]))
        start += size
    return out


def rows_read(build, harmonics: int, smooth: bool, layout: Layout, sea_reversal: str) -> tuple[str, ...]:
    """The SERIES_NAMES rows (in that order) that ``build(sym)``, a list of expressions of a
    SymbolicPeriod (its series, metrics and variables), reads: the ``rows`` of a ``kernel_period``
    that computes only those."""
    probe, stacked = _row_probe(harmonics, smooth, layout, sea_reversal)
    read = frozenset().union(*_rows_read(stacked, build(probe)))
    return tuple(name for name in SERIES_NAMES if name in read)


@functools.lru_cache(maxsize=64)
def kernel_period(harmonics: int, n_samples: int, smooth: bool, layout: Layout = FULL_LAYOUT,
                  sea_reversal: str = "quasi_static", rows: tuple[str, ...] = SERIES_NAMES) -> SymbolicPeriod:
    """The whole-period model in the kernel form: MX expressions of (trajectory, variables, widths,
    problem), ``instant_kernel`` mapped (serially) over the N sample phases (their cosines and sines
    a constant table, as ``trajectory.sample`` computes them), in blocks of BLOCK_SAMPLES with what
    every sample shares computed once before (``sample_blocks``), the metrics as vector steps on its rows.
    ``sea_reversal`` (problem.SEA_REVERSALS) is structural: it says whether the reversal terms exist.
    ``rows``: the SERIES_NAMES computed (``rows_read`` finds those an objective needs); the others'
    rows in ``series`` are NaN, and ``metrics`` holds the metrics that read only ``rows`` (``metric_rows``).
    The same values as ``symbolic_period`` to round-off (tests/test_kernels.py)."""
    trajectory, variables, widths, values = _kernel_symbols(harmonics, smooth, layout)
    table = _phase_table(n_samples)
    prelude, block = sample_blocks(harmonics, smooth, layout, math.gcd(n_samples, BLOCK_SAMPLES), rows)
    period = block.map("period", "serial", n_samples // block.size2_in(0), [1], [])
    computed = period(table, prelude(ca.vertcat(trajectory, variables, values, widths)))
    return _reduced(computed, trajectory, variables, widths, values, harmonics, smooth, layout, sea_reversal, rows)


def batched_period(harmonics: int, n_samples: int, layout: Layout, sea_reversal: str, rows: tuple[str, ...],
                   outputs) -> BatchedPeriod | None:
    """The exact ``outputs(sym)`` (a list of expressions of a SymbolicPeriod) of ``kernel_period`` with
    these ``rows`` as a vectorised.BatchedPeriod, inputs (trajectory, variables, problem): the
    per-sample arithmetic by NumPy, the reductions a CasADi Function of the computed rows (len(rows) ×
    N) instead of the mapped kernel; None for a kernel NumPy cannot run (``Unsupported``)."""
    trajectory, variables, widths, values = _kernel_symbols(harmonics, False, layout)
    computed = ca.MX.sym("series", len(rows), n_samples)
    sym = _reduced(computed, trajectory, variables, widths, values, harmonics, False, layout, sea_reversal, rows)
    reduction = ca.Function("reduction", [computed, trajectory, variables, values], [ca.vertcat(*outputs(sym))],
                            ["series", "trajectory", "variables", "problem"], ["outputs"])
    try:
        return BatchedPeriod(*split_kernel(harmonics, False, layout, rows), reduction, n_samples,
                             range(trajectory.numel(), trajectory.numel() + layout.size))
    except Unsupported:
        return None


def _kernel_symbols(harmonics: int, smooth: bool, layout: Layout, kind=ca.MX):
    """The model's inputs as symbols of ``kind`` (MX for the kernel form, SX for ``design_period``):
    trajectory, variables, widths, problem (PROBLEM_FIELDS)."""
    return (kind.sym("trajectory", 2 + 2 * harmonics), kind.sym("variables", layout.size),
            kind.sym("widths", 2 if smooth else 0), kind.sym("problem", len(PROBLEM_FIELDS)))


def _reduced(computed, trajectory, variables, widths, values, harmonics: int, smooth: bool, layout: Layout,
             sea_reversal: str, rows: tuple[str, ...]) -> SymbolicPeriod:
    """The period's series and metrics from its ``computed`` SERIES_NAMES ``rows`` (len(rows) × N)."""
    n_samples = computed.size2()
    series = named_rows(computed, rows)
    ops = Smooth(widths[0], widths[1]) if smooth else EXACT
    # the rows not computed are NaN (a value that read one would show it); the metrics that read them dropped
    series = {name: series.get(name, ca.MX(ca.DM.nan(1, n_samples))) for name in SERIES_NAMES}
    metrics = _period_metrics(symbolic_problem(values, sea_reversal), series, trajectory, variables, layout, ops)
    reads = metric_rows(harmonics, smooth, layout, sea_reversal)
    metrics = {name: value for name, value in metrics.items() if reads[name] <= set(rows)}
    return SymbolicPeriod(trajectory, variables, widths, series, metrics, ca.MX(0, 1), values)


def bind_problem(fn: ca.Function, problem: Problem, drive_inputs: bool = False) -> ca.Function:
    """``fn`` (a kernel-form Function whose last input is ``problem``, PROBLEM_FIELDS) with the
    problem's values in it: the same inputs without ``problem``; with ``drive_inputs``, a last input
    ``drive`` (DRIVE_FIELDS) replaces the motor's and gearbox's values."""
    inputs = fn.mx_in()[:-1]
    names = [fn.name_in(i) for i in range(fn.n_in() - 1)]
    values = ca.DM(problem_vector(problem))
    extra = []
    if drive_inputs:
        drive = ca.MX.sym("drive", len(DRIVE_FIELDS))
        by_name = {name: values[i] for i, name in enumerate(PROBLEM_FIELDS)}
        by_name.update({name: drive[i] for i, name in enumerate(DRIVE_FIELDS)})
        values = ca.vertcat(*[by_name[name] for name in PROBLEM_FIELDS])
        extra = [drive]
    outputs = fn.call(inputs + [values])
    return ca.Function(fn.name(), inputs + extra, outputs, names + ["drive"] * drive_inputs,
                       [fn.name_out(j) for j in range(fn.n_out())])


def period_expressions(problem: Problem, harmonics: int, n_samples: int, smooth: bool):
    """(metrics Function, series Function) in the kernel form, inputs (trajectory, variables[, widths],
    problem) with ``problem`` the PROBLEM_FIELDS vector: interpreted MX Functions, and what the compile
    cache compiles (compiled.py), one library for every problem. Only ``problem.sea_reversal`` is read
    (one build per reading serves every problem)."""
    return _period_kernels(problem.sea_reversal, harmonics, n_samples, smooth)


@functools.lru_cache(maxsize=64)
def _period_kernels(sea_reversal: str, harmonics: int, n_samples: int, smooth: bool):
    sym = kernel_period(harmonics, n_samples, smooth, FULL_LAYOUT, sea_reversal)
    inputs = [sym.trajectory, sym.variables] + ([sym.widths] if smooth else []) + [sym.problem]
    names = ["trajectory", "variables"] + (["widths"] if smooth else []) + ["problem"]
    metrics = ca.Function("metrics", inputs, [stack_rows(sym.metrics, METRIC_NAMES)], names, ["metrics"])
    series = ca.Function("series", inputs, [stack_rows(sym.series, SERIES_NAMES)], names, ["series"])
    return metrics, series


#: Calls of one (problem, metric, samples, layout)'s derivatives after which ``derivatives_function``
#: builds the unrolled form's. Measured (K = 1, 256 samples, 2026-12-20): the unrolled SX Hessian
#: takes 0.1-0.25 s to build and 0.4-1.3 ms a call, the kernel form's MX Hessian 0.05 s and 2.5-8.6
#: ms. A one-shot design of the four topologies makes 1-4 calls a key (30°, 15°, 6 rad/s), so it
#: keeps the cheap build; a map (2 calls a cell) or a notebook's second or third design switches, and
#: in-process designs then run as fast as before (PEA + SEA warm 18-19 ms against 23 ms; 25-27 ms
#: when the switch came after 20 calls). The two agree to 1e-12 (tests/test_kernels.py).
UNROLLED_AFTER_CALLS = 8
_derivative_calls: dict = {}
_unrolled_from_the_start = threading.local()


@contextlib.contextmanager
def unrolled_derivatives_first():
    """Within it, in this thread, ``derivatives_function`` gives the unrolled form from the first call:
    for callers that make many calls (a map's cells, two a cell) and whose values must not depend on
    what the process ran before (a map resumed on other workers gives the same values to the last
    digit, tests/test_maps.py)."""
    before = getattr(_unrolled_from_the_start, "on", False)
    _unrolled_from_the_start.on = True
    try:
        yield
    finally:
        _unrolled_from_the_start.on = before


def derivatives_function(problem: Problem, metric: str, harmonics: int, n_samples: int, layout: Layout) -> ca.Function:
    """(value, gradient, Hessian) of the exact METRIC_NAMES ``metric`` in the design vector of
    ``layout``, inputs (trajectory, variables): those of the active branch of every switch (CasADi
    differentiates if_else branch-wise and sign() as 0). The kernel form's (``metric_derivatives``,
    cheap to build) for the first UNROLLED_AFTER_CALLS calls, then the unrolled form's (``unrolled_derivatives``,
    cheaper to call)."""
    key = (problem, metric, harmonics, n_samples, layout)
    calls = _derivative_calls[key] = _derivative_calls.get(key, 0) + 1
    if len(_derivative_calls) > 256:  # a bound on the counts kept; a key dropped counts afresh
        _derivative_calls.clear()
    if calls > UNROLLED_AFTER_CALLS or getattr(_unrolled_from_the_start, "on", False):
        return unrolled_derivatives(problem, metric, harmonics, n_samples, layout)
    return bind_problem(metric_derivatives(metric, harmonics, n_samples, layout, problem.sea_reversal), problem)


@functools.lru_cache(maxsize=64)
def metric_derivatives(metric: str, harmonics: int, n_samples: int, layout: Layout, sea_reversal: str) -> ca.Function:
    """``derivatives_function`` in the kernel form: MX (only the rows the metric reads), inputs
    (trajectory, variables, problem). It builds in 0.05-0.15 s whatever N, where the unrolled form's SX
    Hessian took 0.1-1.3 s (1024 samples, 7 harmonics), and evaluates in 2.5-37 ms against 0.4-9 ms
    (measured 2026-12-20, docs/map.md)."""
    rows = rows_read(lambda sym: [sym.metrics[metric]], harmonics, False, layout, sea_reversal)
    sym = kernel_period(harmonics, n_samples, False, layout, sea_reversal, rows)
    value = sym.metrics[metric]
    hess, grad = ca.hessian(value, sym.variables)
    return ca.Function("metric_derivatives", [sym.trajectory, sym.variables, sym.problem], [value, grad, hess],
                       ["trajectory", "variables", "problem"], ["value", "gradient", "hessian"])


@functools.lru_cache(maxsize=32)
def unrolled_derivatives(problem: Problem, metric: str, harmonics: int, n_samples: int, layout: Layout) -> ca.Function:
    """``derivatives_function`` in the unrolled form: an SX Function of (trajectory, variables)."""
    sym = symbolic_period(problem, harmonics, n_samples, smooth=False, layout=layout)
    value = sym.metrics[metric]
    hess, grad = ca.hessian(value, sym.variables)
    return ca.Function("metric_derivatives", [sym.trajectory, sym.variables], [value, grad, hess],
                       ["trajectory", "variables"], ["value", "gradient", "hessian"])


@functools.lru_cache(maxsize=64)
def unrolled_expressions(problem: Problem, harmonics: int, n_samples: int, smooth: bool, drive_inputs: bool = False):
    """(metrics Function, series Function) in the unrolled form (``symbolic_period``), inputs
    (trajectory, variables[, widths][, drive]), the problem's values constants (``drive_inputs``: but
    the DRIVE_FIELDS): the reference the kernel form is tested against (tests/test_kernels.py), and
    the interpreted baseline of the benchmarks."""
    sym = symbolic_period(problem, harmonics, n_samples, smooth, drive_inputs=drive_inputs)
    inputs = [sym.trajectory, sym.variables] + ([sym.widths] if smooth else []) + ([sym.drive] if drive_inputs else [])
    names = ["trajectory", "variables"] + (["widths"] if smooth else []) + (["drive"] if drive_inputs else [])
    metrics = ca.Function("metrics", inputs, [stack_rows(sym.metrics, METRIC_NAMES)], names, ["metrics"])
    series = ca.Function("series", inputs, [stack_rows(sym.series, SERIES_NAMES)], names, ["series"])
    return metrics, series


def period_identity(problem: Problem, harmonics: int, n_samples: int, which: str) -> str:
    """What the exact ``which`` ("metrics" or "series") Function of ``period_expressions`` is built
    from, as text: its compile cache key (compiled.py). Not the problem's values (an input), only its
    structural reading ``sea_reversal``."""
    return repr(("period", which, problem.sea_reversal, FULL_LAYOUT.key, harmonics, n_samples))


@functools.lru_cache(maxsize=64)
def period_functions(problem: Problem, harmonics: int, n_samples: int, smooth: bool,
                     drive_inputs: bool = False):
    """(metrics Function, series Function) of ``problem``, inputs (trajectory, variables[, widths][,
    drive]): the kernel form with the problem's values bound in (``bind_problem``), compiled where the
    cache holds its libraries (compiled.py; ``optimise.precompile`` compiles them), else interpreted
    (as fast as the unrolled form interpreted, and 10x cheaper to build at 1024 samples: docs/map.md).
    The same values either way, to round-off (tests/test_kernels.py)."""
    general = period_expressions(problem, harmonics, n_samples, smooth)
    found = general
    if not smooth:
        identities = [period_identity(problem, harmonics, n_samples, which) for which in ("metrics", "series")]
        found = [compiled.lookup(fn, identity) if compiled.cached(identity) else fn
                 for fn, identity in zip(general, identities, strict=True)]
    return tuple(bind_problem(fn, problem, drive_inputs) for fn in found)


def library_function(kernel_of, identity: str) -> ca.Function | None:
    """The kernel-form Function ``kernel_of()`` compiled, where the compile cache holds its library
    for ``identity`` (compiled.py); else None, and the library is awaited (compiled.refresh)."""
    if not compiled.cached(identity):
        return None
    kernel = kernel_of()
    fn = compiled.lookup(kernel, identity)
    return None if fn is kernel else fn


@functools.lru_cache(maxsize=64)
def _metrics_batched(sea_reversal: str, harmonics: int, n_samples: int) -> BatchedPeriod | None:
    """The exact metrics (METRIC_NAMES) of ``period_expressions`` batched (``batched_period``): what
    ``evaluate`` runs without a library."""
    return batched_period(harmonics, n_samples, FULL_LAYOUT, sea_reversal, SERIES_NAMES,
                          lambda sym: [stack_rows(sym.metrics, METRIC_NAMES)])


def exact_function(kernel_of, identity: str, batched_of, problem: Problem, batch: int = 1):
    """What a hot exact evaluation calls (buffered.call), inputs (trajectory, variables): the kernel-form
    Function ``kernel_of()`` (inputs trajectory, variables, problem) compiled where the cache holds its
    library for ``identity``, mapped over ``batch`` designs, the problem's values bound in; else
    ``interpreted_function``'s."""
    fn = library_function(kernel_of, identity)
    if fn is None:
        return interpreted_function(kernel_of, batched_of, problem, batch)
    return _batch_bound(fn, problem, batch)


def interpreted_function(kernel_of, batched_of, problem: Problem, batch: int = 1):
    """``exact_function`` without a library: the vectorised.BatchedPeriod ``batched_of()`` with the
    problem's values bound (the same values to round-off); else, for a kernel NumPy cannot run,
    ``kernel_of()`` interpreted."""
    batched = batched_of()
    if batched is not None:
        return functools.partial(batched, problem_values=problem_vector(problem))
    return _batch_bound(kernel_of(), problem, batch)


def _batch_bound(fn: ca.Function, problem: Problem, batch: int) -> ca.Function:
    """``fn`` (inputs trajectory, variables, problem) mapped over ``batch`` designs, the problem bound."""
    if batch > 1:  # the trajectory (input 0) and the problem (input 2) are shared by the batch's designs
        fn = fn.map(f"map{batch}", "serial", batch, [0, 2], [])
    return bind_problem(fn, problem)


def split_function(parts_of, identities: tuple[str, str], problem: Problem, batch: int = 1) -> ca.Function | None:
    """A batch's exact evaluation from the compiled pair ``parts_of()`` = (common, design) of
    ``design_split_period`` (their library identities ``identities``), inputs (trajectory, variables):
    the common values once, then ``design`` mapped over the ``batch`` designs, the problem's values
    bound in. None where the cache lacks either library (both are then awaited, compiled.refresh)."""
    common = library_function(lambda: parts_of()[0], identities[0])
    design = library_function(lambda: parts_of()[1], identities[1])
    if common is None or design is None:
        return None
    trajectory = ca.MX.sym("trajectory", common.size1_in(0))
    variables = ca.MX.sym("variables", design.size1_in(1), batch)
    values = ca.DM(problem_vector(problem))
    name, output = design.name(), design.name_out(0)
    if batch > 1:  # the trajectory, the common values and the problem are shared by the batch's designs
        design = design.map(f"map{batch}", "serial", batch, [0, 2, 3], [])
    rows = design(trajectory, variables, common(trajectory, values), values)
    return ca.Function(name, [trajectory, variables], [rows], ["trajectory", "variables"], [output])


@functools.lru_cache(maxsize=64)
def _metrics_function(problem: Problem, harmonics: int, n_samples: int):
    """What ``evaluate`` calls: the exact metrics of one design (``exact_function``)."""
    return exact_function(lambda: period_expressions(problem, harmonics, n_samples, False)[0],
                          period_identity(problem, harmonics, n_samples, "metrics"),
                          lambda: _metrics_batched(problem.sea_reversal, harmonics, n_samples), problem)


compiled.register_cache(_metrics_function.cache_clear)  # refresh() switches it to an appeared library


@dataclass(frozen=True)
class Evaluation:
    """Exact metrics of one design on one task."""

    design: Design
    task: Trajectory
    problem: Problem
    metrics: dict = field(repr=False)

    def to_dict(self) -> dict:
        return {"topology": self.design.topology, "design": self.design.to_dict(),
                "task": self.task.to_dict(), "problem": self.problem.name, "model": self.problem.model_dict(),
                "metrics": self.metrics}


def metrics_dict(design: Design, values) -> dict:
    """Named metrics from a metrics vector (row i is METRIC_NAMES[i]): ``topology_metrics`` of them."""
    return topology_metrics(design, named_rows(np.asarray(values).ravel(), METRIC_NAMES))


def topology_metrics(design: Design, named: dict) -> dict:
    """Metrics by name (METRIC_NAMES names; the closed loop has no ``energy_reversal_J``), in METRIC_NAMES
    order, without the springs a topology does not have, plus the series spring's peak deflection
    (peak torque / k_s) and the parallel spring's (peak torque / k_p) where it has them."""
    unknown = set(named) - set(METRIC_NAMES)
    if unknown:
        raise ValueError(f"unknown metrics {sorted(unknown)}")
    metrics = {name: float(named[name]) for name in METRIC_NAMES if name in named}
    if TOPOLOGY_SPECS[design.topology].series_spring:
        metrics["series_spring_deflection_peak_rad"] = metrics["series_spring_torque_peak_Nm"] / design.k_s
    else:
        del metrics["series_spring_torque_peak_Nm"]
        metrics.pop("energy_reversal_J", None)  # absent from the closed loop's own metrics
    if TOPOLOGY_SPECS[design.topology].parallel_spring:
        metrics["parallel_spring_deflection_peak_rad"] = (
            metrics["parallel_spring_torque_peak_Nm"] / design.k_p if design.k_p > 0 else None)
    else:
        del metrics["parallel_spring_torque_peak_Nm"]
    return metrics


def evaluate(design: Design, task: Trajectory, *, problem=None, n_samples: int | None = None) -> Evaluation:
    """Exact per-period metrics (docs/model.md names) of ``design`` tracking ``task`` perfectly, on
    ``n_samples`` per period (default ``exact_samples(task.harmonics)``)."""
    check_design(design), check_task(task)  # types and the accepted ranges (model/checks.py)
    problem = load_problem(problem)
    n_samples = n_samples or exact_samples(task.harmonics)
    (values,) = buffered.call(_metrics_function(problem, task.harmonics, n_samples), task.parameters(),
                              design.model_variables())
    return Evaluation(design, task, problem, metrics_dict(design, values))


def evaluate_many(variables, task, *, problem=None, n_samples: int | None = None, drive=None) -> dict:
    """Exact per-period metrics of M designs in one mapped call: METRIC_NAMES -> array of M.

    ``variables``: model-variable columns (variables.MODEL_VARIABLES × M: k_p [N·m/rad], m_p = k_p θ_nl
    [N·m], c_s [rad/(N·m)]; ``Layout.columns`` builds them by name).
    ``task``: a Trajectory (every design on it), or trajectory-parameter columns (Trajectory.parameters()
    rows, M columns: a task per design). ``n_samples``: per period (default ``exact_samples``).
    ``drive``: DRIVE_FIELDS columns (9 × M), a motor and gearbox per design, else the problem's own.
    """
    problem = load_problem(problem)
    variables = np.asarray(variables, float)
    m = variables.shape[1]
    if isinstance(task, Trajectory):
        harmonics, trajectory = task.harmonics, np.tile(task.parameters()[:, None], (1, m))
    else:
        trajectory = np.asarray(task, float)
        harmonics = (trajectory.shape[0] - 2) // 2               # rows [ω, c_0, a_1..a_K, b_1..b_K]
    n_samples = n_samples or exact_samples(harmonics)
    if drive is None:  # the argument lists of the other callers: one lru_cache entry each
        metrics_fn, _ = period_functions(problem, harmonics, n_samples, False)
        out = np.asarray(metrics_fn.map(m)(trajectory, variables))
    else:
        metrics_fn, _ = period_functions(problem, harmonics, n_samples, False, True)
        out = np.asarray(metrics_fn.map(m)(trajectory, variables, np.asarray(drive, float)))
    return named_rows(out, METRIC_NAMES)


def time_series(design: Design, task: Trajectory, *, problem=None, n_samples: int | None = None) -> dict:
    """Instantaneous quantities over one period (exact model): ``time_s`` plus SERIES_NAMES rows."""
    check_design(design), check_task(task)  # types and the accepted ranges (model/checks.py)
    problem = load_problem(problem)
    n_samples = n_samples or exact_samples(task.harmonics)
    _, series_fn = period_functions(problem, task.harmonics, n_samples, False)
    (rows,) = buffered.call(series_fn, task.parameters(), design.model_variables())
    out = {"time_s": phases(n_samples) / task.freq_rad_s}
    out.update(named_rows(rows, SERIES_NAMES))
    return out
