"""Sensor faults the black channel cannot see (perception_adapters/diagnostics.py): each stage on its own, then the
wrapped seed 001 adapters on frames the simulator renders (a ZED-like camera 2.5 m high, pitched down 45 degrees).

The oracles are physical, not the code: a live sensor's frames differ by its noise (sigma = 0.002 z^2), a frozen one
repeats; a camera pitched up sees floor farther away than commissioned; a covered lens measures nothing; a UWB tag
scatters by Table 3's dispersion, a stuck one repeats its position.
"""
from __future__ import annotations

import math

import numpy as np
import pytest

from kernel import CellConfig
from perception_adapters.camera_pose import CameraPose, Intrinsics
from perception_adapters.depth_change import DepthChangeAdapter
from perception_adapters.diagnostics import (BlindedImage, DiagnosedDepth, DiagnosedPersonDetector, FrozenStream,
                                             InvalidFraction, StaticStructure, StuckTag, person_boxes)
from perception_adapters.person_evidence import PersonDetectorAdapter
from workcell.scenario import CELLS
from workcell.sim import depth_camera as sim

W, H = 168, 94                        # a quarter of the seed's 672 x 376: fast, and the geometry is the same
ROOM = sim.Room(-3.0, 3.0, -1.0, 6.0, 3.0)
NOISE = sim.DepthNoise(sigma_per_m2=0.002, speckle_rate=0.0, halo_rate=0.0, edge_nan_px=0)


def camera(pitch_deg: float = 45.0, yaw_deg: float = 90.0):
    intrinsics = Intrinsics.from_fov(W, H)
    pose = CameraPose.looking((0.0, -0.9, 2.5), math.radians(yaw_deg), math.radians(pitch_deg))
    return intrinsics, pose, sim.DepthCamera(intrinsics, pose, NOISE)


@pytest.fixture(scope="module")
def cell():
    return CellConfig.from_toml((CELLS / "seed001.toml").read_text())


def frames(cam, n, scene=(), seed=1):
    rng = np.random.default_rng(seed)
    return [cam.render(ROOM, list(scene), rng=rng).xyz for _ in range(n)]


# --- FrozenStream ---------------------------------------------------------------------------------------------------
def test_a_live_depth_stream_is_healthy_once_the_window_is_seen():
    _, _, cam = camera()
    stage = FrozenStream(window=4)
    verdicts = [stage.observe(f[..., 2]) for f in frames(cam, 6)]
    assert [v.healthy for v in verdicts] == [False, False, False, True, True, True]
    assert "unproven" in verdicts[0].why and verdicts[0].all_lost


def test_a_repeated_frame_is_frozen_and_a_single_live_frame_does_not_clear_it():
    _, _, cam = camera()
    live = frames(cam, 5)
    stage = FrozenStream(window=4)
    for f in live:
        stage.observe(f[..., 2])
    stuck = [stage.observe(live[-1][..., 2]) for _ in range(3)]      # re-stamped copies of the last frame
    assert [v.healthy for v in stuck] == [True, True, False]          # frozen once the window holds only repeats
    assert "frozen" in stuck[-1].why
    assert stage.observe(live[0][..., 2]).healthy                     # a changing frame: noise is back


def test_noise_below_the_floor_is_frozen_too():
    """A pipeline that adds a tiny dither to a stuck frame is still frozen: the change is below any real sensor's."""
    _, _, cam = camera()
    base = frames(cam, 1)[0][..., 2]
    stage = FrozenStream(window=3, min_noise=1e-4)
    rng = np.random.default_rng(3)
    verdicts = [stage.observe(base + rng.normal(0, 1e-6, base.shape).astype(np.float32)) for _ in range(3)]
    assert not verdicts[-1].healthy


def test_frozen_stream_refuses_a_zero_noise_floor():
    with pytest.raises(ValueError, match="min_noise"):
        FrozenStream(min_noise=0)


# --- StaticStructure --------------------------------------------------------------------------------------------------
def test_a_person_in_view_is_not_a_moved_camera():
    _, _, cam = camera()
    ref = np.nanmedian(np.stack(frames(cam, 3)), axis=0)[..., 2]
    stage = StaticStructure(ref)
    busy = frames(cam, 3, [sim.person(0.5, 2.0), sim.person(-1.0, 3.0), sim.trolley(1.5, 1.5)], seed=5)
    assert all(stage.observe(f[..., 2]).healthy for f in busy)


