"""Seed 001 §3.2 depth-change adapter against generated scenes with known ground truth (DESIGN §6).

Oracles: the positions and sizes we placed in the virtual room, the renderer's noise-free surfaces, the seed's
camera mount (eq. 11-12), the per-pixel Python reference, and the kernel's own claim validation."""
from __future__ import annotations

import math
from pathlib import Path

import cv2
import numpy as np
import pytest

from kernel import wire
from kernel.config import CellConfig
from kernel.validate import Rejection, check_claim
from models.geometry import Shape, point_distance
from perception_adapters._seed001_reference import reference_analyse
from perception_adapters.camera_pose import (CameraPose, Intrinsics, seed001_mount, seed001_robot_in_camera)
from perception_adapters.depth_change import DepthChangeAdapter, DepthChangeConfig, clip_to_rect
from tests.perception_adapters.seed001_scenes import (GRID, ROBOT, ROOM, adapter, bits, camera, horizontal_gap,
                                                      true_nearest_distance, visible_floor_cells)
from workcell.sim.depth_camera import Box, DepthNoise, Room, person, trolley

CELL_TOML = Path(__file__).resolve().parents[2] / "workcell" / "cells" / "seed001.toml"
NEAREST_TOL_M = 0.10      # eq. 9-10 nearest distance vs the true visible surface (pixel size, the gate at the feet)
NOISE_PER_M2 = DepthNoise().sigma_per_m2


def nearest_ok(measured: float, truth: float, depth_m: float) -> bool:
    """The nearest point may come out nearer than the truth by the tolerance plus 4 sigma of the depth noise at that
    range (a minimum over thousands of noisy points is biased towards the camera), never farther than the tolerance."""
    return truth - NEAREST_TOL_M - 4 * NOISE_PER_M2 * depth_m ** 2 <= measured <= truth + NEAREST_TOL_M
FOOT_TOL_M = 0.35         # footprint distance to the robot: at most this much nearer than the truth, never farther


@pytest.fixture(scope="module")
def cam():
    return camera()


@pytest.fixture(scope="module")
def rng():
    return np.random.default_rng(2024)


@pytest.fixture(scope="module")
def ad(cam, rng):
    return adapter(cam, rng)


# -- camera pose (eq. 11-12) -----------------------------------------------------------------------------------------

def test_seed_mount_puts_the_robot_where_eq_11_12_say():
    pose = seed001_mount()
    assert np.allclose(pose.position, [0.0, -0.9, 2.5])
    # x1 = 0 (shared x axis); the trigonometric closed form agrees with the rigid transform.
    assert np.allclose(pose.to_camera(np.array(ROBOT)), seed001_robot_in_camera(), atol=1e-9)
    x1, y1, z1 = seed001_robot_in_camera()
    assert x1 == 0.0 and math.isclose(math.hypot(y1, z1), math.hypot(0.9, 2.5))


def test_optical_axis_meets_the_floor_at_45_degrees():
    pose = seed001_mount()
    hit = pose.floor_hits(np.array([0.0, 0.0, 1.0]))
    assert np.allclose(hit, [0.0, -0.9 + 2.5, 0.0])      # tan 45 = 1: 2.5 m ahead of the camera


def test_pose_round_trip_and_rejects_non_rotations():
    pose = CameraPose.looking((1.0, 2.0, 3.0), 0.3, 0.7)
    p = np.random.default_rng(0).normal(size=(20, 3))
    assert np.allclose(pose.to_camera(pose.to_cell(p)), p)
    with pytest.raises(ValueError):
        CameraPose(np.diag([1.0, 1.0, -1.0]), np.zeros(3))


# -- empty scenes and coverage -----------------------------------------------------------------------------------------

def test_empty_scene_is_a_positive_clear_of_what_the_camera_saw(cam, ad, rng):
    frame = cam.render(ROOM, [], rng)
    snap = ad.process(frame.xyz, 1_000)
    assert snap.blobs == [] and snap.claim["body"]["objects"] == []
    truth = visible_floor_cells(cam, frame)
    assert snap.coverage & ~truth == 0                    # never claims a cell it cannot see
    assert bits(snap.coverage) >= 0.8 * bits(truth)       # and sees most of what is visible


