"""The height map's cell-mask helpers against the scipy/geometry results they stand in for."""

import numpy as np
import pytest
from scipy import ndimage
from scipy.spatial import Delaunay

from manholescan.segment.cells import hull_cell_count, hull_mask, label_sizes, points_in_hull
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


@pytest.mark.parametrize("seed", range(6))
def test_hull_mask_equals_the_triangulated_hull_of_every_cell(seed):
    # from the rows' end cells and the hull's edge lines: the cells a triangulation of all cells holds
    rng = np.random.default_rng(seed)
    mask = ndimage.binary_dilation(rng.random((70, 60)) < 0.004, iterations=int(rng.integers(1, 6)))
    ij = np.argwhere(mask)
    ii, jj = np.meshgrid(np.arange(70), np.arange(60), indexing="ij")
    every = np.c_[ii.ravel(), jj.ravel()]
    expected = (Delaunay(ij).find_simplex(every) >= 0).reshape(70, 60) | mask
    np.testing.assert_array_equal(hull_mask(mask), expected)
    assert hull_cell_count(mask) == int(expected.sum())


def test_points_in_hull_of_scattered_points_and_of_a_segment():
    rng = np.random.default_rng(3)
    outer, query = rng.normal(size=(25, 2)) * 0.3, rng.normal(size=(400, 2)) * 0.4
    inside = points_in_hull(outer, query)
    np.testing.assert_array_equal(inside, Delaunay(outer).find_simplex(query) >= 0)
    assert 0 < inside.sum() < len(query)
    assert points_in_hull(outer[:, :1] @ np.ones((1, 2)), query) is None  # on one line: nothing enclosed
    corners = np.array([[0.0, 0.0], [1.0, 0.0], [1.0, 1.0], [0.0, 1.0]])
    on_edge_corner_and_beyond = np.array([[0.5, 0.0], [1.0, 1.0], [0.5, 1.0 + 1e-6]])
    assert points_in_hull(corners, on_edge_corner_and_beyond).tolist() == [True, True, False]


def test_label_sizes_equal_scipys_sums():
    labels, n = ndimage.label(np.random.default_rng(4).random((50, 40)) < 0.4)
    sizes = label_sizes(labels, n)
    np.testing.assert_array_equal(sizes, ndimage.sum_labels(np.ones_like(labels), labels, index=np.arange(1, n + 1)))
    assert sizes.dtype == np.float64 and len(label_sizes(np.zeros((3, 3), int), 0)) == 0
