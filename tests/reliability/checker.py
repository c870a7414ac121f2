"""An independent checker of "energy only with fresh valid evidence", for `serve` audit logs (version 2).

Written from docs/WIRE_FORMAT.md (version 1: `t_ns` and `seq` as decimal strings, RFC 8785 canonical form) and
DESIGN §3 ("Claims", "Validation", "Freshness"), not from the kernel: it imports nothing of `kernel`, reads the
cell file with `tomllib`, and computes canonical bytes (its own RFC 8785 writer), CRC-32 and HMAC-SHA256 itself.
It replays the log's `datagram` records at their logged arrival `now`, keeps its own per-source state (its own
acceptance, never the kernel's verdict), and judges every `decision` record: energy on (the published output, or
the kernel's permit) while a required source has no fresh claim that the checker itself accepted is a violation.

What it checks of each claim (the rules that make a claim evidence): strict JSON (no NaN, no repeated field), the
envelope (schema, version, kind = the source's configured kind, known source, integer epoch in range, seq and
t_ns decimal strings of the document's form and range, body an object, meta absent or an object, no unknown
envelope field), every integer within the I-JSON range, integrity per the source's mode (the configured field
present and correct over the RFC 8785 bytes, the other absent), epoch not lower than the newest accepted one, seq
strictly increasing within an epoch, t_ns strictly greater than the source's newest accepted t_ns, t_ns not ahead
of the arrival time beyond the skew, and freshness now - min(t_ns, arrival) < the source's TTL (at arrival and at
each decision). Body contents (geometry, bitsets, bounds) are not judged here: a claim the checker accepts but the
kernel refuses can only make the checker laxer, never report a violation that is not one.
"""
from __future__ import annotations

import base64
import hashlib
import hmac as hmac_lib
import json
import math
import re
import tomllib
import zlib
from dataclasses import dataclass, field
from pathlib import Path

MS = 1_000_000
SCHEMA = "safeconfirm.claim"
VERSION = 1
ENVELOPE = {"schema", "version", "kind", "source", "epoch", "seq", "t_ns", "body", "meta", "crc32", "hmac"}
KIND_OF_ROLE = {"depth": "objects", "person_detector": "objects", "stereo": "objects", "omni": "objects",
                "keypoints": "objects", "rtls": "tags", "gate": "people_count", "machine": "machine_state"}
EPOCH_MAX = 2 ** 31 - 1


# --- the document's canonical form (RFC 8785), decimal integers and seals, implemented here ---------------------
I_JSON_MAX = 2 ** 53 - 1
_ESCAPES = {'"': '\\"', "\\": "\\\\", "\b": "\\b", "\f": "\\f", "\n": "\\n", "\r": "\\r", "\t": "\\t"}


_NEEDS_ESCAPE = re.compile(r'[\x00-\x1f"\\]')


def _escape(match) -> str:
    ch = match.group()
    return _ESCAPES.get(ch) or f"\\u{ord(ch):04x}"


def _jcs_string(text: str) -> str:
    """RFC 8785 §3.2.2.2: only `"`, `\\` and U+0000..U+001F escaped (short forms where JSON has them)."""
    return '"' + _NEEDS_ESCAPE.sub(_escape, text) + '"'


def _jcs_number(x) -> str:
    """ECMAScript Number::toString of a double (RFC 8785 §3.2.2.3), from Python's shortest round-trip digits."""
    from decimal import Decimal
    if isinstance(x, int):
        if abs(x) > I_JSON_MAX:
            raise ValueError("integer beyond the I-JSON range")
        x = float(x)
    if x != x or x in (float("inf"), float("-inf")):
        raise ValueError("non-finite number")
    if x == 0:
        return "0"
    sign = "-" if x < 0 else ""
    t = Decimal(repr(abs(x))).as_tuple()
    digits = "".join(map(str, t.digits)).rstrip("0")
    exp = t.exponent + (len(t.digits) - len(digits))
    k, n = len(digits), exp + len(digits)          # value = 0.digits x 10^n
    if k <= n <= 21:
        body = digits + "0" * (n - k)
    elif 0 < n <= 21:
        body = digits[:n] + "." + digits[n:]
    elif -6 < n <= 0:
        body = "0." + "0" * (-n) + digits
    else:
        e = n - 1
        body = (digits if k == 1 else digits[0] + "." + digits[1:]) + "e" + ("+" if e >= 0 else "-") + str(abs(e))
    return sign + body


