"""Bounded proof checks on the trusted geometry and model functions (``models/``), each against an independent oracle.

Every check returns ``(problems, cases)``: ``problems`` is a list of sentences naming the function, its inputs, what
it returned and what was expected; ``cases`` counts the cases compared. Standard library and the project only;
deterministic (the one generator has a fixed seed); each check runs in well under 10 s.

* ``domain_problems``: every model entry point refuses input outside its domain with a ValueError naming the
  argument, as a whole phrase and case and all (E2: the kernel turns an exception into INTERLOCK; a deleted guard
  would let NaN or garbage build a geometry silently, and a TypeError or NameError would be a different, unplanned
  failure).
* ``motion_layer_problems``: ``models.motion.motion_blockade``'s stop and warning layers hold every sampled pose of
  the braking body (turned by up to w T, moved along every direction the docstring allows), in scenes turning at
  0.5 rad/s as the kernel calls it, and equal the body stretched along the travel where nothing turns (T2).
* ``normal_approach_problems``: ``models.iso13855.minimum_distance_normal`` (and ``kernel.config``'s
  ``minimum_distance_mm`` and a cell file's ``danger_distance_mm`` with ``[approach] kind = "normal"``) against ISO
  13855's normal-approach rule written out here, on a grid of T and d and on hand-computed values (Z1).
* ``contains_problems``: ``models.geometry.contains`` against a brute-force oracle that samples the inner shape's
  boundary densely and tests every sample with a point-in-shape test written here (ray casting, segment distance).
* ``tag_match_problems``: ``models.tagmatch.match_tags`` against the candidate / one-to-one definition of its
  docstring, on exhaustive small scenes (1-3 tags x 1-3 objects, each pair inside, exactly at or just beyond the
  match radius), with duplicated ids, under every permutation of both lists (H2).

Run: ``python -m proofs.model_checks`` prints each check's cases, problems and run time.
"""
from __future__ import annotations

import copy
import itertools
import math
import random
import re
import time
import tomllib
from pathlib import Path

from models import blockade, geometry, iso13855, motion, tagmatch
from models.geometry import CONTAIN_TOL, Shape

ROOT = Path(__file__).resolve().parents[1]
NAN, INF = float("nan"), float("inf")


# ---------------------------------------------------------------------------------------------------------------
# 1. domains: every refusal is a ValueError naming the argument


def _person(**kw):
    args = dict(body=Shape.circle(0.0, 0.0, 0.3), approach_speed_mps=1.6, response_time_s=0.5, warning_margin_m=1.0,
                class_margin_m=0.0)
    args.update(kw)
    return lambda: blockade.person_blockade(**args)


MOTION_OK = dict(x=0.0, y=0.0, heading_rad=0.0, vx_mps=1.0, vy_mps=0.0, yaw_rate_rps=0.0, length_m=1.0, width_m=0.5,
                 reaction_time_s=0.1, deceleration_mps2=1.0, stop_margin_m=0.1, warning_margin_m=0.5,
                 warning_time_s=1.0, permitted_speed_mps=1.0, permitted_yaw_rate_rps=0.0, holonomic=False,
                 standstill_mps=0.0)


def _motion(**kw):
    args = dict(MOTION_OK)
    args.update(kw)
    return lambda: motion.motion_blockade(**args)


BODY_OK = dict(x=0.0, y=0.0, heading_rad=0.0, length_m=1.0, width_m=0.5)


def _body(**kw):
    args = dict(BODY_OK)
    args.update(kw)
    return lambda: motion.body_rectangle(**args)


POSE_OK = dict(x=0.0, y=0.0, heading_rad=0.0, vx_mps=1.0, vy_mps=0.0, yaw_rate_rps=0.0, report_t_ns=0,
               sample_t_ns=100_000_000, length_m=1.0, width_m=0.5, speed_bound_mps=1.0, yaw_rate_bound_rps=0.5,
               accel_bound_mps2=2.0, yaw_accel_bound_rps2=1.0)


def _pose(**kw):
    args = dict(POSE_OK)
    args.update(kw)
    return lambda: motion.pose_region(**args)


def _lateral(heading_rad=0.0, vx_mps=1.0, vy_mps=0.0):
    return lambda: motion.lateral_speed(heading_rad, vx_mps, vy_mps)


SQUARE = Shape.rectangle(0.0, 0.0, 1.0, 1.0)
SHADOW_OK = dict(body=SQUARE, camera_x=0.0, camera_y=0.0, camera_height_m=2.0, machine_height_m=1.0)


def _shadow(**kw):
    args = dict(SHADOW_OK)
    args.update(kw)
    return lambda: motion.floor_shadow(**args)


def _farthest(shape, points):
    return lambda: geometry.farthest_core_point_distance(shape, points)


def _seed001(K=1600.0, times=(0.5,), C=850.0, S_R=0.0, S_T=0.0, S_W=0.0):
    return lambda: iso13855.minimum_distance_seed001(K, times, C, S_R, S_T, S_W)


def _ttl(ttl=0.2, skew=0.01, cycle=0.05, out=0.01, stop=0.3, perc=0.1):
    return lambda: iso13855.total_response_time_s(ttl, skew, cycle, out, stop, perc)


TAG = ("t1", 0.0, 0.0, 0.5)
OBJ = ("o1", Shape.circle(0.0, 0.0, 0.3))


def _match(tags, objects):
    return lambda: tagmatch.match_tags(tags, objects)


