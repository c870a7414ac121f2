"""``safeconfirm watchdog``: the machine side's reference watchdog (DESIGN §8 "Outputs"; docs/SERVE.md).

It holds its output "energy" only while all of these hold for the newest accepted heartbeat:
- it is sealed with the heartbeat key (HMAC-SHA256) and carries the expected configuration hash;
- its counter is greater than every counter accepted before from the same boot id (a replayed or reordered
  heartbeat is refused; a boot id seen before never starts over);
- it says energy, and it arrived less than its ``valid_for_ms`` ago (capped by ``--max-valid-ms``), measured on the
  watchdog's own monotonic clock from its arrival: never on the sender's clock.
Anything else (silence, a forged, unsealed, replayed, stale or foreign heartbeat) leaves or turns the output off.
Transitions are printed (and appended to ``--out``, sent to ``--export``) with the watchdog's monotonic time.
"""
from __future__ import annotations

import collections
import json
import select
import signal
import socket
import sys
import time
from dataclasses import dataclass, field
from pathlib import Path

from workcell.serve import messages

MS = 1_000_000
MAX_BOOTS = 256


@dataclass
class Watchdog:
    key: bytes
    config_hash: str
    max_valid_ms: int = 1000
    energy_until: int = 0                 # monotonic ns; energy while now < energy_until
    last_counter: dict = field(default_factory=collections.OrderedDict)   # boot id -> last accepted counter
    accepted: int = 0
    refused: collections.Counter = field(default_factory=collections.Counter)
    last: dict | None = None

    def receive(self, raw: bytes, arrival: int) -> str:
        """Judge one datagram at its arrival time; '' if accepted, else the reason it was refused."""
        hb, why = messages.check_heartbeat(raw, self.key, self.config_hash)
        if hb is None:
            self.refused[why.split(":")[0]] += 1
            return why
        boot, counter = hb["boot_id"], hb["counter"]
        if boot in self.last_counter and counter <= self.last_counter[boot]:
            self.refused["COUNTER_NOT_ADVANCING"] += 1
            return "COUNTER_NOT_ADVANCING"
        self.last_counter[boot] = counter
        self.last_counter.move_to_end(boot)
        while len(self.last_counter) > MAX_BOOTS:
            self.last_counter.popitem(last=False)
        self.accepted += 1
        self.last = hb
        valid_ms = min(hb["valid_for_ms"], self.max_valid_ms)
        if hb["energy"] is True and valid_ms > 0:
            self.energy_until = arrival + valid_ms * MS
        else:
            self.energy_until = 0           # a valid heartbeat without energy drops it at once
        return ""

    def energised(self, now: int) -> bool:
        return now < self.energy_until


def _udp(url: str) -> tuple[str, int]:
    if not url.startswith("udp://"):
        raise ValueError(f"{url!r}: must be udp://HOST:PORT")
    host, _, port = url[6:].rpartition(":")
    if not host or not port.isdigit():
        raise ValueError(f"{url!r}: must be udp://HOST:PORT")
    return host, int(port)


def read_key(path: str) -> bytes:
    text = Path(path).read_text().strip()
    key = bytes.fromhex(text)
    if len(key) < 16:
        raise ValueError("the key file must hold at least 32 hex digits")
    return key


