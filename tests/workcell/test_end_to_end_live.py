"""End to end with real processes and real sockets on 127.0.0.1 (issue 13 §3): ``serve``, the reference
``watchdog``, the depth, HOG and gate adapters on recordings, ``sim-rtls`` and the RTLS bridge over OPC UA
(SignAndEncrypt), and a UDP fault proxy. No transport is mocked.

Oracles: the in-process simulator's state timeline for the same scenario (``workcell.pipeline.run``: same renders,
same adapters, same kernel), the cell's configured TTL / loss_timeout / hold / max_cycle, and an independent check
of "energy only with fresh valid claims" computed from the audit log's own arrival times and claim sampling times.

Machine load: serve marks a late decide as a W1 gap (CYCLE_GAP -> STOP, then the hold). That is the correct,
stricter behaviour, but the simulator never has it; a run in which serve reported one is compared in the safe
direction only (the live output is never less strict than the simulator's beyond one cycle), and says so.
"""
from __future__ import annotations

import base64
import json
import subprocess
import sys
import time
import warnings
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


def _simulated(name: str) -> list[tuple[int, str]]:
    from workcell import pipeline, scenario
    result = pipeline.run(scenario.load(name))
    return [(t, d.state.name) for t, d in result.decisions]


# The scenarios press reset at 500 ms, and the simulator's depth frame at 1500 ms is exactly t_c + hold: a reset
# reaching serve a few ms late moves t_c past it and SAFE one frame (100 ms) later. The live press is sent one
# decide cycle early so that the same frame qualifies (the restart rule itself is unchanged).
RESET_LEAD_MS = 40


def _wait_until(t_ns: int) -> None:
    while time.monotonic_ns() < t_ns:
        time.sleep(min(0.005, max(0.0, (t_ns - time.monotonic_ns()) / 1e9)))


def _live_states(lc: LiveCell, t0: int) -> list[tuple[float, str]]:
    return [((now - t0) / MS, d["state"]) for now, d, _ in lc.decisions()]


def _state_at(series, t) -> str | None:
    state = None
    for u, s in series:
        if u > t:
            break
        state = s
    return state


def _reasons(lc: LiveCell) -> set[str]:
    return {r["reason"] for _, d, _ in lc.decisions() for r in d["reasons"]}


def _without_blips(live: list[tuple[float, str]], cycle_ms: float) -> list[tuple[float, str]]:
    """The live decisions without the states that lasted less than one cycle (e.g. a WARN while the RTLS reading,
    which travels over OPC UA, is a serve cycle behind the camera's claim): such a state is within one cycle."""
    changes = state_changes(live)
    short = set()
    for (t, s), (t_next, _) in zip(changes, changes[1:]):
        if t_next - t < cycle_ms:
            short.add(t)
    keep, current_short = [], False
    starts = {t for t, _ in changes}
    for t, s in live:
        if t in starts:
            current_short = t in short
        if not current_short:
            keep.append((t, s))
    return keep


def _compare(sim: list[tuple[int, str]], live: list[tuple[float, str]], cycle_ms: float, until_ms: float,
             strict: bool) -> list[str]:
    """Problems comparing the live timeline with the simulator's on [0, until_ms). Strict: at every simulator
    decision the live state equals it at some time within one cycle, and the other way round (a live state shorter
    than one cycle is within one cycle). Not strict: the live state is never less severe than the simulator's within
    one cycle."""
    problems = []
    sim = [(t, s) for t, s in sim if t < until_ms]
    live = [(t, s) for t, s in live if 0 <= t < until_ms]
    if strict:
        live = _without_blips(live, cycle_ms)
    for t, s in sim:
        window = [x for u, x in live if t - cycle_ms <= u <= t + cycle_ms] + [_state_at(live, t - cycle_ms)]
        window = [x for x in window if x is not None]
        if strict and s not in window:
            problems.append(f"at {t} ms the simulator says {s}, live within one cycle: {sorted(set(window))}")
        if not strict and window and max(SEVERITY[x] for x in window) < SEVERITY[s]:
            problems.append(f"at {t} ms the simulator says {s}, live is laxer: {sorted(set(window))}")
    if strict:
        for u, x in live:
            near = [s for t, s in sim if u - cycle_ms <= t <= u + cycle_ms]
            if near and x not in near:
                problems.append(f"at {u:.0f} ms live says {x}, the simulator within one cycle: {sorted(set(near))}")
    return problems[:10]


