"""models.geometry: hand-computed hulls, centroids, distances and containments at the boundaries the module promises
(closed shapes, the EPS contact rule, the CONTAIN_TOL slack), and refusals of bad input naming what is wrong."""
from __future__ import annotations

import math

import pytest

from models.geometry import EPS, Shape, contains, distance, overlaps, point_distance

# -- construction and normalisation ---------------------------------------------------------------------------------


@pytest.mark.parametrize("points, core", [
    # Lexicographically smallest point first, then counter-clockwise.
    ([(2, 2), (0, 2), (2, 0), (0, 0)], ((0.0, 0.0), (2.0, 0.0), (2.0, 2.0), (0.0, 2.0))),
    # Three points given clockwise come out counter-clockwise.
    ([(0, 0), (0, 1), (1, 0)], ((0.0, 0.0), (1.0, 0.0), (0.0, 1.0))),
    # A collinear point on the lower chain (1, 0) and on the upper chain (1, 2) are dropped.
    ([(0, 0), (1, 0), (2, 0), (2, 2), (1, 2), (0, 2)], ((0.0, 0.0), (2.0, 0.0), (2.0, 2.0), (0.0, 2.0))),
    # An interior point and a repeated vertex are dropped.
    ([(0, 0), (4, 0), (0, 4), (1, 1), (4, 0)], ((0.0, 0.0), (4.0, 0.0), (0.0, 4.0))),
    # Collinear points: the two extreme ones, smallest first.
    ([(2, 1), (0, 0), (4, 2), (6, 3)], ((0.0, 0.0), (6.0, 3.0))),
    ([(1, 0), (0, 0), (2, 0)], ((0.0, 0.0), (2.0, 0.0))),
    # Two points: sorted; one point (repeated): itself.
    ([(3, 1), (1, 3)], ((1.0, 3.0), (3.0, 1.0))),
    ([(5, 5), (5, 5), (5, 5)], ((5.0, 5.0),)),
    # A pentagon keeps all five vertices.
    ([(0, 0), (2, 0), (3, 2), (1, 3), (-1, 2)], ((-1.0, 2.0), (0.0, 0.0), (2.0, 0.0), (3.0, 2.0), (1.0, 3.0))),
])
def test_the_core_is_the_ccw_hull_from_its_smallest_point(points, core):
    """Any point list becomes its convex hull: counter-clockwise from the lexicographically smallest vertex, with
    interior, collinear and repeated points gone; collinear input becomes its two extreme points."""
    assert Shape.hull(points).core == core
    assert Shape(tuple(points)).core == core


def test_constructors_build_the_named_shapes():
    """circle, capsule, rectangle and hull give the documented core and radius, as floats; the default radius is
    zero."""
    c = Shape.circle(1, 2, 3)
    assert c.core == ((1.0, 2.0),) and c.radius == 3.0 and type(c.radius) is float
    cap = Shape.capsule(4, 1, 0, 2, 0.5)
    assert cap.core == ((0.0, 2.0), (4.0, 1.0)) and cap.radius == 0.5
    r = Shape.rectangle(3, 4, 1, 2)
    assert r.core == ((1.0, 2.0), (3.0, 2.0), (3.0, 4.0), (1.0, 4.0)) and r.radius == 0.0
    assert Shape.hull([(0, 0), (1, 1)]).radius == 0.0
    assert Shape(((0, 0),)).radius == 0.0
    assert Shape.hull([(0, 0)], 2).radius == 2.0
    assert all(type(v) is float for p in Shape(((1, 2), (3, 5), (0, 4))).core for v in p)


