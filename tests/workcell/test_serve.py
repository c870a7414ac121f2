"""safeconfirm serve as a real process on 127.0.0.1: claims and the reset over UDP, sealed heartbeats out, the audit
log always on, SIGTERM's last output, the ingest budget, hostile datagrams, and the serve-level LOG_UNAVAILABLE rule.
Oracles: DESIGN §7's timeline (start-up INTERLOCK, reset -> STOP -> SAFE after the hold, a person at 3.0 m -> STOP),
an independent replay of the log, and the heartbeat's seal checked with the key here."""
import base64
import glob
import json
import resource
import socket
import subprocess
import sys
import time
from pathlib import Path

import pytest

from tests.workcell import live
from workcell.serve import messages


def _log_of(log_dir: Path) -> Path:
    logs = sorted(glob.glob(str(log_dir / "serve-*.audit.jsonl")))
    assert len(logs) == 1, logs
    return Path(logs[0])


def _records(log: Path) -> list[dict]:
    return [json.loads(line) for line in log.read_bytes().splitlines()]


def _replay(log: Path, cell: Path, *extra: str) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, "-m", "workcell", "replay", str(log), "--cell", str(cell), *extra],
                          cwd=live.ROOT, capture_output=True, text=True, timeout=120)


def _run_until(hb, cam, predicate, timeout_s: float, person_at=None) -> dict | None:
    deadline = time.monotonic() + timeout_s
    while time.monotonic() < deadline:
        cam.send(person_at)
        for h in hb.read(0.05):
            if predicate(h):
                return h
    return None


@pytest.fixture()
def running(tmp_path):
    hb = live.HeartbeatListener()
    cell = tmp_path / "cell.toml"
    cell.write_text(live.cell_text(hb.port))
    proc, port = live.start_serve(cell, tmp_path / "log")
    cfg = live.config_of(cell.read_text())
    yield {"hb": hb, "cell": cell, "proc": proc, "port": port, "cfg": cfg, "tmp": tmp_path,
           "cam": live.Camera(cfg, port), "button": live.ResetButton(port)}
    if proc.poll() is None:
        proc.kill()
        proc.communicate()


def test_timeline_reset_person_sigterm_and_replay(running):
    hb, cam, button, key = running["hb"], running["cam"], running["button"], bytes.fromhex(live.HB_KEY)
    first = hb.until(lambda h: True, 10)
    assert first is not None and first["state"] == "INTERLOCK" and first["energy"] is False        # S1
    assert "STARTUP" in first["reasons"] or "AWAITING_RESET" in first["reasons"]
    # every heartbeat is sealed with the heartbeat key and carries the kernel's configuration hash
    ok, why = messages.check_heartbeat(hb.raw[-1][1], key, running["cfg"].hash)
    assert ok is not None, why
    assert _run_until(hb, cam, lambda h: h["kernel_state"] == "INTERLOCK", 2) is not None
    button.send(True)
    stopped = _run_until(hb, cam, lambda h: h["state"] == "STOP", 3)
    assert stopped is not None and stopped["energy"] is False               # S2: a reset never grants energy
    button.send(False)
    safe = _run_until(hb, cam, lambda h: h["energy"], 5)                    # automatic restart after the 1 s hold
    assert safe is not None and safe["state"] == "SAFE" and 0 < safe["valid_for_ms"] <= 50
    person = _run_until(hb, cam, lambda h: h["state"] == "STOP", 3, person_at=3.0)
    assert person is not None and person["energy"] is False and "OVERLAP" in person["reasons"]
    out, err = live.stop(running["proc"])
    assert running["proc"].returncode == 0, err
    hb.read(1.0)
    last = json.loads(hb.raw[-1][1])
    assert last["trigger"] == "shutdown" and last["energy"] is False and last["serve_reasons"] == ["SHUTDOWN"]
    log = _log_of(running["tmp"] / "log")
    records = _records(log)
    assert records[-1]["type"] == "shutdown" and records[-1]["output"]["energy"] is False
    assert {"datagram", "reset", "decision", "shutdown"} <= {r["type"] for r in records}
    text = log.read_text() + Path(str(log) + ".head").read_text()
    for secret in (live.CAM_KEY, live.RESET_KEY, live.HB_KEY):           # C4: keys never leave the configuration
        assert secret not in text
    assert "key_hex" not in text and "key_sha256" in text
    result = _replay(log, running["cell"])
    assert result.returncode == 0, result.stdout + result.stderr
    assert "reproduced byte for byte" in result.stdout and "no shutdown record" not in result.stdout


