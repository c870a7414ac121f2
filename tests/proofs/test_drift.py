"""The drift check compares the kernel's step with the spec; it must see a changed table or a changed spec."""
from __future__ import annotations

import dataclasses
import itertools

from kernel.severity import Severity
from proofs import enumerate as en
from proofs import properties as P
from proofs import spec
from proofs.ops import PY
from proofs.symbolic import point_of


def test_transition_part_agrees():
    r = en.run_part("transitions", "zones-2", workers=1)
    assert r.points > 20_000 and not r.failures and not r.reason_failures


def test_drift_sees_a_changed_kernel_table():
    tables, _ = en.tables_for("zones-3")
    broken = P.set_rule("source_stale", Severity.WARN)(tables)
    r = en.run_part("transitions", "zones-3", workers=1, tables=broken)
    assert r.failures


def test_drift_sees_a_changed_matrix():
    tables, _ = en.tables_for("blockade")
    r = en.run_part("single", "blockade", workers=1, tables=P.set_cell(2, 2, Severity.SAFE)(tables))
    assert r.failures


def test_spec_fault_is_visible_on_enumerated_points():
    """A spec with 'exception kept for a human' disagrees with the kernel somewhere in the joint space."""
    tables, sm = en.tables_for("zones-3")
    limits = en.limits_for(sm)
    from kernel.step import step
    for machine, facts, timing in itertools.islice(en.joint_points("zones-3"), 0, 200_000, 7):
        pt = point_of(machine, facts, timing, limits, sm.n_machine, sm.n_object)
        if spec.spec_step(PY, pt, sm, faults=frozenset({"exempt_human"})).state != step(machine, facts, timing,
                                                                                        tables, limits).state:
            return
    raise AssertionError("the broken spec agreed with the kernel on every sampled point")


def test_class_representatives_cover_every_severity_and_zone():
    _, sm = en.tables_for("blockade")
    reps = en.class_representatives(sm)
    classes = {(max((sm.at(m, k) for m, k in s), default=0), min((m for m, _ in s), default=spec.NO_ZONE))
               for s in reps}
    assert classes == {(0, spec.NO_ZONE), (1, 2), (2, 2), (2, 1), (2, 0)}


def test_drift_sees_a_broken_freshness_judgement():
    """Issue 12's first planted fault, at its new site: staleness judged against loss_timeout instead of the TTL
    in the step. The spec says TTL; the evidence part (ages at TTL - 1 / TTL) disagrees."""
    import kernel.step as ks
    original = ks.source_health

    def broken(facts, timing, limits):
        stretched = type(limits)(tuple(type(s)(s.ident, s.loss_timeout_ns, s.loss_timeout_ns) for s in limits.sources),
                                 limits.self_tolerance_m, limits.reach_m, limits.exceptions,
                                 limits.standstill_tolerance_mps)
        return original(facts, timing, stretched)
    ks.source_health = broken
    try:
        tables, sm = en.tables_for("zones-3")
        for point in itertools.islice(en.evidence_points("zones-3"), 0, 40_000, 11):
            problems, _ = en.compare(*point[:3], tables, sm)
            if problems:
                return
    finally:
        ks.source_health = original
    raise AssertionError("the drift check did not see staleness judged against loss_timeout")


def test_drift_sees_an_unmeasured_distance_read_as_far():
    """Issue 12's third planted fault, at the step: an object whose distance was not measured (an unobserved
    patch) must count as alongside; reading it as far is caught by the candidate part."""
    import kernel.step as ks
    original = ks.alongside
    ks.alongside = lambda obj, other, limits: (obj.distance_to(other.ident) is not None
                                               and obj.distance_to(other.ident) <= limits.reach_m)
    try:
        r = en.run_part("candidate", "zones-3", workers=1)
        assert r.failures
    finally:
        ks.alongside = original


def test_drift_sees_a_person_at_exactly_the_reach_read_as_far():
    """A planted fault of the campaign: H1's alongside as `d < reach`. A possible person at exactly the reach must
    still cancel the trolley's exception; the joint blockade part has a person there and sees the change."""
    import kernel.step as ks
    original = ks.alongside
    ks.alongside = lambda obj, other, limits: (obj.distance_to(other.ident) is None
                                               or obj.distance_to(other.ident) < limits.reach_m)
    try:
        r = en.run_part("joint", "blockade", workers=1)
        assert r.failures
    finally:
        ks.alongside = original


