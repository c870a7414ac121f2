"""models.grid: the grid's size and bounds checks at their boundaries, the bit layout of cells (row-major, half-open
squares), masks of rows, rectangles and shapes against hand-counted cells, and the wire form of bitsets."""
from __future__ import annotations

import math

import pytest

from models.geometry import Shape
from models.grid import MAX_GRID_CELLS, Grid, format_mask

G4 = dict(xmin=0.0, ymin=0.0, xmax=4.0, ymax=4.0, res=1.0)


def _cells(grid: Grid, mask: int) -> list[int]:
    return sorted(grid.cells_of(mask))


# -- construction -------------------------------------------------------------------------------------------------

@pytest.mark.parametrize("field", ["xmin", "ymin", "xmax", "ymax", "res"])
@pytest.mark.parametrize("bad", [math.nan, math.inf, -math.inf, "1.0", None])
def test_a_non_finite_or_non_numeric_bound_is_refused(field, bad):
    """Any one bound or the resolution that is NaN, infinite or not a number makes the grid a configuration error
    that says the bounds must be finite numbers."""
    with pytest.raises(ValueError, match="^grid bounds and resolution must be finite numbers$"):
        Grid(**dict(G4, **{field: bad}))


@pytest.mark.parametrize("res", [0.0, -0.5, -1])
def test_a_resolution_of_zero_or_below_is_refused(res):
    """A zero or negative cell size is refused naming the resolution (zero would divide by zero later)."""
    with pytest.raises(ValueError, match=r"^grid resolution must be > 0$"):
        Grid(**dict(G4, res=res))


@pytest.mark.parametrize("bounds", [dict(xmax=0.0), dict(xmax=-1.0), dict(ymax=0.0), dict(ymax=-2.0),
                                    dict(xmin=4.0), dict(ymin=4.0)])
def test_an_empty_or_inverted_area_is_refused(bounds):
    """xmax must exceed xmin and ymax must exceed ymin: an area empty or inverted along either axis alone is
    refused (equality included), with a message stating the rule."""
    with pytest.raises(ValueError, match=r"^grid area must have xmax > xmin and ymax > ymin$"):
        Grid(**dict(G4, **bounds))


@pytest.mark.parametrize("bounds, ncols, nrows", [
    ((0.0, 0.0, 4.0, 4.0, 1.0), 4, 4),            # exact multiple: no extra column
    ((0.0, 0.0, 3.0, 2.0, 1.0), 3, 2),            # columns and rows counted on their own axes
    ((-1.0, 2.0, 2.0, 4.0, 0.5), 6, 4),           # offset origin
    ((0.0, 0.0, 4.5, 2.2, 1.0), 5, 3),            # a partial last column / row is a whole cell
    ((0.0, 0.0, 1.1, 0.3, 0.1), 11, 3),           # 1.1 / 0.1 = 11.000000000000002 and 0.3 / 0.1 = 2.9999...6
    ((0.0, 0.0, 2.0, 1.0, 0.5), 4, 2),            # a resolution below 1 m
    ((0.0, 0.0, 1.0, 1.0, 1.0), 1, 1),            # a single cell
])
def test_grid_dimensions_are_the_rounded_up_cell_counts(bounds, ncols, nrows):
    """ncols = ceil(width / res) and nrows = ceil(height / res), with a rounding error of the division (1.1 / 0.1
    is a hair above 11) not creating a phantom column."""
    g = Grid(*bounds)
    assert (g.ncols, g.nrows, g.ncells) == (ncols, nrows, ncols * nrows)
    assert g.full_mask == (1 << (ncols * nrows)) - 1


def test_the_cell_limit_is_inclusive_and_the_refusal_names_the_count():
    """A 1000 x 1000 grid (exactly the limit of a million cells) is allowed; one more row is refused with the
    actual cell count and the limit in the message."""
    assert MAX_GRID_CELLS == 1_000_000
    assert Grid(0.0, 0.0, 1000.0, 1000.0, 1.0).ncells == 1_000_000
    with pytest.raises(ValueError, match=r"^grid has 1001000 cells, more than 1000000$"):
        Grid(0.0, 0.0, 1000.0, 1001.0, 1.0)


