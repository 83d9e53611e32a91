"""A robot: a fixed-base chain of revolute joints from a URDF, each joint driven as the single joint
is, and its rigid-body inverse dynamics as a CasADi Function (adam-robotics).

``load_robot(urdf, problem_toml)`` reads both files and refuses in one line, naming the file and the
joint, what the model cannot take: a prismatic joint, a floating base, a joint the problem names that
the URDF lacks, a movable joint without a drive. The problem file (issue 20, section 8) has ``name``,
``description``, optional ``gravity_m_s2 = [gx, gy, gz]`` (default −9.81 z), ``[supply] voltage_V``,
``[model] sea_reversal`` and per actuated joint ``[joint.<name>.shafts]``, ``[joint.<name>.gearbox]``
and ``[joint.<name>.motor]`` with the keys of the single-joint problem's ``[shafts]``, ``[gearbox]``
and ``[motor]`` (``output_shaft_inertia_kg_m2`` optional, default 0: the URDF holds the link). There
is no ``[load]``. Optional ``[biarticular.<name>]`` tables (``joints = [i, j]``, ``r_m = [r_i, r_j]``,
optional ``unilateral``) declare the biarticular springs to consider.

Each joint's drive is a model.problem.Problem with no pendulum (mass, centre of mass and gravity 0):
the URDF's links replace it through ``Robot.inverse_dynamics``.
"""

from __future__ import annotations

import dataclasses
import functools
import math
import tomllib
import weakref
import xml.etree.ElementTree as ET
from dataclasses import dataclass, field
from pathlib import Path

import casadi as ca
import numpy as np

from ..errors import SpringOptError, check_table
from ..model.problem import _MODEL_KEYS, _OPTIONAL, _SCHEMA, RANGES, Problem, Range, _check_choice, model_choices, shipped_file
from .springs import Biarticular

#: Built-in robots by name: problems/robots/NAME.urdf and NAME.toml.
BUILTIN_ROBOTS = ("pendulum", "leg", "arm3")
#: Default gravity [m/s²]: −z, with the single-joint problem's g.
DEFAULT_GRAVITY_M_S2 = (0.0, 0.0, -9.81)
#: URDF joint types: movable ones the model takes (continuous is revolute without limits), fixed ones
#: it welds, and the rest it refuses with a reason.
REVOLUTE_TYPES = ("revolute", "continuous")
_REFUSED_TYPES = {"prismatic": "a prismatic joint is not supported yet (revolute or continuous only)",
                  "floating": "a floating base is not supported (fixed-base chains only)",
                  "planar": "a planar joint is a floating base, not supported (fixed-base chains only)"}
#: The sections of a joint's drive, as the single-joint problem's.
DRIVE_SECTIONS = ("shafts", "gearbox", "motor")
_TOP_LEVEL = ("name", "description", "gravity_m_s2", "supply", "model", "joint", "biarticular")
_BIARTICULAR_KEYS = ("joints", "r_m", "unilateral")


#: Robots made by Robot.replace_drives, per robot and changes (robot.model caches models per robot object).
_VARIANTS: weakref.WeakKeyDictionary = weakref.WeakKeyDictionary()