@pytest.mark.parametrize("pitch,yaw", [(42.0, 90.0), (45.0, 86.0), (45.0, 94.0)])
def test_a_bumped_camera_is_latched_until_recommissioned(pitch, yaw):
    """Pitched up 3 degrees, or turned 4 degrees: the floor and walls appear behind where they were."""
    _, _, cam = camera()
    ref = np.nanmedian(np.stack(frames(cam, 3)), axis=0)[..., 2]
    stage = StaticStructure(ref)
    _, _, bumped = camera(pitch, yaw)
    verdict = stage.observe(frames(bumped, 1, seed=7)[0][..., 2])
    assert not verdict.healthy and verdict.all_lost and "camera moved" in verdict.why
    # latched: even a frame from the old pose does not clear it
    assert not stage.observe(frames(cam, 1, seed=8)[0][..., 2]).healthy
    new_ref = np.nanmedian(np.stack(frames(bumped, 3, seed=9)), axis=0)[..., 2]
    stage.recommission(new_ref)
    assert stage.observe(frames(bumped, 1, seed=10)[0][..., 2]).healthy


# --- InvalidFraction ----------------------------------------------------------------------------------------------------
def test_a_covered_lens_withdraws_all_coverage_and_a_partly_covered_one_within_the_bound_not():
    _, _, cam = camera()
    ref = frames(cam, 1)[0][..., 2]
    stage = InvalidFraction(ref, max_invalid_fraction=0.5)
    covered = np.full_like(ref, np.nan)
    assert not stage.observe(covered).healthy
    third = ref.copy()
    third[:, : W // 3] = np.nan
    assert stage.observe(third).healthy
    most = ref.copy()
    most[:, : 2 * W // 3] = np.nan
    assert "blinded" in stage.observe(most).why


# --- BlindedImage ------------------------------------------------------------------------------------------------------
def textured(rng, shape=(H, W)):
    return rng.integers(40, 200, size=shape, dtype=np.uint8)


def test_a_black_or_uniform_image_leaves_no_detector_coverage_and_a_textured_one_all(cell):
    intrinsics, pose, _ = camera()
    boxes = person_boxes(cell.grid, intrinsics, pose)
    stage = BlindedImage(boxes)
    rng = np.random.default_rng(2)
    assert stage.observe(textured(rng)).healthy
    visible = (boxes[:, 2] > boxes[:, 0]) & (boxes[:, 3] > boxes[:, 1])
    visible_mask = int.from_bytes(np.packbits(visible.astype(np.uint8), bitorder="little").tobytes(), "little")
    for image in (np.zeros((H, W), np.uint8), np.full((H, W), 128, np.uint8), np.full((H, W), 255, np.uint8)):
        verdict = stage.observe(image)
        assert verdict.lost_cells == visible_mask


def test_a_half_covered_image_withdraws_the_cells_seen_through_the_covered_half(cell):
    intrinsics, pose, _ = camera()
    boxes = person_boxes(cell.grid, intrinsics, pose)
    image = textured(np.random.default_rng(4))
    edge = 80                                         # the left half of the lens taped over (at a block edge)
    image[:, :edge] = 0
    lost = BlindedImage(boxes).observe(image).lost_cells
    for cell_index in range(cell.grid.ncells):
        u0, v0, u1, v1 = boxes[cell_index]
        if u1 <= u0 or v1 <= v0:
            continue
        u0, u1 = (u0 // 8) * 8, -(-u1 // 8) * 8       # boxes count in whole 8 px blocks (documented)
        covered_share = max(0, min(u1, edge) - u0) / (u1 - u0)
        if covered_share > 0.6:
            assert (lost >> cell_index) & 1, cell_index
        if covered_share < 0.4:
            assert not (lost >> cell_index) & 1, cell_index


def test_person_boxes_contain_the_projection_of_a_person_standing_on_the_cell(cell):
    intrinsics, pose, _ = camera()
    boxes = person_boxes(cell.grid, intrinsics, pose, height_m=1.5, radius_m=0.25)
    g = cell.grid
    rng = np.random.default_rng(0)
    for index in rng.choice(g.ncells, 40, replace=False):
        u0, v0, u1, v1 = boxes[index]
        if u1 <= u0:
            continue
        cx = g.xmin + (index % g.ncols + 0.5) * g.res
        cy = g.ymin + (index // g.ncols + 0.5) * g.res
        for _ in range(20):                             # points of the standing cylinder
            a, r, z = rng.uniform(0, 2 * math.pi), 0.25 * math.sqrt(rng.uniform()), rng.uniform(0, 1.5)
            pc = pose.to_camera(np.array([[cx + r * math.cos(a), cy + r * math.sin(a), z]]))
            u, v = intrinsics.project(pc)[0]
            if 0 <= u < W and 0 <= v < H:
                assert u0 <= u < u1 + 1e-9 and v0 <= v < v1 + 1e-9


# --- StuckTag -----------------------------------------------------------------------------------------------------------
def test_a_scattering_tag_is_reported_and_a_repeating_one_dropped_until_it_moves():
    rng = np.random.default_rng(1)
    stage = StuckTag(window=5)
    live = [("T-PASS", 1.0 + e[0], 2.0 + e[1], 0.2) for e in rng.normal(0, 0.2 / 3, (8, 2))]
    assert all(stage.filter([r])[0] == [r] for r in live)
    frozen = ("T-PASS", 1.5, 2.5, 0.2)
    results = [stage.filter([frozen]) for _ in range(5)]
    assert results[-1] == ([], ["T-PASS"]) and results[0] == ([frozen], [])
    moved = ("T-PASS", 1.6, 2.5, 0.2)
    assert stage.filter([moved]) == ([moved], [])


# --- the wrapped adapters ----------------------------------------------------------------------------------------------
def depth_adapter(cell, cam_frames):
    intrinsics, pose, _ = camera()
    adapter = DepthChangeAdapter("cam1", cell.grid, intrinsics, pose)
    adapter.record_reference(cam_frames)
    return adapter


def test_diagnosed_depth_claims_coverage_only_while_the_stream_is_live(cell):
    _, _, cam = camera()
    adapter = DiagnosedDepth(depth_adapter(cell, frames(cam, 3)), frozen=FrozenStream(window=3))
    live = frames(cam, 4, seed=11)
    claims = [adapter.process(f, (i + 1) * 100_000_000).claim for i, f in enumerate(live)]
    coverage = [cell.grid.parse_mask(c["body"]["coverage"]) for c in claims]
    assert coverage[0] == 0 and coverage[1] == 0 and coverage[3] != 0      # unproven, then live
    for i in range(3):                                                     # the last frame, re-stamped
        snap = adapter.process(live[-1], (10 + i) * 100_000_000)
    assert cell.grid.parse_mask(snap.claim["body"]["coverage"]) == 0
    assert any("frozen" in f.why for f in adapter.findings)


def test_a_bumped_camera_blocks_the_reference_refresh_and_stays_without_coverage(cell):
    _, _, cam = camera()
    inner = depth_adapter(cell, frames(cam, 3))
    inner.config.__dict__  # the refresh runs after 30 s with nothing reported: shorten it for the test
    object.__setattr__(inner.config, "refresh_after_empty_ns", 200_000_000)
    adapter = DiagnosedDepth(inner, frozen=FrozenStream(window=2))
    reference_before = inner.reference.copy()
    _, _, bumped = camera(41.0)
    t = 0
    for f in frames(bumped, 8, seed=12):
        t += 100_000_000
        snap = adapter.process(f, t)
    assert cell.grid.parse_mask(snap.claim["body"]["coverage"]) == 0
    assert np.array_equal(inner.reference, reference_before, equal_nan=True)   # never learnt the new view
    adapter.recommission(frames(bumped, 3, seed=13))
    for f in frames(bumped, 3, seed=14):
        t += 100_000_000
        snap = adapter.process(f, t)
    assert cell.grid.parse_mask(snap.claim["body"]["coverage"]) != 0


def test_the_refresh_still_happens_for_a_healthy_camera(cell):
    """The block is the diagnostics' only: a live, still camera keeps seed 001's reference refresh."""
    _, _, cam = camera()
    inner = depth_adapter(cell, frames(cam, 3))
    object.__setattr__(inner.config, "refresh_after_empty_ns", 200_000_000)
    adapter = DiagnosedDepth(inner, frozen=FrozenStream(window=2))
    refreshed = [adapter.process(f, (i + 1) * 100_000_000).reference_refreshed
                 for i, f in enumerate(frames(cam, 6, seed=15))]
    assert any(refreshed)


def test_diagnosed_person_detector_loses_coverage_under_a_covered_lens(cell):
    intrinsics, pose, cam = camera()
    depth = DiagnosedDepth(depth_adapter(cell, frames(cam, 3)), frozen=FrozenStream(window=2))
    detector = DiagnosedPersonDetector(PersonDetectorAdapter("hog1", cell.grid, intrinsics, pose,
                                                             min_person_px=10),
                                       frozen=FrozenStream(window=2, min_noise=0.25))
    rng = np.random.default_rng(6)
    t = 0
    for f in frames(cam, 3, seed=16):
        t += 100_000_000
        dsnap = depth.process(f, t)
        psnap = detector.process(textured(rng), t, dsnap)
    live_cov = cell.grid.parse_mask(psnap.claim["body"]["coverage"])
    assert live_cov != 0
    t += 100_000_000
    dsnap = depth.process(frames(cam, 1, seed=17)[0], t)
    psnap = detector.process(np.zeros((H, W), np.uint8) + rng.integers(0, 2, (H, W), dtype=np.uint8), t, dsnap)
    assert cell.grid.parse_mask(psnap.claim["body"]["coverage"]) == 0
    assert psnap.coverage == 0


def test_without_the_stage_a_frozen_empty_frame_would_claim_the_whole_view_clear(cell):
    """The fault is real: the bare adapter claims coverage on a re-stamped empty frame while a person stands in the
    cell; behind the frozen-stream stage the same frames claim nothing."""
    _, _, cam = camera()
    ref = frames(cam, 3)
    bare = depth_adapter(cell, ref)
    diagnosed = DiagnosedDepth(depth_adapter(cell, ref), frozen=FrozenStream(window=3))
    empty = frames(cam, 1, seed=30)[0]
    for i in range(4):                               # the pipeline froze on an empty frame...
        t = (i + 1) * 100_000_000
        bare_claim = bare.process(empty, t).claim    # ...while, in truth, a person walked in
        diagnosed_claim = diagnosed.process(empty, t).claim
    assert cell.grid.parse_mask(bare_claim["body"]["coverage"]) != 0 and bare_claim["body"]["objects"] == []
    assert cell.grid.parse_mask(diagnosed_claim["body"]["coverage"]) == 0


def test_withdraw_from_claim_removes_only_what_the_findings_withdraw(cell):
    from kernel import wire
    from perception_adapters.diagnostics import Finding, withdraw_from_claim
    g = cell.grid
    full = g.full_mask
    entry = wire.object_entry("o1", [[0.0, 2.0], [0.4, 2.0], [0.4, 2.4]], "unknown")
    claim = wire.objects_claim("st1", 0, 1, 100, g.format_mask(full) if hasattr(g, "format_mask") else
                               __import__("models.grid", fromlist=["format_mask"]).format_mask(full), [entry])
    healthy = withdraw_from_claim(dict(claim, body=dict(claim["body"])), [Finding("frozen", True)], g)
    assert g.parse_mask(healthy["body"]["coverage"]) == full and healthy["body"]["objects"] == [entry]
    part = withdraw_from_claim(dict(claim, body=dict(claim["body"])), [Finding("blinded", False, "x", lost_cells=0b1011)], g)
    assert g.parse_mask(part["body"]["coverage"]) == full & ~0b1011 and part["body"]["objects"] == [entry]
    gone = withdraw_from_claim(dict(claim, body=dict(claim["body"])), [Finding("frozen", False, "x", all_lost=True)], g)
    assert g.parse_mask(gone["body"]["coverage"]) == 0 and gone["body"]["objects"] == []
