"""Multi-view mask-association metrics (paper §4.3, Table 4; reference/metrics.md §3).

Convention (the recommended one of metrics.md §3):
- The ground truth is gt/association/<view>.json (the input masks relabelled with their true
  object id); the prediction is OUT/masks/<view>.json (codebook object ids).
- An id is the union of its masks in a view (a relabelled file may carry one id on several
  masks). Pixels in no mask are background and are no id on either side; there is no void.
- ``pooled``: IoU(g, p) = Σ_v |G_v^g ∩ P_v^p| / Σ_v |G_v^g ∪ P_v^p| over the evaluated views,
  one global Hungarian matching per evaluation, a match counts when IoU > 0.5 (strict).
  mIoU = mean over GT ids of the matched IoU (0 when unmatched), P = TP/|P|, R = TP/|G|,
  F1 = 2TP/(|P|+|G|).
- ``gaga``: GAGA's eval.py variant: IoU(g, p) = mean over the views where g is present of the
  per-view IoU, zero-padded [|G|, max(|G|, |P|)] Hungarian; background excluded here too
  (GAGA counts it).

Intersections come from pycocotools' RLE IoU (no mask is decoded): I = iou·(|A|+|B|)/(1+iou).
"""

from __future__ import annotations

from dataclasses import asdict, dataclass, field

import numpy as np

from splatscan.errors import InputError
from splatscan.evaluate.association_errors import association_errors
from splatscan.scene.masks import ViewMasks, coco_rle

IOU_THRESHOLD = 0.5


@dataclass(frozen=True)
class ViewOverlap:
    """Pixel overlaps of one view's ground-truth and predicted ids (only non-empty ids)."""

    view: str
    gt_ids: np.ndarray  # [nG] int64
    gt_area: np.ndarray  # [nG] int64 pixels
    pred_ids: np.ndarray  # [nP] int64
    pred_area: np.ndarray  # [nP] int64
    pair_gt: np.ndarray  # [K] index into gt_ids, pairs with a non-empty intersection
    pair_pred: np.ndarray  # [K] index into pred_ids
    pair_inter: np.ndarray  # [K] int64 intersection pixels
    pred_on_gt: np.ndarray | None = None  # [nP] int64 pixels of each predicted id inside any GT mask
    gt_labels: dict[int, str] = field(default_factory=dict)  # id -> label of its first mask
    pred_labels: dict[int, str] = field(default_factory=dict)


@dataclass
class AssociationScores:
    miou: float
    precision: float
    recall: float
    f1: float
    tp: int
    n_gt: int
    n_pred: int
    variant: str = "pooled"
    matches: list[tuple[int, int, float]] = field(default_factory=list)  # (gt id, pred id, IoU)

    def to_dict(self, *, with_matches: bool = False) -> dict:
        d = asdict(self)
        if not with_matches:
            d.pop("matches")
        return d


def _rles_by_id(vm: ViewMasks) -> tuple[np.ndarray, list[dict], dict[int, str]]:
    """(ids [n], one RLE per id: the union of that id's masks, id -> label of its first mask)."""
    from pycocotools import mask as mask_utils

    groups: dict[int, list[dict]] = {}
    labels: dict[int, str] = {}
    for m in vm.masks:
        groups.setdefault(int(m.id), []).append(coco_rle(m.rle))
        labels.setdefault(int(m.id), m.label)
    ids = sorted(groups)
    rles = [g[0] if len(g) == 1 else mask_utils.merge(g, intersect=False) for g in (groups[i] for i in ids)]
    return np.asarray(ids, np.int64), rles, labels


