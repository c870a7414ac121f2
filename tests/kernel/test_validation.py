"""Claim validation: the IEC 61784-3 black-channel measures (DESIGN §3 "Validation"; C1, C3).

Every error class has its own test and its own reason code. Each bad claim is judged the way DESIGN states it: "a
rejected claim is discarded with a reason, exactly as if it had been lost". So every test runs two arbiters side by
side through the same story on a fake clock: one receives the bad claim, the other receives nothing at that moment,
and from then on both must answer every claim and every decide identically. Where it matters the bad claim carries
a person standing 1 m from the robot, so that believing it would show as a STOP in one of the two arbiters.
"""
from __future__ import annotations

import copy
import math

import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from kernel import Arbiter, CellConfig, Reason, Severity, Verdict
from kernel import wire
from models.grid import format_mask
from tests.kernel.cells import KEY, MS, design7_text, person_at

KEY_BYTES = bytes.fromhex(KEY)
WRONG_KEY = bytes.fromhex("ffeeddccbbaa99887766554433221100")

# DESIGN §7's cell, plus one source of every integrity mode and kind the validation must tell apart:
# an hmac person detector, an unauthenticated ('none') depth camera, an hmac tag reader and an hmac entry gate
# (person detectors and tag readers must use hmac, C4). Small object/point limits make "too many" cheap to write.
EXTRA_SOURCES = f"""
[[sources]]
id = "det1"
role = "person_detector"
integrity = "hmac"
key_hex = "{KEY}"

[[sources]]
id = "det0"
role = "depth"
integrity = "none"
masquerade_withdrawn_reason = "test cell: claims are submitted in-process"

[[sources]]
id = "tag1"
role = "rtls"
integrity = "hmac"
key_hex = "{KEY}"

[[sources]]
id = "gate1"
role = "gate"
integrity = "hmac"
key_hex = "{KEY}"

[limits]
max_objects = 4
max_points = 8
max_people = 20
"""


def validation_cell() -> CellConfig:
    return CellConfig.from_toml(design7_text() + EXTRA_SOURCES)


_CELL = None


def cell() -> CellConfig:
    global _CELL
    if _CELL is None:
        _CELL = validation_cell()
    return _CELL


class Sender:
    """One adapter: numbered claims of one kind, sealed with the source's integrity mode."""

    def __init__(self, source: str, kind: str, mode: str, key: bytes | None, cfg: CellConfig):
        self.source, self.kind, self.mode, self.key = source, kind, mode, key
        self.cfg, self.epoch, self.seq = cfg, 0, 0

    def clear_body(self) -> dict:
        if self.kind == "objects":
            return {"coverage": format_mask(self.cfg.grid.full_mask), "objects": []}
        if self.kind == "tags":
            return {"tags": []}
        return {"count": 0, "rezero": False}

    def danger_body(self) -> dict:
        """What would stop the robot if it were believed."""
        if self.kind == "objects":
            return {"coverage": format_mask(self.cfg.grid.full_mask), "objects": [person_at(1.0)]}
        if self.kind == "tags":
            return {"tags": [{"tag": "T-1", "position": [1.0, 0.0], "dispersion": 0.1}]}
        return {"count": 3, "rezero": False}

    def raw(self, t_ns: int, body: dict | None = None, *, seq: int | None = None, epoch: int | None = None) -> dict:
        """The unsealed claim; takes the next sequence number unless one is given."""
        if seq is None:
            self.seq += 1
            seq = self.seq
        return wire.envelope(self.kind, self.source, self.epoch if epoch is None else epoch, seq, t_ns,
                             copy.deepcopy(body if body is not None else self.clear_body()))

    def claim(self, t_ns: int, body: dict | None = None, **kw) -> dict:
        return wire.seal(self.raw(t_ns, body, **kw), self.mode, self.key)

    def danger(self, t_ns: int, **kw) -> dict:
        return self.claim(t_ns, self.danger_body(), **kw)


def senders(cfg: CellConfig) -> dict[str, Sender]:
    return {"cam1": Sender("cam1", "objects", "crc32", None, cfg),
            "det1": Sender("det1", "objects", "hmac", KEY_BYTES, cfg),
            "det0": Sender("det0", "objects", "none", None, cfg),
            "tag1": Sender("tag1", "tags", "hmac", KEY_BYTES, cfg),
            "gate1": Sender("gate1", "people_count", "hmac", KEY_BYTES, cfg)}


