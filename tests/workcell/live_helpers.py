"""Shared by the live tests (adapters, record, RTLS over OPC UA, end to end): recordings, processes, UDP sockets.

Recordings are generated, never downloaded: ``make recordings`` writes them to build/recordings/<scenario>; a test
that finds none there records into its own temporary directory (a few seconds per scenario).
"""
from __future__ import annotations

import json
import os
import socket
import subprocess
import sys
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]
CELL = ROOT / "workcell" / "cells" / "seed001.toml"
BUILT = ROOT / "build" / "recordings"


_RECORDED: dict[str, Path] = {}        # this test session's recordings: each bundled scenario is recorded once


def recording(name: str, tmp_root: Path) -> Path:
    """The recording of bundled scenario ``name`` (e.g. "s001_2a_person_in_out"). Tests read recordings and never
    change them (a test that needs a changed one copies it first), so one recording serves the whole session. A
    cached one (``make recordings``) is used only when it is current (``workcell.record.recording_is_current``: its
    live cell is what ``record`` writes today); a stale one is recorded again into ``tmp_root``."""
    from workcell.record import record, recording_is_current
    earlier = _RECORDED.get(name)
    if earlier is not None:
        return earlier                                  # recorded by this tree in this session
    for base in (BUILT, tmp_root):
        if recording_is_current(base / name, name):
            _RECORDED[name] = base / name
            return base / name
    fresh = tmp_root / name
    if fresh.exists():                                  # a stale one there: record never overwrites
        fresh = tmp_root / f"{name}-{time.monotonic_ns()}"
    record(name, fresh)
    _RECORDED[name] = fresh
    return fresh


def free_udp_port() -> int:
    with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def free_tcp_port() -> int:
    with socket.socket(socket.AF_INET, socket.SOCK_STREAM) as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


class UdpSink:
    """A real UDP socket on loopback that collects datagrams (what serve's ingress would receive)."""

    def __init__(self):
        self.sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        self.sock.bind(("127.0.0.1", 0))
        self.sock.settimeout(0.2)
        self.port = self.sock.getsockname()[1]
        self.url = f"udp://127.0.0.1:{self.port}"

    def collect(self, until, timeout_s: float = 30.0, sender: subprocess.Popen | None = None
                ) -> list[tuple[int, bytes]]:
        """(arrival monotonic ns, datagram) until ``until(list)`` is true or ``timeout_s`` passes, or, when
        ``sender`` is given, once that process has exited and nothing more is queued (a crashed adapter fails
        the test at once instead of after the whole timeout)."""
        got, deadline = [], time.monotonic() + timeout_s
        while time.monotonic() < deadline and not until(got):
            try:
                data = self.sock.recv(70000)
            except socket.timeout:
                if sender is not None and sender.poll() is not None:
                    break
                continue
            got.append((time.monotonic_ns(), data))
        return got

    def close(self):
        self.sock.close()


def adapter_cmd(kind: str, source: str, send: str, *extra: str, cell: Path = CELL) -> list[str]:
    return [sys.executable, "-m", "workcell", "adapter", kind, "--cell", str(cell), "--source", source,
            "--send", send, *extra]


def start(cmd: list[str], **kw) -> subprocess.Popen:
    env = dict(os.environ, PYTHONUNBUFFERED="1")
    return subprocess.Popen(cmd, cwd=ROOT, env=env, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, **kw)


def stop(proc: subprocess.Popen, timeout: float = 10.0) -> tuple[str, str]:
    if proc.poll() is None:
        proc.terminate()
    try:
        out, err = proc.communicate(timeout=timeout)
    except subprocess.TimeoutExpired:
        proc.kill()
        out, err = proc.communicate()
    return out, err


def claims_of(datagrams) -> list[tuple[int, dict]]:
    return [(t, json.loads(d)) for t, d in datagrams]
