"""Why association ids are wrong: a breakdown of the unmatched ids of ``association_scores``.

F1 says how many ids are wrong, not how. Over-merging (GAGA's failure in the paper) and
fragmentation look the same in F1, so each id that the Hungarian matching leaves unmatched
is put in one class, from the pixel overlaps pooled over the evaluated views. With
``share(g in p)`` = |g ∩ p| / |g| and ``share(p in g)`` = |g ∩ p| / |p|:

Ground-truth objects
- ``matched``: matched at IoU > 0.5.
- ``merged``: one predicted id holds most (> 50 %) of the object's pixels but is much larger
  than it. The id has taken in other objects or false-positive masks.
- ``split``: no predicted id holds most of it, but the ids lying mostly inside it do
  together: it is fragmented into several ids.
- ``missed``: most of its pixels carry no predicted id (their masks were dropped: no inlier
  Gaussian, a filtered object).
- ``other``: none of these (spread over ids that also cover other things).

Predicted ids
- ``matched``.
- ``merge``: holds most of at least one ground-truth object but is much larger than it (other
  objects, false-positive masks).
- ``fragment``: lies mostly inside one ground-truth object of its label that another id (or
  nothing) is matched to.
- ``wrong_label``: lies mostly inside one ground-truth object of another label (a
  false-positive or confused mask on a true object that kept an id of its own).
- ``off_gt``: lies mostly outside every ground-truth mask, i.e. an object made of
  false-positive masks.
- ``mixed``: none of these: its pixels are spread over several objects.

``merging_ids`` counts the predicted ids that hold most of two or more ground-truth objects
that have no other matched id (an id holding its own match and a nested object that is
matched elsewhere is no merge), and ``gt_in_merging_ids`` those objects.
"""

from __future__ import annotations

import numpy as np

MAJORITY = 0.5

RULE = ("share(g in p) = |g∩p|/|g|, share(p in g) = |g∩p|/|p|, pooled over the test views. GT: merged = an id "
        "holds > 50% of g but IoU <= 0.5; split = no id holds > 50% of g, the ids lying > 50% inside g hold "
        "> 50% together; missed = > 50% of g carries no id. Predicted: merge = unmatched, holds > 50% of a GT "
        "object; fragment = > 50% inside one GT object of its label it is not matched to; wrong_label = the "
        "same, of another label; off_gt = >= 50% outside every GT mask; mixed = the rest. merging_ids = ids "
        "holding > 50% of two or more GT objects not matched to another id.")

GT_KINDS = ("matched", "merged", "split", "missed", "other")
PRED_KINDS = ("matched", "merge", "fragment", "wrong_label", "off_gt", "mixed")


def association_errors(gt_ids: np.ndarray, pred_ids: np.ndarray, inter: np.ndarray, gt_area: np.ndarray,
                       pred_area: np.ndarray, pred_on_gt: np.ndarray, matches: list[tuple[int, int, float]],
                       *, iou_threshold: float = 0.5, gt_labels: dict[int, str] | None = None,
                       pred_labels: dict[int, str] | None = None) -> dict:
    """The breakdown (see the module docstring) from pooled overlaps: ``inter`` [nG, nP]
    pixels, areas [nG] / [nP], ``pred_on_gt`` [nP] pixels inside any GT mask, and the
    Hungarian ``matches`` (gt id, pred id, IoU)."""
    gt_labels, pred_labels = gt_labels or {}, pred_labels or {}
    nG, nP = len(gt_ids), len(pred_ids)
    inter = inter.astype(np.float64).reshape(nG, nP)
    with np.errstate(divide="ignore", invalid="ignore"):
        g_in_p = np.where(gt_area[:, None] > 0, inter / np.maximum(gt_area, 1)[:, None], 0.0)  # share of g
        p_in_g = np.where(pred_area[None, :] > 0, inter / np.maximum(pred_area, 1)[None, :], 0.0)  # share of p
    good = [(g, p) for g, p, v in matches if v > iou_threshold]
    g_matched = {g for g, _ in good}
    p_matched = {p for _, p in good}

    holds = g_in_p > MAJORITY  # [nG, nP] p holds most of g
    # a nested object (a window in a door) lies inside its parent's masks: the parent's id holds
    # its pixels, which is no merge while the object has an id of its own
    match_of = {g: p for g, p in good}
    own = np.array([[match_of.get(int(g), int(p)) == int(p) for p in pred_ids] for g in gt_ids], bool).reshape(nG, nP)
    merged_into = holds & own
    merging = merged_into.sum(axis=0) >= 2

    gt_rows, gt_count = [], dict.fromkeys(GT_KINDS, 0)
    for k, g in enumerate(int(x) for x in gt_ids):
        best = int(np.argmax(g_in_p[k])) if nP else -1
        if g in g_matched:
            kind = "matched"
        elif nP and holds[k].any():
            kind = "merged"
        elif nP and g_in_p[k][p_in_g[k] > MAJORITY].sum() > MAJORITY:
            kind = "split"
        elif not nP or g_in_p[k].sum() < MAJORITY:
            kind = "missed"
        else:
            kind = "other"
        gt_count[kind] += 1
        if kind != "matched":
            gt_rows.append({"id": g, "label": gt_labels.get(g), "kind": kind,
                            "best_pred": int(pred_ids[best]) if best >= 0 and g_in_p[k, best] > 0 else None,
                            "share_in_best_pred": round(float(g_in_p[k, best]), 4) if best >= 0 else 0.0})

    pred_rows, pred_count = [], dict.fromkeys(PRED_KINDS, 0)
    for j, p in enumerate(int(x) for x in pred_ids):
        best = int(np.argmax(p_in_g[:, j])) if nG else -1
        if p in p_matched:
            kind = "matched"
        elif nG and holds[:, j].any():
            kind = "merge"
        elif best >= 0 and p_in_g[best, j] > MAJORITY:
            g_label, p_label = gt_labels.get(int(gt_ids[best])), pred_labels.get(p)
            kind = "wrong_label" if g_label and p_label and g_label != p_label else "fragment"
        elif 2 * pred_on_gt[j] < pred_area[j]:
            kind = "off_gt"
        else:
            kind = "mixed"
        pred_count[kind] += 1
        if kind != "matched" or merging[j]:
            row: dict[str, object] = {
                "id": p, "label": pred_labels.get(p), "kind": kind,
                "best_gt": int(gt_ids[best]) if best >= 0 and p_in_g[best, j] > 0 else None,
                "share_in_best_gt": round(float(p_in_g[best, j]), 4) if best >= 0 else 0.0}
            if merging[j]:
                row["holds_gt"] = [int(g) for g in gt_ids[merged_into[:, j]]]
            pred_rows.append(row)

    largest = None
    if nP and merging.any():
        j = int(np.argmax(merged_into.sum(axis=0)))
        held = [int(g) for g in gt_ids[merged_into[:, j]]]
        largest = {"pred_id": int(pred_ids[j]), "label": pred_labels.get(int(pred_ids[j])), "n_gt": len(held),
                   "gt_labels": sorted({gt_labels.get(g) or "?" for g in held})}
    return {"rule": RULE, "gt": gt_count, "predicted": pred_count,
            "merging_ids": int(merging.sum()), "gt_in_merging_ids": int(merged_into[:, merging].any(axis=1).sum()),
            "largest_merge": largest, "unmatched_gt": gt_rows, "unmatched_predicted": pred_rows}
