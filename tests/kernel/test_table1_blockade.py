"""Seed 000 §2.3 Table 1 with real geometry (DESIGN §3 "Blockade spaces", T1, T2).

Table 1 (machine layer x object layer): every overlap is Stop except warning x warning, which is Slow/Warning; no
overlap is safe. The AGV cell of ``seed_cells`` (AGV at the origin heading +x; speed v = 1.0 m/s while SAFE):

    machine layer reach      ahead (+x)   behind (-x)
      object                   0.5          0.5
      stop                     2.8          0.8
      warning                  5.1          1.1

An object is a disc of radius 0.1 centred on the x axis at distance d; its layers reach, from its centre,

    object layer                 unknown 0.1      vehicle 0.1
    stop   = + K x T             unknown 0.9      vehicle 0.9 + 2.0 = 2.9
    warning = + 1.0              unknown 1.9      vehicle 3.9

Machine layer m and object layer o meet iff d <= reach_m + r_o (both are convex and symmetric about the axis, the
nearest points lie on the axis). Because layers nest, the pairs that meet form an "upper set"; a placement makes
(m, o) the single innermost pair iff (m, o) meets while (m - 1, warning) and (warning, o - 1) do not; then the pairs
that meet are exactly {(m', o') : m' >= m, o' >= o}.
"""
import pytest

from kernel import CellConfig, Severity
from tests.kernel.seed_cells import (AGV_REACH_AHEAD, AGV_REACH_BEHIND, PERSON_STOP_M, PERSON_WARNING_M,
                                     VEHICLE_EXTRA_M, STRAIGHT, blockade_cell, blockade_text, disc, layer_pairs_of, started)

LAYERS = ("object", "stop", "warning")
# The AGV creeps forward at 0.1 m/s (above the 0.02 m/s standstill tolerance): its direction of travel is known,
# so its layers are stretched ahead only, as in seed 000 (the reach uses max(reported, permitted) = 1.0 m/s). A
# machine standing still may leave forwards or backwards: its layers are stretched both ways (models.motion).
FORWARD = (0.0, 0.0, 0.0, 0.1)
R = 0.1  # object disc radius


def object_reach(cls: str) -> tuple[float, float, float]:
    stop = R + PERSON_STOP_M + (VEHICLE_EXTRA_M if cls == "vehicle" else 0.0)
    return (R, stop, stop + PERSON_WARNING_M)


# (machine layer, object layer) -> (side, distance d, class, arithmetic)
PLACEMENTS = {
    # meets (object, object): d <= 0.5 + 0.1; the disc touches the AGV body (a merge, T3).
    ("object", "object"): ("behind", 0.55, "unknown", "0.55 <= 0.5+0.1 = 0.6"),
    # (object, stop) with a vehicle: d <= 0.5+2.9 = 3.4, and (warning, object) misses: d > 1.1+0.1 = 1.2
    ("object", "stop"): ("behind", 2.0, "vehicle", "1.2 < 2.0 <= 3.4"),
    # (object, warning): d <= 0.5+1.9 = 2.4, and (warning, stop) misses: d > 1.1+0.9 = 2.0
    ("object", "warning"): ("behind", 2.2, "unknown", "2.0 < 2.2 <= 2.4"),
    # (stop, object): d <= 2.8+0.1 = 2.9, and (object, warning) misses: d > 0.5+1.9 = 2.4
    ("stop", "object"): ("ahead", 2.65, "unknown", "2.4 < 2.65 <= 2.9"),
    # (stop, stop) with a vehicle: d <= 2.8+2.9 = 5.7; (object, warning) misses: d > 0.5+3.9 = 4.4;
    # (warning, object) misses: d > 5.1+0.1 = 5.2
    ("stop", "stop"): ("ahead", 5.45, "vehicle", "5.2 < 5.45 <= 5.7"),
    # (stop, warning): d <= 0.8+1.9 = 2.7; (object, warning) misses: d > 2.4; (warning, stop) misses: d > 2.0
    ("stop", "warning"): ("behind", 2.55, "unknown", "2.4 < 2.55 <= 2.7"),
    # (warning, object): d <= 5.1+0.1 = 5.2; (stop, warning) misses: d > 2.8+1.9 = 4.7
    ("warning", "object"): ("ahead", 4.95, "unknown", "4.7 < 4.95 <= 5.2"),
    # (warning, stop): d <= 5.1+0.9 = 6.0; (stop, warning) misses: d > 4.7; (warning, object) misses: d > 5.2
    ("warning", "stop"): ("ahead", 5.6, "unknown", "5.2 < 5.6 <= 6.0"),
    # (warning, warning): d <= 1.1+1.9 = 3.0; (stop, warning) misses: d > 0.8+1.9 = 2.7; (warning, stop): d > 2.0
    ("warning", "warning"): ("behind", 2.85, "unknown", "2.7 < 2.85 <= 3.0"),
}
# Seed 000 Table 1, rows = machine layer, columns = object layer.
TABLE_1 = {("object", "object"): "STOP", ("object", "stop"): "STOP", ("object", "warning"): "STOP",
           ("stop", "object"): "STOP", ("stop", "stop"): "STOP", ("stop", "warning"): "STOP",
           ("warning", "object"): "STOP", ("warning", "stop"): "STOP", ("warning", "warning"): "WARN"}


