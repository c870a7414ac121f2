"""The claim builders of ``kernel.wire`` carry everything an adapter hands them (docs/WIRE_FORMAT.md).

A builder that silently dropped a field would turn a request into a different one: a re-zero request into a plain
count, an adapter's bounded ``meta`` into nothing. Each test checks the built claim and what the kernel makes of it.
"""
from __future__ import annotations

import pytest

from kernel import Arbiter, Reason
from kernel import wire
from kernel.claims import Claim
from kernel.validate import check_claim
from tests.kernel.seed_cells import GATE_KEY_HEX, blockade_cell, zones_cell

GATE_KEY = bytes.fromhex(GATE_KEY_HEX)


def gate_claim(rezero: bool, meta=None) -> dict:
    return wire.seal(wire.people_count_claim("gate", 0, 1, 0, 0, rezero=rezero, meta=meta), "hmac", GATE_KEY)


def agv_claim(meta=None) -> dict:
    return wire.seal(wire.machine_state_claim("agv", 0, 1, 0, 1.0, -2.0, 0.5, 0.3, meta=meta), "crc32")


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
