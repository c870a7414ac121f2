"""The stereo and omni adapter processes on small recordings this test renders (seed 000 §3 ceiling stereo head;
seed 000 §2.2 cone-mirror cameras). Oracle: the same perception adapter run in this process on the same image
files gives the same claim bodies; the kernel accepts every datagram."""
from __future__ import annotations

import json
import math

import cv2
import pytest

from kernel import Arbiter, CellConfig
from tests.workcell.live_helpers import CELL, UdpSink, adapter_cmd, claims_of, start, stop
from workcell.adapters_live.recording import FORMAT, VERSION, Recording


def _index(tmp_path, streams, frames):
    (tmp_path / "recording.json").write_text(json.dumps({"format": FORMAT, "version": VERSION, "scenario": "test",
                                                         "duration_ms": 1000, "streams": streams,
                                                         "frames": frames}))
    return Recording(tmp_path)


def _run(kind, source, rec_dir, n):
    sink = UdpSink()
    p = start(adapter_cmd(kind, source, sink.url, "--input", str(rec_dir), "--rate", "max"))
    try:
        got = claims_of(sink.collect(lambda g: len(g) >= n, timeout_s=90, sender=p))
    finally:
        _, err = stop(p)
    return got, err


def test_stereo_process_matches_the_adapter_in_process(tmp_path):
    from perception_adapters import stereo
    from workcell.sim import stereo_scene
    cfg = CellConfig.from_toml(CELL.read_text())
    rig = stereo_scene.ceiling_rig((0.0, 2.5, 3.0), (0.0, 3.0, 0.0), 320, 240)
    refs, frames = [], []
    for i in range(2):
        pair = stereo_scene.render_pair(rig, [], seed=5, noise_seed=100 + i)
        for side, img in (("l", pair.left), ("r", pair.right)):
            cv2.imwrite(str(tmp_path / f"ref{i}{side}.png"), img)
        refs.append([f"ref{i}l.png", f"ref{i}r.png"])
    boxes = [[], [stereo_scene.Box(-0.3, 2.6, 0.2, 3.1, 1.7)], [stereo_scene.Box(0.1, 2.2, 0.6, 2.7, 1.7)]]
    for k, bx in enumerate(boxes):
        pair = stereo_scene.render_pair(rig, bx, seed=5, noise_seed=200 + k)
        cv2.imwrite(str(tmp_path / f"{k}l.png"), pair.left)
        cv2.imwrite(str(tmp_path / f"{k}r.png"), pair.right)
        frames.append({"t_ms": 100 * k, "stream": "head", "file": f"{k}l.png", "right": f"{k}r.png"})
    pose = {"rotation": [list(r) for r in rig.pose.rotation], "position": list(rig.pose.position)}
    rec = _index(tmp_path, {"head": {"kind": "stereo", "feeds": "cam1", "focal_px": rig.focal_px,
                                     "baseline_m": rig.baseline_m, "width": 320, "height": 240, "pose": pose,
                                     "reference": refs, "num_disparities": 32}}, frames)
    got, err = _run("stereo", "cam1", tmp_path, 3)
    assert len(got) == 3, err
    camera = stereo.StereoCamera(rig.focal_px, rig.baseline_m, 320, 240, rig.pose)
    monitor = stereo.StereoMonitor(camera, cfg.grid, "cam1", matcher=stereo.MatcherSettings(num_disparities=32))
    load = lambda name: cv2.imread(str(tmp_path / name), cv2.IMREAD_COLOR)   # noqa: E731
    monitor.capture_reference([(load(a), load(b)) for a, b in refs])
    want = [monitor.process(load(f["file"]), load(f["right"]), 1, k).claim["body"] for k, f in enumerate(frames)]
    assert [c["body"] for _, c in got] == want
    assert any(c["body"]["objects"] for _, c in got)       # the boxes are seen
    arb = Arbiter(cfg)
    # validity (seal, schema, sequence), judged at each claim's own sampling time: on a loaded machine a 320x240
    # stereo frame can take longer than the TTL, and freshness is the end-to-end tests' subject
    verdicts = [arb.submit(c, int(c["t_ns"]) + 1).to_json() for a, c in got]
    assert all(v["accepted"] for v in verdicts), verdicts
    assert rec.frames("head")[2].entry["right"] == "2r.png"