@pytest.mark.parametrize("build, message", [
    (lambda: Shape(5), r"^shape core must be a sequence of \(x, y\) points$"),
    (lambda: Shape(None), r"^shape core must be a sequence of \(x, y\) points$"),
    (lambda: Shape(()), r"^shape core must have at least one point$"),
    (lambda: Shape.hull([]), r"^shape core must have at least one point$"),
    (lambda: Shape(((0, 0), (1, 2, 3))), r"^shape core point 1 must be an \(x, y\) pair$"),
    (lambda: Shape(((0, 0), (1, 1), 7)), r"^shape core point 2 must be an \(x, y\) pair$"),
    (lambda: Shape(((0, 0), (1,))), r"^shape core point 1 must be an \(x, y\) pair$"),
    (lambda: Shape(((0, 0), (math.nan, 0))), r"^shape core point 1 x must be finite, got nan$"),
    (lambda: Shape(((0, 0), (1, 1), (0, math.inf))), r"^shape core point 2 y must be finite, got inf$"),
    (lambda: Shape((("a", 0),)), r"^shape core point 0 x must be a number, got str$"),
    (lambda: Shape(((0, None),)), r"^shape core point 0 y must be a number, got NoneType$"),
    (lambda: Shape(((0, 0),), -1), r"^shape radius must be >= 0, got -1.0$"),
    (lambda: Shape(((0, 0),), math.nan), r"^shape radius must be finite, got nan$"),
    (lambda: Shape.circle(0, 0, 1).dilate(-0.5), r"^dilation margin must be >= 0, got -0.5$"),
    (lambda: Shape.circle(0, 0, 1).dilate(math.inf), r"^dilation margin must be finite, got inf$"),
    (lambda: Shape.circle(0, 0, 1).stretch(math.nan, 0), r"^stretch dx must be finite, got nan$"),
    (lambda: Shape.circle(0, 0, 1).stretch(0, math.inf), r"^stretch dy must be finite, got inf$"),
    (lambda: point_distance(Shape.circle(0, 0, 1), math.nan, 0), r"^point x must be finite, got nan$"),
    (lambda: point_distance(Shape.circle(0, 0, 1), 0, -math.inf), r"^point y must be finite, got -inf$"),
    (lambda: Shape.circle(0, 0, 1).contains_point(0, math.nan), r"^point y must be finite, got nan$"),
])
def test_bad_input_is_refused_naming_the_point_coordinate_or_quantity(build, message):
    """Every refusal names what is wrong: which core point (by position) and which coordinate, the radius, the
    dilation margin, the stretch component or the query point coordinate."""
    with pytest.raises(ValueError, match=message):
        build()


# -- operations ------------------------------------------------------------------------------------------------------


def test_dilate_adds_the_margin_to_the_radius_only():
    """Dilation by m keeps the core and adds m to the radius; by 0 it is the same shape."""
    s = Shape.hull([(0, 0), (2, 0), (1, 2)], 0.25)
    d = s.dilate(0.5)
    assert d.core == s.core and d.radius == 0.75
    assert d == Shape(s.core, 0.75)
    assert s.dilate(0) == s
    assert Shape.circle(1, 1, 0).dilate(2).bbox() == (-1.0, -1.0, 3.0, 3.0)


def test_stretch_sweeps_the_shape_along_the_motion():
    """stretch(dx, dy) is the hull of the core and its translate, radius unchanged: a square moved up becomes a taller
    rectangle, a disc moved diagonally becomes a capsule."""
    assert Shape.rectangle(0, 0, 2, 1).stretch(0, 3) == Shape.rectangle(0, 0, 2, 4)
    assert Shape.rectangle(0, 0, 2, 1).stretch(-1, 0) == Shape.rectangle(-1, 0, 2, 1)
    assert Shape.circle(1, 1, 0.5).stretch(-2, 3) == Shape.capsule(1, 1, -1, 4, 0.5)
    assert Shape.circle(1, 1, 0.5).stretch(0, 0) == Shape.circle(1, 1, 0.5)


@pytest.mark.parametrize("shape, box", [
    (Shape.capsule(0, 0, 4, 2, 1), (-1.0, -1.0, 5.0, 3.0)),
    (Shape.hull([(1, 5), (3, -2), (-4, 0)], 0.5), (-4.5, -2.5, 3.5, 5.5)),
    (Shape.circle(-2, 3, 0), (-2.0, 3.0, -2.0, 3.0)),
])
def test_bbox_includes_the_radius_and_is_stable(shape, box):
    """bbox is (xmin, ymin, xmax, ymax) of the core widened by the radius, the same on every call."""
    assert shape.bbox() == box
    assert shape.bbox() == box


