"""Periodic joint trajectories of a robot: one fundamental for every joint.

``load_joint_trajectory`` reads a CSV ``time_s,<joint>_deg,...`` (one or more whole periods; every
joint fitted by the single joint's Fourier fit, tasks/trajectory_fit.py, at one common fundamental)
or a TOML file of Fourier coefficients per joint::

    name = "..."
    freq_rad_s = 6.0            # or period_s
    [joint.hip]
    mean_deg = 5.0
    cos_deg = [...]
    sin_deg = [...]

The common fundamental of data: the period the fit detects on the joint with the largest range (or
``period_s``); every joint is then fitted at it with the largest number of harmonics any joint needs
on its own, so one model (one K) serves all joints. Degrees in files, radians inside.
"""

from __future__ import annotations

import csv
import math
import tomllib
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from ..errors import SpringOptError, check_table
from ..model.problem import shipped_file
from ..model.trajectory import Trajectory
from ..tasks.trajectory_fit import data_rows, fit_trajectory

#: Built-in joint tasks by name: their files in problems/robots/.
BUILTIN_TASKS = {"leg_walk": "leg_walk.csv", "arm3_task": "arm3_task.toml"}
_TOML_KEYS = ("name", "description", "freq_rad_s", "period_s", "joint")
_JOINT_KEYS = ("mean_deg", "cos_deg", "sin_deg")


@dataclass(frozen=True)
class JointTask:
    """Per joint a periodic Trajectory, all with the fundamental ``freq_rad_s`` and ``harmonics``.

    ``residual_rad``: per joint the RMS residual of the fit [rad] (0 for coefficients);
    ``residual_peak_rad`` its peak. ``form``: "data" or "coefficients"."""

    trajectories: dict
    freq_rad_s: float
    harmonics: int
    residual_rad: dict
    residual_peak_rad: dict = field(default_factory=dict)
    source: str = ""
    form: str = "coefficients"
    period_detected: bool = False

    @property
    def joints(self) -> tuple[str, ...]:
        return tuple(self.trajectories)

    @property
    def trajectory(self) -> dict:
        """The trajectories per joint (the issue's name for them)."""
        return self.trajectories

    @property
    def period_s(self) -> float:
        return 2 * math.pi / self.freq_rad_s

    def parameters(self, joints: tuple[str, ...] | None = None) -> np.ndarray:
        """The robot model's trajectory input: each joint's Trajectory.parameters(), stacked in
        ``joints`` order (default the task's own)."""
        joints = self.joints if joints is None else joints
        return np.concatenate([self.trajectories[j].parameters() for j in joints])

    def for_robot(self, robot) -> JointTask:
        """The task checked against a robot: a trajectory for each of its joints and none other."""
        missing = [j for j in robot.joints if j not in self.trajectories]
        if missing:
            raise SpringOptError(f"{self.source or 'task'}: no trajectory for joint '{missing[0]}' of "
                                 f"{robot.name} (joints: {', '.join(robot.joints)})")
        extra = [j for j in self.trajectories if j not in robot.joints]
        if extra:
            raise SpringOptError(f"{self.source or 'task'}: joint '{extra[0]}' is not a joint of {robot.name} "
                                 f"(joints: {', '.join(robot.joints)})")
        return self

    def to_dict(self) -> dict:
        """JSON form, degrees at the edge."""
        return {"source": self.source, "form": self.form, "freq_rad_s": self.freq_rad_s,
                "period_s": self.period_s, "harmonics": self.harmonics, "period_detected": self.period_detected,
                "joints": {j: {"trajectory": t.to_dict(), "residual_rms_deg": math.degrees(self.residual_rad[j]),
                               "residual_peak_deg": math.degrees(self.residual_peak_rad.get(j, 0.0))}
                           for j, t in self.trajectories.items()}}


def _joint_columns(header: list[str], source: str) -> list[str]:
    if not header or header[0] != "time_s":
        raise SpringOptError(f"{source}: line 1: the first column must be 'time_s' (header 'time_s,<joint>_deg,...', "
                             f"got '{','.join(header)}')")
    joints = []
    for column in header[1:]:
        if not column.endswith("_deg") or len(column) <= 4:
            raise SpringOptError(f"{source}: line 1: column '{column}' is not '<joint>_deg'")
        joints.append(column[:-4])
    if not joints:
        raise SpringOptError(f"{source}: line 1: no joint columns (header 'time_s,<joint>_deg,...')")
    if len(set(joints)) != len(joints):
        raise SpringOptError(f"{source}: line 1: a joint column appears twice")
    return joints


