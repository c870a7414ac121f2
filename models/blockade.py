"""Blockade spaces: the nested object / stop / warning layers of seed 000 §2.3 (DESIGN §3 "Blockade spaces", T2).

Seed 000 draws the stop and warning areas as ellipses around the object area, the long axis along the motion and
its length the distance covered before an emergency stop. We build the same layers from the shapes of
``models.geometry`` so that they are exact supersets of what they stand for:

* people and unclassified objects (who may turn at any moment) get the body dilated by K x T in every direction
  (ISO 13855 approach speed times the response time) for the stop layer, and a warning margin beyond it;
* machines get their body swept along the velocity by the full braking distance and turned by the rotation they can
  make meanwhile (``models.motion.motion_blockade``), which contains every position the body can occupy before it
  stands still — the region seed 000's ellipse approximates.

Standard library only; no clock, no randomness, no I/O.
"""
from __future__ import annotations

from dataclasses import dataclass
from enum import IntEnum

from models.checks import non_negative as _non_negative, positive as _positive
from models.geometry import Shape


class Layer(IntEnum):
    """Layers from the innermost out (seed 000 Table 1's rows and columns)."""

    OBJECT = 0
    STOP = 1
    WARNING = 2


@dataclass(frozen=True)
class Blockade:
    """Three nested layers, object within stop within warning (T2). Build with the functions below, which nest by
    construction (each layer is a dilation and/or stretch of the one inside it)."""

    object: Shape
    stop: Shape
    warning: Shape

    def layer(self, l: Layer) -> Shape:
        if l == Layer.OBJECT:
            return self.object
        if l == Layer.STOP:
            return self.stop
        if l == Layer.WARNING:
            return self.warning
        raise ValueError(f"unknown blockade layer {l!r}")




def person_blockade(body: Shape, approach_speed_mps: float, response_time_s: float, warning_margin_m: float,
                    class_margin_m: float = 0.0) -> Blockade:
    """Layers of a person or an unclassified object (T2; seed 000 §2.3, ISO 13855 K x T).

    stop    = body dilated by K x T + class_margin in every direction: people turn, so no direction is favoured;
    warning = stop dilated by warning_margin.
    ``class_margin_m`` (>= 0) lets a class label only enlarge the layers; every object gets at least these.
    A zero approach speed or response time would silently drop the stop margin, so both must be > 0.
    """
    if not isinstance(body, Shape):
        raise ValueError("person_blockade needs a Shape body")
    k = _positive(approach_speed_mps, "approach speed K (m/s)")
    t = _positive(response_time_s, "response time T (s)")
    warning_margin = _non_negative(warning_margin_m, "warning margin (m)")
    class_margin = _non_negative(class_margin_m, "class margin (m)")
    stop = body.dilate(k * t + class_margin)
    return Blockade(object=body, stop=stop, warning=stop.dilate(warning_margin))


def braking_distance(speed_mps: float, reaction_time_s: float, deceleration_mps2: float) -> float:
    """Distance covered from the stop command to standstill: v x t_r + v^2 / (2 a) (seed 000 §2.3: "the moving
    distance before the object can completely stop after an emergency braking was taken")."""
    v = _non_negative(speed_mps, "speed (m/s)")
    t_r = _non_negative(reaction_time_s, "reaction time (s)")
    a = _positive(deceleration_mps2, "deceleration (m/s^2)")
    return v * t_r + v * v / (2.0 * a)
