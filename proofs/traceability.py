"""Requirement -> code -> proofs -> tests, generated (docs/TRACEABILITY.md).

Code: the kernel/models functions whose docstring or comments cite the id. Proofs: the properties (and runner
checks) that name it. Tests: the test files that cite it.
"""
from __future__ import annotations

import ast
import os
import re

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))

REQUIREMENTS = {
    "E1": "energy permit only in SAFE/WARN, only with every required source fresh and valid",
    "E2": "failure is danger: invalid config refuses to start; an internal error yields INTERLOCK; decide() never raises",
    "C1": "every claim validated; a rejected claim has exactly the effect of a lost one",
    "C2": "no fresh claim from a required source -> >= STOP; silent for loss_timeout -> INTERLOCK; no 0 = disabled",
    "C3": "corruption, repetition, deletion, insertion, resequencing, delay, masquerade each detected",
    "T1": "matrix = Table 1 (blockade) or danger/warning/interlock (zones); configured only stricter and monotone",
    "T2": "layers nest; people dilated by K*T; class only enlarges margins; machines use max(reported, permitted)",
    "T3": "a detection extending beyond the machine's own area counts as object-area overlap",
    "H1": "no exception with human evidence, for a tagged human, a merge, a person in the same/nearer zone or alongside",
    "H2": "exceptions only from configuration: tag, zones, envelope, maximum duration; tag matching by the kernel",
    "H3": "an unclassified object is exempt only under a fresh covering person detector or a valid declaration",
    "V1": "a watched grid cell no fresh source observes counts as occupied by an unknown object",
    "F1": "danger from any source is danger",
    "F2": "people count above the persons seen -> >= WARN, people count error",
    "M1": "now never goes backwards; a decreasing now is a fault (INTERLOCK)",
    "Z1": "danger zone >= ISO 13855 S = K*sum(T) + C + S_R + S_T + S_W",
    "S1": "four states SAFE < WARN < STOP < INTERLOCK; 0 < warn <= safe <= 1; always starts in INTERLOCK",
    "S2": "leave STOP only by the restart rule; leave INTERLOCK only by an accepted reset edge, into STOP",
    "W1": "gap between decides > max_cycle -> STOP; every decision carries valid_until",
    "D1": "deterministic: same inputs and times -> same decisions; replay byte for byte",
    "A1": "every decision explained by reason codes; the generated decision table matches the spec",
}
# Requirements outside the decision logic: discharged by tests of configuration, validation and geometry.
NOT_LOGIC = {"C3", "T2", "Z1"}

RUNNER_CHECKS = {
    "DRIFT.step_matches_spec_everywhere": ("A1",),
    "A1.reasons_explain_every_decision": ("A1",),
    "D1.replay_independent_of_hash_seed": ("D1",),
    "CROSSHAIR.contracts_on_trusted_functions": ("C1", "C2", "T1", "T3", "H1", "H3", "E1", "S2", "W1"),
}
ID = re.compile(r"\b(" + "|".join(REQUIREMENTS) + r")\b")


def proofs_by_requirement() -> dict[str, list[str]]:
    from proofs.properties import ALL_PROPS
    out: dict[str, list[str]] = {r: [] for r in REQUIREMENTS}
    for p in ALL_PROPS:
        for r in p.reqs:
            out[r].append(p.name)
    for name, reqs in RUNNER_CHECKS.items():
        for r in reqs:
            out[r].append(name)
    return out


def _files(folder: str, prefix: str = "") -> list[str]:
    found = []
    for base, dirs, files in os.walk(os.path.join(ROOT, folder)):
        dirs[:] = sorted(d for d in dirs if not d.startswith((".", "__")))
        found += [os.path.join(base, f) for f in sorted(files) if f.endswith(".py") and f.startswith(prefix)]
    return found


def code_by_requirement() -> dict[str, list[str]]:
    out: dict[str, set] = {r: set() for r in REQUIREMENTS}
    for path in _files("kernel") + _files("models"):
        rel = os.path.relpath(path, ROOT)
        module = rel[:-3].replace(os.sep, ".")
        with open(path, encoding="utf-8") as f:
            src = f.read()
        tree = ast.parse(src)
        lines = src.splitlines()
        for node in ast.walk(tree):
            if isinstance(node, (ast.FunctionDef, ast.ClassDef)):
                text = "\n".join(lines[node.lineno - 1:node.end_lineno])
                if isinstance(node, ast.ClassDef):
                    text = ast.get_docstring(node) or ""
                for r in set(ID.findall(text)):
                    out[r].add(f"{module}.{node.name}")
    return {r: sorted(v) for r, v in out.items()}


def tests_by_requirement() -> dict[str, list[str]]:
    out: dict[str, set] = {r: set() for r in REQUIREMENTS}
    for path in _files("tests", "test_"):
        with open(path, encoding="utf-8") as f:
            text = f.read()
        for r in set(ID.findall(text)):
            out[r].add(os.path.relpath(path, ROOT).replace(os.sep, "/"))
    return {r: sorted(v) for r, v in out.items()}


def render_md() -> str:
    proofs, code, tests = proofs_by_requirement(), code_by_requirement(), tests_by_requirement()
    lines = ["# Traceability", "",
             "Generated by `python -m proofs.docs --write` (`make docs`); a test fails when it is stale. Code: the "
             "`kernel/` and `models/` functions that cite the id; proofs: `python -m proofs` lines; tests: files "
             "under `tests/` that cite it. What each proof assumes is in docs/PROOFS.md.", "",
             "| id | requirement | code | proofs | tests |", "|---|---|---|---|---|"]
    for r, text in REQUIREMENTS.items():
        c = "<br>".join(f"`{x}`" for x in code[r][:12]) + (f"<br>(+{len(code[r]) - 12} more)" if len(code[r]) > 12 else "")
        p = "<br>".join(f"`{x}`" for x in proofs[r]) or ("(not a decision-logic requirement: tests)" if r in NOT_LOGIC
                                                         else "-")
        t = "<br>".join(f"`{x}`" for x in tests[r]) or "-"
        lines.append(f"| {r} | {text} | {c or '-'} | {p} | {t} |")
    return "\n".join(lines) + "\n"
