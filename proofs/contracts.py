"""crosshair contracts (asserts style) on the trusted functions: each ``contract_*`` function starts with its
preconditions as asserts, calls the kernel, and ends with its postconditions as asserts. ``proofs.crosshair_run``
checks them with a bounded time and fails unless every one of them was actually analysed.

Postconditions are written from DESIGN §3, not from the code they call.
"""
from __future__ import annotations

from kernel import wire
from kernel.facts import (AbstractInput, ExceptionLimit, Limits, MachineState, ObjectFacts, SourceFacts, SourceLimit,
                          TimingInput)
from kernel.step import source_health, step
from kernel.tables import Tables, default_matrix
from kernel.validate import Rejection, SequenceMemory, check_claim
from models.geometry import Shape
from models.grid import Grid

BLOCKADE = Tables(default_matrix("blockade"))
ZONES = Tables(default_matrix("zones", ("interlock", "danger", "warning")))
GRID = Grid(0.0, 0.0, 4.0, 4.0, 0.5)
CAM = (SourceFacts("cam", "depth", True, 0),)


def contract_freshness(age: int, heard: bool, ttl: int, loss: int) -> int:
    """C2, on the kernel's judgement: a required source is fresh iff heard and now - t_eff < its TTL; lost iff
    never heard or silent for its loss timeout; stale otherwise. A TTL of 0 or less makes nothing fresh."""
    # age = now - t_eff >= 0: t_eff <= the submit's now <= the decide's now, since a now that goes backwards is a
    # clock fault (M1), which demands INTERLOCK whatever the freshness reads
    assert 0 <= age <= 10_000 and -5 <= ttl <= 5_000 and ttl < loss <= 10_000
    facts = AbstractInput((), (SourceFacts("cam", "depth", True, age if heard else None),))
    health = source_health(facts, TimingInput(20_000), Limits((SourceLimit("cam", ttl, loss),)))
    fresh = heard and age < ttl
    lost = not heard or age >= loss
    assert ("cam" in health.fresh) == fresh
    assert ("cam" in health.lost) == lost
    assert ("cam" in health.stale) == (not fresh and not lost)
    assert not (ttl <= 0 and "cam" in health.fresh)
    return int(fresh) + 2 * int(lost)


def contract_matrix_lookup(m: int, o: int, merged: bool) -> int:
    """T1, T3: one overlap's severity is Table 1's (warning x warning WARN, every other overlap STOP); a detection
    reaching beyond the self band is object-area overlap."""
    assert 0 <= m <= 2 and 0 <= o <= 2
    obj = ObjectFacts("x", "cam", frozenset({(m, o)}), own_gap_m=0.0 if merged else None,
                      own_excess_m=0.5 if merged else 0.0)
    res = step(MachineState(0, None, 0, True), AbstractInput((obj,), CAM), TimingInput(10, hold_ns=5, max_cycle_ns=50),
               BLOCKADE, Limits((SourceLimit("cam", 100, 200),), self_tolerance_m=0.1))
    expected = 1 if (m, o) == (2, 2) and not merged else 2
    assert res.demand == expected
    return int(res.demand)


def contract_self_band(gap_cm: int, excess_cm: int, human: bool) -> int:
    """T3, H4: within the self band (10 cm) and not beyond it, a detection without human evidence is the machine
    itself (no demand); one reaching beyond it, or with human evidence, is object-area overlap (STOP)."""
    assert 0 <= gap_cm <= excess_cm <= 100
    obj = ObjectFacts("x", "cam", frozenset(), human=human, own_gap_m=gap_cm / 100, own_excess_m=excess_cm / 100)
    res = step(MachineState(0, None, 0, True), AbstractInput((obj,), CAM), TimingInput(10, hold_ns=5, max_cycle_ns=50),
               BLOCKADE, Limits((SourceLimit("cam", 100, 200),), self_tolerance_m=0.1))
    if gap_cm <= 10 and (excess_cm > 10 or human):
        assert res.demand == 2
    if gap_cm <= 10 and excess_cm <= 10 and not human:
        assert res.demand == 0
    if human:
        assert gap_cm > 10 or res.demand == 2
    return int(res.demand)


