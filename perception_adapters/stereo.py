"""Stereo monitoring (seed 000 §3): disparity, triangulation, disparity segmentation, 3D measurement, claims.

UNTRUSTED. The adapter describes what its stereo head saw; the kernel decides.

Pipeline for one rectified pair (left image is the reference view):

1. Disparity (§3.1) with OpenCV semi-global matching (:class:`MatcherSettings`), pixels without enough texture
   invalidated; invalid pixels are NaN, never "far away".
2. Change against the reference disparity of the empty scene (§3.4): a pixel is *changed* when it is nearer than the
   reference by more than ``change_px``.
3. Segmentation of the changed pixels (§3.2): region expanding (4-neighbours whose disparities differ by less than
   ``region_step_px`` join one region), then convex decomposition (a region with a deep concavity is cut across it,
   recursively), so one region is one object.
4. 3D measurement per region (§3.3, eq. 4-7): gravity position (the 3D point of the region pixel nearest the 2D
   centre of gravity), depth d_x = max x - min x and width d_y = max y - min y over the boundary pixels, and the
   height h above the floor (h = Z - Z_floor for a head looking straight down; in general the cell-frame z).
5. Coverage: a floor-grid cell is covered when it lies entirely in the left image, at least ``min_pixels_per_cell``
   left pixels look at it, and every one of them either sees the bare floor (disparity matches the reference and
   the floor) or ends on a reported object. One invalid, farther-than-reference, static-occluder or unreported
   changed pixel spoils the cell: unmeasured is unknown, never free.
6. Each object's footprint is the hull of its visible points dropped to the floor *and* of the floor points behind
   them along the left camera's rays (its shadow): every body point hidden behind the visible surface lies in that
   hull, so the footprint over-approximates the body. ``cells`` are the grid cells the footprint meets.
"""
from __future__ import annotations

import math
import time
import warnings
from dataclasses import dataclass, field

import cv2
import numpy as np

from kernel.wire import object_entry, objects_claim
from models.geometry import Shape
from models.grid import Grid, format_mask
from perception_adapters.geometry.stereo_geometry import StereoPose

ADAPTER_NAME = "stereo-seed000"


# --- 1. disparity ------------------------------------------------------------------------------------------------

@dataclass(frozen=True)
class MatcherSettings:
    """OpenCV matcher settings. The defaults were chosen on the Middlebury motorcycle pair (docs/perception-stereo.md):
    SGBM 3-way, block 3, P1 = 8 b^2, P2 = 32 b^2, left-right check 1 px, uniqueness 10 %, speckle filter."""

    algorithm: str = "sgbm"           # "sgbm" or "bm"
    num_disparities: int = 64         # multiple of 16
    min_disparity: int = 0
    block_size: int = 3
    uniqueness_ratio: int = 10
    speckle_window: int = 100
    speckle_range: int = 2
    disp12_max_diff: int = 1
    mode: str = "3way"                # sgbm: "sgbm", "3way", "hh"
    min_texture: float = 0.5          # grey-level std in a 5x5 window below which a pixel is invalid (a flat
                                      # patch gives SGBM "valid" disparities: 80 % of a constant frame)

    def __post_init__(self) -> None:
        if self.algorithm not in ("sgbm", "bm"):
            raise ValueError(f"matcher algorithm must be 'sgbm' or 'bm', not {self.algorithm!r}")
        if self.num_disparities <= 0 or self.num_disparities % 16:
            raise ValueError("num_disparities must be a positive multiple of 16")
        if self.block_size < 1 or self.block_size % 2 == 0:
            raise ValueError("block_size must be odd and >= 1")
        if self.algorithm == "bm" and self.block_size < 5:
            raise ValueError("StereoBM needs block_size >= 5")
        if self.mode not in ("sgbm", "3way", "hh"):
            raise ValueError(f"sgbm mode must be 'sgbm', '3way' or 'hh', not {self.mode!r}")

    def create(self):
        if self.algorithm == "bm":
            matcher = cv2.StereoBM_create(self.num_disparities, self.block_size)
            matcher.setMinDisparity(self.min_disparity)
            matcher.setUniquenessRatio(self.uniqueness_ratio)
            matcher.setSpeckleWindowSize(self.speckle_window)
            matcher.setSpeckleRange(self.speckle_range)
            matcher.setDisp12MaxDiff(self.disp12_max_diff)
            return matcher
        modes = {"sgbm": cv2.STEREO_SGBM_MODE_SGBM, "3way": cv2.STEREO_SGBM_MODE_SGBM_3WAY,
                 "hh": cv2.STEREO_SGBM_MODE_HH}
        area = self.block_size * self.block_size
        return cv2.StereoSGBM_create(self.min_disparity, self.num_disparities, self.block_size, P1=8 * area,
                                     P2=32 * area, disp12MaxDiff=self.disp12_max_diff,
                                     uniquenessRatio=self.uniqueness_ratio, speckleWindowSize=self.speckle_window,
                                     speckleRange=self.speckle_range, mode=modes[self.mode])


