"""The live arbiter's own datagrams (docs/SERVE.md): the sealed reset input and the sealed heartbeat.

Both are canonical JSON (sorted keys, no spaces, ASCII, no NaN) with an ``hmac`` field: HMAC-SHA256, hex, over the
canonical bytes of every other field, with a key from the configuration. Integers are bounded to 0..2**53 so that
any JSON parser keeps them exactly.
"""
from __future__ import annotations

import hashlib
import hmac as _hmac
import json
from dataclasses import dataclass
from typing import Any

RESET_SCHEMA = "safeconfirm.reset"
HEARTBEAT_SCHEMA = "safeconfirm.heartbeat"
VERSION = 1
RESET_MAX_BYTES = 512
HEARTBEAT_MAX_BYTES = 8192
INT_MAX = 2 ** 53


def canonical(body: dict) -> bytes:
    return json.dumps(body, sort_keys=True, separators=(",", ":"), ensure_ascii=True, allow_nan=False).encode()


def seal(body: dict, key: bytes) -> bytes:
    unsealed = {k: v for k, v in body.items() if k != "hmac"}
    mac = _hmac.new(key, canonical(unsealed), hashlib.sha256).hexdigest()
    return canonical({**unsealed, "hmac": mac})


def _bounded_int(v: Any) -> bool:
    return isinstance(v, int) and not isinstance(v, bool) and 0 <= v <= INT_MAX


def _no_constants(name: str):
    raise ValueError(f"{name} is not a JSON number")


def parse_json(raw: bytes, max_bytes: int) -> tuple[Any, str]:
    """(object, "") or (None, reason): the size is checked before anything is parsed."""
    if len(raw) > max_bytes:
        return None, f"TOO_LARGE: {len(raw)} bytes > {max_bytes}"
    try:
        return json.loads(raw, parse_constant=_no_constants), ""
    except RecursionError:
        return None, "NOT_JSON: nested too deep"
    except (ValueError, UnicodeDecodeError) as exc:
        return None, f"NOT_JSON: {str(exc)[:120]}"


def verify(obj: dict, key: bytes) -> bool:
    mac = obj.get("hmac")
    if not isinstance(mac, str) or len(mac) != 64:
        return False
    want = _hmac.new(key, canonical({k: v for k, v in obj.items() if k != "hmac"}), hashlib.sha256).hexdigest()
    return _hmac.compare_digest(mac, want)


def parse_claim(raw: bytes, max_bytes: int) -> tuple[Any, str]:
    """A claim datagram -> (dict, "") or (None, reason). Uses the kernel's strict wire parser
    (``kernel.wire.parse_datagram``: UTF-8, no NaN, no duplicate fields, bounded numbers) where the kernel has one,
    else the bounded JSON parse above. Replay calls the same function, so a verdict replays exactly."""
    from kernel import wire
    parse = getattr(wire, "parse_datagram", None)
    if parse is None:
        return parse_json(raw, max_bytes)
    if len(raw) > max_bytes:
        return None, f"TOO_LARGE: {len(raw)} bytes > {max_bytes}"
    try:
        return parse(raw, max_bytes), ""
    except RecursionError:
        return None, "NOT_JSON: nested too deep"
    except ValueError as exc:          # kernel.wire.WireError is a ValueError
        return None, f"NOT_WIRE: {str(exc)[:120]}"


# --- the reset input: the PLC forwarding the operator's button ------------------------------------------------------
def reset_datagram(source: str, epoch: int, seq: int, pressed: bool, key: bytes) -> bytes:
    return seal({"schema": RESET_SCHEMA, "version": VERSION, "source": source, "epoch": epoch, "seq": seq,
                 "pressed": bool(pressed)}, key)


RESET_FIELDS = {"schema", "version", "source", "epoch", "seq", "pressed", "hmac"}


@dataclass
class ResetMemory:
    epoch: int = -1
    seq: int = -1


def check_reset(raw: bytes, source: str, key: bytes, memory: ResetMemory) -> tuple[bool | None, str]:
    """(pressed, "") for an authentic, newer reset datagram, or (None, reason). The memory advances only on
    success: a replayed, reordered or forged datagram never changes the level."""
    obj, why = parse_json(raw, RESET_MAX_BYTES)
    if obj is None:
        return None, why
    if not isinstance(obj, dict) or set(obj) != RESET_FIELDS:
        return None, "RESET_SCHEMA: fields must be exactly " + ", ".join(sorted(RESET_FIELDS))
    if obj["schema"] != RESET_SCHEMA or obj["version"] != VERSION:
        return None, "RESET_SCHEMA: wrong schema or version"
    if obj["source"] != source:
        return None, "RESET_UNKNOWN_SOURCE: not the configured reset source"
    if not (_bounded_int(obj["epoch"]) and _bounded_int(obj["seq"]) and isinstance(obj["pressed"], bool)):
        return None, "RESET_BOUNDS: epoch and seq must be integers 0..2**53, pressed a boolean"
    if not verify(obj, key):
        return None, "RESET_HMAC_MISMATCH: corruption or masquerade"
    if (obj["epoch"], obj["seq"]) <= (memory.epoch, memory.seq):
        return None, f"RESET_SEQ_NOT_NEWER: ({obj['epoch']}, {obj['seq']}) after ({memory.epoch}, {memory.seq})"
    memory.epoch, memory.seq = obj["epoch"], obj["seq"]
    return obj["pressed"], ""


# --- the heartbeat: one per published output ------------------------------------------------------------------------
HEARTBEAT_REQUIRED = {"schema", "version", "boot_id", "counter", "decision_counter", "trigger", "state", "speed",
                      "energy", "valid_for_ms", "reasons", "serve_reasons", "exceptions", "config_hash", "log_head",
                      "stats", "hmac"}


def heartbeat(fields: dict, key: bytes) -> bytes:
    return seal({"schema": HEARTBEAT_SCHEMA, "version": VERSION, **fields}, key)


def check_heartbeat(raw: bytes, key: bytes, config_hash: str) -> tuple[dict | None, str]:
    """(heartbeat, "") when sealed with the key, of the right schema and configuration; else (None, reason).
    Freshness and the counter are the receiver's memory (workcell/watchdog.py)."""
    obj, why = parse_json(raw, HEARTBEAT_MAX_BYTES)
    if obj is None:
        return None, why
    if not isinstance(obj, dict):
        return None, "NOT_A_HEARTBEAT"
    if not verify(obj, key):
        return None, "HMAC_MISMATCH"
    missing = sorted(HEARTBEAT_REQUIRED - set(obj))
    if missing:
        return None, f"FIELD_MISSING: {missing[0]}"
    if obj["schema"] != HEARTBEAT_SCHEMA or obj["version"] != VERSION:
        return None, "SCHEMA"
    if obj["config_hash"] != config_hash:
        return None, "CONFIG_HASH_MISMATCH"
    if not isinstance(obj["boot_id"], str) or not 0 < len(obj["boot_id"]) <= 64:
        return None, "BOOT_ID"
    if not _bounded_int(obj["counter"]) or not _bounded_int(obj["valid_for_ms"]):
        return None, "BOUNDS: counter and valid_for_ms must be integers 0..2**53"
    if not isinstance(obj["energy"], bool):
        return None, "BOUNDS: energy must be a boolean"
    return obj, ""
