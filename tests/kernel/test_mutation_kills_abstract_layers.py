"""kernel.abstract's machine side, pinned where mutation testing found it loosely tested
(docs/mutation/kernel.abstract.md): the layer pairs an object meets (T1, T2), the pairs an unobserved region meets
when the zones nest (V1), the machine's layers and own area built from its report (T2, T3, H4), the floor the
machine hides from a depth source and the part of it the shadow accounts for (H4, V1: DESIGN §3), the measurement
against the machine's own area (T3, H4), and the names of the blockade layers an exception lists (H2).

Oracles written here: each layer pair by its definition (an object layer is the body dilated by its margin, so it
meets a machine layer iff the body, or a cell the object occupies, lies within that margin of it), with the margins
of tests/kernel/seed_cells.py worked out by hand; braking distances v t_r + v^2 / 2a (seed 000 §2.3); the floor a
prism of height h_m hides from a camera at height h_c, by casting the ray from the camera to each floor point of a
fine lattice, and, from a camera right above the machine's centre, by similar triangles (the outline scaled by
h_c / (h_c - h_m) about the centre); distances between axis-aligned rectangles and discs worked out by hand.
"""
from __future__ import annotations

import math
import random

import pytest

from kernel import CellConfig
from kernel.abstract import (CellGeometry, Context, MachineLayers, abstract, layer_pairs, limits_of,
                             machine_shadow_cells, own_measurement)
from kernel.claims import Claim, DetectedObject, MachineReport, ObjectSnapshot
from models.geometry import EPS, Shape, distance, point_distance
from tests.kernel.seed_cells import (PERSON_STOP_M, PERSON_WARNING_M, RTLS_KEY_HEX, STRAIGHT, VEHICLE_EXTRA_M,
                                     blockade_text, zones_text)

MS = 1_000_000
T0 = 10_000 * MS
IN_PROCESS = 'masquerade_withdrawn_reason = "test cell: claims are submitted in-process, no socket"\n'


def machine_claim(x: float = 0.0, y: float = 0.0, heading: float = 0.0, velocity=(0.0, 0.0), t_ns: int = T0):
    return Claim("agv", "machine_state", 0, 1, t_ns, t_ns, MachineReport(x, y, heading, velocity, 0.0))


def objects_claim(source: str, coverage: int, objects=(), t_ns: int = T0) -> Claim:
    return Claim(source, "objects", 0, 1, t_ns, t_ns, ObjectSnapshot(coverage, tuple(objects)))


def machine_layers(cfg: CellConfig, *claims: Claim, permitted: float = 0.0) -> MachineLayers:
    ctx = Context(T0, {c.source: c for c in claims}, permitted, False)
    return MachineLayers(CellGeometry(cfg), ctx)


def rect_cells(grid, x0: float, y0: float, x1: float, y1: float) -> int:
    """The cells whose lower-left corner lies in [x0, x1] x [y0, y1] (corners given as cell corners)."""
    mask = 0
    for index in range(grid.ncells):
        cx, cy = grid.cell_bounds(index)[:2]
        if x0 - 1e-9 <= cx <= x1 + 1e-9 and y0 - 1e-9 <= cy <= y1 + 1e-9:
            mask |= 1 << index
    return mask


# --- the layer pairs an object meets (T1, T2) -------------------------------------------------------------------

# Seed 000's AGV at the origin heading +x, creeping forward (0.1 m/s, above the 0.02 m/s standstill tolerance), its
# layers sized for the 1 m/s SAFE permits: object / stop / warning reach 0.5 / 0.8 / 1.1 m behind it and 0.3 / 0.6 /
# 0.9 m aside (a few mm more for the tiny yaw sweep of STRAIGHT). An unknown object's or a person's layers are its body
# dilated by 0 / K x T = 0.8 / 0.8 + 1.0 m; a vehicle's by 0 / 2.8 / 3.8 m (its class margin adds 2.0 m).
UNKNOWN_MARGINS = (0.0, PERSON_STOP_M, PERSON_STOP_M + PERSON_WARNING_M)
VEHICLE_MARGINS = (0.0, PERSON_STOP_M + VEHICLE_EXTRA_M, PERSON_STOP_M + VEHICLE_EXTRA_M + PERSON_WARNING_M)
MARGINS = {"unknown": UNKNOWN_MARGINS, "human": UNKNOWN_MARGINS, "vehicle": VEHICLE_MARGINS}
AGV_CFG = CellConfig.from_toml(blockade_text(max_yaw_rate_rps=STRAIGHT))
AGV_LAYERS = machine_layers(AGV_CFG, machine_claim(velocity=(0.1, 0.0)))
AGV_GEO = AGV_LAYERS.geo
NAMES = ("object", "stop", "warning")


