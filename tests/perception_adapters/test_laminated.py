"""Laminated-difference scan-line stereo (seed 003 §3.2) against an independent optimum and Middlebury truth."""
import functools

import numpy as np
import pytest

from perception_adapters import laminated as lam
from perception_adapters import stereo


def _brute_force_optimum(cost, occ):
    """The same occlusion model written as a plain recursion over (pixel, parallax the next match may not exceed)."""
    width, depth = cost.shape

    @functools.lru_cache(None)
    def best(i, reach):
        if i == width:
            return 0.0
        options = [occ + best(i + 1, min(reach + 1, depth - 1))]
        for s in range(min(reach, depth - 1) + 1):
            options.append(float(cost[i, s]) + occ * (reach - s) + best(i + 1, s))
        return min(options)

    return best(0, 0)


def _path_cost(parallax, cost, occ):
    depth = cost.shape[1]
    total, last_i, last_s = 0.0, -1, 0
    for i, value in enumerate(parallax):
        if np.isnan(value):
            continue
        s = int(value)
        reach = min(last_s + (i - last_i - 1), depth - 1)
        assert s <= reach                        # the occlusion constraint: right positions strictly increase
        total += float(cost[i, s]) + occ * ((i - last_i - 1) + reach - s)
        last_i, last_s = i, s
    return total + occ * (len(parallax) - 1 - last_i)


def test_dynamic_programme_finds_the_constrained_optimum():
    rng = np.random.default_rng(7)
    for _ in range(150):
        width, depth = int(rng.integers(3, 13)), int(rng.integers(2, 6))
        cost = (rng.random((1, width, depth)) * 10).astype(np.float32)
        for s in range(depth):
            cost[0, :s, s] = 1e6                  # j = i - s off the right image
        occ = float(rng.random() * 6)
        path = lam.occlusion_path(cost, occ)[0]
        assert _path_cost(path, cost[0], occ) == pytest.approx(_brute_force_optimum(cost[0], occ), abs=1e-3)


RAW = lam.LaminatedSettings(max_parallax=16, run=1, uniqueness=1e9, min_texture=0, subpixel=False,
                            sampling_insensitive=False)   # i.i.d. random pixels: half-pixel ranges mean nothing


def test_constant_shift_is_recovered_and_the_border_is_unmatched():
    rng = np.random.default_rng(0)
    base = (rng.random((8, 160)) * 200 + 20).astype(np.uint8)
    left, right = base[:, 20:140], base[:, 30:150]            # right = left shifted: parallax 10
    parallax = lam.match_scanlines(left, right, range(8), RAW)
    assert np.isnan(parallax[:, :10]).all()                   # no right pixel exists for i < 10
    assert np.nanmedian(parallax[:, 10:]) == 10
    assert np.mean(parallax[:, 10:] == 10) > 0.97


def test_occlusion_beside_a_near_object_has_the_width_of_the_parallax_jump():
    """Background at parallax 4, an object at 12 over left columns 50..79: the 8 background pixels left of it are
    hidden from the right camera (occluded), everything else matches at its true parallax."""
    rng = np.random.default_rng(3)
    background = rng.random(200) * 200 + 20
    front = rng.random(200) * 200 + 20
    width = 120
    left_line = np.array([front[i] if 50 <= i < 80 else background[i + 20] for i in range(width)])
    right_line = np.array([front[j + 12] if 50 <= j + 12 < 80 else background[j + 24] for j in range(width)])
    left = np.tile(left_line, (8, 1)).astype(np.uint8)
    right = np.tile(right_line, (8, 1)).astype(np.uint8)
    settings = RAW
    parallax = lam.match_scanlines(left, right, [4], settings)[0]
    assert np.isnan(parallax[42:50]).all()
    assert (parallax[52:78] == 12).all()
    assert (parallax[10:40] == 4).all() and (parallax[82:118] == 4).all()
    filled = lam.fill_occlusions(parallax[None])[0]
    assert (filled[42:50] == 4).all()                         # the seed's interpolation: the farther side


def test_flat_lines_are_not_measured():
    flat = np.full((16, 64), 90, np.uint8)
    assert np.isnan(lam.match_scanlines(flat, flat, range(16))).all()


@pytest.fixture(scope="module")
def motorcycle():
    data = pytest.importorskip("skimage.data")
    left, right, truth = data.stereo_motorcycle()
    return left, right, truth.astype(np.float64)


def test_middlebury_scan_lines_next_to_sgbm(motorcycle):
    left, right, truth = motorcycle
    rows = np.arange(5, 500, 25)                              # 20 scan lines (the benchmark scores all 500)
    ldm = stereo.score_disparity(lam.match_scanlines(left, right, rows), truth[rows])
    sgbm = stereo.score_disparity(stereo.compute_disparity(left, right)[rows], truth[rows])
    # measured on all rows: LDM 63 % valid, median 0.24 px, 10.8 % > 2 px; SGBM 86 %, 0.18 px, 5.5 %
    assert ldm.valid_share > 0.5
    assert ldm.median_error_px < 0.4
    assert ldm.bad_share < 0.15
    assert sgbm.valid_share > ldm.valid_share and sgbm.bad_share < ldm.bad_share


@pytest.mark.parametrize("kwargs", [dict(run=4), dict(band=2), dict(max_parallax=1), dict(occlusion_cost=0)])
def test_bad_settings_raise(kwargs):
    with pytest.raises(ValueError):
        lam.LaminatedSettings(**kwargs)


def test_bad_frames_raise():
    good = np.zeros((16, 64), np.uint8)
    with pytest.raises(ValueError, match="differ in size"):
        lam.match_scanlines(good, np.zeros((16, 65), np.uint8), [0])
    with pytest.raises(ValueError, match="rows"):
        lam.match_scanlines(good, good, [16])
    with pytest.raises(ValueError, match="uint8"):
        lam.match_scanlines(good.astype(float), good, [0])
