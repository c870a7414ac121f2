"""Seed 001 perception benchmark: depth change, HOG full frame vs depth-gated, and the danger-zone radius those
cycle times imply (ISO 13855, seed 001 eq. 3). Everything is measured in this run, on this machine; medians.

    python benchmarks/bench_perception_seed001.py [--quick] [--runs N]

--quick skips the per-pixel Python reference at 1920x1080 (it takes about a minute).
"""
from __future__ import annotations

import argparse
import statistics
import sys
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from models.grid import Grid  # noqa: E402
from perception_adapters._seed001_reference import reference_analyse  # noqa: E402
from perception_adapters.camera_pose import Intrinsics, seed001_mount  # noqa: E402
from perception_adapters.depth_change import DepthChangeAdapter  # noqa: E402
from perception_adapters.person_evidence import (PersonDetectorAdapter, blob_evidence, detect_full,  # noqa: E402
                                                 detect_gated, people_detector)
from workcell.sim.depth_camera import DepthCamera, Room, person, trolley  # noqa: E402
from workcell.sim.rgb_people import people_at_boxes, person_free_frame, random_people_frame  # noqa: E402

ROOM = Room(-3.0, 3.0, -0.4, 6.0, 3.0)
GRID = Grid(-3.0, -0.4, 3.0, 6.0, 0.2)
RESOLUTIONS = ((672, 376), (1920, 1080))
SCENES = ([person(0.6, 1.9), person(-1.3, 2.4), trolley(1.5, 3.2)],
          [person(-0.5, 2.0), trolley(1.4, 3.0, yaw=0.4)],
          [person(1.0, 2.6), person(-1.0, 4.0), trolley(-1.6, 2.2)],
          [])

# Seed 001 §4 / §5: danger radius 3200 mm at 672x376 and 5500 mm at 1920x1080, the cycle time 9.64x longer (with
# HOG). The seed lists no T_i, so we back them out: 1600 (T_1080 - T_672) = 5500 - 3200 and T_1080 = 9.64 T_672.
SEED_RADII_MM = {(672, 376): 3200.0, (1920, 1080): 5500.0}
SEED_RATIO = 9.64
K_MM_S = 1600.0                 # seed 001 §2.1: K = 1.6 m/s
C_MM = 1200.0                   # eq. 1 with H = 0
S_R_MM, S_T_MM, S_W_MM = 540.0, 0.0, 0.0   # KR3 R540 reach (seed 001 §3.1); tool and part not given


def seed_cycle_times_s() -> dict:
    t672 = (SEED_RADII_MM[(1920, 1080)] - SEED_RADII_MM[(672, 376)]) / K_MM_S / (SEED_RATIO - 1)
    return {(672, 376): t672, (1920, 1080): SEED_RATIO * t672}


def seed_other_times_s() -> float:
    """Everything in the seed's sum except image processing (robot, controller, logic cycle), in seconds."""
    t672 = seed_cycle_times_s()[(672, 376)]
    return (SEED_RADII_MM[(672, 376)] - C_MM - S_R_MM - S_T_MM - S_W_MM) / K_MM_S - t672


def danger_radius_mm(processing_s: float) -> tuple[float, str]:
    times = [seed_other_times_s(), processing_s]
    try:
        from models.iso13855 import minimum_distance_seed001
        return minimum_distance_seed001(K_MM_S, times, C_MM, S_R_MM, S_T_MM, S_W_MM), "models.iso13855"
    except ImportError:
        return K_MM_S * sum(times) + C_MM + S_R_MM + S_T_MM + S_W_MM, "inline"


def median_ms(fn, runs: int) -> tuple[float, float]:
    times = []
    for _ in range(runs):
        t = time.perf_counter_ns()
        fn()
        times.append((time.perf_counter_ns() - t) / 1e6)
    return statistics.median(times), max(times)


def build(width: int, height: int, rng):
    cam = DepthCamera(Intrinsics.from_fov(width, height), seed001_mount())
    ad = DepthChangeAdapter("cam1", GRID, cam.intrinsics, cam.pose)
    ad.record_reference(np.stack([cam.render(ROOM, [], rng).xyz for _ in range(3)]))
    frames = []
    for scene in SCENES:
        depth = cam.render(ROOM, scene, rng)
        people = [cam.image_box(ROOM, scene, k) for k, o in enumerate(scene) if o.label == "person"]
        frames.append((depth, people_at_boxes(width, height, people, rng)))
    return cam, ad, frames


def bench_depth(width, height, cam, ad, frames, runs, reference_runs) -> dict:
    """Median per scene, then the median over scenes. The scenes take turns (run 1 of every scene, then run 2, ...)
    so that a slow spell of a shared machine falls on all of them alike rather than on one scene's block."""
    times = [[] for _ in frames]
    for _ in range(runs):
        for k, (depth, _) in enumerate(frames):
            t = time.perf_counter_ns()
            ad.process(depth.xyz, 0)
            times[k].append((time.perf_counter_ns() - t) / 1e6)
    fast = statistics.median(statistics.median(t) for t in times)
    worst = max(max(t) for t in times)
    ref = None
    if reference_runs:
        depth = frames[0][0]
        ref = median_ms(lambda: reference_analyse(ad, depth.xyz), reference_runs)[0]
    return {"fast_ms": fast, "worst_ms": worst, "reference_ms": ref}


