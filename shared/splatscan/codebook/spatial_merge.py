"""Step 2D: spatial merging of codebook objects whose Gaussians overlap both ways."""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np
import numpy.typing as npt
from scipy.sparse import coo_matrix, csr_matrix
from scipy.sparse.csgraph import connected_components

from splatscan import int_sets
from splatscan.codebook.objects import CodebookObject
from splatscan.codebook.separation import conflicting_objects

LINKAGES = ("group", "single")


def _intersections(objects: Sequence[CodebookObject], n_gaussians: int,
                   cells: np.ndarray | None = None) -> tuple[npt.NDArray[np.int64], coo_matrix]:
    """([n] Gaussian counts, the [n, n] intersection sizes as COO) of the objects; with
    ``cells`` ([N] int64 cell of each Gaussian, ``gaussian_cells``) counts of the cells their
    Gaussians occupy instead."""
    n = len(objects)
    sets = [o.gaussians for o in objects] if cells is None else [int_sets.unique(cells[o.gaussians]) for o in objects]
    width = n_gaussians if cells is None else (int(cells.max()) + 1 if cells.size else 1)
    sizes = np.array([g.size for g in sets], np.int64)
    rows = np.repeat(np.arange(n), sizes)
    cols = np.concatenate(sets) if n else np.zeros(0, np.int64)
    member = csr_matrix((np.ones(rows.size, np.int32), (rows, cols)), shape=(n, width))
    return sizes, (member @ member.T).tocoo()


def gaussian_cells(means: np.ndarray, size: float) -> npt.NDArray[np.int64]:
    """[N] int64: the cubic cell of edge ``size`` (metres) each Gaussian's centre lies in. Two
    views of one surface select different Gaussians of it (a doubled surface, densified
    copies) that share cells."""
    q: npt.NDArray[np.int64] = np.floor((means - means.min(axis=0)) / size).astype(np.int64)
    dims = q.max(axis=0) + 1
    cells: npt.NDArray[np.int64] = (q[:, 0] * dims[1] + q[:, 1]) * dims[2] + q[:, 2]
    return cells


