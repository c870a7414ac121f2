"""Depth change against a reference recording -> an ``objects`` claim (seed 001 §3.2, Algorithm 1 steps 3-13).

UNTRUSTED. The adapter describes what the camera saw; it never decides (DESIGN §2). Per frame:

1. Point3D_diff = |reference - actual| per axis (Algorithm 1 step 6).
2. NaN and out-of-room values removed (step 8): a pixel is *valid* when every axis change is finite and at most the
   room's largest possible change. Unlike the seed (which writes 0, "no change"), invalid pixels are *unknown*:
   they are never counted as seen floor.
3. The 0.3 m noise gate (step 8): a valid pixel has *changed* when any axis moved by >= 0.3 m ("a shift in one axis"),
   decided exactly on the float32 values (``_still_bounds``).
4. Scaling (eq. 4) and Otsu (step 10) - see ``binarize`` below - and blobs (step 11): 8-connected components, the
   regions inside the external contours ``cv2.findContours(RETR_EXTERNAL)`` would draw, minus holes, with blobs
   inside another's hole kept as blobs of their own.
5. For each blob, the nearest point to the robot centre (eq. 9-10), its extent and pixel count, converted to the
   cell frame with the camera pose (eq. 11-12 in general form, ``camera_pose``).

The NaN-speckle rule (issue "tiny blobs"): NaN pixels next to changed pixels (within ``bridge_px``) join the blob,
so NaN holes inside a real object never cut it into fragments. A blob is reported when its *changed, valid* pixel
count reaches ``min_valid_fraction`` of the area a ``detection_capability_m`` square would cover at the blob's mean
depth (and at least ``min_blob_px``): an object at least that size in every direction, at least that fraction of it
measured, is always reported; speckle is not. The pixels of blobs that are not reported are not counted as seen
floor either, so a dropped blob can only shrink coverage, never clear it.

Binarization (``binarize``): ``"gate"`` (default) takes every pixel past the noise gate. ``"seed_otsu"`` follows
the seed literally - eq. 4 scaling to 0..255 and Otsu's threshold on top - and is kept for comparison only: after
the gate, Otsu can only *raise* the threshold, and on a scene with a tall and a low object it erases the low one
(test ``test_seed_otsu_can_erase_a_low_trolley``).

Coverage (DESIGN §3 "Coverage"): for every pixel the adapter knows, from the pose, which floor cell its ray meets.
A pixel *looks at* that cell when the reference shows the floor there (or is NaN: unknown counts against the cell);
pixels that end on the static scene (walls, fixtures) occlude their cell. A cell is covered when at least
``coverage_min_fraction`` of the pixels looking at it are resolved this frame - valid and unchanged (floor seen), or
part of a reported object (the view ends on it). With ``speckle_rule`` an unresolved pixel counts against its cell
only where it can belong to the image of an object the blob rule guarantees (inside, or within reach of, a fully
unresolved block every such image contains); isolated speckle is discounted, and a cell still needs one resolved
pixel (docs/perception-seed001.md "Coverage" has the argument). Each object's ``cells`` are its footprint cells, the
floor cells its body shadows and the cells of its lone silhouette pixels; they are always part of the coverage.

Footprints (``_footprint``): the hull of the core points' vertical projection plus the hidden depth, clipped to the
floor rectangle exactly in float64 (``clip_to_rect``). Silhouette pixels with no changed neighbour near their own
depth (background noise past the gate next to the body) give cells, not footprint geometry.

Speed: on frames of at least ``parallel_min_px`` pixels the per-pixel stages (change masks, NaN bridging, the core)
run over horizontal bands on ``workers`` threads, into buffers the adapter keeps, and the per-cell counts of the
coverage run on a second thread beside the per-blob descriptions; stages that look at neighbours read a halo of
rows, so the snapshot is the same for any number of threads (test
``test_the_snapshot_does_not_depend_on_the_number_of_threads``). Smaller frames are faster on one thread (thread
hand-over costs more than it saves). Per blob, the work is on its core pixels' flat indices (found once for the
whole frame), not on its bounding box.

Reference refresh (seed 001 §4, lighting drift): after ``refresh_after_empty_ns`` of frames with no reported object,
the pixels that are valid and within the noise gate are copied from the current frame into the reference. A frame
with any reported object resets the timer; pixels past the gate are never absorbed.
"""
from __future__ import annotations

import functools
import math
import os
import time
import warnings
from concurrent.futures import ThreadPoolExecutor, wait
from dataclasses import dataclass
from typing import Sequence

import cv2
import numpy as np

from kernel.wire import object_entry, objects_claim
from models.geometry import Shape
from models.grid import Grid, format_mask
from perception_adapters._seed001_boxes import overlap_matrix
from perception_adapters.camera_pose import CameraPose, Intrinsics

ADAPTER_NAME = "depth_change/seed001"
NOISE_GATE_M = 0.3   # seed 001 §3.2: "An experimentally minimum change value for a shift in one axis of 0.3 m"
MIN_RANGE_M = 0.2    # seed 001 §3.1: the ZED measures depth from 0.2 m
_PIXEL_CORNERS = np.array([[0, 0], [1, 0], [1, 1], [0, 1]])
_NEIGHBOURS = np.ones((3, 3), np.uint8)
_SUM3 = np.ones((1, 3), np.float32)      # cv2.transform matrix: the sum of a point's three channels
_RING_DY = np.array([[-1, -1, -1, 0, 0, 1, 1, 1]])
_RING_DX = np.array([[-1, 0, 1, -1, 1, -1, 0, 1]])


@functools.lru_cache(maxsize=32)
def _disc_block(L: float, samples: int = 32) -> tuple[int, int]:
    """The largest block (w, h), w >= h, such that every disc of diameter L, wherever it lies on the pixel grid,
    contains all pixel centres of a w x h or an h x w block.

    Checked over disc centres sampled every 1/``samples`` pixel: any centre lies within
    delta = sqrt(2) / (2 samples) of a sample, so a disc of radius L/2 there contains the sample's disc of radius
    L/2 - delta; the check uses that smaller radius, so it holds for every position, not just the samples.
    """
    delta = math.sqrt(2) / 2 / samples
    rho = L / 2 - delta
    R = int(math.ceil(L)) + 1
    off = np.arange(-R, R + 1)
    c = (np.arange(samples) + 0.5) / samples
    cx, cy = (a.ravel() for a in np.meshgrid(c, c))
    dx = off[None, None, :] - cx[:, None, None]
    dy = off[None, :, None] - cy[:, None, None]
    content = (dx * dx + dy * dy) <= rho * rho                      # (sample, row, col)
    sat = np.zeros((content.shape[0], content.shape[1] + 1, content.shape[2] + 1), np.int32)
    sat[:, 1:, 1:] = content.cumsum(1).cumsum(2)

    def fits(w: int, h: int) -> np.ndarray:
        win = sat[:, h:, w:] - sat[:, :-h, w:] - sat[:, h:, :-w] + sat[:, :-h, :-w]
        return (win == w * h).any(axis=(1, 2))

    best, key = (1, 1), (1, 1)
    for w in range(1, 2 * R + 1):
        for h in range(1, w + 1):
            if (w * h, w) > key and (fits(w, h) | fits(h, w)).all():
                best, key = (w, h), (w * h, w)
    return best


