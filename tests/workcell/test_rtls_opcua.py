"""RTLS over OPC UA against real asyncua servers on 127.0.0.1: ``sim-rtls`` and ``rtls-bridge`` as processes, and a
server run by the test itself whose tag moves on a known trajectory of the host's monotonic clock.

The oracle for the bound (DESIGN §8 "never the remote clock", issue: "a burst of queued old values after a stall
rejected"): the test's server writes the tag at x = v * (monotonic time - start), so every reported position says
when it was sampled; no claim may carry a sampling time later than that (plus one write period). A bridge that
stamped a burst of queued old values at their arrival would break it.
"""
from __future__ import annotations

import asyncio
import json
import signal
import subprocess
import sys
import threading
import time
from pathlib import Path

import pytest

from kernel import Arbiter, CellConfig
from tests.workcell.live_helpers import CELL, ROOT, UdpSink, claims_of, free_tcp_port, start, stop

pytest.importorskip("asyncua")

from workcell import rtls_opcua  # noqa: E402

SPEED = 0.65          # m/s: seed 001's trolley maximum
WRITE_MS = 20
TX = -4.5             # RTLS origin 1.5 m left of the floor: the mover is on the floor from 2.3 s to 11.5 s
TO_CELL = f"0,{TX},0"


@pytest.fixture(scope="module")
def certs(tmp_path_factory):
    d = tmp_path_factory.mktemp("certs")

    async def make():
        s = await rtls_opcua.ensure_certificate(d, "server", rtls_opcua.SERVER_URI, server=True)
        c = await rtls_opcua.ensure_certificate(d, "bridge", rtls_opcua.CLIENT_URI, server=False)
        return s, c
    (server_cert, server_key), (cert, key) = asyncio.run(make())
    return {"server_cert": server_cert, "server_key": server_key, "cert": cert, "key": key, "dir": d}


def bridge_cmd(endpoint: str, send: str, certs, *extra: str, latency_ms: int = 60) -> list[str]:
    return [sys.executable, "-m", "workcell", "rtls-bridge", "--cell", str(CELL), "--source", "rtls1",
            "--endpoint", endpoint, "--send", send, "--latency-ms", str(latency_ms), "--cert", str(certs["cert"]),
            "--key", str(certs["key"]), "--server-cert", str(certs["server_cert"]), *extra]


class TrajectoryServer:
    """A real asyncua server (SignAndEncrypt) in a thread: tag MOVER at x = SPEED * (t - t0) written every 20 ms
    (y = 2.0), tag PARKED fixed at (4.0, 1.0) written once (the cell's (-0.5, 1.0))."""

    def __init__(self, certs, port: int, move_s: float = 30.0):
        self.certs, self.port, self.move_s = certs, port, move_s
        self.endpoint = f"opc.tcp://127.0.0.1:{port}"
        self.t0_ns = None
        self.ready = threading.Event()
        self.stop = threading.Event()
        self.thread = threading.Thread(target=lambda: asyncio.run(self._main()), daemon=True)
        self.thread.start()
        assert self.ready.wait(90), "server did not start"

    async def _main(self):
        from asyncua import Server, ua
        server = Server()
        await server.init()
        server.set_endpoint(self.endpoint)
        await server.set_application_uri(rtls_opcua.SERVER_URI)
        server.set_security_policy([ua.SecurityPolicyType.Basic256Sha256_SignAndEncrypt])
        await server.load_certificate(str(self.certs["server_cert"]))
        await server.load_private_key(str(self.certs["server_key"]))
        idx = await server.register_namespace(rtls_opcua.NAMESPACE)
        folder = await server.nodes.objects.add_folder(ua.NodeId(rtls_opcua.FOLDER, idx), "Tags")
        mover = await folder.add_variable(ua.NodeId("tag/MOVER", idx), "MOVER", ua.Variant([], ua.VariantType.Double))
        parked = await folder.add_variable(ua.NodeId("tag/PARKED", idx), "PARKED",
                                           ua.Variant([4.0, 1.0], ua.VariantType.Double))
        async with server:
            self.t0_ns = time.monotonic_ns()
            self.ready.set()
            end = time.monotonic() + self.move_s
            while not self.stop.is_set() and time.monotonic() < end:
                x = SPEED * (time.monotonic_ns() - self.t0_ns) / 1e9
                await mover.write_value(ua.Variant([x, 2.0], ua.VariantType.Double))
                await asyncio.sleep(WRITE_MS / 1000)
            while not self.stop.is_set():
                await asyncio.sleep(0.05)

    def sampled_at_ns(self, x: float) -> int:
        return self.t0_ns + int(x / SPEED * 1e9)

    def close(self):
        self.stop.set()
        self.thread.join(10)


def _by_tag(claim) -> dict:
    return {t["tag"]: t["position"] for t in claim["body"]["tags"]}


MOVING_NEEDED = 60    # claims with the mover on the floor that the stall test judges (3 s at the bridge's 20 Hz)


