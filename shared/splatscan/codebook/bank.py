"""A growing collection of Gaussian index sets with fast overlap queries.

Objects are stored as an inverted index: ``slots[g, k]`` is the k-th object that Gaussian g
belongs to (-1: empty). Overlap of a query set with every object is one pass over the query's
rows, O(|query| * memberships), independent of the number of objects.
"""

from __future__ import annotations

import numba
import numpy as np


@numba.njit(cache=True, nogil=True)
def _overlaps(slots, fill, g, n_obj):  # pragma: no cover - jit
    out = np.zeros(n_obj, np.int64)
    for i in range(g.shape[0]):
        r = g[i]
        for k in range(fill[r]):
            out[slots[r, k]] += 1
    return out


@numba.njit(cache=True, nogil=True, inline="always")
def _row_has(slots, fill, r, oid):  # pragma: no cover - jit
    for k in range(fill[r]):
        if slots[r, k] == oid:
            return True
    return False


@numba.njit(cache=True, nogil=True)
def _add(slots, fill, g, oid):  # pragma: no cover - jit
    """Add oid to the rows of g lacking it; returns (added, -1) or (0, row needing more width)."""
    width = slots.shape[1]
    for i in range(g.shape[0]):
        r = g[i]
        if fill[r] >= width and not _row_has(slots, fill, r, oid):
            return 0, r
    added = 0
    for i in range(g.shape[0]):
        r = g[i]
        if not _row_has(slots, fill, r, oid):
            slots[r, fill[r]] = oid
            fill[r] += 1
            added += 1
    return added, -1


@numba.njit(cache=True, nogil=True)
def _csr(slots, fill, n_obj):  # pragma: no cover - jit
    counts = np.zeros(n_obj + 1, np.int64)
    for r in range(fill.shape[0]):
        for k in range(fill[r]):
            counts[slots[r, k] + 1] += 1
    start = np.cumsum(counts)
    pos = start[:-1].copy()
    out = np.empty(start[-1], np.int64)
    for r in range(fill.shape[0]):  # rows ascending, so every set comes out sorted
        for k in range(fill[r]):
            o = slots[r, k]
            out[pos[o]] = r
            pos[o] += 1
    return start, out


class SetBank:
    def __init__(self, n_gaussians: int, width: int = 4):
        self.n = int(n_gaussians)
        self.slots = np.full((self.n, max(int(width), 1)), -1, np.int32)  # [N, K]
        self.fill = np.zeros(self.n, np.int32)  # [N] used slots per Gaussian
        self.sizes: list[int] = []  # |set| per object

    def __len__(self) -> int:
        return len(self.sizes)

    def new(self, gaussians: np.ndarray) -> int:
        """Add a new set (unique indices); returns its id."""
        oid = len(self.sizes)
        self.sizes.append(0)
        self.add(oid, gaussians)
        return oid

    def add(self, oid: int, gaussians: np.ndarray) -> None:
        """Union ``gaussians`` (unique indices) into set ``oid``."""
        g = np.ascontiguousarray(gaussians)
        if g.size == 0:
            return
        while True:
            added, full_row = _add(self.slots, self.fill, g, int(oid))
            if full_row < 0:
                self.sizes[oid] += int(added)
                return
            grown = np.full((self.n, 2 * self.slots.shape[1]), -1, np.int32)
            grown[:, : self.slots.shape[1]] = self.slots
            self.slots = grown

    def overlaps(self, gaussians: np.ndarray) -> np.ndarray:
        """[n_objects] int64: |gaussians ∩ set_i| for every set i."""
        if gaussians.size == 0 or not self.sizes:
            return np.zeros(len(self.sizes), np.int64)
        return _overlaps(self.slots, self.fill, np.ascontiguousarray(gaussians), len(self.sizes))

    def sets(self) -> list[np.ndarray]:
        """Every set as a sorted int64 index array."""
        start, flat = _csr(self.slots, self.fill, len(self.sizes))
        return [flat[start[i]:start[i + 1]] for i in range(len(self.sizes))]
