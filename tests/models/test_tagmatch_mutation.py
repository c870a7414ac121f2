"""models.tagmatch: refusals that start with the offending term, a rival exactly at the match radius, and one
unmatched tag not hiding the others."""
from __future__ import annotations

import math
import re

import pytest

from models.geometry import Shape
from models.tagmatch import camera_error_m, match_radius, match_tags

RADIUS_OK = dict(dispersion_m=0.3, camera_error_m=0.09, max_speed_mps=1.5, age_s=0.2)
CAMERA_OK = dict(base_m=0.05, per_m=0.01, distance_m=4.0)


@pytest.mark.parametrize("bad", [-0.1, math.nan])
@pytest.mark.parametrize("arg, field", [
    ("dispersion_m", "tag dispersion (m)"),
    ("camera_error_m", "camera error (m)"),
    ("max_speed_mps", "max speed (m/s)"),
    ("age_s", "reading age (s)"),
])
def test_match_radius_refuses_a_bad_term_naming_it(arg, field, bad):
    """A negative or NaN term of the match radius is refused, and the message starts with which term it was."""
    args = dict(RADIUS_OK, **{arg: bad})
    with pytest.raises(ValueError, match="^" + re.escape(field) + " must be "):
        match_radius(**args)


@pytest.mark.parametrize("bad", [-0.01, math.inf])
@pytest.mark.parametrize("arg, field", [
    ("base_m", "camera base error (m)"),
    ("per_m", "camera error per metre"),
    ("distance_m", "camera distance (m)"),
])
def test_camera_error_refuses_a_bad_term_naming_it(arg, field, bad):
    """A negative or infinite base error, per-metre growth or distance is refused, naming that quantity first."""
    args = dict(CAMERA_OK, **{arg: bad})
    with pytest.raises(ValueError, match="^" + re.escape(field) + " must be "):
        camera_error_m(**args)


def test_valid_terms_still_give_the_hand_calculated_radius():
    """The baseline the refusals are measured against: 0.05 + 0.01 x 4 = 0.09 m; 0.3 + 0.09 + 1.5 x 0.2 = 0.69 m."""
    assert camera_error_m(**CAMERA_OK) == pytest.approx(0.09)
    assert match_radius(**RADIUS_OK) == pytest.approx(0.69)


def test_an_object_exactly_at_the_match_radius_is_a_rival():
    """The match radius is closed: a second object exactly 1 m from a tag with a 1 m radius is a candidate too, so
    the tag is ambiguous and lends its exception to neither (3 - 2 = 1 m, exact in binary)."""
    holder = ("obj-a", Shape.circle(0.0, 0.0, 0.5))        # the tag sits on it
    rival = ("obj-b", Shape.circle(3.0, 0.0, 2.0))         # its edge is exactly 1 m from the tag
    assert match_tags([("T1", 0.0, 0.0, 1.0)], [holder, rival]) == {}
    assert match_tags([("T1", 0.0, 0.0, 0.75)], [holder, rival]) == {"T1": "obj-a"}


def test_a_tag_with_zero_radius_on_the_object_matches_it():
    """A reading with no doubt at all (radius 0) that lies on an object's body is still a candidate for it."""
    assert match_tags([("T1", 1.0, 0.25, 0.0)], [("obj-a", Shape.rectangle(0.0, 0.0, 1.0, 0.5))]) == {"T1": "obj-a"}


@pytest.mark.parametrize("first", [
    [("A-lost", 50.0, 50.0, 0.5)],                              # no candidate at all
    [("A-split", 20.0, 0.0, 1.0)],                              # two candidates, the pair of discs at x = 20
    [("A-twice", 20.0, 5.0, 0.5), ("A-twice", 20.0, 5.0, 0.5)],  # the same id read twice
])
def test_an_unmatched_tag_does_not_stop_the_tags_sorted_after_it(first):
    """A tag that gets no match (no candidate, two, or a duplicated id) sorts first, yet the others still match."""
    objects = [("obj-a", Shape.rectangle(0.0, 0.0, 1.2, 0.8)), ("obj-far", Shape.circle(9.0, 0.0, 0.5)),
               ("obj-c1", Shape.circle(19.5, 0.0, 0.2)), ("obj-c2", Shape.circle(20.5, 0.0, 0.2)),
               ("obj-d", Shape.circle(20.0, 5.0, 0.2))]
    tags = first + [("B1", 1.5, 0.4, 0.5), ("B2", 9.0, 0.8, 0.5)]
    assert match_tags(tags, objects) == {"B1": "obj-a", "B2": "obj-far"}


@pytest.mark.parametrize("tags, objects, message", [
    ([("T1", 0.0, math.nan, 1.0)], [], "^tag 'T1' y must be "),
    ([("T1", math.inf, 0.0, 1.0)], [], "^tag 'T1' x must be "),
    ([("T1", 0.0, 0.0, -1.0)], [], "^tag 'T1' match radius must be "),
    ([("T1", 0.0, 0.0)], [], r"^tag entry 0 must be \(tag id, x, y, radius\)"),
    ([], [("o1",)], r"^object entry 0 must be \(object id, shape\)"),
    ([], [("o1", Shape.circle(0, 0, 1)), 7], r"^object entry 1 must be \(object id, shape\)"),
])
def test_match_tags_refuses_a_malformed_entry_naming_it(tags, objects, message):
    """A non-finite coordinate names the tag and the coordinate; a malformed entry names its position and form."""
    with pytest.raises(ValueError, match=message):
        match_tags(tags, objects)
