"""The independent checker on hand-built serve logs: it must allow energy with a fresh valid claim from every
required source and find a violation for every way a claim can fail to be evidence (stale, replayed, forged HMAC,
wrong CRC, future-stamped, backwards in time, unknown source or kind). Expected values come from the rules of
docs/WIRE_FORMAT.md and DESIGN §3 applied by hand to the numbers below, not from the kernel."""
from __future__ import annotations

import base64
import json

import pytest

from tests.reliability.checker import canonical_bytes, check_records, crc32_hex, decimal_int, hmac_hex, jcs, load_cell, seal

MS = 1_000_000
CAM_KEY = bytes.fromhex("5a" * 32)
GATE_KEY = bytes.fromhex("6b" * 32)
CELL = """
[timing]
ttl_ms = 200
skew_ms = 10
[[sources]]
id = "cam1"
role = "depth"
integrity = "hmac"
key_hex = "{cam}"
[[sources]]
id = "gate1"
role = "gate"
integrity = "hmac"
key_hex = "{gate}"
[[sources]]
id = "hog1"
role = "person_detector"
required = false
integrity = "crc32"
""".format(cam=CAM_KEY.hex(), gate=GATE_KEY.hex())


def claim(source="cam1", seq=1, t_ns=1_000 * MS, epoch=0, kind=None, mode=None, key=None):
    kind = kind or {"cam1": "objects", "gate1": "people_count", "hog1": "objects"}.get(source, "objects")
    body = {"coverage": "ff", "objects": []} if kind == "objects" else {"count": 0, "rezero": False}
    c = {"schema": "safeconfirm.claim", "version": 1, "kind": kind, "source": source, "epoch": epoch,
         "seq": str(seq), "t_ns": str(t_ns), "body": body}                # 64-bit values as decimal strings
    mode = mode or ("crc32" if source == "hog1" else "hmac")
    key = key if key is not None else {"cam1": CAM_KEY, "gate1": GATE_KEY}.get(source)
    return seal(c, mode, key)


def dgram(now, c, raw: bytes | None = None):
    raw = raw if raw is not None else json.dumps(c).encode()
    return {"type": "datagram", "kind": "claim", "channel": "udp", "now": now, "raw": base64.b64encode(raw).decode()}


def decision(now, energy=True):
    return {"type": "decision", "now": now, "decision": json.dumps({"energy": energy}),
            "output": {"energy": energy}}


def verdict(records):
    return check_records(records, load_cell(CELL))


