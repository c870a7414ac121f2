"""S1 on the running code: an arbiter starts latched in INTERLOCK, without energy, until a reset.

``S1.starts_latched`` and the ``SM.*`` induction start from the memory DESIGN describes (INTERLOCK, no t_c, no
decide yet, never reset). This check ties that start to the code: for every bundled cell configuration
(``workcell/cells/*.toml``, in both restart modes) it builds a real ``kernel.Arbiter``, takes the memory that
arbiter's first decide steps from and the decision tables it loaded, and proves with z3, for every abstract input
(symbolic ages, TTLs, loss timeouts, times, objects and sources):

1. the code's start memory is the model's start (``properties.init``), so the induction of ``SM.*`` begins where
   the arbiter begins;
2. from that memory, over the arbiter's own tables, every decide without a reset edge stays INTERLOCK and grants no
   energy (the property is non-vacuous: its premise is satisfiable);
3. the arbiter itself, asked to decide before any claim or reset, answers INTERLOCK without energy, naming every
   required source lost and no internal error (a kernel that fails on a cell with nothing heard yet would give
   INTERLOCK too, for the wrong reason); and the same after one object from every object source, the other
   sources never heard.

Negative controls: a start memory in STOP, and tables whose INTERLOCK row follows the demand, must each give a
counterexample.
"""
from __future__ import annotations

import glob
import os
import time

import z3

HERE = os.path.dirname(os.path.abspath(__file__))
CELLS = os.path.join(os.path.dirname(HERE), "workcell", "cells")
NAME = "S1.arbiter_starts_latched"


def cell_configs():
    """(label, CellConfig) of every bundled cell, and of each again in the other restart mode where it allows it."""
    from kernel.config import CellConfig
    from proofs.traces import AUTOMATIC
    out = []
    for path in sorted(glob.glob(os.path.join(CELLS, "*.toml"))):
        with open(path, encoding="utf-8") as f:
            text = f.read()
        label = os.path.basename(path)
        out.append((label, CellConfig.from_toml(text)))
        if "[restart]" not in text:
            out.append((label + " (automatic)", CellConfig.from_toml(text + AUTOMATIC)))
    return out


def _spec_matrix(cfg):
    from proofs import spec
    return spec.spec_matrix(cfg.profile, tuple(z.kind for z in cfg.zones) if cfg.profile == "zones" else ())


def pinned(pt, machine) -> list:
    """z3 constraints fixing the symbolic current memory to the arbiter's concrete one."""
    c = [pt.state == int(machine.state), pt.ever_reset == bool(machine.ever_reset),
         pt.reset_in_run == bool(machine.reset_in_run),
         pt.has_rs == (machine.run_start is not None), pt.has_last == (machine.last_decide is not None)]
    if machine.run_start is not None:
        c.append(pt.rs == machine.run_start)
    if machine.last_decide is not None:
        c.append(pt.last == machine.last_decide)
    return c


def prove_start(machine, tables, sm) -> str | None:
    """None when proved; otherwise what failed (a counterexample, vacuity, or the start not being the model's)."""
    from proofs import properties as P
    from proofs import spec
    from kernel.severity import Severity
    c = P.step_ctx(tables, sm, 1, mode=tables.restart_mode)
    pin = pinned(c.pt, machine)
    mem = P.Mem(c.pt.state, c.pt.has_rs, c.pt.rs, c.pt.has_last, c.pt.last, c.pt.ever_reset, c.pt.reset_in_run,
                z3.BoolVal(False), z3.IntVal(0), z3.BoolVal(False), z3.BoolVal(False))
    s = P._solver(pin)
    s.add(z3.Not(P.init(mem)))
    if s.check() != z3.unsat:
        return "the arbiter's start memory is not the model's start (INTERLOCK, no t_c, no decide, never reset)"
    premise = z3.And(*pin, z3.Not(c.pt.reset_edge))
    s = P._solver(c.assumptions)
    s.add(premise)
    if s.check() != z3.sat:
        return "vacuous: no input satisfies the premise"
    s = P._solver(c.assumptions)
    s.add(premise, z3.Not(z3.And(c.k.state == int(Severity.INTERLOCK), z3.Not(spec.energy(c.k.state)))))
    r = s.check()
    if r == z3.unsat:
        return None
    return f"counterexample: {str(s.model())[:600]}" if r == z3.sat else f"solver: {r}"


