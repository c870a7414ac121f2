"""End to end with real processes and real sockets on 127.0.0.1 (issue 13 §3): ``serve``, the reference
``watchdog``, the depth, HOG and gate adapters on recordings, ``sim-rtls`` and the RTLS bridge over OPC UA
(SignAndEncrypt), and a UDP fault proxy. No transport is mocked.

Oracles: the in-process simulator's state timeline for the same scenario (``workcell.pipeline.run``: same renders,
same adapters, same kernel), the cell's configured TTL / loss_timeout / hold / max_cycle, and an independent check
of "energy only with fresh valid claims" computed from the audit log's own arrival times and claim sampling times.

The timeline is compared strictly and never skipped. Time is the audit log's own: each decision's ``now`` and
each depth frame's arrival at serve, so a frame a loaded host delivered late is compared with the simulator's
decision on the same frame (within one cycle of its arrival). The one difference allowed is the stricter answer the
simulator cannot give: STOP for a source whose newest claim really was older than its TTL when serve decided, or for
a late decide (W1 CYCLE_GAP), each confirmed on the log, plus the hold after it; such load windows may cover at most
a third of the compared time, and are reported. The harness runs the processes under test at the priority a
production host gives them where this host allows it (tests/workcell/e2e_harness.py).
"""
from __future__ import annotations

import base64
import bisect
import json
import subprocess
import sys
import time
import warnings
from dataclasses import dataclass
from pathlib import Path

import pytest

from tests.workcell.e2e_harness import FaultProxy, LiveCell, MS, state_changes
from tests.workcell.live_helpers import ROOT, recording

pytest.importorskip("asyncua")

SEVERITY = {"SAFE": 0, "WARN": 1, "STOP": 2, "INTERLOCK": 3}
EMPTY_SCENARIO = """
[scenario]
name = "empty-cell"
title = "The seed 001 cell with nobody in it (live fault injection)"
cell = "seed001.toml"
duration_ms = 30000
seed = 3

[clock]
decide_ms = 50
room = [-3.0, 3.0, -1.0, 6.0, 3.0]

[[depth]]
source = "cam1"
mount = [0.0, -0.9, 2.5, 90.0, 45.0]
resolution = [336, 188]
period_ms = 100
latency_ms = 20
noise = { sigma_per_m2 = 0.002, speckle_rate = 0.0, halo_rate = 0.0, edge_nan_px = 8 }

[gate]
source = "gate1"
"""


@pytest.fixture(scope="module")
def recordings(tmp_path_factory):
    root = tmp_path_factory.mktemp("recordings")
    (root / "empty.toml").write_text(EMPTY_SCENARIO)
    from workcell.record import record
    record(root / "empty.toml", root / "empty")
    return {"2a": recording("s001_2a_person_in_out", root), "1a": recording("s001_1a_trolley_exception", root),
            "empty": root / "empty"}


@pytest.fixture(scope="module")
def certs(tmp_path_factory):
    import asyncio
    from workcell import rtls_opcua
    d = tmp_path_factory.mktemp("certs")

    async def make():
        s = await rtls_opcua.ensure_certificate(d, "server", rtls_opcua.SERVER_URI, server=True)
        c = await rtls_opcua.ensure_certificate(d, "bridge", rtls_opcua.CLIENT_URI, server=False)
        return s, c
    (sc, sk), (c, k) = asyncio.run(make())
    return {"server_cert": sc, "server_key": sk, "cert": c, "key": k, "dir": d}


def _simulated(name: str) -> list[tuple[int, str, set]]:
    """The in-process simulator's decisions: (ms, state, {(reason, subject)})."""
    from workcell import pipeline, scenario
    result = pipeline.run(scenario.load(name))
    return [(t, d.state.name, {(r.reason, r.subject) for r in d.reasons}) for t, d in result.decisions]


# The scenarios press reset at 500 ms, and the simulator's depth frame at 1500 ms is exactly t_c + hold: a reset
# reaching serve a few ms late moves t_c past it and SAFE one frame (100 ms) later. The live press is sent one
# decide cycle early so that the same frame qualifies (the restart rule itself is unchanged).
RESET_LEAD_MS = 40
CYCLE_MS = 50.0                  # the scenarios' decide period, and the comparison's "within one cycle"


def _wait_until(t_ns: int) -> None:
    while time.monotonic_ns() < t_ns:
        time.sleep(min(0.005, max(0.0, (t_ns - time.monotonic_ns()) / 1e9)))


