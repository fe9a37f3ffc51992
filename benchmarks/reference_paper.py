"""A straightforward reference of the paper's pipeline: the stages as first written, scikit-learn's DBSCAN.

This is ``manholescan.methods.paper.run_paper`` with three stages swapped for their first, plain versions:

* clustering with ``sklearn.cluster.DBSCAN(eps=cover_diameter_m * dbscan_eps_fraction,
  min_samples=dbscan_min_points)`` on every off-plane point, instead of the grid DBSCAN of
  ``manholescan.segment.clusters.dbscan``. With the paper's eps (a third of a 70 cm cover, ~23 cm) on
  5 mm voxels every neighbourhood holds thousands of points, so scikit-learn materialises tens of
  millions of neighbour indices: it can take seconds and gigabytes per frame;
* the median filter as first written: scipy's default k-d tree, one (N, k, 3) gather of the neighbours
  and a sort, instead of per-axis gathers into one buffer on a tree built for these queries;
* the radius filter as first written: the size of each point's whole ball (``query_ball_point``) of
  the points the statistical filter keeps, instead of reading the statistical filter's neighbour lists.

Everything else (voxel grid, statistical filter, RANSAC, small clusters, sector fit, decision) is
``run_paper`` itself. ``benchmarks/bench_frame.py`` runs it beside ``--method paper`` to measure the
speed-up as a ratio on the same frames and to check that both give the same decisions.
"""

from __future__ import annotations

import numpy as np
from scipy.spatial import cKDTree

from manholescan.config import Config
from manholescan.io import Cloud
from manholescan.methods.paper import run_paper
from manholescan.methods.result import MethodResult
from manholescan.pipeline import inspect_cloud
from manholescan.report.model import Inspection


def sklearn_dbscan(points: np.ndarray, *, eps_m: float, min_points: int) -> np.ndarray:
    """scikit-learn's DBSCAN label per point (-1 noise), clusters numbered in order of discovery."""
    from sklearn.cluster import DBSCAN

    if len(points) == 0:
        return np.zeros(0, dtype=np.int64)
    return DBSCAN(eps=eps_m, min_samples=min_points).fit(points).labels_.astype(np.int64)


def median_filter_first(points: np.ndarray, radius_m: float, *, max_neighbours: int = 64) -> np.ndarray:
    """The spherical median filter (eq. 1-3) as first written: k nearest within the radius, gathered and sorted."""
    pts = np.asarray(points, dtype=np.float64)
    if len(pts) == 0:
        return pts.copy()
    k = min(max_neighbours, len(pts))
    tree = cKDTree(pts)
    out = np.empty_like(pts)
    block = 50_000
    for start in range(0, len(pts), block):
        chunk = pts[start : start + block]
        dist, idx = tree.query(chunk, k=k, distance_upper_bound=radius_m)
        dist, idx = dist.reshape(len(chunk), k), idx.reshape(len(chunk), k)
        inside = dist < radius_m
        neighbours = pts[np.where(inside, idx, 0)]
        neighbours[~inside] = np.inf
        neighbours.sort(axis=1)
        count = inside.sum(axis=1)
        lo = ((count - 1) // 2)[:, None, None].repeat(3, axis=2)
        hi = (count // 2)[:, None, None].repeat(3, axis=2)
        low = np.take_along_axis(neighbours, lo, axis=1)[:, 0]
        high = np.take_along_axis(neighbours, hi, axis=1)[:, 0]
        out[start : start + block] = 0.5 * (low + high)
    return out


def radius_mask_first(points: np.ndarray, *, radius_m: float, min_neighbours: int) -> np.ndarray:
    """The radius filter (3.2.4) as first written: count every point's whole ball."""
    pts = np.asarray(points, dtype=np.float64)
    if len(pts) == 0:
        return np.zeros(0, dtype=bool)
    counts = cKDTree(pts).query_ball_point(pts, r=radius_m, return_length=True)
    return counts - 1 >= min_neighbours


def run_reference(points: np.ndarray, cfg: Config, *, z_up: bool = False) -> MethodResult:
    """``--method paper`` with the first-written median and radius filters and scikit-learn's DBSCAN."""
    return run_paper(points, cfg, z_up=z_up, clusterer=sklearn_dbscan, median=median_filter_first,
                     radius=radius_mask_first)


def inspect_cloud_reference(cloud: Cloud, config: Config | None = None) -> Inspection:
    """``manholescan.pipeline.inspect_cloud`` with the reference pipeline (report ``method`` is "paper")."""
    return inspect_cloud(cloud, (config or Config()).replace(method="paper"), runner=run_reference)
