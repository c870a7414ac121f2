"""Keypoint depth fusion (seed 002 §3.2, §5) -> human-evidence objects; virtual zones stay kernel configuration.

Input per frame: 2D keypoints of each person in the left and right rectified images (from any pose model; none is
bundled) and a depth map registered to the left image. Per keypoint (seed 002 §5 "Depth Calculation"):

* a left/right pair is accepted for triangulation only within 10 px of the epipolar line (|y_l - y_r| <= 10);
* d_tri = f b / disparity (seed 000 eq. 6), d_map = mean of the measured depths in the 5 x 5 window;
* w_tri = min(1, disparity / 30) (eq. 1), w_depth = 1 - w_tri (eq. 2), D_final = d_tri w_tri + d_map w_depth
  (eq. 3); with only one of the two, that one.

Post-processing (seed 002 §5): Z-score outlier removal (2.5) over the person's keypoint depths in the frame; per
keypoint a 7-frame temporal median; a stationary lock after 5 consecutive stable windows (position = 0.98 last
stable + 0.02 current); otherwise exponential smoothing with alpha in [0.80, 0.90] (alpha is the weight of the new
value: s = alpha x + (1 - alpha) s_prev).

What reaches the kernel, and why it is conservative
---------------------------------------------------
A lagging filter must never hide an approach. Each object's footprint is the hull of the filtered keypoint floor
positions *and* the raw (this frame's fused) ones whenever the raw one is nearer to the configured hazard than the
filtered one (always, when no hazard is configured), dilated by the body margin plus ``sigma_k`` standard deviations
of the depth error. The filters can therefore only add area, never withhold the current measurement in the
direction of the hazard; they remove detector glitches that jump *away* from it, and the Z-score drops single
keypoints that disagree with the rest of the body from the filters (one within ``reach_m`` of the body and nearer to
the hazard still counts: it may be a hand reaching out). A person the detector loses keeps being reported for
``coast_frames`` frames with a radius growing at ``max_speed_mps``; a person seen in 2D with no depth at all is
reported as the whole stretch of its viewing rays from ``min_range_m`` to ``max_range_m``. Every object has class
"human" and human_evidence true. Depth read from inpainted pixels is not used unless ``use_inpainted_depth``.

Coverage: the floor cells where this adapter would have detected a person: all four corners of the cell, on the
floor and at ``person_height_m``, project into the image; the cell lies within the detection range; and at each
floor corner the measured depth reaches the floor (or the view ends on a reported person). Unmeasured depth (holes,
outliers, inpainted pixels) removes the cells behind it.
"""
from __future__ import annotations

import time
from collections import deque
from dataclasses import dataclass, field
from typing import Sequence

import numpy as np

from kernel.wire import object_entry, objects_claim
from models.geometry import Shape, point_distance
from models.grid import Grid, format_mask
from perception_adapters.geometry.omni_geometry import clip_convex, convex_hull, minkowski_octagon
from perception_adapters.geometry.stereo_geometry import StereoPose
from perception_adapters.depth_repair import RepairedDepth

ADAPTER_NAME = "keypoint-fusion/seed002-5"


# ---------------------------------------------------------------------------------------------------------------
# configuration


@dataclass(frozen=True)
class StereoRig:
    focal_px: float
    cx: float
    cy: float
    baseline_m: float
    width: int
    height: int
    pose: StereoPose
    disparity_sigma_px: float = 0.5      # keypoint correspondence noise, for the triangulation error
    depth_map_rel_sigma: float = 0.02    # relative error of the depth map

    def __post_init__(self) -> None:
        if not (self.focal_px > 0 and self.baseline_m > 0 and self.width > 0 and self.height > 0):
            raise ValueError("stereo rig needs focal_px, baseline_m, width and height > 0")
        if self.disparity_sigma_px <= 0 or self.depth_map_rel_sigma <= 0:
            raise ValueError("stereo rig error model needs positive sigmas")


