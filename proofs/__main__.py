"""``python -m proofs``: every property proof, the drift check, the crosshair contracts and the replay check.

One line per property: ``proved`` / ``failed`` / ``vacuous`` (or ``error``), its seconds, and what it covered.
A proved line says what it reaches (DESIGN §4): ``proved (code)`` for z3 over the loaded tables with the step's
judgement held to ``kernel.step`` by the drift check, for the drift check itself, and for crosshair contracts
confirmed over all paths of a kernel function, and for a kernel function run on every value of a finite domain;
``proved (bounded)`` for a kernel function run on every class of input it distinguishes (the bound argued in
docs/PROOFS.md §4); ``proved (model)`` for a formula stated in ``proofs/`` only;
``tested`` where only tests reach it (a replay, crosshair runs without exhaustive confirmation).
Exit status 0 only if everything is proved, every non-vacuity check passes and every negative control is caught.
``--junit FILE`` writes JUnit XML for CI systems.
"""
from __future__ import annotations

import argparse
import multiprocessing
import sys
import time
from dataclasses import dataclass, field
from xml.sax.saxutils import escape, quoteattr


@dataclass
class Line:
    name: str
    status: str
    seconds: float
    detail: str = ""
    reqs: tuple = ()
    failure: str = ""
    reach: str = "code"       # code / bounded / model / tested (DESIGN §4 "proved means the code was proven")

    @property
    def label(self) -> str:
        if self.status != "proved":
            return self.status
        return "tested" if self.reach == "tested" else f"proved ({self.reach})"


@dataclass
class Report:
    lines: list = field(default_factory=list)

    def add(self, line: Line) -> None:
        self.lines.append(line)
        print(f"{line.label:<14} {line.name:<44} {line.seconds:7.2f}s  {line.detail}", flush=True)
        if line.failure:
            for row in line.failure.splitlines()[:12]:
                print(f"         {row}", flush=True)

    @property
    def ok(self) -> bool:
        return all(line.status == "proved" for line in self.lines)


PROFILES = ("zones-3", "zones-2", "blockade", "zones-3-auto")


def _prove_task(args):
    from proofs import enumerate as en
    from proofs import properties as P
    name, profile, with_negatives = args
    prop = next(p for p in P.ALL_PROPS if p.name == name)
    tables, sm = en.tables_for(profile)
    t0 = time.perf_counter()
    out = P.prove(prop, tables, sm)
    negs = P.negative_controls(prop, tables, sm) if out.status == "proved" and with_negatives else []
    return name, profile, out.status, time.perf_counter() - t0, out.counterexample or out.detail, negs


def run_properties(report: Report, profiles, workers: int) -> None:
    from proofs import properties as P
    # every proof on every profile; the negative controls on the first profile here, on all of them in the tests
    from proofs.enumerate import tables_for
    tasks = [(p.name, prof, prof == profiles[0])
             for p in P.ALL_PROPS for prof in (profiles if p.kind != "fresh" else profiles[:1])
             if P.applies(p, tables_for(prof)[0])]
    with multiprocessing.get_context("fork").Pool(workers) as pool:
        results = pool.map(_prove_task, tasks, chunksize=1)
    for prop in P.ALL_PROPS:
        rows = [r for r in results if r[0] == prop.name]
        statuses = {r[2] for r in rows}
        seconds = sum(r[3] for r in rows)
        negs = [(prof, label, caught) for _, prof, _, _, _, ns in rows for label, caught in ns]
        missed = [f"{prof}: negative control not caught: {label}" for prof, label, caught in negs if not caught]
        if "error" in statuses:
            status = "error"
        elif "failed" in statuses:
            status = "failed"
        elif "vacuous" in statuses:
            status = "vacuous"
        elif missed or not prop.breaks:
            status = "failed"
            missed = missed or ["no negative control"]
        else:
            status = "proved"
        failure = "\n".join([f"{r[1]}: {r[2]}: {r[4]}" for r in rows if r[2] != "proved"] + missed)
        caught = sum(1 for *_, c in negs if c)
        detail = (f"[{','.join(r[1] for r in rows)}] {prop.objects if prop.kind != 'fresh' else 0} objects; "
                  f"non-vacuous; negative controls caught {caught}/{len(negs)}  ({' '.join(prop.reqs)})")
        report.add(Line(prop.name, status, seconds, detail, prop.reqs, failure, P.reach_of(prop)))


