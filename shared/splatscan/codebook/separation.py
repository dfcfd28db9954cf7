"""Separate detections in one view are separate objects (our option, not the paper's).

Two masks of one view with the same label that overlap little in the image (2D IoU below
``max_iou``) show two instances of that class: a detector that returns both has seen two
things. The paper's 2B can still put them in one object when their Gaussians overlap, e.g.
two neighbouring doors or a pair of extinguishers whose masks bleed into each other, since
the semantic constraint cannot tell objects of one class apart. With ``separate_in_view`` on:

- 2B takes a view's masks strongest claim first (the best overlap with the codebook before the
  view) and no mask joins an object that already holds a separate mask of the same view.
- 2D joins objects in order of overlap and never joins two objects that hold separate masks of
  one view.

Masks of different labels are never separate here: a false-positive box on an object, or a
window in a door, would otherwise keep label-split duplicates of one object from merging in
2D (measured: corridor medium seed 0, F1 81.2 -> 77.9 when any two labels could be separate).
Masks that overlap a lot (duplicate detections of one thing) are not separate either.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

import numpy as np

from splatscan.codebook.objects import MaskEntry
from splatscan.scene.masks import coco_rle


def separate_masks(entries: Sequence[MaskEntry], *, max_iou: float = 0.5,
                   same_label: bool = True) -> list[np.ndarray]:
    """For each entry, the indices of the entries of its view whose 2D IoU with it is below
    ``max_iou`` (sorted int64), only those of its own label when ``same_label``. Entries
    without an RLE are separate from none."""
    from pycocotools import mask as mask_utils

    out = [np.zeros(0, np.int64) for _ in entries]
    by_view: dict[str, list[tuple[int, dict[str, Any]]]] = {}  # view -> (entry, its RLE)
    for i, e in enumerate(entries):
        if e.rle is not None:
            by_view.setdefault(e.view, []).append((i, e.rle))
    for group in by_view.values():
        if len(group) < 2:
            continue
        idx = [i for i, _ in group]
        rles = [coco_rle(rle) for _, rle in group]
        iou = np.asarray(mask_utils.iou(rles, rles, [0] * len(rles)), np.float64).reshape(len(idx), len(idx))
        apart = iou < max_iou
        if same_label:
            labels = np.array([entries[i].label for i in idx])
            apart &= labels[:, None] == labels[None, :]
        np.fill_diagonal(apart, False)
        ids = np.asarray(idx, np.int64)
        for k, i in enumerate(idx):
            out[i] = ids[apart[k]]
    return out


def same_label_only(apart: Sequence[np.ndarray], entries: Sequence[MaskEntry]) -> list[np.ndarray]:
    """``separate_masks(..., same_label=False)`` cut down to what ``same_label=True`` gives."""
    labels = np.array([e.label for e in entries], dtype=object)
    return [a[labels[a] == e.label] if a.size else a for a, e in zip(apart, entries, strict=False)]


def conflicting_objects(object_masks: Sequence[Sequence[int]], separate: Sequence[np.ndarray]) -> set[tuple[int, int]]:
    """Pairs (a, b), a < b, of objects holding two separate masks of one view."""
    owner = {}
    for o, masks in enumerate(object_masks):
        for m in masks:
            owner[m] = o
    pairs = set()
    for m, o in owner.items():
        for n in separate[m]:
            p = owner.get(int(n))
            if p is not None and p != o:
                pairs.add((min(o, p), max(o, p)))
    return pairs
