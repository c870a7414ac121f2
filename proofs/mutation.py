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

Needs in pyproject.toml ``[tool.mutmut]``: ``source_paths``, ``also_copy`` (proofs/, workcell/, docs/) and
``pytest_add_cli_args_test_selection`` (the test folders to run).
"""
from __future__ import annotations

import fnmatch
import os
import re
import subprocess
import sys
import time

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
PROOFS_MD = os.path.join(ROOT, "docs", "PROOFS.md")
MODULE_PAGES = os.path.join(ROOT, "docs", "mutation")
STATUS = re.compile(r"^\s*(?P<name>[\w.\-]+__mutmut_\d+): (?P<status>.+?)\s*$")
NAME = re.compile(r"`([\w.\-]+__mutmut_\d+)`")
ALIVE = ("survived", "no tests")          # a mutant no selected test reaches is as alive as a survivor
DEAD = ("killed", "timeout")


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
    print(f"{'file':28} {'mutants':>7} {'killed':>7} {'timeout':>7} {'survived':>8} {'no tests':>8} {'not run':>7}")
    for path, row in sorted(per_file.items()):
        print(f"{path:28} {sum(row.values()):7} {row.get('killed', 0):7} {row.get('timeout', 0):7} "
              f"{row.get('survived', 0):8} {row.get('no tests', 0):8} {row.get('not checked', 0):7}")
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


def main(argv: list[str]) -> int:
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
    res = {n: s for n, s in results().items() if selected(n, patterns)}
    _, unexplained = summary(res, explained())
    print(f"{time.perf_counter() - t0:.0f}s" + ("" if finished else " [partial]"))
    return 1 if unexplained or not finished else 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
