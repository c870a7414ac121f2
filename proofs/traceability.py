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
    "S3": "restart mode manual (default): leave STOP only by the restart rule and a reset edge; automatic declared",
    "H4": "no detection with human evidence is ever the machine itself; the self band is at most 0.10 m",
    "C4": "validation does bounded work before hashing; relaxing sources use hmac; keys never leave the config",
    "W1": "gap between decides > max_cycle -> STOP; every decision carries valid_until",
    "D1": "deterministic: same inputs and times -> same decisions; replay byte for byte",
    "A1": "every decision explained by reason codes; the generated decision table matches the spec",
}
# Requirements outside the decision logic: discharged by tests of configuration, validation and geometry.
NOT_LOGIC = {"C3", "Z1", "C4"}

RUNNER_CHECKS = {
    "DRIFT.step_matches_spec_everywhere": ("A1",),
    "A1.reasons_explain_every_decision": ("A1",),
    "S1.arbiter_starts_latched": ("S1", "E1"),
    "E1.energy_only_in_safe_or_warn": ("E1",),
    "T1.laxer_matrix_refused": ("T1", "E2", "S1"),
    "C3.seal_checked_on_every_kind": ("C3", "C4", "C1"),
    "C3.sequence_and_delay_refused": ("C3", "C1"),
    "M1.arbiter_hands_the_step_its_clock_and_reset": ("M1", "S2", "W1", "F2", "E2", "A1", "H2"),
    "C4.bounded_lists_and_class_margins": ("C4", "C1", "T2"),
    "F1.danger_from_every_object_source": ("F1",),
    "T1.layer_pairs_by_definition": ("T1", "T2"),
    "H1.object_facts_by_definition": ("H1", "H3", "H4", "F2"),
    "V1.unobserved_cells_by_brute_force": ("V1", "H2", "H4"),
    "C4.configuration_refusals": ("C4", "C3", "C2", "S1", "S3", "E2", "H2", "Z1"),
    "Z1.danger_zone_sized_by_iso13855": ("Z1",),
    "E2.models_refuse_arguments_outside_their_domain": ("E2",),
    "T2.machine_layers_hold_its_motion": ("T2",),
    "T1.containment_by_brute_force": ("T1", "Z1", "H4"),
    "H2.tag_matches_by_definition": ("H2",),
    "D1.replay_independent_of_hash_seed": ("D1",),
    "CROSSHAIR.contracts_confirmed_over_all_paths": ("C2", "T1", "T3", "H4"),
    "CROSSHAIR.contracts_without_counterexample": ("C1", "H1", "H3", "E1", "S2", "S3", "W1"),
}

