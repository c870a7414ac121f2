"""``python -m proofs.faults`` (``make faults``): plant every fault of the catalogue, run the proofs and the tests.

Prints one line per fault (overall verdict, what the proofs did, what the tests did, requirement ids, the fault),
then the figures per origin, kind, requirement and module, the faults caught by the tests only, and every fault
caught by neither. Exit status 1 if a fault is caught by neither, is inconclusive (a timeout is never "caught"), or
its site is not found; 2 if the proofs or the tests fail on the unfaulted code.
"""
from __future__ import annotations

import argparse
import os
import sys
import time

from proofs.faults import campaign as C
from proofs.faults.sites import OPERATORS, SiteNotFound


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(prog="python -m proofs.faults", description=__doc__.splitlines()[0])
    ap.add_argument("patterns", nargs="*", help="fault ids, sites (module::function) or requirement ids; globs")
    ap.add_argument("--origin", choices=("all", "hand", "generated"), default="all")
    ap.add_argument("--operators", default="delete,compare",
                    help=f"generated operators, comma-separated: delete, compare, {', '.join(OPERATORS[1:])}, all")
    ap.add_argument("--workers", type=int, default=2)
    ap.add_argument("--list", action="store_true", help="list the selected faults and exit")
    ap.add_argument("--root", default=C.ROOT, help="the project (default: this repository)")
    ap.add_argument("--catalogue", default=None, help="default: proofs/faults/catalogue.toml of the project")
    ap.add_argument("--json", metavar="FILE", help="write every result as JSON")
    ap.add_argument("--markdown", metavar="FILE", help="write the figures as Markdown tables")
    ap.add_argument("--exclude-failing-baseline", action="store_true",
                    help="leave out proof units and test files that fail on the unfaulted code instead of stopping")
    ap.add_argument("--skip-tests", action="store_true",
                    help="run the proofs only (every fault is then at best 'proofs' or 'inconclusive')")
    ap.add_argument("--test-reach", choices=("static", "measured"), default="static",
                    help="static (default): run the test files that can import the faulted module, kernel and model "
                         "tests first; measured: the files seen executing the faulted function (one run of every "
                         "test file first)")
    ap.add_argument("--tests-always", action="store_true",
                    help="run the tests on every fault (default: only on faults the proofs do not catch; the "
                         "verdict is the same, the tests' own figure is then complete)")
    ap.add_argument("--run-argued", action="store_true",
                    help="also run the faults argued equivalent in the catalogue (default: listed with their "
                         "argument, not run; each costs every unit and test that reaches it)")
    ap.add_argument("--units", metavar="UNIT,...",
                    help="a screen: run only these proof units against every selected fault, with no reach "
                         "measurement and no tests; a fault they miss is inconclusive (another unit or a test may "
                         "catch it), so the screen is for closing misses, not for the campaign's figures")
    ap.add_argument("--timeout-proofs", type=float, default=None, help="seconds per fault (default: catalogue)")
    ap.add_argument("--timeout-tests", type=float, default=None, help="seconds per fault (default: catalogue)")
    args = ap.parse_args(argv)
    root = os.path.abspath(args.root)
    catalogue = args.catalogue or os.path.join(root, "proofs", "faults", "catalogue.toml")
    cat = C.load_catalogue(catalogue)
    operators = tuple(o.strip() for o in args.operators.split(",") if o.strip())
    try:
        everything = C.all_faults(cat, root, operators, "all")
    except SiteNotFound as exc:
        print(f"fault site not found: {exc}", file=sys.stderr)
        return 1
    faults = C.select([f for f in everything if args.origin in ("all", f.origin)], args.patterns)
    if args.list:
        for f in faults:
            print(f"{f.id:<58} {','.join(f.reqs):<8} {f.kind:<14} {f.site}: {f.what}")
        print(f"{len(faults)} faults")
        return 0
    if not faults:
        print("no fault selected", file=sys.stderr)
        return 1
    t0 = time.perf_counter()
    if args.units and args.exclude_failing_baseline:
        print("--units and --exclude-failing-baseline: a screen's units must all pass on the unfaulted code",
              file=sys.stderr)
        return 1
    if args.units:
        try:
            reach = C.screen_reach(root, cat.project, [u.strip() for u in args.units.split(",") if u.strip()])
        except ValueError as exc:
            print(exc, file=sys.stderr)
            return 1
    else:
        reach = C.reach_for(root, cat, everything, args.workers,
                            tests=not args.skip_tests and args.test_reach == "measured")
    if not args.units and not args.skip_tests and args.test_reach == "static":
        from proofs.faults import reach as R
        graph = R.module_graph(root, cat.project["copy"])
        reach = dict(reach, tests_by_module={m: R.static_test_files(root, cat.project, m, graph)
                                             for m in sorted({f.module for f in faults})})
    failing = C.baseline_failures(reach)
    if failing:
        print("fails on the unfaulted code:\n  " + "\n  ".join(failing))
        if not args.exclude_failing_baseline:
            print("stopping: a proof or test that fails without a fault cannot tell whether it caught one "
                  "(--exclude-failing-baseline leaves them out)")
            return 2
        reach = C.exclude_failing(reach)
    timeouts = (args.timeout_proofs or cat.project.get("timeout_proofs_s", 1500),
                args.timeout_tests or cat.project.get("timeout_tests_s", 1500))
    print(f"{len(faults)} faults, {args.workers} workers, timeouts {timeouts[0]:.0f}s / {timeouts[1]:.0f}s")
    t1 = time.perf_counter()
    journal = os.path.join(root, "out", "faults", "screen.jsonl" if args.units else "journal.jsonl")
    os.makedirs(os.path.dirname(journal), exist_ok=True)
    print(f"each result is also appended to {os.path.relpath(journal, root)}")
    results = C.run(faults, root, cat.project, reach, args.workers, timeouts, journal=journal,
                    tests_always=args.tests_always, run_argued=args.run_argued)
    status = C.report(results)
    meta = {"faults": len(faults), "workers": args.workers, "reach_seconds": round(t1 - t0, 1),
            "run_seconds": round(time.perf_counter() - t1, 1), "operators": list(operators),
            "patterns": args.patterns, "origin": args.origin, "reach_hash": reach.get("hash", ""),
            "baseline_excluded": failing}
    print(f"campaign: {meta['run_seconds']:.0f}s for {len(faults)} faults with {args.workers} workers "
          f"(reach {meta['reach_seconds']:.0f}s)")
    if args.json:
        C.save(results, args.json, meta)
    if args.markdown:
        with open(args.markdown, "w", encoding="utf-8") as f:
            f.write("\n".join(C.summary_lines(results, markdown=True) + [""] + C.fault_rows(results)) + "\n")
    return status


if __name__ == "__main__":
    sys.exit(main())