def _merge_boxes(boxes: np.ndarray) -> list[tuple[int, int, int, int]]:
    """Union overlapping boxes (x0, y0, x1, y1) until none overlap."""
    out = [list(map(int, b)) for b in boxes]
    merged = True
    while merged:
        merged = False
        result = []
        for b in out:
            for r in result:
                if b[0] < r[2] and r[0] < b[2] and b[1] < r[3] and r[1] < b[3]:
                    r[0], r[1], r[2], r[3] = min(r[0], b[0]), min(r[1], b[1]), max(r[2], b[2]), max(r[3], b[3])
                    merged = True
                    break
            else:
                result.append(b)
        out = result
    return [tuple(b) for b in out if b[2] > b[0] and b[3] > b[1]]


def _dedupe(poly) -> np.ndarray:
    """Drop repeated consecutive vertices (the polygon is closed: the last one is compared with the first).
    Plain Python: polygons here have tens of vertices, where numpy's per-call cost dominates."""
    pts = [tuple(p) for p in np.asarray(poly, dtype=np.float64).reshape(-1, 2).tolist()]
    kept = [p for i, p in enumerate(pts) if p != pts[i - 1]] if len(pts) >= 2 else pts
    return np.array(kept or pts[:1], dtype=np.float64).reshape(-1, 2)


def clip_to_rect(poly, xmin: float, ymin: float, xmax: float, ymax: float) -> np.ndarray:
    """A convex polygon (N, 2) intersected with the rectangle [xmin, xmax] x [ymin, ymax], in float64
    (Sutherland-Hodgman). A vertex created on a clipping line gets that line's coordinate exactly, and the result
    is clamped into the rectangle, so every point is inside it. Empty (0, 2) when they do not meet."""
    pts = [(px, py) for px, py in np.asarray(poly, dtype=np.float64).reshape(-1, 2).tolist()]
    if pts and min(p[0] for p in pts) >= xmin and max(p[0] for p in pts) <= xmax \
            and min(p[1] for p in pts) >= ymin and max(p[1] for p in pts) <= ymax:
        return _dedupe(pts)                                   # wholly inside: nothing to clip
    for axis, bound, upper in ((0, xmin, False), (0, xmax, True), (1, ymin, False), (1, ymax, True)):
        if not pts:
            break
        out = []
        for i in range(len(pts)):
            a, b = pts[i - 1], pts[i]
            a_in = a[axis] <= bound if upper else a[axis] >= bound
            b_in = b[axis] <= bound if upper else b[axis] >= bound
            if a_in != b_in:
                t = (bound - a[axis]) / (b[axis] - a[axis])
                other = a[1 - axis] + t * (b[1 - axis] - a[1 - axis])
                out.append((bound, other) if axis == 0 else (other, bound))
            if b_in:
                out.append(b)
        pts = out
    if not pts:
        return np.zeros((0, 2))
    arr = np.clip(np.array(pts, dtype=np.float64), (xmin, ymin), (xmax, ymax))
    return _dedupe(arr)


@dataclass(frozen=True)
class DepthChangeConfig:
    noise_gate_m: float = NOISE_GATE_M
    max_change_m: float | None = None         # None: the room's largest possible change (grid diagonal, height)
    detection_capability_m: float = 0.10      # smallest object always reported (in every direction)
    min_valid_fraction: float = 0.25          # ... when at least this fraction of its pixels is measured
    min_blob_px: int = 6                      # core pixels; above isolated noise clusters
    bridge_px: int = 2                        # NaN pixels within this many pixels of a change join its blob
    coverage_min_fraction: float = 0.8        # resolved share of a cell's pixels for the cell to count as seen
    speckle_rule: bool = True                 # unresolved pixels that cannot hide a capability object don't count
    floor_tolerance_m: float = 0.10           # reference point this close to the floor plane counts as floor
    hidden_depth_m: float = 0.30              # the body behind its visible surface, added away from the camera
    surface_step_m: float = NOISE_GATE_M      # silhouette pixels need a changed neighbour this close in depth
    footprint_margin_m: float = 0.05          # ``radius`` of each footprint (depth noise, pixel size)
    max_footprint_points: int = 16            # more hull points -> the hull's minimum-area rectangle (contains it)
    max_objects: int = 32                     # more blobs -> the farthest are dropped and their cells uncovered
    refresh_after_empty_ns: int = 30_000_000_000
    binarize: str = "gate"                    # "gate" or "seed_otsu"
    workers: int = min(2, os.cpu_count() or 1)  # threads for the per-pixel stages and the per-cell counts ...
    parallel_min_px: int = 1_000_000            # ... of frames this large (smaller: one thread); same result

    def __post_init__(self) -> None:
        if not 0 < self.noise_gate_m:
            raise ValueError("noise gate must be > 0")
        if self.max_change_m is not None and self.max_change_m <= self.noise_gate_m:
            raise ValueError("max change must exceed the noise gate")
        if not (0 < self.min_valid_fraction <= 1 and 0 < self.coverage_min_fraction <= 1):
            raise ValueError("fractions must be in (0, 1]")
        if self.refresh_after_empty_ns <= 0:
            raise ValueError("reference refresh time must be > 0 (0 is never 'disabled')")
        if not isinstance(self.workers, int) or isinstance(self.workers, bool) or self.workers < 1:
            raise ValueError(f"workers must be an integer >= 1, got {self.workers!r}")
        if not isinstance(self.parallel_min_px, int) or isinstance(self.parallel_min_px, bool) \
                or self.parallel_min_px < 0:
            raise ValueError(f"parallel_min_px must be an integer >= 0, got {self.parallel_min_px!r}")
        if self.binarize not in ("gate", "seed_otsu"):
            raise ValueError("binarize must be 'gate' or 'seed_otsu'")
        if not self.surface_step_m > 0:
            raise ValueError("surface step must be > 0")
        if self.max_objects < 1 or self.max_footprint_points < 3 or self.bridge_px < 0 or self.min_blob_px < 1:
            raise ValueError("max_objects >= 1, max_footprint_points >= 3, bridge_px >= 0, min_blob_px >= 1")


