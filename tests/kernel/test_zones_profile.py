"""Seed 001 §4, Algorithm 1 lines 15-26, on the zones profile (DESIGN §3 "Blockade spaces", T1, T3, V1).

The seed's rule on the nearest contour point min_dist: ``min_dist <= danger_zone_size`` -> speed 0;
``warning_zone_size >= min_dist > danger_zone_size`` -> speed 10; otherwise 20 (of the robot's maximum). Zones
are closed sets: an object exactly on a boundary is inside. The cell: danger 3.2 m, warning 4.5 m around the robot
at the origin.
"""
import math

import pytest

from kernel import Severity
from tests.kernel.seed_cells import MS, box, started, zones_cell

DANGER, WARNING = 3.2, 4.5


def alg1_speed_percent(min_dist: float) -> int:
    """Seed 001 Algorithm 1, lines 19-25, written out."""
    if min_dist <= DANGER:
        return 0
    if WARNING >= min_dist > DANGER:
        return 10
    return 20


def blob_at(min_dist: float, angle: float = 0.0, ident: str = "p1", cls: str = "human"):
    """A 0.4 m square whose nearest point to the robot is exactly min_dist away, in direction ``angle``."""
    ux, uy = math.cos(angle), math.sin(angle)
    vx, vy = -uy, ux
    near = [(min_dist * ux + s * 0.2 * vx, min_dist * uy + s * 0.2 * vy) for s in (-1, 1)]
    far = [(x + 0.4 * ux, y + 0.4 * uy) for x, y in near]
    # The nearest point of the square is the midpoint of its near edge, min_dist from the origin.
    return {"id": ident, "footprint": [list(p) for p in near + far], "class": cls, "radius": 0.0,
            "velocity": [0.0, 0.0], "human_evidence": False}


BOUNDARY_CASES = [
    # (min_dist, expected state): just inside / on / just outside each radius
    (3.19, Severity.STOP), (3.2, Severity.STOP), (3.21, Severity.WARN),
    (4.49, Severity.WARN), (4.5, Severity.WARN), (4.51, Severity.SAFE),
    (1.0, Severity.STOP), (5.5, Severity.SAFE),
]


@pytest.mark.parametrize("speeds", [(1.0, 0.5), (0.2, 0.1)], ids=["safe1-warn0.5", "seed-20-10"])
@pytest.mark.parametrize("min_dist,state", BOUNDARY_CASES)
def test_zone_boundaries_are_closed(min_dist, state, speeds):
    safe, warn = speeds
    cell = started(zones_cell(safe=safe, warn=warn))
    cell.objects["cam1"] = [blob_at(min_dist)]
    decision = cell.step()
    assert decision.state == state, (min_dist, decision.reasons)
    expected_speed = {Severity.SAFE: safe, Severity.WARN: warn, Severity.STOP: 0.0}[state]
    assert decision.speed == expected_speed
    if speeds == (0.2, 0.1):   # the seed's 20 / 10 / 0 % of the maximum speed, from the seed's own rule
        assert decision.speed == alg1_speed_percent(min_dist) / 100


@pytest.mark.parametrize("angle", [0.3, 1.9, 3.5, 5.0])
def test_boundaries_in_every_direction(angle):
    for min_dist, state in [(3.2, Severity.STOP), (3.25, Severity.WARN), (4.5, Severity.WARN), (4.55, Severity.SAFE)]:
        cell = started(zones_cell())
        cell.objects["cam1"] = [blob_at(min_dist, angle)]
        assert cell.step().state == state, (angle, min_dist)


def test_nearest_of_several_objects_decides():
    """Algorithm 1 line 18: the minimum distance over the remaining contours."""
    cell = started(zones_cell())
    cell.objects["cam1"] = [blob_at(5.0, 0.0, "a"), blob_at(4.0, 2.0, "b"), blob_at(5.2, 4.0, "c")]
    assert cell.step().state == Severity.WARN
    cell.objects["cam1"].append(blob_at(3.0, 1.0, "d"))
    assert cell.step().state == Severity.STOP