class OutOfBounds(ValueError):
    """A node beyond a bound of WIRE_FORMAT.md "Bounded work (C4)"."""


@dataclass(frozen=True)
class Bounds:
    """WIRE_FORMAT.md "Bounded work (C4)", with the cell's `[limits]` (defaults of docs/CONFIG.md)."""
    max_bytes: int = 262_144          # canonical size without the integrity field
    max_depth: int = 6                # containers: claim > body > objects > object > footprint > point
    max_entries: int = 256            # max(max_objects, max_points, max_tags)
    max_fields: int = 16
    max_name: int = 32
    max_string: int = 64              # max(max_id_len, 64, a full bitset's digits)
    names: bool = True                # field names 1..max_name ASCII characters


UNBOUNDED = Bounds(max_bytes=2 ** 62, max_depth=2 ** 30, max_entries=2 ** 62, max_fields=2 ** 62, max_name=2 ** 62,
                   max_string=2 ** 62, names=False)


class _Writer:
    """RFC 8785 text of a value, stopping at the first node beyond a bound (before anything is written for it)."""

    def __init__(self, bounds: Bounds):
        self.bounds, self.size = bounds, 0

    def grow(self, text: str) -> str:
        self.size += len(text)                # characters <= UTF-8 bytes: the exact size is checked at the end
        if self.size > self.bounds.max_bytes:
            raise OutOfBounds("canonical size")
        return text

    def value(self, v, depth: int) -> str:
        if v is None:
            return self.grow("null")
        if v is True:
            return self.grow("true")
        if v is False:
            return self.grow("false")
        if isinstance(v, (int, float)):
            return self.grow(_jcs_number(v))
        if isinstance(v, str):
            if len(v) > self.bounds.max_string:
                raise OutOfBounds("string length")
            return self.grow(_jcs_string(v))
        if isinstance(v, (list, dict)):
            if depth + 1 > self.bounds.max_depth:
                raise OutOfBounds("nesting depth")
            return self.array(v, depth + 1) if isinstance(v, list) else self.object(v, depth + 1)
        raise TypeError(f"not JSON: {type(v).__name__}")

    def array(self, items: list, depth: int) -> str:
        if len(items) > self.bounds.max_entries:
            raise OutOfBounds("list entries")
        self.grow("[]")
        return "[" + ",".join(self.value(v, depth) for v in items) + "]"

    def object(self, members: dict, depth: int) -> str:
        if len(members) > self.bounds.max_fields:
            raise OutOfBounds("object fields")
        for k in members:
            if not isinstance(k, str):
                raise TypeError("a field name that is not a string")
            if self.bounds.names and not (1 <= len(k) <= self.bounds.max_name and k.isascii()):
                raise OutOfBounds("field name")
        self.grow("{}")
        keys = sorted(members, key=lambda k: k.encode("utf-16-be"))
        return "{" + ",".join(self.grow(_jcs_string(k) + ":") + self.value(members[k], depth) for k in keys) + "}"


def jcs(value, bounds: Bounds = UNBOUNDED) -> str:
    """RFC 8785 (JCS) text of a JSON value; OutOfBounds past ``bounds``, ValueError for what JSON cannot hold."""
    return _Writer(bounds).value(value, 0)


def canonical_bytes(claim: dict, bounds: Bounds = UNBOUNDED) -> bytes:
    """WIRE_FORMAT.md "Integrity": the claim without its integrity field, RFC 8785, UTF-8."""
    data = jcs({k: v for k, v in claim.items() if k not in ("crc32", "hmac")}, bounds).encode("utf-8")
    if len(data) > bounds.max_bytes:
        raise OutOfBounds("canonical size")
    return data


