"""hypothesis strategies for random shapes (hulls, capsules, circles, rectangles; dilated and stretched)."""
from __future__ import annotations

import math

from hypothesis import strategies as st

from models.geometry import Shape, distance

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


@st.composite
def shape_pairs(draw) -> tuple[Shape, Shape]:
    """Independent pairs, and pairs pushed to within a hair of contact (the cases that matter)."""
    a, b = draw(shapes()), draw(shapes())
    if draw(st.booleans()):
        return a, b
    # Slide b along a random direction to the touching position (bisection), then offset by a small gap.
    theta = draw(st.floats(min_value=0.0, max_value=2 * math.pi))
    ux, uy = math.cos(theta), math.sin(theta)
    far = 30.0
    lo, hi = 0.0, far  # b moved by -lo*u overlaps or is the start; moved by -hi*u ... find the contact shift
    start = translated(b, far * ux, far * uy)
    if distance(a, start) == 0.0:
        return a, b
    for _ in range(60):
        mid = (lo + hi) / 2
        if distance(a, translated(b, (far - mid) * ux, (far - mid) * uy)) == 0.0:
            hi = mid
        else:
            lo = mid
    offset = draw(st.sampled_from([-1e-3, -1e-6, 0.0, 1e-6, 1e-3, 0.05]))
    shift = far - lo + offset
    return a, translated(b, shift * ux, shift * uy)
