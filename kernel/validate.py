"""Claim validation: the IEC 61784-3 "black channel" measures, one reason code per check (C1, C3, C4).

``check_claim`` is pure: it reads the raw dict, ``now`` and the source's sequence memory, and returns either a
``Claim`` or a rejection. A rejection changes nothing, so a rejected claim has exactly the effect of a lost one (C1).
The order matters:
1. bounded work first (C4): one walk writes the canonical bytes and checks every size, length, depth and integer
   magnitude on the way, stopping at the first node beyond its bound; nothing is hashed, converted or formatted
   before it, and everything after it reads bounded data;
2. integrity before anything in the body is trusted, and before the sequence number is believed (a corrupted claim
   must not advance or block the sequence);
3. sequence and sampling time last: both must strictly increase per source (C3, DESIGN §3 "Claims").
Error texts name fields, never keys or expected seals (C4: keys only as SHA-256 fingerprints).
"""
from __future__ import annotations

import hmac as _hmac
import math
from dataclasses import dataclass
from typing import Any, Mapping

from kernel import wire
from kernel.claims import (Claim, DetectedObject, MachineReport, ObjectSnapshot, PeopleCount, TagReading,
                           TagSnapshot)
from kernel.config import CellConfig
from kernel.severity import Reason
from models.geometry import Shape, contains

ENVELOPE_KEYS = {"schema", "version", "kind", "source", "epoch", "seq", "t_ns", "body", "meta"}
MAX_EPOCH = 2**31 - 1
MAX_SEQ = 2**63 - 1
MIN_T_NS, MAX_T_NS = -(2**63), 2**63 - 1
META_KEYS = {"processing_ns", "adapter", "frame"}


@dataclass(frozen=True)
class SequenceMemory:
    """What a source's previous accepted claim left behind."""

    epoch: int
    seq: int
    t_ns: int


@dataclass(frozen=True)
class Rejection:
    reason: Reason
    detail: str


class _Reject(Exception):
    def __init__(self, reason: Reason, detail: str):
        super().__init__(detail)
        self.reason, self.detail = reason, detail


def check_claim(raw: Any, now: int, cfg: CellConfig, memory: SequenceMemory | None) -> Claim | Rejection:
    try:
        return _check(raw, now, cfg, memory)
    except _Reject as rej:
        return Rejection(rej.reason, rej.detail)


def wire_bounds(cfg: CellConfig) -> wire.WireBounds:
    """C4: the walk's bounds, from the cell's [limits] and grid. The longest legitimate string is a bitset."""
    lim = cfg.limits
    longest_bitset = (cfg.grid.ncells + 3) // 4 + 1
    return wire.WireBounds(max_bytes=lim.max_claim_bytes,
                           max_list=max(lim.max_objects, lim.max_points, lim.max_tags, 2),
                           max_string=max(lim.max_id_len, longest_bitset, 64, len(wire.SCHEMA)))


def seq_of(raw: Any) -> int | None:
    """The sequence number a claim states, for the verdict of a rejected one (audit); None unless well-formed.

    Bounded: a non-string or one longer than 19 characters is never converted."""
    text = raw.get("seq") if isinstance(raw, dict) else None
    if not (isinstance(text, str) and 0 < len(text) <= 19 and text.isascii() and text.isdigit()):
        return None
    if text != "0" and text[0] == "0":
        return None
    value = int(text)
    return value if value <= MAX_SEQ else None


def gap_of(claim: Claim, memory: SequenceMemory | None) -> int:
    """Deletion (C3): how many sequence numbers were skipped; counted, logged, never fatal by itself."""
    if memory is None or claim.epoch != memory.epoch:
        return 0
    return claim.seq - memory.seq - 1


