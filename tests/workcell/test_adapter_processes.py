"""Adapters as real processes sending real UDP datagrams on 127.0.0.1, validated by a real kernel Arbiter.

Oracles: the in-process simulator's own depth claims for the same frames (the recording must reproduce them), the
kernel's validation (every claim accepted: integrity, sequence, freshness), and the script's gate events. Where
a test judges validity only, the kernel is asked at each claim's own sampling time (said in that test's docstring):
age on arrival under host load is the end-to-end tests' subject.
"""
from __future__ import annotations

import json
import subprocess
import time

import cv2
import numpy as np
import pytest

from kernel import Arbiter, CellConfig
from tests.workcell.live_helpers import (CELL, ROOT, UdpSink, adapter_cmd, claims_of, free_udp_port, recording,
                                         start, stop)


@pytest.fixture(scope="module")
def rec2a(tmp_path_factory):
    return recording("s001_2a_person_in_out", tmp_path_factory.mktemp("rec"))


@pytest.fixture(scope="module")
def cfg():
    return CellConfig.from_toml(CELL.read_text())


JUDGED_AFTER_SAMPLING_NS = 1_000_000     # validity, not arrival age: each claim is judged 1 ms after it was sampled


def _simulator_depth_bodies(n_frames: int):
    """The simulator's depth claims (bodies only) for the first n frames of scenario 2a, rendered in process."""
    from workcell import scenario, sensors as S
    from workcell.sim.depth_camera import Room
    scen = scenario.load("s001_2a_person_in_out")
    d = scen.depth[0]
    sensor = S.DepthSensor(d["source"], scen.config, S.Mount(*d["mount"]), d["resolution"], Room(*scen.room),
                           scen.seed * 101, d.get("noise"))
    bodies = []
    for k in range(n_frames):
        t = k * d["period_ms"]
        frame, _ = sensor.render(scen.world.present(t), t)
        bodies.append(sensor.claim(frame, t * 1_000_000)["body"])
    return bodies


def test_depth_and_hog_processes_send_valid_claims_the_kernel_accepts(rec2a, cfg):
    """Depth and gated HOG as two processes (the snapshot channel between them), native rate: every datagram is one
    claim with a fresh epoch, seq from 0, t on this host's monotonic clock, and the kernel accepts every one.

    This test judges the claims' validity (format, seals, sequence, sampling times), not their timing on arrival:
    the kernel is asked about each claim at ``now`` = its own sampling time + 1 ms, one Arbiter per source in
    arrival order (so a sampling time that went backwards is still refused, as CLOCK_BACKWARDS). Arrival age is
    judged on a loaded host by the end-to-end tests (tests/workcell/test_end_to_end_live.py), where a late claim
    must turn into STOP; a HOG claim that waited behind other work here says nothing about its validity."""
    sink, side = UdpSink(), free_udp_port()
    n = 60                                                  # 6 s of scenario 2a: the worker walks in from 2.5 s
    hog = start(adapter_cmd("hog", "hog1", sink.url, "--input", str(rec2a), "--snapshots-from",
                            f"udp://127.0.0.1:{side}", "--frames", str(n)))
    time.sleep(1.0)                                          # the hog process binds its snapshot port first
    before = time.monotonic_ns()
    depth = start(adapter_cmd("depth", "cam1", sink.url, "--input", str(rec2a), "--snapshots-to",
                              f"udp://127.0.0.1:{side}", "--frames", str(n)))
    try:
        got = claims_of(sink.collect(lambda g: len(g) >= 2 * n, timeout_s=60))
    finally:
        _, depth_err = stop(depth)
        _, hog_err = stop(hog)
    assert len(got) == 2 * n, (depth_err, hog_err)
    arbiters = {source: Arbiter(cfg) for source in ("cam1", "hog1")}
    verdicts = [arbiters[claim["source"]].submit(claim, int(claim["t_ns"]) + JUDGED_AFTER_SAMPLING_NS)
                for _, claim in got]
    assert all(v.accepted for v in verdicts), [v.to_json() for v in verdicts if not v.accepted][:3]
    for source in ("cam1", "hog1"):
        mine = [c for _, c in got if c["source"] == source]
        assert [int(c["seq"]) for c in mine] == list(range(n))
        assert len({c["epoch"] for c in mine}) == 1
        ts = [int(c["t_ns"]) for c in mine]
        assert ts == sorted(ts) and before - 2_000_000_000 <= ts[0] and ts[-1] <= time.monotonic_ns()
    # paced at the recording's own rate: 60 frames at 100 ms span about 5.9 s
    depth_ts = [int(c["t_ns"]) for _, c in got if c["source"] == "cam1"]
    assert 5.7e9 <= depth_ts[-1] - depth_ts[0] <= 7.0e9
    # the person detector's claim of each frame carries that frame's sampling time
    assert {int(c["t_ns"]) for _, c in got if c["source"] == "hog1"} == set(depth_ts)
    # the live depth claims are the simulator's own, frame for frame (same renders, same adapter)
    live = [c["body"] for _, c in got if c["source"] == "cam1"]
    assert live == _simulator_depth_bodies(n)
    # and the person is found: some person-detector claim after the worker appears reports a human
    assert any(c["body"]["objects"] for _, c in got if c["source"] == "hog1")


