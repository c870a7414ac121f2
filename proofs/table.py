"""Decision tables for the auditor, generated from the implementation and checked against the spec (A1).

``python -m proofs.table --format md|csv|html [--full] [--config CELL.toml]``

* the state machine: every combination of state x object demand x the six global rules x reset edge x reset
  clock x restart rule -> next state, speed, energy, reason codes, requirement ids (``--full``; csv/html), and its
  minimised form with don't-care columns ("-") that fits on a page;
* the exception table (H1-H3): every combination of the per-object exception conditions -> exempt or not;
* the severity matrices of the profiles (T1), and with ``--config`` the cell's own matrix, sources, integrity modes,
  exceptions and declarations.

Every row is computed by calling ``kernel.step`` on a representative abstract input and compared with the spec
(``proofs.spec``); a disagreement aborts the generation.
"""
from __future__ import annotations

import argparse
import csv
import html
import io
import itertools
import sys

from kernel.facts import (AbstractInput, ExceptionLimit, Limits, MachineState, ObjectFacts, SourceFacts, SourceLimit,
                          TimingInput)
from kernel.severity import Severity
from kernel.step import step
from kernel.tables import RULES, TRANSITIONS, Tables, default_matrix
from proofs import spec
from proofs.ops import PY
from proofs.symbolic import point_of

NOW, HOLD, CYCLE = 10_000, 1_000, 50
NAMES = [s.name for s in Severity]

COLUMNS = (("state", "state before (S1)"), ("objects", "worst object overlap, after exceptions (T1, V1, H1)"),
           ("clock_fault", "now went backwards (M1)"), ("source_lost", "required source lost (C2)"),
           ("source_stale", "required source stale (C2)"), ("cycle_gap", "gap > max_cycle (W1)"),
           ("overspeed", "machine over permitted speed (T2)"), ("count_error", "people count error (F2)"),
           ("reset_edge", "reset FALSE->TRUE (S2)"), ("reset_clock_ok", "now past the largest now (S2, M1)"),
           ("restart", "in STOP: hold elapsed, evidence >= t_c + hold (S2)"),
           ("reset_recorded", "in STOP: a reset edge was accepted at or after t_c (S3, manual restart mode)"))
OUTPUTS = ("next state", "speed", "energy", "reasons", "requirements")
ZONES3 = Tables(default_matrix("zones", ("interlock", "danger", "warning")))   # manual restart, the default (S3)
TTL, LOSS = 200, 1_000
LIMITS = Limits(tuple(SourceLimit(i, TTL, LOSS) for i in ("cam", "cam2", "gate", "agv", "hog", "rtls")), 0.1, 1.0,
                (ExceptionLimit("T1", frozenset({0, 1, 2}), 0.8, 10_000),), 0.02)
OBJECT_OF = {"none": None, "WARN": frozenset({(2, 0)}), "STOP": frozenset({(1, 0), (2, 0)}),
             "INTERLOCK": frozenset({(0, 0), (1, 0), (2, 0)})}


def _inputs(row: dict):
    """A measured input for the row: camera 'cam' stale (age = TTL) or 'cam2' lost (age = loss timeout), the gate
    counting one more than the objects, the machine reporting 1 m/s with nothing allowed."""
    state = Severity[row["state"]]
    obj = OBJECT_OF[row["objects"]]
    objects = (ObjectFacts("o1", "cam", obj, counts_as_person=True),) if obj is not None else ()
    sources = (SourceFacts("cam", "depth", True, TTL if row["source_stale"] else 0),
               SourceFacts("cam2", "depth", True, LOSS if row["source_lost"] else 0),
               SourceFacts("gate", "gate", True, 0, len(objects) + 1 if row["count_error"] else 0),
               SourceFacts("agv", "machine", True, 0, speed_mps=1.0 if row["overspeed"] else 0.0))
    facts = AbstractInput(objects, sources, row["clock_fault"])
    restart = row["restart"] is True
    last = NOW - CYCLE - 1 if row["cycle_gap"] else NOW - CYCLE
    rs = NOW - HOLD if restart else None
    machine = MachineState(int(state), rs, last, state != Severity.INTERLOCK, rs is not None and row["reset_recorded"] is True)
    timing = TimingInput(NOW, row["reset_edge"], row["reset_clock_ok"], HOLD, CYCLE)
    return machine, facts, timing


def speed_name(state: int) -> str:
    return {0: "safe speed", 1: "warn speed"}.get(state, "0")


