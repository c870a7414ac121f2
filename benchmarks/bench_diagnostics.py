"""Sensor-fault stages (perception_adapters/diagnostics.py): cost per frame and false alarms on live frames.

Run by ``make bench-diagnostics``. Frames come from the simulator's ZED-like camera (sigma = 0.002 z^2) looking at the
seed 001 cell with people walking; RGB frames are the HOG glue's renders' statistics (a noisy background, sensor
noise sigma 1.5). Medians over the frames; false alarms count unhealthy verdicts on healthy, live frames after the
window is full.
"""
from __future__ import annotations

import math
import statistics
import time
import warnings

import numpy as np

from kernel import CellConfig
from perception_adapters.camera_pose import CameraPose, Intrinsics
from perception_adapters.diagnostics import BlindedImage, FrozenStream, InvalidFraction, StaticStructure, person_boxes
from workcell.scenario import CELLS
from workcell.sim import depth_camera as sim

ROOM = sim.Room(-3.0, 3.0, -1.0, 6.0, 3.0)
NOISE = sim.DepthNoise(sigma_per_m2=0.002, speckle_rate=0.0, halo_rate=0.0, edge_nan_px=8)


def run(width: int, height: int, n: int = 60) -> dict:
    cfg = CellConfig.from_toml((CELLS / "seed001.toml").read_text())
    intrinsics = Intrinsics.from_fov(width, height)
    pose = CameraPose.looking((0.0, -0.9, 2.5), math.radians(90.0), math.radians(45.0))
    cam = sim.DepthCamera(intrinsics, pose, NOISE)
    rng = np.random.default_rng(1)
    with np.errstate(all="ignore"), warnings.catch_warnings():
        warnings.simplefilter("ignore", RuntimeWarning)   # the NaN edge band stays NaN
        ref = np.nanmedian(np.stack([cam.render(ROOM, [], rng=rng).xyz for _ in range(3)]), axis=0)[..., 2]
    stages = {"frozen": FrozenStream(window=3), "moved": StaticStructure(ref), "blinded": InvalidFraction(ref)}
    rgb = {"frozen_rgb": FrozenStream(window=3, min_noise=0.25),
           "blinded_rgb": BlindedImage(person_boxes(cfg.grid, intrinsics, pose))}
    cost = {k: [] for k in [*stages, *rgb]}
    alarms = {k: 0 for k in cost}
    for i in range(n):
        walkers = [sim.person(0.5 + 0.02 * i, 5.5 - 0.05 * i), sim.person(-1.5, 1.0 + 0.04 * i)]
        z = cam.render(ROOM, walkers, rng=rng).xyz[..., 2]
        image = np.clip(rng.uniform(90, 170) + rng.normal(0, 8, (height, width)), 0, 255).astype(np.uint8)
        for name, stage in stages.items():
            t0 = time.perf_counter()
            finding = stage.observe(z)
            cost[name].append(time.perf_counter() - t0)
            alarms[name] += (not finding.healthy) and i >= 3
        for name, stage in rgb.items():
            t0 = time.perf_counter()
            finding = stage.observe(image)
            cost[name].append(time.perf_counter() - t0)
            alarms[name] += (not finding.healthy) and i >= 3
    return {k: (statistics.median(v) * 1e3, alarms[k], n - 3) for k, v in cost.items()}


def main() -> None:
    print("stage          resolution   median ms/frame   false alarms / live frames")
    for w, h in ((336, 188), (672, 376)):
        for name, (ms, bad, live) in run(w, h).items():
            print(f"{name:<14} {w}x{h:<8} {ms:10.3f}        {bad} / {live}")


if __name__ == "__main__":
    main()
