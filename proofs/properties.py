"""The property proofs: one or more per logic requirement of DESIGN §5, each with its non-vacuity check and its
negative control (a deliberately broken table entry or rule that must make the proof fail).

Three kinds:
* ``step``: one decision, all inputs symbolic (two objects, symbolic integer times), over the kernel's tables as
  loaded (``proofs.model.table_step``), or, for the binding, the tables against the spec.
* ``machine``: over all input sequences, by induction: an invariant that holds initially and is preserved by every
  step (z3 checks Init => Inv and Inv /\\ step => Inv' /\\ property), with ghost variables written from DESIGN.
* ``fresh``: the freshness rule of DESIGN §3 with symbolic claim times, TTL, loss timeout and now.
"""
from __future__ import annotations

import dataclasses
import time
from dataclasses import dataclass, field
from typing import Callable

import z3

from kernel.severity import Severity
from kernel.tables import FOLLOW_DEMAND, Rule, Tables, Transition
from proofs import model, spec
from proofs.ops import Z3
from proofs.spec import INTERLOCK, NO_ZONE, SAFE, STOP, WARN
from proofs.symbolic import clock_obligation, domain, memory_invariant, sym_point

TIMEOUT_MS = 60_000


# --- deliberately broken variants (negative controls) ------------------------------------------------------------

@dataclass(frozen=True)
class Break:
    label: str
    tables: Callable[[Tables], Tables] | None = None
    faults: frozenset = frozenset()
    object_layers: int = 1   # the profile needs this many object layers for the break to be a change at all


def set_cell(m: int, o: int, value: Severity) -> Callable[[Tables], Tables]:
    def f(t: Tables) -> Tables:
        rows = [list(r) for r in t.matrix.rows]
        rows[m][o] = value  # negative indices count from the outermost layer
        return dataclasses.replace(t, matrix=dataclasses.replace(t.matrix, rows=tuple(tuple(r) for r in rows)))
    return f


def set_rule(condition: str, severity: Severity) -> Callable[[Tables], Tables]:
    def f(t: Tables) -> Tables:
        return dataclasses.replace(t, rules=tuple(dataclasses.replace(r, severity=severity)
                                                  if r.condition == condition else r for r in t.rules))
    return f


def set_transition(source: Severity, row_guard: str, **change) -> Callable[[Tables], Tables]:
    def f(t: Tables) -> Tables:
        return dataclasses.replace(t, transitions=tuple(dataclasses.replace(r, **change)
                                                        if (r.source, r.guard) == (source, row_guard) else r
                                                        for r in t.transitions))
    return f


def set_restart_row(**change) -> Callable[[Tables], Tables]:
    """Change the STOP row that leads to the demanded state, in either restart mode (S2, S3)."""
    def f(t: Tables) -> Tables:
        return dataclasses.replace(t, transitions=tuple(
            dataclasses.replace(r, **change) if r.source == Severity.STOP and r.guard in ("restart_ok",
                                                                                           "restart_and_reset")
            else r for r in t.transitions))
    return f


def drop_transition(source: Severity, guard: str) -> Callable[[Tables], Tables]:
    def f(t: Tables) -> Tables:
        return dataclasses.replace(t, transitions=tuple(r for r in t.transitions
                                                        if (r.source, r.guard) != (source, guard)))
    return f


def fault(*names: str) -> frozenset:
    return frozenset(names)


def insert_transition(before_guard: str, row: Transition) -> Callable[[Tables], Tables]:
    """Insert a row before the first row of row.source with the given guard."""
    def f(t: Tables) -> Tables:
        rows, done = [], False
        for r in t.transitions:
            if not done and r.source == row.source and r.guard == before_guard:
                rows.append(row)
                done = True
            rows.append(r)
        return dataclasses.replace(t, transitions=tuple(rows))
    return f


# --- contexts ----------------------------------------------------------------------------------------------------

@dataclass
class StepCtx:
    pt: spec.Point
    assumptions: list
    k: spec.Outcome          # the tables as loaded
    s: spec.Outcome          # the spec
    sm: spec.SpecMatrix
    n_machine: int
    jd: spec.Judgement       # the spec's judgement of the measurements


def step_ctx(tables: Tables, sm: spec.SpecMatrix, n_objects: int, faults=frozenset(), count_severity=WARN,
             mode: str | None = None):
    n_m, n_o = len(tables.matrix.rows), len(tables.matrix.rows[0])
    pt, dom = sym_point(n_objects, n_m, n_o)
    jd = spec.judge(Z3, pt)
    k = model.table_step(Z3, pt, tables, faults, jd=None if faults else jd)
    s = spec.spec_step(Z3, pt, sm, count_severity=count_severity, jd=jd)
    # the restart mode the tables were loaded for (S3), from the profile (a broken table does not change it)
    modes = [pt.manual == ((mode or tables.restart_mode) == "manual")]
    return StepCtx(pt, dom + modes + [memory_invariant(pt), clock_obligation(pt)], k, s, sm, n_m, jd)


