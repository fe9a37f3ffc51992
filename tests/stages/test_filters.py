"""Pre-processing stages on exact geometry (paper 3.2)."""

import numpy as np
import pytest
from scipy.spatial import cKDTree

from manholescan.errors import InputError
from manholescan.filters import (
    median_filter,
    radius_outlier_mask,
    radius_outlier_mask_after,
    statistical_outlier_mask,
    statistical_outlier_scan,
    voxel_downsample,
)


def grid_plane(spacing=0.002, size=0.4, noise=0.0, seed=0):
    x, y = np.meshgrid(np.arange(0, size, spacing), np.arange(0, size, spacing))
    z = np.random.default_rng(seed).normal(0, noise, x.size) if noise else np.zeros(x.size)
    return np.c_[x.ravel(), y.ravel(), z]


def test_voxel_downsample_replaces_each_voxel_by_its_centroid():
    pts = np.array([[0.001, 0.001, 0.001], [0.003, 0.003, 0.003], [0.011, 0.0, 0.0]])
    centroids, inverse = voxel_downsample(pts, 0.005)
    assert len(centroids) == 2
    np.testing.assert_allclose(centroids[inverse[0]], [0.002, 0.002, 0.002])
    np.testing.assert_allclose(centroids[inverse[2]], [0.011, 0.0, 0.0])


def test_voxel_downsample_keeps_one_point_per_occupied_voxel():
    pts = grid_plane(spacing=0.001, size=0.1)
    centroids, _ = voxel_downsample(pts, 0.005)
    assert len(centroids) == 20 * 20


def test_median_filter_matches_brute_force_median():
    pts = grid_plane(noise=0.002, size=0.1, spacing=0.004)
    out = median_filter(pts, 0.01)
    tree = cKDTree(pts)
    for i in (0, 17, 300, len(pts) - 1):
        idx = [j for j in tree.query_ball_point(pts[i], 0.01) if np.linalg.norm(pts[j] - pts[i]) < 0.01]
        np.testing.assert_allclose(out[i], np.median(pts[idx], axis=0))


def test_median_filter_removes_a_spike_and_reduces_noise():
    pts = grid_plane(noise=0.002, size=0.2, spacing=0.005)
    spike = len(pts) // 2
    pts[spike, 2] = 0.004
    out = median_filter(pts, 0.015)
    assert abs(out[spike, 2]) < 0.002
    assert out[:, 2].std() < 0.6 * pts[:, 2].std()


def test_statistical_filter_removes_planted_outliers():
    rng = np.random.default_rng(1)
    road = grid_plane(spacing=0.005, size=0.5, noise=0.001)
    outliers = np.c_[rng.uniform(0, 0.5, (30, 2)), rng.uniform(0.1, 0.5, 30)]
    keep = statistical_outlier_mask(np.r_[road, outliers], k=20, multiplier=1.817)
    assert not keep[len(road):].any()
    assert keep[: len(road)].mean() > 0.97


def test_statistical_filter_needs_more_points_than_k():
    with pytest.raises(InputError, match="statistical"):
        statistical_outlier_mask(np.zeros((10, 3)), k=20)


def test_radius_filter_drops_isolated_points_and_keeps_the_surface():
    surface = grid_plane(spacing=0.005, size=0.3)
    lonely = np.array([[0.15, 0.15, 0.2], [1.0, 1.0, 1.0]])
    keep = radius_outlier_mask(np.r_[surface, lonely], radius_m=0.015, min_neighbours=12)
    assert not keep[-2:].any()
    interior = (np.abs(surface[:, :2] - 0.15) < 0.13).all(axis=1)
    assert keep[: len(surface)][interior].all()  # straight edges keep ~14 neighbours, corners ~8


def test_radius_filter_equals_counting_the_whole_ball():
    rng = np.random.default_rng(3)
    pts = np.r_[grid_plane(spacing=0.006, size=0.3, noise=0.002), rng.uniform(0, 0.3, (200, 3))]
    counts = cKDTree(pts).query_ball_point(pts, r=0.015, return_length=True) - 1
    for minimum in (1, 5, 12, 30):
        np.testing.assert_array_equal(radius_outlier_mask(pts, radius_m=0.015, min_neighbours=minimum),
                                      counts >= minimum)


def test_radius_filter_counts_a_neighbour_exactly_at_the_radius():
    pts = np.array([[0.0, 0.0, 0.0], [0.25, 0.0, 0.0], [5.0, 0.0, 0.0]])  # 0.25 is exact in binary
    keep = radius_outlier_mask(pts, radius_m=0.25, min_neighbours=1)
    assert keep.tolist() == [True, True, False]
    assert not radius_outlier_mask(pts[:1], radius_m=0.25, min_neighbours=1).any()  # fewer points than needed


@pytest.mark.parametrize("dropped", [0.0, 0.3, 0.6])
def test_radius_filter_after_the_statistical_scan_equals_the_two_filters_run_apart(dropped):
    # besides the statistical filter's own mask, masks with 30 % and 60 % of the points dropped at random:
    # then many kept points have a full list within the radius but too few of it kept, and are asked again
    rng = np.random.default_rng(5)
    pts = np.r_[grid_plane(spacing=0.005, size=0.3, noise=0.002), rng.uniform(0, 0.3, (300, 3)),
                rng.normal(0.15, 0.004, (40, 3))]
    keep, near = statistical_outlier_scan(pts, k=20, multiplier=1.817, radius_m=0.015)
    np.testing.assert_array_equal(keep, statistical_outlier_mask(pts, k=20, multiplier=1.817))
    assert 0 < (~keep).sum() < 400
    keep &= rng.random(len(pts)) >= dropped
    kept = np.flatnonzero(keep)
    asked_again, passed = 0, 0
    for minimum in (1, 6, 12, 25):  # 25: more than the 21 nearest the scan holds, all asked again
        apart = np.zeros(len(pts), dtype=bool)
        apart[kept] = radius_outlier_mask(pts[kept], radius_m=0.015, min_neighbours=minimum)
        np.testing.assert_array_equal(radius_outlier_mask_after(pts, keep, near, min_neighbours=minimum), apart)
        counted = np.count_nonzero(near.within & keep[near.index], axis=1)
        asked_again += np.count_nonzero(keep & near.within[:, -1] & (counted < minimum + 1))
        passed += apart.sum()
    assert 0 < passed < 4 * len(kept)
    assert asked_again > (1000 if dropped else 0)


def test_median_filter_over_several_blocks_matches_brute_force():
    rng = np.random.default_rng(4)
    pts = np.r_[grid_plane(noise=0.002, size=0.12, spacing=0.004), rng.uniform(0, 0.12, (40, 3))]
    out = median_filter(pts, 0.012, block=97)  # blocks of 97 points: the last one is short
    inside = cKDTree(pts).query_ball_point(pts, 0.012)
    for i in range(0, len(pts), 7):
        idx = [j for j in inside[i] if np.linalg.norm(pts[j] - pts[i]) < 0.012]
        np.testing.assert_allclose(out[i], np.median(pts[idx], axis=0), rtol=0, atol=1e-15)