OPENCV_DEFAULT_SGBM = MatcherSettings(block_size=5, uniqueness_ratio=10, speckle_window=0, speckle_range=0,
                                      disp12_max_diff=-1, mode="sgbm", min_texture=0.0)


def as_grey(image: np.ndarray, name: str) -> np.ndarray:
    """A frame as a 2-D uint8 grey image; ValueError naming the frame and what is wrong with it."""
    if not isinstance(image, np.ndarray):
        raise ValueError(f"{name} frame must be a numpy array, got {type(image).__name__}")
    if image.dtype != np.uint8:
        raise ValueError(f"{name} frame must be uint8, got {image.dtype}")
    if image.ndim == 3 and image.shape[2] == 3:
        return cv2.cvtColor(image, cv2.COLOR_RGB2GRAY)
    if image.ndim != 2:
        raise ValueError(f"{name} frame must be H x W or H x W x 3, got shape {image.shape}")
    if min(image.shape) < 8:
        raise ValueError(f"{name} frame is too small: {image.shape}")
    return image


def texture_mask(grey: np.ndarray, min_std: float, window: int = 5) -> np.ndarray:
    """Pixels whose local grey-level standard deviation reaches ``min_std`` (a flat patch cannot be matched)."""
    if min_std <= 0:
        return np.ones(grey.shape, dtype=bool)
    g = grey.astype(np.float32)
    mean = cv2.boxFilter(g, -1, (window, window))
    mean_sq = cv2.boxFilter(g * g, -1, (window, window))
    return (mean_sq - mean * mean) >= min_std * min_std


def compute_disparity(left: np.ndarray, right: np.ndarray, settings: MatcherSettings = MatcherSettings()) -> np.ndarray:
    """Left-image disparity in pixels (float32), NaN where the matcher found none or the texture is too weak."""
    left_g, right_g = as_grey(left, "left"), as_grey(right, "right")
    if left_g.shape != right_g.shape:
        raise ValueError(f"left and right frames differ in size: {left_g.shape} vs {right_g.shape}")
    raw = settings.create().compute(left_g, right_g).astype(np.float32) / 16.0
    disparity = np.where(raw >= settings.min_disparity, raw, np.nan).astype(np.float32)
    disparity[~texture_mask(left_g, settings.min_texture)] = np.nan
    return disparity


@dataclass(frozen=True)
class DisparityScore:
    valid_share: float       # estimated pixels among the pixels that have ground truth
    median_error_px: float   # over valid estimated pixels
    bad_share: float         # share of valid estimated pixels off by more than ``bad_px``
    bad_px: float
    pixels: int              # pixels with ground truth


def score_disparity(estimate: np.ndarray, truth: np.ndarray, bad_px: float = 2.0,
                    rows: np.ndarray | None = None) -> DisparityScore:
    """Middlebury-style scores of an estimate against ground truth (NaN = no truth / no estimate)."""
    if estimate.shape != truth.shape:
        raise ValueError(f"estimate {estimate.shape} and truth {truth.shape} differ in shape")
    if rows is not None:
        estimate, truth = estimate[rows], truth[rows]
    has_truth = np.isfinite(truth)
    valid = has_truth & np.isfinite(estimate)
    errors = np.abs(estimate[valid].astype(np.float64) - truth[valid])
    n = int(has_truth.sum())
    if n == 0:
        raise ValueError("no ground-truth pixels to score against")
    median = float(np.median(errors)) if errors.size else math.nan
    bad = float((errors > bad_px).mean()) if errors.size else math.nan
    return DisparityScore(float(valid.sum()) / n, median, bad, bad_px, n)


