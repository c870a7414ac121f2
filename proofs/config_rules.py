"""Bounded proof: the cell parser enforces the rules docs/CONFIG.md states, no more and no fewer (E2).

``config_rule_problems()`` takes docs/CONFIG.md as the independent oracle. It reads each key's rule from the
document (the rule column of its tables, and the ``key (rule)`` entries of the key list that opens a prose
section), never from kernel/config.py's constants. From a valid bundled cell (workcell/cells/*.toml, chosen per key
where the key applies), it sets ONE key to a value next to each documented bound and checks that
``CellConfig.from_toml`` accepts it or refuses it as the document says:

* a range ``a..b`` (closed) or ``a < value <= b`` (open below): both bounds inside and one step outside each
  (1 for integer milliseconds and counts, 0.001 for measures), plus the document's own unbounded examples (a
  400-digit integer, ``1e308``, ``-1e308``), which must be refused naming the key;
* a length ``a..b characters``: lengths a and b, b + 1, and 0;
* a relation ``> `other`, <= N`` or ``>= `other`, <= N``: equality with the other key and one step either side;
* a time without its own range: the general time rule of the introduction (``No time may be 0 or less``,
  ``times at most N ms``).

Rules the reader cannot interpret (enumerations, relations such as "half of", "unique", "only with", ...) are
listed by ``unparsed_rules()``; ``hand_cases()`` covers those that bound a value, each citing the CONFIG.md text it
checks (its line is looked up at run time, so a citation that is no longer in the document is itself a problem).

A refusal must be a ``ConfigError`` whose text names the key (the dotted path of the entry), and no error text may
carry a configured ``key_hex`` (C4); any other exception is a problem. A problem names the key, the value tried,
what the document says and what the parser did. ``python -m proofs.config_rules`` prints them and the run time.
"""
from __future__ import annotations

import copy
import dataclasses
import hashlib
import json
import math
import os
import re
import sys
import time
import tomllib
from typing import Any

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
DOC = os.path.join(ROOT, "docs", "CONFIG.md")
CELLS = os.path.join(ROOT, "workcell", "cells")
ZONES_CELL, AGV_CELL, DESIGN7_CELL = "seed001.toml", "seed000_agv.toml", "design7.toml"
FLOAT_STEP = 0.001   # "just outside" a bound of a measure (metres, m/s, mm, fractions)
DELETE = object()    # an edit value: remove the key


# --- reading the document -------------------------------------------------------------------------------------
@dataclasses.dataclass(frozen=True)
class DocRule:
    """One key's rule as the document writes it: ``section`` is the TOML table ('' for the top level)."""
    section: str
    key: str
    text: str
    line: int
    default: str = ""     # the [limits] table's default column (its type says int or float)


def doc_lines() -> list[str]:
    with open(DOC, encoding="utf-8") as f:
        return f.read().splitlines()


def section_of(heading: str) -> str:
    """'## `[timing]`' -> 'timing'; '## Blockade profile: `[machine]` and ...' -> 'machine'; 'Top level' -> ''."""
    m = re.search(r"`\[\[?(\w+)\]\]?`", heading)
    return m.group(1) if m else ""


def read_rules(lines: list[str]) -> list[DocRule]:
    """Every key rule of the document: table rows, and the key list opening each prose section."""
    rules: list[DocRule] = []
    section, header, first_paragraph = "", None, None
    for no, line in enumerate(lines, 1):
        if line.startswith("## "):
            section, header, first_paragraph = section_of(line), None, []
            continue
        if line.startswith("|"):
            cells = [c.strip() for c in line.strip().strip("|").split("|")]
            if header is None:
                header = [c.lower() for c in cells]
            elif not set(line) <= set("|- "):
                rules.extend(table_rules(section, header, cells, no))
            first_paragraph = None   # a section whose keys are a table has no prose key list
            continue
        header = None
        if first_paragraph is not None:
            if line.strip():
                first_paragraph.append((no, line))
            elif first_paragraph:
                rules.extend(prose_rules(section, first_paragraph))
                first_paragraph = None
    return rules


def table_rules(section: str, header: list[str], cells: list[str], no: int) -> list[DocRule]:
    """A table row: its keys (one or several in the first column) with the rule column (or [limits]' bound)."""
    keys = re.findall(r"`(\w+)`", cells[0])
    if "rule" in header:
        text = cells[header.index("rule")]
        parts = re.search(r"\(([^()]*;[^()]*)\)", text)   # "(0..5 m, default 0.05; 0..1, default 0.01)"
        if len(keys) > 1 and parts and len(parts.group(1).split(";")) == len(keys):
            return [DocRule(section, k, p.strip(), no) for k, p in zip(keys, parts.group(1).split(";"))]
        return [DocRule(section, k, text, no) for k in keys]
    if "at most" in header:   # [limits]: "Each is > 0" above the table, the bound in its column
        most = re.match(r"[\d.]+", cells[header.index("at most")]).group(0)
        return [DocRule(section, k, f"0 < value <= {most}", no, cells[header.index("default")]) for k in keys]
    return []


