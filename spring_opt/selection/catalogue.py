"""Motor and gearhead catalogues: load and validate ``motors.csv``, ``gears.csv`` and ``combos.txt``.

A catalogue is a folder with those three files (each may be gzip-compressed, ``.gz``); the built-in
``maxon2019`` is the maxon catalogue of August 2019 shipped with the package (docs/select.md). Values
are SI, as the columns below say. Validation is one line naming the file, the row and the column:

* a missing column, a non-numeric value, or a negative value (an efficiency above 1) is an error;
* a row whose required value is empty or NaN (or zero, where zero is not allowed) is a catalogue placeholder (e.g. a drive listed
  with R = 0): it is skipped and counted, never used. A placeholder keeps every field: a row with
  fewer fields than the header (cut short) is an error, as are a column named twice, a row with more
  fields, a field over the csv module's size limit, and a corrupt or truncated ``.gz``;
* a part in combos.txt that is in neither table is an error (a pair with a skipped placeholder part is
  dropped and counted).
"""

from __future__ import annotations

import csv
import gzip
import io
import math
import re
import zlib
from dataclasses import dataclass, field
from pathlib import Path

from ..errors import SpringOptError, read_input_file
from ..model.problem import RANGES, Range, shipped_file

BUILTIN_CATALOGUES = ("maxon2019",)

#: motors.csv: column -> (Motor field, rule); "pos": > 0 (0 or empty marks a placeholder row),
#: "nonneg": ≥ 0, "opt": optional positive (0, empty, NaN or Inf: unknown).
MOTOR_COLUMNS = {
    "V": ("voltage_V", "pos"), "R": ("R_ohm", "pos"), "L": ("L_H", "nonneg"),
    "inertia": ("J_m_kg_m2", "pos"), "mass": ("mass_kg", "opt"), "k_t": ("k_t_Nm_A", "pos"),
    "I_nl": ("I_nl_A", "nonneg"), "omega_nl": ("omega_nl_rad_s", "pos"),
    "R_wh": ("R_wh_K_W", "pos"), "R_ha": ("R_ha_K_W", "pos"), "omega_max": ("omega_max_rad_s", "pos"),
    "Stall_torque": ("stall_torque_Nm", "pos"), "Price": ("price_usd", "opt"),
}
#: gears.csv, as MOTOR_COLUMNS; "eff": in (0, 1].
GEAR_COLUMNS = {
    "alpha": ("ratio", "pos"), "eta": ("efficiency", "eff"), "inertia": ("J_tr_kg_m2", "nonneg"),
    "Max_cont_torque": ("max_cont_torque_Nm", "pos"), "Max_int_torque": ("max_int_torque_Nm", "pos"),
    "mass": ("mass_kg", "opt"), "Price": ("price_usd", "opt"),
}
#: The columns that are a problem's values (select.drive_fields: what a pair gives its Problem): column ->
#: (Problem field, the column's unit per the field's, the column's unit). They are held to the problem
#: file's accepted ranges (model/problem.py RANGES), the no-load speed in rad/s; a gearhead inertia
#: listed as 0 stays accepted (negligible: select.pair_problem gives the pair the least a problem takes).
_PROBLEM_COLUMNS = {
    "motors.csv": {"R": ("R_ohm", 1.0, "Ω"), "L": ("L_H", 1.0, "H"), "inertia": ("J_m_kg_m2", 1.0, "kg·m²"),
                   "k_t": ("k_t_Nm_A", 1.0, "N·m/A"), "I_nl": ("I_nl_A", 1.0, "A"),
                   "omega_nl": ("omega_nl_rpm", 2.0 * math.pi / 60.0, "rad/s"),
                   "R_wh": ("R_wh_K_W", 1.0, "K/W"), "R_ha": ("R_ha_K_W", 1.0, "K/W")},
    "gears.csv": {"alpha": ("gear_ratio", 1.0, ""), "eta": ("eta_tr", 1.0, ""),
                  "inertia": ("J_tr_kg_m2", 1.0, "kg·m²")},
}
COLUMN_RANGES = {table: {column: Range(RANGES[name].low * factor, RANGES[name].high * factor, unit)
                         for column, (name, factor, unit) in columns.items()}
                 for table, columns in _PROBLEM_COLUMNS.items()}
