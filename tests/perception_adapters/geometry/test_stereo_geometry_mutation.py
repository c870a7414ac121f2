"""Seed 000 stereo geometry and the head pose: the edges of the input checks, messages naming the bad input, and the
pose transforms under a general rotation (the axis-aligned poses of the seed tests leave most matrix terms zero)."""
import itertools
import math

import pytest

from perception_adapters.geometry import stereo_geometry as sgeo

F, B = 500.0, 0.1


# --- eq. 4-7 and the error formulas ------------------------------------------------------------------------------

def test_subpixel_disparity_and_depth_are_measurements():
    """Half a pixel of disparity (a far point) and half a metre of depth are valid: Z = b f / d, d = b f / Z."""
    assert sgeo.triangulate(0.25, 0.0, -0.25, 0.0, F, B) == pytest.approx((0.0, 0.0, 100.0))
    assert sgeo.depth_from_disparity(0.5, F, B) == pytest.approx(100.0)
    assert sgeo.disparity_from_depth(0.5, F, B) == pytest.approx(100.0)


def test_point_from_disparity_is_the_worked_triangulation():
    """x_l = 50, y = 100, d = 25 is the pair (50, 100) / (25, 100) of the seed's worked values: (0.15, 0.4, 2.0)."""
    assert sgeo.point_from_disparity(50, 100, 25, F, B) == pytest.approx((0.15, 0.4, 2.0))


@pytest.mark.parametrize("z", [0.0, -1.0])
def test_nonpositive_depth_is_refused_by_name(z):
    """d = b f / Z needs Z > 0: a ValueError naming the depth, never a division by zero."""
    with pytest.raises(ValueError, match=r"^depth must be > 0, got -?\d"):
        sgeo.disparity_from_depth(z, F, B)


@pytest.mark.parametrize("error", [2.0, -2.0, 0.5])
def test_depth_and_lateral_errors_grow_linearly_with_the_pixel_error(error):
    """|dZ| = Z^2 |dd| / (b f) and |dX| = Z |dx| / f at Z = 2 m: 0.08 m and 0.004 m per pixel of error."""
    assert sgeo.depth_error(2.0, error, F, B) == pytest.approx(0.08 * abs(error))
    assert sgeo.lateral_error(2.0, error, F) == pytest.approx(0.004 * abs(error))


def test_lateral_error_accepts_any_positive_focal_length():
    """The focal-length check rejects only f <= 0: at f = 0.5 px one pixel at 2 m is 4 m sideways."""
    assert sgeo.lateral_error(2.0, 1.0, 0.5) == pytest.approx(4.0)


@pytest.mark.parametrize("focal", [0.0, -500.0])
def test_lateral_error_refuses_a_nonpositive_focal_length_by_name(focal):
    """f <= 0 is no camera: a ValueError naming the focal length, never a division by zero."""
    with pytest.raises(ValueError, match=r"^focal length must be > 0$"):
        sgeo.lateral_error(2.0, 1.0, focal)


@pytest.mark.parametrize("focal", [0.0, -500.0, math.inf, -math.inf])
def test_camera_check_refuses_every_nonpositive_or_infinite_focal_length(focal):
    """Eq. 6 with f <= 0 or f infinite is no measurement: a ValueError naming the focal length and its value."""
    with pytest.raises(ValueError, match=r"^focal length must be a finite number > 0, got " + repr(focal)):
        sgeo.depth_from_disparity(10.0, focal, B)


def test_camera_check_accepts_a_focal_length_below_one_pixel():
    """Only f <= 0 is refused: f = 0.5 px, b = 0.1 m, d = 1 px gives Z = 0.05 m."""
    assert sgeo.depth_from_disparity(1.0, 0.5, B) == pytest.approx(0.05)


# --- the pose under a general rotation -----------------------------------------------------------------------------

def _rodrigues(axis, angle, v):
    """v rotated by ``angle`` about ``axis`` (Rodrigues' formula, independent of any matrix product)."""
    n = math.sqrt(sum(a * a for a in axis))
    k = tuple(a / n for a in axis)
    c, s = math.cos(angle), math.sin(angle)
    kxv = (k[1] * v[2] - k[2] * v[1], k[2] * v[0] - k[0] * v[2], k[0] * v[1] - k[1] * v[0])
    kv = sum(a * b for a, b in zip(k, v))
    return tuple(v[i] * c + kxv[i] * s + k[i] * kv * (1 - c) for i in range(3))


AXIS, ANGLE = (1.0, 2.0, 3.0), 0.7                      # every entry of this rotation is nonzero
POSITION = (0.4, -1.3, 2.7)
_COLUMNS = [_rodrigues(AXIS, ANGLE, e) for e in ((1.0, 0.0, 0.0), (0.0, 1.0, 0.0), (0.0, 0.0, 1.0))]
ROTATION = tuple(tuple(_COLUMNS[j][i] for j in range(3)) for i in range(3))


