"""The arbiter's memories, seen at its interface (DESIGN §3-5): sequence gaps, the reset input at a bad now, the
withdrawn guarantees each decision carries, and the exception timers behind the muting lamp (H1, H2).

Each test plays a scene on a fake clock (tests/kernel/seed_cells.py) and checks what the host sees: verdicts,
decisions and the values ``set_reset_input`` returns.
"""
from __future__ import annotations

import pytest

from kernel import Arbiter, CellConfig, Severity
from tests.kernel.cells import MS, design7, sealed_cam1_claim
from tests.kernel.seed_cells import (IN_PROCESS, KEY_HEX, TROLLEY_TAG, Cell, ExceptionSpec, alg1_cell, blockade_cell,
                                     person, started, trolley, zones_cell, zones_text)


def names(decision) -> set[str]:
    return decision.reason_names()


# --- C3: deletion is counted, per verdict and per source ---------------------------------------------------------

def test_each_verdict_counts_the_sequence_numbers_skipped_and_the_source_keeps_the_total():
    """C3 (deletion, a diagnostic): a claim accepted after seq n with seq n + k + 1 has skipped k sequence numbers;
    its verdict says k, and ``sequence_gaps`` sums them per source. cam1 sends 1, 4, 5, 9: gaps 0, 2, 0, 3,
    total 5."""
    arb = Arbiter(design7())
    verdicts = [arb.submit(sealed_cam1_claim(seq=seq, t_ns=t), t)
                for seq, t in [(1, 0), (4, 10 * MS), (5, 20 * MS), (9, 30 * MS)]]
    assert all(v.accepted for v in verdicts), verdicts
    assert [v.gap for v in verdicts] == [0, 2, 0, 3]
    assert arb.sequence_gaps() == {"cam1": 5}


# --- M1, S2: the reset input as an edge-detected level, at a bad now ------------------------------------------------

class _UncomparableTime(int):
    """An integer time whose comparison raises, as a broken host-side type might."""

    def __lt__(self, other):
        raise RuntimeError("cannot compare")


@pytest.mark.parametrize("bad_now", ["backwards", 1.5e9, "soon", None, "raises"])
def test_a_press_at_a_bad_now_registers_no_edge(bad_now):
    """M1, S2: set_reset_input returns whether the call registered a FALSE->TRUE edge, and never raises. A press
    with a now that went backwards, is not an int, or fails inside the arbiter registers none (False) and leaves
    the level FALSE: the next press at a good now is an edge (True)."""
    cell = Cell(zones_cell())
    cell.send_all()
    cell.now += 100 * MS
    assert cell.arb.decide(cell.now).state == Severity.INTERLOCK      # start-up: a reset is what it waits for
    now = {"backwards": cell.now - 200 * MS, "raises": _UncomparableTime(cell.now + 10 * MS)}.get(bad_now, bad_now)
    assert cell.arb.set_reset_input(True, now) is False
    cell.now += 20 * MS
    assert cell.arb.set_reset_input(True, cell.now) is True


# --- S3, C3: the withdrawn guarantees, as check-config states them, on every decision ------------------------------

def all_hmac_zones_cell() -> CellConfig:
    """Seed 001's robot cell with its camera on hmac: the automatic restart's reason is all it withdraws."""
    text = zones_text(restart="automatic").replace(
        'integrity = "crc32"\norigin = [0.0, 0.0]\n' + IN_PROCESS, f'integrity = "hmac"\nkey_hex = "{KEY_HEX}"\n'
        'origin = [0.0, 0.0]\n')
    return CellConfig.from_toml(text)


def restart_lines(decision) -> list[str]:
    return [g for g in decision.withdrawn if "restart" in g]


@pytest.mark.parametrize("cfg_of", [blockade_cell, all_hmac_zones_cell])
def test_an_automatic_restart_with_a_reason_is_withdrawn_once_on_every_decision(cfg_of):
    """S3: an automatic restart declared with the integrator's reason shows as a withdrawn guarantee on each
    decision, once, with the reason; a decision lists exactly what check-config lists."""
    cfg = cfg_of()
    assert cfg.restart_mode == "automatic" and cfg.automatic_reason
    arb = Arbiter(cfg)
    for d in (arb.decide(0), arb.decide(10 * MS)):
        (line,) = restart_lines(d)
        assert cfg.automatic_reason in line, line
        assert d.withdrawn == tuple(cfg.withdrawn_guarantees()), d.withdrawn


