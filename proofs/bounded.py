"""Kernel functions checked over every class of their input (DESIGN §4: where a judgement cannot move into the step).

Each check calls the running kernel function on every member of a finite set of inputs and compares it with the
requirement's words. Where the function's domain is itself finite the check is exhaustive (``proved (code)``);
where it is not, the set covers every class the function distinguishes, and the bound is argued in docs/PROOFS.md
§4 (``proved (bounded)``).

* ``E1.energy_only_in_safe_or_warn`` (exhaustive): ``Severity.energy`` for each of the four states; a decision's
  energy is read from it.
* ``T1.laxer_matrix_refused`` (exhaustive over single-entry weakenings): ``validate_tables`` refuses every
  profile's default matrix with any one entry lowered to any lower severity, and accepts the defaults.
* ``C3.seal_checked_on_every_kind`` (bounded): ``kernel.validate.check_claim`` for every claim kind, every integrity
  mode the configuration accepts for the role sending it, and every class of seal ``_check_integrity``
  distinguishes: the right seal; a claim changed after sealing (corruption); one character of the seal changed;
  the seal missing (integrity field deleted); another mode's field; both fields; a malformed seal; an hmac
  computed with another key (masquerade). Only the right seal (and, with integrity "none", an unsealed claim)
  is accepted; and on ``Arbiter.submit`` (C1), each refused claim leaves what follows exactly as if it had been
  lost: a twin arbiter that never saw it gives the same verdict to the next claim and the same decision.
* ``C3.sequence_and_delay_refused`` (bounded): ``_check_sequence`` and ``_check_time`` with every comparison they
  make at, just below and just above its boundary (epoch, seq and sampling time against the last accepted claim;
  the stamp against now + skew; the age on arrival against the TTL); and ``check_claim`` end to end, with one claim
  wrong in each way the envelope is checked (C1) and each of those refusals, each with its reason.
* ``T1.layer_pairs_by_definition`` (bounded): ``kernel.abstract.layer_pairs`` through ``abstract()``: in the zones
  profile against the exact circle test on the DESIGN §7 cell (a body meeting a zone's disc is reported there, one
  more than a grid cell away is not, and only object layer 0 exists); in the blockade profile, on the bundled AGV
  cell at rest and driving, persons and unclassified objects with and without cells of their own give exactly the
  pairs of the definition computed pair by pair, without the function's short cuts; and T2 on ``MachineLayers``:
  whatever speed the AGV reports, its stop and warning layers reach seed 000 §2.4's distances at the speed SAFE
  permits (max(reported, permitted)).
* ``V1.unobserved_cells_by_brute_force`` (bounded): ``kernel.abstract.unknown_regions`` and ``region_pairs`` on the
  DESIGN §7 cell and the bundled AGV cell with cells left out of the coverage (the floor under the AGV among them):
  every cell wholly inside the watched area that no depth source observes is in an unknown region, whose unknown
  object meets every machine layer wholly holding one of its cells; and ``attribute_shadow`` on seed 001's
  trolley: of the occluded cells it reports, every one not wholly within envelope + allowance (its four corners,
  by brute force) that lies in the watched area is in an unobserved region.
* ``C4.configuration_refusals`` (bounded): ``CellConfig.from_toml`` for every source role x integrity mode x
  masquerade withdrawal (hmac for every role that can relax a decision, C4), every role configured not required
  (C2: count, depth and machine sources always required), every time of 0 (C2: never "disabled"), the speeds at
  and around each bound of 0 < warn <= safe <= 1 (S1), and a cell without ``[restart]`` (manual, S3).
* ``Z1.danger_zone_sized_by_iso13855`` (bounded): on each bundled zones cell, the kernel's S equals seed 001's
  eq. 1 with ΣT as in DESIGN §3, and a danger zone 1 cm short of S around the hazard is refused, 1 cm beyond it
  accepted.
"""
from __future__ import annotations

import time

KEYS = {"rtls": "11" * 16, "hog": "22" * 16, "gate": "33" * 16, "cam2": "44" * 16}
OTHER_KEY = bytes.fromhex("55" * 16)

CELL = '''schema_version = 1
name = "bounded-integrity"
profile = "zones"

[timing]
ttl_ms = 200
loss_timeout_ms = 1000
hold_ms = 1000
max_cycle_ms = 50
skew_ms = 10
output_latency_ms = 10
stopping_time_ms = 300
perception_delay_ms = 100

[speeds]
safe = 1.0
warn = 0.5

[cell]
floor = [-6.0, -6.0, 6.0, 6.0]
grid_resolution_m = 0.25
machine_position = [0.0, 0.0]

[approach]
kind = "horizontal"
height_mm = 0
K_mm_s = 1600
S_R_mm = 540
S_T_mm = 100
S_W_mm = 50

[[zones]]
name = "danger"
kind = "danger"
circle = [0.0, 0.0, 3.2]

[[zones]]
name = "warning"
kind = "warning"
circle = [0.0, 0.0, 4.5]

[[sources]]
id = "cam1"
role = "depth"
integrity = "crc32"
masquerade_withdrawn_reason = "bounded integrity check: a crc32 camera"

[[sources]]
id = "cam0"
role = "depth"
integrity = "none"
masquerade_withdrawn_reason = "bounded integrity check: an unsealed camera"
'''


def _hmac_source(ident: str, role: str) -> str:
    return f'\n[[sources]]\nid = "{ident}"\nrole = "{role}"\nintegrity = "hmac"\nkey_hex = "{KEYS[ident]}"\n'


def integrity_cell():
    from kernel.config import CellConfig
    return CellConfig.from_toml(CELL + _hmac_source("cam2", "depth") + _hmac_source("rtls", "rtls")
                                + _hmac_source("hog", "person_detector") + _hmac_source("gate", "gate"))


def machine_cell():
    """The bundled blockade cell carries the machine_state source (blockade needs exactly one)."""
    import glob
    import os
    from kernel.config import CellConfig
    here = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
    for path in sorted(glob.glob(os.path.join(here, "workcell", "cells", "*.toml"))):
        with open(path, encoding="utf-8") as f:
            cfg = CellConfig.from_toml(f.read())
        if any(s.kind == "machine_state" for s in cfg.sources):
            return cfg
    raise LookupError("no bundled cell with a machine_state source")


def claim_for(cfg, source, t_ns: int, seq: int = 1) -> dict:
    from kernel import wire
    from models.grid import format_mask
    if source.kind == "objects":
        return wire.objects_claim(source.id, 0, seq, t_ns, format_mask(cfg.grid.full_mask), [])
    if source.kind == "tags":
        return wire.tags_claim(source.id, 0, seq, t_ns, [])
    if source.kind == "people_count":
        return wire.people_count_claim(source.id, 0, seq, t_ns, 0)
    if source.kind == "machine_state":
        x, y = cfg.machine_position
        return wire.machine_state_claim(source.id, 0, seq, t_ns, x, y, 0.0, (0.0, 0.0))
    raise ValueError(source.kind)


def twin_problems(cfg, source, now: int) -> tuple[list[str], int]:
    """C1 on ``Arbiter.submit``: a rejected claim has exactly the effect of a lost one. Two arbiters get the same
    first claim; one of them also gets a rejected claim (every seal class, stating a later sequence number); both
    then get the same next claim and decide: their verdicts and decisions must be identical."""
    from kernel import Arbiter, wire
    problems, cases = [], 0
    first = wire.seal(claim_for(cfg, source, now - 3_000_000, 1), source.integrity, source.key)
    later = claim_for(cfg, source, now - 2_000_000, 5)
    following = wire.seal(claim_for(cfg, source, now - 1_000_000, 3), source.integrity, source.key)
    for label, raw, accept in seal_variants(later, source):
        if accept:
            continue
        cases += 1
        twin, tried = Arbiter(cfg), Arbiter(cfg)
        for arbiter in (twin, tried):
            arbiter.submit(first, now - 3_000_000)
        rejected = tried.submit(raw, now - 2_000_000)
        verdicts = [a.submit(following, now - 1_000_000) for a in (twin, tried)]
        decisions = [a.decide(now).canonical() for a in (twin, tried)]
        if rejected.accepted or verdicts[0] != verdicts[1] or decisions[0] != decisions[1]:
            problems.append(f"{source.kind} claim of {source.id} ({source.integrity}), {label}: the rejected claim "
                            f"changed what followed ({verdicts[1].reason.name} instead of {verdicts[0].reason.name})")
    return problems, cases


def _changed_body(claim: dict) -> dict:
    """The claim after sealing, with one value of its payload changed (corruption on the channel)."""
    out = dict(claim)
    out["seq"] = "2" if claim["seq"] != "2" else "3"
    return out


def _flip(text: str) -> str:
    return ("0" if text[0] != "0" else "1") + text[1:]


def seal_variants(claim: dict, source) -> list[tuple[str, dict, bool]]:
    """(class, claim, must be accepted) for every class of seal the integrity check distinguishes."""
    from kernel import wire
    mode, key = source.integrity, source.key
    other = "hmac" if mode != "hmac" else "crc32"
    right = wire.seal(claim, mode, key)
    out = [("right seal", right, True), ("changed after sealing", _changed_body(right), mode == "none"),
           ("unsealed", wire.seal(claim, "none"), mode == "none")]
    other_sealed = wire.seal(claim, other, OTHER_KEY)
    out.append((f"{other} field instead", other_sealed, False))
    both = dict(right, **{other: other_sealed[other]})
    out.append(("both fields", both, False))
    if mode != "none":
        out.append(("one character of the seal changed", dict(right, **{mode: _flip(right[mode])}), False))
        out.append(("malformed seal", dict(right, **{mode: right[mode] + "0"}), False))
        out.append(("seal not a string", dict(right, **{mode: 0}), False))
    if mode == "hmac":
        out.append(("hmac with another key (masquerade)", wire.seal(claim, "hmac", OTHER_KEY), False))
    return out


def seal_problems() -> tuple[list[str], int, set]:
    from kernel.validate import Rejection, check_claim
    problems, cases, covered = [], 0, set()
    now = 10_000_000_000
    for cfg in (integrity_cell(), machine_cell()):
        for source in cfg.sources:
            claim = claim_for(cfg, source, now - 1_000_000)
            for label, raw, accept in seal_variants(claim, source):
                cases += 1
                result = check_claim(raw, now, cfg, None)
                accepted = not isinstance(result, Rejection)
                if accepted != accept:
                    problems.append(f"{source.kind} claim of {source.id} ({source.integrity}), {label}: "
                                    f"{'accepted' if accepted else 'refused: ' + str(result)[:120]}")
            covered.add((source.kind, source.integrity))
            twins, n = twin_problems(cfg, source, now)
            problems += twins
            cases += n
    return problems, cases, covered


# Every (claim kind, integrity mode) pair the configuration accepts: relaxing roles (tags, person detectors,
# gates, machines) only with hmac (C4); objects from depth cameras with any mode.
ACCEPTED_PAIRS = {("objects", "none"), ("objects", "crc32"), ("objects", "hmac"), ("tags", "hmac"),
                  ("people_count", "hmac"), ("machine_state", "hmac")}


def _line(name: str, reqs: tuple, parts, detail, reach: str = "bounded") -> dict:
    """One proof line from its parts, each a function returning (problems, cases): proved when no part finds a
    problem. A part that raises fails the line (a broken check must fail, never pass). ``detail`` gets the case
    count of each part, in order (0 for a part that did not finish)."""
    t0 = time.perf_counter()
    problems, counts = [], []
    try:
        for part in parts:
            found, cases = part()
            problems += found
            counts.append(cases)
    except Exception as exc:
        problems.append(f"error: {exc!r}")
    counts += [0] * (len(parts) - len(counts))
    return {"name": name, "status": "failed" if problems else "proved", "seconds": time.perf_counter() - t0,
            "reqs": reqs, "reach": reach, "detail": detail(*counts), "failure": "\n".join(problems[:12])}


def check_seals() -> dict:
    t0 = time.perf_counter()
    try:
        problems, cases, covered = seal_problems()
    except Exception as exc:   # a broken check must fail, never pass
        problems, cases, covered = [f"error: {exc!r}"], 0, set()
    missing = sorted(ACCEPTED_PAIRS - covered)
    problems += [f"not covered: {kind} with {mode}" for kind, mode in missing]
    return {"name": "C3.seal_checked_on_every_kind", "status": "failed" if problems else "proved",
            "seconds": time.perf_counter() - t0, "reqs": ("C3", "C4", "C1"), "reach": "bounded",
            "detail": f"kernel.validate.check_claim, Arbiter.submit: {cases} claims, every kind x every accepted "
                      f"integrity mode x every seal class (corrupted, missing, foreign, malformed, masquerade); each "
                      f"refused one has the effect of a lost one (twin arbiter)  (C3, C1)",
            "failure": "\n".join(problems[:12])}