# --- the camera and its fixed floor geometry ---------------------------------------------------------------------

@dataclass(frozen=True)
class StereoCamera:
    """A calibrated, rectified head: focal length (px), baseline (m), left principal point, image size, pose of the
    baseline midpoint in the cell frame, and ``doffs`` (right minus left principal-point column, px)."""

    focal_px: float
    baseline_m: float
    width: int
    height: int
    pose: StereoPose
    cx: float | None = None
    cy: float | None = None
    doffs: float = 0.0

    def __post_init__(self) -> None:
        for name in ("focal_px", "baseline_m"):
            value = getattr(self, name)
            if not (math.isfinite(value) and value > 0):
                raise ValueError(f"{name} must be a finite number > 0, got {value!r}")
        if self.width < 8 or self.height < 8:
            raise ValueError("image size must be at least 8 x 8")

    @property
    def principal_point(self) -> tuple[float, float]:
        cx = (self.width - 1) / 2 if self.cx is None else self.cx
        cy = (self.height - 1) / 2 if self.cy is None else self.cy
        return cx, cy

    @property
    def rotation(self) -> np.ndarray:
        return np.array(self.pose.rotation, dtype=np.float64)

    @property
    def left_center(self) -> np.ndarray:
        return np.array(self.pose.position, dtype=np.float64) - self.rotation[:, 0] * self.baseline_m / 2


def points_from_disparity(camera: StereoCamera, disparity: np.ndarray, us: np.ndarray,
                          vs: np.ndarray) -> np.ndarray:
    """Seed 000 eq. 4-7 for left pixels (us, vs) with disparities d (+ doffs), in the cell frame, shape (N, 3)."""
    cx, cy = camera.principal_point
    d = disparity.astype(np.float64) + camera.doffs                       # eq. 7 in principal-point coordinates
    x_left = us - cx
    x_right = x_left - d
    y = vs - cy
    head = np.stack([camera.baseline_m * (x_left + x_right) / (2 * d),   # eq. 4
                     camera.baseline_m * (2 * y) / (2 * d),              # eq. 5 (y_l = y_r after rectification)
                     camera.baseline_m * camera.focal_px / d], axis=-1)  # eq. 6
    return head @ camera.rotation.T + np.array(camera.pose.position)


@dataclass
class FloorView:
    """What the left camera would see of a bare floor z = 0: per pixel the floor point and disparity and grid cell;
    per grid cell whether it lies wholly in the image and how many pixels look at it."""

    floor_points: np.ndarray      # (H, W, 2) x, y of the floor point on each left pixel's ray (NaN: never meets it)
    floor_disparity: np.ndarray   # (H, W) disparity of that floor point (NaN: none)
    pixel_cell: np.ndarray        # (H, W) grid cell index of the floor point, -1 outside the grid / none
    cell_in_view: np.ndarray      # (ncells,) bool: the cell's four corners project into the image, in front
    cell_pixels: np.ndarray       # (ncells,) int: left pixels whose floor point lies in the cell


def floor_view(camera: StereoCamera, grid: Grid) -> FloorView:
    cx, cy = camera.principal_point
    u, v = np.meshgrid(np.arange(camera.width, dtype=np.float64), np.arange(camera.height, dtype=np.float64))
    rays = np.stack([(u - cx) / camera.focal_px, (v - cy) / camera.focal_px, np.ones_like(u)], -1) @ camera.rotation.T
    origin = camera.left_center
    with np.errstate(divide="ignore", invalid="ignore"):
        t = np.where(rays[..., 2] < -1e-12, -origin[2] / rays[..., 2], np.nan)   # t = head-frame Z of the hit
    t[~(t > 0)] = np.nan
    floor_xy = origin[:2] + t[..., None] * rays[..., :2]
    floor_disparity = camera.focal_px * camera.baseline_m / t - camera.doffs
    cols = np.floor((floor_xy[..., 0] - grid.xmin) / grid.res)
    rows = np.floor((floor_xy[..., 1] - grid.ymin) / grid.res)
    inside = np.isfinite(t) & (cols >= 0) & (cols < grid.ncols) & (rows >= 0) & (rows < grid.nrows)
    pixel_cell = np.where(inside, np.nan_to_num(rows) * grid.ncols + np.nan_to_num(cols), -1).astype(np.int64)
    cell_pixels = np.bincount(pixel_cell[inside], minlength=grid.ncells)
    return FloorView(floor_xy, floor_disparity.astype(np.float32), pixel_cell, _cells_in_view(camera, grid),
                     cell_pixels)


