"""Unobserved watched cells (V1) at the edge of the floor grid, and "observed empty" for re-zeroing a count (F2).

The floor's first grid cell (index 0, the corner at the floor's minimum x and y) is bit 0 of every bitset: a slip
that reported it unobserved while every cell is observed, or missed it while it is not, would pass any test whose
scene stays in the middle of the floor.
"""
from __future__ import annotations

import pytest

from kernel import CellConfig, Reason, Severity
from kernel import wire
from kernel.abstract import overlaps
from models.geometry import EPS, Shape
from models.geometry import overlaps as exact_overlaps
from tests.kernel.seed_cells import (GATE_KEY_HEX, MS, STRAIGHT, TROLLEY_TAG, ExceptionSpec, blockade_cell, blockade_text, disc,
                                     layer_pairs_of, started, trolley, zones_cell)

# Seed 000's AGV parked at (-9, -9) heading +x (body x -9.5 .. -8.5, y -9.3 .. -8.7) beside the corner cell
# x -10 .. -9.75, y -10 .. -9.75 of the 20 m x 20 m floor (0.25 m grid). The cell's nearest point (-9.75, -9.75) is
# hypot(0.25, 0.45) = 0.515 m from the body's corner: outside the stop layer (body + 0.3 m behind and aside, 0.215 m
# away), inside the warning layer (body + 0.6 m). An unknown object there (stop margin 0.8 m, warning 1.8 m) meets
# every layer pair except object x object and stop x object (tests/kernel/seed_cells.py gives the sizes).
CORNER_AGV = (-9.0, -9.0, 0.0, 0.0)
CORNER_PAIRS = {("object", "stop"), ("object", "warning"), ("stop", "stop"), ("stop", "warning"),
                ("warning", "object"), ("warning", "stop"), ("warning", "warning")}


@pytest.mark.parametrize("corner_observed", [True, False])
def test_the_floors_first_cell_is_unobserved_exactly_when_no_source_observes_it(corner_observed):
    """V1: with the camera observing the whole floor nothing is unobserved (SAFE); without the corner cell, that
    cell, and only that cell, is an unknown object: it meets the layer pairs worked out above (STOP)."""
    cfg = blockade_cell(max_yaw_rate_rps=STRAIGHT)
    cell = started(cfg, agv=CORNER_AGV)
    assert cfg.grid.cell_index(-9.9, -9.9) == 0
    cell.coverage["cam1"] = cfg.grid.full_mask if corner_observed else cfg.grid.full_mask & ~1
    d = cell.step()
    if corner_observed:
        assert d.state == Severity.SAFE and d.reason_names() == {"CLEAR"}, d.reasons
    else:
        assert d.state == Severity.STOP and d.reason_names() == {"UNOBSERVED"}, d.reasons
        assert layer_pairs_of(d, "UNOBSERVED") == CORNER_PAIRS
        assert {r.subject for r in d.reasons} == {"unobserved"}, d.reasons     # A1: what the reason is about


def test_a_fully_observed_empty_cell_accepts_a_rezero_of_its_count():
    """F2 / WIRE_FORMAT: re-zeroing is accepted while the cell is observed empty; a camera that sees the whole
    floor and no object is exactly that, so an unobserved patch must not be invented there."""
    cell = started(zones_cell(gate=True))
    # sampled 1 ns after the gate's last claim: a source's sampling times strictly increase (C3)
    rezero = wire.seal(wire.people_count_claim("gate", 0, 10_000, cell.now + 1, 0, rezero=True), "hmac",
                       bytes.fromhex(GATE_KEY_HEX))
    verdict = cell.arb.submit(rezero, cell.now)
    assert verdict.accepted and verdict.reason == Reason.ACCEPTED, verdict
    assert verdict.detail == "people count re-zeroed while the cell was observed empty", verdict.detail


