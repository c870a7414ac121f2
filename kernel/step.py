"""One decision: every judgement on the measured facts, the demand, then the state machine (DESIGN §3-4).

``step`` is a pure function of (machine memory, measured facts, timing, tables, limits). ``kernel.abstract`` only
measures; every comparison of a measurement with a configured threshold and every boolean a requirement speaks of
(fresh, stale, lost, self, merged, near, eligible, exempt, count error, overspeed) is decided here, so that the z3
proofs (``proofs/``) and the drift check (``proofs/enumerate.py`` against ``proofs/spec.py``) see it. It interprets
the tables of ``kernel.tables``; no safety constant lives here except the ordering of the states.
"""
from __future__ import annotations

from dataclasses import dataclass

from kernel.facts import NO_ZONE, AbstractInput, Limits, MachineState, ObjectFacts, StepResult, TimingInput
from kernel.severity import Reason, ReasonCode, Severity
from kernel.tables import FOLLOW_DEMAND, Tables

NO_LIMITS = Limits()
SPEED_ROUNDING_MPS = 1e-9   # float rounding of speed x fraction products; far below any standstill tolerance

# --- sources: fresh, stale, lost (C2) ---------------------------------------------------------------------------


def is_fresh(age_ns: int | None, ttl_ns: int) -> bool:
    """C2: a claim is fresh iff now - t_eff < TTL; a source never heard has nothing fresh."""
    return age_ns is not None and age_ns < ttl_ns


def is_lost(age_ns: int | None, loss_timeout_ns: int) -> bool:
    """C2: a source never heard, or silent (now - t_eff of its newest claim) for loss_timeout, is lost."""
    return age_ns is None or age_ns >= loss_timeout_ns


@dataclass(frozen=True)
class Health:
    fresh: frozenset[str]         # every source (required or not) with a fresh claim: only they are evidence
    stale: tuple[str, ...]        # required sources with no fresh claim, not yet lost
    lost: tuple[str, ...]         # required sources lost
    evidence_since: int | None    # S2: the oldest t_eff among the required sources' newest claims, all fresh


def source_health(facts: AbstractInput, timing: TimingInput, limits: Limits) -> Health:
    """C2, per source with its own TTL and loss timeout. A source without configured limits is never fresh and,
    if required, lost: an incomplete configuration reads as danger."""
    fresh, stale, lost, oldest = set(), [], [], []
    for src in facts.sources:
        limit = limits.source(src.ident)
        ok = limit is not None and is_fresh(src.age_ns, limit.ttl_ns)
        if ok:
            fresh.add(src.ident)
        if not src.required:
            continue
        if limit is None or is_lost(src.age_ns, limit.loss_timeout_ns):
            lost.append(src.ident)
        elif not ok:
            stale.append(src.ident)
        else:
            oldest.append(timing.now - src.age_ns)
    since = min(oldest) if not stale and not lost and oldest else None
    return Health(frozenset(fresh), tuple(stale), tuple(lost), since)


def count_facts(facts: AbstractInput, health: Health):
    """F2: the highest fresh people count (None if no count source is fresh); and whether every count source is
    fresh and reads zero (at least one exists: the condition of the people-excluded declaration, H3)."""
    gates = [s for s in facts.sources if s.role == "gate"]
    fresh = [s.count if s.count is not None else 0 for s in gates if s.ident in health.fresh]
    count = max(fresh) if fresh else None
    return count, bool(gates) and len(fresh) == len(gates) and all(c == 0 for c in fresh)


def overspeed(facts: AbstractInput, timing: TimingInput, limits: Limits, health: Health) -> bool:
    """A mobile machine reporting more than the allowed speed (the permitted one, or the previous one while the
    ramp runs) demands STOP; a stopped machine may report up to the standstill tolerance. A stale report already
    demands STOP by C2."""
    bound = max(timing.allowed_speed_mps, limits.standstill_tolerance_mps) + SPEED_ROUNDING_MPS
    return any(s.role == "machine" and s.ident in health.fresh and (s.speed_mps or 0.0) > bound
               for s in facts.sources)