COLUMN_RANGES["gears.csv"]["inertia"] = Range(0.0, RANGES["J_tr_kg_m2"].high, "kg·m²")
TEXT_COLUMNS = ("Product_Number", "Description")
#: What marks a motor with its own electronics in a maxon description (docs/select.md: select leaves
#: such motors out unless asked, their ω_nl being the electronics' speed limit).
INTEGRATED_ELECTRONICS = "with integrated electronics"


def short_description(text: str) -> str:
    """A catalogue description without what the part's family already says: a description written twice
    once, the diameter ("Ø52 mm"), "brushless" and a gearhead's kind ("Planetary gearhead"); the
    distinguishing last words (power, brushes, sensors, "with integrated electronics") kept."""
    half = len(text) // 2
    if len(text) % 2 == 1 and text[:half] == text[half + 1:]:  # "A A": the catalogue repeats some
        text = text[:half]
    text = re.sub(r"\s*Ø\s*[\d.,]+\s*mm,?", ",", text)
    text = re.sub(r",\s*brushless\b", "", text)
    text = re.sub(r"^(planetary|spur)\s+gearhead\s+", "", text, flags=re.IGNORECASE)
    text = re.sub(r"\s*,\s*", ", ", text)
    return re.sub(r"\s+", " ", text).strip(", ")


def rounded_mass_kg(value: float | None) -> float | None:
    """A mass [kg] as the outputs write it: 4 significant digits (a sum of catalogue masses carries
    float noise such as 1.7200000000000002)."""
    return None if value is None else float(f"{value:.4g}")


def rounded_price_usd(value: float | None) -> float | None:
    """A price [USD] as the outputs write it: to the cent."""
    return None if value is None else round(value, 2)


@dataclass(frozen=True)
class Motor:
    """A DC motor from a catalogue (SI; the resistance at 25 °C)."""

    part: str
    description: str
    voltage_V: float
    R_ohm: float
    L_H: float
    J_m_kg_m2: float
    mass_kg: float | None
    k_t_Nm_A: float
    I_nl_A: float
    omega_nl_rad_s: float
    R_wh_K_W: float          # thermal resistance winding–housing [K/W]
    R_ha_K_W: float          # thermal resistance housing–ambient [K/W]
    omega_max_rad_s: float
    stall_torque_Nm: float
    price_usd: float | None

    @property
    def integrated_electronics(self) -> bool:
        """Whether the motor carries its own electronics ("with integrated electronics"): its catalogue
        ω_nl is then the electronics' speed limit, not (V − R I_nl)/k_t (docs/select.md)."""
        return INTEGRATED_ELECTRONICS in self.description.lower()

    @property
    def short_description(self) -> str:
        return short_description(self.description)

    @property
    def winding(self) -> str:
        """What tells the windings of one motor type apart: nominal voltage and torque constant."""
        return f"{self.voltage_V:g} V, {self.k_t_Nm_A:.4g} N·m/A"

    @property
    def nu_m_Nms_rad(self) -> float:
        """Viscous damping ν_m = k_t I_nl / ω_nl [N·m·s/rad], eq. (14) (as Problem.nu_m_Nms_rad)."""
        return self.k_t_Nm_A * self.I_nl_A / self.omega_nl_rad_s

    def to_dict(self) -> dict:
        return {"part": self.part, "description": self.description, "voltage_V": self.voltage_V,
                "R_ohm": self.R_ohm, "k_t_Nm_A": self.k_t_Nm_A, "mass_kg": rounded_mass_kg(self.mass_kg),
                "price_usd": rounded_price_usd(self.price_usd),
                "integrated_electronics": self.integrated_electronics}


@dataclass(frozen=True)
class Gearhead:
    """A gearhead from a catalogue: reduction n (motor turns per output turn), efficiency η_tr, inertia
    referred to the input [kg·m²], output torque ratings [N·m]."""

    part: str
    description: str
    ratio: float
    efficiency: float
    J_tr_kg_m2: float
    max_cont_torque_Nm: float
    max_int_torque_Nm: float
    mass_kg: float | None
    price_usd: float | None

    @property
    def short_description(self) -> str:
        return short_description(self.description)

    def to_dict(self) -> dict:
        return {"part": self.part, "description": self.description, "ratio": self.ratio,
                "efficiency": self.efficiency, "mass_kg": rounded_mass_kg(self.mass_kg),
                "price_usd": rounded_price_usd(self.price_usd)}