# --- the checks, in order --------------------------------------------------------------------------------------
def _check(raw: Any, now: int, cfg: CellConfig, memory: SequenceMemory | None) -> Claim:
    if not isinstance(raw, dict):
        raise _Reject(Reason.NOT_A_CLAIM, f"expected a JSON object, got {type(raw).__name__}")
    canonical = _canonical(raw, cfg)
    if raw.get("schema") != wire.SCHEMA:
        raise _Reject(Reason.SCHEMA, f"schema must be {wire.SCHEMA!r}")
    if type(raw.get("version")) is not int or raw.get("version") != wire.VERSION:
        raise _Reject(Reason.VERSION, f"version must be {wire.VERSION}")
    source = cfg.source(raw.get("source")) if isinstance(raw.get("source"), str) else None
    if source is None:
        given = raw.get("source")
        named = repr(given[:64]) if isinstance(given, str) else f"of type {_type(given)}"
        raise _Reject(Reason.UNKNOWN_SOURCE, f"source {named} is not configured")
    _check_integrity(raw, source, canonical)
    unknown = set(raw) - ENVELOPE_KEYS - set(wire.INTEGRITY_FIELDS)
    if unknown:
        raise _Reject(Reason.SCHEMA, f"unknown field {sorted(unknown)[0]!r}")
    if raw.get("kind") != source.kind:
        kind = repr(raw["kind"][:64]) if isinstance(raw.get("kind"), str) else f"a {_type(raw.get('kind'))}"
        raise _Reject(Reason.WRONG_KIND, f"source {source.id} sends {source.kind!r}, not {kind}")
    epoch = _int(raw, "epoch", 0, MAX_EPOCH)
    seq = _decimal(raw, "seq", 0, MAX_SEQ)
    t_ns = _decimal(raw, "t_ns", MIN_T_NS, MAX_T_NS)
    processing = _meta(raw)
    body = _BODY[source.kind](_table(raw.get("body"), "body"), cfg)
    _check_time(t_ns, now, source.ttl_ns or cfg.timing.ttl_ns, cfg)
    _check_sequence(epoch, seq, t_ns, memory)
    return Claim(source.id, source.kind, epoch, seq, t_ns, min(t_ns, now), body, processing)


def _type(value: Any) -> str:
    return "null" if value is None else type(value).__name__


def _canonical(raw: dict, cfg: CellConfig) -> bytes:
    """C4: the one bounded walk over the claim; everything later reads data it has bounded."""
    try:
        return wire.canonical_bytes(raw, wire_bounds(cfg))
    except wire.WireError as exc:
        where = exc.path.lstrip(".") or "claim"
        if exc.bounds:
            raise _Reject(Reason.BOUNDS, f"{where}: {exc.detail} (C4)") from None
        raise _Reject(Reason.SCHEMA, f"claim is not canonical JSON: {where}: {exc.detail}") from None


def _check_integrity(raw: Mapping, source, canonical: bytes) -> None:
    """C3: corruption (crc32, hmac) and masquerade (hmac). The configured field is mandatory, others refused."""
    present = [f for f in wire.INTEGRITY_FIELDS if f in raw]
    expected = [] if source.integrity == "none" else [source.integrity]
    if present != expected:
        raise _Reject(Reason.INTEGRITY_MISSING,
                      f"source {source.id} is configured {source.integrity!r}; claim carries {present or 'none'}")
    if source.integrity == "none":
        return
    value = raw[source.integrity]
    well_formed = (isinstance(value, str) and len(value) == wire.INTEGRITY_LENGTH[source.integrity]
                   and value.isascii())
    if source.integrity == "crc32":
        if not (well_formed and _hmac.compare_digest(value, wire.crc32_hex(canonical))):
            raise _Reject(Reason.CRC_MISMATCH, f"crc32 does not match the claim of {source.id}")
    elif not (well_formed and _hmac.compare_digest(value, wire.hmac_hex(canonical, source.key))):
        # C4: the key shows only as its fingerprint, and the expected seal never shows at all.
        raise _Reject(Reason.HMAC_MISMATCH, f"hmac does not match the claim of {source.id} (key "
                      f"{wire.key_fingerprint(source.key)[:23]})")


def _check_time(t_ns: int, now: int, ttl_ns: int, cfg: CellConfig) -> None:
    if t_ns - now > cfg.timing.skew_ns:
        raise _Reject(Reason.FUTURE_TIMESTAMP, f"t_ns is {t_ns - now} ns ahead of now (skew bound "
                      f"{cfg.timing.skew_ns} ns)")
    if now - min(t_ns, now) >= ttl_ns:
        raise _Reject(Reason.DELAYED, f"claim is {now - t_ns} ns old on arrival (TTL {ttl_ns} ns)")


