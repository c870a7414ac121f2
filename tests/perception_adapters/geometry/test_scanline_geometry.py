"""Seed 003 geometry against the seed's own numbers: the Fig. 7 table and the §6.5 quantization statements."""
import math

import pytest

from perception_adapters.geometry import scanline_geometry as sg

# Seed 003 Fig. 7 (h_c = 100 cm, theta_c = 45 deg, horizontal field 34 deg): theta, f_k, g_k, d_k per scan line.
FIG7_THETA = (37.0, 43.0, 49.5, 54.5, 59.0)
FIG7_F = (125.2, 136.7, 154.6, 172.2, 194.2)
FIG7_G = (75.3, 93.3, 117.1, 140.2, 166.4)
FIG7_D = (76.6, 83.6, 94.2, 105.3, 118.7)
H_C, THETA_C, FIELD = 100.0, 45.0, 34.0


@pytest.mark.parametrize("k", range(5))
def test_fig7_ground_distance_and_width(k):
    line = sg.scanline_footprint(H_C, FIG7_THETA[k], FIELD)
    assert line.g_k == pytest.approx(FIG7_G[k], abs=0.1)   # the table is printed to 0.1 cm
    assert line.d_k == pytest.approx(FIG7_D[k], abs=0.1)


@pytest.mark.parametrize("k", [0, 1, 3, 4])
def test_fig7_range(k):
    assert sg.scanline_footprint(H_C, FIG7_THETA[k], FIELD).f_k == pytest.approx(FIG7_F[k], abs=0.1)


def test_fig7_line3_range_follows_its_own_g_and_d_not_the_printed_f():
    # The printed f_3 = 154.6 cm disagrees with the same column's g_3 and d_3: both give f_3 = 154.0 cm
    # (sqrt(g^2 + h_c^2) and d / (2 tan 17 deg)), and so does eq. 6 at 49.5 deg. We follow the equations.
    f3_from_g = math.hypot(FIG7_G[2], H_C)
    f3_from_d = FIG7_D[2] / (2 * math.tan(math.radians(FIELD / 2)))
    f3 = sg.scanline_footprint(H_C, FIG7_THETA[2], FIELD).f_k
    assert f3 == pytest.approx(f3_from_g, abs=0.1)
    assert f3 == pytest.approx(f3_from_d, abs=0.2)
    assert abs(f3 - FIG7_F[2]) > 0.5


def test_optical_axis_range_eq6():
    assert sg.ground_range(H_C, THETA_C) == pytest.approx(100 * math.sqrt(2))


@pytest.mark.parametrize("k", range(5))
def test_flat_ground_has_zero_height_eq9(k):
    f = FIG7_F[k] if k != 2 else 154.0
    assert sg.height_above_ground(H_C, f, FIG7_THETA[k]) == pytest.approx(0.0, abs=0.1)


def test_point_above_ground_eq7_to_9():
    # A box top 20 cm high, 100 cm ahead: seen on the line at theta = atan(100 / 80) = 51.34 deg, f = 128.06 cm.
    theta = math.degrees(math.atan2(100, 80))
    f = math.hypot(100, 80)
    assert sg.ground_distance(f, theta) == pytest.approx(100.0)
    assert sg.drop_below_head(f, theta) == pytest.approx(80.0)
    assert sg.height_above_ground(H_C, f, theta) == pytest.approx(20.0)


def test_scanline_angle_and_row_offset_are_inverse():
    c = 200.0
    for theta in FIG7_THETA:
        v = sg.scanline_row_offset(theta, THETA_C, c)
        assert sg.scanline_angle_deg(THETA_C, v, c) == pytest.approx(theta)
    assert sg.scanline_row_offset(THETA_C + 45.0, THETA_C, c) == pytest.approx(c)   # tan 45 deg = 1


def test_eq1_to_5_worked_values():
    # c = 200 px, w = 15 cm, i = 30, j = 10: s = 20, x = 20, f = 150 cm, p = 15 cm, alpha = atan(0.1).
    s = sg.parallax(30, 10)
    x = sg.mean_position(30, 10)
    assert (s, x) == (20, 20)
    assert sg.perpendicular_distance(s, 200, 15) == pytest.approx(150.0)
    assert sg.lateral_distance(x, s, 15) == pytest.approx(15.0)
    assert sg.direction_deg(x, 200) == pytest.approx(5.710593, abs=1e-6)
    # p = f x / c (eq. 2, first form) agrees
    assert sg.lateral_distance(x, s, 15) == pytest.approx(150.0 * x / 200)


def test_line_constant_off_axis():
    # a scan line 3 units off a 4-unit lens distance lies 5 units from the lens
    assert sg.line_constant(4.0, 3.0) == pytest.approx(5.0)


def test_behind_limit_fig4():
    # A measured 120 cm ahead; a lower line at 45 deg reaches the vertical under A at 120 / sin 45 deg.
    assert sg.behind_limit(120.0, 45.0) == pytest.approx(120.0 * math.sqrt(2))


def test_direction_quantization_eq10():
    # Seed 003 §6.1/6.2: lens covering about 74 deg, 256 pixels across
    assert sg.direction_quantization_deg(74.0, 256) == pytest.approx(0.2890625)


@pytest.mark.parametrize("c_px", [
    256 / 2 / math.tan(math.radians(37.0)),   # c from the 74 deg lens field over 256 pixels
    4.8 / 8.8 * 256,                          # c from the 4.8 mm lens on a 2/3 in. (8.8 mm wide) CCD, 256 pixels
])
def test_distance_quantization_eq11_within_seed_10_percent_at_2m(c_px):
    # §6.5: "The maximum error of the system was within +-10% when measuring an object at a distance of 2 m"
    # with the cameras 15 cm apart.
    m = sg.distance_quantization(200.0, c_px, 15.0)
    assert m / 200.0 <= 0.10
    # eq. 11 is the step of eq. 1 for one parallax step: f(s) - f(s + 1) at the parallax that gives 2 m
    s = c_px * 15.0 / 200.0
    step = c_px * 15.0 / s - c_px * 15.0 / (s + 1)
    assert m == pytest.approx(step, rel=1 / s + 1e-9)


def test_distance_quantization_grows_with_distance():
    assert sg.distance_quantization(200.0, 170.0, 15.0) == pytest.approx(4 * sg.distance_quantization(100.0, 170.0, 15.0))


def test_camera_constant_from_field():
    assert sg.camera_constant_from_field(90.0, 256) == pytest.approx(128.0)


@pytest.mark.parametrize("call", [
    lambda: sg.perpendicular_distance(0, 200, 15),
    lambda: sg.perpendicular_distance(-1, 200, 15),
    lambda: sg.perpendicular_distance(1, 200, float("nan")),
    lambda: sg.ground_range(100, 90),
    lambda: sg.ground_range(-1, 45),
    lambda: sg.direction_quantization_deg(74, 0),
    lambda: sg.distance_quantization(200, 0, 15),
])
def test_bad_inputs_raise(call):
    with pytest.raises(ValueError):
        call()
