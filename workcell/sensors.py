"""Simulated sensors glued to the perception adapters: each renders a real sensor input from the world and hands it
to its (untrusted) adapter, which produces the claim. Nothing here decides anything; nothing here writes a claim
from the world's truth, except where a sensor *is* a report of a state (the gate's count, the AGV controller's own
position), exactly as the real devices report it.

- ``DepthSensor``: seed 001's ZED point cloud (``workcell.sim.depth_camera``) -> ``perception_adapters.depth_change``.
- ``PersonDetector``: person evidence for the same camera. ``mode = "hog"`` runs the real adapter on RGB renders
  (``workcell.hog_glue``); ``mode = "model"`` is a *stated* detector model: each person whose feet
  lie in the detector's coverage is detected per frame with probability ``recall``, and each frame carries a false
  alarm with probability ``false_alarm``; the box is the person's rendered pixels. The model is reported as such in
  every claim's ``meta.adapter`` and in the run summary.
- ``RtlsSensor``: UWB tag readings with seed 001 Table 3's dispersion, update rate and loss, converted from the RTLS
  frame to the cell frame.
- ``GateSensor``: the entry/exit gate's people count (seed 000 §3.4), HMAC-sealed.
- ``MachineSensor``: the AGV controller's own position and speed (blockade profile).
- ``StereoSensor``: seed 000 §3's ceiling stereo head (``workcell.sim.stereo_scene`` -> ``perception_adapters.stereo``).
"""
from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass

import numpy as np

from kernel import wire
from models.grid import Grid, format_mask

# Seed 001 Table 3: (bitrate kbit/s, preamble symbols, point) -> (dispersion m, update rate Hz, lost %)
TABLE3 = {
    ("110", "2048", "A"): (0.17, 3.07, 21.0), ("110", "2048", "B"): (0.25, 3.00, 21.0),
    ("110", "2048", "C"): (0.38, 2.97, 21.0),
    ("850", "512", "A"): (0.14, 43.47, 0.0), ("850", "512", "B"): (0.18, 38.46, 0.6),
    ("850", "512", "C"): (0.20, 35.71, 0.3),
    ("6810", "64", "A"): (0.15, 45.45, 0.6), ("6810", "64", "B"): (0.20, 47.61, 0.4),
    ("6810", "64", "C"): (0.21, 58.82, 0.0),
}


def _seal(cfg, claim: dict) -> dict:
    src = cfg.source(claim["source"])
    return wire.seal(claim, src.integrity, src.key)


# --- the seed 001 depth camera -------------------------------------------------------------------------------------
def _scene_of(bodies, t_ms: float, sim):
    """World bodies -> renderer primitives (persons as cylinders, everything else as boxes)."""
    scene, names = [], []
    for b in bodies:
        p = b.pose(t_ms)
        length, width, height = b.size
        if b.kind == "person":
            scene.append(sim.Cylinder(p.x, p.y, width / 2, height, label=b.name))
        else:
            scene.append(sim.Box(p.x, p.y, length, width, height, p.heading, label=b.name))
        names.append(b.name)
    return scene, names


@dataclass
class Mount:
    x: float
    y: float
    height: float
    yaw_deg: float
    pitch_deg: float


