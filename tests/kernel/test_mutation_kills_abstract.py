"""kernel.abstract's geometric measurements, pinned where mutation testing found them loosely tested
(docs/mutation/kernel.abstract.md): the cells wholly inside a shape among given cells, the distance from a shape to
the nearest cell of a mask (H1), the envelope an exempt object needs (H2), and the part of the floor a mobile
machine's body certainly covers at a snapshot's sampling time (H4, DESIGN §3 "pose lag").

Each test checks the measurement at its interface against an oracle written here: a brute force over every cell,
or a value worked out by hand in the docstring.
"""
from __future__ import annotations

import math
import random

import pytest

from kernel import CellConfig
from kernel.abstract import CellGeometry, Context, MachineLayers, cells_inside, distance_to_cells, envelope_needed
from kernel.claims import Claim, MachineReport
from models.geometry import Shape, contains, distance
from models.grid import Grid
from tests.kernel.seed_cells import blockade_text

MS = 1_000_000

# An 8 x 8 grid of 0.25 m cells over [-1, 1] x [-1, 1]: cells on both sides of both axes, so that a slip in the
# sign of a coordinate shows.
GRID = Grid(-1.0, -1.0, 1.0, 1.0, 0.25)


def cell_at(x: float, y: float) -> int:
    """The bit of the grid cell containing (x, y)."""
    return 1 << GRID.cell_index(x, y)


# --- cells wholly inside a shape, among given cells -------------------------------------------------------------

def inside_by_brute_force(grid: Grid, shape: Shape) -> int:
    """Every cell whose closed square the shape contains, asked of every cell of the grid."""
    mask = 0
    for index in range(grid.ncells):
        if contains(shape, Shape.rectangle(*grid.cell_bounds(index))):
            mask |= 1 << index
    return mask


def test_cells_inside_a_shape_among_some_cells_are_only_those_cells():
    """``among`` limits the answer to the cells asked about: the square x, y in [-0.5, 0.5] holds 16 cells wholly;
    asked about three of them and two cells outside it (one half covered, one far), the answer is the three.
    Asked about none, the answer is none: not even the grid's first cell (bit 0) when the shape holds it.
    (Pins the mask handling of ``cells_inside``: ``among`` ignored, or ``| among``, or bit 0 for no cells.)"""
    square = Shape.rectangle(-0.5, -0.5, 0.5, 0.5)
    everything = inside_by_brute_force(GRID, square)
    assert bin(everything).count("1") == 16
    assert cells_inside(GRID, square) == everything
    three_inside = cell_at(-0.4, -0.4) | cell_at(0.1, 0.1) | cell_at(0.4, -0.1)
    half_covered, far = cell_at(0.6, 0.1), cell_at(0.9, 0.9)
    assert cells_inside(GRID, square, three_inside | half_covered | far) == three_inside
    assert cells_inside(GRID, square, far) == 0
    corner = Shape.rectangle(-1.0, -1.0, -0.5, -0.5)              # holds the grid's first cell, bit 0, wholly
    assert cells_inside(GRID, corner) & 1 == 1
    assert cells_inside(GRID, corner, 0) == 0
    assert cells_inside(GRID, corner, cell_at(0.9, 0.9)) == 0


# --- the distance from a shape to the nearest cell of a mask (H1) ---------------------------------------------------

def nearest_cell_by_brute_force(grid: Grid, body: Shape, mask: int) -> float:
    """The least distance from the body to any cell of the mask, every cell's closed square measured."""
    return min(distance(body, Shape.rectangle(*grid.cell_bounds(index))) for index in grid.cells_of(mask))


