"""models.iso13855: the 500 mm switch of the two-step K rule, and refusals that start with the offending quantity."""
from __future__ import annotations

import math
import re

import pytest

from models.iso13855 import (c_intrusion_mm, minimum_distance_horizontal, minimum_distance_normal,
                             minimum_distance_seed001, total_response_time_s)


def _starts_with(field: str) -> str:
    return "^" + re.escape(field) + " must be "


@pytest.mark.parametrize("T, d, expected", [
    (0.2502, 14, 500.0),   # 2000 x 0.2502 = 500.4 > 500 -> 1600 x 0.2502 = 400.32 < 500 -> 500
    (0.2505, 14, 500.0),   # 501.0 > 500 -> 400.8 -> 500
    (0.1862, 30, 500.0),   # 372.4 + 128 = 500.4 > 500 -> 297.92 + 128 = 425.92 -> 500
    (0.3125, 14, 500.0),   # 625 > 500 -> 1600 x 0.3125 = 500 exactly
    (0.25, 14, 500.0),     # 2000 x 0.25 = 500: not above 500, stays 500
    (0.2495, 14, 499.0),   # 499 <= 500: the first step stands
])
def test_normal_approach_just_above_500_mm_switches_to_the_walking_speed(T, d, expected):
    """S = 2000 T + C only while it is at most 500 mm; any S above 500 mm, even by 0.4 mm, takes the K = 1600 step
    (and its 500 mm floor), so just past the switch S is 500 mm, never the first-step value."""
    assert minimum_distance_normal(T, d) == pytest.approx(expected, abs=1e-9)


@pytest.mark.parametrize("bad", [-0.1, math.nan, "0.1"])
def test_normal_approach_refuses_a_bad_response_time_naming_it(bad):
    """A negative, NaN or non-numeric T is refused, the message starting with "response time T (s)"."""
    with pytest.raises(ValueError, match=_starts_with("response time T (s)")):
        minimum_distance_normal(bad, 14)


@pytest.mark.parametrize("bad", [-0.1, math.inf, None])
def test_horizontal_approach_refuses_a_bad_response_time_naming_it(bad):
    """A negative, infinite or missing T is refused, the message starting with "response time T (s)"."""
    with pytest.raises(ValueError, match=_starts_with("response time T (s)")):
        minimum_distance_horizontal(bad, 0)


@pytest.mark.parametrize("bad", [math.nan, math.inf, "0", True])
def test_horizontal_approach_refuses_a_non_number_height_naming_it(bad):
    """A NaN, infinite, string or boolean detection height is refused, the message starting with its name."""
    with pytest.raises(ValueError, match=_starts_with("detection height H (mm)")):
        minimum_distance_horizontal(0.5, bad)


@pytest.mark.parametrize("bad", [0, -14, math.nan])
def test_intrusion_supplement_refuses_a_bad_detection_capability_naming_it(bad):
    """A zero, negative or NaN resolution d is refused, the message starting with "detection capability d (mm)"."""
    with pytest.raises(ValueError, match=_starts_with("detection capability d (mm)")):
        c_intrusion_mm(bad)


# DESIGN §7's response-time terms (sum 0.67 s) and seed 001 eq. 3's figures (K = 1600, C = 1200, 540, 100, 50 mm).
TIMELINE = dict(ttl_s=0.2, skew_s=0.01, max_cycle_s=0.05, output_latency_s=0.01, stopping_time_s=0.3,
                perception_delay_s=0.1)
SEED001 = dict(K_mm_s=1600.0, times_s=[0.2, 0.01, 0.05, 0.01, 0.3, 0.1], C_mm=1200.0, S_R_mm=540.0, S_T_mm=100.0,
               S_W_mm=50.0)


@pytest.mark.parametrize("arg, bad, field", [
    ("ttl_s", 0.0, "TTL (s)"),
    ("ttl_s", math.nan, "TTL (s)"),
    ("skew_s", -0.01, "clock skew (s)"),
    ("max_cycle_s", 0.0, "max cycle (s)"),
    ("output_latency_s", -0.01, "output latency (s)"),
    ("stopping_time_s", math.inf, "machine stopping time (s)"),
    ("perception_delay_s", -0.1, "perception delay (s)"),
])
def test_total_response_time_refuses_a_bad_term_naming_it(arg, bad, field):
    """Each term of the response-time sum is refused on bad input, the message starting with which term it was."""
    with pytest.raises(ValueError, match=_starts_with(field)):
        total_response_time_s(**dict(TIMELINE, **{arg: bad}))


@pytest.mark.parametrize("arg, bad, field", [
    ("K_mm_s", 0.0, "approach speed K (mm/s)"),
    ("C_mm", -1.0, "supplement C (mm)"),
    ("S_R_mm", -540.0, "robot reach S_R (mm)"),
    ("S_T_mm", -100.0, "tool length S_T (mm)"),
    ("S_W_mm", math.nan, "working part length S_W (mm)"),
    ("times_s", [0.2, -0.01], "response time T2 (s)"),
])
def test_seed001_distance_refuses_a_bad_quantity_naming_it(arg, bad, field):
    """Each quantity of eq. 3 is refused on bad input, the message starting with its name (and symbol)."""
    with pytest.raises(ValueError, match=_starts_with(field)):
        minimum_distance_seed001(**dict(SEED001, **{arg: bad}))


@pytest.mark.parametrize("bad, message", [
    ("0.67", "^response times must be a sequence of numbers$"),      # a string is not a list of times
    (0.67, "^response times must be a sequence of numbers$"),        # nor is a single number
    ([], "^at least one response time is needed$"),
])
def test_seed001_distance_refuses_a_bad_list_of_times_saying_what_is_wrong(bad, message):
    """A string, a bare number or an empty list of response times is refused with a message saying so."""
    with pytest.raises(ValueError, match=message):
        minimum_distance_seed001(**dict(SEED001, times_s=bad))


def test_valid_figures_still_give_the_worked_distance():
    """The baseline for the refusals: 0.67 s, and S = 1600 x 0.67 + 1200 + 540 + 100 + 50 = 2962 mm."""
    assert total_response_time_s(**TIMELINE) == pytest.approx(0.67, abs=1e-12)
    assert minimum_distance_seed001(**SEED001) == pytest.approx(2962.0, abs=1e-9)
