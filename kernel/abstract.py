"""abstract(): validated claims + geometry -> the measured facts that ``kernel.step`` judges (DESIGN §4).

``abstract()`` measures, ``step`` judges. Everything that needs geometry is measured here, by the kernel itself,
never by an adapter: which machine layers each object meets (T1, T2), how far a detection lies from and reaches
beyond the machine's own body (T3, H4), unobserved watched cells (V1), tag-to-object candidate matches (H2), the
envelope an object needs, person-detector coverage (H3), distances between objects (H1), the age of every source's
newest claim (C2) and the counts it reports (F2). Nothing here compares a measurement with a configured threshold
(TTL, loss timeout, hold, tolerance, reach, envelope, duration, speeds): ``kernel.step`` does, where the proofs
see it. Configured margins only build shapes (the layers, the shadow allowance).

Claims of every age are measured: freshness is the step's judgement. That is sound because every depth source is
required (C2): while one has no fresh claim the step demands at least STOP, whatever its objects and coverage
show; the step ignores the objects of every source it does not judge fresh.
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field

from kernel.claims import Claim, DetectedObject, ObjectSnapshot, PeopleCount, TagSnapshot
from kernel.config import CellConfig
from kernel.facts import NO_ZONE, AbstractInput, ExceptionLimit, Limits, ObjectFacts, SourceFacts, SourceLimit
from models.blockade import Blockade, person_blockade
from models.geometry import EPS, Shape, contains, distance, farthest_core_point_distance, point_distance
from models.motion import body_rectangle, floor_shadow, motion_blockade, pose_region
from models.geometry import overlaps as exact_overlaps
from models.tagmatch import camera_error_m, match_radius, match_tags


def overlaps(a: Shape, b: Shape) -> bool:
    """models.geometry.overlaps behind a bounding-box test: boxes further apart than its contact tolerance EPS
    mean shapes apart, so the shortcut never misses an overlap that overlaps() would report."""
    ax0, ay0, ax1, ay1 = a.bbox()
    bx0, by0, bx1, by1 = b.bbox()
    if ax1 + EPS < bx0 or bx1 + EPS < ax0 or ay1 + EPS < by0 or by1 + EPS < ay0:
        return False
    return exact_overlaps(a, b)


# --- what the arbiter remembers between decisions and hands in ---------------------------------------------------
@dataclass(frozen=True)
class Context:
    now: int
    claims: dict                       # source id -> newest accepted Claim
    permitted_speed_mps: float         # what the current state lets a mobile machine do (builds its layers)
    clock_fault: bool


@dataclass
class Abstraction:
    facts: AbstractInput
    tag_of: dict[str, str] = field(default_factory=dict)        # object ident -> matched exception tag
    # exception tags read by some tag source: tag -> (outside every zone?, the source of its newest reading)
    tag_outside: dict[str, tuple[bool, str]] = field(default_factory=dict)
    unobserved: bool = False                                     # some watched cell is unobserved


def limits_of(cfg: CellConfig) -> Limits:
    """The configured thresholds ``kernel.step`` compares the measurements with (C2, T3, H1, H2, H4)."""
    names = layer_names(cfg)
    exceptions = tuple(ExceptionLimit(r.tag, frozenset(i for i, n in enumerate(names) if n in r.zones),
                                      r.envelope_radius_m, r.max_duration_ns) for r in cfg.exceptions)
    standstill = cfg.machine.standstill_tolerance_mps if cfg.machine is not None else 0.0
    machine_height = cfg.machine.height_m if cfg.machine is not None else 0.0
    return Limits(tuple(SourceLimit(s.id, s.ttl_ns, s.loss_timeout_ns) for s in cfg.sources),
                  cfg.self_tolerance_m, cfg.person_speed_mps * cfg.person_response_s, exceptions, standstill,
                  machine_height, cfg.min_person_height_m)


def cells_inside_circle(grid, cx: float, cy: float, r: float) -> int:
    """Cells wholly inside a disc, row by row: a square is inside a disc iff its corners are, and in a row band the
    narrowest chord is at the band edge farthest from the centre. Exact, and O(rows) on every decision."""
    mask = 0
    for row in range(max(grid.row_of(cy - r), 0), min(grid.row_of(cy + r), grid.nrows - 1) + 1):
        y0 = grid.ymin + row * grid.res
        far = max(abs(y0 - cy), abs(y0 + grid.res - cy))
        if far >= r:
            continue
        half = math.sqrt(r * r - far * far)
        col0 = math.ceil((cx - half - grid.xmin) / grid.res - 1e-9)
        col1 = math.floor((cx + half - grid.xmin) / grid.res + 1e-9) - 1
        mask |= grid.span_mask(row, col0, col1)
    return mask


def cells_inside(grid, shape: Shape, among: int | None = None) -> int:
    """Cells wholly inside a shape: used wherever cells are exempted from watching (the masked envelope, an exempt
    vehicle's shadow allowance, the machine's own floor shadow), so that never more than the configured region is
    left blind. ``among``: only these cells are looked at (the others are not asked about)."""
    inside = 0
    candidates = grid.mask_of(shape) if among is None else (grid.mask_of(shape) & among if among else 0)
    for index in grid.cells_of(candidates):
        x0, y0, x1, y1 = grid.cell_bounds(index)
        if contains(shape, Shape.rectangle(x0, y0, x1, y1)):
            inside |= 1 << index
    return inside


# --- static geometry of the cell, computed once -------------------------------------------------------------------
class CellGeometry:
    def __init__(self, cfg: CellConfig):
        self.cfg = cfg
        grid = cfg.grid
        self.person_stop_m = cfg.person_speed_mps * cfg.person_response_s          # K x T (T2)
        if cfg.profile == "zones":
            self.zone_masks = tuple(grid.mask_of(z.shape) for z in cfg.zones)
            self.unwatched = self._cells_inside(cfg.mask) if cfg.mask is not None else 0
            self.watched = (self.zone_masks[-1] if self.zone_masks else 0) & ~self.unwatched
            self.own_body = cfg.mask
        self.extra_watched = 0
        for shape in cfg.watched:
            self.extra_watched |= grid.mask_of(shape)

    def _cells_inside(self, shape: Shape) -> int:
        return cells_inside(self.cfg.grid, shape)


    def class_margin(self, cls: str) -> float:
        """T2: a label can only enlarge margins: every object gets at least the human and the unclassified ones."""
        return max(self.cfg.class_margin(cls), self.cfg.class_margin("human"), self.cfg.class_margin("unknown"))

    def person_layers(self, body: Shape, cls: str) -> Blockade:
        """T2: every object gets at least the human margins; a class margin only enlarges them."""
        return person_blockade(body, self.cfg.person_speed_mps, self.cfg.person_response_s,
                               self.cfg.person_warning_margin_m, self.class_margin(cls))

    def object_margins(self, cls: str) -> tuple[float, ...]:
        stop = self.person_stop_m + self.class_margin(cls)
        return (0.0, stop, stop + self.cfg.person_warning_margin_m)


# --- the machine's layers ----------------------------------------------------------------------------------------
class MachineLayers:
    """The machine side of the matrix: shapes (innermost first), their cell masks dilated per object layer, the
    machine's own area (self-detection is measured against it, T3, H4), its floor shadow, and the watched cells."""

    def __init__(self, geo: CellGeometry, ctx: Context):
        cfg = geo.cfg
        self.geo = geo
        self.report, self.report_t_ns, self.speed_bound = None, 0, 0.0
        self._own_at: dict[int, Shape] = {}
        self._pair_masks: dict[tuple[int, int], int] = {}
        if cfg.profile == "zones":
            self.shapes = tuple(z.shape for z in cfg.zones)
            self._masks = tuple((m,) for m in geo.zone_masks)
            self.own_body = geo.own_body
            self._watched = geo.watched | geo.extra_watched
            return
        claim = ctx.claims.get(cfg.machine.source)
        if claim is None:   # never heard: the machine source is lost, which demands INTERLOCK (C2)
            self.shapes, self._masks, self.own_body, self._watched = (), (), None, geo.extra_watched
            return
        spec, report = cfg.machine, claim.body
        # T2: max(reported, permitted). The speed SAFE permits is used whatever the current state: a larger
        # stretch only over-approximates, and layers that shrank when WARN lowered the speed would let the
        # decision chatter between WARN and SAFE every cycle.
        speed = max(report.speed_mps, ctx.permitted_speed_mps, cfg.safe_speed * spec.max_speed_mps)
        self.report, self.report_t_ns, self.speed_bound = report, claim.t_ns, speed
        # T2 (issue 11 item 10): the layers stretched along the velocity vector, not the heading (a holonomic
        # machine driving sideways brakes sideways), and swept for the rotation the machine can make meanwhile.
        layers = motion_blockade(report.x, report.y, report.heading_rad, report.velocity[0], report.velocity[1],
                                 report.yaw_rate_rps, spec.length_m, spec.width_m, spec.reaction_time_s,
                                 spec.deceleration_mps2, spec.stop_margin_m, spec.warning_margin_m,
                                 spec.warning_time_s, permitted_speed_mps=speed,
                                 permitted_yaw_rate_rps=spec.max_yaw_rate_rps, holonomic=spec.holonomic,
                                 standstill_mps=spec.standstill_tolerance_mps)
        self.shapes = (layers.object, layers.stop, layers.warning)
        self._masks = None   # computed on first use: only cells (shadows, unobserved regions) need them
        self.own_body = layers.object
        self._warning = layers.warning
        self._watched = None

    def own_area(self, sample_t_ns: int) -> Shape | None:
        """T3, H4 (DESIGN §3 "pose lag"): the machine's own area at a snapshot's own sampling time: every place its
        body can occupy then, from its report moved by at most the speed bound (max(reported, permitted)) and the
        machine's yaw rate over the time between the two samples (both on the one host clock). The masked
        envelope in the zones profile; None without a machine report (nothing is "the machine itself")."""
        if self.report is None:
            return self.own_body
        if sample_t_ns not in self._own_at:
            r, spec = self.report, self.geo.cfg.machine
            self._own_at[sample_t_ns] = pose_region(
                r.x, r.y, r.heading_rad, r.velocity[0], r.velocity[1], r.yaw_rate_rps, self.report_t_ns,
                sample_t_ns, spec.length_m, spec.width_m, speed_bound_mps=self.speed_bound,
                yaw_rate_bound_rps=spec.max_yaw_rate_rps)
        return self._own_at[sample_t_ns]

    def certain_body(self, sample_t_ns: int) -> Shape | None:
        """H4: a part of the floor the machine's body certainly covers at ``sample_t_ns``: its reported body shrunk
        on every side by the farthest any of its points can move meanwhile (speed bound x dt plus half its diagonal
        x the turn; a rigid motion moving no point of the body further than that keeps the shrunk body inside
        the moved one). None when nothing is certain."""
        if self.report is None:
            return None
        r, spec = self.report, self.geo.cfg.machine
        dt_s = abs(sample_t_ns - self.report_t_ns) / 1e9
        yaw = max(abs(r.yaw_rate_rps), spec.max_yaw_rate_rps)
        moved = self.speed_bound * dt_s + math.hypot(spec.length_m, spec.width_m) / 2 * min(yaw * dt_s, math.pi)
        length, width = spec.length_m - 2 * moved, spec.width_m - 2 * moved
        if length <= 0 or width <= 0:
            return None
        return body_rectangle(r.x, r.y, r.heading_rad, length, width)

    def watched_mask(self, observed: int) -> int:
        """V1: the watched cells (the machine's warning layer, fixed watched areas) no fresh source observes.
        When the sources observe every cell of the grid, nothing is unobserved and the rasterisation is skipped."""
        full = self.geo.cfg.grid.full_mask
        if observed & full == full:
            return 0
        return self.watched & ~observed

    @property
    def watched(self) -> int:
        if self._watched is None:
            self._watched = self.geo.cfg.grid.mask_of(self._warning) | self.geo.extra_watched
        return self._watched

    @property
    def masks(self) -> tuple[tuple[int, ...], ...]:
        """Per machine layer, per object layer: the cells from which an unknown object reaches that layer."""
        if self._masks is None:   # blockade profile (the zones profile's masks are computed with the geometry)
            n_object = len(self.geo.object_margins("unknown"))
            self._masks = tuple(tuple(self.layer_mask(m, o) for o in range(n_object))
                                for m in range(len(self.shapes)))
        return self._masks

    def layer_mask(self, machine_layer: int, object_layer: int) -> int:
        """One entry of ``masks``, rasterised on first use (a region meeting the innermost pair needs no other)."""
        if self._masks is not None:
            return self._masks[machine_layer][object_layer]
        key = (machine_layer, object_layer)
        if key not in self._pair_masks:
            margin = self.geo.object_margins("unknown")[object_layer]
            self._pair_masks[key] = self.geo.cfg.grid.mask_of(self.shapes[machine_layer].dilate(margin))
        return self._pair_masks[key]

    def cell_mask(self, machine_layer: int, object_layer: int, cls: str) -> int:
        """Cells from which an object of this class, occupying them, reaches the machine layer with its layer."""
        margin = self.geo.object_margins(cls)[object_layer]
        if margin == self.geo.object_margins("unknown")[object_layer]:
            return self.layer_mask(machine_layer, object_layer)
        return self.geo.cfg.grid.mask_of(self.shapes[machine_layer].dilate(margin))

    def outermost(self) -> Shape | None:
        return self.shapes[-1] if self.shapes else None


