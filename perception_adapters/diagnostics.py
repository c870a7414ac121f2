"""Sensor faults that the black channel cannot see (docs/SAFETY_MANUAL.md FMEA; docs/RELIABILITY.md part 4).

A frozen camera whose old frames are re-stamped with fresh times, a camera knocked out of its commissioned pose, a
covered or blinded lens, an RTLS tag whose position no longer moves: every claim built from them is well formed,
fresh and correctly sealed, so validation (C1, C3) accepts it. What gives them away is in the data itself, and only
an adapter has the data. Each stage below looks at one symptom and can only *withdraw* what an adapter claims
(coverage cells, a tag reading), never add anything: a stage that misfires makes the kernel stricter (V1: an
unobserved watched cell is an unknown object; H2: no reading, no exception).

Stages, each small and tested on its own (tests/perception_adapters/test_diagnostics.py):

* ``FrozenStream``: frames that show no temporal noise over a window (bit-identical repeats included). Every real
  sensor has noise; a stream without it is a stuck pipeline. Unproven until the window has been seen.
* ``StaticStructure``: the commissioned reference's static structure (floor, walls). Nothing standing in a cell can
  make a pixel measure *behind* its commissioned surface; many such pixels mean the camera moved (a move the other
  way brings the structure nearer, which the depth-change adapter already reports as objects: danger). Latched: the
  reference refresh is refused and no coverage is claimed until ``recommission`` with a new reference.
* ``InvalidFraction``: a depth frame whose share of unmeasured pixels, among those the reference measured, is
  above a bound (a lens covered or blinded): no coverage at all. Per cell, the depth-change adapter already claims
  only cells whose pixels it resolved (docs/perception-seed001.md "Coverage").
* ``BlindedImage``: RGB regions too dark, too bright or without texture for a detector to see a person: the cells
  whose person-sized image box is mostly such regions leave the person detector's coverage (H3 then withholds any
  exception that relied on it).
* ``StuckTag``: an RTLS tag whose readings repeat exactly over a window: dropped until it moves again (UWB readings
  always scatter, seed 001 Table 3).

``DiagnosedDepth`` and ``DiagnosedPersonDetector`` wrap the seed 001 adapters with these stages,
``withdraw_from_claim`` applies them to a finished claim (the stereo head); every adapter the
workcell runs goes through them, and their ``findings`` say which stage withdrew what and why (the simulator writes
them to the audit log as notes; a live adapter process prints them).
"""
from __future__ import annotations

from collections import deque
from dataclasses import dataclass

import cv2
import numpy as np

from models.grid import format_mask

__all__ = ["Finding", "FrozenStream", "StaticStructure", "InvalidFraction", "BlindedImage", "StuckTag",
           "DiagnosedDepth", "DiagnosedPersonDetector", "person_boxes", "unhealthy", "withdraw_from_claim"]


@dataclass(frozen=True)
class Finding:
    """One stage's verdict on one frame. ``lost_cells`` is a grid bitmask; ``all_lost`` withdraws every cell."""

    stage: str
    healthy: bool
    why: str = ""
    all_lost: bool = False
    lost_cells: int = 0

    def to_json(self) -> dict:
        return {"stage": self.stage, "why": self.why, "all": self.all_lost,
                "cells": format_mask(self.lost_cells) if self.lost_cells else ""}


def _healthy(stage: str) -> Finding:
    return Finding(stage, True)


def _withdraw_all(stage: str, why: str) -> Finding:
    return Finding(stage, False, why, all_lost=True)


