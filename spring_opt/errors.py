"""The one exception type users see: bad input, said in one line; and the number check most inputs share."""

import math
import numbers


class SpringOptError(ValueError):
    """Invalid input (problem file, task, design or option); the message is one line for the user."""


class SolverWarning(RuntimeWarning):
    """A solve that did not report success (IPOPT's status in the message); its result is kept, and
    says so in its own status. Filter this class, not RuntimeWarning as a whole."""


#: check_number's rules: name -> (test, what the message says the value must be).
_RULES = {
    "finite": (lambda v: True, "finite"),
    "positive": (lambda v: v > 0, "positive and finite"),
    "nonneg": (lambda v: v >= 0, "finite and not negative"),
}


def check_number(value, name: str, rule: str = "finite") -> float:
    """``value`` as a float when it is a real number (not a bool), finite and, by ``rule``, positive
    ("positive") or not negative ("nonneg"); else SpringOptError "NAME must be …, got VALUE"."""
    if isinstance(value, bool) or not isinstance(value, numbers.Real):
        raise SpringOptError(f"{name} must be a number, got {value!r}")
    test, what = _RULES[rule]
    value = float(value)
    if not (math.isfinite(value) and test(value)):
        raise SpringOptError(f"{name} must be {what}, got {value:g}")
    return value
