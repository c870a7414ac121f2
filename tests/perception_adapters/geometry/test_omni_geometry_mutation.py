"""perception_adapters.geometry.omni_geometry: boundaries, refusals naming the bad field, and hand-calculated values the main tests leave open."""
from __future__ import annotations

import math

import pytest

from models.grid import Grid
from perception_adapters.geometry.omni_geometry import (AzimuthZone, CameraPose, PanoramaGeometry, azimuth_of, cells_inside_convex,
                                  clip_convex, convex_hull, inside_convex, minkowski_octagon, polygon_area,
                                  presence_areas, reach_to_cover, wedge_pieces, zone_of_columns)

TWO_PI = 2 * math.pi
NAN = float("nan")
GEO = PanoramaGeometry(100.0, 100.0, 10.0, 90.0, 360, 40)      # one column per degree
SQUARE = [(2.0, 3.0), (4.0, 3.0), (4.0, 5.0), (2.0, 5.0)]          # 2 m side, away from the origin
UNIT = [(0.0, 0.0), (1.0, 0.0), (1.0, 1.0), (0.0, 1.0)]


# -- bad input is refused with a message that starts with the offending field -------------------------------------

@pytest.mark.parametrize("field", ["cx", "cy", "r_inner", "r_outer"])
def test_panorama_refuses_a_non_finite_number_naming_it(field):
    """A NaN centre or radius is refused, and the message names which of the four it was."""
    args = dict(cx=0.0, cy=0.0, r_inner=10.0, r_outer=40.0, width=10, height=10)
    args[field] = NAN
    with pytest.raises(ValueError, match=f"^panorama {field} "):
        PanoramaGeometry(**args)


@pytest.mark.parametrize("field", ["width", "height"])
@pytest.mark.parametrize("bad", [0, -3, 2.5, True])
def test_panorama_size_must_be_a_positive_integer_naming_it(field, bad):
    """Zero, negative, fractional or boolean column/row counts are refused, naming width or height."""
    args = dict(cx=0.0, cy=0.0, r_inner=10.0, r_outer=40.0, width=10, height=10)
    args[field] = bad
    with pytest.raises(ValueError, match=f"^panorama {field} must be a positive integer"):
        PanoramaGeometry(**args)


def test_smallest_panoramas_are_accepted():
    """A 1 x 1 evolved image and a mirror annulus that reaches the centre (r_inner = 0) are valid geometries."""
    assert PanoramaGeometry(0.0, 0.0, 0.0, 40.0, 1, 1).omni_pixel(0, 0) == pytest.approx((-20.0, 0.0), abs=1e-12)
    assert PanoramaGeometry(0.0, 0.0, 0.5, 40.0, 4, 2).width == 4


@pytest.mark.parametrize("r_inner, r_outer", [(40.0, 40.0), (50.0, 40.0), (-1.0, 40.0)])
def test_panorama_radii_must_be_ordered(r_inner, r_outer):
    """An empty or inverted annulus, or a negative inner radius, is refused naming the radii."""
    with pytest.raises(ValueError, match="^panorama radii"):
        PanoramaGeometry(0.0, 0.0, r_inner, r_outer, 10, 10)


@pytest.mark.parametrize("field", ["x", "y", "azimuth0_rad"])
def test_camera_pose_refuses_a_non_finite_number_naming_it(field):
    """A NaN camera coordinate or heading is refused, and the message names the field."""
    args = dict(x=1.0, y=2.0, azimuth0_rad=0.3)
    args[field] = NAN
    with pytest.raises(ValueError, match=f"^camera {field} "):
        CameraPose(**args)


def test_camera_direction_other_than_plus_or_minus_one_is_refused():
    """A mirror either keeps or flips the image angles: any other direction is refused, naming the direction."""
    with pytest.raises(ValueError, match="^camera direction"):
        CameraPose(0.0, 0.0, 0.0, 0)


@pytest.mark.parametrize("start, width, field", [(NAN, 0.5, "zone start"), (0.0, NAN, "zone width"),
                                                 (0.0, 0.0, "zone width must be > 0"),
                                                 (0.0, -0.1, "zone width must be > 0")])
def test_azimuth_zone_refuses_bad_numbers_naming_the_field(start, width, field):
    """A NaN start or width, or an empty or negative width, is refused naming start or width."""
    with pytest.raises(ValueError, match=f"^{field}"):
        AzimuthZone(start, width)


# -- azimuth zones (seed 000 eq. 1) ----------------------------------------------------------------------------

def test_a_zone_wider_than_a_full_turn_is_a_full_turn():
    """Widths beyond 360 degrees are clamped to 2 pi, so a wide zone is covered by four 90-degree pieces, not more."""
    zone = AzimuthZone(0.25, 10.0)
    assert zone.width_rad == TWO_PI
    assert len(wedge_pieces(CameraPose(0.0, 0.0), zone, 3.0, 0.0)) == 4


