"""The rim refined on the points: the lid's own scatter sets how far from its plane a point is still the lid's."""

import numpy as np
import pytest

from manholescan.detect.rim import PointHeights, _lid_scatter, refine_circle_on_points
from manholescan.detect.shapes import CircleModel
from manholescan.segment.grid import height_grid

RADIUS, LID, FLOOR = 0.29, -0.047, -0.10


def sunk_lid_with_a_blurred_gap(seed, gap=0.018, sigma=0.006, blur=0.004):
    """A z-up lid 4.7 cm down in an 18 mm gap whose two walls the sensor blurs over ``blur`` (heights spread
    between the levels each wall joins), 6 mm of depth noise, sampled every 3 mm."""
    rng = np.random.default_rng(seed)
    g = np.arange(-0.40, 0.40, 0.003)
    x, y = (a.ravel() for a in np.meshgrid(g, g))
    r = np.hypot(x, y)
    z = np.where(r <= RADIUS, LID, 0.0)
    in_gap = (r > RADIUS) & (r <= RADIUS + gap)
    z[in_gap] = FLOOR
    rim = in_gap & (r <= RADIUS + blur)
    z[rim] = rng.uniform(FLOOR, LID, rim.sum())
    wall = in_gap & (r > RADIUS + gap - blur)
    z[wall] = rng.uniform(FLOOR, 0.0, wall.sum())
    return x, y, z + rng.normal(0.0, sigma, z.shape)


@pytest.mark.parametrize("seed", [0, 1])
def test_an_outline_drawn_out_over_the_gap_reads_the_lids_scatter_further_in(seed):
    # the map's outline 16 mm out (its cells blurred over the gap): the points 8-20 mm inside it are two thirds
    # the gap's, their scatter let the gap count as lid and the refinement gave up (the outline kept, +5.5 %)
    x, y, z = sunk_lid_with_a_blurred_gap(seed)
    grid = height_grid(x, y, z, cell_m=0.01)
    start = CircleModel(np.zeros(2), RADIUS + 0.016, 0.0, 100)
    refined = refine_circle_on_points(PointHeights(x, y, z), grid, lambda xy: np.full(len(xy), LID), start)
    assert abs(refined.radius_m - RADIUS) / RADIUS < 0.012
    assert np.hypot(*refined.centre) < 0.002


def test_lid_scatter_is_read_further_in_only_where_the_rims_points_are_off_the_lids_level():
    rng = np.random.default_rng(4)
    deeper = rng.normal(0.0, 0.003, 2000)
    clean = rng.normal(0.0, 0.004, 1000)  # the rim's points, a little noisier (the sensor's blur): kept
    assert _lid_scatter(clean, deeper, 0.25) == pytest.approx(np.std(clean), rel=0.1)
    mixed = clean.copy()
    mixed[:300] = rng.uniform(-0.05, -0.02, 300)  # 30 % of them in the gap: read further in
    assert _lid_scatter(mixed, deeper, 0.25) == pytest.approx(0.003, rel=0.1)
    few = clean.copy()
    few[:100] = rng.uniform(-0.05, -0.02, 100)  # 10 %: the median hardly moves, the rim's own scatter stays
    assert _lid_scatter(few, deeper, 0.25) > 0.004
    assert _lid_scatter(clean[:20], deeper, 0.25) == 0.0  # too few points by the rim: no widening


@pytest.mark.parametrize("wedge", [True, False])
def test_a_lids_extent_read_from_its_point_count_stays_within_the_band(wedge):
    # one sector, 2 mm bins over a 4 cm band: its first five bins hold one top point each (relief or tilt take the
    # rest off the lid's top), the next ten twenty each, then the gap. By the count alone the lid would reach
    # 41 times the first bins' width, far beyond the band; it ends at most where the band does
    from manholescan.detect.rim import _lid_extents

    lo, hi, bin_m = 0.28, 0.32, 0.002
    centres = lo + bin_m * (np.arange(20) + 0.5)
    per_bin = np.r_[np.full(5, 1), np.full(10, 20), np.full(5, 20)]
    r = np.repeat(centres, per_bin)
    lid = r < lo + 15 * bin_m
    rows, edge, _ = _lid_extents(r, np.zeros(len(r), dtype=np.int64), lid, lid.copy(), 1, lo, hi, bin_m=bin_m,
                                 stop_share=0.25, inner_bins=5, skip=None, wedge=wedge)
    assert list(rows) == [0]
    assert lo <= edge[0] <= hi


@pytest.mark.parametrize("seed", [0, 1])
def test_a_band_that_begins_beyond_one_side_of_the_rim_is_read_again_about_the_circle_found(seed):
    # the map's outline 12 mm off centre and 12 mm large (a frame wall beyond a sunk lid's far rim taken in): on
    # that side the band begins 4 mm inside the rim, its first bins are the lid and the gap, and the lid's
    # density read from them puts that side out (read once: 0.9-1.0 % large, the centre 3.4-3.9 mm off)
    x, y, z = sunk_lid_with_a_blurred_gap(seed, sigma=0.002)
    grid = height_grid(x, y, z, cell_m=0.01)
    start = CircleModel(np.array([0.012, 0.0]), RADIUS + 0.012, 0.0, 100)
    refined = refine_circle_on_points(PointHeights(x, y, z), grid, lambda xy: np.full(len(xy), LID), start)
    assert abs(refined.radius_m - RADIUS) / RADIUS < 0.003
    assert np.hypot(*refined.centre) < 0.0015