class Twin:
    """Two arbiters living through the same story: ``a`` may receive a bad claim, ``b`` never does.

    Every ordinary claim and every decide goes to both, and their answers must agree byte for byte.
    """

    def __init__(self, cfg: CellConfig | None = None):
        self.cfg = cfg or cell()
        self.a, self.b = Arbiter(self.cfg), Arbiter(self.cfg)
        self.src = senders(self.cfg)
        self.now = 0
        self.history: list = []

    def feed(self, claim: dict, now: int | None = None) -> Verdict:
        now = self.now if now is None else now
        va, vb = self.a.submit(copy.deepcopy(claim), now), self.b.submit(copy.deepcopy(claim), now)
        assert va.to_json() == vb.to_json(), (va, vb)
        return va

    def tick_claims(self, t: int | None = None) -> None:
        """Every source reports a clear scene, sampled and delivered at now."""
        t = self.now if t is None else t
        for s in self.src.values():
            v = self.feed(s.claim(t))
            assert v.accepted, v

    def decide(self):
        da, db = self.a.decide(self.now), self.b.decide(self.now)
        assert da.canonical() == db.canonical(), (self.now, da, db)
        self.history.append(da)
        return da

    def press(self, level: bool) -> None:
        self.a.set_reset_input(level, self.now)
        self.b.set_reset_input(level, self.now)

    def start(self) -> "Twin":
        """Start-up, an operator's reset at 50 ms, the hold with fresh evidence: SAFE, as in DESIGN §7."""
        self.tick_claims()
        assert self.decide().state == Severity.INTERLOCK
        self.now = 50 * MS
        self.tick_claims()
        self.press(True)
        assert self.decide().state == Severity.STOP
        while True:
            self.now += 50 * MS
            if self.now == 100 * MS:
                self.press(False)
            self.tick_claims()
            if self.decide().state == Severity.SAFE:
                break
            assert self.now < 2000 * MS, "the twin cell never became SAFE"
        self.now += 50 * MS
        return self

    def reject_then_follow(self, bad, expected: Reason | set[Reason] | None, cycles: int = 12) -> Verdict:
        """Give ``a`` the bad claim; then the two arbiters must live the same life, as if it had been lost."""
        verdict = self.a.submit(bad, self.now)
        assert isinstance(verdict, Verdict)
        assert not verdict.accepted, verdict
        if expected is not None:
            allowed = expected if isinstance(expected, set) else {expected}
            assert verdict.reason in allowed, verdict
        self.follow(cycles)
        return verdict

    def follow(self, cycles: int = 12) -> None:
        self.decide()
        for _ in range(cycles):
            self.now += 50 * MS
            self.tick_claims()
            self.decide()
        assert self.history[-1].state == Severity.SAFE


@pytest.fixture
def twin() -> Twin:
    return Twin().start()


def test_the_twin_story_is_sensitive_to_a_believed_claim(twin):
    """Negative control: a well-formed claim of the same person does stop the robot, so the twins would diverge."""
    good = twin.src["cam1"].danger(twin.now)
    assert twin.a.submit(good, twin.now).accepted
    assert twin.a.decide(twin.now).state == Severity.STOP
    assert twin.b.decide(twin.now).state == Severity.SAFE


def flipped(claim: dict, path: tuple, value) -> dict:
    """A copy of a sealed claim with one field changed after sealing: a transmission error or a forgery."""
    out = copy.deepcopy(claim)
    node = out
    for key in path[:-1]:
        node = node[key]
    node[path[-1]] = value
    return out


# --- corruption (C3) --------------------------------------------------------------------------------------------
CORRUPTIONS = {
    "seq": (("seq",), lambda v: str(int(v) + 1)),       # 64-bit values travel as decimal strings
    "t_ns": (("t_ns",), lambda v: str(int(v) - 1)),
    "epoch": (("epoch",), lambda v: v + 1),
    "coverage": (("body", "coverage"), lambda v: "0"),
    "object_x": (("body", "objects", 0, "footprint", 0, 0), lambda v: v + 0.25),
    "class": (("body", "objects", 0, "class"), lambda v: "vehicle"),
    "objects_emptied": (("body", "objects"), lambda v: []),
}


@pytest.mark.parametrize("name", sorted(CORRUPTIONS))
def test_crc32_detects_a_field_flipped_after_sealing(twin, name):
    path, change = CORRUPTIONS[name]
    sealed = twin.src["cam1"].danger(twin.now)
    original = sealed
    for key in path:
        original = original[key]
    twin.reject_then_follow(flipped(sealed, path, change(original)), Reason.CRC_MISMATCH)


