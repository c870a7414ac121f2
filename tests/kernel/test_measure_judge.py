"""abstract() measures, step judges (DESIGN §4), and the kernel hardening judgements built on it (H4, S3, M1).

Oracles: the design's sentences and the seed cells' geometry worked out by hand in each docstring; the thresholds
that abstract() must not read are changed and its output compared, the step's judgement at their boundaries is
checked against the numbers written here.
"""
from __future__ import annotations

import dataclasses
import math
import re
from pathlib import Path

import pytest

from kernel import Arbiter, CellConfig, Reason, Severity, wire
from kernel.abstract import abstract
from tests.kernel.seed_cells import (AUTOMATIC_RESTART, ExceptionSpec, MS, Cell, alg2_cell, blockade_text, box, disc,
                                     started, trolley, zones_text)

CELLS = Path(__file__).resolve().parents[2] / "workcell" / "cells"


def measured(cell: Cell):
    """The facts abstract() measures for the cell's current claims."""
    return abstract(cell.cfg, cell.arb.geometry, cell.arb._context(cell.now)).facts


def with_thresholds(text: str, **values) -> str:
    """The cell text with thresholds replaced (key = "value" lines, first occurrence of each key)."""
    for key, value in values.items():
        text, n = re.subn(rf"(?m)^{key} = .*$", f"{key} = {value}", text, count=1)
        assert n == 1, key
    return text


# --- abstract() reads no threshold ---------------------------------------------------------------------------------
def scene(cell: Cell):
    """A trolley tagged T-17 in the warning zone, a person in the danger zone, the gate counting two."""
    cell.objects["cam1"] = [trolley("trolley", 0.0, 4.3), disc("person", 2.5, 0.0, 0.2, "human")]
    cell.objects["hog1"] = [disc("p", 2.5, 0.0, 0.2, "human")]
    cell.tags = [("T-17", 0.0, 4.3, 0.1)]


@pytest.mark.parametrize("changed", [
    {"ttl_ms": 150, "loss_timeout_ms": 3000},
    {"hold_ms": 4000},
    {"self_tolerance_m": 0.05},
    {"response_time_ms": 900},                           # the reach K x T ("alongside", H1) of the zones profile
    {"max_duration_ms": 2000},
    {"error_severity": '"STOP"'},
])
def test_abstract_output_is_unchanged_when_thresholds_change(changed):
    """DESIGN §4: abstract() compares nothing with a configured threshold (TTL, loss timeout, hold, tolerance,
    reach, maximum duration, count severity); only the step does. The same claims give the same measured facts."""
    base = zones_text(danger=3.6, warning=4.9, rtls=True, person_detector=True, gate=True, mask=0.54,
                      exceptions=(ExceptionSpec(),), count_error="WARN") + "\n[people]\nresponse_time_ms = 700\n"
    cells = []
    for text in (base, with_thresholds(base, **changed)):
        cell = Cell(CellConfig.from_toml(text))
        scene(cell)
        cell.count = 2
        cell.now = 100 * MS
        cell.send_all()
        cells.append(cell)
    a, b = (measured(c) for c in cells)
    assert a == b
    assert any(o.tag == "T-17" for o in a.objects) and any(o.distances for o in a.objects)


def test_abstract_output_is_unchanged_when_the_blockade_thresholds_change():
    """The same for a mobile machine: TTL, loss timeout, hold, self band and standstill tolerance are the step's."""
    base = blockade_text()
    changed = with_thresholds(base, ttl_ms=120, loss_timeout_ms=2000, hold_ms=3000, self_tolerance_m=0.02)
    changed = changed.replace("[machine]\n", "[machine]\nstandstill_tolerance_mps = 0.05\n")
    facts = []
    for text in (base, changed):
        cell = Cell(CellConfig.from_toml(text), agv=(0.0, 0.0, 0.0, 0.3))
        cell.objects["cam1"] = [box("agv", -0.55, -0.35, 0.55, 0.35), disc("d", 3.0, 0.0, 0.2)]
        cell.now = 100 * MS
        cell.send_all()
        facts.append(measured(cell))
    assert facts[0] == facts[1]