def state_rows():
    """Every combination; 'restart' only varies in STOP (elsewhere no t_c runs: memory invariant, proved)."""
    sm = spec.spec_matrix("zones", ("interlock", "danger", "warning"))
    memories = {state: [(r, rec) for r in ((False, True) if state == "STOP" else ("-",))
                        for rec in ((False, True) if r is True else ("-",))] for state in NAMES}
    for state in NAMES:
        for objects in OBJECT_OF:
            for flags in itertools.product((False, True), repeat=8):
                for restart, recorded in memories[state]:
                    row = dict(zip([c for c, _ in COLUMNS], (state, objects, *flags, restart, recorded)))
                    machine, facts, timing = _inputs(row)
                    res = step(machine, facts, timing, ZONES3, LIMITS)
                    out = spec.spec_step(PY, point_of(machine, facts, timing, LIMITS, 3, 1), sm)
                    if (res.state, res.demand) != (out.state, out.demand):
                        raise AssertionError(f"kernel and spec disagree on {row}: {res.state} vs {out.state}")
                    reasons = sorted({r.reason.name for r in res.reasons}) or ["CLEAR"]
                    reqs = sorted({r.requirement for r in res.reasons} | {"S1"} if not res.reasons else
                                  {r.requirement for r in res.reasons})
                    yield row, {"next state": NAMES[res.state], "speed": speed_name(res.state),
                                "energy": "yes" if res.state <= 1 else "no", "reasons": " ".join(reasons),
                                "requirements": " ".join(reqs)}


def minimise(rows, keys, domains, outputs):
    """Merge rows whose outputs agree across every value of one column into a don't-care ('-'), to a fixpoint."""
    table = {tuple(r[k] for k in keys): tuple(o[x] for x in outputs) for r, o in rows}
    changed = True
    while changed:
        changed = False
        for i, key in enumerate(keys):
            groups = {}
            for inp, out in table.items():
                if inp[i] == "-":
                    continue
                groups.setdefault(inp[:i] + inp[i + 1:], []).append((inp, out))
            for rest, members in groups.items():
                values = {m[0][i] for m in members}
                outs = {m[1] for m in members}
                if len(outs) == 1 and values == set(domains[key]) and len(values) > 1:
                    merged = rest[:i] + ("-",) + rest[i:]
                    if merged in table and table[merged] != members[0][1]:
                        continue
                    for inp, _ in members:
                        del table[inp]
                    table[merged] = members[0][1]
                    changed = True
    # drop rows covered by a more general row with the same output
    items = sorted(table.items(), key=lambda kv: (sum(v == "-" for v in kv[0])), reverse=True)
    kept = []
    for inp, out in items:
        if any(all(g == "-" or g == v for g, v in zip(ginp, inp)) and gout == out and ginp != inp
               for ginp, gout in kept):
            continue
        kept.append((inp, out))
    order = {k: {v: n for n, v in enumerate(domains[k])} | {"-": -1} for k in keys}
    return sorted(kept, key=lambda kv: [order[k][v] for k, v in zip(keys, kv[0])])


def state_domains():
    d = {c: (False, True) for c, _ in COLUMNS}
    d["state"] = tuple(NAMES)
    d["objects"] = tuple(OBJECT_OF)
    d["restart"] = (False, True, "-")
    d["reset_recorded"] = (False, True, "-")
    return d


def minimised_state_table(rows=None):
    rows = list(rows or state_rows())
    keys = [c for c, _ in COLUMNS]
    domains = state_domains()
    # restart is "-" by construction outside STOP; let it merge in STOP only
    domains["restart"] = (False, True)
    domains["reset_recorded"] = (False, True)
    return minimise(rows, keys, domains, ("next state", "speed", "energy"))


# --- exceptions (H1-H3) ------------------------------------------------------------------------------------------
EXC_COLUMNS = (("candidate", "configured tag matched by the kernel, fresh, in its envelope, zone and duration (H2)"), ("human", "human evidence on it (H1)"),
               ("merged", "merged detection (T3)"), ("unobserved", "unobserved cells (V1)"),
               ("detector", "fresh person detector covers it (H3)"),
               ("declaration", "people-excluded declared, counts fresh and 0, no human anywhere (H3)"),
               ("person_nearer", "possible person in the same or a nearer zone (H1)"),
               ("person_alongside", "possible person within the human stop distance (H1)"))