# --- objects: evidence, self, merge, zones, exceptions (T1, T3, H1-H4, V1) ------------------------------------


@dataclass(frozen=True)
class Judged:
    """One object as the step judges it."""

    obj: ObjectFacts
    human: bool        # H1: human evidence from any fresh source
    merged: bool       # T3: extends beyond the machine's own area (or a person within it: H4)
    candidate: bool    # H2: a configured exception holds for it here and now (zone, envelope, duration, tag fresh)
    covered: bool      # H3: a fresh person detector covers it

    @property
    def ident(self) -> str:
        return self.obj.ident


def human_evidence(obj: ObjectFacts, health: Health) -> bool:
    """H1: human evidence from any source: the claim's own, or an overlapping detection of a fresh detector."""
    return obj.human or bool(obj.human_from & health.fresh)


def own_judgement(obj: ObjectFacts, human: bool, limits: Limits) -> str:
    """T3 (seed 000 §2.4): 'self' if it lies within the self band of the machine's own body, 'merged' if it meets
    the band and extends beyond it. H4: a detection with human evidence is never 'self', at worst a merge."""
    tol = limits.self_tolerance_m
    if obj.own_gap_m is None or obj.own_gap_m > tol:
        return ""
    if obj.own_excess_m <= tol and not human:
        return "self"
    return "merged"


def shadow_is_machine(limits: Limits) -> bool:
    """H4, V1 (DESIGN §3): the floor a mobile machine hides from a camera is the machine's own only while the
    machine is lower than the smallest person the cell assumes: no person can then hide wholly in it (a taller
    person's head is above the machine's top, on a ray the machine cannot block). Otherwise it stays unknown."""
    return limits.machine_height_m < limits.min_person_height_m


def effective_overlaps(obj: ObjectFacts, merged: bool) -> frozenset[tuple[int, int]]:
    """T3: a merged detection counts as object-area x object-area overlap, whatever else it meets."""
    return obj.overlaps | {(0, 0)} if merged else obj.overlaps


def zone_of(obj: ObjectFacts, merged: bool) -> int:
    """The innermost machine layer the object meets; zone 0 is the nearest (DESIGN §3). A merge is in zone 0 (T3);
    no default for ``merged``: a caller must say whether the object is merged with the machine."""
    return min((m for m, _ in effective_overlaps(obj, merged)), default=NO_ZONE)


def exception_holds(obj: ObjectFacts, merged: bool, timing: TimingInput, limits: Limits, health: Health) -> bool:
    """H2: a configured exception for the matched tag, read from a fresh tag source, holding in the object's
    zone, with the object inside the envelope, and within the maximum duration (per tag, from its first exempt
    decision; an expired tag stays expired until it has been outside all zones for the hold time)."""
    rule = limits.exception(obj.tag)
    if rule is None or obj.tag_source not in health.fresh:
        return False
    zone = zone_of(obj, merged)
    started = timing.started_at(obj.tag)
    return (obj.envelope_m <= rule.envelope_radius_m
            and (zone == NO_ZONE or zone in rule.zones)
            and obj.tag not in timing.expired_tags
            and (started is None or timing.now - started < rule.max_duration_ns))


def detector_covers(obj: ObjectFacts, health: Health) -> bool:
    """H3: the fresh person detectors together cover every cell the object needs covered (at least one)."""
    covered = 0
    for source, cells in obj.covered_by:
        if source in health.fresh:
            covered |= cells
    return obj.needed_cells != 0 and obj.needed_cells & ~covered == 0


