"""The claim validator's refusals (C1, C3, C4; docs/WIRE_FORMAT.md, docs/CONFIG.md): each names its reason and the
offending field by its path, and the checks run in the documented order (bounded walk, integrity, body, time,
sequence).
"""
from __future__ import annotations

import hashlib
import math
import re

import pytest

from kernel import CellConfig, Reason
from kernel import wire
from kernel.claims import Claim
from kernel.config import region_holds_disc, FIT_TOL_M
from kernel.validate import Rejection, SequenceMemory, check_claim
from models.geometry import Shape
from tests.kernel.cells import MS, design7, design7_text
from tests.kernel.seed_cells import RTLS_KEY, RTLS_KEY_HEX, hmac_source

KEY = bytes.fromhex("9f8e7d6c5b4a39281706f5e4d3c2b1a0" * 2)


def names_field(detail: str, path: str) -> bool:
    """The detail names the field by its full path, as a word (not inside a longer name)."""
    return re.search(r"(?<![\w.])" + re.escape(path) + r"(?![\w])", detail) is not None


def longest_string(cfg: CellConfig) -> int:
    """WIRE_FORMAT, bounds: characters of one string: max(max_id_len, 64, the length of a full bitset)."""
    return max(cfg.limits.max_id_len, 64, (cfg.grid.ncells + 3) // 4 + 1)


def refused(result, reason: Reason, path: str) -> None:
    assert isinstance(result, Rejection), result
    assert result.reason == reason, result
    assert isinstance(result.detail, str) and names_field(result.detail, path), result


# --- C4: the bounded walk comes first, and names the node -------------------------------------------------------

def test_a_string_beyond_the_cells_bound_is_refused_for_bounds_before_its_seal_is_checked():
    """C4 and the order of checks: the walk bounds every string by the cell's [limits] before anything is hashed,
    so an over-long id under a wrong seal is refused BOUNDS, not CRC_MISMATCH (the adapter's generous producer
    bounds would let it through to the seal)."""
    cfg = design7()
    long_id = "o" * (longest_string(cfg) + 1)
    claim = dict(wire.objects_claim("cam1", 0, 1, 0, "0", [wire.object_entry(long_id, [(1.0, 1.0)])]),
                 crc32="00000000")
    refused(check_claim(claim, 0, cfg, None), Reason.BOUNDS, "body.objects[0].id")


@pytest.mark.parametrize("field", ["XL", "X", "Xx.y"])
def test_a_walk_refusal_names_a_top_level_field_by_its_whole_name(field):
    """A field whose name starts like a path separator or with a capital X is still named whole."""
    cfg = design7()
    claim = wire.seal(dict(wire.objects_claim("cam1", 0, 1, 0, "0", []), **{field: "s" * (longest_string(cfg) + 1)}),
                      "crc32")
    result = check_claim(claim, 0, cfg, None)
    assert isinstance(result, Rejection) and result.reason == Reason.BOUNDS, result
    assert result.detail.startswith(f"{field}: "), result


def test_a_claim_with_too_many_fields_is_refused_naming_the_claim_itself():
    """WIRE_FORMAT: at most 16 fields per object; the claim itself is the object at fault, named "claim"."""
    claim = wire.objects_claim("cam1", 0, 1, 0, "0", [])
    claim.update({f"extra{i}": 0 for i in range(17 - len(claim))})
    assert len(claim) == 17
    claim["crc32"] = "00000000"     # no seal can be computed over it: the walk refuses it before the seal is read
    refused(check_claim(claim, 0, design7(), None), Reason.BOUNDS, "claim")


# --- the envelope ---------------------------------------------------------------------------------------------

def test_a_wrong_kind_is_echoed_cut_to_64_characters():
    """A refused value is echoed bounded: the first 64 characters (the most an id or kind may have), no more."""
    claim = wire.seal(dict(wire.objects_claim("cam1", 0, 1, 0, "0", []), kind="k" * 100), "crc32")
    result = check_claim(claim, 0, design7(), None)
    assert isinstance(result, Rejection) and result.reason == Reason.WRONG_KIND, result
    assert repr("k" * 64) in result.detail, result


@pytest.mark.parametrize("kind,type_name", [(7, "int"), ([1], "list"), (True, "bool"), (None, "null")])
def test_a_kind_that_is_not_a_string_is_refused_naming_its_type(kind, type_name):
    claim = wire.seal(dict(wire.objects_claim("cam1", 0, 1, 0, "0", []), kind=kind), "crc32")
    result = check_claim(claim, 0, design7(), None)
    assert isinstance(result, Rejection) and result.reason == Reason.WRONG_KIND, result
    assert result.detail.endswith(f"not a {type_name}"), result


def test_an_hmac_mismatch_names_the_key_by_a_16_hex_digit_prefix_of_its_fingerprint():
    """C4: the key shows only as its SHA-256 fingerprint's prefix "sha256:" + 16 hex digits (the form the keys
    test names), never the key or the expected seal."""
    cam1 = design7_text().split('[[sources]]\nid = "cam1"', 1)[1].split("\n\n", 1)[0]
    cfg = CellConfig.from_toml(design7_text().replace(
        '[[sources]]\nid = "cam1"' + cam1,
        f'[[sources]]\nid = "cam1"\nrole = "depth"\nintegrity = "hmac"\nkey_hex = "{KEY.hex()}"'))
    forged = wire.seal(wire.objects_claim("cam1", 0, 1, 0, "0", []), "hmac", bytes(32))
    result = check_claim(forged, 0, cfg, None)
    assert isinstance(result, Rejection) and result.reason == Reason.HMAC_MISMATCH, result
    prefix = "sha256:" + hashlib.sha256(KEY).hexdigest()[:16]
    assert result.detail.endswith(f"(key {prefix})"), result


@pytest.mark.parametrize("key", ["t_ns", "seq"])
def test_minus_zero_is_not_a_decimal_string(key):
    """WIRE_FORMAT, 64-bit integers: not "-0"."""
    claim = wire.seal(dict(wire.objects_claim("cam1", 0, 1, 0, "0", []), **{key: "-0"}), "crc32")
    refused(check_claim(claim, 0, design7(), None), Reason.SCHEMA, key)


@pytest.mark.parametrize("text", ["1" + "0" * 19, "-1" + "0" * 19, "1" * 25])
def test_a_decimal_of_more_than_19_digits_is_refused_saying_how_many_digits_it_has(text):
    """WIRE_FORMAT: at most 19 digits; the bound is on the digits, and the detail says how many were sent."""
    claim = wire.seal(dict(wire.objects_claim("cam1", 0, 1, 0, "0", []), t_ns=text), "crc32")
    result = check_claim(claim, 0, design7(), None)
    refused(result, Reason.BOUNDS, "t_ns")
    assert f"{len(text.lstrip('-'))} digits" in result.detail, result


# --- C3: the source's own TTL, and strictly increasing sampling times -------------------------------------------

def short_ttl_cell() -> CellConfig:
    """DESIGN §7's cell whose camera has its own TTL of 100 ms, shorter than [timing]'s 200 ms (docs/CONFIG.md:
    a source's own values may be shorter than the cell's)."""
    text = design7_text().replace('id = "cam1"\n', 'id = "cam1"\nttl_ms = 100\n', 1)
    cfg = CellConfig.from_toml(text)
    assert cfg.source("cam1").ttl_ns == 100 * MS and cfg.timing.ttl_ns == 200 * MS
    return cfg


def test_a_claim_older_than_its_sources_own_ttl_is_delayed_even_within_the_cells_ttl():
    cfg = short_ttl_cell()
    claim = wire.seal(wire.objects_claim("cam1", 0, 1, 0, "0", []), "crc32")
    assert isinstance(check_claim(claim, 99 * MS, cfg, None), Claim)
    result = check_claim(claim, 150 * MS, cfg, None)
    assert isinstance(result, Rejection) and result.reason == Reason.DELAYED, result
    assert "TTL 100000000 ns" in result.detail, result


@pytest.mark.parametrize("epoch", [0, 1])
def test_a_claim_sampled_at_the_same_instant_as_the_last_accepted_one_is_refused(epoch):
    """DESIGN §3 "Claims": t_ns strictly increases per source, within an epoch and across epochs."""
    memory = SequenceMemory(epoch=0, seq=1, t_ns=5 * MS)
    same = wire.seal(wire.objects_claim("cam1", epoch, 2, 5 * MS, "0", []), "crc32")
    result = check_claim(same, 5 * MS, design7(), memory)
    assert isinstance(result, Rejection) and result.reason == Reason.TIME_BACKWARDS, result
    later = wire.seal(wire.objects_claim("cam1", epoch, 2, 5 * MS + 1, "0", []), "crc32")
    assert isinstance(check_claim(later, 5 * MS + 1, design7(), memory), Claim)


# --- H4: an object's visible part -----------------------------------------------------------------------------

SQUARE = [(1.0, 1.0), (2.0, 1.0), (2.0, 2.0), (1.0, 2.0)]


def objects_claim_with(entry: dict) -> dict:
    return wire.seal(wire.objects_claim("cam1", 0, 1, 0, "0", [entry]), "crc32")


def test_an_objects_visible_part_is_kept_as_the_hull_of_its_points():
    """The visible part (H4) is carried to the claim: the triangle seen, inside the square footprint."""
    seen = [(1.0, 1.0), (2.0, 1.0), (1.0, 2.0)]
    result = check_claim(objects_claim_with(wire.object_entry("o", SQUARE, visible=seen)), 0, design7(), None)
    assert isinstance(result, Claim), result
    (obj,) = result.body.objects
    assert obj.visible is not None and obj.visible.radius == 0.0
    assert sorted(obj.visible.core) == sorted(seen)
    assert sorted(obj.body.core) == sorted(SQUARE)


def test_an_object_without_a_visible_part_has_none():
    result = check_claim(objects_claim_with(wire.object_entry("o", SQUARE)), 0, design7(), None)
    assert isinstance(result, Claim) and result.body.objects[0].visible is None, result


@pytest.mark.parametrize("visible,path", [
    ([(1.5, 1.5), (2.5, 1.5)], "body.objects[0].visible"),        # reaches beyond the footprint
    ([], "body.objects[0].visible"),                              # at least one point
    ([(1.5, 1.5, 0.0)], "body.objects[0].visible[0]"),            # a point is a pair
])
def test_a_visible_part_outside_the_footprint_or_malformed_is_refused_naming_it(visible, path):
    entry = wire.object_entry("o", SQUARE)
    entry["visible"] = [[float(c) for c in p] for p in visible]
    refused(check_claim(objects_claim_with(entry), 0, design7(), None), Reason.BOUNDS, path)


def test_a_visible_part_that_is_not_a_list_is_refused_naming_it():
    entry = wire.object_entry("o", SQUARE)
    entry["visible"] = "all of it"
    refused(check_claim(objects_claim_with(entry), 0, design7(), None), Reason.SCHEMA, "body.objects[0].visible")


# --- S3: kernel.config.region_holds_disc at the tolerance --------------------------------------------------------

def test_a_disc_exactly_the_tolerance_wider_than_a_region_without_inside_counts_as_fitting():
    """S3's contract: a disc within FIT_TOL_M of fitting counts as fitting, so a point (or segment) region
    thickened by r holds a disc of radius exactly r + FIT_TOL_M, and nothing wider. (Diameters chosen so that
    d / 2 - r - FIT_TOL_M is exactly 0.0 in floating point: the boundary itself.)"""
    for r, diameter in ((0.0, 2 * FIT_TOL_M), (1e-9, 4e-9)):
        assert diameter / 2 - r - FIT_TOL_M == 0.0
        wider = math.nextafter(diameter, 1.0)
        for region in (Shape.circle(3.0, -1.0, r), Shape.capsule(0.0, 0.0, 2.0, 0.0, r)):
            assert region_holds_disc(region, diameter), region
        assert not region_holds_disc(Shape.circle(3.0, -1.0, r), wider)


# --- C4: the walk's bounds come from the cell's [limits] and grid (WIRE_FORMAT "Bounded work") --------------------

def metre_grid_cell(limits: str) -> CellConfig:
    """DESIGN §7's cell on a 1 m grid (12 x 12 = 144 cells, so a full bitset has at most 37 digits, fewer than 64)
    with the given [limits] and a tag reader (rtls, hmac)."""
    text = design7_text().replace("grid_resolution_m = 0.25", "grid_resolution_m = 1.0")
    cfg = CellConfig.from_toml(text + f"\n[limits]\n{limits}\n" + hmac_source("rtls", "rtls", RTLS_KEY_HEX))
    assert cfg.grid.ncells == 144
    return cfg


def test_a_64_character_adapter_name_passes_the_walk_even_where_ids_are_shorter():
    """WIRE_FORMAT: a string may have max(max_id_len, 64, a full bitset) characters, and `meta.adapter` 1..64: in a
    cell whose ids have at most 16 characters and whose bitsets fewer than 64, a 64-character adapter name is still
    accepted."""
    cfg = metre_grid_cell("max_id_len = 16")
    claim = wire.seal(wire.objects_claim("cam1", 0, 1, 0, "0", [], meta={"adapter": "a" * 64}), "crc32")
    assert isinstance(check_claim(claim, 0, cfg, None), Claim)


def test_where_neither_ids_nor_bitsets_are_longer_the_string_bound_is_64_characters():
    """The 65th character is beyond the walk's bound (64 here): refused BOUNDS before the (wrong) seal is read."""
    cfg = metre_grid_cell("max_id_len = 16")
    claim = dict(wire.objects_claim("cam1", 0, 1, 0, "0", []), crc32="00000000", x="s" * 65)
    result = check_claim(claim, 0, cfg, None)
    refused(result, Reason.BOUNDS, "x")
    assert result.detail == "x: string of 65 characters, more than 64 (C4)", result


def test_an_id_as_long_as_max_id_len_passes_the_walk_when_it_is_the_longest_string():
    """docs/CONFIG.md `max_id_len` (up to 256): ids of that length are accepted though longer than 64 and than any
    bitset of the grid; one character more is refused BOUNDS naming the id."""
    cfg = metre_grid_cell("max_id_len = 200")
    claim = wire.seal(wire.objects_claim("cam1", 0, 1, 0, "0", [wire.object_entry("o" * 200, [(1.0, 1.0)])]), "crc32")
    assert isinstance(check_claim(claim, 0, cfg, None), Claim)
    longer = wire.seal(wire.objects_claim("cam1", 0, 1, 0, "0", [wire.object_entry("o" * 201, [(1.0, 1.0)])]),
                       "crc32")
    refused(check_claim(longer, 0, cfg, None), Reason.BOUNDS, "body.objects[0].id")


def test_a_footprint_of_max_points_passes_the_walk_when_points_are_the_longest_list():
    """WIRE_FORMAT: a list may have max(max_objects, max_points, max_tags) entries: with max_points = 300 above
    max_objects (256), a footprint of 300 points (on a circle, all hull vertices) is accepted."""
    cfg = metre_grid_cell("max_points = 300")
    ring = [(math.cos(2 * math.pi * i / 300), math.sin(2 * math.pi * i / 300)) for i in range(300)]
    claim = wire.seal(wire.objects_claim("cam1", 0, 1, 0, "0", [wire.object_entry("o", ring)]), "crc32")
    result = check_claim(claim, 0, cfg, None)
    assert isinstance(result, Claim) and len(result.body.objects[0].body.core) == 300, result


def test_a_tag_reading_of_max_tags_passes_the_walk_when_tags_are_the_longest_list():
    """The same with max_tags = 300: a tag reader may report 300 tags."""
    cfg = metre_grid_cell("max_tags = 300")
    tags = [(f"T-{i}", -5.0 + (i % 20) * 0.5, -5.0 + (i // 20) * 0.5, 0.1) for i in range(300)]
    claim = wire.seal(wire.tags_claim("rtls", 0, 1, 0, tags), "hmac", RTLS_KEY)
    result = check_claim(claim, 0, cfg, None)
    assert isinstance(result, Claim) and len(result.body.tags) == 300, result


def test_where_every_list_limit_is_one_a_point_still_has_its_two_coordinates():
    """A point or a velocity is a pair whatever [limits] say, so the walk's list bound is at least 2: with
    max_objects = max_points = max_tags = 1 an object with a one-point footprint and a velocity is accepted, and a
    3-entry velocity is beyond the walk's bound (BOUNDS, before the wrong seal is read)."""
    cfg = metre_grid_cell("max_objects = 1\nmax_points = 1\nmax_tags = 1")
    claim = wire.seal(wire.objects_claim("cam1", 0, 1, 0, "0", [wire.object_entry("o", [(1.0, 1.0)],
                                                                                 velocity=(0.5, 0.0))]), "crc32")
    result = check_claim(claim, 0, cfg, None)
    assert isinstance(result, Claim) and result.body.objects[0].velocity == (0.5, 0.0), result
    three = wire.objects_claim("cam1", 0, 1, 0, "0", [wire.object_entry("o", [(1.0, 1.0)], velocity=(0.5, 0.0, 0.0))])
    result = check_claim(dict(three, crc32="00000000"), 0, cfg, None)
    refused(result, Reason.BOUNDS, "body.objects[0].velocity")
    assert result.detail == "body.objects[0].velocity: list of 3 entries, more than 2 (C4)", result


def test_the_longest_bitset_the_grid_accepts_passes_the_walk_and_one_digit_more_does_not():
    """WIRE_FORMAT "Grid bitsets": the kernel accepts bitsets of up to ceil(ncells / 4) + 1 digits (a leading zero
    allowed), and the walk bounds strings at least that long: on DESIGN §7's 2304-cell grid a 577-digit coverage of
    every cell is accepted; 578 characters are beyond the bound, which the refusal names in whole characters."""
    cfg = design7()
    longest = -(-cfg.grid.ncells // 4) + 1
    assert (cfg.grid.ncells, longest) == (2304, 577)
    full = "0" + "f" * (longest - 1)
    result = check_claim(wire.seal(wire.objects_claim("cam1", 0, 1, 0, full, []), "crc32"), 0, cfg, None)
    assert isinstance(result, Claim) and result.body.coverage == 2**2304 - 1, result
    claim = dict(wire.objects_claim("cam1", 0, 1, 0, "0" + full, []), crc32="00000000")
    result = check_claim(claim, 0, cfg, None)
    refused(result, Reason.BOUNDS, "body.coverage")
    assert result.detail == f"body.coverage: string of {longest + 1} characters, more than {longest} (C4)", result
