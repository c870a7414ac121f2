"""Seed 001 §4 exceptions for tagged trolleys, Algorithms 1 and 2 (DESIGN §3 "Exceptions and the human", H1-H3).

Seed 001: "The granting of the exception meant that even if the trolley passed through the safety zone, the robotic
workplace's speed did not change. Of course, this applies only if no other object enters the zone." and, with
human recognition, "the person's location took priority ... If a supply trolley with an exception is in safety
zone 2 and a person is in safety zone 3, then the trolley will be granted an exception. ... the person will have a
tag on them, and this tag has an exception. In this case, the algorithm will cancel the exception".

Cell: danger 3.2 m, warning 4.5 m around the robot; exception for tag T-17 in the warning zone (envelope 0.8 m,
maximum 10 s). Algorithm 1: people excluded, declared and confirmed by the entry/exit gate reading 0. Algorithm 2:
a person detector ("hog") instead. The trolley's route crosses the warning zone at x = 3.9 m (its near side 3.5 m
from the robot: never in the danger zone). People walk beside a trolley when within K x ΣT = 1.072 m of it.
"""
import math

import pytest

from kernel import CellConfig, ConfigError, Severity
from models.geometry import Shape
from tests.kernel.seed_cells import (BESIDE_M, MS, RTLS_KEY_HEX, TROLLEY_TAG, ExceptionSpec, alg1_cell, alg2_cell, box,
                                     disc, hmac_source, person, started, trolley, zones_cell, zones_text)

ROUTE_X = 3.9


def show_trolley(cell, x: float, y: float, tagged: bool = True, **kw):
    others = [o for o in cell.objects["cam1"] if o["id"] != "trolley"]
    cell.objects["cam1"] = others + [trolley("trolley", x, y, **kw)]
    cell.tags = [(TROLLEY_TAG, x, y, 0.15)] if tagged else []


def drive_across(cell, speed_mps: float = 1.0, y0: float = -3.5, y1: float = 3.5, tagged: bool = True):
    """The trolley drives along x = 3.9 from y0 to y1, the RTLS reporting its tag at the trolley's centre."""
    out, y = [], y0
    while y <= y1 + 1e-9:
        show_trolley(cell, ROUTE_X, y, tagged)
        out.append((y, cell.step()))
        y += speed_mps * 0.05
    return out


def in_warning_zone(y: float) -> bool:
    # the trolley's body (x 3.5 .. 4.3, y +- 0.3) meets the 4.5 m circle iff its nearest corner/edge is within 4.5
    dy = max(abs(y) - 0.3, 0.0)
    return (3.5 ** 2 + dy ** 2) ** 0.5 <= 4.5


# --- Algorithm 1: people excluded ------------------------------------------------------------------------------

def test_alg1_trolley_with_exception_passes_at_full_speed():
    cell = started(alg1_cell())
    trace = drive_across(cell)
    assert any(in_warning_zone(y) for y, _ in trace)
    for y, d in trace:
        assert d.state == Severity.SAFE and d.speed == 1.0, (y, d.reasons)
        if in_warning_zone(y):
            assert "EXCEPTION_GRANTED" in d.reason_names()


def test_alg1_trolley_without_tag_slows_then_stops_the_robot():
    """A supplying trolley without a tag drives into the cell towards the robot: speed 10 %, then 0 (seed 001)."""
    cell = started(alg1_cell())
    states = []
    for step in range(50):
        x = 5.5 - 0.05 * step                        # centre from 5.5 m to 3.05 m; near side 5.1 .. 2.65 m
        show_trolley(cell, x, 0.0, tagged=False)
        states.append((x - 0.4, cell.step().state))
    for near, state in states:
        expected = Severity.SAFE if near > 4.5 else Severity.WARN if near > 3.2 else Severity.STOP
        if expected == Severity.WARN and any(s == Severity.STOP for n, s in states if n > near):
            continue
        assert state == expected, (near, state)
    assert states[-1][1] == Severity.STOP


def test_alg1_another_trolley_tag_is_not_an_exception():
    """H2: exceptions come only from configuration: a tag id with no [[exceptions]] entry gives nothing."""
    cell = started(alg1_cell())
    show_trolley(cell, ROUTE_X, 0.0)
    cell.tags = [("T-99", ROUTE_X, 0.0, 0.15)]
    assert cell.step().state == Severity.WARN