def prose_rules(section: str, paragraph: list[tuple[int, str]]) -> list[DocRule]:
    """The key list of a prose section: '`a` (rule)', '`a` and `b` (rule)', '`a`, `b` (each rule)', and keys named
    there without a rule of their own (their rule is the introduction's general one, or none)."""
    text = " ".join(line for _, line in paragraph)
    starts = []   # character offset of each source line, for the citation
    offset = 0
    for no, line in paragraph:
        starts.append((offset, no))
        offset += len(line) + 1

    def line_at(pos: int) -> int:
        return max(no for off, no in starts if off <= pos)

    rules, named = [], set()
    for m in re.finditer(r"((?:`\w+`(?:, | and ))*`\w+`) \(", text):
        body = balanced(text, m.end() - 1)
        keys = re.findall(r"`(\w+)`", m.group(1))
        joined_by_and = " and " in m.group(1)
        targets = keys if joined_by_and or body.startswith("each ") else keys[-1:]
        rules.extend(DocRule(section, k, body.removeprefix("each "), line_at(m.start())) for k in targets)
        named.update(targets)
    bare = strip_parentheses(text)
    for m in re.finditer(r"`(\w+)`", bare):
        if m.group(1) not in named:
            named.add(m.group(1))
            rules.append(DocRule(section, m.group(1), "", line_at(text.find(m.group(0)))))
    return rules


def balanced(text: str, open_at: int) -> str:
    """The text inside the parenthesis that opens at ``open_at`` (nested parentheses included)."""
    depth = 0
    for i in range(open_at, len(text)):
        depth += {"(": 1, ")": -1}.get(text[i], 0)
        if depth == 0:
            return text[open_at + 1:i]
    return text[open_at + 1:]


def strip_parentheses(text: str) -> str:
    out, depth = [], 0
    for ch in text:
        depth += ch == "("
        if depth == 0:
            out.append(ch)
        depth -= ch == ")" and depth > 0
    return "".join(out)


# --- interpreting a rule ----------------------------------------------------------------------------------------
@dataclasses.dataclass(frozen=True)
class Range:
    lo: float
    hi: float
    lo_open: bool
    integer: bool


@dataclasses.dataclass(frozen=True)
class Length:
    lo: int
    hi: int


@dataclasses.dataclass(frozen=True)
class Relation:
    op: str          # ">" or ">="
    other: str       # a key of the same section
    hi: int


@dataclasses.dataclass(frozen=True)
class Exact:
    value: int


NUM = r"(-?\d+(?:\.\d+)?)"


def general_time_rule(lines: list[str]) -> Range:
    """The introduction: 'No time may be 0 or less' and 'times at most N ms' (integer milliseconds)."""
    text = " ".join(lines[:20])
    most = re.search(r"times at most (\d+) ms", text)
    if "No time may be 0 or less" not in text or most is None:
        raise RuntimeError("CONFIG.md's general time rule is no longer in its introduction")
    return Range(1, int(most.group(1)), False, True)


def interpret(rule: DocRule, time_rule: Range) -> Range | Length | Relation | Exact | None:
    """The machine-checkable form of a rule, or None where the reader cannot interpret it (see hand_cases)."""
    text = rule.text.split(": ")[0]          # what follows a colon explains the rule
    integer = rule.key.endswith("_ms") or (rule.default != "" and "." not in rule.default)
    if m := re.search(r"(\d+)\.\.(\d+) characters", text):
        return Length(int(m.group(1)), int(m.group(2)))
    if re.search(r"\d+\.\.\d+ names", text):
        return None                           # a list of zone names: hand_cases
    if m := re.match(r"(>=?) `(\w+)`, <= (\d+)", text):
        return Relation(m.group(1), m.group(2), int(m.group(3)))
    if m := re.search(NUM + r" < (?:value|d|r) <= " + NUM, text):
        return Range(float(m.group(1)), float(m.group(2)), True, integer)
    if m := re.search(r"(?<![\d.])" + NUM + r"\.\." + NUM + r"(?![\d.])", text):
        return Range(float(m.group(1)), float(m.group(2)), False, integer)
    if m := re.fullmatch(r"must be `(\d+)`", text):
        return Exact(int(m.group(1)))
    if rule.key.endswith("_ms") and (not rule.text.strip(" ,") or re.fullmatch(r"default \d+", rule.text)):
        return time_rule                      # a time with no range of its own: the introduction's rule
    return None


def unparsed_rules() -> list[str]:
    """The document's rules this reader cannot interpret: hand_cases checks the ones that bound a value."""
    lines = doc_lines()
    time_rule = general_time_rule(lines)
    return [f"CONFIG.md:{r.line}: [{r.section}] {r.key}: {r.text or '(no rule of its own)'}"
            for r in read_rules(lines) if r.section != "serve" and interpret(r, time_rule) is None]


# --- cells, edits and TOML text ---------------------------------------------------------------------------------
def base_cell(name: str) -> dict:
    with open(os.path.join(CELLS, name), "rb") as f:
        return tomllib.load(f)


def edited(cell: dict, edits: tuple) -> dict:
    """A deep copy of ``cell`` with each (path, value) edit applied; a path is a tuple of keys and list indexes."""
    out = copy.deepcopy(cell)
    for path, value in edits:
        node = out
        for step in path[:-1]:
            if isinstance(step, str) and step not in node:
                node[step] = {}
            node = node[step]
        if value is DELETE:
            node.pop(path[-1], None)
        else:
            node[path[-1]] = copy.deepcopy(value)
    return out


def to_toml(cell: dict) -> str:
    """TOML text of a cell: the live view's writer (``workcell.view.editor.toml_text``), which check-config's own
    round trip of every bundled cell keeps honest (the check fails if a base cell does not read back the same)."""
    from workcell.view.editor import toml_text
    return toml_text(cell)


def path_text(path: tuple) -> str:
    """('sources', 1, 'id') -> 'sources[1].id': how an error names an entry."""
    out = ""
    for step in path:
        out += f"[{step}]" if isinstance(step, int) else (f".{step}" if out else step)
    return out


# --- a case and its verdict -------------------------------------------------------------------------------------
@dataclasses.dataclass(frozen=True)
class Case:
    """One value tried: ``refuse`` is None where the document accepts the cell, else the key its error must name."""
    what: str
    cell: str
    edits: tuple
    refuse: str | None
    doc: str
    mention: bool = False   # the error may name another key if its text names ``refuse`` (a missing companion)


