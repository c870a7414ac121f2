"""Symbolic inputs for the z3 model, and the translation of the kernel's concrete inputs into the same form.

The symbolic point has every measurement and every configured threshold as a free z3 variable (ages, TTLs and
loss timeouts per source as integers; distances, tolerance, reach, envelopes and speeds as reals), constrained
only by what the types and the configuration guarantee (``domain``).
"""
from __future__ import annotations

import itertools

import z3

from proofs.spec import INTERLOCK, SAFE, STOP, Obj, Point, Src

_counter = itertools.count()
N_SOURCES = 2   # symbolic sources: enough for "one fresh, one not", two gates, a detector beside a camera
N_CELLS = 2     # symbolic cells a person detector must cover: enough for "covered together, not alone"


def sym_point(n_objects: int, n_machine: int, n_object: int, tag: str = "", n_sources: int = N_SOURCES,
              n_cells: int = N_CELLS) -> tuple[Point, list]:
    """A fully symbolic measured input, limits, machine memory and timing; returns it and its domain."""
    tag = tag or f"p{next(_counter)}"
    B = lambda name: z3.Bool(f"{tag}.{name}")  # noqa: E731
    I = lambda name: z3.Int(f"{tag}.{name}")   # noqa: E731
    R = lambda name: z3.Real(f"{tag}.{name}")  # noqa: E731
    sources = [Src(heard=B(f"s{s}.heard"), age=I(f"s{s}.age"), ttl=I(f"s{s}.ttl"), loss=I(f"s{s}.loss"),
                   required=B(f"s{s}.required"), gate=B(f"s{s}.gate"), count=I(f"s{s}.count"),
                   machine=B(f"s{s}.machine"), speed=R(f"s{s}.speed")) for s in range(n_sources)]
    objects = []
    for i in range(n_objects):
        ov = {(m, k): B(f"o{i}.ov{m}{k}") for m in range(n_machine) for k in range(n_object)}
        dist = tuple((B(f"o{i}.measured{j}"), R(f"o{i}.dist{j}")) if j != i else (True, z3.RealVal(0))
                     for j in range(n_objects))
        objects.append(Obj(
            ov=ov, human=B(f"o{i}.human"), human_from=tuple(B(f"o{i}.hfrom{s}") for s in range(n_sources)),
            unobserved=B(f"o{i}.unobserved"), src=I(f"o{i}.src"), has_own=B(f"o{i}.has_own"),
            gap=R(f"o{i}.gap"), excess=R(f"o{i}.excess"), has_rule=B(f"o{i}.has_rule"), tag_src=I(f"o{i}.tag_src"),
            zone_ok=tuple(B(f"o{i}.zone_ok{m}") for m in range(n_machine)), envelope=R(f"o{i}.envelope"),
            env_limit=R(f"o{i}.env_limit"), has_started=B(f"o{i}.has_started"), started=I(f"o{i}.started"),
            max_dur=I(f"o{i}.max_dur"), expired=B(f"o{i}.expired"),
            needed=tuple(B(f"o{i}.need{c}") for c in range(n_cells)),
            cov=tuple(tuple(B(f"o{i}.cov{s}{c}") for c in range(n_cells)) for s in range(n_sources)),
            dist=dist, counts=B(f"o{i}.counts"), shadow=B(f"o{i}.shadow")))
    pt = Point(n_machine, n_object, objects, sources,
               clock_fault=B("clock_fault"), decl=B("decl"), tol=R("tol"), reach=R("reach"),
               standstill=R("standstill"), machine_height=R("machine_height"), person_height=R("person_height"),
               allowed=R("allowed"), manual=B("manual"),
               now=I("now"), reset_edge=B("reset_edge"), clock_ok=B("clock_ok"), hold=I("hold"),
               max_cycle=I("max_cycle"), state=I("state"), has_rs=B("has_rs"), rs=I("rs"), has_last=B("has_last"),
               last=I("last"), ever_reset=B("ever_reset"), reset_in_run=B("reset_in_run"))
    return pt, domain(pt)