@pytest.mark.parametrize("name", sorted(CORRUPTIONS))
def test_hmac_detects_a_field_flipped_after_sealing(twin, name):
    path, change = CORRUPTIONS[name]
    sealed = twin.src["det1"].danger(twin.now)
    original = sealed
    for key in path:
        original = original[key]
    twin.reject_then_follow(flipped(sealed, path, change(original)), Reason.HMAC_MISMATCH)


def test_a_corrupted_people_count_is_refused(twin):
    sealed = twin.src["gate1"].claim(twin.now)
    twin.reject_then_follow(flipped(sealed, ("body", "count"), 5), Reason.HMAC_MISMATCH)


def test_a_crc_value_in_upper_case_or_not_a_string_is_a_mismatch(twin):
    sealed = twin.src["cam1"].danger(twin.now)
    twin.reject_then_follow(flipped(sealed, ("crc32",), sealed["crc32"].upper() + "0"), Reason.CRC_MISMATCH, 1)
    twin.reject_then_follow(flipped(sealed, ("crc32",), int(sealed["crc32"], 16)), Reason.CRC_MISMATCH, 1)


def test_a_corrupted_seq_does_not_advance_the_sequence(twin):
    """Integrity is judged before the sequence number is believed: a huge corrupted seq must not block the
    claims that follow (they would be refused as out of order if it had been believed)."""
    sealed = twin.src["cam1"].claim(twin.now)
    twin.reject_then_follow(flipped(sealed, ("seq",), 2**40), Reason.CRC_MISMATCH)


# --- masquerade (C3) ---------------------------------------------------------------------------------------------
def test_an_unknown_source_is_refused(twin):
    stranger = Sender("cam9", "objects", "crc32", None, twin.cfg)
    twin.reject_then_follow(stranger.danger(twin.now), Reason.UNKNOWN_SOURCE)


@pytest.mark.parametrize("source", [None, 7, ["cam1"], "", "x" * 65])
def test_a_source_that_is_not_a_configured_name_is_refused(twin, source):
    claim = flipped(twin.src["cam1"].raw(twin.now, twin.src["cam1"].danger_body()), ("source",), source)
    twin.reject_then_follow(claim, Reason.UNKNOWN_SOURCE, 2)


def test_hmac_with_the_wrong_key_is_a_masquerade(twin):
    forger = Sender("det1", "objects", "hmac", WRONG_KEY, twin.cfg)
    forger.seq = twin.src["det1"].seq
    twin.reject_then_follow(forger.danger(twin.now), Reason.HMAC_MISMATCH)


def test_a_gate_count_forged_with_the_wrong_key_is_refused(twin):
    forger = Sender("gate1", "people_count", "hmac", WRONG_KEY, twin.cfg)
    forger.seq = twin.src["gate1"].seq
    twin.reject_then_follow(forger.danger(twin.now), Reason.HMAC_MISMATCH)


def test_a_claim_relabelled_as_another_source_is_refused(twin):
    """A crc32 camera's claim re-addressed to the hmac person detector carries the wrong integrity field."""
    claim = flipped(twin.src["cam1"].danger(twin.now), ("source",), "det1")
    twin.reject_then_follow(claim, Reason.INTEGRITY_MISSING)


# --- integrity field mandatory (C3) ------------------------------------------------------------------------------
@pytest.mark.parametrize("source,fields", [
    ("cam1", ()),                    # crc32 source, no integrity at all
    ("cam1", ("hmac",)),             # the wrong one
    ("cam1", ("crc32", "hmac")),     # both
    ("det1", ()),                    # hmac source, unsealed
    ("det1", ("crc32",)),            # hmac source sealed with a crc
    ("det0", ("crc32",)),            # 'none' source carrying a crc
    ("det0", ("hmac",)),             # 'none' source carrying an hmac
    ("tag1", ("crc32",)),            # hmac tag reader sealed with a crc
])
def test_the_configured_integrity_field_is_mandatory_and_alone(twin, source, fields):
    s = twin.src[source]
    claim = s.raw(twin.now, s.danger_body())
    if "crc32" in fields:
        claim["crc32"] = wire.crc32_of(claim)
    if "hmac" in fields:
        claim["hmac"] = wire.hmac_of(claim, KEY_BYTES)
    twin.reject_then_follow(claim, Reason.INTEGRITY_MISSING)


def test_a_none_source_without_integrity_is_accepted():
    """The 'none' mode withdraws the guarantees; its claims still pass every other check."""
    t = Twin().start()
    assert t.a.submit(t.src["det0"].danger(t.now), t.now).accepted
    assert t.a.decide(t.now).state == Severity.STOP   # danger from any source is danger (F1)


