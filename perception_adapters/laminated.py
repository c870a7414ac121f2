"""Scan-line stereo by the Laminated Difference Method (seed 003 §3.2), with the occlusion constraint.

UNTRUSTED. Matches the left and right images one scan line (image row) at a time, comparing lightness only:

1. The *laminated difference arrangement* (§3.2): for each parallax s = i - j (eq. 5) the per-pixel lightness
   differences |L(i) - R(i - s)| of the shifted scan lines, stacked ("laminated") layer on layer. A surface at
   constant distance shows as a run of small differences in one layer; ``run`` pixels of each layer are summed to
   reduce the vagueness of pixel-by-pixel matching.
2. Corresponding points that cause no geometric contradiction (§3.2 "parallax plane"): the chosen path through the
   arrangement is the cheapest one that respects the occlusion constraint: along a scan line the right-image
   positions j of successive matches strictly increase (nothing is observed again behind an object in a direction
   where an object was observed first; one right pixel matches at most one left pixel). Pixels the constraint
   leaves unmatched are occluded: a left pixel seen by the left camera only costs ``occlusion_cost``, and so does
   each right pixel skipped. Dynamic programming over the arrangement finds that path exactly, all scan lines of a
   frame at once.
3. Honesty: occluded pixels, pixels without texture and pixels whose best parallax is not clearly better than the
   others (``uniqueness``) are NaN, never a distance. :func:`fill_occlusions` gives the seed's interpolation across
   occlusions from the parallax plane (the farther neighbour's parallax), for scoring only; the elevation map never
   counts an interpolated pixel as measured.
"""
from __future__ import annotations

import warnings
from dataclasses import dataclass

import cv2
import numpy as np

from perception_adapters.stereo import as_grey, texture_mask

@dataclass(frozen=True)
class LaminatedSettings:
    max_parallax: int = 64          # parallaxes 0 .. max_parallax - 1
    run: int = 7                    # pixels of each layer summed (odd)
    band: int = 1                   # scan lines averaged around each line (1 = the line alone, as in the seed)
    occlusion_cost: float = 12.0    # per occluded pixel, in mean grey levels
    uniqueness: float = 0.1         # chosen cost may exceed the best layer >= 2 away by this share of the typical
    min_texture: float = 1.0        # grey-level std in a 5x5 window below which a pixel is not matched
    subpixel: bool = True
    sampling_insensitive: bool = True   # half-pixel lightness ranges (Birchfield-Tomasi)

    def __post_init__(self) -> None:
        if self.max_parallax < 2:
            raise ValueError("max_parallax must be >= 2")
        if self.run < 1 or self.run % 2 == 0:
            raise ValueError("run must be odd and >= 1")
        if self.band < 1 or self.band % 2 == 0:
            raise ValueError("band must be odd and >= 1")
        if not self.occlusion_cost > 0:
            raise ValueError("occlusion_cost must be > 0")
        if not self.uniqueness >= 0:
            raise ValueError("uniqueness must be >= 0")


def laminated_difference(left_lines: np.ndarray, right_lines: np.ndarray, max_parallax: int,
                         sampling_insensitive: bool = True) -> np.ndarray:
    """The laminated difference arrangement (§3.2) of B scan lines: D[b, i, s] = |L[b, i] - R[b, i - s]| (eq. 5,
    j = i - s), +inf where i - s falls off the right image. Shape (B, W, max_parallax).

    With ``sampling_insensitive`` each difference is measured against the lightness range each pixel spans up to
    half a pixel either side (Birchfield and Tomasi's dissimilarity): still lightness only, but a surface whose
    parallax is not a whole number of pixels no longer shows as a difference."""
    lines, width = left_lines.shape
    left = left_lines.astype(np.float32)
    right = right_lines.astype(np.float32)
    if sampling_insensitive:
        left_lo, left_hi = _half_pixel_range(left)
        right_lo, right_hi = _half_pixel_range(right)
    layers = np.full((lines, width, max_parallax), np.inf, dtype=np.float32)
    for s in range(min(max_parallax, width)):
        l_part, r_part = left[:, s:], right[:, :width - s]
        if not sampling_insensitive:
            layers[:, s:, s] = np.abs(l_part - r_part)
            continue
        left_to_right = np.maximum(0, np.maximum(l_part - right_hi[:, :width - s], right_lo[:, :width - s] - l_part))
        right_to_left = np.maximum(0, np.maximum(r_part - left_hi[:, s:], left_lo[:, s:] - r_part))
        layers[:, s:, s] = np.minimum(left_to_right, right_to_left)
    return layers