def pairs_by_definition(body: Shape, cells: int, cls: str) -> set[tuple[str, str]]:
    """(machine layer, object layer) meets iff the body, or a cell the object occupies, lies within the object
    layer's margin of the machine layer (the object layer is the body dilated by that margin)."""
    grid = AGV_CFG.grid
    squares = [Shape.rectangle(*grid.cell_bounds(i)) for i in grid.cells_of(cells)]
    pairs = set()
    for m, shape in enumerate(AGV_LAYERS.shapes):
        for o, margin in enumerate(MARGINS[cls]):
            if distance(shape, body) <= margin + EPS or any(distance(shape, sq) <= margin for sq in squares):
                pairs.add((NAMES[m], NAMES[o]))
    return pairs


def named(pairs) -> set[tuple[str, str]]:
    return {(NAMES[m], NAMES[o]) for m, o in pairs}


def cell_bit(x: float, y: float) -> int:
    return 1 << AGV_CFG.grid.cell_index(x, y)


FAR = Shape.rectangle(8.0, 8.0, 8.2, 8.2)        # a body far from every layer: only its cells can meet them


@pytest.mark.parametrize("body,cells,cls,expected", [
    # On the AGV's body: every layer of each side meets every layer of the other.
    (Shape.rectangle(-0.3, -0.1, -0.1, 0.1), 0, "unknown", {(m, o) for m in NAMES for o in NAMES}),
    # 0.2 m behind the AGV's back (x -0.5), within its stop layer (0.8 m behind): every pair but object x object.
    (Shape.rectangle(-0.9, -0.1, -0.7, 0.1), 0, "unknown", {(m, o) for m in NAMES for o in NAMES} - {NAMES[:1] * 2}),
    # 2.75 m behind the AGV's centre: 2.25 / 1.95 / 1.65 m from its object / stop / warning layer. Only the machine's
    # warning layer lies within the object's warning margin (1.8 m): warning x warning alone (a WARN).
    (Shape.rectangle(-2.95, -0.1, -2.75, 0.1), 0, "unknown", {("warning", "warning")}),
    # A vehicle 3.5 m behind: 3.0 / 2.7 / 2.4 m from the three layers; its margins 2.8 and 3.8 m.
    (Shape.rectangle(-3.7, -0.1, -3.5, 0.1), 0, "vehicle",
     {("object", "warning"), ("stop", "stop"), ("stop", "warning"), ("warning", "stop"), ("warning", "warning")}),
    # A far body whose cells (its shadow) include the cell x -2.75 .. -2.5 behind the AGV: 2.0 / 1.7 / 1.4 m from the
    # three layers; an unknown object occupying that cell reaches the stop and warning layers with its warning layer.
    (FAR, cell_bit(-2.6, 0.1), "unknown", {("stop", "warning"), ("warning", "warning")}),
    # The same for a vehicle occupying the cell x -3.75 .. -3.5 (3.0 / 2.7 / 2.4 m): its own larger margins count.
    (FAR, cell_bit(-3.6, 0.1), "vehicle",
     {("object", "warning"), ("stop", "stop"), ("stop", "warning"), ("warning", "stop"), ("warning", "warning")}),
    # A far body with a far cell (5 m beside the AGV): nothing meets.
    (FAR, cell_bit(0.1, 6.1), "unknown", set()),
    # A body far away, its cell on the AGV itself: every pair.
    (FAR, cell_bit(0.1, 0.1), "human", {(m, o) for m in NAMES for o in NAMES}),
], ids=["on the body", "just behind", "warning only", "vehicle behind", "cell behind", "vehicle's cell behind",
        "far cell", "cell on the body"])
