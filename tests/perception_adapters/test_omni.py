"""The omni presence adapter on rendered cone-mirror images of known scenes (seed 000 §2.2), 2-4 cameras.

Oracles: the true discs of the rendered objects and the exact azimuth interval each subtends (asin(r / d)), point
sampling with an independent ray-casting point-in-polygon test, and hand-worked column runs.
"""
from __future__ import annotations

import math
import random

import numpy as np
import pytest

from models.grid import Grid
from perception_adapters.geometry.omni_geometry import AzimuthZone, CameraPose, PanoramaGeometry, polygon_area
from perception_adapters.omni import OmniCamera, OmniPresenceAdapter, OmniSettings, column_runs
from workcell.sim.omni_scene import Cylinder, OmniRig, render

TWO_PI = 2 * math.pi
GRID = Grid(0.0, 0.0, 8.0, 6.0, 0.1)
REGION = [(0.5, 0.5), (7.5, 0.5), (7.5, 5.5), (0.5, 5.5)]
RIGS = [OmniRig(0.2, 0.2), OmniRig(7.8, 0.2, azimuth0_rad=1.0, direction=-1),
        OmniRig(7.8, 5.8, azimuth0_rad=2.5), OmniRig(0.2, 5.8, azimuth0_rad=4.0, direction=-1)]
RANGE_M = 10.0


def camera_of(index: int, rig: OmniRig, range_m: float = RANGE_M, blind=()) -> OmniCamera:
    cx, cy = rig.centre
    panorama = PanoramaGeometry(cx, cy, rig.r_inner, rig.r_outer, 720, 96)
    return OmniCamera(f"omni-{index}", CameraPose(rig.x, rig.y, rig.azimuth0_rad, rig.direction), panorama,
                      (rig.size, rig.size), range_m, tuple(blind))


_REFERENCES: dict[int, np.ndarray] = {}


def reference(index: int) -> np.ndarray:
    if index not in _REFERENCES:
        _REFERENCES[index] = render(RIGS[index], [], seed=100 + index)
    return _REFERENCES[index]


def adapter(indices, settings=None, blind=None) -> OmniPresenceAdapter:
    cams = [camera_of(i, RIGS[i], blind=(blind or {}).get(i, ())) for i in indices]
    ad = OmniPresenceAdapter("omni", GRID, REGION, cams, settings or OmniSettings())
    for i, cam in zip(indices, cams):
        ad.set_reference(cam.camera_id, reference(i))
    return ad


def frames_of(indices, objects, seed=0, gain=1.0):
    return {f"omni-{i}": render(RIGS[i], objects, seed=seed * 10 + i, gain=gain) for i in indices}


def in_polygon(poly, x, y):
    inside = False
    n = len(poly)
    for i in range(n):
        (x1, y1), (x2, y2) = poly[i], poly[(i + 1) % n]
        if (y1 > y) != (y2 > y) and x < x1 + (y - y1) * (x2 - x1) / (y2 - y1):
            inside = not inside
    return inside


def disc_samples(obj: Cylinder, n=24):
    yield (obj.x, obj.y)
    for k in range(n):
        a = TWO_PI * k / n
        yield (obj.x + obj.radius * math.cos(a), obj.y + obj.radius * math.sin(a))


def covered_by_some_footprint(claim, x, y):
    return any(in_polygon(o["footprint"], x, y) for o in claim["body"]["objects"])


# -- single camera: azimuth zones (seed 000 §2.2, Fig. 3) --------------------------------------------------------

@pytest.mark.parametrize("index", [0, 1])
def test_zones_contain_the_true_azimuth_interval_of_each_object(index):
    objects = [Cylinder(3.0, 3.0), Cylinder(6.5, 1.5, radius=0.4, height=1.0), Cylinder(7.0, 5.2)]
    ad = adapter([index])
    zones = ad.zones(f"omni-{index}", frames_of([index], objects)[f"omni-{index}"])
    for obj in objects:
        centre, half = RIGS[index].true_zone(obj)
        for az in (centre - half, centre, centre + half):
            assert any(z.contains(az % TWO_PI) for z in zones), (obj, math.degrees(az))


def test_empty_scene_gives_no_zone_and_clears_the_region():
    ad = adapter([0, 1])
    frames = frames_of([0, 1], [], seed=7)
    assert ad.zones("omni-0", frames["omni-0"]) == []
    claim = ad.snapshot(frames, t_ns=1_000)
    assert claim["body"]["objects"] == []
    coverage = GRID.parse_mask(claim["body"]["coverage"])
    # oracle: the cells of [0.5, 7.5] x [0.5, 5.5] at 0.1 m are columns 5..74 and rows 5..54
    expected = sum(1 << (row * GRID.ncols + col) for row in range(5, 55) for col in range(5, 75))
    assert coverage == expected


