"""A rendered rectified stereo pair of a textured floor with boxes on it, with its exact truth.

Used by the stereo (seed 000 §3) and scan-line (seed 003) adapter tests and by the simulator. Each camera ray is cast
against the floor plane z = 0 and axis-aligned boxes standing on it; the hit point's grey value comes from a
procedural texture fixed to the surface (so both cameras see the same texture, as in a real scene), plus independent
sensor noise per image. The truth returned with the pair: the left image's disparity (f b / Z), which surface each
left pixel sees, and where each left pixel's ray meets the world.

The head frame and pose conventions are those of perception_adapters/geometry/stereo_geometry.py (origin at the baseline midpoint, X right,
Y down, Z forward; the left camera at X = -b/2). Both cameras share the principal point, so ``doffs`` is 0.
"""
from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from perception_adapters.geometry.stereo_geometry import StereoPose

FLOOR = -1      # surface id of the floor
NOTHING = -2    # surface id of a ray that meets nothing (sky, beyond the floor's horizon)


@dataclass(frozen=True)
class Box:
    """An axis-aligned box standing on the floor: [x0, x1] x [y0, y1] x [0, height] (m, cell frame)."""

    x0: float
    y0: float
    x1: float
    y1: float
    height: float

    def __post_init__(self) -> None:
        if not (self.x1 > self.x0 and self.y1 > self.y0 and self.height > 0):
            raise ValueError("a box needs x1 > x0, y1 > y0 and height > 0")


@dataclass(frozen=True)
class StereoRig:
    """A rectified pair: focal length (px), baseline (m), image size, principal point at the image centre unless
    given, and the head's pose in the cell frame."""

    focal_px: float
    baseline_m: float
    width: int
    height: int
    pose: StereoPose
    cx: float | None = None
    cy: float | None = None

    @property
    def principal_point(self) -> tuple[float, float]:
        cx = (self.width - 1) / 2 if self.cx is None else self.cx
        cy = (self.height - 1) / 2 if self.cy is None else self.cy
        return cx, cy


@dataclass
class RenderedPair:
    left: np.ndarray          # uint8 (H, W)
    right: np.ndarray         # uint8 (H, W)
    disparity: np.ndarray     # float64 (H, W): true left-image disparity, NaN where the ray meets nothing
    surface: np.ndarray       # int (H, W): FLOOR, NOTHING or the index of the box the left pixel sees
    hit_points: np.ndarray    # float64 (H, W, 3): where each left pixel's ray meets the world (NaN for nothing)
    rig: StereoRig
    boxes: tuple[Box, ...] = field(default_factory=tuple)


def _rotation(pose: StereoPose) -> np.ndarray:
    return np.array(pose.rotation, dtype=np.float64)


def pixel_rays(rig: StereoRig) -> np.ndarray:
    """Unit-free ray directions (H, W, 3) in the cell frame for every pixel (head-frame z component 1)."""
    cx, cy = rig.principal_point
    u, v = np.meshgrid(np.arange(rig.width, dtype=np.float64), np.arange(rig.height, dtype=np.float64))
    head = np.stack([(u - cx) / rig.focal_px, (v - cy) / rig.focal_px, np.ones_like(u)], axis=-1)
    return head @ _rotation(rig.pose).T


