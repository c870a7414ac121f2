"""docs/conformance/: the wire format's test vectors (issue 11 item 6), checked against the kernel and against an
independent RFC 8785 implementation (the ``rfc8785`` package), zlib's CRC-32 and the standard library's HMAC.

The expected verdicts below are written by hand from docs/WIRE_FORMAT.md and DESIGN §3; ``build()`` refuses to
write a vector the kernel disagrees with. Regenerate the committed file after a deliberate format change with
``python -m tests.kernel.test_wire_conformance``; the drift test fails until then.
"""
from __future__ import annotations

import copy
import hashlib
import hmac
import json
import struct
import zlib
from pathlib import Path

import pytest
import rfc8785

from kernel import Arbiter, CellConfig
from kernel import wire
from models.grid import Grid, format_mask

ROOT = Path(__file__).resolve().parents[2]
VECTORS = ROOT / "docs" / "conformance" / "vectors.json"
SCHEMA = ROOT / "docs" / "conformance" / "claim.schema.json"
MS = 1_000_000
CAM_KEY = "4f1c" * 8
GATE_KEY = "a17e" * 8
TAG_KEY = "7a65" * 8
AGV_KEY = "c0de" * 8

TIMING = """
[timing]
ttl_ms = 200
loss_timeout_ms = 1000
hold_ms = 1000
max_cycle_ms = 50
skew_ms = 10
output_latency_ms = 10
stopping_time_ms = 300
perception_delay_ms = 100

[speeds]
safe = 1.0
warn = 0.5

[approach]
kind = "horizontal"
S_R_mm = 540
S_T_mm = 100
S_W_mm = 50
"""

ZONES_CELL = f"""schema_version = 1
name = "conformance-zones"
profile = "zones"
{TIMING}
[cell]
floor = [-3.45, -3.0, 3.45, 3.0]
grid_resolution_m = 0.3

[[zones]]
name = "danger"
kind = "danger"
circle = [0.0, 0.0, 3.2]

[[zones]]
name = "warning"
kind = "warning"
circle = [0.0, 0.0, 4.5]

[[sources]]
id = "cam1"
role = "depth"
integrity = "crc32"
masquerade_withdrawn_reason = "a conformance example of a crc32 source: corruption detected, masquerade not"

[[sources]]
id = "cam2"
role = "depth"
integrity = "hmac"
key_hex = "{CAM_KEY}"

[[sources]]
id = "gate1"
role = "gate"
integrity = "hmac"
key_hex = "{GATE_KEY}"

[[sources]]
id = "tag1"
role = "rtls"
required = false
integrity = "hmac"
key_hex = "{TAG_KEY}"
"""

BLOCKADE_CELL = f"""schema_version = 1
name = "conformance-blockade"
profile = "blockade"
{TIMING}
[cell]
floor = [0.0, 0.0, 12.0, 8.0]
grid_resolution_m = 0.25
self_tolerance_m = 0.1

[people]
approach_speed_mps = 1.6
response_time_ms = 670
warning_margin_m = 1.0

[machine]
source = "agv"
length_m = 0.9
width_m = 0.6
max_speed_mps = 1.0
reaction_time_ms = 1000
deceleration_mps2 = 0.5

[[sources]]
id = "cam1"
role = "depth"
integrity = "crc32"
masquerade_withdrawn_reason = "a conformance example of a crc32 source: corruption detected, masquerade not"

[[sources]]
id = "agv"
role = "machine"
integrity = "hmac"
key_hex = "{AGV_KEY}"
"""

KEYS = {"cam2": CAM_KEY, "gate1": GATE_KEY, "tag1": TAG_KEY, "agv": AGV_KEY}
T0 = 5_000 * MS


# --- the cases: (name, cell, [(claim, now_ns, expected reason)]) -------------------------------------------------
def _sealed(claim: dict, mode: str, key_hex: str | None = None) -> dict:
    return wire.seal(claim, mode, bytes.fromhex(key_hex) if key_hex else None)


def _person(ident="p1", x=1.0, y=0.5, **kw):
    return wire.object_entry(ident, [[x, y], [x + 0.4, y], [x + 0.4, y + 0.3], [x, y + 0.3]], "human", **kw)