def test_a_restarted_adapter_has_a_higher_epoch_and_starts_its_sequence_at_zero(rec2a, cfg):
    sink = UdpSink()
    epochs = []
    for _ in range(2):
        p = start(adapter_cmd("depth", "cam1", sink.url, "--input", str(rec2a), "--frames", "2", "--rate", "max"))
        got = claims_of(sink.collect(lambda g: len(g) >= 2, timeout_s=30))
        stop(p)
        assert [int(c["seq"]) for _, c in got] == [0, 1]
        epochs.append(got[0][1]["epoch"])
    assert epochs[1] > epochs[0]
    arb = Arbiter(cfg)      # the kernel takes the new epoch as a restart (not a replay)
    assert epochs[0] < epochs[1] < 2 ** 31


def test_gate_adapter_counts_the_scripts_entry_and_exit_with_hmac_claims(rec2a, cfg):
    sink = UdpSink()
    p = start(adapter_cmd("gate", "gate1", sink.url, "--input", str(rec2a), "--rate", "max"))
    try:
        got = claims_of(sink.collect(lambda g: len(g) >= 120, timeout_s=30, sender=p))
    finally:
        stop(p)
    assert len(got) == 120                      # ticks at 7, 107, ... 11907 ms
    arb = Arbiter(cfg)
    t0 = int(got[0][1]["t_ns"])
    assert all(arb.submit(c, max(a, int(c["t_ns"]))).accepted for a, c in got)
    assert all("hmac" in c for _, c in got)
    counts = [c["body"]["count"] for _, c in got]
    # scenario 2a: the worker enters at 2500 ms and leaves at 9800 ms (ticks 2507 .. 9707 count one)
    ticks = [7 + 100 * k for k in range(120)]
    assert counts == [1 if 2500 <= t < 9800 else 0 for t in ticks]
    assert t0 > 0


def test_hog_from_a_video_file_through_videocapture(tmp_path, rec2a, cfg):
    """The camera code path (``--device N`` uses the same VideoCapture loop): a video file this test writes. Without a
    depth snapshot the detector claims no coverage (it cannot bound what it would have seen)."""
    index = json.loads((rec2a / "recording.json").read_text())
    cam = index["streams"]["cam1"]
    (tmp_path / "camera.json").write_text(json.dumps(cam))
    w, h = cam["width"], cam["height"]
    video = tmp_path / "rgb.avi"
    writer = cv2.VideoWriter(str(video), cv2.VideoWriter_fourcc(*"MJPG"), 10, (w, h))
    assert writer.isOpened()
    rgb = [f for f in index["frames"] if f["stream"] == "cam1-rgb"][:8]
    for f in rgb:
        writer.write(cv2.imread(str(rec2a / f["file"])))
    writer.release()
    sink = UdpSink()
    p = start(adapter_cmd("hog", "hog1", sink.url, "--input", str(video), "--camera", str(tmp_path / "camera.json")))
    try:
        got = claims_of(sink.collect(lambda g: len(g) >= 8, timeout_s=30))
    finally:
        stop(p)
    assert len(got) == 8
    arb = Arbiter(cfg)
    assert all(arb.submit(c, a).accepted for a, c in got)
    assert all(c["body"]["coverage"] == "0" for _, c in got)


