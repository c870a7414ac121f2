"""The drift check: ``kernel.step`` against the spec on every point of the finite measured input space.

The space is factored (docs/PROOFS.md, "The enumerated space"). Every threshold is fixed per part (``LIMITS``,
``TRANSITION_LIMITS``) and every measurement is enumerated at and around it (age = TTL - 1, TTL, loss - 1, loss;
a distance at and beyond the reach and the self band; an envelope at and beyond the configured one; a duration
at and beyond the maximum), so the judgements the step makes are compared at their boundaries:

* ``single``: one object, every subset of layer pairs x human x candidate x detector x merged x unobserved x
  counts-as-person, times the global facts that read objects (people-excluded declaration, people counts), for
  every profile: the matrix lookup, T3 and the per-object exception conditions on all overlap sets.
* ``evidence``: one object and five sources (camera, person detector, tag source, gate, machine) with their ages
  at the TTL and loss-timeout boundaries: fresh / stale / lost (C2), evidence only from fresh claims, human
  evidence from a fresh detector (H1), a fresh tag (H2), fresh detector coverage (H3), fresh counts (F2), the
  overspeed bound with the standstill tolerance.
* ``own``: self versus merge (T3, H4): the distance from and the reach beyond the machine's own body at the self
  band, with and without human evidence; and the machine's floor shadow with the machine below, at and above the
  smallest person's height (H4, V1).
* ``candidate``: the configured exception (H2): envelope, zone, maximum duration, expiry, tag freshness; and an
  unmeasured distance (H1).
* ``joint``: two objects enumerated jointly, because exceptions and counts are where objects interact: one
  overlap set per (severity, zone) class the profile's matrix produces x the flags x "near the other" for each
  object, x the global facts that read objects (zones-3); and, for the blockade profile, an exempt trolley
  beside a person (both objects' layer classes, alongside or not).
* ``transitions``: the state machine: state x run memory (t_c, the S3 reset record) x last decide (none, on time,
  gap, in the future) x ever reset x the global rules x the required source's age x object demand x reset edge x
  clock ok, at the boundaries of hold, max_cycle, TTL and loss timeout, in both restart modes.

Every point compares state, demand, exempt set, the next memory and the reason codes (A1) with the spec.
"""
from __future__ import annotations

import builtins
import dataclasses
import itertools
import math
import multiprocessing
import os
from dataclasses import dataclass

from kernel.facts import (AbstractInput, ExceptionLimit, Limits, MachineState, ObjectFacts, SourceFacts,
                          SourceLimit, TimingInput)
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
    "zones-3-auto": ("zones", ("interlock", "danger", "warning")),   # the automatic restart mode (S3)
}

RULE_REASON = {"clock_fault": Reason.CLOCK_BACKWARDS, "source_lost": Reason.SOURCE_LOST,
               "source_stale": Reason.SOURCE_STALE, "cycle_gap": Reason.CYCLE_GAP, "overspeed": Reason.OVERSPEED,
               "count_error": Reason.PEOPLE_COUNT_ERROR}
OBJECT_REASONS = {Reason.OVERLAP, Reason.MERGED_DETECTION, Reason.UNOBSERVED}
CANCEL_REASONS = {Reason.EXCEPTION_CANCELLED_HUMAN, Reason.EXCEPTION_CANCELLED_PERSON_NEAR,
                  Reason.EXCEPTION_CANCELLED_NO_DETECTOR}


def tables_for(profile: str) -> tuple[Tables, spec.SpecMatrix]:
    """The default tables of a profile (manual restart, the default, unless the profile ends in -auto)."""
    kind, zones = PROFILES[profile]
    tables = Tables(default_matrix(kind, zones))
    if profile.endswith("-auto"):
        tables = tables.with_restart_mode("automatic")
    return tables, spec.spec_matrix(kind, zones)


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