@pytest.mark.parametrize("body,nearest,farther,expected", [
    # A wide body (x -0.5 .. 0.5, y -0.1 .. 0.1) with a cell right above its middle, 0.15 m away (its x range inside
    # the body's: no gap in x), and a cell beside it, 0.25 m away (its y range meets the body's).
    (Shape.rectangle(-0.5, -0.1, 0.5, 0.1), (0.1, 0.3), (0.8, 0.1), 0.15),
    # The same turned a quarter: a tall body, a cell beside its middle 0.15 m away, a cell above it 0.25 m away.
    (Shape.rectangle(-0.1, -0.5, 0.1, 0.5), (0.3, 0.1), (0.1, 0.8), 0.15),
    # A body right of the y axis (x 0 .. 0.2): a cell right of it, 0.05 m away, and one left of it, 0.25 m away.
    (Shape.rectangle(0.0, -0.1, 0.2, 0.1), (0.3, 0.1), (-0.4, 0.1), 0.05),
    # The same above the x axis (y 0 .. 0.2): a cell above it 0.05 m away, one below it 0.25 m away.
    (Shape.rectangle(-0.1, 0.0, 0.1, 0.2), (0.1, 0.3), (0.1, -0.4), 0.05),
    # Mirrored to the negative side: the nearest cell left of / below the body.
    (Shape.rectangle(-0.2, -0.1, 0.0, 0.1), (-0.3, -0.1), (0.4, -0.1), 0.05),
    (Shape.rectangle(-0.1, -0.2, 0.1, 0.0), (-0.1, -0.3), (-0.1, 0.4), 0.05),
])
def test_the_distance_to_a_mask_is_that_of_its_nearest_cell(body, nearest, farther, expected):
    """H1: the distance from an object to an unknown region is the distance to the region's nearest cell. The
    bodies and cells here are axis-aligned, so each distance is the gap along one axis, worked out in the comments
    above. The search visits cells by a lower bound and stops once the bound exceeds the best distance found: a
    bound that overstates the distance of the nearest cell (a negative gap counted, a floor above 0, a sign slip in
    one of the four gaps) stops at the farther cell and reports its distance."""
    mask = cell_at(*nearest) | cell_at(*farther)
    assert distance(body, Shape.rectangle(*GRID.cell_bounds(GRID.cell_index(*nearest)))) == pytest.approx(expected)
    assert distance_to_cells(GRID, body, mask) == pytest.approx(expected, abs=1e-12)
    assert distance_to_cells(GRID, body, mask) == pytest.approx(nearest_cell_by_brute_force(GRID, body, mask),
                                                              abs=1e-12)


def test_a_body_on_a_cell_of_the_mask_is_at_distance_zero():
    """A body that overlaps a cell of the region is at distance 0 from it, whatever other cells it has."""
    body = Shape.circle(0.3, 0.3, 0.1)
    assert distance_to_cells(GRID, body, cell_at(0.3, 0.3) | cell_at(-0.9, -0.9) | cell_at(0.6, 0.3)) == 0.0


def sample_bodies(rng: random.Random, n: int) -> list[Shape]:
    """Rectangles, discs and turned rectangles of a few sizes anywhere over the grid and a little beyond it."""
    out = []
    for _ in range(n):
        x, y = rng.uniform(-1.2, 1.2), rng.uniform(-1.2, 1.2)
        w, h = rng.choice([0.05, 0.3, 0.6]), rng.choice([0.05, 0.3, 0.6])
        kind = rng.randrange(3)
        if kind == 0:
            out.append(Shape.rectangle(x, y, x + w, y + h))
        elif kind == 1:
            out.append(Shape.circle(x, y, w / 2))
        else:
            a = rng.uniform(0, math.pi)
            c, s = math.cos(a), math.sin(a)
            out.append(Shape.hull([(x + sx * w / 2 * c - sy * h / 2 * s, y + sx * w / 2 * s + sy * h / 2 * c)
                                   for sx, sy in ((1, 1), (1, -1), (-1, -1), (-1, 1))]))
    return out


def test_the_distance_to_a_mask_matches_a_brute_force_over_every_cell():
    """H1: 1500 bodies (rectangles, discs, turned rectangles) against masks of 2, 3 or 5 random cells of the grid:
    the pruned search gives the least distance over every cell of the mask."""
    rng = random.Random(2024)
    for body in sample_bodies(rng, 1500):
        mask = 0
        for index in rng.sample(range(GRID.ncells), rng.choice([2, 3, 5])):
            mask |= 1 << index
        expected = nearest_cell_by_brute_force(GRID, body, mask)
        assert distance_to_cells(GRID, body, mask) == pytest.approx(expected, abs=1e-12), (body, mask)


# --- the envelope an exempt object needs (H2) ---------------------------------------------------------------------

@pytest.mark.parametrize("body,needed", [
    (Shape.circle(2.0, -1.0, 0.3), 0.3),                                   # a disc needs its own radius
    (Shape.rectangle(1.6, -0.3, 2.4, 0.3), 0.5),                           # 0.8 x 0.6: half its diagonal
    (Shape.rectangle(1.6, -0.3, 2.4, 0.3).dilate(0.1), 0.6),               # rounded by 0.1: 0.1 more
    (Shape.rectangle(-0.2, 3.0, 0.2, 4.0), math.hypot(0.2, 0.5)),          # long along y: 0.4 x 1.0
])
def test_the_envelope_needed_is_the_smallest_disc_about_the_centroid_holding_the_body(body, needed):
    """H2: an exempt object must fit its configured envelope, a disc about its centroid. The smallest such disc
    reaches the body's farthest point: for a disc its radius, for a rectangle half its diagonal (both its x and its
    y extent count), for a rounded shape its core's farthest corner plus the rounding."""
    assert envelope_needed(body) == pytest.approx(needed, abs=1e-12)


