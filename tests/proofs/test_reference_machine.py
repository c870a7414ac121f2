"""Differential test: ``kernel.step`` against a reference machine built with ``transitions`` from the same rows."""
from __future__ import annotations

from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from kernel.facts import AbstractInput, ExceptionLimit, Limits, MachineState, ObjectFacts, SourceFacts, SourceLimit
from kernel.facts import TimingInput
from kernel.severity import Severity
from kernel.step import step
from kernel.tables import Tables, default_matrix
from proofs import properties as P
from proofs.reference import Reference

HOLD, CYCLE, TTL, LOSS = 1_000, 50, 3_000, 6_000
ZONES = Tables(default_matrix("zones", ("interlock", "danger", "warning")))
BLOCKADE = Tables(default_matrix("blockade"))
LIMITS = Limits(tuple(SourceLimit(i, TTL, LOSS) for i in ("cam1", "cam2", "hog", "rtls", "gate")), 0.1, 1.0,
                (ExceptionLimit("T", frozenset({1, 2}), 0.8, 10 * HOLD),), 0.02)

overlap_sets = st.frozensets(st.tuples(st.integers(0, 2), st.integers(0, 0)), max_size=3)


@st.composite
def objects(draw, ident):
    other = "b" if ident == "a" else "a"
    merged = draw(st.booleans())
    candidate = draw(st.booleans())
    return ObjectFacts(ident, draw(st.sampled_from(["cam1", "cam2"])), draw(overlap_sets),
                       human=draw(st.booleans()), unobserved=draw(st.booleans()),
                       own_gap_m=0.0 if merged else None, own_excess_m=0.5 if merged else 0.0,
                       tag="T" if candidate else "", tag_source="rtls", envelope_m=0.5, needed_cells=1,
                       covered_by=(("hog", 1),) if draw(st.booleans()) else (),
                       distances=((other, draw(st.sampled_from([0.5, 2.0]))),), counts_as_person=draw(st.booleans()))


@st.composite
def decisions(draw):
    objs = tuple(draw(objects(i)) for i in ("a", "b")[:draw(st.integers(0, 2))])
    rare = st.booleans().map(lambda b: b and draw(st.integers(0, 3)) == 0)
    lag = draw(st.sampled_from([0, 10, CYCLE, HOLD, 2 * HOLD]))
    cam1 = LOSS if draw(rare) else (TTL if draw(rare) else lag)
    gate = draw(st.sampled_from([None, None, 0, 1, 2, 3]))
    sources = (SourceFacts("cam1", "depth", True, cam1), SourceFacts("cam2", "depth", True, lag),
               SourceFacts("hog", "person_detector", False, 0), SourceFacts("rtls", "rtls", False, 0))
    sources += (SourceFacts("gate", "gate", True, 0, gate),) if gate is not None else ()
    facts = AbstractInput(objs, sources, clock_fault=draw(rare), people_excluded_declared=draw(st.booleans()))
    dt = draw(st.sampled_from([0, 1, CYCLE // 2, CYCLE, CYCLE + 1, 3 * CYCLE, HOLD, HOLD + 1]))
    return facts, dt, draw(st.booleans()), draw(st.booleans())


def run_both(tables, seq, reference_tables=None):
    ref = Reference(reference_tables or tables, LIMITS)
    machine, now = MachineState(), 0
    for i, (facts, dt, edge, clock_ok) in enumerate(seq):
        now += dt
        timing = TimingInput(now, edge, clock_ok, HOLD, CYCLE)
        res = step(machine, facts, timing, tables, LIMITS)
        expected = ref.step(facts, timing)
        if Severity(res.state) != expected:
            return i, res.state, expected
        machine = res.machine
        assert machine.run_start == ref.tc and machine.reset_in_run == ref.recorded
    return None


@settings(max_examples=300, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(st.lists(decisions(), min_size=1, max_size=40))
def test_step_matches_reference_machine_zones(seq):
    assert run_both(ZONES, seq) is None


@settings(max_examples=150, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(st.lists(decisions(), min_size=1, max_size=40))
def test_step_matches_reference_machine_blockade(seq):
    seq = [(AbstractInput(tuple(o.__class__(**{**o.__dict__, "overlaps": frozenset((m, m) for m, _ in o.overlaps)})
                                for o in f.objects), f.sources, f.clock_fault, f.people_excluded_declared), *rest)
           for f, *rest in seq]
    assert run_both(BLOCKADE, seq) is None


@settings(max_examples=150, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(st.lists(decisions(), min_size=1, max_size=40))
def test_step_matches_reference_machine_automatic_restart(seq):
    """S3: the automatic restart mode's tables, against the reference built from the same rows."""
    assert run_both(ZONES.with_restart_mode("automatic"), seq) is None


def test_reference_sees_a_different_table():
    """Negative control: a reference built from a broken row disagrees with the kernel on a simple trace."""
    broken = P.set_transition(Severity.INTERLOCK, "reset_accepted", target=Severity.SAFE)(ZONES)
    clear = AbstractInput((), (SourceFacts("cam1", "depth", True, 0),))
    seq = [(clear, 0, False, True), (clear, 10, True, True), (clear, 10, False, True)]
    assert run_both(ZONES, seq, reference_tables=broken) is not None
