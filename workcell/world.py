"""A small deterministic world: bodies on scripted floor paths, sampled at integer-millisecond times.

A body is a person, a trolley, a standing dummy or a mobile machine (AGV). Its path is a list of waypoints
``[t_ms, x, y]`` in the cell frame, interpolated linearly and held still before the first and after the last one;
outside its ``[appear_ms, leave_ms)`` window a body is not in the cell at all. Speeds are checked against realistic
limits when the world is built (seed 001: walking 1.6 m/s, ISO 13855's K; the supply trolley at most 0.65 m/s,
seed 001 §4), so a script cannot make a body teleport.

The AGV is the one body that is not scripted in time: it drives along its route at the speed the arbiter permits
(closed loop, ``Agv``), with the deceleration its configuration states.
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field

from models.geometry import Shape

MAX_SPEED_MPS = {"person": 1.6, "trolley": 0.65, "dummy": 0.0, "agv": 5.0}
DEFAULT_SIZE = {                       # (length, width, height) in metres; a person is a cylinder of radius w/2
    "person": (0.5, 0.5, 1.75),
    "trolley": (1.0, 0.6, 0.5),
    "dummy": (0.4, 0.4, 1.7),
    "agv": (0.8, 0.5, 0.3),
}
SPEED_SLACK = 1e-6


class WorldError(ValueError):
    def __init__(self, key: str, rule: str):
        super().__init__(f"{key}: {rule}")
        self.key, self.rule = key, rule


@dataclass(frozen=True)
class Pose:
    x: float
    y: float
    heading: float
    speed: float


@dataclass
class Body:
    name: str
    kind: str                                  # person | trolley | dummy | agv
    path: tuple[tuple[int, float, float], ...]
    tag: str = ""                              # RTLS tag id carried (a trolley's, or a person's badge)
    appear_ms: int | None = None
    leave_ms: int | None = None
    size: tuple[float, float, float] = (0.0, 0.0, 0.0)

    def present(self, t_ms: float) -> bool:
        if self.appear_ms is not None and t_ms < self.appear_ms:
            return False
        return not (self.leave_ms is not None and t_ms >= self.leave_ms)

    def pose(self, t_ms: float) -> Pose:
        pts = self.path
        if t_ms <= pts[0][0] or len(pts) == 1:
            return Pose(pts[0][1], pts[0][2], self._heading(0), 0.0)
        for (t0, x0, y0), (t1, x1, y1) in zip(pts, pts[1:]):
            if t_ms < t1:
                f = (t_ms - t0) / (t1 - t0)
                speed = math.hypot(x1 - x0, y1 - y0) / ((t1 - t0) / 1000)
                return Pose(x0 + f * (x1 - x0), y0 + f * (y1 - y0), self._heading_of(x0, y0, x1, y1), speed)
        last = pts[-1]
        return Pose(last[1], last[2], self._heading(len(pts) - 2), 0.0)

    def _heading(self, i: int) -> float:
        if len(self.path) < 2:
            return 0.0
        i = max(0, min(i, len(self.path) - 2))
        (_, x0, y0), (_, x1, y1) = self.path[i], self.path[i + 1]
        return self._heading_of(x0, y0, x1, y1)

    @staticmethod
    def _heading_of(x0, y0, x1, y1) -> float:
        return math.atan2(y1 - y0, x1 - x0) if (x1, y1) != (x0, y0) else 0.0

    def footprint(self, t_ms: float) -> Shape:
        """The body's floor footprint in the cell frame (the truth the expectations are computed from)."""
        p = self.pose(t_ms)
        return footprint_of(self.kind, self.size, p.x, p.y, p.heading)

    def velocity(self, t_ms: float) -> tuple[float, float]:
        p = self.pose(t_ms)
        return (p.speed * math.cos(p.heading), p.speed * math.sin(p.heading))


def footprint_of(kind: str, size, x: float, y: float, heading: float) -> Shape:
    length, width, _ = size
    if kind in ("person",):
        return Shape.circle(x, y, width / 2)
    c, s = math.cos(heading), math.sin(heading)
    hl, hw = length / 2, width / 2
    return Shape.hull([(x + a * hl * c - b * hw * s, y + a * hl * s + b * hw * c)
                       for a, b in ((1, 1), (1, -1), (-1, -1), (-1, 1))])


