"""The scenarios added for seed 001 sc. 1 variants, sc. 2, the tag-replay fault and seed 000 Fig. 8, end to end
(rendered frames -> adapters -> kernel), checked against expectations derived from the scripted geometry."""
import pytest

from workcell import pipeline, scenario
from workcell.replay import replay

PASSING = ["s001_1d_trolley_no_allowance", "fault_tag_replay", "s000_agv_dummy", "s000_agv_dummy_merged",
           "s001_3a_step_behind_manual"]   # its automatic twin runs in `make demo`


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


def test_the_step_behind_twins_differ_only_in_the_restart_mode():
    """S3: s001_3a (manual) and s001_3b (automatic) play one script on one cell; only [restart] differs, and only
    the automatic one withdraws the restart interlock (with seed001.toml's reason)."""
    manual, auto = scenario.load("s001_3a_step_behind_manual"), scenario.load("s001_3b_step_behind_automatic")
    assert manual.world == auto.world and manual.resets == auto.resets == [500]
    strip = lambda d: {k: v for k, v in d.items() if k != "restart"}   # noqa: E731
    assert strip(manual.cell_dict) == strip(auto.cell_dict)
    assert manual.config.restart_mode == "manual" and auto.config.restart_mode == "automatic"
    assert not any("restart" in g for g in manual.config.withdrawn_guarantees())
    assert any(g.startswith("restart: automatic restart withdraws the restart interlock (S3)")
               for g in auto.config.withdrawn_guarantees())


def _decision(state, withdrawn):
    from kernel import Severity
    from kernel.arbiter import Decision
    return Decision(Severity[state], 0.0, False, (), 1, 0, 0, Severity[state], "0" * 64, withdrawn=withdrawn)


@pytest.mark.parametrize("expect,withdrawn,ok", [
    ({"withdrawn": "restart:"}, (("restart: x",), ("restart: x",)), True),
    ({"withdrawn": "restart:"}, (("restart: x",), ()), False),                 # every decision must name it
    ({"withdrawn": "restart:", "all": False}, (("restart: x",), ()), True),    # ... or one, with all = false
    ({"withdrawn_absent": "restart"}, (("source cam1: crc32",), ()), True),
    ({"withdrawn_absent": "restart"}, ((), ("restart: x",)), False),
])
def test_withdrawn_expectations_read_each_decisions_withdrawn_guarantees(expect, withdrawn, ok, tmp_path):
    """The scenario format's `withdrawn` / `withdrawn_absent` keys, evaluated on decisions as the kernel returns
    them (their `withdrawn` field)."""
    text = ('[scenario]\nname = "x"\ncell = "seed001.toml"\nduration_ms = 1000\n[[expect]]\nfrom = "0"\nto = "200"\n'
            + "".join(f"{k} = {str(v).lower() if isinstance(v, bool) else repr(v).replace(chr(39), chr(34))}\n"
                      for k, v in expect.items()))
    path = tmp_path / "x.toml"
    path.write_text(text)
    scen = scenario.load(path)
    decisions = [(0, _decision("STOP", withdrawn[0])), (100, _decision("STOP", withdrawn[1]))]
    (check,) = scenario.evaluate(scen, decisions, scenario.Anchors(scen))
    assert check.ok is ok, check.text


def test_cell_overrides_remove_lists_keys_deleted_before_the_merge(tmp_path):
    """`_remove` in a [cell_overrides] table deletes keys of the cell's table (here the automatic restart's reason,
    which check-config refuses beside mode = "manual")."""
    path = tmp_path / "m.toml"
    path.write_text('[scenario]\nname = "m"\ncell = "seed001.toml"\nduration_ms = 1000\n'
                    '[cell_overrides.restart]\n_remove = ["automatic_reason"]\nmode = "manual"\n')
    scen = scenario.load(path)
    assert scen.cell_dict["restart"] == {"mode": "manual"} and scen.config.automatic_reason == ""
