"""A live cell of real processes on 127.0.0.1 for the end-to-end tests and the frame benchmark: ``serve``, the
reference ``watchdog``, adapters on a recording, ``sim-rtls`` and the RTLS bridge, and a UDP fault proxy.

Every process is started with the recording's own cell file (``safeconfirm record`` writes it), re-addressed to
free ports; all of them share scenario time 0 through ``--start-at`` (a time on the host's monotonic clock).

Priority (``prioritised=True``, the default): the test compares the live cell with the simulator, which has no
host load, so the processes under test run as a production host would run them where the host allows it: serve
and the watchdog with ``realtime_priority`` (SCHED_FIFO, as deploy/safeconfirm-serve.service does), the adapters
and the RTLS processes with SCHED_FIFO at a lower priority (else nice -5). Where the host refuses (no CAP_SYS_NICE), they run at normal priority and say
so on stderr; nothing else changes. Datagrams may wait up to 150 ms (below the 200 ms TTL) in serve's socket
buffer before they are shed unread (``max_queue_ms``; the kernel still judges each claim's age).
"""
from __future__ import annotations

import glob
import json
import os
import random
import select
import signal
import socket
import subprocess
import sys
import threading
import time
import tomllib
from dataclasses import dataclass, field
from pathlib import Path

from tests.workcell import live
from tests.workcell.live_helpers import ROOT, free_tcp_port, free_udp_port
from workcell.adapters_live.livecell import toml_text

MS = 1_000_000


REALTIME_PRIORITY = 10          # serve and the watchdog
ADAPTER_PRIORITY = 5            # the adapters and the RTLS processes: below serve, above the host's other work
ADAPTER_NICE = -5               # where SCHED_FIFO is refused


def _raise_priority() -> None:
    """In the child before exec: SCHED_FIFO below serve's priority, else a higher CFS weight, where the host allows
    it; never an error (every loop of the adapters sleeps between frames, so they cannot hold a core)."""
    try:
        os.sched_setscheduler(0, os.SCHED_FIFO, os.sched_param(ADAPTER_PRIORITY))
        return
    except (OSError, AttributeError):
        pass
    try:
        os.nice(ADAPTER_NICE)
    except OSError:
        pass


def _start(cmd, prioritised: bool = False, **kw) -> subprocess.Popen:
    return subprocess.Popen(cmd, cwd=ROOT, stdin=subprocess.PIPE, stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                            preexec_fn=_raise_priority if prioritised else None, **kw)


