"""Configuration: an invalid cell refuses to start, naming the key and the rule it breaks (E2, Z1, S1, T1, C2).

Each test starts from DESIGN §7's worked cell (workcell/cells/design7.toml), breaks exactly one thing, and expects a
``ConfigError`` whose ``key`` is the dotted path of that thing. The ISO 13855 sizing is recomputed here by hand from
DESIGN §7's numbers, not taken from the code.
"""
from __future__ import annotations

import copy
import tomllib

import pytest

from kernel import CellConfig, ConfigError, Severity
from kernel.config import describe
from tests.kernel.cells import KEY, design7_text


def base() -> dict:
    return tomllib.loads(design7_text())


def refused(data: dict) -> ConfigError:
    with pytest.raises(ConfigError) as info:
        CellConfig.from_dict(data)
    err = info.value
    assert err.key and err.rule, err
    return err


def edited(**sections) -> dict:
    """DESIGN §7's cell with some entries of some tables replaced (value None deletes the entry)."""
    data = base()
    for section, entries in sections.items():
        table = data.setdefault(section, {})
        for key, value in entries.items():
            if value is None:
                table.pop(key, None)
            else:
                table[key] = value
    return data


BLOCKADE = f"""
schema_version = 1
name = "agv-aisle"
profile = "blockade"

[timing]
ttl_ms = 200
loss_timeout_ms = 1000
hold_ms = 1000
max_cycle_ms = 50
skew_ms = 10
stopping_time_ms = 300

[speeds]
safe = 1.0
warn = 0.5

[cell]
floor = [0.0, 0.0, 20.0, 10.0]
grid_resolution_m = 0.25

[approach]
kind = "horizontal"

[machine]
source = "agv"
length_m = 1.2
width_m = 0.8
max_speed_mps = 1.0
reaction_time_ms = 100
deceleration_mps2 = 1.0

[[sources]]
id = "cam1"
role = "depth"
integrity = "crc32"
masquerade_withdrawn_reason = "test cell: in-process"

[[sources]]
id = "agv"
role = "machine"
integrity = "hmac"
key_hex = "{KEY}"
"""


def test_the_design_cell_and_a_blockade_cell_are_accepted():
    cfg = CellConfig.from_dict(base())
    assert cfg.profile == "zones" and [z.name for z in cfg.zones] == ["danger", "warning"]
    agv = CellConfig.from_toml(BLOCKADE)
    assert agv.profile == "blockade" and agv.machine.source == "agv"


# --- times: 0 never means disabled (C2, E2) -------------------------------------------------------------------------
@pytest.mark.parametrize("key", ["ttl_ms", "loss_timeout_ms", "hold_ms", "max_cycle_ms"])
@pytest.mark.parametrize("value", [0, -1, -200])
def test_a_time_of_zero_or_less_is_refused(key, value):
    err = refused(edited(timing={key: value}))
    assert err.key == f"timing.{key}"
    assert "0" in err.rule


def test_a_ramp_time_of_zero_is_refused():
    assert refused(edited(timing={"ramp_ms": 0})).key == "timing.ramp_ms"


@pytest.mark.parametrize("key", ["ttl_ms", "loss_timeout_ms", "hold_ms", "max_cycle_ms"])
def test_a_required_time_cannot_be_left_out(key):
    assert refused(edited(timing={key: None})).key == f"timing.{key}"


@pytest.mark.parametrize("value", [200.5, "200", True, [200]])
def test_times_are_integer_milliseconds(value):
    assert refused(edited(timing={"ttl_ms": value})).key == "timing.ttl_ms"


@pytest.mark.parametrize("loss", [200, 150])
def test_loss_timeout_must_exceed_ttl(loss):
    err = refused(edited(timing={"loss_timeout_ms": loss}))
    assert err.key == "timing.loss_timeout_ms" and "ttl" in err.rule.lower()


def test_loss_timeout_one_ms_above_ttl_is_accepted():
    cfg = CellConfig.from_dict(edited(timing={"loss_timeout_ms": 201}))
    assert cfg.timing.loss_timeout_ns == 201_000_000 > cfg.timing.ttl_ns


