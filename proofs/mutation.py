"""``make mutation``: mutmut over kernel/ and models/, the score, and the survivors.

Runs ``mutmut run`` (bounded by MUTATION_TIMEOUT seconds, default 3600) then ``mutmut results --all true``, prints
per file the mutants generated and their outcomes, the score over the mutants that ran (killed / (killed +
survived + no tests), a timeout counting as killed) and every survivor, and compares the survivors with the
explained ones listed in docs/PROOFS.md ("Mutation survivors") and docs/mutation/<module>.md, each by its full
name in backticks. Exit status 1 if a survivor is unexplained or the run was cut short.

Environment:

* ``MUTATION_NAMES``: mutant names or globs, separated by spaces (``"kernel.step.* kernel.tables.*"``); only those
  are run and reported. Default: every mutant. Arguments on the command line do the same.
* ``MUTATION_CHILDREN``: mutmut workers (default 2).
* ``MUTATION_TIMEOUT``: seconds before the run is stopped and the figures marked partial (default 3600).
* ``MUTATION_REPORT_ONLY=1``: do not run mutmut, report the results already in ``mutants/``.

Re-checking (``python proofs/mutation.py --recheck TEST_PATH... [--names GLOB...] [--timeouts | --not-run] [--fork
[--narrow]]``): runs the given test files, which must lie in the selection, against every mutant that mutmut has
not killed (not run, survived, no tests; with ``--timeouts`` also mutmut's timeouts; with ``--not-run`` only the
mutants neither mutmut nor an earlier re-check has decided), one pytest run per mutant with
``MUTANT_UNDER_TEST`` set in ``mutants/``, ``MUTATION_CHILDREN`` at a time, each bounded by
``MUTATION_RECHECK_TIMEOUT`` seconds of wall clock (default 600) and ``MUTATION_RECHECK_MEMORY_MB`` of data
(default 4096), and appends each verdict to ``mutants/recheck.log``
with the hash of the mutated function. A mutant those tests kill is killed by the selection too; the report counts
it as killed (column "recheck") as long as its function is unchanged, counts a re-check survivor that mutmut never
ran as a survivor, and counts a mutmut timeout whose tests pass in the re-check (no CPU limit there) as a survivor
too. A timeout or an error of the re-check proves nothing and never replaces an earlier verdict. The verdicts are
tied to the function, not to the tests: after weakening a test, re-check again. It is how a campaign finishes the
mutants mutmut did not reach in its time: a file's own tests kill most mutants in a second or two, where mutmut runs
every selected test that reaches the function. ``--fork`` runs each worker as one interpreter that imports the tree
and the tests once and forks a child per mutant (the mutant files are megabytes: a fresh interpreter spends most of
its time importing them); ``--narrow`` then runs, of the given tests, only those that mutmut's coverage statistics
(``mutants/mutmut-stats.json``) say reach the mutant's function, fastest first, as mutmut does (a test file written
after the statistics is run whole); a mutant none of them reaches gets no verdict.

Needs in pyproject.toml ``[tool.mutmut]``: ``source_paths``, ``also_copy`` (proofs/, workcell/, docs/) and
``pytest_add_cli_args_test_selection`` (the test folders to run).
"""
from __future__ import annotations

import fnmatch
import inspect
import json
import os
import re
import subprocess
import sys
import tempfile
import threading
import time
import tomllib
from concurrent.futures import ThreadPoolExecutor

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
PROOFS_MD = os.path.join(ROOT, "docs", "PROOFS.md")
MODULE_PAGES = os.path.join(ROOT, "docs", "mutation")
STATUS = re.compile(r"^\s*(?P<name>[\w.\-]+__mutmut_\d+): (?P<status>.+?)\s*$")
NAME = re.compile(r"`([\w.\-]+__mutmut_\d+)`")
ALIVE = ("survived", "no tests", "survived (recheck)")   # a mutant no selected test reaches is alive too
DEAD = ("killed", "timeout", "killed (recheck)")
RECHECK_LOG = "recheck.log"
CONCLUSIVE = ("killed", "survived")
KILLED_BY_RECHECK = "killed (recheck)"
ALIVE_IN_RECHECK = "survived (recheck)"


