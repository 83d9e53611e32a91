"""Actuator, gearbox, motor and load data: load a TOML problem file into a frozen dataclass.

Every quantity is SI and carries its unit in its name. The schema below is the single list of keys a
problem file may (and must) have; validation names the file and the offending key in one line.
"""

from __future__ import annotations

import math
import tomllib
from dataclasses import dataclass, field, fields
from importlib import resources
from pathlib import Path

from ..errors import MAX_INPUT_BYTES, SpringOptError, read_input_text

DEFAULT_PROBLEM = "beckerle2017"


@dataclass(frozen=True)
class Range:
    """The accepted values ``low ≤ value ≤ high`` of one problem value, in ``unit`` (docs/inputs.md,
    "Problem values", gives the reason for each: wide enough for any real actuator, from a micro servo
    to a hip joint, and narrow enough that the model's numbers stay finite)."""

    low: float
    high: float
    unit: str

    def text(self) -> str:
        return f"{self.low:g} to {self.high:g} {self.unit}".rstrip()

    def check(self, value, where: str) -> float:
        """``value`` as a float, or SpringOptError "WHERE = VALUE is outside LOW to HIGH UNIT"."""
        if isinstance(value, bool) or not isinstance(value, (int, float)):
            raise SpringOptError(f"{where}: expected a number, got {type(value).__name__} {value!r}")
        value = float(value)
        if not math.isfinite(value):
            raise SpringOptError(f"{where}: must be finite, got {value}")
        if self.low > 0 and value <= 0:
            raise SpringOptError(f"{where}: must be positive, got {value:g}; accepted {self.text()} (docs/inputs.md)")
        if self.low == 0 and value < 0:
            raise SpringOptError(f"{where}: must not be negative, got {value:g}; accepted {self.text()} (docs/inputs.md)")
        if not self.low <= value <= self.high:
            raise SpringOptError(f"{where} = {value:g} is outside the accepted {self.text()} (docs/inputs.md)")
        return value


#: (section, key in file) -> (field name, accepted range). The one table of these ranges: the
#: catalogue's motor and gearhead columns that are the same quantities are checked against it too
#: (selection/catalogue.py, ``RANGES`` by field name). The reasons: docs/inputs.md, "Problem values".
_SCHEMA: dict[tuple[str, str], tuple[str, Range]] = {
    ("load", "mass_kg"): ("mass_kg", Range(1e-4, 1e4, "kg")),
    ("load", "com_distance_m"): ("com_distance_m", Range(0.0, 10.0, "m")),
    ("load", "gravity_m_s2"): ("gravity_m_s2", Range(0.0, 100.0, "m/s²")),
    ("shafts", "gearbox_shaft_inertia_kg_m2"): ("J_l1_kg_m2", Range(1e-12, 1e4, "kg·m²")),
    ("shafts", "output_shaft_inertia_kg_m2"): ("J_l2_kg_m2", Range(1e-10, 1e4, "kg·m²")),
    ("shafts", "gearbox_shaft_coulomb_Nm"): ("T_c_l1_Nm", Range(0.0, 1e4, "N·m")),
    ("shafts", "output_shaft_coulomb_Nm"): ("T_c_l2_Nm", Range(0.0, 1e4, "N·m")),
    ("shafts", "gearbox_shaft_viscous_Nms_rad"): ("nu_l1_Nms_rad", Range(0.0, 1e4, "N·m·s/rad")),
    ("shafts", "output_shaft_viscous_Nms_rad"): ("nu_l2_Nms_rad", Range(0.0, 1e4, "N·m·s/rad")),
    ("gearbox", "ratio"): ("gear_ratio", Range(0.1, 1e5, "")),
    ("gearbox", "inertia_kg_m2"): ("J_tr_kg_m2", Range(1e-15, 1.0, "kg·m²")),
    ("gearbox", "efficiency"): ("eta_tr", Range(0.05, 1.0, "")),
    ("motor", "rotor_inertia_kg_m2"): ("J_m_kg_m2", Range(1e-12, 1.0, "kg·m²")),
    ("motor", "torque_constant_Nm_A"): ("k_t_Nm_A", Range(1e-5, 100.0, "N·m/A")),
    ("motor", "resistance_ohm"): ("R_ohm", Range(1e-4, 1e4, "Ω")),
    ("motor", "inductance_H"): ("L_H", Range(0.0, 10.0, "H")),
    ("motor", "no_load_current_A"): ("I_nl_A", Range(0.0, 100.0, "A")),
    ("motor", "no_load_speed_rpm"): ("omega_nl_rpm", Range(1.0, 1e6, "rpm")),
    ("supply", "voltage_V"): ("U_supply_V", Range(0.1, 1e4, "V")),
}
_TOP_LEVEL = {"name", "description"}
#: Optional keys, as _SCHEMA (absent: None): the motor's thermal resistances, for the hot winding
#: (model/thermal.py; a catalogue's R_wh and R_ha columns).
_OPTIONAL: dict[tuple[str, str], tuple[str, Range]] = {
    ("motor", "thermal_resistance_winding_housing_K_W"): ("R_wh_K_W", Range(1e-3, 1e4, "K/W")),
    ("motor", "thermal_resistance_housing_ambient_K_W"): ("R_ha_K_W", Range(1e-3, 1e4, "K/W")),
}
#: Every problem value's accepted range by field name (Problem's fields), for other readers of the
#: same quantities (the catalogue).
RANGES: dict[str, Range] = {name: rng for name, rng in (*_SCHEMA.values(), *_OPTIONAL.values())}
THERMAL_KEYS = tuple(key for _, key in _OPTIONAL)

