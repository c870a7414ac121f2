"""perception_adapters.geometry.omni_geometry against independent oracles: atan2 on pixels, brute-force point sampling, seed 000 eq. 3."""
from __future__ import annotations

import math
import random

import pytest

from models.grid import Grid
from perception_adapters.geometry.omni_geometry import (AzimuthZone, CameraPose, PanoramaGeometry, cells_inside_convex, clip_convex,
                                  convex_hull, presence_areas, wedge_pieces, zone_of_columns)

TWO_PI = 2 * math.pi


# -- oracles -----------------------------------------------------------------------------------------------------

def in_polygon_ray_cast(poly, x, y):
    """Even-odd ray casting: an oracle independent of the library's half-plane test."""
    inside = False
    n = len(poly)
    for i in range(n):
        (x1, y1), (x2, y2) = poly[i], poly[(i + 1) % n]
        if (y1 > y) != (y2 > y):
            if x < x1 + (y - y1) * (x2 - x1) / (y2 - y1):
                inside = not inside
    return inside


def dist_point_segment(px, py, ax, ay, bx, by):
    ex, ey = bx - ax, by - ay
    t = 0.0 if ex == ey == 0 else max(0.0, min(1.0, ((px - ax) * ex + (py - ay) * ey) / (ex * ex + ey * ey)))
    return math.hypot(px - ax - t * ex, py - ay - t * ey)


def dist_to_sector(px, py, pose, start, width, reach):
    """Distance from p to the closed circular sector (apex, azimuths [start, start+width], radius reach)."""
    dx, dy = px - pose.x, py - pose.y
    r = math.hypot(dx, dy)
    az = math.atan2(dy, dx) % TWO_PI
    if r <= reach and (az - start) % TWO_PI <= width:
        return 0.0
    ends = [(pose.x + reach * math.cos(a), pose.y + reach * math.sin(a)) for a in (start, start + width)]
    best = min(dist_point_segment(px, py, pose.x, pose.y, ex, ey) for ex, ey in ends)
    if (az - start) % TWO_PI <= width:          # beyond the arc, inside the angular range
        best = min(best, r - reach)
    return best


def in_wedge(pose, zone, x, y):
    return (math.atan2(y - pose.y, x - pose.x) % TWO_PI - zone.start_rad) % TWO_PI <= zone.width_rad


# -- panoramic unwrap (seed 000 §2.1) ----------------------------------------------------------------------------

def test_evolved_columns_run_0_to_360_degrees_and_rows_outer_to_inner():
    geo = PanoramaGeometry(cx=240.0, cy=239.5, r_inner=40.0, r_outer=230.0, width=720, height=95)
    for col in (0, 1, 179, 360, 719):
        x, y = geo.omni_pixel(col, 10)
        angle = math.atan2(y - 239.5, x - 240.0) % TWO_PI
        assert angle == pytest.approx(TWO_PI * (col + 0.5) / 720, abs=1e-9)
    r_first = math.hypot(*(a - b for a, b in zip(geo.omni_pixel(0, 0), (240.0, 239.5))))
    r_last = math.hypot(*(a - b for a, b in zip(geo.omni_pixel(0, 94), (240.0, 239.5))))
    assert r_first == pytest.approx(230.0 - 190.0 * 0.5 / 95)
    assert r_last == pytest.approx(40.0 + 190.0 * 0.5 / 95)
    map_x, map_y = geo.remap_tables()
    assert len(map_x) == 95 and len(map_x[0]) == 720
    assert (map_x[3][7], map_y[3][7]) == geo.omni_pixel(7, 3)