def test_zone_is_closed_at_its_far_end():
    """[start, start + width] is a closed interval: its end azimuth belongs to it, just beyond does not."""
    zone = AzimuthZone(1.0, 0.5)
    assert zone.contains(1.5) and zone.contains(1.0)
    assert not zone.contains(1.5 + 1e-9)


@pytest.mark.parametrize("first, n", [(0, 0), (0, -1), (-1, 1), (360, 1), (400, 2)])
def test_zone_of_columns_refuses_an_empty_or_outside_column_run(first, n):
    """No columns, or a run starting outside the 360 columns, is refused naming the column run."""
    with pytest.raises(ValueError, match="^column run"):
        zone_of_columns(first, n, GEO, CameraPose(0.0, 0.0))


def test_zone_of_columns_refuses_a_negative_margin():
    """A negative angular margin would shrink the zone below its columns: refused, naming the margin."""
    with pytest.raises(ValueError, match="^zone margin"):
        zone_of_columns(10, 5, GEO, CameraPose(0.0, 0.0), -0.01)


def test_zone_of_columns_single_last_column_without_margin():
    """One column is a valid run, the last column is inside the panorama, and the default margin is none."""
    pose = CameraPose(0.0, 0.0, azimuth0_rad=0.7)
    zone = zone_of_columns(359, 1, GEO, pose)
    assert zone.start_rad == pytest.approx((0.7 + TWO_PI * 359 / 360) % TWO_PI)
    assert zone.width_rad == pytest.approx(TWO_PI / 360)
    assert zone_of_columns(10, 5, GEO, pose, 0.0) == zone_of_columns(10, 5, GEO, pose)


@pytest.mark.parametrize("direction", [1, -1])
def test_zone_of_columns_exact_start_and_width_by_hand(direction):
    """Columns 10-14 of 360 with a 0.5-degree margin: width 5 deg + 2 x 0.5 deg, start at the edge minus the margin
    (mirrored camera: the zone starts at the far column edge, reflected)."""
    m = math.radians(0.5)
    zone = zone_of_columns(10, 5, GEO, CameraPose(1.0, 2.0, azimuth0_rad=0.7, direction=direction), m)
    assert zone.width_rad == pytest.approx(math.radians(5) + 2 * m, abs=1e-12)
    expected = 0.7 + math.radians(10) - m if direction == 1 else 0.7 - math.radians(15) - m
    assert zone.start_rad == pytest.approx(expected % TWO_PI, abs=1e-12)


@pytest.mark.parametrize("x, y, expected", [(3.0, 2.0, 0.0), (2.0, 3.0, math.pi / 4), (0.0, 2.0, math.pi),
                                            (1.0, 1.0, 3 * math.pi / 2), (2.0, 1.0, 7 * math.pi / 4)])
def test_azimuth_of_a_floor_point_seen_from_an_off_origin_camera(x, y, expected):
    """Azimuth of (x, y) from a camera at (1, 2), counter-clockwise from +x and in [0, 2 pi): hand values."""
    assert azimuth_of(CameraPose(1.0, 2.0), x, y) == pytest.approx(expected, abs=1e-12)


# -- convex polygons --------------------------------------------------------------------------------------------

@pytest.mark.parametrize("poly, area", [([(1.0, 1.0), (5.0, 1.0), (1.0, 4.0)], 6.0), (SQUARE, 4.0),
                                        ([], 0.0), ([(1.0, 1.0)], 0.0), ([(1.0, 1.0), (3.0, 2.0)], 0.0)])
def test_polygon_area_of_counter_clockwise_polygons_by_hand(poly, area):
    """A 3-4-5 right triangle (off the origin) has area 6, a 2 m square 4; fewer than 3 points have none."""
    assert polygon_area(poly) == pytest.approx(area, abs=1e-12)


def test_inside_convex_is_closed_and_exact_without_tolerance():
    """Vertices and edge midpoints belong to the closed polygon; points 0.5 m outside any edge do not."""
    for p in SQUARE + [(3.0, 3.0), (4.0, 4.0), (3.0, 5.0), (2.0, 4.0), (3.0, 4.0)]:
        assert inside_convex(SQUARE, p), p
    for p in [(3.0, 2.5), (4.5, 4.0), (3.0, 5.5), (1.5, 4.0)]:
        assert not inside_convex(SQUARE, p), p


@pytest.mark.parametrize("outside", [(3.0, 2.9), (4.1, 4.0), (3.0, 5.1), (1.9, 4.0)])
def test_inside_convex_tolerance_is_in_metres(outside):
    """A point 0.1 m outside one edge of the 2 m square is inside with tol 0.11 m and outside with tol 0.09 m."""
    assert inside_convex(SQUARE, outside, tol=0.11)
    assert not inside_convex(SQUARE, outside, tol=0.09)


