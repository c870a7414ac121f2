"""Shared scenario helpers for the kernel tests: the DESIGN §7 cell and a fake camera advancing a fake clock."""
from __future__ import annotations

import re
from pathlib import Path

from kernel import Arbiter, CellConfig
from kernel import wire
from models.grid import format_mask

MS = 1_000_000
CELLS = Path(__file__).resolve().parents[2] / "workcell" / "cells"
KEY = "00112233445566778899aabbccddeeff"


# DESIGN §7 runs with [restart] mode = "automatic"; its manual variant is asked for explicitly (S3). The cell has no
# mask, no self band and no exceptions, so check-config accepts automatic restart without a reason (nothing is
# withdrawn); a test that adds a hiding place must also add the reason it needs.
AUTOMATIC_RESTART = """
[restart]
mode = "automatic"
"""


def design7_text(restart: str = "automatic") -> str:
    """The bundled DESIGN §7 cell in the given restart mode (S3): its own [restart] table, if any, is replaced."""
    text = re.sub(r"(?ms)^\[restart\]\n.*?(?=^\[|\Z)", "", (CELLS / "design7.toml").read_text())
    return text + (AUTOMATIC_RESTART if restart == "automatic" else '\n[restart]\nmode = "manual"\n')


def design7(restart: str = "automatic") -> CellConfig:
    return CellConfig.from_toml(design7_text(restart))


def sealed_cam1_claim(**envelope) -> dict:
    """DESIGN §7's camera claim (cam1, epoch 0, seq 1, t 0, no coverage, no objects) with ``envelope``'s fields set
    as given, then sealed with crc32: a claim that only the changed fields can get refused. An int ``seq`` or
    ``t_ns`` is written in its wire form, a decimal string; any other value is set as given."""
    claim = wire.objects_claim("cam1", 0, 1, 0, "0", [])
    for key in ("seq", "t_ns"):
        if type(envelope.get(key)) is int:
            envelope[key] = str(envelope[key])
    claim.update(envelope)
    return wire.seal(claim, "crc32")


def person_at(distance_m: float, ident: str = "p1", width: float = 0.4, y: float = 0.0, cls: str = "human",
              human_evidence: bool = False):
    """A person whose nearest point is ``distance_m`` from the robot along +x."""
    d = distance_m
    return wire.object_entry(ident, [[d, y - width / 2], [d + width, y - width / 2], [d + width, y + width / 2],
                                     [d, y + width / 2]], cls, human_evidence=human_evidence)


class FakeCamera:
    """An objects source: numbered claims sealed with the source's integrity mode."""

    def __init__(self, source: str = "cam1", mode: str = "crc32", key: bytes | None = None, coverage: int | None = None,
                 cfg: CellConfig | None = None):
        self.source, self.mode, self.key, self.seq, self.epoch = source, mode, key, 0, 0
        self.coverage = coverage if coverage is not None else (cfg.grid.full_mask if cfg else 0)

    def claim(self, t_ns: int, objects=(), coverage: int | None = None) -> dict:
        self.seq += 1
        cov = format_mask(self.coverage if coverage is None else coverage)
        return wire.seal(wire.objects_claim(self.source, self.epoch, self.seq, t_ns, cov, list(objects)), self.mode,
                         self.key)


def started_arbiter(cfg: CellConfig, camera: FakeCamera, now: int = 0):
    """An arbiter taken through start-up and reset with a clear camera: SAFE at the returned now."""
    arb = Arbiter(cfg)
    t = now
    arb.submit(camera.claim(t), t)
    arb.decide(t)
    arb.set_reset_input(True, t + 50 * MS)
    arb.decide(t + 50 * MS)
    arb.set_reset_input(False, t + 100 * MS)
    hold = cfg.timing.hold_ns
    t_end = t + 50 * MS + hold + 100 * MS
    tick = t + 100 * MS
    while tick <= t_end:
        arb.submit(camera.claim(tick), tick)
        arb.decide(tick)
        tick += 50 * MS
    return arb, tick
