"""C3 per integrity mode and per claim kind: corruption, repetition, deletion, insertion, resequencing, delay and
masquerade, each on objects, tags, people_count and machine_state claims sealed with hmac, crc32 and none.

What each mode promises (DESIGN §3 "Validation"): hmac detects corruption and masquerade; crc32 detects corruption
but not a forger who recomputes the CRC; none detects neither (the withdrawn guarantees check-config shows). The
sequence and time measures detect repetition, insertion, resequencing and delay in every mode, and count deletion.
Where check-config refuses a weak mode for a kind (people counts, machine state), validation is still tested with
it: the source's configuration is replaced after loading, so the check holds on its own (defence in depth).
"""
from __future__ import annotations

import copy
import dataclasses

import pytest

from kernel import CellConfig, Reason
from kernel import wire
from kernel.claims import Claim
from kernel.validate import SequenceMemory, check_claim, gap_of
from tests.kernel.seed_cells import blockade_text

MS = 1_000_000
KEY = bytes(range(32))
FORGER_KEY = bytes(range(1, 33))
SOURCES = {"objects": "cam1", "tags": "tag9", "people_count": "gate9", "machine_state": "agv"}
EXTRA = f"""
[[sources]]
id = "tag9"
role = "rtls"
required = false
integrity = "hmac"
key_hex = "{KEY.hex()}"

[[sources]]
id = "gate9"
role = "gate"
integrity = "hmac"
key_hex = "{KEY.hex()}"
"""
BASE = CellConfig.from_toml(blockade_text() + EXTRA)


def cell(kind: str, mode: str) -> CellConfig:
    """The blockade cell with the source of ``kind`` switched to ``mode`` after loading."""
    sources = tuple(dataclasses.replace(s, integrity=mode, key=KEY if mode == "hmac" else None)
                    if s.id == SOURCES[kind] else s for s in BASE.sources)
    return dataclasses.replace(BASE, sources=sources)


def body(kind: str, variant: int = 0) -> dict:
    """A valid body; variant 1 differs in one safety-relevant field (what a corruption or a forger changes)."""
    if kind == "objects":
        return {"coverage": "0" if variant else "f", "objects": []}
    if kind == "tags":
        return {"tags": [{"tag": "T-1", "position": [1.0 + variant, 2.0], "dispersion": 0.1}]}
    if kind == "people_count":
        return {"count": 2 - 2 * variant, "rezero": False}
    return {"position": [3.0 + variant, 3.0], "heading_rad": 0.0, "velocity": [0.2, 0.0], "yaw_rate_rps": 0.0}


def claim(kind: str, mode: str, seq: int, t: int, variant: int = 0, key: bytes = KEY, epoch: int = 0) -> dict:
    raw = wire.envelope(kind, SOURCES[kind], epoch, seq, t, body(kind, variant))
    return wire.seal(raw, mode, key if mode == "hmac" else None)


class Channel:
    """One source's stream through validation, keeping the sequence memory as the arbiter does on accept."""

    def __init__(self, kind: str, mode: str):
        self.kind, self.mode, self.cfg, self.memory = kind, mode, cell(kind, mode), None

    def submit(self, raw: dict, now: int):
        result = check_claim(copy.deepcopy(raw), now, self.cfg, self.memory)
        if isinstance(result, Claim):
            gap = gap_of(result, self.memory)
            self.memory = SequenceMemory(result.epoch, result.seq, result.t_ns)
            return "ACCEPTED", gap
        return result.reason.name, 0

    def first(self) -> int:
        """A first accepted claim (seq 1, t 100 ms); returns now."""
        now = 100 * MS
        assert self.submit(claim(self.kind, self.mode, 1, now), now) == ("ACCEPTED", 0)
        return now


KINDS = list(SOURCES)
MODES = ["hmac", "crc32", "none"]
matrix = pytest.mark.parametrize("kind,mode", [(k, m) for k in KINDS for m in MODES])


