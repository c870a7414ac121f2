"""Configuration hardening: each refusal names its key and its rule, each boundary is accepted (E2, H4, H2, C4, Z1).

The values come from the requirements (DESIGN §3, §5) and the standards they cite, not from the code: the self
band at most 0.10 m (H4), muting at most 10 minutes (PLCopen MaxMutingTime, H2), hmac for every source that can
relax a decision (C4), a key only as its SHA-256 fingerprint in anything printed (C4), no time 0 (C2), grid bounds
in whole millimetres (docs/WIRE_FORMAT.md), a mask never replaced by its hull (V1), per-source TTLs under the cell's
bound with ΣT over the required sources (Z1). Every bad number is a ConfigError, never an OverflowError.
"""
from __future__ import annotations

import hashlib
import json
import subprocess
import sys
import tomllib
from pathlib import Path

import pytest

from kernel import Arbiter, CellConfig, ConfigError
from kernel.config import describe
from tests.kernel.cells import CELLS, KEY, design7_text

ROOT = Path(__file__).resolve().parents[2]
KEY_SHA = hashlib.sha256(bytes.fromhex(KEY)).hexdigest()


def design7() -> dict:
    return tomllib.loads(design7_text())


def refused(data) -> ConfigError:
    with pytest.raises(ConfigError) as info:
        CellConfig.from_dict(data)
    err = info.value
    assert err.key and err.rule
    return err


def source(**kw) -> dict:
    return {"id": "s1", "role": "depth", "integrity": "hmac", "key_hex": KEY} | kw


def with_source(**kw) -> dict:
    data = design7()
    data["sources"].append(source(**kw))
    return data


# --- H4: the self band ------------------------------------------------------------------------------------------
@pytest.mark.parametrize("value,ok", [(0.10, True), (0.0, True), (0.1001, False), (0.45, False)])
def test_the_self_band_is_at_most_a_tenth_of_a_metre(value, ok):
    data = design7()
    data["cell"]["self_tolerance_m"] = value
    if ok:
        assert CellConfig.from_dict(data).self_tolerance_m == value
    else:
        err = refused(data)
        assert err.key == "cell.self_tolerance_m" and "(H4)" in err.rule


# --- H2: bounded muting -------------------------------------------------------------------------------------------
@pytest.mark.parametrize("ms,ok", [(600_000, True), (600_001, False), (86_400_000, False)])
def test_an_exception_lasts_at_most_ten_minutes(ms, ok):
    data = design7()
    data["exceptions"] = [{"tag": "T-1", "zones": ["warning"], "envelope_radius_m": 1.0, "max_duration_ms": ms}]
    if ok:
        assert CellConfig.from_dict(data).exceptions[0].max_duration_ns == ms * 1_000_000
    else:
        err = refused(data)
        assert err.key == "exceptions[0].max_duration_ms" and "600000" in err.rule


# --- C4: integrity of the sources that can relax a decision ------------------------------------------------------
@pytest.mark.parametrize("role", ["rtls", "person_detector", "gate"])
@pytest.mark.parametrize("integrity", ["crc32", "none"])
def test_the_refusal_names_the_role_and_c4_even_with_a_withdrawal(role, integrity):
    data = design7()
    data["sources"].append({"id": "s1", "role": role, "integrity": integrity,
                            "masquerade_withdrawn_reason": "cannot be withdrawn for these"})
    err = refused(data)
    assert (err.key, err.rule.startswith(f"a {role} source must use 'hmac'"), "(C4)" in err.rule) == \
        ("sources[1].integrity", True, True)


@pytest.mark.parametrize("integrity", ["crc32", "none"])
def test_a_mobile_machines_state_source_must_use_hmac(integrity):
    from tests.kernel.seed_cells import blockade_text
    data = tomllib.loads(blockade_text())
    agv = next(s for s in data["sources"] if s["id"] == "agv")
    agv.pop("key_hex")
    agv["integrity"] = integrity
    err = refused(data)
    assert err.key == "sources[1].integrity" and "machine" in err.rule and "(C4)" in err.rule


