"""Random traces against DESIGN §3's invariants (hypothesis; C1, C2, E1, S2, M1, D1).

A trace is a story on a fake clock in DESIGN §7's cell (hold shortened to 300 ms so that short traces visit every
state): time advances by random steps, the camera sometimes reports a scene (clear, a person in the warning zone, a
person in the danger zone, or a blind frame), late or early, now and then corrupted in transit; the operator
sometimes presses or releases the reset button; the host decides. The oracles below are DESIGN's sentences, checked
against what the test itself saw (which claims the arbiter accepted and when), not against the kernel's internals.
"""
from __future__ import annotations

import copy
from dataclasses import dataclass

from hypothesis import HealthCheck, find, given, settings
from hypothesis import strategies as st

from kernel import Arbiter, CellConfig, Severity
from kernel import wire
from models.grid import format_mask
from tests.kernel.cells import MS, design7_text, person_at

CFG = CellConfig.from_toml(design7_text().replace("hold_ms = 1000", "hold_ms = 300"))
TTL, LOSS, HOLD = CFG.timing.ttl_ns, CFG.timing.loss_timeout_ns, CFG.timing.hold_ns
SCENES = ([], [person_at(4.0)], [person_at(3.0)], "blind")
CORRUPTIONS = ("seq", "t_ns", "x", "coverage", "crc32", "class")

SETTINGS = settings(max_examples=120, deadline=None, suppress_health_check=[HealthCheck.too_slow])


@dataclass(frozen=True)
class Step:
    dt_ms: int                 # how far the clock advances first
    scene: int | None          # the camera reports this scene (None: it stays silent)
    latency_ms: int            # sampled this long before delivery (negative: stamped ahead)
    corrupt: str | None        # flipped in transit after sealing
    button: bool | None        # the reset button's level, if reported
    decide: bool


def _run(n: int, scene: int, dt: int, latency: int) -> list[Step]:
    """n host cycles, the camera reporting the scene each cycle."""
    return [Step(dt, scene, latency, None, None, True) for _ in range(n)]


_segments = [
    st.builds(_run, st.integers(1, 15), st.sampled_from([0, 0, 0, 1, 2, 3]), st.integers(10, 50),
              st.integers(-10, 40)),
    st.builds(lambda dt, decide: [Step(dt, None, 0, None, None, decide)], st.integers(1, 1300), st.booleans()),
    st.builds(lambda dt, how, scene: [Step(dt, scene, 0, how, None, True)], st.integers(0, 50),
              st.sampled_from(CORRUPTIONS), st.sampled_from([0, 1, 2, 3])),
    st.builds(lambda dt, lat, scene: [Step(dt, scene, lat, None, None, True)], st.integers(0, 50),
              st.integers(150, 300), st.sampled_from([0, 1, 2])),
    st.builds(lambda dt, scene: [Step(dt, scene, 0, None, None, False)], st.integers(0, 50),
              st.sampled_from([0, 1, 2])),
]
_buttons = [
    st.builds(lambda dt, level, decide: [Step(dt, 0, 0, None, level, decide)], st.integers(0, 50), st.booleans(),
              st.booleans()),
    st.builds(lambda dt: [Step(dt, 0, 0, None, True, True), Step(dt, 0, 0, None, False, True)], st.integers(0, 50)),
    # the operator's usual act: the camera confirms a clear cell, a press, a release, the cell keeps running
    st.builds(lambda n, dt, m, scene: _run(2, 0, dt, 0) + [Step(dt, 0, 0, None, True, True),
                                                           Step(dt, 0, 0, None, False, True)]
              + _run(n, 0, dt, 0) + _run(m, scene, dt, 0),
              st.integers(3, 15), st.integers(30, 50), st.integers(0, 4), st.sampled_from([1, 1, 2, 3])),
]


def _flatten(segments: list[list[Step]]) -> list[Step]:
    return [step for segment in segments for step in segment]


traces = st.lists(st.one_of(*_segments, *_buttons, *_buttons), min_size=1, max_size=14).map(_flatten)
traces_without_reset = st.lists(st.one_of(*_segments), min_size=1, max_size=14).map(_flatten)


