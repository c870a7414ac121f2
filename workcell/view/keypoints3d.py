"""Seed 002's 3D keypoints for the live view's 3D panel, from a bundled scenario (display only).

No bundled cell configures a keypoint source, so for ``safeconfirm view --scenario`` the view adds one stereo head
of its own: every person of the scenario's world is rendered as the 17-point skeleton a pose model would output
(``workcell.sim.keypoint_tracks``: left and right image keypoints with pixel jitter, a registered depth map with
correlated noise), and the keypoint fusion adapter (``perception_adapters.keypoint_fusion``, seed 002 §5: hybrid
triangulation / depth-map depth, Z-score, median and exponential filters) turns each frame into 3D keypoints in
cell metres. Those are offered to the view as ``keypoints`` records beside the audit records. They never reach an
arbiter and never appear in the audit log: the decisions shown are the scenario's own.

The head stands at the floor's low-x edge, 2.2 m up, looking at the middle of the people's paths; the skeleton
faces it (``render_track`` turns the person towards -x). A person outside its field of view has no keypoints.
"""
from __future__ import annotations

import math

SOURCE = "kp3d"             # the keypoints' source name on the page (no configured source carries it)
PERIOD_MS = 100             # the stereo head's frame period
HEAD_HEIGHT_M = 2.2
TARGET_HEIGHT_M = 0.8


def head_for(cfg, bodies):
    """A stereo head at the floor's low-x edge looking at the centre of the people's paths."""
    from perception_adapters.geometry.stereo_geometry import StereoPose
    from workcell.sim.keypoint_tracks import StereoHead
    xs = [x for b in bodies for _, x, _ in b.path]
    ys = [y for b in bodies for _, _, y in b.path]
    cx, cy = (min(xs) + max(xs)) / 2, (min(ys) + max(ys)) / 2
    # half the simulator's default 640 x 400 head (same field of view): a quarter of the rendering work
    return StereoHead(focal_px=225.0, cx=159.5, cy=99.5, width=320, height=200,
                      pose=StereoPose.looking_at((cfg.grid.xmin, cy, HEAD_HEIGHT_M), (cx, cy, TARGET_HEIGHT_M)))


def scenario_keypoints(scen, period_ms: int = PERIOD_MS) -> list[dict]:
    """``keypoints`` records (``now`` in ns of scenario time) for every person of the scenario's world."""
    import numpy as np
    from perception_adapters.keypoint_fusion import KeypointFusionAdapter, PersonKeypoints, StereoRig
    from workcell.sim.keypoint_tracks import render_track
    people = [b for b in scen.world.bodies if b.kind == "person"]
    if not people:
        return []
    head = head_for(scen.config, people)
    rig = StereoRig(head.focal_px, head.cx, head.cy, head.baseline_m, head.width, head.height, head.pose)
    by_time: dict[int, list] = {}
    for n, body in enumerate(people):
        start = body.appear_ms if body.appear_ms is not None else 0
        end = body.leave_ms if body.leave_ms is not None else scen.duration_ms
        frames = max(0, math.ceil((end - start) / period_ms))
        start_ms = start

        def path(t_s: float, body=body, start_ms=start_ms):
            pose = body.pose(start_ms + t_s * 1000)
            return pose.x, pose.y
        adapter = KeypointFusionAdapter(SOURCE, scen.config.grid, rig)
        for k, frame in enumerate(render_track(path, frames, fps=1000 / period_ms, head=head, seed=scen.seed + n)):
            now_ms = start + k * period_ms
            person = PersonKeypoints(body.name, frame.left, frame.right)
            adapter.snapshot([person], frame.depth, now_ms * 1_000_000)
            points = [adapter._cell_point((float(frame.left[i][0]), float(frame.left[i][1])), filtered)
                      for i, (_, filtered) in sorted(adapter.last_depths.get(body.name, {}).items())]
            points = [[round(float(v), 4) for v in p] for p in points if np.isfinite(p).all()]
            if points:
                by_time.setdefault(now_ms, []).append({"person": body.name, "points": points})
    return [{"type": "keypoints", "now": t * 1_000_000, "source": SOURCE, "persons": persons}
            for t, persons in sorted(by_time.items())]