# -- cells ----------------------------------------------------------------------------------------------------------

OFF = Grid(-1.0, 2.0, 2.0, 4.0, 0.5)   # 6 columns x 4 rows, origin off zero; every number below is exact in binary


@pytest.mark.parametrize("x, y, index", [
    (-1.0, 2.0, 0),          # the lower-left corner belongs to cell 0 (closed at the low edges)
    (0.25, 2.75, 8),         # col floor(1.25 / 0.5) = 2, row floor(0.75 / 0.5) = 1 -> 1 * 6 + 2
    (1.75, 2.25, 5),         # last column of row 0
    (-0.75, 3.75, 18),       # first column of the last row
    (1.999, 3.999, 23),      # the last cell
    (2.0, 3.0, None),        # the right edge is outside (half-open)
    (0.0, 4.0, None),        # the top edge is outside
    (-1.001, 3.0, None),     # left of the grid
    (0.0, 1.999, None),      # below the grid
    (5.0, 3.0, None),
    (0.0, 9.0, None),
])
def test_cell_index_is_row_major_over_half_open_squares(x, y, index):
    """Bit row * ncols + col is the cell [xmin + col*res, +res) x [ymin + row*res, +res); outside the grid is
    None, including exactly on its right and top edges."""
    assert OFF.cell_index(x, y) == index


@pytest.mark.parametrize("index, bounds", [
    (0, (-1.0, 2.0, -0.5, 2.5)),
    (8, (0.0, 2.5, 0.5, 3.0)),
    (5, (1.5, 2.0, 2.0, 2.5)),
    (18, (-1.0, 3.5, -0.5, 4.0)),
    (23, (1.5, 3.5, 2.0, 4.0)),
])
def test_cell_bounds_and_centre_by_hand(index, bounds):
    """cell_bounds gives the square of a cell (row = index // ncols, col = index % ncols) and cell_center its
    middle; the cell's centre maps back to the same index."""
    assert OFF.cell_bounds(index) == bounds
    x0, y0, x1, y1 = bounds
    assert OFF.cell_center(index) == ((x0 + x1) / 2, (y0 + y1) / 2)
    assert OFF.cell_index(*OFF.cell_center(index)) == index


def test_cell_center_worked_values():
    """Centres of a few cells of the offset grid, computed by hand."""
    assert OFF.cell_center(0) == (-0.75, 2.25)
    assert OFF.cell_center(8) == (0.25, 2.75)
    assert OFF.cell_center(23) == (1.75, 3.75)


# -- row spans and rectangles ----------------------------------------------------------------------------------------

@pytest.mark.parametrize("row, col0, col1, cells", [
    (1, 1, 2, [5, 6]),
    (0, 2, 2, [2]),                  # one cell
    (3, 0, 3, [12, 13, 14, 15]),     # the whole last row
    (0, -3, 1, [0, 1]),              # clipped on the left
    (2, 2, 9, [10, 11]),             # clipped on the right
    (1, -5, 99, [4, 5, 6, 7]),       # clipped on both sides
    (0, 3, 2, []),                   # an empty range
    (2, 5, 9, []),                   # right of the grid
    (2, -5, -1, []),                 # left of the grid
    (-1, 0, 3, []),                  # the row below the grid
    (4, 0, 3, []),                   # the row above the grid
    (9, 0, 3, []),
])
def test_span_mask_is_the_clipped_inclusive_column_range_of_one_row(row, col0, col1, cells):
    """span_mask(row, col0, col1) holds columns col0..col1 inclusive of that row, clipped to the grid, and nothing
    for a row off the grid or a range that misses it."""
    g = Grid(**G4)
    assert g.span_mask(row, col0, col1) == sum(1 << i for i in cells)
    assert _cells(g, g.span_mask(row, col0, col1)) == cells


