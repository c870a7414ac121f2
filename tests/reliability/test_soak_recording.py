"""The soak runs on a recording of this tree's cell: a cached recording whose live cell differs from what `record`
writes today (one made before the bundled cell gained a key, say) is not used. Cheap: no frames are rendered."""
from __future__ import annotations

import copy
import json

from benchmarks.soak import SCENARIO, recording_is_current
from workcell import scenario as scenario_mod
from workcell.adapters_live.livecell import live_cell, toml_text


def _fake_recording(folder, cell: dict):
    folder.mkdir(parents=True)
    (folder / "cell.toml").write_text(toml_text(cell, "test"))
    (folder / "recording.json").write_text(json.dumps({"format": "safeconfirm.recording"}))
    return folder


def test_a_recording_of_todays_cell_is_current_whatever_its_keys(tmp_path):
    cell, _ = live_cell(scenario_mod.load(SCENARIO).cell_dict)        # fresh keys, unlike any other recording's
    assert recording_is_current(_fake_recording(tmp_path / "rec", cell))


def test_a_recording_of_an_older_cell_is_not_current(tmp_path):
    cell, _ = live_cell(scenario_mod.load(SCENARIO).cell_dict)
    older = copy.deepcopy(cell)
    assert "shadow_reason" in older["exceptions"][0]
    del older["exceptions"][0]["shadow_reason"]                         # what a recording before H2/S3 holds
    assert not recording_is_current(_fake_recording(tmp_path / "old", older))
    assert not recording_is_current(tmp_path / "missing")


def test_a_folder_without_its_index_is_not_a_recording(tmp_path):
    cell, _ = live_cell(scenario_mod.load(SCENARIO).cell_dict)
    rec = _fake_recording(tmp_path / "rec", cell)
    (rec / "recording.json").unlink()
    assert not recording_is_current(rec)
