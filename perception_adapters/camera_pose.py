"""Camera geometry for the depth and RGB adapters: pinhole intrinsics and a rigid camera pose.

Frames:
- *camera frame* (OpenCV convention): x to the right of the image, y down the image, z along the optical axis.
  A point cloud pixel (u, v) with depth z is ``z * ((u - cx) / fx, (v - cy) / fy, 1)``.
- *cell frame*: x, y on the floor (metres, the frame of ``models.grid.Grid``), z up, the floor at z = 0.

``CameraPose`` maps camera-frame points to the cell frame: ``p_cell = R @ p_cam + t``; the columns of R are the
camera's right, down and forward axes written in the cell frame, and t is the camera centre.

Seed 001 §3.2 mounts the camera 2.5 m above the floor, 0.9 m behind the robotic workplace, pitched down 45 degrees,
with its x axis parallel to the robot's (eq. 11-12); ``seed001_mount`` builds that pose and
``seed001_robot_in_camera`` gives the robot centre in the camera frame in closed form (x1 = 0, y1, z1).
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field

import cv2
import numpy as np

SEED001_HEIGHT_M = 2.5        # seed 001 §3.2: "The camera is 2.5 m above the ground"
SEED001_BEHIND_M = 0.9        # "... and 0.9 m behind the robotic workplace"
SEED001_PITCH_DEG = 45.0      # "... and, in addition, is rotated at an angle of 45 degrees"
SEED001_HFOV_DEG = 110.0      # seed 001 §3.1, ZED field of view 110 x 70 degrees (horizontal x vertical)
SEED001_VFOV_DEG = 70.0


@dataclass(frozen=True)
class Intrinsics:
    """Pinhole intrinsics of a (rectified) camera: image size in pixels, focal lengths and principal point."""

    width: int
    height: int
    fx: float
    fy: float
    cx: float
    cy: float
    _rays: np.ndarray | None = field(default=None, repr=False, compare=False)

    def __post_init__(self) -> None:
        if not (isinstance(self.width, int) and isinstance(self.height, int) and self.width > 0 and self.height > 0):
            raise ValueError("image width and height must be positive integers")
        for name in ("fx", "fy", "cx", "cy"):
            if not math.isfinite(getattr(self, name)):
                raise ValueError(f"{name} must be finite")
        if self.fx <= 0 or self.fy <= 0:
            raise ValueError("focal lengths must be > 0")

    @staticmethod
    def from_fov(width: int, height: int, hfov_deg: float = SEED001_HFOV_DEG,
                 vfov_deg: float = SEED001_VFOV_DEG) -> "Intrinsics":
        """Intrinsics of an ideal pinhole with the given fields of view, principal point at the image centre."""
        fx = (width / 2) / math.tan(math.radians(hfov_deg) / 2)
        fy = (height / 2) / math.tan(math.radians(vfov_deg) / 2)
        return Intrinsics(width, height, fx, fy, (width - 1) / 2, (height - 1) / 2)

    @property
    def focal_px(self) -> float:
        """Geometric mean focal length, for converting a physical size at a distance into pixels."""
        return math.sqrt(self.fx * self.fy)

    def rays(self) -> np.ndarray:
        """(H, W, 3) float32 camera-frame ray per pixel, scaled so that its z component is 1 (cached)."""
        if self._rays is None:
            u = (np.arange(self.width, dtype=np.float64) - self.cx) / self.fx
            v = (np.arange(self.height, dtype=np.float64) - self.cy) / self.fy
            rays = np.empty((self.height, self.width, 3), np.float32)
            rays[..., 0] = u[None, :]
            rays[..., 1] = v[:, None]
            rays[..., 2] = 1.0
            object.__setattr__(self, "_rays", rays)
        return self._rays

    def xyz_from_depth(self, depth: np.ndarray) -> np.ndarray:
        """A depth map (H, W) of z distances in metres -> (H, W, 3) float32 point cloud in the camera frame."""
        depth = np.asarray(depth)
        if depth.shape != (self.height, self.width):
            raise ValueError(f"depth map must have shape {(self.height, self.width)}, got {depth.shape}")
        if depth.dtype not in (np.float32, np.float64):
            raise ValueError(f"depth map must be float32/float64 metres, got {depth.dtype}")
        return self.rays() * depth.astype(np.float32)[..., None]

    def project(self, points_cam: np.ndarray) -> np.ndarray:
        """(N, 3) camera-frame points -> (N, 2) pixel coordinates (u, v); points behind the camera give NaN."""
        p = np.asarray(points_cam, dtype=np.float64).reshape(-1, 3)
        with np.errstate(divide="ignore", invalid="ignore"):
            z = np.where(p[:, 2] > 1e-9, p[:, 2], np.nan)
            return np.stack([self.fx * p[:, 0] / z + self.cx, self.fy * p[:, 1] / z + self.cy], axis=1)

    def scaled(self, width: int, height: int) -> "Intrinsics":
        """The same optics sampled at another resolution (the ZED's modes share one lens)."""
        sx, sy = width / self.width, height / self.height
        return Intrinsics(width, height, self.fx * sx, self.fy * sy, (self.cx + 0.5) * sx - 0.5,
                          (self.cy + 0.5) * sy - 0.5)


@dataclass(frozen=True)
class CameraPose:
    """Rigid camera pose: ``p_cell = rotation @ p_cam + position`` (rotation columns: right, down, forward)."""

    rotation: np.ndarray
    position: np.ndarray

    def __post_init__(self) -> None:
        r = np.asarray(self.rotation, dtype=np.float64)
        t = np.asarray(self.position, dtype=np.float64).reshape(3)
        if r.shape != (3, 3) or not np.all(np.isfinite(r)) or not np.all(np.isfinite(t)):
            raise ValueError("pose needs a finite 3x3 rotation and a finite position")
        if not np.allclose(r.T @ r, np.eye(3), atol=1e-6) or np.linalg.det(r) < 0:
            raise ValueError("pose rotation must be a proper rotation matrix")
        object.__setattr__(self, "rotation", r)
        object.__setattr__(self, "position", t)

    @staticmethod
    def looking(position, yaw_rad: float, pitch_down_rad: float) -> "CameraPose":
        """Camera at ``position`` (cell frame), optical axis heading ``yaw_rad`` (from +x towards +y) in the floor
        plane and tilted down by ``pitch_down_rad``; image rows stay parallel to the floor (no roll)."""
        cy, sy = math.cos(yaw_rad), math.sin(yaw_rad)
        cp, sp = math.cos(pitch_down_rad), math.sin(pitch_down_rad)
        forward = np.array([cp * cy, cp * sy, -sp])
        right = np.array([sy, -cy, 0.0])
        down = np.cross(forward, right)
        return CameraPose(np.column_stack([right, down, forward]), np.asarray(position, dtype=np.float64))

    def to_cell(self, points_cam: np.ndarray) -> np.ndarray:
        """(..., 3) camera-frame points -> cell frame (float64)."""
        return _affine(points_cam, self.rotation, self.position)

    def to_camera(self, points_cell: np.ndarray) -> np.ndarray:
        """(..., 3) cell-frame points -> camera frame (float64)."""
        return _affine(points_cell, self.rotation.T, -self.rotation.T @ self.position)

    def floor_hits(self, rays_cam: np.ndarray) -> np.ndarray:
        """Where camera rays (..., 3) meet the floor plane z = 0, in the cell frame; NaN for rays that never do."""
        d = np.asarray(rays_cam, dtype=np.float64) @ self.rotation.T
        with np.errstate(divide="ignore", invalid="ignore"):
            t = np.where(d[..., 2] < -1e-9, -self.position[2] / d[..., 2], np.nan)
        return self.position + d * t[..., None]


def _affine(points, rotation: np.ndarray, offset: np.ndarray) -> np.ndarray:
    """rotation @ p + offset for every point; cv2.transform (numpy's matmul is slow for an inner size of 3)."""
    p = np.asarray(points, dtype=np.float64)
    flat = np.ascontiguousarray(p.reshape(-1, 1, 3))
    out = cv2.transform(flat, np.hstack([rotation, offset.reshape(3, 1)]))
    return out.reshape(p.shape)


def seed001_mount(robot_xy=(0.0, 0.0), yaw_rad: float = math.pi / 2, height_m: float = SEED001_HEIGHT_M,
                  behind_m: float = SEED001_BEHIND_M, pitch_deg: float = SEED001_PITCH_DEG) -> CameraPose:
    """Seed 001 §3.2 (Fig. 9): the camera ``behind_m`` behind the robot centre along the viewing direction,
    ``height_m`` above the floor, pitched down ``pitch_deg``; its x axis parallel to the robot's x axis when
    ``yaw_rad`` is 90 degrees (looking along +y)."""
    back = np.array([math.cos(yaw_rad), math.sin(yaw_rad)]) * behind_m
    position = (robot_xy[0] - back[0], robot_xy[1] - back[1], height_m)
    return CameraPose.looking(position, yaw_rad, math.radians(pitch_deg))


def seed001_robot_in_camera(robot_z_m: float = 0.0, height_m: float = SEED001_HEIGHT_M,
                            behind_m: float = SEED001_BEHIND_M, pitch_deg: float = SEED001_PITCH_DEG):
    """(x1, y1, z1): the robot centre in the camera frame, seed 001 eq. 11-12 written out with the tilt.

    x1 = 0 because the camera and robot x axes coincide; for a drop h = height - robot_z and a horizontal offset b,
    the tilted axes give y1 = h cos(a) - b sin(a) (down the image) and z1 = b cos(a) + h sin(a) (along the axis).
    """
    a = math.radians(pitch_deg)
    h = height_m - robot_z_m
    return (0.0, h * math.cos(a) - behind_m * math.sin(a), behind_m * math.cos(a) + h * math.sin(a))
