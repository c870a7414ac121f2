"""The reference watchdog: a forged, unsealed, replayed, foreign, stale or energy-off heartbeat never keeps it
energised; kill -9 of serve drops its output within valid_for_ms + one cycle; SIGTERM's last output drops it at once.
The heartbeats are sealed here with the key (the oracle is the format in docs/SERVE.md, not serve's code)."""
import hashlib
import hmac
import json
import signal
import socket
import time
from pathlib import Path

import pytest

from tests.workcell import live
from workcell.watchdog import Watchdog

KEY = bytes.fromhex(live.HB_KEY)
HASH = "ab" * 32
MS = 1_000_000


def sealed(key=KEY, **fields) -> bytes:
    body = {"schema": "safeconfirm.heartbeat", "version": 1, "boot_id": "b1", "counter": 1, "decision_counter": 1,
            "trigger": "cycle", "state": "SAFE", "speed": 1.0, "energy": True, "valid_for_ms": 40,
            "reasons": ["CLEAR"], "serve_reasons": [], "exceptions": [], "config_hash": HASH,
            "log_head": {"records": 0, "head": None}, "stats": {}}
    body.update(fields)
    text = json.dumps(body, sort_keys=True, separators=(",", ":")).encode()
    body["hmac"] = hmac.new(key, text, hashlib.sha256).hexdigest()
    return json.dumps(body, sort_keys=True, separators=(",", ":")).encode()


def test_genuine_heartbeat_energises_for_valid_for_ms_from_arrival_only():
    dog = Watchdog(KEY, HASH)
    assert dog.receive(sealed(counter=1), 1000 * MS) == ""
    assert dog.energised(1000 * MS) and dog.energised(1039 * MS)
    assert not dog.energised(1040 * MS)                          # stale: younger than valid_for_ms, no more


@pytest.mark.parametrize("raw, reason", [
    (sealed(key=b"\x01" * 32), "HMAC_MISMATCH"),                                           # forged
    (json.dumps({k: v for k, v in json.loads(sealed()).items() if k != "hmac"}).encode(), "HMAC_MISMATCH"),
    (sealed(config_hash="cd" * 32), "CONFIG_HASH_MISMATCH"),                               # another cell
    (sealed(valid_for_ms=-5), "BOUNDS"),
    (sealed(energy="yes"), "BOUNDS"),
    (b"\x00garbage", "NOT_JSON"),
    (b"{" * 10_000, "TOO_LARGE"),
])
def test_forged_unsealed_foreign_or_malformed_heartbeats_never_energise(raw, reason):
    dog = Watchdog(KEY, HASH)
    assert dog.receive(raw, 0).startswith(reason)
    assert not dog.energised(0)


def test_replayed_or_reordered_heartbeat_does_not_extend_energy():
    dog = Watchdog(KEY, HASH)
    first, second = sealed(counter=7), sealed(counter=8)
    assert dog.receive(first, 0) == "" and dog.receive(second, 10 * MS) == ""
    assert dog.receive(second, 45 * MS) == "COUNTER_NOT_ADVANCING"     # replayed
    assert dog.receive(first, 46 * MS) == "COUNTER_NOT_ADVANCING"      # reordered
    assert not dog.energised(50 * MS)                                 # energy ran out at 10 + 40 ms


def test_an_old_boot_never_starts_over():
    dog = Watchdog(KEY, HASH)
    old = [sealed(boot_id="old", counter=c) for c in (1, 2, 3)]
    for k, raw in enumerate(old):
        assert dog.receive(raw, k * MS) == ""
    assert dog.receive(sealed(boot_id="new", counter=1), 10 * MS) == ""      # serve restarted
    assert all(dog.receive(raw, 20 * MS) == "COUNTER_NOT_ADVANCING" for raw in old)


def test_a_valid_heartbeat_without_energy_drops_it_at_once():
    dog = Watchdog(KEY, HASH)
    dog.receive(sealed(counter=1), 0)
    assert dog.receive(sealed(counter=2, energy=False, valid_for_ms=0, state="STOP"), 5 * MS) == ""
    assert not dog.energised(5 * MS)


def test_valid_for_ms_is_capped_by_the_watchdog():
    dog = Watchdog(KEY, HASH, max_valid_ms=30)
    dog.receive(sealed(valid_for_ms=100_000), 0)
    assert dog.energised(29 * MS) and not dog.energised(30 * MS)


# --- the process, against a real serve ------------------------------------------------------------------------------
def _transitions(path: Path) -> list[dict]:
    if not path.exists():
        return []
    return [json.loads(line) for line in path.read_text().splitlines() if line.strip()]


