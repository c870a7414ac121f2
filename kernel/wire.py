"""The claim wire format, version 1 (docs/WIRE_FORMAT.md): canonical bytes, integrity seals, claim builders.

Adapters use the builders to produce plain dicts; the kernel never trusts them (kernel.validate checks every field).

The canonical form is RFC 8785 (JSON Canonicalization Scheme), written here with the standard library only and
bounded while it is written (C4): sizes, lengths, nesting depth and integer magnitudes are checked node by node
before a node is converted or formatted, and the walk stops at the first node beyond a bound, so the work done on a
hostile claim never exceeds the work on a valid claim of the bounded size. 64-bit quantities (``t_ns``, ``seq``)
travel as decimal strings, so every JSON parser keeps them exact and every number on the wire is an I-JSON integer
(|n| <= 2^53 - 1) or a finite double, which is the domain where RFC 8785 is exact.
"""
from __future__ import annotations

import hashlib
import hmac as _hmac
import json
import math
import zlib
from dataclasses import dataclass
from json.encoder import encode_basestring as _json_string  # escapes exactly as RFC 8785 / ECMAScript requires
from typing import Any, Iterable, Mapping

SCHEMA = "safeconfirm.claim"
VERSION = 1
KINDS = ("objects", "tags", "people_count", "machine_state")
INTEGRITY_MODES = ("hmac", "crc32", "none")
INTEGRITY_FIELDS = ("hmac", "crc32")
INTEGRITY_LENGTH = {"crc32": 8, "hmac": 64}
OBJECT_CLASSES = ("human", "vehicle", "machine", "unknown")
MAX_SAFE_INTEGER = 2**53 - 1     # I-JSON (RFC 7493): the integers every JSON parser keeps exactly
MAX_DEPTH = 6                    # claim > body > objects > object > footprint > point: nothing on the wire is deeper
MAX_KEYS = 16                    # the widest object on the wire (the envelope) has 10 fields
MAX_KEY_LENGTH = 32


class WireError(ValueError):
    """A value that has no canonical form within the bounds. ``bounds`` is True for a size, length, depth or
    magnitude beyond its bound (reason BOUNDS), False for something that is not JSON at all (reason SCHEMA)."""

    def __init__(self, detail: str, bounds: bool, path: str = ""):
        super().__init__(f"{path}: {detail}" if path else detail)
        self.detail, self.bounds, self.path = detail, bounds, path

    def at(self, step: str) -> "WireError":
        return WireError(self.detail, self.bounds, step + self.path)


@dataclass(frozen=True)
class WireBounds:
    """The bounds the canonical walk enforces; the kernel derives them from the cell's [limits] (kernel.validate)."""

    max_bytes: int                   # canonical size of the claim without its integrity field
    max_list: int                    # entries of any one list
    max_string: int                  # characters of any one string
    max_depth: int = MAX_DEPTH
    max_keys: int = MAX_KEYS


# What an adapter may seal when it does not know the cell's limits: generous, but still bounded.
PRODUCER_BOUNDS = WireBounds(max_bytes=16 * 2**20, max_list=2**20, max_string=2**22)


def canonical_bytes(claim: Mapping[str, Any], bounds: WireBounds = PRODUCER_BOUNDS) -> bytes:
    """The bytes an integrity value covers: RFC 8785 canonical JSON of the claim without its integrity field.

    Raises WireError (a ValueError) naming the first node that is not JSON or lies beyond ``bounds``.
    """
    if not isinstance(claim, dict):
        raise WireError("a claim must be a JSON object", bounds=False)
    body = {k: v for k, v in claim.items() if k not in INTEGRITY_FIELDS}
    return _CanonicalWriter(bounds).value(body, 1).encode("utf-8")


