"""The depth adapter's visible surface (H4; DESIGN §3 "Blockade spaces"): each object's ``visible`` polygon lies in
its footprint, holds every measured floor point, and — unlike the footprint, which the hidden depth extends by
0.30 m away from the camera — stays within a few centimetres of the true body of the bundled AGV cell.

Oracles: sampled points with an independent half-plane test, the boxes placed in the simulated room (their true
outline), and the kernel's own claim validation."""
from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest

from kernel import wire
from kernel.config import CellConfig
from kernel.validate import Rejection, check_claim
from models.geometry import Shape, excess_distance
from perception_adapters.camera_pose import CameraPose, Intrinsics
from perception_adapters.depth_change import DepthChangeAdapter, DepthChangeConfig
from perception_adapters.visible_surface import clip_convex, visible_polygon
from workcell.sim.depth_camera import Box, DepthCamera, DepthNoise, Room

AGV_CELL = Path(__file__).resolve().parents[2] / "workcell" / "cells" / "seed000_agv.toml"


def inside(poly, pts, tol=1e-9) -> np.ndarray:
    """Independent: on the inner side of every edge of the convex polygon (either orientation), up to tol."""
    poly = np.asarray(poly, float)
    a, b = poly, np.roll(poly, -1, axis=0)
    side = ((b[:, 0] - a[:, 0])[None] * (pts[:, None, 1] - a[None, :, 1])
            - (b[:, 1] - a[:, 1])[None] * (pts[:, None, 0] - a[None, :, 0]))
    side /= np.hypot(b[:, 0] - a[:, 0], b[:, 1] - a[:, 1])[None]
    return (side >= -tol).all(axis=1) | (side <= tol).all(axis=1)


def regular(n, r, cx=0.0, cy=0.0, phase=0.0):
    t = phase + 2 * math.pi * np.arange(n) / n
    return np.stack([cx + r * np.cos(t), cy + r * np.sin(t)], axis=1)


@pytest.mark.parametrize("seed", range(20))
def test_clip_convex_is_the_intersection(seed):
    rng = np.random.default_rng(seed)
    subject = regular(int(rng.integers(3, 12)), rng.uniform(0.3, 2.0), *rng.uniform(-1, 1, 2), rng.uniform(0, 6))
    clip = regular(int(rng.integers(3, 12)), rng.uniform(0.3, 2.0), *rng.uniform(-1, 1, 2), rng.uniform(0, 6))
    if seed % 2:
        clip = clip[::-1]                                    # either orientation
    out = clip_convex(subject, clip)
    pts = rng.uniform(-3, 3, size=(4000, 2))
    truth = inside(subject, pts, -1e-6) & inside(clip, pts, -1e-6)       # certainly in both
    if len(out) >= 3:
        assert inside(out, pts, 1e-9)[truth].all()
        assert inside(clip, out, 1e-9).all() and inside(subject, out, 1e-9).all()
    else:
        assert not truth.any()


def test_visible_polygon_holds_the_points_and_lies_in_the_footprint():
    rng = np.random.default_rng(5)
    pts = rng.uniform(0, 1, size=(300, 2)) * [0.8, 0.5] + [1.0, 1.0]
    footprint = [(0.9, 0.9), (2.2, 0.9), (2.2, 1.6), (0.9, 1.6)]    # e.g. extended by hidden depth along +x
    vis = np.array(visible_polygon(pts, footprint, 16))
    assert inside(vis, pts).all() and inside(np.array(footprint), vis).all()
    # clipped to the footprint (the floor area) where the points reach beyond it
    clipped = np.array(visible_polygon(pts, [(0.9, 0.9), (1.5, 0.9), (1.5, 1.6), (0.9, 1.6)], 16))
    assert clipped[:, 0].max() <= 1.5 + 1e-12


def test_too_many_vertices_are_replaced_by_a_polygon_that_holds_them():
    pts = regular(200, 0.4, 1.0, 1.0)                        # a round blob: 200 hull vertices
    footprint = regular(12, 0.6, 1.1, 1.0)
    vis = visible_polygon(pts, footprint, 16)
    assert len(vis) <= 16
    vis = np.array(vis)
    assert inside(vis, pts, 1e-7).all() and inside(footprint, vis, 1e-9).all()
    # nothing smaller fits: the footprint itself when even the rectangle needs too many vertices
    assert np.allclose(visible_polygon(pts, footprint, 4), footprint)


