"""One small loop per adapter kind: take a frame, stamp it with the host clock, let the (untrusted) perception adapter
make its claim, seal it, send it. Nothing here judges anything; every value is checked again by the kernel.

Every loop is bounded by its input (the recording's frames, ``--frames`` for a camera) and every wait by a timeout.
A frame that cannot be read is counted and skipped (the source's silence then reads as danger in the kernel); a
claim that cannot be sent is counted (the kernel sees the gap).
"""
from __future__ import annotations

import bisect

import json
import sys
import time
from dataclasses import dataclass, field

from workcell.adapters_live import snapshots as snapshot_channel
from workcell.adapters_live.recording import (Pacer, Recording, RecordingError, VideoFrames, intrinsics_of,
                                              load_depth, load_image, pose_of)
from workcell.adapters_live.transport import ClaimStamper, UdpSender, new_epoch

now_ns = time.monotonic_ns          # DESIGN §8 "One clock": the host's monotonic clock, as serve's


@dataclass
class LoopStats:
    frames: int = 0
    sent: int = 0
    unreadable: int = 0
    errors: list = field(default_factory=list)

    def fail(self, text: str) -> None:
        self.unreadable += 1
        if len(self.errors) < 20:
            self.errors.append(text)
        sys.stderr.write(f"safeconfirm adapter: {text}\n")


@dataclass
class Context:
    """What every loop gets: the cell configuration, its source id, the destination, pacing and limits."""

    cfg: object
    source: str
    sender: UdpSender
    rate: str = "native"
    max_frames: int | None = None
    epoch: int | None = None
    start_ns: object = None           # --start-at: scenario time 0 on the monotonic clock (int), or "stdin"
    log: object = None                # a callable(str) for progress lines, or None
    on_claim: object = None           # a callable(frame_index, sealed_claim) (benchmarks, tests)

    def pacer(self) -> Pacer:
        start = self.start_ns
        if start == "stdin":                # a launcher sends the common start once every process is ready
            line = sys.stdin.readline().strip()
            if not line.isdigit():
                raise ValueError(f"--start-at stdin: expected a monotonic time in ns on stdin, got {line[:40]!r}")
            start = int(line)
        return Pacer(self.rate, start_ns=start)

    def stamper(self, kind: str) -> ClaimStamper:
        epoch = self.epoch if self.epoch is not None else new_epoch()
        st = ClaimStamper(self.cfg, self.source, epoch, kind)
        if st.withdrawn:
            sys.stderr.write(f"safeconfirm adapter: warning: {st.withdrawn}\n")
        if self.log:
            self.log(f"{self.source}: epoch {epoch}, integrity {st.source.integrity}, sending to "
                     f"{self.sender.address}")
        return st

    def send(self, stamper: ClaimStamper, claim: dict, stats: LoopStats, index: int) -> None:
        sealed = stamper.stamp(claim)
        if self.sender.send(sealed):
            stats.sent += 1
        if self.on_claim:
            self.on_claim(index, sealed)


def _limit(frames, max_frames):
    return frames if max_frames is None else frames[:max_frames]


# --- depth change (seed 001 §3.2) ------------------------------------------------------------------------------------
def depth_adapter(rec: Recording, stream_name: str, cfg, source: str):
    from perception_adapters.depth_change import DepthChangeAdapter
    stream = rec.stream(stream_name)
    intr, pose = intrinsics_of(stream, rec.where), pose_of(stream, rec.where)
    robot = tuple(stream.get("robot_centre", (*cfg.machine_position, 0.0)))
    adapter = DepthChangeAdapter(source, cfg.grid, intr, pose, robot_centre=robot)
    refs = stream.get("reference") or []
    if not refs:
        raise RecordingError(rec.where, f"streams.{stream_name}.reference", "a depth stream needs its empty-room "
                                                                           "reference frames")
    adapter.record_reference([intr.xyz_from_depth(load_depth(rec.path(r), intr.width, intr.height)) for r in refs])
    # the sensor-fault stages every depth claim goes through (frozen, moved, blinded; docs/RELIABILITY.md), as in
    # the simulator, so a live claim equals the simulator's frame for frame
    from perception_adapters.diagnostics import DiagnosedDepth, FrozenStream
    return DiagnosedDepth(adapter, frozen=FrozenStream(window=3)), intr


