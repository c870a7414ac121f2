"""The specification of one decision step, written from DESIGN §3 and the requirements of §5.

This module does not import ``kernel.step`` or ``kernel.tables``: it restates the design's words as formulas over
``ops`` (see ``proofs.ops``), so that it can be evaluated concretely (the drift check) and symbolically (the
proofs). Severities are the integers 0..3 of S1 (SAFE < WARN < STOP < INTERLOCK); times are integer nanoseconds.

Its input is what ``kernel.abstract`` *measures* (ages of claims, distances, overlaps of shapes, cell sets, counts,
candidate tag matches) together with the configured thresholds (TTL, loss timeout, self tolerance, reach,
envelope, maximum duration, speeds), all symbolic in z3. Every judgement a requirement speaks of (fresh, stale,
lost, self, merged, near, eligible, exempt, count error, overspeed) is stated here from the design's words.

Readings chosen where DESIGN leaves room (each is stated in docs/PROOFS.md):

* *Possible person.* Every object that is not itself eligible for an exception counts as a possible person for the
  H1 cancellation (a class label can only make decisions stricter; only a vetted exception candidate is not one).
* *Zones.* An object's zone is the innermost machine layer any of its layers meets; an object meeting no machine
  layer is in the outermost "zone beyond the zones", so two such objects are in the same zone.
* *Persons seen (F2).* A lower bound: the most non-exempt human or unclassified detections reported by any single
  source (sources may see the same person); an unobserved region counts as none, because it may hide any number
  of people, and a labelled vehicle or machine as none, because it is no person.
* *Evidence.* Only fresh claims are evidence: an object reported by a source without a fresh claim is no object
  (every object source that can clear cells is required, so its staleness demands STOP anyway).
* *Alongside.* A distance that was not measured counts as alongside.
"""
from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

SAFE, WARN, STOP, INTERLOCK = 0, 1, 2, 3
SEVERITY_NAMES = ("SAFE", "WARN", "STOP", "INTERLOCK")
NO_ZONE = 99  # the zone of an object that meets no machine layer: beyond every configured layer
SPEED_ROUNDING = 1e-9  # m/s: the float rounding a reported speed may exceed its bound by


# --- T1: the profiles' default matrices, from the design's words ------------------------------------------------

def table1(machine_layer: int, object_layer: int) -> int:
    """Seed 000 Table 1 (blockade profile): every overlap is STOP, except warning x warning, which is WARN."""
    return WARN if (machine_layer, object_layer) == (2, 2) else STOP


ZONE_SEVERITY = {"interlock": INTERLOCK, "danger": STOP, "warning": WARN}  # seed 001 Alg. 1-2, DESIGN §3


@dataclass(frozen=True)
class SpecMatrix:
    """A severity matrix as the spec states it: machine layers x object layers -> severity."""

    n_machine: int
    n_object: int
    cells: tuple[tuple[int, ...], ...]

    def at(self, m: int, o: int) -> int:
        return self.cells[m][o]


def spec_matrix(profile: str, zone_kinds: tuple[str, ...] = ()) -> SpecMatrix:
    if profile == "blockade":
        return SpecMatrix(3, 3, tuple(tuple(table1(m, o) for o in range(3)) for m in range(3)))
    if profile == "zones":
        return SpecMatrix(len(zone_kinds), 1, tuple((ZONE_SEVERITY[k],) for k in zone_kinds))
    raise ValueError(profile)


# --- the measured input, in a form both interpretations read ---------------------------------------------------

@dataclass
class Src:
    """A configured source: the age of its newest accepted claim and what it reports, with its own limits."""

    heard: Any = False     # some claim was accepted from it
    age: Any = 0           # now - t_eff of the newest one
    ttl: Any = 1
    loss: Any = 2
    required: Any = False
    gate: Any = False      # a people-count source ...
    count: Any = 0         # ... and the count it reports
    machine: Any = False   # a mobile machine's own state source ...
    speed: Any = 0.0       # ... and the speed it reports


