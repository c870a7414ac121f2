"""The recording directory an adapter process plays (written by ``safeconfirm record``, or by hand for a real camera).

Layout::

    DIR/recording.json          the index (below)
    DIR/<stream>/NNNNNN.npy     depth frames: float32 z in metres, shape (height, width); NaN = no measurement
    DIR/<stream>/reference-K.npy  the empty-room reference frames of a depth stream (seed 001 Algorithm 1 step 3)
    DIR/<stream>/NNNNNN.png     RGB frames (PNG or JPEG), or one video file for the whole stream
    DIR/<stream>/readings.jsonl RTLS tag readings in the RTLS frame, one JSON object a line

Index (JSON)::

    {"format": "safeconfirm.recording", "version": 1, "scenario": "...", "cell": "seed001.toml",
     "duration_ms": 12000,
     "streams": {"cam1": {"kind": "depth", "feeds": "cam1", "width": 336, "height": 188,
                          "intrinsics": {"fx": .., "fy": .., "cx": .., "cy": ..},
                          "pose": {"rotation": [[..], [..], [..]], "position": [x, y, z]},
                          "robot_centre": [x, y, z], "reference": ["cam1/reference-0.npy", ...]},
                 "cam1-rgb": {"kind": "rgb", "feeds": "hog1", "camera": "cam1", "hog_mode": "gated",
                              "min_person_px": 40, "video": null},
                 "gate1": {"kind": "gate", "feeds": "gate1", "period_ms": 100},
                 "rtls1": {"kind": "tags", "feeds": "rtls1", "readings": "rtls1/readings.jsonl",
                           "to_cell": {"yaw_rad": 0.0, "tx": -3.0, "ty": -0.4}, "dispersion_m": 0.14}},
     "frames": [{"t_ms": 0, "stream": "cam1", "file": "cam1/000000.npy"},
                {"t_ms": 0, "stream": "cam1-rgb", "file": "cam1-rgb/000000.png", "depth_frame": 0},
                {"t_ms": 2500, "stream": "gate1", "event": {"direction": "entry", "tag": "worker"}}, ...]}

``t_ms`` is the frame's scenario time; ``feeds`` names the cell source whose claims the stream's adapter makes.
Every path stays inside DIR. A recording that breaks any rule is refused with a ``RecordingError`` naming the file,
the key and the rule; a frame file that cannot be read is an error for that frame (the adapter skips it and the
source's silence reads as danger), never a silently substituted frame.
"""
from __future__ import annotations

import json
import math
import time
from dataclasses import dataclass
from pathlib import Path

import numpy as np

FORMAT = "safeconfirm.recording"
VERSION = 1
INDEX = "recording.json"
STREAM_KINDS = ("depth", "rgb", "gate", "tags", "stereo", "omni", "keypoints")
MAX_INDEX_BYTES = 64 * 1024 * 1024


class RecordingError(ValueError):
    def __init__(self, where: str, key: str, rule: str):
        super().__init__(f"{where}: {key}: {rule}")
        self.where, self.key, self.rule = where, key, rule


@dataclass(frozen=True)
class Frame:
    index: int          # position within its stream (0, 1, ...)
    t_ms: int           # scenario time
    entry: dict         # the index entry (file, event, depth_frame, ...)


