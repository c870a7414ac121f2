"""kernel.config: every refusal names its key and its rule, every default and boundary of docs/CONFIG.md holds.

Each refusal case starts from DESIGN §7's worked cell (zones profile) or a small blockade cell, breaks one entry and
expects exactly the ``ConfigError(key, rule)`` the reference promises: the dotted path of the entry and the rule it
breaks, as check-config prints them. Sizes are recomputed by hand from ISO 13855 (S = K T + C + S_R + S_T + S_W).
"""
from __future__ import annotations

import copy
import hashlib
import json
import math
import tomllib

import pytest

from kernel import CellConfig, ConfigError, Severity
from kernel.severity import Reason
from kernel.config import describe
from tests.kernel.cells import KEY, design7_text
from tests.kernel.test_config import BLOCKADE as BLOCKADE_TEXT

DROP = object()      # an edit that deletes the entry
APPEND = object()    # an edit path ending in APPEND appends to the list

ZONES = tomllib.loads(design7_text())          # ΣT = 670 ms, S = 2962 mm, danger 3.2 m, warning 4.5 m
BLOCKADE = tomllib.loads(BLOCKADE_TEXT)     # the blockade cell of tests/kernel/test_config.py
GATE = {"id": "gate1", "role": "gate", "integrity": "hmac", "key_hex": KEY}
EXC = {"tag": "T-1", "zones": ["warning"], "envelope_radius_m": 1.0, "max_duration_ms": 5000}
INNER = {"name": "inner", "kind": "interlock", "circle": [0.0, 0.0, 1.0]}
SHAPE_RULE = "needs a shape: circle = [x, y, r] or polygon = [[x, y], ...]"
POINT_RULE = "must be [x, y] with finite numbers within +-1000 m"
POSITIVE_MS = "must be > 0 (0 never means disabled) and <= 600000 ms"
ROOT_KEYS = ("approach, cell, class_margins, exceptions, limits, machine, mask, matrix, name, people, people_count, "
             "profile, restart, schema_version, sources, speeds, timing, watched, zones")


def build(base: str, *edits) -> dict:
    """A copy of the zones or blockade cell with (path, value) edits applied; DROP deletes, APPEND appends."""
    data = copy.deepcopy(ZONES if base == "zones" else BLOCKADE)
    for path, value in edits:
        target = data
        for step in path[:-1]:
            if isinstance(target, dict) and step not in target:
                target[step] = {}
            target = target[step]
        last = path[-1]
        if value is DROP:
            del target[last]
        elif last is APPEND:
            target.append(copy.deepcopy(value))
        else:
            target[last] = copy.deepcopy(value)
    return data


def zones(*edits) -> dict:
    return build("zones", *edits)


def blockade(*edits) -> dict:
    return build("blockade", *edits)


def refusal(data) -> tuple[str, str]:
    with pytest.raises(ConfigError) as info:
        CellConfig.from_dict(data)
    return info.value.key, info.value.rule


def case(id_, data, key, rule):
    return pytest.param(data, key, rule, id=id_)