def test_a_negative_skew_or_latency_is_refused():
    assert refused(edited(timing={"skew_ms": -1})).key == "timing.skew_ms"
    assert refused(edited(timing={"output_latency_ms": -1})).key == "timing.output_latency_ms"
    assert refused(edited(timing={"perception_delay_ms": -1})).key == "timing.perception_delay_ms"


@pytest.mark.parametrize("value", [0, -5])
def test_an_exception_without_a_maximum_duration_is_refused(value):
    data = base()
    data["exceptions"] = [{"tag": "T-1", "zones": ["warning"], "envelope_radius_m": 1.0, "max_duration_ms": value}]
    assert refused(data).key == "exceptions[0].max_duration_ms"


# --- speeds: 0 < warn <= safe <= 1 (S1) ---------------------------------------------------------------------------
@pytest.mark.parametrize("safe,warn,key", [
    (0.0, 0.0, "speeds.safe"),
    (1.1, 0.5, "speeds.safe"),
    (-0.5, -0.5, "speeds.safe"),
    (1.0, 0.0, "speeds.warn"),
    (1.0, -0.1, "speeds.warn"),
    (0.5, 0.6, "speeds.warn"),
    (0.4, 1.0, "speeds.warn"),
])
def test_speeds_outside_zero_warn_safe_one_are_refused(safe, warn, key):
    assert refused(edited(speeds={"safe": safe, "warn": warn})).key == key


@pytest.mark.parametrize("safe,warn", [(1.0, 1.0), (0.3, 0.3), (1.0, 0.01), (0.5, 0.25)])
def test_speeds_inside_the_rule_are_accepted(safe, warn):
    cfg = CellConfig.from_dict(edited(speeds={"safe": safe, "warn": warn}))
    assert (cfg.safe_speed, cfg.warn_speed) == (safe, warn)


def test_stop_and_interlock_speeds_are_not_configurable():
    """S1: only SAFE and WARN speeds are configurable; STOP and INTERLOCK are 0 in code."""
    assert refused(edited(speeds={"stop": 0.1})).key == "speeds.stop"
    assert refused(edited(speeds={"interlock": 0.0})).key == "speeds.interlock"


def test_a_missing_speed_is_refused():
    assert refused(edited(speeds={"warn": None})).key == "speeds.warn"


# --- matrices: only stricter, monotone (T1) -----------------------------------------------------------------------
def with_matrix(rows, text: str | None = None) -> dict:
    data = tomllib.loads(text) if text else base()
    data["matrix"] = {"rows": rows}
    return data


@pytest.mark.parametrize("rows", [
    [["WARN"], ["WARN"]],          # danger x body less strict than STOP
    [["STOP"], ["SAFE"]],          # warning x body less strict than WARN
    [["SAFE"], ["SAFE"]],
])
def test_a_zones_matrix_less_strict_than_its_profile_is_refused(rows):
    err = refused(with_matrix(rows))
    assert err.key.startswith("matrix") and "strict" in err.rule


def test_a_zones_matrix_that_is_not_monotone_is_refused():
    """Stricter than the default everywhere, but the outer warning zone outranks the danger zone it surrounds."""
    err = refused(with_matrix([["STOP"], ["INTERLOCK"]]))
    assert err.key.startswith("matrix") and "monotone" in err.rule


@pytest.mark.parametrize("rows", [[["STOP"], ["STOP"]], [["INTERLOCK"], ["STOP"]], [["INTERLOCK"], ["INTERLOCK"]]])
def test_a_stricter_monotone_zones_matrix_is_accepted(rows):
    cfg = CellConfig.from_dict(with_matrix(rows))
    assert [list(r) for r in cfg.tables.matrix.rows] == [[Severity[v] for v in row] for row in rows]


TABLE_1 = [["STOP", "STOP", "STOP"], ["STOP", "STOP", "STOP"], ["STOP", "STOP", "WARN"]]


