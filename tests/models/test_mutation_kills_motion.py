"""models.motion and models.geometry: behaviour pinned where mutation testing found it loosely tested
(docs/mutation/models.geometry.md).

* E2: every refusal of ``models.motion``'s entry points and of ``models.geometry.farthest_core_point_distance``
  names the argument, as a whole phrase (the table is ``proofs.model_checks.domain_cases``; run here so the
  campaign's test selection sees it), and the valid calls beside them answer with values worked out by hand.
* ``farthest_core_point_distance``: a point inside a triangle (the smallest polygon core) is at distance 0.
* The edge crossing check (``_any_edges_cross``, the second line of defence of ``distance``) on its own: a proper
  crossing is found whichever edge of the list it is, and touching is not a crossing, at either segment's end.
"""
from __future__ import annotations

import pytest

from models.geometry import Shape, _any_edges_cross, distance, farthest_core_point_distance, point_distance
from models.motion import pose_region
from proofs import model_checks


def test_every_model_refusal_names_its_argument_and_the_valid_calls_answer_as_documented():
    """E2: each call outside its domain raises a ValueError naming the argument as a whole phrase, case and all
    (a name replaced by None, wrapped in other letters or upper-cased is not the name); the valid calls give the
    values worked out by hand. Pins the refusal texts of body_rectangle, pose_region (and its time checks),
    lateral_speed, floor_shadow and farthest_core_point_distance."""
    problems, cases = model_checks.domain_problems()
    assert problems == [], problems[:5]
    assert cases >= 356   # the whole table ran: 329 refusals and 27 valid calls


TRIANGLE = Shape.hull([(0.0, 0.0), (4.0, 0.0), (0.0, 3.0)])   # 3-4-5 triangle, legs on the axes


def test_a_point_inside_a_triangle_is_at_distance_zero():
    """(1, 1) lies inside the triangle (x, y > 0, 3 x + 4 y = 7 < 12), 1 m from both legs: its distance to the core
    is 0, not its distance to the edges. A triangle is the smallest polygon core (3 vertices)."""
    assert farthest_core_point_distance(TRIANGLE, [(1.0, 1.0)]) == 0.0
    assert farthest_core_point_distance(TRIANGLE, [(1.0, 1.0), (0.5, 0.5)]) == 0.0
    assert point_distance(Shape(TRIANGLE.core), 1.0, 1.0) == 0.0   # the function the docstring says it matches


@pytest.mark.parametrize("key, value, message", [
    ("sample_t_ns", 1.0, "sample time (ns) must be an integer, got float"),
    ("report_t_ns", 2.0, "report time (ns) must be an integer, got float"),
    ("report_t_ns", True, "report time (ns) must be an integer, got bool"),
])
def test_a_time_that_is_not_an_integer_is_refused_naming_its_type(key, value, message):
    """Sampling times are integer nanoseconds on the host clock; a float or a bool is refused, the message naming
    the time and the type it got."""
    args = dict(x=0.0, y=0.0, heading_rad=0.0, vx_mps=0.0, vy_mps=0.0, yaw_rate_rps=0.0, report_t_ns=0,
                sample_t_ns=1, length_m=1.0, width_m=0.5, speed_bound_mps=1.0, yaw_rate_bound_rps=1.0)
    args[key] = value
    with pytest.raises(ValueError) as exc:
        pose_region(**args)
    assert str(exc.value) == message


# -- the edge crossing check on its own --------------------------------------------------------------------------
# Its contract (docstring): True iff a segment of the first list and one of the second each strictly separate the
# other's end points; touching and collinear overlaps are not reported. Each T below touches at one point: an end
# of one segment in the middle of the other, the other segment's ends strictly on both sides of its line.

BAR = ((0.0, 0.0), (2.0, 0.0))
T_JUNCTIONS = [
    # the stem's first end on the bar, the stem pointing down / up; its second end on the bar, coming from above /
    # below
    ("stem starts on the bar, points down", BAR, ((1.0, 0.0), (1.0, -3.0))),
    ("stem starts on the bar, points up", BAR, ((1.0, 0.0), (1.0, 3.0))),
    ("stem ends on the bar, from above", BAR, ((1.0, 3.0), (1.0, 0.0))),
    ("stem ends on the bar, from below", BAR, ((1.0, -3.0), (1.0, 0.0))),
    # the first segment's first / second end on the vertical x = 1, -1 <= y <= 1, leaving it to the right / left
    ("first end on the post, going right", ((1.0, 0.0), (3.0, 0.0)), ((1.0, -1.0), (1.0, 1.0))),
    ("first end on the post, going left", ((1.0, 0.0), (-1.0, 0.0)), ((1.0, -1.0), (1.0, 1.0))),
    ("second end on the post, from the left", ((-1.0, 0.0), (1.0, 0.0)), ((1.0, -1.0), (1.0, 1.0))),
    ("second end on the post, from the right", ((3.0, 0.0), (1.0, 0.0)), ((1.0, -1.0), (1.0, 1.0))),
]


@pytest.mark.parametrize("label, first, second", T_JUNCTIONS, ids=[t[0] for t in T_JUNCTIONS])
def test_segments_touching_in_a_t_are_not_a_crossing(label, first, second):
    """A T junction touches (an end point exactly on the other segment's line), it does not cross: the crossing
    check says no, either way round, and distance() still reads the touch as contact through the end point.
    Pins each strict comparison of the check (a zero cross product counted as a side)."""
    assert not _any_edges_cross([first], [second])
    assert not _any_edges_cross([second], [first])
    assert distance(Shape.hull(first), Shape.hull(second)) == 0.0


def test_a_crossing_is_found_whichever_edge_of_the_list_it_is():
    """The diagonals of the square (-1, -1)-(1, 1) cross at the origin; an edge far away before it in the list (it
    does not straddle the diagonal's line) does not end the search. Pins the skip of a non-straddling edge
    (``continue``, not ``break``)."""
    diagonal = ((-1.0, -1.0), (1.0, 1.0))
    other_diagonal = ((-1.0, 1.0), (1.0, -1.0))
    far = ((5.0, 6.0), (6.0, 8.0))   # both ends left of y = x: not straddling it
    assert _any_edges_cross([diagonal], [far, other_diagonal])
    assert _any_edges_cross([diagonal, far], [far, other_diagonal])
    assert _any_edges_cross([far, diagonal], [far, far, other_diagonal])
    assert not _any_edges_cross([diagonal], [far, far])


def test_collinear_overlapping_segments_are_not_a_crossing():
    """Overlapping along one line: every cross product is 0, no side is strict, so no crossing is reported (the
    overlap shows as a zero end point distance instead)."""
    assert not _any_edges_cross([((0.0, 0.0), (2.0, 0.0))], [((1.0, 0.0), (3.0, 0.0))])
    assert distance(Shape.hull([(0.0, 0.0), (2.0, 0.0)]), Shape.hull([(1.0, 0.0), (3.0, 0.0)])) == 0.0
