"""The paper's pipeline, step by step (Lin et al. 2024, Fig. 2): filters, RANSAC, gate, DBSCAN, SF."""

from __future__ import annotations

import numpy as np

from .. import labels as L
from ..config import Config
from ..errors import InputError
from ..detect import rim_points_mask, sector_fit
from ..filters import (
    median_filter,
    radius_outlier_mask_after,
    statistical_outlier_mask,
    statistical_outlier_scan,
    voxel_downsample,
)
from ..measure import extreme_height_m
from ..segment import dbscan, orient_up, plane_frame, ransac_plane, small_cluster_mask, to_plane_frame
from ..segment.plane import require_road
from .result import FoundObject, MethodResult, Stopwatch


def classify_cluster(plane_xyz: np.ndarray, index: np.ndarray, cfg: Config) -> FoundObject:
    """Sector-fit one cluster's rim and call it a cover when R' is in the cover radius range (4.1.4)."""
    pts = plane_xyz[index]
    height, highest, lowest = extreme_height_m(pts[:, 2])
    cell = 2.0 * cfg.voxel_size_m
    rim = pts[rim_points_mask(pts, cell_m=cell)]
    if len(rim) < 3:
        return FoundObject(index, "other", height, highest, lowest, pts.mean(axis=0))
    fit = sector_fit(
        pts, rim=rim, gamma_m=cfg.sf_gamma_m, max_iterations=cfg.sf_max_iterations, tolerance_m=cfg.sf_rim_tolerance_m
    )
    is_cover = cfg.cover_radius_min_m <= fit.radius_m <= cfg.cover_radius_max_m
    kind = "manhole_cover" if is_cover else "other"
    return FoundObject(
        index, kind, height, highest, lowest, fit.centre, fit.radius_m, fit.iterations, fit.converged, shape="circle"
    )


def decide(structure_height_m: float, clusters: list[FoundObject], cfg: Config) -> tuple[str, str, float]:
    """(status, anomaly type, height): the gate, then the cover cluster, else the tallest other (4.1.1, 4.2.2)."""
    if structure_height_m <= cfg.gate_height_m or not clusters:
        status = "abnormal" if structure_height_m > cfg.abnormal_height_m else "normal"
        return status, "none" if status == "normal" else "other", structure_height_m
    covers = [c for c in clusters if c.type == "manhole_cover"]
    if covers:
        cover = max(covers, key=lambda c: len(c.index))
        status = "abnormal" if cover.height_m > cfg.abnormal_height_m else "normal"
        return status, "manhole_cover", cover.height_m
    tallest = max(clusters, key=lambda c: c.height_m)
    status = "abnormal" if tallest.height_m > cfg.abnormal_height_m else "normal"
    return status, "other", tallest.height_m


def run_paper(points: np.ndarray, cfg: Config, *, z_up: bool = False, clusterer=dbscan, median=median_filter,
              radius=None) -> MethodResult:
    """Run the paper's pipeline on an (N, 3) cloud in metres (recentred); raises InputError on unusable input.

    ``clusterer(points, eps_m=, min_points=)`` and ``median(points, radius_m)`` are the DBSCAN and median
    filter used; ``radius(points, radius_m=, min_neighbours=)``, when given, is the radius filter, run on the
    points the statistical filter keeps (by default it reads the statistical filter's neighbourhoods instead
    of a query of its own). benchmarks/reference_paper.py passes straightforward versions, to measure ours
    against them.
    """
    watch, counts = Stopwatch(), {"input": len(points)}
    rng = np.random.default_rng(cfg.seed)
    with watch.stage("voxel"):
        pts, _ = voxel_downsample(points, cfg.voxel_size_m)
    counts["voxel"] = len(pts)
    with watch.stage("median"):
        pts = median(pts, cfg.median_radius_m)
    label = np.full(len(pts), L.UNCLASSIFIED, dtype=np.uint8)
    with watch.stage("statistical"):
        if radius is None:
            keep, near = statistical_outlier_scan(
                pts, k=cfg.sor_k, multiplier=cfg.sor_multiplier, radius_m=cfg.radius_filter_radius_m
            )
        else:
            keep = statistical_outlier_mask(pts, k=cfg.sor_k, multiplier=cfg.sor_multiplier)
    counts["statistical"] = int(keep.sum())
    with watch.stage("radius"):
        if radius is None:
            keep = radius_outlier_mask_after(pts, keep, near, min_neighbours=cfg.radius_filter_min_neighbours)
        else:
            kept = np.flatnonzero(keep)
            keep[kept] = radius(
                pts[kept], radius_m=cfg.radius_filter_radius_m, min_neighbours=cfg.radius_filter_min_neighbours
            )
    counts["radius"] = int(keep.sum())
    label[~keep] = L.LOW_NOISE
    kept = np.flatnonzero(keep)
    if len(kept) < max(cfg.ransac_sample_size, cfg.sor_k + 1):
        raise InputError(
            f"no road plane found: the outlier filters left {len(kept)} of {len(pts)} points (is this a surface?)"
        )
    with watch.stage("ransac"):
        plane, inliers = ransac_plane(
            pts[kept], threshold_m=cfg.ransac_threshold_m, sample_size=cfg.ransac_sample_size,
            max_iterations=cfg.ransac_max_iterations, confidence=cfg.ransac_confidence, rng=rng,
        )
        fraction = float(inliers.mean())
        require_road(fraction, cfg.min_road_fraction)
        up = cfg.up if cfg.up != "auto" else ("z" if z_up else "sensor")
        plane = orient_up(plane, up=up)
        rotation, translation = plane_frame(plane, pts[kept][inliers].mean(axis=0))
        plane_xyz = to_plane_frame(pts, rotation, translation)
    label[kept[inliers]] = L.ROAD_SURFACE
    counts["road"] = int(inliers.sum())
    with watch.stage("small_clusters"):
        off = kept[~inliers]
        big = small_cluster_mask(plane_xyz[off], tolerance_m=cfg.cluster_tolerance_m, min_points=cfg.min_cluster_points)
        label[off[~big]] = L.LOW_NOISE
        off = off[big]
    counts["off_plane"] = len(off)
    structure_height, _, _ = extreme_height_m(plane_xyz[off, 2])
    clusters: list[FoundObject] = []
    if structure_height > cfg.gate_height_m:
        with watch.stage("dbscan"):
            cluster_id = clusterer(plane_xyz[off], eps_m=cfg.dbscan_eps_m, min_points=cfg.dbscan_min_points)
        with watch.stage("sector_fit"):
            for cid in range(int(cluster_id.max()) + 1):
                clusters.append(classify_cluster(plane_xyz, off[cluster_id == cid], cfg))
        counts["clusters"] = len(clusters)
    for c in clusters:
        label[c.index] = L.MANHOLE_COVER if c.type == "manhole_cover" else L.OTHER_OBJECT
    status, kind, height = decide(structure_height, clusters, cfg)
    return MethodResult(
        points=pts, label=label, plane_xyz=plane_xyz, normal=plane.normal, offset=plane.offset,
        inlier_fraction=fraction, rotation=rotation, translation=translation,
        structure_height_m=structure_height, objects=clusters, status=status, anomaly_type=kind,
        height_m=height, counts=counts, timings_ms=watch.ms,
    )
