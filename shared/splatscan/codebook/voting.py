"""Step 2F: confidence-based label voting."""

from __future__ import annotations

from collections.abc import Sequence

from splatscan.codebook.objects import CodebookObject, MaskEntry


def vote_label(mask_ids: Sequence[int], masks: Sequence[MaskEntry]) -> tuple[str, dict[str, float]]:
    """The label with the largest sum of mask scores (first seen wins ties), and the sums."""
    sums: dict[str, float] = {}
    for i in mask_ids:
        sums[masks[i].label] = sums.get(masks[i].label, 0.0) + float(masks[i].score)
    if not sums:
        raise ValueError("an object without masks has no label to vote")
    best = max(sums, key=lambda k: sums[k])  # max keeps the first maximal key
    return best, sums


def vote_labels(objects: Sequence[CodebookObject], masks: Sequence[MaskEntry]) -> list[CodebookObject]:
    out = []
    for o in objects:
        label, sums = vote_label(o.masks, masks)
        out.append(CodebookObject(label, list(o.masks), o.gaussians, sums, o.confidence))
    return out
