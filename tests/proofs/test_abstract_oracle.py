"""abstract() against brute-force oracles on the DESIGN §7 cell (circular zones: danger 3.2 m, warning 4.5 m).

Overlaps (T1): the proof line ``T1.layer_pairs_by_definition`` (proofs/bounded.py) checks them against the exact
circle test and the pair-by-pair definition; here it is shown to hold and to fail on planted faults. V1: a watched
cell taken out of the coverage becomes an unobserved object meeting the zones that cell lies in. C2: the ages abstract() measures against the definition
(now - t_eff), and the step's judgement of them against DESIGN §3's words.
"""
from __future__ import annotations

from kernel.abstract import CellGeometry, Context, abstract, limits_of
from kernel.facts import TimingInput
from kernel.step import source_health
from kernel.validate import check_claim
from kernel import wire
from models.grid import format_mask
from proofs.traces import MS, design7_config

CFG = design7_config()
GEO = CellGeometry(CFG)


def facts_for(claim_raw, now):
    claim = check_claim(claim_raw, now, CFG, None)
    assert not hasattr(claim, "reason"), claim
    return abstract(CFG, GEO, Context(now, {"cam1": claim}, 0.0, False))


def person_claim(x, y, r, coverage=None, t=0):
    cover = coverage if coverage is not None else format_mask(CFG.grid.full_mask)
    objs = [wire.object_entry("p", [[x, y]], "human", radius=r)]
    return wire.seal(wire.objects_claim("cam1", 0, 1, t, cover, objs), "crc32")


def test_the_layer_pairs_check_holds_and_sees_planted_faults(monkeypatch):
    """The proof line T1.layer_pairs_by_definition (proofs/bounded.py) holds on the code, and fails on three
    planted faults in ``layer_pairs``: the zones branch deleted (object layers in a zones cell), the nested pairs
    dropped (the short cut taken for the answer), the object's own cells ignored."""
    import kernel.abstract as A
    from proofs import bounded
    assert bounded.check_layer_pairs()["status"] == "proved"
    original = A.layer_pairs

    def as_blockade(body, cells, cls, geo, layers):
        pretend = type("Geo", (), {"cfg": type("Cfg", (), {"profile": "blockade"})(),
                                   "object_margins": geo.object_margins, "person_layers": geo.person_layers})()
        return original(body, cells, cls, pretend, layers)

    def nested_dropped(body, cells, cls, geo, layers):
        return frozenset(p for p in original(body, cells, cls, geo, layers) if p[0] == 0 or p[1] == 0)

    def cells_ignored(body, cells, cls, geo, layers):
        return original(body, 0, cls, geo, layers)

    for broken in (as_blockade, nested_dropped, cells_ignored):
        monkeypatch.setattr(A, "layer_pairs", broken)
        assert bounded.check_layer_pairs()["status"] == "failed", broken.__name__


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


def test_the_layer_speed_check_sees_layers_sized_by_the_reported_speed_only(monkeypatch):
    """T2's half of T1.layer_pairs_by_definition fails when the AGV's layers are built for the speed it reports
    instead of max(reported, permitted) (issue 12's planted fault T2-reported-speed-only)."""
    import math

    import kernel.abstract as A
    from proofs import bounded
    assert bounded.layer_speed_problems()[0] == []
    original = A.motion_blockade

    def reported_only(x, y, heading, vx, vy, *rest, permitted_speed_mps, **kw):
        return original(x, y, heading, vx, vy, *rest, permitted_speed_mps=math.hypot(vx, vy), **kw)

    monkeypatch.setattr(A, "motion_blockade", reported_only)
    problems, _ = bounded.layer_speed_problems()
    assert any("reporting 0.0 m/s" in p for p in problems)


def test_the_blind_region_check_sees_a_shadow_dropped_or_an_allowance_widened(monkeypatch):
    """V1.unobserved_cells_by_brute_force (proofs/bounded.py) fails when the shadow beyond the allowance is no longer
    an unobserved region (issue 12's planted fault V1-shadow-beyond-allowance-dropped) and when the allowance is
    taken 0.3 m wider than configured."""
    import kernel.abstract as A
    from proofs import bounded
    assert bounded.check_shadow()["status"] == "proved"
    regions, attribute = A.unknown_regions, A.attribute_shadow

    def shadow_dropped(cfg, ctx, seen, layers):
        return [(ident, cells) for ident, cells in regions(cfg, ctx, seen, layers) if not ident.startswith("shadow:")]

    def widened(s, cfg):
        rule = cfg.exception_for(s.tag)
        cx, cy = s.obj.body.centroid()
        allowance = A.cells_inside_circle(cfg.grid, cx, cy, rule.envelope_radius_m + rule.shadow_allowance_m + 0.3)
        s.shadow, s.cells = s.obj.cells & ~allowance, s.obj.cells & allowance

    monkeypatch.setattr(A, "unknown_regions", shadow_dropped)
    assert bounded.check_shadow()["status"] == "failed"
    monkeypatch.setattr(A, "unknown_regions", regions)
    monkeypatch.setattr(A, "attribute_shadow", widened)
    assert bounded.check_shadow()["status"] == "failed"
    monkeypatch.setattr(A, "attribute_shadow", attribute)


def test_the_object_facts_check_sees_planted_faults(monkeypatch):
    """H1.object_facts_by_definition (proofs/bounded.py) holds on the code and fails when a person detector's
    detection no longer lends human evidence, when the distances to unobserved cells are dropped, and when a
    detector is taken to cover every needed cell whatever its coverage."""
    import kernel.abstract as A
    from proofs import bounded
    assert bounded.check_object_facts()["status"] == "proved"
    distances, covering = A.distances_from, A.covering_detectors

    def no_regions(s, seen, regions, grid):
        return distances(s, seen, (), grid)

    def coverage_ignored(s, cfg, ctx):
        needed, covered = covering(s, cfg, ctx)
        return needed, tuple((source, needed) for source, _ in covered)

    for name, broken in (("person_detector_ids", lambda cfg: frozenset()), ("distances_from", no_regions),
                         ("covering_detectors", coverage_ignored)):
        monkeypatch.setattr(A, name, broken)
        assert bounded.check_object_facts()["status"] == "failed", name
        monkeypatch.undo()
