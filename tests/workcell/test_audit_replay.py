"""Audit log: hash chain, tamper detection (edit, deletion, truncation against the head) and byte-identical replay
under two PYTHONHASHSEED values. The runs use the DESIGN §7 cell driven by a fake camera (no rendering: fast)."""
import json
import os
import subprocess
import sys
from pathlib import Path

import pytest

from kernel import Arbiter, CellConfig
from kernel import wire
from models.grid import format_mask
from workcell.audit import AuditWriter, read_head, verify_chain
from workcell.replay import replay

ROOT = Path(__file__).resolve().parents[2]
MS = 1_000_000


def _write_run(path: Path) -> dict:
    cfg = CellConfig.from_toml((ROOT / "workcell" / "cells" / "design7.toml").read_text())
    arb = Arbiter(cfg)
    w = AuditWriter(path)
    w.header("design7-timeline", cfg.raw, cfg.hash)
    seq = 0
    for now_ms in range(0, 3001, 10):
        if now_ms % 100 == 20:
            seq += 1
            t = now_ms - 20
            objs = [wire.object_entry("p1", [[3.0, -0.2], [3.4, -0.2], [3.4, 0.2]], "human")] \
                if 2000 <= t < 2500 else []
            claim = wire.seal(wire.objects_claim("cam1", 0, seq, t * MS, format_mask(cfg.grid.full_mask), objs),
                              "crc32")
            w.claim(now_ms * MS, claim, arb.submit(claim, now_ms * MS).to_json())
        if now_ms in (300, 400):
            arb.set_reset_input(now_ms == 300, now_ms * MS)
            w.reset(now_ms * MS, now_ms == 300)
        if now_ms % 50 == 0:
            w.decision(now_ms * MS, arb.decide(now_ms * MS).canonical())
    return w.close()


@pytest.fixture()
def log(tmp_path):
    path = tmp_path / "run.audit.jsonl"
    _write_run(path)
    return path


def test_intact_log_replays(log):
    head = read_head(log)
    assert verify_chain(log, head).ok
    result = replay(log)
    assert result.ok, result.message
    assert result.decisions == 61 and result.claims == 30


def _lines(log):
    return log.read_bytes().split(b"\n")[:-1]


def _store(log, lines):
    log.write_bytes(b"\n".join(lines) + b"\n")


def test_edited_record_detected(log):
    lines = _lines(log)
    rec = json.loads(lines[5])
    rec["now"] += 1
    lines[5] = json.dumps(rec, sort_keys=True, separators=(",", ":")).encode()
    _store(log, lines)
    result = replay(log)
    assert not result.ok and result.record_index == 6     # record 6's prev no longer matches record 5


def test_edited_decision_with_fixed_chain_detected_by_replay(tmp_path, log):
    """Re-chaining after an edit (an attacker without the exported head) still fails: head and replay differ."""
    lines = _lines(log)
    idx = next(i for i, line in enumerate(lines) if json.loads(line)["type"] == "decision" and i > 40)
    rec = json.loads(lines[idx])
    rec["decision"] = rec["decision"].replace('"state":"STOP"', '"state":"SAFE"').replace(
        '"state":"INTERLOCK"', '"state":"SAFE"')
    lines[idx] = json.dumps(rec, sort_keys=True, separators=(",", ":")).encode()
    import hashlib
    for j in range(idx + 1, len(lines)):
        r = json.loads(lines[j])
        r["prev"] = hashlib.sha256(lines[j - 1]).hexdigest()
        lines[j] = json.dumps(r, sort_keys=True, separators=(",", ":")).encode()
    _store(log, lines)
    assert not replay(log).ok                       # the exported head no longer matches
    result = replay(log, head={"records": len(lines), "head": hashlib.sha256(lines[-1]).hexdigest()})
    assert not result.ok and result.record_index == idx


def test_deleted_record_detected(log):
    lines = _lines(log)
    del lines[10]
    _store(log, lines)
    result = replay(log)
    assert not result.ok and result.record_index == 10


def test_truncation_detected_against_head(log):
    lines = _lines(log)
    _store(log, lines[:-3])
    assert verify_chain(log).ok                     # the chain alone cannot see a cut-off end...
    result = replay(log)                             # ...the exported head can
    assert not result.ok and "truncated" in result.message


def test_half_written_last_record_detected(log):
    data = log.read_bytes()
    log.write_bytes(data[:-20])
    assert not replay(log).ok


@pytest.mark.parametrize("seeds", [("0", "12345")])
def test_replay_byte_identical_under_two_hash_seeds(log, seeds):
    outputs = []
    for seed in seeds:
        env = dict(os.environ, PYTHONHASHSEED=seed, PYTHONPATH=str(ROOT))
        proc = subprocess.run([sys.executable, "-m", "workcell", "replay", str(log)], cwd=ROOT, env=env,
                              capture_output=True, text=True, timeout=120)
        assert proc.returncode == 0, proc.stdout + proc.stderr
        outputs.append(proc.stdout)
    assert outputs[0] == outputs[1] and outputs[0].startswith("OK ")