def test_nan_region_shrinks_coverage_instead_of_clearing_it(cam, ad, rng):
    clean = ad.process(cam.render(ROOM, [], rng).xyz, 2_000)
    glare = (200, 100, 420, 300)
    frame = cam.render(ROOM, [], rng, nan_regions=[glare])
    snap = ad.process(frame.xyz, 2_100)
    assert snap.blobs == []
    assert bits(snap.coverage) < bits(clean.coverage) - 100
    # every cell whose pixels are all inside the glare is not covered
    hits = cam.pose.floor_hits(cam.intrinsics.rays()[glare[1]:glare[3], glare[0]:glare[2]])
    inner = cam.pose.floor_hits(cam.intrinsics.rays()[glare[1] + 20:glare[3] - 20, glare[0] + 20:glare[2] - 20])
    for x, y in inner.reshape(-1, 3)[::97, :2]:
        i = GRID.cell_index(float(x), float(y))
        if i is not None:
            assert not snap.coverage >> i & 1
    assert hits.size


def test_all_nan_frame_reports_nothing_seen(cam, ad):
    xyz = np.full((376, 672, 3), np.nan, np.float32)
    snap = ad.process(xyz, 3_000)
    assert snap.coverage == 0 and snap.claim["body"]["coverage"] == "0" and snap.claim["body"]["objects"] == []


# -- objects -----------------------------------------------------------------------------------------------------------

@pytest.mark.parametrize("scene", [
    [person(0.6, 2.0)],
    [person(-1.2, 3.2), trolley(1.2, 2.5, yaw=0.4)],
    [person(1.5, 4.5, height=1.6), person(-1.5, 1.5)],
])
def test_people_and_trolleys_are_found_where_they_were_placed(cam, ad, rng, scene):
    frame = cam.render(ROOM, scene, rng)
    snap = ad.process(frame.xyz, 4_000)
    assert len(snap.blobs) == len(scene)
    for k, obj in enumerate(scene):
        ys, xs = np.nonzero(frame.object_index == k)
        blob = next(b for b in snap.blobs if b.bbox[0] <= xs.mean() <= b.bbox[0] + b.bbox[2]
                    and b.bbox[1] <= ys.mean() <= b.bbox[1] + b.bbox[3])
        assert nearest_ok(blob.nearest_distance_m, true_nearest_distance(cam, frame, k), blob.mean_depth_m)
        gap = point_distance(Shape.hull(blob.footprint, ad.config.footprint_margin_m), ROBOT[0], ROBOT[1])
        truth = horizontal_gap(obj)
        assert truth - FOOT_TOL_M <= gap <= truth + 0.02
        cx, cy = Shape.hull(blob.footprint).centroid()
        assert math.hypot(cx - obj.x, cy - obj.y) <= 0.5
        assert blob.cells & ~snap.coverage == 0


def test_object_cells_include_its_footprint_and_the_floor_it_hides(cam, ad, rng):
    p = person(0.0, 2.5)
    frame = cam.render(ROOM, [p], rng)
    snap = ad.process(frame.xyz, 5_000)
    (blob,) = snap.blobs
    assert blob.cells >> GRID.cell_index(p.x, p.y) & 1
    behind = GRID.cell_index(0.0, 3.6)          # the floor right behind a 1.75 m person, hidden by the body
    assert blob.cells >> behind & 1 and snap.coverage >> behind & 1


# -- the NaN-speckle rule --------------------------------------------------------------------------------------------

def test_speckle_and_flying_pixels_do_not_become_a_swarm_of_objects(cam, rng):
    heavy = DepthNoise(sigma_per_m2=0.002, speckle_rate=0.01, halo_rate=1.0)
    ad = adapter(cam, rng)
    for t in range(5):
        snap = ad.process(cam.render(ROOM, [], rng, noise=heavy).xyz, 10_000 + t)
        assert snap.blobs == [], [b.bbox for b in snap.blobs]
        assert snap.n_dropped_blobs > 100        # there was plenty of speckle to drop


def test_speckle_does_not_hide_a_capability_sized_object_far_away(cam, rng):
    """A 0.10 m post (the detection capability) at the far end of the cell, under heavy speckle."""
    heavy = DepthNoise(sigma_per_m2=0.002, speckle_rate=0.01, halo_rate=1.0)
    ad = adapter(cam, rng)
    post = Box(0.5, 5.0, 0.10, 0.10, 0.6)
    for t in range(3):
        frame = cam.render(ROOM, [post], rng, noise=heavy)
        snap = ad.process(frame.xyz, 11_000 + t)
        ys, xs = np.nonzero(frame.object_index == 0)
        assert any(b.bbox[0] <= xs.mean() <= b.bbox[0] + b.bbox[2] for b in snap.blobs)


