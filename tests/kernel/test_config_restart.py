"""S3: automatic restart only where no person can stand unseen, or with a declared reason (DESIGN §3 "Restart mode").

``kernel.config.region_holds_disc`` is the one geometric judgement of check-config's restart check. Its contract is
the requirement itself: when it says "no disc of this diameter fits", no disc fits anywhere. It is checked three
ways: a brute-force oracle that places discs on a fine grid of centres (``contains`` from models.geometry, an
independent predicate), exact values for shapes whose inradius is known in closed form, and crosshair over the
contract function below. Then the cell-level rule: masked envelope with its self band, the machine's self band, and
shadow allowances, each at its boundary.
"""
from __future__ import annotations

import copy
import math
import random
import shutil
import subprocess
import sys
import tomllib
from pathlib import Path

import pytest

from kernel import CellConfig, ConfigError
from kernel.config import FIT_TOL_M, describe, region_holds_disc
from models.geometry import Shape, contains
from tests.kernel.cells import CELLS, KEY, design7_text

ROOT = Path(__file__).resolve().parents[2]


# --- the geometric judgement ----------------------------------------------------------------------------------------
def contract_no_disc_means_no_disc_anywhere(x0: float, y0: float, x1: float, y1: float, x2: float, y2: float,
                                            r: float, d: float, cx: float, cy: float) -> bool:
    """S3 postcondition: if region_holds_disc(region, d) is False, the disc of diameter d at (cx, cy) is not inside
    the region (a triangle dilated by r), whatever the centre."""
    assert all(-3.0 <= v <= 3.0 for v in (x0, y0, x1, y1, x2, y2, cx, cy))
    assert 0.0 <= r <= 1.0 and 0.2 <= d <= 1.0
    region = Shape.hull([(x0, y0), (x1, y1), (x2, y2)], r)
    holds = region_holds_disc(region, d)
    assert holds or not contains(region, Shape.circle(cx, cy, d / 2))
    return holds


def random_region(rng: random.Random) -> Shape:
    n = rng.choice((1, 2, 3, 4, 6))
    points = [(rng.uniform(-1.5, 1.5), rng.uniform(-1.5, 1.5)) for _ in range(n)]
    return Shape.hull(points, rng.choice((0.0, 0.0, rng.uniform(0.0, 0.4))))


def oracle_fits(region: Shape, diameter: float, steps: int = 50) -> bool:
    """Brute force: some centre on a grid over the region's box holds the disc (contains() is exact up to 1e-12)."""
    x0, y0, x1, y1 = region.bbox()
    for i in range(steps + 1):
        for j in range(steps + 1):
            cx, cy = x0 + (x1 - x0) * i / steps, y0 + (y1 - y0) * j / steps
            if contains(region, Shape.circle(cx, cy, diameter / 2)):
                return True
    return False


def test_never_says_no_where_the_brute_force_oracle_places_a_disc():
    """Soundness, the direction that matters: a 'no' lets automatic restart pass."""
    rng = random.Random(5)
    checked = fitting = 0
    for _ in range(400):
        region = random_region(rng)
        d = rng.uniform(0.2, 1.2)
        if oracle_fits(region, d, steps=24):
            fitting += 1
            assert region_holds_disc(region, d), (region, d)
        checked += 1
    assert fitting > 60 and checked - fitting > 60      # both answers were exercised


def test_says_yes_only_where_a_slightly_smaller_disc_is_placed_by_the_oracle():
    """Exactness (not over-cautious beyond rounding): where it says a disc fits, the oracle places one 5% smaller."""
    rng = random.Random(9)
    yes = 0
    for _ in range(250):
        region = random_region(rng)
        d = rng.uniform(0.2, 1.2)
        if region_holds_disc(region, d):
            yes += 1
            assert oracle_fits(region, d * 0.95, steps=60), (region, d)
    assert yes > 60