@dataclass
class LiveCell:
    rec: Path
    tmp: Path
    decide_on: str = "cycle"
    prioritised: bool = True
    procs: dict = field(default_factory=dict)
    early_stderr: dict = field(default_factory=dict)    # what wait_ready read of each process's stderr

    def __post_init__(self):
        self.tmp.mkdir(parents=True, exist_ok=True)
        data = tomllib.loads((self.rec / "cell.toml").read_text())
        self.key_file = self.tmp / "heartbeat.key"
        self.key_file.write_text((self.rec / "heartbeat.key").read_text())
        self.cell_data = data
        from workcell.serve.config import load_cell
        self.cfg, _ = load_cell((self.rec / "cell.toml").read_text())
        self.out = self.tmp / "watchdog.jsonl"
        self.arrivals = self.tmp / "heartbeats.txt"
        self.log_dir = self.tmp / "log"
        self.cell = self.tmp / "cell.toml"

    # -- processes ----------------------------------------------------------------------------------------------
    def start_core(self, serve_port: int = 0, http_port: int | None = None) -> None:
        """The watchdog, then serve (heartbeats to the watchdog), on free ports; with ``http_port``, serve also
        serves its live view there (``--http``, its own process) at ``self.view_url``."""
        rt = ["--realtime-priority", str(REALTIME_PRIORITY)] if self.prioritised else []
        dog, dog_port = live.start_watchdog(self.cfg.hash, self.key_file, "--out", str(self.out),
                                            "--arrivals", str(self.arrivals), *rt)
        self.procs["watchdog"] = dog
        d = json.loads(json.dumps(self.cell_data))
        d["serve"]["listen"] = f"127.0.0.1:{serve_port}"
        d["serve"]["decide_on"] = self.decide_on
        d["serve"]["heartbeat"]["send_to"] = [f"127.0.0.1:{dog_port}"]
        d["serve"]["log"]["dir"] = str(self.log_dir)
        d["serve"].setdefault("ingest", {})["max_queue_ms"] = 150
        if self.prioritised:
            d["serve"]["realtime_priority"] = REALTIME_PRIORITY
        self.cell.write_text(toml_text(d))
        http = ["--http", f"127.0.0.1:{http_port}"] if http_port is not None else []
        self.view_url = f"http://127.0.0.1:{http_port}/" if http_port is not None else None
        serve, port = live.start_serve(self.cell, self.log_dir, *http)
        self.procs["serve"], self.serve_port = serve, port
        self.reset_key = bytes.fromhex(d["serve"]["reset"]["key_hex"])
        self.reset_source = d["serve"]["reset"]["source"]
        self._reset_epoch = 1
        self._reset_seq = 0

    def adapter(self, name: str, kind: str, source: str, *extra: str, send_port: int | None = None) -> None:
        port = self.serve_port if send_port is None else send_port
        self.procs[name] = _start([sys.executable, "-m", "workcell", "adapter", kind, "--cell", str(self.cell),
                                   "--source", source, "--send", f"udp://127.0.0.1:{port}", "--input",
                                   str(self.rec), *extra], self.prioritised)

    def wait_ready(self, names, deadline_ns: int, marker: bytes = b": epoch ") -> None:
        """Each adapter prints its epoch once its adapter is built (reference loaded) and its epoch has begun.
        stderr is read from its descriptor (``os.read``), never through a buffered ``readline``: two lines that
        arrive together would otherwise leave the second in Python's buffer, where ``select`` cannot see it."""
        for name in names:
            p, seen = self.procs[name], b""
            fd = p.stderr.fileno()
            while time.monotonic_ns() < deadline_ns:
                ready, _, _ = select.select([fd], [], [], 0.1)
                if ready:
                    chunk = os.read(fd, 65536)
                    seen += chunk
                    if marker in seen:
                        break
                    if not chunk and p.poll() is not None:
                        raise AssertionError(f"{name} exited: {seen.decode(errors='replace')}")
                elif p.poll() is not None:
                    raise AssertionError(f"{name} exited: {seen.decode(errors='replace')}")
            else:
                raise AssertionError(f"{name} was not ready in time: {seen.decode(errors='replace')}")
            self.early_stderr[name] = self.early_stderr.get(name, b"") + seen

    def depth_and_hog(self, start: str = "stdin", *, with_hog: bool, send_port: int | None = None,
                      name: str = "depth", rate: str = "native") -> None:
        side = free_udp_port()
        if with_hog:
            self.adapter("hog", "hog", "hog1", "--snapshots-from", f"udp://127.0.0.1:{side}", "--rate", rate)
        extra = ["--snapshots-to", f"udp://127.0.0.1:{side}"] if with_hog else []
        self.adapter(name, "depth", "cam1", *extra, "--rate", rate, "--start-at", start, send_port=send_port)

    def go(self, names, lead_ms: int = 300, also=()) -> int:
        """Once every named adapter is ready: scenario time 0 = now + lead, sent to each (and to ``also``, already
        waited for) on stdin."""
        self.wait_ready(names, time.monotonic_ns() + 120_000_000_000)
        t0 = time.monotonic_ns() + lead_ms * MS
        for name in list(names) + list(also):
            p = self.procs[name]
            if "--start-at" in p.args and p.args[p.args.index("--start-at") + 1] == "stdin":
                p.stdin.write(f"{t0}\n".encode())
                p.stdin.flush()
        return t0

    def rtls(self, scenario: str, certs: dict) -> None:
        """sim-rtls (waiting for the common start on stdin) and the bridge, both up and subscribed."""
        port = free_tcp_port()
        ep = f"opc.tcp://127.0.0.1:{port}"
        self.procs["sim-rtls"] = _start([sys.executable, "-m", "workcell", "sim-rtls", scenario, "--endpoint", ep,
                                         "--cert-dir", str(certs["dir"]), "--start-at", "stdin"], self.prioritised)
        deadline = time.monotonic_ns() + 120_000 * MS
        self.wait_ready(["sim-rtls"], deadline, b"serving ")
        self.procs["bridge"] = _start([sys.executable, "-m", "workcell", "rtls-bridge", "--cell", str(self.cell),
                                       "--source", "rtls1", "--endpoint", ep, "--send",
                                       f"udp://127.0.0.1:{self.serve_port}", "--latency-ms", "60", "--rate-hz", "50",
                                       "--cert", str(certs["cert"]), "--key", str(certs["key"]),
                                       "--server-cert", str(certs["server_cert"]), "--scenario", scenario],
                                      self.prioritised)
        self.wait_ready(["bridge"], deadline, b"resync read")

    def press_reset(self, hold_ms: int = 200, at_ns: int | None = None) -> None:
        """The operator's button: pressed (at ``at_ns`` if given), released ``hold_ms`` later. Both sealed
        datagrams are built before the wait, so the press leaves on time even on a loaded host."""
        from workcell.serve.messages import reset_datagram
        press = reset_datagram(self.reset_source, self._reset_epoch, self._reset_seq + 1, True, self.reset_key)
        release = reset_datagram(self.reset_source, self._reset_epoch, self._reset_seq + 2, False, self.reset_key)
        self._reset_seq += 2
        with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as s:
            if at_ns is not None:
                while time.monotonic_ns() < at_ns:
                    time.sleep(min(0.002, max(0.0, (at_ns - time.monotonic_ns()) / 1e9)))
            s.sendto(press, ("127.0.0.1", self.serve_port))
            time.sleep(hold_ms / 1000)
            s.sendto(release, ("127.0.0.1", self.serve_port))

    def kill(self, name: str, sig=signal.SIGKILL) -> int:
        p = self.procs[name]
        t = time.monotonic_ns()
        p.send_signal(sig)
        p.wait(15)
        return t

    def stop_all(self) -> dict:
        errs = {}
        for name in reversed(list(self.procs)):
            p = self.procs[name]
            if p.poll() is None:
                p.send_signal(signal.SIGTERM)
            try:
                _, err = p.communicate(timeout=15)
            except subprocess.TimeoutExpired:
                p.kill()
                _, err = p.communicate()
            errs[name] = (self.early_stderr.get(name, b"") + (err or b"")).decode(errors="replace")[-3000:]
        return errs

    # -- what happened --------------------------------------------------------------------------------------------
    def log_path(self) -> Path:
        logs = sorted(glob.glob(str(self.log_dir / "serve-*.audit.jsonl")))
        assert logs, "serve wrote no audit log"
        return Path(logs[-1])

    def records(self) -> list[dict]:
        out = []
        for line in self.log_path().read_bytes().splitlines():
            try:
                out.append(json.loads(line))
            except ValueError:
                break                                  # a torn last line after kill -9
        return out

    def decisions(self) -> list[tuple[int, dict, dict]]:
        """(now, kernel decision, published output) of every decision record."""
        return [(r["now"], json.loads(r["decision"]) if isinstance(r["decision"], str) else r["decision"],
                 r["output"]) for r in self.records() if r.get("type") == "decision"]

    def transitions(self) -> list[dict]:
        return [json.loads(line) for line in self.out.read_text().splitlines() if line.strip()]


