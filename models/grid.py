"""The coverage grid over the cell floor (DESIGN §3 "Coverage", V1).

A set of grid cells is a Python ``int`` used as a bitset: bit ``row * ncols + col`` is the cell whose square is
``[xmin + col*res, xmin + (col+1)*res) x [ymin + row*res, ymin + (row+1)*res)``. Unions and intersections are single
integer operations, which keeps the coverage rule (every watched cell must be observed by a fresh source) cheap.

Exact for any language (docs/WIRE_FORMAT.md "Grid bitsets"): the floor bounds and the resolution are whole numbers
of millimetres (each given as the double nearest to one), the grid's size is integer arithmetic on those, and a
point's cell is two IEEE 754 double operations and a floor, which every language computes identically.
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field

from models.geometry import Shape

MASK_EPS = 1e-6  # metres: mask_of widens every interval by this (>> geometry.EPS), so rounding never drops a cell

_HEX_DIGITS = frozenset("0123456789abcdef")
MAX_GRID_CELLS = 1_000_000  # a larger grid is a configuration error, not a slow decide()
MAX_FLOOR_MM = 10**9        # 1000 km: beyond any cell, and far inside a double's exact integers


def whole_millimetres(value: float, name: str) -> int:
    """The integer number of millimetres ``value`` (metres) stands for; ValueError unless value is the double
    nearest to a whole number of millimetres (e.g. 6.9 -> 6900, 0.3 -> 300; 0.0005 is refused)."""
    mm = round(value * 1000)
    if abs(mm) > MAX_FLOOR_MM or mm / 1000 != value:
        raise ValueError(f"grid {name} = {value!r} m is not a whole number of millimetres")
    return mm


@dataclass(frozen=True)
class Grid:
    xmin: float
    ymin: float
    xmax: float
    ymax: float
    res: float
    ncols: int = field(init=False)
    nrows: int = field(init=False)
    xmin_mm: int = field(init=False, repr=False)
    ymin_mm: int = field(init=False, repr=False)
    res_mm: int = field(init=False, repr=False)

    def __post_init__(self) -> None:
        values = (self.xmin, self.ymin, self.xmax, self.ymax, self.res)
        if not all(isinstance(v, (int, float)) and not isinstance(v, bool) and math.isfinite(v) for v in values):
            raise ValueError("grid bounds and resolution must be finite numbers")
        if self.res <= 0:
            raise ValueError("grid resolution must be > 0")
        if self.xmax <= self.xmin or self.ymax <= self.ymin:
            raise ValueError("grid area must have xmax > xmin and ymax > ymin")
        xmin, ymin, xmax, ymax, res = (whole_millimetres(float(v), n) for v, n in
                                       zip(values, ("xmin", "ymin", "xmax", "ymax", "resolution")))
        if res == 0:
            raise ValueError("grid resolution must be at least 1 mm")
        ncols = -(-(xmax - xmin) // res)   # ceil((xmax - xmin) / res) in integer millimetres
        nrows = -(-(ymax - ymin) // res)
        if ncols * nrows > MAX_GRID_CELLS:
            raise ValueError(f"grid has {ncols * nrows} cells, more than {MAX_GRID_CELLS}")
        for name, value in (("xmin", xmin / 1000), ("ymin", ymin / 1000), ("xmax", xmax / 1000),
                            ("ymax", ymax / 1000), ("res", res / 1000)):
            object.__setattr__(self, name, value)
        object.__setattr__(self, "ncols", ncols)
        object.__setattr__(self, "nrows", nrows)
        object.__setattr__(self, "xmin_mm", xmin)
        object.__setattr__(self, "ymin_mm", ymin)
        object.__setattr__(self, "res_mm", res)

    @property
    def ncells(self) -> int:
        return self.ncols * self.nrows

    @property
    def full_mask(self) -> int:
        return (1 << self.ncells) - 1

    def col_of(self, x: float) -> int:
        """floor((x - xmin) / res) in IEEE 754 binary64 (round to nearest), subtraction first: every language with
        doubles computes the same column (WIRE_FORMAT "Grid bitsets"); no tolerance term."""
        return math.floor((float(x) - self.xmin) / self.res)

    def row_of(self, y: float) -> int:
        return math.floor((float(y) - self.ymin) / self.res)

    def cell_index(self, x: float, y: float) -> int | None:
        """Index of the cell containing (x, y), or None outside the grid."""
        col, row = self.col_of(x), self.row_of(y)
        if 0 <= col < self.ncols and 0 <= row < self.nrows:
            return row * self.ncols + col
        return None

    def cell_bounds(self, index: int) -> tuple[float, float, float, float]:
        row, col = divmod(index, self.ncols)
        x0, y0 = self.xmin_mm + col * self.res_mm, self.ymin_mm + row * self.res_mm
        return (x0 / 1000, y0 / 1000, (x0 + self.res_mm) / 1000, (y0 + self.res_mm) / 1000)

    def cell_center(self, index: int) -> tuple[float, float]:
        x0, y0, x1, y1 = self.cell_bounds(index)
        return ((x0 + x1) / 2, (y0 + y1) / 2)

    def span_mask(self, row: int, col0: int, col1: int) -> int:
        """Cells col0..col1 (inclusive, clipped to the grid) of one row."""
        if row < 0 or row >= self.nrows:
            return 0
        col0, col1 = max(col0, 0), min(col1, self.ncols - 1)
        if col1 < col0:
            return 0
        return ((1 << (col1 - col0 + 1)) - 1) << (row * self.ncols + col0)

    def rect_mask(self, x0: float, y0: float, x1: float, y1: float) -> int:
        """Every cell whose closed square meets the closed rectangle [x0, x1] x [y0, y1] (never fewer)."""
        c0, c1 = self.col_of(x0 - 1e-9), self.col_of(x1 + 1e-9)
        r0, r1 = self.row_of(y0 - 1e-9), self.row_of(y1 + 1e-9)
        mask = 0
        for row in range(max(r0, 0), min(r1, self.nrows - 1) + 1):
            mask |= self.span_mask(row, c0, c1)
        return mask

    def mask_of(self, shape: Shape) -> int:
        """Every cell whose closed square meets the closed shape; may over-approximate, never misses a cell (V1).

        One pass per row band, O(rows x core vertices): the shape's points with y in the band [y0, y1] come from core
        points with y in [y0 - r, y1 + r], each at most r away in x. So the x-interval of the core clipped to the
        widened band, widened again by r, covers the shape within the band.
        """
        if not isinstance(shape, Shape):
            raise ValueError("mask_of needs a Shape")
        _, sy0, _, sy1 = shape.bbox()
        r0 = max(self.row_of(sy0 - MASK_EPS), 0)
        r1 = min(self.row_of(sy1 + MASK_EPS), self.nrows - 1)
        mask = 0
        for row in range(r0, r1 + 1):
            band_lo = self.ymin + row * self.res - shape.radius - MASK_EPS
            band_hi = self.ymin + (row + 1) * self.res + shape.radius + MASK_EPS
            span = _core_x_span(shape.core, band_lo, band_hi)
            if span is None:
                continue
            x0, x1 = span
            c0 = self.col_of(x0 - shape.radius - MASK_EPS)
            c1 = self.col_of(x1 + shape.radius + MASK_EPS)
            mask |= self.span_mask(row, c0, c1)
        return mask

    def cells_of(self, mask: int):
        """Indices of the cells in a mask, ascending."""
        while mask:
            lowest = mask & -mask
            yield lowest.bit_length() - 1
            mask ^= lowest

    def parse_mask(self, text: object) -> int:
        """A wire bitset (lowercase hex, no prefix) -> int; ValueError naming the rule on anything else."""
        if not isinstance(text, str) or not text:
            raise ValueError("bitset must be a non-empty hex string")
        if len(text) > (self.ncells + 3) // 4 + 1:
            raise ValueError("bitset longer than the grid")
        if not set(text) <= _HEX_DIGITS:
            raise ValueError("bitset must be lowercase hex digits only")
        value = int(text, 16)
        if value >> self.ncells:
            raise ValueError("bitset names cells beyond the grid")
        return value


def _core_x_span(core, y_lo: float, y_hi: float) -> tuple[float, float] | None:
    """x-range of the convex core clipped to the slab y_lo <= y <= y_hi, or None if they do not meet.

    The clipped polygon's vertices all lie on core edges, so clipping every edge to the slab finds its x-extremes.
    """
    xs: list[float] = []
    edges = list(zip(core, core[1:] + core[:1])) if len(core) >= 3 else [(core[0], core[-1])]
    for (ax, ay), (bx, by) in edges:
        if ay == by:
            if y_lo <= ay <= y_hi:
                xs += [ax, bx]
            continue
        # Parameter range of the edge inside the slab (Liang-Barsky in y).
        t0, t1 = (y_lo - ay) / (by - ay), (y_hi - ay) / (by - ay)
        t0, t1 = max(min(t0, t1), 0.0), min(max(t0, t1), 1.0)
        if t0 <= t1:
            xs += [ax + t0 * (bx - ax), ax + t1 * (bx - ax)]
    if not xs:
        return None
    return (min(xs), max(xs))


def format_mask(mask: int) -> str:
    """int bitset -> wire form (lowercase hex, no prefix; "0" for the empty set)."""
    if mask < 0:
        raise ValueError("bitset must be >= 0")
    return format(mask, "x")
