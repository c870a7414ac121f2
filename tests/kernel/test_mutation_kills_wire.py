"""The wire's parser and the claim validator, pinned where mutation testing found them loosely tested
(docs/mutation/kernel.wire.md, docs/mutation/kernel.validate.md).

Each test states a rule of docs/WIRE_FORMAT.md, docs/CONFIG.md or DESIGN §3-5 and checks it at the kernel's
interface (``kernel.wire.parse_datagram``, ``kernel.wire``'s builders, ``Arbiter.submit``, ``check_claim``).
"""
from __future__ import annotations

import hashlib
import hmac
import json
import math
import random
import struct
import zlib

import pytest
import rfc8785

from kernel import Arbiter, CellConfig, Reason
from kernel import wire
from kernel.claims import Claim, PeopleCount
from kernel.validate import check_claim
from tests.kernel.cells import design7, design7_text, sealed_cam1_claim
from tests.kernel.seed_cells import (AGV_KEY, AGV_KEY_HEX, GATE_KEY_HEX, RTLS_KEY, blockade_cell, hmac_source,
                                     zones_cell, zones_text)

GATE_KEY = bytes.fromhex(GATE_KEY_HEX)
DATAGRAM_LIMIT = 65_507          # the largest UDP payload over IPv4


def refusal(data: bytes) -> wire.WireError:
    with pytest.raises(wire.WireError) as info:
        wire.parse_datagram(data, DATAGRAM_LIMIT)
    return info.value


def field_datagram(number_text: str) -> bytes:
    return b'{"value": ' + number_text.encode() + b"}"


# --- numbers in a datagram (WIRE_FORMAT "Datagrams" and "64-bit integers travel as decimal strings") ---------------

@pytest.mark.parametrize("text", ["1" + "0" * 16, "-" + "9" * 17])
def test_a_17_digit_integer_parses_exactly_and_validation_then_bounds_it(text):
    """WIRE_FORMAT: the parser refuses integers of *more* than 17 digits. 2^53 - 1 has 16 digits, so every
    integer beyond the I-JSON range with 17 digits still reaches validation, exact, and is refused there with the
    typed reason BOUNDS naming its field (C4), rather than as a syntax problem."""
    assert wire.parse_datagram(field_datagram(text), DATAGRAM_LIMIT) == {"value": int(text)}
    datagram = json.dumps(sealed_cam1_claim()).replace('"epoch": 0', f'"epoch": {text}').encode()
    v = Arbiter(design7()).submit(wire.parse_datagram(datagram, DATAGRAM_LIMIT), 0)
    assert (v.accepted, v.reason) == (False, Reason.BOUNDS), v
    assert v.detail.startswith("epoch: integer beyond"), v.detail


@pytest.mark.parametrize("text", ["1" * 18, "-" + "1" * 18, "1" * 400])
def test_an_integer_of_18_digits_is_refused_as_a_bound_before_it_is_converted(text):
    """WIRE_FORMAT "Datagrams": integers of more than 17 digits are refused; ``bounds`` is true for a size (C4:
    the class the kernel reports as BOUNDS), and the text tells the adapter what to send instead."""
    error = refusal(field_datagram(text))
    assert error.bounds is True
    assert str(error) == "integer of more than 17 digits; 64-bit values travel as decimal strings"


def test_a_number_written_in_64_characters_is_a_number():
    """WIRE_FORMAT "Datagrams": a number's text is bounded at 64 characters before it is converted; 64 are
    accepted and mean the double they write."""
    for text in ("1." + "0" * 62, "-0." + "0" * 60 + "5", "2.5e-" + "0" * 58 + "1"):
        assert len(text) == 64
        assert wire.parse_datagram(field_datagram(text), DATAGRAM_LIMIT) == {"value": float(text)}


@pytest.mark.parametrize("text", ["1." + "0" * 63, "-0." + "0" * 61 + "5", "1." + "0" * 4000])
def test_a_number_written_in_more_than_64_characters_is_refused_as_a_bound(text):
    """C4: the 65th character is refused before any conversion, as a bound (``bounds`` true, the BOUNDS class),
    with a text that says what the bound is."""
    assert len(text) > 64
    error = refusal(field_datagram(text))
    assert error.bounds is True
    assert str(error) == "number of more than 64 characters"


# --- duplicate names, syntax and the top level (WIRE_FORMAT "Datagrams") -------------------------------------------