def _parse_csv(text: str, source: str):
    lines = text.splitlines()
    while lines and not lines[-1].strip():
        lines.pop()
    if not lines:
        raise SpringOptError(f"{source}: empty file, expected the header line 'time_s,<joint>_deg,...'")
    header = [cell.strip() for cell in next(csv.reader([lines[0]]))]
    joints = _joint_columns(header, source)
    data, numbers = data_rows(lines, header, source)
    if not numbers:
        raise SpringOptError(f"{source}: no data below the header")
    return joints, data[:, 0], np.radians(data[:, 1:]), numbers


def fit_joint_trajectories(time_s, angles_rad: dict, period_s: float | None = None, harmonics: int | None = None,
                           *, source: str = "data", rows=None) -> JointTask:
    """Fit every joint's samples at one common fundamental (module docstring); ``angles_rad``:
    {joint: samples [rad]} at the times ``time_s`` [s]."""
    joints = list(angles_rad)
    ranges = {j: float(np.ptp(np.asarray(angles_rad[j], float))) for j in joints}
    lead = max(joints, key=lambda j: ranges[j])

    def fit(joint, period, k):
        try:
            return fit_trajectory(time_s, angles_rad[joint], period, k, source=source, rows=rows)
        except SpringOptError as exc:
            text = str(exc).removeprefix(f"{source}: ")
            raise SpringOptError(f"{source}: joint '{joint}': {text}") from None

    first = fit(lead, period_s, harmonics)
    period = first.period_s
    moving = [j for j in joints if ranges[j] > 1e-9 * max(1.0, max(ranges.values()))]
    own = {j: (first if j == lead else fit(j, period, harmonics)) for j in moving}
    k = max(f.harmonics for f in own.values())
    fits = {j: (f if f.harmonics == k else fit(j, period, k)) for j, f in own.items()}
    trajectories, residual, peak = {}, {}, {}
    for joint in joints:
        if joint in fits:
            t = fits[joint].trajectory
            trajectories[joint] = Trajectory(first.trajectory.freq_rad_s, t.mean_rad, t.cos_rad, t.sin_rad)
            residual[joint], peak[joint] = fits[joint].residual_rms_rad, fits[joint].residual_peak_rad
        else:                                                  # a joint that stands still
            mean = float(np.mean(angles_rad[joint]))
            trajectories[joint] = Trajectory(first.trajectory.freq_rad_s, mean, (0.0,) * k, (0.0,) * k)
            residual[joint] = peak[joint] = float(np.max(np.abs(np.asarray(angles_rad[joint]) - mean)))
    return JointTask(trajectories, first.trajectory.freq_rad_s, k, residual, peak, source, "data",
                     first.period_detected)


def _toml_task(data: dict, source: str) -> JointTask:
    for key in data:
        if key not in _TOML_KEYS:
            raise SpringOptError(f"{source}: unknown key '{key}' (a joint task file has {', '.join(_TOML_KEYS)})")
    timing = [k for k in ("freq_rad_s", "period_s") if k in data]
    if len(timing) != 1:
        raise SpringOptError(f"{source}: needs one of freq_rad_s or period_s" + (", not both" if timing else ""))
    value = data[timing[0]]
    if isinstance(value, bool) or not isinstance(value, int | float) or not math.isfinite(value) or value <= 0:
        raise SpringOptError(f"{source}: {timing[0]} must be a positive number, got {value!r}")
    freq = float(value) if timing[0] == "freq_rad_s" else 2 * math.pi / float(value)
    tables = data.get("joint")
    if not isinstance(tables, dict) or not tables:
        raise SpringOptError(f"{source}: no [joint.<name>] tables of Fourier coefficients")
    coefficients = {}
    for joint, table in tables.items():
        where = f"{source}: joint '{joint}'"
        check_table(table, where, f"joint.{joint}", _JOINT_KEYS, required=_JOINT_KEYS)
        mean = table["mean_deg"]
        if isinstance(mean, bool) or not isinstance(mean, int | float) or not math.isfinite(mean):
            raise SpringOptError(f"{where}: mean_deg must be a finite number, got {mean!r}")
        lists = []
        for key in ("cos_deg", "sin_deg"):
            values = table[key]
            if (not isinstance(values, list) or not values
                    or any(isinstance(v, bool) or not isinstance(v, int | float) or not math.isfinite(v) for v in values)):
                raise SpringOptError(f"{where}: {key} must be a non-empty list of finite numbers")
            lists.append([math.radians(v) for v in values])
        if len(lists[0]) != len(lists[1]):
            raise SpringOptError(f"{where}: cos_deg has {len(lists[0])} values but sin_deg {len(lists[1])}")
        coefficients[joint] = (math.radians(mean), *lists)
    k = max(len(c[1]) for c in coefficients.values())
    trajectories = {j: Trajectory(freq, mean, tuple(cos + [0.0] * (k - len(cos))), tuple(sin + [0.0] * (k - len(sin))))
                    for j, (mean, cos, sin) in coefficients.items()}
    zeros = dict.fromkeys(trajectories, 0.0)
    return JointTask(trajectories, freq, k, zeros, dict(zeros), source, "coefficients")


