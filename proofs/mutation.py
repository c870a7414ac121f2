"""``make mutation``: mutmut over kernel/ and models/, the score, and the survivors.

Runs ``mutmut run`` (bounded by MUTATION_TIMEOUT seconds, default 3600) then ``mutmut results --all true``, prints
the score (killed / (killed + survived + timeouts counted as killed)) and every survivor, and compares the
survivors with the explained ones listed in docs/PROOFS.md ("Mutation survivors"). Exit status 1 if a survivor is
unexplained. Needs in pyproject.toml ``[tool.mutmut]``: ``source_paths``, ``also_copy`` (proofs/, workcell/,
docs/) and ``pytest_add_cli_args_test_selection`` (the test folders to run).
"""
from __future__ import annotations

import os
import re
import subprocess
import sys
import time

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
PROOFS_MD = os.path.join(ROOT, "docs", "PROOFS.md")
STATUS = re.compile(r"^\s*(?P<name>[\w.\-]+__mutmut_\d+): (?P<status>.+?)\s*$")


def explained() -> set[str]:
    if not os.path.exists(PROOFS_MD):
        return set()
    text = open(PROOFS_MD, encoding="utf-8").read()
    section = text.split("## Mutation survivors", 1)[-1] if "## Mutation survivors" in text else ""
    return set(re.findall(r"`([\w.\-]+__mutmut_\d+)`", section))


def results() -> dict[str, str]:
    p = subprocess.run([sys.executable, "-m", "mutmut", "results", "--all", "true"], capture_output=True,
                       text=True, cwd=ROOT)
    out = {}
    for line in p.stdout.splitlines():
        m = STATUS.match(line)
        if m:
            out[m["name"]] = m["status"]
    return out


def main() -> int:
    timeout = int(os.environ.get("MUTATION_TIMEOUT", "3600"))
    children = os.environ.get("MUTATION_CHILDREN", str(os.cpu_count() or 2))
    t0 = time.perf_counter()
    finished = True
    try:
        subprocess.run([sys.executable, "-m", "mutmut", "run", "--max-children", children], cwd=ROOT,
                       timeout=timeout)
    except subprocess.TimeoutExpired:
        finished = False
        print(f"mutmut stopped after {timeout}s (MUTATION_TIMEOUT); the figures below are partial")
    res = results()
    counts: dict[str, int] = {}
    for status in res.values():
        counts[status] = counts.get(status, 0) + 1
    killed = counts.get("killed", 0) + counts.get("timeout", 0)
    # a mutant no selected test reaches ("no tests") is as alive as a survivor: it counts against the score
    survived = sorted(n for n, s in res.items() if s in ("survived", "no tests"))
    tested = killed + len(survived)
    score = 100.0 * killed / tested if tested else 0.0
    print(f"mutants: {len(res)}  " + "  ".join(f"{k}: {v}" for k, v in sorted(counts.items())))
    print(f"mutation score: {score:.1f}% ({killed} killed of {tested} tested) in {time.perf_counter() - t0:.0f}s"
          + ("" if finished else " [partial]"))
    known = explained()
    unexplained = [n for n in survived if n not in known]
    for n in survived:
        print(f"  {res[n]}: {n}{'' if n in known else '   <- unexplained'}")
    print(f"survivors: {len(survived)}, explained in docs/PROOFS.md: {len(survived) - len(unexplained)}, "
          f"unexplained: {len(unexplained)}")
    return 1 if unexplained or not finished else 0


if __name__ == "__main__":
    sys.exit(main())