# --- sources: ages and reports (C2, F2) ------------------------------------------------------------------------
def source_facts(cfg: CellConfig, ctx: Context) -> tuple[SourceFacts, ...]:
    """Every configured source, measured: the age of its newest accepted claim (now - t_eff) and its report."""
    out = []
    for src in cfg.sources:
        claim = ctx.claims.get(src.id)
        age = ctx.now - claim.t_eff if claim is not None else None
        count = claim.body.count if claim is not None and claim.kind == "people_count" else None
        speed = claim.body.speed_mps if claim is not None and claim.kind == "machine_state" else None
        out.append(SourceFacts(src.id, src.role, src.required, age, count, speed))
    return tuple(out)


def claims_of(cfg: CellConfig, ctx: Context, role: str) -> list[Claim]:
    """The newest accepted claim of every source with this role, whatever its age (the step judges freshness)."""
    return [ctx.claims[src.id] for src in cfg.sources if src.role == role and src.id in ctx.claims]


# --- per-object measurement -----------------------------------------------------------------------------------------
@dataclass
class Seen:
    """A detection being abstracted."""

    ident: str
    source: str
    obj: DetectedObject
    t_eff: int
    human: bool = False                       # the claim's own human evidence
    human_from: frozenset[str] = frozenset()  # person detectors with an overlapping detection
    own_gap: float | None = None
    own_excess: float = 0.0
    tag: str = ""
    tag_source: str = ""
    cells: int = 0
    shadow: int = 0


