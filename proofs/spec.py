"""The specification of one decision step, written from DESIGN §3 and the requirements of §5.

This module does not import ``kernel.step`` or ``kernel.tables``: it restates the design's words as formulas over
``ops`` (see ``proofs.ops``), so that it can be evaluated concretely (the drift check) and symbolically (the
proofs). Severities are the integers 0..3 of S1 (SAFE < WARN < STOP < INTERLOCK); times are integer nanoseconds.

Readings chosen where DESIGN leaves room (each is stated in docs/PROOFS.md):

* *Possible person.* Every object that is not itself eligible for an exception counts as a possible person for the
  H1 cancellation (a class label can only make decisions stricter; only a vetted exception candidate is not one).
* *Zones.* An object's zone is the innermost machine layer any of its layers meets; an object meeting no machine
  layer is in the outermost "zone beyond the zones", so two such objects are in the same zone.
* *Persons seen (F2).* A lower bound: the most non-exempt human or unclassified detections reported by any single
  source (sources may see the same person); an unobserved region counts as none, because it may hide any number
  of people, and a labelled vehicle or machine as none, because it is no person.
"""
from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

SAFE, WARN, STOP, INTERLOCK = 0, 1, 2, 3
SEVERITY_NAMES = ("SAFE", "WARN", "STOP", "INTERLOCK")
NO_ZONE = 99  # the zone of an object that meets no machine layer: beyond every configured layer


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


# --- the abstract input, in a form both interpretations read ----------------------------------------------------

@dataclass
class Obj:
    ov: dict            # (machine layer, object layer) -> bool: those layers meet
    merged: Any         # T3
    human: Any          # H1: human evidence from any fresh source
    unobserved: Any     # V1: stands for watched cells no fresh source observes
    candidate: Any      # H2: a configured exception tag is matched to it
    det: Any            # H3: a fresh person detector covers it
    near: tuple         # near[j]: object j is within the human stop-layer distance of this one (H1)
    src: Any            # index of the reporting source (F2 counts per source)
    counts: Any = False  # F2: a human or unclassified detection, which may account for a counted person


@dataclass
class Point:
    n_machine: int
    n_object: int
    objects: list
    clock_fault: Any = False
    lost: Any = False          # some required source silent for loss_timeout (C2)
    stale: Any = False         # some required source without a fresh claim (C2)
    overspeed: Any = False
    has_count: Any = False     # some people-count source is fresh (F2)
    count: Any = 0             # the highest fresh people count
    cfz: Any = False           # every people-count source fresh and reading zero
    decl: Any = False          # the cell declares people excluded by other means (H3)
    now: Any = 0
    reset_edge: Any = False
    clock_ok: Any = True
    has_ev: Any = False        # every required source has a fresh claim ...
    ev: Any = 0                # ... and this is the oldest of their newest t_eff
    hold: Any = 1
    max_cycle: Any = 1
    state: Any = INTERLOCK
    has_rs: Any = False        # t_c is running (only in STOP)
    rs: Any = 0
    has_last: Any = False
    last: Any = 0
    ever_reset: Any = False


@dataclass
class Outcome:
    state: Any
    demand: Any
    exempt: list
    has_rs: Any
    rs: Any
    last: Any
    ever_reset: Any
    rules: dict = field(default_factory=dict)     # rule name -> holds
    obj_sev: list = field(default_factory=list)   # each object's matrix severity
    eligible: list = field(default_factory=list)
    reset_accepted: Any = False
    restart: Any = False
    fresh: Any = True
    fallthrough: Any = False  # the table model only: no transition row held (the kernel's E2 fallback)


# --- objects: layers, zones, exceptions (T1, T3, V1, H1-H3) ------------------------------------------------------

def meets(ops, o: Obj, m: int):
    """Machine layer m meets some layer of the object; a merge counts as object-area overlap (T3)."""
    hits = [hit for (mm, _), hit in o.ov.items() if mm == m]
    if m == 0:
        hits.append(o.merged)
    return ops.Or(*hits)


def layers_met(ops, o: Obj, n_machine: int) -> list:
    return [meets(ops, o, m) for m in range(n_machine)]


def matrix_severity(ops, o: Obj, matrix_at, n_machine: int, n_object: int):
    """T1: the worst matrix cell over the layer pairs that meet; T3: a merge meets object x object."""
    terms = [ops.If(o.ov[(m, k)], matrix_at(m, k), SAFE) for m in range(n_machine) for k in range(n_object)]
    terms.append(ops.If(o.merged, matrix_at(0, 0), SAFE))
    return ops.Max(SAFE, *terms)


def same_or_nearer(ops, p_meets: list, o_meets: list):
    """p is in the same zone as o or a nearer one: p meets some layer m that o meets or lies inside of.

    Stated without zone numbers, over the lists of machine layers each object meets: there is a layer m that p
    meets while o meets no layer inside m; or neither meets any layer (both are in the zone beyond the zones).
    """
    cases = [ops.And(p_meets[m], ops.Not(ops.Or(*o_meets[:m]))) for m in range(len(o_meets))]
    cases.append(ops.And(ops.Not(ops.Or(*p_meets)), ops.Not(ops.Or(*o_meets))))
    return ops.Or(*cases)