def test_a_false_overlap_reason_is_an_a1_problem():
    """A planted fault of the campaign: the overlap reason appended at SAFE too (`severity >= SAFE`). The decision
    is unchanged, but the audit trail names an overlap that raised nothing: the single part's A1 check sees it."""
    import kernel.step as ks
    from kernel.severity import Reason
    original = ks.object_reasons

    def with_a_false_reason(j, declaration, exempt, tables):
        severity, reasons = original(j, declaration, exempt, tables)
        if j.ident not in exempt and severity == Severity.SAFE:
            reasons = reasons + [ks.ReasonCode(Severity.SAFE, Reason.OVERLAP, j.ident, "")]
        return severity, reasons
    ks.object_reasons = with_a_false_reason
    try:
        r = en.run_part("single", "zones-3", workers=1)
        assert not r.failures and r.reason_failures
    finally:
        ks.object_reasons = original
    assert not en.run_part("single", "zones-3", workers=1).reason_failures


def test_the_state_reasons_are_checked_against_the_spec():
    """Planted faults of the campaign: a refused reset left unanswered, a refusal that blames the demand for a
    clock fault, and STARTUP named after a latch. The decisions are unchanged; the A1 check of the transition part
    sees each, and nothing on the code."""
    import kernel.step as ks
    from kernel.severity import Reason
    original_reasons, original_refusal = ks.state_reasons, ks.refusal

    def unanswered(*args):
        return [r for r in original_reasons(*args) if r.reason != Reason.RESET_REFUSED]

    def always_startup(*args):
        return [dataclasses.replace(r, reason=Reason.STARTUP) if r.reason == Reason.AWAITING_RESET and r.subject == "state"
                else r for r in original_reasons(*args)]
    for name, fault in (("state_reasons", unanswered), ("refusal", lambda timing: "demand is STOP or worse"),
                        ("state_reasons", always_startup)):
        setattr(ks, name, fault)
        try:
            r = en.run_part("transitions", "zones-3", workers=1)
            assert not r.failures and r.reason_failures, name
        finally:
            ks.state_reasons, ks.refusal = original_reasons, original_refusal
    assert not en.run_part("transitions", "zones-3", workers=1).reason_failures


def test_blockade_joint_part_sees_the_zone_taken_from_the_body_layer_only():
    """Issue 12's fifth planted fault: in the blockade profile the object's zone taken from its body layer only;
    the two-object part (an exempt trolley beside a person) disagrees with the spec."""
    import kernel.step as ks
    original = ks.zone_of
    ks.zone_of = lambda obj, merged: min((m for m, o in ks.effective_overlaps(obj, merged) if o == 0),
                                               default=ks.NO_ZONE)
    try:
        r = en.run_part("joint", "blockade", workers=1)
        assert r.failures
    finally:
        ks.zone_of = original


def test_drift_sees_the_machine_shadow_judged_at_the_wrong_height():
    """H4 (DESIGN §3): the machine's floor shadow is the machine's only while it is *lower* than the smallest
    person. A step that also attributes it at equal height (a shifted comparison), or always, disagrees with the
    spec on the own part's machine heights 0.5 / 1.0 / 1.2 m against a 1.0 m person."""
    import kernel.step as ks
    original = ks.shadow_is_machine
    tables, sm = en.tables_for("blockade")
    try:
        for broken in (lambda limits: limits.machine_height_m <= limits.min_person_height_m, lambda limits: True):
            ks.shadow_is_machine = broken
            assert any(en.compare(*point[:3], tables, sm, *point[3:])[0] for point in en.own_points("blockade")
                       if len(point) == 4), "the drift check did not see the shadow judged wrongly"
    finally:
        ks.shadow_is_machine = original
    assert not any(en.compare(*point[:3], tables, sm, *point[3:])[0] for point in en.own_points("blockade")
                   if len(point) == 4)


def merged_outside_the_innermost_zone(limit: int):
    """Joint points of zones-3 with a detection merged with the machine (T3: within the self band, reaching
    beyond it) that meets no zone-0 layer itself, beside a tagged object that may be exempt."""
    _, sm = en.tables_for("zones-3")
    band = en.limits_for(sm).self_tolerance_m
    for machine, facts, timing in en.joint_points("zones-3"):
        if any(o.tag for o in facts.objects) and any(
                o.own_gap_m is not None and o.own_gap_m <= band and all(m != 0 for m, _ in o.overlaps)
                for o in facts.objects):
            yield machine, facts, timing
            limit -= 1
            if not limit:
                return


def test_a_merged_person_is_in_zone_0_even_where_it_meets_no_zone_0_layer():
    """T3: a merge counts as object-area x object-area overlap, so it cancels an exception in every zone (H1).
    The kernel agrees with the spec on such points; a zone taken from the merged detection's own overlaps (the
    merged flag dropped) disagrees on some of them."""
    import kernel.step as ks
    tables, sm = en.tables_for("zones-3")
    points = list(merged_outside_the_innermost_zone(3000))
    assert len(points) == 3000
    assert not any(en.compare(*point, tables, sm)[0] for point in points)
    original = ks.zone_of
    ks.zone_of = lambda obj, merged: original(obj, False)
    try:
        assert any(en.compare(*point, tables, sm)[0] for point in points)
    finally:
        ks.zone_of = original