def contract_exception(human: bool, candidate: bool, det: bool, merged: bool, unobserved: bool, decl: bool,
                       zero: bool, person_layer: int, beside: bool) -> bool:
    """H1-H3: an exempt object is a candidate, not human, not merged, not unobserved, covered or declared, and no
    possible person is in its zone or a nearer one, or alongside."""
    assert -1 <= person_layer <= 2
    trolley = ObjectFacts("t", "" if unobserved else "cam", frozenset({(1, 0), (2, 0)}), human=human,
                          unobserved=unobserved, own_gap_m=0.0 if merged else None,
                          own_excess_m=0.5 if merged else 0.0, tag="T" if candidate else "", tag_source="rtls",
                          envelope_m=0.5, needed_cells=1, covered_by=(("hog", 1),) if det else (),
                          distances=(("p", 0.5 if beside else 3.0),))
    person = ObjectFacts("p", "cam", frozenset((m, 0) for m in range(person_layer, 3)) if person_layer >= 0
                         else frozenset())
    sources = CAM + (SourceFacts("hog", "person_detector", False, 0), SourceFacts("rtls", "rtls", False, 0),
                     SourceFacts("gate", "gate", True, 0, 0 if zero else 1))
    limits = Limits(tuple(SourceLimit(i, 100, 200) for i in ("cam", "hog", "rtls", "gate")), 0.1, 1.0,
                    (ExceptionLimit("T", frozenset({1, 2}), 0.8, 1_000),))
    res = step(MachineState(0, None, 0, True), AbstractInput((trolley, person), sources, False, decl),
               TimingInput(10, hold_ns=5, max_cycle_ns=50), ZONES, limits)
    exempt = "t" in res.exempt
    if exempt:
        assert candidate and not human and not merged and not unobserved
        assert det or (decl and zero)
        assert person_layer == -1 or person_layer > 1
        assert not beside
    return exempt


def contract_step_energy(state: int, stale: bool, lost: bool, clock: bool, edge: bool, dt: int, hold: int,
                         rs_age: int, ev_age: int, manual: bool, recorded: bool) -> int:
    """E1, S2, S3, W1: energy only with fresh sources; INTERLOCK only into STOP; STOP only after the hold (and,
    manual, a reset edge at or after t_c); a gap stops."""
    assert 0 <= state <= 3 and 0 <= dt <= 10_000 and 1 <= hold <= 10_000 and 0 <= rs_age <= 20_000
    assert 0 <= ev_age <= 20_000
    now = 100_000
    rs = now - rs_age if state == 2 and rs_age <= dt + rs_age else None
    machine = MachineState(state, rs if state == 2 else None, now - dt, True, recorded and rs is not None)
    age = 50_000 if lost else (30_000 if stale else ev_age)
    facts = AbstractInput((), (SourceFacts("cam", "depth", True, age),), clock)
    tables = ZONES if manual else ZONES.with_restart_mode("automatic")
    res = step(machine, facts, TimingInput(now, edge, True, hold, 50), tables,
               Limits((SourceLimit("cam", 25_000, 40_000),)))
    if res.state <= 1:
        assert not stale and not lost and not clock and dt <= 50
    if state == 3:
        assert res.state in (2, 3)
    if state == 2 and res.state < 2:
        assert rs is not None and rs_age >= hold and now - ev_age >= rs + hold
        assert not manual or (recorded and rs is not None) or edge
    return res.state


def contract_grid_over_approximation(cx: float, cy: float, r: float, px: float, py: float) -> bool:
    """Geometry may over-approximate, never under-approximate: every point of a shape lies in a cell of its mask."""
    assert 0.0 <= cx <= 4.0 and 0.0 <= cy <= 4.0 and 0.0 < r <= 1.0
    assert 0.0 <= px < 4.0 and 0.0 <= py < 4.0
    assert (px - cx) ** 2 + (py - cy) ** 2 <= r * r
    mask = GRID.mask_of(Shape.circle(cx, cy, r))
    index = GRID.cell_index(px, py)
    assert index is not None and (mask >> index) & 1 == 1
    return True


def contract_claim_validation(seq: int, t_ms: int, now_ms: int) -> bool:
    """C1, C3: an accepted claim is never from the future beyond the skew, never repeats a sequence number, and is
    sampled after the source's newest accepted claim (DESIGN §3 "Claims": sampling times strictly increase)."""
    assert 0 <= seq <= 100 and 0 <= t_ms <= 10_000 and 0 <= now_ms <= 10_000
    cfg = _design7()
    raw = wire.seal(wire.objects_claim("cam1", 0, seq, t_ms * 1_000_000, _COVER[0], []), "crc32")
    memory = SequenceMemory(0, 50, 0)
    result = check_claim(raw, now_ms * 1_000_000, cfg, memory)
    accepted = not isinstance(result, Rejection)
    if accepted:
        assert seq > 50
        assert t_ms * 1_000_000 > memory.t_ns
        assert t_ms * 1_000_000 <= now_ms * 1_000_000 + cfg.timing.skew_ns
        assert result.t_eff <= now_ms * 1_000_000
    return accepted


_CFG: list = []
_COVER: list = []


def _design7():
    if not _CFG:
        from proofs.traces import design7_config, full_coverage  # the example cell, read once
        _CFG.append(design7_config())
        _COVER.append(full_coverage(_CFG[0]))
    return _CFG[0]


CONTRACTS = [name for name in dir() if name.startswith("contract_")]
