"""The travel-distance rule's walking distances against brute-force geodesics on small grids."""

from __future__ import annotations

import heapq
import itertools

import numpy as np
import pytest

from splatscan.checks.walkable import _MOVES, geodesic


def _grids():
    rng = np.random.default_rng(7)
    out = []
    for k in range(6):
        nx, ny = int(rng.integers(6, 14)), int(rng.integers(6, 14))
        free = rng.random((nx, ny)) > 0.22
        if k == 0:  # a wall with one doorway: the way round is the only way
            free[:] = True
            free[nx // 2, :] = False
            free[nx // 2, ny - 2] = True
        out.append(free)
    return out


def _bellman_ford(free: np.ndarray, cell: float, src) -> np.ndarray:
    """Relax every edge of the same 16-neighbour graph until nothing changes (no heap)."""
    nx, ny = free.shape
    d = np.full(free.shape, np.inf)
    d[src] = 0.0
    changed = True
    while changed:
        changed = False
        for i, j in itertools.product(range(nx), range(ny)):
            if not free[i, j] or not np.isfinite(d[i, j]):
                continue
            for di, dj, via in _MOVES:
                a, b = i + di, j + dj
                if not (0 <= a < nx and 0 <= b < ny) or not free[a, b]:
                    continue
                if any(not (0 <= i + vi < nx and 0 <= j + vj < ny) or not free[i + vi, j + vj] for vi, vj in via):
                    continue
                nd = d[i, j] + cell * np.hypot(di, dj)
                if nd < d[a, b] - 1e-12:
                    d[a, b] = nd
                    changed = True
    return d


def _visible(free: np.ndarray, p, q) -> bool:
    """The straight segment between cell centres p and q stays inside free cells (sampled
    finely, with a margin so it never slips through a corner)."""
    n = int(np.ceil(np.hypot(q[0] - p[0], q[1] - p[1]) * 20)) + 2
    for t in np.linspace(0, 1, n):
        x, y = p[0] + t * (q[0] - p[0]) + 0.5, p[1] + t * (q[1] - p[1]) + 0.5
        for ex, ey in ((0.02, 0.02), (-0.02, 0.02), (0.02, -0.02), (-0.02, -0.02)):
            i, j = int(np.floor(x + ex)), int(np.floor(y + ey))
            if not (0 <= i < free.shape[0] and 0 <= j < free.shape[1]) or not free[i, j]:
                return False
    return True


def _euclidean_geodesic(free: np.ndarray, cell: float, src) -> np.ndarray:
    """Exact shortest paths through free space between cell centres: Dijkstra on the complete
    visibility graph (every pair of mutually visible cells)."""
    cells = [tuple(c) for c in np.argwhere(free)]
    d = {c: np.inf for c in cells}
    d[src] = 0.0
    heap = [(0.0, src)]
    done = set()
    while heap:
        dist, c = heapq.heappop(heap)
        if c in done:
            continue
        done.add(c)
        for q in cells:
            if q in done:
                continue
            nd = dist + cell * np.hypot(q[0] - c[0], q[1] - c[1])
            if nd < d[q] and _visible(free, c, q):
                d[q] = nd
                heapq.heappush(heap, (nd, q))
    out = np.full(free.shape, np.inf)
    for c, v in d.items():
        out[c] = v
    return out


@pytest.mark.parametrize("k", range(6))
def test_grid_distances_equal_brute_force_relaxation_of_the_same_graph(k):
    free = _grids()[k]
    src = tuple(np.argwhere(free)[0])
    ours = geodesic(free, 0.1, np.array([src]))
    brute = _bellman_ford(free, 0.1, src)
    assert np.array_equal(np.isfinite(ours), np.isfinite(brute))
    fin = np.isfinite(brute)
    assert np.allclose(ours[fin], brute[fin], atol=1e-9)


@pytest.mark.parametrize("k", range(3))
def test_grid_distances_are_within_three_percent_of_true_walking_distance(k):
    free = _grids()[k]
    src = tuple(np.argwhere(free)[len(np.argwhere(free)) // 3])
    ours = geodesic(free, 0.1, np.array([src]))
    exact = _euclidean_geodesic(free, 0.1, src)
    fin = np.isfinite(exact) & (exact > 0)
    assert np.isfinite(ours[fin]).all()
    ratio = ours[fin] / exact[fin]
    # never shorter than the true walking distance; at most 2.7 % (the 16-neighbour metric) longer,
    # plus a cell where the grid must step round a corner the straight line grazes
    assert ratio.min() >= 1 - 1e-9
    assert (ours[fin] <= exact[fin] * 1.027 + 0.1 + 1e-9).all()


def test_several_sources_give_the_distance_to_the_nearest():
    free = np.ones((30, 5), bool)
    d = geodesic(free, 0.5, np.array([[0, 2], [29, 2]]))
    assert d[0, 2] == 0 and d[29, 2] == 0
    assert d[15, 2] == pytest.approx(14 * 0.5)
    assert np.isinf(geodesic(free, 0.5, np.zeros((0, 2), np.int64))).all()


def test_a_wall_forces_the_way_round_through_its_doorway():
    free = np.ones((21, 11), bool)
    free[10, :] = False
    free[10, 9] = True  # the doorway
    d = geodesic(free, 1.0, np.array([[0, 0]]))
    straight = 20.0
    assert d[20, 0] > straight + 5  # round by the doorway, not through the wall
    free[10, 9] = False
    assert np.isinf(geodesic(free, 1.0, np.array([[0, 0]]))[20, 0])