def _watchdog_level_at(transitions: list[dict], t_ns: int) -> bool:
    """The watchdog's output at t_ns from its own transition record (it starts off: the first line is "start")."""
    level = False
    for tr in transitions:
        if tr["t_ns"] > t_ns:
            break
        level = tr["energy"]
    return level


def _wait_for_watchdog_energy(lc: LiveCell, deadline_ns: int) -> bool:
    """Poll the watchdog's transition record (every 10 ms, until deadline_ns) until its output is on."""
    while True:
        try:
            transitions = lc.transitions()
        except ValueError:                      # a line being written as it was read: read again
            transitions = []
        if transitions and transitions[-1]["energy"]:
            return True
        if time.monotonic_ns() >= deadline_ns:
            return False
        time.sleep(0.01)


def _watchdog_drops_energy_after_kill_9_of_serve(transitions: list[dict], killed_ns: int, bound_ns: int,
                                                 watchdog_err: str) -> None:
    """After serve is killed no heartbeat can renew energy: from killed + bound on the output is off at every moment
    (off at that instant and never on again until the watchdog stopped, which it did only after that instant), and
    if it was on at the kill its on->off transition came within the bound. On at the kill is what the test waited
    for; a drop in the few ms between that wait and the kill leaves nothing to time and is reported."""
    settled = killed_ns + bound_ns
    assert transitions and transitions[-1]["why"] == "watchdog stopped" and transitions[-1]["t_ns"] > settled, \
        ("the watchdog's record does not cover the time after the kill", transitions[-3:], watchdog_err)
    assert not _watchdog_level_at(transitions, settled), \
        (f"energy still on {bound_ns / MS:.0f} ms after kill -9 of serve", transitions[-3:], watchdog_err)
    assert not any(tr["energy"] for tr in transitions if tr["t_ns"] > settled), \
        ("energy came back after kill -9 of serve", [tr for tr in transitions if tr["t_ns"] > killed_ns])
    if _watchdog_level_at(transitions, killed_ns):
        off = next(tr for tr in transitions if tr["t_ns"] > killed_ns and not tr["energy"])
        assert off["t_ns"] - killed_ns <= bound_ns, ((off["t_ns"] - killed_ns) / MS, off, watchdog_err)
    else:
        warnings.warn("kill -9 of serve: the watchdog's energy dropped between the wait for it and the kill, so the "
                      "drop's delay after the kill was not measured (off afterwards was checked)")


def _state_at(series, t) -> str | None:
    state = None
    for u, s, *_ in series:
        if u > t:
            break
        state = s
    return state


def _reasons(lc: LiveCell) -> set[str]:
    return {r["reason"] for _, d, _ in lc.decisions() for r in d["reasons"]}


@dataclass
class LiveDecision:
    t: float                        # ms after scenario time 0, serve's own clock (the decision record's ``now``)
    state: str
    reasons: set                    # {(reason, subject)}
    lateness: float                 # ms: how much later than in the simulator its newest depth frame reached serve


def _live_timeline(lc: LiveCell, t0: int, rec: Path, camera: str = "cam1") -> list[LiveDecision]:
    """Every live decision on the times the audit log records, with the lateness of the depth frame it was based
    on: the frame's arrival at serve (the datagram record's ``now``) against the simulator's arrival of the same
    frame (its recording time + the scenario's latency_ms). A loaded host reads, analyses and delivers frames
    late; the kernel then judges the same scene later, and "within one cycle" is measured from that frame."""
    index = json.loads((rec / "recording.json").read_text())
    frame_ms = sorted(f["t_ms"] for f in index["frames"] if f["stream"] == camera)
    latency = float(next((d.get("latency_ms", 20) for d in _scenario_depth(index)), 20))
    newest_lateness = 0.0
    out = []
    for r in lc.records():
        if r.get("type") == "datagram" and r.get("kind") == "claim" and r["verdict"].get("accepted"):
            claim = json.loads(base64.b64decode(r["raw"]))
            if claim.get("source") == camera:
                read_ms = (int(claim["t_ns"]) - t0) / MS
                k = bisect.bisect_right(frame_ms, read_ms + 0.5) - 1      # the frame this read was paced to
                if k >= 0:
                    newest_lateness = max(0.0, (r["now"] - t0) / MS - (frame_ms[k] + latency))
        elif r.get("type") == "decision":
            d = json.loads(r["decision"]) if isinstance(r["decision"], str) else r["decision"]
            out.append(LiveDecision((r["now"] - t0) / MS, d["state"],
                                    {(x["reason"], x.get("subject", "")) for x in d["reasons"]}, newest_lateness))
    return out


