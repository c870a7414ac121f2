"""A reference state machine built with the ``transitions`` library from the kernel's declarative tables.

The machine's states are the four severities; its ``decide`` trigger has one transition per row of
``kernel.tables.TRANSITIONS`` (a "follow the demand" row becomes one transition per possible demand), added in
table order, so that ``transitions`` tries them in order and takes the first whose conditions hold: the same
reading the kernel gives its table. Everything the conditions need is computed here, not by ``kernel.step``: the
demand from the spec's object rules and the ``RULES`` lines, the guards and the restart memory t_c from DESIGN §3.
The differential test drives it and ``kernel.step`` with the same random sequences and compares them step by step.
"""
from __future__ import annotations

from transitions import Machine

from kernel.severity import Severity
from kernel.tables import FOLLOW_DEMAND, Tables
from proofs import spec
from proofs.ops import PY
from proofs.symbolic import point_of

STATES = [s.name for s in Severity]


class Reference:
    def __init__(self, tables: Tables, limits=None, machine_cls=Machine, **machine_kwargs):
        from kernel.facts import Limits
        self.tables = tables
        self.limits = limits or Limits()
        self.tc = None              # t_c of the current clear run while in STOP
        self.recorded = False       # S3: a reset edge accepted at or after t_c
        self.last = None
        self.inputs = None
        self.point = None
        self.demand = Severity.INTERLOCK
        transitions = []
        for row in tables.transitions:
            dests = STATES if row.target == FOLLOW_DEMAND else [Severity(row.target).name]
            for dest in dests:
                conditions = [f"guard_{row.guard}"]
                if row.target == FOLLOW_DEMAND:
                    conditions.append(f"demand_is_{dest}")
                transitions.append({"trigger": "decide", "source": Severity(row.source).name, "dest": dest,
                                    "conditions": conditions})
        self.machine = machine_cls(model=self, states=STATES, transitions=transitions, initial="INTERLOCK",
                                   auto_transitions=False, **machine_kwargs)

    # --- the demand, independently of kernel.step --------------------------------------------------------------
    def _demand(self, facts, timing) -> Severity:
        m = self.tables.matrix
        sm = spec.SpecMatrix(len(m.rows), len(m.rows[0]), tuple(tuple(int(v) for v in r) for r in m.rows))
        pt = point_of(_memory(self), facts, timing, self.limits, sm.n_machine, sm.n_object)
        self.point = pt
        jd = spec.judge(PY, pt)
        demand = max([0] + [spec.matrix_severity(PY, o, j, sm.at, sm.n_machine, sm.n_object)
                            for o, j, e in zip(pt.objects, jd.judged, jd.exempt) if not e])
        holds = spec.global_rules(PY, pt, jd)
        gap = self.last is not None and timing.now - self.last > timing.max_cycle_ns
        holds["cycle_gap"] = gap
        for rule in self.tables.rules:
            if holds.get(rule.condition):
                demand = max(demand, int(rule.severity))
        return Severity(demand)

    def _fresh(self) -> bool:
        return spec.all_required_fresh(PY, self.point)

    def _current_tc(self):
        _, timing = self.inputs
        if self.state == "STOP" and self.demand < Severity.STOP:
            return self.tc if self.tc is not None else timing.now
        return None

    # --- guards -------------------------------------------------------------------------------------------------
    def guard_demand_interlock(self):
        return self.demand == Severity.INTERLOCK

    def guard_demand_stop(self):
        return self.demand >= Severity.STOP

    def guard_reset_accepted(self):
        _, timing = self.inputs
        return timing.reset_edge and self.demand <= Severity.WARN and self._fresh() and timing.reset_clock_ok

    def guard_restart_ok(self):
        _, timing = self.inputs
        tc = self._current_tc()
        return (tc is not None and timing.now - tc >= timing.hold_ns
                and spec.evidence_after(PY, self.point, tc + timing.hold_ns))

    def guard_restart_and_reset(self):
        """S3: the restart rule and a reset edge accepted at or after t_c (this decide's included)."""
        return self.guard_restart_ok() and ((self.recorded and self.tc is not None) or self.guard_reset_accepted())

    def guard_otherwise(self):
        return True

    # --- one decision -------------------------------------------------------------------------------------------
    def step(self, facts, timing) -> Severity:
        self.inputs = (facts, timing)
        self.demand = self._demand(facts, timing)
        before = self.state
        tc = self._current_tc() if before == "STOP" else (timing.now if self.demand < Severity.STOP else None)
        reset = self.guard_reset_accepted()
        for state in STATES:   # transitions reads conditions as methods; the demand ones are made here
            setattr(self, f"demand_is_{state}", (lambda s=state: self.demand == Severity[s]))
        self.decide()
        running = self.state == "STOP" and self.demand < Severity.STOP
        self.recorded = running and ((before == "STOP" and self.tc is not None and self.recorded) or reset)
        self.tc = tc if running else None
        self.last = timing.now
        return Severity[self.state]


def _memory(ref: Reference):
    from kernel.facts import MachineState
    return MachineState(int(Severity[ref.state]), ref.tc, ref.last, True, ref.recorded)


def mermaid(tables: Tables) -> str:
    """The state diagram of the tables, drawn by transitions' GraphMachine with the mermaid engine."""
    from transitions.extensions import GraphMachine
    ref = Reference(tables, machine_cls=GraphMachine, graph_engine="mermaid", show_conditions=True,
                    title="safeconfirm states")
    return ref.get_graph().draw(None)