def sequence_and_time_problems() -> tuple[list[str], int]:
    """C3 (repetition, resequencing, delay, a claim from the future) on ``kernel.validate._check_sequence`` and
    ``_check_time``: every comparison they make, at, just below and just above its boundary."""
    from kernel.validate import SequenceMemory, _check_sequence, _check_time, _Reject
    from kernel.severity import Reason
    problems, cases = [], 0
    m_epoch, m_seq, m_t = 4, 40, 4_000
    for d_epoch in (-1, 0, 1):
        for d_seq in (-2, -1, 0, 1, 2):
            for d_t in (-1, 0, 1):
                for known in (False, True):
                    cases += 1
                    epoch, seq, t = m_epoch + d_epoch, m_seq + d_seq, m_t + d_t
                    memory = SequenceMemory(m_epoch, m_seq, m_t) if known else None
                    try:
                        _check_sequence(epoch, seq, t, memory)
                        passed = True
                    except _Reject:
                        passed = False
                    # DESIGN §3 "Claims": within an epoch seq strictly increases; the epoch never goes back; the
                    # sampling time strictly increases per source; a source's first claim passes.
                    expected = not known or ((d_epoch > 0 or (d_epoch == 0 and d_seq > 0)) and d_t > 0)
                    if passed != expected:
                        problems.append(f"sequence: epoch {d_epoch:+}, seq {d_seq:+}, t {d_t:+} after the last "
                                        f"accepted claim ({'known' if known else 'first claim'}): "
                                        f"{'passed' if passed else 'refused'}")
    cfg = integrity_cell()
    skew = cfg.timing.skew_ns
    now = 10_000_000_000
    for ttl in (1, 7, 200_000_000):
        offsets = {skew - 1, skew, skew + 1, 0, -1, 1, -ttl - 1, -ttl, -ttl + 1, -2 * ttl}
        for offset in sorted(offsets):
            cases += 1
            t = now + offset
            try:
                _check_time(t, now, ttl, cfg)
                verdict = "passed"
            except _Reject as refusal:
                verdict = {Reason.FUTURE_TIMESTAMP: "future", Reason.DELAYED: "delayed"}.get(refusal.reason, "other")
            # a stamp beyond now + skew is from the future; an age on arrival, now - min(t, now), of at least the
            # TTL is a delay; anything else passes
            expected = "future" if offset > skew else ("delayed" if now - min(t, now) >= ttl else "passed")
            if verdict != expected:
                problems.append(f"time: t = now {offset:+} ns, TTL {ttl} ns, skew {skew} ns: {verdict}, "
                                f"expected {expected}")
    return problems, cases


def envelope_problems() -> tuple[list[str], int]:
    """C1, C3 end to end on ``kernel.validate.check_claim``, the function the arbiter calls: one valid claim of the
    integrity cell's crc32 camera, and that claim with one thing wrong for each check the envelope passes through,
    each refused with the reason docs/WIRE_FORMAT.md gives it: not a JSON object, another schema, a version that is
    not the integer 1, a source not configured, a field not in the format, a kind the source does not send; and,
    after an accepted claim of epoch 4, seq 40, t 4 us, the same seq (repeated), a lower one (out of order), a lower
    epoch, an older or equal sampling time, a stamp beyond now + skew, an age on arrival of the TTL; objects that are
    not a list; object ids of the longest length (accepted), one longer, empty, or not text; and ``gap_of`` counting the sequence numbers skipped within an epoch (C3 "deletion")."""
    from kernel import wire
    from kernel.severity import Reason
    from kernel.validate import SequenceMemory, check_claim, gap_of
    from models.grid import format_mask
    cfg = integrity_cell()
    source = cfg.source("cam1")
    now, skew, ttl = 10_000_000_000, cfg.timing.skew_ns, source.ttl_ns or cfg.timing.ttl_ns
    cover = format_mask(cfg.grid.full_mask)

    def claim(epoch=4, seq=41, t=now - 1_000_000, **changes):
        raw = wire.objects_claim("cam1", epoch, seq, t, cover, [])
        raw.update(changes)
        return wire.seal(raw, "crc32")

    memory = SequenceMemory(4, 40, now - 2_000_000)
    cases = [("the valid claim", claim(), None),
             ("not a JSON object", [claim()], Reason.NOT_A_CLAIM),
             ("another schema", claim(schema="safeconfirm.other"), Reason.SCHEMA),
             ("version as text", claim(version="1"), Reason.VERSION),
             ("version 2", claim(version=2), Reason.VERSION),
             ("a source not configured", claim(source="cam9"), Reason.UNKNOWN_SOURCE),
             ("a field not in the format", claim(extra=1), Reason.SCHEMA),
             ("a kind the source does not send", claim(kind="tags"), Reason.WRONG_KIND),
             ("the same seq", claim(seq=40), Reason.SEQ_REPEATED),
             ("a lower seq", claim(seq=39), Reason.SEQ_OUT_OF_ORDER),
             ("a lower epoch", claim(epoch=3, seq=50), Reason.EPOCH_BACKWARDS),
             ("the same sampling time", claim(t=now - 2_000_000), Reason.TIME_BACKWARDS),
             ("a stamp beyond now + skew", claim(t=now + skew + 1), Reason.FUTURE_TIMESTAMP),
             ("an age on arrival of the TTL", claim(t=now - ttl), Reason.DELAYED)]
    longest = cfg.limits.max_id_len
    for what, ident, reason in (("an object id of the longest length", "o" * longest, None),
                                ("an object id one longer", "o" * (longest + 1), Reason.BOUNDS),
                                ("an empty object id", "", Reason.BOUNDS), ("an object id that is a number", 7,
                                                                             Reason.SCHEMA)):
        entry = wire.object_entry("o", [[1.0, 1.0]], "unknown", radius=0.1)
        entry["id"] = ident
        raw = wire.objects_claim("cam1", 4, 41, now - 1_000_000, cover, [entry])
        cases.append((what, wire.seal(raw, "crc32"), reason))
    not_a_list = claim()
    not_a_list["body"]["objects"] = {"o": 1}
    cases.append(("objects that are not a list", wire.seal({k: v for k, v in not_a_list.items() if k != "crc32"},
                                                            "crc32"), Reason.SCHEMA))
    problems = []
    refusal = check_claim(cases[-1][1], now, cfg, memory)
    if "must be a list" not in getattr(refusal, "detail", ""):      # C1: the refusal names what is wrong
        problems.append(f"check_claim, objects that are not a list: {refusal!r} does not say they must be a list")
    for what, raw, reason in cases:
        verdict = check_claim(raw, now, cfg, memory)
        got = getattr(verdict, "reason", None)
        if got != reason:
            problems.append(f"check_claim, {what}: {got.name if got else 'accepted'}, expected "
                            f"{reason.name if reason else 'accepted'}")
    # C3 "deletion": the sequence numbers skipped within an epoch are counted (logged, never fatal by themselves)
    for what, raw, mem, skipped in (("the next seq", claim(seq=41), memory, 0), ("seq 45 after 40", claim(seq=45),
                                     memory, 4), ("a new epoch", claim(epoch=5, seq=1), memory, 0),
                                    ("a first claim", claim(seq=45), None, 0)):
        accepted = check_claim(raw, now, cfg, mem)
        counted = gap_of(accepted, mem) if not hasattr(accepted, "reason") else None
        if counted != skipped:
            problems.append(f"gap_of, {what}: {counted} skipped, expected {skipped}")
    return problems, len(cases) + 4


def check_sequence_and_time() -> dict:
    return _line("C3.sequence_and_delay_refused", ("C3", "C1"), (sequence_and_time_problems, envelope_problems),
                 lambda *n: f"kernel.validate._check_sequence, _check_time, and check_claim end to end: {sum(n)} "
                            f"cases, every comparison at and around its boundary: repetition, resequencing, time going "
                            f"back, future, delay; each envelope check with its reason  (C3, C1)")


EVENTS = [("decide", d, None) for d in (-1, 0, 1)] + [("reset", d, level) for level in (True, False)
                                                        for d in (-1, 0, 1)]


def arbiter_problems(max_events: int = 3) -> tuple[list[str], int]:
    """M1, S2, W1 on the arbiter's own memories, which the step proofs take as given: every sequence of up to
    ``max_events`` calls (decide, or the reset input pressed or released, each at the largest now seen so far -1, +0
    or +1), then a decide. At every decide, what the arbiter hands to ``kernel.step`` must be what DESIGN says:
    the clock fault raised iff some call's now since the previous decide went backwards (M1); a reset edge iff
    the input went from released to pressed since then, at a now that did not go backwards (S2); the reset's clock
    check passed iff now is past the largest now seen before the latest clock fault (M1, S2); and every decision
    valid until now + max_cycle (W1)."""
    import itertools
    from kernel import Arbiter
    from kernel import arbiter as arbiter_module
    from kernel.severity import Severity
    cfg = integrity_cell()
    base, handed = 10_000_000_000, []
    real_step = arbiter_module.step

    def recording_step(machine, facts, timing, tables, limits):
        handed.append((facts.clock_fault, timing.reset_edge, timing.reset_clock_ok))
        return real_step(machine, facts, timing, tables, limits)
    problems, cases = [], 0
    arbiter_module.step = recording_step
    try:
        for n in range(max_events + 1):
            for events in itertools.product(EVENTS, repeat=n):
                cases += 1
                events = events + (("decide", 1, None),)
                arbiter = Arbiter(cfg)
                max_now, level, edge, fault, high_water = None, False, False, False, None
                for i, (kind, offset, pressed) in enumerate(events):
                    now = (base if max_now is None else max_now) + offset
                    backwards = max_now is not None and now < max_now
                    if backwards:
                        fault, high_water = True, max_now
                    else:
                        max_now = now
                    if kind == "reset":
                        arbiter.set_reset_input(pressed, now)
                        if not backwards:
                            edge = edge or (pressed and not level)
                            level = pressed
                        continue
                    handed.clear()
                    decision = arbiter.decide(now)
                    expected = (fault, edge, high_water is None or now > high_water)
                    where = f"{[(k, o, p) for k, o, p in events[:i + 1]]}"
                    if handed != [expected]:
                        problems.append(f"{where}: handed (clock fault, reset edge, reset clock ok) = "
                                        f"{handed}, expected {expected}")
                    if decision.valid_until != now + cfg.timing.max_cycle_ns:
                        problems.append(f"{where}: valid until now + {decision.valid_until - now} ns")
                    if fault and decision.state != Severity.INTERLOCK:
                        problems.append(f"{where}: a clock fault gives {decision.state.name}")
                    edge, fault = False, False
    finally:
        arbiter_module.step = real_step
    return problems, cases


