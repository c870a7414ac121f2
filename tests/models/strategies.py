"""hypothesis strategies for random shapes (hulls, capsules, circles, rectangles; dilated and stretched)."""
from __future__ import annotations

import math

from hypothesis import strategies as st

from models.geometry import Shape, _core_distance

coord = st.floats(min_value=-4.0, max_value=4.0, allow_nan=False, allow_infinity=False)
radius = st.one_of(st.just(0.0), st.floats(min_value=0.0, max_value=1.5))
small = st.floats(min_value=-3.0, max_value=3.0, allow_nan=False, allow_infinity=False)


@st.composite
def base_shapes(draw) -> Shape:
    kind = draw(st.sampled_from(["hull", "hull", "circle", "capsule", "rectangle", "point", "collinear"]))
    if kind == "hull":
        pts = draw(st.lists(st.tuples(coord, coord), min_size=1, max_size=7))
        return Shape.hull(pts, draw(radius))
    if kind == "circle":
        return Shape.circle(draw(coord), draw(coord), draw(radius))
    if kind == "capsule":
        return Shape.capsule(draw(coord), draw(coord), draw(coord), draw(coord), draw(radius))
    if kind == "rectangle":
        return Shape.rectangle(draw(coord), draw(coord), draw(coord), draw(coord))
    if kind == "point":
        return Shape.hull([(draw(coord), draw(coord))])
    # Collinear points: a degenerate core that must reduce to a segment.
    x0, y0, dx, dy = draw(coord), draw(coord), draw(small), draw(small)
    ts = draw(st.lists(st.floats(min_value=-1.0, max_value=1.0), min_size=2, max_size=5))
    return Shape.hull([(x0 + t * dx, y0 + t * dy) for t in ts], draw(radius))


@st.composite
def shapes(draw) -> Shape:
    s = draw(base_shapes())
    for op in draw(st.lists(st.sampled_from(["dilate", "stretch"]), max_size=2)):
        if op == "dilate":
            s = s.dilate(draw(st.floats(min_value=0.0, max_value=1.0)))
        else:
            s = s.stretch(draw(small), draw(small))
    return s


def translated(s: Shape, dx: float, dy: float) -> Shape:
    return Shape(tuple((x + dx, y + dy) for x, y in s.core), s.radius)


def _raw_gap(a: Shape, b: Shape) -> float:
    """The gap before the EPS snap: used only to place b at true contact; the tests judge with oracles."""
    return _core_distance(a.core, b.core) - a.radius - b.radius


@st.composite
def shape_pairs(draw) -> tuple[Shape, Shape]:
    """Independent pairs, and pairs pushed to within a hair of contact (the cases that matter)."""
    a, b = draw(shapes()), draw(shapes())
    if draw(st.booleans()):
        return a, b
    # Slide b along a random direction to the touching position (bisection), then offset by a small gap.
    theta = draw(st.floats(min_value=0.0, max_value=2 * math.pi))
    ux, uy = math.cos(theta), math.sin(theta)
    # Start from b centred on a's core centroid (certainly overlapping: both centroids lie in their cores).
    (acx, acy), (bcx, bcy) = a.centroid(), b.centroid()
    b = translated(b, acx - bcx, acy - bcy)
    far = 30.0
    lo, hi = 0.0, far  # b moved by (far - lo) u is apart, by (far - hi) u it meets a
    start = translated(b, far * ux, far * uy)
    if _raw_gap(a, start) <= 0.0:
        return a, b
    for _ in range(80):
        mid = (lo + hi) / 2
        if _raw_gap(a, translated(b, (far - mid) * ux, (far - mid) * uy)) <= 0.0:
            hi = mid
        else:
            lo = mid
    offset = draw(st.sampled_from([-1e-3, -1e-6, 0.0, 1e-10, 1e-6, 1e-3, 0.05]))
    shift = far - lo + offset
    return a, translated(b, shift * ux, shift * uy)