#: Readings of the SEA/SPEA link reversals (docs/model.md, "Reversals of the link"): the first is the
#: default. ``quasi_static``: the gearbox output makes the spring's Coulomb step while the link stands,
#: and that work is paid; ``paper``: the printed approximation, without it.
SEA_REVERSALS = ("quasi_static", "paper")
#: Optional section [model]: key -> (field name, allowed values, default).
_MODEL_KEYS = {"sea_reversal": ("sea_reversal", SEA_REVERSALS, SEA_REVERSALS[0])}


@dataclass(frozen=True)
class Problem:
    """Pendulum load, shafts, gearbox and DC motor of one actuator (SI units, names carry them)."""

    name: str
    description: str
    mass_kg: float
    com_distance_m: float
    gravity_m_s2: float
    J_l1_kg_m2: float  # gearbox (output) shaft inertia, turns at gearbox output speed
    J_l2_kg_m2: float  # output shaft + link inertia, turns with the link
    T_c_l1_Nm: float
    T_c_l2_Nm: float
    nu_l1_Nms_rad: float
    nu_l2_Nms_rad: float
    gear_ratio: float  # n, motor speed / gearbox output speed
    J_tr_kg_m2: float
    eta_tr: float
    J_m_kg_m2: float
    k_t_Nm_A: float
    R_ohm: float
    L_H: float
    I_nl_A: float
    omega_nl_rpm: float
    U_supply_V: float
    sea_reversal: str = SEA_REVERSALS[0]  # [model] reading of the link reversals (SEA_REVERSALS)
    R_wh_K_W: float | None = None  # thermal resistance winding–housing [K/W], optional
    R_ha_K_W: float | None = None  # thermal resistance housing–ambient [K/W], optional
    source: str | None = field(default=None, compare=False, repr=False)  # the file read, for messages

    @property
    def Mgl_Nm(self) -> float:
        """Gravity torque amplitude M·g·l [N·m]."""
        return self.mass_kg * self.gravity_m_s2 * self.com_distance_m

    @property
    def J_mt_kg_m2(self) -> float:
        """Motor plus gearbox inertia J_mt = J_m + J_tr, on the motor side [kg·m²], eq. (1)."""
        return self.J_m_kg_m2 + self.J_tr_kg_m2

    @property
    def J_l_kg_m2(self) -> float:
        """PEA load inertia J_l = J_l1 + J_l2 [kg·m²] (both shafts turn with the link)."""
        return self.J_l1_kg_m2 + self.J_l2_kg_m2

    @property
    def nu_m_Nms_rad(self) -> float:
        """Motor viscous damping ν_m = k_t I_nl / ω_nl [N·m·s/rad], eq. (14)."""
        return self.k_t_Nm_A * self.I_nl_A / (self.omega_nl_rpm * 2.0 * math.pi / 60.0)

    def replace(self, **changes) -> Problem:
        """A copy with some values changed (same checks as a file)."""
        data = {f.name: getattr(self, f.name) for f in fields(self)} | changes
        for field_name, accepted in _SCHEMA.values():
            accepted.check(data[field_name], f"{self.name}: {field_name}")
        for field_name, accepted in _OPTIONAL.values():
            if data[field_name] is not None:
                accepted.check(data[field_name], f"{self.name}: {field_name}")
        for field_name, allowed, _ in _MODEL_KEYS.values():
            _check_choice(data[field_name], allowed, f"{self.name}: {field_name}")
        return Problem(**data)

    def parameters(self) -> dict:
        """Every value of the problem by field name (SI), for files: the optional ones only where given,
        not where it was read from (so a map made before they existed, or from another path, compares equal)."""
        optional = {name for name, _ in _OPTIONAL.values()}
        return {f.name: getattr(self, f.name) for f in fields(self)
                if f.name != "source" and not (f.name in optional and getattr(self, f.name) is None)}

    def model_dict(self) -> dict:
        """The model reading, for JSON output beside the problem's name."""
        return {key: getattr(self, field_name) for key, (field_name, _, _) in _MODEL_KEYS.items()}