def zone_number(o: spec.Obj, n_machine: int, merged=False):
    z = z3.IntVal(NO_ZONE)
    for m in reversed(range(n_machine)):
        z = z3.If(spec.meets(Z3, o, m, merged), m, z)
    return z


# --- the requirements' words over the measurements, independently of spec.judge ------------------------------

def is_fresh(src):
    """DESIGN §3: fresh iff now - t_eff < TTL."""
    return z3.And(src.heard, src.age < src.ttl)


def some_required_not_fresh(pt):
    return z3.Or(*[z3.And(s.required, z3.Not(is_fresh(s))) for s in pt.sources])


def some_required_lost(pt):
    return z3.Or(*[z3.And(s.required, z3.Or(z3.Not(s.heard), s.age >= s.loss)) for s in pt.sources])


def every_required_fresh(pt):
    return z3.And(*[z3.Implies(s.required, is_fresh(s)) for s in pt.sources])


def source_fresh(pt, index):
    return z3.Or(*[z3.And(index == j, is_fresh(s)) for j, s in enumerate(pt.sources)])


def human_evidence(pt, o):
    return z3.Or(o.human, *[z3.And(h, is_fresh(s)) for h, s in zip(o.human_from, pt.sources)])


def evidence_since(pt, t):
    """Every required source (at least one) has a fresh claim sampled at or after t."""
    return z3.And(z3.Or(*[s.required for s in pt.sources]), every_required_fresh(pt),
                  *[z3.Implies(s.required, pt.now - s.age >= t) for s in pt.sources])


def restart_rule(c):
    pt = c.pt
    tc = z3.If(pt.has_rs, pt.rs, pt.now)
    return z3.And(c.s.demand < STOP, pt.now - tc >= pt.hold, evidence_since(pt, tc + pt.hold))


def valid_reset(c):
    return z3.And(c.pt.reset_edge, c.s.demand <= WARN, every_required_fresh(c.pt), c.pt.clock_ok)


# --- the step properties ---------------------------------------------------------------------------------------

@dataclass
class Prop:
    name: str
    reqs: tuple
    statement: str
    kind: str
    build: Callable
    breaks: tuple = ()
    objects: int = 2        # symbolic objects in the input (the machine proofs need one: its demand is symbolic)
    modes: tuple = ("manual", "automatic")   # restart modes it is proved for (S3)


def agree(c: StepCtx):
    k, s, n = c.k, c.s, len(c.pt.objects)
    same = [k.state == s.state, k.demand == s.demand, k.has_rs == s.has_rs,
            z3.Implies(s.has_rs, k.rs == s.rs), k.ever_reset == s.ever_reset, k.reset_in_run == s.reset_in_run]
    same += [k.exempt[i] == s.exempt[i] for i in range(n)]
    return True, z3.And(*same)


def p_e1(c):
    return spec.energy(c.k.state), z3.And(c.k.state >= SAFE, c.k.state <= WARN, every_required_fresh(c.pt),
                                          z3.Not(c.pt.clock_fault))


def p_e2(c):
    return True, z3.Not(c.k.fallthrough)


def p_c2_stale(c):
    return some_required_not_fresh(c.pt), z3.And(c.k.demand >= STOP, c.k.state >= STOP)


def p_c2_lost(c):
    return some_required_lost(c.pt), c.k.state == INTERLOCK


def p_c2_evidence(c):
    """Only fresh claims are evidence: an object of a source without a fresh claim demands nothing by itself."""
    o = c.pt.objects[0]
    return z3.And(z3.Not(o.unobserved), z3.Not(source_fresh(c.pt, o.src))), \
        z3.And(c.k.obj_sev[0] == SAFE, z3.Not(c.k.exempt[0]))


def p_t1(c):
    """T1: per object, the loaded matrix gives at least the profile's default severity (and, being the default
    tables, exactly it), for every set of meeting layer pairs."""
    return True, z3.And(*[c.k.obj_sev[i] == c.s.obj_sev[i] for i in range(len(c.pt.objects))])


def evidence_of(c, o):
    return z3.Or(o.unobserved, source_fresh(c.pt, o.src))


def p_t3(c):
    """T3: a detection meeting the self band and reaching beyond it is object-area overlap, never exempt."""
    o, pt = c.pt.objects[0], c.pt
    merge = z3.And(evidence_of(c, o), o.has_own, o.gap <= pt.tol, o.excess > pt.tol)
    return merge, z3.And(c.k.obj_sev[0] >= c.sm.at(0, 0), z3.Not(c.k.exempt[0]), c.k.demand >= c.sm.at(0, 0))


def p_h4(c):
    """H4: a detection with human evidence inside the self band is never the machine itself: at worst a merge."""
    o, pt = c.pt.objects[0], c.pt
    premise = z3.And(evidence_of(c, o), human_evidence(pt, o), o.has_own, o.gap <= pt.tol)
    return premise, z3.And(c.k.obj_sev[0] >= c.sm.at(0, 0), z3.Not(c.k.exempt[0]), c.k.demand >= c.sm.at(0, 0))