# --- the fixed thresholds and the standard sources ------------------------------------------------------------
TTL, LOSS, REACH, TOL, ENVELOPE, MAX_DURATION, STANDSTILL = 200, 1_000, 1.0, 0.1, 0.8, 5_000, 0.02
SOURCE_ROLES = (("cam", "depth", True), ("cam2", "depth", True), ("hog", "person_detector", False),
                ("rtls", "rtls", False), ("gate", "gate", True), ("agv", "machine", True))
TAG = "T1"
# H1's alongside is `d <= reach`: "near" lies exactly at the reach and "far" at the next float beyond it, so the
# comparison is checked at its boundary (a `<` there gives a person at exactly the reach no say)
NEAR, FAR = REACH, math.nextafter(REACH, math.inf)


def limits_for(sm: spec.SpecMatrix, zones=None) -> Limits:
    zones = frozenset(range(sm.n_machine)) if zones is None else frozenset(zones)
    return Limits(tuple(SourceLimit(i, TTL, LOSS) for i, _, _ in SOURCE_ROLES), TOL, REACH,
                  (ExceptionLimit(TAG, zones, ENVELOPE, MAX_DURATION),), STANDSTILL)


def sources(ages=None, count=None, speed=0.0, gate=True, machine=False) -> tuple[SourceFacts, ...]:
    """The standard sources, fresh (age 0) unless ``ages`` says otherwise; no gate where count is None and
    ``gate`` is False; the machine source only where asked for."""
    ages = ages or {}
    out = []
    for ident, role, required in SOURCE_ROLES:
        if role == "gate" and not gate:
            continue
        if role == "machine" and not machine:
            continue
        out.append(SourceFacts(ident, role, required, ages.get(ident, 0),
                               count if role == "gate" else None, speed if role == "machine" else None))
    return tuple(out)


def make_object(ident, source, overlaps, flags, near=(), far=()):
    """flags: human, candidate, detector covers, merged, unobserved[, counts as a person]."""
    human, candidate, det, merged, unobserved = flags[:5]
    counts = flags[5] if len(flags) > 5 else not unobserved
    distances = tuple(sorted([(n, NEAR) for n in near] + [(f, FAR) for f in far]))
    return ObjectFacts(ident, "" if unobserved else source, overlaps, human=human, unobserved=unobserved,
                       own_gap_m=0.0 if merged else None, own_excess_m=0.5 if merged else 0.0,
                       tag=TAG if candidate else "", tag_source="rtls" if candidate else "",
                       envelope_m=0.5 * ENVELOPE if candidate else 0.0, needed_cells=1 if candidate else 0,
                       covered_by=(("hog", 1),) if det else (), distances=distances, counts_as_person=counts)


SAFE_MACHINE = MachineState(int(Severity.SAFE), None, 9_990, True)
NOW = 10_000
PLAIN_TIMING = TimingInput(NOW, hold_ns=1_000, max_cycle_ns=50)
FLAGS = list(itertools.product((False, True), repeat=5))  # human, candidate, detector_covers, merged, unobserved
COUNT_FLAGS = [f + (c,) for f in FLAGS for c in ((False,) if f[4] else (False, True))]
# the gate: (its count or None for no gate at all, its age): fresh and zero, fresh 1/2/3, stale 0
GATES = ((None, 0), (0, 0), (0, TTL), (1, 0), (2, 0), (3, 0))


def gate_sources(gate) -> tuple[SourceFacts, ...]:
    count, age = gate
    return sources({"gate": age}, count=count or 0, gate=count is not None)


# --- the parts, as lazily generated points --------------------------------------------------------------------

def single_points(profile: str):
    tables, sm = tables_for(profile)
    pairs = all_pairs(sm)
    for r in range(len(pairs) + 1):
        for subset in itertools.combinations(pairs, r):
            for flags in COUNT_FLAGS:
                obj = make_object("a", "cam", frozenset(subset), flags)
                for decl in (False, True):
                    for gate in ((None, 0), (0, 0), (2, 0)):
                        yield SAFE_MACHINE, AbstractInput((obj,), gate_sources(gate), False, decl), PLAIN_TIMING


