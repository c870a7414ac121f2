"""make bench-live-frames: frame to decision with real processes on 127.0.0.1 (issue 13 §4).

What is timed, per frame: from the depth adapter reading the frame (the claims' sampling time ``t_ns``, on the host's
monotonic clock) to the arrival at the watchdog of the heartbeat of the first decision that holds *both* that frame's
depth claim and its person-evidence claim (gated HOG in a parallel process), i.e. the newest accepted claim of both
sources is that frame's when serve decides. ``serve`` decides on every accepted claim (``decide_on = "claim"``) as
well as on its cycle, so the wait for the next cycle does not dominate.

Two passes per resolution, on a recording of a person standing in the warning zone:
- latency: frames at the recording's own rate (adapters idle between frames): p50 / p99 frame to decision;
- throughput: ``--rate max``, the depth adapter sending frame k's claim once the detector has sent frame k - 1's
  (so each frame can be decided on its own claims): frames decided on their own claims per second.

The measured p99 then replaces the declared perception delay in the seed 001 cell's ISO 13855 sum, and the danger
radius it implies is printed beside the seed's 3200 mm (672 x 376) and 5500 mm (1920 x 1080).

The machine is shared: figures are medians of what one run measured, with the load average printed beside them.
"""
from __future__ import annotations

import argparse
import json
import os
import statistics
import sys
import tempfile
import time
from pathlib import Path

HERE = Path(__file__).resolve().parent
sys.path.insert(0, str(HERE.parent))

SCENARIO = """
[scenario]
name = "bench-person-{w}x{h}"
title = "A person standing in the warning zone ({w} x {h})"
cell = "seed001.toml"
duration_ms = {duration}
seed = 4

[clock]
decide_ms = 50
room = [-3.0, 3.0, -1.0, 6.0, 3.0]

[[depth]]
source = "cam1"
mount = [0.0, -0.9, 2.5, 90.0, 45.0]
resolution = [{w}, {h}]
period_ms = {period}
latency_ms = 20
noise = {{ sigma_per_m2 = 0.002, speckle_rate = 0.0, halo_rate = 0.0, edge_nan_px = 8 }}

[person_detector]
source = "hog1"
camera = "cam1"
mode = "hog"
hog_mode = "gated"
min_person_px = 80

[gate]
source = "gate1"

[[bodies]]
name = "worker"
kind = "person"
path = [[0, 0.6, 3.6]]
"""


def percentile(values, q):
    s = sorted(values)
    return s[min(len(s) - 1, int(round(q / 100 * (len(s) - 1))))]


def make_recording(root: Path, w: int, h: int, frames: int, period_ms: int) -> Path:
    from workcell.record import record
    scen = root / f"bench_{w}x{h}.toml"
    scen.write_text(SCENARIO.format(w=w, h=h, duration=frames * period_ms - 1, period=period_ms))
    out = root / f"rec_{w}x{h}"
    if not (out / "recording.json").exists():
        record(scen, out)
    return out


def measure(rec: Path, work: Path, rate: str, frames: int, prioritised: bool = True) -> dict:
    """Run serve + watchdog + depth + hog on ``rec``; return per-frame latencies and the decided-frame rate.
    ``prioritised``: serve and the watchdog with SCHED_FIFO, the adapters with SCHED_FIFO below them (where the
    host allows it; tests/workcell/e2e_harness.py), as a production host runs them; else normal scheduling."""
    from tests.workcell.e2e_harness import LiveCell
    lc = LiveCell(rec, work, decide_on="claim", prioritised=prioritised)
    try:
        lc.start_core()
        lc.depth_and_hog(with_hog=True, rate=rate)
        lc.go(["hog", "depth"])
        deadline = time.monotonic() + 600
        while time.monotonic() < deadline and lc.procs["depth"].poll() is None:
            time.sleep(0.1)
        deadline = time.monotonic() + 120
        while time.monotonic() < deadline and lc.procs["hog"].poll() is None:
            time.sleep(0.1)
        time.sleep(0.5)
    finally:
        lc.stop_all()
    return analyse(lc, frames)