def domain_cases() -> list[tuple[str, object, str]]:
    """(label, call, phrase the ValueError's message must contain (``names``): the argument it names)."""
    cases = []
    # models.blockade.person_blockade
    for body in ((0.0, 0.0), None, "circle", [((0.0, 0.0),), 0.3]):
        cases.append((f"person_blockade(body={body!r})", _person(body=body), "needs a Shape body"))
    for k in (0.0, -1.6, NAN, INF, "1.6", True):
        cases.append((f"person_blockade(approach_speed_mps={k!r})", _person(approach_speed_mps=k), "approach speed K"))
    for t in (0.0, -0.5, NAN, None):
        cases.append((f"person_blockade(response_time_s={t!r})", _person(response_time_s=t), "response time T"))
    for m in (-0.1, NAN, INF):
        cases.append((f"person_blockade(warning_margin_m={m!r})", _person(warning_margin_m=m), "warning margin"))
        cases.append((f"person_blockade(class_margin_m={m!r})", _person(class_margin_m=m), "class margin"))
    # models.motion.motion_blockade
    bad_finite = (NAN, INF, -INF, "0", None)
    for key, what in (("x", "x (m)"), ("y", "y (m)"), ("heading_rad", "heading (rad)"),
                      ("vx_mps", "velocity x (m/s)"), ("vy_mps", "velocity y (m/s)"),
                      ("yaw_rate_rps", "yaw rate (rad/s)")):
        for v in bad_finite:
            cases.append((f"motion_blockade({key}={v!r})", _motion(**{key: v}), what))
    for key, what in (("length_m", "machine length"), ("width_m", "machine width"),
                      ("deceleration_mps2", "deceleration")):
        for v in (0.0, -1.0, NAN):
            cases.append((f"motion_blockade({key}={v!r})", _motion(**{key: v}), what))
    for key, what in (("reaction_time_s", "reaction time"), ("stop_margin_m", "stop margin"),
                      ("warning_margin_m", "warning margin"), ("warning_time_s", "warning time"),
                      ("standstill_mps", "standstill tolerance"), ("permitted_speed_mps", "permitted speed"),
                      ("permitted_yaw_rate_rps", "permitted yaw rate")):
        for v in (-1e-9, -1.0, NAN, INF):
            cases.append((f"motion_blockade({key}={v!r})", _motion(**{key: v}), what))
    for h in (1, 0, "yes", None, 1.0):
        cases.append((f"motion_blockade(holonomic={h!r})", _motion(holonomic=h), "holonomic must be a bool"))
    # models.motion.body_rectangle, pose_region, lateral_speed, floor_shadow
    for key, what in (("x", "x (m)"), ("y", "y (m)"), ("heading_rad", "heading (rad)")):
        for v in bad_finite:
            cases.append((f"body_rectangle({key}={v!r})", _body(**{key: v}), what))
    for key, what in (("length_m", "machine length (m)"), ("width_m", "machine width (m)")):
        for v in (0.0, -1.0, NAN, None):
            cases.append((f"body_rectangle({key}={v!r})", _body(**{key: v}), what))
    for key, what in (("x", "x (m)"), ("y", "y (m)"), ("heading_rad", "heading (rad)"),
                      ("vx_mps", "velocity x (m/s)"), ("vy_mps", "velocity y (m/s)"),
                      ("yaw_rate_rps", "yaw rate (rad/s)")):
        for v in bad_finite:
            cases.append((f"pose_region({key}={v!r})", _pose(**{key: v}), what))
    for key, what in (("length_m", "machine length (m)"), ("width_m", "machine width (m)")):
        for v in (0.0, -1.0, NAN, None):
            cases.append((f"pose_region({key}={v!r})", _pose(**{key: v}), what))
    for key, what in (("report_t_ns", "report time (ns)"), ("sample_t_ns", "sample time (ns)")):
        for v, type_name in ((1.0, "float"), (1_000_000_000.0, "float"), (True, "bool"), ("0", "str"),
                             (None, "NoneType")):
            cases.append((f"pose_region({key}={v!r})", _pose(**{key: v}),
                          f"{what} must be an integer, got {type_name}"))
    for key, what in (("speed_bound_mps", "speed bound (m/s)"), ("yaw_rate_bound_rps", "yaw rate bound (rad/s)"),
                      ("accel_bound_mps2", "acceleration bound (m/s^2)"),
                      ("yaw_accel_bound_rps2", "yaw acceleration bound (rad/s^2)")):
        for v in (-1e-9, -1.0, NAN, INF, "1"):
            cases.append((f"pose_region({key}={v!r})", _pose(**{key: v}), what))
    for key, what in (("heading_rad", "heading (rad)"), ("vx_mps", "velocity x (m/s)"),
                      ("vy_mps", "velocity y (m/s)")):
        for v in bad_finite:
            cases.append((f"lateral_speed({key}={v!r})", _lateral(**{key: v}), what))
    for body in (None, (0.0, 0.0), [(0.0, 0.0), (1.0, 0.0)], "square"):
        cases.append((f"floor_shadow(body={body!r})", _shadow(body=body), "floor_shadow needs a Shape body"))
    for key, what in (("camera_x", "camera x (m)"), ("camera_y", "camera y (m)")):
        for v in bad_finite:
            cases.append((f"floor_shadow({key}={v!r})", _shadow(**{key: v}), what))
    for key, what in (("camera_height_m", "camera height (m)"), ("machine_height_m", "machine height (m)")):
        for v in (0.0, -1.0, NAN, INF, None):
            cases.append((f"floor_shadow({key}={v!r})", _shadow(**{key: v}), what))
    for machine_h, camera_h in ((2.5, 2.5), (3.0, 2.5), (2.5, 0.5)):
        cases.append((f"floor_shadow(camera_height_m={camera_h}, machine_height_m={machine_h})",
                      _shadow(camera_height_m=camera_h, machine_height_m=machine_h),
                      f"machine height {machine_h} m must be below the camera's {camera_h} m: "
                      "its shadow would be unbounded"))
    # models.geometry.farthest_core_point_distance: every point checked, wherever it stands in the list
    for v in bad_finite:
        for what, point in (("point x", (v, 0.0)), ("point y", (0.0, v))):
            cases.append((f"farthest_core_point_distance(square, [{point!r}])", _farthest(SQUARE, [point]), what))
            cases.append((f"farthest_core_point_distance(square, [(0.5, 0.5), {point!r}])",
                          _farthest(SQUARE, [(0.5, 0.5), point]), what))
    # models.geometry.excess_distance: both arguments must be Shapes
    for other in (None, (0.0, 0.0), [(0.0, 0.0), (1.0, 0.0)], "square", 1.0):
        cases.append((f"excess_distance({other!r}, square)", lambda o=other: geometry.excess_distance(o, SQUARE),
                      "excess_distance needs two Shapes"))
        cases.append((f"excess_distance(square, {other!r})", lambda o=other: geometry.excess_distance(SQUARE, o),
                      "excess_distance needs two Shapes"))
    # models.iso13855
    for times in ("0.5", "", b"\x01", b"", 3, None):
        cases.append((f"minimum_distance_seed001(times_s={times!r})", _seed001(times=times),
                      "response times must be a sequence of numbers"))
    cases.append(("minimum_distance_seed001(times_s=[])", _seed001(times=[]), "at least one response time"))
    cases.append(("minimum_distance_seed001(times_s=())", _seed001(times=()), "at least one response time"))
    for times, what in (([None], "response time T1 (s)"), ([0.1, -0.1], "response time T2 (s)"),
                        ([NAN], "response time T1 (s)"), (["0.1"], "response time T1 (s)"),
                        ([0.1, 0.2, INF], "response time T3 (s)")):
        cases.append((f"minimum_distance_seed001(times_s={times!r})", _seed001(times=times), what))
    for k in (0.0, -1600.0, NAN):
        cases.append((f"minimum_distance_seed001(K_mm_s={k!r})", _seed001(K=k), "approach speed K"))
    for key, what in (("C", "supplement C"), ("S_R", "robot reach S_R"), ("S_T", "tool length S_T"),
                      ("S_W", "working part length S_W")):
        cases.append((f"minimum_distance_seed001({key}=-1)", _seed001(**{key: -1.0}), what))
    for t in (-0.1, NAN, "0.1"):
        cases.append((f"minimum_distance_normal(T_s={t!r}, 20)", lambda t=t: iso13855.minimum_distance_normal(t, 20.0),
                      "response time T (s)"))
    for d in (0.0, -14.0, NAN):
        cases.append((f"minimum_distance_normal(0.1, d_mm={d!r})",
                      lambda d=d: iso13855.minimum_distance_normal(0.1, d), "detection capability d"))
    for d in (40.000001, 41.0, 100.0):
        cases.append((f"minimum_distance_normal(0.1, d_mm={d!r})",
                      lambda d=d: iso13855.minimum_distance_normal(0.1, d), "detection capability d must be <= 40"))
    for h in (-0.001, 1000.001, 2000.0, NAN):
        cases.append((f"minimum_distance_horizontal(0.1, H_mm={h!r})",
                      lambda h=h: iso13855.minimum_distance_horizontal(0.1, h), "detection height H"))
    cases.append(("minimum_distance_horizontal(T_s=-1, 0)", lambda: iso13855.minimum_distance_horizontal(-1.0, 0.0),
                  "response time T (s)"))
    for v in (0.0, -0.2, NAN):
        cases.append((f"total_response_time_s(ttl_s={v!r})", _ttl(ttl=v), "TTL (s)"))
        cases.append((f"total_response_time_s(max_cycle_s={v!r})", _ttl(cycle=v), "max cycle (s)"))
    for key, what in (("skew", "clock skew"), ("out", "output latency"), ("stop", "machine stopping time"),
                      ("perc", "perception delay")):
        cases.append((f"total_response_time_s({key}=-0.01)", _ttl(**{key: -0.01}), what))
    # models.tagmatch.match_tags
    for shape in ((0.0, 0.0), None, "circle", geometry):
        cases.append((f"match_tags([TAG], [('o1', {shape!r})])", _match([TAG], [("o1", shape)]),
                      "object 'o1' shape must be a Shape"))
        cases.append((f"match_tags([], [('o1', {shape!r})])", _match([], [("o1", shape)]),
                      "object 'o1' shape must be a Shape"))
    for entry in (("t1", 0.0, 0.0), ("t1", 0.0, 0.0, 0.5, 1.0), "t1", None, 5):
        cases.append((f"match_tags([{entry!r}], [OBJ])", _match([entry], [OBJ]),
                      "tag entry 0 must be (tag id, x, y, radius)"))
        cases.append((f"match_tags([TAG, {entry!r}], [])", _match([TAG, entry], []),
                      "tag entry 1 must be (tag id, x, y, radius)"))
    for r in ("0.5", None, -0.1, NAN):
        cases.append((f"match_tags([('t1', 0, 0, {r!r})], [OBJ])", _match([("t1", 0.0, 0.0, r)], [OBJ]),
                      "tag 't1' match radius"))
    for x, what in (("0", "tag 't1' x"), (NAN, "tag 't1' x")):
        cases.append((f"match_tags([('t1', {x!r}, 0, 0.5)], [OBJ])", _match([("t1", x, 0.0, 0.5)], [OBJ]), what))
    cases.append(("match_tags([('t1', 0, inf, 0.5)], [OBJ])", _match([("t1", 0.0, INF, 0.5)], [OBJ]), "tag 't1' y"))
    for tid in ("", None, 7):
        cases.append((f"match_tags([({tid!r}, 0, 0, 0.5)], [OBJ])", _match([(tid, 0.0, 0.0, 0.5)], [OBJ]),
                      "tag entry 0 id must be a non-empty string"))
    for entry in (("o1",), ("o1", Shape.circle(0.0, 0.0, 1.0), 1), "obj", None, 5):
        cases.append((f"match_tags([TAG], [{entry!r}])", _match([TAG], [entry]),
                      "object entry 0 must be (object id, shape)"))
        cases.append((f"match_tags([], [OBJ, {entry!r}])", _match([], [OBJ, entry]),
                      "object entry 1 must be (object id, shape)"))
    for oid in ("", None):
        cases.append((f"match_tags([TAG], [({oid!r}, circle)])", _match([TAG], [(oid, Shape.circle(0, 0, 1))]),
                      "object entry 0 id must be a non-empty string"))
    return cases