class DepthSensor:
    """One ZED-like depth camera and its depth-change adapter (seed 001 §3.2)."""

    def __init__(self, source: str, cfg, mount: Mount, resolution, room, seed: int, noise: dict | None = None):
        from perception_adapters.camera_pose import CameraPose, Intrinsics
        from perception_adapters.depth_change import DepthChangeAdapter
        from workcell.sim import depth_camera as sim
        self.sim, self.source, self.cfg = sim, source, cfg
        self.intrinsics = Intrinsics.from_fov(int(resolution[0]), int(resolution[1]))
        self.pose = CameraPose.looking((mount.x, mount.y, mount.height), math.radians(mount.yaw_deg),
                                       math.radians(mount.pitch_deg))
        self.noise = sim.DepthNoise(**(noise or {}))
        self.camera = sim.DepthCamera(self.intrinsics, self.pose, self.noise)
        rays = np.ascontiguousarray(self.camera._rays_cell())     # fixed for a fixed camera: compute once
        self.camera._rays_cell = lambda: rays
        self.room = room
        self.rng = np.random.default_rng(seed)
        mx, my = cfg.machine_position
        from perception_adapters.diagnostics import DiagnosedDepth, FrozenStream
        adapter = DepthChangeAdapter(source, cfg.grid, self.intrinsics, self.pose, robot_centre=(mx, my, 0.0))
        reference = [self.camera.render(room, [], rng=self.rng).xyz for _ in range(3)]
        adapter.record_reference(reference)
        # the sensor-fault stages (frozen, moved, blinded) every depth claim goes through (FMEA, docs/RELIABILITY.md)
        self.adapter = DiagnosedDepth(adapter, frozen=FrozenStream(window=3))
        self.mount = mount
        self.fault = None                 # "freeze" | "cover" | ("bump", yaw_deg, pitch_deg), set by the pipeline
        self._frozen_frame = None
        self._bumped_camera = None
        self.last_frame = None
        self.last_names: list[str] = []

    def render(self, bodies, t_ms: float):
        scene, names = _scene_of(bodies, t_ms, self.sim)
        frame = self._faulty_camera().render(self.room, scene, rng=self.rng)
        frame = self._faulty_frame(frame)
        self.last_frame, self.last_names = frame, names
        return frame, names

    # --- sensor faults the black channel cannot see (scenario [[faults]]: freeze, cover, bump) ------------------
    def _faulty_camera(self):
        if not (isinstance(self.fault, tuple) and self.fault[0] == "bump"):
            self._bumped_camera = None
            return self.camera
        if self._bumped_camera is None:
            from perception_adapters.camera_pose import CameraPose
            m = self.mount
            pose = CameraPose.looking((m.x, m.y, m.height), math.radians(m.yaw_deg + self.fault[1]),
                                      math.radians(m.pitch_deg + self.fault[2]))
            self._bumped_camera = self.sim.DepthCamera(self.intrinsics, pose, self.noise)
        return self._bumped_camera

    def _faulty_frame(self, frame):
        if self.fault != "freeze":
            self._frozen_frame = None
        if self.fault == "freeze":            # a stuck pipeline re-sends its last frame with fresh times
            if self._frozen_frame is None:
                self._frozen_frame = frame
            return self._frozen_frame
        if self.fault == "cover":             # the lens covered: nothing measured
            xyz = np.full_like(frame.xyz, np.nan)
            return dataclasses.replace(frame, xyz=xyz)
        return frame

    def findings(self) -> list:
        from perception_adapters.diagnostics import unhealthy
        return unhealthy(self.adapter.findings)

    def claim(self, frame, t_ns: int, human_boxes=()) -> dict:
        snap = self.adapter.process(frame.xyz, t_ns, human_boxes)
        self.last_snapshot = snap
        return _seal(self.cfg, snap.claim)

    def analyse(self, frame, t_ns: int):
        """The depth snapshot alone (for a person detector that looks at it before the claim is made)."""
        snap = self.adapter.analyse(frame.xyz, t_ns)
        self.last_snapshot = snap
        return snap

    def claim_of(self, snap, human_boxes=()) -> dict:
        return _seal(self.cfg, self.adapter.claim(snap, human_boxes))


