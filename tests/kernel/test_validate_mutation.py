"""The bounds of a claim's ``meta`` (docs/WIRE_FORMAT.md, envelope): informational only, never read for a decision,
but bounded like everything else (C1), each rejection naming the offending field.

Both ends of every range are pinned: the last accepted value and the first refused one.
"""
from __future__ import annotations

import re

import pytest

from kernel import Arbiter, Reason
from kernel import wire
from kernel.claims import Claim
from kernel.validate import MAX_SEQ, check_claim
from tests.kernel.cells import design7

HOUR_NS = 3_600 * 10**9


def names_field(detail: str, path: str) -> bool:
    """The detail names the field by its full path, as a word (not inside a longer name)."""
    return re.search(r"(?<![\w.])" + re.escape(path) + r"(?![\w])", detail) is not None


def with_meta(meta) -> dict:
    claim = wire.objects_claim("cam1", 0, 1, 0, "0", [])
    claim["meta"] = meta
    return wire.seal(claim, "crc32")


@pytest.mark.parametrize("meta,processing", [
    ({}, None),
    ({"adapter": "a"}, None),
    ({"adapter": "a" * 64}, None),                      # ids and names: 1..64 characters
    ({"frame": 0}, None),
    ({"frame": MAX_SEQ}, None),                          # a frame counter as wide as seq
    ({"processing_ns": 0}, 0),
    ({"processing_ns": HOUR_NS}, HOUR_NS),               # at most an hour per frame
    ({"processing_ns": 12_000_000, "adapter": "depth_change", "frame": 42}, 12_000_000),
])
def test_meta_at_its_bounds_is_accepted_and_the_processing_time_kept(meta, processing):
    result = check_claim(with_meta(meta), 0, design7(), None)
    assert isinstance(result, Claim), result
    assert result.processing_ns == processing


@pytest.mark.parametrize("meta,reason,path", [
    ({"adapter": "a" * 65}, Reason.BOUNDS, "meta.adapter"),
    ({"adapter": 7}, Reason.SCHEMA, "meta.adapter"),
    ({"frame": MAX_SEQ + 1}, Reason.BOUNDS, "meta.frame"),
    ({"frame": "42"}, Reason.SCHEMA, "meta.frame"),
    ({"frame": True}, Reason.SCHEMA, "meta.frame"),
    ({"processing_ns": HOUR_NS + 1}, Reason.BOUNDS, "meta.processing_ns"),
    ({"processing_ns": 1.5e6}, Reason.SCHEMA, "meta.processing_ns"),
    ({"processing_ns": False}, Reason.SCHEMA, "meta.processing_ns"),
    ({"processing_ns": 1, "frame": -1}, Reason.BOUNDS, "meta.frame"),        # every field is checked
    ({"processing_ns": 1, "adapter": ""}, Reason.BOUNDS, "meta.adapter"),
])
def test_meta_out_of_its_bounds_is_refused_naming_the_field(meta, reason, path):
    v = Arbiter(design7()).submit(with_meta(meta), 0)
    assert not v.accepted and v.reason == reason, v
    assert names_field(v.detail, path), v.detail