@dataclass(frozen=True)
class FusionSettings:
    epipolar_tolerance_px: float = 10.0     # seed 002 §5
    disparity_threshold_px: float = 30.0    # seed 002 eq. 1
    depth_window: int = 5                   # seed 002 §5: 5 x 5 mean around the keypoint
    zscore: float = 2.5                     # seed 002 §5
    median_frames: int = 7                  # seed 002 §5
    stationary_windows: int = 5             # seed 002 §5
    stationary_tolerance_m: float = 0.03    # a window is stable when its depths span at most this
    locked_previous_weight: float = 0.98    # seed 002 §5: 0.98 last stable + 0.02 current
    alpha: float = 0.85                     # seed 002 §5: in [0.80, 0.90], weight of the new value
    min_range_m: float = 0.5
    max_range_m: float = 8.0
    body_margin_m: float = 0.15             # body surface around the skeleton
    sigma_k: float = 3.0
    max_speed_mps: float = 2.0              # ISO 13855 K for coasting a lost person
    coast_frames: int = 7
    reach_m: float = 0.8                    # a Z-score outlier farther than this from the body is a glitch
    person_height_m: float = 1.8
    floor_tolerance_m: float = 0.10         # measured depth may fall this short of the floor and still reach it
    hazard: tuple[tuple[float, float], ...] | None = None
    use_inpainted_depth: bool = False

    def __post_init__(self) -> None:
        if not 0.80 <= self.alpha <= 0.90:
            raise ValueError(f"alpha must be in [0.80, 0.90] (seed 002 §5), got {self.alpha}")
        if self.depth_window < 1 or self.depth_window % 2 == 0:
            raise ValueError("depth_window must be an odd integer >= 1")
        if self.median_frames < 1 or self.stationary_windows < 1 or self.coast_frames < 0:
            raise ValueError("median_frames and stationary_windows must be >= 1, coast_frames >= 0")
        if not (self.epipolar_tolerance_px >= 0 and self.disparity_threshold_px > 0 and self.zscore > 0):
            raise ValueError("epipolar tolerance >= 0, disparity threshold > 0 and zscore > 0 are required")
        if not 0 < self.min_range_m < self.max_range_m:
            raise ValueError("range must satisfy 0 < min_range_m < max_range_m")
        if not 0 < self.locked_previous_weight < 1:
            raise ValueError("locked_previous_weight must be in (0, 1)")
        if self.hazard is not None and not self.hazard:
            raise ValueError("hazard must be None or at least one point")


# ---------------------------------------------------------------------------------------------------------------
# per keypoint depth (seed 002 §5 eq. 1-3)


def triangulation_weight(disparity_px: float, threshold_px: float = 30.0) -> float:
    """Seed 002 eq. 1: w_tri = min(1, disparity / disparity_threshold)."""
    return min(1.0, disparity_px / threshold_px)


def fuse_depth(d_tri: float | None, d_map: float | None, disparity_px: float | None,
               threshold_px: float = 30.0) -> tuple[float | None, float]:
    """Seed 002 eq. 1-3: (D_final, w_tri); with only one estimate, that one (w_tri 1 or 0); (None, 0) with none."""
    if d_tri is not None and d_map is not None:
        w_tri = triangulation_weight(disparity_px, threshold_px)     # eq. 1
        w_depth = 1.0 - w_tri                                        # eq. 2
        return d_tri * w_tri + d_map * w_depth, w_tri                # eq. 3
    if d_tri is not None:
        return d_tri, 1.0
    if d_map is not None:
        return d_map, 0.0
    return None, 0.0


def window_mean(depth: np.ndarray, usable: np.ndarray, x: float, y: float, size: int) -> float | None:
    """Seed 002 §5: mean depth of the usable pixels in the size x size window around pixel (x, y)."""
    col, row = int(round(x)), int(round(y))
    half = size // 2
    r0, r1 = max(row - half, 0), min(row + half + 1, depth.shape[0])
    c0, c1 = max(col - half, 0), min(col + half + 1, depth.shape[1])
    if r0 >= r1 or c0 >= c1:
        return None
    values = depth[r0:r1, c0:c1][usable[r0:r1, c0:c1]]
    return float(values.mean()) if values.size else None


def zscore_keep(depths: Sequence[float], threshold: float) -> list[bool]:
    """Seed 002 §5 outlier removal: keep values with |x - mean| / std <= threshold (all kept below 3 values)."""
    values = np.asarray(depths, dtype=np.float64)
    if len(values) < 3:
        return [True] * len(values)
    std = values.std()
    if std == 0:
        return [True] * len(values)
    return [bool(z <= threshold) for z in np.abs(values - values.mean()) / std]


