"""Symbolic inputs for the z3 model, and the translation of the kernel's concrete inputs into the same form."""
from __future__ import annotations

import itertools

import z3

from proofs.spec import INTERLOCK, SAFE, STOP, Obj, Point

_counter = itertools.count()


def sym_point(n_objects: int, n_machine: int, n_object: int, tag: str = "") -> tuple[Point, list]:
    """A fully symbolic abstract input, machine memory and timing; returns it and its domain constraints."""
    tag = tag or f"p{next(_counter)}"
    B = lambda name: z3.Bool(f"{tag}.{name}")  # noqa: E731
    I = lambda name: z3.Int(f"{tag}.{name}")   # noqa: E731
    objects = []
    for i in range(n_objects):
        ov = {(m, k): B(f"o{i}.ov{m}{k}") for m in range(n_machine) for k in range(n_object)}
        near = tuple(B(f"o{i}.near{j}") if j != i else False for j in range(n_objects))
        objects.append(Obj(ov=ov, merged=B(f"o{i}.merged"), human=B(f"o{i}.human"),
                           unobserved=B(f"o{i}.unobserved"), candidate=B(f"o{i}.candidate"), det=B(f"o{i}.det"),
                           near=near, src=I(f"o{i}.src"), counts=B(f"o{i}.counts")))
    pt = Point(n_machine, n_object, objects,
               clock_fault=B("clock_fault"), lost=B("lost"), stale=B("stale"), overspeed=B("overspeed"),
               has_count=B("has_count"), count=I("count"), cfz=B("cfz"), decl=B("decl"),
               now=I("now"), reset_edge=B("reset_edge"), clock_ok=B("clock_ok"), has_ev=B("has_ev"), ev=I("ev"),
               hold=I("hold"), max_cycle=I("max_cycle"),
               state=I("state"), has_rs=B("has_rs"), rs=I("rs"), has_last=B("has_last"), last=I("last"),
               ever_reset=B("ever_reset"))
    return pt, domain(pt)


def domain(pt: Point) -> list:
    """What the types and the configuration guarantee (E2: a hold or max_cycle of 0 or less never loads)."""
    n = len(pt.objects)
    c = [pt.state >= SAFE, pt.state <= INTERLOCK, pt.count >= 0, pt.hold >= 1, pt.max_cycle >= 1,
         z3.Implies(pt.has_ev, pt.ev <= pt.now),                   # t_eff = min(t, now at submit) <= now
         z3.Implies(pt.cfz, z3.And(pt.has_count, pt.count == 0))]  # "every count source fresh and zero"
    for o in pt.objects:
        c += [o.src >= 0, o.src < max(n, 1)]
        c.append(z3.Implies(o.unobserved, z3.Not(o.counts)))   # abstract(): an unobserved region is no detection
    return c


def memory_invariant(pt: Point):
    """The machine's memory as every reachable state has it (proved inductive in proofs.machine)."""
    return z3.And(z3.Implies(pt.has_rs, z3.And(pt.state == STOP, pt.has_last, pt.rs <= pt.last)),
                  z3.Implies(pt.state != INTERLOCK, pt.ever_reset))


def clock_obligation(pt: Point):
    """M1, the arbiter's part: a decide whose now is before the previous one carries clock_fault."""
    return z3.Implies(z3.And(pt.has_last, pt.now < pt.last), pt.clock_fault)


# --- concrete kernel inputs -> Point ----------------------------------------------------------------------------

def point_of(machine, facts, timing, n_machine: int, n_object: int) -> Point:
    sources = sorted({o.source for o in facts.objects})
    idents = [o.ident for o in facts.objects]
    objects = []
    for o in facts.objects:
        ov = {(m, k): (m, k) in o.overlaps for m in range(n_machine) for k in range(n_object)}
        objects.append(Obj(ov=ov, merged=o.merged, human=o.human, unobserved=o.unobserved, candidate=o.candidate,
                           det=o.detector_covers, near=tuple(j in o.near for j in idents),
                           src=sources.index(o.source), counts=o.counts_as_person))
    return Point(n_machine, n_object, objects,
                 clock_fault=facts.clock_fault, lost=bool(facts.lost_sources), stale=bool(facts.stale_sources),
                 overspeed=facts.overspeed, has_count=facts.people_count is not None,
                 count=facts.people_count or 0, cfz=facts.counts_fresh_zero, decl=facts.people_excluded_declared,
                 now=timing.now, reset_edge=timing.reset_edge, clock_ok=timing.reset_clock_ok,
                 has_ev=timing.evidence_since is not None, ev=timing.evidence_since or 0, hold=timing.hold_ns,
                 max_cycle=timing.max_cycle_ns, state=machine.state, has_rs=machine.run_start is not None,
                 rs=machine.run_start or 0, has_last=machine.last_decide is not None,
                 last=machine.last_decide or 0, ever_reset=machine.ever_reset)