@pytest.mark.parametrize("data,name", [
    (b'{"a": 1, "b": 2, "b": 3}', "b"),
    (b'{"schema": "x", "version": 1, "kind": "objects", "version": 2}', "version"),
    (b'{"body": {"coverage": "0", "objects": [], "objects": []}}', "objects"),
])
def test_a_repeated_field_name_is_named_in_the_refusal(data, name):
    """A duplicate lets two readers see two claims, so it is refused; the refusal names the field that is
    repeated, not merely the object's first field."""
    error = refusal(data)
    assert error.bounds is False
    assert str(error) == f"field {name!r} appears twice"


@pytest.mark.parametrize("data,where", [
    (b'{"a": "\xff"}', "position 7"),          # the offending byte
    (b'{"a": 1', "char 7"),                     # where the text stops being JSON
    (b'{"a": 1,, "b": 2}', "char 8"),
])
def test_text_that_is_not_utf8_json_is_refused_saying_where(data, where):
    """A bad datagram gets a clear error naming what is wrong (and where), never just "not JSON"."""
    error = refusal(data)
    assert error.bounds is False
    assert str(error).startswith("not UTF-8 JSON: ") and where in str(error), error


@pytest.mark.parametrize("data", [b"[1, 2]", b'"a claim"', b"7", b"null", b"true"])
def test_a_top_level_that_is_not_an_object_is_refused_saying_what_a_claim_is(data):
    """WIRE_FORMAT: a claim is a JSON object. The datagram parser and the canonical form refuse anything else
    with the same words, so the live log and the kernel's own refusal read alike."""
    error = refusal(data)
    assert error.bounds is False
    assert str(error) == "a claim must be a JSON object"
    with pytest.raises(wire.WireError) as canonical:
        wire.canonical_bytes(json.loads(data))
    assert str(canonical.value) == str(error)


# --- the tags builder carries meta (WIRE_FORMAT envelope) -----------------------------------------------------------

def test_a_tags_claim_carries_the_adapters_meta_to_the_kernel():
    """`meta` is optional and informational, but what an RTLS adapter gives is sent and bounded like every other
    field: the kernel keeps its processing time."""
    meta = {"processing_ns": 4321, "adapter": "uwb-1", "frame": 9}
    claim = wire.seal(wire.tags_claim("rtls", 0, 1, 0, [("T-17", 1.0, 2.0, 0.15)], meta=meta), "hmac", RTLS_KEY)
    assert claim["meta"] == meta
    accepted = check_claim(claim, 0, zones_cell(rtls=True), None)
    assert isinstance(accepted, Claim) and accepted.processing_ns == 4321, accepted
    plain = wire.tags_claim("rtls", 0, 1, 0, [("T-17", 1.0, 2.0, 0.15)])
    assert "meta" not in plain


# --- validation details name JSON types (C1) ------------------------------------------------------------------------

def test_a_null_source_or_kind_is_named_null_as_json_names_it():
    """Claims are JSON: a field that is `null` is named "null" in the refusal, the name the adapter's author
    wrote, not the kernel's internal type name."""
    v = Arbiter(design7()).submit(sealed_cam1_claim(source=None), 0)
    assert (v.accepted, v.reason, v.detail) == (False, Reason.UNKNOWN_SOURCE, "source of type null is not configured")
    v = Arbiter(design7()).submit(sealed_cam1_claim(kind=None), 0)
    assert (v.accepted, v.reason, v.detail) == (False, Reason.WRONG_KIND, "source cam1 sends 'objects', not a null")


# --- people_count: rezero is optional and defaults to false (WIRE_FORMAT people_count) ------------------------------

def test_a_people_count_without_rezero_is_a_plain_count():
    """`rezero` is optional: a count without it is accepted, and it is not a re-zero request (which the kernel
    would refuse in a cell never observed empty, F2)."""
    claim = wire.seal(wire.envelope("people_count", "gate", 0, 1, 0, {"count": 2}), "hmac", GATE_KEY)
    cfg = zones_cell(gate=True)
    accepted = check_claim(claim, 0, cfg, None)
    assert isinstance(accepted, Claim) and accepted.body == PeopleCount(2, False), accepted
    v = Arbiter(cfg).submit(claim, 0)
    assert (v.accepted, v.reason, v.detail) == (True, Reason.ACCEPTED, ""), v


# --- machine_state (WIRE_FORMAT machine_state, docs/CONFIG.md [machine]) --------------------------------------------

def agv_claim(heading: float, velocity) -> dict:
    claim = wire.machine_state_claim("agv", 0, 1, 0, 0.0, 0.0, heading, (0.0, 0.0))
    claim["body"]["velocity"] = velocity
    return wire.seal(claim, "hmac", AGV_KEY)


