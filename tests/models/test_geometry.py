"""models.geometry against hand-computed numbers and independent brute-force oracles (T2, V1).

The principle under test (DESIGN §3): geometry may over-approximate, never under-approximate. The sampler below
finds certain overlaps by itself; overlaps() must report every one of them (zero missed overlaps), and distance()
must lie between the sampler's upper bound and the support-function lower bound.
"""
from __future__ import annotations

import math

import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from models.geometry import EPS, Shape, contains, distance, overlaps, point_distance
from tests.models.oracles import (point_in_shape_lower, point_outside_certain, sampled_gap,
                                  support_lower_bound)
from tests.models.strategies import shape_pairs, shapes

SLOW = settings(max_examples=250, deadline=None, suppress_health_check=[HealthCheck.too_slow])


# --------------------------------------------------------------------------------------------------------------
# brute force: zero missed overlaps, distance between independent bounds


@SLOW
@given(shape_pairs())
def test_overlaps_never_misses_a_sampled_overlap_and_distance_is_bracketed(pair):
    a, b = pair
    upper = sampled_gap(a, b)          # <= 0: the sampler holds a point of both shapes
    lower = support_lower_bound(a, b)  # a projection gap no shape in A x B can beat
    d = distance(a, b)
    if upper <= 0.0:
        assert overlaps(a, b), f"missed overlap: sampler gap {upper}, distance {d}"
        assert overlaps(b, a)
    assert d <= max(upper, 0.0) + 1e-9
    assert d >= lower - 1e-9
    # Exactness: the support bound is tight, so distance must match it when they are apart ...
    assert d <= max(lower, 0.0) + 1e-6
    # ... and a clear gap is never reported as contact.
    if lower > 1e-6:
        assert not overlaps(a, b)
    assert distance(b, a) == pytest.approx(d, abs=1e-9)


@settings(max_examples=150, deadline=None)
@given(shapes(), st.floats(-6, 6), st.floats(-6, 6))
def test_point_distance_and_contains_point_against_oracles(s, x, y):
    d = point_distance(s, x, y)
    p = Shape.circle(x, y, 0.0)
    assert d == pytest.approx(distance(s, p), abs=1e-12)
    if point_in_shape_lower(s, x, y):
        assert s.contains_point(x, y) and d == 0.0
    if point_outside_certain(s, x, y):
        # Outside by more than EPS must read as outside (exact), by less as inside (over-approximate).
        assert d > 0.0 or support_lower_bound(s, p) <= EPS


# --------------------------------------------------------------------------------------------------------------
# contains(): sound, and exact when the radii allow


def _boundary_points(shape: Shape, n_ring: int = 16):
    """Points of the shape's outline region: core samples pushed out by the radius in many directions."""
    from tests.models.oracles import hull_samples
    for qx, qy in hull_samples(shape.core, per_pair=12, interior=3):
        if shape.radius == 0.0:
            yield float(qx), float(qy)
            continue
        for k in range(n_ring):
            t = 2 * math.pi * k / n_ring
            yield float(qx + shape.radius * math.cos(t)), float(qy + shape.radius * math.sin(t))


@settings(max_examples=200, deadline=None)
@given(shapes(), shapes(), st.floats(0.0, 1.0), st.floats(-0.2, 1.2), st.floats(-0.2, 1.2))
def test_contains_is_sound(outer, inner, scale, fx, fy):
    # Shrink inner towards a point near outer, so that containment is sometimes true and sometimes barely not.
    x0, y0, x1, y1 = outer.bbox()
    cx, cy = x0 + fx * (x1 - x0), y0 + fy * (y1 - y0)
    icx, icy = inner.centroid()
    shrunk = Shape(tuple((cx + scale * (x - icx), cy + scale * (y - icy)) for x, y in inner.core),
                   inner.radius * scale)
    if contains(outer, shrunk):
        for x, y in _boundary_points(shrunk):
            assert not point_outside_certain(outer, x, y), f"contains() said yes but ({x}, {y}) is outside"


@settings(max_examples=150, deadline=None)
@given(shapes(), st.floats(0.001, 1.0), st.floats(-3, 3), st.floats(-3, 3))
def test_contains_dilations_and_stretches(s, m, dx, dy):
    assert contains(s, s)
    assert contains(s.dilate(m), s)
    assert not contains(s, s.dilate(m))        # the dilation sticks out by m everywhere
    assert contains(s.stretch(dx, dy), s)
    assert contains(s.dilate(m).stretch(dx, dy), s.stretch(dx, dy))