@pytest.mark.parametrize("integrity", ["crc32", "none"])
def test_a_depth_source_without_hmac_needs_an_explicit_masquerade_withdrawal(integrity):
    data = design7()
    data["sources"][0] = {"id": "cam1", "role": "depth", "integrity": integrity}
    err = refused(data)
    assert err.key == "sources[0].integrity" and "masquerade_withdrawn_reason" in err.rule and "(C4)" in err.rule
    data["sources"][0]["masquerade_withdrawn_reason"] = "a private cable"
    cfg = CellConfig.from_dict(data)
    assert any(g.startswith("source cam1:") and "masquerade" in g and "a private cable" in g
               for g in cfg.withdrawn_guarantees())


def test_an_hmac_source_has_no_masquerade_to_withdraw():
    err = refused(with_source(masquerade_withdrawn_reason="why"))
    assert err.key == "sources[1].masquerade_withdrawn_reason"


def test_every_bundled_cells_relaxing_sources_use_hmac():
    for path in sorted(CELLS.glob("*.toml")):
        data = tomllib.loads(path.read_text())
        for s in data["sources"]:
            if s["role"] in ("rtls", "person_detector", "gate", "machine"):
                assert s["integrity"] == "hmac", (path.name, s["id"])
            elif s["integrity"] != "hmac":
                assert s.get("masquerade_withdrawn_reason"), (path.name, s["id"])


# --- C4: keys never leave the configuration ------------------------------------------------------------------------
def test_describe_and_the_repr_carry_the_fingerprint_never_the_key():
    cfg = CellConfig.from_dict(with_source())
    text = json.dumps(describe(cfg)) + repr(cfg) + repr(cfg.sources) + json.dumps(cfg.redacted_raw())
    assert KEY not in text and KEY.upper() not in text
    assert KEY_SHA in json.dumps(describe(cfg))
    assert cfg.source("s1").key_fingerprint == KEY_SHA
    assert next(s for s in cfg.redacted_raw()["sources"] if s["id"] == "s1")["key_sha256"] == KEY_SHA


@pytest.mark.parametrize("bad", [KEY[:-2], KEY + "a", KEY[:-1] + "g", KEY * 9])
def test_a_bad_key_is_refused_without_showing_it(bad):
    err = refused(with_source(key_hex=bad))
    assert err.key == "sources[1].key_hex"
    assert bad not in str(err) and bad[:16] not in str(err)


def test_problems_never_show_a_key_either():
    text = design7_text() + f'\n[[sources]]\nid = "s1"\nrole = "rtls"\nintegrity = "crc32"\nkey_hex = "{KEY}"\n'
    problems = CellConfig.problems(text)
    assert problems and all(KEY not in str(p) for p in problems)


# --- E2, item 8: every bad number is a ConfigError naming key and rule --------------------------------------------
@pytest.mark.parametrize("path,value", [
    (("speeds", "safe"), 10 ** 400),
    (("cell", "floor"), [-1e308, -1e308, 1e308, 1e308]),
    (("cell", "floor"), [-(10 ** 400), 0, 1, 1]),
    (("cell", "machine_position"), [1e308, 0.0]),
    (("zones", 1, "circle"), [0.0, 0.0, 1e308]),
    (("zones", 1, "circle"), [0.0, 0.0, 10 ** 400]),
    (("zones", 1, "circle"), [1e300, 0.0, 4.5]),
    (("timing", "ttl_ms"), 10 ** 400),
    (("timing", "hold_ms"), 2 ** 63),
    (("approach", "S_R_mm"), 1e308),
    (("approach", "K_mm_s"), 10 ** 400),
    (("people", "warning_margin_m"), 1e308),
    (("limits", "max_objects"), 2 ** 64),
    (("limits", "max_radius_m"), 1e300),
    (("sources", 0, "position_error_m"), 1e308),
    (("sources", 0, "origin"), [1e308, 1e308]),
])
def test_a_huge_number_is_a_config_error_naming_its_key(path, value):
    data = design7()
    node = data
    for step in path[:-1]:
        node = node.setdefault(step, {}) if isinstance(node, dict) else node[step]
    node[path[-1]] = value
    err = refused(data)
    dotted = ".".join(str(p) for p in path if not isinstance(p, int))
    assert err.key.replace("[1]", "").replace("[0]", "").startswith(dotted.split(".")[0])