# The valid calls the refusals above perturb: each must be accepted, with the documented value (else a function
# refusing everything, or returning nothing, would pass the refusals). (label, call, check(value) -> why not | "").
def _near(want: float):
    return lambda got: "" if isinstance(got, float) and _approx(got, want) else f"expected {want}"


def _person_layers(body, k, t, wm, cm):
    """person_blockade's docstring: stop = body dilated by K T + class margin, warning = stop dilated by the warning
    margin, object = the body."""
    def check(b):
        if not isinstance(b, blockade.Blockade):
            return "expected a Blockade"
        if b.object != body:
            return f"expected object = the body {body}"
        for name, layer, grow in (("stop", b.stop, k * t + cm), ("warning", b.warning, k * t + cm + wm)):
            if not isinstance(layer, Shape) or layer.core != body.core or not _approx(layer.radius,
                                                                                       body.radius + grow):
                return f"expected {name} = the body dilated by {grow} m"
        return ""
    return check


def _shape_near(core, radius: float, slack: float = 1e-8):
    """A Shape whose core has exactly the vertices ``core`` (up to 1e-12 m, any order) and whose radius is
    ``radius`` or at most ``slack`` more (the 1 nm ROUNDING_M the motion model adds where it sampled or dilated)."""
    def check(got):
        if not isinstance(got, Shape):
            return "expected a Shape"
        if len(got.core) != len(core) or any(min(math.dist(v, w) for w in got.core) > 1e-12 for v in core):
            return f"expected the core {core}"
        if not radius <= got.radius <= radius + slack:
            return f"expected the radius {radius} (+ at most {slack})"
        return ""
    return check


TRIANGLE = Shape.hull([(0.0, 0.0), (4.0, 0.0), (0.0, 3.0)])     # a 3-4-5 triangle, hypotenuse 3 x + 4 y = 12

BASELINE_CASES = [
    ("person_blockade(circle r 0.3, K 1.6, T 0.5, warning 1.0)", _person(),
     _person_layers(Shape.circle(0.0, 0.0, 0.3), 1.6, 0.5, 1.0, 0.0)),
    ("person_blockade(rectangle, K 2, T 0.25, warning 0.5, class 0.2)",
     _person(body=Shape.rectangle(0, 0, 1, 2), approach_speed_mps=2.0, response_time_s=0.25, warning_margin_m=0.5,
             class_margin_m=0.2),
     _person_layers(Shape.rectangle(0, 0, 1, 2), 2.0, 0.25, 0.5, 0.2)),
    ("minimum_distance_seed001(1600, [0.5], 850, 0, 0, 0)", _seed001(), _near(1600 * 0.5 + 850)),
    ("minimum_distance_seed001(2000, [0.1, 0.2, 0.05], 1200, 540, 100, 50)",
     _seed001(K=2000.0, times=[0.1, 0.2, 0.05], C=1200.0, S_R=540.0, S_T=100.0, S_W=50.0), _near(700.0 + 1890.0)),
    ("minimum_distance_seed001(1600, (0.67,), 1200, 0, 100, 50)",
     _seed001(times=(0.67,), C=1200.0, S_T=100.0, S_W=50.0), _near(2422.0)),
    ("minimum_distance_horizontal(0.5, 0)", lambda: iso13855.minimum_distance_horizontal(0.5, 0.0), _near(2000.0)),
    ("minimum_distance_horizontal(0.5, 1000)", lambda: iso13855.minimum_distance_horizontal(0.5, 1000.0),
     _near(1650.0)),
    ("minimum_distance_horizontal(0.1, 500)", lambda: iso13855.minimum_distance_horizontal(0.1, 500.0),
     _near(1160.0)),
    ("total_response_time_s(0.2, 0.01, 0.05, 0.01, 0.3, 0.1)", _ttl(), _near(0.67)),
    ("match_tags([TAG], [OBJ])", _match([TAG], [OBJ]), lambda got: "" if got == {"t1": "o1"} else
     "expected {'t1': 'o1'}"),
    # the body: length along the heading, centred on (x, y)
    ("body_rectangle(0, 0, 0, 2, 1)", _body(length_m=2.0, width_m=1.0),
     _shape_near([(-1.0, -0.5), (1.0, -0.5), (1.0, 0.5), (-1.0, 0.5)], 0.0, 0.0)),
    ("body_rectangle(3, 4, pi/2, 2, 1)", _body(x=3.0, y=4.0, heading_rad=math.pi / 2, length_m=2.0, width_m=1.0),
     _shape_near([(2.5, 3.0), (3.5, 3.0), (3.5, 5.0), (2.5, 5.0)], 0.0, 0.0)),
    # pose lag: no time between report and sample is the body; a standstill with speed bound 0.5 for 1 s is the
    # body dilated by 0.5; moving at 1 m/s for 0.1 s with |a| <= 2 is the body 0.1 ahead dilated by 2 x 0.1^2 / 2
    ("pose_region(report time = sample time)", _pose(sample_t_ns=0),
     _shape_near([(-0.5, -0.25), (0.5, -0.25), (0.5, 0.25), (-0.5, 0.25)], 0.0)),
    ("pose_region(standstill, speed bound 0.5, 1 s)",
     _pose(vx_mps=0.0, sample_t_ns=1_000_000_000, speed_bound_mps=0.5, yaw_rate_bound_rps=0.0,
           accel_bound_mps2=None, yaw_accel_bound_rps2=None),
     _shape_near([(-0.5, -0.25), (0.5, -0.25), (0.5, 0.25), (-0.5, 0.25)], 0.5)),
    ("pose_region(1 m/s, 0.1 s, acceleration bound 2)", _pose(yaw_rate_bound_rps=0.0, yaw_accel_bound_rps2=None),
     _shape_near([(-0.4, -0.25), (0.6, -0.25), (0.6, 0.25), (-0.4, 0.25)], 0.01)),
    # the velocity's component across the heading
    ("lateral_speed(0, 0, 2): straight across", _lateral(0.0, 0.0, 2.0), _near(2.0)),
    ("lateral_speed(pi/2, 3, 0): straight across", _lateral(math.pi / 2, 3.0, 0.0), _near(3.0)),
    ("lateral_speed(0, 5, 0): along the heading", _lateral(0.0, 5.0, 0.0), _near(0.0)),
    ("lateral_speed(heading (0.8, 0.6), 1, 0)", _lateral(math.atan2(0.6, 0.8), 1.0, 0.0), _near(0.6)),
    # the floor shadow: the top at height m seen from height h lands scaled by h / (h - m) about the camera's foot
    ("floor_shadow(unit square, camera (0, 0, 2), machine 1)", _shadow(),
     _shape_near([(0.0, 0.0), (2.0, 0.0), (2.0, 2.0), (0.0, 2.0)], 0.0)),
    ("floor_shadow(disc r 0.5 at (1, 0), camera (0, 0, 3), machine 1)",
     _shadow(body=Shape.circle(1.0, 0.0, 0.5), camera_height_m=3.0),
     _shape_near([(1.0, 0.0), (1.5, 0.0)], 0.75)),
    # the farthest point from a core (its radius left out): inside a polygon is 0, outside its distance to the edges
    ("farthest_core_point_distance(unit square, [(0.5, 0.5)])", _farthest(SQUARE, [(0.5, 0.5)]), _near(0.0)),
    ("farthest_core_point_distance(unit square, [(0.5, 0.5), (2, 0.5), (4, 5)])",
     _farthest(SQUARE, [(0.5, 0.5), (2.0, 0.5), (4.0, 5.0)]), _near(5.0)),
    ("farthest_core_point_distance(unit square dilated by 0.7, [(4, 5)])",
     _farthest(SQUARE.dilate(0.7), [(4.0, 5.0)]), _near(5.0)),
    ("farthest_core_point_distance(3-4-5 triangle, [(1, 1)])", _farthest(TRIANGLE, [(1.0, 1.0)]), _near(0.0)),
    ("farthest_core_point_distance(3-4-5 triangle, [(1, 1), (4, 3)])",
     _farthest(TRIANGLE, [(1.0, 1.0), (4.0, 3.0)]), _near(12.0 / 5.0)),
    ("farthest_core_point_distance(segment (0, 0)-(2, 0), [(1, 3), (-3, -4)])",
     _farthest(Shape.capsule(0.0, 0.0, 2.0, 0.0, 0.1), [(1.0, 3.0), (-3.0, -4.0)]), _near(5.0)),
]


def names(message: str, expected: str) -> bool:
    """Does ``message`` hold ``expected`` as a whole phrase: case and all, not run into a longer word on either side
    (so "XXx (m)XX" or "X (M)" do not name "x (m)", and "yaw rate bound (rad/s)" does not name "yaw rate (rad/s)")?"""
    return re.search(r"(?<!\w)" + re.escape(expected) + r"(?!\w)", message) is not None


