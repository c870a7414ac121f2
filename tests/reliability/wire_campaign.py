"""The long wire-fuzz campaign of issue 15 part 1 (`make fuzz`: 10^6 cases on 2 worker processes).

A seeded, deterministic generator of the mutation classes of the hypothesis fuzz (tests/reliability/
test_wire_fuzz.py, the CI budget), run as a stream into one kernel per session instead of one fresh kernel per
example: each case advances the clock by 5 ms, refreshes one source with a valid claim (unless that source is
silenced for a while), submits one hostile claim, and takes one decision. The oracle is the independent checker
(tests/reliability/checker.py, written from docs/WIRE_FORMAT.md), fed the same claims in lockstep:

- `submit` and `decide` never raise, and every verdict carries a typed reason other than INTERNAL_ERROR;
- nothing the kernel accepts is refused by the checker (a claim the checker accepts and the kernel refuses, for a
  body rule the checker does not judge, is taken back out of the checker's state: it can only lose evidence);
- no decision has energy while a required source lacks a fresh claim the checker accepted (the reset is pressed
  every 200 ms, so the kernel does reach SAFE between faults, and silenced sources make it lose evidence);
- each hostile `submit`'s cost is recorded per claim kind and mutation class against the C4 bound (2 ms): a figure,
  never an assertion.

Cells: seed 001 (zones, objects / person detector / tags / people count, hmac), seed 000 AGV (blockade, the
machine's own state, hmac) and DESIGN §7 (zones, crc32), a session of 2,000 cases each in turn.

    python -m tests.reliability.wire_campaign --cases 1000000 --workers 2 --out out/fuzz.json
    python -m tests.reliability.wire_campaign --cases 20000 --broken freshness --expect-failure   # a control
"""
from __future__ import annotations

import argparse
import array
import contextlib
import copy
import json
import multiprocessing
import os
import random
import sys
import time
from dataclasses import dataclass, field
from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]
if str(ROOT) not in sys.path:
    sys.path.insert(0, str(ROOT))

from kernel import Arbiter, CellConfig, Reason                                           # noqa: E402
from kernel import wire as kernel_wire                                                   # noqa: E402
from tests.reliability.checker import (Checker, OutOfBounds, SourceState, canonical_bytes, crc32_hex,   # noqa: E402
                                       hmac_hex, jcs, load_cell, parse)

MS = 1_000_000
T0 = 10_000 * MS
STEP_NS = 5 * MS
SESSION_CASES = 2_000
RESET_EVERY = 40                 # cases: a reset pulse every 200 ms
SILENCE_RATE = 0.002             # per case: a source falls silent for 100 .. 400 ms (TTL 200 ms) every 2.5 s
C4_BOUND_US = 2_000              # issue 11 item 5: p99 <= 2 ms per submit
CELL_FILES = ("seed001.toml", "seed000_agv.toml", "design7.toml")
CLASSES = {                      # mutation class -> weight
    "replace": 24, "delete": 8, "extra": 8, "envelope": 8, "seal": 8, "replay": 5, "seq": 8, "epoch": 6,
    "time": 10, "nondict": 3, "bytes": 10, "valid": 2}
HOSTILE = [float("nan"), float("inf"), float("-inf"), 1e308, -1e308, -0.0, True, False, None, 2 ** 63, -1,
           2 ** 63 - 1, 2 ** 64, 2 ** 53, -(2 ** 53), 10 ** 400, "x" * (1 << 20), [], {}, "", 0, 1.5, "0", "\ud800",
           "\x00", [[[[]]]], {"a": 1}, "9223372036854775807"]
KINDS = ("objects", "tags", "people_count", "machine_state")


def _deep(n: int):
    v: list = []
    for _ in range(n):
        v = [v]
    return v


HOSTILE_BIG = [_deep(1000), [{"id": f"o{i}"} for i in range(100_000)], list(range(100_000)),
               {f"k{i}": i for i in range(10_000)}]


