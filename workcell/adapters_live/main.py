"""``safeconfirm adapter KIND ...``: one adapter as its own process (see ``workcell.adapters_live``).

    safeconfirm adapter depth --cell CELL.toml --source cam1 --send udp://127.0.0.1:5005 --input REC \
        [--snapshots-to udp://127.0.0.1:5101]
    safeconfirm adapter hog   --cell CELL.toml --source hog1 --send udp://127.0.0.1:5005 --input REC \
        --snapshots-from udp://127.0.0.1:5101            # RGB frames of the recording, gated by the depth process
    safeconfirm adapter hog   ... --device 0 --camera CAMERA.json   # a real camera (OpenCV VideoCapture)
    safeconfirm adapter gate | rtls | stereo | omni | keypoint ... --input REC

Exit codes: 0 done (the input ended), 1 frames were unreadable, 2 a usage, configuration or input error.
"""
from __future__ import annotations

import argparse
import json
import signal
import sys
from pathlib import Path

KINDS = ("depth", "hog", "gate", "rtls", "stereo", "omni", "keypoint")
STREAM_KIND = {"depth": "depth", "hog": "rgb", "gate": "gate", "rtls": "tags", "stereo": "stereo",
               "omni": "omni", "keypoint": "keypoints"}


def add_parser(sub) -> None:
    a = sub.add_parser("adapter", help="run one perception adapter as a process, sending claims over UDP")
    a.add_argument("kind", choices=KINDS)
    a.add_argument("--cell", required=True, help="the cell file (source integrity and keys come from it)")
    a.add_argument("--source", required=True, help="the source id this adapter's claims carry")
    a.add_argument("--send", required=True, help="udp://HOST:PORT of serve's claim ingress")
    a.add_argument("--input", help="a recording directory (safeconfirm record), or a video file for hog")
    a.add_argument("--stream", help="the recording's stream to play (default: the one feeding --source)")
    a.add_argument("--rate", default="native", choices=("native", "max"),
                   help="native: frames at their recorded times; max: as fast as the adapter takes them")
    a.add_argument("--device", type=int, help="hog: a camera index for OpenCV VideoCapture")
    a.add_argument("--camera", help="hog with --device/video: JSON with width, height, intrinsics, pose")
    a.add_argument("--snapshots-to", help="depth: send each snapshot to a gated person detector (loopback udp://)")
    a.add_argument("--snapshots-from", help="hog: receive the depth process's snapshots (loopback udp://)")
    a.add_argument("--frames", type=int, help="stop after this many frames")
    a.add_argument("--start-at", type=_start_at,
                   help="monotonic ns at which scenario time 0 begins (shared by several processes; frames already "
                        "past are skipped), or 'stdin': read it from standard input once the adapter is ready")
    a.add_argument("--quiet", action="store_true")
    a.set_defaults(fn=cmd_adapter)


def _start_at(text: str):
    if text == "stdin":
        return text
    if not text.isdigit():
        raise argparse.ArgumentTypeError("must be a monotonic time in ns or 'stdin'")
    return int(text)


def _err(text: str) -> int:
    sys.stderr.write(f"safeconfirm adapter: {text}\n")
    return 2


def _load_cell(path: str):
    """The kernel's configuration of a cell file (its [serve] section, if any, is serve's: DESIGN §8)."""
    import tomllib
    from kernel import CellConfig, ConfigError
    from workcell.serve.config import split_cell
    try:
        data = tomllib.loads(Path(path).read_text())
        return CellConfig.from_dict(split_cell(data)[0])
    except OSError as exc:
        raise ValueError(f"{path}: cannot read: {exc.strerror}") from None
    except tomllib.TOMLDecodeError as exc:
        raise ValueError(f"{path}: not valid TOML: {exc}") from None
    except ConfigError as exc:
        raise ValueError(f"{path}: {exc.key}: {exc.rule}") from None


