"""Changing any entry of the kernel's decision tables makes a check fail (DESIGN §4).

Each matrix cell is set to every other severity, each rule line to every other severity, each transition row to
every other target and every other guard. The checks that may catch it: the kernel's own table validator (the
arbiter refuses to start), or the z3 binding (the tables as loaded against the spec). A mutation that neither
catches is a behaviour-preserving ("equivalent") one, proved so by z3; those are listed explicitly below so that
a new one shows up as a test failure.
"""
from __future__ import annotations

import dataclasses

import pytest
import z3

from kernel.severity import Severity
from kernel.tables import FOLLOW_DEMAND, GUARDS, Tables, validate_tables
from proofs import properties as P
from proofs.enumerate import tables_for

# Changes z3 proves behaviour-preserving, each for a stated reason:
# * "--demand_interlock--> X" / "--demand_stop--> X" with target "demand": when the guard holds, the demanded
#   state is exactly X (INTERLOCK resp. STOP or worse), so following the demand is the same;
# * INTERLOCK's first row: reset_accepted already needs demand <= WARN, so an INTERLOCK (or STOP) demand reaches
#   'otherwise' -> INTERLOCK anyway; as 'restart_ok' it never holds outside STOP;
# * "--demand_stop-->" guarded by 'demand_interlock' instead: a STOP demand then reaches 'otherwise' (STOP, or in
#   WARN/SAFE "follow the demand" = STOP); as 'restart_ok' outside STOP it never holds and likewise falls through.
# * the same for 'restart_and_reset' (S3): it is the restart rule and a reset record, and never holds outside STOP.
EQUIVALENT = {("transition", "INTERLOCK", "demand_interlock", "guard", "demand_stop"),
              ("transition", "INTERLOCK", "demand_interlock", "guard", "restart_ok"),
              ("transition", "INTERLOCK", "demand_interlock", "guard", "restart_and_reset"),
              ("transition", "STOP", "demand_stop", "guard", "demand_interlock")}
for _state in ("INTERLOCK", "STOP", "WARN", "SAFE"):
    EQUIVALENT.add(("transition", _state, "demand_interlock", "target", "demand"))
for _state in ("STOP", "WARN", "SAFE"):
    EQUIVALENT.add(("transition", _state, "demand_stop", "target", "demand"))
for _state in ("WARN", "SAFE"):
    EQUIVALENT.add(("transition", _state, "demand_stop", "guard", "demand_interlock"))
    EQUIVALENT.add(("transition", _state, "demand_stop", "guard", "restart_ok"))
    EQUIVALENT.add(("transition", _state, "demand_stop", "guard", "restart_and_reset"))


def mutations(tables: Tables):
    rows = tables.matrix.rows
    for m, row in enumerate(rows):
        for o, value in enumerate(row):
            for other in Severity:
                if other != value:
                    yield ("matrix", m, o, other.name), P.set_cell(m, o, other)(tables)
    for rule in tables.rules:
        for other in Severity:
            if other != rule.severity:
                yield ("rule", rule.condition, other.name), P.set_rule(rule.condition, other)(tables)
    for i, t in enumerate(tables.transitions):
        for target in (*Severity, FOLLOW_DEMAND):
            if target != t.target:
                changed = tables.transitions[:i] + (dataclasses.replace(t, target=target),) + tables.transitions[i + 1:]
                name = target.name if isinstance(target, Severity) else target
                yield ("transition", t.source.name, t.guard, "target", name), \
                    dataclasses.replace(tables, transitions=changed)
        for guard in GUARDS:
            if guard != t.guard:
                changed = tables.transitions[:i] + (dataclasses.replace(t, guard=guard),) + tables.transitions[i + 1:]
                yield ("transition", t.source.name, t.guard, "guard", guard), \
                    dataclasses.replace(tables, transitions=changed)


def validator_refuses(tables: Tables, default) -> bool:
    try:
        validate_tables(tables, default)
    except ValueError:
        return True
    return False


def binding_fails(tables: Tables, sm) -> bool:
    # the restart mode is the profile's (manual): a mutated STOP row does not change what the spec requires (S3)
    vacuous, cex = P._check(P.STEP_PROPS[0], tables, sm, mode="manual")
    assert not vacuous
    return cex is not None


@pytest.mark.parametrize("profile", ["zones-3", "blockade"])
def test_every_table_entry_change_is_caught(profile):
    tables, sm = tables_for(profile)
    default = tables.matrix
    assert P.STEP_PROPS[0].name == "BIND.tables_agree_with_spec"
    uncaught, caught_by_validator, caught_by_z3, total = [], 0, 0, 0
    for label, mutated in mutations(tables):
        total += 1
        refused = validator_refuses(mutated, default)
        fails = binding_fails(mutated, sm)
        caught_by_validator += refused
        caught_by_z3 += fails
        if not refused and not fails:
            uncaught.append(label)
    assert set(uncaught) == EQUIVALENT, uncaught
    assert total > 60
    print(f"{profile}: {total} mutations, validator {caught_by_validator}, z3 binding {caught_by_z3}, "
          f"equivalent {len(uncaught)}")


def test_binding_catches_mutations_the_validator_allows():
    """A stricter matrix is a valid configuration, yet it differs from the profile's spec: the binding sees it."""
    tables, sm = tables_for("blockade")
    stricter = P.set_cell(2, 2, Severity.STOP)(tables)
    assert not validator_refuses(stricter, tables.matrix)
    assert binding_fails(stricter, sm)


def test_equivalent_mutations_are_proved_equivalent():
    tables, sm = tables_for("zones-3")
    for label, mutated in mutations(tables):
        if label in EQUIVALENT:
            vacuous, cex = P._check(P.STEP_PROPS[0], mutated, sm, mode="manual")
            assert cex is None and not vacuous
