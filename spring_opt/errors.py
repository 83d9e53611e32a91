"""The one exception type users see: bad input, said in one line; and the number check most inputs share."""

import math
import numbers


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