# --- every refusal: the key and the rule -------------------------------------------------------------------------
REFUSALS = [
    # the document and its top level
    case("root-not-a-table", [], "<root>", "configuration must be a table"),
    case("root-unknown-key", zones((("zzz",), 1), (("aaa",), 1)), "<root>.aaa",
         f"unknown key (allowed: {ROOT_KEYS})"),
    case("schema-missing", zones((("schema_version",), DROP)), "<root>.schema_version", "is required"),
    case("schema-2", zones((("schema_version",), 2)), "<root>.schema_version", "must be 1"),
    case("schema-float", zones((("schema_version",), 1.0)), "<root>.schema_version", "must be int"),
    case("schema-bool", zones((("schema_version",), True)), "<root>.schema_version", "must be int"),
    case("name-empty", zones((("name",), "")), "<root>.name", "1..128 characters"),
    case("name-129", zones((("name",), "n" * 129)), "<root>.name", "1..128 characters"),
    case("name-number", zones((("name",), 7)), "<root>.name", "must be str"),
    case("profile-unknown", zones((("profile",), "cobot")), "<root>.profile", "must be 'zones' or 'blockade'"),
    # [timing]
    case("timing-not-a-table", zones((("timing",), 5)), "timing", "must be a table"),
    case("timing-absent", zones((("timing",), DROP)), "timing.ttl_ms", "is required"),
    case("timing-unknown-key", zones((("timing", "ttl"), 1)), "timing.ttl",
         "unknown key (allowed: cycle_ms, hold_ms, loss_timeout_ms, max_cycle_ms, max_source_loss_timeout_ms, "
         "max_source_ttl_ms, output_latency_ms, perception_delay_ms, ramp_ms, skew_ms, stopping_time_ms, ttl_ms)"),
    *[case(f"timing-{k}-0", zones((("timing", k), 0)), f"timing.{k}", POSITIVE_MS)
      for k in ("ttl_ms", "loss_timeout_ms", "hold_ms", "max_cycle_ms", "stopping_time_ms", "ramp_ms")],
    *[case(f"timing-{k}-missing", zones((("timing", k), DROP)), f"timing.{k}", "is required")
      for k in ("ttl_ms", "loss_timeout_ms", "hold_ms", "max_cycle_ms", "skew_ms", "stopping_time_ms")],
    *[case(f"timing-{k}-negative", zones((("timing", k), -1)), f"timing.{k}", "must be 0..600000 ms")
      for k in ("skew_ms", "output_latency_ms", "perception_delay_ms")],
    case("timing-fraction", zones((("timing", "hold_ms"), 1000.5)), "timing.hold_ms", "must be int"),
    case("timing-loss-equals-ttl", zones((("timing", "loss_timeout_ms"), 200)), "timing.loss_timeout_ms",
         "must be > timing.ttl_ms"),
    # [speeds]
    case("speeds-absent", zones((("speeds",), DROP)), "speeds.safe", "is required"),
    case("speeds-safe-0", zones((("speeds", "safe"), 0.0)), "speeds.safe", "must satisfy 0 < safe <= 1"),
    case("speeds-safe-above-1", zones((("speeds", "safe"), 1.001)), "speeds.safe", "must satisfy 0 < safe <= 1"),
    case("speeds-safe-bool", zones((("speeds", "safe"), True)), "speeds.safe", "must be float"),
    case("speeds-safe-inf", zones((("speeds", "safe"), math.inf)), "speeds.safe", "must be finite"),
    case("speeds-safe-nan", zones((("speeds", "safe"), math.nan)), "speeds.safe", "must be finite"),
    case("speeds-warn-0", zones((("speeds", "warn"), 0.0)), "speeds.warn", "must satisfy 0 < warn <= safe (S1)"),
    case("speeds-warn-above-safe", zones((("speeds", "safe"), 0.5), (("speeds", "warn"), 0.51)), "speeds.warn",
         "must satisfy 0 < warn <= safe (S1)"),
    case("speeds-unknown-key", zones((("speeds", "zeta"), 1), (("speeds", "stop"), 0.0)), "speeds.stop",
         "unknown key (allowed: safe, warn)"),
    # [cell]
    case("cell-absent", zones((("cell",), DROP)), "cell.floor", "is required"),
    case("cell-unknown-key", zones((("cell", "floor_m"), 1)), "cell.floor_m",
         "unknown key (allowed: floor, grid_resolution_m, machine_position, self_tolerance_m)"),
    case("floor-string", zones((("cell", "floor"), "-6 -6 6 6")), "cell.floor", "must be list"),
    case("floor-3-numbers", zones((("cell", "floor"), [-6.0, -6.0, 6.0])), "cell.floor",
         "must be [xmin, ymin, xmax, ymax]"),
    case("floor-bad-low-corner", zones((("cell", "floor"), [-6.0, math.nan, 6.0, 6.0])), "cell.floor", POINT_RULE),
    case("floor-bad-high-corner", zones((("cell", "floor"), [-6.0, -6.0, "6", 6.0])), "cell.floor", POINT_RULE),
    case("floor-inverted", zones((("cell", "floor"), [6.0, 6.0, -6.0, -6.0])), "cell.floor",
         "grid area must have xmax > xmin and ymax > ymin"),
    case("floor-too-many-cells", zones((("cell", "floor"), [-60.0, -60.0, 60.0, 60.0]),
                                       (("cell", "grid_resolution_m"), 0.1)), "cell.floor",
         "grid has 1440000 cells, more than 1000000"),
    case("grid-below-1cm", zones((("cell", "grid_resolution_m"), 0.0099)), "cell.grid_resolution_m",
         "must be 0.01..1.0 m"),
    case("grid-above-1m", zones((("cell", "grid_resolution_m"), 1.01)), "cell.grid_resolution_m",
         "must be 0.01..1.0 m"),
    case("machine-position-1-number", zones((("cell", "machine_position"), [0.0])), "cell.machine_position",
         POINT_RULE),
    case("machine-position-bool", zones((("cell", "machine_position"), [True, 0.0])), "cell.machine_position",
         POINT_RULE),
    case("machine-position-nan", zones((("cell", "machine_position"), [0.0, math.nan])), "cell.machine_position",
         POINT_RULE),
    case("machine-position-string", zones((("cell", "machine_position"), "0, 0")), "cell.machine_position",
         POINT_RULE),
    case("self-tolerance-negative", zones((("cell", "self_tolerance_m"), -0.01)), "cell.self_tolerance_m",
         "must be 0..0.1 m: a wider band could hide a person's torso (H4)"),
    case("self-tolerance-above-1", zones((("cell", "self_tolerance_m"), 1.01)), "cell.self_tolerance_m",
         "must be 0..0.1 m: a wider band could hide a person's torso (H4)"),
    # [approach]
    case("approach-absent", zones((("approach",), DROP)), "approach.kind", "is required"),
    case("approach-unknown-key", zones((("approach", "K"), 1)), "approach.K",
         "unknown key (allowed: K_mm_s, S_R_mm, S_T_mm, S_W_mm, height_mm, kind, resolution_mm)"),
    case("approach-kind", zones((("approach", "kind"), "vertical")), "approach.kind",
         "must be 'horizontal' or 'normal'"),
    case("height-negative", zones((("approach", "height_mm"), -1)), "approach.height_mm", "must be 0..1000 mm"),
    case("height-above-1000", zones((("approach", "height_mm"), 1000.5)), "approach.height_mm",
         "must be 0..1000 mm"),
    case("K-below-walking", zones((("approach", "K_mm_s"), 1599.9)), "approach.K_mm_s", "must be 1600..10000 mm/s"),
    *[case(f"{k}-negative", zones((("approach", k), -0.1)), f"approach.{k}", "must be 0..10000 mm")
      for k in ("S_R_mm", "S_T_mm", "S_W_mm")],
    case("resolution-missing", zones((("approach",), {"kind": "normal"})), "approach.resolution_mm", "is required"),
    case("resolution-0", zones((("approach",), {"kind": "normal", "resolution_mm": 0})), "approach.resolution_mm",
         "must be 0 < d <= 40 mm"),
    case("resolution-above-40", zones((("approach",), {"kind": "normal", "resolution_mm": 40.01})),
         "approach.resolution_mm", "must be 0 < d <= 40 mm"),
    # [people]
    case("people-not-a-table", zones((("people",), [1])), "people", "must be a table"),
    case("people-unknown-key", zones((("people", "speed"), 1)), "people.speed",
         "unknown key (allowed: approach_speed_mps, min_person_diameter_m, min_person_height_m, response_time_ms, "
         "warning_margin_m)"),
    case("people-slower-than-walking", zones((("people", "approach_speed_mps"), 1.59)), "people.approach_speed_mps",
         "must be 1.6..10.0 m/s (ISO 13855 walking speed at least)"),
    case("people-response-negative", zones((("people", "response_time_ms"), -1)), "people.response_time_ms",
         "must be > 0 (0 never means disabled) and <= 600000 ms"),
    case("people-response-below-sigma-t", zones((("people", "response_time_ms"), 669)), "people.response_time_ms",
         "must be >= ΣT = 670 ms (Z1)"),
    case("people-warning-margin-negative", zones((("people", "warning_margin_m"), -0.01)), "people.warning_margin_m",
         "must be 0.0..20.0 m"),
    # [class_margins]
    case("class-margins-not-a-table", zones((("class_margins",), 0.5)), "class_margins", "must be a table"),
    case("class-margins-unknown-class", zones((("class_margins", "robot"), 0.5)), "class_margins.robot",
         "unknown key (allowed: human, machine, unknown, vehicle)"),
    case("class-margin-negative", zones((("class_margins", "human"), -0.1)), "class_margins.human",
         "must be 0..20.0 m (a class can only enlarge margins)"),
    # [[sources]]
    case("sources-absent", zones((("sources",), DROP)), "sources", "must list at least one [[sources]] entry"),
    case("sources-empty", zones((("sources",), [])), "sources", "must list at least one [[sources]] entry"),
    case("sources-a-table", zones((("sources",), {"id": "cam1"})), "sources",
         "must list at least one [[sources]] entry"),
    case("source-not-a-table", zones((("sources", 0), "cam1")), "sources[0]", "must be a table"),
    case("source-unknown-key", zones((("sources", 0, "trusted"), True)), "sources[0].trusted",
         "unknown key (allowed: height_m, id, integrity, key_hex, loss_timeout_ms, masquerade_withdrawn_reason, origin, "
         "position_error_m, position_error_per_m, required, role, ttl_ms)"),
    case("source-id-missing", zones((("sources", 0, "id"), DROP)), "sources[0].id", "is required"),
    case("source-id-empty", zones((("sources", 0, "id"), "")), "sources[0].id", "1..64 characters"),
    case("source-id-65", zones((("sources", 0, "id"), "c" * 65)), "sources[0].id", "1..64 characters"),
    case("source-id-duplicate", zones((("sources", APPEND), {"id": "cam1", "role": "depth", "integrity": "crc32"})),
         "sources[1].id", "duplicate source id 'cam1'"),
    case("source-role-unknown", zones((("sources", APPEND), {"id": "l1", "role": "lidar", "integrity": "crc32"})),
         "sources[1].role", "must be one of ['depth', 'gate', 'machine', 'person_detector', 'rtls']"),
    case("source-role-missing", zones((("sources", 0, "role"), DROP)), "sources[0].role", "is required"),
    *[case(f"source-{role}-not-required", zones((("sources", APPEND), dict(GATE, role=role, required=False))),
           "sources[1].required", f"a {role} source is always required (C2)") for role in ("depth", "gate", "machine")],
    case("source-required-not-bool", zones((("sources", 0, "required"), 1)), "sources[0].required", "must be bool"),
    case("integrity-missing", zones((("sources", 0, "integrity"), DROP)), "sources[0].integrity", "is required"),
    case("integrity-unknown", zones((("sources", 0, "integrity"), "CRC32")), "sources[0].integrity",
         "is mandatory: 'hmac', 'crc32' or 'none'"),
    case("hmac-without-key", zones((("sources", 0, "integrity"), "hmac")), "sources[0].key_hex", "is required"),
    case("hmac-key-30-digits", zones((("sources", 0, "integrity"), "hmac"), (("sources", 0, "key_hex"), KEY[:30])),
         "sources[0].key_hex", "must be 32..256 hex digits (an even number)"),
    case("hmac-key-odd-digits", zones((("sources", 0, "integrity"), "hmac"),
                                      (("sources", 0, "key_hex"), KEY + "0")),
         "sources[0].key_hex", "must be 32..256 hex digits (an even number)"),
    case("hmac-key-not-hex", zones((("sources", 0, "integrity"), "hmac"),
                                   (("sources", 0, "key_hex"), "XX" + KEY[2:])),
         "sources[0].key_hex", "must be 32..256 hex digits (an even number)"),
    case("hmac-key-g", zones((("sources", 0, "integrity"), "hmac"), (("sources", 0, "key_hex"), "g" + KEY[1:])),
         "sources[0].key_hex", "must be 32..256 hex digits (an even number)"),
    case("key-without-hmac", zones((("sources", 0, "key_hex"), KEY)), "sources[0].key_hex",
         "a key only goes with integrity = 'hmac'"),
    case("gate-with-crc32", zones((("sources", APPEND), {"id": "gate1", "role": "gate", "integrity": "crc32"})),
         "sources[1].integrity", "a gate source must use 'hmac': people-count sources validate the people-excluded declaration and re-zero (F2) (C4)"),
    case("source-origin-bad", zones((("sources", 0, "origin"), [1.0, math.inf])), "sources[0].origin", POINT_RULE),
    case("source-error-negative", zones((("sources", 0, "position_error_m"), -0.01)), "sources[0].position_error_m",
         "must be 0.0..5.0 m"),
    case("source-error-per-m-negative", zones((("sources", 0, "position_error_per_m"), -0.01)),
         "sources[0].position_error_per_m", "must be 0.0..1.0 m per m"),
    case("no-depth-source", zones((("sources", 0), {"id": "det", "role": "person_detector", "integrity": "hmac",
                                                     "key_hex": KEY})), "sources",
         "at least one depth (object) source must watch the cell"),
    case("blockade-no-machine-source", blockade((("sources",), [BLOCKADE["sources"][0]])), "sources",
         "the blockade profile needs exactly one machine source"),
    case("blockade-two-machine-sources", blockade((("sources", APPEND), dict(GATE, id="agv2", role="machine"))),
         "sources", "the blockade profile needs exactly one machine source"),
    # zones profile: [[zones]], [mask], no [machine]
    case("zones-absent", zones((("zones",), DROP)), "zones", "the zones profile needs at least one [[zones]] entry"),
    case("zones-empty", zones((("zones",), [])), "zones", "the zones profile needs at least one [[zones]] entry"),
    case("zones-with-machine", zones((("machine",), dict(BLOCKADE["machine"]))), "machine",
         "only the blockade profile has a [machine]"),
    case("zone-not-a-table", zones((("zones", 1), "warning")), "zones[1]", "must be a table"),
    case("zone-unknown-key", zones((("zones", 0, "disabled"), True)), "zones[0].disabled",
         "unknown key (allowed: circle, kind, name, polygon)"),
    case("zone-name-empty", zones((("zones", 0, "name"), "")), "zones[0].name", "1..32 characters"),
    case("zone-name-33", zones((("zones", 0, "name"), "z" * 33)), "zones[0].name", "1..32 characters"),
    case("zone-kind-unknown", zones((("zones", 1, "kind"), "hazard")), "zones[1].kind",
         "must be 'interlock', 'danger' or 'warning'"),
    case("zone-without-shape", zones((("zones", 1, "circle"), DROP)), "zones[1]", SHAPE_RULE),
    case("circle-not-a-list", zones((("zones", 1, "circle"), 4.5)), "zones[1].circle", "must be [x, y, radius]"),
    case("circle-2-numbers", zones((("zones", 1, "circle"), [0.0, 4.5])), "zones[1].circle",
         "must be [x, y, radius]"),
    case("circle-bad-centre", zones((("zones", 1, "circle"), [0.0, "0", 4.5])), "zones[1].circle", POINT_RULE),
    case("circle-radius-0", zones((("zones", 1, "circle"), [0.0, 0.0, 0.0])), "zones[1].circle.r",
         "radius must be 0 < r <= 100 m"),
    case("circle-radius-string", zones((("zones", 1, "circle"), [0.0, 0.0, "4.5"])), "zones[1].circle.r",
         "must be float"),
    case("circle-radius-inf", zones((("zones", 1, "circle"), [0.0, 0.0, math.inf])), "zones[1].circle.r",
         "must be finite"),
    case("polygon-2-points", zones((("zones", 1, "circle"), DROP), (("zones", 1, "polygon"), [[0, 0], [1, 1]])),
         "zones[1].polygon", "must list 3..64 [x, y] points"),
    case("polygon-not-a-list", zones((("zones", 1, "circle"), DROP), (("zones", 1, "polygon"), "square")),
         "zones[1].polygon", "must list 3..64 [x, y] points"),
    case("polygon-bad-point", zones((("zones", 1, "circle"), DROP),
                                    (("zones", 1, "polygon"), [[-5, -5], [5, -5], [5, "5"], [-5, 5]])),
         "zones[1].polygon[2]", POINT_RULE),
    case("zones-outermost-first", zones((("zones",), [ZONES["zones"][1], ZONES["zones"][0]])), "zones",
         "list zones innermost first (interlock, danger, warning), names unique"),
    case("zones-duplicate-names", zones((("zones", 1, "name"), "danger")), "zones",
         "list zones innermost first (interlock, danger, warning), names unique"),
    case("zones-without-danger", zones((("zones",), [ZONES["zones"][1]])), "zones", "a danger zone is required (Z1)"),
    case("zones-not-nested", zones((("zones", 1, "circle"), [2.0, 0.0, 4.5])), "zones[1]",
         "must contain zone 'danger' (layers nest, T2)"),
    case("mask-not-a-table", zones((("mask",), [0.0, 0.0, 0.5])), "mask", "must be a table"),
    case("mask-unknown-key", zones((("mask", "square"), 1.0)), "mask.square", "unknown key (allowed: circle, polygon)"),
    case("mask-without-shape", zones((("mask",), {})), "mask", SHAPE_RULE),
    case("danger-zone-too-small", zones((("zones", 0, "circle"), [0.0, 0.0, 2.9])), "zones.danger",
         "smaller than the ISO 13855 distance S = 2962 mm around the machine for ΣT = 0.670 s (Z1)"),
    # blockade profile: [machine], [[watched]], no [[zones]]
    case("blockade-with-zones", blockade((("zones",), ZONES["zones"])), "zones",
         "the blockade profile's layers come from [machine], not [[zones]]"),
    case("machine-absent", blockade((("machine",), DROP)), "machine.source", "is required"),
    case("machine-not-a-table", blockade((("machine",), "agv")), "machine", "must be a table"),
    case("machine-unknown-key", blockade((("machine", "colour"), "red")), "machine.colour",
         "unknown key (allowed: deceleration_mps2, height_m, holonomic, length_m, max_speed_mps, max_yaw_rate_rps, "
         "reaction_time_ms, source, standstill_tolerance_mps, stop_margin_m, warning_margin_m, warning_time_ms, "
         "width_m)"),
    case("machine-source-missing", blockade((("machine", "source"), DROP)), "machine.source", "is required"),
    case("machine-source-number", blockade((("machine", "source"), 1)), "machine.source", "must be str"),
    case("machine-source-unknown", blockade((("machine", "source"), "forklift")), "machine.source",
         "'forklift' is not a configured machine source"),
    case("machine-source-is-a-camera", blockade((("machine", "source"), "cam1")), "machine.source",
         "'cam1' is not a configured machine source"),
    *[case(f"machine-{k}-{v}", blockade((("machine", k), v)), f"machine.{k}", f"must be 0 < value <= {most}")
      for k, most in (("length_m", "50.0 m"), ("width_m", "50.0 m"), ("max_speed_mps", "20.0 m/s"),
                      ("deceleration_mps2", "50.0 m/s2"))
      for v in (0.0, -1.0, 1e308, 10 ** 400)],
    *[case(f"machine-{k}-missing", blockade((("machine", k), DROP)), f"machine.{k}", "is required")
      for k in ("length_m", "width_m", "max_speed_mps", "reaction_time_ms", "deceleration_mps2")],
    *[case(f"machine-{k}-0", blockade((("machine", k), 0)), f"machine.{k}", POSITIVE_MS)
      for k in ("reaction_time_ms", "warning_time_ms")],
    *[case(f"machine-{k}-negative", blockade((("machine", k), -0.01)), f"machine.{k}", "must be 0.0..20.0 m")
      for k in ("stop_margin_m", "warning_margin_m")],
    case("machine-stop-margin-string", blockade((("machine", "stop_margin_m"), "0.2")), "machine.stop_margin_m",
         "must be float"),
    case("watched-unknown-key", blockade((("watched",), [{"rect": [0, 0, 1, 1]}])), "watched[0].rect",
         "unknown key (allowed: circle, polygon)"),
    case("watched-not-a-table", blockade((("watched",), [[0.0, 0.0, 1.0]])), "watched[0]", "must be a table"),
    case("watched-without-shape", blockade((("watched",), [{"circle": [1.0, 1.0, 1.0]}, {}])), "watched[1]",
         SHAPE_RULE),
    case("watched-bad-circle", blockade((("watched",), [{"circle": [1.0, 1.0, -1.0]}])), "watched[0].circle.r",
         "radius must be 0 < r <= 100 m"),
    # [[exceptions]]
    case("exceptions-a-table", zones((("exceptions",), dict(EXC))), "exceptions", "must be a list of [[exceptions]]"),
    case("exception-not-a-table", zones((("exceptions",), ["T-1"])), "exceptions[0]", "must be a table"),
    case("exception-unknown-key", zones((("exceptions",), [dict(EXC, ignore_humans=True)])),
         "exceptions[0].ignore_humans",
         "unknown key (allowed: allow_danger, envelope_radius_m, max_duration_ms, max_speed_mps, shadow_allowance_m, "
         "shadow_reason, tag, zones)"),
    case("exception-tag-empty", zones((("exceptions",), [dict(EXC, tag="")])), "exceptions[0].tag",
         "1..64 characters"),
    case("exception-tag-65", zones((("exceptions",), [dict(EXC, tag="t" * 65)])), "exceptions[0].tag",
         "1..64 characters"),
    case("exception-no-zones", zones((("exceptions",), [dict(EXC, zones=[])])), "exceptions[0].zones",
         "must name 1..16 zones"),
    case("exception-zones-string", zones((("exceptions",), [dict(EXC, zones="warning")])), "exceptions[0].zones",
         "must be list"),
    case("exception-unknown-zone", zones((("exceptions",), [dict(EXC, zones=["warning", "aisle"])])),
         "exceptions[0].zones", "unknown zone 'aisle'"),
    case("exception-blockade-zone-name", blockade((("exceptions",), [dict(EXC, zones=["danger"])])),
         "exceptions[0].zones", "unknown zone 'danger'"),
    case("exception-in-interlock", zones((("zones",), [INNER] + ZONES["zones"]),
                                         (("exceptions",), [dict(EXC, zones=["inner"], allow_danger=True)])),
         "exceptions[0].zones", "an exception never holds in 'inner' (H2)"),
    case("exception-in-object-layer", blockade((("exceptions",), [dict(EXC, zones=["object"], allow_danger=True)])),
         "exceptions[0].zones", "an exception never holds in 'object' (H2)"),
    case("exception-in-danger", zones((("exceptions",), [dict(EXC, zones=["warning", "danger"])])),
         "exceptions[0].zones", "'danger' needs allow_danger = true (H2)"),
    case("exception-in-stop-layer", blockade((("exceptions",), [dict(EXC, zones=["stop"])])),
         "exceptions[0].zones", "'stop' needs allow_danger = true (H2)"),
    case("exception-allow-danger-string", zones((("exceptions",), [dict(EXC, allow_danger="yes")])),
         "exceptions[0].allow_danger", "must be bool"),
    case("exception-envelope-0", zones((("exceptions",), [dict(EXC, envelope_radius_m=0.0)])),
         "exceptions[0].envelope_radius_m", "must be 0..5 m"),
    case("exception-envelope-above-5", zones((("exceptions",), [dict(EXC, envelope_radius_m=5.01)])),
         "exceptions[0].envelope_radius_m", "must be 0..5 m"),
    case("exception-envelope-missing", zones((("exceptions",), [{k: v for k, v in EXC.items()
                                                                 if k != "envelope_radius_m"}])),
         "exceptions[0].envelope_radius_m", "is required"),
    case("exception-shadow-negative", zones((("exceptions",), [dict(EXC, shadow_allowance_m=-0.01)])),
         "exceptions[0].shadow_allowance_m", "must be 0..5 m"),
    case("exception-shadow-above-5", zones((("exceptions",), [dict(EXC, shadow_allowance_m=5.01)])),
         "exceptions[0].shadow_allowance_m", "must be 0..5 m"),
    case("exception-duration-0", zones((("exceptions",), [dict(EXC, max_duration_ms=0)])),
         "exceptions[0].max_duration_ms", POSITIVE_MS),
    case("exception-duration-missing", zones((("exceptions",), [{k: v for k, v in EXC.items()
                                                                 if k != "max_duration_ms"}])),
         "exceptions[0].max_duration_ms", "is required"),
    case("exception-speed-0", zones((("exceptions",), [dict(EXC, max_speed_mps=0.0)])),
         "exceptions[0].max_speed_mps", "must be 0 < value <= 10.0 m/s"),
    case("exception-duplicate-tag", zones((("exceptions",), [dict(EXC), dict(EXC, envelope_radius_m=0.5)])),
         "exceptions[1].tag", "duplicate exception for tag 'T-1'"),
    # [people_count]
    case("people-count-not-a-table", zones((("people_count",), "WARN")), "people_count", "must be a table"),
    case("people-count-unknown-key", zones((("people_count", "disabled"), True)), "people_count.disabled",
         "unknown key (allowed: error_severity, people_excluded)"),
    case("count-severity-interlock", zones((("people_count", "error_severity"), "INTERLOCK")),
         "people_count.error_severity", "must be 'WARN' or 'STOP'"),
    case("count-severity-safe", zones((("people_count", "error_severity"), "SAFE")),
         "people_count.error_severity", "must be 'WARN' or 'STOP'"),
    case("people-excluded-without-gate", zones((("people_count", "people_excluded"), True)),
         "people_count.people_excluded", "the declaration needs at least one gate source that reads zero (H3)"),
    case("people-excluded-not-bool", zones((("people_count", "people_excluded"), "true")),
         "people_count.people_excluded", "must be bool"),
    # [limits]
    case("limits-not-a-table", zones((("limits",), 256)), "limits", "must be a table"),
    case("limits-unknown-key", zones((("limits", "max_objs"), 1)), "limits.max_objs",
         "unknown key (allowed: max_claim_bytes, max_id_len, max_object_speed_mps, max_objects, max_people, "
         "max_points, max_radius_m, max_tags)"),
    *[case(f"limits-{k}-{v}", zones((("limits", k), v)), f"limits.{k}",
           f"must be > 0 and <= {most} (C4: validation work is bounded)")
      for k, most in (("max_objects", 4096), ("max_points", 1024), ("max_tags", 1024), ("max_people", 100000),
                      ("max_id_len", 256), ("max_claim_bytes", 4194304))
      for v in (0, most + 1, 2 ** 64)],
    *[case(f"limits-{k}-{v}", zones((("limits", k), v)), f"limits.{k}",
           f"must be > 0 and <= {most} (C4: validation work is bounded)")
      for k, most in (("max_object_speed_mps", 50.0), ("max_radius_m", 100.0))
      for v in (0, most * 1.001, 1e300, 10 ** 400)],
    case("limits-count-fraction", zones((("limits", "max_objects"), 10.5)), "limits.max_objects", "must be int"),
    # [matrix]
    case("matrix-not-a-table", zones((("matrix",), [["STOP"], ["WARN"]])), "matrix", "must be a table"),
    case("matrix-unknown-key", zones((("matrix", "cols"), 1)), "matrix.cols", "unknown key (allowed: rows)"),
    case("matrix-without-rows", zones((("matrix",), {})), "matrix.rows",
         "must be rows of 'SAFE' | 'WARN' | 'STOP' | 'INTERLOCK'"),
    case("matrix-unknown-severity", zones((("matrix", "rows"), [["STOP"], ["HALT"]])), "matrix.rows",
         "must be rows of 'SAFE' | 'WARN' | 'STOP' | 'INTERLOCK'"),
    case("matrix-wrong-size", zones((("matrix", "rows"), [["STOP"]])), "matrix.rows", "matrix must be 2 x 1 (T1)"),
    case("matrix-weaker", zones((("matrix", "rows"), [["STOP"], ["SAFE"]])), "matrix.rows",
         "[warning][body] = SAFE is less strict than the profile's WARN (T1)"),
    case("matrix-not-monotone", zones((("matrix", "rows"), [["STOP"], ["INTERLOCK"]])), "matrix.rows",
         "[warning][body] is more severe than the inner layer above it (not monotone) (T1)"),
    case("blockade-matrix-not-monotone-across", blockade((("matrix", "rows"), [["INTERLOCK"] * 3, ["INTERLOCK"] * 3,
                                                                             ["STOP", "STOP", "INTERLOCK"]])),
         "matrix.rows", "[warning][warning] is more severe than the inner object layer beside it (not monotone) (T1)"),
]