def _cells_in_view(camera: StereoCamera, grid: Grid) -> np.ndarray:
    """A cell is wholly in view when its four floor corners project into the left image in front of the camera (the
    floor-to-image map is a projective map of a convex cell, so the whole square is then inside too)."""
    xs = grid.xmin + np.arange(grid.ncols + 1) * grid.res
    ys = grid.ymin + np.arange(grid.nrows + 1) * grid.res
    gx, gy = np.meshgrid(xs, ys)
    corners = np.stack([gx, gy, np.zeros_like(gx)], -1) - camera.left_center
    head = corners @ camera.rotation                      # cell -> head axes (R^T p, row-vector form)
    cx, cy = camera.principal_point
    with np.errstate(divide="ignore", invalid="ignore"):
        u = camera.focal_px * head[..., 0] / head[..., 2] + cx
        v = camera.focal_px * head[..., 1] / head[..., 2] + cy
    ok = (head[..., 2] > 1e-6) & (u >= 0) & (u <= camera.width - 1) & (v >= 0) & (v <= camera.height - 1)
    in_view = ok[:-1, :-1] & ok[:-1, 1:] & ok[1:, :-1] & ok[1:, 1:]
    return in_view.reshape(-1)


def mask_from_cells(flags: np.ndarray) -> int:
    """Boolean per-cell array -> bitset int (bit i = cell i)."""
    packed = np.packbits(flags.astype(np.uint8), bitorder="little")
    return int.from_bytes(packed.tobytes(), "little")


# --- 3. segmentation (§3.2) ----------------------------------------------------------------------------------------

def region_expanding(disparity: np.ndarray, candidates: np.ndarray, step_px: float) -> tuple[np.ndarray, int]:
    """Seed 000 §3.2 region-expanding step: 4-neighbour candidate pixels whose disparities differ by less than
    ``step_px`` belong to one region. Returns (labels with 0 = none, number of regions).

    Exact connected components of that neighbour graph: pixel (r, c) goes to (2r, 2c) of a doubled image and each
    joining edge sets the pixel between its two ends, so OpenCV's 4-connected labelling of the doubled image is the
    graph's components."""
    h, w = disparity.shape
    ok = candidates & np.isfinite(disparity)
    doubled = np.zeros((2 * h - 1, 2 * w - 1), dtype=np.uint8)
    doubled[::2, ::2] = ok
    with np.errstate(invalid="ignore"):
        join_h = ok[:, :-1] & ok[:, 1:] & (np.abs(disparity[:, :-1] - disparity[:, 1:]) < step_px)
        join_v = ok[:-1, :] & ok[1:, :] & (np.abs(disparity[:-1, :] - disparity[1:, :]) < step_px)
    doubled[::2, 1::2] = join_h
    doubled[1::2, ::2] = join_v
    count, labels = cv2.connectedComponents(doubled, connectivity=4)
    return labels[::2, ::2].astype(np.int32), count - 1


def convex_pieces(mask: np.ndarray, min_defect_px: float = 4.0, relative_defect: float = 0.15,
                  max_depth: int = 4) -> list[np.ndarray]:
    """Seed 000 §3.2 convex decomposition: while a region's outline has a concavity deeper than
    max(min_defect_px, relative_defect x sqrt(area)), cut the region across it (between its two deepest concavities,
    or from the deepest one across the region) and recurse into the pieces. Returns boolean masks whose union is
    ``mask``."""
    mask = mask.astype(bool)
    cut = _concavity_cut(mask, min_defect_px, relative_defect)
    if max_depth <= 0 or cut is None:
        return [mask]
    count, labels = cv2.connectedComponents((mask & ~cut).astype(np.uint8), connectivity=4)
    if count <= 2:
        return [mask]
    labels = _absorb(labels, mask)
    pieces: list[np.ndarray] = []
    for k in range(1, count):
        piece = labels == k
        if piece.any():
            pieces.extend(convex_pieces(piece, min_defect_px, relative_defect, max_depth - 1))
    return pieces


