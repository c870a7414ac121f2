"""kernel.abstract's facts, pinned at the kernel's interface where mutation testing found them loosely tested
(docs/mutation/kernel.abstract.md): what each detection carries (human evidence, its own-area measurement, its
cells), what every source reports (ages, counts, speeds), the limits the step compares them with, the unobserved
regions (V1, H4), the tag readings and exception facts (H1, H2, H3), and the static geometry of a masked cell.

Every scene is placed by hand and submitted to an ``Arbiter``; the expected reasons are worked out in each
docstring from DESIGN §3 and docs/CONFIG.md. Most tests need one decision only: the first decision of an arbiter
is the start-up INTERLOCK, but its demand and reasons already say what the scene demands (S1 latches the state,
not the judgement).
"""
from __future__ import annotations

import pytest

from kernel import CellConfig, Reason, Severity
from kernel import wire
from kernel.abstract import MACHINE_SHADOW, measure
from models.geometry import Shape
from models.grid import format_mask
from tests.kernel.seed_cells import (AGV_KEY_HEX, GATE_KEY_HEX, IN_PROCESS, MS, RTLS_KEY_HEX, STRAIGHT, TROLLEY_TAG,
                                     Cell, ExceptionSpec, blockade_cell, blockade_text, box, disc, hmac_source,
                                     person, trolley, zones_cell, zones_text)


def about(decision, subject: str) -> set[str]:
    """The names of the decision's reasons about one subject (an object, a region, a source)."""
    return {r.reason.name for r in decision.reasons if r.subject == subject}


def no_internal_error(decision) -> None:
    assert "INTERNAL_ERROR" not in decision.reason_names(), decision.reasons


def once(cfg: CellConfig, **scene):
    """The first decision on a scene (50 ms after the clock's 0, every source reporting it)."""
    cell = Cell(cfg, **scene)
    d = cell.step()
    no_internal_error(d)
    return cell, d


def cell_bit(cfg: CellConfig, x: float, y: float) -> int:
    return 1 << cfg.grid.cell_index(x, y)


def rezero(cell: Cell):
    """A re-zero of the gate's count (F2), sampled 1 ns after the gate's last claim."""
    dev = cell.devices["gate"]
    dev.seq += 1
    claim = wire.seal(wire.people_count_claim("gate", 0, dev.seq, cell.now + 1, 0, rezero=True), "hmac",
                      bytes.fromhex(GATE_KEY_HEX))
    return cell.arb.submit(claim, cell.now)


# --- the machine itself (T3, H4): seed 000's AGV at the origin heading +x, body x -0.5 .. 0.5, y -0.3 .. 0.3 ----

def agv_cell() -> CellConfig:
    return blockade_cell(max_yaw_rate_rps=STRAIGHT)


@pytest.mark.parametrize("x1", [0.5, 0.55])
def test_a_detection_within_the_self_band_of_the_machines_body_is_the_machine_itself(x1):
    """T3: a detection without human evidence lying within the self band (0.1 m) of the machine's own area is the
    machine itself, not an object: the AGV's own body, or a blob reaching 0.05 m beyond its front, gives no reason
    at all (the AGV and the camera sample at the same instant, so the own area is the reported body)."""
    _, d = once(agv_cell(), objects={"cam1": [box("blob", -0.5, -0.3, x1, 0.3)]})
    assert d.demand == Severity.SAFE and about(d, "cam1/blob") == set(), d.reasons


def test_a_detection_reaching_beyond_the_self_band_is_merged_with_the_machine():
    """T3: the AGV's body plus 0.7 m in front of it (something touching the machine) meets the self band and
    reaches 0.7 m > 0.1 m beyond the own area: a merged detection, object x object, STOP."""
    _, d = once(agv_cell(), objects={"cam1": [box("blob", -0.5, -0.3, 1.2, 0.3)]})
    assert d.demand == Severity.STOP and about(d, "cam1/blob") == {"MERGED_DETECTION"}, d.reasons


def test_the_reach_beyond_the_machine_is_measured_on_the_part_the_camera_saw():
    """H4 (docs/CONFIG.md "the machine itself"): the reach beyond the own area is measured on the part the sensor
    saw directly. A footprint reaching 0.7 m past the AGV's front whose visible part is the AGV's body (the rest is
    hidden depth the adapter added) is the machine itself: no reason."""
    blob = box("blob", -0.5, -0.3, 1.2, 0.3, visible=[[-0.5, -0.3], [0.5, -0.3], [0.5, 0.3], [-0.5, 0.3]])
    _, d = once(agv_cell(), objects={"cam1": [blob]})
    assert d.demand == Severity.SAFE and about(d, "cam1/blob") == set(), d.reasons


