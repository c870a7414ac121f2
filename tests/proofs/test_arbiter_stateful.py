"""Stateful random traces against the Arbiter (hypothesis RuleBasedStateMachine), invariants after every step.

Fake clock: integer nanoseconds. Claims come from kernel.wire builders on the DESIGN §7 cell. A twin arbiter gets
only the claims the first one accepted (C1: a rejected claim has exactly the effect of a lost one); both must
decide byte-identically.
"""
from __future__ import annotations

from hypothesis import HealthCheck, settings
from hypothesis import strategies as st
from hypothesis.stateful import RuleBasedStateMachine, initialize, invariant, precondition, rule

from kernel import Arbiter, Severity, wire
from proofs.traces import MS, camera_claim, design7_config

CFG = design7_config()
TTL, HOLD, CYCLE = CFG.timing.ttl_ns, CFG.timing.hold_ns, CFG.timing.max_cycle_ns
SEEN: dict = {}   # states decided over the run (the test below checks that the traces reach all four)
DTS = [0, 1, 10 * MS, CYCLE, CYCLE + 1, 100 * MS, 250 * MS, HOLD]


class ArbiterMachine(RuleBasedStateMachine):
    @initialize()
    def start(self):
        self.arb, self.twin = Arbiter(CFG), Arbiter(CFG)
        self.now = 1_000 * MS
        self.max_now = self.now
        self.seq = 0
        self.level = False
        self.edge = False
        self.newest_t_eff = None        # t_eff of the newest accepted camera claim
        self.prev = None                # previous decision
        self.run_start = None           # monitor: first decide of the current run of clear, gap-free decides
        self.reset_ever = False
        self.decisions = 0
        self.called = None              # the largest now any call has passed to the arbiter

    # --- inputs --------------------------------------------------------------------------------------------------
    @rule(dt=st.sampled_from(DTS))
    def advance(self, dt):
        self.now = max(self.now, self.max_now) + dt
        self.max_now = self.now

    @rule(lag=st.sampled_from([0, 20 * MS, 150 * MS, 300 * MS]), person=st.sampled_from([None, None, 2.0, 4.0, 5.5]),
          corrupt=st.sampled_from([None, None, None, "crc", "repeat", "future", "unknown", "garbage"]))
    def claim(self, lag, person, corrupt):
        t = self.now - lag
        if corrupt == "repeat" and self.seq > 0:
            raw = camera_claim(CFG, self.seq, t, person)
        elif corrupt == "future":
            raw = camera_claim(CFG, self.seq + 1, self.now + 10 * CFG.timing.skew_ns, person)
        elif corrupt == "unknown":
            raw = wire.seal(wire.objects_claim("cam9", 0, self.seq + 1, t, "0", []), "crc32")
        elif corrupt == "garbage":
            raw = {"schema": "safeconfirm.claim", "version": 1, "kind": "objects", "body": [float("nan")]}
        else:
            raw = camera_claim(CFG, self.seq + 1, t, person)
            if corrupt == "crc":
                raw["crc32"] = "00000000" if raw["crc32"] != "00000000" else "00000001"
        verdict = self.arb.submit(raw, self.now)
        self.called = self.now
        if verdict.accepted:
            self.seq = int(raw["seq"])                     # 64-bit values travel as decimal strings
            self.twin.submit(raw, self.now)
            self.newest_t_eff = min(int(raw["t_ns"]), self.now)
            self.newest_t = int(raw["t_ns"])
        else:
            # C3: a sampling time not after the newest accepted one is refused (resequencing), as is a stale one
            not_newer = "t_ns" in raw and int(raw["t_ns"]) <= getattr(self, "newest_t", -(2**63))
            assert corrupt is not None or not_newer or lag >= TTL, verdict
            self.twin.set_reset_input(self.level, self.now)   # the same clock touch, nothing else

    @rule(pressed=st.booleans())
    def reset(self, pressed):
        if pressed and not self.level:
            self.edge = True
        self.level = pressed
        self.arb.set_reset_input(pressed, self.now)
        self.twin.set_reset_input(pressed, self.now)
        self.called = self.now

    @rule(cycles=st.integers(1, 30), person=st.sampled_from([None, None, 4.0]))
    def steady(self, cycles, person):
        """A well-behaved stretch: on time, a fresh claim every cycle (so that the restart rule can complete)."""
        for _ in range(cycles):
            self.advance(CYCLE)
            self.claim(0, person, None)
            self.decide()

    @precondition(lambda self: self.decisions > 0)
    @rule(back=st.sampled_from([1, CYCLE]))
    def clock_backwards(self, back):
        d = self.arb.decide(self.called - back)
        self.twin.decide(self.called - back)
        assert d.state == Severity.INTERLOCK and not d.energy                  # M1
        self.prev, self.run_start, self.edge = d, None, False
        self.decisions += 1

    # --- the decision and its invariants ------------------------------------------------------------------------
    @rule()
    def decide(self):
        now = self.now
        d = self.arb.decide(now)
        self.called = now
        t = self.twin.decide(now)
        assert d.canonical() == t.canonical()                                   # C1
        assert d.reasons                                                         # A1
        assert d.valid_until == now + CYCLE                                      # W1
        assert d.energy == (d.state <= Severity.WARN)                            # E1
        assert d.speed == {Severity.SAFE: CFG.safe_speed, Severity.WARN: CFG.warn_speed}.get(d.state, 0.0)
        fresh = self.newest_t_eff is not None and now - self.newest_t_eff < TTL
        gap = self.prev is not None and now - self.prev.now > CYCLE
        if gap:
            assert d.state >= Severity.STOP                                     # W1
        if d.energy:
            assert fresh                                                         # E1, C2
            assert self.reset_ever or self.edge                                 # S1: the first reset is an act
        if self.newest_t_eff is None or now - self.newest_t_eff >= CFG.timing.loss_timeout_ns:
            assert d.state == Severity.INTERLOCK                                 # C2
        clear = d.demand < Severity.STOP and not gap
        self.run_start = (self.run_start if self.run_start is not None else now) if clear else None
        prev_state = self.prev.state if self.prev is not None else Severity.INTERLOCK
        if prev_state == Severity.INTERLOCK and d.state != Severity.INTERLOCK:
            assert d.state == Severity.STOP and self.edge and fresh             # S2
            assert d.demand <= Severity.WARN
            self.reset_ever = True
        if prev_state == Severity.STOP and d.state < Severity.STOP:
            assert self.run_start is not None and now - self.run_start >= HOLD  # S2: the restart rule
            assert self.newest_t_eff >= self.run_start + HOLD
        self.prev, self.edge = d, False
        self.decisions += 1
        SEEN[d.state] = SEEN.get(d.state, 0) + 1

    @invariant()
    def counters_agree(self):
        if self.decisions:
            assert self.arb._counter == self.twin._counter == self.decisions


