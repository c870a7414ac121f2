"""Two claim fields (docs/WIRE_FORMAT.md): an object's ``visible`` surface (H4) and a mobile machine's velocity
vector and yaw rate (issue 11 item 10), each validated against the claim's own geometry and the configured
kinematics, each refusal naming the field (C1).
"""
from __future__ import annotations

import math

import pytest

from kernel import CellConfig, Reason
from kernel import wire
from kernel.claims import Claim
from kernel.validate import NONHOLONOMIC_ANGLE_TOL_RAD, check_claim
from models.geometry import Shape
from tests.kernel.cells import design7
from tests.kernel.seed_cells import AGV_KEY, blockade_cell, blockade_text

SQUARE = [(1.0, 1.0), (1.6, 1.0), (1.6, 1.6), (1.0, 1.6)]


def _object_claim(**entry_kw) -> dict:
    entry = wire.object_entry("o1", SQUARE, **entry_kw)
    return wire.seal(wire.objects_claim("cam1", 0, 1, 0, "0", [entry]), "crc32")


def _check(claim, cfg=None):
    return check_claim(claim, 0, cfg or design7(), None)


# --- visible (H4) -------------------------------------------------------------------------------------------------
def test_an_object_without_visible_has_none():
    (obj,) = _check(_object_claim()).body.objects
    assert obj.visible is None


def test_the_visible_part_is_kept_as_its_own_shape():
    front = [(1.0, 1.0), (1.6, 1.0), (1.6, 1.2), (1.0, 1.2)]    # the face towards a camera at y < 1
    (obj,) = _check(_object_claim(visible=front)).body.objects
    assert obj.visible == Shape.hull(front)
    assert obj.body == Shape.hull(SQUARE)


def test_a_visible_part_equal_to_the_footprint_is_accepted():
    assert isinstance(_check(_object_claim(visible=SQUARE)), Claim)


def test_a_visible_part_within_the_radius_of_the_footprint_is_accepted():
    """The footprint is hull + radius: a visible point 0.05 m outside the hull lies within a 0.1 m radius."""
    assert isinstance(_check(_object_claim(radius=0.1, visible=[(0.95, 1.3)])), Claim)


@pytest.mark.parametrize("visible,detail", [
    ([(1.0, 1.0), (1.7, 1.0)], "body.objects[0].visible must lie within the footprint"),
    ([(0.99, 1.3)], "body.objects[0].visible must lie within the footprint"),
    ([], "body.objects[0].visible has 0 entries, allowed 1..64"),
    ([(1.0, 1.0)] * 65, "body.objects[0].visible has 65 entries, allowed 1..64"),
    ([(1.0, 99.0)], "body.objects[0].visible[0][1] = 99.0 outside -6.0..6.0"),      # design7 floor: +-6 m
])
def test_a_visible_part_beyond_the_footprint_or_out_of_bounds_is_refused(visible, detail):
    v = _check(_object_claim(visible=visible))
    assert (v.reason, v.detail) == (Reason.BOUNDS, detail), v


@pytest.mark.parametrize("value,detail", [
    ("front", "body.objects[0].visible must be a list"),
    ([[1.0, float("nan")]], None),                      # no canonical JSON: cannot be sealed, so built unsealed
    ([[1.0, True]], "body.objects[0].visible[0][1] must be a number"),
])
def test_a_visible_part_that_is_not_a_list_of_points_is_refused(value, detail):
    if detail is None:
        with pytest.raises(ValueError):
            _object_claim(visible=value)
        return
    entry = wire.object_entry("o1", SQUARE)
    entry["visible"] = value
    v = _check(wire.seal(wire.objects_claim("cam1", 0, 1, 0, "0", [entry]), "crc32"))
    assert (v.reason, v.detail) == (Reason.SCHEMA, detail), v


# --- machine_state velocity and yaw rate ------------------------------------------------------------------------
HOLONOMIC = blockade_text().replace("warning_time_ms = 2000", "warning_time_ms = 2000\nholonomic = true")


