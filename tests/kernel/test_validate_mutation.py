"""The bounds of a claim's ``meta`` (docs/WIRE_FORMAT.md, envelope): informational only, never read for a decision,
but bounded like everything else (C1), each rejection naming the offending field.

Both ends of every range are pinned: the last accepted value and the first refused one.
"""
from __future__ import annotations

import dataclasses
import math
import re

import pytest

from kernel import Arbiter, CellConfig, Reason
from kernel import wire
from kernel.claims import Claim, DetectedObject
from kernel.validate import MAX_SEQ, check_claim
from models.geometry import Shape
from tests.kernel.cells import design7, design7_text, sealed_cam1_claim
from tests.kernel.seed_cells import AGV_KEY, GATE_KEY_HEX, RTLS_KEY_HEX, hmac_source, blockade_cell, zones_cell

HOUR_NS = 3_600 * 10**9


def names_field(detail: str, path: str) -> bool:
    """The detail names the field by its full path, as a word (not inside a longer name)."""
    return re.search(r"(?<![\w.])" + re.escape(path) + r"(?![\w])", detail) is not None


@pytest.mark.parametrize("meta,processing", [
    ({}, None),
    ({"adapter": "a"}, None),
    ({"adapter": "a" * 64}, None),                      # ids and names: 1..64 characters
    ({"frame": 0}, None),
    ({"frame": 2**53 - 1}, None),                        # a frame counter: any integer JSON keeps exactly
    ({"processing_ns": 0}, 0),
    ({"processing_ns": HOUR_NS}, HOUR_NS),               # at most an hour per frame
    ({"processing_ns": 12_000_000, "adapter": "depth_change", "frame": 42}, 12_000_000),
])
def test_meta_at_its_bounds_is_accepted_and_the_processing_time_kept(meta, processing):
    result = check_claim(sealed_cam1_claim(meta=meta), 0, design7(), None)
    assert isinstance(result, Claim), result
    assert result.processing_ns == processing


@pytest.mark.parametrize("meta,reason,path", [
    ({"adapter": "a" * 65}, Reason.BOUNDS, "meta.adapter"),
    ({"adapter": 7}, Reason.SCHEMA, "meta.adapter"),
    ({"frame": 2**53}, Reason.BOUNDS, "meta.frame"),
    ({"frame": "42"}, Reason.SCHEMA, "meta.frame"),
    ({"frame": True}, Reason.SCHEMA, "meta.frame"),
    ({"processing_ns": HOUR_NS + 1}, Reason.BOUNDS, "meta.processing_ns"),
    ({"processing_ns": 1.5e6}, Reason.SCHEMA, "meta.processing_ns"),
    ({"processing_ns": False}, Reason.SCHEMA, "meta.processing_ns"),
    ({"processing_ns": 1, "frame": -1}, Reason.BOUNDS, "meta.frame"),        # every field is checked
    ({"processing_ns": 1, "adapter": ""}, Reason.BOUNDS, "meta.adapter"),
])
def test_meta_out_of_its_bounds_is_refused_naming_the_field(meta, reason, path):
    try:
        claim = sealed_cam1_claim(meta=meta)
    except ValueError:   # no canonical form (an integer beyond 2^53): sent with a well-formed crc32 value
        claim = dict(wire.objects_claim("cam1", 0, 1, 0, "0", [], meta), crc32="00000000")
    v = Arbiter(design7()).submit(claim, 0)
    assert not v.accepted and v.reason == reason, v
    assert names_field(v.detail, path), v.detail


# --- timing refusals (C3) say by how much, and against which bound -------------------------------------------------

def numbers_in(text: str) -> set[int]:
    return {int(n) for n in re.findall(r"(?<![\w.])-?\d+(?![\w.])", text)}