@pytest.mark.parametrize("data,key,rule", REFUSALS)
def test_a_broken_entry_is_refused_naming_its_key_and_rule(data, key, rule):
    """E2: the refusal names the dotted path of the one broken entry and the rule of docs/CONFIG.md it breaks."""
    assert refusal(data) == (key, rule)


def test_a_refusal_reads_key_colon_rule():
    """check-config prints the error as is: 'key: rule'."""
    with pytest.raises(ConfigError, match=r"^machine\.source: 'cam1' is not a configured machine source$"):
        CellConfig.from_dict(blockade((("machine", "source"), "cam1")))


def test_toml_syntax_errors_and_an_empty_text_are_refused():
    """Text that is not TOML is refused as such; an empty text parses but lacks the schema version."""
    with pytest.raises(ConfigError) as info:
        CellConfig.from_toml("[timing\nttl_ms = 200")
    assert info.value.key == "<toml>" and info.value.rule.startswith("not valid TOML: ")
    with pytest.raises(ConfigError) as info:
        CellConfig.from_toml("")
    assert (info.value.key, info.value.rule) == ("<root>.schema_version", "is required")


def test_toml_text_and_its_dict_give_the_same_cell():
    """from_toml is from_dict of the parsed text: same values, same hash."""
    a, b = CellConfig.from_toml(design7_text()), CellConfig.from_dict(zones())
    assert a == b and a.hash == b.hash


