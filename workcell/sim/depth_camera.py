"""A virtual depth camera: a room (floor, walls, ceiling) with boxes and cylinders in it, ray-cast into an XYZ point
cloud in the camera frame, with stereo-like noise and NaN speckle and regions (seed 001 §3.2: the ZED's point
cloud, NaNs "at the edges of the recording", noise growing with resolution and distance).

Usage::

    cam = DepthCamera(Intrinsics.from_fov(672, 376), seed001_mount())
    room = Room(-4, 4, -1.5, 6, 3.0)
    scene = [person(0.5, 2.0), trolley(-1.5, 3.0)]
    frame = cam.render(room, scene, rng=np.random.default_rng(1))   # frame.xyz: (376, 672, 3) float32
    reference = cam.render(room, [], rng=...)                          # the empty-room reference recording

Everything is deterministic given the numpy Generator. Geometry is in the cell frame (x, y on the floor, z up).
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from perception_adapters.camera_pose import CameraPose, Intrinsics

MIN_RANGE_M = 0.2    # seed 001 §3.1: the ZED's depth range is 0.2 - 20 m; outside it the camera reports NaN
MAX_RANGE_M = 20.0


@dataclass(frozen=True)
class Room:
    """An empty rectangular room: floor z = 0, four walls and a ceiling at ``height``."""

    xmin: float
    xmax: float
    ymin: float
    ymax: float
    height: float = 3.0


@dataclass(frozen=True)
class Box:
    """A box standing on the floor (or raised by ``z0``), centred at (x, y), rotated by ``yaw`` about z."""

    x: float
    y: float
    length: float
    width: float
    height: float
    yaw: float = 0.0
    z0: float = 0.0
    label: str = "box"

    def footprint(self) -> np.ndarray:
        """(4, 2) floor corners in the cell frame."""
        c, s = math.cos(self.yaw), math.sin(self.yaw)
        hx, hy = self.length / 2, self.width / 2
        local = np.array([[-hx, -hy], [hx, -hy], [hx, hy], [-hx, hy]])
        return local @ np.array([[c, s], [-s, c]]) + (self.x, self.y)


@dataclass(frozen=True)
class Cylinder:
    """An upright cylinder standing on the floor (or raised by ``z0``): a person's body, a post."""

    x: float
    y: float
    radius: float
    height: float
    z0: float = 0.0
    label: str = "cylinder"

    def footprint(self, n: int = 16) -> np.ndarray:
        a = np.linspace(0, 2 * math.pi, n, endpoint=False)
        return np.column_stack([self.x + self.radius * np.cos(a), self.y + self.radius * np.sin(a)])


def person(x: float, y: float, height: float = 1.75, radius: float = 0.25) -> Cylinder:
    """A standing person as a cylinder (shoulder width ~0.5 m)."""
    return Cylinder(x, y, radius, height, label="person")


def trolley(x: float, y: float, length: float = 1.0, width: float = 0.6, height: float = 0.5,
            yaw: float = 0.0) -> Box:
    """A supply trolley as a box (seed 001's trolley is a low autonomous cart)."""
    return Box(x, y, length, width, height, yaw, label="trolley")


@dataclass(frozen=True)
class DepthNoise:
    """Stereo-like depth noise and invalid pixels.

    - ``sigma_per_m2``: depth noise standard deviation sigma_z = k z^2 (stereo error grows with the square of range).
    - ``speckle_rate``: fraction of pixels that start a NaN speckle (a 1-3 px hole, as stereo matching failures).
    - ``halo_rate``: fraction of speckles whose 1-px ring gets a wrong depth (+-0.3..0.9 m) instead: the "flying
      pixels" at the border of a matching failure, which make tiny spurious change blobs.
    - ``edge_nan_px``: NaN band at the left image edge (no stereo match there; seed 001 §3.2: NaNs "tended to occur
      at the edges of the recording").
    """

    sigma_per_m2: float = 0.002
    speckle_rate: float = 0.002
    halo_rate: float = 0.5
    edge_nan_px: int = 8

    @staticmethod
    def none() -> "DepthNoise":
        return DepthNoise(0.0, 0.0, 0.0, 0)