def test_a_future_timestamp_is_refused_saying_how_far_ahead_and_the_skew_bound():
    cfg = design7()
    skew, now = cfg.timing.skew_ns, 5 * 10**9
    claim = wire.seal(wire.objects_claim("cam1", 0, 1, now + skew + 7, "0", []), "crc32")
    v = Arbiter(cfg).submit(claim, now)
    assert (v.accepted, v.reason) == (False, Reason.FUTURE_TIMESTAMP), v
    assert {skew + 7, skew} <= numbers_in(v.detail), v.detail


def test_a_delayed_claim_is_refused_saying_its_age_and_the_ttl():
    cfg = design7()
    ttl, now = cfg.timing.ttl_ns, 5 * 10**9
    claim = wire.seal(wire.objects_claim("cam1", 0, 1, now - ttl - 7, "0", []), "crc32")
    v = Arbiter(cfg).submit(claim, now)
    assert (v.accepted, v.reason) == (False, Reason.DELAYED), v
    assert {ttl + 7, ttl} <= numbers_in(v.detail), v.detail


# --- sequence refusals (C3) name the numbers that conflict -----------------------------------------------------------

@pytest.mark.parametrize("epoch,seq,t_ns,reason,named", [
    (2, 50, 3_000, Reason.EPOCH_BACKWARDS, {2, 3}),            # epoch 2 after epoch 3
    (3, 41, 3_000, Reason.SEQ_REPEATED, {41}),
    (3, 40, 3_000, Reason.SEQ_OUT_OF_ORDER, {40, 41}),
    (3, 42, 1_000, Reason.TIME_BACKWARDS, {42, 1_000, 41, 2_000}),   # sampled before the claim already taken
])
def test_a_sequence_refusal_names_the_conflicting_numbers(epoch, seq, t_ns, reason, named):
    """After epoch 3, seq 41, sampled at 2000 ns, each violation of the (epoch, seq, t_ns) order is refused
    with its reason code, and its detail gives the values that conflict."""
    arb = Arbiter(design7())

    assert arb.submit(sealed_cam1_claim(epoch=3, seq=41, t_ns=2_000), 3_000).accepted
    v = arb.submit(sealed_cam1_claim(epoch=epoch, seq=seq, t_ns=t_ns), 3_000)
    assert (v.accepted, v.reason) == (False, reason), v
    assert named <= numbers_in(v.detail), v.detail


# --- numbers that are not finite, and the envelope's integers, are refused naming the field -----------------------

def unauthenticated_tags_cell():
    """DESIGN §7's cell with an RTLS reader without integrity: only there can a NaN reach the field checks (a sealed
    claim holding NaN has no canonical JSON and is refused before). check-config refuses such a reader (tag sources
    must use hmac, C4), so the cell is built from a valid one with that source's integrity replaced: the validation
    must still hold for any configuration it is given."""
    cfg = CellConfig.from_toml(design7_text() + hmac_source("tag1", "rtls", RTLS_KEY_HEX))
    sources = tuple(dataclasses.replace(s, integrity="none", key=None) if s.id == "tag1" else s for s in cfg.sources)
    return dataclasses.replace(cfg, sources=sources)


@pytest.mark.parametrize("value", [math.nan, math.inf, -math.inf])
@pytest.mark.parametrize("field,path", [("dispersion", "body.tags[0].dispersion"),
                                        ("x", "body.tags[0].position[0]")])
def test_a_number_that_is_not_finite_is_out_of_bounds_naming_the_field(value, field, path):
    entry = {"tag": "T-17", "position": [1.0, 2.0], "dispersion": 0.15}
    if field == "x":
        entry["position"][0] = value
    else:
        entry["dispersion"] = value
    raw = wire.envelope("tags", "tag1", 0, 1, 0, {"tags": [entry]})
    v = Arbiter(unauthenticated_tags_cell()).submit(raw, 0)
    # C4: the bounded walk meets the value first; NaN and Infinity are not JSON, whatever the integrity mode.
    assert (v.accepted, v.reason) == (False, Reason.SCHEMA), v
    assert names_field(v.detail, path) and "NaN and Infinity" in v.detail, v.detail


