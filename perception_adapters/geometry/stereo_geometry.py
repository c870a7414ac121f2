"""Stereo triangulation for a rectified pair (seed 000 §3.1, eq. 4-7) and the camera pose in the cell frame.

Standard library only; serves the adapters and the simulator (outside the trusted base: the kernel does not import
it). The adapters run the same formulas vectorised over whole images (perception_adapters/stereo.py); tests tie the two together.

Conventions
-----------
* Image coordinates ``(x, y)`` are pixels measured from the principal point, x to the right, y down.
* The stereo head frame has its origin at the middle of the baseline (eq. 4: ``X = b (x_l + x_r) / 2d``), X to the
  right, Y down, Z along the optical axes.
* The cell frame has x, y on the floor and z up (metres). A :class:`StereoPose` maps head coordinates to it.
* ``doffs`` is the difference of the two principal points' columns (right minus left), as in the Middlebury 2014
  calibration files; a pixel disparity ``d_px`` then means ``d = d_px + doffs`` in eq. 4-7. It is 0 for a pair
  rectified to a common principal point.
"""
from __future__ import annotations

import math
from dataclasses import dataclass

Vector = tuple[float, float, float]
Matrix = tuple[Vector, Vector, Vector]


def disparity(x_left: float, x_right: float) -> float:
    """Seed 000 eq. 7: d = x_l - x_r."""
    return x_left - x_right


def triangulate(x_left: float, y_left: float, x_right: float, y_right: float, focal_px: float,
                baseline_m: float) -> Vector:
    """Seed 000 eq. 4-7: the point (X, Y, Z) in the head frame seen at (x_l, y_l) and (x_r, y_r).

    Raises ValueError for a disparity <= 0 (a point at or beyond infinity is not a measurement).
    """
    _check_camera(focal_px, baseline_m)
    d = disparity(x_left, x_right)                       # eq. 7
    if not d > 0:
        raise ValueError(f"disparity must be > 0, got {d!r}")
    x = baseline_m * (x_left + x_right) / (2 * d)        # eq. 4
    y = baseline_m * (y_left + y_right) / (2 * d)        # eq. 5
    z = baseline_m * focal_px / d                        # eq. 6
    return (x, y, z)


def point_from_disparity(x_left: float, y: float, d: float, focal_px: float, baseline_m: float) -> Vector:
    """Eq. 4-7 for a rectified left-image pixel (x_l, y) with disparity d (so x_r = x_l - d, y_l = y_r = y)."""
    return triangulate(x_left, y, x_left - d, y, focal_px, baseline_m)


def depth_from_disparity(d: float, focal_px: float, baseline_m: float) -> float:
    """Eq. 6: Z = b f / d."""
    _check_camera(focal_px, baseline_m)
    if not d > 0:
        raise ValueError(f"disparity must be > 0, got {d!r}")
    return baseline_m * focal_px / d


def disparity_from_depth(z: float, focal_px: float, baseline_m: float) -> float:
    """Eq. 6 solved for d: d = b f / Z."""
    _check_camera(focal_px, baseline_m)
    if not z > 0:
        raise ValueError(f"depth must be > 0, got {z!r}")
    return baseline_m * focal_px / z


def depth_error(z: float, disparity_error_px: float, focal_px: float, baseline_m: float) -> float:
    """First-order depth error of eq. 6: |dZ| = Z^2 |dd| / (b f)."""
    _check_camera(focal_px, baseline_m)
    return z * z * abs(disparity_error_px) / (baseline_m * focal_px)


def depth_error_exact(z: float, disparity_error_px: float, focal_px: float, baseline_m: float) -> float:
    """Depth change when the disparity at depth z is too small by ``disparity_error_px`` (the far, larger side).

    Infinite when the error swallows the whole disparity (the point could be anywhere behind).
    """
    d = disparity_from_depth(z, focal_px, baseline_m)
    e = abs(disparity_error_px)
    if e >= d:
        return math.inf
    return depth_from_disparity(d - e, focal_px, baseline_m) - z


def lateral_error(z: float, pixel_error: float, focal_px: float) -> float:
    """Error of X (eq. 4) from an image-position error at depth z: |dX| = Z |dx| / f."""
    if not focal_px > 0:
        raise ValueError("focal length must be > 0")
    return z * abs(pixel_error) / focal_px


def _check_camera(focal_px: float, baseline_m: float) -> None:
    if not (math.isfinite(focal_px) and focal_px > 0):
        raise ValueError(f"focal length must be a finite number > 0, got {focal_px!r}")
    if not (math.isfinite(baseline_m) and baseline_m > 0):
        raise ValueError(f"baseline must be a finite number > 0, got {baseline_m!r}")


# --- pose of the stereo head in the cell frame ---------------------------------------------------------------------

def _mat_vec(m: Matrix, v: Vector) -> Vector:
    return (m[0][0] * v[0] + m[0][1] * v[1] + m[0][2] * v[2],
            m[1][0] * v[0] + m[1][1] * v[1] + m[1][2] * v[2],
            m[2][0] * v[0] + m[2][1] * v[1] + m[2][2] * v[2])


