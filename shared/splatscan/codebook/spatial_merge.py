"""Step 2D: spatial merging of codebook objects whose Gaussians overlap both ways."""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np
from scipy.sparse import csr_matrix
from scipy.sparse.csgraph import connected_components

from splatscan.codebook.objects import CodebookObject
from splatscan.codebook.separation import conflicting_objects


def overlap_edges(objects: Sequence[CodebookObject], n_gaussians: int, *,
                  tau_spatial: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Edges (a, b, strength), a < b, where |A∩B|/|A| > tau and |A∩B|/|B| > tau; strength is
    the smaller of the two ratios."""
    n = len(objects)
    sizes = np.array([o.gaussians.size for o in objects], np.int64)
    rows = np.repeat(np.arange(n), sizes)
    cols = np.concatenate([o.gaussians for o in objects]) if n else np.zeros(0, np.int64)
    member = csr_matrix((np.ones(rows.size, np.int32), (rows, cols)), shape=(n, n_gaussians))
    inter = (member @ member.T).tocoo()  # [n, n] intersection sizes
    a, b, i = inter.row, inter.col, inter.data.astype(np.float64)
    ok = (a < b) & (i > tau_spatial * sizes[a]) & (i > tau_spatial * sizes[b])
    a, b, i = a[ok], b[ok], i[ok]
    return a, b, np.minimum(i / sizes[a], i / sizes[b])


def spatial_merge(objects: Sequence[CodebookObject], n_gaussians: int, *, tau_spatial: float = 0.3,
                  separate: Sequence[np.ndarray] | None = None) -> list[CodebookObject]:
    """Merge each connected component of the overlap graph into one object (union of the
    Gaussians, all masks). Labels are not considered here (2F votes them afterwards); a
    merged object keeps the label of its earliest member until then.

    With ``separate`` (``separation.separate_masks``), edges are taken strongest first and an
    edge is skipped when it would join objects holding separate masks of one view."""
    if not objects:
        return []
    n = len(objects)
    a, b, strength = overlap_edges(objects, n_gaussians, tau_spatial=tau_spatial)
    if separate is None:
        graph = csr_matrix((np.ones(a.size, np.int8), (a, b)), shape=(n, n))
        _, comp = connected_components(graph, directed=False)
    else:
        comp = _constrained_components(n, a, b, strength,
                                       conflicting_objects([o.masks for o in objects], separate))
    groups: dict[int, list[int]] = {}
    for i, c in enumerate(comp):  # in object order, so merged ids follow creation order
        groups.setdefault(int(c), []).append(i)
    out = []
    for members in groups.values():
        if len(members) == 1:
            o = objects[members[0]]
            out.append(CodebookObject(o.label, list(o.masks), o.gaussians, dict(o.label_scores), o.confidence))
            continue
        masks = sorted(m for i in members for m in objects[i].masks)
        gs = np.unique(np.concatenate([objects[i].gaussians for i in members]))
        out.append(CodebookObject(objects[members[0]].label, masks, gs))
    return out


def _constrained_components(n: int, a: np.ndarray, b: np.ndarray, strength: np.ndarray,
                            conflicts: set[tuple[int, int]]) -> np.ndarray:
    """Union-find over the edges, strongest first, never joining two groups in conflict."""
    parent = np.arange(n)
    apart: dict[int, set[int]] = {}
    for x, y in conflicts:
        apart.setdefault(x, set()).add(y)
        apart.setdefault(y, set()).add(x)

    def root(x: int) -> int:
        while parent[x] != x:
            parent[x] = parent[parent[x]]
            x = parent[x]
        return int(x)

    for k in np.argsort(-strength, kind="stable"):
        ra, rb = root(int(a[k])), root(int(b[k]))
        if ra == rb or rb in apart.get(ra, ()):
            continue
        parent[rb] = ra
        merged = apart.pop(rb, set())
        for other in merged:  # rb's conflicts now belong to ra
            apart[other].discard(rb)
            apart[other].add(ra)
        apart.setdefault(ra, set()).update(merged)
    return np.array([root(i) for i in range(n)])
