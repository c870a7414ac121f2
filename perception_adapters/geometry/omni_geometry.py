"""Omni-directional camera geometry: panoramic unwrap and the N-eye presence area (seed 000 §2.1-2.2, eq. 1-3).

Pure geometry serving the adapters (outside the trusted base: the kernel does not import it); standard library only,
no clock, no randomness, no I/O.

Conventions
-----------
* Omni image: a cone-mirror camera looking up sees the scene as an annulus around the image centre (cx, cy).
  A pixel at image angle ``theta = atan2(y - cy, x - cx)`` (image axes, x right, y down) looks along one azimuth.
* Panoramic ("evolved") image (seed 000 §2.1, Fig. 3): column ``u`` of ``width`` columns is image angle
  ``theta in [2*pi*u/width, 2*pi*(u+1)/width)``, so the columns left to right are 0 to 360 degrees; row ``v`` of
  ``height`` rows runs from the outer radius (row 0) to the inner radius.
* Cell frame: a camera at (x, y) whose image angle 0 points along cell azimuth ``azimuth0_rad``; ``direction`` is
  +1 when image angles grow with cell azimuths and -1 when the mirror flips them.
* An *azimuth zone* (seed 000 eq. 1) is a cell-frame interval ``[start, start + width]`` of azimuths seen from one
  camera; its *wedge* is every floor point whose azimuth from the camera lies in it.

Over-approximation (DESIGN §3 "geometry may over-approximate, never under-approximate")
-----------------------------------------------------------------------------------------
A zone's wedge is covered by triangles of at most 90 degrees each, long enough to reach past the monitored region,
and each triangle is Minkowski-summed with a regular octagon circumscribing a disc of ``margin_m``: the result
contains every point within ``margin_m`` of the wedge (camera position error, unsynchronised captures, the body's
foot versus its widest part). The presence area (eq. 3) is the intersection, over the cameras, of the union of
their wedge pieces, clipped to the monitored region: every combination of one piece per camera is kept, ghosts
included (N-eye stereo cannot tell a real intersection from a ghost with several objects).
"""
from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Iterable, Sequence

from models.checks import finite as _finite
from models.geometry import _convex_hull as _geometry_hull

Point = tuple[float, float]
TWO_PI = 2.0 * math.pi
MAX_PIECE_RAD = math.pi / 2   # one wedge triangle spans at most 90 degrees
OCTAGON = 8                   # sides of the polygon circumscribing the margin disc




def _positive_int(value: object, what: str) -> int:
    if isinstance(value, bool) or not isinstance(value, int) or value <= 0:
        raise ValueError(f"{what} must be a positive integer, got {value!r}")
    return value


# ---------------------------------------------------------------------------------------------------------------
# panoramic unwrap (seed 000 §2.1, Fig. 3)


@dataclass(frozen=True)
class PanoramaGeometry:
    """Where the mirror's annulus lies in the omni image, and the size of the evolved image."""

    cx: float
    cy: float
    r_inner: float
    r_outer: float
    width: int    # columns = azimuth bins over 360 degrees
    height: int   # rows = radial bins from r_outer (row 0) to r_inner

    def __post_init__(self) -> None:
        for name in ("cx", "cy", "r_inner", "r_outer"):
            _finite(getattr(self, name), f"panorama {name}")
        _positive_int(self.width, "panorama width")
        _positive_int(self.height, "panorama height")
        if not 0 <= self.r_inner < self.r_outer:
            raise ValueError("panorama radii must satisfy 0 <= r_inner < r_outer")

    def column_angle(self, col: float) -> float:
        """Image angle (rad) of column coordinate ``col`` (col + 0.5 is a column's centre)."""
        return TWO_PI * col / self.width

    def row_radius(self, row: float) -> float:
        """Image radius (px) of row coordinate ``row`` (row + 0.5 is a row's centre)."""
        return self.r_outer - (self.r_outer - self.r_inner) * row / self.height

    def omni_pixel(self, col: int, row: int) -> Point:
        """Omni-image position (x, y) sampled for the centre of evolved pixel (col, row)."""
        theta = self.column_angle(col + 0.5)
        radius = self.row_radius(row + 0.5)
        return (self.cx + radius * math.cos(theta), self.cy + radius * math.sin(theta))

    def remap_tables(self) -> tuple[list[list[float]], list[list[float]]]:
        """(map_x, map_y), ``height`` rows of ``width`` floats: the omni pixel each evolved pixel samples."""
        map_x: list[list[float]] = []
        map_y: list[list[float]] = []
        for row in range(self.height):
            xs, ys = [], []
            for col in range(self.width):
                x, y = self.omni_pixel(col, row)
                xs.append(x)
                ys.append(y)
            map_x.append(xs)
            map_y.append(ys)
        return map_x, map_y


