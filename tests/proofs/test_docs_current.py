"""The committed decision table, state diagram and traceability page are current (A1): a change of behaviour
shows as a diff of docs/decision-table.md in review."""
from __future__ import annotations

import itertools

from proofs import docs, table, traceability


def test_generated_docs_are_current():
    """The decision table and state diagram must be current; TRACEABILITY.md follows the test files, so it is
    checked by `python -m proofs.docs --check` rather than here (adding a test must not break the suite)."""
    stale = [d for d in docs.stale() if d != "docs/TRACEABILITY.md"]
    assert stale == [], "run `make docs` and commit the result"


def test_minimised_table_is_equivalent_to_the_full_table():
    rows = list(table.state_rows())
    mini = table.minimised_state_table(rows)
    keys = [c for c, _ in table.COLUMNS]
    for row, out in rows:
        inp = tuple(row[k] for k in keys)
        matches = {o for m, o in mini if all(v == "-" or v == x for v, x in zip(m, inp))}
        assert matches == {(out["next state"], out["speed"], out["energy"])}, inp
    assert len(mini) < 80


def test_minimised_exception_table_is_equivalent():
    rows = list(table.exception_rows())
    mini = table.minimised_exception_table()
    keys = [c for c, _ in table.EXC_COLUMNS]
    for row, out in rows:
        inp = tuple(row[k] for k in keys)
        assert {o for m, o in mini if all(v == "-" or v == x for v, x in zip(m, inp))} == {(out["exempt"],)}


def test_every_requirement_has_a_proof_or_a_test_and_every_proof_names_one():
    proofs, tests = traceability.proofs_by_requirement(), traceability.tests_by_requirement()
    for r in traceability.REQUIREMENTS:
        assert proofs[r] or tests[r], r
        if r not in traceability.NOT_LOGIC:
            assert proofs[r], f"logic requirement {r} has no proof"
    from proofs.properties import ALL_PROPS
    assert all(p.reqs for p in ALL_PROPS)


def test_csv_and_html_render():
    csv_text = table.render_csv(full=True)
    assert csv_text.count("\n") == len(list(table.state_rows())) + 1
    assert "<table>" in table.render_html()


def test_every_requirement_says_what_its_proof_reaches_and_names_existing_functions():
    """DESIGN §4: the docs say, per requirement, whether the running code is proven, and by which function."""
    from proofs import traceability
    assert set(traceability.REACH) == set(traceability.REQUIREMENTS)
    assert {label for label, _, _ in traceability.REACH.values()} <= {"proved (code)", "proved (bounded)", "proved (model)",
                                                                           "tested"}
    assert traceability.missing_functions() == []
