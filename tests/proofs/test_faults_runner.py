"""The planted-fault runner (proofs/faults), run for real on a tiny project built here.

The project has one function its "proof" checks exhaustively and its test checks at the boundary, one function
only a test checks, and one nobody checks. Its catalogue plants a fault in each, one that loops forever, and one
whose site is not there; the runner must tell them apart, never touch the project, and fail the campaign.
"""
from __future__ import annotations

import json
import os
import subprocess
import sys
import textwrap

import pytest

from proofs.faults import reach as R
from proofs.faults import sites

REPO = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))

LIMITS = '''\
"""Limits of the tiny project."""


def below_limit(x):
    """True when x is strictly below 10."""
    return x < 10


def label(x):
    return "low" if x < 5 else "high"


def unchecked(x):
    return x > 0
'''

PROVE = '''\
import sys

from pkg.limits import below_limit


def exhaustive():
    return all(below_limit(x) == (x < 10) for x in range(-50, 50))


if __name__ == "__main__":
    if sys.argv[1:] == ["--list"]:
        print("exhaustive")
        sys.exit(0)
    for name in sys.argv[1:]:
        ok = exhaustive()
        print(("proved " if ok else "failed ") + name)
        if not ok:
            sys.exit(1)
'''

TESTS = '''\
from pkg.limits import below_limit, label


def test_boundary():
    assert below_limit(9) and not below_limit(10)


def test_label():
    assert label(4) == "low" and label(5) == "high"
'''

CATALOGUE = '''\
[project]
copy = ["pkg", "tests", "prove.py"]
tests = ["tests"]
proof_units = ["{python}", "prove.py"]
timeout_proofs_s = 20
timeout_tests_s = 20

[requirements]
R1 = ["pkg/limits.py:below_limit"]

[[fault]]
id = "R1-off-by-one"
req = "R1"
kind = "compare-shift"
module = "pkg/limits.py"
function = "below_limit"
what = "10 counts as below the limit"
old = "return x < 10"
new = "return x <= 10"

[[fault]]
id = "R2-label-boundary"
req = "R2"
kind = "compare-shift"
module = "pkg/limits.py"
function = "label"
what = "5 is low"
old = "x < 5"
new = "x <= 5"

[[fault]]
id = "R3-unchecked"
req = "R3"
kind = "compare-shift"
module = "pkg/limits.py"
function = "unchecked"
what = "0 is positive"
old = "x > 0"
new = "x >= 0"

[[fault]]
id = "R1-hangs"
req = "R1"
kind = "patch"
module = "pkg/limits.py"
function = "below_limit"
what = "never returns"
old = "return x < 10"
new = "while True:\\n        pass"

[[fault]]
id = "R1-moved"
req = "R1"
kind = "patch"
module = "pkg/limits.py"
function = "below_limit"
what = "a site that is not there"
old = "return x < 11"
new = "return x < 12"
'''


def make_project(root, tests=TESTS):
    (root / "pkg").mkdir(parents=True)
    (root / "tests").mkdir()
    (root / "pkg" / "__init__.py").write_text("")
    (root / "pkg" / "limits.py").write_text(LIMITS)
    (root / "prove.py").write_text(PROVE)
    (root / "tests" / "__init__.py").write_text("")
    (root / "tests" / "test_limits.py").write_text(tests)
    (root / "catalogue.toml").write_text(CATALOGUE)
    return root


def run_campaign(root, *args):
    env = dict(os.environ, PYTHONPATH=REPO)
    return subprocess.run([sys.executable, "-m", "proofs.faults", "--root", str(root), "--catalogue",
                           str(root / "catalogue.toml"), *args], capture_output=True, text=True, env=env,
                          cwd=str(root), timeout=600)


def test_campaign_tells_caught_from_missed(tmp_path):
    root = make_project(tmp_path / "project")
    p = run_campaign(root, "--json", str(tmp_path / "results.json"), "--test-reach", "measured", "--tests-always")
    assert p.returncode == 1, p.stdout + p.stderr          # a fault caught by neither fails the campaign
    results = {r["fault"]["id"]: r for r in json.loads((tmp_path / "results.json").read_text())["results"]}
    assert results["R1-off-by-one"]["verdict"] == "proofs"
    assert results["R1-off-by-one"]["proofs"] == "caught" and results["R1-off-by-one"]["tests"] == "caught"
    assert results["R1-off-by-one"]["proofs_by"] == "exhaustive"
    assert results["R2-label-boundary"]["verdict"] == "tests only"
    assert results["R2-label-boundary"]["proofs"] == "unreached"      # the proof never runs label()
    assert results["R3-unchecked"]["verdict"] == "neither"
    assert results["R3-unchecked"]["tests"] == "unreached"
    assert results["R1-hangs"]["verdict"] == "inconclusive"           # a timeout is never "caught"
    assert results["R1-hangs"]["proofs"] == "timeout"
    assert results["R1-moved"]["verdict"] == "site not found"
    generated = [r for r in results.values() if r["fault"]["origin"] == "generated"]
    assert {r["fault"]["kind"] for r in generated} == {"delete", "compare-shift"}
    assert all(r["verdict"] == "proofs" for r in generated)           # below_limit is proved exhaustively
    assert "caught by the tests only (1):" in p.stdout and "R2-label-boundary" in p.stdout
    assert "neither (1):" in p.stdout and "site not found (1):" in p.stdout
    assert (root / "pkg" / "limits.py").read_text() == LIMITS         # the project itself is never changed


