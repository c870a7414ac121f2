"""The elevation arrangement map of seed 003 §5 from scan-line stereo, and claims about a mobile machine's path.

UNTRUSTED. A head on the machine at height h_c looks down at theta_c (seed 003 §4.1). Every scan line is matched by
the Laminated Difference Method (perception_adapters/laminated.py); each measured pixel becomes a point ahead of the
machine by eq. 1-9 (perception_adapters/geometry/scanline_geometry.py, vectorised here):

    c_k = sqrt(c^2 + v^2), f = c_k w / s (eq. 1), p = x w / s (eq. 2), g = f sin(theta) (eq. 7),
    h_g = h_c - f cos(theta) (eq. 8, 9), theta = theta_c + atan(v / c) for the row v above the principal point.

§4.2, which measurements to keep: scan lines are taken from the top of the screen (far) down; within one lateral
strip a lower line's point farther than the nearest point of the lines above it (f_y > f_b) lies behind that point's
support. Seed 003 ignores it; here it never counts as seeing the floor, and it is still kept as obstacle evidence
when it is above the step threshold (danger from any measurement is danger).

§5, the map: cells of ``depth_m`` x ``width_m`` ahead of the head (seed 003: 10 cm x 20 cm); a cell holds the highest
and lowest kept heights. The seed's 999 (unmeasured) is *unknown*: such a cell is never free. A cell is:

* an obstacle when at least ``min_obstacle_points`` points rise above ``step_m`` (or fall below -``step_m``: a
  hole);
* free only when the floor points that certify it cover its whole depth: a floor point measured g ahead on a line
  at theta rules out any obstacle at least ``step_m`` tall in [g - step_m tan(theta), g] across its lateral strip (the
  ray would have hit it), and every lateral strip of the cell must be covered this way;
* unknown otherwise (no points, gaps between scan lines, a few stray high points, occluded behind an obstacle).
"""
from __future__ import annotations

import math
import time
from dataclasses import dataclass, field

import cv2
import numpy as np

from kernel.wire import object_entry, objects_claim
from models.geometry import Shape
from models.grid import Grid, format_mask
from perception_adapters.laminated import LaminatedSettings, match_scanlines
from perception_adapters.stereo import bounded_footprint, mask_from_cells

ADAPTER_NAME = "laminated-elevation-seed003"
UNMEASURED = 999     # the seed's value for an unmeasured cell (cm tables only; arrays use NaN)


@dataclass(frozen=True)
class TiltedHead:
    """Seed 003 §4.1: head height h_c (m), optical axis theta_c from the vertical, camera constant c (px), camera
    distance w (m), image size and principal point."""

    h_c: float
    theta_c_deg: float
    c_px: float
    w_m: float
    width: int
    height: int
    cx: float | None = None
    cy: float | None = None

    def __post_init__(self) -> None:
        for name in ("h_c", "c_px", "w_m"):
            if not (math.isfinite(getattr(self, name)) and getattr(self, name) > 0):
                raise ValueError(f"{name} must be a finite number > 0")
        if not 0 < self.theta_c_deg < 90:
            raise ValueError("theta_c must be between 0 and 90 deg")

    @property
    def principal_point(self) -> tuple[float, float]:
        cx = (self.width - 1) / 2 if self.cx is None else self.cx
        cy = (self.height - 1) / 2 if self.cy is None else self.cy
        return cx, cy

    def row_theta_deg(self, rows: np.ndarray) -> np.ndarray:
        """Angle of each scan line's plane from the vertical (rows above the principal point look farther)."""
        _, cy = self.principal_point
        return self.theta_c_deg + np.degrees(np.arctan((cy - np.asarray(rows, float)) / self.c_px))

    def ground_rows(self) -> np.ndarray:
        """Scan lines whose plane meets the ground (theta < 90 deg)."""
        rows = np.arange(self.height)
        return rows[self.row_theta_deg(rows) < 89.0]


@dataclass(frozen=True)
class MapLayout:
    """The elevation arrangement map ahead of the head: rows of ``depth_m`` from ``near_m`` to ``far_m`` ahead,
    columns of ``width_m`` across [-half_width_m, half_width_m] (left positive), ``strips`` lateral strips per cell."""

    depth_m: float = 0.10
    width_m: float = 0.20
    near_m: float = 0.0
    far_m: float = 2.0
    half_width_m: float = 0.8
    strips: int = 4

    @property
    def nrows(self) -> int:
        return int(math.ceil((self.far_m - self.near_m) / self.depth_m - 1e-9))

    @property
    def ncols(self) -> int:
        return int(math.ceil(2 * self.half_width_m / self.width_m - 1e-9))


