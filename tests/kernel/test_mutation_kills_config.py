"""kernel.config: the S3 / H4 fit rules at their boundaries, the pose-lag reach of a mobile machine's self band by
hand, a mask's convexity as given, the summaries (``describe``, ``redacted_raw``), the upper ends of the key,
horizontal approach, class margin and exception ranges (inclusive, as docs/CONFIG.md writes them), the restart
check's hiding places and the withdrawn guarantees as exact texts, a shadow allowance's reason, and a depth source's
mounting height against the machine's (H4), each refusal as its exact ``ConfigError(key, rule)``. Also the newer
``[machine]`` keys (``height_m``, ``standstill_tolerance_mps``, ``holonomic``, ``max_yaw_rate_rps``), ``[people]``'s
ranges and the ">= 0" times at their bounds (one table row per key), a restart mode outside its two values, floor and
resolution in whole millimetres, and a source's masquerade withdrawal (C3, C4) at its bounds and for an hmac source.

Oracles: the rules of docs/CONFIG.md ("Restart", "Zones profile", "[[exceptions]]", "The floor it hides", "[machine]",
"[people]", "[timing]", "[cell]", "[[sources]]") and the docstrings of ``pose_lag_reach_m``, ``region_holds_disc``,
``region_holds_visible_half``, ``band_holds_*``; the numbers are worked out by hand in each test.
"""
from __future__ import annotations

import dataclasses
import datetime
import hashlib
import json
import math
import tomllib

import pytest

from kernel import CellConfig
from kernel.config import (FIT_TOL_M, band_holds_disc, band_holds_visible_half, describe, pose_lag_reach_m,
                           region_holds_disc, region_holds_visible_half)
from models.geometry import Shape
from models.motion import MAX_SAGITTA_M, ROUNDING_M
from tests.kernel.cells import CELLS, design7_text
from tests.kernel.test_config import BLOCKADE as BLOCKADE_TEXT
from tests.kernel.seed_cells import (AGV_KEY_HEX, GATE_KEY_HEX, HOG_KEY_HEX, IN_PROCESS, RTLS_KEY_HEX, hmac_source)


# --- S3: the band rules, exactly at width + FIT_TOL_M ------------------------------------------------------------------
def test_a_band_holds_a_disc_as_wide_as_the_band_plus_the_fit_tolerance():
    """A disc within FIT_TOL_M of fitting counts as fitting (sound), one beyond does not (band_holds_disc <=)."""
    assert band_holds_disc(0.3, 0.3)
    assert band_holds_disc(0.3, 0.3 + FIT_TOL_M)
    assert not band_holds_disc(0.3, 0.3 + 3 * FIT_TOL_M)


def test_a_band_holds_the_visible_half_of_a_person_twice_as_wide_as_the_band():
    """The visible half of a person of diameter d is d / 2 deep: it fits a band of width d / 2 exactly, and one of
    width d / 2 - FIT_TOL_M within the tolerance; not a narrower one."""
    assert band_holds_visible_half(0.15, 0.3)                          # exact fit (the '- FIT_TOL_M' mutant)
    assert band_holds_visible_half(0.15, 2 * (0.15 + FIT_TOL_M))       # at the tolerance ('<' mutant)
    assert not band_holds_visible_half(0.15, 2 * (0.15 + 3 * FIT_TOL_M))
    assert not band_holds_visible_half(0.1, 0.3)                       # docs/CONFIG.md: a 0.10 m band, 0.3 m person


# --- S3: region_holds_disc on a degenerate erosion ---------------------------------------------------------------------
def test_a_rectangle_holds_a_disc_whose_radius_exceeds_half_its_width_by_the_fit_tolerance():
    """A 1 x 0.5 rectangle and a disc of radius 0.25 + FIT_TOL_M: within FIT_TOL_M of fitting, so it counts as fitting.
    Eroded by 0.25 the rectangle is the segment y = 0.25, x in [0.25, 0.75]; the last clip (y <= 0.25) has every
    vertex exactly on its line, and those vertices must be kept (Sutherland-Hodgman keeps the closed half-plane;
    pins the three `_clip_half_plane` comparisons). A disc any larger does not fit."""
    rect = Shape.rectangle(0.0, 0.0, 1.0, 0.5)
    d = 2 * (0.25 + FIT_TOL_M)
    assert d / 2 - FIT_TOL_M == 0.25        # the erosion is exactly a segment
    assert region_holds_disc(rect, d)
    assert not region_holds_disc(rect, d + 1e-12)
    # the same in the other orientation and offset: a 0.5 x 1 rectangle far from the origin
    assert region_holds_disc(Shape.rectangle(8.0, 4.0, 8.5, 5.0), d)
    assert not region_holds_disc(Shape.rectangle(8.0, 4.0, 8.5, 5.0), d + 1e-12)


def test_a_tangential_quadrilateral_holds_its_inscribed_disc_within_the_fit_tolerance():
    """The quadrilateral (0, 0.625), (0.5, 0.25), (0.5, 1), (0, 1): sides x = 0, x = 0.5, y = 1 and the slanted side
    0.6 x + 0.8 y = 0.5 (a 3-4-5 slope). The disc of radius 0.25 about (0.25, 0.75) touches all four (0.6 x 0.25 +
    0.8 x 0.75 - 0.5 = 0.25), so eroded by 0.25 the region is that single point: every later clip line passes
    through it, and the point must be kept. A disc of radius 0.25 + FIT_TOL_M counts as fitting; a larger does not."""
    quad = Shape.hull([(0.0, 0.625), (0.5, 0.25), (0.5, 1.0), (0.0, 1.0)])
    d = 2 * (0.25 + FIT_TOL_M)
    assert region_holds_disc(quad, d)
    assert not region_holds_disc(quad, d + 1e-12)


