"""Pre-processing filters of paper section 3.2: points in, points or a keep-mask out."""

from .median import median_filter
from .outliers import (
    Neighbourhoods,
    radius_outlier_mask,
    radius_outlier_mask_after,
    statistical_outlier_mask,
    statistical_outlier_scan,
)
from .voxel import voxel_downsample

__all__ = [
    "Neighbourhoods",
    "median_filter",
    "radius_outlier_mask",
    "radius_outlier_mask_after",
    "statistical_outlier_mask",
    "statistical_outlier_scan",
    "voxel_downsample",
]