def domain_problems() -> tuple[list[str], int]:
    """E2: each call outside its domain raises ValueError whose message names the argument; the valid calls they
    perturb are accepted with the documented value."""
    problems, cases = [], domain_cases()
    for label, call, check in BASELINE_CASES:
        got = _call(call)
        why = check(got)
        if why:
            problems.append(f"{label} returned {got!r}; {why}")
    for label, call, expected in cases:
        try:
            got = call()
        except ValueError as exc:
            if not names(str(exc), expected):
                problems.append(f"{label} raised ValueError({str(exc)!r}); expected a message naming {expected!r}")
            continue
        except Exception as exc:   # noqa: BLE001 - any other exception is the problem reported
            problems.append(f"{label} raised {type(exc).__name__}({exc}); expected ValueError naming {expected!r}")
            continue
        problems.append(f"{label} returned {got!r}; expected ValueError naming {expected!r}")
    return problems, len(cases) + len(BASELINE_CASES)


# motion_blockade's layers against the motion they stand for (valid calls): each layer holds every place the body
# can be (sampled: a sample outside is a certain failure), and where nothing turns it is the body stretched along
# the travel exactly (seed 000's layers: equal to machine_blockade's).

def _rect_corners(x, y, h, length, width, theta=0.0):
    c, s = math.cos(h + theta), math.sin(h + theta)
    return [(x + a * length / 2 * c - b * width / 2 * s, y + a * length / 2 * s + b * width / 2 * c)
            for a, b in ((1, 1), (1, -1), (-1, -1), (-1, 1))]


def _swept_samples(x, y, h, length, width, thetas, shifts, margin, rays=12):
    """Points of the union over rotations theta and displacements p of (body turned by theta + p) + D(margin)."""
    out = set()
    circle = [(0.0, 0.0)] if margin == 0 else [(margin * math.cos(2 * math.pi * k / rays),
                                                 margin * math.sin(2 * math.pi * k / rays)) for k in range(rays)]
    for theta in thetas:
        for cx, cy in _rect_corners(x, y, h, length, width, theta):
            for px, py in shifts:
                for mx, my in circle:
                    out.add((cx + px + mx, cy + py + my))
    return out


def _layer_holds(shape: Shape, points) -> tuple[float, float] | None:
    """The first point outside the shape by more than 1e-9 m (the shape tested with this module's own test)."""
    core = list(shape.core)
    for x, y in points:
        if core_distance(core, x, y) - shape.radius > 1e-9:
            return (x, y)
    return None


def _layer_excess(shape: Shape, region_core, region_radius) -> float:
    """How far the shape reaches beyond the convex region hull(region_core) + D(region_radius): exact, the largest
    over the shape's core vertices of their distance to the region's core plus the shape's radius."""
    return max(core_distance(region_core, x, y) for x, y in shape.core) + shape.radius - region_radius


def motion_layer_problems() -> tuple[list[str], int]:
    problems, cases = [], 0
    L, W, tr, a, sm, wm, wt = 1.0, 0.5, 0.1, 1.0, 0.1, 0.5, 1.0

    def layers(label, **kw):
        args = dict(MOTION_OK, length_m=L, width_m=W, reaction_time_s=tr, deceleration_mps2=a, stop_margin_m=sm,
                    warning_margin_m=wm, warning_time_s=wt)
        args.update(kw)
        got = _call(lambda: motion.motion_blockade(**args))
        if not (isinstance(got, blockade.Blockade) and all(isinstance(s, Shape) for s in
                                                           (got.object, got.stop, got.warning))):
            problems.append(f"motion_blockade({label}) returned {got!r}; expected a Blockade of three Shapes")
            return None
        body = _rect_corners(args["x"], args["y"], args["heading_rad"], L, W)
        if got.object.radius != 0.0 or _layer_excess(got.object, body, 0.0) > 1e-12 or len(got.object.core) != 4:
            problems.append(f"motion_blockade({label}).object = {got.object}; expected the body rectangle {body}")
        return got

    # Nothing turns, one travel direction or two opposite ones: exact stretched rectangles.
    for label, kw, h, fwd, back in (
            ("heading 0, v = (1, 0)", dict(), 0.0, True, False),
            ("heading pi/6, v along it", dict(heading_rad=math.pi / 6, vx_mps=math.cos(math.pi / 6),
                                              vy_mps=math.sin(math.pi / 6)), math.pi / 6, True, False),
            ("holonomic, heading 0, v = (0, 1) sideways", dict(vx_mps=0.0, vy_mps=1.0, holonomic=True), math.pi / 2,
             True, False),
            ("non-holonomic standstill, permitted 1 m/s", dict(vx_mps=0.0, standstill_mps=0.05), 0.0, True, True)):
        cases += 1
        got = layers(label, **kw)
        if got is None:
            continue
        v = 1.0
        d = v * tr + v * v / (2 * a)
        heading = kw.get("heading_rad", 0.0)
        for name, layer, reach, radius in (("stop", got.stop, d, sm), ("warning", got.warning, d + v * wt, sm + wm)):
            # the body (length along the heading) stretched along the travel angle h by `reach`, both ways if back
            ux, uy = math.cos(h), math.sin(h)
            along = abs(math.cos(h - heading)) > 0.5
            cx = (reach / 2 * ux) if not back else 0.0
            cy = (reach / 2 * uy) if not back else 0.0
            grow = reach * (2 if back else 1)
            region = (_rect_corners(cx, cy, heading, L + grow, W) if along else
                      _rect_corners(cx, cy, heading, L, W + grow))
            excess = _layer_excess(layer, region, radius)
            missing = _layer_holds(layer, _swept_samples(cx, cy, heading, L + grow if along else L,
                                                         W if along else W + grow, (0.0,), [(0.0, 0.0)], radius))
            if excess > 1e-7 or missing is not None:
                problems.append(f"motion_blockade({label}).{name} = {layer}; expected the body stretched "
                                f"{reach} m along {h:.4f} rad{' both ways' if back else ''} dilated by {radius} m "
                                f"(reaches {excess:.3g} m beyond it; misses {missing})")
            if radius != layer.radius:
                problems.append(f"motion_blockade({label}).{name} has radius {layer.radius}; expected exactly "
                                f"{radius} (equal to machine_blockade's: nothing is sampled)")
    # Holonomic standstill: the braking path in any direction.
    cases += 1
    got = layers("holonomic standstill, permitted 0.5 m/s", vx_mps=0.0, holonomic=True, standstill_mps=0.05,
                 permitted_speed_mps=0.5)
    if got is not None:
        v = 0.5
        d = v * tr + v * v / (2 * a)
        body = _rect_corners(0.0, 0.0, 0.0, L, W)
        for name, layer, reach, radius in (("stop", got.stop, d, sm), ("warning", got.warning, d + v * wt, sm + wm)):
            excess = _layer_excess(layer, body, reach + radius)
            missing = _layer_holds(layer, _swept_samples(0.0, 0.0, 0.0, L, W, (0.0,), [(0.0, 0.0)], reach + radius,
                                                         rays=48))
            if excess > 0.05 or missing is not None:
                problems.append(f"motion_blockade(holonomic standstill).{name} = {layer}; expected the body dilated by "
                                f"{reach + radius} m, up to its arcs' sagitta (reaches {excess:.3g} m beyond it; "
                                f"misses {missing})")
    # Turning (yaw rate w > 0, as the kernel always passes it): the body turned by up to w T about its centre and
    # moved along every direction within w T of a travel direction (w (T + warning time) for the warning's further
    # paths); from a holonomic standstill along every direction. Moving along the heading, sideways on a holonomic
    # base, standing still forwards or backwards, and standing still holonomic.
    w = 0.5
    for label, kw, h, directions, v, any_direction in (
            ("heading 0.3, v along it", dict(heading_rad=0.3, vx_mps=math.cos(0.3), vy_mps=math.sin(0.3)), 0.3,
             (0.3,), 1.0, False),
            ("holonomic, heading 0, v = (0, 1) sideways", dict(vx_mps=0.0, vy_mps=1.0, holonomic=True), 0.0,
             (math.pi / 2,), 1.0, False),
            ("non-holonomic standstill, permitted 1 m/s", dict(vx_mps=0.0, standstill_mps=0.05), 0.0,
             (0.0, math.pi), 1.0, False),
            ("holonomic standstill, permitted 0.5 m/s", dict(vx_mps=0.0, holonomic=True, standstill_mps=0.05,
                                                             permitted_speed_mps=0.5), 0.0, (0.0,), 0.5, True)):
        cases += 1
        got = layers(f"{label}, yaw rate {w}", yaw_rate_rps=w, permitted_yaw_rate_rps=w, **kw)
        if got is None:
            continue
        horizon = tr + v / a
        d = v * tr + v * v / (2 * a)
        turn = min(math.pi, w * horizon)
        spread = math.pi if any_direction else turn
        spread_w = math.pi if any_direction else min(math.pi, w * (horizon + wt))
        thetas = (-turn, -turn / 2, 0.0, turn / 2, turn)
        fan = lambda width: [width * k / 4 for k in range(-4, 5)]   # noqa: E731 - nine angles across the spread
        stop_shifts = {(r * math.cos(t + f), r * math.sin(t + f)) for t in directions for r in (0.0, d / 2, d)
                       for f in fan(spread)}
        warn_shifts = {(px + r * math.cos(t + f), py + r * math.sin(t + f)) for px, py in stop_shifts
                       for t in directions for r in (0.0, v * wt) for f in fan(spread_w)}
        half_diag = math.hypot(L / 2, W / 2)
        for name, layer, shifts, radius, reach in (("stop", got.stop, stop_shifts, sm, d),
                                                   ("warning", got.warning, warn_shifts, sm + wm, d + v * wt)):
            missing = _layer_holds(layer, _swept_samples(0.0, 0.0, h, L, W, thetas, shifts, radius, rays=8))
            excess = _layer_excess(layer, [(0.0, 0.0)], half_diag + reach + radius)
            if excess > 0.05 or missing is not None:
                problems.append(f"motion_blockade({label}, turning).{name} = {layer}; expected it to hold the body "
                                f"turned by up to {turn:.3f} rad and moved up to {reach} m within the spread, and to "
                                f"stay within {half_diag + reach + radius:.3f} m of the centre (misses {missing}; "
                                f"reaches {excess:.3g} m beyond that disc)")
    return problems, cases