def explained(text: str | None = None) -> set[str]:
    """Every full mutant name in backticks in docs/PROOFS.md's "## Mutation survivors" section and in the
    per-module pages docs/mutation/<module>.md (one page per source module, each survivor with its reason)."""
    if text is None:
        names = set()
        if os.path.exists(PROOFS_MD):
            names |= explained(open(PROOFS_MD, encoding="utf-8").read())
        if os.path.isdir(MODULE_PAGES):
            for page in sorted(os.listdir(MODULE_PAGES)):
                if page.endswith(".md"):
                    names |= set(NAME.findall(open(os.path.join(MODULE_PAGES, page), encoding="utf-8").read()))
        return names
    if "## Mutation survivors" not in text:
        return set()
    section = text.split("## Mutation survivors", 1)[1]
    section = re.split(r"^## ", section, maxsplit=1, flags=re.M)[0]
    return set(NAME.findall(section))


def results() -> dict[str, str]:
    p = subprocess.run([sys.executable, "-m", "mutmut", "results", "--all", "true"], capture_output=True,
                       text=True, cwd=ROOT)
    out = {}
    for line in p.stdout.splitlines():
        m = STATUS.match(line)
        if m:
            out[m["name"]] = m["status"]
    return out


def function_key(name: str) -> tuple[str, str]:
    """kernel.arbiter.xǁArbiterǁ_accept__mutmut_3 -> ("kernel/arbiter.py", "xǁArbiterǁ_accept")"""
    function = name.rsplit("__mutmut_", 1)[0].rpartition(".")[2]
    return module_of(name), function


def function_hashes(mutants_dir: str) -> dict[tuple[str, str], str]:
    """The hash mutmut keeps of every mutated function (``mutants/<file>.meta``); it changes with the function."""
    hashes = {}
    for folder, _, files in os.walk(mutants_dir):
        for f in files:
            if f.endswith(".py.meta"):
                path = os.path.relpath(os.path.join(folder, f[:-5]), mutants_dir).replace(os.sep, "/")
                with open(os.path.join(folder, f), encoding="utf-8") as fh:
                    for function, h in json.load(fh).get("hash_by_function_name", {}).items():
                        hashes[(path, function)] = h
    return hashes


def recheck_verdicts(mutants_dir: str) -> dict[str, str]:
    """The re-check log's last conclusive verdict (killed or survived) per mutant whose function still has the hash
    it had then; a timeout or an error proves nothing and does not replace an earlier verdict."""
    log = os.path.join(mutants_dir, RECHECK_LOG)
    if not os.path.exists(log):
        return {}
    hashes = function_hashes(mutants_dir)
    verdicts = {}
    with open(log, encoding="utf-8") as lines:
        for line in lines:
            parts = line.split()
            if len(parts) >= 3 and parts[0] in CONCLUSIVE and hashes.get(function_key(parts[1])) == parts[2]:
                verdicts[parts[1]] = parts[0]
    return verdicts


def merged(res: dict[str, str], verdicts: dict[str, str]) -> dict[str, str]:
    """mutmut's status, or the re-check's where mutmut did not kill: killed, or alive if mutmut never ran it. A
    mutmut timeout whose tests pass in the re-check (which has no CPU limit, only a wall clock) was a slow survivor,
    not a kill; so is a mutant of any other mutmut status (segfault, suspicious, ...) that the re-check saw pass."""
    out = dict(res)
    for name, status in res.items():
        verdict = verdicts.get(name)
        if status == "killed" or verdict is None:
            continue
        if verdict == "killed" and status != "timeout":
            out[name] = KILLED_BY_RECHECK
        elif verdict == "survived" and status not in ALIVE:
            out[name] = ALIVE_IN_RECHECK      # not run, a timeout, or any other mutmut status: a survivor now
    return out


# -x: the first failure decides. --tb=no: a failing test's traceback would be formatted from the mutant files, and
# pytest parses a frame's whole file to find its statement (seconds per frame on files of megabytes); the verdict is
# the exit code alone, so the text is not needed (4 times faster per killed mutant).
PYTEST_OPTIONS = ["-x", "-q", "--tb=no", "-p", "no:cacheprovider", "-o", "addopts="]


def memory_limit_bytes() -> int:
    """The data segment each re-check run may use (``MUTATION_RECHECK_MEMORY_MB``, default 4096). A mutant that
    turns a loop endless while it appends fills the memory in minutes, long before the wall clock stops it, and the
    kernel's out-of-memory killer then picks any large process of the machine; bounded, it fails with a
    MemoryError, which fails its test: a kill, as a timeout is for mutmut. A limit too small for the tests
    themselves would make every mutant a kill, so it is at least 256 MB (and the forked worker's run without a
    mutant must pass under it)."""
    text = os.environ.get("MUTATION_RECHECK_MEMORY_MB", "4096")
    if not text.isdigit() or int(text) < 256:
        raise ValueError(f"MUTATION_RECHECK_MEMORY_MB must be a whole number of megabytes >= 256, got {text!r}")
    return int(text) * 2 ** 20


