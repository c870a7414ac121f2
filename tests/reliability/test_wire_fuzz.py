"""Wire fuzz of `Arbiter.submit` (issue 15 part 1) over every claim kind of the seed 001 cell, expectations from the
independent checker (tests/reliability/checker.py), not from kernel/validate.py:

- no exception from `submit` or `decide`, and every verdict carries a typed reason;
- nothing the kernel accepts breaks a rule the checker applies (the kernel accepted => the checker accepted);
- `decide` after the hostile claim never raises. (The fuzzed kernel is primed up to INTERLOCK, never reset, so
  "never energy without fresh valid evidence" is judged live, by the soak: benchmarks/soak.py.)

Budget: FUZZ_EXAMPLES examples (default 300 in the suite, 1,000 in `make fuzz`). The long campaign of `make fuzz`
(10^6 cases, the same mutation classes from a seeded generator, energy judged too, each submit's cost recorded) is
tests/reliability/wire_campaign.py: hypothesis spends most of an example on generating and shrinking, which is
what a CI budget wants and a 10^6 campaign cannot afford. The claims follow docs/WIRE_FORMAT.md (t_ns and seq as
decimal strings, RFC 8785).
"""
from __future__ import annotations

import copy
import json
import os
from pathlib import Path

from hypothesis import HealthCheck, given, settings, strategies as st

from kernel import Arbiter, CellConfig, Reason
from tests.reliability.checker import Checker, load_cell, seal

ROOT = Path(__file__).resolve().parents[2]
CELL_TEXT = (ROOT / "workcell" / "cells" / "seed001.toml").read_text()
CFG = CellConfig.from_toml(CELL_TEXT)
CELL = load_cell(CELL_TEXT)
MS = 1_000_000
T0 = 10_000 * MS
EXAMPLES = int(os.environ.get("FUZZ_EXAMPLES", 300))
FULL = format(CFG.grid.full_mask, "x")
KEYS = {s.id: s.key for s in CELL.sources.values()}
MODES = {s.id: s.integrity for s in CELL.sources.values()}

HOSTILE = [float("nan"), float("inf"), float("-inf"), 1e308, -0.0, True, False, None, 2 ** 63, -1, 2 ** 63 - 1,
           2 ** 64, "x" * (1 << 20), [], {}, "", 0, 1.5, "0", [[[[]]]], {"a": 1}]


def _deep(n: int):
    v = []
    for _ in range(n):
        v = [v]
    return v


HOSTILE_BIG = [_deep(1000), [{"id": f"o{i}"} for i in range(100_000)]]


def base(source: str, seq: int, t_ns: int, epoch: int = 0) -> dict:
    kind = CELL.sources[source].kind
    body = {"objects": {"coverage": FULL, "objects": []},
            "tags": {"tags": [{"tag": "T-1", "position": [1.0, 2.0], "dispersion": 0.15}]},
            "people_count": {"count": 0, "rezero": False}}[kind]
    c = {"schema": "safeconfirm.claim", "version": 1, "kind": kind, "source": source, "epoch": epoch,
         "seq": str(seq), "t_ns": str(t_ns), "body": copy.deepcopy(body)}
    return seal(c, MODES[source], KEYS[source])


def _paths(c, prefix=()):
    yield prefix
    if isinstance(c, dict):
        for k, v in c.items():
            yield from _paths(v, prefix + (k,))
    elif isinstance(c, list):
        for i, v in enumerate(c):
            yield from _paths(v, prefix + (i,))


def _set(c, path, value):
    for p in path[:-1]:
        c = c[p]
    c[path[-1]] = value


def _del(c, path):
    for p in path[:-1]:
        c = c[p]
    del c[path[-1]]