@dataclass(frozen=True, eq=False)
class Robot:
    """A fixed-base robot with one drive per actuated joint (SI).

    ``joints``: the actuated joints' names in chain order (depth first from the root link: the order of
    every per-joint vector). ``drives``: joint -> Problem of that joint's shafts, gearbox and motor (no
    pendulum: the URDF gives the load). ``biarticular``: the declared biarticular springs by name.
    ``inverse_dynamics``: CasADi Function τ(q, q̇, q̈) [N·m], n-vectors in ``joints`` order: the joint
    torques of the rigid-body dynamics M(q) q̈ + h(q, q̇) with gravity ``gravity_m_s2``.
    Compared (and hashed) by identity: a model built for it is cached against the object.
    """

    name: str
    description: str
    joints: tuple[str, ...]
    drives: dict = field(repr=False)
    U_supply_V: float
    sea_reversal: str
    gravity_m_s2: tuple[float, float, float]
    biarticular: dict = field(repr=False)
    inverse_dynamics: ca.Function = field(repr=False)
    urdf: str = field(default="", repr=False)   # where the URDF was read, for messages
    source: str = field(default="", repr=False)  # where the problem file was read

    @property
    def n_joints(self) -> int:
        return len(self.joints)

    def replace_drives(self, **changes) -> Robot:
        """A copy whose every drive has ``changes`` (Problem fields; e.g. sea_reversal="paper"), and
        the robot's own fields with them where they are named (sea_reversal, U_supply_V). The drives
        have no pendulum, so Problem.replace's checks (a positive mass) do not apply: the values
        are checked here, numbers as not negative. The same changes give the same object (kept
        while this robot lives), so the models built for it are reused."""
        key = tuple(sorted(changes.items()))
        variants = _VARIANTS.setdefault(self, {})
        if key not in variants:
            variants[key] = self._replaced(changes)
        return variants[key]

    def _replaced(self, changes: dict) -> Robot:
        _, allowed, _ = _MODEL_KEYS["sea_reversal"]
        known = {f.name for f in dataclasses.fields(Problem)}
        for key, value in changes.items():
            if key not in known:
                raise SpringOptError(f"{self.name}: a drive has no value '{key}'")
            if key == "sea_reversal":
                _check_choice(value, allowed, f"{self.name}: sea_reversal")
            elif key in ("name", "description", "source"):
                raise SpringOptError(f"{self.name}: replace_drives changes values, not '{key}'")
            elif key in RANGES and key != "J_l2_kg_m2":  # a problem file's ranges (docs/inputs.md)
                RANGES[key].check(value, f"{self.name}: {key}")
            else:   # the load fields (the URDF holds the load) and the optional output shaft: >= 0
                Range(0.0, math.inf, "").check(value, f"{self.name}: {key}")
        drives = {j: dataclasses.replace(p, **changes) for j, p in self.drives.items()}
        own = {k: v for k, v in changes.items() if k in ("sea_reversal", "U_supply_V")}
        return Robot(**{**self.__dict__, "drives": drives, **own})

    def torques(self, q, qd, qdd) -> np.ndarray:
        """Rigid-body joint torques [N·m] at one state (numbers), ``joints`` order."""
        return np.asarray(self.inverse_dynamics(q, qd, qdd)).ravel()


# --- the URDF ------------------------------------------------------------------------------------------

@dataclass(frozen=True)
class _Joint:
    name: str
    type: str
    parent: str
    child: str


def _read(path: Path, what: str) -> str:
    try:
        return path.read_text(encoding="utf-8")
    except FileNotFoundError:
        raise SpringOptError(f"{path}: no such {what}") from None
    except OSError as exc:
        raise SpringOptError(f"{path}: cannot read {what} ({exc.strerror or exc})") from None
    except UnicodeDecodeError:
        raise SpringOptError(f"{path}: not a text file (UTF-8)") from None


