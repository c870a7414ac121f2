"""Tests written against mutants that survived ``make mutation`` (docs/PROOFS.md, "Mutation survivors").

Each test states a requirement from DESIGN §3-5 (or the wire format) that the surviving mutant broke, and checks it
at the kernel's interface or against an independent oracle; none of them restates the line it protects.
"""
from __future__ import annotations

import json
import math
import re
from dataclasses import fields
from dataclasses import replace as _replace
from fractions import Fraction
from pathlib import Path

import pytest

import kernel.arbiter
from kernel import Arbiter, CellConfig, Reason, Severity, Verdict
from kernel import wire
from kernel.abstract import cells_inside_circle
from models.motion import body_rectangle   # the machine body the kernel builds its layers on (T2)
from kernel.tables import RULES, TRANSITIONS, Matrix, Tables, Transition, default_matrix, validate_tables
from models.geometry import Shape, distance, point_distance
from models.grid import format_mask
from tests.kernel.cells import MS, FakeCamera, design7, design7_text, person_at, started_arbiter
from tests.kernel.seed_cells import (AGV_KEY, GATE_KEY_HEX, HOG_KEY_HEX, RTLS_KEY, RTLS_KEY_HEX, hmac_source, TROLLEY_TAG, Cell, ExceptionSpec, alg1_cell, alg2_cell,
                                     blockade_cell, blockade_text, box, disc, layer_pairs_of, started, trolley,
                                     zones_cell, zones_text)
from tests.kernel.seed_cells import person as seed_person

ROOT = Path(__file__).resolve().parents[2]
CYCLE_NS = 50 * MS   # max_cycle of every test cell


def names(decision) -> set[str]:
    return decision.reason_names()


# --- E2: an internal error latches INTERLOCK, and the decision still says everything a decision says ---------------

class Broken:
    """Replaces kernel.arbiter.abstract: raises while ``on``."""

    def __init__(self, monkeypatch, message="geometry blew up"):
        self.on, self.message, self.real = True, message, kernel.arbiter.abstract
        monkeypatch.setattr(kernel.arbiter, "abstract", self)

    def __call__(self, *args, **kwargs):
        if self.on:
            raise RuntimeError(self.message)
        return self.real(*args, **kwargs)


def test_an_internal_error_decision_is_a_complete_interlock_decision(monkeypatch):
    cfg = design7()
    cam = FakeCamera(cfg=cfg)
    arb, now = started_arbiter(cfg, cam)
    assert arb.state == Severity.SAFE
    before = arb.decide(now)
    broken = Broken(monkeypatch)
    d = arb.decide(now + 10 * MS)
    assert d.state == Severity.INTERLOCK and d.demand == Severity.INTERLOCK
    assert d.energy is False and d.speed == 0.0
    assert d.counter == before.counter + 1                   # the counter counts every decide (§3 "Outputs")
    assert d.now == now + 10 * MS and d.valid_until == d.now + CYCLE_NS
    assert d.config_hash == cfg.hash
    (reason,) = d.reasons
    assert reason.reason == Reason.INTERNAL_ERROR and reason.severity == Severity.INTERLOCK
    assert reason.subject == "RuntimeError" and reason.detail == broken.message
    as_json = d.to_json()                                     # what the host and the audit log receive
    assert as_json["energy"] is False and as_json["demand"] == "INTERLOCK" and as_json["config_hash"] == cfg.hash
    assert as_json["counter"] == d.counter


def test_after_an_internal_error_the_latch_is_not_start_up_and_the_watchdog_still_runs(monkeypatch):
    """The arbiter had been reset once: INTERLOCK after an internal error awaits a reset, it is not start-up (S1);
    the last successful decide still dates the next cycle gap (W1)."""
    cfg = design7()
    cam = FakeCamera(cfg=cfg)
    arb, now = started_arbiter(cfg, cam)
    arb.submit(cam.claim(now), now)
    arb.decide(now)
    broken = Broken(monkeypatch)
    arb.decide(now + 10 * MS)
    broken.on = False
    later = now + 3 * CYCLE_NS
    arb.submit(cam.claim(later), later)
    d = arb.decide(later)
    assert d.state == Severity.INTERLOCK
    assert "AWAITING_RESET" in names(d) and "STARTUP" not in names(d)
    assert "CYCLE_GAP" in names(d)


def test_a_reset_edge_consumed_by_a_failed_decide_does_not_reset_later(monkeypatch):
    """S2: a level already TRUE when the latch occurred is refused until released; here the press arrives with
    the decide that fails, and the button is then held."""
    cfg = design7()
    cam = FakeCamera(cfg=cfg)
    arb, now = started_arbiter(cfg, cam)
    arb.submit(cam.claim(now), now)
    assert arb.decide(now).state == Severity.SAFE
    broken = Broken(monkeypatch)
    arb.set_reset_input(True, now + 10 * MS)
    assert arb.decide(now + 10 * MS).state == Severity.INTERLOCK
    broken.on = False
    for k in range(1, 4):                                     # held, decides 20 ms apart, everything fresh
        tk = now + 10 * MS + k * 20 * MS
        arb.submit(cam.claim(tk), tk)
        d = arb.decide(tk)
        assert d.state == Severity.INTERLOCK and "CYCLE_GAP" not in names(d), d.reasons


def test_an_internal_error_with_a_backwards_clock_is_stamped_with_the_now_given(monkeypatch):
    cfg = design7()
    cam = FakeCamera(cfg=cfg)
    arb, now = started_arbiter(cfg, cam)
    arb.decide(now)
    Broken(monkeypatch)
    d = arb.decide(now - 5 * MS)
    assert d.state == Severity.INTERLOCK and d.now == now - 5 * MS and d.valid_until == d.now + CYCLE_NS


@pytest.mark.parametrize("seen", [None, 0, 7 * MS])
def test_a_decide_with_a_non_integer_now_is_stamped_with_the_largest_now_seen(seen):
    """E2 / M1: now must be integer nanoseconds; the interlock decision is dated by the clock's largest value (or
    0 if no valid now was ever given)."""
    arb = Arbiter(design7())
    if seen is not None:
        arb.decide(seen)
    d = arb.decide("soon")
    assert d.state == Severity.INTERLOCK and d.energy is False
    assert d.now == (seen or 0) and d.valid_until == d.now + CYCLE_NS
    assert "CLOCK_NOT_INTEGER" in names(d)   # DESIGN §3: a now that is no int is its own typed fault


def complete_interlock(arb: Arbiter, d) -> None:
    """What every fault decision says (DESIGN §3 "Outputs"): INTERLOCK demanded and decided, no energy, speed 0,
    its one reason at INTERLOCK, the configuration's hash and its withdrawn guarantees (the auditor's lamp)."""
    assert (d.state, d.demand, d.energy, d.speed) == (Severity.INTERLOCK, Severity.INTERLOCK, False, 0.0), d
    assert d.speed.__class__ is float
    (reason,) = d.reasons
    assert reason.severity == Severity.INTERLOCK, reason
    assert d.config_hash == arb.config.hash
    assert d.withdrawn == arb.withdrawn and d.withdrawn, d.withdrawn   # design7's cam1 is crc32: one withdrawn


def faulted_by_a_non_integer_now():
    """design7 taken to SAFE, a reset pressed while SAFE (an edge nobody needs), then a decide with now = 1.5."""
    cfg = design7()
    cam = FakeCamera(cfg=cfg)
    arb, now = started_arbiter(cfg, cam)
    arb.submit(cam.claim(now), now)
    assert arb.decide(now).state == Severity.SAFE
    arb.set_reset_input(True, now + MS)
    complete_interlock(arb, arb.decide(1.5))
    arb.set_reset_input(False, now + 2 * MS)
    return cfg, cam, arb, now


