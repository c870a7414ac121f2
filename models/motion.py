"""Where a mobile machine's body can be: pose lag, sideways motion, rotation, and its floor shadow
(DESIGN §3 "Blockade spaces", T2, T3, H4; seed 000 §2.3-2.4).

Every function returns a ``models.geometry.Shape`` that contains the true region (over-approximates, never
under-approximates). Where the true region is bounded by circular arcs (a corner of the body turning, a path whose
direction turns), the arc is replaced by the convex hull of points sampled on it and the hull is dilated by the
chord's sagitta r (1 - cos(delta / 2)): every point of an arc between two samples delta apart lies within the
sagitta of their chord, and the hull dilated by a disc is convex, so it contains the hull of the arcs too. A further
``ROUNDING_M`` (1 nm) absorbs floating-point rounding of the sampled points.

How the kernel uses this (``kernel/abstract.py``, ``MachineLayers``), with ``mc`` the machine's newest accepted
state claim, ``r = mc.body`` (a ``kernel.claims.MachineReport``: pose, velocity vector, yaw rate), ``spec =
cfg.machine`` and ``speed = max(r.speed_mps, ctx.permitted_speed_mps, cfg.safe_speed * spec.max_speed_mps)`` as
today (T2: max(reported, permitted)):

    # T2: the layers, stretched along the velocity (not the heading) and swept for rotation
    layers = motion_blockade(r.x, r.y, r.heading_rad, r.velocity[0], r.velocity[1], r.yaw_rate_rps,
                             spec.length_m, spec.width_m, spec.reaction_time_s, spec.deceleration_mps2,
                             spec.stop_margin_m, spec.warning_margin_m, spec.warning_time_s,
                             permitted_speed_mps=speed, permitted_yaw_rate_rps=spec.max_yaw_rate_rps,
                             holonomic=spec.holonomic, standstill_mps=spec.standstill_tolerance_mps)

    # T3 / H4: per object snapshot ``oc``, the machine's own area at that snapshot's own sampling time (both
    # claims' t_ns: sampling times on the one host clock)
    own = pose_region(r.x, r.y, r.heading_rad, r.velocity[0], r.velocity[1], r.yaw_rate_rps, mc.t_ns, oc.t_ns,
                      spec.length_m, spec.width_m, speed_bound_mps=speed, yaw_rate_bound_rps=spec.max_yaw_rate_rps)
    # the kernel judges: a detection without human evidence is "self" iff
    #     excess_distance(own, obj.visible or obj.body, dilated by the object's radius) <= cfg.self_tolerance_m
    # (models.geometry.excess_distance); beyond it it is a merge (T3, seed 000 §2.4)

    # the machine's own floor shadow seen from a depth source with origin (ox, oy) and height oh: attributed to the
    # machine only while spec.height_m < cfg.min_person_height_m (the kernel's comparison, not made here)
    shadow = floor_shadow(own, ox, oy, oh, spec.height_m)

    # a measurement for refusing a report a non-holonomic machine cannot produce (validation does it today)
    lateral = lateral_speed(r.heading_rad, r.velocity[0], r.velocity[1])

Standard library only; no clock, no randomness, no I/O: times are arguments.
"""
from __future__ import annotations

import math

from models.blockade import Blockade, braking_distance
from models.checks import finite as _finite, non_negative as _non_negative, positive as _positive
from models.geometry import Shape

Point = tuple[float, float]

ROUNDING_M = 1e-9        # added to every sampled shape's radius: absorbs the rounding of sin/cos and sums
MAX_SAGITTA_M = 0.005    # target chord error of the pose region's arcs (it enlarges the machine's own area)
LAYER_SAGITTA_M = 0.02   # target chord error of the layers' arcs (it enlarges layers dilated by >= their margins)
MAX_ARC_STEPS = 64       # at most this many chords per arc (the sagitta grows past the target beyond that)


# ---------------------------------------------------------------------------------------------------------------
# sampled arcs and the rotating body