def p_h1_human(c):
    return human_evidence(c.pt, c.pt.objects[0]), z3.Not(c.k.exempt[0])


def p_h1_person(c):
    o0 = c.pt.objects[0]
    z0 = zone_number(o0, c.n_machine, c.s.merged[0])
    clear = []
    for j, p in enumerate(c.pt.objects[1:], start=1):
        possible_person = z3.And(c.s.present[j], z3.Not(c.s.eligible[j]))
        measured, d = o0.dist[j]
        beside = z3.Or(z3.Not(measured), d <= c.pt.reach)
        clear.append(z3.Implies(possible_person, z3.And(zone_number(p, c.n_machine, c.s.merged[j]) > z0,
                                                        z3.Not(beside))))
    return c.k.exempt[0], z3.And(z3.Not(human_evidence(c.pt, o0)), z3.Not(c.s.merged[0]), *clear)


def p_h2(c):
    o, pt = c.pt.objects[0], c.pt
    met = [spec.meets(Z3, o, m, c.s.merged[0]) for m in range(c.n_machine)]
    zone_ok = z3.Or(z3.Not(z3.Or(*met)),
                    *[z3.And(met[m], z3.Not(z3.Or(*met[:m])), o.zone_ok[m]) for m in range(c.n_machine)])
    duration_ok = z3.And(z3.Not(o.expired), z3.Or(z3.Not(o.has_started), pt.now - o.started < o.max_dur))
    return c.k.exempt[0], z3.And(o.has_rule, source_fresh(pt, o.tag_src), o.envelope <= o.env_limit, zone_ok,
                                 duration_ok)


def p_h3(c):
    o0, pt = c.pt.objects[0], c.pt
    covered = z3.And(z3.Or(*o0.needed), *[z3.Implies(o0.needed[x], z3.Or(*[z3.And(is_fresh(s), o0.cov[k][x])
                                                                             for k, s in enumerate(pt.sources)]))
                                          for x in range(len(o0.needed))])
    zero = z3.And(z3.Or(*[s.gate for s in pt.sources]),
                  *[z3.Implies(s.gate, z3.And(is_fresh(s), s.count == 0)) for s in pt.sources])
    nobody = z3.Not(z3.Or(*[z3.And(c.s.present[i], human_evidence(pt, o)) for i, o in enumerate(pt.objects)]))
    return c.k.exempt[0], z3.Or(covered, z3.And(pt.decl, zero, nobody))


def p_v1(c):
    o0 = c.pt.objects[0]
    return o0.unobserved, z3.And(z3.Not(c.k.exempt[0]), c.k.demand >= c.s.obj_sev[0])


def p_h4_shadow(c):
    """H4, V1: the floor shadow of a mobile machine that is not lower than the smallest person stays unknown: never
    exempt, and the demand is at least the matrix severity of every layer pair its cells meet."""
    o0, pt = c.pt.objects[0], c.pt
    tall = z3.And(o0.unobserved, o0.shadow, z3.Not(pt.machine_height < pt.person_height))
    met = [z3.Implies(o0.ov[(m, k)], c.k.demand >= c.sm.at(m, k))
           for m in range(c.n_machine) for k in range(c.sm.n_object)]
    return tall, z3.And(z3.Not(c.k.exempt[0]), *met)


def p_f1(c):
    pt, k, r = c.pt, c.k, c.s.rules
    gap = z3.And(pt.has_last, pt.now - pt.last > pt.max_cycle)
    floors = [z3.Implies(z3.Or(pt.clock_fault, some_required_lost(pt)), k.demand == INTERLOCK),
              z3.Implies(z3.Or(some_required_not_fresh(pt), gap, r["overspeed"]), k.demand >= STOP)]
    floors += [z3.Implies(z3.Not(k.exempt[i]), k.demand >= c.s.obj_sev[i]) for i in range(len(pt.objects))]
    return True, z3.And(*floors)


def p_f2(c):
    seen = spec.persons_seen(Z3, c.pt, c.jd)
    counted = z3.Or(*[z3.And(s.gate, is_fresh(s), s.count > seen) for s in c.pt.sources])
    return counted, c.k.demand >= WARN


def p_overspeed(c):
    pt = c.pt
    bound = z3.If(pt.allowed >= pt.standstill, pt.allowed, pt.standstill) + spec.SPEED_ROUNDING
    fast = z3.Or(*[z3.And(s.machine, is_fresh(s), s.speed > bound) for s in pt.sources])
    return fast, z3.And(c.k.demand >= STOP, c.k.state >= STOP)


def p_m1(c):
    return c.pt.clock_fault, c.k.state == INTERLOCK


def p_m1_backwards(c):
    return z3.And(c.pt.has_last, c.pt.now < c.pt.last), c.k.state == INTERLOCK


def p_s1_range(c):
    return True, z3.And(c.k.state >= SAFE, c.k.state <= INTERLOCK, c.k.demand >= SAFE, c.k.demand <= INTERLOCK)