def _half_pixel_range(lines: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    before = np.concatenate([lines[:, :1], lines[:, :-1]], axis=1)
    after = np.concatenate([lines[:, 1:], lines[:, -1:]], axis=1)
    minus, plus = (lines + before) / 2, (lines + after) / 2
    return np.minimum(lines, np.minimum(minus, plus)), np.maximum(lines, np.maximum(minus, plus))


def aggregate_runs(layers: np.ndarray, run: int) -> np.ndarray:
    """Mean of each layer over ``run`` neighbouring pixels of the scan line (inf stays inf at the border)."""
    if run == 1:
        return layers
    finite = np.isfinite(layers)
    values = np.where(finite, layers, 0.0).astype(np.float32)
    kernel = np.ones(run, dtype=np.float32)
    summed = _convolve_along_lines(values, kernel)
    counts = _convolve_along_lines(finite.astype(np.float32), kernel)
    with np.errstate(invalid="ignore", divide="ignore"):
        mean = summed / counts
    return np.where(finite, mean, np.inf).astype(np.float32)


def _convolve_along_lines(values: np.ndarray, kernel: np.ndarray) -> np.ndarray:
    lines, width, depth = values.shape
    flat = values.transpose(0, 2, 1).reshape(lines * depth, width)
    out = cv2.filter2D(flat, -1, kernel.reshape(1, -1), borderType=cv2.BORDER_CONSTANT)
    return out.reshape(lines, depth, width).transpose(0, 2, 1)


def occlusion_path(cost: np.ndarray, occlusion_cost: float) -> np.ndarray:
    """The cheapest matching of every scan line under the occlusion constraint (§3.2, §4.2).

    ``cost`` has shape (B, W, S): the cost of matching left pixel i at parallax s. Returns the parallax per left
    pixel (float, NaN for occluded pixels). States per pixel i and parallax s: *matched* M (j = i - s) and
    *occluded* O (pixel i unmatched, the last matched right pixel is i - s). The constraint j_next > j_last gives:

        M[i, s] = cost[i, s] + min(M[i-1, s], O[i-1, s], min_{s' > s} (A[i-1, s'] + occ (s' - s)))
        O[i, s] = occ + A[i-1, s - 1],          A = min(M, O)
        O[i, S-1] = occ + min(A[i-1, S-2], A[i-1, S-1])    (the virtual parallax saturates)

    (a parallax drop skips s' - s right pixels; a parallax rise needs one occluded left pixel per step).
    """
    lines, width, depth = cost.shape
    occ = np.float32(occlusion_cost)
    ramp = occ * np.arange(depth, dtype=np.float32)
    matched = np.full((lines, depth), np.inf, np.float32)
    matched[:, 0] = 0.0                                         # a virtual match at i = -1, j = -1
    occluded = np.full((lines, depth), np.inf, np.float32)
    came_from = np.zeros((width, lines, depth), np.int8)        # M[i]: 0 from M same s, 1 from O same s, 2 jump
    best_from_matched = np.zeros((width, lines, depth), bool)   # A[i] = M[i] (else O[i])
    best_before = np.empty((width, lines, depth), np.float32)   # A[i-1], for the jump's argmin when tracing back
    occluded_kept = np.zeros((width, lines), bool)              # O[i, S-1] came from A[i-1, S-1] (saturated)
    for i in range(width):
        best = np.minimum(matched, occluded)
        best_before[i] = best
        later = np.minimum.accumulate((best + ramp)[:, ::-1], axis=1)[:, ::-1]    # min over s' >= s
        jump = np.full_like(best, np.inf)
        jump[:, :-1] = later[:, 1:] - ramp[:-1]                                   # min over s' > s
        choice = np.where(matched <= occluded, np.int8(0), np.int8(1))
        arrive = best
        choice = np.where(jump < arrive, np.int8(2), choice)
        arrive = np.minimum(arrive, jump)
        came_from[i] = choice
        new_occluded = np.full_like(best, np.inf)
        new_occluded[:, 1:] = occ + best[:, :-1]
        # the virtual parallax saturates at the largest one: a longer occlusion still allows every parallax next
        occluded_kept[i] = best[:, -1] < best[:, -2]
        new_occluded[:, -1] = occ + np.minimum(best[:, -2], best[:, -1])
        matched = cost[:, i, :] + arrive
        occluded = new_occluded
        best_from_matched[i] = matched <= occluded
    return _trace_back(matched, occluded, came_from, best_from_matched, best_before, occluded_kept, ramp)


def _trace_back(matched, occluded, came_from, best_from_matched, best_before, occluded_kept, ramp) -> np.ndarray:
    width, lines, depth = came_from.shape
    rows = np.arange(lines)
    best = np.minimum(matched, occluded)
    s = best.argmin(axis=1)
    is_matched = best_from_matched[width - 1, rows, s]
    parallax = np.full((lines, width), np.nan, np.float32)
    levels = np.arange(depth)[None, :]
    for i in range(width - 1, 0, -1):
        parallax[is_matched, i] = s[is_matched]
        came = came_from[i, rows, s]
        prev_s = np.where(is_matched, s, s - 1)
        jump = is_matched & (came == 2)
        if jump.any():
            candidates = np.where(levels > s[jump][:, None], best_before[i][jump] + ramp, np.inf)
            prev_s[jump] = candidates.argmin(axis=1)
        saturated = ~is_matched & (s == depth - 1) & occluded_kept[i]
        prev_s[saturated] = depth - 1
        prev_s = np.clip(prev_s, 0, depth - 1)
        prev_matched = best_from_matched[i - 1, rows, prev_s]
        stay = is_matched & (came < 2)
        prev_matched[stay] = came[stay] == 0
        is_matched, s = prev_matched, prev_s
    parallax[is_matched, 0] = s[is_matched]
    return parallax


def match_scanlines(left: np.ndarray, right: np.ndarray, rows, settings: LaminatedSettings = LaminatedSettings(),
                    batch: int = 64) -> np.ndarray:
    """LDM parallax (eq. 5, s = i - j) of the left image on the given scan lines: shape (len(rows), W), NaN where
    nothing was measured (occluded, flat, ambiguous, or off the right image)."""
    left_g, right_g = as_grey(left, "left"), as_grey(right, "right")
    if left_g.shape != right_g.shape:
        raise ValueError(f"left and right frames differ in size: {left_g.shape} vs {right_g.shape}")
    rows = np.asarray(rows, dtype=np.int64).reshape(-1)
    height, width = left_g.shape
    if rows.size == 0:
        raise ValueError("no scan lines to match")
    if rows.min() < 0 or rows.max() >= height:
        raise ValueError(f"scan lines must be rows 0..{height - 1}")
    left_lines = _band(left_g, rows, settings.band)
    right_lines = _band(right_g, rows, settings.band)
    textured = texture_mask(left_g, settings.min_texture)[rows]
    out = np.empty((rows.size, width), np.float32)
    for start in range(0, rows.size, batch):
        part = slice(start, start + batch)
        out[part] = _match_lines(left_lines[part], right_lines[part], settings)
    out[~textured] = np.nan
    return out


def _band(grey: np.ndarray, rows: np.ndarray, band: int) -> np.ndarray:
    if band == 1:
        return grey[rows].astype(np.float32)
    smoothed = cv2.blur(grey.astype(np.float32), (1, band), borderType=cv2.BORDER_REPLICATE)
    return smoothed[rows]


def _match_lines(left_lines: np.ndarray, right_lines: np.ndarray, settings: LaminatedSettings) -> np.ndarray:
    layers = laminated_difference(left_lines, right_lines, settings.max_parallax, settings.sampling_insensitive)
    cost = aggregate_runs(layers, settings.run)
    parallax = occlusion_path(np.where(np.isfinite(cost), cost, np.float32(1e6)), settings.occlusion_cost)
    parallax = _reject_ambiguous(parallax, cost, settings.uniqueness)
    if settings.subpixel:
        parallax = _subpixel(parallax, cost)
    return parallax


def _reject_ambiguous(parallax: np.ndarray, cost: np.ndarray, uniqueness: float) -> np.ndarray:
    """NaN where the chosen layer's difference is not clearly lower than the typical difference over all layers (a
    flat or repetitive patch the arrangement cannot place: every layer looks alike), or where some layer at least
    2 away is cheaper by more than ``uniqueness`` of the typical difference (the path disagrees with the pixel)."""
    lines, width, depth = cost.shape
    valid = np.isfinite(parallax)
    s = np.where(valid, parallax, 0).astype(np.int64)
    chosen = np.take_along_axis(cost, s[..., None], axis=2)[..., 0]
    finite = np.where(np.isfinite(cost), cost, np.nan)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", RuntimeWarning)        # all-NaN pixels: typical is NaN, pixel rejected
        typical = np.nanmedian(finite, axis=2)
    levels = np.arange(depth)[None, None, :]
    far = np.abs(levels - s[..., None]) >= 2
    rival = np.where(far, cost, np.inf).min(axis=2)
    distinct = chosen < 0.5 * typical
    agrees = chosen <= rival + uniqueness * typical
    keep = valid & distinct & agrees & np.isfinite(chosen)
    return np.where(keep, parallax, np.nan).astype(np.float32)


def _subpixel(parallax: np.ndarray, cost: np.ndarray) -> np.ndarray:
    """Parabola through the costs at s - 1, s, s + 1."""
    lines, width, depth = cost.shape
    valid = np.isfinite(parallax)
    s = np.where(valid, parallax, 1).astype(np.int64)
    inner = valid & (s >= 1) & (s <= depth - 2)
    s = np.clip(s, 1, depth - 2)
    c0 = np.take_along_axis(cost, (s - 1)[..., None], 2)[..., 0]
    c1 = np.take_along_axis(cost, s[..., None], 2)[..., 0]
    c2 = np.take_along_axis(cost, (s + 1)[..., None], 2)[..., 0]
    with np.errstate(invalid="ignore", divide="ignore"):
        denom = c0 - 2 * c1 + c2
        offset = np.where((denom > 0) & np.isfinite(denom), 0.5 * (c0 - c2) / denom, 0.0)
    offset = np.clip(offset, -0.5, 0.5)
    return np.where(inner, parallax + offset, parallax).astype(np.float32)


def fill_occlusions(parallax: np.ndarray) -> np.ndarray:
    """The seed's interpolation across occlusions from the parallax plane (§3.2): each unmeasured run of a scan
    line takes the smaller (farther) parallax of its two ends. For scoring against dense ground truth only."""
    filled = parallax.copy()
    for row in filled:
        missing = ~np.isfinite(row)
        if missing.all() or not missing.any():
            continue
        idx = np.arange(row.size)
        known = idx[~missing]
        left_end = np.interp(idx, known, row[known], left=np.nan, right=np.nan)
        before = np.maximum.accumulate(np.where(~missing, idx, -1))
        after = np.minimum.accumulate(np.where(~missing, idx, row.size)[::-1])[::-1]
        lo = np.where(before >= 0, row[np.clip(before, 0, None)], np.inf)
        hi = np.where(after < row.size, row[np.clip(after, None, row.size - 1)], np.inf)
        value = np.minimum(lo, hi)
        row[missing] = np.where(np.isfinite(value), value, left_end)[missing]
    return filled
