"""HOG person detection and the box-overlap test against depth blobs (seed 001 §3.3, Algorithm 2 steps 6-19).

UNTRUSTED. Two outputs per frame:
- *human evidence* for the depth claim: a depth blob overlapped by a HOG box (``doOverlap``, Algorithm 2 step 16)
  carries ``human_evidence`` (pass ``snapshot.boxes`` to ``DepthChangeAdapter.claim``);
- the detector's own ``objects`` claim (a source with role ``person_detector``): each detection as a ``human``
  object placed on the floor from the depth blob it overlaps, or else from the box's foot point, and as coverage the
  floor cells where it would have detected a standing person.

Detector: OpenCV's default HOG people detector with the seed's ``winStride = (4, 4)`` and ``scale = 1.175``
(§4: "experimentally selected"); padding (8, 8) (the seed names the parameter but not its value).
opencv-python-headless 5.x ships without ``HOGDescriptor``; 4.x (pinned < 5) has it.

Modes: ``"full"`` runs ``detectMultiScale`` on the whole frame (the seed). ``"gated"`` runs it only on a region
around each depth blob, resized so the region is ``GATED_ROI_HEIGHT_PX`` tall (a standing person filling 64-100 % of
the region lands inside the detector's 64 x 128 window range), and maps the boxes back. A person the depth camera
resolved always makes a blob, so gating loses only people the depth camera did not resolve - and those cells are
not in the depth coverage, which bounds the gated coverage.

Coverage (conservative, DESIGN §3): a cell counts when a standing person of ``min_person_height_m`` at its centre
projects fully inside the image, at least ``min_person_px`` tall (110 px: the detector is trained on people about
96 px tall), and is seen from
no steeper than ``max_depression_deg`` below the horizontal (seed 001 §4: HOG fails "when the person was directly
under the camera"); intersected with the depth snapshot's coverage of the same instant, minus the floor shadowed by
depth blobs (a person there may be hidden). Without a depth snapshot the detector claims no coverage at all.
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
from perception_adapters._seed001_boxes import overlap_matrix
from perception_adapters.camera_pose import CameraPose, Intrinsics

ADAPTER_NAME = "person_evidence/seed001"
HOG_WIN_STRIDE = (4, 4)      # seed 001 §4: winStride = (4, 4)
HOG_SCALE = 1.175            # seed 001 §4: scale = 1.175
HOG_PADDING = (8, 8)
HOG_WINDOW = (64, 128)       # the default people detector's window (w, h)
GATED_ROI_HEIGHT_PX = 200    # a gated region is resized to this height
GATED_SCALE_LIMITS = (0.2, 2.0)
MIN_PERSON_PX = 110         # the detector is trained on people ~96 px tall in its 128 px window; margin above it
FOOT_RADIUS_M = 0.5          # a detection placed from its foot point: position error and body radius


def people_detector() -> cv2.HOGDescriptor:
    """OpenCV's HOG descriptor with the default people SVM (3781 coefficients)."""
    if not hasattr(cv2, "HOGDescriptor"):
        raise RuntimeError("this OpenCV build has no HOGDescriptor (opencv-python-headless 5.x); install opencv<5")
    hog = cv2.HOGDescriptor()
    hog.setSVMDetector(cv2.HOGDescriptor_getDefaultPeopleDetector())
    return hog


def _check_image(image, intrinsics: Intrinsics | None = None) -> np.ndarray:
    if not isinstance(image, np.ndarray) or image.dtype != np.uint8 or image.ndim not in (2, 3):
        raise ValueError("image must be a uint8 numpy array (H, W) or (H, W, 3)")
    if image.ndim == 3 and image.shape[2] != 3:
        raise ValueError("colour image must have 3 channels")
    if intrinsics is not None and image.shape[:2] != (intrinsics.height, intrinsics.width):
        raise ValueError(f"image must be {intrinsics.width}x{intrinsics.height}, got {image.shape[1]}x{image.shape[0]}")
    return image