def test_the_layer_pairs_an_object_meets_are_those_within_each_object_layers_margin(body, cells, cls, expected):
    """T1, T2: a pair (machine layer, object layer) meets iff the object layer (the body dilated by its margin:
    0 / K x T / K x T + the warning margin, a class margin only enlarging them) meets the machine layer, from the
    exact shapes or from a cell attributed to the object (its shadow counts as occupied by it). The distances are
    worked out in the comments. Pins the early return for objects whose outermost layer is apart (taken with the
    machine's warning layer and the object's own warning margin, and never when the object has cells), the
    class passed on to the object's layers and cell masks, and the cell test of each pair."""
    assert pairs_by_definition(body, cells, cls) == expected                    # the oracle agrees with the comments
    assert named(layer_pairs(body, cells, cls, AGV_GEO, AGV_LAYERS)) == expected


def test_the_layer_pairs_match_their_definition_for_bodies_anywhere_around_the_machine():
    """T1: 300 discs and rectangles of a few sizes within 7 m of the AGV, of every class: the pairs are exactly
    those of the definition (bodies within 1 mm of a margin, where rounding may decide, are left out)."""
    rng = random.Random(1301)
    checked = 0
    for _ in range(300):
        x, y, size = rng.uniform(-7, 7), rng.uniform(-7, 7), rng.choice([0.05, 0.2, 0.6])
        body = Shape.circle(x, y, size) if rng.random() < 0.5 else Shape.rectangle(x, y, x + size, y + 2 * size)
        cls = rng.choice(["unknown", "human", "vehicle"])
        gaps = [distance(shape, body) - margin for shape in AGV_LAYERS.shapes for margin in MARGINS[cls]]
        if any(abs(g) < 1e-3 for g in gaps):
            continue
        checked += 1
        assert named(layer_pairs(body, 0, cls, AGV_GEO, AGV_LAYERS)) == pairs_by_definition(body, 0, cls), (body, cls)
    assert checked > 250


def test_without_a_machine_report_the_machine_has_no_layers_and_no_own_area():
    """C2, V1: until the machine source has reported, the machine has no layers (the lost source demands
    INTERLOCK): no object meets any, nothing is the machine itself, no floor is its shadow, and only the fixed
    [[watched]] areas are watched."""
    cfg = CellConfig.from_toml(blockade_text(max_yaw_rate_rps=STRAIGHT) + "\n[[watched]]\ncircle = [3.0, 3.0, 0.5]\n")
    camera = objects_claim("cam1", cfg.grid.full_mask)
    layers = machine_layers(cfg, camera)
    assert layers.shapes == () and layers.outermost() is None
    assert layers.own_area(T0) is None and layers.certain_body(T0) is None
    assert layers.watched == cfg.grid.mask_of(Shape.circle(3.0, 3.0, 0.5))
    assert layer_pairs(Shape.circle(0.0, 0.0, 0.3), 0, "unknown", layers.geo, layers) == frozenset()
    ctx = Context(T0, {"cam1": camera}, 0.0, False)
    assert machine_shadow_cells(cfg, ctx, layers) == ({}, 0)


# --- the pairs of an unobserved region when the zones nest (V1, zones profile) ------------------------------------

def octagon(apothem: float) -> list[list[float]]:
    """A regular octagon about the origin whose edges lie ``apothem`` from it (its vertices at 22.5 deg + k 45 deg)."""
    a = apothem / math.cos(math.pi / 8)
    angles = [math.pi / 8 + k * math.pi / 4 for k in range(8)]
    return [[round(a * math.cos(t), 4), round(a * math.sin(t), 4)] for t in angles]


def test_an_unobserved_cell_counted_in_an_inner_zone_is_counted_in_every_zone_around_it():
    """V1, T2: the zones nest (check-config refuses a zone not containing the one inside it), so an unknown object
    counted in the interlock zone is in the danger and warning zones too. Here the interlock zone is a 3 m circle, the
    danger zone an octagon 3.05 m across its edges (it contains the circle and ISO 13855's 2.962 m), the warning zone
    a 4.5 m circle. The cell x 2.75 .. 3.0, y 2.5 .. 2.75 lies in the interlock circle's cells (a disc's cells may
    over-approximate: here its bounding square), not in the octagon's (its edge x + y = 3.05 sqrt 2 = 4.31 passes
    short of the cell's corner, 5.25), and within the warning circle. Unobserved, it meets all three zones."""
    text = zones_text(interlock=3.0).replace('kind = "danger"\ncircle = [0.0, 0.0, 3.2]',
                                             f'kind = "danger"\npolygon = {octagon(3.05)}')
    cfg = CellConfig.from_toml(text)
    geo = CellGeometry(cfg)
    assert [z.name for z in cfg.zones] == ["interlock", "danger", "warning"]
    cell = cfg.grid.cell_index(2.8, 2.6)
    assert [m >> cell & 1 for m in geo.zone_masks] == [1, 0, 1]              # the case this test is about
    ctx = Context(T0, {"cam1": objects_claim("cam1", cfg.grid.full_mask & ~(1 << cell))}, 0.0, False)
    (region,) = [o for o in abstract(cfg, geo, ctx).facts.objects if o.unobserved]
    assert region.overlaps == {(0, 0), (1, 0), (2, 0)}


