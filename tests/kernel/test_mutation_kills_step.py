"""The judging step and its tables, pinned where mutation testing found them loosely tested
(docs/mutation/kernel.step.md, docs/mutation/kernel.tables.md, docs/mutation/kernel.facts.md).

Each test builds the measured facts of one decision by hand and checks ``kernel.step.step`` against the independent
specification ``proofs.spec`` (``agrees``: state, demand, exempt set, next memory and the reason codes the spec's
judgement implies, A1), and against the outcome the requirement's words give, worked out in the test. The thresholds
are those of the drift check (``proofs.enumerate``): TTL 200 ns, loss timeout 1,000 ns, self band 0.1 m, reach 1 m,
exception tag T1 with envelope 0.8 m and maximum duration 5,000 ns, standstill tolerance 0.02 m/s. The zones-3 profile
has three machine layers: zone 0 demands INTERLOCK, zone 1 STOP, zone 2 WARN.
"""
from __future__ import annotations

import dataclasses
import math

import pytest

from kernel.facts import AbstractInput, Limits, MachineState, ObjectFacts, SourceFacts, SourceLimit, TimingInput
from kernel.severity import Reason, Severity
from kernel.step import step
from kernel.tables import (FOLLOW_DEMAND, RULES, TRANSITIONS, Tables, Transition, default_matrix,
                           restart_transitions, transition_problems, validate_tables)
from proofs import enumerate as en

ZONES3 = "zones-3"
TABLES, SM = en.tables_for(ZONES3)
LIMITS = en.limits_for(SM)
NOW, TTL, TOL, ENVELOPE, MAX_DURATION, TAG = en.NOW, en.TTL, en.TOL, en.ENVELOPE, en.MAX_DURATION, en.TAG
SAFE, WARN, STOP, INTERLOCK = Severity.SAFE, Severity.WARN, Severity.STOP, Severity.INTERLOCK
ZONE = {0: frozenset({(0, 0)}), 1: frozenset({(1, 0)}), 2: frozenset({(2, 0)}), None: frozenset()}
FAR = en.FAR   # just beyond the reach: not alongside


def agrees(machine, facts, timing, limits=LIMITS, tables=TABLES, sm=SM):
    """The kernel's step at this point, after checking that it agrees with the spec in decision and reasons."""
    problems, reason_problems = en.compare(machine, facts, timing, tables, sm, limits)
    assert not problems and not reason_problems, (problems, reason_problems)
    return step(machine, facts, timing, tables, limits)


def trolley(ident="a", zone=1, covered=True, far_from=("b",), **changes) -> ObjectFacts:
    """An exception candidate: tag T1 read by the fresh tag source, inside its envelope, in a zone the exception
    allows, its needed cell covered by the fresh person detector (or not), far from the other objects."""
    obj = ObjectFacts(ident, "cam", ZONE[zone], tag=TAG, tag_source="rtls", envelope_m=0.5 * ENVELOPE,
                      needed_cells=1, covered_by=(("hog", 1),) if covered else (),
                      distances=tuple((o, FAR) for o in far_from))
    return dataclasses.replace(obj, **changes)


def person(ident="b", zone=None, source="cam2", far_from=("a",), **changes) -> ObjectFacts:
    """An unclassified detection (a possible person), far from the other objects."""
    obj = ObjectFacts(ident, source, ZONE[zone], counts_as_person=True, distances=tuple((o, FAR) for o in far_from))
    return dataclasses.replace(obj, **changes)


def scene(*objects, gate=(None, 0), declared=False, ages=None, **kw) -> AbstractInput:
    """The standard sources (fresh unless ``ages`` says otherwise), a gate with (count or None for no gate, age)."""
    count, age = gate
    srcs = en.sources({"gate": age, **(ages or {})}, count=count or 0, gate=count is not None, **kw)
    return AbstractInput(tuple(objects), srcs, False, declared)


def decide(*objects, machine=en.SAFE_MACHINE, timing=en.PLAIN_TIMING, limits=LIMITS, **kw):
    return agrees(machine, scene(*objects, **kw), timing, limits)


def reasons_of(res, subject=None) -> set[Reason]:
    return {r.reason for r in res.reasons if subject is None or r.subject == subject}