def farthest_from(outer: Shape, inner: Shape) -> float:
    """How far ``inner`` reaches beyond ``outer``: an upper bound of the distance of inner's farthest point from
    outer (distance to a convex set is convex, so its maximum over inner's core is at a vertex). With
    outer = Co + D(ro) and inner = Ci + D(ri): max over Ci's vertices of dist(v, Co) - ro + ri, and 0.0 when that
    is negative (inner lies inside outer). Exact when outer's core is a point or segment or inner's radius is 0."""
    reach = farthest_core_point_distance(outer, inner.core) - outer.radius + inner.radius
    return max(reach, 0.0)


def own_measurement(body: Shape, own: Shape | None, visible: Shape | None = None) -> tuple[float | None, float]:
    """T3, H4 (seed 000 §2.4): the detection's distance from the machine's own area at the detection's sampling
    time (``MachineLayers.own_area``: pose lag is handled by moving the pose, not by widening the band) and how far
    it reaches beyond it. The step compares both with the self band; a cell without an own area measures None.

    The reach beyond is measured on the part the sensor saw directly (``visible``) when the adapter reports it:
    the conservative footprint adds hidden depth away from the camera, which for the machine's own detection
    lies behind the machine's own surface. A merge with anything beside the machine shows in the visible part."""
    if own is None:
        return None, 0.0
    seen = visible if visible is not None else body
    return distance(own, body), farthest_from(own, seen)


