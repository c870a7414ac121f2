"""Argument checks shared by the trusted models: bad input raises ValueError naming the quantity (E2)."""
from __future__ import annotations

import math


def finite(value: object, what: str) -> float:
    """A finite real number as float, or ValueError naming the offending quantity (bools are not numbers)."""
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        raise ValueError(f"{what} must be a number, got {type(value).__name__}")
    value = float(value)
    if not math.isfinite(value):
        raise ValueError(f"{what} must be finite, got {value}")
    return value


def non_negative(value: object, what: str) -> float:
    value = finite(value, what)
    if value < 0:
        raise ValueError(f"{what} must be >= 0, got {value}")
    return value


def positive(value: object, what: str) -> float:
    value = finite(value, what)
    if value <= 0:
        raise ValueError(f"{what} must be > 0, got {value}")
    return value