def test_off_the_floor_gives_no_visible_polygon():
    assert visible_polygon(regular(8, 0.2, 5.0, 5.0), [(0, 0), (1, 0), (1, 1), (0, 1)], 16) is None
    assert visible_polygon(np.zeros((0, 2)), [(0, 0), (1, 0), (1, 1)], 16) is None


# -- end to end in the bundled AGV cell (workcell/scenarios/s000_agv_dummy.toml's ceiling camera) -------------------

ROOM = Room(0.0, 8.0, -0.5, 4.0, 4.2)


@pytest.fixture(scope="module")
def agv_cell():
    cfg = CellConfig.from_toml(AGV_CELL.read_text())
    intr = Intrinsics.from_fov(336, 188)
    pose = CameraPose.looking((4.0, 2.0, 4.0), math.radians(90.0), math.radians(89.0))
    cam = DepthCamera(intr, pose, DepthNoise(sigma_per_m2=0.002, speckle_rate=0.0, halo_rate=0.0, edge_nan_px=8))
    rng = np.random.default_rng(11)
    ad = DepthChangeAdapter("ceiling", cfg.grid, intr, pose, robot_centre=(*cfg.machine_position, 0.0))
    ad.record_reference([cam.render(ROOM, [], rng=rng).xyz for _ in range(3)])
    return cfg, cam, ad, rng


@pytest.mark.parametrize("x, y, yaw", [(6.0, 2.0, 0.0), (2.5, 1.2, 0.4), (4.6, 3.0, 1.2)])
def test_agv_visible_part_stays_within_the_self_band(agv_cell, x, y, yaw):
    cfg, cam, ad, rng = agv_cell
    agv = Box(x, y, 0.8, 0.5, 0.3, yaw)
    t = 1_000_000_000 + int(x * 1e6)
    snap = ad.process(cam.render(ROOM, [agv], rng=rng).xyz, t)
    src = cfg.source(snap.claim["source"])
    checked = check_claim(wire.seal(snap.claim, src.integrity, src.key), t + 1_000_000, cfg, None)
    assert not isinstance(checked, Rejection), checked       # the kernel's validation accepts `visible`
    entries = snap.claim["body"]["objects"]
    assert entries and all("visible" in e for e in entries)   # the box may come out as a few blobs
    c, s = math.cos(yaw), math.sin(yaw)
    body = Shape.hull([(x + sx * 0.4 * c - sy * 0.25 * s, y + sx * 0.4 * s + sy * 0.25 * c)
                       for sx, sy in ((1, 1), (1, -1), (-1, -1), (-1, 1))])
    worst_visible = worst_footprint = 0.0
    for entry, obj in zip(entries, checked.body.objects):
        visible_excess = excess_distance(body, obj.visible.dilate(entry["radius"]))
        worst_visible = max(worst_visible, visible_excess)
        worst_footprint = max(worst_footprint, excess_distance(body, obj.body))
    # the visible part reaches beyond the true body by the footprint margin and a pixel: inside a 0.10 m band;
    # the footprint, extended by the hidden depth, does not fit it
    assert worst_visible <= 0.10
    assert worst_footprint > 0.10 + 0.1


def test_reporting_visible_can_be_switched_off(agv_cell):
    cfg, cam, _, rng = agv_cell
    ad = DepthChangeAdapter("ceiling", cfg.grid, cam.intrinsics, cam.pose, robot_centre=(*cfg.machine_position, 0.0),
                            config=DepthChangeConfig(report_visible=False))
    ad.record_reference([cam.render(ROOM, [], rng=rng).xyz for _ in range(3)])
    snap = ad.process(cam.render(ROOM, [Box(6.0, 2.0, 0.8, 0.5, 0.3)], rng=rng).xyz, 1_000_000_000)
    assert snap.claim["body"]["objects"] and all("visible" not in o for o in snap.claim["body"]["objects"])
