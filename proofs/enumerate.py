"""The drift check: ``kernel.step`` against the spec on every point of the finite abstract input space.

The space is factored (docs/PROOFS.md, "The enumerated space"):

* ``single``: one object, every subset of layer pairs x merged x human x candidate x detector x unobserved, times
  the global facts that read objects (people-excluded declaration, people count / counts-fresh-zero), for every
  profile. This checks the matrix lookup, T3 and the per-object exception conditions on all overlap sets.
* ``joint``: two objects enumerated jointly, because exceptions and counts are where objects interact: one
  overlap set per (severity, zone) class the profile's matrix produces x the five flags x "near the other" for
  each object, x the global facts that read objects: (a) without a count error possible (no count, or every
  count fresh and zero) x declaration; (b) with a fresh count of 1 or 2 x same or different source, with
  "counts as a person" enumerated per object.
* ``transitions``: the state machine: state x run memory x last decide (none, on time, gap, in the future) x
  ever reset x the six global rules x object demand (SAFE..INTERLOCK) x reset edge x clock ok x evidence age,
  at the boundaries of hold and max_cycle.

Every point compares state, demand, exempt set, the next memory and the reason codes (A1) with the spec.
"""
from __future__ import annotations

import itertools
import multiprocessing
import os
from dataclasses import dataclass

from kernel.facts import AbstractInput, MachineState, ObjectFacts, TimingInput
from kernel.severity import Reason, Severity
from kernel.step import step
from kernel.tables import Tables, default_matrix
from proofs import spec
from proofs.ops import PY
from proofs.symbolic import point_of

PROFILES = {
    "zones-3": ("zones", ("interlock", "danger", "warning")),
    "zones-2": ("zones", ("danger", "warning")),
    "blockade": ("blockade", ()),
}

# (people_count, counts_fresh_zero): the consistent combinations (counts_fresh_zero implies a fresh count of 0)
COUNT_FACTS = ((None, False), (0, False), (0, True), (1, False), (2, False), (3, False))
FLAGS = list(itertools.product((False, True), repeat=5))  # human, candidate, detector_covers, merged, unobserved
# counts_as_person (F2) only matters where a count can exceed the persons seen; abstract() never sets it on an
# unobserved region. With it: the flags of the parts where counts are enumerated.
COUNT_FLAGS = [f + (c,) for f in FLAGS for c in ((False,) if f[4] else (False, True))]

RULE_REASON = {"clock_fault": Reason.CLOCK_BACKWARDS, "source_lost": Reason.SOURCE_LOST,
               "source_stale": Reason.SOURCE_STALE, "cycle_gap": Reason.CYCLE_GAP, "overspeed": Reason.OVERSPEED,
               "count_error": Reason.PEOPLE_COUNT_ERROR}
OBJECT_REASONS = {Reason.OVERLAP, Reason.MERGED_DETECTION, Reason.UNOBSERVED}
CANCEL_REASONS = {Reason.EXCEPTION_CANCELLED_HUMAN, Reason.EXCEPTION_CANCELLED_PERSON_NEAR,
                  Reason.EXCEPTION_CANCELLED_NO_DETECTOR}


def tables_for(profile: str) -> tuple[Tables, spec.SpecMatrix]:
    kind, zones = PROFILES[profile]
    return Tables(default_matrix(kind, zones)), spec.spec_matrix(kind, zones)


def all_pairs(sm: spec.SpecMatrix):
    return [(m, k) for m in range(sm.n_machine) for k in range(sm.n_object)]


def class_representatives(sm: spec.SpecMatrix) -> list[frozenset]:
    """One overlap set for each (severity, zone) class, taken from the geometrically nested (up-closed) sets."""
    pairs = all_pairs(sm)
    reps: dict = {}
    for r in range(len(pairs) + 1):
        for subset in itertools.combinations(pairs, r):
            s = frozenset(subset)
            up_closed = all((m2, k2) in s for (m, k) in s for (m2, k2) in pairs if m2 >= m and k2 >= k)
            if not up_closed:
                continue
            sev = max((sm.at(m, k) for m, k in s), default=0)
            zone = min((m for m, _ in s), default=spec.NO_ZONE)
            reps.setdefault((sev, zone), s)
    return [reps[k] for k in sorted(reps)]


def make_object(ident, source, overlaps, flags, near=()):
    human, candidate, det, merged, unobserved = flags[:5]
    counts = flags[5] if len(flags) > 5 else not unobserved
    return ObjectFacts(ident, source, overlaps, merged=merged, human=human, unobserved=unobserved,
                       candidate=candidate, tag="T1" if candidate else "", detector_covers=det,
                       near=frozenset(near), counts_as_person=counts)