def test_by_default_the_tests_run_only_where_the_proofs_miss_and_are_chosen_by_imports(tmp_path):
    """The cheap campaign: a fault the proofs catch costs no test run; the test files are those that import the
    faulted module (a superset of those that execute the function), so label() is tested and unchecked() too."""
    root = make_project(tmp_path / "project")
    p = run_campaign(root, "R1-off-by-one", "R2-label-boundary", "R3-unchecked", "--json",
                     str(tmp_path / "results.json"))
    assert p.returncode == 1, p.stdout + p.stderr
    results = {r["fault"]["id"]: r for r in json.loads((tmp_path / "results.json").read_text())["results"]}
    assert results["R1-off-by-one"]["verdict"] == "proofs" and results["R1-off-by-one"]["tests"] == "not needed"
    assert results["R2-label-boundary"]["verdict"] == "tests only"
    assert results["R2-label-boundary"]["tests_by"].endswith("test_label")
    assert results["R3-unchecked"]["verdict"] == "neither"
    assert results["R3-unchecked"]["tests"] == "missed" and results["R3-unchecked"]["files"] == 1


def test_campaign_refuses_when_the_unfaulted_code_fails(tmp_path):
    root = make_project(tmp_path / "project", tests=TESTS + "\n\ndef test_broken():\n    assert False\n")
    p = run_campaign(root, "R1-off-by-one", "--test-reach", "measured")
    assert p.returncode == 2, p.stdout + p.stderr
    assert "fails on the unfaulted code" in p.stdout and "tests/test_limits.py" in p.stdout
    # chosen by imports, the tests are not run on the unfaulted code first: a failing test is checked there once
    # it "catches" a fault, and one that fails without the fault is no catch (inconclusive)
    p = run_campaign(root, "R2-label-boundary", "R3-unchecked", "--json", str(tmp_path / "static.json"))
    results = {r["fault"]["id"]: r for r in json.loads((tmp_path / "static.json").read_text())["results"]}
    assert results["R2-label-boundary"]["verdict"] == "tests only", results["R2-label-boundary"]
    assert results["R3-unchecked"]["verdict"] == "inconclusive" and results["R3-unchecked"]["tests"] == "error"
    assert "fails on the unfaulted code too" in results["R3-unchecked"]["note"]


def test_reach_is_measured_per_test_file_and_unit(tmp_path):
    root = make_project(tmp_path / "project")
    (root / "tests" / "test_other.py").write_text("from pkg.limits import unchecked\n\n\ndef test_u():\n"
                                                  "    assert unchecked(1)\n")
    project = sites.load_catalogue(str(root / "catalogue.toml")).project
    keys = {"pkg/limits.py:below_limit", "pkg/limits.py:label", "pkg/limits.py:unchecked", "pkg/limits.py:"}
    reach = R.measure(str(root), project, keys, {"pkg/limits.py"}, workers=2, log=lambda *_: None)
    assert reach["units"]["exhaustive"]["reached"] == ["pkg/limits.py:", "pkg/limits.py:below_limit"]
    assert reach["tests"]["tests/test_limits.py"]["reached"] == ["pkg/limits.py:", "pkg/limits.py:below_limit",
                                                                 "pkg/limits.py:label"]
    assert reach["tests"]["tests/test_other.py"]["reached"] == ["pkg/limits.py:", "pkg/limits.py:unchecked"]