def p_s1_start(c):
    pt = c.pt
    start = z3.And(pt.state == INTERLOCK, z3.Not(pt.has_rs), z3.Not(pt.has_last), z3.Not(pt.ever_reset))
    return z3.And(start, z3.Not(pt.reset_edge)), c.k.state == INTERLOCK


def p_s2_interlock(c):
    pt, k = c.pt, c.k
    return z3.And(pt.state == INTERLOCK, k.state != INTERLOCK), z3.And(k.state == STOP, valid_reset(c))


def p_s2_stop(c):
    pt, k = c.pt, c.k
    return z3.And(pt.state == STOP, k.state < STOP), z3.And(restart_rule(c), k.state == c.s.demand)


def p_s2_reset_no_energy(c):
    """A reset never grants energy by itself: no decide in INTERLOCK ends with energy, and a reset edge in STOP
    ends with energy only where the restart rule holds (manual mode: the reset is only recorded)."""
    pt = c.pt
    in_stop = z3.Implies(z3.And(pt.state == STOP, pt.reset_edge, spec.energy(c.k.state)), restart_rule(c))
    return z3.Or(pt.state == INTERLOCK, z3.And(pt.state == STOP, pt.reset_edge)), \
        z3.And(z3.Implies(pt.state == INTERLOCK, z3.Not(spec.energy(c.k.state))), in_stop)


def p_s3_manual(c):
    pt = c.pt
    recorded = z3.And(pt.has_rs, pt.reset_in_run)
    return z3.And(pt.manual, pt.state == STOP, c.k.state < STOP), \
        z3.And(restart_rule(c), z3.Or(recorded, valid_reset(c)))


def p_w1(c):
    pt = c.pt
    return z3.And(pt.has_last, pt.now - pt.last > pt.max_cycle), z3.And(c.k.demand >= STOP, c.k.state >= STOP)


