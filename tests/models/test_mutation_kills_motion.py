"""models.motion and models.geometry: behaviour pinned where mutation testing found it loosely tested
(docs/mutation/models.geometry.md).

* E2: every refusal of ``models.motion``'s entry points and of ``models.geometry.farthest_core_point_distance``
  names the argument, as a whole phrase (the table is ``proofs.model_checks.domain_cases``; run here so the
  campaign's test selection sees it), and the valid calls beside them answer with values worked out by hand.
* ``farthest_core_point_distance``: a point inside a triangle (the smallest polygon core) is at distance 0.
* The edge crossing check (``_any_edges_cross``, the second line of defence of ``distance``) on its own: a proper
  crossing is found whichever edge of the list it is, and touching is not a crossing, at either segment's end.
* ``models.motion``'s sampled arcs (docs/mutation/models.motion.md): a turn of exactly one radian is swept, arcs
  shorter than their sagitta target still give a region, each arc is cut in the fewest equal chords within the
  target (a brute-force count), and the edge merge of ``_minkowski`` equals the hull of all pairwise sums.
"""
from __future__ import annotations

import math

import pytest

from models.blockade import braking_distance
from models.geometry import (Shape, _any_edges_cross, contains, distance, excess_distance, farthest_core_point_distance,
                             point_distance)
from models.motion import (MAX_ARC_STEPS, MAX_SAGITTA_M, ROUNDING_M, _minkowski, body_rectangle, motion_blockade,
                           pose_region)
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


@pytest.mark.parametrize("value, message", [
    (1, "holonomic must be a bool, got int"),
    ("yes", "holonomic must be a bool, got str"),
    (None, "holonomic must be a bool, got NoneType"),
])
def test_a_holonomic_flag_that_is_not_a_bool_is_refused_naming_its_type(value, message):
    """E2: ``holonomic`` decides which directions a machine at a standstill may leave in; 1 or "yes" is not read as
    a truth value but refused, the message naming the type it got (a configuration mistake is found from the text)."""
    with pytest.raises(ValueError) as exc:
        motion_blockade(x=0.0, y=0.0, heading_rad=0.0, vx_mps=0.0, vy_mps=0.0, yaw_rate_rps=0.0, length_m=1.0,
                        width_m=0.5, reaction_time_s=0.1, deceleration_mps2=1.0, stop_margin_m=0.1,
                        warning_margin_m=0.2, warning_time_s=1.0, permitted_speed_mps=0.5, holonomic=value)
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


# -- the sampled arcs (models.motion._arc) -------------------------------------------------------------------------
def turning_region(length: float, width: float, turn_rad: float) -> Shape:
    """The pose region of a body at the origin, heading 0, that cannot move (speed bound 0) but may turn at 1 rad/s,
    sampled ``turn_rad`` seconds after its report: the body at every heading in [-turn, +turn]."""
    return pose_region(0.0, 0.0, 0.0, 0.0, 0.0, 0.0, report_t_ns=0, sample_t_ns=round(turn_rad * 1e9),
                       length_m=length, width_m=width, speed_bound_mps=0.0, yaw_rate_bound_rps=1.0)


def test_a_turn_of_exactly_one_radian_holds_the_body_at_every_heading_it_passes():
    """1 rad/s for exactly 1 s: a turn of exactly 1.0 rad (an arc of half-angle 1.0 about each corner). The region
    holds the body turned to every heading in [-1, 1], the two ends included (T3, H4: the true region, over-
    approximated, never under). Pins ``half == 0.0`` as the only one-point arc (``half == 1.0`` would leave the
    corners unswept)."""
    region = turning_region(0.8, 0.6, 1.0)
    for k in range(-20, 21):
        assert contains(region, body_rectangle(0.0, 0.0, k / 20, 0.8, 0.6)), k / 20
    # the far corner of the body turned by 1 rad, (0.4, 0.3) rotated: well outside the unturned body
    cx, cy = 0.4 * math.cos(1.0) - 0.3 * math.sin(1.0), 0.4 * math.sin(1.0) + 0.3 * math.cos(1.0)
    assert point_distance(region, cx, cy) == 0.0
    assert point_distance(body_rectangle(0.0, 0.0, 0.0, 0.8, 0.6), cx, cy) > 0.1


