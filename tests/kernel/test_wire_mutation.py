"""The claim builders of ``kernel.wire`` carry everything an adapter hands them (docs/WIRE_FORMAT.md).

A builder that silently dropped a field would turn a request into a different one: a re-zero request into a plain
count, an adapter's bounded ``meta`` into nothing. Each test checks the built claim and what the kernel makes of it.
"""
from __future__ import annotations

import hashlib
import hmac
import re
import zlib

import pytest

from kernel import Arbiter, Reason
from kernel import wire
from kernel.claims import Claim
from kernel.validate import check_claim
from tests.kernel.seed_cells import AGV_KEY, GATE_KEY_HEX, blockade_cell, zones_cell

GATE_KEY = bytes.fromhex(GATE_KEY_HEX)


def gate_claim(rezero: bool, meta=None) -> dict:
    return wire.seal(wire.people_count_claim("gate", 0, 1, 0, 0, rezero=rezero, meta=meta), "hmac", GATE_KEY)


def agv_claim(meta=None) -> dict:
    return wire.seal(wire.machine_state_claim("agv", 0, 1, 0, 1.0, -2.0, 0.5, wire.along_heading(0.5, 0.3),
                                              0.1, meta=meta), "hmac", AGV_KEY)


@pytest.mark.parametrize("rezero", [True, False])
def test_a_people_count_built_with_rezero_carries_the_request(rezero):
    """WIRE_FORMAT people_count: `rezero: true` asks the kernel to re-zero; it is refused while the cell has not
    been observed empty, so the builder must not turn the request into a plain count."""
    claim = gate_claim(rezero)
    assert claim["body"] == {"count": 0, "rezero": rezero}
    verdict = Arbiter(zones_cell(gate=True)).submit(claim, 0)   # nothing observed yet: never observed empty
    if rezero:
        assert not verdict.accepted and verdict.reason == Reason.REZERO_REFUSED, verdict
    else:
        assert verdict.accepted, verdict


BUILDERS = [
    ("people_count", lambda meta: gate_claim(False, meta), lambda: zones_cell(gate=True)),
    ("machine_state", agv_claim, blockade_cell),
]


@pytest.mark.parametrize("kind,build,cell", BUILDERS, ids=[b[0] for b in BUILDERS])
def test_a_builder_carries_the_adapters_meta_to_the_kernel(kind, build, cell):
    """WIRE_FORMAT envelope: `meta` is optional and informational, but what an adapter gives is sent and
    bounded: the kernel keeps its processing time, and refuses an out-of-bounds one naming the field."""
    meta = {"processing_ns": 1234, "adapter": "fw-2.1", "frame": 7}
    claim = build(meta)
    assert claim["kind"] == kind and claim["meta"] == meta
    cfg = cell()
    accepted = check_claim(claim, 0, cfg, None)
    assert isinstance(accepted, Claim) and accepted.processing_ns == 1234, accepted
    rejected = Arbiter(cfg).submit(build({"processing_ns": -1}), 0)
    assert not rejected.accepted and rejected.reason == Reason.BOUNDS, rejected
    assert "meta.processing_ns" in rejected.detail, rejected.detail


@pytest.mark.parametrize("kind,build,cell", BUILDERS, ids=[b[0] for b in BUILDERS])
def test_a_builder_without_meta_sends_no_meta_field(kind, build, cell):
    """`meta` is optional: a claim built without it has no `meta` field and no processing time."""
    claim = build(None)
    assert "meta" not in claim
    accepted = check_claim(claim, 0, cell(), None)
    assert isinstance(accepted, Claim) and accepted.processing_ns is None, accepted


# --- the bytes an integrity value covers (WIRE_FORMAT "Integrity"), written out by hand from the documented rule ---
# RFC 8785: sorted keys, no spaces, non-ASCII as raw UTF-8, seq and t_ns as decimal strings, the claim without its
# crc32 / hmac field. Adapters in other languages must produce exactly these bytes, so they are pinned as a literal.
DOC_CLAIM_BYTES = ('{"body":{"count":2,"rezero":false},"epoch":0,"kind":"people_count",'
                   '"meta":{"adapter":"porte-\u00e9","frame":3},"schema":"safeconfirm.claim","seq":"7",'
                   '"source":"gate","t_ns":"1500","version":1}').encode("utf-8")