def run(ns) -> int:
    try:
        listen = _udp(ns.listen)
        export = _udp(ns.export) if ns.export else None
        key = read_key(ns.key_file)
    except (ValueError, OSError) as exc:
        sys.stderr.write(f"safeconfirm watchdog: {exc}\n")
        return 2
    if ns.realtime_priority:
        try:
            import os
            os.sched_setscheduler(0, os.SCHED_FIFO, os.sched_param(ns.realtime_priority))
        except (OSError, AttributeError) as exc:
            sys.stderr.write(f"safeconfirm watchdog: realtime priority refused ({exc})\n")
    dog = Watchdog(key, ns.expect_config_hash, ns.max_valid_ms)
    sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    sock.bind(listen)
    sock.setblocking(False)
    out_sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM) if export else None
    out_file = open(ns.out, "a", buffering=1) if ns.out else None
    stop = []
    signal.signal(signal.SIGTERM, lambda *_: stop.append(1))
    signal.signal(signal.SIGINT, lambda *_: stop.append(1))
    arrivals = open(ns.arrivals, "a", buffering=1) if ns.arrivals else None
    host, port = sock.getsockname()
    print(f"watchdog listening on udp://{host}:{port}, expecting config {ns.expect_config_hash[:16]}...",
          flush=True)
    level = False
    emit(level, time.monotonic_ns(), "start", None, out_file, out_sock, export)
    deadline = time.monotonic_ns() + int(ns.duration_s * 1e9) if ns.duration_s else None
    while not stop:
        now = time.monotonic_ns()
        if deadline is not None and now >= deadline:
            break
        wait = 0.2
        if level:
            wait = min(wait, max(0.0, (dog.energy_until - now) / 1e9))
        ready, _, _ = select.select([sock], [], [], wait)
        if ready:
            for _ in range(256):
                try:
                    raw = sock.recv(messages.HEARTBEAT_MAX_BYTES + 1)
                except BlockingIOError:
                    break
                arrival = time.monotonic_ns()
                why = dog.receive(raw, arrival)
                if arrivals is not None and not why:
                    hb = dog.last
                    arrivals.write(f"{arrival} {hb['boot_id']} {hb['counter']} {hb['trigger']} "
                                   f"{int(hb['energy'])} {hb.get('now_ns', 0)}\n")
                if why and ns.verbose:
                    print(f"{arrival} refused {why}", flush=True)
        now = time.monotonic_ns()
        new = dog.energised(now)
        if new != level:
            why = "heartbeat" if new else ("expired" if dog.energy_until and now >= dog.energy_until
                                           else "heartbeat says no energy")
            if not new and dog.last is not None and not dog.last.get("energy"):
                why = "heartbeat says no energy: " + ",".join((dog.last.get("serve_reasons") or [])
                                                              + (dog.last.get("reasons") or []))[:200]
            level = new
            emit(level, now, why, dog.last, out_file, out_sock, export)
    emit(False, time.monotonic_ns(), "watchdog stopped", dog.last, out_file, out_sock, export)
    if arrivals:
        arrivals.close()
    print(f"accepted {dog.accepted} heartbeats; refused {dict(dog.refused)}", flush=True)
    return 0


def emit(level: bool, now: int, why: str, hb, out_file, out_sock, export) -> None:
    line = {"t_ns": now, "energy": level, "why": why}
    if hb is not None:
        line.update(boot_id=hb.get("boot_id"), counter=hb.get("counter"), state=hb.get("state"))
    text = json.dumps(line, sort_keys=True)
    print(("ENERGY ON  " if level else "ENERGY OFF ") + text, flush=True)
    if out_file is not None:
        out_file.write(text + "\n")
    if out_sock is not None:
        try:
            out_sock.sendto(text.encode(), export)
        except OSError:
            pass


def add_parser(sub) -> None:
    w = sub.add_parser("watchdog", help="the machine-side reference watchdog on serve's sealed heartbeats")
    w.add_argument("--listen", required=True, help="udp://HOST:PORT to receive heartbeats on")
    w.add_argument("--expect-config-hash", required=True, help="the cell's configuration hash (check-config)")
    w.add_argument("--key-file", required=True, help="file holding the heartbeat key in hex")
    w.add_argument("--max-valid-ms", type=int, default=1000, help="cap on a heartbeat's valid_for_ms")
    w.add_argument("--out", help="append each output transition (JSON lines) to this file")
    w.add_argument("--export", help="udp://HOST:PORT: send each output transition there")
    w.add_argument("--arrivals", help="append each accepted heartbeat's arrival time (benchmarks)")
    w.add_argument("--duration-s", type=float, default=0.0, help="stop after this long (0: until SIGTERM)")
    w.add_argument("--realtime-priority", type=int, default=0, choices=range(0, 51), metavar="0..50",
                   help="run with SCHED_FIFO at this priority (0: normal scheduling)")
    w.add_argument("--verbose", action="store_true", help="print every refused datagram")
    w.set_defaults(fn=run)