# --- frozen streams --------------------------------------------------------------------------------------------
class FrozenStream:
    """No temporal noise over ``window`` frames: the mean absolute change between successive frames, over the
    pixels finite in both, stays below ``min_noise`` for ``window - 1`` successive pairs.

    ``min_noise`` is in the frame's unit: metres for depth (default 0.1 mm; the ZED-like noise of the simulator is
    sigma = 0.002 z^2, 2 mm at 1 m), grey levels for 8-bit images (default 0.25). Until ``window`` frames have been
    seen the stream is unproven, and unproven is not healthy.
    """

    SUBSAMPLE_ABOVE_PX = 100_000

    def __init__(self, window: int = 5, min_noise: float = 1e-4, name: str = "frozen") -> None:
        if not isinstance(window, int) or isinstance(window, bool) or window < 2:
            raise ValueError("window must be an integer >= 2 frames")
        if not min_noise > 0:
            raise ValueError("min_noise must be > 0 (0 would never see a frozen stream)")
        self.window, self.min_noise, self.name = window, float(min_noise), name
        self._previous: np.ndarray | None = None
        self._changes: deque = deque(maxlen=window - 1)

    def observe(self, frame: np.ndarray) -> Finding:
        current = np.asarray(frame)
        if current.size > self.SUBSAMPLE_ABOVE_PX:   # every second row and column: the mean is as telling
            current = current[::2, ::2]
        current = current.astype(np.float32)        # always a copy: the caller may reuse its buffer
        if self._previous is not None and self._previous.shape == current.shape:
            self._changes.append(self._mean_change(self._previous, current))
        elif self._previous is not None:
            self._changes.clear()                  # a new frame size starts a new stream
        self._previous = current
        if len(self._changes) < self.window - 1:
            return _withdraw_all(self.name, f"unproven: {len(self._changes) + 1} of {self.window} frames seen")
        noisiest = max(self._changes)
        if noisiest < self.min_noise:
            return _withdraw_all(self.name, f"frozen: no temporal noise over {self.window} frames "
                                            f"(largest mean change {noisiest:.3g} < {self.min_noise:g})")
        return _healthy(self.name)

    @staticmethod
    def _mean_change(a: np.ndarray, b: np.ndarray) -> float:
        diff = np.abs(a - b)
        finite = np.isfinite(diff)
        if not finite.any():
            return 0.0                             # nothing measured in both: no evidence of a live sensor
        return float(diff[finite].mean())


# --- a camera moved out of its commissioned pose ---------------------------------------------------------------
class StaticStructure:
    """Pixels measuring behind the commissioned static structure (reference depth + tolerance + 3 sigma of the
    depth noise) over more than ``max_behind_fraction`` of the pixels measured now and in the reference.

    Latched once seen: a bumped camera stays unfit until someone recommissions it (records a new reference after
    checking the zones, docs/SAFETY_MANUAL.md "Commissioning").
    """

    def __init__(self, reference_z: np.ndarray, tolerance_m: float = 0.10, sigma_per_m2: float = 0.002,
                 max_behind_fraction: float = 0.02, name: str = "moved") -> None:
        if not (tolerance_m > 0 and sigma_per_m2 >= 0 and 0 < max_behind_fraction < 1):
            raise ValueError("tolerance must be > 0, sigma >= 0, 0 < max_behind_fraction < 1")
        self.tolerance_m, self.sigma_per_m2 = float(tolerance_m), float(sigma_per_m2)
        self.max_behind_fraction, self.name = float(max_behind_fraction), name
        self.latched_why = ""
        self.recommission(reference_z)

    def recommission(self, reference_z: np.ndarray) -> None:
        """A new commissioned reference (an operator's act): clears the latch."""
        z = np.asarray(reference_z, dtype=np.float64)
        self._ref = z
        with np.errstate(invalid="ignore"):
            self._limit = z + self.tolerance_m + 3.0 * self.sigma_per_m2 * z * z
            self._measured = np.isfinite(z) & (z > 0)
        self.latched_why = ""

    def observe(self, z: np.ndarray) -> Finding:
        if self.latched_why:
            return _withdraw_all(self.name, self.latched_why)
        current = np.asarray(z, dtype=np.float64)
        if current.shape != self._ref.shape:
            self.latched_why = f"camera moved: frame shape {current.shape} is not the commissioned {self._ref.shape}"
            return _withdraw_all(self.name, self.latched_why)
        with np.errstate(invalid="ignore"):
            both = self._measured & np.isfinite(current)
            behind = both & (current > self._limit)
        n_both = int(both.sum())
        if n_both == 0:
            return _healthy(self.name)             # nothing to compare: InvalidFraction judges a blind frame
        share = int(behind.sum()) / n_both
        if share > self.max_behind_fraction:
            self.latched_why = (f"camera moved: {share:.1%} of the pixels measure behind the commissioned floor and "
                                f"walls (bound {self.max_behind_fraction:.1%}); recommission to clear")
            return _withdraw_all(self.name, self.latched_why)
        return _healthy(self.name)