def collect_detections(cfg: CellConfig, ctx: Context, layers: MachineLayers):
    seen: list[Seen] = []
    for role in ("depth", "person_detector"):
        for claim in claims_of(cfg, ctx, role):
            own = layers.own_area(claim.t_ns)
            for obj in claim.body.objects:
                gap, excess = own_measurement(obj.body, own, obj.visible)
                human = obj.cls == "human" or obj.human_evidence or role == "person_detector"
                seen.append(Seen(f"{claim.source}/{obj.ident}", claim.source, obj, claim.t_eff, human=human,
                                 own_gap=gap, own_excess=excess, cells=obj.cells))
    detector_ids = person_detector_ids(cfg)
    detections = [s for s in seen if s.source in detector_ids]
    for s in seen:   # H1: human evidence from any source: a person detection overlapping this object
        s.human_from = frozenset(d.source for d in detections
                                 if d.source != s.source and overlaps(d.obj.body, s.obj.body))
    return seen


def person_detector_ids(cfg: CellConfig) -> frozenset[str]:
    return frozenset(s.id for s in cfg.sources if s.role == "person_detector")


def layer_pairs(body: Shape, cells: int, cls: str, geo: CellGeometry, layers: MachineLayers) -> frozenset:
    """T1: (machine layer, object layer) pairs that meet, from the exact shapes and, over-approximately, the cells
    attributed to the object (its shadow counts as occupied by it)."""
    pairs = set()
    if geo.cfg.profile == "zones":
        for m, shape in enumerate(layers.shapes):
            if overlaps(shape, body) or cells & layers.masks[m][0]:
                pairs.add((m, 0))
        return frozenset(pairs)
    if not layers.shapes:
        return frozenset()
    outermost = body.dilate(geo.object_margins(cls)[-1])   # = the object's warning layer (person_blockade)
    if not cells and not overlaps(layers.shapes[-1], outermost):
        return frozenset()   # the layers nest: outermost apart means every pair apart
    obj_layers = geo.person_layers(body, cls)
    for m, shape in enumerate(layers.shapes):
        for o, obj_shape in enumerate((obj_layers.object, obj_layers.stop, obj_layers.warning)):
            if implied_by_nesting(pairs, m, o) or overlaps(shape, obj_shape) or \
                    (cells and cells & layers.cell_mask(m, o, cls)):
                pairs.add((m, o))
    return frozenset(pairs)


