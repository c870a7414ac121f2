"""Omni-directional presence area (seed 000 §2.2): background difference -> azimuth zones -> N-eye wedge intersection.

Untrusted adapter: it describes, the kernel decides. Pipeline per camera (seed 000 §2.2, Fig. 3):

1. unwrap the cone-mirror image into the panoramic ("evolved") image (``perception_adapters.geometry.omni_geometry.PanoramaGeometry``);
2. absolute difference against the evolved reference image taken of the empty scene, thresholded per pixel;
3. columns with at least ``min_changed_pixels`` changed pixels are changed; neighbouring changed columns (gaps of
   up to ``merge_gap_columns`` merged) form one azimuth zone R_ci (eq. 1), which do not overlap (eq. 2);
4. each zone becomes a wedge from the camera, widened by ``margin_columns`` and ``position_margin_m``.

The presence area (eq. 3) is the intersection over the cameras of their wedges, every combination kept: with
several objects N-eye stereo creates ghost intersections, and they are reported as possible objects.

Coverage, reasoned conservatively
---------------------------------
A floor point is *cleared* only by a camera that sees it and whose every detected wedge misses it: an object there
would have changed the columns of its azimuth. Azimuth-only sensing has a useful property: an object hidden behind
another lies inside the occluder's azimuth zone, so occlusion by a *detected* object never hides anything. What it
cannot survive is a point some camera does not see (beyond its detection range, or behind static structure that is
part of the reference image). So the adapter monitors one configured convex ``region`` and refuses a configuration
in which any camera's detection range does not reach all of it; static occluders are declared per camera as
``blind_sectors``, azimuth zones that count as detected in every frame (behind a pillar nothing is ever cleared).
Then every point of the region is seen by every contributing camera, the presence polygons contain every point no
camera can clear, and coverage is the grid cells lying entirely inside the region. A camera without a frame simply
does not contribute (fewer intersections, larger presence area); with no frame at all the coverage is empty.
Unsynchronised captures, camera position error and the body's width above its foot are covered by
``position_margin_m`` (every wedge is dilated by it); the range must be one at which a person still changes
``min_changed_pixels`` pixels per column, which the tests check on rendered scenes.
"""
from __future__ import annotations

import functools
import math
import time
from dataclasses import dataclass, field
from typing import Mapping, Sequence

import cv2
import numpy as np

from kernel.wire import object_entry, objects_claim
from models.geometry import Shape
from models.grid import Grid, format_mask
from perception_adapters.geometry.omni_geometry import (AzimuthZone, CameraPose, PanoramaGeometry, PresenceArea, cells_inside_convex,
                                  convex_hull, presence_areas, zone_of_columns)

ADAPTER_NAME = "omni-presence/seed000-2.2"


@dataclass(frozen=True)
class OmniCamera:
    """One cone-mirror camera: where it stands, how its image unwraps, how far it reliably detects a person."""

    camera_id: str
    pose: CameraPose
    panorama: PanoramaGeometry
    image_shape: tuple[int, int]          # (rows, cols) of the omni image
    range_m: float                        # a person beyond this changes too few pixels per column
    blind_sectors: tuple[AzimuthZone, ...] = ()

    def __post_init__(self) -> None:
        if not isinstance(self.camera_id, str) or not self.camera_id:
            raise ValueError("camera_id must be a non-empty string")
        if not (isinstance(self.range_m, (int, float)) and math.isfinite(self.range_m) and self.range_m > 0):
            raise ValueError(f"camera {self.camera_id}: range_m must be a finite number > 0")
        rows, cols = self.image_shape
        if rows <= 0 or cols <= 0:
            raise ValueError(f"camera {self.camera_id}: image_shape must be positive")


@dataclass(frozen=True)
class OmniSettings:
    pixel_threshold: int = 30          # grey levels: |frame - reference| above this is a changed pixel
    min_changed_pixels: int = 4        # per evolved column ("relatively larger numbers of non-zero pixels")
    merge_gap_columns: int = 2         # changed runs this close are one zone (merging only enlarges zones)
    margin_columns: float = 1.0        # each zone widened by this many columns on each side
    position_margin_m: float = 0.10    # every wedge dilated by this distance
    max_objects: int = 32              # more presence polygons are replaced by their common hull
    max_footprint_points: int = 32     # a longer polygon is replaced by its bounding box
    object_radius_m: float = 1e-6      # rounding allowance of the clipping arithmetic

    def __post_init__(self) -> None:
        if not 0 <= self.pixel_threshold < 255:
            raise ValueError("pixel_threshold must be in 0..254")
        if self.min_changed_pixels < 1:
            raise ValueError("min_changed_pixels must be >= 1")
        if self.merge_gap_columns < 0 or self.margin_columns < 0:
            raise ValueError("merge_gap_columns and margin_columns must be >= 0")
        if not self.position_margin_m > 0:
            raise ValueError("position_margin_m must be > 0 (camera pose error and unsynchronised frames)")
        if self.max_objects < 1 or self.max_footprint_points < 4:
            raise ValueError("max_objects must be >= 1 and max_footprint_points >= 4")


