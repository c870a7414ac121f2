"""``safeconfirm record``: the recording holds the simulator's own renders on its own schedule, a live cell that
serve accepts, and refuses what cannot be recorded. Oracles: the scenario file (periods, duration, overrides) and
the in-process simulator's renderer with the same seed."""
from __future__ import annotations

import json
import subprocess
import sys
import tomllib

import numpy as np
import pytest

from tests.workcell.live_helpers import ROOT, recording
from workcell.adapters_live.recording import Pacer, Recording
from workcell.adapters_live.transport import TransportError, new_epoch, parse_udp


@pytest.fixture(scope="module")
def rec1a(tmp_path_factory):
    return recording("s001_1a_trolley_exception", tmp_path_factory.mktemp("rec"))


def test_the_recording_follows_the_scenarios_schedule_and_renders(rec1a):
    from workcell import scenario, sensors as S
    from workcell.sim.depth_camera import Room
    scen = scenario.load("s001_1a_trolley_exception")
    rec = Recording(rec1a)
    frames = rec.frames("cam1")
    assert [f.t_ms for f in frames] == list(range(0, scen.duration_ms + 1, 100))
    d = scen.depth[0]
    sensor = S.DepthSensor("cam1", scen.config, S.Mount(*d["mount"]), d["resolution"], Room(*scen.room),
                           scen.seed * 101, d.get("noise"))
    # re-render in order (the generator is sequential) and compare frames bit for bit; the trolley is in view at 7 s
    rendered = {}
    for f in frames[:72]:
        frame, _ = sensor.render(scen.world.present(f.t_ms), f.t_ms)
        if f.index in (0, 1, 70, 71):
            rendered[f.index] = frame.xyz[..., 2]
    for k, z in rendered.items():
        stored = np.load(rec.path(frames[k].entry["file"]))
        assert stored.dtype == np.float32 and np.array_equal(stored, z, equal_nan=True)
    # the gate has no events (nobody walks in), the RTLS readings carry Table 3's 850/512 A dispersion
    assert rec.frames("gate1") == []
    assert rec.stream("rtls1")["dispersion_m"] == 0.14
    lines = (rec1a / "rtls1" / "readings.jsonl").read_text().splitlines()
    assert len(lines) > 500 and {json.loads(x)["tag"] for x in lines} == {"T-PASS"}


def test_the_live_cell_is_the_scenarios_cell_with_hmac_and_a_serve_section(rec1a):
    from workcell import scenario
    from workcell.serve.config import load_cell
    scen = scenario.load("s001_1a_trolley_exception")
    text = (rec1a / "cell.toml").read_text()
    cfg, scfg = load_cell(text)                          # serve's own parser accepts it
    assert all(s.integrity == "hmac" for s in cfg.sources)
    assert scfg.reset is not None and scfg.heartbeat is not None
    data = tomllib.loads(text)
    data.pop("serve")
    for s in data["sources"]:
        s.pop("key_hex", None)
        s.pop("integrity")
    want = json.loads(json.dumps(scen.cell_dict))
    for s in want["sources"]:
        s.pop("key_hex", None)
        s.pop("integrity")
    assert data == want                                   # people_excluded = true from the scenario's overrides
    assert cfg.people_excluded
    assert bytes.fromhex((rec1a / "heartbeat.key").read_text().strip()) == scfg.heartbeat.key
    assert (rec1a / "cell.toml").stat().st_mode & 0o077 == 0
    # the RTLS bridge's settings for sim-rtls, with the scenario's own RTLS -> cell transform (the RTLS origin)
    from workcell.record import tag_readings
    _, transform = tag_readings(scen)
    (bridge,) = scfg.rtls
    assert (bridge.source, bridge.endpoint, bridge.latency_ms) == ("rtls1", "opc.tcp://127.0.0.1:4840", 60)
    assert bridge.to_cell == (0.0, transform["tx"], transform["ty"])
    assert bridge.dispersion_m == transform["dispersion_m"]


@pytest.mark.parametrize("name, needle", [("s000_agv_dummy", "AGV"), ("fault_camera_silent", "faults")])
def test_unrecordable_scenarios_are_refused_with_the_reason(tmp_path, name, needle):
    out = subprocess.run([sys.executable, "-m", "workcell", "record", name, "--out", str(tmp_path / "r")],
                         cwd=ROOT, capture_output=True, text=True, timeout=120)
    assert out.returncode == 2 and needle in out.stderr, out.stderr


def test_an_existing_recording_is_never_overwritten(rec1a):
    out = subprocess.run([sys.executable, "-m", "workcell", "record", "s001_1a_trolley_exception", "--out",
                          str(rec1a)], cwd=ROOT, capture_output=True, text=True, timeout=120)
    assert out.returncode == 2 and "already holds a recording" in out.stderr


def test_epochs_strictly_increase_across_starts_with_one_clock():
    """new_epoch() on a simulated clock: each start waits for its epoch's second, so a start that follows another
    (however soon) gets a larger epoch."""
    now = [1_500_000_000]

    def clock():
        return now[0]

    def sleep(s):
        now[0] += int(s * 1e9) + 1
    epochs = []
    for gap_ns in (0, 1, 10_000_000, 999_999_999, 5_000_000_000):
        now[0] += gap_ns
        epochs.append(new_epoch(clock, sleep))
    assert epochs == sorted(epochs) and len(set(epochs)) == len(epochs)
    assert all(e * 1_000_000_000 <= now[0] for e in epochs)


def test_a_late_camera_skips_to_the_current_frame_instead_of_a_backlog():
    now = [10_000_000_000]
    p = Pacer("native", clock=lambda: now[0], sleep=lambda s: None, start_ns=now[0] - 1_000_000_000)
    taken = [p.wait_for(t) for t in (0, 500, 960, 1000, 1100)]
    assert taken == [False, False, True, True, True] and p.skipped == 2


@pytest.mark.parametrize("url", ["tcp://127.0.0.1:5", "udp://:5", "udp://127.0.0.1", "udp://127.0.0.1:0",
                                 "udp://127.0.0.1:70000", "udp://127.0.0.1:5/x"])
def test_bad_udp_addresses_are_refused(url):
    with pytest.raises(TransportError):
        parse_udp(url)
