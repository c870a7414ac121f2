"""Differential test: ``kernel.step`` against a reference machine built with ``transitions`` from the same rows."""
from __future__ import annotations

from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from kernel.facts import AbstractInput, MachineState, ObjectFacts, TimingInput
from kernel.severity import Severity
from kernel.step import step
from kernel.tables import Tables, default_matrix
from proofs import properties as P
from proofs.reference import Reference

HOLD, CYCLE = 1_000, 50
ZONES = Tables(default_matrix("zones", ("interlock", "danger", "warning")))
BLOCKADE = Tables(default_matrix("blockade"))

overlap_sets = st.frozensets(st.tuples(st.integers(0, 2), st.integers(0, 0)), max_size=3)


@st.composite
def objects(draw, ident):
    return ObjectFacts(ident, draw(st.sampled_from(["cam1", "cam2"])), draw(overlap_sets), merged=draw(st.booleans()),
                       human=draw(st.booleans()), unobserved=draw(st.booleans()), candidate=draw(st.booleans()),
                       detector_covers=draw(st.booleans()),
                       near=frozenset({"b" if ident == "a" else "a"}) if draw(st.booleans()) else frozenset())


@st.composite
def decisions(draw):
    objs = tuple(draw(objects(i)) for i in ("a", "b")[:draw(st.integers(0, 2))])
    rare = st.booleans().map(lambda b: b and draw(st.integers(0, 3)) == 0)
    facts = AbstractInput(objs, stale_sources=("cam1",) if draw(rare) else (),
                          lost_sources=("cam1",) if draw(rare) else (), clock_fault=draw(rare),
                          overspeed=draw(rare), people_count=draw(st.sampled_from([None, None, 0, 1, 2, 3])),
                          counts_fresh_zero=draw(st.booleans()), people_excluded_declared=draw(st.booleans()))
    dt = draw(st.sampled_from([0, 1, CYCLE // 2, CYCLE, CYCLE + 1, 3 * CYCLE, HOLD, HOLD + 1]))
    evidence_lag = draw(st.sampled_from([None, 0, 10, CYCLE, HOLD, 2 * HOLD]))
    return facts, dt, draw(st.booleans()), draw(st.booleans()), evidence_lag


def run_both(tables, seq, reference_tables=None):
    ref = Reference(reference_tables or tables)
    machine, now = MachineState(), 0
    for i, (facts, dt, edge, clock_ok, lag) in enumerate(seq):
        now += dt
        timing = TimingInput(now, edge, clock_ok, None if lag is None else now - lag, HOLD, CYCLE)
        res = step(machine, facts, timing, tables)
        expected = ref.step(facts, timing)
        if Severity(res.state) != expected:
            return i, res.state, expected
        machine = res.machine
        assert machine.run_start == ref.tc
    return None


@settings(max_examples=300, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(st.lists(decisions(), min_size=1, max_size=40))
def test_step_matches_reference_machine_zones(seq):
    assert run_both(ZONES, seq) is None


@settings(max_examples=150, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(st.lists(decisions(), min_size=1, max_size=40))
def test_step_matches_reference_machine_blockade(seq):
    seq = [(AbstractInput(tuple(o.__class__(**{**o.__dict__, "overlaps": frozenset((m, m) for m, _ in o.overlaps)})
                                for o in f.objects), f.stale_sources, f.lost_sources, f.clock_fault, f.overspeed,
                          f.people_count, f.counts_fresh_zero, f.people_excluded_declared), *rest)
           for f, *rest in seq]
    assert run_both(BLOCKADE, seq) is None


def test_reference_sees_a_different_table():
    """Negative control: a reference built from a broken row disagrees with the kernel on a simple trace."""
    broken = P.set_transition(Severity.INTERLOCK, "reset_accepted", target=Severity.SAFE)(ZONES)
    clear = AbstractInput()
    seq = [(clear, 0, False, True, 0), (clear, 10, True, True, 0), (clear, 10, False, True, 0)]
    assert run_both(ZONES, seq, reference_tables=broken) is not None