def test_column_runs_merge_gaps_and_wrap_around_360_degrees():
    changed = np.zeros(20, dtype=bool)
    changed[[0, 1, 18, 19, 5, 7, 12]] = True
    # gaps: 2..4 (3 columns) kept apart, 6 (1 column) merged, 8..11 kept apart, 13..17 kept apart; 18,19,0,1 wrap
    assert sorted(column_runs(changed, merge_gap=1)) == [(5, 3), (12, 1), (18, 4)]
    assert column_runs(np.ones(20, dtype=bool), 1) == [(0, 20)]
    assert column_runs(np.zeros(20, dtype=bool), 1) == []


# -- N-eye presence area (eq. 3), 2-4 cameras ---------------------------------------------------------------------

@pytest.mark.parametrize("indices", [(0, 1), (0, 1, 2), (0, 1, 2, 3)])
def test_presence_area_contains_every_object_in_random_scenes(indices):
    rng = random.Random(len(indices))
    ad = adapter(indices)
    for trial in range(3):
        objects = [Cylinder(rng.uniform(1.2, 6.8), rng.uniform(1.2, 4.8)) for _ in range(rng.randint(1, 3))]
        claim = ad.snapshot(frames_of(indices, objects, seed=trial), t_ns=trial)
        for obj in objects:
            for x, y in disc_samples(obj):
                assert covered_by_some_footprint(claim, x, y), (indices, obj, (x, y))


def test_four_cameras_locate_one_person_tightly_and_clear_the_rest():
    person = Cylinder(4.2, 2.7)
    claim = adapter([0, 1, 2, 3]).snapshot(frames_of([0, 1, 2, 3], [person], seed=3), t_ns=5)
    objects = claim["body"]["objects"]
    assert len(objects) == 1
    xs = [p[0] for p in objects[0]["footprint"]]
    ys = [p[1] for p in objects[0]["footprint"]]
    # over-approximate but useful: opposite corner cameras give nearly parallel wedges, so the intersection is a
    # rhombus of about 0.8 m wide wedges crossing at ~70 degrees (~0.7 m2, ~1.4 m corner to corner)
    assert max(xs) - min(xs) < 1.5 and max(ys) - min(ys) < 1.5
    assert polygon_area(objects[0]["footprint"]) < 1.0
    occupied = GRID.parse_mask(objects[0]["cells"])
    coverage = GRID.parse_mask(claim["body"]["coverage"])
    assert occupied & ~coverage == 0
    assert bin(coverage & ~occupied).count("1") > 3000              # the rest of 3500 region cells is cleared


def test_ghost_intersections_are_kept_as_possible_objects():
    """Two cameras, two people: camera 0's wedge towards A crosses camera 1's wedge towards B. N-eye stereo
    cannot tell that crossing from a real object, so it is reported (conservative); a third camera removes it."""
    a, b = Cylinder(2.5, 2.5), Cylinder(5.5, 2.5)
    claim = adapter([0, 1]).snapshot(frames_of([0, 1], [a, b], seed=4), t_ns=1)
    assert len(claim["body"]["objects"]) == 4                       # 2 real + 2 ghosts
    ghosts = [ray_crossing(RIGS[0], b, RIGS[1], a), ray_crossing(RIGS[0], a, RIGS[1], b)]
    assert ghosts[0] == pytest.approx((4.0, 1.85), abs=0.01) and ghosts[1] == pytest.approx((4.0, 4.0), abs=0.01)
    for ghost in ghosts:
        assert covered_by_some_footprint(claim, *ghost)
        assert all(math.hypot(ghost[0] - o.x, ghost[1] - o.y) > 1.0 for o in (a, b))   # nobody is there
    # A third camera sees the ghosts' crossing points empty; slivers of the ghost wedges it cannot clear remain
    # reported, so the presence area shrinks but is never less than the real objects.
    with_third = adapter([0, 1, 2]).snapshot(frames_of([0, 1, 2], [a, b], seed=4), t_ns=2)
    for ghost in ghosts:
        assert not covered_by_some_footprint(with_third, *ghost)
    assert total_area(with_third) < 0.7 * total_area(claim)
    for obj in (a, b):
        assert all(covered_by_some_footprint(with_third, x, y) for x, y in disc_samples(obj))


def total_area(claim):
    return sum(polygon_area(o["footprint"]) for o in claim["body"]["objects"])


def ray_crossing(rig_p, target_a, rig_q, target_b):
    d1 = (target_a.x - rig_p.x, target_a.y - rig_p.y)
    d2 = (target_b.x - rig_q.x, target_b.y - rig_q.y)
    det = -d1[0] * d2[1] + d1[1] * d2[0]
    t = (-(rig_q.x - rig_p.x) * d2[1] + (rig_q.y - rig_p.y) * d2[0]) / det
    return (rig_p.x + t * d1[0], rig_p.y + t * d1[1])