def detect_full(hog: cv2.HOGDescriptor, image: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Algorithm 2 step 7: ``hog.detectMultiScale`` on the whole frame -> boxes (N, 4) (x, y, w, h), weights (N,)."""
    rects, weights = hog.detectMultiScale(_check_image(image), winStride=HOG_WIN_STRIDE, padding=HOG_PADDING,
                                          scale=HOG_SCALE)
    return np.asarray(rects, dtype=np.int32).reshape(-1, 4), np.asarray(weights, dtype=np.float64).reshape(-1)


def gated_regions(blob_boxes, width: int, height: int,
                  roi_height_px: float = GATED_ROI_HEIGHT_PX) -> list[tuple[tuple[int, int, int, int], float]]:
    """Region around each depth blob and the factor that resizes it to ``roi_height_px``.

    The blob is extended 25 % of its height downwards (the lowest ~0.3 m of a body is under the depth noise gate)
    and 15 % upwards, widened to half its height, then padded by the window margin at the chosen scale."""
    regions = []
    for x, y, w, h in np.asarray(blob_boxes, dtype=np.float64).reshape(-1, 4):
        top, bottom = y - 0.15 * h, y + 1.25 * h
        rh = bottom - top
        scale = float(np.clip(roi_height_px / rh, *GATED_SCALE_LIMITS))
        margin = 16 / scale
        half_w = max(w, rh / 2) / 2 + margin
        cx = x + w / 2
        x0, x1 = int(max(cx - half_w, 0)), int(min(cx + half_w, width))
        y0, y1 = int(max(top - margin, 0)), int(min(bottom + margin, height))
        if x1 - x0 >= 8 and y1 - y0 >= 8:
            regions.append(((x0, y0, x1 - x0, y1 - y0), scale))
    return regions


def detect_gated(hog: cv2.HOGDescriptor, image: np.ndarray, blob_boxes,
                 roi_height_px: float = GATED_ROI_HEIGHT_PX) -> tuple[np.ndarray, np.ndarray]:
    """HOG only around depth blobs: each region resized, searched with the seed's parameters, boxes mapped back.

    A larger ``roi_height_px`` also finds smaller windows inside a blob (e.g. the legs of a person cut off by the
    image edge) at a higher cost."""
    image = _check_image(image)
    boxes, weights = [], []
    win_w, win_h = HOG_WINDOW
    for (x0, y0, w, h), scale in gated_regions(blob_boxes, image.shape[1], image.shape[0], roi_height_px):
        roi = image[y0:y0 + h, x0:x0 + w]
        size = (max(int(round(w * scale)), win_w + 16), max(int(round(h * scale)), win_h + 16))
        roi = cv2.resize(roi, size, interpolation=cv2.INTER_AREA if scale < 1 else cv2.INTER_LINEAR)
        rects, wts = hog.detectMultiScale(roi, winStride=HOG_WIN_STRIDE, padding=HOG_PADDING, scale=HOG_SCALE)
        sx, sy = w / size[0], h / size[1]
        for (rx, ry, rw, rh), wt in zip(np.asarray(rects).reshape(-1, 4), np.asarray(wts).reshape(-1)):
            boxes.append((int(round(x0 + rx * sx)), int(round(y0 + ry * sy)), int(round(rw * sx)),
                          int(round(rh * sy))))
            weights.append(float(wt))
    return np.asarray(boxes, dtype=np.int32).reshape(-1, 4), np.asarray(weights, dtype=np.float64)


def blob_evidence(blob_boxes, person_boxes) -> np.ndarray:
    """Algorithm 2 steps 16-18: per blob, True when any person box overlaps it."""
    blobs = np.asarray(blob_boxes, dtype=np.float64).reshape(-1, 4)
    people = np.asarray(person_boxes, dtype=np.float64).reshape(-1, 4)
    if len(blobs) == 0 or len(people) == 0:
        return np.zeros(len(blobs), bool)
    return overlap_matrix(blobs, people).any(axis=1)


@dataclass
class PersonSnapshot:
    t_ns: int
    boxes: np.ndarray                 # (N, 4) detections, full-image pixels
    weights: np.ndarray
    blob_evidence: np.ndarray         # per depth blob of the snapshot given, bool
    coverage: int
    processing_ns: int
    claim: dict | None = None
    unplaced: int = 0                 # detections that could not be put on the floor grid (not in the claim)
    objects: list = field(default_factory=list)


class PersonDetectorAdapter:
    """HOG person detector (``mode`` "full" or "gated") for a camera registered with the depth camera."""

    def __init__(self, source: str, grid: Grid, intrinsics: Intrinsics, pose: CameraPose, mode: str = "gated",
                 epoch: int = 0, min_person_height_m: float = 1.5, min_person_px: float = MIN_PERSON_PX,
                 max_depression_deg: float = 50.0, person_radius_m: float = 0.25,
                 roi_height_px: float = GATED_ROI_HEIGHT_PX) -> None:
        if mode not in ("full", "gated"):
            raise ValueError("mode must be 'full' or 'gated'")
        self.source, self.grid, self.intrinsics, self.pose, self.mode = source, grid, intrinsics, pose, mode
        self.epoch, self.seq, self.frame = epoch, 0, 0
        self.hog = people_detector()
        self.roi_height_px = roi_height_px
        self.static_coverage = self._static_coverage(min_person_height_m, min_person_px, max_depression_deg,
                                                     person_radius_m)

    def _static_coverage(self, height_m, min_px, max_depression_deg, radius_m) -> int:
        """Cells where a standing person would be fully in view, tall enough, and not seen from too steeply."""
        g = self.grid
        idx = np.arange(g.ncells)
        cx = g.xmin + (idx % g.ncols + 0.5) * g.res
        cy = g.ymin + (idx // g.ncols + 0.5) * g.res
        cam = self.pose.position
        ok = np.ones(g.ncells, bool)
        horizontal = np.hypot(cx - cam[0], cy - cam[1])
        side = np.column_stack([-(cy - cam[1]), cx - cam[0]]) / np.maximum(horizontal, 1e-9)[:, None] * radius_m
        for z in (0.0, height_m):
            for s in (-1, 1):
                pts = np.column_stack([cx + s * side[:, 0], cy + s * side[:, 1], np.full(g.ncells, z)])
                pc = self.pose.to_camera(pts)
                uv = self.intrinsics.project(pc)
                ok &= (pc[:, 2] > 0) & (uv[:, 0] >= 0) & (uv[:, 0] <= self.intrinsics.width - 1)
                ok &= (uv[:, 1] >= 0) & (uv[:, 1] <= self.intrinsics.height - 1)
        feet = self.intrinsics.project(self.pose.to_camera(np.column_stack([cx, cy, np.zeros(g.ncells)])))
        head = self.intrinsics.project(self.pose.to_camera(np.column_stack([cx, cy, np.full(g.ncells, height_m)])))
        ok &= (feet[:, 1] - head[:, 1]) >= min_px
        depression = np.degrees(np.arctan2(cam[2] - height_m / 2, horizontal))
        ok &= depression <= max_depression_deg
        ok &= np.isfinite(feet).all(axis=1) & np.isfinite(head).all(axis=1)
        return int.from_bytes(np.packbits(ok.astype(np.uint8), bitorder="little").tobytes(), "little")

    def process(self, image: np.ndarray, t_ns: int, depth=None) -> PersonSnapshot:
        """One RGB frame (and the depth snapshot of the same instant) -> detections, blob evidence, claim."""
        start = time.perf_counter_ns()
        _check_image(image, self.intrinsics)
        if not isinstance(t_ns, int) or isinstance(t_ns, bool) or t_ns < 0:
            raise ValueError("t_ns must be a non-negative integer (the frame's sampling time)")
        blobs = list(depth.blobs) if depth is not None else []
        blob_boxes = np.array([b.bbox for b in blobs], dtype=np.int32).reshape(-1, 4)
        if self.mode == "full":
            boxes, weights = detect_full(self.hog, image)
        else:
            boxes, weights = detect_gated(self.hog, image, blob_boxes, self.roi_height_px)
        evidence = blob_evidence(blob_boxes, boxes)
        objects, unplaced = self._objects(boxes, blobs, blob_boxes)
        coverage = self._coverage(depth)
        snap = PersonSnapshot(t_ns, boxes, weights, evidence, coverage, 0, unplaced=unplaced, objects=objects)
        snap.processing_ns = time.perf_counter_ns() - start
        meta = {"processing_ns": int(snap.processing_ns), "adapter": f"{ADAPTER_NAME}/{self.mode}",
                "frame": self.frame}
        snap.claim = objects_claim(self.source, self.epoch, self.seq, t_ns, format_mask(coverage), objects, meta)
        self.seq += 1
        self.frame += 1
        return snap

    def _coverage(self, depth) -> int:
        if depth is None:
            return 0
        shadowed = 0
        for blob in depth.blobs:
            shadowed |= blob.cells & ~blob.footprint_cells
        return self.static_coverage & depth.coverage & ~shadowed

    def _objects(self, boxes, blobs, blob_boxes) -> tuple[list[dict], int]:
        objects, unplaced = [], 0
        hits = overlap_matrix(boxes, blob_boxes) if len(boxes) and len(blob_boxes) else np.zeros((len(boxes), 0), bool)
        for i, box in enumerate(boxes):
            if hits[i].any():
                points = [p for j in np.flatnonzero(hits[i]) for p in blobs[j].footprint]
                footprint, radius = list(Shape.hull(points).core), 0.05
            else:
                foot = self._foot_point(box)
                if foot is None:
                    unplaced += 1
                    continue
                footprint, radius = [foot], FOOT_RADIUS_M
            objects.append(object_entry(f"person-{i}", footprint, "human", radius=radius, human_evidence=True))
        return objects, unplaced

    def _foot_point(self, box) -> tuple[float, float] | None:
        """Floor point under the box: its bottom centre, less the window's bottom margin (16 of 128 px)."""
        x, y, w, h = (float(v) for v in box)
        u, v = x + w / 2, y + h * (1 - 16 / HOG_WINDOW[1])
        ray = np.array([(u - self.intrinsics.cx) / self.intrinsics.fx, (v - self.intrinsics.cy) / self.intrinsics.fy, 1.0])
        hit = self.pose.floor_hits(ray)
        if not np.all(np.isfinite(hit)) or self.grid.cell_index(float(hit[0]), float(hit[1])) is None:
            return None
        return (float(hit[0]), float(hit[1]))