@dataclass(frozen=True)
class CameraPose:
    """An omni camera's position on the floor and how its image angles map to cell azimuths."""

    x: float
    y: float
    azimuth0_rad: float = 0.0
    direction: int = 1

    def __post_init__(self) -> None:
        _finite(self.x, "camera x")
        _finite(self.y, "camera y")
        _finite(self.azimuth0_rad, "camera azimuth0_rad")
        if self.direction not in (1, -1):
            raise ValueError("camera direction must be +1 or -1")

    def cell_azimuth(self, image_angle: float) -> float:
        return self.azimuth0_rad + self.direction * image_angle


@dataclass(frozen=True)
class AzimuthZone:
    """A cell-frame azimuth interval [start_rad, start_rad + width_rad] seen from one camera (seed 000 eq. 1)."""

    start_rad: float
    width_rad: float

    def __post_init__(self) -> None:
        _finite(self.start_rad, "zone start")
        width = _finite(self.width_rad, "zone width")
        if width <= 0:
            raise ValueError("zone width must be > 0")
        object.__setattr__(self, "width_rad", min(width, TWO_PI))

    def contains(self, azimuth: float) -> bool:
        return (azimuth - self.start_rad) % TWO_PI <= self.width_rad


def zone_of_columns(first_col: int, ncols: int, geometry: PanoramaGeometry, pose: CameraPose,
                    margin_rad: float = 0.0) -> AzimuthZone:
    """The cell-frame zone of ``ncols`` evolved columns starting at ``first_col`` (wrapping past 360 degrees),
    widened by ``margin_rad`` on both sides. Column edges are used, so the zone covers each column entirely."""
    if ncols <= 0 or not 0 <= first_col < geometry.width:
        raise ValueError("column run must start inside the panorama and have at least one column")
    if margin_rad < 0:
        raise ValueError("zone margin must be >= 0")
    theta0 = geometry.column_angle(first_col) - margin_rad
    width = geometry.column_angle(ncols) + 2 * margin_rad
    if pose.direction == 1:
        start = pose.cell_azimuth(theta0)
    else:
        start = pose.cell_azimuth(theta0 + width)
    return AzimuthZone(start % TWO_PI, width)


def azimuth_of(pose: CameraPose, x: float, y: float) -> float:
    """Cell-frame azimuth (0..2pi) of floor point (x, y) seen from the camera."""
    return math.atan2(y - pose.y, x - pose.x) % TWO_PI


# ---------------------------------------------------------------------------------------------------------------
# convex polygons (counter-clockwise vertex lists)


def _cross(o: Point, a: Point, b: Point) -> float:
    return (a[0] - o[0]) * (b[1] - o[1]) - (a[1] - o[1]) * (b[0] - o[0])


def convex_hull(points: Iterable[Point]) -> list[Point]:
    """Counter-clockwise hull, collinear points dropped (1 or 2 points for degenerate input): the geometry's own."""
    return list(_geometry_hull((float(x), float(y)) for x, y in points))


def polygon_area(poly: Sequence[Point]) -> float:
    if len(poly) < 3:
        return 0.0
    return 0.5 * sum(a[0] * b[1] - b[0] * a[1] for a, b in zip(poly, list(poly[1:]) + [poly[0]]))


def inside_convex(poly: Sequence[Point], p: Point, tol: float = 0.0) -> bool:
    """Is p in the closed CCW convex polygon (>= 3 vertices), allowing ``tol`` metres outside each edge?"""
    for a, b in zip(poly, list(poly[1:]) + [poly[0]]):
        length = math.hypot(b[0] - a[0], b[1] - a[1])
        if length > 0 and _cross(a, b, p) < -tol * length:
            return False
    return True


def clip_convex(subject: Sequence[Point], clipper: Sequence[Point]) -> list[Point]:
    """Sutherland-Hodgman: ``subject`` (convex, CCW) intersected with ``clipper`` (convex, CCW, >= 3 vertices).

    Returns [] when they do not meet; a degenerate result (touching) keeps its points, so contact is never lost.
    """
    output = list(subject)
    for a, b in zip(clipper, list(clipper[1:]) + [clipper[0]]):
        if not output:
            return []
        source, output = output, []
        for i, cur in enumerate(source):
            prev = source[i - 1]
            cur_in, prev_in = _cross(a, b, cur) >= 0, _cross(a, b, prev) >= 0
            if cur_in:
                if not prev_in:
                    output.append(_line_hit(prev, cur, a, b))
                output.append(cur)
            elif prev_in:
                output.append(_line_hit(prev, cur, a, b))
    return _dedupe(output)


def _line_hit(p: Point, q: Point, a: Point, b: Point) -> Point:
    """Intersection of segment p-q with the line a-b (p and q on opposite sides)."""
    dp, dq = _cross(a, b, p), _cross(a, b, q)
    t = dp / (dp - dq)
    return (p[0] + t * (q[0] - p[0]), p[1] + t * (q[1] - p[1]))


def _dedupe(poly: list[Point]) -> list[Point]:
    out: list[Point] = []
    for p in poly:
        if not out or p != out[-1]:
            out.append(p)
    if len(out) > 1 and out[0] == out[-1]:
        out.pop()
    return out