# --- repetition, insertion, resequencing, deletion (C3) ----------------------------------------------------------
def test_repetition_same_seq_is_refused_even_when_resealed_with_new_content(twin):
    cam = twin.src["cam1"]
    twin.reject_then_follow(cam.danger(twin.now, seq=cam.seq), Reason.SEQ_REPEATED)


def test_an_exact_replay_of_the_last_claim_is_refused(twin):
    cam = twin.src["cam1"]
    last = cam.claim(twin.now)
    twin.feed(last)
    twin.decide()
    twin.now += 50 * MS
    twin.reject_then_follow(last, {Reason.SEQ_REPEATED, Reason.DELAYED})


def test_insertion_of_an_older_seq_is_refused(twin):
    cam = twin.src["cam1"]
    twin.reject_then_follow(cam.danger(twin.now, seq=cam.seq - 3), Reason.SEQ_OUT_OF_ORDER)


def test_resequencing_a_newer_seq_with_an_older_sample_time_is_refused(twin):
    cam = twin.src["cam1"]
    newest = cam.claim(twin.now)
    twin.feed(newest)
    twin.decide()
    late = cam.danger(twin.now - 10 * MS)     # the next seq, but sampled before the one already accepted
    twin.now += 10 * MS
    verdict = twin.a.submit(late, twin.now)
    assert not verdict.accepted and verdict.reason == Reason.TIME_BACKWARDS
    twin.follow()


def test_deletion_is_counted_in_the_verdict_and_the_claim_accepted():
    """A gap of skipped sequence numbers is a diagnostic: the claim after it is evidence like any other."""
    twin = Twin().start()
    cam = twin.src["cam1"]
    gapped = cam.claim(twin.now, seq=cam.seq + 4)      # seq + 1 .. seq + 3 were lost on the way
    cam.seq += 4
    verdict = twin.feed(gapped)
    assert verdict.accepted and verdict.gap == 3 and verdict.reason == Reason.ACCEPTED
    assert twin.a.sequence_gaps().get("cam1") == 3
    assert twin.decide().state == Severity.SAFE
    twin.now += 50 * MS
    follow = twin.feed(cam.claim(twin.now))
    assert follow.accepted and follow.gap == 0
    assert twin.a.sequence_gaps().get("cam1") == 3


def test_a_first_claim_and_an_unbroken_sequence_count_no_gap():
    cfg = cell()
    arb, cam = Arbiter(cfg), senders(cfg)["cam1"]
    first = arb.submit(cam.claim(0, seq=17), 0)
    cam.seq = 17
    assert first.accepted and first.gap == 0
    assert arb.submit(cam.claim(10 * MS), 10 * MS).gap == 0
    assert arb.sequence_gaps().get("cam1", 0) == 0


# --- delay and future timestamps (C3) ----------------------------------------------------------------------------
def test_a_claim_stale_on_arrival_is_delayed(twin):
    ttl = twin.cfg.timing.ttl_ns
    twin.reject_then_follow(twin.src["cam1"].danger(twin.now - ttl), Reason.DELAYED)


def test_a_claim_one_ns_younger_than_ttl_on_arrival_is_accepted():
    twin = Twin().start()
    ttl = twin.cfg.timing.ttl_ns
    twin.now += ttl                          # the camera fell silent; its next claim arrives just in time
    verdict = twin.feed(twin.src["cam1"].claim(twin.now - ttl + 1))
    assert verdict.accepted, verdict


def test_a_delayed_claim_does_not_consume_its_seq(twin):
    """Refused as delayed, its (higher) sequence number must not block the claims that follow."""
    cam = twin.src["cam1"]
    late = cam.danger(twin.now - twin.cfg.timing.ttl_ns, seq=cam.seq + 1000)
    twin.reject_then_follow(late, Reason.DELAYED)


def test_a_timestamp_beyond_the_skew_bound_is_refused(twin):
    skew = twin.cfg.timing.skew_ns
    twin.reject_then_follow(twin.src["cam1"].danger(twin.now + skew + 1), Reason.FUTURE_TIMESTAMP)


def test_a_timestamp_within_the_skew_bound_is_accepted():
    twin = Twin().start()
    verdict = twin.feed(twin.src["cam1"].claim(twin.now + twin.cfg.timing.skew_ns))
    assert verdict.accepted, verdict


@pytest.mark.parametrize("t_ns", [2**63 - 1, 2**63, -(2**63) - 1, 2**80])
def test_absurd_timestamps_are_refused(twin, t_ns):
    twin.reject_then_follow(twin.src["cam1"].danger(t_ns, seq=twin.src["cam1"].seq + 1),
                            {Reason.FUTURE_TIMESTAMP, Reason.BOUNDS, Reason.DELAYED}, 2)