def test_clip_convex_of_a_polygon_with_itself_is_that_polygon():
    """Every vertex lies on a clipping edge: the intersection is the polygon itself, not an error or a loss."""
    assert clip_convex(UNIT, UNIT) == UNIT
    assert polygon_area(clip_convex(SQUARE, SQUARE)) == pytest.approx(4.0)


def test_clip_convex_keeps_contact_along_an_edge_and_at_a_corner():
    """Touching squares intersect in their shared edge (both end points) or shared corner (one point): contact kept;
    squares apart give nothing."""
    right = [(1.0, 0.0), (2.0, 0.0), (2.0, 1.0), (1.0, 1.0)]
    corner = [(1.0, 1.0), (2.0, 1.0), (2.0, 2.0), (1.0, 2.0)]
    assert sorted(clip_convex(right, UNIT)) == [(1.0, 0.0), (1.0, 1.0)]
    assert sorted(clip_convex(UNIT, right)) == [(1.0, 0.0), (1.0, 1.0)]
    assert clip_convex(corner, UNIT) == [(1.0, 1.0)]
    assert clip_convex(UNIT, corner) == [(1.0, 1.0)]
    assert clip_convex([(3.0, 3.0), (4.0, 3.0), (4.0, 4.0)], UNIT) == []


def test_clip_convex_returns_each_vertex_once_when_the_polygons_share_one():
    """Triangles sharing the vertex (0, 3): the intersection is the triangle (0, 3), (0.75, 2.25), (1.5, 2.5) found by
    hand from the edge lines y = 2 + x/3, x + y = 3 and y = 3 - x/3, with the shared vertex not repeated."""
    subject = [(0.0, 2.0), (3.0, 3.0), (0.0, 3.0)]
    clipper = [(0.0, 3.0), (3.0, 0.0), (3.0, 2.0)]
    clipped = clip_convex(subject, clipper)
    assert len(clipped) == 3
    for x, y in [(0.0, 3.0), (0.75, 2.25), (1.5, 2.5)]:
        assert min(math.hypot(x - px, y - py) for px, py in clipped) < 1e-12, (x, y)


def test_minkowski_with_zero_margin_is_the_hull():
    """No margin: the result is the polygon's convex hull (an interior point dropped), unchanged."""
    assert minkowski_octagon([(0.0, 0.0), (1.0, 0.0), (0.2, 0.2), (0.0, 1.0)], 0.0) == [(0.0, 0.0), (1.0, 0.0),
                                                                                         (0.0, 1.0)]


def test_minkowski_octagon_circumscribes_the_margin_disc():
    """Around a point, the octagon's corners lie at margin / cos(22.5 deg) and every point at the margin is inside."""
    octagon = minkowski_octagon([(1.0, 2.0)], 1.0)
    assert len(octagon) == 8
    for x, y in octagon:
        assert math.hypot(x - 1.0, y - 2.0) == pytest.approx(1 / math.cos(math.pi / 8))
    for k in range(360):
        a = math.radians(k)
        assert inside_convex(octagon, (1.0 + math.cos(a), 2.0 + math.sin(a)), tol=1e-12), k


# -- wedges and the presence area (seed 000 §2.2, eq. 1-3) -------------------------------------------------------

@pytest.mark.parametrize("reach, margin", [(0.0, 0.1), (-1.0, 0.1), (1.0, -0.01)])
def test_wedge_refuses_no_reach_or_a_negative_margin(reach, margin):
    """A wedge needs a positive reach and a margin >= 0; the refusal names the wedge reach and margin."""
    with pytest.raises(ValueError, match="^wedge reach must be > 0 and margin >= 0"):
        wedge_pieces(CameraPose(0.0, 0.0), AzimuthZone(0.0, 0.5), reach, margin)


def test_ninety_degree_zone_without_margin_is_one_triangle_by_hand():
    """Zone [0, 90 deg] from (1, 2), reach 0.5 m, no margin: the single triangle's far corners are at 0.5 / cos 45."""
    (piece,) = wedge_pieces(CameraPose(1.0, 2.0), AzimuthZone(0.0, math.pi / 2), 0.5, 0.0)
    far = 0.5 * math.sqrt(2)
    assert len(piece) == 3
    for x, y in [(1.0, 2.0), (1.0 + far, 2.0), (1.0, 2.0 + far)]:
        assert min(math.hypot(x - px, y - py) for px, py in piece) < 1e-12, (x, y)


