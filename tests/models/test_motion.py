"""models.motion against independent oracles (T2, T3, H4; seed 000 §2.3-2.4).

The oracles never call the code's geometry: a shape is read only through its support function h(u) = max over the
core of v.u + radius (so "certainly outside" means some direction u with p.u > h(u)), and the true regions are
produced by simulating the machine (bounded speed, acceleration, yaw rate; exact integration of piecewise-linear
velocities), by exact ray casting (a floor point is hidden iff its ray to the camera, between the floor and the
machine's height, crosses the body: Cyrus-Beck clipping) and by brute-force sampling. Every function must contain
every sample of the true region (over-approximate), and bounds by hand show it does not grow without reason.
"""
from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from models.blockade import braking_distance
from tests.models.seed000_layers import machine_blockade
from models.geometry import Shape, contains
from models.motion import (LAYER_SAGITTA_M, MAX_ARC_STEPS, MAX_SAGITTA_M, body_rectangle, floor_shadow,
                           lateral_speed, motion_blockade, pose_region)

THETA = np.linspace(0.0, 2 * math.pi, 720, endpoint=False)
DIRS = np.stack([np.cos(THETA), np.sin(THETA)], axis=1)
L, W = 0.8, 0.5                      # seed000_agv.toml's AGV
HALF_DIAGONAL = math.hypot(L / 2, W / 2)


def support(shape: Shape, dirs=DIRS) -> np.ndarray:
    return (np.asarray(shape.core, dtype=float) @ dirs.T).max(axis=0) + shape.radius


def certainly_outside(shape: Shape, points) -> np.ndarray:
    """Per point: is there a direction separating it from the shape (by more than rounding)?"""
    p = np.asarray(points, dtype=float).reshape(-1, 2)
    return ((p @ DIRS.T) > support(shape)[None, :] + 1e-12).any(axis=1)


def assert_holds(shape: Shape, points, what: str) -> None:
    out = certainly_outside(shape, points)
    assert not out.any(), f"{what}: {int(out.sum())} true points outside, e.g. {np.asarray(points)[out][:3]}"


def body_points(x: float, y: float, heading: float, length: float = L, width: float = W, n: int = 9) -> np.ndarray:
    """Points of the rectangle's outline and inside (its own parametrisation, not the code's)."""
    s = np.linspace(-0.5, 0.5, n)
    a, b = np.meshgrid(s * length, s * width)
    a, b = a.ravel(), b.ravel()
    c, si = math.cos(heading), math.sin(heading)
    return np.stack([x + a * c - b * si, y + a * si + b * c], axis=1)


# ---------------------------------------------------------------------------------------------------------------
# the body


def test_body_rectangle_by_hand():
    # heading 90 degrees: the length lies along +y
    body = body_rectangle(1.0, 2.0, math.pi / 2, 0.8, 0.5)
    assert support(body, np.array([[0.0, 1.0], [1.0, 0.0], [0.0, -1.0], [-1.0, 0.0]])) == pytest.approx(
        [2.4, 1.25, -1.6, -0.75])


# ---------------------------------------------------------------------------------------------------------------
# 1. pose lag


def _bounded_profile(rng, start: np.ndarray, bound: float, rate: float | None, steps: int, h: float) -> np.ndarray:
    """Node values of a piecewise-linear profile starting at ``start``, changing at <= ``rate`` per second (any
    change when None), always within the ball of radius ``bound`` (projection onto a ball is 1-Lipschitz, so the
    projected steps still change at <= rate, and the straight pieces between nodes stay in the ball)."""
    dim = start.shape[0]
    out = [start]
    for _ in range(steps):
        if rate is None:
            step = rng.normal(size=dim)
            nxt = step / max(np.linalg.norm(step), 1e-12) * bound * rng.uniform(0.0, 1.0) ** 0.3
        else:
            step = rng.normal(size=dim)
            nxt = out[-1] + step / max(np.linalg.norm(step), 1e-12) * rate * h * rng.uniform(0.0, 1.0) ** 0.3
        norm = np.linalg.norm(nxt)
        if norm > bound:
            nxt = nxt * (bound / norm)
        out.append(nxt)
    return np.array(out)


