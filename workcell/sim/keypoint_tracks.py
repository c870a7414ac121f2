"""Synthetic 2D keypoint trajectories for a rectified stereo head, with depth maps and known truth (seed 002).

No pose model is bundled: this renders what one would output. A 17-point COCO-style skeleton walks, stands or
rushes along a known floor path; each frame gives its keypoints in the left and right images (pixel jitter, a
small vertical mismatch), a depth map registered to the left image (floor, back wall and the person drawn as thick
limbs at their true depths, spatially correlated relative noise, holes) and the keypoints' true cell-frame positions.

Detector glitches reproduce seed 002 Fig. 9: on chosen frames the right-image keypoints are matched to the wrong
place (every x shifted by the same amount), so the triangulated depth jumps; a keypoint can also go missing.
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Callable, Sequence

import cv2
import numpy as np

from perception_adapters.geometry.stereo_geometry import StereoPose

# person frame: (lateral, forward, height) in metres, COCO order
SKELETON = (
    (0.00, 0.05, 1.62), (-0.03, 0.05, 1.66), (0.03, 0.05, 1.66), (-0.07, 0.0, 1.64), (0.07, 0.0, 1.64),
    (-0.20, 0.0, 1.45), (0.20, 0.0, 1.45), (-0.25, 0.0, 1.15), (0.25, 0.0, 1.15), (-0.26, 0.05, 0.90),
    (0.26, 0.05, 0.90), (-0.12, 0.0, 0.95), (0.12, 0.0, 0.95), (-0.12, 0.0, 0.52), (0.12, 0.0, 0.52),
    (-0.12, 0.0, 0.08), (0.12, 0.0, 0.08),
)
LIMBS = ((5, 6), (5, 7), (7, 9), (6, 8), (8, 10), (5, 11), (6, 12), (11, 12), (11, 13), (13, 15), (12, 14),
         (14, 16), (0, 5), (0, 6), (3, 4))
SWINGING = {7: 1, 9: 1, 8: -1, 10: -1, 13: -1, 15: -1, 14: 1, 16: 1}   # arms and legs swing in opposite phase


@dataclass(frozen=True)
class StereoHead:
    focal_px: float = 450.0
    cx: float = 319.5
    cy: float = 199.5
    baseline_m: float = 0.075       # OAK-D Pro
    width: int = 640
    height: int = 400
    pose: StereoPose = field(default_factory=lambda: StereoPose.looking_at((0.0, 3.0, 1.6), (6.0, 3.0, 0.4)))

    def project_left_right(self, points_cell: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(left px, right px, head-frame Z) of cell-frame points, pixels from the image's top-left corner."""
        head = np.array([self.pose.cell_to_head(tuple(p)) for p in points_cell])
        z = head[:, 2]
        xl = self.focal_px * (head[:, 0] + self.baseline_m / 2) / z + self.cx
        xr = self.focal_px * (head[:, 0] - self.baseline_m / 2) / z + self.cx
        y = self.focal_px * head[:, 1] / z + self.cy
        return np.stack([xl, y], axis=1), np.stack([xr, y], axis=1), z

    def background_depth(self, back_wall_x: float = 9.0) -> np.ndarray:
        """Head-frame Z of the floor or the back wall behind it, per left-image pixel (NaN where neither)."""
        ys, xs = np.mgrid[0:self.height, 0:self.width].astype(np.float64)
        rot = np.array(self.pose.rotation)
        rays = np.stack([(xs - self.cx) / self.focal_px, (ys - self.cy) / self.focal_px, np.ones_like(xs)], -1)
        dirs = rays @ rot.T
        origin = np.array(self.pose.head_to_cell((-self.baseline_m / 2, 0.0, 0.0)))
        with np.errstate(divide="ignore", invalid="ignore"):
            t_floor = np.where(dirs[..., 2] < -1e-9, -origin[2] / dirs[..., 2], np.inf)
            t_wall = np.where(dirs[..., 0] > 1e-9, (back_wall_x - origin[0]) / dirs[..., 0], np.inf)
        z = np.minimum(t_floor, t_wall)
        return np.where(np.isfinite(z), z, np.nan).astype(np.float32)


@dataclass
class Frame:
    t_ns: int
    left: np.ndarray                 # (17, 2) pixels, NaN for a missing keypoint
    right: np.ndarray | None         # (17, 2) pixels, or None when the right detector found nobody
    depth: np.ndarray                # float32 metres, left image
    truth: np.ndarray                # (17, 3) cell frame
    glitch: bool = False


