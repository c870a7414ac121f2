"""The planted-fault campaign: each fault in its own temporary copy, the proofs and the tests run against it.

Verdicts per fault, for the proofs and for the tests separately:

* ``caught``: the proof units (or test files) that execute the faulted function fail on it;
* ``missed``: they all pass; ``unreached``: none executes the function (so none can fail on it);
* ``timeout`` / ``error``: inconclusive, never counted as caught.

Overall: ``proofs`` (caught by the proofs), ``tests only``, ``neither``, ``inconclusive`` (not caught by either and
one of them timed out or erred), ``site not found`` (the catalogue points at code that is not there). The campaign
fails (exit status 1) on any fault caught by neither, inconclusive or whose site is not found; faults caught by the
tests only are listed.
"""
from __future__ import annotations

import fnmatch
import json
import os
import signal
import subprocess
import tempfile
import time
from collections import Counter
from concurrent.futures import ThreadPoolExecutor, as_completed
from dataclasses import asdict, dataclass

from proofs.faults import reach as R
from proofs.faults.sites import DEFAULT_OPERATORS, KINDS, Catalogue, Fault, SiteNotFound, generate, load_catalogue

HERE = os.path.dirname(os.path.abspath(__file__))
ROOT = os.path.dirname(os.path.dirname(HERE))
CATALOGUE = os.path.join(HERE, "catalogue.toml")
CONCLUSIVE_FAIL = {"caught"}
ARGUED_NOT_RUN = "argued, not run"


@dataclass
class Result:
    fault: Fault
    proofs: str = ""              # caught / missed / unreached / timeout / error / site not found
    tests: str = ""
    proofs_by: str = ""           # the unit that failed
    tests_by: str = ""            # the test that failed (pytest's first failure line)
    units: int = 0
    files: int = 0
    seconds: float = 0.0
    note: str = ""

    @property
    def verdict(self) -> str:
        if "site not found" in (self.proofs, self.tests):
            return "site not found"
        if self.proofs == ARGUED_NOT_RUN:
            return "equivalent (argued)"
        if self.proofs == "caught":
            return "proofs"
        if self.tests == "caught":
            return "tests only"
        if self.proofs in ("timeout", "error", "excluded") or \
                self.tests in ("timeout", "error", "not run", "excluded"):
            return "inconclusive"
        return "equivalent (argued)" if self.fault.equivalent else "neither"

    def to_json(self) -> dict:
        d = asdict(self)
        d["fault"] = asdict(self.fault)
        d["verdict"] = self.verdict
        return d


def run_bounded(cmd: list[str], cwd: str, env: dict, timeout: float) -> tuple[object, str]:
    """(exit status or "timeout", the output's tail); on a timeout the whole process group is killed."""
    proc = subprocess.Popen(cmd, cwd=cwd, env=env, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True,
                            start_new_session=True)
    try:
        out, _ = proc.communicate(timeout=timeout)
        return proc.returncode, out[-4000:]
    except subprocess.TimeoutExpired:
        os.killpg(proc.pid, signal.SIGKILL)
        out, _ = proc.communicate()
        return "timeout", (out or "")[-4000:]


def all_faults(cat: Catalogue, root: str, operators=DEFAULT_OPERATORS, origin: str = "all") -> list[Fault]:
    """The hand-written faults, then the generated ones of every registered function (once per function, naming
    every requirement the registry lists it under). A registered function that is not there raises."""
    out = list(cat.hand) if origin in ("all", "hand") else []
    sources: dict[str, str] = {}
    if origin in ("all", "generated"):
        for (module, function), reqs in cat.reqs_of().items():
            with open(os.path.join(root, module), encoding="utf-8") as f:
                source = sources[module] = f.read()
            try:
                out += generate(module, source, function, reqs, operators)
            except SiteNotFound as exc:
                raise SiteNotFound(f"registry: {module}:{function}: {exc}") from None
        out = cat.argue(out, sources)
    return out