# --- accepted boundaries and defaults -------------------------------------------------------------------------------
ACCEPTED = [
    # the value each boundary or default of docs/CONFIG.md gives
    ("zones", [(("name",), "n" * 128)], lambda c: c.name, "n" * 128),
    ("zones", [(("name",), "n")], lambda c: c.name, "n"),
    ("zones", [(("timing", "output_latency_ms"), DROP)], lambda c: c.timing.output_latency_ns, 0),
    ("zones", [(("timing", "perception_delay_ms"), DROP)], lambda c: c.timing.perception_delay_ns, 0),
    ("zones", [], lambda c: c.timing.ramp_ns, 500_000_000),
    ("zones", [(("timing", "ramp_ms"), 1)], lambda c: c.timing.ramp_ns, 1_000_000),
    ("zones", [(("timing", "skew_ms"), 0)], lambda c: c.timing.skew_ns, 0),
    ("zones", [(("timing", "loss_timeout_ms"), 201)], lambda c: c.timing.loss_timeout_ns, 201_000_000),
    ("zones", [], lambda c: (c.timing.ttl_ns, c.timing.hold_ns, c.timing.max_cycle_ns, c.timing.stopping_time_ns),
     (200_000_000, 1_000_000_000, 50_000_000, 300_000_000)),
    ("zones", [(("speeds", "safe"), 1), (("speeds", "warn"), 1)], lambda c: (c.safe_speed, c.warn_speed), (1.0, 1.0)),
    ("zones", [(("speeds", "safe"), 1)], lambda c: type(c.safe_speed), float),
    ("zones", [(("cell", "grid_resolution_m"), DROP)], lambda c: c.grid.res, 0.1),
    ("zones", [(("cell", "floor"), [-4.0, -4.0, 4.0, 4.0]), (("cell", "grid_resolution_m"), 0.01)],
     lambda c: c.grid.ncells, 640_000),
    ("zones", [(("cell", "grid_resolution_m"), 1.0)], lambda c: (c.grid.ncols, c.grid.nrows), (12, 12)),
    ("zones", [(("cell", "floor"), [-6, -5, 7, 4.5])], lambda c: (c.grid.xmin, c.grid.ymin, c.grid.xmax, c.grid.ymax),
     (-6.0, -5.0, 7.0, 4.5)),
    ("zones", [(("cell", "machine_position"), DROP)], lambda c: c.machine_position, (0.0, 0.0)),
    ("zones", [(("cell", "machine_position"), [0.1, -0.2])], lambda c: c.machine_position, (0.1, -0.2)),
    ("zones", [], lambda c: c.self_tolerance_m, 0.1),
    ("zones", [(("cell", "self_tolerance_m"), 0)], lambda c: c.self_tolerance_m, 0.0),
    ("zones", [(("cell", "self_tolerance_m"), 0.1)], lambda c: c.self_tolerance_m, 0.1),
    ("zones", [], lambda c: c.person_speed_mps, 1.6),
    ("zones", [(("people", "approach_speed_mps"), 2)], lambda c: c.person_speed_mps, 2.0),
    ("zones", [(("people", "approach_speed_mps"), 1.6)], lambda c: c.person_speed_mps, 1.6),
    ("zones", [], lambda c: c.person_response_s, 0.67),
    ("zones", [(("people", "response_time_ms"), 670)], lambda c: c.person_response_s, 0.67),
    ("zones", [(("people", "response_time_ms"), 1500)], lambda c: c.person_response_s, 1.5),
    ("zones", [], lambda c: c.person_warning_margin_m, 1.0),
    ("zones", [(("people", "warning_margin_m"), 0)], lambda c: c.person_warning_margin_m, 0.0),
    ("zones", [(("class_margins",), {"vehicle": 0.5, "human": 0})], lambda c: c.class_margins,
     (("human", 0.0), ("vehicle", 0.5))),
    ("zones", [(("class_margins",), {"vehicle": 0.5})], lambda c: (c.class_margin("vehicle"), c.class_margin("human")),
     (0.5, 0.0)),
    ("zones", [], lambda c: c.exceptions, ()),
    ("zones", [], lambda c: c.tag_max_speed_mps, 0.65),
    ("zones", [(("exceptions",), [dict(EXC)])], lambda c: c.tag_max_speed_mps, 0.65),
    ("zones", [(("exceptions",), [dict(EXC, max_speed_mps=0.8), dict(EXC, tag="T-2", max_speed_mps=1.2),
                                  dict(EXC, tag="T-3", max_speed_mps=0.9)])], lambda c: c.tag_max_speed_mps, 1.2),
    ("zones", [], lambda c: (c.count_error_severity, c.people_excluded), (Severity.WARN, False)),
    ("zones", [(("people_count", "error_severity"), "STOP")], lambda c: c.count_error_severity, Severity.STOP),
    ("zones", [(("people_count", "error_severity"), "WARN")], lambda c: c.count_error_severity, Severity.WARN),
    ("zones", [(("people_count", "error_severity"), "STOP")],
     lambda c: [(r.severity, r.reason, r.requirement) for r in c.tables.rules if r.condition == "count_error"],
     [(Severity.STOP, Reason.PEOPLE_COUNT_ERROR, "F2")]),
    ("zones", [(("people_count", "error_severity"), "STOP")],
     lambda c: {r.condition: r.severity.name for r in c.tables.rules if r.condition != "count_error"},
     {"clock_fault": "INTERLOCK", "source_lost": "INTERLOCK", "source_stale": "STOP", "cycle_gap": "STOP",
      "overspeed": "STOP"}),
    ("zones", [(("people_count", "people_excluded"), True), (("sources", APPEND), GATE)],
     lambda c: c.people_excluded, True),
    ("zones", [(("people_count", "people_excluded"), False)], lambda c: c.people_excluded, False),
    ("zones", [], lambda c: c.limits.__dict__, {"max_objects": 256, "max_points": 64, "max_tags": 64,
                                                 "max_people": 1000, "max_object_speed_mps": 10.0, "max_id_len": 64,
                                                 "max_radius_m": 5.0, "max_claim_bytes": 262_144}),
    ("zones", [(("limits",), {"max_objects": 1, "max_object_speed_mps": 3, "max_radius_m": 0.5})],
     lambda c: (c.limits.max_objects, c.limits.max_object_speed_mps, c.limits.max_radius_m, c.limits.max_points),
     (1, 3.0, 0.5, 64)),
    ("zones", [(("limits", "max_object_speed_mps"), 3)], lambda c: type(c.limits.max_object_speed_mps), float),
    ("zones", [(("zones", 0, "name"), "d" * 32)], lambda c: c.zones[0].name, "d" * 32),
    ("zones", [(("zones", 0, "name"), "d")], lambda c: c.zones[0].name, "d"),
    ("zones", [(("sources", 0, "id"), "c" * 64)], lambda c: c.sources[0].id, "c" * 64),
    ("zones", [(("sources", 0, "id"), "c")], lambda c: c.sources[0].id, "c"),
    ("zones", [(("sources", 0, "position_error_m"), 0)], lambda c: c.sources[0].position_error_m, 0.0),
    ("zones", [(("exceptions",), [dict(EXC, tag="t" * 64)])], lambda c: c.exceptions[0].tag, "t" * 64),
    ("zones", [(("exceptions",), [dict(EXC, tag="t")])], lambda c: c.exceptions[0].tag, "t"),
    ("zones", [(("exceptions",), [dict(EXC)])], lambda c: c.exception_for("T-1").__dict__,
     {"tag": "T-1", "zones": ("warning",), "allow_danger": False, "envelope_radius_m": 1.0, "shadow_allowance_m": 0.0,
      "max_duration_ns": 5_000_000_000, "shadow_reason": ""}),
    ("zones", [(("exceptions",), [dict(EXC, envelope_radius_m=5, shadow_allowance_m=5, shadow_reason="railed lane")]),
               (("restart", "automatic_reason"), "fenced")],
     lambda c: (c.exceptions[0].envelope_radius_m, c.exceptions[0].shadow_allowance_m), (5.0, 5.0)),
    ("zones", [(("exceptions",), [dict(EXC, shadow_allowance_m=0)])], lambda c: c.exceptions[0].shadow_allowance_m,
     0.0),
    ("zones", [(("exceptions",), [dict(EXC, zones=["danger"], allow_danger=True)])],
     lambda c: (c.exceptions[0].zones, c.exceptions[0].allow_danger), (("danger",), True)),
    ("zones", [(("approach",), {"kind": "normal", "resolution_mm": 0.5})], lambda c: c.danger_distance_mm,
     pytest.approx(1600 * 0.67)),
    ("zones", [(("approach", "S_W_mm"), 0)], lambda c: c.danger_distance_mm, 2912.0),
    ("zones", [(("approach", "height_mm"), 1000)], lambda c: dict(c.approach)["height_mm"], 1000.0),
    ("zones", [(("approach",), {"kind": "horizontal"})], lambda c: c.approach,
     (("K_mm_s", 1600.0), ("S_R_mm", 0.0), ("S_T_mm", 0.0), ("S_W_mm", 0.0), ("height_mm", 0.0),
      ("kind", "horizontal"))),
    ("zones", [(("approach",), {"kind": "normal", "resolution_mm": 40})], lambda c: c.approach,
     (("kind", "normal"), ("resolution_mm", 40.0))),
    ("blockade", [], lambda c: c.timing.response_time_s, 0.56),
]