def meets(side: str, d: float, cls: str) -> set[tuple[str, str]]:
    """The brute-force oracle of the module docstring: which (machine, object) layer pairs meet."""
    reach = AGV_REACH_AHEAD if side == "ahead" else AGV_REACH_BEHIND
    return {(LAYERS[m], LAYERS[o]) for m in range(3) for o in range(3) if d <= reach[m] + object_reach(cls)[o] + 1e-12}


def place(cell, side: str, d: float, cls: str):
    x = d if side == "ahead" else -d
    cell.objects["cam1"] = [disc("dummy", x, 0.0, R, cls)]
    return cell.step()


@pytest.mark.parametrize("pair", list(PLACEMENTS), ids=lambda p: f"{p[0]}x{p[1]}")
def test_placement_makes_the_pair_innermost(pair):
    """The arithmetic of the comments: the pairs that meet are exactly the upper set of the intended one."""
    side, d, cls, _ = PLACEMENTS[pair]
    m, o = LAYERS.index(pair[0]), LAYERS.index(pair[1])
    assert meets(side, d, cls) == {(LAYERS[a], LAYERS[b]) for a in range(m, 3) for b in range(o, 3)}


@pytest.mark.parametrize("pair", list(PLACEMENTS), ids=lambda p: f"{p[0]}x{p[1]}")
def test_table_1_cell(pair):
    """T1: each of the nine cells of Table 1 decides as the seed's table says, with the AGV driving at v."""
    side, d, cls, _ = PLACEMENTS[pair]
    cell = started(blockade_cell(max_yaw_rate_rps=STRAIGHT), agv=(0.0, 0.0, 0.0, 1.0))
    decision = place(cell, side, d, cls)
    assert decision.state == Severity[TABLE_1[pair]], (pair, decision.reasons)
    assert decision.state != Severity.SAFE
    if pair == ("object", "object"):
        # Touching the AGV's own area is a merge (seed 000 §2.4): object-area overlap whatever else it meets.
        assert "MERGED_DETECTION" in decision.reason_names()
        assert pair in layer_pairs_of(decision, "MERGED_DETECTION")
    else:
        assert layer_pairs_of(decision) == meets(side, d, cls), decision.reasons
    assert decision.energy == (decision.state == Severity.WARN)
    assert decision.speed == (0.5 if decision.state == Severity.WARN else 0.0)


def test_no_overlap_is_safe():
    # behind: the outermost pair (warning, warning) meets up to 1.1 + 1.9 = 3.0; at 3.2 nothing meets.
    assert meets("behind", 3.2, "unknown") == set()
    cell = started(blockade_cell(max_yaw_rate_rps=STRAIGHT), agv=FORWARD)
    decision = place(cell, "behind", 3.2, "unknown")
    assert decision.state == Severity.SAFE and decision.speed == 1.0 and decision.energy
    assert decision.reason_names() == {"CLEAR"}


def test_fig8_story_slow_then_stop():
    """Seed 000 Fig. 8: the dummy stands still behind the AGV's path; as it comes closer the decision goes
    (a) run -> (b) slow (warning x warning) -> (c) stop (the AGV's warning area on the dummy's stop area)."""
    cell = started(blockade_cell(max_yaw_rate_rps=STRAIGHT), agv=FORWARD)
    assert place(cell, "behind", 3.5, "unknown").state == Severity.SAFE           # (a) no overlap
    slow = place(cell, "behind", 2.85, "unknown")                                # (b) 2.7 < 2.85 <= 3.0
    assert slow.state == Severity.WARN and layer_pairs_of(slow) == {("warning", "warning")}
    stop = place(cell, "behind", 1.5, "unknown")                                 # (c) 1.5 <= 1.1 + 0.9
    assert stop.state == Severity.STOP and ("warning", "stop") in layer_pairs_of(stop)
    # The dummy stays: STOP holds for as long as it is there.
    assert all(d.state == Severity.STOP for d in cell.run(2000))


