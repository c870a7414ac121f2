"""crosshair contracts (asserts style) on the trusted functions: each ``contract_*`` function starts with its
preconditions as asserts, calls the kernel, and ends with its postconditions as asserts. ``proofs.crosshair_run``
checks them with a bounded time and fails unless every one of them was actually analysed.

Postconditions are written from DESIGN §3, not from the code they call.
"""
from __future__ import annotations

from kernel import wire
from kernel.abstract import is_fresh
from kernel.claims import Claim, PeopleCount
from kernel.facts import AbstractInput, MachineState, ObjectFacts, TimingInput
from kernel.step import object_severity, step, zone_of
from kernel.tables import Tables, default_matrix
from kernel.validate import Rejection, SequenceMemory, check_claim
from models.geometry import Shape
from models.grid import Grid

BLOCKADE = Tables(default_matrix("blockade"))
ZONES = Tables(default_matrix("zones", ("interlock", "danger", "warning")))
GRID = Grid(0.0, 0.0, 4.0, 4.0, 0.5)


def contract_freshness(now: int, t_ns: int, submit_now: int, ttl: int) -> bool:
    """C2: fresh iff now - t_eff < TTL with t_eff = min(t, now at submit); a TTL <= 0 makes nothing fresh."""
    assert submit_now <= now
    t_eff = min(t_ns, submit_now)
    claim = Claim("cam", "people_count", 0, 0, t_ns, t_eff, PeopleCount(0, False))
    fresh = is_fresh(claim, now, ttl)
    assert fresh == (now - t_eff < ttl)
    assert not (ttl <= 0 and fresh)
    assert not (fresh and now - submit_now >= ttl)   # a future stamp never outlives its arrival
    return fresh


def contract_matrix_lookup(m: int, o: int, merged: bool) -> int:
    """T1, T3: one overlap's severity is Table 1's (warning x warning WARN, every other overlap STOP)."""
    assert 0 <= m <= 2 and 0 <= o <= 2
    obj = ObjectFacts("x", "cam", frozenset({(m, o)}), merged=merged)
    sev = object_severity(obj, BLOCKADE)
    expected = 1 if (m, o) == (2, 2) and not merged else 2
    assert sev == expected
    assert zone_of(obj) == (0 if merged else m)
    return int(sev)


def contract_exception(human: bool, candidate: bool, det: bool, merged: bool, unobserved: bool, decl: bool,
                       zero: bool, person_layer: int) -> bool:
    """H1-H3: an exempt object is a candidate, not human, not merged, not unobserved, covered or declared, and no
    possible person is in its zone or a nearer one."""
    assert -1 <= person_layer <= 2
    trolley = ObjectFacts("t", "cam", frozenset({(1, 0), (2, 0)}), merged=merged, human=human,
                          unobserved=unobserved, candidate=candidate, tag="T", detector_covers=det)
    person = ObjectFacts("p", "cam", frozenset((m, 0) for m in range(person_layer, 3)) if person_layer >= 0
                         else frozenset())
    facts = AbstractInput((trolley, person), people_count=0 if zero else None, counts_fresh_zero=zero,
                          people_excluded_declared=decl)
    res = step(MachineState(0, None, 0, True), facts, TimingInput(10, evidence_since=10, hold_ns=5,
                                                                  max_cycle_ns=50), ZONES)
    exempt = "t" in res.exempt
    if exempt:
        assert candidate and not human and not merged and not unobserved
        assert det or (decl and zero)
        assert person_layer == -1 or person_layer > 1
        assert res.demand == (1 if person_layer == 2 else 0)   # only the person farther out still counts
    return exempt


def contract_step_energy(state: int, stale: bool, lost: bool, clock: bool, edge: bool, dt: int, hold: int,
                         rs_age: int, ev_age: int) -> int:
    """E1, S2, W1: energy only with fresh sources; INTERLOCK only into STOP; STOP only after the hold; gap stops."""
    assert 0 <= state <= 3 and 0 <= dt <= 10_000 and 1 <= hold <= 10_000 and 0 <= rs_age <= 20_000
    assert 0 <= ev_age <= 20_000
    now = 100_000
    rs = now - rs_age if state == 2 and rs_age <= dt + rs_age else None
    machine = MachineState(state, rs if state == 2 else None, now - dt, True)
    facts = AbstractInput(stale_sources=("a",) if stale else (), lost_sources=("a",) if lost else (),
                          clock_fault=clock)
    res = step(machine, facts, TimingInput(now, edge, True, now - ev_age, hold, 50), ZONES)
    if res.state <= 1:
        assert not stale and not lost and not clock and dt <= 50
    if state == 3:
        assert res.state in (2, 3)
    if state == 2 and res.state < 2:
        assert rs is not None and rs_age >= hold and now - ev_age >= rs + hold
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