@pytest.mark.parametrize("field,value,reason", [
    ("seq", 7, Reason.SCHEMA), ("seq", "-1", Reason.BOUNDS), ("seq", "07", Reason.SCHEMA),
    ("epoch", 1.0, Reason.SCHEMA), ("epoch", 2**31, Reason.BOUNDS),
    ("t_ns", None, Reason.SCHEMA), ("t_ns", str(2**63), Reason.BOUNDS), ("t_ns", 5, Reason.SCHEMA),
])
def test_an_envelope_integer_is_refused_naming_the_field(field, value, reason):
    claim = wire.objects_claim("cam1", 0, 1, 0, "0", [])
    claim[field] = value
    v = Arbiter(design7()).submit(wire.seal(claim, "crc32"), 0)
    assert (v.accepted, v.reason) == (False, reason), v
    assert names_field(v.detail, field), v.detail


@pytest.mark.parametrize("t_ns,reason", [
    (-(2**63), Reason.DELAYED),             # the smallest int64: a valid field, far too old
    (-(2**63) - 1, Reason.BOUNDS),
    (2**63 - 1, Reason.FUTURE_TIMESTAMP),   # the largest int64: a valid field, far in the future
    (2**63, Reason.BOUNDS),
])
def test_t_ns_is_a_signed_64_bit_integer_at_both_ends(t_ns, reason):
    """WIRE_FORMAT: t_ns is an int64 of nanoseconds. Inside that range the claim is judged by its time (C3); one
    past either end is out of bounds, naming the field."""
    v = Arbiter(design7()).submit(wire.seal(wire.objects_claim("cam1", 0, 1, t_ns, "0", []), "crc32"), 0)
    assert (v.accepted, v.reason) == (False, reason), v
    if reason == Reason.BOUNDS:
        assert names_field(v.detail, "t_ns"), v.detail


def test_a_wrong_schema_is_refused_saying_which_schema_is_expected():
    claim = wire.objects_claim("cam1", 0, 1, 0, "0", [])
    claim["schema"] = "other.claim"
    v = Arbiter(design7()).submit(wire.seal(claim, "crc32"), 0)
    assert (v.accepted, v.reason) == (False, Reason.SCHEMA), v
    assert repr(wire.SCHEMA) in v.detail and "schema" in v.detail, v.detail


@pytest.mark.parametrize("body", [[], "coverage", None, 3])
def test_a_body_that_is_not_an_object_is_refused_naming_the_body(body):
    claim = wire.objects_claim("cam1", 0, 1, 0, "0", [])
    claim["body"] = body
    v = Arbiter(design7()).submit(wire.seal(claim, "crc32"), 0)
    assert (v.accepted, v.reason) == (False, Reason.SCHEMA), v
    assert v.detail == "body must be an object", v.detail


@pytest.mark.parametrize("raw,reason,detail", [
    (["not", "a", "claim"], Reason.NOT_A_CLAIM, "expected a JSON object, got list"),
    (sealed_cam1_claim(version=2), Reason.VERSION, f"version must be {wire.VERSION}"),
    (sealed_cam1_claim(source="cam9"), Reason.UNKNOWN_SOURCE, "source 'cam9' is not configured"),
    (sealed_cam1_claim(source="c" * 80), Reason.UNKNOWN_SOURCE, f"source {'c' * 64!r} is not configured"),
    (sealed_cam1_claim(source=["cam1"]), Reason.UNKNOWN_SOURCE, "source of type list is not configured"),
    (wire.objects_claim("cam1", 0, 1, 0, "0", []), Reason.INTEGRITY_MISSING,
     "source cam1 is configured 'crc32'; claim carries none"),
    (dict(sealed_cam1_claim(), hmac="00"), Reason.INTEGRITY_MISSING,
     "source cam1 is configured 'crc32'; claim carries ['hmac', 'crc32']"),
    (sealed_cam1_claim(foo=1), Reason.SCHEMA, "unknown field 'foo'"),
    (sealed_cam1_claim(kind="tags"), Reason.WRONG_KIND, "source cam1 sends 'objects', not 'tags'"),
])
def test_the_envelope_refusals_say_what_was_expected_and_what_came(raw, reason, detail):
    """C1: the first failed check of the envelope decides the reason; the detail quotes what came (cut to the 64
    characters an id may have) and, for the fixed fields, what was expected."""
    v = Arbiter(design7()).submit(raw, 0)
    assert (v.accepted, v.reason, v.detail) == (False, reason, detail), v