EVIDENCE_AGES = {"cam": (None, TTL - 1, TTL, LOSS - 1, LOSS), "hog": (None, TTL - 1, TTL),
                 "rtls": (None, TTL - 1, TTL), "gate": (None, TTL - 1, TTL, LOSS), "agv": (None, TTL - 1, TTL)}


# (reported speed, allowed speed): below and above the standstill tolerance while stopped, and while moving below,
# exactly at the bound (allowed + the rounding allowance: not overspeed) and at the next float above it (overspeed)
OVERSPEED_BOUND = 0.5 + spec.SPEED_ROUNDING
OVERSPEED_CASES = ((0.01, 0.0), (0.03, 0.0), (0.5, 0.5), (OVERSPEED_BOUND, 0.5),
                   (math.nextafter(OVERSPEED_BOUND, 1.0), 0.5), (0.6, 0.5))


def evidence_points(profile: str):
    """C2, H1-H3, F2, overspeed at the freshness boundaries of every source role."""
    tables, sm = tables_for(profile)
    reps = class_representatives(sm)
    outer = reps[1] if len(reps) > 1 else reps[0]
    names = list(EVIDENCE_AGES)
    for ages in itertools.product(*EVIDENCE_AGES.values()):
        age = dict(zip(names, ages))
        for human_from, candidate, det, counts in itertools.product((False, True), repeat=4):
            obj = make_object("a", "cam", outer, (False, candidate, det, False, False, counts))
            if human_from:
                obj = ObjectFacts(**{**obj.__dict__, "human_from": frozenset({"hog"})})
            for speed, allowed in OVERSPEED_CASES:
                facts = AbstractInput((obj,), sources(age, count=1, speed=speed, machine=True), False, True)
                yield SAFE_MACHINE, facts, TimingInput(NOW, hold_ns=1_000, max_cycle_ns=50, allowed_speed_mps=allowed)


def own_points(profile: str):
    """T3, H4: the self band's boundaries, with and without human evidence (own and from a fresh detector)."""
    tables, sm = tables_for(profile)
    for ov in class_representatives(sm):
        for gap in (None, 0.0, TOL, TOL + 0.01):
            for excess in (0.0, TOL, TOL + 0.01, 1.0):
                if gap is not None and excess < gap:
                    continue   # the farthest point is never nearer than the nearest
                for human, human_from, candidate, cls_counts in itertools.product((False, True), repeat=4):
                    obj = ObjectFacts("a", "cam", ov, human=human, human_from=frozenset({"hog"}) if human_from
                                      else frozenset(), own_gap_m=gap, own_excess_m=excess,
                                      tag=TAG if candidate else "", tag_source="rtls", envelope_m=0.1,
                                      needed_cells=1, covered_by=(("hog", 1),), counts_as_person=cls_counts)
                    for gate in ((None, 0), (0, 0), (1, 0)):
                        yield SAFE_MACHINE, AbstractInput((obj,), gate_sources(gate), False, False), PLAIN_TIMING
    # H4, V1: the machine's floor shadow (unobserved cells) is the machine's only while the machine is lower than
    # the smallest person: machine heights below, at and above it, with and without the shadow mark.
    for ov in class_representatives(sm):
        for shadow in (False, True):
            for machine_height in (0.5, 1.0, 1.2):
                region = ObjectFacts("machine-shadow", "", ov, unobserved=True, machine_shadow=shadow)
                limits = dataclasses.replace(limits_for(sm), machine_height_m=machine_height,
                                             min_person_height_m=1.0)
                for gate in ((None, 0), (1, 0)):
                    yield (SAFE_MACHINE, AbstractInput((region,), gate_sources(gate), False, False), PLAIN_TIMING,
                           limits)