@dataclass
class DepthBlob:
    """One reported change blob, in image and cell coordinates."""

    id: str
    bbox: tuple[int, int, int, int]           # (x, y, w, h) pixels
    n_changed: int                            # changed valid pixels
    n_bridged: int                            # NaN pixels joined to it
    mean_depth_m: float
    nearest_point: tuple[float, float, float]  # cell frame, eq. 9-10
    nearest_distance_m: float                  # 3D distance to the robot centre, eq. 9-10
    floor_distance_m: float                    # horizontal distance of the nearest point to the robot centre
    extent: tuple[float, float, float, float, float, float]  # cell-frame xmin, ymin, zmin, xmax, ymax, zmax
    footprint: list[tuple[float, float]]
    cells: int                                 # footprint cells | shadow cells (the view ends on the body)
    footprint_cells: int
    human_evidence: bool = False


@dataclass
class DepthSnapshot:
    t_ns: int
    blobs: list[DepthBlob]
    coverage: int
    n_dropped_blobs: int
    valid_fraction: float
    reference_refreshed: bool
    processing_ns: int
    claim: dict | None = None


@dataclass
class _Reference:
    xyz: np.ndarray          # (H, W, 3) float32
    z: np.ndarray            # (H, W) float32, its depth channel
    valid: np.ndarray        # (H, W) uint8 255 where the reference measured a depth inside the room
    floor_px: np.ndarray     # (H, W) uint8 255 where the pixel looks at a floor cell (floor or NaN in reference)
    cell_of_px: np.ndarray   # (H, W) int32 floor cell the pixel's ray meets, -1 if none / occluded
    expected: np.ndarray     # (ncells,) int64 pixels looking at each cell
    cell_box: np.ndarray     # (ncells, 4) int64 x0, y0, x1, y1 (exclusive) of the pixels looking at each cell
    still_lo: np.ndarray     # (H, W) float32: a valid z in [still_lo, still_hi] is within the gate ("unchanged")
    still_hi: np.ndarray     # (H, W) float32; still_lo > still_hi where the reference is not valid


