"""Image-box overlap, seed 001 §3.3 (Algorithm 2, step 16 ``doOverlap``), shared by the depth and HOG adapters.

Boxes are (x, y, w, h) in pixels, x to the right, y down (OpenCV ``rects`` and ``cv2.boundingRect``). The seed
states the test through its negation: two boxes do not overlap when one lies entirely to one side of the other. We
keep boxes that merely touch as overlapping: an overlap adds human evidence, and evidence can only make a decision
stricter (DESIGN §1), so the tie goes to the stricter side.
"""
from __future__ import annotations

import numpy as np


def boxes_overlap(a, b) -> bool:
    """True unless one box lies strictly left of, right of, above or below the other (touching counts)."""
    ax, ay, aw, ah = a
    bx, by, bw, bh = b
    separated = ax > bx + bw or bx > ax + aw or ay > by + bh or by > ay + ah
    return not separated


def overlap_matrix(first: np.ndarray, second: np.ndarray) -> np.ndarray:
    """(N, M) bool: boxes_overlap(first[i], second[j]) for every pair, vectorised."""
    a = np.asarray(first, dtype=np.float64).reshape(-1, 4)
    b = np.asarray(second, dtype=np.float64).reshape(-1, 4)
    ax0, ay0 = a[:, 0:1], a[:, 1:2]
    ax1, ay1 = ax0 + a[:, 2:3], ay0 + a[:, 3:4]
    bx0, by0 = b[:, 0][None, :], b[:, 1][None, :]
    bx1, by1 = bx0 + b[:, 2][None, :], by0 + b[:, 3][None, :]
    separated = (ax0 > bx1) | (bx0 > ax1) | (ay0 > by1) | (by0 > ay1)
    return ~separated