# --- S3, H4: region_holds_visible_half ---------------------------------------------------------------------------------
def test_a_circle_holds_the_visible_half_of_a_person_as_wide_as_it_within_the_fit_tolerance():
    """Exact for circles: a circle of radius 0.15 (diameter 0.3) holds the visible half of a 0.3 m person, and of a
    person 0.3 + FIT_TOL_M wide (a fit within the tolerance counts); not of a wider one."""
    circle = Shape.circle(2.0, -1.0, 0.15)
    assert region_holds_visible_half(circle, 0.3)
    assert region_holds_visible_half(circle, 0.3 + FIT_TOL_M)
    assert not region_holds_visible_half(circle, 0.3 + 3 * FIT_TOL_M)


# A 2 m x 1.2 m rectangle away from the origin: its diameter (the largest distance between two of its points) is the
# diagonal, sqrt(2^2 + 1.2^2) = 2.332 m; its width 1.2 m holds discs up to 1.2 m (the visible half's inscribed disc
# has diameter d / 2, so d up to 2.4 m passes that condition).
RECT = Shape.rectangle(10.0, 20.0, 12.0, 21.2)
DIAGONAL = math.sqrt(2.0 ** 2 + 1.2 ** 2)


def test_a_region_holds_the_visible_half_of_a_person_no_wider_than_its_diagonal():
    """d = 2.2 m: the half-disc's inscribed disc (1.1 m) fits the 1.2 m width and the diagonal 2.332 m reaches its
    width, so it may fit: listed. (Only the x-extent, 2 m, would not reach it.)"""
    assert 2.0 < 2.2 < DIAGONAL
    assert region_holds_visible_half(RECT, 2.2)


def test_a_region_does_not_hold_the_visible_half_of_a_person_wider_than_its_diagonal():
    """d = 2.4 m: the inscribed disc (1.2 m) fits exactly, but no two points of the rectangle are 2.4 m apart (its
    diameter is the 2.332 m diagonal), so the half-disc, 2.4 m wide, never fits: not listed."""
    assert DIAGONAL < 2.4
    assert region_holds_disc(RECT, 1.2)
    assert not region_holds_visible_half(RECT, 2.4)
    # the rule at its boundary: a person as wide as the diagonal is listed (the half may fit along it)
    assert region_holds_visible_half(RECT, DIAGONAL - 1e-12)


# --- [mask]: convex as given (docs/CONFIG.md "What is done to each polygon") ------------------------------------------
def masked(points) -> dict:
    """DESIGN §7's cell with a polygon mask near the robot (danger zone widened so Z1 holds around it)."""
    data = tomllib.loads(design7_text("manual"))
    data["mask"] = {"polygon": points}
    data["zones"][0]["circle"] = [0.0, 0.0, 3.6]
    data["zones"][1]["circle"] = [0.0, 0.0, 4.5]
    return data


def mask_refusal(points):
    return [(e.key, "convex" in e.rule) for e in CellConfig.problems_of(masked(points))]


TRIANGLE = [[0.0, 0.0], [0.4, 0.0], [0.0, 0.4]]


@pytest.mark.parametrize("points", [
    TRIANGLE,                                                       # counter-clockwise
    TRIANGLE[::-1],                                                 # clockwise
    [[0.0, 0.0], [0.4, 0.1], [0.3, 0.5], [-0.1, 0.3]],              # a tilted quadrilateral
    [[0.0, 0.0], [0.2, -1e-9], [0.4, 0.0], [0.4, 0.4], [0.0, 0.4]],  # a point 1 nm outside the bottom edge: convex
], ids=["triangle-ccw", "triangle-cw", "tilted-quad", "nearly-collinear-bulge"])
def test_a_convex_mask_polygon_is_accepted_in_either_orientation(points):
    """Every turn of the same sign, the turning one full circle: accepted, its points kept (nothing hulled away)."""
    assert mask_refusal(points) == []
    cfg = CellConfig.from_dict(masked(points))
    assert len(cfg.mask.core) == len(points)


@pytest.mark.parametrize("points", [
    [[0.0, 0.0], [0.2, 0.0], [0.2, 0.0], [0.4, 0.0], [0.4, 0.4], [0.0, 0.4]],   # repeated, on a straight edge
    [[0.0, 0.0], [0.4, 0.0], [0.4, 0.0], [0.4, 0.0], [0.4, 0.4]],               # three times the same point
    [[0.0, 0.0], [0.2, 1e-9], [0.4, 0.0], [0.4, 0.4], [0.0, 0.4]],              # a 1 nm dent: not convex
    [[math.cos(math.pi / 2 + 4 * math.pi * k / 5) * 0.4, math.sin(math.pi / 2 + 4 * math.pi * k / 5) * 0.4]
     for k in range(5)],                                                        # a five-pointed star (turns twice)
], ids=["repeated-on-edge", "thrice", "nearly-collinear-dent", "star"])
def test_a_mask_with_a_repeated_point_a_dent_or_a_crossing_is_refused(points):
    """'no repeated point, no crossing': a repeated point is refused even where it lies on a straight edge (its
    turn is zero, so only the repeated-point rule sees it); a star has every turn of one sign but turns 4 pi."""
    assert mask_refusal(points) == [("mask.polygon", True)]