@pytest.mark.parametrize("velocity", [[], [0.1], [0.1, 0.0, 0.0]])
def test_a_machine_velocity_of_the_wrong_length_is_refused_naming_body_velocity(velocity):
    """velocity is [vx, vy]: any other length is refused (BOUNDS) naming the field by its wire path."""
    v = Arbiter(blockade_cell()).submit(agv_claim(0.0, velocity), 0)
    assert (v.accepted, v.reason, v.detail) == (
        False, Reason.BOUNDS, f"body.velocity has {len(velocity)} entries, allowed 2..2"), v


STANDSTILL_MPS = 0.02    # the blockade test cell's [machine] standstill_tolerance_mps (the default)


def test_the_test_cell_has_the_default_standstill_tolerance_and_is_not_holonomic():
    spec = blockade_cell().machine
    assert (spec.standstill_tolerance_mps, spec.holonomic) == (STANDSTILL_MPS, False)


@pytest.mark.parametrize("heading,velocity", [
    (0.0, [0.0, STANDSTILL_MPS]),          # sideways at exactly the tolerance
    (0.0, [0.0, -STANDSTILL_MPS]),
    (math.pi / 2, [STANDSTILL_MPS, 0.0]),
])
def test_a_machine_reporting_no_more_than_the_standstill_tolerance_may_move_in_any_direction(heading, velocity):
    """docs/CONFIG.md [machine]: a machine reporting no more than `standstill_tolerance_mps` may leave in any
    direction; its direction is noise and is not judged (WIRE_FORMAT machine_state)."""
    assert math.hypot(*velocity) == STANDSTILL_MPS
    v = Arbiter(blockade_cell()).submit(agv_claim(heading, velocity), 0)
    assert v.accepted, v


@pytest.mark.parametrize("velocity", [[0.1, 0.01], [-0.1, 0.01], [0.1, -0.015]])
def test_a_slow_sideways_drift_above_standstill_is_judged_by_its_direction(velocity):
    """The standstill exemption is for the speed, not for the sideways part alone: at 0.1 m/s along the heading
    and 0.01 m/s across (5.7 degrees off, more than 0.05 rad) a non-holonomic machine's report is refused, though
    the sideways part is below the standstill tolerance."""
    assert abs(velocity[1]) < STANDSTILL_MPS < math.hypot(*velocity)
    assert math.atan2(abs(velocity[1]), abs(velocity[0])) > 0.05
    v = Arbiter(blockade_cell()).submit(agv_claim(0.0, velocity), 0)
    assert (v.accepted, v.reason) == (False, Reason.BOUNDS), v
    assert v.detail.startswith("body.velocity points ") and "not holonomic" in v.detail, v.detail


@pytest.mark.parametrize("sign", [1.0, -1.0])
def test_a_velocity_exactly_at_the_angle_tolerance_is_within_it(sign):
    """WIRE_FORMAT machine_state: the velocity must point along +-heading *within* 0.05 rad: the boundary,
    tan(0.05) across per metre along, is accepted, forwards and backwards."""
    velocity = [sign * 1.0, sign * math.tan(0.05)]
    assert math.isclose(math.atan2(abs(velocity[1]), abs(velocity[0])), 0.05, rel_tol=1e-15)
    v = Arbiter(blockade_cell()).submit(agv_claim(0.0, velocity), 0)
    assert v.accepted, v
    beyond = [velocity[0], math.nextafter(velocity[1], sign * math.inf)]
    v = Arbiter(blockade_cell()).submit(agv_claim(0.0, beyond), 0)
    assert (v.accepted, v.reason) == (False, Reason.BOUNDS), v


@pytest.mark.parametrize("velocity,reason,detail", [
    ([0.0, 10.5], Reason.BOUNDS, "body.velocity[1] = 10.5 outside -10.0..10.0"),
    ([0.0, -10.5], Reason.BOUNDS, "body.velocity[1] = -10.5 outside -10.0..10.0"),
    ([0.0, "fast"], Reason.SCHEMA, "body.velocity[1] must be a number"),
])
def test_a_machine_velocitys_second_component_is_named_when_refused(velocity, reason, detail):
    """Each component is bounded by `[limits] max_object_speed_mps` (10 m/s by default) and named by its path."""
    v = Arbiter(blockade_cell()).submit(agv_claim(math.pi / 2, velocity), 0)
    assert (v.accepted, v.reason, v.detail) == (False, reason, detail), v


