"""Shared scenes for the seed 001 perception tests: the cell of ``workcell/cells/seed001.toml`` seen by the
seed's camera mount (2.5 m high, 0.9 m behind the robot, 45 degrees down, 110 x 70 degrees field of view)."""
from __future__ import annotations

import math

import numpy as np

from models.grid import Grid
from perception_adapters.camera_pose import Intrinsics, seed001_mount
from perception_adapters.depth_change import DepthChangeAdapter, DepthChangeConfig
from workcell.sim.depth_camera import DepthCamera, DepthNoise, Room

ROOM = Room(-3.0, 3.0, -0.4, 6.0, 3.0)
GRID = Grid(-3.0, -0.4, 3.0, 6.0, 0.2)
ROBOT = (0.0, 0.0, 0.0)


def camera(width: int = 672, height: int = 376, noise: DepthNoise | None = None) -> DepthCamera:
    return DepthCamera(Intrinsics.from_fov(width, height), seed001_mount(), noise or DepthNoise())


def adapter(cam: DepthCamera, rng, config: DepthChangeConfig | None = None, n_reference: int = 3,
            room: Room = ROOM) -> DepthChangeAdapter:
    ad = DepthChangeAdapter("cam1", GRID, cam.intrinsics, cam.pose, ROBOT, config)
    ad.record_reference(np.stack([cam.render(room, [], rng).xyz for _ in range(n_reference)]))
    return ad


def bits(mask: int) -> int:
    return bin(mask).count("1")


def visible_floor_cells(cam: DepthCamera, frame, grid: Grid = GRID) -> int:
    """Ground truth: cells in which at least one pixel's true first hit is the floor (z = 0 in the cell frame)."""
    pts = cam.pose.to_cell(cam.intrinsics.rays() * frame.depth_true[..., None])
    floor = (frame.object_index == -1) & (np.abs(pts[..., 2]) < 1e-3)
    mask = 0
    for x, y in pts[floor][:, :2]:
        i = grid.cell_index(float(x), float(y))
        if i is not None:
            mask |= 1 << i
    return mask


def true_nearest_distance(cam: DepthCamera, frame, index: int, robot=ROBOT) -> float:
    """Ground truth for eq. 9-10: the smallest 3D distance from the robot centre to the object's visible surface."""
    pts = cam.pose.to_cell(cam.intrinsics.rays()[frame.object_index == index] *
                           frame.depth_true[frame.object_index == index][:, None])
    return float(np.sqrt(((pts - np.asarray(robot)) ** 2).sum(axis=1)).min())


def horizontal_gap(obj, robot=ROBOT) -> float:
    """Ground truth: horizontal distance from the robot centre to the object's footprint."""
    if hasattr(obj, "radius"):
        return math.hypot(obj.x - robot[0], obj.y - robot[1]) - obj.radius
    corners = obj.footprint()
    from models.geometry import Shape, point_distance
    return point_distance(Shape.hull([tuple(c) for c in corners]), robot[0], robot[1])