@pytest.mark.parametrize("rect, cells", [
    ((0.5, 0.5, 1.5, 0.7), [0, 1]),
    ((1.2, 1.2, 1.8, 1.8), [5]),                                   # inside one cell
    ((1.0, 1.0, 2.0, 2.0), [0, 1, 2, 4, 5, 6, 8, 9, 10]),          # on grid lines: every closed square it touches
    ((2.0, 2.0, 3.0, 3.0), [5, 6, 7, 9, 10, 11, 13, 14, 15]),
    ((2.0, 0.2, 2.0, 0.4), [1, 2]),                                # a vertical segment on the line x = 2
    ((0.0, 0.0, 0.5, 0.5), [0]),                                   # the grid corner
    ((3.5, 3.5, 4.0, 4.0), [15]),                                  # up to the far corner
    ((-3.0, 1.5, 9.0, 1.5), [4, 5, 6, 7]),                         # clipped left and right
    ((1.5, -3.0, 1.5, 9.0), [1, 5, 9, 13]),                        # clipped below and above
    ((5.0, 5.0, 6.0, 6.0), []),                                    # outside
    ((-2.0, -2.0, -1.0, -1.0), []),
    ((-1.0, -1.0, 9.0, 9.0), list(range(16))),                     # covering the grid
])
def test_rect_mask_is_every_closed_square_meeting_the_closed_rectangle(rect, cells):
    """rect_mask gives every cell whose closed square meets the closed rectangle: a rectangle edge on a grid line
    takes the cells on both sides of it, clipped to the grid."""
    g = Grid(**G4)
    assert _cells(g, g.rect_mask(*rect)) == cells


def test_rect_mask_agrees_with_mask_of_the_same_rectangle():
    """Two routes to the cells of an axis-aligned rectangle (rect_mask and mask_of a rectangle Shape) agree on the
    offset grid."""
    for rect in [(-0.6, 2.1, 0.4, 3.3), (0.0, 2.5, 0.5, 3.0), (-2.0, 1.0, 0.0, 2.0), (1.9, 3.9, 3.0, 5.0)]:
        assert OFF.rect_mask(*rect) == OFF.mask_of(Shape.rectangle(*rect))


# -- masks of shapes ------------------------------------------------------------------------------------------------

@pytest.mark.parametrize("shape, cells", [
    # A diamond (square turned 45 degrees) around (2, 2) with half-diagonal 1: it touches the four centre cells
    # and, at its tips (1, 2), (3, 2), (2, 1), (2, 3), the cells on both sides of those grid lines.
    (Shape.hull([(2, 1), (3, 2), (2, 3), (1, 2)]), [1, 2, 4, 5, 6, 7, 8, 9, 10, 11, 13, 14]),
    # The same diamond shrunk to half-diagonal 0.5 stays inside the four centre cells.
    (Shape.hull([(2, 1.5), (2.5, 2), (2, 2.5), (1.5, 2)]), [5, 6, 9, 10]),
    # A slanted segment from (0.5, 0.5) to (3.5, 1.5): it crosses x = 2 at y = 1, a grid corner.
    (Shape.capsule(0.5, 0.5, 3.5, 1.5, 0.0), [0, 1, 2, 5, 6, 7]),
    # The same segment reversed: the order of the two points does not matter.
    (Shape.capsule(3.5, 1.5, 0.5, 0.5, 0.0), [0, 1, 2, 5, 6, 7]),
    # A vertical segment inside column 1, rows 0..2.
    (Shape.capsule(1.5, 0.5, 1.5, 2.5, 0.0), [1, 5, 9]),
    # A horizontal segment inside row 3.
    (Shape.capsule(0.2, 3.5, 2.5, 3.5, 0.0), [12, 13, 14]),
    # A point inside a cell, thickened to a disc that reaches no grid line.
    (Shape.circle(3.5, 0.5, 0.4), [3]),
    # A disc just over a grid line on the right reaches the next column; above it reaches the next row.
    (Shape.circle(0.5, 0.5, 0.55), [0, 1, 4, 5]),
    # A triangle whose apex lies in row 2: at y = 1 it spans x 0.875..3.125 (all of row 1), at y = 2 only
    # x 1.625..2.375 (columns 1 and 2 of row 2).
    (Shape.hull([(0.5, 0.5), (3.5, 0.5), (2.0, 2.5)]), [0, 1, 2, 3, 4, 5, 6, 7, 9, 10]),
    # Partly outside the grid on the left: only the cells on the grid.
    (Shape.capsule(-3.0, 0.5, 0.5, 0.5, 0.0), [0]),
])
def test_mask_of_worked_shapes(shape, cells):
    """mask_of a shape is every cell whose closed square meets it, counted by hand on the 4 x 4 unit grid; here the
    shapes are chosen so the cells are exactly those (the over-approximation of mask_of is nil without a radius)."""
    g = Grid(**G4)
    assert _cells(g, g.mask_of(shape)) == cells


