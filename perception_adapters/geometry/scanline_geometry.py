"""Scan-line stereo geometry of a camera pair tilted down at a road or floor (seed 003, eq. 1-11).

Standard library only. Angles are in degrees at the interface (the seed's Fig. 7 speaks degrees), lengths in any one
unit (the seed uses cm; the adapters use m).

* Eq. 1-5 (§3.2): on one scan line, left pixel i and right pixel j (columns from the principal point) give parallax
  s = i - j, mean position x = (i + j) / 2, perpendicular distance f = c w / s, lateral distance p = x w / s and
  direction alpha = atan(x / c). For a scan line off the optical axis the line lies at distance
  c_k = sqrt(c^2 + v^2) from the lens (v its row offset), and eq. 1-3 hold in that line's epipolar plane with c_k.
* Eq. 6-9 (§4.1): the head at height h_c, optical axis at theta_c from the vertical. A scan line's plane is at
  theta from the vertical; the flat ground lies at f = h_c / cos(theta) along it (eq. 6 for theta = theta_c); a point
  measured at distance f lies g = f sin(theta) ahead (eq. 7), h_p = f cos(theta) below the head (eq. 8), and
  h_g = h_c - h_p above the ground (eq. 9).
* Eq. 10-11 (§6.5): quantization errors K = beta / n in direction and M = f^2 / (c w) in distance.
"""
from __future__ import annotations

import math
from dataclasses import dataclass


def _positive(name: str, value: float) -> None:
    if not (isinstance(value, (int, float)) and math.isfinite(value) and value > 0):
        raise ValueError(f"{name} must be a finite number > 0, got {value!r}")


# --- eq. 1-5: one scan line ----------------------------------------------------------------------------------------

def parallax(i: float, j: float) -> float:
    """Eq. 5: s = i - j."""
    return i - j


def mean_position(i: float, j: float) -> float:
    """Eq. 4: x = (i + j) / 2."""
    return (i + j) / 2


def perpendicular_distance(s: float, c: float, w: float) -> float:
    """Eq. 1: f = c w / s (ValueError for s <= 0: no finite distance)."""
    _positive("camera constant c", c)
    _positive("camera distance w", w)
    if not s > 0:
        raise ValueError(f"parallax must be > 0, got {s!r}")
    return c * w / s


def lateral_distance(x: float, s: float, w: float) -> float:
    """Eq. 2: p = f x / c = x w / s."""
    _positive("camera distance w", w)
    if not s > 0:
        raise ValueError(f"parallax must be > 0, got {s!r}")
    return x * w / s


def direction_deg(x: float, c: float) -> float:
    """Eq. 3: alpha = atan(x / c), in degrees."""
    _positive("camera constant c", c)
    return math.degrees(math.atan(x / c))


def line_constant(c: float, row_offset: float) -> float:
    """c_k = sqrt(c^2 + v^2): the distance from the lens to a scan line v pixels off the principal point; eq. 1-3
    hold with c_k in that scan line's epipolar plane (c_k = c on the optical axis)."""
    _positive("camera constant c", c)
    return math.hypot(c, row_offset)


# --- eq. 6-9: the tilted head --------------------------------------------------------------------------------------

def scanline_angle_deg(theta_c_deg: float, row_offset: float, c: float) -> float:
    """Angle from the vertical of the plane of a scan line ``row_offset`` pixels above (towards the horizon, > 0) or
    below (< 0) the optical axis: theta = theta_c + atan(v / c) (§4.1, "calculated from the angle covered by the
    lens")."""
    _positive("camera constant c", c)
    return theta_c_deg + math.degrees(math.atan(row_offset / c))


def scanline_row_offset(theta_deg: float, theta_c_deg: float, c: float) -> float:
    """Inverse of :func:`scanline_angle_deg`: the row offset whose scan-line plane is at ``theta_deg``."""
    _positive("camera constant c", c)
    return c * math.tan(math.radians(theta_deg - theta_c_deg))


