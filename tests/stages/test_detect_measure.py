"""Sector fitting and heights on exact geometry (paper 4.1.4)."""

import numpy as np
import pytest

from manholescan.detect import rim_points_mask, sector_fit
from manholescan.measure import extreme_height_m


def disk(radius, spacing=0.005, centre=(0.1, -0.2), z=-0.04):
    x, y = np.meshgrid(np.arange(-radius, radius, spacing), np.arange(-radius, radius, spacing))
    inside = x**2 + y**2 <= radius**2
    return np.c_[x[inside] + centre[0], y[inside] + centre[1], np.full(inside.sum(), z)]


@pytest.mark.parametrize("radius", [0.29, 0.32, 0.36])
def test_sector_fit_recovers_a_circle_radius_within_2_percent(radius):
    t = np.linspace(0, 2 * np.pi, 400, endpoint=False)
    circle = np.c_[radius * np.cos(t) + 0.3, radius * np.sin(t) - 0.1, np.zeros_like(t)]
    circle += np.random.default_rng(0).normal(0, 0.002, circle.shape)
    fit = sector_fit(circle, gamma_m=0.0005, max_iterations=100, tolerance_m=0.02)
    assert fit.converged
    assert abs(fit.radius_m - radius) / radius < 0.02
    np.testing.assert_allclose(fit.centre[:2], [0.3, -0.1], atol=0.003)


@pytest.mark.parametrize("radius", [0.29, 0.34])
def test_sector_fit_on_the_rim_of_a_filled_lid(radius):
    lid = disk(radius)
    rim = lid[rim_points_mask(lid, cell_m=0.01)]
    fit = sector_fit(lid, rim=rim, gamma_m=0.0005, max_iterations=100, tolerance_m=0.02)
    assert abs(fit.radius_m - radius) / radius < 0.02
    np.testing.assert_allclose(fit.centre[:2], [0.1, -0.2], atol=0.005)


def test_sector_fit_on_a_filled_disk_shrinks_as_the_notes_say():
    lid = disk(0.3)
    fit = sector_fit(lid, gamma_m=0.0005, max_iterations=100)
    assert fit.radius_m < 0.25  # eq. 15 on a filled disk: the mean distance is 2R/3, not R


def test_rim_mask_ignores_holes_inside_the_lid():
    lid = disk(0.3)
    hole = np.linalg.norm(lid[:, :2] - [0.1, -0.2], axis=1) < 0.05
    rim = rim_points_mask(lid[~hole], cell_m=0.01)
    distance = np.linalg.norm(lid[~hole][rim, :2] - [0.1, -0.2], axis=1)
    assert distance.min() > 0.27


def test_extreme_height_does_not_double_count_a_cluster_below_the_plane():
    assert extreme_height_m(np.array([-0.01, -0.04, -0.02]))[0] == pytest.approx(0.04)
    assert extreme_height_m(np.array([0.02, -0.015]))[0] == pytest.approx(0.035)
    assert extreme_height_m(np.array([0.01, 0.03]))[0] == pytest.approx(0.03)
    assert extreme_height_m(np.array([]))[0] == 0.0


def _box_map(noise_m, seed=0, top_m=0.05):
    """A 60 x 60 cell map: a 30 x 30 cell flat top ``top_m`` high on a road at 0, cell noise ``noise_m``."""
    level = np.random.default_rng(seed).normal(0.0, noise_m, (60, 60))
    core = np.zeros((60, 60), dtype=bool)
    core[15:45, 15:45] = True
    level[core] += top_m
    return level, core


@pytest.mark.parametrize("noise_m", [0.001, 0.003])
def test_top_level_reads_a_flat_top_where_the_98th_percentile_stands_two_sigmas_above(noise_m):
    from manholescan.measure.height import top_level

    level, core = _box_map(noise_m)
    q98 = float(np.quantile(level[core], 0.98))
    assert q98 - 0.05 > 1.8 * noise_m  # the quantile's noise bias (what the height read before)
    assert abs(top_level(level, core, q98, 3.0) - 0.05) < 0.35 * noise_m


def test_top_level_reads_a_leaning_top_at_its_highest_point():
    """A debris lump's top plane leans (the truth is its highest point): the median of the band lies below it."""
    from manholescan.measure.height import top_level

    for seed in range(3):
        rng = np.random.default_rng(seed)
        level = rng.normal(0.0, 0.001, (60, 60))
        core = np.zeros((60, 60), dtype=bool)
        core[20:40, 20:40] = True  # a 20 x 20 cell top (1 cm cells) rising 1.5 mm per cell: 0.05 at its edge
        ii = np.arange(60)[:, None] * np.ones((1, 60))
        level[core] += 0.05 - 0.0015 * (39 - ii[core])
        q98 = float(np.quantile(level[core], 0.98))
        assert abs(top_level(level, core, q98, 3.0) - 0.05) < 0.0004  # the band's median read 0.5-0.9 mm low


