"""Stereo monitoring (seed 000 §3) against independent truth: Middlebury ground truth and rendered, known geometry."""
import json
import math

import numpy as np
import pytest

from perception_adapters.geometry import stereo_geometry as sgeo
from models.geometry import Shape, contains
from models.grid import Grid
from perception_adapters import stereo
from workcell.sim.stereo_scene import FLOOR, Box, ceiling_rig, render_pair

MIDDLEBURY_F = 994.978      # px, skimage.data.stereo_motorcycle docstring
MIDDLEBURY_B = 0.193001     # m
MIDDLEBURY_DOFFS = 31.086   # px


# --- the matcher on a real pair ----------------------------------------------------------------------------------

@pytest.fixture(scope="module")
def motorcycle():
    data = pytest.importorskip("skimage.data")
    left, right, truth = data.stereo_motorcycle()
    return left, right, truth.astype(np.float64)


@pytest.fixture(scope="module")
def motorcycle_sgbm(motorcycle):
    left, right, _ = motorcycle
    return stereo.compute_disparity(left, right, stereo.MatcherSettings())


def test_middlebury_disparity_scores(motorcycle, motorcycle_sgbm):
    score = stereo.score_disparity(motorcycle_sgbm, motorcycle[2])
    # measured: 86.3 % valid, median 0.18 px, 5.5 % off by > 2 px (docs/perception-stereo.md)
    assert score.valid_share >= 0.85
    assert score.median_error_px <= 0.3
    assert score.bad_share <= 0.07


def test_middlebury_depth_error(motorcycle, motorcycle_sgbm):
    """Eq. 6 with the Middlebury calibration: depth from our disparity against depth from the true disparity."""
    truth = motorcycle[2]
    ok = np.isfinite(truth) & np.isfinite(motorcycle_sgbm)
    z_true = MIDDLEBURY_F * MIDDLEBURY_B / (truth[ok] + MIDDLEBURY_DOFFS)
    z_est = MIDDLEBURY_F * MIDDLEBURY_B / (motorcycle_sgbm[ok] + MIDDLEBURY_DOFFS)
    assert 2.0 < np.median(z_true) < 5.0                      # the scene lies at cell distances
    relative = np.abs(z_est - z_true) / z_true
    assert np.median(relative) < 0.01
    assert np.mean(relative > 0.05) < 0.08


def test_bm_is_available_and_scored(motorcycle):
    left, right, truth = motorcycle
    bm = stereo.compute_disparity(left, right, stereo.MatcherSettings(algorithm="bm", block_size=15, min_texture=0))
    score = stereo.score_disparity(bm, truth)
    assert score.valid_share > 0.7 and score.bad_share < 0.1


# --- triangulation against known geometry ------------------------------------------------------------------------

RIG = ceiling_rig()
CAMERA = stereo.StereoCamera(RIG.focal_px, RIG.baseline_m, RIG.width, RIG.height, RIG.pose)
GRID = Grid(0.0, 0.0, 4.0, 6.0, 0.1)
MATCHER = stereo.MatcherSettings(num_disparities=32)
PERSON_BOX = Box(1.6, 2.8, 2.0, 3.2, 1.7)


def test_triangulation_of_true_disparity_gives_the_rendered_points():
    pair = render_pair(RIG, [PERSON_BOX], seed=3)
    vs, us = np.nonzero(np.isfinite(pair.disparity))
    pick = slice(None, None, 97)
    points = stereo.points_from_disparity(CAMERA, pair.disparity[vs[pick], us[pick]], us[pick].astype(float),
                                          vs[pick].astype(float))
    assert np.allclose(points, pair.hit_points[vs[pick], us[pick]], atol=1e-6)


def test_vectorised_triangulation_matches_the_trusted_formula():
    cx, cy = CAMERA.principal_point
    u, v, d = 200.0, 50.0, 14.5
    point = stereo.points_from_disparity(CAMERA, np.array([d]), np.array([u]), np.array([v]))[0]
    head = sgeo.point_from_disparity(u - cx, v - cy, d, CAMERA.focal_px, CAMERA.baseline_m)
    assert point == pytest.approx(CAMERA.pose.head_to_cell(head))


# --- segmentation (§3.2) -------------------------------------------------------------------------------------------

