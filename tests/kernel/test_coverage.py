"""V1 (seed 000 §4.1, DESIGN §3 "Coverage"): a watched grid cell that no fresh source observes is occupied by an
unknown object; an exempt trolley's shadow is attributed to it only within envelope + shadow allowance.

Seed 001 cell (danger 3.2 m, warning 4.5 m, grid 0.25 m); the camera at the robot reports its coverage honestly:
NaN regions, occlusions and the field of view are left out.
"""
import pytest

from kernel import Severity
from models.geometry import Shape
from tests.kernel.seed_cells import MS, TROLLEY_TAG, ExceptionSpec, alg2_cell, box, disc, started, trolley, zones_cell


def test_clear_claim_with_full_coverage_is_safe():
    cell = started(zones_cell())
    decisions = cell.run(500)
    assert all(d.state == Severity.SAFE and d.speed == 1.0 for d in decisions)
    assert decisions[-1].reason_names() == {"CLEAR"}


def test_nan_region_story():
    """The camera's depth map develops a NaN patch (a reflective surface), first in the warning zone, then reaching
    into the danger zone; the patch is occupied by an unknown object until the camera observes it again, and the
    restart waits for the hold."""
    cfg = zones_cell()
    cell = started(cfg)
    full = cfg.grid.full_mask
    warning_patch = cell.mask(Shape.rectangle(3.6, 1.0, 4.2, 1.6))        # 3.77 .. 4.5 m from the robot
    danger_patch = cell.mask(Shape.rectangle(2.0, -0.5, 2.6, 0.5))        # about 2-2.7 m: danger zone
    cell.coverage["cam1"] = full & ~warning_patch
    warn = cell.step()
    assert warn.state == Severity.WARN and "UNOBSERVED" in warn.reason_names()
    cell.coverage["cam1"] = full & ~warning_patch & ~danger_patch
    stop = cell.step()
    assert stop.state == Severity.STOP and "UNOBSERVED" in stop.reason_names()
    cell.coverage["cam1"] = full                                          # observed again, and empty
    restored = cell.now + 50 * MS
    after = cell.run(1500)
    for d in after:
        if d.now - restored < cfg.timing.hold_ns:
            assert d.state == Severity.STOP
    assert after[-1].state == Severity.SAFE


def test_unobserved_beyond_the_outermost_zone_is_not_watched():
    cfg = zones_cell()
    cell = started(cfg)
    corner = cell.mask(Shape.rectangle(5.0, 5.0, 6.0, 6.0))              # > 7 m from the robot
    cell.coverage["cam1"] = cfg.grid.full_mask & ~corner
    assert cell.step().state == Severity.SAFE


def test_occluded_cells_behind_an_object_are_unknown():
    """A column in the warning zone, seen by a camera in the cell's corner, hides the floor between it and the
    robot: the hidden floor lies in the danger zone, so the decision is STOP although the column is in warning."""
    cfg = zones_cell()
    column = disc("column", 3.0, 3.0, 0.2)                                # 4.0 m from the robot to its edge
    cell = started(cfg)
    cell.objects["cam1"] = [column]
    only_column = cell.step()
    assert only_column.state == Severity.WARN and "UNOBSERVED" not in only_column.reason_names()
    cell_shadow = cell.mask(Shape.capsule(2.6, 2.6, 1.6, 1.6, 0.2))       # towards the robot, 2.3 .. 3.7 m
    shadow = cell_shadow & ~cell.mask(Shape.circle(3.0, 3.0, 0.2))
    cell.coverage["cam1"] = cfg.grid.full_mask & ~shadow
    occluded = cell.step()
    assert occluded.state == Severity.STOP and "UNOBSERVED" in occluded.reason_names()


# --- an exempt trolley's shadow ------------------------------------------------------------------------------------
# Warning zone widened to 5.5 m so that a shadow beyond the allowance still lies in it. The trolley (0.8 x 0.6 m) is
# centred at (3.9, 0): its near side at 3.5 m, inside the warning zone (3.2 .. 5.5 m). Its envelope is 0.8 m and
# the shadow allowance 0.2 m: cells within 1.0 m of (3.9, 0) - up to x = 4.9 - may be attributed to it.

SHADOW_SPEC = ExceptionSpec(shadow_allowance_m=0.2)


def shadow_cell(**kw):
    return alg2_cell(warning=5.5, exceptions=(SHADOW_SPEC,), **kw)