@pytest.mark.parametrize("cls,flag", [("human", False), ("unknown", True)])
def test_a_detection_with_human_evidence_on_the_machine_is_a_merge_never_the_machine(cls, flag):
    """H4: a detection carrying human evidence is never the machine itself: the class human alone, or the
    adapter's human-evidence flag alone on an unclassified blob. On the AGV's own body it is a merge: STOP."""
    blob = box("blob", -0.5, -0.3, 0.5, 0.3, cls=cls, human_evidence=flag)
    _, d = once(agv_cell(), objects={"cam1": [blob]})
    assert d.demand == Severity.STOP and about(d, "cam1/blob") == {"MERGED_DETECTION"}, d.reasons


@pytest.mark.parametrize("cls,demand,pairs", [
    ("vehicle", Severity.STOP, "warningxstop,warningxwarning"),
    ("unknown", Severity.SAFE, None),
])
def test_a_vehicles_class_margin_enlarges_its_layers(cls, demand, pairs):
    """T2: a class margin only enlarges an object's layers. The AGV's warning layer reaches 5.1 m ahead
    (tests/kernel/seed_cells.py). An object 7.4 m ahead: unclassified, its layers reach 0.8 m (stop) and 1.8 m
    (warning) towards the AGV, to 6.6 and 5.6 m: apart from every machine layer (SAFE). A vehicle's stop layer
    reaches 0.8 + 2.0 m, to 4.6 m, and its warning layer 3.8 m, to 3.6 m: both meet the warning layer and neither
    the stop layer (2.8 m): warning x stop, STOP."""
    _, d = once(agv_cell(), objects={"cam1": [box("v", 7.4, -0.3, 8.0, 0.3, cls=cls)]})
    assert d.demand == demand, d.reasons
    detail = {r.detail for r in d.reasons if r.subject == "cam1/v"}
    assert detail == ({pairs} if pairs else set()), d.reasons


# --- what every source reports (C2, F2, overspeed) ---------------------------------------------------------------

@pytest.mark.parametrize("speed,overspeed", [(0.5, True), (0.01, False)])
def test_a_machine_reporting_more_than_the_standstill_tolerance_while_stopped_is_overspeed(speed, overspeed):
    """Overspeed: before any reset the arbiter permits no speed; a stopped machine may report up to its standstill
    tolerance (docs/CONFIG.md: default 0.02 m/s). 0.5 m/s is overspeed (STOP), 0.01 m/s is not."""
    _, d = once(agv_cell(), agv=(0.0, 0.0, 0.0, speed))
    assert ("OVERSPEED" in about(d, "machine")) is overspeed, d.reasons


def test_without_a_machine_table_no_standstill_tolerance_is_granted():
    """Overspeed in the zones profile: a machine source may report its state, but nothing configures a standstill
    tolerance there (no [machine]) and the permitted speed of a fixed robot is 0: a reported 0.01 m/s, within a
    mobile machine's default tolerance, is overspeed (an incomplete configuration reads as danger)."""
    cfg = CellConfig.from_toml(zones_text() + hmac_source("robot", "machine", AGV_KEY_HEX))
    _, d = once(cfg, agv=(0.0, 0.0, 0.0, 0.01))
    assert "OVERSPEED" in about(d, "machine"), d.reasons
    _, still = once(cfg, agv=(0.0, 0.0, 0.0, 0.0))
    assert "OVERSPEED" not in still.reason_names(), still.reasons


def test_a_source_never_heard_is_lost():
    """C2: a required source that never sent a claim is lost (INTERLOCK); the other sources are measured as
    usual."""
    _, d = once(zones_cell(gate=True), silent={"gate"})
    assert about(d, "gate") == {"SOURCE_LOST"} and d.demand == Severity.INTERLOCK, d.reasons