def bench_hog(width, height, ad, frames, hog, runs, roi_height_px=200) -> dict:
    full_t, gated_t, agree, total, full_hits, gated_hits = [], [], 0, 0, 0, 0
    for depth, rgb in frames:
        snap = ad.analyse(depth.xyz, 0)
        boxes = [b.bbox for b in snap.blobs]
        full_t.append(median_ms(lambda: detect_full(hog, rgb.image), max(runs // 5, 2))[0])
        gated_t.append(median_ms(lambda: detect_gated(hog, rgb.image, boxes, roi_height_px), runs)[0])
        full = blob_evidence(boxes, detect_full(hog, rgb.image)[0])
        gated = blob_evidence(boxes, detect_gated(hog, rgb.image, boxes, roi_height_px)[0])
        agree += int((full == gated).sum())
        total += len(boxes)
        full_hits += int(full.sum())
        gated_hits += int(gated.sum())
    return {"full_ms": statistics.median(full_t), "gated_ms": statistics.median(gated_t), "agree": agree,
            "blobs": total, "full_evidence": full_hits, "gated_evidence": gated_hits}


def hog_rates(hog, rng, n_people_frames=40, n_empty_frames=20) -> dict:
    hits = 0
    for _ in range(n_people_frames):
        frame = random_people_frame(672, 376, rng, n_people=1)
        hits += int(blob_evidence(frame.boxes, detect_full(hog, frame.image)[0]).sum())
    false_boxes = 0
    for _ in range(n_empty_frames):
        false_boxes += len(detect_full(hog, person_free_frame(672, 376, rng).image)[0])
    return {"hits": hits, "people": n_people_frames, "false_boxes": false_boxes, "empty_frames": n_empty_frames}


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--quick", action="store_true", help="skip the per-pixel reference at 1920x1080")
    parser.add_argument("--runs", type=int, default=30)
    args = parser.parse_args(argv)
    rng = np.random.default_rng(1)
    hog = people_detector()
    import cv2
    print(f"seed 001 perception benchmark (OpenCV {cv2.__version__}, {cv2.getNumThreads()} threads, medians)")
    cycle = {}
    for width, height in RESOLUTIONS:
        cam, ad, frames = build(width, height, rng)
        quick_skip = args.quick and width > 1000
        d = bench_depth(width, height, cam, ad, frames, args.runs, 0 if quick_skip else (3 if width < 1000 else 1))
        h = bench_hog(width, height, ad, frames, hog, args.runs)
        ratio = f"{d['reference_ms'] / d['fast_ms']:.0f}x" if d["reference_ms"] else "skipped"
        ref = f"{d['reference_ms']:.0f} ms" if d["reference_ms"] else "skipped"
        print(f"\n{width}x{height}")
        print(f"  depth change end to end      {d['fast_ms']:8.2f} ms   (worst run {d['worst_ms']:.2f} ms)")
        print(f"  per-pixel Python reference   {ref:>11}   ratio {ratio}")
        print(f"  HOG full frame               {h['full_ms']:8.1f} ms")
        for roi in (200, 400):
            g = h if roi == 200 else bench_hog(width, height, ad, frames, hog, args.runs, roi)
            print(f"  HOG depth-gated, ROI {roi} px   {g['gated_ms']:8.2f} ms   speed-up "
                  f"{h['full_ms'] / g['gated_ms']:.1f}x; blob evidence agrees on {g['agree']}/{g['blobs']} blobs "
                  f"(with evidence: full {g['full_evidence']}, gated {g['gated_evidence']})")
        det = PersonDetectorAdapter("hog1", GRID, cam.intrinsics, cam.pose)
        print(f"  person-detector static coverage  {bin(det.static_coverage).count('1')}/{GRID.ncells} cells")
        cycle[(width, height)] = (d["fast_ms"], h["full_ms"], h["gated_ms"])
    rates = hog_rates(hog, rng)
    print(f"\nHOG on rendered people (672x376, winStride (4,4), scale 1.175): {rates['hits']}/{rates['people']} "
          f"found; {rates['false_boxes']} boxes on {rates['empty_frames']} person-free frames")
    print("\nDanger-zone radius, S = 1600 x (T_other + T_perception) + C + S_R + S_T + S_W (seed 001 eq. 3)")
    seed_t = seed_cycle_times_s()
    print(f"  seed's implied cycle times: {seed_t[(672, 376)] * 1e3:.0f} ms at 672x376, "
          f"{seed_t[(1920, 1080)] * 1e3:.0f} ms at 1920x1080; T_other = {seed_other_times_s() * 1e3:.0f} ms; "
          f"C = {C_MM:.0f}, S_R = {S_R_MM:.0f}, S_T = S_W = 0 mm")
    for (width, height), (depth_ms, full_ms, gated_ms) in cycle.items():
        seed_mm = SEED_RADII_MM[(width, height)]
        s_depth, how = danger_radius_mm(depth_ms / 1e3)
        s_full, _ = danger_radius_mm((depth_ms + full_ms) / 1e3)
        s_gated, _ = danger_radius_mm((depth_ms + gated_ms) / 1e3)
        print(f"  {width}x{height}: seed {seed_mm:.0f} mm; depth only {s_depth:.0f} mm; depth + full HOG "
              f"{s_full:.0f} mm; depth + gated HOG {s_gated:.0f} mm   ({how})")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
