"""kernel.config: refusals and boundaries the mutation campaign found untested (docs/mutation/kernel.config.md).

Each case breaks one entry of the DESIGN §7 cell or the small blockade cell of ``tests/kernel/test_config_mutation``
and expects the exact ``ConfigError(key, rule)`` of docs/CONFIG.md, or accepts an entry exactly at its documented
bound: ``[restart]`` (S3: the table, the reason and that a reason goes only with automatic restart), ``[people]``
(the response time's own range before the ΣT rule), a source's loss timeout against its own TTL (C2), polygon
shapes (64 points at most, a mask convex as given, collinear points enclosing nothing), the +-1000 m coordinate
bound, a source's mounting height (H4), and `[timing]`'s live-loop keys (W1: `cycle_ms` at most half of
`max_cycle_ms`; the bounds on a source's own TTL and loss timeout), with every time in integer nanoseconds.
"""
from __future__ import annotations

import math

import pytest

from kernel import CellConfig
from tests.kernel.test_config_mutation import DROP, POSITIVE_MS, blockade, case, refusal, zones

REASON_RULE = "1..512 characters"
CONVEX_RULE = ("must be a convex polygon, its points in order (a non-convex mask is never replaced by its hull: "
               "that would stop watching its notches, V1)")
MANUAL = (("restart",), {"mode": "manual"})


def regular_polygon(n: int, radius: float, cx: float = 0.0, cy: float = 0.0) -> list[list[float]]:
    return [[cx + radius * math.cos(2 * math.pi * k / n), cy + radius * math.sin(2 * math.pi * k / n)]
            for k in range(n)]


REFUSALS = [
    # [restart] (S3)
    case("restart-not-a-table", zones((("restart",), "manual")), "restart", "must be a table"),
    case("restart-unknown-key", zones((("restart", "delay_ms"), 100)), "restart.delay_ms",
         "unknown key (allowed: automatic_reason, mode)"),
    case("restart-reason-blank", zones((("restart", "automatic_reason"), "   ")), "restart.automatic_reason",
         REASON_RULE),
    case("restart-reason-513", zones((("restart", "automatic_reason"), "r" * 513)), "restart.automatic_reason",
         REASON_RULE),
    case("restart-reason-with-manual", zones((("restart",), {"mode": "manual", "automatic_reason": "fenced"})),
         "restart.automatic_reason", "only goes with mode = 'automatic'"),
    case("restart-reason-without-mode", zones((("restart",), {"automatic_reason": "fenced"})),
         "restart.automatic_reason", "only goes with mode = 'automatic'"),
    # [people]: 1 ms passes the response time's own range and is then below ΣT = 670 ms (Z1)
    case("people-response-1ms", zones((("people", "response_time_ms"), 1)), "people.response_time_ms",
         "must be >= ΣT = 670 ms (Z1)"),
    # a source's loss timeout against its own TTL (C2)
    case("source-loss-equals-ttl", zones((("sources", 0, "ttl_ms"), 150), (("sources", 0, "loss_timeout_ms"), 150)),
         "sources[0].loss_timeout_ms", "must be > this source's ttl_ms (C2)"),
    case("source-loss-below-ttl", zones((("sources", 0, "ttl_ms"), 150), (("sources", 0, "loss_timeout_ms"), 100)),
         "sources[0].loss_timeout_ms", "must be > this source's ttl_ms (C2)"),
    # polygons
    case("polygon-65-points", zones((("zones", 1, "circle"), DROP),
                                    (("zones", 1, "polygon"), regular_polygon(65, 4.0))),
         "zones[1].polygon", "must list 3..64 [x, y] points"),
    case("polygon-collinear", zones((("zones", 1, "circle"), DROP),
                                    (("zones", 1, "polygon"), [[-4.0, 0.0], [0.0, 0.0], [4.0, 0.0]])),
         "zones[1].polygon", "must enclose an area (its points are collinear)"),
    case("mask-not-convex", zones(MANUAL, (("mask",), {"polygon": [[-0.5, -0.5], [0.5, -0.5], [0.0, 0.0],
                                                                    [0.5, 0.5], [-0.5, 0.5]]})),
         "mask.polygon", CONVEX_RULE),
    case("mask-points-out-of-order", zones(MANUAL, (("mask",), {"polygon": [[-0.5, -0.5], [0.5, 0.5], [0.5, -0.5],
                                                                             [-0.5, 0.5]]})),
         "mask.polygon", CONVEX_RULE),
    # a source's mounting height (H4): a depth source's, in (0, 50] m
    case("depth-height-0", zones((("sources", 0, "height_m"), 0.0)), "sources[0].height_m",
         "must be 0 < value <= 50.0 m"),
    case("depth-height-50.5", zones((("sources", 0, "height_m"), 50.5)), "sources[0].height_m",
         "must be 0 < value <= 50.0 m"),
    case("machine-source-height", blockade((("sources", 1, "height_m"), 2.0)), "sources[1].height_m",
         "only a depth source has a mounting height (H4)"),
    # [timing]'s live-loop keys (W1)
    case("cycle-0", zones((("timing", "cycle_ms"), 0)), "timing.cycle_ms", POSITIVE_MS),
    case("cycle-above-half", zones((("timing", "cycle_ms"), 26)), "timing.cycle_ms",
         "must be at most half of timing.max_cycle_ms (W1)"),
    case("max-source-ttl-0", zones((("timing", "max_source_ttl_ms"), 0)), "timing.max_source_ttl_ms", POSITIVE_MS),
    case("max-source-ttl-below-ttl", zones((("timing", "max_source_ttl_ms"), 199)), "timing.max_source_ttl_ms",
         "must be >= timing.ttl_ms"),
    case("max-source-loss-0", zones((("timing", "max_source_loss_timeout_ms"), 0)),
         "timing.max_source_loss_timeout_ms", POSITIVE_MS),
    case("max-source-loss-below-loss", zones((("timing", "max_source_loss_timeout_ms"), 999)),
         "timing.max_source_loss_timeout_ms", "must be >= timing.loss_timeout_ms"),
    case("point-beyond-1000m", zones((("zones", 1, "circle"), DROP),
                                     (("zones", 1, "polygon"), [[-4.0, -4.0], [1000.001, -4.0], [4.0, 4.0]])),
         "zones[1].polygon[1]", "must be [x, y] with finite numbers within +-1000 m"),
]