@dataclass
class Obj:
    ov: dict               # (machine layer, object layer) -> bool: those layers meet
    human: Any             # the claim itself gives human evidence (class human, the flag, a person detector's)
    human_from: tuple      # human_from[s]: a detection of person detector s overlaps it
    unobserved: Any        # V1: stands for watched cells no fresh source observes
    src: Any               # index of the reporting source
    has_own: Any = False   # T3: the cell has an own machine body to measure against ...
    gap: Any = 0.0         # ... the detection's distance from it ...
    excess: Any = 0.0      # ... and how far it reaches beyond it
    has_rule: Any = False  # H2: a configured exception tag is matched to it (a candidate match) ...
    tag_src: Any = 0       # ... read by this tag source ...
    zone_ok: tuple = ()    # ... holding in these machine layers (zone_ok[m]) ...
    envelope: Any = 0.0    # ... it needs this envelope radius ...
    env_limit: Any = 0.0   # ... the exception allows this one ...
    has_started: Any = False  # ... its duration runs since ...
    started: Any = 0
    max_dur: Any = 1       # ... for at most this long ...
    expired: Any = False   # ... or it expired and has not been outside all zones for the hold time since
    needed: tuple = ()     # H3: the cells a person detector must cover (needed[c]) ...
    cov: tuple = ()        # ... and cov[s][c]: person detector s covers cell c
    dist: tuple = ()       # H1: dist[j] = (measured, distance to object j)
    counts: Any = False    # F2: labelled human or unclassified
    shadow: Any = False    # H4, V1: these unobserved cells are the mobile machine's own floor shadow


@dataclass
class Point:
    n_machine: int
    n_object: int
    objects: list
    sources: list = field(default_factory=list)
    clock_fault: Any = False
    decl: Any = False          # the cell declares people excluded by other means (H3)
    tol: Any = 0.0             # T3, H4: the self band
    reach: Any = 0.0           # H1: the human stop-layer distance
    standstill: Any = 0.0      # the overspeed rule's standstill tolerance
    machine_height: Any = 0.0  # H4: the mobile machine's configured height ...
    person_height: Any = 0.0   # ... and the smallest person's: its shadow is the machine's only while lower
    allowed: Any = 0.0         # the permitted speed (or the previous one while the ramp runs)
    manual: Any = True         # S3: restart mode manual
    now: Any = 0
    reset_edge: Any = False
    clock_ok: Any = True
    hold: Any = 1
    max_cycle: Any = 1
    state: Any = INTERLOCK
    has_rs: Any = False        # t_c is running (only in STOP)
    rs: Any = 0
    has_last: Any = False
    last: Any = 0
    ever_reset: Any = False
    reset_in_run: Any = False  # S3: a reset edge was accepted at or after t_c


@dataclass
class Outcome:
    state: Any
    demand: Any
    exempt: list
    has_rs: Any
    rs: Any
    last: Any
    ever_reset: Any
    reset_in_run: Any = False
    rules: dict = field(default_factory=dict)     # rule name -> holds
    obj_sev: list = field(default_factory=list)   # each object's matrix severity (SAFE when it is no object)
    eligible: list = field(default_factory=list)
    present: list = field(default_factory=list)   # each object is evidence and not the machine itself
    merged: list = field(default_factory=list)
    human: list = field(default_factory=list)
    candidate: list = field(default_factory=list)
    reset_accepted: Any = False
    reset_ok: Any = False     # S2: this decide's reset edge passes the reset rule (judged or not in this state)
    restart: Any = False
    fresh: Any = True
    fallthrough: Any = False  # the table model only: no transition row held (the kernel's E2 fallback)


# --- sources: fresh, stale, lost (C2) ------------------------------------------------------------------------