class _RowBands:
    """Runs a per-pixel stage over horizontal bands of the frame, one band per worker thread (OpenCV and numpy
    release the GIL in these calls). Every stage run this way is pixel-wise, or reads its neighbours through a
    halo, so the result does not depend on the number of bands."""

    def __init__(self, height: int, workers: int) -> None:
        n = max(1, min(workers, height))
        self.bands = [(height * i // n, height * (i + 1) // n) for i in range(n)]
        self._pool = ThreadPoolExecutor(n - 1, thread_name_prefix="depth-change") if n > 1 else None

    def run(self, stage) -> list:
        """stage(r0, r1) on every band; the results in band order (top to bottom). An exception is re-raised."""
        if self._pool is None:
            return [stage(*self.bands[0])]
        pending = [self._pool.submit(stage, r0, r1) for r0, r1 in self.bands[1:]]
        try:
            first = stage(*self.bands[0])
        finally:
            wait(pending)            # no band outlives the call (they write the adapter's buffers), even on error
        return [first] + [f.result() for f in pending]


class DepthChangeAdapter:
    """Seed 001 §3.2 depth-change detector for one camera; holds its source id, epoch and sequence counter."""

    def __init__(self, source: str, grid: Grid, intrinsics: Intrinsics, pose: CameraPose,
                 robot_centre=(0.0, 0.0, 0.0), config: DepthChangeConfig | None = None, epoch: int = 0) -> None:
        self.source, self.grid, self.intrinsics, self.pose = source, grid, intrinsics, pose
        self.config = config or DepthChangeConfig()
        self.epoch, self.seq, self.frame = epoch, 0, 0
        self.robot_centre = np.asarray(robot_centre, dtype=np.float64).reshape(3)
        self.robot_in_camera = pose.to_camera(self.robot_centre)      # (x1, y1, z1) of eq. 9
        self._robot_in_camera_f32 = self.robot_in_camera.astype(np.float32)
        self._robot_scalar = (*self._robot_in_camera_f32.tolist(), 0.0)     # as an OpenCV per-channel scalar
        self._to_cell_f32 = np.hstack([pose.rotation, pose.position.reshape(3, 1)]).astype(np.float32)
        self.max_change_m = self.config.max_change_m or self._room_max_change()
        self._floor_cell, self._floor_z = self._floor_geometry()
        self._kernel = np.ones((2 * self.config.bridge_px + 1,) * 2, np.uint8)
        rays = intrinsics.rays()
        self._axis_scale = np.maximum(1.0, np.maximum(np.abs(rays[..., 0]), np.abs(rays[..., 1])))
        self._gate_z = (self.config.noise_gate_m / self._axis_scale).astype(np.float32)
        self._z_min, self._z_max = MIN_RANGE_M, float(self.max_change_m)
        self._ref: _Reference | None = None
        self._empty_since_ns: int | None = None
        self.refresh_blocked = False      # set by perception_adapters.diagnostics while the camera is unfit
        self.hiding_disc_px, self._hiding_block, self._hiding_reach = self._hiding_geometry()
        parallel = intrinsics.width * intrinsics.height >= self.config.parallel_min_px
        self._bands = _RowBands(intrinsics.height, self.config.workers if parallel else 1)
        self._helper = (ThreadPoolExecutor(1, thread_name_prefix="depth-cells")
                        if parallel and self.config.workers > 1 else None)
        shape = (intrinsics.height, intrinsics.width)
        # per-frame masks, rewritten every frame (nothing that leaves analyse() refers to them)
        self._buf = {"z": np.empty(shape, np.float32), **{k: np.empty(shape, np.uint8)
                                                          for k in ("valid", "unchanged", "changed", "core", "blob_px",
                                                                    "unresolved", "floor_unresolved")}}

    # -- set-up -------------------------------------------------------------------------------------------------

    def _hiding_geometry(self) -> tuple[float, tuple[int, int], int]:
        """The speckle rule's sizes (docs/perception-seed001.md "Coverage").

        L: the image diameter, in pixels, of the smallest object the blob rule guarantees (at least the effective
        detection capability max(detection_capability_m, sqrt(min_blob_px / min_valid_fraction) z / f) in every
        direction), at the farthest depth the adapter accepts and the shorter focal length. Wherever such an
        object's image lies, it contains every pixel centre within L/2 of its centre, and (``_disc_block``) a
        w x h or an h x w block of pixels. Returns L, (w, h), and how far (Chebyshev, in pixels) the rest of the
        disc can reach beyond the block: floor(L) + 1 - min(w, h).
        """
        cfg = self.config
        f = min(self.intrinsics.fx, self.intrinsics.fy)
        L = max(cfg.detection_capability_m * f / self.max_change_m, math.sqrt(cfg.min_blob_px / cfg.min_valid_fraction))
        w, h = _disc_block(round(L, 6))
        return L, (w, h), int(math.floor(L)) + 1 - h

    def _room_max_change(self) -> float:
        g = self.grid
        return math.hypot(g.xmax - g.xmin, g.ymax - g.ymin, max(self.pose.position[2], 1.0))

    def _floor_geometry(self) -> tuple[np.ndarray, np.ndarray]:
        """Per pixel: the floor cell its ray meets (-1 outside the grid / above the horizon) and that hit's z."""
        rays = self.intrinsics.rays()
        hits = self.pose.floor_hits(rays)
        g = self.grid
        with np.errstate(invalid="ignore"):
            col = np.floor((hits[..., 0] - g.xmin) / g.res)
            row = np.floor((hits[..., 1] - g.ymin) / g.res)
        inside = np.isfinite(col) & (col >= 0) & (col < g.ncols) & (row >= 0) & (row < g.nrows)
        cell = np.where(inside, np.nan_to_num(row) * g.ncols + np.nan_to_num(col), -1).astype(np.int32)
        floor_z = self.pose.to_camera(hits)[..., 2].astype(np.float32)
        return cell, np.where(inside, floor_z, np.nan).astype(np.float32)

    def record_reference(self, frames) -> None:
        """Seed 001 Algorithm 1 step 3: the empty-room reference; several frames are combined per pixel by median."""
        stack = np.asarray(frames)
        if stack.ndim == 3:
            stack = stack[None]
        for f in stack:
            self._check_frame(f)
            self._check_pinhole(f)
        if len(stack) == 1:
            ref = stack[0]
        else:
            with np.errstate(all="ignore"), warnings.catch_warnings():
                warnings.simplefilter("ignore", RuntimeWarning)   # all-NaN pixels stay NaN: unknown
                ref = np.nanmedian(stack, axis=0)
        self._set_reference(np.ascontiguousarray(ref, dtype=np.float32))

    def _set_reference(self, ref: np.ndarray) -> None:
        z = ref[..., 2]
        tol = np.maximum(self.config.floor_tolerance_m, 0.05 * self._floor_z)
        with np.errstate(invalid="ignore"):
            sees_floor = np.isnan(z) | (z >= self._floor_z - tol)
        looks = (self._floor_cell >= 0) & sees_floor
        cell_of_px = np.where(looks, self._floor_cell, -1).astype(np.int32)
        expected = np.bincount(cell_of_px[looks], minlength=self.grid.ncells).astype(np.int64)
        valid = cv2.inRange(np.ascontiguousarray(z), self._z_min, self._z_max)
        ys, xs = np.nonzero(looks)
        cells = cell_of_px[ys, xs]
        box = np.zeros((self.grid.ncells, 4), np.int64)
        box[:, 0], box[:, 1] = z.shape[1], z.shape[0]
        np.minimum.at(box[:, 0], cells, xs)
        np.minimum.at(box[:, 1], cells, ys)
        np.maximum.at(box[:, 2], cells, xs + 1)
        np.maximum.at(box[:, 3], cells, ys + 1)
        still_lo, still_hi = self._still_bounds(z, valid)
        self._ref = _Reference(ref, np.ascontiguousarray(z), valid, looks.astype(np.uint8) * 255, cell_of_px,
                               expected, box, still_lo, still_hi)

    def _still_bounds(self, ref_z: np.ndarray, ref_valid: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Per pixel, the float32 depths z with |z - ref_z| < gate_z exactly (step 8's noise gate: a change of
        at least the gate is a change) and inside the accepted range: one ``inRange`` against two arrays then
        marks the unchanged pixels. Worked out in float64, where ref_z +- gate_z is exact, and rounded inwards to
        float32; the range ends are rounded inwards too, so every pixel marked unchanged is also valid."""
        r = ref_z.astype(np.float64)
        g = self._gate_z.astype(np.float64)
        lo = self._round_up_f32(r - g, strict=True)
        hi = self._round_down_f32(r + g, strict=True)
        lo = np.maximum(lo, self._round_up_f32(np.float64(self._z_min), strict=False))
        hi = np.minimum(hi, self._round_down_f32(np.float64(self._z_max), strict=False))
        never = ref_valid == 0
        lo[never], hi[never] = 1.0, 0.0          # no z satisfies 1 <= z <= 0
        return np.ascontiguousarray(lo, np.float32), np.ascontiguousarray(hi, np.float32)

    @staticmethod
    def _round_up_f32(x, strict: bool):
        """The least float32 above x (strict) or at or above x, as float32."""
        f = np.asarray(x, np.float64).astype(np.float32)
        low = (f.astype(np.float64) <= x) if strict else (f.astype(np.float64) < x)
        return np.where(low, np.nextafter(f, np.float32(np.inf)), f).astype(np.float32)

    @staticmethod
    def _round_down_f32(x, strict: bool):
        """The greatest float32 below x (strict) or at or below x, as float32."""
        f = np.asarray(x, np.float64).astype(np.float32)
        high = (f.astype(np.float64) >= x) if strict else (f.astype(np.float64) > x)
        return np.where(high, np.nextafter(f, np.float32(-np.inf)), f).astype(np.float32)

    @property
    def reference(self) -> np.ndarray | None:
        return None if self._ref is None else self._ref.xyz

    # -- per frame ----------------------------------------------------------------------------------------------

    def _check_frame(self, xyz) -> None:
        shape = (self.intrinsics.height, self.intrinsics.width, 3)
        if not isinstance(xyz, np.ndarray):
            raise ValueError("point cloud must be a numpy array")
        if xyz.shape != shape:
            raise ValueError(f"point cloud must have shape {shape}, got {xyz.shape}")
        if xyz.dtype != np.float32:
            raise ValueError(f"point cloud must be float32 metres, got {xyz.dtype}")

    def _check_pinhole(self, xyz: np.ndarray) -> None:
        """The point cloud must be the pinhole projection the intrinsics describe (x = z u', y = z v')."""
        sample = xyz[::7, ::7].reshape(-1, 3).astype(np.float64)
        rays = self.intrinsics.rays()[::7, ::7].reshape(-1, 3)
        ok = np.isfinite(sample).all(axis=1)
        err = np.abs(sample[ok, :2] - sample[ok, 2:3] * rays[ok, :2])
        if err.size and float(err.max()) > 1e-3 + 1e-4 * float(np.abs(sample[ok, 2]).max()):
            raise ValueError("point cloud does not match the camera intrinsics (x != z u' or y != z v')")

    def process(self, xyz: np.ndarray, t_ns: int, human_boxes=()) -> DepthSnapshot:
        """analyse + claim: one frame in, one claim out (``snapshot.claim``)."""
        snap = self.analyse(xyz, t_ns)
        self.claim(snap, human_boxes)
        return snap

    def process_depth(self, depth: np.ndarray, t_ns: int, human_boxes=()) -> DepthSnapshot:
        """The same from a depth map (z in metres) and the adapter's intrinsics."""
        return self.process(self.intrinsics.xyz_from_depth(depth), t_ns, human_boxes)

    def analyse(self, xyz: np.ndarray, t_ns: int) -> DepthSnapshot:
        start = time.perf_counter_ns()
        if self._ref is None:
            raise ValueError("no reference recording: call record_reference() first")
        self._check_frame(xyz)
        if not isinstance(t_ns, int) or isinstance(t_ns, bool) or t_ns < 0:
            raise ValueError("t_ns must be a non-negative integer (the frame's sampling time)")
        xyz = np.ascontiguousarray(xyz)          # the per-pixel stages and the flat gathers read it row-major
        masks = self._change_masks(xyz)
        labels, found, n_dropped = self._blobs(xyz, masks)
        listed = [(f[0], f[1]) for f in found]
        if self._helper is None:
            seen = self._seen_cells(labels, masks, listed)
            blobs = [self._describe(xyz, labels, masks, f, i) for i, f in enumerate(found)]
        else:
            # the per-cell counts are pixel work on the blobs' labels and boxes only: they run beside the
            # per-blob descriptions, which need nothing from them
            pending = self._helper.submit(self._seen_cells, labels, masks, listed)
            try:
                blobs = [self._describe(xyz, labels, masks, f, i) for i, f in enumerate(found)]
            finally:
                wait([pending])            # it writes the adapter's buffers: never left running, even on error
            seen = pending.result()
        coverage = self._coverage_mask(seen, blobs)
        valid_fraction = cv2.countNonZero(masks["valid"]) / masks["valid"].size
        refreshed = self._maybe_refresh(xyz, masks, t_ns, bool(blobs))
        elapsed = time.perf_counter_ns() - start
        return DepthSnapshot(t_ns, blobs, coverage, n_dropped, valid_fraction, refreshed, elapsed)

    def _change_masks(self, xyz: np.ndarray) -> dict[str, np.ndarray]:
        """Algorithm 1 steps 6-10 as uint8 masks (255 = true): valid, unchanged, changed.

        Every point of a pixel lies on that pixel's ray, p = z (u', v', 1), so the per-axis change of step 6 is
        |dz| (|u'|, |v'|, 1) and "a shift in one axis of at least the gate" is |dz| >= gate / max(1, |u'|, |v'|):
        one channel instead of three, the same pixels (the reference is checked against the intrinsics).
        """
        ref = self._ref
        if self.config.binarize == "seed_otsu":
            z = cv2.extractChannel(xyz, 2)
            valid = cv2.bitwise_and(cv2.inRange(z, self._z_min, self._z_max), ref.valid)   # step 8: NaN, room
            dz = cv2.absdiff(z, ref.z)                                                       # step 6
            changed = cv2.bitwise_and(cv2.compare(dz, self._gate_z, cv2.CMP_GE), valid)      # step 8: the gate
            changed = self._seed_otsu(dz, changed)
            unchanged = cv2.bitwise_xor(valid, changed)
            return {"z": z, "valid": valid, "unchanged": unchanged, "changed": changed}
        m = self._buf

        def band(r0: int, r1: int) -> None:
            z = cv2.extractChannel(xyz[r0:r1], 2, dst=m["z"][r0:r1])
            valid = cv2.inRange(z, self._z_min, self._z_max, dst=m["valid"][r0:r1])          # step 8: NaN, room
            cv2.bitwise_and(valid, ref.valid[r0:r1], dst=valid)
            # steps 6 and 8 in one pass: |z - ref| < gate (and valid) <=> still_lo <= z <= still_hi
            unchanged = cv2.inRange(z, ref.still_lo[r0:r1], ref.still_hi[r0:r1], dst=m["unchanged"][r0:r1])
            cv2.bitwise_xor(valid, unchanged, dst=m["changed"][r0:r1])  # unchanged is a subset of valid

        self._bands.run(band)
        return {k: m[k] for k in ("z", "valid", "unchanged", "changed")}

    def _seed_otsu(self, dz: np.ndarray, changed: np.ndarray) -> np.ndarray:
        """Seed 001 eq. 4 (scale gate..max to 0..255, round) then Otsu's threshold (eq. 5-8) via cv2.threshold."""
        gate, top = self.config.noise_gate_m, self.max_change_m
        value = np.where(changed > 0, dz * self._axis_scale, gate)
        scaled = np.clip(np.rint(255.0 * (value - gate) / (top - gate)), 0, 255).astype(np.uint8)  # eq. 4
        _, binary = cv2.threshold(scaled, 0, 255, cv2.THRESH_BINARY + cv2.THRESH_OTSU)
        return cv2.bitwise_and(binary, changed)

    def _blobs(self, xyz, masks):
        """Connected components of (changed + bridged NaN), filtered by the NaN-speckle rule.

        Returns the label image, the listed blobs [(label, bbox, mean core depth)], and the number of components
        not listed.
        """
        cfg = self.config
        changed = masks["changed"]
        H = self.intrinsics.height
        blob_px = changed
        if cfg.bridge_px:
            blob_px, halo, unchanged = self._buf["blob_px"], cfg.bridge_px, masks["unchanged"]

            def bridge_band(r0: int, r1: int) -> None:
                # changed | (near a change & invalid) == near a change & not unchanged (valid = changed + unchanged)
                a, b = max(r0 - halo, 0), min(r1 + halo, H)
                near = cv2.dilate(changed[a:b], self._kernel)[r0 - a:r0 - a + (r1 - r0)]
                cv2.subtract(near, unchanged[r0:r1], dst=blob_px[r0:r1])

            self._bands.run(bridge_band)
        n, labels = cv2.connectedComponents(blob_px, connectivity=8, ltype=cv2.CV_32S)
        # Flying pixels sit at the rim of a matching failure: only changed pixels with no invalid neighbour (the
        # core) count as evidence of size and give geometry; the rim still belongs to the blob. "No invalid
        # 8-neighbour" is the 3 x 3 erosion of valid (outside the image counts as valid, as it did not invalidate).
        core = masks["core"] = self._buf["core"]
        valid, W = masks["valid"], self.intrinsics.width
        flat_labels, flat_z = labels.reshape(-1), masks["z"].reshape(-1)

        def core_band(r0: int, r1: int):
            a, b = max(r0 - 1, 0), min(r1 + 1, H)                 # one row of halo for the 3 x 3 erosion
            eroded = cv2.erode(valid[a:b], _NEIGHBOURS)[r0 - a:r0 - a + (r1 - r0)]
            cv2.bitwise_and(changed[r0:r1], eroded, dst=core[r0:r1])
            pts = cv2.findNonZero(core[r0:r1])
            if pts is None:
                return None
            at = (pts[:, 0, 1] + r0).astype(np.int64) * W + pts[:, 0, 0]      # flat pixel indices, ascending
            return at, np.take(flat_labels, at), np.take(flat_z, at)

        parts = [p for p in self._bands.run(core_band) if p is not None]
        if not parts or n <= 1:
            return labels, [], n - 1
        # row-major, as one findNonZero over the frame would give them
        lin, lab, core_z = (np.concatenate([p[i] for p in parts]) for i in range(3))
        n_core = np.bincount(lab, minlength=n)
        mean_z = np.bincount(lab, weights=core_z, minlength=n) / np.maximum(n_core, 1)
        side_px = cfg.detection_capability_m * self.intrinsics.focal_px / np.maximum(mean_z, 1e-3)
        needed = np.maximum(cfg.min_blob_px, cfg.min_valid_fraction * side_px ** 2)
        big = np.flatnonzero(n_core >= needed)
        big = big[big > 0]
        found = []
        for k in big:
            at = lin[lab == k]                        # its core pixels' flat indices, ascending (row-major)
            found.append((int(k), self._component_box(labels, at, int(k)), float(mean_z[k]), at))
        if len(found) > cfg.max_objects:
            found.sort(key=lambda f: self._nearest_distance(xyz, f))
            found = found[: cfg.max_objects]
        return labels, found, (n - 1) - len(found)

    def _component_box(self, labels, core_at: np.ndarray, k: int) -> tuple[int, int, int, int]:
        """Exact box (x, y, w, h) of component k: its core points' box (``core_at``: their ascending flat indices),
        grown until the component no longer reaches the box's border (rim and bridged NaN pixels lie outside the
        core)."""
        H, W = self.intrinsics.height, self.intrinsics.width
        xs = core_at % W
        cx0, cx1, cy0, cy1 = int(xs.min()), int(xs.max()), int(core_at[0] // W), int(core_at[-1] // W)
        grow = self.config.bridge_px + 1
        while True:
            x0, x1 = max(cx0 - grow, 0), min(cx1 + grow, W - 1)
            y0, y1 = max(cy0 - grow, 0), min(cy1 + grow, H - 1)
            crop = labels[y0:y1 + 1, x0:x1 + 1] == k
            if not ((x0 > 0 and crop[:, 0].any()) or (x1 < W - 1 and crop[:, -1].any())
                    or (y0 > 0 and crop[0].any()) or (y1 < H - 1 and crop[-1].any())):
                break
            grow *= 4
        rows, cols = np.flatnonzero(crop.any(axis=1)), np.flatnonzero(crop.any(axis=0))
        return (x0 + int(cols[0]), y0 + int(rows[0]), int(cols[-1] - cols[0] + 1), int(rows[-1] - rows[0] + 1))

    def _lone_pixels(self, masks, found, changed_blob: np.ndarray, lin: np.ndarray) -> np.ndarray:
        """Indices into the blob's core list of core pixels on its silhouette with no changed neighbour within
        ``surface_step_m`` in depth (as a z step, like the gate): one pixel the noise pushed past the gate next to
        the body, sitting on the background behind it. They give no footprint geometry; the caller attributes
        their cells to the object instead. (A changed 8-neighbour of a blob pixel is in the same blob.)"""
        x, y, w, h = found[1]
        interior = cv2.erode(changed_blob, _NEIGHBOURS, borderType=cv2.BORDER_CONSTANT, borderValue=0)
        edge = cv2.findNonZero(cv2.subtract(cv2.bitwise_and(masks["core"][y:y + h, x:x + w], changed_blob),
                                            interior))
        if edge is None:
            return np.zeros(0, np.intp)
        H, W = self.intrinsics.height, self.intrinsics.width
        gy, gx = edge[:, 0, 1] + y, edge[:, 0, 0] + x
        at = gy.astype(np.int64) * W + gx
        ring = _RING_DY.T * W + _RING_DX.T + at             # (8 neighbours, edge pixels): flat neighbour indices
        z = masks["z"].reshape(-1)
        tol = self.config.surface_step_m / np.take(self._axis_scale.reshape(-1), at)
        with np.errstate(invalid="ignore"):
            near = np.abs(np.take(z, ring, mode="clip") - np.take(z, at)) <= tol
        near &= np.take(masks["changed"].reshape(-1), ring, mode="clip") > 0
        if x == 0 or y == 0 or x + w == W or y + h == H:    # the box touches the border: drop off-image neighbours
            near &= ((gy + _RING_DY.T >= 0) & (gy + _RING_DY.T < H) & (gx + _RING_DX.T >= 0) & (gx + _RING_DX.T < W))
        supported = near.any(axis=0)
        return np.searchsorted(lin, at[~supported])         # every edge pixel is a core pixel: exact positions

    def _core_points(self, xyz, found) -> np.ndarray:
        """Camera-frame points of the blob's core pixels (changed, valid, no invalid neighbour: the rim of a
        matching failure carries flying pixels, so it gives no geometry), float32 as measured, row-major."""
        return np.take(xyz.reshape(-1, 3), found[3], axis=0)

    def _nearest_distance(self, xyz, found) -> float:
        diff = self._core_points(xyz, found) - self._robot_in_camera_f32
        return float(np.sqrt(np.einsum("ij,ij->i", diff, diff).min()))

    def _describe(self, xyz, labels, masks, found, index: int) -> DepthBlob:
        k, (x, y, w, h), mean_z, lin = found
        inside = cv2.compare(labels[y:y + h, x:x + w], k, cv2.CMP_EQ)        # uint8 255: the blob's pixels
        changed_blob = cv2.bitwise_and(inside, masks["changed"][y:y + h, x:x + w])
        n_changed = cv2.countNonZero(changed_blob)
        pts = self._core_points(xyz, found).reshape(-1, 1, 3)
        # eq. 9-10 over the core points: (x0 - x1, y0 - y1, z0 - z1), squared and summed, the least (in C: numpy
        # is slow on rows of three)
        diff = cv2.subtract(pts, self._robot_scalar)
        _, _, (_, i), _ = cv2.minMaxLoc(cv2.transform(cv2.multiply(diff, diff), _SUM3).reshape(-1, 1))
        near_cam = pts[i, 0].astype(np.float64)                             # the nearest point, in float64
        nearest = self.pose.to_cell(near_cam)
        nearest_d = math.dist(near_cam, self.robot_in_camera)
        # Footprint and extent from the cell-frame points in float32: rounding below 2 um at cell distances, well
        # inside the footprint's margin (footprint_margin_m).
        cx, cy, cz = (c.reshape(-1) for c in cv2.split(cv2.transform(pts, self._to_cell_f32)))
        lone = self._lone_pixels(masks, found, changed_blob, lin)
        lone_cells = 0
        if lone.size and lone.size < len(cx):
            keep = np.ones(len(cx), bool)
            keep[lone] = False
            lone_cells = self._point_cells(np.stack([cx[lone], cy[lone]], axis=1).astype(np.float64))
            cx, cy, cz = cx[keep], cy[keep], cz[keep]
        (lo_x, hi_x), (lo_y, hi_y), (lo_z, hi_z) = (cv2.minMaxLoc(c)[:2] for c in (cx, cy, cz))
        footprint = self._footprint(cx, cy, (lo_x, lo_y), (hi_x, hi_y))
        shadow = self._ref.cell_of_px[y:y + h, x:x + w][inside > 0]
        footprint_cells = self.grid.mask_of(Shape.hull(footprint, self.config.footprint_margin_m))
        cells = self._cells_mask(shadow[shadow >= 0]) | footprint_cells | lone_cells
        lo, hi = (lo_x, lo_y, lo_z), (hi_x, hi_y, hi_z)
        floor_d = math.hypot(nearest[0] - self.robot_centre[0], nearest[1] - self.robot_centre[1])
        return DepthBlob(f"blob-{index}", (x, y, w, h), n_changed, len(shadow) - n_changed, mean_z,
                         tuple(float(v) for v in nearest), nearest_d, floor_d,
                         tuple(float(v) for v in (*lo, *hi)), footprint, cells, footprint_cells)

    def _point_cells(self, xy: np.ndarray) -> int:
        """Floor cells within ``footprint_margin_m`` of each point (the square around it); off-floor parts ignored."""
        g, r = self.grid, self.config.footprint_margin_m
        mask = 0
        for px, py in xy:
            c0, c1 = max(g.col_of(px - r), 0), min(g.col_of(px + r), g.ncols - 1)
            r0, r1 = max(g.row_of(py - r), 0), min(g.row_of(py + r), g.nrows - 1)
            for row in range(r0, r1 + 1):
                if c0 <= c1:
                    mask |= g.span_mask(row, c0, c1)
        return mask

    def _footprint(self, px: np.ndarray, py: np.ndarray, lo, hi) -> list[tuple[float, float]]:
        """Convex hull of the blob's floor projection, extended ``hidden_depth_m`` along the mean viewing direction
        (the unseen back of the body), clipped to the floor area in float64.

        The hull is taken of the projection rasterised at <= 1 cm (each occupied raster cell by its four corners),
        so it contains the points' hull (up to their float32 rounding, below 2 um, inside the footprint margin).
        ``px``, ``py``: the points' float32 coordinates; ``lo``, ``hi``: their least and greatest (x, y). Every vertex
        is a measured point moved by at most one raster cell or the hidden depth: the footprint is bounded by the camera's range, never by a ray reaching for the horizon.
        Over ``max_footprint_points`` vertices -> the clipped polygon's minimum-area rectangle, clipped again (and,
        should that still be too many, its axis-aligned box); all three contain the polygon they replace.
        """
        lo = np.array(lo, px.dtype)
        hi = np.array(hi, px.dtype)
        res = max(0.01, float((hi - lo).max()) / 256)
        step = px.dtype.type(res)
        # raster cell of each point; the raster's size from the largest point by the same float operations
        qx = ((px - lo[0]) / step).astype(np.int32)
        qy = ((py - lo[1]) / step).astype(np.int32)
        n_cols, n_rows = (((hi - lo) / step).astype(np.int32) + 1).tolist()
        raster = np.zeros((n_rows, n_cols), np.uint8)
        raster.reshape(-1)[qy * n_cols + qx] = 1
        # every occupied raster cell lies between the first and the last occupied cell of its row, so the hull of
        # those two per row is the hull of them all
        rows = np.flatnonzero(raster.any(axis=1)).astype(np.int32)
        ends = np.empty((2 * len(rows), 2), np.int32)
        ends[:len(rows), 0] = raster.argmax(axis=1)[rows]
        ends[len(rows):, 0] = n_cols - 1 - raster[:, ::-1].argmax(axis=1)[rows]
        ends[:len(rows), 1] = ends[len(rows):, 1] = rows
        vertices = cv2.convexHull(ends).reshape(-1, 2)
        corners = (vertices[:, None, :] + _PIXEL_CORNERS[None]).reshape(-1, 2) * res     # float64, local to lo
        # the corners' mean is the mean cell centre (each cell's four corners average to its centre)
        view = (np.array([vertices[:, 0].mean(), vertices[:, 1].mean()]) + 0.5) * res + lo - self.pose.position[:2]
        view *= self.config.hidden_depth_m / max(math.hypot(view[0], view[1]), 1e-9)
        local = np.vstack([corners, corners + view])
        # hull indices from float32 local coordinates (metres from lo: rounding ~1e-7 m), vertices in float64
        idx = cv2.convexHull(local.astype(np.float32), returnPoints=False).reshape(-1)
        poly = local[idx] + lo
        g = self.grid
        box = (g.xmin, g.ymin, g.xmax, g.ymax)
        clipped = clip_to_rect(poly, *box)
        if len(clipped) == 0:          # the body lies wholly off the floor area: its nearest edge points
            clipped = _dedupe(np.clip(poly, (g.xmin, g.ymin), (g.xmax, g.ymax)))
        if len(clipped) > self.config.max_footprint_points:
            c = clipped.mean(axis=0)
            rect = cv2.boxPoints(cv2.minAreaRect((clipped - c).astype(np.float32))).astype(np.float64) + c
            clipped = clip_to_rect(rect, *box)
            if len(clipped) > self.config.max_footprint_points or len(clipped) == 0:
                clipped = np.array([[poly[:, 0].min(), poly[:, 1].min()], [poly[:, 0].max(), poly[:, 1].min()],
                                    [poly[:, 0].max(), poly[:, 1].max()], [poly[:, 0].min(), poly[:, 1].max()]])
                clipped = _dedupe(np.clip(clipped, (g.xmin, g.ymin), (g.xmax, g.ymax)))
        return [(float(px), float(py)) for px, py in clipped]

    def _cells_mask(self, cells: np.ndarray) -> int:
        bits = np.zeros(self.grid.ncells, np.uint8)
        bits[cells] = 1
        return int.from_bytes(np.packbits(bits, bitorder="little").tobytes(), "little")

    def _seen_cells(self, labels, masks, listed: Sequence[tuple[int, tuple[int, int, int, int]]]) -> np.ndarray:
        """Per floor cell: are its looking pixels resolved (floor seen unchanged, or view ending on a listed
        object)? ``listed``: the listed blobs' (label, bbox). The blobs' own cells are added by ``_coverage_mask``.

        With ``speckle_rule``, an unresolved pixel counts against its cell only where it could be part of the image
        of an object the blob rule guarantees: inside, or within reach of, a fully unresolved block of
        ``_hiding_block`` pixels. Isolated speckle (a hole narrower or shorter than that block) is discounted; a
        cell still needs one resolved pixel of its own."""
        ref = self._ref
        unresolved_px, floor_unresolved = self._buf["unresolved"], self._buf["floor_unresolved"]
        u = cv2.bitwise_not(masks["unchanged"], dst=unresolved_px)     # NaN, changed, out of range
        for k, (x, y, w, h) in listed:                                 # the view ends on a listed object: resolved
            u[y:y + h, x:x + w][labels[y:y + h, x:x + w] == k] = 0
        unresolved = self._per_cell(cv2.bitwise_and(ref.floor_px, u, dst=floor_unresolved))
        expected = ref.expected
        frac = self.config.coverage_min_fraction
        covered = (expected > 0) & (expected - unresolved >= frac * expected)
        if self.config.speckle_rule:
            # only cells the plain rule leaves unresolved can change, and only if they saw something themselves
            retry = np.flatnonzero((expected > 0) & ~covered & (unresolved < expected))
            if retry.size:
                counted = self._counted_unresolved(unresolved_px, retry)
                covered[retry] = expected[retry] - counted[retry] >= frac * expected[retry]
        return covered

    @staticmethod
    def _coverage_mask(seen: np.ndarray, blobs: Sequence[DepthBlob]) -> int:
        """The snapshot's coverage: the seen cells and every listed object's cells (the view ends on them)."""
        mask = int.from_bytes(np.packbits(seen.astype(np.uint8), bitorder="little").tobytes(), "little")
        for blob in blobs:
            mask |= blob.cells
        return mask

    def _per_cell(self, px: np.ndarray, row0: int = 0) -> np.ndarray:
        """Per floor cell, the set pixels of px (rows row0.. of the frame) that look at it."""
        pts = cv2.findNonZero(px)
        if pts is None:
            return np.zeros(self.grid.ncells, np.int64)
        at = (pts[:, 0, 1] + row0).astype(np.int64) * self.intrinsics.width + pts[:, 0, 0]
        return np.bincount(np.take(self._ref.cell_of_px.reshape(-1), at), minlength=self.grid.ncells)

    def _counted_unresolved(self, unresolved_px: np.ndarray, cells: np.ndarray) -> np.ndarray:
        """Per cell (only ``cells`` are filled in): its looking pixels that could belong to a hidden object.

        Worked out on crops around those cells' pixels, merged where they overlap. The margin keeps the crop's
        border (treated as unresolved by the erosion, i.e. the cautious side) out of reach of the cells' pixels."""
        ref = self._ref
        H, W = unresolved_px.shape
        m = 2 * max(self._hiding_block) + self._hiding_reach
        boxes = ref.cell_box[cells] + np.array([-m, -m, m, m])
        boxes = np.clip(boxes, 0, [W, H, W, H])
        counted = np.zeros(self.grid.ncells, np.int64)
        for x0, y0, x1, y1 in _merge_boxes(boxes):
            hiding = self._hiding_pixels(unresolved_px[y0:y1, x0:x1])
            if hiding is None:
                continue
            sel = cv2.bitwise_and(hiding, ref.floor_px[y0:y1, x0:x1])
            pts = cv2.findNonZero(sel)
            if pts is not None:
                counted += np.bincount(ref.cell_of_px[y0:y1, x0:x1][pts[:, 0, 1], pts[:, 0, 0]],
                                       minlength=self.grid.ncells)
        return counted

    def _hiding_pixels(self, unresolved_px: np.ndarray) -> np.ndarray | None:
        """Unresolved pixels that can belong to a fully unresolved disc of diameter L: the pixels of every fully
        unresolved w x h or h x w block, grown by the reach and kept where unresolved. None: no such block."""
        w, h = self._hiding_block
        g = self._hiding_reach
        out = None
        for bw, bh in {(w, h), (h, w)}:
            anchors = cv2.erode(unresolved_px, np.ones((bh, bw), np.uint8))
            if cv2.countNonZero(anchors) == 0:
                continue
            # erode marks p when the block [p - a, p - a + size) is unresolved (a = size // 2); dilating with the
            # reflected anchor paints that block, and the extra g on every side paints the rest of the disc
            kernel = np.ones((bh + 2 * g, bw + 2 * g), np.uint8)
            anchor = (bw - 1 - bw // 2 + g, bh - 1 - bh // 2 + g)
            grown = cv2.bitwise_and(cv2.dilate(anchors, kernel, anchor=anchor), unresolved_px)
            out = grown if out is None else cv2.bitwise_or(out, grown)
        return out

    def _maybe_refresh(self, xyz, masks, t_ns: int, anything_reported: bool) -> bool:
        """Seed 001 §4 reference refresh: only after ``refresh_after_empty_ns`` with nothing reported, and never
        while a diagnostic finds the camera unfit (a moved camera must not learn its new view as empty)."""
        if anything_reported or self.refresh_blocked:
            self._empty_since_ns = None
            return False
        if self._empty_since_ns is None or t_ns < self._empty_since_ns:
            self._empty_since_ns = t_ns
            return False
        if t_ns - self._empty_since_ns < self.config.refresh_after_empty_ns:
            return False
        ref = self._ref.xyz.copy()
        take = masks["unchanged"] > 0
        ref[take] = xyz[take]
        self._set_reference(ref)
        self._empty_since_ns = t_ns
        return True

    # -- claim --------------------------------------------------------------------------------------------------

    def claim(self, snap: DepthSnapshot, human_boxes=()) -> dict:
        """The snapshot as a wire ``objects`` claim; blobs overlapped by a person box carry human evidence."""
        start = time.perf_counter_ns()
        boxes = np.asarray(list(human_boxes), dtype=np.float64).reshape(-1, 4)
        if len(boxes) and snap.blobs:
            hit = overlap_matrix(np.array([b.bbox for b in snap.blobs]), boxes).any(axis=1)
            for blob, evidence in zip(snap.blobs, hit):
                blob.human_evidence = bool(evidence)
        objects = [object_entry(b.id, b.footprint, "unknown", radius=self.config.footprint_margin_m,
                                human_evidence=b.human_evidence, cells=format_mask(b.cells)) for b in snap.blobs]
        snap.processing_ns += time.perf_counter_ns() - start
        meta = {"processing_ns": int(snap.processing_ns), "adapter": ADAPTER_NAME, "frame": self.frame}
        snap.claim = objects_claim(self.source, self.epoch, self.seq, snap.t_ns, format_mask(snap.coverage),
                                   objects, meta)
        self.seq += 1
        self.frame += 1
        return snap.claim