def verdict(case: Case, cells: dict[str, dict]) -> str | None:
    """None when the parser does what the document says, else the problem."""
    from kernel.config import CellConfig, ConfigError
    cell = edited(cells[case.cell], case.edits)
    said = f"docs ({case.doc}) say {'accepted' if case.refuse is None else 'refused naming ' + case.refuse}"
    try:
        CellConfig.from_toml(to_toml(cell))
    except ConfigError as exc:
        leaked = [h for h in key_hexes(cell) if h.lower() in str(exc).lower()]
        if leaked:
            return f"{case.what} [{case.cell}]: the error text carries a key_hex (C4): {exc}"
        if case.refuse is None or not names(exc, case.refuse, case.mention):
            return f"{case.what} [{case.cell}]: {said}; parser refused: {exc}"
        return None
    except Exception as exc:   # noqa: BLE001 - every bad value must be a ConfigError (E2)
        return f"{case.what} [{case.cell}]: {said}; parser raised {type(exc).__name__} (not a ConfigError): {exc}"
    return None if case.refuse is None else f"{case.what} [{case.cell}]: {said}; parser accepted it"


def names(exc, key: str, mention: bool = False) -> bool:
    """Does the ConfigError name ``key``? Its key is the dotted path (a top-level key under '<root>.', a zone under
    'zones.<name>'); another entry of the same list ('exceptions[0]' for 'exceptions') is not the key. With
    ``mention`` the text only has to name it as a word."""
    if exc.key == key or exc.key.endswith("." + key) or exc.key.startswith(key + "."):
        return True
    return mention and re.search(r"(?<![\w.\[\]])" + re.escape(key) + r"(?![\w.\[])", str(exc)) is not None


def key_hexes(cell: dict) -> list[str]:
    return [s["key_hex"] for s in cell.get("sources", []) if isinstance(s, dict) and isinstance(s.get("key_hex"), str)
            and len(s["key_hex"]) >= 32]


# --- cases from the document's rules ----------------------------------------------------------------------------
# Where each section's keys are tried: a cell where the key applies (the zones cell seed001 for its [restart],
# [[sources]] and [[exceptions]]; the blockade cell for [machine], and for the sections whose extreme values
# would otherwise fail seed001's ISO 13855 check (Z1: a 10-minute time makes any danger zone too small).
SECTION_CELL = {"": ZONES_CELL, "timing": AGV_CELL, "cell": AGV_CELL, "approach": AGV_CELL, "people": AGV_CELL,
                "restart": ZONES_CELL, "sources": ZONES_CELL, "exceptions": ZONES_CELL, "machine": AGV_CELL,
                "limits": AGV_CELL, "class_margins": AGV_CELL, "zones": ZONES_CELL}
ENTRY = {"sources": 0, "exceptions": 0, "zones": 0}   # the [[...]] entry a key is set in
KEY_CELL = {("sources", "masquerade_withdrawn_reason"): DESIGN7_CELL}   # "required for a crc32 or none source"
# Other keys that must move with a key for its bounds to be reachable at all, each by a documented rule.
COMPANIONS = {
    # an exception names its zones: a renamed zone needs the exceptions to go (none is required)
    ("zones", "name"): ((("exceptions",), DELETE),),
    # "`loss_timeout_ms` | > `ttl_ms`, <= 600000": a large TTL needs the largest loss timeout.
    ("timing", "ttl_ms"): ((("timing", "loss_timeout_ms"), 600000),),
    # "A `height_m` at or below the machine's height is refused": a tall machine needs the camera higher.
    ("machine", "height_m"): ((("sources", 1, "height_m"), 50.0),),
    # "`kind = "normal"`: `resolution_mm`": only the normal approach has a detection capability.
    ("approach", "resolution_mm"): ((("approach", "kind"), "normal"), (("approach", "height_mm"), DELETE),
                                    (("approach", "K_mm_s"), DELETE)),
}
# Bounds the document allows for the key itself but another documented rule then refuses: the key named instead.
UNREACHABLE = {
    # ttl_ms = 600000 leaves no loss_timeout_ms "> ttl_ms, <= 600000".
    ("timing", "ttl_ms", 600000): "timing.loss_timeout_ms",
    # max_cycle_ms = 1 leaves no cycle_ms in "1.. half of max_cycle_ms" (the default, half, is 0.5 ms).
    ("timing", "max_cycle_ms", 1): "timing.cycle_ms",
}


def key_path(rule: DocRule) -> tuple:
    if rule.section in ENTRY:
        return (rule.section, ENTRY[rule.section], rule.key)
    return (rule.section, rule.key) if rule.section else (rule.key,)


def rule_cases(rule: DocRule, spec, cells: dict[str, dict]) -> list[Case]:
    """The values next to each bound of one documented rule, each with the document's verdict."""
    cell = KEY_CELL.get((rule.section, rule.key), SECTION_CELL.get(rule.section, ZONES_CELL))
    path, companions = key_path(rule), COMPANIONS.get((rule.section, rule.key), ())
    values = bound_values(spec, rule, cells[cell])
    if isinstance(spec, (Range, Relation)):   # "no value, however large (an integer of 400 digits, 1e308, -1e308)"
        values += [(10 ** 400, False), (1e308, False), (-1e308, False)]
    out = []
    for value, accepted in values:
        refuse = None if accepted else path_text(path)
        refuse = UNREACHABLE.get((rule.section, rule.key, value), refuse)
        shown = value if not isinstance(value, str) or len(value) < 12 else f"<{len(value)} characters>"
        shown = "10**400" if value == 10 ** 400 else shown
        out.append(Case(f"{path_text(path)} = {shown}", cell, companions + ((path, value),), refuse,
                        f"CONFIG.md:{rule.line}: {rule.text}"))
    return out