def test_nan_holes_inside_a_person_do_not_split_or_hide_them(cam, ad, rng):
    p = person(0.8, 2.2)
    frame = cam.render(ROOM, [p], rng, noise=DepthNoise(speckle_rate=0.0))
    xyz = frame.xyz.copy()
    body = frame.object_index == 0
    holes = body & (rng.random(body.shape) < 0.3)        # 30 % of the body's pixels fail to match
    xyz[holes] = np.nan
    snap = ad.process(xyz, 12_000)
    assert len(snap.blobs) == 1
    (blob,) = snap.blobs
    assert nearest_ok(blob.nearest_distance_m, true_nearest_distance(cam, frame, 0), blob.mean_depth_m)
    assert blob.n_bridged > 0


def test_too_many_blobs_drop_the_farthest_and_uncover_them(cam, rng):
    posts = [Box(-2.45 + 0.7 * i, 1.0 + 0.6 * i, 0.2, 0.2, 0.8) for i in range(8)]
    ad = adapter(cam, rng, DepthChangeConfig(max_objects=5))
    frame = cam.render(ROOM, posts, rng)
    snap = ad.process(frame.xyz, 13_000)
    assert len(snap.blobs) == 5
    kept = {round(b.nearest_distance_m, 6) for b in snap.blobs}
    truths = sorted(true_nearest_distance(cam, frame, k) for k in range(len(posts)) if (frame.object_index == k).any())
    assert len(truths) == len(posts)
    assert max(kept) <= truths[4] + NEAREST_TOL_M        # the five nearest were kept
    # a dropped object's pixels are not claimed as seen floor: every cell most of whose looking pixels end on the
    # farthest post well past the gate (placed truth: the renderer's first hit) is left uncovered
    empty_z, _ = cam.trace(ROOM, [])
    dropped = (frame.object_index == len(posts) - 1) & (empty_z - frame.depth_true > 0.5)   # well past the gate
    cell_of_px = ad._ref.cell_of_px
    hidden = [c for c in np.unique(cell_of_px[dropped]) if c >= 0
              and np.count_nonzero(dropped & (cell_of_px == c)) >= 0.5 * np.count_nonzero(cell_of_px == c)]
    assert hidden
    for c in hidden:
        assert not snap.coverage >> int(c) & 1


# -- seed fidelity ---------------------------------------------------------------------------------------------------

def test_seed_otsu_can_erase_a_low_trolley(cam, rng):
    """Seed 001 applies Otsu after the noise gate; with a tall person and a low trolley the threshold lands
    between them and the trolley vanishes. The default binarization keeps every pixel past the gate."""
    scene = [person(-1.0, 4.8, height=1.9), person(1.0, 5.0, height=1.9), trolley(0.0, 1.6, 0.8, 0.5, 0.35)]
    ad_seed = adapter(cam, rng, DepthChangeConfig(binarize="seed_otsu"))
    ad_gate = adapter(cam, rng)
    frame = cam.render(ROOM, scene, rng)
    seed, gate = ad_seed.process(frame.xyz, 14_000), ad_gate.process(frame.xyz, 14_000)
    ys, xs = np.nonzero(frame.object_index == 2)

    def found(snap):
        return any(b.bbox[0] <= xs.mean() <= b.bbox[0] + b.bbox[2] and b.bbox[1] <= ys.mean() <= b.bbox[1] + b.bbox[3]
                   for b in snap.blobs)
    assert found(gate) and not found(seed)


