"""The one place where the live view reads the kernel's internals (DESIGN §8 "Live view").

The view must draw what the kernel judged, not what a second implementation thinks it judged. So it runs a real
``Arbiter`` fed the same claims at the same times (as replay does), and just before each ``decide`` it takes from
the kernel, with the kernel's own functions, everything that decision is built from:

* the measurement (``kernel.abstract``: "abstract() measures"): the machine layers and their cells, every detection
  with the grid cells attributed to it and its shadow beyond the allowance, the unobserved watched cells, the tag
  readings; the facts of every object are those ``abstract()`` itself returns;
* the judgement (``kernel.step``: "step() judges"): which sources are fresh, which detections are evidence, the
  machine itself, merged, human, exception candidates, covered by a person detector, exempt; and, as a check, the
  whole ``step`` on the same facts, memory and timing.

Nothing here compares a measurement with a threshold or builds a shape: every judgement shown is one the kernel's
functions returned. The check makes that hold even when the arbiter changes: the view's ``step`` must produce the
decision's state, demand and reasons exactly, or ``consistent`` is False and the view draws no per-object geometry
(the decision alone, with the reason). The active exceptions and their time left are the Decision's own (H2).
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field

from kernel import abstract as K
from kernel import step as S
from kernel.facts import AbstractInput, TimingInput
from kernel.severity import Reason, ReasonCode, Severity
from models.geometry import Shape
from models.tagmatch import camera_error_m, match_radius


@dataclass(frozen=True)
class SeenObject:
    """A detection that is evidence in this decision, as the kernel measured and judged it."""

    ident: str
    source: str
    cls: str
    body: Shape
    human: bool                    # H1: step.human_evidence
    merged: bool                   # T3, H4: step.own_judgement == "merged"
    tag: str                       # a configured exception tag the kernel matched to it ("" if none)
    candidate: bool                # H2: step.exception_holds (zone, envelope, duration, fresh tag source)
    cells: int                     # grid cells attributed to it (footprint and shadow within the allowance)
    shadow_beyond: int             # its shadow cells beyond the allowance (counted unknown where unobserved)
    object_layers: tuple[Shape, ...]   # object, stop, warning (blockade profile); (body,) in the zones profile
    margins_m: tuple[float, ...]
    pairs: frozenset               # (machine layer, object layer) pairs that count: step.effective_overlaps
    zone: int                      # step.zone_of (NO_ZONE: it meets no machine layer)
    near: frozenset                # H1: other objects alongside it (step.alongside), for an exception candidate
    detector_covers: bool          # H3: step.detector_covers
    allowance: tuple[float, float, float, float] | None   # (cx, cy, envelope r, envelope + shadow allowance r)
    envelope_needed_m: float       # H2: the kernel's measured envelope (step compares it with the configured one)


@dataclass(frozen=True)
class TagSeen:
    tag: str
    x: float
    y: float
    dispersion: float
    match_radius: float            # the largest over the object sources (H2: dispersion + camera error + speed x age)
    matched: str                   # object ident or ""
    has_exception: bool


@dataclass(frozen=True)
class ActiveException:
    tag: str
    object: str
    zone: str
    started_ns: int | None         # the tag's first exempt decision, as the arbiter records it
    left_ns: int                   # the Decision's own time_left_ns (never below 0 here)


@dataclass
class KernelGeometry:
    now: int
    profile: str
    layer_names: tuple[str, ...]            # machine layers, innermost first
    layer_shapes: tuple[Shape, ...]
    object_layer_names: tuple[str, ...]
    # per machine layer: the grid cells from which an object occupying them meets it (the kernel's rasterisation,
    # an over-approximation of the shape: what attributed cells are judged against, T1 / V1)
    layer_cells: tuple[int, ...] = ()
    machine_body: Shape | None = None
    machine_pose: tuple[float, float, float, float] | None = None   # x, y, heading, reported speed
    stop_stretch_m: float | None = None     # how far the kernel's stop layer reaches ahead of the body (T2)
    own_area: Shape | None = None
    mask: Shape | None = None
    watched: int = 0
    observed: int = 0
    objects: list[SeenObject] = field(default_factory=list)
    self_detections: list[tuple[str, str, Shape]] = field(default_factory=list)
    not_fresh: list[tuple[str, str, Shape]] = field(default_factory=list)   # objects of sources not judged fresh
    unknown: list[tuple[str, int, frozenset]] = field(default_factory=list)
    tags: list[TagSeen] = field(default_factory=list)
    exempt: frozenset = frozenset()
    stale: tuple[str, ...] = ()
    lost: tuple[str, ...] = ()
    consistent: bool = True
    problem: str = ""
    expected: tuple | None = None           # (state, demand, reasons) of the view's own step: checked after decide


@dataclass
class Judged:
    geometry: KernelGeometry | None
    decision: object                         # kernel.Decision
    exceptions: list[ActiveException]
    health: object = None                    # kernel.step.Health of this decision's sources (C2); None if unread


def _machine_report(cfg, ctx):
    """The machine's newest accepted report, or None (a blockade cell always has a [machine])."""
    claim = ctx.claims.get(cfg.machine.source) if cfg.machine else None
    return claim.body if claim is not None else None


