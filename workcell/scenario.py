"""Bundled scenarios: the TOML format (docs/SCENARIOS.md) and the expectations checked against a run.

Expectations never come from recorded output. Each ``[[expect]]`` names a window whose ends are computed from the
*script*: when the scripted geometry puts a body's footprint into a configured zone (``enter(body, zone)``) and out
of it (``exit(body, zone)``), when the script presses reset (``reset(n)``) or injects a fault (``fault(n)``,
``fault_end(n)``), plus configured times (``hold``, ``ttl``, ``loss``) and the pipeline's settling time
(``settle`` = the slowest camera's period + latency + one decide cycle + one frame of margin).
Every decision inside the window must (``all = true``) or at least one must (``all = false``) satisfy the stated
state relation, and ``reason`` (if given) must appear in at least one of them.
"""
from __future__ import annotations

import copy
import re
import tomllib
from dataclasses import dataclass, field
from pathlib import Path

from kernel import CellConfig, ConfigError, Severity
from models.geometry import distance, overlaps
from workcell.world import Agv, Body, World, WorldError, make_body

HERE = Path(__file__).resolve().parent
CELLS = HERE / "cells"
SCENARIOS = HERE / "scenarios"


class ScenarioError(ValueError):
    def __init__(self, file: str, key: str, rule: str):
        super().__init__(f"{file}: {key}: {rule}")
        self.file, self.key, self.rule = file, key, rule


@dataclass
class Expectation:
    start: str
    end: str
    state: str | None
    op: str
    all: bool
    reason: str | None
    why: str
    never_touch: tuple = ()
    withdrawn: str | None = None         # a text every decision's withdrawn guarantees must name (S3, C3)
    withdrawn_absent: str | None = None  # a text no decision's withdrawn guarantees may name


@dataclass
class Scenario:
    path: Path
    name: str
    title: str
    reference: str
    cell_file: Path
    cell_dict: dict
    config: CellConfig
    duration_ms: int
    seed: int
    decide_ms: int
    room: tuple
    depth: list[dict]
    stereo: list[dict]
    person_detector: dict | None
    rtls: dict | None
    gate: dict | None
    machine: dict | None
    world: World
    resets: list[int]
    faults: list[dict]
    expects: list[Expectation]
    sequence: list[str] | None
    raw: dict = field(repr=False, default_factory=dict)


# [[faults]] kinds and the keys each takes besides from_ms / to_ms (docs/SCENARIOS.md "Faults")
FAULT_KINDS = {
    "silence": {"source"},                 # the source produces nothing
    "replay": {"source"},                  # a tag stream re-sends old claims
    "gate_extra": {"count"},               # the gate counts people who are not there
    "freeze": {"source"},                  # a depth camera (and its RGB image) re-sends its last frame, re-stamped
    "cover": {"source"},                   # the lens is covered: no depth, a black image
    "bump": {"source", "yaw_deg", "pitch_deg"},  # the camera is knocked out of its commissioned pose
    "tag_stuck": {"source", "tag"},        # an RTLS tag's reading stops moving
}


def _check_faults(fname: str, faults) -> None:
    """Every fault names a known kind and only the keys it takes: a typo never silently injects nothing."""
    if not isinstance(faults, list):
        raise ScenarioError(fname, "faults", "must be a list of [[faults]]")
    for i, f in enumerate(faults):
        kind = f.get("kind") if isinstance(f, dict) else None
        if kind not in FAULT_KINDS:
            raise ScenarioError(fname, f"faults[{i}].kind", f"must be one of {sorted(FAULT_KINDS)}")
        allowed = FAULT_KINDS[kind] | {"kind", "from_ms", "to_ms"}
        unknown = sorted(set(f) - allowed)
        if unknown:
            raise ScenarioError(fname, f"faults[{i}].{unknown[0]}", f"unknown key for a {kind!r} fault")
        if not isinstance(f.get("from_ms"), int):
            raise ScenarioError(fname, f"faults[{i}].from_ms", "is required (integer ms)")
        for key in FAULT_KINDS[kind] - {"count"}:
            if key not in f:
                raise ScenarioError(fname, f"faults[{i}].{key}", "is required")


def _merge(base: dict, over: dict) -> dict:
    """``over`` deep-merged into ``base``; a table's ``_remove = [keys]`` deletes those keys of it first."""
    out = copy.deepcopy(base)
    for k in over.get("_remove", ()):
        out.pop(k, None)
    for k, v in over.items():
        if k == "_remove":
            continue
        if isinstance(v, dict) and isinstance(out.get(k), dict):
            out[k] = _merge(out[k], v)
        else:
            out[k] = copy.deepcopy(v)
    return out


