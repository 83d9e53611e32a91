"""Periodic trajectories from data: a truncated Fourier least-squares fit, and the task files.

``fit_trajectory`` fits θ(t) = c_0 + Σ_h [a_h cos(hωt) + b_h sin(hωt)], h = 1..K, to samples
(time [s], angle [rad]); it detects the period and chooses K when they are not given (the numerics are
in fourier_fit.py), and refuses, in one line, data it cannot turn into a periodic trajectory. ``load_trajectory_csv`` reads
``time_s,angle_deg`` files, ``load_trajectory_file`` those and TOML task files (a sinusoid, Fourier
coefficients, or a CSV file), or a built-in task by name (``"gait_knee"``). SI inside, degrees only in
files and in ``FittedTrajectory.to_dict``. docs/trajectories.md gives the rules and their reasons.

Time origin: the fitted trajectory's t = 0 is the first sample, so its phase is that of the data.
"""

from __future__ import annotations

import csv
import math
import tomllib
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from ..errors import MAX_INPUT_BYTES, SpringOptError, read_input_text
from ..model.problem import shipped_file
from ..model.trajectory import Trajectory
from .fourier_fit import (
    MAX_HARMONICS,
    MIN_SAMPLES,
    choose_harmonics,
    coverage_harmonics,
    detect_period,
    least_squares,
    nyquist_harmonics,
    peak_speed,
    phase_gap,
    wrap_jump,
)

#: Data are refused as not periodic when the RMS residual, or the spread of the residual's mean between
#: whole periods, exceeds this fraction of the peak-to-peak range, or the peak residual PEAK_LIMIT.
PERIODIC_LIMIT = 0.05
PEAK_LIMIT = 0.25
#: Records of fewer than two periods must continue from the end of the first period into their start:
#: angle within PERIODIC_LIMIT of the range and speed within WRAP_SLOPE_LIMIT of the peak speed
#: (fourier_fit.wrap_jump); checked from WRAP_MIN_SAMPLES per period.
WRAP_SLOPE_LIMIT = 0.5
WRAP_MIN_SAMPLES = 32
#: A step between samples longer than this many median steps is a gap that is refused.
MAX_GAP_STEPS = 10.0
#: Steps that differ from the median step by more than this fraction mark the sampling as uneven.
UNEVEN_TOL = 0.01
#: Task files shipped with the package (problems/NAME.toml).
BUILTIN_TRAJECTORIES = ("gait_knee", "two_harmonics")
#: Top-level keys a task file may have.
TASK_KEYS = ("name", "description", "trajectory")
CSV_COLUMNS = ("time_s", "angle_deg")
#: Most samples a fit takes: detecting the period costs about 0.7 ms per sample (173 least-squares
#: sums of 41 harmonic terms for data of one period; 13 s for 20 000 samples on a shared machine), so
#: 50 000 take about half a minute; 10⁶ took 200 s and 1.5 GB. 2000 samples per period determine
#: all MAX_HARMONICS harmonics many times over (docs/inputs.md).
MAX_SAMPLES = 50_000
#: Bytes of a trajectory CSV: far above MAX_SAMPLES rows (about 1 MB), so that a long record is told
#: its rows; only a file that could not be a trajectory is refused by its size.
MAX_CSV_BYTES = 50_000_000


@dataclass(frozen=True)
class FittedTrajectory:
    """A trajectory and how it was obtained.

    ``form`` is "data" (fitted to samples), "sinusoid" or "coefficients" (given in a task file; then
    the residuals are 0, ``samples`` 0 and ``periods_covered`` None). ``periods_covered`` is
    (span + one median step) / period: N uniform samples of one period without its end point cover 1.
    Angles in rad, times in s.
    """

    trajectory: Trajectory
    period_s: float
    harmonics: int
    residual_rms_rad: float
    residual_peak_rad: float
    periods_covered: float | None
    samples: int
    period_detected: bool
    uneven: bool
    source: str
    form: str = "data"

    def to_dict(self) -> dict:
        """JSON form, degrees at the edge."""
        return {"source": self.source, "form": self.form, "period_s": self.period_s,
                "freq_rad_s": self.trajectory.freq_rad_s, "harmonics": self.harmonics,
                "residual_rms_deg": math.degrees(self.residual_rms_rad),
                "residual_peak_deg": math.degrees(self.residual_peak_rad),
                "periods_covered": self.periods_covered, "samples": self.samples,
                "period_detected": self.period_detected, "uneven": self.uneven,
                "trajectory": self.trajectory.to_dict()}


