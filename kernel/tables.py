"""The declarative tables that ``kernel.step`` interprets (DESIGN §3-4; T1, S2, C2, M1, W1, F2).

Three tables, all plain data so that the proofs can read them as loaded, and a test can change any entry:

* ``Matrix``: severity of an overlap, indexed by (machine layer, object layer), innermost layer first (T1).
* ``RULES``: one line per global rule: the named condition, the severity it demands, the reason it gives.
* ``TRANSITIONS``: per state, guarded rows tried in order; the first whose guard holds gives the next state.

``validate_tables`` checks them when they are built (monotone and complete, no trap or unreachable state), so a bad
table refuses to start instead of misbehaving (E2).
"""
from __future__ import annotations

from dataclasses import dataclass
from typing import Sequence

from kernel.severity import Reason, Severity

S, W, P, I = Severity.SAFE, Severity.WARN, Severity.STOP, Severity.INTERLOCK

# --- T1: the two profiles' default matrices ------------------------------------------------------------------
# Seed 000 Table 1 (blockade): machine layers (object, stop, warning) x object layers (object, stop, warning):
# every overlap is a stop except warning x warning, which slows.
BLOCKADE_LAYERS = ("object", "stop", "warning")
BLOCKADE_MATRIX = ((P, P, P),
                   (P, P, P),
                   (P, P, W))
# Seed 001 Algorithms 1-2 (zones): the robot's zones x the object's bare body.
ZONE_KIND_SEVERITY = {"interlock": I, "danger": P, "warning": W}
ZONES_OBJECT_LAYERS = ("body",)


@dataclass(frozen=True)
class Matrix:
    machine_layers: tuple[str, ...]
    object_layers: tuple[str, ...]
    rows: tuple[tuple[Severity, ...], ...]

    def severity(self, machine_layer: int, object_layer: int) -> Severity:
        return self.rows[machine_layer][object_layer]


def default_matrix(profile: str, zone_kinds: Sequence[str] = ()) -> Matrix:
    if profile == "blockade":
        return Matrix(BLOCKADE_LAYERS, BLOCKADE_LAYERS, BLOCKADE_MATRIX)
    if profile == "zones":
        rows = tuple((ZONE_KIND_SEVERITY[kind],) for kind in zone_kinds)
        return Matrix(tuple(zone_kinds), ZONES_OBJECT_LAYERS, rows)
    raise ValueError(f"unknown profile {profile!r}")


def matrix_problems(matrix: Matrix, default: Matrix) -> list[str]:
    """T1: a configured matrix may only be stricter than its profile's default, and must be monotone."""
    problems = []
    if len(matrix.rows) != len(default.rows) or any(len(r) != len(d) for r, d in zip(matrix.rows, default.rows)):
        return [f"matrix must be {len(default.rows)} x {len(default.rows[0])}"]
    for m, row in enumerate(matrix.rows):
        for o, value in enumerate(row):
            where = f"[{matrix.machine_layers[m]}][{matrix.object_layers[o]}]"
            if value < default.rows[m][o]:
                problems.append(f"{where} = {value.name} is less strict than the profile's {default.rows[m][o].name}")
            if m > 0 and matrix.rows[m - 1][o] < value:
                problems.append(f"{where} is more severe than the inner layer above it (not monotone)")
            if o > 0 and row[o - 1] < value:
                problems.append(f"{where} is more severe than the inner object layer beside it (not monotone)")
    return problems


# --- global rules: one declarative line each -----------------------------------------------------------------
@dataclass(frozen=True)
class Rule:
    condition: str          # a predicate name evaluated by kernel.step
    severity: Severity      # what it demands while the condition holds
    reason: Reason
    requirement: str


RULES: tuple[Rule, ...] = (
    Rule("clock_fault", I, Reason.CLOCK_BACKWARDS, "M1"),
    Rule("source_lost", I, Reason.SOURCE_LOST, "C2"),
    Rule("source_stale", P, Reason.SOURCE_STALE, "C2"),
    Rule("cycle_gap", P, Reason.CYCLE_GAP, "W1"),
    Rule("overspeed", P, Reason.OVERSPEED, "T2"),
    Rule("count_error", W, Reason.PEOPLE_COUNT_ERROR, "F2"),  # severity configurable up to STOP
)
RULE_FLOOR = {"clock_fault": I, "source_lost": I, "source_stale": P, "cycle_gap": P, "overspeed": P,
              "count_error": W}


# --- the state machine ---------------------------------------------------------------------------------------
FOLLOW_DEMAND = "demand"  # a transition target meaning "the demanded state" (only SAFE or WARN can reach it)
# restart_ok: the restart rule (S2); restart_and_reset: the restart rule and a reset edge accepted at or after t_c
# (S3, manual restart mode).
GUARDS = ("demand_interlock", "demand_stop", "reset_accepted", "restart_ok", "restart_and_reset", "otherwise")
RESTART_MODES = ("manual", "automatic")