# --- epochs (C3) -------------------------------------------------------------------------------------------------
def test_a_higher_epoch_rebases_the_sequence_and_is_logged_and_a_lower_one_is_refused():
    twin = Twin().start()
    cam = twin.src["cam1"]
    high_seq = cam.seq
    cam.epoch, cam.seq = 1, 0                               # the adapter restarted: numbering begins again
    verdict = twin.feed(cam.claim(twin.now))
    assert verdict.accepted and verdict.gap == 0
    assert "epoch" in verdict.detail                        # the re-basing is logged with the verdict
    assert twin.decide().state == Severity.SAFE
    twin.now += 50 * MS
    old_epoch = Sender("cam1", "objects", "crc32", None, twin.cfg)
    old_epoch.seq = high_seq
    twin.reject_then_follow(old_epoch.danger(twin.now), Reason.EPOCH_BACKWARDS)


@pytest.mark.parametrize("epoch,seq", [(-1, 1), (2**31, 1), (0, -1), (0, 2**63)])
def test_epoch_and_seq_out_of_range_are_refused(twin, epoch, seq):
    claim = twin.src["cam1"].danger(twin.now, epoch=epoch, seq=seq)
    twin.reject_then_follow(claim, Reason.BOUNDS, 2)


# --- kind, schema, version (C1) -----------------------------------------------------------------------------------
@pytest.mark.parametrize("source,kind,body", [
    ("cam1", "tags", {"tags": []}),
    ("cam1", "people_count", {"count": 3}),
    ("cam1", "machine_state", {"position": [1.0, 0.0], "heading_rad": 0.0, "velocity": [0.0, 0.0],
                                  "yaw_rate_rps": 0.0}),
    ("tag1", "objects", None),
    ("gate1", "objects", None),
    ("cam1", "bogus", None),
])
def test_a_kind_the_source_does_not_send_is_refused(twin, source, kind, body):
    s = twin.src[source]
    danger = body if body is not None else twin.src["cam1"].danger_body()
    claim = wire.seal(wire.envelope(kind, source, 0, s.seq + 1, twin.now, danger), s.mode, s.key)
    twin.reject_then_follow(claim, Reason.WRONG_KIND, 2)


@pytest.mark.parametrize("field,value,reason", [
    ("schema", "safeconfirm.claim.v2", Reason.SCHEMA),
    ("schema", None, Reason.SCHEMA),
    ("version", 2, Reason.VERSION),
    ("version", 0, Reason.VERSION),
    ("version", True, Reason.VERSION),
    ("version", 1.0, Reason.VERSION),
    ("version", "1", Reason.VERSION),
])
def test_schema_and_version_must_be_exact(twin, field, value, reason):
    claim = twin.src["cam1"].raw(twin.now, twin.src["cam1"].danger_body())
    claim[field] = value
    twin.reject_then_follow(wire.seal(claim, "crc32"), reason, 2)


@pytest.mark.parametrize("field", ["schema", "version", "kind", "epoch", "seq", "t_ns", "body"])
def test_a_missing_envelope_field_is_refused(twin, field):
    claim = twin.src["cam1"].raw(twin.now, twin.src["cam1"].danger_body())
    del claim[field]
    twin.reject_then_follow(wire.seal(claim, "crc32"), None, 2)


# --- numbers: NaN, Infinity, booleans (C1) -----------------------------------------------------------------------
NON_NUMBERS = {"nan": math.nan, "inf": math.inf, "-inf": -math.inf}


@pytest.mark.parametrize("name", sorted(NON_NUMBERS))
@pytest.mark.parametrize("path", [("body", "objects", 0, "footprint", 0, 0), ("body", "objects", 0, "radius"),
                                  ("body", "objects", 0, "velocity", 1)])
def test_nan_and_infinity_are_refused_on_an_unauthenticated_source(twin, name, path):
    det = twin.src["det0"]
    claim = flipped(det.danger(twin.now), path, NON_NUMBERS[name])
    twin.reject_then_follow(claim, {Reason.BOUNDS, Reason.SCHEMA}, 2)


@pytest.mark.parametrize("name", sorted(NON_NUMBERS))
def test_nan_in_a_sealed_claim_is_refused(twin, name):
    """A claim holding NaN has no canonical JSON: it cannot carry a valid crc, whatever it says."""
    claim = flipped(twin.src["cam1"].danger(twin.now), ("body", "objects", 0, "radius"), NON_NUMBERS[name])
    twin.reject_then_follow(claim, {Reason.BOUNDS, Reason.SCHEMA, Reason.CRC_MISMATCH}, 2)