@pytest.mark.parametrize("direction", [1, -1])
def test_zone_of_columns_covers_its_columns_in_cell_azimuths(direction):
    geo = PanoramaGeometry(100.0, 100.0, 10.0, 90.0, 360, 40)
    pose = CameraPose(1.0, 2.0, azimuth0_rad=0.7, direction=direction)
    margin = math.radians(0.5)
    for first, n in ((10, 5), (355, 10), (0, 360)):
        zone = zone_of_columns(first, n, geo, pose, margin)
        for k in range(n):
            theta = TWO_PI * ((first + k) % 360 + 0.5) / 360           # column centre, image angle
            assert zone.contains((0.7 + direction * theta) % TWO_PI)
        if n < 360:
            outside = TWO_PI * (first + n + 1.6) / 360                  # beyond the edge by > margin
            assert not zone.contains((0.7 + direction * outside) % TWO_PI)


def test_bad_geometry_is_refused():
    with pytest.raises(ValueError, match="radii"):
        PanoramaGeometry(0, 0, 50, 40, 10, 10)
    with pytest.raises(ValueError, match="width"):
        PanoramaGeometry(0, 0, 10, 40, 0, 10)
    with pytest.raises(ValueError, match="direction"):
        CameraPose(0, 0, 0, 2)
    with pytest.raises(ValueError, match="zone width"):
        AzimuthZone(0.0, 0.0)


# -- convex clipping and wedges ----------------------------------------------------------------------------------

def random_convex(rng, cx, cy, spread):
    return convex_hull((cx + rng.uniform(-spread, spread), cy + rng.uniform(-spread, spread)) for _ in range(8))


def test_clip_convex_matches_brute_force_membership():
    rng = random.Random(3)
    for _ in range(40):
        a, b = random_convex(rng, 0, 0, 2), random_convex(rng, rng.uniform(-1, 1), rng.uniform(-1, 1), 2)
        clipped = clip_convex(a, b)
        for _ in range(300):
            x, y = rng.uniform(-3, 3), rng.uniform(-3, 3)
            both = in_polygon_ray_cast(a, x, y) and in_polygon_ray_cast(b, x, y)
            if both:
                assert clipped and in_polygon_ray_cast(clipped, x, y) or _near_boundary(clipped, x, y)
            elif clipped and in_polygon_ray_cast(clipped, x, y):
                assert _near_boundary(a, x, y) or _near_boundary(b, x, y)


def _near_boundary(poly, x, y, tol=1e-9):
    n = len(poly)
    return any(dist_point_segment(x, y, *poly[i], *poly[(i + 1) % n]) < tol for i in range(n))


def test_wedge_pieces_contain_everything_within_the_margin_of_the_sector():
    rng = random.Random(5)
    for _ in range(30):
        pose = CameraPose(rng.uniform(0, 5), rng.uniform(0, 5))
        zone = AzimuthZone(rng.uniform(0, TWO_PI), rng.uniform(0.01, 5.0))
        margin, reach = rng.uniform(0.02, 0.3), 8.0
        pieces = wedge_pieces(pose, zone, reach, margin)
        for _ in range(400):
            x, y = pose.x + rng.uniform(-9, 9), pose.y + rng.uniform(-9, 9)
            d = dist_to_sector(x, y, pose, zone.start_rad, zone.width_rad, reach)
            inside = any(in_polygon_ray_cast(p, x, y) for p in pieces)
            if d <= margin * 0.999:
                assert inside, (d, margin)
            if d > margin / math.cos(math.pi / 8) + 1e-6 and math.hypot(x - pose.x, y - pose.y) < reach:
                assert not inside, (d, margin)         # tight: only the octagon's corners overshoot


# -- presence area (seed 000 eq. 3) ------------------------------------------------------------------------------

REGION = [(0.0, 0.0), (6.0, 0.0), (6.0, 5.0), (0.0, 5.0)]


