"""H2: the match radius of a tag reading, at its boundary (docs/mutation/kernel.abstract.md, the audit of the
explained survivors).

A tag reading may lend its exception to an object within its match radius of the object's shape (the radius
included): the tag's dispersion + the camera's error at the tag's range + the tag's maximum speed x the age of the
reading relative to the camera's sample (``models.tagmatch``, DESIGN §3 "Exceptions and the human"). Every term is
chosen here as an exact binary fraction, so the radius and the tag's distance to the trolley are exact floats and the
boundary can be tested exactly.
"""
from __future__ import annotations

import pytest

from kernel import CellConfig, Severity
from models.geometry import Shape, point_distance
from tests.kernel.seed_cells import MS, TROLLEY_TAG, ExceptionSpec, box, started, zones_text

# cam1 at the origin with a range-independent error of 0.125 m; the trolley's tag moves at most 1 m/s.
CAMERA_ERROR_M = 0.125
TAG_SPEED_MPS = 1.0
TAG_AGE_MS = 125                       # the tag reading is sampled 125 ms before the camera's sample
# The trolley x 3.75 .. 4.25, y -0.25 .. 0.25: wholly in the warning zone (3.2 .. 4.5 m from the robot), inside its
# 0.8 m envelope (half diagonal 0.354 m).
TROLLEY = (3.75, -0.25, 4.25, 0.25)


def cell_config() -> CellConfig:
    text = zones_text(rtls=True, gate=True, people_excluded=True, exceptions=(ExceptionSpec(),))
    text = text.replace('origin = [0.0, 0.0]\n', f'origin = [0.0, 0.0]\nposition_error_m = {CAMERA_ERROR_M}\n'
                        'position_error_per_m = 0.0\n', 1)
    text = text.replace("max_duration_ms = 10000\n", f"max_duration_ms = 10000\nmax_speed_mps = {TAG_SPEED_MPS}\n", 1)
    return CellConfig.from_toml(text)


@pytest.mark.parametrize("dispersion_m,granted", [
    (0.1875, True),      # radius 0.1875 + 0.125 + 1.0 x 0.125 = 0.4375 m: the tag lies exactly on it
    (0.125, False),      # radius 0.375 m: the tag is 0.0625 m beyond it
])
def test_a_tag_exactly_at_its_match_radius_lends_the_exception(dispersion_m, granted):
    """H2: the tag read at (3.3125, 0), 0.4375 m left of the trolley's left edge, 125 ms before the camera's sample
    (both fresh: TTL 200 ms). With dispersion 0.1875 m the match radius is 0.4375 m, exactly the distance: the tag
    is a candidate, the only one, and the trolley is exempt (SAFE, EXCEPTION_GRANTED). With dispersion 0.125 m the
    radius is 0.375 m: no match, and the trolley is an unknown object in the warning zone (WARN).
    (Pins the age of the reading as (t_tag - t_camera) / 1e9 s: a radius short by even 1e-10 m misses the tag.)"""
    cfg = cell_config()
    source = cfg.source("cam1")
    assert (source.position_error_m, source.position_error_per_m, cfg.tag_max_speed_mps) == (0.125, 0.0, 1.0)
    tag_x = 3.3125
    assert point_distance(Shape.rectangle(*TROLLEY), tag_x, 0.0) == 0.4375     # 3.75 - 3.3125, exact

    cell = started(cfg)
    cell.silent = {"rtls"}                        # the tag reader skips three cycles (it is optional: no STOP)
    for _ in range(3):
        assert cell.step().state == Severity.SAFE
    cell.silent = set()
    cell.now += 50 * MS
    cell.objects["cam1"] = [box("trolley", *TROLLEY)]
    cell.tags = [(TROLLEY_TAG, tag_x, 0.0, dispersion_m)]
    for src in ("cam1", "gate"):
        assert cell.arb.submit(cell.claim(src), cell.now).accepted
    verdict = cell.arb.submit(cell.claim("rtls", cell.now - TAG_AGE_MS * MS), cell.now)
    assert verdict.accepted, verdict
    d = cell.arb.decide(cell.now)
    if granted:
        assert d.state == Severity.SAFE and "EXCEPTION_GRANTED" in d.reason_names(), d.reasons
        assert [(e.tag, e.object, e.zone) for e in d.exceptions] == [(TROLLEY_TAG, "cam1/trolley", "warning")]
    else:
        assert d.state == Severity.WARN and "EXCEPTION_GRANTED" not in d.reason_names(), d.reasons
        assert d.exceptions == ()


# --- T2: a machine source in a cell without [machine] may not move -------------------------------------------------
AGV_KEY_HEX = "00112233445566778899aabbccddeeff"


def test_a_machine_reporting_motion_in_a_cell_without_a_machine_section_is_overspeed():
    """A zones cell may list a ``role = "machine"`` source without a ``[machine]`` section (only the blockade
    profile needs one). Nothing then configures how fast the machine may go, so its permitted speed is 0 and any
    reported motion is OVERSPEED (T2; "I don't know" is never "safe"): the cell never reaches SAFE while it moves,
    and reaches SAFE once it stands still. Pins ``Arbiter._permitted_speed``'s 0 for a cell without a machine."""
    from kernel import Arbiter, wire
    from tests.kernel.cells import FakeCamera, design7_text
    cfg = CellConfig.from_toml(design7_text() + f'''
[[sources]]
id = "agv"
role = "machine"
integrity = "hmac"
key_hex = "{AGV_KEY_HEX}"
''')
    assert cfg.machine is None

    def run(speed_mps: float):
        camera, arbiter, seq = FakeCamera(cfg=cfg), Arbiter(cfg), 0
        for i in range(80):
            t = i * 40 * MS
            seq += 1
            body = {"position": [5.0, 5.0], "heading_rad": 0.0, "velocity": [speed_mps, 0.0], "yaw_rate_rps": 0.0}
            arbiter.submit(camera.claim(t), t)
            arbiter.submit(wire.seal(wire.envelope("machine_state", "agv", 0, seq, t, body), "hmac",
                                     bytes.fromhex(AGV_KEY_HEX)), t)
            arbiter.set_reset_input(i == 2, t)
            decision = arbiter.decide(t)
        return decision

    moving = run(0.5)
    assert moving.state != Severity.SAFE and "OVERSPEED" in moving.reason_names()
    standing = run(0.0)
    assert standing.state == Severity.SAFE