@dataclass
class DepthFrame:
    """One rendered frame: the point cloud and the ground truth behind it."""

    xyz: np.ndarray           # (H, W, 3) float32 camera frame, NaN where the camera reports nothing
    object_index: np.ndarray  # (H, W) int16: index into the scene list of the surface hit, -1 room, -2 nothing
    depth_true: np.ndarray    # (H, W) float32 noise-free z


@dataclass
class DepthCamera:
    intrinsics: Intrinsics
    pose: CameraPose
    noise: DepthNoise = field(default_factory=DepthNoise)

    def _rays_cell(self) -> np.ndarray:
        """(H*W, 3) ray directions in the cell frame, scaled so that the camera-frame z component is 1."""
        return self.intrinsics.rays().reshape(-1, 3).astype(np.float64) @ self.pose.rotation.T

    def trace(self, room: Room, scene) -> tuple[np.ndarray, np.ndarray]:
        """Noise-free z (camera frame) per pixel and the index of what each ray hits first."""
        d = self._rays_cell()
        o = self.pose.position
        t = _room_exit(o, d, room)
        hit = np.full(t.shape, -1, np.int16)
        hit[~np.isfinite(t)] = -2
        for k, obj in enumerate(scene):
            tk = _box_hit(o, d, obj) if isinstance(obj, Box) else _cylinder_hit(o, d, obj)
            closer = tk < t
            t = np.where(closer, tk, t)
            hit[closer] = k
        shape = (self.intrinsics.height, self.intrinsics.width)
        return t.reshape(shape).astype(np.float32), hit.reshape(shape)

    def render(self, room: Room, scene=(), rng: np.random.Generator | None = None,
               nan_regions=(), noise: DepthNoise | None = None) -> DepthFrame:
        """Render the scene; ``nan_regions`` are image rectangles (x0, y0, x1, y1) forced to NaN (e.g. a glare)."""
        noise = self.noise if noise is None else noise
        rng = rng if rng is not None else np.random.default_rng(0)
        z_true, hit = self.trace(room, list(scene))
        z = z_true.astype(np.float64)
        if noise.sigma_per_m2 > 0:
            z = z + rng.standard_normal(z.shape) * noise.sigma_per_m2 * z * z
        z = _apply_speckle(z, noise, rng)
        z[(z < MIN_RANGE_M) | (z > MAX_RANGE_M)] = np.nan
        if noise.edge_nan_px > 0:
            z[:, : noise.edge_nan_px] = np.nan
        for x0, y0, x1, y1 in nan_regions:
            z[max(y0, 0): y1, max(x0, 0): x1] = np.nan
        xyz = self.intrinsics.rays() * z.astype(np.float32)[..., None]
        return DepthFrame(xyz.astype(np.float32), hit, z_true)

    def image_box(self, room: Room, scene, index: int) -> tuple[int, int, int, int] | None:
        """Bounding box (x, y, w, h) of the pixels where scene[index] is the first surface hit, or None."""
        _, hit = self.trace(room, list(scene))
        ys, xs = np.nonzero(hit == index)
        if xs.size == 0:
            return None
        return (int(xs.min()), int(ys.min()), int(xs.max() - xs.min() + 1), int(ys.max() - ys.min() + 1))


def _room_exit(o: np.ndarray, d: np.ndarray, room: Room) -> np.ndarray:
    """Ray parameter where each ray leaves the room through a wall, the floor or the ceiling (camera inside)."""
    bounds = ((room.xmin, room.xmax), (room.ymin, room.ymax), (0.0, room.height))
    t = np.full(d.shape[0], np.inf)
    with np.errstate(divide="ignore", invalid="ignore"):
        for axis, (lo, hi) in enumerate(bounds):
            da = d[:, axis]
            ta = np.where(da > 1e-12, (hi - o[axis]) / da, np.where(da < -1e-12, (lo - o[axis]) / da, np.inf))
            t = np.minimum(t, np.where(ta > 0, ta, np.inf))
    return t