def select(faults: list[Fault], patterns: list[str]) -> list[Fault]:
    if not patterns:
        return faults
    return [f for f in faults if any(fnmatch.fnmatch(f.id, p) or fnmatch.fnmatch(f.site, p) or p in f.reqs
                                     for p in patterns)]


def ordered(names: dict, reached: str, catches: dict | None = None) -> list[str]:
    """The units (or files) that executed the function: those that caught most faults before first (from the
    journal of earlier runs), then quickest first; the run stops at the first that fails."""
    catches = catches or {}
    return sorted((n for n, r in names.items() if reached in r["reached"]),
                  key=lambda n: (-catches.get(n, 0), names[n]["seconds"], n))


def narrowed(units: list[str], names: dict, stmt_keys: set[str] | None) -> list[str]:
    """The units (already chosen by function) narrowed to those that executed a statement the fault changes; a
    drift-check unit that executed them only inside some blocks of its points runs those blocks alone
    (``enum:<part>:<profile>@3,17``). Without statement keys, or for a unit measured by function only, the unit runs
    whole. Sound because the kernel keeps no state between calls: a point whose decision never executed a changed
    statement decides the same with the fault (docs/FAULTS.md, "Statement reach")."""
    if stmt_keys is None:
        return units
    out = []
    for unit in units:
        stmts = names[unit].get("stmts")
        if stmts is None:
            out.append(unit)
            continue
        blocks = set().union(*(stmts.get(k, ()) for k in stmt_keys))
        if not blocks:
            continue
        if "-" in blocks or not unit.startswith("enum:"):
            out.append(unit)
        else:
            out.append(unit + "@" + ",".join(sorted(blocks, key=int)))
    return out


def catch_history(journal: str) -> dict[str, int]:
    """unit -> how many faults it caught in the runs recorded in ``journal`` (a JSON line per fault)."""
    counts: dict[str, int] = {}
    if journal and os.path.exists(journal):
        with open(journal, encoding="utf-8") as f:
            for line in f:
                try:
                    by = json.loads(line).get("proofs_by", "")
                except ValueError:
                    continue
                if by and not by.startswith("exit"):
                    counts[by] = counts.get(by, 0) + 1
    return counts


def first_failure(output: str, proofs: bool) -> str:
    for line in output.splitlines():
        if proofs and line.startswith("failed "):
            return line.split()[1]
        if not proofs and (line.startswith("FAILED ") or line.startswith("ERROR ")):
            return line.split()[1].split(" - ")[0]
    return ""