def judge_objects(facts: AbstractInput, timing: TimingInput, limits: Limits, health: Health) -> list[Judged]:
    """Only fresh claims are evidence (C2): an object of a source without a fresh claim is no evidence (its
    required source's staleness demands STOP). A detection judged to be the machine itself is not an object."""
    judged = []
    for obj in facts.objects:
        if not obj.unobserved and obj.source not in health.fresh:
            continue
        if obj.machine_shadow and shadow_is_machine(limits):
            continue   # H4: the machine's own floor shadow, attributed to the machine (a low machine only)
        human = human_evidence(obj, health)
        own = own_judgement(obj, human, limits)
        if own == "self":
            continue
        merged = own == "merged"
        candidate = exception_holds(obj, merged, timing, limits, health)
        judged.append(Judged(obj, human, merged, candidate, detector_covers(obj, health)))
    return judged


def declaration_valid(facts: AbstractInput, judged: list[Judged], counts_zero: bool) -> bool:
    """H3: 'people excluded' is void while any human evidence exists, unless every count source is fresh and 0."""
    return facts.people_excluded_declared and counts_zero and not any(j.human for j in judged)


def eligible(j: Judged, declaration: bool) -> bool:
    """An object that may be exempt, before looking at the people around it (H1, H2, H3)."""
    return (j.candidate and not j.human and not j.merged and not j.obj.unobserved
            and (j.covered or declaration))


def alongside(obj: ObjectFacts, other: ObjectFacts, limits: Limits) -> bool:
    """H1: within the human stop-layer distance (K x T) of the object; an unmeasured distance counts as near."""
    d = obj.distance_to(other.ident)
    return d is None or d <= limits.reach_m


def exempt_objects(judged: list[Judged], declaration: bool, limits: Limits) -> frozenset[str]:
    """H1: an exception is cancelled by a person or possible person in the same or a nearer zone, or alongside.

    Every object that is not itself eligible is a possible person: labels can only make decisions stricter.
    """
    persons = [p for p in judged if not eligible(p, declaration)]
    exempt = set()
    for j in judged:
        if not eligible(j, declaration):
            continue
        zone = zone_of(j.obj, j.merged)
        if any(zone_of(p.obj, p.merged) <= zone or alongside(j.obj, p.obj, limits) for p in persons):
            continue
        exempt.add(j.ident)
    return frozenset(exempt)


def object_severity(j: Judged, tables: Tables) -> Severity:
    """T1: the worst matrix entry over the object's overlapping layer pairs (SAFE when it meets none)."""
    return max((tables.matrix.severity(m, o) for m, o in effective_overlaps(j.obj, j.merged)), default=Severity.SAFE)


def object_reasons(j: Judged, declaration: bool, exempt: frozenset[str], tables: Tables):
    severity = Severity.SAFE if j.ident in exempt else object_severity(j, tables)
    reasons = []
    if j.ident in exempt:
        reasons.append(ReasonCode(Severity.SAFE, Reason.EXCEPTION_GRANTED, j.ident, f"tag {j.obj.tag}"))
    elif j.candidate:
        reasons.append(ReasonCode(severity, cancel_reason(j, declaration), j.ident, f"tag {j.obj.tag}"))
    if j.ident not in exempt and severity > Severity.SAFE:
        reasons.append(ReasonCode(severity, overlap_reason(j), j.ident, layer_detail(j, tables)))
    return severity, reasons


def cancel_reason(j: Judged, declaration: bool) -> Reason:
    if j.human or j.merged:
        return Reason.EXCEPTION_CANCELLED_HUMAN
    if not eligible(j, declaration):
        return Reason.EXCEPTION_CANCELLED_NO_DETECTOR
    return Reason.EXCEPTION_CANCELLED_PERSON_NEAR


def overlap_reason(j: Judged) -> Reason:
    if j.obj.unobserved:
        return Reason.UNOBSERVED
    return Reason.MERGED_DETECTION if j.merged else Reason.OVERLAP


def layer_detail(j: Judged, tables: Tables) -> str:
    """The configured layers met, by name (a zone's configured name, e.g. 'warning2', in the zones profile)."""
    matrix = tables.matrix
    pairs = sorted(effective_overlaps(j.obj, j.merged))
    return ",".join(f"{matrix.machine_layers[m]}x{matrix.object_layers[o]}" for m, o in pairs)