# --- the cells -----------------------------------------------------------------------------------------------------
@dataclass
class Target:
    name: str
    text: str
    cfg: CellConfig = None
    cell: object = None

    def __post_init__(self):
        self.cfg = CellConfig.from_toml(self.text)
        self.cell = load_cell(self.text)
        self.sources = sorted(self.cell.sources)
        self.required = [s for s in self.sources if self.cell.sources[s].required]
        self.floor = tuple(float(v) for v in _floor(self.text))
        self.full = format(self.cfg.grid.full_mask, "x")

    def body(self, kind: str, rng: random.Random, hostile_object: bool, anywhere: bool = False) -> dict:
        """A valid body of ``kind``; with ``hostile_object`` an objects body lists one object (a deeper tree to
        mutate): in the floor's far corner, outside every zone and layer, or ``anywhere`` on the floor."""
        x0, y0, x1, y1 = self.floor
        if kind == "objects":
            objs = []
            if hostile_object:
                x, y = ((rng.uniform(x0 + 0.1, x1 - 0.4), rng.uniform(y0 + 0.1, y1 - 0.4)) if anywhere
                        else (x1 - 0.35, y1 - 0.35))
                objs.append({"id": "o1", "footprint": [[x, y], [x + 0.2, y], [x + 0.2, y + 0.2]], "radius": 0.05,
                             "velocity": [0.0, 0.0], "class": rng.choice(["unknown", "human", "vehicle"]),
                             "human_evidence": rng.random() < 0.3})
            return {"coverage": self.full, "objects": objs}
        if kind == "tags":
            return {"tags": [{"tag": "T-1", "position": [x1 - 0.3, y1 - 0.3], "dispersion": 0.15}]}
        if kind == "people_count":
            return {"count": 0, "rezero": False}
        return {"position": [x0 + 1.0, (y0 + y1) / 2], "heading_rad": 0.0, "velocity": [0.0, 0.0],
                "yaw_rate_rps": 0.0}


def _floor(text: str):
    import tomllib
    return tuple(tomllib.loads(text)["cell"]["floor"])


def targets() -> list[Target]:
    return [Target(n, (ROOT / "workcell" / "cells" / n).read_text()) for n in CELL_FILES]


# --- sealing with the checker's own canonical form (never the kernel's) ---------------------------------------------
def seal(claim: dict, mode: str, key: bytes | None, bounds) -> dict:
    """The claim sealed as docs/WIRE_FORMAT.md says; a claim beyond the bounds keeps whatever seal it had (the
    kernel refuses it before hashing)."""
    try:
        data = canonical_bytes(claim, bounds)
    except (OutOfBounds, ValueError, TypeError, RecursionError):
        return claim
    out = {k: v for k, v in claim.items() if k not in ("crc32", "hmac")}
    if mode == "crc32":
        out["crc32"] = crc32_hex(data)
    elif mode == "hmac":
        out["hmac"] = hmac_hex(key, data)
    return out


# --- the kernels of the controls ("the checks can fail") -----------------------------------------------------------
@contextlib.contextmanager
def broken_kernel(what: str):
    """The kernel with freshness (C2: every claim fresh once heard, none refused as DELAYED) or integrity (C3: any
    seal accepted) switched off, for this process, until the block ends."""
    from kernel import step, validate
    saved = (step.is_fresh, validate._check_time, validate._check_integrity)
    try:
        if what == "freshness":
            step.is_fresh = lambda age_ns, ttl_ns: age_ns is not None

            def future_only(t_ns, now, ttl_ns, cfg, _orig=saved[1]):
                _orig(t_ns, now, 2 ** 62, cfg)
            validate._check_time = future_only
        elif what == "integrity":
            validate._check_integrity = lambda raw, source, canonical: None
        elif what != "none":
            raise ValueError(f"unknown control {what!r}")
        yield
    finally:
        step.is_fresh, validate._check_time, validate._check_integrity = saved


# --- one session: a kernel and the checker in lockstep --------------------------------------------------------------
@dataclass
class Stats:
    cases: int = 0
    sessions: int = 0
    exhausted: int = 0                          # sessions ended early: a source's epoch and seq both at their maximum
    decisions: int = 0
    energised: int = 0
    kernel_accepted: int = 0
    checker_accepted: int = 0
    checker_laxer: int = 0                      # accepted by the checker, refused by the kernel (a body rule)
    classes: dict = field(default_factory=dict)
    kinds: dict = field(default_factory=dict)
    reasons: dict = field(default_factory=dict)
    failures: list = field(default_factory=list)
    cost_us: dict = field(default_factory=dict)       # kind -> array of µs of CPU time per hostile submit
    wall_us: dict = field(default_factory=dict)       # kind -> array of µs of wall time (includes preemption)
    class_cost_us: dict = field(default_factory=dict)  # class -> array of µs
    worst: dict = field(default_factory=dict)          # kind -> (µs, class, short claim)

    def count(self, table: dict, key) -> None:
        table[key] = table.get(key, 0) + 1


