"""The one place where the live view reads the kernel's internals (DESIGN §8 "Live view").

The view must draw what the kernel judged, not what a second implementation thinks it judged. So it runs a real
``Arbiter`` fed the same claims at the same times (as replay does), and just before each ``decide`` it asks the
kernel's own abstraction code for the geometry of that decision: the machine layers, every fresh detection with the
grid cells attributed to it, the shadows beyond their allowances, the unobserved watched cells, the tag readings and
their matches. Everything else in ``workcell.view`` sees only the plain ``KernelGeometry`` below.

``judge(arbiter, now)`` is coded against the kernel API of today (``kernel.abstract`` computes the facts, step
judges) and, selected by that API, against its restructured form in which ``abstract()`` only measures and the
step judges (``_geometry_measuring``: there the Decision lists its active exceptions itself). When the kernel's
abstraction changes again, only this module is re-pointed. It also cross-checks itself:
the objects it reconstructs must equal the facts ``abstract()`` returns, or ``consistent`` is False and the view
refuses to draw the per-object geometry (it shows the decision alone, with a warning).

Active exceptions: the Decision does not yet list them (DESIGN §3 says it will). Until it does, they are DERIVED
here, clearly marked ``derived=True``: the EXCEPTION_GRANTED reasons of the decision, the arbiter's per-tag start
time, and the configured maximum duration give each one's time left.
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field

from models.geometry import Shape, contains
from models.tagmatch import camera_error_m, match_radius


@dataclass(frozen=True)
class SeenObject:
    """A fresh detection as the kernel judged it."""

    ident: str
    source: str
    cls: str
    body: Shape
    human: bool
    merged: bool
    tag: str                       # a configured exception tag matched to it ("" if none)
    candidate: bool                # the exception's zone, envelope and duration hold (H2)
    cells: int                     # grid cells attributed to it (footprint and shadow within the allowance)
    shadow_beyond: int             # its shadow cells beyond the allowance (counted unknown where unobserved)
    object_layers: tuple[Shape, ...]   # object, stop, warning (blockade profile); (body,) in the zones profile
    margins_m: tuple[float, ...]
    pairs: frozenset               # (machine layer, object layer) pairs that meet
    near: frozenset
    detector_covers: bool
    allowance: tuple[float, float, float, float] | None   # (cx, cy, envelope r, envelope + shadow allowance r)
    fits_envelope: bool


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
    started_ns: int
    left_ns: int
    derived: bool = True           # computed by the view, not listed by the Decision itself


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
    stretch_speed_mps: float | None = None
    own_area: Shape | None = None
    mask: Shape | None = None
    watched: int = 0
    observed: int = 0
    objects: list[SeenObject] = field(default_factory=list)
    self_detections: list[tuple[str, str, Shape]] = field(default_factory=list)
    unknown: list[tuple[str, int, frozenset]] = field(default_factory=list)
    tags: list[TagSeen] = field(default_factory=list)
    exempt: frozenset = frozenset()
    stale: tuple[str, ...] = ()
    lost: tuple[str, ...] = ()
    consistent: bool = True
    problem: str = ""


@dataclass
class Judged:
    geometry: KernelGeometry | None
    decision: object                         # kernel.Decision
    exceptions: list[ActiveException]


def judge(arbiter, now: int, with_geometry: bool = True) -> Judged:
    """Decide at ``now`` on ``arbiter`` and return the geometry the kernel judged with.

    The geometry is read *before* ``decide`` (the context ``decide`` builds from the same memory), the exceptions
    after it (the arbiter records a tag's first exempt decision in it). Never raises on a geometry problem: the
    geometry is then None and the decision is still the arbiter's own.
    """
    from kernel import abstract as K            # every kernel-internal name is used below, nowhere else
    from kernel import step as S
    exempt_objects = getattr(S, "exempt_objects", None)
    geometry = None
    if with_geometry:
        try:
            ctx = arbiter._context(now)
            if hasattr(K, "claims_of"):      # abstract() measures, step judges (the restructured kernel)
                geometry = _geometry_measuring(K, arbiter.config, arbiter.geometry, ctx)
            else:
                geometry = _geometry(K, exempt_objects, arbiter.config, arbiter.geometry, ctx)
        except Exception as exc:   # the view never crashes the decision it follows: it draws no geometry
            geometry = KernelGeometry(now, arbiter.config.profile, (), (), (), consistent=False,
                                      problem=f"{type(exc).__name__}: {exc}")
    decision = arbiter.decide(now)
    listed = getattr(decision, "active_exceptions", None)
    if listed is not None:                   # the Decision lists them itself: nothing derived
        if geometry is not None:
            geometry.exempt = frozenset(e.object for e in listed)
        return Judged(geometry, decision, [ActiveException(e.tag, e.object, e.zone, 0, max(e.time_left_ns, 0),
                                                           derived=False) for e in listed])
    exceptions = []
    for reason in decision.reasons:
        if reason.reason.name != "EXCEPTION_GRANTED":
            continue
        tag = reason.detail[4:] if reason.detail.startswith("tag ") else reason.detail
        rule = arbiter.config.exception_for(tag)
        started = arbiter._exceptions.get(tag, now)
        left = rule.max_duration_ns - (now - started) if rule is not None else 0
        zone = ""
        if geometry is not None:
            obj = next((o for o in geometry.objects if o.ident == reason.subject), None)
            if obj is not None and obj.pairs:
                zone = geometry.layer_names[min(m for m, _ in obj.pairs)]
        exceptions.append(ActiveException(tag, reason.subject, zone, started, max(left, 0)))
    return Judged(geometry, decision, exceptions)


def _geometry(K, exempt_objects, cfg, geo, ctx) -> KernelGeometry:
    """Mirror of ``kernel.abstract.abstract``: the same calls in the same order, keeping what it throws away (each
    detection's cells and shadow, the unknown regions' cells, the machine's layers, tag readings)."""
    layers = K.MachineLayers(geo, ctx)
    seen_all = []
    for role in ("depth", "person_detector"):        # collect_detections, keeping the machine's own detections
        for claim in K.fresh_claims(cfg, ctx, role):
            for obj in claim.body.objects:
                if K.own_detection(obj.body, layers) == "self":
                    seen_all.append((f"{claim.source}/{obj.ident}", claim.source, obj.body))
    seen = K.collect_detections(cfg, ctx, layers)
    tags = K.fresh_tags(cfg, ctx)
    if seen and tags:
        K.match_exception_tags(cfg, seen, tags)
    for s in seen:
        if s.tag:
            K.judge_candidate(s, cfg, ctx, geo, layers)
    observed = K.observed_cells(cfg, ctx)
    regions = K.unknown_regions(cfg, ctx, seen, layers, observed)
    reference = K.abstract(cfg, geo, ctx)
    # The facts of every object are the kernel's own; the reconstruction must name the same objects and regions,
    # in the same order, or the per-object geometry below would be attributed to the wrong facts.
    idents = [s.ident for s in seen] + [ident for ident, _ in regions]
    consistent = idents == [o.ident for o in reference.facts.objects]
    facts = list(reference.facts.objects[:len(seen)]) if consistent else []
    consistent = consistent and all((s.tag, s.candidate) == (f.tag, f.candidate) for s, f in zip(seen, facts))
    names = K.layer_names(cfg)
    g = KernelGeometry(ctx.now, cfg.profile, names, tuple(layers.shapes),
                       ("body",) if cfg.profile == "zones" else ("object", "stop", "warning"),
                       mask=cfg.mask if cfg.profile == "zones" else None, observed=observed,
                       stale=reference.facts.stale_sources, lost=reference.facts.lost_sources,
                       consistent=consistent, problem="" if consistent else
                       "the view's reconstruction differs from the kernel's abstraction")
    g.own_area = layers.own_area
    g.layer_cells = tuple(per_object_layer[0] for per_object_layer in layers.masks) if layers.shapes else ()
    g.watched = layers.watched
    g.exempt = exempt_objects(reference.facts)
    if cfg.profile == "blockade":
        report = K.machine_report(cfg, ctx)
        if report is not None and layers.shapes:
            g.machine_body = layers.shapes[0]
            g.machine_pose = (report.x, report.y, report.heading_rad, report.speed_mps)
            g.stretch_speed_mps = max(report.speed_mps, ctx.permitted_speed_mps,
                                      cfg.safe_speed * cfg.machine.max_speed_mps)
    if not consistent:
        return g
    for s, f in zip(seen, facts):
        if cfg.profile == "zones":
            obj_layers, margins = (s.obj.body,), (0.0,)
        else:
            b = geo.person_layers(s.obj.body, s.obj.cls)
            obj_layers, margins = (b.object, b.stop, b.warning), geo.object_margins(s.obj.cls)
        allowance, fits = None, False
        rule = cfg.exception_for(s.tag) if s.tag else None
        if rule is not None:
            cx, cy = s.obj.body.centroid()
            allowance = (cx, cy, rule.envelope_radius_m, rule.envelope_radius_m + rule.shadow_allowance_m)
            fits = contains(Shape.circle(cx, cy, rule.envelope_radius_m), s.obj.body)
        g.objects.append(SeenObject(s.ident, s.source, s.obj.cls, s.obj.body, s.human, s.merged, s.tag,
                                    s.candidate, s.cells, s.shadow, obj_layers,
                                    tuple(margins), f.overlaps, f.near, f.detector_covers, allowance, fits))
    g.self_detections = seen_all
    g.unknown = [(ident, mask, K.region_pairs(mask, layers)) for ident, mask in regions]
    sources = [cfg.source(src) for src in sorted({s.source for s in seen})]
    for tag, (reading, t_eff) in sorted(tags.items()):
        radius = 0.0
        for source in sources:
            rng = math.hypot(reading.x - source.origin[0], reading.y - source.origin[1])
            t_obj = next(s.t_eff for s in seen if s.source == source.id)
            radius = max(radius, match_radius(reading.dispersion, camera_error_m(
                source.position_error_m, source.position_error_per_m, rng), cfg.tag_max_speed_mps,
                abs(t_eff - t_obj) / 1e9))
        matched = next((s.ident for s in seen if s.tag == tag), "")
        g.tags.append(TagSeen(tag, reading.x, reading.y, reading.dispersion, radius, matched,
                              cfg.exception_for(tag) is not None))
    return g


def _geometry_measuring(K, cfg, geo, ctx) -> KernelGeometry:
    """The same for the restructured kernel, where ``abstract()`` only measures and ``kernel.step`` judges:
    freshness, the exception's limits and "the machine itself" are then judged by the step, so every detection is
    drawn, candidates are the objects the abstraction matched a configured tag to, and the exempt objects are the
    Decision's own active exceptions (set by ``judge`` after the decide)."""
    layers = K.MachineLayers(geo, ctx)
    seen = K.collect_detections(cfg, ctx, layers)
    tags = K.newest_tags(cfg, ctx)
    if seen and tags:
        K.match_exception_tags(cfg, seen, tags)
    for s in seen:
        if s.tag:
            K.attribute_shadow(s, cfg)
    observed = K.observed_cells(cfg, ctx)
    regions = K.unknown_regions(cfg, ctx, seen, layers, observed)
    reference = K.abstract(cfg, geo, ctx)
    idents = [s.ident for s in seen] + [ident for ident, _ in regions]
    consistent = idents == [o.ident for o in reference.facts.objects]
    facts = list(reference.facts.objects[:len(seen)]) if consistent else []
    consistent = consistent and all(s.tag == f.tag for s, f in zip(seen, facts))
    g = KernelGeometry(ctx.now, cfg.profile, K.layer_names(cfg), tuple(layers.shapes),
                       ("body",) if cfg.profile == "zones" else ("object", "stop", "warning"),
                       mask=cfg.mask if cfg.profile == "zones" else None, observed=observed, consistent=consistent,
                       problem="" if consistent else "the view's reconstruction differs from the kernel's abstraction")
    if not consistent:
        return g
    own_body = layers.own_body        # the step judges "the machine itself" within the self band around it
    g.own_area = own_body.dilate(cfg.self_tolerance_m) if own_body is not None else None
    g.watched = layers.watched
    g.layer_cells = tuple(per_object_layer[0] for per_object_layer in layers.masks) if layers.shapes else ()
    if cfg.profile == "blockade":
        report = K.machine_report(cfg, ctx)
        if report is not None and layers.shapes:
            g.machine_body = layers.shapes[0]
            g.machine_pose = (report.x, report.y, report.heading_rad, report.speed_mps)
            g.stretch_speed_mps = max(report.speed_mps, ctx.permitted_speed_mps,
                                      cfg.safe_speed * cfg.machine.max_speed_mps)
    for s, f in zip(seen, facts):
        if cfg.profile == "zones":
            obj_layers, margins = (s.obj.body,), (0.0,)
        else:
            b = geo.person_layers(s.obj.body, s.obj.cls)
            obj_layers, margins = (b.object, b.stop, b.warning), geo.object_margins(s.obj.cls)
        allowance, fits = None, False
        rule = cfg.exception_for(s.tag) if s.tag else None
        if rule is not None:
            cx, cy = s.obj.body.centroid()
            allowance = (cx, cy, rule.envelope_radius_m, rule.envelope_radius_m + rule.shadow_allowance_m)
            fits = contains(Shape.circle(cx, cy, rule.envelope_radius_m), s.obj.body)
        g.objects.append(SeenObject(s.ident, s.source, s.obj.cls, s.obj.body, bool(f.human or f.human_from),
                                    False, s.tag, s.ident in reference.tag_of, s.cells, s.shadow, obj_layers,
                                    tuple(margins), f.overlaps, frozenset(), False, allowance, fits))
    g.unknown = [(ident, mask, K.region_pairs(mask, layers)) for ident, mask in regions]
    sources = [cfg.source(src) for src in sorted({s.source for s in seen})]
    for tag, entry in sorted(tags.items()):
        reading, t_eff = entry[0], entry[1]
        radius = 0.0
        for source in sources:
            rng = math.hypot(reading.x - source.origin[0], reading.y - source.origin[1])
            t_obj = next(s.t_eff for s in seen if s.source == source.id)
            radius = max(radius, match_radius(reading.dispersion, camera_error_m(
                source.position_error_m, source.position_error_per_m, rng), cfg.tag_max_speed_mps,
                abs(t_eff - t_obj) / 1e9))
        matched = next((s.ident for s in seen if s.tag == tag), "")
        g.tags.append(TagSeen(tag, reading.x, reading.y, reading.dispersion, radius, matched,
                              cfg.exception_for(tag) is not None))
    return g