# --- H4, S3: the pose-lag reach of the machine's self band, by hand ----------------------------------------------------
def agv_cell(*, depth_ttl=100, machine_ttl=100, extra="", safe=1.0, max_speed=1.0, standstill=0.02, yaw=1.0,
             length=1.0, width=0.6, skew=10) -> CellConfig:
    """A blockade cell: depth camera cam1, machine source agv (each with its own ttl_ms), ``extra`` sources."""
    return CellConfig.from_toml(f"""
schema_version = 1
name = "lag"
profile = "blockade"

[timing]
ttl_ms = 100
loss_timeout_ms = 2000
max_source_ttl_ms = 1000
hold_ms = 1000
max_cycle_ms = 50
skew_ms = {skew}
output_latency_ms = 10
stopping_time_ms = 200

[speeds]
safe = {safe}
warn = {safe / 2}

[cell]
floor = [-10.0, -10.0, 10.0, 10.0]
grid_resolution_m = 0.25
self_tolerance_m = 0.05

[approach]
kind = "horizontal"

[machine]
source = "agv"
length_m = {length}
width_m = {width}
max_speed_mps = {max_speed}
reaction_time_ms = 500
deceleration_mps2 = 1.0
standstill_tolerance_mps = {standstill}
max_yaw_rate_rps = {yaw}

[[sources]]
id = "cam1"
role = "depth"
integrity = "crc32"
ttl_ms = {depth_ttl}
{IN_PROCESS}
[[sources]]
id = "agv"
role = "machine"
integrity = "hmac"
key_hex = "{AGV_KEY_HEX}"
ttl_ms = {machine_ttl}
""" + extra)


def with_ttl(ident: str, role: str, key_hex: str, ttl_ms: int) -> str:
    return hmac_source(ident, role, key_hex) + f"ttl_ms = {ttl_ms}\n"


RTLS_500 = with_ttl("rtls", "rtls", RTLS_KEY_HEX, 500)     # tag reader: does not judge the machine's own area
GATE_600 = with_ttl("gate", "gate", GATE_KEY_HEX, 600)     # people count: neither


def by_hand(lag_s: float, speed: float, length: float, width: float, yaw: float) -> float:
    """docs/CONFIG.md: speed x lag + half diagonal x turn (yaw bound x lag, at most a half turn) + the region's arc
    allowance (MAX_SAGITTA_M) and rounding allowance (ROUNDING_M)."""
    turn = min(yaw * lag_s, math.pi)
    return speed * lag_s + math.sqrt(length ** 2 + width ** 2) / 2 * turn + MAX_SAGITTA_M + ROUNDING_M


def test_the_machine_sources_ttl_sets_the_lag_when_it_is_the_largest_involved():
    """Machine TTL 300 ms, camera 100 ms, cell ttl_ms 100; a tag reader (500 ms) and a gate (600 ms) with larger
    TTLs are not involved: they never place the body or a detection. Lag 300 + 10 ms skew = 0.31 s; 1 m/s; half
    diagonal of the 1 x 0.6 body sqrt(1.36) / 2 = 0.583 m, turn 0.31 rad: 0.31 + 0.181 + 0.005 = 0.496 m."""
    cfg = agv_cell(machine_ttl=300, extra=RTLS_500 + GATE_600)
    assert pose_lag_reach_m(cfg) == pytest.approx(by_hand(0.31, 1.0, 1.0, 0.6, 1.0), rel=1e-12, abs=0)
    assert pose_lag_reach_m(cfg) == pytest.approx(0.496, abs=5e-4)


def test_the_depth_sources_ttl_sets_the_lag_when_it_is_the_largest_involved():
    """Camera TTL 400 ms, machine 100 ms, tag reader 500 ms (not involved): lag 0.41 s."""
    cfg = agv_cell(depth_ttl=400, extra=RTLS_500)
    assert pose_lag_reach_m(cfg) == pytest.approx(by_hand(0.41, 1.0, 1.0, 0.6, 1.0), rel=1e-12, abs=0)


def test_a_person_detectors_ttl_counts_in_the_lag():
    """A person detector's detections are compared with the body too: its 450 ms TTL, the largest, gives 0.46 s."""
    cfg = agv_cell(extra=with_ttl("hog", "person_detector", HOG_KEY_HEX, 450) + GATE_600)
    assert pose_lag_reach_m(cfg) == pytest.approx(by_hand(0.46, 1.0, 1.0, 0.6, 1.0), rel=1e-12, abs=0)


def test_the_lag_takes_the_skew_and_the_turn_term_takes_the_half_diagonal():
    """A long narrow body (2 x 0.4, half diagonal sqrt(4.16) / 2 = 1.020 m), yaw bound 2 rad/s, skew 90 ms, TTLs
    100 ms: lag 0.19 s, turn 0.38 rad: 0.19 + 0.3876 + 0.005 = 0.5826 m."""
    cfg = agv_cell(length=2.0, width=0.4, yaw=2.0, skew=90)
    assert pose_lag_reach_m(cfg) == pytest.approx(by_hand(0.19, 1.0, 2.0, 0.4, 2.0), rel=1e-12, abs=0)
    assert pose_lag_reach_m(cfg) == pytest.approx(0.5826, abs=1e-4)


def test_the_turn_is_at_most_a_half_turn():
    """Yaw bound 10 rad/s over a 0.41 s lag (camera TTL 400 ms + skew) would be 4.1 rad: the turn is capped at pi."""
    cfg = agv_cell(depth_ttl=400, yaw=10.0)
    assert pose_lag_reach_m(cfg) == pytest.approx(0.41 + math.sqrt(1.36) / 2 * math.pi + MAX_SAGITTA_M + ROUNDING_M,
                                                  rel=1e-12, abs=0)