def first_decision_latched(cfg) -> str | None:
    """The arbiter's first decide, before any claim: INTERLOCK without energy, for the reasons DESIGN gives (C2:
    every required source lost, never heard; S1: the start-up latch) and not because the kernel failed on a cell
    with nothing heard yet (E2: an internal error is INTERLOCK too, but it must not be how a valid start is
    decided)."""
    from kernel import Arbiter
    from kernel.severity import Reason, Severity
    d = Arbiter(cfg).decide(0)
    if d.state != Severity.INTERLOCK or d.energy:
        return f"a new arbiter's first decide gives {d.state.name} with energy={d.energy}"
    lost = {name for r in d.reasons if r.reason == Reason.SOURCE_LOST for name in r.subject.split(",")}
    required = {s.id for s in cfg.sources if s.required}
    if any(r.reason == Reason.INTERNAL_ERROR for r in d.reasons) or lost != required:
        return (f"a new arbiter's first decide gives {[(r.reason.name, r.subject) for r in d.reasons]}: not every "
                f"required source lost ({sorted(required)}), or an internal error")
    return heard_only_from_object_sources(cfg)


def heard_only_from_object_sources(cfg) -> str | None:
    """The same start, after one claim with one object from every object source (the machine, the counts and
    the tags never heard): still INTERLOCK without energy, every source not heard lost, no internal error."""
    from kernel import Arbiter, wire
    from kernel.severity import Reason, Severity
    from models.grid import format_mask
    arbiter, now = Arbiter(cfg), 1_000_000_000
    grid, heard = cfg.grid, set()
    x, y = (grid.xmin + grid.xmax) / 2, (grid.ymin + grid.ymax) / 2
    for source in cfg.sources:
        if source.kind == "objects":
            raw = wire.objects_claim(source.id, 0, 1, now - 1_000_000, format_mask(grid.full_mask),
                                     [wire.object_entry("o", [[x, y]], "unknown", radius=0.2)])
            if not arbiter.submit(wire.seal(raw, source.integrity, source.key), now).accepted:
                return f"the objects claim of {source.id} was refused"
            heard.add(source.id)
    d = arbiter.decide(now)
    lost = {name for r in d.reasons if r.reason == Reason.SOURCE_LOST for name in r.subject.split(",")}
    required = {s.id for s in cfg.sources if s.required} - heard
    if d.state != Severity.INTERLOCK or d.energy or lost != required or \
            any(r.reason == Reason.INTERNAL_ERROR for r in d.reasons):
        return (f"heard only from {sorted(heard)}: {d.state.name}, energy={d.energy}, "
                f"{[(r.reason.name, r.subject) for r in d.reasons]} (lost must be {sorted(required)})")
    return None


def negative_controls(machine, tables, sm) -> list[tuple[str, bool]]:
    """(label, caught): each broken variant must make ``prove_start`` fail."""
    import dataclasses
    from kernel.severity import Severity
    from proofs.properties import FOLLOW_DEMAND, set_transition
    in_stop = dataclasses.replace(machine, state=int(Severity.STOP))
    broken = set_transition(Severity.INTERLOCK, "otherwise", target=FOLLOW_DEMAND)(tables)
    return [("start memory in STOP", prove_start(in_stop, tables, sm) is not None),
            ("INTERLOCK --otherwise--> demand", prove_start(machine, broken, sm) is not None)]


def check() -> dict:
    from kernel import Arbiter
    t0 = time.perf_counter()
    problems, cells = [], 0
    for label, cfg in cell_configs():
        arbiter = Arbiter(cfg)
        machine, tables, sm = arbiter._machine, arbiter.tables, _spec_matrix(cfg)   # what the first decide uses
        for what in (prove_start(machine, tables, sm), first_decision_latched(cfg)):
            if what:
                problems.append(f"{label}: {what}")
        if cells == 0:
            problems += [f"{label}: negative control not caught: {name}"
                         for name, caught in negative_controls(machine, tables, sm) if not caught]
        cells += 1
    return {"name": NAME, "status": "failed" if problems or not cells else "proved",
            "seconds": time.perf_counter() - t0, "reqs": ("S1", "E1"), "reach": "code",
            "detail": f"{cells} bundled cells: a new Arbiter's memory and loaded tables give INTERLOCK, no energy, "
                      f"until a reset edge, for all inputs  (S1)",
            "failure": "\n".join(problems) or ("" if cells else "no bundled cell configuration found")}


if __name__ == "__main__":
    r = check()
    print(r["status"], r["name"], f"{r['seconds']:.1f}s", r["detail"], r["failure"])