def test_a_non_integer_now_gives_a_complete_interlock_decision_and_the_arbiter_recovers_with_one_reset():
    """M1, S2: a decide with a non-int now latches INTERLOCK like any clock fault. A reset pressed before the fault
    is not carried over (the next decides stay latched, awaiting a reset: the arbiter had been reset before, so it
    is not start-up), and the fault leaves no demand behind: one fresh reset edge and the hold lead back to SAFE."""
    cfg, cam, arb, t = faulted_by_a_non_integer_now()
    for _ in range(4):
        t += 20 * MS
        arb.submit(cam.claim(t), t)
        d = arb.decide(t)
        assert d.state == Severity.INTERLOCK and "AWAITING_RESET" in names(d) and "STARTUP" not in names(d), d
    arb.set_reset_input(True, t + MS)                         # one edge, past every now seen
    t += 20 * MS
    arb.submit(cam.claim(t), t)
    assert arb.decide(t).state == Severity.STOP               # accepted: the hold runs
    arb.set_reset_input(False, t + MS)
    end = t + cfg.timing.hold_ns + 100 * MS
    while t < end:
        t += 20 * MS
        arb.submit(cam.claim(t), t)
        d = arb.decide(t)
    assert d.state == Severity.SAFE, d.reasons


def test_after_a_non_integer_now_the_last_valid_decide_dates_the_next_cycle_gap():
    """W1: the decide with a bad now is no host cycle; a late first valid decide after it shows the gap from the
    last valid one, and no clock fault of its own (the fault was that one decide's)."""
    _, cam, arb, t = faulted_by_a_non_integer_now()
    t += 3 * CYCLE_NS
    arb.submit(cam.claim(t), t)
    d = arb.decide(t)
    assert "CYCLE_GAP" in names(d), d.reasons
    assert not [r for r in d.reasons if r.subject == "clock"], d.reasons


def test_an_internal_error_decision_carries_the_withdrawn_guarantees_and_200_characters_of_the_error(monkeypatch):
    """E2: the interlock after an internal error is a complete decision (withdrawn guarantees included), and its
    detail is the first 200 characters of the error, so that a log line stays bounded (DESIGN §3 "Outputs")."""
    cfg = design7()
    cam = FakeCamera(cfg=cfg)
    arb, now = started_arbiter(cfg, cam)
    arb.decide(now)
    broken = Broken(monkeypatch, message="".join(f"{k % 10}" for k in range(300)))
    d = arb.decide(now + 10 * MS)
    complete_interlock(arb, d)
    assert d.reasons[0].detail == broken.message[:200] and len(d.reasons[0].detail) == 200


@pytest.mark.parametrize("seen", [None, 7 * MS])
def test_an_internal_error_at_a_non_integer_now_is_stamped_with_the_largest_now_seen(monkeypatch, seen):
    """E2 / M1: should the clock-fault path itself fail, the interlock is still dated by the clock's largest value
    (0 if no valid now was ever given), never by the value that is no time."""
    arb = Arbiter(design7())
    if seen is not None:
        arb.decide(seen)

    def broken(self, now):
        raise RuntimeError("clock path failed")
    monkeypatch.setattr(Arbiter, "_clock_not_integer", broken)
    d = arb.decide("soon")
    complete_interlock(arb, d)
    assert d.reasons[0].reason == Reason.INTERNAL_ERROR
    assert d.now == (seen or 0) and d.valid_until == d.now + CYCLE_NS


def test_a_decisions_canonical_text_is_its_json_with_sorted_keys_no_spaces_and_ascii_only():
    """D1: replay, the audit log and the live view compare decisions by ``canonical()``; it must be the decision
    itself (parsed back it gives ``to_json()``, so two different decisions never compare equal) in one byte-stable
    spelling: keys sorted at every level, no whitespace, non-ASCII escaped."""
    cfg = design7()
    arb = Arbiter(cfg)
    d = arb.decide(0)
    text = d.canonical()
    assert json.loads(text) == d.to_json() and text != arb.decide(50 * MS).canonical()

    def sorted_everywhere(pairs):
        keys = [k for k, _ in pairs]
        assert keys == sorted(keys), keys
        return dict(pairs)
    json.loads(text, object_pairs_hook=sorted_everywhere)
    outside_strings = re.sub(r'"(?:[^"\\]|\\.)*"', '""', text)
    assert text.isascii() and not re.search(r"\s", outside_strings), outside_strings
    odd = _replace(d, reasons=(_replace(d.reasons[0], detail="caf\u00e9 \u2192 stop"),))
    assert "\\u00e9" in odd.canonical() and odd.canonical().isascii()


JSON_TYPES = {"string": str, "number": float, "boolean": bool, "integer": int, "array of objects": list,
              "array of strings": list}


def documented_fields(marker: str) -> dict[str, str]:
    """field -> JSON type, from the table after ``<!-- marker -->`` in docs/AUDIT_LOG.md (the auditor's reference)."""
    text = (ROOT / "docs" / "AUDIT_LOG.md").read_text(encoding="utf-8")
    table = text.split(f"<!-- {marker} -->", 1)[1].strip().split("\n\n", 1)[0]
    rows = [line.split("|")[1:3] for line in table.splitlines()[2:]]
    return {name.strip().strip("`"): kind.strip() for name, kind in rows}


def check_documented(obj: dict, marker: str) -> None:
    fields = documented_fields(marker)
    assert set(obj) == set(fields), (sorted(obj), sorted(fields))
    for name, kind in fields.items():
        assert type(obj[name]) is JSON_TYPES[kind], (name, obj[name], kind)


def test_every_decision_is_the_documented_json_object():
    """docs/AUDIT_LOG.md "The decision's JSON" is what an auditor and a host read: every key of a decision, of
    each reason and of each active exception is documented with its JSON type, and nothing else is there. The
    decisions: start-up, reset, SAFE, a person in the danger zone (WARN or STOP), the exempt trolley of seed 001."""
    cell = started(alg1_cell())
    cell.objects["cam1"] = [trolley("trolley", 3.9, 0.0)]      # seed 001's tagged trolley in the warning zone
    cell.tags = [(TROLLEY_TAG, 3.9, 0.0, 0.15)]
    decisions = list(cell.decisions) + [cell.step(), cell.step()]
    cell.objects["cam1"] = [seed_person("p1", 1.0, 0.5)]
    decisions += [cell.step(), Arbiter(cell.cfg).decide(0)]   # ... and a start-up INTERLOCK
    assert any(d.exceptions for d in decisions) and len({d.state for d in decisions}) >= 3
    for d in decisions:
        out = json.loads(d.canonical())
        check_documented(out, "decision-fields")
        assert out["state"] in {s.name for s in Severity} and out["demand"] in {s.name for s in Severity}
        for r in out["reasons"]:
            check_documented(r, "reason-fields")
        for e in out["exceptions"]:
            check_documented(e, "exception-fields")


# --- C2 on a mobile machine: never heard is lost, not an internal error ----------------------------------------

def test_a_machine_never_heard_is_a_lost_source_not_an_internal_error():
    cfg = blockade_cell()
    arb = Arbiter(cfg)
    cam = FakeCamera("cam1", cfg=cfg)
    arb.submit(cam.claim(0), 0)
    d = arb.decide(0)
    assert d.state == Severity.INTERLOCK
    assert any(r.reason == Reason.SOURCE_LOST and "agv" in r.subject for r in d.reasons)
    assert "INTERNAL_ERROR" not in names(d)


# --- the machine's object layer: a rectangle of the configured length along its heading --------------------------