def minkowski_octagon(poly: Sequence[Point], margin_m: float) -> list[Point]:
    """Convex hull of ``poly`` Minkowski-summed with a regular octagon that contains the disc of ``margin_m``."""
    if margin_m <= 0:
        return convex_hull(poly)
    r = margin_m / math.cos(math.pi / OCTAGON)
    offsets = [(r * math.cos(TWO_PI * (k + 0.5) / OCTAGON), r * math.sin(TWO_PI * (k + 0.5) / OCTAGON))
               for k in range(OCTAGON)]
    return convex_hull((x + dx, y + dy) for x, y in poly for dx, dy in offsets)


# ---------------------------------------------------------------------------------------------------------------
# wedges and the presence area (seed 000 §2.2, eq. 1-3)


def wedge_pieces(pose: CameraPose, zone: AzimuthZone, reach_m: float, margin_m: float) -> list[list[Point]]:
    """Convex polygons whose union contains every point within ``margin_m`` of the zone's wedge, up to ``reach_m``
    from the camera. Each piece spans at most 90 degrees; its far edge lies at reach / cos(half angle), so the
    triangle contains the circular sector of radius ``reach_m``."""
    if reach_m <= 0 or margin_m < 0:
        raise ValueError("wedge reach must be > 0 and margin >= 0")
    npieces = max(1, math.ceil(zone.width_rad / MAX_PIECE_RAD - 1e-12))
    step = zone.width_rad / npieces
    far = reach_m / math.cos(step / 2)
    apex = (pose.x, pose.y)
    pieces = []
    for k in range(npieces):
        a0 = zone.start_rad + k * step
        a1 = a0 + step
        triangle = [apex, (pose.x + far * math.cos(a0), pose.y + far * math.sin(a0)),
                    (pose.x + far * math.cos(a1), pose.y + far * math.sin(a1))]
        pieces.append(minkowski_octagon(triangle, margin_m))
    return pieces


def reach_to_cover(pose: CameraPose, region: Sequence[Point], margin_m: float) -> float:
    """A wedge reach from the camera past every point of ``region`` (its farthest vertex plus the margin)."""
    return max(math.hypot(x - pose.x, y - pose.y) for x, y in region) + margin_m + 1e-6


@dataclass(frozen=True)
class PresenceArea:
    """One R_pz of eq. 3: the intersection of one wedge piece per camera, with which zone each camera used."""

    polygon: tuple[Point, ...]
    zones: tuple[int, ...]    # zone index per contributing camera, in camera order


def presence_areas(region: Sequence[Point], cameras: Sequence[tuple[CameraPose, Sequence[AzimuthZone]]],
                   margin_m: float) -> list[PresenceArea]:
    """Seed 000 eq. 3: R_pz = R_1i ∩ R_2j ∩ ... for every combination (i, j, ...), clipped to ``region``.

    ``region`` is a convex CCW polygon every camera sees entirely. A camera with no zone saw nothing anywhere in
    the region, so the presence area is empty. Combinations are grown camera by camera, dropping empty partial
    intersections (the result is the same as enumerating all of them).
    """
    region = convex_hull(region)
    if len(region) < 3:
        raise ValueError("monitored region must be a polygon with at least 3 non-collinear vertices")
    if not cameras:
        raise ValueError("presence area needs at least one camera")
    partial: list[tuple[list[Point], tuple[int, ...]]] = [(list(region), ())]
    for pose, zones in cameras:
        reach = reach_to_cover(pose, region, margin_m)
        grown = []
        for polygon, used in partial:
            for index, zone in enumerate(zones):
                for piece in wedge_pieces(pose, zone, reach, margin_m):
                    clipped = clip_convex(polygon, piece)
                    if clipped:
                        grown.append((clipped, used + (index,)))
        partial = grown
    return [PresenceArea(tuple(poly), used) for poly, used in partial]


def cells_inside_convex(grid, polygon: Sequence[Point]) -> int:
    """Bitset of the grid cells whose closed square lies entirely inside the convex polygon.

    A square lies in a convex polygon iff its four corners do. A corner may lie up to 1e-9 m outside an edge, so a
    cell bounded by an edge drawn on a grid line is not lost to rounding (1e-9 m is far below any physical tolerance
    of a detection range).
    """
    poly = convex_hull(polygon)
    if len(poly) < 3:
        return 0
    xs, ys = [p[0] for p in poly], [p[1] for p in poly]
    mask = 0
    for row in range(max(grid.row_of(min(ys)), 0), min(grid.row_of(max(ys)), grid.nrows - 1) + 1):
        for col in range(max(grid.col_of(min(xs)), 0), min(grid.col_of(max(xs)), grid.ncols - 1) + 1):
            index = row * grid.ncols + col
            x0, y0, x1, y1 = grid.cell_bounds(index)
            corners = ((x0, y0), (x1, y0), (x1, y1), (x0, y1))
            if all(inside_convex(poly, c, tol=1e-9) for c in corners):
                mask |= 1 << index
    return mask