def test_alg1_declaration_void_while_the_gate_counts_someone():
    cell = started(alg1_cell())
    cell.count = 1
    show_trolley(cell, ROUTE_X, 0.0)
    decision = cell.step()
    assert decision.state >= Severity.WARN
    assert "EXCEPTION_GRANTED" not in decision.reason_names()


def test_alg1_declaration_void_while_the_gate_is_silent():
    cfg = alg1_cell()
    cell = started(cfg)
    cell.silent.add("gate")
    cell.run(cfg.timing.ttl_ns // MS)
    show_trolley(cell, ROUTE_X, 0.0)
    decision = cell.step()
    assert decision.state >= Severity.STOP             # a required source is stale anyway (C2)
    assert "EXCEPTION_GRANTED" not in decision.reason_names()


def test_alg1_declaration_void_while_any_human_evidence_exists():
    """H3: someone seen anywhere in the cell, even outside every zone, voids 'people excluded'."""
    cell = started(alg1_cell())
    cell.objects["cam1"] = [person("visitor", -5.2, 0.0)]
    assert cell.step().state == Severity.SAFE
    show_trolley(cell, ROUTE_X, 0.0)
    decision = cell.step()
    assert decision.state == Severity.WARN
    assert "EXCEPTION_GRANTED" not in decision.reason_names()


# --- Algorithm 2: a person detector ------------------------------------------------------------------------------

def test_alg2_trolley_covered_by_a_fresh_person_detector_passes_at_full_speed():
    cell = started(alg2_cell())
    for y, d in drive_across(cell):
        assert d.state == Severity.SAFE and d.speed == 1.0, (y, d.reasons)


def test_alg2_no_exception_where_the_detector_does_not_cover_the_trolley():
    cfg = alg2_cell()
    cell = started(cfg)
    blind = cell.mask(Shape.rectangle(3.0, -1.0, 5.0, 1.0))
    cell.coverage["hog"] = cfg.grid.full_mask & ~blind      # the detector's view of that patch is blocked
    show_trolley(cell, ROUTE_X, 0.0)
    decision = cell.step()
    assert decision.state == Severity.WARN
    assert "EXCEPTION_CANCELLED_NO_DETECTOR" in decision.reason_names()


def test_alg2_no_exception_with_a_stale_person_detector():
    cfg = alg2_cell()
    cell = started(cfg)
    show_trolley(cell, ROUTE_X, -3.0)
    assert cell.step().state == Severity.SAFE
    cell.silent.add("hog")                                   # optional source: its silence only withdraws
    decisions = []
    for y in (-1.0, -0.5, 0.0, 0.5, 1.0):
        show_trolley(cell, ROUTE_X, y)
        decisions += cell.run(100)
    stale = [d for d in decisions if d.now - decisions[0].now >= cfg.timing.ttl_ns]
    assert stale and all(d.state == Severity.WARN for d in stale)
    assert all("EXCEPTION_GRANTED" not in d.reason_names() for d in stale)


def test_alg2_person_enters_warning_then_danger_and_leaves():
    """A person (seen by the depth camera as a blob, by the detector as a person) walks in and out. Restart only
    after the hold, on claims sampled after the clearance."""
    cfg = alg2_cell()
    cell = started(cfg)

    def at(x):
        cell.objects["cam1"] = [disc("blob", x, 1.0, 0.2)]
        cell.objects["hog"] = [disc("person", x, 1.0, 0.25)]

    at(4.8)          # the detector's disc: sqrt(4.8^2 + 1) - 0.25 = 4.65 m from the robot: outside
    assert cell.step().state == Severity.SAFE
    at(4.2)          # sqrt(4.2^2 + 1) - 0.25 = 4.07 m: warning zone
    assert cell.step().state == Severity.WARN
    at(2.8)          # sqrt(2.8^2 + 1) - 0.25 = 2.72 m: danger zone
    assert cell.step().state == Severity.STOP
    cell.objects["cam1"], cell.objects["hog"] = [], []
    left = cell.now + 50 * MS
    after = cell.run(1500)
    assert all(d.state == Severity.STOP for d in after if d.now - left < cfg.timing.hold_ns)
    assert after[-1].state == Severity.SAFE


def tagged_person_scene(how):
    cell = started(alg2_cell())
    if how == "class_human":
        cell.objects["cam1"] = [person("tagged", ROUTE_X, 0.0)]
    elif how == "human_evidence":
        cell.objects["cam1"] = [disc("tagged", ROUTE_X, 0.0, 0.25, human_evidence=True)]
    else:
        cell.objects["cam1"] = [disc("tagged", ROUTE_X, 0.0, 0.25)]
        cell.objects["hog"] = [box("person", ROUTE_X - 0.3, -0.3, ROUTE_X + 0.3, 0.3)]
    cell.tags = [(TROLLEY_TAG, ROUTE_X, 0.0, 0.15)]
    return cell.step()


@pytest.mark.parametrize("how", ["class_human", "human_evidence", "detector_overlap"])
def test_tagged_person_gets_no_exception(how):
    """H1: a tag on a person: the exception is cancelled and the person is judged like anyone else."""
    decision = tagged_person_scene(how)
    assert decision.state == Severity.WARN, decision.reasons
    assert "EXCEPTION_GRANTED" not in decision.reason_names()


@pytest.mark.parametrize("how", ["class_human", "human_evidence", "detector_overlap"])
def test_tagged_person_reasons_name_the_cancelled_exception(how):
    """A1 / DESIGN §3 "Outputs": the reasons name the rules involved - here H1, the exception configured for
    this tag withheld because the tagged object is a person."""
    decision = tagged_person_scene(how)
    assert "EXCEPTION_CANCELLED_HUMAN" in decision.reason_names(), decision.reasons


def test_a_tag_matched_to_a_human_stays_without_exception_until_it_has_left_for_the_hold_time():
    """H1 / DESIGN §3: a tag matched to a human loses its exception, and does not get it back because the next
    readings show a plain trolley in the same place (the person may still be there, unseen as such): only after the
    tag has been outside all zones for the hold time (1 s) does the exception hold again."""
    cell = started(alg1_cell())
    cell.objects["cam1"] = [disc("trolley", ROUTE_X, 0.0, 0.25, human_evidence=True)]
    cell.tags = [(TROLLEY_TAG, ROUTE_X, 0.0, 0.15)]
    matched_to_human = cell.step()
    assert "EXCEPTION_CANCELLED_HUMAN" in matched_to_human.reason_names(), matched_to_human.reasons
    show_trolley(cell, ROUTE_X, 0.0)                 # the same tag on a trolley without human evidence
    still_inside = cell.run(1500)
    assert all(d.state == Severity.WARN and "EXCEPTION_GRANTED" not in d.reason_names() for d in still_inside), \
        [d.reasons for d in still_inside]
    show_trolley(cell, 5.5, 0.0)                     # outside every zone for the hold time
    cell.run(1100)
    show_trolley(cell, ROUTE_X, 0.0)
    back = cell.step()
    assert back.state == Severity.SAFE and "EXCEPTION_GRANTED" in back.reason_names(), back.reasons


def test_exempt_trolley_in_warning_keeps_exception_with_a_person_farther_out():
    """Seed 001: trolley with an exception in zone 2 (warning), a person in zone 3 (the monitored area beyond the
    warning zone, far from the trolley): the exception holds."""
    cell = started(alg2_cell())
    cell.objects["cam1"] = [disc("blob", -5.0, 0.0, 0.2)]       # 4.8 m from the robot, 8 m from the trolley
    cell.objects["hog"] = [disc("person", -5.0, 0.0, 0.25)]
    show_trolley(cell, ROUTE_X, 0.0)
    decision = cell.step()
    assert decision.state == Severity.SAFE, decision.reasons
    assert "EXCEPTION_GRANTED" in decision.reason_names()


def test_person_in_the_trolleys_zone_cancels_the_exception():
    cell = started(alg2_cell())
    show_trolley(cell, ROUTE_X, 0.0)
    assert cell.step().state == Severity.SAFE
    cell.objects["cam1"].append(disc("blob", -3.9, 0.0, 0.2))     # the other side of the robot, same zone
    cell.objects["hog"] = [disc("person", -3.9, 0.0, 0.25)]
    decision = cell.step()
    assert decision.state == Severity.WARN
    assert "EXCEPTION_CANCELLED_PERSON_NEAR" in decision.reason_names()


def test_unclassified_blob_in_a_nearer_zone_cancels_the_exception():
    """A possible person (no human evidence at all) in the danger zone: STOP, and no exception for the trolley."""
    cell = started(alg2_cell())
    show_trolley(cell, ROUTE_X, 0.0)
    cell.objects["cam1"].append(disc("blob", 0.0, -2.5, 0.2))
    decision = cell.step()
    assert decision.state == Severity.STOP
    assert "EXCEPTION_GRANTED" not in decision.reason_names()


@pytest.mark.parametrize("gap,cancelled", [(0.4, True), (BESIDE_M - 0.05, True), (BESIDE_M + 0.1, False)])
def test_person_walking_beside_the_trolley(gap, cancelled):
    """A person outside the warning zone (behind the trolley, seen from the robot) within K x ΣT of the trolley
    walks beside it: the exception is cancelled; farther away it is not."""
    cell = started(alg2_cell())
    show_trolley(cell, ROUTE_X, 0.0)
    x = 4.3 + gap + 0.2                              # the person's near edge is ``gap`` from the trolley's far side
    assert x - 0.2 > 4.5                             # outside the warning zone
    cell.objects["cam1"].append(disc("blob", x, 0.0, 0.2))
    cell.objects["hog"] = [disc("person", x, 0.0, 0.2)]
    decision = cell.step()
    assert (decision.state == Severity.WARN) == cancelled, decision.reasons
    assert ("EXCEPTION_GRANTED" in decision.reason_names()) != cancelled


def test_two_blobs_near_one_tag_is_ambiguous():
    """H2: one tag, two objects within its match radius: no exception for either."""
    cell = started(alg2_cell())
    cell.objects["cam1"] = [box("a", 3.5, -0.65, 4.3, -0.05), box("b", 3.5, 0.05, 4.3, 0.65)]
    cell.tags = [(TROLLEY_TAG, ROUTE_X, 0.0, 0.15)]
    decision = cell.step()
    assert decision.state == Severity.WARN
    assert "EXCEPTION_GRANTED" not in decision.reason_names()


def test_trolley_too_big_for_its_envelope_gets_no_exception():
    """H2: the vehicle envelope (0.8 m) must contain the object: a 2.0 m long blob with the tag is not the
    trolley the exception was granted for."""
    cell = started(alg2_cell())
    cell.objects["cam1"] = [box("long", 3.5, -1.0, 4.3, 1.0)]
    cell.tags = [(TROLLEY_TAG, ROUTE_X, 0.0, 0.15)]
    assert cell.step().state == Severity.WARN


# --- maximum duration ------------------------------------------------------------------------------------------

def test_maximum_duration_expires_and_returns_after_the_hold_outside():
    cfg = alg1_cell(exceptions=(ExceptionSpec(max_duration_ms=2000),))
    cell = started(cfg)
    show_trolley(cell, ROUTE_X, 0.0)                 # the trolley parks in the warning zone
    first = cell.step()
    assert first.state == Severity.SAFE and "EXCEPTION_GRANTED" in first.reason_names()
    t0 = first.now
    parked = cell.run(2500)
    for d in parked:
        assert d.state == (Severity.SAFE if d.now - t0 < 2000 * MS else Severity.WARN), (d.now - t0, d.reasons)
    # out of every zone for 500 ms only (< hold), then back in: still no exception
    show_trolley(cell, 5.5, 0.0)                     # tag at 5.5 m, body 5.1 .. 5.9 m: outside the 4.5 m zone
    assert all(d.state == Severity.SAFE for d in cell.run(500))
    show_trolley(cell, ROUTE_X, 0.0)
    back = cell.step()
    assert back.state == Severity.WARN and "EXCEPTION_GRANTED" not in back.reason_names()
    # out for the hold time (1 s), then back in: the exception holds again
    show_trolley(cell, 5.5, 0.0)
    cell.run(1100)
    show_trolley(cell, ROUTE_X, 0.0)
    again = cell.step()
    assert again.state == Severity.SAFE and "EXCEPTION_GRANTED" in again.reason_names()


def test_an_expired_exception_does_not_come_back_when_the_clock_goes_back():
    """H2 / M1: once the maximum duration (2 s) has run out, the exception stays lost until the tag has been outside
    for the hold time. A host clock that then jumps back to within the 2 s is a clock fault (INTERLOCK), and the
    decision must not list the trolley as exempt again: the expiry is remembered, not recomputed from the clock."""
    cfg = alg1_cell(exceptions=(ExceptionSpec(max_duration_ms=2000),))
    cell = started(cfg)
    show_trolley(cell, ROUTE_X, 0.0)
    t0 = cell.step().now
    at_expiry = cell.run(2000)[-1]
    assert at_expiry.now - t0 == 2000 * MS and "EXCEPTION_GRANTED" not in at_expiry.reason_names()
    back = cell.arb.decide(t0 + 1500 * MS)           # the host's clock jumps back 500 ms
    assert back.state == Severity.INTERLOCK and "CLOCK_BACKWARDS" in back.reason_names(), back.reasons
    assert "EXCEPTION_GRANTED" not in back.reason_names(), back.reasons


@pytest.mark.parametrize("outside_ms,granted", [(950, False), (1000, True)])
def test_an_expired_exception_returns_once_the_tag_has_been_outside_for_exactly_the_hold_time(outside_ms, granted):
    """H2: after the maximum duration the tag must be seen outside all zones for the hold time (1 s). Outside at
    t .. t + 1000 ms (the hold time has passed at the last of these decisions) is enough; t .. t + 950 ms is not."""
    cfg = alg1_cell(exceptions=(ExceptionSpec(max_duration_ms=2000),))
    cell = started(cfg)
    show_trolley(cell, ROUTE_X, 0.0)
    cell.run(2100)                                   # the exception has expired
    show_trolley(cell, 5.5, 0.0)
    first_outside = cell.step()
    last_outside = cell.run(outside_ms)[-1]
    assert last_outside.now - first_outside.now == outside_ms * MS
    show_trolley(cell, ROUTE_X, 0.0)
    back = cell.step()
    assert ("EXCEPTION_GRANTED" in back.reason_names()) is granted, back.reasons
    assert back.state == (Severity.SAFE if granted else Severity.WARN), back.reasons


def test_the_maximum_duration_runs_from_the_first_exempt_decision_not_from_entering_the_zone():
    """H2: the duration runs per tag from its first *exempt* decision. A trolley that waits 1.5 s in the warning
    zone while a person there cancels its exception still has its full 2 s once the person has gone."""
    cell = started(alg2_cell(exceptions=(ExceptionSpec(max_duration_ms=2000),)))
    show_trolley(cell, ROUTE_X, 0.0)
    cell.objects["cam1"].append(disc("blob", -3.9, 0.0, 0.2))       # a person in the same zone
    cell.objects["hog"] = [disc("person", -3.9, 0.0, 0.25)]
    cancelled = cell.run(1500)
    assert all("EXCEPTION_GRANTED" not in d.reason_names() for d in cancelled), [d.reasons for d in cancelled]
    cell.objects["cam1"] = [o for o in cell.objects["cam1"] if o["id"] != "blob"]
    cell.objects["hog"] = []
    granted = cell.step()
    assert "EXCEPTION_GRANTED" in granted.reason_names(), granted.reasons
    for d in cell.run(2500):
        assert ("EXCEPTION_GRANTED" in d.reason_names()) is (d.now - granted.now < 2000 * MS), (d.now, d.reasons)


def test_the_hold_outside_restarts_when_the_tag_comes_back_in():
    """H2: after the maximum duration the tag must be outside all zones for the hold time (1 s) *in one go*:
    600 ms out, 100 ms back in, 500 ms out again is not enough."""
    cell = started(alg1_cell(exceptions=(ExceptionSpec(max_duration_ms=2000),)))
    show_trolley(cell, ROUTE_X, 0.0)
    cell.run(2100)                                   # expired
    for x, ms in ((5.5, 600), (ROUTE_X, 100), (5.5, 500)):
        show_trolley(cell, x, 0.0)
        cell.run(ms)
    show_trolley(cell, ROUTE_X, 0.0)
    back = cell.step()
    assert back.state == Severity.WARN and "EXCEPTION_GRANTED" not in back.reason_names(), back.reasons


def test_each_tag_counts_its_own_hold_outside():
    """H2: the hold outside is per tag. Trolley B (tag T-18) expires, leaves for the hold time and comes back: its
    exception holds again, although another exception tag (T-17, read inside the warning zone with no object
    matched to it) was inside all along."""
    cfg = alg1_cell(exceptions=(ExceptionSpec(max_duration_ms=2000), ExceptionSpec(tag="T-18", max_duration_ms=2000)))
    cell = started(cfg)

    def scene(b_x):
        cell.objects["cam1"] = [trolley("b", b_x, 0.0)]
        cell.tags = [(TROLLEY_TAG, ROUTE_X, 0.0, 0.15), ("T-18", b_x, 0.0, 0.15)]

    scene(-ROUTE_X)
    assert "EXCEPTION_GRANTED" in cell.step().reason_names()
    expired = cell.run(2100)[-1]
    assert expired.state == Severity.WARN and "EXCEPTION_GRANTED" not in expired.reason_names(), expired.reasons
    scene(-5.5)                                      # B outside every zone for the hold time
    cell.run(1100)
    scene(-ROUTE_X)
    back = cell.step()
    assert back.state == Severity.SAFE and "EXCEPTION_GRANTED" in back.reason_names(), back.reasons


def _match_radius_fixed_point(origin, age_s=0.0):
    """The tag offset delta above the trolley's top edge (y = 0.3) at which the tag is exactly on its match radius
    (DESIGN §3: dispersion 0.15 + camera error 0.05 + 0.01 per metre of range from the camera + 0.65 m/s x age),
    the range measured from the camera's origin to the tag at (3.9, 0.3 + delta)."""
    delta = 0.3
    for _ in range(60):                              # a contraction (slope 0.01): converges to the last bit
        delta = 0.15 + 0.05 + 0.01 * math.hypot(ROUTE_X - origin[0], 0.3 + delta - origin[1]) + 0.65 * age_s
    return delta


@pytest.mark.parametrize("side,granted", [(-0.0007, True), (+0.0007, False)])
def test_the_match_radius_grows_with_the_range_from_the_camera(side, granted):
    """H2: the camera error grows with the range from the camera's origin, here (-3, 2), not from the cell's origin.
    A tag 0.7 mm inside its radius matches the trolley (exception granted); 0.7 mm outside it does not."""
    text = zones_text(rtls=True, gate=True, people_excluded=True, exceptions=(ExceptionSpec(),))
    cfg = CellConfig.from_toml(text.replace("origin = [0.0, 0.0]", "origin = [-3.0, 2.0]", 1))
    delta = _match_radius_fixed_point((-3.0, 2.0)) + side
    cell = started(cfg)
    cell.objects["cam1"] = [trolley("trolley", ROUTE_X, 0.0)]
    cell.tags = [(TROLLEY_TAG, ROUTE_X, 0.3 + delta, 0.15)]
    decision = cell.step()
    assert ("EXCEPTION_GRANTED" in decision.reason_names()) is granted, (delta, decision.reasons)


def test_the_match_radius_grows_with_the_age_of_the_reading_by_the_tags_speed():
    """H2: a reading 100 ms older than the camera's frame may be 0.65 m/s x 0.1 s = 6.5 cm off: a tag 4 cm beyond
    the radius of a same-time reading still matches, and, with a second object 10 m away, only the trolley."""
    cell = started(alg1_cell())
    cell.silent.add("rtls")
    cell.run(100)                                    # the RTLS's last reading is 100 ms old (fresh: TTL 200 ms)
    cell.objects["cam1"] = [trolley("trolley", ROUTE_X, 0.0), box("crate", -5.8, -5.8, -5.4, -5.4, "vehicle")]
    delta = _match_radius_fixed_point((0.0, 0.0)) + 0.04
    cell.tags = [(TROLLEY_TAG, ROUTE_X, 0.3 + delta, 0.15)]
    frame_t = cell.now + 50 * MS
    assert cell.arb.submit(cell.claim("rtls", frame_t - 100 * MS), cell.now).accepted
    decision = cell.step()                           # the camera's frame is taken at frame_t
    assert decision.now == frame_t
    assert decision.state == Severity.SAFE and "EXCEPTION_GRANTED" in decision.reason_names(), decision.reasons


def test_a_person_detectors_detection_anywhere_voids_the_people_excluded_declaration():
    """H3: a person detector's detection is human evidence whatever its class label, and the declaration "people
    excluded" is void while any human evidence exists. The trolley (outside the detector's coverage, so only the
    declaration could exempt it) loses its exception as soon as the detector sees someone, even far away."""
    cfg = zones_cell(rtls=True, gate=True, people_excluded=True, person_detector=True, exceptions=(ExceptionSpec(),))
    cell = started(cfg)
    cell.coverage["hog"] = cfg.grid.full_mask & ~cell.mask(Shape.rectangle(3.0, -1.0, 5.0, 1.0))
    show_trolley(cell, ROUTE_X, 0.0)
    assert "EXCEPTION_GRANTED" in cell.step().reason_names()
    cell.objects["hog"] = [box("someone", 5.2, 5.2, 5.6, 5.6)]      # class "unknown", outside every zone
    decision = cell.step()
    assert decision.state == Severity.WARN and "EXCEPTION_GRANTED" not in decision.reason_names(), decision.reasons


# --- which zones an exception may hold in (H2) ---------------------------------------------------------------------

def test_config_refuses_an_exception_in_the_interlock_zone():
    with pytest.raises(ConfigError):
        alg1_cell(interlock=1.5, exceptions=(ExceptionSpec(zones=("interlock", "danger", "warning"),
                                                           allow_danger=True),))


def test_config_refuses_the_danger_zone_without_allow_danger():
    with pytest.raises(ConfigError):
        alg1_cell(exceptions=(ExceptionSpec(zones=("danger", "warning")),))


def test_allow_danger_lets_the_trolley_cross_the_danger_zone():
    cell = started(alg1_cell(exceptions=(ExceptionSpec(zones=("danger", "warning"), allow_danger=True),)))
    show_trolley(cell, 2.6, 0.0)                     # body 2.2 .. 3.0 m: danger zone
    decision = cell.step()
    assert decision.state == Severity.SAFE and "EXCEPTION_GRANTED" in decision.reason_names()


def test_warning_only_exception_does_not_hold_in_the_danger_zone():
    cell = started(alg1_cell())
    show_trolley(cell, 2.6, 0.0)
    assert cell.step().state == Severity.STOP


def test_no_exception_in_the_interlock_zone_even_with_allow_danger():
    cell = started(alg1_cell(interlock=1.5, exceptions=(ExceptionSpec(zones=("danger", "warning"),
                                                                      allow_danger=True),)))
    show_trolley(cell, 1.0, 0.0)                     # body 0.6 .. 1.4 m: interlock zone
    assert cell.step().state == Severity.INTERLOCK


def test_people_excluded_needs_a_gate():
    with pytest.raises(ConfigError):
        zones_cell(rtls=True, people_excluded=True, exceptions=(ExceptionSpec(),))


def test_two_rtls_readers_reporting_the_same_tag_give_one_reading():
    """H2: the newest fresh reading per tag over every tag source. Two RTLS readers reporting T-17 at the same
    instant are one reading of it, not an ambiguity and not an error: the exception holds."""
    text = zones_text(rtls=True, gate=True, people_excluded=True, exceptions=(ExceptionSpec(),))
    cell = started(CellConfig.from_toml(text + hmac_source("rtls2", "rtls", RTLS_KEY_HEX)))
    show_trolley(cell, ROUTE_X, 0.0)
    decision = cell.step()
    assert decision.state == Severity.SAFE and "EXCEPTION_GRANTED" in decision.reason_names(), decision.reasons


@pytest.mark.parametrize("reader_apart", ["rtls", "rtls2"])
def test_two_rtls_readers_placing_the_same_tag_apart_at_the_same_instant_grant_no_exception(reader_apart):
    """H2 and "a disagreement between sensors reads as danger": one reader places T-17 2 m from the trolley at the
    very instant the other places it on the trolley. Neither reading is newer, so the tag has none: the trolley in
    the warning zone is an object like any other (WARN at least), with no EXCEPTION_GRANTED, whichever reader is
    configured first. Were the reader placing it on the trolley believed, the exception would hold (SAFE, as with
    one reader)."""
    text = zones_text(rtls=True, gate=True, people_excluded=True, exceptions=(ExceptionSpec(),))
    cell = started(CellConfig.from_toml(text + hmac_source("rtls2", "rtls", RTLS_KEY_HEX)))
    plain_claim = cell.claim

    def claim(source, t_ns=None):
        if source != reader_apart:
            return plain_claim(source, t_ns)
        on_the_trolley, cell.tags = cell.tags, [(TROLLEY_TAG, ROUTE_X, 2.0, 0.15)]
        try:
            return plain_claim(source, t_ns)
        finally:
            cell.tags = on_the_trolley

    cell.claim = claim
    show_trolley(cell, ROUTE_X, 0.0)
    decision = cell.step()
    assert decision.state >= Severity.WARN, decision.reasons
    assert "EXCEPTION_GRANTED" not in decision.reason_names(), decision.reasons