@pytest.mark.parametrize("heading", [0.3, 1.1, 2.5, -2.0, -0.7])
def test_the_machine_body_is_its_length_along_the_heading_and_its_width_across(heading):
    """Oracle: a point is in the body iff its projections on the heading and on the normal are within half the
    length and half the width (seed 000 §2.3's object layer). Sampled inside, on a ring just outside, and corners."""
    x0, y0, length, width = 1.5, -2.0, 1.0, 0.6
    body = body_rectangle(x0, y0, heading, length, width)
    ux, uy = math.cos(heading), math.sin(heading)
    for i in range(-12, 13):
        for j in range(-12, 13):
            a, b = i / 12 * 0.7 * length, j / 12 * 0.7 * width      # along, across
            px, py = x0 + a * ux - b * uy, y0 + a * uy + b * ux
            inside = abs(a) <= length / 2 - 1e-6 and abs(b) <= width / 2 - 1e-6
            outside = abs(a) >= length / 2 + 1e-6 or abs(b) >= width / 2 + 1e-6
            d = point_distance(body, px, py)
            if inside:
                assert d == 0.0, (a, b)
            if outside:
                assert d > 0.0, (a, b)
    for sa in (1, -1):
        for sb in (1, -1):                                     # the corners are on the boundary
            px = x0 + sa * length / 2 * ux - sb * width / 2 * uy
            py = y0 + sa * length / 2 * uy + sb * width / 2 * ux
            assert point_distance(body, px, py) <= 1e-9


# --- H2: the maximum duration, then the hold *outside all zones*, with three zones -------------------------------

def test_an_expired_exception_stays_expired_while_the_tag_is_in_the_outermost_zone():
    """With an interlock, a danger and a warning zone, a trolley parked in the warning zone is inside a zone: after
    its maximum duration it gets no exception back, however long it stays there (DESIGN §3 H2)."""
    cfg = alg1_cell(interlock=1.5, exceptions=(ExceptionSpec(max_duration_ms=1000),))
    cell = started(cfg)
    x = 3.9                                                    # body 3.5 .. 4.3 m: warning zone only
    cell.objects["cam1"] = [trolley("trolley", x, 0.0)]
    cell.tags = [(TROLLEY_TAG, x, 0.0, 0.15)]
    first = cell.step()
    assert first.state == Severity.SAFE and "EXCEPTION_GRANTED" in names(first)
    trace = cell.run(3500)
    late = [d for d in trace if d.now - first.now >= 1000 * MS]
    assert late and all(d.state == Severity.WARN and "EXCEPTION_GRANTED" not in names(d) for d in late)


# --- C1: every rejection carries the check's reason code and names the offending field ----------------------------

def names_field(detail: str, path: str) -> bool:
    return re.search(r"(?<![\w.])" + re.escape(path) + r"(?![\w])", detail) is not None


def machine_claim(seq: int, t: int, **body):
    base = {"position": [0.0, 0.0], "heading_rad": 0.0, "velocity": [0.0, 0.0], "yaw_rate_rps": 0.0}
    base.update(body)
    for k in [k for k, v in base.items() if v is None]:
        del base[k]
    return wire.seal(wire.envelope("machine_state", "agv", 0, seq, t, base), "hmac", AGV_KEY)


@pytest.mark.parametrize("body,reason,path", [
    ({"extra": 1}, Reason.SCHEMA, "body.extra"),
    ({"position": None}, Reason.SCHEMA, "body.position"),
    ({"velocity": None}, Reason.SCHEMA, "body.velocity"),
    ({"yaw_rate_rps": None}, Reason.SCHEMA, "body.yaw_rate_rps"),
    ({"position": [0.0, 99.0]}, Reason.BOUNDS, "body.position[1]"),
    ({"position": [0.0]}, Reason.BOUNDS, "body.position"),
    ({"heading_rad": "north"}, Reason.SCHEMA, "body.heading_rad"),
    ({"heading_rad": 1e6}, Reason.BOUNDS, "body.heading_rad"),
    ({"velocity": [99.0, 0.0]}, Reason.BOUNDS, "body.velocity[0]"),
    ({"velocity": [7.5, 7.5]}, Reason.BOUNDS, "body.velocity"),
    ({"velocity": [0.0, 1.0]}, Reason.BOUNDS, "body.velocity"),      # sideways: not holonomic
    ({"yaw_rate_rps": 1.5}, Reason.BOUNDS, "body.yaw_rate_rps"),     # max_yaw_rate_rps = 1.0
    ({"yaw_rate_rps": -1.5}, Reason.BOUNDS, "body.yaw_rate_rps"),
])
def test_a_bad_machine_state_is_rejected_with_its_reason_naming_the_field(body, reason, path):
    arb = Arbiter(blockade_cell())
    v = arb.submit(machine_claim(1, 0, **body), 0)
    assert not v.accepted and v.reason == reason, v
    assert names_field(v.detail, path), v.detail


@pytest.mark.parametrize("heading", [-math.pi, -2.0, -0.5, 0.0, 1.57, math.pi, 2 * math.pi, -2 * math.pi])
def test_every_heading_of_one_turn_either_way_is_accepted(heading):
    arb = Arbiter(blockade_cell())
    v = arb.submit(machine_claim(1, 0, heading_rad=heading), 0)
    assert v.accepted, v


# --- H1: "within the human stop-layer distance" includes the distance itself; unobserved patches far away ---------

def test_a_possible_person_at_exactly_the_stop_layer_distance_walks_beside_the_trolley():
    cell = started(alg1_cell())
    reach = cell.arb.geometry.person_stop_m                      # K x ΣT
    x0 = 4.3 + reach                                             # the trolley's far side is x = 4.3
    blob = box("blob", x0, -0.3, x0 + 0.4, 0.3)                  # outside every zone (> 4.5 m from the robot)
    assert distance(Shape.rectangle(3.5, -0.3, 4.3, 0.3), Shape.rectangle(x0, -0.3, x0 + 0.4, 0.3)) == reach
    cell.objects["cam1"] = [trolley("trolley", 3.9, 0.0), blob]
    cell.tags = [(TROLLEY_TAG, 3.9, 0.0, 0.15)]
    d = cell.step()
    assert d.state == Severity.WARN and "EXCEPTION_GRANTED" not in names(d), d.reasons


def test_an_unobserved_patch_in_a_farther_zone_and_far_away_does_not_cancel_the_exception():
    """H1 cancels an exception for a possible person in the same or a nearer zone or alongside; an unobserved patch
    on the far side of the robot, in the warning zone, is neither for a trolley in the danger zone. The patch itself
    demands WARN (V1); the trolley must not add a STOP."""
    cfg = alg1_cell(exceptions=(ExceptionSpec(zones=("danger", "warning"), allow_danger=True),))
    cell = started(cfg)
    patch = cell.mask(Shape.circle(-3.9, 0.0, 0.2))
    cell.coverage["cam1"] = cfg.grid.full_mask & ~patch
    cell.objects["cam1"] = [trolley("trolley", 2.5, 0.0)]        # body 2.1 .. 2.9 m: the danger zone
    cell.tags = [(TROLLEY_TAG, 2.5, 0.0, 0.15)]
    d = cell.step()
    assert "UNOBSERVED" in names(d)
    assert d.state == Severity.WARN and "EXCEPTION_GRANTED" in names(d), d.reasons


# --- H3: a fresh person detector must cover the object, its centre cell included -----------------------------------

def detector_cell(uncovered_cell_at, obj_at):
    cfg = alg2_cell()
    cell = started(cfg)
    x, y = obj_at
    centre = cfg.grid.cell_index(*uncovered_cell_at)
    cell.coverage["hog"] = cfg.grid.full_mask & ~(1 << centre)
    cell.objects["cam1"] = [disc("cart", x, y, 0.1)]             # smaller than a grid cell: no cell wholly inside
    cell.tags = [(TROLLEY_TAG, x, y, 0.15)]
    return cell