# pytest in a fresh interpreter under the data limit (argv[1]); a preexec_fn is not safe in a threaded parent.
LIMITED_PYTEST = ("import resource, sys; limit = int(sys.argv.pop(1)); "
                  "resource.setrlimit(resource.RLIMIT_DATA, (limit, limit)); import pytest; "
                  "sys.exit(int(pytest.main(sys.argv[1:])))")


def recheck_one(mutants_dir: str, name: str, tests: list[str], timeout_s: float) -> str:
    """killed (the tests fail or cannot be collected with the mutant on), survived, or an error / timeout that
    proves nothing. pytest's exit codes: 0 passed, 1 failed, 2 interrupted (e.g. a collection error), 5 no tests."""
    env = dict(os.environ, MUTANT_UNDER_TEST=name)
    env.pop("PYTHONDONTWRITEBYTECODE", None)     # the mutant files are megabytes: compiling them costs seconds
    try:
        rc = subprocess.run([sys.executable, "-c", LIMITED_PYTEST, str(memory_limit_bytes()), *PYTEST_OPTIONS,
                             *tests], cwd=mutants_dir, env=env, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL,
                            timeout=timeout_s).returncode
    except subprocess.TimeoutExpired:
        return "timeout"
    return {0: "survived", 1: "killed", 2: "killed"}.get(rc, f"error-{rc}")


def killers_first(tests: list[str], killers: list[str]) -> list[str]:
    """``tests`` with the tests that killed earlier mutants of the same function moved to the front, most recent
    first. Only the order changes: a survivor still runs every test, so no verdict depends on it. (pytest keeps the
    order of node ids, but folds an id into a file given whole, so the worker expands files into ids first.)"""
    ids = set(tests)
    front = [k for k in killers if k in ids]
    return front + [t for t in tests if t not in front]


# The forked re-check: one interpreter per worker imports pytest, the mutated tree and the tests once (a
# collection run), then forks a child per mutant that makes it the active mutant and runs the tests; the verdict is
# the child's pytest exit code, as in ``recheck_one``. The mutant files are megabytes, so a fresh interpreter per
# mutant spends most of its time importing; a fork does not. Each child is bounded by the same wall clock. The
# worker's script is ``killers_first``'s source followed by this.
FORK_WORKER = r"""
import json, os, resource, signal, sys, time
with open(sys.argv[1], encoding="utf-8") as job_file:
    args = json.load(job_file)
sys.path.insert(0, os.getcwd())
import pytest
try:
    from mutmut.mutation.trampoline import set_mutant_under_test
except ImportError:                                 # a tree that reads MUTANT_UNDER_TEST itself
    def set_mutant_under_test(name):
        os.environ["MUTANT_UNDER_TEST"] = name
try:
    from hypothesis import Phase, settings
except ImportError:
    pass
else:               # a failing example is a kill: shrinking it or saving it would cost time and change no verdict
    settings.register_profile("mutation-recheck", phases=[Phase.explicit, Phase.generate], database=None)
    settings.load_profile("mutation-recheck")
OPTIONS = args["options"]
KILLERS = {}                                        # function -> the tests that killed its mutants, newest first
class FirstFailure:
    def __init__(self, fd):
        self.fd = fd
    def pytest_runtest_logreport(self, report):
        if report.failed and self.fd is not None:
            os.write(self.fd, report.nodeid.encode("utf-8"))
            os.close(self.fd)
            self.fd = None
def run(name, tests):
    function = name.rsplit("__mutmut_", 1)[0]
    read_end, write_end = os.pipe()
    pid = os.fork()
    if pid == 0:
        rc = 99
        try:
            os.close(read_end)
            resource.setrlimit(resource.RLIMIT_DATA, (args["memory"], args["memory"]))   # see memory_limit_bytes
            set_mutant_under_test(name)
            devnull = os.open(os.devnull, os.O_WRONLY)
            os.dup2(devnull, 1)
            os.dup2(devnull, 2)
            ordered = killers_first([i for t in tests for i in IDS_OF_FILE.get(t, [t])], KILLERS.get(function, []))
            rc = int(pytest.main(OPTIONS + ordered, plugins=[FirstFailure(write_end)]))
        finally:
            os._exit(rc)
    os.close(write_end)
    deadline = time.monotonic() + args["timeout"]
    while True:
        done, status = os.waitpid(pid, os.WNOHANG)
        if done:
            rc = os.waitstatus_to_exitcode(status)
            killer = os.read(read_end, 65536).decode("utf-8")
            os.close(read_end)
            if killer and rc == 1:
                KILLERS[function] = [killer] + [k for k in KILLERS.get(function, []) if k != killer][:4]
            return {0: "survived", 1: "killed", 2: "killed"}.get(rc, "error-%d" % rc)
        if time.monotonic() > deadline:
            os.kill(pid, signal.SIGKILL)
            os.waitpid(pid, 0)
            os.close(read_end)
            return "timeout"
        time.sleep(0.01)
devnull = os.open(os.devnull, os.O_WRONLY)
saved = os.dup(1)
os.dup2(devnull, 1)
class Collected:
    def pytest_collection_finish(self, session):
        for item in session.items:
            IDS_OF_FILE.setdefault(item.nodeid.split("::")[0], []).append(item.nodeid)
IDS_OF_FILE = {}
pytest.main(["--collect-only"] + OPTIONS + args["files"], plugins=[Collected()])   # import everything once
os.dup2(saved, 1)
print("baseline", run("", args["files"]), flush=True)
KNOWN = set(args["known"] or ())
NEW_TESTS = [i for ids in IDS_OF_FILE.values() for i in ids if args["known"] is not None and i not in KNOWN]
for name, tests in args["jobs"]:
    given = set(i for t in tests for i in IDS_OF_FILE.get(t, [t]))
    tests = tests + [i for i in NEW_TESTS if i not in given]   # new tests in a known file: reach unknown, run them
    print(run(name, tests) if tests else "unreached", name, flush=True)
"""