def test_top_level_on_noise_correlated_over_neighbouring_cells():
    """A flat top under depth noise correlated over about two cells: the band about the top is not read narrow."""
    from scipy import ndimage

    from manholescan.measure.height import top_level

    for seed in range(5):
        rng = np.random.default_rng(seed)
        noise = ndimage.gaussian_filter(rng.normal(0.0, 1.0, (80, 80)), 1.0)
        level = 0.004 * noise / noise.std()  # 4 mm per cell, correlated over about a cell
        core = np.zeros((80, 80), dtype=bool)
        core[15:65, 15:65] = True
        level[core] += 0.05
        q98 = float(np.quantile(level[core], 0.98))
        # within 1.1 sigma; the median of the band a 3 x 3 median's sigma set stood 1.4-1.8 sigma high
        assert abs(top_level(level, core, q98, 3.0) - 0.05) < 0.0044


def test_top_level_keeps_a_small_lump_and_never_rises_above_the_quantile():
    from manholescan.measure.height import top_level

    level, core = _box_map(0.001, top_m=0.03)
    level[20:26, 20:26] += 0.02  # a 6 x 6 cell lump 5 cm high on the 3 cm top (4 % of the core)
    q98 = float(np.quantile(level[core], 0.98))
    top = top_level(level, core, q98, 3.0)
    assert top <= q98 and abs(top - 0.05) < 0.002


def test_a_level_start_keeps_a_frame_piece_on_one_side_from_leaning_the_lid_plane():
    """A raised lid's region took in part of its frame ring (26 mm lower) on one side, under 5 mm of cell noise."""
    from manholescan.measure.planes import fit_height_plane

    rng = np.random.default_rng(4)
    g = np.arange(-0.25, 0.25, 0.01)
    x, y = (v.ravel() for v in np.meshgrid(g, g))
    lid = np.hypot(x, y) <= 0.25
    frame = (y < -0.12) & (np.hypot(x, y) <= 0.33) & ~lid
    xy = np.r_[np.c_[x[lid], y[lid]], np.c_[x[frame], y[frame] - 0.08]]
    h = np.r_[np.full(lid.sum(), 0.036), np.full(frame.sum(), 0.010)] + rng.normal(0, 0.005, len(xy))
    weight = np.ones(len(h))
    plain = fit_height_plane(xy, h, weight)
    level = fit_height_plane(xy, h, weight, level_start=True)
    assert np.hypot(*plain.gradient) > 0.01  # the plain trimmed fit keeps the frame's lean (over half a degree)
    assert np.hypot(*level.gradient) < 0.004 and abs(level.coef[2] - 0.036) < 0.001  # within ~4 standard errors


def test_a_plane_through_cells_in_one_row_is_not_fitted():
    """Cells in one row fix no tilt across it: no plane, however the rounding of the sums falls.

    The level start of a small region kept the cells of one row of 1 cm cells (the two of the next row
    stood 7 mm lower); with sums rounded differently the 3 x 3 normal equations solved to a slope of
    garbage instead of failing.
    """
    from manholescan.measure.planes import fit_height_plane

    row = np.c_[0.413 + 0.01 * np.arange(12), np.full(12, 0.8386490087366013)]
    xy = np.r_[row, [[0.473, 0.8486490087366013], [0.533, 0.8486490087366013]]]
    h = np.r_[np.random.default_rng(2).normal(-0.0065, 0.001, 12), -0.0137, -0.0135]
    weight = np.r_[np.arange(12) % 4 + 1.0, 1.0, 1.0]
    assert fit_height_plane(xy, h, weight, level_start=True) is None
    assert fit_height_plane(row, h[:12], weight[:12]) is None
    two_rows = fit_height_plane(xy, np.r_[h[:12], -0.0065, -0.0065], weight)  # the second row within the band
    assert two_rows is not None and np.isfinite(two_rows.coef).all()