def cases() -> list[tuple[str, str, str, list]]:
    zones = Grid(-3.45, -3.0, 3.45, 3.0, 0.3)
    full = format_mask(zones.full_mask)

    def cam1(seq, t, objects=(), coverage=full, **meta):
        return wire.objects_claim("cam1", 0, seq, t, coverage, list(objects), meta or None)

    def cam2(seq, t, objects=()):
        return _sealed(wire.objects_claim("cam2", 0, seq, t, full, list(objects)), "hmac", CAM_KEY)

    ok = "ACCEPTED"
    out = []

    def case(name, cell, why, steps):
        out.append((name, cell, why, steps))

    case("objects-clear-crc32", "zones", "a clear snapshot of the whole floor, crc32",
         [(_sealed(cam1(1, T0), "crc32"), T0 + 20 * MS, ok)])
    person = _person(radius=0.05, velocity=(0.0, -0.6), human_evidence=True, visible=[[1.0, 0.5], [1.4, 0.5]],
                     cells=format_mask(zones.cell_index(1.1, 0.6) and 1 << zones.cell_index(1.1, 0.6)))
    case("objects-person-hmac", "zones", "a person with a visible surface and cells, hmac over RFC 8785 bytes",
         [(cam2(1, T0, [person]), T0 + 20 * MS, ok)])
    numbers = wire.object_entry("n", [[1e-7, 0.5], [0.1, 0.5], [1.5, 2.0]], radius=0.000001,
                                velocity=(-0.0, 1e-10))
    case("objects-number-layout", "zones", "doubles in ECMAScript layout: 1e-7, 0.000001, -0 as 0, 1e-10",
         [(_sealed(cam1(1, T0, [numbers]), "crc32"), T0 + 20 * MS, ok)])
    case("meta-unicode-strings", "zones", "strings: raw UTF-8 for non-ASCII, \\t and \\u001f escaped",
         [(_sealed(cam1(1, T0, adapter="porte-\u00e9\u2028\t\x1f\"\\", frame=2**53 - 1, processing_ns=12), "crc32"),
           T0 + 20 * MS, ok)])
    case("tags-hmac", "zones", "one tag reading",
         [(_sealed(wire.tags_claim("tag1", 0, 1, T0, [("T-17", 2.5, -1.0, 0.15)]), "hmac", TAG_KEY),
           T0 + 20 * MS, ok)])
    case("people-count-hmac", "zones", "a gate count",
         [(_sealed(wire.people_count_claim("gate1", 0, 1, T0, 2), "hmac", GATE_KEY), T0 + 20 * MS, ok)])
    case("machine-state-hmac", "blockade", "a mobile machine driving along its heading, turning slowly",
         [(_sealed(wire.machine_state_claim("agv", 0, 1, T0, 3.0, 4.0, 0.5, wire.along_heading(0.5, 0.8), 0.25),
                   "hmac", AGV_KEY), T0 + 20 * MS, ok)])
    machine_sideways = wire.machine_state_claim("agv", 0, 1, T0, 3.0, 4.0, 0.0, (0.0, 0.8), 0.0)
    case("machine-state-sideways", "blockade", "a non-holonomic machine reporting sideways motion: BOUNDS",
         [(_sealed(machine_sideways, "hmac", AGV_KEY), T0 + 20 * MS, "BOUNDS")])
    big = 2**62 + 12_345
    case("t-ns-beyond-2^53", "zones", "64-bit t_ns and seq as decimal strings stay exact",
         [(_sealed(cam1(2**63 - 2, big), "crc32"), big + 20 * MS, ok)])
    corrupted = _sealed(cam1(1, T0), "crc32")
    corrupted["body"]["coverage"] = "0"
    case("crc32-corruption", "zones", "the body changed after sealing", [(corrupted, T0 + 20 * MS, "CRC_MISMATCH")])
    forged = _sealed(wire.objects_claim("cam2", 0, 1, T0, full, []), "hmac", "00" * 16)
    case("hmac-masquerade", "zones", "sealed with another key", [(forged, T0 + 20 * MS, "HMAC_MISMATCH")])
    case("integrity-missing", "zones", "a crc32 source's claim without crc32",
         [(cam1(1, T0), T0 + 20 * MS, "INTEGRITY_MISSING")])
    as_number = cam1(1, T0)
    as_number["seq"] = 1
    case("seq-as-number", "zones", "seq must be a decimal string",
         [(_sealed(as_number, "crc32"), T0 + 20 * MS, "SCHEMA")])
    leading = cam1(1, T0)
    leading["t_ns"] = "0" + leading["t_ns"]
    case("t-ns-leading-zero", "zones", "no leading zeros", [(_sealed(leading, "crc32"), T0 + 20 * MS, "SCHEMA")])
    case("repetition", "zones", "the same claim twice",
         [(_sealed(cam1(1, T0), "crc32"), T0 + 20 * MS, ok), (_sealed(cam1(1, T0), "crc32"), T0 + 30 * MS,
                                                              "SEQ_REPEATED")])
    case("insertion", "zones", "an older seq after a newer one",
         [(_sealed(cam1(5, T0), "crc32"), T0 + 20 * MS, ok),
          (_sealed(cam1(4, T0 + 10 * MS), "crc32"), T0 + 30 * MS, "SEQ_OUT_OF_ORDER")])
    case("same-instant", "zones", "a second snapshot of the same instant (issue 11 item 4)",
         [(_sealed(cam1(1, T0, [_person()]), "crc32"), T0 + 20 * MS, ok),
          (_sealed(cam1(2, T0), "crc32"), T0 + 25 * MS, "TIME_BACKWARDS")])
    restarted = wire.objects_claim("cam1", 1, 1, T0 - 50 * MS, full, [])
    case("restart-old-frame", "zones", "a higher epoch re-sending an older frame",
         [(_sealed(cam1(7, T0, [_person()]), "crc32"), T0 + 20 * MS, ok),
          (_sealed(restarted, "crc32"), T0 + 25 * MS, "TIME_BACKWARDS")])
    case("deletion-gap", "zones", "seq 1 then 4: accepted, gap 2 counted",
         [(_sealed(cam1(1, T0), "crc32"), T0 + 20 * MS, ok),
          (_sealed(cam1(4, T0 + 100 * MS), "crc32"), T0 + 120 * MS, ok)])
    case("delay", "zones", "older than the TTL on arrival",
         [(_sealed(cam1(1, T0), "crc32"), T0 + 200 * MS, "DELAYED")])
    case("future", "zones", "ahead of now beyond the skew bound",
         [(_sealed(cam1(1, T0 + 11 * MS), "crc32"), T0, "FUTURE_TIMESTAMP")])
    meta_null = cam1(1, T0)
    meta_null["meta"] = None
    case("meta-null", "zones", "meta is an object when present", [(_sealed(meta_null, "crc32"), T0, "SCHEMA")])
    huge = cam1(1, T0, [_person(radius=0.1)])
    huge["body"]["objects"][0]["radius"] = 10**20
    case("integer-beyond-2^53", "zones", "an integer outside +-(2^53 - 1) anywhere",
         [(_forged_crc(huge), T0, "BOUNDS")])
    deep = cam1(1, T0)
    deep["body"]["objects"] = [[[[[[[]]]]]]]
    case("nesting-7-deep", "zones", "containers nested more than 6 deep", [(_forged_crc(deep), T0, "BOUNDS")])
    beyond = cam1(1, T0, coverage=format_mask(1 << zones.ncells))
    case("bitset-beyond-grid", "zones", "bit ncols * nrows set", [(_sealed(beyond, "crc32"), T0, "BOUNDS")])
    return out