def claims_of(trace: list[Step]) -> list[dict | None]:
    """The camera's claims, one per step that reports (seq numbers are consumed by corrupted ones too)."""
    out, seq, now = [], 0, 0
    for s in trace:
        now += s.dt_ms * MS
        if s.scene is None:
            out.append(None)
            continue
        seq += 1
        scene = SCENES[s.scene]
        coverage = 0 if scene == "blind" else CFG.grid.full_mask
        objects = [] if scene == "blind" else copy.deepcopy(scene)
        t = max(0, now - s.latency_ms * MS)
        claim = wire.seal(wire.objects_claim("cam1", 0, seq, t, format_mask(coverage), objects), "crc32")
        if s.corrupt:
            claim = corrupted(claim, s.corrupt)
        out.append(claim)
    return out


def corrupted(claim: dict, how: str) -> dict:
    c = copy.deepcopy(claim)
    objects = c["body"]["objects"]
    if how == "seq":
        c["seq"] = str(int(c["seq"]) + 1)        # 64-bit values travel as decimal strings
    elif how == "t_ns":
        c["t_ns"] = str(int(c["t_ns"]) + 1)
    elif how == "x" and objects:
        objects[0]["footprint"][0][0] -= 2.0
    elif how == "class" and objects:
        objects[0]["class"] = "vehicle"
    elif how == "crc32":
        c["crc32"] = format((int(c["crc32"], 16) ^ 1), "08x")
    else:
        c["body"]["coverage"] = "0" if c["body"]["coverage"] != "0" else "1"
    return c


@dataclass
class Observed:
    """What happened, as the test saw it."""

    now: int
    decision: object | None = None
    accepted_t_eff: int | None = None     # t_eff of a claim accepted at this step
    submitted: bool = False
    button: bool | None = None


def play(trace: list[Step], claims: list[dict | None], drop_corrupted: bool = False) -> list[Observed]:
    arb = Arbiter(CFG)
    now, log = 0, []
    for s, claim in zip(trace, claims):
        now += s.dt_ms * MS
        o = Observed(now)
        if claim is not None and not (drop_corrupted and s.corrupt):
            verdict = arb.submit(copy.deepcopy(claim), now)
            o.submitted = True
            if verdict.accepted:
                o.accepted_t_eff = min(int(claim["t_ns"]), now)
        if s.button is not None:
            arb.set_reset_input(s.button, now)
            o.button = s.button
        if s.decide:
            o.decision = arb.decide(now)
        log.append(o)
    return log


def decisions(log: list[Observed]) -> list:
    return [o.decision for o in log if o.decision is not None]


# --- C1: a corrupted claim is a dropped claim ----------------------------------------------------------------------
@SETTINGS
@given(traces)
def test_a_corrupted_claim_gives_exactly_the_decisions_of_a_dropped_one(trace):
    claims = claims_of(trace)
    with_corruption = play(trace, claims)
    dropped = play(trace, claims, drop_corrupted=True)
    assert [d.canonical() for d in decisions(with_corruption)] == [d.canonical() for d in decisions(dropped)]
    for s, o in zip(trace, with_corruption):
        if s.corrupt:
            assert o.accepted_t_eff is None, "a corrupted claim was believed"


# --- D1: same inputs, same decisions ------------------------------------------------------------------------------
@SETTINGS
@given(traces)
def test_the_same_trace_gives_the_same_decisions(trace):
    claims = claims_of(trace)
    assert [d.canonical() for d in decisions(play(trace, claims))] == \
        [d.canonical() for d in decisions(play(trace, claims))]


# --- C2, E1: staleness and loss ------------------------------------------------------------------------------------
def ages(log: list[Observed]):
    """(observation, age of the newest accepted claim at its now, or None if none was ever accepted)."""
    newest = None
    for o in log:
        if o.accepted_t_eff is not None:
            newest = o.accepted_t_eff
        yield o, (None if newest is None else o.now - newest)