class Recording:
    def __init__(self, root: Path | str):
        self.root = Path(root)
        path = self.root / INDEX
        self.where = str(path)
        try:
            raw = path.read_bytes()
        except OSError as exc:
            raise RecordingError(self.where, "<file>", f"cannot read the index: {exc.strerror or exc}") from None
        if len(raw) > MAX_INDEX_BYTES:
            raise RecordingError(self.where, "<file>", f"index larger than {MAX_INDEX_BYTES} bytes")
        try:
            data = json.loads(raw)
        except (ValueError, UnicodeDecodeError) as exc:
            raise RecordingError(self.where, "<json>", f"not valid JSON: {exc}") from None
        self.data = self._check(data)
        self.streams: dict = self.data["streams"]
        self._frames: dict[str, list[Frame]] = {name: [] for name in self.streams}
        for i, f in enumerate(self.data["frames"]):
            self._frames[f["stream"]].append(Frame(len(self._frames[f["stream"]]), f["t_ms"], f))

    # -- validation ---------------------------------------------------------------------------------------------
    def _check(self, data) -> dict:
        w = self.where
        if not isinstance(data, dict):
            raise RecordingError(w, "<root>", "must be a JSON object")
        if data.get("format") != FORMAT:
            raise RecordingError(w, "format", f"must be {FORMAT!r}")
        if data.get("version") != VERSION:
            raise RecordingError(w, "version", f"must be {VERSION}")
        streams = data.get("streams")
        if not isinstance(streams, dict) or not streams:
            raise RecordingError(w, "streams", "must be a non-empty object")
        for name, s in streams.items():
            if not isinstance(s, dict) or s.get("kind") not in STREAM_KINDS:
                raise RecordingError(w, f"streams.{name}.kind", f"must be one of {', '.join(STREAM_KINDS)}")
            if not isinstance(s.get("feeds"), str) or not s["feeds"]:
                raise RecordingError(w, f"streams.{name}.feeds", "must name the cell source it feeds")
        frames = data.get("frames")
        if not isinstance(frames, list):
            raise RecordingError(w, "frames", "must be a list")
        last: dict[str, int] = {}
        for i, f in enumerate(frames):
            key = f"frames[{i}]"
            if not isinstance(f, dict) or f.get("stream") not in streams:
                raise RecordingError(w, f"{key}.stream", "must name a stream of the index")
            t = f.get("t_ms")
            if not isinstance(t, int) or isinstance(t, bool) or t < 0:
                raise RecordingError(w, f"{key}.t_ms", "must be an integer >= 0 (ms of scenario time)")
            if t < last.get(f["stream"], -1):
                raise RecordingError(w, f"{key}.t_ms", "frames of one stream must be in time order")
            last[f["stream"]] = t
            if "file" in f:
                self.path(f["file"], f"{key}.file")
        return data

    def path(self, rel, key: str = "file") -> Path:
        """A path of the index, resolved inside the recording (no absolute paths, no '..')."""
        if not isinstance(rel, str) or not rel or rel.startswith(("/", "\\")) or ".." in Path(rel).parts:
            raise RecordingError(self.where, key, f"{rel!r} must be a relative path inside the recording")
        return self.root / rel

    # -- access -------------------------------------------------------------------------------------------------
    def stream(self, name: str) -> dict:
        if name not in self.streams:
            raise RecordingError(self.where, "streams", f"no stream {name!r} (have: {', '.join(self.streams)})")
        return self.streams[name]

    def stream_feeding(self, source: str, kind: str) -> str:
        """The name of the stream of ``kind`` that feeds ``source``."""
        names = [n for n, s in self.streams.items() if s["feeds"] == source and s["kind"] == kind]
        if len(names) != 1:
            raise RecordingError(self.where, "streams", f"need exactly one {kind} stream feeding {source!r}, "
                                                       f"found {len(names)}")
        return names[0]

    def frames(self, name: str) -> list[Frame]:
        self.stream(name)
        return self._frames[name]


# --- frame readers -------------------------------------------------------------------------------------------------
def load_depth(path: Path, width: int, height: int) -> np.ndarray:
    """A depth frame: float32 z in metres, (height, width). Refuses anything else (ValueError naming the file)."""
    try:
        depth = np.load(path, allow_pickle=False)
    except (OSError, ValueError) as exc:
        raise ValueError(f"{path}: not a readable .npy array ({exc})") from None
    if depth.dtype != np.float32 or depth.shape != (height, width):
        raise ValueError(f"{path}: a depth frame must be float32 metres of shape ({height}, {width}), "
                         f"got {depth.dtype} {depth.shape}")
    return depth


def load_image(path: Path, width: int, height: int) -> np.ndarray:
    """An RGB frame (PNG or JPEG) as a BGR uint8 array of the stream's size."""
    import cv2
    image = cv2.imread(str(path), cv2.IMREAD_COLOR)
    if image is None:
        raise ValueError(f"{path}: not a readable PNG/JPEG image")
    if image.shape[:2] != (height, width):
        raise ValueError(f"{path}: image must be {width}x{height}, got {image.shape[1]}x{image.shape[0]}")
    return image