def _integrate(nodes: np.ndarray, h: float) -> np.ndarray:
    """Exact integral of the piecewise-linear profile (trapezoids)."""
    return ((nodes[1:] + nodes[:-1]) / 2).sum(axis=0) * h


def simulated_poses(seed: int, x, y, heading, v, yaw, dt_s, speed_bound, yaw_bound, accel=None, yaw_accel=None,
                    runs: int = 40, steps: int = 24) -> np.ndarray:
    """Body points of simulated machines at the sample time: every velocity and yaw-rate profile that keeps the
    stated bounds (and starts at the reported values where an acceleration bound makes them matter)."""
    rng = np.random.default_rng(seed)
    h = abs(dt_s) / steps
    sign = 1.0 if dt_s >= 0 else -1.0
    v_bound = max(float(np.hypot(*v)), speed_bound)
    w_bound = max(abs(yaw), yaw_bound)
    pts = []
    for _ in range(runs):
        vel = _bounded_profile(rng, np.array(v, float), v_bound, accel, steps, h)
        if accel is None:
            vel[0] = vel[1]   # no acceleration bound: the velocity may differ from the report at once
        w = _bounded_profile(rng, np.array([yaw], float), w_bound, yaw_accel, steps, h)
        dx, dy = sign * _integrate(vel, h) if steps else (0.0, 0.0)
        dphi = sign * _integrate(w, h)[0]
        pts.append(body_points(x + dx, y + dy, heading + dphi))
    # the extreme cases: full speed straight out in many directions, full yaw either way
    if accel is None:
        for k in range(16):
            a = 2 * math.pi * k / 16
            for turn in (-1, 0, 1):
                pts.append(body_points(x + v_bound * abs(dt_s) * math.cos(a), y + v_bound * abs(dt_s) * math.sin(a),
                                       heading + turn * w_bound * abs(dt_s)))
    return np.concatenate(pts)


def test_pose_region_at_the_report_time_is_the_body():
    region = pose_region(1.0, 2.0, 0.3, 0.7, -0.2, 0.4, 5_000, 5_000, L, W, 1.0, 1.0)
    body = body_rectangle(1.0, 2.0, 0.3, L, W)
    assert support(region) == pytest.approx(support(body), abs=1e-12)


def test_pose_region_by_hand_translation_only():
    # 100 ms of lag at up to 1 m/s, no turning: the body dilated by exactly 0.1 m (plus 1 nm of rounding slack)
    region = pose_region(4.0, 2.0, 0.0, -1.0, 0.0, 0.0, 1_000_000_000, 1_100_000_000, L, W, 1.0, 0.0)
    expected = Shape.rectangle(3.6, 1.75, 4.4, 2.25).dilate(0.1)
    assert np.all(support(region) >= support(expected))
    assert np.all(support(region) <= support(expected) + 1e-8)


def test_pose_region_acceleration_bound_uses_the_reported_velocity():
    # v = 1 m/s along +x, 100 ms, a <= 1 m/s^2: the centre is within 0.005 m of x + 0.1 (not 0.1 m of x)
    region = pose_region(0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0, 100_000_000, L, W, 1.0, 0.0, accel_bound_mps2=1.0)
    ux = np.array([[1.0, 0.0], [-1.0, 0.0], [0.0, 1.0]])
    assert support(region, ux) == pytest.approx([0.1 + 0.4 + 0.005, -0.1 + 0.4 + 0.005, 0.25 + 0.005], abs=1e-8)