def run_depth(ctx: Context, rec: Recording, stream_name: str, snapshots_to=None) -> LoopStats:
    """Depth frames -> ``objects`` claims; optionally each snapshot to a gated person detector process.

    With ``--rate max`` and a person detector, the claim of frame k is sent only once the detector has sent its
    claim of frame k - 1 (its acknowledgement, bounded wait): the recording is played as fast as *both* adapters
    take it, so every frame can be decided on its own pair of claims, while the depth analysis of frame k still
    overlaps the detector's work on frame k - 1."""
    adapter, intr = depth_adapter(rec, stream_name, ctx.cfg, ctx.source)
    stamper, stats, pacer = ctx.stamper("objects"), LoopStats(), ctx.pacer()
    side = snapshot_channel.SnapshotSender(snapshots_to) if snapshots_to else None
    paced_by_detector = side is not None and ctx.rate == "max"
    previous = None
    for frame in _limit(rec.frames(stream_name), ctx.max_frames):
        if not pacer.wait_for(frame.t_ms):
            continue
        t_ns = now_ns()                                   # sampling: the frame is taken now
        try:
            depth = load_depth(rec.path(frame.entry["file"]), intr.width, intr.height)
        except (ValueError, KeyError) as exc:
            stats.fail(str(exc))
            continue
        stats.frames += 1
        snap = adapter.analyse(intr.xyz_from_depth(depth), t_ns)
        if side is not None:                             # the person detector starts while we seal and send
            side.send(snapshot_channel.encode(frame.index, snap))
        if paced_by_detector and previous is not None:
            side.wait_ack(previous, timeout_s=2.0)
        ctx.send(stamper, adapter.claim(snap), stats, frame.index)
        previous = frame.index
    return stats


# --- HOG person evidence (seed 001 §3.3, Algorithm 2) ----------------------------------------------------------------
def _person_adapter(cfg, source: str, stream: dict, intr, pose, mode: str | None, min_person_px: float | None):
    from perception_adapters.diagnostics import DiagnosedPersonDetector, FrozenStream
    from perception_adapters.person_evidence import PersonDetectorAdapter
    detector = PersonDetectorAdapter(source, cfg.grid, intr, pose, mode=mode or stream.get("hog_mode", "gated"),
                                     min_person_px=float(min_person_px or stream.get("min_person_px", 110)))
    # frozen and blinded images leave the detector's coverage (H3), as in the simulator
    return DiagnosedPersonDetector(detector, frozen=FrozenStream(window=3, min_noise=0.25))