def candidate_points(profile: str):
    """H2: the exception's envelope, zones, maximum duration, expiry and tag freshness; H1: unmeasured distance."""
    tables, sm = tables_for(profile)
    reps = class_representatives(sm)
    for ov in reps:
        for envelope in (ENVELOPE, ENVELOPE + 0.01):
            for started in (None, NOW - MAX_DURATION + 1, NOW - MAX_DURATION):
                for expired, tag_age in itertools.product((False, True), (TTL - 1, TTL)):
                    for other in ("none", "far", "unmeasured"):
                        trolley = ObjectFacts("a", "cam", ov, tag=TAG, tag_source="rtls", envelope_m=envelope,
                                              needed_cells=1, covered_by=(("hog", 1),),
                                              distances=(("b", FAR),) if other == "far" else ())
                        objects = (trolley,)
                        if other != "none":
                            objects += (ObjectFacts("b", "cam2", frozenset(), counts_as_person=True),)
                        timing = TimingInput(NOW, hold_ns=1_000, max_cycle_ns=50,
                                             exception_started=((TAG, started),) if started is not None else (),
                                             expired_tags=frozenset({TAG}) if expired else frozenset())
                        facts = AbstractInput(objects, sources({"rtls": tag_age}, gate=False), False, False)
                        for zones in (None, range(1, sm.n_machine), range(sm.n_machine - 1, sm.n_machine)):
                            yield SAFE_MACHINE, facts, timing, limits_for(sm, zones)


# (same source, declaration, gate). (a) No count error is possible: no count, or every count fresh and zero (a
# count of 0 exceeds nothing, F2), x declaration; counts_as_person is then read by nothing and kept at "not
# unobserved". (b) A fresh count of 1 or 2 (the persons seen range over 0..2; a count of 3 exceeds any two
# objects and is covered by the single part) x same/different source, with counts_as_person enumerated; the
# declaration is void there (H3: it needs every count at zero), so it reads false.
NO_COUNT_GLOBALS = ((True, False, (None, 0)), (True, True, (None, 0)), (True, False, (0, 0)), (True, True, (0, 0)))
COUNT_GLOBALS = tuple((same, False, (count, 0)) for count in (1, 2) for same in (True, False))


def joint_points(profile: str):
    tables, sm = tables_for(profile)
    reps = class_representatives(sm)
    if profile == "blockade":
        yield from blockade_joint_points(reps)
        return
    for flags, globals_ in ((FLAGS, NO_COUNT_GLOBALS), (COUNT_FLAGS, COUNT_GLOBALS)):
        per_object = list(itertools.product(reps, flags, (False, True)))
        for (ov_a, fl_a, near_a), (ov_b, fl_b, near_b) in itertools.product(per_object, repeat=2):
            a = make_object("a", "cam", ov_a, fl_a, ("b",) if near_a else (), () if near_a else ("b",))
            b1 = make_object("b", "cam", ov_b, fl_b, ("a",) if near_b else (), () if near_b else ("a",))
            b2 = make_object("b", "cam2", ov_b, fl_b, ("a",) if near_b else (), () if near_b else ("a",))
            for same, decl, gate in globals_:
                facts = AbstractInput((a, b1 if same else b2), gate_sources(gate), False, decl)
                yield SAFE_MACHINE, facts, PLAIN_TIMING


# the blockade profile's two-object part: an exempt trolley (or one that must not be) beside a person
TROLLEY_FLAGS = ((False, True, True, False, False), (True, True, True, False, False), (False, True, True, True, False),
                 (False, True, False, False, False), (False, False, False, False, False))
PERSON_FLAGS = ((False, False, False, False, False), (True, False, False, False, False),
                (False, False, False, False, True), (False, True, True, False, False), (False, False, False, True, False))


def blockade_joint_points(reps):
    for ov_a, fl_a, ov_b, fl_b, near in itertools.product(reps, TROLLEY_FLAGS, reps, PERSON_FLAGS, (False, True)):
        a = make_object("a", "cam", ov_a, fl_a, ("b",) if near else (), () if near else ("b",))
        b = make_object("b", "cam2", ov_b, fl_b, (), ("a",))
        for decl, gate in ((False, (None, 0)), (True, (0, 0)), (False, (1, 0))):
            yield SAFE_MACHINE, AbstractInput((a, b), gate_sources(gate), False, decl), PLAIN_TIMING