STEP_PROPS = [
    Prop("BIND.tables_agree_with_spec", ("T1", "S2", "S3", "C2", "W1", "F2", "M1", "A1"),
         "the kernel's tables as loaded and the spec give the same state, demand, t_c, reset record and exempt set",
         "step", agree, (Break("matrix[outermost][outermost] = SAFE", set_cell(-1, -1, Severity.SAFE)),
                         Break("STOP --restart--> STOP", set_restart_row(target=Severity.STOP)))),
    Prop("E1.energy_only_when_fresh", ("E1", "C2"),
         "energy only in SAFE/WARN with every required source fresh (its age below its own TTL)",
         "step", p_e1, (Break("source_stale demands WARN", set_rule("source_stale", Severity.WARN)),
                        Break("staleness judged against loss_timeout", faults=fault("stale_against_loss")))),
    Prop("E2.no_fallthrough", ("E2",), "for every state and input some transition row holds (no fallback)",
         "step", p_e2, (Break("SAFE has no 'otherwise' row", drop_transition(Severity.SAFE, "otherwise")),), objects=1),
    Prop("C2.stale_stops", ("C2",), "a required source whose newest claim's age reaches its TTL (or that was "
         "never heard) demands at least STOP, for every TTL and age",
         "step", p_c2_stale, (Break("source_stale demands WARN", set_rule("source_stale", Severity.WARN)),
                              Break("staleness judged against loss_timeout", faults=fault("stale_against_loss"))), objects=1),
    Prop("C2.lost_interlocks", ("C2",), "a required source silent for its loss_timeout, or never heard, gives "
         "INTERLOCK, for every loss timeout and age",
         "step", p_c2_lost, (Break("source_lost demands STOP", set_rule("source_lost", Severity.STOP)),
                             Break("lost only when never heard", faults=fault("lost_only_unheard"))), objects=1),
    Prop("C2.only_fresh_claims_are_evidence", ("C2", "H2"),
         "an object reported by a source without a fresh claim is no object and never exempt",
         "step", p_c2_evidence, (Break("staleness judged against loss_timeout",
                                       faults=fault("stale_against_loss")),), objects=1),
    Prop("T1.matrix_is_profile_default", ("T1",),
         "every object's severity is the profile's matrix (Table 1 / zones) over its meeting layer pairs",
         "step", p_t1, (Break("matrix[outermost][outermost] = SAFE", set_cell(-1, -1, Severity.SAFE)),), objects=1),
    Prop("T3.merge_is_object_overlap", ("T3", "H1"),
         "a detection meeting the self band and reaching beyond it counts as object-area overlap, never exempt",
         "step", p_t3, (Break("merge exempt", faults=fault("exempt_merged")),
                        Break("matrix[0][0] = SAFE", set_cell(0, 0, Severity.SAFE))), objects=1),
    Prop("H4.person_is_never_the_machine", ("H4", "T3"),
         "a detection with human evidence within the self band is never the machine itself: at worst a merge",
         "step", p_h4, (Break("self despite human evidence", faults=fault("self_despite_human")),
                        Break("matrix[0][0] = WARN", set_cell(0, 0, Severity.WARN))), objects=1),
    Prop("H1.no_exception_for_human", ("H1",), "an object with human evidence from any fresh source is never exempt",
         "step", p_h1_human, (Break("exception kept for a human", faults=fault("exempt_human")),)),
    Prop("H1.cancelled_by_person", ("H1",),
         "an exempt object has no possible person in its zone or a nearer one, nor within the reach (an "
         "unmeasured distance counts as alongside)",
         "step", p_h1_person, (Break("zone order ignored", faults=fault("ignore_zone_order")),
                               Break("person alongside ignored", faults=fault("ignore_near")),
                               Break("an unmeasured distance counts as far", faults=fault("unmeasured_is_far")),
                               Break("zone from the body layer only", faults=fault("zone_from_body_only"),
                                     object_layers=3)),
         objects=3),
    Prop("H2.exception_only_as_configured", ("H2",),
         "only a kernel-matched tag read by a fresh tag source, inside its envelope, in an allowed zone and within "
         "its maximum duration is exempt",
         "step", p_h2, (Break("exempt without a tag", faults=fault("no_candidate_needed")),
                        Break("stale tag reading accepted", faults=fault("tag_staleness_ignored")),
                        Break("envelope ignored", faults=fault("envelope_ignored")),
                        Break("zone rule ignored", faults=fault("zone_rule_ignored")),
                        Break("maximum duration ignored", faults=fault("duration_ignored")))),
    Prop("H3.unclassified_needs_detector", ("H3",),
         "exempt only where fresh person detectors cover every needed cell, or under a valid people-excluded "
         "declaration (every count source fresh and 0, no human evidence)",
         "step", p_h3, (Break("declaration valid with stale counts", faults=fault("declaration_ignores_counts")),
                        Break("no detector needed", faults=fault("no_detector_needed")))),
    Prop("V1.unobserved_is_unknown_object", ("V1",),
         "unobserved watched cells are an unknown object: never exempt, demand at least their matrix severity",
         "step", p_v1, (Break("unobserved exempt", faults=fault("exempt_unobserved")),
                        Break("matrix[outermost][outermost] = SAFE", set_cell(-1, -1, Severity.SAFE))), objects=1),
    Prop("H4.tall_machine_shadow_is_unknown", ("H4", "V1"),
         "the floor a mobile machine hides stays an unknown object unless the machine is lower than the smallest "
         "person: never exempt, demand at least the matrix severity of the layers it meets",
         "step", p_h4_shadow, (Break("shadow always the machine's", faults=fault("shadow_always_machine")),
                               Break("matrix[outermost][outermost] = SAFE", set_cell(-1, -1, Severity.SAFE))),
         objects=1),
    Prop("F1.danger_from_any_source", ("F1",),
         "the demand is at least every rule's and every non-exempt object's severity, whatever the source",
         "step", p_f1, (Break("overspeed demands WARN", set_rule("overspeed", Severity.WARN)),
                        Break("matrix[0][0] = WARN", set_cell(0, 0, Severity.WARN)))),
    Prop("F2.count_error_warns", ("F2",), "a fresh people count above the persons seen demands at least WARN",
         "step", p_f2, (Break("count_error demands SAFE", set_rule("count_error", Severity.SAFE)),
                        Break("the lowest fresh count is used", faults=fault("count_min")))),
    Prop("T2.overspeed_stops", ("T2", "F1"),
         "a fresh machine report above max(allowed speed, standstill tolerance) demands STOP",
         "step", p_overspeed, (Break("overspeed demands WARN", set_rule("overspeed", Severity.WARN)),
                               Break("tolerance added to a moving machine's bound",
                                     faults=fault("overspeed_tolerance_added"))), objects=1),
    Prop("M1.clock_fault_interlocks", ("M1",), "a clock fault gives INTERLOCK",
         "step", p_m1, (Break("clock_fault demands STOP", set_rule("clock_fault", Severity.STOP)),), objects=1),
    Prop("M1.backwards_now_interlocks", ("M1",),
         "a decide whose now is before the previous decide's gives INTERLOCK (given the arbiter flags it)",
         "step", p_m1_backwards, (Break("clock_fault demands WARN", set_rule("clock_fault", Severity.WARN)),), objects=1),
    Prop("S1.four_ordered_states", ("S1",), "state and demand are always one of SAFE < WARN < STOP < INTERLOCK",
         "step", p_s1_range, (Break("SAFE --otherwise--> 7", set_transition(Severity.SAFE, "otherwise", target=7)),), objects=1),
    Prop("S1.starts_latched", ("S1",), "from the start-up memory, no decide without a reset edge leaves INTERLOCK",
         "step", p_s1_start, (Break("INTERLOCK --otherwise--> demand",
                                    set_transition(Severity.INTERLOCK, "otherwise", target=FOLLOW_DEMAND)),), objects=1),
    Prop("S2.interlock_exit_only_by_reset", ("S2",),
         "INTERLOCK is left only into STOP, on a reset edge with demand <= WARN, sources fresh, clock ok",
         "step", p_s2_interlock, (Break("INTERLOCK --reset--> SAFE",
                                        set_transition(Severity.INTERLOCK, "reset_accepted", target=Severity.SAFE)),
                                  Break("reset ignores the demand",
                                        set_transition(Severity.INTERLOCK, "demand_interlock", guard="otherwise",
                                                       target=Severity.STOP))), objects=1),
    Prop("S2.stop_exit_only_by_restart_rule", ("S2",),
         "STOP is left for SAFE/WARN only after hold of clear demand with fresh evidence newer than t_c + hold",
         "step", p_s2_stop, (Break("STOP --otherwise--> demand",
                                   set_transition(Severity.STOP, "otherwise", target=FOLLOW_DEMAND)),), objects=1),
    Prop("S2.reset_never_grants_energy", ("S2", "S3", "E1"),
         "no decide in INTERLOCK ends with energy; a reset edge in STOP gives energy only where the restart rule "
         "already holds",
         "step", p_s2_reset_no_energy,
         (Break("INTERLOCK --reset--> demand", set_transition(Severity.INTERLOCK, "reset_accepted",
                                                             target=FOLLOW_DEMAND)),
          Break("STOP --reset--> demand", insert_transition("demand_interlock", Transition(
              Severity.STOP, "reset_accepted", FOLLOW_DEMAND, "S3")))), objects=1),
    Prop("S3.manual_restart_needs_reset", ("S3",),
         "manual mode: STOP is left only by the restart rule and a reset edge accepted at or after t_c",
         "step", p_s3_manual, (Break("manual mode restarts without a reset",
                                     set_transition(Severity.STOP, "restart_and_reset", guard="restart_ok")),),
         modes=("manual",), objects=1),
    Prop("W1.gap_stops", ("W1",), "a gap between decides above max_cycle gives at least STOP",
         "step", p_w1, (Break("cycle_gap demands WARN", set_rule("cycle_gap", Severity.WARN)),), objects=1),
]