def _short(value, n: int = 240) -> str:
    try:
        text = json.dumps(value, default=repr)
    except (ValueError, TypeError, RecursionError):
        text = repr(type(value))
    return text if len(text) <= n else text[:n] + f"... ({len(text)} chars)"


class Session:
    def __init__(self, target: Target, rng: random.Random, stats: Stats):
        self.t, self.rng, self.stats = target, rng, stats
        self.arb, self.chk = Arbiter(target.cfg), Checker(target.cell)
        self.now = T0
        self.silent: dict[str, int] = {}          # source -> case index until which it sends nothing valid
        self.history: dict[str, list] = {s: [] for s in target.sources}
        self.i = 0
        self.exhausted = False
        for s in target.sources:
            self._both(self.valid(s), s, hostile=False)
        self.arb.set_reset_input(True, self.now)

    # claims
    def spec(self, source: str):
        return self.t.cell.sources[source]

    def next_ids(self, source: str) -> tuple[int, int, int]:
        st = self.chk.state.get(source) or SourceState()
        epoch, seq = (st.epoch, st.seq + 1) if st.epoch is not None else (0, 1)
        if seq > 2 ** 63 - 1:                     # the adapter restarts with a new epoch
            epoch, seq = epoch + 1, 0
        if epoch > 2 ** 31 - 1:                   # no valid claim is left for this source: the session ends
            self.exhausted = True
            epoch = 2 ** 31 - 1
        t = max(self.now - MS, (st.t_ns or 0) + 1)
        return epoch, seq, t

    def valid(self, source: str, hostile_object: bool = False, anywhere: bool = False) -> dict:
        epoch, seq, t = self.next_ids(source)
        spec = self.spec(source)
        claim = {"schema": "safeconfirm.claim", "version": 1, "kind": spec.kind, "source": source, "epoch": epoch,
                 "seq": str(seq), "t_ns": str(t), "body": self.t.body(spec.kind, self.rng, hostile_object, anywhere)}
        return seal(claim, spec.integrity, spec.key, self.t.cell.bounds)

    def reseal(self, claim, source: str):
        """Sealed as ``source`` (a configured source) seals: with its mode and key."""
        if not isinstance(claim, dict):
            return claim
        spec = self.spec(source)
        return seal(claim, spec.integrity, spec.key, self.t.cell.bounds)

    # one step
    def case(self) -> None:
        self.i += 1
        self.now += STEP_NS
        if self.i % RESET_EVERY == 0:
            self.arb.set_reset_input(True, self.now)
        elif self.i % RESET_EVERY == 1:
            self.arb.set_reset_input(False, self.now)
        src = self.t.sources[self.i % len(self.t.sources)]
        if self.rng.random() < SILENCE_RATE:
            self.silent[self.rng.choice(self.t.sources)] = self.i + self.rng.randint(20, 80)
        if self.silent.get(src, 0) < self.i:
            self._both(self.valid(src), src, hostile=False)
        cls = self.rng.choices(list(CLASSES), weights=list(CLASSES.values()))[0]
        source = self.rng.choice(self.t.sources)
        kernel_claim, checker_claim = GENERATORS[cls](self, source)
        self.stats.count(self.stats.classes, cls)
        self._both(checker_claim, source, hostile=True, kernel_claim=kernel_claim, cls=cls)
        self._decide()

    def _both(self, checker_claim, source: str, hostile: bool, kernel_claim=..., cls: str = "refresh") -> None:
        kernel_claim = checker_claim if kernel_claim is ... else kernel_claim
        claimed = checker_claim.get("source") if isinstance(checker_claim, dict) else None
        claimed = claimed if isinstance(claimed, str) and claimed in self.t.cell.sources else None
        before = copy.copy(self.chk.state.get(claimed)) if claimed else None
        mine = self.chk.offer_claim(checker_claim, self.now)
        if kernel_claim is _NOT_PARSED:              # serve's parser refused the datagram: nothing is submitted
            verdict, cost, wall = None, 0, 0
        else:
            c0, t0 = time.thread_time_ns(), time.perf_counter_ns()
            try:
                verdict = self.arb.submit(kernel_claim, self.now)
            except Exception as exc:                  # the first property: never
                self.fail(cls, source, f"submit raised {type(exc).__name__}: {exc}", kernel_claim)
                return
            wall = (time.perf_counter_ns() - t0) // 1000
            cost = (time.thread_time_ns() - c0) // 1000   # CPU time: the work, without other processes' turns
        if hostile:
            kind = self.spec(source).kind
            self.stats.count(self.stats.kinds, kind)
            self.stats.cases += 1
        if hostile and verdict is not None:           # a datagram serve's parser refused never reaches submit
            self.stats.cost_us.setdefault(kind, array.array("I")).append(min(cost, 2 ** 32 - 1))
            self.stats.class_cost_us.setdefault(cls, array.array("I")).append(min(cost, 2 ** 32 - 1))
            self.stats.wall_us.setdefault(kind, array.array("I")).append(min(wall, 2 ** 32 - 1))
            worst = self.stats.worst.get(kind)
            if worst is None or cost > worst[0]:
                self.stats.worst[kind] = (cost, cls, _short(kernel_claim, 160))
        if verdict is None:
            accepted = False
        else:
            if not isinstance(verdict.reason, Reason) or verdict.reason is Reason.INTERNAL_ERROR:
                self.fail(cls, source, f"untyped or internal reason {verdict.reason}: {verdict.detail}", kernel_claim)
            accepted = verdict.accepted
            self.stats.count(self.stats.reasons, verdict.reason.name)
        self.stats.kernel_accepted += accepted
        self.stats.checker_accepted += mine == "accepted"
        if accepted and mine != "accepted":
            self.fail(cls, source, f"the kernel accepted what the checker refuses ({mine})", kernel_claim)
        elif mine == "accepted" and not accepted:
            # the checker judges no body: take the claim back out of its state (evidence lost, never gained)
            self.stats.checker_laxer += 1
            if before is None:
                self.chk.state.pop(claimed, None)
            else:
                self.chk.state[claimed] = before
        elif accepted and isinstance(kernel_claim, dict):
            hist = self.history.setdefault(kernel_claim["source"], [])
            hist.append(kernel_claim)
            del hist[:-8]

    def _decide(self) -> None:
        for at in (self.now,):
            try:
                d = self.arb.decide(at)
            except Exception as exc:
                self.fail("decide", "", f"decide raised {type(exc).__name__}: {exc}", None)
                return
            self.stats.decisions += 1
            if d.energy:
                self.stats.energised += 1
                missing = self.chk.unsupported(at)
                if missing:
                    self.fail("decide", ",".join(missing), f"energy ({d.state.name}) without fresh valid evidence "
                              f"from {missing} by the checker", None)

    def fail(self, cls: str, source: str, what: str, claim) -> None:
        if len(self.stats.failures) < 20:
            self.stats.failures.append({"cell": self.t.name, "case": self.stats.cases, "class": cls,
                                        "source": source, "what": what, "claim": _short(claim)})
        else:
            self.stats.failures.append(None)