# --- the machine's layers and own area from its report (T2, T3, H4) ---------------------------------------------

def agv_cell(**machine) -> CellConfig:
    """Seed 000's AGV cell (yaw rate bound STRAIGHT unless given) with [machine] keys replaced or added."""
    text = blockade_text(max_yaw_rate_rps=machine.pop("max_yaw_rate_rps", STRAIGHT), safe=machine.pop("safe", 1.0),
                         warn=machine.pop("warn", 0.5))
    for key, value in machine.items():
        if f"\n{key} = " in text:
            text = text.replace(next(line for line in text.splitlines() if line.startswith(f"{key} = ")),
                                f"{key} = {value}")
        else:
            text = text.replace("[machine]\n", f"[machine]\n{key} = {value}\n")
    return CellConfig.from_toml(text)


def test_the_layers_are_those_of_the_speed_safe_permits_whatever_the_current_state():
    """T2: the layers use max(reported, permitted, the speed SAFE permits). With max_speed 2 m/s and safe = 1.0 the
    AGV creeping at 0.1 m/s in INTERLOCK (permitted 0) gets the layers of 2 m/s: braking distance
    2 x 1 s + 2^2 / (2 x 0.5) = 6 m, so the stop layer reaches 0.5 + 6 + 0.3 = 6.8 m ahead and the warning layer
    6.8 + 0.3 + 2 m/s x 2 s = 11.1 m (the tiny yaw sweep adds a few mm)."""
    layers = machine_layers(agv_cell(max_speed_mps=2.0), machine_claim(velocity=(0.1, 0.0)), permitted=0.0)
    assert layers.speed_bound == 2.0
    assert layers.shapes[1].bbox()[2] == pytest.approx(6.8, abs=0.01)
    assert layers.shapes[2].bbox()[2] == pytest.approx(11.1, abs=0.01)


def test_a_report_above_the_safe_speed_bounds_how_far_the_body_moves():
    """T2, H4: a machine reporting 0.8 m/s where SAFE permits 0.5 m/s: the speed bound is the reported 0.8 m/s.
    A quarter second after the report every point of the 1.0 x 0.6 m body has moved at most 0.8 x 0.25 = 0.2 m plus
    half its diagonal x the turn (0.583 m x 0.001 rad/s x 0.25 s): the body it certainly covers is 0.4 m shorter
    and narrower, about the reported centre."""
    layers = machine_layers(agv_cell(safe=0.5, warn=0.5), machine_claim(velocity=(0.8, 0.0)), permitted=0.5)
    assert layers.speed_bound == 0.8
    moved = 0.8 * 0.25 + math.hypot(1.0, 0.6) / 2 * STRAIGHT * 0.25
    certain = layers.certain_body(T0 + 250 * MS)
    for got, want in zip(certain.bbox(), (-0.5 + moved, -0.3 + moved, 0.5 - moved, 0.3 - moved)):
        assert got == pytest.approx(want, abs=1e-9)