# --- the fit ----------------------------------------------------------------------------------------

def _number(value, name: str) -> float | None:
    if value is None:
        return None
    if isinstance(value, bool) or not isinstance(value, (int, float, np.integer, np.floating)):
        raise SpringOptError(f"{name} must be a number, got {value!r}")
    return float(value)


@dataclass(frozen=True)
class _Refusal:
    """How fit_trajectory refuses data in one line: prefixed with their source (a file name), samples
    named by their CSV line (``rows``) or else by their array index."""

    source: str | None
    rows: object = None

    def fail(self, message: str):
        raise SpringOptError((f"{self.source}: " if self.source else "") + message)

    def row(self, i: int, column: str = "time_s") -> str:
        return f"line {self.rows[i]}" if self.rows is not None else f"{column}[{i}]"


def fit_trajectory(time_s, angle_rad, period_s: float | None = None, harmonics: int | None = None, *,
                   source: str | None = None, rows=None) -> FittedTrajectory:
    """Fit a truncated Fourier series to samples of a periodic motion.

    ``time_s`` [s] strictly increasing, ``angle_rad`` [rad], same length, at least MIN_SAMPLES.
    ``period_s`` [s]: given (positive, at most the span plus one median step) or detected.
    ``harmonics``: given (1..MAX_HARMONICS, and at most what the sampling determines) or chosen by the
    residual rule (docs/trajectories.md). ``source`` prefixes error messages (a file name); ``rows``
    names the samples in messages (CSV line numbers) instead of array indices.
    Raises SpringOptError (one line) for data that are not a periodic motion.
    """
    refuse = _Refusal(source, rows)
    t, y, t0, step, ptp, uneven = _checked_samples(time_s, angle_rad, refuse)
    span = float(t[-1])
    period = _checked_period(period_s, span, step, refuse)
    harmonics = _checked_harmonics(harmonics, refuse)

    detected = period is None
    omega = detect_period(t, y, step, harmonics, ptp) if detected else 2 * math.pi / period
    if omega is None:
        refuse.fail(f"cannot detect a period in {t.size} samples (at least {MIN_SAMPLES} per period); give period_s")
    period = 2 * math.pi / omega
    limit = min(nyquist_harmonics(period / step), coverage_harmonics(t, period))
    if harmonics is not None and harmonics > limit:
        refuse.fail(f"harmonics={harmonics} is more than the sampling determines at a period of {period:g} s "
                    f"(at most {limit}: 4K + 2 samples per period and no phase gap beyond T/(2K))")
    if limit < 1 and detected:  # what repeats best is shorter than a period can be: a drift, a ramp, steps
        refuse.fail(f"not periodic: no period of at least {MIN_SAMPLES} samples fits the data (what repeats best "
                    f"is {period:g} s, {period / step:.1f} samples: a ramp or steps?); give period_s if it is known")
    if limit < 1:
        refuse.fail(f"the samples do not determine even one harmonic at a period of {period:g} s "
                    f"({period / step:.1f} samples per period, largest phase gap {phase_gap(t, period):g} s)")
    # The period stays the one found with all the harmonics the sampling allows: with fewer, content
    # left out could pull it (data of one period determine it only through the wrap).
    k = harmonics or choose_harmonics(t, y, omega, limit, ptp)
    coef, resid = least_squares(t, y, omega, k, exact=True)
    rms, peak = float(np.sqrt(np.mean(resid**2))), float(np.max(np.abs(resid)))
    covered = (span + step) / period

    hint = f" (detected period {period:g} s; give period_s if it is known)" if detected else ""
    _check_residual(t, t0, resid, rms, peak, ptp, period, covered, hint, refuse)
    trajectory = Trajectory(float(omega), float(coef[0]), tuple(float(c) for c in coef[1:1 + k]),
                            tuple(float(c) for c in coef[1 + k:]))
    if covered < 2 and period / step >= WRAP_MIN_SAMPLES:
        _check_record_closes(t, y, t0, coef, omega, k, period, step, ptp, hint, refuse)
    return FittedTrajectory(trajectory, float(period), k, rms, peak, float(covered), int(t.size), detected,
                            uneven, source or "data")