def test_centroid_of_points_segments_and_polygons():
    """The gravity point: the point itself, a segment's midpoint, a polygon's area centroid (not its vertex mean):
    the quadrilateral (0,0), (4,0), (4,2), (0,4) is a 4 x 2 rectangle (area 8 at (2, 1)) plus a triangle (area 4 at
    (4/3, 8/3)), so its centroid is (16/9, 14/9), where the vertex mean would be (2, 1.5)."""
    assert Shape.circle(3, -4, 1).centroid() == (3.0, -4.0)
    assert Shape.capsule(0, 1, 4, -3, 1).centroid() == (2.0, -1.0)
    quad = Shape.hull([(0, 0), (4, 0), (4, 2), (0, 4)])
    assert quad.centroid() == pytest.approx((16 / 9, 14 / 9), abs=1e-12)
    # The same shape far from the origin: the centroid moves with it (the sums are taken relative to a vertex).
    far = Shape.hull([(1000 + x, -500 + y) for x, y in quad.core])
    assert far.centroid() == pytest.approx((1000 + 16 / 9, -500 + 14 / 9), abs=1e-9)
    # The quadrilateral (0,0), (4,1), (3,4), (0,2) as a fan of two triangles from (0,0): area 13/2 at (7/3, 5/3) and
    # area 3 at (1, 2), so the centroid is (109/57, 101/57).
    assert Shape.hull([(0, 2), (3, 4), (4, 1), (0, 0)]).centroid() == pytest.approx((109 / 57, 101 / 57), abs=1e-12)
    # A triangle: the area centroid is the vertex mean.
    assert Shape.hull([(0, 0), (6, 0), (0, 3)]).centroid() == pytest.approx((2.0, 1.0), abs=1e-12)


def _quad(x0, y0, h, vertical=False):
    """The quadrilateral (0,0), (3,0), (1,h), (0,h) moved to (x0, y0), or its mirror image about y = x (then h is
    its width): doubled area 4h; area centroid 13/12 along its length, vertex mean 1."""
    pts = [(0, 0), (3, 0), (1, h), (0, h)]
    if vertical:
        pts = [(y, x) for x, y in pts]
    return Shape.hull([(x0 + x, y0 + y) for x, y in pts])


@pytest.mark.parametrize("x0, y0, h, vertical, along", [
    # Slivers (doubled area 4h <= 1e-12 x (width^2 + height^2) = 9e-12): the vertex mean, 1 along the length.
    (0, 0, 1e-13, False, 1.0),
    (0, 0, 1e-12, False, 1.0),
    (0, 0, 1e-13, True, 1.0),
    (0, 0, 1e-12, True, 1.0),
    (0, 0, 2e-12, True, 1.0),
    # Thin but not slivers (4h > 9e-12): the area centroid, 13/12 along the length, wherever the shape lies.
    (0, 0, 1e-11, False, 13 / 12),
    (10, 0, 1e-11, False, 13 / 12),
    (0, -10, 1e-11, False, 13 / 12),
    (0, 10, 1e-11, False, 13 / 12),
    (-10, 0, 1e-11, True, 13 / 12),
    (0, 0, 1e-3, False, 13 / 12),
    (0, 0, 1e-3, True, 13 / 12),
])
def test_centroid_switches_to_the_vertex_mean_only_for_slivers(x0, y0, h, vertical, along):
    """A polygon whose doubled area is at most 1e-12 times its squared bounding-box diagonal is a sliver whose
    area-weighted centroid is ill-conditioned, so the vertex mean is returned; any thicker polygon gets its area
    centroid. A 3 m quadrilateral 1e-13 to 2e-12 m thin is a sliver, 1e-11 m thin is not, lying along x or y and
    wherever it is placed (the cut-off depends on its extent, not its position)."""
    s = _quad(x0, y0, h, vertical)
    assert len(s.core) == 4
    cx, cy = s.centroid()
    length_coord, offset = (cy, y0) if vertical else (cx, x0)
    assert length_coord - offset == pytest.approx(along, abs=1e-6)


# -- distances --------------------------------------------------------------------------------------------------------


@pytest.mark.parametrize("x, y, expected", [
    (2, 3, 3.0),          # above the middle of the segment
    (2, -3, 3.0),
    (-3, 4, 5.0),         # beyond the start: distance to (0, 0)
    (7, 4, 5.0),          # beyond the end: distance to (4, 0)
    (4, 0, 0.0),          # an end point
    (1, 0, 0.0),          # on the segment
])
def test_point_to_segment_distance_clamps_to_the_end_points(x, y, expected):
    """Distance from a point to the segment (0,0)-(4,0): perpendicular within it, to the nearer end point beyond
    it (3-4-5 triangles)."""
    assert point_distance(Shape.capsule(0, 0, 4, 0, 0), x, y) == pytest.approx(expected, abs=1e-12)