@dataclass
class Agv:
    """The mobile machine of seed 000 §2.4: drives along ``route`` at the speed the arbiter permits.

    ``command(fraction, dt)`` applies the arbiter's speed fraction of ``max_speed``; the AGV accelerates and brakes
    with ``decel`` (a real drive does not change speed instantly), and stops at the end of its route.
    """

    body: Body
    route: tuple[tuple[float, float], ...]
    max_speed: float
    decel: float
    accel: float = 0.5
    s: float = 0.0                     # distance travelled along the route
    speed: float = 0.0
    _length: float = field(init=False, default=0.0)

    def __post_init__(self) -> None:
        self._length = sum(math.hypot(b[0] - a[0], b[1] - a[1]) for a, b in zip(self.route, self.route[1:]))

    def position(self) -> Pose:
        s, pts = self.s, self.route
        for a, b in zip(pts, pts[1:]):
            seg = math.hypot(b[0] - a[0], b[1] - a[1])
            heading = math.atan2(b[1] - a[1], b[0] - a[0])
            if s <= seg or b == pts[-1]:
                f = min(s / seg, 1.0) if seg > 0 else 0.0
                return Pose(a[0] + f * (b[0] - a[0]), a[1] + f * (b[1] - a[1]), heading, self.speed)
            s -= seg
        return Pose(pts[-1][0], pts[-1][1], 0.0, self.speed)

    def command(self, fraction: float, dt_s: float) -> None:
        target = max(0.0, min(fraction, 1.0)) * self.max_speed
        if self.s >= self._length:
            target = 0.0
        if self.speed > target:
            self.speed = max(target, self.speed - self.decel * dt_s)
        else:
            self.speed = min(target, self.speed + self.accel * dt_s)
        self.s = min(self._length, self.s + self.speed * dt_s)

    def footprint(self) -> Shape:
        p = self.position()
        return footprint_of("agv", self.body.size, p.x, p.y, p.heading)


@dataclass
class World:
    bodies: tuple[Body, ...]
    agv: Agv | None = None

    def body(self, name: str) -> Body:
        for b in self.bodies:
            if b.name == name:
                return b
        raise KeyError(name)

    def present(self, t_ms: float) -> list[Body]:
        return [b for b in self.bodies if b.present(t_ms) and b.kind != "agv"]

    def footprint(self, name: str, t_ms: float) -> Shape | None:
        if self.agv is not None and name == self.agv.body.name:
            return self.agv.footprint()
        b = self.body(name)
        return b.footprint(t_ms) if b.present(t_ms) else None


def make_body(raw: dict, path_key: str, floor) -> Body:
    """Build and check one body from its scenario table (every error names its key and rule)."""
    name = raw.get("name")
    if not isinstance(name, str) or not name:
        raise WorldError(f"{path_key}.name", "is required (a non-empty string)")
    kind = raw.get("kind")
    if kind not in DEFAULT_SIZE:
        raise WorldError(f"{path_key}.kind", f"must be one of {sorted(DEFAULT_SIZE)}")
    size = tuple(float(v) for v in raw.get("size", DEFAULT_SIZE[kind]))
    if len(size) != 3 or min(size) <= 0:
        raise WorldError(f"{path_key}.size", "must be [length, width, height] > 0")
    path = raw.get("path")
    if kind == "agv":
        path = [[0, *raw["route"][0]]] if "route" in raw else path
    if not isinstance(path, list) or not path:
        raise WorldError(f"{path_key}.path", "must list waypoints [t_ms, x, y]")
    pts = []
    for i, wp in enumerate(path):
        if not (isinstance(wp, list) and len(wp) == 3 and all(isinstance(v, (int, float)) for v in wp)):
            raise WorldError(f"{path_key}.path[{i}]", "must be [t_ms, x, y]")
        pts.append((int(wp[0]), float(wp[1]), float(wp[2])))
    for i, ((t0, x0, y0), (t1, x1, y1)) in enumerate(zip(pts, pts[1:])):
        if t1 <= t0:
            raise WorldError(f"{path_key}.path[{i + 1}]", "waypoint times must increase")
        v = math.hypot(x1 - x0, y1 - y0) / ((t1 - t0) / 1000)
        limit = float(raw.get("max_speed_mps", MAX_SPEED_MPS[kind]))
        if limit > MAX_SPEED_MPS[kind]:
            raise WorldError(f"{path_key}.max_speed_mps", f"must be <= {MAX_SPEED_MPS[kind]} m/s for a {kind}")
        if v > limit + SPEED_SLACK:
            raise WorldError(f"{path_key}.path[{i + 1}]", f"speed {v:.2f} m/s exceeds {limit} m/s for a {kind}")
    for i, (_, x, y) in enumerate(pts):
        if not (floor[0] - 3 <= x <= floor[2] + 3 and floor[1] - 3 <= y <= floor[3] + 3):
            raise WorldError(f"{path_key}.path[{i}]", "waypoint far outside the cell floor")
    tag = raw.get("tag", "")
    if not isinstance(tag, str):
        raise WorldError(f"{path_key}.tag", "must be a string")
    return Body(name, kind, tuple(pts), tag, raw.get("appear_ms"), raw.get("leave_ms"), size)