def accepted_id(entry) -> str:
    base, edits = entry[0], entry[1]
    parts = [".".join(str(p) if p is not APPEND else "+" for p in path) + ("-dropped" if value is DROP else "")
             for path, value in edits]
    return f"{base}:" + (",".join(parts) if parts else "as-given")


@pytest.mark.parametrize("base,edits,get,expected", ACCEPTED, ids=[accepted_id(e) for e in ACCEPTED])
def test_an_entry_at_its_boundary_or_left_to_its_default_is_accepted(base, edits, get, expected):
    """The limits of docs/CONFIG.md are inclusive where it says so, and an omitted entry takes its stated default."""
    assert get(CellConfig.from_dict(build(base, *edits))) == expected


# --- sources ---------------------------------------------------------------------------------------------------------
def test_sources_carry_their_role_kind_key_origin_and_error_model():
    """Each role maps to its claim kind; a key is the bytes of its hex digits (either case); defaults per CONFIG.md."""
    cfg = CellConfig.from_dict(zones(
        (("sources", 0, "origin"), [1, -2.5]),
        (("sources", APPEND), dict(GATE, key_hex=KEY.upper())),
        (("sources", APPEND), {"id": "tag1", "role": "rtls", "integrity": "hmac", "key_hex": KEY,
                               "position_error_m": 0.2, "position_error_per_m": 0}),
        (("sources", APPEND), {"id": "det1", "role": "person_detector", "integrity": "hmac", "key_hex": KEY,
                               "required": True}),
        (("sources", APPEND), {"id": "cam2", "role": "depth", "integrity": "none",
                               "masquerade_withdrawn_reason": "bench"})))
    got = {s.id: (s.role, s.kind, s.required, s.integrity, s.key, s.origin, s.position_error_m,
                  s.position_error_per_m) for s in cfg.sources}
    key = bytes.fromhex(KEY)
    assert got == {
        "cam1": ("depth", "objects", True, "crc32", None, (1.0, -2.5), 0.05, 0.01),
        "gate1": ("gate", "people_count", True, "hmac", key, (0.0, 0.0), 0.05, 0.01),
        "tag1": ("rtls", "tags", False, "hmac", key, (0.0, 0.0), 0.2, 0.0),
        "det1": ("person_detector", "objects", True, "hmac", key, (0.0, 0.0), 0.05, 0.01),
        "cam2": ("depth", "objects", True, "none", None, (0.0, 0.0), 0.05, 0.01),
    }
    assert [s.id for s in cfg.required_sources] == ["cam1", "gate1", "det1", "cam2"]
    assert cfg.source("tag1").kind == "tags" and cfg.source("lidar") is None