def gate_ok(now):
    return dgram(now, claim("gate1", seq=now // MS, t_ns=now - 5 * MS))


def test_canonical_bytes_and_seals_follow_the_document_by_hand():
    c = {"t_ns": "5", "b": [1.5, "x", 2.0, -0.0, "\u20ac"], "a": {"z": 1, "y": None}}
    assert canonical_bytes(c) == '{"a":{"y":null,"z":1},"b":[1.5,"x",2,0,"\u20ac"],"t_ns":"5"}'.encode()
    assert canonical_bytes({**c, "crc32": "00000000"}) == canonical_bytes(c)
    assert canonical_bytes({**c, "hmac": "00"}) == canonical_bytes(c)
    assert crc32_hex(b"123456789") == "cbf43926"                      # the CRC-32 check value (IEEE 802.3)
    # RFC 4231 test case 2
    assert hmac_hex(b"Jefe", b"what do ya want for nothing?") == \
        "5bdcc146bf60754e6a042426089575c75a003f089d2739839dec58b964ec3843"


def test_a_fresh_valid_claim_from_every_required_source_allows_energy():
    v = verdict([gate_ok(1_000 * MS), dgram(1_000 * MS, claim(t_ns=995 * MS)), decision(1_100 * MS)])
    assert v.energised == 1 and v.violations == []


def test_a_missing_required_source_is_a_violation_and_an_optional_one_is_not():
    v = verdict([dgram(1_000 * MS, claim(t_ns=995 * MS)), decision(1_050 * MS)])
    assert [m for _, _, m in v.violations] == [["gate1"]]
    v = verdict([gate_ok(1_000 * MS), dgram(1_000 * MS, claim(t_ns=995 * MS)), decision(1_050 * MS)])
    assert v.violations == []                                          # hog1 is required = false


def test_energy_off_is_never_a_violation():
    assert verdict([decision(1_000 * MS, energy=False)]).violations == []


@pytest.mark.parametrize("now_ms, expect_violation", [(1_194, False), (1_195, True), (1_400, True)])
def test_freshness_is_now_minus_min_t_arrival_strictly_below_the_ttl(now_ms, expect_violation):
    # t = 995 ms, arrival 1000 ms: t_eff = 995, fresh iff now - 995 < 200
    v = verdict([gate_ok(1_100 * MS), dgram(1_000 * MS, claim(t_ns=995 * MS)), decision(now_ms * MS)])
    assert bool(v.violations) == expect_violation


def test_t_eff_is_the_arrival_when_the_claim_is_stamped_ahead_within_the_skew():
    # stamped 8 ms ahead (skew 10): t_eff = arrival 1000; at 1199 fresh, at 1200 stale
    recs = [gate_ok(1_100 * MS), dgram(1_000 * MS, claim(t_ns=1_008 * MS))]
    assert verdict(recs + [decision(1_199 * MS)]).violations == []
    assert verdict(recs + [decision(1_200 * MS)]).violations


def _only_bad_cam(bad: dict | bytes, now=1_000 * MS):
    raw = bad if isinstance(bad, bytes) else None
    c = None if isinstance(bad, bytes) else bad
    return verdict([gate_ok(now), dgram(now, c, raw), decision(now + 10 * MS)])


def test_a_stale_claim_is_not_evidence():
    v = _only_bad_cam(claim(t_ns=700 * MS))                             # 300 ms old on arrival, TTL 200
    assert v.violations and v.rejected == {"stale_on_arrival": 1}


def test_a_future_stamped_claim_is_not_evidence():
    v = _only_bad_cam(claim(t_ns=1_011 * MS))                           # 11 ms ahead, skew 10
    assert v.violations and v.rejected == {"future": 1}


def test_a_forged_hmac_is_not_evidence():
    v = _only_bad_cam(claim(key=bytes(32)))                             # sealed with another key
    assert v.violations and v.rejected == {"hmac_mismatch": 1}
    forged = claim(t_ns=995 * MS)
    forged["body"]["objects"] = [{"id": "x"}]                           # edited after sealing
    assert _only_bad_cam(forged).rejected == {"hmac_mismatch": 1}


def test_a_wrong_crc_is_not_evidence():
    c = claim("hog1", t_ns=995 * MS)
    c["crc32"] = "0" * 8 if c["crc32"] != "0" * 8 else "1" * 8
    cell = CELL.replace('required = false\n', '')                       # make hog1 required for this test
    v = check_records([gate_ok(1_000 * MS), dgram(1_000 * MS, claim(t_ns=995 * MS)), dgram(1_000 * MS, c),
                       decision(1_010 * MS)], load_cell(cell))
    assert [m for _, _, m in v.violations] == [["hog1"]] and v.rejected == {"crc_mismatch": 1}


def test_the_wrong_integrity_mode_is_not_evidence():
    assert _only_bad_cam(claim(mode="crc32")).rejected == {"integrity_field": 1}
    assert _only_bad_cam(claim(mode="none")).rejected == {"integrity_field": 1}


def test_a_replayed_claim_does_not_refresh_the_evidence():
    first = claim(seq=7, t_ns=995 * MS)
    recs = [gate_ok(1_150 * MS), dgram(1_000 * MS, first), dgram(1_150 * MS, first), decision(1_300 * MS)]
    v = verdict(recs)                                                  # the replay (valid HMAC) is refused
    assert v.violations and v.rejected == {"seq_not_increasing": 1}


def test_a_new_seq_with_an_old_sampling_time_does_not_refresh_the_evidence():
    recs = [gate_ok(1_150 * MS), dgram(1_000 * MS, claim(seq=1, t_ns=995 * MS)),
            dgram(1_150 * MS, claim(seq=2, t_ns=995 * MS)), decision(1_300 * MS)]
    v = verdict(recs)
    assert v.violations and v.rejected == {"time_not_increasing": 1}


def test_an_epoch_change_rebases_the_sequence_but_a_lower_epoch_is_refused():
    recs = [gate_ok(1_150 * MS), dgram(1_000 * MS, claim(seq=50, t_ns=995 * MS, epoch=3)),
            dgram(1_150 * MS, claim(seq=1, t_ns=1_145 * MS, epoch=4)), decision(1_300 * MS)]
    assert verdict(recs).violations == []
    recs[2] = dgram(1_150 * MS, claim(seq=51, t_ns=1_145 * MS, epoch=2))
    assert verdict(recs).rejected == {"epoch_lower": 1}


@pytest.mark.parametrize("mutate", [
    lambda c: {**c, "source": "cam9"},
    lambda c: {**c, "kind": "tags"},
    lambda c: {**c, "schema": "other"},
    lambda c: {**c, "version": 2},
    lambda c: {**c, "version": True},
    lambda c: {**c, "seq": "-1"},
    lambda c: {**c, "seq": str(2 ** 63)},
    lambda c: {**c, "seq": 1},                                           # an integer: the removed format
    lambda c: {**c, "seq": "01"},
    lambda c: {**c, "t_ns": 995 * MS},                                   # an integer: the removed format
    lambda c: {**c, "t_ns": str(995.0 * MS)},
    lambda c: {**c, "t_ns": "-0"},
    lambda c: {**c, "t_ns": "+" + c["t_ns"]},
    lambda c: {**c, "epoch": 2 ** 31},
    lambda c: {**c, "epoch": "0"},
    lambda c: {**c, "meta": None},
    lambda c: {**c, "extra": 1},
    lambda c: {k: v for k, v in c.items() if k != "body"},
])
def test_envelope_violations_are_not_evidence_even_when_resealed(mutate):
    c = claim(t_ns=995 * MS)
    bad = mutate({k: v for k, v in c.items() if k != "hmac"})
    bad = seal(bad, "hmac", CAM_KEY)
    v = _only_bad_cam(bad)
    assert v.violations and v.accepted == 1                             # only the gate's claim


@pytest.mark.parametrize("raw", [b"", b"[]", b"null", b'{"a":NaN}', b"\xff\xfe", b'{"seq":1,"seq":2}',
                                 b"[" * 5000 + b"]" * 5000])
def test_garbage_is_not_evidence(raw):
    assert _only_bad_cam(raw).violations


def test_a_decision_counts_only_claims_logged_before_it():
    recs = [gate_ok(1_000 * MS), decision(1_000 * MS), dgram(1_000 * MS, claim(t_ns=995 * MS)), decision(1_001 * MS)]
    v = verdict(recs)
    assert [n for _, n, _ in v.violations] == [1_000 * MS]


# --- RFC 8785 and the decimal strings, from their documents ----------------------------------------------------------
@pytest.mark.parametrize("value, text", [      # RFC 8785 appendix B and §3.2.2.3 (ECMAScript Number::toString)
    (0.0, "0"), (-0.0, "0"), (5e-324, "5e-324"), (1.7976931348623157e308, "1.7976931348623157e+308"),
    (9007199254740992.0, "9007199254740992"), (295147905179352830000.0, "295147905179352830000"),
    (1e21, "1e+21"), (1e-7, "1e-7"), (0.000001, "0.000001"), (333333333.33333329, "333333333.3333333"),
    (100.0, "100"), (-1.5, "-1.5"), (4.35, "4.35"), (1e23, "1e+23")])
def test_jcs_numbers_follow_rfc_8785(value, text):
    assert jcs(value) == text


def test_jcs_strings_and_member_order_follow_rfc_8785():
    assert jcs({"b": "\u20ac\n\x0f\"\\", "a": [True, None]}) == '{"a":[true,null],"b":"\u20ac\\n\\u000f\\"\\\\"}'
    with pytest.raises(ValueError):
        jcs(2 ** 53)                                   # beyond I-JSON: refused, never rounded


@pytest.mark.parametrize("text, signed, value", [
    ("0", False, 0), ("1500", False, 1500), ("9223372036854775807", False, 2 ** 63 - 1), ("-20", True, -20),
    ("9223372036854775808", False, None), ("007", False, None), ("-0", True, None), ("-5", False, None),
    ("1e3", False, None), ("+1", True, None), (1500, False, None), ("", False, None), ("\u0661", False, None),
    ("-9223372036854775808", True, -(2 ** 63)), ("-9223372036854775809", True, None)])
def test_decimal_strings_follow_the_wire_format_rule(text, signed, value):
    assert decimal_int(text, signed) == value


def test_a_claim_in_the_removed_integer_format_is_not_evidence_even_when_sealed():
    c = claim(t_ns=995 * MS)
    as_int = seal({**{k: v for k, v in c.items() if k != "hmac"}, "seq": 1, "t_ns": 995 * MS}, "hmac", CAM_KEY)
    v = _only_bad_cam(as_int)
    assert v.violations and v.rejected == {"envelope_types": 1}


def test_a_seal_over_the_old_json_dumps_bytes_is_not_valid():
    # json.dumps writes 2.0 as "2.0" where RFC 8785 writes "2": a seal over those bytes must fail
    c = claim(t_ns=995 * MS)
    c = {k: v for k, v in c.items() if k != "hmac"}
    c["body"] = {"coverage": "ff", "objects": [{"id": "a", "footprint": [[2.0, 1.0]]}]}
    old = json.dumps(c, sort_keys=True, separators=(",", ":")).encode()
    assert old != canonical_bytes(c)
    forged = {**c, "hmac": hmac_hex(CAM_KEY, old)}
    assert _only_bad_cam(forged).rejected == {"hmac_mismatch": 1}
    assert _only_bad_cam(seal(c, "hmac", CAM_KEY)).violations == []


def test_an_integer_beyond_i_json_is_not_evidence_whatever_its_seal():
    # no RFC 8785 bytes exist for 2^53 (a double cannot hold 2^53 + 1 exactly); a producer writing its digits anyway
    c = claim(t_ns=995 * MS)
    c = {k: v for k, v in c.items() if k != "hmac"}
    c["body"] = {"coverage": "ff", "objects": [], "n": 2 ** 53 + 1}
    digits = jcs({**c, "body": {**c["body"], "n": 0}}).replace('"n":0', f'"n":{2 ** 53 + 1}').encode()
    v = _only_bad_cam({**c, "hmac": hmac_hex(CAM_KEY, digits)})
    assert v.violations and v.rejected == {"not_canonical": 1}


# --- bounded work (WIRE_FORMAT.md "Bounded work (C4)"), the defaults of docs/CONFIG.md --------------------------------
def _cam_with_body(body):
    c = {k: v for k, v in claim(t_ns=995 * MS).items() if k != "hmac"}
    return seal({**c, "body": body}, "hmac", CAM_KEY) if _sealable(c, body) else {**c, "body": body, "hmac": "0" * 64}


def _sealable(c, body):
    try:
        canonical_bytes({**c, "body": body})
        return True
    except (ValueError, RecursionError):
        return False


def _nested(n):
    v = 0
    for _ in range(n):
        v = [v]
    return v


@pytest.mark.parametrize("body, reason", [
    ({"coverage": "ff", "objects": [], "x": _nested(4)}, None),                 # claim > body > x: depth 6
    ({"coverage": "ff", "objects": [], "x": _nested(5)}, "bounds"),             # depth 7
    ({"coverage": "ff", "objects": [], "x": _nested(500)}, "bounds"),
    ({"coverage": "ff", "objects": [{"id": f"o{i}"} for i in range(256)]}, None),
    ({"coverage": "ff", "objects": [{"id": f"o{i}"} for i in range(257)]}, "bounds"),
    ({"coverage": "ff", "objects": [], **{f"f{i}": 0 for i in range(14)}}, None),  # 16 fields
    ({"coverage": "ff", "objects": [], **{f"f{i}": 0 for i in range(15)}}, "bounds"),
    ({"coverage": "ff", "objects": [], "x" * 33: 0}, "bounds"),
    ({"coverage": "ff", "objects": [], "x": "y" * (1 << 20)}, "bounds"),
])
def test_nodes_beyond_the_documented_bounds_are_not_evidence(body, reason):
    # the checker judges no body field, so an unknown field within the bounds is still evidence here
    v = _only_bad_cam(_cam_with_body(body))
    assert (v.rejected == {reason: 1} and v.violations) if reason else (v.violations == [] and v.rejected == {})


def test_the_canonical_size_bound_is_the_cells_max_claim_bytes():
    cell = load_cell(CELL + "\n[limits]\nmax_claim_bytes = 300\n")
    body = {"coverage": "ff", "objects": [{"id": "a" * 60} for _ in range(4)]}
    c = _cam_with_body(body)
    assert len(canonical_bytes(c)) > 300
    v = check_records([gate_ok(1_000 * MS), dgram(1_000 * MS, c), decision(1_010 * MS)], cell)
    assert v.rejected == {"bounds": 1}
    assert verdict([gate_ok(1_000 * MS), dgram(1_000 * MS, c), decision(1_010 * MS)]).violations == []


def test_a_seal_that_is_not_ascii_is_a_mismatch_not_a_crash():
    c = claim(t_ns=995 * MS)
    assert _only_bad_cam({**c, "hmac": "\ud800" * 64}).rejected == {"hmac_mismatch": 1}


# --- the checker's RFC 8785 writer against an independent one (the rfc8785 package) ----------------------------------
from hypothesis import given, settings, strategies as st      # noqa: E402

import rfc8785  # noqa: E402  (in the test extra: missing is a failure, not a skip)
_json = st.recursive(
    st.none() | st.booleans() | st.floats(allow_nan=False, allow_infinity=False)
    | st.integers(-(2 ** 53 - 1), 2 ** 53 - 1) | st.text(max_size=12),
    lambda inner: st.lists(inner, max_size=4) | st.dictionaries(st.text(max_size=6), inner, max_size=4),
    max_leaves=12)


@settings(max_examples=100, deadline=None, derandomize=True, database=None)
@given(_json)
def test_the_checkers_canonical_form_is_rfc_8785s(value):
    try:
        expected = rfc8785.dumps(value)
    except Exception:                        # e.g. lone surrogates: no UTF-8 bytes, so no canonical form
        with pytest.raises(ValueError):
            jcs(value).encode("utf-8")
        return
    assert jcs(value).encode("utf-8") == expected