# --- H3: the people-excluded declaration -----------------------------------------------------------------------

def test_a_candidate_without_a_detector_is_exempt_under_a_declaration_that_a_zero_count_confirms():
    """H3: an object no person detector covers is eligible only under a valid people-excluded declaration, which
    needs the declaration itself and every count source fresh and reading zero."""
    res = decide(trolley(covered=False), gate=(0, 0), declared=True)
    assert res.exempt == frozenset({"a"}) and res.demand == SAFE


def test_the_declaration_is_void_without_a_count_source():
    """H3: the declaration is confirmed by count sources reading zero, at least one (kernel.step.x_count_facts__
    mutmut_15: with no gate at all, 'every count reads zero' held vacuously)."""
    res = decide(trolley(covered=False), gate=(None, 0), declared=True)
    assert res.exempt == frozenset() and res.demand == STOP
    assert Reason.EXCEPTION_CANCELLED_NO_DETECTOR in reasons_of(res, "a")


def test_the_declaration_is_void_while_a_gate_counts_people():
    """H3: a fresh gate that counts two people voids the declaration (x_count_facts__mutmut_16: the gate's mere
    existence confirmed it); F2: the count exceeds the one person seen (the trolley, unclassified), WARN."""
    res = decide(trolley(covered=False), gate=(2, 0), declared=True)
    assert res.exempt == frozenset() and res.demand == STOP
    assert Reason.PEOPLE_COUNT_ERROR in reasons_of(res)


def test_a_zero_count_without_a_declaration_makes_no_uncovered_object_eligible():
    """H3: the counts only confirm a declaration the cell makes; with none, an uncovered candidate stays a possible
    person (x_declaration_valid__mutmut_2: 'declared or (counts zero and no human)')."""
    res = decide(trolley(covered=False), gate=(0, 0), declared=False)
    assert res.exempt == frozenset() and res.demand == STOP


def test_human_evidence_anywhere_voids_the_declaration():
    """H3: while any human evidence exists the declaration is void, even if the human stands far away in an outer
    zone where it cancels nothing by itself (x_declaration_valid__mutmut_2)."""
    res = decide(trolley(covered=False), person(zone=2, human=True), gate=(0, 0), declared=True)
    assert res.exempt == frozenset() and res.demand == STOP
    assert res.human == frozenset({"b"})


# --- H2: the configured exception -----------------------------------------------------------------------------

def test_an_object_exactly_filling_the_envelope_is_inside_it():
    """H2: the object must be inside the envelope; one whose body needs exactly the configured radius is
    (x_exception_holds__mutmut_17: '<')."""
    res = decide(trolley(envelope_m=ENVELOPE))
    assert res.exempt == frozenset({"a"}) and res.demand == SAFE and res.exempt_zones == (("a", 1),)
    assert reasons_of(res, "a") == {Reason.EXCEPTION_GRANTED}
    res = decide(trolley(envelope_m=math.nextafter(ENVELOPE, 1.0)))
    assert res.exempt == frozenset() and res.demand == STOP


@pytest.mark.parametrize("elapsed, holds", [(0, True), (MAX_DURATION - 1, True), (MAX_DURATION, False)])
def test_an_exception_holds_for_its_maximum_duration_from_its_first_exempt_decision(elapsed, holds):
    """H2: within the maximum duration, counted from the tag's first exempt decision (now - started < max), the
    exception holds; at the maximum it ends (x_exception_holds__mutmut_24: now + started)."""
    timing = dataclasses.replace(en.PLAIN_TIMING, exception_started=((TAG, NOW - elapsed),))
    res = decide(trolley(), timing=timing)
    assert (res.exempt == frozenset({"a"})) is holds
    assert res.demand == (SAFE if holds else STOP)


def test_a_stale_tag_reading_lends_no_exception():
    """H2: the tag must be read from a fresh tag source; a reading as old as the TTL is stale
    (x_exception_holds__mutmut_3: the freshness check skipped for a configured tag)."""
    res = decide(trolley(), ages={"rtls": TTL})
    assert res.exempt == frozenset() and res.demand == STOP
    assert "rtls" not in res.fresh
    assert not reasons_of(res, "a") & {Reason.EXCEPTION_GRANTED, Reason.EXCEPTION_CANCELLED_HUMAN,
                                       Reason.EXCEPTION_CANCELLED_NO_DETECTOR, Reason.EXCEPTION_CANCELLED_PERSON_NEAR}


