"""``safeconfirm serve``: the kernel's Arbiter in a live cell (DESIGN §8, docs/SERVE.md).

One thread owns the arbiter and the clock (``time.monotonic_ns``): it reads the UDP ingress socket, submits each
claim at its arrival time, decides on a fixed period (``[timing] cycle_ms``) and publishes every decision. It waits
on nothing but ``select`` with a deadline: every socket is non-blocking, the output queues are bounded and lossy,
the audit log is written by its own thread, the OPC UA server and the view run in processes/threads of their own.
A crash of any of them, or of this process, ends in "no energy" at the machine: the watchdog stops receiving fresh
sealed heartbeats.

Serve-level rule outside the proven kernel: while the audit log cannot be written or falls behind its commit bound,
the published output withholds energy (state STOP, reason LOG_UNAVAILABLE or LOG_BEHIND) although the kernel's
decision may permit it. The kernel's decision is logged unchanged; the output beside it.
"""
from __future__ import annotations

import base64
import collections
import datetime as _dt
import json
import os
import secrets
import select
import signal
import socket
import struct
import sys
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from kernel import Arbiter, CellConfig, Severity
from workcell.audit import FORMAT, VERSION, AuditLog
from workcell.serve import messages
from workcell.serve.config import ServeConfig, redact, withdrawn_guarantees
from workcell.serve.sdnotify import SdNotify

MS = 1_000_000
SO_RXQ_OVFL = getattr(socket, "SO_RXQ_OVFL", 40)     # Linux: the kernel's count of datagrams dropped on this socket
SO_TIMESTAMPNS = getattr(socket, "SO_TIMESTAMPNS", 35)   # Linux: the kernel's receive time (CLOCK_REALTIME)
LOGGED_PREFIX = 1024                                # bytes of an oversized datagram kept in the log
CTL_RESET = b"R"                                   # OPC UA process -> arbiter: a reset datagram written over OPC UA


class TokenBucket:
    __slots__ = ("rate", "burst", "tokens", "last")

    def __init__(self, rate_hz: float, burst: int, now: int):
        self.rate, self.burst, self.tokens, self.last = rate_hz, float(burst), float(burst), now

    def take(self, now: int) -> bool:
        self.tokens = min(self.burst, self.tokens + (now - self.last) * self.rate / 1e9)
        self.last = now
        if self.tokens >= 1.0:
            self.tokens -= 1.0
            return True
        return False


@dataclass
class Stats:
    received: int = 0
    accepted: int = 0
    rejected: int = 0               # by the kernel (a typed reason) or by serve (size, JSON, reset checks)
    rate_limited: int = 0           # per-source budget exceeded: dropped before validation
    peer_limited: int = 0           # per-sender budget exceeded: dropped before parsing
    os_dropped: int = 0             # the socket buffer overflowed (SO_RXQ_OVFL)
    queue_expired: int = 0          # waited longer than max_queue_ms in the socket buffer: dropped unread
    deferred_cycles: int = 0        # cycles whose ingest budget ran out (the rest waited for the next cycle)
    decisions: int = 0
    late_cycles: int = 0            # a decide started more than one cycle after its deadline
    heartbeat_errors: int = 0
    opcua_dropped: int = 0
    log_dropped: int = 0

    def to_json(self) -> dict:
        return dict(self.__dict__)


@dataclass
class Output:
    counter: int
    trigger: str
    state: str
    speed: float
    energy: bool
    serve_reasons: list[str] = field(default_factory=list)