def implied_by_nesting(pairs: set, m: int, o: int) -> bool:
    """T1, T2: the layers nest on both sides (object within stop within warning), so a pair inside (m, o) that
    meets means (m, o) meets too (visited innermost first, the set stays up-closed). For shapes this only saves
    work; for cells it is the rule itself, since rasterised masks need not nest (a disc's cells are its bounding
    square, which can reach past an octagon around it): a cell in an inner zone counts in every zone around it."""
    return (m - 1, o) in pairs or (m, o - 1) in pairs


def layer_names(cfg: CellConfig) -> tuple[str, ...]:
    return tuple(z.name for z in cfg.zones) if cfg.profile == "zones" else ("object", "stop", "warning")


# --- exceptions (H2) --------------------------------------------------------------------------------------------
def newest_tags(cfg: CellConfig, ctx: Context) -> dict:
    """Newest reading per tag over every tag source: tag -> (reading, t_eff, source). The step judges whether
    the source is fresh; an older reading of a tag from another source can only make a match ambiguous.
    Two sources whose newest readings of a tag have the same t_eff and differ disagree about where the tag is:
    the tag then has no reading, so no exception can rest on it (H2: a disagreement reads as danger)."""
    best: dict = {}
    disputed: dict = {}                                   # tag -> the t_eff at which two readings differ
    for claim in claims_of(cfg, ctx, "rtls"):
        for reading in claim.body.tags:
            newest = best.get(reading.tag)
            if newest is None or newest[1] < claim.t_eff:
                best[reading.tag] = (reading, claim.t_eff, claim.source)
            elif newest[1] == claim.t_eff and newest[0] != reading:
                disputed[reading.tag] = claim.t_eff
    return {tag: entry for tag, entry in best.items() if disputed.get(tag) != entry[1]}


