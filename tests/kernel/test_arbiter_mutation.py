"""A rejected claim's verdict says whose claim it was (C1, the audit log's `verdict`, docs/AUDIT_LOG.md).

A rejection discards the claim, so the verdict is the only record of which source sent what: it names the source
and the sequence number the claim carried, as far as they are well-formed, and never echoes a malformed or
unbounded value back (a source id is at most 64 characters, a sequence number is an integer, not a boolean).
"""
from __future__ import annotations

import re

import pytest

from kernel import Arbiter, CellConfig, Reason, Severity
from kernel import wire
from tests.kernel.cells import MS, design7, design7_text, sealed_cam1_claim
from tests.kernel.seed_cells import GATE_KEY_HEX, STRAIGHT, blockade_cell, blockade_text, disc, started, zones_cell

GATE_KEY = bytes.fromhex(GATE_KEY_HEX)



def test_a_rejected_claim_names_its_source_and_seq():
    """A corrupted claim (crc32 mismatch) is rejected, and its verdict still says it came from cam1 as seq 5."""
    claim = sealed_cam1_claim(seq=5)
    claim["crc32"] = "00000000" if claim["crc32"] != "00000000" else "00000001"
    v = Arbiter(design7()).submit(claim, 0)
    assert v.accepted is False and v.reason == Reason.CRC_MISMATCH, v     # a bool in the audit log, not null
    assert v.source == "cam1" and v.seq == 5, v


@pytest.mark.parametrize("source,named", [
    ("x" * 100, "x" * 64),        # an unbounded id is cut to the 64 characters an id may have
    ("x" * 65, "x" * 64),
    ("x" * 64, "x" * 64),
    (7, ""),                      # not a string: nothing is echoed
    (None, ""),
])
def test_an_unknown_source_is_named_at_most_64_characters_and_only_if_a_string(source, named):
    v = Arbiter(design7()).submit(sealed_cam1_claim(seq=5, source=source), 0)
    assert not v.accepted and v.reason == Reason.UNKNOWN_SOURCE, v
    assert v.source == named, v       # the seq echo: test_a_rejected_claim_names_its_source_and_seq


@pytest.mark.parametrize("seq", ["05", "five", True, 5.0, None])
def test_a_seq_that_is_not_an_integer_is_refused_and_not_echoed(seq):
    """WIRE_FORMAT: seq is a decimal string (no leading zeros; true/false and numbers are not): the claim is
    refused (SCHEMA, naming seq) and its verdict carries no sequence number."""
    v = Arbiter(design7()).submit(sealed_cam1_claim(seq=seq), 0)
    assert not v.accepted and v.reason == Reason.SCHEMA and "seq" in v.detail, v
    assert v.source == "cam1" and v.seq is None, v


@pytest.mark.parametrize("raw", [["cam1", 5], "cam1", 5, None])
def test_something_that_is_not_a_claim_names_no_source_and_no_seq(raw):
    v = Arbiter(design7()).submit(raw, 0)
    assert not v.accepted and v.reason == Reason.NOT_A_CLAIM, v
    assert v.source == "" and v.seq is None, v


def test_an_arbiter_needs_a_cell_configuration_and_says_so():
    """The embedding API refuses anything but a CellConfig (e.g. the TOML text itself), naming what it needs."""
    with pytest.raises(TypeError, match=r"^Arbiter needs a CellConfig \(use CellConfig\.from_toml or from_dict\)$"):
        Arbiter(design7_text())


def test_only_a_higher_epoch_is_logged_as_re_basing_the_sequence():
    """C3: an adapter restart (a higher epoch) re-bases the sequence and the verdict says so, naming the epoch; a
    first claim and the claims of an unchanged epoch are accepted with nothing to log. Each verdict names the
    source and seq it accepted."""
    arb = Arbiter(design7())
    verdicts = [arb.submit(wire.seal(wire.objects_claim("cam1", epoch, seq, t, "0", []), "crc32"), t)
                for epoch, seq, t in [(0, 5, 0), (0, 6, 10 * MS), (2, 1, 20 * MS), (2, 2, 30 * MS)]]
    assert all(v.accepted for v in verdicts), verdicts
    assert [(v.source, v.seq, v.gap) for v in verdicts] == [("cam1", 5, 0), ("cam1", 6, 0), ("cam1", 1, 0),
                                                           ("cam1", 2, 0)]
    assert [v.detail for v in verdicts[:2]] == ["", ""]
    assert re.search(r"(?<!\d)epoch 2(?!\d)", verdicts[2].detail) and "re-bases" in verdicts[2].detail, verdicts[2]
    assert verdicts[3].detail == ""