# ---------------------------------------------------------------------------------------------------------------
# 2. ISO 13855 normal approach


def iso13855_normal_mm(T_s: float, d_mm: float) -> float:
    """ISO 13855 normal approach written out: S = 2000 T + C, C = 8 (d - 14) (C = 0 for d < 14, d <= 40 mm); if that
    S exceeds 500 mm, S = 1600 T + C, yet not less than 500 mm; S is never below 100 mm."""
    intrusion = 8.0 * (d_mm - 14.0) if d_mm >= 14.0 else 0.0
    first = 2000.0 * T_s + intrusion
    if first <= 500.0:
        return 100.0 if first < 100.0 else first
    second = 1600.0 * T_s + intrusion
    return 500.0 if second < 500.0 else second


# Worked by hand: (T s, d mm, S mm, how).
NORMAL_WORKED = [
    (0.1, 14.0, 200.0, "2000 x 0.1 + 0 = 200"),
    (0.2, 30.0, 500.0, "2000 x 0.2 + 128 = 528 > 500 -> 1600 x 0.2 + 128 = 448 -> at least 500"),
    (0.5, 30.0, 928.0, "2000 x 0.5 + 128 = 1128 > 500 -> 1600 x 0.5 + 128 = 928"),
    (0.02, 14.0, 100.0, "2000 x 0.02 = 40 -> at least 100"),
    (0.0, 1.0, 100.0, "0 + 0 -> at least 100"),
    (0.0, 40.0, 208.0, "0 + 8 x 26 = 208"),
    (0.25, 14.0, 500.0, "2000 x 0.25 = 500, not > 500: S = 500 (the 500 mm switch point)"),
    (0.2, 26.5, 500.0, "2000 x 0.2 + 8 x 12.5 = 500, not > 500: S = 500"),
    (0.3, 14.0, 500.0, "600 > 500 -> 1600 x 0.3 = 480 -> at least 500"),
    (1.0, 20.0, 1648.0, "2048 > 500 -> 1600 + 48 = 1648"),
    (0.1, 20.0, 248.0, "200 + 8 x 6 = 248"),
    (0.01, 40.0, 228.0, "20 + 208 = 228"),
    (0.05, 10.0, 100.0, "100 + 0 = 100"),
    (0.67, 40.0, 1280.0, "1340 + 208 > 500 -> 1072 + 208 = 1280"),
]
NORMAL_T = (0.0, 0.001, 0.01, 0.02, 0.03, 0.04, 0.05, 0.1, 0.15, 0.196, 0.2, 0.21, 0.225, 0.25, 0.26, 0.3, 0.3125,
            0.35, 0.4, 0.5, 0.67, 0.75, 1.0, 1.5, 2.0, 5.0, 10.0)
NORMAL_D = (0.5, 1.0, 5.0, 13.999, 14.0, 14.5, 15.0, 20.0, 26.5, 30.0, 35.0, 39.999, 40.0)


def _approx(a: float, b: float) -> bool:
    return abs(a - b) <= 1e-9 * max(1.0, abs(b))


def _design7() -> dict:
    return tomllib.loads((ROOT / "workcell" / "cells" / "design7.toml").read_text())


# [timing] variants of DESIGN §7's cell (ms): ΣT = ttl + skew + max_cycle + output latency + stopping + perception.
TIMINGS = [
    dict(ttl_ms=20, loss_timeout_ms=100, hold_ms=100, max_cycle_ms=10, skew_ms=0, output_latency_ms=0,
         stopping_time_ms=70, perception_delay_ms=0),            # 0.100 s
    dict(ttl_ms=20, loss_timeout_ms=100, hold_ms=100, max_cycle_ms=10, skew_ms=0, output_latency_ms=0,
         stopping_time_ms=20, perception_delay_ms=0),            # 0.050 s
    dict(ttl_ms=100, loss_timeout_ms=200, hold_ms=200, max_cycle_ms=50, skew_ms=10, output_latency_ms=10,
         stopping_time_ms=30, perception_delay_ms=0),            # 0.200 s
    dict(ttl_ms=100, loss_timeout_ms=200, hold_ms=200, max_cycle_ms=50, skew_ms=0, output_latency_ms=0,
         stopping_time_ms=100, perception_delay_ms=0),           # 0.250 s
    dict(ttl_ms=200, loss_timeout_ms=1000, hold_ms=1000, max_cycle_ms=50, skew_ms=10, output_latency_ms=10,
         stopping_time_ms=300, perception_delay_ms=100),         # 0.670 s (DESIGN §7)
    dict(ttl_ms=200, loss_timeout_ms=1000, hold_ms=1000, max_cycle_ms=50, skew_ms=10, output_latency_ms=10,
         stopping_time_ms=630, perception_delay_ms=100),         # 1.000 s
]
TIMING_TERMS = ("ttl_ms", "skew_ms", "max_cycle_ms", "output_latency_ms", "stopping_time_ms", "perception_delay_ms")


def normal_approach_problems() -> tuple[list[str], int]:
    """Z1: minimum_distance_normal, kernel.config.minimum_distance_mm("normal") and a cell file's danger distance
    against the formula above."""
    from kernel.config import CellConfig, minimum_distance_mm

    problems, cases = [], 0
    for T, d, s, how in NORMAL_WORKED:
        cases += 1
        want = iso13855_normal_mm(T, d)
        if not _approx(want, s):   # the oracle itself against the hand computation
            problems.append(f"oracle iso13855_normal_mm({T}, {d}) = {want}, hand computation {how}: fix the oracle")
        got = _call(iso13855.minimum_distance_normal, T, d)
        if not (isinstance(got, float) and _approx(got, s)):
            problems.append(f"minimum_distance_normal(T_s={T}, d_mm={d}) returned {got!r}; expected {s} mm ({how})")
    for T in NORMAL_T:
        for d in NORMAL_D:
            want = iso13855_normal_mm(T, d)
            for label, fn in (("models.iso13855.minimum_distance_normal", iso13855.minimum_distance_normal),
                              ("kernel.config.minimum_distance_mm({'kind': 'normal'})",
                               lambda T, d: minimum_distance_mm({"kind": "normal", "resolution_mm": d}, T))):
                cases += 1
                got = _call(fn, T, d)
                if not (isinstance(got, float) and _approx(got, want)):
                    problems.append(f"{label}(T={T} s, d={d} mm) returned {got!r}; expected {want} mm "
                                    "(ISO 13855 normal approach)")
    # Through a cell file: DESIGN §7's cell with [approach] kind = "normal" and several [timing] tables.
    base = _design7()
    for timing in TIMINGS:
        sigma = math.fsum(timing[k] for k in TIMING_TERMS) / 1000.0
        for d in (1.0, 14.0, 14.5, 20.0, 30.0, 40.0):
            cases += 1
            data = copy.deepcopy(base)
            data["timing"] = dict(timing)
            data["approach"] = {"kind": "normal", "resolution_mm": d}
            label = f"CellConfig(design7, [approach] normal d={d} mm, ΣT={sigma} s)"
            try:
                cfg = CellConfig.from_dict(data)
                got_sigma, got = cfg.timing.response_time_s, cfg.danger_distance_mm
            except Exception as exc:   # noqa: BLE001
                problems.append(f"{label} raised {type(exc).__name__}({exc}); expected a valid cell")
                continue
            if not _approx(got_sigma, sigma):
                problems.append(f"{label}: timing.response_time_s = {got_sigma!r}; expected ΣT = {sigma} s")
            want = iso13855_normal_mm(sigma, d)
            if not (isinstance(got, float) and _approx(got, want)):
                problems.append(f"{label}: danger_distance_mm = {got!r}; expected {want} mm")
    return problems, cases