# --- T2: the machine's stop layer uses max(reported, permitted) speed ---------------------------------------------

def test_stop_layer_stretched_by_permitted_speed_when_reporting_zero():
    """A machine reporting 0 m/s while SAFE may be at 1.0 m/s before the next decision: its stop layer is swept by
    the braking distance at 1.0 m/s (reach 2.8 ahead), not by 0 m/s (reach 0.8 ahead)."""
    cell = started(blockade_cell(max_yaw_rate_rps=STRAIGHT), agv=(0.0, 0.0, 0.0, 0.0))
    # ahead at 2.65: meets (stop, object) at v = 1.0 (2.65 <= 2.8 + 0.1). At v = 0 the layers would only reach
    # 0.8 (stop) and 1.1 (warning) ahead, so only (warning, warning) could meet: 2.65 <= 1.1 + 1.9 = 3.0 -> WARN.
    decision = place(cell, "ahead", 2.65, "unknown")
    assert decision.state == Severity.STOP, decision.reasons
    assert ("stop", "object") in layer_pairs_of(decision)


def test_layers_stretch_with_a_reported_speed_above_the_permitted_one():
    """T2: the layers use max(reported, permitted). An AGV reporting 1.2 m/s (above SAFE's 1.0: OVERSPEED, STOP)
    brakes over 1.2 x 1.0 + 1.2^2 / (2 x 0.5) = 2.64 m, so its stop layer reaches 0.5 + 0.3 + 2.64 = 3.44 ahead: an
    unknown disc at 3.2 meets (stop, object) (3.2 <= 3.44 + 0.1), which at 1.0 m/s it would not (2.8 + 0.1)."""
    cell = started(blockade_cell(max_yaw_rate_rps=STRAIGHT), agv=(0.0, 0.0, 0.0, 1.2))
    decision = place(cell, "ahead", 3.2, "unknown")
    assert decision.state == Severity.STOP and "OVERSPEED" in decision.reason_names(), decision.reasons
    assert ("stop", "object") in layer_pairs_of(decision)


def test_layers_keep_the_safe_speed_while_stopped_so_the_decision_does_not_chatter():
    """T2 / DESIGN §3: the layers are swept at least at the speed SAFE permits (safe x max_speed), whatever the
    state. With a maximum of 2 m/s the stop layer reaches 0.5 + 0.3 + 2.0 x 1.0 + 2.0^2 / (2 x 0.5) = 6.8 ahead,
    so an unknown disc at 6.5 meets (stop, object): STOP, and it stays STOP with that overlap for as long as the disc
    stays. Layers swept at STOP's permitted speed (0) would miss it one decision later and let the cell restart."""
    cfg = CellConfig.from_toml(blockade_text().replace("max_speed_mps = 1.0", "max_speed_mps = 2.0"))
    cell = started(cfg, agv=(0.0, 0.0, 0.0, 0.0))
    first = place(cell, "ahead", 6.5, "unknown")
    later = cell.run(1500)
    for d in [first] + later:
        assert d.state == Severity.STOP and ("stop", "object") in layer_pairs_of(d), (d.now, d.reasons)


def test_a_vehicle_far_out_meets_through_its_enlarged_warning_layer():
    """T2: class "vehicle" adds 2.0 m to its layers; a vehicle disc 8.5 m ahead meets the AGV's warning layer with
    its warning layer (5.1 + 3.9 = 9.0) but not with its stop layer (5.1 + 2.9 = 8.0), where an unknown one meets
    nothing (5.1 + 1.9 = 7.0): WARN, not SAFE."""
    cell = started(blockade_cell(max_yaw_rate_rps=STRAIGHT), agv=(0.0, 0.0, 0.0, 0.0))
    decision = place(cell, "ahead", 8.5, "vehicle")
    assert decision.state == Severity.WARN and ("warning", "warning") in layer_pairs_of(decision), decision.reasons
    assert place(cell, "ahead", 8.5, "unknown").state == Severity.SAFE


def test_a_silent_machine_is_stale_not_overspeed():
    """C2: the machine's state claim going stale demands STOP as SOURCE_STALE; its last report (0.8 m/s, above
    what STOP permits, and past the 500 ms ramp by then) is not judged any more, so no OVERSPEED is claimed from it."""
    cell = started(blockade_cell(max_yaw_rate_rps=STRAIGHT), agv=(0.0, 0.0, 0.0, 0.8))
    cell.step()
    cell.silent.add("agv")
    decision = cell.run(800)[-1]                      # TTL 200 ms, ramp 500 ms
    assert decision.state == Severity.STOP and "SOURCE_STALE" in decision.reason_names(), decision.reasons
    assert "OVERSPEED" not in decision.reason_names(), decision.reasons