def test_the_blockade_default_is_seed_000_table_1():
    cfg = CellConfig.from_toml(BLOCKADE)
    assert [[v.name for v in row] for row in cfg.tables.matrix.rows] == TABLE_1


def test_a_blockade_matrix_weaker_than_table_1_is_refused():
    rows = copy.deepcopy(TABLE_1)
    rows[2][2] = "SAFE"                                    # warning x warning: Table 1 slows, this would not
    assert refused(with_matrix(rows, BLOCKADE)).key.startswith("matrix")
    rows = copy.deepcopy(TABLE_1)
    rows[1][2] = "WARN"                                    # stop x warning
    assert refused(with_matrix(rows, BLOCKADE)).key.startswith("matrix")


def test_a_blockade_matrix_that_is_not_monotone_is_refused():
    rows = [["STOP", "STOP", "STOP"], ["STOP", "STOP", "STOP"], ["STOP", "STOP", "INTERLOCK"]]
    err = refused(with_matrix(rows, BLOCKADE))
    assert err.key.startswith("matrix") and "monotone" in err.rule


def test_a_stricter_blockade_matrix_is_accepted():
    rows = [["INTERLOCK", "STOP", "STOP"], ["STOP", "STOP", "STOP"], ["STOP", "STOP", "STOP"]]
    cfg = CellConfig.from_dict(with_matrix(rows, BLOCKADE))
    assert cfg.tables.matrix.rows[0][0] == Severity.INTERLOCK


@pytest.mark.parametrize("rows", [[["STOP"]], [["STOP", "STOP"], ["WARN", "WARN"]], [["STOP"], ["HALT"]],
                                  [[2], [1]], "STOP", None, [["STOP"], ["WARN"], ["WARN"]]])
def test_a_malformed_matrix_is_refused(rows):
    assert refused(with_matrix(rows)).key.startswith("matrix")


# --- Z1: the danger zone against ISO 13855 -----------------------------------------------------------------------
def design7_distance_mm(perception_delay_ms: float = 100) -> float:
    """DESIGN §7, by hand: ΣT = TTL + skew + max_cycle + output latency + stopping time + perception delay, and
    S = K ΣT + C + S_R + S_T + S_W with K = 1600 mm/s and C = 1200 mm for a horizontal approach at H = 0."""
    sigma_t = (200 + 10 + 50 + 10 + 300 + perception_delay_ms) / 1000
    return 1600 * sigma_t + 1200 + 540 + 100 + 50


def test_design_7_sizing_is_2962_mm():
    assert design7_distance_mm() == pytest.approx(2962.0)
    cfg = CellConfig.from_dict(base())
    assert cfg.timing.response_time_s == pytest.approx(0.67)
    assert cfg.danger_distance_mm == pytest.approx(2962.0)
    assert describe(cfg)["danger_distance_mm"] == pytest.approx(2962.0)


def danger_radius(data: dict, radius: float, centre=(0.0, 0.0)) -> dict:
    data["zones"][0]["circle"] = [centre[0], centre[1], radius]
    return data


def test_a_danger_zone_of_2_9_m_is_refused():
    err = refused(danger_radius(base(), 2.9))
    assert err.key == "zones.danger" and "2962" in err.rule


@pytest.mark.parametrize("radius,ok", [(2.95, False), (2.961, False), (2.963, True), (3.0, True)])
def test_the_danger_zone_bound_is_the_iso_distance(radius, ok):
    data = danger_radius(base(), radius)
    if ok:
        assert CellConfig.from_dict(data).zones[0].shape.radius == pytest.approx(radius)
    else:
        assert refused(data).key == "zones.danger"


def test_raising_the_perception_delay_makes_3_2_m_too_small():
    """A 7-frame median filter at 40 ms per frame adds 280 ms: S = 3250 mm > 3.2 m."""
    assert design7_distance_mm(280) == pytest.approx(3250.0)
    err = refused(edited(timing={"perception_delay_ms": 280}))
    assert err.key == "zones.danger" and "3250" in err.rule