# --- global rules (C2, M1, W1, F2) -----------------------------------------------------------------------------


def persons_seen(judged: list[Judged], exempt: frozenset[str]) -> int:
    """F2: a lower bound of the people seen: the most seen by any one source (sources may see the same person).
    Only humans and unclassified objects count; an exempt vehicle, a labelled vehicle or an unobserved region not."""
    per_source: dict[str, int] = {}
    for j in judged:
        if (j.obj.counts_as_person or j.human) and not j.obj.unobserved and j.ident not in exempt:
            per_source[j.obj.source] = per_source.get(j.obj.source, 0) + 1
    return max(per_source.values(), default=0)


@dataclass(frozen=True)
class Judgement:
    """Everything the step judged from the measurements (the drift check compares it with the spec)."""

    health: Health
    judged: tuple[Judged, ...]
    exempt: frozenset[str]
    count: int | None
    counts_zero: bool
    overspeed: bool


def judge(facts: AbstractInput, timing: TimingInput, limits: Limits) -> Judgement:
    health = source_health(facts, timing, limits)
    count, counts_zero = count_facts(facts, health)
    judged = judge_objects(facts, timing, limits, health)
    declaration = declaration_valid(facts, judged, counts_zero)
    exempt = exempt_objects(judged, declaration, limits)
    return Judgement(health, tuple(judged), exempt, count, counts_zero, overspeed(facts, timing, limits, health))


def conditions(facts: AbstractInput, timing: TimingInput, machine: MachineState, j: Judgement):
    """The named conditions of ``kernel.tables.RULES``, each with the subject it names."""
    gap = machine.last_decide is not None and timing.now - machine.last_decide > timing.max_cycle_ns
    count_error = j.count is not None and j.count > persons_seen(list(j.judged), j.exempt)
    return {
        "clock_fault": (facts.clock_fault, "clock"),
        "source_lost": (bool(j.health.lost), ",".join(j.health.lost)),
        "source_stale": (bool(j.health.stale), ",".join(j.health.stale)),
        "cycle_gap": (gap, "host"),
        "overspeed": (j.overspeed, "machine"),
        "count_error": (count_error, f"count {j.count}"),
    }


def demand_of(facts: AbstractInput, timing: TimingInput, machine: MachineState, tables: Tables, j: Judgement):
    """The demand is the max over every rule's output (F1: danger from any source is danger)."""
    declaration = declaration_valid(facts, list(j.judged), j.counts_zero)
    demand, reasons = Severity.SAFE, []
    for obj in j.judged:
        severity, obj_reasons = object_reasons(obj, declaration, j.exempt, tables)
        demand = max(demand, severity)
        reasons += obj_reasons
    active = conditions(facts, timing, machine, j)
    for rule in tables.rules:
        holds, subject = active[rule.condition]
        if holds:
            demand = max(demand, rule.severity)
            reasons.append(ReasonCode(rule.severity, rule.reason, subject))
    return demand, reasons


# --- the state machine (S1, S2, S3, M1) --------------------------------------------------------------------------


def guards(demand: Severity, health: Health, timing: TimingInput, run_start, reset_in_run: bool):
    """The named guards of ``kernel.tables.TRANSITIONS``. A reset edge is judged at this decide, against its
    demand: accepted iff demand <= WARN, every required source fresh and the clock not faulted (S2, S3)."""
    fresh = not health.stale and not health.lost
    since = health.evidence_since
    restart = (run_start is not None and timing.now - run_start >= timing.hold_ns and fresh
               and since is not None and since >= run_start + timing.hold_ns)
    reset = timing.reset_edge and demand <= Severity.WARN and fresh and timing.reset_clock_ok
    return {
        "demand_interlock": demand == Severity.INTERLOCK,
        "demand_stop": demand >= Severity.STOP,
        "reset_accepted": reset,
        "restart_ok": restart,
        "restart_and_reset": restart and (reset_in_run or reset),
        "otherwise": True,
    }