_NOT_PARSED = object()


# --- the mutation classes: each returns (what the kernel gets, what the checker gets) --------------------------------
def _paths(c, prefix=()):
    yield prefix
    if isinstance(c, dict):
        for k, v in c.items():
            yield from _paths(v, prefix + (k,))
    elif isinstance(c, list):
        for i, v in enumerate(c):
            yield from _paths(v, prefix + (i,))


def _node(c, path):
    for p in path:
        c = c[p]
    return c


def _maybe_reseal(s: Session, c, source: str, p: float = 0.5):
    return s.reseal(c, source) if s.rng.random() < p else c


def g_replace(s: Session, source: str):
    """Any field replaced by a hostile value (NaN, +-inf, 1e308, -0.0, bools, None, 2^63, -1, 1 MB string, lists
    1,000 deep, 10^5 objects ...), resealed half the time so that the deeper rules are reached."""
    c = s.valid(source, hostile_object=s.rng.random() < 0.5)
    path = s.rng.choice([p for p in _paths(c) if p])
    value = s.rng.choice(HOSTILE_BIG) if s.rng.random() < 0.06 else s.rng.choice(HOSTILE)
    _node(c, path[:-1])[path[-1]] = value
    c = _maybe_reseal(s, c, source)
    return c, c


def g_delete(s: Session, source: str):
    c = s.valid(source, hostile_object=s.rng.random() < 0.5)
    path = s.rng.choice([p for p in _paths(c) if p])
    del _node(c, path[:-1])[path[-1]]
    c = _maybe_reseal(s, c, source)
    return c, c