@pytest.mark.parametrize("count,objects,error", [
    (1, [disc("o", 5.5, 5.5, 0.1)], False),                     # an unclassified object may be the counted person
    (1, [person("p", 5.5, 5.5)], False),                        # a human is one
    (1, [disc("v", 5.5, 5.5, 0.1, cls="vehicle")], True),       # a vehicle is none
    (2, [disc("o", 5.5, 5.5, 0.1)], True),                      # two counted, one seen
    (0, [], False),
])
def test_a_people_count_above_the_persons_seen_is_an_error(count, objects, error):
    """F2: a fresh gate's count above the persons seen is a people count error. Humans and unclassified objects
    count as persons, a labelled vehicle does not; the objects here lie outside both zones (5.5, 5.5), so nothing
    else is demanded of them."""
    _, d = once(zones_cell(gate=True), objects={"cam1": objects}, count=count)
    assert ("PEOPLE_COUNT_ERROR" in d.reason_names()) is error, d.reasons
    assert about(d, "cam1/o") == about(d, "cam1/p") == about(d, "cam1/v") == set(), d.reasons


def test_a_clock_going_backwards_is_a_clock_fault():
    """M1: a decide whose now lies before the largest now seen is a clock fault: INTERLOCK, reason about the
    clock."""
    cell, d = once(zones_cell())
    assert "CLOCK_BACKWARDS" not in d.reason_names()
    back = cell.arb.decide(cell.now - 10 * MS)
    assert about(back, "clock") == {"CLOCK_BACKWARDS"} and back.demand == Severity.INTERLOCK, back.reasons


# --- detections of every object source (F1, H1, T1) ----------------------------------------------------------------

def test_a_person_detectors_detection_is_an_object():
    """F1: danger from any source is danger. A person the person detector sees in the warning zone (3.9 m from the
    robot, the zone 3.2 .. 4.5 m), which the camera does not report, is an object there: WARN."""
    _, d = once(zones_cell(person_detector=True), objects={"hog": [person("p", 3.9, 0.0)]})
    assert d.demand == Severity.WARN and about(d, "hog/p") == {"OVERLAP"}, d.reasons


def test_the_cells_an_object_occupies_count_as_occupied_by_it():
    """T1: the cells attributed to an object (its shadow) count as occupied by it. A small object outside both
    zones (5.5, 5.5) whose cells include one in the warning zone (around (4.0, 0.1)) meets the warning zone: WARN."""
    cfg = zones_cell()
    obj = disc("o", 5.5, 5.5, 0.1, cells=format_mask(cell_bit(cfg, 5.5, 5.5) | cell_bit(cfg, 4.0, 0.1)))
    _, d = once(cfg, objects={"cam1": [obj]})
    assert d.demand == Severity.WARN and about(d, "cam1/o") == {"OVERLAP"}, d.reasons
    _, alone = once(cfg, objects={"cam1": [disc("o", 5.5, 5.5, 0.1)]})
    assert alone.demand == Severity.SAFE, alone.reasons


# --- unobserved cells (V1) ---------------------------------------------------------------------------------------

def test_cells_observed_by_either_of_two_cameras_are_observed():
    """V1: a watched cell is unobserved only if no source observes it. Two cameras, each observing one half of the
    floor (x < 0 and x >= 0), observe all of it together: nothing is unobserved (SAFE)."""
    cfg = zones_cell(cam2=True)
    left = sum(1 << i for i in range(cfg.grid.ncells) if cfg.grid.cell_bounds(i)[2] <= 0.0)
    right = cfg.grid.full_mask & ~left
    assert left and right
    _, d = once(cfg, coverage={"cam1": left, "cam2": right})
    assert d.demand == Severity.SAFE and "UNOBSERVED" not in d.reason_names(), d.reasons
    _, half = once(cfg, coverage={"cam1": left, "cam2": left})
    assert "UNOBSERVED" in half.reason_names(), half.reasons


def test_a_cell_outside_every_zone_is_not_watched_so_a_rezero_is_accepted():
    """V1, F2: the watched cells are those of the outermost zone. The floor's corner cell (-6 .. -5.75, 8.3 m from
    the robot) is outside the 4.5 m warning zone: with only that cell unobserved and no object, the cell is
    observed empty and a re-zero of the count is accepted; with a warning-zone cell unobserved, refused."""
    cfg = zones_cell(gate=True)
    cell, d = once(cfg, coverage={"cam1": cfg.grid.full_mask & ~cell_bit(cfg, -5.9, -5.9)})
    assert d.demand == Severity.SAFE, d.reasons
    assert rezero(cell).reason == Reason.ACCEPTED
    cell, d = once(cfg, coverage={"cam1": cfg.grid.full_mask & ~cell_bit(cfg, 4.0, 0.1)})
    assert rezero(cell).reason == Reason.REZERO_REFUSED


