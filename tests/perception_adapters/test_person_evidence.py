"""Seed 001 §3.3 person evidence: the box-overlap test on boxes we control, the HOG detector on rendered people
(what it demonstrably fires on; nothing here validates it on real photographs), depth gating, and the detector's
own claim with its conservative coverage."""
from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from perception_adapters._seed001_boxes import boxes_overlap, overlap_matrix
from perception_adapters.person_evidence import (PersonDetectorAdapter, blob_evidence, detect_full, detect_gated,
                                                 people_detector)
from tests.perception_adapters.seed001_scenes import GRID, ROOM, adapter, bits, camera
from workcell.sim.depth_camera import person, trolley
from workcell.sim.rgb_people import people_at_boxes, person_free_frame, random_people_frame

box = st.tuples(st.integers(-50, 50), st.integers(-50, 50), st.integers(0, 40), st.integers(0, 40))


# -- the overlap test (Algorithm 2 step 16) ------------------------------------------------------------------------

@settings(max_examples=300, deadline=None)
@given(box, box)
def test_overlap_matches_a_brute_force_point_set_oracle(a, b):
    """Boxes as closed integer point sets [x, x+w] x [y, y+h]; they overlap iff they share a point."""
    def points(r):
        x, y, w, h = r
        return {(i, j) for i in range(x, x + w + 1) for j in range(y, y + h + 1)}
    assert boxes_overlap(a, b) == bool(points(a) & points(b))
    assert bool(overlap_matrix([a], [b])[0, 0]) == boxes_overlap(a, b) == boxes_overlap(b, a)


def test_overlap_seed_cases():
    person_box = (100, 50, 60, 120)
    assert not boxes_overlap(person_box, (10, 50, 80, 120))     # entirely left: L1x >= R2x
    assert not boxes_overlap(person_box, (170, 50, 40, 40))     # entirely right
    assert not boxes_overlap(person_box, (100, 180, 60, 20))    # entirely below
    assert boxes_overlap(person_box, (120, 80, 10, 10))         # nested
    assert boxes_overlap(person_box, (160, 170, 5, 5))          # touching corner: evidence errs strict


def test_blob_evidence_from_detections_we_control():
    blobs = [(100, 50, 60, 120), (300, 200, 80, 40)]
    assert blob_evidence(blobs, []).tolist() == [False, False]
    assert blob_evidence(blobs, [(90, 40, 70, 140)]).tolist() == [True, False]
    assert blob_evidence(blobs, [(90, 40, 70, 140), (350, 150, 70, 140)]).tolist() == [True, True]
    assert blob_evidence([], [(0, 0, 1, 1)]).tolist() == []


def test_depth_claim_carries_human_evidence_only_where_a_box_overlaps():
    rng = np.random.default_rng(5)
    cam = camera()
    ad = adapter(cam, rng, n_reference=1)
    scene = [person(-1.0, 2.2), trolley(1.4, 3.0)]
    snap = ad.analyse(cam.render(ROOM, scene, rng).xyz, 1_000)
    person_blob = min(snap.blobs, key=lambda b: b.bbox[0])
    claim = ad.claim(snap, [person_blob.bbox])
    flags = {o["id"]: o["human_evidence"] for o in claim["body"]["objects"]}
    assert flags[person_blob.id] is True and sum(flags.values()) == 1


# -- the detector on rendered people ---------------------------------------------------------------------------------

@pytest.fixture(scope="module")
def hog():
    return people_detector()


def test_hog_fires_on_rendered_people_and_rarely_on_rectangles(hog):
    """Rendered silhouettes, 140-260 px tall: what the detector does on them, not on real people."""
    rng = np.random.default_rng(11)
    hits = total = 0
    for _ in range(8):
        frame = random_people_frame(672, 376, rng, n_people=2)
        boxes, _ = detect_full(hog, frame.image)
        hits += int(blob_evidence(frame.boxes, boxes).sum())
        total += len(frame.boxes)
    false_alarms = sum(len(detect_full(hog, person_free_frame(672, 376, rng).image)[0]) for _ in range(8))
    assert hits >= 0.85 * total
    assert false_alarms <= 2


