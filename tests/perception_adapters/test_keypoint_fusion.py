"""Keypoint depth fusion (seed 002 §5) against its equations and against synthetic tracks with known truth.

Oracles: seed 002 eq. 1-3 and its hyper-parameters worked by hand; the analytic lag of a median and of exponential
smoothing on a ramp; the rendered skeleton's true positions (walking, standing, a fast walk-in, detector glitches).
"""
from __future__ import annotations

import math
from functools import lru_cache

import numpy as np
import pytest

from models.grid import Grid
from perception_adapters.depth_repair import repair_depth
from perception_adapters.keypoint_fusion import (DepthFilter, FusionSettings, KeypointFusionAdapter, PersonKeypoints,
                                                 StereoRig, filter_delay_frames, fuse_depth, triangulation_weight,
                                                 window_mean, zscore_keep)
from workcell.sim.keypoint_tracks import StereoHead, render_track, standing, straight

HEAD = StereoHead()
RIG = StereoRig(HEAD.focal_px, HEAD.cx, HEAD.cy, HEAD.baseline_m, HEAD.width, HEAD.height, HEAD.pose)
GRID = Grid(0.0, 0.0, 10.0, 6.0, 0.1)
HAZARD = (1.0, 3.0)          # the machine the person walks towards (the camera stands behind it)
FPS = 30.0


def adapter(**kw) -> KeypointFusionAdapter:
    return KeypointFusionAdapter("kp", GRID, RIG, FusionSettings(**kw))


def run(frames, ad, drop=()):
    claims = []
    for k, f in enumerate(frames):
        persons = [] if k in drop else [PersonKeypoints("p", f.left, f.right)]
        claims.append(ad.snapshot(persons, f.depth, f.t_ns))
    return claims


def true_depths(frame) -> np.ndarray:
    return np.array([HEAD.pose.cell_to_head(tuple(p))[2] for p in frame.truth])


def dist_to_convex(poly, p):
    """Distance from p to a CCW convex polygon (0 inside), independent of the library code."""
    if len(poly) >= 3 and all((b[0] - a[0]) * (p[1] - a[1]) - (b[1] - a[1]) * (p[0] - a[0]) >= 0
                              for a, b in zip(poly, poly[1:] + poly[:1])):
        return 0.0
    best = math.inf
    for a, b in zip(poly, poly[1:] + poly[:1]):
        ex, ey = b[0] - a[0], b[1] - a[1]
        t = 0.0 if ex == ey == 0 else max(0.0, min(1.0, ((p[0] - a[0]) * ex + (p[1] - a[1]) * ey) / (ex * ex + ey * ey)))
        best = min(best, math.hypot(p[0] - a[0] - t * ex, p[1] - a[1] - t * ey))
    return best


def reported_distance(claim, point):
    objs = claim["body"]["objects"]
    return min((max(0.0, dist_to_convex(o["footprint"], point) - o["radius"]) for o in objs), default=math.inf)


def true_distance(frame, point):
    return min(math.hypot(x - point[0], y - point[1]) for x, y, _ in frame.truth)


@lru_cache(maxsize=None)
def walking():
    return render_track(straight((5.0, 3.5), (2.0, 2.7), 1.4), 66, seed=1)


@lru_cache(maxsize=None)
def walk_in():
    return render_track(straight((7.0, 3.0), (1.6, 3.0), 2.5), 66, seed=2)


@lru_cache(maxsize=None)
def still():
    return render_track(standing(4.0, 3.2), 60, seed=3)


# -- seed 002 eq. 1-3 and the hyper-parameters -------------------------------------------------------------------

def test_hybrid_weight_and_final_depth_follow_eq_1_to_3():
    assert triangulation_weight(15.0) == 0.5 and triangulation_weight(30.0) == 1.0
    assert triangulation_weight(60.0) == 1.0                      # min(1, ...)
    depth, w = fuse_depth(2.0, 2.4, 15.0)                         # 0.5 * 2.0 + 0.5 * 2.4
    assert (depth, w) == (pytest.approx(2.2), 0.5)
    depth, w = fuse_depth(1.0, 1.3, 45.0)                         # w_tri = 1: triangulation only
    assert (depth, w) == (1.0, 1.0)
    assert fuse_depth(None, 3.1, None) == (3.1, 0.0) and fuse_depth(2.9, None, 10.0) == (2.9, 1.0)
    assert fuse_depth(None, None, None) == (None, 0.0)


def flat_depth(value=3.0):
    return np.full((RIG.height, RIG.width), value, np.float32)


def one_keypoint(dy: float, disparity: float):
    left = np.array([[320.0, 200.0]])
    right = np.array([[320.0 - disparity, 200.0 + dy]])
    return PersonKeypoints("x", left, right)