def test_mask_of_a_radius_reaches_the_cells_within_it():
    """A disc of radius 1 at the centre of cell 5 of the 4 x 4 grid reaches the cells whose squares are within 1 m of
    that centre, i.e. the 3 x 3 block around it with the edges of the outer ring: every one of them is listed, and
    no cell of column 3 or row 3 (1.5 m away) is."""
    g = Grid(**G4)
    assert _cells(g, g.mask_of(Shape.circle(1.5, 1.5, 1.0))) == [0, 1, 2, 4, 5, 6, 8, 9, 10]


def test_mask_of_a_shape_above_or_beside_the_grid_is_empty():
    """A shape fully above, below, left or right of the grid (its rows or columns clip to nothing) has no cell."""
    g = Grid(**G4)
    for shape in [Shape.circle(2, 6, 1), Shape.circle(2, -2, 1), Shape.circle(-2, 2, 1), Shape.circle(6, 2, 1),
                  Shape.capsule(5.0, -1.0, 9.0, 7.0, 0.5)]:
        assert g.mask_of(shape) == 0


# -- cells_of and the wire form --------------------------------------------------------------------------------------

def test_cells_of_lists_set_bits_ascending():
    """cells_of yields the indices of the set bits, lowest first, and nothing for an empty mask."""
    g = Grid(**G4)
    assert list(g.cells_of(0)) == []
    assert list(g.cells_of(0b1011_0000_0000_0101)) == [0, 2, 12, 13, 15]
    assert list(g.cells_of(1 << 15)) == [15]


@pytest.mark.parametrize("mask, text", [(0, "0"), (1, "1"), (255, "ff"), (0xABCDEF, "abcdef"), (1 << 16, "10000")])
def test_format_mask_is_lowercase_hex_without_prefix(mask, text):
    """The wire form of a bitset is lowercase hex with no 0x prefix, "0" for the empty set."""
    assert format_mask(mask) == text


@pytest.mark.parametrize("mask", [-1, -255])
def test_format_mask_refuses_a_negative_bitset(mask):
    """A negative int is not a bitset: refused saying it must be >= 0 (0 itself is allowed, above)."""
    with pytest.raises(ValueError, match=r"^bitset must be >= 0$"):
        format_mask(mask)


def test_parse_mask_accepts_the_wire_form():
    """parse_mask reads lowercase hex back, up to all cells of the grid, with leading zeros allowed up to the
    length limit of ceil(ncells / 4) + 1 digits; every hex digit is accepted."""
    g16 = Grid(**G4)                                  # 16 cells: at most 5 digits
    assert g16.parse_mask("0") == 0
    assert g16.parse_mask("ffff") == g16.full_mask
    assert g16.parse_mask("0ffff") == g16.full_mask
    assert g16.parse_mask("00000") == 0
    assert g16.parse_mask(format_mask(0b1011_0000_0000_0101)) == 0b1011_0000_0000_0101
    g17 = Grid(0.0, 0.0, 17.0, 1.0, 1.0)             # 17 cells: the 17th bit is the 1 of "1ffff"
    assert g17.parse_mask("1ffff") == g17.full_mask
    assert g17.parse_mask("01ffff") == g17.full_mask  # ceil(17 / 4) + 1 = 6 digits
    g64 = Grid(0.0, 0.0, 8.0, 8.0, 1.0)              # 64 cells: every hex digit in one bitset
    assert g64.parse_mask("0123456789abcdef") == 0x0123456789ABCDEF


