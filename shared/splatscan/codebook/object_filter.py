"""Step 3A: low-confidence object filtering."""

from __future__ import annotations

import math
from collections.abc import Sequence

from splatscan.codebook.objects import CodebookObject, MaskEntry


def object_confidence(scores: Sequence[float]) -> float:
    """c_O = log(|M|) * mean(c_m) (natural log; 0 for a single mask)."""
    if not scores:
        return 0.0
    return math.log(len(scores)) * (sum(scores) / len(scores))


def with_confidence(objects: Sequence[CodebookObject], masks: Sequence[MaskEntry]) -> list[CodebookObject]:
    """The objects with ``confidence`` set to c_O."""
    out = []
    for o in objects:
        c = object_confidence([masks[i].score for i in o.masks])
        out.append(CodebookObject(o.label, list(o.masks), o.gaussians, dict(o.label_scores), c))
    return out


def filter_objects(objects: Sequence[CodebookObject], masks: Sequence[MaskEntry], *,
                   tau_object: float = 0.8) -> list[CodebookObject]:
    """Drop objects whose c_O < tau_object."""
    return [o for o in with_confidence(objects, masks) if o.confidence >= tau_object]


def object_filter_applies(mode: str, n_classes: int, auto_above: int = 10) -> bool:
    """3A runs when ``mode`` is 'on', or 'auto' and the scan has more than ``auto_above`` classes."""
    if mode == "on":
        return True
    if mode == "off":
        return False
    if mode == "auto":
        return n_classes > auto_above
    raise ValueError(f"object_filter must be 'auto', 'on' or 'off', got {mode!r}")