def test_fast_adapter_agrees_with_the_per_pixel_reference(rng):
    """The per-pixel reference implements the plain 80 % coverage rule: compared with the speckle rule off; with it
    on, coverage can only gain cells (the rule discounts isolated unresolved pixels, never adds unresolved ones)."""
    cam = camera(168, 94)
    ad = adapter(cam, rng, DepthChangeConfig(speckle_rule=False))
    ad_speckle = DepthChangeAdapter("cam1", GRID, cam.intrinsics, cam.pose, ROBOT)
    ad_speckle.record_reference(ad.reference)
    for k, scene in enumerate([[], [person(0.5, 2.0), trolley(-1.5, 3.0)], [person(-0.5, 1.2)]]):
        frame = cam.render(ROOM, scene, rng, nan_regions=[(60, 20, 70, 50)])
        snap = ad.process(frame.xyz, 15_000 + k)
        ref = reference_analyse(ad, frame.xyz)
        assert [b.n_changed for b in snap.blobs] == [b["n_changed"] for b in ref["blobs"]]
        for fast, slow in zip(snap.blobs, ref["blobs"]):
            assert math.isclose(fast.nearest_distance_m, slow["nearest_distance_m"], abs_tol=1e-5)
        attributed = 0
        for b in snap.blobs:
            attributed |= b.cells
        assert ref["coverage"] & ~snap.coverage == 0
        assert snap.coverage & ~ref["coverage"] & ~attributed == 0
        assert snap.coverage & ~ad_speckle.analyse(frame.xyz, 15_000 + k).coverage == 0


def test_depth_map_input_gives_the_same_snapshot(cam, ad, rng):
    frame = cam.render(ROOM, [person(0.0, 2.0)], rng)
    a = ad.analyse(frame.xyz, 16_000)
    b = ad.process_depth(np.ascontiguousarray(frame.xyz[..., 2]), 16_000)
    assert a.coverage == b.coverage and [x.n_changed for x in a.blobs] == [x.n_changed for x in b.blobs]


# -- reference refresh -----------------------------------------------------------------------------------------------

def test_reference_refreshes_only_after_the_configured_empty_time(cam, rng):
    ad = adapter(cam, rng, DepthChangeConfig(refresh_after_empty_ns=1_000_000_000))
    p = [person(0.5, 2.5)]
    t = 0
    for _ in range(6):                                        # 1.5 s with a person: never refreshed
        snap = ad.process(cam.render(ROOM, p, rng).xyz, t)
        assert snap.blobs and not snap.reference_refreshed
        t += 300_000_000
    refreshed = []
    for _ in range(5):                                        # then empty: refreshed once 1 s has passed
        refreshed.append(ad.process(cam.render(ROOM, [], rng).xyz, t).reference_refreshed)
        t += 300_000_000
    assert refreshed == [False, False, False, False, True]
    snap = ad.process(cam.render(ROOM, p, rng).xyz, t)        # the person was never absorbed
    assert len(snap.blobs) == 1


# -- bad input and the claim ------------------------------------------------------------------------------------------

def test_bad_frames_raise_clear_errors(cam, ad):
    with pytest.raises(ValueError, match="shape"):
        ad.process(np.zeros((10, 10, 3), np.float32), 0)
    with pytest.raises(ValueError, match="float32"):
        ad.process(np.zeros((376, 672, 3), np.float64), 0)
    with pytest.raises(ValueError, match="t_ns"):
        ad.process(np.zeros((376, 672, 3), np.float32), -1)
    fresh = DepthChangeAdapter("cam1", GRID, cam.intrinsics, cam.pose)
    with pytest.raises(ValueError, match="reference"):
        fresh.process(np.zeros((376, 672, 3), np.float32), 0)
    other = Intrinsics.from_fov(672, 376, 90.0, 60.0)
    with pytest.raises(ValueError, match="intrinsics"):
        DepthChangeAdapter("cam1", GRID, other, cam.pose).record_reference(
            cam.render(ROOM, [], np.random.default_rng(1)).xyz)


def test_claims_pass_the_kernels_validation(cam, rng):
    cfg = CellConfig.from_toml(CELL_TOML.read_text())
    ad = DepthChangeAdapter("cam1", cfg.grid, cam.intrinsics, cam.pose, ROBOT)
    ad.record_reference(cam.render(ROOM, [], rng).xyz)
    t = 1_000_000_000
    for scene in ([], [person(0.5, 2.0), trolley(-1.5, 3.0, yaw=0.3)], [person(2.8, 5.8)]):
        snap = ad.process(cam.render(ROOM, scene, rng).xyz, t)
        src = cfg.source("cam1")
        claim = wire.seal(snap.claim, src.integrity, src.key)         # as the cell configures the source
        checked = check_claim(claim, t + 20_000_000, cfg, None)
        assert not isinstance(checked, Rejection), checked
        assert claim["meta"]["processing_ns"] > 0 and claim["t_ns"] == str(t)
        t += 100_000_000
    assert ad.seq == 3