def fresh(ops, s: Src, faults=frozenset()):
    """C2: fresh iff now - t_eff < TTL (its own TTL); a source never heard has nothing fresh."""
    limit = s.loss if "stale_against_loss" in faults else s.ttl
    return ops.And(s.heard, s.age < limit)


def lost(ops, s: Src, faults=frozenset()):
    """C2: a required source never heard, or silent for its loss timeout."""
    if "lost_only_unheard" in faults:
        return ops.And(s.required, ops.Not(s.heard))
    return ops.And(s.required, ops.Or(ops.Not(s.heard), s.age >= s.loss))


def stale(ops, s: Src, faults=frozenset()):
    """C2: a required source with no fresh claim that is not (yet) lost."""
    return ops.And(s.required, ops.Not(fresh(ops, s, faults)), ops.Not(lost(ops, s, faults)))


def all_required_fresh(ops, pt: Point, faults=frozenset()):
    return ops.And(*[ops.Or(ops.Not(s.required), fresh(ops, s, faults)) for s in pt.sources])


def evidence_after(ops, pt: Point, t, faults=frozenset()):
    """S2: every required source is fresh, some source is required, and every required source's newest claim was
    sampled (t_eff = now - age) at or after t: clearance confirmed by new evidence."""
    return ops.And(ops.Or(*[s.required for s in pt.sources]), all_required_fresh(ops, pt, faults),
                   *[ops.Or(ops.Not(s.required), pt.now - s.age >= t) for s in pt.sources])


def pick(ops, index, values):
    """values[index] for a symbolic index."""
    return ops.Or(*[ops.And(index == j, v) for j, v in enumerate(values)])


def counts(ops, pt: Point, faults=frozenset()):
    """F2: (some count source fresh, the highest fresh count); H3: every count source fresh and reading zero."""
    fr = [fresh(ops, s, faults) for s in pt.sources]
    live = [ops.And(s.gate, f) for s, f in zip(pt.sources, fr)]
    has = ops.Or(*live)
    if "count_min" in faults:
        count = ops.Min(10 ** 6, *[ops.If(lv, s.count, 10 ** 6) for lv, s in zip(live, pt.sources)])
    else:
        count = ops.Max(0, *[ops.If(lv, s.count, 0) for lv, s in zip(live, pt.sources)])
    zero = ops.And(ops.Or(*[s.gate for s in pt.sources]),
                   *[ops.Or(ops.Not(s.gate), ops.And(f, s.count == 0)) for s, f in zip(pt.sources, fr)])
    return has, count, zero


def overspeed(ops, pt: Point, faults=frozenset()):
    """A mobile machine reporting more than the allowed speed demands STOP; a stopped machine may report up to the
    standstill tolerance. A stale report is the staleness rule's (C2)."""
    if "overspeed_tolerance_added" in faults:
        bound = pt.allowed + pt.standstill + SPEED_ROUNDING
    else:
        bound = ops.Max(pt.allowed, pt.standstill) + SPEED_ROUNDING
    return ops.Or(*[ops.And(s.machine, fresh(ops, s, faults), s.speed > bound) for s in pt.sources])


# --- objects: evidence, self, merge, layers, zones, exceptions (T1, T3, H1-H4, V1) -------------------------------

@dataclass
class Judged:
    present: Any     # evidence (a fresh source's, or an unobserved region) and not the machine itself
    human: Any       # H1: human evidence from any fresh source
    merged: Any      # T3
    candidate: Any   # H2: a configured exception holds for it here and now
    covered: Any     # H3


def human_evidence(ops, pt: Point, o: Obj, fr, faults=frozenset()):
    return ops.Or(o.human, *[ops.And(h, f) for h, f in zip(o.human_from, fr)])


def meets(ops, o: Obj, m: int, merged=False, faults=frozenset()):
    """Machine layer m meets some layer of the object; a merge counts as object-area overlap (T3)."""
    hits = [hit for (mm, k), hit in o.ov.items() if mm == m and ("zone_from_body_only" not in faults or k == 0)]
    if m == 0:
        hits.append(merged)
    return ops.Or(*hits)


