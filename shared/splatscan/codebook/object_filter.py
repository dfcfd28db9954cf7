"""Step 3A: low-confidence object filtering.

The paper applies 3A (c_O < tau_object removed) only to scans with many classes (more than
10), where the detector's false positives abound. Below that, mode "auto" still removes the
objects that rest on a single mask: c_O is 0 for them by the paper's own formula (log 1), and
a 360-degree capture sees every real object from several views, so such an object is one
unconfirmed detection. "auto" also applies tau_object below 10 classes when the scan's
objects are seen by many masks (a typical mask belongs to an object of at least
``auto_min_masks`` masks): then a real object clears tau_object easily and what falls below
it is a stray detection, while on a short capture real objects rest on a few masks and
tau_object would drop them. The measure is mask-weighted (the median, over masks, of the mask
count of the object holding it), so that fragments, which artifacts in the splat multiply,
barely move it: corridor small 26, medium 63-68 with or without artifacts (the plain median
of objects fell from 36 to 16 on a heavy-artifact splat). Measured: corridor small, mAP 0.88
-> 0.68 with tau_object; medium F1 +2.6 clean and +8.6 on a heavy-artifact splat. Mode "paper"
keeps the paper's rule exactly (nothing removed below the class threshold), "on" applies
tau_object always, "off" never."""

from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np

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


def drop_single_mask_objects(objects: Sequence[CodebookObject]) -> list[CodebookObject]:
    """The objects supported by at least two masks."""
    return [o for o in objects if len(o.masks) >= 2]


MODES = ("auto", "paper", "on", "off")


AUTO_MIN_MASKS = 40


def median_masks(objects: Sequence[CodebookObject]) -> float:
    """The median, over the masks of objects resting on two masks or more, of the mask count of
    the object holding each (0 when there is none): how many masks confirm a typical detection."""
    counts = [len(o.masks) for o in objects if len(o.masks) >= 2]
    if not counts:
        return 0.0
    return float(np.median(np.repeat(counts, counts)))


def object_filter_rule(mode: str, n_classes: int, auto_above: int = 10, masks_per_object: float | None = None,
                       auto_min_masks: int = AUTO_MIN_MASKS) -> str:
    """Which filter 3A applies: "tau_object" (the paper's c_O threshold), "single_mask" (only
    objects of one mask removed) or "none". ``masks_per_object``: ``median_masks`` of the
    scan's objects before 3A, which "auto" reads (None: not known yet, taken as few)."""
    if mode not in MODES:
        raise ValueError(f"object_filter must be one of {', '.join(MODES)}, got {mode!r}")
    if mode == "on" or (mode in ("auto", "paper") and n_classes > auto_above):
        return "tau_object"
    if mode == "auto" and masks_per_object is not None and masks_per_object >= auto_min_masks:
        return "tau_object"
    return "single_mask" if mode == "auto" else "none"