@settings(max_examples=40, deadline=None)
@given(x=st.floats(-3, 3), y=st.floats(-3, 3), heading=st.floats(-4, 4), vx=st.floats(-1.5, 1.5),
       vy=st.floats(-1.5, 1.5), yaw=st.floats(-1.5, 1.5), dt_ms=st.integers(-300, 300),
       speed_bound=st.floats(0.0, 2.0), yaw_bound=st.floats(0.0, 3.0), seed=st.integers(0, 2**16))
def test_pose_region_holds_every_simulated_machine(x, y, heading, vx, vy, yaw, dt_ms, speed_bound, yaw_bound, seed):
    region = pose_region(x, y, heading, vx, vy, yaw, 10**9, 10**9 + dt_ms * 1_000_000, L, W, speed_bound, yaw_bound)
    pts = simulated_poses(seed, x, y, heading, (vx, vy), yaw, dt_ms / 1000, speed_bound, yaw_bound)
    assert_holds(region, pts, "pose region")
    # and it is no larger than the hand bound: every corner moves by at most speed x |dt| + its chord
    dt = abs(dt_ms) / 1000
    grow = max(math.hypot(vx, vy), speed_bound) * dt + HALF_DIAGONAL * min(math.pi, max(abs(yaw), yaw_bound) * dt)
    body = body_rectangle(x, y, heading, L, W)
    assert np.all(support(region) <= support(body) + grow + MAX_SAGITTA_M + 1e-8)


@settings(max_examples=40, deadline=None)
@given(heading=st.floats(-4, 4), vx=st.floats(-1.0, 1.0), vy=st.floats(-1.0, 1.0), yaw=st.floats(-1.0, 1.0),
       dt_ms=st.integers(-300, 300), accel=st.floats(0.0, 3.0), yaw_accel=st.floats(0.0, 5.0),
       seed=st.integers(0, 2**16))
def test_pose_region_with_acceleration_bounds_holds_every_simulated_machine(heading, vx, vy, yaw, dt_ms, accel,
                                                                              yaw_accel, seed):
    region = pose_region(1.0, 1.0, heading, vx, vy, yaw, 0, dt_ms * 1_000_000, L, W, 1.0, 1.0,
                         accel_bound_mps2=accel, yaw_accel_bound_rps2=yaw_accel)
    pts = simulated_poses(seed, 1.0, 1.0, heading, (vx, vy), yaw, dt_ms / 1000, 1.0, 1.0, accel, yaw_accel)
    assert_holds(region, pts, "pose region with acceleration bounds")


@pytest.mark.parametrize("bad", [
    dict(report_t_ns=1.0), dict(sample_t_ns=True), dict(x=math.nan), dict(length_m=0.0), dict(speed_bound_mps=-1.0),
    dict(yaw_rate_bound_rps=math.inf), dict(accel_bound_mps2=-0.1)])
def test_pose_region_refuses_bad_arguments(bad):
    args = dict(x=0.0, y=0.0, heading_rad=0.0, vx_mps=0.0, vy_mps=0.0, yaw_rate_rps=0.0, report_t_ns=0,
                sample_t_ns=1, length_m=L, width_m=W, speed_bound_mps=1.0, yaw_rate_bound_rps=1.0)
    args.update(bad)
    with pytest.raises(ValueError):
        pose_region(**args)


# ---------------------------------------------------------------------------------------------------------------
# 2. layers along the velocity, swept for rotation

AGV = dict(length_m=L, width_m=W, reaction_time_s=0.5, deceleration_mps2=1.0, stop_margin_m=0.2,
           warning_margin_m=1.0, warning_time_s=1.0)