def layers_met(ops, o: Obj, n_machine: int, merged=False, faults=frozenset()) -> list:
    return [meets(ops, o, m, merged, faults) for m in range(n_machine)]


def zone_allows(ops, o: Obj, met: list):
    """H2: the exception holds in the object's zone: the innermost layer it meets, or beyond every layer."""
    cases = [ops.And(met[m], ops.Not(ops.Or(*met[:m])), o.zone_ok[m]) for m in range(len(met))]
    return ops.Or(ops.Not(ops.Or(*met)), *cases)


def judge_object(ops, pt: Point, o: Obj, fr, faults=frozenset()) -> Judged:
    """DESIGN §3: only fresh claims are evidence; a detection inside the machine's own area plus tolerance is the
    machine itself, one extending beyond it a merge (T3); a detection with human evidence is never the machine
    itself, at worst a merge (H4)."""
    evidence = ops.Or(o.unobserved, pick(ops, o.src, fr))
    human = human_evidence(ops, pt, o, fr, faults)
    near_own = ops.And(o.has_own, o.gap <= pt.tol)
    human_blocks_self = False if "self_despite_human" in faults else human
    is_self = ops.And(near_own, o.excess <= pt.tol, ops.Not(human_blocks_self))
    merged = ops.And(near_own, ops.Not(is_self))
    # H4 (DESIGN §3): the floor the machine hides is the machine's only while it is lower than the smallest person
    machine_shadow = (o.shadow if "shadow_always_machine" in faults
                      else ops.And(o.shadow, pt.machine_height < pt.person_height))
    present = ops.And(evidence, ops.Not(is_self), ops.Not(machine_shadow))
    met = layers_met(ops, o, pt.n_machine, merged, faults)
    duration_ok = ops.And(ops.Not(o.expired), ops.Or(ops.Not(o.has_started), pt.now - o.started < o.max_dur))
    if "duration_ignored" in faults:
        duration_ok = True
    tag_fresh = True if "tag_staleness_ignored" in faults else pick(ops, o.tag_src, fr)
    envelope_ok = True if "envelope_ignored" in faults else o.envelope <= o.env_limit
    zone_ok = True if "zone_rule_ignored" in faults else zone_allows(ops, o, met)
    candidate = ops.And(o.has_rule, tag_fresh, envelope_ok, zone_ok, duration_ok)
    n_cells = len(o.needed)
    covered = ops.And(ops.Or(*o.needed), *[ops.Or(ops.Not(o.needed[c]),
                                                  ops.Or(*[ops.And(fr[s], o.cov[s][c]) for s in range(len(fr))]))
                                           for c in range(n_cells)])
    return Judged(present, human, merged, candidate, covered)


def matrix_severity(ops, o: Obj, j: Judged, matrix_at, n_machine: int, n_object: int):
    """T1: the worst matrix cell over the layer pairs that meet; T3: a merge meets object x object. No object
    (not evidence, or the machine itself): SAFE."""
    terms = [ops.If(o.ov[(m, k)], matrix_at(m, k), SAFE) for m in range(n_machine) for k in range(n_object)]
    terms.append(ops.If(j.merged, matrix_at(0, 0), SAFE))
    return ops.If(j.present, ops.Max(SAFE, *terms), SAFE)


def same_or_nearer(ops, p_meets: list, o_meets: list):
    """p is in the same zone as o or a nearer one: p meets some layer m that o meets or lies inside of.

    Stated without zone numbers, over the lists of machine layers each object meets: there is a layer m that p
    meets while o meets no layer inside m; or neither meets any layer (both are in the zone beyond the zones).
    """
    cases = [ops.And(p_meets[m], ops.Not(ops.Or(*o_meets[:m]))) for m in range(len(o_meets))]
    cases.append(ops.And(ops.Not(ops.Or(*p_meets)), ops.Not(ops.Or(*o_meets))))
    return ops.Or(*cases)