def test_a_merged_tagged_detection_is_in_zone_0_where_its_exception_does_not_hold():
    """T3: a detection merged with the machine is in zone 0, whatever layer its own shape meets; an exception
    configured for zones 1 and 2 only does not hold there, so no exception is even a candidate, and none is
    cancelled (x_exception_holds__mutmut_9, x_judge_objects__mutmut_31: the zone taken without the merge)."""
    limits = en.limits_for(SM, zones=(1, 2))
    merged = trolley(zone=2, own_gap_m=0.0, own_excess_m=0.5)
    res = decide(merged, limits=limits)
    assert res.demand == INTERLOCK                        # zone 0: interlock
    assert reasons_of(res, "a") == {Reason.MERGED_DETECTION}


# --- H1: cancellation by a possible person ----------------------------------------------------------------------

def test_a_person_merged_with_the_machine_cancels_an_exception_in_every_zone():
    """T3, H1: a merge is in zone 0, the nearest, so it cancels the trolley's exception in zone 1 although its own
    shape meets only zone 2 and it stands far away (x_exempt_objects__mutmut_22, x_zone_of__mutmut_6)."""
    merged_person = person(zone=2, own_gap_m=0.0, own_excess_m=0.5)
    res = decide(trolley(zone=1), merged_person)
    assert res.exempt == frozenset() and res.demand == INTERLOCK
    assert Reason.EXCEPTION_CANCELLED_PERSON_NEAR in reasons_of(res, "a")
    # the same person not merged, in zone 2, is in an outer zone and far: the exception holds
    res = decide(trolley(zone=1), person(zone=2))
    assert res.exempt == frozenset({"a"}) and res.demand == WARN


def test_a_possible_person_in_the_same_zone_cancels_an_exception():
    """H1: a person in the same or a nearer zone cancels the exception, even far away (x_exempt_objects__
    mutmut_25: only a nearer zone)."""
    res = decide(trolley(zone=1), person(zone=1))
    assert res.exempt == frozenset() and res.demand == STOP
    res = decide(trolley(zone=1), person(zone=0))
    assert res.exempt == frozenset() and res.demand == INTERLOCK


# --- H1: human evidence -----------------------------------------------------------------------------------------

def test_a_claim_that_says_human_is_never_exempt():
    """H1: a detection whose own claim gives human evidence gets no exception and is reported human
    (x_human_evidence__mutmut_1, x_judge_objects__mutmut_9, x_judge_objects__mutmut_42)."""
    res = decide(trolley(human=True))
    assert res.exempt == frozenset() and res.demand == STOP and res.human == frozenset({"a"})
    assert Reason.EXCEPTION_CANCELLED_HUMAN in reasons_of(res, "a")


def test_an_overlapping_detection_of_a_fresh_person_detector_is_human_evidence():
    """H1: human evidence from any source: a fresh person detector's detection overlapping the trolley cancels its
    exception (x_human_evidence__mutmut_2); a stale detector's is no evidence (C2)."""
    res = decide(trolley(human_from=frozenset({"hog"}), covered_by=()), declared=True, gate=(0, 0))
    assert res.exempt == frozenset() and res.human == frozenset({"a"}) and res.demand == STOP
    res = decide(trolley(human_from=frozenset({"hog"}), covered_by=()), declared=True, gate=(0, 0),
                 ages={"hog": TTL})
    assert res.exempt == frozenset({"a"}) and res.human == frozenset()


# --- T3, H4: the machine itself ----------------------------------------------------------------------------------

def test_a_human_detection_within_the_self_band_is_a_merge_not_the_machine():
    """H4: a detection with human evidence is never the machine itself, at worst a merge, in zone 0
    (x_judge_objects__mutmut_16: judged without its human evidence)."""
    res = decide(person("b", zone=2, own_gap_m=0.0, own_excess_m=0.0, human=True, far_from=()))
    assert res.demand == INTERLOCK and res.objects_judged == 1
    assert reasons_of(res, "b") == {Reason.MERGED_DETECTION}


