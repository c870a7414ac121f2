"""Planar shapes on the cell floor, and the exact distance between them (DESIGN §3 "Blockade spaces", T2, V1).

Every shape is a convex *core* (one point, a segment, or a convex polygon) Minkowski-summed with a closed disc of
``radius``. That one family is closed under the operations the arbiter needs:

* dilation by a margin (a person may turn: seed 000 §2.3's stop layer grows in every direction) only adds to the
  radius;
* stretching along a motion (a machine's braking path, seed 000 §2.3) is the hull of the core and its translate;
* the distance between two shapes is the distance between their cores minus both radii, and the distance between
  two convex cores is exact with a separating-axis test followed by a segment-segment minimum.

The project principle is that geometry may over-approximate and never under-approximate (DESIGN §3). Floating
point is the only source of doubt here, and every doubt is resolved towards "they meet": a gap of at most
``EPS`` metres reads as contact, and ``contains`` only says yes when it is certain up to ``CONTAIN_TOL``, which is
far smaller than ``EPS`` (so anything overlapping a contained shape also overlaps its container, per ``overlaps``).

Standard library only; no clock, no randomness, no I/O.
"""
from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Iterable

from models.checks import finite as _finite, non_negative as _non_negative

Point = tuple[float, float]

EPS = 1e-9           # metres: a computed gap this small reads as contact (over-approximate, never under)
CONTAIN_TOL = 1e-12  # metres: rounding slack accepted by contains(); << EPS, so soundness w.r.t. overlaps() holds


# ---------------------------------------------------------------------------------------------------------------
# validation and small vector helpers






def _cross(o: Point, a: Point, b: Point) -> float:
    """z of (a - o) x (b - o): > 0 when o -> a -> b turns counter-clockwise."""
    return (a[0] - o[0]) * (b[1] - o[1]) - (a[1] - o[1]) * (b[0] - o[0])


def _convex_hull(points: Iterable[Point]) -> tuple[Point, ...]:
    """Andrew's monotone chain: counter-clockwise hull, duplicates and collinear points dropped.

    Returns 1 point (all points equal), 2 points (all collinear: the extreme pair) or >= 3 vertices.
    Deterministic: the output starts at the lexicographically smallest point.
    """
    pts = sorted(set(points))
    if len(pts) <= 2:
        return tuple(pts)
    lower: list[Point] = []
    for p in pts:
        while len(lower) >= 2 and _cross(lower[-2], lower[-1], p) <= 0:
            lower.pop()
        lower.append(p)
    upper: list[Point] = []
    for p in reversed(pts):
        while len(upper) >= 2 and _cross(upper[-2], upper[-1], p) <= 0:
            upper.pop()
        upper.append(p)
    hull = []
    for p in lower[:-1] + upper[:-1]:
        # Nearly collinear input can make rounding keep a middle point in both chains: drop the repeat.
        if p not in hull:
            hull.append(p)
    # All collinear (or a sliver of zero computed area): the extreme points, which span every input point.
    if len(hull) < 3 or _twice_area(hull) <= 0.0:
        return (pts[0], pts[-1])
    return tuple(hull)


def _twice_area(poly) -> float:
    """Shoelace sum relative to the first vertex (better conditioned far from the origin): > 0 for CCW."""
    ox, oy = poly[0]
    total = 0.0
    for (ax, ay), (bx, by) in zip(poly, list(poly[1:]) + [poly[0]]):
        total += (ax - ox) * (by - oy) - (bx - ox) * (ay - oy)
    return total


# ---------------------------------------------------------------------------------------------------------------
# the shape


