"""The scenarios added for seed 001 sc. 1 variants, sc. 2, the tag-replay fault and seed 000 Fig. 8, end to end
(rendered frames -> adapters -> kernel), checked against expectations derived from the scripted geometry."""
import pytest

from workcell import pipeline, scenario
from workcell.replay import replay

PASSING = ["s001_1d_trolley_no_allowance", "fault_tag_replay", "s000_agv_dummy", "s000_agv_dummy_merged"]


@pytest.mark.parametrize("name", PASSING)
def test_scenario_meets_its_expectations(name, tmp_path):
    result = pipeline.run(scenario.load(name), tmp_path)
    failed = [c.text for c in result.checks if not c.ok]
    assert not failed, failed
    assert replay(result.log).ok


def test_tag_replay_never_lends_an_exception_on_stale_data(tmp_path):
    scen = scenario.load("fault_tag_replay")
    result = pipeline.run(scen, tmp_path)
    f = scen.faults[0]
    rejected = [r for r in result.rejections if r[1] == "rtls1"]
    assert rejected and all(f["from_ms"] <= t < f["to_ms"] + 100 for t, _, _ in rejected)
    ttl = scen.config.timing.ttl_ns // 1_000_000
    for t, d in result.decisions:
        if f["from_ms"] + ttl + scen.decide_ms <= t < f["to_ms"]:
            assert "EXCEPTION_GRANTED" not in d.reason_names(), t


def test_gap_anchor_comes_from_the_route_geometry():
    scen = scenario.load("s000_agv_dummy")
    # before any decision the AGV stands at its route start: front at 7.4 - 0.4, the dummy's edge at 1.0 + 0.2
    a = scenario.Anchors(scen, {0: scen.world.agv.footprint()})
    from models.geometry import distance
    assert distance(a.footprint("agv", 0), a.footprint("dummy", 0)) == pytest.approx(5.8, abs=1e-6)