# --- person evidence -------------------------------------------------------------------------------------------------
class PersonDetector:
    """Person evidence for one depth camera: HOG on RGB renders, or a stated detector model (see module doc)."""

    def __init__(self, source: str, cfg, depth: DepthSensor, mode: str, recall: float, false_alarm: float,
                 seed: int, person_height_m: float = 1.75):
        self.source, self.cfg, self.depth, self.mode = source, cfg, depth, mode
        self.recall, self.false_alarm = recall, false_alarm
        self.rng = np.random.default_rng(seed)
        self.coverage = detector_coverage(cfg.grid, depth.intrinsics, depth.pose, person_height_m)
        self.stats = {"frames": 0, "persons_visible": 0, "persons_detected": 0, "false_alarms": 0}
        self.adapter_name = (f"detector-model recall={recall} false_alarm={false_alarm}" if mode == "model"
                             else "opencv-hog-default-people")

    def detect(self, frame, names, bodies, t_ms: float):
        """-> (image boxes for the depth adapter, floor detections [(x, y)])."""
        self.stats["frames"] += 1
        persons = {b.name: b for b in bodies if b.kind == "person"}
        boxes, floor = [], []
        for k, name in enumerate(names):
            body = persons.get(name)
            if body is None:
                continue
            p = body.pose(t_ms)
            cell = self.cfg.grid.cell_index(p.x, p.y)
            box = _pixel_box(frame.object_index, k)
            if cell is None or not (self.coverage >> cell) & 1 or box is None:
                continue
            self.stats["persons_visible"] += 1
            if self.rng.random() < self.recall:
                self.stats["persons_detected"] += 1
                boxes.append(box)
                floor.append(self._foot_point(box))
        if self.rng.random() < self.false_alarm:
            self.stats["false_alarms"] += 1
            cells = list(self.cfg.grid.cells_of(self.coverage))
            x, y = self.cfg.grid.cell_center(cells[int(self.rng.integers(len(cells)))])
            floor.append((x, y))
            boxes.append(self._box_at(x, y))
        return boxes, floor

    def _foot_point(self, box) -> tuple[float, float]:
        x, y, w, h = box
        ray = self.depth.intrinsics.rays()[min(y + h - 1, self.depth.intrinsics.height - 1), min(x + w // 2,
                                                                                                   self.depth.intrinsics.width - 1)]
        hit = self.depth.pose.floor_hits(ray[None, :])[0]
        return (float(hit[0]), float(hit[1]))

    def _box_at(self, x: float, y: float):
        pts = self.depth.intrinsics.project(self.depth.pose.to_camera(np.array([[x, y, 0.0], [x, y, 1.75]])))
        u0, u1 = sorted(pts[:, 0])
        v0, v1 = sorted(pts[:, 1])
        w = max(int(v1 - v0) // 2, 4)
        return (int(u0) - w // 2, int(v0), w, max(int(v1 - v0), 4))

    def claim(self, t_ns: int, seq: int, floor_points) -> dict:
        grid = self.cfg.grid
        objects = []
        for i, (x, y) in enumerate(floor_points):
            x = min(max(x, grid.xmin + 0.01), grid.xmax - 0.01)
            y = min(max(y, grid.ymin + 0.01), grid.ymax - 0.01)
            objects.append(wire.object_entry(f"person-{i}", [[x, y]], "human", radius=0.4, human_evidence=True))
        claim = wire.objects_claim(self.source, 0, seq, t_ns, format_mask(self.coverage), objects,
                                   meta={"adapter": self.adapter_name[:64], "frame": seq})
        return _seal(self.cfg, claim)


def _pixel_box(object_index: np.ndarray, k: int):
    ys, xs = np.nonzero(object_index == k)
    if xs.size == 0:
        return None
    return (int(xs.min()), int(ys.min()), int(xs.max() - xs.min() + 1), int(ys.max() - ys.min() + 1))


def detector_coverage(grid: Grid, intrinsics, pose, person_height_m: float, margin_px: int = 2) -> int:
    """Cells where a standing person would be wholly in the image (feet and head inside the frame): where a person
    detector can see a whole person at all. Seed 001 §4: HOG fails directly below the camera and on cut-off bodies."""
    mask = 0
    for index in range(grid.ncells):
        x, y = grid.cell_center(index)
        ok = True
        for dx, dy in ((0, 0), (-0.25, 0), (0.25, 0), (0, -0.25), (0, 0.25)):
            pts = np.array([[x + dx, y + dy, 0.0], [x + dx, y + dy, person_height_m]])
            cam = pose.to_camera(pts)
            if np.any(cam[:, 2] <= 0.2):
                ok = False
                break
            uv = intrinsics.project(cam)
            if not (np.all(uv[:, 0] >= margin_px) and np.all(uv[:, 0] < intrinsics.width - margin_px)
                    and np.all(uv[:, 1] >= margin_px) and np.all(uv[:, 1] < intrinsics.height - margin_px)):
                ok = False
                break
        if ok:
            mask |= 1 << index
    return mask


# --- RTLS, gate, machine -----------------------------------------------------------------------------------------------
class RtlsSensor:
    """UWB tags (seed 001 §3.4, Table 3): readings in the RTLS frame (origin at an anchor), with the setting's
    dispersion, update rate and loss; the adapter converts them to the cell frame."""

    def __init__(self, source: str, cfg, setting: str, point: str, rtls_origin, seed: int):
        bitrate, preamble = setting.split("/")
        try:
            self.dispersion, self.rate_hz, self.lost_pct = TABLE3[(bitrate, preamble, point)]
        except KeyError:
            raise ValueError(f"rtls setting {setting!r} point {point!r} is not in seed 001 Table 3") from None
        self.source, self.cfg = source, cfg
        self.period_ms = 1000.0 / self.rate_hz
        self.origin = tuple(rtls_origin)
        self.rng = np.random.default_rng(seed)
        from perception_adapters.diagnostics import StuckTag
        self.stuck = StuckTag(window=5)       # a tag whose readings repeat exactly is dropped (docs/RELIABILITY.md)
        self.stuck_tags: list[str] = []
        self.stuck_fault: set[str] = set()    # tags the scenario freezes (fault "tag_stuck")
        self._held: dict[str, tuple] = {}

    def readings(self, bodies, t_ms: float):
        out = []
        for b in bodies:
            if not b.tag:
                continue
            if self.rng.random() * 100 < self.lost_pct:
                continue
            p = b.pose(t_ms)
            # the RTLS frame reading, as the embedded platform delivers it...
            # Table 3's "dispersion of measured values" read as the radius the readings stay within: Gaussian
            # with sigma = dispersion / 3 per axis, truncated at the dispersion.
            ex, ey = self.rng.normal(0, self.dispersion / 3, 2)
            r = math.hypot(ex, ey)
            if r > self.dispersion:
                ex, ey = ex * self.dispersion / r, ey * self.dispersion / r
            rx = p.x - self.origin[0] + ex
            ry = p.y - self.origin[1] + ey
            # ...converted by the adapter to the cell frame (seed 001 Algorithm 1 step 2: known offsets)
            out.append((b.tag, rx + self.origin[0], ry + self.origin[1], self.dispersion))
        return out

    def claim(self, t_ns: int, seq: int, readings) -> dict:
        readings = [self._held.setdefault(r[0], r) if r[0] in self.stuck_fault else r for r in readings]
        for tag in list(self._held):
            if tag not in self.stuck_fault:
                del self._held[tag]
        readings, self.stuck_tags = self.stuck.filter(readings)
        grid = self.cfg.grid
        clipped = [(tag, min(max(x, grid.xmin), grid.xmax), min(max(y, grid.ymin), grid.ymax), d)
                   for tag, x, y, d in readings]
        return _seal(self.cfg, wire.tags_claim(self.source, 0, seq, t_ns, clipped, meta={"adapter": "rtls-table3"}))


class GateSensor:
    """The entry/exit gate: counts the people who passed it in and not yet out (seed 000 §3.4)."""

    def __init__(self, source: str, cfg):
        self.source, self.cfg = source, cfg

    def claim(self, t_ns: int, seq: int, count: int) -> dict:
        return _seal(self.cfg, wire.people_count_claim(self.source, 0, seq, t_ns, count, meta={"adapter": "gate"}))


class MachineSensor:
    def __init__(self, source: str, cfg):
        self.source, self.cfg = source, cfg

    def claim(self, t_ns: int, seq: int, pose) -> dict:
        speed = min(max(pose.speed, 0.0), self.cfg.machine.max_speed_mps)
        return _seal(self.cfg, wire.machine_state_claim(self.source, 0, seq, t_ns, pose.x, pose.y, pose.heading,
                                                        speed, meta={"adapter": "agv-controller"}))


# --- the seed 000 ceiling stereo head ----------------------------------------------------------------------------------
class StereoSensor:
    """A ceiling stereo head (seed 000 §3, §4: 'stereo camera can be hung on the ceiling') and its adapter."""

    def __init__(self, source: str, cfg, position, target, resolution, seed: int, num_disparities: int = 32):
        from perception_adapters import stereo
        from workcell.sim import stereo_scene
        self.sim, self.source, self.cfg = stereo_scene, source, cfg
        self.rig = stereo_scene.ceiling_rig(tuple(position), tuple(target), int(resolution[0]), int(resolution[1]))
        camera = stereo.StereoCamera(self.rig.focal_px, self.rig.baseline_m, self.rig.width, self.rig.height,
                                     self.rig.pose)
        self.monitor = stereo.StereoMonitor(camera, cfg.grid, source,
                                            matcher=stereo.MatcherSettings(num_disparities=num_disparities))
        self.seed = seed
        self.frame = 0
        refs = [stereo_scene.render_pair(self.rig, [], seed=seed, noise_seed=seed + 1000 + i) for i in range(2)]
        self.monitor.capture_reference([(r.left, r.right) for r in refs])
        from perception_adapters.diagnostics import FrozenStream
        self.frozen = FrozenStream(window=3, min_noise=0.25)   # a stuck stereo head claims nothing (RELIABILITY.md)
        self.findings: tuple = ()

    def claim(self, boxes, t_ns: int, seq: int) -> dict:
        from perception_adapters.diagnostics import withdraw_from_claim
        self.frame += 1
        pair = self.sim.render_pair(self.rig, boxes, seed=self.seed, noise_seed=self.seed + 7 + self.frame)
        self.findings = (self.frozen.observe(pair.left),)
        result = self.monitor.process(pair.left, pair.right, t_ns, seq)
        return _seal(self.cfg, withdraw_from_claim(result.claim, self.findings, self.cfg.grid))

    def boxes_of(self, footprints_heights):
        out = []
        for shape, height in footprints_heights:
            x0, y0, x1, y1 = shape.bbox()
            out.append(self.sim.Box(x0, y0, x1, y1, height))
        return out