ArbiterMachine.TestCase.settings = settings(max_examples=60, stateful_step_count=60, deadline=None,
                                            suppress_health_check=[HealthCheck.too_slow])
TestArbiter = ArbiterMachine.TestCase


def test_invariant_checks_reach_every_state():
    """Non-vacuity: the rules and their invariant checks do drive the arbiter through all four states."""
    SEEN.clear()
    m = ArbiterMachine()
    m.start()
    m.decide()                         # INTERLOCK (start-up)
    m.steady(3, None)
    m.reset(True)
    m.steady(30, None)                 # reset accepted -> STOP, hold, then SAFE
    m.steady(5, 4.0)                   # a person in the warning zone -> WARN
    m.claim(0, 2.0, None)
    m.decide()                         # a person in the danger zone -> STOP
    assert set(SEEN) == set(Severity), SEEN


def test_design7_timeline_via_traces():
    """The scripted D1 trace is the DESIGN §7 timeline."""
    from proofs.traces import run, worked_timeline
    got = {d.now // MS: d for kind, d in run(worked_timeline()) if kind == "decision"}
    expect = {0: "INTERLOCK", 50: "INTERLOCK", 300: "STOP", 400: "STOP", 1300: "STOP", 1350: "SAFE",
              2050: "WARN", 2550: "STOP", 2900: "STOP", 3050: "STOP", 4150: "SAFE", 5050: "SAFE", 5100: "STOP",
              5900: "INTERLOCK"}
    assert {k: got[k].state.name for k in expect} == expect
