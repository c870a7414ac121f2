"""Seed 003 scan-line geometry: the edges of its input checks, the messages naming the bad input, and the values
the Fig. 7 and §6.5 tests leave undetermined (a 90 deg lens, unit factors)."""
import math
import re

import pytest

from perception_adapters.geometry import scanline_geometry as sg


def test_lengths_below_one_unit_are_valid_the_adapters_work_in_metres():
    """The camera distance w = 0.15 m (the seed's 15 cm in metres) is a valid length: eq. 1 gives f = c w / s."""
    assert sg.perpendicular_distance(20, 200, 0.15) == pytest.approx(1.5)
    assert sg.lateral_distance(20, 20, 0.15) == pytest.approx(0.15)
    assert sg.distance_quantization(0.5, 200, 0.15) == pytest.approx(0.25 / 30)


def test_subpixel_parallax_is_a_measurement():
    """A parallax of half a pixel (a far point, sub-pixel matching) gives eq. 1 and 2 values, not an error."""
    assert sg.perpendicular_distance(0.5, 200, 15) == pytest.approx(6000.0)
    assert sg.lateral_distance(1.0, 0.5, 15) == pytest.approx(30.0)


@pytest.mark.parametrize("call", [
    lambda: sg.perpendicular_distance(0, 200, 15),
    lambda: sg.lateral_distance(1.0, 0, 15),
    lambda: sg.lateral_distance(1.0, -2, 15),
], ids=["perpendicular", "lateral_zero", "lateral_negative"])
def test_zero_or_negative_parallax_is_refused_by_name(call):
    """s <= 0 has no finite distance (eq. 1-2): a ValueError naming the parallax, never a division by zero."""
    with pytest.raises(ValueError, match=r"^parallax must be > 0, got -?\d"):
        call()


@pytest.mark.parametrize("name, call", [
    ("camera constant c", lambda: sg.perpendicular_distance(20, 0, 15)),
    ("camera distance w", lambda: sg.perpendicular_distance(20, 200, 0)),
    ("camera distance w", lambda: sg.lateral_distance(20, 20, 0)),
    ("camera constant c", lambda: sg.direction_deg(20, 0)),
    ("camera constant c", lambda: sg.line_constant(0, 3)),
    ("camera constant c", lambda: sg.scanline_angle_deg(45, 10, 0)),
    ("camera constant c", lambda: sg.scanline_row_offset(50, 45, 0)),
    ("camera height h_c", lambda: sg.ground_range(0, 45)),
    ("angle of view beta", lambda: sg.direction_quantization_deg(0, 256)),
    ("distance f", lambda: sg.distance_quantization(0, 200, 15)),
    ("camera constant c", lambda: sg.distance_quantization(200, 0, 15)),
    ("camera distance w", lambda: sg.distance_quantization(200, 200, 0)),
])
def test_a_nonpositive_length_or_angle_is_refused_naming_the_quantity(name, call):
    """Each length/angle check names the seed's quantity and the value it got, so a caller sees which one is bad."""
    with pytest.raises(ValueError, match="^" + re.escape(name) + r" must be a finite number > 0, got 0$"):
        call()


def test_a_scan_line_straight_down_meets_the_ground_at_the_camera_height():
    """Eq. 6 at theta = 0 (and just above it) is valid: a vertical scan line meets the ground h_c below the head."""
    assert sg.ground_range(100.0, 0.0) == pytest.approx(100.0)
    assert sg.ground_range(100.0, 0.5) == pytest.approx(100.0 / math.cos(math.radians(0.5)))


@pytest.mark.parametrize("theta", [90.0, 95.0, -1.0])
def test_a_scan_line_that_never_meets_the_ground_is_refused_naming_theta(theta):
    """theta outside [0, 90) deg never meets flat ground in front: the error states the range and the angle."""
    pattern = r"^a scan line meets the ground only for 0 <= theta < 90 deg, got " + re.escape(repr(theta)) + "$"
    with pytest.raises(ValueError, match=pattern):
        sg.ground_range(100.0, theta)


def test_field_width_at_right_angle_and_narrow_field():
    """Width of a 90 deg field is 2 f; a 0.5 deg field is the small-angle arc f * 0.5 deg in radians."""
    assert sg.field_width(100.0, 90.0) == pytest.approx(200.0)
    assert sg.field_width(100.0, 0.5) == pytest.approx(100.0 * math.radians(0.5), rel=1e-5)


@pytest.mark.parametrize("field", [0.0, 180.0, -10.0, 200.0])
def test_field_width_refuses_a_field_outside_the_open_half_turn(field):
    """A horizontal field of 0 or >= 180 deg has no finite width: ValueError naming the horizontal field."""
    with pytest.raises(ValueError, match=r"^horizontal field must be between 0 and 180 deg$"):
        sg.field_width(100.0, field)


def test_footprint_records_its_scan_line_angle():
    """A footprint carries the theta it was computed for (the first column of Fig. 7)."""
    assert sg.scanline_footprint(100.0, 49.5, 34.0).theta_deg == 49.5


@pytest.mark.parametrize("theta", [0.0, -10.0])
def test_behind_limit_refuses_a_line_that_does_not_look_forward(theta):
    """§4.2 needs sin(theta) > 0; theta = 0 gives a named ValueError, not a division by zero."""
    with pytest.raises(ValueError, match=r"^theta must be > 0 for a forward-looking scan line$"):
        sg.behind_limit(120.0, theta)


def test_a_single_pixel_covers_the_whole_angle_of_view():
    """Eq. 10 at n = 1: K = beta (the smallest valid resolution)."""
    assert sg.direction_quantization_deg(74.0, 1) == pytest.approx(74.0)


@pytest.mark.parametrize("resolution", [0, -256, 2.5])
def test_resolution_must_be_a_positive_integer(resolution):
    """Eq. 10 and the lens constant need n as a positive whole number of pixels; the error says so."""
    with pytest.raises(ValueError, match=r"^resolution n must be a positive integer$"):
        sg.direction_quantization_deg(74.0, resolution)
    with pytest.raises(ValueError, match=r"^resolution n must be a positive integer$"):
        sg.camera_constant_from_field(74.0, resolution)


def test_camera_constant_of_the_seed_lens_puts_the_edge_pixel_at_half_the_field():
    """c for the 74 deg, 256 pixel lens of §6.1: eq. 3 at the edge column x = 128 gives alpha = 37 deg."""
    c = sg.camera_constant_from_field(74.0, 256)
    assert c == pytest.approx(128 / math.tan(math.radians(37.0)))
    assert sg.direction_deg(128, c) == pytest.approx(37.0)


def test_camera_constant_at_the_edges_of_its_valid_inputs():
    """A one-pixel sensor and a 0.5 deg lens are still valid: c = (n / 2) / tan(beta / 2)."""
    assert sg.camera_constant_from_field(90.0, 1) == pytest.approx(0.5)
    assert sg.camera_constant_from_field(0.5, 256) == pytest.approx(128 / math.radians(0.25), rel=1e-5)


@pytest.mark.parametrize("field", [0.0, 180.0, 190.0])
def test_camera_constant_refuses_an_angle_of_view_outside_the_open_half_turn(field):
    """0 or >= 180 deg has no finite camera constant: ValueError naming the angle of view."""
    with pytest.raises(ValueError, match=r"^angle of view must be between 0 and 180 deg$"):
        sg.camera_constant_from_field(field, 256)