def _machine(heading, velocity, yaw=0.0):
    return wire.seal(wire.machine_state_claim("agv", 0, 1, 0, 0.0, 0.0, heading, velocity, yaw), "hmac", AGV_KEY)


def _at_angle(heading, offset, speed):
    return (speed * math.cos(heading + offset), speed * math.sin(heading + offset))


def test_the_report_keeps_the_velocity_the_yaw_rate_and_the_speed():
    claim = _check(_machine(0.3, (0.6, 0.8), 0.25), CellConfig.from_toml(HOLONOMIC))
    assert (claim.body.velocity, claim.body.yaw_rate_rps, claim.body.heading_rad) == ((0.6, 0.8), 0.25, 0.3)
    assert claim.body.speed_mps == pytest.approx(1.0, abs=1e-12)       # |(0.6, 0.8)| = 1


@pytest.mark.parametrize("offset", [0.0, math.pi, 0.04, -0.04, math.pi + 0.04, math.pi - 0.04])
def test_a_non_holonomic_machine_may_drive_along_its_heading_either_way(offset):
    assert isinstance(_check(_machine(1.0, _at_angle(1.0, offset, 0.8)), blockade_cell()), Claim)


@pytest.mark.parametrize("offset", [0.06, -0.06, math.pi / 2, -math.pi / 2, math.pi + 0.06, 3.0])
def test_a_non_holonomic_machine_driving_sideways_is_refused(offset):
    assert 0.05 == NONHOLONOMIC_ANGLE_TOL_RAD      # the tolerance WIRE_FORMAT.md states
    v = _check(_machine(1.0, _at_angle(1.0, offset, 0.8)), blockade_cell())
    assert v.reason == Reason.BOUNDS and v.detail.startswith("body.velocity points "), v


def test_below_the_standstill_tolerance_the_direction_is_not_judged():
    """blockade cell: standstill_tolerance_mps defaults to 0.02 m/s; the direction of 0.015 m/s sideways is noise."""
    assert isinstance(_check(_machine(0.0, (0.0, 0.015)), blockade_cell()), Claim)
    assert _check(_machine(0.0, (0.0, 0.025)), blockade_cell()).reason == Reason.BOUNDS


@pytest.mark.parametrize("offset", [math.pi / 2, -math.pi / 2, 2.0])
def test_a_holonomic_machine_may_drive_sideways(offset):
    assert isinstance(_check(_machine(1.0, _at_angle(1.0, offset, 0.8)), CellConfig.from_toml(HOLONOMIC)), Claim)


@pytest.mark.parametrize("yaw,accepted", [(1.0, True), (-1.0, True), (1.001, False), (-1.001, False)])
def test_the_yaw_rate_is_bounded_by_the_configured_machine(yaw, accepted):
    """blockade cell: max_yaw_rate_rps defaults to 1.0 (kernel/config.py)."""
    v = _check(_machine(0.0, (0.0, 0.0), yaw), blockade_cell())
    assert isinstance(v, Claim) is accepted, v
    if not accepted:
        assert v.reason == Reason.BOUNDS and v.detail.startswith("body.yaw_rate_rps = "), v


def test_the_old_speed_field_is_refused_and_the_new_ones_are_required():
    claim = wire.machine_state_claim("agv", 0, 1, 0, 0.0, 0.0, 0.0, (0.0, 0.0))
    claim["body"]["speed_mps"] = 0.0
    v = _check(wire.seal(claim, "hmac", AGV_KEY), blockade_cell())
    assert (v.reason, v.detail) == (Reason.SCHEMA, "unknown field body.speed_mps"), v
    for field in ("velocity", "yaw_rate_rps"):
        claim = wire.machine_state_claim("agv", 0, 1, 0, 0.0, 0.0, 0.0, (0.0, 0.0))
        del claim["body"][field]
        v = _check(wire.seal(claim, "hmac", AGV_KEY), blockade_cell())
        assert (v.reason, v.detail) == (Reason.SCHEMA, f"missing field body.{field}"), v
