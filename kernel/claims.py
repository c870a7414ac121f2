"""Validated claims: what the kernel keeps once ``kernel.validate`` has accepted a wire dict (DESIGN §3 "Claims").

Every instance here has passed every check; nothing else constructs them from untrusted input.
"""
from __future__ import annotations

import math
from dataclasses import dataclass

from models.geometry import Shape


@dataclass(frozen=True)
class DetectedObject:
    ident: str
    body: Shape                       # convex hull of the footprint plus its radius, cell frame (m)
    velocity: tuple[float, float]
    cls: str                          # human | vehicle | machine | unknown
    human_evidence: bool
    cells: int                        # grid cells attributed to it (footprint and shadow), 0 when not given
    visible: Shape | None = None      # the part of the footprint the sensor saw directly (H4), None when not given


@dataclass(frozen=True)
class ObjectSnapshot:
    coverage: int
    objects: tuple[DetectedObject, ...]


@dataclass(frozen=True)
class TagReading:
    tag: str
    x: float
    y: float
    dispersion: float


@dataclass(frozen=True)
class TagSnapshot:
    tags: tuple[TagReading, ...]


@dataclass(frozen=True)
class PeopleCount:
    count: int
    rezero: bool


@dataclass(frozen=True)
class MachineReport:
    x: float
    y: float
    heading_rad: float                # the body's orientation, counter-clockwise from +x
    velocity: tuple[float, float]     # cell frame (m/s): a holonomic machine may move away from its heading
    yaw_rate_rps: float               # counter-clockwise positive

    @property
    def speed_mps(self) -> float:
        return math.hypot(*self.velocity)


@dataclass(frozen=True)
class Claim:
    source: str
    kind: str
    epoch: int
    seq: int
    t_ns: int          # the sampling time as claimed
    t_eff: int         # min(t_ns, now at submit): a claim never counts as fresher than its arrival
    body: ObjectSnapshot | TagSnapshot | PeopleCount | MachineReport
    processing_ns: int | None = None