def urdf_joints(text: str, source: str) -> tuple[str, list[_Joint], str]:
    """(root link, the URDF's joints depth first from the root, the URDF text with URDF's defaults
    written out), refusing what is not a fixed-base tree of revolute and fixed joints, in one line
    naming ``source`` and the joint. The defaults (an absent <origin> is the identity, an absent joint
    <axis> is x) are written out because adam's parser needs them present."""
    try:
        root = ET.fromstring(text)
    except ET.ParseError as exc:
        raise SpringOptError(f"{source}: not valid XML ({exc})") from None
    if root.tag != "robot":
        raise SpringOptError(f"{source}: not a URDF (the root element is <{root.tag}>, not <robot>)")
    links = [link.get("name") for link in root.findall("link")]
    joints = []
    for element in root.findall("joint"):
        name, kind = element.get("name"), element.get("type")
        parent, child = element.find("parent"), element.find("child")
        if not name or parent is None or child is None:
            raise SpringOptError(f"{source}: joint '{name}': needs a name, a parent and a child link")
        if kind in _REFUSED_TYPES:
            raise SpringOptError(f"{source}: joint '{name}' is {kind}: {_REFUSED_TYPES[kind]}")
        if kind not in (*REVOLUTE_TYPES, "fixed"):
            raise SpringOptError(f"{source}: joint '{name}' has unknown type '{kind}'")
        joints.append(_Joint(name, kind, parent.get("link"), child.get("link")))
    children = [j.child for j in joints]
    twice = sorted({c for c in children if children.count(c) > 1})
    if twice:
        raise SpringOptError(f"{source}: link '{twice[0]}' is the child of more than one joint (not a tree)")
    roots = [link for link in links if link not in children]
    if len(roots) != 1:
        raise SpringOptError(f"{source}: expected one root link, found {len(roots)} ({', '.join(roots) or 'none'})")
    ordered = []

    def visit(link):                                   # depth first: the chain order
        for joint in joints:
            if joint.parent == link:
                ordered.append(joint)
                visit(joint.child)

    visit(roots[0])
    for element in [*root.findall("joint"), *root.iter("inertial")]:
        if element.find("origin") is None:
            ET.SubElement(element, "origin", xyz="0 0 0", rpy="0 0 0")
    for element in root.findall("joint"):
        if element.get("type") != "fixed" and element.find("axis") is None:
            ET.SubElement(element, "axis", xyz="1 0 0")
    return roots[0], ordered, ET.tostring(root, encoding="unicode")


def _inverse_dynamics(urdf_text: str, joints: tuple[str, ...], gravity) -> ca.Function:
    """τ(q, q̇, q̈) = M(q) q̈ + h(q, q̇), the joint rows of adam's floating-base model with the base held
    fixed (identity pose, zero base velocity and acceleration)."""
    from adam.casadi import KinDynComputations

    kindyn = KinDynComputations(urdf_text, list(joints), gravity=np.array([*gravity, 0.0, 0.0, 0.0]))
    n = len(joints)
    q, qd, qdd = ca.SX.sym("q", n), ca.SX.sym("qd", n), ca.SX.sym("qdd", n)
    base = ca.SX.eye(4)
    mass = kindyn.mass_matrix(base, q)
    bias = kindyn.bias_force(base, q, ca.SX.zeros(6), qd)
    tau = ca.mtimes(mass[6:, 6:], qdd) + bias[6:]
    return ca.Function("inverse_dynamics", [q, qd, qdd], [tau], ["q", "qd", "qdd"], ["tau"])


# --- the problem file ----------------------------------------------------------------------------------

def _drive(table, joint: str, name: str, supply: float, reversal: str, source: str) -> Problem:
    """The Problem of one joint's ``[joint.<name>]`` table: the single joint's schema, without [load]."""
    where = f"{source}: joint '{joint}'"
    if not isinstance(table, dict):
        raise SpringOptError(f"{where}: 'joint.{joint}' must be a table [joint.{joint}]")
    for key in table:
        if key not in DRIVE_SECTIONS:
            raise SpringOptError(f"{where}: unknown key 'joint.{joint}.{key}' (sections: {', '.join(DRIVE_SECTIONS)})")
    values = {"J_l2_kg_m2": 0.0}
    for section in DRIVE_SECTIONS:
        sub = table.get(section)
        if not isinstance(sub, dict):
            raise SpringOptError(f"{where}: missing section [joint.{joint}.{section}]")
        known = {k for s, k in _SCHEMA if s == section} | {k for s, k in _OPTIONAL if s == section}
        for key in sub:
            if key not in known:
                raise SpringOptError(f"{where}: unknown key 'joint.{joint}.{section}.{key}'")
        for (s, key), (field_name, accepted) in {**_SCHEMA, **_OPTIONAL}.items():
            if s != section:
                continue
            label = f"{where}: joint.{joint}.{section}.{key}"
            if key in sub:
                if key == "output_shaft_inertia_kg_m2":  # the URDF holds the link; the shaft may be in it
                    accepted = Range(0.0, accepted.high, accepted.unit)
                values[field_name] = accepted.check(sub[key], label)
            elif (s, key) in _SCHEMA and key != "output_shaft_inertia_kg_m2":
                raise SpringOptError(f"{where}: missing key 'joint.{joint}.{section}.{key}'")
    return Problem(name=f"{name}.{joint}", description=f"joint {joint} of {name}", mass_kg=0.0,
                   com_distance_m=0.0, gravity_m_s2=0.0, U_supply_V=supply, sea_reversal=reversal,
                   source=source, **values)