def test_point_to_a_slanted_segment_and_to_a_point():
    """The segment (0,0)-(3,4) and the point (-2.5, 5) 5 m off its middle along the normal (-4, 3)/5; a point core
    is the plain Euclidean distance, less its radius."""
    assert point_distance(Shape.capsule(0, 0, 3, 4, 0), -2.5, 5) == pytest.approx(5.0, abs=1e-12)
    assert point_distance(Shape.capsule(0, 0, 3, 4, 1), -2.5, 5) == pytest.approx(4.0, abs=1e-12)
    assert point_distance(Shape.capsule(3, 4, 0, 0, 0), 5.5, -1) == pytest.approx(5.0, abs=1e-12)
    assert point_distance(Shape.circle(1, 1, 0), 4, 5) == 5.0
    assert point_distance(Shape.circle(1, 1, 2), 4, 5) == 3.0
    assert point_distance(Shape.circle(1, 1, 6), 4, 5) == 0.0


@pytest.mark.parametrize("x, y, expected", [
    (1, 1, 0.0),                       # inside
    (0.5, 0.1, 0.0),
    (2, 2, 0.0),                       # on the hypotenuse
    (0, 0, 0.0),                       # a vertex
    (3, 3, math.sqrt(2)),              # off the hypotenuse x + y = 4
    (-1, 2, 1.0),                      # left of the edge x = 0
    (2, -3, 3.0),                      # below the edge y = 0
    (-3, -4, 5.0),                     # nearest to the vertex (0, 0)
    (7, -4, 5.0),                      # nearest to the vertex (4, 0)
])
def test_point_to_triangle_distance(x, y, expected):
    """Distance from points to the triangle (0,0), (4,0), (0,4): zero inside and on its boundary, the distance to the
    nearest edge or vertex outside."""
    tri = Shape.hull([(0, 0), (4, 0), (0, 4)])
    assert point_distance(tri, x, y) == pytest.approx(expected, abs=1e-12)
    assert tri.contains_point(x, y) is (expected == 0.0)


@pytest.mark.parametrize("dx, dy", [(0, 0), (10, -7), (-3.5, 12)])
def test_a_gap_along_a_slanted_axis_is_measured(dx, dy):
    """The triangle (0,0), (2,0), (0,2) and shapes beyond its hypotenuse x + y = 2 are apart along the normal (1, 1)
    only (their x and y projections overlap): the point (1.5, 1.5) is sqrt(2)/2 away, and a parallel segment
    through it as well; the same wherever the pair is moved to."""
    def moved(points):
        return [(x + dx, y + dy) for x, y in points]
    tri = Shape.hull(moved([(0, 0), (2, 0), (0, 2)]))
    pt = Shape.hull(moved([(1.5, 1.5)]))
    assert distance(tri, pt) == pytest.approx(math.sqrt(0.5), abs=1e-12)
    assert distance(pt, tri) == pytest.approx(math.sqrt(0.5), abs=1e-12)
    seg = Shape.hull(moved([(2.5, 0.5), (0.5, 2.5)]))
    assert distance(tri, seg) == pytest.approx(math.sqrt(0.5), abs=1e-12)
    assert distance(seg, tri) == pytest.approx(math.sqrt(0.5), abs=1e-12)
    # A second triangle facing the first across that gap: again only the slanted axis separates them.
    other = Shape.hull(moved([(1.5, 1.5), (3, 1), (1, 3)]))
    assert distance(tri, other) == pytest.approx(math.sqrt(0.5), abs=1e-12)
    assert distance(other, tri) == pytest.approx(math.sqrt(0.5), abs=1e-12)
    assert not overlaps(tri, other)
    # Moved onto the hypotenuse they touch.
    assert overlaps(tri, Shape.hull(moved([(1, 1), (3, 1), (1, 3)])))


