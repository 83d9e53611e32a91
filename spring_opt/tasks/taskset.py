"""Task sets: the periodic tasks one actuator serves, each with its duty fraction.

One spring per topology is then chosen for the whole set: it minimises the weighted objective
Σ_i w_i f_i (e.g. the electrical energy per period of each task, weighted by the fraction of the
periods the joint spends in it), with every limit held on every task.
"""

from __future__ import annotations

import math
import tomllib
from dataclasses import dataclass
from pathlib import Path

from ..errors import MAX_INPUT_BYTES, SpringOptError, read_input_text
from ..model.problem import shipped_file
from ..model.trajectory import Trajectory

#: Most tasks in a set: each task is one more full model in every solve of the shared design, about
#: 3 s per task for the three default topologies (10 tasks 26 s, 50 tasks 149 s on a shared two-core
#: machine; 1000 took over 400 s and 6.5 GB before failing), while a joint's duty cycle is a handful of
#: motions (walking, stairs, standing); docs/inputs.md.
MAX_TASKS = 50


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
        for name, w in zip(self.names, self.weights, strict=True):
            if isinstance(w, bool) or not isinstance(w, (int, float)) or not (math.isfinite(w) and w > 0):
                raise SpringOptError(f"task '{name}': the weight must be a positive number, got {w!r}")
        if len(set(self.names)) != len(self.names):
            raise SpringOptError("task names must differ")
        if len(self.tasks) > MAX_TASKS:
            raise SpringOptError(f"a task set has at most {MAX_TASKS} tasks, got {len(self.tasks)} (docs/inputs.md)")
        largest = max(self.weights)  # scaled first: two weights of 1e308 would overflow the sum
        total = math.fsum(float(w) / largest for w in self.weights)
        if abs(total * largest - 1.0) > 1e-12:  # fractions that already sum to 1 are kept as typed
            object.__setattr__(self, "weights", tuple(float(w) / largest / total for w in self.weights))

    @property
    def members(self) -> list[tuple[Trajectory, float]]:
        return list(zip(self.tasks, self.weights, strict=True))

    @property
    def heaviest(self) -> Trajectory:
        """The task with the largest weight (the first of equals)."""
        return self.tasks[max(range(len(self.tasks)), key=lambda i: (self.weights[i], -i))]

    def to_dict(self) -> dict:
        return {"name": self.name, "tasks": [dict(name=n, weight=w, **t.to_dict())
                                             for n, w, t in zip(self.names, self.weights, self.tasks, strict=True)]}


#: Task-set files shipped in problems/ (``load_task_set("knee_tasks")``).
BUILTIN_TASK_SETS = ("knee_tasks",)
_SET_KEYS = ("name", "description", "task")
_TASK_KEYS = ("name", "weight", "description", "trajectory")


def load_task_set(path) -> TaskSet:
    """A task set from a TOML file (or the name of a shipped one, BUILTIN_TASK_SETS)::

        name = "knee"
        [[task]]
        name = "walk"
        weight = 0.7                  # duty fraction (normalised over the set)
        [task.trajectory]             # any form of a task file's [trajectory] (docs/trajectories.md)
        file = "gait_knee.csv"

    Errors are one line naming the file and the task.
    """
    path = Path(path)
    if path.suffix == "" and not path.exists():
        if str(path) not in BUILTIN_TASK_SETS:
            raise SpringOptError(f"no task-set file or built-in task set named '{path}' "
                                 f"(built-in: {', '.join(BUILTIN_TASK_SETS)})")
        resource, source, base = shipped_file(f"{path}.toml"), f"{path}.toml", None
    else:
        resource, source, base = path, str(path), path
    try:
        data = tomllib.loads(read_input_text(resource, "task set", MAX_INPUT_BYTES))
    except tomllib.TOMLDecodeError as exc:
        raise SpringOptError(f"{source}: not valid TOML ({exc})") from None
    return task_set_from_dict(data, source, base)


def task_set_from_dict(data: dict, source: str, path: Path | None = None) -> TaskSet:
    """The TaskSet of a parsed task-set file (``load_task_set``); data files resolve against ``path``."""
    from .trajectory_fit import trajectory_from_table  # the fitting code loads only for task files

    for key in data:
        if key not in _SET_KEYS:
            raise SpringOptError(f"{source}: unknown key '{key}' (a task set has {', '.join(_SET_KEYS)})")
    entries = data.get("task")
    if not isinstance(entries, list) or not entries or not all(isinstance(e, dict) for e in entries):
        raise SpringOptError(f"{source}: no tasks: give one [[task]] table per task")
    if len(entries) > MAX_TASKS:
        raise SpringOptError(f"{source}: {len(entries)} tasks, more than a set may have ({MAX_TASKS}; docs/inputs.md)")
    tasks, weights, names = [], [], []
    for i, entry in enumerate(entries, 1):
        name = entry.get("name", f"task {i}")
        if not isinstance(name, str) or not name.strip():
            raise SpringOptError(f"{source}: task {i}: name must be a non-empty text")
        where = f"{source}: task '{name}'"
        for key in entry:
            if key not in _TASK_KEYS:
                raise SpringOptError(f"{where}: unknown key '{key}' (a task has {', '.join(_TASK_KEYS)})")
        for key in ("weight", "trajectory"):
            if key not in entry:
                raise SpringOptError(f"{where}: missing key '{key}'")
        weight = entry["weight"]
        if isinstance(weight, bool) or not isinstance(weight, (int, float)) or not (math.isfinite(weight)
                                                                                  and weight > 0):
            raise SpringOptError(f"{where}: weight must be a positive number, got {weight!r}")
        if not isinstance(entry["trajectory"], dict):
            raise SpringOptError(f"{where}: 'trajectory' must be a table [task.trajectory]")
        tasks.append(trajectory_from_table(entry["trajectory"], where, path).trajectory)
        weights.append(float(weight))
        names.append(name)
    if len(set(names)) != len(names):
        raise SpringOptError(f"{source}: task names must differ")
    set_name = data.get("name", Path(source).stem)
    return TaskSet(tuple(tasks), tuple(weights), tuple(names), str(set_name))


def members(task) -> list[tuple[Trajectory, float]]:
    """(trajectory, weight) pairs: a TaskSet's, or the one task with weight 1."""
    return task.members if isinstance(task, TaskSet) else [(task, 1.0)]