class _MoverCounter:
    """How many of the datagrams collected so far are claims with the MOVER tag; each datagram is parsed once
    (``collect`` asks after every datagram). Given the whole list so far each time."""

    def __init__(self):
        self.parsed = 0
        self.moving = 0

    def __call__(self, datagrams) -> int:
        for _, data in datagrams[self.parsed:]:
            try:
                self.moving += "MOVER" in _by_tag(json.loads(data))
            except (ValueError, KeyError, TypeError):
                pass                                   # not a claim: the assertions below fail on it
        self.parsed = len(datagrams)
        return self.moving


def test_bridge_never_stamps_a_reading_newer_than_it_was_sampled_even_after_a_stall(certs):
    """The bridge process is frozen (SIGSTOP) for 1.2 s while the server keeps publishing: the queued responses arrive
    as a burst. No claim may say a position is newer than the moment the server wrote it; the bridge reports the
    loss, re-synchronises with a fresh read, and the kernel accepts its claims."""
    server = TrajectoryServer(certs, free_tcp_port())
    sink = UdpSink()
    p = start(bridge_cmd(server.endpoint, sink.url, certs, "--to-cell", TO_CELL))
    # Enough data is a condition waited for (bounded), not a datagram count: on a loaded host the bridge may connect
    # late or send fewer claims while the mover is on the floor (2.3 s to 11.5 s), and the checks below need claims
    # that carry it: some before the stall (so the stall freezes a moving tag) and MOVING_NEEDED in all.
    moving_seen = _MoverCounter()
    try:
        got = sink.collect(lambda g: len(g) >= 30 and moving_seen(g) >= 10, timeout_s=90)
        frozen_at = time.monotonic_ns()
        p.send_signal(signal.SIGSTOP)
        time.sleep(1.2)
        resumed_at = time.monotonic_ns()
        p.send_signal(signal.SIGCONT)
        before_stall = len(got)
        got += sink.collect(lambda g: len(g) >= 40 and moving_seen(got + g) >= MOVING_NEEDED, timeout_s=30)
    finally:
        _, err = stop(p)
        server.close()
    claims = claims_of(got)
    assert len(claims) >= 70, err
    moving = [c for _, c in claims if "MOVER" in _by_tag(c)]       # (off the floor: not reported)
    assert len(moving) >= MOVING_NEEDED, (f"only {len(moving)} claims with the mover on the floor in 30 s after the "
                                          f"stall ({before_stall} datagrams before it): too few to judge", err)
    for c in moving:
        x = _by_tag(c)["MOVER"][0] - TX         # back to the RTLS frame
        assert int(c["t_ns"]) <= server.sampled_at_ns(x) + (WRITE_MS + 5) * 1_000_000, (c["t_ns"], x)
    # the stall was noticed and readings were dropped until a fresh read
    assert "stall" in err or "late_message" in err or "sequence_gap" in err, err
    assert err.count("resync read") >= 2, err
    after = [c for a, c in claims if a > resumed_at]
    assert after and all(int(c["t_ns"]) >= frozen_at for c in after)
    # a parked tag stays in every claim (keep-alives confirm it) and the mover's changes never erase it
    assert all(_by_tag(c)["PARKED"] == [4.0 + TX, 1.0] for _, c in claims)
    # fresh at a fixed rate: claims keep coming while PARKED never changes; the kernel accepts them all
    cfg = CellConfig.from_toml(CELL.read_text())
    arb = Arbiter(cfg)
    assert all(arb.submit(c, a).accepted for a, c in claims)
    ages = sorted(a - int(c["t_ns"]) for a, c in claims)
    assert ages[len(ages) // 2] < cfg.source("rtls1").ttl_ns


def test_parked_tags_stay_fresh_with_keepalives_only(certs, tmp_path):
    """After the mover stops, nothing changes on the server: claims still come at the fixed rate (confirmed by
    keep-alives), each younger than the TTL on arrival. The bridge takes its settings from the cell file
    ([serve.rtls.rtls1]: endpoint, the two tag nodes by namespace URI, certificates, latency, a 10 Hz rate); the
    command line overrides only the rate (20 Hz) and the transform."""
    server = TrajectoryServer(certs, free_tcp_port(), move_s=0.5)
    cell = tmp_path / "cell.toml"
    cell.write_text(CELL.read_text() + f"""
[serve.rtls.rtls1]
endpoint = "{server.endpoint}"
nodes = {{ MOVER = "nsu={rtls_opcua.NAMESPACE};s=tag/MOVER", PARKED = "nsu={rtls_opcua.NAMESPACE};s=tag/PARKED" }}
security = "sign_encrypt"
certificate = "{certs['cert']}"
private_key = "{certs['key']}"
server_certificate = "{certs['server_cert']}"
latency_ms = 60
rate_hz = 10
""")
    sink = UdpSink()
    p = start([sys.executable, "-m", "workcell", "rtls-bridge", "--cell", str(cell), "--source", "rtls1", "--send",
               sink.url, "--rate-hz", "20", "--to-cell", TO_CELL])
    try:
        sink.collect(lambda g: len(g) >= 1, timeout_s=90, sender=p)      # connected; the mover parked at 0.5 s
        start_ns = time.monotonic_ns()
        got = claims_of(sink.collect(lambda g: False, timeout_s=2.0))
    finally:
        _, err = stop(p)
        server.close()
    recent = [(a, c) for a, c in got if a > start_ns]
    assert len(recent) >= 25, err                     # ~20 Hz (the override, not the cell's 10 Hz) for 2 s
    ttl = CellConfig.from_toml(CELL.read_text()).source("rtls1").ttl_ns
    assert all(a - int(c["t_ns"]) < ttl for a, c in recent)
    assert all(_by_tag(c) == {"PARKED": [4.0 + TX, 1.0]} for _, c in recent)   # the mover parked off the floor
    assert "subscribed to 2 tags" in err and server.endpoint in err


def test_a_secure_bridge_gets_nothing_from_an_insecure_server_and_insecure_is_shown(certs, tmp_path):
    port = free_tcp_port()
    ep = f"opc.tcp://127.0.0.1:{port}"
    sim = start([sys.executable, "-m", "workcell", "sim-rtls", "s001_1a_trolley_exception", "--endpoint", ep,
                 "--insecure"])
    sink = UdpSink()
    try:
        time.sleep(2.0)
        secure = start(bridge_cmd(ep, sink.url, certs, "--duration-s", "4"))
        got = sink.collect(lambda g: False, timeout_s=4.0)
        _, err = stop(secure)
        assert got == [], "a bridge configured for SignAndEncrypt must not accept an unsecured server"
        insecure = start([sys.executable, "-m", "workcell", "rtls-bridge", "--cell", str(CELL), "--source", "rtls1",
                          "--endpoint", ep, "--send", sink.url, "--latency-ms", "60", "--insecure",
                          "--scenario", "s001_1a_trolley_exception"])
        got = sink.collect(lambda g: len(g) >= 5, timeout_s=90)
        _, ierr = stop(insecure)
    finally:
        _, serr = stop(sim)
    assert "withdrawn guarantee" in ierr and "without security" in ierr
    assert "without security" in serr
    assert len(got) >= 5 and all(json.loads(d)["meta"]["adapter"] == "rtls-opcua/insecure" for _, d in got)


def test_sim_rtls_serves_the_scenarios_readings_and_the_bridge_converts_them_to_the_cell(certs, tmp_path):
    """sim-rtls (SignAndEncrypt) plays scenario 1a's Table 3 readings in the RTLS frame; the bridge's positions are
    exactly those readings moved by the scenario's RTLS origin (the in-process simulator's cell-frame readings)."""
    from workcell import scenario
    from workcell.record import tag_readings
    readings, transform = tag_readings(scenario.load("s001_1a_trolley_exception"))
    expected = {(round(r["x"] + transform["tx"], 9), round(r["y"] + transform["ty"], 9)) for r in readings}
    port = free_tcp_port()
    ep = f"opc.tcp://127.0.0.1:{port}"
    sim = start([sys.executable, "-m", "workcell", "sim-rtls", "s001_1a_trolley_exception", "--endpoint", ep,
                 "--cert-dir", str(certs["dir"])])
    sink = UdpSink()
    try:
        time.sleep(1.5)
        p = start(bridge_cmd(ep, sink.url, certs, "--scenario", "s001_1a_trolley_exception"))
        got = claims_of(sink.collect(lambda g: len(g) >= 40, timeout_s=90))
        stopped_at = time.monotonic_ns()
        stop(sim)
        after = claims_of(sink.collect(lambda g: False, timeout_s=1.5))
        _, err = stop(p)
    finally:
        stop(sim)
    positions = [tuple(round(v, 9) for v in t["position"]) for _, c in got for t in c["body"]["tags"]]
    assert positions and all(p in expected for p in positions), err
    assert all(t["dispersion"] == transform["dispersion_m"] for _, c in got for t in c["body"]["tags"])
    # the server is gone: within the stall bound (3 x 20 ms + 60 ms) the bridge sends nothing more
    assert all(int(c["t_ns"]) < stopped_at for _, c in after)
    assert all(a < stopped_at + 400_000_000 for a, _ in after)


def test_bridge_refuses_settings_that_cannot_keep_a_parked_tag_fresh(certs):
    out = subprocess.run(bridge_cmd("opc.tcp://127.0.0.1:9", "udp://127.0.0.1:9", certs, "--keepalive-count", "20"),
                         cwd=ROOT, capture_output=True, text=True, timeout=60)
    assert out.returncode == 2 and "within the source's TTL" in out.stderr
    out = subprocess.run(bridge_cmd("opc.tcp://127.0.0.1:9", "udp://127.0.0.1:9", certs, latency_ms=0), cwd=ROOT,
                         capture_output=True, text=True, timeout=60)
    assert out.returncode == 2 and "never means" in out.stderr
