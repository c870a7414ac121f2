"""Seed 001 §3.4 RTLS adapter and Table 3 tag stream; the kernel's own tag matching (models.tagmatch, used by
kernel.abstract) under Table 3 noise and losses: tag beside a blob, two blobs near one tag, a tag with no blob."""
from __future__ import annotations

import math

import numpy as np
import pytest

from models.geometry import Shape
from models.tagmatch import camera_error_m, match_radius, match_tags
from perception_adapters.rtls import RtlsAdapter, RtlsConfig, RtlsToCell
from tests.perception_adapters.seed001_scenes import GRID, ROOM, adapter, camera
from workcell.sim.depth_camera import person, trolley
from workcell.sim.rtls_stream import TABLE3, Table3Row, TagStream, linear, static

MS = 1_000_000
# The RTLS origin sits in a room corner, its axes turned 90 degrees from the cell's (Algorithm 1 step 2 offsets).
TO_CELL = RtlsToCell.from_reference((4.0, 3.0), (0.0, 0.0), math.pi / 2)


def rtls_of(x: float, y: float) -> tuple[float, float]:
    """Inverse of TO_CELL, written out by hand: cell (x, y) -> RTLS (4 + y, 3 - x)."""
    return (4.0 + y, 3.0 - x)


def test_coordinate_unification_maps_known_points():
    assert np.allclose(TO_CELL.apply(4.0, 3.0), (0.0, 0.0))        # the robot centre, known in both frames
    for x, y in [(1.0, 2.0), (-2.5, 5.0), (0.0, 0.4)]:
        assert np.allclose(TO_CELL.apply(*rtls_of(x, y)), (x, y))


def test_stream_reproduces_table3_rate_loss_and_dispersion():
    for setting, position in [((850, 512), "B"), ((110, 2048), "C")]:
        row = Table3Row.of(setting, position)
        stream = TagStream({"T": static(1.0, 1.0)}, row, seed=3)
        readings = stream.readings_until(60_000 * MS)
        expected = 60 * row.rate_hz * (1 - row.loss_fraction)
        assert abs(len(readings) - expected) <= 0.05 * expected + 5
        xy = np.array([(r.x, r.y) for r in readings])
        assert np.allclose(xy.std(axis=0), row.dispersion_m / 2, rtol=0.1)
    assert TABLE3[(850, 512)]["C"] == (0.20, 35.71, 0.3)


def test_stream_is_deterministic():
    a = TagStream({"T": linear(0, 0, 0.5, 0)}, seed=9).readings_until(2_000 * MS)
    b = TagStream({"T": linear(0, 0, 0.5, 0)}, seed=9).readings_until(2_000 * MS)
    assert a == b


def test_filtered_position_is_within_the_reported_dispersion():
    row = Table3Row.of((850, 512), "C")
    stream = TagStream({"T-PASS": static(*rtls_of(1.0, 2.0))}, row, seed=4)
    rtls = RtlsAdapter("rtls1", TO_CELL, RtlsConfig(dispersion_m=row.dispersion_m), grid=GRID)
    inside = total = 0
    for t in range(200, 10_000, 100):
        rtls.add_readings(stream.readings_until(t * MS))
        claim = rtls.snapshot(t * MS)
        (tag,) = claim["body"]["tags"]
        x, y = tag["position"]
        inside += math.hypot(x - 1.0, y - 2.0) <= tag["dispersion"]
        total += 1
        assert tag["dispersion"] >= row.dispersion_m
    assert inside / total >= 0.99


def test_stale_future_and_broken_readings_are_not_reported():
    rtls = RtlsAdapter("rtls1", TO_CELL, RtlsConfig(max_age_ns=250 * MS))
    rtls.add("T", 100 * MS, 4.0, 3.0)
    rtls.add("U", 900 * MS, 4.0, 3.0)                 # sampled after the snapshot time
    rtls.add("V", 200 * MS, float("nan"), 3.0)
    assert [t["tag"] for t in rtls.snapshot(300 * MS)["body"]["tags"]] == ["T"]
    assert rtls.snapshot(400 * MS)["body"]["tags"] == []            # T is 300 ms old now
    assert rtls.seq == 2


