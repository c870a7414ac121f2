"""The live arbiter's figures (make bench-live; docs/BENCHMARKS.md "Live arbiter").

1. Cycle jitter at 20 ms and 25 ms cycles, idle and with 4 sources sending sealed claims at 30 Hz each, measured
   where the reference watchdog receives the heartbeats (its own monotonic clock): the deviation of each interval
   between consecutive cycle heartbeats from the cycle, p50 / p99 / max. Target p99 <= 1 ms.
2. Ingest: HMAC-sealed claims per second serve validates (accepted by the kernel) while it keeps its cycle, at
   offered rates from 1,000 to 8,000 per second over 4 sources; with the jitter and late cycles meanwhile.
   Target >= 5,000/s with the cycle kept (jitter p99 <= 1 ms, no late cycle).
3. The audit log's fsync policy: the writer thread's throughput and the time one commit takes (fsync + atomic head
   rewrite), for commit bounds of 10, 100 and 1000 ms and without fsync.
Every process is real (serve, watchdog, senders) on 127.0.0.1. On a shared machine the figures are noisy: each
figure is a median of its own samples, beside the idle baseline of the same run.
"""
from __future__ import annotations

import argparse
import json
import os
import select
import socket
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from tests.workcell import live  # noqa: E402

MS = 1_000_000
SOURCES = ("cam1", "cam2", "cam3", "cam4")


def cell_text(cycle_ms: int, hb_ports: list[int], ingest: str = "", realtime: bool = False) -> str:
    base = live.cell_text(None, timing=f"cycle_ms = {cycle_ms}", ingest="")
    extra_sources = "".join(f'\n[[sources]]\nid = "{s}"\nrole = "depth"\nintegrity = "hmac"\n'
                            f'key_hex = "{live.CAM_KEY}"\n' for s in SOURCES[1:])
    head, serve = base.split("\n[serve]\n", 1)
    targets = ", ".join(f'"127.0.0.1:{p}"' for p in hb_ports)
    serve = serve.replace("max_datagram_bytes = 16384\n", "max_datagram_bytes = 16384\n"
                          + ("realtime_priority = 10\n" if realtime else "") + ingest)
    return (head + extra_sources + "\n[serve]\n" + serve +
            f'[serve.heartbeat]\nsend_to = [{targets}]\nkey_hex = "{live.HB_KEY}"\nhead_period_ms = 1000\n')