@pytest.mark.parametrize("at,zone_state", [((3.875, 0.125), Severity.WARN),     # in the warning zone
                                           ((-5.875, -5.875), Severity.SAFE)])   # the floor's first cell
def test_no_exception_where_the_detector_misses_the_objects_own_cell(at, zone_state):
    cell = detector_cell(at, at)
    d = cell.step()
    assert d.state == zone_state and "EXCEPTION_GRANTED" not in names(d), d.reasons
    assert "EXCEPTION_CANCELLED_NO_DETECTOR" in names(d)


@pytest.mark.parametrize("missed", [(-5.875, 5.875), (-5.875, -5.875)])   # far corners, the first cell too
def test_the_detector_covering_the_objects_own_cell_is_enough_for_a_small_object(missed):
    at = (3.875, 0.125)
    cell = detector_cell(missed, at)                              # the detector misses a far corner only
    d = cell.step()
    assert d.state == Severity.SAFE and "EXCEPTION_GRANTED" in names(d), d.reasons


def test_an_object_centred_on_the_floors_edge_is_judged_without_an_internal_error():
    """A footprint point may lie on the floor's boundary (WIRE_FORMAT: inside the floor area); its centre is then
    in no grid cell, so no detector covers it (never exempt), and the decision is a normal one (E2)."""
    cfg = alg2_cell()
    cell = started(cfg)
    cell.objects["cam1"] = [disc("cart", 6.0, 0.0, 0.1)]
    cell.tags = [(TROLLEY_TAG, 6.0, 0.0, 0.15)]
    d = cell.step()
    assert d.state == Severity.SAFE and "INTERNAL_ERROR" not in names(d), d.reasons
    assert "EXCEPTION_GRANTED" not in names(d)


# --- T2: the cells attributed to an object reach the machine's layers with the object's (class) margins ----------

# AGV at the origin heading +x at the SAFE speed: its warning layer ends 5.1 m ahead (tests/kernel/seed_cells.py).
# One attributed cell, x 5.5 .. 5.75, y 0 .. 0.25: 0.4 m beyond the warning layer, 2.7 m beyond the stop layer,
# 5.0 m beyond the object layer. People / unknown: stop 0.8, warning 1.8; "vehicle" adds 2.0: stop 2.8, warning 3.8.
# Grid over-approximation is at most one cell diagonal (0.36 m): a pair at a gap of margin + 0.36 or more is absent.
@pytest.mark.parametrize("cls,must,absent", [
    ("unknown", {("warning", "stop"), ("warning", "warning")},
     {("warning", "object"), ("stop", "stop"), ("stop", "warning"), ("object", "warning")}),
    ("vehicle", {("warning", "stop"), ("warning", "warning"), ("stop", "stop"), ("stop", "warning")},
     {("warning", "object"), ("stop", "object"), ("object", "warning")}),
])
def test_attributed_cells_meet_the_machine_layers_with_the_class_margins(cls, must, absent):
    cfg = blockade_cell()
    cell = started(cfg)
    index = cfg.grid.cell_index(5.6, 0.1)
    cell.objects["cam1"] = [disc("far", -8.0, -8.0, 0.1, cls=cls, cells=format_mask(1 << index))]
    d = cell.step()
    pairs = layer_pairs_of(d)
    assert must <= pairs and not (absent & pairs), (pairs, d.reasons)
    assert d.state == Severity.STOP


# --- H2: tag matching radius = dispersion + camera error at the tag's range + max speed x age ---------------------

def far_camera_cell():
    """Algorithm 1's cell with the camera at (-3, -4) and a range-dependent error of 0.1 m per metre."""
    text = zones_text(rtls=True, gate=True, people_excluded=True, exceptions=(ExceptionSpec(),))
    text = text.replace('id = "cam1"\nrole = "depth"\nintegrity = "crc32"\norigin = [0.0, 0.0]\n',
                        'id = "cam1"\nrole = "depth"\nintegrity = "crc32"\norigin = [-3.0, -4.0]\n'
                        'position_error_m = 0.05\nposition_error_per_m = 0.1\n')
    assert "[-3.0, -4.0]" in text
    return CellConfig.from_toml(text)


@pytest.mark.parametrize("inside", [True, False])
def test_a_tag_matches_its_trolley_iff_within_the_radius_the_design_states(inside):
    cfg = far_camera_cell()
    cell = started(cfg)
    cell.silent = {"rtls"}
    age_s, dispersion, speed = 0.1, 0.15, cfg.tag_max_speed_mps
    cell.objects["cam1"] = [trolley("trolley", 3.9, 0.0)]          # body y -0.3 .. 0.3
    # the tag above the trolley at y = 0.3 + gap: its distance to the body is the gap
    gap = 1.0
    for _ in range(30):                                             # fixed point: the radius depends on the range
        rng = math.hypot(3.9 - (-3.0), 0.3 + gap - (-4.0))
        radius = dispersion + 0.05 + 0.1 * rng + speed * age_s
        gap = radius + (-0.02 if inside else 0.02)
    cell.step()                                                     # the last tag reading (50 ms old) still fresh
    cell.now += 50 * MS
    cell.send_all()                                                 # the camera samples now; the tag 100 ms ago
    # 1 ns younger than age_s: the last accepted reading was sampled exactly age_s ago, and a source's sampling
    # times strictly increase (C3); 1 ns moves the radius by far less than the 0.02 m margin.
    tag_claim = wire.seal(wire.tags_claim("rtls", 0, 999, cell.now - round(age_s * 1e9) + 1,
                                          [(TROLLEY_TAG, 3.9, 0.3 + gap, dispersion)]), "hmac", RTLS_KEY)
    assert cell.arb.submit(tag_claim, cell.now).accepted
    d = cell.arb.decide(cell.now)
    assert ("EXCEPTION_GRANTED" in names(d)) == inside, (gap, d.reasons)
    assert d.state == (Severity.SAFE if inside else Severity.WARN)


# --- the table validator: a bad table refuses to start, and says which entry is wrong (E2, T1, S1, S2) ------------

S_, W_, P_, I_ = Severity.SAFE, Severity.WARN, Severity.STOP, Severity.INTERLOCK


def problems_of(**changes) -> str:
    """validate_tables' message for the kernel's own tables with ``changes``; '' when they are accepted."""
    default = default_matrix("blockade")
    tables = _replace(Tables(default), **changes)
    try:
        validate_tables(tables, default)
    except ValueError as exc:
        return str(exc)
    return ""


def rows_with(index: int, row: Transition | None):
    rows = list(TRANSITIONS)
    if row is None:
        del rows[index]
    else:
        rows[index] = row
    return tuple(rows)


def test_the_kernels_own_tables_are_valid():
    assert problems_of() == ""


def test_an_unknown_guard_is_refused_by_name():
    i = TRANSITIONS.index(Transition(P_, "restart_and_reset", "demand", "S3"))
    msg = problems_of(transitions=rows_with(i, Transition(P_, "hold_done", "demand", "S2")))
    assert "STOP: unknown guard 'hold_done'" in msg


def test_a_bad_target_is_refused_by_name():
    i = TRANSITIONS.index(Transition(W_, "demand_stop", P_, "E1"))
    msg = problems_of(transitions=rows_with(i, Transition(W_, "demand_stop", "stop", "E1")))
    assert "WARN: bad target 'stop'" in msg