def test_the_self_band_includes_its_edge():
    """T3: a detection within the self band (distance from the machine's body <= the band, reaching no further
    than the band beyond it) is the machine itself (x_own_judgement__mutmut_4 and _7: '<' at either edge)."""
    res = decide(person("b", zone=2, own_gap_m=TOL, own_excess_m=TOL, far_from=()))
    assert res.demand == SAFE and res.objects_judged == 0 and res.reasons == ()
    beyond = math.nextafter(TOL, 1.0)
    res = decide(person("b", zone=2, own_gap_m=TOL, own_excess_m=beyond, far_from=()))      # reaches beyond: merge
    assert res.demand == INTERLOCK and reasons_of(res, "b") == {Reason.MERGED_DETECTION}
    res = decide(person("b", zone=2, own_gap_m=beyond, own_excess_m=beyond, far_from=()))   # apart: an object
    assert res.demand == WARN and reasons_of(res, "b") == {Reason.OVERLAP}


def test_a_merged_detection_is_explained_by_the_object_area_overlap():
    """T3: a merged detection counts as object-area x object-area overlap; the reason names the layers met,
    that pair included (x_layer_detail__mutmut_5)."""
    tables, sm = en.tables_for("blockade")
    obj = ObjectFacts("b", "cam", frozenset({(2, 2)}), own_gap_m=0.0, own_excess_m=0.5)
    res = agrees(en.SAFE_MACHINE, scene(obj), en.PLAIN_TIMING, en.limits_for(sm), tables, sm)
    (reason,) = [r for r in res.reasons if r.subject == "b"]
    assert reason.reason == Reason.MERGED_DETECTION and reason.severity == STOP
    assert reason.detail == "objectxobject,warningxwarning"


# --- every object is judged, in any order ------------------------------------------------------------------------

ZONE1_OBJECT = person("z", zone=1, far_from=())


@pytest.mark.parametrize("first, fresh_ages, limits", [
    # a detection of a stale (optional) person detector: no evidence (C2) (x_judge_objects__mutmut_5)
    (person("h", source="hog", zone=0, far_from=()), {"hog": TTL}, LIMITS),
    # the low machine's own floor shadow: the machine's (H4) (x_judge_objects__mutmut_8)
    (ObjectFacts("s", "", ZONE[0], unobserved=True, machine_shadow=True), {},
     dataclasses.replace(LIMITS, machine_height_m=0.5, min_person_height_m=1.0)),
    # the machine itself (T3) (x_judge_objects__mutmut_24)
    (person("m", zone=0, own_gap_m=0.0, own_excess_m=0.0, far_from=()), {}, LIMITS),
], ids=["stale-source", "machine-shadow", "self"])
def test_an_object_that_is_no_evidence_does_not_hide_the_objects_after_it(first, fresh_ages, limits):
    """Each object is judged on its own: one that is dropped (no fresh evidence, the machine's shadow, the machine
    itself) is skipped, and the detection in zone 1 after it still demands STOP. The step counts one object."""
    res = decide(first, ZONE1_OBJECT, ages=fresh_ages, limits=limits)
    assert res.demand == STOP and res.objects_judged == 1
    assert reasons_of(res, "z") == {Reason.OVERLAP}


def test_the_step_reports_the_exempt_objects_and_how_many_objects_it_judged():
    """The step's result names the exempt objects (the muting lamp) and counts the objects that are evidence and
    not the machine itself (x_step__mutmut_110, _114, _123)."""
    res = decide(trolley(zone=1, far_from=("b", "m")), person(zone=2, far_from=("a",)),
                 person("m", zone=0, own_gap_m=0.0, own_excess_m=0.0, far_from=()))
    assert res.exempt == frozenset({"a"}) and res.exempt_zones == (("a", 1),)
    assert res.objects_judged == 2


# --- F2: people counts ---------------------------------------------------------------------------------------

