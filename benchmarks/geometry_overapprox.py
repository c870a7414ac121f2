"""How much do overlaps() and Grid.mask_of() over-approximate? (DESIGN §3: over-approximate, never under.)

    python benchmarks/geometry_overapprox.py [--pairs N] [--shapes M] [--seed S]

For random shape pairs (hulls, capsules, circles, rectangles, dilated and stretched; half of them slid to within a
hair of contact), a fine sampler looks for a common point:
  * missed overlaps: the sampler found a common point and overlaps() said no (must be 0);
  * over-approximation rate: overlaps() said yes and the sampler found no common point (the sampler is finite, so
    this includes true contacts it could not resolve); of those, "proven apart" counts the pairs that a projection
    gap (support functions) proves disjoint, i.e. the genuine over-approximation, with the largest such gap.
For random shapes on a grid, mask_of() is compared with the exact per-cell test distance(shape, cell square) == 0.

Deterministic (fixed seed). Uses numpy for the brute-force side only; the models under test are pure Python.
"""
from __future__ import annotations

import argparse
import math
import os
import random
import sys
import time

import numpy as np

sys.path.insert(0, os.path.dirname(os.path.dirname(os.path.abspath(__file__))))

from models.geometry import Shape, _core_distance, distance, overlaps  # noqa: E402
from models.grid import Grid  # noqa: E402


def random_shape(rng: random.Random) -> Shape:
    c = lambda: rng.uniform(-4, 4)  # noqa: E731
    r = 0.0 if rng.random() < 0.3 else rng.uniform(0, 1.5)
    kind = rng.choice(["hull", "hull", "circle", "capsule", "rectangle", "point"])
    if kind == "hull":
        s = Shape.hull([(c(), c()) for _ in range(rng.randint(3, 7))], r)
    elif kind == "circle":
        s = Shape.circle(c(), c(), r)
    elif kind == "capsule":
        s = Shape.capsule(c(), c(), c(), c(), r)
    elif kind == "rectangle":
        s = Shape.rectangle(c(), c(), c(), c())
    else:
        s = Shape.hull([(c(), c())])
    if rng.random() < 0.4:
        s = s.dilate(rng.uniform(0, 1))
    if rng.random() < 0.4:
        s = s.stretch(rng.uniform(-3, 3), rng.uniform(-3, 3))
    return s


def shifted(s: Shape, dx: float, dy: float) -> Shape:
    return Shape(tuple((x + dx, y + dy) for x, y in s.core), s.radius)


def raw_gap(a: Shape, b: Shape) -> float:
    """The gap before the EPS snap (only to place test cases at true contact; the verdicts come from the sampler)."""
    return _core_distance(a.core, b.core) - a.radius - b.radius


def near_contact(rng: random.Random, a: Shape, b: Shape, offset: float) -> Shape:
    """Slide b along a random direction to the contact position, then move it on by ``offset`` (< 0: into a)."""
    t = rng.uniform(0, 2 * math.pi)
    ux, uy = math.cos(t), math.sin(t)
    # Start from b centred on a's core centroid (certainly overlapping: both centroids lie in their cores).
    (acx, acy), (bcx, bcy) = a.centroid(), b.centroid()
    b = shifted(b, acx - bcx, acy - bcy)
    far = 30.0
    if raw_gap(a, shifted(b, far * ux, far * uy)) <= 0:
        return b
    lo, hi = 0.0, far
    for _ in range(80):
        mid = (lo + hi) / 2
        if raw_gap(a, shifted(b, (far - mid) * ux, (far - mid) * uy)) <= 0:
            hi = mid
        else:
            lo = mid
    shift = far - lo + offset
    return shifted(b, shift * ux, shift * uy)


def samples(s: Shape, per_edge: int = 64, ring: int = 24) -> np.ndarray:
    """Points of the shape: core boundary and fan-interior samples, each also pushed out by the radius."""
    v = np.asarray(s.core, dtype=float)
    t = np.linspace(0, 1, per_edge)[:, None]
    pts = [v]
    for i in range(len(v)):
        j = (i + 1) % len(v)
        pts.append(v[i] + t * (v[j] - v[i]))
        pts.append(v[0] + t * (v[i] - v[0]))
    core = np.concatenate(pts)
    if s.radius == 0.0:
        return core
    ang = np.linspace(0, 2 * math.pi, ring, endpoint=False)
    offs = s.radius * np.stack([np.cos(ang), np.sin(ang)], axis=1)
    return np.concatenate([core] + [core + o for o in offs])


def sampler_finds_overlap(a: Shape, b: Shape) -> bool:
    """A common point, certainly: a core sample of A within ra + rb of a core sample of B."""
    pa, pb = samples(Shape(a.core), ring=1), samples(Shape(b.core), ring=1)
    d = np.sqrt(((pa[:, None, :] - pb[None, :, :]) ** 2).sum(axis=2)).min()
    return bool(d <= a.radius + b.radius)


def _gaps(a: Shape, b: Shape, th: np.ndarray) -> np.ndarray:
    u = np.stack([np.cos(th), np.sin(th)], axis=1)
    lo_a = (np.asarray(a.core) @ u.T).min(axis=0) - a.radius
    hi_b = (np.asarray(b.core) @ u.T).max(axis=0) + b.radius
    return lo_a - hi_b