@pytest.mark.parametrize("state", list(Severity))
def test_every_state_must_end_in_otherwise(state):
    i = TRANSITIONS.index(next(t for t in TRANSITIONS if t.source == state and t.guard == "otherwise"))
    msg = problems_of(transitions=rows_with(i, None))
    assert f"{state.name}: the last row must be 'otherwise'" in msg
    others = [s for s in Severity if s != state]
    assert not any(f"{s.name}: the last row" in msg for s in others), msg


def test_a_state_without_rows_is_refused():
    rows = tuple(t for t in TRANSITIONS if t.source != W_)
    rows = tuple(_replace(t, target=S_) if t.target == "demand" else t for t in rows)
    msg = problems_of(transitions=rows)
    assert "WARN: the last row must be 'otherwise'" in msg and "WARN is unreachable" in msg


def test_the_refusal_says_what_it_is_and_lists_every_problem_once_in_order():
    """E2: a table the kernel refuses names itself ("invalid decision tables") and then every problem found, in
    the validator's order, separated by '; ', so that an integrator sees all of them at once."""
    i = TRANSITIONS.index(Transition(P_, "restart_and_reset", "demand", "S3"))
    j = TRANSITIONS.index(Transition(W_, "demand_stop", P_, "E1"))
    rows = list(rows_with(i, Transition(P_, "hold_done", "demand", "S2")))
    rows[j] = Transition(W_, "demand_stop", "stop", "E1")
    msg = problems_of(transitions=tuple(rows))
    assert msg == "invalid decision tables: STOP: unknown guard 'hold_done'; WARN: bad target 'stop'", msg


def test_an_unreachable_state_is_refused():
    """WARN keeps its rows but nothing leads to it: every 'follow the demand' target elsewhere is SAFE."""
    rows = tuple(_replace(t, target=S_) if t.target == "demand" and t.source != W_ else t for t in TRANSITIONS)
    msg = problems_of(transitions=rows)
    assert "WARN is unreachable from the start state" in msg
    assert "SAFE is unreachable" not in msg and "STOP is unreachable" not in msg


def test_a_matrix_less_strict_than_table_1_is_refused_by_cell():
    rows = ((P_, P_, P_), (P_, P_, P_), (P_, W_, W_))           # stop x warning would slow instead of stop
    msg = problems_of(matrix=Matrix(("object", "stop", "warning"), ("object", "stop", "warning"), rows))
    assert "[warning][stop] = WARN is less strict than the profile's STOP" in msg


@pytest.mark.parametrize("rows,where,kind", [
    (((P_, P_, P_), (P_, P_, P_), (P_, P_, P_)), None, None),                    # stricter everywhere: fine
    (((P_, P_, P_), (P_, P_, I_), (P_, P_, W_)), "[stop][warning]", "inner layer above it"),
    (((P_, P_, P_), (P_, P_, P_), (P_, I_, W_)), "[warning][stop]", "inner layer above it"),
])
def test_a_matrix_must_be_monotone_across_machine_layers(rows, where, kind):
    msg = problems_of(matrix=Matrix(("object", "stop", "warning"), ("object", "stop", "warning"), rows))
    if where is None:
        assert msg == ""
    else:
        assert f"{where} is more severe than the {kind}" in msg, msg


def test_a_matrix_must_be_monotone_across_object_layers():
    rows = ((P_, P_, I_), (P_, P_, I_), (P_, P_, I_))
    msg = problems_of(matrix=Matrix(("object", "stop", "warning"), ("object", "stop", "warning"), rows))
    assert "[object][warning] is more severe than the inner object layer beside it" in msg


@pytest.mark.parametrize("rows", [((P_, P_, P_), (P_, P_, P_)),
                                  ((P_, P_, P_), (P_, P_, P_), (P_, P_)),
                                  ((P_, P_, P_), (P_, P_, P_), (P_, P_, W_, W_))])
def test_a_matrix_of_the_wrong_shape_is_refused(rows):
    msg = problems_of(matrix=Matrix(("object", "stop", "warning"), ("object", "stop", "warning"), rows))
    assert "matrix must be 3 x 3" in msg


def test_each_rule_exactly_once_and_never_below_its_floor():
    assert "rule 'cycle_gap' must appear exactly once" in problems_of(rules=tuple(r for r in RULES
                                                                                  if r.condition != "cycle_gap"))
    assert "rule 'overspeed' must appear exactly once" in problems_of(rules=RULES + (RULES[4],))
    lowered = tuple(_replace(r, severity=W_) if r.condition == "source_stale" else r for r in RULES)
    assert "rule 'source_stale' demands WARN, less than STOP" in problems_of(rules=lowered)
    raised = tuple(_replace(r, severity=P_) if r.condition == "count_error" else r for r in RULES)
    assert problems_of(rules=raised) == ""                       # F2: configurable up to STOP


# --- the audit log's verdict record names every field of the verdict ------------------------------------------------

def test_a_verdicts_json_names_each_of_its_fields():
    arb = Arbiter(blockade_cell())
    for claim in (machine_claim(1, 0), machine_claim(1, 0), {"not": "a claim"}):
        v = arb.submit(claim, 0)
        as_json = v.to_json()
        assert set(as_json) == {f.name for f in fields(Verdict)}
        assert as_json == {"accepted": v.accepted, "reason": v.reason.name, "detail": v.detail, "source": v.source,
                           "seq": v.seq, "gap": v.gap}


# --- people counts: each rejection with its reason, naming the field -------------------------------------------------

def count_claim(body: dict, seq: int = 1):
    return wire.seal(wire.envelope("people_count", "gate", 0, seq, 0, body), "hmac", bytes.fromhex(GATE_KEY_HEX))


@pytest.mark.parametrize("body,reason,path", [
    ({}, Reason.SCHEMA, "body.count"),
    ({"count": 0, "extra": 1}, Reason.SCHEMA, "body.extra"),
    ({"count": -1}, Reason.BOUNDS, "body.count"),
    ({"count": 1.0}, Reason.SCHEMA, "body.count"),
    ({"count": 0, "rezero": "yes"}, Reason.SCHEMA, "body.rezero"),
])
def test_a_bad_people_count_is_rejected_with_its_reason_naming_the_field(body, reason, path):
    arb = Arbiter(zones_cell(gate=True))
    v = arb.submit(count_claim(body), 0)
    assert not v.accepted and v.reason == reason, v
    assert names_field(v.detail, path), v.detail


# --- exceptions in the blockade profile: the exempt object's zone is the innermost machine layer it meets ----------

def blockade_exception_cell(zones=("warning",), allow_danger=False) -> CellConfig:
    """Seed 000's AGV cell with an RTLS, a person detector and an exception for tag T-17."""
    text = blockade_text()
    text += hmac_source("rtls", "rtls", RTLS_KEY_HEX)
    text += hmac_source("hog", "person_detector", HOG_KEY_HEX)
    text += ExceptionSpec(zones=tuple(zones), allow_danger=allow_danger).toml()
    return CellConfig.from_toml(text)


def tagged_cart(cell, x: float, cls: str = "unknown"):
    cell.objects["cam1"] = [trolley("trolley", x, 0.0, cls=cls)]
    cell.tags = [(TROLLEY_TAG, x, 0.0, 0.15)]


# AGV at the origin heading +x (layers end 0.5, 2.8 and 5.1 m ahead). A trolley whose near side is 6.1 m ahead is
# 1.0 m beyond the warning layer: an unclassified object (stop 0.8, warning 1.8) meets only the warning layer; a
# "vehicle" (stop 2.8, warning 3.8) also meets the stop layer (3.3 m away).
def test_a_trolley_exempt_in_the_warning_layer_of_the_agv():
    cell = started(blockade_exception_cell())
    tagged_cart(cell, 6.5)
    d = cell.step()
    assert d.state == Severity.SAFE and "EXCEPTION_GRANTED" in names(d), d.reasons