def bound_values(spec, rule: DocRule, cell: dict) -> list[tuple[Any, bool]]:
    """(value, accepted?) pairs at and just beyond each bound."""
    if isinstance(spec, Range):
        step = 1 if spec.integer else FLOAT_STEP
        lo, hi = (int(spec.lo), int(spec.hi)) if spec.integer else (spec.lo, spec.hi)
        near = (lambda v: v) if spec.integer else (lambda v: round(v, 9))
        low = [(near(lo + step), True), (lo, False)] if spec.lo_open else [(lo, True), (near(lo - step), False)]
        return low + [(hi, True), (near(hi + step), False)]
    if isinstance(spec, Length):
        return [("x" * spec.lo, True), ("x" * spec.hi, True), ("x" * (spec.hi + 1), False)] + \
            ([("", False)] if spec.lo > 0 else [])
    if isinstance(spec, Relation):
        other = cell[rule.section][spec.other]
        if spec.op == ">":
            near = [(other - 1, False), (other, False), (other + 1, True)]
        else:
            near = [(other - 1, False), (other, True), (other + 1, True)]
        return near + [(spec.hi, True), (spec.hi + 1, False)]
    if isinstance(spec, Exact):
        return [(spec.value, True), (spec.value - 1, False), (spec.value + 1, False)]
    return []


def doc_cases(cells: dict[str, dict]) -> list[Case]:
    lines = doc_lines()
    time_rule = general_time_rule(lines)
    out = []
    for rule in read_rules(lines):
        if rule.section in SECTION_CELL:   # [serve] is not the kernel's; [[zones]], [matrix] by hand
            spec = interpret(rule, time_rule)
            if spec is not None:
                out.extend(rule_cases(rule, spec, cells))
    return out


# --- hand-written cases: the rules the reader cannot interpret --------------------------------------------------
def hand(quote: str, cell: str, edits: tuple, refuse: str | None, what: str, mention: bool = False) -> tuple:
    return (quote, Case(what, cell, edits, refuse, "", mention))


def z(name: str, kind: str, r: float) -> dict:
    return {"name": name, "kind": kind, "circle": [0.0, 0.0, r]}


S = ("sources",)
E = ("exceptions",)
T_PASS, B_7 = 0, 1   # seed001's two exceptions: the trolley (danger and warning, allow_danger) and a badge
HOG = 1              # seed001's optional person detector: its own TTL does not enter ΣT
KEY32 = "ab" * 16
AGV_EXCEPTION = {"tag": "T1", "zones": ["warning"], "envelope_radius_m": 0.5, "max_duration_ms": 1000}
# seed001 with an interlock zone inside the danger zone; and with 15 more warning zones (17 zones in all).
INTERLOCK_ZONES = [z("inner", "interlock", 1.0), z("danger", "danger", 3.2), z("warning", "warning", 4.5)]
MANY_ZONES = [z("danger", "danger", 3.2), z("warning", "warning", 4.5)] + \
    [z(f"w{i}", "warning", 4.5 + 0.1 * i) for i in range(2, 17)]
SIXTEEN = ["danger", "warning"] + [f"w{i}" for i in range(2, 16)]


def hand_cases(cells: dict[str, dict]) -> list[tuple[str, Case]]:
    """(quoted CONFIG.md text, case) for each rule the reader cannot interpret."""
    return (timing_cases() + speed_cases() + people_cases(cells) + cell_cases() + approach_cases(cells)
            + source_cases() + restart_cases() + exception_cases() + machine_cases() + margin_cases()
            + exact_mm_cases() + enumeration_cases())


def timing_cases() -> list[tuple[str, Case]]:
    q = "| `cycle_ms` | 1.. half of `max_cycle_ms`, default half |"
    c = "timing.cycle_ms"
    out = [hand(q, AGV_CELL, ((("timing", "cycle_ms"), v),), None if ok else c, f"{c} = {v} (max_cycle_ms 50)")
           for v, ok in ((0, False), (1, True), (24, True), (25, True), (26, False))]
    out += [hand(q, AGV_CELL, ((("timing", "max_cycle_ms"), 51), (("timing", "cycle_ms"), v)), None if ok else c,
                 f"{c} = {v} (max_cycle_ms 51)") for v, ok in ((25, True), (26, False))]
    return out


def speed_cases() -> list[tuple[str, Case]]:
    q = "`0 < warn <= safe <= 1` (S1)"
    rows = ((1.0, 0.5, None), (1.001, 0.5, "speeds.safe"), (0.0, 0.5, "speeds.safe"), (0.5, 0.5, None),
            (0.5, 0.501, "speeds.warn"), (1.0, 0.0, "speeds.warn"), (1.0, 0.001, None), (0.001, 0.001, None),
            (-0.001, 0.5, "speeds.safe"))
    return [hand(q, AGV_CELL, ((("speeds", "safe"), s), (("speeds", "warn"), w)), r, f"speeds safe = {s}, warn = {w}")
            for s, w, r in rows]


def sigma_t_ms(cell: dict, lines: list[str]) -> int:
    """ΣT by the document's formula ('ΣT = TTL + skew + ... (Z1)'), TTL the largest of the required sources."""
    formula = re.search(r"ΣT = ([\w +]+) \(Z1\)", " ".join(lines)).group(1)
    timing = cell["timing"]
    ttl = max([timing["ttl_ms"]] + [s.get("ttl_ms", timing["ttl_ms"]) for s in cell["sources"]
                                    if s.get("required", s["role"] in ("depth", "gate", "machine"))])
    terms = [t.strip() for t in formula.split("+")]
    return sum(ttl if t == "TTL" else timing.get(f"{t}_ms", 0) for t in terms)