def match_exception_tags(cfg: CellConfig, seen: list[Seen], tags: dict) -> None:
    """H2: the kernel matches tags to objects itself, one tag to one object, per object source (two cameras may
    each see the same trolley). An ambiguous match gives no exception."""
    for src in sorted({s.source for s in seen}):
        source = cfg.source(src)
        objects = [s for s in seen if s.source == src]
        entries = []
        for tag, (reading, t_eff, _) in sorted(tags.items()):
            rng = math.hypot(reading.x - source.origin[0], reading.y - source.origin[1])
            age_s = abs(t_eff - objects[0].t_eff) / 1e9
            radius = match_radius(reading.dispersion, camera_error_m(source.position_error_m,
                                  source.position_error_per_m, rng), cfg.tag_max_speed_mps, age_s)
            entries.append((tag, reading.x, reading.y, radius))
        matches = match_tags(entries, [(s.ident, s.obj.body) for s in objects])
        for tag, ident in matches.items():
            target = next(s for s in objects if s.ident == ident)
            target.tag, target.tag_source = tag, tags[tag][2]


def attribute_shadow(s: Seen, cfg: CellConfig) -> None:
    """H2, V1: the cells a tagged vehicle occludes within its configured envelope plus shadow allowance are its
    own (a bounded blind region, like a light curtain's muting); the shadow beyond stays unknown (DESIGN §3
    "Coverage"). Whether the exception holds is the step's judgement."""
    rule = cfg.exception_for(s.tag)
    if rule is None:
        return
    cx, cy = s.obj.body.centroid()
    allowance = cells_inside_circle(cfg.grid, cx, cy, rule.envelope_radius_m + rule.shadow_allowance_m)
    s.shadow = s.obj.cells & ~allowance
    s.cells = s.obj.cells & allowance


def envelope_needed(body: Shape) -> float:
    """H2: the radius of the smallest disc about the body's centroid that holds the body (the envelope fit)."""
    cx, cy = body.centroid()
    return max(math.hypot(x - cx, y - cy) for x, y in body.core) + body.radius


# --- unknown regions (V1) -----------------------------------------------------------------------------------------
def region_pairs(mask: int, layers: MachineLayers) -> frozenset:
    """T1, V1: the layer pairs an unknown object occupying these cells meets, up-closed like the layers (the
    cell masks alone need not nest: see implied_by_nesting)."""
    pairs = set()
    n_object = 1 if layers.geo.cfg.profile == "zones" else len(layers.geo.object_margins("unknown"))
    for m in range(len(layers.shapes)):
        for o in range(n_object):
            if implied_by_nesting(pairs, m, o) or mask & layers.layer_mask(m, o):
                pairs.add((m, o))
    return frozenset(pairs)


# --- the abstraction -------------------------------------------------------------------------------------------
def measure(cfg: CellConfig, geo: CellGeometry, ctx: Context):
    """``abstract()``'s measuring steps up to the unknown regions: (the machine's layers, the detections with their
    matched tags and shadows, the newest tag readings, the unknown regions with their cells). The live view and the
    bounded proofs read from here what ``abstract()`` does not hand on."""
    layers = MachineLayers(geo, ctx)
    seen = collect_detections(cfg, ctx, layers)
    tags = newest_tags(cfg, ctx)
    if seen and tags:
        match_exception_tags(cfg, seen, tags)
    for s in seen:
        if s.tag:
            attribute_shadow(s, cfg)
    return layers, seen, tags, unknown_regions(cfg, ctx, seen, layers)


