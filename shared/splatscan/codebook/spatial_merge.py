"""Step 2D: spatial merging of codebook objects whose Gaussians overlap both ways."""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np
from scipy.sparse import csr_matrix
from scipy.sparse.csgraph import connected_components

from splatscan.codebook.objects import CodebookObject


def overlap_graph(objects: Sequence[CodebookObject], n_gaussians: int, *, tau_spatial: float) -> csr_matrix:
    """[n_obj, n_obj] boolean adjacency: edge A-B when |A∩B|/|A| > tau and |A∩B|/|B| > tau."""
    n = len(objects)
    sizes = np.array([o.gaussians.size for o in objects], np.int64)
    rows = np.repeat(np.arange(n), sizes)
    cols = np.concatenate([o.gaussians for o in objects]) if n else np.zeros(0, np.int64)
    member = csr_matrix((np.ones(rows.size, np.int32), (rows, cols)), shape=(n, n_gaussians))
    inter = (member @ member.T).tocoo()  # [n, n] intersection sizes
    a, b, i = inter.row, inter.col, inter.data.astype(np.float64)
    ok = (a != b) & (i > tau_spatial * sizes[a]) & (i > tau_spatial * sizes[b])
    return csr_matrix((np.ones(int(ok.sum()), np.int8), (a[ok], b[ok])), shape=(n, n))


def spatial_merge(objects: Sequence[CodebookObject], n_gaussians: int, *,
                  tau_spatial: float = 0.3) -> list[CodebookObject]:
    """Merge each connected component of the overlap graph into one object (union of the
    Gaussians, all masks). Labels are not considered here (2F votes them afterwards); a
    merged object keeps the label of its earliest member until then."""
    if not objects:
        return []
    graph = overlap_graph(objects, n_gaussians, tau_spatial=tau_spatial)
    n_comp, comp = connected_components(graph, directed=False)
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