@dataclass(frozen=True)
class Shape:
    """A convex core (1 point, a segment, or a convex polygon, CCW) Minkowski-summed with a disc of ``radius``.

    The constructor normalises ``core`` to its convex hull, so a Shape built directly is as valid as one built with
    ``Shape.hull``: vertices counter-clockwise, duplicates and collinear points removed, all finite.
    """

    core: tuple[tuple[float, float], ...]
    radius: float = 0.0

    def __post_init__(self) -> None:
        try:
            raw = list(self.core)
        except TypeError:
            raise ValueError("shape core must be a sequence of (x, y) points") from None
        if not raw:
            raise ValueError("shape core must have at least one point")
        pts = []
        for i, p in enumerate(raw):
            try:
                x, y = p
            except (TypeError, ValueError):
                raise ValueError(f"shape core point {i} must be an (x, y) pair") from None
            pts.append((_finite(x, f"shape core point {i} x"), _finite(y, f"shape core point {i} y")))
        object.__setattr__(self, "core", _convex_hull(pts))
        object.__setattr__(self, "radius", _non_negative(self.radius, "shape radius"))

    # -- constructors ------------------------------------------------------------------------------------------

    @staticmethod
    def hull(points: Iterable[tuple[float, float]], radius: float = 0.0) -> "Shape":
        """Convex hull of arbitrary points, dilated by ``radius`` (ValueError on empty / non-finite / r < 0)."""
        return Shape(tuple(points), radius)

    @staticmethod
    def circle(cx: float, cy: float, r: float) -> "Shape":
        return Shape(((cx, cy),), r)

    @staticmethod
    def capsule(ax: float, ay: float, bx: float, by: float, r: float) -> "Shape":
        """The segment a-b dilated by r (a stadium)."""
        return Shape(((ax, ay), (bx, by)), r)

    @staticmethod
    def rectangle(x0: float, y0: float, x1: float, y1: float) -> "Shape":
        """Axis-aligned closed rectangle with opposite corners (x0, y0) and (x1, y1)."""
        return Shape(((x0, y0), (x1, y0), (x1, y1), (x0, y1)), 0.0)

    # -- operations ----------------------------------------------------------------------------------------------

    def dilate(self, margin: float) -> "Shape":
        """Minkowski sum with a disc of ``margin`` (>= 0): grows the shape by ``margin`` in every direction (T2)."""
        grown = self.radius + _non_negative(margin, "dilation margin")
        # The core is already a normalised hull: copy it instead of recomputing it (dilation is on every
        # decision's hot path). Only the radius changes, and it was just checked.
        shape = object.__new__(Shape)
        object.__setattr__(shape, "core", self.core)
        object.__setattr__(shape, "radius", grown)
        return shape

    def stretch(self, dx: float, dy: float) -> "Shape":
        """Minkowski sum with the segment (0,0)-(dx,dy): every point the shape sweeps while moving by (dx, dy).

        For a convex core this is exactly hull(core U core + (dx, dy)); the radius is unchanged (seed 000 §2.3).
        """
        dx, dy = _finite(dx, "stretch dx"), _finite(dy, "stretch dy")
        moved = [(x + dx, y + dy) for x, y in self.core]
        return Shape(self.core + tuple(moved), self.radius)

    def bbox(self) -> tuple[float, float, float, float]:
        """(xmin, ymin, xmax, ymax) of the whole shape, radius included (computed once: shapes are immutable)."""
        cached = self.__dict__.get("_bbox")
        if cached is None:
            xs = [p[0] for p in self.core]
            ys = [p[1] for p in self.core]
            r = self.radius
            cached = (min(xs) - r, min(ys) - r, max(xs) + r, max(ys) + r)
            object.__setattr__(self, "_bbox", cached)   # not a field: equality and repr are unchanged
        return cached

    def centroid(self) -> tuple[float, float]:
        """Centre of gravity of the core (seed 000 §2.3 tracks "the gravity point"): area centroid of a polygon,
        midpoint of a segment, the point itself."""
        core = self.core
        if len(core) == 1:
            return core[0]
        if len(core) == 2:
            return ((core[0][0] + core[1][0]) / 2, (core[0][1] + core[1][1]) / 2)
        ox, oy = core[0]
        area2 = _twice_area(core)
        width = max(p[0] for p in core) - min(p[0] for p in core)
        height = max(p[1] for p in core) - min(p[1] for p in core)
        if area2 <= 1e-12 * (width * width + height * height):
            # A sliver: the area-weighted ratio is ill-conditioned; the vertex mean lies in the core anyway.
            return (sum(p[0] for p in core) / len(core), sum(p[1] for p in core) / len(core))
        cx = cy = 0.0
        for (ax, ay), (bx, by) in zip(core, core[1:] + core[:1]):
            ax, ay, bx, by = ax - ox, ay - oy, bx - ox, by - oy
            w = ax * by - bx * ay
            cx += (ax + bx) * w
            cy += (ay + by) * w
        return (ox + cx / (3 * area2), oy + cy / (3 * area2))

    def contains_point(self, x: float, y: float) -> bool:
        """Is (x, y) in the closed shape? Same tolerance as ``overlaps`` with a zero-radius circle (EPS)."""
        return point_distance(self, x, y) == 0.0


# ---------------------------------------------------------------------------------------------------------------
# core-level distances (no radius)


def _edges(core: tuple[Point, ...]) -> list[tuple[Point, Point]]:
    """Boundary segments of a core; a point is one zero-length edge, a segment is itself."""
    if len(core) == 1:
        return [(core[0], core[0])]
    if len(core) == 2:
        return [(core[0], core[1])]
    return list(zip(core, core[1:] + core[:1]))