def abstract(cfg: CellConfig, geo: CellGeometry, ctx: Context) -> Abstraction:
    """Measure everything one decision needs (DESIGN §4); ``kernel.step`` judges it with ``limits_of(cfg)``."""
    layers, seen, tags, regions = measure(cfg, geo, ctx)
    objects = [object_facts(s, seen, regions, cfg, ctx, geo, layers) for s in seen]
    objects += [ObjectFacts(ident, "", region_pairs(mask, layers), unobserved=True,
                            machine_shadow=ident == MACHINE_SHADOW) for ident, mask in regions]
    facts = AbstractInput(tuple(objects), source_facts(cfg, ctx), ctx.clock_fault, cfg.people_excluded)
    outside = {tag: (tag_outside(reading, layers), source) for tag, (reading, _, source) in tags.items()
               if cfg.exception_for(tag)}
    return Abstraction(facts, {s.ident: s.tag for s in seen if s.tag and cfg.exception_for(s.tag)}, outside,
                       bool(regions))


MACHINE_SHADOW = "machine-shadow"


def machine_shadow_cells(cfg: CellConfig, ctx: Context, layers: MachineLayers) -> tuple[dict[str, int], int]:
    """H4, V1 (DESIGN §3): per depth source with a mounting height, the cells the mobile machine may hide from it
    (every cell meeting the floor shadow, ``models.motion.floor_shadow``, of the machine's own area at that claim's
    sampling time); and, of all those, the cells the shadow accounts for: wholly inside the shadow of the part of
    the floor the body certainly covers, or reported observed by the source (its view ended on the machine). A
    measurement only: whether the shadow is the machine's (a machine lower than the smallest person) is the
    step's judgement (``kernel.step.shadow_is_machine``)."""
    hidden: dict[str, int] = {}
    accounted = 0
    if layers.report is None:
        return hidden, accounted
    spec, grid = cfg.machine, cfg.grid
    for claim in claims_of(cfg, ctx, "depth"):
        src = cfg.source(claim.source)
        if src.height_m is None:
            continue   # check-config requires a height wherever the shadow can hide a person
        ox, oy = src.origin
        touched = grid.mask_of(floor_shadow(layers.own_area(claim.t_ns), ox, oy, src.height_m, spec.height_m))
        certain = layers.certain_body(claim.t_ns)
        # only the cells the source did not report observed need the shadow to account for them
        unreported = touched & ~claim.body.coverage
        inside = (cells_inside(grid, floor_shadow(certain, ox, oy, src.height_m, spec.height_m), unreported)
                  if certain is not None and unreported else 0)
        hidden[claim.source] = touched
        accounted |= inside | (touched & claim.body.coverage)
    return hidden, accounted


def unknown_regions(cfg: CellConfig, ctx: Context, seen: list[Seen], layers: MachineLayers):
    """V1: watched cells no source observes, and a tagged vehicle's shadow beyond its allowance that no other
    source observes, each count as occupied by an unknown object. (Coverage of every age counts here: every depth
    source is required, so one without a fresh claim demands STOP in the step whatever its coverage shows.)

    H4: where a depth source's view of the floor may end on the mobile machine, it did not see the floor there,
    whatever its coverage says: those cells are observed only by another source. The unobserved cells the
    machine's floor shadow accounts for form their own region (``MACHINE_SHADOW``), which the step attributes to
    the machine or leaves unknown; the rest are plain unobserved cells."""
    regions = []
    hidden, accounted = machine_shadow_cells(cfg, ctx, layers)
    observed = 0
    for claim in claims_of(cfg, ctx, "depth"):
        observed |= claim.body.coverage & ~hidden.get(claim.source, 0)
    unobserved = layers.watched_mask(observed)
    if unobserved & ~accounted:
        regions.append(("unobserved", unobserved & ~accounted))
    if unobserved & accounted:
        regions.append((MACHINE_SHADOW, unobserved & accounted))
    for s in seen:
        if s.shadow:
            elsewhere = 0
            for claim in claims_of(cfg, ctx, "depth"):
                if claim.source != s.source:
                    elsewhere |= claim.body.coverage
            beyond = s.shadow & ~elsewhere & layers.watched
            if beyond:
                regions.append((f"shadow:{s.ident}", beyond))
    return regions