def state_changes(pairs) -> list[tuple[float, str]]:
    """[(t, state)] -> the changes only."""
    out = []
    for t, state in pairs:
        if not out or out[-1][1] != state:
            out.append((t, state))
    return out


class FaultProxy:
    """A UDP relay between one adapter and serve that, per phase, passes, drops, duplicates, reorders, delays or
    corrupts datagrams. Runs in a thread of the test process; every datagram it forwards or withholds is recorded
    with the phase it was in."""

    PHASES = ("pass", "drop", "duplicate", "reorder", "delay", "corrupt")

    def __init__(self, target_port: int, delay_ms: int = 300):
        self.sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        self.sock.bind(("127.0.0.1", 0))
        self.port = self.sock.getsockname()[1]
        self.out = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        self.target = ("127.0.0.1", target_port)
        self.phase = "pass"
        self.delay_ns = delay_ms * MS
        self.held: list = []
        self.delayed: list = []
        self.events: list[tuple[int, str, str]] = []       # (time, phase, what)
        self.stop = threading.Event()
        self.rng = random.Random(7)
        self.thread = threading.Thread(target=self._run, daemon=True)
        self.thread.start()

    def _send(self, data: bytes, what: str) -> None:
        self.out.sendto(data, self.target)
        self.events.append((time.monotonic_ns(), self.phase, what))

    def _run(self) -> None:
        while not self.stop.is_set():
            now = time.monotonic_ns()
            while self.delayed and self.delayed[0][0] <= now:
                self._send(self.delayed.pop(0)[1], "delayed")
            ready, _, _ = select.select([self.sock], [], [], 0.005)
            if not ready:
                continue
            data = self.sock.recv(70000)
            phase = self.phase
            if phase == "pass":
                self._send(data, "passed")
            elif phase == "drop":
                self.events.append((time.monotonic_ns(), phase, "dropped"))
            elif phase == "duplicate":
                self._send(data, "original")
                self._send(data, "duplicate")
            elif phase == "reorder":
                if self.held:
                    self._send(data, "overtaking")
                    self._send(self.held.pop(), "overtaken")
                else:
                    self.held.append(data)
            elif phase == "delay":
                self.delayed.append((time.monotonic_ns() + self.delay_ns, data))
            elif phase == "corrupt":
                self._send(self._corrupt(data), "corrupted")

    def _corrupt(self, data: bytes) -> bytes:
        """One changed character inside the claim's coverage hex: valid JSON, wrong seal."""
        text = data.decode()
        i = text.index('"coverage":"') + len('"coverage":"')
        c = text[i]
        return (text[:i] + ("1" if c != "1" else "2") + text[i + 1:]).encode()

    def set(self, phase: str) -> None:
        if phase != "reorder" and self.held:
            self._send(self.held.pop(), "released")
        self.phase = phase
        self.events.append((time.monotonic_ns(), phase, "phase"))

    def close(self) -> None:
        self.stop.set()
        self.thread.join(5)
        self.sock.close()
        self.out.close()