def test_hostile_datagrams_are_logged_as_received_and_never_stop_serve(running):
    hb, cam = running["hb"], running["cam"]
    claim = json.loads(cam.claim())
    hostile = [
        b"not json at all \xff\xfe",
        b'{"schema":"safeconfirm.claim","seq":' + b"9" * 5000 + b"}",                   # a 5,000-digit seq
        json.dumps({**claim, "t_ns": float("nan")}).encode(),                           # NaN (Python's JSON)
        b"[" * 5000 + b"]" * 5000,                                                     # nested 5,000 deep
        b"x" * 70_000,                                                                  # beyond one datagram bound
        json.dumps({**claim, "hmac": "0" * 64}).encode(),                               # forged seal
        b"null", b"[]", b'{"schema":"safeconfirm.reset"}',
    ]
    valid = cam.claim()
    sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    sock.setsockopt(socket.SOL_SOCKET, socket.SO_SNDBUF, 1 << 18)
    for data in hostile:
        try:
            sock.sendto(data, ("127.0.0.1", running["port"]))
        except OSError:             # 70,000 bytes cannot be sent as one UDP datagram: send the largest there is
            sock.sendto(b"x" * 65_507, ("127.0.0.1", running["port"]))
    sock.sendto(valid, ("127.0.0.1", running["port"]))
    sock.sendto(valid, ("127.0.0.1", running["port"]))                                  # a replayed frame
    time.sleep(0.3)
    assert hb.read(0.3), "serve stopped deciding"
    assert running["proc"].poll() is None
    live.stop(running["proc"])
    log = _log_of(running["tmp"] / "log")
    datagrams = [r for r in _records(log) if r["type"] == "datagram"]
    reasons = [r["verdict"]["reason"] for r in datagrams]
    assert sum(r in ("NOT_JSON", "NOT_WIRE") for r in reasons) >= 4 and "TOO_LARGE" in reasons and "HMAC_MISMATCH" in reasons
    assert "SEQ_REPEATED" in reasons and "ACCEPTED" in reasons
    raws = {base64.b64decode(r["raw"]) for r in datagrams}
    assert hostile[0] in raws and hostile[1] in raws                                    # hostile bytes as received
    big = next(r for r in datagrams if r["verdict"]["reason"] == "TOO_LARGE")
    assert big["raw_len"] > 16384 and big["raw_truncated"] is True
    result = _replay(log, running["cell"])
    assert result.returncode == 0, result.stdout + result.stderr


def test_forged_replayed_and_unconfigured_resets_never_reset(running):
    hb, cam, port = running["hb"], running["cam"], running["port"]
    forged = live.ResetButton(port, key="00" * 32)
    wrong_source = messages.reset_datagram("intruder", 1, 1, True, bytes.fromhex(live.RESET_KEY))
    genuine = live.ResetButton(port)
    pressed, released = genuine.datagram(True), genuine.datagram(False)
    sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    for data in (forged.datagram(True), wrong_source):
        sock.sendto(data, ("127.0.0.1", port))
    assert _run_until(hb, cam, lambda h: h["state"] != "INTERLOCK", 1.5) is None
    # a genuine press and release, then the press replayed: the level may change only with a newer sequence
    sock.sendto(pressed, ("127.0.0.1", port))
    assert _run_until(hb, cam, lambda h: h["state"] == "STOP", 3) is not None
    sock.sendto(released, ("127.0.0.1", port))
    sock.sendto(pressed, ("127.0.0.1", port))
    hb.read(0.5)
    live.stop(running["proc"])
    log = _log_of(running["tmp"] / "log")
    verdicts = [r["verdict"]["reason"] for r in _records(log) if r["type"] == "datagram" and r["kind"] == "reset"]
    assert verdicts[:2] == ["RESET_HMAC_MISMATCH", "RESET_UNKNOWN_SOURCE"]
    assert verdicts[2:4] == ["RESET_INPUT", "RESET_INPUT"] and verdicts[4] == "RESET_SEQ_NOT_NEWER"
    resets = [r["pressed"] for r in _records(log) if r["type"] == "reset"]
    assert resets == [True, False]
    assert _replay(log, running["cell"]).returncode == 0