class _CanonicalWriter:
    """RFC 8785 serialisation with a bound checked at every node, before the node is converted (C4).

    ``size`` counts the UTF-8 bytes written so far (each scalar, bracket and separator once), so the walk stops
    within one node of ``max_bytes``; a container is checked for its length and depth before any child is visited.
    """

    def __init__(self, bounds: WireBounds):
        self.bounds, self.size = bounds, 0

    def grow(self, n: int) -> None:
        self.size += n
        if self.size > self.bounds.max_bytes:
            raise WireError(f"canonical form longer than {self.bounds.max_bytes} bytes", bounds=True)

    def value(self, v: Any, depth: int) -> str:
        kind = type(v)
        if kind is float:
            text = number_text(v)
        elif kind is str:
            text = self.string(v)
        elif kind is list:
            return self.array(v, depth)
        elif kind is dict:
            return self.object(v, depth)
        elif v is None:
            text = "null"
        elif v is True or v is False:
            text = "true" if v else "false"
        elif isinstance(v, int):
            # Compared, never converted: a 5,000-digit integer costs one comparison (C4).
            if not -MAX_SAFE_INTEGER <= v <= MAX_SAFE_INTEGER:
                raise WireError("integer beyond +-(2^53 - 1); 64-bit values travel as decimal strings", bounds=True)
            text = str(int(v))
        elif isinstance(v, float):
            text = number_text(float(v))
        elif isinstance(v, str):
            return self.string(str(v))      # string() counts its own bytes, as for a plain str
        else:   # tuples, sets, bytes, list and dict subclasses, objects: not what a JSON parser produces
            raise WireError(f"a {type(v).__name__} is not a JSON value", bounds=False)
        if kind is not str:
            self.grow(len(text))
        return text

    def string(self, s: str) -> str:
        if len(s) > self.bounds.max_string:
            raise WireError(f"string of {len(s)} characters, more than {self.bounds.max_string}", bounds=True)
        text = _json_string(s)
        if text.isascii():
            self.grow(len(text))
        else:
            try:
                self.grow(len(text.encode("utf-8")))
            except UnicodeEncodeError:
                raise WireError("string is not valid Unicode (a lone surrogate)", bounds=False) from None
        return text

    def array(self, items: list, depth: int) -> str:
        self.nest(depth)
        if len(items) > self.bounds.max_list:
            raise WireError(f"list of {len(items)} entries, more than {self.bounds.max_list}", bounds=True)
        if len(items) == 2 and type(items[0]) is float and type(items[1]) is float:   # a point: the common case
            try:
                text = "[" + number_text(items[0]) + "," + number_text(items[1]) + "]"
            except WireError:
                pass      # NaN or Infinity: the general path below names the entry
            else:
                self.grow(len(text))
                return text
        self.grow(2 + max(len(items) - 1, 0))               # brackets and commas
        parts = []
        inner = depth + 1 <= self.bounds.max_depth
        for i, item in enumerate(items):
            if inner and type(item) is list and len(item) == 2 and type(item[0]) is float \
                    and type(item[1]) is float:              # a footprint's point, inline (the bulk of a claim)
                try:
                    text = "[" + number_text(item[0]) + "," + number_text(item[1]) + "]"
                except WireError:
                    pass      # NaN or Infinity: the general path names the entry
                else:
                    self.grow(len(text))
                    parts.append(text)
                    continue
            try:
                parts.append(self.value(item, depth + 1))
            except WireError as exc:
                raise exc.at(f"[{i}]") from None
        return "[" + ",".join(parts) + "]"

    def object(self, members: dict, depth: int) -> str:
        self.nest(depth)
        if len(members) > self.bounds.max_keys:
            raise WireError(f"object of {len(members)} fields, more than {self.bounds.max_keys}", bounds=True)
        for key in members:
            if not isinstance(key, str):
                raise WireError(f"a field name must be a string, not a {type(key).__name__}", bounds=False)
            if not (0 < len(key) <= MAX_KEY_LENGTH and key.isascii()):
                raise WireError(f"field names are 1..{MAX_KEY_LENGTH} ASCII characters", bounds=False)
        self.grow(2 + 2 * len(members) - (1 if members else 0))   # braces, colons and commas
        parts = []
        # RFC 8785 sorts by UTF-16 code units; for ASCII names that is the order of str comparison.
        for key in sorted(members):
            name = self.string(key)
            try:
                parts.append(name + ":" + self.value(members[key], depth + 1))
            except WireError as exc:
                raise exc.at(f".{key}") from None
        return "{" + ",".join(parts) + "}"

    def nest(self, depth: int) -> None:
        if depth > self.bounds.max_depth:
            raise WireError(f"nested more than {self.bounds.max_depth} deep", bounds=True)


def number_text(x: float) -> str:
    """A finite double as RFC 8785 writes it (ECMAScript Number.prototype.toString: shortest round-trip digits).

    Python's repr gives the same shortest digits; only the layout differs: ECMAScript writes integral values without
    ".0" and uses an exponent only outside 1e-7 < |x| < 1e21.
    """
    text = repr(x)
    if "e" not in text and "n" not in text:          # 1e-4 <= |x| < 1e16 or 0 ("inf", "nan" hold an n)
        if text.endswith(".0"):                       # the layouts agree but for ".0"
            return "0" if text == "-0.0" else text[:-2]
        return text
    if not math.isfinite(x):
        raise WireError("NaN and Infinity are not JSON numbers", bounds=False)
    sign, text = ("-", text[1:]) if text[0] == "-" else ("", text)
    mantissa, exponent = text.split("e")
    digits = mantissa.replace(".", "")
    k, n = len(digits), int(exponent) + 1             # x = 0.digits x 10^n
    if k <= n <= 21:
        out = digits + "0" * (n - k)
    elif 0 < n <= 21:
        out = digits[:n] + "." + digits[n:]
    elif -6 < n <= 0:
        out = "0." + "0" * -n + digits
    else:
        e = n - 1
        out = (digits if k == 1 else digits[0] + "." + digits[1:]) + ("e+" if e > 0 else "e-") + str(abs(e))
    return sign + out