def test_contains_worked_cases():
    square = Shape.rectangle(-1, -1, 1, 1)
    assert contains(square, Shape.circle(0, 0, 1))            # inscribed disc touches all four sides
    assert not contains(square, Shape.circle(0, 0, 1.01))
    assert not contains(square, Shape.circle(0.5, 0, 0.6))    # pokes out of x = 1 by 0.1
    assert contains(square, Shape.capsule(-0.5, 0, 0.5, 0, 0.5))
    assert not contains(Shape.capsule(0, 0, 4, 0, 1), Shape.circle(2, 0, 1.5))  # a capsule is 1 wide only
    assert contains(Shape.capsule(0, 0, 4, 0, 1), Shape.circle(2, 0, 1))
    assert contains(Shape.circle(0, 0, 5), square)            # corners at sqrt(2) < 5
    assert not contains(Shape.circle(0, 0, 1.4), square)      # corners at sqrt(2) > 1.4
    assert contains(Shape.circle(0, 0, 1.5), square)


# --------------------------------------------------------------------------------------------------------------
# worked numbers


def test_distance_worked_cases():
    # Two unit squares with a 1 m gap along x.
    assert distance(Shape.rectangle(0, 0, 1, 1), Shape.rectangle(2, 0, 3, 1)) == pytest.approx(1.0)
    # Diagonal corner gap: (1,1) to (4,5) is a 3-4-5 triangle.
    assert distance(Shape.rectangle(0, 0, 1, 1), Shape.rectangle(4, 5, 6, 7)) == pytest.approx(5.0)
    # Circles: centres 5 apart, radii 1 and 1.5 -> 2.5.
    assert distance(Shape.circle(0, 0, 1), Shape.circle(3, 4, 1.5)) == pytest.approx(2.5)
    # Touching squares share an edge: closed sets meet.
    assert distance(Shape.rectangle(0, 0, 1, 1), Shape.rectangle(1, 0, 2, 1)) == 0.0
    assert overlaps(Shape.rectangle(0, 0, 1, 1), Shape.rectangle(1, 1, 2, 2))  # corner touch
    # Crossing segments (an X) meet although every vertex is far from the other segment.
    assert overlaps(Shape.capsule(-1, -1, 1, 1, 0), Shape.capsule(-1, 1, 1, -1, 0))
    # Collinear disjoint segments: gap 1.
    assert distance(Shape.capsule(0, 0, 1, 0, 0), Shape.capsule(2, 0, 3, 0, 0)) == pytest.approx(1.0)
    # Parallel capsules: lines 3 apart, radii 0.5 each -> 2.
    assert distance(Shape.capsule(0, 0, 5, 0, 0.5), Shape.capsule(1, 3, 4, 3, 0.5)) == pytest.approx(2.0)
    # A small square deep inside a big one: containment is overlap.
    assert overlaps(Shape.rectangle(-10, -10, 10, 10), Shape.rectangle(-1, -1, 1, 1))
    # Point to triangle (0,0),(4,0),(0,4): from (3,3) the hypotenuse x + y = 4 is |3+3-4|/sqrt(2) = sqrt(2) away.
    tri = Shape.hull([(0, 0), (4, 0), (0, 4)])
    assert point_distance(tri, 3, 3) == pytest.approx(math.sqrt(2))
    assert point_distance(tri, 1, 1) == 0.0
    assert tri.contains_point(2, 2)      # on the hypotenuse: closed
    assert not tri.contains_point(2.01, 2.01)


def test_tolerance_reads_a_hair_gap_as_contact():
    a = Shape.rectangle(0, 0, 1, 1)
    assert overlaps(a, Shape.rectangle(1 + EPS / 2, 0, 2, 1))   # in doubt: overlap
    assert not overlaps(a, Shape.rectangle(1 + 1e-6, 0, 2, 1))  # a micrometre is a real gap


# --------------------------------------------------------------------------------------------------------------
# construction and normalisation


def test_hull_normalises_the_core():
    s = Shape.hull([(1, 1), (0, 0), (1, 0), (0, 1), (0.5, 0.5), (1, 0), (0.5, 0)])
    assert s.core == ((0.0, 0.0), (1.0, 0.0), (1.0, 1.0), (0.0, 1.0))  # CCW, interior/collinear/duplicates gone
    assert Shape.hull([(2, 2), (0, 0), (1, 1)]).core == ((0.0, 0.0), (2.0, 2.0))
    assert Shape.hull([(3, 4), (3, 4)]).core == ((3.0, 4.0),)
    # Built directly, a Shape is normalised the same way; equal sets of points give equal shapes.
    assert Shape(((1, 1), (0, 0), (1, 0), (0, 1))) == Shape.rectangle(0, 0, 1, 1)
    assert Shape.rectangle(1, 1, 0, 0) == Shape.rectangle(0, 0, 1, 1)