@pytest.mark.parametrize("machine,velocity,point,inside", [
    # The yaw rate bound (1 rad/s): over the 3 s stop horizon the braking paths (2 m) of the standing AGV fan out
    # within 3 rad of forwards and of backwards, every direction: (0, 2) beside its centre is in the stop layer ...
    ({"max_yaw_rate_rps": 1.0}, (0.0, 0.0), (0.0, 2.0), True),
    # ... which, without turning, reaches only 0.3 + 0.3 m aside.
    ({}, (0.0, 0.0), (0.0, 2.0), False),
    # A holonomic AGV at a standstill may leave in any direction: its stop layer reaches 0.3 + 2.0 + 0.3 m aside.
    ({"holonomic": "true"}, (0.0, 0.0), (0.0, 2.0), True),
    # Reporting 0.01 m/s, within the 0.02 m/s standstill tolerance: it may leave forwards or backwards, so the
    # stop layer reaches 0.5 + 2.0 + 0.3 m behind it ...
    ({}, (0.01, 0.0), (-2.0, 0.0), True),
    # ... but moving at 0.03 m/s forwards only 0.5 + 0.3 m behind.
    ({}, (0.03, 0.0), (-2.0, 0.0), False),
], ids=["yaw sweep", "no sweep", "holonomic standstill", "within standstill tolerance", "moving forward"])
def test_the_stop_layer_follows_the_configured_motion_of_the_machine(machine, velocity, point, inside):
    """T2 / docs/CONFIG.md: the stop layer is the body turned by up to +-w T, plus the braking paths (2 m at 1 m/s)
    within w T of the direction of travel, plus the stop margin (0.3 m); w the configured yaw rate bound, T = 1 s +
    1 m/s / 0.5 m/s^2 = 3 s. A holonomic machine at a standstill may leave in any direction, a non-holonomic one
    forwards or backwards; below the configured standstill tolerance the machine counts as standing."""
    layers = machine_layers(agv_cell(**machine), machine_claim(velocity=velocity))
    assert (point_distance(layers.shapes[1], *point) == 0.0) is inside


def test_the_own_area_is_the_reported_body_moved_by_at_most_the_speed_bound():
    """T3, H4 (DESIGN §3 "pose lag"): the AGV heading +y (its 1.0 m length along y) reports 1 m/s along its heading,
    the speed bound. Its own area at the report's time is its body; half a second later it is the body dilated by
    at most 1 m/s x 0.5 s = 0.5 m (and a hair for the turn): a point 0.45 m ahead of its front (y 0.5) is in it, one
    0.55 m ahead is not. Its own body (what the live view draws the self band around) is the reported body."""
    layers = machine_layers(AGV_CFG, machine_claim(heading=math.pi / 2, velocity=(0.0, 1.0)))
    for got, want in zip(layers.own_area(T0).bbox(), (-0.3, -0.5, 0.3, 0.5)):
        assert got == pytest.approx(want, abs=1e-12)
    for got, want in zip(layers.own_body.bbox(), (-0.3, -0.5, 0.3, 0.5)):
        assert got == pytest.approx(want, abs=1e-12)
    later = layers.own_area(T0 + 500 * MS)
    assert point_distance(later, 0.0, 0.5 + 0.45) == 0.0
    assert point_distance(later, 0.0, 0.5 + 0.55) > 0.04
    assert point_distance(later, 0.3 + 0.55, 0.0) > 0.04


# --- the measurement against the machine's own area (T3, H4) ----------------------------------------------------

def test_the_own_measurement_is_the_gap_to_the_own_area_and_the_reach_beyond_it():
    """T3, H4: a detection x 1.2 .. 1.5 beside an own area x 0 .. 1 (both y within 0 .. 0.6) is 0.2 m from it and
    reaches 0.5 m beyond it; measured on its visible part (x 1.2 .. 1.3) it reaches 0.3 m beyond. A detection inside
    the own area: 0 and 0. Without an own area nothing is measured: no gap, no reach (the facts' defaults)."""
    own = Shape.rectangle(0.0, 0.0, 1.0, 0.6)
    body = Shape.rectangle(1.2, 0.1, 1.5, 0.3)
    gap, excess = own_measurement(body, own)
    assert gap == pytest.approx(0.2, abs=1e-12) and excess == pytest.approx(0.5, abs=1e-12)
    gap, excess = own_measurement(body, own, Shape.rectangle(1.2, 0.1, 1.3, 0.3))
    assert gap == pytest.approx(0.2, abs=1e-12) and excess == pytest.approx(0.3, abs=1e-12)
    assert own_measurement(Shape.rectangle(0.2, 0.2, 0.4, 0.4), own) == (0.0, 0.0)
    assert own_measurement(body, None) == (None, 0.0)
    assert own_measurement(body, None, Shape.rectangle(1.2, 0.1, 1.3, 0.3)) == (None, 0.0)