@pytest.mark.parametrize("path", [("seq",), ("epoch",), ("t_ns",), ("body", "objects", 0, "radius"),
                                  ("body", "objects", 0, "footprint", 0, 0), ("body", "objects", 0, "velocity", 0)])
def test_a_boolean_is_not_a_number(twin, path):
    s = twin.src["det0"]
    claim = flipped(s.danger(twin.now), path, True)
    twin.reject_then_follow(claim, Reason.SCHEMA, 2)


def test_a_boolean_people_count_is_not_a_number(twin):
    gate = twin.src["gate1"]
    twin.reject_then_follow(gate.claim(twin.now, {"count": True, "rezero": False}), Reason.SCHEMA, 2)


def test_a_boolean_field_must_be_a_boolean(twin):
    det = twin.src["det0"]
    claim = flipped(det.danger(twin.now), ("body", "objects", 0, "human_evidence"), 1)
    twin.reject_then_follow(claim, Reason.SCHEMA, 2)


# --- bounds (C1) ---------------------------------------------------------------------------------------------------
@pytest.mark.parametrize("path,value", [
    (("body", "objects", 0, "footprint", 0, 0), 6.5),        # the floor ends at x = 6
    (("body", "objects", 0, "footprint", 0, 1), -7.0),
    (("body", "objects", 0, "footprint", 0, 0), 1e308),
    (("body", "objects", 0, "radius"), -0.1),
    (("body", "objects", 0, "radius"), 5.5),                 # max_radius_m = 5
    (("body", "objects", 0, "velocity"), [10.5, 0.0]),       # max_object_speed_mps = 10
    (("body", "objects", 0, "velocity"), [8.0, 8.0]),        # each component fine, magnitude 11.3 m/s
    (("body", "objects", 0, "velocity"), [1.0]),
    (("body", "objects", 0, "footprint"), []),
    (("body", "objects", 0, "footprint", 0), [1.0, 0.0, 0.0]),
    (("body", "objects", 0, "id"), ""),
    (("body", "objects", 0, "id"), "x" * 65),
])
def test_out_of_bounds_values_are_refused(twin, path, value):
    claim = flipped(twin.src["cam1"].raw(twin.now, twin.src["cam1"].danger_body()), path, value)
    twin.reject_then_follow(wire.seal(claim, "crc32"), Reason.BOUNDS, 2)


def test_too_many_objects_are_refused(twin):
    cam = twin.src["cam1"]
    body = cam.danger_body()
    body["objects"] = [person_at(1.0 + i * 0.5, f"p{i}") for i in range(twin.cfg.limits.max_objects + 1)]
    twin.reject_then_follow(cam.claim(twin.now, body), Reason.BOUNDS)


def test_the_object_limit_itself_is_accepted():
    twin = Twin().start()
    cam = twin.src["cam1"]
    body = cam.clear_body()
    body["objects"] = [person_at(5.0, f"p{i}", y=-4.0 + i) for i in range(twin.cfg.limits.max_objects)]
    assert twin.feed(cam.claim(twin.now, body)).accepted


def test_too_many_footprint_points_are_refused(twin):
    cam = twin.src["cam1"]
    body = cam.danger_body()
    n = twin.cfg.limits.max_points + 1
    body["objects"][0]["footprint"] = [[1.0 + 0.3 * math.cos(2 * math.pi * k / n), 0.3 * math.sin(2 * math.pi * k / n)]
                                       for k in range(n)]
    twin.reject_then_follow(cam.claim(twin.now, body), Reason.BOUNDS)


def test_a_people_count_beyond_the_limit_is_refused(twin):
    gate = twin.src["gate1"]
    twin.reject_then_follow(gate.claim(twin.now, {"count": twin.cfg.limits.max_people + 1}), Reason.BOUNDS)
    twin.reject_then_follow(gate.claim(twin.now, {"count": -1}), Reason.BOUNDS, 2)


@pytest.mark.parametrize("dispersion", [0.0, -0.1, 11.0])
def test_a_tag_dispersion_out_of_bounds_is_refused(twin, dispersion):
    tags = twin.src["tag1"]
    body = {"tags": [{"tag": "T-1", "position": [1.0, 0.0], "dispersion": dispersion}]}
    twin.reject_then_follow(tags.claim(twin.now, body), Reason.BOUNDS, 2)


