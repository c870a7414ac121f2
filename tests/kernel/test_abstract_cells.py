"""The fast whole-cell disc test against a brute-force per-cell oracle (every corner inside the disc)."""
import math

from hypothesis import given, settings, strategies as st

from kernel.abstract import cells_inside_circle
from models.grid import Grid

GRID = Grid(-3.0, -2.0, 4.0, 5.0, 0.25)


def brute_force(grid: Grid, cx: float, cy: float, r: float) -> int:
    mask = 0
    for index in range(grid.ncells):
        x0, y0, x1, y1 = grid.cell_bounds(index)
        if all(math.hypot(x - cx, y - cy) <= r for x in (x0, x1) for y in (y0, y1)):
            mask |= 1 << index
    return mask


@settings(max_examples=150, deadline=None)
@given(st.floats(-4, 5), st.floats(-3, 6), st.floats(0.01, 3))
def test_cells_inside_circle_matches_brute_force(cx, cy, r):
    fast, oracle = cells_inside_circle(GRID, cx, cy, r), brute_force(GRID, cx, cy, r)
    # The fast test may only miss cells whose corners sit within rounding of the circle; never add one.
    assert fast & ~oracle == 0
    for index in GRID.cells_of(oracle & ~fast):
        x0, y0, x1, y1 = GRID.cell_bounds(index)
        worst = max(math.hypot(x - cx, y - cy) for x in (x0, x1) for y in (y0, y1))
        assert r - worst < 1e-6


def test_a_disc_smaller_than_a_cell_holds_no_cell():
    assert cells_inside_circle(GRID, 0.125, 0.125, 0.17) == 0
    assert cells_inside_circle(GRID, 0.125, 0.125, 0.18) == 1 << GRID.cell_index(0.1, 0.1)
