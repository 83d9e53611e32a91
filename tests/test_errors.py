"""errors.check_number, the one finite/positive number check, and the checks that call it: each says
what the value must be, with the value and its unit, in one line."""

import math

import pytest

import spring_opt as so
from spring_opt.closed_loop.simulate import Sensors
from spring_opt.errors import check_number
from spring_opt.optimise.case import Bounds
from spring_opt.optimise.design import validated_fixed


@pytest.mark.parametrize("args, kwargs, message", [
    (("x", "q"), {}, "q must be a number, got 'x'"),
    ((True, "q"), {}, "q must be a number, got True"),
    ((math.nan, "q"), {}, "q must be finite, got nan"),
    ((0.0, "q", "positive"), {"unit": "Hz"}, "q must be positive and finite, got 0 Hz"),
    ((-1.5, "q", "nonneg"), {}, "q must not be negative or infinite, got -1.5"),
    ((math.inf, "q", "nonneg"), {}, "q must not be negative or infinite, got inf"),
    ((-math.inf, "q", "nonneg"), {"allow_inf": True}, "q must be a non-negative number, got -inf"),
    ((math.nan, "q", "positive"), {"allow_inf": True}, "q must be a positive number, got nan"),
    ((math.nan, "q"), {"allow_inf": True}, "q must be a number, not NaN, got nan"),
])
def test_check_number_says_what_the_value_must_be(args, kwargs, message):
    with pytest.raises(so.SpringOptError) as info:
        check_number(*args, **kwargs)
    assert str(info.value) == message  # exact: the message is the contract


def test_check_number_returns_the_value_as_a_float():
    assert check_number(3, "q", "positive") == 3.0 and type(check_number(3, "q")) is float  # exact: a conversion
    assert check_number(math.inf, "q", "positive", allow_inf=True) == math.inf  # exact: inf allowed, kept
    assert check_number(0, "q", "nonneg") == 0.0  # exact: 0 is not negative


@pytest.mark.parametrize("make, message", [
    (lambda: so.Design("pea", k_p=-1.0, theta_nl_rad=0.0), "k_p must not be negative or infinite, got -1 N·m/rad"),
    (lambda: so.Design("pea", k_p=math.inf, theta_nl_rad=0.0), "k_p must not be negative or infinite, got inf N·m/rad"),
    (lambda: so.Design("sea", k_s=-2.0), "k_s must be a non-negative number, got -2 N·m/rad"),
    (lambda: so.Design("sea", k_s=math.nan), "k_s must be a non-negative number, got nan N·m/rad"),
    (lambda: so.Design("sea", k_s="2"), "k_s must be a number, got '2'"),
    (lambda: so.Design("sea", k_s=0.0), "k_s must be positive (k_s = 0 disconnects the link)"),
    (lambda: so.Design("pea", k_p=1.0, theta_nl_rad=math.nan), "theta_nl must be finite, got nan"),
    (lambda: Sensors(sampling_hz=0.0), "sampling rate must be positive and finite, got 0 Hz"),
    (lambda: Sensors(sampling_hz=2000.0, velocity_filter_s=-1e-3),
     "velocity filter time constant must not be negative or infinite, got -0.001 s"),
    (lambda: validated_fixed({"k_p": math.inf}), "a fixed k_p must not be negative or infinite, got inf"),
    (lambda: validated_fixed({"theta_nl_rad": "1"}), "a fixed theta_nl_rad must be a number, got '1'"),
    (lambda: validated_fixed({"k_s": 0.0}), "a fixed k_s must be positive and finite, got 0"),
    (lambda: Bounds(k_s=(1.0, math.nan)), "bounds of k_s must be finite, got nan"),
    (lambda: Bounds(k_p=(-1.0, 10.0)), "k_p bounds must not be negative or infinite, got -1"),
    (lambda: Bounds(gear_ratio=(0.0, 10.0)), "gear ratio bounds must be positive and finite, got 0"),
], ids=["kp-negative", "kp-inf", "ks-negative", "ks-nan", "ks-text", "ks-zero", "theta-nan", "rate-zero",
        "filter-negative", "fixed-kp-inf", "fixed-theta-text", "fixed-ks-zero", "bounds-nan", "bounds-kp-negative",
        "bounds-gear-zero"])
def test_the_checks_that_call_it(make, message):
    with pytest.raises(so.SpringOptError) as info:
        make()
    assert str(info.value) == message  # exact: the message is the contract


def test_a_rigid_series_link_and_a_fixed_value_pass():
    assert so.Design("pea", k_p=2.0, theta_nl_rad=0.1).k_s == math.inf  # exact: k_s = inf is allowed (no spring)
    assert validated_fixed({"k_p": 0, "theta_nl_rad": None}) == {"k_p": 0}  # exact: values kept as given, None dropped