def test_moving_tag_dispersion_covers_the_lag():
    stream = TagStream({"T": linear(*rtls_of(-2.0, 3.0), 0.0, 0.65)}, Table3Row.of((850, 512), "A"), seed=2)
    rtls = RtlsAdapter("rtls1", TO_CELL)
    for t in range(300, 6_000, 100):
        rtls.add_readings(stream.readings_until(t * MS))
        (tag,) = rtls.snapshot(t * MS)["body"]["tags"]
        tx, ty = TO_CELL.apply(*rtls_of(-2.0, 3.0))
        truth = TO_CELL.apply(*(np.array(rtls_of(-2.0, 3.0)) + np.array([0.0, 0.65]) * t / 1000))
        assert math.hypot(tag["position"][0] - truth[0], tag["position"][1] - truth[1]) <= tag["dispersion"] + 0.1


# -- the kernel's matching under Table 3 ------------------------------------------------------------------------------

def kernel_matches(claim, objects, age_s=0.05):
    """What kernel.abstract.match_exception_tags does for one camera (seed001.toml's cam1 error model)."""
    entries = []
    for t in claim["body"]["tags"]:
        x, y = t["position"]
        rng = math.hypot(x - 0.0, y + 0.9)
        entries.append((t["tag"], x, y, match_radius(t["dispersion"], camera_error_m(0.05, 0.01, rng), 0.65, age_s)))
    return match_tags(entries, objects)


@pytest.fixture(scope="module")
def depth_objects():
    """Real depth-adapter footprints: a trolley with a person 1.6 m beside it; two trolleys side by side."""
    rng = np.random.default_rng(8)
    cam = camera()
    ad = adapter(cam, rng, n_reference=1)

    def shapes(scene):
        snap = ad.analyse(cam.render(ROOM, scene, rng).xyz, 0)
        assert len(snap.blobs) == len(scene)
        return [(b.id, Shape.hull(b.footprint, ad.config.footprint_margin_m)) for b in snap.blobs]
    return {"beside": shapes([trolley(-0.6, 3.0), person(1.0, 3.0)]),
            "pair": shapes([trolley(-0.45, 3.5, 0.7, 0.5), trolley(0.45, 3.5, 0.7, 0.5)])}


@pytest.mark.parametrize("setting", [(850, 512), (110, 2048)])
def test_kernel_matching_under_table3_noise(depth_objects, setting):
    row = Table3Row.of(setting, "B")
    stream = TagStream({"T-PASS": static(*rtls_of(-0.6, 3.0)), "T-GHOST": static(*rtls_of(2.5, 0.6))}, row, seed=6)
    pair_stream = TagStream({"T-PAIR": static(*rtls_of(0.0, 3.5))}, row, seed=7)
    rtls = RtlsAdapter("rtls1", TO_CELL, RtlsConfig(dispersion_m=row.dispersion_m, max_age_ns=400 * MS), grid=GRID)
    pair = RtlsAdapter("rtls2", TO_CELL, RtlsConfig(dispersion_m=row.dispersion_m, max_age_ns=400 * MS), grid=GRID)
    beside = depth_objects["beside"]
    trolley_id = min(beside, key=lambda o: o[1].centroid()[0])[0]
    matched = snapshots = 0
    for t in range(500, 20_000, 100):
        rtls.add_readings(stream.readings_until(t * MS))
        pair.add_readings(pair_stream.readings_until(t * MS))
        m = kernel_matches(rtls.snapshot(t * MS), beside)
        assert m.get("T-PASS", trolley_id) == trolley_id            # beside a person: never the person
        assert "T-GHOST" not in m                                    # a tag with no blob matches nothing
        assert kernel_matches(pair.snapshot(t * MS), depth_objects["pair"]) == {}   # ambiguous: no match
        matched += "T-PASS" in m
        snapshots += 1
    # With 850 kbit/s the trolley is identified almost always; at 110 kbit/s (3 Hz, 21 % lost) gaps leave it
    # unmatched more often - no exception then, which is the safe side.
    assert matched / snapshots >= (0.95 if setting == (850, 512) else 0.7)