def _checked_samples(time_s, angle_rad, refuse: _Refusal):
    """(t from the first sample [s], angle y [rad], first time t_0 [s], median step [s], peak-to-peak
    range [rad], whether the sampling is uneven) of samples a periodic fit can use: equally many finite
    times and angles, at least MIN_SAMPLES, time strictly increasing with no gap of more than
    MAX_GAP_STEPS median steps, and the angle not constant."""
    try:
        t = np.asarray(time_s, dtype=float).ravel()
        y = np.asarray(angle_rad, dtype=float).ravel()
    except (TypeError, ValueError):
        refuse.fail("time and angle must be arrays of numbers")
    if t.size != y.size:
        refuse.fail(f"{t.size} times but {y.size} angles")
    for values, column in ((t, "time_s"), (y, "angle_rad")):
        bad = np.flatnonzero(~np.isfinite(values))
        if bad.size:
            refuse.fail(f"{refuse.row(int(bad[0]), column)}: {column.split('_')[0]} is not finite ({values[bad[0]]})")
    if t.size < MIN_SAMPLES:
        refuse.fail(f"too short: {t.size} samples, at least {MIN_SAMPLES} needed")
    if t.size > MAX_SAMPLES:
        refuse.fail(f"{t.size} samples, more than {MAX_SAMPLES}: resample the data to fewer, e.g. 200 to 2000 "
                    "per period (docs/inputs.md)")
    steps = np.diff(t)
    bad = np.flatnonzero(steps <= 0)
    if bad.size:
        i = int(bad[0]) + 1
        refuse.fail(f"{refuse.row(i)}: time {t[i]:g} s is not after {t[i - 1]:g} s ({refuse.row(i - 1)}): "
                    "time must increase strictly")
    ptp = float(np.ptp(y))
    if ptp <= 1e-9 * max(1.0, float(np.max(np.abs(y)))):
        refuse.fail("no motion: the angle is constant, nothing periodic to fit")
    step = float(np.median(steps))
    i = int(np.argmax(steps))
    if steps[i] > MAX_GAP_STEPS * step:
        refuse.fail(f"gap of {steps[i]:g} s ({steps[i] / step:.0f} median steps of {step:g} s) between "
                    f"{refuse.row(i)} and {refuse.row(i + 1)}: more than {MAX_GAP_STEPS:g} steps missing; "
                    "fill or resample it")
    uneven = bool(np.max(np.abs(steps - step)) > UNEVEN_TOL * step)
    return t - t[0], y, t[0], step, ptp, uneven


def _checked_period(period_s, span: float, step: float, refuse: _Refusal) -> float | None:
    """A given period [s] as a float, refused unless the record covers it with at least MIN_SAMPLES
    samples; None (to be detected) if not given."""
    period = _number(period_s, "period_s")
    if period is not None:
        if not math.isfinite(period) or period <= 0:
            refuse.fail(f"period_s must be positive and finite, got {period}")
        if period > (span + step) * (1 + 1e-9):
            refuse.fail(f"too short: the data cover {span + step:g} s (span plus one step), less than one "
                        f"period of {period:g} s")
        if period < MIN_SAMPLES * step * (1 - 1e-3):  # 8 samples whose times are rounded are 8 samples
            refuse.fail(f"period {period:g} s has only {period / step:.4g} samples, at least {MIN_SAMPLES} needed")
    return period


def _checked_harmonics(harmonics, refuse: _Refusal) -> int | None:
    """A given number of harmonics as an int in 1..MAX_HARMONICS; None (to be chosen) if not given."""
    if harmonics is not None:
        if isinstance(harmonics, bool) or not isinstance(harmonics, (int, np.integer)):
            refuse.fail(f"harmonics must be a whole number, got {harmonics!r}")
        if not 1 <= harmonics <= MAX_HARMONICS:
            refuse.fail(f"harmonics must lie in 1..{MAX_HARMONICS}, got {harmonics}")
        harmonics = int(harmonics)
    return harmonics