def people_cases(cells: dict[str, dict]) -> list[tuple[str, Case]]:
    q = "if given, > 0, >= ΣT and <= 600000"
    sigma, k = sigma_t_ms(cells[AGV_CELL], doc_lines()), "people.response_time_ms"
    return [hand(q, AGV_CELL, ((("people", "response_time_ms"), v),), None if ok else k, f"{k} = {v} (ΣT {sigma})")
            for v, ok in ((0, False), (sigma - 1, False), (sigma, True), (sigma + 1, True), (600000, True),
                          (600001, False))]


def cell_cases() -> list[tuple[str, Case]]:
    mm = "`6.9` and `0.3` are, `6.0005` and `0.0125` are not"
    frame, pos = "| `floor` | `[xmin, ymin, xmax, ymax]` in metres within +-1000 m", "| `machine_position` | `[x, y]`"
    f, g, p = ("cell", "floor"), ("cell", "grid_resolution_m"), ("cell", "machine_position")
    floors = (([0.0, 0.0, 6.9, 4.0], True), ([0.0, 0.0, 6.0005, 4.0], False), ([0.0005, 0.0, 8.0, 4.0], False),
              ([-1000.0, 0.0, -999.0, 4.0], True), ([-1000.001, 0.0, -999.0, 4.0], False),
              ([999.0, 0.0, 1000.0, 4.0], True), ([999.0, 0.0, 1000.001, 4.0], False),
              ([8.0, 0.0, 0.0, 4.0], False), ([0.0, 4.0, 8.0, 0.0], False))
    out = [hand(mm if v[2] in (6.9, 6.0005) or v[0] == 0.0005 else frame, AGV_CELL, ((f, v),),
                None if ok else "cell.floor", f"cell.floor = {v}") for v, ok in floors]
    out += [hand(mm, AGV_CELL, ((g, v),), None if ok else "cell.grid_resolution_m", f"cell.grid_resolution_m = {v}")
            for v, ok in ((0.3, True), (0.0125, False), (0.0105, False))]
    out += [hand(pos, AGV_CELL, ((p, v),), None if ok else "cell.machine_position", f"cell.machine_position = {v}")
            for v, ok in (([1000.0, -1000.0], True), ([1000.001, 0.0], False), ([0.0, -1000.001], False))]
    return out


def normal_distance_mm(t_s: float, d_mm: float) -> float:
    """ISO 13855's two-step K rule for a normal approach, C = 8 (d - 14): S = 2000 T + C, and if that exceeds
    500 mm, S = 1600 T + C but at least 500 mm."""
    c = max(0.0, 8 * (d_mm - 14))
    s = 2000 * t_s + c
    return max(1600 * t_s + c, 500.0) if s > 500 else max(s, 100.0)


def approach_cases(cells: dict[str, dict]) -> list[tuple[str, Case]]:
    """The normal approach in the zones cell, where its distance decides: the danger zone must hold the mask grown
    by S (1 mm beyond and short of it)."""
    q = "In the zones profile the danger zone must contain the hazard (mask, or machine position) grown by S."
    base = cells[ZONES_CELL]
    normal = ((("approach",), {"kind": "normal", "resolution_mm": 40.0}),)
    reach = base["mask"]["circle"][2] + normal_distance_mm(sigma_t_ms(base, doc_lines()) / 1000, 40.0) / 1000
    out = []
    for r, ok in ((3.2, True), (round(reach + 0.001, 6), True), (round(reach - 0.001, 6), False)):
        edits = normal + ((("zones", 0, "circle"), [0.0, 0.0, r]),)
        out.append(hand(q, ZONES_CELL, edits, None if ok else "zones", f"approach normal, d 40 mm, danger r = {r}"))
    return out