def test_the_largest_accepted_warning_circle_still_builds_an_arbiter():
    """Today a 1e308 warning circle passed check-config and then Arbiter() raised; 100 m is the bound."""
    data = design7()
    data["zones"][1]["circle"] = [0.0, 0.0, 100.0]
    cfg = CellConfig.from_dict(data)
    assert Arbiter(cfg).decide(0).state.name == "INTERLOCK"
    data["zones"][1]["circle"] = [0.0, 0.0, 100.001]
    assert refused(data).key == "zones[1].circle.r"


@pytest.mark.parametrize("value", [0, -1])
def test_a_people_response_time_of_zero_is_refused(value):
    data = design7()
    data["people"] = {"response_time_ms": value}
    err = refused(data)
    assert err.key == "people.response_time_ms" and "0 never means disabled" in err.rule


# --- C4, item 5: every limit has an upper bound -------------------------------------------------------------------
def test_every_limit_accepts_its_upper_bound():
    data = design7()
    data["limits"] = {"max_objects": 4096, "max_points": 1024, "max_tags": 1024, "max_people": 100_000,
                      "max_object_speed_mps": 50.0, "max_id_len": 256, "max_radius_m": 100.0,
                      "max_claim_bytes": 4_194_304}
    lim = CellConfig.from_dict(data).limits
    assert (lim.max_objects, lim.max_claim_bytes, lim.max_radius_m) == (4096, 4_194_304, 100.0)


def test_the_claim_size_bound_defaults_to_256_kib():
    assert CellConfig.from_dict(design7()).limits.max_claim_bytes == 262_144


# --- problems(): every error of a file -----------------------------------------------------------------------------
def test_problems_lists_every_broken_section_and_from_toml_raises_the_first():
    text = (design7_text().replace("safe = 1.0", "safe = 2.0").replace("K_mm_s = 1600", "K_mm_s = 1000")
            .replace('integrity = "crc32"', 'integrity = "crc64"'))
    text += '\n[limits]\nmax_objects = 0\n'
    problems = CellConfig.problems(text)
    keys = [p.key for p in problems]
    assert keys == ["speeds.safe", "approach.K_mm_s", "sources[0].integrity", "limits.max_objects"], keys
    with pytest.raises(ConfigError) as info:
        CellConfig.from_toml(text)
    assert info.value.key == "speeds.safe"


def test_a_section_that_needs_a_broken_one_is_skipped_not_misreported():
    """Sources need [timing] (their TTL defaults and bounds): with [timing] broken they are not judged at all."""
    text = design7_text().replace("ttl_ms = 200", "ttl_ms = 0").replace('integrity = "crc32"', 'integrity = "x"')
    assert [p.key for p in CellConfig.problems(text)] == ["timing.ttl_ms"]


def test_problems_reports_every_bad_source_entry():
    data = design7()
    data["sources"] += [{"id": "t1", "role": "rtls", "integrity": "crc32"}, {"id": "g1", "role": "gate"}]
    keys = [p.key for p in CellConfig.problems_of(data)]
    assert keys == ["sources[1].integrity", "sources[2].integrity"]


def test_problems_of_a_valid_cell_is_empty_and_bad_toml_is_one_problem():
    assert CellConfig.problems(design7_text()) == []
    [only] = CellConfig.problems("name = ")
    assert only.key == "<toml>"


# --- the grid in whole millimetres --------------------------------------------------------------------------------
@pytest.mark.parametrize("floor,res,ok", [
    ([-6.0, -6.0, 6.9, 6.0], 0.3, True),
    ([-6.0, -6.0, 6.0, 6.0], 0.001 * 250, True),
    ([-6.0005, -6.0, 6.0, 6.0], 0.25, False),
    ([-6.0, -6.0, 6.0, 6.0], 0.0125, False),
])
def test_floor_bounds_and_grid_resolution_are_whole_millimetres(floor, res, ok):
    data = design7()
    data["cell"]["floor"], data["cell"]["grid_resolution_m"] = floor, res
    if ok:
        CellConfig.from_dict(data)
    else:
        err = refused(data)
        assert err.key in ("cell.floor", "cell.grid_resolution_m") and "1 mm" in err.rule