def test_the_largest_perception_delay_3_2_m_allows():
    # 1600 ΣT + 1890 <= 3200  <=>  ΣT <= 0.81875 s  <=>  perception delay <= 248.75 ms
    assert design7_distance_mm(248) <= 3200 < design7_distance_mm(249)
    assert CellConfig.from_dict(edited(timing={"perception_delay_ms": 248})).danger_distance_mm <= 3200
    assert refused(edited(timing={"perception_delay_ms": 249})).key == "zones.danger"


@pytest.mark.parametrize("key,ms", [("ttl_ms", 500), ("stopping_time_ms", 600), ("max_cycle_ms", 300),
                                    ("output_latency_ms", 300), ("skew_ms", 300)])
def test_every_term_of_the_response_time_counts(key, ms):
    data = edited(timing={key: ms, "loss_timeout_ms": 2000})
    assert refused(data).key == "zones.danger"


def test_a_danger_zone_off_centre_is_measured_from_the_machine():
    """3.2 m radius, but centred 0.5 m away: towards -x only 2.7 m separate the machine from its edge."""
    err = refused(danger_radius(base(), 3.2, centre=(0.5, 0.0)))
    assert err.key == "zones.danger"


def test_the_danger_zone_is_measured_from_the_masked_hazard():
    """With the robot's working volume masked (0.5 m around it), S is measured from that volume's edge."""
    data = base()
    data["mask"] = {"circle": [0.0, 0.0, 0.5]}
    data.pop("restart")          # a person fits in a 0.5 m mask: manual restart (S3)
    assert refused(data).key == "zones.danger"
    data["zones"][0]["circle"] = [0.0, 0.0, 3.47]
    data["zones"][1]["circle"] = [0.0, 0.0, 4.5]
    CellConfig.from_dict(data)


def test_a_lower_approach_speed_than_walking_is_refused():
    assert refused(edited(approach={"K_mm_s": 1000})).key == "approach.K_mm_s"


def test_check_config_refuses_a_people_response_time_below_sigma_t():
    assert refused(edited(people={"response_time_ms": 500})).key == "people.response_time_ms"


# --- sources (C2, C3, F2) ------------------------------------------------------------------------------------------
def with_sources(*extra: dict) -> dict:
    data = base()
    data["sources"] = data["sources"] + [dict(s) for s in extra]
    return data


@pytest.mark.parametrize("integrity", ["crc32", "none"])
def test_a_people_count_source_without_hmac_is_refused(integrity):
    err = refused(with_sources({"id": "gate1", "role": "gate", "integrity": integrity}))
    assert err.key == "sources[1].integrity" and "hmac" in err.rule


def test_a_people_count_source_with_hmac_is_accepted():
    cfg = CellConfig.from_dict(with_sources({"id": "gate1", "role": "gate", "integrity": "hmac", "key_hex": KEY}))
    assert cfg.source("gate1").required


@pytest.mark.parametrize("key_hex", ["00112233", "zz112233445566778899aabbccddeeff", "0011223344556677889",
                                     ""])
def test_an_hmac_source_needs_a_real_key(key_hex):
    err = refused(with_sources({"id": "gate1", "role": "gate", "integrity": "hmac", "key_hex": key_hex}))
    assert err.key == "sources[1].key_hex"


def test_an_hmac_source_without_a_key_is_refused():
    assert refused(with_sources({"id": "det1", "role": "person_detector", "integrity": "hmac"})).key == \
        "sources[1].key_hex"


def test_a_key_on_a_source_without_hmac_is_refused():
    data = base()
    data["sources"][0]["key_hex"] = KEY
    assert refused(data).key == "sources[0].key_hex"


def test_missing_integrity_is_refused():
    data = base()
    del data["sources"][0]["integrity"]
    err = refused(data)
    assert err.key == "sources[0].integrity"


@pytest.mark.parametrize("value", ["sha1", "", "CRC32", None])
def test_an_unknown_integrity_mode_is_refused(value):
    data = base()
    data["sources"][0]["integrity"] = value if value is not None else 0
    assert refused(data).key == "sources[0].integrity"


def test_duplicate_source_ids_are_refused():
    err = refused(with_sources({"id": "cam1", "role": "depth", "integrity": "crc32"}))
    assert err.key == "sources[1].id" and "duplicate" in err.rule


