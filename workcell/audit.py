"""The append-only, hash-chained audit log (docs/AUDIT_LOG.md).

One JSON object per line. Every record carries ``i`` (its index, from 0) and ``prev`` (the SHA-256, hex, of the
previous record's line bytes, without the newline; 64 zeros for the header). Each record is written and flushed
on its own, so a crash loses at most the record being written. The writer's *head* is the SHA-256 of the last
line and the record count; ``close()`` writes it beside the log (``LOG.head``) and the run prints it, so a
truncated log (records cut off the end, which the chain alone cannot show) is detected against it.

Record types: ``header`` (format, version, scenario, the configuration as parsed JSON and its hash),
``claim`` (``now``, the claim as submitted, the kernel's verdict), ``reset`` (``now``, ``pressed``),
``decision`` (``now``, the decision's canonical JSON text, byte for byte), ``note`` (informational: faults the
simulator injects, never read by replay for a decision).
"""
from __future__ import annotations

import hashlib
import json
import os
from dataclasses import dataclass
from pathlib import Path

FORMAT = "safeconfirm.audit"
VERSION = 1
GENESIS = "0" * 64


def line_hash(line: bytes) -> str:
    return hashlib.sha256(line).hexdigest()


def _dumps(record: dict) -> bytes:
    return json.dumps(record, sort_keys=True, separators=(",", ":"), ensure_ascii=True, allow_nan=False).encode()


class AuditWriter:
    def __init__(self, path: Path, fsync: bool = False):
        self.path = Path(path)
        self.path.parent.mkdir(parents=True, exist_ok=True)
        self._f = open(self.path, "xb")          # append-only: never overwrite an existing log
        self._prev = GENESIS
        self._count = 0
        self._fsync = fsync

    def _write(self, record: dict) -> None:
        record = {"i": self._count, "prev": self._prev, **record}
        line = _dumps(record)
        self._f.write(line + b"\n")
        self._f.flush()
        if self._fsync:
            os.fsync(self._f.fileno())
        self._prev = line_hash(line)
        self._count += 1

    def header(self, scenario: str, config: dict, config_hash: str, extra: dict | None = None) -> None:
        self._write({"type": "header", "format": FORMAT, "version": VERSION, "scenario": scenario,
                     "config": config, "config_hash": config_hash, **(extra or {})})

    def claim(self, now: int, claim, verdict: dict) -> None:
        self._write({"type": "claim", "now": now, "claim": claim, "verdict": verdict})

    def reset(self, now: int, pressed: bool) -> None:
        self._write({"type": "reset", "now": now, "pressed": bool(pressed)})

    def decision(self, now: int, canonical: str) -> None:
        self._write({"type": "decision", "now": now, "decision": canonical})

    def note(self, now: int, text: str) -> None:
        self._write({"type": "note", "now": now, "text": text})

    @property
    def head(self) -> dict:
        return {"records": self._count, "head": self._prev}

    def close(self) -> dict:
        self._f.close()
        head = self.head
        head_path(self.path).write_text(json.dumps(head, sort_keys=True) + "\n")
        return head


def head_path(log: Path) -> Path:
    return Path(str(log) + ".head")


@dataclass
class ChainResult:
    ok: bool
    records: list[dict]
    count: int
    head: str
    problem: str = ""
    record_index: int | None = None       # the first record (line number from 0) that breaks the chain


def verify_chain(log: Path, expected_head: dict | None = None) -> ChainResult:
    """Check every record's index and ``prev`` link; with ``expected_head``, also the count and the last hash."""
    prev, records = GENESIS, []
    with open(log, "rb") as f:
        data = f.read()
    lines = data.split(b"\n")
    if lines and lines[-1] == b"":
        lines.pop()
    elif lines:
        return ChainResult(False, records, len(records), prev, "the last record is incomplete (no newline): "
                           "the run was interrupted while writing it", len(lines) - 1)
    for n, line in enumerate(lines):
        try:
            record = json.loads(line)
        except ValueError:
            return ChainResult(False, records, n, prev, f"record {n} is not valid JSON", n)
        if not isinstance(record, dict) or record.get("i") != n:
            return ChainResult(False, records, n, prev, f"record {n} has index {record.get('i') if isinstance(record, dict) else None!r}: a record was deleted or inserted", n)
        if record.get("prev") != prev:
            return ChainResult(False, records, n, prev, f"record {n}'s prev hash does not match record {n - 1}: "
                               "a record was edited, deleted or inserted", n)
        if n == 0 and (record.get("type") != "header" or record.get("format") != FORMAT):
            return ChainResult(False, records, n, prev, "record 0 is not a safeconfirm audit header", 0)
        prev = line_hash(line)
        records.append(record)
    if not records:
        return ChainResult(False, records, 0, prev, "the log is empty", 0)
    if expected_head is not None:
        if expected_head.get("records") != len(records) or expected_head.get("head") != prev:
            return ChainResult(False, records, len(records), prev,
                               f"the log ends at record {len(records) - 1} with head {prev[:16]}..., but the run "
                               f"exported {expected_head.get('records')} records with head "
                               f"{str(expected_head.get('head'))[:16]}...: the log was truncated or extended",
                               len(records))
    return ChainResult(True, records, len(records), prev)


def read_head(log: Path) -> dict | None:
    p = head_path(log)
    if not p.exists():
        return None
    return json.loads(p.read_text())