def test_head_to_cell_is_the_rotation_then_the_offset():
    """A head point maps to position + (the point rotated), the rotation computed by Rodrigues' formula."""
    pose = sgeo.StereoPose(ROTATION, POSITION)
    p = (0.3, -0.7, 2.5)
    expected = tuple(a + b for a, b in zip(POSITION, _rodrigues(AXIS, ANGLE, p)))
    assert pose.head_to_cell(p) == pytest.approx(expected, abs=1e-12)


def test_cell_to_head_is_the_offset_then_the_inverse_rotation():
    """A cell point maps to (point - position) rotated back by -angle, and head_to_cell undoes it."""
    pose = sgeo.StereoPose(ROTATION, POSITION)
    q = (1.9, 0.8, -0.6)
    expected = _rodrigues(AXIS, -ANGLE, tuple(a - b for a, b in zip(q, POSITION)))
    assert pose.cell_to_head(q) == pytest.approx(expected, abs=1e-12)
    assert pose.head_to_cell(pose.cell_to_head(q)) == pytest.approx(q, abs=1e-12)


def test_looking_at_an_oblique_target():
    """An oblique head aims its optical axis at the target with image 'up' towards the cell's +z."""
    target = (1.9, 0.8, 0.0)
    pose = sgeo.StereoPose.looking_at(POSITION, target)
    assert pose.project(target, F) == pytest.approx((0.0, 0.0), abs=1e-9)
    above = pose.project((target[0], target[1], 0.3), F)
    assert above[0] == pytest.approx(0.0, abs=1e-9) and above[1] < 0
    # the optical axis is the unit vector towards the target
    d = tuple(t - p for t, p in zip(target, POSITION))
    n = math.sqrt(sum(v * v for v in d))
    assert tuple(row[2] for row in pose.rotation) == pytest.approx(tuple(v / n for v in d))


def test_looking_at_needs_a_direction():
    """A target at the head itself, or an 'up' along the optical axis (straight down, default up), is refused."""
    with pytest.raises(ValueError, match=r"^zero-length direction$"):
        sgeo.StereoPose.looking_at((1.0, 1.0, 2.0), (1.0, 1.0, 2.0))
    with pytest.raises(ValueError, match=r"^zero-length direction$"):
        sgeo.StereoPose.looking_at((1.0, 1.0, 2.0), (1.0, 1.0, 0.0))


def _axis_aligned_rotations():
    """All 48 signed permutation matrices: the 24 axis-aligned mountings of a head and their 24 mirror images."""
    for perm in itertools.permutations(range(3)):
        for signs in itertools.product((1.0, -1.0), repeat=3):
            m = [[0.0] * 3 for _ in range(3)]
            for i in range(3):
                m[i][perm[i]] = signs[i]
            parity = 1 if sum(perm[i] > perm[j] for i in range(3) for j in range(i + 1, 3)) % 2 == 0 else -1
            yield tuple(tuple(row) for row in m), parity * signs[0] * signs[1] * signs[2]


@pytest.mark.parametrize("rotation, det", list(_axis_aligned_rotations()))
def test_every_axis_aligned_mounting_is_accepted_and_every_mirror_refused(rotation, det):
    """Brute force over the 48 axis-aligned orthonormal matrices: det +1 is a pose, det -1 a mirror is refused."""
    if det > 0:
        assert sgeo.StereoPose(rotation, (0.0, 0.0, 1.0)).rotation == rotation
    else:
        with pytest.raises(ValueError, match=r"^pose rotation must be a proper rotation \(det \+1\)$"):
            sgeo.StereoPose(rotation, (0.0, 0.0, 1.0))


def test_a_general_rotation_and_its_mirror():
    """The Rodrigues rotation (all entries nonzero) is a pose; its negative (det -1) is refused."""
    assert sgeo.StereoPose(ROTATION, POSITION).position == POSITION
    mirror = tuple(tuple(-v for v in row) for row in ROTATION)
    with pytest.raises(ValueError, match=r"proper rotation"):
        sgeo.StereoPose(mirror, POSITION)


@pytest.mark.parametrize("rotation, position", [
    (((1, 0, 0), (0, 1, 0), (0, 0, 1)), (0.0, math.nan, 1.0)),
    (((1, 0, 0), (0, 1, 0), (0, 0, 1)), (math.inf, 0.0, 1.0)),
    (((1, 0, 0), (0, 1, 0)), (0.0, 0.0, 1.0)),
    (((1, 0, 0), (0, 1, 0), (0, 0, 1)), (0.0, 0.0)),
    (((1, 0, 0), (0, "1", 0), (0, 0, 1)), (0.0, 0.0, 1.0)),
], ids=["nan_position", "inf_position", "two_rows", "two_vector", "string_entry"])
def test_pose_needs_finite_numbers_of_the_right_shape(rotation, position):
    """A NaN/infinite, missing or non-numeric entry is refused with the shape the pose needs."""
    with pytest.raises(ValueError, match=r"^pose needs a finite 3x3 rotation and a finite 3-vector position$"):
        sgeo.StereoPose(rotation, position)