@pytest.mark.parametrize("r", [0.05, 0.15, 0.5])
def test_a_disc_region_holds_a_disc_up_to_its_own_diameter(r):
    assert region_holds_disc(Shape.circle(1.0, -2.0, r), 2 * r)
    assert not region_holds_disc(Shape.circle(1.0, -2.0, r), 2 * r + 10 * FIT_TOL_M)


@pytest.mark.parametrize("w,h", [(0.3, 2.0), (2.0, 0.25), (1.0, 1.0)])
def test_a_rectangle_holds_a_disc_up_to_its_shorter_side(w, h):
    rect = Shape.rectangle(0.0, 0.0, w, h)
    assert region_holds_disc(rect, min(w, h))
    assert not region_holds_disc(rect, min(w, h) + 1e-6)


def test_a_triangle_holds_a_disc_up_to_its_inradius():
    """A 3-4-5 right triangle: inradius = area / semi-perimeter = 6 / 6 = 1 m."""
    tri = Shape.hull([(0.0, 0.0), (3.0, 0.0), (0.0, 4.0)])
    assert region_holds_disc(tri, 2.0) and not region_holds_disc(tri, 2.0 + 1e-6)
    # dilated by 0.1 m: inradius 1.1 m
    assert region_holds_disc(tri.dilate(0.1), 2.2) and not region_holds_disc(tri.dilate(0.1), 2.2 + 1e-6)


def test_a_point_or_segment_holds_no_disc_wider_than_its_radius():
    assert not region_holds_disc(Shape.capsule(0, 0, 5, 0, 0.1), 0.2 + 1e-6)
    assert region_holds_disc(Shape.capsule(0, 0, 5, 0, 0.1), 0.2)


def test_crosshair_finds_no_counterexample_to_the_contract():
    exe = str(Path(sys.executable).parent / "crosshair")
    # crosshair-tool comes with the test extra: its absence is a broken set-up, never a skip
    assert shutil.which("crosshair", path=str(Path(sys.executable).parent)), "crosshair is not installed"
    out = subprocess.run([exe, "check", "--analysis_kind=asserts", "--per_condition_timeout=8",
                          "tests.kernel.test_config_restart.contract_no_disc_means_no_disc_anywhere"],
                         cwd=ROOT, capture_output=True, text=True, timeout=300)
    assert out.returncode == 0, out.stdout + out.stderr


def test_the_contract_function_catches_a_planted_fault(monkeypatch):
    """Negative control: a judgement that always says 'no person fits' breaks the contract for a fitting disc."""
    import tests.kernel.test_config_restart as me
    monkeypatch.setattr(me, "region_holds_disc", lambda region, d: False)
    with pytest.raises(AssertionError):
        me.contract_no_disc_means_no_disc_anywhere(-1, -1, 2, -1, 0, 2, 0.0, 0.3, 0.2, 0.0)


# --- the cell-level rule --------------------------------------------------------------------------------------------
def design7() -> dict:
    return tomllib.loads(design7_text())


def refused(data) -> ConfigError:
    with pytest.raises(ConfigError) as info:
        CellConfig.from_dict(data)
    return info.value


def with_mask(radius: float, tolerance: float = 0.1, reason: str | None = None) -> dict:
    data = design7()
    data["mask"] = {"circle": [0.0, 0.0, radius]}
    data["cell"]["self_tolerance_m"] = tolerance
    if reason:
        data["restart"]["automatic_reason"] = reason
    return data


def test_the_design_cell_runs_automatic_without_a_reason():
    """DESIGN §7: no mask, no self band, no exceptions: nothing unwatched can hold a person."""
    cfg = CellConfig.from_dict(design7())
    assert cfg.restart_mode == "automatic" and cfg.person_hiding_places() == []
    assert not any("restart" in g for g in cfg.withdrawn_guarantees())


def test_manual_is_the_default():
    data = design7()
    del data["restart"]
    assert CellConfig.from_dict(data).restart_mode == "manual"


