"""The real person detector on RGB renders (seed 001 §3.3, Algorithm 2): ``perception_adapters.person_evidence``.

The RGB frame is rendered for the same camera as the depth frame (a ZED delivers both, registered): every person
the depth renderer shows is drawn as a silhouette (``workcell.sim.rgb_people``) into the image box its pixels
occupy in the depth frame, trolleys and other bodies as filled rectangles on the same noisy background. The
adapter (OpenCV's default HOG people detector, ``mode`` "gated" or "full") then looks at that image with the depth
snapshot of the same instant; its boxes give the depth blobs their human evidence, and its own claim (role
``person_detector``) states where it would have detected a person.

Hit rate is counted per *person view*: a person whose floor cell lies in the adapter's static coverage and who is
visible in the frame counts as detected when a HOG box overlaps the person's true image box. A box that overlaps
no person's true box is a false alarm. Nothing here edits what the adapter reports.
"""
from __future__ import annotations

import cv2
import numpy as np

from workcell.sim import rgb_people


def _box(object_index: np.ndarray, k: int):
    ys, xs = np.nonzero(object_index == k)
    if xs.size == 0:
        return None
    return (int(xs.min()), int(ys.min()), int(xs.max() - xs.min() + 1), int(ys.max() - ys.min() + 1))


def _overlap(a, b) -> bool:
    return a[0] < b[0] + b[2] and b[0] < a[0] + a[2] and a[1] < b[1] + b[3] and b[1] < a[1] + a[3]


class HogOnRenders:
    def __init__(self, source: str, cfg, depth, mode: str = "gated", min_person_px: float = 110.0,
                 seed: int = 0):
        from perception_adapters.diagnostics import DiagnosedPersonDetector, FrozenStream
        from perception_adapters.person_evidence import PersonDetectorAdapter
        self.source, self.cfg, self.depth = source, cfg, depth
        detector = PersonDetectorAdapter(source, cfg.grid, depth.intrinsics, depth.pose, mode=mode,
                                         min_person_px=min_person_px)
        # frozen and blinded images leave the detector's coverage (H3), docs/RELIABILITY.md
        self.adapter = DiagnosedPersonDetector(detector, frozen=FrozenStream(window=3, min_noise=0.25))
        self._frozen_image = None
        self.rng = np.random.default_rng(seed)
        self.adapter_name = f"opencv-hog-{mode} (person_evidence), min_person_px={min_person_px:g}"
        self.stats = {"frames": 0, "persons_visible": 0, "persons_detected": 0, "false_alarms": 0,
                      "person_free_frames": 0, "person_free_false_alarms": 0}

    def render(self, frame, names, bodies):
        """The RGB frame for this depth frame: people as silhouettes, other bodies as rectangles."""
        w, h = self.depth.intrinsics.width, self.depth.intrinsics.height
        image = rgb_people.noisy_background(w, h, self.rng)
        kinds = {b.name: b.kind for b in bodies}
        people = []
        for k, name in enumerate(names):
            box = _box(frame.object_index, k)
            if box is None:
                continue
            if kinds.get(name) == "person":
                people.append((name, box))
            else:
                x, y, bw, bh = box
                shade = int(self.rng.uniform(20, 235))
                cv2.rectangle(image, (x, y), (x + bw - 1, y + bh - 1), (shade,) * 3, -1)
        for _, box in people:
            rgb_people.draw_person(image, rgb_people.PersonSprite(box[0] + box[2] / 2, box[1] + box[3],
                                                                  box[3]), self.rng)
        # sensor noise over everything drawn: a real image sensor never delivers a noise-free region
        noisy = image.astype(np.int16) + np.rint(self.rng.normal(0, 1.5, image.shape[:2])).astype(np.int16)[..., None]
        image = np.clip(noisy, 0, 255).astype(np.uint8)
        return self._faulty(image), people

    def _faulty(self, image):
        """The RGB side of the depth camera's sensor fault (a ZED delivers both images, registered)."""
        fault = getattr(self.depth, "fault", None)
        if fault != "freeze":
            self._frozen_image = None
        if fault == "freeze":
            if self._frozen_image is None:
                self._frozen_image = image
            return self._frozen_image
        if fault == "cover":                  # a covered lens: black, with the sensor's dark noise
            return self.rng.integers(0, 3, image.shape, dtype=np.uint8)
        return image

    def detect(self, frame, names, bodies, t_ms: int, depth_snapshot):
        """-> the adapter's snapshot (boxes for the depth claim, its own claim)."""
        image, people = self.render(frame, names, bodies)
        snap = self.adapter.process(image, int(t_ms) * 1_000_000, depth_snapshot)
        self.stats["frames"] += 1
        boxes = [tuple(int(v) for v in b) for b in snap.boxes]
        positions = {b.name: b.pose(t_ms) for b in bodies if b.kind == "person"}
        for name, truth in people:
            p = positions[name]
            cell = self.cfg.grid.cell_index(p.x, p.y)
            if cell is None or not (self.adapter.static_coverage >> cell) & 1:
                continue
            self.stats["persons_visible"] += 1
            if any(_overlap(truth, b) for b in boxes):
                self.stats["persons_detected"] += 1
        alarms = sum(1 for b in boxes if not any(_overlap(truth, b) for _, truth in people))
        self.stats["false_alarms"] += alarms
        if not people:
            self.stats["person_free_frames"] += 1
            self.stats["person_free_false_alarms"] += alarms
        return snap