# --- bitsets (C1, V1) ---------------------------------------------------------------------------------------------
def test_bitsets_must_be_lowercase_hex_inside_the_grid(twin):
    cam = twin.src["cam1"]
    ncells = twin.cfg.grid.ncells
    too_wide = [format(1 << ncells, "x"), format(twin.cfg.grid.full_mask, "x") + "0"]
    for coverage in ["xyz", "FF", "0x1f", "", "-1", *too_wide]:
        body = cam.clear_body()
        body["coverage"] = coverage
        twin.reject_then_follow(cam.claim(twin.now, body), Reason.BOUNDS, 1)
    body = cam.clear_body()
    body["coverage"] = 5                                   # an int, not the wire form
    twin.reject_then_follow(cam.claim(twin.now, body), Reason.SCHEMA, 1)
    body["coverage"] = twin.cfg.grid.full_mask             # and one beyond 2^53: refused before it is converted (C4)
    twin.reject_then_follow(dict(cam.raw(twin.now, body), crc32="00000000"), Reason.BOUNDS, 1)


def test_a_coverage_that_drops_one_bit_beyond_the_grid_is_refused():
    """Exactly the first index past ncols * nrows."""
    cfg = cell()
    assert cfg.grid.ncells == cfg.grid.ncols * cfg.grid.nrows == 48 * 48
    twin = Twin(cfg).start()
    cam = twin.src["cam1"]
    body = cam.clear_body()
    body["coverage"] = format(cfg.grid.full_mask | (1 << cfg.grid.ncells), "x")
    twin.reject_then_follow(cam.claim(twin.now, body), Reason.BOUNDS)


def test_object_cells_outside_the_coverage_are_refused(twin):
    cam = twin.src["cam1"]
    grid = twin.cfg.grid
    body = cam.danger_body()
    here = grid.cell_index(1.1, 0.0)
    body["coverage"] = format_mask(grid.full_mask & ~(1 << here))
    body["objects"][0]["cells"] = format_mask(1 << here)
    twin.reject_then_follow(cam.claim(twin.now, body), Reason.BOUNDS)


def test_object_cells_beyond_the_grid_are_refused(twin):
    cam = twin.src["cam1"]
    body = cam.danger_body()
    body["objects"][0]["cells"] = format(1 << twin.cfg.grid.ncells, "x")
    twin.reject_then_follow(cam.claim(twin.now, body), Reason.BOUNDS)


# --- unknown fields anywhere (C1) ----------------------------------------------------------------------------------
@pytest.mark.parametrize("source,path", [
    ("cam1", ()),
    ("cam1", ("body",)),
    ("cam1", ("body", "objects", 0)),
    ("tag1", ("body",)),
    ("gate1", ("body",)),
])
def test_an_unknown_field_is_refused(twin, source, path):
    s = twin.src[source]
    body = s.danger_body()
    if source == "tag1":
        body = {"tags": [{"tag": "T-1", "position": [1.0, 0.0], "dispersion": 0.1}]}
    claim = s.raw(twin.now, body)
    node = claim
    for key in path:
        node = node[key]
    node["override"] = "SAFE"
    twin.reject_then_follow(wire.seal(claim, s.mode, s.key), Reason.SCHEMA, 2)


def test_an_unknown_field_in_a_tag_reading_is_refused(twin):
    s = twin.src["tag1"]
    body = {"tags": [{"tag": "T-1", "position": [1.0, 0.0], "dispersion": 0.1, "trusted": True}]}
    twin.reject_then_follow(s.claim(twin.now, body), Reason.SCHEMA, 2)


def test_an_unknown_meta_field_is_refused(twin):
    """docs/WIRE_FORMAT.md: meta holds processing_ns, adapter and frame; unknown fields anywhere are rejected."""
    claim = twin.src["cam1"].raw(twin.now, twin.src["cam1"].danger_body())
    claim["meta"] = {"adapter": "depth", "override": "SAFE"}
    twin.reject_then_follow(wire.seal(claim, "crc32"), Reason.SCHEMA, 2)


def test_documented_meta_fields_are_accepted():
    twin = Twin().start()
    cam = twin.src["cam1"]
    claim = cam.raw(twin.now)
    claim["meta"] = {"processing_ns": 12_000_000, "adapter": "depth_change", "frame": 42}
    assert twin.feed(wire.seal(claim, "crc32")).accepted


@pytest.mark.parametrize("meta", [{"processing_ns": -1}, {"processing_ns": 1.5}, {"adapter": "x" * 1000},
                                  {"frame": [1, 2]}, "meta", {"frame": math.nan}])
