"""A growing collection of Gaussian index sets with fast overlap queries.

Objects are stored as an inverted index: ``slots[g, k]`` is the k-th object that Gaussian g
belongs to (-1: empty). Overlap of a query set with every object is one pass over the query's
rows, O(|query| * memberships), independent of the number of objects.
"""

from __future__ import annotations

from typing import Any

import numba
import numpy as np
import numpy.typing as npt

I32 = npt.NDArray[np.int32]
I64 = npt.NDArray[np.int64]
Indices = npt.NDArray[np.integer[Any]]  # Gaussian indices (a mask's int32, an object's int64)


@numba.njit(cache=True, nogil=True)
def _overlaps(slots: I32, fill: I32, g: Indices, n_obj: int) -> I64:  # pragma: no cover - jit
    out = np.zeros(n_obj, np.int64)
    for i in range(g.shape[0]):
        r = g[i]
        for k in range(fill[r]):
            out[slots[r, k]] += 1
    return out


@numba.njit(cache=True, nogil=True, inline="always")
def _row_has(slots: I32, fill: I32, r: int, oid: int) -> bool:  # pragma: no cover - jit
    for k in range(fill[r]):
        if slots[r, k] == oid:
            return True
    return False


@numba.njit(cache=True, nogil=True)
def _add(slots: I32, fill: I32, g: Indices, oid: int) -> tuple[int, int]:  # pragma: no cover - jit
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
def _overlaps_supported(slots: I32, fill: I32, counts: I32, g: Indices, n_obj: int,  # pragma: no cover - jit
                        min_count: I64) -> I64:
    out = np.zeros(n_obj, np.int64)
    for i in range(g.shape[0]):
        r = g[i]
        for k in range(fill[r]):
            o = slots[r, k]
            if counts[r, k] >= min_count[o]:
                out[o] += 1
    return out


@numba.njit(cache=True, nogil=True)
def _count(slots: I32, fill: I32, counts: I32, g: Indices, oid: int) -> None:  # pragma: no cover - jit
    """One more mask of set oid holds each row of g (after _add put oid on them)."""
    for i in range(g.shape[0]):
        r = g[i]
        for k in range(fill[r]):
            if slots[r, k] == oid:
                counts[r, k] += 1
                break


@numba.njit(cache=True, nogil=True)
def _csr(slots: I32, fill: I32, n_obj: int) -> tuple[I64, I64]:  # pragma: no cover - jit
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
    """``counted``: also keep, per Gaussian and set, how many of the added index arrays (a set's
    masks) held it, for ``overlaps(..., min_count=)``."""

    def __init__(self, n_gaussians: int, width: int = 4, *, counted: bool = False):
        self.n = int(n_gaussians)
        # [N, K]: only slots[g, :fill[g]] is ever read, so new storage is left unwritten (its
        # pages are not touched until used: N x K is hundreds of MB at building size)
        self.slots = np.empty((self.n, max(int(width), 1)), np.int32)
        self.fill = np.zeros(self.n, np.int32)  # [N] used slots per Gaussian
        self.counts = np.zeros(self.slots.shape, np.int32) if counted else None  # [N, K] masks per slot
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
                if self.counts is not None:
                    _count(self.slots, self.fill, self.counts, g, int(oid))
                return
            grown = np.empty((self.n, 2 * self.slots.shape[1]), np.int32)
            grown[:, : self.slots.shape[1]] = self.slots
            self.slots = grown
            if self.counts is not None:
                counts = np.zeros(grown.shape, np.int32)
                counts[:, : self.counts.shape[1]] = self.counts
                self.counts = counts

    def overlaps(self, gaussians: np.ndarray, min_count: np.ndarray | None = None) -> I64:
        """[n_objects] int64: |gaussians ∩ set_i| for every set i; with ``min_count``
        ([n_objects], a counted bank) only the members that at least that many of set i's
        added arrays held count."""
        if gaussians.size == 0 or not self.sizes:
            return np.zeros(len(self.sizes), np.int64)
        g = np.ascontiguousarray(gaussians)
        if min_count is None:
            return _overlaps(self.slots, self.fill, g, len(self.sizes))
        if self.counts is None:
            raise ValueError("min_count needs a SetBank made with counted=True")
        return _overlaps_supported(self.slots, self.fill, self.counts, g, len(self.sizes),
                                   np.ascontiguousarray(min_count, np.int64))

    def sets(self) -> list[I64]:
        """Every set as a sorted int64 index array."""
        start, flat = _csr(self.slots, self.fill, len(self.sizes))
        return [flat[start[i]:start[i + 1]] for i in range(len(self.sizes))]