def ground_range(h_c: float, theta_deg: float) -> float:
    """Eq. 6 for any scan line: the flat ground lies at f = h_c / cos(theta) along it (ValueError when the line
    never meets the ground, theta >= 90 deg)."""
    _positive("camera height h_c", h_c)
    if not 0 <= theta_deg < 90:
        raise ValueError(f"a scan line meets the ground only for 0 <= theta < 90 deg, got {theta_deg!r}")
    return h_c / math.cos(math.radians(theta_deg))


def ground_distance(f: float, theta_deg: float) -> float:
    """Eq. 7: g = f sin(theta), the distance ahead of the head."""
    return f * math.sin(math.radians(theta_deg))


def drop_below_head(f: float, theta_deg: float) -> float:
    """Eq. 8: h_p = f cos(theta)."""
    return f * math.cos(math.radians(theta_deg))


def height_above_ground(h_c: float, f: float, theta_deg: float) -> float:
    """Eq. 9: h_g = h_c - h_p (> 0 above the ground, < 0 a hole)."""
    return h_c - drop_below_head(f, theta_deg)


def field_width(f: float, horizontal_field_deg: float) -> float:
    """Width covered by a horizontal field of ``horizontal_field_deg`` at perpendicular distance f (Fig. 7, d_k)."""
    if not 0 < horizontal_field_deg < 180:
        raise ValueError("horizontal field must be between 0 and 180 deg")
    return 2 * f * math.tan(math.radians(horizontal_field_deg / 2))


@dataclass(frozen=True)
class ScanLineFootprint:
    """Where one scan line meets the flat ground (one column of the seed's Fig. 7)."""

    theta_deg: float
    f_k: float   # eq. 6: distance along the scan line's plane to the ground
    g_k: float   # eq. 7: distance ahead
    d_k: float   # width of the horizontal field at f_k


def scanline_footprint(h_c: float, theta_deg: float, horizontal_field_deg: float) -> ScanLineFootprint:
    f_k = ground_range(h_c, theta_deg)
    return ScanLineFootprint(theta_deg, f_k, ground_distance(f_k, theta_deg), field_width(f_k, horizontal_field_deg))


# --- §4.2: which measurements to keep --------------------------------------------------------------------------------

def behind_limit(g_upper: float, theta_deg: float) -> float:
    """§4.2, Fig. 4: a point A measured g_upper ahead on a higher scan line hides everything below it, so a lower scan
    line at theta can measure at most f_b = g_upper / sin(theta) before reaching the vertical under A; a measurement
    f_y > f_b is behind A's support (lifted object, hole or error) and is ignored."""
    s = math.sin(math.radians(theta_deg))
    if not s > 0:
        raise ValueError("theta must be > 0 for a forward-looking scan line")
    return g_upper / s


# --- eq. 10-11: quantization ---------------------------------------------------------------------------------------

def direction_quantization_deg(field_of_view_deg: float, resolution: int) -> float:
    """Eq. 10: K = beta / n."""
    _positive("angle of view beta", field_of_view_deg)
    if not (isinstance(resolution, int) and resolution > 0):
        raise ValueError("resolution n must be a positive integer")
    return field_of_view_deg / resolution


def distance_quantization(f: float, c: float, w: float) -> float:
    """Eq. 11: M = f^2 / (c w), the change of f for one step of parallax at distance f."""
    _positive("distance f", f)
    _positive("camera constant c", c)
    _positive("camera distance w", w)
    return f * f / (c * w)


def camera_constant_from_field(field_of_view_deg: float, resolution: int) -> float:
    """c in pixels for a lens covering ``field_of_view_deg`` over ``resolution`` pixels: c = (n / 2) / tan(beta / 2)."""
    if not 0 < field_of_view_deg < 180:
        raise ValueError("angle of view must be between 0 and 180 deg")
    if not (isinstance(resolution, int) and resolution > 0):
        raise ValueError("resolution n must be a positive integer")
    return (resolution / 2) / math.tan(math.radians(field_of_view_deg / 2))
