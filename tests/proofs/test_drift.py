"""The drift check compares the kernel's step with the spec; it must see a changed table or a changed spec."""
from __future__ import annotations

import itertools

from kernel.severity import Severity
from proofs import enumerate as en
from proofs import properties as P
from proofs import spec
from proofs.ops import PY
from proofs.symbolic import point_of


def test_transition_part_agrees():
    r = en.run_part("transitions", "zones-2", workers=1)
    assert r.points > 50_000 and not r.failures and not r.reason_failures


def test_drift_sees_a_changed_kernel_table():
    tables, _ = en.tables_for("zones-3")
    broken = P.set_rule("source_stale", Severity.WARN)(tables)
    r = en.run_part("transitions", "zones-3", workers=1, tables=broken)
    assert r.failures


def test_drift_sees_a_changed_matrix():
    tables, _ = en.tables_for("blockade")
    r = en.run_part("single", "blockade", workers=1, tables=P.set_cell(2, 2, Severity.SAFE)(tables))
    assert r.failures


def test_spec_fault_is_visible_on_enumerated_points():
    """A spec with 'exception kept for a human' disagrees with the kernel somewhere in the joint space."""
    tables, sm = en.tables_for("zones-3")
    from kernel.step import step
    for machine, facts, timing in itertools.islice(en.joint_points("zones-3"), 0, 200_000, 7):
        pt = point_of(machine, facts, timing, sm.n_machine, sm.n_object)
        if spec.spec_step(PY, pt, sm, faults=frozenset({"exempt_human"})).state != step(machine, facts, timing,
                                                                                        tables).state:
            return
    raise AssertionError("the broken spec agreed with the kernel on every sampled point")


def test_class_representatives_cover_every_severity_and_zone():
    _, sm = en.tables_for("blockade")
    reps = en.class_representatives(sm)
    classes = {(max((sm.at(m, k) for m, k in s), default=0), min((m for m, _ in s), default=spec.NO_ZONE))
               for s in reps}
    assert classes == {(0, spec.NO_ZONE), (1, 2), (2, 2), (2, 1), (2, 0)}