def _check_residual(t, t0, resid, rms, peak, ptp, period, covered, hint, refuse: _Refusal) -> None:
    """Refuse a fit whose residual is more than noise, against the range ``ptp``: RMS above
    PERIODIC_LIMIT, whole periods whose mean residuals differ by more than PERIODIC_LIMIT (a drift or a
    step), a peak above PEAK_LIMIT (a jump)."""
    if rms > PERIODIC_LIMIT * ptp:
        refuse.fail(f"not periodic: the RMS residual of the periodic fit is {math.degrees(rms):.3g} deg, "
                    f"{100 * rms / ptp:.1f} % of the range (limit {100 * PERIODIC_LIMIT:g} %){hint}")
    whole = math.floor(covered + 0.05)         # periods in the record, the last one 95 % complete
    if whole >= 2:
        index = np.minimum((t / period).astype(int), whole)
        means = np.array([resid[index == j].mean() for j in range(whole)])
        j_hi, j_lo = int(np.argmax(means)), int(np.argmin(means))
        if means[j_hi] - means[j_lo] > PERIODIC_LIMIT * ptp:
            refuse.fail(f"not periodic: period {j_hi + 1} lies {math.degrees(means[j_hi] - means[j_lo]):.3g} deg "
                        f"above period {j_lo + 1} on average, {100 * (means[j_hi] - means[j_lo]) / ptp:.1f} % "
                        f"of the range (limit {100 * PERIODIC_LIMIT:g} %): a drift or a step{hint}")
    if peak > PEAK_LIMIT * ptp:
        i = int(np.argmax(np.abs(resid)))
        refuse.fail(f"not periodic: at t = {t[i] + t0:g} s ({refuse.row(i)}) the data depart "
                    f"{math.degrees(peak):.3g} deg from the periodic fit, {100 * peak / ptp:.0f} % of the range "
                    f"(limit {100 * PEAK_LIMIT:g} %): a jump or a step{hint}")


def _check_record_closes(t, y, t0, coef, omega, harmonics, period, step, ptp, hint, refuse: _Refusal) -> None:
    """Refuse a record shorter than two periods that does not continue from the end of its first period
    into its start: angle within PERIODIC_LIMIT of the range, speed within WRAP_SLOPE_LIMIT of the fit's
    peak speed."""
    jump = wrap_jump(t, y, period, step)
    speed = peak_speed(coef, omega, harmonics)
    if abs(jump[0]) > PERIODIC_LIMIT * ptp or abs(jump[1]) > WRAP_SLOPE_LIMIT * speed:
        refuse.fail(f"shorter than one period? the record does not close: at its start the angle differs by "
                    f"{math.degrees(jump[0]):+.3g} deg and the speed by {math.degrees(jump[1]):+.3g} deg/s from "
                    f"a period later, t = {t0 + period:g} s (limits {100 * PERIODIC_LIMIT:g} % of the range, "
                    f"{100 * WRAP_SLOPE_LIMIT:g} % of the peak speed {math.degrees(speed):.3g} deg/s){hint}")


# --- files --------------------------------------------------------------------------------------------

def _read_text(resource, source: str, what: str, max_bytes: int = MAX_INPUT_BYTES) -> str:
    return read_input_text(resource, what, max_bytes)


def _parse_csv(text: str, source: str):
    """(time [s], angle [rad], line numbers) of a ``time_s,angle_deg`` CSV text."""
    lines = text.splitlines()
    while lines and not lines[-1].strip():
        lines.pop()
    check_row_count(lines, source)
    if not lines:
        raise SpringOptError(f"{source}: empty file, expected the header line 'time_s,angle_deg'")
    header = [cell.strip() for cell in next(csv.reader([lines[0]]))]
    for column in CSV_COLUMNS:
        if column not in header:
            raise SpringOptError(f"{source}: line 1: missing column '{column}' (the header must be "
                                 f"'time_s,angle_deg', got '{lines[0].strip()}')")
    if tuple(header) != CSV_COLUMNS:
        extra = [c for c in header if c not in CSV_COLUMNS]
        what = f"unexpected column '{extra[0]}'" if extra else "columns out of order"
        raise SpringOptError(f"{source}: line 1: {what} (the header must be exactly 'time_s,angle_deg', "
                             f"got '{lines[0].strip()}')")
    data, numbers = data_rows(lines, header, source)
    return data[:, 0], np.radians(data[:, 1]), numbers