def view_overlap(gt: ViewMasks, pred: ViewMasks) -> ViewOverlap:
    """Overlaps of one view. Both files must describe the same image size."""
    from pycocotools import mask as mask_utils

    if (gt.width, gt.height) != (pred.width, pred.height):
        raise InputError(f"view '{gt.view}': ground truth is {gt.width}x{gt.height} but the prediction is "
                         f"{pred.width}x{pred.height}")
    gids, grles, glabels = _rles_by_id(gt)
    pids, prles, plabels = _rles_by_id(pred)
    garea = np.asarray(mask_utils.area(grles), np.int64) if grles else np.zeros(0, np.int64)
    parea = np.asarray(mask_utils.area(prles), np.int64) if prles else np.zeros(0, np.int64)
    gkeep, pkeep = garea > 0, parea > 0  # an empty mask is no id
    gids, garea, grles = gids[gkeep], garea[gkeep], [r for r, k in zip(grles, gkeep, strict=False) if k]
    pids, parea, prles = pids[pkeep], parea[pkeep], [r for r, k in zip(prles, pkeep, strict=False) if k]
    if len(grles) and len(prles):
        iou = np.asarray(mask_utils.iou(prles, grles, [0] * len(grles)), np.float64).reshape(len(prles), len(grles))
        pi, gi = np.nonzero(iou > 0)
        v = iou[pi, gi]
        inter = np.rint(v * (parea[pi] + garea[gi]) / (1.0 + v)).astype(np.int64)
        any_gt = mask_utils.merge(grles, intersect=False) if len(grles) > 1 else grles[0]
        a_any = int(mask_utils.area(any_gt))
        v = np.asarray(mask_utils.iou(prles, [any_gt], [0]), np.float64).reshape(-1)
        on_gt = np.rint(v * (parea + a_any) / (1.0 + v)).astype(np.int64)
    else:
        pi = gi = inter = np.zeros(0, np.int64)
        on_gt = np.zeros(len(pids), np.int64)
    return ViewOverlap(gt.view, gids, garea, pids, parea, gi.astype(np.int64), pi.astype(np.int64), inter, on_gt,
                       {int(g): glabels[int(g)] for g in gids}, {int(p): plabels[int(p)] for p in pids})


@dataclass(frozen=True)
class _Pooled:
    gt_ids: np.ndarray  # [nG]
    pred_ids: np.ndarray  # [nP]
    inter: np.ndarray  # [nG, nP] summed intersections
    gt_area: np.ndarray  # [nG]
    pred_area: np.ndarray  # [nP]
    gaga_iou_sum: np.ndarray  # [nG, nP] Σ_v per-view IoU
    gt_views: np.ndarray  # [nG] number of views where g is present
    pred_on_gt: np.ndarray  # [nP] pixels inside any GT mask
    gt_labels: dict[int, str]  # first seen, in view order
    pred_labels: dict[int, str]


def _pool(overlaps: list[ViewOverlap]) -> _Pooled:
    gt_ids = np.unique(np.concatenate([o.gt_ids for o in overlaps] + [np.zeros(0, np.int64)]))
    pred_ids = np.unique(np.concatenate([o.pred_ids for o in overlaps] + [np.zeros(0, np.int64)]))
    nG, nP = len(gt_ids), len(pred_ids)
    inter = np.zeros(nG * nP, np.int64)
    gaga = np.zeros(nG * nP, np.float64)
    garea = np.zeros(nG, np.int64)
    parea = np.zeros(nP, np.int64)
    gviews = np.zeros(nG, np.int64)
    on_gt = np.zeros(nP, np.int64)
    glabels: dict[int, str] = {}
    plabels: dict[int, str] = {}
    for o in overlaps:
        for i, lab in o.gt_labels.items():
            glabels.setdefault(i, lab)
        for i, lab in o.pred_labels.items():
            plabels.setdefault(i, lab)
        g = np.searchsorted(gt_ids, o.gt_ids)
        p = np.searchsorted(pred_ids, o.pred_ids)
        np.add.at(garea, g, o.gt_area)
        np.add.at(parea, p, o.pred_area)
        np.add.at(gviews, g, 1)
        if o.pred_on_gt is not None:
            np.add.at(on_gt, p, o.pred_on_gt)
        if len(o.pair_inter):
            flat = g[o.pair_gt] * nP + p[o.pair_pred]
            np.add.at(inter, flat, o.pair_inter)
            union = o.gt_area[o.pair_gt] + o.pred_area[o.pair_pred] - o.pair_inter
            np.add.at(gaga, flat, o.pair_inter / union)
    return _Pooled(gt_ids, pred_ids, inter.reshape(nG, nP), garea, parea, gaga.reshape(nG, nP), gviews, on_gt,
                   glabels, plabels)