def load(path: Path | str) -> Scenario:
    path = Path(path)
    if not path.exists() and (SCENARIOS / path).exists():
        path = SCENARIOS / path
    if not path.exists() and (SCENARIOS / f"{path}.toml").exists():
        path = SCENARIOS / f"{path}.toml"
    fname = str(path)
    try:
        data = tomllib.loads(path.read_text())
    except FileNotFoundError:
        raise ScenarioError(fname, "<file>", "no such scenario file") from None
    except tomllib.TOMLDecodeError as exc:
        raise ScenarioError(fname, "<toml>", f"not valid TOML: {exc}") from None
    known = {"scenario", "cell_overrides", "clock", "depth", "stereo", "person_detector", "rtls", "gate", "machine",
             "bodies", "resets", "faults", "expect", "expect_sequence", "expect_rejections"}
    unknown = sorted(set(data) - known)
    if unknown:
        raise ScenarioError(fname, unknown[0], f"unknown table (allowed: {', '.join(sorted(known))})")
    sc = data.get("scenario")
    if not isinstance(sc, dict):
        raise ScenarioError(fname, "scenario", "the [scenario] table is required")
    for key in ("name", "cell", "duration_ms"):
        if key not in sc:
            raise ScenarioError(fname, f"scenario.{key}", "is required")
    cell_file = (path.parent / sc["cell"]) if (path.parent / sc["cell"]).exists() else CELLS / sc["cell"]
    if not cell_file.exists():
        raise ScenarioError(fname, "scenario.cell", f"cell file {sc['cell']!r} not found")
    try:
        cell_dict = tomllib.loads(cell_file.read_text())
    except tomllib.TOMLDecodeError as exc:
        raise ScenarioError(str(cell_file), "<toml>", f"not valid TOML: {exc}") from None
    cell_dict = _merge(cell_dict, data.get("cell_overrides", {}))
    try:
        config = CellConfig.from_dict(cell_dict)
    except ConfigError as exc:
        where = str(cell_file) + (" (with the scenario's cell_overrides)" if data.get("cell_overrides") else "")
        raise ScenarioError(where, exc.key, exc.rule) from None
    floor = tuple(cell_dict["cell"]["floor"])
    bodies, agv = [], None
    for i, raw in enumerate(data.get("bodies", [])):
        try:
            body = make_body(raw, f"bodies[{i}]", floor)
        except WorldError as exc:
            raise ScenarioError(fname, exc.key, exc.rule) from None
        if body.kind == "agv":
            if config.machine is None:
                raise ScenarioError(fname, f"bodies[{i}].kind", "an agv needs the blockade profile's [machine]")
            route = tuple(tuple(float(v) for v in p) for p in raw.get("route", []))
            if len(route) < 2:
                raise ScenarioError(fname, f"bodies[{i}].route", "an agv needs a route of at least 2 [x, y] points")
            agv = Agv(body, route, config.machine.max_speed_mps, config.machine.deceleration_mps2)
        bodies.append(body)
    names = [b.name for b in bodies]
    if len(set(names)) != len(names):
        raise ScenarioError(fname, "bodies", "body names must be unique")
    clock = data.get("clock", {})
    resets = [int(r["at_ms"]) for r in data.get("resets", [])]
    expects = []
    for i, e in enumerate(data.get("expect", [])):
        for key in ("from", "to"):
            if key not in e:
                raise ScenarioError(fname, f"expect[{i}].{key}", "is required")
        state = e.get("state")
        if state is not None and state not in Severity.__members__:
            raise ScenarioError(fname, f"expect[{i}].state", "must be SAFE, WARN, STOP or INTERLOCK")
        op = e.get("op", "==")
        if op not in ("==", ">=", "<="):
            raise ScenarioError(fname, f"expect[{i}].op", "must be '==', '>=' or '<='")
        expects.append(Expectation(str(e["from"]), str(e["to"]), state, op, bool(e.get("all", True)),
                                   e.get("reason"), e.get("why", ""), tuple(e.get("never_touch", ())),
                                   e.get("withdrawn"), e.get("withdrawn_absent")))
    _check_faults(fname, data.get("faults", []))
    seq = data.get("expect_sequence", {}).get("states")
    scen = Scenario(path, sc["name"], sc.get("title", sc["name"]), sc.get("reference", ""), cell_file, cell_dict,
                    config, int(sc["duration_ms"]), int(sc.get("seed", 0)), int(clock.get("decide_ms", 50)),
                    tuple(clock.get("room", (floor[0], floor[2], floor[1] - 0.6, floor[3], 3.0))),
                    data.get("depth", []), data.get("stereo", []), data.get("person_detector"), data.get("rtls"),
                    data.get("gate"), data.get("machine"), World(tuple(bodies), agv), resets,
                    data.get("faults", []), expects, seq, data)
    for i, e in enumerate(expects):          # parse every anchor now, so a typo fails before the run
        for key, text in (("from", e.start), ("to", e.end)):
            try:
                _parse_terms(text)
            except ValueError as exc:
                raise ScenarioError(fname, f"expect[{i}].{key}", str(exc)) from None
    return scen


