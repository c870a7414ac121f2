"""Seed 000 §2.4 (Fig. 7-8): the AGV and the dummy detected as a single object (T3).

"Sometimes, the AGV and the dummy together are detected as a single object instead of two separate objects ...
the dependent area is judged as overlap pattern of collision according to Table 1, and a command for stop is sent
to the AGV." DESIGN §3: a detection inside the machine's own object area plus tolerance is the machine itself; one
that extends beyond it is a merge and counts as object-area overlap.

The AGV of ``seed_cells``: body 1.0 m x 0.6 m centred on its reported position, self tolerance 0.1 m; it drives
towards -x (heading pi) to a dummy standing at x = -4.
"""
import math

from kernel import Severity
from tests.kernel.seed_cells import MS, STRAIGHT, blockade_cell, box, disc, layer_pairs_of, started

DUMMY_X = -4.0


def agv_blob(x: float, grow: float = 0.0, ident: str = "blob-agv"):
    """What the camera reports for the AGV at x: its body, grown by ``grow`` on every side."""
    return box(ident, x - 0.5 - grow, -0.3 - grow, x + 0.5 + grow, 0.3 + grow)


def test_own_detection_alone_is_not_a_stop():
    """The AGV's own blob, within the tolerance around its body, is the AGV: SAFE at full speed. (A box grown by g
    has its corners g*sqrt(2) from the body: 0.07*1.414 = 0.099 <= 0.1.)"""
    cell = started(blockade_cell(), agv=(0.0, 0.0, math.pi, 0.0))
    for grow in (0.0, 0.05, 0.07):
        cell.objects["cam1"] = [agv_blob(0.0, grow)]
        decision = cell.step()
        assert decision.state == Severity.SAFE, (grow, decision.reasons)
        assert decision.speed == 1.0


def test_objects_listed_after_the_machines_own_detection_are_still_judged():
    """Dropping the AGV's own blob must not drop the rest of the claim: a dummy listed after it, 2.6 m ahead
    (heading pi: -x), meets the AGV's stop layer (reach 2.8 + 0.1) and stops it."""
    cell = started(blockade_cell(), agv=(0.0, 0.0, math.pi, 0.0))
    cell.objects["cam1"] = [agv_blob(0.0), disc("blob-dummy", -2.6, 0.0, 0.1)]
    decision = cell.step()
    assert decision.state == Severity.STOP, decision.reasons
    assert ("stop", "object") in layer_pairs_of(decision)


def test_own_detection_beyond_the_tolerance_is_a_merge():
    """0.15 m larger than the body on every side is more than the 0.1 m tolerance: something else is there."""
    cell = started(blockade_cell(), agv=(0.0, 0.0, math.pi, 0.0))
    cell.objects["cam1"] = [agv_blob(0.0, 0.15)]
    decision = cell.step()
    assert decision.state == Severity.STOP
    assert "MERGED_DETECTION" in decision.reason_names()
    assert ("object", "object") in layer_pairs_of(decision, "MERGED_DETECTION")


def test_agv_and_dummy_detected_as_one_object_stops_the_agv():
    """The Fig. 8 run as a story: the AGV drives at 0.5 m/s towards the dummy, the camera sees both separately,
    then - close to the dummy - as one blob. The merge stops the AGV; the stop holds while the blob lasts."""
    cfg = blockade_cell(safe=0.5, warn=0.25)            # permitted 0.5 m/s while SAFE
    cell = started(cfg, agv=(6.0, 0.0, math.pi, 0.5))
    dummy = disc("blob-dummy", DUMMY_X, 0.0, 0.25)
    # Far apart: at 0.5 m/s the braking distance is 0.5*1.0 + 0.25/(2*0.5) = 0.75, so the AGV's warning layer reaches
    # 0.5 + 0.3 + 0.75 + 0.3 + 0.5*2 = 2.85 ahead; the dummy's warning layer 0.25 + 0.8 + 1.0 = 2.05 around it:
    # they meet only closer than 4.9 m.
    cell.objects["cam1"] = [agv_blob(6.0), dummy]
    assert cell.step().state == Severity.SAFE
    # The AGV has driven on; 5.0 m apart it still runs. Now the camera merges both into one blob from x = -4.25 to
    # the AGV's rear: far beyond the AGV's own area.
    cell.agv = (1.0, 0.0, math.pi, 0.5)
    cell.objects["cam1"] = [box("blob-1", DUMMY_X - 0.25, -0.3, 1.5, 0.3)]
    decision = cell.step()
    assert decision.state == Severity.STOP, decision.reasons
    assert "MERGED_DETECTION" in decision.reason_names()
    cell.agv = (1.0, 0.0, math.pi, 0.0)                 # the AGV obeys and stands
    assert all(d.state == Severity.STOP for d in cell.run(2000))


def test_merge_stops_even_where_the_parts_alone_would_not():
    """The two separate blobs 5.0 m apart give SAFE; the same scene seen as one blob gives STOP (T3)."""
    cfg = blockade_cell(safe=0.5, warn=0.25, max_yaw_rate_rps=STRAIGHT)   # seed 000's straight layers
    apart = started(cfg, agv=(1.0, 0.0, math.pi, 0.5))
    apart.objects["cam1"] = [agv_blob(1.0), disc("blob-dummy", DUMMY_X, 0.0, 0.25)]
    assert apart.step().state == Severity.SAFE
    merged = started(cfg, agv=(1.0, 0.0, math.pi, 0.5))
    merged.objects["cam1"] = [box("blob-1", DUMMY_X - 0.25, -0.3, 1.5, 0.3)]
    assert merged.step().state == Severity.STOP


def test_after_the_merge_the_agv_restarts_only_after_the_hold_with_new_evidence():
    cfg = blockade_cell(safe=0.5, warn=0.25)
    cell = started(cfg, agv=(1.0, 0.0, math.pi, 0.0))
    cell.objects["cam1"] = [box("blob-1", DUMMY_X - 0.25, -0.3, 1.5, 0.3)]
    assert cell.step().state == Severity.STOP
    cleared_at = cell.now + 50 * MS
    cell.objects["cam1"] = [agv_blob(1.0)]            # the camera separates them again, the dummy has gone
    states = [(cell.step().state, cell.now) for _ in range(30)]
    assert all(s == Severity.STOP for s, t in states if t - cleared_at < cfg.timing.hold_ns)
    assert states[-1][0] == Severity.SAFE
