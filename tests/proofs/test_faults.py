"""A budgeted slice of ``make faults`` (docs/FAULTS.md) inside ``make test``: a few hand-written faults of
proofs/faults/catalogue.toml, each planted in a temporary copy of this repository, must make the named proof unit
fail, and the same unit must prove on the unfaulted code. Each unit here runs in seconds; the whole file stays
within about a minute on a 2-core machine.

The full campaign (every fault, every proof unit and test file that executes the faulted function) is
``make faults``; this file only keeps the proofs' grip on these sites from slipping unnoticed.
"""
from __future__ import annotations

import os
import subprocess
import sys

import pytest

from proofs.faults import campaign as C
from proofs.faults import reach as R

REPO = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))

# fault id -> the proof unit that must catch it (python -m proofs.faults.units --list names them)
BUDGET = {
    "H1-human-eligible": "enum:single:zones-2",
    "T3-merge-not-object-overlap": "enum:single:zones-2",
    "H3-declaration-without-zero-counts": "enum:single:zones-2",
    "T1-table1-warning-safe": "prop:T1.matrix_is_profile_default",
    "A1-rule-reason-missing": "enum:single:zones-2",
    "S1-starts-in-stop": "S1.startup",
    "C3-seal-skipped-for-tags": "BOUNDED:check_seals",
    "Z1-refusal-checks-warning-zone": "BOUNDED:check_z1",
}


# DESIGN §5: every requirement id gets at least one hand-written fault at the code that discharges it.
REQUIREMENT_IDS = ("E1 E2 C1 C2 C3 T1 T2 T3 H1 H2 H3 V1 F1 F2 M1 Z1 S1 S2 S3 H4 C4 W1 D1 A1").split()


@pytest.fixture(scope="module")
def catalogue():
    return C.load_catalogue(C.CATALOGUE)


def test_every_requirement_has_a_fault_and_every_site_is_there(catalogue):
    """A fault whose site moved is an error here too, not only in ``make faults``; the registry names only
    requirement ids of DESIGN §5 and only functions that exist."""
    covered = {req for f in catalogue.hand for req in f.reqs}
    assert set(REQUIREMENT_IDS) <= covered, sorted(set(REQUIREMENT_IDS) - covered)
    assert set(catalogue.requirements) <= set(REQUIREMENT_IDS)
    assert covered <= set(REQUIREMENT_IDS)
    for fault in catalogue.hand:
        with open(os.path.join(REPO, fault.module), encoding="utf-8") as f:
            fault.apply(f.read())                      # raises SiteNotFound if the site moved
    generated = C.all_faults(catalogue, REPO, origin="generated")
    assert {(f.module, f.function) for f in generated} == set(catalogue.reqs_of())


ANCHOR_SOURCE = '''\
def guard(kind, crc_ok, seq, last):
    # a comment the fault must not depend on
    if kind == "tags" or crc_ok is False:
        raise ValueError("corrupted")
    if seq == last:
        raise ValueError("repeated")
    return seq > last
'''

REFORMATTED = '''\
def helper():
    return 1


def guard(kind, crc_ok, seq, last):
    if (kind == "tags"
            or crc_ok is False):   # the same code, laid out differently and moved down
        raise ValueError(
            "corrupted")
    if seq == last: raise ValueError("repeated")
    return seq > last
'''


def _fault(old, new, function="guard", fid="F-test"):
    from proofs.faults.sites import Fault
    return Fault(id=fid, module="pkg/guard.py", function=function, kind="patch", what="", reqs=("C3",), old=old,
                 new=new)


@pytest.mark.parametrize("source", [ANCHOR_SOURCE, REFORMATTED])
def test_a_fault_site_is_anchored_on_the_code_not_its_layout(source):
    """The same statement deletion and the same condition change apply to both layouts, and change only the
    node they name (the fault's effect is checked by running the faulted function)."""
    deleted = _fault('''
        if seq == last:
            raise ValueError("repeated")
    ''', "").apply(source)
    space: dict = {}
    exec(compile(deleted, "guard", "exec"), space)
    assert space["guard"]("objects", True, 3, 3) is False          # the repetition check is gone
    shifted = _fault("seq > last", "seq >= last").apply(source)
    exec(compile(shifted, "guard", "exec"), space)
    with pytest.raises(ValueError, match="repeated"):
        space["guard"]("objects", True, 3, 3)                        # still there
    assert space["guard"]("objects", True, 4, 3) is True
    with pytest.raises(ValueError, match="corrupted"):
        space["guard"]("tags", True, 4, 3)