def _check_sequence(epoch: int, seq: int, t_ns: int, memory: SequenceMemory | None) -> None:
    """C3 and DESIGN §3 "Claims": seq strictly increases within an epoch, t_ns strictly increases per source.

    The sampling time is on the one host clock, so it must exceed the source's newest accepted t_ns within an
    epoch and across epochs: a second snapshot "of the same instant", or a restarted adapter re-sending an old
    frame under a new epoch, is resequencing, never a replacement (issue 11 item 4).
    """
    if memory is None:
        return  # a first claim
    if epoch < memory.epoch:
        raise _Reject(Reason.EPOCH_BACKWARDS, f"epoch {epoch} after epoch {memory.epoch}")
    if epoch == memory.epoch:
        if seq == memory.seq:
            raise _Reject(Reason.SEQ_REPEATED, f"seq {seq} repeated")
        if seq < memory.seq:
            raise _Reject(Reason.SEQ_OUT_OF_ORDER, f"seq {seq} after seq {memory.seq}")
    # epoch > memory.epoch re-bases the sequence (logged by the arbiter), never the clock.
    if t_ns <= memory.t_ns:
        raise _Reject(Reason.TIME_BACKWARDS, f"seq {seq} sampled at t_ns {t_ns}, not after the newest accepted claim "
                      f"of this source (epoch {memory.epoch}, seq {memory.seq}) at t_ns {memory.t_ns}")


# --- field readers --------------------------------------------------------------------------------------------
def _table(value: Any, path: str, allowed: set[str] | None = None, required: set[str] = frozenset()) -> Mapping:
    if not isinstance(value, Mapping):
        raise _Reject(Reason.SCHEMA, f"{path} must be an object")
    if allowed is not None:
        unknown = set(value) - allowed
        if unknown:
            raise _Reject(Reason.SCHEMA, f"unknown field {path}.{sorted(unknown)[0]}")
    missing = required - set(value)
    if missing:
        raise _Reject(Reason.SCHEMA, f"missing field {path}.{sorted(missing)[0]}")
    return value


def _int(data: Mapping, key: str, lo: int, hi: int, path: str = "") -> int:
    value = data.get(key)
    if not isinstance(value, int) or isinstance(value, bool):
        raise _Reject(Reason.SCHEMA, f"{path}{key} must be an integer")
    if not lo <= value <= hi:
        raise _Reject(Reason.BOUNDS, f"{path}{key} = {value} outside {lo}..{hi}")
    return value


def _decimal(data: Mapping, key: str, lo: int, hi: int) -> int:
    """A 64-bit integer carried as a decimal string: optional '-', no leading zeros, at most 19 digits."""
    text = data.get(key)
    if not isinstance(text, str):
        raise _Reject(Reason.SCHEMA, f"{key} must be a decimal string")
    digits = text[1:] if text.startswith("-") else text
    if not (digits.isascii() and digits.isdigit() and (digits == "0" or digits[0] != "0") and text != "-0"):
        raise _Reject(Reason.SCHEMA, f"{key} must be a decimal string (digits, optional '-', no leading zeros)")
    if len(digits) > 19:
        raise _Reject(Reason.BOUNDS, f"{key} has {len(digits)} digits, outside {lo}..{hi}")
    value = int(text)
    if not lo <= value <= hi:
        raise _Reject(Reason.BOUNDS, f"{key} = {value} outside {lo}..{hi}")
    return value


def _num(value: Any, path: str, lo: float, hi: float) -> float:
    if not isinstance(value, (int, float)) or isinstance(value, bool):
        raise _Reject(Reason.SCHEMA, f"{path} must be a number")
    value = float(value)
    if not math.isfinite(value):
        raise _Reject(Reason.BOUNDS, f"{path} must be finite")
    if not lo <= value <= hi:
        raise _Reject(Reason.BOUNDS, f"{path} = {value} outside {lo}..{hi}")
    return value


def _text(value: Any, path: str, max_len: int) -> str:
    if not isinstance(value, str) or not 0 < len(value) <= max_len:
        raise _Reject(Reason.BOUNDS if isinstance(value, str) else Reason.SCHEMA,
                      f"{path} must be a string of 1..{max_len} characters")
    return value


def _bool(value: Any, path: str) -> bool:
    if not isinstance(value, bool):
        raise _Reject(Reason.SCHEMA, f"{path} must be true or false")
    return value


def _list(value: Any, path: str, max_len: int, min_len: int = 0) -> list:
    if not isinstance(value, list):
        raise _Reject(Reason.SCHEMA, f"{path} must be a list")
    if not min_len <= len(value) <= max_len:
        raise _Reject(Reason.BOUNDS, f"{path} has {len(value)} entries, allowed {min_len}..{max_len}")
    return value