def test_omni_process_matches_the_adapter_in_process(tmp_path):
    from perception_adapters.geometry.omni_geometry import CameraPose, PanoramaGeometry
    from perception_adapters.omni import OmniCamera, OmniPresenceAdapter
    from workcell.sim.omni_scene import Cylinder, OmniRig, render
    cfg = CellConfig.from_toml(CELL.read_text())
    region = [(-2.5, 0.5), (2.5, 0.5), (2.5, 5.5), (-2.5, 5.5)]
    rigs = [OmniRig(-2.8, 0.0), OmniRig(2.8, 0.0, azimuth0_rad=1.0, direction=-1), OmniRig(2.8, 5.8, azimuth0_rad=2.5)]
    cams, refs = [], {}
    for i, rig in enumerate(rigs):
        cx, cy = rig.centre
        cams.append({"id": f"omni-{i}", "pose": {"x": rig.x, "y": rig.y, "azimuth0_rad": rig.azimuth0_rad,
                                                 "direction": rig.direction},
                     "panorama": {"cx": cx, "cy": cy, "r_inner": rig.r_inner, "r_outer": rig.r_outer, "width": 720,
                                  "height": 96},
                     "image_shape": [rig.size, rig.size], "range_m": 10.0, "reference": f"ref{i}.png"})
        cv2.imwrite(str(tmp_path / f"ref{i}.png"), render(rig, [], seed=100 + i))
    frames = []
    for k, people in enumerate(([], [Cylinder(0.5, 3.0)], [Cylinder(-1.0, 2.0), Cylinder(1.5, 4.5)])):
        files = {}
        for i, rig in enumerate(rigs):
            cv2.imwrite(str(tmp_path / f"{k}-{i}.png"), render(rig, list(people), seed=10 * k + i))
            files[f"omni-{i}"] = f"{k}-{i}.png"
        frames.append({"t_ms": 100 * k, "stream": "omni", "files": files})
    _index(tmp_path, {"omni": {"kind": "omni", "feeds": "cam1", "region": [list(p) for p in region],
                               "cameras": cams}}, frames)
    got, err = _run("omni", "cam1", tmp_path, 3)
    assert len(got) == 3, err
    adapter = OmniPresenceAdapter("cam1", cfg.grid, region,
                                  [OmniCamera(c["id"], CameraPose(**c["pose"]), PanoramaGeometry(**c["panorama"]),
                                              tuple(c["image_shape"]), 10.0) for c in cams])
    for c in cams:
        adapter.set_reference(c["id"], cv2.imread(str(tmp_path / c["reference"]), cv2.IMREAD_UNCHANGED))
    want = [adapter.snapshot({cid: cv2.imread(str(tmp_path / rel), cv2.IMREAD_UNCHANGED)
                              for cid, rel in f["files"].items()}, 1)["body"] for f in frames]
    assert [c["body"] for _, c in got] == want
    assert [len(c["body"]["objects"]) for _, c in got][0] == 0 and got[1][1]["body"]["objects"]
    arb = Arbiter(cfg)
    assert all(arb.submit(c, int(c["t_ns"]) + 1).accepted for a, c in got)
    assert math.isfinite(got[1][0])


def test_keypoint_process_matches_the_adapter_in_process(tmp_path):
    """Seed 002's keypoint fusion as a process: a person walking towards the robot, keypoints and depth maps rendered
    by workcell.sim.keypoint_tracks; the claims equal the in-process adapter's on the same files."""
    import numpy as np
    from perception_adapters.geometry.stereo_geometry import StereoPose
    from perception_adapters.keypoint_fusion import KeypointFusionAdapter, PersonKeypoints, StereoRig
    from workcell.sim.keypoint_tracks import StereoHead, render_track, straight
    cfg = CellConfig.from_toml(CELL.read_text())
    head = StereoHead(pose=StereoPose.looking_at((0.0, -0.3, 1.6), (0.0, 5.0, 0.4)))
    track = render_track(straight((0.5, 4.5), (0.5, 2.5), 1.0), 6, fps=10.0, head=head, seed=3)
    frames = []
    for k, f in enumerate(track):
        np.save(tmp_path / f"{k}.npy", f.depth.astype(np.float32))
        rows = lambda a: None if a is None else [None if np.isnan(p).any() else [float(p[0]), float(p[1])]  # noqa
                                                 for p in a]
        frames.append({"t_ms": 100 * k, "stream": "kp", "file": f"{k}.npy",
                       "persons": [{"id": "p", "left": rows(f.left), "right": rows(f.right)}]})
    pose = {"rotation": [list(r) for r in head.pose.rotation], "position": list(head.pose.position)}
    rig = {"focal_px": head.focal_px, "cx": head.cx, "cy": head.cy, "baseline_m": head.baseline_m,
           "width": head.width, "height": head.height, "pose": pose}
    _index(tmp_path, {"kp": {"kind": "keypoints", "feeds": "cam1", "rig": rig}}, frames)
    got, err = _run("keypoint", "cam1", tmp_path, len(frames))
    assert len(got) == len(frames), err
    adapter = KeypointFusionAdapter("cam1", cfg.grid, StereoRig(head.focal_px, head.cx, head.cy, head.baseline_m,
                                                                head.width, head.height, head.pose))
    want = []
    for f in frames:
        persons = [PersonKeypoints("p", np.array([[np.nan, np.nan] if r is None else r for r in p["left"]], float),
                                   None if p["right"] is None else
                                   np.array([[np.nan, np.nan] if r is None else r for r in p["right"]], float))
                   for p in f["persons"]]
        want.append(adapter.snapshot(persons, np.load(tmp_path / f["file"]), 1)["body"])
    assert [c["body"] for _, c in got] == want
    assert all(c["body"]["objects"] for _, c in got)
    arb = Arbiter(cfg)
    verdicts = [arb.submit(c, int(c["t_ns"]) + 1).to_json() for _, c in got]
    assert all(v["accepted"] for v in verdicts), verdicts