def from_trajectories(trajectories: dict, source: str = "trajectories") -> JointTask:
    """A JointTask of given Trajectory values per joint: one fundamental (the same ω to 1e-12), padded
    to one number of harmonics."""
    if not trajectories:
        raise SpringOptError(f"{source}: no joint trajectories")
    for joint, t in trajectories.items():
        if not isinstance(t, Trajectory):
            raise SpringOptError(f"{source}: joint '{joint}' must have a Trajectory, got {t!r}")
    freq = next(iter(trajectories.values())).freq_rad_s
    for joint, t in trajectories.items():
        if abs(t.freq_rad_s - freq) > 1e-12 * freq:
            raise SpringOptError(f"{source}: joint '{joint}' has the fundamental {t.freq_rad_s:g} rad/s, another "
                                 f"joint {freq:g} rad/s: a robot's joints share one period")
    k = max(t.harmonics for t in trajectories.values())
    padded = {j: Trajectory(freq, t.mean_rad, t.cos_rad + (0.0,) * (k - t.harmonics), t.sin_rad + (0.0,) * (k - t.harmonics))
              for j, t in trajectories.items()}
    zeros = dict.fromkeys(padded, 0.0)
    return JointTask(padded, freq, k, zeros, dict(zeros), source, "coefficients")


def load_joint_trajectory(csv_or_toml, *, robot=None, period_s: float | None = None,
                          harmonics: int | None = None) -> JointTask:
    """A JointTask from a CSV of samples, a TOML of coefficients, or a built-in task by name
    (BUILTIN_TASKS); with ``robot``, checked to have exactly its joints. ``period_s`` [s] and
    ``harmonics`` apply to data (as in tasks.trajectory_fit.fit_trajectory). Also taken as they are: a
    JointTask, a {joint: Trajectory} table, and for a one-joint ``robot`` a single Trajectory."""
    if isinstance(csv_or_toml, Trajectory):
        if robot is None or len(robot.joints) != 1:
            raise SpringOptError("a single Trajectory is the task of a one-joint robot; give {joint: Trajectory} "
                                 "for more joints")
        csv_or_toml = {robot.joints[0]: csv_or_toml}
    if isinstance(csv_or_toml, dict):
        task = from_trajectories(csv_or_toml)
    elif isinstance(csv_or_toml, JointTask):
        task = csv_or_toml
    else:
        path = Path(csv_or_toml)
        if path.suffix == "" and not path.exists():
            if str(path) not in BUILTIN_TASKS:
                raise SpringOptError(f"no trajectory file or built-in joint task named '{path}' "
                                     f"(built-in: {', '.join(BUILTIN_TASKS)})")
            file = BUILTIN_TASKS[str(path)]
            resource, source, suffix = shipped_file(f"robots/{file}"), f"robots/{file}", Path(file).suffix
        else:
            resource, source, suffix = path, str(path), path.suffix
        if suffix not in (".csv", ".toml"):
            raise SpringOptError(f"{source}: unknown trajectory file type '{suffix}' (expected .csv or .toml)")
        try:
            text = resource.read_text(encoding="utf-8-sig")
        except FileNotFoundError:
            raise SpringOptError(f"{source}: no such trajectory file") from None
        except OSError as exc:
            raise SpringOptError(f"{source}: cannot read trajectory file ({exc.strerror or exc})") from None
        except UnicodeDecodeError:
            raise SpringOptError(f"{source}: not a text file (UTF-8)") from None
        if suffix == ".csv":
            joints, time_s, angles, numbers = _parse_csv(text, source)
            task = fit_joint_trajectories(time_s, {j: angles[:, i] for i, j in enumerate(joints)}, period_s,
                                          harmonics, source=source, rows=numbers)
        else:
            if period_s is not None or harmonics is not None:
                raise SpringOptError(f"{source}: period_s and harmonics apply to data files, not to coefficients")
            try:
                data = tomllib.loads(text)
            except tomllib.TOMLDecodeError as exc:
                raise SpringOptError(f"{source}: not valid TOML ({exc})") from None
            task = _toml_task(data, source)
    return task.for_robot(robot) if robot is not None else task