def _point(value: Any, path: str, cfg: CellConfig) -> tuple[float, float]:
    pair = _list(value, path, 2, 2)
    g = cfg.grid
    return (_num(pair[0], f"{path}[0]", g.xmin, g.xmax), _num(pair[1], f"{path}[1]", g.ymin, g.ymax))


def _mask(value: Any, path: str, cfg: CellConfig) -> int:
    try:
        return cfg.grid.parse_mask(value)
    except ValueError as exc:
        raise _Reject(Reason.BOUNDS if isinstance(value, str) else Reason.SCHEMA, f"{path}: {exc}") from None


def _meta(raw: Mapping) -> int | None:
    """Informational only (never read for a decision), but bounded like everything else; optional, and when
    present an object ("meta": null is refused like any other non-object)."""
    if "meta" not in raw:
        return None
    meta = _table(raw["meta"], "meta", META_KEYS)
    if "adapter" in meta:
        _text(meta["adapter"], "meta.adapter", 64)
    if "frame" in meta:
        _int(meta, "frame", 0, wire.MAX_SAFE_INTEGER, "meta.")
    if "processing_ns" in meta:
        return _int(meta, "processing_ns", 0, 3_600 * 10**9, "meta.")
    return None


# --- bodies ---------------------------------------------------------------------------------------------------
OBJECT_KEYS = {"id", "footprint", "radius", "velocity", "class", "human_evidence", "cells", "visible"}


def _objects_body(body: Mapping, cfg: CellConfig) -> ObjectSnapshot:
    _table(body, "body", {"coverage", "objects"}, {"coverage", "objects"})
    coverage = _mask(body["coverage"], "body.coverage", cfg)
    entries = _list(body["objects"], "body.objects", cfg.limits.max_objects)
    objects, seen = [], set()
    for i, entry in enumerate(entries):
        obj = _object(entry, f"body.objects[{i}]", cfg, coverage)
        if obj.ident in seen:
            raise _Reject(Reason.SCHEMA, f"body.objects[{i}].id {obj.ident!r} repeated")
        seen.add(obj.ident)
        objects.append(obj)
    return ObjectSnapshot(coverage, tuple(objects))


def _object(entry: Any, path: str, cfg: CellConfig, coverage: int) -> DetectedObject:
    lim = cfg.limits
    o = _table(entry, path, OBJECT_KEYS, {"id", "footprint", "class"})
    ident = _text(o["id"], f"{path}.id", lim.max_id_len)
    points = [_point(p, f"{path}.footprint[{j}]", cfg)
              for j, p in enumerate(_list(o["footprint"], f"{path}.footprint", lim.max_points, 1))]
    radius = _num(o.get("radius", 0.0), f"{path}.radius", 0.0, lim.max_radius_m)
    vel = _list(o.get("velocity", [0.0, 0.0]), f"{path}.velocity", 2, 2)
    velocity = (_num(vel[0], f"{path}.velocity[0]", -lim.max_object_speed_mps, lim.max_object_speed_mps),
                _num(vel[1], f"{path}.velocity[1]", -lim.max_object_speed_mps, lim.max_object_speed_mps))
    if math.hypot(*velocity) > lim.max_object_speed_mps:
        raise _Reject(Reason.BOUNDS, f"{path}.velocity exceeds {lim.max_object_speed_mps} m/s")
    cls = o["class"]
    if cls not in wire.OBJECT_CLASSES:
        raise _Reject(Reason.SCHEMA, f"{path}.class must be one of {wire.OBJECT_CLASSES}")
    human = _bool(o.get("human_evidence", False), f"{path}.human_evidence")
    cells = _mask(o["cells"], f"{path}.cells", cfg) if "cells" in o else 0
    if cells & ~coverage:
        raise _Reject(Reason.BOUNDS, f"{path}.cells must lie inside body.coverage")
    body = Shape.hull(points, radius)
    visible = _visible(o["visible"], f"{path}.visible", cfg, body) if "visible" in o else None
    return DetectedObject(ident, body, velocity, cls, human, cells, visible)