def _cast(origin: np.ndarray, rays: np.ndarray, boxes: tuple[Box, ...]) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Nearest hit parameter t (hit = origin + t ray), surface id, and the face axis hit (0 x, 1 y, 2 z)."""
    shape = rays.shape[:2]
    best_t = np.full(shape, np.inf)
    surface = np.full(shape, NOTHING, dtype=np.int32)
    face_axis = np.full(shape, 2, dtype=np.int8)
    dz = rays[..., 2]
    with np.errstate(divide="ignore", invalid="ignore"):
        t_floor = np.where(dz < -1e-12, -origin[2] / dz, np.inf)
    floor_hit = (t_floor > 0) & np.isfinite(t_floor)
    best_t[floor_hit] = t_floor[floor_hit]
    surface[floor_hit] = FLOOR
    for index, box in enumerate(boxes):
        t_box, axis = _slab(origin, rays, box)
        closer = t_box < best_t
        best_t[closer] = t_box[closer]
        surface[closer] = index
        face_axis[closer] = axis[closer]
    return best_t, surface, face_axis


def _slab(origin: np.ndarray, rays: np.ndarray, box: Box) -> tuple[np.ndarray, np.ndarray]:
    """Entry parameter of each ray into the box (inf if it misses) and the axis of the entry face."""
    lows = (box.x0, box.y0, 0.0)
    highs = (box.x1, box.y1, box.height)
    t_enter = np.full(rays.shape[:2], -np.inf)
    t_exit = np.full(rays.shape[:2], np.inf)
    axis = np.zeros(rays.shape[:2], dtype=np.int8)
    for k in range(3):
        d = rays[..., k]
        with np.errstate(divide="ignore", invalid="ignore"):
            t1 = (lows[k] - origin[k]) / d
            t2 = (highs[k] - origin[k]) / d
        parallel = np.abs(d) < 1e-12
        inside = (origin[k] >= lows[k]) & (origin[k] <= highs[k])
        near = np.where(parallel, np.where(inside, -np.inf, np.inf), np.minimum(t1, t2))
        far = np.where(parallel, np.where(inside, np.inf, -np.inf), np.maximum(t1, t2))
        later = near > t_enter
        axis = np.where(later, np.int8(k), axis)
        t_enter = np.maximum(t_enter, near)
        t_exit = np.minimum(t_exit, far)
    hit = (t_enter <= t_exit) & (t_enter > 0)
    return np.where(hit, t_enter, np.inf), axis


def _hash(ix: np.ndarray, iy: np.ndarray, salt: float) -> np.ndarray:
    value = np.sin(ix * 127.1 + iy * 311.7 + salt * 74.7) * 43758.5453
    return value - np.floor(value)


def _value_noise(a: np.ndarray, b: np.ndarray, cell: float, salt: float) -> np.ndarray:
    fa, fb = a / cell, b / cell
    ia, ib = np.floor(fa), np.floor(fb)
    ta, tb = fa - ia, fb - ib
    ta, tb = ta * ta * (3 - 2 * ta), tb * tb * (3 - 2 * tb)
    v00, v10 = _hash(ia, ib, salt), _hash(ia + 1, ib, salt)
    v01, v11 = _hash(ia, ib + 1, salt), _hash(ia + 1, ib + 1, salt)
    return (v00 * (1 - ta) + v10 * ta) * (1 - tb) + (v01 * (1 - ta) + v11 * ta) * tb


def _texture(points: np.ndarray, surface: np.ndarray, face_axis: np.ndarray, texel_m: float,
             seed: int) -> np.ndarray:
    """Grey value 0..255 of the surface at each hit point: two octaves of value noise on the face's own plane."""
    x, y, z = points[..., 0], points[..., 1], points[..., 2]
    a = np.where(face_axis == 0, y, x)
    b = np.where(face_axis == 2, y, z)
    salt = seed * 1.618 + np.where(surface == FLOOR, 0.0, surface * 3.1 + face_axis * 0.7 + 5.0)
    fine = _value_noise(a, b, texel_m, salt)
    finer = _value_noise(a, b, texel_m / 2.3, salt + 11.0)
    coarse = _value_noise(a, b, texel_m * 8, salt + 23.0)
    grey = 40 + 120 * (0.55 * fine + 0.25 * finer + 0.2 * coarse)
    grey = grey + np.where(surface == FLOOR, 0.0, 40.0)     # boxes a little brighter than the floor
    return np.where(surface == NOTHING, 0.0, grey)


