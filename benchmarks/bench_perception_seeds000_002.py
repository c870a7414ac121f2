"""Per-frame cost of the seed 000 / 002 adapters at their natural resolutions, against straightforward baselines,
and the keypoint pipeline's accuracy and filter delay on synthetic tracks (seed 002 Table 1, ISO 13855 T).

Run: python benchmarks/bench_perception_seeds000_002.py   (medians of repeated runs, all measured in this run)
"""
from __future__ import annotations

import math
import statistics
import sys
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

import numpy as np  # noqa: E402

from models.grid import Grid  # noqa: E402
from perception_adapters.geometry.omni_geometry import CameraPose, PanoramaGeometry  # noqa: E402
from perception_adapters.depth_repair import (RepairSettings, repair_depth, telea_fill,  # noqa: E402
                                              valid_measurements)
from perception_adapters.keypoint_fusion import (FusionSettings, KeypointFusionAdapter, PersonKeypoints,  # noqa: E402
                                                 StereoRig, window_mean)
from perception_adapters.omni import (OmniCamera, OmniPresenceAdapter, OmniSettings, column_runs,  # noqa: E402
                                      _as_gray)
from perception_adapters.people_gate import GateEvent, PeopleGate  # noqa: E402
from workcell.sim.keypoint_tracks import StereoHead, render_track, standing, straight  # noqa: E402
from workcell.sim.omni_scene import Cylinder, OmniRig, render  # noqa: E402

REPEATS = 15


def median_ms(fn, repeats: int = REPEATS) -> float:
    fn()                                       # warm-up (remap tables, caches)
    times = []
    for _ in range(repeats):
        start = time.perf_counter_ns()
        fn()
        times.append(time.perf_counter_ns() - start)
    return statistics.median(times) / 1e6


# -- omni ------------------------------------------------------------------------------------------------------

def omni_setup():
    grid = Grid(0.0, 0.0, 8.0, 6.0, 0.1)
    region = [(0.5, 0.5), (7.5, 0.5), (7.5, 5.5), (0.5, 5.5)]
    rigs = [OmniRig(0.2, 0.2), OmniRig(7.8, 0.2, azimuth0_rad=1.0, direction=-1),
            OmniRig(7.8, 5.8, azimuth0_rad=2.5), OmniRig(0.2, 5.8, azimuth0_rad=4.0, direction=-1)]
    cams = [OmniCamera(f"omni-{i}", CameraPose(r.x, r.y, r.azimuth0_rad, r.direction),
                       PanoramaGeometry(*r.centre, r.r_inner, r.r_outer, 720, 96), (r.size, r.size), 10.0)
            for i, r in enumerate(rigs)]
    adapter = OmniPresenceAdapter("omni", grid, region, cams, OmniSettings())
    for cam, rig in zip(cams, rigs):
        adapter.set_reference(cam.camera_id, render(rig, [], seed=1))
    people = [Cylinder(2.5, 2.5), Cylinder(5.5, 2.5), Cylinder(4.0, 4.5)]
    frames = {c.camera_id: render(r, people, seed=2) for c, r in zip(cams, rigs)}
    return grid, region, cams, adapter, frames


def baseline_omni_snapshot(grid, region, cams, adapter, frames):
    """Straightforward: nearest-neighbour unwrap by numpy indexing, then eq. 3 tested per grid cell in Python."""
    from perception_adapters.geometry.omni_geometry import inside_convex, zone_of_columns
    per_camera = []
    for cam in cams:
        pano = cam.panorama
        cols = np.arange(pano.width) + 0.5
        rows = np.arange(pano.height) + 0.5
        theta = 2 * np.pi * cols / pano.width
        radius = pano.r_outer - (pano.r_outer - pano.r_inner) * rows / pano.height
        xs = np.rint(pano.cx + radius[:, None] * np.cos(theta)[None, :]).astype(int)
        ys = np.rint(pano.cy + radius[:, None] * np.sin(theta)[None, :]).astype(int)
        frame = _as_gray(frames[cam.camera_id], cam)
        evolved = frame[ys, xs].astype(np.int16)
        reference = adapter._references[cam.camera_id].astype(np.int16)
        changed = (np.abs(evolved - reference) > 30).sum(axis=0) >= 4
        zones = [zone_of_columns(s, n, pano, cam.pose, 2 * math.pi / pano.width)
                 for s, n in column_runs(changed, 2)]
        per_camera.append((cam.pose, zones))
    occupied = 0
    for index in range(grid.ncells):
        cx, cy = grid.cell_center(index)
        if not inside_convex(region, (cx, cy)):
            continue
        if all(any(z.contains(math.atan2(cy - p.y, cx - p.x) % (2 * math.pi)) for z in zones)
               for p, zones in per_camera):
            occupied |= 1 << index
    return occupied


