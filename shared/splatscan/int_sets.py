"""Sorted sets of integer ids (Gaussian indices) as numpy arrays, by sorting.

numpy 2.3+ answers a plain ``np.unique`` (and ``union1d``, ``intersect1d`` without
``assume_unique``) through a hash table that is 15-18x slower than sorting on the codebook's
arrays of hundreds of thousands of Gaussian indices (0.99 s against 0.055 s for 700k int64 on
this project's 2-core machines, numpy 2.4.6). These give the same arrays as those calls.
"""

from __future__ import annotations

import numpy as np


def unique(values: np.ndarray) -> np.ndarray:
    """``np.unique(values)``: the sorted distinct values, same dtype."""
    out = np.sort(np.ravel(values))
    if out.size > 1:
        out = out[np.concatenate(([True], out[1:] != out[:-1]))]
    return out


def union(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """``np.union1d(a, b)``."""
    return unique(np.concatenate((np.ravel(a), np.ravel(b))))
