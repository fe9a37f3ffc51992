"""Road-plane segmentation and clustering (paper 4.1.2-4.1.3)."""

from .clusters import dbscan, euclidean_clusters, small_cluster_mask
from .plane import Plane, fit_plane_lstsq, orient_up, plane_frame, ransac_plane, to_plane_frame

__all__ = [
    "Plane", "dbscan", "euclidean_clusters", "fit_plane_lstsq", "orient_up", "plane_frame",
    "ransac_plane", "small_cluster_mask", "to_plane_frame",
]
