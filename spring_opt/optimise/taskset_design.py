"""One spring per topology for a whole task set, and what each task pays for sharing it.

For every topology the design minimises the weighted objective Σ_i w_i f_i over the set's tasks
(optimise.optimise_design with a TaskSet, limits held on every task), started from each task's own
optimum among the usual starts. Each task's own optimum (optimise.design on that task alone) is kept,
so the result shows the penalty f_i(shared design) / f_i(own optimum) − 1 of every task, and the
topology decision is made on the weighted objective of the whole set.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

from ..errors import SpringOptError
from ..model.period import evaluate
from ..model.problem import Problem
from ..model.topology import DEFAULT_TOPOLOGIES, Design
from ..tasks.taskset import TaskSet
from .case import Case
from .design import Bounds, SolverInfo, best_feasible, bound_flags, design, design_arguments, optimise_design, spea_starts
from .objectives import OBJECTIVES, Limits


@dataclass(frozen=True)
class TaskShare:
    """One task of the set under the shared design."""

    name: str
    weight: float              # duty fraction (the set's weights sum to 1)
    value: float               # the objective's metric of this task with the shared design
    own_value: float           # ... with this task's own optimal design of the same topology
    metrics: dict = field(repr=False)
    violations: tuple[str, ...] = ()

    @property
    def penalty(self) -> float | None:
        """value / own_value − 1: what sharing the spring costs this task (None if own_value is 0)."""
        return self.value / self.own_value - 1.0 if self.own_value > 0 else None

    def to_dict(self) -> dict:
        return {"name": self.name, "weight": self.weight, "value": self.value, "own_value": self.own_value,
                "penalty": self.penalty, "metrics": self.metrics, "violations": list(self.violations)}


@dataclass(frozen=True)
class TaskSetDesign:
    """The shared design of one topology over a task set."""

    topology: str
    design: Design
    objective: str
    fun: float                        # Σ w_i value_i (exact)
    ratio_to_rigid: float | None      # fun ÷ the rigid actuator's weighted value
    shares: tuple[TaskShare, ...]
    solver: SolverInfo
    on_bound: tuple[str, ...] = ()
    gear_ratio: float | None = None   # the optimal n when it is a design variable

    @property
    def rank_value(self) -> float:
        """What designs are compared by (as TopologyDesign.rank_value): ``fun``, a task set having no
        spring tolerance."""
        return self.fun

    @property
    def violations(self) -> tuple[str, ...]:
        return tuple(f"{s.name}: {v}" for s in self.shares for v in s.violations)

    @property
    def feasible(self) -> bool:
        return not self.violations

    def to_dict(self) -> dict:
        return {"topology": self.topology, "design": self.design.to_dict(), "value": self.fun,
                "ratio_to_rigid": self.ratio_to_rigid, "feasible": self.feasible,
                "violations": list(self.violations), "on_bound": list(self.on_bound),
                **({"gear_ratio": self.gear_ratio} if self.gear_ratio is not None else {}),
                "tasks": [s.to_dict() for s in self.shares], "solver": self.solver.to_dict()}


@dataclass(frozen=True)
class TaskSetStudy:
    """Shared designs per topology for a task set, and each task's own optima."""

    task_set: TaskSet
    problem: Problem
    objective: str
    designs: dict          # topology -> TaskSetDesign
    own: tuple             # per task: optimise.DesignStudy of that task alone
    limits: Limits = Limits()

    def __getitem__(self, topology: str) -> TaskSetDesign:
        """The shared design of ``topology``: ``study["pea"].design.k_p``."""
        return self.designs[topology]

    @property
    def best(self) -> str | None:
        """The feasible topology with the lowest weighted objective (None if none is feasible)."""
        return best_feasible(self.designs)

    def to_dict(self) -> dict:
        return {"task_set": self.task_set.to_dict(), "problem": self.problem.name,
                "model": self.problem.model_dict(), "objective": self.objective, "limits": self.limits.to_dict(),
                "designs": [d.to_dict() for d in self.designs.values()], "best": self.best}


def design_task_set(task_set: TaskSet, *, problem=None, topologies=DEFAULT_TOPOLOGIES, objective: str = "energy_elec",
                    bounds: Bounds | None = None, fixed: dict | None = None,
                    limits: Limits | None = None) -> TaskSetStudy:
    """One optimal spring per topology for the whole ``task_set`` (module doc); arguments as
    optimise.design."""
    if not isinstance(task_set, TaskSet):
        raise SpringOptError(f"design_task_set needs a TaskSet, got {type(task_set).__name__}")
    problem, topologies, bounds, fixed, limits = design_arguments(problem, objective, topologies, bounds, fixed,
                                                                  limits, task_set)
    metric = OBJECTIVES[objective].metric
    own = tuple(design(task, problem=problem, topologies=topologies, objective=objective, bounds=bounds, fixed=fixed,
                       limits=limits) for task in task_set.tasks)
    rigid = sum(w * evaluate(Design("rigid"), t, problem=problem).metrics[metric] for t, w in task_set.members)
    designs = {}
    for topology in sorted(topologies, key=lambda name: name == "spea"):  # SPEA last, as design()
        starts = [study.designs[topology].design.model_variables() for study in own]
        if topology == "spea":  # the shared PEA and SEA combined, as design() starts the SPEA
            starts += spea_starts(designs, bounds) or []
        case = Case(problem, task_set, topology, objective, limits, bounds, fixed)
        opt = optimise_design(case, starts)
        shared = opt.design
        at_ratio = problem if opt.gear_ratio is None else problem.replace(gear_ratio=opt.gear_ratio)
        shares = []
        for (task, weight), name, study in zip(task_set.members, task_set.names, own, strict=True):
            metrics = evaluate(shared, task, problem=at_ratio).metrics
            shares.append(TaskShare(name, weight, metrics[metric], study.designs[topology].fun, metrics,
                                    tuple(limits.violations(metrics))))
        fun = math.fsum(s.weight * s.value for s in shares)
        designs[topology] = TaskSetDesign(
            topology, shared, objective, fun, fun / rigid if rigid else None, tuple(shares), opt.solver,
            bound_flags(case, shared, opt.gear_ratio), opt.gear_ratio)
    return TaskSetStudy(task_set, problem, objective, {t: designs[t] for t in topologies}, own, limits)
