"""The soak runs on a recording of this tree's cell (workcell.record.recording_is_current): a cached recording whose
live cell differs from what `record` writes today (one made before the bundled cell gained a key, say) is not used.
Cheap: no frames are rendered."""
from __future__ import annotations

import copy
import json

from benchmarks.soak import SCENARIO, recording_is_current
from workcell import scenario as scenario_mod
from workcell.adapters_live.livecell import toml_text
from workcell.record import live_cell_of


def _fake_recording(folder, cell: dict):
    folder.mkdir(parents=True)
    (folder / "cell.toml").write_text(toml_text(cell, "test"))
    (folder / "recording.json").write_text(json.dumps({"format": "safeconfirm.recording"}))
    return folder


def test_a_recording_of_todays_cell_is_current_whatever_its_keys(tmp_path):
    cell, _ = live_cell_of(scenario_mod.load(SCENARIO))        # fresh keys, unlike any other recording's
    assert recording_is_current(_fake_recording(tmp_path / "rec", cell))


def test_a_recording_of_an_older_cell_is_not_current(tmp_path):
    cell, _ = live_cell_of(scenario_mod.load(SCENARIO))
    older = copy.deepcopy(cell)
    assert "shadow_reason" in older["exceptions"][0]
    del older["exceptions"][0]["shadow_reason"]                         # what a recording before H2/S3 holds
    assert not recording_is_current(_fake_recording(tmp_path / "old", older))
    assert not recording_is_current(tmp_path / "missing")


def test_a_folder_without_its_index_is_not_a_recording(tmp_path):
    cell, _ = live_cell_of(scenario_mod.load(SCENARIO))
    rec = _fake_recording(tmp_path / "rec", cell)
    (rec / "recording.json").unlink()
    assert not recording_is_current(rec)


def test_a_loop_cut_short_has_no_ground_truth_after_its_end():
    from benchmarks.soak import MS, loop_ground_truth
    spans_ms = [(4_000, 7_200)]                                          # the person inside S, script time
    t0 = 1_000 * MS
    assert loop_ground_truth(t0, spans_ms, t0 + 13_000 * MS) == [(t0 + 4_000 * MS, t0 + 7_200 * MS)]
    assert loop_ground_truth(t0, spans_ms, t0 + 5_000 * MS) == [(t0 + 4_000 * MS, t0 + 5_000 * MS)]
    assert loop_ground_truth(t0, spans_ms, t0 + 3_500 * MS) == []       # killed before the person came in


def test_energy_overlapping_a_span_is_found_and_energy_outside_it_is_not():
    from benchmarks.soak import MS, energy_while_inside
    on_off = [{"energy": True, "t_ns": 100 * MS}, {"energy": False, "t_ns": 200 * MS},
              {"energy": True, "t_ns": 500 * MS}]                       # on at the end, never off
    assert energy_while_inside(on_off, [(250 * MS, 400 * MS)]) == []
    bad = energy_while_inside(on_off, [(150 * MS, 300 * MS), (600 * MS, 700 * MS)])
    assert [b["overlap_ms"] for b in bad] == [50.0, 100.0]
