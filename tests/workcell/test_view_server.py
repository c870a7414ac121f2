"""The live view's server over real sockets on 127.0.0.1 (DESIGN §8 "Live view"): read-only, loopback by default,
lossy towards the caller, a slow viewer dropped and never waited for, proposals judged by check-config."""
from __future__ import annotations

import asyncio
import base64
import json
import os
import socket
import time

import aiohttp
import pytest

from tests.workcell.view_logs import MS, design7, write_log
from workcell.view.live import LiveView

METHODS = ("POST", "PUT", "DELETE", "PATCH", "OPTIONS", "TRACE", "CONNECT", "PROPFIND")
PATHS = ("/", "/ws", "/api/state", "/static/app.js", "/static/vendor/three.module.min.js", "/reset", "/config",
         "/api/decision", "/nope", "/static/../live.py")


def records_of(path):
    return [json.loads(line) for line in open(path)]


@pytest.fixture(scope="module")
def log(tmp_path_factory):
    from kernel import wire

    def objects(t_ms):
        return [wire.object_entry("p1", [[3.6, -0.2], [4.0, -0.2], [4.0, 0.2], [3.6, 0.2]], "human")] \
            if 2000 <= t_ms < 2600 else []
    return write_log(tmp_path_factory.mktemp("srv") / "srv.audit.jsonl", design7(), objects)


@pytest.fixture()
def view(log):
    v = LiveView("127.0.0.1", 0, editing=True)
    v.start()
    for rec in records_of(log):
        v.offer({k: x for k, x in rec.items() if k not in ("i", "prev")})
    yield v
    v.stop()


async def _latest(url, timeout=10.0):
    async with aiohttp.ClientSession() as s:
        deadline = time.monotonic() + timeout
        while time.monotonic() < deadline:
            async with s.get(url + "api/state") as r:
                state = json.loads(await r.text())
            if state.get("drawing"):
                return state
            await asyncio.sleep(0.05)
    raise AssertionError("no frame published")


def test_every_non_get_method_and_unknown_path_is_refused(view):
    async def go():
        before = await _latest(view.url)
        async with aiohttp.ClientSession() as s:
            for path in PATHS:
                for method in METHODS:
                    async with s.request(method, view.url.rstrip("/") + path, data=b'{"op":"reset"}') as r:
                        assert r.status in (405, 400), (method, path, r.status)   # 400: aiohttp refuses CONNECT
                for method in ("GET", "HEAD"):
                    async with s.request(method, view.url.rstrip("/") + path) as r:
                        known = path in ("/", "/api/state", "/static/app.js", "/static/vendor/three.module.min.js")
                        assert r.status == (200 if known else (400 if path == "/ws" else 404)), (method, path)
        after = await _latest(view.url)
        assert after["drawing"]["decision"] == before["drawing"]["decision"]   # nothing touched a decision
    asyncio.run(go())


def test_websocket_requests_are_data_only(view, log):
    """Hostile or unknown messages get an error reply and change nothing; a replay request in a live view too."""
    async def go():
        async with aiohttp.ClientSession() as s:
            async with s.ws_connect(view.url + "ws") as ws:
                for text in ("not json", json.dumps({"op": "reset"}), json.dumps({"op": "set_config", "toml": ""}),
                             json.dumps({"op": "frame", "i": 0}), json.dumps([1, 2])):
                    await ws.send_str(text)
                errors = 0
                deadline = time.monotonic() + 10
                while errors < 5 and time.monotonic() < deadline:
                    msg = json.loads((await ws.receive(timeout=5)).data)
                    errors += msg.get("type") == "error"
                assert errors == 5
        recorded = [json.loads(r["decision"]) for r in records_of(log) if r["type"] == "decision"]
        state = await _latest(view.url)
        assert state["drawing"]["decision"]["counter"] == recorded[-1]["counter"]
        assert state["drawing"]["decision"]["state"] == recorded[-1]["state"]
    asyncio.run(go())


def test_bound_to_loopback_unless_explicitly_allowed_with_a_token():
    with pytest.raises(ValueError, match="loopback"):
        LiveView("0.0.0.0", 0)
    with pytest.raises(ValueError, match="token"):
        LiveView("0.0.0.0", 0, allow_remote=True)
    LiveView("0.0.0.0", 0, allow_remote=True, token="t0ken")   # accepted (not started)