def test_person_walks_in_and_out_story():
    """A person walks straight at the robot at 1 m/s and back out: SAFE -> WARN at 4.5 m -> STOP at 3.2 m; once
    out of the danger zone the STOP holds for the hold time after the clearance, then WARN (still in the warning
    zone), then SAFE once beyond 4.5 m."""
    cfg = zones_cell()
    cell = started(cfg)
    trace = []
    for step in range(60):                        # 5.5 m -> 2.55 m in 50 ms steps of 0.05 m
        d = 5.5 - 0.05 * step
        cell.objects["cam1"] = [blob_at(d)]
        trace.append((round(d, 3), cell.step().state))
    for d, state in trace:
        if d > WARNING:
            assert state == Severity.SAFE, d
        elif d > DANGER and state != Severity.WARN:
            pytest.fail(f"at {d} m expected WARN, got {state}")
        elif d <= DANGER:
            assert state == Severity.STOP, d
    out_at = None
    for step in range(60):                        # walking back out from 2.55 m to 5.55 m at 1 m/s
        d = 2.55 + 0.05 * (step + 1)
        cell.objects["cam1"] = [blob_at(d)]
        decision = cell.step()
        if d > DANGER and out_at is None:
            out_at = cell.now
        if out_at is not None and cell.now - out_at < cfg.timing.hold_ns:
            assert decision.state == Severity.STOP, d          # restart only after the hold
        if d > WARNING and cell.now - out_at >= cfg.timing.hold_ns + 100 * MS:
            assert decision.state == Severity.SAFE, d
    assert decision.state == Severity.SAFE


# --- the interlock zone -----------------------------------------------------------------------------------------

def test_interlock_zone_latches():
    cfg = zones_cell(interlock=1.5)
    cell = started(cfg)
    cell.objects["cam1"] = [blob_at(1.51)]
    assert cell.step().state == Severity.STOP                 # danger zone, just outside the interlock zone
    cell.objects["cam1"] = [blob_at(1.5)]                     # on the interlock boundary: inside
    decision = cell.step()
    assert decision.state == Severity.INTERLOCK and "OVERLAP" in decision.reason_names()
    cell.objects["cam1"] = []                                 # the person leaves: still latched
    assert all(d.state == Severity.INTERLOCK for d in cell.run(3000))
    cell.arb.set_reset_input(True, cell.now + 10 * MS)        # the operator's reset: STOP, then the hold
    after = cell.step()
    assert after.state == Severity.STOP and "RESET_ACCEPTED" in after.reason_names()
    cell.arb.set_reset_input(False, cell.now + 10 * MS)
    assert cell.run(cfg.timing.hold_ns // MS + 100)[-1].state == Severity.SAFE


# --- the masked envelope (the robot's own working volume) and merges (T3) ----------------------------------------
# Mask: a 1.0 m circle around the robot, self tolerance 0.1 m. ISO 13855 S = 2.962 m around the mask needs a danger
# zone of at least 1.0 + 2.962 = 3.962 m: danger 4.2 m, warning 5.5 m.

def masked_cell():
    return zones_cell(danger=4.2, warning=5.5, mask=1.0)


def cells_wholly_inside_circle(grid, r: float) -> int:
    """Oracle: cells whose four corners are within r of the origin (a disc is convex)."""
    inside = 0
    for i in range(grid.ncells):
        x0, y0, x1, y1 = grid.cell_bounds(i)
        if all(math.hypot(x, y) <= r for x in (x0, x1) for y in (y0, y1)):
            inside |= 1 << i
    return inside


def test_robot_moving_inside_its_envelope_is_ignored():
    cell = started(masked_cell())
    for x in (-0.6, 0.0, 0.5):                      # the arm's blob moves about inside the 1.0 m envelope
        cell.objects["cam1"] = [box("arm", x - 0.3, -0.3, x + 0.3, 0.3)]
        decision = cell.step()
        assert decision.state == Severity.SAFE, (x, decision.reasons)


def test_detection_extending_beyond_the_envelope_is_a_merge():
    """Seed 000 §2.4 / T3: the arm's blob reaching out of its envelope means something is merged with it."""
    cell = started(masked_cell())
    cell.objects["cam1"] = [box("arm", 0.4, -0.3, 1.5, 0.3)]
    decision = cell.step()
    assert decision.state == Severity.STOP
    assert "MERGED_DETECTION" in decision.reason_names()


def test_intrusion_next_to_the_envelope_is_seen_in_the_zones():
    cell = started(masked_cell())
    cell.objects["cam1"] = [blob_at(1.3)]           # 0.2 m beyond the envelope + tolerance: a separate object
    decision = cell.step()
    assert decision.state == Severity.STOP and "OVERLAP" in decision.reason_names()


def test_envelope_cells_need_not_be_observed_but_cells_around_it_must():
    cfg = masked_cell()
    inside = cells_wholly_inside_circle(cfg.grid, 1.0)
    assert inside
    cell = started(cfg)
    cell.coverage["cam1"] = cfg.grid.full_mask & ~inside   # the robot hides the floor of its own envelope
    assert cell.step().state == Severity.SAFE
    # a cell straddling the envelope's edge, half of it in the danger zone, is not observed either
    edge = cfg.grid.cell_index(1.05, 0.1)
    assert not (inside >> edge) & 1
    cell.coverage["cam1"] &= ~(1 << edge)
    decision = cell.step()
    assert decision.state == Severity.STOP and "UNOBSERVED" in decision.reason_names()