def next_state(state: Severity, demand: Severity, active: dict, tables: Tables) -> Severity:
    for row in tables.rows_from(state):
        if active[row.guard]:
            return demand if row.target == FOLLOW_DEMAND else row.target
    return Severity.INTERLOCK  # unreachable with validated tables: E2, fail to the latched state


def step(machine: MachineState, facts: AbstractInput, timing: TimingInput, tables: Tables,
         limits: Limits = NO_LIMITS) -> StepResult:
    state = Severity(machine.state)
    j = judge(facts, timing, limits)
    demand, reasons = demand_of(facts, timing, machine, tables, j)
    # S2: t_c is the first decide of the current unbroken run of decides with demand < STOP (in STOP, or the
    # decide whose reset enters STOP). A decide with demand >= STOP, a gap (a STOP demand) or INTERLOCK breaks it.
    run_start = None
    if demand < Severity.STOP and state in (Severity.STOP, Severity.INTERLOCK):
        run_start = machine.run_start if machine.run_start is not None else timing.now
    in_run = machine.reset_in_run and machine.run_start is not None and state == Severity.STOP
    active = guards(demand, j.health, timing, run_start if state == Severity.STOP else None, in_run)
    new_state = next_state(state, demand, active, tables)
    reasons += state_reasons(machine, state, new_state, active, timing, tables)
    ever_reset = machine.ever_reset or (state == Severity.INTERLOCK and new_state == Severity.STOP)
    kept_run = run_start if new_state == Severity.STOP else None
    # S3: the reset that leaves INTERLOCK is accepted at t_c; in STOP an accepted reset is recorded for the run.
    reset_in_run = kept_run is not None and (in_run or active["reset_accepted"])
    memory = MachineState(int(new_state), kept_run, timing.now, ever_reset, reset_in_run)
    zones = tuple(sorted((o.ident, zone_of(o.obj, o.merged)) for o in j.judged if o.ident in j.exempt))
    return StepResult(memory, int(new_state), int(demand), tuple(sorted(set(reasons), key=ReasonCode.sort_key)),
                      j.exempt, frozenset(o.ident for o in j.judged if o.human), zones, j.health.fresh,
                      len(j.judged))


def state_reasons(machine: MachineState, state: Severity, new_state: Severity, active: dict, timing: TimingInput,
                  tables: Tables):
    reasons = []
    # A reset edge is judged where it can matter: in INTERLOCK, and in STOP in the manual restart mode (S3).
    judged_here = state == Severity.INTERLOCK or (state == Severity.STOP and tables.restart_mode == "manual")
    if judged_here and timing.reset_edge:
        if active["reset_accepted"]:
            severity = min(new_state, Severity.STOP)   # a reset never grants energy by itself: it only records
            reasons.append(ReasonCode(severity, Reason.RESET_ACCEPTED, "reset"))
        else:
            reasons.append(ReasonCode(new_state, Reason.RESET_REFUSED, "reset", refusal(timing)))
    if new_state == Severity.INTERLOCK:
        why = Reason.AWAITING_RESET if machine.ever_reset or state != Severity.INTERLOCK else Reason.STARTUP
        reasons.append(ReasonCode(Severity.INTERLOCK, why, "state"))
    elif new_state == Severity.STOP and not active["demand_stop"]:
        waiting = tables.restart_mode == "manual" and active["restart_ok"] and state == Severity.STOP
        reasons.append(ReasonCode(Severity.STOP, Reason.AWAITING_RESET if waiting else Reason.HOLD_RUNNING,
                                  "restart"))
    return reasons


def refusal(timing: TimingInput) -> str:
    """Why a reset edge was refused: the clock, or the demand (a required source that is not fresh demands STOP)."""
    if not timing.reset_clock_ok:
        return "clock fault: now has not passed the largest now seen"
    return "demand is STOP or worse"
