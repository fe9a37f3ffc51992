"""Outlier filters that mark points: statistical (paper 3.2.3, eq. 4) and radius (paper 3.2.4)."""

from __future__ import annotations

import numpy as np

from .._checks import check_points
from ._tree import kd_tree, nearest_in_blocks


def statistical_outlier_mask(points: np.ndarray, *, k: int = 20, multiplier: float = 1.817) -> np.ndarray:
    """True for points whose mean distance to their k nearest neighbours is at most mu + multiplier * sigma (3.2.3).

    mu and sigma are the mean and standard deviation of that mean distance over the whole cloud, as in
    PCL's StatisticalOutlierRemoval; only unusually isolated points (the upper tail) are outliers.
    Cost: one (k+1)-nearest query.
    """
    pts = check_points(points, minimum=k + 1, stage="statistical filter")
    mean_distance = np.empty(len(pts))
    for start, dist, _ in nearest_in_blocks(kd_tree(pts), pts, k + 1):
        mean_distance[start : start + len(dist)] = dist[:, 1:].mean(axis=1)
    mu, sigma = mean_distance.mean(), mean_distance.std()
    return mean_distance <= mu + multiplier * sigma


def radius_outlier_mask(points: np.ndarray, *, radius_m: float, min_neighbours: int) -> np.ndarray:
    """True for points with at least ``min_neighbours`` other points within ``radius_m`` (3.2.4).

    Cost: one (min_neighbours + 1)-nearest query bounded at the radius: a point passes when its
    (min_neighbours + 1)-th nearest point (itself first) lies within ``radius_m`` -- the same test as
    counting the whole ball, without visiting the rest of it.
    """
    pts = check_points(points)
    if len(pts) == 0:
        return np.zeros(0, dtype=bool)
    k = min_neighbours + 1
    if len(pts) < k:
        return np.zeros(len(pts), dtype=bool)
    keep = np.empty(len(pts), dtype=bool)
    # the bound is exclusive: one step above radius_m, so a neighbour at exactly radius_m counts, as in a ball
    for start, dist, _ in nearest_in_blocks(kd_tree(pts), pts, k, bound=np.nextafter(radius_m, np.inf)):
        keep[start : start + len(dist)] = dist[:, -1] <= radius_m
    return keep