def test_the_speed_bound_is_the_maximum_speed_not_the_permitted_fraction():
    """safe = 0.5: the kernel permits 0.5 m/s, but the bound is the machine's maximum, 1 m/s (the larger)."""
    cfg = agv_cell(safe=0.5)
    assert pose_lag_reach_m(cfg) == pytest.approx(by_hand(0.11, 1.0, 1.0, 0.6, 1.0), rel=1e-12, abs=0)


def test_a_slow_machine_moves_at_its_standstill_tolerance():
    """max_speed_mps 0.01 below the standstill tolerance 0.05 m/s: a stopped machine may report up to 0.05 m/s,
    so the speed bound is 0.05 (safe = 1)."""
    cfg = agv_cell(max_speed=0.01, standstill=0.05)
    assert pose_lag_reach_m(cfg) == pytest.approx(by_hand(0.11, 0.05, 1.0, 0.6, 1.0), rel=1e-12, abs=0)


def test_the_bundled_agv_cells_self_band_reaches_0_414_m():
    """docs/CONFIG.md: the bundled AGV cell (TTL 200 ms, skew 10 ms, 1 m/s, 0.8 x 0.5 body) with its 0.1 m band
    reaches 0.414 m: 0.1 + 0.21 + sqrt(0.89) / 2 x 0.21 + 0.005; a 0.3 m person's visible half fits."""
    cfg = CellConfig.from_toml((CELLS / "seed000_agv.toml").read_text())
    assert round(cfg.self_tolerance_m + pose_lag_reach_m(cfg), 3) == 0.414
    assert any("self band" in p for p in cfg.person_hiding_places())


# --- describe(): times in integer milliseconds -------------------------------------------------------------------------
def test_describe_gives_each_sources_times_in_whole_milliseconds():
    """Times are written in integer milliseconds: a 150 ms TTL is 150 (an int, '150' in JSON), not 150.0."""
    cfg = agv_cell(depth_ttl=150)
    cam = next(s for s in describe(cfg)["sources"] if s["id"] == "cam1")
    assert type(cam["ttl_ms"]) is int and cam["ttl_ms"] == 150
    assert type(cam["loss_timeout_ms"]) is int and cam["loss_timeout_ms"] == 2000
    assert json.dumps({"ttl_ms": cam["ttl_ms"], "loss_timeout_ms": cam["loss_timeout_ms"]}) == \
        '{"ttl_ms": 150, "loss_timeout_ms": 2000}'


# --- redacted_raw(): the configuration as given -------------------------------------------------------------------------
def test_redacted_raw_gives_a_value_json_cannot_hold_as_text_like_the_hash():
    """A CellConfig may carry any mapping as ``raw`` (the parser's is already plain JSON). A TOML datetime in it is
    given as its text, as ``hash`` does (json default=str), not a TypeError; keys are still replaced."""
    cfg = agv_cell()
    when = tomllib.loads("made = 1979-05-27T07:32:00")["made"]
    assert isinstance(when, datetime.datetime)
    raw = {"name": "x", "made": when, "sources": [{"id": "agv", "key_hex": AGV_KEY_HEX}]}
    out = dataclasses.replace(cfg, raw=raw).redacted_raw()
    assert out == {"name": "x", "made": "1979-05-27 07:32:00",
                   "sources": [{"id": "agv", "key_sha256": hashlib.sha256(bytes.fromhex(AGV_KEY_HEX)).hexdigest()}]}


@pytest.mark.parametrize("sources", [None, 3, "cam1"])
def test_redacted_raw_leaves_a_sources_entry_that_is_not_a_list_as_given(sources):
    cfg = dataclasses.replace(agv_cell(), raw={"name": "x", "sources": sources})
    assert cfg.redacted_raw() == {"name": "x", "sources": sources}
    assert dataclasses.replace(agv_cell(), raw={"name": "x"}).redacted_raw() == {"name": "x"}


# --- the upper ends of the key and approach ranges: inclusive (docs/CONFIG.md) ---------------------------------------
def refusals(data) -> list[tuple[str, str]]:
    return [(e.key, e.rule) for e in CellConfig.problems_of(data)]


KEY_256 = "0123456789abcdef" * 16   # 256 hex digits: a 128-byte HMAC key


def test_an_hmac_key_of_256_hex_digits_is_accepted_and_one_of_258_is_refused():
    """docs/CONFIG.md, [[sources]]: hmac with key_hex of 32..256 hex digits, an even number. 256 digits (128 bytes)
    is the largest key accepted; 258 digits, even, are refused naming the key and the rule."""
    data = tomllib.loads(BLOCKADE_TEXT)
    data["sources"][1]["key_hex"] = KEY_256
    assert refusals(data) == []
    key = CellConfig.from_dict(data).source("agv").key
    assert key == bytes.fromhex(KEY_256) and len(key) == 128
    data["sources"][1]["key_hex"] = KEY_256 + "00"
    assert refusals(data) == [("sources[1].key_hex", "must be 32..256 hex digits (an even number)")]


@pytest.mark.parametrize("key, rule", [
    ("K_mm_s", "must be 1600..10000 mm/s"),
    ("S_R_mm", "must be 0..10000 mm"),
    ("S_T_mm", "must be 0..10000 mm"),
    ("S_W_mm", "must be 0..10000 mm"),
])
def test_a_horizontal_approach_value_of_10000_is_accepted_and_10000_5_refused(key, rule):
    """docs/CONFIG.md, [approach]: K_mm_s 1600..10000, S_R_mm, S_T_mm, S_W_mm each 0..10000, both ends included.
    10000 is taken as given; 10000.5 is refused naming approach.<key> and the range (a blockade cell: no danger
    zone to size, so the range is the only rule in play)."""
    data = tomllib.loads(BLOCKADE_TEXT)
    data["approach"][key] = 10_000.0
    assert refusals(data) == []
    assert dict(CellConfig.from_dict(data).approach)[key] == 10_000.0
    data["approach"][key] = 10_000.5
    assert refusals(data) == [(f"approach.{key}", rule)]