# -- found end to end in the simulated seed 001 cell ------------------------------------------------------------------
# The simulator's room (workcell/cells/seed001.toml scenarios): the back wall 0.6 m behind the floor grid's edge, the
# camera at half the seed's lowest mode, Gaussian depth noise and the edge NaN band.
SIM_ROOM = Room(-3.0, 3.0, -1.0, 6.0, 3.0)
SIM_NOISE = DepthNoise(sigma_per_m2=0.002, speckle_rate=0.0, halo_rate=0.0, edge_nan_px=8)
# The trolley of scenario s001_1a at t = 4000 ms (its pose on the scripted path), 4.4 m from the camera.
TROLLEY_4S = Box(-1.9485, 4.0235, 1.0, 0.6, 0.5, -1.1325, label="trolley")


def polygon_area(poly) -> float:
    p = np.asarray(poly, dtype=np.float64).reshape(-1, 2)
    return 0.5 * abs(float(np.dot(p[:, 0], np.roll(p[:, 1], 1)) - np.dot(p[:, 1], np.roll(p[:, 0], 1))))


def test_floor_clip_of_a_hull_grazing_the_far_edge_is_that_hull_not_the_floor():
    """The hull the adapter built for the trolley blob at world seed 11, t = 4000 ms (one noise pixel at the far
    wall had joined it). Its top edge runs 0.6 mm beyond y = 6.0, nearly along the floor's edge; the float32
    convex-convex intersection used before returned the whole 38.4 m2 floor for it."""
    hull = np.array([[-1.44403, 3.63308], [-1.45403, 3.69308], [-1.56802, 3.97058], [-2.51802, 6.00058],
                     [-2.52802, 6.00058], [-2.52802, 5.99058], [-2.49802, 4.52058], [-2.38403, 4.24308],
                     [-2.13403, 3.69308], [-2.07403, 3.56308], [-1.99403, 3.40308], [-1.97403, 3.38308],
                     [-1.94403, 3.37308], [-1.93403, 3.37308], [-1.78403, 3.40308], [-1.57403, 3.47308],
                     [-1.44403, 3.62308]])
    clipped = clip_to_rect(hull, GRID.xmin, GRID.ymin, GRID.xmax, GRID.ymax)
    assert len(clipped) >= 3
    assert (clipped[:, 0] >= GRID.xmin).all() and (clipped[:, 0] <= GRID.xmax).all()
    assert (clipped[:, 1] >= GRID.ymin).all() and (clipped[:, 1] <= GRID.ymax).all()
    assert abs(polygon_area(clipped) - polygon_area(hull)) < 1e-4           # only the 0.6 mm sliver is cut
    shape = Shape.hull([tuple(p) for p in clipped])
    for x, y in hull:                                                        # what was inside the floor stays
        if y <= GRID.ymax:
            assert point_distance(shape, x, y) < 1e-9


def test_clip_to_rect_is_the_exact_intersection():
    rng = np.random.default_rng(5)
    for _ in range(200):
        c = rng.uniform(-4, 7, 2)
        pts = c + rng.normal(0, rng.uniform(0.05, 3), (12, 2))
        hull = np.array(Shape.hull([tuple(p) for p in pts]).core)
        clipped = clip_to_rect(hull, GRID.xmin, GRID.ymin, GRID.xmax, GRID.ymax)
        probes = rng.uniform((-4, -1.5), (4, 7), (300, 2))
        inside_hull = np.array([point_distance(Shape.hull([tuple(p) for p in hull]), *p) == 0 for p in probes])
        in_floor = ((probes >= (GRID.xmin, GRID.ymin)) & (probes <= (GRID.xmax, GRID.ymax))).all(axis=1)
        if len(clipped) == 0:
            assert not (inside_hull & in_floor).any()
            continue
        shape = Shape.hull([tuple(p) for p in clipped])
        got = np.array([point_distance(shape, *p) <= 1e-9 for p in probes])
        assert ((inside_hull & in_floor) <= got).all()                       # contains the intersection
        assert (got <= (inside_hull & in_floor)).all()                       # and nothing else