def test_flood_from_one_source_is_rate_limited_counted_and_logged(tmp_path):
    hb = live.HeartbeatListener()
    cell = tmp_path / "cell.toml"
    cell.write_text(live.cell_text(hb.port, ingest="rate_hz = 50.0\nburst = 5\nmax_queue_ms = 2000\n"))
    proc, port = live.start_serve(cell, tmp_path / "log")
    try:
        cam = live.Camera(live.config_of(cell.read_text()), port)
        for _ in range(2000):
            cam.send()
        time.sleep(0.3)
        cam.send()                  # the socket reports its overflow count with the next datagram it queues
        beats = hb.read(1.5)
        assert beats, "the decide loop was starved"
        stats = beats[-1]["stats"]
        dropped = stats["rate_limited"] + stats["peer_limited"] + stats["os_dropped"]
        assert stats["rate_limited"] > 0 and dropped > 1000 and stats["accepted"] >= 5
        assert stats["accepted"] <= 5 + 50 * 3
    finally:
        live.stop(proc)
    records = _records(_log_of(tmp_path / "log"))
    drops = [r for r in records if r["type"] == "drops"]
    assert drops and sum(d["counts"].get("rate_limited:cam1", 0) for d in drops) > 0


@pytest.mark.parametrize("serve_text, key, rule", [
    ('bogus = 1\n', "serve.bogus", "unknown key"),
    ('[serve.log]\nrotate_bytes = 10\n', "serve.log.rotate_bytes", "must be 65536"),
    ('[serve.log]\ncommit_ms = 0\n', "serve.log.commit_ms", "0 never means disabled"),
])
def test_serve_section_refusals_name_key_and_rule(tmp_path, serve_text, key, rule):
    cell = tmp_path / "cell.toml"
    cell.write_text(live.cell_text(None, extra_serve=serve_text))
    r = subprocess.run([sys.executable, "-m", "workcell", "serve", str(cell), "--log-dir", str(tmp_path / "l"),
                        "--max-cycles", "1"], cwd=live.ROOT, capture_output=True, text=True, timeout=60)
    assert r.returncode == 1 and key in r.stderr and rule in r.stderr, r.stderr
    assert "Traceback" not in r.stderr


def test_crc32_socket_source_needs_an_explicit_withdrawal(tmp_path):
    cell = tmp_path / "cell.toml"
    cell.write_text(live.cell_text(None, cam_integrity="crc32"))
    r = subprocess.run([sys.executable, "-m", "workcell", "serve", str(cell), "--max-cycles", "1", "--log-dir",
                        str(tmp_path / "l")], cwd=live.ROOT, capture_output=True, text=True, timeout=60)
    assert r.returncode == 1 and "sources[0].integrity" in r.stderr and "hmac" in r.stderr
    text = live.cell_text(None, cam_integrity="crc32", extra_serve='masquerade_withdrawn = ["cam1"]\n')
    from kernel.config import Source
    if "masquerade_withdrawn_reason" in getattr(Source, "__dataclass_fields__", {}):
        # a kernel that refuses crc32 itself without a per-source withdrawal: give it one as well
        text = text.replace('integrity = "crc32"', 'integrity = "crc32"\nmasquerade_withdrawn_reason = "test: loopback"', 1)
    cell.write_text(text)
    r = subprocess.run([sys.executable, "-m", "workcell", "serve", str(cell), "--max-cycles", "3", "--log-dir",
                        str(tmp_path / "l")], cwd=live.ROOT, capture_output=True, text=True, timeout=60)
    assert r.returncode == 0, r.stderr
    header = _records(_log_of(tmp_path / "l"))[0]
    assert any("cam1" in g and "masquerade" in g for g in header["withdrawn_guarantees"])


def _limit_file_size(limit: int):
    def apply():
        resource.setrlimit(resource.RLIMIT_FSIZE, (limit, limit))
    return apply


def test_a_log_that_cannot_be_written_withholds_energy(tmp_path):
    """Serve-level rule (outside the proven kernel): the kernel still permits energy, the output does not."""
    hb = live.HeartbeatListener()
    cell = tmp_path / "cell.toml"
    cell.write_text(live.cell_text(hb.port))
    proc = subprocess.Popen([sys.executable, "-m", "workcell", "serve", str(cell), "--log-dir", str(tmp_path / "log")],
                            cwd=live.ROOT, stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                            preexec_fn=_limit_file_size(120_000))
    try:
        port = live._read_port(proc, proc.stderr, r"listening on udp://127\.0\.0\.1:(\d+)")
        cam, button = live.Camera(live.config_of(cell.read_text()), port), live.ResetButton(port)
        assert _run_until(hb, cam, lambda h: h["kernel_state"] == "INTERLOCK", 3)
        button.send(True)
        button.send(False)
        withheld = _run_until(hb, cam, lambda h: "LOG_UNAVAILABLE" in h["serve_reasons"], 30)
        assert withheld is not None, "the log never filled"
        assert withheld["energy"] is False and withheld["state"] in ("STOP", "INTERLOCK")
        # while withheld, no heartbeat has energy, even where the kernel says SAFE
        later = [h for h in hb.read(0.5)]
        assert later and all(not h["energy"] and "LOG_UNAVAILABLE" in h["serve_reasons"] for h in later)
    finally:
        live.stop(proc)
    log = _log_of(tmp_path / "log")
    assert log.stat().st_size <= 120_000
    head = json.loads(Path(str(log) + ".head").read_text())
    assert head["records"] >= 1


