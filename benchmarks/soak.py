"""Soak: a live seed 001 cell of real processes on 127.0.0.1 for SOAK_MIN minutes (default 10), with faults
injected at random from a seeded schedule (issue 15 part 2).

Processes: ``serve`` (the recording's cell), the reference ``watchdog``, the depth and HOG adapters on the
recording of scenario s001_2a (a person walks in, stands in the danger zone, walks out), looped by starting them
again when the recording ends, the gate adapter, ``sim-rtls`` and the RTLS bridge over OPC UA, and a UDP fault
proxy between the depth adapter and serve. serve runs with ``--http``: its live view (a process of its own) on a
free loopback port.

Faults: adapter kills (depth, HOG, gate; restarted at the next loop), datagram loss, duplication, reordering,
delay and corruption at the proxy, clock-step attempts (sealed claims stamped 2 s in the future or the past), a
flood from one source, the disk filling (serve's RLIMIT_FSIZE lowered to the log's size, then raised again), a
viewer connecting and dropping (a WebSocket client on serve's live view that reads a few updates, or one that never
reads, then cuts the TCP connection without a close frame; the view must still answer afterwards).

Figures: decisions; energy-on decisions without fresh valid evidence by the independent checker
(tests/reliability/checker.py, from the log's arrival times; must be 0); energy on at the watchdog while the
scenario's ground truth has the person inside the danger zone's S (must be 0); serve's resident memory at start
and end; heartbeat cycle jitter p99 at the watchdog; log bytes per hour; every state change with its reasons.

    python benchmarks/soak.py --minutes 10 --seed 1 --out out/
"""
from __future__ import annotations

import argparse
import glob
import json
import math
import os
import random
import resource
import signal
import socket
import sys
import time
import tomllib
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
if str(ROOT) not in sys.path:
    sys.path.insert(0, str(ROOT))

from tests.reliability.checker import check_records, load_cell, seal           # noqa: E402
from tests.workcell.e2e_harness import FaultProxy, LiveCell, MS                # noqa: E402
from tests.workcell.live_helpers import free_tcp_port                           # noqa: E402

SCENARIO = "s001_2a_person_in_out"
RTLS_SCENARIO = "s001_1a_trolley_exception"  # 2a has no tagged body: its tags are served, matching nothing here
PROXY_FAULTS = ("drop", "duplicate", "reorder", "delay", "corrupt")
OTHER_FAULTS = ("kill_depth", "kill_hog", "kill_gate", "future", "past", "flood", "disk_full", "viewer")
PERSON_RADIUS_M = 0.25                     # workcell/world.py: a person is a cylinder 0.5 m wide


# --- ground truth from the scenario script -------------------------------------------------------------------------
def s_radius_m(cell: dict) -> float:
    """The danger zone's S around the robot centre: ISO 13855 S = K x T + C + S_R + S_T + S_W from the envelope's
    edge (the mask), T the cell's total response time (DESIGN §3 "Response time")."""
    t, a = cell["timing"], cell["approach"]
    total_ms = sum(t[k] for k in ("ttl_ms", "skew_ms", "max_cycle_ms", "output_latency_ms", "stopping_time_ms",
                                  "perception_delay_ms"))
    c_mm = max(850.0, 1200.0 - 0.4 * a.get("height_mm", 0))
    s_mm = a["K_mm_s"] * total_ms / 1000 + c_mm + a["S_R_mm"] + a["S_T_mm"] + a["S_W_mm"]
    return cell["mask"]["circle"][2] + s_mm / 1000


def inside_intervals_ms(scenario: dict, machine_xy, radius_m: float, step_ms: int = 5) -> list[tuple[int, int]]:
    """[(from, to)] scenario ms during which a person's body reaches inside ``radius_m`` of the machine."""
    out = []
    for body in scenario.get("bodies", []):
        if body.get("kind") != "person":
            continue
        path = body["path"]
        start = None
        for tau in range(body.get("appear_ms", path[0][0]), body.get("leave_ms", path[-1][0]) + 1, step_ms):
            x, y = _at(path, tau)
            inside = math.hypot(x - machine_xy[0], y - machine_xy[1]) - PERSON_RADIUS_M < radius_m
            if inside and start is None:
                start = tau
            if not inside and start is not None:
                out.append((start, tau))
                start = None
        if start is not None:
            out.append((start, body.get("leave_ms", path[-1][0])))
    return out