# --- a masked working volume (zones profile, T3, V1) ---------------------------------------------------------------

def masked_cell(mask: bool = True) -> CellConfig:
    """Seed 001's cell with a 1.0 m masked working volume about the robot; the danger zone (4.2 m) contains the mask
    grown by S = 2.96 m (Z1)."""
    return zones_cell(danger=4.2, warning=5.5, mask=1.0 if mask else None)


def test_the_robot_seen_inside_its_masked_volume_is_the_machine_itself():
    """T3 (zones profile): the masked envelope is the machine's own area. The robot's arm seen as a 0.5 m disc
    about the robot's base lies inside the 1.0 m mask: the machine itself, no object (SAFE). Without the mask the
    same detection is an object in the danger zone (STOP)."""
    arm = disc("arm", 0.0, 0.0, 0.5)
    _, d = once(masked_cell(), objects={"cam1": [arm]})
    assert d.demand == Severity.SAFE and about(d, "cam1/arm") == set(), d.reasons
    _, plain = once(masked_cell(mask=False), objects={"cam1": [arm]})
    assert plain.demand == Severity.STOP and about(plain, "cam1/arm") == {"OVERLAP"}, plain.reasons


def test_the_cells_inside_the_masked_volume_are_not_watched():
    """V1 (zones profile): the watched cells are the outermost zone's less the cells wholly inside the mask. The four
    cells about the origin (x, y in -0.25 .. 0.25, corners 0.35 m from it) lie inside the 1.0 m mask: the camera
    not observing them (the robot occludes them) leaves nothing unobserved (SAFE). Without the mask they are
    danger-zone cells nobody observes: STOP."""
    hidden = sum(cell_bit(masked_cell(), x, y) for x in (-0.1, 0.1) for y in (-0.1, 0.1))
    for mask, demand in ((True, Severity.SAFE), (False, Severity.STOP)):
        cfg = masked_cell(mask)
        _, d = once(cfg, coverage={"cam1": cfg.grid.full_mask & ~hidden})
        assert d.demand == demand, (mask, d.reasons)


# --- the mobile machine's floor shadow (H4, V1) -------------------------------------------------------------------

# The cell x 0.75 .. 1.0, y 0 .. 0.25: beyond the AGV's front (x 0.5) but inside its floor shadow from the camera
# at (-3, 0), 3 m up: a 0.5 m tall body's top outline is scaled by k = 3 / 2.5 = 1.2 about the camera, so the shadow
# reaches x -3 + 1.2 x 3.5 = 1.2, and at x = 1.0 |y| up to 0.36.
SHADOW_CELL = (0.8, 0.1)
# The cell x 3.0 .. 3.25, y 0 .. 0.25: inside the AGV's warning layer (5.1 m ahead), far outside its shadow.
FAR_CELL = (3.1, 0.1)


def shadow_cell(machine_height: float, gate: bool = False, cam2: bool = False) -> CellConfig:
    """seed_cells' AGV cell with its camera at (-3, 0), 3 m above the floor, the machine's height given; a gate, and
    a second camera at (3, 0) without a mounting height (allowed only for a machine lower than the smallest
    person), if asked."""
    text = blockade_text(max_yaw_rate_rps=STRAIGHT)
    text = text.replace('id = "cam1"\nrole = "depth"\n',
                        'id = "cam1"\nrole = "depth"\norigin = [-3.0, 0.0]\nheight_m = 3.0\n', 1)
    text = text.replace("[machine]\n", f"[machine]\nheight_m = {machine_height}\n")
    if cam2:
        text += '\n[[sources]]\nid = "cam2"\nrole = "depth"\nintegrity = "crc32"\norigin = [3.0, 0.0]\n' + IN_PROCESS
    if gate:
        text += hmac_source("gate", "gate", GATE_KEY_HEX)
    return CellConfig.from_toml(text)


