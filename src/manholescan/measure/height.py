"""Heights relative to the road plane (paper 4.1.2 eq. 6-8, and 4.1.4)."""

from __future__ import annotations

import numpy as np
from scipy import ndimage

from .._stats import robust_sigma
from ..segment.cells import bounding_window


def extreme_height_m(heights_m: np.ndarray) -> tuple[float, float, float]:
    """(height, highest, lowest): height = max(0, highest) + max(0, -lowest) of the given heights.

    This is the paper's "sum of the absolute values of the positive and negative extremes" (4.1.4),
    written so that a cluster lying wholly on one side of the plane is not counted twice. Used both for
    the structure height of all off-plane points (eq. 6-8) and for the height of a cover cluster.
    Empty input gives zeros.
    """
    h = np.asarray(heights_m, dtype=np.float64)
    if h.size == 0:
        return 0.0, 0.0, 0.0
    highest, lowest = float(h.max()), float(h.min())
    return max(0.0, highest) + max(0.0, -lowest), highest, lowest


def top_level(level: np.ndarray, core: np.ndarray, top_quantile_m: float, sigmas: float) -> float:
    """An object's top level (robust method, step 10): the median of its core cells near its top quantile.

    Those are the cells within ``sigmas`` cell sigmas below ``top_quantile_m``; the cell sigma is the robust
    sigma of the core cells about their 3 x 3 median (the cells' own scatter, slopes removed). On a flat
    top the 98th percentile of hundreds of noisy cell means stands about two sigmas above it; the cells
    within three sigmas below that are the top's, and their median is its level. Never above the quantile.
    """
    win = bounding_window(core, 1)
    scatter = (level[win] - ndimage.median_filter(level[win], size=3))[core[win]]
    values = level[win][core[win]]
    top = values[values >= top_quantile_m - sigmas * robust_sigma(scatter)]
    return min(float(np.median(top)), top_quantile_m) if len(top) else top_quantile_m