HOLD, CYCLE = 1_000, 50
T_TTL, T_LOSS = 2 * HOLD, 4 * HOLD   # the transition part's TTL and loss timeout: an age of hold + 1 is fresh
TRANSITION_AGES = (None, 0, HOLD - 1, HOLD, HOLD + 1, T_TTL, T_LOSS)
TRANSITION_LIMITS = Limits((SourceLimit("cam", T_TTL, T_LOSS), SourceLimit("gate", T_TTL, T_LOSS),
                            SourceLimit("agv", T_TTL, T_LOSS)), TOL, REACH, (), STANDSTILL)


def transition_points(profile: str):
    tables, sm = tables_for(profile)
    reps = class_representatives(sm)
    by_severity = {}
    for s in reps:
        by_severity.setdefault(max((sm.at(m, k) for m, k in s), default=0), s)
    objects = [make_object("a", "cam", s, (False,) * 5) for _, s in sorted(by_severity.items())]
    lasts = (None, NOW - CYCLE, NOW - CYCLE - 1, NOW + 1)
    run_starts = (None, NOW - HOLD + 1, NOW - HOLD, NOW - HOLD - 1)
    for state in Severity:
        for rs in run_starts if state == Severity.STOP else (None,):
            for last in lasts:
                if rs is not None and (last is None or rs > last):
                    continue  # memory invariant: a running t_c is never after the last decide
                for ever in (False, True) if state == Severity.INTERLOCK else (True,):
                    for recorded in (False, True) if rs is not None else (False,):
                        machine = MachineState(int(state), rs, last, ever, recorded)
                        for clock, overspeed, count_err in itertools.product((False, True), repeat=3):
                            for age in TRANSITION_AGES:
                                srcs = (SourceFacts("cam", "depth", True, age),
                                        SourceFacts("gate", "gate", True, 0, 2 if count_err else 0),
                                        SourceFacts("agv", "machine", True, 0, 1.0 if overspeed else 0.0))
                                for obj in objects:
                                    facts = AbstractInput((obj,), srcs, clock)
                                    for edge, clock_ok in itertools.product((False, True), (False, True)):
                                        yield machine, facts, TimingInput(NOW, edge, clock_ok, HOLD, CYCLE), \
                                            TRANSITION_LIMITS


PARTS = {"single": single_points, "evidence": evidence_points, "own": own_points, "candidate": candidate_points,
         "joint": joint_points, "transitions": transition_points}


# --- one comparison ---------------------------------------------------------------------------------------------

def compare(machine, facts, timing, tables, sm, limits=None) -> tuple[list[str], list[str]]:
    """(decision disagreements, A1 reason problems) of the kernel's step with the spec at one point."""
    limits = limits or limits_for(sm)
    res = step(machine, facts, timing, tables, limits)
    pt = point_of(machine, facts, timing, limits, sm.n_machine, sm.n_object, manual=tables.restart_mode == "manual")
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
    if res.machine.reset_in_run != bool(out.reset_in_run):
        problems.append(f"reset record {res.machine.reset_in_run} != spec {out.reset_in_run}")
    return problems, reason_problems(res, out, facts) + state_reason_problems(res, out, pt)