def analyse(lc, frames: int) -> dict:
    import base64
    arrivals = {}
    for line in lc.arrivals.read_text().splitlines():
        parts = line.split()
        arrivals.setdefault(int(parts[2]), int(parts[0]))           # counter -> arrival at the watchdog
    newest = {}
    read_at = {}
    decided = {}
    processing = {"cam1": [], "hog1": []}          # the adapters' own time per frame (claim meta)
    age = {"cam1": [], "hog1": []}                  # arrival at serve - frame read
    rejected: dict = {}
    for r in lc.records():
        if r.get("type") == "datagram" and r.get("kind") == "claim":
            c = json.loads(base64.b64decode(r["raw"]))
            src = c.get("source")
            if src in processing:
                processing[src].append(c.get("meta", {}).get("processing_ns", 0) / 1e6)
                age[src].append((r["now"] - int(c["t_ns"])) / 1e6)
            if not r["verdict"].get("accepted"):
                key = f"{src}:{r['verdict'].get('reason')}"
                rejected[key] = rejected.get(key, 0) + 1
                continue
            newest[c["source"]] = int(c["seq"])
            if c["source"] == "cam1":
                read_at[int(c["seq"])] = int(c["t_ns"])
        elif r.get("type") == "decision":
            k = newest.get("cam1")
            if k is not None and newest.get("hog1") == k and k not in decided:
                hb = arrivals.get(r["output"]["counter"])
                if hb is not None:
                    decided[k] = hb
    lat = [(decided[k] - read_at[k]) / 1e6 for k in sorted(decided) if k in read_at]
    span = (max(read_at.values()) - min(read_at.values())) / 1e9 if len(read_at) > 1 else float("nan")
    med = {k: round(statistics.median(v), 1) if v else None for k, v in processing.items()}
    med_age = {k: round(statistics.median(v), 1) if v else None for k, v in age.items()}
    return {"frames": len(read_at), "decided": len(decided), "latencies_ms": lat, "processing_ms_p50": med,
            "age_on_arrival_ms_p50": med_age, "rejected": rejected,
            "rate_fps": (len(decided) - 1) / span if len(decided) > 1 and span > 0 else float("nan")}


def in_process_baseline(rec: Path, frames: int) -> list[float]:
    """The same frames, adapters and kernel in one process, no sockets: read -> depth analyse -> gated HOG ->
    submit both -> decide, per frame (ms). The compute floor the live figure is compared with."""
    import time as _t
    from kernel import Arbiter
    from workcell.adapters_live import kinds
    from workcell.adapters_live.main import _load_cell
    from workcell.adapters_live.recording import Recording, intrinsics_of, load_depth, load_image, pose_of
    from perception_adapters.person_evidence import PersonDetectorAdapter
    recording = Recording(rec)
    cfg = _load_cell(str(rec / "cell.toml"))
    depth, intr = kinds.depth_adapter(recording, "cam1", cfg, "cam1")
    cam = recording.stream("cam1")
    rgb = recording.stream("cam1-rgb")
    hog = PersonDetectorAdapter("hog1", cfg.grid, intr, pose_of(cam), mode="gated",
                                min_person_px=float(rgb["min_person_px"]))
    arb = Arbiter(cfg)
    from kernel import wire
    images = {f.entry["depth_frame"]: f for f in recording.frames("cam1-rgb")}
    out = []
    for f in recording.frames("cam1")[:frames]:
        t0 = _t.monotonic_ns()
        z = load_depth(recording.path(f.entry["file"]), intr.width, intr.height)
        snap = depth.analyse(intr.xyz_from_depth(z), t0)
        dclaim = depth.claim(snap)
        image = load_image(recording.path(images[f.index].entry["file"]), intr.width, intr.height)
        pclaim = hog.process(image, t0, snap).claim
        for c in (dclaim, pclaim):
            src = cfg.source(c["source"])
            arb.submit(wire.seal(c, src.integrity, src.key), _t.monotonic_ns())
        arb.decide(_t.monotonic_ns())
        out.append((_t.monotonic_ns() - t0) / 1e6)
    return out


def danger_radius_mm(perception_s: float) -> tuple[float, float]:
    """The seed 001 cell's ΣT with ``perception_s`` as the perception delay -> (ΣT s, danger radius mm)."""
    from kernel import CellConfig
    from kernel.config import minimum_distance_mm
    from models import iso13855
    cfg = CellConfig.from_toml((HERE.parent / "workcell" / "cells" / "seed001.toml").read_text())
    t = cfg.timing
    total = iso13855.total_response_time_s(t.ttl_ns / 1e9, t.skew_ns / 1e9, t.max_cycle_ns / 1e9,
                                           t.output_latency_ns / 1e9, t.stopping_time_ns / 1e9, perception_s)
    s_mm = minimum_distance_mm(dict(cfg.approach), total)
    mask_mm = 540.0 if cfg.mask is not None else 0.0     # S is measured from the masked envelope's edge (r 0.54 m)
    return total, s_mm + mask_mm