# --- a covered or blinded lens ------------------------------------------------------------------------------------
class InvalidFraction:
    """Depth: among the pixels the reference measured, the share unmeasured now, above ``max_invalid_fraction``."""

    def __init__(self, reference_z: np.ndarray, max_invalid_fraction: float = 0.5, name: str = "blinded") -> None:
        if not 0 < max_invalid_fraction < 1:
            raise ValueError("max_invalid_fraction must be in (0, 1)")
        z = np.asarray(reference_z, dtype=np.float64)
        with np.errstate(invalid="ignore"):
            self._measured = np.isfinite(z) & (z > 0)
        self._n = int(self._measured.sum())
        self.max_invalid_fraction, self.name = float(max_invalid_fraction), name

    def observe(self, z: np.ndarray) -> Finding:
        current = np.asarray(z, dtype=np.float64)
        if current.shape != self._measured.shape or self._n == 0:
            return _withdraw_all(self.name, "blinded: no commissioned pixels to compare with")
        with np.errstate(invalid="ignore"):
            lost = self._measured & ~(np.isfinite(current) & (current > 0))
        share = int(lost.sum()) / self._n
        if share > self.max_invalid_fraction:
            return _withdraw_all(self.name, f"blinded: {share:.0%} of the commissioned pixels unmeasured "
                                            f"(bound {self.max_invalid_fraction:.0%})")
        return _healthy(self.name)