def test_a_low_machines_floor_shadow_is_the_machine_but_not_observed_floor():
    """H4, V1: the floor the 0.5 m AGV hides from the camera is attributed to the machine (0.5 m is lower than the
    smallest person, 1.0 m by default): nothing unknown stands there, whatever the camera's coverage says (SAFE,
    no reason). But it is not observed floor: the cell is not observed empty, and a re-zero is refused (F2)."""
    cfg = shadow_cell(0.5, gate=True)
    for coverage in (cfg.grid.full_mask, cfg.grid.full_mask & ~cell_bit(cfg, *SHADOW_CELL)):
        cell, d = once(cfg, coverage={"cam1": coverage})
        assert d.demand == Severity.SAFE and "UNOBSERVED" not in d.reason_names(), d.reasons
    assert rezero(cell).reason == Reason.REZERO_REFUSED


def test_a_tall_machines_floor_shadow_stays_unknown():
    """H4, V1: a 1.2 m machine is not lower than the smallest person (1.0 m): a person may stand wholly in the floor
    it hides from the camera, so those cells stay unknown even though the camera reports them observed (its view
    ended on the machine): the machine's shadow is an unknown object on the machine itself, STOP."""
    _, d = once(shadow_cell(1.2))
    assert d.demand == Severity.STOP and about(d, MACHINE_SHADOW) == {"UNOBSERVED"}, d.reasons


def test_floor_another_camera_observes_is_observed_despite_the_machines_shadow():
    """H4, V1, F2: the cells the AGV hides from the first camera are observed by a second camera at (3, 0) (its
    coverage the whole floor, no mounting height): nothing is unobserved, no object is seen, so the cell is
    observed empty and a re-zero is accepted."""
    cell, d = once(shadow_cell(0.5, gate=True, cam2=True))
    assert d.demand == Severity.SAFE and "UNOBSERVED" not in d.reason_names(), d.reasons
    assert rezero(cell).reason == Reason.ACCEPTED


@pytest.mark.parametrize("machine_height", [0.5, 1.2])
def test_the_machine_shadow_region_holds_only_the_cells_the_shadow_accounts_for(machine_height):
    """V1, H4 (``unknown_regions``): the unobserved cells the floor shadow accounts for form the machine-shadow
    region; the rest are the plain unobserved region. With the camera observing everything but FAR_CELL (in the
    warning layer, outside the shadow), the plain region is exactly that cell, and the machine-shadow region holds
    the shadow's SHADOW_CELL but not FAR_CELL: the two regions share no cell."""
    cfg = shadow_cell(machine_height)
    cell = Cell(cfg, coverage={"cam1": cfg.grid.full_mask & ~cell_bit(cfg, *FAR_CELL)})
    cell.now = 50 * MS
    cell.send_all()
    _, _, _, regions = measure(cfg, cell.arb.geometry, cell.arb._context(cell.now))
    masks = dict(regions)
    assert set(masks) == {"unobserved", MACHINE_SHADOW}
    assert masks["unobserved"] == cell_bit(cfg, *FAR_CELL)
    assert masks[MACHINE_SHADOW] & cell_bit(cfg, *SHADOW_CELL)
    assert masks[MACHINE_SHADOW] & masks["unobserved"] == 0


# --- exceptions (H1, H2, H3): seed 001 Algorithm 2, a trolley in the warning zone, the HOG detector -------------

def alg2(*specs: ExceptionSpec, warning: float = 4.5, cam2: bool = False) -> CellConfig:
    return zones_cell(rtls=True, person_detector=True, exceptions=specs or (ExceptionSpec(),), warning=warning,
                      cam2=cam2)


def trolley_scene(**scene) -> dict:
    """The 0.8 m x 0.6 m trolley at (3.9, 0), x 3.5 .. 4.3, wholly in the warning zone (3.2 .. 4.5 m), its tag read
    at its centre; the HOG detector observes the whole floor (so it covers the trolley, H3) and sees nobody."""
    scene.setdefault("objects", {})
    scene["objects"].setdefault("cam1", []).insert(0, trolley("trolley", 3.9, 0.0))
    scene.setdefault("tags", [(TROLLEY_TAG, 3.9, 0.0, 0.15)])
    return scene