@pytest.mark.parametrize("count, objects, error", [
    (1, [person("p")], False),                        # one unclassified object accounts for one count
    (1, [person("p", human=True, counts_as_person=False)], False),   # so does a human one
    (2, [person("p")], True),                         # a count of two exceeds the one person seen
    (1, [], True),                                    # a count of one with nobody seen
    (1, [person("v", counts_as_person=False)], True),     # a labelled vehicle is no person
    (1, [ObjectFacts("u", "", frozenset(), unobserved=True)], True),   # nor an unobserved region
    (2, [person("p"), person("q")], False),           # two seen by the same source
    (2, [person("p"), person("q", source="cam")], True),   # the most seen by any one source is one
    (1, [trolley("t", zone=2, far_from=())], True),   # an exempt trolley accounts for nobody
], ids=["one-seen", "one-human", "two-counted", "none-seen", "vehicle", "unobserved", "two-same-source",
        "two-sources", "exempt"])
def test_a_count_error_is_a_count_above_the_most_people_any_one_source_sees(count, objects, error):
    """F2: the persons seen are a lower bound: the most non-exempt human or unclassified detections of any one
    source (sources may see the same person); a count above it is a count error, WARN
    (x_persons_seen__mutmut_2, _3, _4, _5, _6, _9, _13, _14, _19)."""
    res = decide(*objects, gate=(count, 0))
    assert (Reason.PEOPLE_COUNT_ERROR in reasons_of(res)) is error
    assert res.demand == (WARN if error else SAFE)


# --- overspeed -----------------------------------------------------------------------------------------------

def test_a_machine_reporting_exactly_its_allowed_speed_is_not_overspeed():
    """The allowed speed (plus the float rounding allowance) may be reported; the next float above it is
    overspeed, STOP (x_overspeed__mutmut_16: '>=')."""
    bound = 0.5 + en.spec.SPEED_ROUNDING
    timing = dataclasses.replace(en.PLAIN_TIMING, allowed_speed_mps=0.5)
    for speed, over in ((bound, False), (math.nextafter(bound, 1.0), True)):
        res = agrees(en.SAFE_MACHINE, scene(speed=speed, machine=True), timing)
        assert (Reason.OVERSPEED in reasons_of(res)) is over
        assert res.demand == (STOP if over else SAFE)


# --- C2: a source without limits ---------------------------------------------------------------------------------

def test_a_required_source_without_configured_limits_is_lost():
    """C2: a source without configured limits is never fresh and, if required, lost: an incomplete configuration
    reads as danger (xǁLimitsǁsource__mutmut_3: the lookup raised instead of answering None)."""
    assert Limits().source("cam") is None
    limits = Limits((SourceLimit("gate", TTL, en.LOSS),))
    facts = AbstractInput((), (SourceFacts("cam", "depth", True, 0), SourceFacts("gate", "gate", True, 0, 0)))
    res = agrees(en.SAFE_MACHINE, facts, en.PLAIN_TIMING, limits)
    assert res.demand == INTERLOCK and res.fresh == frozenset({"gate"})
    assert [r.subject for r in res.reasons if r.reason == Reason.SOURCE_LOST] == ["cam"]


# --- the state machine (S1-S3) ---------------------------------------------------------------------------------

HOLD, CYCLE = en.HOLD, en.CYCLE


def transition_facts(ages=0, obj=frozenset()) -> AbstractInput:
    """The transition part's required sources (a camera, a gate reading zero, a stopped machine), all with the same
    age, and one object meeting ``obj``."""
    srcs = (SourceFacts("cam", "depth", True, ages), SourceFacts("gate", "gate", True, ages, 0),
            SourceFacts("agv", "machine", True, ages, 0.0))
    return AbstractInput((ObjectFacts("a", "cam", obj),), srcs)


def test_a_demand_of_stop_is_not_explained_as_a_restart_awaited():
    """A1: a detection in zone 1 takes a SAFE machine to STOP; the STOP is the demand's, not a hold or reset awaited
    (x_guards__mutmut_27: the demand_stop guard read as 'worse than STOP')."""
    res = decide(person("z", zone=1, far_from=()))
    assert res.state == STOP and res.demand == STOP
    assert not {r for r in res.reasons if r.subject == "restart"}