def test_the_largest_horizontal_approach_gives_seed_001s_distance_by_hand():
    """Seed 001 eq. 3, S = K x ΣT + C + S_R + S_T + S_W, with every term at its largest: the blockade cell's ΣT is
    200 ms TTL + 10 ms skew + 50 ms cycle + 300 ms stopping = 0.56 s, C = max(850, 1200 - 0.4 x 0) = 1200 mm, so
    S = 10000 x 0.56 + 1200 + 3 x 10000 = 36800 mm."""
    data = tomllib.loads(BLOCKADE_TEXT)
    data["approach"].update(K_mm_s=10_000.0, S_R_mm=10_000.0, S_T_mm=10_000.0, S_W_mm=10_000.0)
    cfg = CellConfig.from_dict(data)
    assert cfg.timing.response_time_s == pytest.approx(0.56, abs=1e-12)
    assert cfg.danger_distance_mm == pytest.approx(36_800.0, abs=1e-6)


# --- S3: the restart check's places, joined, and the guarantees it withdraws -------------------------------------------
FENCED = "the envelope is fenced"
CAM1_WITHDRAWN = ("source cam1: integrity 'crc32' withdraws masquerade detection (DESIGN §7 worked example: the camera "
                  "is wired to the arbiter in-process, no socket)")


def design7_with(restart: str = "automatic", *, mask_radius: float | None = None, tolerance: float = 0.1,
                 exception: dict | None = None, reason: str | None = None) -> dict:
    """DESIGN §7's cell (danger circle 3.2 m: S = 1600 x 0.67 + 1200 + 690 = 2962 mm, so a mask up to 0.238 m fits
    inside it) with a circular mask of the given radius, a self band, one exception and a restart reason."""
    data = tomllib.loads(design7_text(restart))
    data["cell"]["self_tolerance_m"] = tolerance
    if mask_radius is not None:
        data["mask"] = {"circle": [0.0, 0.0, mask_radius]}
    if exception is not None:
        data["exceptions"] = [{"tag": "T-1", "zones": ["warning"], "envelope_radius_m": 1.0,
                               "max_duration_ms": 5000} | exception]
    if reason is not None:
        data["restart"]["automatic_reason"] = reason
    return data


RAILED = {"shadow_allowance_m": 0.5, "shadow_reason": "railed lane"}


def test_automatic_restart_names_every_place_a_person_fits_unseen_joined_by_semicolons():
    """docs/CONFIG.md [restart]: automatic without a reason is refused where a person fits unseen, naming each place.
    Mask 0.2 m + band 0.1 m is a 0.3 m circle: a 0.3 m person fits it exactly (a circle holds the visible half iff it
    holds the disc); the exception's 0.5 m allowance holds the 0.3 m disc. Both listed, in that order, '; '-joined."""
    data = design7_with(mask_radius=0.2, exception=RAILED)
    assert refusals(data) == [("restart.mode", "'automatic' needs restart.automatic_reason: a person (a 0.3 m disc) "
                               "fits unseen in the masked envelope with its 0.1 m self band; exception T-1's 0.5 m "
                               "shadow allowance (S3)")]
    cfg = CellConfig.from_dict(design7_with(mask_radius=0.2, exception=RAILED, reason=FENCED))
    assert cfg.person_hiding_places() == ["the masked envelope with its 0.1 m self band",
                                          "exception T-1's 0.5 m shadow allowance"]


def test_automatic_restart_over_a_mask_too_small_for_a_person_needs_no_reason():
    """Mask 0.04 m + band 0.1 m: a 0.14 m circle, 0.28 m across, holds no 0.3 m person (nor their visible half):
    accepted without a reason, nothing listed, nothing withdrawn but the camera's masquerade detection."""
    cfg = CellConfig.from_dict(design7_with(mask_radius=0.04))
    assert cfg.restart_mode == "automatic" and cfg.person_hiding_places() == []
    assert cfg.withdrawn_guarantees() == [CAM1_WITHDRAWN]


def test_withdrawn_guarantees_list_the_automatic_restart_and_the_shadow_allowance_with_their_reasons():
    """docs/CONFIG.md: the camera's crc32, the automatic restart's reason and the shadow allowance's reason are each
    a withdrawn guarantee, in that order, with the reason in brackets."""
    cfg = CellConfig.from_dict(design7_with(mask_radius=0.2, exception=RAILED, reason=FENCED))
    assert cfg.withdrawn_guarantees() == [
        CAM1_WITHDRAWN,
        f"restart: automatic restart withdraws the restart interlock (S3) ({FENCED})",
        "exception T-1: shadow allowance 0.5 m is a blind region while muted (H2, S3) (railed lane)"]
    assert describe(cfg)["withdrawn_guarantees"] == cfg.withdrawn_guarantees()


def test_a_manual_restart_cell_does_not_list_the_restart_as_withdrawn():
    """Manual restart keeps the interlock: over the same mask and exception only the camera and the allowance show."""
    cfg = CellConfig.from_dict(design7_with("manual", mask_radius=0.2, exception=RAILED))
    assert cfg.restart_mode == "manual"
    assert cfg.withdrawn_guarantees() == [
        CAM1_WITHDRAWN, "exception T-1: shadow allowance 0.5 m is a blind region while muted (H2, S3) (railed lane)"]


