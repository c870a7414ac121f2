"""Seed 003's elevation arrangement map against rendered, known geometry (the seed's Fig. 9/10 layout)."""
import math

import numpy as np
import pytest

from perception_adapters.geometry import scanline_geometry as sg
from models.geometry import Shape, contains
from models.grid import Grid
from perception_adapters import elevation_map as em
from workcell.sim.stereo_scene import Box, render_pair, tilted_rig

RIG = tilted_rig()                       # h_c = 1 m, theta_c = 45 deg, w = 15 cm, 256 px, c = 140 px
HEAD = em.TiltedHead(1.0, 45.0, RIG.focal_px, RIG.baseline_m, RIG.width, RIG.height)
# Seed 003 §6.4: an object 20 cm wide 10 cm to the left 80 cm ahead; one 30 cm wide 20 cm to the right 120 cm ahead
BOXES = (Box(0.8, 0.1, 0.9, 0.3, 0.15), Box(1.2, -0.5, 1.3, -0.2, 0.20))
GRID = Grid(-0.5, -1.5, 3.5, 1.5, 0.1)
POSE = em.HeadPose(0.0, 0.0, 0.0)


@pytest.fixture(scope="module")
def frame():
    pair = render_pair(RIG, BOXES, seed=5)
    mapper = em.ElevationMapper(HEAD, GRID, "elev-1")
    return pair, mapper, mapper.process(pair.left, pair.right, POSE, t_ns=10, seq=1)


def test_scan_points_follow_eq1_to_9_on_the_true_parallax():
    """The true parallax of the rendered floor gives points on the floor where the renderer put them."""
    pair = render_pair(RIG, [], seed=5)
    rows = np.array([40, 80, 120, 160])
    points = em.scan_points(HEAD, rows, pair.disparity[rows])
    truth = pair.hit_points[rows][np.isfinite(pair.disparity[rows])]
    assert np.allclose(points.ahead, truth[:, 0], atol=1e-6)
    assert np.allclose(points.left, truth[:, 1], atol=1e-6)
    assert np.allclose(points.height, 0.0, atol=1e-6)


def test_vectorised_points_agree_with_the_trusted_formulas():
    rows = np.array([30])
    parallax = np.full((1, RIG.width), np.nan)
    parallax[0, 200] = 21.5
    point = em.scan_points(HEAD, rows, parallax)
    cx, cy = HEAD.principal_point
    theta = sg.scanline_angle_deg(45.0, cy - 30, HEAD.c_px)
    f = sg.perpendicular_distance(21.5, sg.line_constant(HEAD.c_px, cy - 30), HEAD.w_m)
    x = sg.mean_position(200 - cx, 200 - 21.5 - cx)
    assert point.ahead[0] == pytest.approx(sg.ground_distance(f, theta))
    assert point.height[0] == pytest.approx(sg.height_above_ground(1.0, f, theta))
    assert point.left[0] == pytest.approx(-sg.lateral_distance(x, 21.5, HEAD.w_m))


def test_obstacles_are_where_the_boxes_stand(frame):
    _, _, result = frame
    emap = result.elevation_map
    layout = emap.layout
    for box in BOXES:
        row = int((box.x0 + 0.01 - layout.near_m) / layout.depth_m)           # the box's front row
        col_lo = int((layout.half_width_m - box.y1) / layout.width_m)
        col_hi = int((layout.half_width_m - box.y0 - 1e-6) / layout.width_m)
        front = emap.obstacle[row, col_lo:col_hi + 1]
        assert front.all()
        assert np.nanmax(emap.top[row, col_lo:col_hi + 1]) == pytest.approx(box.height, abs=0.06)
    footprints = [Shape.hull(o["footprint"], o["radius"]) for o in result.claim["body"]["objects"]]
    for box in BOXES:
        body = Shape.rectangle(box.x0, box.y0, box.x1, box.y1)
        assert any(contains(fp, body) for fp in footprints)