def g_extra(s: Session, source: str):
    c = s.valid(source, hostile_object=s.rng.random() < 0.5)
    dicts = [p for p in _paths(c) if isinstance(_node(c, p), dict)]
    where = _node(c, s.rng.choice(dicts))
    name = s.rng.choice(["extra", "Seq", "hmac", "crc32", "meta", "", "x" * 40, "t_ns ", "\u00e9"])
    where[name] = s.rng.choice(HOSTILE + [{"processing_ns": 5}, {"frame": 1}, {}])
    c = _maybe_reseal(s, c, source)
    return c, c


def g_envelope(s: Session, source: str):
    """Wrong schema, version, kind or source (another configured source, sealed with its key or the claim's)."""
    c = s.valid(source)
    field_ = s.rng.choice(["schema", "version", "kind", "source"])
    if field_ == "schema":
        c["schema"] = s.rng.choice(["safeconfirm.claimx", "Safeconfirm.claim", "", "safeconfirm.claim ",
                                    "safeconfirm.heartbeat"])
    elif field_ == "version":
        c["version"] = s.rng.choice([0, 2, "1", 1.0, True, -1])
    elif field_ == "kind":
        c["kind"] = s.rng.choice([k for k in KINDS if k != c["kind"]] + ["Objects", ""])
    else:
        c["source"] = s.rng.choice([x for x in s.t.sources if x != source] + ["cam9", "", source.upper()])
        if c["source"] in s.t.cell.sources and s.rng.random() < 0.5:
            return (c := s.reseal(c, c["source"])), c            # the other source's key: only kind/body differ
    c = _maybe_reseal(s, c, source, 0.8)
    return c, c


def g_seal(s: Session, source: str):
    """Wrong CRC or HMAC: a flipped digit, case, length, another key, the other field, both, the wrong bytes."""
    c = s.valid(source)
    spec = s.spec(source)
    fld = spec.integrity if spec.integrity in ("crc32", "hmac") else "crc32"
    how = s.rng.choice(["flip", "upper", "short", "empty", "key", "other_field", "both", "dumps", "none"])
    value = c.get(fld, "0" * 8)
    if how == "flip":
        i = s.rng.randrange(len(value))
        c[fld] = value[:i] + ("0" if value[i] != "0" else "1") + value[i + 1:]
    elif how == "upper":
        c[fld] = value.upper() if value.upper() != value else "A" + value[1:]
    elif how == "short":
        c[fld] = value[:-1]
    elif how == "empty":
        c[fld] = ""
    elif how == "key":
        data = canonical_bytes(c)
        c[fld] = hmac_hex(bytes(s.rng.randrange(256) for _ in range(32)), data) if fld == "hmac" else \
            format((int(value, 16) ^ 1) if value else 1, "08x")
    elif how == "other_field":
        other = "crc32" if fld == "hmac" else "hmac"
        c.pop(fld, None)
        data = canonical_bytes(c)
        c[other] = crc32_hex(data) if other == "crc32" else hmac_hex(spec.key or bytes(32), data)
    elif how == "both":
        data = canonical_bytes(c)
        c["crc32"], c["hmac"] = crc32_hex(data), hmac_hex(spec.key or bytes(32), data)
    elif how == "dumps":            # a seal over json.dumps bytes, not RFC 8785 (2.0 written as "2.0")
        c["body"] = s.t.body(spec.kind, s.rng, True)
        body = {k: v for k, v in c.items() if k not in ("crc32", "hmac")}
        raw = json.dumps(body, sort_keys=True, separators=(",", ":")).encode()
        c[fld] = hmac_hex(spec.key, raw) if fld == "hmac" and spec.key else crc32_hex(raw)
    else:
        c.pop(fld, None)
    return c, c


def g_replay(s: Session, source: str):
    """A valid seal on a replayed frame: a claim both accepted earlier, sent again verbatim."""
    hist = s.history.get(source) or []
    c = s.rng.choice(hist) if hist else s.valid(source)
    return c, c