def judge(arbiter, now: int, with_geometry: bool = True) -> Judged:
    """Decide at ``now`` on ``arbiter`` and return the geometry the kernel judged with.

    The geometry is read *before* ``decide`` (from the memory ``decide`` reads), then checked against the
    decision. Never raises on a geometry problem: the geometry is then marked inconsistent and the decision is
    still the arbiter's own.
    """
    geometry = health = None
    try:                           # C2 as the step judges it: fresh, stale and lost sources (cheap: ages only)
        facts = AbstractInput(sources=K.source_facts(arbiter.config, arbiter._context(now)))
        health = S.source_health(facts, _timing(arbiter, now), arbiter.limits)
    except Exception:              # the page then says "unknown", never "fresh"
        health = None
    if with_geometry:
        try:
            geometry = _geometry(arbiter, now)
        except Exception as exc:   # the view never crashes the decision it follows: it draws no geometry
            geometry = _failed(arbiter, now, f"{type(exc).__name__}: {exc}")
    decision = arbiter.decide(now)
    if geometry is not None and geometry.consistent and geometry.expected != _outcome(decision):
        geometry = _failed(arbiter, now, "the kernel's step on the view's inputs differs from the decision")
    exceptions = [ActiveException(e.tag, e.object, e.zone, arbiter._exceptions.get(e.tag), max(e.time_left_ns, 0))
                  for e in decision.exceptions]
    return Judged(geometry, decision, exceptions, health)


def _failed(arbiter, now: int, problem: str) -> KernelGeometry:
    return KernelGeometry(now, arbiter.config.profile, (), (), (), consistent=False, problem=problem)


def _outcome(decision) -> tuple:
    return (int(decision.state), int(decision.demand), tuple(decision.reasons))


def _timing(arbiter, now: int) -> TimingInput:
    """The timing input ``Arbiter._decide`` hands to ``step`` (checked: see ``judge``)."""
    t = arbiter.config.timing
    return TimingInput(now, arbiter._reset_edge, arbiter._reset_clock_ok(now), t.hold_ns, t.max_cycle_ns,
                       arbiter._allowed_speed(now), tuple(sorted(arbiter._exceptions.items())),
                       frozenset(arbiter._expired))


def _measure(cfg, geo, ctx):
    """``kernel.abstract.measure`` (what ``abstract`` throws away: each detection's cells and shadow, the unknown
    regions' cells, the machine's layers, the tag readings), and the cells the depth sources report observed."""
    layers, seen, tags, regions = K.measure(cfg, geo, ctx)
    observed = 0   # for the view only (the kernel masks it itself)
    for claim in K.claims_of(cfg, ctx, "depth"):
        observed |= claim.body.coverage
    return layers, seen, tags, observed, regions