def test_seq_starts_at_zero():
    """WIRE_FORMAT: seq is 0 .. MAX_SEQ; an adapter's first claim may carry 0."""
    v = Arbiter(design7()).submit(sealed_cam1_claim(seq=0), 0)
    assert v.accepted and v.seq == 0, v


def test_integrity_mismatches_and_non_canonical_claims_are_refused_saying_so():
    """C1: a wrong crc32 / hmac names the source whose claim it is; a claim that has no canonical JSON (a NaN
    under a crc32 field) cannot have been sealed, and says that."""
    crc = sealed_cam1_claim()
    crc["crc32"] = "00000000" if crc["crc32"] != "00000000" else "00000001"
    v = Arbiter(design7()).submit(crc, 0)
    assert (v.reason, v.detail) == (Reason.CRC_MISMATCH, "crc32 does not match the claim of cam1"), v
    gate = wire.seal(wire.people_count_claim("gate", 0, 1, 0, 0), "hmac", bytes.fromhex(GATE_KEY_HEX))
    gate["hmac"] = "0" * 64
    v = Arbiter(zones_cell(gate=True)).submit(gate, 0)
    assert v.reason == Reason.HMAC_MISMATCH, v
    assert v.detail.startswith("hmac does not match the claim of gate (key sha256:"), v
    nan = dict(wire.objects_claim("cam1", 0, 1, 0, "0", [wire.object_entry("o", [(0, 0), (1, 0), (1, 1)])]),
               crc32="00000000")
    nan["body"]["objects"][0]["radius"] = math.nan
    v = Arbiter(design7()).submit(nan, 0)
    assert v.reason == Reason.SCHEMA and v.detail.startswith("claim is not canonical JSON: "), v


@pytest.mark.parametrize("heading,accepted", [
    (4 * math.pi, True), (-4 * math.pi, True),
    (4 * math.pi + 0.01, False), (-4 * math.pi - 0.01, False),
])
def test_a_machine_heading_is_within_two_turns_either_way(heading, accepted):
    """WIRE_FORMAT machine_state: heading_rad is in [-4 pi, 4 pi]; beyond, BOUNDS naming the field."""
    claim = wire.seal(wire.machine_state_claim("agv", 0, 1, 0, 0.0, 0.0, heading, (0.0, 0.0)), "hmac", AGV_KEY)
    v = Arbiter(blockade_cell()).submit(claim, 0)
    assert v.accepted is accepted, v
    if not accepted:
        assert v.reason == Reason.BOUNDS and names_field(v.detail, "body.heading_rad"), v


def test_a_bad_coverage_mask_and_a_meta_that_is_not_an_object_name_their_field():
    v = Arbiter(design7()).submit(sealed_cam1_claim(body={"coverage": "zz", "objects": []}), 0)
    assert v.reason == Reason.BOUNDS and v.detail.startswith("body.coverage: "), v
    v = Arbiter(design7()).submit(sealed_cam1_claim(meta=["processing_ns", 5]), 0)
    assert (v.reason, v.detail) == (Reason.SCHEMA, "meta must be an object"), v


# --- object entries (WIRE_FORMAT objects): defaults, bounds and the path of the refused field ------------------------

