"""Seed 000's stretched layers of a machine that neither turns nor slides (seed 000 §2.3): the reference the tests
compare ``models.motion.motion_blockade`` with. The kernel does not call it (it always calls ``motion_blockade``,
whose general path gives these layers when nothing turns), so it lives with the tests, outside the trusted base.
"""
from __future__ import annotations

import math

from models.blockade import Blockade, braking_distance
from models.checks import finite as _finite, non_negative as _non_negative
from models.geometry import Shape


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
