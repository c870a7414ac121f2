"""One decision: the demand from the abstract facts, then the state machine (DESIGN §3 "Demand and restart").

``step`` is a pure function of (machine memory, abstract facts, timing, tables). It interprets the tables of
``kernel.tables``; no safety constant lives here except the ordering of the states.
"""
from __future__ import annotations

from kernel.facts import NO_ZONE, AbstractInput, MachineState, ObjectFacts, StepResult, TimingInput
from kernel.severity import Reason, ReasonCode, Severity
from kernel.tables import FOLLOW_DEMAND, Tables

# --- objects: zones, exceptions (H1-H3), overlaps (T1, T3, V1) -------------------------------------------------


def effective_overlaps(obj: ObjectFacts) -> frozenset[tuple[int, int]]:
    """T3: a merged detection counts as object-area x object-area overlap, whatever else it meets."""
    return obj.overlaps | {(0, 0)} if obj.merged else obj.overlaps


def zone_of(obj: ObjectFacts) -> int:
    """The innermost machine layer the object meets; zone 0 is the nearest (DESIGN §3)."""
    return min((m for m, _ in effective_overlaps(obj)), default=NO_ZONE)


def declaration_valid(facts: AbstractInput) -> bool:
    """H3: 'people excluded' is void while any human evidence exists, unless every count source is fresh and 0."""
    return (facts.people_excluded_declared and facts.counts_fresh_zero
            and not any(o.human for o in facts.objects))


def eligible(obj: ObjectFacts, facts: AbstractInput) -> bool:
    """An object that may be exempt, before looking at the people around it (H1, H2, H3)."""
    return (obj.candidate and not obj.human and not obj.merged and not obj.unobserved
            and (obj.detector_covers or declaration_valid(facts)))


def exempt_objects(facts: AbstractInput) -> frozenset[str]:
    """H1: an exception is cancelled by a person or possible person in the same or a nearer zone, or alongside.

    Every object that is not itself eligible is a possible person: labels can only make decisions stricter.
    """
    persons = [o for o in facts.objects if not eligible(o, facts)]
    exempt = set()
    for obj in facts.objects:
        if not eligible(obj, facts):
            continue
        zone = zone_of(obj)
        if any(zone_of(p) <= zone or p.ident in obj.near for p in persons):
            continue
        exempt.add(obj.ident)
    return frozenset(exempt)


def object_severity(obj: ObjectFacts, tables: Tables) -> Severity:
    """T1: the worst matrix entry over the object's overlapping layer pairs (SAFE when it meets none)."""
    return max((tables.matrix.severity(m, o) for m, o in effective_overlaps(obj)), default=Severity.SAFE)


def object_reasons(obj: ObjectFacts, facts: AbstractInput, exempt: frozenset[str], tables: Tables):
    severity = Severity.SAFE if obj.ident in exempt else object_severity(obj, tables)
    reasons = []
    if obj.ident in exempt:
        reasons.append(ReasonCode(Severity.SAFE, Reason.EXCEPTION_GRANTED, obj.ident, f"tag {obj.tag}"))
    elif obj.candidate:
        reasons.append(ReasonCode(severity, cancel_reason(obj, facts), obj.ident, f"tag {obj.tag}"))
    if obj.ident not in exempt and severity > Severity.SAFE:
        reasons.append(ReasonCode(severity, overlap_reason(obj), obj.ident, layer_detail(obj, tables)))
    return severity, reasons


def cancel_reason(obj: ObjectFacts, facts: AbstractInput) -> Reason:
    if obj.human or obj.merged:
        return Reason.EXCEPTION_CANCELLED_HUMAN
    if not eligible(obj, facts):
        return Reason.EXCEPTION_CANCELLED_NO_DETECTOR
    return Reason.EXCEPTION_CANCELLED_PERSON_NEAR


def overlap_reason(obj: ObjectFacts) -> Reason:
    if obj.unobserved:
        return Reason.UNOBSERVED
    return Reason.MERGED_DETECTION if obj.merged else Reason.OVERLAP


def layer_detail(obj: ObjectFacts, tables: Tables) -> str:
    matrix = tables.matrix
    pairs = sorted(effective_overlaps(obj))
    return ",".join(f"{matrix.machine_layers[m]}x{matrix.object_layers[o]}" for m, o in pairs)


# --- global rules (C2, M1, W1, F2) -----------------------------------------------------------------------------


def persons_seen(facts: AbstractInput, exempt: frozenset[str]) -> int:
    """F2: a lower bound of the people seen: the most seen by any one source (sources may see the same person).
    Only humans and unclassified objects count; an exempt vehicle, a labelled vehicle or an unobserved region not."""
    per_source: dict[str, int] = {}
    for o in facts.objects:
        if o.counts_as_person and o.ident not in exempt:
            per_source[o.source] = per_source.get(o.source, 0) + 1
    return max(per_source.values(), default=0)


