"""Bounded work and exact bytes on the wire (C4; issue 11 items 5 and 6).

Every hostile input of the issue gets a typed reason (never INTERNAL_ERROR); ``[limits] max_claim_bytes`` bounds the
canonical size; ``parse_datagram`` is strict; and the kernel's own RFC 8785 writer agrees with the ``rfc8785``
package on random JSON values (an independent implementation as the oracle). Speed is measured in
benchmarks/bench_kernel.py, never asserted here.
"""
from __future__ import annotations

import json
import math

import pytest
import rfc8785
from hypothesis import given, settings
from hypothesis import strategies as st

from kernel import Arbiter, CellConfig, Reason
from kernel import wire
from tests.kernel.cells import design7_text


def nested(depth: int):
    value: list = []
    for _ in range(depth):
        value = [value]
    return value


def base(**changes) -> dict:
    claim = wire.objects_claim("cam1", 0, 1, 0, "0", [])
    claim.update(changes)
    return claim


def body(**changes) -> dict:
    b = {"coverage": "0", "objects": []}
    b.update(changes)
    return base(body=b)


ENTRY = wire.object_entry("o", [[1.0, 1.0], [1.2, 1.0], [1.2, 1.2]])
HOSTILE = {
    "10^5 objects": (body(objects=[dict(ENTRY, id=f"o{i}") for i in range(10**5)]), Reason.BOUNDS, "body.objects"),
    "source [0]*10^6": ({"schema": "safeconfirm.claim", "version": 1, "source": [0] * 10**6}, Reason.BOUNDS,
                        "source"),
    "lists nested 1,000 deep": (body(objects=nested(1000)), Reason.BOUNDS, "body.objects[0][0][0][0]"),
    "an int of 5,000 digits": (base(epoch=10**4999), Reason.BOUNDS, "epoch"),
    "radius 10**400": (body(objects=[dict(ENTRY, radius=10**400)]), Reason.BOUNDS, "body.objects[0].radius"),
    "1 MB string": (body(coverage="f" * 2**20), Reason.BOUNDS, "body.coverage"),
    "meta null": (base(meta=None), Reason.SCHEMA, "meta"),
    "a set": (base(body={1, 2}), Reason.SCHEMA, "body"),
    "a tuple": (base(body=(1, 2)), Reason.SCHEMA, "body"),
    "a non-string key": (base(body={1: 2}), Reason.SCHEMA, "body"),
    "a lone surrogate": (base(source="cam\ud800"), Reason.SCHEMA, "source"),
    "NaN": (body(objects=[dict(ENTRY, radius=math.nan)]), Reason.SCHEMA, "body.objects[0].radius"),
    "seq as an int": (base(seq=1), Reason.SCHEMA, "seq"),
    "seq with a leading zero": (base(seq="01"), Reason.SCHEMA, "seq"),
    "seq of 20 digits": (base(seq="1" * 20), Reason.BOUNDS, "seq"),
    "seq 2^63": (base(seq=str(2**63)), Reason.BOUNDS, "seq"),
    "t_ns -0": (base(t_ns="-0"), Reason.SCHEMA, "t_ns"),
    "t_ns with a plus": (base(t_ns="+5"), Reason.SCHEMA, "t_ns"),
    "t_ns in Arabic-Indic digits": (base(t_ns="\u0661\u0662"), Reason.SCHEMA, "t_ns"),
}


@pytest.mark.parametrize("name", list(HOSTILE))
@pytest.mark.parametrize("mode", ["none", "crc32"])
def test_hostile_input_gets_a_typed_reason_naming_the_field(name, mode):
    """On an unauthenticated source (no seal is checked first) and on a crc32 one, sealed where the claim has a
    canonical form and otherwise carrying a well-formed value."""
    raw, reason, path = HOSTILE[name]
    text = design7_text() if mode == "crc32" else design7_text().replace('integrity = "crc32"', 'integrity = "none"')
    claim = raw
    if mode == "crc32":
        try:
            claim = wire.seal(raw, "crc32")
        except ValueError:
            claim = dict(raw, crc32="00000000")
    verdict = Arbiter(CellConfig.from_toml(text)).submit(claim, 0)
    assert not verdict.accepted and verdict.reason == reason, verdict
    assert verdict.reason != Reason.INTERNAL_ERROR
    assert path in verdict.detail and len(verdict.detail) < 300, verdict