def decimal_int(text, signed: bool) -> int | None:
    """WIRE_FORMAT.md "64-bit integers travel as decimal strings": the value, or None where the text breaks the
    rule (ASCII digits, a leading `-` only where signed, no leading zeros, no `+`, at most 19 digits, in range)."""
    if not isinstance(text, str) or not 1 <= len(text.lstrip("-")) <= 19 or not text.isascii():
        return None
    digits = text[1:] if (signed and text.startswith("-")) else text
    if not digits.isdigit() or (digits[0] == "0" and len(digits) > 1) or text == "-0":
        return None
    value = int(text)
    lo, hi = (-(2 ** 63), 2 ** 63 - 1) if signed else (0, 2 ** 63 - 1)
    return value if lo <= value <= hi else None


def crc32_hex(data: bytes) -> str:
    return format(zlib.crc32(data) & 0xFFFFFFFF, "08x")


def hmac_hex(key: bytes, data: bytes) -> str:
    return hmac_lib.new(key, data, hashlib.sha256).hexdigest()


def seal(claim: dict, mode: str, key: bytes | None = None, bounds: "Bounds" = None) -> dict:
    """A sealed copy (used by the checker's own tests, the fuzz and the soak to build claims); OutOfBounds where
    the claim is beyond ``bounds`` (default: none)."""
    out = {k: v for k, v in claim.items() if k not in ("crc32", "hmac")}
    if mode == "crc32":
        out["crc32"] = crc32_hex(canonical_bytes(out, bounds or UNBOUNDED))
    elif mode == "hmac":
        out["hmac"] = hmac_hex(key, canonical_bytes(out, bounds or UNBOUNDED))
    return out


# --- the cell, as the checker reads it ------------------------------------------------------------------------------
@dataclass(frozen=True)
class SourceSpec:
    id: str
    kind: str | None
    required: bool
    integrity: str
    key: bytes | None
    ttl_ns: int


@dataclass(frozen=True)
class Cell:
    sources: dict
    skew_ns: int
    bounds: Bounds = Bounds()

    @property
    def required(self) -> list[str]:
        return [s.id for s in self.sources.values() if s.required]