def test_malformed_meta_is_refused(twin, meta):
    claim = twin.src["det0"].raw(twin.now, twin.src["det0"].danger_body())
    claim["meta"] = meta
    twin.reject_then_follow(claim, {Reason.SCHEMA, Reason.BOUNDS}, 2)


def test_a_repeated_object_id_is_refused(twin):
    cam = twin.src["cam1"]
    body = cam.danger_body()
    body["objects"].append(person_at(2.0, "p1"))
    twin.reject_then_follow(cam.claim(twin.now, body), Reason.SCHEMA)


def test_an_unknown_object_class_is_refused(twin):
    cam = twin.src["cam1"]
    body = cam.danger_body()
    body["objects"][0]["class"] = "ghost"
    twin.reject_then_follow(cam.claim(twin.now, body), Reason.SCHEMA)


# --- not a claim at all (C1) ---------------------------------------------------------------------------------------
@pytest.mark.parametrize("junk", [None, [], "claim", 42, 3.5, b"{}", True, ("schema", "version"), {1, 2}])
def test_non_dict_input_is_not_a_claim(twin, junk):
    twin.reject_then_follow(junk, Reason.NOT_A_CLAIM, 2)


def test_a_json_text_of_a_valid_claim_is_not_a_claim(twin):
    import json
    twin.reject_then_follow(json.dumps(twin.src["cam1"].danger(twin.now)), Reason.NOT_A_CLAIM, 2)


# --- submit never raises; junk is lost, never believed (C1, E2) ----------------------------------------------------
json_scalars = (st.none() | st.booleans() | st.integers(min_value=-(2**70), max_value=2**70)
                | st.floats(allow_nan=True, allow_infinity=True) | st.text(max_size=12))
json_values = st.recursive(json_scalars, lambda inner: st.lists(inner, max_size=4)
                           | st.dictionaries(st.text(max_size=8), inner, max_size=4), max_leaves=12)
odd_keys = st.one_of(st.text(max_size=8), st.integers(), st.none(), st.tuples(st.integers()))

_STARTED: Twin | None = None


def started_twin() -> Twin:
    """One started pair, copied for each example (fast, and every example starts from the same SAFE cell)."""
    global _STARTED
    if _STARTED is None:
        _STARTED = Twin().start()
    return copy.deepcopy(_STARTED)


@settings(max_examples=150, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(junk=json_values | st.dictionaries(odd_keys, json_values, max_size=5))
def test_random_junk_never_raises_and_is_lost(junk):
    twin = started_twin()
    verdict = twin.a.submit(junk, twin.now)
    assert isinstance(verdict, Verdict) and not verdict.accepted
    assert verdict.reason != Reason.INTERNAL_ERROR, verdict
    twin.follow(2)


def _paths(node, prefix=()):
    yield prefix
    if isinstance(node, dict):
        for k, v in node.items():
            yield from _paths(v, prefix + (k,))
    elif isinstance(node, list):
        for i, v in enumerate(node):
            yield from _paths(v, prefix + (i,))


@settings(max_examples=250, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(data=st.data())
def test_a_mutated_claim_never_raises_and_is_either_valid_or_lost(data):
    """Take a well-formed dangerous claim of any source, replace, drop or add one field anywhere, reseal or not.
    The arbiter must answer with a Verdict; when it refuses, both twins live on identically."""
    twin = started_twin()
    name = data.draw(st.sampled_from(sorted(twin.src)), label="source")
    s = twin.src[name]
    body = s.danger_body() if name != "gate1" else {"count": 0, "rezero": False}
    claim = s.raw(twin.now, body)
    paths = [p for p in _paths(claim) if p]
    path = data.draw(st.sampled_from(paths), label="path")
    parent = claim
    for key in path[:-1]:
        parent = parent[key]
    action = data.draw(st.sampled_from(["replace", "drop", "add"]), label="action")
    if action == "replace":
        parent[path[-1]] = data.draw(json_values, label="value")
    elif action == "drop":
        del parent[path[-1]]
    elif isinstance(parent, dict):
        parent[data.draw(st.text(min_size=1, max_size=8), label="key")] = data.draw(json_values, label="value")
    else:
        parent.append(data.draw(json_values, label="value"))
    if data.draw(st.booleans(), label="reseal"):
        try:
            claim = wire.seal(claim, s.mode, s.key)
        except (TypeError, ValueError):
            pass          # not representable as canonical JSON: sent unsealed
    verdict = twin.a.submit(claim, twin.now)
    assert isinstance(verdict, Verdict)
    assert verdict.reason != Reason.INTERNAL_ERROR, verdict
    if not verdict.accepted:
        twin.follow(2)