def bench_omni() -> dict:
    grid, region, cams, adapter, frames = omni_setup()
    adapted = median_ms(lambda: adapter.snapshot(frames, 0))
    base = median_ms(lambda: baseline_omni_snapshot(grid, region, cams, adapter, frames), repeats=5)
    return {"name": "omni presence, 4 cameras 480x480 -> 720x96 panoramas, 3 people", "ms": adapted,
            "baseline": "numpy-index unwrap + per-cell eq. 3 in Python (0.1 m grid)", "baseline_ms": base}


# -- depth repair ------------------------------------------------------------------------------------------------

def depth_frame():
    frames = render_track(straight((4.0, 3.0), (3.0, 3.0), 1.0), 1, holes=(0,), seed=7)
    depth = frames[0].depth.copy()
    rng = np.random.default_rng(0)
    depth[rng.integers(0, depth.shape[0], 300), rng.integers(0, depth.shape[1], 300)] += 1.5
    return depth


def baseline_repair(depth, settings=RepairSettings()):
    """Straightforward local statistics with sliding windows (numpy), then the same Telea and bilateral steps."""
    import cv2
    from numpy.lib.stride_tricks import sliding_window_view
    valid = valid_measurements(depth, settings)
    half = settings.window // 2
    padded = np.pad(np.where(valid, depth, np.nan).astype(np.float64), half, constant_values=np.nan)
    windows = sliding_window_view(padded, (settings.window, settings.window))
    import warnings
    with np.errstate(invalid="ignore"), warnings.catch_warnings():
        warnings.simplefilter("ignore", RuntimeWarning)     # all-NaN windows (holes) give NaN statistics
        mean = np.nanmean(windows, axis=(-1, -2))
        std = np.nanstd(windows, axis=(-1, -2))
    dev = np.abs(depth - mean)
    measured = valid & ~((dev > settings.k_sigma * std) & (dev > settings.min_deviation_m))
    filled = telea_fill(depth, measured, settings)
    return cv2.bilateralFilter(filled, settings.bilateral_d_px, settings.bilateral_sigma_depth_m,
                               settings.bilateral_sigma_space_px)


def bench_repair() -> dict:
    depth = depth_frame()
    return {"name": "depth repair 640x400 (outliers, Telea, bilateral)", "ms": median_ms(lambda: repair_depth(depth)),
            "baseline": "local statistics by numpy sliding windows", "baseline_ms": median_ms(
                lambda: baseline_repair(depth), repeats=5)}


# -- keypoint fusion ---------------------------------------------------------------------------------------------

HEAD = StereoHead()
RIG = StereoRig(HEAD.focal_px, HEAD.cx, HEAD.cy, HEAD.baseline_m, HEAD.width, HEAD.height, HEAD.pose)
GRID = Grid(0.0, 0.0, 10.0, 6.0, 0.1)


def baseline_coverage(depth, usable):
    """Straightforward coverage: every cell's 8 corners projected one by one with the trusted pose (Python)."""
    cam = HEAD.pose.head_to_cell((-HEAD.baseline_m / 2, 0.0, 0.0))
    mask = 0
    for index in range(GRID.ncells):
        x0, y0, x1, y1 = GRID.cell_bounds(index)
        ok = True
        for x, y in ((x0, y0), (x1, y0), (x1, y1), (x0, y1)):
            if not 0.5 <= math.hypot(x - cam[0], y - cam[1]) <= 8.0:
                ok = False
                break
            for z in (0.0, 1.8):
                hx, hy, hz = HEAD.pose.cell_to_head((x, y, z))
                if hz <= 0:
                    ok = False
                    break
                u = HEAD.focal_px * (hx + HEAD.baseline_m / 2) / hz + HEAD.cx
                v = HEAD.focal_px * hy / hz + HEAD.cy
                if not (0 <= u <= HEAD.width - 1 and 0 <= v <= HEAD.height - 1):
                    ok = False
                    break
                if z == 0.0:
                    c, r = int(round(u)), int(round(v))
                    if not usable[r, c] or depth[r, c] < hz - 0.1:
                        ok = False
                        break
            if not ok:
                break
        if ok:
            mask |= 1 << index
    return mask


def bench_keypoints() -> dict:
    frame = render_track(straight((4.0, 3.0), (3.0, 3.0), 1.0), 1, seed=8)[0]
    adapter = KeypointFusionAdapter("kp", GRID, RIG)
    person = [PersonKeypoints("p", frame.left, frame.right)]
    ms = median_ms(lambda: adapter.snapshot(person, frame.depth, frame.t_ns))
    usable = np.isfinite(frame.depth) & (frame.depth > 0)

    def baseline():
        adapter.measure(person[0], frame.depth, usable)
        baseline_coverage(frame.depth, usable)
    return {"name": "keypoint fusion 640x400, 17 keypoints, coverage on a 100x60 grid", "ms": ms,
            "baseline": "same fusion, coverage projected per cell in Python", "baseline_ms": median_ms(baseline, 5)}


# -- people gate -------------------------------------------------------------------------------------------------