# --- machine properties by induction ---------------------------------------------------------------------------

@dataclass
class Mem:
    state: object
    has_rs: object
    rs: object
    has_last: object
    last: object
    ever_reset: object
    reset_in_run: object
    has_g: object          # ghost: a run of clear decides (demand < STOP, no gap) is in progress ...
    g: object              # ... since this decide
    reset_seen: object     # ghost: a valid reset (DESIGN's words) has happened
    reset_g: object        # ghost: a valid reset was accepted during the current clear run (S3)


def invariant(m: Mem):
    return z3.And(z3.Implies(m.has_rs, z3.And(m.state == STOP, m.has_last, m.rs <= m.last)),
                  z3.Implies(m.state != INTERLOCK, m.ever_reset),
                  z3.Implies(m.has_rs, z3.And(m.has_g, m.g <= m.rs)),
                  z3.Implies(m.has_g, z3.And(m.has_last, m.g <= m.last)),
                  z3.Implies(m.state != INTERLOCK, m.reset_seen),
                  z3.Implies(m.reset_in_run, z3.And(m.has_rs, m.has_g, m.reset_g)),
                  z3.Implies(m.reset_g, m.has_g),
                  m.state >= SAFE, m.state <= INTERLOCK)


@dataclass
class MachineCtx:
    pt: spec.Point
    cur: Mem
    nxt: Mem
    assumptions: list


def machine_ctx(tables: Tables, sm: spec.SpecMatrix, n_objects: int = 2, faults=frozenset(), mode=None):
    n_m, n_o = len(tables.matrix.rows), len(tables.matrix.rows[0])
    pt, dom = sym_point(n_objects, n_m, n_o)
    tag = str(pt.now)
    has_g, g, seen = z3.Bool(tag + ".has_g"), z3.Int(tag + ".g"), z3.Bool(tag + ".reset_seen")
    reset_g = z3.Bool(tag + ".reset_g")
    cur = Mem(pt.state, pt.has_rs, pt.rs, pt.has_last, pt.last, pt.ever_reset, pt.reset_in_run, has_g, g, seen,
              reset_g)
    jd = spec.judge(Z3, pt)
    k = model.table_step(Z3, pt, tables, faults, jd=None if faults else jd)
    s = spec.spec_step(Z3, pt, sm, jd=jd)
    # the ghost monitor, from DESIGN's words: a clear decide has demand < STOP and follows the previous decide
    # within max_cycle; a valid reset is an edge in INTERLOCK (or, S3, in STOP) with demand <= WARN, every
    # required source fresh and the clock ok.
    gap = z3.And(pt.has_last, pt.now - pt.last > pt.max_cycle)
    clear = z3.And(s.demand < STOP, z3.Not(gap))
    valid = z3.And(pt.reset_edge, s.demand <= WARN, every_required_fresh(pt), pt.clock_ok)
    valid_reset = z3.And(pt.state == INTERLOCK, valid)
    valid_any = z3.And(z3.Or(pt.state == INTERLOCK, pt.state == STOP), valid)
    nxt = Mem(k.state, k.has_rs, k.rs, z3.BoolVal(True), pt.now, k.ever_reset, k.reset_in_run,
              clear, z3.If(z3.And(clear, has_g), g, pt.now), z3.Or(seen, valid_reset),
              z3.And(clear, z3.Or(z3.And(has_g, reset_g), valid_any)))
    modes = [pt.manual == ((mode or tables.restart_mode) == "manual")]
    return MachineCtx(pt, cur, nxt, dom + modes + [clock_obligation(pt)])


