"""The live view's figures (make bench-view; docs/BENCHMARKS.md "Live view"), on ``safeconfirm serve --http``.

Every part is a real process on 127.0.0.1: ``safeconfirm serve`` with its view (``--http``), the reference
``watchdog`` receiving serve's heartbeats, a sealed camera reporting 32 objects every 100 ms (DESIGN §7's cell,
25 ms cycle), WebSocket viewers in another process, and headless Chromium.

1. Time to draw one update with 32 objects, in Chromium with the performance API: the page's own measure around
   building the SVG map, the panels and the timeline for one frame and putting them in the document
   (``window.__viewStats.renderMs``; the browser's style, layout and paint that follow are not in it).
2. Update latency from decision to page: serve sends its heartbeat right after each decide; the benchmark's own
   heartbeat listener stamps its arrival (wall clock, loopback: well under a millisecond after the decide), the
   page stamps ``Date.now()`` when it has drawn that decision (same host clock). Includes the view's coalescing to
   at most 20 updates per second.
3. serve's cycle jitter where the watchdog receives the heartbeats (its own monotonic clock, ``--arrivals``): the
   deviation of each interval between consecutive cycle heartbeats from the 25 ms cycle, p50 / p99 / max; with no
   viewer, with 10 WebSocket viewers reading every update, and with the Chromium page, in phases of the same run
   (none, 10 viewers, none again, browser), so the baseline is measured beside the load. The load average is
   printed before and after.

The machine may be shared: compare ratios within one run, never figures of different runs.
"""
from __future__ import annotations

import argparse
import json
import os
import select
import shutil
import socket
import statistics
import subprocess
import sys
import tempfile
import textwrap
import threading
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from tests.workcell import live  # noqa: E402

MS = 1_000_000
CYCLE_MS = 25
OBJECTS = 32
FLAGS = ["--no-sandbox", "--headless", "--disable-gpu", "--disable-quic", "--no-first-run",
         "--disable-background-networking", "--disable-component-update", "--disable-sync"]

VIEWERS = textwrap.dedent("""
    import asyncio, json, sys, aiohttp
    async def one(url, counts, i):
        async with aiohttp.ClientSession() as s:
            async with s.ws_connect(url + "ws", max_msg_size=0) as ws:
                async for msg in ws:
                    counts[i] += 1
    async def main(url, n, seconds):
        counts = [0] * n
        tasks = [asyncio.create_task(one(url, counts, i)) for i in range(n)]
        await asyncio.sleep(seconds)
        print(json.dumps(counts))
    asyncio.run(main(sys.argv[1], int(sys.argv[2]), float(sys.argv[3])))
""")


def pct(values, q):
    if not values:
        return float("nan")
    values = sorted(values)
    return values[min(len(values) - 1, int(q * (len(values) - 1) + 0.5))]


def summary(values) -> dict:
    return {"n": len(values), "p50": round(pct(values, 0.5), 3), "p99": round(pct(values, 0.99), 3),
            "max": round(max(values), 3) if values else float("nan")}


def jitter_of(arrivals: Path, t_from: int, t_to: int) -> dict:
    """Deviation from the cycle of each interval between consecutive cycle heartbeats (ms), at the watchdog."""
    rows = []
    for line in arrivals.read_text().splitlines():
        parts = line.split()
        if len(parts) >= 4 and parts[3] == "cycle" and t_from <= int(parts[0]) <= t_to:
            rows.append((int(parts[0]), int(parts[2])))
    return summary([abs((b[0] - a[0]) - CYCLE_MS * MS) / 1e6 for a, b in zip(rows, rows[1:]) if b[1] == a[1] + 1])