def test_a_covered_trolley_in_its_zone_is_exempt_and_stays_exempt():
    """H2, H3: a tagged trolley in a zone its exception allows, inside its envelope (half diagonal 0.5 m <= 0.8 m),
    covered by a fresh person detector and alone: exempt (SAFE), and still exempt at the next decision, well within
    its maximum duration (10 s)."""
    cell = Cell(alg2(), **trolley_scene())
    for _ in range(2):
        d = cell.step()
        assert d.demand == Severity.SAFE and about(d, "cam1/trolley") == {"EXCEPTION_GRANTED"}, d.reasons


def test_an_object_too_large_for_the_envelope_gets_no_exception():
    """H2: an exempt object must fit its envelope, a disc about its centroid. A 0.6 m x 2.0 m trolley (x 3.6 .. 4.2,
    y -1 .. 1: corners 3.73 .. 4.32 m from the robot, in the warning zone) needs hypot(0.3, 1.0) = 1.04 m: no
    exception within 0.8 m (a plain object in the warning zone, WARN), exempt within 1.1 m."""
    long = box("trolley", 3.6, -1.0, 4.2, 1.0)
    for radius, exempt in ((0.8, False), (1.1, True)):
        _, d = once(alg2(ExceptionSpec(envelope_radius_m=radius)), objects={"cam1": [long]},
                    tags=[(TROLLEY_TAG, 3.9, 0.0, 0.15)])
        assert about(d, "cam1/trolley") == ({"EXCEPTION_GRANTED"} if exempt else {"OVERLAP"}), (radius, d.reasons)


@pytest.mark.parametrize("gap,exempt", [(1.3, True), (0.9, False)])
def test_a_person_beyond_the_zones_cancels_the_exception_only_within_the_stop_layer_distance(gap, exempt):
    """H1: a person alongside the trolley cancels its exception; alongside is within the human stop-layer distance
    K x T = 1.6 m/s x 0.67 s = 1.07 m. A person (seen by the camera, unclassified, and by the HOG detector, as a
    human) outside both zones, ``gap`` beyond the trolley's far side (x 4.3): 1.3 m is not alongside, the trolley
    stays exempt; 0.9 m is, and the exception is cancelled for a person near. The person's detection overlaps
    nothing of the trolley, so the trolley itself carries no human evidence."""
    x0 = 4.3 + gap
    seen = box("p", x0, -0.2, x0 + 0.35, 0.2)
    cfg = alg2()
    _, d = once(cfg, **trolley_scene(objects={"cam1": [seen], "hog": [box("p", x0, -0.2, x0 + 0.35, 0.2,
                                                                          cls="human")]}))
    want = {"EXCEPTION_GRANTED"} if exempt else {"EXCEPTION_CANCELLED_PERSON_NEAR", "OVERLAP"}
    assert about(d, "cam1/trolley") == want, d.reasons
    assert about(d, "cam1/p") == about(d, "hog/p") == set(), d.reasons     # outside both zones


def test_a_person_detection_on_the_trolley_gives_it_human_evidence_until_it_leaves():
    """H1: human evidence from any source: the HOG detector seeing a person where the camera sees the trolley gives
    the trolley itself human evidence: its exception is cancelled for a human (not merely for a person near). A tag
    matched to a human loses its exception until it has been outside every zone for the hold time (1 s): when the
    person is gone the trolley is a plain object in the warning zone (WARN); after 1.1 s outside the zones and back
    in the warning zone it is exempt again."""
    cell = Cell(alg2(), **trolley_scene(objects={"hog": [person("p", 3.9, 0.0)]}))
    d = cell.step()
    no_internal_error(d)
    assert about(d, "cam1/trolley") == {"EXCEPTION_CANCELLED_HUMAN", "OVERLAP"}, d.reasons
    cell.objects["hog"] = []
    d = cell.step()
    assert about(d, "cam1/trolley") == {"OVERLAP"} and d.demand == Severity.WARN, d.reasons
    cell.objects["cam1"] = [trolley("trolley", 5.3, 0.0)]          # x 4.9 .. 5.7: outside the 4.5 m zone
    cell.tags = [(TROLLEY_TAG, 5.3, 0.0, 0.15)]
    cell.run(1100)
    cell.objects["cam1"] = [trolley("trolley", 3.9, 0.0)]
    cell.tags = [(TROLLEY_TAG, 3.9, 0.0, 0.15)]
    d = cell.step()
    assert about(d, "cam1/trolley") == {"EXCEPTION_GRANTED"} and d.demand == Severity.SAFE, d.reasons


