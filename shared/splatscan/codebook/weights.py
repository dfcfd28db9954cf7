"""Steps 2C and 2E: low-weight Gaussian filtering.

A mask's weight is its confidence divided by its mean depth (MaskEntry.weight). A Gaussian's
weight in an object is the sum of the weights of that object's masks whose G(m) contains it;
Gaussians with weight < tau * (the object's largest weight) are dropped.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from splatscan.codebook.objects import CodebookObject, MaskEntry


def gaussian_weights(obj: CodebookObject, masks: Sequence[MaskEntry]) -> np.ndarray:
    """[len(obj.gaussians)] float64 accumulated mask weights of the object's Gaussians."""
    g = obj.gaussians
    w = np.zeros(g.size, np.float64)
    if g.size == 0 or not obj.masks:
        return w
    ids = np.concatenate([masks[i].gaussians for i in obj.masks])
    mw = np.repeat([masks[i].weight for i in obj.masks], [masks[i].gaussians.size for i in obj.masks])
    pos = np.searchsorted(g, ids)
    pos = np.minimum(pos, g.size - 1)
    hit = g[pos] == ids  # a mask Gaussian may have been filtered out of the object earlier
    return np.bincount(pos[hit], weights=mw[hit], minlength=g.size)


def filter_low_weight(objects: Sequence[CodebookObject], masks: Sequence[MaskEntry], *,
                      tau: float) -> list[CodebookObject]:
    """Keep, in each object, the Gaussians with weight >= tau * max weight (§3.2)."""
    if not 0.0 <= tau <= 1.0:
        raise ValueError(f"tau_filter must be in [0, 1], got {tau}")
    out = []
    for obj in objects:
        w = gaussian_weights(obj, masks)
        keep = w >= tau * w.max() if w.size else np.zeros(0, bool)
        out.append(CodebookObject(obj.label, list(obj.masks), obj.gaussians[keep], dict(obj.label_scores),
                                  obj.confidence))
    return out
