"""``make mutation``'s runner (proofs/mutation.py): which survivors count as explained, how re-check verdicts are
merged with mutmut's, and the re-check itself, run for real on a three-mutant project built here.

The project imitates what mutmut leaves in ``mutants/``: a module whose function switches on ``MUTANT_UNDER_TEST``,
its ``.meta`` file with the function's hash, and a test file.
"""
from __future__ import annotations

import json
import textwrap

import pytest

from proofs import mutation as m

ADD = "pkg.calc.x_add__mutmut_{}"


def make_project(root, test_body="assert add(2, 1) == 3", function_hash="abc123"):
    mutants = root / "mutants"
    (mutants / "pkg").mkdir(parents=True)
    (mutants / "tests").mkdir()
    (mutants / "pkg" / "__init__.py").write_text("")
    (mutants / "pkg" / "calc.py").write_text(textwrap.dedent(f"""\
        import os

        def add(a, b):
            active = os.environ.get("MUTANT_UNDER_TEST")
            if active == "{ADD.format(1)}":
                return a - b
            if active == "{ADD.format(2)}":
                return b + a          # equivalent: no test can kill it
            if active == "{ADD.format(3)}":
                raise ImportError("a mutant that breaks the import")
            return a + b
        """))
    (mutants / "tests" / "test_calc.py").write_text(f"from pkg.calc import add\n\n\ndef test_add():\n    {test_body}\n")
    write_meta(mutants, function_hash)
    return mutants


def write_meta(mutants, function_hash):
    meta = {"hash_by_function_name": {"x_add": function_hash},
            "exit_code_by_key": {ADD.format(i): None for i in (1, 2, 3)}}
    (mutants / "pkg" / "calc.py.meta").write_text(json.dumps(meta))


def test_a_recheck_kills_what_the_tests_catch_and_logs_the_function_hash(tmp_path):
    mutants = make_project(tmp_path)
    verdicts = m.recheck(str(tmp_path), [ADD.format(1), ADD.format(2), ADD.format(3)], ["tests/test_calc.py"],
                         workers=2, timeout_s=120)
    assert verdicts == {ADD.format(1): "killed", ADD.format(2): "survived", ADD.format(3): "killed"}
    lines = (mutants / m.RECHECK_LOG).read_text().splitlines()
    assert sorted(line.split()[:3] for line in lines) == sorted(
        [["killed", ADD.format(1), "abc123"], ["survived", ADD.format(2), "abc123"],
         ["killed", ADD.format(3), "abc123"]])
    assert m.recheck_verdicts(str(mutants)) == verdicts


def test_a_forked_recheck_gives_the_verdicts_of_one_interpreter_per_mutant(tmp_path):
    mutants = make_project(tmp_path)
    names = [ADD.format(1), ADD.format(2), ADD.format(3)]
    verdicts = m.recheck(str(tmp_path), names, ["tests/test_calc.py"], workers=2, timeout_s=120, forked=True)
    assert verdicts == {ADD.format(1): "killed", ADD.format(2): "survived", ADD.format(3): "killed"}
    assert m.recheck_verdicts(str(mutants)) == verdicts


GREEDY = "pkg.calc.x_add__mutmut_4"


@pytest.mark.parametrize("forked", [False, True], ids=["interpreter each", "forked"])
def test_a_mutant_that_fills_the_memory_is_stopped_by_the_limit_and_counts_as_killed(tmp_path, monkeypatch, forked):
    """A mutant whose loop appends for ever meets the data limit (a MemoryError fails its test) long before the
    wall clock, instead of filling the machine until the out-of-memory killer stops some other process."""
    mutants = make_project(tmp_path)
    calc = mutants / "pkg" / "calc.py"
    calc.write_text(calc.read_text().replace("    return a + b\n", textwrap.indent(textwrap.dedent(f"""\
        if active == "{GREEDY}":
            grown = []
            while True:
                grown.append(bytearray(1 << 20))
        return a + b
        """), "    ")))
    meta = json.loads((mutants / "pkg" / "calc.py.meta").read_text())
    meta["exit_code_by_key"][GREEDY] = None
    (mutants / "pkg" / "calc.py.meta").write_text(json.dumps(meta))
    monkeypatch.setenv("MUTATION_RECHECK_MEMORY_MB", "300")
    verdicts = m.recheck(str(tmp_path), [GREEDY, ADD.format(2)], ["tests/test_calc.py"], workers=1,
                         timeout_s=120, forked=forked)
    assert verdicts == {GREEDY: "killed", ADD.format(2): "survived"}


@pytest.mark.parametrize("value", ["0", "255", "-1", "4 GB", ""])
def test_a_memory_limit_too_small_for_the_tests_is_refused_not_read_as_a_kill_of_everything(monkeypatch, value):
    """Under a limit of 0 (or a few megabytes) every test would fail and every mutant read as killed: refused."""
    monkeypatch.setenv("MUTATION_RECHECK_MEMORY_MB", value)
    with pytest.raises(ValueError, match="MUTATION_RECHECK_MEMORY_MB must be a whole number of megabytes >= 256"):
        m.memory_limit_bytes()


