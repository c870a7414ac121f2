"""ISO 13855 minimum distances (Z1; seed 001 §2.1 eq. 1-3), against numbers worked by hand."""
from __future__ import annotations

import math

import pytest

from models.iso13855 import (c_intrusion_mm, minimum_distance_horizontal, minimum_distance_normal,
                             minimum_distance_seed001, total_response_time_s)


def test_intrusion_supplement():
    assert c_intrusion_mm(14) == 0.0          # 8 x (14 - 14)
    assert c_intrusion_mm(30) == 128.0        # 8 x 16
    assert c_intrusion_mm(40) == 208.0        # 8 x 26
    assert c_intrusion_mm(10) == 0.0          # below 14 mm: never negative


@pytest.mark.parametrize("T, d, expected", [
    (0.32, 14, 512.0),   # 2000 x 0.32 = 640 > 500, so 1600 x 0.32 = 512 (>= 500 kept)
    (0.165, 14, 330.0),  # 2000 x 0.165 = 330 <= 500: stays
    (0.30, 14, 500.0),   # 600 > 500 -> 1600 x 0.3 = 480 < 500 -> 500
    (0.04, 14, 100.0),   # 80 -> at least 100
    (0.2, 30, 500.0),    # 400 + 128 = 528 > 500 -> 1600 x 0.2 + 128 = 448 < 500 -> 500
])
def test_normal_approach_two_step_rule(T, d, expected):
    assert minimum_distance_normal(T, d) == pytest.approx(expected)


def test_normal_approach_second_step_above_floor():
    # T = 0.5 s, d = 40 mm: 1000 + 208 = 1208 > 500 -> 800 + 208 = 1008 mm.
    assert minimum_distance_normal(0.5, 40) == pytest.approx(1008.0)


def test_horizontal_approach():
    assert minimum_distance_horizontal(0.5, 0) == pytest.approx(2000.0)     # 800 + 1200
    assert minimum_distance_horizontal(0.5, 500) == pytest.approx(1800.0)   # 800 + (1200 - 200)
    assert minimum_distance_horizontal(0.5, 1000) == pytest.approx(1650.0)  # 1200 - 400 = 800 < 850 -> 850
    assert minimum_distance_horizontal(0.5, 875) == pytest.approx(1650.0)   # 1200 - 350 = 850 exactly


def test_design_worked_timeline_figures():
    # DESIGN §7: ΣT = 0.2 + 0.01 + 0.05 + 0.01 + 0.3 + 0.1 = 0.67 s.
    total = total_response_time_s(ttl_s=0.2, skew_s=0.01, max_cycle_s=0.05, output_latency_s=0.01,
                                  stopping_time_s=0.3, perception_delay_s=0.1)
    assert total == pytest.approx(0.67, abs=1e-12)
    # S = 1600 x 0.67 + 1200 + 540 + 100 + 50 = 1072 + 1890 = 2962 mm, so the 3.2 m danger radius is accepted.
    s = minimum_distance_seed001(1600, [0.2, 0.01, 0.05, 0.01, 0.3, 0.1], 1200, 540, 100, 50)
    assert s == pytest.approx(2962.0, abs=1e-9)
    assert s < 3200.0
    # With C from eq. 1 at H = 0 and the horizontal formula: the same K x T + C part (1072 + 1200).
    assert minimum_distance_horizontal(total, 0) + 540 + 100 + 50 == pytest.approx(2962.0)


@pytest.mark.parametrize("call, message", [
    (lambda: c_intrusion_mm(41), "<= 40"),
    (lambda: c_intrusion_mm(0), "detection capability"),
    (lambda: c_intrusion_mm(math.nan), "finite"),
    (lambda: minimum_distance_normal(-0.1, 14), "response time"),
    (lambda: minimum_distance_normal(math.inf, 14), "finite"),
    (lambda: minimum_distance_normal(0.1, 50), "<= 40"),
    (lambda: minimum_distance_horizontal(0.1, -1), r"\[0, 1000"),
    (lambda: minimum_distance_horizontal(0.1, 1001), r"\[0, 1000"),
    (lambda: minimum_distance_horizontal(-0.1, 0), "response time"),
    (lambda: minimum_distance_horizontal(0.1, "0"), "number"),
    (lambda: total_response_time_s(0, 0.01, 0.05, 0.01, 0.3, 0.1), "TTL"),
    (lambda: total_response_time_s(0.2, 0.01, 0.0, 0.01, 0.3, 0.1), "max cycle"),
    (lambda: total_response_time_s(0.2, -0.01, 0.05, 0.01, 0.3, 0.1), "skew"),
    (lambda: total_response_time_s(0.2, 0.01, 0.05, 0.01, math.nan, 0.1), "stopping time"),
    (lambda: minimum_distance_seed001(0, [0.1], 1200, 0, 0, 0), "approach speed"),
    (lambda: minimum_distance_seed001(1600, [], 1200, 0, 0, 0), "at least one"),
    (lambda: minimum_distance_seed001(1600, [0.1, -0.1], 1200, 0, 0, 0), "T2"),
    (lambda: minimum_distance_seed001(1600, 0.1, 1200, 0, 0, 0), "sequence"),
    (lambda: minimum_distance_seed001(1600, [0.1], -1, 0, 0, 0), "supplement C"),
    (lambda: minimum_distance_seed001(1600, [0.1], 1200, -540, 0, 0), "S_R"),
])
def test_bad_input_raises(call, message):
    with pytest.raises(ValueError, match=message):
        call()