def _concavity_cut(mask: np.ndarray, min_defect_px: float, relative_defect: float) -> np.ndarray | None:
    contours, _ = cv2.findContours(mask.astype(np.uint8), cv2.RETR_EXTERNAL, cv2.CHAIN_APPROX_NONE)
    if not contours:
        return None
    contour = max(contours, key=cv2.contourArea)
    if len(contour) < 5:
        return None
    hull = cv2.convexHull(contour, returnPoints=False)
    try:
        defects = cv2.convexityDefects(contour, np.sort(hull, axis=0))
    except cv2.error:
        return None
    if defects is None:
        return None
    threshold = max(min_defect_px, relative_defect * math.sqrt(float(mask.sum())))
    deep = sorted((d for d in defects[:, 0] if d[3] / 256.0 >= threshold), key=lambda d: -d[3])
    if not deep:
        return None
    cut = np.zeros(mask.shape, dtype=np.uint8)
    p = tuple(int(v) for v in contour[deep[0][2], 0])
    if len(deep) >= 2:
        q = tuple(int(v) for v in contour[deep[1][2], 0])
    else:
        a, b = contour[deep[0][0], 0].astype(float), contour[deep[0][1], 0].astype(float)
        chord = b - a
        inward = np.array([chord[1], -chord[0]])
        inward /= max(np.linalg.norm(inward), 1e-9)
        mid = (a + b) / 2
        if np.dot(np.array(p, float) - mid, inward) < 0:
            inward = -inward
        reach = 2.0 * math.hypot(*mask.shape)
        q = tuple(int(round(v)) for v in np.array(p, float) + inward * reach)
    cv2.line(cut, p, q, 1, thickness=2)
    return cut.astype(bool) & mask


def _absorb(labels: np.ndarray, mask: np.ndarray) -> np.ndarray:
    """Give the pixels a cut removed (in ``mask`` but unlabelled) the label of a neighbouring piece."""
    labels = labels.astype(np.int32)
    kernel = np.ones((3, 3), np.uint8)
    for _ in range(6):
        missing = mask & (labels == 0)
        if not missing.any():
            break
        grown = cv2.dilate(labels.astype(np.float32), kernel).astype(np.int32)
        labels[missing] = grown[missing]
    return labels


# --- 4. 3D measurement (§3.3) ----------------------------------------------------------------------------------------

@dataclass(frozen=True)
class StereoObject:
    """One segmented region measured in 3D (seed 000 §3.3, Table 2), cell frame, metres."""

    gravity: tuple[float, float, float]   # 3D point of the pixel at the region's 2D centre of gravity
    depth_dx: float                        # max x - min x over the boundary pixels
    width_dy: float                        # max y - min y over the boundary pixels
    height: float                          # h above the floor: the region's top (98th percentile of point heights)
    pixels: int
    footprint: tuple[tuple[float, float], ...]   # convex, clipped to the floor area; visible points + shadow
    cells: int = 0


def measure_region(camera: StereoCamera, disparity: np.ndarray, region: np.ndarray, view: FloorView,
                   grid: Grid, max_points: int) -> StereoObject | None:
    vs, us = np.nonzero(region)
    points = points_from_disparity(camera, disparity[vs, us], us.astype(float), vs.astype(float))
    center = np.array([us.mean(), vs.mean()])
    nearest = int(np.argmin((us - center[0]) ** 2 + (vs - center[1]) ** 2))
    boundary = region & ~cv2.erode(region.astype(np.uint8), np.ones((3, 3), np.uint8)).astype(bool)
    bvs, bus = np.nonzero(boundary)
    bpoints = points_from_disparity(camera, disparity[bvs, bus], bus.astype(float), bvs.astype(float))
    shadow = view.floor_points[vs, us]
    shadow = shadow[np.all(np.isfinite(shadow), axis=1)]
    footprint = bounded_footprint(np.vstack([points[:, :2], shadow]), grid, max_points)
    if footprint is None:
        return None
    return StereoObject(gravity=tuple(float(v) for v in points[nearest]),
                        depth_dx=float(np.ptp(bpoints[:, 0])), width_dy=float(np.ptp(bpoints[:, 1])),
                        height=float(np.percentile(points[:, 2], 98)), pixels=int(us.size), footprint=footprint)