def domain(pt: Point) -> list:
    """What the types and the configuration guarantee (E2: a TTL, hold or max_cycle of 0 or less never loads;
    C2: loss_timeout > TTL, count and machine sources always required)."""
    n = len(pt.sources)
    c = [pt.state >= SAFE, pt.state <= INTERLOCK, pt.hold >= 1, pt.max_cycle >= 1,
         pt.tol >= 0, pt.reach >= 0, pt.standstill >= 0, pt.allowed >= 0]
    for s in pt.sources:
        c += [s.ttl >= 1, s.loss > s.ttl, s.count >= 0, s.speed >= 0,
              z3.Implies(s.gate, s.required), z3.Implies(s.machine, s.required), z3.Not(z3.And(s.gate, s.machine)),
              # t_eff = min(t, now at submit) <= the largest now seen; a now before that is a clock fault (M1)
              z3.Implies(z3.And(s.heard, z3.Not(pt.clock_fault)), s.age >= 0)]
    for o in pt.objects:
        c += [o.src >= -1, o.src < n, o.tag_src >= -1, o.tag_src < n, o.gap >= 0, o.excess >= o.gap,
              o.envelope >= 0, o.env_limit > 0, o.max_dur >= 1]
        c += [d >= 0 for _, d in o.dist]
        c.append(z3.Implies(o.unobserved, z3.Not(o.counts)))   # abstract(): an unobserved region is no detection
        c.append(z3.Implies(o.shadow, o.unobserved))           # abstract(): the machine's shadow is unobserved cells
        c.append(z3.Implies(o.unobserved, z3.Not(o.has_own)))  # abstract(): cells are never measured as "self"
    return c


def memory_invariant(pt: Point):
    """The machine's memory as every reachable state has it (proved inductive in proofs.properties)."""
    return z3.And(z3.Implies(pt.has_rs, z3.And(pt.state == STOP, pt.has_last, pt.rs <= pt.last)),
                  z3.Implies(pt.reset_in_run, pt.has_rs),
                  z3.Implies(pt.state != INTERLOCK, pt.ever_reset))


def clock_obligation(pt: Point):
    """M1, the arbiter's part: a decide whose now is before the previous one carries clock_fault."""
    return z3.Implies(z3.And(pt.has_last, pt.now < pt.last), pt.clock_fault)


# --- concrete kernel inputs -> Point ----------------------------------------------------------------------------

def point_of(machine, facts, timing, limits, n_machine: int, n_object: int, manual: bool = True) -> Point:
    """The kernel's measured facts, limits, timing and memory as a spec point (the drift check compares them)."""
    idents = [s.ident for s in facts.sources]
    sources = []
    for s in facts.sources:
        lim = limits.source(s.ident)
        sources.append(Src(heard=s.age_ns is not None, age=s.age_ns or 0, ttl=lim.ttl_ns if lim else 0,
                           loss=lim.loss_timeout_ns if lim else 0, required=s.required, gate=s.role == "gate",
                           count=s.count or 0, machine=s.role == "machine", speed=s.speed_mps or 0.0))
    objects = []
    for o in facts.objects:
        rule = limits.exception(o.tag)
        started = timing.started_at(o.tag) if rule else None
        cells = sorted({b for m in [o.needed_cells] + [c for _, c in o.covered_by] for b in _bits(m)})
        cov = tuple(tuple(any(src == sid and (mask >> b) & 1 for src, mask in o.covered_by) for b in cells)
                    for sid in idents)
        dist = tuple((o.distance_to(p.ident) is not None, o.distance_to(p.ident) or 0.0) for p in facts.objects)
        objects.append(Obj(
            ov={(m, k): (m, k) in o.overlaps for m in range(n_machine) for k in range(n_object)},
            human=o.human, human_from=tuple(sid in o.human_from for sid in idents), unobserved=o.unobserved,
            src=idents.index(o.source) if o.source in idents else -1,
            has_own=o.own_gap_m is not None, gap=o.own_gap_m or 0.0, excess=o.own_excess_m,
            has_rule=rule is not None, tag_src=idents.index(o.tag_source) if o.tag_source in idents else -1,
            zone_ok=tuple(rule is not None and m in rule.zones for m in range(n_machine)), envelope=o.envelope_m,
            env_limit=rule.envelope_radius_m if rule else 0.0, has_started=started is not None,
            started=started or 0, max_dur=rule.max_duration_ns if rule else 1,
            expired=o.tag in timing.expired_tags, needed=tuple((o.needed_cells >> b) & 1 == 1 for b in cells),
            cov=cov, dist=dist, counts=o.counts_as_person, shadow=o.machine_shadow))
    return Point(n_machine, n_object, objects, sources,
                 clock_fault=facts.clock_fault, decl=facts.people_excluded_declared, tol=limits.self_tolerance_m,
                 reach=limits.reach_m, standstill=limits.standstill_tolerance_mps,
                 machine_height=limits.machine_height_m, person_height=limits.min_person_height_m,
                 allowed=timing.allowed_speed_mps,
                 manual=manual, now=timing.now, reset_edge=timing.reset_edge, clock_ok=timing.reset_clock_ok,
                 hold=timing.hold_ns, max_cycle=timing.max_cycle_ns, state=machine.state,
                 has_rs=machine.run_start is not None, rs=machine.run_start or 0,
                 has_last=machine.last_decide is not None, last=machine.last_decide or 0,
                 ever_reset=machine.ever_reset, reset_in_run=machine.reset_in_run)


def _bits(mask: int):
    index = 0
    while mask:
        if mask & 1:
            yield index
        mask >>= 1
        index += 1