@pytest.mark.parametrize("a, b, expected", [
    (Shape.rectangle(0, 0, 1, 1), Shape.rectangle(3, 0, 4, 1), 2.0),           # apart along x
    (Shape.rectangle(0, 0, 1, 1), Shape.rectangle(0, -3, 1, -2), 2.0),         # apart along y
    (Shape.rectangle(0, 0, 1, 1), Shape.rectangle(4, 5, 6, 7), 5.0),           # corner to corner, 3-4-5
    (Shape.circle(0, 0, 0), Shape.circle(3, 4, 0), 5.0),                       # two points
    (Shape.circle(0, 0, 1), Shape.circle(3, 4, 1.5), 2.5),
    (Shape.capsule(0, 0, 4, 0, 0), Shape.capsule(6, 0, 9, 0, 0), 2.0),         # collinear segments
    (Shape.capsule(0, 0, 0, 4, 0), Shape.capsule(0, 7, 0, 9, 0), 3.0),         # collinear, vertical
    (Shape.capsule(0, 0, 4, 0, 0), Shape.capsule(1, 3, 3, 3, 0), 3.0),         # parallel segments
    (Shape.capsule(0, 0, 4, 0, 0), Shape.capsule(7, 4, 9, 9, 0), 5.0),         # end point to end point
    (Shape.capsule(0, 0, 4, 0, 0), Shape.capsule(2, 1, 2, 5, 0), 1.0),         # a T that stops short
    (Shape.capsule(0, 0, 4, 0, 0), Shape.capsule(2, -5, 2, -1, 0), 1.0),       # ... from below (its end point)
    (Shape.capsule(0, 0, 0, 4, 0), Shape.capsule(1, 2, 5, 2, 0), 1.0),         # ... from the side
    (Shape.capsule(0, 0, 0, 4, 0), Shape.capsule(-5, 2, -1, 2, 0), 1.0),
    # A short segment leaning over a long one without reaching it: 0.05 from its lower end, whichever end that is
    # (the long segment's line crosses neither; its end points lie on both sides of the short one's line).
    (Shape.capsule(0, 0, 10, 0, 0), Shape.capsule(5, 1, 6, 0.05, 0), 0.05),
    (Shape.capsule(0, 0, 10, 0, 0), Shape.capsule(5, 0.05, 6, 1, 0), 0.05),
    (Shape.capsule(0, 0, 10, 0, 0), Shape.capsule(5, -1, 6, -0.05, 0), 0.05),
    (Shape.capsule(0, 0, 10, 0, 0), Shape.capsule(5, -0.05, 6, -1, 0), 0.05),
    (Shape.capsule(-1, -1, 1, 1, 0), Shape.capsule(-1, 1, 1, -1, 0), 0.0),     # an X
    (Shape.capsule(-1, 1, 1, -1, 0), Shape.capsule(1, 1, -1, -1, 0), 0.0),     # the X drawn the other way
    (Shape.rectangle(-10, -10, 10, 10), Shape.rectangle(-1, -1, 1, 1), 0.0),   # one inside the other
    (Shape.rectangle(-1, -1, 1, 1), Shape.rectangle(-10, -10, 10, 10), 0.0),
    (Shape.rectangle(-10, -10, 10, 10), Shape.circle(3, 4, 0), 0.0),           # a point inside a polygon
    (Shape.rectangle(0, 10, 10, 20), Shape.rectangle(4, 14, 6, 16), 0.0),       # nested, away from the origin
    (Shape.rectangle(10, -20, 20, -10), Shape.rectangle(14, -16, 16, -14), 0.0),
    (Shape.hull([(10, 10), (20, 10), (15, 20)]), Shape.circle(15, 13, 0), 0.0),
    (Shape.hull([(-20, 10), (-10, 10), (-15, 20)]), Shape.circle(-15, 13, 0), 0.0),
    (Shape.rectangle(-1, -1, 1, 1), Shape.capsule(-5, 0, 5, 0, 0), 0.0),       # a segment through a polygon
    (Shape.rectangle(0, 0, 1, 1), Shape.rectangle(1, 0, 2, 1), 0.0),           # a shared edge
    (Shape.rectangle(0, 0, 1, 1), Shape.rectangle(1, 1, 2, 2), 0.0),           # a shared corner
])
def test_distance_worked_cases(a, b, expected):
    """Exact distances between cores and shapes worked by hand, in both argument orders; zero whenever the closed
    shapes meet (crossing, nested, touching)."""
    assert distance(a, b) == pytest.approx(expected, abs=1e-12)
    assert distance(b, a) == pytest.approx(expected, abs=1e-12)
    assert overlaps(a, b) is (expected == 0.0)


def test_both_radii_are_subtracted():
    """distance is the core distance minus both radii: centres 10 apart with radii 1 and 2 leave 7, and radii that
    together exceed the core distance give contact (0, never negative)."""
    assert distance(Shape.circle(0, 0, 1), Shape.circle(10, 0, 2)) == 7.0
    assert distance(Shape.circle(0, 0, 2), Shape.circle(10, 0, 1)) == 7.0
    assert distance(Shape.circle(0, 0, 6), Shape.circle(10, 0, 6)) == 0.0
    assert point_distance(Shape.circle(0, 0, 6), 10, 0) == 4.0