def overlap_edges(objects: Sequence[CodebookObject], n_gaussians: int, *,
                  tau_spatial: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Edges (a, b, strength), a < b, where |A∩B|/|A| > tau and |A∩B|/|B| > tau; strength is
    the smaller of the two ratios."""
    sizes, inter = _intersections(objects, n_gaussians)
    a, b, i = inter.row, inter.col, inter.data.astype(np.float64)
    ok = (a < b) & (i > tau_spatial * sizes[a]) & (i > tau_spatial * sizes[b])
    a, b, i = a[ok], b[ok], i[ok]
    return a, b, np.minimum(i / sizes[a], i / sizes[b])


def _joined(objects: Sequence[CodebookObject], groups: Sequence[tuple[int, list[int]]]) -> list[CodebookObject]:
    """One object per (label source, members) group: a lone member as it is, else the union of
    the members' Gaussians and masks under the label source's label (2F votes it later)."""
    out = []
    for head, members in groups:
        if len(members) == 1:
            o = objects[members[0]]
            out.append(CodebookObject(o.label, list(o.masks), o.gaussians, dict(o.label_scores), o.confidence))
            continue
        masks = sorted(m for i in members for m in objects[i].masks)
        gs = int_sets.unique(np.concatenate([objects[i].gaussians for i in members]))
        out.append(CodebookObject(objects[head].label, masks, gs))
    return out


def spatial_merge(objects: Sequence[CodebookObject], n_gaussians: int, *, tau_spatial: float = 0.3,
                  separate: Sequence[np.ndarray] | None = None, linkage: str = "group") -> list[CodebookObject]:
    """Merge the objects joined by the overlap graph into one object each (union of the
    Gaussians, all masks). Labels are not considered here (2F votes them afterwards); a
    merged object keeps the label of its earliest member until then.

    ``linkage``: "single" (the paper) merges each connected component of the graph, so one
    object overlapping two others (a false-positive mask's object lying across a cupboard and
    the oven in it) chains them together; "group" takes the edges strongest first and joins
    two groups only when the groups themselves, their Gaussians pooled, still overlap both
    ways above tau_spatial. With ``separate`` (``separation.separate_masks``), an edge is
    also skipped when it would join objects holding separate masks of one view."""
    if linkage not in LINKAGES:
        raise ValueError(f"linkage {linkage!r}: choose one of {LINKAGES}")
    if not objects:
        return []
    n = len(objects)
    a, b, strength = overlap_edges(objects, n_gaussians, tau_spatial=tau_spatial)
    if separate is None and linkage == "single":
        graph = csr_matrix((np.ones(a.size, np.int8), (a, b)), shape=(n, n))
        _, comp = connected_components(graph, directed=False)
    else:
        conflicts = set() if separate is None else conflicting_objects([o.masks for o in objects], separate)
        members = [o.gaussians for o in objects] if linkage == "group" else None
        comp = _constrained_components(n, a, b, strength, conflicts, members, tau_spatial)
    groups: dict[int, list[int]] = {}
    for i, c in enumerate(comp):  # in object order, so merged ids follow creation order
        groups.setdefault(int(c), []).append(i)
    return _joined(objects, [(members[0], members) for members in groups.values()])


def _constrained_components(n: int, a: np.ndarray, b: np.ndarray, strength: np.ndarray,
                            conflicts: set[tuple[int, int]], gaussians: Sequence[np.ndarray] | None = None,
                            tau: float = 0.0) -> np.ndarray:
    """Union-find over the edges, strongest first, never joining two groups in conflict; with
    ``gaussians`` (each object's sorted ids) only groups whose pooled Gaussians overlap both
    ways above ``tau``."""
    parent = np.arange(n)
    apart: dict[int, set[int]] = {}
    for x, y in conflicts:
        apart.setdefault(x, set()).add(y)
        apart.setdefault(y, set()).add(x)
    pooled = {i: g for i, g in enumerate(gaussians)} if gaussians is not None else None

    def root(x: int) -> int:
        while parent[x] != x:
            parent[x] = parent[parent[x]]
            x = parent[x]
        return int(x)

    for k in np.argsort(-strength, kind="stable"):
        ra, rb = root(int(a[k])), root(int(b[k]))
        if ra == rb or rb in apart.get(ra, ()):
            continue
        if pooled is not None:
            ga, gb = pooled[ra], pooled[rb]
            shared = np.intersect1d(ga, gb, assume_unique=True).size
            if not (shared > tau * ga.size and shared > tau * gb.size):
                continue
            pooled[ra] = int_sets.union(ga, gb)
            del pooled[rb]
        parent[rb] = ra
        merged = apart.pop(rb, set())
        for other in merged:  # rb's conflicts now belong to ra
            apart[other].discard(rb)
            apart[other].add(ra)
        apart.setdefault(ra, set()).update(merged)
    return np.array([root(i) for i in range(n)])


def absorb_subsumed(objects: Sequence[CodebookObject], n_gaussians: int, apart: Sequence[np.ndarray], *,
                    share: float = 0.5, support: float = 0.25, same_label_share: float = 0.0,
                    cells: np.ndarray | None = None) -> list[CodebookObject]:
    """Ours, after 2E: fold into a container each object that is one of its label-confused views.

    2D merges only objects that overlap both ways, so an object made of the few views in which
    the detector gave a telephone another label ("headphones") stays apart when it covers only
    part of the telephone's Gaussians. Object B goes into object A when more than ``share`` of
    B's Gaussians are A's, B has at most ``support`` times A's masks (and at least 2: single
    masks are 3A's to drop), and no view holds separate masks of both (``apart``:
    ``separation.separate_masks(..., same_label=False)``): a keyboard on a desk is detected
    beside it in some view, a relabelled view of the desk never is.

    ``same_label_share`` (0 = off): B also goes into A, whatever their views and masks (B at
    most as many as A), when both have one label and more than this share of B is A's: a door
    the detector boxed twice in one view (whole, and its lower half) became two objects in
    2B, which are one door; two things of one label do not lie inside each other."""
    n = len(objects)
    if n < 2:
        return list(objects)
    sizes, inter = _intersections(objects, n_gaussians, cells)
    n_masks = np.array([len(o.masks) for o in objects], np.int64)
    conflicts = conflicting_objects([o.masks for o in objects], apart)
    best: dict[int, tuple[float, int, int]] = {}  # inner -> (share, container's masks, -container)
    for a, b, i in zip(inter.row.tolist(), inter.col.tolist(), inter.data.tolist(), strict=False):  # b inside a
        if a == b or sizes[b] == 0 or n_masks[b] < 2:
            continue
        s = i / sizes[b]
        twin = (same_label_share > 0 and s > same_label_share and objects[a].label == objects[b].label
                and (n_masks[b], b) < (n_masks[a], a))
        if twin or (s > share and n_masks[b] <= support * n_masks[a] and (min(a, b), max(a, b)) not in conflicts):
            best[b] = max(best.get(b, (-1.0, 0, 0)), (s, int(n_masks[a]), -a))
    target = {b: -key[2] for b, key in best.items()}

    def container(x: int) -> int:
        while x in target:  # B in A in C ends at C; a container has 4x its inner's masks: no cycles
            x = target[x]
        return x

    groups: dict[int, list[int]] = {}
    for i in range(n):
        groups.setdefault(container(i), []).append(i)
    return _joined(objects, sorted(groups.items(), key=lambda kv: kv[1][0]))  # in object order