# --- masks: convex as given, never hulled -------------------------------------------------------------------------
def masked(points) -> dict:
    data = design7()
    data["mask"] = {"polygon": points}
    data.pop("restart")
    data["zones"][0]["circle"] = [0.0, 0.0, 3.6]
    data["zones"][1]["circle"] = [0.0, 0.0, 4.5]
    return data


def test_an_l_shaped_mask_is_refused_not_hulled():
    """A person in the notch of an L-shaped mask would be ignored if the mask were replaced by its hull (V1)."""
    err = refused(masked([[0, 0], [0.4, 0], [0.4, 0.2], [0.2, 0.2], [0.2, 0.4], [0, 0.4]]))
    assert err.key == "mask.polygon" and "convex" in err.rule


@pytest.mark.parametrize("points", [
    [[0, 0], [0.4, 0], [0.4, 0.4], [0, 0.4]],                # counter-clockwise
    [[0, 0], [0, 0.4], [0.4, 0.4], [0.4, 0]],                # clockwise
    [[0, 0], [0.2, 0], [0.4, 0], [0.4, 0.4], [0, 0.4]],      # a collinear point on an edge
])
def test_a_convex_mask_in_either_orientation_is_accepted(points):
    assert len(CellConfig.from_dict(masked(points)).mask.core) == 4


@pytest.mark.parametrize("points", [
    [[0, 0], [0.4, 0.4], [0.4, 0], [0, 0.4]],                # a bow tie: the points are a square's, the order not
    [[0, 0], [0.4, 0], [0.4, 0], [0.4, 0.4], [0, 0.4]],      # a repeated point
    [[0, 0], [0.2, 0], [0.4, 0]],                            # collinear: no area
])
def test_a_self_crossing_or_degenerate_mask_is_refused(points):
    assert refused(masked(points)).key == "mask.polygon"


def test_a_non_convex_zone_is_still_hulled_which_only_enlarges_it():
    data = design7()
    data["zones"][1] = {"name": "warning", "kind": "warning",
                        "polygon": [[-5, -5], [5, -5], [5, 5], [0, 0.5], [-5, 5]]}
    data["zones"][0]["circle"] = [0.0, 0.0, 3.2]
    # the notch would cut into the danger zone; the hull does not, and is what the kernel watches
    cfg = CellConfig.from_dict(data)
    assert len(cfg.zones[1].shape.core) == 4


# --- per-source TTL and ΣT (Z1) ------------------------------------------------------------------------------------
def test_a_source_ttl_above_the_cells_bound_is_refused_and_the_bound_can_be_raised():
    err = refused(with_source(ttl_ms=201))
    assert err.key == "sources[1].ttl_ms" and "<= 200 ms" in err.rule
    data = with_source(ttl_ms=400, role="person_detector")     # optional: ΣT and the danger zone stay as they are
    data["timing"]["max_source_ttl_ms"] = 400
    assert CellConfig.from_dict(data).source("s1").ttl_ns == 400_000_000


def test_a_source_loss_timeout_above_the_cells_bound_is_refused():
    err = refused(with_source(loss_timeout_ms=1001))
    assert err.key == "sources[1].loss_timeout_ms" and "<= 1000 ms" in err.rule
    data = with_source(loss_timeout_ms=3000)
    data["timing"]["max_source_loss_timeout_ms"] = 3000
    assert CellConfig.from_dict(data).source("s1").loss_timeout_ns == 3_000_000_000


def test_the_bounds_are_never_below_the_cells_own_values():
    data = design7()
    data["timing"]["max_source_ttl_ms"] = 199
    assert refused(data).key == "timing.max_source_ttl_ms"
    data = design7()
    data["timing"]["max_source_loss_timeout_ms"] = 999
    assert refused(data).key == "timing.max_source_loss_timeout_ms"


