"""abstract(): validated claims + geometry -> the finite facts that ``kernel.step`` decides on (DESIGN §4).

Everything safety-relevant that needs geometry is judged here, by the kernel itself, never by an adapter: which
machine layers each object meets (T1, T2), self-detection versus merge (T3), unobserved watched cells (V1), tag to
object matching and the exception's configured limits (H2), person-detector coverage (H3), who stands beside whom
(H1), freshness (C2) and the people count (F2). Only fresh claims are evidence for anything.
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field

from kernel.claims import Claim, DetectedObject, MachineReport, ObjectSnapshot, PeopleCount, TagSnapshot
from kernel.config import CellConfig
from kernel.facts import NO_ZONE, AbstractInput, ObjectFacts
from models.blockade import Blockade, machine_blockade, person_blockade
from models.geometry import EPS, Shape, contains, distance, point_distance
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
class ExceptionMemory:
    """Per tag: first exempt decision, and since when the tag has been seen outside all zones (H2)."""

    started: tuple[tuple[str, int], ...] = ()

    def started_at(self, tag: str) -> int | None:
        return dict(self.started).get(tag)


@dataclass(frozen=True)
class Context:
    now: int
    claims: dict                       # source id -> newest accepted Claim
    permitted_speed_mps: float         # what the current state lets a mobile machine do
    allowed_speed_mps: float           # permitted speed, or the previous one while the ramp time runs
    clock_fault: bool
    exceptions: ExceptionMemory = ExceptionMemory()
    expired_tags: frozenset[str] = frozenset()


@dataclass
class Abstraction:
    facts: AbstractInput
    evidence_since: int | None
    tag_of: dict[str, str] = field(default_factory=dict)        # object ident -> matched exception tag
    tag_outside: dict[str, bool] = field(default_factory=dict)  # fresh exception tags: outside every zone?
    observed_empty: bool = False                                 # no object, no unobserved watched cell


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


def cells_inside(grid, shape: Shape) -> int:
    """Cells wholly inside a shape: used wherever cells are exempted from watching (the masked envelope, an exempt
    vehicle's shadow allowance), so that never more than the configured region is left blind."""
    inside = 0
    for index in grid.cells_of(grid.mask_of(shape)):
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
            self.own_area = cfg.mask.dilate(cfg.self_tolerance_m) if cfg.mask is not None else None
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
    machine's own area for self-detection, and the watched cells."""

    def __init__(self, geo: CellGeometry, ctx: Context):
        cfg, grid = geo.cfg, geo.cfg.grid
        self.geo = geo
        if cfg.profile == "zones":
            self.shapes = tuple(z.shape for z in cfg.zones)
            self._masks = tuple((m,) for m in geo.zone_masks)
            self.own_area = geo.own_area
            self._watched = geo.watched | geo.extra_watched
            return
        report = machine_report(cfg, ctx)
        if report is None:   # never heard: the machine source is lost, which demands INTERLOCK (C2)
            self.shapes, self._masks, self.own_area, self._watched = (), (), None, geo.extra_watched
            return
        spec = cfg.machine
        body = oriented_rectangle(report.x, report.y, report.heading_rad, spec.length_m, spec.width_m)
        # T2: max(reported, permitted). The speed SAFE permits is used whatever the current state: a larger
        # stretch only over-approximates, and layers that shrank when WARN lowered the speed would let the
        # decision chatter between WARN and SAFE every cycle.
        speed = max(report.speed_mps, ctx.permitted_speed_mps, cfg.safe_speed * cfg.machine.max_speed_mps)
        layers = machine_blockade(body, report.heading_rad, speed, spec.reaction_time_s, spec.deceleration_mps2,
                                  spec.stop_margin_m, spec.warning_margin_m, spec.warning_time_s)
        self.shapes = (layers.object, layers.stop, layers.warning)
        self._masks = None   # computed on first use: only cells (shadows, unobserved regions) need them
        self.own_area = body.dilate(cfg.self_tolerance_m)
        self._warning = layers.warning
        self._watched = None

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
        if self._masks is None:
            margins, grid = self.geo.object_margins("unknown"), self.geo.cfg.grid
            self._masks = tuple(tuple(grid.mask_of(shape.dilate(m)) for m in margins) for shape in self.shapes)
        return self._masks

    def cell_mask(self, machine_layer: int, object_layer: int, cls: str) -> int:
        """Cells from which an object of this class, occupying them, reaches the machine layer with its layer."""
        margin = self.geo.object_margins(cls)[object_layer]
        if margin == self.geo.object_margins("unknown")[object_layer]:
            return self.masks[machine_layer][object_layer]
        return self.geo.cfg.grid.mask_of(self.shapes[machine_layer].dilate(margin))

    def outermost(self) -> Shape | None:
        return self.shapes[-1] if self.shapes else None


def machine_report(cfg: CellConfig, ctx: Context) -> MachineReport | None:
    claim = ctx.claims.get(cfg.machine.source) if cfg.machine else None
    return claim.body if claim is not None else None


def oriented_rectangle(x: float, y: float, heading: float, length: float, width: float) -> Shape:
    ux, uy = math.cos(heading), math.sin(heading)
    hl, hw = length / 2, width / 2
    return Shape.hull([(x + sx * hl * ux - sy * hw * uy, y + sx * hl * uy + sy * hw * ux)
                       for sx, sy in ((1, 1), (1, -1), (-1, -1), (-1, 1))])


# --- freshness (C2) ---------------------------------------------------------------------------------------------
def is_fresh(claim: Claim | None, now: int, ttl_ns: int) -> bool:
    """A claim is fresh at now iff now - t_eff < TTL (DESIGN §3 "Freshness")."""
    return claim is not None and now - claim.t_eff < ttl_ns


def source_health(cfg: CellConfig, ctx: Context):
    stale, lost, fresh_times = [], [], []
    for src in cfg.required_sources:
        claim = ctx.claims.get(src.id)
        if claim is None or ctx.now - claim.t_eff >= cfg.timing.loss_timeout_ns:
            lost.append(src.id)
        elif not is_fresh(claim, ctx.now, cfg.timing.ttl_ns):
            stale.append(src.id)
        else:
            fresh_times.append(claim.t_eff)
    evidence_since = min(fresh_times) if not stale and not lost and fresh_times else None
    return tuple(stale), tuple(lost), evidence_since


def fresh_claims(cfg: CellConfig, ctx: Context, role: str) -> list[Claim]:
    out = []
    for src in cfg.sources:
        claim = ctx.claims.get(src.id)
        if src.role == role and is_fresh(claim, ctx.now, cfg.timing.ttl_ns):
            out.append(claim)
    return out


# --- per-object judgement -----------------------------------------------------------------------------------------
@dataclass
class Seen:
    """A detection being abstracted."""

    ident: str
    source: str
    obj: DetectedObject
    t_eff: int
    merged: bool = False
    human: bool = False
    tag: str = ""
    candidate: bool = False
    cells: int = 0
    shadow: int = 0


def own_detection(body: Shape, layers: MachineLayers) -> str:
    """T3 (seed 000 §2.4): 'self' inside the machine's own area (+ tolerance), 'merged' if it extends beyond it."""
    if layers.own_area is None or not overlaps(layers.own_area, body):   # bounding boxes first: cheap
        return ""
    if contains(layers.own_area, body):
        return "self"
    return "merged"


def collect_detections(cfg: CellConfig, ctx: Context, layers: MachineLayers):
    seen: list[Seen] = []
    for role in ("depth", "person_detector"):
        for claim in fresh_claims(cfg, ctx, role):
            for obj in claim.body.objects:
                own = own_detection(obj.body, layers)
                if own == "self":
                    continue
                human = obj.cls == "human" or obj.human_evidence or role == "person_detector"
                seen.append(Seen(f"{claim.source}/{obj.ident}", claim.source, obj, claim.t_eff,
                                 merged=own == "merged", human=human, cells=obj.cells))
    detector_ids = person_detector_ids(cfg)
    detections = [s for s in seen if s.source in detector_ids]
    for s in seen:   # H1: human evidence from any source: a person detection overlapping this object
        if not s.human and any(overlaps(d.obj.body, s.obj.body) for d in detections):
            s.human = True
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
            if overlaps(shape, obj_shape) or (cells and cells & layers.cell_mask(m, o, cls)):
                pairs.add((m, o))
    return frozenset(pairs)


def innermost_zone(pairs: frozenset) -> int:
    return min((m for m, _ in pairs), default=NO_ZONE)


def layer_names(cfg: CellConfig) -> tuple[str, ...]:
    return tuple(z.name for z in cfg.zones) if cfg.profile == "zones" else ("object", "stop", "warning")


# --- exceptions (H2) --------------------------------------------------------------------------------------------
def fresh_tags(cfg: CellConfig, ctx: Context) -> dict:
    """Newest fresh reading per tag over every tag source: tag -> (reading, t_eff)."""
    best: dict = {}
    for claim in fresh_claims(cfg, ctx, "rtls"):
        for reading in claim.body.tags:
            if reading.tag not in best or best[reading.tag][1] < claim.t_eff:
                best[reading.tag] = (reading, claim.t_eff)
    return best


def match_exception_tags(cfg: CellConfig, seen: list[Seen], tags: dict) -> None:
    """H2: the kernel matches tags to objects itself, one tag to one object, per object source (two cameras may
    each see the same trolley). An ambiguous match gives no exception."""
    for src in sorted({s.source for s in seen}):
        source = cfg.source(src)
        objects = [s for s in seen if s.source == src]
        entries = []
        for tag, (reading, t_eff) in sorted(tags.items()):
            rng = math.hypot(reading.x - source.origin[0], reading.y - source.origin[1])
            age_s = abs(t_eff - objects[0].t_eff) / 1e9
            radius = match_radius(reading.dispersion, camera_error_m(source.position_error_m,
                                  source.position_error_per_m, rng), cfg.tag_max_speed_mps, age_s)
            entries.append((tag, reading.x, reading.y, radius))
        matches = match_tags(entries, [(s.ident, s.obj.body) for s in objects])
        for tag, ident in matches.items():
            target = next(s for s in objects if s.ident == ident)
            target.tag = tag


def judge_candidate(s: Seen, cfg: CellConfig, ctx: Context, geo: CellGeometry, layers: MachineLayers) -> None:
    """H2: the configured exception's zones, envelope and maximum duration; the shadow beyond its allowance
    stays unknown (DESIGN §3 "Coverage")."""
    rule = cfg.exception_for(s.tag)
    if rule is None:
        return
    cx, cy = s.obj.body.centroid()
    allowance = cells_inside_circle(cfg.grid, cx, cy, rule.envelope_radius_m + rule.shadow_allowance_m)
    s.shadow = s.obj.cells & ~allowance
    s.cells = s.obj.cells & allowance
    fits = contains(Shape.circle(cx, cy, rule.envelope_radius_m), s.obj.body)
    zone = innermost_zone(layer_pairs(s.obj.body, s.cells, s.obj.cls, geo, layers))
    zone_ok = zone == NO_ZONE or layer_names(cfg)[zone] in rule.zones
    started = ctx.exceptions.started_at(s.tag)
    duration_ok = s.tag not in ctx.expired_tags and (started is None or ctx.now - started < rule.max_duration_ns)
    s.candidate = fits and zone_ok and duration_ok   # human evidence and merges are judged by the step (H1)


# --- unknown regions (V1) -----------------------------------------------------------------------------------------
def observed_cells(cfg: CellConfig, ctx: Context) -> int:
    observed = 0
    for claim in fresh_claims(cfg, ctx, "depth"):
        observed |= claim.body.coverage
    return observed


def region_pairs(mask: int, layers: MachineLayers) -> frozenset:
    pairs = set()
    for m, per_object_layer in enumerate(layers.masks):
        for o, layer_mask in enumerate(per_object_layer):
            if mask & layer_mask:
                pairs.add((m, o))
    return frozenset(pairs)


# --- the abstraction -------------------------------------------------------------------------------------------
def abstract(cfg: CellConfig, geo: CellGeometry, ctx: Context) -> Abstraction:
    stale, lost, evidence_since = source_health(cfg, ctx)
    layers = MachineLayers(geo, ctx)
    seen = collect_detections(cfg, ctx, layers)
    tags = fresh_tags(cfg, ctx)
    if seen and tags:
        match_exception_tags(cfg, seen, tags)
    for s in seen:
        if s.tag:
            judge_candidate(s, cfg, ctx, geo, layers)
    observed = observed_cells(cfg, ctx)
    regions = unknown_regions(cfg, ctx, seen, layers, observed)
    objects = [object_facts(s, seen, regions, cfg, ctx, geo, layers) for s in seen]
    objects += [ObjectFacts(ident, "", region_pairs(mask, layers), unobserved=True)
                for ident, mask in regions]
    count, counts_zero = people_counts(cfg, ctx)
    facts = AbstractInput(tuple(objects), stale, lost, ctx.clock_fault, overspeed(cfg, ctx), count, counts_zero,
                          cfg.people_excluded)
    outside = {tag: tag_outside(reading, layers) for tag, (reading, _) in tags.items() if cfg.exception_for(tag)}
    empty = not seen and not regions
    return Abstraction(facts, evidence_since, {s.ident: s.tag for s in seen if s.candidate}, outside, empty)


def unknown_regions(cfg: CellConfig, ctx: Context, seen: list[Seen], layers: MachineLayers, observed: int):
    """V1: watched cells no fresh source observes, and an exempt candidate's shadow beyond its allowance that no
    other fresh source observes, each count as occupied by an unknown object."""
    regions = []
    unobserved = layers.watched_mask(observed)
    if unobserved:
        regions.append(("unobserved", unobserved))
    for s in seen:
        if s.shadow:
            elsewhere = 0
            for claim in fresh_claims(cfg, ctx, "depth"):
                if claim.source != s.source:
                    elsewhere |= claim.body.coverage
            beyond = s.shadow & ~elsewhere & layers.watched
            if beyond:
                regions.append((f"shadow:{s.ident}", beyond))
    return regions


def object_facts(s: Seen, seen: list[Seen], regions, cfg, ctx, geo: CellGeometry, layers) -> ObjectFacts:
    pairs = layer_pairs(s.obj.body, s.cells, s.obj.cls, geo, layers)
    near: frozenset[str] = frozenset()
    covers = False
    if s.candidate:
        near = near_objects(s, seen, regions, geo)
        covers = detector_covers(s, cfg, ctx)
    return ObjectFacts(s.ident, s.source, pairs, merged=s.merged, human=s.human, candidate=s.candidate,
                       tag=s.tag, detector_covers=covers, near=near,
                       counts_as_person=s.human or s.obj.cls == "unknown")


def near_objects(s: Seen, seen: list[Seen], regions, geo: CellGeometry) -> frozenset[str]:
    """H1: anyone within the human stop-layer distance (K x T) of the exempt object walks beside it."""
    reach = geo.person_stop_m
    near = {o.ident for o in seen if o is not s and distance(o.obj.body, s.obj.body) <= reach}
    around = geo.cfg.grid.mask_of(s.obj.body.dilate(reach))
    near |= {ident for ident, mask in regions if mask & around}
    return frozenset(near)


def detector_covers(s: Seen, cfg: CellConfig, ctx: Context) -> bool:
    """H3: a fresh person detector covers the object: every cell wholly inside its body, and the cell of its
    centroid (so the requirement is never empty). Its shadow is not part of it: the shadow within the configured
    allowance is the stated blind region of the exception, and beyond it stays unknown (V1)."""
    covered = 0
    for claim in fresh_claims(cfg, ctx, "person_detector"):
        covered |= claim.body.coverage
    centre = cfg.grid.cell_index(*s.obj.body.centroid())
    needed = cells_inside(cfg.grid, s.obj.body) | (1 << centre if centre is not None else 0)
    return centre is not None and needed & ~covered == 0


def tag_outside(reading, layers: MachineLayers) -> bool:
    outer = layers.outermost()
    return outer is not None and point_distance(outer, reading.x, reading.y) > 0


# --- counts and the machine's own report ----------------------------------------------------------------------------
def people_counts(cfg: CellConfig, ctx: Context):
    """F2: the highest fresh count; and whether every count source is fresh and reads zero."""
    gates = [s for s in cfg.sources if s.role == "gate"]
    fresh = [ctx.claims[s.id].body.count for s in gates if is_fresh(ctx.claims.get(s.id), ctx.now, cfg.timing.ttl_ns)]
    count = max(fresh) if fresh else None
    return count, bool(gates) and len(fresh) == len(gates) and all(c == 0 for c in fresh)


def overspeed(cfg: CellConfig, ctx: Context) -> bool:
    """A mobile machine reporting more than the permitted speed after the ramp time demands STOP."""
    if cfg.machine is None:
        return False
    claim = ctx.claims.get(cfg.machine.source)
    if not is_fresh(claim, ctx.now, cfg.timing.ttl_ns):
        return False   # its staleness already demands STOP (C2)
    return claim.body.speed_mps > ctx.allowed_speed_mps + 1e-9