@pytest.mark.parametrize("data,key,rule", REFUSALS)
def test_a_broken_entry_is_refused_naming_its_key_and_rule(data, key, rule):
    assert refusal(data) == (key, rule)


def test_an_automatic_restart_reason_of_one_or_512_characters_is_accepted_and_kept():
    """CONFIG.md: `automatic_reason` is 1..512 characters (not blank); the bounds themselves are accepted and the
    reason is kept as given (it is listed among the withdrawn guarantees)."""
    for reason in ("x", "r" * 512):
        cfg = CellConfig.from_dict(blockade((("restart",), {"mode": "automatic", "automatic_reason": reason})))
        assert (cfg.restart_mode, cfg.automatic_reason) == ("automatic", reason)


def test_a_cell_without_a_restart_section_restarts_manually_with_no_reason():
    """S3: manual restart is the default, and no reason is recorded (the empty text, as the field's type says)."""
    cfg = CellConfig.from_dict(blockade())
    assert (cfg.restart_mode, cfg.automatic_reason) == ("manual", "")
    assert not any(g.startswith("restart:") for g in cfg.withdrawn_guarantees())


def test_a_person_response_time_of_ten_minutes_is_accepted():
    """`[people] response_time_ms` is at most 600000 ms, inclusive, and is the people's T in seconds."""
    cfg = CellConfig.from_dict(zones((("people", "response_time_ms"), 600_000)))
    assert cfg.person_response_s == 600.0


def test_a_polygon_of_64_points_is_accepted():
    """MAX_POLYGON_POINTS = 64, inclusive: a regular 64-gon of radius 4 m as the warning zone."""
    cfg = CellConfig.from_dict(zones((("zones", 1, "circle"), DROP),
                                     (("zones", 1, "polygon"), regular_polygon(64, 4.0))))
    assert len(cfg.zones[1].shape.core) == 64


def test_a_coordinate_of_exactly_1000_m_is_accepted():
    """Points lie within +-1000 m of the cell's origin, the bound included (a warning polygon reaching it)."""
    reaching = [[-5.0, -5.0], [1000.0, -5.0], [1000.0, 5.0], [-5.0, 5.0]]
    cfg = CellConfig.from_dict(zones((("zones", 1, "circle"), DROP), (("zones", 1, "polygon"), reaching)))
    assert (1000.0, -5.0) in cfg.zones[1].shape.core


def test_a_depth_source_s_height_of_50_m_is_accepted_and_kept():
    cfg = CellConfig.from_dict(zones((("sources", 0, "height_m"), 50.0)))
    assert cfg.sources[0].height_m == 50.0


@pytest.mark.parametrize("max_cycle_ms, cycle_ms, expected_ms", [
    (50, None, 25),     # the default: half of max_cycle_ms
    (50, 25, 25),       # exactly half is allowed (W1)
    (50, 10, 10),
    (2, None, 1),       # the smallest default: 1 ms, half of 2
])
def test_the_decide_period_is_at_most_half_the_longest_cycle_and_defaults_to_half(max_cycle_ms, cycle_ms,
                                                                                 expected_ms):
    """W1: the live loop decides at least twice per `max_cycle_ms`; `cycle_ms` defaults to half of it (at least
    1 ms). Times are integer nanoseconds (DESIGN §3: the kernel's clock is int ns)."""
    edits = [(("timing", "max_cycle_ms"), max_cycle_ms)]
    if cycle_ms is not None:
        edits.append((("timing", "cycle_ms"), cycle_ms))
    cfg = CellConfig.from_dict(zones(*edits))
    assert cfg.timing.cycle_ns == expected_ms * 1_000_000
    assert type(cfg.timing.cycle_ns) is int


def test_a_source_without_its_own_times_takes_the_cell_s_as_integer_nanoseconds():
    """A source's `ttl_ms` and `loss_timeout_ms` default to `[timing]`'s (200 ms, 1000 ms in DESIGN §7's cell), as
    integer nanoseconds like every kernel time; and the bounds on them default to the same values."""
    cfg = CellConfig.from_dict(zones())
    source = cfg.sources[0]
    assert (source.ttl_ns, source.loss_timeout_ns) == (200_000_000, 1_000_000_000)
    assert type(source.ttl_ns) is int and type(source.loss_timeout_ns) is int
    assert (cfg.timing.max_source_ttl_ns, cfg.timing.max_source_loss_timeout_ns) == (200_000_000, 1_000_000_000)