def test_trolley_footprint_stays_near_the_trolley_and_contains_it():
    """Scenario s001_1a's trolley at 4.4 m over 60 noisy frames: background pixels the noise pushes past the gate
    next to its silhouette (the floor 1-2 m behind it) used to join the footprint, stretching it to the far wall.
    Against the placed box: the footprint contains it, and no vertex lies farther from it than the hidden depth
    plus the raster and noise allowance."""
    cam = camera(336, 188, SIM_NOISE)
    rng = np.random.default_rng(11)
    ad = adapter(cam, rng, room=SIM_ROOM)
    truth = Shape.hull([tuple(c) for c in TROLLEY_4S.footprint()])
    beyond = []
    for k in range(60):
        frame = cam.render(SIM_ROOM, [TROLLEY_4S], rng)
        snap = ad.analyse(frame.xyz, k)
        (blob,) = snap.blobs
        body = Shape.hull(blob.footprint, ad.config.footprint_margin_m)
        assert max(point_distance(body, *c) for c in TROLLEY_4S.footprint()) <= 0.02
        beyond.append(max(point_distance(truth, *v) for v in blob.footprint))
        assert blob.cells & ~snap.coverage == 0
    assert max(beyond) <= ad.config.hidden_depth_m + 0.2, max(beyond)


def test_a_lone_pixel_past_the_gate_behind_the_body_gives_cells_not_footprint():
    """Minimal case: one floor pixel next to the trolley's silhouette, 0.4 m nearer than the reference (past the
    gate), 1 m and more behind the body. It joins the blob, so its floor cell is attributed to the object, but it
    is not taken as the body's geometry."""
    cam = camera(336, 188, DepthNoise.none())
    rng = np.random.default_rng(3)
    ad = adapter(cam, rng, room=SIM_ROOM, n_reference=1)
    frame = cam.render(SIM_ROOM, [TROLLEY_4S], rng)
    body = frame.object_index == 0
    ys, xs = np.nonzero(body)
    top = int(ys.min())
    x = int(xs[ys == top][0])
    v, u = top - 1, x                                      # the background pixel just above the silhouette
    assert frame.object_index[v, u] == -1
    xyz = frame.xyz.copy()
    z = float(xyz[v, u, 2]) - 0.4
    xyz[v, u] = cam.intrinsics.rays()[v, u] * z
    snap = ad.analyse(xyz, 0)
    (blob,) = snap.blobs
    point = cam.pose.to_cell(xyz[v, u].astype(np.float64))
    truth = Shape.hull([tuple(c) for c in TROLLEY_4S.footprint()])
    assert point_distance(truth, point[0], point[1]) > 1.0                    # the pixel really lies far behind
    assert point_distance(Shape.hull(blob.footprint), point[0], point[1]) > 0.5
    assert blob.cells >> GRID.cell_index(point[0], point[1]) & 1              # ... but its cell is the object's
    assert max(point_distance(Shape.hull(blob.footprint, 0.05), *c) for c in TROLLEY_4S.footprint()) <= 0.02


def test_footprint_at_the_floor_edge_is_inside_the_floor_in_float64(rng):
    """A box straddling the floor's back edge (y = -0.4, not representable in float32) in the simulator's room:
    every footprint point lies inside the floor, the claim passes the kernel's bounds check, and the footprint
    still contains the part of the box that is on the floor."""
    cfg = CellConfig.from_toml(CELL_TOML.read_text())
    cam = camera(672, 376, DepthNoise(speckle_rate=0.0))
    ad = DepthChangeAdapter("cam1", cfg.grid, cam.intrinsics, cam.pose, ROBOT)
    ad.record_reference(np.stack([cam.render(SIM_ROOM, [], rng).xyz for _ in range(3)]))
    box = Box(1.2, -0.35, 0.4, 0.4, 1.2)
    for k in range(3):
        snap = ad.process(cam.render(SIM_ROOM, [box], rng).xyz, 1_000_000_000 + k)
        (blob,) = snap.blobs
        pts = np.array(blob.footprint)
        assert (pts[:, 1] >= cfg.grid.ymin).all() and (pts[:, 0] >= cfg.grid.xmin).all()
        assert (pts[:, 1] <= cfg.grid.ymax).all() and (pts[:, 0] <= cfg.grid.xmax).all()
        assert pts[:, 1].min() == cfg.grid.ymin                                # clipped, to the floor's edge
        src = cfg.source("cam1")
        checked = check_claim(wire.seal(snap.claim, src.integrity, src.key), 1_000_000_000 + k + 20_000_000, cfg, None)
        assert not isinstance(checked, Rejection), checked
        on_floor = clip_to_rect(box.footprint(), cfg.grid.xmin, cfg.grid.ymin, cfg.grid.xmax, cfg.grid.ymax)
        shape = Shape.hull(blob.footprint, ad.config.footprint_margin_m)
        assert max(point_distance(shape, *c) for c in on_floor) <= 0.02