def doc_claim() -> dict:
    return wire.people_count_claim("gate", 0, 7, 1500, 2, meta={"frame": 3, "adapter": "porte-\u00e9"})


def test_the_canonical_bytes_are_the_documented_json():
    """Keys sorted at every level, separators without spaces, UTF-8 (the é is the two bytes c3 a9); an integrity
    field already present is not part of them."""
    assert b"porte-\xc3\xa9" in DOC_CLAIM_BYTES
    claim = doc_claim()
    assert wire.canonical_bytes(claim) == DOC_CLAIM_BYTES
    assert wire.canonical_bytes(dict(claim, crc32="0badf00d", hmac="00")) == DOC_CLAIM_BYTES


def test_crc32_and_hmac_seals_cover_the_canonical_bytes():
    """crc32: zlib.crc32 of the bytes as 8 lowercase hex digits; hmac: HMAC-SHA256 with the source's key as 64
    lowercase hex digits. A claim sealed twice carries only the integrity field of its last mode."""
    claim = doc_claim()
    crc = format(zlib.crc32(DOC_CLAIM_BYTES), "08x")
    mac = hmac.new(GATE_KEY, DOC_CLAIM_BYTES, hashlib.sha256).hexdigest()
    assert wire.crc32_of(claim) == crc and re.fullmatch(r"[0-9a-f]{8}", crc)
    assert wire.hmac_of(claim, GATE_KEY) == mac
    sealed = wire.seal(claim, "crc32")
    assert sealed == dict(claim, crc32=crc)
    resealed = wire.seal(sealed, "hmac", GATE_KEY)
    assert resealed == dict(claim, hmac=mac)
    assert wire.seal(resealed, "none") == claim
    assert "crc32" not in claim and "hmac" not in claim        # sealing returns a copy


def test_a_claim_sealed_by_the_builders_is_accepted_and_a_changed_one_is_not():
    """The kernel recomputes the same bytes: the sealed claim passes, the same claim with one field changed does
    not (crc32 and hmac each)."""
    cfg = zones_cell(gate=True)
    sealed = wire.seal(doc_claim(), "hmac", GATE_KEY)
    assert isinstance(check_claim(sealed, 1500, cfg, None), Claim)
    forged = dict(sealed, body={"count": 0, "rezero": False})
    assert check_claim(forged, 1500, cfg, None).reason == Reason.HMAC_MISMATCH


@pytest.mark.parametrize("value", [float("nan"), float("inf"), -float("inf")])
def test_a_claim_with_a_non_finite_number_cannot_be_sealed(value):
    """WIRE_FORMAT: numbers must be finite; NaN and Infinity have no canonical JSON, so there is nothing to seal."""
    claim = wire.machine_state_claim("agv", 0, 1, 0, 0.0, 0.0, value, (0.0, 0.0))
    with pytest.raises(ValueError):
        wire.canonical_bytes(claim)
    with pytest.raises(ValueError):
        wire.seal(claim, "crc32")


def test_sealing_refuses_an_unknown_mode_and_an_hmac_without_a_key_naming_what_is_wrong():
    with pytest.raises(ValueError, match="'sha1'"):
        wire.seal(doc_claim(), "sha1")
    for key in (None, b""):
        with pytest.raises(ValueError, match=r"^hmac integrity needs a key$"):
            wire.seal(doc_claim(), "hmac", key)


def test_an_objects_claim_carries_its_objects_and_the_adapters_meta():
    """The objects builder hands every object entry and the meta to the envelope unchanged (a dropped meta would
    lose the adapter's processing time, a dropped entry an object)."""
    entry = wire.object_entry("o1", [(1.0, 1.0), (1.5, 1.0), (1.5, 1.5)], "human", human_evidence=True)
    meta = {"processing_ns": 2500, "frame": 11}
    claim = wire.objects_claim("cam1", 0, 1, 0, "0", [entry], meta)
    assert claim["body"] == {"coverage": "0", "objects": [entry]} and claim["meta"] == meta
    assert claim["body"]["objects"][0] is not entry                      # copied: the adapter may reuse its dict
    assert "meta" not in wire.objects_claim("cam1", 0, 1, 0, "0", [entry])