@functools.lru_cache(maxsize=32)
def _remap_maps(panorama: PanoramaGeometry) -> tuple[np.ndarray, np.ndarray]:
    map_x, map_y = panorama.remap_tables()
    return np.asarray(map_x, dtype=np.float32), np.asarray(map_y, dtype=np.float32)


def _as_gray(frame: object, camera: OmniCamera) -> np.ndarray:
    if not isinstance(frame, np.ndarray):
        raise ValueError(f"camera {camera.camera_id}: frame must be a numpy array")
    if frame.dtype != np.uint8:
        raise ValueError(f"camera {camera.camera_id}: frame must be uint8, got {frame.dtype}")
    if frame.ndim == 3 and frame.shape[2] == 3:
        frame = cv2.cvtColor(frame, cv2.COLOR_BGR2GRAY)
    if frame.ndim != 2 or frame.shape != tuple(camera.image_shape):
        raise ValueError(f"camera {camera.camera_id}: frame shape {frame.shape} is not the configured "
                         f"{tuple(camera.image_shape)}")
    return frame


def unwrap(frame: np.ndarray, panorama: PanoramaGeometry) -> np.ndarray:
    """Seed 000 §2.1: the evolved image, ``panorama.height`` x ``panorama.width``, column = azimuth."""
    map_x, map_y = _remap_maps(panorama)
    return cv2.remap(frame, map_x, map_y, interpolation=cv2.INTER_LINEAR, borderMode=cv2.BORDER_CONSTANT,
                     borderValue=0)


def changed_columns(evolved: np.ndarray, reference: np.ndarray, settings: OmniSettings) -> np.ndarray:
    """Seed 000 §2.2, Fig. 3 (c)-(d): per column, does it hold enough pixels differing from the reference?"""
    diff = cv2.absdiff(evolved, reference)
    counts = np.count_nonzero(diff > settings.pixel_threshold, axis=0)
    return counts >= settings.min_changed_pixels


def column_runs(changed: np.ndarray, merge_gap: int) -> list[tuple[int, int]]:
    """Cyclic runs (first column, number of columns) of changed columns; gaps <= merge_gap are bridged."""
    width = len(changed)
    if not changed.any():
        return []
    if changed.all():
        return [(0, width)]
    offset = int(np.flatnonzero(~changed)[0])          # start the scan on an unchanged column
    rolled = np.roll(changed, -offset)
    runs: list[list[int]] = []
    for col in np.flatnonzero(rolled):
        col = int(col)
        if runs and col - (runs[-1][0] + runs[-1][1]) <= merge_gap:
            runs[-1][1] = col - runs[-1][0] + 1
        else:
            runs.append([col, 1])
    if len(runs) > 1 and (runs[0][0] + width) - (runs[-1][0] + runs[-1][1]) <= merge_gap:
        last = runs.pop()
        runs[0] = [last[0], runs[0][0] + width - last[0] + runs[0][1]]
    if len(runs) == 1 and runs[0][1] >= width - merge_gap:
        return [(0, width)]
    return [((start + offset) % width, min(length, width)) for start, length in runs]