def decimal(value: int) -> str:
    """A 64-bit integer (t_ns, seq) as it travels: a decimal string, exact in every JSON parser."""
    if isinstance(value, bool) or not isinstance(value, int):
        raise ValueError(f"expected an integer, got {type(value).__name__}")
    return str(value)


def parse_datagram(data: bytes, max_bytes: int) -> dict:
    """One datagram's bytes -> the claim dict ``Arbiter.submit`` takes (the live ``serve`` uses this).

    Strict and bounded (C4): the size is checked before anything is decoded; UTF-8 only; NaN, Infinity and
    duplicate field names are refused (the canonical form could not represent them, and a duplicate lets two
    readers see two claims); numbers of more than 17 digits are refused before conversion; nesting is bounded by
    the parser's recursion limit here and to MAX_DEPTH by validation. Raises WireError.
    """
    if not isinstance(data, (bytes, bytearray, memoryview)):
        raise WireError(f"a datagram is bytes, not a {type(data).__name__}", bounds=False)
    if len(data) > max_bytes:
        raise WireError(f"datagram of {len(data)} bytes, more than {max_bytes}", bounds=True)
    try:
        text = bytes(data).decode("utf-8")
        value = json.loads(text, object_pairs_hook=_unique_fields, parse_constant=_no_constant,
                           parse_int=_bounded_int, parse_float=_finite_float)
    except WireError:
        raise
    except RecursionError:
        raise WireError(f"nested more than {MAX_DEPTH} deep", bounds=True) from None
    except (UnicodeDecodeError, json.JSONDecodeError) as exc:
        raise WireError(f"not UTF-8 JSON: {str(exc)[:120]}", bounds=False) from None
    if not isinstance(value, dict):
        raise WireError("a claim must be a JSON object", bounds=False)
    return value


def _unique_fields(pairs: list) -> dict:
    out = dict(pairs)
    if len(out) != len(pairs):
        seen: set = set()
        duplicate = next(k for k, _ in pairs if k in seen or seen.add(k))
        raise WireError(f"field {duplicate[:MAX_KEY_LENGTH]!r} appears twice", bounds=False)
    return out


def _no_constant(name: str):
    raise WireError(f"{name} is not a JSON number", bounds=False)


def _bounded_int(text: str) -> int:
    if len(text.lstrip("-")) > 17:
        raise WireError("integer of more than 17 digits; 64-bit values travel as decimal strings", bounds=True)
    return int(text)


def _finite_float(text: str) -> float:
    if len(text) > 64:
        raise WireError("number of more than 64 characters", bounds=True)
    value = float(text)
    if not math.isfinite(value):
        raise WireError(f"number {text} is beyond the range of a double", bounds=True)
    return value


def crc32_of(claim: Mapping[str, Any], bounds: WireBounds = PRODUCER_BOUNDS) -> str:
    return crc32_hex(canonical_bytes(claim, bounds))


def hmac_of(claim: Mapping[str, Any], key: bytes, bounds: WireBounds = PRODUCER_BOUNDS) -> str:
    return hmac_hex(canonical_bytes(claim, bounds), key)


def crc32_hex(canonical: bytes) -> str:
    return format(zlib.crc32(canonical) & 0xFFFFFFFF, "08x")


def hmac_hex(canonical: bytes, key: bytes) -> str:
    return _hmac.new(key, canonical, hashlib.sha256).hexdigest()


def key_fingerprint(key: bytes) -> str:
    """What logs, outputs and error texts may show of a key (C4): its SHA-256, never the key."""
    return "sha256:" + hashlib.sha256(key).hexdigest()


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
    """t_ns and seq are integers here and decimal strings on the wire (docs/WIRE_FORMAT.md, 64-bit integers)."""
    claim: dict[str, Any] = {"schema": SCHEMA, "version": VERSION, "kind": kind, "source": source,
                             "epoch": epoch, "seq": decimal(seq), "t_ns": decimal(t_ns), "body": body}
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