SPEED_LIMIT_MPS = 10.0   # [limits] max_object_speed_mps, default


@pytest.mark.parametrize("heading,velocity", [
    (0.0, [SPEED_LIMIT_MPS, 0.0]), (0.0, [-SPEED_LIMIT_MPS, 0.0]), (math.atan2(6.0, 8.0), [8.0, 6.0]),
])
def test_a_machine_may_report_exactly_the_speed_limit(heading, velocity):
    """WIRE_FORMAT machine_state: the velocity's magnitude is at most `max_object_speed_mps`: the limit itself is
    a valid report (whether it is too fast for the state is the overspeed rule's judgement, not validation's)."""
    assert math.hypot(*velocity) == SPEED_LIMIT_MPS
    v = Arbiter(blockade_cell()).submit(agv_claim(heading, velocity), 0)
    assert v.accepted, v


def test_a_machine_speed_above_the_limit_is_refused_naming_the_velocity():
    velocity = [8.0, 6.000001]
    assert math.hypot(*velocity) > SPEED_LIMIT_MPS
    v = Arbiter(blockade_cell()).submit(agv_claim(math.atan2(6.0, 8.0), velocity), 0)
    assert (v.accepted, v.reason, v.detail) == (False, Reason.BOUNDS, "body.velocity exceeds 10.0 m/s"), v


def zones_cell_with_a_machine_source():
    """A zones cell whose machine-state source has no [machine] table (the configuration accepts it): validation
    must still hold, with its own yaw-rate bound and no kinematic model to judge the direction by."""
    cfg = CellConfig.from_toml(zones_text() + hmac_source("agv", "machine", AGV_KEY_HEX))
    assert cfg.machine is None
    return cfg


@pytest.mark.parametrize("yaw,accepted", [(10.0, True), (-10.0, True), (10.5, False), (-10.01, False)])
def test_without_a_machine_table_a_machine_report_is_bounded_by_the_kernels_own_yaw_rate_limit(yaw, accepted):
    """C1: every claim is validated whatever the configuration holds; with no [machine] the yaw rate is bounded
    by 10 rad/s (the largest `max_yaw_rate_rps` docs/CONFIG.md allows), and the report is refused or accepted, never
    an internal error."""
    cfg = zones_cell_with_a_machine_source()
    claim = wire.seal(wire.machine_state_claim("agv", 0, 1, 0, 1.0, 1.0, 0.3, (0.5, -0.2), yaw), "hmac", AGV_KEY)
    v = Arbiter(cfg).submit(claim, 0)
    assert v.accepted is accepted, v
    if not accepted:
        assert (v.reason, v.detail) == (Reason.BOUNDS, f"body.yaw_rate_rps = {yaw} outside -10.0..10.0"), v


# --- seals are computed only over bounded bytes (WIRE_FORMAT "Bounded work" and "Integrity") -----------------------

def test_a_seal_under_given_bounds_refuses_a_claim_beyond_them_and_otherwise_is_the_documented_seal():
    """C4: the seal is computed only over bounded bytes: under bounds the claim exceeds, `crc32_of` and `hmac_of`
    refuse it as a bound instead of sealing it; within them the seal is CRC-32 / HMAC-SHA256 of the RFC 8785 bytes
    (oracle: the ``rfc8785`` package and the standard library)."""
    claim = wire.objects_claim("cam1", 0, 1, 0, "0", [wire.object_entry("o" * 40, [[1.0, 1.0]])])
    key = b"k" * 32
    tight = wire.WireBounds(max_bytes=4096, max_list=8, max_string=16)
    for seal_of in (lambda b: wire.crc32_of(claim, b), lambda b: wire.hmac_of(claim, key, b)):
        with pytest.raises(wire.WireError) as info:
            seal_of(tight)
        assert info.value.bounds is True and info.value.path == ".body.objects[0].id", info.value
    roomy = wire.WireBounds(max_bytes=4096, max_list=8, max_string=64)
    canonical = rfc8785.dumps(claim)
    assert wire.crc32_of(claim, roomy) == format(zlib.crc32(canonical), "08x")
    assert wire.hmac_of(claim, key, roomy) == hmac.new(key, canonical, hashlib.sha256).hexdigest()