SAFE_MACHINE = MachineState(int(Severity.SAFE), None, 9_990, True)
NOW = 10_000
PLAIN_TIMING = TimingInput(NOW, evidence_since=NOW, hold_ns=1_000, max_cycle_ns=50)


# --- the three parts, as lazily generated points ------------------------------------------------------------

def single_points(profile: str):
    tables, sm = tables_for(profile)
    pairs = all_pairs(sm)
    for r in range(len(pairs) + 1):
        for subset in itertools.combinations(pairs, r):
            for flags in COUNT_FLAGS:
                obj = make_object("a", "cam", frozenset(subset), flags)
                for decl in (False, True):
                    for count, cfz in COUNT_FACTS:
                        facts = AbstractInput((obj,), people_count=count, counts_fresh_zero=cfz,
                                              people_excluded_declared=decl)
                        yield SAFE_MACHINE, facts, PLAIN_TIMING


# (same source, declaration, people_count, counts_fresh_zero). (a) No count error is possible: no count, or
# every count fresh and zero (a count of 0 exceeds nothing, F2), x declaration; counts_as_person is then read by
# nothing and kept at "not unobserved". (b) A fresh count of 1 or 2 (the persons seen range over 0..2; a count of
# 3 exceeds any two objects and is covered by the single part) x same/different source, with counts_as_person
# enumerated; the declaration is void there (H3: it needs every count at zero), so it reads false.
NO_COUNT_GLOBALS = ((True, False, None, False), (True, True, None, False), (True, False, 0, True),
                    (True, True, 0, True))
COUNT_GLOBALS = tuple((same, False, count, False) for count in (1, 2) for same in (True, False))


def joint_points(profile: str):
    tables, sm = tables_for(profile)
    reps = class_representatives(sm)
    for flags, globals_ in ((FLAGS, NO_COUNT_GLOBALS), (COUNT_FLAGS, COUNT_GLOBALS)):
        per_object = list(itertools.product(reps, flags, (False, True)))
        for (ov_a, fl_a, near_a), (ov_b, fl_b, near_b) in itertools.product(per_object, repeat=2):
            a = make_object("a", "cam1", ov_a, fl_a, ("b",) if near_a else ())
            b1 = make_object("b", "cam1", ov_b, fl_b, ("a",) if near_b else ())
            b2 = make_object("b", "cam2", ov_b, fl_b, ("a",) if near_b else ())
            for same, decl, count, cfz in globals_:
                facts = AbstractInput((a, b1 if same else b2), people_count=count, counts_fresh_zero=cfz,
                                      people_excluded_declared=decl)
                yield SAFE_MACHINE, facts, PLAIN_TIMING


HOLD, CYCLE = 1_000, 50


def transition_points(profile: str):
    tables, sm = tables_for(profile)
    reps = class_representatives(sm)
    by_severity = {}
    for s in reps:
        by_severity.setdefault(max((sm.at(m, k) for m, k in s), default=0), s)
    objects = [make_object("a", "cam", s, (False,) * 5) for _, s in sorted(by_severity.items())]
    lasts = (None, NOW - CYCLE, NOW - CYCLE - 1, NOW + 1)
    run_starts = (None, NOW - HOLD + 1, NOW - HOLD, NOW - HOLD - 1)
    evidences = (None, NOW - HOLD - 1, NOW - HOLD, NOW - HOLD + 1, NOW)
    for state in Severity:
        for rs in run_starts if state == Severity.STOP else (None,):
            for last in lasts:
                if rs is not None and (last is None or rs > last):
                    continue  # memory invariant: a running t_c is never after the last decide
                for ever in (False, True) if state == Severity.INTERLOCK else (True,):
                    machine = MachineState(int(state), rs, last, ever)
                    for rules in itertools.product((False, True), repeat=5):
                        clock, lost, stale, overspeed, count_err = rules
                        for obj in objects:
                            facts = AbstractInput((obj,), stale_sources=("cam",) if stale else (),
                                                  lost_sources=("cam",) if lost else (), clock_fault=clock,
                                                  overspeed=overspeed, people_count=2 if count_err else None)
                            for edge, clock_ok, ev in itertools.product((False, True), (False, True), evidences):
                                yield machine, facts, TimingInput(NOW, edge, clock_ok, ev, HOLD, CYCLE)


PARTS = {"single": single_points, "joint": joint_points, "transitions": transition_points}


# --- one comparison ---------------------------------------------------------------------------------------------