def test_two_cameras_two_objects_give_two_real_and_two_ghost_intersections():
    """Seed 000 §2.2: each camera sees two azimuth zones; eq. 3 keeps all four combinations."""
    cams = [CameraPose(0.0, 0.0), CameraPose(6.0, 0.0)]
    objects = [(2.0, 3.0), (4.0, 3.0)]

    def zone_towards(pose, x, y, half=0.04):
        return AzimuthZone((math.atan2(y - pose.y, x - pose.x) - half) % TWO_PI, 2 * half)

    per_camera = [(c, [zone_towards(c, *o) for o in objects]) for c in cams]
    areas = presence_areas(REGION, per_camera, margin_m=0.01)
    assert sorted(a.zones for a in areas) == [(0, 0), (0, 1), (1, 0), (1, 1)]
    # the ghosts: camera 0's ray towards one object crossing camera 1's ray towards the other
    for i, j in ((0, 1), (1, 0)):
        (ax, ay), (bx, by) = objects[i], objects[j]
        ghost = _ray_crossing(cams[0], (ax, ay), cams[1], (bx, by))
        assert any(in_polygon_ray_cast(a.polygon, *ghost) for a in areas if a.zones == (i, j))


def _ray_crossing(p, a, q, b):
    d1 = (a[0] - p.x, a[1] - p.y)
    d2 = (b[0] - q.x, b[1] - q.y)
    det = d1[0] * (-d2[1]) - d1[1] * (-d2[0])
    t = ((q.x - p.x) * (-d2[1]) - (q.y - p.y) * (-d2[0])) / det
    return (p.x + t * d1[0], p.y + t * d1[1])


def test_presence_area_brute_force_over_random_wedges():
    """Every sampled point that satisfies eq. 3 (inside some wedge of every camera) lies in a presence polygon;
    a point farther than the dilation from all wedges of some camera lies in none."""
    rng = random.Random(11)
    margin = 0.05
    far_enough = margin / math.cos(math.pi / 8) + 1e-6
    for _ in range(12):
        cams = []
        for _ in range(rng.randint(2, 4)):
            pose = CameraPose(rng.uniform(-1, 7), rng.choice([-0.5, 5.5]))
            zones = [AzimuthZone(rng.uniform(0, TWO_PI), rng.uniform(0.05, 0.6)) for _ in range(rng.randint(0, 3))]
            cams.append((pose, zones))
        areas = presence_areas(REGION, cams, margin)
        for _ in range(500):
            x, y = rng.uniform(0, 6), rng.uniform(0, 5)
            covered = any(in_polygon_ray_cast(a.polygon, x, y) for a in areas)
            if all(any(in_wedge(p, z, x, y) for z in zones) for p, zones in cams):
                assert covered
            cleared_by_one = any(all(dist_to_sector(x, y, p, z.start_rad, z.width_rad, 50.0) > far_enough
                                     for z in zones) for p, zones in cams)
            if cleared_by_one:
                assert not covered


def test_a_camera_that_sees_nothing_clears_the_whole_region():
    cams = [(CameraPose(0, 0), [AzimuthZone(0.5, 0.3)]), (CameraPose(6, 0), [])]
    assert presence_areas(REGION, cams, 0.05) == []


# -- cells entirely inside a polygon -----------------------------------------------------------------------------

def test_cells_inside_convex_against_corner_brute_force():
    grid = Grid(0.0, 0.0, 4.0, 3.0, 0.25)
    rng = random.Random(2)
    for _ in range(20):
        poly = random_convex(rng, 2.0, 1.5, 2.0)
        mask = cells_inside_convex(grid, poly)
        for index in range(grid.ncells):
            x0, y0, x1, y1 = grid.cell_bounds(index)
            corners = ((x0, y0), (x1, y0), (x1, y1), (x0, y1))
            clearly_in = all(in_polygon_ray_cast(poly, x, y) and not _near_boundary(poly, x, y, 1e-6)
                             for x, y in corners)
            some_out = any(not in_polygon_ray_cast(poly, x, y) and not _near_boundary(poly, x, y, 1e-6)
                           for x, y in corners)
            if clearly_in:
                assert mask >> index & 1
            if some_out:
                assert not mask >> index & 1