def test_a_wire_error_names_the_node_it_stopped_at_in_its_message():
    """`canonical_bytes` (and so `seal`) raises a ValueError naming the first node that is not JSON or lies beyond
    the bounds: an adapter's author reads the path and the rule in one message."""
    claim = wire.objects_claim("cam1", 0, 1, 0, "0", [wire.object_entry("o", [[1.0, 1.0]], radius=math.nan)])
    with pytest.raises(ValueError) as info:
        wire.seal(claim, "crc32")
    message = str(info.value)
    assert message.endswith("body.objects[0].radius: NaN and Infinity are not JSON numbers"), message
    assert str(wire.WireError("too long", bounds=True)) == "too long"       # no node: the rule alone


# --- the seq a rejected claim's verdict echoes (audit; WIRE_FORMAT seq) --------------------------------------------

@pytest.mark.parametrize("seq,echoed", [
    ("0", 0), ("7", 7), (str(2**63 - 1), 2**63 - 1), ("1" + "0" * 18, 10**18),
    (str(2**63), None), ("9" * 19, None), ("1" * 20, None), ("", None), ("-5", None), ("07", None), ("00", None),
    ("\u0663", None), ("5a", None), (" 5", None),
])
def test_a_corrupted_claims_verdict_echoes_its_seq_only_when_it_is_a_valid_seq(seq, echoed):
    """The audit log shows which claim a rejection was about: the verdict carries the claim's seq when the text is
    a valid wire seq ("0" .. "9223372036854775807", ASCII digits, no leading zeros) and nothing otherwise, however
    the claim was refused (here: a crc32 mismatch, found before the seq is read), never an internal error."""
    claim = sealed_cam1_claim(seq=seq)
    claim["crc32"] = "00000000" if claim["crc32"] != "00000000" else "00000001"
    v = Arbiter(design7()).submit(claim, 0)
    assert (v.accepted, v.reason, v.source) == (False, Reason.CRC_MISMATCH, "cam1"), v
    assert v.seq == echoed and type(v.seq) is type(echoed), v


# --- the canonical writer against an independent RFC 8785 implementation (WIRE_FORMAT "Integrity") ----------------

ROOMY = wire.WireBounds(max_bytes=2**20, max_list=2**10, max_string=2**10)
BELOW_1E21 = math.nextafter(1e21, 0.0)


def refused_by_walk(value, bounds: wire.WireBounds = ROOMY) -> wire.WireError:
    with pytest.raises(wire.WireError) as info:
        wire.canonical_bytes(value, bounds)
    return info.value


@pytest.mark.parametrize("x", [
    -1e-7, -1.5e-7, -5e-324, -2.2250738585072014e-308, -1.7976931348623157e308, -1e21, -1.5e300,
    -1e16, -BELOW_1E21, -1e-6, -1.25e-5, -0.0, 0.0, 5e-324, 4.9406564584124654e-320, 1e-7, 1e-6, 1e21, BELOW_1E21,
    1e16, 9999999999999998.0, 12345678901234568.0, -12345678901234568.0, 1.2345678901234567e20, 0.1, -3.75,
])
def test_a_double_is_written_as_rfc8785_writes_it(x):
    """RFC 8785 writes a double as ECMAScript does: shortest round-trip digits, exponent only outside
    1e-7 < |x| < 1e21, "e+" / "e-" before the exponent, the sign in front, -0 as 0. Negative numbers in the exponent
    ranges, 17-digit integers at 1e16, both sides of 1e21 and subnormals are checked against the ``rfc8785``
    package (number_text's sign handling and its integral layout)."""
    assert wire.number_text(x) == rfc8785.dumps(x).decode()


def test_doubles_of_every_exponent_are_written_as_rfc8785_writes_them():
    """The same rule over doubles spread across every binary exponent, both signs (a fixed seed)."""
    rng = random.Random(8785)
    for _ in range(3000):
        x = struct.unpack("<d", rng.getrandbits(64).to_bytes(8, "little"))[0]
        if math.isfinite(x):
            assert wire.number_text(x) == rfc8785.dumps(x).decode(), repr(x)


@pytest.mark.parametrize("x", [math.nan, math.inf, -math.inf])
def test_nan_and_infinity_are_not_json_and_not_a_bound(x):
    """NaN and Infinity are not JSON numbers: ``bounds`` is false (the SCHEMA class), and the kernel refuses a claim
    holding one as SCHEMA, before its seal is read (there is none it could carry)."""
    error = refused_by_walk({"v": [x, 1.0]})
    assert (error.bounds, error.path, error.detail) == (False, ".v[0]", "NaN and Infinity are not JSON numbers")
    claim = dict(wire.objects_claim("cam1", 0, 1, 0, "0", [wire.object_entry("o", [[1.0, 1.0]])]), crc32="00000000")
    claim["body"]["objects"][0]["radius"] = x
    result = check_claim(claim, 0, design7(), None)
    assert (type(result).__name__, result.reason) == ("Rejection", Reason.SCHEMA), result
    assert result.detail == "claim is not canonical JSON: body.objects[0].radius: NaN and Infinity are not JSON numbers"