def test_an_occluded_person_stays_inside_the_presence_area():
    """A person hidden behind another from camera 0 lies inside the occluder's azimuth zone."""
    front, hidden = Cylinder(2.0, 1.7), Cylinder(4.0, 3.2)       # both on camera 0's ray through (0.2, 0.2)
    claim = adapter([0, 1]).snapshot(frames_of([0, 1], [front, hidden], seed=5), t_ns=1)
    for obj in (front, hidden):
        assert all(covered_by_some_footprint(claim, x, y) for x, y in disc_samples(obj))


# -- failure reads as danger or as reduced coverage, never as a silent clear ------------------------------------

def test_a_lighting_change_leaves_nothing_cleared():
    """Seed 000 Table 3: background difference is weak under illumination change; every column changes, the
    zone is 360 degrees and the presence area is the whole region."""
    claim = adapter([0, 1]).snapshot(frames_of([0, 1], [], seed=6, gain=1.4), t_ns=1)
    coverage = GRID.parse_mask(claim["body"]["coverage"])
    occupied = 0
    for obj in claim["body"]["objects"]:
        occupied |= GRID.parse_mask(obj["cells"])
    assert coverage and occupied == coverage


def test_a_missing_camera_reduces_cameras_not_safety_and_no_camera_means_no_coverage():
    person = Cylinder(3.3, 2.2)
    ad = adapter([0, 1, 2])
    frames = frames_of([0, 1, 2], [person], seed=8)
    frames["omni-2"] = None
    claim = ad.snapshot(frames, t_ns=1)
    assert all(covered_by_some_footprint(claim, x, y) for x, y in disc_samples(person))
    blind = ad.snapshot({"omni-0": None, "omni-1": None, "omni-2": None}, t_ns=2)
    assert blind["body"]["coverage"] == "0" and blind["body"]["objects"] == []
    assert int(blind["seq"]) > int(claim["seq"])


def test_a_blind_sector_is_never_cleared():
    """A pillar hides part of the floor from camera 0; its azimuths count as detected in every frame."""
    sector = AzimuthZone(math.radians(30), math.radians(6))
    alone = adapter([0], blind={0: [sector]}).snapshot(frames_of([0], [], seed=9), t_ns=1)
    assert alone["body"]["objects"]                                  # behind the pillar nothing is cleared
    x, y = 0.2 + 4.0 * math.cos(math.radians(33)), 0.2 + 4.0 * math.sin(math.radians(33))
    hidden = Cylinder(x, y)
    frames = frames_of([1], [hidden], seed=9)
    frames.update(frames_of([0], [], seed=9))                        # camera 0 cannot see the person
    claim = adapter([0, 1], blind={0: [sector]}).snapshot(frames, t_ns=2)
    assert all(covered_by_some_footprint(claim, px, py) for px, py in disc_samples(hidden))


def test_bad_configuration_and_bad_frames_are_refused():
    with pytest.raises(ValueError, match="detection range"):
        OmniPresenceAdapter("omni", GRID, REGION, [camera_of(0, RIGS[0], range_m=5.0)])
    with pytest.raises(ValueError, match="outside the cell floor"):
        OmniPresenceAdapter("omni", GRID, [(0, 0), (9, 0), (9, 5)], [camera_of(0, RIGS[0])])
    with pytest.raises(ValueError, match="position_margin_m"):
        OmniSettings(position_margin_m=0.0)
    ad = OmniPresenceAdapter("omni", GRID, REGION, [camera_of(0, RIGS[0])])
    with pytest.raises(ValueError, match="no reference"):
        ad.snapshot({"omni-0": reference(0)}, t_ns=1)
    ad.set_reference("omni-0", reference(0))
    with pytest.raises(ValueError, match="shape"):
        ad.snapshot({"omni-0": np.zeros((10, 10), np.uint8)}, t_ns=1)
    with pytest.raises(ValueError, match="uint8"):
        ad.snapshot({"omni-0": reference(0).astype(np.float32)}, t_ns=1)
    with pytest.raises(ValueError, match="unknown omni cameras"):
        ad.snapshot({"omni-9": reference(0)}, t_ns=1)


def test_claim_is_a_wire_format_objects_claim():
    claim = adapter([0, 1]).snapshot(frames_of([0, 1], [Cylinder(4.0, 3.0)], seed=10), t_ns=123)
    assert (claim["schema"], claim["version"], claim["kind"], claim["t_ns"]) == ("safeconfirm.claim", 1,
                                                                                   "objects", "123")
    assert isinstance(claim["meta"]["processing_ns"], int) and claim["meta"]["processing_ns"] > 0
    for obj in claim["body"]["objects"]:
        assert obj["class"] == "unknown" and obj["human_evidence"] is False
        assert all(0.0 <= x <= 8.0 and 0.0 <= y <= 6.0 for x, y in obj["footprint"])
        assert GRID.parse_mask(obj["cells"]) & ~GRID.parse_mask(claim["body"]["coverage"]) == 0