def test_a_body_smaller_than_its_arc_allowance_turning_still_has_a_region():
    """A 2 mm x 2 mm body: its corners turn on circles of radius sqrt(2) mm, less than half the 5 mm sagitta target,
    so one chord is as good as any (acos is clamped at -1: step 2 pi). Turned by up to 0.5 rad, the region holds it at
    every heading; nothing is refused (pins the clamp of ``1 - max_sagitta / radius`` at -1, not below)."""
    region = turning_region(0.002, 0.002, 0.5)
    for k in range(-10, 11):
        assert contains(region, body_rectangle(0.0, 0.0, k / 20, 0.002, 0.002)), k / 20


def test_a_creeping_machine_s_stop_layer_holds_its_body_moved_by_the_braking_distance():
    """T2, seed 000 §2.3: the stop layer reaches the body moved along the velocity by the braking distance. At 5 mm/s,
    0.5 s reaction, 1 m/s^2: d = 0.005 x 0.5 + 0.005^2 / 2 = 2.5125 mm, a path arc far shorter than half the layers'
    20 mm sagitta target; turning at 1 rad/s it is still a region (the same clamp as above)."""
    d = 0.005 * 0.5 + 0.005 ** 2 / 2
    assert braking_distance(0.005, 0.5, 1.0) == pytest.approx(d, rel=1e-12)
    layers = motion_blockade(0.0, 0.0, 0.0, 0.005, 0.0, 0.0, 1.0, 0.6, 0.5, 1.0, 0.0, 0.0, 0.0,
                             permitted_speed_mps=0.005, permitted_yaw_rate_rps=1.0)
    assert contains(layers.stop, body_rectangle(d, 0.0, 0.0, 1.0, 0.6))
    assert contains(layers.warning, layers.stop)


def fewest_chords(radius: float, half: float) -> int:
    """Brute force: the fewest equal chords over an arc of half-angle ``half`` whose sagitta radius (1 - cos(half /
    n)) is within MAX_SAGITTA_M, at most MAX_ARC_STEPS."""
    n = 1
    while n < MAX_ARC_STEPS and radius * (1 - math.cos(half / n)) > MAX_SAGITTA_M:
        n += 1
    return n


@pytest.mark.parametrize("length, width, turn, chords", [
    (0.8, 0.6, 0.05, 1),       # half diagonal 0.5 m: one chord, sagitta 0.5 (1 - cos 0.05) = 0.62 mm
    (0.8, 0.6, 0.12, 1),       # one chord still: 0.5 (1 - cos 0.12) = 3.6 mm <= 5 mm
    (0.8, 0.6, 0.3, 3),        # 0.5 (1 - cos 0.15) = 5.6 mm > 5 mm, 0.5 (1 - cos 0.1) = 2.5 mm
    (0.8, 0.6, math.pi, 23),   # a half turn: 0.5 (1 - cos(pi / 23)) = 4.66 mm, 22 chords give 5.09 mm
    (8.0, 6.0, math.pi, 64),   # half diagonal 5 m: 71 chords would be needed; at most 64 (sagitta 6.0 mm)
])
def test_each_corner_arc_is_cut_in_the_fewest_equal_chords_within_the_sagitta_target(length, width, turn, chords):
    """Module doc: each corner's arc is replaced by the hull of points on it, dilated by the chord's sagitta
    r (1 - cos(delta / 2)); MAX_SAGITTA_M is the target of that error and MAX_ARC_STEPS the most chords. A body that
    cannot move has exactly that dilation (plus ROUNDING_M): with the fewest chords that meet the target (counted
    by brute force), the region is no larger than the target allows and no more points are sampled than needed.
    Pins the chord count ``ceil(2 half / step)`` and its floor of one chord."""
    half_diagonal = math.hypot(length / 2, width / 2)
    assert fewest_chords(half_diagonal, turn) == chords
    sagitta = half_diagonal * (1 - math.cos(turn / chords))
    region = turning_region(length, width, turn)
    assert region.radius == pytest.approx(sagitta + ROUNDING_M, rel=1e-9)
    assert len(region.core) == 4 * (chords + 1) or turn == math.pi   # a half turn: the four arcs' ends meet