def test_gated_detection_agrees_with_full_frame_on_depth_blobs(hog):
    rng = np.random.default_rng(21)
    cam = camera()
    ad = adapter(cam, rng, n_reference=1)
    agree = total = 0
    for scene in ([person(0.6, 1.9), person(-1.3, 2.4)], [person(-0.5, 2.0), trolley(1.4, 3.0)],
                  [trolley(-1.0, 2.5), trolley(1.2, 2.0)]):
        frame = cam.render(ROOM, scene, rng)
        people = [cam.image_box(ROOM, scene, k) for k, o in enumerate(scene) if o.label == "person"]
        rgb = people_at_boxes(672, 376, people, rng)
        snap = ad.analyse(frame.xyz, 1_000)
        blob_boxes = [b.bbox for b in snap.blobs]
        full = blob_evidence(blob_boxes, detect_full(hog, rgb.image)[0])
        gated = blob_evidence(blob_boxes, detect_gated(hog, rgb.image, blob_boxes)[0])
        agree += int((full == gated).sum())
        total += len(blob_boxes)
        truth = blob_evidence(blob_boxes, people)               # blobs that are (partly) a rendered person
        assert gated[truth].all()
    assert agree == total


# -- the detector's claim ---------------------------------------------------------------------------------------------

@pytest.fixture(scope="module")
def scene_setup():
    rng = np.random.default_rng(31)
    cam = camera()
    return cam, adapter(cam, rng, n_reference=1), rng


def test_detector_claim_places_people_on_their_depth_blob(scene_setup):
    cam, ad, rng = scene_setup
    p = person(-0.8, 2.2)
    scene = [p, trolley(1.5, 3.2)]
    snap = ad.analyse(cam.render(ROOM, scene, rng).xyz, 2_000)
    rgb = people_at_boxes(672, 376, [cam.image_box(ROOM, scene, 0)], rng)
    det = PersonDetectorAdapter("hog1", GRID, cam.intrinsics, cam.pose, mode="gated")
    out = det.process(rgb.image, 2_000, snap)
    objs = out.claim["body"]["objects"]
    assert objs and all(o["class"] == "human" and o["human_evidence"] for o in objs)
    from models.geometry import Shape
    assert any(Shape.hull(o["footprint"], o["radius"]).contains_point(p.x, p.y) for o in objs)
    assert out.coverage & ~snap.coverage == 0                   # gated: never beyond the depth coverage
    assert out.claim["meta"]["processing_ns"] > 0


def test_detection_without_a_blob_is_placed_from_its_foot_point(scene_setup):
    cam, ad, rng = scene_setup
    p = person(0.4, 2.6)
    empty = ad.analyse(cam.render(ROOM, [], rng).xyz, 3_000)   # the depth camera saw nothing there
    rgb = people_at_boxes(672, 376, [cam.image_box(ROOM, [p], 0)], rng)
    det = PersonDetectorAdapter("hog1", GRID, cam.intrinsics, cam.pose, mode="full")
    out = det.process(rgb.image, 3_000, empty)
    (obj,) = out.claim["body"]["objects"]
    (fx, fy), = obj["footprint"]
    assert math.hypot(fx - p.x, fy - p.y) <= obj["radius"] + 0.3


def test_detector_coverage_is_conservative(scene_setup):
    cam, ad, rng = scene_setup
    det = PersonDetectorAdapter("hog1", GRID, cam.intrinsics, cam.pose, mode="full")
    static = det.static_coverage
    under = GRID.cell_index(0.0, 0.2)          # 1.1 m in front of the camera, seen from ~60 degrees above
    assert not static >> under & 1
    assert bits(static) > 0
    empty = ad.analyse(cam.render(ROOM, [], rng).xyz, 4_000)
    image = person_free_frame(672, 376, rng).image
    assert det.process(image, 4_000, None).coverage == 0        # no depth snapshot: nothing claimed
    out = det.process(image, 4_000, empty)
    assert out.coverage == static & empty.coverage
    blocker = ad.analyse(cam.render(ROOM, [trolley(0.0, 1.8, 1.2, 0.8, 1.2)], rng).xyz, 4_100)
    shadowed = det.process(image, 4_100, blocker).coverage
    (blob,) = blocker.blobs
    assert shadowed & (blob.cells & ~blob.footprint_cells) == 0  # a person behind the trolley may be hidden


def test_bad_images_raise(scene_setup):
    cam, _, _ = scene_setup
    det = PersonDetectorAdapter("hog1", GRID, cam.intrinsics, cam.pose, mode="full")
    with pytest.raises(ValueError):
        det.process(np.zeros((376, 672, 3), np.float32), 0, None)
    with pytest.raises(ValueError):
        det.process(np.zeros((100, 100, 3), np.uint8), 0, None)
    with pytest.raises(ValueError):
        PersonDetectorAdapter("hog1", GRID, cam.intrinsics, cam.pose, mode="fast")