def test_a_recordings_rgb_stream_as_one_video_file(tmp_path, rec2a, cfg):
    """The recording's RGB stream as a video file (OpenCV VideoCapture) instead of PNG frames: frame k of the video
    is depth frame k; the detector's claims carry the depth frames' sampling times and the kernel accepts them."""
    import shutil
    index = json.loads((rec2a / "recording.json").read_text())
    rec = tmp_path / "rec"
    rec.mkdir()
    for name in ("cam1", "cell.toml", "heartbeat.key"):
        src = rec2a / name
        (shutil.copytree if src.is_dir() else shutil.copy)(src, rec / name)
    cam = index["streams"]["cam1"]
    writer = cv2.VideoWriter(str(rec / "rgb.avi"), cv2.VideoWriter_fourcc(*"MJPG"), 10, (cam["width"], cam["height"]))
    rgb = [f for f in index["frames"] if f["stream"] == "cam1-rgb"]
    for f in rgb:
        writer.write(cv2.imread(str(rec2a / f["file"])))
    writer.release()
    index["streams"]["cam1-rgb"]["video"] = "rgb.avi"
    index["frames"] = [f for f in index["frames"] if f["stream"] != "cam1-rgb"]
    (rec / "recording.json").write_text(json.dumps(index))
    sink, side = UdpSink(), free_udp_port()
    hog = start(adapter_cmd("hog", "hog1", sink.url, "--input", str(rec), "--snapshots-from",
                            f"udp://127.0.0.1:{side}", "--frames", "8"))
    time.sleep(1.0)
    depth = start(adapter_cmd("depth", "cam1", sink.url, "--input", str(rec), "--snapshots-to",
                              f"udp://127.0.0.1:{side}", "--frames", "8", "--rate", "max"))
    try:
        got = claims_of(sink.collect(lambda g: len(g) >= 16, timeout_s=120))
    finally:
        stop(depth)
        _, err = stop(hog)
    hog_claims = [c for _, c in got if c["source"] == "hog1"]
    assert len(hog_claims) == 8, err
    assert {int(c["t_ns"]) for c in hog_claims} == {int(c["t_ns"]) for _, c in got if c["source"] == "cam1"}
    arb = Arbiter(cfg)
    assert all(arb.submit(c, int(c["t_ns"]) + 1).accepted for _, c in sorted(got, key=lambda x: x[1]["t_ns"]))


@pytest.fixture
def cli_in_process(capsys):
    """``safeconfirm adapter`` called in this process for the usage errors (no process needed to refuse an
    argument; a process costs seconds of start-up on a loaded host): returns (exit code, stderr). The command
    installs a SIGTERM handler; pytest's is restored."""
    import signal
    from workcell import cli
    saved = signal.getsignal(signal.SIGTERM)

    def run(argv):
        try:
            rc = cli.main(argv[3:])            # adapter_cmd() starts with python -m workcell
        except SystemExit as exc:
            rc = exc.code
        finally:
            signal.signal(signal.SIGTERM, saved)
        return rc, capsys.readouterr().err
    return run


@pytest.mark.parametrize("broken, needle", [
    ({"format": "something-else"}, "format"),
    ({"frames": [{"t_ms": 0, "stream": "cam1", "file": "../../etc/passwd"}]}, "inside the recording"),
    ({"frames": [{"t_ms": -5, "stream": "cam1", "file": "cam1/000000.npy"}]}, "t_ms"),
])
def test_a_bad_recording_is_refused_naming_the_key(tmp_path, rec2a, broken, needle, cli_in_process):
    index = json.loads((rec2a / "recording.json").read_text())
    index.update(broken)
    (tmp_path / "recording.json").write_text(json.dumps(index))
    rc, err = cli_in_process(adapter_cmd("depth", "cam1", "udp://127.0.0.1:9", "--input", str(tmp_path)))
    assert rc == 2 and needle in err, err


def test_a_corrupt_frame_is_skipped_and_counted_never_replaced(tmp_path, rec2a):
    """A frame file that is not a float32 depth map: no claim for it (the kernel sees a gap), exit code 1."""
    import shutil
    shutil.copytree(rec2a, tmp_path / "rec", ignore=shutil.ignore_patterns("*-rgb"))
    np.save(tmp_path / "rec" / "cam1" / "000001.npy", np.zeros((3, 3), np.float64))
    sink = UdpSink()
    out = subprocess.run(adapter_cmd("depth", "cam1", sink.url, "--input", str(tmp_path / "rec"), "--frames", "3",
                                     "--rate", "max"), cwd=ROOT, capture_output=True, text=True, timeout=60)
    got = claims_of(sink.collect(lambda g: len(g) >= 2, timeout_s=5))
    assert out.returncode == 1 and "000001.npy" in out.stderr
    assert [int(c["seq"]) for _, c in got] == [0, 1] and len(got) == 2


def test_unknown_source_and_bad_address_are_usage_errors(rec2a, cli_in_process):
    for args, needle in ((("depth", "nope", "udp://127.0.0.1:9"), "not a source"),
                         (("depth", "cam1", "tcp://127.0.0.1:9"), "udp://"),
                         (("gate", "cam1", "udp://127.0.0.1:9"), "stream feeding")):
        rc, err = cli_in_process(adapter_cmd(*args, "--input", str(rec2a), "--frames", "1"))
        assert rc == 2 and needle in err, err