def source_cases() -> list[tuple[str, Case]]:
    uniq, req = "| `id` | unique, 1..64 characters |", "false is refused for depth, gate and machine sources (C2)"
    hexq = "`hmac` (with `key_hex`: 32..256 hex digits, an even number)"
    own = "at most `[timing] max_source_ttl_ms` / `max_source_loss_timeout_ms`; loss > TTL (C2)"
    depth_only, hmac_refused = "depth sources only, 0 < value <= 50", "refused for an `hmac` one"
    crc_needs, c4 = "required for a `crc32` or `none` source", "check-config refuses `crc32` or `none` for them"
    hog, crc_key = S + (HOG,), (S + (0, "key_hex"), KEY32)
    out = [hand(uniq, ZONES_CELL, ((hog + ("id",), "cam1"),), "sources[1].id", "sources[1].id = 'cam1' (cam1's)"),
           hand(uniq, ZONES_CELL, ((hog + ("id",), "hog2"),), None, "sources[1].id = 'hog2'"),
           hand(req, ZONES_CELL, ((S + (0, "required"), False),), "sources[0].required", "depth required = false"),
           hand(req, ZONES_CELL, ((S + (3, "required"), False),), "sources[3].required", "gate required = false"),
           hand(req, ZONES_CELL, ((hog + ("required",), True),), None, "person detector required = true"),
           hand(depth_only, ZONES_CELL, ((hog + ("height_m",), 3.0),), "sources[1].height_m", "detector height_m"),
           hand(depth_only, ZONES_CELL, ((S + (3, "height_m"), 3.0),), "sources[3].height_m", "gate height_m"),
           hand(depth_only, ZONES_CELL, ((S + (0, "height_m"), 3.0),), None, "depth source height_m = 3.0"),
           hand(hmac_refused, ZONES_CELL, ((S + (0, "masquerade_withdrawn_reason"), "wired"),),
                "sources[0].masquerade_withdrawn_reason", "hmac source with a masquerade_withdrawn_reason"),
           hand(crc_needs, DESIGN7_CELL, ((S + (0, "masquerade_withdrawn_reason"), DELETE),),
                "masquerade_withdrawn_reason", "crc32 source without masquerade_withdrawn_reason", mention=True),
           hand(crc_needs, DESIGN7_CELL, ((S + (0, "integrity"), "none"),), None, "integrity 'none' with a reason"),
           hand(hexq, DESIGN7_CELL, (crc_key,), "sources[0].key_hex", "crc32 source with a key_hex"),
           hand(hexq, DESIGN7_CELL, ((S + (0, "integrity"), "none"), crc_key), "sources[0].key_hex",
                "'none' source with a key_hex"),
           hand(hexq, DESIGN7_CELL, ((S + (0, "integrity"), "hmac"), crc_key,
                                     (S + (0, "masquerade_withdrawn_reason"), DELETE)), None, "hmac with a key_hex"),
           hand(c4, ZONES_CELL, ((S + (3, "integrity"), "crc32"), (S + (3, "key_hex"), DELETE),
                                 (S + (3, "masquerade_withdrawn_reason"), "wired")), "sources[3].integrity",
                "gate source with crc32")]
    for key, ok in (("ab" * 16, True), ("ab" * 15, False), ("ab" * 16 + "a", False), ("AB" * 128, True),
                    ("ab" * 129, False), ("g" * 32, False)):
        out.append(hand(hexq, ZONES_CELL, ((S + (0, "key_hex"), key),), None if ok else "sources[0].key_hex",
                        f"sources[0].key_hex of {len(key)} digits{'' if ok else ' (refused)'}"))
    limits = ((("timing", "max_source_ttl_ms"), 500), (("timing", "max_source_loss_timeout_ms"), 2000))
    rows = (((), "ttl_ms", 200, True), ((), "ttl_ms", 201, False), ((), "ttl_ms", 0, False),
            (limits, "ttl_ms", 500, True), (limits, "ttl_ms", 501, False),
            ((), "loss_timeout_ms", 1000, True), ((), "loss_timeout_ms", 1001, False),
            (limits, "loss_timeout_ms", 2000, True), (limits, "loss_timeout_ms", 2001, False))
    for extra, key, v, ok in rows:
        out.append(hand(own, ZONES_CELL, extra + ((hog + (key,), v),), None if ok else f"sources[1].{key}",
                        f"sources[1].{key} = {v}{' (bounds raised)' if extra else ''}"))
    for loss, ok in ((99, False), (100, False), (101, True)):
        out.append(hand(own, ZONES_CELL, ((hog + ("ttl_ms",), 100), (hog + ("loss_timeout_ms",), loss)),
                        None if ok else "sources[1].loss_timeout_ms", f"sources[1] ttl 100, loss_timeout_ms {loss}"))
    return out


def restart_cases() -> list[tuple[str, Case]]:
    q = "1..512 characters, only with `mode = \"automatic\"`"
    r = ("restart",)
    return [hand(q, ZONES_CELL, ((r + ("mode",), "manual"),), "restart.automatic_reason", "manual with a reason"),
            hand(q, ZONES_CELL, ((r + ("mode",), "manual"), (r + ("automatic_reason",), DELETE)), None,
                 "manual without a reason")]


def exception_cases() -> list[tuple[str, Case]]:
    names_q, never = "`zones` (1..16 names;", "never an interlock zone or the blockade `object` layer"
    danger_q, heading = "a `danger` zone or the `stop` layer only with `allow_danger = true`", "## `[[exceptions]]`"
    b7, tp = E + (B_7,), E + (T_PASS,)
    zones_of = lambda entry, v: ((entry + ("zones",), v),)  # noqa: E731
    dup_q = "one exception per tag: a second one for the same tag is refused"
    out = [hand(heading, ZONES_CELL, ((E, {"tag": "T-PASS"}),), "exceptions", "exceptions as a table"),
           hand(dup_q, ZONES_CELL, ((b7 + ("tag",), "T-PASS"),), "exceptions[1].tag", "a second exception for T-PASS"),
           hand(heading, ZONES_CELL, ((E, "T-PASS"),), "exceptions", "exceptions as a string"),
           hand(heading, ZONES_CELL, ((E, {}),), "exceptions", "exceptions as an empty table"),
           hand(heading, ZONES_CELL, ((E, []),), None, "exceptions = []")]
    for v, ok in ((["nowhere"], False), (["warning", 7], False), ([7], False), ([], False), (["warning"], True),
                  ("warning", False)):
        out.append(hand(names_q, ZONES_CELL, zones_of(b7, v), None if ok else "exceptions[1].zones",
                        f"exceptions[1].zones = {v!r}"))
    many = ((("zones",), MANY_ZONES),)
    out += [hand(names_q, ZONES_CELL, many + zones_of(tp, SIXTEEN), None, "exceptions[0].zones: 16 names"),
            hand(names_q, ZONES_CELL, many + zones_of(tp, SIXTEEN + ["w16"]), "exceptions[0].zones",
                 "exceptions[0].zones: 17 names")]
    inner = ((("zones",), INTERLOCK_ZONES),)
    out += [hand(never, ZONES_CELL, inner + zones_of(b7, ["inner"]), "exceptions[1].zones", "interlock zone"),
            hand(never, ZONES_CELL, inner + zones_of(b7, ["inner"]) + ((b7 + ("allow_danger",), True),),
                 "exceptions[1].zones", "interlock zone with allow_danger"),
            hand(never, ZONES_CELL, inner + zones_of(b7, ["warning"]), None, "warning zone, interlock zone exists"),
            hand(danger_q, ZONES_CELL, zones_of(b7, ["danger"]), "exceptions[1].zones", "danger, no allow_danger"),
            hand(danger_q, ZONES_CELL, zones_of(b7, ["danger"]) + ((b7 + ("allow_danger",), True),), None,
                 "danger zone with allow_danger"),
            hand(danger_q, ZONES_CELL, ((tp + ("allow_danger",), False),), "exceptions[0].zones",
                 "the trolley's danger zone with allow_danger = false")]
    for name in ("object", "stop"):   # in the zones profile these are zone names like any other
        rename = ((("zones", 1, "name"), name), (tp + ("zones",), ["danger", name]), (b7 + ("zones",), [name]))
        out.append(hand(never if name == "object" else danger_q, ZONES_CELL, rename, None,
                        f"zones profile: a warning zone named {name!r}"))
    for v, allow, ok in ((["object"], False, False), (["object"], True, False), (["stop"], False, False),
                         (["stop"], True, True), (["warning"], False, True), (["danger"], True, False)):
        entry = dict(AGV_EXCEPTION, zones=v, allow_danger=allow)
        out.append(hand(never if "object" in v else danger_q, AGV_CELL, ((E, [entry]),),
                        None if ok else "exceptions[0].zones", f"blockade exception zones {v}, allow_danger {allow}"))
    return out