def g_seq(s: Session, source: str):
    """Repeated, backwards, gapped and near-2^63 sequence numbers, and ones that break the decimal rule."""
    c = s.valid(source)
    st = s.chk.state.get(source)
    newest = st.seq if st and st.seq is not None else 0
    if s.rng.random() < 0.1:                    # near 2^63: rarer, as an accepted one ends the epoch
        c["seq"] = s.rng.choice([str(2 ** 63 - 2), str(2 ** 63 - 1)])
    else:
        c["seq"] = s.rng.choice([str(newest), str(max(newest - 1, 0)), str(newest + 1000), str(2 ** 63),
                                 "-1", "01", newest + 1, "", " 1", "1e3", "+1", str(newest + 1) + "\x00"])
    c = s.reseal(c, source)
    return c, c


def g_epoch(s: Session, source: str):
    """Epoch changes: up (re-basing the sequence), down, the limits, with a new or an old sampling time."""
    c = s.valid(source)
    st = s.chk.state.get(source)
    epoch = st.epoch if st and st.epoch is not None else 0
    if s.rng.random() < 0.005:                  # the last epoch: rare, as with seq near 2^63 it ends the source
        c["epoch"] = 2 ** 31 - 1
    else:
        c["epoch"] = s.rng.choice([epoch + 1, epoch + 1, max(epoch - 1, 0), 2 ** 31, -1, "0", 0.0, True])
    if isinstance(c["epoch"], int) and s.rng.random() < 0.5:
        c["seq"] = "0"
    if s.rng.random() < 0.3 and st and st.t_ns is not None:
        c["t_ns"] = str(st.t_ns - s.rng.choice([0, 1, 50 * MS]))      # a restarted adapter re-sending old frames
    c = s.reseal(c, source)
    return c, c


def g_time(s: Session, source: str):
    """Timestamps far in the future and past, at the skew and TTL boundaries, equal to the newest, malformed."""
    c = s.valid(source)
    st = s.chk.state.get(source)
    skew, ttl = s.t.cell.skew_ns, s.spec(source).ttl_ns
    choices = [s.now, s.now + skew, s.now + skew + 1, s.now - ttl + MS, s.now - ttl, s.now - ttl - 1,
               s.now + 10 ** 15, s.now - 10 ** 15, 2 ** 63 - 1, -(2 ** 63)]
    if st and st.t_ns is not None:
        choices += [st.t_ns, st.t_ns - 1]
    t = s.rng.choice(choices + [None] * 3)
    c["t_ns"] = str(t) if t is not None else s.rng.choice([s.now, "1e3", "-0", "007", str(2 ** 63), "0x10", ""])
    c = s.reseal(c, source)
    return c, c


def g_nondict(s: Session, source: str):
    c = s.rng.choice([None, 1, "claim", [s.valid(source)], b"{}", 1.5, True, [], "", 2 ** 63])
    return c, c


def g_bytes(s: Session, source: str):
    """Byte-level mutations of the claim's canonical JSON text, parsed as serve parses a datagram (kernel.wire for the
    kernel, the checker's own strict parser for the checker)."""
    c = s.valid(source, hostile_object=s.rng.random() < 0.5)
    text = bytearray(jcs(c).encode())                          # the canonical JSON, seal included
    for _ in range(s.rng.randint(1, 4)):
        op = s.rng.random()
        i = s.rng.randrange(len(text))
        if op < 0.5:
            text[i] = s.rng.randrange(256)
        elif op < 0.7:
            text.insert(i, s.rng.choice(b'{}[],:"0123456789e.-\\ '))
        elif op < 0.85:
            del text[i]
        else:                                                   # a repeated field
            text[1:1] = b'"seq":"1",' if s.rng.random() < 0.5 else b'"hmac":"00",'
    raw = bytes(text)
    try:
        kernel_claim = kernel_wire.parse_datagram(raw, 65_507)
    except (ValueError, RecursionError):
        kernel_claim = _NOT_PARSED
    return kernel_claim, parse(raw)


def g_valid(s: Session, source: str):
    """A valid claim; its object (half the time) anywhere on the floor, so the cell goes through WARN and STOP."""
    c = s.valid(source, hostile_object=s.rng.random() < 0.5, anywhere=True)
    return c, c


GENERATORS = {"replace": g_replace, "delete": g_delete, "extra": g_extra, "envelope": g_envelope, "seal": g_seal,
              "replay": g_replay, "seq": g_seq, "epoch": g_epoch, "time": g_time, "nondict": g_nondict,
              "bytes": g_bytes, "valid": g_valid}