@pytest.mark.parametrize("radius,tolerance,ok", [
    (0.04, 0.1, True),     # 0.14 m: a 0.3 m disc does not fit
    (0.05, 0.1, False),    # 0.15 m: it fits exactly (counts as fitting)
    (0.15, 0.0, False),
    (0.149, 0.0, True),
])
def test_automatic_over_a_mask_that_can_hold_a_person_needs_a_reason(radius, tolerance, ok):
    data = with_mask(radius, tolerance)
    if ok:
        assert CellConfig.from_dict(data).restart_mode == "automatic"
    else:
        err = refused(data)
        assert err.key == "restart.mode" and "automatic_reason" in err.rule and "(S3)" in err.rule
        assert "masked envelope" in err.rule


def test_a_reason_makes_automatic_acceptable_and_is_shown_as_withdrawn():
    cfg = CellConfig.from_dict(with_mask(0.2, reason="the envelope is fenced"))
    withdrawn = [g for g in cfg.withdrawn_guarantees() if g.startswith("restart")]
    assert withdrawn == ["restart: automatic restart withdraws the restart interlock (S3) (the envelope is fenced)"]
    assert describe(cfg)["withdrawn_guarantees"] == cfg.withdrawn_guarantees()
    assert describe(cfg)["restart_mode"] == "automatic"


def test_manual_over_a_mask_that_can_hold_a_person_is_accepted():
    data = with_mask(0.2)
    data["restart"] = {"mode": "manual"}
    assert CellConfig.from_dict(data).restart_mode == "manual"


def test_a_reason_without_automatic_mode_is_refused():
    data = design7()
    data["restart"] = {"mode": "manual", "automatic_reason": "fenced"}
    assert refused(data).key == "restart.automatic_reason"


@pytest.mark.parametrize("reason", ["", "   ", "x" * 513])
def test_an_empty_or_overlong_reason_is_refused(reason):
    data = with_mask(0.54, reason=None)
    data["restart"]["automatic_reason"] = reason
    assert refused(data).key == "restart.automatic_reason"


@pytest.mark.parametrize("diameter,ok", [(0.2, True), (0.19, False), (1.0, True), (1.01, False)])
def test_the_smallest_person_is_0_2_to_1_m(diameter, ok):
    data = design7()
    data["people"] = {"min_person_diameter_m": diameter}
    if ok:
        assert CellConfig.from_dict(data).min_person_diameter_m == diameter
    else:
        assert refused(data).key == "people.min_person_diameter_m"


def test_a_smaller_assumed_person_fits_where_a_larger_does_not():
    """0.24 m of mask + band holds a 0.45 m disc? No. A 0.2 m person? Yes: automatic then needs a reason."""
    data = with_mask(0.14)
    data["people"] = {"min_person_diameter_m": 0.5}
    assert CellConfig.from_dict(data).person_hiding_places() == []
    data["people"] = {"min_person_diameter_m": 0.2}
    assert refused(data).key == "restart.mode"


@pytest.mark.parametrize("allowance,reason,ok", [(0.29, "", True), (0.3, "", False), (0.3, "railed lane", True),
                                                 (1.5, "railed lane", True)])
def test_a_shadow_allowance_that_can_hold_a_person_needs_its_own_reason(allowance, reason, ok):
    data = design7()
    exc = {"tag": "T-1", "zones": ["warning"], "envelope_radius_m": 1.0, "shadow_allowance_m": allowance,
           "max_duration_ms": 5000}
    if reason:
        exc["shadow_reason"] = reason
    data["exceptions"] = [exc]
    data["restart"]["automatic_reason"] = "fenced"      # the allowance is also an S3 hiding place
    if not ok:
        err = refused(data)
        assert err.key == "exceptions[0].shadow_allowance_m" and "shadow_reason" in err.rule and "H2" in err.rule
        return
    cfg = CellConfig.from_dict(data)
    shown = [g for g in cfg.withdrawn_guarantees() if g.startswith("exception T-1")]
    assert shown == ([f"exception T-1: shadow allowance {allowance} m is a blind region while muted (H2, S3) "
                      f"({reason})"] if reason else [])