def machine_cases() -> list[tuple[str, Case]]:
    q = "`source` (the machine source id)"
    return [hand(q, AGV_CELL, ((("machine", "source"), v),), "machine.source", f"machine.source = {v!r}")
            for v in ("ceiling", "nobody")]


def margin_cases() -> list[tuple[str, Case]]:
    """'Optional extra margin per class (`human`, `vehicle`, `machine`, `unknown`), 0..20 m': prose the key-list
    reader does not take (the keys are in parentheses), so its range is given here."""
    q = "Optional extra margin per class (`human`, `vehicle`, `machine`, `unknown`), 0..20 m"
    out = []
    for cls in re.findall(r"`(\w+)`", q):
        for v, ok in ((0.0, True), (-0.001, False), (20.0, True), (20.001, False)):
            out.append(hand(q, AGV_CELL, ((("class_margins", cls), v),), None if ok else f"class_margins.{cls}",
                            f"class_margins.{cls} = {v}"))
    return out


def enumeration_cases() -> list[tuple[str, Case]]:
    """The enumerations and types the reader cannot interpret, one value outside each (refused) and, where the
    bundled cell does not already use it, one inside (accepted)."""
    profile_q = '`"zones"` (a fixed robot, seed 001) or `"blockade"` (a mobile machine, seed 000)'
    severity_q = '`error_severity` (`"WARN"` default, or `"STOP"`)'
    holonomic_q = "bool, default false: may its velocity point away from its heading"
    origin_q = "`[x, y]`, the sensor's position"
    kind_q = "`interlock` | `danger` | `warning`"
    severity = ("people_count", "error_severity")
    return [hand(profile_q, ZONES_CELL, ((("profile",), "arm"),), "profile", "profile = 'arm'"),
            hand(profile_q, ZONES_CELL, ((("profile",), "ZONES"),), "profile", "profile = 'ZONES'"),
            hand(severity_q, ZONES_CELL, ((severity, "STOP"),), None, "people_count.error_severity = 'STOP'"),
            hand(severity_q, ZONES_CELL, ((severity, "SAFE"),), "people_count.error_severity", "error_severity SAFE"),
            hand(severity_q, ZONES_CELL, ((severity, "INTERLOCK"),), "people_count.error_severity",
                 "error_severity INTERLOCK"),
            hand(holonomic_q, AGV_CELL, ((("machine", "holonomic"), True),), None, "machine.holonomic = true"),
            hand(holonomic_q, AGV_CELL, ((("machine", "holonomic"), "yes"),), "machine.holonomic",
                 "machine.holonomic = 'yes'"),
            hand(holonomic_q, AGV_CELL, ((("machine", "holonomic"), 1),), "machine.holonomic", "machine.holonomic = 1"),
            hand(origin_q, AGV_CELL, ((S + (0, "origin"), [4.0]),), "sources[0].origin", "sources[0].origin = [4]"),
            hand(origin_q, AGV_CELL, ((S + (0, "origin"), "here"),), "sources[0].origin", "sources[0].origin = 'here'"),
            hand(kind_q, ZONES_CELL, ((("zones", 1, "kind"), "caution"),), "zones[1].kind", "zones[1].kind = 'caution'")]


# The rules the reader cannot interpret, each accounted for: checked by the hand cases above, or why not. A new
# rule in the document that the reader cannot interpret is a problem until it is listed here.
UNPARSED_ACCOUNTED = {
    ("", "profile"): "enumeration_cases", ("timing", "cycle_ms"): "timing_cases",
    ("speeds", "safe"): "speed_cases", ("speeds", "warn"): "speed_cases",
    ("cell", "floor"): "cell_cases, exact_mm_cases", ("cell", "machine_position"): "cell_cases",
    ("people", "response_time_ms"): "people_cases", ("restart", "mode"): "restart_cases",
    ("zones", "kind"): "enumeration_cases",
    ("machine", "source"): "machine_cases", ("machine", "holonomic"): "enumeration_cases",
    ("sources", "role"): "source_cases", ("sources", "required"): "source_cases",
    ("sources", "integrity"): "source_cases", ("sources", "origin"): "enumeration_cases",
    ("sources", "ttl_ms"): "source_cases", ("sources", "loss_timeout_ms"): "source_cases",
    ("exceptions", "zones"): "exception_cases", ("people_count", "error_severity"): "enumeration_cases",
    ("people_count", "people_excluded"): "not checked here: a declaration the step judges (H3; the z3 lines and "
                                         "the drift check), its parsing tested in tests/kernel/test_config_mutation.py",
}