@pytest.mark.parametrize("scene", ["an object is seen", "a watched cell is unobserved"])
def test_a_rezero_is_refused_unless_the_cell_is_both_empty_and_fully_observed(scene):
    """F2: "observed empty" needs both: no object (even one outside every zone), and every watched cell observed
    (a person may stand in the one nobody sees)."""
    cfg = zones_cell(gate=True)
    cell = started(cfg)
    if scene == "an object is seen":
        cell.objects["cam1"] = [disc("far", 5.5, 5.5, 0.1)]             # outside both zones (4.5 m)
    else:
        cell.coverage["cam1"] = cfg.grid.full_mask & ~(1 << cfg.grid.cell_index(4.0, 0.0))   # in the warning zone
    cell.step()
    # sampled 1 ns after the gate's last claim: a source's sampling times strictly increase (C3)
    rezero = wire.seal(wire.people_count_claim("gate", 0, 10_000, cell.now + 1, 0, rezero=True), "hmac",
                       bytes.fromhex(GATE_KEY_HEX))
    verdict = cell.arb.submit(rezero, cell.now)
    assert (verdict.accepted, verdict.reason) == (False, Reason.REZERO_REFUSED), verdict


def test_after_an_internal_error_a_rezero_is_refused(monkeypatch):
    """E2, F2: a decision that fails inside the abstraction observed nothing; the "observed empty" of the decision
    before it must not let a re-zero through."""
    import kernel.arbiter as arbiter_module
    cell = started(zones_cell(gate=True))

    def failing(*args, **kwargs):
        raise RuntimeError("planted failure inside abstract()")
    monkeypatch.setattr(arbiter_module, "abstract", failing)
    cell.now += 50 * MS
    assert cell.arb.decide(cell.now).state == Severity.INTERLOCK
    rezero = wire.seal(wire.people_count_claim("gate", 0, 10_000, cell.now + 1, 0, rezero=True), "hmac",
                       bytes.fromhex(GATE_KEY_HEX))
    verdict = cell.arb.submit(rezero, cell.now)
    assert (verdict.accepted, verdict.reason) == (False, Reason.REZERO_REFUSED), verdict


# --- contact: the kernel's bounding-box shortcut in front of models.geometry.overlaps ------------------------------

@pytest.mark.parametrize("side", ["right", "left", "above", "below"])
@pytest.mark.parametrize("gap,meet", [(0.0, True), (EPS, True), (2 * EPS, False)])
def test_shapes_at_most_eps_apart_meet_on_every_side(side, gap, meet):
    """models.geometry: a gap of at most EPS (1e-9 m) reads as contact, never as apart (over-approximate). The
    kernel's faster overlaps() must agree on every side, at the boundary itself: the gaps here are exact floats
    (one edge on 0, the other on +-gap)."""
    a = {"right": Shape.rectangle(-1.0, -1.0, 0.0, 1.0), "left": Shape.rectangle(0.0, -1.0, 1.0, 1.0),
         "above": Shape.rectangle(-1.0, -1.0, 1.0, 0.0), "below": Shape.rectangle(-1.0, 0.0, 1.0, 1.0)}[side]
    b = {"right": Shape.rectangle(gap, -0.5, 1.0, 0.5), "left": Shape.rectangle(-1.0, -0.5, -gap, 0.5),
         "above": Shape.rectangle(-0.5, gap, 0.5, 1.0), "below": Shape.rectangle(-0.5, -1.0, 0.5, -gap)}[side]
    assert exact_overlaps(a, b) is meet                     # the reference
    assert overlaps(a, b) is meet and overlaps(b, a) is meet


@pytest.mark.parametrize("zones,cell_at", [
    ({"interlock": 1.0}, (4.0, 0.0)),      # three zones: the outermost (warning) is watched, not only the middle one
    ({"warning": 9.0}, (-5.9, -5.9)),      # a warning zone beyond the floor's corner: the corner cell is watched
])
def test_every_cell_of_the_outermost_zone_is_watched(zones, cell_at):
    """V1 (zones profile): the watched cells are those of the outermost zone (less a masked machine, none here). A
    cell of it that no source observes is an unknown object (WARN in the warning zone), wherever it lies: between
    the danger and warning circles of a three-zone cell, or in the floor's first cell (bit 0)."""
    cfg = zones_cell(**zones)
    cell = started(cfg)
    cell.coverage["cam1"] = cfg.grid.full_mask & ~(1 << cfg.grid.cell_index(*cell_at))
    d = cell.step()
    assert d.state == Severity.WARN and d.reason_names() == {"UNOBSERVED"}, d.reasons