def test_motion_blockade_equals_machine_blockade_without_turning():
    """A second implementation as the oracle: along the heading, seed 000's stretched layer. The general path (arcs
    and Minkowski sums, taken for any turning at all) must agree with it as the turn goes to zero; without turning
    the function returns the stretched layers themselves, along the velocity (here also backwards)."""
    for heading, speed, permitted in ((0.0, 1.0, 1.0), (2.0, 0.3, 1.0), (-1.0, 0.8, 0.2), (math.pi, 1.0, 0.0)):
        old = machine_blockade(body_rectangle(4.0, 2.0, heading, L, W), heading, max(speed, permitted), 0.5, 1.0,
                               0.2, 1.0, 1.0)
        for yaw in (0.0, 1e-12):
            new = motion_blockade(4.0, 2.0, heading, speed * math.cos(heading), speed * math.sin(heading), 0.0,
                                  permitted_speed_mps=permitted, permitted_yaw_rate_rps=yaw, **AGV)
            for a, b in ((new.object, old.object), (new.stop, old.stop), (new.warning, old.warning)):
                assert support(a) == pytest.approx(support(b), abs=1e-8)
    backwards = motion_blockade(4.0, 2.0, 0.0, -1.0, 0.0, 0.0, permitted_speed_mps=0.0, **AGV)
    assert support(backwards.stop, np.array([[-1.0, 0.0], [1.0, 0.0]])) == pytest.approx(
        [-4.0 + 0.4 + braking_distance(1.0, 0.5, 1.0) + 0.2, 4.0 + 0.4 + 0.2])


def test_sideways_motion_stretches_along_the_velocity():
    """Issue: a holonomic machine driving sideways at 2 m/s with a person in its real braking path got WARN.
    Heading +x, velocity +y at 2 m/s: braking distance 2 x 0.5 + 4 / 2 = 3.0 m along +y, none along +x."""
    layers = motion_blockade(0.0, 0.0, 0.0, 0.0, 2.0, 0.0, permitted_speed_mps=1.0, holonomic=True, **AGV)
    axes = np.array([[0.0, 1.0], [1.0, 0.0], [0.0, -1.0]])
    assert support(layers.stop, axes) == pytest.approx([0.25 + 3.0 + 0.2, 0.4 + 0.2, 0.25 + 0.2])
    person = np.array([[0.0, 2.5]])
    assert not certainly_outside(layers.stop, person).any()
    old = machine_blockade(body_rectangle(0.0, 0.0, 0.0, L, W), 0.0, 2.0, 0.5, 1.0, 0.2, 1.0, 1.0)
    assert certainly_outside(old.stop, person).all()      # what the heading-stretched layer missed


def test_standstill_directions():
    brake = braking_distance(1.0, 0.5, 1.0)
    # holonomic at rest: it may leave in any direction at the permitted speed
    omni = motion_blockade(0.0, 0.0, 0.0, 0.0, 0.0, 0.0, permitted_speed_mps=1.0, holonomic=True, **AGV)
    body = body_rectangle(0.0, 0.0, 0.0, L, W)
    assert np.all(support(omni.stop) >= support(body) + brake + 0.2 - 1e-9)
    # non-holonomic at rest: forwards or backwards along the heading, not sideways
    diff = motion_blockade(0.0, 0.0, 0.0, 0.0, 0.0, 0.0, permitted_speed_mps=1.0, holonomic=False, **AGV)
    axes = np.array([[1.0, 0.0], [-1.0, 0.0], [0.0, 1.0]])
    assert support(diff.stop, axes) == pytest.approx([0.4 + brake + 0.2, 0.4 + brake + 0.2, 0.25 + 0.2])