def _arc(cx: float, cy: float, radius: float, mid: float, half: float,
         max_sagitta: float) -> tuple[list[Point], float]:
    """Points on the arc of ``radius`` around (cx, cy) from angle mid - half to mid + half (half <= pi), and the
    sagitta bound: the arc lies in hull(points) dilated by it (see module doc); about ``max_sagitta``."""
    if radius == 0.0 or half == 0.0:
        return [(cx + radius * math.cos(mid), cy + radius * math.sin(mid))], 0.0
    step = 2.0 * math.acos(max(-1.0, 1.0 - max_sagitta / radius))
    n = min(MAX_ARC_STEPS, max(1, math.ceil(2.0 * half / step)))
    delta = 2.0 * half / n
    points = [(cx + radius * math.cos(mid - half + k * delta), cy + radius * math.sin(mid - half + k * delta))
              for k in range(n + 1)]
    return points, radius * (1.0 - math.cos(delta / 2.0))


def body_rectangle(x: float, y: float, heading_rad: float, length_m: float, width_m: float) -> Shape:
    """The machine's body: a length x width rectangle centred on (x, y), its length along the heading (T2)."""
    return Shape.hull(_corners(_finite(x, "x (m)"), _finite(y, "y (m)"), _finite(heading_rad, "heading (rad)"),
                               _positive(length_m, "machine length (m)"), _positive(width_m, "machine width (m)")))


def _corners(x: float, y: float, heading: float, length: float, width: float) -> list[Point]:
    ux, uy = math.cos(heading), math.sin(heading)
    hl, hw = length / 2, width / 2
    return [(x + sx * hl * ux - sy * hw * uy, y + sx * hl * uy + sy * hw * ux)
            for sx, sy in ((1, 1), (1, -1), (-1, -1), (-1, 1))]


def _turning_body(x: float, y: float, heading: float, turn: float, length: float, width: float,
                  max_sagitta: float) -> tuple[list[Point], float]:
    """Points whose hull, dilated by the returned sagitta, contains the body at every heading in
    [heading - turn, heading + turn] (rotating about its centre): each rotated rectangle is the hull of its corners,
    and each corner stays on its arc of radius half the diagonal."""
    if turn == 0.0:
        return _corners(x, y, heading, length, width), 0.0
    half_diagonal = math.hypot(length / 2, width / 2)
    points, sagitta = [], 0.0
    for sx, sy in ((1, 1), (1, -1), (-1, -1), (-1, 1)):
        corner_angle = heading + math.atan2(sy * width / 2, sx * length / 2)
        arc, s = _arc(x, y, half_diagonal, corner_angle, turn, max_sagitta)
        points += arc
        sagitta = max(sagitta, s)
    return points, sagitta


def _minkowski(a: list[Point], b: list[Point]) -> list[Point]:
    """Vertices whose hull is hull(a) + hull(b) (Minkowski sum of the two convex hulls).

    Polygons: the classic edge merge (walk both counter-clockwise hulls from their lowest vertex, always taking the
    edge that turns least), O(n + m). Every output point is a sum of a vertex of each, so it lies in the true sum; a
    rounding error can only swap two edges whose cross product is within rounding of zero, which moves a vertex by
    about 1e-15 of the edges' length (covered by ROUNDING_M). A point or segment: all pairwise sums (few)."""
    ha, hb = _lowest_first(Shape.hull(a).core), _lowest_first(Shape.hull(b).core)
    if len(ha) < 3 or len(hb) < 3:
        return [(px + qx, py + qy) for px, py in ha for qx, qy in hb]
    n, m = len(ha), len(hb)
    out, i, j = [], 0, 0
    while i < n or j < m:
        (ax, ay), (bx, by) = ha[i % n], hb[j % m]
        out.append((ax + bx, ay + by))
        ea = (ha[(i + 1) % n][0] - ax, ha[(i + 1) % n][1] - ay)
        eb = (hb[(j + 1) % m][0] - bx, hb[(j + 1) % m][1] - by)
        turn = ea[0] * eb[1] - ea[1] * eb[0]
        if j == m or (i < n and turn > 0):
            i += 1
        elif i == n or turn < 0:
            j += 1
        else:
            i, j = i + 1, j + 1
    return out


def _lowest_first(core: tuple[Point, ...]) -> tuple[Point, ...]:
    k = min(range(len(core)), key=lambda t: (core[t][1], core[t][0]))
    return core[k:] + core[:k]