@dataclass
class ScanPoints:
    """Measured points (one per matched pixel), head-floor frame: ahead g, left y, height h_g, line angle."""

    ahead: np.ndarray
    left: np.ndarray
    height: np.ndarray
    theta_deg: np.ndarray
    line: np.ndarray       # index of the scan line (into the rows passed)


def scan_points(head: TiltedHead, rows: np.ndarray, parallax: np.ndarray) -> ScanPoints:
    """Seed 003 eq. 1-9 for every measured pixel of the given scan lines."""
    rows = np.asarray(rows)
    cx, cy = head.principal_point
    line, col = np.nonzero(np.isfinite(parallax) & (parallax > 0))
    s = parallax[line, col].astype(np.float64)                  # eq. 5, s = i - j
    x = (col + (col - s)) / 2 - cx                               # eq. 4, from the principal point
    v = cy - rows[line]
    c_k = np.hypot(head.c_px, v)                                 # the scan line's own lens distance
    f = c_k * head.w_m / s                                       # eq. 1
    p = x * head.w_m / s                                         # eq. 2 (right of the head)
    theta = head.row_theta_deg(rows)[line]
    rad = np.radians(theta)
    ahead = f * np.sin(rad)                                      # eq. 7
    height = head.h_c - f * np.cos(rad)                          # eq. 8, 9
    return ScanPoints(ahead, -p, height, theta, line)


def consistent_with_lines_above(points: ScanPoints, layout: MapLayout, tolerance_m: float) -> np.ndarray:
    """Seed 003 §4.2 (Fig. 4): True for points not farther ahead than the nearest point that a higher scan line
    measured in the same lateral strip (plus ``tolerance_m``)."""
    if points.ahead.size == 0:
        return np.zeros(0, bool)
    strip = _strip_index(points.left, layout)
    nstrips = layout.ncols * layout.strips
    order = np.argsort(-points.theta_deg, kind="stable")                    # top of the screen first
    _, first = np.unique(points.line[order], return_index=True)
    ranks = np.zeros(points.line.max() + 1, np.int64)
    lines_top_first = points.line[order][np.sort(first)]
    ranks[lines_top_first] = np.arange(lines_top_first.size)
    line_rank = ranks[points.line]
    inside = (strip >= 0) & (strip < nstrips)
    table = np.full((nstrips, lines_top_first.size), np.inf)
    np.minimum.at(table, (strip[inside], line_rank[inside]), points.ahead[inside])
    nearest_above = np.minimum.accumulate(table, axis=1)
    nearest_above = np.concatenate([np.full((nstrips, 1), np.inf), nearest_above[:, :-1]], axis=1)
    keep = np.ones(points.ahead.size, bool)
    keep[inside] = points.ahead[inside] <= nearest_above[strip[inside], line_rank[inside]] + tolerance_m
    return keep


def _strip_index(left: np.ndarray, layout: MapLayout) -> np.ndarray:
    strip_width = layout.width_m / layout.strips
    return np.floor((layout.half_width_m - left) / strip_width).astype(np.int64)   # column 0 at the far left


@dataclass
class ElevationMap:
    """Seed 003 §5's elevation arrangement map. Arrays are (rows ahead, columns from the left)."""

    layout: MapLayout
    top: np.ndarray          # highest kept height per cell (m), NaN: unmeasured
    bottom: np.ndarray       # lowest kept height per cell (m), NaN: unmeasured
    obstacle: np.ndarray     # bool
    free: np.ndarray         # bool: certified free of obstacles taller than the step over the whole cell
    step_m: float

    @property
    def known(self) -> np.ndarray:
        return self.obstacle | self.free

    def seed_table(self) -> np.ndarray:
        """The map as the seed prints it (Fig. 10): height in cm, 999 where the cell is not known."""
        value = np.where(np.abs(self.bottom) > np.abs(self.top), self.bottom, self.top)
        table = np.round(np.nan_to_num(value) * 100).astype(np.int64)
        return np.where(self.known & np.isfinite(value), table, UNMEASURED)


