"""models.checks: the shared argument checks refuse exactly what they promise (non-numbers, bools, NaN and
infinities, negatives, zero where a positive is needed) with a message naming the quantity and the rule broken,
and pass every good value through as a float."""
from __future__ import annotations

import math

import pytest

from models.checks import finite, non_negative, positive

CHECKS = [finite, non_negative, positive]


@pytest.mark.parametrize("check", CHECKS)
@pytest.mark.parametrize("bad, type_name", [("1.0", "str"), (None, "NoneType"), (True, "bool"), (False, "bool"),
                                            ([1.0], "list")])
def test_a_non_number_is_refused_naming_the_quantity_and_its_type(check, bad, type_name):
    """Strings, None, lists and bools (which Python counts as ints) are not numbers: refused, message names the
    quantity, says a number was needed and which type came instead."""
    with pytest.raises(ValueError, match=rf"^speed \(m/s\) must be a number, got {type_name}$"):
        check(bad, "speed (m/s)")


@pytest.mark.parametrize("check", CHECKS)
@pytest.mark.parametrize("bad, shown", [(math.nan, "nan"), (math.inf, "inf"), (-math.inf, "-inf")])
def test_a_non_finite_number_is_refused_naming_the_quantity(check, bad, shown):
    """NaN and both infinities are refused as "must be finite" naming the quantity and the value, before any sign
    rule could let +inf through a ">= 0" or "> 0" test."""
    with pytest.raises(ValueError, match=rf"^reach \(m\) must be finite, got {shown}$"):
        check(bad, "reach (m)")


@pytest.mark.parametrize("check", CHECKS)
@pytest.mark.parametrize("good", [1, 0.25, 7, 1e300])
def test_a_good_value_comes_back_as_that_float(check, good):
    """A positive int or float passes every check and comes back as a float equal to it (ints are converted)."""
    out = check(good, "x")
    assert type(out) is float and out == good


def test_finite_accepts_zero_and_negatives():
    """finite() has no sign rule: 0, -0.0 and negatives are returned unchanged."""
    assert finite(0, "x") == 0.0 and type(finite(0, "x")) is float
    assert finite(-3, "x") == -3.0
    assert finite(-0.5, "x") == -0.5


def test_non_negative_boundary_is_zero_inclusive():
    """0 is allowed for a ">= 0" quantity (a zero latency, a zero margin); the smallest negative is not, and the
    message names the quantity, the rule and the value."""
    assert non_negative(0, "latency (s)") == 0.0
    assert type(non_negative(0, "latency (s)")) is float
    assert non_negative(0.5, "latency (s)") == 0.5
    assert non_negative(1e-300, "latency (s)") == 1e-300
    with pytest.raises(ValueError, match=r"^latency \(s\) must be >= 0, got -1e-300$"):
        non_negative(-1e-300, "latency (s)")
    with pytest.raises(ValueError, match=r"^latency \(s\) must be >= 0, got -1.0$"):
        non_negative(-1, "latency (s)")


def test_positive_boundary_excludes_zero():
    """0 is refused for a "> 0" quantity (a zero resolution or speed would divide by zero later); the smallest
    positive and values below 1 are allowed; the message names the quantity, the rule and the value."""
    assert positive(1e-300, "resolution (m)") == 1e-300
    assert positive(0.5, "resolution (m)") == 0.5
    with pytest.raises(ValueError, match=r"^resolution \(m\) must be > 0, got 0.0$"):
        positive(0, "resolution (m)")
    with pytest.raises(ValueError, match=r"^resolution \(m\) must be > 0, got -2.5$"):
        positive(-2.5, "resolution (m)")