def run_fault(fault: Fault, root: str, project: dict, reach: dict, timeouts: tuple[float, float],
              tests_always: bool = True, catches: dict | None = None) -> Result:
    """Plant one fault in a copy, run the proof units that execute its function (stopping at the first that
    fails) and, unless the proofs caught it and ``tests_always`` is False, the test files that execute it."""
    t0 = time.perf_counter()
    result = Result(fault)
    with tempfile.TemporaryDirectory(prefix="fault-") as tmp:
        copy = os.path.join(tmp, "project")
        os.makedirs(copy)
        R.copy_tree(root, copy, project["copy"])
        path = os.path.join(copy, fault.module)
        try:
            with open(path, encoding="utf-8") as f:
                source = f.read()
            changed = fault.apply(source)
            key = R.probe_key(fault.module, fault.function, source)
        except (SiteNotFound, OSError, SyntaxError) as exc:
            result.proofs = result.tests = "site not found"
            result.note = str(exc)
            return result
        with open(path, "w", encoding="utf-8") as f:
            f.write(changed)
        env = R.environment(copy)
        units = narrowed(ordered(reach["units"], key, catches), reach["units"],
                         R.changed_statements(fault.module, source, changed, fault.function))
        if "tests_by_module" in reach:          # static: every test file that can import the faulted module
            files = list(reach["tests_by_module"].get(fault.module, ()))
        else:
            files = None if reach.get("tests") is None else ordered(reach["tests"], key)
        result.units, result.files = len(units), len(files or ())
        if not units:
            result.proofs = "excluded" if key in reach.get("excluded_keys", ()) else "unreached"
        else:
            rc, out = run_bounded(R.command(project["proof_units"]) + units, copy, env, timeouts[0])
            result.proofs = "timeout" if rc == "timeout" else ("missed" if rc == 0 else "caught")
            result.proofs_by = first_failure(out, True) or ("" if rc in (0, "timeout") else f"exit {rc}")
        if result.proofs == "caught" and not tests_always:
            result.tests = "not needed"
        elif files is None:
            result.tests = "not run"
        elif not files:
            result.tests = "excluded" if key in reach.get("excluded_test_keys", ()) else "unreached"
        else:
            rc, out = run_bounded(R.pytest_command(files), copy, env, timeouts[1])
            result.tests = {"timeout": "timeout", 0: "missed", 1: "caught", 2: "caught", 5: "missed"}.get(rc, "error")
            result.tests_by = first_failure(out, False)
            if result.tests == "caught" and "tests_by_module" in reach:
                # the files were chosen by imports and never run on the unfaulted code: the failing test must
                # pass there, or it caught nothing
                target = result.tests_by or files[0]
                rc0, out0 = run_bounded(R.pytest_command([target]), root, R.environment(root), timeouts[1])
                if rc0 != 0:
                    result.tests = "error"
                    result.note = f"{target} fails on the unfaulted code too (exit {rc0}): {out0[-200:]}"
            if result.tests == "error" and not result.note:
                result.note = f"pytest exit {rc}: {out[-300:]}"
    result.seconds = round(time.perf_counter() - t0, 1)
    return result


def baseline_failures(reach: dict) -> list[str]:
    return ([f"proof unit {n}: {r['rc']}" for n, r in sorted(reach["units"].items()) if r["rc"] != 0]
            + [f"test file {n}: {r['rc']}" for n, r in sorted((reach["tests"] or {}).items())
               if r["rc"] not in (0, 5)])


def exclude_failing(reach: dict) -> dict:
    """Leave out the units and files that fail without a fault; a fault only they execute is then "excluded"
    (inconclusive), never "unreached"."""
    tests = None if reach["tests"] is None else {n: r for n, r in reach["tests"].items() if r["rc"] in (0, 5)}
    excluded = {key for r in reach["units"].values() if r["rc"] != 0 for key in r["reached"]}
    excluded_tests = {key for r in (reach["tests"] or {}).values() if r["rc"] not in (0, 5) for key in r["reached"]}
    return dict(reach, units={n: r for n, r in reach["units"].items() if r["rc"] == 0}, tests=tests,
                excluded_keys=sorted(excluded), excluded_test_keys=sorted(excluded_tests))


def line_of(i: int, n: int, r: Result) -> str:
    def part(verdict, by, count):
        text = verdict + (f" ({by})" if by else "")
        return text + (f" [{count}]" if count else "")
    return (f"[{i:>4}/{n}] {r.verdict:<14} proofs: {part(r.proofs, r.proofs_by, r.units):<46} "
            f"tests: {part(r.tests, r.tests_by, r.files):<60} {','.join(r.fault.reqs):<8} {r.fault.id}: "
            f"{r.fault.what} ({r.seconds:.0f}s)" + (f"  -- {r.note}" if r.note else ""))


def argued_result(fault: Fault, root: str) -> Result:
    """An argued-equivalent fault, listed with its argument and not run: running it can only confirm that nothing
    catches it, at the cost of every unit and every test that reaches it (about half an hour each here). It is
    still planted (in memory), so that an argument whose site has gone is reported, not listed."""
    try:
        with open(os.path.join(root, fault.module), encoding="utf-8") as f:
            fault.apply(f.read())
    except (SiteNotFound, OSError, SyntaxError) as exc:
        return Result(fault, proofs="site not found", tests="site not found", note=str(exc))
    return Result(fault, proofs=ARGUED_NOT_RUN, tests=ARGUED_NOT_RUN,
                  note="argued equivalent in the catalogue; --run-argued runs it")