def test_a_person_sized_shadow_allowance_without_a_reason_is_refused_with_the_rule():
    """docs/CONFIG.md [[exceptions]]: an allowance of at least min_person_diameter_m (here exactly 0.3 m) is accepted
    only with shadow_reason; a manual cell, so the restart check adds nothing."""
    data = design7_with("manual", exception={"shadow_allowance_m": 0.3})
    assert refusals(data) == [("exceptions[0].shadow_allowance_m",
                               "0.3 m can hold a person (a 0.3 m disc) unseen while muted: give shadow_reason (the "
                               "risk assessment), or less than people.min_person_diameter_m (H2, S3)")]


# --- [[exceptions]] and [class_margins]: ranges at their bounds --------------------------------------------------------
@pytest.mark.parametrize("reason", ["", "   ", "x" * 513])
def test_a_blank_or_overlong_shadow_reason_is_refused(reason):
    """docs/CONFIG.md [[exceptions]]: shadow_reason is 1..512 characters (not only spaces); an empty one is refused,
    not taken as absent. The allowance (0.1 m) needs no reason, so only the reason's rule is in play."""
    data = design7_with(exception={"shadow_allowance_m": 0.1, "shadow_reason": reason})
    assert refusals(data) == [("exceptions[0].shadow_reason", "1..512 characters")]


def test_a_shadow_reason_of_512_characters_is_accepted_and_shown():
    cfg = CellConfig.from_dict(design7_with(exception={"shadow_allowance_m": 0.1, "shadow_reason": "x" * 512}))
    assert cfg.exceptions[0].shadow_reason == "x" * 512
    assert cfg.withdrawn_guarantees()[-1] == f"exception T-1: shadow allowance 0.1 m is a blind region while muted " \
                                             f"(H2, S3) ({'x' * 512})"


def nested_warnings(n: int) -> dict:
    """DESIGN §7's cell with its danger zone and n nested warning zones w0..w(n-1), radii 4.5 + 0.05 k m."""
    data = tomllib.loads(design7_text())
    data["zones"] = [data["zones"][0]] + [{"name": f"w{k}", "kind": "warning", "circle": [0.0, 0.0, 4.5 + 0.05 * k]}
                                          for k in range(n)]
    return data


def test_an_exception_may_name_16_zones_but_not_17():
    """docs/CONFIG.md [[exceptions]]: zones lists 1..16 names, both ends included (17 distinct warning zones here)."""
    data = nested_warnings(17)
    data["exceptions"] = [{"tag": "T-1", "zones": [f"w{k}" for k in range(16)], "envelope_radius_m": 1.0,
                           "max_duration_ms": 5000}]
    assert refusals(data) == []
    assert CellConfig.from_dict(data).exceptions[0].zones == tuple(f"w{k}" for k in range(16))
    data["exceptions"][0]["zones"].append("w16")
    assert refusals(data) == [("exceptions[0].zones", "must name 1..16 zones")]


def test_an_unknown_zone_name_is_quoted_in_at_most_120_characters():
    """A 200-character unknown name: the rule is its first 120 characters, "unknown zone '" (14) and 106 of the
    name, so a refusal never carries an unbounded configured string."""
    data = design7_with(exception={"zones": ["z" * 200]})
    rule = "unknown zone '" + "z" * 106
    assert len(rule) == 120
    assert refusals(data) == [("exceptions[0].zones", rule)]


def test_a_class_margin_of_20_m_is_accepted_and_20_5_refused():
    """docs/CONFIG.md [class_margins]: 0..20 m, 20 included."""
    data = tomllib.loads(design7_text())
    data["class_margins"] = {"human": 20.0}
    assert refusals(data) == []
    assert CellConfig.from_dict(data).class_margin("human") == 20.0
    data["class_margins"] = {"human": 20.5}
    assert refusals(data) == [("class_margins.human", "must be 0..20.0 m (a class can only enlarge margins)")]


# --- H4: a depth source's height against the machine's (docs/CONFIG.md "The floor it hides") ----------------------------
def blockade_with(*, machine_height: float = 0.5, cam_height: float | None = None, person_height: float | None = None,
                  machine_first: bool = False) -> dict:
    data = tomllib.loads(BLOCKADE_TEXT)
    data["machine"]["height_m"] = machine_height
    if cam_height is not None:
        data["sources"][0]["height_m"] = cam_height
    if person_height is not None:
        data["people"] = {"min_person_height_m": person_height}
    if machine_first:
        data["sources"].reverse()
    return data


def test_a_depth_source_at_the_machines_height_is_refused_and_one_just_above_accepted():
    """'A height_m at or below the machine's height is refused (the shadow would be unbounded)': 0.5 m over a 0.5 m
    machine is refused naming the source and both heights; 0.501 m is accepted."""
    assert refusals(blockade_with(cam_height=0.5)) == [
        ("sources[0].height_m", "0.5 m must be above the machine's 0.5 m: its floor shadow would be unbounded (H4)")]
    assert refusals(blockade_with(cam_height=0.501)) == []


def test_a_machine_source_listed_first_does_not_stop_the_depth_sources_check():
    """The machine source first, the camera second at 0.4 m under a 0.5 m machine: the camera is still checked."""
    assert refusals(blockade_with(cam_height=0.4, machine_first=True)) == [
        ("sources[1].height_m", "0.4 m must be above the machine's 0.5 m: its floor shadow would be unbounded (H4)")]