def test_a_zones_cell_measures_detections_against_its_masked_envelope():
    """T3 (seed 001): in the zones profile the machine's own area is the masked envelope, a 1 m circle about the
    robot. A detection of the arm (a 0.2 m disc at x 0.3) lies inside it: 0 and 0. A disc of 0.2 m at x 2.0 is
    2.0 - 0.2 - 1.0 = 0.8 m from it and reaches 2.2 - 1.0 = 1.2 m beyond. A 0.3 m disc at x 0.9 reaches 0.2 m
    beyond, but the part the camera saw directly (0.15 m at x 0.75) stays inside: 0 and 0. Without a mask there is
    no own area: no gap, no reach."""
    objects = [DetectedObject("arm", Shape.circle(0.3, 0.0, 0.2), (0.0, 0.0), "unknown", False, 0),
               DetectedObject("near", Shape.circle(2.0, 0.0, 0.2), (0.0, 0.0), "unknown", False, 0),
               DetectedObject("merge", Shape.circle(0.9, 0.0, 0.3), (0.0, 0.0), "unknown", False, 0,
                              Shape.circle(0.75, 0.0, 0.15))]
    expected = {"cam1/arm": (0.0, 0.0), "cam1/near": (0.8, 1.2), "cam1/merge": (0.0, 0.0)}
    masked = CellConfig.from_toml(zones_text(danger=4.2, warning=5.5, mask=1.0))
    ctx = Context(T0, {"cam1": objects_claim("cam1", masked.grid.full_mask, objects)}, 0.0, False)
    facts = abstract(masked, CellGeometry(masked), ctx).facts
    got = {o.ident: (o.own_gap_m, o.own_excess_m) for o in facts.objects}
    assert set(got) == set(expected)
    for ident, (gap, excess) in expected.items():
        assert got[ident] == (pytest.approx(gap, abs=1e-9), pytest.approx(excess, abs=1e-9)), ident
    plain = CellConfig.from_toml(zones_text())
    facts = abstract(plain, CellGeometry(plain), ctx).facts
    assert {o.ident: (o.own_gap_m, o.own_excess_m) for o in facts.objects} == dict.fromkeys(expected, (None, 0.0))


# --- the floor the machine hides from a depth source (H4, V1) ---------------------------------------------------

# The AGV (1.0 x 0.6 m, 0.5 m tall) standing at (0.125, 0.125) heading +x: its body x -0.375 .. 0.625,
# y -0.175 .. 0.425, no edge on a cell edge of the 0.25 m grid.
CENTRE = (0.125, 0.125)
BODY = (-0.375, -0.175, 0.625, 0.425)


def shadow_cfg(*cameras: tuple[str, tuple[float, float] | None, float | None]) -> CellConfig:
    """Seed 000's AGV cell, 0.5 m tall, with these depth sources (id, origin, mounting height) in this order."""
    text = blockade_text(max_yaw_rate_rps=STRAIGHT).replace("[machine]\n", "[machine]\nheight_m = 0.5\n")
    text = text.replace(f'[[sources]]\nid = "cam1"\nrole = "depth"\nintegrity = "crc32"\n{IN_PROCESS}', "")
    for ident, origin, height in cameras:
        text += f'\n[[sources]]\nid = "{ident}"\nrole = "depth"\nintegrity = "crc32"\n{IN_PROCESS}'
        if origin is not None:
            text += f"origin = [{origin[0]}, {origin[1]}]\n"
        if height is not None:
            text += f"height_m = {height}\n"
    cfg = CellConfig.from_toml(text)
    assert [s.id for s in cfg.sources if s.role == "depth"] == [c[0] for c in cameras]
    return cfg


def shadow_of(cfg: CellConfig, coverage: dict, camera_t_ns: int = T0):
    claims = [machine_claim(*CENTRE)] + [objects_claim(s, cov, t_ns=camera_t_ns) for s, cov in coverage.items()]
    layers = machine_layers(cfg, *claims)
    ctx = Context(max(T0, camera_t_ns), {c.source: c for c in claims}, 0.0, False)
    return layers, machine_shadow_cells(cfg, ctx, layers)