@pytest.mark.parametrize("rotation", [
    ((1, 1e-3, 0), (0, 1, 0), (0, 0, 1)),                  # columns 0 and 1 not perpendicular
    ((1.001, 0, 0), (0, 1, 0), (0, 0, 1)),                 # column 0 not of unit length
    ((0.6, 0, 0), (0, 1, 0), (0, 0, 1)),
])
def test_pose_refuses_a_rotation_off_orthonormal_by_a_thousandth(rotation):
    """A matrix a thousandth off a rotation (or a scaling) is refused by name, not taken as a pose."""
    with pytest.raises(ValueError, match=r"^pose rotation must be orthonormal$"):
        sgeo.StereoPose(rotation, (0.0, 0.0, 1.0))


# --- rays to the floor, projection -------------------------------------------------------------------------------

DOWN = sgeo.StereoPose.looking_at((2.0, 3.0, 3.0), (2.0, 3.0, 0.0), up=(0.0, 1.0, 0.0))   # image right +x, up +y


@pytest.mark.parametrize("x, y", [(100.0, 0.0), (0.0, 50.0), (-80.0, -120.0)])
def test_floor_point_of_an_off_centre_pixel_looking_down(x, y):
    """From 3 m straight down, pixel (x, y) meets the floor at (2 + 3 x / f, 3 - 3 y / f) (similar triangles)."""
    assert DOWN.ray_floor_point(x, y, F) == pytest.approx((2.0 + 3.0 * x / F, 3.0 - 3.0 * y / F, 0.0))


def test_floor_points_of_an_oblique_head_project_back_to_their_pixels():
    """For the oblique head, each pixel's floor point lies on the floor and is imaged at that very pixel."""
    pose = sgeo.StereoPose.looking_at(POSITION, (1.9, 0.8, 0.0))
    for x, y in [(0.0, 0.0), (120.0, -40.0), (-75.0, 90.0)]:
        hit = pose.ray_floor_point(x, y, F)
        assert hit[2] == 0.0
        assert pose.project(hit, F) == pytest.approx((x, y), abs=1e-6)


def test_a_head_half_a_metre_above_the_floor_sees_it():
    """The floor 0.5 m under the head is met (t < 1 along the ray is still in front): d = b f / 0.5."""
    pose = sgeo.StereoPose.looking_at((1.0, 1.0, 0.5), (1.0, 1.0, 0.0), up=(0.0, 1.0, 0.0))
    assert pose.ray_floor_point(0.0, 0.0, F) == pytest.approx((1.0, 1.0, 0.0))
    assert pose.floor_disparity(0.0, 0.0, F, B) == pytest.approx(F * B / 0.5)


def test_a_head_on_the_floor_plane_has_no_floor_point():
    """A head at the floor's height meets it only at itself (t = 0): no floor point and no floor disparity."""
    assert DOWN.ray_floor_point(0.0, 0.0, F, floor_z=3.0) is None
    assert DOWN.floor_disparity(0.0, 0.0, F, B, floor_z=3.0) is None


def test_floor_disparity_of_a_raised_floor():
    """A floor plane at z = 0.5 m is 2.5 m under the 3 m head: d = b f / 2.5, not b f / 3."""
    assert DOWN.floor_disparity(0.0, 0.0, F, B, floor_z=0.5) == pytest.approx(F * B / 2.5)
    assert DOWN.floor_disparity(100.0, 0.0, F, B, floor_z=0.5) == pytest.approx(F * B / 2.5)


def test_a_point_half_a_metre_in_front_is_imaged():
    """A point 0.5 m in front of the head has an image: (f X / Z, f Y / Z) = (100, 0) for X = 0.1 m."""
    assert DOWN.project((2.1, 3.0, 2.5), F) == pytest.approx((100.0, 0.0))


def test_height_above_a_raised_floor():
    """h = z - z_floor: a point at z = 1.7 m is 1.5 m above a floor plane at z = 0.2 m."""
    assert sgeo.height_above_floor((2.0, 3.0, 1.7), floor_z=0.2) == pytest.approx(1.5)


def test_nothing_behind_the_head_or_above_the_horizon():
    """A point behind the head has no image, and a ray going up never meets the floor."""
    assert DOWN.project((2.0, 3.0, 3.5), F) is None
    level = sgeo.StereoPose.looking_at((0.0, 0.0, 1.0), (1.0, 0.0, 1.0))   # optical axis horizontal, along +x
    assert level.ray_floor_point(0.0, -100.0, F) is None                  # above the axis: going up
    assert level.ray_floor_point(0.0, 100.0, F) == pytest.approx((F / 100.0, 0.0, 0.0))
