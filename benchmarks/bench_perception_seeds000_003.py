"""Benchmark and scores of the stereo adapters (seed 000 §3, seed 003): run with ``python benchmarks/<this file>``.

Everything is measured in the same run: disparity scores on the Middlebury motorcycle pair (full 741 x 500, against
its ground truth), the depth error that follows at cell distances, the seed 003 Fig. 7 and eq. 10-11 numbers, and the
median milliseconds per frame of each adapter at its natural resolution, with ratios against SGBM.
"""
from __future__ import annotations

import math
import statistics
import sys
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from perception_adapters.geometry import scanline_geometry as sg  # noqa: E402
from perception_adapters.geometry import stereo_geometry as sgeo  # noqa: E402
from models.grid import Grid  # noqa: E402
from perception_adapters import elevation_map as em  # noqa: E402
from perception_adapters import laminated as lam  # noqa: E402
from perception_adapters import stereo  # noqa: E402
from workcell.sim.stereo_scene import Box, ceiling_rig, render_pair, tilted_rig  # noqa: E402

MIDDLEBURY_F, MIDDLEBURY_B, MIDDLEBURY_DOFFS = 994.978, 0.193001, 31.086
FIG7_THETA = (37.0, 43.0, 49.5, 54.5, 59.0)
FIG7_PRINTED = ((125.2, 75.3, 76.6), (136.7, 93.3, 83.6), (154.6, 117.1, 94.2), (172.2, 140.2, 105.3),
                (194.2, 166.4, 118.7))


def median_ms(call, repeat: int) -> float:
    times = []
    for _ in range(repeat):
        start = time.perf_counter()
        call()
        times.append((time.perf_counter() - start) * 1000)
    return statistics.median(times)


