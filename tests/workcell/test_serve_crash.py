"""kill -9 of serve at random moments (issue 15 part 3): each time the committed prefix replays byte for byte, no
record is corrupted, the head file never claims more than the log holds, the log says it ended abruptly, and the
watchdog drops energy within valid_for_ms + one cycle of the kill. 2 moments in `make test`; `make crash-live` runs
20 (SERVE_CRASH_RUNS)."""
import glob
import json
import os
import random
import signal
import subprocess
import sys
import time
from pathlib import Path

from tests.workcell import live
from workcell.audit import read_head, verify_chain

MS = 1_000_000
RUNS = int(os.environ.get("SERVE_CRASH_RUNS", "2"))


def _transitions(path: Path) -> list[dict]:
    return [json.loads(line) for line in path.read_text().splitlines() if line.strip()] if path.exists() else []


def test_kill_9_at_random_moments(tmp_path):
    rng = random.Random(20261217)
    key_file = live.write_key(tmp_path / "hb.key")
    out = tmp_path / "watchdog.jsonl"
    cfg_hash = live.config_of(live.cell_text(1)).hash
    dog, dog_port = live.start_watchdog(cfg_hash, key_file, "--out", str(out))
    cell = tmp_path / "cell.toml"
    cell.write_text(live.cell_text(dog_port))
    cfg = live.config_of(cell.read_text())
    bound = cfg.timing.max_cycle_ns + cfg.timing.cycle_ns
    try:
        for run in range(RUNS):
            log_dir = tmp_path / f"log{run}"
            serve, port = live.start_serve(cell, log_dir)
            cam, button = live.Camera(cfg, port), live.ResetButton(port, epoch=run + 1)
            moment = rng.uniform(0.3, 3.0)                 # before, during and after the hold that leads to SAFE
            start = time.monotonic()
            pressed = False
            while time.monotonic() - start < moment:
                cam.send()
                if not pressed and time.monotonic() - start > 0.2:
                    button.send(True)
                    button.send(False)
                    pressed = True
                time.sleep(0.02)
            killed_at = time.monotonic_ns()
            serve.send_signal(signal.SIGKILL)
            serve.communicate(timeout=10)
            time.sleep(0.3)
            # the watchdog: if it was energised at the kill, it dropped within the bound
            trans = [t for t in _transitions(out) if t["t_ns"] <= killed_at + 2_000 * MS]
            before = [t for t in trans if t["t_ns"] <= killed_at]
            if before and before[-1]["energy"]:
                off = [t for t in trans if t["t_ns"] > killed_at and not t["energy"]]
                assert off and off[0]["t_ns"] - killed_at <= bound, (run, moment, trans[-3:])
            # the log: intact chain up to what was written, the head never beyond it, the prefix replays
            log = Path(glob.glob(str(log_dir / "serve-*.audit.jsonl"))[0])
            head = read_head(log)
            if head is None:                               # killed before the first commit
                assert verify_chain(log).ok or log.stat().st_size == 0
                continue
            chain = verify_chain(log, head)
            assert chain.ok, (run, moment, chain.problem)
            assert chain.count >= head["records"]
            r = subprocess.run([sys.executable, "-m", "workcell", "replay", str(log), "--cell", str(cell)],
                               cwd=live.ROOT, capture_output=True, text=True, timeout=120)
            assert r.returncode == 0 and "no shutdown record" in r.stdout, (run, moment, r.stdout, r.stderr)
            # the head file detects a missing tail: cut the last committed record off and replay fails
            if head["records"] < 2:
                continue
            lines = log.read_bytes().split(b"\n")[:-1]
            log.write_bytes(b"\n".join(lines[:head["records"] - 1]) + b"\n")
            r = subprocess.run([sys.executable, "-m", "workcell", "replay", str(log), "--cell", str(cell)],
                               cwd=live.ROOT, capture_output=True, text=True, timeout=120)
            assert r.returncode == 1 and "truncated" in r.stdout
    finally:
        live.stop(dog)