def exception_rows():
    sm = spec.spec_matrix("zones", ("interlock", "danger", "warning"))
    for flags in itertools.product((False, True), repeat=8):
        row = dict(zip([c for c, _ in EXC_COLUMNS], flags))
        exc = ObjectFacts("trolley", "" if row["unobserved"] else "cam", frozenset({(2, 0)}), human=row["human"],
                          unobserved=row["unobserved"], own_gap_m=0.0 if row["merged"] else None,
                          own_excess_m=0.5 if row["merged"] else 0.0, tag="T1" if row["candidate"] else "",
                          tag_source="rtls", envelope_m=0.4, needed_cells=1,
                          covered_by=(("hog", 1),) if row["detector"] else (),
                          distances=(("p", 0.5 if row["person_alongside"] else 2.0),))
        person = ObjectFacts("p", "cam", frozenset({(2, 0)}) if row["person_nearer"] else frozenset())
        sources = (SourceFacts("cam", "depth", True, 0), SourceFacts("hog", "person_detector", False, 0),
                   SourceFacts("rtls", "rtls", False, 0)) + \
            ((SourceFacts("gate", "gate", True, 0, 0),) if row["declaration"] else ())
        facts = AbstractInput((exc, person), sources, False, row["declaration"])
        machine = MachineState(0, None, NOW - CYCLE, True)
        timing = TimingInput(NOW, hold_ns=HOLD, max_cycle_ns=CYCLE)
        res = step(machine, facts, timing, ZONES3, LIMITS)
        out = spec.spec_step(PY, point_of(machine, facts, timing, LIMITS, 3, 1), sm)
        exempt = "trolley" in res.exempt
        if exempt != bool(out.exempt[0]):
            raise AssertionError(f"kernel and spec disagree on the exception {row}")
        reasons = sorted({r.reason.name for r in res.reasons if r.subject == "trolley"}) or ["-"]
        yield row, {"exempt": "yes" if exempt else "no", "reasons": " ".join(reasons)}


def minimised_exception_table():
    keys = [c for c, _ in EXC_COLUMNS]
    return minimise(list(exception_rows()), keys, {k: (False, True) for k in keys}, ("exempt",))


# --- matrices (T1) -----------------------------------------------------------------------------------------------
def matrices(cfg=None):
    out = [("blockade (seed 000 Table 1)", default_matrix("blockade")),
           ("zones (seed 001)", default_matrix("zones", ("interlock", "danger", "warning")))]
    if cfg is not None:
        out.append((f"cell {cfg.name!r}", cfg.tables.matrix))
    return out


# --- rendering ---------------------------------------------------------------------------------------------------
def cell(v) -> str:
    return {True: "yes", False: "no"}.get(v, str(v)) if isinstance(v, bool) or v == "-" or isinstance(v, str) else str(v)


def render_md(cfg=None) -> str:
    rows = list(state_rows())
    mini = minimised_state_table(rows)
    exc = minimised_exception_table()
    keys = [c for c, _ in COLUMNS]
    lines = ["# Decision tables", "",
             "Generated by `python -m proofs.table --format md` from the kernel (`kernel.step` with the tables of "
             "`kernel.tables`), every row checked against the spec of `proofs/spec.py`. Do not edit: "
             "`make docs` regenerates it, and a test fails when it is stale, so a change of behaviour shows here as "
             "a diff.", "",
             f"The full state table has {len(rows)} rows (`python -m proofs.table --format csv --full`); below, "
             f"its minimised form: {len(mini)} rows, `-` = any value. Rows are tried top to bottom only for "
             "reading; they do not overlap in their outputs.", "",
             "## Columns", ""]
    lines += [f"- `{c}`: {d}" for c, d in COLUMNS]
    lines += ["- speed: `safe speed` / `warn speed` are the configured fractions (0 < warn <= safe <= 1); STOP and "
              "INTERLOCK are 0 in code (S1). Energy only in SAFE and WARN (E1).",
              "- Outside STOP no restart timer runs, so `restart` is `-` there; `reset_recorded` matters only "
              "where the restart rule holds.",
              "- This table is the manual restart mode (the default, S3). In the automatic mode the STOP row "
              "`restart_and_reset` reads `restart_ok`: `reset_recorded` and `reset_edge` no longer matter in STOP.",
              "- Inputs are measurements judged by the step: a source is stale when its newest claim's age reaches its "
              "TTL, lost at its loss timeout (both per source, C2).", "",
              "## State machine (minimised)", "",
              "| " + " | ".join(keys) + " | next state | speed | energy |",
              "|" + "---|" * (len(keys) + 3)]
    for inp, out in mini:
        lines.append("| " + " | ".join(cell(v) for v in inp) + " | " + " | ".join(out) + " |")
    lines += ["", "## Transition rows as loaded (`kernel.tables.TRANSITIONS`, tried in order per state)", "",
              "| from | guard | to | requirement |", "|---|---|---|---|"]
    lines += [f"| {t.source.name} | {t.guard} | {t.target.name if isinstance(t.target, Severity) else 'the demand'} "
              f"| {t.requirement} |" for t in TRANSITIONS]
    lines += ["", "## Global rules (`kernel.tables.RULES`; the demand is the max of all, F1)", "",
              "| condition | demands | reason | requirement |", "|---|---|---|---|"]
    lines += [f"| {r.condition} | {r.severity.name} | {r.reason.name} | {r.requirement} |" for r in RULES]
    lines += ["", "## Exceptions (H1-H3, minimised)", "",
              "An exempt object contributes SAFE whatever it overlaps. Every object not itself eligible counts as a "
              "possible person. Every decision lists each exempt object in its `exceptions` (tag, object, zone, "
              "time left of the maximum duration): the muting lamp the host drives (IEC 62046); the audit log "
              "records it with the decision. A cell in the automatic restart mode with an `automatic_reason` "
              "carries the withdrawn guarantee in every decision's `withdrawn` (S3).", ""]
    lines += [f"- `{c}`: {d}" for c, d in EXC_COLUMNS]
    ekeys = [c for c, _ in EXC_COLUMNS]
    lines += ["", "| " + " | ".join(ekeys) + " | exempt (an active exception) |", "|" + "---|" * (len(ekeys) + 1)]
    for inp, out in exc:
        lines.append("| " + " | ".join(cell(v) for v in inp) + " | " + " | ".join(out) + " |")
    lines += ["", "## Severity matrices (T1; machine layer x object layer, innermost first)", ""]
    for title, m in matrices(cfg):
        lines += [f"### {title}", "", "| machine \\ object | " + " | ".join(m.object_layers) + " |",
                  "|" + "---|" * (len(m.object_layers) + 1)]
        lines += [f"| {name} | " + " | ".join(v.name for v in row) + " |" for name, row in zip(m.machine_layers, m.rows)]
        lines.append("")
    if cfg is not None:
        lines += cell_section(cfg)
    return "\n".join(lines).rstrip() + "\n"