# --- the sender process ---------------------------------------------------------------------------------------------
def sender(port: int, rate: float, seconds: float, first: int, start_at_ns: int, sources: int = 1) -> None:
    """Offers ``rate`` claims/s from ``start_at_ns`` for ``seconds``. Every claim is sealed (HMAC-SHA256) *before*
    the offered window, stamped with the moment it is due and sent at or just after it: the sender's own sealing
    is not what is measured (with sealing in the loop, Python senders on a shared 2-core machine were the limit,
    not serve), and a claim is never stamped later than it is sent."""
    import hashlib
    import hmac as _hmac
    from kernel import wire
    from models.grid import format_mask
    from workcell.serve.config import load_cell
    cfg = load_cell(cell_text(25, [1]))[0]
    key = bytes.fromhex(live.CAM_KEY)
    coverage = format_mask(cfg.grid.full_mask)
    sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    sock.setsockopt(socket.SOL_SOCKET, socket.SO_SNDBUF, 1 << 20)
    names = SOURCES[first:first + sources]
    seq = {s: 0 for s in names}
    planned = []
    # One claim per source made and canonicalised by the wire module with marker values for seq and t_ns; each
    # claim is that canonical text with its own decimal seq and t_ns put in (string values: the key order and
    # every other byte stay canonical), sealed over those bytes. The kernel checks the seal on its own
    # canonicalisation, so a wrong template would show as HMAC_MISMATCH rejections.
    seq_mark, t_mark = "918273645", "192837465564738291"
    templates = {}
    for src in names:
        # each run re-bases its sequence with a higher epoch (the same serve takes several runs)
        claim = wire.objects_claim(src, start_at_ns // 1_000_000_000, int(seq_mark), int(t_mark), coverage, [])
        templates[src] = wire.canonical_bytes(claim).decode()
    for i in range(int(rate * seconds)):
        due = start_at_ns + int(i * 1e9 / rate)
        src = names[i % len(names)]
        seq[src] += 1
        body = templates[src].replace(f'"{seq_mark}"', f'"{seq[src]}"').replace(f'"{t_mark}"', f'"{due}"')
        seal = _hmac.new(key, body.encode(), hashlib.sha256).hexdigest()
        planned.append((due, (body[:-1] + f',"hmac":"{seal}"}}').encode()))
    late_start = max(0, time.monotonic_ns() - start_at_ns)
    while time.monotonic_ns() < start_at_ns:        # every sender starts at the same moment
        time.sleep(0.001)
    start_ns = time.monotonic_ns()
    sent = 0
    for due, data in planned:
        while True:
            now = time.monotonic_ns()
            if now >= due:
                break
            time.sleep(min(0.0005, (due - now) / 1e9))
        try:
            sock.sendto(data, ("127.0.0.1", port))
        except OSError:
            pass
        sent += 1
    print(sent, start_ns, time.monotonic_ns(), late_start, flush=True)


# --- measuring ------------------------------------------------------------------------------------------------------
def _pct(values, q):
    if not values:
        return float("nan")
    values = sorted(values)
    return values[min(len(values) - 1, int(q * (len(values) - 1) + 0.5))]


def jitter_of(arrivals: Path, cycle_ns: int, t_from: int = 0, t_to: int = 2 ** 63) -> dict:
    rows = []
    for line in arrivals.read_text().splitlines():
        parts = line.split()
        if len(parts) >= 4 and parts[3] == "cycle":
            t = int(parts[0])
            if t_from <= t <= t_to:
                rows.append((t, int(parts[2])))
    dev = [abs((b[0] - a[0]) - cycle_ns) / 1e6 for a, b in zip(rows, rows[1:]) if b[1] == a[1] + 1]
    return {"n": len(dev), "p50_ms": round(_pct(dev, 0.5), 3), "p99_ms": round(_pct(dev, 0.99), 3),
            "max_ms": round(max(dev), 3) if dev else float("nan")}


class Stats:
    """A heartbeat listener of the benchmark's own: serve's counters over time."""

    def __init__(self):
        self.sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        self.sock.bind(("127.0.0.1", 0))
        self.sock.setsockopt(socket.SOL_SOCKET, socket.SO_RCVBUF, 1 << 20)
        self.port = self.sock.getsockname()[1]
        self.samples: list[tuple[int, dict]] = []

    def drain(self, seconds: float) -> None:
        deadline = time.monotonic() + seconds
        while time.monotonic() < deadline:
            ready, _, _ = select.select([self.sock], [], [], 0.05)
            if ready:
                hb = json.loads(self.sock.recv(9000))
                self.samples.append((time.monotonic_ns(), hb["stats"]))


def run_serve(cycle_ms: int, tmp: Path, ingest: str = "", realtime: bool = False):
    key_file = live.write_key(tmp / "hb.key")
    arrivals = tmp / f"arrivals-{cycle_ms}-{time.monotonic_ns()}.txt"
    stats = Stats()
    cfg_hash = live.config_of(cell_text(cycle_ms, [1], ingest)).hash
    dog, dog_port = live.start_watchdog(cfg_hash, key_file, "--arrivals", str(arrivals),
                                        *(["--realtime-priority", "10"] if realtime else []))
    cell = tmp / f"cell-{cycle_ms}.toml"
    cell.write_text(cell_text(cycle_ms, [dog_port, stats.port], ingest, realtime))
    serve, port = live.start_serve(cell, tmp / "log")
    return serve, dog, port, arrivals, stats


class Senders:
    """One sender process per source (4): the offered rate split evenly, each claim sealed when it is sent."""

    def __init__(self, port: int, rate: float, seconds: float, lead_s: float = 8.0):
        start_at = time.monotonic_ns() + int(lead_s * 1e9)     # room for the processes to start on a busy host
        self.procs = [subprocess.Popen([sys.executable, __file__, "--sender", str(port), str(rate / len(SOURCES)),
                                        str(seconds), str(k), str(start_at)], stdout=subprocess.PIPE, text=True)
                      for k in range(len(SOURCES))]

    def wait(self, timeout: float = 60) -> tuple[int, int, int]:
        """(claims sent, first start, last end) on CLOCK_MONOTONIC, shared with serve and the watchdog."""
        rows = [[int(x) for x in p.communicate(timeout=timeout)[0].split()] for p in self.procs]
        if any(r[3] for r in rows):
            print(f"    (a sender finished sealing {max(r[3] for r in rows) / 1e6:.0f} ms after the common start: "
                  "its first claims were due in the past)", flush=True)
        return sum(r[0] for r in rows), min(r[1] for r in rows), max(r[2] for r in rows)

    def running(self) -> bool:
        return any(p.poll() is None for p in self.procs)


def drain_while(stats, senders: Senders, extra_s: float = 0.5) -> None:
    while senders.running():
        stats.drain(0.2)
    stats.drain(extra_s)


def start_sender(port: int, rate: float, seconds: float) -> Senders:
    return Senders(port, rate, seconds)


def bench_jitter(cycle_ms: int, seconds: float, tmp: Path, realtime: bool) -> dict:
    serve, dog, port, arrivals, stats = run_serve(cycle_ms, tmp, realtime=realtime)
    try:
        stats.drain(1.0)
        t0 = time.monotonic_ns()
        stats.drain(seconds)
        idle = jitter_of(arrivals, cycle_ms * MS, t0, time.monotonic_ns())
        snd = start_sender(port, 4 * 30.0, seconds)
        drain_while(stats, snd)
        _, t1, t2 = snd.wait()
        loaded = jitter_of(arrivals, cycle_ms * MS, t1, t2)
        late = stats.samples[-1][1]["late_cycles"] if stats.samples else None
    finally:
        live.stop(serve)
        live.stop(dog)
    return {"cycle_ms": cycle_ms, "realtime": realtime, "idle": idle, "four_sources_30hz": loaded, "late_cycles": late}


def bench_ingest(rates, seconds: float, tmp: Path, realtime: bool) -> list[dict]:
    ingest = ("[serve.ingest]\nrate_hz = 100000.0\nburst = 10000\npeer_rate_hz = 100000.0\npeer_burst = 100000\n"
              "socket_buffer_bytes = 8388608\n")
    serve, dog, port, arrivals, stats = run_serve(25, tmp, ingest, realtime)
    out = []
    try:
        stats.drain(1.0)
        for rate in rates:
            before = stats.samples[-1] if stats.samples else (time.monotonic_ns(), {"accepted": 0, "late_cycles": 0})
            snd = start_sender(port, rate, seconds)
            drain_while(stats, snd, 1.0)
            sent, t1, t2 = snd.wait()
            after = stats.samples[-1]
            window_s = (after[0] - before[0]) / 1e9
            accepted = after[1]["accepted"] - before[1]["accepted"]
            out.append({"realtime": realtime, "offered_per_s": rate, "sent": sent, "sent_per_s": round(sent / seconds),
                        "accepted": accepted, "accepted_per_s": round(accepted / seconds), "window_s": round(window_s, 2),
                        "queue_expired": after[1].get("queue_expired", 0) - before[1].get("queue_expired", 0),
                        "rejected": after[1]["rejected"] - before[1]["rejected"],
                        "os_dropped": after[1]["os_dropped"] - before[1]["os_dropped"],
                        "late_cycles": after[1]["late_cycles"] - before[1]["late_cycles"],
                        "jitter": jitter_of(arrivals, 25 * MS, t1, t2)})
            stats.drain(1.0)
    finally:
        live.stop(serve)
        live.stop(dog)
    return out


def bench_capacity(tmp: Path, n: int = 3000) -> dict:
    """serve's own path for one sealed claim datagram, timed in-process on pre-made datagrams: the bounded parse,
    the rate limits, the kernel's submit (validation and HMAC) and the hand-over to the log; and, separately, what
    the writer thread spends encoding and writing that record. Capacity = ingest share of a cycle / cost."""
    import hashlib
    import hmac as _hmac
    from kernel import wire
    from models.grid import format_mask
    from workcell.serve.config import load_cell
    from workcell.serve.loop import Serve
    cfg, scfg = load_cell(cell_text(25, [9], "[serve.ingest]\nrate_hz = 1000000.0\nburst = 100000\n"
                                     "peer_rate_hz = 1000000.0\npeer_burst = 1000000\n"))
    srv = Serve(cfg, scfg, tmp / "capacity-log")
    key = bytes.fromhex(live.CAM_KEY)
    coverage = format_mask(cfg.grid.full_mask)
    t0 = time.monotonic_ns()
    raws = []
    for k in range(n):
        claim = wire.objects_claim("cam1", 0, k + 1, t0 + k * 1000, coverage, [])
        claim["hmac"] = _hmac.new(key, wire.canonical_bytes(claim), hashlib.sha256).hexdigest()
        raws.append(json.dumps(claim, separators=(",", ":")).encode())
    peer = ("127.0.0.1", 5)
    costs = []
    for k, raw in enumerate(raws):
        start = time.perf_counter_ns()
        srv._datagram(raw, peer, t0 + k * 1000 + 5000)        # arrival 5 us after sampling, on the kernel's clock
        costs.append(time.perf_counter_ns() - start)
    accepted = srv.stats.accepted
    from workcell.audit import encode_record
    import base64
    rec = {"i": 1, "prev": "0" * 64, "type": "datagram", "now": 1, "channel": "udp", "peer": "127.0.0.1:5",
           "kind": "claim", "raw": base64.b64encode(raws[0]).decode(), "verdict": {"accepted": True}}
    start = time.perf_counter_ns()
    for _ in range(n):
        encode_record(rec)
        hashlib.sha256(b"x" * 1300).hexdigest()
    writer_us = (time.perf_counter_ns() - start) / n / 1000
    srv.request_stop("benchmark")
    srv.log.close()
    p50 = statistics.median(costs) / 1000
    share = scfg.ingest.max_ingest_fraction
    return {"claims": n, "accepted": accepted, "serve_path_us_p50": round(p50, 1),
            "serve_path_us_p99": round(_pct(costs, 0.99) / 1000, 1), "writer_us_per_record": round(writer_us, 1),
            "capacity_per_s": round(share * 1e6 / (p50 + writer_us)), "ingest_share": share}


def bench_fsync(tmp: Path, records: int = 20_000) -> list[dict]:
    import base64
    from workcell.audit import AuditLog
    raw = base64.b64encode(os.urandom(900)).decode()
    out = []
    for commit_ms, fsync in ((10, True), (100, True), (1000, True), (100, False)):
        path = tmp / f"fsync-{commit_ms}-{fsync}-{time.monotonic_ns()}.audit.jsonl"
        log = AuditLog(path, threaded=True, commit_ns=commit_ms * MS, fsync=fsync, queue_records=records + 10)
        start = time.perf_counter()
        for k in range(records):
            log.offer({"type": "datagram", "now": k, "channel": "udp", "peer": "127.0.0.1:1", "kind": "claim",
                       "raw": raw, "verdict": {"accepted": True, "reason": "ACCEPTED"}})
        while log.status.committed < records and time.perf_counter() - start < 60:
            time.sleep(0.002)
        took = time.perf_counter() - start
        st = log.status
        log.close()
        out.append({"commit_ms": commit_ms, "fsync": fsync, "records_per_s": round(records / took),
                    "commits": st.commits, "commit_ms_max": round(st.commit_s_max * 1000, 2),
                    "commit_ms_mean": round(st.extra.get("commit_s_total", 0) / max(st.commits, 1) * 1000, 2)})
    return out


def main(argv=None) -> int:
    p = argparse.ArgumentParser()
    p.add_argument("--sender", nargs=5, help=argparse.SUPPRESS)
    p.add_argument("--only", choices=("jitter", "ingest", "capacity", "fsync"), action="append")
    p.add_argument("--seconds", type=float, default=10.0)
    p.add_argument("--rates", default="1000,3000,5000,8000")
    p.add_argument("--json", help="also write the figures here")
    ns = p.parse_args(argv)
    if ns.sender:
        sender(int(ns.sender[0]), float(ns.sender[1]), float(ns.sender[2]), int(ns.sender[3]), int(ns.sender[4]))
        return 0
    results = {"machine": f"{os.cpu_count()} cores, shared; load average {os.getloadavg()[0]:.1f} at start"}
    with tempfile.TemporaryDirectory() as d:
        tmp = Path(d)
        only = set(ns.only or ("jitter", "ingest", "capacity", "fsync"))
        results["jitter"] = [] if "jitter" not in only else [bench_jitter(c, ns.seconds, tmp, rt) for rt in (False, True) for c in (20, 25)]
        for r in results["jitter"]:
            print(f"cycle {r['cycle_ms']} ms{' SCHED_FIFO' if r['realtime'] else ''}: idle {r['idle']}; 4 sources at 30 Hz {r['four_sources_30hz']}; "
                  f"late cycles {r['late_cycles']}", flush=True)
        rates = [int(x) for x in ns.rates.split(",")]
        results["ingest"] = [] if "ingest" not in only else (
            bench_ingest(rates, ns.seconds / 2, tmp, False) + bench_ingest(rates, ns.seconds / 2, tmp, True))
        for r in results["ingest"]:
            print(f"ingest{' SCHED_FIFO' if r['realtime'] else ''} offered {r['offered_per_s']}/s, sent {r['sent_per_s']}/s: "
                  f"accepted {r['accepted_per_s']}/s, rejected {r['rejected']}, queue expired {r['queue_expired']}, os dropped "
                  f"{r['os_dropped']}, late cycles {r['late_cycles']}, jitter {r['jitter']}", flush=True)
        if "capacity" in only:
            results["capacity"] = bench_capacity(tmp)
            print(f"serve's path per sealed claim (in-process): {results['capacity']}", flush=True)
        results["fsync"] = bench_fsync(tmp) if "fsync" in only else []
        for r in results["fsync"]:
            print(f"audit log commit {r['commit_ms']} ms fsync {r['fsync']}: {r['records_per_s']} records/s, "
                  f"{r['commits']} commits, commit time mean {r['commit_ms_mean']} ms, max {r['commit_ms_max']} ms",
                  flush=True)
    results["load_end"] = os.getloadavg()[0]
    if ns.json:
        Path(ns.json).write_text(json.dumps(results, indent=1))
    return 0


if __name__ == "__main__":
    sys.exit(main())