def _forged_crc(claim: dict) -> dict:
    """A claim the kernel refuses before sealing matters; it carries a well-formed crc32 value anyway."""
    return dict(claim, crc32="00000000")


# --- grids, points, bitsets, numbers -----------------------------------------------------------------------------
GRIDS = [((0.0, 0.0, 6.9, 1.0), 0.3), ((0.0, 0.0, 7.0, 1.0), 0.3), ((-3.45, -3.0, 3.45, 3.0), 0.3),
         ((0.0, 0.0, 1.1, 0.3), 0.1), ((-6.0, -6.0, 6.0, 6.0), 0.25), ((-4.3, -5.1, 4.9, 3.7), 0.37)]
POINTS = [(-3.45, -3.0), (0.0, 0.0), (-3.15, -2.7), (-3.15000000000001, 0.3), (3.449999999999, 2.999999999),
          (3.45, 0.0), (-3.4500001, 0.0), (0.3, 0.6), (1.2, -0.9), (-0.9, 2.7)]
NUMBERS = [0.0, -0.0, 1.0, -1.0, 0.5, 0.1, 0.3, 6.9, 1e-7, 1e-6, 1.5e-7, 0.000001234, 123456789.125, 1e15, 1e16,
           1.0000000000000002, 9007199254740991.0, 9007199254740992.0, 1e21, 1e20, 1.2345e22, 5e-324,
           1.7976931348623157e308, -3.45, 2.0 ** -30, 4.35]