def projection_gap(a: Shape, b: Shape, n: int = 4096) -> float:
    """max over directions of the gap between the projections (> 0 proves the shapes disjoint); the best coarse
    direction is refined by ternary search, every evaluation being a valid lower bound on the distance."""
    th = np.linspace(0, 2 * math.pi, n, endpoint=False)
    gaps = _gaps(a, b, th)
    k = int(gaps.argmax())
    lo, hi = th[k] - 2 * math.pi / n, th[k] + 2 * math.pi / n
    for _ in range(60):
        m = np.array([lo + (hi - lo) / 3, hi - (hi - lo) / 3])
        g = _gaps(a, b, m)
        lo, hi = (m[0], hi) if g[0] < g[1] else (lo, m[1])
    return max(float(gaps[k]), float(_gaps(a, b, np.array([(lo + hi) / 2]))[0]))


def bench_overlaps(rng: random.Random, n_pairs: int) -> None:
    # Per pair category: [pairs, overlaps() yes, sampler confirmed, sampler found none, proven apart, missed]
    stats: dict[str, list[int]] = {}
    worst_gap = 0.0
    for i in range(n_pairs):
        a, b = random_shape(rng), random_shape(rng)
        label = "independent"
        if i % 2:
            offset = rng.choice([-1e-3, -1e-6, 0.0, 1e-10, 1e-6, 1e-3])
            b = near_contact(rng, a, b, offset)
            label = f"contact {offset:+.0e} m"
        row = stats.setdefault(label, [0] * 7)
        row[0] += 1
        yes = overlaps(a, b)
        found = sampler_finds_overlap(a, b)
        row[5] += found and not yes
        row[6] += not yes and projection_gap(a, b) <= 0
        if yes:
            row[1] += 1
            if found:
                row[2] += 1
            else:
                row[3] += 1
                gap = projection_gap(a, b)
                if gap > 0:
                    row[4] += 1
                    worst_gap = max(worst_gap, gap)
    print(f"overlaps(): {n_pairs} pairs; half independent, half slid to contact then offset by a signed gap")
    print(f"  {'category':<18} {'pairs':>6} {'yes':>6} {'confirmed':>9} {'unconf.':>7} {'rate':>7} "
          f"{'proven apart':>12} {'missed':>6} {'no, unproven':>12}")
    total = [0] * 7
    for label in sorted(stats):
        row = stats[label]
        total = [t + r for t, r in zip(total, row)]
        print(f"  {label:<18} {row[0]:>6} {row[1]:>6} {row[2]:>9} {row[3]:>7} {row[3] / max(row[1], 1):>7.1%} "
              f"{row[4]:>12} {row[5]:>6} {row[6]:>12}")
    print(f"  {'all':<18} {total[0]:>6} {total[1]:>6} {total[2]:>9} {total[3]:>7} "
          f"{total[3] / max(total[1], 1):>7.1%} {total[4]:>12} {total[5]:>6} {total[6]:>12}")
    print("  unconf.: overlaps() yes, the fine sampler found no common point (exact contact is invisible to a sampler)")
    print(f"  proven apart: of those, a projection gap > 0 proves them disjoint (largest gap {worst_gap:.3g} m)")
    print("  missed: sampler found a common point, overlaps() said no (must be 0)")
    print("  no, unproven: overlaps() said no and no projection gap proves it (must be 0; a thin core slid")
    print("                through a point or segment comes out apart on the other side, and is proven so)")


def bench_mask(rng: random.Random, n_shapes: int) -> None:
    grid = Grid(-5.0, -5.0, 5.0, 5.0, 0.25)  # 40 x 40 cells
    mask_cells = exact_cells = missed = 0
    t_mask = 0.0
    for _ in range(n_shapes):
        s = random_shape(rng)
        t0 = time.perf_counter()
        mask = grid.mask_of(s)
        t_mask += time.perf_counter() - t0
        exact = 0
        for i in range(grid.ncells):
            if distance(s, Shape.rectangle(*grid.cell_bounds(i))) == 0.0:
                exact |= 1 << i
        missed += bin(exact & ~mask).count("1")
        mask_cells += bin(mask).count("1")
        exact_cells += bin(exact).count("1")
    extra = mask_cells - exact_cells
    print(f"mask_of(): {n_shapes} shapes on a {grid.ncols}x{grid.nrows} grid at {grid.res} m")
    print(f"  missed cells: {missed}")
    print(f"  cells in masks {mask_cells}, exact {exact_cells}, extra {extra} "
          f"-> over-approximation {extra / max(exact_cells, 1):.2%} of the exact cells; "
          f"mean mask_of time {1e6 * t_mask / n_shapes:.0f} us")


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--pairs", type=int, default=2000)
    ap.add_argument("--shapes", type=int, default=200)
    ap.add_argument("--seed", type=int, default=13855)
    args = ap.parse_args()
    bench_overlaps(random.Random(args.seed), args.pairs)
    bench_mask(random.Random(args.seed + 1), args.shapes)


if __name__ == "__main__":
    main()
