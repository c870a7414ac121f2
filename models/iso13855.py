"""ISO 13855 minimum distances (DESIGN §3 "Response time", Z1; seed 001 §2.1, eq. 1-3).

Units: millimetres and seconds throughout (K in mm/s), as in the standard and the paper. Every function raises
ValueError on input the formula is not defined for, naming the quantity; none of them clamps bad input silently.
Standard library only; no clock, no randomness, no I/O.
"""
from __future__ import annotations

import math
from typing import Sequence

from models.checks import finite as _finite, non_negative as _non_negative, positive as _positive

K_WALK_MM_S = 2000.0   # ISO 13855 first-step approach speed for a normal approach (hand / body)
K_BODY_MM_S = 1600.0   # ISO 13855 walking speed (seed 001 §2.1: "the speed of the average human K ... 1.6 m/s")
D_MAX_MM = 40.0        # the 2000 / 1600 two-step rule with C = 8 (d - 14) holds for detection capability d <= 40 mm
H_MAX_MM = 1000.0      # highest detection plane for a horizontal approach








def c_intrusion_mm(d_mm: float) -> float:
    """Intrusion distance C = 8 (d - 14) mm for a detection capability 0 < d <= 40 mm; never negative (d < 14 -> 0).

    ISO 13855 normal approach; above 40 mm a different formula applies, so such d is refused (Z1).
    """
    d = _positive(d_mm, "detection capability d (mm)")
    if d > D_MAX_MM:
        raise ValueError(f"detection capability d must be <= {D_MAX_MM} mm for C = 8 (d - 14), got {d}")
    return max(0.0, 8.0 * (d - 14.0))


def minimum_distance_normal(T_s: float, d_mm: float) -> float:
    """ISO 13855 normal approach, the two-step K rule (Z1).

    S = 2000 T + C; if that exceeds 500 mm, recompute with K = 1600 mm/s and keep at least 500 mm; at least 100 mm.
    """
    t = _non_negative(T_s, "response time T (s)")
    c = c_intrusion_mm(d_mm)
    s = K_WALK_MM_S * t + c
    if s > 500.0:
        s = max(K_BODY_MM_S * t + c, 500.0)
    return max(s, 100.0)


def minimum_distance_horizontal(T_s: float, H_mm: float) -> float:
    """ISO 13855 horizontal approach (a scanner or camera plane at height H): S = 1600 T + C with
    C = 1200 - 0.4 H (seed 001 eq. 1), C at least 850 mm, H in [0, 1000] mm (Z1)."""
    t = _non_negative(T_s, "response time T (s)")
    h = _finite(H_mm, "detection height H (mm)")
    if not 0.0 <= h <= H_MAX_MM:
        raise ValueError(f"detection height H must be in [0, {H_MAX_MM}] mm, got {h}")
    c = max(1200.0 - 0.4 * h, 850.0)
    return K_BODY_MM_S * t + c


def total_response_time_s(ttl_s: float, skew_s: float, max_cycle_s: float, output_latency_s: float,
                          stopping_time_s: float, perception_delay_s: float) -> float:
    """ΣT of DESIGN §3 "Response time" (Z1): TTL + skew + max_cycle + output latency + machine stopping time +
    the perception pipeline's own delay (filter windows included). Each term is the worst case the arbiter can add
    between an intrusion and a stopped machine. TTL and max_cycle are > 0 (0 is never "disabled"); the rest >= 0."""
    terms = (
        _positive(ttl_s, "TTL (s)"),
        _non_negative(skew_s, "clock skew (s)"),
        _positive(max_cycle_s, "max cycle (s)"),
        _non_negative(output_latency_s, "output latency (s)"),
        _non_negative(stopping_time_s, "machine stopping time (s)"),
        _non_negative(perception_delay_s, "perception delay (s)"),
    )
    return math.fsum(terms)


def minimum_distance_seed001(K_mm_s: float, times_s: Sequence[float], C_mm: float, S_R_mm: float, S_T_mm: float,
                             S_W_mm: float) -> float:
    """S = K x (T1 + ... + Tn) + C + S_R + S_T + S_W (seed 001 §2.1 eq. 3; Z1).

    K approach speed (mm/s, > 0), times the response times of every device in the chain (s, >= 0, at least one),
    C the reach-over supplement (eq. 1), S_R robot reach, S_T tool length, S_W working part length (mm, >= 0).
    """
    k = _positive(K_mm_s, "approach speed K (mm/s)")
    if isinstance(times_s, (str, bytes)):
        raise ValueError("response times must be a sequence of numbers")
    try:
        times = [_non_negative(t, f"response time T{i + 1} (s)") for i, t in enumerate(times_s)]
    except TypeError:
        raise ValueError("response times must be a sequence of numbers") from None
    if not times:
        raise ValueError("at least one response time is needed")
    supplements = (
        _non_negative(C_mm, "supplement C (mm)"),
        _non_negative(S_R_mm, "robot reach S_R (mm)"),
        _non_negative(S_T_mm, "tool length S_T (mm)"),
        _non_negative(S_W_mm, "working part length S_W (mm)"),
    )
    return k * math.fsum(times) + math.fsum(supplements)