def init(m: Mem):
    return z3.And(m.state == INTERLOCK, z3.Not(m.has_rs), z3.Not(m.has_last), z3.Not(m.ever_reset),
                  z3.Not(m.reset_in_run), z3.Not(m.has_g), z3.Not(m.reset_seen), z3.Not(m.reset_g))


def m_latch(c):
    return z3.Not(c.nxt.reset_seen), c.nxt.state == INTERLOCK


def m_energy(c):
    return spec.energy(c.nxt.state), z3.And(every_required_fresh(c.pt), c.nxt.reset_seen)


def m_hold(c):
    pt, n = c.pt, c.nxt
    return z3.And(c.cur.state == STOP, n.state <= WARN), \
        z3.And(n.has_g, pt.now - n.g >= pt.hold, evidence_since(pt, n.g + pt.hold))


def m_manual(c):
    return z3.And(c.pt.manual, c.cur.state == STOP, c.nxt.state <= WARN), c.nxt.reset_g


def m_memory(c):
    return True, invariant(c.nxt)


MACHINE_PROPS = [
    Prop("SM.interlock_needs_valid_reset", ("S2", "S1"),
         "over all input sequences: without a valid reset the machine never leaves INTERLOCK",
         "machine", m_latch, (Break("INTERLOCK --otherwise--> demand",
                                    set_transition(Severity.INTERLOCK, "otherwise", target=FOLLOW_DEMAND)),), objects=1),
    Prop("SM.no_energy_while_stale", ("E1", "C2"),
         "over all input sequences: energy never while a required source is stale, and only after a valid reset",
         "machine", m_energy, (Break("source_stale demands WARN", set_rule("source_stale", Severity.WARN)),), objects=1),
    Prop("SM.safe_only_after_hold", ("S2", "W1"),
         "over all input sequences: from STOP, SAFE/WARN only after hold of continuous clear demand, confirmed by "
         "evidence sampled at or after its start + hold",
         "machine", m_hold, (Break("STOP --otherwise--> demand without hold",
                                   set_transition(Severity.STOP, "otherwise", target=FOLLOW_DEMAND)),
                             Break("cycle_gap demands WARN", set_rule("cycle_gap", Severity.WARN))), objects=1),
    Prop("SM.manual_restart_after_reset_in_run", ("S3",),
         "over all input sequences, manual mode: from STOP, SAFE/WARN only after a valid reset accepted during the "
         "current clear run",
         "machine", m_manual, (Break("manual mode restarts without a reset",
                                     set_transition(Severity.STOP, "restart_and_reset", guard="restart_ok")),),
         objects=1, modes=("manual",)),
    Prop("SM.memory_invariant", ("S2", "S3"), "the machine's memory invariant holds initially and is inductive",
         "machine", m_memory, (Break("INTERLOCK --otherwise--> STOP (leaves the latch without a reset)",
                                     set_transition(Severity.INTERLOCK, "otherwise", target=Severity.STOP)),), objects=1),
]


# --- freshness with symbolic times (C2, DESIGN §3 "Freshness") --------------------------------------------------

@dataclass
class FreshCtx:
    t: object
    sub: object
    now: object
    ttl: object
    loss: object
    t_eff: object
    fresh: object
    lost: object
    assumptions: list


def fresh_ctx(faults=frozenset()):
    t, sub, now, ttl, loss = (z3.Int(n) for n in ("f.t", "f.submit_now", "f.now", "f.ttl", "f.loss_timeout"))
    t_eff = t if "no_t_eff" in faults else z3.If(t <= sub, t, sub)
    fresh = now - t_eff < ttl
    if "fresh_inclusive" in faults:
        fresh = now - t_eff <= ttl
    if "fresh_from_t" in faults:
        fresh = now - t < ttl
    lost = now - t_eff >= loss
    return FreshCtx(t, sub, now, ttl, loss, t_eff, fresh, lost, [sub <= now])


def f_window(c):
    return c.fresh, z3.And(c.t_eff <= c.now, c.now - c.t_eff < c.ttl, c.t_eff <= c.sub)


def f_lost(c):
    return z3.And(c.lost, c.ttl > 0, c.loss > c.ttl), z3.Not(c.fresh)


def f_zero(c):
    return c.ttl <= 0, z3.Not(c.fresh)


def f_future(c):
    return c.t > c.sub, c.fresh == (c.now - c.sub < c.ttl)