def bundled() -> list[Path]:
    return sorted(SCENARIOS.glob("*.toml"))


# --- anchors: times computed from the script ------------------------------------------------------------------------
TERM = re.compile(r"\s*([+-]?)\s*(\d+|[a-z_]+(?:\([^)]*\))?)")


def _parse_terms(text: str):
    terms, pos = [], 0
    text = text.strip()
    first = True
    while pos < len(text):
        m = TERM.match(text, pos)
        if not m or (not first and not m.group(1)):
            raise ValueError(f"cannot read {text!r} at {text[pos:]!r} (terms like 'enter(p1, danger) + settle')")
        terms.append((-1 if m.group(1) == "-" else 1, m.group(2)))
        pos, first = m.end(), False
    if not terms:
        raise ValueError("empty time expression")
    return terms


class Anchors:
    """Times (ms) of scripted events, computed from the world's geometry and the scenario's script."""

    def __init__(self, scen: Scenario, agv_track: dict | None = None, step_ms: int = 10):
        self.scen, self.step = scen, step_ms
        self.agv_track = agv_track or {}
        cfg = scen.config
        periods = [d.get("period_ms", 100) + d.get("latency_ms", 20) for d in scen.depth + scen.stereo] or [100]
        self.named = {"settle": max(periods) + scen.decide_ms + 100, "hold": cfg.timing.hold_ns // 1_000_000,
                      "ttl": cfg.timing.ttl_ns // 1_000_000, "loss": cfg.timing.loss_timeout_ns // 1_000_000,
                      "end": scen.duration_ms, "start": 0, "cycle": scen.decide_ms}

    def zone_shape(self, name: str):
        for z in self.scen.config.zones:
            if z.name == name:
                return z.shape
        raise ValueError(f"unknown zone {name!r}")

    def footprint(self, body: str, t: int):
        if self.scen.world.agv is not None and body == self.scen.world.agv.body.name:
            return self.agv_track.get(t)
        return self.scen.world.footprint(body, t)

    def inside(self, body: str, zone: str, t: int) -> bool:
        fp = self.footprint(body, t)
        return fp is not None and overlaps(self.zone_shape(zone), fp)

    def value(self, term: str) -> int:
        if term.isdigit():
            return int(term)
        if term in self.named:
            return self.named[term]
        m = re.fullmatch(r"([a-z_]+)\(([^)]*)\)", term)
        if not m:
            raise ValueError(f"unknown time {term!r}")
        fn, args = m.group(1), [a.strip() for a in m.group(2).split(",")]
        if fn in ("enter", "exit"):
            body, zone = args
            entered = None
            for t in range(0, self.scen.duration_ms + 1, self.step):
                inside = self.inside(body, zone, t)
                if entered is None and inside:
                    entered = t
                    if fn == "enter":
                        return t
                elif entered is not None and not inside:
                    return t
            raise ValueError(f"the script never {'puts' if fn == 'enter' else 'takes'} {body} "
                             f"{'into' if fn == 'enter' else 'out of'} {zone}")
        if fn == "gap":
            # the first time the two bodies' footprints come within `metres` of each other (script / route)
            a, b, metres = args[0], args[1], float(args[2])
            for t in range(0, self.scen.duration_ms + 1, self.step):
                fa, fb = self.footprint(a, t), self.footprint(b, t)
                if fa is not None and fb is not None and distance(fa, fb) <= metres:
                    return t
            raise ValueError(f"{a} and {b} never come within {metres} m")
        if fn == "reset":
            return self.scen.resets[int(args[0]) - 1]
        if fn in ("fault", "fault_end"):
            f = self.scen.faults[int(args[0]) - 1]
            return int(f["from_ms"] if fn == "fault" else f.get("to_ms", self.scen.duration_ms))
        if fn == "appear":
            return int(self.scen.world.body(args[0]).appear_ms or 0)
        if fn == "leave":
            return int(self.scen.world.body(args[0]).leave_ms)
        raise ValueError(f"unknown time function {fn!r}")

    def time(self, text: str) -> int:
        return sum(sign * self.value(term) for sign, term in _parse_terms(text))