def compare(machine, facts, timing, tables, sm) -> tuple[list[str], list[str]]:
    """(decision disagreements, A1 reason problems) of the kernel's step with the spec at one point."""
    res = step(machine, facts, timing, tables)
    pt = point_of(machine, facts, timing, sm.n_machine, sm.n_object)
    out = spec.spec_step(PY, pt, sm, count_severity=spec.WARN)
    problems = []
    if res.state != out.state:
        problems.append(f"state {res.state} != spec {out.state}")
    if res.demand != out.demand:
        problems.append(f"demand {res.demand} != spec {out.demand}")
    exempt = {o.ident for o, e in zip(facts.objects, out.exempt) if e}
    if set(res.exempt) != exempt:
        problems.append(f"exempt {sorted(res.exempt)} != spec {sorted(exempt)}")
    rs = out.rs if out.has_rs else None
    if res.machine.run_start != rs:
        problems.append(f"t_c {res.machine.run_start} != spec {rs}")
    if res.machine.last_decide != timing.now or res.machine.ever_reset != out.ever_reset:
        problems.append("memory")
    return problems, reason_problems(res, out, facts)


def reason_problems(res, out, facts) -> list[str]:
    """A1: every decision is explained; each rule and object that raises the demand is named."""
    problems = []
    got = {(r.reason, r.subject) for r in res.reasons}
    names = {r.reason for r in res.reasons}
    for name, holds in out.rules.items():
        if holds and RULE_REASON[name] not in names:
            problems.append(f"rule {name} holds but {RULE_REASON[name].name} is missing")
    for o, e, sev, elig in zip(facts.objects, out.exempt, out.obj_sev, out.eligible):
        named = {r for r, s in got if s == o.ident}
        if e and Reason.EXCEPTION_GRANTED not in named:
            problems.append(f"{o.ident} exempt without EXCEPTION_GRANTED")
        if not e and sev > 0 and not named & OBJECT_REASONS:
            problems.append(f"{o.ident} raises the demand without an overlap reason")
        if e and named & OBJECT_REASONS:
            problems.append(f"{o.ident} exempt but named as an overlap")
        if o.candidate and not e and not named & CANCEL_REASONS:
            problems.append(f"{o.ident}: candidate not exempt without a cancellation reason")
    worst = max((int(r.severity) for r in res.reasons), default=0)
    if res.state > 0 and worst != res.state:
        problems.append(f"state {res.state} but the most severe reason is {worst}")
    if res.state == Severity.INTERLOCK and not names & {Reason.STARTUP, Reason.AWAITING_RESET}:
        problems.append("INTERLOCK without STARTUP/AWAITING_RESET")
    if out.reset_accepted and Reason.RESET_ACCEPTED not in names:
        problems.append("reset accepted without RESET_ACCEPTED")
    if res.state == Severity.STOP and res.demand < Severity.STOP and not names & {Reason.HOLD_RUNNING}:
        problems.append("STOP with a clear demand without HOLD_RUNNING")
    return problems


@dataclass
class PartResult:
    part: str
    profile: str
    points: int
    failures: list          # decision disagreements: (problems, machine, facts, timing)
    reason_failures: list   # A1 problems


def _run_chunk(args):
    part, profile, index, stride, limit, tables = args
    base, sm = tables_for(profile)
    tables = tables or base
    n, failures, reason_failures = 0, [], []
    for i, (machine, facts, timing) in enumerate(PARTS[part](profile)):
        if i % stride != index:
            continue
        n += 1
        problems, reasons = compare(machine, facts, timing, tables, sm)
        if problems and len(failures) < limit:
            failures.append((problems, machine, facts, timing))
        if reasons and len(reason_failures) < limit:
            reason_failures.append((reasons, machine, facts, timing))
    return n, failures, reason_failures


def run_part(part: str, profile: str, workers: int | None = None, limit: int = 5, tables=None) -> PartResult:
    """Enumerate one part; ``tables`` replaces the profile's default tables (the negative controls use it)."""
    workers = workers or min(2, os.cpu_count() or 1)
    jobs = [(part, profile, i, workers, limit, tables) for i in range(workers)]
    if workers == 1:
        results = [_run_chunk(jobs[0])]
    else:
        with multiprocessing.get_context("fork").Pool(workers) as pool:
            results = pool.map(_run_chunk, jobs)
    return PartResult(part, profile, sum(r[0] for r in results), [f for r in results for f in r[1]][:limit],
                      [f for r in results for f in r[2]][:limit])


PLAN = (("single", "zones-3"), ("single", "zones-2"), ("single", "blockade"),
        ("joint", "zones-3"),
        ("transitions", "zones-3"), ("transitions", "zones-2"), ("transitions", "blockade"))
