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


def run_timeline(restart: str = "automatic", presses_ms=()):
    """DESIGN §7 in the given restart mode (S3); ``presses_ms``: more reset presses (each released 50 ms later)."""
    cfg = design7(restart)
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
        if now_ms == 300 or now_ms in presses_ms:
            arb.set_reset_input(True, now_ms * MS)          # a reset at the same now takes effect before decide
        if now_ms == 400 or now_ms - 50 in presses_ms:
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


def test_design_section_7_timeline_manual_restart():
    """DESIGN §7, manual restart mode (S3, the default): every row is the same except 4150, which stays STOP
    (awaiting reset) until a reset edge at or after t_c = 3050 is accepted; SAFE follows at that decide. Start-up
    needs the one press at 300 (the reset that leaves INTERLOCK is accepted at t_c)."""
    _, decisions = run_timeline("manual")
    for now_ms, (state, reason) in EXPECTED.items():
        d = decisions[now_ms]
        if now_ms in (4150, 5050):
            assert d.state == Severity.STOP and "AWAITING_RESET" in d.reason_names(), (now_ms, d.reasons)
            continue
        if now_ms == 5100 or now_ms == 5900:
            assert d.state == state, (now_ms, d.state, d.reasons)
            continue
        assert d.state == state, (now_ms, d.state, d.reasons)
        if reason is not None:
            assert reason in d.reason_names(), (now_ms, d.reason_names())


def test_manual_restart_a_press_during_the_stop_does_not_count_and_one_after_it_restarts():
    """S3: a press while the person is still there (2700, demand STOP) is refused; a press at 4200, after the
    hold and with fresh evidence, is accepted and SAFE follows at that very decide; before it, STOP."""
    _, decisions = run_timeline("manual", presses_ms=(2700, 4200))
    assert decisions[2700].state == Severity.STOP and "RESET_REFUSED" in decisions[2700].reason_names()
    assert decisions[4150].state == Severity.STOP and "AWAITING_RESET" in decisions[4150].reason_names()
    assert decisions[4200].state == Severity.SAFE, decisions[4200].reasons
    assert decisions[4200].energy


def test_manual_restart_a_press_during_the_hold_counts_for_its_run():
    """S3: a reset edge accepted at or after t_c (3050), during the hold, is recorded for the run: the restart
    follows the restart rule at 4150 without another press (a reset never grants energy by itself: at 3100 the
    state stays STOP)."""
    _, decisions = run_timeline("manual", presses_ms=(3100,))
    assert decisions[3100].state == Severity.STOP and "RESET_ACCEPTED" in decisions[3100].reason_names()
    assert decisions[4050].state == Severity.STOP
    assert decisions[4150].state == Severity.SAFE, decisions[4150].reasons