# ---------------------------------------------------------------------------------------------------------------
# 1. pose lag: the machine at a snapshot's sampling time (T3, H4; DESIGN §3 "pose lag")


def pose_region(x: float, y: float, heading_rad: float, vx_mps: float, vy_mps: float, yaw_rate_rps: float,
                report_t_ns: int, sample_t_ns: int, length_m: float, width_m: float, speed_bound_mps: float,
                yaw_rate_bound_rps: float, accel_bound_mps2: float | None = None,
                yaw_accel_bound_rps2: float | None = None) -> Shape:
    """Every place the machine's body can occupy at ``sample_t_ns``, given its state reported for ``report_t_ns``
    (T3, H4: the machine's own area at a detection's own sampling time; seed 000 §2.4 compares a detection with the
    machine's presence area). ``sample_t_ns`` may lie before or after the report.

    Bounds used (each sound by itself; where two apply, the smaller region is taken):
    * position: the machine's speed never exceeds v = max(|reported velocity|, ``speed_bound_mps``) (the kernel
      passes the permitted speed: a faster report demands STOP), so its centre is within v |dt| of the reported
      one; with ``accel_bound_mps2`` a, also within a dt^2 / 2 of the reported position moved by velocity x dt;
    * heading: the yaw rate never exceeds w = max(|reported yaw rate|, ``yaw_rate_bound_rps``): within w |dt| of the
      reported heading; with ``yaw_accel_bound_rps2`` b, also within b dt^2 / 2 of heading + yaw rate x dt.
    The result is the body turned over the heading interval (corner arcs, sagitta-dilated) and dilated by the
    position radius: the swept union of the body over the uncertainty, a convex superset of it.
    """
    x, y = _finite(x, "x (m)"), _finite(y, "y (m)")
    heading = _finite(heading_rad, "heading (rad)")
    vx, vy = _finite(vx_mps, "velocity x (m/s)"), _finite(vy_mps, "velocity y (m/s)")
    yaw_rate = _finite(yaw_rate_rps, "yaw rate (rad/s)")
    length, width = _positive(length_m, "machine length (m)"), _positive(width_m, "machine width (m)")
    dt = _time_ns(sample_t_ns, "sample time (ns)") - _time_ns(report_t_ns, "report time (ns)")
    dt_s = dt / 1e9
    speed = max(math.hypot(vx, vy), _non_negative(speed_bound_mps, "speed bound (m/s)"))
    yaw_bound = max(abs(yaw_rate), _non_negative(yaw_rate_bound_rps, "yaw rate bound (rad/s)"))
    # position: the centre and radius of a disc certainly holding the body's centre at the sample time
    cx, cy, r = x, y, speed * abs(dt_s)
    if accel_bound_mps2 is not None:
        r_accel = _non_negative(accel_bound_mps2, "acceleration bound (m/s^2)") * dt_s * dt_s / 2
        if r_accel < r:
            cx, cy, r = x + vx * dt_s, y + vy * dt_s, r_accel
    # heading: the centre and half-width of an interval certainly holding the heading at the sample time
    mid, turn = heading, yaw_bound * abs(dt_s)
    if yaw_accel_bound_rps2 is not None:
        turn_accel = _non_negative(yaw_accel_bound_rps2, "yaw acceleration bound (rad/s^2)") * dt_s * dt_s / 2
        if turn_accel < turn:
            mid, turn = heading + yaw_rate * dt_s, turn_accel
    points, sagitta = _turning_body(cx, cy, mid, min(turn, math.pi), length, width, MAX_SAGITTA_M)
    slack = ROUNDING_M if (r or sagitta or turn) else 0.0
    return Shape.hull(points, r + sagitta + slack)


def _time_ns(value: object, what: str) -> int:
    if isinstance(value, bool) or not isinstance(value, int):
        raise ValueError(f"{what} must be an integer, got {type(value).__name__}")
    return value


# ---------------------------------------------------------------------------------------------------------------
# 2. layers along the velocity, swept for rotation (T2; seed 000 §2.3; sideways motion)