def _inside_polygon(core: tuple[Point, ...], p: Point) -> bool:
    """Is p strictly inside a CCW convex polygon (>= 3 vertices)? A point on an edge is not: every caller then
    measures its distance to the edges, which is 0 there, so the distances are the same as with a closed test."""
    px, py = p
    for (ax, ay), (bx, by) in _edges(core):
        if not (bx - ax) * (py - ay) - (by - ay) * (px - ax) > 0:   # _cross(a, b, p) > 0, written out (hot loop)
            return False
    return True


def _points_to_edges(points, edges) -> float:
    """The least distance from any of ``points`` to any of the segments ``edges``: the projection of each point on
    each segment, clamped to its ends. Written as one loop because it is the kernel's innermost work (every
    detection against the machine's own area and layers); one hypot per pair, so the value does not depend on the
    order of the pairs."""
    best = math.inf
    hypot = math.hypot
    for px, py in points:
        for (ax, ay), (bx, by) in edges:
            ex, ey = bx - ax, by - ay
            qx, qy = px - ax, py - ay
            length2 = ex * ex + ey * ey
            if length2 == 0.0:
                d = hypot(qx, qy)
            else:
                t = (qx * ex + qy * ey) / length2
                t = 0.0 if t < 0.0 else (1.0 if t > 1.0 else t)
                d = hypot(qx - t * ex, qy - t * ey)
            if d < best:
                best = d
    return best


def _any_edges_cross(ea, eb) -> bool:
    """Does a segment of ``ea`` properly cross one of ``eb`` (each strictly separates the other's endpoints)?
    Touching and collinear overlaps are not reported here: they show as a zero endpoint distance instead."""
    for (ax, ay), (bx, by) in ea:
        for (cx, cy), (dx, dy) in eb:
            d1 = (bx - ax) * (cy - ay) - (by - ay) * (cx - ax)
            d2 = (bx - ax) * (dy - ay) - (by - ay) * (dx - ax)
            if not ((d1 > 0 > d2) or (d1 < 0 < d2)):
                continue
            d3 = (dx - cx) * (ay - cy) - (dy - cy) * (ax - cx)
            d4 = (dx - cx) * (by - cy) - (dy - cy) * (bx - cx)
            if (d3 > 0 > d4) or (d3 < 0 < d4):
                return True
    return False


def _core_point_distance(core: tuple[Point, ...], p: Point) -> float:
    if len(core) >= 3 and _inside_polygon(core, p):
        return 0.0
    return _points_to_edges((p,), _edges(core))


def _edge_normals(core: tuple[Point, ...]) -> list[Point]:
    """Normals of every non-degenerate edge.

    Why these axes suffice (with the x and y axes added by the caller): two convex cores are disjoint iff the origin
    is outside their Minkowski difference, whose edges are parallel to edges of one core or the other, so one of
    these normals separates them. When the difference is degenerate (both cores points, or segments on parallel
    lines) it is a point or a segment, and either the x or the y axis is not perpendicular to it and separates.
    """
    normals = []
    for a, b in _edges(core):
        ex, ey = b[0] - a[0], b[1] - a[1]
        if ex or ey:
            normals.append((-ey, ex))
    return normals


def _separated(ca: tuple[Point, ...], cb: tuple[Point, ...]) -> bool:
    """Separating-axis test: True iff some axis shows a strictly positive gap between the projections.

    Rounding can only hide a tiny gap (reporting contact), which is the safe direction.
    """
    for ax, ay in [(1.0, 0.0), (0.0, 1.0)] + _edge_normals(ca) + _edge_normals(cb):
        pa = [x * ax + y * ay for x, y in ca]
        pb = [x * ax + y * ay for x, y in cb]
        if min(pa) > max(pb) or min(pb) > max(pa):
            return True
    return False


def _core_distance(ca: tuple[Point, ...], cb: tuple[Point, ...]) -> float:
    """Exact Euclidean distance between two convex cores (0.0 when they meet)."""
    if not _separated(ca, cb):
        return 0.0
    # Disjoint convex sets: the closest pair lies on their boundaries, and one of its points can be taken at a
    # vertex (of either core), so the least vertex-to-edge distance both ways is the distance. The crossing check
    # is a second line of defence should rounding ever make the axis test call crossing cores separated.
    ea, eb = _edges(ca), _edges(cb)
    if _any_edges_cross(ea, eb):
        return 0.0
    return min(_points_to_edges(ca, eb), _points_to_edges(cb, ea))


def _snap(gap: float) -> float:
    """A gap within EPS (or negative: the discs overlap) is contact."""
    return 0.0 if gap <= EPS else gap