def test_region_expanding_splits_at_disparity_steps_and_follows_ramps():
    disparity = np.zeros((20, 40), np.float32)
    disparity[:, :20] = 10.0
    disparity[:, 20:] = 14.0                                   # a 4 px step
    _, count = stereo.region_expanding(disparity, np.ones_like(disparity, bool), 1.0)
    assert count == 2
    ramp = np.tile(np.arange(40, dtype=np.float32) * 0.5, (20, 1))   # 0.5 px per pixel: one surface
    _, count = stereo.region_expanding(ramp, np.ones_like(ramp, bool), 1.0)
    assert count == 1


def test_region_expanding_ignores_non_candidates_and_nan():
    disparity = np.full((10, 10), 5.0, np.float32)
    disparity[:, 5] = np.nan                                   # an invalid column separates two halves
    labels, count = stereo.region_expanding(disparity, np.ones_like(disparity, bool), 1.0)
    assert count == 2 and (labels[:, 5] == 0).all()


def _disk(shape, center, radius):
    yy, xx = np.mgrid[:shape[0], :shape[1]]
    return (yy - center[0]) ** 2 + (xx - center[1]) ** 2 <= radius ** 2


def test_convex_decomposition_splits_two_touching_blobs():
    mask = _disk((80, 120), (40, 35), 22) | _disk((80, 120), (40, 78), 22)
    pieces = stereo.convex_pieces(mask)
    assert len(pieces) == 2
    assert np.array_equal(np.logical_or.reduce(pieces), mask)
    centers = sorted(np.argwhere(p).mean(axis=0)[1] for p in pieces)
    assert centers[0] == pytest.approx(35, abs=4) and centers[1] == pytest.approx(78, abs=4)


def test_convex_region_stays_whole():
    mask = np.zeros((60, 60), bool)
    mask[10:50, 15:45] = True
    assert len(stereo.convex_pieces(mask)) == 1
    assert len(stereo.convex_pieces(_disk((60, 60), (30, 30), 20))) == 1


def test_l_shape_is_cut_into_convex_pieces():
    mask = np.zeros((80, 80), bool)
    mask[10:70, 10:30] = True
    mask[50:70, 10:70] = True
    pieces = stereo.convex_pieces(mask)
    assert len(pieces) >= 2
    assert np.array_equal(np.logical_or.reduce(pieces), mask)


# --- the monitor on rendered scenes ----------------------------------------------------------------------------------

@pytest.fixture(scope="module")
def monitor():
    mon = stereo.StereoMonitor(CAMERA, GRID, "stereo-1", matcher=MATCHER)
    empties = [render_pair(RIG, [], seed=3, noise_seed=100 + k) for k in range(3)]
    mon.capture_reference([(p.left, p.right) for p in empties])
    return mon


@pytest.fixture(scope="module")
def person_frame(monitor):
    pair = render_pair(RIG, [PERSON_BOX], seed=3, noise_seed=7)
    return pair, monitor.process(pair.left, pair.right, t_ns=1_000, seq=1)


def _cells(mask):
    return set(GRID.cells_of(mask))


def test_empty_scene_is_a_positive_clear_of_the_seen_floor(monitor):
    pair = render_pair(RIG, [], seed=3, noise_seed=55)
    result = monitor.process(pair.left, pair.right, t_ns=5, seq=0)
    assert result.objects == []
    covered = _cells(result.coverage)
    in_view = set(np.flatnonzero(monitor.view.cell_in_view))
    assert covered <= in_view
    assert len(covered) > 0.7 * len(in_view)


def test_box_is_measured_where_it_stands(person_frame):
    pair, result = person_frame
    assert len(result.objects) == 1
    obj = result.objects[0]
    assert obj.height == pytest.approx(PERSON_BOX.height, abs=0.1)               # §3.3 h = Z - Z_floor
    gx, gy, gz = obj.gravity
    assert PERSON_BOX.x0 - 0.1 <= gx <= PERSON_BOX.x1 + 0.1
    assert PERSON_BOX.y0 - 0.1 <= gy <= PERSON_BOX.y1 + 0.1
    assert 0 < gz <= PERSON_BOX.height + 0.1
    assert obj.depth_dx == pytest.approx(PERSON_BOX.x1 - PERSON_BOX.x0, abs=0.2)    # d_x, d_y over the boundary
    assert obj.width_dy == pytest.approx(PERSON_BOX.y1 - PERSON_BOX.y0, abs=0.25)