def two_reader_cell() -> CellConfig:
    return CellConfig.from_toml(zones_text(rtls=True, person_detector=True, exceptions=(ExceptionSpec(),))
                                + hmac_source("rtls2", "rtls", RTLS_KEY_HEX))


@pytest.mark.parametrize("newer_at_trolley", ["rtls", "rtls2"])
def test_the_newest_reading_of_a_tag_over_every_reader_is_used(newer_at_trolley):
    """H2 (``newest_tags``): two RTLS readers report the trolley's tag, one 100 ms later than the other. The newer
    reading is the tag's position: where it lies at the trolley, the trolley is exempt; where the newer reading
    lies on the other side of the robot (-3.9, 0), the older one at the trolley is not used: no exception (WARN).
    Both ways round, whichever reader is configured first."""
    cfg = two_reader_cell()
    for newer_here, exempt in ((True, True), (False, False)):
        cell = Cell(cfg, objects={"cam1": [trolley("trolley", 3.9, 0.0)]})
        cell.now = 1000 * MS
        cell.silent = {"rtls", "rtls2"}
        cell.send_all()
        newer, older = newer_at_trolley, ({"rtls", "rtls2"} - {newer_at_trolley}).pop()
        at_trolley, away = (TROLLEY_TAG, 3.9, 0.0, 0.15), (TROLLEY_TAG, -3.9, 0.0, 0.15)
        for source, t, reading in ((older, cell.now - 100 * MS, away if newer_here else at_trolley),
                                   (newer, cell.now, at_trolley if newer_here else away)):
            dev = cell.devices[source]
            dev.seq += 1
            claim = wire.seal(wire.tags_claim(source, 0, dev.seq, t, [reading]), "hmac", bytes.fromhex(RTLS_KEY_HEX))
            assert cell.arb.submit(claim, cell.now).accepted
        d = cell.arb.decide(cell.now)
        no_internal_error(d)
        assert about(d, "cam1/trolley") == ({"EXCEPTION_GRANTED"} if exempt else {"OVERLAP"}), d.reasons


def three_camera_cell() -> CellConfig:
    """Algorithm 2 with the warning zone reaching 9 m (the whole floor watched) and three cameras."""
    text = zones_text(warning=9.0, rtls=True, person_detector=True, cam2=True, exceptions=(ExceptionSpec(),))
    text += '\n[[sources]]\nid = "cam3"\nrole = "depth"\nintegrity = "crc32"\norigin = [5.5, 0.0]\n' + IN_PROCESS
    return CellConfig.from_toml(text)


@pytest.mark.parametrize("observer", ["cam2", "cam3", None])
def test_a_trolleys_shadow_beyond_its_allowance_is_unknown_unless_another_camera_observes_it(observer):
    """V1, H2: the cells a trolley's detection claims beyond its shadow allowance (envelope 0.8 + allowance 0.5 =
    1.3 m about its centroid) count as unobserved unless another depth camera observes them. The cell x 5.25 ..
    5.5, y 0 .. 0.25 behind the trolley (its nearest corner 1.35 m from the centroid (3.9, 0)) is claimed by the
    trolley (its camera sees it occluded): observed by either of the two other cameras, the trolley is exempt; by
    neither, that cell is an unknown object in the warning zone, which cancels the exception (WARN)."""
    cfg = three_camera_cell()
    behind = cell_bit(cfg, 5.4, 0.1)
    own = cfg.grid.mask_of(Shape.rectangle(3.5, -0.3, 4.3, 0.3))                 # the trolley's own cells
    coverage = {"cam1": cfg.grid.full_mask, "cam2": cfg.grid.full_mask & ~behind, "cam3": cfg.grid.full_mask & ~behind}
    if observer:
        coverage[observer] = cfg.grid.full_mask
    seen = trolley("trolley", 3.9, 0.0, cells=format_mask(own | behind))
    _, d = once(cfg, objects={"cam1": [seen]}, coverage=coverage, tags=[(TROLLEY_TAG, 3.9, 0.0, 0.15)])
    if observer:
        assert about(d, "cam1/trolley") == {"EXCEPTION_GRANTED"} and d.demand == Severity.SAFE, d.reasons
    else:
        assert "EXCEPTION_GRANTED" not in d.reason_names() and d.demand == Severity.WARN, d.reasons
        assert about(d, "shadow:cam1/trolley") == {"UNOBSERVED"}, d.reasons

