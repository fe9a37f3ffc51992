"""The k-d tree the neighbourhood filters query."""

from __future__ import annotations

import numpy as np
from scipy.spatial import cKDTree

LEAF_SIZE = 32  #: points per leaf; with 20-64 neighbours per query, bigger leaves than scipy's 16 are faster


def kd_tree(points: np.ndarray) -> cKDTree:
    """A scipy k-d tree for many small neighbourhood queries over a road cloud.

    Leaves of 32 points and sliding-midpoint splits (``balanced_tree=False``) answer the filters'
    20-64-neighbour queries ~1.5x faster than scipy's defaults on 5 mm voxel clouds
    (benchmarks/PERFORMANCE.md); the answers are the same, the tree is only an index.
    """
    return cKDTree(points, leafsize=LEAF_SIZE, balanced_tree=False)


BLOCK = 4096  #: query points per block: the (block, k) answers stay small enough to be reused, not re-faulted


def nearest_in_blocks(tree: cKDTree, points: np.ndarray, k: int, *, bound: float = np.inf, block: int = BLOCK):
    """Yield (start, distances (B, k), indices (B, k)) of the k nearest tree points to each block of ``points``."""
    for start in range(0, len(points), block):
        dist, idx = tree.query(points[start : start + block], k=k, distance_upper_bound=bound)
        yield start, dist.reshape(-1, k), idx.reshape(-1, k)
