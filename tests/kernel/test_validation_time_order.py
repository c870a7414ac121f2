"""Sampling times strictly increase per source, within an epoch and across epochs (DESIGN §3 "Claims", C3; issue 11
item 4): a claim whose t_ns is not greater than its source's newest accepted t_ns is rejected as TIME_BACKWARDS and
has exactly the effect of a lost claim (C1). Scenarios on the DESIGN §7 cell, each from SAFE."""
from __future__ import annotations

from kernel import Reason, Severity
from kernel import wire
from models.grid import format_mask
from tests.kernel.cells import MS, FakeCamera, design7, person_at, started_arbiter


def _safe_cell():
    cfg = design7()
    camera = FakeCamera(cfg=cfg)
    arb, now = started_arbiter(cfg, camera)
    assert arb.decide(now).state == Severity.SAFE       # the premise of every scenario below
    return cfg, camera, arb, now


def test_the_issues_scenario_a_clear_of_the_same_instant_does_not_replace_a_person():
    """Issue 11 item 4, shifted to start from SAFE: submit(now 1040, t 1040, person), submit(now 1045, t 1040,
    clear), decide(1050). The person at 3.0 m (inside the 3.2 m danger zone) demands STOP; before this rule the
    clear replaced it and the decision was SAFE."""
    _, camera, arb, t0 = _safe_cell()
    t = t0 + 40 * MS
    assert arb.submit(camera.claim(t, [person_at(3.0)]), t).accepted
    verdict = arb.submit(camera.claim(t), t + 5 * MS)              # next seq, same sampling instant, "clear"
    assert (verdict.accepted, verdict.reason) == (False, Reason.TIME_BACKWARDS), verdict
    decision = arb.decide(t + 10 * MS)
    assert decision.state == Severity.STOP and not decision.energy, decision


def test_a_later_clear_does_replace_the_person():
    """Non-vacuity: the same scenario with the clear sampled 1 ns later is accepted and replaces the person."""
    _, camera, arb, t0 = _safe_cell()
    t = t0 + 40 * MS
    assert arb.submit(camera.claim(t, [person_at(3.0)]), t).accepted
    verdict = arb.submit(camera.claim(t + 1), t + 5 * MS)
    assert verdict.accepted, verdict
    assert arb.decide(t + 10 * MS).state == Severity.SAFE


def test_an_older_sampling_time_with_a_newer_seq_is_rejected():
    _, camera, arb, t0 = _safe_cell()
    t = t0 + 40 * MS
    assert arb.submit(camera.claim(t, [person_at(3.0)]), t).accepted
    verdict = arb.submit(camera.claim(t - 10 * MS), t + 5 * MS)
    assert (verdict.accepted, verdict.reason) == (False, Reason.TIME_BACKWARDS), verdict
    assert arb.decide(t + 10 * MS).state == Severity.STOP


def _restarted(camera: FakeCamera, t_ns: int, objects=()) -> dict:
    """The adapter restarted: a higher epoch, its sequence re-based to 1."""
    camera.epoch += 1
    camera.seq = 0
    return camera.claim(t_ns, objects)


def test_a_restarted_adapter_resending_an_old_frame_does_not_replace_a_newer_snapshot():
    """Across epochs: epoch 1 re-sends a "clear" frame sampled before the person snapshot of epoch 0. Before this
    rule the higher epoch replaced the newer snapshot and gave SAFE."""
    _, camera, arb, t0 = _safe_cell()
    t = t0 + 40 * MS
    assert arb.submit(camera.claim(t, [person_at(3.0)]), t).accepted
    verdict = arb.submit(_restarted(camera, t - 20 * MS), t + 5 * MS)
    assert (verdict.accepted, verdict.reason) == (False, Reason.TIME_BACKWARDS), verdict
    assert arb.decide(t + 10 * MS).state == Severity.STOP


def test_a_restarted_adapter_may_not_resend_the_same_instant_either():
    _, camera, arb, t0 = _safe_cell()
    t = t0 + 40 * MS
    assert arb.submit(camera.claim(t, [person_at(3.0)]), t).accepted
    verdict = arb.submit(_restarted(camera, t), t + 5 * MS)
    assert (verdict.accepted, verdict.reason) == (False, Reason.TIME_BACKWARDS), verdict
    assert arb.decide(t + 10 * MS).state == Severity.STOP


def test_a_restarted_adapter_with_a_newer_sampling_time_is_accepted_and_logged():
    """Non-vacuity across epochs: a new epoch with a later t re-bases the sequence and replaces the snapshot."""
    _, camera, arb, t0 = _safe_cell()
    t = t0 + 40 * MS
    assert arb.submit(camera.claim(t, [person_at(3.0)]), t).accepted
    verdict = arb.submit(_restarted(camera, t + 1 * MS), t + 5 * MS)
    assert verdict.accepted and "re-bases" in verdict.detail, verdict
    assert arb.decide(t + 10 * MS).state == Severity.SAFE


def test_a_rejected_time_leaves_the_memory_unchanged():
    """C1: the rejected claim had the effect of a lost one, so the next claim (seq + 1, later t) is accepted with a
    gap of one (the rejected seq counts as deleted, as for any lost claim)."""
    cfg, camera, arb, t0 = _safe_cell()
    t = t0 + 40 * MS
    assert arb.submit(camera.claim(t, [person_at(3.0)]), t).accepted
    assert not arb.submit(camera.claim(t), t + 2 * MS).accepted
    verdict = arb.submit(camera.claim(t + 3 * MS), t + 4 * MS)
    assert verdict.accepted and verdict.gap == 1, verdict


def test_the_time_rule_does_not_depend_on_the_integrity_mode():
    """The rule is in validation, after integrity: a claim sealed correctly by a keyed source is refused alike."""
    cfg = design7()
    key = bytes(range(16))
    from kernel import CellConfig
    from tests.kernel.cells import design7_text
    cam1 = design7_text().split('[[sources]]\nid = "cam1"', 1)[1].split("\n\n", 1)[0]   # as bundled
    text = ('[[sources]]\nid = "cam1"' + cam1,
            f'[[sources]]\nid = "cam1"\nrole = "depth"\nintegrity = "hmac"\nkey_hex = "{key.hex()}"')
    cfg = CellConfig.from_toml(design7_text().replace(*text))
    camera = FakeCamera(mode="hmac", key=key, cfg=cfg)
    arb, now = started_arbiter(cfg, camera)
    assert arb.submit(camera.claim(now + 1, [person_at(3.0)]), now + 1).accepted
    claim = wire.seal(wire.objects_claim("cam1", 0, camera.seq + 1, now + 1, format_mask(cfg.grid.full_mask), []),
                      "hmac", key)
    verdict = arb.submit(claim, now + 2)
    assert (verdict.accepted, verdict.reason) == (False, Reason.TIME_BACKWARDS), verdict