def test_a_vehicle_labelled_trolley_reaches_the_stop_layer_with_its_margins_and_is_not_exempt_there():
    cell = started(blockade_exception_cell())
    tagged_cart(cell, 6.5, cls="vehicle")
    d = cell.step()
    assert d.state == Severity.STOP and "EXCEPTION_GRANTED" not in names(d), d.reasons


def test_a_trolley_exempt_in_the_stop_layer_where_the_exception_allows_it():
    cell = started(blockade_exception_cell(zones=("stop", "warning"), allow_danger=True))
    tagged_cart(cell, 4.0)                                    # near side 3.6 m: 0.8 m beyond the stop layer
    d = cell.step()
    assert d.state == Severity.SAFE and "EXCEPTION_GRANTED" in names(d), d.reasons


def test_a_tag_read_before_the_agv_is_heard_is_no_internal_error():
    cfg = blockade_exception_cell()
    cell = Cell(cfg, silent={"agv"})
    cell.tags = [(TROLLEY_TAG, 3.0, 0.0, 0.15)]
    cell.send_all()
    d = cell.arb.decide(cell.now)
    assert d.state == Severity.INTERLOCK and "INTERNAL_ERROR" not in names(d), d.reasons
    assert "SOURCE_LOST" in names(d)


# --- H3: a fresh person detector's coverage, where two detectors each see part of the floor -----------------------

def two_detector_cell() -> CellConfig:
    text = zones_text(rtls=True, person_detector=True, exceptions=(ExceptionSpec(),))
    text += hmac_source("hog2", "person_detector", HOG_KEY_HEX)
    return CellConfig.from_toml(text)


@pytest.mark.parametrize("order", ["hog first", "hog2 first"])
def test_where_two_fresh_person_detectors_together_cover_the_trolley_it_is_exempt(order):
    cfg = two_detector_cell()
    cell = started(cfg)
    left = cell.mask(Shape.rectangle(-6.0, -6.0, 3.9, 6.0))      # x up to the trolley's centre line
    right = cfg.grid.full_mask & ~left
    cell.coverage["hog"], cell.coverage["hog2"] = (left, right) if order == "hog first" else (right, left)
    tagged = trolley("trolley", 3.9, 0.0)
    cell.objects["cam1"] = [tagged]
    cell.tags = [(TROLLEY_TAG, 3.9, 0.0, 0.15)]
    d = cell.step()
    assert d.state == Severity.SAFE and "EXCEPTION_GRANTED" in names(d), d.reasons


# --- C1 for objects, tags and meta: the check's reason code, and the offending field named in the detail ---------

def objects_cfg() -> CellConfig:
    """DESIGN §7's cell (cam1, crc32) with an RTLS reader (hmac, C4)."""
    return CellConfig.from_toml(design7_text() + hmac_source("rtls", "rtls", RTLS_KEY_HEX))


def good_object() -> dict:
    return {"id": "blob-3", "footprint": [[1.2, 0.4], [1.6, 0.4], [1.6, 0.9]], "radius": 0.05,
            "velocity": [0.0, -0.6], "class": "unknown", "human_evidence": False, "cells": "0"}


def objects_raw(cfg, body_change=None, obj_change=None, meta=None, seq=1):
    obj = good_object()
    if obj_change:
        obj_change(obj)
    body = {"coverage": format_mask(cfg.grid.full_mask), "objects": [obj]}
    if body_change:
        body_change(body)
    claim = wire.envelope("objects", "cam1", 0, seq, 0, body)
    if meta is not None:
        claim["meta"] = meta
    return wire.seal(claim, "crc32")


def tags_raw(tags, seq=1):
    return wire.seal(wire.envelope("tags", "rtls", 0, seq, 0, {"tags": tags}), "hmac", RTLS_KEY)


def setter(key, value):
    def change(d):
        if value is _DROP:
            del d[key]
        else:
            d[key] = value
    return change


_DROP = object()
TAG = {"tag": "T-17", "position": [3.1, 2.0], "dispersion": 0.15}

BAD_OBJECTS = [
    (dict(body_change=setter("extra", 1)), Reason.SCHEMA, "body.extra"),
    (dict(body_change=setter("coverage", _DROP)), Reason.SCHEMA, "body.coverage"),
    (dict(body_change=setter("objects", _DROP)), Reason.SCHEMA, "body.objects"),
    (dict(body_change=setter("coverage", "xyz")), Reason.BOUNDS, "body.coverage"),
    (dict(body_change=setter("coverage", 7)), Reason.SCHEMA, "body.coverage"),
    (dict(body_change=setter("objects", {})), Reason.SCHEMA, "body.objects"),
    (dict(obj_change=setter("id", "")), Reason.BOUNDS, "body.objects[0].id"),
    (dict(obj_change=setter("id", 3)), Reason.SCHEMA, "body.objects[0].id"),
    (dict(obj_change=setter("footprint", [])), Reason.BOUNDS, "body.objects[0].footprint"),
    (dict(obj_change=setter("footprint", [[1.0, 99.0]])), Reason.BOUNDS, "body.objects[0].footprint[0][1]"),
    (dict(obj_change=setter("footprint", [[99.0, 1.0]])), Reason.BOUNDS, "body.objects[0].footprint[0][0]"),
    (dict(obj_change=setter("radius", -0.1)), Reason.BOUNDS, "body.objects[0].radius"),
    (dict(obj_change=setter("radius", 5.5)), Reason.BOUNDS, "body.objects[0].radius"),
    (dict(obj_change=setter("velocity", [0.0])), Reason.BOUNDS, "body.objects[0].velocity"),
    (dict(obj_change=setter("velocity", [11.0, 0.0])), Reason.BOUNDS, "body.objects[0].velocity[0]"),
    (dict(obj_change=setter("velocity", [0.0, -11.0])), Reason.BOUNDS, "body.objects[0].velocity[1]"),
    (dict(obj_change=setter("velocity", [8.0, 8.0])), Reason.BOUNDS, "body.objects[0].velocity"),
    (dict(obj_change=setter("class", "robot")), Reason.SCHEMA, "body.objects[0].class"),
    (dict(obj_change=setter("human_evidence", 1)), Reason.SCHEMA, "body.objects[0].human_evidence"),
    (dict(obj_change=setter("cells", "zz")), Reason.BOUNDS, "body.objects[0].cells"),
    (dict(meta={"adapter": ""}), Reason.BOUNDS, "meta.adapter"),
    (dict(meta={"frame": -1}), Reason.BOUNDS, "meta.frame"),
    (dict(meta={"processing_ns": -1}), Reason.BOUNDS, "meta.processing_ns"),
    (dict(meta={"processing_ns": 3_600 * 10**9 + 1}), Reason.BOUNDS, "meta.processing_ns"),
    (dict(meta={"other": 1}), Reason.SCHEMA, "meta.other"),
    (dict(meta=[1]), Reason.SCHEMA, "meta"),
]


@pytest.mark.parametrize("change,reason,path", BAD_OBJECTS, ids=[c[2] + ":" + c[1].name for c in BAD_OBJECTS])
def test_a_bad_objects_claim_is_rejected_with_its_reason_naming_the_field(change, reason, path):
    cfg = objects_cfg()
    v = Arbiter(cfg).submit(objects_raw(cfg, **change), 0)
    assert not v.accepted and v.reason == reason, v
    assert names_field(v.detail, path), v.detail