def _objects_claim(entry_changes=(), drop=(), coverage="0") -> dict:
    entry = wire.object_entry("o1", [(1.0, 1.0), (1.5, 1.0), (1.5, 1.5)])
    entry.update(dict(entry_changes))
    for key in drop:
        del entry[key]
    return wire.seal(wire.objects_claim("cam1", 0, 1, 0, coverage, [entry]), "crc32")


def test_an_object_without_human_evidence_or_cells_has_neither():
    """Both fields are optional: absent, the object has no human evidence and names no cells."""
    result = check_claim(_objects_claim(drop=("human_evidence",)), 0, design7(), None)
    assert isinstance(result, Claim), result
    (obj,) = result.body.objects
    assert obj.human_evidence is False and obj.cells == 0, obj


@pytest.mark.parametrize("velocity,accepted", [((10.0, 0.0), True), ((0.0, -10.0), True), ((10.0, 0.01), False)])
def test_an_objects_speed_may_reach_the_limit_but_not_exceed_it(velocity, accepted):
    """limits.max_object_speed_mps (10 m/s in this cell) bounds the speed |v|, inclusive."""
    v = Arbiter(design7()).submit(_objects_claim({"velocity": list(velocity)}), 0)
    assert v.accepted is accepted, v
    if not accepted:
        assert (v.reason, v.detail) == (Reason.BOUNDS, "body.objects[0].velocity exceeds 10.0 m/s"), v


@pytest.mark.parametrize("changes,coverage,reason,detail", [
    ({"class": "dog"}, "0", Reason.SCHEMA, f"body.objects[0].class must be one of {wire.OBJECT_CLASSES}"),
    ({"human_evidence": 1}, "0", Reason.SCHEMA, None),
    ({"cells": "1"}, "0", Reason.BOUNDS, "body.objects[0].cells must lie inside body.coverage"),
    ({"cells": "zz"}, "0", Reason.BOUNDS, None),
])
def test_a_bad_object_field_is_refused_naming_it(changes, coverage, reason, detail):
    v = Arbiter(design7()).submit(_objects_claim(changes, coverage=coverage), 0)
    assert (v.accepted, v.reason) == (False, reason), v
    field = "body.objects[0]." + next(iter(changes))
    assert v.detail == detail if detail else names_field(v.detail, field), v.detail


def test_an_accepted_object_entry_is_carried_field_by_field():
    """Every field of an entry reaches the kernel's object as sent; radius and velocity default to 0."""
    sent = {"velocity": [1.0, -2.0], "class": "vehicle", "human_evidence": True, "cells": "1", "radius": 0.2}
    result = check_claim(_objects_claim(sent, coverage="1"), 0, design7(), None)
    assert isinstance(result, Claim), result
    footprint = ((1.0, 1.0), (1.5, 1.0), (1.5, 1.5))
    assert result.body.objects == (DetectedObject("o1", Shape.hull(footprint, 0.2), (1.0, -2.0), "vehicle", True, 1),)
    bare = check_claim(_objects_claim(drop=("radius", "velocity")), 0, design7(), None)
    assert bare.body.objects == (DetectedObject("o1", Shape.hull(footprint, 0.0), (0.0, 0.0), "unknown", False, 0),)


@pytest.mark.parametrize("changes,field", [
    ({"id": ""}, "body.objects[0].id"),
    ({"footprint": [[1.0]]}, "body.objects[0].footprint[0]"),
    ({"footprint": []}, "body.objects[0].footprint"),
    ({"radius": -1.0}, "body.objects[0].radius"),
    ({"velocity": [0.0]}, "body.objects[0].velocity"),
    ({"velocity": [0.0, 0.0, 0.0]}, "body.objects[0].velocity"),    # exactly two components
    ({"velocity": [11.0, 0.0]}, "body.objects[0].velocity[0]"),
    ({"velocity": [0.0, "fast"]}, "body.objects[0].velocity[1]"),
    ({"colour": "red"}, "body.objects[0]"),
])
def test_each_object_field_is_named_by_its_path_when_refused(changes, field):
    v = Arbiter(design7()).submit(_objects_claim(changes), 0)
    assert not v.accepted and v.reason in (Reason.SCHEMA, Reason.BOUNDS), v
    assert names_field(v.detail, field), v.detail