def test_sites_fail_loudly_and_rewrites_recheck_their_node():
    fault = sites.Fault("x", "m.py", "f", "compare-shift", "", ("R1",), old="y < 1", new="y <= 1")
    with pytest.raises(sites.SiteNotFound, match="fault site not found"):
        fault.apply("def f(x):\n    return x < 1\n")
    with pytest.raises(sites.SiteNotFound, match="not found"):
        fault.apply("def g(y):\n    return y < 1\n")
    source = "def f(x):\n    if x < 1:\n        return 0\n    return x\n"
    generated = sites.generate("m.py", source, "f", ("R1",), operators=("all",))
    kinds = sorted(g.kind for g in generated)
    assert kinds == ["compare-flip", "compare-shift", "delete", "delete", "delete", "force-false", "force-true"]
    shift = next(g for g in generated if g.kind == "compare-shift")
    assert "if x <= 1:" in shift.apply(source)
    moved = source.replace("x < 1", "x < 2")
    with pytest.raises(sites.SiteNotFound, match="no longer"):
        shift.apply(moved)
    deleted = next(g for g in generated if g.kind == "delete" and "return 0" in g.what)
    assert "pass" in deleted.apply(source) and "return 0" not in deleted.apply(source)


def test_probe_lines_are_inserted_not_changed():
    text = textwrap.dedent('''\
        """doc"""
        from __future__ import annotations


        class A:
            def m(self):
                """m's doc"""
                return 1
        ''')
    out = R.instrument(text, "a.py", {"a.py:A.m", "a.py:"})
    assert out.splitlines() == ['"""doc"""', "from __future__ import annotations", "", "",
                                "__fault_probe__('a.py:')", "class A:", "    def m(self):",
                                '        """m\'s doc"""', "        __fault_probe__('a.py:A.m')",
                                "        return 1"]


def test_a_generated_fault_argued_equivalent_carries_its_argument_until_its_code_changes():
    """[[equivalent]] in the catalogue: the argument is attached to the generated fault it names while that fault's
    node and its whole function are the code argued; a changed node, a changed function or a vanished fault is an
    error (argue again), never silently reused."""
    source = "def f(x):\n    if x < 1:\n        return 0\n    return x\n"
    faults = sites.generate("m.py", source, "f", ("R1",))
    shift = next(g for g in faults if g.kind == "compare-shift")
    digest = sites.function_hash(source, "f")
    cat = sites.Catalogue({}, {}, [], {shift.id: ("x < 1", digest, "x is an integer count: x < 1 and x <= 0 agree")})
    argued = {g.id: g.equivalent for g in cat.argue(faults, {"m.py": source})}
    assert argued[shift.id].startswith("x is an integer") and sum(bool(v) for v in argued.values()) == 1
    moved = source.replace("x < 1", "x < 2")
    with pytest.raises(sites.SiteNotFound, match="argue again"):
        cat.argue(sites.generate("m.py", moved, "f", ("R1",)), {"m.py": moved})
    elsewhere = source.replace("return x\n", "return x + 1\n")          # same node, the function changed
    with pytest.raises(sites.SiteNotFound, match="function changed"):
        cat.argue(sites.generate("m.py", elsewhere, "f", ("R1",)), {"m.py": elsewhere})
    gone = "def f(x):\n    return x == 1\n"                               # compare-flip#0 exists, compare-shift not
    flips = sites.generate("m.py", gone, "f", ("R1",))
    stale = sites.Catalogue({}, {}, [], {"m.f:compare-flip#3": ("x == 1", digest, "why")})
    with pytest.raises(sites.SiteNotFound, match="no such generated fault"):
        stale.argue(flips, {"m.py": gone})


def test_changed_statements_names_where_control_reaches_the_fault():
    """Statement reach (docs/FAULTS.md): a changed test names its statement, a removed statement itself, code
    inserted the statement it precedes; code appended at the end of the body, or a changed signature, falls back
    to the function's reach (None)."""
    source = "def f(x):\n    a = 1\n    if x:\n        a = 2\n    return a\n"
    def keys(changed):
        return R.changed_statements("m.py", source, changed, "f")
    assert keys(source.replace("if x:", "if not x:")) == {"m.py@3"}
    assert keys(source.replace("        a = 2\n", "        a = 3\n")) == {"m.py@4"}
    assert keys(source.replace("    a = 1\n", "")) == {"m.py@2"}
    assert keys(source.replace("    return a\n", "    a += 1\n    return a\n")) == {"m.py@5"}
    assert keys(source + "    x = 0\n") is None
    assert keys(source.replace("def f(x):", "def f(x=1):")) is None