def test_a_refused_rezero_is_a_complete_rejection_that_changes_nothing():
    """F2: re-zeroing needs the cell observed empty. Refused, the verdict is a rejection of that gate's claim
    (REZERO_REFUSED, saying why), and like any rejection it has the effect of a lost claim (C1): its seq is not
    consumed, so the gate's next claim with that seq is accepted."""
    cfg = zones_cell(gate=True)
    arb = Arbiter(cfg)

    def count(seq, rezero):
        return wire.seal(wire.people_count_claim("gate", 0, seq, 0, 0, rezero=rezero), "hmac", GATE_KEY)

    refused = arb.submit(count(5, True), 0)                      # nothing observed yet
    assert refused.to_json() == {"accepted": False, "reason": "REZERO_REFUSED", "detail": refused.detail,
                                 "source": "gate", "seq": 5, "gap": 0}
    assert refused.detail == "re-zeroing needs the cell observed empty", refused.detail
    again = arb.submit(count(5, False), 0)
    assert again.accepted and again.seq == 5 and again.gap == 0, again


@pytest.mark.parametrize("now,type_name", [(1.5e9, "float"), ("soon", "str"), (None, "NoneType")])
def test_a_decide_with_a_non_integer_now_says_what_it_was_given(now, type_name):
    """M1 (DESIGN §3: now must be an int; anything else is its own typed fault): the interlock decision's reason
    is CLOCK_NOT_INTEGER, naming the requirement (an int of nanoseconds) and the type the host passed instead."""
    arb = Arbiter(design7())
    d = arb.decide(now)
    (reason,) = d.reasons
    assert d.state == Severity.INTERLOCK and not d.energy
    assert reason.reason == Reason.CLOCK_NOT_INTEGER and reason.subject == "clock", reason
    assert "int of nanoseconds" in reason.detail and re.search(rf"(?<!\w){type_name}(?!\w)", reason.detail), reason.detail


def test_a_claim_submitted_with_a_bad_or_backward_now_is_refused_naming_the_clock_values():
    """M1: submit with a now before the largest now seen is refused as CLOCK_BACKWARDS, one that is not an
    integer as CLOCK_NOT_INTEGER (its own typed fault); the verdict gives the now it was handed."""
    arb = Arbiter(design7())
    claim = sealed_cam1_claim(seq=1)
    assert arb.submit(claim, 20 * MS).accepted
    back = arb.submit(sealed_cam1_claim(seq=2), 10 * MS)
    assert (back.accepted, back.reason) == (False, Reason.CLOCK_BACKWARDS), back
    assert str(10 * MS) in back.detail and str(20 * MS) in back.detail, back.detail
    odd = arb.submit(sealed_cam1_claim(seq=2), 2.5e7)
    assert (odd.accepted, odd.reason) == (False, Reason.CLOCK_NOT_INTEGER), odd
    assert "25000000.0" in odd.detail and "float" in odd.detail, odd.detail


def test_decisions_are_numbered_from_one_and_an_internal_error_takes_its_number():
    """A decision's counter is how many decisions the arbiter has made, this one included: 1 for the first. A host
    or an auditor reading the log sees a restarted arbiter (back to 1) and a missing decision (a gap), and a
    decision that ended in an internal error (E2) is numbered like any other."""
    arb = Arbiter(design7())
    first = arb.decide(0)
    failed = arb.decide("not a time")                       # M1: INTERLOCK with CLOCK_NOT_INTEGER, still decision 2
    third = arb.decide(MS)
    assert [d.counter for d in (first, failed, third)] == [1, 2, 3]
    assert failed.reasons[0].reason == Reason.CLOCK_NOT_INTEGER, failed
    assert Arbiter(design7()).decide(0).counter == 1


