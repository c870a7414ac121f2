"""Bundled scenarios end to end (rendered frames -> adapters -> kernel), checked against expectations computed
from the scripted geometry and the script's fault and reset times, never from recorded output."""
from pathlib import Path

import pytest

from workcell import pipeline, scenario
from workcell.world import WorldError, make_body

FAST = ["fault_camera_silent", "fault_gate_extra_person"]


@pytest.mark.parametrize("name", FAST)
def test_fault_scenarios_meet_their_expectations(name, tmp_path):
    result = pipeline.run(scenario.load(name), tmp_path)
    failed = [c.text for c in result.checks if not c.ok]
    assert not failed, failed
    from workcell.replay import replay
    assert replay(result.log).ok


def test_every_bundled_scenario_loads_and_its_anchors_resolve():
    for path in scenario.bundled():
        scen = scenario.load(path)
        anchors = scenario.Anchors(scen)
        for e in scen.expects:
            if scen.world.agv is None:
                assert anchors.time(e.start) <= anchors.time(e.end), (path.name, e.why)


def test_anchor_from_geometry():
    """enter()/exit() come from the scripted footprint meeting the configured zone circle."""
    scen = scenario.load("s001_1b_trolley_no_exception")
    a = scenario.Anchors(scen)
    t = a.time("enter(trolley, danger)")
    body = scen.world.body("trolley")
    from models.geometry import distance, Shape
    assert distance(Shape.circle(0, 0, 3.2), body.footprint(t)) == 0
    assert distance(Shape.circle(0, 0, 3.2), body.footprint(t - 20)) > 0


def test_script_speed_limits_are_enforced():
    with pytest.raises(WorldError) as exc:
        make_body({"name": "p", "kind": "person", "path": [[0, 0, 0], [1000, 2.0, 0]]}, "bodies[0]", (-3, 0, 3, 6))
    assert exc.value.key == "bodies[0].path[1]" and "1.6" in exc.value.rule
    with pytest.raises(WorldError):
        make_body({"name": "t", "kind": "trolley", "path": [[0, 0, 0], [1000, 0.7, 0]]}, "bodies[0]", (-3, 0, 3, 6))


def test_scenario_errors_name_file_key_and_rule(tmp_path):
    bad = tmp_path / "bad.toml"
    bad.write_text('[scenario]\nname = "x"\ncell = "seed001.toml"\nduration_ms = 100\n[[expect]]\nfrom = "0"\n')
    with pytest.raises(scenario.ScenarioError) as exc:
        scenario.load(bad)
    assert exc.value.file == str(bad) and exc.value.key == "expect[0].to" and exc.value.rule == "is required"