def main(argv=None) -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--frames", type=int, default=60, help="frames per pass at 672 x 376")
    p.add_argument("--frames-hd", type=int, default=12, help="frames per pass at 1920 x 1080")
    p.add_argument("--work", help="keep recordings and logs here (default: a temporary directory)")
    p.add_argument("--priority", choices=("production", "normal", "both"), default="production",
                   help="production: serve, watchdog and adapters with real-time priority where the host allows "
                        "(default); normal: ordinary scheduling; both: each, one after the other")
    p.add_argument("--hd", choices=("yes", "no"), default="yes", help="also 1920x1080")
    ns = p.parse_args(argv)
    root = Path(ns.work) if ns.work else Path(tempfile.mkdtemp(prefix="bench-frames-"))
    root.mkdir(parents=True, exist_ok=True)
    print(f"bench_frames: shared machine, load average {os.getloadavg()[0]:.1f} at start; work in {root}",
          flush=True)
    results = {}
    sizes = [((672, 376), ns.frames, 100)] + ([((1920, 1080), ns.frames_hd, 400)] if ns.hd == "yes" else [])
    priorities = ("production", "normal") if ns.priority == "both" else (ns.priority,)
    for (w, h), n, period in sizes:
        rec = make_recording(root, w, h, n, period)
        base = in_process_baseline(rec, n)
        results[(w, h, "baseline")] = {"latencies_ms": base}
        print(f"{w}x{h} baseline (one process, no sockets): read -> depth -> gated HOG -> kernel p50 "
              f"{statistics.median(base):.1f} ms, p99 {percentile(base, 99):.1f} ms (load {os.getloadavg()[0]:.1f})",
              flush=True)
        for prio, rate in ((p_, r_) for p_ in priorities for r_ in ("native", "max")):
            r = measure(rec, root / f"run_{w}x{h}_{rate}_{prio}", rate, n, prio == "production")
            key = rate if prio == priorities[0] else f"{rate}-{prio}"
            results[(w, h, key)] = r
            lat = r["latencies_ms"]
            text = (f"p50 {statistics.median(lat):.1f} ms, p99 {percentile(lat, 99):.1f} ms" if lat else "no frame "
                    "decided on its own claims")
            print(f"{w}x{h} rate={rate} priority={prio}: {r['decided']}/{r['frames']} frames decided on their own claims; "
                  f"frame to decision {text}; {r['rate_fps']:.1f} frames/s decided "
                  f"(load {os.getloadavg()[0]:.1f})", flush=True)
            print(f"    adapter processing p50 {r['processing_ms_p50']} ms; claim age on arrival at serve p50 "
                  f"{r['age_on_arrival_ms_p50']} ms; rejected {r['rejected'] or 'none'}", flush=True)
    print()
    for (w, h), seed_mm, target in (((672, 376), 3200, 15.0), ((1920, 1080), 5500, None)):
        if (w, h, "native") not in results:
            continue
        lat = results[(w, h, "native")]["latencies_ms"]
        if not lat:
            continue
        p99 = percentile(lat, 99)
        total, radius = danger_radius_mm(p99 / 1000)
        declared_total, declared_radius = danger_radius_mm(0.100)
        verdict = "" if target is None else (f" (target p99 <= {target:.0f} ms: "
                                             f"{'met' if p99 <= target else f'missed by {p99 - target:.1f} ms'})")
        print(f"{w}x{h}: p99 frame to decision {p99:.1f} ms{verdict}; ISO 13855 with it as the perception delay: "
              f"ΣT {total * 1000:.0f} ms, danger radius {radius:.0f} mm (declared 100 ms: {declared_radius:.0f} mm; "
              f"seed 001: {seed_mm} mm)")
    fps = results[(672, 376, "max")]["rate_fps"]
    print(f"672x376 sustained: {fps:.1f} frames/s decided on their own claims with person evidence on "
          f"(target >= 100: {'met' if fps >= 100 else f'missed by {100 - fps:.1f} frames/s'})")
    (root / "bench_frames.json").write_text(json.dumps({f"{w}x{h}_{r}": v for (w, h, r), v in results.items()},
                                                       indent=1))
    return 0


if __name__ == "__main__":
    sys.exit(main())
