"""Depth-map repair (seed 002 §4, Fig. 7-8): local-statistics outliers, Telea inpainting, bilateral filter.

Seed 002 §4: "For each pixel, we computed the mean and standard deviation within a neighborhood n x n and zeroed any
pixel values that significantly deviated from the local mean, based on a predefined threshold. We then used the
Telea inpainting algorithm (Telea, 2004) to reconstruct the missing (zero) values by interpolating from nearby
valid pixels. Finally, a bilateral filter was applied to smooth the depth map while preserving important edge
details." The seed also notes that the steps "in some cases, introduced new artifacts".

Safety reading: an inpainted value is invented, not measured. The result therefore carries a ``measured`` mask
(the pixel's own measurement survived outlier removal); consumers must not treat an unmeasured pixel as evidence
that the view reached the floor (coverage), and the keypoint adapter by default reads depth only at measured
pixels. With no measured pixel at all the depth is NaN everywhere: unknown, never free.
"""
from __future__ import annotations

from dataclasses import dataclass

import cv2
import numpy as np


@dataclass(frozen=True)
class RepairSettings:
    window: int = 5                 # n of the n x n neighbourhood for the local statistics (odd)
    k_sigma: float = 2.5            # a pixel deviating from the local mean by more than k local std is an outlier
    min_deviation_m: float = 0.10   # ... and by more than this (sensor noise alone never zeroes a pixel)
    min_depth_m: float = 0.1        # valid measurement range of the depth sensor
    max_depth_m: float = 20.0
    inpaint_radius_px: int = 3
    bilateral_d_px: int = 5
    bilateral_sigma_depth_m: float = 0.10
    bilateral_sigma_space_px: float = 2.0

    def __post_init__(self) -> None:
        if self.window < 3 or self.window % 2 == 0:
            raise ValueError("repair window must be an odd integer >= 3")
        if not self.k_sigma > 0 or self.min_deviation_m < 0:
            raise ValueError("k_sigma must be > 0 and min_deviation_m >= 0")
        if not 0 < self.min_depth_m < self.max_depth_m:
            raise ValueError("depth range must satisfy 0 < min_depth_m < max_depth_m")
        if self.inpaint_radius_px < 1 or self.bilateral_d_px < 1:
            raise ValueError("inpaint radius and bilateral diameter must be >= 1 pixel")


@dataclass(frozen=True)
class RepairedDepth:
    depth: np.ndarray       # float32 metres; NaN only if nothing at all was measured
    measured: np.ndarray    # bool: the pixel's own measurement was valid and not an outlier
    outliers: np.ndarray    # bool: valid measurements zeroed by the local-statistics test
    missing: np.ndarray     # bool: no valid measurement in the input (0, NaN, inf, out of range)


def _checked(depth: object) -> np.ndarray:
    if not isinstance(depth, np.ndarray):
        raise ValueError("depth map must be a numpy array")
    if depth.ndim != 2 or min(depth.shape) < 1:
        raise ValueError(f"depth map must be a 2-D array, got shape {depth.shape}")
    if depth.dtype not in (np.float32, np.float64):
        raise ValueError(f"depth map must be float metres (float32/float64), got {depth.dtype}")
    return depth.astype(np.float32, copy=False)


def valid_measurements(depth: np.ndarray, settings: RepairSettings) -> np.ndarray:
    return np.isfinite(depth) & (depth >= settings.min_depth_m) & (depth <= settings.max_depth_m)


def local_outliers(depth: np.ndarray, valid: np.ndarray, settings: RepairSettings) -> np.ndarray:
    """Seed 002 §4 step 1: pixels deviating from their n x n neighbourhood's mean by more than k std.

    Statistics use valid pixels only (box filters of value, square and count), the pixel itself included.
    """
    n = settings.window
    weight = valid.astype(np.float64)
    values = np.where(valid, depth, 0.0).astype(np.float64)
    box = dict(ksize=(n, n), normalize=False, borderType=cv2.BORDER_CONSTANT)
    count = cv2.boxFilter(weight, -1, **box)
    total = cv2.boxFilter(values, -1, **box)
    squares = cv2.boxFilter(values * values, -1, **box)
    with np.errstate(invalid="ignore", divide="ignore"):
        mean = total / count
        std = np.sqrt(np.maximum(squares / count - mean * mean, 0.0))
    deviation = np.abs(values - mean)
    return valid & (count >= 3) & (deviation > settings.k_sigma * std) & (deviation > settings.min_deviation_m)


def telea_fill(depth: np.ndarray, measured: np.ndarray, settings: RepairSettings) -> np.ndarray:
    """Seed 002 §4 step 2: Telea inpainting of every unmeasured pixel; measured pixels keep their own value.

    OpenCV's inpaint returns unusable values for float32 input (checked with opencv-python-headless 4.14), so the
    depth is inpainted as uint16 with the sensor range spread over 0..65000 (0.3 mm steps at a 20 m range).
    """
    scale = 65000.0 / settings.max_depth_m
    quantised = np.where(measured, np.rint(depth * scale), 0).astype(np.uint16)
    holes = (~measured).astype(np.uint8)
    inpainted = cv2.inpaint(quantised, holes, settings.inpaint_radius_px, cv2.INPAINT_TELEA)
    return np.where(measured, depth, inpainted.astype(np.float32) / scale).astype(np.float32)


def repair_depth(depth: np.ndarray, settings: RepairSettings | None = None) -> RepairedDepth:
    """Seed 002 §4: outliers zeroed, holes filled by Telea inpainting, then a bilateral filter."""
    settings = settings or RepairSettings()
    depth = _checked(depth)
    valid = valid_measurements(depth, settings)
    outliers = local_outliers(depth, valid, settings)
    measured = valid & ~outliers
    if not measured.any():
        return RepairedDepth(np.full(depth.shape, np.nan, np.float32), measured, outliers, ~valid)
    filled = telea_fill(depth, measured, settings)
    smooth = cv2.bilateralFilter(filled, settings.bilateral_d_px, settings.bilateral_sigma_depth_m,
                                 settings.bilateral_sigma_space_px)
    return RepairedDepth(smooth, measured, outliers, ~valid)