def test_the_blockade_machine_source_has_the_machine_state_kind():
    """The one machine source of a blockade cell reads machine state and is required."""
    src = CellConfig.from_dict(blockade()).source("agv")
    assert (src.kind, src.required, src.key) == ("machine_state", True, bytes.fromhex(KEY))


# --- the blockade machine ------------------------------------------------------------------------------------------
def test_the_machine_spec_holds_the_configured_values_in_si_units():
    """[machine] in metres, m/s, m/s^2; reaction and warning times from ms to exact seconds."""
    m = CellConfig.from_dict(blockade((("machine", "stop_margin_m"), 0.5), (("machine", "warning_margin_m"), 2.5),
                                      (("machine", "warning_time_ms"), 1500),
                                      (("machine", "max_speed_mps"), 2))).machine
    assert (m.source, m.length_m, m.width_m, m.max_speed_mps, m.reaction_time_s, m.deceleration_mps2,
            m.stop_margin_m, m.warning_margin_m, m.warning_time_s) == ("agv", 1.2, 0.8, 2.0, 0.1, 1.0, 0.5, 2.5, 1.5)


def test_the_machine_margins_and_warning_time_default_as_documented():
    """stop_margin_m 0.2, warning_margin_m 1.0, warning_time_ms 1000 (1 s) when left out."""
    m = CellConfig.from_dict(blockade()).machine
    assert (m.stop_margin_m, m.warning_margin_m, m.warning_time_s, m.reaction_time_s) == (0.2, 1.0, 1.0, 0.1)


