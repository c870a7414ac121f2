"""The audit log writer and replay's defect reports (docs/AUDIT_LOG.md; issue 15 part 3; issue 11 item 7):
rotation continues the chain, nothing is overwritten, hostile values never make the writer raise, replay names the
record and field of every defect without a traceback, a published head catches a re-chained edit, group commit
keeps the head file atomic, and a write failure is survived with the loss recorded as a gap."""
import hashlib
import json
import subprocess
import sys
import textwrap
from pathlib import Path

import pytest

from kernel import Arbiter, CellConfig
from tests.workcell.test_audit_replay import _write_run
from workcell.audit import AuditLog, AuditWriter, read_head, segments, verify_chain
from workcell.replay import replay

ROOT = Path(__file__).resolve().parents[2]


def _lines(log: Path) -> list[bytes]:
    return log.read_bytes().split(b"\n")[:-1]


def _rechain(log: Path, edit) -> None:
    """Apply ``edit(records)`` and recompute every prev hash and the head file: what a forger with write access
    to the log folder can do."""
    records = [json.loads(line) for line in _lines(log)]
    edit(records)
    prev, out = "0" * 64, []
    for i, rec in enumerate(records):
        rec["i"], rec["prev"] = i, prev
        line = json.dumps(rec, sort_keys=True, separators=(",", ":"), ensure_ascii=True).encode()
        out.append(line)
        prev = hashlib.sha256(line).hexdigest()
    log.write_bytes(b"\n".join(out) + b"\n")
    Path(str(log) + ".head").write_text(json.dumps({"records": len(out), "head": prev}))


def _cli_replay(log: Path, *extra: str) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, "-m", "workcell", "replay", str(log), *extra], cwd=ROOT,
                          capture_output=True, text=True, timeout=120)


@pytest.fixture()
def log(tmp_path):
    path = tmp_path / "run.audit.jsonl"
    _write_run(path)
    return path


@pytest.mark.parametrize("record_type, field", [("claim", "claim"), ("decision", "decision"),
                                                ("reset", "pressed"), ("header", "config"),
                                                ("decision", "now"), ("claim", "verdict")])
def test_rechained_log_with_a_missing_field_names_record_and_field(log, record_type, field):
    index = {}

    def drop(records):
        n = next(i for i, r in enumerate(records) if r["type"] == record_type)
        index["n"] = n
        del records[n][field]
    _rechain(log, drop)
    r = _cli_replay(log)
    assert r.returncode == 1
    assert f"record {index['n']} ({record_type})" in r.stdout and f"'{field}'" in r.stdout, r.stdout
    assert "Traceback" not in r.stdout + r.stderr


@pytest.mark.parametrize("mutate, words", [
    (lambda rs: rs[3].__setitem__("now", "soon"), "must be an integer"),
    (lambda rs: rs[5].__setitem__("type", "teleport"), "unknown record type"),
    (lambda rs: rs[0].__setitem__("config", [1, 2]), "must be an object"),
    (lambda rs: next(r for r in rs if r["type"] == "claim").__setitem__("claim", {"schema": None}), "differs"),
])
def test_rechained_log_with_a_wrong_field_is_a_message_never_a_traceback(log, mutate, words):
    _rechain(log, mutate)
    r = _cli_replay(log)
    assert r.returncode == 1 and words in r.stdout, r.stdout
    assert "Traceback" not in r.stdout + r.stderr


def test_a_published_head_catches_a_rechained_edit(log):
    published = read_head(log)                       # what a witness kept (serve publishes it in the heartbeat)
    notes = []

    def edit(records):
        n = next(i for i, r in enumerate(records) if r["type"] == "decision" and i > 10)
        records.insert(n, {"type": "note", "now": records[n]["now"], "text": "nothing happened here"})
        notes.append(n)
    _rechain(log, edit)
    assert replay(log).ok                              # with the rewritten head file the edit passes...
    result = replay(log, head=published)              # ...against the published head it does not
    assert not result.ok and "re-chained" in result.message
    r = _cli_replay(log, "--head", published["head"], "--records", str(published["records"]))
    assert r.returncode == 1 and "re-chained" in r.stdout


