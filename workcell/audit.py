"""The append-only, hash-chained audit log (docs/AUDIT_LOG.md).

One JSON object per line. Every record carries ``i`` (its index from 0, continued across rotated files) and ``prev``
(the SHA-256, hex, of the previous record's line bytes without the newline; 64 zeros for the header). Records are
written in groups and committed with ``fsync``; after each commit the *head file* (``LOG.head``: the committed
record count and the SHA-256 of the last committed line) is rewritten atomically (temporary file, fsync, rename), so
a crash loses at most the uncommitted window and a truncated log (records cut off the end, which the chain alone
cannot show) is detected against it. Files rotate by size (``LOG``, ``LOG.1``, ``LOG.2``, ...; the chain continues);
nothing is overwritten or deleted: the writer only ever creates new files.

Two ways to write: ``AuditLog(path, threaded=True)`` hands every record to a writer thread through a bounded queue
(``offer`` never blocks; the live arbiter uses it), ``threaded=False`` writes in the caller (the simulator).
A record that cannot be encoded as strict JSON (a NaN, a 5,000-digit integer, a non-string key) is stored as the
base64 of its best-effort text in ``unencodable``, never raised: hostile input must not stop the log.
"""
from __future__ import annotations

import base64
import hashlib
import json
import os
import queue
import threading
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Callable

FORMAT = "safeconfirm.audit"
VERSION = 2
GENESIS = "0" * 64
ENC_LIMIT = 1 << 20          # a record's text above this is cut (claims are bounded far below)


def line_hash(line: bytes) -> str:
    return hashlib.sha256(line).hexdigest()


def dumps(record: dict) -> bytes:
    return json.dumps(record, sort_keys=True, separators=(",", ":"), ensure_ascii=True, allow_nan=False).encode()


def encode_record(record: dict) -> bytes:
    """Strict canonical JSON; a value that strict JSON cannot carry is kept as base64 text of its repr."""
    try:
        return dumps(record)
    except (ValueError, TypeError, RecursionError, OverflowError):
        safe = {}
        for k, v in record.items():
            try:
                dumps({"v": v})
                safe[k] = v
            except (ValueError, TypeError, RecursionError, OverflowError):
                safe.setdefault("unencodable", {})[str(k)] = base64.b64encode(_repr(v)).decode()
        return dumps(safe)


def _repr(value: Any) -> bytes:
    try:
        text = json.dumps(value, allow_nan=True, default=repr)
    except (ValueError, TypeError, RecursionError, OverflowError):
        try:
            text = repr(value)
        except (ValueError, RecursionError):
            text = f"<{type(value).__name__} that cannot be shown>"
    return text.encode("utf-8", "replace")[:ENC_LIMIT]


def head_path(log: Path) -> Path:
    return Path(str(log) + ".head")


def segment_path(log: Path, n: int) -> Path:
    return Path(log) if n == 0 else Path(f"{log}.{n}")


def segments(log: Path) -> list[Path]:
    """The files of one log in order: LOG, LOG.1, LOG.2, ... while they exist."""
    out, n = [], 0
    while segment_path(log, n).exists():
        out.append(segment_path(log, n))
        n += 1
    return out


def fresh_path(path: Path) -> Path:
    """``path`` if neither it nor its head exists, else the first free ``stem-2``, ``stem-3``, ... beside it:
    an existing log is never overwritten or deleted."""
    path = Path(path)
    candidate, n = path, 1
    while candidate.exists() or head_path(candidate).exists() or segment_path(candidate, 1).exists():
        n += 1
        name = path.name
        base, dot, ext = name.partition(".")
        candidate = path.with_name(f"{base}-{n}{dot}{ext}")
    return candidate


def _write_atomically(path: Path, data: bytes) -> None:
    tmp = path.with_name(path.name + ".tmp")
    fd = os.open(tmp, os.O_WRONLY | os.O_CREAT | os.O_TRUNC, 0o644)
    try:
        os.write(fd, data)
        os.fsync(fd)
    finally:
        os.close(fd)
    os.replace(tmp, path)
    dfd = os.open(path.parent, os.O_RDONLY)
    try:
        os.fsync(dfd)
    finally:
        os.close(dfd)


@dataclass
class LogStatus:
    """What the decide loop reads (single attribute reads, no lock): is the log keeping up?"""

    ok: bool = True
    error: str = ""
    committed: int = 0             # records durable (fsynced), head file updated
    committed_head: str = GENESIS
    dropped: int = 0               # records lost because the queue was full or the disk refused them
    commits: int = 0
    commit_s_max: float = 0.0
    extra: dict = field(default_factory=dict)


