"""models.geometry.excess_distance on a triangular area: the smallest polygon, which has an inside (T3, H4).

The 3-4-5 right triangle (0, 0), (3, 0), (0, 4) has its incircle centred at (1, 1) with radius
(3 + 4 - 5) / 2 = 1, touching each side at a point of that side. A disc centred there with radius rs therefore lies
inside the triangle when rs <= 1, and otherwise reaches rs - 1 beyond each side (along the side's normal, through
its touching point), and no further: excess = max(0, rs - 1). A polygon core of three vertices has an inside just as
one of four does (the `len(core) >= 3` bound of `_signed_core_distance`).
"""
from __future__ import annotations

import pytest

from models.geometry import Shape, excess_distance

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
