"""Heights relative to the road plane (paper 4.1.2 eq. 6-8, and 4.1.4)."""

from __future__ import annotations

import numpy as np
from scipy import ndimage

from .._stats import median, robust_sigma
from ..segment.cells import bounding_window
from .planes import fit_height_plane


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
    """An object's top (robust method, step 10): the highest point of the plane through its core cells near its top quantile.

    Those are the cells within ``sigmas`` cell sigmas below ``top_quantile_m``; the cell sigma is the robust
    sigma of the core cells about their 5 x 5 median (the cells' own scatter, slopes removed; a 3 x 3
    median follows depth noise correlated over a cell or two and reads it low). On a flat top the 98th
    percentile of hundreds of noisy cell means stands about two sigmas above it; the cells within three
    sigmas below that are the top's. The top is a surface, not a level: a lump's top plane leans, and the
    object's height is its highest point, which the median of those cells lies below; a trimmed plane
    through them (``fit_height_plane``) read at its highest cell gives it, and on a flat top their mean.
    Never above the quantile; the median of the cells where they are too few for a plane.
    """
    win = bounding_window(core, 2)
    lv, inside = level[win], core[win]
    scatter = (lv - ndimage.median_filter(lv, size=5))[inside]
    top = inside & (lv >= top_quantile_m - sigmas * robust_sigma(scatter))
    values = lv[top]
    if len(values) == 0:
        return top_quantile_m
    ij = np.argwhere(top).astype(np.float64)
    plane = fit_height_plane(ij, values, np.ones(len(values))) if len(values) >= 6 else None
    highest = median(values) if plane is None else float(plane.at(ij).max())
    return min(highest, top_quantile_m)