def _geometry(arbiter, now: int) -> KernelGeometry:
    cfg, geo = arbiter.config, arbiter.geometry
    ctx = arbiter._context(now)
    timing = _timing(arbiter, now)
    layers, seen, tags, observed, regions = _measure(cfg, geo, ctx)
    reference = K.abstract(cfg, geo, ctx)                 # the facts the decision is built from
    facts = reference.facts
    result = S.step(arbiter._machine, facts, timing, arbiter.tables, arbiter.limits)
    reasons = result.reasons or (ReasonCode(Severity.SAFE, Reason.CLEAR, "cell"),)   # as Arbiter._decision
    g = KernelGeometry(now, cfg.profile, K.layer_names(cfg), tuple(layers.shapes),
                       ("body",) if cfg.profile == "zones" else ("object", "stop", "warning"),
                       mask=cfg.mask if cfg.profile == "zones" else None, observed=observed,
                       expected=(result.state, result.demand, tuple(reasons)))
    # Every per-object drawing below is attributed to the kernel's facts by position: the reconstruction must
    # name the same objects and regions, in the same order, with the same tags.
    idents = [s.ident for s in seen] + [ident for ident, _ in regions]
    same = idents == [o.ident for o in facts.objects] and all(
        s.tag == f.tag or not cfg.exception_for(s.tag) for s, f in zip(seen, facts.objects))
    if not same:
        g.consistent, g.problem = False, "the view's measurement differs from the kernel's abstraction"
        return g
    judgement = S.judge(facts, timing, arbiter.limits)
    health = judgement.health
    g.stale, g.lost, g.exempt = health.stale, health.lost, judgement.exempt
    g.watched = layers.watched
    g.layer_cells = tuple(per_object_layer[0] for per_object_layer in layers.masks) if layers.shapes else ()
    if layers.own_body is not None:   # the self band around the machine's own body (T3): the step's tolerance
        g.own_area = layers.own_body.dilate(arbiter.limits.self_tolerance_m)
    if cfg.profile == "blockade":
        report = _machine_report(cfg, ctx)
        if report is not None and layers.shapes:
            g.machine_body = layers.shapes[0]
            g.machine_pose = (report.x, report.y, report.heading_rad, report.speed_mps)
            g.stop_stretch_m = _reach_ahead(layers.shapes[1], report.heading_rad) - _reach_ahead(
                layers.shapes[0], report.heading_rad)
    by_ident = {j.ident: j for j in judgement.judged}
    for s, f in zip(seen, facts.objects):
        j = by_ident.get(s.ident)
        if j is None:    # not evidence in this decision: the machine itself, or a source not judged fresh
            (g.not_fresh if s.source not in health.fresh else g.self_detections).append((s.ident, s.source,
                                                                                         s.obj.body))
            continue
        g.objects.append(_seen_object(s, j, judgement, cfg, geo, arbiter.limits))
    g.unknown = [(f.ident, mask, S.effective_overlaps(f, False))
                 for (_, mask), f in zip(regions, facts.objects[len(seen):])]
    g.tags = _tags(cfg, seen, tags)
    return g


def _reach_ahead(shape: Shape, heading: float) -> float:
    """How far a shape's core reaches along the heading (its largest projection on the unit heading vector)."""
    ux, uy = math.cos(heading), math.sin(heading)
    return max(x * ux + y * uy for x, y in shape.core)


def _seen_object(s, j, judgement, cfg, geo, limits) -> SeenObject:
    if cfg.profile == "zones":
        obj_layers, margins = (s.obj.body,), (0.0,)
    else:
        b = geo.person_layers(s.obj.body, s.obj.cls)
        obj_layers, margins = (b.object, b.stop, b.warning), geo.object_margins(s.obj.cls)
    allowance, near = None, frozenset()
    rule = cfg.exception_for(j.obj.tag) if j.obj.tag else None
    if rule is not None:
        cx, cy = s.obj.body.centroid()
        allowance = (cx, cy, rule.envelope_radius_m, rule.envelope_radius_m + rule.shadow_allowance_m)
        near = frozenset(o.ident for o in judgement.judged if o is not j and S.alongside(j.obj, o.obj, limits))
    return SeenObject(s.ident, s.source, s.obj.cls, s.obj.body, j.human, j.merged, j.obj.tag, j.candidate,
                      s.cells, s.shadow, obj_layers, tuple(margins), S.effective_overlaps(j.obj, j.merged),
                      S.zone_of(j.obj, j.merged), near, j.covered, allowance, j.obj.envelope_m)


def _tags(cfg, seen, tags) -> list[TagSeen]:
    """Each tag reading with the match radius ``kernel.abstract.match_exception_tags`` gives it (the largest over
    the object sources), and the object the kernel matched it to."""
    out = []
    sources = [cfg.source(src) for src in sorted({s.source for s in seen})]
    for tag, (reading, t_eff, _) in sorted(tags.items()):
        radius = 0.0
        for source in sources:
            rng = math.hypot(reading.x - source.origin[0], reading.y - source.origin[1])
            t_obj = next(s.t_eff for s in seen if s.source == source.id)
            radius = max(radius, match_radius(reading.dispersion, camera_error_m(
                source.position_error_m, source.position_error_per_m, rng), cfg.tag_max_speed_mps,
                abs(t_eff - t_obj) / 1e9))
        matched = next((s.ident for s in seen if s.tag == tag), "")
        out.append(TagSeen(tag, reading.x, reading.y, reading.dispersion, radius, matched,
                           cfg.exception_for(tag) is not None))
    return out


__all__ = ["ActiveException", "Judged", "KernelGeometry", "SeenObject", "TagSeen", "judge"]