def _box_hit(o: np.ndarray, d: np.ndarray, box: Box) -> np.ndarray:
    """Slab test in the box's own frame; inf where the ray misses (the camera is never inside a box)."""
    c, s = math.cos(box.yaw), math.sin(box.yaw)
    ox, oy = o[0] - box.x, o[1] - box.y
    lo = np.array([c * ox + s * oy, -s * ox + c * oy, o[2]])
    ld = np.column_stack([c * d[:, 0] + s * d[:, 1], -s * d[:, 0] + c * d[:, 1], d[:, 2]])
    half = ((-box.length / 2, box.length / 2), (-box.width / 2, box.width / 2), (box.z0, box.z0 + box.height))
    t_near = np.full(d.shape[0], -np.inf)
    t_far = np.full(d.shape[0], np.inf)
    with np.errstate(divide="ignore", invalid="ignore"):
        for axis, (a, b) in enumerate(half):
            da = ld[:, axis]
            t1, t2 = (a - lo[axis]) / da, (b - lo[axis]) / da
            parallel = np.abs(da) < 1e-12
            inside = (lo[axis] >= a) & (lo[axis] <= b)
            t1 = np.where(parallel, np.where(inside, -np.inf, np.inf), t1)
            t2 = np.where(parallel, np.where(inside, np.inf, -np.inf), t2)
            t_near = np.maximum(t_near, np.minimum(t1, t2))
            t_far = np.minimum(t_far, np.maximum(t1, t2))
    return np.where((t_near <= t_far) & (t_near > 0), t_near, np.inf)


def _cylinder_hit(o: np.ndarray, d: np.ndarray, cyl: Cylinder) -> np.ndarray:
    """First hit of each ray with an upright cylinder's side or top disc; inf where it misses."""
    ox, oy = o[0] - cyl.x, o[1] - cyl.y
    a = d[:, 0] ** 2 + d[:, 1] ** 2
    b = 2 * (ox * d[:, 0] + oy * d[:, 1])
    c = ox * ox + oy * oy - cyl.radius ** 2
    disc = b * b - 4 * a * c
    with np.errstate(divide="ignore", invalid="ignore"):
        t_side = np.where(disc >= 0, (-b - np.sqrt(np.maximum(disc, 0))) / (2 * a), np.inf)
        z_side = o[2] + t_side * d[:, 2]
        side_ok = (t_side > 0) & (z_side >= cyl.z0) & (z_side <= cyl.z0 + cyl.height)
        top = cyl.z0 + cyl.height
        t_top = np.where(np.abs(d[:, 2]) > 1e-12, (top - o[2]) / d[:, 2], np.inf)
        px, py = ox + t_top * d[:, 0], oy + t_top * d[:, 1]
        top_ok = (t_top > 0) & (px * px + py * py <= cyl.radius ** 2)
    return np.minimum(np.where(side_ok, t_side, np.inf), np.where(top_ok, t_top, np.inf))


def _apply_speckle(z: np.ndarray, noise: DepthNoise, rng: np.random.Generator) -> np.ndarray:
    """NaN speckle (a hole of 1, 5 or 9 px: Manhattan radius 0, 1 or 2 within a 3x3 patch) and, around some of the
    holes, the rest of the 3x3 patch at a wrong depth (+-0.3..0.9 m: flying pixels)."""
    if noise.speckle_rate <= 0:
        return z
    h, w = z.shape
    n = rng.binomial(h * w, noise.speckle_rate)
    ys, xs = rng.integers(0, h, n), rng.integers(0, w, n)
    sizes = rng.integers(1, 4, n)
    halo = rng.random(n) < noise.halo_rate
    out = z.copy()
    for dy in (-1, 0, 1):
        for dx in (-1, 0, 1):
            yy, xx = np.clip(ys + dy, 0, h - 1), np.clip(xs + dx, 0, w - 1)
            flying = ((abs(dy) + abs(dx)) >= sizes) & halo
            err = rng.uniform(0.3, 0.9, n) * rng.choice([-1.0, 1.0], n)
            out[yy[flying], xx[flying]] = z[yy[flying], xx[flying]] + err[flying]
    for dy in (-1, 0, 1):
        for dx in (-1, 0, 1):
            hole = (abs(dy) + abs(dx)) < sizes
            yy, xx = np.clip(ys + dy, 0, h - 1), np.clip(xs + dx, 0, w - 1)
            out[yy[hole], xx[hole]] = np.nan
    return out