def person_boxes(grid, intrinsics, pose, height_m: float = 1.5, radius_m: float = 0.25) -> np.ndarray:
    """Per grid cell, the image box (u0, v0, u1, v1), clipped to the image, of a person standing on its centre;
    (0, 0, 0, 0) where no part of such a person projects in front of the camera."""
    idx = np.arange(grid.ncells)
    cx = grid.xmin + (idx % grid.ncols + 0.5) * grid.res
    cy = grid.ymin + (idx // grid.ncols + 0.5) * grid.res
    us, vs, ok = [], [], np.ones(grid.ncells, bool)
    for dx, dy in ((-radius_m, 0.0), (radius_m, 0.0), (0.0, -radius_m), (0.0, radius_m)):
        for z in (0.0, height_m):
            pc = pose.to_camera(np.column_stack([cx + dx, cy + dy, np.full(grid.ncells, z)]))
            ok &= pc[:, 2] > 0
            uv = intrinsics.project(pc)
            us.append(uv[:, 0])
            vs.append(uv[:, 1])
    u, v = np.column_stack(us), np.column_stack(vs)
    with np.errstate(invalid="ignore"):
        box = np.column_stack([np.floor(u.min(1)), np.floor(v.min(1)), np.ceil(u.max(1)) + 1, np.ceil(v.max(1)) + 1])
    box = np.nan_to_num(box, nan=0.0, posinf=0.0, neginf=0.0)
    box[:, [0, 2]] = np.clip(box[:, [0, 2]], 0, intrinsics.width)
    box[:, [1, 3]] = np.clip(box[:, [1, 3]], 0, intrinsics.height)
    box[~ok] = 0
    return box.astype(np.int64)


class BlindedImage:
    """RGB: blocks of ``block`` x ``block`` pixels too dark (mean < ``dark``), too bright (mean > ``bright``) or
    without texture (standard deviation < ``min_texture``: below any real sensor's noise) are blind; a cell whose
    person box is more than ``max_blind_fraction`` blind leaves the detector's coverage. Boxes are widened to whole
    blocks, so a block only partly in a box counts wholly: more blind area, never less."""

    def __init__(self, boxes: np.ndarray, block: int = 8, dark: float = 12.0, bright: float = 243.0,
                 min_texture: float = 1.0, max_blind_fraction: float = 0.5, name: str = "blinded") -> None:
        if block < 1 or not 0 < max_blind_fraction < 1 or not dark < bright:
            raise ValueError("block >= 1, 0 < max_blind_fraction < 1, dark < bright")
        self.boxes = np.asarray(boxes, dtype=np.int64)
        self.block, self.dark, self.bright = int(block), float(dark), float(bright)
        self.min_texture, self.max_blind_fraction, self.name = float(min_texture), float(max_blind_fraction), name
        b = self.block
        u0, v0, u1, v1 = self.boxes.T
        self._block_boxes = np.column_stack([u0 // b, v0 // b, -(-u1 // b), -(-v1 // b)])
        self._has_box = (u1 > u0) & (v1 > v0)

    def blind_blocks(self, image: np.ndarray) -> np.ndarray:
        """Per block (rows x cols of blocks), True where it is blind."""
        gray = np.asarray(image)
        if gray.ndim == 3:
            gray = gray.mean(axis=2, dtype=np.float32)
        gray = gray.astype(np.float32, copy=False)
        h, w = gray.shape
        b = self.block
        hb, wb = -(-h // b), -(-w // b)
        if (hb * b, wb * b) != (h, w):
            gray = np.pad(gray, ((0, hb * b - h), (0, wb * b - w)), mode="edge")
        # block means by area averaging (an exact b x b mean, the image being padded to whole blocks)
        mean = cv2.resize(gray, (wb, hb), interpolation=cv2.INTER_AREA)
        mean_sq = cv2.resize(gray * gray, (wb, hb), interpolation=cv2.INTER_AREA)
        std = np.sqrt(np.maximum(mean_sq - mean * mean, 0.0))
        return (mean < self.dark) | (mean > self.bright) | (std < self.min_texture)

    def observe(self, image: np.ndarray) -> Finding:
        blind = self.blind_blocks(image)
        integral = np.pad(blind.astype(np.int64).cumsum(0).cumsum(1), ((1, 0), (1, 0)))
        hb, wb = blind.shape
        c0, r0, c1, r1 = self._block_boxes.T
        c1, r1 = np.minimum(c1, wb), np.minimum(r1, hb)
        area = np.maximum(c1 - c0, 0) * np.maximum(r1 - r0, 0)
        count = integral[r1, c1] - integral[r0, c1] - integral[r1, c0] + integral[r0, c0]
        lost = self._has_box & (area > 0) & (count > self.max_blind_fraction * area)
        if not lost.any():
            return _healthy(self.name)
        mask = int.from_bytes(np.packbits(lost.astype(np.uint8), bitorder="little").tobytes(), "little")
        return Finding(self.name, False, f"blinded: {float(blind.mean()):.0%} of the image too dark, too bright or "
                                         f"without texture; {int(lost.sum())} cells withdrawn", lost_cells=mask)


# --- a stuck RTLS tag ---------------------------------------------------------------------------------------------
class StuckTag:
    """A tag whose last ``window`` readings lie within ``min_motion_m`` of each other: stuck (a frozen RTLS
    server, a repeated last-known position). Dropped until a reading moves."""

    def __init__(self, window: int = 5, min_motion_m: float = 1e-4) -> None:
        if window < 2 or not min_motion_m > 0:
            raise ValueError("window >= 2 readings, min_motion_m > 0")
        self.window, self.min_motion_m = int(window), float(min_motion_m)
        self._history: dict[str, deque] = {}

    def observe(self, tag: str, x: float, y: float) -> bool:
        """Record a reading; True if the tag is stuck (its reading must not be reported)."""
        history = self._history.setdefault(tag, deque(maxlen=self.window))
        history.append((float(x), float(y)))
        if len(history) < self.window:
            return False
        xs, ys = [p[0] for p in history], [p[1] for p in history]
        return max(xs) - min(xs) < self.min_motion_m and max(ys) - min(ys) < self.min_motion_m

    def filter(self, readings):
        """Readings (tag, x, y, ...) without the stuck ones; and the stuck tags' ids."""
        kept, stuck = [], []
        for reading in readings:
            (stuck if self.observe(reading[0], reading[1], reading[2]) else kept).append(reading)
        return kept, sorted({r[0] for r in stuck})


# --- the wrapped adapters ---------------------------------------------------------------------------------------
def _apply(coverage: int, findings) -> int:
    for f in findings:
        if f.all_lost:
            return 0
        coverage &= ~f.lost_cells
    return coverage


def unhealthy(findings) -> list[Finding]:
    return [f for f in findings if not f.healthy]


def withdraw_from_claim(claim: dict, findings, grid) -> dict:
    """An ``objects`` claim with the coverage the findings withdraw removed (and, when all of it goes, its objects
    too: see ``DiagnosedDepth``). For adapters whose claim is built in one step (stereo, omni)."""
    bad = unhealthy(findings)
    if not bad:
        return claim
    body = claim["body"]
    body["coverage"] = format_mask(_apply(grid.parse_mask(body["coverage"]), bad))
    if any(f.all_lost for f in bad):
        body["objects"] = []
    return claim


class DiagnosedDepth:
    """The depth-change adapter (seed 001 §3.2) behind FrozenStream, StaticStructure and InvalidFraction.

    The stages run before the adapter analyses the frame, so a moved camera also blocks the reference refresh of
    that very frame (``refresh_blocked``); a frame that loses all coverage reports no objects either (its
    positions are not to be trusted, and the kernel takes every watched cell as unknown, V1).
    """

    def __init__(self, adapter, frozen: FrozenStream | None = None, structure: StaticStructure | None = None,
                 blinded: InvalidFraction | None = None) -> None:
        if adapter.reference is None:
            raise ValueError("record the commissioned reference before wrapping the adapter")
        ref_z = adapter.reference[..., 2]
        self.adapter = adapter
        self.stages = (frozen or FrozenStream(), structure or StaticStructure(ref_z), blinded or InvalidFraction(ref_z))
        self.findings: tuple[Finding, ...] = ()

    def __getattr__(self, name):
        return getattr(self.adapter, name)

    def recommission(self, frames) -> None:
        """Record a new commissioned reference (an operator's act) and clear the moved latch."""
        self.adapter.record_reference(frames)
        self.stages[1].recommission(self.adapter.reference[..., 2])

    def analyse(self, xyz: np.ndarray, t_ns: int):
        self.findings = tuple(stage.observe(xyz[..., 2]) for stage in self.stages)
        self.adapter.refresh_blocked = not all(f.healthy for f in self.findings)
        snap = self.adapter.analyse(xyz, t_ns)
        snap.coverage = _apply(snap.coverage, self.findings)
        if any(f.all_lost for f in self.findings):
            # A frozen, moved or blinded camera's blobs are not where it says (a moved camera's may even lie off
            # the floor, and one invalid entry would void the claim): none is reported. With no coverage every
            # watched cell is an unknown object (V1), so dropping them cannot relax a decision.
            snap.blobs = []
        return snap

    def claim(self, snap, human_boxes=()) -> dict:
        return self.adapter.claim(snap, human_boxes)

    def process(self, xyz: np.ndarray, t_ns: int, human_boxes=()):
        snap = self.analyse(xyz, t_ns)
        self.claim(snap, human_boxes)
        return snap


class DiagnosedPersonDetector:
    """The HOG person detector (seed 001 §3.3) behind FrozenStream and BlindedImage: its coverage (the cells where it
    would have seen a person, H3) loses what a frozen or blinded image cannot show."""

    def __init__(self, adapter, frozen: FrozenStream | None = None, blinded: BlindedImage | None = None) -> None:
        self.adapter = adapter
        self.stages = (frozen or FrozenStream(min_noise=0.25),
                       blinded or BlindedImage(person_boxes(adapter.grid, adapter.intrinsics, adapter.pose)))
        self.findings: tuple[Finding, ...] = ()

    def __getattr__(self, name):
        return getattr(self.adapter, name)

    def process(self, image: np.ndarray, t_ns: int, depth=None):
        self.findings = tuple(stage.observe(image) for stage in self.stages)
        snap = self.adapter.process(image, t_ns, depth)
        snap.coverage = _apply(snap.coverage, self.findings)
        snap.claim["body"]["coverage"] = format_mask(snap.coverage)
        return snap