@pytest.mark.parametrize("role", ["depth", "gate", "machine"])
def test_required_false_on_a_depth_gate_or_machine_source_is_refused(role):
    src = {"id": "s2", "role": role, "integrity": "hmac", "key_hex": KEY, "required": False}
    err = refused(with_sources(src))
    assert err.key == "sources[1].required"


def test_depth_gate_and_machine_sources_are_required_by_default_and_detectors_and_tags_are_not():
    agv = CellConfig.from_toml(BLOCKADE + f"""
[[sources]]
id = "gate1"
role = "gate"
integrity = "hmac"
key_hex = "{KEY}"

[[sources]]
id = "det1"
role = "person_detector"
integrity = "hmac"
key_hex = "{KEY}"

[[sources]]
id = "tag1"
role = "rtls"
integrity = "hmac"
key_hex = "{KEY}"
""")
    assert {s.id for s in agv.required_sources} == {"cam1", "agv", "gate1"}


def test_an_unknown_role_is_refused():
    assert refused(with_sources({"id": "lidar", "role": "lidar", "integrity": "crc32"})).key == "sources[1].role"


def test_a_cell_without_sources_or_without_a_depth_source_is_refused():
    data = base()
    data["sources"] = []
    assert refused(data).key == "sources"
    data["sources"] = [{"id": "det1", "role": "person_detector", "integrity": "hmac", "key_hex": KEY}]
    assert refused(data).key == "sources"


# --- zones (T2, Z1) -----------------------------------------------------------------------------------------------
def test_zones_that_do_not_nest_are_refused():
    data = base()
    data["zones"][1]["circle"] = [0.0, 0.0, 3.0]             # a warning zone inside the danger zone
    assert refused(data).key == "zones[1]"
    data = base()
    data["zones"][1]["circle"] = [2.0, 0.0, 4.5]             # large enough, but not around the danger zone
    assert refused(data).key == "zones[1]"


def test_zones_listed_outermost_first_are_refused():
    data = base()
    data["zones"] = list(reversed(data["zones"]))
    assert refused(data).key == "zones"


def test_a_zones_cell_without_a_danger_zone_is_refused():
    data = base()
    data["zones"] = [data["zones"][1]]
    assert refused(data).key == "zones"


def test_duplicate_zone_names_are_refused():
    data = base()
    data["zones"][1]["name"] = "danger"
    assert refused(data).key == "zones"


def test_an_interlock_zone_inside_the_danger_zone_is_accepted_and_outside_refused():
    data = base()
    data["zones"].insert(0, {"name": "inner", "kind": "interlock", "circle": [0.0, 0.0, 1.0]})
    cfg = CellConfig.from_dict(data)
    assert [z.kind for z in cfg.zones] == ["interlock", "danger", "warning"]
    data["zones"][0]["circle"] = [0.0, 0.0, 3.5]
    assert refused(data).key == "zones[1]"


def test_a_zone_with_no_shape_or_a_bad_shape_is_refused():
    data = base()
    del data["zones"][1]["circle"]
    assert refused(data).key == "zones[1]"
    data = base()
    data["zones"][1]["circle"] = [0.0, 0.0, -4.5]
    assert refused(data).key.startswith("zones[1].circle")
    data = base()
    data["zones"][1]["circle"] = [0.0, float("nan"), 4.5]
    assert refused(data).key.startswith("zones[1].circle")


# --- unknown keys anywhere, syntax, shape of the document (E2) -----------------------------------------------------
@pytest.mark.parametrize("section,key", [
    (None, "ttl"), ("timing", "ttl"), ("speeds", "turbo"), ("cell", "floor_m"), ("approach", "K"),
    ("people", "speed"), ("people_count", "disabled"), ("limits", "max_objs"),
])
def test_unknown_keys_are_refused_at_every_level(section, key):
    data = base()
    if section is None:
        data[key] = 200
        expected = f"<root>.{key}"
    else:
        data.setdefault(section, {})[key] = 1
        expected = f"{section}.{key}"
    assert refused(data).key == expected