def test_reported_speed_above_permitted_is_overspeed():
    """DESIGN §3: a mobile machine reporting a speed above the permitted one after the ramp demands STOP."""
    cell = started(blockade_cell(safe=0.8, warn=0.4, max_yaw_rate_rps=STRAIGHT), agv=(0.0, 0.0, 0.0, 0.8))
    cell.agv = (0.0, 0.0, 0.0, 0.9)   # permitted while SAFE: 0.8 x 1.0 m/s; no ramp is running
    decision = cell.step()
    assert decision.state == Severity.STOP and "OVERSPEED" in decision.reason_names()


def test_overspeed_after_the_ramp_following_a_slow_down():
    """The AGV is told to slow (WARN: 0.5 m/s) and keeps reporting 0.8 m/s: accepted while the 500 ms ramp runs,
    STOP (OVERSPEED) once it has passed."""
    cell = started(blockade_cell(max_yaw_rate_rps=STRAIGHT), agv=(0.0, 0.0, 0.0, 0.8))
    cell.objects["cam1"] = [disc("dummy", -2.85, 0.0, R)]    # behind: warning x warning only, whatever the speed
    first = cell.step()
    assert first.state == Severity.WARN
    during = cell.run(400)                                    # 50 .. 450 ms after the slow-down
    assert all(d.state == Severity.WARN for d in during), [d.reasons for d in during]
    after = cell.run(150)                                     # 500 ms and beyond
    assert after[-1].state == Severity.STOP and "OVERSPEED" in after[-1].reason_names()


def test_slowing_down_in_time_keeps_warn():
    cell = started(blockade_cell(max_yaw_rate_rps=STRAIGHT), agv=(0.0, 0.0, 0.0, 0.8))
    cell.objects["cam1"] = [disc("dummy", -2.85, 0.0, R)]
    assert cell.step().state == Severity.WARN
    cell.agv = (0.0, 0.0, 0.0, 0.5)
    assert all(d.state == Severity.WARN for d in cell.run(1500))


# --- T2: a class label only enlarges margins ---------------------------------------------------------------------

@pytest.mark.parametrize("side,d", [("behind", 2.2), ("behind", 2.55), ("behind", 2.85), ("ahead", 2.65),
                                    ("ahead", 4.95), ("ahead", 5.6), ("behind", 3.2)])
def test_vehicle_label_never_less_severe_than_unknown(side, d):
    results = {}
    for cls in ("unknown", "vehicle"):
        cell = started(blockade_cell(max_yaw_rate_rps=STRAIGHT), agv=FORWARD)
        results[cls] = place(cell, side, d, cls).state
    assert results["vehicle"] >= results["unknown"]


def severity_by_class(class_margins: str, side: str, d: float) -> dict:
    out = {}
    for cls in ("human", "unknown", "vehicle", "machine"):
        cell = started(blockade_cell(class_margins=class_margins, max_yaw_rate_rps=STRAIGHT), agv=FORWARD)
        out[cls] = place(cell, side, d, cls).state
    return out


def test_a_label_cannot_shrink_the_unknown_margin():
    """DESIGN §1/§3: a class label may only make a decision stricter. With an extra margin configured for
    unclassified objects, labelling the same blob "vehicle" or "machine" must not drop it."""
    # behind at 3.3: unknown reaches 0.1 + 0.8 + 0.5 = 1.4 (stop) and 2.4 (warning): (warning, warning) meets,
    # 3.3 <= 1.1 + 2.4 = 3.5, (warning, stop) does not, 3.3 > 1.1 + 1.4 -> WARN. With the bare human margins nothing
    # meets: 3.3 > 1.1 + 1.9 = 3.0 -> SAFE.
    states = severity_by_class("unknown = 0.5", "behind", 3.3)
    assert states["unknown"] == Severity.WARN
    assert states["vehicle"] >= states["unknown"], states
    assert states["machine"] >= states["unknown"], states


def test_unclassified_gets_at_least_the_human_margins():
    """DESIGN §3: every object gets at least the human margins (an unclassified object is a possible person)."""
    # the same arithmetic with the 0.5 m on the human class: human -> WARN, bare margins -> SAFE.
    states = severity_by_class("human = 0.5", "behind", 3.3)
    assert states["human"] == Severity.WARN
    assert all(states[c] >= states["human"] for c in states), states