# --- V1 in the blockade profile: the warning layer and the fixed [[watched]] areas -------------------------------

def blockade_with_watched(*areas: str) -> CellConfig:
    return CellConfig.from_toml(blockade_text(max_yaw_rate_rps=STRAIGHT) + "".join(f"\n[[watched]]\n{a}\n" for a in areas))


@pytest.mark.parametrize("areas", [
    ('circle = [-2.625, 0.125, 0.1]', 'circle = [8.0, 8.0, 1.0]'),     # the near area listed first ...
    ('circle = [8.0, 8.0, 1.0]', 'circle = [-2.625, 0.125, 0.1]'),     # ... or last: every area counts
])
def test_a_fixed_watched_area_is_watched_beyond_the_machines_warning_layer(areas):
    """V1 / docs/CONFIG.md: [[watched]] adds fixed areas to the machine's warning layer. The AGV at the origin
    heading +x has its stop and warning layers reaching 0.8 and 1.1 m behind; the grid cell x -2.75 .. -2.5,
    y 0 .. 0.25 lies outside both, 1.7 and 1.4 m from them, within an unknown object's warning margin (1.8 m).
    Unobserved, it is an unknown object only because a watched area covers it: STOP (stop x warning)."""
    cfg = blockade_with_watched(*areas)
    cell = started(cfg, agv=(0.0, 0.0, 0.0, 0.1))      # creeping forward: its layers are stretched ahead only
    cell.coverage["cam1"] = cfg.grid.full_mask & ~(1 << cfg.grid.cell_index(-2.6, 0.1))
    d = cell.step()
    assert d.state == Severity.STOP and d.reason_names() == {"UNOBSERVED"}, d.reasons
    assert layer_pairs_of(d, "UNOBSERVED") == {("stop", "warning"), ("warning", "warning")}
    plain = started(blockade_cell(max_yaw_rate_rps=STRAIGHT), agv=(0.0, 0.0, 0.0, 0.1))
    plain.coverage["cam1"] = cfg.grid.full_mask & ~(1 << cfg.grid.cell_index(-2.6, 0.1))
    assert plain.step().state == Severity.SAFE                       # without the area nobody watches that cell


def test_the_floors_first_cell_outside_every_watched_area_is_not_watched():
    """V1: bit 0 is watched only if the warning layer or an area covers it. The AGV at (-8, -9): the corner cell is
    1.33 m from its body, outside its warning layer (0.6 m aside and behind) though within an unknown object's
    warning margin of it: unobserved, it changes nothing (SAFE)."""
    cfg = blockade_cell(max_yaw_rate_rps=STRAIGHT)
    cell = started(cfg, agv=(-8.0, -9.0, 0.0, 0.1))    # creeping forward (+x): nothing stretched behind it
    cell.coverage["cam1"] = cfg.grid.full_mask & ~1
    d = cell.step()
    assert d.state == Severity.SAFE and d.reason_names() == {"CLEAR"}, d.reasons


def test_an_exempt_trolleys_shadow_in_the_floors_first_cell_is_an_unknown_object():
    """V1 / H2: the cells a detection claims beyond its exception's shadow allowance count as unobserved unless
    another depth camera observes them. A trolley whose shadow is the floor's first cell (bit 0), watched because
    the warning zone (9 m) reaches past the floor's corner, and no second camera: that cell is an unknown object in
    the warning zone, which cancels the exception (WARN)."""
    cfg = zones_cell(warning=9.0, rtls=True, gate=True, people_excluded=True, exceptions=(ExceptionSpec(),))
    cell = started(cfg)
    cell.objects["cam1"] = [trolley("trolley", 3.9, 0.0, cells="1")]
    cell.tags = [(TROLLEY_TAG, 3.9, 0.0, 0.15)]
    d = cell.step()
    assert d.state == Severity.WARN and "EXCEPTION_GRANTED" not in d.reason_names(), d.reasons
    assert any(r.reason == Reason.UNOBSERVED and r.subject == "shadow:cam1/trolley" for r in d.reasons), d.reasons