@pytest.mark.parametrize("value", [
    [1.5, 2.5, 3.5], [[1.5, 2.5, 3.5]], [True, 0.5], [[True, 0.5]], ["a", 0.5], [["a", 0.5]], [[None, 0.5]],
    [0.5, None], [[0.5, "b"]], [[0.5, 2]], [[1, 2.5]], [[[0.5, 0.25], [1.0, -2.0]]], [[0.5, 0.25], [], {}],
])
def test_lists_of_numbers_and_other_values_are_written_as_rfc8785_writes_them(value):
    """A pair of doubles (a point) and every other list are written alike: each entry as RFC 8785 writes it, in
    order, none dropped (oracle: the ``rfc8785`` package)."""
    assert wire.canonical_bytes({"v": value}, ROOMY) == rfc8785.dumps({"v": value})


SIZED_VALUES = [
    {}, [], [1], [1, 2, 3], {"a": 1, "b": [], "c": {}}, {"k": None, "t": True, "f": False},
    [[1.5, 2.5], [3.0, -4.0], [0.0, 1e-7]], [1.5, -2.5], {"s": "caf\u00e9 \u2603 \"q\" \\ \n\x01"}, 12345, -0.5,
    {"objects": [{"id": "o", "footprint": [[1.0, 2.0], [3.0, 4.0]], "velocity": [0.0, 0.0]}], "n": []},
]


@pytest.mark.parametrize("value", SIZED_VALUES)
def test_the_size_bound_admits_exactly_max_bytes_and_refuses_one_byte_more(value):
    """C4 / WIRE_FORMAT "Bounded work": the bound is on the canonical size in UTF-8 bytes. A value whose RFC 8785
    form has exactly ``max_bytes`` bytes is written (and is that form); under a bound one byte smaller it is
    refused as a bound, saying what the bound is. Every bracket, brace, colon, comma and scalar counts once."""
    canonical = rfc8785.dumps({"v": value})
    size = len(canonical)
    exact = wire.WireBounds(max_bytes=size, max_list=16, max_string=64)
    assert wire.canonical_bytes({"v": value}, exact) == canonical
    error = refused_by_walk({"v": value}, wire.WireBounds(max_bytes=size - 1, max_list=16, max_string=64))
    assert error.bounds is True and error.detail == f"canonical form longer than {size - 1} bytes", error


def test_a_claim_of_exactly_max_claim_bytes_is_accepted_and_one_byte_more_is_refused_as_a_bound():
    """docs/CONFIG.md `max_claim_bytes`: a claim's canonical size without its integrity field, checked before
    anything is hashed: a cell whose bound is the claim's RFC 8785 size accepts it; a bound one byte smaller
    refuses it as BOUNDS saying the bound, and a bad seal is not even looked at."""
    claim = wire.seal(wire.objects_claim("cam1", 0, 1, 0, "0", [wire.object_entry("o", [[1.0, 1.0], [2.0, 1.5]])]),
                      "crc32")
    size = len(rfc8785.dumps({k: v for k, v in claim.items() if k != "crc32"}))
    cell = lambda limit: CellConfig.from_toml(design7_text() + f"\n[limits]\nmax_claim_bytes = {limit}\n")
    assert isinstance(check_claim(claim, 0, cell(size), None), Claim)
    result = check_claim(dict(claim, crc32="00000000"), 0, cell(size - 1), None)
    assert (type(result).__name__, result.reason) == ("Rejection", Reason.BOUNDS), result
    assert result.detail.endswith(f": canonical form longer than {size - 1} bytes (C4)"), result


def test_a_list_of_exactly_max_list_entries_is_written_and_one_more_is_refused_as_a_bound():
    bounds = wire.WireBounds(max_bytes=4096, max_list=3, max_string=64)
    assert wire.canonical_bytes({"v": [1, 2, 3]}, bounds) == b'{"v":[1,2,3]}'
    error = refused_by_walk({"v": [1, 2, 3, 4]}, bounds)
    assert (error.bounds, error.path, error.detail) == (True, ".v", "list of 4 entries, more than 3")


