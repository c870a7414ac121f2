"""Seed 000 eq. 4-7 against worked values and the pinhole projection of known points."""
import math

import pytest

from perception_adapters.geometry import stereo_geometry as sgeo

F, B = 500.0, 0.1


def test_eq4_to_7_worked_values():
    # x_l = 50, x_r = 25, y = 100: d = 25, X = 0.1 * 75 / 50, Y = 0.1 * 200 / 50, Z = 0.1 * 500 / 25
    assert sgeo.disparity(50, 25) == 25
    x, y, z = sgeo.triangulate(50, 100, 25, 100, F, B)
    assert (x, y, z) == pytest.approx((0.15, 0.4, 2.0))


def test_triangulation_inverts_pinhole_projection():
    # a known point in the head frame, projected through the two pinholes at X = -b/2 and X = +b/2
    point = (0.37, -0.21, 3.3)
    x_l = F * (point[0] + B / 2) / point[2]
    x_r = F * (point[0] - B / 2) / point[2]
    y = F * point[1] / point[2]
    assert sgeo.triangulate(x_l, y, x_r, y, F, B) == pytest.approx(point)


def test_middlebury_motorcycle_depth():
    # Middlebury 2014 convention Z = b f / (d + doffs): d = 8.914 px, doffs = 31.086 px -> d + doffs = 40 px
    z = sgeo.depth_from_disparity(8.914 + 31.086, 994.978, 0.193001)
    assert z == pytest.approx(0.193001 * 994.978 / 40)
    assert z == pytest.approx(4.8008, abs=1e-4)


def test_depth_error_first_order_and_exact():
    # Z = 2 m with f b = 50 px m: d = 25 px; one pixel less gives 50 / 24 = 2.0833 m
    assert sgeo.depth_error(2.0, 1.0, F, B) == pytest.approx(4 / 50)
    assert sgeo.depth_error_exact(2.0, 1.0, F, B) == pytest.approx(50 / 24 - 2.0)
    assert sgeo.depth_error_exact(2.0, 25.0, F, B) == math.inf
    assert sgeo.lateral_error(2.0, 1.0, F) == pytest.approx(0.004)


@pytest.mark.parametrize("bad", [0.0, -3.0])
def test_nonpositive_disparity_is_not_a_measurement(bad):
    with pytest.raises(ValueError, match="disparity"):
        sgeo.depth_from_disparity(bad, F, B)
    with pytest.raises(ValueError, match="disparity"):
        sgeo.point_from_disparity(10, 10, bad, F, B)


def test_bad_camera_raises():
    with pytest.raises(ValueError, match="focal"):
        sgeo.depth_from_disparity(10, float("nan"), B)
    with pytest.raises(ValueError, match="baseline"):
        sgeo.depth_from_disparity(10, F, 0.0)


def test_pose_looking_down_from_ceiling():
    pose = sgeo.StereoPose.looking_at((2.0, 3.0, 3.0), (2.0, 3.0, 0.0), up=(0.0, 1.0, 0.0))
    assert pose.project((2.0, 3.0, 0.0), F) == pytest.approx((0.0, 0.0))
    # image up is +y of the cell, image right is +x
    px, py = pose.project((2.5, 3.0, 0.0), F)
    assert px == pytest.approx(F * 0.5 / 3.0) and py == pytest.approx(0.0)
    px, py = pose.project((2.0, 3.5, 0.0), F)
    assert px == pytest.approx(0.0, abs=1e-12) and py == pytest.approx(-F * 0.5 / 3.0)
    assert pose.floor_disparity(0.0, 0.0, F, B) == pytest.approx(F * B / 3.0)
    # a point 1.7 m above the floor under the head: h = Z_floor - Z (§3.3) for this head
    head_point = pose.cell_to_head((2.0, 3.0, 1.7))
    assert head_point[2] == pytest.approx(1.3)
    assert sgeo.height_above_floor(pose.head_to_cell(head_point)) == pytest.approx(1.7)


def test_pose_tilted_ray_meets_floor():
    # head at 1 m looking 45 deg down along +x: the optical axis meets the floor 1 m ahead
    pose = sgeo.StereoPose.looking_at((0.0, 0.0, 1.0), (1.0, 0.0, 0.0))
    hit = pose.ray_floor_point(0.0, 0.0, F)
    assert hit == pytest.approx((1.0, 0.0, 0.0))
    assert pose.floor_disparity(0.0, 0.0, F, B) == pytest.approx(F * B / math.sqrt(2))
    assert pose.ray_floor_point(0.0, -F, F) is None        # 45 deg up from the axis: horizontal ray


def test_pose_rejects_non_rotation():
    with pytest.raises(ValueError):
        sgeo.StereoPose(((1, 0, 0), (0, 1, 0), (0, 0, -1)), (0, 0, 0))
    with pytest.raises(ValueError):
        sgeo.StereoPose(((2, 0, 0), (0, 1, 0), (0, 0, 1)), (0, 0, 0))
