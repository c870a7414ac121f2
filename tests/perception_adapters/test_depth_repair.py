"""Depth-map repair (seed 002 §4) on synthetic depth maps with known truth, planted spikes and planted holes."""
from __future__ import annotations

import numpy as np
import pytest

from perception_adapters.depth_repair import RepairSettings, local_outliers, repair_depth, valid_measurements

H, W = 120, 160


def scene():
    """Truth: a floor receding from 2 m (bottom row) to 6 m (top row) and a person-sized box at 2.5 m."""
    rows = np.arange(H, dtype=np.float64)[:, None]
    truth = np.repeat(6.0 - 4.0 * rows / (H - 1), W, axis=1)
    truth[30:100, 60:90] = 2.5
    return truth.astype(np.float32)


def corrupted(seed=0):
    rng = np.random.default_rng(seed)
    truth = scene()
    noisy = truth + rng.normal(0, 0.01, truth.shape).astype(np.float32)
    # spikes away from the person's outline: on a depth edge a window is bimodal and a spike between the two
    # depths is not a local outlier (a limitation of the seed's method, shown below)
    spikes = [(int(r), int(c)) for r, c in zip(rng.integers(5, H - 5, 60), rng.integers(5, W - 5, 60))
              if not (26 <= r <= 103 and 56 <= c <= 93) or (34 <= r <= 95 and 64 <= c <= 85)][:40]
    for r, c in spikes:
        noisy[r, c] += rng.choice([-1.2, 1.5])
    noisy[10:16, 20:28] = 0.0                 # a hole on the floor
    noisy[50:54, 70:76] = np.nan              # a hole on the person
    noisy[0, :] = np.inf
    return truth, noisy, spikes


def test_local_statistics_flag_every_planted_spike_and_little_else():
    truth, noisy, spikes = corrupted()
    settings = RepairSettings()
    flagged = local_outliers(noisy, valid_measurements(noisy, settings), settings)
    assert all(flagged[r, c] for r, c in spikes)
    spike_mask = np.zeros_like(flagged)
    for r, c in spikes:
        spike_mask[r - 1:r + 2, c - 1:c + 2] = True
    assert flagged[~spike_mask].mean() < 0.002       # edges of the person and sensor noise are kept


def test_one_spike_in_a_flat_window_has_the_z_score_the_seed_threshold_catches():
    """In an n x n window with one spike of height h over a flat value, z = (n^2 - 1) / n ~= 4.8 for n = 5."""
    flat = np.full((9, 9), 3.0, np.float32)
    flat[4, 4] = 4.0
    settings = RepairSettings()
    flagged = local_outliers(flat, valid_measurements(flat, settings), settings)
    assert flagged[4, 4] and flagged.sum() == 1
    spike_z = (25 - 1) / 5
    assert spike_z > settings.k_sigma


def test_a_spike_on_a_depth_edge_can_survive_the_local_statistics():
    """Documented limitation: a window split between 4.4 m floor and a 2.5 m person has a std of ~0.9 m."""
    truth = scene()
    noisy = truth.copy()
    noisy[60, 60] = 3.3                          # on the box edge (columns 60..89)
    settings = RepairSettings()
    assert not local_outliers(noisy, valid_measurements(noisy, settings), settings)[60, 60]


def test_repair_fills_holes_close_to_the_truth_and_keeps_the_person_edge():
    truth, noisy, _ = corrupted()
    result = repair_depth(noisy)
    assert np.isfinite(result.depth).all()
    floor_hole = np.abs(result.depth[10:16, 20:28] - truth[10:16, 20:28])
    person_hole = np.abs(result.depth[50:54, 70:76] - truth[50:54, 70:76])
    assert np.median(floor_hole) < 0.05 and np.median(person_hole) < 0.05
    # bilateral smoothing keeps the 2.5 m box edge: two pixels either side stay on their own side
    inside, outside = result.depth[40:90, 62], result.depth[40:90, 57]
    assert np.abs(inside - 2.5).max() < 0.1 and np.abs(outside - truth[40:90, 57]).max() < 0.1


def test_bilateral_filter_reduces_noise_on_flat_regions():
    truth, noisy, _ = corrupted(seed=3)
    result = repair_depth(noisy)
    region = (slice(40, 90), slice(100, 150))
    assert np.std(result.depth[region] - truth[region]) < 0.7 * np.std(noisy[region] - truth[region])


def test_measured_mask_excludes_holes_spikes_and_out_of_range_pixels():
    truth, noisy, spikes = corrupted()
    result = repair_depth(noisy)
    assert not result.measured[10:16, 20:28].any() and not result.measured[50:54, 70:76].any()
    assert not result.measured[0, :].any()
    assert not any(result.measured[r, c] for r, c in spikes)
    assert result.missing[10:16, 20:28].all() and result.outliers[spikes[0]]


def test_nothing_measured_stays_unknown():
    result = repair_depth(np.zeros((20, 30), np.float32))
    assert np.isnan(result.depth).all() and not result.measured.any()


def test_bad_input_is_refused():
    with pytest.raises(ValueError, match="2-D"):
        repair_depth(np.zeros((4, 4, 3), np.float32))
    with pytest.raises(ValueError, match="float metres"):
        repair_depth(np.zeros((4, 4), np.uint16))
    with pytest.raises(ValueError, match="odd"):
        RepairSettings(window=4)
    with pytest.raises(ValueError, match="numpy array"):
        repair_depth([[1.0]])