def cmd_adapter(ns) -> int:
    from workcell.adapters_live import kinds, snapshots
    from workcell.adapters_live.recording import Recording, RecordingError, VideoFrames
    from workcell.adapters_live.transport import TransportError, UdpSender, parse_udp
    signal.signal(signal.SIGTERM, lambda *_: sys.exit(0))     # a stop is a normal end; serve sees the silence
    try:
        cfg = _load_cell(ns.cell)
        if cfg.source(ns.source) is None:
            return _err(f"--source {ns.source!r} is not a source of {ns.cell} "
                        f"(known: {', '.join(s.id for s in cfg.sources)})")
        sender = UdpSender(parse_udp(ns.send, "--send"))
        log = None if ns.quiet else (lambda text: sys.stderr.write(f"safeconfirm adapter: {text}\n"))
        ctx = kinds.Context(cfg, ns.source, sender, ns.rate, ns.frames, start_ns=ns.start_at, log=log)
        if ns.kind == "hog" and (ns.device is not None or (ns.input and not Path(ns.input).is_dir())):
            stats = _hog_capture(ns, ctx, kinds, snapshots, parse_udp, VideoFrames)
        else:
            if not ns.input:
                return _err(f"{ns.kind}: --input RECORDING is required")
            rec = Recording(ns.input)
            stream = ns.stream or rec.stream_feeding(ns.source, STREAM_KIND[ns.kind])
            stats = _run_recording(ns, ctx, rec, stream, kinds, snapshots, parse_udp)
    except (ValueError, TransportError, RecordingError, OSError) as exc:
        return _err(str(exc))
    if log:
        log(f"{ns.source}: {stats.frames} frames, {stats.sent} claims sent, {stats.unreadable} unreadable, "
            f"{sender.dropped} not sent")
    return 1 if stats.unreadable else 0


def _run_recording(ns, ctx, rec, stream, kinds, snapshots, parse_udp):
    if ns.kind == "depth":
        to = parse_udp(ns.snapshots_to, "--snapshots-to") if ns.snapshots_to else None
        return kinds.run_depth(ctx, rec, stream, to)
    if ns.kind == "hog":
        if not ns.snapshots_from:
            raise ValueError("hog on a recording: --snapshots-from udp://127.0.0.1:PORT (the depth process's "
                             "--snapshots-to) is required: gated HOG searches around the depth blobs")
        receiver = snapshots.SnapshotReceiver(parse_udp(ns.snapshots_from, "--snapshots-from"))
        return kinds.run_hog_recording(ctx, rec, stream, receiver)
    if ns.kind == "gate":
        return kinds.run_gate(ctx, rec, stream)
    if ns.kind == "rtls":
        return kinds.run_rtls(ctx, rec, stream)
    if ns.kind == "stereo":
        return kinds.run_stereo(ctx, rec, stream)
    if ns.kind == "omni":
        return kinds.run_omni(ctx, rec, stream)
    if ns.kind == "keypoint":
        return kinds.run_keypoint(ctx, rec, stream)
    raise ValueError(f"adapter kind {ns.kind!r} has no recording player yet (see README 'Running a live cell')")


def _hog_capture(ns, ctx, kinds, snapshots, parse_udp, VideoFrames):
    if not ns.camera:
        raise ValueError("hog on a camera or video: --camera CAMERA.json (width, height, intrinsics, pose) is "
                         "required: coverage needs the camera's geometry")
    try:
        camera = json.loads(Path(ns.camera).read_text())
    except (OSError, ValueError) as exc:
        raise ValueError(f"{ns.camera}: cannot read the camera calibration: {exc}") from None
    video = VideoFrames(ns.device if ns.device is not None else ns.input, int(camera["width"]),
                        int(camera["height"]))
    receiver = (snapshots.SnapshotReceiver(parse_udp(ns.snapshots_from, "--snapshots-from"))
                if ns.snapshots_from else None)
    try:
        return kinds.run_hog_capture(ctx, video, camera, camera, receiver)
    finally:
        video.close()


def main(argv=None) -> int:
    p = argparse.ArgumentParser(prog="safeconfirm")
    add_parser(p.add_subparsers(dest="cmd", required=True))
    ns = p.parse_args(argv)
    return ns.fn(ns)


if __name__ == "__main__":
    sys.exit(main())