def test_a_string_of_exactly_max_string_characters_is_written_and_one_more_is_refused_as_a_bound():
    """The string bound counts characters (not bytes): five two-byte characters fit a bound of 5."""
    bounds = wire.WireBounds(max_bytes=4096, max_list=8, max_string=5)
    for s in ("abcde", "\u00e9" * 5):
        assert wire.canonical_bytes({"v": s}, bounds) == rfc8785.dumps({"v": s})
    error = refused_by_walk({"v": "abcdef"}, bounds)
    assert (error.bounds, error.path, error.detail) == (True, ".v", "string of 6 characters, more than 5")


def nested(levels: int, leaf):
    for _ in range(levels):
        leaf = [leaf]
    return leaf


@pytest.mark.parametrize("leaf", [[1.0, 2.0], [1], {}])
def test_nesting_of_exactly_max_depth_is_written_and_one_level_more_is_refused_as_a_bound(leaf):
    """WIRE_FORMAT: at most 6 nested containers (claim > body > objects > object > footprint > point); a point,
    like any other container, one level deeper is refused as a bound, naming where."""
    at_limit = {"v": nested(5 - 1, leaf)}          # the claim is level 1, the leaf container level 6
    assert wire.canonical_bytes(at_limit, ROOMY) == rfc8785.dumps(at_limit)
    error = refused_by_walk({"v": nested(5, leaf)})
    assert (error.bounds, error.path, error.detail) == (True, ".v[0][0][0][0][0]", "nested more than 6 deep")


def test_a_point_nested_too_deep_in_a_footprint_is_refused_as_a_bound():
    """At the kernel: a footprint entry that is a list of points puts the point at level 7, one beyond the bound."""
    claim = dict(wire.objects_claim("cam1", 0, 1, 0, "0", [wire.object_entry("o", [[1.0, 1.0]])]), crc32="00000000")
    claim["body"]["objects"][0]["footprint"] = [[[1.0, 1.0]]]
    result = check_claim(claim, 0, design7(), None)
    assert (type(result).__name__, result.reason) == ("Rejection", Reason.BOUNDS), result
    assert result.detail == "body.objects[0].footprint[0][0]: nested more than 6 deep (C4)", result


def test_an_object_of_exactly_16_fields_is_written_and_17_are_refused_as_a_bound():
    sixteen = {f"f{i:02d}": i for i in range(16)}
    assert wire.canonical_bytes({"v": sixteen}, ROOMY) == rfc8785.dumps({"v": sixteen})
    error = refused_by_walk({"v": dict(sixteen, f16=16)})
    assert (error.bounds, error.path, error.detail) == (True, ".v", "object of 17 fields, more than 16")


def test_a_field_name_of_32_ascii_characters_is_written():
    assert wire.canonical_bytes({"n" * 32: 1}, ROOMY) == rfc8785.dumps({"n" * 32: 1})


@pytest.mark.parametrize("name,detail", [
    ("", "field names are 1..32 ASCII characters"), ("n" * 33, "field names are 1..32 ASCII characters"),
    ("caf\u00e9", "field names are 1..32 ASCII characters"), (7, "a field name must be a string, not a int"),
    (None, "a field name must be a string, not a NoneType"),
])
def test_a_field_name_that_is_not_1_to_32_ascii_characters_is_not_canonical_json(name, detail):
    """WIRE_FORMAT: field names are 1..32 ASCII characters; anything else is not a claim's JSON (``bounds`` false,
    the SCHEMA class), whatever the integrity; the kernel refuses it as SCHEMA naming the object."""
    error = refused_by_walk({"v": {name: 1}})
    assert (error.bounds, error.path, error.detail) == (False, ".v", detail)
    claim = dict(wire.objects_claim("cam1", 0, 1, 0, "0", []), crc32="00000000")
    claim["body"][name] = 1
    result = check_claim(claim, 0, design7(), None)
    assert (type(result).__name__, result.reason) == ("Rejection", Reason.SCHEMA), result
    assert result.detail == f"claim is not canonical JSON: body: {detail}", result


def test_a_lone_surrogate_is_not_unicode_text_and_not_a_bound():
    """JSON text may escape a lone surrogate ("\\ud800"); it has no UTF-8 form, so no canonical form: refused as
    SCHEMA (not a bound), from a datagram through the kernel alike."""
    error = refused_by_walk({"v": "a\ud800"})
    assert (error.bounds, error.path, error.detail) == (False, ".v",
                                                        "string is not valid Unicode (a lone surrogate)")
    text = json.dumps(sealed_cam1_claim()).replace('"source": "cam1"', '"source": "cam1", "x": "\\ud800"')
    v = Arbiter(design7()).submit(wire.parse_datagram(text.encode(), DATAGRAM_LIMIT), 0)
    assert (v.accepted, v.reason, v.detail) == (
        False, Reason.SCHEMA, "claim is not canonical JSON: x: string is not valid Unicode (a lone surrogate)"), v