@dataclass
class OmniPresenceAdapter:
    """N-eye presence area over one monitored convex region (see the module docstring for the coverage rule)."""

    source: str
    grid: Grid
    region: Sequence[tuple[float, float]]
    cameras: Sequence[OmniCamera]
    settings: OmniSettings = field(default_factory=OmniSettings)
    epoch: int = 0
    _seq: int = field(default=0, init=False)
    _references: dict = field(default_factory=dict, init=False)
    _region_cells: int = field(default=0, init=False)

    def __post_init__(self) -> None:
        self.region = convex_hull(self.region)
        if len(self.region) < 3:
            raise ValueError("monitored region must be a polygon with at least 3 non-collinear vertices")
        if not self.cameras:
            raise ValueError("at least one omni camera is needed")
        ids = [c.camera_id for c in self.cameras]
        if len(set(ids)) != len(ids):
            raise ValueError("camera ids must be unique")
        g = self.grid
        for x, y in self.region:
            if not (g.xmin <= x <= g.xmax and g.ymin <= y <= g.ymax):
                raise ValueError(f"monitored region vertex ({x}, {y}) lies outside the cell floor")
        for cam in self.cameras:
            far = max(math.hypot(x - cam.pose.x, y - cam.pose.y) for x, y in self.region)
            if far > cam.range_m:
                raise ValueError(f"camera {cam.camera_id}: monitored region reaches {far:.2f} m, beyond its "
                                 f"detection range {cam.range_m} m; shrink the region or add cameras")
        self._region_cells = cells_inside_convex(self.grid, self.region)

    # -- per camera ---------------------------------------------------------------------------------------------

    def _camera(self, camera_id: str) -> OmniCamera:
        for cam in self.cameras:
            if cam.camera_id == camera_id:
                return cam
        raise ValueError(f"unknown omni camera {camera_id!r}")

    def set_reference(self, camera_id: str, frame: np.ndarray) -> None:
        """Seed 000 §2.2: the evolved image of the empty monitoring area, taken before detection starts."""
        cam = self._camera(camera_id)
        self._references[camera_id] = unwrap(_as_gray(frame, cam), cam.panorama)

    def zones(self, camera_id: str, frame: np.ndarray) -> list[AzimuthZone]:
        """Azimuth zones R_ci (eq. 1) of one frame, blind sectors included, in cell-frame azimuths."""
        cam = self._camera(camera_id)
        if camera_id not in self._references:
            raise ValueError(f"camera {camera_id}: no reference image set")
        evolved = unwrap(_as_gray(frame, cam), cam.panorama)
        changed = changed_columns(evolved, self._references[camera_id], self.settings)
        margin = cam.panorama.column_angle(self.settings.margin_columns)
        found = [zone_of_columns(start, n, cam.panorama, cam.pose, margin)
                 for start, n in column_runs(changed, self.settings.merge_gap_columns)]
        return found + list(cam.blind_sectors)

    # -- the snapshot -------------------------------------------------------------------------------------------

    def presence(self, frames: Mapping[str, np.ndarray | None]) -> tuple[list[PresenceArea], int]:
        """(presence areas, number of contributing cameras) for one synchronised set of frames."""
        unknown = set(frames) - {c.camera_id for c in self.cameras}
        if unknown:
            raise ValueError(f"frames for unknown omni cameras: {sorted(unknown)}")
        per_camera = [(cam.pose, self.zones(cam.camera_id, frames[cam.camera_id]))
                      for cam in self.cameras if frames.get(cam.camera_id) is not None]
        if not per_camera:
            return [], 0
        return presence_areas(self.region, per_camera, self.settings.position_margin_m), len(per_camera)

    def snapshot(self, frames: Mapping[str, np.ndarray | None], t_ns: int) -> dict:
        """One ``objects`` claim: presence polygons as unknown objects over the region's cells."""
        start = time.perf_counter_ns()
        areas, contributing = self.presence(frames)
        coverage = self._region_cells if contributing else 0
        objects = [self._entry(i, poly, coverage) for i, poly in enumerate(self._footprints(areas))]
        self._seq += 1
        meta = {"processing_ns": time.perf_counter_ns() - start, "adapter": ADAPTER_NAME}
        return objects_claim(self.source, self.epoch, self._seq, t_ns, format_mask(coverage), objects, meta)

    def _footprints(self, areas: list[PresenceArea]) -> list[list[tuple[float, float]]]:
        polygons = [list(a.polygon) for a in areas]
        if len(polygons) > self.settings.max_objects:
            polygons = [convex_hull(p for poly in polygons for p in poly)]
        return [self._on_floor(self._bounded(poly)) for poly in polygons]

    def _on_floor(self, poly: list[tuple[float, float]]) -> list[tuple[float, float]]:
        """Clamp rounding residue (region edges may lie on the floor edge); ``object_radius_m`` covers it."""
        g = self.grid
        return [(min(max(x, g.xmin), g.xmax), min(max(y, g.ymin), g.ymax)) for x, y in poly]

    def _bounded(self, poly: list[tuple[float, float]]) -> list[tuple[float, float]]:
        if len(poly) <= self.settings.max_footprint_points:
            return poly
        xs, ys = [p[0] for p in poly], [p[1] for p in poly]
        return [(min(xs), min(ys)), (max(xs), min(ys)), (max(xs), max(ys)), (min(xs), max(ys))]

    def _entry(self, index: int, poly: list[tuple[float, float]], coverage: int) -> dict:
        radius = self.settings.object_radius_m
        cells = self.grid.mask_of(Shape.hull(poly, radius)) & coverage
        return object_entry(f"presence-{index}", poly, "unknown", radius=radius, cells=format_mask(cells))