def run_enumeration(report: Report, workers: int, quick: bool) -> None:
    from proofs import enumerate as en
    total, drift, reasons = 0, [], []
    t0 = time.perf_counter()
    parts = []
    for part, profile in en.PLAN:
        if quick and part == "joint":
            continue
        t = time.perf_counter()
        r = en.run_part(part, profile, workers=workers)
        parts.append(f"{part}/{profile}={r.points:,}")
        total += r.points
        drift += r.failures
        reasons += r.reason_failures
        print(f"         enumerated {part:<12} {profile:<9} {r.points:>9,} points in {time.perf_counter() - t:6.1f}s",
              flush=True)
    seconds = time.perf_counter() - t0

    def show(fails):
        return "\n".join(f"{problems}: machine={m} facts={f} timing={t}" for problems, m, f, t in fails[:5])
    report.add(Line("DRIFT.step_matches_spec_everywhere", "failed" if drift else "proved", seconds,
                    f"{total:,} points, 100% agreement" if not drift else f"{total:,} points, disagreements",
                    ("A1",), show(drift)))
    report.add(Line("A1.reasons_explain_every_decision", "failed" if reasons else "proved", 0.0,
                    f"{total:,} points: every raising rule/object named, worst reason = state  (A1)",
                    ("A1",), show(reasons)))


def run_extras(report: Report, args) -> None:
    """Checks that need the rest of the kernel (replay for D1, crosshair contracts); each reports itself."""
    from proofs import checks
    for line in checks.run_all(args):
        report.add(Line(**line))


def write_junit(report: Report, path: str) -> None:
    failures = sum(1 for line in report.lines if line.status != "proved")
    total = sum(line.seconds for line in report.lines)
    out = ['<?xml version="1.0" encoding="UTF-8"?>',
           f'<testsuites><testsuite name="safeconfirm.proofs" tests="{len(report.lines)}" failures="{failures}" '
           f'errors="0" time="{total:.3f}">']
    for line in report.lines:
        out.append(f'<testcase classname="proofs" name={quoteattr(line.name)} time="{line.seconds:.3f}">')
        out.append(f"<system-out>{escape(line.label + ': ' + line.detail)}</system-out>")
        if line.status != "proved":
            out.append(f'<failure message={quoteattr(line.status)}>{escape(line.failure)}</failure>')
        out.append("</testcase>")
    out.append("</testsuite></testsuites>")
    with open(path, "w", encoding="utf-8") as f:
        f.write("\n".join(out) + "\n")


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(prog="python -m proofs", description=__doc__.splitlines()[0])
    ap.add_argument("--junit", metavar="FILE", help="write JUnit XML to FILE")
    ap.add_argument("--quick", action="store_true", help="skip the joint two-object enumeration")
    ap.add_argument("--no-enumerate", action="store_true")
    ap.add_argument("--no-extras", action="store_true", help="skip replay and crosshair")
    ap.add_argument("--workers", type=int, default=2)
    args = ap.parse_args(argv)
    t0 = time.perf_counter()
    report = Report()
    run_properties(report, PROFILES, args.workers)
    if not args.no_enumerate:
        run_enumeration(report, args.workers, args.quick)
    if not args.no_extras:
        run_extras(report, args)
    bad = [line.name for line in report.lines if line.status != "proved"]
    reach = {r: sum(1 for line in report.lines if line.status == "proved" and line.reach == r)
             for r in ("code", "bounded", "model", "tested")}
    print(f"reach: {reach['code']} proved (code), {reach['bounded']} proved (bounded), {reach['model']} proved "
          f"(model), {reach['tested']} tested")
    print(f"{len(report.lines) - len(bad)}/{len(report.lines)} proved in {time.perf_counter() - t0:.1f}s"
          + (f"; not proved: {', '.join(bad)}" if bad else ""))
    if args.junit:
        write_junit(report, args.junit)
    return 0 if report.ok else 1


if __name__ == "__main__":
    sys.exit(main())