def _call(fn, *args):
    try:
        return fn(*args)
    except Exception as exc:   # noqa: BLE001 - reported as the value got
        return f"<{type(exc).__name__}: {exc}>"


# ---------------------------------------------------------------------------------------------------------------
# 3. contains against a brute-force oracle
#
# A test shape is (points, radius): a convex core given by its vertices in order (1 point, a segment, or a convex
# polygon in either orientation), dilated by radius. The oracle never looks at the Shape built from it.

CERTAIN_OUT = 1e-9   # a sample this far outside the outer shape is certainly outside (the oracle's own rounding is
                     # ~1e-15 m at these sizes)
ARC_SAMPLES = 96     # samples on the circle of radius r around each inner core vertex
EDGE_SAMPLES = 24    # samples along each inner core edge (and along its two offsets by r)


def _seg_dist(px, py, ax, ay, bx, by) -> tuple[float, float, float]:
    """Distance from p to the segment a-b, and the nearest point."""
    ex, ey = bx - ax, by - ay
    l2 = ex * ex + ey * ey
    t = 0.0 if l2 == 0.0 else max(0.0, min(1.0, ((px - ax) * ex + (py - ay) * ey) / l2))
    qx, qy = ax + t * ex, ay + t * ey
    return math.hypot(px - qx, py - qy), qx, qy


def _ring(pts):
    if len(pts) == 1:
        return [(pts[0], pts[0])]
    if len(pts) == 2:
        return [(pts[0], pts[1])]
    return list(zip(pts, pts[1:] + pts[:1]))


def _ray_inside(pts, x, y) -> bool:
    """Even-odd ray casting (a ray towards +x): is (x, y) inside the polygon?"""
    inside = False
    for (ax, ay), (bx, by) in _ring(pts):
        if (ay > y) != (by > y):
            xc = ax + (y - ay) * (bx - ax) / (by - ay)
            if x < xc:
                inside = not inside
    return inside


def core_distance(pts, x, y) -> float:
    if len(pts) >= 3 and _ray_inside(pts, x, y):
        return 0.0
    return min(_seg_dist(x, y, ax, ay, bx, by)[0] for (ax, ay), (bx, by) in _ring(pts))


def _outward_normals(pts):
    """Unit outward normals of a polygon's edges (either orientation)."""
    area2 = sum(ax * by - bx * ay for (ax, ay), (bx, by) in _ring(pts))
    sign = 1.0 if area2 > 0 else -1.0
    out = []
    for (ax, ay), (bx, by) in _ring(pts):
        ex, ey = bx - ax, by - ay
        n = math.hypot(ex, ey)
        if n > 0:
            out.append((sign * ey / n, -sign * ex / n))
    return out


def inner_samples(inner, outer) -> tuple[list[tuple[float, float]], float]:
    """Points of the inner shape: its core vertices, points along its edges, and (radius > 0) points on the circles
    of its radius around the vertices and on the edges offset by it both ways, plus the points of those circles
    in the directions away from the outer core and along the outer edges' normals. Every boundary point of the
    inner shape is within the returned covering distance of one of them."""
    pts, r = inner
    opts, _ = outer
    samples = list(pts)
    cover = 0.0
    for (ax, ay), (bx, by) in _ring(pts):
        length = math.hypot(bx - ax, by - ay)
        if length == 0.0:
            continue
        nx, ny = -(by - ay) / length, (bx - ax) / length
        for k in range(EDGE_SAMPLES + 1):
            t = k / EDGE_SAMPLES
            x, y = ax + t * (bx - ax), ay + t * (by - ay)
            samples.append((x, y))
            if r > 0:
                samples += [(x + r * nx, y + r * ny), (x - r * nx, y - r * ny)]
        cover = max(cover, length / (2 * EDGE_SAMPLES))
    if r > 0:
        directions = [(math.cos(2 * math.pi * k / ARC_SAMPLES), math.sin(2 * math.pi * k / ARC_SAMPLES))
                      for k in range(ARC_SAMPLES)]
        if len(opts) >= 3:
            directions += _outward_normals(opts)
        for vx, vy in pts:
            extra = []
            for (ax, ay), (bx, by) in _ring(opts):
                dist, qx, qy = _seg_dist(vx, vy, ax, ay, bx, by)
                if dist > 0:
                    extra.append(((vx - qx) / dist, (vy - qy) / dist))
            for ux, uy in directions + extra:
                samples.append((vx + r * ux, vy + r * uy))
        cover = max(cover, math.pi * r / ARC_SAMPLES)
    return samples, cover


def contains_oracle(outer, inner) -> tuple[bool | None, float]:
    """True / False when certain, None when the inner boundary comes within the sampling's covering distance of
    the outer boundary; and the largest sampled excess (distance beyond the outer shape, negative inside)."""
    opts, ro = outer
    samples, cover = inner_samples(inner, outer)
    worst = max(core_distance(opts, x, y) - ro for x, y in samples)
    if worst > CERTAIN_OUT:
        return False, worst
    # distance is 1-Lipschitz: every boundary point is within `cover` of a sample, so its excess is below zero;
    # the boundary inside a convex outer shape puts the whole convex inner shape inside.
    if worst < -cover - CERTAIN_OUT:
        return True, worst
    return None, worst


def _circle(cx, cy, r):
    return ([(cx, cy)], r)


def _rect(x0, y0, x1, y1, r=0.0):
    return ([(x0, y0), (x1, y0), (x1, y1), (x0, y1)], r)


def _seg(ax, ay, bx, by, r):
    return ([(ax, ay), (bx, by)], r)


TRI = [(0.0, 0.0), (4.0, 0.0), (0.0, 3.0)]   # sides 3, 4, 5: incircle centre (1, 1), radius 1