def build_elevation_map(points: ScanPoints, layout: MapLayout, step_m: float, keep: np.ndarray,
                        min_obstacle_points: int = 3) -> ElevationMap:
    if not step_m > 0:
        raise ValueError("step_m must be > 0")
    shape = (layout.nrows, layout.ncols)
    row = np.floor((points.ahead - layout.near_m) / layout.depth_m).astype(np.int64)
    col = np.floor((layout.half_width_m - points.left) / layout.width_m).astype(np.int64)
    inside = (row >= 0) & (row < shape[0]) & (col >= 0) & (col < shape[1])
    high = np.abs(points.height) > step_m
    top = np.full(shape, -np.inf)
    bottom = np.full(shape, np.inf)
    use = inside & (keep | high)                               # discarded points still count as danger
    np.maximum.at(top, (row[use], col[use]), points.height[use])
    np.minimum.at(bottom, (row[use], col[use]), points.height[use])
    high_count = np.zeros(shape, np.int64)
    np.add.at(high_count, (row[use & high], col[use & high]), 1)
    obstacle = high_count >= min_obstacle_points
    certified = _certified_free(points, layout, step_m, inside & keep & ~high)
    free = certified & (high_count == 0)
    top[~np.isfinite(top)] = np.nan
    bottom[~np.isfinite(bottom)] = np.nan
    return ElevationMap(layout, top, bottom, obstacle, free, step_m)


def _certified_free(points: ScanPoints, layout: MapLayout, step_m: float, floor: np.ndarray) -> np.ndarray:
    """Cells whose whole depth, in every lateral strip, lies in the union of the floor points' certified bands
    [g - step tan(theta), g]."""
    nstrips = layout.ncols * layout.strips
    strip = _strip_index(points.left, layout)
    band = step_m * np.tan(np.radians(points.theta_deg))
    row_edges = layout.near_m + np.arange(layout.nrows + 1) * layout.depth_m
    covered = np.ones((layout.nrows, nstrips), bool)
    for k in range(nstrips):
        mine = floor & (strip == k)
        if not mine.any():
            covered[:, k] = False
            continue
        starts, ends = _merge(points.ahead[mine] - band[mine], points.ahead[mine])
        lo, hi = row_edges[:-1], row_edges[1:]
        index = np.searchsorted(starts, lo, side="right") - 1
        ok = index >= 0
        covered[:, k] = ok & (ends[np.clip(index, 0, None)] >= hi) & (starts[np.clip(index, 0, None)] <= lo)
    return covered.reshape(layout.nrows, layout.ncols, layout.strips).all(axis=2)