# ---------------------------------------------------------------------------------------------------------------
# public predicates


def distance(a: Shape, b: Shape) -> float:
    """Exact Euclidean distance between the two closed shapes; 0.0 when they meet or are within EPS."""
    return _snap(_core_distance(a.core, b.core) - a.radius - b.radius)


def overlaps(a: Shape, b: Shape) -> bool:
    """Do the closed shapes meet? Touching counts as overlap; a gap of at most EPS also does (over-approximate)."""
    return distance(a, b) == 0.0


def farthest_core_point_distance(shape: Shape, points) -> float:
    """The largest distance from any of ``points`` to the shape's core, its radius left out: the maximum of
    ``point_distance(Shape(shape.core), x, y)`` over the points, without building (and checking) a second shape
    and with the core's edges listed once."""
    core, edges, worst = shape.core, _edges(shape.core), 0.0
    for x, y in points:
        p = (_finite(x, "point x"), _finite(y, "point y"))
        if len(core) >= 3 and _inside_polygon(core, p):
            continue
        worst = max(worst, _snap(_points_to_edges((p,), edges)))
    return worst


def point_distance(shape: Shape, x: float, y: float) -> float:
    """Distance from the point (x, y) to the closed shape (0.0 inside, or within EPS)."""
    p = (_finite(x, "point x"), _finite(y, "point y"))
    return _snap(_core_point_distance(shape.core, p) - shape.radius)


def contains(outer: Shape, inner: Shape) -> bool:
    """True only if ``inner`` is a subset of ``outer`` (sound; exact up to CONTAIN_TOL).

    Why vertices suffice: write inner = Ci + D(ri), outer = Co + D(ro).
    * ri <= ro: inner is in outer iff every point of Ci is within ro - ri of Co (if a point x of Ci were farther,
      x pushed a further ri away from its nearest point of Co would leave outer). Distance to a convex set is a
      convex function, so its maximum over Ci is at a vertex of Ci.
    * ri > ro: the disc of radius ri - ro around every point of Ci must fit inside Co, which needs Co to be a
      polygon and every vertex of Ci to lie at least ri - ro inside every edge line of Co.
    """
    slack = outer.radius - inner.radius
    if slack >= 0:
        return all(_core_point_distance(outer.core, v) <= slack + CONTAIN_TOL for v in inner.core)
    if len(outer.core) < 3:
        return False  # a point or segment thickened by ro cannot hold a disc wider than ro
    need = -slack
    for a, b in _edges(outer.core):
        length = math.hypot(b[0] - a[0], b[1] - a[1])
        for v in inner.core:
            # Signed distance of v inside the edge line (CCW polygon: interior on the left).
            if _cross(a, b, v) / length < need - CONTAIN_TOL:
                return False
    return True


# ---------------------------------------------------------------------------------------------------------------
# how far one shape reaches beyond another (T3, H4)


def _signed_core_distance(core: tuple[Point, ...], p: Point) -> float:
    """Signed distance from p to a convex core: the distance outside, minus the distance to the boundary inside.

    Inside a convex polygon the distance to the boundary is the least distance to an edge *line*: the largest disc
    around p inside the polygon is bounded by the half-planes of its edges. A point or a segment has no inside."""
    if len(core) >= 3 and _inside_polygon(core, p):
        return -min(_cross(a, b, p) / math.hypot(b[0] - a[0], b[1] - a[1]) for a, b in _edges(core))
    return _core_point_distance(core, p)


def excess_distance(area: Shape, shape: Shape) -> float:
    """The largest distance from a point of ``shape`` to ``area``: 0.0 when shape lies inside area (T3, H4).

    The kernel compares it with the self tolerance: a detection's visible part reaching further beyond the
    machine's own area than the band is a merge with something else (seed 000 §2.4), never "the machine itself".

    Exact: with area = Ca + D(ra) and shape = Cs + D(rs), dist(p, area) = max(0, sd(p, Ca) - ra), where sd is the
    signed distance to the convex core Ca, sd(p) = max over unit n of (n.p - support of Ca in n). Over the disc
    around a point v of Cs, sup sd(v + w) = sd(v) + rs (take w = rs n for the maximising n), and sd is convex (a
    maximum of affine functions), so its maximum over the convex core Cs is at a vertex. Hence
    excess = max(0, max over vertices v of Cs of sd(v, Ca) + rs - ra).
    """
    if not isinstance(area, Shape) or not isinstance(shape, Shape):
        raise ValueError("excess_distance needs two Shapes")
    worst = max(_signed_core_distance(area.core, v) for v in shape.core)
    return max(0.0, worst + shape.radius - area.radius)