# (label, outer, inner, expected by hand)
CONTAINS_EDGE_CASES = [
    ("circle in itself", _circle(0, 0, 1), _circle(0, 0, 1), True),
    ("circle touching a circle from inside", _circle(0, 0, 1), _circle(0.25, 0, 0.75), True),
    ("circle crossing a circle by 1e-6", _circle(0, 0, 1), _circle(0.25 + 1e-6, 0, 0.75), False),
    ("circle 1e-6 wider than a concentric circle", _circle(0, 0, 1), _circle(0, 0, 1.000001), False),
    ("circle twice as wide", _circle(0, 0, 1), _circle(0, 0, 2), False),
    ("small circle well inside a circle", _circle(0, 0, 1), _circle(0.1, -0.2, 0.5), True),
    ("circle in a circle, equal radii, centre 1e-6 off", _circle(0, 0, 1), _circle(0, 1e-6, 1), False),
    ("point in an equal point", _circle(2, 3, 0), _circle(2, 3, 0), True),
    ("point 1e-6 from a point", _circle(2, 3, 0), _circle(2, 3 + 1e-6, 0), False),
    ("disc in a point", _circle(2, 3, 0), _circle(2, 3, 0.1), False),
    ("point in a disc, on its boundary", _circle(0, 0, 0.5), _circle(0.3, 0.4, 0), True),
    ("point 1e-6 beyond a disc", _circle(0, 0, 0.5), _circle(0.3, 0.4 + 1e-6, 0), False),
    ("rectangle in a circle, corners on it", _circle(0, 0, 5), _rect(-3, -4, 3, 4), True),
    ("rectangle in a circle, one side 1e-5 too far", _circle(0, 0, 5), _rect(-3, -4, 3.00001, 4), False),
    ("rectangle well inside a circle", _circle(0, 0, 5), _rect(-2, -2, 2, 2), True),
    ("segment in a circle, ends on it", _circle(0, 0, 1), _seg(-1, 0, 1, 0, 0), True),
    ("capsule in a circle, touching", _circle(0, 0, 1), _seg(-0.5, 0, 0.5, 0, 0.5), True),
    ("capsule crossing a circle by 1e-6", _circle(0, 0, 1), _seg(-0.5, 0, 0.5 + 1e-6, 0, 0.5), False),
    ("rectangle in itself", _rect(0, 0, 2, 1), _rect(0, 0, 2, 1), True),
    ("rectangle in a rectangle, touching three sides", _rect(0, 0, 2, 1), _rect(0, 0, 1, 1), True),
    ("rectangle 1e-6 longer than its container", _rect(0, 0, 2, 1), _rect(0, 0, 2.000001, 1), False),
    ("larger rectangle", _rect(0, 0, 2, 1), _rect(-1, -1, 3, 2), False),
    ("rectangle in a rectangle, crossing by 1e-6 at a corner", _rect(0, 0, 2, 1), _rect(1, 0.5, 2 + 1e-6, 1), False),
    ("triangle in itself", (TRI, 0.0), (TRI, 0.0), True),
    ("reversed triangle in itself", (TRI[::-1], 0.0), (TRI, 0.0), True),
    ("circle in a rectangle, touching all sides", _rect(0, 0, 1, 1), _circle(0.5, 0.5, 0.5), True),
    ("circle in a rectangle, 1e-6 too wide", _rect(0, 0, 1, 1), _circle(0.5, 0.5, 0.500001), False),
    ("circle in a rectangle, 1e-6 off centre", _rect(0, 0, 1, 1), _circle(0.5 + 1e-6, 0.5, 0.5), False),
    ("circle well inside a rectangle", _rect(0, 0, 1, 1), _circle(0.4, 0.6, 0.3), True),
    ("circle too wide for a rectangle", _rect(0, 0, 1, 1), _circle(0.5, 0.5, 0.6), False),
    ("circle far outside a rectangle", _rect(0, 0, 1, 1), _circle(5, 5, 0.1), False),
    ("incircle of a 3-4-5 triangle", (TRI, 0.0), _circle(1, 1, 1), True),
    ("circle well inside a triangle", (TRI, 0.0), _circle(1, 1, 0.9), True),
    ("incircle of a triangle, 1e-6 too wide", (TRI, 0.0), _circle(1, 1, 1.000001), False),
    ("incircle of a triangle, moved 1e-6 towards the hypotenuse", (TRI, 0.0), _circle(1.000001, 1, 1), False),
    ("disc in a dilated triangle, radius beyond the dilation", (TRI, 0.25), _circle(1, 1, 1.25), True),
    ("disc in a dilated triangle, 1e-6 too wide", (TRI, 0.25), _circle(1, 1, 1.250001), False),
    ("rectangle in its own dilation", _rect(0, 0, 2, 1, 0.5), _rect(0, 0, 2, 1), True),
    ("rectangle in a dilated rectangle, touching two sides", _rect(0, 0, 2, 1, 0.5), _rect(-0.5, 0, 2.5, 1), True),
    ("rectangle in a dilated rectangle, 1e-6 too long", _rect(0, 0, 2, 1, 0.5), _rect(-0.5, 0, 2.500001, 1), False),
    ("bounding box of a dilated rectangle", _rect(0, 0, 2, 1, 0.5), _rect(-0.5, -0.5, 2.5, 1.5), False),
    ("circle on a dilated rectangle's core corner", _rect(0, 0, 2, 1, 0.5), _circle(0, 0, 0.5), True),
    ("circle on a core corner, 1e-6 off", _rect(0, 0, 2, 1, 0.5), _circle(-1e-6, 0, 0.5), False),
    ("disc wider than the dilation, touching two sides", _rect(0, 0, 2, 1, 0.5), _circle(1, 0.5, 1.0), True),
    ("disc wider than the dilation, 1e-6 too wide", _rect(0, 0, 2, 1, 0.5), _circle(1, 0.5, 1.000001), False),
    ("disc wider than the dilation, well inside", _rect(0, 0, 4, 4, 0.5), _circle(2, 2, 2.0), True),
    ("disc wider than the dilation, touching four sides", _rect(0, 0, 4, 4, 0.5), _circle(2, 2, 2.5), True),
    ("disc wider than the dilation, too wide", _rect(0, 0, 4, 4, 0.5), _circle(2, 2, 2.6), False),
    ("dilated rectangle in itself", _rect(0, 0, 2, 1, 0.5), _rect(0, 0, 2, 1, 0.5), True),
    ("dilated rectangle in a wider dilation", _rect(0, 0, 2, 1, 0.5), _rect(0, 0, 2, 1, 0.25), True),
    ("dilated rectangle shifted by 1e-6", _rect(0, 0, 2, 1, 0.5), _rect(1e-6, 0, 2 + 1e-6, 1, 0.5), False),
    ("dilated rectangle 1e-6 wider", _rect(0, 0, 2, 1, 0.5), _rect(0, 0, 2, 1, 0.500001), False),
    ("dilated rectangle, smaller core, wider radius", _rect(0, 0, 4, 4, 0.5), _rect(1, 1, 3, 3, 1.5), True),
    ("dilated rectangle, smaller core, radius 1e-6 too wide", _rect(0, 0, 4, 4, 0.5), _rect(1, 1, 3, 3, 1.500001),
     False),
    ("circle in a capsule, equal radius", _seg(0, 0, 2, 0, 0.5), _circle(1, 0, 0.5), True),
    ("circle at a capsule's end", _seg(0, 0, 2, 0, 0.5), _circle(2, 0, 0.5), True),
    ("circle 1e-6 beyond a capsule's end", _seg(0, 0, 2, 0, 0.5), _circle(2.000001, 0, 0.5), False),
    ("disc wider than a capsule", _seg(0, 0, 2, 0, 0.5), _circle(1, 0, 0.6), False),
    ("capsule in a capsule, touching", _seg(0, 0, 2, 0, 0.5), _seg(0, 0.25, 2, 0.25, 0.25), True),
    ("capsule in itself", _seg(0, 0, 2, 0, 0.5), _seg(0, 0, 2, 0, 0.5), True),
    ("reversed capsule in itself", _seg(0, 0, 2, 0, 0.5), _seg(2, 0, 0, 0, 0.5), True),
    ("rectangle in a capsule, corners on it", _seg(0, 0, 2, 0, 0.5), _rect(0, -0.5, 2, 0.5), True),
    ("rectangle 0.1 beyond a capsule's straight part", _seg(0, 0, 2, 0, 0.5), _rect(-0.1, -0.5, 2, 0.5), False),
    ("segment in a segment", _seg(0, 0, 2, 0, 0), _seg(0.5, 0, 2, 0, 0), True),
    ("segment 1e-6 longer than a segment", _seg(0, 0, 2, 0, 0), _seg(0, 0, 2.000001, 0, 0), False),
    ("circle in a segment", _seg(0, 0, 2, 0, 0), _circle(1, 0, 0.1), False),
    ("rectangle in a segment", _seg(0, 0, 2, 0, 0), _rect(0, 0, 1, 1), False),
]

# Cases at the rounding slack itself: contains() accepts an excess of up to CONTAIN_TOL (the brute force cannot
# decide them: they pin the documented tolerance, as the code states it, an excess <= CONTAIN_TOL accepted).
_R_TOL = 0.5 + CONTAIN_TOL
CONTAINS_TOLERANCE_CASES = [
    ("circle off centre by exactly CONTAIN_TOL, equal radii", _circle(0, 0, 1), _circle(CONTAIN_TOL, 0, 1), True),
    ("point CONTAIN_TOL from a point", _circle(0, 0, 0), _circle(CONTAIN_TOL, 0, 0), True),
    ("circle CONTAIN_TOL wider than a square's incircle", _rect(0, 0, 1, 1), _circle(0.5, 0.5, _R_TOL), True),
    ("circle off centre by 10 CONTAIN_TOL, equal radii", _circle(0, 0, 1), _circle(10 * CONTAIN_TOL, 0, 1), False),
    ("circle 10 CONTAIN_TOL wider than a square's incircle", _rect(0, 0, 1, 1),
     _circle(0.5, 0.5, 0.5 + 10 * CONTAIN_TOL), False),
]


def _shape(desc) -> Shape:
    pts, r = desc
    return Shape.hull(pts, r)


def _random_core(rng: random.Random, cx: float, cy: float, size: float):
    kind = rng.randrange(4)
    if kind == 0:
        return [(cx, cy)]
    if kind == 1:
        a = rng.uniform(0, 2 * math.pi)
        h = size * rng.uniform(0.2, 1.0)
        return [(cx - h * math.cos(a), cy - h * math.sin(a)), (cx + h * math.cos(a), cy + h * math.sin(a))]
    # a convex polygon: points on an ellipse at sorted angles (convex by construction)
    n = rng.randrange(3, 8)
    rx, ry, rot = size * rng.uniform(0.3, 1.0), size * rng.uniform(0.3, 1.0), rng.uniform(0, math.pi)
    angles = sorted(rng.uniform(0, 2 * math.pi) for _ in range(n))
    pts = []
    for t in angles:
        ex, ey = rx * math.cos(t), ry * math.sin(t)
        pts.append((cx + ex * math.cos(rot) - ey * math.sin(rot), cy + ex * math.sin(rot) + ey * math.cos(rot)))
    if kind == 3:   # an axis-aligned rectangle
        w, h = size * rng.uniform(0.2, 1.0), size * rng.uniform(0.2, 1.0)
        pts = _rect(cx - w, cy - h, cx + w, cy + h)[0]
    return pts


def random_contains_cases(n: int = 400, seed: int = 13855):
    rng = random.Random(seed)
    out = []
    for i in range(n):
        outer = (_random_core(rng, 0.0, 0.0, rng.uniform(0.5, 3.0)), rng.choice([0.0, rng.uniform(0.05, 1.5)]))
        spread = rng.choice([0.1, 0.5, 1.5])
        inner = (_random_core(rng, rng.uniform(-spread, spread), rng.uniform(-spread, spread),
                              rng.uniform(0.05, 2.0)),
                 rng.choice([0.0, rng.uniform(0.01, 1.0), rng.uniform(0.5, 2.5)]))
        out.append((f"random case {i} (seed {seed})", outer, inner))
    return out