def conditions(facts: AbstractInput, timing: TimingInput, machine: MachineState, exempt: frozenset[str]):
    """The named conditions of ``kernel.tables.RULES``, each with the subject it names."""
    gap = machine.last_decide is not None and timing.now - machine.last_decide > timing.max_cycle_ns
    count_error = facts.people_count is not None and facts.people_count > persons_seen(facts, exempt)
    return {
        "clock_fault": (facts.clock_fault, "clock"),
        "source_lost": (bool(facts.lost_sources), ",".join(facts.lost_sources)),
        "source_stale": (bool(facts.stale_sources), ",".join(facts.stale_sources)),
        "cycle_gap": (gap, "host"),
        "overspeed": (facts.overspeed, "machine"),
        "count_error": (count_error, f"count {facts.people_count}"),
    }


def demand_of(facts: AbstractInput, timing: TimingInput, machine: MachineState, tables: Tables):
    """The demand is the max over every rule's output (F1: danger from any source is danger)."""
    exempt = exempt_objects(facts)
    demand, reasons = Severity.SAFE, []
    for obj in facts.objects:
        severity, obj_reasons = object_reasons(obj, facts, exempt, tables)
        demand = max(demand, severity)
        reasons += obj_reasons
    active = conditions(facts, timing, machine, exempt)
    for rule in tables.rules:
        holds, subject = active[rule.condition]
        if holds:
            demand = max(demand, rule.severity)
            reasons.append(ReasonCode(rule.severity, rule.reason, subject))
    return demand, reasons, exempt


# --- the state machine (S1, S2, M1) ----------------------------------------------------------------------------


def all_required_fresh(facts: AbstractInput) -> bool:
    return not facts.stale_sources and not facts.lost_sources


def guards(demand: Severity, facts: AbstractInput, timing: TimingInput, run_start):
    fresh = all_required_fresh(facts)
    restart = (run_start is not None and timing.now - run_start >= timing.hold_ns and fresh
               and timing.evidence_since is not None and timing.evidence_since >= run_start + timing.hold_ns)
    return {
        "demand_interlock": demand == Severity.INTERLOCK,
        "demand_stop": demand >= Severity.STOP,
        "reset_accepted": timing.reset_edge and demand <= Severity.WARN and fresh and timing.reset_clock_ok,
        "restart_ok": restart,
        "otherwise": True,
    }


def next_state(state: Severity, demand: Severity, active: dict, tables: Tables) -> Severity:
    for row in tables.rows_from(state):
        if active[row.guard]:
            return demand if row.target == FOLLOW_DEMAND else row.target
    return Severity.INTERLOCK  # unreachable with validated tables: E2, fail to the latched state


def step(machine: MachineState, facts: AbstractInput, timing: TimingInput, tables: Tables) -> StepResult:
    state = Severity(machine.state)
    demand, reasons, exempt = demand_of(facts, timing, machine, tables)
    # S2: t_c is the first decide of the current unbroken run of decides with demand < STOP (in STOP, or the
    # decide whose reset enters STOP). A decide with demand >= STOP, a gap (a STOP demand) or INTERLOCK breaks it.
    run_start = None
    if demand < Severity.STOP and state in (Severity.STOP, Severity.INTERLOCK):
        run_start = machine.run_start if machine.run_start is not None else timing.now
    active = guards(demand, facts, timing, run_start if state == Severity.STOP else None)
    new_state = next_state(state, demand, active, tables)
    reasons += state_reasons(machine, state, new_state, active, timing)
    ever_reset = machine.ever_reset or (state == Severity.INTERLOCK and new_state == Severity.STOP)
    kept_run = run_start if new_state == Severity.STOP else None
    memory = MachineState(int(new_state), kept_run, timing.now, ever_reset)
    return StepResult(memory, int(new_state), int(demand), tuple(sorted(set(reasons), key=ReasonCode.sort_key)), exempt)


def state_reasons(machine: MachineState, state: Severity, new_state: Severity, active: dict, timing: TimingInput):
    reasons = []
    if state == Severity.INTERLOCK and new_state == Severity.STOP:
        reasons.append(ReasonCode(Severity.STOP, Reason.RESET_ACCEPTED, "reset"))
    elif state == Severity.INTERLOCK and timing.reset_edge:
        reasons.append(ReasonCode(Severity.INTERLOCK, Reason.RESET_REFUSED, "reset", refusal(active, timing)))
    if new_state == Severity.INTERLOCK:
        why = Reason.AWAITING_RESET if machine.ever_reset or state != Severity.INTERLOCK else Reason.STARTUP
        reasons.append(ReasonCode(Severity.INTERLOCK, why, "state"))
    elif new_state == Severity.STOP and not active["demand_stop"]:
        reasons.append(ReasonCode(Severity.STOP, Reason.HOLD_RUNNING, "restart"))
    return reasons


def refusal(active: dict, timing: TimingInput) -> str:
    if not timing.reset_clock_ok:
        return "clock fault: now has not passed the largest now seen"
    if active["demand_stop"]:
        return "demand is STOP or worse"
    return "a required source is not fresh"
