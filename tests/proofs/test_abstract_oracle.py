"""abstract() against brute-force oracles on the DESIGN §7 cell (circular zones: danger 3.2 m, warning 4.5 m).

Soundness (geometry may over-approximate, never under-approximate): whenever the exact circle-circle test says
a person's body meets a zone, abstract() reports that overlap. Bounded precision: far enough outside (more than one
grid cell plus the layer margins), it reports none. V1: a watched cell taken out of the coverage becomes an
unobserved object meeting the zones that cell lies in. C2: the ages abstract() measures against the definition
(now - t_eff), and the step's judgement of them against DESIGN §3's words.
"""
from __future__ import annotations

import math

from kernel.abstract import CellGeometry, Context, abstract, limits_of
from kernel.facts import TimingInput
from kernel.step import source_health
from kernel.validate import check_claim
from kernel import wire
from models.grid import format_mask
from proofs.traces import MS, design7_config

CFG = design7_config()
GEO = CellGeometry(CFG)
RADII = (3.2, 4.5)   # danger, warning


def facts_for(claim_raw, now):
    claim = check_claim(claim_raw, now, CFG, None)
    assert not hasattr(claim, "reason"), claim
    return abstract(CFG, GEO, Context(now, {"cam1": claim}, 0.0, False))


def person_claim(x, y, r, coverage=None, t=0):
    cover = coverage if coverage is not None else format_mask(CFG.grid.full_mask)
    objs = [wire.object_entry("p", [[x, y]], "human", radius=r)]
    return wire.seal(wire.objects_claim("cam1", 0, 1, t, cover, objs), "crc32")


def test_person_overlaps_are_sound_and_tight():
    checked = 0
    for k in range(0, 64):
        d = 2.0 + k * 0.05
        for angle in (0.0, 0.7, 2.2):
            for r in (0.1, 0.3):
                x, y = d * math.cos(angle), d * math.sin(angle)
                a = facts_for(person_claim(x, y, r), 10 * MS)
                obj = next(o for o in a.facts.objects if o.ident.endswith("p") or o.source == "cam1")
                layers = {m for m, _ in obj.overlaps}
                for m, radius in enumerate(RADII):
                    exact = d - r <= radius                   # the body meets the zone's disc
                    if exact:
                        assert m in layers, (d, r, m, obj)    # never under-approximate
                    if d - r > radius + CFG.grid.res + 1e-6:
                        assert m not in layers, (d, r, m, obj)
                checked += 1
    assert checked == 64 * 3 * 2


def test_unobserved_cell_is_an_unknown_object():
    full = CFG.grid.full_mask
    for x, y, zones in ((1.0, 0.1, {0, 1}), (4.0, 0.1, {1}), (0.1, -3.9, {1})):
        cell = CFG.grid.cell_index(x, y)
        claim = wire.seal(wire.objects_claim("cam1", 0, 1, 0, format_mask(full & ~(1 << cell)), []), "crc32")
        a = facts_for(claim, 10 * MS)
        unobserved = [o for o in a.facts.objects if o.unobserved]
        assert len(unobserved) == 1
        assert {m for m, _ in unobserved[0].overlaps} >= zones
        assert not unobserved[0].tag and not unobserved[0].counts_as_person


def test_freshness_facts_match_the_definition():
    """abstract() measures the age now - t_eff (t_eff = min(t, now at submit)); the step judges it against the
    source's own TTL and loss timeout: fresh iff age < TTL, lost iff age >= loss timeout or never heard."""
    ttl, loss = CFG.timing.ttl_ns, CFG.timing.loss_timeout_ns
    claim = check_claim(person_claim(5.5, 0.0, 0.1, t=0), 0, CFG, None)
    limits = limits_of(CFG)
    for now in (0, 1, ttl - 1, ttl, ttl + 1, loss - 1, loss, loss + 1):
        facts = abstract(CFG, GEO, Context(now, {"cam1": claim}, 0.0, False)).facts
        (cam,) = [s for s in facts.sources if s.ident == "cam1"]
        age = now - claim.t_eff
        assert cam.age_ns == age
        health = source_health(facts, TimingInput(now), limits)
        assert (("cam1" in health.lost) == (age >= loss)) and (("cam1" in health.stale) == (ttl <= age < loss))
        assert (health.evidence_since is not None) == (age < ttl)
    facts = abstract(CFG, GEO, Context(0, {}, 0.0, False)).facts
    health = source_health(facts, TimingInput(0), limits)
    assert health.lost == ("cam1",) and health.evidence_since is None