def test_a_narrowed_recheck_runs_only_the_tests_that_reach_the_function(tmp_path):
    """With mutmut's statistics, only the tests that reach the mutant's function run, and a function no given test
    reaches gets none."""
    mutants = make_project(tmp_path)
    stats = {"tests_by_mangled_function_name": {"pkg.calc.x_add": ["tests/test_calc.py::test_add"]},
             "duration_by_test": {"tests/test_calc.py::test_add": 0.01}}
    (mutants / "mutmut-stats.json").write_text(json.dumps(stats))
    chosen = m.covering_tests(str(mutants), ["tests/test_calc.py"])
    assert chosen(ADD.format(1)) == ["tests/test_calc.py::test_add"]
    assert chosen("pkg.calc.x_sub__mutmut_1") == []
    verdicts = m.recheck(str(tmp_path), [ADD.format(1), ADD.format(2)], ["tests/test_calc.py"], workers=1,
                         timeout_s=120, forked=True, narrow=True)
    assert verdicts == {ADD.format(1): "killed", ADD.format(2): "survived"}


def test_a_forked_recheck_refuses_tests_that_fail_without_any_mutant(tmp_path):
    make_project(tmp_path, test_body="assert add(2, 1) == 4")
    with pytest.raises(RuntimeError, match="do not pass without a mutant"):
        m.recheck(str(tmp_path), [ADD.format(2)], ["tests/test_calc.py"], workers=1, timeout_s=120, forked=True)


def test_a_recheck_refuses_tests_that_fail_without_any_mutant(tmp_path):
    """Otherwise every mutant would look killed."""
    make_project(tmp_path, test_body="assert add(2, 1) == 4")
    with pytest.raises(RuntimeError, match="do not pass without a mutant"):
        m.recheck(str(tmp_path), [ADD.format(2)], ["tests/test_calc.py"], timeout_s=120)


def test_a_recheck_that_collects_no_tests_proves_nothing(tmp_path):
    mutants = make_project(tmp_path)
    (mutants / "tests" / "test_empty.py").write_text("")
    assert m.recheck_one(str(mutants), ADD.format(1), ["tests/test_empty.py"], 120) == "error-5"


def test_a_timeout_or_an_error_does_not_replace_an_earlier_verdict(tmp_path):
    mutants = make_project(tmp_path)
    (mutants / m.RECHECK_LOG).write_text(f"survived {ADD.format(2)} abc123 tests/test_calc.py\n"
                                         f"timeout {ADD.format(2)} abc123 tests/test_calc.py\n"
                                         f"error-5 {ADD.format(2)} abc123 tests/test_calc.py\n")
    assert m.recheck_verdicts(str(mutants)) == {ADD.format(2): "survived"}


def test_a_recheck_refuses_a_mutant_mutmut_has_no_hash_for(tmp_path):
    make_project(tmp_path)
    with pytest.raises(RuntimeError, match="no mutmut hash"):
        m.recheck(str(tmp_path), ["pkg.other.x_sub__mutmut_1"], ["tests/test_calc.py"], timeout_s=120)


@pytest.mark.parametrize("path,inside", [
    ("tests/kernel/test_timing.py", True), ("tests/kernel", True), ("./tests/models/test_grid_mask.py", True),
    ("tests/proofs/test_drift.py", True), ("tests/proofs/test_negative_controls.py", False),
    ("tests/kernelx/test_a.py", False), ("tests/workcell/test_cli.py", False),
])
def test_only_tests_of_the_mutmut_selection_may_decide_a_mutant(path, inside):
    """A kill counts as a kill of the selection only if the test is part of it (pyproject.toml)."""
    assert m.in_selection(path, m.selection()) is inside


def test_verdicts_of_a_function_that_changed_since_are_dropped(tmp_path):
    mutants = make_project(tmp_path)
    (mutants / m.RECHECK_LOG).write_text(f"killed {ADD.format(1)} abc123 tests/test_calc.py\n")
    assert m.recheck_verdicts(str(mutants)) == {ADD.format(1): "killed"}
    write_meta(mutants, "def456")                    # mutmut regenerated the function's mutants
    assert m.recheck_verdicts(str(mutants)) == {}


@pytest.mark.parametrize("mutmut,recheck,expected", [
    ("killed", "survived", "killed"),                 # mutmut's kill stands
    ("timeout", None, "timeout"),
    ("timeout", "killed", "timeout"),
    ("timeout", "survived", m.ALIVE_IN_RECHECK),      # it only ran out of CPU time: a slow survivor
    ("survived", "killed", m.KILLED_BY_RECHECK),      # a newer test kills a survivor
    ("no tests", "killed", m.KILLED_BY_RECHECK),
    ("not checked", "killed", m.KILLED_BY_RECHECK),
    ("not checked", "survived", m.ALIVE_IN_RECHECK),  # never run by mutmut, alive in the re-check: a survivor
    ("survived", "survived", "survived"),
    ("not checked", "timeout", "not checked"),        # a wall-clock timeout is not evidence either way
    ("not checked", "error-5", "not checked"),
    ("segfault", "survived", m.ALIVE_IN_RECHECK),     # any other mutmut status the re-check saw pass
])
def test_merging_recheck_verdicts_with_mutmuts(mutmut, recheck, expected):
    name = ADD.format(1)
    verdicts = {} if recheck is None else {name: recheck}
    assert m.merged({name: mutmut}, verdicts) == {name: expected}


