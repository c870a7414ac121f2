"""models.geometry.excess_distance (T3, H4): how far a detection's visible part reaches beyond the machine's area.

Oracles independent of the code: the distance from a point to a convex shape is max(0, max over unit u of
(p.u - h(u))), h the support function (a lower bound on a finite set of directions, tight as they grow dense), and
the shape's points are sampled: its hull (vertices, vertex pairs, barycentric points) pushed out by its radius in
every sampled direction. The largest sampled distance may never exceed the code's figure (it over-approximates),
and it must come within the sampling's resolution of it (it is exact, not merely large).
"""
from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings

from models.geometry import Shape, contains, excess_distance
from tests.models.oracles import hull_samples
from tests.models.strategies import shapes

THETA = np.linspace(0.0, 2 * math.pi, 2048, endpoint=False)
DIRS = np.stack([np.cos(THETA), np.sin(THETA)], axis=1)


def distance_to(shape: Shape, points: np.ndarray) -> np.ndarray:
    """Lower bound of each point's distance to the shape (support functions)."""
    h = (np.asarray(shape.core, dtype=float) @ DIRS.T).max(axis=0) + shape.radius
    return np.maximum(0.0, ((points @ DIRS.T) - h[None, :]).max(axis=1))


def exact_distance_to(shape: Shape, points: np.ndarray) -> np.ndarray:
    """Each point's distance to the shape, by brute force over every pair of core vertices: outside the core's hull
    the nearest hull point lies on a boundary edge, which is such a pair, and every other pair's segment lies in the
    hull, farther away. Inside (the support bound of the core is 0) the distance is 0."""
    v = np.asarray(shape.core, dtype=float)
    a = np.repeat(v, len(v), axis=0)
    b = np.tile(v, (len(v), 1))
    e = b - a
    length2 = np.maximum((e * e).sum(axis=1), 1e-300)
    t = np.clip(((points[:, None, :] - a[None]) * e[None]).sum(axis=2) / length2[None], 0.0, 1.0)
    nearest = a[None] + t[:, :, None] * e[None]
    core_d = np.sqrt(((points[:, None, :] - nearest) ** 2).sum(axis=2)).min(axis=1)
    outside = distance_to(Shape(shape.core, 0.0), points) > 0.0
    return np.maximum(0.0, np.where(outside, core_d, 0.0) - shape.radius)


def shape_points(shape: Shape, rim: int = 256) -> np.ndarray:
    core = hull_samples(shape.core, per_pair=12, interior=4)
    if shape.radius == 0.0:
        return core
    t = np.linspace(0.0, 2 * math.pi, rim, endpoint=False)
    ring = shape.radius * np.stack([np.cos(t), np.sin(t)], axis=1)
    return (core[:, None, :] + ring[None, :, :]).reshape(-1, 2)


@pytest.mark.parametrize("area, shape, expected", [
    (Shape.rectangle(0, 0, 1, 1), Shape.hull([(1.3, 0.5)]), 0.3),                # a point beyond the edge
    (Shape.rectangle(0, 0, 1, 1), Shape.circle(0.5, 0.5, 0.2), 0.0),             # inside
    (Shape.rectangle(0, 0, 1, 1), Shape.circle(0.9, 0.5, 0.2), 0.1),             # a disc poking out by 0.1
    (Shape.rectangle(0, 0, 1, 1), Shape.circle(0.5, 0.5, 0.6), 0.1),             # 0.1 beyond each edge
    (Shape.circle(0, 0, 1), Shape.hull([(2.0, 0.0)]), 1.0),                      # the area's radius counts
    (Shape.rectangle(0, 0, 1, 1), Shape.rectangle(-0.2, 0.2, 1.1, 0.8), 0.2),    # the worse side decides
    (Shape.capsule(0, 0, 2, 0, 0.5), Shape.capsule(0, 0.3, 2, 0.3, 0.25), 0.05),  # segment cores
])
def test_excess_distance_by_hand(area, shape, expected):
    assert excess_distance(area, shape) == pytest.approx(expected, abs=1e-12)


def test_excess_distance_refuses_non_shapes():
    with pytest.raises(ValueError):
        excess_distance(Shape.circle(0, 0, 1), [(0, 0)])


@settings(max_examples=150, deadline=None)
@given(area=shapes(), shape=shapes())
def test_excess_distance_over_approximates_and_is_exact(area, shape):
    got = excess_distance(area, shape)
    sampled = float(distance_to(area, shape_points(shape)).max())
    assert sampled <= got + 1e-9                               # never under-approximates
    # exact, not merely large: the rim's sampling step bounds the gap to the exact distances of the samples
    exact = float(exact_distance_to(area, shape_points(shape)).max())
    assert got <= exact + shape.radius * (1 - math.cos(math.pi / 256)) + 1e-6
    # consistent with contains(): what is inside has no excess
    if contains(area, shape):
        assert got <= 1e-9