# -- coverage under NaN speckle ----------------------------------------------------------------------------------------
WATCHED = GRID.mask_of(Shape.circle(0.0, 0.0, 4.5))        # the seed 001 cell's zones (warning radius 4.5 m)


def looking_share(ad, px_mask: np.ndarray) -> dict[int, float]:
    """Per floor cell: the share of the pixels looking at it that lie in px_mask."""
    cell_of_px = ad._ref.cell_of_px
    out = {}
    for c in np.unique(cell_of_px[px_mask]):
        if c >= 0:
            out[int(c)] = np.count_nonzero(px_mask & (cell_of_px == c)) / np.count_nonzero(cell_of_px == c)
    return out


def test_isolated_speckle_does_not_leave_watched_cells_unresolved(cam, rng):
    """The renderer's default speckle (0.2 % of pixels start a 1-9 px hole, half with flying pixels around them)
    on an empty room. Before, almost every frame left watched cells unresolved (the plain 80 % rule, kept here as
    the comparison); now coverage stays within the truly visible floor and watched cells are resolved."""
    speckled = DepthNoise()
    ad = adapter(cam, rng)
    plain = adapter(cam, rng, DepthChangeConfig(speckle_rule=False))
    missing, missing_plain = [], []
    for t in range(6):
        frame = cam.render(ROOM, [], rng, noise=speckled)
        snap, old = ad.analyse(frame.xyz, t), plain.analyse(frame.xyz, t)
        truth = visible_floor_cells(cam, frame)
        assert snap.coverage & ~truth == 0 and snap.blobs == []
        missing.append(bits(WATCHED & truth & ~snap.coverage))
        missing_plain.append(bits(WATCHED & truth & ~old.coverage))
    assert sum(m > 0 for m in missing_plain) >= 3 and sum(missing_plain) >= 6   # the failure, most frames
    assert sum(missing) <= 1, missing


def test_clustered_nan_shrinks_coverage(cam, rng):
    """Forty 8 x 8 px NaN patches (larger than what speckle makes, large enough to hide an object the blob rule
    guarantees) on top of the default speckle: every cell with more than a fifth of its pixels in a patch is
    unresolved, and the patches cost coverage."""
    ad = adapter(cam, rng)
    clean = ad.analyse(cam.render(ROOM, [], rng).xyz, 0)
    corners = np.column_stack([rng.integers(20, 672 - 30, 40), rng.integers(40, 376 - 10, 40)])
    patches = [(int(x), int(y), int(x) + 8, int(y) + 8) for x, y in corners]
    frame = cam.render(ROOM, [], rng, nan_regions=patches)
    snap = ad.analyse(frame.xyz, 1)
    inside = np.zeros((376, 672), bool)
    for x0, y0, x1, y1 in patches:
        inside[y0:y1, x0:x1] = True
    share = looking_share(ad, inside)
    hit = [c for c, f in share.items() if f > 0.21]
    assert len(hit) >= 10
    for c in hit:
        assert not snap.coverage >> c & 1
    assert bits(snap.coverage) <= bits(clean.coverage) - len(hit) // 2


def test_an_object_hidden_by_nan_leaves_its_view_unresolved(cam, rng):
    """A 0.3 m post whose every pixel (and a ring around them) failed to match: no blob can be reported, and the
    cells its pixels look at (placed truth) are not claimed as seen."""
    ad = adapter(cam, rng)
    post = Box(0.5, 3.0, 0.3, 0.3, 1.0)
    frame = cam.render(ROOM, [post], rng)
    body = frame.object_index == 0
    hidden = cv2.dilate(body.astype(np.uint8), np.ones((3, 3), np.uint8)) > 0
    xyz = frame.xyz.copy()
    xyz[hidden] = np.nan
    snap = ad.analyse(xyz, 0)
    assert snap.blobs == []
    share = looking_share(ad, body)
    seen_through = [c for c, f in share.items() if f > 0.21]
    assert seen_through
    for c in seen_through:
        assert not snap.coverage >> c & 1


