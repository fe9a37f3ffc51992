"""The one robust spread every stage uses."""

from __future__ import annotations

import numpy as np


def robust_sigma(values: np.ndarray) -> float:
    """1.4826 x the median absolute deviation: a Gaussian's sigma, which a minority of outliers does not move."""
    v = np.asarray(values)
    return 1.4826 * float(np.median(np.abs(v - np.median(v))))