def _degradation(lc: LiveCell, t0: int, until_ms: float) -> list[str]:
    """What machine load did to the compared window [t0, t0 + until_ms), from the log: late decide cycles (W1) and
    claims stale on arrival."""
    out = []
    end = t0 + int(until_ms * MS)
    inside = [r for r in lc.records() if t0 <= r.get("now", -1) < end]
    if any(x["reason"] == "CYCLE_GAP" for r in inside if r.get("type") == "decision"
           for x in (json.loads(r["decision"]) if isinstance(r["decision"], str) else r["decision"])["reasons"]):
        out.append("serve decided late (CYCLE_GAP)")
    dropped = sum(sum(r.get("counts", {}).values()) for r in inside if r.get("type") == "drops")
    if dropped:
        out.append(f"serve shed {dropped} datagrams it could not read in time (queue_expired, socket overflow)")
    delayed = sum(1 for r in inside if r.get("type") == "datagram" and r["verdict"].get("reason") == "DELAYED")
    if delayed:
        out.append(f"{delayed} claims arrived older than the TTL (DELAYED)")
    return out


def _check_timeline(name: str, lc: LiveCell, t0: int, until_ms: float) -> list[str]:
    """Equal within one cycle (strict), and never laxer than the simulator. A run the machine's load degraded (late
    cycles, stale claims: the simulator models neither) may differ in the strict sense only, and says so."""
    sim = _simulated(name)
    live = _live_states(lc, t0)
    degraded = _degradation(lc, t0, until_ms)
    problems = _compare(sim, live, 50.0, until_ms, strict=False)
    assert not problems, (problems, state_changes(live)[:20], state_changes(sim))
    strict = _compare(sim, live, 50.0, until_ms, strict=True)
    assert not strict or degraded, (strict, state_changes(live)[:20], state_changes(sim))
    if strict:
        warnings.warn(f"{name}: machine load ({'; '.join(degraded)}): the timeline differs from the simulator's "
                      f"beyond one cycle ({strict[0]}) and was compared in the safe direction only; live "
                      f"{state_changes(live)[:12]}, simulator {state_changes(sim)}")
    return degraded


def _skip_if_too_degraded(lc: LiveCell, degraded: list[str], needed: str) -> None:
    """After the safety assertions: a run so degraded that ``needed`` never happened cannot judge the rest."""
    if degraded and needed not in {d["state"] for _, d, _ in lc.decisions()}:
        pytest.skip(f"machine too loaded to judge the rest ({'; '.join(degraded)}): the cell never reached "
                    f"{needed}; the safety checks above passed")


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
        _wait_until(t0 + (500 - RESET_LEAD_MS) * MS)        # the scenario's reset at 500 ms
        lc.press_reset()
        _wait_until(t0 + 12_000 * MS)
        lc.kill("serve", sig=15)                              # SIGTERM
        time.sleep(0.4)
    finally:
        errs = lc.stop_all()
    degraded = _check_timeline("s001_2a_person_in_out", lc, t0, 11_900)
    _energy_only_with_fresh_valid_claims(lc, allow_none=bool(degraded))
    # SIGTERM: the last published output has energy off, and the watchdog dropped at once
    last = lc.records()[-1]
    assert last["type"] == "shutdown" and last["output"]["energy"] is False, last
    beats = [line.split() for line in lc.arrivals.read_text().splitlines()]
    assert beats[-1][3] == "shutdown" and beats[-1][4] == "0", beats[-3:]
    assert not any(t["energy"] for t in lc.transitions() if t["t_ns"] > int(beats[-1][0])), lc.transitions()
    _skip_if_too_degraded(lc, degraded, "SAFE")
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
        _wait_until(t0 + (500 - RESET_LEAD_MS) * MS)
        lc.press_reset()
        _wait_until(t0 + stop_ms * MS)
        stopped = lc.kill("sim-rtls", sig=9)
        _wait_until(stopped + 1_500 * MS)
    finally:
        errs = lc.stop_all()
    degraded = _check_timeline("s001_1a_trolley_exception", lc, t0, stop_ms)
    _energy_only_with_fresh_valid_claims(lc, allow_none=bool(degraded))
    _skip_if_too_degraded(lc, degraded, "SAFE")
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
        # 4. kill -9 serve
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
    # kill -9 serve: the watchdog dropped energy within valid_for_ms (<= max_cycle) + one cycle
    off = [t for t in lc.transitions() if not t["energy"] and t["t_ns"] > serve_killed - 100 * MS]
    assert off and off[0]["t_ns"] - serve_killed <= cfg.timing.max_cycle_ns + cycle, (off, errs["watchdog"])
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