def test_a_gap_of_exactly_eps_is_contact_and_just_above_is_not():
    """The contact rule is gap <= EPS (inclusive): points exactly EPS apart overlap; 2 EPS apart they are 2 EPS
    apart."""
    assert EPS == 1e-9
    assert distance(Shape.circle(0, 0, 0), Shape.circle(EPS, 0, 0)) == 0.0
    assert overlaps(Shape.circle(0, 0, 0), Shape.circle(0, EPS, 0))
    assert point_distance(Shape.circle(0, 0, 0), EPS, 0) == 0.0
    assert distance(Shape.circle(0, 0, 0), Shape.circle(2 * EPS, 0, 0)) == 2 * EPS
    assert point_distance(Shape.circle(0, 0, 0), 0, 2 * EPS) == 2 * EPS
    assert not overlaps(Shape.circle(0, 0, 0), Shape.circle(2 * EPS, 0, 0))


# -- containment ------------------------------------------------------------------------------------------------------


@pytest.mark.parametrize("outer, inner, expected", [
    # Equal radii (slack 0): containment of the cores decides, including a shape in itself.
    (Shape.circle(0, 0, 1), Shape.circle(0, 0, 1), True),
    (Shape.capsule(0, 0, 4, 0, 1), Shape.capsule(1, 0, 3, 0, 1), True),
    (Shape.capsule(0, 0, 4, 0, 1), Shape.capsule(1, 0, 5, 0, 1), False),
    (Shape.rectangle(0, 0, 2, 2), Shape.rectangle(0, 0, 2, 2), True),           # vertices on the boundary
    (Shape.rectangle(0, 0, 2, 2), Shape.rectangle(0, 0, 2, 2.001), False),
    (Shape.rectangle(0, 0, 2, 2), Shape.rectangle(0, 0, 2 + 1e-9, 2), False),   # out by 1 nm: not certain
    # Outer radius larger: the inner core may come within the slack of the outer core's boundary.
    (Shape.circle(0, 0, 2), Shape.circle(1, 0, 1), True),                        # internally tangent
    (Shape.circle(0, 0, 2), Shape.circle(1.001, 0, 1), False),
    (Shape.rectangle(0, 0, 2, 2).dilate(1), Shape.rectangle(-1, 0, 3, 2), True),
    (Shape.rectangle(0, 0, 2, 2).dilate(1), Shape.circle(2.5, 2.5, 0.25), True),
    (Shape.rectangle(0, 0, 2, 2).dilate(1), Shape.circle(2.7, 2.7, 0.25), False),  # the rounded corner
    # Inner radius larger: only a polygon can hold the wider disc, each inner vertex that deep inside every edge.
    (Shape.rectangle(-1, -1, 1, 1), Shape.circle(0, 0, 1), True),                # inscribed: touches all sides
    (Shape.rectangle(-1, -1, 1, 1), Shape.circle(0, 0, 1.01), False),
    (Shape.rectangle(-1, -1, 1, 1), Shape.circle(0.5, 0, 0.6), False),           # out of x = 1 by 0.1
    (Shape.rectangle(-1, -1, 1, 1), Shape.capsule(-0.5, 0, 0.5, 0, 0.5), True),
    (Shape.rectangle(-2, -2, 2, 2), Shape.capsule(-1, 0, 1, 0, 0.75), True),
    (Shape.rectangle(-2, -2, 2, 2), Shape.capsule(-1.5, 0, 1.5, 0, 0.75), False),  # out of x = +-2 by 0.25
    (Shape.rectangle(0, 0, 6, 4), Shape.circle(3, 2, 2), True),                    # long edges 6, short 4
    (Shape.rectangle(0, 0, 6, 4), Shape.circle(3, 2, 2.5), False),
    (Shape.hull([(0, 0), (6, 0), (0, 6)]), Shape.circle(1.5, 1.5, 1), True),       # a triangle holds a disc
    (Shape.hull([(0, 0), (6, 0), (0, 6)]), Shape.circle(2, 2, 1.5), False),        # off x + y = 6 by 2/sqrt2
    (Shape.rectangle(-1, -1, 1, 1).dilate(0.5), Shape.circle(0, 0, 1.5), True),    # both radii count
    (Shape.rectangle(-1, -1, 1, 1).dilate(0.5), Shape.circle(0, 0, 1.6), False),
    (Shape.capsule(0, 0, 4, 0, 1), Shape.circle(2, 0, 1.5), False),               # a capsule is 1 wide only
    (Shape.circle(0, 0, 1), Shape.circle(0, 0, 1.5), False),
    (Shape.circle(0, 0, 5), Shape.rectangle(-1, -1, 1, 1), True),
    (Shape.circle(0, 0, 1.4), Shape.rectangle(-1, -1, 1, 1), False),              # corners at sqrt(2)
])
def test_contains_worked_cases(outer, inner, expected):
    """contains(outer, inner) is True exactly when inner is a subset of outer, on cases worked by hand: equal, larger
    and smaller outer radius, tangencies that are contained and overhangs that are not."""
    assert contains(outer, inner) is expected