def bench_gate() -> dict:
    events = [GateEvent(k * 1000, "entry" if k % 2 == 0 else "exit", f"T{k // 2 % 50}") for k in range(1000)]
    gate = PeopleGate("gate", b"bench-key")
    for e in events:
        gate.record(e)

    def baseline():
        inside = set()
        for e in events:                    # recount from the whole log at every claim
            (inside.add if e.direction == "entry" else inside.discard)(e.tag)
        return len(inside)
    return {"name": "people gate: one sealed claim (hmac), 1000 events so far", "ms": median_ms(
        lambda: gate.claim(10 ** 9), 200), "baseline": "recount the 1000-event log per claim",
        "baseline_ms": median_ms(baseline, 200)}


# -- accuracy and delay (seed 002 Table 1, ISO 13855 T) --------------------------------------------------------

def errors_on(frames, settings=None):
    adapter = KeypointFusionAdapter("kp", GRID, RIG, settings or FusionSettings())
    hybrid, filtered, map_only, tri_only = [], [], [], []
    for f in frames:
        adapter.snapshot([PersonKeypoints("p", f.left, f.right)], f.depth, f.t_ns)
        truth = [HEAD.pose.cell_to_head(tuple(p))[2] for p in f.truth]
        usable = np.isfinite(f.depth) & (f.depth > 0)
        for j, (raw, filt) in adapter.last_depths.get("p", {}).items():
            hybrid.append(raw - truth[j])
            filtered.append(filt - truth[j])
            d_map = window_mean(f.depth, usable, f.left[j][0], f.left[j][1], 5)
            if d_map is not None:
                map_only.append(d_map - truth[j])
            disp = f.left[j][0] - f.right[j][0]
            if disp > 0:
                tri_only.append(RIG.focal_px * RIG.baseline_m / disp - truth[j])
    return {k: np.array(v) for k, v in (("hybrid eq. 3", hybrid), ("after filters", filtered),
                                        ("depth map only", map_only), ("triangulation only", tri_only))}


def mae_rmse(e):
    return 100 * float(np.abs(e).mean()), 100 * float(np.sqrt((e ** 2).mean()))


def measured_lag_frames(frames, settings=None) -> float:
    """Filtered minus raw depth on a constant-speed walk-in, divided by the per-frame depth change."""
    adapter = KeypointFusionAdapter("kp", GRID, RIG, settings or FusionSettings())
    gaps = []
    for k, f in enumerate(frames):
        adapter.snapshot([PersonKeypoints("p", f.left, f.right)], f.depth, f.t_ns)
        if k >= 15:
            gaps.extend(filt - raw for raw, filt in adapter.last_depths["p"].values())
    speed_per_frame = 2.5 / 30
    return float(np.median(gaps)) / speed_per_frame


def accuracy() -> dict:
    tracks = {
        "walking 1.4 m/s, 5 -> 2 m": render_track(straight((5.0, 3.5), (2.0, 2.7), 1.4), 66, seed=1),
        "standing at 4 m": render_track(standing(4.0, 3.2), 60, seed=3),
        "fast walk-in 2.5 m/s, 7 -> 1.6 m": render_track(straight((7.0, 3.0), (1.6, 3.0), 2.5), 66, seed=2),
        "walking with glitches (6 px, 4 frames)": render_track(straight((6.0, 3.0), (3.0, 3.0), 1.0), 90,
                                                               glitch_frames=(20, 21, 50, 51), seed=4,
                                                               glitch_shift_px=6.0),
    }
    out = {name: {k: mae_rmse(v) for k, v in errors_on(frames).items()} for name, frames in tracks.items()}
    walk_in = tracks["fast walk-in 2.5 m/s, 7 -> 1.6 m"]
    lag = measured_lag_frames(walk_in)
    return {"errors_cm": out, "measured_lag_frames_walk_in": lag}


def main() -> dict:
    rows = [bench_omni(), bench_repair(), bench_keypoints(), bench_gate()]
    print("adapter | ms/frame (median) | baseline | baseline ms | speed-up")
    for r in rows:
        print(f"{r['name']} | {r['ms']:.2f} | {r['baseline']} | {r['baseline_ms']:.2f} | "
              f"{r['baseline_ms'] / r['ms']:.1f}x")
    acc = accuracy()
    print("\ntrack | estimate | MAE cm | RMSE cm   (seed 002 Table 1: MAE 2.9-8.6, RMSE 4.3-12.5)")
    for track, table in acc["errors_cm"].items():
        for name, (mae, rmse) in table.items():
            print(f"{track} | {name} | {mae:.1f} | {rmse:.1f}")
    settings = FusionSettings()
    from perception_adapters.keypoint_fusion import filter_delay_frames
    print("\nfilter delay (frames; x 33.3 ms at 30 fps):", {k: round(v, 3) for k, v in
                                                           filter_delay_frames(settings).items()})
    print(f"measured lag of the filtered depth on the 2.5 m/s walk-in: {acc['measured_lag_frames_walk_in']:.2f} "
          "frames (the reported extent includes the raw measurement, so the approach is not delayed by it)")
    return {"timings": rows, "accuracy": acc}


if __name__ == "__main__":
    main()