def covering_tests(mutants_dir: str, tests: list[str]):
    """mutant name -> the node ids of ``tests`` that reach its function in mutmut's coverage statistics
    (``mutants/mutmut-stats.json``), fastest first; a test file the statistics do not know (written after them) is
    given whole, and the worker adds every test of a known file that the statistics do not know (one written into
    that file after them), since nothing says which functions it reaches. None if there are no statistics."""
    path = os.path.join(mutants_dir, "mutmut-stats.json")
    if not os.path.exists(path):
        return None
    with open(path, encoding="utf-8") as f:
        stats = json.load(f)
    by_function, duration = stats.get("tests_by_mangled_function_name", {}), stats.get("duration_by_test", {})
    if not by_function:
        return None
    files = [os.path.normpath(t) for t in tests]
    known = {os.path.normpath(t.split("::")[0]) for ts in by_function.values() for t in ts}
    unknown_files = [t for t in tests if os.path.normpath(t) not in known]

    def chosen(name: str) -> list[str]:
        reach = by_function.get(name.rsplit("__mutmut_", 1)[0], ())
        ids = [t for t in reach if any(os.path.normpath(t.split("::")[0]) == f or
                                       os.path.normpath(t.split("::")[0]).startswith(f + os.sep) for f in files)]
        return sorted(ids, key=lambda t: (duration.get(t, 0.0), t)) + unknown_files
    chosen.known_ids = sorted({t for ts in by_function.values() for t in ts})   # a test not among them is new
    return chosen


def recheck_forked(mutants_dir: str, names: list[str], tests: list[str], timeout_s: float, narrow: bool = False):
    """Yield (name, verdict) for each mutant of ``names``, run in one forking worker; raise if the tests do not pass
    without a mutant. ``narrow``: run, of ``tests``, only those mutmut's statistics say reach the mutant's function
    (as mutmut does); a mutant none of them reaches is left out (no verdict)."""
    chosen = covering_tests(mutants_dir, tests) if narrow else None
    jobs = [(n, chosen(n) if chosen else list(tests)) for n in names]
    known = chosen.known_ids if chosen else None
    with tempfile.NamedTemporaryFile("w", suffix=".json", delete=False, encoding="utf-8") as job_file:
        json.dump(dict(files=tests, jobs=jobs, known=known, timeout=timeout_s, options=PYTEST_OPTIONS,
                       memory=memory_limit_bytes()),
                  job_file)                           # too long for argv
    script = inspect.getsource(killers_first) + FORK_WORKER   # the worker orders each mutant's tests killers first
    proc = subprocess.Popen([sys.executable, "-c", script, job_file.name],
                            cwd=mutants_dir, env={k: v for k, v in os.environ.items()
                                                  if k not in ("PYTHONDONTWRITEBYTECODE", "MUTANT_UNDER_TEST")},
                            stdout=subprocess.PIPE, stderr=subprocess.DEVNULL, text=True)
    try:
        first = proc.stdout.readline().split()
        if first != ["baseline", "survived"]:
            raise RuntimeError(f"the tests do not pass without a mutant ({' '.join(first[1:]) or 'no answer'}): "
                               f"{' '.join(tests)}")
        for line in proc.stdout:
            verdict, name = line.split()
            if verdict != "unreached":                 # no given test reaches it: no verdict
                yield name, verdict
    finally:
        proc.kill()
        proc.wait()
        os.unlink(job_file.name)