# -- the Minkowski sum (models.motion._minkowski) ------------------------------------------------------------------
def regular(n: int, r: float, phase: float, cx: float = 0.0, cy: float = 0.0) -> list[tuple[float, float]]:
    return [(cx + r * math.cos(phase + 2 * math.pi * k / n), cy + r * math.sin(phase + 2 * math.pi * k / n))
            for k in range(n)]


POLYGONS = {
    "square": [(0.0, 0.0), (1.0, 0.0), (1.0, 1.0), (0.0, 1.0)],
    "triangle": [(2.0, 1.0), (5.0, 1.5), (3.0, 4.0)],
    "thin rectangle": [(-3.0, -0.1), (3.0, -0.1), (3.0, 0.1), (-3.0, 0.1)],
    "tilted rectangle": [(x * math.cos(0.4) - y * math.sin(0.4), x * math.sin(0.4) + y * math.cos(0.4))
                         for x, y in ((-0.6, -0.4), (0.6, -0.4), (0.6, 0.4), (-0.6, 0.4))],
    "pentagon": regular(5, 1.3, 0.3, 4.0, -2.0),
    "heptagon": regular(7, 0.7, 1.1, -1.0, 3.0),
    "sector": [(0.0, 0.0)] + regular(9, 2.0, -0.5)[:4],
}


@pytest.mark.parametrize("a", sorted(POLYGONS))
@pytest.mark.parametrize("b", sorted(POLYGONS))
def test_the_edge_merge_gives_the_hull_of_all_pairwise_sums(a, b):
    """Minkowski sum of two convex polygons: hull(a) + hull(b) = hull{p + q} over every pair of vertices (the brute-
    force reference). The merged vertices span the same region, within rounding (each vertex of one within 1e-12 m of
    the other). Pins the edge vectors the merge compares (both ends of each edge)."""
    merged = Shape.hull(_minkowski(POLYGONS[a], POLYGONS[b]))
    brute = Shape.hull([(px + qx, py + qy) for px, py in POLYGONS[a] for qx, qy in POLYGONS[b]])
    assert excess_distance(merged, brute) <= 1e-12
    assert excess_distance(brute, merged) <= 1e-12


# -- the layers of a turning machine (models.motion.motion_blockade) ------------------------------------------------
# T2: stop = (the body turned by up to +-w T about its centre) + (paths of length <= d within w T of the travel
# direction) + the stop margin; warning = stop + the warning margin + (paths of length <= v x warning time within
# w (T + warning time)). T = reaction + v / deceleration is worked out by hand in each test.

def rotated_body(heading: float, length: float = 2.0, width: float = 1.0, dx: float = 0.0, dy: float = 0.0) -> Shape:
    return body_rectangle(dx, dy, heading, length, width)


