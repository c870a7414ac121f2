"""Which recordings are current (``workcell.record.recording_is_current``): a recording is used by the soak and the
live tests only when its live cell is what ``record`` writes today, keys aside. The oracle is the cell ``record``
itself writes (``live_cell_of``, the function ``record`` calls), written out as ``record`` writes it; the older cell is
the same cell with a key removed that older trees did not write. Cheap: no frames are rendered."""
from __future__ import annotations

import copy
import json

import pytest

from tests.workcell import live_helpers
from workcell import scenario as scenario_mod
from workcell.adapters_live.livecell import toml_text
from workcell.record import live_cell_of, recording_is_current

SCENARIOS = ("s001_2a_person_in_out", "s001_1a_trolley_exception")     # without and with the RTLS section


def _fake_recording(folder, cell: dict, index: bool = True):
    folder.mkdir(parents=True)
    (folder / "cell.toml").write_text(toml_text(cell, "test"))
    if index:
        (folder / "recording.json").write_text(json.dumps({"format": "safeconfirm.recording"}))
    return folder


@pytest.mark.parametrize("name", SCENARIOS)
def test_todays_cell_is_current_whatever_its_keys_and_an_older_one_is_not(tmp_path, name):
    cell, _ = live_cell_of(scenario_mod.load(name))                      # fresh keys, unlike any other recording's
    assert recording_is_current(_fake_recording(tmp_path / "rec", cell), name)
    older = copy.deepcopy(cell)
    del older["exceptions"][0]["shadow_reason"]                         # what a recording before H2/S3 holds
    assert not recording_is_current(_fake_recording(tmp_path / "old", older), name)
    other = SCENARIOS[1 - SCENARIOS.index(name)]
    assert not recording_is_current(tmp_path / "rec", other)            # another scenario's cell


def test_an_unfinished_missing_or_unreadable_recording_is_not_current(tmp_path):
    name = SCENARIOS[0]
    cell, _ = live_cell_of(scenario_mod.load(name))
    assert not recording_is_current(_fake_recording(tmp_path / "noindex", cell, index=False), name)
    assert not recording_is_current(tmp_path / "missing", name)
    bad = _fake_recording(tmp_path / "bad", cell)
    (bad / "cell.toml").write_bytes(b"[serve\n\xff")
    assert not recording_is_current(bad, name)


def test_the_live_tests_record_again_when_the_cached_recording_is_stale(tmp_path, monkeypatch):
    """live_helpers.recording() passes over a stale build/recordings/<name> (it would fail serve with a ConfigError)
    and records into the test's folder; a current one is used as it is."""
    name = SCENARIOS[0]
    cell, _ = live_cell_of(scenario_mod.load(name))
    built = tmp_path / "build"
    older = copy.deepcopy(cell)
    del older["exceptions"][0]["shadow_reason"]
    _fake_recording(built / name, older)
    recorded = []

    def fake_record(scenario, out):        # the real record renders for seconds; what it writes is tested elsewhere
        recorded.append((scenario, out))
        _fake_recording(out, live_cell_of(scenario_mod.load(scenario))[0])
    import workcell.record
    monkeypatch.setattr(workcell.record, "record", fake_record)
    monkeypatch.setattr(live_helpers, "BUILT", built)
    monkeypatch.setattr(live_helpers, "_RECORDED", {})
    got = live_helpers.recording(name, tmp_path / "tmp")
    assert recorded == [(name, tmp_path / "tmp" / name)] and got == tmp_path / "tmp" / name
    monkeypatch.setattr(live_helpers, "_RECORDED", {})
    current = _fake_recording(tmp_path / "build2" / name, cell)
    monkeypatch.setattr(live_helpers, "BUILT", tmp_path / "build2")
    assert live_helpers.recording(name, tmp_path / "tmp2") == current and len(recorded) == 1