def test_changed_statements_falls_back_where_the_compiler_acts_before_any_statement_runs():
    """A deleted ``yield`` or a new local binding changes the function before its statements run (a generator no
    more, a name now local): statement reach falls back to the function's. A try's ``else`` and another's
    ``finally`` are never paired, and an except clause is compared as such (no crash)."""
    gen = "def f(xs):\n    while xs:\n        yield xs.pop()\n    return\n"
    assert R.changed_statements("m.py", gen, gen.replace("        yield xs.pop()\n", "        xs.pop()\n"),
                                "f") is None
    loop = "def f(xs):\n    for x in xs:\n        if x:\n            pass\n    return len(xs)\n"
    assert R.changed_statements("m.py", loop, loop.replace("            pass\n", "            len = 0\n"),
                                "f") is None
    tries = ("def f(x):\n    try:\n        x = 1\n    except ValueError:\n        x = 2\n    else:\n        x = 3\n"
             "    return x\n")
    moved = tries.replace("    else:\n        x = 3\n", "    finally:\n        x = 3\n")
    assert R.changed_statements("m.py", tries, moved, "f") == {"m.py@2"}
    other = tries.replace("except ValueError", "except KeyError")
    assert R.changed_statements("m.py", tries, other, "f") == {"m.py@2"}


def test_an_argued_fault_is_listed_with_its_argument_and_run_only_when_asked(tmp_path):
    """A fault argued equivalent costs every unit and test that reaches it to confirm; by default the campaign
    lists it with its argument instead. ``--run-argued`` runs it: here the argument is wrong (the exhaustive proof
    catches the shift), and the run shows it."""
    root = make_project(tmp_path / "project")
    digest = sites.function_hash(LIMITS, "below_limit")
    with open(root / "catalogue.toml", "a", encoding="utf-8") as f:
        f.write(f'\n[[equivalent]]\nid = "pkg.limits.below_limit:compare-shift#0"\ntarget = "x < 10"\n'
                f'function_sha256 = "{digest}"\nwhy = "argued for the test"\n')
    for extra, verdict in (((), "equivalent (argued)"), (("--run-argued",), "proofs")):
        out = tmp_path / f"results{len(extra)}.json"
        run_campaign(root, "pkg.limits.below_limit:compare-shift#0", "--json", str(out), *extra)
        (result,) = json.loads(out.read_text())["results"]
        assert result["verdict"] == verdict, result
        assert (result["proofs"] == "argued, not run") == (not extra)


def test_a_screen_runs_only_the_named_units_and_calls_their_misses_inconclusive(tmp_path):
    """``--units``: the quick way to check a proof written for a miss. Only the named units run, against every
    selected fault, with no reach measurement and no tests; a fault they miss is inconclusive, never "neither",
    and a unit the project does not list is refused rather than "catching" every fault."""
    root = make_project(tmp_path / "project")
    out = tmp_path / "screen.json"
    p = run_campaign(root, "R1-off-by-one", "R2-label-boundary", "--units", "exhaustive", "--json", str(out))
    assert p.returncode == 1, p.stdout + p.stderr                     # an inconclusive fault fails the run
    results = {r["fault"]["id"]: r for r in json.loads(out.read_text())["results"]}
    assert results["R1-off-by-one"]["verdict"] == "proofs"
    assert results["R1-off-by-one"]["proofs_by"] == "exhaustive"
    assert results["R2-label-boundary"]["proofs"] == "missed"         # the screened unit never runs label()
    assert results["R2-label-boundary"]["tests"] == "not run"
    assert results["R2-label-boundary"]["verdict"] == "inconclusive"
    faults_dir = root / "out" / "faults"
    assert not list(faults_dir.glob("reach-*.json"))                  # no reach was measured
    assert (faults_dir / "screen.jsonl").exists() and not (faults_dir / "journal.jsonl").exists()

    p = run_campaign(root, "R1-off-by-one", "--units", "exhaustive,nosuch")
    assert p.returncode == 1 and "unknown proof unit(s) nosuch" in p.stderr, p.stdout + p.stderr


def test_a_screen_whose_unit_fails_on_the_unfaulted_code_stops(tmp_path):
    """A unit that already fails would "catch" every fault: the screen stops before planting any (exit 2), and
    refuses to leave the failing unit out (there would be nothing left to screen with)."""
    root = make_project(tmp_path / "project")
    (root / "pkg" / "limits.py").write_text(LIMITS.replace("return x < 10", "return x <= 10"))
    p = run_campaign(root, "R2-label-boundary", "--units", "exhaustive")
    assert p.returncode == 2 and "fails on the unfaulted code" in p.stdout, p.stdout + p.stderr
    assert not (root / "out" / "faults" / "screen.jsonl").exists()
    p = run_campaign(root, "R2-label-boundary", "--units", "exhaustive", "--exclude-failing-baseline")
    assert p.returncode == 1 and "must all pass" in p.stderr, p.stdout + p.stderr
