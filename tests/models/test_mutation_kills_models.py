"""models: behaviour pinned where mutation testing found it loosely tested (docs/mutation/models.*.md).

Each test states what the model must compute (DESIGN §3 "Coverage", docs/WIRE_FORMAT.md "Grid bitsets", ISO 13855)
and checks it against an independent oracle: brute force over the grid's cells, or a hand-worked value.
"""
from __future__ import annotations

import itertools

import pytest

from models.grid import Grid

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