def cell_section(cfg) -> list[str]:
    from kernel.config import describe
    d = describe(cfg)
    lines = [f"## Cell {d['name']!r} (config hash {d['config_hash']})", "",
             f"- required sources: {', '.join(d['required_sources'])}",
             f"- withdrawn guarantees: {withdrawn(cfg) or 'none'}",
             f"- restart mode (S3): {cfg.restart_mode}",
             f"- people excluded declared (H3): {d['people_excluded_declared']}",
             f"- exceptions (H2): {d['exceptions'] or 'none'}", ""]
    return lines


def withdrawn(cfg) -> list[str]:
    from kernel.arbiter import withdrawn_guarantees
    return list(withdrawn_guarantees(cfg))


def render_csv(full: bool = True) -> str:
    buf = io.StringIO()
    w = csv.writer(buf, lineterminator="\n")
    keys = [c for c, _ in COLUMNS]
    if full:
        w.writerow(keys + list(OUTPUTS))
        for row, out in state_rows():
            w.writerow([cell(row[k]) for k in keys] + [out[k] for k in OUTPUTS])
    else:
        w.writerow(keys + ["next state", "speed", "energy"])
        for inp, out in minimised_state_table():
            w.writerow([cell(v) for v in inp] + list(out))
    return buf.getvalue()


def render_html(full: bool = False, cfg=None) -> str:
    keys = [c for c, _ in COLUMNS]
    out = ["<!doctype html><html><head><meta charset='utf-8'><title>safeconfirm decision table</title>",
           "<style>td,th{border:1px solid #999;padding:2px 6px;font:12px monospace}table{border-collapse:collapse}"
           "</style></head><body><h1>safeconfirm decision table</h1>"]
    if full:
        out.append("<table><tr>" + "".join(f"<th>{html.escape(k)}</th>" for k in keys + list(OUTPUTS)) + "</tr>")
        for row, o in state_rows():
            out.append("<tr>" + "".join(f"<td>{html.escape(cell(row[k]))}</td>" for k in keys)
                       + "".join(f"<td>{html.escape(o[k])}</td>" for k in OUTPUTS) + "</tr>")
    else:
        out.append("<table><tr>" + "".join(f"<th>{html.escape(k)}</th>" for k in keys + ["next state", "speed",
                                                                                             "energy"]) + "</tr>")
        for inp, o in minimised_state_table():
            out.append("<tr>" + "".join(f"<td>{html.escape(cell(v))}</td>" for v in inp)
                       + "".join(f"<td>{html.escape(v)}</td>" for v in o) + "</tr>")
    out.append("</table></body></html>")
    return "\n".join(out) + "\n"


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(prog="python -m proofs.table")
    ap.add_argument("--format", choices=("md", "csv", "html"), default="md")
    ap.add_argument("--full", action="store_true", help="every combination (csv/html), not the minimised table")
    ap.add_argument("--config", help="a cell's TOML configuration: adds its matrix, sources and exceptions")
    args = ap.parse_args(argv)
    cfg = None
    if args.config:
        from kernel.config import CellConfig
        with open(args.config, encoding="utf-8") as f:
            cfg = CellConfig.from_toml(f.read())
    if args.format == "md":
        sys.stdout.write(render_md(cfg))
    elif args.format == "csv":
        sys.stdout.write(render_csv(full=args.full))
    else:
        sys.stdout.write(render_html(full=args.full, cfg=cfg))
    return 0


if __name__ == "__main__":
    sys.exit(main())