def test_fit_height_plane_matches_a_weighted_least_squares_solve():
    """The normal equations from the weighted sums give numpy's weighted least-squares plane (no trimming needed)."""
    from manholescan.measure.planes import fit_height_plane

    rng = np.random.default_rng(5)
    xy = rng.uniform(-0.5, 0.5, (400, 2))
    h = 0.02 * xy[:, 0] - 0.01 * xy[:, 1] + 0.004 + rng.normal(0, 0.001, 400)
    weight = rng.integers(1, 9, 400).astype(float)
    plane = fit_height_plane(xy, h, weight, rounds=0, centre=np.zeros(2))
    sw = np.sqrt(weight)
    expected = np.linalg.lstsq(np.c_[xy, np.ones(400)] * sw[:, None], h * sw, rcond=None)[0]
    assert np.allclose(plane.coef, expected, atol=1e-12)


def test_angular_weights_give_each_sector_round_the_centre_the_same_total():
    from manholescan.measure.planes import angular_weights

    rng = np.random.default_rng(2)
    angle = np.r_[rng.uniform(-np.pi, 0, 3000), rng.uniform(0, np.pi, 1000), rng.uniform(0.1, 0.2, 10)]
    xy = 0.3 * np.c_[np.cos(angle), np.sin(angle)] + [1.0, 2.0]
    weight = angular_weights(xy, np.array([1.0, 2.0]), sectors=24, max_weight=4.0)
    sector = ((np.arctan2(xy[:, 1] - 2.0, xy[:, 0] - 1.0) + np.pi) / (2 * np.pi) * 24).astype(int) % 24
    totals = np.bincount(sector, weight, 24)
    assert totals.std() / totals.mean() < 0.05  # a sector with three times the points counts the same
    assert weight.max() <= 4.0 and weight.min() < 1.0 < weight[3000:4000].min()
    assert len(angular_weights(np.zeros((0, 2)), np.zeros(2), sectors=24, max_weight=4.0)) == 0


def test_a_ring_of_road_cut_on_one_side_gives_the_plane_of_the_whole_ring():
    # a road bowed across x (h = 0.05 x^2: 2 mm at 20 cm), a ring of 1 cm cells 10-35 cm out of which the
    # view keeps only the inner 5 cm on the +x side: counted cell by cell the plane leans towards the
    # sides seen whole; counted by direction it comes near the plane of the whole ring (within a sector
    # only the radii seen count: 1.6 mm off -> 1.0 mm)
    from manholescan.measure.planes import angular_weights, fit_height_plane

    g = np.arange(-0.35, 0.355, 0.01)
    x, y = (a.ravel() for a in np.meshgrid(g, g))
    r = np.hypot(x, y)
    ring = (r >= 0.10) & (r <= 0.35)
    seen = ring & ~((x > 0.05) & (r > 0.15))
    h = 0.05 * x**2
    whole = fit_height_plane(np.c_[x, y][ring], h[ring], np.ones(ring.sum()), rounds=0, centre=np.zeros(2))
    xy = np.c_[x, y][seen]
    plain = fit_height_plane(xy, h[seen], np.ones(len(xy)), rounds=0, centre=np.zeros(2))
    weight = angular_weights(xy, np.zeros(2), sectors=24, max_weight=4.0)
    balanced = fit_height_plane(xy, h[seen], weight, rounds=0, centre=np.zeros(2))
    plain_off, balanced_off = abs(plain.coef[2] - whole.coef[2]), abs(balanced.coef[2] - whole.coef[2])
    assert balanced_off < 0.75 * plain_off, (plain_off, balanced_off)


def test_dish_sag_reads_a_bowl_and_a_dome_whatever_the_tilt_and_a_plane_as_zero():
    from manholescan.measure.planes import dish_sag

    rng = np.random.default_rng(3)
    g = np.arange(-0.25, 0.255, 0.01)
    x, y = (a.ravel() for a in np.meshgrid(g, g))
    inside = np.hypot(x, y) <= 0.25
    xy = np.c_[x, y][inside] + [0.4, -0.1]
    centre, radius = np.array([0.4, -0.1]), 0.27
    tilt = 0.03 * (xy[:, 0] - 0.4) - 0.02 * (xy[:, 1] + 0.1) - 0.05  # 1.7 deg, 5 cm down
    rho2 = ((xy - centre) ** 2).sum(axis=1)
    noise = rng.normal(0, 0.002, len(xy))
    for sag in (0.0, 0.014, -0.008):
        value, se = dish_sag(xy, tilt + sag * rho2 / radius**2 + noise, centre, radius)
        assert abs(value - sag) < 3 * se + 1e-4 and se < 0.001, (sag, value, se)
    assert dish_sag(xy[:4], tilt[:4], centre, radius) == (0.0, float("inf"))