@dataclass(frozen=True)
class Catalogue:
    """Motors, gearheads and the compatible pairs (motor part, gearhead part) of one catalogue."""

    name: str
    motors: dict = field(repr=False)    # part -> Motor
    gears: dict = field(repr=False)     # part -> Gearhead
    pairs: tuple = field(repr=False)    # ((motor part, gear part), ...), in file order
    skipped: dict = field(default_factory=dict)  # what was not used, counted: rows and pairs

    def pair(self, index: int) -> tuple[Motor, Gearhead]:
        motor, gear = self.pairs[index]
        return self.motors[motor], self.gears[gear]


def load_catalogue(catalogue: str | Path | Catalogue = "maxon2019") -> Catalogue:
    """A built-in catalogue by name, or a folder with motors.csv, gears.csv and combos.txt."""
    if isinstance(catalogue, Catalogue):
        return catalogue
    name = str(catalogue)
    if name in BUILTIN_CATALOGUES:
        folder, label = shipped_file(f"catalogues/{name}"), name
    else:
        folder, label = Path(catalogue), name
        if not folder.is_dir():
            raise SpringOptError(f"no catalogue folder or built-in catalogue named '{name}' "
                                 f"(built-in: {', '.join(BUILTIN_CATALOGUES)})")
    skipped = {"motor_rows": 0, "gear_rows": 0, "pairs": 0}
    motors = _parts(folder, "motors.csv", MOTOR_COLUMNS, Motor, skipped, "motor_rows")
    gears = _parts(folder, "gears.csv", GEAR_COLUMNS, Gearhead, skipped, "gear_rows")
    pairs = _pairs(folder, motors, gears, skipped)
    return Catalogue(Path(label).name if label not in BUILTIN_CATALOGUES else label,
                     {k: v for k, v in motors.items() if v is not None},
                     {k: v for k, v in gears.items() if v is not None}, tuple(pairs), skipped)


#: Bytes of one catalogue file, after decompression: the maxon catalogue's largest (gears.csv) is
#: 0.3 MB, so this leaves room for a catalogue 100 times as large and refuses a gzip "bomb" before it
#: fills the memory.
MAX_CATALOGUE_BYTES = 30_000_000


def _open_text(folder, name: str) -> tuple[str, str]:
    """(text, the file's name for messages) of ``name`` or ``name.gz`` in ``folder``; a file that is not
    a regular file, a corrupt or truncated gzip, or other bytes than UTF-8 are one line naming it."""
    for candidate in (name, name + ".gz"):
        path = folder / candidate
        if not (path.exists() if isinstance(path, Path) else path.is_file()):
            continue
        source = str(path)
        data = (read_input_file(path, "catalogue file", MAX_CATALOGUE_BYTES) if isinstance(path, Path)
                else path.read_bytes())
        if candidate.endswith(".gz"):
            data = _gunzip(data, source)
        try:
            return data.decode("utf-8-sig"), source
        except UnicodeDecodeError:
            raise SpringOptError(f"{source}: not UTF-8 text") from None
    raise SpringOptError(f"{folder / name}: missing (a catalogue needs motors.csv, gears.csv and combos.txt)")


def _gunzip(data: bytes, source: str) -> bytes:
    """The content of gzip ``data``, at most MAX_CATALOGUE_BYTES; one line for a corrupt or cut file."""
    try:
        with gzip.GzipFile(fileobj=io.BytesIO(data)) as f:
            out = f.read(MAX_CATALOGUE_BYTES + 1)
    except (OSError, EOFError, zlib.error) as exc:  # BadGzipFile is an OSError; a cut file ends in EOFError
        reason = "cut short" if isinstance(exc, EOFError) else str(exc) or type(exc).__name__
        raise SpringOptError(f"{source}: corrupt or truncated gzip file ({reason})") from None
    if len(out) > MAX_CATALOGUE_BYTES:
        raise SpringOptError(f"{source}: more than {MAX_CATALOGUE_BYTES / 1e6:g} MB once decompressed "
                             "(a catalogue file's cap; docs/inputs.md)")
    return out


