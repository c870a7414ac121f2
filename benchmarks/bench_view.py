"""The live view's figures (make bench-view): drawing time in the browser, update latency, the arbiter's jitter.

1. Time to draw one update with 32 objects, measured in headless Chromium with the performance API (the page's
   ``window.__viewStats.renderMs``: building the SVG map, the panels and the timeline for one frame).
2. Update latency from decision to page: the decision is offered to the view at wall time t0 (``Date.now()`` and
   ``time.time()`` read the same host clock); the page notes ``Date.now() - t0`` once the frame is drawn.
3. The arbiter's cycle lateness (how late each ``decide`` runs against its real-time schedule, ``PacedRun``) with no
   viewer and with 10 viewers (WebSocket clients in another process, reading every frame), for the view in its own
   process (the default of ``safeconfirm view --scenario``) and on a thread of the arbiter's process.

A synthetic DESIGN §7 cell with 32 objects reported every 100 ms is used, so no scenario must be simulated first.
Medians of one run; the machine may be shared: compare the ratios within the run.
"""
from __future__ import annotations

import json
import shutil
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

from tests.workcell.view_logs import design7, write_log  # noqa: E402
from kernel import wire  # noqa: E402
from workcell.view.live import LiveView  # noqa: E402
from workcell.view.scenario_feed import PacedRun  # noqa: E402

FLAGS = ["--no-sandbox", "--headless", "--disable-gpu", "--disable-quic", "--no-first-run",
         "--disable-background-networking", "--disable-component-update", "--disable-sync"]
SECONDS = 12


def crowd(t_ms: int):
    """32 objects spread over the cell, drifting slowly (some inside the zones)."""
    out = []
    for k in range(32):
        x = -5.0 + 0.75 * (k % 8) + 0.0002 * t_ms
        y = -4.5 + 2.2 * (k // 8)
        out.append(wire.object_entry(f"o{k}", [[x, y], [x + 0.4, y], [x + 0.4, y + 0.4], [x, y + 0.4]],
                                     "human" if k % 3 == 0 else "unknown"))
    return out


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
    values = sorted(values)
    return values[min(len(values) - 1, int(q * len(values)))]


def run_feed(log: Path, process: bool, viewers: int) -> dict:
    view = LiveView("127.0.0.1", 0, process=process)
    url = view.start()
    client = None
    if viewers:
        client = subprocess.Popen([sys.executable, "-c", VIEWERS, url, str(viewers), str(SECONDS + 4)],
                                  stdout=subprocess.PIPE, text=True)
        deadline = time.monotonic() + 10
        while view.clients < viewers and time.monotonic() < deadline:
            time.sleep(0.1)
    run = PacedRun(log, view, 1.0)
    run.run()
    counts = json.loads(client.communicate(timeout=30)[0]) if client else []
    view.stop()
    late = [v / 1e6 for v in run.lateness_ns[5:]]
    return {"p50_ms": statistics.median(late), "p99_ms": pct(late, 0.99), "max_ms": max(late),
            "decide_p50_ms": statistics.median(run.decide_ns) / 1e6, "frames_per_viewer": counts}


def browser_figures(log: Path) -> dict:
    from playwright.sync_api import sync_playwright
    view = LiveView("127.0.0.1", 0, process=True)
    url = view.start()
    stop = threading.Event()
    with sync_playwright() as p:
        profile = tempfile.mkdtemp()
        ctx = p.chromium.launch_persistent_context(profile, executable_path=shutil.which("chromium"), args=FLAGS,
                                                   headless=True, viewport={"width": 1500, "height": 950})
        page = ctx.new_page()
        page.goto(url)
        page.wait_for_selector("#conn[data-state=open]")
        feeder = threading.Thread(target=PacedRun(log, view, 1.0).run, args=(stop,))
        feeder.start()
        feeder.join()
        stats = page.evaluate("window.__viewStats")
        ctx.close()
        shutil.rmtree(profile, ignore_errors=True)
    view.stop()
    render, latency = stats["renderMs"][5:], stats["latencyMs"][5:]
    return {"frames": stats["frames"], "objects": stats["lastObjects"], "render_p50_ms": statistics.median(render),
            "render_p95_ms": pct(render, 0.95), "latency_p50_ms": statistics.median(latency),
            "latency_p95_ms": pct(latency, 0.95)}


def main() -> int:
    if shutil.which("chromium") is None:
        print("bench-view: chromium is not on PATH (apt-get install chromium)", file=sys.stderr)
        return 2
    tmp = Path(tempfile.mkdtemp())
    log = write_log(tmp / "crowd.audit.jsonl", design7(), crowd, until_ms=SECONDS * 1000)
    b = browser_figures(log)
    print(f"browser, {b['objects']} objects, {b['frames']} frames: draw one update p50 {b['render_p50_ms']:.1f} ms, "
          f"p95 {b['render_p95_ms']:.1f} ms; decision -> drawn p50 {b['latency_p50_ms']:.0f} ms, "
          f"p95 {b['latency_p95_ms']:.0f} ms")
    rows = []
    for process in (True, False):
        for viewers in (0, 10):
            r = run_feed(log, process, viewers)
            rows.append((process, viewers, r))
            print(f"view in {'own process' if process else 'arbiter thread'}, {viewers:2d} viewers: decide lateness "
                  f"p50 {r['p50_ms']:.2f} ms, p99 {r['p99_ms']:.2f} ms, max {r['max_ms']:.1f} ms; decide() p50 "
                  f"{r['decide_p50_ms']:.2f} ms; frames per viewer {r['frames_per_viewer'][:3]}...")
    (ROOT / "out").mkdir(exist_ok=True)
    (ROOT / "out" / "bench_view.json").write_text(json.dumps({"browser": b, "jitter": [
        {"process": p, "viewers": v, **r} for p, v, r in rows]}, indent=1))
    return 0


if __name__ == "__main__":
    sys.exit(main())