def run_hog_recording(ctx: Context, rec: Recording, stream_name: str, receiver, mode=None, min_person_px=None,
                      idle_timeout_s: float = 10.0, first_timeout_s: float = 600.0) -> LoopStats:
    """RGB frames of a recording, driven by the depth process's snapshots: each snapshot names its frame, whose RGB
    image (the same capture) is searched around its blobs; the claim carries the frame's sampling time."""
    stream = rec.stream(stream_name)
    camera = rec.stream(stream["camera"])
    intr, pose = intrinsics_of(camera, rec.where), pose_of(camera, rec.where)
    adapter = _person_adapter(ctx.cfg, ctx.source, stream, intr, pose, mode, min_person_px)
    by_depth_frame = {f.entry.get("depth_frame", f.index): f for f in rec.frames(stream_name)}
    last = max(by_depth_frame) if by_depth_frame else -1
    if ctx.max_frames is not None:
        last = min(last, ctx.max_frames - 1)
    video = VideoFrames(str(rec.path(stream["video"], "video")), intr.width, intr.height) \
        if stream.get("video") else None              # one video file for the stream: frame k is depth frame k
    if video is not None:
        by_depth_frame = {k: None for k in range(len(rec.frames(stream["camera"])))}
        last = len(by_depth_frame) - 1 if ctx.max_frames is None else min(len(by_depth_frame), ctx.max_frames) - 1
    position = 0
    stamper, stats = ctx.stamper("objects"), LoopStats()
    order = sorted(by_depth_frame)
    # The RGB image of a frame does not depend on its depth snapshot: it is decoded while this process waits for
    # the snapshot (frame k + 1's image right after frame k's claim is sent), so the decode is off the frame to
    # decision path, as with a camera, whose image is in memory when it is captured.
    prefetched: dict[int, object] = {}

    def decode(k: int):
        return load_image(rec.path(by_depth_frame[k].entry["file"]), intr.width, intr.height)

    def prefetch(k: int | None) -> None:
        prefetched.clear()
        if video is None and k is not None and k <= last:
            try:
                prefetched[k] = decode(k)
            except (ValueError, KeyError):
                pass                                      # decoded again on demand, where the error is counted

    def following(k: int) -> int | None:
        i = bisect.bisect_right(order, k)
        return order[i] if i < len(order) else None

    prefetch(order[0] if order else None)
    for _ in range(len(by_depth_frame) * 4 + 10):        # bounded: at most a few datagrams per frame
        view = receiver.receive(idle_timeout_s if stats.frames else first_timeout_s)
        if view is None:
            break                                         # the depth process ended (or is silent): stop
        if view.frame not in by_depth_frame:
            continue
        try:
            if video is None:
                image = prefetched.pop(view.frame, None)
                if image is None:
                    image = decode(view.frame)
            else:
                image = None
                while position <= view.frame:             # a video is read in order; frames the depth skipped too
                    image = video.read()
                    position += 1
                if image is None:
                    raise ValueError(f"{stream['video']}: no frame {view.frame}")
        except (ValueError, KeyError) as exc:
            stats.fail(str(exc))
            continue
        stats.frames += 1
        psnap = adapter.process(image, view.t_ns, view)
        ctx.send(stamper, psnap.claim, stats, view.frame)
        receiver.ack(view.frame)
        if view.frame >= last:
            break
        prefetch(following(view.frame))
    return stats


def run_hog_capture(ctx: Context, video: VideoFrames, cfg_stream: dict, camera: dict, receiver=None, mode=None,
                    min_person_px=None, max_snapshot_age_ms: int = 100, max_frames: int = 100_000) -> LoopStats:
    """RGB frames from OpenCV VideoCapture (a camera with ``--device N``, or a video file), stamped when read.
    Gating uses the newest depth snapshot no older than ``max_snapshot_age_ms``; without one the adapter searches
    nothing it cannot bound and claims no coverage (stricter)."""
    intr, pose = intrinsics_of(camera), pose_of(camera)
    adapter = _person_adapter(ctx.cfg, ctx.source, cfg_stream, intr, pose, mode, min_person_px)
    stamper, stats = ctx.stamper("objects"), LoopStats()
    newest = None
    limit = min(ctx.max_frames or max_frames, max_frames)
    for index in range(limit):
        image = video.read()
        t_ns = now_ns()
        if image is None:
            break
        stats.frames += 1
        if receiver is not None:
            newest = receiver.newest() or newest
        depth = newest if newest is not None and t_ns - newest.t_ns <= max_snapshot_age_ms * 1_000_000 else None
        psnap = adapter.process(image, t_ns, depth)
        ctx.send(stamper, psnap.claim, stats, index)
    return stats


