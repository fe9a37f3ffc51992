"""Outlier filters that mark points: statistical (paper 3.2.3, eq. 4) and radius (paper 3.2.4)."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy.spatial import cKDTree

from .._checks import check_points
from ._tree import kd_tree, nearest_in_blocks


@dataclass(frozen=True)
class Neighbourhoods:
    """Every point's k+1 nearest points (itself among them), as the statistical filter found them."""

    index: np.ndarray  #: (N, k+1) indices of the nearest points, nearest first
    within: np.ndarray  #: (N, k+1) True where that point lies within ``radius_m``
    radius_m: float


def statistical_outlier_mask(points: np.ndarray, *, k: int = 20, multiplier: float = 1.817) -> np.ndarray:
    """True for points whose mean distance to their k nearest neighbours is at most mu + multiplier * sigma (3.2.3).

    mu and sigma are the mean and standard deviation of that mean distance over the whole cloud, as in
    PCL's StatisticalOutlierRemoval; only unusually isolated points (the upper tail) are outliers.
    Cost: one (k+1)-nearest query.
    """
    return _statistical_scan(points, k, multiplier, None)[0]


def statistical_outlier_scan(
    points: np.ndarray, *, k: int, multiplier: float, radius_m: float
) -> tuple[np.ndarray, Neighbourhoods]:
    """The statistical filter's keep-mask (3.2.3), and the neighbourhoods it read, marked within ``radius_m``.

    The neighbourhoods let ``radius_outlier_mask_after`` run the radius filter (3.2.4) without a query of
    its own. Cost: one (k+1)-nearest query; memory (N, k+1) indices and flags.
    """
    return _statistical_scan(points, k, multiplier, radius_m)


def _statistical_scan(points: np.ndarray, k: int, multiplier: float, radius_m: float | None):
    """The statistical filter's keep-mask and, when ``radius_m`` is given, the neighbourhoods it read (else None)."""
    pts = check_points(points, minimum=k + 1, stage="statistical filter")
    mean_distance = np.empty(len(pts))
    lists = radius_m is not None
    index = np.empty((len(pts), k + 1) if lists else (0, 0), dtype=np.int32 if len(pts) < 2**31 else np.int64)
    within = np.empty(index.shape, dtype=bool)
    for start, dist, idx in nearest_in_blocks(kd_tree(pts), pts, k + 1):
        stop = start + len(dist)
        mean_distance[start:stop] = dist[:, 1:].mean(axis=1)
        if lists:
            index[start:stop] = idx
            np.less_equal(dist, radius_m, out=within[start:stop])
    keep = mean_distance <= mean_distance.mean() + multiplier * mean_distance.std()
    return keep, (Neighbourhoods(index, within, radius_m) if lists else None)


def radius_outlier_mask(points: np.ndarray, *, radius_m: float, min_neighbours: int) -> np.ndarray:
    """True for points with at least ``min_neighbours`` other points within ``radius_m`` (3.2.4).

    Cost: one (min_neighbours + 1)-nearest query bounded at the radius: a point passes when its
    (min_neighbours + 1)-th nearest point (itself first) lies within ``radius_m`` -- the same test as
    counting the whole ball, without visiting the rest of it.
    """
    pts = check_points(points)
    if len(pts) < min_neighbours + 1:  # too few points for any to pass (the empty cloud too)
        return np.zeros(len(pts), dtype=bool)
    return _enough_within(kd_tree(pts), pts, radius_m, min_neighbours)


def _enough_within(tree: cKDTree, queries: np.ndarray, radius_m: float, min_neighbours: int) -> np.ndarray:
    """True for each query point, itself in the tree, with ``min_neighbours`` other tree points within ``radius_m``."""
    k = min_neighbours + 1
    keep = np.empty(len(queries), dtype=bool)
    # the bound is exclusive: one step above radius_m, so a neighbour at exactly radius_m counts, as in a ball
    for start, dist, _ in nearest_in_blocks(tree, queries, k, bound=np.nextafter(radius_m, np.inf)):
        keep[start : start + len(dist)] = dist[:, -1] <= radius_m
    return keep


def radius_outlier_mask_after(
    points: np.ndarray, kept: np.ndarray, near: Neighbourhoods, *, min_neighbours: int
) -> np.ndarray:
    """The radius filter (3.2.4) over the points ``kept`` by the statistical filter, from its neighbourhoods.

    The same mask as ``radius_outlier_mask(points[kept], ...)``, spread back over all points (False where
    not kept). A kept point with ``min_neighbours`` other kept points within the radius in its list passes;
    one whose list ends beyond the radius has its whole ball in the list, so it fails. Only the rest (a list
    all within the radius, too few of it kept: next to removed points) is asked again, of a tree of the
    kept points. Cost: a gather of (N, k+1) flags, and that second query only when such points exist.
    """
    pts = check_points(points)
    passes = kept & (np.count_nonzero(near.within & kept[near.index], axis=1) >= min_neighbours + 1)
    unsure = np.flatnonzero(kept & ~passes & near.within[:, -1])  # the ball may reach past the list
    if len(unsure) and np.count_nonzero(kept) >= min_neighbours + 1:
        passes[unsure] = _enough_within(kd_tree(pts[kept]), pts[unsure], near.radius_m, min_neighbours)
    return passes