def _gravity(data: dict, source: str) -> tuple[float, float, float]:
    value = data.get("gravity_m_s2", DEFAULT_GRAVITY_M_S2)
    if (not isinstance(value, list | tuple) or len(value) != 3
            or any(isinstance(v, bool) or not isinstance(v, int | float) or not math.isfinite(v) for v in value)):
        raise SpringOptError(f"{source}: gravity_m_s2 must be a list of three finite numbers [gx, gy, gz], got {value!r}")
    return tuple(float(v) for v in value)


def _biarticular(data: dict, joints: tuple[str, ...], source: str) -> dict:
    tables = data.get("biarticular", {})
    if not isinstance(tables, dict):
        raise SpringOptError(f"{source}: 'biarticular' must hold tables [biarticular.<name>]")
    out = {}
    for name, table in tables.items():
        where = f"{source}: biarticular '{name}'"
        check_table(table, where, f"biarticular.{name}", _BIARTICULAR_KEYS, required=("joints", "r_m"))
        pair = table["joints"]
        if not isinstance(pair, list) or len(pair) != 2 or not all(isinstance(j, str) for j in pair):
            raise SpringOptError(f"{where}: joints must be two joint names [i, j], got {pair!r}")
        for joint in pair:
            if joint not in joints:
                raise SpringOptError(f"{where}: joint '{joint}' is not an actuated joint (joints: {', '.join(joints)})")
        unilateral = table.get("unilateral", False)
        if not isinstance(unilateral, bool):
            raise SpringOptError(f"{where}: unilateral must be true or false, got {unilateral!r}")
        try:
            out[name] = Biarticular(joints=tuple(pair), r_m=table["r_m"], unilateral=unilateral, name=name)
        except SpringOptError as exc:
            raise SpringOptError(f"{where}: {exc}") from None
    return out