# --- entry/exit gate (seed 000 §3.4) ---------------------------------------------------------------------------------
def run_gate(ctx: Context, rec: Recording, stream_name: str) -> LoopStats:
    """Gate events of a recording; a people-count claim every ``period_ms`` (hmac, from the cell's key)."""
    from perception_adapters.people_gate import GateCountError, GateEvent, PeopleGate
    stream = rec.stream(stream_name)
    src = ctx.cfg.source(ctx.source)
    if src is None or src.key is None:
        raise RecordingError(rec.where, "feeds", f"gate source {ctx.source!r} needs an hmac key in the cell file")
    gate = PeopleGate(ctx.source, src.key, max_people=ctx.cfg.limits.max_people)
    events = rec.frames(stream_name)
    period, phase = int(stream.get("period_ms", 100)), int(stream.get("phase_ms", 0))
    end_ms = int(rec.data.get("duration_ms", 0))
    stamper, stats, pacer = ctx.stamper("people_count"), LoopStats(), ctx.pacer()
    k, ticks = 0, range(phase, end_ms + 1, period)
    for index, tick in enumerate(_limit(list(ticks), ctx.max_frames)):
        taken = pacer.wait_for(tick)
        t_ns = now_ns()
        while k < len(events) and events[k].t_ms <= tick:
            e = events[k].entry["event"]
            gate.record(GateEvent(t_ns, e["direction"], e.get("tag")))
            k += 1
        if not taken:
            continue
        try:
            claim = gate.claim(t_ns)
        except GateCountError as exc:            # an undefined count: no claim (the kernel reads silence, C2)
            stats.fail(f"gate count undefined: {exc}")
            continue
        stats.frames += 1
        ctx.send(stamper, claim, stats, index)
    return stats


# --- RTLS tag readings -> cell frame (seed 001 §3.4) -----------------------------------------------------------------
def run_rtls(ctx: Context, rec: Recording, stream_name: str) -> LoopStats:
    """RTLS-frame readings of a recording (``readings.jsonl``), each batch taken at its time, converted to the cell
    frame and filtered by ``perception_adapters.rtls``; one ``tags`` claim per batch."""
    from perception_adapters.rtls import RtlsAdapter, RtlsConfig, RtlsToCell
    stream = rec.stream(stream_name)
    tc = stream.get("to_cell", {})
    adapter = RtlsAdapter(ctx.source, RtlsToCell(float(tc.get("yaw_rad", 0.0)), float(tc.get("tx", 0.0)),
                                                 float(tc.get("ty", 0.0))),
                          RtlsConfig(dispersion_m=float(stream.get("dispersion_m", 0.2))), grid=ctx.cfg.grid)
    batches = _reading_batches(rec, stream)
    stamper, stats, pacer = ctx.stamper("tags"), LoopStats(), ctx.pacer()
    for index, (t_ms, readings) in enumerate(_limit(batches, ctx.max_frames)):
        if not pacer.wait_for(t_ms):
            continue
        t_ns = now_ns()
        for r in readings:
            adapter.add(r["tag"], t_ns, float(r["x"]), float(r["y"]))
        stats.frames += 1
        ctx.send(stamper, adapter.snapshot(t_ns), stats, index)
    return stats


def _reading_batches(rec: Recording, stream: dict) -> list[tuple[int, list[dict]]]:
    path = rec.path(stream.get("readings", ""), "readings")
    batches: dict[int, list[dict]] = {}
    try:
        lines = path.read_text().splitlines()
    except OSError as exc:
        raise RecordingError(str(path), "<file>", f"cannot read tag readings: {exc.strerror}") from None
    for n, line in enumerate(lines[:1_000_000]):
        try:
            r = json.loads(line)
            t = int(r["t_ms"])
            float(r["x"]), float(r["y"]), str(r["tag"])
        except (ValueError, KeyError, TypeError) as exc:
            raise RecordingError(str(path), f"line {n + 1}", f"needs t_ms, tag, x, y ({exc})") from None
        batches.setdefault(t, []).append(r)
    return sorted(batches.items())


