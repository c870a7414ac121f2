"""The wire-fuzz campaign of `make fuzz` (tests/reliability/wire_campaign.py), a CI budget of it, and its controls:
the same checks run against a kernel with integrity (C3) or freshness (C2) switched off must fail. No time is
asserted: the campaign records each submit's cost as a figure (docs/RELIABILITY.md)."""
from __future__ import annotations

import random

from tests.reliability import wire_campaign as W


def test_a_ci_budget_of_the_campaign_finds_nothing_and_reaches_every_class_kind_and_state():
    s = W.campaign(2_100, workers=1, seed=7, session_cases=700)     # one session per cell: every kind
    assert s["failure_count"] == 0, s["failures"]
    assert set(s["classes"]) == set(W.CLASSES)
    assert set(s["kinds"]) == set(W.KINDS)
    assert s["energised"] > 0, "no decision had energy: the energy rule was never judged"
    refused = {r for r in s["reasons"] if r != "ACCEPTED"}
    assert {"HMAC_MISMATCH", "CRC_MISMATCH", "BOUNDS", "SCHEMA", "DELAYED", "FUTURE_TIMESTAMP",
            "SEQ_REPEATED"} <= refused, refused
    assert set(s["submit_cost_by_kind"]) == set(W.KINDS)             # recorded, not asserted


def test_the_campaign_catches_a_kernel_without_integrity():
    s = W.campaign(3_000, workers=1, seed=7, broken="integrity", fail_fast=True)
    assert s["failure_count"] >= 1
    assert "the kernel accepted what the checker refuses" in s["failures"][0]["what"]


def _silence_after_energy(broken: str) -> W.Stats:
    """Seed 001 until the cell has energy, then the gate (a required source) falls silent for 100 cases (500 ms,
    TTL 200 ms) while the hostile stream goes on."""
    stats = W.Stats()
    with W.broken_kernel(broken):
        session = W.Session(W.targets()[0], random.Random(3), stats)
        for _ in range(1_500):
            session.case()
            if stats.energised > 20 or stats.failures:
                break
        assert stats.energised > 20 and not stats.failures
        session.silent["gate1"] = session.i + 100
        for _ in range(100):
            session.case()
    return stats


def test_the_campaign_catches_a_kernel_without_freshness_and_not_the_real_one():
    assert _silence_after_energy("none").failures == []
    broken = _silence_after_energy("freshness").failures
    assert broken and "without fresh valid evidence from ['gate1']" in broken[0]["what"], broken[:1]