def _rows(text: str, source: str):
    """(header, [(row number, {column: text}), ...]) of one CSV table: a column named twice, a row with
    fewer or more fields than the header, a field over the csv module's size limit or a broken quote
    are one line naming the file, the row and (for a short row) the first missing column. Blank lines
    are skipped; a placeholder row has all its fields, some of them empty or zero (see _parts)."""
    reader = csv.reader(io.StringIO(text))
    row_number = 0  # the last row read; an error is in the next
    try:
        header = next(reader, [])
        row_number = 1
        seen = set()
        for column in header:
            if column in seen:
                raise SpringOptError(f"{source}: row 1: column '{column}' appears twice")
            seen.add(column)
        rows = []
        for cells in reader:
            row_number += 1
            if not cells:
                continue
            if len(cells) < len(header):
                raise SpringOptError(f"{source}: row {row_number}, column {header[len(cells)]}: missing "
                                     f"({len(cells)} fields, the header has {len(header)}; a placeholder row "
                                     "keeps every field and leaves the value empty)")
            if len(cells) > len(header):
                raise SpringOptError(f"{source}: row {row_number}: {len(cells)} fields, more than the header's "
                                     f"{len(header)}")
            rows.append((row_number, dict(zip(header, cells, strict=True))))
    except csv.Error as exc:
        row_number += 1
        limit = csv.field_size_limit()
        reason = (f"a field longer than {limit} characters" if "field larger" in str(exc) else str(exc))
        raise SpringOptError(f"{source}: row {row_number}: {reason}") from None
    return header, rows


def _parts(folder, name, columns, kind, skipped, counter) -> dict:
    """part -> record (None for a skipped placeholder row) from one CSV table."""
    text, source = _open_text(folder, name)
    header, rows = _rows(text, source)
    for column in (*TEXT_COLUMNS, *columns):
        if column not in header:
            raise SpringOptError(f"{source}: missing column '{column}'")
    out = {}
    for row_number, row in rows:  # row 1 is the header
        part = (row["Product_Number"] or "").strip()
        if not part:
            raise SpringOptError(f"{source}: row {row_number}, column Product_Number: empty part number")
        if part in out:
            raise SpringOptError(f"{source}: row {row_number}, column Product_Number: '{part}' listed twice")
        values, placeholder = {}, False
        for column, (field_name, rule) in columns.items():
            value = _number(row.get(column), rule, f"{source}: row {row_number}, column {column}")
            if value is None and rule != "opt":  # a required value (0 allowed for "nonneg") missing
                placeholder = True
            if value is not None and column in COLUMN_RANGES[name]:
                COLUMN_RANGES[name][column].check(value, f"{source}: row {row_number}, column {column}")
            values[field_name] = value
        if placeholder:
            skipped[counter] += 1
            out[part] = None
            continue
        out[part] = kind(part=part, description=(row["Description"] or "").strip(), **values)
    return out


def _number(text, rule: str, where: str) -> float | None:
    """The value of one cell; None for an empty, NaN or zero (placeholder or unknown) value."""
    text = (text or "").strip()
    if text == "":
        return None
    try:
        value = float(text)
    except ValueError:
        raise SpringOptError(f"{where}: not a number: {text!r}") from None
    if math.isnan(value) or (math.isinf(value) and rule == "opt"):  # e.g. a price listed as Inf
        return None
    if math.isinf(value):
        raise SpringOptError(f"{where}: must be finite, got {text}")
    if value < 0:
        raise SpringOptError(f"{where}: must not be negative, got {text}")
    if rule == "eff" and value > 1:
        raise SpringOptError(f"{where}: an efficiency must lie in (0, 1], got {text}")
    if value == 0 and rule != "nonneg":
        return None
    return value


def _pairs(folder, motors: dict, gears: dict, skipped: dict) -> list:
    """(motor, gearhead) pairs of combos.txt whose parts both have data."""
    text, source = _open_text(folder, "combos.txt")
    pairs, seen = [], set()
    for row_number, line in enumerate(text.splitlines(), start=1):
        parts = [p.strip() for p in line.split(";")]
        if not any(parts):
            continue
        for column, part in enumerate(parts, start=1):
            known = motors if column == 1 else gears
            if part not in known:
                what = "motor" if column == 1 else "gearhead"
                raise SpringOptError(f"{source}: row {row_number}, column {column}: unknown {what} '{part}'"
                                     f" (not in {'motors' if column == 1 else 'gears'}.csv)")
        motor = parts[0]
        for gear in parts[1:]:
            if motors[motor] is None or gears[gear] is None:
                skipped["pairs"] += 1
            elif (motor, gear) not in seen:
                seen.add((motor, gear))
                pairs.append((motor, gear))
    return pairs