# -- the per-pixel stages: exact gate, any number of threads ------------------------------------------------------

def test_the_gate_is_exact_at_float32_resolution(cam, rng):
    """Step 8's gate on the float32 depth: |z - ref| >= gate is a change, < gate is not, to the last bit (the
    one-pass bounds of ``_still_bounds`` against the exact float64 difference of the two float32 values)."""
    ad = adapter(cam, rng)
    ref_z, gate = ad._ref.z, ad._gate_z
    ok = ad._ref.valid > 0
    ys, xs = np.nonzero(ok)
    pick = rng.choice(len(ys), 4000, replace=False)
    ys, xs = ys[pick], xs[pick]
    z = ref_z.copy()
    edge = (ref_z[ys, xs].astype(np.float64) + rng.choice([-1.0, 1.0], len(ys)) * gate[ys, xs]).astype(np.float32)
    step = rng.integers(-2, 3, len(ys))                       # up to two float32 steps either side of the gate
    for _ in range(2):
        edge = np.where(step > 0, np.nextafter(edge, np.float32(np.inf)), edge)
        edge = np.where(step < 0, np.nextafter(edge, np.float32(-np.inf)), edge)
        step = step - np.sign(step)
    z[ys, xs] = edge
    xyz = (z[..., None] * ad.intrinsics.rays().astype(np.float32)).astype(np.float32)
    masks = ad._change_masks(xyz)
    diff = np.abs(z[ys, xs].astype(np.float64) - ref_z[ys, xs].astype(np.float64))    # exact
    in_range = (z[ys, xs] >= 0.2) & (z[ys, xs] <= ad.max_change_m)
    assert np.array_equal(masks["changed"][ys, xs] > 0, in_range & (diff >= gate[ys, xs]))
    assert np.array_equal(masks["unchanged"][ys, xs] > 0, in_range & (diff < gate[ys, xs]))
    assert not np.any((masks["unchanged"] > 0) & (masks["valid"] == 0))   # unchanged is always valid
    assert not np.any((masks["unchanged"] > 0) & (masks["changed"] > 0))


@pytest.mark.parametrize("workers", [1, 3, 7])
def test_the_snapshot_does_not_depend_on_the_number_of_threads(cam, rng, workers):
    """Band-parallel stages with halos: 1, 3 and 7 bands give the two-band snapshot exactly, on frames with NaN
    speckle, holes and objects crossing the band borders."""
    heavy = DepthNoise(sigma_per_m2=0.002, speckle_rate=0.01, halo_rate=1.0)
    frames = [cam.render(ROOM, [person(0.6, 1.9), person(-1.3, 2.4), trolley(1.5, 3.2)], rng, noise=heavy),
              cam.render(ROOM, [person(0.0, 2.6), Box(0.5, 5.0, 0.10, 0.10, 0.6)], rng),
              cam.render(ROOM, [], rng, noise=heavy)]
    two = adapter(cam, np.random.default_rng(5), DepthChangeConfig(workers=2, parallel_min_px=0))
    other = adapter(cam, np.random.default_rng(5), DepthChangeConfig(workers=workers, parallel_min_px=0))
    assert np.array_equal(two.reference, other.reference, equal_nan=True)
    for t, frame in enumerate(frames):
        a, b = two.process(frame.xyz, 20_000 + t), other.process(frame.xyz, 20_000 + t)
        assert [blob.__dict__ for blob in a.blobs] == [blob.__dict__ for blob in b.blobs]
        assert (a.coverage, a.n_dropped_blobs, a.valid_fraction) == (b.coverage, b.n_dropped_blobs, b.valid_fraction)
    assert any(len(two.process(f.xyz, 30_000).blobs) >= 2 for f in frames)   # the scenes did have objects


@pytest.mark.parametrize("workers", [0, -1, True, 1.5])
def test_workers_must_be_a_positive_integer(workers):
    with pytest.raises(ValueError, match="workers"):
        DepthChangeConfig(workers=workers, parallel_min_px=0)


@pytest.mark.parametrize("value", [-1, True, 2.5])
def test_parallel_min_px_must_be_a_non_negative_integer(value):
    with pytest.raises(ValueError, match="parallel_min_px"):
        DepthChangeConfig(parallel_min_px=value)