def lateral_speed(heading_rad: float, vx_mps: float, vy_mps: float) -> float:
    """The velocity's component across the heading (m/s, >= 0): what a non-holonomic machine cannot produce (T2,
    C1: the braking stretch follows the velocity, so an impossible velocity must be refused, not believed).
    A measurement for the kernel, which compares it with its tolerance and refuses an impossible report."""
    h = _finite(heading_rad, "heading (rad)")
    return abs(-_finite(vx_mps, "velocity x (m/s)") * math.sin(h) + _finite(vy_mps, "velocity y (m/s)") * math.cos(h))


def _travel(heading: float, vx: float, vy: float, holonomic: bool, standstill: float) -> tuple[list[float], bool]:
    """Directions the machine may travel in (angles), and whether it may travel in any direction.

    Moving (speed above ``standstill``): along its velocity, whatever its heading (a holonomic machine driving
    sideways brakes sideways). At a standstill the direction is unknown: a holonomic machine may start in any
    direction, a non-holonomic one forwards or backwards along its heading."""
    if math.hypot(vx, vy) > standstill:
        return [math.atan2(vy, vx)], False
    if holonomic:
        return [heading], True
    return [heading, heading + math.pi], False


def _path_region(directions: list[float], spread: float, distance: float) -> tuple[list[Point], float]:
    """Displacements of a path of length <= ``distance`` whose direction stays within ``spread`` of one of
    ``directions``: the sector (apex 0, radius distance), whose hull is hull(0, its arc). Points and sagitta."""
    points, sagitta = [(0.0, 0.0)], 0.0
    for angle in directions:
        arc, s = _arc(0.0, 0.0, distance, angle, spread, LAYER_SAGITTA_M)
        points += arc
        sagitta = max(sagitta, s)
    return points, sagitta


def motion_blockade(x: float, y: float, heading_rad: float, vx_mps: float, vy_mps: float, yaw_rate_rps: float,
                    length_m: float, width_m: float, reaction_time_s: float, deceleration_mps2: float,
                    stop_margin_m: float, warning_margin_m: float, warning_time_s: float,
                    permitted_speed_mps: float, permitted_yaw_rate_rps: float = 0.0, holonomic: bool = False,
                    standstill_mps: float = 0.0) -> Blockade:
    """Layers (object within stop within warning) of a mobile machine moving along its velocity vector and turning
    (T2; seed 000 §2.3: "the stop area ... its longer axis is on the moving direction of the object, and the length
    ... is the moving distance before the object can completely stop").

    v = max(|velocity|, ``permitted_speed_mps``) (T2: max(reported, permitted)), w = max(|yaw rate|,
    ``permitted_yaw_rate_rps``); the stop horizon T = reaction + v / deceleration, the braking distance d =
    ``braking_distance(v, reaction, deceleration)``.

    object  = the body at the reported pose;
    stop    = (the body turned by up to +-w T about its centre) + (every path of length <= d whose direction stays
              within w T of the travel direction) + a disc of ``stop_margin_m``;
    warning = stop + a disc of ``warning_margin_m`` + (paths of length <= v x ``warning_time_s`` within
              w (T + warning time) of the travel direction).

    Assumed motion while stopping: the speed stays <= v, the heading turns at <= w, and the velocity's direction
    turns at most with the body (fixed in the floor frame, as a holonomic base braking, or in the body frame, as a
    differential drive turning). At a standstill (speed <= ``standstill_mps``) a holonomic machine may leave in any
    direction (the paths fan out over the whole circle) and a non-holonomic one forwards or backwards.
    With no rotation and the velocity along the heading the layers equal seed 000's stretched layers
    (``machine_blockade`` in tests/models/seed000_layers.py; tests/models/test_motion.py compares them). The
    kernel always passes a yaw-rate bound > 0 (the configuration refuses ``max_yaw_rate_rps = 0``), so there is
    no short cut for that case: it would never be taken.
    """
    x, y = _finite(x, "x (m)"), _finite(y, "y (m)")
    heading = _finite(heading_rad, "heading (rad)")
    vx, vy = _finite(vx_mps, "velocity x (m/s)"), _finite(vy_mps, "velocity y (m/s)")
    yaw_rate = _finite(yaw_rate_rps, "yaw rate (rad/s)")
    length, width = _positive(length_m, "machine length (m)"), _positive(width_m, "machine width (m)")
    reaction = _non_negative(reaction_time_s, "reaction time (s)")
    decel = _positive(deceleration_mps2, "deceleration (m/s^2)")
    stop_margin = _non_negative(stop_margin_m, "stop margin (m)")
    warning_margin = _non_negative(warning_margin_m, "warning margin (m)")
    warning_time = _non_negative(warning_time_s, "warning time (s)")
    standstill = _non_negative(standstill_mps, "standstill tolerance (m/s)")
    if not isinstance(holonomic, bool):
        raise ValueError(f"holonomic must be a bool, got {type(holonomic).__name__}")
    speed = max(math.hypot(vx, vy), _non_negative(permitted_speed_mps, "permitted speed (m/s)"))
    yaw = max(abs(yaw_rate), _non_negative(permitted_yaw_rate_rps, "permitted yaw rate (rad/s)"))
    horizon = reaction + speed / decel
    directions, any_direction = _travel(heading, vx, vy, holonomic, standstill)

    body = Shape.hull(_corners(x, y, heading, length, width))
    turned, body_sagitta = _turning_body(x, y, heading, min(math.pi, yaw * horizon), length, width,
                                         LAYER_SAGITTA_M)
    stop_spread = math.pi if any_direction else min(math.pi, yaw * horizon)
    path, path_sagitta = _path_region(directions, stop_spread,
                                      braking_distance(speed, reaction, decel))
    sampled = body_sagitta + path_sagitta
    stop = Shape.hull(_minkowski(turned, path), stop_margin + sampled + (ROUNDING_M if sampled else 0.0))

    warn_spread = math.pi if any_direction else min(math.pi, yaw * (horizon + warning_time))
    ahead, ahead_sagitta = _path_region(directions, warn_spread, speed * warning_time)
    warning = Shape.hull(_minkowski(list(stop.core), ahead),
                         stop.radius + warning_margin + ahead_sagitta + (ROUNDING_M if ahead_sagitta else 0.0))
    return Blockade(object=body, stop=stop, warning=warning)