def recheck(root: str, names: list[str], tests: list[str], workers: int = 2, timeout_s: float = 600.0,
            forked: bool = False, narrow: bool = False) -> dict:
    """Run ``tests`` against each mutant in ``names`` (in ``root``/mutants); append the verdicts to the log.
    ``forked``: in ``workers`` forking workers (``FORK_WORKER``) instead of one interpreter per mutant; ``narrow``
    (forked only): only the tests that reach the mutant's function."""
    mutants_dir = os.path.join(root, "mutants")
    hashes = function_hashes(mutants_dir)
    unknown = [n for n in names if function_key(n) not in hashes]
    if unknown:
        raise RuntimeError(f"no mutmut hash for the function of {unknown[0]} (and {len(unknown) - 1} more): "
                           "run mutmut once to generate the mutants")
    if forked:
        shares = [names[i::workers] for i in range(workers)]
        def runs(share):
            return recheck_forked(mutants_dir, share, tests, timeout_s, narrow) if share else iter(())
    else:
        baseline = recheck_one(mutants_dir, "", tests, timeout_s)
        if baseline != "survived":
            raise RuntimeError(f"the tests do not pass without a mutant ({baseline}): {' '.join(tests)}")
        shares = [[n] for n in names]
        def runs(share):
            return iter([(share[0], recheck_one(mutants_dir, share[0], tests, timeout_s))])
    verdicts, lock = {}, threading.Lock()
    with open(os.path.join(mutants_dir, RECHECK_LOG), "a", encoding="utf-8") as log:
        def record(share):
            for name, verdict in runs(share):      # each verdict is logged as it comes: a stopped run keeps them
                with lock:
                    verdicts[name] = verdict
                    log.write(f"{verdict} {name} {hashes[function_key(name)]} {','.join(tests)}\n")
                    log.flush()
        with ThreadPoolExecutor(max_workers=workers) as pool:
            list(pool.map(record, shares))
    return verdicts


def selected(name: str, patterns: list[str]) -> bool:
    return not patterns or any(name == p or fnmatch.fnmatch(name, p) for p in patterns)


def module_of(name: str) -> str:
    """kernel.step.x_zone_of__mutmut_3 -> kernel/step.py"""
    parts = name.split(".")
    return "/".join(parts[:2]) + ".py"


def summary(res: dict[str, str], known: set[str]) -> tuple[list[str], list[str]]:
    """Print the table and the survivors; return (survivors, unexplained)."""
    per_file: dict[str, dict[str, int]] = {}
    for name, status in res.items():
        row = per_file.setdefault(module_of(name), {})
        row[status] = row.get(status, 0) + 1
    print(f"{'file':28} {'mutants':>7} {'killed':>7} {'timeout':>7} {'recheck':>7} {'survived':>8} {'no tests':>8} "
          f"{'not run':>7}")
    for path, row in sorted(per_file.items()):
        print(f"{path:28} {sum(row.values()):7} {row.get('killed', 0):7} {row.get('timeout', 0):7} "
              f"{row.get(KILLED_BY_RECHECK, 0):7} {row.get('survived', 0) + row.get(ALIVE_IN_RECHECK, 0):8} "
              f"{row.get('no tests', 0):8} {row.get('not checked', 0):7}")
    counts: dict[str, int] = {}
    for status in res.values():
        counts[status] = counts.get(status, 0) + 1
    killed = sum(counts.get(s, 0) for s in DEAD)
    survived = sorted(n for n, s in res.items() if s in ALIVE)
    tested = killed + len(survived)
    score = 100.0 * killed / tested if tested else 0.0
    print(f"mutants: {len(res)}  " + "  ".join(f"{k}: {v}" for k, v in sorted(counts.items())))
    print(f"mutation score: {score:.1f}% ({killed} killed of {tested} run; {counts.get('not checked', 0)} not run)")
    unexplained = [n for n in survived if n not in known]
    for n in survived:
        print(f"  {res[n]}: {n}{'' if n in known else '   <- unexplained'}")
    print(f"survivors: {len(survived)}, explained in docs/PROOFS.md: {len(survived) - len(unexplained)}, "
          f"unexplained: {len(unexplained)}")
    return survived, unexplained