def test_only_names_in_the_survivors_section_or_a_module_page_count_as_explained():
    text = textwrap.dedent("""\
        ## Proofs
        `kernel.step.x_a__mutmut_1` is mentioned elsewhere.
        ## Mutation survivors
        - `kernel.step.x_b__mutmut_2`: equivalent.
        ## Next section
        - `kernel.step.x_c__mutmut_3`
        """)
    assert m.explained(text) == {"kernel.step.x_b__mutmut_2"}
    assert m.explained("no section here `kernel.step.x_b__mutmut_2`") == set()


def test_the_summary_counts_recheck_kills_and_lists_unexplained_survivors(capsys):
    res = {"kernel.step.x_a__mutmut_1": "killed", "kernel.step.x_a__mutmut_2": m.KILLED_BY_RECHECK,
           "kernel.step.x_a__mutmut_3": "survived", "kernel.step.x_a__mutmut_4": m.ALIVE_IN_RECHECK,
           "kernel.step.x_a__mutmut_5": "not checked"}
    survived, unexplained = m.summary(res, {"kernel.step.x_a__mutmut_3"})
    assert survived == ["kernel.step.x_a__mutmut_3", "kernel.step.x_a__mutmut_4"]
    assert unexplained == ["kernel.step.x_a__mutmut_4"]
    out = capsys.readouterr().out
    assert "mutation score: 50.0% (2 killed of 4 run; 1 not run)" in out


def test_tests_that_killed_a_sibling_mutant_run_first_and_nothing_is_left_out():
    tests = ["t.py::a", "t.py::b", "t.py::c", "u.py::k"]
    assert m.killers_first(tests, ["t.py::c", "u.py::k", "v.py::z"]) == ["t.py::c", "u.py::k", "t.py::a", "t.py::b"]
    assert m.killers_first(tests, []) == tests


def test_a_forked_recheck_learns_the_killing_test_and_keeps_every_verdict(tmp_path):
    """Mutant 1 survives ``test_zero`` and dies to ``test_add``; mutant 3 (an import error) dies to whichever runs
    first. Learnt from mutant 1, ``test_add`` runs first for mutant 3. The verdicts are those of the plain order."""
    mutants = make_project(tmp_path)
    ran = tmp_path / "ran.txt"
    log = f"open({str(ran)!r}, 'a').write(os.environ.get('MUTANT_UNDER_TEST', '') + ' {{}}\\n')"
    (mutants / "tests" / "test_calc.py").write_text(
        "import os\nfrom pkg.calc import add\n\n\n"
        f"def test_zero():\n    {log.format('zero')}\n    assert add(0, 0) == 0\n\n\n"
        f"def test_add():\n    {log.format('add')}\n    assert add(2, 1) == 3\n")
    names = [ADD.format(1), ADD.format(2), ADD.format(3)]
    verdicts = m.recheck(str(tmp_path), names, ["tests/test_calc.py"], workers=1, timeout_s=120, forked=True)
    assert verdicts == {ADD.format(1): "killed", ADD.format(2): "survived", ADD.format(3): "killed"}
    order = [line.rsplit(" ", 1) for line in ran.read_text().splitlines()]   # the baseline run has no name
    assert [t for n, t in order if n == ADD.format(1)] == ["zero", "add"]
    assert [t for n, t in order if n == ADD.format(2)] == ["add", "zero"]          # every test, the killer first
    assert [t for n, t in order if n == ADD.format(3)] == ["add"]


def test_a_narrowed_recheck_runs_a_test_written_into_a_known_file_after_the_statistics(tmp_path):
    """The statistics know ``test_zero`` only, which mutant 1 (a - b) passes; ``test_add``, added to the same file
    later, kills it. Nothing says which functions a new test reaches, so it runs for every mutant."""
    mutants = make_project(tmp_path)
    (mutants / "tests" / "test_calc.py").write_text(
        "from pkg.calc import add\n\n\ndef test_zero():\n    assert add(0, 0) == 0\n\n\n"
        "def test_add():\n    assert add(2, 1) == 3\n")
    stats = {"tests_by_mangled_function_name": {"pkg.calc.x_add": ["tests/test_calc.py::test_zero"]},
             "duration_by_test": {"tests/test_calc.py::test_zero": 0.01}}
    (mutants / "mutmut-stats.json").write_text(json.dumps(stats))
    verdicts = m.recheck(str(tmp_path), [ADD.format(1), ADD.format(2)], ["tests/test_calc.py"], workers=1,
                         timeout_s=120, forked=True, narrow=True)
    assert verdicts == {ADD.format(1): "killed", ADD.format(2): "survived"}