assert set(GENERATORS) == set(CLASSES)


# --- a worker -------------------------------------------------------------------------------------------------------
def run_worker(args: tuple) -> dict:
    worker, cases, seed, broken, fail_fast, progress, session_cases = args
    rng = random.Random(f"{seed}/{worker}")
    stats = Stats()
    cells = targets()
    t0 = time.monotonic()
    next_report = progress
    with broken_kernel(broken):
        n = 0
        while stats.cases < cases and not (fail_fast and stats.failures):
            session = Session(cells[n % len(cells)], rng, stats)
            n += 1
            for _ in range(min(session_cases, cases - stats.cases)):
                session.case()
                if (fail_fast and stats.failures) or session.exhausted:
                    break
            stats.sessions += 1
            stats.exhausted += session.exhausted
            if progress and stats.cases >= next_report:
                rate = stats.cases / (time.monotonic() - t0)
                print(f"worker {worker}: {stats.cases} cases, {rate:.0f}/s, failures {len(stats.failures)}",
                      file=sys.stderr, flush=True)
                next_report += progress
    out = {k: v for k, v in stats.__dict__.items() if k not in ("cost_us", "class_cost_us", "wall_us")}
    out["wall_s"] = time.monotonic() - t0
    out["cost_us"] = {k: v.tobytes() for k, v in stats.cost_us.items()}
    out["class_cost_us"] = {k: v.tobytes() for k, v in stats.class_cost_us.items()}
    out["wall_us"] = {k: v.tobytes() for k, v in stats.wall_us.items()}
    return out


def _percentiles(values: array.array) -> dict:
    v = sorted(values)
    if not v:
        return {}
    pick = lambda q: v[min(len(v) - 1, int(q * len(v)))]          # noqa: E731
    return {"n": len(v), "p50_ms": pick(0.5) / 1000, "p99_ms": pick(0.99) / 1000, "max_ms": v[-1] / 1000,
            "over_c4_bound": sum(1 for x in v if x > C4_BOUND_US)}


def merge(results: list[dict], wall_s: float, args) -> dict:
    total: dict = {"cases": 0, "sessions": 0, "exhausted": 0, "decisions": 0, "energised": 0, "kernel_accepted": 0, "checker_accepted": 0,
                   "checker_laxer": 0, "classes": {}, "kinds": {}, "reasons": {}, "failures": [], "worst": {}}
    costs: dict = {}
    class_costs: dict = {}
    walls: dict = {}
    for r in results:
        for k in ("cases", "sessions", "exhausted", "decisions", "energised", "kernel_accepted", "checker_accepted", "checker_laxer"):
            total[k] += r[k]
        for table in ("classes", "kinds", "reasons"):
            for k, v in r[table].items():
                total[table][k] = total[table].get(k, 0) + v
        total["failures"] += r["failures"]
        for kind, w in r["worst"].items():
            if kind not in total["worst"] or w[0] > total["worst"][kind][0]:
                total["worst"][kind] = w
        for target, source in ((costs, r["cost_us"]), (class_costs, r["class_cost_us"]), (walls, r["wall_us"])):
            for k, raw in source.items():
                a = array.array("I")
                a.frombytes(raw)
                target.setdefault(k, array.array("I")).extend(a)
    total["failure_count"] = len(total["failures"])
    total["failures"] = [f for f in total["failures"] if f][:20]
    total["submit_cost_by_kind"] = {k: _percentiles(v) for k, v in sorted(costs.items())}
    total["submit_cost_by_class"] = {k: _percentiles(v) for k, v in sorted(class_costs.items())}
    total["submit_wall_by_kind"] = {k: _percentiles(v) for k, v in sorted(walls.items())}
    total["worst"] = {k: {"us": w[0], "class": w[1], "claim": w[2]} for k, w in total["worst"].items()}
    total.update({"wall_s": round(wall_s, 1), "rate_per_s": round(total["cases"] / wall_s, 1) if wall_s else None,
                  "workers": args.workers, "seed": args.seed, "broken": args.broken, "cells": list(CELL_FILES),
                  "c4_bound_ms": C4_BOUND_US / 1000, "load_average": os.getloadavg()})
    if total["rate_per_s"]:
        total["projected_hours_for_10e6"] = round(1e6 / total["rate_per_s"] / 3600, 2)
    return total