def run(faults: list[Fault], root: str, project: dict, reach: dict, workers: int = 2,
        timeouts: tuple[float, float] = (1500, 1500), log=print, journal: str | None = None,
        tests_always: bool = True, run_argued: bool = False) -> list[Result]:
    """Run every fault (an argued-equivalent one only with ``run_argued``); each result is printed, and appended to
    ``journal`` (JSON lines) as soon as it is known, so that an interrupted campaign keeps what it found. The proof
    units that caught most faults in the journal's earlier runs go first."""
    results: list[Result] = []
    catches = catch_history(journal)
    with ThreadPoolExecutor(max_workers=workers) as pool:
        futures = {pool.submit(argued_result, f, root) if f.equivalent and not run_argued else
                   pool.submit(run_fault, f, root, project, reach, timeouts, tests_always, catches): f
                   for f in faults}
        for future in as_completed(futures):
            r = future.result()
            results.append(r)
            log(line_of(len(results), len(faults), r))
            if journal:
                with open(journal, "a", encoding="utf-8") as f:
                    f.write(json.dumps(r.to_json()) + "\n")
    order = {f.id: i for i, f in enumerate(faults)}
    return sorted(results, key=lambda r: order[r.fault.id])


VERDICTS = ("proofs", "tests only", "neither", "inconclusive", "site not found", "equivalent (argued)")


def table(results: list[Result], key) -> list[tuple[str, Counter]]:
    groups: dict[str, Counter] = {}
    for r in results:
        for k in key(r):
            groups.setdefault(k, Counter())[r.verdict] += 1
    return sorted(groups.items())


def summary_lines(results: list[Result], markdown: bool = False) -> list[str]:
    def row(name, c):
        cells = [str(sum(c.values()))] + [str(c.get(v, 0)) for v in VERDICTS]
        return f"| {name} | " + " | ".join(cells) + " |" if markdown else f"{name:<22}" + "".join(
            f"{x:>15}" for x in cells)
    head = ["faults"] + list(VERDICTS)
    out = []
    for title, key in (("origin", lambda r: [r.fault.origin]), ("kind", lambda r: [r.fault.kind]),
                       ("requirement", lambda r: list(r.fault.reqs)), ("module", lambda r: [r.fault.module])):
        if markdown:
            out += [f"| {title} | " + " | ".join(head) + " |", "|---" * (len(head) + 1) + "|"]
        else:
            out.append(f"{title:<22}" + "".join(f"{h:>15}" for h in head))
        out += [row(name, c) for name, c in table(results, key)]
        total = Counter(r.verdict for r in results)
        out.append(row("**all**" if markdown else "all", total))
        out.append("")
    return out


def fault_rows(results: list[Result]) -> list[str]:
    """One Markdown row per fault: what it is, where, and who caught it (for docs/PROOFS.md)."""
    out = ["| fault | req | kind | site | verdict | proofs | tests |", "|---|---|---|---|---|---|---|"]
    for r in results:
        proofs = r.proofs + (f" (`{r.proofs_by}`)" if r.proofs_by else "")
        tests = r.tests + (f" (`{r.tests_by}`)" if r.tests_by else "")
        out.append(f"| `{r.fault.id}` | {', '.join(r.fault.reqs)} | {r.fault.kind} | `{r.fault.site}` | "
                   f"{r.verdict} | {proofs} | {tests} |")
    return out