def test_unknown_keys_in_listed_tables_are_refused():
    data = base()
    data["sources"][0]["trusted"] = True
    assert refused(data).key == "sources[0].trusted"
    data = base()
    data["zones"][0]["disabled"] = True
    assert refused(data).key == "zones[0].disabled"
    data = base()
    data["exceptions"] = [{"tag": "T-1", "zones": ["warning"], "envelope_radius_m": 1.0, "max_duration_ms": 5000,
                           "ignore_humans": True}]
    assert refused(data).key == "exceptions[0].ignore_humans"


def test_a_typo_in_toml_text_is_refused_with_its_key():
    text = design7_text().replace("hold_ms = 1000", "hold_ms = 1000\nhold_time_ms = 0")
    with pytest.raises(ConfigError) as info:
        CellConfig.from_toml(text)
    assert info.value.key == "timing.hold_time_ms"


@pytest.mark.parametrize("text", ["schema_version = ", "[timing\nttl_ms = 200", "a = 1\na = 2", "\x00",
                                  design7_text().replace("ttl_ms = 200", "ttl_ms = 200 ms")])
def test_bad_toml_syntax_is_refused(text):
    with pytest.raises(ConfigError) as info:
        CellConfig.from_toml(text)
    assert info.value.key == "<toml>" and "TOML" in info.value.rule


@pytest.mark.parametrize("version", [0, 2, "1", True, None])
def test_the_schema_version_must_be_1(version):
    data = base()
    if version is None:
        del data["schema_version"]
    else:
        data["schema_version"] = version
    assert refused(data).key == "<root>.schema_version"


def test_an_unknown_profile_is_refused():
    data = base()
    data["profile"] = "cobot"
    assert refused(data).key == "<root>.profile"


@pytest.mark.parametrize("doc", [[], "cell", 42, None])
def test_a_document_that_is_not_a_table_is_refused(doc):
    with pytest.raises(ConfigError):
        CellConfig.from_dict(doc)


def test_an_empty_document_is_refused():
    with pytest.raises(ConfigError):
        CellConfig.from_toml("")


def test_a_refusal_is_a_config_error_with_key_and_rule_in_its_message():
    err = refused(edited(timing={"hold_ms": 0}))
    assert isinstance(err, ValueError)
    assert str(err).startswith("timing.hold_ms") and err.rule in str(err)


# --- check-config's account of withdrawn guarantees (C3) -----------------------------------------------------------
def test_describe_lists_withdrawn_guarantees_for_integrity_none():
    data = with_sources({"id": "cam2", "role": "depth", "integrity": "none",
                         "masquerade_withdrawn_reason": "bench camera on a private cable"})
    data["sources"][0]["integrity"] = "none"
    cfg = CellConfig.from_dict(data)
    withdrawn = describe(cfg)["withdrawn_guarantees"]
    assert len(withdrawn) == 2
    for source in ("cam1", "cam2"):
        line = next(w for w in withdrawn if source in w)
        assert "corruption" in line and "masquerade" in line
    assert "bench camera on a private cable" in next(w for w in withdrawn if "cam2" in w)


def test_describe_withdraws_nothing_when_every_source_is_authenticated():
    data = base()
    data["sources"][0]["integrity"] = "hmac"
    data["sources"][0]["key_hex"] = KEY
    del data["sources"][0]["masquerade_withdrawn_reason"]
    assert describe(CellConfig.from_dict(data))["withdrawn_guarantees"] == []


def test_describe_reports_the_sizing_and_required_sources():
    summary = describe(CellConfig.from_dict(base()))
    assert summary["response_time_s"] == pytest.approx(0.67)
    assert summary["required_sources"] == ["cam1"]
    assert summary["profile"] == "zones"


def test_the_config_hash_changes_with_any_value():
    a = CellConfig.from_dict(base())
    b = CellConfig.from_dict(edited(timing={"hold_ms": 1001}))
    assert a.hash != b.hash and a.hash == CellConfig.from_dict(base()).hash