def _match(iou: np.ndarray, gt_ids: np.ndarray, pred_ids: np.ndarray, n_pred: int,
           variant: str) -> AssociationScores:
    """Hungarian matching on an [nG, nP'] IoU matrix (nP' may include zero padding)."""
    from scipy.optimize import linear_sum_assignment

    nG = len(gt_ids)
    if nG == 0:
        raise InputError("mask association: the evaluated views hold no ground-truth object "
                         "(gt/association/ is empty for them)")
    matches: list[tuple[int, int, float]] = []
    matched = np.zeros(nG)
    if iou.shape[1]:
        rows, cols = linear_sum_assignment(iou, maximize=True)
        for r, c in zip(rows, cols, strict=False):
            if c < len(pred_ids) and iou[r, c] > 0:
                matched[r] = iou[r, c]
                matches.append((int(gt_ids[r]), int(pred_ids[c]), float(iou[r, c])))
    tp = int(np.sum(matched > IOU_THRESHOLD))
    precision = tp / n_pred if n_pred else 0.0
    recall = tp / nG
    f1 = 2 * tp / (n_pred + nG)
    return AssociationScores(float(matched.mean()), precision, recall, f1, tp, nG, n_pred, variant, matches)


def association_scores(overlaps: list[ViewOverlap]) -> dict[str, AssociationScores]:
    """Both variants over the given views: {"pooled": ..., "gaga": ...}."""
    pooled = _pool(overlaps)
    nG, nP = len(pooled.gt_ids), len(pooled.pred_ids)
    union = pooled.gt_area[:, None] + pooled.pred_area[None, :] - pooled.inter
    with np.errstate(divide="ignore", invalid="ignore"):
        iou = np.where(union > 0, pooled.inter / np.maximum(union, 1), 0.0)
    out = {"pooled": _match(iou, pooled.gt_ids, pooled.pred_ids, nP, "pooled")}
    # diagnostic, Panoptic-Lifting style: predicted ids lying mostly (>= 50 %) outside every GT
    # mask (objects made of false-positive masks) are not counted as false positives
    off = (2 * pooled.pred_on_gt < pooled.pred_area) & (pooled.pred_area > 0)
    matched_ids = {p for _, p, v in out["pooled"].matches if v > IOU_THRESHOLD}
    n_off = int(sum(1 for k, p in enumerate(pooled.pred_ids) if off[k] and int(p) not in matched_ids))
    s = out["pooled"]
    n_eff = nP - n_off
    out["ignore_off_gt"] = AssociationScores(s.miou, s.tp / n_eff if n_eff else 0.0, s.recall,
                                             2 * s.tp / (n_eff + nG), s.tp, nG, n_eff, "pooled-ignoring-off-gt-ids")
    gaga = np.zeros((nG, max(nG, nP)))
    if nG:
        gaga[:, :nP] = pooled.gaga_iou_sum / np.maximum(pooled.gt_views, 1)[:, None]
    out["gaga"] = _match(gaga, pooled.gt_ids, pooled.pred_ids, nP, "gaga-per-view-mean")
    return out


def unique_ids(overlaps: list[ViewOverlap]) -> dict[str, int]:
    """Number of distinct ids that appear in the evaluated views (paper Table 5)."""
    pooled = _pool(overlaps)
    return {"ground_truth": int(len(pooled.gt_ids)), "predicted": int(len(pooled.pred_ids))}


def error_breakdown(overlaps: list[ViewOverlap], scores: AssociationScores) -> dict:
    """Why the ids of ``scores`` (the pooled variant) are unmatched: merged, split, missed,
    fragment, off-GT (``association_errors``)."""
    pooled = _pool(overlaps)
    return association_errors(pooled.gt_ids, pooled.pred_ids, pooled.inter, pooled.gt_area, pooled.pred_area,
                              pooled.pred_on_gt, scores.matches, iou_threshold=IOU_THRESHOLD,
                              gt_labels=pooled.gt_labels, pred_labels=pooled.pred_labels)
