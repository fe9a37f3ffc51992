"""The height map's cell-mask helpers against the scipy/geometry results they stand in for."""

import numpy as np
import pytest
from scipy import ndimage

from manholescan.segment.cells import hull_cell_count, hull_mask
from manholescan.segment.grid import fill_holes


@pytest.mark.parametrize("seed", range(6))
def test_fill_holes_equals_scipys(seed):
    rng = np.random.default_rng(seed)
    mask = ndimage.binary_opening(rng.random((60, 45)) < 0.55)  # blobs with holes, some touching the border
    mask[20:32, 10:22] = True  # and a square ring with a hole in it
    mask[23:29, 13:19] = False
    np.testing.assert_array_equal(fill_holes(mask), ndimage.binary_fill_holes(mask))


def test_fill_holes_of_an_empty_and_a_full_mask():
    assert not fill_holes(np.zeros((5, 4), bool)).any()
    assert fill_holes(np.ones((5, 4), bool)).all()


@pytest.mark.parametrize("seed", range(6))
def test_hull_cell_count_equals_the_rasterised_hull(seed):
    rng = np.random.default_rng(seed)
    mask = np.zeros((80, 70), bool)
    ij = rng.integers(5, 65, size=(rng.integers(4, 40), 2))
    mask[ij[:, 0], ij[:, 1]] = True
    assert hull_cell_count(mask) == int(hull_mask(mask).sum())


def test_hull_cell_count_of_collinear_and_tiny_masks():
    line = np.zeros((10, 10), bool)
    line[2, 1:8] = True
    assert hull_cell_count(line) == 7
    dot = np.zeros((4, 4), bool)
    dot[1, 1] = True
    assert hull_cell_count(dot) == 1
