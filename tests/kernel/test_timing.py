"""Time in the kernel: start-up, freshness, loss, reset, restart, clock faults, cycle gaps, internal errors.

(DESIGN §3 "Time", "States", "Freshness", "Demand and restart", "Outputs and host watchdog"; C2, M1, S1, S2, W1, E2.)
Each test is a short story on a fake clock in DESIGN §7's cell: TTL 200 ms, loss_timeout 1000 ms, hold 1000 ms,
max_cycle 50 ms, skew 10 ms, a danger zone of 3.2 m and a warning zone of 4.5 m.
"""
from __future__ import annotations

import pytest

import kernel.arbiter
from kernel import Arbiter, CellConfig, Reason, Severity
from tests.kernel.cells import KEY, MS, FakeCamera, design7, design7_text, person_at
from tests.kernel.seed_cells import IN_PROCESS

TTL, LOSS, HOLD, CYCLE, SKEW = 200, 1000, 1000, 50, 10      # ms, DESIGN §7


class Cell:
    """DESIGN §7's cell on a fake clock: cameras that sample and report, a reset button, a host calling decide."""

    def __init__(self, cfg: CellConfig | None = None, cameras=("cam1",)):
        self.cfg = cfg or design7()
        self.arb = Arbiter(self.cfg)
        self.cams = {c: FakeCamera(c, cfg=self.cfg) for c in cameras}
        self.now = 0
        self.decisions = {}

    def at(self, ms: float) -> "Cell":
        t = round(ms * MS)
        assert t >= self.now, "a story never turns its own clock back by accident"
        self.now = t
        return self

    def see(self, objects=(), cam: str = "cam1", sampled_ms: float | None = None):
        t = self.now if sampled_ms is None else round(sampled_ms * MS)
        verdict = self.arb.submit(self.cams[cam].claim(t, list(objects)), self.now)
        assert verdict.accepted, verdict
        return verdict

    def decide(self):
        d = self.arb.decide(self.now)
        self.decisions[self.now // MS] = d
        return d

    def press(self, level: bool = True) -> None:
        self.arb.set_reset_input(level, self.now)

    def run(self, until_ms: float, scene=lambda t_ms: [], cams=None, step_ms: int = CYCLE):
        """Every step: each camera samples the scene and reports at once, then the host decides."""
        cams = self.cams if cams is None else cams
        last = None
        while self.now + step_ms * MS <= round(until_ms * MS):
            self.at(self.now / MS + step_ms)
            for c in cams:
                self.see(scene(self.now / MS), c)
            last = self.decide()
        return last

    def start(self) -> "Cell":
        """Start-up, a reset 50 ms later, the hold with fresh evidence: SAFE at 1050 ms (as in DESIGN §7)."""
        for c in self.cams:
            self.see(cam=c)
        assert self.decide().state == Severity.INTERLOCK
        self.at(50)
        for c in self.cams:
            self.see(cam=c)
        self.press(True)
        assert self.decide().state == Severity.STOP
        self.run(100)
        self.press(False)
        d = self.run(50 + HOLD)
        assert d.state == Severity.SAFE, d
        return self

    def silence(self, until_ms: float):
        """The cameras stop; the host keeps deciding every cycle."""
        return self.run(until_ms, cams=())

    def state(self, ms: float) -> Severity:
        return self.decisions[ms].state


# --- start-up (S1) --------------------------------------------------------------------------------------------
def test_the_arbiter_starts_in_interlock_with_reason_startup():
    cell = Cell()
    d = cell.decide()
    assert d.state == Severity.INTERLOCK and not d.energy and d.speed == 0.0
    assert "STARTUP" in d.reason_names()


def test_fresh_clear_evidence_alone_never_leaves_the_startup_interlock():
    cell = Cell()
    cell.see()
    cell.decide()
    cell.run(3000)
    assert all(d.state == Severity.INTERLOCK and "STARTUP" in d.reason_names() for d in cell.decisions.values())
    assert cell.decisions[3000].demand == Severity.SAFE      # latched although the demand is SAFE


# --- freshness, staleness, loss (C2) ----------------------------------------------------------------------------
def test_a_silent_camera_demands_stop_within_ttl():
    cell = Cell().start()
    last = cell.now // MS                                     # the last claim was sampled and decided at `last`
    for ms in (50, 100, 150):
        cell.at(last + ms)
        assert cell.decide().state == Severity.SAFE
    cell.at(last + TTL - 1e-6)                                # 1 ns before now - t reaches TTL: still fresh
    assert cell.decide().state == Severity.SAFE
    cell.at(last + TTL)
    d = cell.decide()
    assert d.state == Severity.STOP and not d.energy and "SOURCE_STALE" in d.reason_names()


def test_silent_for_loss_timeout_is_interlock():
    cell = Cell().start()
    last = cell.now // MS
    cell.silence(last + LOSS - CYCLE)
    assert all(cell.state(ms) == Severity.STOP for ms in range(last + TTL, last + LOSS, CYCLE))
    cell.at(last + LOSS - 1e-6)
    assert cell.decide().state == Severity.STOP
    cell.at(last + LOSS)
    d = cell.decide()
    assert d.state == Severity.INTERLOCK and "SOURCE_LOST" in d.reason_names()


def test_after_a_loss_resumed_claims_need_a_reset_then_the_hold_with_new_evidence():
    cell = Cell().start()
    last = cell.now // MS
    cell.silence(last + LOSS)
    assert cell.state(last + LOSS) == Severity.INTERLOCK
    resume = last + LOSS + 500
    cell.silence(resume - CYCLE)
    cell.run(resume + 2000)                                  # the camera is back and sees a clear cell
    assert all(cell.state(ms) == Severity.INTERLOCK for ms in range(resume, resume + 2001, CYCLE))
    assert "AWAITING_RESET" in cell.decisions[resume + 2000].reason_names()
    press = resume + 2050
    cell.at(press)
    cell.see()
    cell.press(True)
    d = cell.decide()
    assert d.state == Severity.STOP and not d.energy and "RESET_ACCEPTED" in d.reason_names()
    cell.run(press + 100)
    cell.press(False)
    cell.run(press + HOLD - CYCLE)
    assert all(not cell.decisions[ms].energy for ms in range(press, press + HOLD, CYCLE))
    d = cell.run(press + HOLD)                                # a claim sampled at t_c + hold is in
    assert d.state == Severity.SAFE and d.energy


def test_freshness_is_measured_from_arrival_when_the_claim_is_stamped_ahead():
    """t_eff = min(t, now at submit): a claim stamped 10 ms in the future is fresh for TTL after its arrival."""
    cell = Cell().start()
    arrival = cell.now // MS + CYCLE
    cell.at(arrival)
    cell.see(sampled_ms=arrival + SKEW)
    assert cell.decide().state == Severity.SAFE
    for ms in (50, 100, 150):
        cell.at(arrival + ms)
        cell.decide()
    cell.at(arrival + TTL - 1e-6)
    assert cell.decide().state == Severity.SAFE
    cell.at(arrival + TTL)
    assert cell.decide().state == Severity.STOP


def test_a_claim_sampled_earlier_ages_from_its_sampling_time():
    cell = Cell().start()
    t = cell.now // MS + CYCLE
    cell.at(t)
    cell.see(sampled_ms=t - 30)                              # delivered 30 ms after sampling
    assert cell.decide().state == Severity.SAFE
    for ms in (50, 100, 150):
        cell.at(t + ms)
        assert cell.decide().state == Severity.SAFE
    cell.at(t + TTL - 30 - 1e-6)
    assert cell.decide().state == Severity.SAFE
    cell.at(t + TTL - 30)                                    # 200 ms after sampling
    assert cell.decide().state == Severity.STOP


def two_camera_cell() -> CellConfig:
    return CellConfig.from_toml(design7_text() + '\n[[sources]]\nid = "cam2"\nrole = "depth"\nintegrity = "crc32"\n'
                                + IN_PROCESS)


def test_restart_needs_new_evidence_from_every_required_source():
    """cam2 delivers each frame 150 ms after sampling: STOP holds until a cam2 frame sampled at t_c + hold."""
    cell = Cell(two_camera_cell(), cameras=("cam1", "cam2"))
    cell.see(cam="cam1")
    cell.see(cam="cam2")
    cell.decide()
    cell.at(50)
    cell.see(cam="cam1")
    cell.press(True)
    assert cell.decide().state == Severity.STOP               # t_c = 50
    while cell.now < 1300 * MS:
        cell.at(cell.now / MS + CYCLE)
        cell.see(cam="cam1")
        if cell.now / MS - 150 > 0:
            cell.see(cam="cam2", sampled_ms=cell.now / MS - 150)
        cell.decide()
    assert cell.state(1050) == Severity.STOP                 # now - t_c = hold; cam2's newest is from 900
    assert cell.state(1150) == Severity.STOP                 # cam2's newest is from 1000
    assert cell.state(1200) == Severity.SAFE                 # cam2 sampled at 1050 = t_c + hold


def test_a_required_source_never_heard_is_lost_and_refuses_reset():
    cell = Cell(two_camera_cell(), cameras=("cam1", "cam2"))
    cell.see(cam="cam1")
    cell.decide()
    cell.run(500, cams=("cam1",))
    cell.press(True)
    d = cell.run(550, cams=("cam1",))
    assert d.state == Severity.INTERLOCK and "SOURCE_LOST" in d.reason_names()
    assert "RESET_REFUSED" in d.reason_names()


def test_a_silent_optional_person_detector_does_not_stop_the_cell():
    cfg = CellConfig.from_toml(design7_text() + f'\n[[sources]]\nid = "det1"\nrole = "person_detector"\n'
                                                 f'integrity = "hmac"\nkey_hex = "{KEY}"\n')
    assert not cfg.source("det1").required
    cell = Cell(cfg).start()
    assert cell.run(cell.now / MS + 2000).state == Severity.SAFE


# --- reset: an edge, refused unless clear and fresh, never energy by itself (S2) --------------------------------
def latched(cell: Cell) -> int:
    """Let the camera fall silent until the cell latches INTERLOCK, then bring it back clear; returns now (ms)."""
    last = cell.now // MS
    cell.silence(last + LOSS)
    assert cell.state(last + LOSS) == Severity.INTERLOCK
    cell.run(last + LOSS + 300)
    return cell.now // MS


def test_a_button_held_through_the_latch_is_refused_until_released_and_pressed_again():
    cell = Cell().start()
    cell.press(True)                                          # someone leans on the button while the cell runs
    cell.run(cell.now / MS + 200)
    assert cell.decisions[cell.now // MS].state == Severity.SAFE
    now = latched(cell)
    for k in range(1, 11):                                    # still held, reported every cycle: no edge
        cell.at(now + k * CYCLE)
        cell.see()
        cell.press(True)
        assert cell.decide().state == Severity.INTERLOCK
    cell.at(now + 600)
    cell.see()
    cell.press(False)
    assert cell.decide().state == Severity.INTERLOCK          # releasing is not a reset
    cell.at(now + 650)
    cell.see()
    cell.press(True)
    assert cell.decide().state == Severity.STOP


def test_a_refused_press_still_held_when_the_cell_clears_is_no_reset():
    cell = Cell()
    cell.press(True)                                          # pressed at start-up: no source heard yet
    d = cell.decide()
    assert d.state == Severity.INTERLOCK and "RESET_REFUSED" in d.reason_names()
    cell.see()
    cell.run(1000)                                            # the camera now confirms a clear cell
    assert cell.state(1000) == Severity.INTERLOCK
    cell.at(1050)
    cell.see()
    cell.press(False)
    cell.decide()
    cell.at(1100)
    cell.see()
    cell.press(True)
    assert cell.decide().state == Severity.STOP


def test_the_reset_input_reads_false_until_first_set():
    """So the first report of a pressed button is a FALSE->TRUE edge, accepted when the cell is clear and fresh."""
    cell = Cell()
    cell.see()
    cell.decide()
    cell.at(50)
    cell.see()
    cell.press(True)
    d = cell.decide()
    assert d.state == Severity.STOP and "RESET_ACCEPTED" in d.reason_names()


def test_a_released_button_reported_again_and_again_is_no_edge():
    cell = Cell()
    cell.see()
    cell.decide()
    for k in range(1, 20):
        cell.at(k * CYCLE)
        cell.see()
        cell.press(False)
        assert cell.decide().state == Severity.INTERLOCK


def test_a_reset_while_a_person_is_in_the_danger_zone_is_refused():
    cell = Cell().start()
    now = latched(cell)
    cell.run(now + 200, scene=lambda t: [person_at(3.0)])     # demand STOP
    cell.press(True)
    d = cell.run(now + 250, scene=lambda t: [person_at(3.0)])
    assert d.state == Severity.INTERLOCK and d.demand == Severity.STOP
    assert "RESET_REFUSED" in d.reason_names()
    d = cell.run(now + 2000)                                  # the person leaves; the button is still held
    assert d.state == Severity.INTERLOCK


def test_a_reset_with_a_person_in_the_warning_zone_is_accepted_into_stop_then_warn_after_hold():
    cell = Cell().start()
    now = latched(cell)
    warn = lambda t: [person_at(4.0)]                         # noqa: E731 - demand WARN
    cell.run(now + 100, scene=warn)
    cell.at(now + 150)
    cell.see(warn(0))
    cell.press(True)
    d = cell.decide()
    assert d.state == Severity.STOP and d.demand == Severity.WARN and not d.energy
    cell.run(now + 150 + HOLD - CYCLE, scene=warn)
    assert cell.state(now + 150 + HOLD - CYCLE) == Severity.STOP
    d = cell.run(now + 150 + HOLD, scene=warn)
    assert d.state == Severity.WARN and d.energy and d.speed == cell.cfg.warn_speed


def test_a_reset_with_a_stale_required_source_is_refused():
    cell = Cell().start()
    now = latched(cell)
    cell.silence(now + TTL)                                   # stale again, not yet lost
    cell.press(True)
    d = cell.decide()
    assert d.state == Severity.INTERLOCK and "RESET_REFUSED" in d.reason_names()


def test_a_reset_never_grants_energy_by_itself():
    cell = Cell().start()
    now = latched(cell)
    cell.at(now + 50)
    cell.see()
    cell.press(True)
    cell.decide()
    t_c = now + 50
    cell.run(t_c + 450)
    cell.press(False)
    cell.run(t_c + 500)
    cell.press(True)                                          # pressing again while the hold runs changes nothing
    cell.run(t_c + HOLD - CYCLE)
    assert all(cell.state(ms) == Severity.STOP for ms in range(t_c, t_c + HOLD, CYCLE))
    assert cell.run(t_c + HOLD).state == Severity.SAFE


def test_a_reset_edge_while_running_or_stopped_changes_nothing():
    cell = Cell().start()
    cell.press(False)
    t = cell.now // MS
    cell.run(t + 50)
    cell.press(True)
    assert cell.run(t + 100).state == Severity.SAFE
    cell.press(False)
    cell.run(t + 150, scene=lambda _: [person_at(3.0)])
    cell.press(True)
    d = cell.run(t + 200, scene=lambda _: [person_at(3.0)])
    assert d.state == Severity.STOP


# --- the clock never goes backwards (M1) -------------------------------------------------------------------------
def test_decide_with_an_earlier_now_is_a_clock_fault():
    cell = Cell().start()
    t = cell.now
    d = cell.arb.decide(t - 1)
    assert d.state == Severity.INTERLOCK and not d.energy and "CLOCK_BACKWARDS" in d.reason_names()


def test_submit_with_an_earlier_now_is_a_clock_fault():
    cell = Cell().start()
    t = cell.now
    verdict = cell.arb.submit(cell.cams["cam1"].claim(t - 5 * MS), t - 1)
    assert not verdict.accepted and verdict.reason == Reason.CLOCK_BACKWARDS
    d = cell.arb.decide(t + 10 * MS)
    assert d.state == Severity.INTERLOCK and "CLOCK_BACKWARDS" in d.reason_names()


def test_a_reset_input_with_an_earlier_now_is_a_clock_fault():
    cell = Cell().start()
    t = cell.now
    cell.arb.set_reset_input(False, t - 1)
    d = cell.arb.decide(t + 10 * MS)
    assert d.state == Severity.INTERLOCK and "CLOCK_BACKWARDS" in d.reason_names()


def test_an_equal_now_is_not_a_fault():
    cell = Cell().start()
    t = cell.now
    cell.arb.decide(t)
    cell.arb.set_reset_input(False, t)
    assert cell.arb.decide(t).state == Severity.SAFE


def test_after_a_clock_fault_reset_is_refused_until_now_passes_the_largest_now_seen():
    cell = Cell().start()
    high = cell.now // MS                                     # largest now seen so far: the last decide
    cell.press(False)
    fault = cell.arb.decide((high - 30) * MS)
    assert fault.state == Severity.INTERLOCK
    cell.at(high)                                             # equal to the largest now seen: not past it
    # (no new claim: the one sampled at `high` is still the newest, and a second one of that instant is refused)
    cell.press(True)
    d = cell.decide()
    assert d.state == Severity.INTERLOCK and "RESET_REFUSED" in d.reason_names()
    cell.at(high + 10)
    cell.see()
    cell.press(False)
    cell.decide()
    cell.at(high + 20)
    cell.see()
    cell.press(True)
    d = cell.decide()
    assert d.state == Severity.STOP and "RESET_ACCEPTED" in d.reason_names()


def test_a_clock_fault_stays_latched_when_time_runs_forward_again():
    cell = Cell().start()
    t = cell.now // MS
    cell.arb.decide((t - 1) * MS)
    d = cell.run(t + 2000)
    assert d.state == Severity.INTERLOCK
    assert all(cell.state(ms) == Severity.INTERLOCK for ms in range(t + 50, t + 2001, CYCLE))


# --- the host's cycle (W1) ----------------------------------------------------------------------------------------
def test_a_gap_between_decides_above_max_cycle_demands_stop():
    cell = Cell().start()
    t = cell.now // MS
    cell.at(t + CYCLE)                                        # exactly max_cycle: no gap
    cell.see()
    assert cell.decide().state == Severity.SAFE
    cell.at(t + 2 * CYCLE + 1e-6)                             # 1 ns more than max_cycle
    cell.see()
    d = cell.decide()
    assert d.state == Severity.STOP and not d.energy and "CYCLE_GAP" in d.reason_names()


def test_a_cycle_gap_restarts_like_any_stop():
    cell = Cell().start()
    t = cell.now // MS
    gap = t + 100
    cell.at(gap)
    cell.see()
    assert cell.decide().state == Severity.STOP               # t_c starts at the next clear decide
    cell.run(gap + CYCLE + HOLD - CYCLE)
    assert cell.state(gap + HOLD) == Severity.STOP
    assert cell.run(gap + CYCLE + HOLD).state == Severity.SAFE


def test_a_cycle_gap_during_the_hold_breaks_the_run():
    control = Cell()
    control.see()
    control.decide()
    control.at(50)
    control.see()
    control.press(True)
    control.decide()                                          # t_c = 50
    assert control.run(50 + HOLD).state == Severity.SAFE

    cell = Cell()
    cell.see()
    cell.decide()
    cell.at(50)
    cell.see()
    cell.press(True)
    cell.decide()                                             # t_c = 50
    cell.run(500)
    cell.at(600)                                              # the host missed the decide at 550
    cell.see()
    d = cell.decide()
    assert d.state == Severity.STOP and "CYCLE_GAP" in d.reason_names()
    cell.run(1600)                                            # t_c restarts at 650
    assert all(cell.state(ms) == Severity.STOP for ms in range(600, 1650, CYCLE))
    assert cell.run(1650).state == Severity.SAFE


def test_every_decision_is_valid_for_max_cycle():
    cell = Cell().start()
    t = cell.now // MS
    cell.run(t + 300, scene=lambda ms: [person_at(4.0)] if ms < t + 150 else [person_at(3.0)])
    cell.silence(t + 300 + LOSS + 100)
    cell.arb.decide(cell.now - 1)
    states = set()
    for d in cell.decisions.values():
        states.add(d.state)
        assert d.valid_until == d.now + CYCLE * MS
    assert states >= {Severity.SAFE, Severity.WARN, Severity.STOP, Severity.INTERLOCK}


# --- internal errors and bad arguments (E2) -----------------------------------------------------------------------
def test_an_internal_error_yields_interlock_and_the_arbiter_can_be_reset(monkeypatch):
    cell = Cell().start()

    def broken(*args, **kwargs):
        raise RuntimeError("geometry blew up")

    monkeypatch.setattr(kernel.arbiter, "abstract", broken)
    cell.at(cell.now / MS + CYCLE)
    cell.see()
    d = cell.decide()
    assert d.state == Severity.INTERLOCK and not d.energy and d.speed == 0.0
    assert "INTERNAL_ERROR" in d.reason_names()
    assert d.valid_until == d.now + CYCLE * MS
    monkeypatch.undo()                                        # the cause is gone
    t = cell.now // MS
    cell.run(t + 500)
    assert cell.state(t + 500) == Severity.INTERLOCK          # latched: still needs the operator
    cell.press(False)
    cell.run(t + 550)
    cell.press(True)
    assert cell.run(t + 600).state == Severity.STOP
    assert cell.run(t + 600 + HOLD).state == Severity.SAFE


def test_an_error_inside_step_also_yields_interlock(monkeypatch):
    cell = Cell().start()
    monkeypatch.setattr(kernel.arbiter, "step", lambda *a, **k: 1 / 0)
    cell.at(cell.now / MS + CYCLE)
    cell.see()
    d = cell.decide()
    assert d.state == Severity.INTERLOCK and "INTERNAL_ERROR" in d.reason_names()


def test_an_error_inside_validation_rejects_the_claim_without_raising(monkeypatch):
    cell = Cell().start()

    def broken(*args, **kwargs):
        raise MemoryError("validator")

    monkeypatch.setattr(kernel.arbiter, "check_claim", broken)
    cell.at(cell.now / MS + CYCLE)
    verdict = cell.arb.submit(cell.cams["cam1"].claim(cell.now), cell.now)
    assert not verdict.accepted and verdict.reason == Reason.INTERNAL_ERROR
    # the audit log's verdict says what went wrong and whose claim it was (a verdict of an internal error names
    # the source only: nothing of the claim is trusted)
    assert verdict.to_json() == {"accepted": False, "reason": "INTERNAL_ERROR", "detail": "MemoryError: validator",
                                 "source": "cam1", "seq": None, "gap": 0}, verdict


@pytest.mark.parametrize("bad_now", [1.5e9, 2e9, float("nan"), "2000000000", None, True, [1], 2**70 + 0.5])
def test_a_non_integer_now_in_decide_is_interlock_not_a_crash(bad_now):
    cell = Cell().start()
    d = cell.arb.decide(bad_now)
    assert d.state == Severity.INTERLOCK and not d.energy
    assert d.valid_until <= cell.now + CYCLE * MS              # never extends the permit past the last good now


@pytest.mark.parametrize("bad_now", [1.5e9, "now", None, False])
def test_a_non_integer_now_in_submit_or_reset_is_a_fault_not_a_crash(bad_now):
    cell = Cell().start()
    verdict = cell.arb.submit(cell.cams["cam1"].claim(cell.now), bad_now)
    assert not verdict.accepted
    cell.at(cell.now / MS + 10)
    assert cell.decide().state == Severity.INTERLOCK

    cell = Cell().start()
    cell.arb.set_reset_input(True, bad_now)
    cell.at(cell.now / MS + 10)
    assert cell.decide().state == Severity.INTERLOCK


def test_after_a_non_integer_now_the_arbiter_recovers_by_reset():
    cell = Cell().start()
    cell.press(False)
    cell.arb.decide(1.5)
    t = cell.now // MS
    cell.run(t + 100)
    cell.press(True)
    assert cell.run(t + 150).state == Severity.STOP
    assert cell.run(t + 150 + HOLD).state == Severity.SAFE