class AuditLog:
    def __init__(self, path: Path, *, commit_ns: int = 100_000_000, rotate_bytes: int = 64 << 20,
                 queue_records: int = 200_000, threaded: bool = False, fsync: bool = True,
                 feed: Callable[[dict], Any] | None = None, clock: Callable[[], int] = time.monotonic_ns):
        self.path = Path(path)
        self.path.parent.mkdir(parents=True, exist_ok=True)
        if self.path.exists() or head_path(self.path).exists():
            raise FileExistsError(f"{self.path}: an audit log is never overwritten")
        self._segment = 0
        self._fd = os.open(self.path, os.O_WRONLY | os.O_CREAT | os.O_EXCL | os.O_APPEND, 0o644)
        self._size = 0                     # bytes of the current segment known to be written whole
        self._prev = GENESIS
        self._count = 0
        self._commit_ns = commit_ns
        self._rotate_bytes = rotate_bytes
        self._fsync = fsync
        self._feed = feed
        self._clock = clock
        self.status = LogStatus()
        self._lost: list[int] = []          # [count, first_now, last_now] of records lost since the last write
        self._pending: list[dict] = []      # records the disk refused, kept for the retry (bounded)
        self._pending_max = queue_records
        self.offered = 0                    # records handed to offer() (decide thread)
        self._qlost_count = self._qlost_written = 0
        self._qlost_first = self._qlost_last = None
        self._threaded = threaded
        self._closed = False
        if threaded:
            self._queue: queue.Queue = queue.Queue(maxsize=queue_records)
            self._stop = threading.Event()
            self._thread = threading.Thread(target=self._run, name="audit-writer", daemon=True)
            self._thread.start()

    # --- the producer side ---------------------------------------------------------------------------------------
    def offer(self, record: dict) -> bool:
        """Hand a record to the log. Never blocks; False when the record was lost (queue full): the loss is
        counted and written as a ``gap`` record when the writer catches up."""
        self.offered += 1
        if not self._threaded:
            self._append(record)
            return True
        try:
            self._queue.put_nowait(record)
            return True
        except queue.Full:
            # counted on the producer's side only (no lock shared with the writer thread); the writer turns the
            # difference into a gap record when it catches up
            now = record.get("now") if isinstance(record.get("now"), int) else None
            if self._qlost_count == self._qlost_written:
                self._qlost_first = now
            self._qlost_last = now
            self._qlost_count += 1
            return False

    def _note_lost(self, record: dict) -> None:
        now = record.get("now") if isinstance(record.get("now"), int) else None
        if not self._lost:
            self._lost = [0, now, now]
        self._lost[0] += 1
        self._lost[2] = now
        self.status.dropped += 1

    # --- the writer side -----------------------------------------------------------------------------------------
    def _run(self) -> None:
        next_commit = None
        while True:
            timeout = 0.05 if next_commit is None else max(0.0, (next_commit - self._clock()) / 1e9)
            try:
                rec = self._queue.get(timeout=timeout)
            except queue.Empty:
                rec = None
            if rec is not None:
                self._append(rec)
                if next_commit is None:
                    next_commit = self._clock() + self._commit_ns
                # drain what is already queued (group commit), but keep the commit bound
                while self._clock() < next_commit:
                    try:
                        self._append(self._queue.get_nowait())
                    except queue.Empty:
                        break
            if next_commit is not None and self._clock() >= next_commit:
                self.commit()
                next_commit = None if self.status.ok else self._clock() + self._commit_ns
            if self._stop.is_set() and self._queue.empty():
                self.commit()
                return

    def _append(self, record: dict) -> None:
        lost = self._qlost_count - self._qlost_written
        if lost > 0:
            if not self._lost:
                self._lost = [0, self._qlost_first, self._qlost_last]
                self.status.error = self.status.error or "LOG_QUEUE_FULL: the writer fell behind"
            self._lost[0] += lost
            self._lost[2] = self._qlost_last
            self._qlost_written += lost
            self.status.dropped += lost
        if self._pending or self._lost:
            if not self._retry():
                self._keep(record)
                return
        if not self._write_record(record):
            self._keep(record)

    def _keep(self, record: dict) -> None:
        if len(self._pending) < self._pending_max:
            self._pending.append(record)
        else:
            self._note_lost(record)

    def _retry(self) -> bool:
        """After a write error: first the gap record, then what the disk refused, in order."""
        if self._lost:
            count, first, last = self._lost
            gap = {"type": "gap", "now": last, "lost": count, "first_now": first, "last_now": last,
                   "reason": self.status.error or "LOG_QUEUE_FULL"}
            if not self._write_record(gap, counts_as_loss=False):
                return False
            self._lost = []
        while self._pending:
            if not self._write_record(self._pending[0]):
                return False
            self._pending.pop(0)
        return True

    def _write_record(self, record: dict, counts_as_loss: bool = True) -> bool:
        body = {"i": self._count, "prev": self._prev, **{k: v for k, v in record.items() if k not in ("i", "prev")}}
        line = encode_record(body)
        try:
            if self._size + len(line) + 1 > self._rotate_bytes and self._size > 0:
                self._rotate()
                body = {**body, "i": self._count, "prev": self._prev}
                line = encode_record(body)
            self._write_all(line + b"\n")
        except OSError as exc:
            self._fail(exc)
            return False
        self._size += len(line) + 1
        self._prev = line_hash(line)
        self._count += 1
        if self._feed is not None:
            try:
                self._feed(body)
            except Exception:        # the view is untrusted and lossy: it never stops the log
                pass
        return True

    def _write_all(self, data: bytes) -> None:
        view = memoryview(data)
        start = self._size
        try:
            while view:
                n = os.write(self._fd, view)
                view = view[n:]
        except OSError:
            # a torn line must not stay in the file: cut back to the last whole record (never committed data)
            try:
                os.ftruncate(self._fd, start)
            except OSError:
                pass
            raise

    def _rotate(self) -> None:
        self.commit()
        os.close(self._fd)
        self._segment += 1
        self._fd = os.open(segment_path(self.path, self._segment), os.O_WRONLY | os.O_CREAT | os.O_EXCL | os.O_APPEND,
                           0o644)
        self._size = 0
        seg = {"i": self._count, "prev": self._prev, "type": "segment", "segment": self._segment,
               "previous_file": segment_path(self.path, self._segment - 1).name}
        line = encode_record(seg)
        self._write_all(line + b"\n")
        self._size += len(line) + 1
        self._prev = line_hash(line)
        self._count += 1

    def _fail(self, exc: OSError) -> None:
        self.status.ok = False
        self.status.error = f"LOG_UNAVAILABLE: {exc.strerror or exc}"

    def commit(self) -> bool:
        """fsync what was written and rewrite the head file atomically. False (and the status not ok) on error."""
        if self._count == self.status.committed and self.status.ok:
            return True
        start = time.perf_counter()
        try:
            if self._fsync:
                os.fsync(self._fd)
            head = {"records": self._count, "head": self._prev, "segment": self._segment,
                    "file": segment_path(self.path, self._segment).name, "bytes": self._size}
            data = (json.dumps(head, sort_keys=True) + "\n").encode()
            if self._fsync:
                _write_atomically(head_path(self.path), data)
            else:
                head_path(self.path).write_bytes(data)
        except OSError as exc:
            self._fail(exc)
            return False
        took = time.perf_counter() - start
        st = self.status
        st.committed, st.committed_head, st.commits = self._count, self._prev, st.commits + 1
        st.commit_s_max = max(st.commit_s_max, took)
        st.extra["commit_s_total"] = st.extra.get("commit_s_total", 0.0) + took
        if not self._pending and not self._lost:
            st.ok, st.error = True, ""
        return True

    # --- closing -------------------------------------------------------------------------------------------------
    def close(self, timeout_s: float = 10.0) -> dict:
        if self._closed:
            return self.head
        self._closed = True
        if self._threaded:
            self._stop.set()
            self._thread.join(timeout_s)
        else:
            self._retry()
            self.commit()
        os.close(self._fd)
        return self.head

    @property
    def head(self) -> dict:
        return {"records": self.status.committed, "head": self.status.committed_head}

    @property
    def written(self) -> int:
        return self._count