def simulated_stops(seed: int, x, y, heading, v, yaw, permitted, permitted_yaw, holonomic_frame: bool,
                    lead_s: float = 0.0, runs: int = 30, steps: int = 40) -> np.ndarray:
    """Body points of simulated machines from the report until standstill: the speed stays under the envelope
    (max speed for ``lead_s`` + reaction, then braking at the deceleration), the yaw rate within its bound, the
    velocity's direction fixed in the floor frame or turning with the body. All runs at once (numpy)."""
    rng = np.random.default_rng(seed)
    t_r, a = AGV["reaction_time_s"] + lead_s, AGV["deceleration_mps2"]
    v_max = max(math.hypot(*v), permitted)
    w_max = max(abs(yaw), permitted_yaw)
    h = (t_r + v_max / a) / steps
    t = (np.arange(steps) + 0.5) * h
    envelope = np.where(t <= t_r, v_max, np.maximum(0.0, v_max - a * (t - t_r)))
    speed = envelope[None, :] * rng.uniform(0.5, 1.0, size=(runs, 1))                  # (runs, steps)
    w = rng.uniform(-w_max, w_max, size=(runs, 1)) * np.ones((1, steps))
    w[0], w[1] = w_max, -w_max                                                         # the extremes
    phi = heading + np.cumsum(w * h, axis=1)
    start = math.atan2(v[1], v[0]) if math.hypot(*v) > 0 else None
    direction = (rng.uniform(-math.pi, math.pi, size=(runs, 1)) if start is None else np.full((runs, 1), start))
    direction = direction + (0.0 if holonomic_frame else (phi - heading))
    px = x + np.cumsum(speed * np.cos(direction) * h, axis=1)
    py = y + np.cumsum(speed * np.sin(direction) * h, axis=1)
    s = np.linspace(-0.5, 0.5, 5)
    la, wb = (g.ravel() for g in np.meshgrid(s * L, s * W))                              # body-frame points
    c, si = np.cos(phi)[..., None], np.sin(phi)[..., None]
    bx = px[..., None] + la * c - wb * si
    by = py[..., None] + la * si + wb * c
    return np.stack([bx.ravel(), by.ravel()], axis=1)


@settings(max_examples=30, deadline=None)
@given(heading=st.floats(-4, 4), vx=st.floats(-2, 2), vy=st.floats(-2, 2), yaw=st.floats(-1.5, 1.5),
       permitted=st.floats(0.0, 1.5), permitted_yaw=st.floats(0.0, 1.5), body_frame=st.booleans(),
       seed=st.integers(0, 2**16))
def test_layers_hold_every_simulated_stop(heading, vx, vy, yaw, permitted, permitted_yaw, body_frame, seed):
    if math.hypot(vx, vy) < 1e-3:
        vx = vy = 0.0
    layers = motion_blockade(1.0, -1.0, heading, vx, vy, yaw, permitted_speed_mps=permitted,
                             permitted_yaw_rate_rps=permitted_yaw, holonomic=True, **AGV)
    stops = simulated_stops(seed, 1.0, -1.0, heading, (vx, vy), yaw, permitted, permitted_yaw, not body_frame)
    assert_holds(layers.stop, stops, "stop layer")
    early = simulated_stops(seed + 1, 1.0, -1.0, heading, (vx, vy), yaw, permitted, permitted_yaw, not body_frame,
                            lead_s=AGV["warning_time_s"])
    assert_holds(layers.warning, early, "warning layer")
    # nesting (T2), by the code's contains and by samples of the inner layers
    assert contains(layers.stop, layers.object) and contains(layers.warning, layers.stop)
    assert_holds(layers.stop, body_points(1.0, -1.0, heading), "object in stop")
    # not larger than the hand bound: the body's reach, the braking distance, the margin, the arcs' sagittas
    v = max(math.hypot(vx, vy), permitted)
    brake = braking_distance(v, 0.5, 1.0)
    sagittas = max(LAYER_SAGITTA_M, brake * (1 - math.cos(math.pi / MAX_ARC_STEPS))) + LAYER_SAGITTA_M
    reach = HALF_DIAGONAL + brake + 0.2 + sagittas + 1e-8
    assert np.all(support(layers.stop) <= support(Shape.circle(1.0, -1.0, reach)))