@pytest.mark.parametrize("width, npieces", [(0.3, 1), (math.pi / 2, 1), (math.pi / 2 + 0.01, 2), (math.pi, 2),
                                            (1.5 * math.pi, 3), (TWO_PI, 4)])
def test_wedge_uses_the_fewest_pieces_of_at_most_ninety_degrees(width, npieces):
    """ceil(width / 90 deg) pieces: exactly 90 or 180 degrees needs no extra piece, and no piece spans over 90."""
    pose = CameraPose(1.0, 2.0)
    pieces = wedge_pieces(pose, AzimuthZone(0.25, width), 3.0, 0.0)
    assert len(pieces) == npieces
    for piece in pieces:
        others = [p for p in piece if p != (1.0, 2.0)]
        a, b = (math.atan2(y - 2.0, x - 1.0) for x, y in others)
        assert abs(math.remainder(a - b, TWO_PI)) <= math.pi / 2 + 1e-12


def test_reach_to_cover_goes_just_past_the_farthest_vertex_plus_margin():
    """From (1, 1) the farthest corner of the 4 x 5 rectangle is (4, 5), 5 m away: reach just exceeds 5 + 0.5 m."""
    reach = reach_to_cover(CameraPose(1.0, 1.0), [(0.0, 0.0), (4.0, 0.0), (4.0, 5.0), (0.0, 5.0)], 0.5)
    assert 5.5 < reach < 5.5 + 1e-4


def test_presence_area_refuses_a_degenerate_region_or_no_camera():
    """Collinear region vertices and an empty camera list are refused, each naming what is missing."""
    with pytest.raises(ValueError, match="^monitored region must be a polygon with at least 3 non-collinear"):
        presence_areas([(0.0, 0.0), (1.0, 1.0), (2.0, 2.0)], [(CameraPose(0.0, 0.0), [AzimuthZone(0.0, 1.0)])], 0.1)
    with pytest.raises(ValueError, match="^presence area needs at least one camera"):
        presence_areas(UNIT, [], 0.1)


def test_triangular_region_seen_all_around_is_covered_everywhere():
    """A triangle is a valid monitored region; a camera inside it seeing a full turn leaves presence everywhere."""
    region = [(0.0, 0.0), (4.0, 0.0), (0.0, 4.0)]
    areas = presence_areas(region, [(CameraPose(1.0, 1.0), [AzimuthZone(0.0, TWO_PI)])], 0.05)
    assert areas
    for x, y in [(0.1, 0.1), (3.8, 0.1), (0.1, 3.8), (1.5, 1.5), (0.5, 2.0)]:
        assert any(inside_convex(list(a.polygon), (x, y), tol=1e-9) for a in areas), (x, y)


# -- cells entirely inside a polygon ---------------------------------------------------------------------------

def test_cells_inside_a_triangle_by_hand():
    """Triangle (0,0), (1,0), (0,1) on a 4 x 4 grid of 0.25 m: the cells with col + row <= 2, six of them."""
    grid = Grid(0.0, 0.0, 1.0, 1.0, 0.25)
    expected = sum(1 << (row * 4 + col) for row in range(4) for col in range(4) if row + col <= 2)
    assert cells_inside_convex(grid, [(0.0, 0.0), (1.0, 0.0), (0.0, 1.0)]) == expected


def test_a_degenerate_polygon_contains_no_cell():
    """A segment or a point has no area: no cell, not even cell 0 it touches."""
    grid = Grid(0.0, 0.0, 1.0, 1.0, 0.25)
    assert cells_inside_convex(grid, [(0.0, 0.0), (0.25, 0.0)]) == 0
    assert cells_inside_convex(grid, [(0.0, 0.0)]) == 0


@pytest.mark.parametrize("poly", [UNIT, [(-3.0, -2.0), (4.0, -2.0), (4.0, 5.0), (-3.0, 5.0)]])
def test_polygon_covering_the_grid_gives_exactly_every_cell(poly):
    """The grid's outline, or a polygon far larger: every cell including the first and last column and row, and no
    bit beyond the last cell."""
    grid = Grid(0.0, 0.0, 1.0, 1.0, 0.25)
    assert cells_inside_convex(grid, poly) == (1 << grid.ncells) - 1


def test_rectangle_on_decimal_grid_lines_keeps_its_cells():
    """Rectangle 0.3-0.7 x 0.3-0.9 m on a 0.1 m grid: exactly its 4 x 6 cells, none lost to rounding of 0.1 m steps."""
    grid = Grid(0.0, 0.0, 1.0, 1.0, 0.1)
    expected = sum(1 << (row * 10 + col) for row in range(3, 9) for col in range(3, 7))
    assert cells_inside_convex(grid, [(0.3, 0.3), (0.7, 0.3), (0.7, 0.9), (0.3, 0.9)]) == expected