def check_row_count(lines: list[str], source: str) -> None:
    """At most MAX_SAMPLES data lines below the header: counted before the parse, which costs seconds
    per 10⁶ lines (docs/inputs.md)."""
    if len(lines) > MAX_SAMPLES + 1:
        raise SpringOptError(f"{source}: {len(lines) - 1} rows, more than {MAX_SAMPLES} samples: resample the "
                             f"data to fewer rows, e.g. 200 to 2000 per period (docs/inputs.md)")


def data_rows(lines: list[str], header: list[str], source: str) -> tuple[np.ndarray, list[int]]:
    """The lines below the header of a CSV (``header``: its column names) as a rows × columns array of
    numbers, and each row's line number; one line naming the file, the line and the column where a
    row is blank, short, long or not a number."""
    check_row_count(lines, source)
    rows, numbers = [], []
    for number, line in enumerate(lines[1:], start=2):
        if not line.strip():
            raise SpringOptError(f"{source}: line {number}: blank line inside the data")
        cells = [cell.strip() for cell in next(csv.reader([line]))]
        if len(cells) != len(header):
            raise SpringOptError(f"{source}: line {number}: expected {len(header)} values ({', '.join(header)}), "
                                 f"got {len(cells)}")
        values = []
        for column, cell in zip(header, cells, strict=True):
            try:
                values.append(float(cell))
            except ValueError:
                raise SpringOptError(f"{source}: line {number}: {column} '{cell}' is not a number") from None
        rows.append(values)
        numbers.append(number)
    return np.array(rows, float).reshape(len(rows), len(header)), numbers


def load_trajectory_csv(path, period_s: float | None = None,
                        harmonics: int | None = None) -> FittedTrajectory:
    """Fit a trajectory to a CSV file with the header ``time_s,angle_deg`` (exactly these two columns,
    in this order; other columns are an error) and one sample per line: time [s], link angle [deg].
    Whitespace around values and blank lines at the end are accepted. ``period_s``, ``harmonics``: as
    in ``fit_trajectory``. Errors name the file and the line."""
    return _load_csv(Path(path), str(path), period_s, harmonics)


def _load_csv(resource, source, period_s, harmonics) -> FittedTrajectory:
    times, angles, numbers = _parse_csv(_read_text(resource, source, "trajectory file", MAX_CSV_BYTES), source)
    if times.size == 0:
        raise SpringOptError(f"{source}: no data below the header")
    return fit_trajectory(times, angles, period_s, harmonics, source=source, rows=numbers)


def _builtin(name: str):
    shipped = shipped_file(f"{name}.toml")
    if name not in BUILTIN_TRAJECTORIES or not shipped.is_file():
        raise SpringOptError(f"no trajectory file or built-in trajectory named '{name}' "
                             f"(built-in: {', '.join(BUILTIN_TRAJECTORIES)})")
    return shipped


def builtin_trajectory_path(name: str):
    """The shipped task file of a built-in trajectory (``"gait_knee"``, ``"two_harmonics"``), as an
    importlib.resources Traversable (a Path when the package is installed as files)."""
    return _builtin(name)