def robot_from_files(urdf_text: str, urdf_source: str, data: dict, source: str) -> Robot:
    """A Robot from a URDF text and a parsed problem file (``*_source`` name them in messages)."""
    for key in data:
        if key not in _TOP_LEVEL:
            raise SpringOptError(f"{source}: unknown key '{key}' (allowed: {', '.join(_TOP_LEVEL)})")
    _, urdf_joint_list, urdf_text = urdf_joints(urdf_text, urdf_source)
    movable = [j.name for j in urdf_joint_list if j.type in REVOLUTE_TYPES]
    fixed = {j.name for j in urdf_joint_list if j.type == "fixed"}
    tables = data.get("joint")
    if not isinstance(tables, dict) or not tables:
        raise SpringOptError(f"{source}: no [joint.<name>] tables (one per actuated joint of {urdf_source})")
    for joint in tables:
        if joint in fixed:
            raise SpringOptError(f"{source}: joint '{joint}' is fixed in {urdf_source}: it has no motion to drive")
        if joint not in movable:
            raise SpringOptError(f"{source}: joint '{joint}' is not in {urdf_source} (its movable joints: "
                                 f"{', '.join(movable) or 'none'})")
    for joint in movable:
        if joint not in tables:
            raise SpringOptError(f"{urdf_source}: joint '{joint}' has no drive in {source} "
                                 f"(give [joint.{joint}.shafts], [joint.{joint}.gearbox], [joint.{joint}.motor])")
    name = data.get("name", Path(source).stem)
    description = data.get("description", "")
    for key, text in (("name", name), ("description", description)):
        if not isinstance(text, str):
            raise SpringOptError(f"{source}: '{key}' must be a string")
    supply = data.get("supply")
    if not isinstance(supply, dict) or "voltage_V" not in supply:
        raise SpringOptError(f"{source}: missing key 'supply.voltage_V'")
    for key in supply:
        if key != "voltage_V":
            raise SpringOptError(f"{source}: unknown key 'supply.{key}'")
    voltage = RANGES["U_supply_V"].check(supply["voltage_V"], f"{source}: supply.voltage_V")
    reversal = model_choices(data, source)["sea_reversal"]
    joints = tuple(movable)
    drives = {j: _drive(tables[j], j, name, voltage, reversal, source) for j in joints}
    gravity = _gravity(data, source)
    biarticular = _biarticular(data, joints, source)
    from urdf_parser_py.xml_reflection.core import ParseError  # adam's URDF parser

    try:
        dynamics = _inverse_dynamics(urdf_text, joints, gravity)
    except (ParseError, ValueError, KeyError) as exc:  # adam's parser on a URDF ours accepted (bad numbers)
        message = " ".join(str(exc).split())
        raise SpringOptError(f"{urdf_source}: cannot read the links' data ({message})") from None
    return Robot(name, description, joints, drives, voltage, reversal, gravity, biarticular, dynamics,
                 urdf_source, source)


def _parse_toml(text: str, source: str) -> dict:
    try:
        return tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        raise SpringOptError(f"{source}: not valid TOML ({exc})") from None


@functools.lru_cache(maxsize=16)
def _load_cached(urdf_text: str, urdf_source: str, toml_text: str, source: str) -> Robot:
    return robot_from_files(urdf_text, urdf_source, _parse_toml(toml_text, source), source)


def builtin_robot_files(name: str) -> tuple:
    """(URDF, problem file) of a built-in robot (BUILTIN_ROBOTS), as shipped files."""
    if name not in BUILTIN_ROBOTS:
        raise SpringOptError(f"no URDF file or built-in robot named '{name}' (built-in: {', '.join(BUILTIN_ROBOTS)})")
    return shipped_file(f"robots/{name}.urdf"), shipped_file(f"robots/{name}.toml")


def load_robot(urdf, problem_toml=None) -> Robot:
    """The robot of a URDF file and its problem file, or a built-in robot by name (``"pendulum"``,
    ``"leg"``, ``"arm3"``; its problem file is the default ``problem_toml``). Files are read each call;
    the same contents give the same Robot object (cached), so its built models are reused."""
    if isinstance(urdf, Robot):
        return urdf
    path = Path(urdf)
    builtin = path.suffix == "" and not path.exists()
    if builtin:
        urdf_file, default_toml = builtin_robot_files(str(urdf))
        urdf_text, urdf_source = urdf_file.read_text(encoding="utf-8"), f"robots/{urdf}.urdf"
        if problem_toml is None:
            return _load_cached(urdf_text, urdf_source, default_toml.read_text(encoding="utf-8"),
                                f"robots/{urdf}.toml")
    else:
        if path.suffix != ".urdf":
            raise SpringOptError(f"{path}: expected a .urdf file or a built-in robot ({', '.join(BUILTIN_ROBOTS)})")
        urdf_text, urdf_source = _read(path, "URDF file"), str(path)
        if problem_toml is None:
            raise SpringOptError(f"{path}: a robot from a URDF needs its problem file (drives per joint)")
    toml_path = Path(problem_toml)
    return _load_cached(urdf_text, urdf_source, _read(toml_path, "problem file"), str(toml_path))