@pytest.mark.parametrize("restart", ["automatic", "manual"])
def test_no_restart_guarantee_is_withdrawn_without_a_declared_reason(restart):
    """S3: DESIGN §7's cell may restart automatically without a reason (it has nowhere a person can stand unseen),
    so nothing about the restart is withdrawn, and nothing in the manual mode either; its crc32 camera's
    masquerade detection is (C4)."""
    cfg = design7(restart)
    assert not cfg.automatic_reason
    d = Arbiter(cfg).decide(0)
    assert restart_lines(d) == [], d.withdrawn
    assert d.withdrawn == tuple(cfg.withdrawn_guarantees()) and any("cam1" in g for g in d.withdrawn), d.withdrawn


# --- H1, H2: the exception timers behind the muting lamp ------------------------------------------------------------
# Seed 001 Algorithm 1 (tests/kernel/seed_cells.py): danger zone 3.2 m, warning zone 4.5 m, the people excluded by
# the gate's zero count, tag T-17's trolley (0.8 x 0.6 m) exempt in the warning zone for at most MAX_MS, hold time
# 1000 ms, one decision every 50 ms. At x = 3.9 the trolley (x 3.5 .. 4.3) is in the warning zone only; at x = 5.3
# (x 4.9 .. 5.7) it and its tag are outside every zone.
MAX_MS = 2000
IN_WARNING, OUTSIDE = 3.9, 5.3
OTHER_TAG = "A-01"            # a second configured tag; it sorts before T-17


def exception_cell(*specs: ExceptionSpec) -> Cell:
    return started(alg1_cell(exceptions=specs or (ExceptionSpec(max_duration_ms=MAX_MS),)))


def put_trolley(cell: Cell, x: float, others=()) -> None:
    cell.objects["cam1"] = [trolley("trolley", x, 0.0)]
    cell.tags = [(TROLLEY_TAG, x, 0.0, 0.15), *others]


