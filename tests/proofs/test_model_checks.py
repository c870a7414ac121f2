"""Negative controls of the bounded lines on the models and the configuration (proofs/model_checks.py,
proofs/config_rules.py): each check passes on the code as it is and finds a problem when a fault is planted in the
function it checks (through monkeypatch, in this process only). A check that passed either way would prove nothing.
"""
from __future__ import annotations

import models.geometry as geometry
import models.iso13855 as iso13855
import models.motion as motion
import models.tagmatch as tagmatch
from proofs import config_rules, model_checks


def test_every_check_passes_on_the_code_as_it_is():
    for check in (model_checks.domain_problems, model_checks.motion_layer_problems,
                  model_checks.normal_approach_problems, model_checks.contains_problems,
                  model_checks.tag_match_problems, config_rules.config_rule_problems):
        problems, cases = check()
        assert problems == [] and cases > 0, (check.__name__, problems[:3])


def test_layers_that_do_not_sweep_the_rotation_are_found(monkeypatch):
    original = motion._turning_body
    monkeypatch.setattr(motion, "_turning_body", lambda x, y, h, turn, length, width, sagitta:
                        original(x, y, h, 0.0, length, width, sagitta))
    problems, _ = model_checks.motion_layer_problems()
    assert any("turning" in p for p in problems)


def test_layers_whose_paths_do_not_spread_are_found(monkeypatch):
    original = motion._path_region
    monkeypatch.setattr(motion, "_path_region", lambda directions, spread, distance:
                        original(directions, 0.0, distance))
    assert model_checks.motion_layer_problems()[0]


def test_a_guard_that_no_longer_refuses_is_found(monkeypatch):
    monkeypatch.setattr(iso13855, "_non_negative", lambda value, name: value)   # negative times pass
    problems, _ = model_checks.domain_problems()
    assert any("response time" in p for p in problems)


def test_the_normal_approach_without_its_500_mm_floor_is_found(monkeypatch):
    def without_floor(T_s, d_mm):
        s = iso13855.K_WALK_MM_S * T_s + iso13855.c_intrusion_mm(d_mm)
        return max(iso13855.K_BODY_MM_S * T_s + iso13855.c_intrusion_mm(d_mm), 100.0) if s > 500.0 else max(s, 100.0)
    monkeypatch.setattr(iso13855, "minimum_distance_normal", without_floor)
    assert model_checks.normal_approach_problems()[0]


def test_containment_that_ignores_the_outer_radius_is_found(monkeypatch):
    original = geometry.contains
    monkeypatch.setattr(geometry, "contains", lambda outer, inner, *a:
                        original(geometry.Shape(outer.core, outer.radius + 0.01), inner, *a))
    problems, _ = model_checks.contains_problems()
    assert problems


def test_a_tag_matched_beyond_its_radius_is_found(monkeypatch):
    monkeypatch.setattr(tagmatch, "point_distance", lambda shape, x, y: geometry.point_distance(shape, x, y) - 1e-3)
    assert model_checks.tag_match_problems()[0]


def test_a_rule_the_parser_drops_is_found(monkeypatch):
    import kernel.config as config
    monkeypatch.setattr(config, "MAX_REASON_CHARS", config.MAX_REASON_CHARS + 1)   # one character more accepted
    problems, _ = config_rules.config_rule_problems()
    assert any("512" in p or "513" in p for p in problems), problems[:3]