def test_the_stop_layer_holds_the_body_turned_over_the_whole_stopping_time():
    """1 m/s, 0.5 s reaction, 0.5 m/s^2: T = 0.5 + 1 / 0.5 = 2.5 s and d = 0.5 + 1 / (2 x 0.5) = 1.5 m; turning at
    0.2 rad/s it turns by up to 0.5 rad while stopping. The stop layer (no margin) holds the 2 m x 1 m body turned by
    +-0.5 rad where it stands, and turned by 0.5 rad after the braking distance along a path that turned as much.
    A horizon of reaction + v x deceleration (1 s: 0.2 rad) or a spread of w / T (0.08 rad) leaves the far corner
    of the turned body, 0.5 m x 1.118 m from the centre at 0.96 rad, out by far more than the sagitta allowance."""
    layers = motion_blockade(0.0, 0.0, 0.0, 1.0, 0.0, 0.2, 2.0, 1.0, reaction_time_s=0.5, deceleration_mps2=0.5,
                             stop_margin_m=0.0, warning_margin_m=0.0, warning_time_s=0.0, permitted_speed_mps=0.0,
                             permitted_yaw_rate_rps=0.0)
    assert braking_distance(1.0, 0.5, 0.5) == pytest.approx(1.5)
    for turn in (-0.5, -0.25, 0.0, 0.25, 0.5):
        assert contains(layers.stop, rotated_body(turn)), turn
        assert contains(layers.stop, rotated_body(turn, dx=1.5 * math.cos(turn), dy=1.5 * math.sin(turn))), turn
    corner = (1.118033988749895 * math.cos(0.5 + math.atan2(0.5, 1.0)),
              1.118033988749895 * math.sin(0.5 + math.atan2(0.5, 1.0)))
    assert point_distance(layers.stop, *corner) == 0.0


def warning_reach_problems(layers, speed: float, warning_time: float, directions: list[float]) -> list[float]:
    """The directions in which the warning layer does not hold the stop layer moved by speed x warning time (each
    vertex of the stop core, with the stop radius, moved along the direction)."""
    reach = speed * warning_time
    missing = []
    for angle in directions:
        moved = Shape.hull([(x + reach * math.cos(angle), y + reach * math.sin(angle)) for x, y in layers.stop.core],
                           layers.stop.radius)
        if not contains(layers.warning, moved):
            missing.append(angle)
    return missing


@pytest.mark.parametrize("reaction, deceleration, horizon, yaw_rate, warning_time", [
    (0.0, 10.0, 0.1, 0.5, 3.0),    # T = 0 + 1 / 10: spread 0.5 x 3.1 = 1.55 rad, 3 m ahead
    (0.5, 0.5, 2.5, 0.4, 1.0),     # T = 0.5 + 1 / 0.5: spread 0.4 x 3.5 = 1.4 rad, 1 m ahead
])
def test_the_warning_layer_reaches_as_far_as_the_machine_turns_within_the_warning_time(reaction, deceleration,
                                                                                        horizon, yaw_rate,
                                                                                        warning_time):
    """At 1 m/s, turning at w, the path ahead may turn by w (T + warning time) and is 1 m/s x warning time long
    (T by hand in the table). The warning layer holds the stop layer moved that far along every direction within
    that spread of the velocity (both ends and 200 between), each moved copy a hull of the stop core's vertices with
    the stop radius. A spread of w / (T + tw) or w (T - tw) (0.16 and 0.6 rad here), or a warning radius that
    subtracts the arcs' sagitta or the rounding allowance instead of adding them, does not."""
    layers = motion_blockade(0.0, 0.0, 0.0, 1.0, 0.0, yaw_rate, 2.0, 1.0, reaction_time_s=reaction,
                             deceleration_mps2=deceleration, stop_margin_m=0.0, warning_margin_m=0.0,
                             warning_time_s=warning_time, permitted_speed_mps=0.0, permitted_yaw_rate_rps=0.0)
    assert reaction + 1.0 / deceleration == pytest.approx(horizon)
    spread = yaw_rate * (horizon + warning_time)
    directions = [-spread + 2 * spread * k / 200 for k in range(201)]
    assert warning_reach_problems(layers, 1.0, warning_time, directions) == []
    assert contains(layers.warning, layers.stop)