def test_a_site_that_is_gone_is_an_error_naming_the_fault_and_where_it_went():
    from proofs.faults.sites import SiteNotFound
    with pytest.raises(SiteNotFound, match=r"F-gone: .*seq < last.* occurs 0 times in pkg/guard.py::guard"):
        _fault("seq < last", "seq <= last", fid="F-gone").apply(ANCHOR_SOURCE)
    with pytest.raises(SiteNotFound, match=r"F-moved: .*it is now in guard"):
        _fault("return seq > last", "return True", function="helper", fid="F-moved").apply(REFORMATTED)
    with pytest.raises(SiteNotFound, match=r"F-renamed: function 'gaurd': not found \(near: guard\) in pkg/guard.py"):
        _fault("seq > last", "True", function="gaurd", fid="F-renamed").apply(ANCHOR_SOURCE)
    with pytest.raises(SiteNotFound, match=r"F-twice: .*occurs 2 times"):
        _fault("ValueError", "KeyError", fid="F-twice").apply(ANCHOR_SOURCE)


def test_the_budgeted_units_prove_on_the_unfaulted_code():
    env = R.environment(REPO)
    p = subprocess.run([sys.executable, "-m", "proofs.faults.units", *sorted(set(BUDGET.values()))], cwd=REPO,
                       env=env, capture_output=True, text=True, timeout=600)
    assert p.returncode == 0, p.stdout + p.stderr


@pytest.mark.parametrize("fault_id", sorted(BUDGET))
def test_planted_fault_is_caught_by_the_proofs(catalogue, fault_id):
    fault = next(f for f in catalogue.hand if f.id == fault_id)
    with open(os.path.join(REPO, fault.module), encoding="utf-8") as f:
        key = R.probe_key(fault.module, fault.function, f.read())
    reach = {"units": {BUDGET[fault_id]: {"seconds": 0.0, "reached": [key], "rc": 0}}, "tests": {}}
    result = C.run_fault(fault, REPO, catalogue.project, reach, (600, 600))
    assert result.proofs == "caught", (result.proofs, result.note)
    assert result.proofs_by == BUDGET[fault_id]
    assert result.tests == "unreached"       # the tests are not run here


def test_an_argued_equivalent_fault_is_reported_as_such_and_only_when_nothing_catches_it():
    from proofs.faults.sites import Fault
    plain = Fault(id="F", module="m.py", function="f", kind="patch", what="", reqs=("E1",), old="a", new="b")
    argued = Fault(id="G", module="m.py", function="f", kind="patch", what="", reqs=("E1",), old="a", new="b",
                   equivalent="no valid configuration reaches it")
    assert C.Result(plain, proofs="missed", tests="missed").verdict == "neither"
    assert C.Result(argued, proofs="missed", tests="missed").verdict == "equivalent (argued)"
    assert C.Result(argued, proofs="caught", tests="not needed").verdict == "proofs"
    assert C.Result(argued, proofs="missed", tests="timeout").verdict == "inconclusive"
    lines: list[str] = []
    assert C.report([C.Result(argued, proofs="missed", tests="missed")], log=lines.append) == 0
    assert C.report([C.Result(plain, proofs="missed", tests="missed")], log=lines.append) == 1


def test_every_argued_equivalent_fault_says_why(catalogue):
    for fault in catalogue.hand:
        assert fault.equivalent == "" or len(fault.equivalent) > 40, fault.id


# --- statement reach: the units, and the blocks of drift-check points, that execute a changed statement ----------
def test_statement_reach_narrows_a_drift_part_to_the_blocks_that_execute_the_fault_and_still_catches_it(catalogue):
    """The campaign's statement reach (docs/FAULTS.md): measured for real on two drift parts with the self band's
    judgement probed. ``enum:own:blockade`` runs T3's "self" line in some blocks of its points only; a fault there
    ("self" becomes a merge) runs those blocks alone and is caught; ``enum:single:zones-2`` (no machine-own
    measurements) never runs that line, so it is not run at all, though it executes the function."""
    from proofs.faults.sites import Fault
    project = dict(catalogue.project)
    key = "kernel/step.py:own_judgement"
    reach = R.measure(REPO, project, {key}, {"kernel/step.py"}, workers=1, tests=False, log=lambda *_: None,
                      only_units=["enum:own:blockade", "enum:single:zones-2"])
    own, single = reach["units"]["enum:own:blockade"], reach["units"]["enum:single:zones-2"]
    assert own["rc"] == 0 and single["rc"] == 0
    assert key in own["reached"] and key in single["reached"]
    with open(os.path.join(REPO, "kernel/step.py"), encoding="utf-8") as f:
        source = f.read()
    line = next(i for i, text in enumerate(source.splitlines(), 1) if text.strip() == 'return "self"')
    stmt = f"kernel/step.py@{line}"
    assert stmt in own["stmts"] and "-" not in own["stmts"][stmt] and stmt not in single["stmts"]
    fault = Fault("T3-self-is-merged", "kernel/step.py", "own_judgement", "branch-forced", "self is a merge",
                  ("T3",), old='return "self"', new='return "merged"')
    assert R.changed_statements("kernel/step.py", source, fault.apply(source), "own_judgement") == {stmt}
    result = C.run_fault(fault, REPO, project, reach, (600, 600), tests_always=False)
    assert result.proofs == "caught" and result.units == 1, (result.proofs, result.note)
    assert result.proofs_by.startswith("enum:own:blockade@"), result.proofs_by