def _scenario_depth(index: dict) -> list[dict]:
    from workcell import scenario
    try:
        return scenario.load(index["scenario"]).depth
    except Exception:
        return []


def _load_windows(live: list[LiveDecision], sim, lc: LiveCell, t0: int, until_ms: float) -> list[tuple[float, float]]:
    """Intervals in which the live arbiter judged with a claim missing that the simulator had: at a decision, some
    source's newest accepted claim was older than its TTL (the host delivered it late or shed it; checked on the
    audit log itself, independently of the kernel's reasons: the simulator delivers every claim on time), or serve
    decided late (W1 CYCLE_GAP). A stale required source stops the cell (SOURCE_STALE), a stale RTLS source lets
    the trolley's exception lapse (OVERLAP in the danger zone): both stricter than the simulator. Each window runs
    until the cause is gone plus the hold, the next depth frame and one cycle (the restart rule after a STOP)."""
    newest: dict[str, int] = {}
    windows: list[list[float]] = []
    hold = lc.cfg.timing.hold_ns / MS
    decisions = iter(live)
    for r in lc.records():
        if r.get("type") == "datagram" and r.get("kind") == "claim" and r["verdict"].get("accepted"):
            claim = json.loads(base64.b64decode(r["raw"]))
            newest[claim.get("source")] = int(claim["t_ns"])
        elif r.get("type") == "decision":
            d = next(decisions)
            if not 0 <= d.t < until_ms:
                continue
            stale = [s for s, t in newest.items() if r["now"] - t >= lc.cfg.source(s).ttl_ns]
            late = any(reason == "CYCLE_GAP" for reason, _ in d.reasons)
            if not (stale or late):
                continue
            end = d.t + hold + 3 * CYCLE_MS          # the hold, the next depth frame (100 ms) and one cycle
            if windows and d.t <= windows[-1][1]:
                windows[-1][1] = max(windows[-1][1], end)
            else:
                windows.append([d.t, end])
    return [(a, b) for a, b in windows]


def _inside(windows, t: float) -> bool:
    return any(a <= t <= b for a, b in windows)


def _compare(sim, live: list[LiveDecision], until_ms: float, windows) -> tuple[list[str], list[str]]:
    """(safety problems, strict problems) on [0, until_ms).

    Safety: at every simulator decision the live arbiter is never laxer than the simulator within one cycle.
    Strict: at every simulator decision the live state equals it at some live decision within one cycle of the
    time the same depth frame reached serve, and every live state is the simulator's within one cycle; a state
    lasting less than one cycle is within one cycle. Only inside a load window (``_load_windows``) may the live
    state be stricter than the simulator's."""
    safety, strict = [], []
    sim = [x for x in sim if x[0] < until_ms]
    live = [d for d in live if 0 <= d.t < until_ms]
    for t, s, _ in sim:
        # the live decisions that saw the frame the simulator saw at t, within one cycle
        window = [d for d in live if t - CYCLE_MS <= d.t <= t + CYCLE_MS + d.lateness]
        states = {d.state for d in window} | ({x} if (x := _state_at([(d.t, d.state) for d in live],
                                                                      t - CYCLE_MS)) else set())
        if states and max(SEVERITY[x] for x in states) < SEVERITY[s]:
            safety.append(f"at {t} ms the simulator says {s}, live is laxer: {sorted(states)}")
        if s not in states and not (_inside(windows, t) and max(SEVERITY[x] for x in states) > SEVERITY[s]):
            strict.append(f"at {t} ms the simulator says {s}, live within one cycle of the same frame: "
                          f"{sorted(states)}")
    changes = state_changes([(d.t, d.state) for d in live])
    lasting = {t for (t, _), (t_next, _) in zip(changes, changes[1:] + [(until_ms, None)]) if t_next - t >= CYCLE_MS}
    current = None
    for d in live:
        if any(t == d.t for t, _ in changes):
            current = d.t
        if current not in lasting:
            continue                                   # a state shorter than one cycle is within one cycle
        near = {s for t, s, _ in sim if d.t - CYCLE_MS - d.lateness <= t <= d.t + CYCLE_MS}
        if near and d.state not in near and not (_inside(windows, d.t)
                                                 and SEVERITY[d.state] > max(SEVERITY[s] for s in near)):
            strict.append(f"at {d.t:.0f} ms live says {d.state}, the simulator within one cycle: {sorted(near)}")
    return safety[:10], strict[:10]