def declaration_holds(ops, pt: Point, judged, counts_zero, faults=frozenset()):
    """H3: 'people excluded' counts only while no human evidence exists and every count source is fresh and 0."""
    if "declaration_ignores_counts" in faults:
        counts_zero = True
    return ops.And(pt.decl, counts_zero, ops.Not(ops.Or(*[ops.And(j.present, j.human) for j in judged])))


def eligible(ops, o: Obj, j: Judged, declaration, faults=frozenset()):
    """H1-H3: a present candidate that is no human, no merge, not unobserved space, and covered or declared.

    ``faults`` names deliberately broken variants, used only by the negative controls of the proofs.
    """
    human_ok = True if "exempt_human" in faults else ops.Not(j.human)
    merge_ok = True if "exempt_merged" in faults else ops.Not(j.merged)
    unobs_ok = True if "exempt_unobserved" in faults else ops.Not(o.unobserved)
    covered = True if "no_detector_needed" in faults else ops.Or(j.covered, declaration)
    candidate = True if "no_candidate_needed" in faults else j.candidate
    return ops.And(j.present, candidate, human_ok, merge_ok, unobs_ok, covered)


def alongside(ops, pt: Point, o: Obj, j: int, faults=frozenset()):
    """H1: within the human stop-layer distance of the object; an unmeasured distance counts as alongside."""
    measured, d = o.dist[j]
    if "unmeasured_is_far" in faults:
        return ops.And(measured, d <= pt.reach)
    return ops.Or(ops.Not(measured), d <= pt.reach)


@dataclass
class Judgement:
    fresh: list
    judged: list
    eligible: list
    exempt: list
    has_count: Any
    count: Any
    counts_zero: Any


def judge(ops, pt: Point, faults=frozenset()) -> Judgement:
    fr = [fresh(ops, s, faults) for s in pt.sources]
    has_count, count, zero = counts(ops, pt, faults)
    judged = [judge_object(ops, pt, o, fr, faults) for o in pt.objects]
    declaration = declaration_holds(ops, pt, judged, zero, faults)
    elig = [eligible(ops, o, j, declaration, faults) for o, j in zip(pt.objects, judged)]
    met = [layers_met(ops, o, pt.n_machine, j.merged, faults) for o, j in zip(pt.objects, judged)]
    exempt = []
    for i, o in enumerate(pt.objects):
        cancels = []
        for k, p in enumerate(pt.objects):
            if k == i:
                continue
            zone_cancel = False if "ignore_zone_order" in faults else same_or_nearer(ops, met[k], met[i])
            near_cancel = False if "ignore_near" in faults else alongside(ops, pt, o, k, faults)
            cancels.append(ops.And(judged[k].present, ops.Not(elig[k]), ops.Or(zone_cancel, near_cancel)))
        exempt.append(ops.And(elig[i], ops.Not(ops.Or(*cancels))))
    return Judgement(fr, judged, elig, exempt, has_count, count, zero)


def persons_seen(ops, pt: Point, jd: Judgement):
    """F2: a lower bound of the people seen (most non-exempt human/unclassified detections from any one source)."""
    n = len(pt.sources)
    per_source = [ops.Sum([ops.If(ops.And(o.src == s, j.present, ops.Or(o.counts, j.human), ops.Not(o.unobserved),
                                          ops.Not(e)), 1, 0)
                           for o, j, e in zip(pt.objects, jd.judged, jd.exempt)]) for s in range(n)]
    return ops.Max(0, *per_source)


# --- one decision --------------------------------------------------------------------------------------------