FRESH_PROPS = [
    Prop("C2.fresh_means_recent", ("C2",), "a fresh claim was sampled (t_eff) within TTL before now, never later",
         "fresh", f_window, (Break("t_eff = t (future stamps trusted)", faults=fault("no_t_eff")),)),
    Prop("C2.lost_is_stale", ("C2",), "a source silent for loss_timeout (> TTL) has no fresh claim",
         "fresh", f_lost, (Break("freshness measured from t, not t_eff", faults=fault("fresh_from_t")),)),
    Prop("C2.zero_is_not_disabled", ("C2",), "a TTL of 0 or less makes nothing fresh: never 'disabled'",
         "fresh", f_zero, (Break("fresh while now - t_eff <= TTL", faults=fault("fresh_inclusive")),)),
    Prop("C2.future_stamp_ages_from_submit", ("C2", "C3"),
         "a claim stamped ahead of its submission ages from the submission time",
         "fresh", f_future, (Break("t_eff = t (future stamps trusted)", faults=fault("no_t_eff")),)),
]

ALL_PROPS = STEP_PROPS + MACHINE_PROPS + FRESH_PROPS


# --- checking ----------------------------------------------------------------------------------------------------

@dataclass
class Outcome:
    name: str
    status: str               # proved / failed / vacuous / error
    seconds: float
    detail: str = ""
    counterexample: str = ""


def _solver(assumptions):
    s = z3.Solver()
    s.set("timeout", TIMEOUT_MS)
    s.add(*assumptions)
    return s


def _check(prop: Prop, tables: Tables, sm: spec.SpecMatrix, faults=frozenset(), objects: int | None = None,
           mode: str | None = None):
    """Return (vacuous?, counterexample or None)."""
    n = objects or prop.objects
    if prop.kind == "step":
        c = step_ctx(tables, sm, n, faults, mode=mode)
        premise, conclusion = prop.build(c)
        base = c.assumptions
    elif prop.kind == "machine":
        c = machine_ctx(tables, sm, n, faults, mode=mode)
        premise, conclusion = prop.build(c)
        base = c.assumptions + [invariant(c.cur)]
        s = _solver([])
        s.add(init(c.cur), z3.Not(invariant(c.cur)))
        if s.check() != z3.unsat:
            return False, "the invariant does not hold initially"
        conclusion = z3.And(conclusion, invariant(c.nxt))
    else:
        c = fresh_ctx(faults)
        premise, conclusion = prop.build(c)
        base = c.assumptions
    s = _solver(base)
    s.add(premise)
    if s.check() != z3.sat:
        return True, None
    s = _solver(base)
    s.add(premise, z3.Not(conclusion))
    r = s.check()
    if r == z3.unsat:
        return False, None
    if r == z3.sat:
        return False, str(s.model())[:2000]
    return False, f"solver: {r} ({s.reason_unknown()})"


MODE_DEPENDENT = ("BIND.", "E1.", "S2.", "S3.", "SM.", "W1.", "C2.stale_stops", "C2.lost_interlocks")


def reach_of(prop: Prop) -> str:
    """What a proved line reaches: the step and machine proofs are over the loaded tables and the spec's
    judgement, which the drift check holds to ``kernel.step`` on the enumerated space ("code"); the freshness
    formulas are stated in ``proofs/`` only ("model": t_eff = min(t, now at submit) is computed by validation)."""
    return "model" if prop.kind == "fresh" else "code"


def applies(prop: Prop, tables: Tables) -> bool:
    """A property is proved for the restart modes it speaks of (S3: the manual ones only in manual mode). The
    demand does not depend on the restart mode, so in the automatic mode only the properties that read the state
    machine are proved again."""
    if tables.restart_mode not in prop.modes:
        return False
    return tables.restart_mode == "manual" or prop.name.startswith(MODE_DEPENDENT)


def prove(prop: Prop, tables: Tables, sm: spec.SpecMatrix) -> Outcome:
    t0 = time.perf_counter()
    try:
        vacuous, cex = _check(prop, tables, sm)
    except Exception as e:  # a broken model must show as a failure, never as a pass
        return Outcome(prop.name, "error", time.perf_counter() - t0, repr(e))
    status = "vacuous" if vacuous else ("failed" if cex else "proved")
    return Outcome(prop.name, status, time.perf_counter() - t0, counterexample=cex or "")


def negative_controls(prop: Prop, tables: Tables, sm: spec.SpecMatrix) -> list[tuple[str, bool]]:
    """Each broken variant must make the proof fail (a counterexample). Returns (label, caught)."""
    results = []
    for b in prop.breaks:
        if len(tables.matrix.rows[0]) < b.object_layers:
            continue   # e.g. the zones profile has one object layer: "the body layer only" changes nothing
        broken = b.tables(tables) if b.tables else tables
        vacuous, cex = _check(prop, broken, sm, b.faults, mode=tables.restart_mode)
        results.append((b.label, cex is not None))
    return results