# --- H4: a person is never the machine itself -------------------------------------------------------------------------
def agv_cell(detector: bool = False) -> CellConfig:
    """The bundled AGV cell (self band 0.10 m, H4), automatic restart for these tests, optionally a person
    detector."""
    text = (CELLS / "seed000_agv.toml").read_text()
    text = re.sub(r"(?ms)^\[restart\]\n.*?(?=^\[|\Z)", "", text) + AUTOMATIC_RESTART
    if detector:
        text += ('\n[[sources]]\nid = "hog"\nrole = "person_detector"\nintegrity = "hmac"\n'
                 'key_hex = "0f1e2d3c4b5a69788796a5b4c3d2e1f03b1f0c2d4e5a69788796a5b4c3d2e1f0"\norigin = [4.0, 2.0]\n')
    return CellConfig.from_toml(text)


# The AGV stands at (4.0, 2.0) heading +x: its 0.8 x 0.5 m body spans x 3.6..4.4, y 1.75..2.25.
BESIDE = (3.85, 2.30, 4.15, 2.65)     # a 0.30 x 0.35 m person 0.05 m beside its side (reaches 0.40 m beyond it)
IN_FRONT = (4.42, 1.85, 4.77, 2.15)   # 0.35 x 0.30 m, 2 cm in front of its bumper (reaches 0.37 m beyond it)
AGV_SEEN = (3.57, 1.72, 4.43, 2.28)   # the AGV's own top surface as the ceiling camera sees it, 3 cm of noise


@pytest.mark.parametrize("where,cls,flag", [(BESIDE, "human", False), (IN_FRONT, "unknown", True),
                                            (IN_FRONT, "human", True)])
def test_a_person_beside_or_in_front_of_the_agv_is_a_merge_not_the_agv(where, cls, flag):
    """H4 (issue cases 1-2): a detection labelled human, or carrying the human-evidence flag, 0.05 / 0.02 m from
    the AGV is never the AGV: at worst a merge, object-area overlap, STOP."""
    cell = started(agv_cell(), agv=(4.0, 2.0, 0.0, 0.0))
    cell.objects["ceiling"] = [box("person", *where, cls, **({"human_evidence": True} if flag else {}))]
    d = cell.step()
    assert d.state == Severity.STOP and not d.energy, d.reasons
    assert any(r.reason == Reason.MERGED_DETECTION and r.subject == "ceiling/person" for r in d.reasons), d.reasons


def test_an_unlabelled_blob_overlapping_a_fresh_person_detection_is_a_merge_not_the_agv():
    """H4 (issue case 3): human evidence from overlap with a fresh person detector's detection: the depth blob
    beside the AGV (no label, no flag) is a merge, not the AGV."""
    cell = started(agv_cell(detector=True), agv=(4.0, 2.0, 0.0, 0.0))
    cell.objects["ceiling"] = [box("blob", *BESIDE)]
    cell.objects["hog"] = [box("p", 3.9, 2.35, 4.1, 2.6, "human")]
    d = cell.step()
    assert d.state == Severity.STOP, d.reasons
    assert any(r.reason == Reason.MERGED_DETECTION and r.subject == "ceiling/blob" for r in d.reasons), d.reasons


def test_the_agvs_own_blob_within_the_band_is_still_the_agv():
    """Negative control of H4: the AGV's own blob (its top surface, 3 cm of noise, within the 0.10 m band) without
    any human evidence is the AGV itself (SAFE); so is the same blob when the depth adapter adds hidden depth away
    from the camera (footprint 0.3 m longer) and reports the visible surface beside it: the band is measured on
    what the camera saw."""
    cell = started(agv_cell(), agv=(4.0, 2.0, 0.0, 0.0))
    cell.objects["ceiling"] = [box("blob", *AGV_SEEN)]
    assert cell.step().state == Severity.SAFE
    x0, y0, x1, y1 = AGV_SEEN
    hidden = [[x0, y0], [x1 + 0.3, y0], [x1 + 0.3, y1], [x0, y1]]
    visible = [[x0, y0], [x1, y0], [x1, y1], [x0, y1]]
    cell.objects["ceiling"] = [wire.object_entry("blob", hidden, visible=visible)]
    assert cell.step().state == Severity.SAFE


