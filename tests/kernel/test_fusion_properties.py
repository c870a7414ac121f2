"""F1 / F2 (seed 000 §3.4 and §4, DESIGN §3 "Fusion and counts"), as properties over random scenes.

F1: danger from any source is danger; more evidence of objects or of people never makes a decision less severe
(state, speed and energy permit compared). The one allowed exception is F2's people count: a newly seen person can
account for a counted one, so the monotonicity properties run without count sources, and the count rule is tested
on its own: a count above the persons seen gives at least WARN, "people count error", configurably STOP.
"""
import copy
import functools
import math

import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from kernel import Severity
from models.geometry import Shape
from tests.kernel.seed_cells import TROLLEY_TAG, alg2_cell, box, disc, person, started, trolley, zones_cell

SETTINGS = settings(max_examples=150, deadline=None, suppress_health_check=[HealthCheck.too_slow])

coord = st.floats(-5.4, 5.4, allow_nan=False).map(lambda v: round(v, 2))
size = st.floats(0.1, 0.5).map(lambda v: round(v, 2))
classes = st.sampled_from(["unknown", "human", "vehicle", "machine"])
# Most objects land around the zones' edges (2.8 .. 5.6 m from the robot), where exceptions and WARN happen.
def ring_at(lo: float, hi: float):
    return st.tuples(st.floats(lo, hi), st.floats(0.0, 6.28)).map(
        lambda ra: (round(max(min(ra[0] * math.cos(ra[1]), 5.4), -5.4), 2),
                    round(max(min(ra[0] * math.sin(ra[1]), 5.4), -5.4), 2)))


ring = ring_at(2.8, 5.6)
warning_ring = ring_at(3.7, 4.4)   # a trolley centred here has its body in the warning zone


@st.composite
def blobs(draw, prefix="o"):
    n = draw(st.integers(0, 3))
    out = []
    for i in range(n):
        kind = draw(st.sampled_from(["disc", "trolley", "trolley"]))
        x, y = draw(ring) if draw(st.integers(0, 3)) else (draw(coord), draw(coord))
        if kind == "trolley":
            x, y = draw(warning_ring) if draw(st.integers(0, 2)) else (x, y)
            out.append(trolley(f"{prefix}{i}", x, y, cls=draw(st.sampled_from(["unknown", "unknown", "vehicle",
                                                                                "human"])),
                               human_evidence=draw(st.integers(0, 3)) == 0))
        else:
            out.append(disc(f"{prefix}{i}", x, y, draw(size), draw(classes), human_evidence=draw(st.booleans())))
    return out


@st.composite
def scenes(draw):
    objs = draw(blobs())
    tags = []
    if draw(st.integers(0, 3)):
        if objs and draw(st.integers(0, 3)):
            o = draw(st.sampled_from(objs))
            xs = [p[0] for p in o["footprint"]]
            ys = [p[1] for p in o["footprint"]]
            tags = [(TROLLEY_TAG, sum(xs) / len(xs), sum(ys) / len(ys), 0.15)]
        else:
            tags = [(TROLLEY_TAG, draw(coord), draw(coord), 0.15)]
    hog = [disc(f"h{i}", *draw(ring), 0.3) for i in range(draw(st.integers(0, 1)))]
    hole = None
    if not draw(st.integers(0, 3)):
        x, y = draw(coord), draw(coord)
        hole = (x, y, x + draw(size) * 2, y + draw(size) * 2)
    return {"cam1": objs, "hog": hog, "tags": tags, "hole": hole}


@st.composite
def additions(draw):
    """One more piece of evidence: an object, a person detection, or human evidence on an object seen."""
    what = draw(st.sampled_from(["object", "person", "detection", "evidence"]))
    if what == "object":
        return what, draw(blobs("extra"))[:1] or [disc("extra0", draw(coord), draw(coord), draw(size))]
    if what == "person":
        return what, [person("extra-p", *draw(ring))]
    if what == "detection":
        return what, [disc("extra-h", *draw(ring), 0.3)]
    return what, draw(st.integers(0, 3))


@functools.lru_cache(maxsize=None)
def base(kind: str):
    if kind == "alg2":
        return started(alg2_cell())
    return started(zones_cell(cam2=True))


def decide(kind: str, scene: dict, cam2: list | None = None):
    cell = copy.deepcopy(base(kind))
    cell.objects["cam1"] = scene["cam1"]
    if "hog" in cell.objects:
        cell.objects["hog"] = scene["hog"]
        cell.tags = scene["tags"]
    if cam2 is not None:
        cell.objects["cam2"] = cam2
    if scene.get("hole"):
        cell.coverage["cam1"] = cell.cfg.grid.full_mask & ~cell.mask(Shape.rectangle(*scene["hole"]))
    return cell.step()


def at_least_as_strict(stricter, looser) -> bool:
    return (stricter.state >= looser.state and stricter.speed <= looser.speed
            and (looser.energy or not stricter.energy))


def with_addition(scene: dict, addition) -> dict:
    what, value = addition
    out = copy.deepcopy(scene)
    if what in ("object", "person"):
        out["cam1"] = out["cam1"] + value
    elif what == "detection":
        out["hog"] = out["hog"] + value
    elif out["cam1"]:
        out["cam1"][value % len(out["cam1"])]["human_evidence"] = True
    return out


@SETTINGS
@given(scenes(), additions())
def test_more_evidence_is_never_less_severe(scene, addition):
    """F1 with exceptions, tags and a person detector in play (seed 001 Algorithm 2 cell, no count source)."""
    before = decide("alg2", scene)
    after = decide("alg2", with_addition(scene, addition))
    assert at_least_as_strict(after, before), (addition, before.reasons, after.reasons)