def test_unmeasured_cells_are_unknown_never_free(frame):
    _, _, result = frame
    emap = result.elevation_map
    table = emap.seed_table()
    assert (table[~emap.known] == em.UNMEASURED).all()
    # just in front of the head the lowest scan line meets the floor 19 cm ahead: rows 0-1 are unmeasured
    near_limit = 1.0 * math.tan(math.radians(HEAD.row_theta_deg(np.array([HEAD.height - 1]))[0]))
    assert 0.15 < near_limit < 0.25
    assert not emap.known[0].any() and not emap.known[1].any()
    # behind the near box (hidden from every scan line) nothing is free
    col_lo = int((emap.layout.half_width_m - 0.3) / emap.layout.width_m)
    assert not emap.free[10, col_lo:col_lo + 2].any()


def test_no_free_cell_where_the_truth_has_a_box(frame):
    _, _, result = frame
    emap = result.elevation_map
    layout = emap.layout
    for r in range(layout.nrows):
        for c in range(layout.ncols):
            if not emap.free[r, c]:
                continue
            x0, x1 = layout.near_m + r * layout.depth_m, layout.near_m + (r + 1) * layout.depth_m
            y1 = layout.half_width_m - c * layout.width_m
            y0 = y1 - layout.width_m
            for box in BOXES:
                assert x1 <= box.x0 or x0 >= box.x1 or y1 <= box.y0 or y0 >= box.y1


def test_most_of_the_open_floor_is_certified_free(frame):
    _, _, result = frame
    emap = result.elevation_map
    open_floor = emap.free[2:8, :]          # 0.2-0.8 m ahead, clear of the boxes except the near one's columns
    assert open_floor.mean() > 0.6


def test_claim_coverage_and_cells(frame):
    _, _, result = frame
    claim = result.claim
    coverage = GRID.parse_mask(claim["body"]["coverage"])
    assert coverage == result.coverage
    assert isinstance(claim["meta"]["processing_ns"], int)
    for entry in claim["body"]["objects"]:
        assert GRID.parse_mask(entry["cells"]) & ~coverage == 0
    # a covered grid cell that no object claims lies on certified-free map cells only: check one behind a box
    behind = GRID.cell_index(0.95, 0.2)
    in_objects = 0
    for entry in claim["body"]["objects"]:
        in_objects |= GRID.parse_mask(entry["cells"])
    assert not (coverage >> behind) & 1 or (in_objects >> behind) & 1
    # the head's own position and the area behind it are not covered
    assert not (coverage >> GRID.cell_index(-0.2, 0.0)) & 1


def test_pose_moves_the_claim():
    pose = em.HeadPose(1.0, 0.5, math.pi / 2)
    x, y = pose.to_cell(np.array([1.0]), np.array([0.0]))
    assert (x[0], y[0]) == pytest.approx((1.0, 1.5))
    a, l = pose.to_head(x, y)
    assert (a[0], l[0]) == pytest.approx((1.0, 0.0))


def test_behind_rule_discards_points_beyond_a_higher_lines_point():
    """§4.2 Fig. 4: a lower line's point farther than the upper line's point in the same strip is dropped."""
    layout = em.MapLayout()
    points = em.ScanPoints(ahead=np.array([1.0, 0.9, 1.2]), left=np.zeros(3), height=np.array([0.2, 0.0, 0.0]),
                           theta_deg=np.array([50.0, 40.0, 40.0]), line=np.array([0, 1, 1]))
    keep = em.consistent_with_lines_above(points, layout, tolerance_m=0.05)
    assert keep.tolist() == [True, True, False]


def test_covered_lens_gives_no_coverage():
    mapper = em.ElevationMapper(HEAD, GRID, "elev-1")
    black = np.zeros((RIG.height, RIG.width), np.uint8)
    result = mapper.process(black, black, POSE, t_ns=1, seq=2)
    assert result.coverage == 0 and result.claim["body"]["objects"] == []


def test_bad_frame_raises():
    mapper = em.ElevationMapper(HEAD, GRID, "elev-1")
    with pytest.raises(ValueError, match="192 x 256"):
        mapper.process(np.zeros((10, 10), np.uint8), np.zeros((10, 10), np.uint8), POSE, t_ns=1, seq=2)
