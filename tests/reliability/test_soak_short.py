"""The soak of issue 15 part 2, two minutes of it (``make soak`` runs the long one): real processes on 127.0.0.1
(serve with its live view, watchdog, depth and HOG adapters on the looping s001_2a recording, gate, sim-rtls and the
RTLS bridge over OPC UA, a UDP fault proxy), faults from a seeded schedule. Oracles: the independent checker of
tests/reliability/checker.py over serve's own audit log, and the scenario script's geometry (the person inside the
danger zone's S) against the watchdog's energy output."""
from __future__ import annotations

import json
import os


import asyncua  # noqa: F401,E402  (the live extra, in the test extra: missing is a failure, not a skip)

from benchmarks.soak import run, text_summary       # noqa: E402

MINUTES = float(os.environ.get("SOAK_SHORT_MIN", 2))


def test_two_minute_soak_no_energy_without_fresh_valid_evidence_and_none_near_a_person(tmp_path):
    s = run(MINUTES, seed=int(os.environ.get("SOAK_SEED", 1)), work=tmp_path, faults_per_loop=3)
    print(text_summary(s))
    (tmp_path / "soak.json").write_text(json.dumps(s, indent=1))
    assert s["decisions"] > 1000, s["decisions"]
    assert s["checker_violations"] == 0, s["checker_first_violations"]
    assert s["watchdog_energy_while_person_inside_s"] == 0, s["watchdog_violations"]
    assert s["ground_truth_inside_spans"] >= 1 and s["loops"] >= 2
    assert s["energised_decisions"] > 0, "the cell never had energy: nothing was judged"
    assert sum(s["faults_injected"].values()) >= 3
    viewers = s["viewers"]                                # a viewer that dropped left the view serving
    assert not viewers["errors"] and viewers["view_answered_after_drop"] == viewers["connected"], viewers
