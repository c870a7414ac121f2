"""models.grid is exact for any language (docs/WIRE_FORMAT.md "Grid bitsets"; issue 11 item 6): floor bounds and
resolution are whole millimetres, the grid's size is integer arithmetic on them, and the formula is the document's.

Oracle: the same counts by exact rational arithmetic (fractions.Fraction of the decimal texts), independent of the
millimetre code path."""
from __future__ import annotations

from fractions import Fraction
import math

import pytest

from models.grid import Grid, whole_millimetres


def exact_ncols(lo: str, hi: str, res: str) -> int:
    return math.ceil((Fraction(hi) - Fraction(lo)) / Fraction(res))


def test_the_issues_example_6_9_m_at_0_3_m_is_23_columns():
    """In doubles 6.9 / 0.3 = 23.000000000000004: the document's formula gave 24, the code's ``- 1e-9`` 23. In
    integer millimetres it is 6900 / 300 = 23, for the document and the code alike."""
    g = Grid(0.0, 0.0, 6.9, 1.0, 0.3)
    assert g.ncols == 23 == exact_ncols("0", "6.9", "0.3")
    assert Grid(0.0, 0.0, 7.0, 1.0, 0.3).ncols == 24 == exact_ncols("0", "7.0", "0.3")
    assert Grid(0.0, 0.0, 6.9, 1.0, 0.3).full_mask.bit_length() == 23 * 4


@pytest.mark.parametrize("lo,hi,res", [
    ("0", "6.9", "0.3"), ("-3.45", "3.45", "0.3"), ("0", "1.1", "0.1"), ("0", "0.3", "0.1"), ("-4.3", "4.9", "0.37"),
    ("-5.1", "3.7", "0.37"), ("0.001", "0.002", "0.001"), ("-999.999", "0", "1.0"), ("0", "12.345", "0.015"),
    ("0", "2.9", "0.1"), ("0", "0.7", "0.07"), ("1.3", "4.6", "0.11"),
])
def test_the_size_is_the_exact_ceiling(lo, hi, res):
    g = Grid(float(lo), 0.0, float(hi), 1.0, float(res))
    assert g.ncols == exact_ncols(lo, hi, res)


def test_bounds_are_kept_as_the_doubles_of_their_millimetres():
    g = Grid(-3.45, -3.0, 3.45, 3.0, 0.3)
    assert (g.xmin_mm, g.ymin_mm, g.res_mm) == (-3450, -3000, 300)
    assert (g.xmin, g.xmax, g.res) == (-3.45, 3.45, 0.3)
    assert g.cell_bounds(1) == (-3.15, -3.0, -2.85, -2.7)          # from integer mm, each one division


@pytest.mark.parametrize("field,value", [("xmin", 0.0005), ("xmax", 6.9005), ("ymax", 1.0001), ("res", 0.2999),
                                         ("res", 0.0004), ("ymin", -1e-7)])
def test_a_value_that_is_not_whole_millimetres_is_refused_naming_it(field, value):
    args = dict(xmin=0.0, ymin=-1.0, xmax=6.9, ymax=1.0, res=0.3)
    args[field] = value
    name = "resolution" if field == "res" else field
    with pytest.raises(ValueError, match=rf"^grid {name} = .* m is not a whole number of millimetres$"):
        Grid(**args)


def test_whole_millimetres_accepts_the_nearest_double_only():
    assert whole_millimetres(6.9, "x") == 6900 and whole_millimetres(-0.001, "x") == -1
    with pytest.raises(ValueError):
        whole_millimetres(0.1 + 0.2, "x")          # 0.30000000000000004 is not the double of 300 mm


def test_a_point_on_a_cell_edge_is_in_the_cell_that_starts_there():
    """col = floor((x - xmin) / res) in doubles, no tolerance term: 0.3 at 0.3 m cells is column 1."""
    g = Grid(0.0, 0.0, 6.9, 1.0, 0.3)
    assert [g.col_of(x) for x in (0.0, 0.3, 0.6, 6.6, 6.899999999999999)] == [0, 1, 2, 22, 22]
    assert g.cell_index(6.9, 0.0) is None and g.cell_index(-1e-12, 0.0) is None