def report(results: list[Result], log=print) -> int:
    for line in summary_lines(results):
        log(line)
    tests_only = [r for r in results if r.verdict == "tests only"]
    bad = [r for r in results if r.verdict in ("neither", "inconclusive", "site not found")]
    if tests_only:
        log(f"caught by the tests only ({len(tests_only)}):")
        for r in tests_only:
            log(f"  {r.fault.id} [{','.join(r.fault.reqs)}] {r.fault.site}: {r.fault.what}")
    for verdict in ("neither", "inconclusive", "site not found"):
        group = [r for r in bad if r.verdict == verdict]
        if group:
            log(f"{verdict} ({len(group)}):")
            for r in group:
                log(f"  {r.fault.id} [{','.join(r.fault.reqs)}] {r.fault.site}: {r.fault.what}"
                    + (f" -- {r.note}" if r.note else ""))
    equivalent = [r for r in results if r.verdict == "equivalent (argued)"]
    if equivalent:
        log(f"equivalent, argued in the catalogue ({len(equivalent)}):")
        for r in equivalent:
            log(f"  {r.fault.id} [{','.join(r.fault.reqs)}] {r.fault.site}: {r.fault.what}")
    c = Counter(r.verdict for r in results)
    log(f"{len(results)} faults: caught by the proofs {c['proofs']}, by the tests only {c['tests only']}, by "
        f"neither {c['neither']}, inconclusive {c['inconclusive']}, site not found {c['site not found']}, "
        f"equivalent (argued) {c['equivalent (argued)']}")
    return 1 if bad else 0


def load(root: str = ROOT, catalogue: str = CATALOGUE) -> Catalogue:
    return load_catalogue(catalogue)


def reach_for(root: str, cat: Catalogue, faults: list[Fault], workers: int, log=print, tests: bool = True) -> dict:
    keys, modules, sources = set(), set(), {}
    for f in faults:
        try:
            if f.module not in sources:
                with open(os.path.join(root, f.module), encoding="utf-8") as fh:
                    sources[f.module] = fh.read()
            keys.add(R.probe_key(f.module, f.function, sources[f.module]))
            modules.add(f.module)
        except (SiteNotFound, OSError):
            continue   # reported as "site not found" when the fault runs
    return R.load_or_measure(root, cat.project, keys, modules, os.path.join(root, "out", "faults"), workers, log,
                             tests)


class _EveryFunction:
    """The ``reached`` set of a screened unit: it is run against every fault, whatever function it changes."""

    def __contains__(self, key) -> bool:
        return True


def screen_reach(root: str, project: dict, units: list[str], log=print) -> dict:
    """The reach of a screen (``--units``): only the named proof units, each run against every fault, no tests.

    Each name (before any ``@blocks``) must be one the project lists, and the units must pass on the unfaulted
    code, in a copy made as each fault's is: an unknown or failing unit would otherwise "catch" every fault."""
    known = set(R.list_units(root, project))
    unknown = [u for u in units if u.split("@", 1)[0] not in known]
    if unknown:
        raise ValueError(f"unknown proof unit(s) {', '.join(unknown)}; `python -m proofs.faults.units --list` "
                         f"lists them")
    with tempfile.TemporaryDirectory(prefix="screen-") as tmp:   # where each fault runs them: a copy
        copy = os.path.join(tmp, "project")
        os.makedirs(copy)
        R.copy_tree(root, copy, project["copy"])
        rc, out = run_bounded(R.command(project["proof_units"]) + units, copy, R.environment(copy), 1800)
    log(f"screen: {' '.join(units)} on the unfaulted code: {'passed' if rc == 0 else rc}")
    return {"units": {u: {"reached": _EveryFunction(), "seconds": 0.0, "rc": rc}
                      for u in units}, "tests": None, "hash": "screen"}


def save(results: list[Result], path: str, meta: dict) -> None:
    os.makedirs(os.path.dirname(os.path.abspath(path)), exist_ok=True)
    with open(path, "w", encoding="utf-8") as f:
        json.dump({"meta": meta, "results": [r.to_json() for r in results]}, f, indent=1)


def kinds_help() -> str:
    return "; ".join(f"{k}: {v}" for k, v in KINDS.items())