def test_a_blob_without_evidence_beyond_the_band_is_a_merge():
    """T3 with the 0.10 m band (H4): the unlabelled 0.30 x 0.35 m blob 0.05 m beside the AGV, reaching 0.40 m
    beyond its body, is no longer the AGV itself (it was, inside the former 0.45 m band): a merge, STOP. A blob
    whose visible surface reaches 0.12 m beyond is a merge too; one reaching 0.08 m is the AGV."""
    cell = started(agv_cell(), agv=(4.0, 2.0, 0.0, 0.0))
    cell.objects["ceiling"] = [box("blob", *BESIDE)]
    d = cell.step()
    assert d.state == Severity.STOP and not d.energy, d.reasons
    assert any(r.reason == Reason.MERGED_DETECTION and r.subject == "ceiling/blob" for r in d.reasons), d.reasons
    for beyond, state in ((0.12, Severity.STOP), (0.08, Severity.SAFE)):
        cell = started(agv_cell(), agv=(4.0, 2.0, 0.0, 0.0))
        cell.objects["ceiling"] = [box("blob", 3.6, 1.75, 4.4 + beyond, 2.25)]
        assert cell.step().state == state, (beyond, cell.decisions[-1].reasons)


# --- overspeed with the standstill tolerance -------------------------------------------------------------------------
def test_a_stopped_machine_reporting_a_hundredth_of_a_metre_per_second_is_not_overspeed_and_can_be_reset():
    """DESIGN §3 / issue 11 item 8: in STOP nothing is permitted, but a machine reporting 0.01 m/s (<= the 0.02 m/s
    standstill tolerance) is standing still: no OVERSPEED, so the reset is accepted; 0.03 m/s is OVERSPEED."""
    cfg = CellConfig.from_toml(blockade_text())
    for speed, overspeed in ((0.01, False), (0.03, True)):
        cell = Cell(cfg, agv=(0.0, 0.0, 0.0, speed))
        cell.send_all()
        cell.arb.decide(cell.now)
        assert cell.arb.set_reset_input(True, cell.now + 50 * MS) is True
        d = cell.step()
        assert ("OVERSPEED" in d.reason_names()) is overspeed, d.reasons
        assert d.state == (Severity.INTERLOCK if overspeed else Severity.STOP), d.reasons


# --- M1: clock faults --------------------------------------------------------------------------------------------------
def test_after_a_non_integer_now_a_reset_at_the_largest_now_seen_is_refused():
    """M1 / S2: after any clock fault (here submit with now = None) the reset is refused until now passes the
    largest now seen; a non-int now has its own typed reason."""
    cell = Cell(alg2_cell())
    cell.now = 100 * MS
    cell.send_all()
    cell.arb.decide(cell.now)
    verdict = cell.arb.submit(cell.claim("cam1"), None)
    assert verdict.reason == Reason.CLOCK_NOT_INTEGER
    assert cell.arb.set_reset_input(True, cell.now) is True            # at the largest now seen: not past it
    # The claims sampled at this now are still fresh (age 0): the refusal can only be the clock's. (Sampling times
    # strictly increase per source, C3: a second claim sampled at the same now would be TIME_BACKWARDS.)
    d = cell.arb.decide(cell.now)
    assert d.state == Severity.INTERLOCK and "RESET_REFUSED" in d.reason_names(), d.reasons
    refused = next(r for r in d.reasons if r.reason == Reason.RESET_REFUSED)
    assert "clock fault" in refused.detail, refused
    assert cell.arb.set_reset_input(True, cell.now + MS) is False      # still pressed: no new edge
    cell.arb.set_reset_input(False, cell.now + MS)
    assert cell.arb.set_reset_input(True, cell.now + 2 * MS) is True
    cell.now += 50 * MS
    cell.send_all()
    assert cell.arb.decide(cell.now).state == Severity.STOP