def hidden_by_ray(camera: tuple[float, float], h_c: float, h_m: float, box, qx: float, qy: float) -> bool:
    """Is the floor point q hidden from the camera at height h_c by the prism box x [0, h_m]? The ray from q to the
    camera is at height z above q + (z / h_c)(C - q): q is hidden iff the floor segment from q to
    q + (h_m / h_c)(C - q) meets the box (clipped against the box's four sides)."""
    dx, dy = (camera[0] - qx) * h_m / h_c, (camera[1] - qy) * h_m / h_c
    lo, hi = 0.0, 1.0
    for p, q in ((-dx, qx - box[0]), (dx, box[2] - qx), (-dy, qy - box[1]), (dy, box[3] - qy)):
        if p == 0.0:
            if q < 0.0:
                return False
        elif p < 0.0:
            lo = max(lo, q / p)
        else:
            hi = min(hi, q / p)
    return lo <= hi


def cells_by_ray(grid, camera, h_c: float, h_m: float, slack: float) -> tuple[int, int]:
    """Brute force over a lattice of floor points 2.5 cm apart around the machine: (the cells holding a point
    hidden by the body shrunk by 1 mm, every one of which the shadow meets; the cells within ``slack`` of a point
    hidden by the body grown by 1 mm, which hold every cell the shadow can meet)."""
    shrunk = (BODY[0] + 1e-3, BODY[1] + 1e-3, BODY[2] - 1e-3, BODY[3] - 1e-3)
    grown = (BODY[0] - 1e-3, BODY[1] - 1e-3, BODY[2] + 1e-3, BODY[3] + 1e-3)
    surely, possibly = 0, 0
    for i in range(-80, 201):
        for j in range(-60, 61):
            x, y = i / 40, j / 40
            if hidden_by_ray(camera, h_c, h_m, grown, x, y):
                possibly |= grid.mask_of(Shape.circle(x, y, slack))
                if hidden_by_ray(camera, h_c, h_m, shrunk, x, y):
                    surely |= grid.mask_of(Shape.circle(x, y, 0.0))
    return surely, possibly


# From a camera right above the machine's centre at 1.5 m, the 0.5 m tall body's top outline is scaled by
# k = 1.5 / (1.5 - 0.5) = 1.5 about the centre and holds the body: the floor hidden is x -0.625 .. 0.875,
# y -0.325 .. 0.575. It meets the 35 cells with corners x -0.75 .. 0.75, y -0.5 .. 0.5 (7 x 5), and wholly holds the
# 15 with corners x -0.5 .. 0.5, y -0.25 .. 0.25 (5 x 3).
OVERHEAD = ("cam1", CENTRE, 1.5)


def test_the_floor_hidden_from_a_camera_above_the_machine_and_the_part_the_shadow_accounts_for():
    """H4, V1 (DESIGN §3): per depth source with a mounting height, the cells the machine may hide from it (every
    cell meeting its floor shadow); of those, the ones the shadow accounts for: reported observed by the source (its
    view ended on the machine), or wholly inside the shadow of the floor the body certainly covers (at the report's
    own time, the whole body: the 15 cells above). A source without a height (cam0, listed first) is not measured;
    the next one still is. cam1 reports observed the touched cells left of x 0 (the 15 with corners x -0.75 .. -0.25)
    and not the others: accounted are those 15 and the 9 wholly held cells with corners x 0 .. 0.5."""
    cfg = shadow_cfg(("cam0", None, None), OVERHEAD)
    grid = cfg.grid
    touched = rect_cells(grid, -0.75, -0.5, 0.75, 0.5)
    held = rect_cells(grid, -0.5, -0.25, 0.5, 0.25)
    surely, possibly = cells_by_ray(grid, CENTRE, 1.5, 0.5, 0.05)
    assert surely == touched == possibly                  # no edge of the shadow within 5 cm of a cell edge
    left = rect_cells(grid, -0.75, -0.5, -0.25, 0.5)
    coverage = grid.full_mask & ~(touched & ~left)
    layers, (hidden, accounted) = shadow_of(cfg, {"cam0": grid.full_mask, "cam1": coverage})
    assert hidden == {"cam1": touched}
    assert accounted == left | (held & ~left)
    assert bin(accounted).count("1") == 15 + 9