def load_trajectory_file(path, period_s: float | None = None,
                         harmonics: int | None = None) -> FittedTrajectory:
    """A trajectory from a file: ``.csv`` (``load_trajectory_csv``), ``.toml`` (a task file with a
    ``[trajectory]`` table: a sinusoid, Fourier coefficients, or ``file = "data.csv"``), or the bare
    name of a built-in task (BUILTIN_TRAJECTORIES). ``period_s`` and ``harmonics`` apply to data and
    override the task file's values."""
    path = Path(path)
    builtin = path.suffix == "" and not path.exists()
    if builtin:
        resource, source = _builtin(str(path)), f"{path}.toml"
    elif path.suffix == ".csv":
        return load_trajectory_csv(path, period_s, harmonics)
    elif path.suffix == ".toml":
        resource, source = path, str(path)
    else:
        raise SpringOptError(f"{path}: unknown trajectory file type '{path.suffix}' "
                             "(expected .csv or .toml, or a built-in name)")
    try:
        data = tomllib.loads(_read_text(resource, source, "task file"))
    except tomllib.TOMLDecodeError as exc:
        raise SpringOptError(f"{source}: not valid TOML ({exc})") from None
    return _task_from_dict(data, source, None if builtin else path, period_s, harmonics)


def trajectory_from_table(table, source: str, path: Path | None) -> FittedTrajectory:
    """The trajectory of one ``[trajectory]``-like table (any of the task file's three forms), e.g. of a
    task set's entry; a data file is resolved against ``path`` (None: a shipped file)."""
    return _task_from_dict({"trajectory": table}, source, path, None, None)


_FORMS = {  # form -> (keys that mark it, required keys, optional keys)
    "sinusoid": ({"offset_deg", "amplitude_deg"}, {"offset_deg", "amplitude_deg"}, set()),
    "coefficients": ({"mean_deg", "cos_deg", "sin_deg"}, {"mean_deg", "cos_deg", "sin_deg"}, set()),
    "file": ({"file"}, {"file"}, {"period_s", "harmonics"}),
}
_TIMING = {"freq_rad_s", "period_s"}


def _task_from_dict(data: dict, source: str, path: Path | None, period_s, harmonics) -> FittedTrajectory:
    """The trajectory of a parsed task file; ``path`` is the file (None for a built-in task), against
    which a data file is resolved."""
    table, form = _trajectory_table(data, source)
    if form == "file":
        return _data_file_task(table, source, path, period_s, harmonics)
    if period_s is not None or harmonics is not None:
        raise SpringOptError(f"{source}: period_s and harmonics apply to data files, not to the {form} form")
    return _given_task(table, form, source)


def _trajectory_table(data: dict, source: str) -> tuple[dict, str]:
    """(the [trajectory] table of a parsed task file, its form in _FORMS), refused unless the file has
    only TASK_KEYS and the table the keys of exactly one form."""
    if "trajectory" not in data:
        raise SpringOptError(f"{source}: no [trajectory] table (not a task file?)")
    for key in data:
        if key not in TASK_KEYS:
            raise SpringOptError(f"{source}: unknown key '{key}' (a task file has {', '.join(TASK_KEYS)})")
    table = data["trajectory"]
    if not isinstance(table, dict):
        raise SpringOptError(f"{source}: 'trajectory' must be a table [trajectory]")
    forms = [form for form, (marks, _, _) in _FORMS.items() if marks & table.keys()]
    if len(forms) > 1:
        keys = [min(_FORMS[f][0] & table.keys()) for f in forms]
        raise SpringOptError(f"{source}: [trajectory] mixes forms: '{keys[0]}' ({forms[0]}) and "
                             f"'{keys[1]}' ({forms[1]}); give one")
    if not forms:
        unknown = sorted(table.keys() - _TIMING)
        found = f" (unknown key 'trajectory.{unknown[0]}')" if unknown else ""
        raise SpringOptError(f"{source}: [trajectory] needs offset_deg/amplitude_deg/freq_rad_s, "
                             f"or mean_deg/cos_deg/sin_deg/freq_rad_s, or file{found}")
    form = forms[0]
    _, required, optional = _FORMS[form]
    allowed = required | optional | (set() if form == "file" else _TIMING)
    for key in table:
        if key not in allowed:
            raise SpringOptError(f"{source}: unknown key 'trajectory.{key}' for the {form} form "
                                 f"(allowed: {', '.join(sorted(allowed))})")
    for key in sorted(required):
        if key not in table:
            raise SpringOptError(f"{source}: missing key 'trajectory.{key}'")
    return table, form


