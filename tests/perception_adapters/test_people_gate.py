"""The entry/exit gate (seed 000 §3.4) against scripted event sequences with a known true number of people inside.

The safety property: whatever events are missed or doubled, the reported count is never below the true count
unless an entry was missed outright (which no gate can see); every anomaly is visible as count > true count, and a
count that would be negative is an error state, never zero.
"""
from __future__ import annotations

import hashlib
import hmac
import json

import pytest

from perception_adapters.people_gate import GateCountError, GateEvent, PeopleGate

KEY = b"gate-key-for-tests"


def gate(**kw):
    return PeopleGate("gate-1", KEY, **kw)


def feed(g, events):
    for t, (direction, tag) in enumerate(events):
        g.record(GateEvent(t * 1000, direction, tag))
    return g


def test_clean_entries_and_exits_count_people_inside():
    g = feed(gate(), [("entry", "A"), ("entry", "B"), ("exit", "A"), ("entry", "C")])
    assert g.count() == 2 and g.anomalies == ()


def test_claim_is_hmac_sealed_over_canonical_json():
    g = feed(gate(), [("entry", "A")])
    claim = g.claim(t_ns=5000)
    assert claim["kind"] == "people_count" and claim["body"] == {"count": 1, "rezero": False}
    body = {k: v for k, v in claim.items() if k != "hmac"}
    canonical = json.dumps(body, sort_keys=True, separators=(",", ":"), ensure_ascii=True, allow_nan=False)
    assert claim["hmac"] == hmac.new(KEY, canonical.encode(), hashlib.sha256).hexdigest()
    assert isinstance(claim["meta"]["processing_ns"], int)


def test_a_doubled_entry_is_visible_as_one_extra_possible_person():
    # truth: A entered once, so 1 inside; the reader reported the entry twice
    g = feed(gate(), [("entry", "A"), ("entry", "A")])
    assert g.count() == 2 > 1
    assert [a.kind for a in g.anomalies] == ["entry of a tag already inside"]


def test_a_doubled_exit_never_lowers_the_count():
    # truth: A and B entered, A left (read twice): 1 inside
    g = feed(gate(), [("entry", "A"), ("entry", "B"), ("exit", "A"), ("exit", "A")])
    assert g.count() == 2 >= 1
    assert [a.kind for a in g.anomalies] == ["exit of a tag not inside"]


def test_a_missed_exit_keeps_the_person_counted():
    # truth: A entered and left (exit not read): 0 inside; the count stays 1 and F2 flags it against the cameras
    g = feed(gate(), [("entry", "A")])
    assert g.count() == 1 >= 0


def test_a_missed_entry_becomes_visible_when_that_person_leaves():
    # truth: B entered (not read), B left: 0 inside; the unexplained exit is an anomaly, count 1 > 0
    g = feed(gate(), [("exit", "B")])
    assert g.count() == 1
    assert g.anomalies[0].tag == "B"


def test_a_missed_exit_then_re_entry_is_flagged():
    # truth: A entered, left unread, entered again: 1 inside
    g = feed(gate(), [("entry", "A"), ("entry", "A")])
    assert g.count() >= 1 and len(g.anomalies) == 1


def test_an_untagged_exit_below_zero_is_an_error_state_not_zero():
    g = feed(gate(), [("entry", None), ("exit", None)])
    assert g.count() == 0
    g.record(GateEvent(10_000, "exit", None))
    assert g.error and "below zero" in g.error
    with pytest.raises(GateCountError, match="below zero"):
        g.claim(t_ns=11_000)
    g.record(GateEvent(12_000, "entry", None))             # later events do not repair an undefined count
    with pytest.raises(GateCountError):
        g.claim(t_ns=13_000)


def test_rezero_clears_the_error_and_the_anomalies_and_asks_the_kernel():
    g = feed(gate(), [("entry", "A"), ("entry", "A"), ("exit", None)])
    claim = g.rezero_claim(t_ns=50_000)
    assert claim["body"] == {"count": 0, "rezero": True} and "hmac" in claim
    assert g.count() == 0 and g.anomalies == () and g.error is None
    assert int(g.claim(t_ns=60_000)["seq"]) == int(claim["seq"]) + 1


def test_bad_input_is_refused():
    with pytest.raises(ValueError, match="hmac key"):
        PeopleGate("gate-1", b"")
    with pytest.raises(ValueError, match="direction"):
        GateEvent(0, "sideways", "A")
    with pytest.raises(ValueError, match="t_ns"):
        GateEvent(-1, "entry", "A")
    g = gate()
    g.record(GateEvent(5000, "entry", "A"))
    with pytest.raises(ValueError, match="older"):
        g.record(GateEvent(4000, "exit", "A"))


def test_a_count_above_the_limit_is_an_error_not_a_clamp():
    g = feed(gate(max_people=2), [("entry", "A"), ("entry", "B"), ("entry", "C")])
    with pytest.raises(GateCountError, match="max_people"):
        g.claim(t_ns=1)


def test_every_miss_and_double_pattern_of_one_persons_visits():
    """Brute force: one person enters, leaves, enters (truth: 1 inside); each event delivered 0, 1 or 2 times."""
    import itertools
    truth_events = [("entry", "P"), ("exit", "P"), ("entry", "P")]
    for copies in itertools.product((0, 1, 2), repeat=len(truth_events)):
        delivered = [e for e, n in zip(truth_events, copies) for _ in range(n)]
        g = feed(gate(), delivered)
        if copies[2] >= 1:                       # only a missed final entry can leave the count below the truth
            assert g.count() >= 1, copies
        if 2 in copies:                          # every doubled event leaves a trace
            assert g.anomalies, copies
        if copies[0] == 0 and copies[1] >= 1:    # an exit without a recorded entry leaves a trace
            assert g.anomalies, copies
        if copies == (1, 1, 1):
            assert g.count() == 1 and not g.anomalies
