"""The simulated cell's run loop: sensor frames -> perception adapters -> claims -> kernel -> speed and energy.

Time advances in 1 ms steps of an integer clock (``now`` in ns = ms x 10^6, so replay is exact). Each sensor samples
on its own period, its adapter's claim reaches the kernel after the sensor's latency; the host calls ``decide`` on
its own fixed cycle whether or not anything arrived (so silence is decided on, C2). Resets are button presses
(held 200 ms). Everything the kernel is given, and everything it answers, goes to the audit log.

Faults (``[[faults]]``): ``silence`` (a source produces nothing in [from, to)), ``replay`` (a tag stream re-sends
the frames it sent before ``from_ms``, verbatim, from ``from_ms`` to ``to_ms``), ``gate_extra`` (the gate counts
``count`` more people than are inside).
"""
from __future__ import annotations

import math
import sys
import time
from dataclasses import dataclass, field
from pathlib import Path

from kernel import Arbiter, Severity
from models.geometry import distance, Shape
from workcell.audit import AuditWriter, fresh_path
from workcell.scenario import Anchors, Check, Scenario, evaluate
from workcell import sensors as S

MS = 1_000_000
RESET_HOLD_MS = 200


@dataclass
class Snapshot:
    """What the cell looked like at one decision (for the cell-map pictures)."""

    t_ms: int
    state: str
    bodies: list            # (name, kind, footprint Shape, tag)
    objects: list           # (source, Shape, human_evidence)
    tags: list              # (tag, x, y, dispersion)
    coverage: int
    agv: object = None
    machine: tuple | None = None  # the machine controller's last report: (x, y, heading_rad, speed_mps)


@dataclass
class RunResult:
    scenario: Scenario
    decisions: list                       # [(now_ms, Decision)]
    checks: list[Check]
    log: Path | None
    head: dict | None
    verdict_counts: dict
    rejections: list                      # (now_ms, source, reason)
    nearest: list                         # [(now_ms, nearest distance m or None)]
    snapshots: list[Snapshot]
    detector_stats: dict | None
    detector_mode: str | None
    wall_s: float
    agv_track: dict = field(default_factory=dict)

    @property
    def passed(self) -> bool:
        return all(c.ok for c in self.checks)


class _Source:
    def __init__(self, name: str, period_ms: float, latency_ms: int, phase_ms: float = 0.0):
        self.name, self.period, self.latency = name, period_ms, latency_ms
        self.next = phase_ms
        self.seq = 0

    def due(self, t: int) -> bool:
        if t + 1e-9 >= self.next:
            self.next += self.period
            return True
        return False


class _AgvBody:
    """The closed-loop AGV as a body the renderers can draw (its pose is where it has driven to)."""

    def __init__(self, agv):
        self.agv, self.name, self.kind, self.size, self.tag = agv, agv.body.name, "agv", agv.body.size, ""

    def pose(self, t_ms):
        return self.agv.position()

    def footprint(self, t_ms):
        return self.agv.footprint()


def _silent(scen: Scenario, source: str, t: int) -> bool:
    return any(f["kind"] == "silence" and f["source"] == source and f["from_ms"] <= t < f.get("to_ms", 1 << 62)
               for f in scen.faults)


def _replaying(scen: Scenario, source: str, t: int):
    for f in scen.faults:
        if f["kind"] == "replay" and f["source"] == source and f["from_ms"] <= t < f.get("to_ms", 1 << 62):
            return f
    return None


def _sensor_fault(scen: Scenario, source: str, t: int):
    """The camera fault active at t (freeze, cover, bump), as the depth sensor takes it; None when healthy."""
    for f in scen.faults:
        if f["kind"] in ("freeze", "cover", "bump") and f["source"] == source \
                and f["from_ms"] <= t < f.get("to_ms", 1 << 62):
            return ("bump", float(f["yaw_deg"]), float(f["pitch_deg"])) if f["kind"] == "bump" else f["kind"]
    return None


def _stuck_tags(scen: Scenario, source: str, t: int) -> set:
    return {f["tag"] for f in scen.faults if f["kind"] == "tag_stuck" and f["source"] == source
            and f["from_ms"] <= t < f.get("to_ms", 1 << 62)}


