"""The kernel's decision tables, as loaded at run time, translated into the formula language of ``proofs.ops``.

``table_step`` reads the *data* of a ``kernel.tables.Tables`` (the matrix rows, the rule lines, the transition
rows) and gives each entry its meaning: a matrix cell is the severity of that layer pair, a rule line demands its
severity while its named condition holds, transition rows are tried in order and the first whose guard holds gives
the next state. The named conditions and guards are given their meaning here from DESIGN §3. What is not a table
(which objects are exempt) is taken from the spec, because there is no table entry to translate.

z3 proves ``table_step == spec_step`` for all inputs (the binding); the property proofs are stated over
``table_step`` so that changing any table entry changes what is proved.
"""
from __future__ import annotations

from proofs import spec
from proofs.spec import INTERLOCK, SAFE, STOP, WARN, Outcome, Point

FOLLOW = "demand"


def conditions(ops, pt: Point, jd, faults=frozenset()):
    """The named conditions of the rule lines, with the meaning DESIGN §3 gives them (``proofs.spec``)."""
    return spec.global_rules(ops, pt, jd, faults)


def guard_meaning(ops, name: str, pt: Point, demand, fresh, tc, has_tc, faults=frozenset()):
    reset = ops.And(pt.reset_edge, demand <= WARN, fresh, pt.clock_ok)
    restart = ops.And(pt.state == STOP, has_tc, pt.now - tc >= pt.hold, spec.evidence_after(ops, pt, tc + pt.hold,
                                                                                           faults))
    if name == "demand_interlock":
        return demand == INTERLOCK
    if name == "demand_stop":
        return demand >= STOP
    if name == "reset_accepted":
        return reset
    if name == "restart_ok":
        return restart
    if name == "restart_and_reset":   # S3: and a reset edge accepted at or after t_c (this decide's included)
        return ops.And(restart, ops.Or(ops.And(pt.state == STOP, pt.has_rs, pt.reset_in_run), reset))
    if name == "otherwise":
        return True
    return False  # an unknown guard never holds (the kernel's validator refuses it)


def table_step(ops, pt: Point, tables, faults=frozenset(), jd=None) -> Outcome:
    rows = tables.matrix.rows
    n_m, n_o = len(rows), len(rows[0])

    def at(m, o):
        return int(rows[m][o])

    jd = jd or spec.judge(ops, pt, faults)
    sev = [spec.matrix_severity(ops, o, j, at, n_m, n_o) for o, j in zip(pt.objects, jd.judged)]
    demand = ops.Max(SAFE, *[ops.If(jd.exempt[i], SAFE, sev[i]) for i in range(len(pt.objects))])
    conds = conditions(ops, pt, jd, faults)
    for rule in tables.rules:
        demand = ops.Max(demand, ops.If(conds.get(rule.condition, False), int(rule.severity), SAFE))

    fresh = spec.all_required_fresh(ops, pt, faults)
    # t_c: the run memory of the state machine (S2); carried only in STOP, started by a clear decide in STOP or
    # by the decide that leaves INTERLOCK.
    clear_latched = ops.And(demand < STOP, ops.Or(pt.state == STOP, pt.state == INTERLOCK))
    tc = ops.If(pt.has_rs, pt.rs, pt.now)

    def chain(state):
        state_rows = [t for t in tables.transitions if int(t.source) == state]
        result = INTERLOCK  # no row holds: the kernel falls back to INTERLOCK (E2)
        guards = []
        for t in reversed(state_rows):
            target = demand if t.target == FOLLOW else int(t.target)
            g = guard_meaning(ops, t.guard, pt, demand, fresh, tc, clear_latched, faults)
            guards.append(g)
            result = ops.If(g, target, result)
        return result, ops.Not(ops.Or(*guards))

    (n_i, f_i), (n_p, f_p), (n_w, f_w), (n_s, f_s) = (chain(s) for s in (INTERLOCK, STOP, WARN, SAFE))
    nxt = ops.If(pt.state == INTERLOCK, n_i, ops.If(pt.state == STOP, n_p, ops.If(pt.state == WARN, n_w, n_s)))
    fallthrough = ops.If(pt.state == INTERLOCK, f_i, ops.If(pt.state == STOP, f_p, ops.If(pt.state == WARN, f_w, f_s)))
    running = ops.And(clear_latched, nxt == STOP)
    reset = guard_meaning(ops, "reset_accepted", pt, demand, fresh, tc, clear_latched, faults)
    in_run = ops.Or(ops.And(pt.state == STOP, pt.has_rs, pt.reset_in_run), reset)
    rules_hold = {r.condition: conds.get(r.condition, False) for r in tables.rules}
    return Outcome(state=nxt, demand=demand, exempt=jd.exempt, has_rs=running, rs=ops.If(running, tc, 0),
                   last=pt.now, ever_reset=ops.Or(pt.ever_reset, ops.And(pt.state == INTERLOCK, nxt == STOP)),
                   reset_in_run=ops.And(running, in_run),
                   rules=rules_hold, obj_sev=sev, eligible=jd.eligible, present=[j.present for j in jd.judged],
                   merged=[j.merged for j in jd.judged], human=[j.human for j in jd.judged],
                   candidate=[j.candidate for j in jd.judged],
                   reset_accepted=ops.And(pt.state == INTERLOCK, nxt == STOP),
                   restart=guard_meaning(ops, "restart_ok", pt, demand, fresh, tc, clear_latched, faults),
                   fresh=fresh, fallthrough=fallthrough)
