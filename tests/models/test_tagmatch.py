"""Tag-to-object matching (H2; seed 001 §3.4, DESIGN §3 exceptions): one tag to one object, ambiguity -> none."""
from __future__ import annotations

import math

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from models.geometry import Shape
from models.tagmatch import camera_error_m, match_radius, match_tags

TROLLEY = Shape.rectangle(0, 0, 1.2, 0.8)


def test_radius_terms():
    # 0.3 m dispersion (seed 001 Table 3 scale) + camera error 0.05 + 0.01 x 4 m = 0.09 + 1.5 m/s x 0.2 s = 0.3.
    cam = camera_error_m(0.05, 0.01, 4.0)
    assert cam == pytest.approx(0.09)
    assert match_radius(0.3, cam, 1.5, 0.2) == pytest.approx(0.69)
    assert match_radius(0.3, 0.0, 1.5, 0.0) == pytest.approx(0.3)


def test_tag_beside_a_blob_matches():
    # Tag 0.4 m right of the trolley's edge, radius 0.5: a candidate, the only one.
    assert match_tags([("T1", 1.6, 0.4, 0.5)], [("obj-a", TROLLEY)]) == {"T1": "obj-a"}


def test_tag_just_out_of_reach_does_not_match():
    assert match_tags([("T1", 1.6, 0.4, 0.39)], [("obj-a", TROLLEY)]) == {}


def test_tag_with_no_blob():
    assert match_tags([("T1", 10.0, 10.0, 0.5)], [("obj-a", TROLLEY)]) == {}
    assert match_tags([("T1", 0.5, 0.5, 0.5)], []) == {}


def test_two_blobs_near_one_tag_is_ambiguous():
    other = Shape.circle(2.4, 0.4, 0.3)      # edge at x = 2.1; the tag at 1.6 is 0.4 from the trolley, 0.5 from it
    assert match_tags([("T1", 1.6, 0.4, 0.6)], [("obj-a", TROLLEY), ("obj-b", other)]) == {}
    # With a radius that reaches only the trolley, the match is back.
    assert match_tags([("T1", 1.6, 0.4, 0.45)], [("obj-a", TROLLEY), ("obj-b", other)]) == {"T1": "obj-a"}


def test_two_tags_near_one_blob_is_ambiguous_for_both():
    tags = [("T1", 1.5, 0.4, 0.5), ("T2", -0.3, 0.4, 0.5)]
    assert match_tags(tags, [("obj-a", TROLLEY)]) == {}


def test_ambiguity_does_not_spread_to_unrelated_pairs():
    far = Shape.circle(10, 10, 0.5)
    tags = [("T1", 1.5, 0.4, 0.5), ("T2", -0.3, 0.4, 0.5), ("T3", 10.6, 10, 0.2)]
    assert match_tags(tags, [("obj-a", TROLLEY), ("obj-far", far)]) == {"T3": "obj-far"}


def test_duplicate_ids_are_ambiguous():
    # The same tag reported twice (two sources): no match, even when both readings agree.
    assert match_tags([("T1", 1.5, 0.4, 0.5), ("T1", 1.5, 0.4, 0.5)], [("obj-a", TROLLEY)]) == {}
    # The same object id twice: no match for it.
    assert match_tags([("T1", 1.5, 0.4, 0.5)], [("obj-a", TROLLEY), ("obj-a", Shape.circle(9, 9, 1))]) == {}


@st.composite
def scenes(draw):
    n_obj = draw(st.integers(0, 5))
    objects = [(f"o{i}", Shape.circle(draw(st.floats(-5, 5)), draw(st.floats(-5, 5)), draw(st.floats(0, 1))))
               for i in range(n_obj)]
    n_tag = draw(st.integers(0, 5))
    tags = [(f"t{i}", draw(st.floats(-5, 5)), draw(st.floats(-5, 5)), draw(st.floats(0, 2))) for i in range(n_tag)]
    return tags, objects


@settings(max_examples=150, deadline=None)
@given(scenes(), st.randoms())
def test_deterministic_under_shuffled_input_and_one_to_one(scene, rnd):
    tags, objects = scene
    result = match_tags(tags, objects)
    t2, o2 = list(tags), list(objects)
    rnd.shuffle(t2)
    rnd.shuffle(o2)
    shuffled = match_tags(t2, o2)
    assert shuffled == result and list(shuffled) == list(result) == sorted(result)
    # One to one, and every match is a genuine, unique candidate pair (oracle: plain distance to a circle).
    assert len(set(result.values())) == len(result)

    def near(tag, obj):
        (_, x, y, r), (_, s) = tag, obj
        (cx, cy), = s.core
        return math.hypot(x - cx, y - cy) - s.radius <= r + 1e-9

    for tag in tags:
        cands = [o[0] for o in objects if near(tag, o)]
        if tag[0] in result:
            rivals = [t[0] for t in tags if near(t, dict((o[0], o) for o in objects)[result[tag[0]]])]
            assert cands == [result[tag[0]]] and rivals == [tag[0]]


@pytest.mark.parametrize("call, message", [
    (lambda: match_radius(-0.1, 0, 0, 0), "dispersion"),
    (lambda: match_radius(0.1, 0, math.nan, 0), "max speed"),
    (lambda: match_radius(0.1, 0, 1, -1), "age"),
    (lambda: camera_error_m(0.1, -0.01, 3), "per metre"),
    (lambda: camera_error_m(0.1, 0.01, math.inf), "distance"),
    (lambda: match_tags([("T1", 0, 0)], []), "tag entry 0"),
    (lambda: match_tags([("", 0, 0, 1)], []), "id"),
    (lambda: match_tags([("T1", 0, 0, -1)], []), "match radius"),
    (lambda: match_tags([("T1", math.nan, 0, 1)], []), "x"),
    (lambda: match_tags([], [("o1", (0, 0))]), "Shape"),
    (lambda: match_tags([], [(1, TROLLEY)]), "id"),
])
def test_bad_input_raises(call, message):
    with pytest.raises(ValueError, match=message):
        call()