def test_the_shadows_of_every_depth_source_are_measured_and_what_each_accounts_for_adds_up():
    """H4, V1: a second camera at (-4.875, 0.125), also 1.5 m high, sees the machine from its back: its shadow runs
    from the body's back (x -0.375) to the top outline scaled by 1.5 about it (x up to 3.375), as a ray cast from
    the camera to every floor point shows. Both cameras report every cell observed: each accounts for its whole
    shadow, and the shadows add up (the overhead camera's column x -0.75 .. -0.5 lies outside the second's). No
    other cell is accounted (not even the floor's first one)."""
    cam2 = ("cam2", (-4.875, 0.125), 1.5)
    cfg = shadow_cfg(OVERHEAD, cam2)
    grid = cfg.grid
    surely, possibly = cells_by_ray(grid, cam2[1], 1.5, 0.5, 0.05)
    _, (hidden, accounted) = shadow_of(cfg, {"cam1": grid.full_mask, "cam2": grid.full_mask})
    assert set(hidden) == {"cam1", "cam2"}
    assert hidden["cam1"] == rect_cells(grid, -0.75, -0.5, 0.75, 0.5)
    assert surely & ~hidden["cam2"] == 0 and hidden["cam2"] & ~possibly == 0
    column = rect_cells(grid, -0.75, -0.5, -0.75, 0.5)
    assert column & hidden["cam2"] == 0
    assert accounted == hidden["cam1"] | hidden["cam2"]


def test_nothing_is_certain_long_after_the_machines_report_so_only_the_reported_cells_are_accounted_for():
    """H4: a camera sampled 1 s after the machine's report (speed bound 1 m/s): the machine may have moved 1 m, so
    nothing of the 0.6 m wide body is certain and no cell is accounted for by the certain body; its own area is the
    body dilated by 1 m, whose shadow from above (scaled by 1.5) is the floor x -0.625 .. 0.875, y -0.325 .. 0.575
    dilated by 1.5 m: the cells touched hold every cell within 1.5 m of it, and none further than 1.5 m on either
    axis. The camera reports the cells right of x 0 observed: exactly those it hides are accounted."""
    cfg = shadow_cfg(OVERHEAD)
    grid = cfg.grid
    later = T0 + 1000 * MS
    coverage = rect_cells(grid, 0.0, -10.0, 9.75, 9.75)
    layers, (hidden, accounted) = shadow_of(cfg, {"cam1": coverage}, camera_t_ns=later)
    assert layers.certain_body(later) is None
    shadow = Shape.rectangle(-0.625, -0.325, 0.875, 0.575)
    near, square = 0, 0
    for index in range(grid.ncells):
        x0, y0, x1, y1 = grid.cell_bounds(index)
        if distance(shadow, Shape.rectangle(x0, y0, x1, y1)) <= 1.5:
            near |= 1 << index
        if x1 >= -0.625 - 1.51 and x0 <= 0.875 + 1.51 and y1 >= -0.325 - 1.51 and y0 <= 0.575 + 1.51:
            square |= 1 << index
    assert near & ~hidden["cam1"] == 0 and hidden["cam1"] & ~square == 0
    assert hidden["cam1"] & ~coverage != 0                      # some hidden cells are not reported observed
    assert accounted == hidden["cam1"] & coverage


# --- the names of the blockade layers an exception lists (H2) -----------------------------------------------------

def test_an_exception_lists_blockade_layers_by_their_names():
    """H2 / docs/CONFIG.md: in the blockade profile an exception's zones name the machine's layers `stop` (with
    allow_danger) and `warning` (never `object`); the step sees them as layer indices, innermost first: object 0,
    stop 1, warning 2."""
    text = (blockade_text(max_yaw_rate_rps=STRAIGHT)
            + f'\n[[sources]]\nid = "rtls"\nrole = "rtls"\nintegrity = "hmac"\nkey_hex = "{RTLS_KEY_HEX}"\n'
            + '\n[[exceptions]]\ntag = "T-1"\nzones = ["stop", "warning"]\nallow_danger = true\n'
              'envelope_radius_m = 0.8\nmax_duration_ms = 10000\n'
            + '\n[[exceptions]]\ntag = "T-2"\nzones = ["warning"]\nenvelope_radius_m = 0.8\nmax_duration_ms = 10000\n')
    limits = limits_of(CellConfig.from_toml(text))
    assert {e.tag: e.zones for e in limits.exceptions} == {"T-1": frozenset({1, 2}), "T-2": frozenset({2})}
