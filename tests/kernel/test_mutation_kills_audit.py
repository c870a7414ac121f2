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