def test_a_person_sized_shadow_allowance_is_an_s3_hiding_place():
    data = design7()
    data["exceptions"] = [{"tag": "T-1", "zones": ["warning"], "envelope_radius_m": 1.0, "shadow_allowance_m": 0.5,
                           "shadow_reason": "railed lane", "max_duration_ms": 5000}]
    err = refused(data)
    assert err.key == "restart.mode" and "T-1's 0.5 m shadow allowance" in err.rule


def test_the_machine_self_band_at_its_bound_holds_no_person_without_pose_lag():
    """Blockade profile: the self band is at most 0.10 m (H4), and what must fit it is the visible half of a person
    (H4 judges a detection's visible part): 0.15 m for the default 0.3 m person, more than the band plus the 7 mm
    that TTL and skew of 1 ms add. A 0.2 m person's visible half (0.1 m) fits, and so does a 0.3 m person's at the
    test cell's TTL of 200 ms (tests/kernel/test_motion_kernel.py shows the kernel hiding both)."""
    from tests.kernel.seed_cells import blockade_text
    data = tomllib.loads(blockade_text(max_yaw_rate_rps=0.001))
    data["cell"]["self_tolerance_m"] = 0.1
    data["timing"].update(ttl_ms=1, skew_ms=1, max_source_ttl_ms=1)
    data["people"]["min_person_diameter_m"] = 0.3
    assert CellConfig.from_dict(data).person_hiding_places() == []
    data["people"]["min_person_diameter_m"] = 0.2
    assert [p for p in CellConfig.from_dict(data).person_hiding_places() if "self band" in p]
    data = tomllib.loads(blockade_text(max_yaw_rate_rps=0.001))
    assert [p for p in CellConfig.from_dict(data).person_hiding_places() if "self band" in p]


@pytest.mark.parametrize("shape,holds", [
    ({"circle": [0.0, 0.0, 0.14]}, False),              # a circle holds a half-disc iff it holds the disc
    ({"circle": [0.0, 0.0, 0.15]}, True),
    ({"polygon": [[0, 0], [2, 0], [2, 0.16], [0, 0.16]]}, True),    # 0.16 m wide, long: the half (0.15 deep) fits
    ({"polygon": [[0, 0], [2, 0], [2, 0.14], [0, 0.14]]}, False),
])
def test_the_masked_envelope_holds_a_person_when_their_visible_half_fits(shape, holds):
    """S3, H4: a 0.3 m person, of whom a camera sees at least the half facing it (0.3 m wide, 0.15 m deep). Oracle:
    brute force over positions and directions of that half-disc inside the region (``contains``)."""
    from kernel.config import _Parser, region_holds_visible_half
    region = _Parser({}).shape(shape, "mask")
    assert region_holds_visible_half(region, 0.3) == holds
    if not holds:      # the bound is sound: no half-disc fits anywhere (a fine grid of centres and directions)
        x0, y0, x1, y1 = region.bbox()
        for i in range(41):
            for j in range(41):
                cx, cy = x0 + (x1 - x0) * i / 40, y0 + (y1 - y0) * j / 40
                for k in range(24):
                    a = math.pi * k / 12
                    arc = [(cx + 0.15 * math.cos(a + math.radians(t)), cy + 0.15 * math.sin(a + math.radians(t)))
                           for t in range(-90, 91, 10)]
                    assert not contains(region, Shape.hull(arc)), (cx, cy, a)


def test_seed_001_keeps_automatic_restart_with_its_reason():
    cfg = CellConfig.from_toml((CELLS / "seed001.toml").read_text())
    assert cfg.restart_mode == "automatic" and cfg.automatic_reason
    places = cfg.person_hiding_places()
    assert places == ["the masked envelope with its 0.1 m self band", "exception T-PASS's 1.5 m shadow allowance"]
    data = tomllib.loads((CELLS / "seed001.toml").read_text())
    del data["restart"]["automatic_reason"]
    assert refused(copy.deepcopy(data)).key == "restart.mode"
    assert KEY not in str(describe(cfg))
    assert not math.isnan(cfg.timing.response_time_s)