@pytest.mark.parametrize("body,field", [
    ({"coverage": "0", "objects": [], "extra": 1}, "body.extra"),
    ({"coverage": "0"}, "body.objects"),
    ({"coverage": "0", "objects": "none"}, "body.objects"),
])
def test_the_objects_body_names_its_refused_field(body, field):
    v = Arbiter(design7()).submit(sealed_cam1_claim(body=body), 0)
    assert (v.accepted, v.reason) == (False, Reason.SCHEMA), v
    assert names_field(v.detail, field), v.detail


# --- the exact refusal of each field reader: the detail the audit log shows for a refused field --------------------
# Limits of DESIGN §7's cell: floor -6 .. 6 m both ways, ids of 1..64 characters, footprints of 1..64 points, radius
# 0..5 m, objects 0..256, tags 0..64, people 0..1000, speeds up to 10 m/s.

def _tag(**changes) -> dict:
    entry = {"tag": "T-17", "position": [1.0, 2.0], "dispersion": 0.15}
    entry.update(changes)
    return entry


def _tags_claim(*entries) -> dict:
    return wire.envelope("tags", "tag1", 0, 1, 0, {"tags": list(entries)})


def _gate_claim(body) -> dict:
    return wire.seal(wire.envelope("people_count", "gate", 0, 1, 0, body), "hmac", bytes.fromhex(GATE_KEY_HEX))


def _agv_claim(**body_changes) -> dict:
    claim = wire.machine_state_claim("agv", 0, 1, 0, 0.0, 0.0, 0.0, (0.0, 0.0))
    claim["body"].update(body_changes)
    return wire.seal(claim, "hmac", AGV_KEY)