def test_a_reset_edge_is_answered_only_where_it_is_judged():
    """S2, S3: a reset edge is judged in INTERLOCK and, in the manual restart mode, in STOP; elsewhere it is not
    answered at all (x_state_reasons__mutmut_5)."""
    edge = dataclasses.replace(en.PLAIN_TIMING, reset_edge=True)
    res = decide(timing=edge)
    assert res.state == SAFE
    assert not reasons_of(res) & {Reason.RESET_ACCEPTED, Reason.RESET_REFUSED}
    auto, sm = en.tables_for("zones-3-auto")
    stop = MachineState(int(STOP), None, NOW - 10, True)
    res = agrees(stop, transition_facts(obj=ZONE[1]), TimingInput(NOW, True, True, HOLD, CYCLE),
                 en.TRANSITION_LIMITS, auto, sm)
    assert res.state == STOP and not reasons_of(res) & {Reason.RESET_ACCEPTED, Reason.RESET_REFUSED}


def test_evidence_dated_after_now_does_not_shorten_the_hold():
    """S2: the machine leaves STOP only once the hold has run since t_c on the arbiter's own clock
    (now - t_c >= hold); evidence dated after t_c + hold, which only a clock ahead of now could give, does not
    shorten it (x_guards__mutmut_12: now + t_c). Automatic restart mode, so that no reset is needed."""
    auto, sm = en.tables_for("zones-3-auto")
    run_start = NOW - HOLD // 2
    stop = MachineState(int(STOP), run_start, NOW - 10, True)
    timing = TimingInput(NOW, False, True, HOLD, CYCLE)
    res = agrees(stop, transition_facts(ages=-HOLD), timing, en.TRANSITION_LIMITS, auto, sm)
    assert res.state == STOP and res.machine.run_start == run_start
    assert Reason.HOLD_RUNNING in reasons_of(res, "restart")
    # once the hold has run (and the evidence is new), it restarts
    stop = MachineState(int(STOP), NOW - HOLD, NOW - 10, True)
    res = agrees(stop, transition_facts(ages=0), timing, en.TRANSITION_LIMITS, auto, sm)
    assert res.state == SAFE


def test_a_reset_is_refused_while_a_required_source_is_stale_whatever_the_rule_table_says():
    """S2: a reset edge is accepted only with every required source fresh, in itself, and not only through the
    STOP the staleness rule demands: with the rule lowered to WARN in the table (below its floor, as the proofs'
    negative controls do), a stale camera still refuses the reset (x_guards__mutmut_2)."""
    lowered = dataclasses.replace(TABLES, rules=tuple(
        dataclasses.replace(r, severity=WARN) if r.condition == "source_stale" else r for r in RULES))
    latched = MachineState(int(INTERLOCK), None, NOW - 10, True)
    facts = AbstractInput((ObjectFacts("a", "cam"),), (SourceFacts("cam", "depth", True, en.T_TTL),
                                                       SourceFacts("gate", "gate", True, 0, 0)))
    res = step(latched, facts, TimingInput(NOW, True, True, HOLD, CYCLE), lowered, en.TRANSITION_LIMITS)
    assert res.demand == WARN and res.state == INTERLOCK
    assert Reason.RESET_REFUSED in reasons_of(res)
    fresh = dataclasses.replace(facts, sources=(SourceFacts("cam", "depth", True, 0),
                                                SourceFacts("gate", "gate", True, 0, 0)))
    assert step(latched, fresh, TimingInput(NOW, True, True, HOLD, CYCLE), lowered,
                en.TRANSITION_LIMITS).state == STOP


# --- kernel.tables: the restart mode (S3) ---------------------------------------------------------------------

MATRIX = default_matrix("zones", ("interlock", "danger", "warning"))


def restart_row(tables: Tables) -> Transition:
    """STOP's row that leads to the demanded state."""
    (row,) = [t for t in tables.transitions if t.source == STOP and t.target == FOLLOW_DEMAND]
    return row


def leaves_stop_without_a_reset(tables: Tables) -> bool:
    """A STOP machine whose demand has been clear for longer than the hold, with evidence newer than t_c + hold,
    and no reset edge: does it leave STOP?"""
    stop = MachineState(int(STOP), NOW - HOLD - 1, NOW - 10, True)
    res = step(stop, transition_facts(), TimingInput(NOW, False, True, HOLD, CYCLE), tables, en.TRANSITION_LIMITS)
    return res.state != STOP