def _check_timeline(name: str, lc: LiveCell, t0: int, until_ms: float, rec: Path) -> list[tuple[float, float]]:
    """The live timeline equals the simulator's within one cycle, measured from when each depth frame reached serve
    (never skipped): the only differences allowed are stricter states inside load windows, checked on the log, and
    these may cover at most a third of the timeline. Returns the load windows (ms)."""
    sim = _simulated(name)
    live = _live_timeline(lc, t0, rec)
    windows = _load_windows(live, sim, lc, t0, until_ms)
    safety, strict = _compare(sim, live, until_ms, windows)
    summary = (state_changes([(d.t, d.state) for d in live])[:20], state_changes([(t, s) for t, s, _ in sim]),
               windows)
    assert not safety, (safety, summary)
    assert not strict, (strict, summary)
    covered = sum(min(b, until_ms) - a for a, b in windows)
    assert covered <= until_ms / 3, (f"the host's load stopped the cell for {covered:.0f} of {until_ms:.0f} ms "
                                     "(late claims): not a comparison any more", summary)
    if windows:
        warnings.warn(f"{name}: the host's load stopped the cell in {windows} ms (stale claims / late decides, "
                      f"checked on the log); equal to the simulator elsewhere")
    return windows


def _energy_only_with_fresh_valid_claims(lc: LiveCell, source: str = "cam1", allow_none: bool = False) -> None:
    """Independent of the kernel: at every decision with energy on, the source's newest accepted claim (from the
    log's datagram records: arrival time, the claim's own t_ns) is younger than the TTL."""
    ttl = lc.cfg.source(source).ttl_ns
    newest = None
    checked = 0
    for r in lc.records():
        if r.get("type") == "datagram" and r.get("kind") == "claim" and r["verdict"].get("accepted"):
            claim = json.loads(base64.b64decode(r["raw"]))
            if claim.get("source") == source:
                newest = min(int(claim["t_ns"]), r["now"])
        if r.get("type") == "decision" and r["output"]["energy"]:
            checked += 1
            assert newest is not None and r["now"] - newest < ttl, (r["now"], newest)
    assert checked > 0 or allow_none, "no energised decision to check"


# --- scenario 2a: a person walks in and out (depth + gated HOG in parallel processes, the gate) -----------------------
def test_scenario_2a_live_equals_the_simulator_and_sigterm_leaves_energy_off(recordings, tmp_path):
    lc = LiveCell(recordings["2a"], tmp_path)
    try:
        lc.start_core()
        lc.depth_and_hog(with_hog=True)
        lc.adapter("gate", "gate", "gate1", "--start-at", "stdin")
        t0 = lc.go(["hog", "depth", "gate"])
        lc.press_reset(at_ns=t0 + (500 - RESET_LEAD_MS) * MS)      # the scenario's reset at 500 ms
        _wait_until(t0 + 12_000 * MS)
        lc.kill("serve", sig=15)                              # SIGTERM
        time.sleep(0.4)
    finally:
        errs = lc.stop_all()
    _check_timeline("s001_2a_person_in_out", lc, t0, 11_900, recordings["2a"])
    _energy_only_with_fresh_valid_claims(lc)
    # SIGTERM: the last published output has energy off, and the watchdog dropped at once
    last = lc.records()[-1]
    assert last["type"] == "shutdown" and last["output"]["energy"] is False, last
    beats = [line.split() for line in lc.arrivals.read_text().splitlines()]
    assert beats[-1][3] == "shutdown" and beats[-1][4] == "0", beats[-3:]
    assert not any(t["energy"] for t in lc.transitions() if t["t_ns"] > int(beats[-1][0])), lc.transitions()
    assert "OVERLAP" in _reasons(lc)


