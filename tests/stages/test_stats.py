"""The median and robust sigma every stage uses, against numpy's."""

import numpy as np
import pytest

from manholescan._stats import median, robust_sigma


@pytest.mark.parametrize("dtype", [np.float64, np.float32])
def test_median_is_numpys_to_the_last_bit(dtype):
    rng = np.random.default_rng(0)
    for n in [*range(1, 40), 999, 1000, 4000]:
        for values in (rng.normal(size=n), rng.integers(0, 4, size=n)):  # and with ties
            v = values.astype(dtype)
            assert median(v) == float(np.median(v)), n
            assert robust_sigma(v) == 1.4826 * float(np.median(np.abs(v - np.median(v)))), n
    grid = rng.normal(size=(7, 6))
    assert median(grid) == float(np.median(grid))  # of all the values, as np.median's default


def test_median_of_nothing_is_nan():
    assert np.isnan(median(np.zeros(0)))