def test_a_machine_as_tall_as_the_smallest_person_needs_each_depth_sources_height():
    """'required in a blockade cell whose machine is not lower than min_person_height_m': a 1.0 m machine and the
    default 1.0 m person, the camera without height_m: refused with the rule. With height_m 2.0 accepted (only depth
    sources have a height: the machine source is not asked for one); a 0.99 m machine needs none."""
    assert refusals(blockade_with(machine_height=1.0)) == [
        ("sources[0].height_m", "required: the machine (1.0 m) is not lower than the smallest person (1.0 m), so the "
                                "floor it hides from this source stays unknown and the kernel must know where it is "
                                "(H4)")]
    assert refusals(blockade_with(machine_height=1.0, cam_height=2.0)) == []
    assert refusals(blockade_with(machine_height=1.0, cam_height=2.0, machine_first=True)) == []
    assert refusals(blockade_with(machine_height=0.99)) == []


def test_the_smallest_persons_height_decides_whether_the_depth_height_is_required():
    """[people] min_person_height_m = 1.5: a 1.2 m machine is lower than every person, so no height is required
    (with the default 1.0 m person it would be), and the cell carries the 1.5 m."""
    cfg = CellConfig.from_dict(blockade_with(machine_height=1.2, person_height=1.5))
    assert cfg.min_person_height_m == 1.5
    assert [k for k, _ in refusals(blockade_with(machine_height=1.2))] == ["sources[0].height_m"]


# --- [machine], [people], [timing]: each range at its documented bounds (docs/CONFIG.md) ------------------------------
def blockade_cell(section: str | None = None, key: str | None = None, value=None) -> dict:
    """The blockade cell with its camera mounted at 50 m (above any machine height the range allows, so the H4
    shadow check never decides a row), and ``[section] key = value`` if given."""
    data = tomllib.loads(BLOCKADE_TEXT)
    data["sources"][0]["height_m"] = 50.0
    if section is not None:
        data.setdefault(section, {})[key] = value
    return data