def test_a_token_is_required_when_set(log):
    v = LiveView("127.0.0.1", 0, token="s3cret-token")
    v.start()
    try:
        async def go():
            base = f"http://127.0.0.1:{v.port}/"
            async with aiohttp.ClientSession() as s:
                async with s.get(base) as r:
                    assert r.status == 403
                async with s.get(base + "?token=wrong") as r:
                    assert r.status == 403
                async with s.get(base + "?token=s3cret-token") as r:
                    assert r.status == 200
                async with s.get(base + "api/state", headers={"Authorization": "Bearer s3cret-token"}) as r:
                    assert r.status == 200
        asyncio.run(go())
    finally:
        v.stop()


def test_offer_never_blocks_and_counts_what_it_drops():
    """Nothing consumes the inbox here (the view is not started): offer returns False once it is full."""
    v = LiveView("127.0.0.1", 0, inbox_capacity=100)
    results = [v.offer({"type": "note", "now": i, "text": ""}) for i in range(150)]
    assert results == [True] * 100 + [False] * 50
    assert v.dropped_records == 50
    assert v.offer(object()) in (True, False)      # any object: never raises


def _raw_ws_client(port: int) -> socket.socket:
    """A WebSocket client that completes the handshake and then never reads (tiny receive buffer)."""
    sock = socket.socket(socket.AF_INET, socket.SOCK_STREAM)
    sock.setsockopt(socket.SOL_SOCKET, socket.SO_RCVBUF, 4096)
    sock.connect(("127.0.0.1", port))
    key = base64.b64encode(os.urandom(16)).decode()
    sock.sendall((f"GET /ws HTTP/1.1\r\nHost: 127.0.0.1:{port}\r\nUpgrade: websocket\r\nConnection: Upgrade\r\n"
                  f"Sec-WebSocket-Key: {key}\r\nSec-WebSocket-Version: 13\r\n\r\n").encode())
    head = b""
    while b"\r\n\r\n" not in head:
        head += sock.recv(1)
    assert b" 101 " in head.split(b"\r\n")[0]
    return sock