# ---------------------------------------------------------------------------------------------------------------
# temporal filter of one keypoint's depth (seed 002 §5 "Smoothing")


@dataclass
class DepthFilter:
    settings: FusionSettings
    history: deque = field(default_factory=deque)
    output: float | None = None
    stable_windows: int = 0
    locked: bool = False

    def update(self, depth: float) -> float:
        s = self.settings
        self.history.append(depth)
        while len(self.history) > s.median_frames:
            self.history.popleft()
        median = float(np.median(self.history))                               # 7-frame temporal median
        full = len(self.history) == s.median_frames
        stable = full and max(self.history) - min(self.history) <= s.stationary_tolerance_m
        self.stable_windows = self.stable_windows + 1 if stable else 0
        self.locked = self.stable_windows >= s.stationary_windows              # lock after 5 stable windows
        if self.output is None:
            self.output = median
        elif self.locked:
            w = s.locked_previous_weight                                       # 0.98 last stable + 0.02 current
            self.output = w * self.output + (1 - w) * median
        else:
            self.output = s.alpha * median + (1 - s.alpha) * self.output      # exponential smoothing
        return self.output


def filter_delay_frames(settings: FusionSettings) -> dict[str, float]:
    """Lag each filter adds for a target moving at constant speed, in frames (steady state).

    Median of the last N samples of a ramp: (N - 1) / 2. Exponential smoothing with weight alpha on the new value:
    (1 - alpha) / alpha. The stationary lock only engages when the target is still (its lag on a ramp would be
    w / (1 - w) = 49 frames, which is why it must release on the first unstable window).
    """
    median = (settings.median_frames - 1) / 2
    smoothing = (1 - settings.alpha) / settings.alpha
    lock = settings.locked_previous_weight / (1 - settings.locked_previous_weight)
    return {"median": median, "exponential": smoothing, "median+exponential": median + smoothing,
            "stationary_lock_if_engaged": lock}


# ---------------------------------------------------------------------------------------------------------------
# the adapter


@dataclass(frozen=True)
class PersonKeypoints:
    """One person's keypoints from the pose model: (K, 2) pixel arrays, NaN rows for undetected keypoints."""

    person_id: str
    left: np.ndarray
    right: np.ndarray | None = None


@dataclass(frozen=True)
class KeypointMeasurement:
    index: int
    pixel: tuple[float, float]
    depth: float
    sigma: float
    w_tri: float
    outlier: bool = False      # dropped by the Z-score test


@dataclass
class _Track:
    filters: dict = field(default_factory=dict)
    last_points: list = field(default_factory=list)
    last_radius: float = 0.0
    last_seen_ns: int = 0
    missed: int = 0