def _visible(value: Any, path: str, cfg: CellConfig, body: Shape) -> Shape:
    """H4: the surface the sensor saw directly; the footprint may extend it by hidden depth, never the reverse."""
    points = [_point(p, f"{path}[{j}]", cfg) for j, p in enumerate(_list(value, path, cfg.limits.max_points, 1))]
    visible = Shape.hull(points)
    if not contains(body, visible):
        raise _Reject(Reason.BOUNDS, f"{path} must lie within the footprint")
    return visible


def _tags_body(body: Mapping, cfg: CellConfig) -> TagSnapshot:
    _table(body, "body", {"tags"}, {"tags"})
    readings = []
    for i, entry in enumerate(_list(body["tags"], "body.tags", cfg.limits.max_tags)):
        path = f"body.tags[{i}]"
        t = _table(entry, path, {"tag", "position", "dispersion"}, {"tag", "position", "dispersion"})
        x, y = _point(t["position"], f"{path}.position", cfg)
        dispersion = _num(t["dispersion"], f"{path}.dispersion", 1e-6, 10.0)
        readings.append(TagReading(_text(t["tag"], f"{path}.tag", cfg.limits.max_id_len), x, y, dispersion))
    if len({r.tag for r in readings}) != len(readings):
        raise _Reject(Reason.SCHEMA, "body.tags repeats a tag")
    return TagSnapshot(tuple(readings))


def _count_body(body: Mapping, cfg: CellConfig) -> PeopleCount:
    _table(body, "body", {"count", "rezero"}, {"count"})
    return PeopleCount(_int(body, "count", 0, cfg.limits.max_people, "body."),
                       _bool(body.get("rezero", False), "body.rezero"))


MACHINE_KEYS = {"position", "heading_rad", "velocity", "yaw_rate_rps"}
# A non-holonomic machine moves along its heading, forwards or backwards; wheel slip and the controller's own
# estimation make the reported direction differ by a little. Beyond this angle the report is kinematically
# impossible for the configured machine and is refused (issue 11 item 10: the braking stretch follows the velocity).
NONHOLONOMIC_ANGLE_TOL_RAD = 0.05   # about 2.9 degrees
MAX_YAW_RATE_RPS = 10.0             # the bound when no [machine] is configured (config's own upper bound)


def _machine_body(body: Mapping, cfg: CellConfig) -> MachineReport:
    _table(body, "body", MACHINE_KEYS, MACHINE_KEYS)
    x, y = _point(body["position"], "body.position", cfg)
    heading = _num(body["heading_rad"], "body.heading_rad", -4 * math.pi, 4 * math.pi)
    limit = cfg.limits.max_object_speed_mps
    vel = _list(body["velocity"], "body.velocity", 2, 2)
    velocity = (_num(vel[0], "body.velocity[0]", -limit, limit), _num(vel[1], "body.velocity[1]", -limit, limit))
    if math.hypot(*velocity) > limit:
        raise _Reject(Reason.BOUNDS, f"body.velocity exceeds {limit} m/s")
    spec = cfg.machine
    max_yaw = spec.max_yaw_rate_rps if spec is not None else MAX_YAW_RATE_RPS
    yaw_rate = _num(body["yaw_rate_rps"], "body.yaw_rate_rps", -max_yaw, max_yaw)
    if spec is not None and not spec.holonomic:
        _check_along_heading(velocity, heading, spec.standstill_tolerance_mps)
    return MachineReport(x, y, heading, velocity, yaw_rate)


def _check_along_heading(velocity: tuple[float, float], heading: float, standstill_mps: float) -> None:
    """A non-holonomic machine's velocity lies along +-heading within NONHOLONOMIC_ANGLE_TOL_RAD.

    Below the standstill tolerance the direction of a near-zero velocity is noise and is not judged.
    """
    along = velocity[0] * math.cos(heading) + velocity[1] * math.sin(heading)
    across = -velocity[0] * math.sin(heading) + velocity[1] * math.cos(heading)
    if math.hypot(along, across) <= standstill_mps:
        return
    if abs(across) > math.tan(NONHOLONOMIC_ANGLE_TOL_RAD) * abs(along):
        raise _Reject(Reason.BOUNDS, f"body.velocity points {math.degrees(math.atan2(abs(across), abs(along))):.1f} "
                      f"degrees away from +-heading; this machine is not holonomic (tolerance "
                      f"{NONHOLONOMIC_ANGLE_TOL_RAD} rad)")


_BODY = {"objects": _objects_body, "tags": _tags_body, "people_count": _count_body, "machine_state": _machine_body}
