"""A straightforward per-pixel Python version of the depth-change analysis (seed 001 §3.2, Algorithm 1 steps 6-12).

It exists for two reasons: as an independent oracle for the vectorised adapter (tests compare blobs and coverage on
small frames), and as the "plain loop" the benchmark measures the adapter against. It reads only the adapter's
configuration, its reference recording and the camera model, and recomputes everything else pixel by pixel:
the per-axis change of step 6 (not the adapter's one-channel shortcut), validity, the noise gate, NaN bridging,
8-connected flood fill, the speckle rule, eq. 9-10 nearest points, and the coverage rule.
"""
from __future__ import annotations

import math
from collections import deque

from perception_adapters.depth_change import MIN_RANGE_M


def reference_analyse(adapter, xyz) -> dict:
    """Per-pixel analysis of one frame; returns {"blobs": [...], "coverage": int} (blobs sorted by label order)."""
    cfg, intr, grid = adapter.config, adapter.intrinsics, adapter.grid
    H, W = intr.height, intr.width
    actual, ref = xyz.tolist(), adapter.reference.tolist()
    z_max = float(adapter.max_change_m)
    valid = [[False] * W for _ in range(H)]
    changed = [[False] * W for _ in range(H)]
    for v in range(H):
        for u in range(W):
            a, r = actual[v][u], ref[v][u]
            ok = all(math.isfinite(c) for c in a + r) and MIN_RANGE_M <= a[2] <= z_max and MIN_RANGE_M <= r[2] <= z_max
            valid[v][u] = ok
            changed[v][u] = ok and max(abs(a[0] - r[0]), abs(a[1] - r[1]), abs(a[2] - r[2])) >= cfg.noise_gate_m
    member = _bridged_members(valid, changed, cfg.bridge_px, H, W)
    labels, comps = _flood_fill(member, H, W)
    robot = _robot_in_camera(adapter)
    blobs, kept = [], set()
    for k, pixels in enumerate(comps):
        blob = _measure(pixels, actual, valid, changed, robot, adapter, H, W)
        if blob["n_core"] >= blob["needed"] and blob["n_changed"] > 0:
            blobs.append(blob)
            kept.add(k)
    coverage = _coverage(adapter, ref, valid, changed, labels, kept, H, W)
    return {"blobs": blobs, "coverage": coverage}


def _bridged_members(valid, changed, b, H, W):
    member = [row[:] for row in changed]
    for v in range(H):
        for u in range(W):
            if valid[v][u]:
                continue
            member[v][u] = any(changed[y][x] for y in range(max(v - b, 0), min(v + b, H - 1) + 1)
                               for x in range(max(u - b, 0), min(u + b, W - 1) + 1))
    return member


def _flood_fill(member, H, W):
    labels = [[-1] * W for _ in range(H)]
    comps = []
    for v in range(H):
        for u in range(W):
            if not member[v][u] or labels[v][u] >= 0:
                continue
            k, pixels, queue = len(comps), [], deque([(v, u)])
            labels[v][u] = k
            while queue:
                y, x = queue.popleft()
                pixels.append((y, x))
                for dy in (-1, 0, 1):
                    for dx in (-1, 0, 1):
                        yy, xx = y + dy, x + dx
                        if 0 <= yy < H and 0 <= xx < W and member[yy][xx] and labels[yy][xx] < 0:
                            labels[yy][xx] = k
                            queue.append((yy, xx))
            comps.append(pixels)
    return labels, comps


def _robot_in_camera(adapter):
    r, t, c = adapter.pose.rotation.tolist(), adapter.pose.position.tolist(), adapter.robot_centre.tolist()
    d = [c[i] - t[i] for i in range(3)]
    return [sum(r[i][j] * d[i] for i in range(3)) for j in range(3)]


def _measure(pixels, actual, valid, changed, robot, adapter, H, W):
    cfg = adapter.config
    n_changed = n_core = 0
    z_sum, best, best_point = 0.0, math.inf, None
    xs, ys = [], []
    for y, x in pixels:
        if not changed[y][x]:
            continue
        p = actual[y][x]
        n_changed += 1
        xs.append(x)
        ys.append(y)
        if not all(valid[yy][xx] for yy in range(max(y - 1, 0), min(y + 1, H - 1) + 1)
                   for xx in range(max(x - 1, 0), min(x + 1, W - 1) + 1)):
            continue                                   # rim of a matching failure: no size, no geometry
        n_core += 1
        z_sum += p[2]
        d = math.sqrt((p[0] - robot[0]) ** 2 + (p[1] - robot[1]) ** 2 + (p[2] - robot[2]) ** 2)  # eq. 9-10
        if d < best:
            best, best_point = d, p
    mean_z = z_sum / n_core if n_core else math.inf
    side = cfg.detection_capability_m * adapter.intrinsics.focal_px / max(mean_z, 1e-3)
    needed = max(cfg.min_blob_px, cfg.min_valid_fraction * side * side)
    box = (min(xs), min(ys), max(xs) - min(xs) + 1, max(ys) - min(ys) + 1) if xs else None
    return {"n_changed": n_changed, "n_core": n_core, "n_pixels": len(pixels), "needed": needed,
            "nearest_distance_m": best, "nearest_camera": best_point, "changed_bbox": box}


def _floor_cell(adapter, u, v):
    """(cell index, camera z of the floor hit) of pixel (u, v)'s ray, or (-1, nan)."""
    intr, grid = adapter.intrinsics, adapter.grid
    ray = ((u - intr.cx) / intr.fx, (v - intr.cy) / intr.fy, 1.0)
    r, c = adapter.pose.rotation.tolist(), adapter.pose.position.tolist()
    d = [sum(r[i][j] * ray[j] for j in range(3)) for i in range(3)]
    if d[2] >= -1e-9:
        return -1, math.nan
    t = -c[2] / d[2]
    x, y = c[0] + t * d[0], c[1] + t * d[1]
    col, row = math.floor((x - grid.xmin) / grid.res), math.floor((y - grid.ymin) / grid.res)
    if 0 <= col < grid.ncols and 0 <= row < grid.nrows:
        return row * grid.ncols + col, t
    return -1, math.nan


def _coverage(adapter, ref, valid, changed, labels, kept, H, W) -> int:
    cfg, grid = adapter.config, adapter.grid
    expected = [0] * grid.ncells
    resolved = [0] * grid.ncells
    object_cells = set()
    for v in range(H):
        for u in range(W):
            cell, floor_z = _floor_cell(adapter, u, v)
            if cell < 0:
                continue
            rz = ref[v][u][2]
            if not (math.isnan(rz) or rz >= floor_z - max(cfg.floor_tolerance_m, 0.05 * floor_z)):
                continue                                   # the static scene occludes this cell here
            expected[cell] += 1
            on_object = labels[v][u] in kept
            if on_object:
                object_cells.add(cell)
            if on_object or (valid[v][u] and not changed[v][u]):
                resolved[cell] += 1
    mask = 0
    for cell in range(grid.ncells):
        if cell in object_cells or (expected[cell] > 0 and resolved[cell] >= cfg.coverage_min_fraction * expected[cell]):
            mask |= 1 << cell
    return mask