def _bits(x: float) -> str:
    return struct.pack(">d", x).hex()


def build() -> dict:
    """The vectors as a JSON document; asserts the kernel gives every hand-written verdict."""
    cells = {"zones": ZONES_CELL, "blockade": BLOCKADE_CELL}
    claims = []
    for name, cell, why, steps in cases():
        arb = Arbiter(CellConfig.from_toml(cells[cell]))
        out_steps = []
        for claim, now, expected in steps:
            verdict = arb.submit(copy.deepcopy(claim), now)
            got = "ACCEPTED" if verdict.accepted else verdict.reason.name
            assert got == expected, (name, expected, verdict)
            entry = {"claim": claim, "now_ns": str(now), "verdict": {"accepted": verdict.accepted, "reason": got}}
            try:
                canonical = wire.canonical_bytes(claim)
            except ValueError:
                canonical = None
            if canonical is not None:
                entry["canonical"] = canonical.decode("utf-8")
                entry["crc32"] = wire.crc32_hex(canonical)
                entry["hmac_sha256"] = {src: wire.hmac_hex(canonical, bytes.fromhex(key))
                                        for src, key in KEYS.items() if src == claim.get("source")}
            if verdict.accepted:
                entry["verdict"]["gap"] = verdict.gap
            out_steps.append(entry)
        claims.append({"name": name, "cell": cell, "why": why, "steps": out_steps})
    grids = []
    for (xmin, ymin, xmax, ymax), res in GRIDS:
        g = Grid(xmin, ymin, xmax, ymax, res)
        grids.append({"floor": [xmin, ymin, xmax, ymax], "res": res,
                      "floor_mm": [g.xmin_mm, g.ymin_mm, round(xmax * 1000), round(ymax * 1000)],
                      "res_mm": g.res_mm, "ncols": g.ncols, "nrows": g.nrows})
    zones = Grid(-3.45, -3.0, 3.45, 3.0, 0.3)
    points = [{"grid": [-3.45, -3.0, 3.45, 3.0, 0.3], "x": x, "y": y, "x_bits": _bits(x), "y_bits": _bits(y),
               "col": zones.col_of(x), "row": zones.row_of(y), "index": zones.cell_index(x, y)} for x, y in POINTS]
    bitsets = [{"grid": [-3.45, -3.0, 3.45, 3.0, 0.3], "cells": cells_, "hex": format_mask(sum(1 << c for c in cells_))}
               for cells_ in ([], [0], [0, 22, 23], [zones.ncells - 1], list(range(zones.ncells)))]
    numbers = [{"bits": _bits(x), "value": x, "canonical": wire.number_text(x)} for x in NUMBERS]
    return {"format": "safeconfirm.claim", "version": wire.VERSION,
            "keys_hex": KEYS, "cells": cells, "claims": claims, "grids": grids, "points": points,
            "bitsets": bitsets, "numbers": numbers}


def write() -> None:
    VECTORS.write_text(json.dumps(build(), indent=1, ensure_ascii=False) + "\n", encoding="utf-8")


# --- the tests ---------------------------------------------------------------------------------------------------
@pytest.fixture(scope="module")
def vectors() -> dict:
    return json.loads(VECTORS.read_text(encoding="utf-8"))


def test_the_committed_vectors_are_current(vectors):
    assert vectors == json.loads(json.dumps(build(), ensure_ascii=False)), \
        "docs/conformance/vectors.json is stale: python -m tests.kernel.test_wire_conformance"