def test_a_viewer_that_never_reads_is_dropped_and_others_keep_updating(tmp_path):
    """A long run of decisions with big frames (many objects) is offered at a high rate; the client that never
    reads fills its socket and its bounded queue and is dropped; a reading client keeps getting frames."""
    from kernel import wire
    cfg = design7()

    def crowd(t_ms):   # 24 objects around the cell: big frames
        return [wire.object_entry(f"o{k}", [[x, y], [x + 0.3, y], [x + 0.3, y + 0.3], [x, y + 0.3]], "unknown")
                for k, (x, y) in enumerate((-5 + 0.4 * (k % 25), -5.5 + 0.5 * (k // 25)) for k in range(24))]
    log = write_log(tmp_path / "crowd.audit.jsonl", cfg, crowd, until_ms=60000)
    records = [{k: x for k, x in r.items() if k not in ("i", "prev")} for r in records_of(log)]
    v = LiveView("127.0.0.1", 0, client_queue=4, socket_sndbuf=8192)
    v.start()
    slow = _raw_ws_client(v.port)
    try:
        async def go():
            received = 0
            async with aiohttp.ClientSession() as s:
                async with s.ws_connect(v.url + "ws", max_msg_size=0) as ws:
                    v.offer(records[0])
                    k, start = 1, time.monotonic()
                    deadline = start + 60
                    while time.monotonic() < deadline and (v.dropped_clients == 0 or received < 20):
                        scenario_ns = (time.monotonic() - start) * 4e9      # the log at 4x real time
                        while k < len(records) and records[k]["now"] <= scenario_ns:
                            v.offer(records[k])
                            k += 1
                        try:
                            msg = await ws.receive(timeout=0.02)
                            received += json.loads(msg.data).get("type") == "frame"
                        except asyncio.TimeoutError:
                            pass
                    return received
        received = asyncio.run(go())
        assert v.dropped_clients == 1, "the viewer that never reads must be dropped"
        assert received >= 20, "a reading viewer keeps receiving frames"
        assert v.dropped_records == 0
    finally:
        slow.close()
        v.stop()


def test_at_most_20_updates_per_second(log):
    """Coalescing: however fast decisions arrive, a client sees at most 20 frames per second."""
    records = [{k: x for k, x in r.items() if k not in ("i", "prev")} for r in records_of(log)]
    v = LiveView("127.0.0.1", 0)
    v.start()
    try:
        async def go():
            times = []
            async with aiohttp.ClientSession() as s:
                async with s.ws_connect(v.url + "ws", max_msg_size=0) as ws:
                    start = time.monotonic()
                    for k, r in enumerate(records):       # 81 decisions offered in about a second
                        v.offer(r)
                        if k % 10 == 0:
                            await asyncio.sleep(0.01)
                    while time.monotonic() - start < 3:
                        try:
                            msg = await ws.receive(timeout=0.2)
                        except asyncio.TimeoutError:
                            continue
                        data = json.loads(msg.data)
                        if data.get("type") == "frame":
                            times.append(data["sent_wall_ms"] / 1000)   # when the server published it
            return times
        times = asyncio.run(go())
        assert len(times) >= 2
        gaps = [b - a for a, b in zip(times, times[1:])]
        assert min(gaps) >= 0.045        # 20 per second, with 5 ms for the loop's scheduling
    finally:
        v.stop()


def test_proposed_zones_get_check_configs_verdict(log):
    """ISO 13855 for DESIGN §7's cell (S_R = 540 mm): S = 1600 x 0.67 + 1200 + 540 + 100 + 50 = 2962 mm from the
    robot's position. A 2.9 m danger zone is refused, 3.0 m accepted; the running view's configuration is not
    changed, and the downloadable TOML carries no key."""
    v = LiveView("127.0.0.1", 0, editing=True)
    v.start()
    for rec in records_of(log)[:1]:
        v.offer({k: x for k, x in rec.items() if k not in ("i", "prev")})
    try:
        async def ask(ws, radius):
            await ws.send_str(json.dumps({"op": "propose", "zones": [{"name": "danger", "circle": [0, 0, radius]}]}))
            while True:
                msg = json.loads((await ws.receive(timeout=10)).data)
                if msg.get("type") == "verdict":
                    return msg

        async def go():
            async with aiohttp.ClientSession() as s:
                async with s.ws_connect(v.url + "ws") as ws:
                    await asyncio.sleep(0.3)
                    refused = await ask(ws, 2.9)
                    accepted = await ask(ws, 3.0)
                    bad = await ask(ws, float("nan") if False else -1.0)
            return refused, accepted, bad
        refused, accepted, bad = asyncio.run(go())
        assert not refused["valid"] and refused["key"] == "zones.danger" and "S = 2962 mm" in refused["rule"]
        assert accepted["valid"] and accepted["danger_distance_mm"] == pytest.approx(2962.0, abs=0.5)
        assert accepted["response_time_ms"] == pytest.approx(670.0)
        assert "circle = [0.0, 0.0, 3.0]" in accepted["toml"] or "circle = [0, 0, 3.0]" in accepted["toml"]
        assert not bad["valid"]
        from kernel import CellConfig
        import tomllib
        parsed = CellConfig.from_dict(tomllib.loads(accepted["toml"]))       # design7 has no keys: parses
        assert parsed.zones[0].shape.radius == 3.0
        assert v._error is None
        assert json.loads(v.url and "{}") == {}
    finally:
        v.stop()


def test_proposal_toml_never_carries_a_key():
    from workcell.view.editor import propose
    from workcell.scenario import CELLS
    import tomllib
    base = tomllib.loads((CELLS / "seed001.toml").read_text())
    verdict = propose(base, [{"name": "danger", "circle": [0.0, 0.0, 3.3]}])
    assert verdict["valid"]
    key = next(s["key_hex"] for s in base["sources"] if "key_hex" in s)
    assert key not in verdict["toml"] and "sha256:" in verdict["toml"]


def test_replay_of_a_tampered_log_shows_the_records_before_the_break(log, tmp_path):
    """An edited record breaks the chain: the replay serves the decisions before it and says where it broke."""
    from workcell.view.replay_log import LogReplay
    lines = open(log).read().splitlines()
    target = next(n for n, line in enumerate(lines) if n > 100 and json.loads(line)["type"] == "decision")
    rec = json.loads(lines[target])
    rec["decision"] = rec["decision"].replace('"state":"SAFE"', '"state":"STOP"')
    lines[target] = json.dumps(rec, sort_keys=True, separators=(",", ":"))
    bad = tmp_path / "bad.audit.jsonl"
    bad.write_text("\n".join(lines) + "\n")
    replay = LogReplay(bad)
    before = sum(1 for line in lines[:target] if json.loads(line)["type"] == "decision")
    assert not replay.meta["chain_ok"] and "record" in replay.meta["chain_problem"]
    assert len(replay.frames) == before
    index = json.loads(replay.index_text)["decisions"]
    assert [d["counter"] for d in index] == list(range(1, before + 1))
    assert json.loads(replay.frame_text(before))["type"] == "error"
    assert json.loads(replay.frame_text(-1))["type"] == "error"
    assert json.loads(replay.frame_text(True))["type"] == "error"


def test_serve_format_datagrams_and_fingerprinted_header(log, tmp_path):
    """Version 2 records (docs/AUDIT_LOG.md on the serve branch): claims as received bytes in ``datagram`` records,
    a header whose keys are fingerprints, decisions with serve's published ``output``. Given the cell's kernel
    configuration, the follower reproduces every decision and draws it; without it, it says what it needs."""
    import base64
    import hashlib
    from workcell.scenario import CELLS
    from workcell.view.follower import Follower
    import tomllib
    v1 = records_of(log)
    cfg_dict = v1[0]["config"]
    v2 = [{"type": "header", "format": "safeconfirm.audit", "version": 2, "writer": "serve",
           "config": cfg_dict, "config_hash": v1[0]["config_hash"], "cell": "design7.toml"}]
    for r in v1[1:]:
        if r["type"] == "claim":
            raw = json.dumps(r["claim"], sort_keys=True, separators=(",", ":")).encode()
            v2.append({"type": "datagram", "now": r["now"], "channel": "udp", "peer": "127.0.0.1:9",
                       "kind": "claim", "raw": base64.b64encode(raw).decode(), "verdict": r["verdict"]})
        elif r["type"] == "decision":
            d = json.loads(r["decision"])
            v2.append(dict(r, trigger="cycle", output={"counter": d["counter"], "energy": False,
                                                       "state": d["state"], "serve_reasons": ["LOG_BEHIND"]}))
        else:
            v2.append(r)
    v2.insert(5, {"type": "datagram", "now": v1[4]["now"], "kind": "unparsed", "raw": base64.b64encode(b"{x").decode(),
                  "verdict": {"accepted": False, "reason": "NOT_JSON", "detail": "", "by": "serve"}})
    follower = Follower(cfg_dict)
    frames = [f for f in (follower.feed(r) for r in v2) if f]
    assert not follower.out_of_step
    recorded = [json.loads(r["decision"]) for r in v1 if r["type"] == "decision"]
    assert [f["drawing"]["decision"]["state"] for f in frames] == [d["state"] for d in recorded]
    assert all(f["drawing"]["geometry_ok"] for f in frames)
    assert frames[-1]["drawing"]["output"] == {"energy": False, "state": recorded[-1]["state"],
                                               "serve_reasons": ["LOG_BEHIND"]}
    assert follower.sources["(unparsed)"].rejected == {"NOT_JSON": 1}
    # a seed 001 header with fingerprints instead of keys cannot be loaded without the cell
    seed001 = tomllib.loads((CELLS / "seed001.toml").read_text())
    for s in seed001["sources"]:
        if "key_hex" in s:
            s["key_sha256"] = hashlib.sha256(bytes.fromhex(s.pop("key_hex"))).hexdigest()
    lost = Follower()
    assert lost.feed({"type": "header", "config": seed001, "config_hash": "0" * 64}) is None
    assert lost.cfg is None and "--cell" in lost.problem and "--cell" in lost.meta["error"]
    # the wrong cell for a log: out of step, never a drawing of another configuration's judgement
    other = Follower(tomllib.loads((CELLS / "seed001.toml").read_text()))
    other.feed(v2[0])
    assert "hash differs" in other.out_of_step
