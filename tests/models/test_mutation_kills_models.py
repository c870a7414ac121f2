"""models: behaviour pinned where mutation testing found it loosely tested (docs/mutation/models.*.md).

Each test states what the model must compute (DESIGN §3 "Coverage", docs/WIRE_FORMAT.md "Grid bitsets", ISO 13855)
and checks it against an independent oracle: brute force over the grid's cells, or a hand-worked value.
"""
from __future__ import annotations

import itertools
import math

import pytest

from kernel import Arbiter, CellConfig, Reason
from kernel import wire
from models.grid import Grid, whole_millimetres
from tests.kernel.cells import design7_text

GRID = Grid(xmin=-1.0, ymin=0.0, xmax=2.0, ymax=1.5, res=0.5)      # 6 columns x 3 rows


def bits_of(mask: int, ncells: int) -> list[int]:
    """Oracle: the set bits of ``mask`` below ``ncells``, ascending, by testing each bit."""
    return [i for i in range(ncells) if mask >> i & 1]


@pytest.mark.parametrize("mask", [0, 1, 0b100, 0b1011, 1 << 17, GRID.full_mask, 0b101010101010101010,
                                  (1 << 17) | 1])
def test_cells_of_lists_each_cell_of_a_mask_once_ascending_and_ends(mask):
    """Every watched cell a mask holds is visited (V1 depends on it) exactly once, in ascending order, and the
    listing ends: taking one more item than the mask has cells shows nothing after the last one."""
    expected = bits_of(mask, GRID.ncells)
    assert list(itertools.islice(GRID.cells_of(mask), len(expected) + 1)) == expected


# --- the grid's bounds are the doubles of whole millimetres (WIRE_FORMAT "Grid bitsets") ---------------------------

@pytest.mark.parametrize("bounds", [
    dict(xmin=-1, ymin=0, xmax=2, ymax=1.5, res=0.5),           # integers, as a configuration may write them
    dict(xmin=0.0, ymin=0.0, xmax=3, ymax=2, res=1),
    dict(xmin=-0.0, ymin=-0.0, xmax=6.0, ymax=6.0, res=0.25),   # a negative zero is 0 mm
    dict(xmin=-6.0, ymin=-6.0, xmax=-0.0, ymax=-0.0, res=0.25),
])
def test_the_grid_bounds_read_back_as_the_doubles_of_their_whole_millimetres(bounds):
    """The floor and the resolution *are* whole numbers of millimetres; the grid states each as the double of
    that number (mm / 1000), so every output that shows the floor (a refusal's range, a view) shows the same number
    however the configuration wrote it: a float, never an int, and 0 mm as 0.0, never -0.0."""
    grid = Grid(**bounds)
    for name in ("xmin", "ymin", "xmax", "ymax", "res"):
        value = getattr(grid, name)
        mm = round(float(bounds[name]) * 1000)
        assert type(value) is float and value == mm / 1000, (name, value)
        assert math.copysign(1.0, value) == math.copysign(1.0, mm / 1000) and repr(value) == repr(mm / 1000), name


def test_a_point_off_a_floor_written_with_negative_zeros_is_refused_showing_the_floor_in_millimetres():
    """At the kernel's interface: a cell whose floor is written [-0.0, -0.0, 6.0, 6.0] refuses a point left of
    it with the floor's range as 0 mm .. 6000 mm reads, 0.0..6.0 (C1: the detail names the field and its bounds)."""
    cfg = CellConfig.from_toml(design7_text().replace("floor = [-6.0, -6.0, 6.0, 6.0]",
                                                      "floor = [-0.0, -0.0, 6.0, 6.0]"))
    for x, y, field in ((-0.5, 1.0, "[0]"), (1.0, -0.5, "[1]")):
        claim = wire.seal(wire.objects_claim("cam1", 0, 1, 0, "0", [wire.object_entry("o", [[x, y]])]), "crc32")
        v = Arbiter(cfg).submit(claim, 0)
        assert (v.accepted, v.reason) == (False, Reason.BOUNDS), v
        assert v.detail == f"body.objects[0].footprint[0]{field} = -0.5 outside 0.0..6.0", v.detail


def test_a_floor_may_reach_1000_km_from_the_origin_and_no_further():
    """models.grid bounds every floor coordinate to 10^9 mm (1000 km, far inside a double's exact integers):
    that bound itself is a floor edge; one millimetre beyond is refused naming the bound."""
    grid = Grid(xmin=-1e6, ymin=-1e6, xmax=1e6, ymax=1e6, res=1e6)
    assert (grid.ncols, grid.nrows, grid.xmin_mm) == (2, 2, -10**9)
    assert whole_millimetres(1e6, "xmax") == 10**9 and whole_millimetres(-1e6, "xmin") == -10**9
    for name in ("xmin", "xmax"):
        beyond = 1e6 + 0.001 if name == "xmax" else -1e6 - 0.001
        with pytest.raises(ValueError, match=f"^grid {name} = "):
            Grid(**dict(dict(xmin=-1e6, ymin=-1e6, xmax=1e6, ymax=1e6, res=1e6), **{name: beyond}))
