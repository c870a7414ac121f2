"""Blockade layers (T2; seed 000 §2.3): nesting, people dilated by K x T in every direction, class margins only
enlarge, machine layers swept along the braking path and monotone in speed."""
from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from models.blockade import Blockade, Layer, braking_distance, person_blockade
from tests.models.seed000_layers import machine_blockade
from models.geometry import Shape, contains
from tests.models.oracles import hull_samples, point_outside_certain
from tests.models.strategies import shapes

THETA = np.linspace(0.0, 2 * math.pi, 360, endpoint=False)
DIRS = np.stack([np.cos(THETA), np.sin(THETA)], axis=1)


def support(shape: Shape, dirs=DIRS) -> np.ndarray:
    """h(u) = max over the shape of x.u: the shape's reach in each direction (independent of the code)."""
    return (np.asarray(shape.core) @ dirs.T).max(axis=0) + shape.radius


def _layer_points(shape: Shape):
    for qx, qy in hull_samples(shape.core, per_pair=8, interior=3):
        for k in range(8):
            t = 2 * math.pi * k / 8
            yield float(qx + shape.radius * math.cos(t)), float(qy + shape.radius * math.sin(t))


def _assert_nested(b: Blockade):
    assert contains(b.stop, b.object) and contains(b.warning, b.stop) and contains(b.warning, b.object)
    # Sampled check, independent of contains(): no point of an inner layer is certainly outside the next one.
    for inner, outer in ((b.object, b.stop), (b.stop, b.warning)):
        for x, y in _layer_points(inner):
            assert not point_outside_certain(outer, x, y)


speeds = st.floats(0.1, 3.0)
times = st.floats(0.01, 1.0)
margins = st.floats(0.0, 1.0)


@settings(max_examples=60, deadline=None)
@given(shapes(), speeds, times, margins, margins)
def test_person_layers_nest_and_grow_by_KT_in_every_direction(body, k, t, warn, cls):
    b = person_blockade(body, k, t, warn, cls)
    _assert_nested(b)
    # Every direction, not only the direction of travel: people turn.
    assert np.allclose(support(b.stop) - support(body), k * t + cls, atol=1e-9)
    assert np.allclose(support(b.warning) - support(b.stop), warn, atol=1e-9)


@settings(max_examples=60, deadline=None)
@given(shapes(), speeds, times, margins, st.floats(0.001, 1.0))
def test_a_class_margin_only_enlarges(body, k, t, warn, cls):
    human = person_blockade(body, k, t, warn)
    labelled = person_blockade(body, k, t, warn, cls)
    assert contains(labelled.stop, human.stop) and contains(labelled.warning, human.warning)
    assert not contains(human.stop, labelled.stop)


def test_person_worked_numbers():
    # K = 1.6 m/s, T = 0.67 s (DESIGN §7's ΣT): stop margin 1.072 m around a 0.3 m body disc -> radius 1.372 m;
    # a 0.5 m warning margin makes 1.872 m.
    b = person_blockade(Shape.circle(0, 0, 0.3), 1.6, 0.67, 0.5)
    assert b.stop.radius == pytest.approx(1.372) and b.warning.radius == pytest.approx(1.872)
    assert b.layer(Layer.OBJECT) is b.object and b.layer(Layer.STOP) is b.stop
    assert b.layer(Layer.WARNING) is b.warning


def test_braking_distance_oracles():
    # v = 2 m/s, t_r = 0.5 s, a = 2 m/s^2: 2 x 0.5 + 2^2 / (2 x 2) = 1 + 1 = 2 m.
    assert braking_distance(2.0, 0.5, 2.0) == pytest.approx(2.0)
    # v = 1.5 m/s, t_r = 0.1 s, a = 3 m/s^2: 0.15 + 2.25 / 6 = 0.15 + 0.375 = 0.525 m.
    assert braking_distance(1.5, 0.1, 3.0) == pytest.approx(0.525)
    # Standing still: nothing to brake.
    assert braking_distance(0.0, 0.3, 1.0) == 0.0


headings = st.floats(-math.pi, math.pi)


@settings(max_examples=60, deadline=None)
@given(shapes(), headings, st.floats(0.0, 2.0), st.floats(0.0, 0.5), st.floats(0.5, 3.0), margins, margins,
       st.floats(0.0, 1.0))