def reason_problems(res, out, facts) -> list[str]:
    """A1: every decision is explained; each rule and object that raises the demand is named, by the reason the
    spec's judgement implies (an overlap, a merge or an unobserved region; why an exception is cancelled), and
    nothing else is named as an overlap."""
    problems = []
    got = {(r.reason, r.subject) for r in res.reasons}
    names = {r.reason for r in res.reasons}
    for name, holds in out.rules.items():
        if holds and RULE_REASON[name] not in names:
            problems.append(f"rule {name} holds but {RULE_REASON[name].name} is missing")
    for o, e, sev, elig, cand, present, human, merged in zip(facts.objects, out.exempt, out.obj_sev, out.eligible,
                                                             out.candidate, out.present, out.human, out.merged):
        named = {r for r, s in got if s == o.ident}
        problems += _object_reasons_are(o.ident, named, *_object_reasons_wanted(o, e, sev, elig, cand, present,
                                                                                  human, merged))
        if e and Reason.EXCEPTION_GRANTED not in named:
            problems.append(f"{o.ident} exempt without EXCEPTION_GRANTED")
        for r in res.reasons:
            if r.subject == o.ident and r.reason in OBJECT_REASONS and not e and int(r.severity) != sev:
                problems.append(f"{o.ident}: {r.reason.name} at {Severity(r.severity).name}, its severity is "
                                f"{Severity(sev).name}")
    worst = max((int(r.severity) for r in res.reasons), default=0)
    if res.state > 0 and worst != res.state:
        problems.append(f"state {res.state} but the most severe reason is {worst}")
    if res.state == Severity.INTERLOCK and not names & {Reason.STARTUP, Reason.AWAITING_RESET}:
        problems.append("INTERLOCK without STARTUP/AWAITING_RESET")
    if out.reset_accepted and Reason.RESET_ACCEPTED not in names:
        problems.append("reset accepted without RESET_ACCEPTED")
    if res.state == Severity.STOP and res.demand < Severity.STOP and not names & {Reason.HOLD_RUNNING,
                                                                                   Reason.AWAITING_RESET}:
        problems.append("STOP with a clear demand without HOLD_RUNNING or AWAITING_RESET")
    # ... and no false explanation: a restart reason only where a restart is what the machine waits for
    restart = sorted(r.name for r, s in got if s == "restart")
    if restart and not (out.state == Severity.STOP and out.demand < Severity.STOP):
        problems.append(f"{'/'.join(restart)} for the restart in {Severity(out.state).name} with demand "
                        f"{Severity(out.demand).name}")
    return problems


def _object_reasons_wanted(o, e, sev, elig, cand, present, human, merged):
    """Which overlap reason and which cancellation reason the spec's judgement of one object implies (None: none,
    so an exempt object, one that raises nothing or one that is no candidate must not be named by that kind)."""
    overlap = None
    if not e and sev > 0:
        overlap = (Reason.UNOBSERVED if o.unobserved else Reason.MERGED_DETECTION if merged else Reason.OVERLAP)
    cancel = None
    if present and cand and not e:
        cancel = (Reason.EXCEPTION_CANCELLED_HUMAN if human or merged else
                  Reason.EXCEPTION_CANCELLED_NO_DETECTOR if not elig else Reason.EXCEPTION_CANCELLED_PERSON_NEAR)
    return overlap, cancel


def _object_reasons_are(ident, named, overlap, cancel) -> list[str]:
    problems = []
    for kind, names, wanted in (("overlap", OBJECT_REASONS, overlap), ("cancellation", CANCEL_REASONS, cancel)):
        got = sorted(r.name for r in named & names)
        if got != ([] if wanted is None else [wanted.name]):
            problems.append(f"{ident}: {kind} reasons {got}, the spec {wanted.name if wanted else 'none'}")
    return problems