# --- reasons name the configured zone; active exceptions ---------------------------------------------------------
def test_reasons_name_the_configured_zone_not_its_kind():
    """Issue 11 item 10: two zones of the same kind are told apart by their names."""
    text = zones_text().replace('name = "warning"', 'name = "warning-outer"', 1)
    cell = started(CellConfig.from_toml(text))
    cell.objects["cam1"] = [disc("p", 4.0, 0.0, 0.2, "human")]
    d = cell.step()
    assert d.state == Severity.WARN
    assert any(r.reason == Reason.OVERLAP and r.detail == "warning-outerxbody" for r in d.reasons), d.reasons


def test_every_decision_lists_the_active_exceptions_with_zone_and_time_left():
    """DESIGN §3 (IEC 62046 muting lamp): tag, object, zone and time left, in the decision and its JSON."""
    cell = started(alg2_cell())
    cell.objects["cam1"] = [trolley("trolley", 0.0, 4.0)]
    cell.tags = [("T-17", 0.0, 4.0, 0.1)]
    cell.coverage["hog1"] = cell.cfg.grid.full_mask
    first = cell.step()
    assert first.state == Severity.SAFE and "EXCEPTION_GRANTED" in first.reason_names(), first.reasons
    (active,) = first.exceptions
    assert (active.tag, active.object, active.zone) == ("T-17", "cam1/trolley", "warning")
    assert active.time_left_ns == 10_000 * MS
    second = cell.step()
    assert second.exceptions[0].time_left_ns == 10_000 * MS - 50 * MS
    assert second.to_json()["exceptions"] == [{"tag": "T-17", "object": "cam1/trolley", "zone": "warning",
                                               "time_left_ns": 10_000 * MS - 50 * MS}]
    cell.objects["cam1"] = []
    assert cell.step().exceptions == ()


# --- S3: the step-behind case ---------------------------------------------------------------------------------------
@pytest.mark.parametrize("mode", ["manual", "automatic"])
def test_a_person_who_steps_into_the_masked_envelope_restarts_the_robot_only_in_automatic_mode(mode):
    """DESIGN §3 "Restart mode": a person walks into the danger zone (STOP) and on into the robot's masked working
    volume (0.54 m), where the camera's blob lies within the mask: no longer an object (step-behind). Manual: STOP
    until a reset (AWAITING_RESET). Automatic: SAFE after the hold, and every decision says which guarantee the
    integrator's reason withdrew."""
    cell = started(CellConfig.from_toml(zones_text(danger=3.6, warning=4.9, mask=0.54, restart=mode)))
    cell.objects["cam1"] = [disc("p", 2.0, 0.0, 0.2)]
    assert cell.step().state == Severity.STOP
    cell.objects["cam1"] = [disc("p", 0.1, 0.0, 0.15)]     # inside the mask: 0.1 + 0.15 < 0.54
    last = cell.run(cell.cfg.timing.hold_ns // MS + 200)[-1]
    if mode == "manual":
        assert last.state == Severity.STOP and "AWAITING_RESET" in last.reason_names(), last.reasons
        # nothing about the restart is withdrawn (the crc32 camera's masquerade line is the only one listed)
        assert not any("restart" in g or "S3" in g for g in last.withdrawn), last.withdrawn
        assert last.withdrawn == tuple(cell.cfg.withdrawn_guarantees()) and len(last.withdrawn) == 1
    else:
        assert last.state == Severity.SAFE, last.reasons
        assert any("restart" in g and "S3" in g for g in last.withdrawn), last.withdrawn
        assert last.to_json()["withdrawn"] == list(last.withdrawn)


def test_decisions_carry_no_key_material():
    """C4 (keys never leave the configuration): the decision's JSON, now carrying withdrawn guarantees and active
    exceptions, holds no configured key in any form."""
    cfg = alg2_cell(restart="automatic", gate=True)
    keys = [s.key.hex() for s in cfg.sources if s.key]
    assert keys
    cell = started(cfg)
    cell.objects["cam1"] = [trolley("trolley", 0.0, 4.0)]
    cell.tags = [("T-17", 0.0, 4.0, 0.1)]
    text = cell.step().canonical().lower()
    assert not any(k.lower() in text for k in keys)
