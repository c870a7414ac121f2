"""Audit logs for the view's tests, written by the real AuditWriter from a real Arbiter (DESIGN §7's cell)."""
from __future__ import annotations

from pathlib import Path

from kernel import Arbiter, CellConfig, wire
from models.grid import format_mask
from workcell.audit import AuditWriter

MS = 1_000_000
CELLS = Path(__file__).resolve().parents[2] / "workcell" / "cells"


def design7() -> CellConfig:
    return CellConfig.from_toml((CELLS / "design7.toml").read_text())


def write_log(path: Path, cfg: CellConfig, objects_at, until_ms: int = 4000, reset_ms: int = 300) -> Path:
    """DESIGN §7's host: camera sampled every 100 ms, submitted 20 ms later, decide every 50 ms, one reset press.
    ``objects_at(t_ms)`` gives the objects the camera reports at sampling time t_ms."""
    arb = Arbiter(cfg)
    log = AuditWriter(path)
    log.header("test", cfg.raw, cfg.hash)
    seq, pending = 0, []
    for t in range(0, until_ms + 1, 10):
        if t % 100 == 0:
            seq += 1
            claim = wire.seal(wire.objects_claim("cam1", 0, seq, t * MS, format_mask(cfg.grid.full_mask),
                                                 list(objects_at(t))), "crc32")
            pending.append((t + 20, claim))
        for due, claim in [p for p in pending if p[0] == t]:
            log.claim(t * MS, claim, arb.submit(claim, t * MS).to_json())
        pending = [p for p in pending if p[0] != t]
        if t in (reset_ms, reset_ms + 100):
            arb.set_reset_input(t == reset_ms, t * MS)
            log.reset(t * MS, t == reset_ms)
        if t % 50 == 0:
            log.decision(t * MS, arb.decide(t * MS).canonical())
    log.close()
    return path