@st.composite
def hostile_claims(draw):
    source = draw(st.sampled_from(sorted(CELL.sources)))
    seq = draw(st.sampled_from([1, 2, 5, 2 ** 63 - 2, 2 ** 63 - 1]))
    epoch = draw(st.sampled_from([0, 0, 1, 2 ** 31 - 1]))
    dt = draw(st.sampled_from([0, -1, 5 * MS, -300 * MS, 10 * MS, 11 * MS, 10 ** 15, -(10 ** 15)]))
    c = base(source, seq, T0 + 100 * MS + dt, epoch)
    op = draw(st.sampled_from(["replace", "replace", "delete", "extra", "bytes", "nondict", "valid", "resend"]))
    if op in ("replace", "delete"):
        paths = [p for p in _paths(c) if p]
        path = draw(st.sampled_from(paths))
        if op == "replace":
            value = draw(st.sampled_from(HOSTILE + ([draw(st.sampled_from(HOSTILE_BIG))] if draw(st.booleans())
                                                    else [])))
            _set(c, path, value)
        else:
            _del(c, path)
    elif op == "extra":
        where = draw(st.sampled_from([(), ("body",)]))
        target = c
        for p in where:
            target = target[p]
        target[draw(st.sampled_from(["extra", "Seq", "hmac", "crc32", "meta"]))] = draw(st.sampled_from(HOSTILE))
    elif op == "bytes":
        text = bytearray(json.dumps(c).encode())
        for _ in range(draw(st.integers(1, 4))):
            i = draw(st.integers(0, len(text) - 1))
            text[i] = draw(st.integers(0, 255))
        try:
            c = json.loads(text.decode("utf-8"))
        except ValueError:
            return source, text.decode("latin-1"), False
    elif op == "nondict":
        return source, draw(st.sampled_from([None, 1, "claim", [c], b"{}", 1.5])), False
    reseal = op != "bytes" and draw(st.booleans()) and isinstance(c, dict)
    if reseal and op != "resend":
        try:
            c = seal(c, MODES[source], KEYS[source], CELL.bounds)   # beyond the bounds: left as it is
        except (ValueError, TypeError, RecursionError):
            pass
    return source, c, op == "resend"


def primed():
    """A kernel and the checker that both saw a fresh valid claim from every source at T0."""
    arb, chk = Arbiter(CFG), Checker(CELL)
    for i, s in enumerate(sorted(CELL.sources)):
        c = base(s, 1, T0 - 5 * MS)
        v = arb.submit(copy.deepcopy(c), T0)
        assert v.accepted, (s, v)
        assert chk.offer_claim(c, T0) == "accepted"
    return arb, chk


@settings(max_examples=EXAMPLES, deadline=None, derandomize=True, database=None,
          suppress_health_check=list(HealthCheck))
@given(hostile_claims())
def test_submit_never_raises_and_accepts_only_what_the_checker_accepts(case):
    source, claim, resend = case
    arb, chk = primed()
    now = T0 + 100 * MS
    if resend:                                     # a valid HMAC on a replayed frame: the priming claim again
        claim = base(source, 1, T0 - 5 * MS)
    mine = chk.offer_claim(claim, now)         # the checker only reads it (a 1,000-deep list defeats deepcopy)
    v = arb.submit(claim, now)
    assert isinstance(v.reason, Reason)
    if v.accepted:
        assert mine == "accepted", (v, mine)
    for later in (now, now + 150 * MS, now + 400 * MS):
        d = arb.decide(later)
        assert not d.energy or not chk.unsupported(later), (d, chk.unsupported(later))


import pytest                                                     # noqa: E402


@pytest.mark.parametrize("source", sorted(CELL.sources))
@pytest.mark.parametrize("older_ms", [150, 105])
def test_a_new_epoch_never_goes_back_in_sampling_time(source, older_ms):
    arb, chk = primed()                                             # newest accepted t_ns: T0 - 5 ms
    claim = base(source, 1, T0 + 100 * MS - older_ms * MS, epoch=1)  # fresh (age < TTL), but sampled earlier
    assert chk.offer_claim(copy.deepcopy(claim), T0 + 100 * MS) == "time_not_increasing"
    assert not arb.submit(claim, T0 + 100 * MS).accepted