def test_epipolar_tolerance_is_10_pixels():
    depth = flat_depth(3.0)
    usable = np.ones(depth.shape, bool)
    ad = adapter()
    accepted = ad.measure(one_keypoint(10.0, 15.0), depth, usable)[0]
    refused = ad.measure(one_keypoint(10.5, 15.0), depth, usable)[0]
    assert accepted.w_tri == 0.5
    d_tri = RIG.focal_px * RIG.baseline_m / 15.0
    assert accepted.depth == pytest.approx(0.5 * d_tri + 0.5 * 3.0)
    assert (refused.w_tri, refused.depth) == (0.0, 3.0)           # depth map only


def test_depth_window_is_the_mean_of_the_5x5_measured_pixels():
    depth = np.arange(RIG.height * RIG.width, dtype=np.float32).reshape(RIG.height, RIG.width) / 1000
    usable = np.ones(depth.shape, bool)
    assert window_mean(depth, usable, 100.4, 50.6, 5) == pytest.approx(depth[49:54, 98:103].mean())
    usable[51, 100] = False                                        # an unmeasured pixel is not averaged in
    expected = np.delete(depth[49:54, 98:103].ravel(), 12).mean()
    assert window_mean(depth, usable, 100.0, 51.0, 5) == pytest.approx(expected)
    assert window_mean(depth, np.zeros_like(usable), 100.0, 51.0, 5) is None


def test_zscore_threshold_2_5_by_hand():
    # nine at 2.0 and one at 5.0: mean 2.3, std 0.9, z(5.0) = 3.0 > 2.5, z(2.0) = 0.33
    assert zscore_keep([2.0] * 9 + [5.0], 2.5) == [True] * 9 + [False]
    # one at 3.0 among nine 2.0: mean 2.1, std 0.3, z = 3.0: out whatever the size of the jump
    assert zscore_keep([2.0] * 9 + [3.0], 2.5)[-1] is False
    # four values 2, 2, 2, 3: mean 2.25, std 0.433, z(3) = 1.73: kept (few values cannot reach 2.5)
    assert all(zscore_keep([2.0, 2.0, 2.0, 3.0], 2.5))


def test_alpha_must_lie_in_the_seed_range():
    with pytest.raises(ValueError, match="0.80, 0.90"):
        FusionSettings(alpha=0.79)
    with pytest.raises(ValueError, match="0.80, 0.90"):
        FusionSettings(alpha=0.95)
    FusionSettings(alpha=0.80), FusionSettings(alpha=0.90)


# -- the temporal filters and their delay ------------------------------------------------------------------------

def test_median_and_exponential_smoothing_lag_on_a_ramp_match_the_analytic_values():
    """Median of the last 7 samples of a ramp lags (7 - 1) / 2 = 3 frames; exponential smoothing with weight a
    on the new value lags (1 - a) / a frames more (0.176 for a = 0.85)."""
    settings = FusionSettings()
    filt = DepthFilter(settings)
    step = 0.05
    outputs = [filt.update(5.0 - step * k) for k in range(80)]
    lag_frames = (outputs[-1] - (5.0 - step * 79)) / step
    assert lag_frames == pytest.approx(3 + 0.15 / 0.85, abs=0.01)
    assert filter_delay_frames(settings)["median+exponential"] == pytest.approx(3 + 0.15 / 0.85)
    assert not filt.locked


def test_stationary_lock_after_five_stable_windows_uses_0_98_and_0_02():
    filt = DepthFilter(FusionSettings())
    values = [3.0, 3.01, 2.99, 3.0, 3.005, 2.995, 3.0]            # first full window: stable window 1
    for v in values:
        filt.update(v)
    for k in range(3):                                           # windows 2..4
        filt.update(3.0)
        assert not filt.locked
    before = filt.output
    filt.update(3.01)                                            # window 5: locked
    assert filt.locked
    median = float(np.median(list(filt.history)))
    assert filt.output == pytest.approx(0.98 * before + 0.02 * median)
    filt.update(3.5)                                             # movement: the window is no longer stable
    assert not filt.locked and filt.stable_windows == 0


def test_added_delay_is_reported_in_nanoseconds_for_the_cell_sizing():
    delays = adapter().added_delay_ns(frame_period_ns=33_333_333)
    assert delays["median"] == pytest.approx(100_000_000, abs=2)  # 3 frames at 30 fps
    assert delays["median+exponential"] == pytest.approx(105_882_353, abs=2)


# -- synthetic tracks: accuracy against truth (cf. seed 002 Table 1) ----------------------------------------------

def depth_errors(frames, ad, drop=()):
    raw, filtered = [], []
    run_claims = []
    for k, f in enumerate(frames):
        persons = [] if k in drop else [PersonKeypoints("p", f.left, f.right)]
        run_claims.append(ad.snapshot(persons, f.depth, f.t_ns))
        truth = true_depths(f)
        for j, (r, s) in ad.last_depths.get("p", {}).items():
            raw.append(r - truth[j])
            filtered.append(s - truth[j])
    return np.array(raw), np.array(filtered), run_claims