def _transpose(m: Matrix) -> Matrix:
    return ((m[0][0], m[1][0], m[2][0]), (m[0][1], m[1][1], m[2][1]), (m[0][2], m[1][2], m[2][2]))


def _unit(v: Vector) -> Vector:
    n = math.sqrt(v[0] ** 2 + v[1] ** 2 + v[2] ** 2)
    if not n > 0:
        raise ValueError("zero-length direction")
    return (v[0] / n, v[1] / n, v[2] / n)


def _cross(a: Vector, b: Vector) -> Vector:
    return (a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0])


@dataclass(frozen=True)
class StereoPose:
    """Where the stereo head is: ``rotation`` maps head axes to cell axes (columns = head X, Y, Z in the cell frame);
    ``position`` is the baseline midpoint in the cell frame (m)."""

    rotation: Matrix
    position: Vector

    def __post_init__(self) -> None:
        flat = [v for row in self.rotation for v in row] + list(self.position)
        if len(flat) != 12 or not all(isinstance(v, (int, float)) and math.isfinite(v) for v in flat):
            raise ValueError("pose needs a finite 3x3 rotation and a finite 3-vector position")
        r = self.rotation
        for i in range(3):
            for j in range(3):
                dot = sum(r[k][i] * r[k][j] for k in range(3))
                if abs(dot - (1.0 if i == j else 0.0)) > 1e-6:
                    raise ValueError("pose rotation must be orthonormal")
        det = (r[0][0] * (r[1][1] * r[2][2] - r[1][2] * r[2][1]) - r[0][1] * (r[1][0] * r[2][2] - r[1][2] * r[2][0])
               + r[0][2] * (r[1][0] * r[2][1] - r[1][1] * r[2][0]))
        if det < 0:
            raise ValueError("pose rotation must be a proper rotation (det +1)")

    @classmethod
    def looking_at(cls, position: Vector, target: Vector, up: Vector = (0.0, 0.0, 1.0)) -> "StereoPose":
        """A head at ``position`` whose optical axis points at ``target``, image 'up' as close to ``up`` as it goes.

        For a head looking straight down, pass an ``up`` in the floor plane (the direction image-up should face).
        """
        z_axis = _unit((target[0] - position[0], target[1] - position[1], target[2] - position[2]))
        x_axis = _cross(z_axis, up)          # image right = optical axis x up
        x_axis = _unit(x_axis)
        y_axis = _cross(z_axis, x_axis)      # image down
        rotation = ((x_axis[0], y_axis[0], z_axis[0]), (x_axis[1], y_axis[1], z_axis[1]),
                    (x_axis[2], y_axis[2], z_axis[2]))
        return cls(rotation, tuple(float(v) for v in position))  # type: ignore[arg-type]

    def head_to_cell(self, p: Vector) -> Vector:
        q = _mat_vec(self.rotation, p)
        return (q[0] + self.position[0], q[1] + self.position[1], q[2] + self.position[2])

    def cell_to_head(self, p: Vector) -> Vector:
        return _mat_vec(_transpose(self.rotation), (p[0] - self.position[0], p[1] - self.position[1],
                                                    p[2] - self.position[2]))

    def ray_floor_point(self, x: float, y: float, focal_px: float, floor_z: float = 0.0) -> Vector | None:
        """Where the ray of image point (x, y) (from the baseline midpoint) meets the floor z = floor_z, or None
        when it never does (ray parallel to the floor or pointing away from it)."""
        direction = _mat_vec(self.rotation, (x / focal_px, y / focal_px, 1.0))
        if direction[2] >= -1e-12:
            return None
        t = (floor_z - self.position[2]) / direction[2]
        if t <= 0:
            return None
        return (self.position[0] + t * direction[0], self.position[1] + t * direction[1], floor_z)

    def floor_disparity(self, x: float, y: float, focal_px: float, baseline_m: float,
                        floor_z: float = 0.0) -> float | None:
        """The disparity the bare floor produces at image point (x, y) (eq. 6 with Z of the floor point), or None."""
        hit = self.ray_floor_point(x, y, focal_px, floor_z)
        if hit is None:
            return None
        return disparity_from_depth(self.cell_to_head(hit)[2], focal_px, baseline_m)

    def project(self, p: Vector, focal_px: float) -> tuple[float, float] | None:
        """Image point (from the principal point) of a cell-frame point as seen from the baseline midpoint."""
        q = self.cell_to_head(p)
        if q[2] <= 1e-9:
            return None
        return (focal_px * q[0] / q[2], focal_px * q[1] / q[2])


def height_above_floor(point_cell: Vector, floor_z: float = 0.0) -> float:
    """Seed 000 §3.3: h = Z - Z_floor, here along the cell's vertical axis (for a head looking straight down this is
    the camera-frame Z of the floor minus the point's Z)."""
    return point_cell[2] - floor_z