def test_sd_notify_ready_watchdog_stopping(tmp_path):
    """The service manager's protocol over a real AF_UNIX datagram socket the test binds."""
    notify = socket.socket(socket.AF_UNIX, socket.SOCK_DGRAM)
    path = str(tmp_path / "notify.sock")
    notify.bind(path)
    cell = tmp_path / "cell.toml"
    cell.write_text(live.cell_text(None))
    proc, _ = live.start_serve(cell, tmp_path / "log", env=live.env_with(NOTIFY_SOCKET=path, WATCHDOG_USEC="200000"))
    messages_seen = []
    notify.settimeout(0.2)
    deadline = time.monotonic() + 3
    while time.monotonic() < deadline:
        try:
            messages_seen.append(notify.recv(4096).decode())
        except socket.timeout:
            pass
    live.stop(proc)
    try:
        while True:
            messages_seen.append(notify.recv(4096).decode())
    except socket.timeout:
        pass
    assert messages_seen[0].startswith("READY=1")
    pets = [m for m in messages_seen if m == "WATCHDOG=1"]
    assert len(pets) >= 10                          # every 100 ms (half of WATCHDOG_USEC) for ~2-3 s
    assert messages_seen[-1] == "STOPPING=1"


def test_http_feed_is_read_only_and_follows_the_log(tmp_path):
    """``serve --http`` serves the live view (workcell.view): its latest frame is a decision serve logged, drawn by
    a shadow arbiter that stayed in step with serve's claims (the keys come from the cell, not the log); every
    request that is not a GET is refused and the page carries no key material."""
    import urllib.error
    import urllib.request
    cell = tmp_path / "cell.toml"
    cell.write_text(live.cell_text(None))
    port = live.free_tcp_port()
    proc, udp_port = live.start_serve(cell, tmp_path / "log", "--http", f"127.0.0.1:{port}")
    cam = live.Camera(live.config_of(cell.read_text()), udp_port)
    base = f"http://127.0.0.1:{port}"
    try:
        frame = {}
        deadline = time.monotonic() + 20
        while time.monotonic() < deadline and not (frame.get("sources") and frame["sources"][0]["accepted"] >= 5
                                                   and frame["drawing"]["objects"]):
            cam.send(3.9)                                  # a person in the warning zone (design7: 3.2 m / 4.5 m)
            try:
                with urllib.request.urlopen(f"{base}/api/state", timeout=2) as resp:
                    frame = json.loads(resp.read() or b"{}")
            except (urllib.error.URLError, ConnectionError):
                pass
            time.sleep(0.1)
        with urllib.request.urlopen(f"{base}/", timeout=2) as resp:
            page = resp.read().decode()
        for method in ("POST", "PUT", "DELETE"):
            with pytest.raises(urllib.error.HTTPError) as exc:
                urllib.request.urlopen(urllib.request.Request(f"{base}/api/state", data=b"x", method=method),
                                       timeout=2)
            assert exc.value.code == 405
    finally:
        live.stop(proc)
    assert 'id="banner"' in page and "static/app.js" in page
    assert frame.get("drawing"), "the view never showed a decision"
    drawing = frame["drawing"]
    assert drawing["geometry_ok"], drawing["geometry_problem"]        # the shadow arbiter followed serve's claims
    logged = {json.loads(r["decision"])["counter"]: json.loads(r["decision"])
              for r in _records(_log_of(tmp_path / "log")) if r["type"] == "decision"}
    shown = logged[drawing["decision"]["counter"]]
    assert (drawing["decision"]["state"], drawing["decision"]["now"]) == (shown["state"], shown["now"])
    assert [r["reason"] for r in drawing["decision"]["reasons"]] == [r["reason"] for r in shown["reasons"]]
    assert [o["id"] for o in drawing["objects"]] == ["cam1/p1"] and drawing["objects"][0]["zone"] == "warning"
    assert live.CAM_KEY not in json.dumps(frame)