def _diagnostic_notes(sensors: dict, seen: dict, t: int, writer) -> None:
    """Each change of an adapter's diagnostic verdict goes to the audit log as a note (why coverage or a tag
    reading was withdrawn): perception_adapters/diagnostics.py."""
    for name, why in sensors.items():
        if why != seen.get(name, ""):
            seen[name] = why
            if writer:
                writer.note(t * MS, f"diagnostic {name}: {why or 'healthy'}")


def _gate_extra(scen: Scenario, t: int) -> int:
    return sum(int(f.get("count", 1)) for f in scen.faults
               if f["kind"] == "gate_extra" and f["from_ms"] <= t < f.get("to_ms", 1 << 62))


def _nearest(scen: Scenario, bodies, t: int, agv_fp) -> float | None:
    """Ground truth: the nearest body to the robot's working envelope (zones) or to the AGV (blockade)."""
    cfg = scen.config
    if cfg.profile == "zones":
        hazard = cfg.mask if cfg.mask is not None else Shape.circle(*cfg.machine_position, 0.0)
    else:
        hazard = agv_fp
    if hazard is None:
        return None
    ds = [distance(hazard, b.footprint(t)) for b in bodies if b.kind != "agv"]
    return round(min(ds), 3) if ds else None


def run(scen: Scenario, out_dir: Path | None = None, progress=None, log_name: str | None = None) -> RunResult:
    start_wall = time.perf_counter()
    cfg = scen.config
    room = S.__dict__  # noqa: F841 (keeps the import explicit for readers)
    from workcell.sim.depth_camera import Room
    room = Room(*scen.room)
    depth, detector, stereo = {}, None, {}
    sources: list[_Source] = []
    for i, d in enumerate(scen.depth):
        mount = S.Mount(*d["mount"])
        depth[d["source"]] = S.DepthSensor(d["source"], cfg, mount, d.get("resolution", (336, 188)), room,
                                           scen.seed * 101 + i, d.get("noise"))
        sources.append(_Source(d["source"], d.get("period_ms", 100), d.get("latency_ms", 20), d.get("phase_ms", 0)))
    for i, d in enumerate(scen.stereo):
        stereo[d["source"]] = S.StereoSensor(d["source"], cfg, d["position"], d["target"],
                                             d.get("resolution", (320, 240)), scen.seed * 37 + i,
                                             d.get("num_disparities", 32))
        sources.append(_Source(d["source"], d.get("period_ms", 200), d.get("latency_ms", 40), d.get("phase_ms", 0)))
    pd = scen.person_detector
    if pd:
        if pd.get("mode", "model") == "hog":
            from workcell.hog_glue import HogOnRenders
            detector = HogOnRenders(pd["source"], cfg, depth[pd["camera"]], pd.get("hog_mode", "gated"),
                                    float(pd.get("min_person_px", 110)), scen.seed + 5)
        else:
            detector = S.PersonDetector(pd["source"], cfg, depth[pd["camera"]], pd.get("mode", "model"),
                                        float(pd.get("recall", 0.9)), float(pd.get("false_alarm", 0.0)),
                                        scen.seed + 5)
        detector_seq = 0
    rtls = None
    if scen.rtls:
        r = scen.rtls
        rtls = S.RtlsSensor(r["source"], cfg, r.get("setting", "850/512"), r.get("point", "A"),
                            r.get("origin", (cfg.grid.xmin, cfg.grid.ymin)), scen.seed + 9)
        sources.append(_Source(r["source"], rtls.period_ms, r.get("latency_ms", 5), r.get("phase_ms", 3)))
    gate = None
    if scen.gate:
        gate = S.GateSensor(scen.gate["source"], cfg)
        sources.append(_Source(gate.source, scen.gate.get("period_ms", 100), scen.gate.get("latency_ms", 5),
                               scen.gate.get("phase_ms", 7)))
    machine = None
    if scen.machine:
        machine = S.MachineSensor(scen.machine["source"], cfg)
        sources.append(_Source(machine.source, scen.machine.get("period_ms", 50), scen.machine.get("latency_ms", 5),
                               scen.machine.get("phase_ms", 2)))

    arb = Arbiter(cfg)
    writer = None
    log = None
    if out_dir is not None:
        out_dir = Path(out_dir)
        out_dir.mkdir(parents=True, exist_ok=True)
        # never overwrite or delete an earlier log: a rerun into the same folder gets the next free name
        log = fresh_path(out_dir / (log_name or f"{scen.name}.audit.jsonl"))
        writer = AuditWriter(log)
        writer.header(scen.name, cfg.raw, cfg.hash, {"scenario_file": scen.path.name, "seed": scen.seed})

    pending: list[tuple[int, int, dict]] = []     # (submit ms, order, claim)
    order = 0
    sent: dict[str, list] = {}                     # per source: claims already sent (for replay faults)
    replay_pos: dict[str, int] = {}
    decisions, rejections, nearest, snapshots = [], [], [], []
    counts: dict[str, int] = {}
    last_claims: dict[str, dict] = {}
    last_tags: list = []
    reset_events = sorted([(t, True) for t in scen.resets] + [(t + RESET_HOLD_MS, False) for t in scen.resets])
    agv = scen.world.agv
    agv_track: dict = {}
    speed_fraction = 0.0
    prev_state = None
    notes = {f["from_ms"]: f for f in scen.faults}
    total = scen.duration_ms
    next_progress = 0.0
    diagnosis: dict[str, str] = {}

    def submit_all(t: int):
        nonlocal pending
        due = sorted([p for p in pending if p[0] <= t], key=lambda p: (p[0], p[1]))
        pending = [p for p in pending if p[0] > t]
        for _, _, claim in due:
            verdict = arb.submit(claim, t * MS)
            vj = verdict.to_json()
            counts[vj["reason"]] = counts.get(vj["reason"], 0) + 1
            if not verdict.accepted:
                rejections.append((t, claim.get("source"), vj["reason"]))
            else:
                last_claims[claim["source"]] = claim
            if writer:
                writer.claim(t * MS, claim, vj)

    for t in range(0, scen.duration_ms + 1):
        if progress and t >= next_progress:
            progress(t, total)
            next_progress += total / 10
        if agv is not None:
            agv.command(speed_fraction, 0.001)
            agv_track[t] = agv.footprint() if t % 10 == 0 else None
        if t in notes and writer:
            f = notes[t]
            writer.note(t * MS, f"fault injected: {f['kind']} {f.get('source', '')} "
                                f"[{f['from_ms']}, {f.get('to_ms', 'end')}) ms")
        bodies = scen.world.present(t)
        for src in sources:
            if not src.due(t):
                continue
            name = src.name
            if _silent(scen, name, t):
                continue
            claim = None
            replay_fault = _replaying(scen, name, t)
            if replay_fault is not None:
                history = [c for c in sent.get(name, []) if int(c["t_ns"]) < replay_fault["from_ms"] * MS]
                if history:
                    k = replay_pos.get(name, 0) % len(history)
                    replay_pos[name] = k + 1
                    claim = history[k]
            elif name in depth:
                sensor = depth[name]
                sensor.fault = _sensor_fault(scen, name, t)
                seen_bodies = bodies + ([_AgvBody(agv)] if agv is not None else [])
                frame, names = sensor.render(seen_bodies, t)
                boxes = []
                if detector is not None and detector.depth is sensor and hasattr(detector, "adapter"):
                    snap = sensor.analyse(frame, t * MS)          # the real HOG adapter looks at it first
                    psnap = detector.detect(frame, names, bodies, t, snap)
                    if not _silent(scen, detector.source, t):
                        pending.append((t + src.latency, order, S._seal(cfg, psnap.claim)))
                        order += 1
                    claim = sensor.claim_of(snap, [tuple(b) for b in psnap.boxes])
                else:
                    if detector is not None and detector.depth is sensor:
                        boxes, floor_pts = detector.detect(frame, names, bodies, t)
                        if not _silent(scen, detector.source, t):
                            detector_seq += 1
                            pending.append((t + src.latency, order,
                                            detector.claim(t * MS, detector_seq, floor_pts)))
                            order += 1
                    claim = sensor.claim(frame, t * MS, boxes)
                found = {name: "; ".join(f.why for f in sensor.findings())}
                if detector is not None and detector.depth is sensor and hasattr(detector, "adapter"):
                    found[detector.source] = "; ".join(f.why for f in detector.adapter.findings if not f.healthy)
                _diagnostic_notes(found, diagnosis, t, writer)
            elif name in stereo:
                sensor = stereo[name]
                shapes = [(b.footprint(t), b.size[2]) for b in bodies]
                if agv is not None:
                    shapes.append((agv.footprint(), agv.body.size[2]))
                src.seq += 1
                claim = sensor.claim(sensor.boxes_of(shapes), t * MS, src.seq)
            elif rtls is not None and name == rtls.source:
                src.seq += 1
                rtls.stuck_fault = _stuck_tags(scen, name, t)
                readings = rtls.readings(bodies, t)
                claim = rtls.claim(t * MS, src.seq, readings)
                last_tags = [r for r in readings if r[0] not in rtls.stuck_tags]
                _diagnostic_notes({name: ", ".join(f"tag {tag} stuck" for tag in rtls.stuck_tags)},
                                  diagnosis, t, writer)
            elif gate is not None and name == gate.source:
                src.seq += 1
                inside = sum(1 for b in bodies if b.kind == "person")
                claim = gate.claim(t * MS, src.seq, inside + _gate_extra(scen, t))
            elif machine is not None and name == machine.source:
                src.seq += 1
                claim = machine.claim(t * MS, src.seq, agv.position())
            if claim is not None:
                if replay_fault is None:
                    sent.setdefault(name, []).append(claim)
                pending.append((t + src.latency, order, claim))
                order += 1
        submit_all(t)
        while reset_events and reset_events[0][0] == t:
            _, pressed = reset_events.pop(0)
            arb.set_reset_input(pressed, t * MS)
            if writer:
                writer.reset(t * MS, pressed)
        if t % scen.decide_ms == 0:
            d = arb.decide(t * MS)
            if writer:
                writer.decision(t * MS, d.canonical())
            decisions.append((t, d))
            speed_fraction = d.speed if d.energy else 0.0
            agv_fp = agv.footprint() if agv is not None else None
            nearest.append((t, _nearest(scen, bodies, t, agv_fp)))
            if d.state.name != prev_state:
                snapshots.append(_snapshot(t, d, bodies, last_claims, last_tags, cfg, agv_fp))
                prev_state = d.state.name
    head = writer.close() if writer else None
    if progress:
        progress(total, total)
    anchors = Anchors(scen, agv_track)
    checks = evaluate(scen, decisions, anchors, rejections)
    return RunResult(scen, decisions, checks, log, head, counts, rejections, nearest, snapshots,
                     detector.stats if detector else None, detector.adapter_name if detector else None,
                     time.perf_counter() - start_wall, agv_track)


