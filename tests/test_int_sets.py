"""The sorting set operations give exactly numpy's answers."""

import numpy as np
import pytest

from splatscan import int_sets


@pytest.mark.parametrize("dtype", [np.int32, np.int64])
def test_unique_and_union_equal_numpy(dtype):
    rng = np.random.default_rng(3)
    for n in (0, 1, 2, 17, 5000):
        a = rng.integers(0, max(n // 2, 1), n).astype(dtype)
        b = rng.integers(0, 40, n // 3).astype(dtype)
        u = int_sets.unique(a)
        assert u.dtype == a.dtype and np.array_equal(u, np.unique(a))
        assert np.array_equal(int_sets.union(a, b), np.union1d(a, b))


def test_unique_flattens_like_numpy():
    a = np.array([[3, 1], [3, 2]])
    assert np.array_equal(int_sets.unique(a), [1, 2, 3])