def test_the_documented_objects_example_and_meta_are_accepted():
    cfg = objects_cfg()
    meta = {"processing_ns": 3_600 * 10**9, "adapter": "a" * 64, "frame": 0}
    v = Arbiter(cfg).submit(objects_raw(cfg, meta=meta), 0)
    assert v.accepted, v


BAD_TAGS = [
    ([dict(TAG, extra=1)], Reason.SCHEMA, "body.tags[0].extra"),
    ([{"tag": "T-17", "position": [3.1, 2.0]}], Reason.SCHEMA, "body.tags[0].dispersion"),
    ([dict(TAG, position=[3.1])], Reason.BOUNDS, "body.tags[0].position"),
    ([dict(TAG, position=[99.0, 2.0])], Reason.BOUNDS, "body.tags[0].position[0]"),
    ([dict(TAG, dispersion=0.0)], Reason.BOUNDS, "body.tags[0].dispersion"),
    ([dict(TAG, dispersion=10.5)], Reason.BOUNDS, "body.tags[0].dispersion"),
    ([dict(TAG, tag="")], Reason.BOUNDS, "body.tags[0].tag"),
    ([TAG, dict(TAG, position=[0.0, 0.0])], Reason.SCHEMA, "body.tags"),
    ({"T-17": 1}, Reason.SCHEMA, "body.tags"),
]


@pytest.mark.parametrize("tags,reason,path", BAD_TAGS, ids=[c[2] + ":" + c[1].name for c in BAD_TAGS])
def test_a_bad_tags_claim_is_rejected_with_its_reason_naming_the_field(tags, reason, path):
    v = Arbiter(objects_cfg()).submit(tags_raw(tags), 0)
    assert not v.accepted and v.reason == reason, v
    assert names_field(v.detail, path), v.detail


@pytest.mark.parametrize("dispersion", [1e-6, 0.15, 10.0])
def test_tag_dispersions_inside_the_bounds_are_accepted(dispersion):
    assert Arbiter(objects_cfg()).submit(tags_raw([dict(TAG, dispersion=dispersion)]), 0).accepted


def test_an_extra_body_field_of_a_tags_claim_is_refused():
    raw = wire.seal(wire.envelope("tags", "rtls", 0, 1, 0, {"tags": [TAG], "x": 1}), "hmac", RTLS_KEY)
    v = Arbiter(objects_cfg()).submit(raw, 0)
    assert v.reason == Reason.SCHEMA and names_field(v.detail, "body.x"), v


# --- the exempt vehicle's shadow allowance: exactly the grid cells wholly inside the disc --------------------------

def cells_inside_disc_oracle(grid, cx, cy, r) -> int:
    """Brute force in exact rational arithmetic: a square is inside a (closed) disc iff its four corners are."""
    F = Fraction
    cx, cy, r = F(cx), F(cy), F(r)
    mask = 0
    for index in range(grid.ncols * grid.nrows):
        x0, y0, x1, y1 = (F(v) for v in grid.cell_bounds(index))
        if all((x - cx) ** 2 + (y - cy) ** 2 <= r * r for x in (x0, x1) for y in (y0, y1)):
            mask |= 1 << index
    return mask


@pytest.mark.parametrize("cx,cy,r", [
    (0.0, 0.0, 1.25),          # 3-4-5 scaled by 0.25: chord ends and corners exactly on the circle
    (0.5, -0.25, 1.25),
    (0.0, 0.0, 3.25),          # 5-12-13 scaled by 0.25
    (-5.0, 5.0, 2.5),          # clipped by the floor's edge
    (1.1, 0.37, 0.9),
    (3.9, 0.0, 1.3),
    (0.13, -2.71, 0.3),
])
def test_cells_inside_circle_are_exactly_the_cells_wholly_inside(cx, cy, r):
    grid = zones_cell().grid
    assert cells_inside_circle(grid, cx, cy, r) == cells_inside_disc_oracle(grid, cx, cy, r)


# --- A1: each reason names what it is about (DESIGN §3 "Outputs": the objects, zones, sources and rules) ---------

def reasons_named(decision, reason: str):
    return [r for r in decision.reasons if r.reason.name == reason]


def test_an_exception_granted_names_the_object_and_its_tag():
    cell = started(alg1_cell())
    cell.objects["cam1"] = [trolley("trolley", 3.9, 0.0)]
    cell.tags = [(TROLLEY_TAG, 3.9, 0.0, 0.15)]
    (r,) = reasons_named(cell.step(), "EXCEPTION_GRANTED")
    assert r.subject == "cam1/trolley" and TROLLEY_TAG in r.detail and r.severity == Severity.SAFE


def test_a_cancelled_exception_and_the_overlap_name_the_object_its_tag_and_the_zone():
    cell = started(alg1_cell())
    cell.objects["cam1"] = [trolley("trolley", 3.9, 0.0), box("blob", 3.8, 1.0, 4.0, 1.2)]   # blob beside it
    cell.tags = [(TROLLEY_TAG, 3.9, 0.0, 0.15)]
    d = cell.step()
    (cancel,) = reasons_named(d, "EXCEPTION_CANCELLED_PERSON_NEAR")
    assert cancel.subject == "cam1/trolley" and TROLLEY_TAG in cancel.detail and cancel.severity == Severity.WARN
    overlaps = {r.subject: r for r in reasons_named(d, "OVERLAP")}
    assert set(overlaps) == {"cam1/trolley", "cam1/blob"}
    assert all("warning" in r.detail and r.severity == Severity.WARN for r in overlaps.values())


def test_source_reasons_name_the_sources():
    cfg = zones_cell(cam2=True)
    cell = started(cfg)
    cell.silent = {"cam2"}
    d = None
    for _ in range(5):                                          # 250 ms of silence: stale (TTL 200 ms)
        d = cell.step()
    (stale,) = reasons_named(d, "SOURCE_STALE")
    assert stale.subject == "cam2" and stale.severity == Severity.STOP
    for _ in range(17):                                         # 1100 ms: lost (loss timeout 1000 ms)
        d = cell.step()
    (lost,) = reasons_named(d, "SOURCE_LOST")
    assert lost.subject == "cam2" and lost.severity == Severity.INTERLOCK


def test_a_people_count_error_names_the_count():
    cell = started(zones_cell(gate=True))
    cell.count = 2
    d = cell.step()
    (r,) = reasons_named(d, "PEOPLE_COUNT_ERROR")
    assert "2" in r.subject.split() and r.severity == Severity.WARN


# --- S2: a refused reset says why ----------------------------------------------------------------------------------

def refused(decision):
    (r,) = reasons_named(decision, "RESET_REFUSED")
    assert r.subject == "reset" and r.severity == Severity.INTERLOCK
    return r.detail


def test_a_reset_refused_after_a_clock_fault_says_it_is_the_clock():
    cfg = design7()
    cam = FakeCamera(cfg=cfg)
    arb, now = started_arbiter(cfg, cam)
    arb.decide(now)
    assert arb.decide(now - 30 * MS).state == Severity.INTERLOCK       # M1: now went backwards
    arb.submit(cam.claim(now), now)
    arb.set_reset_input(True, now)                                      # at the largest now seen: not past it
    detail = refused(arb.decide(now))
    assert re.search(r"(?<![\w])clock fault(?![\w])", detail), detail
    assert "STOP" not in detail


def test_a_reset_refused_while_the_demand_is_stop_names_the_state():
    cfg = design7()
    cam = FakeCamera(cfg=cfg)
    arb = Arbiter(cfg)
    arb.submit(cam.claim(0, [person_at(1.0)]), 0)                       # a person 1 m from the robot: STOP
    arb.decide(0)
    arb.set_reset_input(True, 10 * MS)
    arb.submit(cam.claim(10 * MS, [person_at(1.0)]), 10 * MS)
    detail = refused(arb.decide(10 * MS))
    assert re.search(r"(?<![\w])STOP(?![\w])", detail) and "clock" not in detail, detail