def test_every_claim_vector_gets_its_verdict(vectors):
    """Read back from the file (as another language would), submitted in order to a fresh arbiter per vector."""
    for vector in vectors["claims"]:
        arb = Arbiter(CellConfig.from_toml(vectors["cells"][vector["cell"]]))
        for step in vector["steps"]:
            verdict = arb.submit(step["claim"], int(step["now_ns"]))
            got = "ACCEPTED" if verdict.accepted else verdict.reason.name
            assert (verdict.accepted, got) == (step["verdict"]["accepted"], step["verdict"]["reason"]), vector["name"]
            if verdict.accepted:
                assert verdict.gap == step["verdict"]["gap"], vector["name"]


def test_the_canonical_bytes_are_rfc8785_and_the_seals_recompute(vectors):
    """Independent oracles: the rfc8785 package for the bytes, zlib and hmac for the seals."""
    checked = 0
    for vector in vectors["claims"]:
        for step in vector["steps"]:
            if "canonical" not in step:
                continue
            unsealed = {k: v for k, v in step["claim"].items() if k not in ("crc32", "hmac")}
            oracle = rfc8785.dumps(unsealed)
            assert step["canonical"].encode("utf-8") == oracle, vector["name"]
            assert wire.canonical_bytes(step["claim"]) == oracle, vector["name"]
            assert step["crc32"] == format(zlib.crc32(oracle), "08x")
            for source, mac in step["hmac_sha256"].items():
                assert mac == hmac.new(bytes.fromhex(vectors["keys_hex"][source]), oracle, hashlib.sha256).hexdigest()
            checked += 1
    assert checked >= 20