def test_a_holonomic_machine_at_a_standstill_is_warned_for_in_every_direction():
    """A holonomic machine at a standstill may leave in any direction (T2): permitted 1 m/s, 2 s of warning time,
    so the warning layer holds its stop layer moved 2 m in every direction, behind and beside it too, although it
    turns slowly (0.1 rad/s: 0.2 rad within the warning time around its heading)."""
    layers = motion_blockade(0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 2.0, 1.0, reaction_time_s=0.2, deceleration_mps2=1.0,
                             stop_margin_m=0.0, warning_margin_m=0.0, warning_time_s=2.0, permitted_speed_mps=1.0,
                             permitted_yaw_rate_rps=0.1, holonomic=True)
    directions = [2 * math.pi * k / 72 for k in range(72)]
    assert warning_reach_problems(layers, 1.0, 2.0, directions) == []


def test_a_machine_is_not_holonomic_unless_the_caller_says_so():
    """CONFIG.md: `holonomic` defaults to false, and motion_blockade's default agrees: at a standstill the machine
    leaves forwards or backwards, so its stop layer does not reach 1 m beside the body (braking distance 0.7 m at the
    permitted 1 m/s, 0.2 s, 1 m/s^2: d = 0.2 + 0.5); the same machine declared holonomic does."""
    args = (0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 2.0, 1.0, 0.2, 1.0, 0.0, 0.0, 0.0)
    beside = (0.0, 0.5 + 0.6)
    assert point_distance(motion_blockade(*args, permitted_speed_mps=1.0, permitted_yaw_rate_rps=0.01).stop,
                          *beside) > 0.3
    assert point_distance(motion_blockade(*args, permitted_speed_mps=1.0, permitted_yaw_rate_rps=0.01,
                                          holonomic=True).stop, *beside) == 0.0


def test_a_machine_moving_straight_has_seed_000_s_layers_exactly():
    """No rotation and the velocity along the heading: nothing is sampled, so the layers are seed 000's stretched
    rectangles with exactly the margins as radius (the rounding allowance is added only to sampled shapes). 1 m/s,
    0.5 s, 1 m/s^2: d = 1 m, warning reach 2 m."""
    layers = motion_blockade(0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 2.0, 1.0, reaction_time_s=0.5, deceleration_mps2=1.0,
                             stop_margin_m=0.25, warning_margin_m=0.5, warning_time_s=2.0, permitted_speed_mps=0.0,
                             permitted_yaw_rate_rps=0.0)
    assert layers.stop.radius == 0.25
    assert layers.warning.radius == 0.75
    assert sorted(layers.stop.core) == sorted([(-1.0, -0.5), (2.0, -0.5), (2.0, 0.5), (-1.0, 0.5)])
    assert sorted(layers.warning.core) == sorted([(-1.0, -0.5), (4.0, -0.5), (4.0, 0.5), (-1.0, 0.5)])


def test_the_pose_region_holds_the_body_turned_at_its_largest_yaw_acceleration():
    """T3, H4: a body reported at heading 0 turning at 0.1 rad/s, with a yaw acceleration bound of 0.2 rad/s^2,
    sampled 1 s later, has turned by 0.1 + 0.2 / 2 = 0.2 rad at most and 0.1 - 0.1 = 0 at least (constant
    acceleration, h + w dt +- b dt^2 / 2). The region (no position uncertainty: speed 0) holds the body at both ends
    and between; an interval of b dt^2 / 3 leaves the corner 0.5 m from the centre out by 17 mm, beyond the 5 mm
    sagitta allowance. It is the smaller of the two bounds (the yaw rate bound alone allows +-1 rad): the body
    turned to 0.3 or -0.1 rad, 0.1 rad past what the acceleration allows, is not held (a corner 50 mm out)."""
    region = pose_region(0.0, 0.0, 0.0, 0.0, 0.0, 0.1, report_t_ns=0, sample_t_ns=1_000_000_000, length_m=0.8,
                         width_m=0.6, speed_bound_mps=0.0, yaw_rate_bound_rps=1.0, yaw_accel_bound_rps2=0.2)
    for k in range(11):
        assert contains(region, body_rectangle(0.0, 0.0, 0.02 * k, 0.8, 0.6)), 0.02 * k
    for beyond in (0.3, -0.1):
        assert not contains(region, body_rectangle(0.0, 0.0, beyond, 0.8, 0.6)), beyond