def test_decide_on_claim_decides_right_after_an_accepted_claim_and_replays(tmp_path):
    hb = live.HeartbeatListener()
    cell = tmp_path / "cell.toml"
    cell.write_text(live.cell_text(hb.port, extra_serve='decide_on = "claim"\n'))
    proc, port = live.start_serve(cell, tmp_path / "log")
    try:
        cam = live.Camera(live.config_of(cell.read_text()), port)
        hb.read(0.5)
        for _ in range(10):
            cam.send()
            time.sleep(0.03)
        beats = hb.read(0.5)
    finally:
        live.stop(proc)
    triggers = [h["trigger"] for h in beats]
    assert triggers.count("claim") >= 8 and triggers.count("cycle") >= 10
    counters = [h["counter"] for h in beats]
    assert counters == sorted(counters) and len(set(counters)) == len(counters)
    log = _log_of(tmp_path / "log")
    assert _replay(log, cell).returncode == 0


def test_a_log_writer_that_falls_behind_withholds_energy(tmp_path):
    """The writer's file descriptor is turned into a pipe nobody reads (a hung disk, as the OS shows it): the
    writer blocks in write(2), the commit lag passes max_lag_ms and every output names LOG_BEHIND; the decide loop
    itself goes on. Serve-level rule, outside the proven kernel."""
    import os
    import threading
    from workcell.serve.config import load_cell
    from workcell.serve.loop import Serve
    hb = live.HeartbeatListener()
    text = live.cell_text(hb.port, extra_serve="[serve.log]\ncommit_ms = 50\nmax_lag_ms = 200\n")
    cfg, scfg = load_cell(text)
    srv = Serve(cfg, scfg, tmp_path / "log")
    r, w = os.pipe()
    os.dup2(w, srv.log._fd)             # the log's descriptor now leads into a pipe of 64 KiB that nobody reads
    os.close(w)
    loop = threading.Thread(target=srv.run, kwargs={"max_cycles": 120}, daemon=True)
    loop.start()
    behind = hb.until(lambda h: "LOG_BEHIND" in h["serve_reasons"], 8)
    assert behind is not None and behind["energy"] is False
    later = hb.read(0.3)
    assert later and all("LOG_BEHIND" in h["serve_reasons"] for h in later)     # still deciding, still withheld
    counters = [h["counter"] for h in later]
    assert counters == sorted(counters) and len(counters) >= 5
    drained = []

    def drain():
        while True:
            chunk = os.read(r, 1 << 16)
            if not chunk:
                return
            drained.append(len(chunk))
    threading.Thread(target=drain, daemon=True).start()
    loop.join(20)
    assert not loop.is_alive() and sum(drained) > 0


def test_the_head_published_in_the_heartbeat_catches_a_rechained_edit(running):
    """A witness keeps a log_head from the heartbeats; after an edit re-chained to the end and a rewritten head
    file, replay still passes with the head file, and fails against the witness's head (issue 15 part 3)."""
    import hashlib
    hb, cam = running["hb"], running["cam"]
    published = _run_until(hb, cam, lambda h: (h["log_head"] or {}).get("records", 0) >= 20, 10)
    assert published is not None
    witness = published["log_head"]
    live.stop(running["proc"])
    log = _log_of(running["tmp"] / "log")
    records = _records(log)
    n = next(i for i, r in enumerate(records) if r["type"] == "datagram" and 0 < i < witness["records"])
    records.insert(n, {"type": "note", "now": records[n]["now"], "text": "an inserted line"})
    prev, lines = "0" * 64, []
    for i, rec in enumerate(records):
        rec["i"], rec["prev"] = i, prev
        line = json.dumps(rec, sort_keys=True, separators=(",", ":"), ensure_ascii=True).encode()
        lines.append(line)
        prev = hashlib.sha256(line).hexdigest()
    log.write_bytes(b"\n".join(lines) + b"\n")
    Path(str(log) + ".head").write_text(json.dumps({"records": len(lines), "head": prev}))
    assert _replay(log, running["cell"]).returncode == 0          # the forger's own head file agrees
    r = _replay(log, running["cell"], "--head", witness["head"], "--records", str(witness["records"]))
    assert r.returncode == 1 and "re-chained" in r.stdout, r.stdout


def test_a_zero_rate_is_refused_never_unlimited(tmp_path):
    cell = tmp_path / "cell.toml"
    cell.write_text(live.cell_text(None, ingest="rate_hz = 0\n"))
    r = subprocess.run([sys.executable, "-m", "workcell", "serve", str(cell), "--log-dir", str(tmp_path / "l"),
                        "--max-cycles", "1"], cwd=live.ROOT, capture_output=True, text=True, timeout=60)
    assert r.returncode == 1 and "serve.ingest.rate_hz" in r.stderr and "0 never means unlimited" in r.stderr