@SETTINGS
@given(scenes(), scenes())
def test_danger_from_any_of_two_sources_is_danger(a, b):
    """F1 (seed 000 §4: OR is safer than AND): with both cameras reporting, the decision is at least as strict as
    with either one's objects alone, the other reporting clear."""
    both = decide("two", a, cam2=b["cam1"])
    only_a = decide("two", a, cam2=[])
    only_b = decide("two", dict(a, cam1=[]), cam2=b["cam1"])
    assert at_least_as_strict(both, only_a) and at_least_as_strict(both, only_b)


def test_one_camera_sees_a_person_in_danger_the_other_nothing():
    for cam1, cam2 in (([person("p", 2.0, 0.0)], []), ([], [person("p", 2.0, 0.0)])):
        decision = decide("two", {"cam1": cam1, "hog": [], "tags": []}, cam2=cam2)
        assert decision.state == Severity.STOP and decision.energy is False


# --- F2: the people count ------------------------------------------------------------------------------------------

def count_cell(**kw):
    return started(zones_cell(gate=True, **kw))


def test_count_above_the_persons_seen_is_a_people_count_error():
    cell = count_cell()
    cell.count = 2
    cell.objects["cam1"] = [person("p", -5.0, 5.0)]          # one person seen, outside every zone
    decision = cell.step()
    assert decision.state == Severity.WARN and "PEOPLE_COUNT_ERROR" in decision.reason_names()
    cell.objects["cam1"].append(person("q", 5.0, -5.0))     # the second person is found: accounted for
    assert cell.step().state == Severity.SAFE


def test_count_error_severity_configurable_to_stop():
    cell = count_cell(count_error="STOP")
    cell.count = 1
    decision = cell.step()
    assert decision.state == Severity.STOP and "PEOPLE_COUNT_ERROR" in decision.reason_names()


def test_count_equal_to_persons_seen_is_no_error():
    cell = count_cell()
    cell.count = 1
    cell.objects["cam1"] = [person("p", -5.0, 5.0)]
    decision = cell.step()
    assert decision.state == Severity.SAFE and "PEOPLE_COUNT_ERROR" not in decision.reason_names()


def test_a_vehicle_does_not_account_for_a_counted_person():
    """DESIGN §3: the count is compared with "the humans and possible persons seen"; a possible person is an
    unclassified object. A blob labelled vehicle (or machine) is neither, so one counted person with only a vehicle
    in sight is unaccounted for."""
    for cls in ("vehicle", "machine"):
        cell = count_cell()
        cell.count = 1
        cell.objects["cam1"] = [trolley("cart", -5.0, 5.0, cls=cls)]
        decision = cell.step()
        assert decision.state >= Severity.WARN and "PEOPLE_COUNT_ERROR" in decision.reason_names(), (cls, decision)


@SETTINGS
@given(st.integers(0, 5), st.integers(0, 4))
def test_count_rule_against_an_oracle(count, seen):
    """Persons seen outside every zone (so that only the count rule can demand anything): WARN with the reason iff
    the count exceeds them."""
    cell = copy.deepcopy(base_count())
    cell.count = count
    cell.objects["cam1"] = [person(f"p{i}", -5.2 + 0.6 * i, 5.2) for i in range(seen)]
    decision = cell.step()
    error = count > seen
    assert ("PEOPLE_COUNT_ERROR" in decision.reason_names()) == error
    assert decision.state == (Severity.WARN if error else Severity.SAFE)


@functools.lru_cache(maxsize=None)
def base_count():
    return count_cell()


def test_an_unclassified_object_may_account_for_a_counted_person():
    """DESIGN §3 / F2: a possible person is an unclassified object, so one counted person and one unknown blob in
    sight is no count error."""
    cell = count_cell()
    cell.count = 1
    cell.objects["cam1"] = [disc("blob", -5.0, 5.0, 0.25)]
    decision = cell.step()
    assert decision.state == Severity.SAFE and "PEOPLE_COUNT_ERROR" not in decision.reason_names(), decision


def test_two_cameras_seeing_the_same_person_account_for_one_counted_person_not_two():
    """F2: the persons seen are the most seen by any one source, since two sources may see the same person. A
    gate counting 2 while both cameras see the same one person is a count error."""
    cell = count_cell(cam2=True)
    cell.count = 2
    cell.objects["cam1"] = [person("p", -5.0, 5.0)]
    cell.objects["cam2"] = [person("p", -5.0, 5.0)]
    decision = cell.step()
    assert decision.state == Severity.WARN and "PEOPLE_COUNT_ERROR" in decision.reason_names(), decision
    cell.count = 1
    assert cell.step().state == Severity.SAFE


def test_a_labelled_vehicle_that_a_person_detector_sees_as_someone_counts_as_a_person():
    """F2 / H1: a detection overlapped by a person detector's detection has human evidence, whatever its label.
    Gate count 2; the depth camera sees a "vehicle" that the person detector sees as someone, and a person
    elsewhere: two persons for the depth camera, so no count error."""
    cell = started(zones_cell(gate=True, person_detector=True))
    cell.count = 2
    cell.objects["cam1"] = [trolley("cart", -5.0, 5.0, cls="vehicle"), person("p", 5.0, -5.0)]
    cell.objects["hog"] = [box("someone", -5.2, 4.8, -4.8, 5.2)]
    decision = cell.step()
    assert decision.state == Severity.SAFE and "PEOPLE_COUNT_ERROR" not in decision.reason_names(), decision