@pytest.mark.parametrize("start", ["manual", "automatic"])
def test_the_manual_restart_mode_needs_a_reset_and_the_automatic_mode_does_not(start):
    """S3: in the manual mode (the default) a machine leaves STOP by the restart rule and then a reset edge; in the
    automatic mode by the restart rule alone. Either mode can be set from tables in either mode
    (x_restart_transitions__mutmut_4, _6, _7, _9, _10, _37, _38)."""
    base = Tables(MATRIX).with_restart_mode(start)
    manual, automatic = base.with_restart_mode("manual"), base.with_restart_mode("automatic")
    for tables in (manual, automatic):
        validate_tables(tables, MATRIX)
    assert manual.restart_mode == "manual" and automatic.restart_mode == "automatic"
    assert not leaves_stop_without_a_reset(manual)
    assert leaves_stop_without_a_reset(automatic)
    assert restart_row(manual).guard == "restart_and_reset" and restart_row(automatic).guard == "restart_ok"


def test_the_restart_row_cites_the_requirement_that_rules_it():
    """DESIGN §5: S3 is the manual restart mode (restart rule and then a reset edge); the automatic mode's row is
    the restart rule of S2 alone. Every other row keeps its own requirement (x_restart_transitions__mutmut_13 to
    _22, _29)."""
    for start in (TRANSITIONS, restart_transitions("automatic")):
        manual, automatic = restart_transitions("manual", start), restart_transitions("automatic", start)
        assert restart_row(Tables(MATRIX, RULES, manual)).requirement == "S3"
        assert restart_row(Tables(MATRIX, RULES, automatic)).requirement == "S2"
        for rows in (manual, automatic):
            assert [t.requirement for t in rows if t.target != FOLLOW_DEMAND or t.source != STOP] == \
                [t.requirement for t in TRANSITIONS if t.target != FOLLOW_DEMAND or t.source != STOP]


def test_an_unknown_restart_mode_is_refused_by_name():
    """S3: the restart mode is 'manual' or 'automatic'; any other is refused, and the refusal names it
    (x_restart_transitions__mutmut_2)."""
    with pytest.raises(ValueError, match="unknown restart mode 'sometimes'"):
        Tables(MATRIX).with_restart_mode("sometimes")


def test_changing_the_restart_mode_keeps_every_other_row_of_the_table():
    """Only the STOP row that leads to the demanded state differs between the modes: a table whose other rows were
    changed (here SAFE latches on a STOP demand, a stricter machine) keeps them (xǁTablesǁwith_restart_mode__
    mutmut_10: the rows taken from the default table instead)."""
    stricter = tuple(Transition(t.source, t.guard, INTERLOCK, t.requirement)
                     if (t.source, t.guard) == (SAFE, "demand_stop") else t for t in TRANSITIONS)
    tables = Tables(MATRIX, RULES, stricter)
    for mode in ("manual", "automatic"):
        changed = tables.with_restart_mode(mode).transitions
        assert len(changed) == len(stricter)
        differing = [(old, new) for old, new in zip(stricter, changed) if old != new]
        assert all(old.source == STOP and old.target == FOLLOW_DEMAND for old, _ in differing)
        assert (SAFE, "demand_stop", INTERLOCK) in [(t.source, t.guard, t.target) for t in changed]


def test_a_state_reachable_only_at_the_end_of_a_chain_of_rows_is_reachable():
    """E2: the table check refuses an unreachable state; a state reached from the start state only through three
    others in turn (INTERLOCK -> STOP -> WARN -> SAFE -> INTERLOCK) is reachable, and such a table raises no problem
    (x_transition_problems__mutmut_19: only the states reached by the last round were kept)."""
    chain = (Transition(INTERLOCK, "otherwise", STOP, "S2"), Transition(STOP, "otherwise", WARN, "S2"),
             Transition(WARN, "otherwise", SAFE, "S1"), Transition(SAFE, "otherwise", INTERLOCK, "S1"))
    assert transition_problems(chain) == []
    broken = chain[:2] + (Transition(WARN, "otherwise", WARN, "S1"), chain[3])
    assert transition_problems(broken) == ["SAFE is unreachable from the start state"]