def trolley_with_shadow(cell, shadow_to: float):
    body = cell.mask(Shape.rectangle(3.5, -0.3, 4.3, 0.3))
    shadow = cell.mask(Shape.rectangle(4.3, -0.3, shadow_to, 0.3))        # behind it, seen from the robot
    return trolley("trolley", 3.9, 0.0, cells=format(body | shadow, "x")), shadow


def exempt_scene(cell, shadow_to: float):
    obj, shadow = trolley_with_shadow(cell, shadow_to)
    cell.objects["cam1"] = [obj]
    cell.tags = [(TROLLEY_TAG, 3.9, 0.0, 0.1)]
    return shadow


def test_shadow_within_the_allowance_is_attributed_to_the_trolley():
    cell = started(shadow_cell())
    exempt_scene(cell, 4.45)                   # cells up to x = 4.5, y = +-0.5: within sqrt(0.6^2 + 0.5^2) = 0.78 m
    decision = cell.step()
    assert decision.state == Severity.SAFE, decision.reasons
    assert "EXCEPTION_GRANTED" in decision.reason_names()


def test_shadow_cell_partly_beyond_the_allowance_stays_unknown():
    """DESIGN §3: only the cells occluded within envelope + allowance are attributed; "the shadow beyond stays
    unknown". A shadow reaching x = 4.95 at |y| <= 0.2 occupies the cells [4.75, 5.0] x [-0.25, 0.25], whose far
    corners (5.0, +-0.25) are sqrt(1.1^2 + 0.25^2) = 1.13 m from the trolley's centre, beyond the 1.0 m bound:
    that floor is not in the bounded blind region, so it is unknown, in the trolley's own zone: no exception."""
    cell = started(shadow_cell())
    body = cell.mask(Shape.rectangle(3.5, -0.3, 4.3, 0.3))
    shadow = cell.mask(Shape.rectangle(4.3, -0.2, 4.95, 0.2))
    far_cell = cell.cfg.grid.cell_index(4.9, 0.1)
    x0, y0, x1, y1 = cell.cfg.grid.cell_bounds(far_cell)
    assert (shadow >> far_cell) & 1 and ((x1 - 3.9) ** 2 + y1 ** 2) ** 0.5 > 1.0
    cell.objects["cam1"] = [trolley("trolley", 3.9, 0.0, cells=format(body | shadow, "x"))]
    cell.tags = [(TROLLEY_TAG, 3.9, 0.0, 0.1)]
    decision = cell.step()
    assert "EXCEPTION_GRANTED" not in decision.reason_names(), decision.reasons
    assert decision.state == Severity.WARN


def test_shadow_beyond_the_allowance_is_unknown_and_cancels_the_exception():
    cell = started(shadow_cell())
    exempt_scene(cell, 5.45)                   # cells up to x = 5.5: 1.6 m from the trolley's centre
    decision = cell.step()
    assert decision.state == Severity.WARN, decision.reasons
    assert "UNOBSERVED" in decision.reason_names()
    assert "EXCEPTION_GRANTED" not in decision.reason_names()


def test_second_camera_covering_the_shadow_removes_the_need_for_the_allowance():
    cfg = shadow_cell(cam2=True)
    cell = started(cfg)
    shadow = exempt_scene(cell, 5.45)
    cell.coverage["cam2"] = shadow             # the second camera sees the floor behind the trolley: empty
    decision = cell.step()
    assert decision.state == Severity.SAFE, decision.reasons
    assert "EXCEPTION_GRANTED" in decision.reason_names()


def test_second_camera_seeing_someone_in_the_shadow_cancels():
    cfg = shadow_cell(cam2=True)
    cell = started(cfg)
    shadow = exempt_scene(cell, 5.45)
    cell.coverage["cam2"] = shadow
    cell.objects["cam2"] = [disc("hidden", 5.2, 0.0, 0.2)]
    decision = cell.step()
    assert decision.state == Severity.WARN
    assert "EXCEPTION_GRANTED" not in decision.reason_names()


def test_without_exception_the_shadow_counts_as_the_object():
    """No tag reading: the trolley is an ordinary object and every cell attributed to it is occupied by it."""
    cfg = zones_cell(warning=5.5)
    cell = started(cfg)
    body = cell.mask(Shape.rectangle(3.5, -0.3, 4.3, 0.3))
    cell.objects["cam1"] = [box("crate", 3.5, -0.3, 4.3, 0.3, cells=format(body, "x"))]
    assert cell.step().state == Severity.WARN