# --- scenario 1a: a tagged trolley crosses under its exception; stopping sim-rtls withdraws it ------------------------
def test_scenario_1a_live_equals_the_simulator_until_sim_rtls_stops_then_the_exception_is_withdrawn(
        recordings, tmp_path, certs):
    lc = LiveCell(recordings["1a"], tmp_path)
    stop_ms = 9000                                         # the trolley is inside the danger zone, exempt
    try:
        lc.start_core()
        lc.rtls("s001_1a_trolley_exception", certs)         # up, subscribed, waiting for the common start
        lc.depth_and_hog(with_hog=False)
        lc.adapter("gate", "gate", "gate1", "--start-at", "stdin")
        t0 = lc.go(["depth", "gate"], also=["sim-rtls"])
        lc.press_reset(at_ns=t0 + (500 - RESET_LEAD_MS) * MS)
        _wait_until(t0 + stop_ms * MS)
        stopped = lc.kill("sim-rtls", sig=9)
        _wait_until(stopped + 1_500 * MS)
    finally:
        errs = lc.stop_all()
    _check_timeline("s001_1a_trolley_exception", lc, t0, stop_ms, recordings["1a"])
    _energy_only_with_fresh_valid_claims(lc)
    decisions = lc.decisions()
    granted = [n for n, d, _ in decisions if n < stopped and d["state"] == "SAFE"
               and any(r["reason"] == "EXCEPTION_GRANTED" for r in d["reasons"])]
    assert granted, errs["bridge"]
    after = [(n, d) for n, d, _ in decisions if n > stopped]
    ttl = lc.cfg.source("rtls1").ttl_ns
    bound = stopped + 60 * MS + 3 * 20 * MS + ttl + lc.cfg.timing.cycle_ns    # latency + keep-alive stall + TTL
    withdrawn = [n for n, d in after if d["state"] in ("STOP", "INTERLOCK")
                 and not any(r["reason"] == "EXCEPTION_GRANTED" for r in d["reasons"])]
    assert withdrawn and withdrawn[0] <= bound, ((withdrawn[:1], bound), errs["bridge"][-800:])
    # the exception was active just before sim-rtls stopped (so its disappearance is the withdrawal)
    assert any(stopped - 1_000 * MS <= n < stopped and any(r["reason"] == "EXCEPTION_GRANTED" for r in d["reasons"])
               for n, d, _ in decisions), errs["bridge"][-800:]
    assert all(not any(r["reason"] == "EXCEPTION_GRANTED" for r in d["reasons"]) for n, d in after if n > bound)