def test_zero_machine_margins_are_accepted():
    """A margin is '>= 0': zero is a valid (tight) margin, unlike a zero size, speed or time."""
    m = CellConfig.from_dict(blockade((("machine", "stop_margin_m"), 0),
                                      (("machine", "warning_margin_m"), 0.0))).machine
    assert (m.stop_margin_m, m.warning_margin_m) == (0.0, 0.0)


def test_tiny_positive_machine_quantities_are_accepted():
    """'> 0' is strict only at 0: a millimetre machine that brakes at 1 mm/s^2 is a valid (odd) configuration."""
    m = CellConfig.from_dict(blockade(*[(("machine", k), 0.001) for k in ("length_m", "width_m", "max_speed_mps",
                                                                         "deceleration_mps2")],
                                      (("machine", "reaction_time_ms"), 1),
                                      (("machine", "warning_time_ms"), 1))).machine
    assert (m.length_m, m.width_m, m.max_speed_mps, m.deceleration_mps2, m.reaction_time_s, m.warning_time_s) == \
        (0.001, 0.001, 0.001, 0.001, 0.001, 0.001)


def test_watched_areas_and_exceptions_of_a_blockade_cell():
    """[[watched]] shapes in order; a blockade exception may name the warning layer, and the stop layer with
    allow_danger."""
    cfg = CellConfig.from_dict(blockade(
        (("watched",), [{"circle": [5.0, 5.0, 1.0]}, {"polygon": [[0, 0], [2, 0], [2, 1]]}]),
        (("exceptions",), [dict(EXC, zones=["warning", "stop"], allow_danger=True)])))
    assert [(w.core, w.radius) for w in cfg.watched] == [(((5.0, 5.0),), 1.0), (((0.0, 0.0), (2.0, 0.0), (2.0, 1.0)),
                                                                                0.0)]
    assert cfg.exception_for("T-1").zones == ("warning", "stop") and cfg.zones == () and cfg.mask is None


# --- zones and the ISO 13855 sizing (Z1) -----------------------------------------------------------------------------
def square(half: float, cx: float = 0.0, cy: float = 0.0) -> list[list[float]]:
    return [[cx - half, cy - half], [cx + half, cy - half], [cx + half, cy + half], [cx - half, cy + half]]


def polygon_zones(danger: list, warning_radius: float = 20.0) -> tuple:
    return (("zones",), [{"name": "danger", "kind": "danger", "polygon": danger},
                         {"name": "warning", "kind": "warning", "circle": [0.0, 0.0, warning_radius]}])


@pytest.mark.parametrize("half,ok", [(3.0, True), (2.963, True), (2.961, False), (2.9, False)])
def test_a_square_danger_zone_must_keep_every_edge_s_away_from_the_machine(half, ok):
    """Z1 for a polygon: S = 2962 mm from the machine point to the nearest edge of a square around it."""
    data = zones(polygon_zones(square(half), 4.5))
    if ok:
        assert CellConfig.from_dict(data).zones[0].shape.core[0] == (-half, -half)
    else:
        assert refusal(data)[0] == "zones.danger"


def test_a_large_square_danger_zone_with_one_edge_near_the_machine_is_refused():
    """A 20 m square, but the machine 1 m from its right edge: S is measured to that edge, not across the square."""
    data = zones(polygon_zones(square(10.0)), (("cell", "machine_position"), [9.0, 0.0]))
    assert refusal(data)[0] == "zones.danger"
    assert CellConfig.from_dict(zones(polygon_zones(square(10.0)), (("cell", "machine_position"), [7.0, 0.0])))


def test_a_square_danger_zone_beside_the_machine_is_refused():
    """The machine outside a square zone whose edges are all more than S away from it: the zone does not hold it."""
    data = zones(polygon_zones(square(2.0, cx=8.0)), (("cell", "machine_position"), [0.0, 0.0]))
    assert refusal(data)[0] == "zones.danger"


@pytest.mark.parametrize("half,ok", [(3.47, True), (3.463, True), (3.461, False)])
def test_a_square_danger_zone_around_a_masked_disc_needs_s_plus_its_radius(half, ok):
    """Masked working volume a 0.5 m disc: every edge at least 2962 + 500 mm from its centre."""
    data = zones(polygon_zones(square(half)), (("mask",), {"circle": [0.0, 0.0, 0.5]}), (("restart",), DROP))
    if ok:
        assert CellConfig.from_dict(data).mask.radius == 0.5
    else:
        assert refusal(data)[0] == "zones.danger"


@pytest.mark.parametrize("radius,ok", [(3.67, True), (3.669, False)])
def test_a_round_danger_zone_around_a_masked_square_reaches_its_corners_plus_s(radius, ok):
    """Masked working volume the 1 m square around the robot: R >= sqrt(0.5) + 2.962 = 3.6691 m."""
    assert math.sqrt(0.5) + 2.962 == pytest.approx(3.66911, abs=1e-5)
    data = zones((("mask",), {"polygon": square(0.5)}), (("zones", 0, "circle"), [0.0, 0.0, radius]),
                 (("restart",), DROP))
    if ok:
        assert len(CellConfig.from_dict(data).mask.core) == 4
    else:
        assert refusal(data)[0] == "zones.danger"


@pytest.mark.parametrize("x,ok", [(0.238, True), (0.24, False)])
def test_the_hazard_is_the_machine_position_without_a_mask(x, ok):
    """Danger circle 3.2 m around the origin, machine at (x, 0): 3.2 - x must be >= 2.962 m."""
    data = zones((("cell", "machine_position"), [x, 0.0]))
    if ok:
        assert CellConfig.from_dict(data).machine_position == (x, 0.0)
    else:
        assert refusal(data)[0] == "zones.danger"