def rezero_problems() -> tuple[list[str], int]:
    """F2 on ``Arbiter._accept``: a people count is re-zeroed only when the latest decide saw the cell observed
    empty: no decide yet, a person in the cell, part of the floor unobserved, and the cell observed empty."""
    from kernel import Arbiter, wire
    from models.grid import format_mask
    cfg = integrity_cell()
    cam = next(s for s in cfg.sources if s.id == "cam1")
    gate = next(s for s in cfg.sources if s.role == "gate")
    now = 10_000_000_000
    full = cfg.grid.full_mask
    half = full >> (cfg.grid.ncells // 2)          # the lower half of the cells only
    person = wire.object_entry("p1", [[1.0, 1.0]], "human", radius=0.25)
    scenes = {"no decide yet": None, "a person in the cell": (full, [person]),
              "part of the cell unobserved": (half, []), "the cell observed empty": (full, [])}
    problems = []
    for label, scene in scenes.items():
        arbiter = Arbiter(cfg)
        if scene is not None:
            mask, objects = scene
            arbiter.submit(wire.seal(wire.objects_claim(cam.id, 0, 1, now - 2_000_000, format_mask(mask), objects),
                                     "crc32"), now - 2_000_000)
            arbiter.decide(now - 1_000_000)
        claim = wire.seal(wire.people_count_claim(gate.id, 0, 1, now - 500_000, 0, rezero=True), "hmac", gate.key)
        verdict = arbiter.submit(claim, now)
        if verdict.accepted != (label == "the cell observed empty"):
            problems.append(f"re-zeroing with {label}: {'accepted' if verdict.accepted else verdict.reason.name}")
        elif verdict.accepted and "re-zeroed" not in verdict.detail:
            # A1: the audit log shows the re-zero (the verdict's detail is what it records)
            problems.append(f"an accepted re-zero's verdict says {verdict.detail!r}, not that the count was re-zeroed")
    return problems, len(scenes)


def internal_error_problems() -> tuple[list[str], int]:
    """E2 on ``Arbiter.decide``: whatever the step raises (every built-in exception class, standing for an error
    inside the kernel), decide() returns a decision, INTERLOCK without energy, and the arbiter still decides
    (latched until a reset) once the cause is gone."""
    import builtins
    from kernel import Arbiter
    from kernel import arbiter as arbiter_module
    from kernel.severity import Severity
    cfg = integrity_cell()
    classes = sorted({c for c in vars(builtins).values() if isinstance(c, type) and issubclass(c, Exception)
                      and not issubclass(c, (Warning, StopIteration, StopAsyncIteration))}, key=lambda c: c.__name__)
    real_step = arbiter_module.step
    problems = []
    for cls in classes:
        def failing_step(*args, _cls=cls):
            raise _cls("planted by the E2 check")
        arbiter = Arbiter(cfg)
        arbiter_module.step = failing_step
        try:
            decision = arbiter.decide(10_000_000_000)
        except BaseException as exc:   # decide() must never raise
            problems.append(f"{cls.__name__} from the step escaped decide(): {exc!r}")
            continue
        finally:
            arbiter_module.step = real_step
        after = arbiter.decide(10_001_000_000)
        if decision.state != Severity.INTERLOCK or decision.energy or after.state != Severity.INTERLOCK:
            problems.append(f"{cls.__name__} from the step gives {decision.state.name} (energy {decision.energy}), "
                            f"then {after.state.name}")
    return problems, len(classes)


def safe_arbiter():
    """(arbiter, config, now): a real arbiter on the DESIGN §7 cell driven along its timeline (proofs/traces.py)
    to its first SAFE decision, the camera's last sampling time and seq."""
    from kernel.severity import Severity
    from proofs import traces
    cfg = traces.design7_config()
    for arbiter, seq, now, kind, item in traces.play(traces.worked_timeline(), cfg):
        if kind == "decision" and item.state == Severity.SAFE:
            return arbiter, cfg, now, seq
    raise AssertionError("the DESIGN §7 timeline never reaches SAFE")


def submit_problems() -> tuple[list[str], int]:
    """C1, C3, M1, E2 on ``Arbiter.submit``, end to end on a real arbiter of the DESIGN §7 cell (in SAFE): a claim
    the validator refuses is refused with the validator's reason and not kept; an accepted claim is kept as the
    source's newest, so sending it again is refused as repeated, and a claim after a skipped seq reports the gap;
    whatever the validator raises, submit refuses the claim with INTERNAL_ERROR instead of raising. A1: the gap is
    counted per source, and only a higher epoch is reported as re-basing the sequence. (Clock faults:
    ``clock_fault_reset_problems``; the reset input: ``reset_input_problems``.)"""
    from kernel import arbiter as arbiter_module
    from kernel.severity import Reason, Severity
    from proofs import traces
    arbiter, cfg, now, seq = safe_arbiter()
    t = (now // traces.MS) * traces.MS
    problems, cases = [], []

    def expect(what, verdict, accepted, reason=None, gap=None):
        cases.append(what)
        if verdict.accepted != accepted or (reason is not None and verdict.reason != reason) or \
                (gap is not None and verdict.gap != gap):
            problems.append(f"submit, {what}: accepted {verdict.accepted}, {verdict.reason.name}, gap {verdict.gap}")

    first = traces.camera_claim(cfg, seq + 1, t)
    expect("a fresh claim", arbiter.submit(first, now + 1), True, Reason.ACCEPTED, 0)
    expect("the same claim again", arbiter.submit(first, now + 2), False, Reason.SEQ_REPEATED)
    corrupted = dict(first, crc32="00000000")
    expect("a corrupted claim", arbiter.submit(corrupted, now + 3), False, Reason.CRC_MISMATCH)
    gaps_before = arbiter.sequence_gaps().get(first["source"], 0)
    expect("three seqs skipped", arbiter.submit(traces.camera_claim(cfg, seq + 5, t + 1), now + 4), True,
           Reason.ACCEPTED, 3)
    cases.append("the gap counted")
    if arbiter.sequence_gaps().get(first["source"], 0) != gaps_before + 3:
        problems.append(f"submit, three seqs skipped: the source's gap count went from {gaps_before} to "
                        f"{arbiter.sequence_gaps().get(first['source'], 0)}, not up by 3")
    # A1: only a higher epoch is reported as re-basing the sequence (the audit log records the verdict's detail)
    same = arbiter.submit(traces.camera_claim(cfg, seq + 6, t + 2), now + 4)
    expect("the next seq of the same epoch", same, True, Reason.ACCEPTED, 0)
    if "epoch" in same.detail:
        problems.append(f"submit, the next seq of the same epoch: the verdict says {same.detail!r}")
    real_check = arbiter_module.check_claim
    for cls in (ValueError, KeyError, TypeError, RecursionError):
        def failing(*args, _cls=cls):
            raise _cls("planted by the submit check")
        arbiter_module.check_claim = failing
        try:
            verdict = arbiter.submit(traces.camera_claim(cfg, seq + 7, t + 3), now + 5)
        except BaseException as exc:
            problems.append(f"{cls.__name__} from the validator escaped submit(): {exc!r}")
            continue
        finally:
            arbiter_module.check_claim = real_check
        expect(f"{cls.__name__} from the validator", verdict, False, Reason.INTERNAL_ERROR)
    if arbiter.decide(now + 6).state != Severity.SAFE:
        problems.append("after claims refused by the validator, a decide in time leaves SAFE")
    return problems, len(cases)


def _press_reset(arbiter, now: int):
    """Release and press the reset button at ``now``, then decide at ``now`` (a fresh FALSE -> TRUE edge)."""
    arbiter.set_reset_input(False, now)
    arbiter.set_reset_input(True, now)
    return arbiter.decide(now)


def clock_fault_reset_problems() -> tuple[list[str], int]:
    """M1, S2 on ``Arbiter.submit`` and ``decide`` from SAFE on the DESIGN §7 cell: a now before the largest seen (by a
    submit alone), or one that is not an int, in a submit or a decide, is a clock fault: the claim is refused with
    its own reason, the next decide latches INTERLOCK naming it (a decide with a now that is not an int names
    CLOCK_NOT_INTEGER and is stamped with the largest now seen), and a reset at the largest now seen before the fault
    is refused, also once the fault has been decided; one after it is accepted (INTERLOCK -> STOP). A float beyond
    the ints seen is no time at all, so it must not become the largest now seen."""
    from kernel.severity import Reason, Severity
    from proofs import traces
    problems, cases = [], 0
    clock = (Reason.CLOCK_BACKWARDS, Reason.CLOCK_NOT_INTEGER)   # the latch names a clock fault
    for what, late, reason in (("a now before the largest seen by a submit", -1, Reason.CLOCK_BACKWARDS),
                               ("a now that is not an int", 1.5, Reason.CLOCK_NOT_INTEGER)):
        arbiter, cfg, now, seq = safe_arbiter()
        t = (now // traces.MS) * traces.MS
        fresh = arbiter.submit(traces.camera_claim(cfg, seq + 1, t), now + 2)
        faulty = arbiter.submit(traces.camera_claim(cfg, seq + 2, t + 1), now + 2 + late)
        if not fresh.accepted or faulty.accepted or faulty.reason != reason:
            problems.append(f"{what} in submit: a fresh claim {fresh.reason.name}, then {faulty.reason.name}, not "
                            f"ACCEPTED then {reason.name}")
        arbiter.set_reset_input(True, now + 2)
        held = arbiter.decide(now + 2)
        at_high_water, released = _press_reset(arbiter, now + 2), _press_reset(arbiter, now + 3)
        cases += 4
        if held.state != Severity.INTERLOCK or not any(r.reason in clock for r in held.reasons):
            problems.append(f"{what} in submit: the next decide, with a reset at the largest now seen, is "
                            f"{held.state.name} {[r.reason.name for r in held.reasons]}, not INTERLOCK for a clock "
                            f"fault")
        if at_high_water.state != Severity.INTERLOCK:
            problems.append(f"{what} in submit: once decided, a reset at the largest now seen before the fault "
                            f"gives {at_high_water.state.name}, not INTERLOCK")
        if released.state != Severity.STOP:
            problems.append(f"{what} in submit: a reset after the largest now seen gives {released.state.name}, "
                            f"not STOP")
    arbiter, cfg, now, seq = safe_arbiter()
    odd = arbiter.decide(float(now + 1))
    if odd.state != Severity.INTERLOCK or [r.reason for r in odd.reasons] != [Reason.CLOCK_NOT_INTEGER] \
            or odd.now != now:
        problems.append(f"decide({float(now + 1)!r}) after a decide at {now}: {odd.state.name} "
                        f"{[r.reason.name for r in odd.reasons]} stamped {odd.now}, not INTERLOCK for "
                        f"CLOCK_NOT_INTEGER stamped {now}")
    for at, want in ((now, Severity.INTERLOCK), (now + 1, Severity.STOP)):
        got = _press_reset(arbiter, at)
        if got.state != want:
            problems.append(f"after a decide with a now that is not an int, a reset {at - now} ns after the largest "
                            f"now seen gives {got.state.name}, not {want.name}")
    return problems, cases + 3


def reset_input_problems() -> tuple[list[str], int]:
    """S2, E2 on ``Arbiter.set_reset_input``: it says whether it registered an edge (FALSE -> TRUE only), and an
    error inside it fails towards INTERLOCK at the next decide instead of being lost."""
    from kernel.severity import Severity
    problems = []
    arbiter, cfg, now, seq = safe_arbiter()
    edges = [arbiter.set_reset_input(level, now) for level in (True, True, False, True)]
    if edges != [True, False, False, True]:
        problems.append(f"set_reset_input(TRUE, TRUE, FALSE, TRUE) returned {edges}, not [True, False, False, True]")

    def broken_clock(_now):
        raise RuntimeError("planted by the reset check")
    arbiter._clock = broken_clock
    try:
        returned = arbiter.set_reset_input(True, now)
    except BaseException as exc:
        returned = exc
    del arbiter._clock
    after = arbiter.decide(now)
    if returned is not False or after.state != Severity.INTERLOCK:
        problems.append(f"an error inside set_reset_input: it returned {returned!r} and the next decide is "
                        f"{after.state.name}, not False and INTERLOCK")
    return problems, 2


def internal_error_from_safe_problems() -> tuple[list[str], int]:
    """E2 from SAFE: an internal error in a decide latches INTERLOCK (the next decide with the real step is still
    INTERLOCK), a reset pressed before it is spent (no later reset from it), and a people count cannot be re-zeroed
    on the strength of that decide."""
    from kernel import arbiter as arbiter_module
    from kernel.severity import Severity
    arbiter, cfg, now, _ = safe_arbiter()
    real_step = arbiter_module.step

    def failing_step(*args):
        raise RuntimeError("planted by the E2 check")
    arbiter.set_reset_input(False, now + 1)
    arbiter.set_reset_input(True, now + 2)          # an edge pending when the decide fails
    arbiter_module.step = failing_step
    try:
        failed = arbiter.decide(now + 3)
    finally:
        arbiter_module.step = real_step
    problems = []
    if arbiter._last_empty:
        problems.append("after an internal error the arbiter still counts the cell as observed empty (F2 re-zero)")
    later = [arbiter.decide(now + 3 + k) for k in (1, 2)]
    if failed.state != Severity.INTERLOCK or any(d.state != Severity.INTERLOCK for d in later):
        problems.append(f"an internal error from SAFE: {failed.state.name}, then {[d.state.name for d in later]} "
                        f"(the pending reset must not count, the latch must hold)")
    return problems, 3


class Seed001Cycles:
    """A real arbiter on seed 001's cell, decided every 50 ms with every source fresh: the T-PASS trolley at a given
    place and with a given label, its tag read at its centre (or not read), the person detector and the gate seeing
    nobody; reset once at the start. ``cycle`` returns (decision, whether the exception was granted)."""

    STEP = 50_000_000
    INSIDE, OUTSIDE = (0.0, 4.0), (0.0, 5.5)     # in the warning zone (3.2 .. 4.5 m); beyond every zone

    def __init__(self):
        from kernel import Arbiter
        from models.grid import format_mask
        self.cfg = shadow_cell()
        self.rule = next(r for r in self.cfg.exceptions if r.shadow_allowance_m > 0)
        self.by_role = {s.role: s for s in self.cfg.sources}
        self.arbiter, self.cover = Arbiter(self.cfg), format_mask(self.cfg.grid.full_mask)
        self.now, self.seq = 0, 0

    def cycle(self, at, cls: str = "vehicle", read: bool = True):
        from kernel import wire
        from kernel.severity import Reason
        self.now += self.STEP
        self.seq += 1
        t, (x, y), roles = self.now - 5_000_000, at, self.by_role
        body = [[x - 0.4, y - 0.3], [x + 0.4, y - 0.3], [x + 0.4, y + 0.3], [x - 0.4, y + 0.3]]
        raws = [wire.objects_claim(roles["depth"].id, 0, self.seq, t, self.cover, [wire.object_entry("t", body, cls)]),
                wire.objects_claim(roles["person_detector"].id, 0, self.seq, t, self.cover, []),
                wire.tags_claim(roles["rtls"].id, 0, self.seq, t, [(self.rule.tag, x, y, 0.05)] if read else []),
                wire.people_count_claim(roles["gate"].id, 0, self.seq, t, 0)]
        for raw in raws:
            source = self.cfg.source(raw["source"])
            self.arbiter.submit(wire.seal(raw, source.integrity, source.key), self.now)
        if self.seq == 2:
            self.arbiter.set_reset_input(True, self.now)
        d = self.arbiter.decide(self.now)
        return d, any(r.reason == Reason.EXCEPTION_GRANTED for r in d.reasons)

    def until_granted(self):
        """Start-up, reset and the restart hold, until the parked trolley's first exempt decision (None: never)."""
        for _ in range(60):
            d, granted = self.cycle(self.INSIDE)
            if granted:
                return d.now
        return None

    def run(self, cycles: int, at, **kw):
        for _ in range(cycles):
            self.cycle(at, **kw)


def exception_duration_problems() -> tuple[list[str], int]:
    """H2 on the arbiter's exception memory (``Arbiter._remember_exceptions``), which the step takes as given, on
    seed 001's cell with a real arbiter (``Seed001Cycles``), the T-PASS trolley parked in the warning zone. The
    exception holds from the first exempt decision until the maximum duration has run (30 s), not a cycle longer;
    after it, no exception while the trolley stays in the zone (for longer than the hold time too), nor after the
    tag has been seen outside every zone for less than the hold time, twice with a return between, or with a gap in
    the readings (a tag not read is not outside: the hold starts again at the next reading); after the hold time
    outside, the exception holds again. H1: a tag matched to a person loses its exception until it has been outside
    for the hold time, also once the object no longer looks like a person (DESIGN §3 "Exceptions")."""
    cell = Seed001Cycles()
    rule, step, hold = cell.rule, cell.STEP, cell.cfg.timing.hold_ns
    first = cell.until_granted()
    if first is None:
        return ["setup: the parked trolley never got its exception"], 0
    problems, cases = [], 1
    while cell.now < first + rule.max_duration_ns + hold + 2 * step:   # expired, then the hold time inside
        d, granted = cell.cycle(cell.INSIDE)
        cases += 1
        if granted != (d.now - first < rule.max_duration_ns):
            problems.append(f"{(d.now - first) / 1e6:.0f} ms after the first exempt decision (max "
                            f"{rule.max_duration_ns // 1_000_000} ms): exception {'granted' if granted else 'refused'}")
    # readings outside that span less than the hold (hold / cycle readings, the first to the last) do not restore
    # it, nor two short runs with a return between, nor two runs with readings missing between; a longer run does
    for what, away, unread, expected in (("half the hold", hold // 2, 0, False),
                                         ("half the hold and two cycles", hold // 2 + 2 * step, 0, False),
                                         ("the hold, first to last reading", hold, 0, False),
                                         ("the hold and more, with two cycles unread", hold // 2, 2, False),
                                         ("the hold and a cycle", hold + step, 0, True)):
        cell.run(away // step, cell.OUTSIDE)
        if unread:
            cell.run(unread, cell.OUTSIDE, read=False)
            cell.run(away // step + 2, cell.OUTSIDE)
        d, granted = cell.cycle(cell.INSIDE)
        cases += 1
        if granted != expected:
            problems.append(f"back in the zone after {what} outside every zone (hold {hold / 1e6:.0f} ms): "
                            f"exception {'granted' if granted else 'refused'}")
    for more, n in (human_tag_problems(), expiry_after_clock_back_problems()):
        problems, cases = problems + more, cases + n
    return problems, cases


def expiry_after_clock_back_problems() -> tuple[list[str], int]:
    """H2, M1: the expiry is remembered, not recomputed from the clock. Once the maximum duration has run, a host
    clock that jumps back to within it is a clock fault (INTERLOCK), and that decision does not list the exception
    as granted again."""
    from kernel.severity import Reason, Severity
    problems = []
    # the last decide before the jump: exactly at the end of the maximum duration, and one cycle after it
    for extra in (0, 1):
        cell = Seed001Cycles()
        first = cell.until_granted()
        if first is None:
            return ["setup: the parked trolley never got its exception"], 0
        cell.run(cell.rule.max_duration_ns // cell.STEP + extra, cell.INSIDE)
        last = cell.now - first
        back = cell.arbiter.decide(first + cell.rule.max_duration_ns // 2)
        granted = any(r.reason == Reason.EXCEPTION_GRANTED for r in back.reasons) or bool(back.exceptions)
        if back.state != Severity.INTERLOCK or granted:
            problems.append(f"a clock back to within the maximum duration after a decide {last / 1e6:.0f} ms after "
                            f"the first exempt one (max {cell.rule.max_duration_ns // 1_000_000} ms): "
                            f"{back.state.name}, exception {'granted' if granted else 'refused'} (INTERLOCK, "
                            f"refused)")
    return problems, 2


def human_tag_problems() -> tuple[list[str], int]:
    """H1 in the arbiter's memory: the trolley's tag matched to an object labelled human (three cycles) loses its
    exception; relabelled a vehicle it stays without one while it stays in the zone; after the hold time outside
    it has it again."""
    cell = Seed001Cycles()
    if cell.until_granted() is None:
        return ["setup: the parked trolley never got its exception"], 0
    problems, step, hold = [], cell.STEP, cell.cfg.timing.hold_ns
    phases = [("labelled human", 3, cell.INSIDE, "human", False), ("a vehicle again, in the zone", 8, cell.INSIDE,
                                                                   "vehicle", False)]
    for what, cycles, at, cls, expected in phases:
        for _ in range(cycles):
            d, granted = cell.cycle(at, cls=cls)
            if granted != expected:
                problems.append(f"H1: the tag {what}: exception {'granted' if granted else 'refused'}")
                break
    cell.run(hold // step + 1, cell.OUTSIDE)
    d, granted = cell.cycle(cell.INSIDE)
    if not granted:
        problems.append("H1: after the hold time outside the tag matched to a person has no exception again")
    return problems, 3


def decision_stream_problems() -> tuple[list[str], int]:
    """A1, W1 on the decisions a real arbiter makes along the DESIGN §7 timeline (proofs/traces.py): the counter is
    1 on the first decision and grows by one per decide (docs/AUDIT_LOG.md); every decision gives at least one
    reason, and one without any judgement against the cell says CLEAR (A1: every decision explains itself); each is
    valid until now + max_cycle (W1); and the timeline passes through SAFE, so the SAFE case is checked."""
    from kernel.severity import Reason, Severity
    from proofs import traces
    cfg = traces.design7_config()
    decisions = [item for kind, item in traces.run(traces.worked_timeline(), cfg) if kind == "decision"]
    problems = []
    for i, d in enumerate(decisions, 1):
        if d.counter != i:
            problems.append(f"decision {i} at {d.now} ns has counter {d.counter}")
        if not d.reasons:
            problems.append(f"decision {i} ({d.state.name}) gives no reason")
        if d.valid_until != d.now + cfg.timing.max_cycle_ns:
            problems.append(f"decision {i}: valid until {d.valid_until}, not now + max_cycle")
    clear = [d for d in decisions if d.state == Severity.SAFE]
    if not clear:
        problems.append("the timeline never reaches SAFE")
    elif not any(r.reason == Reason.CLEAR for d in clear for r in d.reasons):
        problems.append("no SAFE decision says CLEAR")
    return problems, len(decisions)


def check_arbiter() -> dict:
    parts = (arbiter_problems, rezero_problems, internal_error_problems, internal_error_from_safe_problems,
             decision_stream_problems, submit_problems, clock_fault_reset_problems, reset_input_problems,
             exception_duration_problems)
    return _line("M1.arbiter_hands_the_step_its_clock_and_reset", ("M1", "S2", "W1", "F2", "E2", "A1", "H2"), parts,
                 lambda *n: f"kernel.arbiter.Arbiter: {sum(n)} call sequences (decide, reset pressed/released at the "
                            f"largest now -1/0/+1, up to 3 calls, then a decide): clock fault, reset edge, reset clock "
                            f"check and valid_until as DESIGN says; a people count re-zeroed only after a decide that "
                            f"saw the cell observed empty; every built-in exception raised inside a decide gives "
                            f"INTERLOCK without energy; along DESIGN §7 the counter, the reasons and valid_until of "
                            f"every decision; submit end to end; an exception bounded by its maximum duration and "
                            f"restored only after the hold outside  (M1, S2, W1, F2, E2, A1, H2)")


def margin_problems() -> tuple[list[str], int]:
    """T2 on ``kernel.abstract.CellGeometry.class_margin``: a class label only enlarges margins. For configured
    class margins of 0 and 0.5 m on each label (human, vehicle, machine, unknown) in turn, every label (and one
    nobody configured) gets at least the human and the unclassified margin, and at least its own."""
    from kernel.abstract import CellGeometry
    from kernel.config import CellConfig
    labels = ("human", "vehicle", "machine", "unknown")
    problems, cases = [], 0
    for raised in labels:
        margins = "\n".join(f"{k} = {0.5 if k == raised else 0.0}" for k in labels)
        cfg = CellConfig.from_toml(CELL + f"\n[class_margins]\n{margins}\n")
        geometry = CellGeometry(cfg)
        for label in labels + ("pallet",):
            cases += 1
            floor = max(cfg.class_margin("human"), cfg.class_margin("unknown"), cfg.class_margin(label))
            if geometry.class_margin(label) < floor:
                problems.append(f"class_margins {raised} = 0.5: a {label!r} gets {geometry.class_margin(label)} m, "
                                f"less than {floor} m")
    return problems, cases


def list_bound_problems() -> tuple[list[str], int]:
    """C4 (bounded work) and C1 on ``kernel.validate.check_claim``: a list at its bound is accepted and one entry
    more is refused, for the objects of a claim and the points of a footprint; an object's cells outside the
    claim's coverage are refused."""
    from kernel import wire
    from kernel.validate import Rejection, check_claim
    from models.grid import format_mask
    cfg = integrity_cell()
    MAX_OBJECTS, MAX_POINTS = cfg.limits.max_objects, cfg.limits.max_points
    cam = next(s for s in cfg.sources if s.id == "cam1")
    now = 10_000_000_000
    full = cfg.grid.full_mask

    def verdict(objects, coverage=full):
        raw = wire.seal(wire.objects_claim(cam.id, 0, 1, now - 1_000_000, format_mask(coverage), objects), "crc32")
        return not isinstance(check_claim(raw, now, cfg, None), Rejection)
    point = [[1.0, 1.0]]
    cases = [("objects at the bound", [wire.object_entry(f"o{i}", point) for i in range(MAX_OBJECTS)], True),
             ("one object beyond the bound", [wire.object_entry(f"o{i}", point) for i in range(MAX_OBJECTS + 1)],
              False),
             ("footprint points at the bound", [wire.object_entry("o", [[1.0 + i * 1e-3, 1.0] for i in
                                                                        range(MAX_POINTS)])], True),
             ("one footprint point beyond the bound", [wire.object_entry("o", [[1.0 + i * 1e-3, 1.0] for i in
                                                                               range(MAX_POINTS + 1)])], False)]
    problems = [f"{label}: {'accepted' if got else 'refused'}" for label, objects, accept in cases
                if (got := verdict(objects)) != accept]
    inside = cfg.grid.cell_index(1.0, 1.0)
    cells = format_mask(1 << inside)
    for label, coverage, accept in (("an object's cells inside the coverage", full, True),
                                    ("an object's cells outside the coverage", full & ~(1 << inside), False)):
        got = verdict([wire.object_entry("o", point, cells=cells)], coverage)
        if got != accept:
            problems.append(f"{label}: {'accepted' if got else 'refused'}")
    return problems, len(cases) + 2


def _source_entry(role: str, mode: str, withdrawn: bool, extra: str = "") -> str:
    return (f'\n[[sources]]\nid = "x"\nrole = "{role}"\nintegrity = "{mode}"\n'
            + (f'key_hex = "{"66" * 16}"\n' if mode == "hmac" else "")
            + ('masquerade_withdrawn_reason = "bounded check"\n' if withdrawn else "") + extra)


def config_cases() -> list[tuple[str, str, bool]]:
    """(what, configuration text, must be accepted): every role x integrity mode x masquerade withdrawal (C3, C4);
    every always-required role configured not required (C2); every time of the timing table and of a source at 0
    (C2: 0 never means disabled)."""
    from kernel.config import ALWAYS_REQUIRED, RELAXING_ROLES, ROLES
    out = []
    for role in sorted(ROLES):
        for mode in ("hmac", "crc32", "none"):
            for withdrawn in (False, True):
                accept = (mode == "hmac" and not withdrawn) or (mode != "hmac" and withdrawn
                                                                 and role not in RELAXING_ROLES)
                out.append((f"a {role} source with {mode}{', masquerade withdrawn' if withdrawn else ''}",
                            CELL + _source_entry(role, mode, withdrawn), accept))
        out.append((f"a {role} source not required", CELL + _source_entry(role, "hmac", False, "required = false\n"),
                    role not in ALWAYS_REQUIRED))
        out.append((f"a {role} source required", CELL + _source_entry(role, "hmac", False, "required = true\n"), True))
    for key in ("ttl_ms", "loss_timeout_ms", "hold_ms", "max_cycle_ms"):
        out.append((f"[timing] {key} = 0", CELL.replace(f"\n{key} = ", f"\n{key} = 0\n# was: "), False))
    for key in ("ttl_ms", "loss_timeout_ms"):
        out.append((f"a source's {key} = 0", CELL + _source_entry("depth", "hmac", False, f"{key} = 0\n"), False))
    # S1: 0 < warn <= safe <= 1, at and around each bound
    for safe, warn in ((1.0, 0.5), (1.0, 1.0), (0.5, 0.5), (0.5, 0.51), (1.01, 0.5), (1.0, 0.0), (0.0, 0.0),
                       (1.0, -0.1), (-0.5, -0.6)):
        ok = 0 < warn <= safe <= 1
        out.append((f"[speeds] safe = {safe}, warn = {warn}",
                    CELL.replace("safe = 1.0\nwarn = 0.5", f"safe = {safe}\nwarn = {warn}"), ok))
    return out


def config_problems() -> tuple[list[str], int]:
    from kernel.config import CellConfig, ConfigError
    problems = []
    cases = config_cases()
    for what, text, accept in cases:
        try:
            CellConfig.from_toml(text)
            accepted, why = True, ""
        except ConfigError as exc:
            accepted, why = False, str(exc)[:100]
        if accepted != accept:
            problems.append(f"{what}: {'accepted' if accepted else 'refused: ' + why}")
    # S3: the restart mode is manual unless [restart] says otherwise
    mode = CellConfig.from_toml(CELL).restart_mode
    if mode != "manual":
        problems.append(f"a cell without [restart] restarts {mode!r}, not 'manual'")
    return problems, len(cases) + 1


def danger_from_every_source_problems() -> tuple[list[str], int]:
    """F1 on the arbiter (``kernel.abstract.collect_detections`` and what follows): a human or unclassified object
    reported by either kind of object source (a depth camera or a person detector), in the danger zone, the warning
    zone or outside both, raises the demand to at least that zone's severity, with every other source fresh and
    seeing nothing."""
    from kernel import Arbiter, wire
    from kernel.severity import Severity
    from models.grid import format_mask
    cfg = integrity_cell()
    now = 10_000_000_000
    full = format_mask(cfg.grid.full_mask)
    places = {"the danger zone": ((2.0, 0.0), Severity.STOP), "the warning zone": ((4.0, 0.0), Severity.WARN),
              "outside both": ((5.5, 5.5), Severity.SAFE)}
    problems, cases = [], 0
    for reporter in ("cam1", "hog"):
        for where, ((x, y), floor) in places.items():
            for cls in ("human", "unknown"):
                cases += 1
                arbiter = Arbiter(cfg)
                for source in cfg.sources:
                    if source.kind == "objects":
                        objects = [wire.object_entry("o1", [[x, y]], cls, radius=0.25)] if source.id == reporter \
                            else []
                        raw = wire.objects_claim(source.id, 0, 1, now - 2_000_000, full, objects)
                    elif source.kind == "people_count":
                        raw = wire.people_count_claim(source.id, 0, 1, now - 2_000_000, 1)
                    else:
                        continue
                    verdict = arbiter.submit(wire.seal(raw, source.integrity, source.key), now - 1_000_000)
                    if not verdict.accepted:
                        problems.append(f"setup: the claim of {source.id} was refused: {verdict.reason.name}")
                decision = arbiter.decide(now)
                if decision.demand < floor:
                    problems.append(f"a {cls} object in {where} reported by {reporter}: demand "
                                    f"{decision.demand.name}, below {floor.name}")
    return problems, cases


def check_danger_from_every_source() -> dict:
    return _line("F1.danger_from_every_object_source", ("F1",), (danger_from_every_source_problems,),
                 lambda n: f"kernel.Arbiter: {n} cells: a human or unclassified object from a depth camera or a "
                           f"person detector, in the danger zone, the warning zone or outside, raises the demand to at "
                           f"least that zone's severity  (F1)")


def check_claim_and_geometry_bounds() -> dict:
    return _line("C4.bounded_lists_and_class_margins", ("C4", "C1", "T2"), (list_bound_problems, margin_problems),
                 lambda *n: f"kernel.validate.check_claim, kernel.abstract.CellGeometry.class_margin: {sum(n)} cases: "
                            f"lists at their bound accepted, one entry more refused; an object's cells outside the "
                            f"coverage refused; a class label only enlarges margins  (C4, C1, T2)")


def _validated(cfg, raw: dict, now: int):
    from kernel import wire
    from kernel.validate import check_claim
    source = cfg.source(raw["source"])
    claim = check_claim(wire.seal(raw, source.integrity, source.key), now, cfg, None)
    if hasattr(claim, "reason"):
        raise ValueError(f"setup: the claim of {raw['source']} was refused: {claim.reason.name}")
    return claim


def zones_overlap_problems() -> tuple[list[str], int]:
    """T1 on ``kernel.abstract.layer_pairs`` (zones profile), against the exact circle test on the DESIGN §7 cell
    (danger 3.2 m, warning 4.5 m): a person's body that meets a zone's disc meets that zone (never an
    under-approximation); one farther than a grid cell beyond it does not; and a zone is met only by the object
    itself (object layer 0: the zones profile has no object layers)."""
    import math
    from kernel import wire
    from kernel.abstract import CellGeometry, Context, abstract
    from models.grid import format_mask
    from proofs.traces import design7_config
    cfg = design7_config()
    geo, radii, now = CellGeometry(cfg), (3.2, 4.5), 10_000_000
    cover = format_mask(cfg.grid.full_mask)
    problems, cases = [], 0
    for k in range(64):
        d = 2.0 + k * 0.05
        for angle in (0.0, 0.7, 2.2):
            for r in (0.1, 0.3):
                x, y = d * math.cos(angle), d * math.sin(angle)
                raw = wire.objects_claim("cam1", 0, 1, 0, cover, [wire.object_entry("p", [[x, y]], "human", radius=r)])
                facts = abstract(cfg, geo, Context(now, {"cam1": _validated(cfg, raw, now)}, 0.0, False)).facts
                (obj,) = [o for o in facts.objects if not o.unobserved]
                cases += 1
                if any(o != 0 for _, o in obj.overlaps):
                    problems.append(f"zones: a person at {d:.2f} m meets an object layer: {sorted(obj.overlaps)}")
                met = {m for m, _ in obj.overlaps}
                for m, radius in enumerate(radii):
                    if d - r <= radius and m not in met:
                        problems.append(f"zones: a person of radius {r} at {d:.2f} m meets zone {m} "
                                        f"(radius {radius}) but is not reported there")
                    if d - r > radius + cfg.grid.res + 1e-6 and m in met:
                        problems.append(f"zones: a person of radius {r} at {d:.2f} m is reported in zone {m} "
                                        f"(radius {radius}), over a grid cell away")
    return problems, cases


def blockade_overlap_problems() -> tuple[list[str], int]:
    """T1 on ``kernel.abstract.layer_pairs`` (blockade profile), on the bundled AGV cell at rest and driving: for
    persons and unclassified objects around the AGV (with and without cells of their own), the pairs are exactly
    the definition computed pair by pair, without the function's two short cuts (the nesting and the outermost
    layers apart): a machine layer and an object layer (object, stop, warning) meet as shapes, or the object's
    cells lie in the machine layer dilated by that object layer's margin."""
    import math
    from kernel import wire
    from kernel.abstract import CellGeometry, Context, MachineLayers, abstract
    from models.geometry import overlaps
    from models.grid import format_mask
    cfg = machine_cell()
    geo, now = CellGeometry(cfg), 10_000_000
    camera = next(s for s in cfg.sources if s.kind == "objects")
    cover = format_mask(cfg.grid.full_mask)
    grid = cfg.grid
    x0, y0 = grid.xmin + 1.2, (grid.ymin + grid.ymax) / 2    # the AGV near one end: some objects are apart
    problems, cases = [], 0
    for speed in (0.0, 0.8):
        machine = _validated(cfg, wire.machine_state_claim(cfg.machine.source, 0, 1, 0, x0, y0, 0.0, (speed, 0.0)),
                             now)
        for d in (0.05, 0.3, 0.7, 1.2, 1.9, 2.6, 3.4, 4.2, 4.9, 5.8, 6.6):
            for angle in (0.0, 0.4, 1.3, 3.1):
                x, y = x0 + d * math.cos(angle), y0 + d * math.sin(angle)
                if not (grid.xmin < x < grid.xmax and grid.ymin < y < grid.ymax):
                    continue
                for cls, own_cells in (("human", False), ("unknown", True)):
                    # cells of its own 0.6 m nearer the AGV than its body (a shadow reported with it)
                    cx, cy = x0 + max(d - 0.6, 0.0) * math.cos(angle), y0 + max(d - 0.6, 0.0) * math.sin(angle)
                    cells = {"cells": format_mask(1 << grid.cell_index(cx, cy))} if own_cells else {}
                    entry = wire.object_entry("o", [[x, y]], cls, radius=0.15, **cells)
                    claim = _validated(cfg, wire.objects_claim(camera.id, 0, 1, 0, cover, [entry]), now)
                    ctx = Context(now, {cfg.machine.source: machine, camera.id: claim}, 0.0, False)
                    facts = abstract(cfg, geo, ctx).facts
                    got = [o.overlaps for o in facts.objects if o.source == camera.id]
                    layers = MachineLayers(geo, ctx)
                    (seen,) = claim.body.objects
                    obj = geo.person_layers(seen.body, cls)
                    want = {(m, o) for m, shape in enumerate(layers.shapes)
                            for o, obj_shape in enumerate((obj.object, obj.stop, obj.warning))
                            if overlaps(shape, obj_shape)
                            or (seen.cells and seen.cells & layers.cell_mask(m, o, cls))}
                    cases += 1
                    if got and set(got[0]) != want:
                        problems.append(f"blockade: a {cls} at {d} m, angle {angle}, AGV at {speed} m/s: pairs "
                                        f"{sorted(got[0])}, by definition {sorted(want)}")
                    elif not got and want:
                        problems.append(f"blockade: a {cls} at {d} m, angle {angle}, AGV at {speed} m/s: not an "
                                        f"object at all, though it meets {sorted(want)}")
    return problems, cases


def layer_speed_problems() -> tuple[list[str], int]:
    """T2 on ``kernel.abstract.MachineLayers`` (the layers sized by max(reported, permitted speed)), against seed 000
    §2.4's distances on the bundled AGV cell: at the speed SAFE permits, v = safe x max_speed, the stop layer
    reaches L/2 + stop margin + v x reaction time + v^2 / (2 x deceleration) ahead of the AGV's centre and the
    warning layer a further warning margin + v x warning time (1.6 m and 3.6 m for the bundled cell). Whatever
    speed the AGV reports (standing, slow, fast), a small object 5 cm inside either distance, straight ahead,
    meets that layer."""
    from kernel import wire
    from kernel.abstract import CellGeometry, Context, abstract
    from models.grid import format_mask
    cfg = machine_cell()
    geo, now, spec = CellGeometry(cfg), 10_000_000, cfg.machine
    camera = next(s for s in cfg.sources if s.kind == "objects")
    v = cfg.safe_speed * spec.max_speed_mps
    stop = spec.length_m / 2 + spec.stop_margin_m + v * spec.reaction_time_s + v * v / (2 * spec.deceleration_mps2)
    warning = stop + spec.warning_margin_m + v * spec.warning_time_s
    x0, y0 = cfg.grid.xmin + 0.5 + spec.length_m / 2, (cfg.grid.ymin + cfg.grid.ymax) / 2
    problems, cases = [], 0
    for reported in (0.0, 0.25 * v, 0.8 * v, v):
        machine = _validated(cfg, wire.machine_state_claim(spec.source, 0, 1, 0, x0, y0, 0.0, (reported, 0.0)), now)
        for layer, reach in ((1, stop), (2, warning)):
            entry = wire.object_entry("o", [[x0 + reach - 0.05, y0]], "unknown", radius=0.01)
            claim = _validated(cfg, wire.objects_claim(camera.id, 0, 1, 0, format_mask(cfg.grid.full_mask),
                                                       [entry]), now)
            facts = abstract(cfg, geo, Context(now, {spec.source: machine, camera.id: claim}, 0.0, False)).facts
            met = {m for o in facts.objects if o.source == camera.id for m, k in o.overlaps if k == 0}
            cases += 1
            if not any(m <= layer for m in met):
                problems.append(f"T2: an object {reach - 0.05:.2f} m ahead of an AGV reporting {reported} m/s meets "
                                f"no layer up to {('stop', 'warning')[layer - 1]} (seed 000: it reaches {reach:.2f} m "
                                f"at {v} m/s)")
    return problems, cases


def _measured(cfg, ctx):
    """``kernel.abstract.measure`` on a fresh geometry: (layers, detections, unknown regions with their cells)."""
    from kernel.abstract import CellGeometry, measure
    layers, seen, _, regions = measure(cfg, CellGeometry(cfg), ctx)
    return layers, seen, regions


def shadow_cell():
    """The bundled cell whose exception has a shadow allowance (seed 001's trolley: envelope + allowance 3.0 m)."""
    for _, _, cfg in _zones_cells():
        if any(r.shadow_allowance_m > 0 for r in cfg.exceptions):
            return cfg
    raise LookupError("no bundled zones cell with a shadow allowance")


def shadow_problems() -> tuple[list[str], int]:
    """V1, H2 on ``kernel.abstract.attribute_shadow`` and ``unknown_regions``, against a brute-force oracle on seed
    001's cell: a tagged trolley reports, beside its body, occluded cells reaching toward each side to distances
    around the bound (envelope + allowance about its centroid). A cell whose four corners all lie within the bound
    may be attributed to the trolley; every other one of its cells that lies wholly in the watched area (inside the
    outermost zone, outside the mask) and that no other source observes must be in an unobserved region: the blind
    region is never larger than configured (DESIGN §3 "Coverage"). Cells are taken by brute force, corner by
    corner."""
    import math
    from kernel import wire
    from kernel.abstract import Context
    from models.geometry import Shape, contains, overlaps
    from models.grid import format_mask
    cfg = shadow_cell()
    rule = next(r for r in cfg.exceptions if r.shadow_allowance_m > 0)
    grid, now = cfg.grid, 10_000_000
    bound = rule.envelope_radius_m + rule.shadow_allowance_m
    camera = next(s for s in cfg.sources if s.kind == "objects" and s.role == "depth")
    tags = next(s for s in cfg.sources if s.kind == "tags")
    outer = cfg.zones[-1].shape
    mask = cfg.mask
    cx, cy = -1.5, 1.5
    problems, cases = [], 0

    def certainly_watched(index):
        box = Shape.rectangle(*grid.cell_bounds(index))
        return contains(outer, box) and (mask is None or not overlaps(mask, box))

    for direction in (math.pi / 2, math.pi, 3 * math.pi / 2, 0.0):     # the last scene is used again below
        for reach in (bound - 0.3, bound - 0.05, bound + 0.05, bound + 0.3):
            ex, ey = cx + reach * math.cos(direction), cy + reach * math.sin(direction)
            lane = Shape.rectangle(min(cx, ex) - 0.25, min(cy, ey) - 0.25, max(cx, ex) + 0.25, max(cy, ey) + 0.25)
            cells = grid.mask_of(lane) & grid.full_mask
            body = [[cx - 0.4, cy - 0.3], [cx + 0.4, cy - 0.3], [cx + 0.4, cy + 0.3], [cx - 0.4, cy + 0.3]]
            entry = wire.object_entry("trolley", body, "vehicle", cells=format_mask(cells))
            claims = {camera.id: _validated(cfg, wire.objects_claim(camera.id, 0, 1, 0, format_mask(grid.full_mask),
                                                                    [entry]), now),
                      tags.id: _validated(cfg, wire.tags_claim(tags.id, 0, 1, 0, [(rule.tag, cx, cy, 0.05)]), now)}
            _, (trolley,), regions = _measured(cfg, Context(now, claims, 0.0, False))
            if trolley.tag != rule.tag:
                problems.append(f"setup: the trolley was not matched to {rule.tag}")
                continue
            blind = 0
            for _, region in regions:
                blind |= region
            ox, oy = trolley.obj.body.centroid()
            for index in grid.cells_of(cells):
                cases += 1
                within = all(math.hypot(x - ox, y - oy) <= bound for x, y in _corners(grid, index))
                if not within and certainly_watched(index) and not (blind >> index) & 1:
                    problems.append(f"shadow reaching {reach:.2f} m at {math.degrees(direction):.0f} deg: cell "
                                    f"{index} lies beyond envelope + allowance ({bound} m) but is in no unobserved "
                                    f"region")
    # the other way (H2): where another depth source observes every cell, the shadow is seen and is no region
    # (the last scene above: the lane toward +x reaching 0.3 m beyond the bound, with cells beyond it)
    if not blind:
        problems.append("setup: the last scene has no cell beyond the allowance")
    seen_by_both = _second_camera(cfg)
    other = next(s for s in seen_by_both.sources if s.role == "depth" and s.id != camera.id)
    claims[other.id] = _validated(seen_by_both, wire.objects_claim(other.id, 0, 1, 0, format_mask(grid.full_mask),
                                                                   []), now)
    cases += 1
    left = [ident for ident, _ in _measured(seen_by_both, Context(now, claims, 0.0, False))[2]]
    if left:
        problems.append(f"a second camera observing every cell: unknown regions {left} are left")
    return problems, cases


def _second_camera(cfg):
    """The cell again with a second depth camera (hmac), which can observe what the first one cannot."""
    from kernel.config import CellConfig
    for name, text, candidate in _zones_cells():
        if candidate.name == cfg.name:
            return CellConfig.from_toml(text + '\n[[sources]]\nid = "cam-second"\nrole = "depth"\n'
                                        'integrity = "hmac"\nkey_hex = "' + "66" * 16 + '"\n')
    raise LookupError(cfg.name)


def _corners(grid, index: int):
    x0, y0, x1, y1 = grid.cell_bounds(index)
    return ((x0, y0), (x0, y1), (x1, y0), (x1, y1))


def _rectangle_gap(x0, y0, x1, y1, px, py) -> float:
    """The distance from a point to an axis-parallel rectangle (0 inside), written out for the oracles."""
    import math
    return math.hypot(max(x0 - px, 0.0, px - x1), max(y0 - py, 0.0, py - y1))


def object_fact_problems() -> tuple[list[str], int]:
    """H1, H3, H4, F2 on what ``abstract()`` measures of each object (``collect_detections``, ``covering_detectors``,
    ``distances_from``, ``object_facts``), against DESIGN §3's definitions computed independently, on seed 001's
    cell. The scene: the tagged trolley (a 0.8 x 0.6 m rectangle, T-PASS at its centre) and one disc-shaped object
    seen by the depth camera, of every class, with and without the human-evidence flag, at distances from the
    trolley and from a person detector's detection on both sides of touching;
    the detector covers the floor from x = -1.5 m on (part of the trolley); one watched cell is left unobserved.

    * human evidence (H1, H4): the object's own is its class human or the flag; a detector's detections always
      have it; ``human_from`` names the detector exactly when the two discs meet (the circle test);
    * counts as a person (F2): human evidence or unclassified;
    * the cells a detector must cover (H3): every cell wholly inside the trolley (corner by corner) and its centre's
      cell, with what the detector's coverage holds of them;
    * distances (H1): from the trolley to every other detection (point-to-rectangle minus the radius) and to the
      unobserved cell (rectangle to rectangle), within a millimetre."""
    import math
    from kernel import wire
    from kernel.abstract import CellGeometry, Context, abstract
    from models.grid import format_mask
    cfg = shadow_cell()
    rule = next(r for r in cfg.exceptions if r.shadow_allowance_m > 0)
    geo, grid, now = CellGeometry(cfg), cfg.grid, 10_000_000
    camera = next(s for s in cfg.sources if s.role == "depth")
    detector = next(s for s in cfg.sources if s.role == "person_detector")
    tags = next(s for s in cfg.sources if s.kind == "tags")
    tx0, ty0, tx1, ty1 = -1.9, 1.2, -1.1, 1.8              # the trolley
    tcx, tcy = (tx0 + tx1) / 2, (ty0 + ty1) / 2
    hole = grid.cell_index(1.5, 2.5)                       # the one watched cell nobody observes
    half = sum(1 << i for i in range(grid.ncols * grid.nrows) if grid.cell_bounds(i)[0] >= -1.5)   # part of the trolley
    r_obj, r_det = 0.2, 0.25
    dx, dy = 0.6, 3.0                                      # the detector's detection
    problems, cases = [], 0
    for cls in ("human", "unknown", "vehicle", "machine"):
        for flag in (False, True):
            for ox, oy in ((tx1 + r_obj + 0.05, tcy), (tx1 + r_obj - 0.05, tcy), (dx + r_obj + r_det - 0.05, dy),
                           (dx + r_obj + r_det + 0.05, dy), (0.0, 4.0)):
                cases += 1
                trolley = wire.object_entry("t", [[tx0, ty0], [tx1, ty0], [tx1, ty1], [tx0, ty1]], "vehicle")
                other = wire.object_entry("x", [[ox, oy]], cls, radius=r_obj, human_evidence=flag)
                person = wire.object_entry("d", [[dx, dy]], "human", radius=r_det)
                claims = {
                    camera.id: _validated(cfg, wire.objects_claim(camera.id, 0, 1, 0,
                                                                  format_mask(grid.full_mask & ~(1 << hole)),
                                                                  [trolley, other]), now),
                    detector.id: _validated(cfg, wire.objects_claim(detector.id, 0, 1, 0, format_mask(half),
                                                                    [person]), now),
                    tags.id: _validated(cfg, wire.tags_claim(tags.id, 0, 1, 0, [(rule.tag, tcx, tcy, 0.05)]), now)}
                facts = abstract(cfg, geo, Context(now, claims, 0.0, False)).facts
                by = {o.ident: o for o in facts.objects}
                where = f"a {cls} object (flag {flag}) at ({ox:.2f}, {oy:.2f})"
                x, t, d = by.get(f"{camera.id}/x"), by.get(f"{camera.id}/t"), by.get(f"{detector.id}/d")
                if x is None or t is None or d is None:
                    problems.append(f"{where}: an object is missing: {sorted(by)}")
                    continue
                meets = math.hypot(ox - dx, oy - dy) <= r_obj + r_det
                if x.human != (cls == "human" or flag) or not d.human:
                    problems.append(f"{where}: own human evidence {x.human}, the detection's {d.human}")
                if x.human_from != (frozenset({detector.id}) if meets else frozenset()):
                    problems.append(f"{where}: human evidence from {sorted(x.human_from)}, the discs "
                                    f"{'meet' if meets else 'do not meet'}")
                if x.counts_as_person != (cls == "human" or flag or cls == "unknown"):
                    problems.append(f"{where}: counts as a person: {x.counts_as_person}")
                if t.tag != rule.tag:
                    problems.append(f"{where}: the trolley is not matched to {rule.tag}")
                    continue
                inside = {i for i in range(grid.ncols * grid.nrows)
                          if all(tx0 <= cx <= tx1 and ty0 <= cy <= ty1 for cx, cy in _corners(grid, i))}
                needed = sum(1 << i for i in inside | {grid.cell_index(tcx, tcy)})
                if t.needed_cells != needed or t.covered_by != ((detector.id, needed & half),):
                    problems.append(f"{where}: the trolley needs cells {t.needed_cells:#x} covered "
                                    f"{t.covered_by}, by definition {needed:#x}, {needed & half:#x}")
                hx0, hy0, hx1, hy1 = grid.cell_bounds(hole)
                want = {f"{camera.id}/x": _rectangle_gap(tx0, ty0, tx1, ty1, ox, oy) - r_obj,
                        f"{detector.id}/d": _rectangle_gap(tx0, ty0, tx1, ty1, dx, dy) - r_det,
                        "unobserved": math.hypot(max(hx0 - tx1, 0.0, tx0 - hx1), max(hy0 - ty1, 0.0, ty0 - hy1))}
                got = dict(t.distances)
                if set(got) != set(want) or any(abs(max(want[k], 0.0) - got[k]) > 1e-3 for k in want):
                    problems.append(f"{where}: the trolley's distances {got}, by definition {want}")
    # H3, E2: a tagged object centred on the floor's edge has its centre in no cell: it needs nothing a detector
    # could cover (so it is never exempt), and it is measured without an error.
    cases += 1
    edge = wire.object_entry("t", [[grid.xmax, tcy]], "vehicle", radius=0.1)
    claims = {camera.id: _validated(cfg, wire.objects_claim(camera.id, 0, 1, 0, format_mask(grid.full_mask), [edge]),
                                    now),
              tags.id: _validated(cfg, wire.tags_claim(tags.id, 0, 1, 0, [(rule.tag, grid.xmax, tcy, 0.05)]), now)}
    (t,) = [o for o in abstract(cfg, geo, Context(now, claims, 0.0, False)).facts.objects if not o.unobserved]
    if t.tag != rule.tag or t.needed_cells != 0 or t.covered_by != ():
        problems.append(f"an object centred on the floor's edge: tag {t.tag!r}, needs {t.needed_cells:#x} covered "
                        f"{t.covered_by} (by definition: matched, needing no cell, covered by none)")
    return problems, cases


def check_layer_pairs() -> dict:
    return _line("T1.layer_pairs_by_definition", ("T1", "T2"),
                 (zones_overlap_problems, blockade_overlap_problems, layer_speed_problems),
                 lambda *n: f"kernel.abstract.layer_pairs, MachineLayers through abstract(): {sum(n)} objects: zones "
                            f"met exactly as the circles say (within a grid cell, never fewer), blockade pairs exactly "
                            f"as defined pair by pair, the AGV's layers reaching seed 000's distances at every "
                            f"reported speed  (T1, T2)")


def _region_problems(label: str, cfg, claims: dict, now: int, hidden: int = 0) -> tuple[list[str], int]:
    """V1 on ``unknown_regions`` and ``region_pairs`` for one scene: every cell wholly inside the watched area
    (inside the outermost machine layer) that no depth claim reports observed, or that is ``hidden`` (H4: the
    camera's view of it ends on the machine, whatever its coverage says), lies in an unknown region, and the
    unknown object standing for each region meets every machine layer that wholly contains one of its cells."""
    from kernel.abstract import CellGeometry, Context, abstract
    from models.geometry import Shape, contains
    grid = cfg.grid
    ctx = Context(now, claims, 0.0, False)
    layers, _, regions = _measured(cfg, ctx)
    facts = abstract(cfg, CellGeometry(cfg), ctx).facts
    observed = 0
    for claim in claims.values():
        if cfg.source(claim.source).role == "depth":
            observed |= claim.body.coverage
    boxes = {i: Shape.rectangle(*grid.cell_bounds(i)) for i in range(grid.ncols * grid.nrows)}
    inside = {m: {i for i, box in boxes.items() if contains(shape, box)} for m, shape in enumerate(layers.shapes)}
    in_regions = 0
    for _, cells in regions:
        in_regions |= cells
    unseen = ~observed | hidden
    problems = [f"{label}: cell {i}, unobserved and wholly inside the watched area, is in no unknown region"
                for i in sorted(inside[len(layers.shapes) - 1]) if (unseen >> i) & 1 and not (in_regions >> i) & 1]
    unknown = {o.ident: o for o in facts.objects if o.unobserved}
    for ident, cells in regions:
        met = {m for m, _ in unknown[ident].overlaps} if ident in unknown else set()
        for m, wholly in inside.items():
            if any((cells >> i) & 1 for i in wholly) and m not in met:
                problems.append(f"{label}: the unknown region {ident} has a cell wholly inside machine layer {m} "
                                f"but does not meet it ({sorted(met)})")
    return problems, len(regions)


def unobserved_problems() -> tuple[list[str], int]:
    """V1 on the DESIGN §7 cell (cells left out of the coverage in the danger zone, the warning zone only, and
    outside both) and on the bundled AGV cell (a cell ahead of the AGV, the floor under it that the ceiling camera
    cannot see, both together; and full coverage, where the floor the AGV hides from the camera, found by brute
    force, must still be unknown: H4), each scene through ``_region_problems``."""
    from kernel import wire
    from models.grid import format_mask
    from proofs.traces import design7_config
    problems, cases, now = [], 0, 10_000_000
    cfg = design7_config()
    grid = cfg.grid
    for x, y in ((1.0, 0.1), (3.0, 1.0), (4.0, 0.1), (0.1, -3.9), (5.5, 5.5)):
        hole = 1 << grid.cell_index(x, y)
        raw = wire.objects_claim("cam1", 0, 1, 0, format_mask(grid.full_mask & ~hole), [])
        more, n = _region_problems(f"DESIGN §7, unobserved at ({x}, {y})", cfg, {"cam1": _validated(cfg, raw, now)},
                                   now)
        problems, cases = problems + more, cases + n
    cfg = machine_cell()
    grid, spec = cfg.grid, cfg.machine
    camera = next(s for s in cfg.sources if s.role == "depth")
    x0, y0 = 2.0, 2.0
    machine = _validated(cfg, wire.machine_state_claim(spec.source, 0, 1, 0, x0, y0, 0.0, (0.0, 0.0)), now)
    ahead = 1 << grid.cell_index(x0 + 1.0, y0 + 0.05)
    under = 0
    for i in range(grid.ncols * grid.nrows):
        bx0, by0, bx1, by1 = grid.cell_bounds(i)
        if abs((bx0 + bx1) / 2 - x0) < spec.length_m / 2 and abs((by0 + by1) / 2 - y0) < spec.width_m / 2:
            under |= 1 << i
    for what, hole in (("ahead", ahead), ("under the AGV", under), ("both", ahead | under)):
        raw = wire.objects_claim(camera.id, 0, 1, 0, format_mask(grid.full_mask & ~hole), [])
        claims = {spec.source: machine, camera.id: _validated(cfg, raw, now)}
        more, n = _region_problems(f"AGV cell, unobserved {what}", cfg, claims, now)
        problems, cases = problems + more, cases + n
    raw = wire.objects_claim(camera.id, 0, 1, 0, format_mask(grid.full_mask), [])
    claims = {spec.source: machine, camera.id: _validated(cfg, raw, now)}
    shadow = _floor_hidden(grid, (x0 - spec.length_m / 2, y0 - spec.width_m / 2, x0 + spec.length_m / 2,
                                  y0 + spec.width_m / 2), camera.origin, camera.height_m, spec.height_m)
    if not shadow:
        problems.append("setup: the AGV hides no cell centre from the ceiling camera")
    more, n = _region_problems("AGV cell, full coverage: the floor the AGV hides", cfg, claims, now, shadow)
    return problems + more, cases + n


def _floor_hidden(grid, body, camera_xy, camera_h: float, machine_h: float) -> int:
    """H4 by brute force: the cells whose centre the machine (the box ``body`` x [0, machine_h]) hides from a
    camera at ``camera_xy``, ``camera_h`` up: the ray from the camera to the centre, at 41 heights from the floor
    to the machine's top, passes inside the box."""
    x0, y0, x1, y1 = body
    (cx, cy), hidden = camera_xy, 0
    for i in range(grid.ncols * grid.nrows):
        bx0, by0, bx1, by1 = grid.cell_bounds(i)
        px, py = (bx0 + bx1) / 2, (by0 + by1) / 2
        for k in range(41):
            f = machine_h * k / 40 / camera_h
            qx, qy = px + (cx - px) * f, py + (cy - py) * f
            if x0 < qx < x1 and y0 < qy < y1:
                hidden |= 1 << i
                break
    return hidden


def check_shadow() -> dict:
    return _line("V1.unobserved_cells_by_brute_force", ("V1", "H2", "H4"), (shadow_problems, unobserved_problems),
                 lambda cells, regions: f"kernel.abstract.unknown_regions, region_pairs, attribute_shadow: every "
                                        f"unobserved cell wholly in the watched area in an unknown region meeting each "
                                        f"layer that holds it ({regions} regions, the AGV's own floor shadow among "
                                        f"them); {cells} occluded cells of a muted trolley: each not wholly within "
                                        f"envelope + allowance is unobserved  (V1, H2, H4)")


def check_object_facts() -> dict:
    return _line("H1.object_facts_by_definition", ("H1", "H3", "H4", "F2"), (object_fact_problems,),
                 lambda n: f"kernel.abstract.collect_detections, covering_detectors, distances_from, object_facts: {n} "
                           f"scenes: human evidence (own, and from an overlapping person detection), counting as a "
                           f"person, the cells a detector must cover and what it covers, the distances to every other "
                           f"object and unobserved cell, each as DESIGN §3 defines it  (H1, H3, H4, F2)")


def check_config() -> dict:
    from proofs import config_rules
    return _line("C4.configuration_refusals", ("C4", "C3", "C2", "S1", "S3", "E2", "H2", "Z1"),
                 (config_problems, config_rules.config_rule_problems),
                 lambda n, m: f"kernel.config.CellConfig.from_toml: {n} configurations: hmac for every source that "
                              f"can relax a decision, crc32/none only with masquerade withdrawn, count/depth/machine "
                              f"sources always required, no time of 0, 0 < warn <= safe <= 1, manual restart by "
                              f"default; and {m} more, one key at a time at and beyond each bound and relation "
                              f"docs/CONFIG.md states (read from the document; the rules it cannot read as hand "
                              f"cases citing them, or listed with why not), each refusal a ConfigError naming the "
                              f"key, no key_hex in any error or in describe()  (C4, C2, S1, S3, E2, H2, Z1)")


def _zones_cells():
    import glob
    import os
    from kernel.config import CellConfig
    here = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
    for path in sorted(glob.glob(os.path.join(here, "workcell", "cells", "*.toml"))):
        with open(path, encoding="utf-8") as f:
            text = f.read()
        cfg = CellConfig.from_toml(text)
        if cfg.profile == "zones" and dict(cfg.approach).get("kind") == "horizontal":
            yield os.path.basename(path), text, cfg


DANGER = 'kind = "danger"\ncircle = [0.0, 0.0, 3.2]'
WARNING = 'kind = "warning"\ncircle = [0.0, 0.0, 4.5]'


def iso13855_s_mm(cfg) -> float:
    """Z1 in seed 001's words (eq. 1, horizontal approach): S = K x ΣT + C + S_R + S_T + S_W, C = max(850, 1200 -
    0.4 H), ΣT = the largest required TTL + skew + max_cycle + output latency + stopping time + perception delay."""
    t = cfg.timing
    ttl = max([t.ttl_ns] + [s.ttl_ns for s in cfg.sources if s.required])
    sigma_t = (ttl + t.skew_ns + t.max_cycle_ns + t.output_latency_ns + t.stopping_time_ns
               + t.perception_delay_ns) / 1e9
    a = dict(cfg.approach)
    return a["K_mm_s"] * sigma_t + max(850.0, 1200.0 - 0.4 * a["height_mm"]) + a["S_R_mm"] + a["S_T_mm"] + a["S_W_mm"]


def z1_problems() -> tuple[list[str], int]:
    from kernel.config import CellConfig, ConfigError
    problems, cases = [], 0
    for label, text, cfg in _zones_cells():
        cases += 1
        expected = iso13855_s_mm(cfg)
        if abs(cfg.danger_distance_mm - expected) > 1e-6:
            problems.append(f"{label}: S = {cfg.danger_distance_mm:.3f} mm, ISO 13855 gives {expected:.3f} mm")
        if DANGER not in text or WARNING not in text or cfg.machine_position != (0.0, 0.0):
            problems.append(f"{label}: the check expects the danger and warning circles around the origin")
            continue
        hazard_m = cfg.mask.radius if cfg.mask is not None else 0.0
        needed = hazard_m + expected / 1000.0
        for radius, accept in ((needed - 0.01, False), (needed + 0.01, True)):
            cases += 1
            changed = text.replace(DANGER, f'kind = "danger"\ncircle = [0.0, 0.0, {radius:.4f}]').replace(
                WARNING, f'kind = "warning"\ncircle = [0.0, 0.0, {max(4.5, needed + 1.0):.4f}]')
            try:
                CellConfig.from_toml(changed)
                accepted, why = True, ""
            except ConfigError as exc:
                accepted, why = False, str(exc)[:100]
            if accepted != accept:
                problems.append(f"{label}: a danger zone of {radius:.3f} m (S + hazard = {needed:.3f} m) "
                                f"{'accepted' if accepted else 'refused: ' + why}")
    if not cases:
        problems.append("no bundled zones cell with a horizontal approach")
    return problems, cases


def check_z1() -> dict:
    from proofs import model_checks
    return _line("Z1.danger_zone_sized_by_iso13855", ("Z1",), (z1_problems, model_checks.normal_approach_problems),
                 lambda n, m: f"kernel.config on the bundled zones cells ({n} configurations): S = K x ΣT + C + S_R + "
                              f"S_T + S_W as seed 001 eq. 1; a danger zone 1 cm short of S around the hazard refused, "
                              f"1 cm beyond accepted; the normal approach (S = 2000 T + C, then 1600 T + C, at least "
                              f"500 mm; at least 100 mm) in {m} calls over a grid of T and d, through kernel.config "
                              f"and a cell file  (Z1)")


def table_problems() -> tuple[list[str], int]:
    """T1, E2 on ``kernel.tables.validate_tables``: each profile's default tables pass; every matrix with one entry
    made less strict than the default is refused (one entry at a time, to every lower severity)."""
    import dataclasses
    from kernel.severity import Severity
    from kernel.tables import Tables, default_matrix, validate_tables
    problems, cases = [], 0
    for profile, zones in (("blockade", ()), ("zones", ("interlock", "danger", "warning")), ("zones", ("danger",
                                                                                                   "warning"))):
        default = default_matrix(profile, zones)
        cases += 1
        try:
            validate_tables(Tables(default), default)
        except ValueError as exc:
            problems.append(f"{profile} {zones}: the default tables are refused: {exc}")
        for m, row in enumerate(default.rows):
            for o, value in enumerate(row):
                for lower in (s for s in Severity if s < value):
                    rows = tuple(tuple(lower if (i, j) == (m, o) else v for j, v in enumerate(r))
                                 for i, r in enumerate(default.rows))
                    cases += 1
                    try:
                        validate_tables(Tables(dataclasses.replace(default, rows=rows)), default)
                        problems.append(f"{profile} {zones}: [{m}][{o}] = {lower.name} (default {value.name}) accepted")
                    except ValueError:
                        pass
    return problems, cases


def _malformed_transitions():
    """(what, transitions, the problems the definition check must name: (state or None, phrase)), each written from
    the rule ``kernel.tables.transition_problems`` states (known guards and targets, every state's last row
    'otherwise', every state reachable from INTERLOCK, S1), not from its code."""
    import dataclasses
    from kernel.severity import Severity
    from kernel.tables import FOLLOW_DEMAND, TRANSITIONS, Transition
    S, W, P, I = Severity.SAFE, Severity.WARN, Severity.STOP, Severity.INTERLOCK
    loop = tuple(Transition(s, "otherwise", s, "S2") for s in (S, W, P))
    ring = (Transition(I, "otherwise", I, "S2"), Transition(S, "otherwise", W, "S2"),
            Transition(W, "otherwise", P, "S2"), Transition(P, "otherwise", S, "S2"))
    def replaced(i, **change):
        return TRANSITIONS[:i] + (dataclasses.replace(TRANSITIONS[i], **change),) + TRANSITIONS[i + 1:]
    last_of = {state: max(i for i, t in enumerate(TRANSITIONS) if t.source == state) for state in Severity}
    first_i = next(i for i, t in enumerate(TRANSITIONS) if t.source == I and t.guard != "otherwise")
    cases = [("the loaded transitions", TRANSITIONS, set())]
    cases.append(("a row with an unknown guard", replaced(first_i, guard="reset_pressed"), {("INTERLOCK", "unknown guard")}))
    for bad in ("SAFE", 7, None):
        cases.append((f"a row with target {bad!r}", replaced(first_i, target=bad), {("INTERLOCK", "bad target")}))
    for state in Severity:
        rows = tuple(t for i, t in enumerate(TRANSITIONS) if i != last_of[state])
        cases.append((f"{state.name}'s 'otherwise' row dropped", rows, {(state.name, "'otherwise'")}))
        if state in (S, W):   # still reached through a row that follows the demand
            cases.append((f"{state.name} without rows", tuple(t for t in TRANSITIONS if t.source != state),
                          {(state.name, "'otherwise'")}))
    # reachability: only INTERLOCK's rows count from the start; rows of unreachable states reach nothing
    cases.append(("INTERLOCK latched for ever, the others in a ring", ring,
                  {(n, "unreachable") for n in ("SAFE", "WARN", "STOP")}))
    cases.append(("INTERLOCK only to STOP, STOP stays", (Transition(I, "otherwise", P, "S2"),) + loop,
                  {(n, "unreachable") for n in ("SAFE", "WARN")}))
    cases.append(("STOP follows the demand: SAFE and WARN reached through it",
                  (Transition(I, "otherwise", P, "S2"), Transition(P, "otherwise", FOLLOW_DEMAND, "S2"))
                  + loop[:2], set()))
    cases.append(("a chain INTERLOCK -> STOP -> WARN -> SAFE, each its own row",
                  (Transition(I, "reset_accepted", P, "S2"), Transition(I, "otherwise", I, "S2"),
                   Transition(P, "restart_ok", W, "S2"), Transition(P, "otherwise", P, "S2"),
                   Transition(W, "restart_ok", S, "S2"), Transition(W, "otherwise", W, "S2"),
                   Transition(S, "otherwise", S, "S2")), set()))
    return cases


def transition_table_problems() -> tuple[list[str], int]:
    """E2, S1 on ``kernel.tables.transition_problems`` (python-statemachine's rule: validate the machine when it is
    defined): the loaded transitions pass, and each malformed table gets exactly the problems its rule names, and
    ``validate_tables`` refuses it."""
    from kernel.tables import Tables, default_matrix, transition_problems, validate_tables
    problems = []
    cases = _malformed_transitions()
    default = default_matrix("blockade", ())
    for what, rows, want in cases:
        got = transition_problems(rows)
        named = {(state, phrase) for state, phrase in want if any(p.startswith(state) and phrase in p for p in got)}
        if named != want or len(got) != len(want):
            problems.append(f"transitions, {what}: problems {got}, the rule names {sorted(want)}")
        if want:
            try:
                validate_tables(Tables(default, transitions=rows), default)
                problems.append(f"transitions, {what}: validate_tables accepted them")
            except ValueError:
                pass
    return problems, len(cases)


def matrix_space_problems() -> tuple[list[str], int]:
    """T1, E2 on ``kernel.tables.matrix_problems``, exhaustively: every matrix of every profile's shape over the four
    severities (4^9 for the blockade profile, 4^3 and 4^2 for the zones profiles), refused exactly when the rule
    says (an entry laxer than the profile's default, or more severe than the entry inward of it across the machine's
    layers or the object's), and every matrix of another shape refused."""
    import itertools
    from kernel.severity import Severity
    from kernel.tables import Matrix, default_matrix, matrix_problems
    problems, cases = [], 0
    for profile, zones in (("blockade", ()), ("zones", ("interlock", "danger", "warning")),
                           ("zones", ("danger", "warning"))):
        default = default_matrix(profile, zones)
        n_rows, n_cols = len(default.rows), len(default.rows[0])
        for flat in itertools.product(tuple(Severity), repeat=n_rows * n_cols):
            rows = tuple(flat[r * n_cols:(r + 1) * n_cols] for r in range(n_rows))
            allowed = all(rows[m][o] >= default.rows[m][o]
                          and (m == 0 or rows[m - 1][o] >= rows[m][o]) and (o == 0 or rows[m][o - 1] >= rows[m][o])
                          for m in range(n_rows) for o in range(n_cols))
            got = matrix_problems(Matrix(default.machine_layers, default.object_layers, rows), default)
            cases += 1
            if allowed == bool(got):
                problems.append(f"{profile} {zones}: {[[v.name for v in r] for r in rows]} "
                                f"{'refused: ' + got[0] if got else 'accepted'}; the rule "
                                f"{'allows' if allowed else 'refuses'} it")
                if len(problems) > 12:
                    return problems, cases
        strictest = tuple((Severity.INTERLOCK,) * n_cols for _ in range(n_rows))
        for what, rows in (("a row fewer", strictest[:-1]), ("a row more", strictest + strictest[:1]),
                           ("a column fewer", tuple(r[:-1] for r in strictest)),
                           ("a column more", tuple(r + r[:1] for r in strictest)), ("no rows", ())):
            cases += 1
            if not matrix_problems(Matrix(default.machine_layers, default.object_layers, rows), default):
                problems.append(f"{profile} {zones}: a matrix with {what} accepted")
    cases += 1
    try:
        default_matrix("arm")
        problems.append("default_matrix('arm'), an unknown profile, returned a matrix")
    except ValueError:
        pass
    return problems, cases


def rule_table_problems() -> tuple[list[str], int]:
    """E2, T1 on ``kernel.tables.rule_problems`` and ``validate_tables``: the loaded rules pass; every rule left out,
    given twice, or demanding less than its floor (each lower severity) is refused naming it; a rule raised above
    its floor, up to INTERLOCK, passes (DESIGN §3: a rule's demand is configurable upwards only)."""
    import dataclasses
    from kernel.severity import Severity
    from kernel.tables import RULE_FLOOR, RULES, Tables, default_matrix, rule_problems, validate_tables
    default = default_matrix("blockade", ())
    cases = [("the loaded rules", RULES, None)]
    for i, rule in enumerate(RULES):
        cases.append((f"{rule.condition} left out", RULES[:i] + RULES[i + 1:], rule.condition))
        cases.append((f"{rule.condition} twice", RULES + (rule,), rule.condition))
        for severity in Severity:
            changed = RULES[:i] + (dataclasses.replace(rule, severity=severity),) + RULES[i + 1:]
            below = severity < RULE_FLOOR[rule.condition]
            cases.append((f"{rule.condition} demanding {severity.name}", changed, rule.condition if below else None))
    problems = []
    for what, rules, refused in cases:
        got = rule_problems(rules)
        named = [p for p in got if refused and f"'{refused}'" in p]
        if (refused is None) != (not got) or (refused and not named):
            problems.append(f"rules, {what}: problems {got}, {'refused naming ' + refused if refused else 'none'} "
                            f"expected")
        if refused:
            try:
                validate_tables(Tables(default, rules=rules), default)
                problems.append(f"rules, {what}: validate_tables accepted them")
            except ValueError:
                pass
    if set(RULE_FLOOR) != {r.condition for r in RULES}:
        problems.append(f"the loaded rules {sorted(r.condition for r in RULES)} are not those with a floor "
                        f"{sorted(RULE_FLOOR)}")
    return problems, len(cases)


def check_tables() -> dict:
    return _line("T1.laxer_matrix_refused", ("T1", "E2", "S1"),
                 (table_problems, matrix_space_problems, rule_table_problems, transition_table_problems),
                 lambda n, x, r, m: f"kernel.tables.validate_tables: {n} matrices, every entry of every profile's "
                              f"default at every lower severity refused, the defaults accepted; matrix_problems on "
                              f"all {x} matrices of every profile's shape and others: refused exactly when laxer "
                              f"than the default or not monotone; {r} rule tables, "
                              f"each rule left out, twice or below its floor refused naming it, raised accepted; "
                              f"{m} transition tables: those "
                              f"with an unknown guard or target, a state without its 'otherwise' row or states "
                              f"unreachable from INTERLOCK refused naming the fault, the loaded ones and well-formed "
                              f"variants accepted  (T1, E2, S1)", reach="code")


def check_energy() -> dict:
    from kernel.severity import Severity
    t0 = time.perf_counter()
    problems = [f"{s.name}.energy is {s.energy}" for s in Severity if s.energy != (s in (Severity.SAFE, Severity.WARN))]
    return {"name": "E1.energy_only_in_safe_or_warn", "status": "failed" if problems else "proved",
            "seconds": time.perf_counter() - t0, "reqs": ("E1",), "reach": "code",
            "detail": "kernel.severity.Severity.energy on all four states: energy in SAFE and WARN only  (E1)",
            "failure": "\n".join(problems)}


def check_model_domains() -> dict:
    from proofs import model_checks
    return _line("E2.models_refuse_arguments_outside_their_domain", ("E2",), (model_checks.domain_problems,),
                 lambda n: f"models.blockade, models.motion, models.iso13855, models.tagmatch, models.geometry: {n} "
                           f"calls, each argument outside its domain refused with a ValueError naming it as a whole "
                           f"phrase (which decide() turns into INTERLOCK), the valid calls answered as their "
                           f"docstrings say  (E2)")


def check_machine_motion() -> dict:
    from proofs import model_checks
    return _line("T2.machine_layers_hold_its_motion", ("T2",), (model_checks.motion_layer_problems,),
                 lambda n: f"models.motion.motion_blockade: {n} scenes; turning at 0.5 rad/s (moving along the "
                           f"heading, sideways on a holonomic base, standing still forwards or backwards, standing "
                           f"still holonomic): every sampled pose of the braking body inside the stop and warning "
                           f"layers; nothing turning: exactly the body stretched along the travel  (T2)")


def check_containment() -> dict:
    from proofs import model_checks
    return _line("T1.containment_by_brute_force", ("T1", "Z1", "H4"), (model_checks.contains_problems,),
                 lambda n: f"models.geometry.contains (zone nesting, the Z1 sizing, watched cells, a visible part "
                           f"inside its body): {n} shape pairs against dense boundary samples tested point by point  "
                           f"(T1, Z1, H4)")


def check_tag_matches() -> dict:
    from proofs import model_checks
    return _line("H2.tag_matches_by_definition", ("H2",), (model_checks.tag_match_problems,),
                 lambda n: f"models.tagmatch.match_tags: {n} scenes of up to 3 tags x 3 objects, each pair inside, "
                           f"exactly at or just beyond the match radius, ids repeated, the lists in many orders: the "
                           f"one-to-one candidate matches of the definition  (H2)")


# Each function makes one line of ``python -m proofs``; the fault campaign runs each as a unit of its own
# (``BOUNDED:<function>``), so that a fault costs only the lines that execute its function.
CHECKS = (check_energy, check_tables, check_seals, check_sequence_and_time, check_arbiter,
          check_claim_and_geometry_bounds, check_danger_from_every_source, check_layer_pairs, check_shadow,
          check_object_facts, check_config, check_z1, check_model_domains, check_machine_motion, check_containment,
          check_tag_matches)


def check() -> list[dict]:
    return [make() for make in CHECKS]


if __name__ == "__main__":
    for line in check():
        print(line["status"], line["name"], f"{line['seconds']:.1f}s", line["detail"], line["failure"])
