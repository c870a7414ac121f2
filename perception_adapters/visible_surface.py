"""The visible part of a depth blob's footprint (untrusted; DESIGN §3 "Blockade spaces", H4).

A depth camera sees only the near surface of a body; the depth-change adapter therefore extends each footprint by
``hidden_depth_m`` away from the camera (the unseen back). That extension must not make the machine's own
detection look like a merge, nor be hidden inside a widened self band: the kernel compares the *visible* part with
the machine's area and the self tolerance (at most 0.10 m). This module computes that visible part, reported as the
optional ``visible`` polygon of each object entry (docs/WIRE_FORMAT.md), always inside the footprint:

    visible = hull(the blob's measured floor projection) intersected with the footprint polygon

The footprint contains that hull (it is the hull of the same points and of their translates, clipped to the floor),
so the intersection only clips to the floor area and guards against rounding. When the polygon has more vertices
than allowed, it is replaced by a polygon that contains it (its minimum-area rectangle, intersected with the
footprint), and failing that by the footprint itself: over-approximating the visible part is the safe direction
(more of the blob counts as seen, so it reaches further beyond the machine's area).
"""
from __future__ import annotations

import cv2
import numpy as np


def visible_polygon(points: np.ndarray, footprint, max_points: int) -> list[tuple[float, float]] | None:
    """The convex visible polygon of a blob: ``points`` (N x 2, float64, cell frame) are the blob's floor
    projection (its raster corners), ``footprint`` the reported footprint polygon (convex, clipped to the floor).
    None when there is nothing to report (an empty intersection: the blob lies off the floor area)."""
    pts = np.asarray(points, dtype=np.float64).reshape(-1, 2)
    fp = np.asarray(footprint, dtype=np.float64).reshape(-1, 2)
    if len(pts) == 0 or len(fp) < 3:
        return None
    poly = _hull(pts)
    clipped = clip_convex(poly, fp)
    if len(clipped) > max_points:
        c = clipped.mean(axis=0)
        rect = cv2.boxPoints(cv2.minAreaRect((clipped - c).astype(np.float32))).astype(np.float64) + c
        clipped = clip_convex(_grow(rect, c), fp)
        if len(clipped) > max_points:
            clipped = fp
    if len(clipped) < 3:
        return None
    return [(float(x), float(y)) for x, y in clipped]


def _hull(pts: np.ndarray) -> np.ndarray:
    """Convex hull vertices (float64), indices chosen on coordinates relative to the first point (float32 keeps
    about 1e-7 m there)."""
    local = pts - pts[0]
    idx = cv2.convexHull(local.astype(np.float32), returnPoints=False).reshape(-1)
    return pts[idx]


def _grow(rect: np.ndarray, centre: np.ndarray, margin: float = 1e-6) -> np.ndarray:
    """The float32 rectangle pushed out by ``margin`` from its centre, so its rounding cannot cut the polygon."""
    d = rect - centre
    n = np.maximum(np.hypot(d[:, 0], d[:, 1]), 1e-12)[:, None]
    return rect + d / n * margin


def clip_convex(subject: np.ndarray, clip: np.ndarray) -> np.ndarray:
    """Sutherland-Hodgman: the part of the convex polygon ``subject`` inside the convex polygon ``clip`` (either
    orientation), float64. Every output vertex is a subject vertex inside clip or a point on one of clip's edges."""
    clip = np.asarray(clip, dtype=np.float64)
    area = np.sum(clip[:, 0] * np.roll(clip[:, 1], -1) - np.roll(clip[:, 0], -1) * clip[:, 1])
    if area < 0:
        clip = clip[::-1]
    out = [tuple(p) for p in np.asarray(subject, dtype=np.float64)]
    for a, b in zip(clip, np.roll(clip, -1, axis=0)):
        if not out:
            break
        ex, ey = b[0] - a[0], b[1] - a[1]

        def side(p):
            return ex * (p[1] - a[1]) - ey * (p[0] - a[0])   # >= 0: inside (left of a -> b)

        inp, out = out, []
        for k, cur in enumerate(inp):
            prev = inp[k - 1]
            sc, sp = side(cur), side(prev)
            if sc >= 0:
                if sp < 0:
                    out.append(_cross_point(prev, cur, sp, sc))
                out.append(cur)
            elif sp >= 0:
                out.append(_cross_point(prev, cur, sp, sc))
    if not out:
        return np.zeros((0, 2))
    result = np.array(out, dtype=np.float64)
    keep = np.ones(len(result), bool)                    # drop repeated consecutive vertices
    keep[1:] = np.any(np.abs(np.diff(result, axis=0)) > 1e-12, axis=1)
    result = result[keep]
    if len(result) > 1 and np.all(np.abs(result[0] - result[-1]) <= 1e-12):
        result = result[:-1]
    return result


def _cross_point(p, q, sp: float, sq: float) -> tuple[float, float]:
    t = sp / (sp - sq)
    return (p[0] + t * (q[0] - p[0]), p[1] + t * (q[1] - p[1]))
