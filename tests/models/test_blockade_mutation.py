"""models.blockade: bad layer parameters are refused with a message that starts with the offending quantity."""
from __future__ import annotations

import math
import re

import pytest

from models.blockade import braking_distance, person_blockade
from tests.models.seed000_layers import machine_blockade
from models.geometry import Shape

BODY = Shape.circle(0.0, 0.0, 0.3)
PERSON_OK = dict(approach_speed_mps=1.6, response_time_s=0.67, warning_margin_m=0.5, class_margin_m=0.1)
BRAKE_OK = dict(speed_mps=2.0, reaction_time_s=0.5, deceleration_mps2=2.0)
MACHINE_OK = dict(heading_rad=0.7, speed_mps=1.5, reaction_time_s=0.2, deceleration_mps2=1.0, stop_margin_m=0.2,
                  warning_margin_m=0.3, warning_time_s=0.5)


def _starts_with(field: str) -> str:
    return "^" + re.escape(field) + " must be "


@pytest.mark.parametrize("arg, bad, field", [
    ("approach_speed_mps", 0.0, "approach speed K (m/s)"),
    ("approach_speed_mps", math.nan, "approach speed K (m/s)"),
    ("response_time_s", -0.5, "response time T (s)"),
    ("response_time_s", 0.0, "response time T (s)"),
    ("warning_margin_m", -0.1, "warning margin (m)"),
    ("class_margin_m", -0.2, "class margin (m)"),
])
def test_person_blockade_refuses_a_bad_parameter_naming_it(arg, bad, field):
    """A zero K or T (which would drop the stop margin) or a negative margin is refused, naming the quantity."""
    with pytest.raises(ValueError, match=_starts_with(field)):
        person_blockade(BODY, **dict(PERSON_OK, **{arg: bad}))


@pytest.mark.parametrize("arg, bad, field", [
    ("speed_mps", -1.0, "speed (m/s)"),
    ("reaction_time_s", -0.1, "reaction time (s)"),
    ("deceleration_mps2", 0.0, "deceleration (m/s^2)"),
])
def test_braking_distance_refuses_a_bad_parameter_naming_it(arg, bad, field):
    """A negative speed or reaction time, or no deceleration (the machine would never stop), is refused by name."""
    with pytest.raises(ValueError, match=_starts_with(field)):
        braking_distance(**dict(BRAKE_OK, **{arg: bad}))


@pytest.mark.parametrize("arg, bad, field", [
    ("heading_rad", math.inf, "heading (rad)"),
    ("speed_mps", -1.0, "speed (m/s)"),
    ("stop_margin_m", -0.2, "stop margin (m)"),
    ("warning_margin_m", -0.3, "warning margin (m)"),
    ("warning_time_s", -0.5, "warning time (s)"),
    ("reaction_time_s", math.nan, "reaction time (s)"),
    ("deceleration_mps2", -1.0, "deceleration (m/s^2)"),
])
def test_machine_blockade_refuses_a_bad_parameter_naming_it(arg, bad, field):
    """Each bad machine parameter is refused with a message that starts with that parameter's name."""
    with pytest.raises(ValueError, match=_starts_with(field)):
        machine_blockade(BODY, **dict(MACHINE_OK, **{arg: bad}))


@pytest.mark.parametrize("build, who", [
    (lambda body: person_blockade(body, **PERSON_OK), "person_blockade"),
    (lambda body: machine_blockade(body, **MACHINE_OK), "machine_blockade"),
])
@pytest.mark.parametrize("body", [(0.0, 0.0), None, "disc"])
def test_a_body_that_is_not_a_shape_is_refused_saying_so(build, who, body):
    """A tuple, None or string body is refused: the message names the function and that it needs a Shape body."""
    with pytest.raises(ValueError, match="^" + who + " needs a Shape body"):
        build(body)


def test_valid_parameters_still_build_the_hand_calculated_layers():
    """The baseline for the refusals: stop radius 0.3 + 1.6 x 0.67 + 0.1 = 1.472 m, warning 1.972 m; braking 2 m."""
    b = person_blockade(BODY, **PERSON_OK)
    assert b.stop.radius == pytest.approx(1.472) and b.warning.radius == pytest.approx(1.972)
    assert braking_distance(**BRAKE_OK) == pytest.approx(2.0)
    assert machine_blockade(BODY, **MACHINE_OK).object is BODY


def test_machine_warning_layer_reaches_speed_times_warning_time_ahead_only():
    """Disc of 0.3 m, heading 0.7 rad, v = 1.5 m/s: braking 0.3 + 1.125 = 1.425 m, so the stop layer reaches
    0.3 + 0.2 + 1.425 = 1.925 m ahead and the warning layer 1.925 + 0.3 + 1.5 x 0.5 = 2.975 m ahead; behind, only the
    margins: 0.5 m (stop) and 0.8 m (warning). Checked at points 1 cm either side of each reach."""
    b = machine_blockade(BODY, **MACHINE_OK)
    ux, uy = math.cos(0.7), math.sin(0.7)

    def at(s):
        return s * ux, s * uy

    for layer, ahead, behind in ((b.stop, 1.925, 0.5), (b.warning, 2.975, 0.8)):
        assert layer.contains_point(*at(ahead - 0.01)) and not layer.contains_point(*at(ahead + 0.01))
        assert layer.contains_point(*at(-behind + 0.01)) and not layer.contains_point(*at(-behind - 0.01))