def _render_view(rig: StereoRig, origin: np.ndarray, boxes: tuple[Box, ...], texel_m: float, seed: int):
    rays = pixel_rays(rig)
    t, surface, face_axis = _cast(origin, rays, boxes)
    finite = np.isfinite(t)
    points = origin + np.where(finite, t, np.nan)[..., None] * rays
    grey = _texture(np.nan_to_num(points), surface, face_axis, texel_m, seed)
    return grey, surface, points, np.where(finite, t, np.nan)


def render_pair(rig: StereoRig, boxes: tuple[Box, ...] | list[Box] = (), *, seed: int = 0, noise_grey: float = 1.5,
                texel_m: float = 0.02, noise_seed: int | None = None) -> RenderedPair:
    """Render the left and right images of ``boxes`` on the floor, and the left image's truth.

    ``seed`` fixes the surface texture (the same for the scene with and without boxes, so an empty-scene reference
    rendered with the same seed matches); ``noise_seed`` draws the sensor noise (``noise_grey`` grey levels rms).
    """
    boxes = tuple(boxes)
    rotation = _rotation(rig.pose)
    head = np.array(rig.pose.position, dtype=np.float64)
    x_axis = rotation[:, 0]
    left_origin = head - x_axis * rig.baseline_m / 2
    right_origin = head + x_axis * rig.baseline_m / 2
    left_grey, surface, points, t_left = _render_view(rig, left_origin, boxes, texel_m, seed)
    right_grey, _, _, _ = _render_view(rig, right_origin, boxes, texel_m, seed)
    # t is the head-frame Z because every ray has head-frame z component 1
    disparity = rig.focal_px * rig.baseline_m / t_left
    rng = np.random.default_rng(noise_seed if noise_seed is not None else seed + 1)
    left = np.clip(left_grey + rng.normal(0, noise_grey, left_grey.shape), 0, 255).astype(np.uint8)
    right = np.clip(right_grey + rng.normal(0, noise_grey, right_grey.shape), 0, 255).astype(np.uint8)
    return RenderedPair(left, right, disparity, surface, points, rig, boxes)


def ceiling_rig(position=(2.0, 2.0, 3.0), target=(2.0, 3.0, 0.0), width: int = 320, height: int = 240,
                focal_px: float = 260.0, baseline_m: float = 0.12) -> StereoRig:
    """A head hung from the ceiling looking down into the cell (seed 000 §4: 'stereo camera can be hang on
    ceiling'), image up towards +y."""
    pose = StereoPose.looking_at(tuple(position), tuple(target), up=(0.0, 0.0, 1.0)) \
        if (position[0], position[1]) != (target[0], target[1]) else \
        StereoPose.looking_at(tuple(position), tuple(target), up=(0.0, 1.0, 0.0))
    return StereoRig(focal_px, baseline_m, width, height, pose)


def tilted_rig(position=(0.0, 0.0, 1.0), heading_deg: float = 0.0, theta_c_deg: float = 45.0, width: int = 256,
               height: int = 192, focal_px: float = 140.0, baseline_m: float = 0.15) -> StereoRig:
    """Seed 003's head on a mobile machine: at ``position`` (height h_c = position z), optical axis theta_c from the
    vertical, looking along ``heading_deg`` in the floor plane. Defaults: h_c = 1 m, theta_c = 45 deg, cameras 15 cm
    apart, 256 pixels across with c = 140 px (4.8 mm lens on a 2/3 in. CCD, seed 003 §6.1)."""
    heading = np.radians(heading_deg)
    theta = np.radians(theta_c_deg)
    forward = np.array([np.cos(heading), np.sin(heading), 0.0])
    direction = forward * np.sin(theta) - np.array([0.0, 0.0, 1.0]) * np.cos(theta)
    target = np.array(position, dtype=np.float64) + direction
    pose = StereoPose.looking_at(tuple(float(v) for v in position), tuple(float(v) for v in target))
    return StereoRig(focal_px, baseline_m, width, height, pose)
