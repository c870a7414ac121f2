"""models.geometry.excess_distance on a triangular area: the smallest polygon, which has an inside (T3, H4).

The 3-4-5 right triangle (0, 0), (3, 0), (0, 4) has its incircle centred at (1, 1) with radius
(3 + 4 - 5) / 2 = 1, touching each side at a point of that side. A disc centred there with radius rs therefore lies
inside the triangle when rs <= 1, and otherwise reaches rs - 1 beyond each side (along the side's normal, through
its touching point), and no further: excess = max(0, rs - 1). A polygon core of three vertices has an inside just as
one of four does (the `len(core) >= 3` bound of `_signed_core_distance`).
"""
from __future__ import annotations

import math
from fractions import Fraction

import pytest

from models.geometry import Shape, distance, excess_distance

TRIANGLE = Shape.hull([(0.0, 0.0), (3.0, 0.0), (0.0, 4.0)])


@pytest.mark.parametrize("rs,expected", [(0.0, 0.0), (0.5, 0.0), (1.0, 0.0), (1.5, 0.5), (2.25, 1.25)])
def test_a_disc_at_a_triangles_incentre_reaches_beyond_it_by_its_radius_minus_the_inradius(rs, expected):
    shape = Shape.circle(1.0, 1.0, rs) if rs else Shape.hull([(1.0, 1.0)])
    assert excess_distance(TRIANGLE, shape) == pytest.approx(expected, abs=1e-9)


def test_a_triangle_inside_a_thickened_triangle_reaches_nowhere_beyond_it():
    """A small triangle around the incentre, inside the triangle: nothing of it lies outside, even when the area's
    radius is zero and the shape's core vertices are points strictly inside the area's core."""
    small = Shape.hull([(0.8, 0.8), (1.2, 0.8), (0.8, 1.2)], 0.1)
    assert excess_distance(TRIANGLE, small) == 0.0
    # the same small triangle grown by 1.5 m: its vertex (0.8, 0.8) is 0.8 from both legs, so it reaches
    # 1.6 - 0.8 = 0.8 beyond the legs (and less beyond the hypotenuse, which is farther from that corner).
    assert excess_distance(TRIANGLE, small.dilate(1.5)) == pytest.approx(0.8, abs=1e-9)


# --- _core_distance's crossing check: nearly collinear segments ----------------------------------------------------
def exact_segment_distance_squared(p, q) -> Fraction:
    """The squared distance between two disjoint segments in exact rational arithmetic: the least distance from an
    end point of one to the other (for segments that do not cross, one of those four is the distance)."""
    def point_to_segment(c, a, b):
        (cx, cy), (ax, ay), (bx, by) = ((Fraction(u), Fraction(v)) for u, v in (c, a, b))
        ex, ey = bx - ax, by - ay
        t = min(max(((cx - ax) * ex + (cy - ay) * ey) / (ex * ex + ey * ey), Fraction(0)), Fraction(1))
        dx, dy = cx - ax - t * ex, cy - ay - t * ey
        return dx * dx + dy * dy
    return min(point_to_segment(p[0], *q), point_to_segment(p[1], *q), point_to_segment(q[0], *p),
               point_to_segment(q[1], *p))


def test_nearly_collinear_segments_a_gap_apart_are_never_reported_farther_apart_than_they_are():
    """C2: a computed distance may err towards contact, never beyond the true distance. These two segments lie
    nearly on one line with a gap of about 0.46 m between them; the rounded orientation tests read them as crossing,
    so the kernel reports contact (0, the safe side). It must never report more than the exact distance (a mutant
    that answers 1.0 on that path would put the two 0.54 m further apart than they are)."""
    a = ((-36.90429420773318, -7.166892934889589), (-14.904018829064857, 11.013681449038188))
    b = ((-14.548697881513531, 11.3073113607523), (15.477766831825924, 36.12056327743318))
    exact = exact_segment_distance_squared(a, b)
    assert Fraction(0.4) ** 2 < exact < Fraction(0.5) ** 2           # the gap is real
    reported = distance(Shape.hull(list(a)), Shape.hull(list(b)))
    assert reported <= math.sqrt(exact) + 1e-9, (reported, math.sqrt(exact))