def unaccounted_rules() -> list[str]:
    """Rules the reader cannot interpret that no hand case covers and no reason excuses (UNPARSED_ACCOUNTED)."""
    lines = doc_lines()
    time_rule = general_time_rule(lines)
    return [f"CONFIG.md:{r.line}: [{r.section}] {r.key}: a rule the check cannot read and no hand case covers"
            for r in read_rules(lines) if r.section != "serve" and interpret(r, time_rule) is None
            and (r.section, r.key) not in UNPARSED_ACCOUNTED]


def exact_mm_cases() -> list[tuple[str, Case]]:
    """A resolution within a millionth of a millimetre multiple is not "an exact multiple of 1 mm ... as written in
    decimal": refused as ``cell.grid_resolution_m`` (the parser's 1 mm test once had a tolerance that passed it, and
    the grid then refused it naming ``cell.floor``)."""
    q = "\"An exact multiple of 1 mm\" means as written in decimal"
    floor, res = ("cell", "floor"), ("cell", "grid_resolution_m")
    # a floor that is no whole number of millimetres is named as such, also when the resolution is wrong too (the
    # grid would refuse the floor only once the resolution had been corrected)
    return [hand(q, AGV_CELL, ((res, 0.2000000001),), "cell.grid_resolution_m", "cell.grid_resolution_m = 0.2000000001"),
            hand(q, AGV_CELL, ((floor, [0.0, 0.0, 8.0005, 4.0]), (res, 0.0125)), "cell.floor",
                 "cell.floor = [0, 0, 8.0005, 4] with grid_resolution_m = 0.0125")]


def cited(quoted: list[tuple[str, Case]], lines: list[str]) -> tuple[list[Case], list[str]]:
    """Each hand case with its CONFIG.md line; a quotation the document no longer contains is a problem."""
    text = " ".join(lines)   # a quotation may run over a line break
    starts = [0]
    for line in lines:
        starts.append(starts[-1] + len(line) + 1)
    out, missing = [], []
    for quote, case in quoted:
        at = text.find(quote)
        no = max(i for i, start in enumerate(starts, 1) if start <= at) if at >= 0 else None
        if no is None:
            missing.append(f"{case.what}: the cited CONFIG.md text is gone: {quote!r}")
        else:
            out.append(dataclasses.replace(case, doc=f"CONFIG.md:{no}: {quote}"))
    return out, missing


# --- describe(): keys leave only as fingerprints ----------------------------------------------------------------
def describe_problems(cells: dict[str, dict]) -> list[str]:
    """'`describe()`, check-config and every error text carry a key's SHA-256 fingerprint (`key_sha256`), never
    `key_hex`' and the withdrawn guarantees are 'also in `describe()`', each with the reason the cell states."""
    from kernel.config import CellConfig, describe
    cell = cells[ZONES_CELL]
    try:
        text = json.dumps(describe(CellConfig.from_toml(to_toml(cell))), default=str)
    except Exception as exc:   # noqa: BLE001
        return [f"describe(seed001) failed: {type(exc).__name__}: {exc}"]
    out = []
    for s in cell["sources"]:
        if s.get("key_hex"):
            if s["key_hex"].lower() in text.lower():
                out.append(f"describe(seed001) carries source {s['id']}'s key_hex (C4)")
            if hashlib.sha256(bytes.fromhex(s["key_hex"])).hexdigest() not in text:
                out.append(f"describe(seed001) lacks source {s['id']}'s key_sha256 fingerprint")
    reasons = [cell["restart"]["automatic_reason"]] + [e["shadow_reason"] for e in cell["exceptions"]
                                                       if "shadow_reason" in e]
    out += [f"describe(seed001) does not show the withdrawn guarantee {r!r}" for r in reasons if r not in text]
    return out


# --- the check --------------------------------------------------------------------------------------------------
def all_cases(cells: dict[str, dict]) -> tuple[list[Case], list[str]]:
    """Every case (the bundled cells as they are, the document's rules, the hand cases) and the lost citations."""
    quoted = hand_cases(cells)
    hand_list, missing = cited(quoted, doc_lines())
    bases = [Case(f"{name} as bundled", name, (), None, "a bundled cell") for name in cells]
    return bases + doc_cases(cells) + hand_list, missing


def config_rule_problems() -> tuple[list[str], int]:
    """(problems, number of cases checked): every documented rule against the parser, on the bundled cells."""
    cells = {name: base_cell(name) for name in (ZONES_CELL, AGV_CELL, DESIGN7_CELL)}
    problems = [f"{name}: the TOML writer does not round-trip it" for name, c in cells.items()
                if tomllib.loads(to_toml(c)) != c]
    cases, missing = all_cases(cells)
    problems += missing + unaccounted_rules()
    problems += [p for p in (verdict(c, cells) for c in cases) if p]
    problems += describe_problems(cells)
    return problems, len(cases) + 1


def main() -> int:
    start = time.perf_counter()
    problems, n = config_rule_problems()
    elapsed = time.perf_counter() - start
    print("rules the reader cannot interpret (hand_cases covers those that bound a value):")
    for r in unparsed_rules():
        print("  " + r)
    for p in problems:
        print("PROBLEM " + p)
    print(f"{n} cases, {len(problems)} problems, {elapsed:.2f} s")
    return 1 if problems else 0


if __name__ == "__main__":
    sys.exit(main())
