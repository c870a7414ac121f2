"""Grid.mask_of: every cell whose closed square meets the shape, never fewer (V1: an unwatched cell is unknown, so a
missed cell of a watched layer would hide an intrusion)."""
from __future__ import annotations

import math

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from models.geometry import Shape, distance
from models.grid import Grid
from tests.models.oracles import hull_samples
from tests.models.strategies import shapes

GRID = Grid(-5.0, -5.0, 5.0, 5.0, 0.5)          # 20 x 20 cells
ODD = Grid(-4.3, -5.1, 4.9, 3.7, 0.37)           # cell edges that are not round numbers


def _exact_cells(grid: Grid, shape: Shape) -> list[int]:
    return [i for i in range(grid.ncells) if distance(shape, Shape.rectangle(*grid.cell_bounds(i))) == 0.0]


@settings(max_examples=120, deadline=None)
@given(shapes(), st.sampled_from([GRID, ODD]))
def test_mask_never_misses_a_cell(shape, grid):
    mask = grid.mask_of(shape)
    for i in _exact_cells(grid, shape):
        assert mask >> i & 1, f"cell {i} meets the shape but is not in the mask"
    # Independent of distance(): cells holding sampled points of the shape.
    for qx, qy in hull_samples(shape.core, per_pair=10, interior=3):
        for k in range(8):
            t = 2 * math.pi * k / 8
            i = grid.cell_index(float(qx + shape.radius * math.cos(t)), float(qy + shape.radius * math.sin(t)))
            if i is not None:
                assert mask >> i & 1


@settings(max_examples=120, deadline=None)
@given(shapes())
def test_mask_over_approximation_is_bounded(shape):
    # Derivation (see Grid.mask_of): any extra cell lies within (sqrt(2) - 1) r of the shape, plus the 1e-6 m
    # widening, because the band's x-interval comes from core points at most r above or below the band.
    bound = (math.sqrt(2) - 1) * shape.radius + 1e-5
    for i in GRID.cells_of(GRID.mask_of(shape)):
        assert distance(shape, Shape.rectangle(*GRID.cell_bounds(i))) <= bound


def test_mask_worked_cases():
    g = Grid(0.0, 0.0, 4.0, 4.0, 1.0)
    # A disc of radius 0.5 at (2, 2) touches the four cells around the grid point (2, 2) only.
    assert sorted(g.cells_of(g.mask_of(Shape.circle(2, 2, 0.5)))) == [5, 6, 9, 10]
    # Inside one cell.
    assert sorted(g.cells_of(g.mask_of(Shape.circle(1.5, 1.5, 0.2)))) == [5]
    # A point on a cell corner belongs to the four closed squares around it.
    assert sorted(g.cells_of(g.mask_of(Shape.circle(1, 1, 0)))) == [0, 1, 4, 5]
    # A segment along the grid line y = 2 meets rows 1 and 2.
    assert sorted(g.cells_of(g.mask_of(Shape.capsule(0.5, 2, 2.5, 2, 0)))) == [4, 5, 6, 8, 9, 10]
    # Outside the grid: nothing; covering it: everything.
    assert g.mask_of(Shape.circle(10, 10, 1)) == 0
    assert g.mask_of(Shape.circle(2, 2, 10)) == g.full_mask
    # A thin diagonal: the triangle (0,0),(4,0),(4,4) meets the lower-right half including the diagonal cells.
    tri = g.mask_of(Shape.hull([(0, 0), (4, 0), (4, 4)]))
    assert all(tri >> (r * 4 + c) & 1 for r in range(4) for c in range(4) if c >= r - 1)
    assert not any(tri >> (r * 4 + c) & 1 for r in range(4) for c in range(4) if c < r - 1)


def test_mask_of_refuses_non_shapes():
    with pytest.raises(ValueError, match="Shape"):
        GRID.mask_of((0, 0, 1))