# --- the floor the machine's body certainly covers at a sampling time (H4) ------------------------------------

def machine_cell(length_m: float, width_m: float, max_yaw_rate_rps: float) -> CellConfig:
    """Seed 000's AGV cell with a machine of the given size and yaw rate bound (max speed 1 m/s, safe = 1.0: the
    speed bound of the machine's motion is 1 m/s while it reports standing still)."""
    text = blockade_text(max_yaw_rate_rps=max_yaw_rate_rps)
    text = text.replace("length_m = 1.0\n", f"length_m = {length_m}\n").replace("width_m = 0.6\n",
                                                                                f"width_m = {width_m}\n")
    return CellConfig.from_toml(text)


def layers_with_report(cfg: CellConfig, x: float, y: float, heading: float, report_t_ns: int) -> MachineLayers:
    """The machine's layers from one report (standing still, not turning) sampled at ``report_t_ns``."""
    report = MachineReport(x, y, heading, (0.0, 0.0), 0.0)
    claim = Claim("agv", "machine_state", 0, 1, report_t_ns, report_t_ns, report)
    ctx = Context(report_t_ns, {"agv": claim}, 0.0, False)
    return MachineLayers(CellGeometry(cfg), ctx)


def assert_rectangle(shape: Shape, x0: float, y0: float, x1: float, y1: float) -> None:
    assert shape is not None and shape.radius == 0.0 and len(shape.core) == 4
    for got, want in zip(shape.bbox(), (x0, y0, x1, y1)):
        assert got == pytest.approx(want, abs=1e-12), (shape.bbox(), (x0, y0, x1, y1))


@pytest.mark.parametrize("sample_ms", [500, -500])
def test_the_certain_body_is_the_reported_body_shrunk_by_the_farthest_any_point_moves(sample_ms):
    """H4 (DESIGN §3 "pose lag"): the part of the floor a 3 m x 4 m machine (half diagonal 2.5 m) certainly covers
    half a second after (or before) its report: every point of it moves at most speed bound x dt = 1 m/s x 0.5 s
    = 0.5 m plus half its diagonal x the turn, 2.5 m x (0.25 rad/s x 0.5 s) = 0.3125 m: 0.8125 m in all. Shrunk
    by that on every side the body is 3 - 1.625 = 1.375 m long and 4 - 1.625 = 2.375 m wide about its reported
    centre (1, -2), its length along the heading. At the report's own time nothing has moved: the whole body."""
    cfg = machine_cell(3.0, 4.0, 0.25)
    t0 = 10_000 * MS
    layers = layers_with_report(cfg, 1.0, -2.0, 0.0, t0)
    assert_rectangle(layers.certain_body(t0 + sample_ms * MS), 1.0 - 0.6875, -2.0 - 1.1875, 1.0 + 0.6875,
                     -2.0 + 1.1875)
    assert_rectangle(layers.certain_body(t0), 1.0 - 1.5, -2.0 - 2.0, 1.0 + 1.5, -2.0 + 2.0)
    turned = layers_with_report(cfg, 1.0, -2.0, math.pi / 2, t0)            # heading +y: the length along y
    assert_rectangle(turned.certain_body(t0 + sample_ms * MS), 1.0 - 1.1875, -2.0 - 0.6875, 1.0 + 1.1875,
                     -2.0 + 0.6875)


@pytest.mark.parametrize("length_m,width_m", [(3.0, 4.0), (4.0, 3.0), (2.0, 4.0), (4.0, 2.0), (2.0, 2.0)])
def test_nothing_is_certain_once_the_shrunk_body_vanishes(length_m, width_m):
    """H4: with a yaw rate bound of 0.8 rad/s, half a second after its report every point of a machine whose
    diagonal is 5 m (3 x 4 or 4 x 3) moves at most 1 m/s x 0.5 s + 2.5 m x 0.4 rad = 1.5 m: its 3 m side shrinks
    by 3 m to exactly nothing, so no part of the floor is certain (None), whichever side it is. The same for one
    side overshooting (2 x 4 or 4 x 2: 0.5 + 2.24 m x 0.4 = 1.39 m, and 2 - 2.79 < 0 < 4 - 2.79) and for both
    (2 x 2: 0.5 + 1.41 m x 0.4 = 1.07 m, and 2 - 2.13 < 0)."""
    cfg = machine_cell(length_m, width_m, 0.8)
    t0 = 10_000 * MS
    layers = layers_with_report(cfg, 0.0, 0.0, 0.0, t0)
    assert layers.certain_body(t0 + 500 * MS) is None
    assert layers.certain_body(t0 - 500 * MS) is None
    assert layers.certain_body(t0) is not None                              # at the report itself: the body