def test_turning_sweeps_the_corners():
    # at rest but allowed to turn at 1 rad/s for the 0.5 s reaction (no speed): the corners sweep +-0.5 rad
    layers = motion_blockade(0.0, 0.0, 0.0, 0.0, 0.0, 1.0, permitted_speed_mps=0.0, **{**AGV, "stop_margin_m": 0.0})
    corners = [(HALF_DIAGONAL * math.cos(a), HALF_DIAGONAL * math.sin(a))
               for c in (math.atan2(0.25, 0.4),) for a in np.linspace(c - 0.5, c + 0.5, 50)]
    assert_holds(layers.stop, corners, "turning corner")
    # the +y reach: the front-left corner at angle atan2(0.25, 0.4) + 0.5 rad = 1.0 rad, below 90 degrees
    assert support(layers.stop, np.array([[0.0, 1.0]]))[0] == pytest.approx(
        HALF_DIAGONAL * math.sin(math.atan2(0.25, 0.4) + 0.5), abs=LAYER_SAGITTA_M + 1e-8)


def test_lateral_speed_by_hand():
    assert lateral_speed(0.0, 1.0, 0.5) == pytest.approx(0.5)
    assert lateral_speed(math.pi / 2, 1.0, 0.5) == pytest.approx(1.0)
    assert lateral_speed(math.pi / 4, 1.0, 1.0) == pytest.approx(0.0, abs=1e-12)


# ---------------------------------------------------------------------------------------------------------------
# 3. the floor shadow


def ray_hidden(q, camera, height: float, body_corners) -> bool:
    """Exact: does the ray from floor point q to the camera, between heights 0 and ``height``, cross the convex
    body (Cyrus-Beck clipping of its floor projection, a segment, against the body's edge half-planes)?"""
    cx, cy, ch = camera
    qx, qy = q
    end = (qx + (cx - qx) * height / ch, qy + (cy - qy) * height / ch)
    t0, t1 = 0.0, 1.0
    d = (end[0] - qx, end[1] - qy)
    n = len(body_corners)
    area = sum(body_corners[i][0] * body_corners[(i + 1) % n][1] - body_corners[(i + 1) % n][0] * body_corners[i][1]
               for i in range(n))
    orient = 1.0 if area > 0 else -1.0
    for i in range(n):
        ax, ay = body_corners[i]
        bx, by = body_corners[(i + 1) % n]
        # inside: orient * cross(b - a, p - a) >= 0
        num = orient * ((bx - ax) * (qy - ay) - (by - ay) * (qx - ax))
        den = orient * ((bx - ax) * d[1] - (by - ay) * d[0])
        if den == 0.0:
            if num < 0:
                return False
            continue
        t = -num / den
        if den > 0:
            t0 = max(t0, t)
        else:
            t1 = min(t1, t)
        if t0 > t1:
            return False
    return True


def inside_by(polygon, q, margin: float) -> bool:
    """Is q at least ``margin`` inside every edge line of the convex polygon (either orientation)?"""
    n = len(polygon)
    if n < 3:
        return False
    sides = []
    for i in range(n):
        (ax, ay), (bx, by) = polygon[i], polygon[(i + 1) % n]
        sides.append(((bx - ax) * (q[1] - ay) - (by - ay) * (q[0] - ax)) / math.hypot(bx - ax, by - ay))
    return min(sides) >= margin or max(sides) <= -margin


def test_floor_shadow_by_hand():
    # camera 4 m above the origin, a 1 x 1 m box 2 m high: its top projects scaled by 4 / (4 - 2) = 2
    shadow = floor_shadow(Shape.rectangle(1.0, -0.5, 2.0, 0.5), 0.0, 0.0, 4.0, 2.0)
    expected = Shape.hull([(1.0, -0.5), (2.0, -1.0), (4.0, -1.0), (4.0, 1.0), (2.0, 1.0), (1.0, 0.5)])
    assert support(shadow) == pytest.approx(support(expected), abs=1e-8)


@settings(max_examples=30, deadline=None)
@given(x=st.floats(-3, 3), y=st.floats(-3, 3), heading=st.floats(-4, 4), cam_x=st.floats(-4, 4),
       cam_y=st.floats(-4, 4), cam_h=st.floats(1.5, 6.0), frac=st.floats(0.05, 0.9))