def selection() -> list[str]:
    """The test paths of ``[tool.mutmut] pytest_add_cli_args_test_selection`` in pyproject.toml."""
    with open(os.path.join(ROOT, "pyproject.toml"), "rb") as f:
        return tomllib.load(f)["tool"]["mutmut"]["pytest_add_cli_args_test_selection"]


def in_selection(test: str, chosen: list[str]) -> bool:
    path = os.path.normpath(test)
    return any(path == os.path.normpath(c) or path.startswith(os.path.normpath(c) + os.sep) for c in chosen)


def recheck_main(argv: list[str]) -> int:
    usage = ("usage: python proofs/mutation.py --recheck TEST_PATH... [--names GLOB...] [--timeouts | --not-run] "
             "[--fork [--narrow]]")
    flags = ("--timeouts", "--not-run", "--fork", "--narrow")
    with_timeouts, not_run, forked, narrow = (f in argv for f in flags)
    argv = [a for a in argv if a not in flags]
    if with_timeouts and not_run:
        print(f"--timeouts and --not-run exclude each other\n{usage}", file=sys.stderr)
        return 2
    if narrow and not forked:
        print(f"--narrow needs --fork\n{usage}", file=sys.stderr)
        return 2
    tests, patterns = argv, []
    if "--names" in argv:
        i = argv.index("--names")
        tests, patterns = argv[:i], argv[i + 1:]
        if not patterns:
            print(f"--names needs at least one name or glob\n{usage}", file=sys.stderr)
            return 2
    chosen = selection()
    outside = [t for t in tests if not in_selection(t, chosen)]
    if not tests or outside:
        print(f"{'not in the mutmut test selection: ' + ' '.join(outside) if outside else usage}", file=sys.stderr)
        return 2
    res = merged(results(), recheck_verdicts(os.path.join(ROOT, "mutants")))
    done = ("killed", KILLED_BY_RECHECK) if with_timeouts else DEAD
    todo = sorted(n for n, s in res.items() if (s == "not checked" if not_run else s not in done)
                  and selected(n, patterns))
    print(f"re-checking {len(todo)} mutants with {' '.join(tests)}")
    verdicts = recheck(ROOT, todo, tests, int(os.environ.get("MUTATION_CHILDREN", "2")),
                       float(os.environ.get("MUTATION_RECHECK_TIMEOUT", "600")), forked, narrow)
    counts: dict[str, int] = {}
    for v in verdicts.values():
        counts[v] = counts.get(v, 0) + 1
    print("  ".join(f"{k}: {v}" for k, v in sorted(counts.items())))
    return 1 if todo and not any(v in CONCLUSIVE for v in verdicts.values()) else 0


def main(argv: list[str]) -> int:
    if argv[:1] == ["--recheck"]:
        return recheck_main(argv[1:])
    patterns = argv or os.environ.get("MUTATION_NAMES", "").split()
    timeout = int(os.environ.get("MUTATION_TIMEOUT", "3600"))
    children = os.environ.get("MUTATION_CHILDREN", "2")
    t0 = time.perf_counter()
    finished = True
    if os.environ.get("MUTATION_REPORT_ONLY") != "1":
        try:
            subprocess.run([sys.executable, "-m", "mutmut", "run", "--max-children", children, *patterns], cwd=ROOT,
                           timeout=timeout)
        except subprocess.TimeoutExpired:
            finished = False
            print(f"mutmut stopped after {timeout}s (MUTATION_TIMEOUT); the figures below are partial")
    res = merged(results(), recheck_verdicts(os.path.join(ROOT, "mutants")))
    res = {n: s for n, s in res.items() if selected(n, patterns)}
    _, unexplained = summary(res, explained())
    print(f"{time.perf_counter() - t0:.0f}s" + ("" if finished else " [partial]"))
    return 1 if unexplained or not finished else 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