def state_reason_problems(res, out, pt) -> list[str]:
    """A1, S2/S3: the reasons for the state say which rule holds it, as the spec decides them.

    A reset edge is answered where it is judged (INTERLOCK, and STOP in the manual mode): RESET_ACCEPTED exactly
    where the spec's reset rule holds, otherwise RESET_REFUSED saying whether the clock or the demand refused it;
    elsewhere not at all. INTERLOCK is STARTUP until the first reset and after nothing else, AWAITING_RESET after a
    latch; a STOP the demand no longer holds is AWAITING_RESET where only the manual reset is missing, otherwise
    HOLD_RUNNING."""
    problems = []
    by_reason = {r.reason: r for r in res.reasons}
    judged = bool(pt.reset_edge) and (pt.state == spec.INTERLOCK or (pt.state == spec.STOP and bool(pt.manual)))
    accepted = judged and bool(out.reset_ok)
    want = {Reason.RESET_ACCEPTED} if accepted else {Reason.RESET_REFUSED} if judged else set()
    got = set(by_reason) & {Reason.RESET_ACCEPTED, Reason.RESET_REFUSED}
    if got != want:
        problems.append(f"reset edge in {Severity(pt.state).name} answered {sorted(r.name for r in got)}, the "
                        f"spec {sorted(r.name for r in want)}")
    refused = by_reason.get(Reason.RESET_REFUSED)
    if refused is not None and ("clock" in refused.detail) == bool(pt.clock_ok):
        problems.append(f"reset refused with clock ok {bool(pt.clock_ok)} as '{refused.detail}'")
    if out.state == spec.INTERLOCK:
        why = Reason.AWAITING_RESET if pt.ever_reset or pt.state != spec.INTERLOCK else Reason.STARTUP
        problems += _state_reason_is(res, "state", why)
    elif out.state == spec.STOP and out.demand < spec.STOP:
        waiting = bool(pt.manual) and bool(out.restart) and pt.state == spec.STOP
        problems += _state_reason_is(res, "restart", Reason.AWAITING_RESET if waiting else Reason.HOLD_RUNNING)
    return problems


def _state_reason_is(res, subject: str, want: Reason) -> list[str]:
    got = sorted(r.reason.name for r in res.reasons if r.subject == subject)
    return [] if got == [want.name] else [f"{subject} reasons {got}, the spec {want.name}"]


@dataclass
class PartResult:
    part: str
    profile: str
    points: int
    failures: list          # decision disagreements: (problems, machine, facts, timing)
    reason_failures: list   # A1 problems


def _run_chunk(args):
    part, profile, index, stride, limit, tables, blocks = args
    base, sm = tables_for(profile)
    tables = tables or base
    # The fault campaign's probe (proofs/faults/reach.py) records which block of points executed each statement.
    probing = hasattr(builtins, "__fault_probe__")
    n, failures, reason_failures = 0, [], []
    for i, point in enumerate(PARTS[part](profile)):
        if i % stride != index or (blocks is not None and i // BLOCK not in blocks):
            continue
        n += 1
        machine, facts, timing, *limits = point
        if probing:
            builtins.__fault_block__ = i // BLOCK
        try:
            problems, reasons = compare(machine, facts, timing, tables, sm, *limits)
        finally:
            if probing:
                builtins.__fault_block__ = None
        if problems and len(failures) < limit:
            failures.append((problems, machine, facts, timing))
        if reasons and len(reason_failures) < limit:
            reason_failures.append((reasons, machine, facts, timing))
    return n, failures, reason_failures


BLOCK = 4096   # points per block of the fault campaign's statement reach (``run_part(blocks=...)``)


def run_part(part: str, profile: str, workers: int | None = None, limit: int = 5, tables=None,
             blocks: frozenset[int] | None = None) -> PartResult:
    """Enumerate one part; ``tables`` replaces the profile's default tables (the negative controls use it);
    ``blocks`` keeps only the points i with i // BLOCK in it."""
    workers = workers or min(2, os.cpu_count() or 1)
    jobs = [(part, profile, i, workers, limit, tables, blocks) for i in range(workers)]
    if workers == 1:
        results = [_run_chunk(jobs[0])]
    else:
        with multiprocessing.get_context("fork").Pool(workers) as pool:
            results = pool.map(_run_chunk, jobs)
    return PartResult(part, profile, sum(r[0] for r in results), [f for r in results for f in r[1]][:limit],
                      [f for r in results for f in r[2]][:limit])


PLAN = (("single", "zones-3"), ("single", "zones-2"), ("single", "blockade"),
        ("evidence", "zones-3"), ("own", "zones-3"), ("own", "blockade"),
        ("candidate", "zones-3"), ("candidate", "blockade"),
        ("joint", "zones-3"), ("joint", "blockade"),
        ("transitions", "zones-3"), ("transitions", "zones-2"), ("transitions", "blockade"),
        ("transitions", "zones-3-auto"))
