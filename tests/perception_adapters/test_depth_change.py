"""Seed 001 §3.2 depth-change adapter against generated scenes with known ground truth (DESIGN §6).

Oracles: the positions and sizes we placed in the virtual room, the renderer's noise-free surfaces, the seed's
camera mount (eq. 11-12), the per-pixel Python reference, and the kernel's own claim validation."""
from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest

from kernel import wire
from kernel.config import CellConfig
from kernel.validate import Rejection, check_claim
from models.geometry import Shape, point_distance
from perception_adapters._seed001_reference import reference_analyse
from perception_adapters.camera_pose import (CameraPose, Intrinsics, seed001_mount, seed001_robot_in_camera)
from perception_adapters.depth_change import DepthChangeAdapter, DepthChangeConfig
from tests.perception_adapters.seed001_scenes import (GRID, ROBOT, ROOM, adapter, bits, camera, horizontal_gap,
                                                      true_nearest_distance, visible_floor_cells)
from workcell.sim.depth_camera import Box, DepthNoise, person, trolley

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
    assert bits(snap.coverage) < GRID.ncells              # the floor close under the camera is out of view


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
    far = posts[-1]
    i = GRID.cell_index(far.x, far.y)
    assert not snap.coverage >> i & 1                     # a dropped object's floor is not claimed as seen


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
    cam = camera(168, 94)
    ad = adapter(cam, rng)
    for k, scene in enumerate([[], [person(0.5, 2.0), trolley(-1.5, 3.0)], [person(-0.5, 1.2)]]):
        frame = cam.render(ROOM, scene, rng, nan_regions=[(60, 20, 70, 50)])
        snap = ad.process(frame.xyz, 15_000 + k)
        ref = reference_analyse(ad, frame.xyz)
        assert [b.n_changed for b in snap.blobs] == [b["n_changed"] for b in ref["blobs"]]
        for fast, slow in zip(snap.blobs, ref["blobs"]):
            assert math.isclose(fast.nearest_distance_m, slow["nearest_distance_m"], abs_tol=1e-5)
        footprints = 0
        for b in snap.blobs:
            footprints |= b.footprint_cells
        assert ref["coverage"] & ~snap.coverage == 0
        assert snap.coverage & ~ref["coverage"] & ~footprints == 0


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
        claim = wire.seal(snap.claim, "crc32")
        checked = check_claim(claim, t + 20_000_000, cfg, None)
        assert not isinstance(checked, Rejection), checked
        assert claim["meta"]["processing_ns"] > 0 and claim["t_ns"] == t
        t += 100_000_000
    assert ad.seq == 3
