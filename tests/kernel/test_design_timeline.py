"""DESIGN §7's worked timeline, replayed exactly: the normative example of the kernel's semantics."""
from kernel import Arbiter, Severity
from tests.kernel.cells import MS, FakeCamera, design7, person_at

# now (ms) -> (expected state, a reason name that must be present, or None)
EXPECTED = {
    0: (Severity.INTERLOCK, "STARTUP"),
    50: (Severity.INTERLOCK, "STARTUP"),
    300: (Severity.STOP, "RESET_ACCEPTED"),
    400: (Severity.STOP, "HOLD_RUNNING"),
    1300: (Severity.STOP, "HOLD_RUNNING"),
    1350: (Severity.SAFE, None),
    2050: (Severity.WARN, "OVERLAP"),
    2550: (Severity.STOP, "OVERLAP"),
    2600: (Severity.STOP, None), 2700: (Severity.STOP, None), 2800: (Severity.STOP, None),
    2900: (Severity.STOP, None),
    3050: (Severity.STOP, "HOLD_RUNNING"),
    4050: (Severity.STOP, "HOLD_RUNNING"),   # now - t_c = hold, but the newest claim (4000) < t_c + hold
    4150: (Severity.SAFE, None),
    5050: (Severity.SAFE, None),
    5100: (Severity.STOP, "SOURCE_STALE"),
    5900: (Severity.INTERLOCK, "SOURCE_LOST"),
}


def scene_at(t_ms: int):
    """What the camera sees when it samples at t_ms."""
    if 2000 <= t_ms < 2500:
        return [person_at(4.0)]
    if 2500 <= t_ms < 3000:
        return [person_at(3.0)]
    return []


def run_timeline():
    cfg = design7()
    arb, cam = Arbiter(cfg), FakeCamera(cfg=cfg)
    decisions = {}
    pending = []           # (submit time, claim)
    for now_ms in range(0, 6001, 10):
        if now_ms % 100 == 0 and now_ms <= 4900:         # the camera samples every 100 ms until 4900
            pending.append((now_ms + 20, cam.claim(now_ms * MS, scene_at(now_ms))))
        for when, claim in [p for p in pending if p[0] == now_ms]:
            verdict = arb.submit(claim, now_ms * MS)
            assert verdict.accepted, verdict
        pending = [p for p in pending if p[0] > now_ms]
        if now_ms == 300:
            arb.set_reset_input(True, now_ms * MS)          # a reset at the same now takes effect before decide
        if now_ms == 400:
            arb.set_reset_input(False, now_ms * MS)
        if now_ms % 50 == 0:
            decisions[now_ms] = arb.decide(now_ms * MS)
    return cfg, decisions


def test_design_section_7_timeline():
    cfg, decisions = run_timeline()
    for now_ms, (state, reason) in EXPECTED.items():
        d = decisions[now_ms]
        assert d.state == state, (now_ms, d.state, d.reasons)
        if reason is not None:
            assert reason in d.reason_names(), (now_ms, d.reason_names())


def test_timeline_outputs():
    cfg, decisions = run_timeline()
    safe, warn, stop = decisions[1350], decisions[2050], decisions[2550]
    assert (safe.speed, safe.energy) == (1.0, True)
    assert (warn.speed, warn.energy) == (0.5, True)
    assert (stop.speed, stop.energy) == (0.0, False)
    assert all(d.valid_until == d.now + 50 * MS for d in decisions.values())
    assert all(d.config_hash == cfg.hash for d in decisions.values())
    counters = [d.counter for _, d in sorted(decisions.items())]
    assert counters == list(range(1, len(counters) + 1))


def test_every_decision_between_events_is_consistent():
    """Between the table's rows the state never grants energy while the hold or a person demands a stop."""
    _, decisions = run_timeline()
    for now_ms, d in decisions.items():
        if 300 <= now_ms < 1350 or 2550 <= now_ms < 4150 or now_ms >= 5100:
            assert not d.energy, (now_ms, d)
        if now_ms < 300:
            assert d.state == Severity.INTERLOCK