# One row per key: the bound itself (accepted, and carried as given), a value just past it (refused under the dotted
# key with the range and its unit as docs/CONFIG.md writes it: "0 < value <= hi" for an open lower bound).
BOUNDS = [
    ("machine", "height_m", 20.0, 20.5, "must be 0 < value <= 20.0 m", lambda c: c.machine.height_m),
    ("machine", "standstill_tolerance_mps", 0.05, 0.06, "must be 0.0..0.05 m/s",
     lambda c: c.machine.standstill_tolerance_mps),
    ("machine", "max_yaw_rate_rps", 10.0, 10.5, "must be 0 < value <= 10.0 rad/s",
     lambda c: c.machine.max_yaw_rate_rps),
    ("people", "approach_speed_mps", 10.0, 10.5, "must be 1.6..10.0 m/s (ISO 13855 walking speed at least)",
     lambda c: c.person_speed_mps),
    ("people", "min_person_diameter_m", 1.0, 1.01, "must be 0.2..1.0 m (S3)", lambda c: c.min_person_diameter_m),
    ("people", "min_person_diameter_m", 0.2, 0.19, "must be 0.2..1.0 m (S3)", lambda c: c.min_person_diameter_m),
    ("people", "min_person_height_m", 2.5, 2.51, "must be 0.5..2.5 m (H4)", lambda c: c.min_person_height_m),
    ("people", "min_person_height_m", 0.5, 0.49, "must be 0.5..2.5 m (H4)", lambda c: c.min_person_height_m),
    ("timing", "skew_ms", 600_000, 600_001, "must be 0..600000 ms", lambda c: c.timing.skew_ns // 1_000_000),
    ("timing", "output_latency_ms", 600_000, 600_001, "must be 0..600000 ms",
     lambda c: c.timing.output_latency_ns // 1_000_000),
    ("timing", "perception_delay_ms", 600_000, 600_001, "must be 0..600000 ms",
     lambda c: c.timing.perception_delay_ns // 1_000_000),
]


@pytest.mark.parametrize("section, key, bound, past, rule, read", BOUNDS,
                         ids=[f"{s}.{k}={b}" for s, k, b, *_ in BOUNDS])
def test_a_value_at_its_documented_bound_is_accepted_and_one_just_past_it_refused(section, key, bound, past, rule,
                                                                                  read):
    """docs/CONFIG.md: [machine] height_m 0 < value <= 20, standstill_tolerance_mps 0..0.05, max_yaw_rate_rps
    0 < value <= 10; [people] approach_speed_mps 1.6..10, min_person_diameter_m 0.2..1.0, min_person_height_m
    0.5..2.5; [timing] skew_ms, output_latency_ms, perception_delay_ms 0..600000 ms (">= 0" times: the upper bound
    is the general 10 minutes). Pins each key's path, bound and unit, and the '<' mutant of ``ms``'s closed range."""
    assert refusals(blockade_cell(section, key, bound)) == []
    assert read(CellConfig.from_dict(blockade_cell(section, key, bound))) == bound
    assert refusals(blockade_cell(section, key, past)) == [(f"{section}.{key}", rule)]


@pytest.mark.parametrize("key, rule, read", [
    ("height_m", "must be 0 < value <= 20.0 m", lambda m: m.height_m),
    ("max_yaw_rate_rps", "must be 0 < value <= 10.0 rad/s", lambda m: m.max_yaw_rate_rps),
])
def test_an_open_lower_bound_of_the_machine_refuses_zero_and_takes_a_millimetre(key, rule, read):
    """docs/CONFIG.md [machine]: height_m and max_yaw_rate_rps are '0 < value': 0 itself is refused (a machine
    without height, or one that cannot turn), 0.001 accepted."""
    assert refusals(blockade_cell("machine", key, 0.0)) == [(f"machine.{key}", rule)]
    assert refusals(blockade_cell("machine", key, 0)) == [(f"machine.{key}", rule)]
    assert read(CellConfig.from_dict(blockade_cell("machine", key, 0.001)).machine) == 0.001


def test_holonomic_defaults_to_false_is_read_when_given_and_must_be_a_bool():
    """docs/CONFIG.md [machine]: holonomic (bool, default false)."""
    assert CellConfig.from_dict(blockade_cell()).machine.holonomic is False
    assert CellConfig.from_dict(blockade_cell("machine", "holonomic", True)).machine.holonomic is True
    assert CellConfig.from_dict(blockade_cell("machine", "holonomic", False)).machine.holonomic is False
    assert refusals(blockade_cell("machine", "holonomic", "yes")) == [("machine.holonomic", "must be bool")]
    assert refusals(blockade_cell("machine", "holonomic", 1)) == [("machine.holonomic", "must be bool")]


def test_a_restart_mode_other_than_manual_or_automatic_is_refused():
    """docs/CONFIG.md [restart]: mode is "manual" (default) or "automatic"."""
    for mode in ("auto", "Manual", ""):
        assert refusals(blockade_cell("restart", "mode", mode)) == [("restart.mode", "must be 'manual' or 'automatic'")]
    assert CellConfig.from_dict(blockade_cell()).restart_mode == "manual"


# --- [cell]: whole millimetres ----------------------------------------------------------------------------------------
def test_a_floor_or_resolution_that_is_not_whole_millimetres_is_refused_naming_the_grid_rule():
    """docs/CONFIG.md [cell]: floor bounds and grid_resolution_m are exact multiples of 1 mm (docs/WIRE_FORMAT.md
    grid); its own examples: 6.0005 and 0.0125 are not, 6.9 is."""
    data = blockade_cell("cell", "floor", [0.0, 0.0, 6.0005, 10.0])
    assert refusals(data) == [("cell.floor", "bounds must be exact multiples of 1 mm (docs/WIRE_FORMAT.md grid)")]
    data = blockade_cell("cell", "grid_resolution_m", 0.0125)
    assert refusals(data) == [("cell.grid_resolution_m",
                               "must be an exact multiple of 1 mm (docs/WIRE_FORMAT.md grid)")]
    assert refusals(blockade_cell("cell", "floor", [0.0, 0.0, 6.9, 10.0])) == []


# --- [[sources]]: integrity and the masquerade withdrawal (C3, C4) ----------------------------------------------------
CAM_INTEGRITY = "sources[0].integrity"
NO_MASQUERADE = ("does not detect masquerade: use 'hmac', or withdraw masquerade detection explicitly with "
                 "masquerade_withdrawn_reason (C4)")


@pytest.mark.parametrize("reason", ["", "   ", "x" * 513])
def test_a_blank_or_overlong_masquerade_withdrawal_is_refused(reason):
    """docs/CONFIG.md [[sources]]: masquerade_withdrawn_reason is 1..512 characters, not only spaces; an empty one is
    refused as such, not taken as absent (which would be the integrity refusal)."""
    data = blockade_cell()
    data["sources"][0]["masquerade_withdrawn_reason"] = reason
    assert refusals(data) == [("sources[0].masquerade_withdrawn_reason", "1..512 characters")]


@pytest.mark.parametrize("reason", ["x", "x" * 512])
def test_a_masquerade_withdrawal_of_1_or_512_characters_is_accepted_and_shown(reason):
    data = blockade_cell()
    data["sources"][0]["masquerade_withdrawn_reason"] = reason
    cfg = CellConfig.from_dict(data)
    assert cfg.source("cam1").masquerade_withdrawn_reason == reason
    assert cfg.withdrawn_guarantees() == [f"source cam1: integrity 'crc32' withdraws masquerade detection ({reason})"]


@pytest.mark.parametrize("integrity", ["crc32", "none"])
def test_a_camera_without_hmac_or_a_withdrawal_is_refused_naming_c4(integrity):
    """C4: a non-hmac source must withdraw masquerade detection explicitly."""
    data = blockade_cell()
    data["sources"][0]["integrity"] = integrity
    del data["sources"][0]["masquerade_withdrawn_reason"]
    assert refusals(data) == [(CAM_INTEGRITY, f"'{integrity}' {NO_MASQUERADE}")]


def test_an_hmac_source_withdraws_nothing():
    """docs/CONFIG.md: masquerade_withdrawn_reason is refused for an hmac source; without one, the source carries
    no withdrawal (an empty reason) and no withdrawn guarantee."""
    data = blockade_cell()
    data["sources"][1]["masquerade_withdrawn_reason"] = "a reason"
    assert refusals(data) == [("sources[1].masquerade_withdrawn_reason",
                               "an hmac source detects masquerade: nothing to withdraw")]
    cfg = CellConfig.from_dict(blockade_cell())
    assert cfg.source("agv").integrity == "hmac" and cfg.source("agv").masquerade_withdrawn_reason == ""
    assert [g for g in cfg.withdrawn_guarantees() if "agv" in g] == []


# --- [[exceptions]]: a one-character shadow reason --------------------------------------------------------------------
def test_a_shadow_reason_of_one_character_is_accepted():
    """docs/CONFIG.md [[exceptions]]: shadow_reason is 1..512 characters: one is enough."""
    cfg = CellConfig.from_dict(design7_with(exception={"shadow_allowance_m": 0.1, "shadow_reason": "x"}))
    assert cfg.exceptions[0].shadow_reason == "x"