def test_a_claim_at_max_claim_bytes_is_accepted_and_one_byte_more_is_refused():
    """The bound is on the canonical bytes without the integrity field; the adapter's id pads to the exact size."""
    base_claim = wire.objects_claim("cam1", 0, 1, 0, "0", [wire.object_entry("x", [[1.0, 1.0]])])
    size = len(wire.canonical_bytes(base_claim))
    limit = size + 40
    cfg = CellConfig.from_toml(design7_text() + f"\n[limits]\nmax_claim_bytes = {limit}\n")
    for pad, accepted in ((40, True), (41, False)):
        claim = wire.objects_claim("cam1", 0, 1, 0, "0", [wire.object_entry("x" * (1 + pad), [[1.0, 1.0]])])
        assert len(wire.canonical_bytes(claim)) == size + pad
        verdict = Arbiter(cfg).submit(wire.seal(claim, "crc32"), 0)
        assert verdict.accepted is accepted, verdict
        if not accepted:
            assert verdict.reason == Reason.BOUNDS and f"longer than {limit} bytes" in verdict.detail, verdict


# --- parse_datagram -----------------------------------------------------------------------------------------------
GOOD = json.dumps(wire.seal(wire.objects_claim("cam1", 0, 1, 0, "0", []), "crc32")).encode()


def test_a_datagram_parses_to_the_claim_the_kernel_accepts():
    claim = wire.parse_datagram(GOOD, 65_536)
    assert Arbiter(CellConfig.from_toml(design7_text())).submit(claim, 0).accepted


@pytest.mark.parametrize("data,bounds,text", [
    (GOOD, True, f"datagram of {len(GOOD)} bytes, more than {len(GOOD) - 1}"),
    (b'{"a": 1, "a": 2}', False, "field 'a' appears twice"),
    (b'{"a": {"b": 1, "b": 1}}', False, "field 'b' appears twice"),
    (b'{"a": NaN}', False, "NaN is not a JSON number"),
    (b'{"a": -Infinity}', False, "-Infinity is not a JSON number"),
    (b'{"a": 1e400}', True, "beyond the range of a double"),
    (b'{"a": ' + b"1" * 18 + b"}", True, "more than 17 digits"),
    (b"[" * 5000 + b"]" * 5000, True, "nested more than"),
    (b"[1, 2]", False, "a claim must be a JSON object"),
    (b'{"a": "\xff"}', False, "not UTF-8 JSON"),
    (b'{"a": 1', False, "not UTF-8 JSON"),
    ("{}", False, "a datagram is bytes, not a str"),
])
def test_a_bad_datagram_is_refused_before_or_while_parsing(data, bounds, text):
    limit = len(GOOD) - 1 if data is GOOD else 65_536
    with pytest.raises(wire.WireError) as info:
        wire.parse_datagram(data, limit)
    assert info.value.bounds is bounds and text in str(info.value), info.value


def test_a_datagram_of_exactly_max_bytes_is_parsed():
    assert wire.parse_datagram(GOOD, len(GOOD))["source"] == "cam1"


# --- the canonical form is RFC 8785 ------------------------------------------------------------------------------
finite = st.floats(allow_nan=False, allow_infinity=False)
safe_ints = st.integers(min_value=-(2**53 - 1), max_value=2**53 - 1)
names = st.text(st.characters(min_codepoint=0x21, max_codepoint=0x7E), min_size=1, max_size=8)
strings = st.text(max_size=12).filter(lambda s: not any(0xD800 <= ord(c) <= 0xDFFF for c in s))
json_values = st.recursive(st.none() | st.booleans() | safe_ints | finite | strings,
                           lambda inner: st.lists(inner, max_size=4) | st.dictionaries(names, inner, max_size=4),
                           max_leaves=20)


@settings(max_examples=400, deadline=None)
@given(st.dictionaries(names, json_values, max_size=6))
def test_the_kernels_canonical_bytes_are_rfc8785(value):
    """Oracle: the rfc8785 package. Depth is bounded by the strategy's recursion, within PRODUCER_BOUNDS."""
    value = {k: v for k, v in value.items() if k not in wire.INTEGRITY_FIELDS}
    assert wire.canonical_bytes(value, wire.WireBounds(max_bytes=10**6, max_list=100, max_string=100,
                                                       max_depth=64, max_keys=100)) == rfc8785.dumps(value)


@settings(max_examples=2000, deadline=None)
@given(finite)
def test_every_double_is_written_as_rfc8785_writes_it(x):
    assert wire.number_text(x) == rfc8785.dumps(x).decode()


def test_integers_beyond_2_53_are_refused_not_rounded():
    """RFC 8785 writes numbers as doubles; a larger integer could not be kept exact, so it is refused (BOUNDS)."""
    assert wire.canonical_bytes({"n": 2**53 - 1}) == b'{"n":9007199254740991}'
    for n in (2**53, -(2**53), 10**400):
        with pytest.raises(wire.WireError) as info:
            wire.canonical_bytes({"n": n})
        assert info.value.bounds and info.value.path == ".n"