@SETTINGS
@given(traces)
def test_no_fresh_claim_means_at_least_stop_and_silence_for_loss_timeout_means_interlock(trace):
    for o, age in ages(play(trace, claims_of(trace))):
        d = o.decision
        if d is None:
            continue
        if age is None or age >= TTL:
            assert d.state >= Severity.STOP and not d.energy, (o.now, age, d)
        if age is None or age >= LOSS:
            assert d.state == Severity.INTERLOCK, (o.now, age, d)


@SETTINGS
@given(traces)
def test_energy_only_in_safe_or_warn_and_only_with_the_required_source_fresh(trace):
    for o, age in ages(play(trace, claims_of(trace))):
        d = o.decision
        if d is None:
            continue
        assert d.energy == (d.state in (Severity.SAFE, Severity.WARN))
        assert d.speed == {Severity.SAFE: CFG.safe_speed, Severity.WARN: CFG.warn_speed}.get(d.state, 0.0)
        if d.energy:
            assert age is not None and age < TTL, (o.now, age, d)
        assert d.valid_until == d.now + CFG.timing.max_cycle_ns


# --- time alone never relaxes a decision ---------------------------------------------------------------------------
@SETTINGS
@given(traces)
def test_advancing_time_without_new_claims_never_relaxes_the_decision(trace):
    previous, changed = None, False
    for o in play(trace, claims_of(trace)):
        if o.accepted_t_eff is not None or o.button is not None:
            changed = True
        if o.decision is None:
            continue
        if previous is not None and not changed:
            assert o.decision.state >= previous.state, (o.now, previous, o.decision)
        previous, changed = o.decision, False


# --- S1, S2: INTERLOCK is left only by a reset edge, into STOP; a reset never grants energy ------------------------
@SETTINGS
@given(traces_without_reset)
def test_without_a_reset_edge_the_arbiter_never_leaves_interlock(trace):
    for d in decisions(play(trace, claims_of(trace))):
        assert d.state == Severity.INTERLOCK and not d.energy


@SETTINGS
@given(traces)
def test_interlock_is_left_only_into_stop_after_a_press_and_energy_waits_for_the_hold(trace):
    log = play(trace, claims_of(trace))
    level, edge_since_decide, state, released_at = False, False, Severity.INTERLOCK, None
    for o in log:
        if o.button is not None:
            if o.button and not level:
                edge_since_decide = True
            level = o.button
        d = o.decision
        if d is None:
            continue
        if state == Severity.INTERLOCK and d.state != Severity.INTERLOCK:
            assert d.state == Severity.STOP and edge_since_decide, (o.now, d)
            released_at = o.now
        if released_at is not None and d.energy:
            assert o.now - released_at >= HOLD, (o.now, released_at, d)
        if d.state == Severity.INTERLOCK:
            released_at = None
        state, edge_since_decide = d.state, False


# --- non-vacuity: the traces do reach the premises of the properties above ----------------------------------------
COVER = settings(max_examples=150, deadline=None, database=None, derandomize=True,
                 suppress_health_check=list(HealthCheck))


def test_random_traces_reach_the_premises_of_every_property():
    seen: set = set()

    @COVER
    @given(traces)
    def explore(trace):
        log = play(trace, claims_of(trace))
        for s, o in zip(trace, log):
            if o.decision is None:
                continue
            seen.add(o.decision.state)
            if s.corrupt and o.decision.energy:
                seen.add("corrupted while running")
        for previous, current in zip(decisions(log), decisions(log)[1:]):
            if previous.state == Severity.INTERLOCK and current.state == Severity.STOP:
                seen.add("reset accepted")
            if previous.energy and not current.energy:
                seen.add("energy dropped")

    explore()
    assert seen >= set(Severity) | {"corrupted while running", "reset accepted", "energy dropped"}, seen


def test_traces_without_reset_still_see_clear_fresh_evidence():
    demands: set = set()

    @COVER
    @given(traces_without_reset)
    def explore(trace):
        demands.update(d.demand for d in decisions(play(trace, claims_of(trace))))

    explore()
    assert Severity.SAFE in demands and Severity.STOP in demands
