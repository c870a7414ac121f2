"""The claim wire format, version 1 (docs/WIRE_FORMAT.md): canonical bytes, integrity seals, claim builders.

Adapters use the builders to produce plain dicts; the kernel never trusts them (kernel.validate checks every field).
"""
from __future__ import annotations

import hashlib
import hmac as _hmac
import json
import math
import zlib
from typing import Any, Iterable, Mapping

SCHEMA = "safeconfirm.claim"
VERSION = 1
KINDS = ("objects", "tags", "people_count", "machine_state")
INTEGRITY_MODES = ("hmac", "crc32", "none")
INTEGRITY_FIELDS = ("hmac", "crc32")
OBJECT_CLASSES = ("human", "vehicle", "machine", "unknown")


def canonical_bytes(claim: Mapping[str, Any]) -> bytes:
    """The bytes an integrity value covers: canonical JSON of the claim without its integrity field."""
    body = {k: v for k, v in claim.items() if k not in INTEGRITY_FIELDS}
    return json.dumps(body, sort_keys=True, separators=(",", ":"), ensure_ascii=True, allow_nan=False).encode()


def crc32_of(claim: Mapping[str, Any]) -> str:
    return format(zlib.crc32(canonical_bytes(claim)) & 0xFFFFFFFF, "08x")


def hmac_of(claim: Mapping[str, Any], key: bytes) -> str:
    return _hmac.new(key, canonical_bytes(claim), hashlib.sha256).hexdigest()


def seal(claim: dict[str, Any], mode: str, key: bytes | None = None) -> dict[str, Any]:
    """Return a copy of ``claim`` carrying the integrity value that ``mode`` names."""
    if mode not in INTEGRITY_MODES:
        raise ValueError(f"integrity mode must be one of {INTEGRITY_MODES}, not {mode!r}")
    sealed = {k: v for k, v in claim.items() if k not in INTEGRITY_FIELDS}
    if mode == "crc32":
        sealed["crc32"] = crc32_of(sealed)
    elif mode == "hmac":
        if not key:
            raise ValueError("hmac integrity needs a key")
        sealed["hmac"] = hmac_of(sealed, key)
    return sealed


def envelope(kind: str, source: str, epoch: int, seq: int, t_ns: int, body: dict[str, Any],
             meta: Mapping[str, Any] | None = None) -> dict[str, Any]:
    claim: dict[str, Any] = {"schema": SCHEMA, "version": VERSION, "kind": kind, "source": source,
                             "epoch": epoch, "seq": seq, "t_ns": t_ns, "body": body}
    if meta:
        claim["meta"] = dict(meta)
    return claim


def object_entry(obj_id: str, footprint: Iterable[Iterable[float]], cls: str = "unknown", *,
                 radius: float = 0.0, velocity: Iterable[float] = (0.0, 0.0), human_evidence: bool = False,
                 cells: str | None = None, visible: Iterable[Iterable[float]] | None = None) -> dict[str, Any]:
    """visible: the part of the footprint the sensor saw directly (H4); the footprint may extend it."""
    entry: dict[str, Any] = {"id": obj_id, "footprint": [[float(x), float(y)] for x, y in footprint],
                             "class": cls, "radius": float(radius),
                             "velocity": [float(v) for v in velocity], "human_evidence": bool(human_evidence)}
    if cells is not None:
        entry["cells"] = cells
    if visible is not None:
        entry["visible"] = [[float(x), float(y)] for x, y in visible]
    return entry


def objects_claim(source: str, epoch: int, seq: int, t_ns: int, coverage: str,
                  objects: Iterable[Mapping[str, Any]], meta: Mapping[str, Any] | None = None) -> dict[str, Any]:
    return envelope("objects", source, epoch, seq, t_ns,
                    {"coverage": coverage, "objects": [dict(o) for o in objects]}, meta)


def tags_claim(source: str, epoch: int, seq: int, t_ns: int,
               tags: Iterable[tuple[str, float, float, float]],
               meta: Mapping[str, Any] | None = None) -> dict[str, Any]:
    """tags: (tag id, x, y, dispersion) in the cell frame."""
    body = {"tags": [{"tag": t, "position": [float(x), float(y)], "dispersion": float(d)} for t, x, y, d in tags]}
    return envelope("tags", source, epoch, seq, t_ns, body, meta)


def people_count_claim(source: str, epoch: int, seq: int, t_ns: int, count: int, rezero: bool = False,
                       meta: Mapping[str, Any] | None = None) -> dict[str, Any]:
    return envelope("people_count", source, epoch, seq, t_ns, {"count": int(count), "rezero": bool(rezero)}, meta)


def machine_state_claim(source: str, epoch: int, seq: int, t_ns: int, x: float, y: float, heading_rad: float,
                        velocity: Iterable[float], yaw_rate_rps: float = 0.0,
                        meta: Mapping[str, Any] | None = None) -> dict[str, Any]:
    """velocity: (vx, vy) in the cell frame (m/s), beside the body's heading; yaw rate counter-clockwise."""
    vx, vy = velocity
    body = {"position": [float(x), float(y)], "heading_rad": float(heading_rad),
            "velocity": [float(vx), float(vy)], "yaw_rate_rps": float(yaw_rate_rps)}
    return envelope("machine_state", source, epoch, seq, t_ns, body, meta)


def along_heading(heading_rad: float, speed_mps: float) -> tuple[float, float]:
    """The velocity of a machine moving at ``speed_mps`` along its heading (negative: backwards)."""
    return (speed_mps * math.cos(heading_rad), speed_mps * math.sin(heading_rad))