def bounded_footprint(xy: np.ndarray, grid: Grid, max_points: int) -> tuple[tuple[float, float], ...] | None:
    """Convex hull of floor points, with no more than ``max_points`` vertices (else its minimum-area enclosing
    rectangle, which contains it), clipped to the floor area; None when nothing is left inside it."""
    hull = cv2.convexHull(xy.astype(np.float32)).reshape(-1, 2).astype(np.float64)
    if len(hull) > max_points:
        hull = cv2.boxPoints(cv2.minAreaRect(xy.astype(np.float32))).astype(np.float64)
        hull = _grow(hull, 1e-4)   # float32 rounding must not shave the rectangle
    clipped = clip_to_rect(hull, grid.xmin, grid.ymin, grid.xmax, grid.ymax)
    if len(clipped) == 0:
        return None
    return tuple((float(x), float(y)) for x, y in clipped)


def _grow(polygon: np.ndarray, margin: float) -> np.ndarray:
    center = polygon.mean(axis=0)
    direction = polygon - center
    norms = np.maximum(np.linalg.norm(direction, axis=1, keepdims=True), 1e-12)
    return polygon + direction / norms * margin


def clip_to_rect(polygon: np.ndarray, x0: float, y0: float, x1: float, y1: float) -> np.ndarray:
    """Sutherland-Hodgman clipping of a convex polygon (or point / segment) to a rectangle."""
    points = [tuple(p) for p in polygon]
    for axis, bound, keep_above in ((0, x0, True), (0, x1, False), (1, y0, True), (1, y1, False)):
        inside = (lambda p: p[axis] >= bound) if keep_above else (lambda p: p[axis] <= bound)
        result = []
        for k, current in enumerate(points):
            previous = points[k - 1]
            if inside(current):
                if not inside(previous):
                    result.append(_cross_at(previous, current, axis, bound))
                result.append(current)
            elif inside(previous):
                result.append(_cross_at(previous, current, axis, bound))
        points = result
        if not points:
            break
    return np.array(points, dtype=np.float64).reshape(-1, 2)


def _cross_at(a, b, axis: int, bound: float):
    t = (bound - a[axis]) / (b[axis] - a[axis])
    p = [a[0] + t * (b[0] - a[0]), a[1] + t * (b[1] - a[1])]
    p[axis] = bound
    return tuple(p)


# --- 5. the monitor --------------------------------------------------------------------------------------------------

@dataclass
class StereoFrameResult:
    claim: dict
    objects: list[StereoObject]
    coverage: int
    disparity: np.ndarray
    processing_ns: int
    unexplained_pixels: int          # changed pixels in regions too small to report (they spoil their cells)


