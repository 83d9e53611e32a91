"""The one exception type users see: bad input, said in one line; and the number check most inputs share."""

import math
import numbers
import os
import stat

#: Bytes a TOML input (problem file, task file, task set) may have: the largest shipped is a few kB, and
#: a task set at its cap of tasks, each with MAX_HARMONICS coefficients, stays below 100 kB.
MAX_INPUT_BYTES = 1_000_000


class SpringOptError(ValueError):
    """Invalid input (problem file, task, design or option); the message is one line for the user."""


class SolverWarning(RuntimeWarning):
    """A solve that did not report success (IPOPT's status in the message); its result is kept, and
    says so in its own status. Filter this class, not RuntimeWarning as a whole."""


#: check_number's rules: name -> (test, what the message says of a finite value, … where inf is allowed).
_RULES = {
    "finite": (lambda v: True, "must be finite", "must be a number, not NaN"),
    "positive": (lambda v: v > 0, "must be positive and finite", "must be a positive number"),
    "nonneg": (lambda v: v >= 0, "must not be negative or infinite", "must be a non-negative number"),
}


def check_table(table, where: str, path: str, allowed, required=()) -> dict:
    """``table``, the TOML table at ``path`` (e.g. "joint.hip"), when it is a table with only the
    ``allowed`` keys and every ``required`` one; else one line beginning with ``where`` that names the key."""
    if not isinstance(table, dict):
        raise SpringOptError(f"{where}: must be a table [{path}]")
    for key in table:
        if key not in allowed:
            raise SpringOptError(f"{where}: unknown key '{path}.{key}' (allowed: {', '.join(allowed)})")
    for key in required:
        if key not in table:
            raise SpringOptError(f"{where}: missing key '{path}.{key}'")
    return table


def check_number(value, name: str, rule: str = "finite", unit: str = "", allow_inf: bool = False) -> float:
    """``value`` as a float when it is a real number (not a bool), finite (or ±inf, with ``allow_inf``)
    and, by ``rule``, positive ("positive") or not negative ("nonneg"); else SpringOptError
    "NAME must be …, got VALUE [UNIT]" (``unit``, e.g. "N·m/rad", follows the value)."""
    if isinstance(value, bool) or not isinstance(value, numbers.Real):
        raise SpringOptError(f"{name} must be a number, got {value!r}")
    test, finite, infinite = _RULES[rule]
    value = float(value)
    if not ((math.isfinite(value) or (allow_inf and not math.isnan(value))) and test(value)):
        raise SpringOptError(f"{name} {infinite if allow_inf else finite}, got {value:g}" + (f" {unit}" if unit else ""))
    return value


def read_input_file(path, what: str, max_bytes: int | None = None) -> bytes:
    """The bytes of the input file ``path`` (a ``what``, e.g. "problem file", for messages), read only
    when it is a regular file: a folder, a FIFO (which would block the read until something writes to
    it), a socket or a device is refused in one line naming the file, as is a file of more than
    ``max_bytes``. Opened without blocking and checked on the open descriptor, so what is checked is
    what is read. OSError becomes "PATH: cannot read WHAT (reason)"."""

    try:
        fd = os.open(path, os.O_RDONLY | getattr(os, "O_NONBLOCK", 0) | getattr(os, "O_BINARY", 0))
    except OSError as exc:
        if os.path.isdir(path):
            raise SpringOptError(f"{path}: is a folder, not a {what}") from None
        raise SpringOptError(f"{path}: cannot read {what} ({exc.strerror or exc})") from None
    try:
        info = os.fstat(fd)
        if not stat.S_ISREG(info.st_mode):
            kind = ("a folder" if stat.S_ISDIR(info.st_mode) else "a FIFO (named pipe)" if stat.S_ISFIFO(info.st_mode)
                    else "a device" if stat.S_ISCHR(info.st_mode) or stat.S_ISBLK(info.st_mode)
                    else "a socket" if stat.S_ISSOCK(info.st_mode) else "not a regular file")
            raise SpringOptError(f"{path}: is {kind}, not a {what} (only regular files are read)")
        if max_bytes is not None and info.st_size > max_bytes:
            raise SpringOptError(f"{path}: {info.st_size / 1e6:.1f} MB, more than a {what} may have "
                                 f"({max_bytes / 1e6:g} MB; docs/inputs.md)")
        with os.fdopen(fd, "rb", closefd=True) as f:
            fd = None
            data = f.read() if max_bytes is None else f.read(max_bytes + 1)
    except OSError as exc:
        raise SpringOptError(f"{path}: cannot read {what} ({exc.strerror or exc})") from None
    finally:
        if fd is not None:
            os.close(fd)
    if max_bytes is not None and len(data) > max_bytes:  # grew while read
        raise SpringOptError(f"{path}: more than a {what} may have ({max_bytes / 1e6:g} MB; docs/inputs.md)")
    return data


def read_input_text(path, what: str, max_bytes: int | None = None, encoding: str = "utf-8-sig") -> str:
    """``read_input_file`` decoded (UTF-8, a byte-order mark dropped); other bytes are one line naming
    the file. A shipped resource that is not a plain path (importlib.resources) is read as it is."""
    if not isinstance(path, (str, bytes)) and not hasattr(path, "__fspath__"):
        data = path.read_bytes()
    else:
        data = read_input_file(path, what, max_bytes)
    try:
        return data.decode(encoding)
    except UnicodeDecodeError:
        raise SpringOptError(f"{path}: not a text file (UTF-8)") from None