def mae_rmse_cm(errors):
    return 100 * np.abs(errors).mean(), 100 * np.sqrt((errors ** 2).mean())


def test_walking_track_depth_error_beside_seed_002_table_1():
    """Seed 002 Table 1 reports 2.9..8.6 cm MAE and 4.3..12.5 cm RMSE. Here (0.7 px keypoint jitter per image,
    f = 450 px, b = 7.5 cm, 2-5 m) the disparity noise dominates eq. 3 whenever w_tri > 0; the hybrid must still beat
    triangulation alone, which is what eq. 1-3 are for, and stay within Table 1's worst RMSE."""
    frames = walking()
    raw, filtered, _ = depth_errors(frames, adapter())
    mae, rmse = mae_rmse_cm(raw)
    tri_only = []
    for f in frames:
        truth = true_depths(f)
        for j, (l, r) in enumerate(zip(f.left, f.right)):
            if 0 <= l[0] <= RIG.width - 1 and 0 <= l[1] <= RIG.height - 1 and l[0] > r[0]:
                tri_only.append(RIG.focal_px * RIG.baseline_m / (l[0] - r[0]) - truth[j])
    assert mae < mae_rmse_cm(np.array(tri_only))[0]
    assert rmse < 12.5
    assert mae_rmse_cm(filtered)[0] < 15.0      # filtered lags ~3.2 frames x 4.7 cm/frame behind the walker