# What each requirement's proof reaches (DESIGN §4), and the kernel function that discharges it. "proved (code)":
# z3 over the loaded tables and the step's judgement, held to kernel.step by the drift check, or a kernel function
# on every value of a finite domain; "proved (bounded)": a kernel function on every class of input it
# distinguishes (the bound argued in docs/PROOFS.md §4); "tested": only tests reach the deciding code. Checked by tests/proofs/test_docs_current.py: every function named exists.
REACH = {
    "E1": ("proved (code)", ("kernel.step.step", "kernel.severity.Severity.energy"),
           "z3 and the drift check on the step; Severity.energy on all four states (E1.energy_only_in_safe_or_warn)"),
    "E2": ("proved (code)", ("kernel.step.next_state", "kernel.tables.validate_tables"),
           "no fallthrough (z3); every single-entry weakening of a matrix refused (T1.laxer_matrix_refused); "
           "decide() turning every built-in exception into INTERLOCK: proved (bounded) "
           "(M1.arbiter_hands_the_step_its_clock_and_reset); malformed transitions refused "
           "(T1.laxer_matrix_refused); the models refusing every argument outside their domain "
           "(E2.models_refuse_arguments_outside_their_domain) and the configuration the values docs/CONFIG.md "
           "refuses (C4.configuration_refusals): proved (bounded)"),
    "C1": ("proved (bounded)", ("kernel.validate.check_claim", "kernel.arbiter.Arbiter.submit"),
           "every claim kind x accepted integrity mode x seal class, each refused claim against a twin arbiter "
           "(C3.seal_checked_on_every_kind); list bounds and cells inside the coverage (C4.bounded_lists_and_class_"
           "margins); the rest of one claim's schema and bounds is tested"),
    "C2": ("proved (code)", ("kernel.step.source_health", "kernel.step.is_fresh", "kernel.step.is_lost"),
           "ages measured by kernel.abstract.source_facts (oracle test); t_eff by validation: proved (model); no 0 "
           "and always-required roles in the configuration: proved (bounded) (C4.configuration_refusals)"),
    "C3": ("proved (bounded)", ("kernel.validate._check_integrity", "kernel.validate._check_sequence",
                                "kernel.validate._check_time"),
           "seals: every kind x mode x seal class (C3.seal_checked_on_every_kind); sequence and delay: every "
           "comparison at and around its boundary (C3.sequence_and_delay_refused)"),
    "T1": ("proved (code)", ("kernel.step.object_severity", "kernel.tables.validate_tables"),
           "the matrix (z3, drift check); the refusal of a laxer matrix on every single-entry weakening; the layer "
           "pairs an object meets, measured by kernel.abstract.layer_pairs: proved (bounded) "
           "(T1.layer_pairs_by_definition)"),
    "T2": ("proved (code)", ("kernel.step.overspeed",),
           "the overspeed rule; a class only enlarges margins: proved (bounded) (C4.bounded_lists_and_class_margins); "
           "the layers sized by max(reported, permitted) to seed 000's distances: proved (bounded) "
           "(T1.layer_pairs_by_definition); "
           "the layer shapes (models.motion.motion_blockade: along the velocity, swept for the yaw rate) holding "
           "every sampled position of the braking body: proved (bounded) (T2.machine_layers_hold_its_motion)"),
    "T3": ("proved (code)", ("kernel.step.own_judgement",),
           "distances measured by kernel.abstract.own_measurement (geometry, tested)"),
    "H1": ("proved (code)", ("kernel.step.exempt_objects", "kernel.step.alongside", "kernel.step.human_evidence"),
           "what abstract() measures for it (human evidence, own and from an overlapping detection; distances to "
           "every other object and unobserved cell): proved (bounded) (H1.object_facts_by_definition)"),
    "H2": ("proved (code)", ("kernel.step.exception_holds",),
           "the one-to-one tag match (models.tagmatch.match_tags) against its definition on small scenes: "
           "proved (bounded) (H2.tag_matches_by_definition); the candidates abstract() hands it "
           "(kernel.abstract.match_exception_tags: radius, age, one source at a time) are tested; the arbiter's "
           "duration memory (Arbiter._remember_exceptions): the maximum duration and the hold outside on seed 001, "
           "proved (bounded) (M1.arbiter_hands_the_step_its_clock_and_reset)"),
    "H3": ("proved (code)", ("kernel.step.detector_covers", "kernel.step.declaration_valid"),
           "the cells a detector must cover and what each covers (kernel.abstract.covering_detectors): proved "
           "(bounded) (H1.object_facts_by_definition)"),
    "H4": ("proved (code)", ("kernel.step.own_judgement", "kernel.step.shadow_is_machine"),
           "the 0.10 m cap of the self band is a configuration check (tested); the own area at a snapshot's time "
           "and the floor shadow are measured by models.motion (geometry, tested by oracles); human evidence as "
           "measured and the floor the machine hides kept unknown: proved (bounded) (H1.object_facts_by_definition, "
           "V1.unobserved_cells_by_brute_force)"),
    "V1": ("proved (code)", ("kernel.step.eligible", "kernel.step.object_severity"),
           "the unobserved cells measured by kernel.abstract.unknown_regions and their layers by region_pairs, and "
           "a muted vehicle's blind region never beyond envelope + allowance: proved (bounded) "
           "(V1.unobserved_cells_by_brute_force)"),
    "F1": ("proved (code)", ("kernel.step.demand_of",),
           "which detections are collected (kernel.abstract.collect_detections): from every object source, "
           "proved (bounded) (F1.danger_from_every_object_source)"),
    "F2": ("proved (code)", ("kernel.step.count_facts", "kernel.step.persons_seen", "kernel.arbiter.Arbiter._accept"),
           "re-zeroing only after a decide that saw the cell observed empty: proved (bounded) "
           "(M1.arbiter_hands_the_step_its_clock_and_reset); which objects count as persons: proved (bounded) "
           "(H1.object_facts_by_definition)"),
    "M1": ("proved (code)", ("kernel.step.conditions", "kernel.arbiter.Arbiter._clock"),
           "the step's rule (z3, drift check); the arbiter flagging a backwards now and refusing a reset until now "
           "passes the high-water mark: proved (bounded) (M1.arbiter_hands_the_step_its_clock_and_reset)"),
    "Z1": ("proved (bounded)", ("kernel.config._Parser.check_danger_zone", "kernel.config.Timing.response_time_s"),
           "on the bundled zones cells: S as seed 001 eq. 1, a danger zone 1 cm short refused and 1 cm beyond "
           "accepted, and the normal approach through kernel.config and a cell file (Z1.danger_zone_sized_by_"
           "iso13855); containment by brute force (T1.containment_by_brute_force); other zone shapes are tested"),
    "S1": ("proved (code)", ("kernel.step.next_state", "kernel.arbiter.Arbiter.__init__", "kernel.facts.MachineState"),
           "the start: a real Arbiter's memory and loaded tables, for every bundled cell (S1.arbiter_starts_latched); "
           "0 < warn <= safe <= 1 and manual by default: proved (bounded) (C4.configuration_refusals)"),
    "S2": ("proved (code)", ("kernel.step.guards", "kernel.step.step"),
           "the reset input's edge (Arbiter.set_reset_input): proved (bounded) "
           "(M1.arbiter_hands_the_step_its_clock_and_reset)"),
    "S3": ("proved (code)", ("kernel.step.guards", "kernel.tables.restart_transitions"),
           "manual by default: proved (bounded) (C4.configuration_refusals); which cells may run automatic is a "
           "configuration check (tested)"),
    "C4": ("proved (bounded)", ("kernel.config._Parser.integrity", "kernel.validate._check_integrity"),
           "hmac for every role that can relax a decision (C4.configuration_refusals) and masquerade detected "
           "(C3.seal_checked_on_every_kind); every list at its bound and one beyond (C4.bounded_lists_and_class_margins); "
           "the work before hashing is benchmarked and tested"),
    "W1": ("proved (code)", ("kernel.step.conditions", "kernel.arbiter.Arbiter._decision"),
           "valid_until = now + max_cycle: proved (bounded) (M1.arbiter_hands_the_step_its_clock_and_reset)"),
    "D1": ("tested", ("kernel.arbiter.Arbiter.decide",), "replay under four PYTHONHASHSEED values"),
    "A1": ("proved (code)", ("kernel.step.object_reasons", "kernel.step.state_reasons"),
           "every enumerated point of the drift check"),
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
             "",
             "Reach: `proved (code)` = z3 over the loaded tables and the step's judgement, held to `kernel.step` by "
             "the drift check, crosshair confirmed over all paths, or a kernel function run on every value of a "
             "finite domain; `proved (bounded)` = a kernel function run on every class of input it distinguishes "
             "(the bound is argued in docs/PROOFS.md §4); `proved (model)` = a formula in `proofs/` only; `tested` "
             "= only tests reach the deciding code. The note says what is not proved.", "",
             "| id | requirement | reach | discharged by | code | proofs | tests |", "|---|---|---|---|---|---|---|"]
    for r, text in REQUIREMENTS.items():
        c = "<br>".join(f"`{x}`" for x in code[r][:12]) + (f"<br>(+{len(code[r]) - 12} more)" if len(code[r]) > 12 else "")
        p = "<br>".join(f"`{x}`" for x in proofs[r]) or ("(not a decision-logic requirement: tests)" if r in NOT_LOGIC
                                                         else "-")
        t = "<br>".join(f"`{x}`" for x in tests[r]) or "-"
        label, functions, note = REACH[r]
        reach = label + (f" ({note})" if note else "")
        by = "<br>".join(f"`{f}`" for f in functions)
        lines.append(f"| {r} | {text} | {reach} | {by} | {c or '-'} | {p} | {t} |")
    return "\n".join(lines) + "\n"


def missing_functions() -> list[str]:
    """The discharging functions named in REACH that do not exist (a test keeps the table honest)."""
    import importlib
    missing = []
    for _, functions, _ in REACH.values():
        for name in functions:
            module, _, attr = name.rpartition(".")
            try:
                obj = importlib.import_module(module)
            except ImportError:
                module, _, cls = module.rpartition(".")
                obj = getattr(importlib.import_module(module), cls, None)
            if obj is None or not hasattr(obj, attr):
                missing.append(name)
    return missing
