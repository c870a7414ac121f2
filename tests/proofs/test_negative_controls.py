"""Every property is non-vacuous and every negative control makes it fail, on every profile (DESIGN §4)."""
from __future__ import annotations

import pytest

from proofs import properties as P
from proofs.enumerate import PROFILES, tables_for


def applicable_cases():
    """Every (property, profile) the proofs runner proves: the freshness proofs once (they do not depend on the
    profile), the rest on every profile whose restart mode they speak of (S3). Chosen at collection, so a case that
    does not apply is not generated rather than skipped."""
    for profile in sorted(PROFILES):
        tables, _ = tables_for(profile)
        for prop in P.ALL_PROPS:
            if (prop.kind != "fresh" or profile == "zones-3") and P.applies(prop, tables):
                yield pytest.param(prop, profile, id=f"{prop.name}-{profile}")


@pytest.mark.parametrize("prop,profile", list(applicable_cases()))
def test_property_proved_and_negative_controls_caught(prop, profile):
    tables, sm = tables_for(profile)
    out = P.prove(prop, tables, sm)
    assert out.status == "proved", (out.status, out.counterexample, out.detail)
    assert prop.breaks, "every proof needs a negative control"
    for label, caught in P.negative_controls(prop, tables, sm):
        assert caught, f"negative control not caught: {label}"


def test_every_property_names_a_requirement():
    from proofs.traceability import REQUIREMENTS
    for prop in P.ALL_PROPS:
        assert prop.reqs and set(prop.reqs) <= set(REQUIREMENTS), prop.name


def test_a_vacuous_premise_is_reported_as_vacuous():
    """The runner distinguishes 'true by contradiction' from 'proved'."""
    import z3
    contradiction = P.Prop("X.vacuous", ("A1",), "", "step",
                           lambda c: (z3.And(c.pt.clock_fault, z3.Not(c.pt.clock_fault)), c.k.state == 0))
    tables, sm = tables_for("zones-3")
    assert P.prove(contradiction, tables, sm).status == "vacuous"


def test_a_false_property_is_reported_failed_with_a_counterexample():
    false = P.Prop("X.false", ("A1",), "", "step", lambda c: (True, c.k.state == 0))
    tables, sm = tables_for("zones-3")
    out = P.prove(false, tables, sm)
    assert out.status == "failed" and out.counterexample