def test_floor_shadow_is_exactly_the_hidden_floor(x, y, heading, cam_x, cam_y, cam_h, frac):
    machine_h = cam_h * frac
    body = body_rectangle(x, y, heading, L, W)
    shadow = floor_shadow(body, cam_x, cam_y, cam_h, machine_h)
    corners = list(body.core)
    xmin, ymin, xmax, ymax = shadow.bbox()
    gx, gy = np.meshgrid(np.linspace(xmin - 0.3, xmax + 0.3, 41), np.linspace(ymin - 0.3, ymax + 0.3, 41))
    grid = np.stack([gx.ravel(), gy.ravel()], axis=1)
    hidden = np.array([ray_hidden(q, (cam_x, cam_y, cam_h), machine_h, corners) for q in grid])
    assert_holds(shadow, grid[hidden], "hidden floor")
    # exact, not merely large: a point well inside the shadow (1 mm from its boundary) is hidden
    inside = np.array([inside_by(shadow.core, q, 1e-3) for q in grid])
    assert inside.any() and hidden[inside].all()


def test_floor_shadow_of_a_pose_region_holds_every_pose():
    region = pose_region(2.0, 1.0, 0.5, 1.0, 0.0, 0.5, 0, 200_000_000, L, W, 1.0, 1.0)
    camera = (4.0, 2.0, 4.0)
    shadow = floor_shadow(region, *camera, 0.5)
    rng = np.random.default_rng(7)
    pts = []
    for _ in range(200):   # floor points hidden by some pose the region allows
        a, r = rng.uniform(0, 2 * math.pi), 0.2 * math.sqrt(rng.uniform())
        pose = (2.0 + r * math.cos(a), 1.0 + r * math.sin(a), 0.5 + rng.uniform(-0.2, 0.2))
        for px, py in body_points(*pose, n=5):
            z = rng.uniform(0.0, 0.5)
            k = camera[2] / (camera[2] - z)
            pts.append((camera[0] + k * (px - camera[0]), camera[1] + k * (py - camera[1])))
    assert_holds(shadow, pts, "shadow of the pose region")


@pytest.mark.parametrize("heights", [(2.0, 2.0), (2.0, 3.0), (0.0, 0.5), (4.0, 0.0), (4.0, math.nan)])
def test_floor_shadow_refuses_bad_heights(heights):
    with pytest.raises(ValueError):
        floor_shadow(Shape.rectangle(0, 0, 1, 1), 0.0, 0.0, *heights)


# ---------------------------------------------------------------------------------------------------------------
# issue: a person beside the AGV was "the machine itself" under the old 0.45 m band (H4)

@pytest.mark.parametrize("person", [
    Shape.rectangle(3.80, 2.30, 4.10, 2.65),      # 0.30 x 0.35 m, 0.05 m beside the AGV's side (y = 2.25)
    Shape.rectangle(4.42, 1.85, 4.77, 2.15),      # 0.35 x 0.30 m, 2 cm in front of its bumper (x = 4.40)
])
def test_a_person_beside_the_agv_reaches_beyond_any_admissible_band(person):
    from models.geometry import excess_distance
    # seed000_agv.toml's AGV at (4, 2) heading +x; a 100 ms old report at 1 m/s
    own = pose_region(4.0, 2.0, 0.0, 1.0, 0.0, 0.0, 0, 100_000_000, L, W, 1.0, 1.0)
    body = body_rectangle(4.0, 2.0, 0.0, L, W)
    assert contains(body.dilate(0.45), person)                # the old band swallowed the person
    # by hand: the person's far edge lies 0.40 / 0.37 m beyond the body; the lag region adds 0.1 m and the turn
    # (1 rad/s x 0.1 s) moves a corner by at most 0.047 m, so more than 0.2 m stays beyond the area: far above the
    # 0.10 m band the kernel may allow
    assert excess_distance(own, person) > 0.2
    assert excess_distance(body, person) == pytest.approx(0.40 if person.core[0][1] > 2.25 else 0.37)
