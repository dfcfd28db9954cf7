"""After 2F (ours): an object's boundary band given back where its masks agree on it.

2A selects a mask's inliers from its eroded core (``mask_core``): that decides association
well, but an object made only of cores lacks the Gaussians along its outline, and its 3D
extent and rendered boxes shrink (office medium seed 1: mAP@0.5 78.0 -> 65.9 with erosion
alone). Each mask also keeps the inliers of its band (``MaskEntry.rim``). Once the objects are
formed, a band Gaussian joins its object when its weight there (the summed weights of the
object's masks that hold it in core or band, as in 2C/2E) reaches ``tau`` times the object's
largest weight: the outline every view agrees on comes back, a neighbour's surface that one
grown mask took does not. Nothing changes which masks make an object.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from splatscan import int_sets
from splatscan.codebook.objects import CodebookObject, MaskEntry


def restore_rims(objects: Sequence[CodebookObject], masks: Sequence[MaskEntry], *, tau: float) -> list[CodebookObject]:
    out = []
    for o in objects:
        rims = [rim for i in o.masks if (rim := masks[i].rim) is not None and rim.size]
        if not rims:
            out.append(o)
            continue
        held = [np.concatenate([masks[i].gaussians, masks[i].rim]) if masks[i].rim is not None
                else masks[i].gaussians for i in o.masks]
        ids, where = np.unique(np.concatenate(held), return_inverse=True)
        weight = np.bincount(where, weights=np.repeat([masks[i].weight for i in o.masks], [h.size for h in held]))
        band = int_sets.unique(np.concatenate(rims))
        agreed = ids[weight >= tau * weight.max()] if weight.size and weight.max() > 0 else ids[:0]
        extra = np.intersect1d(band, agreed, assume_unique=True)
        out.append(CodebookObject(o.label, list(o.masks), int_sets.union(o.gaussians, extra).astype(np.int64),
                                  dict(o.label_scores), o.confidence))
    return out
