"""Blockade spaces: the nested object / stop / warning layers of seed 000 §2.3 (DESIGN §3 "Blockade spaces", T2).

Seed 000 draws the stop and warning areas as ellipses around the object area, the long axis along the motion and
its length the distance covered before an emergency stop. We build the same layers from the shapes of
``models.geometry`` so that they are exact supersets of what they stand for:

* people and unclassified objects (who may turn at any moment) get the body dilated by K x T in every direction
  (ISO 13855 approach speed times the response time) for the stop layer, and a warning margin beyond it;
* machines get their body swept along the heading by the full braking distance, which contains every position the
  body can occupy before it stands still — the region seed 000's ellipse approximates.

Standard library only; no clock, no randomness, no I/O.
"""
from __future__ import annotations

import math
from dataclasses import dataclass
from enum import IntEnum

from models.checks import finite as _finite, non_negative as _non_negative, positive as _positive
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


def machine_blockade(body: Shape, heading_rad: float, speed_mps: float, reaction_time_s: float,
                     deceleration_mps2: float, stop_margin_m: float, warning_margin_m: float,
                     warning_time_s: float) -> Blockade:
    """Layers of a mobile machine (T2; seed 000 §2.3).

    ``speed_mps`` must be the caller's max(reported speed, speed the current state permits) (T2): the machine's own
    report is untrusted and may lag a speed-up, and the permitted speed is what it may reach before the next
    decision. ``heading_rad`` is the direction of travel (radians, counter-clockwise from +x).

    stop    = body.dilate(stop_margin).stretch(braking distance along the heading): the dilated body swept over the
              whole braking path, a capsule-like layer containing every place the body can be before it stands
              still, and so the seed's ellipse drawn around that path;
    warning = stop.dilate(warning_margin).stretch(speed x warning_time along the heading): the earlier-action area.

    A machine whose velocity may point away from its heading (sideways motion), or that turns, needs
    ``models.motion.motion_blockade``: the same layers stretched along the velocity and swept for rotation, equal to
    these when the velocity lies along the heading and nothing turns.
    """
    if not isinstance(body, Shape):
        raise ValueError("machine_blockade needs a Shape body")
    heading = _finite(heading_rad, "heading (rad)")
    speed = _non_negative(speed_mps, "speed (m/s)")
    stop_margin = _non_negative(stop_margin_m, "stop margin (m)")
    warning_margin = _non_negative(warning_margin_m, "warning margin (m)")
    warning_time = _non_negative(warning_time_s, "warning time (s)")
    ux, uy = math.cos(heading), math.sin(heading)
    brake = braking_distance(speed, reaction_time_s, deceleration_mps2)
    stop = body.dilate(stop_margin).stretch(brake * ux, brake * uy)
    ahead = speed * warning_time
    warning = stop.dilate(warning_margin).stretch(ahead * ux, ahead * uy)
    return Blockade(object=body, stop=stop, warning=warning)
