"""Run crosshair over ``proofs/contracts.py`` with a bounded time and count what it actually analysed.

crosshair in asserts mode silently skips a function that does not start with an assert, and exits 0 when it found
nothing to check; so this runner maps every reported line back to its contract function and fails unless every
``contract_*`` function was analysed, none has a counterexample, and crosshair did not error.
"""
from __future__ import annotations

import ast
import os
import re
import subprocess
import sys
import time

HERE = os.path.dirname(os.path.abspath(__file__))
CONTRACTS = os.path.join(HERE, "contracts.py")
LINE = re.compile(r"^(?P<file>[^:]+):(?P<line>\d+): (?P<level>info|error|warning): (?P<text>.*)$")


def contract_functions(path: str) -> dict[int, str]:
    """def-line -> name, and the line span of each contract_* function."""
    with open(path, encoding="utf-8") as f:
        tree = ast.parse(f.read())
    return {n.lineno: n.name for n in tree.body if isinstance(n, ast.FunctionDef) and n.name.startswith("contract_")}


def function_at(spans: list[tuple[int, int, str]], line: int) -> str | None:
    for start, end, name in spans:
        if start <= line <= end:
            return name
    return None


def analyse(path: str = CONTRACTS, per_condition_timeout: float = 10.0, timeout: float = 300.0) -> dict:
    with open(path, encoding="utf-8") as f:
        tree = ast.parse(f.read())
    spans = [(n.lineno, n.end_lineno, n.name) for n in tree.body
             if isinstance(n, ast.FunctionDef) and n.name.startswith("contract_")]
    cmd = [sys.executable, "-m", "crosshair", "check", "--analysis_kind=asserts", "--report_all",
           f"--per_condition_timeout={per_condition_timeout}", path]
    t0 = time.perf_counter()
    root = os.path.dirname(HERE)
    try:
        p = subprocess.run(cmd, capture_output=True, text=True, timeout=timeout, cwd=root)
        out, code = p.stdout + p.stderr, p.returncode
    except subprocess.TimeoutExpired as e:
        out, code = (e.stdout or b"").decode() if isinstance(e.stdout, bytes) else (e.stdout or ""), "timeout"
    confirmed, unconfirmed, counterexamples, other = set(), set(), [], []
    for raw in out.splitlines():
        m = LINE.match(raw.strip())
        if not m:
            if raw.strip():
                other.append(raw.strip())
            continue
        name = function_at(spans, int(m["line"]))
        if m["level"] == "error":
            counterexamples.append(f"{name or m['line']}: {m['text']}")
        elif "Confirmed over all paths" in m["text"]:
            confirmed.add(name)
        elif "Not confirmed" in m["text"]:
            unconfirmed.add(name)
    analysed = (confirmed | unconfirmed | {c.split(":")[0] for c in counterexamples}) - {None}
    expected = {name for _, _, name in spans}
    return {"exit": code, "seconds": time.perf_counter() - t0, "expected": sorted(expected),
            "analysed": sorted(analysed), "confirmed": sorted(confirmed - {None}),
            "unconfirmed": sorted(unconfirmed - {None}), "counterexamples": counterexamples,
            "skipped": sorted(expected - analysed), "other": other[:20]}


def ok(result: dict) -> bool:
    return (result["exit"] == 0 and not result["counterexamples"] and not result["skipped"]
            and len(result["analysed"]) >= len(result["expected"]) > 0)


def check() -> list[dict]:
    """Two lines: the contracts crosshair confirmed over all paths ("proved (code)"), and those it checked
    without a counterexample but not exhaustively ("tested"). Both fail on any counterexample or skip."""
    r = analyse()
    failure = "\n".join([f"crosshair exit {r['exit']}"] + [f"counterexample: {c}" for c in r["counterexamples"]]
                        + [f"skipped (not analysed): {s}" for s in r["skipped"]] + r["other"]) if not ok(r) else ""
    status = "proved" if ok(r) else "failed"
    names = lambda xs: ", ".join(n.removeprefix("contract_") for n in xs) or "-"  # noqa: E731
    return [{"name": "CROSSHAIR.contracts_confirmed_over_all_paths", "status": status, "seconds": r["seconds"],
             "detail": f"{len(r['confirmed'])}/{len(r['expected'])} contracts confirmed over all paths: "
                       f"{names(r['confirmed'])}; {len(r['counterexamples'])} counterexamples",
             "reqs": ("C2", "T1", "T3", "H4"), "failure": failure, "reach": "code"},
            {"name": "CROSSHAIR.contracts_without_counterexample", "status": status, "seconds": 0.0,
             "detail": f"{len(r['unconfirmed'])} contracts checked without a counterexample, not exhaustively: "
                       f"{names(r['unconfirmed'])}", "reqs": ("C1", "H1", "H3", "E1", "S2", "S3", "W1"),
             "failure": failure, "reach": "tested"}]


if __name__ == "__main__":
    import json
    result = analyse()
    print(json.dumps(result, indent=2))
    sys.exit(0 if ok(result) else 1)