def test_footprint_over_approximates_the_body(person_frame):
    _, result = person_frame
    obj = result.objects[0]
    footprint = Shape.hull(obj.footprint, result.claim["body"]["objects"][0]["radius"])
    body = Shape.rectangle(PERSON_BOX.x0, PERSON_BOX.y0, PERSON_BOX.x1, PERSON_BOX.y1)
    assert contains(footprint, body)
    body_cells = GRID.rect_mask(PERSON_BOX.x0, PERSON_BOX.y0, PERSON_BOX.x1, PERSON_BOX.y1)
    assert body_cells & ~obj.cells == 0


def test_no_cell_claimed_free_where_a_pixel_sees_the_box(monitor, person_frame):
    """Truth from the renderer: a covered cell outside every object's cells has only bare-floor pixels on it."""
    pair, result = person_frame
    free = result.coverage
    for obj in result.objects:
        free &= ~obj.cells
    sees_box = monitor.view.pixel_cell[(pair.surface != FLOOR) & (monitor.view.pixel_cell >= 0)]
    assert not (set(sees_box.tolist()) & _cells(free))
    # and the floor hidden behind the box (the shadow) is attributed to the object, not free
    assert not (_cells(free) & set(monitor.view.pixel_cell[pair.surface == 0].tolist()))


def test_claim_follows_the_wire_format(person_frame):
    _, result = person_frame
    claim = result.claim
    json.dumps(claim, allow_nan=False)
    assert claim["kind"] == "objects" and claim["source"] == "stereo-1" and claim["seq"] == "1"
    assert isinstance(claim["meta"]["processing_ns"], int) and claim["meta"]["processing_ns"] > 0
    coverage = GRID.parse_mask(claim["body"]["coverage"])
    for entry in claim["body"]["objects"]:
        cells = GRID.parse_mask(entry["cells"])
        assert cells & ~coverage == 0                                # cells are a subset of coverage
        assert 1 <= len(entry["footprint"]) <= 64
        for x, y in entry["footprint"]:
            assert GRID.xmin <= x <= GRID.xmax and GRID.ymin <= y <= GRID.ymax


def test_textureless_patch_is_unknown_not_free(monitor):
    """A blinded region (no texture to match) removes its cells from coverage and reports nothing there."""
    pair = render_pair(RIG, [], seed=3, noise_seed=56)
    left, right = pair.left.copy(), pair.right.copy()
    left[60:180, 100:260] = 128
    right[60:180, 100:260] = 128
    result = monitor.process(left, right, t_ns=5, seq=2)
    blinded = set(monitor.view.pixel_cell[100:140, 160:220].ravel().tolist()) - {-1}
    assert blinded and not (blinded & _cells(result.coverage))


def test_covered_lens_gives_no_coverage(monitor):
    black = np.zeros((RIG.height, RIG.width), np.uint8)
    result = monitor.process(black, black, t_ns=5, seq=3)
    assert result.coverage == 0 and result.objects == []


@pytest.mark.parametrize("left, right, match", [
    (np.zeros((240, 320), np.float32), np.zeros((240, 320), np.float32), "uint8"),
    (np.zeros((100, 320), np.uint8), np.zeros((100, 320), np.uint8), "240 x 320"),
    (np.zeros((240, 320), np.uint8), np.zeros((240, 321), np.uint8), "240 x 320"),
    (np.zeros((240, 320, 4), np.uint8), np.zeros((240, 320, 4), np.uint8), "H x W"),
])
def test_bad_frames_raise_naming_the_problem(monitor, left, right, match):
    with pytest.raises(ValueError, match=match):
        monitor.process(left, right, t_ns=5, seq=4)


def test_bad_settings_raise():
    with pytest.raises(ValueError, match="multiple of 16"):
        stereo.MatcherSettings(num_disparities=50)
    with pytest.raises(ValueError, match="odd"):
        stereo.MatcherSettings(block_size=4)
    with pytest.raises(ValueError):
        stereo.StereoMonitor(CAMERA, GRID, "s", change_px=0)


def test_depth_error_at_cell_distances_from_measured_disparity_error():
    # the 3D error that a 0.18 px median / 2 px gross disparity error means for this head at 2-5 m
    for z in (2.0, 3.0, 4.0, 5.0):
        assert sgeo.depth_error(z, 1.0, CAMERA.focal_px, CAMERA.baseline_m) == pytest.approx(
            z * z / (CAMERA.focal_px * CAMERA.baseline_m))