def _check_choice(value, allowed: tuple[str, ...], where: str) -> str:
    if value not in allowed:
        raise SpringOptError(f"{where}: must be one of {', '.join(allowed)}, got {value!r}")
    return value


def model_choices(data: dict, source: str) -> dict:
    """The optional [model] section of a parsed file (a problem's or a robot's): field name -> choice,
    the defaults where a key is absent."""
    model = data.get("model", {})
    if not isinstance(model, dict):
        raise SpringOptError(f"{source}: 'model' must be a table [model]")
    for key in model:
        if key not in _MODEL_KEYS:
            raise SpringOptError(f"{source}: unknown key 'model.{key}'")
    return {field_name: _check_choice(model.get(key, default), allowed, f"{source}: model.{key}")
            for key, (field_name, allowed, default) in _MODEL_KEYS.items()}


def problem_from_dict(data: dict, source: str) -> Problem:
    """Validate a parsed problem file (``source`` names it in messages) and build a Problem."""
    sections = {s for s, _ in _SCHEMA}
    for key in data:
        if key not in sections and key not in _TOP_LEVEL and key != "model":
            raise SpringOptError(f"{source}: unknown key '{key}'")
    values: dict[str, float | str] = {}
    for section in sorted(sections):
        table = data.get(section)
        if table is None:
            raise SpringOptError(f"{source}: missing section [{section}]")
        if not isinstance(table, dict):
            raise SpringOptError(f"{source}: '{section}' must be a table [{section}]")
        known = {k for s, k in _SCHEMA if s == section}
        for key in table:
            if key not in known and (section, key) not in _OPTIONAL:
                raise SpringOptError(f"{source}: unknown key '{section}.{key}'")
        for key in sorted(known):
            if key not in table:
                raise SpringOptError(f"{source}: missing key '{section}.{key}'")
            field_name, accepted = _SCHEMA[(section, key)]
            values[field_name] = accepted.check(table[key], f"{source}: {section}.{key}")
    for (section, key), (field_name, accepted) in _OPTIONAL.items():
        if key in data[section]:
            values[field_name] = accepted.check(data[section][key], f"{source}: {section}.{key}")
    values.update(model_choices(data, source))
    name = data.get("name", Path(source).stem)
    description = data.get("description", "")
    for key, text in (("name", name), ("description", description)):
        if not isinstance(text, str):
            raise SpringOptError(f"{source}: '{key}' must be a string")
    return Problem(name=name, description=description, source=source, **values)


def shipped_file(name: str):
    """A file shipped with spring_opt (the top-level folder ``problems/``): in a source checkout the
    folder beside ``spring_opt/`` (the checkout's own data, even where another copy is installed, e.g.
    an editable install of another clone), in an installed copy the package ``spring_opt.problems``.
    The one place that finds the built-in problems, tasks and data."""
    checkout = Path(__file__).resolve().parents[2]
    if (checkout / "pyproject.toml").is_file() and (checkout / "problems").is_dir():
        return checkout / "problems" / name
    return resources.files("spring_opt.problems") / name


def problem_label(problem: str | Path | Problem | None = None) -> str:
    """How messages name the problem ``load_problem`` reads: its file, as load_problem's own messages do."""
    if isinstance(problem, Problem):
        return problem.source or f"problem '{problem.name}'"
    if problem is None:
        problem = DEFAULT_PROBLEM
    path = Path(problem)
    return str(path) if path.suffix == ".toml" or path.exists() else f"{problem}.toml"


def load_problem(problem: str | Path | Problem | None = None) -> Problem:
    """The problem named, read from a file path, or the built-in default (``None``).

    ``problem`` may be a Problem (returned as is), a path to a TOML file, or the name of a problem
    shipped with the package (``"beckerle2017"``).
    """
    if isinstance(problem, Problem):
        return problem
    if problem is None:
        problem = DEFAULT_PROBLEM
    path = Path(problem)
    if path.suffix != ".toml" and not path.exists():
        shipped = shipped_file(f"{problem}.toml")
        if not shipped.is_file():
            raise SpringOptError(f"no problem file or built-in problem named '{problem}'")
        text, source = shipped.read_text(encoding="utf-8"), f"{problem}.toml"
    else:
        text, source = read_input_text(path, "problem file", MAX_INPUT_BYTES, encoding="utf-8"), str(path)
    try:
        data = tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        raise SpringOptError(f"{source}: not valid TOML ({exc})") from None
    return problem_from_dict(data, source)