@pytest.mark.parametrize("grid, text", [
    (Grid(**G4), "000000"),                            # 6 digits on a 16-cell grid
    (Grid(**G4), "0" * 40),
    (Grid(0.0, 0.0, 17.0, 1.0, 1.0), "0000000"),       # 7 digits on a 17-cell grid
])
def test_parse_mask_refuses_a_bitset_longer_than_the_grid(grid, text):
    """A bitset with more digits than the grid needs (plus one) is refused as longer than the grid, even if it is
    all zeros."""
    with pytest.raises(ValueError, match=r"^bitset longer than the grid$"):
        grid.parse_mask(text)


@pytest.mark.parametrize("grid, text", [(Grid(**G4), "10000"), (Grid(**G4), "1ffff"),
                                        (Grid(0.0, 0.0, 17.0, 1.0, 1.0), "20000")])
def test_parse_mask_refuses_bits_beyond_the_grid(grid, text):
    """A bit at or above ncells names a cell that does not exist: refused saying so."""
    with pytest.raises(ValueError, match=r"^bitset names cells beyond the grid$"):
        grid.parse_mask(text)


@pytest.mark.parametrize("text", ["FF", "0x1f", "-1", " 1", "1 ", "g", "X", "1_0", "+1"])
def test_parse_mask_refuses_anything_but_lowercase_hex_digits(text):
    """Upper case, a 0x prefix, signs, spaces, underscores (which int() would accept) and non-hex letters are
    refused with the lowercase-hex rule."""
    with pytest.raises(ValueError, match=r"^bitset must be lowercase hex digits only$"):
        Grid(**G4).parse_mask(text)


@pytest.mark.parametrize("text", ["", None, 5, b"ff", ["f"]])
def test_parse_mask_refuses_an_empty_or_non_string_bitset(text):
    """An empty string or anything not a str is refused as not a non-empty hex string."""
    with pytest.raises(ValueError, match=r"^bitset must be a non-empty hex string$"):
        Grid(**G4).parse_mask(text)


@pytest.mark.parametrize("shape, cells", [
    # A triangle with its apex down in row 0: wide (x 0.5..5.5) at the top of the row, narrow at the bottom.
    (Shape.hull([(0.5, 1.9), (5.5, 1.9), (3.0, 0.1)]), [0, 1, 2]),
    # The same triangle moved up a row.
    (Shape.hull([(0.5, 3.9), (5.5, 3.9), (3.0, 2.1)]), [4, 5, 6]),
])
def test_mask_of_on_a_coarse_grid_uses_the_whole_row_band(shape, cells):
    """On a grid of 2 m cells, the x-extent of a shape in a row is taken over the row's full 2 m height: a triangle
    narrow at the bottom of the row and wide at its top gets every column its top spans."""
    g = Grid(0.0, 0.0, 8.0, 8.0, 2.0)
    assert _cells(g, g.mask_of(shape)) == cells


@pytest.mark.parametrize("thing", [(0, 0, 1), None, "circle", Grid(**G4)])
def test_mask_of_refuses_a_non_shape_saying_it_needs_one(thing):
    """mask_of accepts only a Shape, and the refusal says so."""
    with pytest.raises(ValueError, match=r"^mask_of needs a Shape$"):
        Grid(**G4).mask_of(thing)


def test_mask_of_a_horizontal_top_edge_does_not_hide_the_wider_base():
    """A trapezoid in row 0 with its base (0.2..3.8) wider than its horizontal top edge (1.5..2.5): all four columns
    of the row are in the mask, since the row's x-extent is that of every edge clipped to the row, not of the last
    horizontal one."""
    g = Grid(**G4)
    trapezoid = Shape.hull([(0.2, 0.2), (3.8, 0.2), (2.5, 0.8), (1.5, 0.8)])
    assert _cells(g, g.mask_of(trapezoid)) == [0, 1, 2, 3]
    assert _cells(g, g.mask_of(trapezoid.stretch(0, 1))) == [0, 1, 2, 3, 4, 5, 6, 7]