def crowd(t_ms: int):
    """32 objects spread over the cell, drifting slowly (some inside the zones)."""
    from kernel import wire
    out = []
    for k in range(OBJECTS):
        x = -5.0 + 1.3 * (k % 8) + 0.0001 * (t_ms % 10_000)
        y = -4.5 + 2.4 * (k // 8)
        out.append(wire.object_entry(f"o{k}", [[x, y], [x + 0.4, y], [x + 0.4, y + 0.4], [x, y + 0.4]],
                                     "human" if k % 3 == 0 else "unknown"))
    return out


class Camera(threading.Thread):
    """The sealed camera: 32 objects every 100 ms."""

    def __init__(self, cfg, port: int):
        super().__init__(daemon=True)
        from models.grid import format_mask
        self.cfg, self.port, self.full = cfg, port, format_mask(cfg.grid.full_mask)
        self.stop = threading.Event()

    def run(self) -> None:
        from kernel import wire
        sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        key, seq, start = bytes.fromhex(live.CAM_KEY), 0, time.monotonic()
        while not self.stop.is_set() and time.monotonic() - start < 600:
            seq += 1
            claim = wire.objects_claim("cam1", 0, seq, time.monotonic_ns(), self.full, crowd(seq * 100))
            sock.sendto(json.dumps(wire.seal(claim, "hmac", key)).encode(), ("127.0.0.1", self.port))
            self.stop.wait(0.1)


class Heartbeats(threading.Thread):
    """The benchmark's own heartbeat listener: wall time of arrival per decision counter."""

    def __init__(self):
        super().__init__(daemon=True)
        self.sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        self.sock.bind(("127.0.0.1", 0))
        self.sock.setsockopt(socket.SOL_SOCKET, socket.SO_RCVBUF, 1 << 20)
        self.port = self.sock.getsockname()[1]
        self.arrived: dict[int, float] = {}
        self.stop = threading.Event()

    def run(self) -> None:
        while not self.stop.is_set():
            ready, _, _ = select.select([self.sock], [], [], 0.1)
            if ready:
                t = time.time() * 1000
                hb = json.loads(self.sock.recv(9000))
                if hb.get("trigger") == "cycle":
                    self.arrived.setdefault(hb["decision_counter"], t)


def cell_text(hb_ports) -> str:
    base = live.cell_text(None, timing=f"cycle_ms = {CYCLE_MS}")
    targets = ", ".join(f'"127.0.0.1:{p}"' for p in hb_ports)
    return base + f'[serve.heartbeat]\nsend_to = [{targets}]\nkey_hex = "{live.HB_KEY}"\nhead_period_ms = 1000\n'


def phase(seconds: float) -> tuple[int, int]:
    t0 = time.monotonic_ns()
    time.sleep(seconds)
    return t0, time.monotonic_ns()


def browser_phase(url: str, seconds: float, heartbeats: Heartbeats) -> tuple[dict, tuple[int, int]]:
    from playwright.sync_api import sync_playwright
    with sync_playwright() as p:
        profile = tempfile.mkdtemp()
        ctx = p.chromium.launch_persistent_context(profile, executable_path=shutil.which("chromium"), args=FLAGS,
                                                   headless=True, viewport={"width": 1500, "height": 950})
        page = ctx.new_page()
        page.goto(url)
        page.wait_for_selector("#conn[data-state=open]")
        page.wait_for_timeout(2000)                       # the first frames (and the 3D panel's set-up)
        page.evaluate("() => { window.__viewStats.drawn = []; }")
        window = phase(seconds)
        drawn = page.evaluate("window.__viewStats.drawn")
        ctx.close()
        shutil.rmtree(profile, ignore_errors=True)
    full = [row for row in drawn if row[2] == OBJECTS]     # frames that drew all 32 (a stale camera draws none)
    latency = [wall - heartbeats.arrived[c] for c, wall, _, _ in drawn if c in heartbeats.arrived]
    return {"frames": len(drawn), "frames_with_32": len(full), "draw_ms": summary([row[3] for row in full]),
            "latency_ms": summary(latency), "updates_per_s": round(len(drawn) / seconds, 1)}, window


def main(argv=None) -> int:
    ap = argparse.ArgumentParser()
    ap.add_argument("--seconds", type=float, default=15.0, help="length of each phase")
    ap.add_argument("--json", default=str(ROOT / "out" / "bench_view.json"))
    ns = ap.parse_args(argv)
    if shutil.which("chromium") is None:
        print("bench-view: chromium is not on PATH (apt-get install chromium)", file=sys.stderr)
        return 2
    load_before = os.getloadavg()
    tmp = Path(tempfile.mkdtemp())
    heartbeats = Heartbeats()
    heartbeats.start()
    key_file = live.write_key(tmp / "hb.key")
    arrivals = tmp / "arrivals.txt"
    cfg = live.config_of(cell_text([1]))
    dog, dog_port = live.start_watchdog(cfg.hash, key_file, "--arrivals", str(arrivals))
    cell = tmp / "cell.toml"
    cell.write_text(cell_text([dog_port, heartbeats.port]))
    http_port = live.free_tcp_port()
    serve, port = live.start_serve(cell, tmp / "log", "--http", f"127.0.0.1:{http_port}")
    url = f"http://127.0.0.1:{http_port}/"
    camera = Camera(cfg, port)
    camera.start()
    result: dict = {"objects": OBJECTS, "cycle_ms": CYCLE_MS, "phase_s": ns.seconds}
    try:
        time.sleep(2.0)
        jitter = {"none": jitter_of(arrivals, *phase(ns.seconds))}
        viewers = subprocess.Popen([sys.executable, "-c", VIEWERS, url, "10", str(ns.seconds + 3)],
                                   stdout=subprocess.PIPE, text=True)
        time.sleep(2.0)
        jitter["10 viewers"] = jitter_of(arrivals, *phase(ns.seconds))
        counts = json.loads(viewers.communicate(timeout=60)[0])
        jitter["none, again"] = jitter_of(arrivals, *phase(ns.seconds))
        browser, window = browser_phase(url, ns.seconds, heartbeats)
        jitter["Chromium page"] = jitter_of(arrivals, *window)
        result.update(browser=browser, jitter_ms=jitter, updates_per_viewer=counts)
    finally:
        camera.stop.set()
        heartbeats.stop.set()
        live.stop(serve)
        live.stop(dog)
    result["loadavg_before"] = [round(v, 2) for v in load_before]
    result["loadavg_after"] = [round(v, 2) for v in os.getloadavg()]
    b = result["browser"]
    print(f"load average before {result['loadavg_before']}, after {result['loadavg_after']} (1, 5, 15 min)")
    print(f"Chromium, {b['frames']} frames ({b['updates_per_s']}/s), {b['frames_with_32']} with all {OBJECTS} objects: "
          f"draw one update "
          f"p50 {b['draw_ms']['p50']:.1f} ms, p99 {b['draw_ms']['p99']:.1f} ms; decision -> drawn "
          f"p50 {b['latency_ms']['p50']:.0f} ms, p99 {b['latency_ms']['p99']:.0f} ms")
    base = jitter["none"]["p99"]
    for name, j in jitter.items():
        print(f"serve cycle jitter at the watchdog, {name:13s}: p50 {j['p50']:.3f} ms, p99 {j['p99']:.3f} ms, "
              f"max {j['max']:.2f} ms (n {j['n']}; p99 x{j['p99'] / base:.2f} of the first baseline)")
    print(f"updates received per viewer in {ns.seconds + 3:.0f} s: min {min(counts)}, max {max(counts)}")
    Path(ns.json).parent.mkdir(parents=True, exist_ok=True)
    Path(ns.json).write_text(json.dumps(result, indent=1))
    return 0


if __name__ == "__main__":
    sys.exit(main())
