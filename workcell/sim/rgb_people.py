"""Rendered people for OpenCV's HOG people detector, and person-free frames.

There is no offline pedestrian photo set; these silhouettes (head, torso, arms, legs as filled shapes, 140-260 px
tall, on a noisy background) are what the default detector demonstrably fires on. They validate the plumbing
(boxes, overlap, evidence, depth gating) and say nothing about real photographs.

Usage::

    rng = np.random.default_rng(7)
    frame = render_people(672, 376, [PersonSprite(200, 330, 180)], rng)   # frame.image, frame.boxes
    empty = person_free_frame(672, 376, rng)                              # rectangles only, boxes == []
"""
from __future__ import annotations

from dataclasses import dataclass, field

import cv2
import numpy as np


@dataclass(frozen=True)
class PersonSprite:
    """A person to draw: horizontal centre and foot row in pixels, height in pixels."""

    x: float
    feet_y: float
    height_px: float
    shade: int | None = None     # grey level of the figure; None: drawn at random, dark or light
    stride: float | None = None  # leg spread as a fraction of the height; None: random


@dataclass
class RgbFrame:
    image: np.ndarray                                # (H, W, 3) uint8 BGR
    boxes: list[tuple[int, int, int, int]] = field(default_factory=list)  # (x, y, w, h) of each drawn person


def noisy_background(width: int, height: int, rng: np.random.Generator) -> np.ndarray:
    """A flat grey floor/wall with a soft gradient and sensor noise."""
    base = rng.uniform(90, 170)
    ramp = np.linspace(-20, 20, height)[:, None] * rng.uniform(-1, 1)
    grey = base + ramp + rng.normal(0, 8, (height, width))
    img = np.clip(grey, 0, 255).astype(np.uint8)
    return cv2.cvtColor(img, cv2.COLOR_GRAY2BGR)


def draw_person(image: np.ndarray, sprite: PersonSprite, rng: np.random.Generator) -> tuple[int, int, int, int]:
    """Draw one upright figure; returns its bounding box (x, y, w, h)."""
    h = float(sprite.height_px)
    cx, feet = float(sprite.x), float(sprite.feet_y)
    bg = float(image[int(np.clip(feet - h / 2, 0, image.shape[0] - 1)), int(np.clip(cx, 0, image.shape[1] - 1))].mean())
    shade = sprite.shade if sprite.shade is not None else int(np.clip(bg + rng.choice([-1, 1]) * rng.uniform(60, 90), 0, 255))
    colour = (shade, shade, shade)
    stride = sprite.stride if sprite.stride is not None else rng.uniform(0.05, 0.14)
    head_r = 0.065 * h
    neck = feet - h + 2 * head_r
    hip = feet - 0.48 * h
    shoulder_w, hip_w = 0.13 * h, 0.09 * h
    limb = max(int(round(0.055 * h)), 2)
    cv2.circle(image, (int(cx), int(feet - h + head_r)), int(round(head_r)), colour, -1, cv2.LINE_AA)
    torso = np.array([[cx - shoulder_w, neck + 0.02 * h], [cx + shoulder_w, neck + 0.02 * h],
                      [cx + hip_w, hip], [cx - hip_w, hip]], np.int32)
    cv2.fillConvexPoly(image, torso, colour, cv2.LINE_AA)
    for side in (-1, 1):
        arm_out = rng.uniform(0.03, 0.08) * h
        cv2.line(image, (int(cx + side * shoulder_w), int(neck + 0.04 * h)),
                 (int(cx + side * (shoulder_w + arm_out)), int(hip + 0.02 * h)), colour, limb, cv2.LINE_AA)
        cv2.line(image, (int(cx + side * hip_w * 0.6), int(hip)), (int(cx + side * stride * h), int(feet)),
                 colour, int(limb * 1.3), cv2.LINE_AA)
    x0 = int(cx - max(shoulder_w + 0.08 * h, stride * h) - limb)
    x1 = int(cx + max(shoulder_w + 0.08 * h, stride * h) + limb)
    return (x0, int(feet - h), x1 - x0, int(h))


def render_people(width: int, height: int, sprites, rng: np.random.Generator,
                  background: np.ndarray | None = None) -> RgbFrame:
    """A frame with the given people drawn on a noisy background (or on ``background``)."""
    image = noisy_background(width, height, rng) if background is None else background.copy()
    boxes = [draw_person(image, s, rng) for s in sprites]
    return RgbFrame(image, boxes)


def random_people_frame(width: int, height: int, rng: np.random.Generator, n_people: int = 1,
                        min_height: int = 140, max_height: int = 260) -> RgbFrame:
    """``n_people`` people of random heights at random, non-overlapping places, fully inside the frame."""
    sprites, taken = [], []
    for _ in range(200):
        if len(sprites) == n_people:
            break
        h = rng.uniform(min_height, min(max_height, height - 8))
        x = rng.uniform(0.3 * h, width - 0.3 * h)
        feet = rng.uniform(h + 4, height - 4)
        if all(abs(x - ox) > 0.3 * (h + oh) for ox, oh in taken):
            sprites.append(PersonSprite(x, feet, h))
            taken.append((x, h))
    return render_people(width, height, sprites, rng)


def person_free_frame(width: int, height: int, rng: np.random.Generator, n_rects: int = 6) -> RgbFrame:
    """Rectangles (boxes, shelves, trolleys) of random sizes and shades on a noisy background; no people."""
    image = noisy_background(width, height, rng)
    for _ in range(n_rects):
        w, h = rng.uniform(30, 220), rng.uniform(30, 200)
        x, y = rng.uniform(0, width - w), rng.uniform(0, height - h)
        shade = int(rng.uniform(20, 235))
        cv2.rectangle(image, (int(x), int(y)), (int(x + w), int(y + h)), (shade,) * 3, -1)
    return RgbFrame(image, [])


def people_at_boxes(width: int, height: int, boxes, rng: np.random.Generator) -> RgbFrame:
    """People drawn into given image boxes (x, y, w, h), e.g. the boxes where a depth scene's person cylinders
    appear (``DepthCamera.image_box``), so RGB and depth frames show the same people."""
    sprites = [PersonSprite(x + w / 2, y + h, h) for x, y, w, h in boxes]
    return render_people(width, height, sprites, rng)