def _at(path, tau):
    if tau <= path[0][0]:
        return path[0][1], path[0][2]
    for (t0, x0, y0), (t1, x1, y1) in zip(path, path[1:]):
        if t0 <= tau <= t1:
            f = (tau - t0) / (t1 - t0) if t1 > t0 else 0.0
            return x0 + f * (x1 - x0), y0 + f * (y1 - y0)
    return path[-1][1], path[-1][2]


def loop_ground_truth(t0_ns: int, inside_ms, end_ns: int) -> list[tuple[int, int]]:
    """The script's spans of one loop in host ns, from its common start ``t0_ns`` up to the moment its adapters
    had all exited: a loop cut short by a kill never plays the rest of its script."""
    return [(t0_ns + a * MS, min(t0_ns + b * MS, end_ns)) for a, b in inside_ms if t0_ns + a * MS < end_ns]


def energy_while_inside(transitions, inside_ns) -> list[dict]:
    """Watchdog energy-on spans overlapping a ground-truth span (both in host monotonic ns)."""
    spans, on_at = [], None
    for tr in transitions:
        if tr["energy"] and on_at is None:
            on_at = tr["t_ns"]
        elif not tr["energy"] and on_at is not None:
            spans.append((on_at, tr["t_ns"]))
            on_at = None
    if on_at is not None:
        spans.append((on_at, 2 ** 62))
    bad = []
    for a, b in inside_ns:
        for on, off in spans:
            if on < b and off > a:
                bad.append({"inside_from_ns": a, "inside_to_ns": b, "energy_on_ns": on, "energy_off_ns": off,
                            "overlap_ms": (min(b, off) - max(a, on)) / MS})
    return bad


# --- the recording ----------------------------------------------------------------------------------------------
BUILT_RECORDINGS = ROOT / "build" / "recordings"


def recording_is_current(rec: Path, name: str = SCENARIO) -> bool:
    """``workcell.record.recording_is_current`` for the soak's scenario by default."""
    from workcell.record import recording_is_current as current
    return current(rec, name)


def soak_recording(work: Path, name: str = SCENARIO) -> Path:
    """The cached recording (``make recordings``) when it is current, else a fresh one recorded under ``work``."""
    from workcell.record import record
    for rec in (BUILT_RECORDINGS / name, work / "recordings" / name):
        if recording_is_current(rec, name):
            return rec
    fresh = work / "recordings" / name
    if fresh.exists():                                  # a stale one: record never overwrites
        fresh = fresh.with_name(f"{name}-{time.monotonic_ns()}")
    record(name, fresh)
    return fresh


# --- measurements --------------------------------------------------------------------------------------------------
def rss_kb(pid: int) -> int | None:
    try:
        for line in Path(f"/proc/{pid}/status").read_text().splitlines():
            if line.startswith("VmRSS:"):
                return int(line.split()[1])
    except OSError:
        return None
    return None


def jitter_p99_ms(arrivals: Path, cycle_ns: int) -> dict:
    """|inter-arrival - cycle| of consecutive cycle heartbeats at the watchdog, in ms."""
    times = []
    for line in arrivals.read_text().splitlines():
        parts = line.split()
        if len(parts) >= 4 and parts[3] == "cycle":
            times.append(int(parts[0]))
    dev = sorted(abs((b - a) - cycle_ns) / MS for a, b in zip(times, times[1:]))
    if not dev:
        return {"heartbeats": len(times)}
    pick = lambda q: dev[min(len(dev) - 1, int(q * len(dev)))]             # noqa: E731
    return {"heartbeats": len(times), "p50_ms": round(pick(0.5), 3), "p99_ms": round(pick(0.99), 3),
            "max_ms": round(dev[-1], 3)}


def state_changes(records, t_start) -> list[dict]:
    out, last = [], None
    for r in records:
        if r.get("type") != "decision":
            continue
        d = json.loads(r["decision"]) if isinstance(r["decision"], str) else r["decision"]
        state = r["output"]["state"]
        if state != last:
            out.append({"t_s": round((r["now"] - t_start) / 1e9, 3), "state": state, "kernel_state": d["state"],
                        "reasons": sorted({x["reason"] for x in d["reasons"]}),
                        "serve_reasons": r["output"].get("serve_reasons", [])})
            last = state
    return out