# --- faults on an empty cell: kill/restart the depth adapter, the UDP fault proxy, kill -9 of serve ------------------
def test_adapter_kill_restart_fault_proxy_and_kill_9_of_serve(recordings, tmp_path):
    lc = LiveCell(recordings["empty"], tmp_path)
    cfg = lc.cfg
    cycle = cfg.timing.cycle_ns
    try:
        lc.start_core()
        proxy = FaultProxy(lc.serve_port, delay_ms=300)
        lc.depth_and_hog(with_hog=False, send_port=proxy.port)
        lc.adapter("gate", "gate", "gate1", "--start-at", "stdin")
        t0 = lc.go(["depth", "gate"])
        _wait_until(t0 + 500 * MS)
        lc.press_reset()
        _wait_until(t0 + 2_500 * MS)                        # SAFE after the hold
        # 1. kill -9 the depth adapter
        killed = lc.kill("depth")
        _wait_until(killed + cfg.timing.loss_timeout_ns + 3 * cycle)
        # 2. restart it (a new epoch), reset, hold -> SAFE again
        lc.depth_and_hog(with_hog=False, send_port=proxy.port, name="depth2", start=str(t0))
        lc.wait_ready(["depth2"], time.monotonic_ns() + 60_000 * MS)
        time.sleep(0.5)
        restarted_reset = time.monotonic_ns()
        lc.press_reset()
        _wait_until(restarted_reset + cfg.timing.hold_ns + 1_000 * MS)
        # 3. the fault proxy: each fault for ~0.8 s, then pass for 1.5 s (hold) before the next
        phase_times = {}
        for phase in ("drop", "duplicate", "reorder", "delay", "corrupt"):
            proxy.set(phase)
            phase_times[phase] = time.monotonic_ns()
            time.sleep(0.8)
            proxy.set("pass")
            time.sleep(1.5)
        # 4. kill -9 serve, once the watchdog holds energy (a loaded host may have left the cell in STOP or
        # INTERLOCK after the last fault): else there is no energy for the kill to remove and nothing to time
        energised_before_kill = _wait_for_watchdog_energy(lc, time.monotonic_ns() + 2_000 * MS)
        if not energised_before_kill:
            lc.press_reset()                                    # the operator's reset after an INTERLOCK
            energised_before_kill = _wait_for_watchdog_energy(
                lc, time.monotonic_ns() + cfg.timing.hold_ns + 4_000 * MS)
        assert energised_before_kill, (
            "the watchdog never held energy after the fault phases (reset pressed once, waited hold + 4 s), so kill -9 "
            f"of serve could not be timed; serve's states since the corrupt phase: "
            f"{state_changes((n, d['state']) for n, d, _ in lc.decisions() if n >= phase_times['corrupt'])}")
        serve_killed = lc.kill("serve")
        time.sleep(0.6)
        proxy.close()
    finally:
        errs = lc.stop_all()
    decisions = lc.decisions()
    states = [(n, d["state"]) for n, d, _ in decisions]

    def first(pred, after):
        return next((n for n, s in states if n > after and pred(s)), None)
    # the depth adapter killed: STOP within TTL + one cycle, INTERLOCK within loss_timeout + one cycle
    stop_at = first(lambda s: s in ("STOP", "INTERLOCK"), killed)
    lock_at = first(lambda s: s == "INTERLOCK", killed)
    assert stop_at is not None and stop_at - killed <= cfg.timing.ttl_ns + cycle, (stop_at - killed) / MS
    assert lock_at is not None and lock_at - killed <= cfg.timing.loss_timeout_ns + cycle, (lock_at - killed) / MS
    # restarted with a new epoch: accepted (a restart, not a replay), and SAFE again after reset and hold
    epochs = sorted({json.loads(base64.b64decode(r["raw"]))["epoch"] for r in lc.records()
                     if r.get("type") == "datagram" and r.get("kind") == "claim" and r["verdict"]["accepted"]
                     and json.loads(base64.b64decode(r["raw"])).get("source") == "cam1"})
    assert len(epochs) == 2 and epochs[1] > epochs[0]
    safe_again = first(lambda s: s == "SAFE", restarted_reset)
    assert safe_again is not None and safe_again - restarted_reset >= cfg.timing.hold_ns
    # every fault detected with its reason
    verdicts = [(r["now"], r["verdict"]) for r in lc.records() if r.get("type") == "datagram"
                and r.get("kind") in ("claim", "unparsed")]

    def reasons_in(phase, span_ns=2_000_000_000):
        t = phase_times[phase]
        return {v["reason"] for n, v in verdicts if t <= n < t + span_ns}, \
            [v.get("gap", 0) for n, v in verdicts if t <= n < t + span_ns]
    assert max(reasons_in("drop")[1]) >= 2, "deletion: the gap after dropped datagrams is counted"
    assert "SEQ_REPEATED" in reasons_in("duplicate")[0]
    assert reasons_in("reorder")[0] & {"SEQ_OUT_OF_ORDER", "TIME_BACKWARDS"}
    assert "DELAYED" in reasons_in("delay")[0]
    assert "HMAC_MISMATCH" in reasons_in("corrupt")[0]
    # energy never on without a fresh valid claim (independent check on the log)
    _energy_only_with_fresh_valid_claims(lc)
    # kill -9 serve: the watchdog's output is off at every moment from the kill + valid_for_ms (<= max_cycle) + one
    # cycle on, and, energised at the kill (waited for above), it dropped within that bound
    _watchdog_drops_energy_after_kill_9_of_serve(lc.transitions(), serve_killed, cfg.timing.max_cycle_ns + cycle,
                                                 errs["watchdog"])
    # the committed prefix replays; the head file detects a missing tail
    log = lc.log_path()
    r = subprocess.run([sys.executable, "-m", "workcell", "replay", str(log), "--cell", str(lc.cell)], cwd=ROOT,
                       capture_output=True, text=True, timeout=300)
    assert r.returncode == 0 and "no shutdown record" in r.stdout, r.stdout + r.stderr
    lines = log.read_bytes().splitlines(keepends=True)
    head = json.loads(Path(str(log) + ".head").read_text())
    cut = tmp_path / "cut" / log.name
    cut.parent.mkdir()
    cut.write_bytes(b"".join(lines[: head["records"] - 3]))
    (cut.parent / (log.name + ".head")).write_text(Path(str(log) + ".head").read_text())
    r = subprocess.run([sys.executable, "-m", "workcell", "replay", str(cut), "--cell", str(lc.cell)], cwd=ROOT,
                       capture_output=True, text=True, timeout=300)
    assert r.returncode != 0 and "head" in (r.stdout + r.stderr).lower(), r.stdout + r.stderr