def test_sigma_t_takes_the_largest_ttl_of_a_required_source():
    """DESIGN §7: ΣT = 0.67 s with TTL 200 ms; a required camera with TTL 300 ms makes it 0.77 s; an optional tag
    reader's 500 ms does not enter (its silence only makes decisions stricter)."""
    data = with_source(ttl_ms=300)
    data["timing"]["max_source_ttl_ms"] = 500
    data["zones"][0]["circle"] = [0.0, 0.0, 3.2]
    data["approach"]["S_R_mm"] = 0                        # keep the 3.2 m danger zone large enough for ΣT 0.77
    cfg = CellConfig.from_dict(data)
    assert cfg.timing.response_time_s == pytest.approx(0.77)
    data = design7()
    data["timing"]["max_source_ttl_ms"] = 500
    data["sources"].append({"id": "tags", "role": "rtls", "integrity": "hmac", "key_hex": KEY, "ttl_ms": 500,
                            "loss_timeout_ms": 1000})
    assert CellConfig.from_dict(data).timing.response_time_s == pytest.approx(0.67)


def test_a_longer_required_ttl_can_make_the_danger_zone_too_small():
    """ΣT 0.87 s: S = 1600 x 0.87 + 1200 + 540 + 100 + 50 = 3282 mm > 3.2 m (Z1)."""
    data = with_source(ttl_ms=400)
    data["timing"]["max_source_ttl_ms"] = 400
    assert refused(data).key == "zones.danger"


# --- check-config: every problem, fingerprints, withdrawn guarantees -----------------------------------------------
def check_config(path: Path) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, "-m", "workcell", "check-config", str(path)], cwd=ROOT,
                          capture_output=True, text=True, timeout=60)


def test_check_config_prints_every_problem_and_exits_1(tmp_path):
    cell = tmp_path / "bad.toml"
    cell.write_text(design7_text().replace("ttl_ms = 200", "ttl_ms = 0").replace("safe = 1.0", "safe = 2.0"))
    out = check_config(cell)
    assert out.returncode == 1
    assert "timing.ttl_ms: must be > 0" in out.stderr and "speeds.safe: must satisfy" in out.stderr
    assert "2 problems" in out.stderr


def test_check_config_shows_fingerprints_restart_mode_and_withdrawn_guarantees(tmp_path):
    text = (CELLS / "seed001.toml").read_text()
    cell = tmp_path / "seed001.toml"
    cell.write_text(text)
    out = check_config(cell)
    assert out.returncode == 0, out.stderr
    keys = [line.split('"')[1] for line in text.splitlines() if line.startswith("key_hex")]
    assert keys and all(k not in out.stdout + out.stderr for k in keys)
    assert all(hashlib.sha256(bytes.fromhex(k)).hexdigest() in out.stdout for k in keys)
    assert "restart mode (S3): automatic; a person can stand unseen in the masked envelope" in out.stdout
    assert "withdrawn guarantee: restart: automatic restart withdraws the restart interlock (S3)" in out.stdout
    assert "withdrawn guarantee: exception T-PASS: shadow allowance 1.5 m" in out.stdout


def test_a_cell_with_more_zones_than_the_kernel_can_tell_from_outside_every_zone_is_refused():
    """H2: ``facts.NO_ZONE`` marks an object outside every zone, where an exception may hold; a zone whose index
    equalled it would be read as outside every zone (found with a 101-zone cell: zone 99 took the exception's
    'outside' branch). The configuration caps the zones below that index: 16 are accepted, 17 refused by key."""
    from kernel.config import MAX_ZONES
    from kernel.facts import NO_ZONE
    from tests.kernel.seed_cells import zones_text
    assert MAX_ZONES < NO_ZONE

    def with_warning_zones(n: int) -> str:
        text = zones_text()
        extra = "".join(f'\n[[zones]]\nname = "w{i}"\nkind = "warning"\ncircle = [0.0, 0.0, {4.6 + 0.1 * i:.1f}]\n'
                        for i in range(n))
        end = text.index("\n[", text.rindex("[[zones]]") + 1)
        return text[:end] + "\n" + extra + text[end:]

    base = CellConfig.from_toml(zones_text())
    room = MAX_ZONES - len(base.zones)
    assert len(CellConfig.from_toml(with_warning_zones(room)).zones) == MAX_ZONES
    with pytest.raises(ConfigError) as refused:
        CellConfig.from_toml(with_warning_zones(room + 1))
    assert refused.value.key == "zones" and f"at most {MAX_ZONES}" in str(refused.value)