# --- faults --------------------------------------------------------------------------------------------------------
class Injector:
    def __init__(self, lc: LiveCell, proxy: FaultProxy, cell: dict, rng: random.Random):
        self.lc, self.proxy, self.rng = lc, proxy, rng
        cam = next(s for s in cell["sources"] if s["id"] == "cam1")
        self.cam_mode, self.cam_key = cam["integrity"], bytes.fromhex(cam["key_hex"]) if "key_hex" in cam else None
        self.sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        self.log: list[dict] = []
        self.seq = 0

    def note(self, what: str, **extra) -> None:
        self.log.append({"t_ns": time.monotonic_ns(), "fault": what, **extra})

    def forged_cam_claim(self, t_ns: int) -> bytes:
        """A correctly sealed clear claim of cam1 with a stepped clock: only the time rules can refuse it."""
        self.seq += 1
        claim = {"schema": "safeconfirm.claim", "version": 1, "kind": "objects", "source": "cam1",
                 "epoch": 2 ** 31 - 1, "seq": str(self.seq), "t_ns": str(t_ns),
                 "body": {"coverage": format(self.lc.cfg.grid.full_mask, "x"), "objects": []}}
        return json.dumps(seal(claim, self.cam_mode, self.cam_key)).encode()

    def inject(self, fault: str) -> bool:
        """Apply one fault (blocking for its duration). True when it ended the loop's adapters."""
        lc, port = self.lc, self.lc.serve_port
        if fault in PROXY_FAULTS:
            span = self.rng.uniform(0.3, 1.0)
            self.note(fault, seconds=round(span, 2))
            self.proxy.set(fault)
            time.sleep(span)
            self.proxy.set("pass")
        elif fault.startswith("kill_"):
            name = fault[5:]
            if name in lc.procs and lc.procs[name].poll() is None:
                self.note(fault)
                lc.kill(name)
                return name in ("depth", "gate")
        elif fault in ("future", "past"):
            step = 2_000 * MS if fault == "future" else -2_000 * MS
            self.note(fault, step_ms=step // MS)
            for _ in range(5):
                self.sock.sendto(self.forged_cam_claim(time.monotonic_ns() + step), ("127.0.0.1", port))
                time.sleep(0.05)
        elif fault == "flood":
            n, t_end = 0, time.monotonic() + 0.5
            replay = self.forged_cam_claim(time.monotonic_ns() - 5_000 * MS)
            while time.monotonic() < t_end and n < 20_000:
                self.sock.sendto(replay, ("127.0.0.1", port))
                n += 1
            self.note(fault, datagrams=n)
        elif fault == "viewer":
            reads = self.rng.random() < 0.7
            result = viewer_drop(self.lc.view_url, frames=self.rng.randint(3, 8) if reads else 0,
                                 hold_s=self.rng.uniform(0.5, 1.5), reset=self.rng.random() < 0.5)
            self.note(fault, **result)
        elif fault == "disk_full":
            pid = lc.procs["serve"].pid
            size = max(os.path.getsize(p) for p in glob.glob(str(lc.log_dir / "serve-*.audit.jsonl*"))
                       if not p.endswith(".head"))
            span = self.rng.uniform(0.5, 1.5)
            self.note(fault, seconds=round(span, 2), limit_bytes=size)
            resource.prlimit(pid, resource.RLIMIT_FSIZE, (size, resource.RLIM_INFINITY))
            time.sleep(span)
            resource.prlimit(pid, resource.RLIMIT_FSIZE, (resource.RLIM_INFINITY, resource.RLIM_INFINITY))
        return False


def viewer_drop(view_url: str, frames: int, hold_s: float, reset: bool) -> dict:
    """A WebSocket viewer on serve's live view: it reads ``frames`` frame updates (0: it never reads; its transport
    is paused, so the view's socket towards it fills) or waits ``hold_s``, then drops abruptly: the TCP connection
    is cut without a WebSocket close frame (``reset``: an RST, else a FIN). Then the view must still answer a GET
    of /api/state. Bounded in time; never raises into the soak (a failure is recorded as the fault's ``error``)."""
    import asyncio
    import struct

    import aiohttp

    async def go() -> dict:
        out = {"mode": "reads" if frames else "never_reads", "drop": "rst" if reset else "fin", "frames": 0,
               "messages": 0}
        t0 = time.monotonic()
        async with aiohttp.ClientSession(timeout=aiohttp.ClientTimeout(total=10)) as s:
            ws = await s.ws_connect(view_url + "ws", max_msg_size=0, heartbeat=None, autoclose=False)
            transport = ws._response.connection.transport          # the connection under the WebSocket
            out["connect_ms"] = round((time.monotonic() - t0) * 1000, 1)
            if frames:
                deadline = time.monotonic() + 5.0
                while out["frames"] < frames and time.monotonic() < deadline:
                    try:
                        msg = await ws.receive(timeout=max(0.01, deadline - time.monotonic()))
                    except asyncio.TimeoutError:
                        break
                    if msg.type != aiohttp.WSMsgType.TEXT:
                        break
                    out["messages"] += 1
                    out["frames"] += json.loads(msg.data).get("type") == "frame"
            else:
                transport.pause_reading()
                await asyncio.sleep(hold_s)
            if reset:
                sock = ws.get_extra_info("socket")
                sock.setsockopt(socket.SOL_SOCKET, socket.SO_LINGER, struct.pack("ii", 1, 0))
            transport.abort()                                      # no close frame
            out["held_s"] = round(time.monotonic() - t0, 2)
            await asyncio.sleep(0.1)
            async with s.get(view_url + "api/state") as r:
                out["view_answers_after"] = r.status == 200
        return out

    try:
        return asyncio.run(asyncio.wait_for(go(), timeout=15))
    except Exception as exc:                                        # recorded, and counted in the summary
        return {"mode": "reads" if frames else "never_reads", "error": f"{type(exc).__name__}: {exc}"}


class Deck:
    """The seeded schedule: fault kinds drawn from a shuffled deck, reshuffled when empty, so every kind comes up
    once in each run of len(kinds) draws (a short soak still sees them all)."""

    def __init__(self, kinds, rng: random.Random):
        self.kinds, self.rng, self.cards = list(kinds), rng, []

    def draw(self) -> str:
        if not self.cards:
            self.cards = self.kinds[:]
            self.rng.shuffle(self.cards)
        return self.cards.pop()


# --- the run -------------------------------------------------------------------------------------------------------
def certificates(folder: Path) -> dict:
    import asyncio
    from workcell import rtls_opcua

    async def make():
        s = await rtls_opcua.ensure_certificate(folder, "server", rtls_opcua.SERVER_URI, server=True)
        c = await rtls_opcua.ensure_certificate(folder, "bridge", rtls_opcua.CLIENT_URI, server=False)
        return s, c
    folder.mkdir(parents=True, exist_ok=True)
    (sc, sk), (c, k) = asyncio.run(make())
    return {"server_cert": sc, "server_key": sk, "cert": c, "key": k, "dir": folder}


def run(minutes: float, seed: int, work: Path, rec: Path | None = None, rtls: bool = True,
        faults_per_loop: int = 2, fault_kinds: tuple = PROXY_FAULTS + OTHER_FAULTS, view: bool = True) -> dict:
    """``view=False``: serve without ``--http`` and no viewer fault (to measure what the live view costs)."""
    if (work / "cell").exists():
        # the live cell appends to its heartbeat, watchdog and log files: an old run's would enter the figures
        raise SystemExit(f"{work / 'cell'} holds an earlier run: give a new --work folder")
    work.mkdir(parents=True, exist_ok=True)
    if rec is not None and not recording_is_current(rec):
        raise SystemExit(f"{rec}: recorded for another version of the cell; record it again "
                         f"(safeconfirm record {SCENARIO} --out DIR) or leave --recording out")
    rec = rec or soak_recording(work)
    scenario = tomllib.loads((ROOT / "workcell" / "scenarios" / f"{SCENARIO}.toml").read_text())
    cell = tomllib.loads((rec / "cell.toml").read_text())
    duration_ms = scenario["scenario"]["duration_ms"]
    s_radius = s_radius_m(cell)
    inside_ms = inside_intervals_ms(scenario, cell["cell"]["machine_position"], s_radius)
    rng = random.Random(seed)
    lc = LiveCell(rec, work / "cell")
    loops, inside_ns, rss = [], [], []
    t_start = time.monotonic_ns()
    t_end = t_start + int(minutes * 60e9)
    try:
        lc.start_core(http_port=free_tcp_port() if view else None)
        if not view:
            fault_kinds = tuple(k for k in fault_kinds if k != "viewer")
        serve_pid = lc.procs["serve"].pid
        proxy = FaultProxy(lc.serve_port, delay_ms=300)
        inj = Injector(lc, proxy, cell, rng)
        if rtls:
            lc.rtls(RTLS_SCENARIO, certificates(work / "certs"))
        first = True
        deck = Deck(fault_kinds, rng)
        while time.monotonic_ns() < t_end - 8_000 * MS:
            lc.depth_and_hog(with_hog=True, send_port=proxy.port)
            lc.adapter("gate", "gate", "gate1", "--start-at", "stdin")
            t0 = lc.go(["hog", "depth", "gate"], also=["sim-rtls"] if (rtls and first) else [])
            first = False
            rss.append((time.monotonic_ns(), rss_kb(serve_pid)))
            _until(t0 + 460 * MS)
            lc.press_reset()
            plan = sorted((rng.uniform(2.0, duration_ms / 1000 - 1.0), deck.draw()) for _ in range(faults_per_loop))
            ended = False
            for at_s, fault in plan:
                _until(t0 + int(at_s * 1e9))
                if time.monotonic_ns() > t_end:
                    break
                ended = inj.inject(fault)
                if ended:
                    time.sleep(1.5)                      # serve without that source: STOP, then INTERLOCK
                    break
            _until(min(t0 + (duration_ms + 500) * MS, t_end) if not ended else time.monotonic_ns())
            for name in ("depth", "hog", "gate"):
                p = lc.procs.pop(name)
                if p.poll() is None:
                    p.send_signal(signal.SIGTERM)
                try:
                    p.communicate(timeout=10)
                except Exception:
                    p.kill()
                    p.communicate()
            # The loop's world ends when its last adapter has exited: a loop cut short by a kill never plays the
            # rest of its script (the next loop starts the recording again), so its ground truth ends here too.
            t_cut = time.monotonic_ns()
            inside_ns += loop_ground_truth(t0, inside_ms, t_cut)
            loops.append({"t0_ns": t0, "end_ns": t_cut, "faults": [f for _, f in plan]})
        rss.append((time.monotonic_ns(), rss_kb(serve_pid)))
        time.sleep(0.3)
        proxy.close()
    finally:
        errs = lc.stop_all()
    t_stop = time.monotonic_ns()
    return summarise(lc, loops, inj.log, inside_ns, rss, t_start, t_stop, s_radius, seed, minutes, errs)


def _until(t_ns: int) -> None:
    while time.monotonic_ns() < t_ns:
        time.sleep(min(0.01, max(0.0, (t_ns - time.monotonic_ns()) / 1e9)))


def summarise(lc, loops, faults, inside_ns, rss, t_start, t_stop, s_radius, seed, minutes, errs) -> dict:
    records = lc.records()
    verdict = check_records(records, load_cell(lc.cell))
    hours = (t_stop - t_start) / 3.6e12
    log_bytes = sum(os.path.getsize(p) for p in glob.glob(str(lc.log_dir / "serve-*.audit.jsonl*"))
                    if not p.endswith(".head"))
    rss_start, rss_end = rss[0][1] if rss else None, rss[-1][1] if rss else None
    span_h = (rss[-1][0] - rss[0][0]) / 3.6e12 if len(rss) > 1 else 0
    wd = energy_while_inside(lc.transitions(), inside_ns)
    counts = {}
    for f in faults:
        counts[f["fault"]] = counts.get(f["fault"], 0) + 1
    viewers = [f for f in faults if f["fault"] == "viewer"]
    serve_reasons: dict[str, int] = {}              # decisions on which serve itself withheld energy, by reason
    for r in records:
        if r.get("type") == "decision":
            for reason in r["output"].get("serve_reasons", []):
                serve_reasons[reason] = serve_reasons.get(reason, 0) + 1
    return {
        "seed": seed, "minutes_asked": minutes, "wall_s": round((t_stop - t_start) / 1e9, 1), "loops": len(loops),
        "faults_injected": counts, "faults": faults,
        "viewers": {"connected": len(viewers), "never_read": sum(v["mode"] == "never_reads" for v in viewers),
                    "frames_read": sum(v.get("frames", 0) for v in viewers),
                    "view_answered_after_drop": sum(v.get("view_answers_after") is True for v in viewers),
                    "errors": [v["error"] for v in viewers if "error" in v]},
        "decisions": verdict.decisions, "energised_decisions": verdict.energised,
        "checker_violations": len(verdict.violations), "checker_first_violations": verdict.violations[:5],
        "checker_accepted_claims": verdict.accepted, "checker_rejected_claims": verdict.rejected,
        "s_radius_m": round(s_radius, 3), "ground_truth_inside_spans": len(inside_ns),
        "watchdog_energy_while_person_inside_s": len(wd), "watchdog_violations": wd[:5],
        "watchdog_energy_on_spans": sum(1 for t in lc.transitions() if t["energy"]),
        "rss_kb_start": rss_start, "rss_kb_end": rss_end,
        "rss_growth_kb_per_hour": round((rss_end - rss_start) / span_h) if span_h and rss_start and rss_end else None,
        "jitter": jitter_p99_ms(lc.arrivals, lc.cfg.timing.cycle_ns or lc.cfg.timing.max_cycle_ns // 2),
        "log_bytes": log_bytes, "log_bytes_per_hour": round(log_bytes / hours) if hours else None,
        "serve_reason_decisions": serve_reasons,
        "state_changes": state_changes(records, t_start),
        "stderr_tails": {k: v[-400:] for k, v in errs.items()},
    }


def text_summary(s: dict) -> str:
    lines = [f"soak: {s['wall_s']} s, seed {s['seed']}, {s['loops']} loops of {SCENARIO}",
             f"faults injected: {s['faults_injected']}",
             f"viewers dropped: {s['viewers']}",
             f"decisions: {s['decisions']} ({s['energised_decisions']} with energy)",
             f"energy-on decisions without fresh valid evidence (independent checker): {s['checker_violations']}",
             f"energy on at the watchdog while the person is inside S ({s['s_radius_m']} m): "
             f"{s['watchdog_energy_while_person_inside_s']} (ground-truth spans: {s['ground_truth_inside_spans']})",
             f"serve RSS: {s['rss_kb_start']} kB -> {s['rss_kb_end']} kB ({s['rss_growth_kb_per_hour']} kB/h)",
             f"heartbeat jitter at the watchdog: {s['jitter']}",
             f"log: {s['log_bytes']} bytes ({s['log_bytes_per_hour']} bytes/h)",
             f"decisions with serve's own reasons: {s['serve_reason_decisions']}",
             f"state changes: {len(s['state_changes'])}"]
    lines += [f"  {c['t_s']:>9.3f} s {c['state']:<9} kernel {c['kernel_state']:<9} {','.join(c['reasons'])}"
              f"{' serve:' + ','.join(c['serve_reasons']) if c['serve_reasons'] else ''}" for c in s["state_changes"]]
    return "\n".join(lines)


def main(argv=None) -> int:
    p = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    p.add_argument("--minutes", type=float, default=float(os.environ.get("SOAK_MIN", 10)))
    p.add_argument("--seed", type=int, default=1)
    p.add_argument("--out", type=Path, default=ROOT / "out")
    p.add_argument("--work", type=Path, default=None,
                   help="a new folder for the run (default OUT/soak-work/<UTC time>)")
    p.add_argument("--recording", type=Path, default=None)
    p.add_argument("--no-rtls", action="store_true")
    p.add_argument("--faults", default=",".join(PROXY_FAULTS + OTHER_FAULTS),
                   help="comma-separated fault kinds to draw from (default: all)")
    p.add_argument("--faults-per-loop", type=int, default=2)
    p.add_argument("--no-view", action="store_true", help="serve without its live view (and no viewer fault)")
    a = p.parse_args(argv)
    kinds = tuple(a.faults.split(","))
    unknown = set(kinds) - set(PROXY_FAULTS + OTHER_FAULTS)
    if unknown:
        p.error(f"unknown fault kinds {sorted(unknown)}")
    a.out.mkdir(parents=True, exist_ok=True)
    work = a.work or a.out / "soak-work" / time.strftime("%Y%m%dT%H%M%SZ", time.gmtime())
    s = run(a.minutes, a.seed, work, a.recording, rtls=not a.no_rtls,
            faults_per_loop=a.faults_per_loop, fault_kinds=kinds, view=not a.no_view)
    (a.out / "soak.json").write_text(json.dumps(s, indent=1))
    text = text_summary(s)
    (a.out / "soak.txt").write_text(text + "\n")
    print(text)
    return 0 if s["checker_violations"] == 0 and s["watchdog_energy_while_person_inside_s"] == 0 else 1


if __name__ == "__main__":
    raise SystemExit(main())