def _table_number(table: dict, key: str, source: str) -> float:
    value = table[key]
    if isinstance(value, bool) or not isinstance(value, (int, float)) or not math.isfinite(value):
        raise SpringOptError(f"{source}: trajectory.{key} must be a finite number, got {value!r}")
    return float(value)


def _data_file_task(table: dict, source: str, path: Path | None, period_s, harmonics) -> FittedTrajectory:
    """The fit of the CSV file a task file names (``file = "data.csv"``, relative to the task file at
    ``path``, or a shipped file if None); the table's period_s and harmonics apply unless given."""
    name = table["file"]
    if not isinstance(name, str) or not name.endswith(".csv"):
        raise SpringOptError(f"{source}: trajectory.file must name a .csv file, got {name!r}")
    if period_s is None and "period_s" in table:
        period_s = _table_number(table, "period_s", source)
        if period_s <= 0:
            raise SpringOptError(f"{source}: trajectory.period_s must be positive, got {period_s}")
    if harmonics is None and "harmonics" in table:
        harmonics = table["harmonics"]
        if isinstance(harmonics, bool) or not isinstance(harmonics, int):
            raise SpringOptError(f"{source}: trajectory.harmonics must be a whole number, "
                                 f"got {harmonics!r}")
    if path is not None:                              # relative to the task file
        csv_resource = path.parent / name
        csv_source = str(csv_resource)
    else:                                             # a built-in task: a shipped file
        csv_resource, csv_source = shipped_file(name), name
    if not (csv_resource.exists() if path is not None else csv_resource.is_file()):  # a FIFO is refused by the read
        raise SpringOptError(f"{source}: trajectory.file: no file {csv_source}")
    return _load_csv(csv_resource, csv_source, period_s, harmonics)


def _given_task(table: dict, form: str, source: str) -> FittedTrajectory:
    """The trajectory a task file gives: a sinusoid (offset, amplitude) or Fourier coefficients (mean,
    cos, sin), all in degrees, with one of freq_rad_s or period_s."""
    timing = sorted(_TIMING & table.keys())
    if len(timing) != 1:
        raise SpringOptError(f"{source}: [trajectory] needs one of freq_rad_s or period_s"
                             + (", not both" if timing else ""))
    value = _table_number(table, timing[0], source)
    if value <= 0:
        raise SpringOptError(f"{source}: trajectory.{timing[0]} must be positive, got {value}")
    freq = value if timing[0] == "freq_rad_s" else 2 * math.pi / value
    if form == "sinusoid":
        offset, amplitude = _table_number(table, "offset_deg", source), _table_number(table, "amplitude_deg", source)
        if amplitude < 0:
            raise SpringOptError(f"{source}: trajectory.amplitude_deg must not be negative, "
                                 f"got {amplitude:g}")
        trajectory = Trajectory.sinusoid(math.radians(offset), math.radians(amplitude), freq)
    else:
        cos, sin = table["cos_deg"], table["sin_deg"]
        for key, values in (("cos_deg", cos), ("sin_deg", sin)):
            if not isinstance(values, list) or not values:
                raise SpringOptError(f"{source}: trajectory.{key} must be a non-empty list of numbers")
            for v in values:
                if isinstance(v, bool) or not isinstance(v, (int, float)) or not math.isfinite(v):
                    raise SpringOptError(f"{source}: trajectory.{key} must hold finite numbers, got {v!r}")
        if max(len(cos), len(sin)) > MAX_HARMONICS:
            raise SpringOptError(f"{source}: trajectory.cos_deg and sin_deg have {max(len(cos), len(sin))} values, "
                                 f"more than {MAX_HARMONICS} harmonics (docs/inputs.md)")
        if len(cos) != len(sin):
            raise SpringOptError(f"{source}: trajectory.cos_deg has {len(cos)} values but sin_deg "
                                 f"{len(sin)}: give as many, one per harmonic")
        trajectory = Trajectory(freq, math.radians(_table_number(table, "mean_deg", source)),
                                tuple(math.radians(c) for c in cos), tuple(math.radians(s) for s in sin))
    return FittedTrajectory(trajectory, trajectory.period_s, trajectory.harmonics, 0.0, 0.0, None, 0,
                            False, False, source, form)