@dataclass
class StereoMonitor:
    """Seed 000 §3.4's stereo node for one head: reference disparity of the empty scene, then one claim per pair."""

    camera: StereoCamera
    grid: Grid
    source: str
    matcher: MatcherSettings = field(default_factory=MatcherSettings)
    epoch: int = 0
    change_px: float = 1.0            # nearer than the reference by more than this: changed (§3.4)
    floor_tolerance_px: float = 1.0   # |d - floor disparity| within this: the pixel sees the bare floor
    region_step_px: float = 1.0       # region expanding threshold (§3.2)
    min_region_pixels: int = 30       # smaller changed regions are not reported, and spoil their cells
    min_pixels_per_cell: int = 4      # a grid cell needs this many pixels on it to count as observed
    footprint_margin_m: float = 0.1   # radius added to every footprint (disparity error, pixel size)
    max_footprint_points: int = 16
    reference: np.ndarray | None = None
    view: FloorView = field(init=False)

    def __post_init__(self) -> None:
        if self.change_px <= 0 or self.floor_tolerance_px <= 0 or self.region_step_px <= 0:
            raise ValueError("change_px, floor_tolerance_px and region_step_px must be > 0")
        if self.min_pixels_per_cell < 1 or self.min_region_pixels < 1:
            raise ValueError("min_pixels_per_cell and min_region_pixels must be >= 1")
        self.view = floor_view(self.camera, self.grid)

    def capture_reference(self, pairs) -> np.ndarray:
        """§3.4: the reference disparity of the empty scene, the per-pixel median over ``pairs`` (NaN where the
        matcher found no disparity in half of them or more)."""
        disparities = [self._disparity(left, right) for left, right in pairs]
        if not disparities:
            raise ValueError("capture_reference needs at least one pair")
        stack = np.stack(disparities)
        valid = np.isfinite(stack).sum(axis=0) * 2 > stack.shape[0]
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", RuntimeWarning)             # all-NaN pixels stay NaN
            median = np.nanmedian(stack, axis=0)
        self.reference = np.where(valid, median, np.nan).astype(np.float32)
        return self.reference

    def _disparity(self, left: np.ndarray, right: np.ndarray) -> np.ndarray:
        for name, frame in (("left", left), ("right", right)):
            if not isinstance(frame, np.ndarray) or frame.shape[:2] != (self.camera.height, self.camera.width):
                shape = getattr(frame, "shape", None)
                raise ValueError(f"{name} frame must be {self.camera.height} x {self.camera.width} pixels, got {shape}")
        return compute_disparity(left, right, self.matcher)

    def process(self, left: np.ndarray, right: np.ndarray, t_ns: int, seq: int) -> StereoFrameResult:
        start = time.perf_counter_ns()
        disparity = self._disparity(left, right)
        reference = self.reference if self.reference is not None else self.view.floor_disparity
        if reference.shape != disparity.shape:
            raise ValueError(f"reference disparity {reference.shape} does not match the frames {disparity.shape}")
        objects, object_pixels, unexplained = self._objects(disparity, reference)
        coverage = self._coverage(disparity, reference, object_pixels, unexplained)
        for obj in objects:
            coverage |= obj.cells
        processing_ns = time.perf_counter_ns() - start
        entries = [object_entry(f"stereo-{k}", obj.footprint, "unknown", radius=self.footprint_margin_m,
                                cells=format_mask(obj.cells)) for k, obj in enumerate(objects)]
        claim = objects_claim(self.source, self.epoch, seq, t_ns, format_mask(coverage), entries,
                              meta={"processing_ns": int(processing_ns), "adapter": ADAPTER_NAME, "frame": int(seq)})
        return StereoFrameResult(claim, objects, coverage, disparity, int(processing_ns), int(unexplained.sum()))

    def _objects(self, disparity: np.ndarray, reference: np.ndarray):
        with np.errstate(invalid="ignore"):
            changed = np.isfinite(disparity) & np.isfinite(reference) & (disparity > reference + self.change_px)
        labels, count = region_expanding(disparity, changed, self.region_step_px)
        objects: list[StereoObject] = []
        object_pixels = np.zeros(disparity.shape, dtype=bool)
        unexplained = np.zeros(disparity.shape, dtype=bool)
        if count:
            sizes = np.bincount(labels.ravel(), minlength=count + 1)
            for k in range(1, count + 1):
                region = labels == k
                if sizes[k] < self.min_region_pixels:
                    unexplained |= region
                    continue
                for piece in convex_pieces(region):
                    obj = measure_region(self.camera, disparity, piece, self.view, self.grid,
                                         self.max_footprint_points)
                    if obj is None:             # wholly outside the floor area
                        unexplained |= piece
                        continue
                    shape = Shape.hull(obj.footprint, self.footprint_margin_m)
                    objects.append(_with_cells(obj, self.grid.mask_of(shape)))
                    object_pixels |= piece
        return objects, object_pixels, unexplained

    def _coverage(self, disparity: np.ndarray, reference: np.ndarray, object_pixels: np.ndarray,
                  unexplained: np.ndarray) -> int:
        view = self.view
        with np.errstate(invalid="ignore"):
            floor_seen = (np.abs(disparity - reference) <= self.change_px) & \
                         (np.abs(disparity - view.floor_disparity) <= self.floor_tolerance_px)
        explained = (floor_seen | object_pixels) & ~unexplained
        spoilers = (~explained) & (view.pixel_cell >= 0)
        spoiled = np.bincount(view.pixel_cell[spoilers], minlength=self.grid.ncells) > 0
        observed = view.cell_in_view & (view.cell_pixels >= self.min_pixels_per_cell) & ~spoiled
        return mask_from_cells(observed)


def _with_cells(obj: StereoObject, cells: int) -> StereoObject:
    return StereoObject(obj.gravity, obj.depth_dx, obj.width_dy, obj.height, obj.pixels, obj.footprint, cells)