# --- ceiling stereo head (seed 000 §3) -------------------------------------------------------------------------------
def run_stereo(ctx: Context, rec: Recording, stream_name: str) -> LoopStats:
    """Left/right image pairs -> ``perception_adapters.stereo.StereoMonitor`` claims. The stream gives the rectified
    head (``focal_px``, ``baseline_m``, ``width``, ``height``, ``pose``: position, target or rotation) and the
    empty-scene reference pairs; each frame entry has ``file`` (left) and ``right``."""
    from perception_adapters.geometry.stereo_geometry import StereoPose
    from perception_adapters import stereo
    stream = rec.stream(stream_name)
    try:
        p = stream["pose"]
        pose = StereoPose(tuple(tuple(float(v) for v in row) for row in p["rotation"]),
                          tuple(float(v) for v in p["position"]))
        camera = stereo.StereoCamera(float(stream["focal_px"]), float(stream["baseline_m"]), int(stream["width"]),
                                     int(stream["height"]), pose)
    except (KeyError, TypeError, ValueError, AttributeError) as exc:
        raise RecordingError(rec.where, f"streams.{stream_name}", f"a stereo stream needs focal_px, baseline_m, "
                                                                 f"width, height, pose ({exc})") from None
    monitor = stereo.StereoMonitor(camera, ctx.cfg.grid, ctx.source,
                                   matcher=stereo.MatcherSettings(num_disparities=int(stream.get("num_disparities",
                                                                                                 32))))
    w, h = camera.width, camera.height
    monitor.capture_reference([(load_image(rec.path(a), w, h), load_image(rec.path(b), w, h))
                               for a, b in stream.get("reference", [])])
    stamper, stats, pacer = ctx.stamper("objects"), LoopStats(), ctx.pacer()
    for frame in _limit(rec.frames(stream_name), ctx.max_frames):
        if not pacer.wait_for(frame.t_ms):
            continue
        t_ns = now_ns()
        try:
            left = load_image(rec.path(frame.entry["file"]), w, h)
            right = load_image(rec.path(frame.entry["right"], "right"), w, h)
        except (ValueError, KeyError) as exc:
            stats.fail(str(exc))
            continue
        stats.frames += 1
        result = monitor.process(left, right, t_ns, stamper.seq)
        ctx.send(stamper, result.claim, stats, frame.index)
    return stats


# --- omni-directional presence (seed 000 §2.2) -----------------------------------------------------------------------
def omni_adapter(rec: Recording, stream_name: str, cfg, source: str):
    """The stream gives the monitored region and each cone-mirror camera (pose, panorama, image shape, range,
    blind sectors, its empty-area reference image)."""
    import cv2
    from perception_adapters.geometry.omni_geometry import AzimuthZone, CameraPose as OmniPose, PanoramaGeometry
    from perception_adapters.omni import OmniCamera, OmniPresenceAdapter
    stream = rec.stream(stream_name)
    try:
        cams = [OmniCamera(str(c["id"]), OmniPose(**c["pose"]), PanoramaGeometry(**c["panorama"]),
                           tuple(int(v) for v in c["image_shape"]), float(c["range_m"]),
                           tuple(AzimuthZone(float(a), float(b)) for a, b in c.get("blind_sectors", [])))
                for c in stream["cameras"]]
        adapter = OmniPresenceAdapter(source, cfg.grid, [tuple(p) for p in stream["region"]], cams)
    except (KeyError, TypeError, ValueError) as exc:
        raise RecordingError(rec.where, f"streams.{stream_name}", f"an omni stream needs region and cameras (id, "
                                                                 f"pose, panorama, image_shape, range_m): {exc}") from None
    for c in stream["cameras"]:
        image = cv2.imread(str(rec.path(c["reference"], "reference")), cv2.IMREAD_UNCHANGED)
        if image is None:
            raise RecordingError(rec.where, f"streams.{stream_name}.cameras", f"cannot read {c['reference']}")
        adapter.set_reference(str(c["id"]), image)
    return adapter