def object_facts(s: Seen, seen: list[Seen], regions, cfg, ctx, geo: CellGeometry, layers) -> ObjectFacts:
    pairs = layer_pairs(s.obj.body, s.cells, s.obj.cls, geo, layers)
    distances: tuple = ()
    needed, covered = 0, ()
    envelope = 0.0
    tagged = bool(s.tag) and cfg.exception_for(s.tag) is not None
    if tagged:   # what the step needs to judge the exception (H1, H2, H3)
        distances = distances_from(s, seen, regions, cfg.grid)
        needed, covered = covering_detectors(s, cfg, ctx)
        envelope = envelope_needed(s.obj.body)
    return ObjectFacts(s.ident, s.source, pairs, human=s.human, human_from=s.human_from, own_gap_m=s.own_gap,
                       own_excess_m=s.own_excess, tag=s.tag if tagged else "",
                       tag_source=s.tag_source if tagged else "", envelope_m=envelope, needed_cells=needed,
                       covered_by=covered,
                       distances=distances, counts_as_person=s.human or s.obj.cls == "unknown")


def distances_from(s: Seen, seen: list[Seen], regions, grid) -> tuple[tuple[str, float], ...]:
    """H1: the distance from the object to every other detection and to the nearest cell of every unknown
    region (the step compares them with the human stop-layer distance)."""
    out = [(o.ident, distance(o.obj.body, s.obj.body)) for o in seen if o is not s]
    out += [(ident, distance_to_cells(grid, s.obj.body, mask)) for ident, mask in regions]
    return tuple(sorted(out))


def distance_to_cells(grid, body: Shape, mask: int) -> float:
    """The distance from a shape to the nearest cell of a mask (each cell a closed square), exactly: cells are
    visited nearest bounding box first, and the search stops once no remaining box can be nearer."""
    bx0, by0, bx1, by1 = body.bbox()
    candidates = []
    for index in grid.cells_of(mask):
        x0, y0, x1, y1 = grid.cell_bounds(index)
        dx, dy = max(x0 - bx1, bx0 - x1, 0.0), max(y0 - by1, by0 - y1, 0.0)
        candidates.append((math.hypot(dx, dy), index))
    candidates.sort()
    best = math.inf
    for lower, index in candidates:
        if lower > best:
            break
        best = min(best, distance(body, Shape.rectangle(*grid.cell_bounds(index))))
    return best


def covering_detectors(s: Seen, cfg: CellConfig, ctx: Context) -> tuple[int, tuple[tuple[str, int], ...]]:
    """H3: the cells a person detector must cover: every cell wholly inside its body, and the cell of its centroid
    (so the requirement is never empty); and what each person detector covers of them. Its shadow is not part of
    it: the shadow within the configured allowance is the stated blind region of the exception, and beyond it
    stays unknown (V1)."""
    centre = cfg.grid.cell_index(*s.obj.body.centroid())
    if centre is None:
        return 0, ()
    needed = cells_inside(cfg.grid, s.obj.body) | (1 << centre)
    return needed, tuple(sorted((claim.source, needed & claim.body.coverage)
                                for claim in claims_of(cfg, ctx, "person_detector")))


def tag_outside(reading, layers: MachineLayers) -> bool:
    outer = layers.outermost()
    return outer is not None and point_distance(outer, reading.x, reading.y) > 0