def test_machine_layers_nest_and_reach_the_braking_distance(body, heading, v, t_r, a, m, w, tw):
    b = machine_blockade(body, heading, v, t_r, a, m, w, tw)
    _assert_nested(b)
    u = np.array([[math.cos(heading), math.sin(heading)]])
    brake = v * t_r + v * v / (2 * a)   # restated physics, not the code: seed 000 §2.3's stopping distance
    # Ahead: body + margin + full braking distance; behind: body + margin only.
    assert support(b.stop, u)[0] == pytest.approx(support(body, u)[0] + m + brake, abs=1e-9)
    assert support(b.stop, -u)[0] == pytest.approx(support(body, -u)[0] + m, abs=1e-9)
    assert support(b.warning, u)[0] == pytest.approx(support(b.stop, u)[0] + w + v * tw, abs=1e-9)


@settings(max_examples=60, deadline=None)
@given(shapes(), headings, st.floats(0.0, 2.0), st.floats(0.0, 2.0), st.floats(0.0, 0.5), st.floats(0.5, 3.0),
       margins, margins, st.floats(0.0, 1.0))
def test_machine_layers_are_monotone_in_speed(body, heading, v1, v2, t_r, a, m, w, tw):
    slow, fast = sorted((v1, v2))
    b1 = machine_blockade(body, heading, slow, t_r, a, m, w, tw)
    b2 = machine_blockade(body, heading, fast, t_r, a, m, w, tw)
    assert contains(b2.stop, b1.stop) and contains(b2.warning, b1.warning)
    u = np.array([[math.cos(heading), math.sin(heading)]])
    assert support(b2.stop, u)[0] >= support(b1.stop, u)[0] - 1e-12


def test_machine_stop_layer_contains_the_seed_ellipse():
    # Seed 000 §2.3: the stop area is an ellipse around the object, long axis along the motion, as long as the
    # braking distance. For a disc body of radius rho swept by L = brake along the heading with margin m, the
    # stop layer is a stadium of half-width R = rho + m; the ellipse centred on the swept segment with semi-axes
    # (L/2 + R, R) lies inside it (at |x| > L/2: (x - L/2)^2 <= R^2 x^2 / (L/2 + R)^2 for x <= L/2 + R).
    rho, m, heading = 0.4, 0.2, 0.7
    b = machine_blockade(Shape.circle(1.0, -2.0, rho), heading, 1.5, 0.2, 1.0, m, 0.3, 0.5)
    L = braking_distance(1.5, 0.2, 1.0)            # 0.3 + 1.125 = 1.425 m
    assert L == pytest.approx(1.425)
    R = rho + m
    ux, uy = math.cos(heading), math.sin(heading)
    cx, cy = 1.0 + ux * L / 2, -2.0 + uy * L / 2
    for k in range(720):
        t = 2 * math.pi * k / 720
        ex, ey = (L / 2 + R) * math.cos(t), R * math.sin(t)
        x, y = cx + ex * ux - ey * uy, cy + ex * uy + ey * ux
        assert b.stop.contains_point(x, y)


@pytest.mark.parametrize("call, message", [
    (lambda: person_blockade(Shape.circle(0, 0, 1), 0.0, 0.5, 0.1), "approach speed"),
    (lambda: person_blockade(Shape.circle(0, 0, 1), 1.6, -0.5, 0.1), "response time"),
    (lambda: person_blockade(Shape.circle(0, 0, 1), 1.6, 0.5, -0.1), "warning margin"),
    (lambda: person_blockade(Shape.circle(0, 0, 1), 1.6, 0.5, 0.1, -0.2), "class margin"),
    (lambda: person_blockade((0, 0), 1.6, 0.5, 0.1), "Shape"),
    (lambda: braking_distance(-1.0, 0.1, 1.0), "speed"),
    (lambda: braking_distance(1.0, math.nan, 1.0), "reaction time"),
    (lambda: braking_distance(1.0, 0.1, 0.0), "deceleration"),
    (lambda: machine_blockade(Shape.circle(0, 0, 1), math.inf, 1, 0.1, 1, 0, 0, 0), "heading"),
    (lambda: machine_blockade(Shape.circle(0, 0, 1), 0, 1, 0.1, 1, -1, 0, 0), "stop margin"),
    (lambda: machine_blockade(Shape.circle(0, 0, 1), 0, 1, 0.1, 1, 0, 0, -1), "warning time"),
    (lambda: Blockade(Shape.circle(0, 0, 1), Shape.circle(0, 0, 2), Shape.circle(0, 0, 3)).layer(7), "layer"),
])
def test_bad_input_raises(call, message):
    with pytest.raises(ValueError, match=message):
        call()