@pytest.mark.parametrize("points", [
    # Three points on one line up to rounding: both monotone chains keep all three, with a computed area of 0.
    [(-1095.9021725312268, 316.22701770876284), (-815.0286166051894, 754.1921141175555),
     (-539.6364423702644, 1183.6101123387439)],
    # Five such points: the chains keep four, whose computed area is -1.7e-16.
    [(-0.44826627214974124, -0.3053160067010292), (-0.5609790673273566, -0.19376281786249352),
     (-0.4129445661193575, -0.3402743176602908), (-1.1667941863843576, 0.40581958332727863),
     (-1.4358055577348274, 0.6720633248712926)],
])
def test_points_collinear_up_to_rounding_give_a_segment_core(points):
    """Points on one line up to rounding, for which the hull's chains keep three or more vertices without a positive
    computed area, become the segment between the two extreme points: a polygon core always has positive area."""
    s = Shape.hull(points)
    assert s.core == (min(points), max(points))
    assert all(s.contains_point(x, y) for x, y in points)


def test_contains_refuses_a_point_just_beyond_an_edge_far_from_the_origin():
    """Soundness up to CONTAIN_TOL far from the origin: a point 2.03e-12 m outside a triangle's edge (exact rational
    arithmetic says so), where the rounded cross product with that edge is 0, is not contained: being on an edge
    line in floating point is not proof of being inside."""
    from fractions import Fraction

    from models.geometry import CONTAIN_TOL
    tri = Shape.hull([(-14084.337733278575, -1093.3750559332111), (94013.98624349033, 71134.47710204258),
                      (8390.73898072778, 19312.448886849466)])
    p = (48911.23507161333, 43836.796641045396)
    x, y = Fraction(p[0]), Fraction(p[1])

    def inside_by(a, b):   # exact signed distance of p inside the edge line a -> b (the core is counter-clockwise)
        ex, ey = Fraction(b[0]) - Fraction(a[0]), Fraction(b[1]) - Fraction(a[1])
        cross = ex * (y - Fraction(a[1])) - ey * (x - Fraction(a[0]))
        return float(cross) / math.hypot(b[0] - a[0], b[1] - a[1])

    core = tri.core
    assert min(inside_by(core[i], core[(i + 1) % 3]) for i in range(3)) < -2 * CONTAIN_TOL
    assert not contains(tri, Shape.circle(p[0], p[1], 0.0))


def test_contains_accepts_rounding_slack_of_exactly_contain_tol():
    """contains() forgives up to CONTAIN_TOL (1e-12 m) of rounding, inclusive, and no more: a disc 1e-12 m off
    centre in an equal disc, or 1e-12 m beyond the internal tangency, or 1e-12 m wider than the square's inscribed
    disc, is contained; 2e-12 or 3e-12 m is not."""
    from models.geometry import CONTAIN_TOL
    assert CONTAIN_TOL == 1e-12
    assert contains(Shape.circle(0, 0, 1), Shape.circle(1e-12, 0, 1))
    assert not contains(Shape.circle(0, 0, 1), Shape.circle(2e-12, 0, 1))
    assert contains(Shape.circle(0, 0, 2), Shape.circle(1 + 1e-12, 0, 1))
    assert not contains(Shape.circle(0, 0, 2), Shape.circle(1 + 3e-12, 0, 1))
    square = Shape.rectangle(-1, -1, 1, 1)
    assert contains(square, Shape.circle(0, 0, 1 + 1e-12))
    assert not contains(square, Shape.circle(0, 0, 1 + 3e-12))