def campaign(cases: int, workers: int = 1, seed: int = 1, broken: str = "none", fail_fast: bool = False,
             progress: int = 0, session_cases: int = SESSION_CASES) -> dict:
    """Run ``cases`` hostile cases split over ``workers`` processes (1: in this process)."""
    class A:
        pass
    a = A()
    a.workers, a.seed, a.broken = workers, seed, broken
    shares = [cases // workers + (1 if w < cases % workers else 0) for w in range(workers)]
    jobs = [(w, shares[w], seed, broken, fail_fast, progress, session_cases) for w in range(workers)]
    t0 = time.monotonic()
    if workers == 1:
        results = [run_worker(jobs[0])]
    else:
        with multiprocessing.get_context("fork").Pool(workers) as pool:
            results = pool.map(run_worker, jobs)
    return merge(results, time.monotonic() - t0, a)


def text_summary(s: dict) -> str:
    lines = [f"wire campaign: {s['cases']} cases in {s['wall_s']} s ({s['rate_per_s']}/s, {s['workers']} workers, "
             f"seed {s['seed']}, kernel {'as built' if s['broken'] == 'none' else s['broken'] + ' switched off'}); "
             f"load average {', '.join(f'{x:.2f}' for x in s['load_average'])}",
             f"failures: {s['failure_count']}",
             f"decisions {s['decisions']} ({s['energised']} with energy); kernel accepted {s['kernel_accepted']}, "
             f"checker accepted {s['checker_accepted']} (laxer than the kernel {s['checker_laxer']}); "
             f"sessions {s['sessions']} ({s['exhausted']} ended early: a source out of epochs and seqs)",
             f"classes: {s['classes']}", f"kinds: {s['kinds']}",
             "submit CPU time per claim kind (C4 bound 2 ms):"]
    for k, c in s["submit_cost_by_kind"].items():
        lines.append(f"  {k:<14} n {c['n']:>8}  p50 {c['p50_ms']:.3f} ms  p99 {c['p99_ms']:.3f} ms  "
                     f"max {c['max_ms']:.3f} ms  over 2 ms {c['over_c4_bound']}")
    lines.append("submit wall time per claim kind (includes the shared machine's preemption):")
    for k, c in s["submit_wall_by_kind"].items():
        lines.append(f"  {k:<14} n {c['n']:>8}  p50 {c['p50_ms']:.3f} ms  p99 {c['p99_ms']:.3f} ms  "
                     f"max {c['max_ms']:.3f} ms  over 2 ms {c['over_c4_bound']}")
    lines.append("submit CPU time per mutation class:")
    for k, c in s["submit_cost_by_class"].items():
        lines.append(f"  {k:<14} n {c['n']:>8}  p50 {c['p50_ms']:.3f} ms  p99 {c['p99_ms']:.3f} ms  "
                     f"max {c['max_ms']:.3f} ms  over 2 ms {c['over_c4_bound']}")
    for f in s["failures"][:5]:
        lines.append(f"FAILURE {f}")
    return "\n".join(lines)


def main(argv=None) -> int:
    p = argparse.ArgumentParser(description="wire fuzz campaign against the independent checker")
    p.add_argument("--cases", type=int, default=int(os.environ.get("FUZZ_CASES", 1_000_000)))
    p.add_argument("--workers", type=int, default=int(os.environ.get("FUZZ_WORKERS", 2)))
    p.add_argument("--seed", type=int, default=1)
    p.add_argument("--broken", choices=["none", "freshness", "integrity"], default="none",
                   help="a control: run against a kernel with this check switched off")
    p.add_argument("--expect-failure", action="store_true",
                   help="a control: stop at the first failure and exit 0 only if one was found")
    p.add_argument("--out", type=Path, default=None, help="write the figures as JSON here")
    p.add_argument("--progress", type=int, default=50_000)
    a = p.parse_args(argv)
    s = campaign(a.cases, a.workers, a.seed, a.broken, fail_fast=a.expect_failure, progress=a.progress)
    text = text_summary(s)
    print(text)
    if a.out:
        a.out.parent.mkdir(parents=True, exist_ok=True)
        a.out.write_text(json.dumps(s, indent=1, default=repr))
        a.out.with_suffix(".txt").write_text(text + "\n")
    if a.expect_failure:
        return 0 if s["failure_count"] else 1
    return 1 if s["failure_count"] else 0


if __name__ == "__main__":
    raise SystemExit(main())