def _merge(starts: np.ndarray, ends: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    order = np.argsort(starts)
    starts, ends = starts[order], ends[order]
    reach = np.maximum.accumulate(ends)
    new_run = np.concatenate([[True], starts[1:] > reach[:-1]])
    run_id = np.cumsum(new_run) - 1
    merged_starts = starts[new_run]
    merged_ends = np.full(merged_starts.size, -np.inf)
    np.maximum.at(merged_ends, run_id, ends)
    return merged_starts, merged_ends


# --- claims ------------------------------------------------------------------------------------------------------

@dataclass(frozen=True)
class HeadPose:
    """Where the head's floor point is in the cell frame and which way the head looks (rad, from the cell x axis).
    It comes from the machine's own state report: untrusted like the rest."""

    x: float
    y: float
    heading_rad: float

    def to_cell(self, ahead: np.ndarray, left: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        c, s = math.cos(self.heading_rad), math.sin(self.heading_rad)
        return self.x + ahead * c - left * s, self.y + ahead * s + left * c

    def to_head(self, x: np.ndarray, y: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        c, s = math.cos(self.heading_rad), math.sin(self.heading_rad)
        dx, dy = x - self.x, y - self.y
        return dx * c + dy * s, -dx * s + dy * c


def map_objects_and_coverage(emap: ElevationMap, grid: Grid, pose: HeadPose, margin_m: float,
                             max_points: int = 16):
    """Obstacle groups as footprints in the cell frame, and the floor-grid coverage the map supports: a grid cell is
    covered when every map cell its square may touch is known (free or obstacle), or when it meets an obstacle."""
    layout = emap.layout
    count, labels = cv2.connectedComponents(emap.obstacle.astype(np.uint8), connectivity=4)
    objects = []
    for k in range(1, count):
        rows, cols = np.nonzero(labels == k)
        ahead = np.concatenate([layout.near_m + rows * layout.depth_m, layout.near_m + (rows + 1) * layout.depth_m])
        left = np.concatenate([layout.half_width_m - cols * layout.width_m,
                               layout.half_width_m - (cols + 1) * layout.width_m])
        corners_a = np.concatenate([ahead, ahead])
        corners_l = np.concatenate([left, left[::-1]])
        x, y = pose.to_cell(corners_a, corners_l)
        footprint = bounded_footprint(np.stack([x, y], 1), grid, max_points)
        if footprint is None:            # wholly outside the floor area: not the cell's business
            continue
        cells = grid.mask_of(Shape.hull(footprint, margin_m))
        objects.append((footprint, cells, float(np.nanmax(emap.top[rows, cols]))))
    coverage = _grid_coverage(emap, grid, pose)
    for _, cells, _ in objects:
        coverage |= cells
    return objects, coverage


def _grid_coverage(emap: ElevationMap, grid: Grid, pose: HeadPose) -> int:
    layout = emap.layout
    xs = grid.xmin + np.arange(grid.ncols + 1) * grid.res
    ys = grid.ymin + np.arange(grid.nrows + 1) * grid.res
    gx, gy = np.meshgrid(xs, ys)
    ahead, left = pose.to_head(gx, gy)
    corners_a = np.stack([ahead[:-1, :-1], ahead[:-1, 1:], ahead[1:, :-1], ahead[1:, 1:]])
    corners_l = np.stack([left[:-1, :-1], left[:-1, 1:], left[1:, :-1], left[1:, 1:]])
    # the map cells a grid square may touch: the index range of its corners' bounding box (never fewer)
    r0 = np.floor((corners_a.min(0) - layout.near_m) / layout.depth_m).astype(np.int64)
    r1 = np.floor((corners_a.max(0) - layout.near_m) / layout.depth_m).astype(np.int64)
    c0 = np.floor((layout.half_width_m - corners_l.max(0)) / layout.width_m).astype(np.int64)
    c1 = np.floor((layout.half_width_m - corners_l.min(0)) / layout.width_m).astype(np.int64)
    inside = (r0 >= 0) & (r1 < layout.nrows) & (c0 >= 0) & (c1 < layout.ncols)
    unknown = (~emap.known).astype(np.int64)
    table = np.zeros((layout.nrows + 1, layout.ncols + 1), np.int64)          # summed-area table of unknown cells
    table[1:, 1:] = unknown.cumsum(0).cumsum(1)
    r0c, r1c = np.clip(r0, 0, layout.nrows - 1), np.clip(r1, 0, layout.nrows - 1)
    c0c, c1c = np.clip(c0, 0, layout.ncols - 1), np.clip(c1, 0, layout.ncols - 1)
    unknown_in_box = table[r1c + 1, c1c + 1] - table[r0c, c1c + 1] - table[r1c + 1, c0c] + table[r0c, c0c]
    covered = inside & (unknown_in_box == 0)
    return mask_from_cells(covered.reshape(-1))


@dataclass
class ElevationFrameResult:
    claim: dict
    elevation_map: ElevationMap
    coverage: int
    parallax: np.ndarray
    processing_ns: int
    obstacle_heights: list[float]


@dataclass
class ElevationMapper:
    """Seed 003's road-surface sensor as a claim source about the mobile machine's path."""

    head: TiltedHead
    grid: Grid
    source: str
    layout: MapLayout = field(default_factory=MapLayout)
    matcher: LaminatedSettings = field(default_factory=lambda: LaminatedSettings(max_parallax=48))
    step_m: float = 0.05              # the step height the machine can cross (§5 threshold)
    behind_tolerance_m: float = 0.05  # §4.2 slack for "farther than the point above"
    min_obstacle_points: int = 3
    footprint_margin_m: float = 0.05
    rows: np.ndarray | None = None    # scan lines to use (default: every line that meets the ground)
    epoch: int = 0

    def process(self, left: np.ndarray, right: np.ndarray, pose: HeadPose, t_ns: int, seq: int) -> ElevationFrameResult:
        start = time.perf_counter_ns()
        for name, frame in (("left", left), ("right", right)):
            if not isinstance(frame, np.ndarray) or frame.shape[:2] != (self.head.height, self.head.width):
                raise ValueError(f"{name} frame must be {self.head.height} x {self.head.width} pixels, "
                                 f"got {getattr(frame, 'shape', None)}")
        rows = self.head.ground_rows() if self.rows is None else np.asarray(self.rows)
        parallax = match_scanlines(left, right, rows, self.matcher)
        points = scan_points(self.head, rows, parallax)
        keep = consistent_with_lines_above(points, self.layout, self.behind_tolerance_m)
        emap = build_elevation_map(points, self.layout, self.step_m, keep, self.min_obstacle_points)
        objects, coverage = map_objects_and_coverage(emap, self.grid, pose, self.footprint_margin_m)
        processing_ns = time.perf_counter_ns() - start
        entries = [object_entry(f"elev-{k}", footprint, "unknown", radius=self.footprint_margin_m,
                                cells=format_mask(cells)) for k, (footprint, cells, _) in enumerate(objects)]
        claim = objects_claim(self.source, self.epoch, seq, t_ns, format_mask(coverage), entries,
                              meta={"processing_ns": int(processing_ns), "adapter": ADAPTER_NAME, "frame": int(seq)})
        return ElevationFrameResult(claim, emap, coverage, parallax, int(processing_ns), [h for *_, h in objects])