def test_operations_worked():
    s = Shape.rectangle(0, 0, 2, 1)
    assert s.bbox() == (0.0, 0.0, 2.0, 1.0)
    assert s.dilate(0.5).bbox() == (-0.5, -0.5, 2.5, 1.5)
    assert s.stretch(3, 0).bbox() == (0.0, 0.0, 5.0, 1.0)
    assert s.stretch(3, 0) == Shape.rectangle(0, 0, 5, 1)
    assert s.centroid() == pytest.approx((1.0, 0.5))
    assert Shape.hull([(0, 0), (3, 0), (0, 3)]).centroid() == pytest.approx((1.0, 1.0))  # triangle: vertex mean
    assert Shape.capsule(0, 0, 4, 2, 1).centroid() == (2.0, 1.0)
    assert Shape.circle(0, 0, 1).stretch(2, 0) == Shape.capsule(0, 0, 2, 0, 1)


@pytest.mark.parametrize("build, message", [
    (lambda: Shape.hull([]), "at least one point"),
    (lambda: Shape.hull([(0, math.nan)]), "finite"),
    (lambda: Shape.hull([(math.inf, 0)]), "finite"),
    (lambda: Shape.hull([(0, 0)], -1.0), "radius"),
    (lambda: Shape.circle(0, 0, -0.1), "radius"),
    (lambda: Shape.circle(0, 0, math.nan), "radius"),
    (lambda: Shape.hull([(0, 0, 0)]), "pair"),
    (lambda: Shape.hull([("a", 0)]), "number"),
    (lambda: Shape.hull([(True, 0)]), "number"),
    (lambda: Shape.circle(0, 0, 1).dilate(-1), "margin"),
    (lambda: Shape.circle(0, 0, 1).dilate(math.inf), "margin"),
    (lambda: Shape.circle(0, 0, 1).stretch(math.nan, 0), "stretch"),
    (lambda: point_distance(Shape.circle(0, 0, 1), math.nan, 0), "point x"),
])
def test_bad_input_raises_naming_the_problem(build, message):
    with pytest.raises(ValueError, match=message):
        build()


@settings(max_examples=100, deadline=None)
@given(st.lists(st.tuples(st.floats(-4, 4), st.floats(-4, 4)), min_size=1, max_size=8), st.randoms())
def test_hull_is_order_independent(points, rnd):
    shuffled = list(points)
    rnd.shuffle(shuffled)
    assert Shape.hull(points) == Shape.hull(shuffled)


def test_the_crossing_check_sees_a_crossing_on_its_own():
    # The axis test normally catches an X first; the edge-level check must also stand alone.
    from models.geometry import _any_edges_cross, _core_distance
    x1, x2 = [((-1, -1), (1, 1))], [((-1, 1), (1, -1))]
    assert _any_edges_cross(x1, x2) and _any_edges_cross(x2, x1)
    assert not _any_edges_cross([((0, 0), (1, 0))], [((0, 1), (1, 1))])
    assert not _any_edges_cross([((0, 0), (2, 0))], [((1, 0), (1, 3))])        # a T junction touches: no crossing
    assert _core_distance(((0, 0), (2, 0)), ((1, 0), (1, 3))) == 0.0
    assert _core_distance(((0, 0), (1, 0)), ((0, 1), (1, 1))) == 1.0


def test_nearly_collinear_points_give_a_clean_core():
    # Found by hypothesis: rounding kept the middle point in both monotone chains, so the hull repeated a vertex
    # and had zero area (the centroid divided by zero). The core must stay duplicate-free and usable.
    pts = ((-3.0, -1.9930593600850621), (-1.3125, -0.8719634700372146), (-0.75, -0.49826484002126553),
           (-1.3125, -0.8719634700372146))
    s = Shape(pts)
    assert len(set(s.core)) == len(s.core)
    cx, cy = s.centroid()
    assert -3.0 <= cx <= -0.75 and -1.9930593600850621 <= cy <= -0.49826484002126553
    assert all(s.contains_point(x, y) for x, y in pts)
