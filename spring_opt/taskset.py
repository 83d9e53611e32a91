"""Task sets: the periodic tasks one actuator serves, each with its duty fraction.

One spring per topology is then chosen for the whole set: it minimises the weighted objective
Σ_i w_i f_i (e.g. the electrical energy per period of each task, weighted by the fraction of the
periods the joint spends in it), with every limit held on every task.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from .errors import SpringOptError
from .trajectory import Trajectory


@dataclass(frozen=True)
class TaskSet:
    """Tasks with weights (duty fractions, normalised to sum 1) and names."""

    tasks: tuple[Trajectory, ...]
    weights: tuple[float, ...]
    names: tuple[str, ...]
    name: str = "task set"

    def __post_init__(self):
        if not self.tasks:
            raise SpringOptError("a task set needs at least one task")
        if not (len(self.tasks) == len(self.weights) == len(self.names)):
            raise SpringOptError("a task set needs one weight and one name per task")
        for task in self.tasks:
            if not isinstance(task, Trajectory):
                raise SpringOptError(f"a task must be a Trajectory, got {type(task).__name__}")
        for name, w in zip(self.names, self.weights):
            if isinstance(w, bool) or not isinstance(w, (int, float)) or not (math.isfinite(w) and w > 0):
                raise SpringOptError(f"task '{name}': the weight must be a positive number, got {w!r}")
        if len(set(self.names)) != len(self.names):
            raise SpringOptError("task names must differ")
        total = sum(self.weights)
        object.__setattr__(self, "weights", tuple(float(w) / total for w in self.weights))

    @property
    def members(self) -> list[tuple[Trajectory, float]]:
        return list(zip(self.tasks, self.weights))

    @property
    def heaviest(self) -> Trajectory:
        """The task with the largest weight (the first of equals)."""
        return self.tasks[max(range(len(self.tasks)), key=lambda i: (self.weights[i], -i))]

    def to_dict(self) -> dict:
        return {"name": self.name, "tasks": [dict(name=n, weight=w, **t.to_dict())
                                             for n, w, t in zip(self.names, self.weights, self.tasks)]}


def members(task) -> list[tuple[Trajectory, float]]:
    """(trajectory, weight) pairs: a TaskSet's, or the one task with weight 1."""
    return task.members if isinstance(task, TaskSet) else [(task, 1.0)]