def test_the_ramp_after_a_slow_down_ends_exactly_at_the_ramp_time():
    """DESIGN §3: after a lowering of the permitted speed the machine has the ramp time (500 ms here) to slow
    down. The old speed is still allowed 1 ns before the ramp time has passed and is OVERSPEED (STOP) at it."""
    cell = started(blockade_cell(max_yaw_rate_rps=STRAIGHT), agv=(0.0, 0.0, 0.0, 0.8))
    cell.objects["cam1"] = [disc("dummy", -2.85, 0.0, 0.1)]     # behind: warning x warning whatever the speed
    slowed = cell.step()
    assert slowed.state == Severity.WARN, slowed.reasons          # permitted 0.5 m/s from this decision on
    ramp_ns = cell.cfg.timing.ramp_ns

    def decide_at(t_ns):
        cell.now = t_ns
        cell.send_all()
        return cell.arb.decide(t_ns)

    for t in range(slowed.now + 50 * MS, slowed.now + ramp_ns - 1, 50 * MS):   # within max_cycle of each other
        decide_at(t)
    last_moment = decide_at(slowed.now + ramp_ns - 1)
    assert last_moment.state == Severity.WARN, last_moment.reasons
    ramp_over = decide_at(slowed.now + ramp_ns)
    assert ramp_over.state == Severity.STOP and "OVERSPEED" in ramp_over.reason_names(), ramp_over.reasons


def test_a_clear_decision_gives_the_single_reason_clear_for_the_cell():
    """A1: every decision names at least one reason; with nothing to report it is SAFE / CLEAR about the cell,
    as the decision table and the audit log show it."""
    cell = started(blockade_cell(), agv=(0.0, 0.0, 0.0, 0.0))
    clear = cell.step()
    assert clear.state == Severity.SAFE, clear.reasons
    assert [r.to_json() for r in clear.reasons] == [
        {"severity": "SAFE", "reason": "CLEAR", "subject": "cell", "detail": "", "requirement": "A1"}]


@pytest.mark.parametrize("reported_mps,overspeed", [(1.9, False), (2.0, False), (2.0 + 1e-9, False), (2.01, True)])
def test_the_permitted_speed_is_the_states_fraction_of_the_machines_maximum(reported_mps, overspeed):
    """DESIGN §3: SAFE permits speeds.safe x max_speed. With a maximum of 2 m/s and safe = 1.0 an AGV may report
    up to 2 m/s (with the kernel's float tolerance of 1e-9 m/s); above that it is OVERSPEED (STOP). (The seed cells'
    maximum of 1 m/s cannot tell x from /.)"""
    cfg = CellConfig.from_toml(blockade_text().replace("max_speed_mps = 1.0", "max_speed_mps = 2.0"))
    cell = started(cfg, agv=(0.0, 0.0, 0.0, 0.0))
    cell.agv = (0.0, 0.0, 0.0, reported_mps)
    d = cell.step()
    assert ("OVERSPEED" in d.reason_names()) is overspeed, d.reasons
    assert d.state == (Severity.STOP if overspeed else Severity.SAFE), d.reasons


class _UncomparableTime(int):
    """An integer time whose comparison raises, as a broken host-side type might."""

    def __lt__(self, other):
        raise RuntimeError("cannot compare")


def test_a_reset_input_that_raises_inside_the_arbiter_fails_towards_interlock():
    """E2: set_reset_input never raises; if anything inside it does, the arbiter treats it as a clock fault and
    the next decision is INTERLOCK (CLOCK_BACKWARDS), not a silently ignored button press."""
    cell = started(blockade_cell(), agv=(0.0, 0.0, 0.0, 0.0))
    assert cell.step().state == Severity.SAFE
    cell.arb.set_reset_input(True, _UncomparableTime(cell.now + MS))   # must not raise
    after = cell.step()
    assert after.state == Severity.INTERLOCK and "CLOCK_BACKWARDS" in after.reason_names(), after.reasons
