"""Rendered cone-mirror omni images of known scenes (seed 000 §2.1-2.2), with the truth the tests check against.

A forward model, written independently of the adapter's inverse: each omni-image pixel is turned into a viewing
ray (azimuth from its image angle, elevation from its radius in the mirror's annulus) and the ray is traced against
upright cylinders standing on the floor (people, trolleys) in front of a textured background. The nearest
cylinder wins, so occlusion is rendered. The truth is each object's disc on the floor and the exact azimuth
interval it subtends from each camera.
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

TWO_PI = 2 * math.pi


@dataclass(frozen=True)
class Cylinder:
    """An upright object on the floor: a disc of ``radius`` at (x, y), ``height`` tall, of brightness ``shade``."""

    x: float
    y: float
    radius: float = 0.25
    height: float = 1.7
    shade: float = 40.0


@dataclass(frozen=True)
class OmniRig:
    """A cone-mirror camera standing on the floor (seed 000 Table 3: about 1 m high)."""

    x: float
    y: float
    height_m: float = 1.0
    azimuth0_rad: float = 0.0
    direction: int = 1
    size: int = 480                 # square omni image, pixels
    r_inner: float = 40.0
    r_outer: float = 230.0
    elevation_inner_rad: float = math.radians(-45)   # the mirror's inner ring looks down
    elevation_outer_rad: float = math.radians(35)    # its outer ring looks up

    @property
    def centre(self) -> tuple[float, float]:
        return ((self.size - 1) / 2, (self.size - 1) / 2)

    def true_zone(self, obj: Cylinder) -> tuple[float, float]:
        """(centre azimuth, half width) of the disc seen from this camera, exact: asin(radius / distance)."""
        dx, dy = obj.x - self.x, obj.y - self.y
        dist = math.hypot(dx, dy)
        if dist <= obj.radius:
            return (math.atan2(dy, dx) % TWO_PI, math.pi)
        return (math.atan2(dy, dx) % TWO_PI, math.asin(obj.radius / dist))


def _background(azimuth: np.ndarray, elevation: np.ndarray) -> np.ndarray:
    """A fixed textured surround: walls with vertical structure and a brighter ceiling band."""
    return (150 + 30 * np.sin(5 * azimuth) + 20 * np.sin(23 * azimuth + 2.0)
            + 25 * np.tanh(4 * elevation))


def render(rig: OmniRig, objects: list[Cylinder], *, noise_sigma: float = 2.0, gain: float = 1.0,
           seed: int = 0) -> np.ndarray:
    """One uint8 omni image of the scene: grey levels, zero outside the mirror's annulus."""
    cx, cy = rig.centre
    ys, xs = np.mgrid[0:rig.size, 0:rig.size].astype(np.float64)
    image_angle = np.arctan2(ys - cy, xs - cx) % TWO_PI
    radius = np.hypot(xs - cx, ys - cy)
    on_mirror = (radius >= rig.r_inner) & (radius <= rig.r_outer)
    fraction = (radius - rig.r_inner) / (rig.r_outer - rig.r_inner)
    elevation = rig.elevation_inner_rad + fraction * (rig.elevation_outer_rad - rig.elevation_inner_rad)
    azimuth = (rig.azimuth0_rad + rig.direction * image_angle) % TWO_PI

    picture = _background(azimuth, elevation)
    nearest = np.full(picture.shape, np.inf)
    ux, uy = np.cos(azimuth), np.sin(azimuth)
    for obj in objects:
        px, py = obj.x - rig.x, obj.y - rig.y
        along = px * ux + py * uy
        across2 = px * px + py * py - along * along
        hit = across2 <= obj.radius ** 2
        t_hit = along - np.sqrt(np.clip(obj.radius ** 2 - across2, 0, None))
        t_hit = np.where(hit & (t_hit > 1e-3), t_hit, np.inf)
        bottom = np.arctan2(-rig.height_m, t_hit)
        top = np.arctan2(obj.height - rig.height_m, t_hit)
        seen = np.isfinite(t_hit) & (elevation >= bottom) & (elevation <= top) & (t_hit < nearest)
        texture = obj.shade + 10 * np.sin(9 * elevation)
        picture = np.where(seen, texture, picture)
        nearest = np.where(seen, t_hit, nearest)

    rng = np.random.default_rng(seed)
    picture = gain * picture + rng.normal(0.0, noise_sigma, picture.shape)
    picture = np.where(on_mirror, picture, 0.0)
    return np.clip(np.rint(picture), 0, 255).astype(np.uint8)