@dataclass
class KeypointFusionAdapter:
    source: str
    grid: Grid
    rig: StereoRig
    settings: FusionSettings = field(default_factory=FusionSettings)
    epoch: int = 0
    _seq: int = field(default=0, init=False)
    _tracks: dict = field(default_factory=dict, init=False)
    _hazard: Shape | None = field(default=None, init=False)
    _cell_geometry: tuple | None = field(default=None, init=False)
    last_depths: dict = field(default_factory=dict, init=False)   # person -> {keypoint: (raw, filtered)} (diagnostics)

    def __post_init__(self) -> None:
        if self.settings.hazard is not None:
            self._hazard = Shape.hull(self.settings.hazard)

    # -- geometry helpers --------------------------------------------------------------------------------------

    def _cell_point(self, pixel: tuple[float, float], depth: float) -> tuple[float, float, float]:
        """Head frame at the baseline midpoint (seed 000 eq. 4-6): X = x_l Z / f - b / 2, Y = y Z / f."""
        r = self.rig
        x, y = pixel[0] - r.cx, pixel[1] - r.cy
        return r.pose.head_to_cell((x * depth / r.focal_px - r.baseline_m / 2, y * depth / r.focal_px, depth))

    def _inside_image(self, p: np.ndarray) -> bool:
        return bool(np.isfinite(p).all() and 0 <= p[0] <= self.rig.width - 1 and 0 <= p[1] <= self.rig.height - 1)

    # -- per keypoint ------------------------------------------------------------------------------------------

    def measure(self, person: PersonKeypoints, depth: np.ndarray, usable: np.ndarray) -> list[KeypointMeasurement]:
        """Seed 002 §5 eq. 1-3 for every keypoint of one person, then the Z-score outlier removal."""
        s, r = self.settings, self.rig
        out = []
        for j, left in enumerate(person.left):
            if not self._inside_image(left):
                continue
            d_tri = disparity = None
            if person.right is not None and j < len(person.right) and np.isfinite(person.right[j]).all():
                xr, yr = person.right[j]
                disp = float(left[0] - xr)
                if abs(float(left[1] - yr)) <= s.epipolar_tolerance_px and disp > 0:   # 10 px epipolar tolerance
                    disparity, d_tri = disp, r.focal_px * r.baseline_m / disp          # seed 000 eq. 6
            d_map = window_mean(depth, usable, float(left[0]), float(left[1]), s.depth_window)
            fused, w_tri = fuse_depth(d_tri, d_map, disparity, s.disparity_threshold_px)
            if fused is None or not s.min_range_m <= fused <= s.max_range_m:
                continue
            sigma_tri = fused * fused * r.disparity_sigma_px / (r.focal_px * r.baseline_m)
            sigma = w_tri * sigma_tri + (1 - w_tri) * r.depth_map_rel_sigma * fused
            out.append(KeypointMeasurement(j, (float(left[0]), float(left[1])), fused, sigma, w_tri))
        keep = zscore_keep([m.depth for m in out], s.zscore)
        return [m if k else KeypointMeasurement(m.index, m.pixel, m.depth, m.sigma, m.w_tri, True)
                for m, k in zip(out, keep)]

    # -- per person --------------------------------------------------------------------------------------------

    def _nearer_to_hazard(self, raw: tuple[float, float], filtered: tuple[float, float]) -> bool:
        if self._hazard is None:
            return True
        return point_distance(self._hazard, *raw) < point_distance(self._hazard, *filtered)

    def _person_extent(self, person: PersonKeypoints, measured: list[KeypointMeasurement], track: _Track):
        points, sigma = [], 0.0
        depths = self.last_depths.setdefault(person.person_id, {})
        depths.clear()
        kept = [m for m in measured if not m.outlier]
        body_depth = float(np.median([m.depth for m in kept]))
        for m in measured:
            if m.outlier:
                # Z-score outliers are dropped from the filters; one still within arm's reach of the body and
                # nearer to the hazard may be a hand reaching out, so it stays in the extent (never hidden)
                raw_xy = self._cell_point(m.pixel, m.depth)[:2]
                body_xy = self._cell_point(m.pixel, body_depth)[:2]
                if abs(m.depth - body_depth) <= self.settings.reach_m and self._nearer_to_hazard(raw_xy, body_xy):
                    points.append(raw_xy)
                    sigma = max(sigma, m.sigma)
                continue
            filt = track.filters.setdefault(m.index, DepthFilter(self.settings))
            filtered_depth = filt.update(m.depth)
            depths[m.index] = (m.depth, filtered_depth)
            raw_xy = self._cell_point(m.pixel, m.depth)[:2]
            filtered_xy = self._cell_point(m.pixel, filtered_depth)[:2]
            points.append(filtered_xy)
            if self._nearer_to_hazard(raw_xy, filtered_xy):
                points.append(raw_xy)
            sigma = max(sigma, m.sigma)
        return points, self.settings.body_margin_m + self.settings.sigma_k * sigma

    def _ray_extent(self, person: PersonKeypoints):
        """Seen in 2D, no depth anywhere: the whole stretch of the viewing rays within the detection range."""
        s = self.settings
        points = []
        for left in person.left:
            if self._inside_image(left):
                for depth in (s.min_range_m, s.max_range_m):
                    points.append(self._cell_point((float(left[0]), float(left[1])), depth)[:2])
        return points, s.body_margin_m

    # -- the snapshot ------------------------------------------------------------------------------------------

    def snapshot(self, persons: Sequence[PersonKeypoints], depth: np.ndarray | RepairedDepth, t_ns: int) -> dict:
        start = time.perf_counter_ns()
        depth_map, usable = self._depth_input(depth)
        self.last_depths = {}
        objects, person_boxes = [], []
        seen = set()
        for person in persons:
            self._check_person(person)
            if person.person_id in seen:
                raise ValueError(f"person id {person.person_id!r} appears twice in one frame")
            seen.add(person.person_id)
            track = self._tracks.setdefault(person.person_id, _Track())
            measured = self.measure(person, depth_map, usable)
            if any(not m.outlier for m in measured):
                points, radius = self._person_extent(person, measured, track)
            elif any(self._inside_image(p) for p in person.left):
                points, radius = self._ray_extent(person)
            else:
                continue
            track.last_points, track.last_radius, track.last_seen_ns, track.missed = points, radius, t_ns, 0
            objects.append((person.person_id, points, radius))
            person_boxes.append(self._pixel_box(person))
        objects += self._coasting(seen, t_ns)
        coverage = self.coverage(depth_map, usable, person_boxes)
        entries = [e for e in (self._entry(pid, pts, rad, coverage) for pid, pts, rad in objects) if e]
        self._seq += 1
        meta = {"processing_ns": time.perf_counter_ns() - start, "adapter": ADAPTER_NAME}
        return objects_claim(self.source, self.epoch, self._seq, t_ns, format_mask(coverage), entries, meta)

    def _depth_input(self, depth) -> tuple[np.ndarray, np.ndarray]:
        if isinstance(depth, RepairedDepth):
            usable = np.ones(depth.depth.shape, bool) if self.settings.use_inpainted_depth else depth.measured
            depth_map = depth.depth
        elif isinstance(depth, np.ndarray) and depth.dtype in (np.float32, np.float64):
            depth_map = depth
            usable = np.isfinite(depth) & (depth > 0)
        else:
            raise ValueError("depth must be a float depth map in metres or a RepairedDepth")
        if depth_map.shape != (self.rig.height, self.rig.width):
            raise ValueError(f"depth map shape {depth_map.shape} is not the rig's ({self.rig.height}, "
                             f"{self.rig.width})")
        return depth_map, usable & np.isfinite(depth_map)

    def _check_person(self, person: PersonKeypoints) -> None:
        for name, arr in (("left", person.left), ("right", person.right)):
            if arr is None and name == "right":
                continue
            if not isinstance(arr, np.ndarray) or arr.ndim != 2 or arr.shape[1] != 2:
                raise ValueError(f"person {person.person_id!r}: {name} keypoints must be a (K, 2) array")
        if person.right is not None and len(person.right) != len(person.left):
            raise ValueError(f"person {person.person_id!r}: left and right keypoint counts differ")

    def _pixel_box(self, person: PersonKeypoints) -> tuple[float, float, float, float]:
        pts = person.left[np.isfinite(person.left).all(axis=1)]
        pad = 10.0
        return (pts[:, 0].min() - pad, pts[:, 1].min() - pad, pts[:, 0].max() + pad, pts[:, 1].max() + pad)

    def _coasting(self, seen: set, t_ns: int) -> list:
        """A person the detector lost is reported for ``coast_frames`` frames, its radius growing at K."""
        out = []
        for pid in list(self._tracks):
            if pid in seen:
                continue
            track = self._tracks[pid]
            track.missed += 1
            if track.missed > self.settings.coast_frames or not track.last_points:
                del self._tracks[pid]
                continue
            grown = track.last_radius + self.settings.max_speed_mps * max(t_ns - track.last_seen_ns, 0) / 1e9
            out.append((pid, track.last_points, grown))
        return out

    def _entry(self, person_id: str, points, radius: float, coverage: int) -> dict | None:
        g = self.grid
        hull = convex_hull(points)
        inside = all(g.xmin + radius <= x <= g.xmax - radius and g.ymin + radius <= y <= g.ymax - radius
                     for x, y in hull)
        if inside:
            footprint, r = hull, radius
        else:   # clip the dilated hull to the floor: the part of the person inside the cell, radius included
            floor = [(g.xmin, g.ymin), (g.xmax, g.ymin), (g.xmax, g.ymax), (g.xmin, g.ymax)]
            footprint = clip_convex(minkowski_octagon(hull, radius), floor)
            footprint = [(min(max(x, g.xmin), g.xmax), min(max(y, g.ymin), g.ymax)) for x, y in footprint]
            r = 1e-6
            if not footprint:
                return None        # entirely outside the cell floor
        cells = g.mask_of(Shape.hull(footprint, r)) & coverage
        return object_entry(f"person-{person_id}"[:64], footprint, "human", radius=r, human_evidence=True,
                            cells=format_mask(cells))

    # -- coverage ----------------------------------------------------------------------------------------------

    def coverage(self, depth_map: np.ndarray, usable: np.ndarray, person_boxes) -> int:
        """Cells where a person would have been detected (see the module docstring)."""
        centres, corners_floor, corners_head, dist = self._cells_geometry()
        r, s = self.rig, self.settings
        ok = (dist >= s.min_range_m) & (dist <= s.max_range_m)
        for pix, _ in (corners_floor, corners_head):
            inside = (pix[..., 0] >= 0) & (pix[..., 0] <= r.width - 1) & (pix[..., 1] >= 0) & \
                     (pix[..., 1] <= r.height - 1) & np.isfinite(pix).all(axis=-1)
            ok &= inside.all(axis=1)
        pix, expected = corners_floor
        cols = np.clip(np.rint(pix[..., 0]), 0, r.width - 1).astype(int)
        rows = np.clip(np.rint(pix[..., 1]), 0, r.height - 1).astype(int)
        measured = depth_map[rows, cols]
        reaches = usable[rows, cols] & (measured >= expected - s.floor_tolerance_m)
        on_person = np.zeros_like(reaches)
        for x0, y0, x1, y1 in person_boxes:
            on_person |= (pix[..., 0] >= x0) & (pix[..., 0] <= x1) & (pix[..., 1] >= y0) & (pix[..., 1] <= y1)
        ok &= (reaches | on_person).all(axis=1)
        mask = 0
        for index in np.flatnonzero(ok):
            mask |= 1 << int(index)
        return mask

    def _cells_geometry(self):
        if self._cell_geometry is None:
            g, r = self.grid, self.rig
            idx = np.arange(g.ncells)
            rows, cols = np.divmod(idx, g.ncols)
            x0 = g.xmin + cols * g.res
            y0 = g.ymin + rows * g.res
            cx = np.stack([x0, x0 + g.res, x0 + g.res, x0], axis=1)
            cy = np.stack([y0, y0, y0 + g.res, y0 + g.res], axis=1)
            floor = self._project(cx, cy, np.zeros_like(cx))
            head = self._project(cx, cy, np.full_like(cx, self.settings.person_height_m))
            cam = r.pose.head_to_cell((-r.baseline_m / 2, 0.0, 0.0))
            dist = np.hypot(cx - cam[0], cy - cam[1]).max(axis=1)
            self._cell_geometry = ((x0, y0), floor, head, dist)
        return self._cell_geometry

    def _project(self, x: np.ndarray, y: np.ndarray, z: np.ndarray):
        """Left-image pixels and head-frame Z of cell-frame points (NaN pixels behind the camera)."""
        r = self.rig
        rot = np.array(r.pose.rotation)
        pos = np.array(r.pose.position)
        rel = np.stack([x, y, z], axis=-1) - pos
        head = rel @ rot                   # rotation columns are head axes in the cell frame
        zc = head[..., 2]
        with np.errstate(divide="ignore", invalid="ignore"):
            u = np.where(zc > 1e-6, r.focal_px * (head[..., 0] + r.baseline_m / 2) / zc + r.cx, np.nan)
            v = np.where(zc > 1e-6, r.focal_px * head[..., 1] / zc + r.cy, np.nan)
        return np.stack([u, v], axis=-1), zc

    def added_delay_ns(self, frame_period_ns: int) -> dict[str, int]:
        """Each filter's lag at this frame period (for ISO 13855's T), see ``filter_delay_frames``."""
        return {k: int(round(v * frame_period_ns)) for k, v in filter_delay_frames(self.settings).items()}
