"""The depth adapter's snapshot, handed to a gated person detector running in its own process (loopback UDP).

Gated HOG (seed 001 Algorithm 2, ``perception_adapters.person_evidence``) searches only around the depth blobs and
bounds its coverage by the depth coverage of the same instant; in one process the two adapters share the snapshot
object. Here the depth process sends, per frame, what the person detector reads of it: the frame number, its
sampling time, the coverage and each blob's image box, footprint, cells and footprint cells.

This channel is untrusted like everything outside the kernel: it is bound to loopback, and whatever it carries only
shapes the person detector's own claim, which the kernel validates like any other. A lost or late snapshot leaves
the detector without a depth snapshot: it then claims no coverage at all (stricter, never laxer).
"""
from __future__ import annotations

import json
import select
import socket
from dataclasses import dataclass, field

from workcell.adapters_live.transport import MAX_DATAGRAM_BYTES, UdpAddress


@dataclass
class BlobView:
    bbox: tuple
    footprint: list
    cells: int
    footprint_cells: int


@dataclass
class SnapshotView:
    """What ``PersonDetectorAdapter.process`` reads of a ``DepthSnapshot``."""

    frame: int
    t_ns: int
    coverage: int
    blobs: list = field(default_factory=list)


def encode(frame: int, snap) -> bytes:
    msg = {"frame": int(frame), "t_ns": int(snap.t_ns), "coverage": format(snap.coverage, "x"),
           "blobs": [{"bbox": [int(v) for v in b.bbox], "footprint": [[float(x), float(y)] for x, y in b.footprint],
                      "cells": format(b.cells, "x"), "footprint_cells": format(b.footprint_cells, "x")}
                     for b in snap.blobs]}
    return json.dumps(msg, separators=(",", ":")).encode()


def decode(data: bytes) -> SnapshotView:
    """A snapshot datagram -> SnapshotView; ValueError naming what is wrong."""
    try:
        msg = json.loads(data)
        blobs = [BlobView(tuple(int(v) for v in b["bbox"]), [(float(x), float(y)) for x, y in b["footprint"]],
                          int(b["cells"], 16), int(b["footprint_cells"], 16)) for b in msg["blobs"]]
        view = SnapshotView(int(msg["frame"]), int(msg["t_ns"]), int(msg["coverage"], 16), blobs)
    except (ValueError, KeyError, TypeError) as exc:
        raise ValueError(f"malformed depth snapshot datagram: {exc}") from None
    if any(len(b.bbox) != 4 for b in blobs) or view.t_ns < 0 or view.frame < 0:
        raise ValueError("malformed depth snapshot datagram: bbox needs 4 values, t_ns and frame >= 0")
    return view


class SnapshotReceiver:
    def __init__(self, address: UdpAddress):
        if address.host not in ("127.0.0.1", "localhost", "::1"):
            raise ValueError(f"the snapshot channel stays on loopback, not {address.host}")
        self.sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        self.sock.bind((address.host, address.port))
        self.sock.setblocking(False)
        self.malformed = 0
        self.peer = None

    def receive(self, timeout_s: float) -> SnapshotView | None:
        """The next snapshot within ``timeout_s``, or None."""
        ready, _, _ = select.select([self.sock], [], [], max(timeout_s, 0.0))
        if not ready:
            return None
        data, self.peer = self.sock.recvfrom(MAX_DATAGRAM_BYTES + 1)
        try:
            return decode(data)
        except ValueError:
            self.malformed += 1
            return None

    def ack(self, frame: int) -> None:
        """Tell the depth process this frame's person-evidence claim is sent (it paces ``--rate max`` by it)."""
        if self.peer is not None:
            try:
                self.sock.sendto(json.dumps({"ack": int(frame)}).encode(), self.peer)
            except OSError:
                pass

    def newest(self) -> SnapshotView | None:
        """Drain what is queued and keep the newest (a camera-driven detector uses the latest depth view)."""
        newest = None
        for _ in range(1000):
            view = self.receive(0.0)
            if view is None:
                break
            newest = view
        return newest

    def close(self) -> None:
        self.sock.close()


class SnapshotSender:
    """The depth side: sends snapshots and, when asked, waits (bounded) for the person detector's acknowledgement."""

    def __init__(self, address: UdpAddress):
        self.address = address
        self.sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        self.sock.setblocking(False)
        self.acked = -1

    def send(self, data: bytes) -> None:
        try:
            self.sock.sendto(data, (self.address.host, self.address.port))
        except OSError:
            pass

    def wait_ack(self, frame: int, timeout_s: float) -> bool:
        """True once ``frame`` (or a later one) is acknowledged; False after ``timeout_s``."""
        import time
        deadline = time.monotonic() + timeout_s
        while self.acked < frame:
            remaining = deadline - time.monotonic()
            if remaining <= 0:
                return False
            ready, _, _ = select.select([self.sock], [], [], remaining)
            if ready:
                try:
                    msg = json.loads(self.sock.recv(256))
                    self.acked = max(self.acked, int(msg["ack"]))
                except (ValueError, KeyError, TypeError, OSError):
                    continue
        return True