def test_rotation_continues_the_chain_and_replays(tmp_path):
    cfg = CellConfig.from_toml((ROOT / "workcell" / "cells" / "design7.toml").read_text())
    path = tmp_path / "rot.audit.jsonl"
    w = AuditLog(path, rotate_bytes=1 << 16, fsync=False)
    w.offer({"type": "header", "format": "safeconfirm.audit", "version": 2, "writer": "simulator",
             "config": cfg.raw, "config_hash": cfg.hash})
    arb = Arbiter(cfg)
    for k in range(2000):
        w.offer({"type": "decision", "now": k * 50_000_000, "decision": arb.decide(k * 50_000_000).canonical()})
    head = w.close()
    files = segments(path)
    assert len(files) >= 3 and all(f.stat().st_size <= 1 << 16 for f in files)
    assert head["records"] == 2001 + len(files) - 1            # one segment record per rotated file
    assert json.loads(_lines(files[1])[0])["type"] == "segment"
    assert verify_chain(path, head).ok
    result = replay(path)
    assert result.ok and result.decisions == 2000, result.message
    files[1].unlink()                                          # a missing middle file breaks the chain
    assert not replay(path).ok


def test_an_existing_log_is_never_overwritten(tmp_path, log):
    before = log.read_bytes()
    with pytest.raises(FileExistsError):
        AuditLog(log)
    with pytest.raises(FileExistsError):
        AuditWriter(log)
    assert log.read_bytes() == before


def test_run_into_an_existing_out_keeps_the_earlier_log(tmp_path):
    out = tmp_path / "out"
    for _ in range(2):
        r = subprocess.run([sys.executable, "-m", "workcell", "run", "fault_camera_silent", "--out", str(out),
                            "--no-plots"], cwd=ROOT, capture_output=True, text=True, timeout=300)
        assert r.returncode in (0, 1), r.stderr
    logs = sorted(p.name for p in out.glob("*.audit.jsonl"))
    assert len(logs) == 2, logs
    for name in logs:
        assert replay(out / name).ok


def test_hostile_values_never_make_the_writer_raise(tmp_path):
    path = tmp_path / "hostile.audit.jsonl"
    cfg = CellConfig.from_toml((ROOT / "workcell" / "cells" / "design7.toml").read_text())
    w = AuditWriter(path)
    w.header("hostile", cfg.raw, cfg.hash)
    arb = Arbiter(cfg)
    deep: list = []
    for _ in range(3000):
        deep = [deep]
    hostile = [{"seq": 10 ** 5000}, {"t_ns": float("nan")}, {"x": float("inf")}, {1: "int key"}, deep,
               {"s": "\ud800"}]
    for k, claim in enumerate(hostile):
        w.claim(k, claim, arb.submit(claim, k).to_json())
    w.decision(10, arb.decide(10).canonical())
    w.close()
    assert verify_chain(path, read_head(path)).ok
    records = [json.loads(line) for line in _lines(path)]
    assert sum("unencodable" in r for r in records) >= 4
    result = replay(path)
    assert not result.ok and "could not be written as JSON" in result.message and "record 1 (claim)" in result.message


def test_keys_are_fingerprints_in_simulator_logs_and_replay_finds_the_scenarios_cell(tmp_path):
    out = tmp_path / "out"
    r = subprocess.run([sys.executable, "-m", "workcell", "run", "s001_1a_trolley_exception", "--out", str(out), "--no-plots"],
                       cwd=ROOT, capture_output=True, text=True, timeout=600)
    logs = list(out.glob("*.audit.jsonl"))
    if not logs:
        pytest.fail(f"scenario s001_1a_trolley_exception did not run: {r.stderr[-300:]}")
    text = logs[0].read_text()
    assert "key_hex" not in text and "key_sha256" in text
    cell = (ROOT / "workcell" / "cells" / "seed001.toml").read_text()
    for line in cell.splitlines():
        if line.startswith("key_hex"):
            assert line.split('"')[1] not in text
    result = replay(logs[0])
    assert result.ok, result.message