DETAILS = [
    # integers (_int): type, then range with the value
    (lambda: sealed_cam1_claim(seq=7.0), design7, Reason.SCHEMA, "seq must be a decimal string"),
    (lambda: sealed_cam1_claim(seq=-1), design7, Reason.BOUNDS, f"seq = -1 outside 0..{MAX_SEQ}"),
    (lambda: sealed_cam1_claim(meta={"frame": -1}), design7, Reason.BOUNDS,
     f"meta.frame = -1 outside 0..{2**53 - 1}"),
    # numbers (_num): type, finiteness, range
    (lambda: _objects_claim({"radius": "big"}), design7, Reason.SCHEMA, "body.objects[0].radius must be a number"),
    (lambda: _objects_claim({"radius": 5.5}), design7, Reason.BOUNDS, "body.objects[0].radius = 5.5 outside 0.0..5.0"),
    (lambda: _tags_claim(_tag(dispersion=math.inf)), unauthenticated_tags_cell, Reason.SCHEMA,
     "claim is not canonical JSON: body.tags[0].dispersion: NaN and Infinity are not JSON numbers"),
    (lambda: _tags_claim(_tag(dispersion=0.0)), unauthenticated_tags_cell, Reason.BOUNDS,
     "body.tags[0].dispersion = 0.0 outside 1e-06..10.0"),
    # text, booleans, lists, points
    (lambda: _objects_claim({"id": ""}), design7, Reason.BOUNDS,
     "body.objects[0].id must be a string of 1..64 characters"),
    (lambda: _objects_claim({"id": 5}), design7, Reason.SCHEMA,
     "body.objects[0].id must be a string of 1..64 characters"),
    (lambda: _objects_claim({"human_evidence": 1}), design7, Reason.SCHEMA,
     "body.objects[0].human_evidence must be true or false"),
    (lambda: sealed_cam1_claim(body={"coverage": "0", "objects": "none"}), design7, Reason.SCHEMA,
     "body.objects must be a list"),
    (lambda: _objects_claim({"footprint": []}), design7, Reason.BOUNDS,
     "body.objects[0].footprint has 0 entries, allowed 1..64"),
    (lambda: _objects_claim({"footprint": [[1.0]]}), design7, Reason.BOUNDS,
     "body.objects[0].footprint[0] has 1 entries, allowed 2..2"),
    (lambda: _objects_claim({"footprint": [[6.5, 0.0]]}), design7, Reason.BOUNDS,
     "body.objects[0].footprint[0][0] = 6.5 outside -6.0..6.0"),
    (lambda: _objects_claim({"footprint": [[0.0, -6.5]]}), design7, Reason.BOUNDS,
     "body.objects[0].footprint[0][1] = -6.5 outside -6.0..6.0"),
    # tags
    (lambda: _tags_claim(_tag(), _tag()), unauthenticated_tags_cell, Reason.SCHEMA, "body.tags repeats a tag"),
    (lambda: _tags_claim(_tag(tag="")), unauthenticated_tags_cell, Reason.BOUNDS,
     "body.tags[0].tag must be a string of 1..64 characters"),
    (lambda: _tags_claim(_tag(position=[7.0, 0.0])), unauthenticated_tags_cell, Reason.BOUNDS,
     "body.tags[0].position[0] = 7.0 outside -6.0..6.0"),
    (lambda: _tags_claim(_tag(extra=1)), unauthenticated_tags_cell, Reason.SCHEMA,
     "unknown field body.tags[0].extra"),
    (lambda: wire.envelope("tags", "tag1", 0, 1, 0, {}), unauthenticated_tags_cell, Reason.SCHEMA,
     "missing field body.tags"),
    # people counts
    (lambda: _gate_claim({"count": 1001}), lambda: zones_cell(gate=True), Reason.BOUNDS,
     "body.count = 1001 outside 0..1000"),
    (lambda: _gate_claim({"count": 1, "rezero": "yes"}), lambda: zones_cell(gate=True), Reason.SCHEMA,
     "body.rezero must be true or false"),
    (lambda: _gate_claim({"rezero": False}), lambda: zones_cell(gate=True), Reason.SCHEMA,
     "missing field body.count"),
    # machine state
    (lambda: _agv_claim(velocity=[-10.5, 0.0]), blockade_cell, Reason.BOUNDS,
     "body.velocity[0] = -10.5 outside -10.0..10.0"),
    (lambda: _agv_claim(position=[0.0, 11.0]), blockade_cell, Reason.BOUNDS,
     "body.position[1] = 11.0 outside -10.0..10.0"),
    (lambda: _agv_claim(heading_rad="north"), blockade_cell, Reason.SCHEMA, "body.heading_rad must be a number"),
    (lambda: _agv_claim(extra=1), blockade_cell, Reason.SCHEMA, "unknown field body.extra"),
]


@pytest.mark.parametrize("build,cell,reason,detail", DETAILS, ids=[d[3][:48] for d in DETAILS])
def test_each_field_reader_refuses_with_its_exact_detail(build, cell, reason, detail):
    v = Arbiter(cell()).submit(build(), 0)
    assert (v.accepted, v.reason, v.detail) == (False, reason, detail), v


def test_a_repeated_object_id_is_refused_naming_the_second_entry():
    entry = wire.object_entry("o1", [(1.0, 1.0), (1.5, 1.0), (1.5, 1.5)])
    v = Arbiter(design7()).submit(wire.seal(wire.objects_claim("cam1", 0, 1, 0, "0", [entry, dict(entry)]), "crc32"), 0)
    assert (v.reason, v.detail) == (Reason.SCHEMA, "body.objects[1].id 'o1' repeated"), v