class AuditWriter(AuditLog):
    """The simulator's writer (synchronous): the record helpers the pipeline calls."""

    def __init__(self, path: Path, fsync: bool = False):
        super().__init__(path, threaded=False, fsync=fsync, rotate_bytes=1 << 40)

    def header(self, scenario: str, config: dict, config_hash: str, extra: dict | None = None) -> None:
        from workcell.serve.config import redact
        self.offer({"type": "header", "format": FORMAT, "version": VERSION, "writer": "simulator",
                    "scenario": scenario, "config": redact(config), "config_hash": config_hash, **(extra or {})})

    def claim(self, now: int, claim, verdict: dict) -> None:
        self.offer({"type": "claim", "now": now, "claim": claim, "verdict": verdict})

    def reset(self, now: int, pressed: bool) -> None:
        self.offer({"type": "reset", "now": now, "pressed": bool(pressed)})

    def decision(self, now: int, canonical: str) -> None:
        self.offer({"type": "decision", "now": now, "decision": canonical})

    def note(self, now: int, text: str) -> None:
        self.offer({"type": "note", "now": now, "text": text})


# --- reading ----------------------------------------------------------------------------------------------------------
@dataclass
class ChainResult:
    ok: bool
    records: list[dict]
    count: int
    head: str
    problem: str = ""
    record_index: int | None = None       # the first record that breaks the chain
    uncommitted: int = 0                  # records beyond the head (written, not yet committed at a crash)