# --- T3 in the zones profile: a merge with the robot counts as the innermost layer x body -------------------------

def test_a_detection_merged_with_the_robot_counts_as_an_overlap_of_the_innermost_zone():
    """The masked working volume (1.0 m) reaches past a small interlock zone (0.8 m): a blob that touches the
    robot's area and extends beyond it is a merge (seed 000 §2.4), and a merge is an overlap of the innermost layer
    with the object whatever zone its body is in: INTERLOCK here, not the danger zone's STOP."""
    cfg = zones_cell(interlock=0.8, mask=1.0, danger=4.2, warning=5.0)
    cell = started(cfg)
    cell.objects["cam1"] = [box("arm+blob", 0.95, -0.2, 1.5, 0.2)]
    d = cell.step()
    assert "MERGED_DETECTION" in names(d)
    assert d.state == Severity.INTERLOCK and d.demand == Severity.INTERLOCK, d.reasons


def test_a_possible_person_farther_out_listed_first_does_not_stop_the_next_trolley_being_exempt():
    """H1: only persons in the same or a nearer zone, or alongside, cancel; a blob outside every zone, far from the
    trolley and reported before it, does not (and the decision does not depend on the order of the list)."""
    for order in (0, 1):
        cell = started(alg1_cell())
        objs = [box("blob", -5.6, -0.2, -5.2, 0.2), trolley("trolley", 3.9, 0.0)]
        cell.objects["cam1"] = objs if order == 0 else objs[::-1]
        cell.tags = [(TROLLEY_TAG, 3.9, 0.0, 0.15)]
        d = cell.step()
        assert d.state == Severity.SAFE and "EXCEPTION_GRANTED" in names(d), (order, d.reasons)


def test_a_reason_for_several_stale_or_lost_sources_names_each_of_them():
    cell = started(zones_cell(cam2=True, gate=True))
    cell.silent = {"cam2", "gate"}
    d = None
    for _ in range(5):
        d = cell.step()
    (stale,) = reasons_named(d, "SOURCE_STALE")
    assert set(stale.subject.split(",")) == {"cam2", "gate"}
    for _ in range(17):
        d = cell.step()
    (lost,) = reasons_named(d, "SOURCE_LOST")
    assert set(lost.subject.split(",")) == {"cam2", "gate"}


def test_a_matrix_must_be_monotone_between_the_two_innermost_object_layers():
    rows = ((P_, I_, I_), (P_, I_, I_), (P_, I_, I_))            # object x stop worse than object x object
    msg = problems_of(matrix=Matrix(("object", "stop", "warning"), ("object", "stop", "warning"), rows))
    assert "[object][stop] is more severe than the inner object layer beside it" in msg, msg


def test_a_latch_right_after_the_first_reset_is_not_start_up():
    """S1: only the INTERLOCK the arbiter starts in is 'start-up'. Reset accepted (STOP), then at once a clock
    fault latches INTERLOCK again: that latch awaits a reset, on every decide."""
    cfg = design7()
    cam = FakeCamera(cfg=cfg)
    arb = Arbiter(cfg)
    arb.submit(cam.claim(0), 0)
    assert "STARTUP" in names(arb.decide(0))
    arb.set_reset_input(True, 20 * MS)
    arb.submit(cam.claim(20 * MS), 20 * MS)
    assert arb.decide(20 * MS).state == Severity.STOP
    assert arb.decide(10 * MS).state == Severity.INTERLOCK          # M1: now went backwards
    for t in (30, 40, 50):
        arb.submit(cam.claim(t * MS), t * MS)
        d = arb.decide(t * MS)
        assert d.state == Severity.INTERLOCK and "AWAITING_RESET" in names(d) and "STARTUP" not in names(d), t


def test_one_trolleys_cancelled_exception_does_not_cancel_anothers():
    """H1 is judged per exempt object: a blob beside trolley A (outside every zone) cancels A's exception, not
    B's, which is far from it; whichever is listed first."""
    specs = (ExceptionSpec(), ExceptionSpec(tag="T-18"))
    for order in (0, 1):
        cell = started(alg1_cell(exceptions=specs))
        objs = [trolley("A", 3.9, 0.0), trolley("B", 0.0, 3.9)]
        cell.objects["cam1"] = (objs if order == 0 else objs[::-1]) + [box("blob", 4.55, -0.2, 4.95, 0.2)]
        cell.tags = [(TROLLEY_TAG, 3.9, 0.0, 0.15), ("T-18", 0.0, 3.9, 0.15)]
        d = cell.step()
        granted = {r.subject for r in reasons_named(d, "EXCEPTION_GRANTED")}
        cancelled = {r.subject for r in reasons_named(d, "EXCEPTION_CANCELLED_PERSON_NEAR")}
        assert granted == {"cam1/B"} and cancelled == {"cam1/A"}, (order, d.reasons)
        assert d.state == Severity.WARN


# --- the state machine's own reasons ------------------------------------------------------------------------------

def test_start_up_reset_hold_and_clear_each_give_their_reasons_and_only_those():
    cfg = design7()
    cam = FakeCamera(cfg=cfg)
    arb = Arbiter(cfg)
    trace = []
    arb.submit(cam.claim(0), 0)
    trace.append(arb.decide(0))                                        # start-up
    arb.set_reset_input(True, 20 * MS)
    arb.submit(cam.claim(20 * MS), 20 * MS)
    trace.append(arb.decide(20 * MS))                                  # reset accepted: STOP, the hold runs
    arb.set_reset_input(False, 40 * MS)
    t = 40
    while t <= 20 + 1000 + 100:
        arb.submit(cam.claim(t * MS), t * MS)
        trace.append(arb.decide(t * MS))
        t += 20
    startup, reset, *rest = trace
    assert names(startup) == {"STARTUP"} and startup.state == Severity.INTERLOCK
    assert names(reset) == {"RESET_ACCEPTED", "HOLD_RUNNING"} and reset.state == Severity.STOP
    holding = [d for d in rest if d.state == Severity.STOP]
    clear = [d for d in rest if d.state == Severity.SAFE]
    assert holding and clear
    assert all(names(d) == {"HOLD_RUNNING"} for d in holding)
    assert all(names(d) == {"CLEAR"} for d in clear)
    for d in trace:                                                     # every reason names its subject
        assert all(isinstance(r.subject, str) and r.subject for r in d.reasons), d.reasons
    arb.set_reset_input(True, t * MS)                                   # a press while SAFE is not a refusal
    arb.submit(cam.claim(t * MS), t * MS)
    d = arb.decide(t * MS)
    assert d.state == Severity.SAFE and names(d) == {"CLEAR"}, d.reasons


def test_reasons_are_listed_most_severe_first():
    """D1 and the audit log: a decision lists its reasons most severe first, then by stable name, whatever order
    the rules raised them in (`ReasonCode.sort_key`)."""
    from kernel.severity import Reason, ReasonCode, Severity
    reasons = list(Reason)[:3]
    raised = [ReasonCode(Severity.WARN, reasons[0], "a"), ReasonCode(Severity.INTERLOCK, reasons[1], "b"),
              ReasonCode(Severity.STOP, reasons[2], "c"), ReasonCode(Severity.STOP, reasons[2], "a")]
    ordered = sorted(raised, key=ReasonCode.sort_key)
    assert [r.severity for r in ordered] == [Severity.INTERLOCK, Severity.STOP, Severity.STOP, Severity.WARN]
    assert [r.subject for r in ordered[1:3]] == ["a", "c"]          # equal severity and reason: by subject