class VideoFrames:
    """RGB frames from OpenCV's VideoCapture: a video file of a recording, or a camera (``--device N``)."""

    def __init__(self, source, width: int | None = None, height: int | None = None):
        import cv2
        self.cv2 = cv2
        self.cap = cv2.VideoCapture(source)
        self.name = str(source)
        if not self.cap.isOpened():
            raise ValueError(f"cannot open video source {self.name!r} with OpenCV VideoCapture")
        if width and height and isinstance(source, int):
            self.cap.set(cv2.CAP_PROP_FRAME_WIDTH, width)
            self.cap.set(cv2.CAP_PROP_FRAME_HEIGHT, height)
        self.width, self.height = width, height

    def read(self) -> np.ndarray | None:
        """The next frame (BGR uint8), or None at the end of a file / when the camera delivers nothing."""
        ok, image = self.cap.read()
        if not ok or image is None:
            return None
        if image.ndim == 2:
            image = self.cv2.cvtColor(image, self.cv2.COLOR_GRAY2BGR)
        if self.width and self.height and image.shape[:2] != (self.height, self.width):
            raise ValueError(f"{self.name}: frame is {image.shape[1]}x{image.shape[0]}, the camera's calibration "
                             f"is {self.width}x{self.height}")
        return image

    def close(self) -> None:
        self.cap.release()


# --- pacing --------------------------------------------------------------------------------------------------------
class Pacer:
    """Plays frames at their recorded times (``native``: frame k is taken at start + t_ms(k)) or as fast as the
    adapter takes them (``max``). Without ``start_ns`` the first frame starts the clock; with it (``--start-at``,
    a time on the host's monotonic clock shared by several processes) scenario time 0 is ``start_ns`` and a frame
    whose time passed more than ``late_ms`` ago is skipped, as a camera switched on late delivers the current
    frame, not a backlog (``wait_for`` returns False for it). A slow adapter is never hidden: its frames are late,
    and the kernel judges late claims."""

    def __init__(self, rate: str, clock=time.monotonic_ns, sleep=time.sleep, start_ns: int | None = None,
                 late_ms: int = 50):
        if rate not in ("native", "max"):
            raise ValueError(f"--rate must be 'native' or 'max', not {rate!r}")
        self.rate, self.clock, self.sleep = rate, clock, sleep
        self.start_ns, self.t0_ms = start_ns, 0
        self.skip_late = start_ns is not None
        self.late_ns = late_ms * 1_000_000
        self.skipped = 0

    def wait_for(self, t_ms: int) -> bool:
        if self.start_ns is None:
            self.start_ns, self.t0_ms = self.clock(), t_ms
            return True
        if self.rate == "max" and not self.skip_late:
            return True
        due = self.start_ns + (t_ms - self.t0_ms) * 1_000_000
        if self.skip_late and self.clock() - due > self.late_ns:
            self.skipped += 1
            return False
        if self.rate == "max":
            return True
        for _ in range(1_000_000):                   # bounded; at most 20 ms per sleep
            remaining = due - self.clock()
            if remaining <= 0:
                return True
            self.sleep(min(remaining / 1e9, 0.02))
        return True


def intrinsics_of(stream: dict, where: str = "stream"):
    from perception_adapters.camera_pose import Intrinsics
    try:
        k = stream["intrinsics"]
        return Intrinsics(int(stream["width"]), int(stream["height"]), float(k["fx"]), float(k["fy"]),
                          float(k["cx"]), float(k["cy"]))
    except (KeyError, TypeError, ValueError) as exc:
        raise RecordingError(where, "intrinsics", f"width, height and intrinsics fx, fy, cx, cy are required "
                                                  f"({exc})") from None


def pose_of(stream: dict, where: str = "stream"):
    from perception_adapters.camera_pose import CameraPose
    try:
        p = stream["pose"]
        pose = CameraPose(np.array(p["rotation"], dtype=np.float64), np.array(p["position"], dtype=np.float64))
    except (KeyError, TypeError, ValueError) as exc:
        raise RecordingError(where, "pose", f"rotation (3x3) and position (x, y, z) are required ({exc})") from None
    return pose


def camera_entry(intrinsics, pose) -> dict:
    return {"width": intrinsics.width, "height": intrinsics.height,
            "intrinsics": {"fx": intrinsics.fx, "fy": intrinsics.fy, "cx": intrinsics.cx, "cy": intrinsics.cy},
            "pose": {"rotation": pose.rotation.tolist(), "position": pose.position.tolist()}}


def is_finite_number(v) -> bool:
    return isinstance(v, (int, float)) and not isinstance(v, bool) and math.isfinite(v)