def run_omni(ctx: Context, rec: Recording, stream_name: str) -> LoopStats:
    """One synchronised set of omni images per frame (``files``: camera id -> image); a camera whose image is
    missing or unreadable contributes nothing (the adapter then claims less)."""
    import cv2
    adapter = omni_adapter(rec, stream_name, ctx.cfg, ctx.source)
    stamper, stats, pacer = ctx.stamper("objects"), LoopStats(), ctx.pacer()
    for frame in _limit(rec.frames(stream_name), ctx.max_frames):
        if not pacer.wait_for(frame.t_ms):
            continue
        t_ns = now_ns()
        images = {}
        for cam_id, rel in dict(frame.entry.get("files", {})).items():
            image = cv2.imread(str(rec.path(rel, "files")), cv2.IMREAD_UNCHANGED)
            if image is None:
                stats.fail(f"{rel}: not a readable image")
            images[str(cam_id)] = image
        stats.frames += 1
        try:
            claim = adapter.snapshot(images, t_ns)
        except ValueError as exc:                    # a frame of the wrong shape: no claim (silence reads as danger)
            stats.fail(f"frame {frame.index}: {exc}")
            continue
        ctx.send(stamper, claim, stats, frame.index)
    return stats


# --- keypoint depth fusion (seed 002 §3-5) ---------------------------------------------------------------------------
def _keypoints(rows, what: str):
    """[[x, y] or null, ...] -> (K, 2) float array, NaN for a keypoint the pose model did not find."""
    import numpy as np
    if rows is None:
        return None
    try:
        return np.array([[np.nan, np.nan] if r is None else [float(r[0]), float(r[1])] for r in rows], dtype=float)
    except (TypeError, ValueError, IndexError) as exc:
        raise ValueError(f"{what}: keypoints must be [[x, y] or null, ...] ({exc})") from None


def keypoint_adapter(rec: Recording, stream_name: str, cfg, source: str):
    from perception_adapters.geometry.stereo_geometry import StereoPose
    from perception_adapters.keypoint_fusion import FusionSettings, KeypointFusionAdapter, StereoRig
    stream = rec.stream(stream_name)
    try:
        r = stream["rig"]
        pose = StereoPose(tuple(tuple(float(v) for v in row) for row in r["pose"]["rotation"]),
                          tuple(float(v) for v in r["pose"]["position"]))
        rig = StereoRig(float(r["focal_px"]), float(r["cx"]), float(r["cy"]), float(r["baseline_m"]),
                        int(r["width"]), int(r["height"]), pose)
        settings = FusionSettings(**stream.get("settings", {}))
    except (KeyError, TypeError, ValueError) as exc:
        raise RecordingError(rec.where, f"streams.{stream_name}.rig", f"a keypoint stream needs rig focal_px, cx, "
                                                                     f"cy, baseline_m, width, height, pose ({exc})") from None
    return KeypointFusionAdapter(source, cfg.grid, rig, settings), rig


def run_keypoint(ctx: Context, rec: Recording, stream_name: str) -> LoopStats:
    """Per frame: the pose model's keypoints of each person (left and right image, ``persons``) and the stereo
    head's depth map (``file``, float32 metres) -> the seed 002 fusion adapter's human-evidence claim."""
    from perception_adapters.keypoint_fusion import PersonKeypoints
    adapter, rig = keypoint_adapter(rec, stream_name, ctx.cfg, ctx.source)
    stamper, stats, pacer = ctx.stamper("objects"), LoopStats(), ctx.pacer()
    for frame in _limit(rec.frames(stream_name), ctx.max_frames):
        if not pacer.wait_for(frame.t_ms):
            continue
        t_ns = now_ns()
        try:
            depth = load_depth(rec.path(frame.entry["file"]), rig.width, rig.height)
            persons = [PersonKeypoints(str(p["id"]), _keypoints(p["left"], "left"), _keypoints(p.get("right"), "right"))
                       for p in frame.entry.get("persons", [])]
            claim = adapter.snapshot(persons, depth, t_ns)
        except (ValueError, KeyError, TypeError) as exc:
            stats.fail(f"frame {frame.index}: {exc}")
            continue
        stats.frames += 1
        ctx.send(stamper, claim, stats, frame.index)
    return stats