def test_the_grid_sizes_are_integer_millimetre_arithmetic(vectors):
    """ncols = ceil((xmax_mm - xmin_mm) / res_mm), computed here without the kernel; 6.9 m at 0.3 m is 23."""
    by_floor = {tuple(g["floor"]): g for g in vectors["grids"]}
    assert by_floor[(0.0, 0.0, 6.9, 1.0)]["ncols"] == 23 and by_floor[(0.0, 0.0, 7.0, 1.0)]["ncols"] == 24
    for g in vectors["grids"]:
        xmin, ymin, xmax, ymax = g["floor_mm"]
        assert [round(v * 1000) for v in g["floor"]] == g["floor_mm"] and round(g["res"] * 1000) == g["res_mm"]
        assert g["ncols"] == -(-(xmax - xmin) // g["res_mm"]) and g["nrows"] == -(-(ymax - ymin) // g["res_mm"])
        grid = Grid(*g["floor"], g["res"])
        assert (grid.ncols, grid.nrows) == (g["ncols"], g["nrows"])


def test_points_map_to_cells_and_bitsets_to_hex(vectors):
    """Points: the kernel's Grid agrees with the vectors; values travel as exact IEEE bits as well."""
    for p in vectors["points"]:
        grid = Grid(*p["grid"])
        x, y = struct.unpack(">d", bytes.fromhex(p["x_bits"]))[0], struct.unpack(">d", bytes.fromhex(p["y_bits"]))[0]
        assert (x, y) == (p["x"], p["y"])
        assert (grid.col_of(x), grid.row_of(y), grid.cell_index(x, y)) == (p["col"], p["row"], p["index"])
    for b in vectors["bitsets"]:
        grid = Grid(*b["grid"])
        assert grid.parse_mask(b["hex"]) == sum(1 << c for c in b["cells"])
        assert sorted(grid.cells_of(grid.parse_mask(b["hex"]))) == b["cells"]


def test_numbers_are_written_as_rfc8785_writes_them(vectors):
    for n in vectors["numbers"]:
        x = struct.unpack(">d", bytes.fromhex(n["bits"]))[0]
        assert rfc8785.dumps(x).decode() == n["canonical"] == wire.number_text(x), n


# --- the JSON Schema, read by a small validator for the subset of draft 2020-12 it uses -------------------------
def schema_errors(value, schema, root, path="$") -> list[str]:
    """Violations of ``schema`` by ``value`` (type, const, enum, required, properties, additionalProperties, items,
    min/maxItems, minimum, maximum, min/maxLength, pattern, $ref, allOf, if/then, not)."""
    import re
    if "$ref" in schema:
        target = root
        for part in schema["$ref"].lstrip("#/").split("/"):
            target = target[part]
        return schema_errors(value, target, root, path)
    errors = []
    types = {"object": dict, "array": list, "string": str, "boolean": bool}
    kind = schema.get("type")
    if kind == "integer":
        ok = isinstance(value, int) and not isinstance(value, bool)
    elif kind == "number":
        ok = isinstance(value, (int, float)) and not isinstance(value, bool)
    elif kind is not None:
        ok = isinstance(value, types[kind])
    else:
        ok = True
    if not ok:
        return [f"{path}: not {kind}"]
    if "const" in schema and (value != schema["const"] or type(value) is not type(schema["const"])):
        errors.append(f"{path}: not {schema['const']!r}")
    if "enum" in schema and value not in schema["enum"]:
        errors.append(f"{path}: not one of {schema['enum']}")
    if isinstance(value, str):
        if len(value) < schema.get("minLength", 0) or len(value) > schema.get("maxLength", len(value)):
            errors.append(f"{path}: length")
        if "pattern" in schema and not re.search(schema["pattern"], value):
            errors.append(f"{path}: pattern {schema['pattern']}")
    if isinstance(value, (int, float)) and not isinstance(value, bool):
        if value < schema.get("minimum", value) or value > schema.get("maximum", value):
            errors.append(f"{path}: range")
    if isinstance(value, list):
        if len(value) < schema.get("minItems", 0) or len(value) > schema.get("maxItems", len(value)):
            errors.append(f"{path}: items count")
        for i, item in enumerate(value):
            errors += schema_errors(item, schema.get("items", {}), root, f"{path}[{i}]")
    if isinstance(value, dict):
        errors += [f"{path}.{k}: missing" for k in schema.get("required", []) if k not in value]
        props = schema.get("properties", {})
        if schema.get("additionalProperties") is False:
            errors += [f"{path}.{k}: not allowed" for k in value if k not in props]
        for k, sub in props.items():
            if k in value:
                errors += schema_errors(value[k], sub, root, f"{path}.{k}")
    for sub in schema.get("allOf", []):
        if "if" in sub:
            if not schema_errors(value, sub["if"], root, path):
                errors += schema_errors(value, sub["then"], root, path)
        else:
            errors += schema_errors(value, sub, root, path)
    if "not" in schema and not schema_errors(value, schema["not"], root, path):
        errors.append(f"{path}: matches the forbidden form")
    return errors


STRUCTURAL = {"seq-as-number", "t-ns-leading-zero", "meta-null", "nesting-7-deep"}


def test_the_json_schema_admits_every_accepted_claim_and_refuses_the_structural_faults(vectors):
    schema = json.loads(SCHEMA.read_text(encoding="utf-8"))
    refused = set()
    for vector in vectors["claims"]:
        for step in vector["steps"]:
            errors = schema_errors(step["claim"], schema, schema)
            if step["verdict"]["accepted"]:
                assert not errors, (vector["name"], errors)
            elif errors:
                refused.add(vector["name"])
    assert STRUCTURAL <= refused, STRUCTURAL - refused


def test_the_schema_validator_catches_each_rule_it_reads():
    """Negative controls for the small validator: each rule, broken once, is reported."""
    schema = json.loads(SCHEMA.read_text(encoding="utf-8"))
    good = wire.seal(wire.objects_claim("cam1", 0, 1, 5, "ff", [_person()]), "crc32")
    assert not schema_errors(good, schema, schema)
    for change in ({"version": 2}, {"kind": "bogus"}, {"epoch": -1}, {"seq": 7}, {"extra": 1}, {"hmac": "0" * 64},
                   {"body": {"coverage": "FF", "objects": []}}, {"meta": {"frame": 2**53}}):
        assert schema_errors(dict(good, **change), schema, schema), change
    assert schema_errors({k: v for k, v in good.items() if k != "body"}, schema, schema)


if __name__ == "__main__":
    write()
    print(f"wrote {VECTORS.relative_to(ROOT)}")