def declaration_holds(ops, pt: Point):
    """H3: 'people excluded' counts only while no human evidence exists and every count source is fresh and 0."""
    return ops.And(pt.decl, pt.cfz, ops.Not(ops.Or(*[o.human for o in pt.objects])))


def eligible(ops, pt: Point, o: Obj, faults=frozenset()):
    """H1-H3: a candidate that is no human, no merge, not unobserved space, and covered or declared.

    ``faults`` names deliberately broken variants, used only by the negative controls of the proofs.
    """
    human_ok = True if "exempt_human" in faults else ops.Not(o.human)
    merge_ok = True if "exempt_merged" in faults else ops.Not(o.merged)
    unobs_ok = True if "exempt_unobserved" in faults else ops.Not(o.unobserved)
    covered = True if "no_detector_needed" in faults else ops.Or(o.det, declaration_holds(ops, pt))
    if "declaration_ignores_counts" in faults:
        covered = ops.Or(o.det, pt.decl)
    candidate = True if "no_candidate_needed" in faults else o.candidate
    return ops.And(candidate, human_ok, merge_ok, unobs_ok, covered)


def exemptions(ops, pt: Point, faults=frozenset()):
    elig = [eligible(ops, pt, o, faults) for o in pt.objects]
    met = [layers_met(ops, o, pt.n_machine) for o in pt.objects]
    exempt = []
    for i, o in enumerate(pt.objects):
        cancels = []
        for j, p in enumerate(pt.objects):
            if j == i:
                continue
            zone_cancel = False if "ignore_zone_order" in faults else same_or_nearer(ops, met[j], met[i])
            near_cancel = False if "ignore_near" in faults else o.near[j]
            cancels.append(ops.And(ops.Not(elig[j]), ops.Or(zone_cancel, near_cancel)))
        exempt.append(ops.And(elig[i], ops.Not(ops.Or(*cancels))))
    return elig, exempt


def persons_seen(ops, pt: Point, exempt):
    """F2: a lower bound of the people seen (most non-exempt human/unclassified detections from any one source)."""
    n = len(pt.objects)
    per_source = [ops.Sum([ops.If(ops.And(o.src == s, o.counts, ops.Not(o.unobserved), ops.Not(exempt[i])), 1, 0)
                           for i, o in enumerate(pt.objects)]) for s in range(n)]
    return ops.Max(0, *per_source)


# --- one decision --------------------------------------------------------------------------------------------

def spec_step(ops, pt: Point, matrix: SpecMatrix, count_severity: int = WARN, faults=frozenset()) -> Outcome:
    """DESIGN §3 "Demand and restart", as formulas."""
    elig, exempt = exemptions(ops, pt, faults)
    sev = [matrix_severity(ops, o, matrix.at, pt.n_machine, pt.n_object) for o in pt.objects]
    objects_demand = ops.Max(SAFE, *[ops.If(exempt[i], SAFE, sev[i]) for i in range(len(pt.objects))])

    gap = ops.And(pt.has_last, pt.now - pt.last > pt.max_cycle)                       # W1
    count_error = ops.And(pt.has_count, pt.count > persons_seen(ops, pt, exempt))      # F2
    rules = {"clock_fault": pt.clock_fault, "source_lost": pt.lost, "source_stale": pt.stale,
             "cycle_gap": gap, "overspeed": pt.overspeed, "count_error": count_error}
    # M1, C2: INTERLOCK; C2, W1, overspeed: STOP; F2: WARN (configurable up to STOP). F1: the max of all of them.
    demand = ops.Max(objects_demand,
                     ops.If(ops.Or(pt.clock_fault, pt.lost), INTERLOCK, SAFE),
                     ops.If(ops.Or(pt.stale, gap, pt.overspeed), STOP, SAFE),
                     ops.If(count_error, count_severity, SAFE))

    fresh = ops.And(ops.Not(pt.stale), ops.Not(pt.lost))                               # every required source
    # S2: reset is accepted on an edge iff demand <= WARN, every required source fresh, the clock not faulted.
    reset_ok = ops.And(pt.reset_edge, demand <= WARN, fresh, pt.clock_ok)
    # S2: t_c, the first decide of the current unbroken run with demand < STOP, counting this decide.
    in_stop = pt.state == STOP
    tc = ops.If(ops.And(in_stop, pt.has_rs), pt.rs, pt.now)
    restart = ops.And(in_stop, demand < STOP, pt.now - tc >= pt.hold, fresh, pt.has_ev, pt.ev >= tc + pt.hold)

    nxt = ops.If(pt.state == INTERLOCK, ops.If(reset_ok, STOP, INTERLOCK),
                 ops.If(in_stop, ops.If(demand == INTERLOCK, INTERLOCK, ops.If(restart, demand, STOP)),
                        demand))                                   # WARN and SAFE follow the demand directly
    running = ops.And(nxt == STOP, demand < STOP)
    return Outcome(state=nxt, demand=demand, exempt=exempt, has_rs=running, rs=ops.If(running, tc, 0),
                   last=pt.now, ever_reset=ops.Or(pt.ever_reset, ops.And(pt.state == INTERLOCK, nxt == STOP)),
                   rules=rules, obj_sev=sev, eligible=elig, reset_accepted=ops.And(pt.state == INTERLOCK, reset_ok),
                   restart=restart, fresh=fresh)


def energy(state) -> Any:
    """E1 (decision part): energy only in SAFE or WARN."""
    return state <= WARN
