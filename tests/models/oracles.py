"""Independent brute-force oracles for the geometry tests (numpy; never used by the trusted code).

Nothing here reuses models.geometry's algorithms. A shape is read only as "the convex hull of these vertices,
thickened by r", and two unrelated numerical facts are used:

* Sampling (an upper bound and overlap witnesses): points of the hull are sampled densely (vertices, points along
  every pair of vertices, barycentric points). If a sample qa of A's hull and a sample qb of B's hull are within
  ra + rb of each other, the shapes certainly overlap (the point qa + ra/(ra+rb) (qb - qa) lies in both), and the
  smallest |qa - qb| - ra - rb is an upper bound on the true distance.
* Support functions (a lower bound): for convex sets, dist(A, B) = max over unit u of (min_A a.u - max_B b.u), and
  min_A a.u = min_v v.u - ra. Any direction gives a lower bound; many directions plus a local refinement give it
  tightly from below.
"""
from __future__ import annotations

import math

import numpy as np


def hull_samples(core, per_pair: int = 24, interior: int = 6) -> np.ndarray:
    """Dense points of the convex hull of ``core`` (vertices, segments between every vertex pair, barycentric)."""
    v = np.asarray(core, dtype=float)
    pts = [v]
    t = np.linspace(0.0, 1.0, per_pair)[:, None]
    for i in range(len(v)):
        for j in range(i + 1, len(v)):
            pts.append(v[i] + t * (v[j] - v[i]))
    if len(v) >= 3:
        grid = np.linspace(0.0, 1.0, interior)
        for i in range(1, len(v) - 1):
            for a in grid:
                for b in grid:
                    if a + b <= 1.0:
                        pts.append((v[0] + a * (v[i] - v[0]) + b * (v[i + 1] - v[0]))[None, :])
    return np.concatenate(pts)


def sampled_gap(a, b, per_pair: int = 24) -> float:
    """min |qa - qb| - ra - rb over samples: <= 0 is a certain overlap, and it bounds the distance from above."""
    pa, pb = hull_samples(a.core, per_pair), hull_samples(b.core, per_pair)
    d = np.sqrt(((pa[:, None, :] - pb[None, :, :]) ** 2).sum(axis=2)).min()
    return float(d) - a.radius - b.radius


def _separation(a, b, theta: np.ndarray) -> np.ndarray:
    u = np.stack([np.cos(theta), np.sin(theta)], axis=1)
    va, vb = np.asarray(a.core, dtype=float), np.asarray(b.core, dtype=float)
    min_a = (va @ u.T).min(axis=0) - a.radius
    max_b = (vb @ u.T).max(axis=0) + b.radius
    return min_a - max_b


def _candidate_angles(a, b) -> np.ndarray:
    """Directions where the maximum gap of two convex hulls can sit: along the line between a vertex of one and a
    vertex of the other (vertex-vertex closest pair), or perpendicular to the line through two vertices of the same
    shape (vertex-edge closest pair). All pairs of vertices are taken, hull or not, so nothing is borrowed from the
    code's own hull."""
    va, vb = np.asarray(a.core, dtype=float), np.asarray(b.core, dtype=float)
    cross = (vb[None, :, :] - va[:, None, :]).reshape(-1, 2)       # a -> b: projections of b exceed a's ...
    angles = [np.arctan2(-cross[:, 1], -cross[:, 0])]               # ... so min_A - max_B is largest along b -> a
    for v in (va, vb):
        d = (v[None, :, :] - v[:, None, :]).reshape(-1, 2)
        angles.append(np.arctan2(d[:, 0], -d[:, 1]))               # both normals of every vertex pair
        angles.append(np.arctan2(-d[:, 0], d[:, 1]))
    return np.concatenate(angles)


def support_lower_bound(a, b, n: int = 2048) -> float:
    """max over directions of the projection gap (a certain lower bound on the distance; <= 0 when they meet).

    Evaluated on a uniform grid of directions, on the candidate directions of ``_candidate_angles`` (where, for
    convex hulls, the maximum is attained, so the bound is tight), and refined locally around the best grid point.
    """
    theta = np.linspace(0.0, 2 * math.pi, n, endpoint=False)
    gaps = _separation(a, b, theta)
    best = int(gaps.argmax())
    # Local refinement around the best direction: every evaluation is still a valid lower bound.
    step = 2 * math.pi / n
    lo, hi = theta[best] - step, theta[best] + step
    for _ in range(60):
        m1, m2 = lo + (hi - lo) / 3, hi - (hi - lo) / 3
        g = _separation(a, b, np.array([m1, m2]))
        if g[0] < g[1]:
            lo = m1
        else:
            hi = m2
    refined = float(_separation(a, b, np.array([(lo + hi) / 2]))[0])
    candidates = float(_separation(a, b, _candidate_angles(a, b)).max())
    return max(float(gaps[best]), refined, candidates)


def point_in_shape_lower(shape, x: float, y: float, per_pair: int = 24) -> bool:
    """Certain membership: some hull sample within r of the point."""
    p = hull_samples(shape.core, per_pair)
    return bool((np.hypot(p[:, 0] - x, p[:, 1] - y) <= shape.radius).any())


def point_outside_certain(shape, x: float, y: float, n: int = 720) -> bool:
    """Certain non-membership: some direction u with x.u > max_v v.u + r."""
    theta = np.linspace(0.0, 2 * math.pi, n, endpoint=False)
    u = np.stack([np.cos(theta), np.sin(theta)], axis=1)
    support = (np.asarray(shape.core, dtype=float) @ u.T).max(axis=0) + shape.radius
    return bool(((np.array([x, y]) @ u.T) > support + 1e-12).any())