def test_an_interlock_zone_is_not_what_the_distance_is_checked_against():
    """Z1 concerns the danger zone: an interlock zone inside it may be small, the danger zone still needs S."""
    cfg = CellConfig.from_dict(zones((("zones",), [INNER] + ZONES["zones"])))
    assert [z.kind for z in cfg.zones] == ["interlock", "danger", "warning"]
    data = zones((("zones",), [dict(INNER, circle=[0.0, 0.0, 3.0])] + [dict(ZONES["zones"][0], circle=[0.0, 0.0, 2.95]),
                                                                        ZONES["zones"][1]]))
    assert refusal(data)[0] == "zones[1]"


@pytest.mark.parametrize("approach,s_mm", [
    ({"kind": "horizontal", "height_mm": 1000}, 1600 * 0.67 + 850),                 # C = max(850, 1200 - 400)
    ({"kind": "horizontal", "height_mm": 500, "S_R_mm": 100}, 1600 * 0.67 + 1000 + 100),
    ({"kind": "horizontal", "K_mm_s": 2000, "S_T_mm": 10, "S_W_mm": 20}, 2000 * 0.67 + 1200 + 30),
    ({"kind": "normal", "resolution_mm": 40}, 1600 * 0.67 + 8 * 26),               # 2000 T + C > 500: K = 1600
    ({"kind": "normal", "resolution_mm": 14}, 1600 * 0.67),                          # C = 0 below 14 mm
])
def test_the_danger_distance_follows_the_declared_approach(approach, s_mm):
    """ISO 13855 by hand for ΣT = 0.67 s: horizontal S = K T + C + S_R + S_T + S_W, normal the two-step K rule."""
    cfg = CellConfig.from_dict(zones((("approach",), approach)))
    assert cfg.danger_distance_mm == pytest.approx(s_mm)


def test_a_short_response_time_keeps_the_normal_approach_at_2000_mm_s():
    """Normal approach, ΣT = 0.1 s, d = 20 mm: S = 2000 x 0.1 + 8 x 6 = 248 mm (below 500, so K stays 2000)."""
    data = zones((("approach",), {"kind": "normal", "resolution_mm": 20}),
                 (("timing",), {"ttl_ms": 20, "loss_timeout_ms": 100, "hold_ms": 100, "max_cycle_ms": 10, "skew_ms": 0,
                                "stopping_time_ms": 70}))
    assert CellConfig.from_dict(data).danger_distance_mm == pytest.approx(248.0)


# --- check-config's summary -----------------------------------------------------------------------------------------
def test_describe_summarises_the_cell_for_check_config_and_the_decision_table():
    """Every field of the summary, by hand: name, profile, hash, ΣT, S, required sources, exceptions, H3
    declaration."""
    cfg = CellConfig.from_dict(zones((("sources", APPEND), GATE), (("people_count", "people_excluded"), True),
                                     (("exceptions",), [dict(EXC, shadow_allowance_m=0.25)])))
    assert describe(cfg) == {
        "name": "design-7-worked-timeline", "profile": "zones", "config_hash": cfg.hash, "response_time_s": 0.67,
        "danger_distance_mm": 2962.0, "required_sources": ["cam1", "gate1"],
        "sources": [{"id": "cam1", "role": "depth", "required": True, "integrity": "crc32", "key_sha256": None,
                     "ttl_ms": 200, "loss_timeout_ms": 1000},
                    {"id": "gate1", "role": "gate", "required": True, "integrity": "hmac",
                     "key_sha256": hashlib.sha256(bytes.fromhex(KEY)).hexdigest(), "ttl_ms": 200,
                     "loss_timeout_ms": 1000}],
        "restart_mode": "automatic",
        "withdrawn_guarantees": ["source cam1: integrity 'crc32' withdraws masquerade detection (DESIGN §7 worked "
                                 "example: the camera is wired to the arbiter in-process, no socket)"],
        "exceptions": [{"tag": "T-1", "zones": ("warning",), "allow_danger": False, "envelope_radius_m": 1.0,
                        "shadow_allowance_m": 0.25, "max_duration_ns": 5_000_000_000, "shadow_reason": ""}],
        "people_excluded_declared": True}
    assert len(cfg.hash) == 64 and int(cfg.hash, 16) >= 0


def test_describe_gives_the_distance_to_a_tenth_of_a_millimetre():
    """S = 2962.34 mm with S_W = 50.34 mm: the summary says 2962.3, the configuration keeps the exact value."""
    cfg = CellConfig.from_dict(zones((("approach", "S_W_mm"), 50.34)))
    assert cfg.danger_distance_mm == pytest.approx(2962.34)
    assert describe(cfg)["danger_distance_mm"] == 2962.3


def test_the_hash_is_of_the_configuration_as_given_whatever_its_order():
    """The hash is over canonical JSON: reordering keys changes nothing, any value change does."""
    data = zones()
    reordered = dict(reversed(list(data.items())))
    reordered["timing"] = dict(reversed(list(data["timing"].items())))
    assert CellConfig.from_dict(reordered).hash == CellConfig.from_dict(data).hash
    canonical = json.dumps(data, sort_keys=True, separators=(",", ":"), ensure_ascii=True)
    assert CellConfig.from_dict(data).hash == hashlib.sha256(canonical.encode()).hexdigest()
    assert CellConfig.from_dict(zones((("name",), "design-7-worked-timeline "))).hash != CellConfig.from_dict(data).hash


@pytest.mark.parametrize("name", ["object", "stop"])
def test_zone_names_of_the_zones_profile_are_the_users_own(name):
    """'object' and 'stop' are blockade layers; a zones-profile warning zone of that name takes an exception freely."""
    cfg = CellConfig.from_dict(zones((("zones", 1, "name"), name), (("exceptions",), [dict(EXC, zones=[name])])))
    assert cfg.exceptions[0].zones == (name,) and not cfg.exceptions[0].allow_danger


def test_nested_read_only_tables_are_accepted_by_from_dict():
    """from_dict takes any mapping, at every level: a host may pass frozen (read-only) tables."""
    from types import MappingProxyType
    data = zones()
    frozen = dict(data, timing=MappingProxyType(data["timing"]), speeds=MappingProxyType(data["speeds"]))
    cfg = CellConfig.from_dict(frozen)
    assert (cfg.timing, cfg.safe_speed) == (CellConfig.from_dict(data).timing, 1.0) and len(cfg.hash) == 64


# --- keys the profile or the approach does not use are refused, not ignored (E2) -----------------------------------
@pytest.mark.parametrize("data,key,rule", [
    case("watched-in-zones-profile", zones((("watched",), [{"circle": [5.0, 5.0, 1.0]}])), "watched",
         "only the blockade profile has [[watched]] areas"),
    case("mask-in-blockade-profile", blockade((("mask",), {"circle": [1.0, 1.0, 0.5]})), "mask",
         "only the zones profile has a [mask]"),
    case("watched-not-a-list", blockade((("watched",), 5)), "watched", "must be a list of [[watched]] areas"),
    *[case(f"normal-approach-with-{k}", zones((("approach",), {"kind": "normal", "resolution_mm": 14, k: 540})),
           f"approach.{k}", "only a horizontal approach has this key")
      for k in ("height_mm", "K_mm_s", "S_R_mm", "S_T_mm", "S_W_mm")],
    case("normal-approach-with-two-of-them", zones((("approach",), {"kind": "normal", "resolution_mm": 14,
                                                                     "K_mm_s": 2000, "height_mm": 0})),
         "approach.K_mm_s", "only a horizontal approach has this key"),
    case("horizontal-approach-with-resolution", zones((("approach", "resolution_mm"), 14)), "approach.resolution_mm",
         "only a normal approach has this key"),
])
def test_a_key_the_cell_would_not_read_is_refused_not_ignored(data, key, rule):
    """E2, every key checked: watched areas in a zones cell, a mask in a blockade cell or an S_R the normal approach
    never adds would otherwise be silently dropped, leaving less watched, or a smaller S, than the file says."""
    assert refusal(data) == (key, rule)