# ---------------------------------------------------------------------------------------------------------------
# 3. the machine's own floor shadow (DESIGN §3 "Blockade spaces", H4, V1)


def floor_shadow(body: Shape, camera_x: float, camera_y: float, camera_height_m: float,
                 machine_height_m: float) -> Shape:
    """The floor a machine (the prism ``body`` x [0, ``machine_height_m``]) hides from a camera at (camera_x,
    camera_y, camera_height_m), the floor under the machine included (H4, V1: DESIGN §3, "the floor a mobile
    machine hides from a camera"). Whether it may be attributed to the machine (only while the machine is lower
    than the smallest person) is the kernel's judgement.

    Exact for a convex body: a point of the body at height z is seen along the ray from the camera, which meets the
    floor at C + k (p - C) with k = h_c / (h_c - z) in [1, K], K = h_c / (h_c - h_m). The union over the body and
    its heights, {C + k (p - C) : p in body, 1 <= k <= K}, is convex (a convex combination of two of its points
    is again of this form), so it is the hull of the body and of its top outline projected (scaled by K about C).
    A body with a radius r projects to a radius K r at the top; the hull is dilated by K r, which contains both.
    """
    if not isinstance(body, Shape):
        raise ValueError("floor_shadow needs a Shape body")
    cx, cy = _finite(camera_x, "camera x (m)"), _finite(camera_y, "camera y (m)")
    camera_h = _positive(camera_height_m, "camera height (m)")
    machine_h = _positive(machine_height_m, "machine height (m)")
    if machine_h >= camera_h:
        raise ValueError(f"machine height {machine_h} m must be below the camera's {camera_h} m: "
                         "its shadow would be unbounded")
    k = camera_h / (camera_h - machine_h)
    top = [(cx + k * (px - cx), cy + k * (py - cy)) for px, py in body.core]
    return Shape.hull(list(body.core) + top, k * body.radius + ROUNDING_M)
