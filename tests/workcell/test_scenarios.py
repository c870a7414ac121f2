"""Bundled scenarios end to end (rendered frames -> adapters -> kernel), checked against expectations computed
from the scripted geometry and the script's fault and reset times, never from recorded output."""
from pathlib import Path

import pytest

from workcell import pipeline, scenario
from workcell.world import WorldError, make_body

FAST = ["fault_camera_silent", "fault_gate_extra_person", "fault_camera_bumped", "fault_lens_covered"]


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


@pytest.mark.parametrize("fault,key,rule", [
    ({"kind": "freez", "source": "cam1", "from_ms": 1}, "faults[0].kind", "must be one of"),
    ({"kind": "bump", "source": "cam1", "from_ms": 1, "pitch_deg": 2.0}, "faults[0].yaw_deg", "is required"),
    ({"kind": "freeze", "source": "cam1", "from_ms": 1, "tag": "T"}, "faults[0].tag", "unknown key"),
    ({"kind": "cover", "source": "cam1"}, "faults[0].from_ms", "is required"),
])
def test_a_fault_with_an_unknown_kind_or_key_is_refused_not_ignored(tmp_path, fault, key, rule):
    """A typo in [[faults]] must never run a scenario that silently injects nothing."""
    import tomllib
    base = (scenario.SCENARIOS / "fault_lens_covered.toml").read_text()
    data = tomllib.loads(base)
    data["faults"] = [fault]
    path = tmp_path / "broken.toml"
    path.write_text(_to_toml(data))
    with pytest.raises(scenario.ScenarioError) as err:
        scenario.load(path)
    assert err.value.key == key and rule in err.value.rule


def _to_toml(data: dict) -> str:
    """A minimal TOML writer for scenario dicts (tables, arrays of tables, scalars, inline lists)."""
    import json
    lines = []

    def value(v):
        if isinstance(v, bool):
            return "true" if v else "false"
        if isinstance(v, dict):
            return "{ " + ", ".join(f"{k} = {value(x)}" for k, x in v.items()) + " }"
        if isinstance(v, list):
            return "[" + ", ".join(value(x) for x in v) + "]"
        return json.dumps(v)

    def table(prefix, d):
        scalars = {k: v for k, v in d.items() if not isinstance(v, dict) and not _is_tables(v)}
        for k, v in scalars.items():
            lines.append(f"{k} = {value(v)}")
        for k, v in d.items():
            if isinstance(v, dict):
                lines.append(f"[{prefix}{k}]")
                table(f"{prefix}{k}.", v)
            elif _is_tables(v):
                for item in v:
                    lines.append(f"[[{prefix}{k}]]")
                    table(f"{prefix}{k}.", item)
    table("", data)
    return "\n".join(lines) + "\n"


def _is_tables(v) -> bool:
    return isinstance(v, list) and bool(v) and all(isinstance(x, dict) for x in v)