@pytest.mark.parametrize("n", [wire.MAX_SAFE_INTEGER, -wire.MAX_SAFE_INTEGER])
def test_integers_of_plus_minus_2_53_minus_1_are_written_and_one_beyond_is_refused_as_a_bound(n):
    """I-JSON (RFC 7493): every integer on the wire lies within +-(2^53 - 1), both ends included."""
    assert wire.canonical_bytes({"v": n}, ROOMY) == rfc8785.dumps({"v": n})
    beyond = n + (1 if n > 0 else -1)
    error = refused_by_walk({"v": beyond})
    assert (error.bounds, error.path) == (True, ".v"), error


class Metres(float):
    pass


class Name(str):
    pass


class Count(int):
    pass


def test_float_int_and_str_subclasses_are_written_as_their_values():
    """An in-process adapter may hand over float, int or str subclasses (a numpy double, an enum member): they are
    the numbers and strings they stand for, written as RFC 8785 writes their plain values."""
    value = {"a": Metres(0.5), "b": Metres(-1e-7), "c": Name("cam\u00e9ra"), "d": Count(7)}
    plain = {"a": 0.5, "b": -1e-7, "c": "cam\u00e9ra", "d": 7}
    assert wire.canonical_bytes(value) == rfc8785.dumps(plain)


def test_a_str_subclass_counts_its_bytes_once_against_the_size_bound():
    """C4: the size bound counts each UTF-8 byte of the canonical form once, whatever type carried the text.
    ``{"v":"abc"}`` is 11 bytes, so it fits a bound of exactly 11 as a ``str`` subclass as well as a plain ``str``
    (the walk once counted a subclass's bytes twice), and 10 refuses both, as a bound."""
    for text in ("abc", Name("abc")):
        exact = wire.WireBounds(max_bytes=11, max_list=8, max_string=16)
        assert wire.canonical_bytes({"v": text}, exact) == b'{"v":"abc"}'
        error = refused_by_walk({"v": text}, wire.WireBounds(max_bytes=10, max_list=8, max_string=16))
        assert error.bounds is True, error


@pytest.mark.parametrize("value,name", [((1.0, 2.0), "tuple"), ({1, 2}, "set"), (b"ab", "bytes"),
                                        (object(), "object"), (Name, "type")])
def test_a_value_json_cannot_hold_is_refused_naming_its_type_and_is_not_a_bound(value, name):
    """Only what a JSON parser produces has a canonical form; anything else is refused naming its type, in the
    SCHEMA class, and the kernel refuses a claim holding one as SCHEMA (before its seal is read)."""
    error = refused_by_walk({"v": value})
    assert (error.bounds, error.path, error.detail) == (False, ".v", f"a {name} is not a JSON value")
    claim = dict(wire.objects_claim("cam1", 0, 1, 0, "0", []), crc32="00000000", x=value)
    result = check_claim(claim, 0, design7(), None)
    assert (type(result).__name__, result.reason) == ("Rejection", Reason.SCHEMA), result
    assert result.detail == f"claim is not canonical JSON: x: a {name} is not a JSON value", result


@pytest.mark.parametrize("value", [[1, 2], "a claim", 7, None])
def test_a_top_level_that_is_not_an_object_has_no_canonical_form_and_is_not_a_bound(value):
    with pytest.raises(wire.WireError) as info:
        wire.canonical_bytes(value)
    assert (info.value.bounds, info.value.detail) == (False, "a claim must be a JSON object")


def test_a_64_bit_integer_is_written_as_its_decimal_string_and_nothing_else_is_one():
    """WIRE_FORMAT "64-bit integers travel as decimal strings": `decimal` writes an int's decimal digits and refuses
    a bool, a float or a string, naming the type it got."""
    assert [wire.decimal(n) for n in (0, -20, 2**63 - 1, -(2**63))] == ["0", "-20", "9223372036854775807",
                                                                        "-9223372036854775808"]
    for value, name in ((True, "bool"), (1.0, "float"), ("7", "str"), (None, "NoneType")):
        with pytest.raises(ValueError) as info:
            wire.decimal(value)
        assert str(info.value) == f"expected an integer, got {name}"