def verify_chain(log: Path, expected_head: dict | None = None) -> ChainResult:
    """Check every record's index and ``prev`` link across the log's files; with ``expected_head``
    (``{"records": N, "head": H}``), also that record N-1 hashes to H: fewer records is a truncation, another hash
    an edit (a re-chained edit included). Records beyond N were written after the last commit."""
    prev, records, hashes = GENESIS, [], []
    torn = None
    files = segments(Path(log))
    if not files:
        return ChainResult(False, [], 0, prev, "the log file does not exist", 0)
    n = 0
    for f_index, path in enumerate(files):
        data = path.read_bytes()
        lines = data.split(b"\n")
        if lines[-1] == b"":
            lines.pop()
        elif f_index == len(files) - 1:
            lines.pop()                       # judged below, against the head
            torn = n + len(lines)
        else:
            return ChainResult(False, records, n, prev, f"{path.name}: a rotated file ends with an incomplete "
                               "record", n + len(lines) - 1)
        for k, line in enumerate(lines):
            try:
                record = json.loads(line)
            except ValueError:
                return ChainResult(False, records, n, prev, f"record {n} is not valid JSON", n)
            if not isinstance(record, dict) or record.get("i") != n:
                got = record.get("i") if isinstance(record, dict) else None
                return ChainResult(False, records, n, prev, f"record {n} has index {got!r}: a record was deleted "
                                   "or inserted", n)
            if record.get("prev") != prev:
                return ChainResult(False, records, n, prev, f"record {n}'s prev hash does not match record "
                                   f"{n - 1}: a record was edited, deleted or inserted", n)
            if n == 0 and (record.get("type") != "header" or record.get("format") != FORMAT):
                return ChainResult(False, records, n, prev, "record 0 is not a safeconfirm audit header", 0)
            if f_index > 0 and k == 0 and record.get("type") != "segment":
                return ChainResult(False, records, n, prev, f"{path.name} does not start with a segment record", n)
            prev = line_hash(line)
            records.append(record)
            hashes.append(prev)
            n += 1
    if torn is not None and (expected_head is None or not _int(expected_head.get("records"))
                             or len(records) < expected_head["records"]):
        return ChainResult(False, records, len(records), prev, "the last record is incomplete (no newline): the "
                           "writer was interrupted while writing it", torn)
    if not records:
        return ChainResult(False, records, 0, prev, "the log is empty", 0)
    uncommitted = 0
    if expected_head is not None:
        want, want_hash = expected_head.get("records"), expected_head.get("head")
        if not isinstance(want, int) or isinstance(want, bool) or want < 1:
            return ChainResult(False, records, len(records), prev, f"the head gives no record count ({want!r})",
                               None)
        if len(records) < want:
            return ChainResult(False, records, len(records), prev,
                               f"the log ends at record {len(records) - 1}, but the head says {want} records "
                               f"were committed: the log was truncated", len(records))
        if hashes[want - 1] != want_hash:
            return ChainResult(False, records, len(records), prev,
                               f"record {want - 1} hashes to {hashes[want - 1][:16]}..., but the head gives "
                               f"{str(want_hash)[:16]}...: the log was edited and re-chained (or the head belongs "
                               "to another log)", want - 1)
        uncommitted = len(records) - want + (torn is not None)
    return ChainResult(True, records, len(records), prev, uncommitted=uncommitted)


def _int(v) -> bool:
    return isinstance(v, int) and not isinstance(v, bool)


def read_head(log: Path) -> dict | None:
    p = head_path(Path(log))
    if not p.exists():
        return None
    try:
        head = json.loads(p.read_text())
    except (ValueError, OSError, UnicodeDecodeError):
        return {"records": None, "head": None, "unreadable": True}
    return head if isinstance(head, dict) else {"records": None, "head": None, "unreadable": True}