@dataclass(frozen=True)
class Transition:
    source: Severity
    guard: str
    target: object          # a Severity, or FOLLOW_DEMAND
    requirement: str


TRANSITIONS: tuple[Transition, ...] = (
    Transition(I, "demand_interlock", I, "S2"),
    Transition(I, "reset_accepted", P, "S2"),     # a reset never grants energy by itself
    Transition(I, "otherwise", I, "S2"),          # latched: clear condition "never"
    Transition(P, "demand_interlock", I, "C2"),
    Transition(P, "demand_stop", P, "S2"),
    Transition(P, "restart_and_reset", FOLLOW_DEMAND, "S3"),   # manual restart mode, the default (S3)
    Transition(P, "otherwise", P, "S2"),
    Transition(W, "demand_interlock", I, "C2"),
    Transition(W, "demand_stop", P, "E1"),
    Transition(W, "otherwise", FOLLOW_DEMAND, "S1"),
    Transition(S, "demand_interlock", I, "C2"),
    Transition(S, "demand_stop", P, "E1"),
    Transition(S, "otherwise", FOLLOW_DEMAND, "S1"),
)




def restart_transitions(mode: str, transitions: Sequence[Transition] = TRANSITIONS) -> tuple[Transition, ...]:
    """S3: 'manual' leaves STOP by the restart rule and a reset edge accepted at or after t_c; 'automatic' by the
    restart rule alone (seed 001's behaviour). Only the STOP row that leads to the demanded state differs."""
    if mode not in RESTART_MODES:
        raise ValueError(f"unknown restart mode {mode!r}")
    guard = "restart_and_reset" if mode == "manual" else "restart_ok"
    requirement = "S3" if mode == "manual" else "S2"
    return tuple(Transition(t.source, guard, t.target, requirement)
                 if t.source == P and t.guard in ("restart_ok", "restart_and_reset") else t for t in transitions)


@dataclass(frozen=True)
class Tables:
    matrix: Matrix
    rules: tuple[Rule, ...] = RULES
    transitions: tuple[Transition, ...] = TRANSITIONS

    def rows_from(self, state: Severity) -> tuple[Transition, ...]:
        return tuple(t for t in self.transitions if t.source == state)

    def with_restart_mode(self, mode: str) -> "Tables":
        return Tables(self.matrix, self.rules, restart_transitions(mode, self.transitions))

    @property
    def restart_mode(self) -> str:
        return "manual" if any(t.guard == "restart_and_reset" for t in self.transitions) else "automatic"


def transition_problems(transitions: Sequence[Transition]) -> list[str]:
    """Validate the machine when it is defined: known guards, every state ends in 'otherwise', nothing unreachable."""
    problems = []
    for t in transitions:
        if t.guard not in GUARDS:
            problems.append(f"{t.source.name}: unknown guard {t.guard!r}")
        if not (isinstance(t.target, Severity) or t.target == FOLLOW_DEMAND):
            problems.append(f"{t.source.name}: bad target {t.target!r}")
    for state in Severity:
        rows = [t for t in transitions if t.source == state]
        if not rows or rows[-1].guard != "otherwise":
            problems.append(f"{state.name}: the last row must be 'otherwise' (every input has a next state)")
    reachable = {I}                         # S1: the machine starts in INTERLOCK
    # a round that adds nothing has reached the fixed point and every other round adds a state: four rounds are
    # enough, and a bounded loop cannot hang the tables' load
    for _ in Severity:
        reachable |= {target for t in transitions if t.source in reachable
                      for target in ((S, W) if t.target == FOLLOW_DEMAND else (t.target,))}
    problems += [f"{s.name} is unreachable from the start state" for s in Severity if s not in reachable]
    return problems


def rule_problems(rules: Sequence[Rule]) -> list[str]:
    problems = []
    names = [r.condition for r in rules]
    for name, floor in RULE_FLOOR.items():
        if names.count(name) != 1:
            problems.append(f"rule {name!r} must appear exactly once")
    for r in rules:
        if r.condition in RULE_FLOOR and r.severity < RULE_FLOOR[r.condition]:
            problems.append(f"rule {r.condition!r} demands {r.severity.name}, less than {RULE_FLOOR[r.condition].name}")
    return problems


def validate_tables(tables: Tables, default: Matrix) -> None:
    problems = matrix_problems(tables.matrix, default) + rule_problems(tables.rules) + \
        transition_problems(tables.transitions)
    if problems:
        raise ValueError("invalid decision tables: " + "; ".join(problems))