def _snapshot(t, d, bodies, last_claims, last_tags, cfg, agv_fp) -> Snapshot:
    objects, coverage = [], 0
    for src, claim in sorted(last_claims.items()):
        if claim.get("kind") != "objects":
            continue
        role = cfg.source(src).role
        if role == "depth":
            coverage |= int(claim["body"]["coverage"], 16)
        for o in claim["body"]["objects"]:
            shape = Shape.hull([tuple(p) for p in o["footprint"]], o.get("radius", 0.0))
            objects.append((src, shape, bool(o.get("human_evidence")) or role == "person_detector"))
    body_list = [(b.name, b.kind, b.footprint(t), b.tag) for b in bodies]
    machine = None
    for claim in last_claims.values():
        if claim.get("kind") == "machine_state":
            b = claim["body"]
            machine = (b["position"][0], b["position"][1], b["heading_rad"], math.hypot(*b["velocity"]))
    return Snapshot(t, d.state.name, body_list, objects, list(last_tags), coverage, agv_fp, machine)


def timeline_text(result: RunResult, width: int = 72) -> str:
    """A compact one-line-per-change timeline: time, state, speed, nearest distance, main reasons."""
    lines, prev = [], None
    for (t, d), (_, near) in zip(result.decisions, result.nearest):
        key = (d.state, d.speed)
        if key == prev:
            continue
        prev = key
        reasons = sorted({r.reason.name for r in d.reasons if r.severity == d.demand or r.severity >= d.state})
        text = f"  {t / 1000:6.2f} s  {d.state.name:<9} speed {d.speed:.2f}"
        text += f"  nearest {near:.2f} m" if near is not None else "  nearest  -    "
        text += "  " + ",".join(reasons)
        lines.append(text[: width + 40])
    return "\n".join(lines)


def stderr_progress(label: str):
    def report(t, total):
        sys.stderr.write(f"\r  {label}: {100 * t / max(total, 1):3.0f}%")
        if t >= total:
            sys.stderr.write("\r" + " " * (len(label) + 10) + "\r")
        sys.stderr.flush()
    return report
