"""A rejected claim's verdict says whose claim it was (C1, the audit log's `verdict`, docs/AUDIT_LOG.md).

A rejection discards the claim, so the verdict is the only record of which source sent what: it names the source
and the sequence number the claim carried, as far as they are well-formed, and never echoes a malformed or
unbounded value back (a source id is at most 64 characters, a sequence number is an integer, not a boolean).
"""
from __future__ import annotations

import pytest

from kernel import Arbiter, Reason
from kernel import wire
from tests.kernel.cells import design7


def cam1_claim(seq=5, source="cam1", **changes) -> dict:
    """DESIGN §7's camera claim, sealed after ``changes`` to the envelope."""
    claim = wire.objects_claim(source, 0, seq, 0, "0", [])
    claim.update(changes)
    return wire.seal(claim, "crc32")


def test_a_rejected_claim_names_its_source_and_seq():
    """A corrupted claim (crc32 mismatch) is rejected, and its verdict still says it came from cam1 as seq 5."""
    claim = cam1_claim(seq=5)
    claim["crc32"] = "00000000" if claim["crc32"] != "00000000" else "00000001"
    v = Arbiter(design7()).submit(claim, 0)
    assert not v.accepted and v.reason == Reason.CRC_MISMATCH, v
    assert v.source == "cam1" and v.seq == 5, v


@pytest.mark.parametrize("source,named", [
    ("x" * 100, "x" * 64),        # an unbounded id is cut to the 64 characters an id may have
    ("x" * 65, "x" * 64),
    ("x" * 64, "x" * 64),
    (7, ""),                      # not a string: nothing is echoed
    (None, ""),
])
def test_an_unknown_source_is_named_at_most_64_characters_and_only_if_a_string(source, named):
    v = Arbiter(design7()).submit(cam1_claim(source=source), 0)
    assert not v.accepted and v.reason == Reason.UNKNOWN_SOURCE, v
    assert v.source == named and v.seq == 5, v


@pytest.mark.parametrize("seq", ["5", True, 5.0, None])
def test_a_seq_that_is_not_an_integer_is_refused_and_not_echoed(seq):
    """WIRE_FORMAT: seq is an int (true/false are not numbers): the claim is refused (SCHEMA, naming seq) and
    its verdict carries no sequence number."""
    v = Arbiter(design7()).submit(cam1_claim(seq=seq), 0)
    assert not v.accepted and v.reason == Reason.SCHEMA and "seq" in v.detail, v
    assert v.source == "cam1" and v.seq is None, v


@pytest.mark.parametrize("raw", [["cam1", 5], "cam1", 5, None])
def test_something_that_is_not_a_claim_names_no_source_and_no_seq(raw):
    v = Arbiter(design7()).submit(raw, 0)
    assert not v.accepted and v.reason == Reason.NOT_A_CLAIM, v
    assert v.source == "" and v.seq is None, v