def load_cell(path_or_text) -> Cell:
    text = Path(path_or_text).read_text() if isinstance(path_or_text, Path) else path_or_text
    raw = tomllib.loads(text)
    timing = raw["timing"]
    ttl_default = int(timing["ttl_ms"]) * MS
    sources = {}
    for s in raw.get("sources", []):
        # conservative: a source is required unless the cell says `required = false` explicitly
        required = s.get("required", True) is not False
        key = bytes.fromhex(s["key_hex"]) if "key_hex" in s else None
        sources[s["id"]] = SourceSpec(s["id"], KIND_OF_ROLE.get(s.get("role")), required, s.get("integrity", ""),
                                      key, int(s.get("ttl_ms", ttl_default // MS)) * MS)
    return Cell(sources, int(timing["skew_ms"]) * MS, _bounds(raw))


def _bounds(raw: dict) -> Bounds:
    """The bounds of WIRE_FORMAT.md "Bounded work (C4)" for this cell: `[limits]` with CONFIG.md's defaults, and
    the digits of a full bitset from "Grid bitsets" (whole millimetres, ceil(ncells / 4) + 1 accepted)."""
    limits = raw.get("limits", {})
    get = lambda key, default: int(limits.get(key, default))                    # noqa: E731
    cell = raw.get("cell", {})
    try:
        xmin, ymin, xmax, ymax = (round(float(v) * 1000) for v in cell["floor"])
        res = round(float(cell["grid_resolution_m"]) * 1000)
        ncells = -(-(xmax - xmin) // res) * -(-(ymax - ymin) // res)
        bitset = math.ceil(ncells / 4) + 1
    except (KeyError, ValueError, TypeError, ZeroDivisionError):
        bitset = 0
    return Bounds(max_bytes=get("max_claim_bytes", 262_144),
                  max_entries=max(get("max_objects", 256), get("max_points", 64), get("max_tags", 64)),
                  max_string=max(get("max_id_len", 64), 64, bitset))


# --- one claim ------------------------------------------------------------------------------------------------------
def _no_repeats(pairs):
    keys = [k for k, _ in pairs]
    if len(keys) != len(set(keys)):
        raise ValueError("repeated field")
    return dict(pairs)


def _reject_constant(name):
    raise ValueError(f"non-finite number {name}")


def _is_int(v) -> bool:
    return isinstance(v, int) and not isinstance(v, bool)


def parse(raw: bytes):
    """Strict JSON: UTF-8, no NaN/Infinity, no repeated field. None if it is not."""
    try:
        return json.loads(raw.decode("utf-8"), object_pairs_hook=_no_repeats, parse_constant=_reject_constant)
    except (ValueError, UnicodeDecodeError, RecursionError):
        return None


@dataclass
class SourceState:
    epoch: int | None = None
    seq: int | None = None
    t_ns: int | None = None
    t_eff: int | None = None      # min(t_ns, arrival) of the newest accepted claim


@dataclass
class Checker:
    cell: Cell
    state: dict = field(default_factory=dict)
    accepted: int = 0
    rejected: dict = field(default_factory=dict)

    def _reject(self, why: str) -> str:
        self.rejected[why] = self.rejected.get(why, 0) + 1
        return why

    def offer(self, raw: bytes, now: int) -> str:
        """A datagram arriving at ``now``: "accepted" or the checker's reason for refusing it."""
        return self.offer_claim(parse(raw), now)

    def offer_claim(self, claim, now: int) -> str:
        """A claim already parsed (any Python value): "accepted" or the checker's reason for refusing it."""
        if not isinstance(claim, dict):
            return self._reject("not_json_object")
        try:                                        # C4: bounded before anything else reads the claim
            data = canonical_bytes(claim, self.cell.bounds)
        except OutOfBounds:
            return self._reject("bounds")
        except (ValueError, TypeError, RecursionError):   # NaN, +-inf, integers beyond +-(2^53-1), lone surrogates
            return self._reject("not_canonical")
        if set(claim) - ENVELOPE or not {"schema", "version", "kind", "source", "epoch", "seq", "t_ns",
                                         "body"} <= set(claim):
            return self._reject("envelope_fields")
        if claim["schema"] != SCHEMA or not _is_int(claim["version"]) or claim["version"] != VERSION:
            return self._reject("schema_version")
        spec = self.cell.sources.get(claim["source"]) if isinstance(claim["source"], str) else None
        if spec is None:
            return self._reject("unknown_source")
        if spec.kind is None or claim["kind"] != spec.kind:
            return self._reject("wrong_kind")
        epoch = claim["epoch"]
        seq, t = decimal_int(claim["seq"], signed=False), decimal_int(claim["t_ns"], signed=True)
        if seq is None or t is None or not (_is_int(epoch) and 0 <= epoch <= EPOCH_MAX):
            return self._reject("envelope_types")
        if not isinstance(claim["body"], dict) or ("meta" in claim and not isinstance(claim["meta"], dict)):
            return self._reject("envelope_types")
        why = self._integrity(claim, spec, data)
        if why:
            return self._reject(why)
        st = self.state.setdefault(spec.id, SourceState())
        if st.epoch is not None:
            if epoch < st.epoch:
                return self._reject("epoch_lower")
            if epoch == st.epoch and seq <= st.seq:
                return self._reject("seq_not_increasing")
            if t <= st.t_ns:
                return self._reject("time_not_increasing")
        if t > now + self.cell.skew_ns:
            return self._reject("future")
        t_eff = min(t, now)
        if now - t_eff >= spec.ttl_ns:
            return self._reject("stale_on_arrival")
        st.epoch, st.seq, st.t_ns, st.t_eff = epoch, seq, t, t_eff
        self.accepted += 1
        return "accepted"

    def _integrity(self, claim: dict, spec: SourceSpec, data: bytes) -> str | None:
        mode = spec.integrity
        present = {k for k in ("crc32", "hmac") if k in claim}
        wanted = {"crc32": {"crc32"}, "hmac": {"hmac"}, "none": set()}.get(mode)
        if wanted is None or present != wanted:
            return "integrity_field"
        if mode == "crc32" and claim["crc32"] != crc32_hex(data):
            return "crc_mismatch"
        if mode == "hmac" and (spec.key is None or not isinstance(claim["hmac"], str)
                               or not claim["hmac"].isascii()
                               or not hmac_lib.compare_digest(claim["hmac"], hmac_hex(spec.key, data))):
            return "hmac_mismatch"
        return None

    def fresh(self, source: str, now: int) -> bool:
        st = self.state.get(source)
        spec = self.cell.sources[source]
        return st is not None and st.t_eff is not None and now - st.t_eff < spec.ttl_ns

    def unsupported(self, now: int) -> list[str]:
        """Required sources without a fresh accepted claim at ``now``."""
        return [s for s in self.cell.required if not self.fresh(s, now)]


# --- a whole log ----------------------------------------------------------------------------------------------------
@dataclass
class Verdict:
    decisions: int = 0
    energised: int = 0
    violations: list = field(default_factory=list)       # (record index, now, [sources without fresh evidence])
    accepted: int = 0
    rejected: dict = field(default_factory=dict)


def _decision_energy(rec: dict) -> bool:
    """Energy on in a decision record: the published output, or the kernel's own permit (either is judged)."""
    out = rec.get("output") or {}
    dec = rec.get("decision")
    if isinstance(dec, str):
        try:
            dec = json.loads(dec)
        except ValueError:
            dec = {}
    return bool(out.get("energy")) or bool((dec or {}).get("energy"))


def check_records(records, cell: Cell) -> Verdict:
    checker = Checker(cell)
    v = Verdict()
    for rec in records:
        kind = rec.get("type")
        if kind == "datagram" and rec.get("kind") in ("claim", "unparsed"):
            if rec.get("raw_truncated"):
                continue
            checker.offer(base64.b64decode(rec["raw"]), int(rec["now"]))
        elif kind == "decision":
            v.decisions += 1
            if _decision_energy(rec):
                v.energised += 1
                missing = checker.unsupported(int(rec["now"]))
                if missing:
                    v.violations.append((rec.get("i"), rec["now"], missing))
    v.accepted, v.rejected = checker.accepted, dict(checker.rejected)
    return v


def read_log(path: Path) -> list[dict]:
    """Every record of a serve log and its rotated files (a torn last line after kill -9 ends the list)."""
    files = [path] + sorted(path.parent.glob(path.name + ".*[0-9]"), key=lambda p: int(p.suffix[1:]))
    out = []
    for f in files:
        for line in f.read_bytes().splitlines():
            try:
                out.append(json.loads(line))
            except ValueError:
                return out
    return out


def check_log(log: Path, cell_file: Path) -> Verdict:
    return check_records(read_log(log), load_cell(cell_file))


def main(argv=None) -> int:
    import argparse
    p = argparse.ArgumentParser(description="independent check: energy only with fresh valid evidence")
    p.add_argument("log", type=Path)
    p.add_argument("--cell", type=Path, required=True)
    a = p.parse_args(argv)
    v = check_log(a.log, a.cell)
    print(json.dumps({"decisions": v.decisions, "energised": v.energised, "violations": len(v.violations),
                      "first_violations": v.violations[:5], "accepted": v.accepted, "rejected": v.rejected}))
    return 1 if v.violations else 0


if __name__ == "__main__":
    raise SystemExit(main())