def middlebury(repeat: int) -> dict:
    from skimage.data import stereo_motorcycle
    left, right, truth = stereo_motorcycle()
    truth = truth.astype(np.float64)
    print("## Middlebury motorcycle, 741 x 500, against ground truth")
    print(f"{'matcher':44s} {'valid':>7s} {'median':>8s} {'> 2 px':>7s} {'ms':>7s} {'x SGBM':>7s}")
    matchers = {
        "SGBM, adapter settings (3-way, block 3)": stereo.MatcherSettings(),
        "SGBM block 5, 1-pass, no filters": stereo.OPENCV_DEFAULT_SGBM,
        "BM, block 15": stereo.MatcherSettings(algorithm="bm", block_size=15, speckle_window=0, speckle_range=0,
                                               disp12_max_diff=-1, uniqueness_ratio=15, min_texture=0.0),
    }
    results = {}
    baseline_ms = None
    for name, settings in matchers.items():
        estimate = stereo.compute_disparity(left, right, settings)
        ms = median_ms(lambda: stereo.compute_disparity(left, right, settings), repeat)
        baseline_ms = baseline_ms or ms
        results[name] = (stereo.score_disparity(estimate, truth), ms, estimate)
    ldm_settings = {"LDM scan lines, adapter settings": lam.LaminatedSettings(),
                    "LDM scan lines, strict (uniqueness 0)": lam.LaminatedSettings(uniqueness=0.0)}
    rows = np.arange(500)
    for name, settings in ldm_settings.items():
        estimate = lam.match_scanlines(left, right, rows, settings)
        ms = median_ms(lambda: lam.match_scanlines(left, right, rows, settings), max(1, repeat // 4))
        results[name] = (stereo.score_disparity(estimate, truth), ms, estimate)
    filled = lam.fill_occlusions(results["LDM scan lines, adapter settings"][2])
    results["LDM + occlusion interpolation (scoring only)"] = (stereo.score_disparity(filled, truth), math.nan,
                                                              filled)
    for name, (score, ms, _) in results.items():
        print(f"{name:44s} {score.valid_share:7.1%} {score.median_error_px:6.2f}px {score.bad_share:7.1%} "
              f"{ms:7.1f} {ms / baseline_ms:7.2f}")
    depth_errors(results["SGBM, adapter settings (3-way, block 3)"][2], truth, "SGBM")
    depth_errors(results["LDM scan lines, adapter settings"][2], truth, "LDM")
    return results


def depth_errors(estimate: np.ndarray, truth: np.ndarray, label: str) -> None:
    ok = np.isfinite(estimate) & np.isfinite(truth)
    z_true = MIDDLEBURY_F * MIDDLEBURY_B / (truth[ok] + MIDDLEBURY_DOFFS)
    z_est = MIDDLEBURY_F * MIDDLEBURY_B / (estimate[ok] + MIDDLEBURY_DOFFS)
    error = np.abs(z_est - z_true)
    print(f"\n{label}: depth error by true depth (Middlebury head, f = {MIDDLEBURY_F} px, b = {MIDDLEBURY_B} m)")
    print(f"{'depth':>10s} {'pixels':>8s} {'median':>9s} {'90th pct':>9s} {'> 5 %':>7s}")
    for lo, hi in ((2.0, 2.5), (2.5, 3.0), (3.0, 4.0), (4.0, 5.5)):
        band = (z_true >= lo) & (z_true < hi)
        if band.sum() < 100:
            continue
        e = error[band]
        print(f"{lo:4.1f}-{hi:3.1f} m {band.sum():8d} {np.median(e) * 1000:7.1f}mm {np.percentile(e, 90) * 1000:7.1f}mm "
              f"{np.mean(e / z_true[band] > 0.05):7.1%}")


def predicted_depth_errors(median_px: float) -> None:
    print("\n## Depth error at cell distances from eq. 6, dZ = Z^2 dd / (f b)")
    heads = {"Middlebury head (f 995 px, b 0.193 m)": (MIDDLEBURY_F, MIDDLEBURY_B),
             "simulated ceiling head (f 260 px, b 0.12 m)": (260.0, 0.12)}
    for name, (f, b) in heads.items():
        cells = []
        for z in (2.0, 3.0, 4.0, 5.0):
            cells.append(f"{z:.0f} m: {sgeo.depth_error(z, median_px, f, b) * 1000:5.1f} mm / "
                         f"{sgeo.depth_error_exact(z, 2.0, f, b) * 1000:6.0f} mm")
        print(f"{name}: median {median_px:.2f} px / 2 px ->  " + ";  ".join(cells))


def seed003_geometry() -> None:
    print("\n## Seed 003 Fig. 7 (h_c 100 cm, theta_c 45 deg, 34 deg field): computed (printed)")
    for theta, (f_p, g_p, d_p) in zip(FIG7_THETA, FIG7_PRINTED):
        line = sg.scanline_footprint(100.0, theta, 34.0)
        print(f"theta {theta:4.1f}: f_k {line.f_k:6.1f} ({f_p})  g_k {line.g_k:6.1f} ({g_p})  d_k {line.d_k:6.1f} ({d_p})")
    print("\n## Seed 003 eq. 10-11, the seed's apparatus (256 px, lens ~74 deg, w = 15 cm)")
    k = sg.direction_quantization_deg(74.0, 256)
    for label, c in (("c from 74 deg / 256 px", sg.camera_constant_from_field(74.0, 256)),
                     ("c from 4.8 mm on 2/3 in.", 4.8 / 8.8 * 256)):
        m = [f"{f:.0f} cm: {sg.distance_quantization(f, c, 15.0):5.1f} cm ({sg.distance_quantization(f, c, 15.0) / f:.1%})"
             for f in (100.0, 150.0, 200.0)]
        print(f"K = {k:.3f} deg/px; {label} = {c:.1f} px; M at " + ", ".join(m))


def adapters(repeat: int) -> None:
    print("\n## Adapters, ms per frame at their natural resolution (median)")
    rig = ceiling_rig()
    camera = stereo.StereoCamera(rig.focal_px, rig.baseline_m, rig.width, rig.height, rig.pose)
    grid = Grid(0.0, 0.0, 4.0, 6.0, 0.1)
    monitor = stereo.StereoMonitor(camera, grid, "stereo-1", matcher=stereo.MatcherSettings(num_disparities=32))
    empty = render_pair(rig, [], seed=3)
    monitor.capture_reference([(empty.left, empty.right)])
    scene = render_pair(rig, [Box(1.6, 2.8, 2.0, 3.2, 1.7), Box(2.4, 3.3, 2.8, 3.6, 1.0)], seed=3, noise_seed=9)
    seq = iter(range(10**6))
    total = median_ms(lambda: monitor.process(scene.left, scene.right, 0, next(seq)), repeat)
    disparity_only = median_ms(lambda: stereo.compute_disparity(scene.left, scene.right, monitor.matcher), repeat)
    print(f"stereo monitor (seed 000), 320 x 240: {total:.1f} ms per frame, of which SGBM {disparity_only:.1f} ms "
          f"({total / disparity_only:.2f} x SGBM)")

    trig = tilted_rig()
    head = em.TiltedHead(1.0, 45.0, trig.focal_px, trig.baseline_m, trig.width, trig.height)
    pair = render_pair(trig, [Box(0.8, 0.1, 0.9, 0.3, 0.15), Box(1.2, -0.5, 1.3, -0.2, 0.2)], seed=5)
    mapper = em.ElevationMapper(head, Grid(-0.5, -1.5, 3.5, 1.5, 0.1), "elev-1")
    pose = em.HeadPose(0.0, 0.0, 0.0)
    full = median_ms(lambda: mapper.process(pair.left, pair.right, pose, 0, next(seq)), repeat)
    rows_fig7 = np.array([int(round(head.principal_point[1] - sg.scanline_row_offset(t, 45.0, head.c_px)))
                          for t in FIG7_THETA])
    five = median_ms(lambda: lam.match_scanlines(pair.left, pair.right, rows_fig7, mapper.matcher), repeat)
    all_rows = head.ground_rows()
    ldm_full = median_ms(lambda: lam.match_scanlines(pair.left, pair.right, all_rows, mapper.matcher), repeat)
    sgbm = median_ms(lambda: stereo.compute_disparity(pair.left, pair.right,
                                                      stereo.MatcherSettings(num_disparities=48)), repeat)
    print(f"elevation mapper (seed 003), 256 x 192, {all_rows.size} scan lines: {full:.1f} ms per frame "
          f"(LDM matching {ldm_full:.1f} ms = {ldm_full / sgbm:.1f} x SGBM's {sgbm:.1f} ms on the same pair)")
    print(f"LDM, the seed's five scan lines (rows {rows_fig7.tolist()}): {five:.1f} ms "
          f"(seed 003 §6.5: about 5 s on a 286 at 10 MHz, {5000 / five:.0f} x faster)")
    pair_scores = stereo.score_disparity(lam.match_scanlines(pair.left, pair.right, all_rows, mapper.matcher),
                                         pair.disparity[all_rows])
    print(f"LDM on the rendered seed-003 scene against its true parallax: {pair_scores.valid_share:.1%} valid, "
          f"median {pair_scores.median_error_px:.2f} px, {pair_scores.bad_share:.1%} > 2 px")


def main(argv: list[str] | None = None) -> int:
    repeat = 7
    results = middlebury(repeat)
    predicted_depth_errors(results["SGBM, adapter settings (3-way, block 3)"][0].median_error_px)
    seed003_geometry()
    adapters(repeat)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