def global_rules(ops, pt: Point, jd: Judgement, faults=frozenset()) -> dict:
    gap = ops.And(pt.has_last, pt.now - pt.last > pt.max_cycle)                       # W1
    return {"clock_fault": pt.clock_fault,
            "source_lost": ops.Or(*[lost(ops, s, faults) for s in pt.sources]),
            "source_stale": ops.Or(*[stale(ops, s, faults) for s in pt.sources]),
            "cycle_gap": gap,
            "overspeed": overspeed(ops, pt, faults),
            "count_error": ops.And(jd.has_count, jd.count > persons_seen(ops, pt, jd))}  # F2


def spec_step(ops, pt: Point, matrix: SpecMatrix, count_severity: int = WARN, faults=frozenset(),
              jd: Judgement | None = None) -> Outcome:
    """DESIGN §3 "Demand and restart" and "Restart mode", as formulas. (``jd``: this point's judgement, when the
    caller has it already: the z3 terms are then shared, not built twice.)"""
    jd = jd or judge(ops, pt, faults)
    sev = [matrix_severity(ops, o, j, matrix.at, pt.n_machine, pt.n_object) for o, j in zip(pt.objects, jd.judged)]
    objects_demand = ops.Max(SAFE, *[ops.If(jd.exempt[i], SAFE, sev[i]) for i in range(len(pt.objects))])
    rules = global_rules(ops, pt, jd, faults)
    # M1, C2: INTERLOCK; C2, W1, overspeed: STOP; F2: WARN (configurable up to STOP). F1: the max of all of them.
    demand = ops.Max(objects_demand,
                     ops.If(ops.Or(rules["clock_fault"], rules["source_lost"]), INTERLOCK, SAFE),
                     ops.If(ops.Or(rules["source_stale"], rules["cycle_gap"], rules["overspeed"]), STOP, SAFE),
                     ops.If(rules["count_error"], count_severity, SAFE))

    all_fresh = all_required_fresh(ops, pt, faults)                                     # every required source
    # S2: reset is accepted on an edge iff demand <= WARN, every required source fresh, the clock not faulted.
    reset_ok = ops.And(pt.reset_edge, demand <= WARN, all_fresh, pt.clock_ok)
    # S2: t_c, the first decide of the current unbroken run with demand < STOP, counting this decide.
    in_stop = pt.state == STOP
    tc = ops.If(ops.And(in_stop, pt.has_rs), pt.rs, pt.now)
    restart = ops.And(in_stop, demand < STOP, pt.now - tc >= pt.hold, evidence_after(ops, pt, tc + pt.hold, faults))
    # S3: manual restart also needs a reset edge accepted at or after t_c (this decide's included).
    reset_in_run = ops.Or(ops.And(in_stop, pt.has_rs, pt.reset_in_run), reset_ok)
    leave = ops.And(restart, ops.Or(ops.Not(pt.manual), reset_in_run))

    nxt = ops.If(pt.state == INTERLOCK, ops.If(reset_ok, STOP, INTERLOCK),
                 ops.If(in_stop, ops.If(demand == INTERLOCK, INTERLOCK, ops.If(leave, demand, STOP)),
                        demand))                                   # WARN and SAFE follow the demand directly
    running = ops.And(nxt == STOP, demand < STOP)
    return Outcome(state=nxt, demand=demand, exempt=jd.exempt, has_rs=running, rs=ops.If(running, tc, 0),
                   last=pt.now, ever_reset=ops.Or(pt.ever_reset, ops.And(pt.state == INTERLOCK, nxt == STOP)),
                   reset_in_run=ops.And(running, reset_in_run),
                   rules=rules, obj_sev=sev, eligible=jd.eligible, present=[j.present for j in jd.judged],
                   merged=[j.merged for j in jd.judged], human=[j.human for j in jd.judged],
                   candidate=[j.candidate for j in jd.judged],
                   reset_accepted=ops.And(pt.state == INTERLOCK, reset_ok), reset_ok=reset_ok, restart=restart,
                   fresh=all_fresh)


def energy(state) -> Any:
    """E1 (decision part): energy only in SAFE or WARN."""
    return state <= WARN