def lamp(decision) -> list[tuple[str, str, str, int]]:
    return [(e.tag, e.object, e.zone, e.time_left_ns // MS) for e in decision.exceptions]


def test_the_duration_runs_from_the_first_exempt_decision_in_a_zone_and_ends_exactly_at_its_maximum():
    """H2: the maximum duration runs per tag from its first exempt decision in a zone. Outside every zone the
    exempt trolley is listed with no zone ("") and its whole duration left, however long it stays there (longer
    than the hold time here); from its first decision in the warning zone (at t0) the lamp shows the zone and
    MAX - (now - t0) left; the last exempt decision is 50 ms before t0 + MAX, and at t0 + MAX the exception is
    over (WARN: the trolley is an object in the warning zone)."""
    cell = exception_cell()
    put_trolley(cell, OUTSIDE)
    for d in cell.run(1200):
        assert d.state == Severity.SAFE and "EXCEPTION_GRANTED" in names(d), d.reasons
        assert lamp(d) == [(TROLLEY_TAG, "cam1/trolley", "", MAX_MS)]
    put_trolley(cell, IN_WARNING)
    t0 = cell.now + 50 * MS
    for d in cell.run(MAX_MS):
        left = MAX_MS - (d.now - t0) // MS
        if left > 0:
            assert d.state == Severity.SAFE and lamp(d) == [(TROLLEY_TAG, "cam1/trolley", "warning", left)], (
                d.now, lamp(d), d.reasons)
        else:
            assert d.state == Severity.WARN and d.exceptions == () and "EXCEPTION_GRANTED" not in names(d), d.reasons


def test_an_exception_allowed_in_the_danger_zone_names_that_zone():
    """H2, DESIGN §3: the lamp names the zone the exempt object is in: the danger zone, the innermost zone of a cell
    without an interlock zone, where the exception explicitly allows it."""
    cell = exception_cell(ExceptionSpec(zones=("danger", "warning"), allow_danger=True))
    put_trolley(cell, 2.5)                                      # x 2.1 .. 2.9 m: the danger zone
    d = cell.step()
    assert d.state == Severity.SAFE and "EXCEPTION_GRANTED" in names(d), d.reasons
    assert [(e.tag, e.zone) for e in d.exceptions] == [(TROLLEY_TAG, "danger")]


def test_after_its_maximum_duration_a_tag_needs_the_hold_time_outside_all_zones_unbroken():
    """H2: after its maximum duration a tag gets no exception until it has been read (by a fresh tag source)
    outside all zones for the hold time. Here: expired in the warning zone; outside for 950 ms, then back: still
    none (WARN); outside again for 950 ms: still none (the hold restarted when it came back, and is not the sum of
    both stays); then outside until exactly the hold time has passed: back in the warning zone it is exempt
    again, with its whole duration. While it waits outside no exception is listed. A second configured tag, read
    inside the warning zone all along with no object to match, does not hold it up."""
    other = ExceptionSpec(tag=OTHER_TAG)
    cell = exception_cell(ExceptionSpec(max_duration_ms=MAX_MS), other)
    inside_other = [(OTHER_TAG, -3.9, 0.0, 0.15)]
    hold_ms = cell.cfg.timing.hold_ns // MS
    put_trolley(cell, IN_WARNING, inside_other)
    trace = cell.run(MAX_MS + 100)
    assert trace[0].state == Severity.SAFE and trace[-1].state == Severity.WARN, (trace[0].reasons,
                                                                                  trace[-1].reasons)
    for _ in range(2):
        put_trolley(cell, OUTSIDE, inside_other)
        outside = cell.run(hold_ms)                             # read outside at since, ..., since + hold - 50
        assert all(d.exceptions == () for d in outside), [lamp(d) for d in outside]
        put_trolley(cell, IN_WARNING, inside_other)
        back = cell.step()
        assert back.state == Severity.WARN and back.exceptions == (), (lamp(back), back.reasons)
    put_trolley(cell, OUTSIDE, inside_other)
    outside = cell.run(hold_ms + 50)                            # since, ..., since + hold: exactly the hold time
    assert all(d.exceptions == () for d in outside), [lamp(d) for d in outside]
    put_trolley(cell, IN_WARNING, inside_other)
    back = cell.step()
    assert back.state == Severity.SAFE and lamp(back) == [(TROLLEY_TAG, "cam1/trolley", "warning", MAX_MS)], (
        lamp(back), back.reasons)


def test_a_tag_matched_to_a_human_loses_its_exception_when_it_is_seen_on_a_trolley_next():
    """H1: a tag matched to a human loses its exception (until it has been outside all zones for the hold time):
    T-17 carried by a person in the warning zone, then, at the next decision, on an unclassified trolley at the
    same place, gives that trolley no exception (WARN), as it would have otherwise (SAFE)."""
    for carried_by_person_first in (False, True):
        cell = exception_cell()
        if carried_by_person_first:
            cell.objects["cam1"] = [person("carrier", IN_WARNING, 0.0)]
            cell.tags = [(TROLLEY_TAG, IN_WARNING, 0.0, 0.15)]
            with_person = cell.step()
            assert with_person.state == Severity.WARN and with_person.exceptions == (), with_person.reasons
        put_trolley(cell, IN_WARNING)
        d = cell.step()
        if carried_by_person_first:
            assert d.state == Severity.WARN and d.exceptions == (), (lamp(d), d.reasons)
        else:
            assert d.state == Severity.SAFE and [e.tag for e in d.exceptions] == [TROLLEY_TAG], d.reasons


def test_in_a_cell_of_the_most_zones_a_trolley_outside_them_all_is_listed_with_no_zone():
    """H2, DESIGN §3: an exempt object outside every zone is listed with the zone "" however many zones the cell
    has, up to the most docs/CONFIG.md allows (32): here danger, warning and 30 more warning zones out to 4.65 m, and
    the trolley 5.2 m away or more."""
    from kernel.config import MAX_ZONES
    text = zones_text(rtls=True, gate=True, people_excluded=True, exceptions=(ExceptionSpec(),))
    extra = "".join(f'\n[[zones]]\nname = "w{i}"\nkind = "warning"\ncircle = [0.0, 0.0, {4.5 + 0.005 * i:.3f}]\n'
                    for i in range(1, MAX_ZONES - 1))
    cfg = CellConfig.from_toml(text.replace("circle = [0.0, 0.0, 4.5]\n", "circle = [0.0, 0.0, 4.5]\n" + extra, 1))
    assert len(cfg.zones) == MAX_ZONES
    cell = started(cfg)
    put_trolley(cell, 5.6)                                      # x 5.2 .. 6.0 m
    d = cell.step()
    assert d.state == Severity.SAFE and [(e.tag, e.zone) for e in d.exceptions] == [(TROLLEY_TAG, "")], d.reasons