def test_write_failure_is_survived_and_recorded_as_a_gap(tmp_path):
    """A real write error (a file-size limit, as a full disk would give), raised again while the writer runs:
    records the disk refused are kept and written in order, what did not fit is one gap record."""
    script = textwrap.dedent(f"""
        import resource, signal, sys, time
        sys.path.insert(0, {str(ROOT)!r})
        signal.signal(signal.SIGXFSZ, signal.SIG_IGN)
        from workcell.audit import AuditLog
        soft, hard = resource.getrlimit(resource.RLIMIT_FSIZE)
        resource.setrlimit(resource.RLIMIT_FSIZE, (20_000, hard))
        log = AuditLog({str(tmp_path / 'f.audit.jsonl')!r}, threaded=True, commit_ns=20_000_000, queue_records=1000)
        log.offer({{"type": "header", "format": "safeconfirm.audit", "version": 2, "writer": "test",
                   "config": {{}}, "config_hash": ""}})
        failed_seen = False
        for k in range(4000):
            log.offer({{"type": "note", "now": k, "text": "x" * 40}})
            if k % 50 == 0:
                time.sleep(0.01)
            if not log.status.ok:
                failed_seen = True
        resource.setrlimit(resource.RLIMIT_FSIZE, (hard, hard))
        for k in range(4000, 4010):
            log.offer({{"type": "note", "now": k, "text": "after"}})
            time.sleep(0.03)
        deadline = time.monotonic() + 10
        while not log.status.ok and time.monotonic() < deadline:
            log.offer({{"type": "note", "now": 5000, "text": "nudge"}})
            time.sleep(0.05)
        ok = log.status.ok
        log.close()
        print(failed_seen, ok, log.status.dropped)
    """)
    r = subprocess.run([sys.executable, "-c", script], capture_output=True, text=True, timeout=120)
    failed_seen, ok, dropped = r.stdout.split()
    assert failed_seen == "True" and ok == "True", r.stdout + r.stderr
    path = tmp_path / "f.audit.jsonl"
    chain = verify_chain(path, read_head(path))
    assert chain.ok, chain.problem
    gaps = [rec for rec in chain.records if rec["type"] == "gap"]
    assert gaps and sum(g["lost"] for g in gaps) == int(dropped) > 0
    nows = [rec["now"] for rec in chain.records if rec["type"] == "note"]
    assert nows == sorted(nows) and nows[-1] in (4009, 5000)      # in order, nothing reordered
    assert sum(g["lost"] for g in gaps) + len(nows) >= 4010


def test_group_commit_updates_the_head_atomically_within_the_bound(tmp_path):
    import time
    path = tmp_path / "g.audit.jsonl"
    log = AuditLog(path, threaded=True, commit_ns=50_000_000)
    log.offer({"type": "header", "format": "safeconfirm.audit", "version": 2, "writer": "test", "config": {},
               "config_hash": ""})
    for k in range(100):
        log.offer({"type": "note", "now": k, "text": "n"})
    deadline = time.monotonic() + 5
    while time.monotonic() < deadline and (read_head(path) or {}).get("records") != 101:
        time.sleep(0.01)
    head = read_head(path)
    assert head["records"] == 101 and verify_chain(path, head).ok
    assert not Path(str(path) + ".head.tmp").exists()
    log.close()


def test_a_version_1_log_with_keys_still_replays_and_is_flagged(tmp_path):
    """Logs written before keys were fingerprinted (version 1: the header holds key_hex) replay, with a warning."""
    cfg = CellConfig.from_toml((ROOT / "workcell" / "cells" / "seed001.toml").read_text())
    assert '"key_hex"' in json.dumps(cfg.raw)
    arb = Arbiter(cfg)
    records = [{"type": "header", "format": "safeconfirm.audit", "version": 1, "scenario": "old",
                "config": cfg.raw, "config_hash": cfg.hash}]
    for k in range(5):
        records.append({"type": "decision", "now": k * 50_000_000, "decision": arb.decide(k * 50_000_000).canonical()})
    path = tmp_path / "v1.audit.jsonl"
    path.write_bytes(b"")
    _rechain(path, lambda rs: rs.extend(records))
    result = replay(path)
    assert result.ok and result.decisions == 5 and "treat those keys as disclosed" in result.message
