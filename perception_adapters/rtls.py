"""RTLS (UWB) tag readings -> a ``tags`` claim in the cell frame (seed 001 §3.4, Table 3; Algorithm 1 steps 2, 13).

UNTRUSTED. The adapter filters each tag's noise, converts positions to the cell frame and states how far off each
one may be. It never matches a tag to an object and never grants anything: the kernel does both (DESIGN §3, H2).

- Noise filtering ("reading data, noise filtering" on the seed's embedded platform, method not given): the
  per-axis median of the tag's readings within ``window_ns`` before its newest reading.
- Coordinate unification (§3.4: "the coordinate systems need to be unified"; Algorithm 1 step 2 sets the known
  offsets between camera, robot and the RTLS origin): a planar rigid transform RTLS -> cell. The seed converts the
  camera's points into the RTLS frame; we convert the tags into the cell frame instead, so that every claim the
  kernel receives shares one frame.
- Dispersion: never smaller than the configured Table 3 dispersion for the installation (filtering a few readings
  does not make the system more accurate than it was measured to be), nor than the spread of the window; plus the
  distance the tag may have travelled since the median reading (``max_speed_mps`` x its age).
- A tag whose newest reading is older than ``max_age_ns`` is not reported (no reading: no exception).
"""
from __future__ import annotations

import math
import time
from collections import deque
from dataclasses import dataclass

import numpy as np

from kernel.wire import tags_claim

ADAPTER_NAME = "rtls/seed001"
TROLLEY_MAX_SPEED_MPS = 0.65   # seed 001 §4: "the supply trolley has a maximum speed of 0.65 m/s"


@dataclass(frozen=True)
class RtlsToCell:
    """p_cell = Rot(yaw) p_rtls + (tx, ty)."""

    yaw_rad: float
    tx: float
    ty: float

    @staticmethod
    def from_reference(point_rtls, point_cell, yaw_rad: float) -> "RtlsToCell":
        """From one point known in both frames (e.g. the robot centre, Algorithm 1 step 2) and the frames' yaw."""
        c, s = math.cos(yaw_rad), math.sin(yaw_rad)
        x, y = point_rtls
        return RtlsToCell(yaw_rad, point_cell[0] - (c * x - s * y), point_cell[1] - (s * x + c * y))

    def apply(self, x: float, y: float) -> tuple[float, float]:
        c, s = math.cos(self.yaw_rad), math.sin(self.yaw_rad)
        return (c * x - s * y + self.tx, s * x + c * y + self.ty)


@dataclass(frozen=True)
class RtlsConfig:
    dispersion_m: float = 0.20            # Table 3, 850 kbit/s: the worst of positions A-C
    window_ns: int = 150_000_000          # median over ~5 readings at the 35-43 Hz of that setting
    max_age_ns: int = 250_000_000
    max_speed_mps: float = TROLLEY_MAX_SPEED_MPS

    def __post_init__(self) -> None:
        if not (self.dispersion_m > 0 and self.window_ns > 0 and self.max_age_ns > 0 and self.max_speed_mps >= 0):
            raise ValueError("dispersion, window and max age must be > 0, max speed >= 0")


class RtlsAdapter:
    """Buffers tag readings (RTLS frame) and emits filtered ``tags`` claims in the cell frame."""

    def __init__(self, source: str, to_cell: RtlsToCell, config: RtlsConfig | None = None, epoch: int = 0,
                 grid=None) -> None:
        self.source, self.to_cell, self.config = source, to_cell, config or RtlsConfig()
        self.epoch, self.seq, self.frame = epoch, 0, 0
        self.grid = grid
        self._buffers: dict[str, deque] = {}

    def add(self, tag: str, t_ns: int, x: float, y: float) -> None:
        """One raw reading in the RTLS frame; non-finite readings are dropped (never reported)."""
        if not isinstance(tag, str) or not tag or not isinstance(t_ns, int):
            raise ValueError("a reading needs a tag id string and an integer t_ns")
        if not (math.isfinite(x) and math.isfinite(y)):
            return
        self._buffers.setdefault(tag, deque()).append((t_ns, float(x), float(y)))

    def add_readings(self, readings) -> None:
        for r in readings:
            self.add(r.tag, r.t_ns, r.x, r.y)

    def filtered(self, t_ns: int) -> list[tuple[str, float, float, float]]:
        """(tag, x, y, dispersion) in the cell frame for every tag with a fresh enough reading at ``t_ns``."""
        cfg = self.config
        out = []
        for tag in sorted(self._buffers):
            buf = self._buffers[tag]
            while buf and buf[0][0] < t_ns - max(cfg.window_ns, cfg.max_age_ns):
                buf.popleft()
            newest = max((r[0] for r in buf if r[0] <= t_ns), default=None)
            if newest is None or t_ns - newest > cfg.max_age_ns:
                continue
            window = [r for r in buf if newest - cfg.window_ns <= r[0] <= newest]
            arr = np.array(window)
            mx, my = float(np.median(arr[:, 1])), float(np.median(arr[:, 2]))
            spread = float(np.max(np.hypot(arr[:, 1] - mx, arr[:, 2] - my))) if len(arr) > 1 else 0.0
            age_s = (t_ns - float(np.median(arr[:, 0]))) / 1e9
            dispersion = max(cfg.dispersion_m, spread) + cfg.max_speed_mps * age_s
            cx, cy = self.to_cell.apply(mx, my)
            if self.grid is not None and self.grid.cell_index(cx, cy) is None:
                continue                                 # outside the cell floor: not ours to report
            out.append((tag, cx, cy, dispersion))
        return out

    def snapshot(self, t_ns: int) -> dict:
        """The ``tags`` claim at ``t_ns`` (the sampling time it describes; passed in, never read from a clock)."""
        start = time.perf_counter_ns()
        if not isinstance(t_ns, int) or isinstance(t_ns, bool) or t_ns < 0:
            raise ValueError("t_ns must be a non-negative integer")
        tags = self.filtered(t_ns)
        meta = {"processing_ns": time.perf_counter_ns() - start, "adapter": ADAPTER_NAME, "frame": self.frame}
        claim = tags_claim(self.source, self.epoch, self.seq, t_ns, tags, meta)
        self.seq += 1
        self.frame += 1
        return claim
