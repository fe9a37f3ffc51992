"""Spherical median filter (paper 3.2.2, eq. 1-3)."""

from __future__ import annotations

import numpy as np

from .._checks import check_points
from ._tree import BLOCK, kd_tree, nearest_in_blocks


def median_filter(points: np.ndarray, radius_m: float, *, max_neighbours: int = 64, block: int = BLOCK) -> np.ndarray:
    """Replace each point by the per-axis median of the points in the open sphere of ``radius_m`` (eq. 1-3).

    The sphere includes the point itself. At most ``max_neighbours`` nearest points enter the median
    (on the paper's 0.5 cm voxels a 1.5 cm sphere holds ~50, so a few rows in a hundred are cut to their
    64 nearest). Cost: one k-nearest query per point, then per axis a gather of the neighbours'
    coordinate and a sort of each row, in blocks of ``block`` points (memory block x max_neighbours).
    """
    pts = check_points(points)
    if len(pts) == 0:
        return pts.copy()
    k = min(max_neighbours, len(pts))
    columns = [np.ascontiguousarray(pts[:, axis]) for axis in range(3)]
    out = np.empty_like(pts)
    for start, dist, idx in nearest_in_blocks(kd_tree(pts), pts, k, bound=radius_m, block=block):
        outside = dist >= radius_m
        idx[outside] = 0  # missing neighbours (index N) read any point, then become +inf
        count = k - outside.sum(axis=1)
        rows = np.arange(len(idx))
        lo, hi = (count - 1) // 2, count // 2
        values = np.empty(idx.shape)  # one buffer for the three axes
        for axis, column in enumerate(columns):
            np.take(column, idx, out=values, mode="clip")  # indices are valid: "clip" skips the bounds pass
            values[outside] = np.inf
            values.sort(axis=1)
            out[start : start + len(idx), axis] = 0.5 * (values[rows, lo] + values[rows, hi])
    return out