class Serve:
    def __init__(self, cfg: CellConfig, scfg: ServeConfig, log_dir: Path, *, view_feed=None, cell_name: str = ""):
        self.cfg, self.scfg = cfg, scfg
        self.arbiter = Arbiter(cfg)
        self.boot_id = secrets.token_hex(8)
        self.cycle_ns = cfg.timing.cycle_ns or cfg.timing.max_cycle_ns // 2
        self.stats = Stats()
        self.out_counter = 0
        self._stop_signal: str | None = None
        self._buckets: dict[str, TokenBucket] = {}
        self._peers: dict[Any, TokenBucket] = {}
        self._drops_since: dict[str, int] = collections.Counter()
        self._reset_memory = messages.ResetMemory()
        self._withheld: tuple[str, ...] = ()
        self._log_marks: collections.deque = collections.deque()
        self._head_published = {"records": 0, "head": None}
        self._next_head_ns = 0
        self._last_drops_log = 0
        self._os_drops_seen = 0
        self._ingest_used = 0
        self._ingest_budget = int(self.cycle_ns * scfg.ingest.max_ingest_fraction)
        self.scheduling = self._schedule()
        self.sock = self._bind()
        self.hb_sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        self.hb_sock.setblocking(False)
        self.ctl: socket.socket | None = None        # socketpair end towards the OPC UA process
        self.opcua_proc = None
        self._wake_r, self._wake_w = socket.socketpair()
        for s in (self._wake_r, self._wake_w):
            s.setblocking(False)
        stamp = _dt.datetime.now(_dt.timezone.utc).strftime("%Y%m%dT%H%M%SZ")
        self.log_path = Path(log_dir) / f"serve-{stamp}-{self.boot_id}.audit.jsonl"
        self.log = AuditLog(self.log_path, threaded=True, commit_ns=scfg.log.commit_ns,
                            rotate_bytes=scfg.log.rotate_bytes, queue_records=scfg.log.queue_records,
                            feed=view_feed)
        self.notify = SdNotify.from_environment()
        self._write_header(cell_name)

    # --- set-up ------------------------------------------------------------------------------------------------
    def _schedule(self) -> str:
        """Optionally SCHED_FIFO, before any thread exists (threads inherit it): the decide loop then runs before
        every normal process on the host when its deadline comes. A refusal is reported, never fatal."""
        sys.setswitchinterval(0.001)        # hand the GIL over to the decide thread quickly
        prio = self.scfg.realtime_priority
        if prio is None:
            return "normal"
        try:
            os.sched_setscheduler(0, os.SCHED_FIFO, os.sched_param(prio))
            return f"SCHED_FIFO {prio}"
        except (OSError, AttributeError) as exc:
            sys.stderr.write(f"safeconfirm serve: realtime priority refused ({exc}); normal scheduling\n")
            return f"normal (SCHED_FIFO {prio} refused: {exc})"

    def _bind(self) -> socket.socket:
        s = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        s.setsockopt(socket.SOL_SOCKET, socket.SO_RCVBUF, self.scfg.ingest.socket_buffer_bytes)
        try:
            s.setsockopt(socket.SOL_SOCKET, SO_RXQ_OVFL, 1)
            s.setsockopt(socket.SOL_SOCKET, SO_TIMESTAMPNS, 1)
            self._rxq_ovfl = True
        except OSError:
            self._rxq_ovfl = False
        s.bind(self.scfg.listen.pair())
        s.setblocking(False)
        return s

    @property
    def address(self) -> tuple[str, int]:
        return self.sock.getsockname()

    def _write_header(self, cell_name: str) -> None:
        self.log.offer({"type": "header", "format": FORMAT, "version": VERSION, "writer": "serve",
                        "cell": cell_name, "boot_id": self.boot_id, "clock": "CLOCK_MONOTONIC ns",
                        "config": redact(self.cfg.raw), "config_hash": self.cfg.hash,
                        "serve": redact(self.scfg.raw), "serve_hash": self.scfg.hash,
                        "cycle_ns": self.cycle_ns, "scheduling": self.scheduling, "listen": str(self.scfg.listen),
                        "address": "%s:%d" % self.address, "decide_on": self.scfg.decide_on,
                        "withdrawn_guarantees": withdrawn_guarantees(self.cfg, self.scfg),
                        "started_utc": _dt.datetime.now(_dt.timezone.utc).isoformat(timespec="milliseconds")})

    def attach_opcua(self, ctl: socket.socket, proc) -> None:
        ctl.setblocking(False)
        self.ctl, self.opcua_proc = ctl, proc

    def install_signals(self) -> None:
        def handler(signum, _frame):
            self._stop_signal = signal.Signals(signum).name
        signal.signal(signal.SIGTERM, handler)
        signal.signal(signal.SIGINT, handler)
        if hasattr(signal, "SIGXFSZ"):
            signal.signal(signal.SIGXFSZ, signal.SIG_IGN)   # a file-size limit is a log write error, not a crash
        signal.set_wakeup_fd(self._wake_w.fileno(), warn_on_full_buffer=False)

    def request_stop(self, why: str = "request") -> None:
        self._stop_signal = why
        try:
            self._wake_w.send(b"\0")
        except OSError:
            pass

    # --- the loop ----------------------------------------------------------------------------------------------
    def run(self, max_cycles: int | None = None) -> int:
        import gc
        gc.collect()
        gc.freeze()            # start-up objects never again scanned: shorter collector pauses in the loop
        now = time.monotonic_ns()
        next_deadline = now
        cycles = 0
        self.notify.send("READY=1\nSTATUS=deciding every %d ms" % (self.cycle_ns // MS))
        readers = [self.sock, self._wake_r] + ([self.ctl] if self.ctl else [])
        paused = [self._wake_r] + ([self.ctl] if self.ctl else [])
        while self._stop_signal is None and (max_cycles is None or cycles < max_cycles):
            now = time.monotonic_ns()
            if now >= next_deadline:
                self._decide(now, "cycle")
                cycles += 1
                missed = (now - next_deadline) // self.cycle_ns
                if missed:
                    self.stats.late_cycles += 1
                next_deadline += (missed + 1) * self.cycle_ns
                self._ingest_used = 0            # a new cycle, a new ingest budget
                self._housekeeping(now)
                continue
            # with this cycle's ingest budget spent, the UDP socket waits (in its bounded buffer) for the decide
            waiting_on = readers if self._ingest_used < self._ingest_budget else paused
            try:
                ready, _, _ = select.select(waiting_on, [], [], (next_deadline - now) / 1e9)
            except InterruptedError:
                continue
            if not ready:
                continue
            if self._wake_r in ready:
                try:
                    self._wake_r.recv(64)
                except OSError:
                    pass
            accepted = self._ingest(next_deadline, ready)
            if accepted and self.scfg.decide_on == "claim":
                self._decide(time.monotonic_ns(), "claim")
        self._shutdown(self._stop_signal or "max_cycles")
        return 0

    def _ingest(self, deadline: int, ready) -> int:
        """Read what is ready until the deadline or until this cycle's ingest budget (max_ingest_fraction of the
        cycle, in time spent here) is used up; the rest waits in the socket buffer (bounded; the OS counts what
        overflows it) until after the next decide. Returns the number of claims the kernel accepted."""
        accepted = 0
        if self.ctl is not None and self.ctl in ready:
            accepted += self._read_ctl()
        if self.sock not in ready:
            return accepted
        bufsize = self.scfg.max_datagram_bytes + 1
        started = time.monotonic_ns()
        while True:
            now = time.monotonic_ns()
            if now >= deadline:
                break
            if self._ingest_used + (now - started) >= self._ingest_budget:
                self.stats.deferred_cycles += 1
                break
            try:
                queued_ns = 0
                if self._rxq_ovfl:
                    raw, anc, flags, peer = self.sock.recvmsg(bufsize, socket.CMSG_SPACE(4) + socket.CMSG_SPACE(16))
                    queued_ns = self._count_os_drops(anc)
                else:
                    raw, peer = self.sock.recvfrom(bufsize)
                    flags = 0
            except (BlockingIOError, InterruptedError):
                break
            except OSError:
                break
            arrival = time.monotonic_ns()
            if queued_ns > self.scfg.ingest.max_queue_ns:
                # waited too long in the socket buffer: dropping it (a loss, C1) costs nothing and lets serve catch
                # up, where validating it would only find it stale and keep serve behind
                self.stats.queue_expired += 1
                self._drops_since["queue_expired"] += 1
                continue
            accepted += self._datagram(raw, peer, arrival, truncated=bool(flags & socket.MSG_TRUNC))
        self._ingest_used += time.monotonic_ns() - started
        return accepted

    def _count_os_drops(self, anc) -> int:
        """Count the socket's overflow and return how long the datagram waited in the socket buffer (ns; 0 if
        unknown). The wait is measured on CLOCK_REALTIME, the kernel's stamp: a clock step forward can only make
        datagrams look older (dropped, a loss), a step back younger (kept, then judged by the kernel as always)."""
        queued = 0
        for level, kind, data in anc:
            if level == socket.SOL_SOCKET and kind == SO_TIMESTAMPNS and len(data) >= 16:
                sec, nsec = struct.unpack("qq", data[:16])
                queued = max(0, time.time_ns() - (sec * 1_000_000_000 + nsec))
            if level == socket.SOL_SOCKET and kind == SO_RXQ_OVFL and len(data) >= 4:
                total = struct.unpack("I", data[:4])[0]
                if total > self._os_drops_seen:
                    self.stats.os_dropped += total - self._os_drops_seen
                    self._drops_since["os_dropped"] += total - self._os_drops_seen
                    self._os_drops_seen = total
        return queued

    def _read_ctl(self) -> int:
        for _ in range(16):
            try:
                msg = self.ctl.recv(messages.RESET_MAX_BYTES + 2)
            except (BlockingIOError, InterruptedError):
                break
            except OSError:
                break
            if not msg:
                break
            if msg[:1] == CTL_RESET:
                self._reset_datagram(msg[1:], "opcua", time.monotonic_ns(), None)
        return 0

    # --- one datagram --------------------------------------------------------------------------------------------
    def _datagram(self, raw: bytes, peer, arrival: int, truncated: bool = False) -> int:
        self.stats.received += 1
        bucket = self._peers.get(peer)
        if bucket is None:
            if len(self._peers) > 4096:
                self._peers.clear()           # bounded memory; a fresh bucket is full, never a bypass of the source's
            bucket = self._peers[peer] = TokenBucket(self.scfg.ingest.peer_rate_hz, self.scfg.ingest.peer_burst,
                                                     arrival)
        if not bucket.take(arrival):
            self.stats.peer_limited += 1
            self._drops_since["peer_limited"] += 1
            return 0
        peer_text = "%s:%d" % peer[:2]
        if truncated or len(raw) > self.scfg.max_datagram_bytes:
            self._reject(arrival, peer_text, raw, "TOO_LARGE", f"more than {self.scfg.max_datagram_bytes} bytes")
            return 0
        obj, why = messages.parse_claim(raw, self.scfg.max_datagram_bytes)
        if obj is None:
            code, _, detail = why.partition(": ")
            self._reject(arrival, peer_text, raw, code, detail)
            return 0
        if isinstance(obj, dict) and obj.get("schema") == messages.RESET_SCHEMA:
            self._reset_datagram(raw, "udp", arrival, peer_text)
            return 0
        source = obj.get("source") if isinstance(obj, dict) else None
        key = source if isinstance(source, str) and self.cfg.source(source) is not None else "<unknown>"
        sb = self._buckets.get(key)
        if sb is None:
            sb = self._buckets[key] = TokenBucket(self.scfg.ingest.rate_of(key), self.scfg.ingest.burst, arrival)
        if not sb.take(arrival):
            self.stats.rate_limited += 1
            self._drops_since[f"rate_limited:{key}"] += 1
            return 0
        verdict = self.arbiter.submit(obj, arrival).to_json()
        if verdict["accepted"]:
            self.stats.accepted += 1
        else:
            self.stats.rejected += 1
        self.log.offer({"type": "datagram", "now": arrival, "channel": "udp", "peer": peer_text, "kind": "claim",
                        "raw": base64.b64encode(raw).decode(), "verdict": verdict})
        return 1 if verdict["accepted"] else 0

    def _reject(self, arrival: int, peer: str, raw: bytes, code: str, detail: str) -> None:
        self.stats.rejected += 1
        rec = {"type": "datagram", "now": arrival, "channel": "udp", "peer": peer, "kind": "unparsed",
               "verdict": {"accepted": False, "reason": code, "detail": detail, "by": "serve"}}
        if code == "TOO_LARGE":
            import hashlib
            rec.update(raw=base64.b64encode(raw[:LOGGED_PREFIX]).decode(), raw_len=len(raw),
                       raw_sha256=hashlib.sha256(raw).hexdigest(), raw_truncated=True)
        else:
            rec["raw"] = base64.b64encode(raw).decode()
        self.log.offer(rec)

    def _reset_datagram(self, raw: bytes, channel: str, arrival: int, peer: str | None) -> None:
        rc = self.scfg.reset
        if rc is None:
            pressed, why = None, "RESET_NOT_CONFIGURED: this cell has no [serve.reset] input"
        else:
            sb = self._buckets.get("<reset>")
            if sb is None:
                sb = self._buckets["<reset>"] = TokenBucket(50.0, 10, arrival)
            if not sb.take(arrival):
                self.stats.rate_limited += 1
                self._drops_since["rate_limited:<reset>"] += 1
                return
            pressed, why = messages.check_reset(raw, rc.source, rc.key, self._reset_memory)
        code, _, detail = why.partition(": ")
        verdict = {"accepted": pressed is not None, "reason": "RESET_INPUT" if pressed is not None else code,
                   "detail": detail, "by": "serve"}
        self.stats.received += channel != "udp"
        self.log.offer({"type": "datagram", "now": arrival, "channel": channel, "peer": peer, "kind": "reset",
                        "raw": base64.b64encode(raw).decode(), "verdict": verdict})
        if pressed is None:
            self.stats.rejected += 1
            return
        self.arbiter.set_reset_input(pressed, arrival)
        self.log.offer({"type": "reset", "now": arrival, "pressed": pressed, "channel": channel,
                        "epoch": self._reset_memory.epoch, "seq": self._reset_memory.seq})

    # --- decide and publish --------------------------------------------------------------------------------------
    def _decide(self, now: int, trigger: str) -> None:
        decision = self.arbiter.decide(now)
        self.stats.decisions += 1
        withheld = self._log_withholds(now)
        energy = decision.energy and not withheld
        state = decision.state.name
        if decision.energy and withheld:
            state = Severity.STOP.name          # serve demands STOP: the output, not the kernel's state
        out = Output(self._next_counter(), trigger, state, decision.speed if energy else 0.0, energy, list(withheld))
        self._publish(out, decision)
        self.log.offer({"type": "decision", "now": now, "trigger": trigger, "decision": decision.canonical(),
                        "output": {"counter": out.counter, "energy": energy, "state": state,
                                   "serve_reasons": list(withheld)}})
        self._log_marks_append(now)

    def _next_counter(self) -> int:
        self.out_counter += 1
        return self.out_counter

    def _log_withholds(self, now: int) -> tuple[str, ...]:
        """LOG_UNAVAILABLE while the log cannot be written; LOG_BEHIND while its oldest uncommitted record is older
        than max_lag. A change is itself logged (the gap, if any, is a record of the log)."""
        st = self.log.status
        committed = st.committed
        marks = self._log_marks
        while marks and marks[0][0] <= committed:
            marks.popleft()
        lag = now - marks[0][1] if marks else 0
        reasons = []
        if not st.ok:
            reasons.append("LOG_UNAVAILABLE")
        if lag > self.scfg.log.max_lag_ns:
            reasons.append("LOG_BEHIND")
        reasons = tuple(reasons)
        if reasons != self._withheld:
            self.log.offer({"type": "log_status", "now": now, "withheld": list(reasons), "lag_ms": lag // MS,
                            "error": st.error, "dropped": st.dropped})
            self._withheld = reasons
        return reasons

    def _log_marks_append(self, now: int) -> None:
        if len(self._log_marks) < 100_000:       # keep the oldest mark: the lag is never underestimated
            self._log_marks.append((self.log.offered, now))

    def _fields(self, out: Output, decision) -> dict:
        dj = decision.to_json() if decision is not None else {}
        send_ns = time.monotonic_ns()
        valid_for = max(0, (decision.valid_until - send_ns) // MS) if decision is not None else 0
        exceptions = dj.get("exceptions", [])
        return {"boot_id": self.boot_id, "counter": out.counter,
                "decision_counter": dj.get("counter", 0), "trigger": out.trigger, "state": out.state,
                "kernel_state": dj.get("state", "INTERLOCK"), "speed": out.speed, "energy": out.energy,
                "valid_for_ms": int(valid_for) if out.energy else 0,
                "reasons": [r.get("reason") for r in dj.get("reasons", [])],
                "serve_reasons": out.serve_reasons, "exceptions": exceptions if isinstance(exceptions, list) else [],
                "config_hash": self.cfg.hash, "log_head": self._head_published,
                "stats": {"received": self.stats.received, "accepted": self.stats.accepted,
                          "rejected": self.stats.rejected, "rate_limited": self.stats.rate_limited,
                          "peer_limited": self.stats.peer_limited, "os_dropped": self.stats.os_dropped,
                          "queue_expired": self.stats.queue_expired,
                          "log_dropped": self.log.status.dropped, "late_cycles": self.stats.late_cycles},
                "now_ns": send_ns}

    def _publish(self, out: Output, decision) -> None:
        fields = self._fields(out, decision)
        hb = self.scfg.heartbeat
        if hb is not None:
            data = messages.heartbeat(fields, hb.key)
            for target in hb.send_to:
                try:
                    self.hb_sock.sendto(data, target.pair())
                except OSError:
                    self.stats.heartbeat_errors += 1
        if self.ctl is not None:
            try:
                self.ctl.send(b"D" + messages.canonical(fields))
            except OSError:                # full or gone: the OPC UA output is lossy by design
                self.stats.opcua_dropped += 1

    def _housekeeping(self, now: int) -> None:
        hb = self.scfg.heartbeat
        period = hb.head_period_ns if hb else 1_000_000_000
        if now >= self._next_head_ns:
            st = self.log.status
            self._head_published = {"records": st.committed, "head": st.committed_head}
            self._next_head_ns = now + period
        if now - self._last_drops_log >= 1_000_000_000:
            self._last_drops_log = now
            if self._drops_since:
                self.log.offer({"type": "drops", "now": now, "counts": dict(sorted(self._drops_since.items()))})
                self._drops_since.clear()
        self.stats.log_dropped = self.log.status.dropped
        if self.notify.watchdog_due(now):      # the decide loop is alive (a withheld output is still an output)
            self.notify.send("WATCHDOG=1")

    # --- shutdown ------------------------------------------------------------------------------------------------
    def _shutdown(self, why: str) -> None:
        """One last output with energy off (its own record type: replay tells it from a kernel decision), then the
        log is committed and closed."""
        now = time.monotonic_ns()
        out = Output(self._next_counter(), "shutdown", Severity.STOP.name, 0.0, False, ["SHUTDOWN"])
        self._publish(out, None)
        self.notify.send("STOPPING=1")
        self.log.offer({"type": "shutdown", "now": now, "signal": why,
                        "output": {"counter": out.counter, "energy": False, "state": out.state,
                                   "serve_reasons": ["SHUTDOWN"]}, "stats": self.stats.to_json()})
        head = self.log.close()
        if self.opcua_proc is not None:
            try:
                self.opcua_proc.terminate()
                self.opcua_proc.wait(5)
            except Exception:
                pass
        for s in (self.sock, self.hb_sock, self._wake_r, self._wake_w) + ((self.ctl,) if self.ctl else ()):
            try:
                s.close()
            except OSError:
                pass
        sys.stderr.write(f"safeconfirm serve: stopped ({why}); audit log {self.log_path} head {head['head']} "
                         f"({head['records']} records)\n")