def contains_problems() -> tuple[list[str], int]:
    """models.geometry.contains against the brute-force oracle (hand-decided edge cases, the tolerance, and
    generated cases where the oracle is certain)."""
    problems, cases = [], 0

    def compare(label, outer, inner, want):
        got = _call(geometry.contains, _shape(outer), _shape(inner))
        if got is not want:
            problems.append(f"contains(outer={outer}, inner={inner}) [{label}] returned {got!r}; expected {want}")

    for label, outer, inner, want in CONTAINS_EDGE_CASES:
        cases += 1
        verdict, worst = contains_oracle(outer, inner)
        if verdict is not None and verdict is not want:
            problems.append(f"oracle disagrees with the hand expectation on {label}: {verdict} (largest sampled "
                            f"excess {worst:.3g} m), expected {want}: fix the case")
        if want is False and verdict is not False:
            problems.append(f"the oracle cannot see the excess in {label} (largest sampled {worst:.3g} m): fix it")
        if want is True and worst > CERTAIN_OUT:
            problems.append(f"oracle finds a sample of {label} outside by {worst:.3g} m: fix the case")
        compare(label, outer, inner, want)
    for label, outer, inner, want in CONTAINS_TOLERANCE_CASES:
        cases += 1
        compare(label + " (CONTAIN_TOL)", outer, inner, want)
    certain = {True: 0, False: 0}
    for label, outer, inner in random_contains_cases():
        verdict, _ = contains_oracle(outer, inner)
        if verdict is None:
            continue
        cases += 1
        certain[verdict] += 1
        compare(label, outer, inner, verdict)
    if min(certain.values()) < 50:
        problems.append(f"generated contains cases are lopsided ({certain}): widen the generator")
    return problems, cases


# ---------------------------------------------------------------------------------------------------------------
# 4. tag matching against its definition
#
# Tags sit at three points in convex position; every object is the hull of one vertex near each tag, placed from
# the tag along an axis towards the other tags, at a chosen distance: IN (half the radius), AT (exactly the
# radius: the float distance is exact, axis-aligned) or OUT (1e-6 beyond it). The nearest point of the object to
# the tag is that vertex (the object's edges leave it at less than 90 degrees from the axis), so each pair's
# distance is chosen independently of the others.

RADIUS = 0.5
IN, AT, OUT = "in", "at", "out"
OFFSET = {IN: RADIUS / 2, AT: RADIUS, OUT: RADIUS + 1e-6}
TAG_POINTS = [((0.0, 0.0), (1.0, 0.0)), ((1000.0, 300.0), (0.0, -1.0)), ((1000.0, -300.0), (0.0, 1.0))]


def expected_matches(tag_ids, obj_ids, near) -> dict[str, str]:
    """The docstring's definition. ``near[j][i]``: tag entry j is within its radius of object entry i."""
    tag_cands: dict[str, set] = {t: set() for t in tag_ids}
    obj_cands: dict[str, set] = {o: set() for o in obj_ids}
    for j, t in enumerate(tag_ids):
        for i, o in enumerate(obj_ids):
            if near[j][i]:
                tag_cands[t].add(o)
                obj_cands[o].add(t)
    out = {}
    for t in sorted(tag_cands):
        if tag_ids.count(t) != 1 or len(tag_cands[t]) != 1:
            continue
        (o,) = tag_cands[t]
        if obj_ids.count(o) != 1 or obj_cands[o] != {t}:
            continue
        out[t] = o
    return out


def _scene(classes, n_tags: int, n_objs: int):
    """Tag readings and object shapes for ``classes[j][i]`` (tag j, object i)."""
    tags = [(x, y) for (x, y), _ in TAG_POINTS[:n_tags]]
    shapes = []
    for i in range(n_objs):
        verts = []
        for j in range(n_tags):
            (x, y), (ux, uy) = TAG_POINTS[j]
            d = OFFSET[classes[j][i]]
            verts.append((x + ux * d, y + uy * d))
        shapes.append(Shape.hull(verts))
    return tags, shapes


def _id_patterns(n: int, prefix: str):
    """Distinct ids, the first two equal, all equal (the lists are permuted anyway)."""
    pats = [[f"{prefix}{k}" for k in range(n)]]
    if n >= 2:
        pats.append([f"{prefix}0"] + [f"{prefix}{k}" for k in range(n - 1)])
    if n >= 3:
        pats.append([f"{prefix}0"] * n)
    return pats


def _class_tables(n_tags: int, n_objs: int):
    """Every assignment of IN / AT / OUT to the pairs for up to 4 pairs; beyond that every candidate relation, the
    candidate pairs alternating IN and AT (and the other way round for 9 pairs), the others OUT."""
    pairs = [(j, i) for j in range(n_tags) for i in range(n_objs)]
    if len(pairs) <= 4:
        for combo in itertools.product((IN, AT, OUT), repeat=len(pairs)):
            yield combo
        return
    flips = (0, 1) if len(pairs) == 9 else (0,)
    for bits in itertools.product((True, False), repeat=len(pairs)):
        for flip in flips:
            yield tuple((AT if (j + i + flip) % 2 else IN) if b else OUT for b, (j, i) in zip(bits, pairs))


def _canonical(bits, n_tags, n_objs) -> bool:
    """Is this relation the least of its row/column permutations (one per class of relations)?"""
    rows = [bits[j * n_objs:(j + 1) * n_objs] for j in range(n_tags)]
    key = tuple(rows)
    for rp in itertools.permutations(range(n_tags)):
        for cp in itertools.permutations(range(n_objs)):
            if tuple(tuple(rows[r][c] for c in cp) for r in rp) < key:
                return False
    return True


def tag_match_problems() -> tuple[list[str], int]:
    """H2: match_tags against the definition on exhaustive small scenes, every list order (3 x 3: every relation in
    two orders, one relation of each row/column permutation class in every order)."""
    problems, cases = [], 0
    for n_tags in (1, 2, 3):
        for n_objs in (1, 2, 3):
            pairs = n_tags * n_objs
            for classes_flat in _class_tables(n_tags, n_objs):
                classes = [classes_flat[j * n_objs:(j + 1) * n_objs] for j in range(n_tags)]
                near = [[c != OUT for c in row] for row in classes]
                points, shapes = _scene(classes, n_tags, n_objs)
                if pairs == 9:
                    all_orders = _canonical(tuple(b for row in near for b in row), n_tags, n_objs)
                    id_sets = [(_id_patterns(3, "t")[0], _id_patterns(3, "o")[0]),
                               (_id_patterns(3, "t")[1], _id_patterns(3, "o")[0]),
                               (_id_patterns(3, "t")[0], _id_patterns(3, "o")[1])]
                else:
                    all_orders = True
                    id_sets = [(t, o) for t in _id_patterns(n_tags, "t") for o in _id_patterns(n_objs, "o")]
                if all_orders:
                    orders = [(tp, op) for tp in itertools.permutations(range(n_tags))
                              for op in itertools.permutations(range(n_objs))]
                else:
                    orders = [(tuple(range(n_tags)), tuple(range(n_objs))), ((1, 2, 0), (2, 0, 1))]
                for tag_ids, obj_ids in id_sets:
                    want = expected_matches(tag_ids, obj_ids, near)
                    tags = [(tag_ids[j], points[j][0], points[j][1], RADIUS) for j in range(n_tags)]
                    objs = [(obj_ids[i], shapes[i]) for i in range(n_objs)]
                    for tp, op in orders:
                        cases += 1
                        t_list, o_list = [tags[j] for j in tp], [objs[i] for i in op]
                        got = _call(tagmatch.match_tags, t_list, o_list)
                        if got != want or (isinstance(got, dict) and list(got) != sorted(got)):
                            desc = "; ".join(f"tag {tag_ids[j]}@{points[j]} " + ", ".join(
                                f"{obj_ids[i]}:{classes[j][i]}" for i in range(n_objs)) for j in range(n_tags))
                            problems.append(f"match_tags(tags order {tp}, objects order {op}) returned {got!r}; "
                                            f"expected {want!r} (pairs: {desc}; '{AT}' = distance exactly the "
                                            f"radius {RADIUS}, '{OUT}' = 1e-6 beyond it)")
                            if len(problems) > 50:
                                return problems, cases
    return problems, cases


CHECKS = (domain_problems, normal_approach_problems, contains_problems, tag_match_problems)


def main() -> int:
    bad = 0
    for check in CHECKS:
        start = time.perf_counter()
        problems, cases = check()
        took = time.perf_counter() - start
        bad += len(problems)
        print(f"{check.__name__}: {cases} cases, {len(problems)} problems, {took:.2f} s")
        for p in problems[:10]:
            print("  " + p)
    return 1 if bad else 0


if __name__ == "__main__":
    raise SystemExit(main())