@matrix
def test_corruption(kind, mode):
    """A field changed after sealing: hmac and crc32 detect it; none cannot (withdrawn) and the claim is taken."""
    ch = Channel(kind, mode)
    now = ch.first() + 10 * MS
    corrupted = claim(kind, mode, 2, now)
    corrupted["body"] = body(kind, 1)
    expected = {"hmac": "HMAC_MISMATCH", "crc32": "CRC_MISMATCH", "none": "ACCEPTED"}[mode]
    assert ch.submit(corrupted, now)[0] == expected


@matrix
def test_masquerade(kind, mode):
    """A forger without the key: hmac detects it; crc32 and none do not (the forger recomputes the CRC). A sender
    that is not a configured source at all is refused in every mode."""
    ch = Channel(kind, mode)
    now = ch.first() + 10 * MS
    forged = claim(kind, mode, 2, now, variant=1, key=FORGER_KEY)
    assert ch.submit(forged, now)[0] == ("HMAC_MISMATCH" if mode == "hmac" else "ACCEPTED")
    stranger = dict(claim(kind, mode, 3, now + 1), source="intruder")
    assert ch.submit(wire.seal(stranger, mode, KEY if mode == "hmac" else None), now + 1)[0] == "UNKNOWN_SOURCE"


@matrix
def test_repetition(kind, mode):
    ch = Channel(kind, mode)
    now = ch.first() + 10 * MS
    assert ch.submit(claim(kind, mode, 2, now), now)[0] == "ACCEPTED"
    assert ch.submit(claim(kind, mode, 2, now), now + 1)[0] == "SEQ_REPEATED"
    assert ch.submit(claim(kind, mode, 2, now + 1, variant=1), now + 2)[0] == "SEQ_REPEATED"   # resealed, new content


@matrix
def test_deletion_is_counted(kind, mode):
    ch = Channel(kind, mode)
    now = ch.first() + 10 * MS
    assert ch.submit(claim(kind, mode, 5, now), now) == ("ACCEPTED", 3)


@matrix
def test_insertion(kind, mode):
    ch = Channel(kind, mode)
    now = ch.first() + 10 * MS
    assert ch.submit(claim(kind, mode, 4, now), now)[0] == "ACCEPTED"
    assert ch.submit(claim(kind, mode, 3, now + 1), now + 2)[0] == "SEQ_OUT_OF_ORDER"


@matrix
def test_resequencing(kind, mode):
    """A newer seq with an older or equal sampling time, in the same epoch and under a new one (TIME_BACKWARDS)."""
    ch = Channel(kind, mode)
    now = ch.first() + 10 * MS
    assert ch.submit(claim(kind, mode, 2, now), now)[0] == "ACCEPTED"
    assert ch.submit(claim(kind, mode, 3, now - 1), now + 1)[0] == "TIME_BACKWARDS"
    assert ch.submit(claim(kind, mode, 3, now), now + 1)[0] == "TIME_BACKWARDS"
    assert ch.submit(claim(kind, mode, 1, now, epoch=1), now + 1)[0] == "TIME_BACKWARDS"
    assert ch.submit(claim(kind, mode, 3, now + 1), now + 2)[0] == "ACCEPTED"


@matrix
def test_delay(kind, mode):
    """Stale on arrival (TTL 200 ms in this cell), and one nanosecond younger is accepted."""
    ch = Channel(kind, mode)
    now = ch.first() + 1000 * MS
    ttl = ch.cfg.source(SOURCES[kind]).ttl_ns or ch.cfg.timing.ttl_ns
    assert ch.submit(claim(kind, mode, 2, now - ttl), now)[0] == "DELAYED"
    assert ch.submit(claim(kind, mode, 2, now - ttl + 1), now)[0] == "ACCEPTED"


def test_check_config_still_refuses_the_weak_modes_the_matrix_uses():
    """The matrix replaces modes after loading; loading them is refused for a people-count source (F2)."""
    from kernel.config import ConfigError
    with pytest.raises(ConfigError):
        CellConfig.from_toml(blockade_text() + EXTRA.replace(
            f'id = "gate9"\nrole = "gate"\nintegrity = "hmac"\nkey_hex = "{KEY.hex()}"',
            'id = "gate9"\nrole = "gate"\nintegrity = "crc32"'))