def skeleton_at(x: float, y: float, heading_rad: float, phase: float, swing_m: float) -> np.ndarray:
    """Cell-frame keypoints of a person standing at (x, y), facing ``heading_rad``."""
    fx, fy = math.cos(heading_rad), math.sin(heading_rad)
    lx, ly = -fy, fx
    points = []
    for index, (lat, fwd, z) in enumerate(SKELETON):
        fwd += SWINGING.get(index, 0) * swing_m * math.sin(phase)
        points.append((x + lat * lx + fwd * fx, y + lat * ly + fwd * fy, z))
    return np.array(points)


Path = Callable[[float], tuple[float, float]]


def straight(start: tuple[float, float], end: tuple[float, float], speed: float) -> Path:
    length = math.dist(start, end)

    def at(t: float) -> tuple[float, float]:
        s = min(speed * t, length) / length if length else 0.0
        return (start[0] + s * (end[0] - start[0]), start[1] + s * (end[1] - start[1]))
    return at


def standing(x: float, y: float, sway_m: float = 0.01) -> Path:
    return lambda t: (x + sway_m * math.sin(1.3 * t), y + sway_m * math.sin(0.7 * t))


def render_track(path: Path, n_frames: int, *, fps: float = 30.0, head: StereoHead | None = None,
                 pixel_sigma: float = 0.7, vertical_sigma: float = 0.5, depth_rel_sigma: float = 0.015,
                 glitch_frames: Sequence[int] = (), glitch_shift_px: float = 12.0, missing: Sequence[tuple] = (),
                 holes: Sequence[int] = (), seed: int = 0) -> list[Frame]:
    """Frames of one person following ``path``; the person faces the camera (-x)."""
    head = head or StereoHead()
    rng = np.random.default_rng(seed)
    background = head.background_depth()
    frames = []
    prev = path(0.0)
    for k in range(n_frames):
        t = k / fps
        x, y = path(t)
        speed = math.dist((x, y), prev) * fps
        prev = (x, y)
        truth = skeleton_at(x, y, math.pi, phase=2 * math.pi * 1.8 * t, swing_m=min(0.25, 0.12 * speed))
        left, right, z = head.project_left_right(truth)
        left = left + rng.normal(0, pixel_sigma, left.shape)
        right = right + rng.normal(0, pixel_sigma, right.shape)
        right[:, 1] += rng.normal(0, vertical_sigma, len(right))
        glitch = k in glitch_frames
        if glitch:
            right[:, 0] += glitch_shift_px
        for frame_index, keypoint in missing:
            if frame_index == k:
                left[keypoint] = np.nan
        depth = _depth_map(head, background, left, z, depth_rel_sigma, rng, hole=k in holes)
        frames.append(Frame(int(round(t * 1e9)), left, right, depth, truth, glitch))
    return frames


def _depth_map(head: StereoHead, background: np.ndarray, left: np.ndarray, z: np.ndarray, rel_sigma: float,
               rng: np.random.Generator, hole: bool) -> np.ndarray:
    depth = background.copy()
    person = np.full(depth.shape, np.inf, np.float32)
    for a, b in LIMBS:
        if not (np.isfinite(left[a]).all() and np.isfinite(left[b]).all()):
            continue
        thickness = max(7, int(head.focal_px * 0.10 / max(min(z[a], z[b]), 0.3)))
        layer = np.full(depth.shape, np.inf, np.float32)
        pa = tuple(int(round(v)) for v in left[a])
        pb = tuple(int(round(v)) for v in left[b])
        cv2.line(layer, pa, pb, float((z[a] + z[b]) / 2), thickness)
        person = np.minimum(person, layer)
    for index in range(len(left)):
        if np.isfinite(left[index]).all():
            c = tuple(int(round(v)) for v in left[index])
            cv2.circle(person, c, 4, float(z[index]), -1)
    depth = np.where(np.isfinite(person), np.minimum(person, np.nan_to_num(depth, nan=np.inf)), depth)
    # stereo depth noise is spatially correlated (matching windows): blobs of ~16 px plus a little pixel noise
    coarse = rng.normal(0, rel_sigma, (depth.shape[0] // 16 + 2, depth.shape[1] // 16 + 2)).astype(np.float32)
    blobs = cv2.resize(coarse, (depth.shape[1], depth.shape[0]), interpolation=cv2.INTER_LINEAR)
    fine = rng.normal(0, rel_sigma / 3, depth.shape).astype(np.float32)
    depth = depth * (1 + blobs + fine)
    if hole:   # seed 002 Fig. 7: regions without depth, here over the torso
        valid = np.isfinite(left[[5, 6, 11, 12]]).all(axis=1)
        if valid.any():
            cx, cy = np.nanmean(left[[5, 6, 11, 12]][valid], axis=0)
            depth[max(0, int(cy) - 25):int(cy) + 25, max(0, int(cx) - 20):int(cx) + 20] = 0.0
    return depth.astype(np.float32)