@dataclass
class Check:
    ok: bool
    text: str


def _holds(state: Severity, op: str, want: Severity) -> bool:
    return state == want if op == "==" else (state >= want if op == ">=" else state <= want)


def evaluate(scen: Scenario, decisions, anchors: Anchors, rejections=()) -> list[Check]:
    """decisions: [(now_ms, Decision)] in order; rejections: [(now_ms, source, reason)] of the kernel's verdicts."""
    checks = []
    for e in scen.raw.get("expect_rejections", []):
        t0, t1 = anchors.time(str(e["from"])), anchors.time(str(e["to"]))
        hits = [r for r in rejections if t0 <= r[0] < t1 and r[1] == e["source"]
                and (r[2] in e.get("reasons", [r[2]]))]
        outside = [r for r in rejections if r[1] == e["source"] and not t0 <= r[0] < t1]
        want = int(e.get("min_count", 1))
        ok = len(hits) >= want and (not e.get("only_inside", True) or not outside)
        label = f"{e.get('why', 'rejections')}: [{t0}, {t1}) ms: >= {want} claims of {e['source']} rejected " \
                f"({', '.join(e.get('reasons', ['any reason']))}), none outside the window"
        checks.append(Check(ok, label + ("" if ok else f" -- FAILED: {len(hits)} inside, {len(outside)} outside")))
    for e in scen.expects:
        try:
            t0, t1 = anchors.time(e.start), anchors.time(e.end)
        except ValueError as exc:
            checks.append(Check(False, f"[{e.start} .. {e.end}) {e.why}: {exc}"))
            continue
        window = [(t, d) for t, d in decisions if t0 <= t < t1]
        label = f"{e.why or 'expectation'}: [{t0}, {t1}) ms"
        if e.never_touch:
            a, b = e.never_touch
            gaps = [distance(fa, fb) for t in range(t0, t1 + 1, anchors.step)
                    if (fa := anchors.footprint(a, t)) is not None and (fb := anchors.footprint(b, t)) is not None]
            ok = bool(gaps) and min(gaps) > 0
            checks.append(Check(ok, f"{label}: {a} and {b} never touch (smallest gap "
                                    f"{min(gaps) if gaps else float('nan'):.2f} m)" + ("" if ok else " -- FAILED")))
            continue
        if not window:
            checks.append(Check(False, f"{label}: the window is empty"))
            continue
        problems = []
        if e.state is not None:
            want = Severity[e.state]
            good = [_holds(d.state, e.op, want) for _, d in window]
            if e.all and not all(good):
                t_bad, d_bad = next(w for w, g in zip(window, good) if not g)
                problems.append(f"at {t_bad} ms state {d_bad.state.name}, expected {e.op} {e.state}")
            if not e.all and not any(good):
                problems.append(f"no decision with state {e.op} {e.state}")
        if e.reason and not any(e.reason in d.reason_names() for _, d in window):
            problems.append(f"reason {e.reason} never given")
        named = [any(e.withdrawn in g for g in d.withdrawn) for _, d in window] if e.withdrawn else []
        if e.withdrawn and not (all(named) if e.all else any(named)):
            problems.append(f"withdrawn guarantee {e.withdrawn!r} not named")
        if e.withdrawn_absent and any(e.withdrawn_absent in g for _, d in window for g in d.withdrawn):
            problems.append(f"withdrawn guarantee {e.withdrawn_absent!r} named")
        want_text = (f"state {e.op} {e.state}" if e.state else "") + (f" reason {e.reason}" if e.reason else "")
        want_text += (f" withdrawn {e.withdrawn!r}" if e.withdrawn else "") + \
            (f" nothing withdrawn naming {e.withdrawn_absent!r}" if e.withdrawn_absent else "")
        quant = "always" if e.all else "at some point"
        checks.append(Check(not problems, f"{label}: {quant} {want_text.strip()}" +
                            (f" -- FAILED: {'; '.join(problems)}" if problems else "")))
    if scen.sequence:
        got = []
        for _, d in decisions:
            if not got or got[-1] != d.state.name:
                got.append(d.state.name)
        ok = got == list(scen.sequence)
        checks.append(Check(ok, f"state sequence {' > '.join(scen.sequence)}" +
                            ("" if ok else f" -- FAILED: got {' > '.join(got)}")))
    return checks