def test_standing_person_locks_and_the_filter_reduces_jitter():
    raw, filtered, _ = depth_errors(still(), adapter())
    n = len(raw)
    assert np.std(filtered[n // 2:]) < 0.5 * np.std(raw[n // 2:])
    assert mae_rmse_cm(filtered[n // 2:])[0] < mae_rmse_cm(raw[n // 2:])[0]


def test_a_fast_walk_in_is_never_hidden_by_the_filters():
    """2.5 m/s straight at the machine: the filtered depth lags, the reported extent does not."""
    frames = walk_in()
    raw, filtered, claims = depth_errors(frames, adapter(hazard=(HAZARD,)))
    assert np.mean(filtered) > 0.15                              # the filter alone would report the person late
    for frame, claim in zip(frames, claims):
        assert reported_distance(claim, HAZARD) <= true_distance(frame, HAZARD)


def test_glitches_away_from_the_machine_are_suppressed_towards_it_reported():
    base = dict(path=straight((6.0, 3.0), (3.0, 3.0), 1.0), n_frames=45, glitch_frames=(25, 26), seed=4)
    away = render_track(**base, glitch_shift_px=6.0)             # smaller disparity: jumps far away
    towards = render_track(**base, glitch_shift_px=-6.0)         # larger disparity: jumps nearer
    claims_away = run(away, adapter(hazard=(HAZARD,)))
    claims_towards = run(towards, adapter(hazard=(HAZARD,)))
    for k in (25, 26):
        far_edge = max(x for o in claims_away[k]["body"]["objects"] for x, _ in o["footprint"])
        true_far = max(x for x, _, _ in away[k].truth)
        assert far_edge < true_far + 0.6                         # the far glitch is not in the extent
        assert reported_distance(claims_away[k], HAZARD) <= true_distance(away[k], HAZARD)
        # towards the machine: the glitch is reported (a false alarm is the safe failure)
        assert reported_distance(claims_towards[k], HAZARD) < true_distance(towards[k], HAZARD) - 0.5


def test_a_lost_person_coasts_with_a_growing_radius_then_disappears():
    frames = walking()[:30]
    ad = adapter(coast_frames=3)
    claims = run(frames, ad, drop=(20, 21, 22, 23))
    radii = [claims[k]["body"]["objects"][0]["radius"] for k in (19, 20, 21, 22)]
    assert radii[1] == pytest.approx(radii[0] + 2.0 / FPS, abs=1e-3)
    assert radii[3] == pytest.approx(radii[0] + 3 * 2.0 / FPS, abs=1e-3)
    assert claims[23]["body"]["objects"] == []
    for k in (20, 21, 22):
        assert reported_distance(claims[k], HAZARD) <= true_distance(frames[k], HAZARD)


def test_depth_holes_fall_back_on_triangulation_and_repair_is_optional_input():
    frames = render_track(straight((5.0, 3.0), (3.0, 3.0), 1.0), 40, holes=tuple(range(20, 30)), seed=5)
    ad = adapter()
    for f in frames:
        claim = ad.snapshot([PersonKeypoints("p", f.left, f.right)], repair_depth(f.depth), f.t_ns)
        assert reported_distance(claim, HAZARD) <= true_distance(f, HAZARD)


def test_no_depth_at_all_reports_the_whole_viewing_ray():
    f = walking()[10]
    nothing = np.full(f.depth.shape, np.nan, np.float32)
    claim = adapter().snapshot([PersonKeypoints("p", f.left, None)], nothing, f.t_ns)
    (obj,) = claim["body"]["objects"]
    for x, y, _ in f.truth[:13]:                                 # the keypoints inside the image
        assert dist_to_convex(obj["footprint"], (x, y)) <= obj["radius"] + 0.05
    xs = [p[0] for p in obj["footprint"]]
    assert min(xs) < 1.0 and max(xs) > 7.0                        # anywhere from 0.5 m to 8 m


# -- the claim and its coverage ----------------------------------------------------------------------------------

def test_objects_are_human_evidence_and_inside_the_floor():
    claim = run(walking()[:5], adapter())[-1]
    (obj,) = claim["body"]["objects"]
    assert obj["class"] == "human" and obj["human_evidence"] is True
    assert all(0 <= x <= 10 and 0 <= y <= 6 for x, y in obj["footprint"])
    assert isinstance(claim["meta"]["processing_ns"], int)
    coverage = GRID.parse_mask(claim["body"]["coverage"])
    assert GRID.parse_mask(obj["cells"]) & ~coverage == 0


def brute_force_view(index, depth, usable):
    """A cell is resolved if its 8 corners (floor and 1.8 m) project into the image, it lies within range, and
    the measured depth at each floor corner reaches the floor (per-point projection with the trusted pose)."""
    x0, y0, x1, y1 = GRID.cell_bounds(index)
    cam = HEAD.pose.head_to_cell((-HEAD.baseline_m / 2, 0.0, 0.0))
    for x, y in ((x0, y0), (x1, y0), (x1, y1), (x0, y1)):
        if not 0.5 <= math.hypot(x - cam[0], y - cam[1]) <= 8.0:
            return False
        for z in (0.0, 1.8):
            head = HEAD.pose.cell_to_head((x, y, z))
            if head[2] <= 0:
                return False
            u = HEAD.focal_px * (head[0] + HEAD.baseline_m / 2) / head[2] + HEAD.cx
            v = HEAD.focal_px * head[1] / head[2] + HEAD.cy
            if not (0 <= u <= HEAD.width - 1 and 0 <= v <= HEAD.height - 1):
                return False
            if z == 0.0:
                col, row = int(round(u)), int(round(v))
                if not usable[row, col] or depth[row, col] < head[2] - 0.10:
                    return False
    return True


def test_coverage_is_the_floor_in_view_and_holes_remove_the_cells_behind_them():
    depth = HEAD.background_depth()
    depth[250:330, 250:400] = np.nan                              # a region without depth (seed 002 Fig. 7)
    ad = adapter()
    claim = ad.snapshot([], depth, t_ns=1)
    coverage = GRID.parse_mask(claim["body"]["coverage"])
    usable = np.isfinite(depth) & (depth > 0)
    rng = np.random.default_rng(0)
    for index in rng.choice(GRID.ncells, 400, replace=False):
        assert bool(coverage >> int(index) & 1) == brute_force_view(int(index), depth, usable), index
    full = GRID.parse_mask(ad.snapshot([], HEAD.background_depth(), t_ns=2)["body"]["coverage"])
    assert coverage & ~full == 0 and bin(full & ~coverage).count("1") > 20


def test_inpainted_depth_is_not_evidence_of_the_floor():
    depth = HEAD.background_depth()
    depth[250:330, 250:400] = 0.0
    repaired = repair_depth(depth)
    with_holes = GRID.parse_mask(adapter().snapshot([], repaired, t_ns=1)["body"]["coverage"])
    measured_only = GRID.parse_mask(adapter().snapshot([], depth, t_ns=1)["body"]["coverage"])
    assert with_holes == measured_only


def test_bad_input_is_refused():
    ad = adapter()
    f = walking()[0]
    with pytest.raises(ValueError, match="depth map shape"):
        ad.snapshot([], np.zeros((10, 10), np.float32), 1)
    with pytest.raises(ValueError, match="float depth map"):
        ad.snapshot([], np.zeros((RIG.height, RIG.width), np.uint16), 1)
    with pytest.raises(ValueError, match=r"\(K, 2\)"):
        ad.snapshot([PersonKeypoints("p", f.left[:, :1])], f.depth, 1)
    with pytest.raises(ValueError, match="counts differ"):
        ad.snapshot([PersonKeypoints("p", f.left, f.right[:5])], f.depth, 1)
    with pytest.raises(ValueError, match="twice"):
        ad.snapshot([PersonKeypoints("p", f.left), PersonKeypoints("p", f.left)], f.depth, 1)