def _energise(tmp_path):
    key_file = live.write_key(tmp_path / "heartbeat.key")
    cfg_hash = live.config_of(live.cell_text(1)).hash
    out = tmp_path / "watchdog.jsonl"
    dog, dog_port = live.start_watchdog(cfg_hash, key_file, "--out", str(out))
    cell = tmp_path / "cell.toml"
    cell.write_text(live.cell_text(dog_port))
    serve, port = live.start_serve(cell, tmp_path / "log")
    cam, button = live.Camera(live.config_of(cell.read_text()), port), live.ResetButton(port)
    start = time.monotonic()
    next_press = start + 1.0
    while time.monotonic() < start + 30:
        cam.send()
        time.sleep(0.05)
        if time.monotonic() >= next_press:          # pressed again if a busy host made the first press too early
            button.send(True)
            button.send(False)
            next_press += 3.0
        if any(t["energy"] for t in _transitions(out)):
            break
    assert any(t["energy"] for t in _transitions(out)), "the watchdog never energised"
    return dog, serve, cam, out, cell


def test_kill_9_of_serve_drops_the_watchdog_within_valid_for_ms_plus_one_cycle(tmp_path):
    dog, serve, cam, out, cell = _energise(tmp_path)
    try:
        for _ in range(5):
            cam.send()
            time.sleep(0.02)
        killed_at = time.monotonic_ns()                  # CLOCK_MONOTONIC, the watchdog's clock too
        serve.send_signal(signal.SIGKILL)
        serve.wait(10)
        time.sleep(0.5)
        off = [t for t in _transitions(out) if not t["energy"] and t["t_ns"] > killed_at - 100 * MS]
        assert off, _transitions(out)
        cfg = live.config_of(cell.read_text())
        bound = cfg.timing.max_cycle_ns + cfg.timing.cycle_ns        # valid_for_ms <= max_cycle, plus one cycle
        assert off[0]["t_ns"] - killed_at <= bound, (off[0]["t_ns"] - killed_at) / MS
        assert off[0]["why"] == "expired"
    finally:
        live.stop(dog)
    # the committed prefix replays; the log ends without a shutdown record
    import glob
    import subprocess
    import sys
    log = glob.glob(str(tmp_path / "log" / "serve-*.audit.jsonl"))[0]
    r = subprocess.run([sys.executable, "-m", "workcell", "replay", log, "--cell", str(cell)], cwd=live.ROOT,
                       capture_output=True, text=True, timeout=120)
    assert r.returncode == 0, r.stdout + r.stderr
    assert "no shutdown record" in r.stdout


def test_sigterm_drops_the_watchdog_with_serves_last_output(tmp_path):
    dog, serve, cam, out, cell = _energise(tmp_path)
    try:
        cam.send()
        stopped_at = time.monotonic_ns()
        live.stop(serve)
        time.sleep(0.3)
        off = [t for t in _transitions(out) if not t["energy"] and t["t_ns"] > stopped_at]
        assert off and off[0]["why"].startswith("heartbeat says no energy"), _transitions(out)
        assert "SHUTDOWN" in off[0]["why"]
    finally:
        live.stop(dog)


def test_watchdog_process_refuses_forged_heartbeats_over_udp(tmp_path):
    key_file = live.write_key(tmp_path / "heartbeat.key")
    out = tmp_path / "watchdog.jsonl"
    dog, port = live.start_watchdog(HASH, key_file, "--out", str(out))
    try:
        s = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        for c in range(1, 30):
            s.sendto(sealed(key=b"\x02" * 32, counter=c), ("127.0.0.1", port))     # forged
            s.sendto(sealed(counter=1), ("127.0.0.1", port)) if c == 1 else None    # one genuine, then replays
            if c > 1:
                s.sendto(sealed(counter=1), ("127.0.0.1", port))
            time.sleep(0.02)
        time.sleep(0.2)
    finally:
        text, _ = live.stop(dog)
    transitions = _transitions(out)
    on = [t for t in transitions if t["energy"]]
    assert len(on) == 1                                   # the one genuine heartbeat, 40 ms of energy
    off_after = [t for t in transitions if not t["energy"] and t["t_ns"] > on[0]["t_ns"]]
    # the replays (for 0.6 s after it) never extended it: off 40 ms after the genuine one, plus the watchdog's own
    # wake-up on a busy host (the tight bound, valid_for_ms + one cycle, is the kill -9 test's)
    assert off_after and off_after[0]["t_ns"] - on[0]["t_ns"] <= 100 * MS
