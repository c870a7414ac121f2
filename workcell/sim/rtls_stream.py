"""A simulated UWB tag stream with seed 001 Table 3's dispersion, update rate and loss.

Readings are in the RTLS frame (the anchors' own coordinates), as the embedded platform receives them. Each tag
follows a trajectory ``f(t_s) -> (x, y)``; every update period (1 / rate, with +-10 % jitter) a reading is produced,
lost with the table's probability, and otherwise displaced by Gaussian noise. Table 3 gives a "dispersion of
measured values" without defining it; we read it as the radius holding ~86 % of the readings, i.e. a per-axis
standard deviation of dispersion / 2 (the 2-sigma radius of a 2-D Gaussian holds 1 - e^-2 = 86 %).

Deterministic: the same seed gives the same readings.
"""
from __future__ import annotations

from dataclasses import dataclass
from typing import Callable, Mapping

import numpy as np

# Seed 001 Table 3: (bitrate kbit/s, preamble symbols) -> position -> (dispersion m, update rate Hz, lost %).
TABLE3: dict[tuple[int, int], dict[str, tuple[float, float, float]]] = {
    (110, 2048): {"A": (0.17, 3.07, 21.0), "B": (0.25, 3.00, 21.0), "C": (0.38, 2.97, 21.0)},
    (850, 512): {"A": (0.14, 43.47, 0.0), "B": (0.18, 38.46, 0.6), "C": (0.20, 35.71, 0.3)},
    (6810, 64): {"A": (0.15, 45.45, 0.6), "B": (0.20, 47.61, 0.4), "C": (0.21, 58.82, 0.0)},
}
# Seed 001 §4 uses "850 kbit/s for the bitrate and 64 symbols for the preamble length"; Table 3 has no such row
# (850 goes with 512). We take the 850 kbit/s row, whose update rate "did not fall below 35 Hz" as the text says.
SEED001_SETTING = (850, 512)


@dataclass(frozen=True)
class TagReading:
    tag: str
    t_ns: int
    x: float        # RTLS frame, metres
    y: float


@dataclass(frozen=True)
class Table3Row:
    dispersion_m: float
    rate_hz: float
    loss_fraction: float

    @staticmethod
    def of(setting=SEED001_SETTING, position: str = "B") -> "Table3Row":
        d, r, loss = TABLE3[tuple(setting)][position]
        return Table3Row(d, r, loss / 100.0)


class TagStream:
    """Readings of several tags with one Table 3 row's statistics."""

    def __init__(self, trajectories: Mapping[str, Callable[[float], tuple[float, float]]],
                 row: Table3Row | None = None, seed: int = 0, jitter: float = 0.1) -> None:
        self.trajectories = dict(trajectories)
        self.row = row or Table3Row.of()
        self.rng = np.random.default_rng(seed)
        self.jitter = jitter
        self._next_ns = {tag: int(self.rng.uniform(0, 1e9 / self.row.rate_hz)) for tag in sorted(self.trajectories)}

    @property
    def sigma_m(self) -> float:
        return self.row.dispersion_m / 2

    def readings_until(self, t_end_ns: int) -> list[TagReading]:
        """Every reading sampled up to ``t_end_ns`` not returned before, in time order (lost ones omitted)."""
        out: list[TagReading] = []
        period_ns = 1e9 / self.row.rate_hz
        for tag in sorted(self.trajectories):
            while self._next_ns[tag] <= t_end_ns:
                t = self._next_ns[tag]
                self._next_ns[tag] = t + int(period_ns * (1 + self.rng.uniform(-self.jitter, self.jitter)))
                if self.rng.random() < self.row.loss_fraction:
                    continue
                x, y = self.trajectories[tag](t / 1e9)
                nx, ny = self.rng.normal(0.0, self.sigma_m, 2)
                out.append(TagReading(tag, t, float(x + nx), float(y + ny)))
        out.sort(key=lambda r: (r.t_ns, r.tag))
        return out


def static(x: float, y: float) -> Callable[[float], tuple[float, float]]:
    return lambda t: (x, y)


def linear(x0: float, y0: float, vx: float, vy: float) -> Callable[[float], tuple[float, float]]:
    return lambda t: (x0 + vx * t, y0 + vy * t)
