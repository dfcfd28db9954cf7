"""Object-detection metrics on the test views (paper Table 6; reference/metrics.md §1-2).

- Matching, per view and class: detections in descending score order each take the unmatched
  ground-truth box of highest IoU, if that IoU >= 0.5 (Dollár's bbGt.evalRes and COCOeval's
  rule; VOC's devkit instead turns a detection whose best box is taken into a FP).
- AP@0.5: VOC2010+ all-point AP per class (area under the precision envelope); mAP = mean
  over the classes with at least one ground-truth box in the test views. Detections of
  classes without ground truth are not scored (as in COCOeval).
- LAMR: Dollár et al. 2012: miss rate at 9 FPPI points log-spaced in [1e-2, 1]; FPPI divides
  by every test view; where the curve ends before a point, its last (lowest) miss rate is
  used; a point below the curve's first FPPI gets miss rate 1 (the -inf sentinel). No
  detections: LAMR = 1. mLAMR = mean of the per-class LAMR.
- COCO AP@[.5:.95] (and COCO's AP50, 101-point interpolated) through pycocotools, second figure.
"""

from __future__ import annotations

import contextlib
import io
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from splatscan.errors import FormatError

IOU_THRESHOLD = 0.5
FPPI_POINTS = np.logspace(-2.0, 0.0, 9)  # [9]


@dataclass(frozen=True)
class Box:
    label: str
    bbox: tuple[float, float, float, float]  # x, y, w, h in pixels
    score: float = 1.0


def as_xywh(values: Sequence[float]) -> tuple[float, float, float, float]:
    """Four numbers (x, y, w, h) -> a Box's bbox of floats."""
    x, y, w, h = (float(t) for t in values)
    return x, y, w, h


def box_iou(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """IoU of xywh boxes a [n, 4] and b [m, 4] -> [n, m] (COCO convention, no +1)."""
    a = np.asarray(a, np.float64).reshape(-1, 4)
    b = np.asarray(b, np.float64).reshape(-1, 4)
    ax2, ay2 = a[:, 0] + a[:, 2], a[:, 1] + a[:, 3]
    bx2, by2 = b[:, 0] + b[:, 2], b[:, 1] + b[:, 3]
    iw = np.clip(np.minimum(ax2[:, None], bx2[None]) - np.maximum(a[:, 0, None], b[None, :, 0]), 0, None)
    ih = np.clip(np.minimum(ay2[:, None], by2[None]) - np.maximum(a[:, 1, None], b[None, :, 1]), 0, None)
    inter = iw * ih
    union = (a[:, 2] * a[:, 3])[:, None] + (b[:, 2] * b[:, 3])[None] - inter
    with np.errstate(divide="ignore", invalid="ignore"):
        return np.where(union > 0, inter / union, 0.0)


def match_view(dets: list[Box], gts: list[Box], thr: float = IOU_THRESHOLD) -> tuple[np.ndarray, np.ndarray]:
    """Greedy matching of one view and one class: (scores [n], is_tp [n]) in descending score."""
    order = np.argsort([-d.score for d in dets], kind="mergesort")
    scores = np.asarray([dets[i].score for i in order], np.float64)
    tp = np.zeros(len(dets), np.int64)
    if not gts or not dets:
        return scores, tp
    iou = box_iou(np.array([dets[i].bbox for i in order]), np.array([g.bbox for g in gts]))
    taken = np.zeros(len(gts), bool)
    for k in range(len(order)):
        cand = np.where(taken, -1.0, iou[k])
        j = int(np.argmax(cand))
        if cand[j] >= thr:
            taken[j] = True
            tp[k] = 1
    return scores, tp


def _class_curve(views: list[str], dets: dict[str, list[Box]], gts: dict[str, list[Box]], label: str,
                 thr: float) -> tuple[np.ndarray, int]:
    """is_tp [n] of all detections of one class, sorted by descending score; and #GT boxes."""
    scores, tps = [], []
    n_gt = 0
    for v in views:
        g = [b for b in gts.get(v, []) if b.label == label]
        d = [b for b in dets.get(v, []) if b.label == label]
        n_gt += len(g)
        s, t = match_view(d, g, thr)
        scores.append(s)
        tps.append(t)
    s = np.concatenate(scores) if scores else np.zeros(0)
    t = np.concatenate(tps) if tps else np.zeros(0, np.int64)
    return t[np.argsort(-s, kind="mergesort")], n_gt


def best_f1_threshold(views: list[str], dets: dict[str, list[Box]], gts: dict[str, list[Box]],
                      thr: float = IOU_THRESHOLD) -> float:
    """The score cut-off that maximises the F1 of all classes' detections together (to draw
    an operating point in figures; the metrics use every detection)."""
    scores, tps, n_gt = [], [], 0
    for c in sorted({b.label for v in views for b in gts.get(v, []) + dets.get(v, [])}):
        for v in views:
            g = [b for b in gts.get(v, []) if b.label == c]
            s, t = match_view([b for b in dets.get(v, []) if b.label == c], g, thr)
            scores.append(s)
            tps.append(t)
            n_gt += len(g)
    if not scores or not sum(len(s) for s in scores):
        return float("inf")
    s, t = np.concatenate(scores), np.concatenate(tps)
    o = np.argsort(-s, kind="mergesort")
    s, tp = s[o], np.cumsum(t[o])
    f1 = 2 * tp / (np.arange(1, len(s) + 1) + n_gt)
    last = np.r_[s[1:] != s[:-1], True]  # cut only between different scores
    k = int(np.argmax(np.where(last, f1, -1)))
    return float(s[k])


def average_precision(is_tp: np.ndarray, n_gt: int) -> float:
    """VOC all-point AP of detections sorted by descending score."""
    if n_gt <= 0:
        raise ValueError("AP needs at least one ground-truth box")
    if len(is_tp) == 0:
        return 0.0
    tp = np.cumsum(is_tp)
    fp = np.cumsum(1 - is_tp)
    rec = tp / n_gt
    prec = tp / np.maximum(tp + fp, 1)
    mrec = np.concatenate([[0.0], rec, [1.0]])
    mpre = np.concatenate([[0.0], prec, [0.0]])
    mpre = np.maximum.accumulate(mpre[::-1])[::-1]
    idx = np.nonzero(mrec[1:] != mrec[:-1])[0]
    return float(np.sum((mrec[idx + 1] - mrec[idx]) * mpre[idx + 1]))


def log_average_miss_rate(is_tp: np.ndarray, n_gt: int, n_images: int) -> float:
    """Dollár's LAMR of detections sorted by descending score over ``n_images`` views."""
    if n_gt <= 0:
        raise ValueError("LAMR needs at least one ground-truth box")
    if n_images <= 0:
        raise ValueError("LAMR needs at least one image")
    tp = np.cumsum(is_tp)
    fp = np.cumsum(1 - is_tp)
    fppi = np.concatenate([[-np.inf], fp / n_images])
    rec = np.concatenate([[0.0], tp / n_gt])
    # the last curve point with fppi <= f (fppi is non-decreasing; index 0 is the sentinel)
    last = np.searchsorted(fppi, FPPI_POINTS, side="right") - 1
    mr = 1.0 - rec[last]
    return float(np.exp(np.mean(np.log(np.maximum(1e-10, mr)))))


def detection_scores(views: list[str], dets: dict[str, list[Box]], gts: dict[str, list[Box]],
                     *, thr: float = IOU_THRESHOLD, with_coco: bool = True) -> dict:
    """Per-class AP@0.5 and LAMR, their means, and (``with_coco``) pycocotools' COCO AP."""
    if not views:
        raise ValueError("detection metrics need at least one test view")
    classes = sorted({b.label for v in views for b in gts.get(v, [])})
    per_class: dict[str, dict] = {}
    for c in classes:
        is_tp, n_gt = _class_curve(views, dets, gts, c, thr)
        per_class[c] = {"ap50": average_precision(is_tp, n_gt), "lamr": log_average_miss_rate(is_tp, n_gt, len(views)),
                        "n_gt": n_gt, "n_det": int(len(is_tp)), "n_tp": int(is_tp.sum())}
    out = {
        "classes": classes,
        "per_class": per_class,
        "map50": float(np.mean([p["ap50"] for p in per_class.values()])) if per_class else None,
        "mlamr": float(np.mean([p["lamr"] for p in per_class.values()])) if per_class else None,
        "n_views": len(views),
        "n_gt": int(sum(p["n_gt"] for p in per_class.values())),
        "n_det": int(sum(len(dets.get(v, [])) for v in views)),
        "ignored_classes": sorted({b.label for v in views for b in dets.get(v, [])} - set(classes)),
    }
    if with_coco:
        coco = coco_scores(views, dets, gts, classes)
        # VOC all-point vs COCO's 101-point AP50 of the same curve differ by at most 1/100; more
        # means the curves differ (COCO keeps only the 100 best detections per view and class)
        diffs = [abs(per_class[c]["ap50"] - coco["per_class"][c]["ap50"]) for c in classes
                 if coco["per_class"].get(c, {}).get("ap50") is not None]
        coco["ap50_max_abs_difference"] = max(diffs) if diffs else None
        coco["ap50_agrees"] = all(d <= 0.01 + 1e-9 for d in diffs)
        out["coco"] = coco
    return out


def coco_scores(views: list[str], dets: dict[str, list[Box]], gts: dict[str, list[Box]],
                classes: list[str]) -> dict:
    """COCO AP@[.5:.95] and AP50 (101-point) per class and averaged, via pycocotools."""
    if not classes:
        return {"ap": None, "ap50": None, "per_class": {}}
    from pycocotools.coco import COCO
    from pycocotools.cocoeval import COCOeval

    cat = {c: i + 1 for i, c in enumerate(classes)}
    img = {v: i + 1 for i, v in enumerate(views)}
    anns: list[dict[str, object]] = []
    for v in views:
        for b in gts.get(v, []):
            x, y, w, h = (float(t) for t in b.bbox)
            # ids start at 1: COCOeval tests a matched gt id's truthiness (metrics.md §2)
            anns.append({"id": len(anns) + 1, "image_id": img[v], "category_id": cat[b.label],
                         "bbox": [x, y, w, h], "area": w * h, "iscrowd": 0})
    res = [{"image_id": img[v], "category_id": cat[b.label], "bbox": [float(t) for t in b.bbox],
            "score": float(b.score)}
           for v in views for b in dets.get(v, []) if b.label in cat]
    if not res:  # loadRes([]) raises: with no detection every AP is 0
        return {"ap": 0.0, "ap50": 0.0, "per_class": {c: {"ap": 0.0, "ap50": 0.0} for c in classes}}
    with contextlib.redirect_stdout(io.StringIO()):
        gt = COCO()
        gt.dataset = {"images": [{"id": i} for i in img.values()], "annotations": anns,
                      "categories": [{"id": i, "name": c} for c, i in cat.items()]}
        gt.createIndex()
        dt = gt.loadRes(res)
        ev = COCOeval(gt, dt, iouType="bbox")
        ev.evaluate()
        ev.accumulate()
        ev.summarize()
    prec = ev.eval["precision"]  # [T=10 IoUs, R=101 recall points, K classes, A=4 areas, M=3 maxDets]
    per_class = {}
    for k, cid in enumerate(ev.params.catIds):
        p = prec[:, :, k, 0, -1]
        p50 = prec[0, :, k, 0, -1]
        per_class[classes[cid - 1]] = {"ap": float(p[p > -1].mean()) if (p > -1).any() else None,
                                       "ap50": float(p50[p50 > -1].mean()) if (p50 > -1).any() else None}
    return {"ap": float(ev.stats[0]), "ap50": float(ev.stats[1]), "per_class": per_class}


def boxes_from_json(doc: object, path, *, classes: list[str] | None, need_score: bool) -> dict[str, list[Box]]:
    """{"<view>": [{"label", "bbox", ["score"]}]} (gt/boxes.json, OUT/detections.json) -> Boxes."""
    if not isinstance(doc, dict):
        raise FormatError(path, "top level is not an object", expected='{"<view>": [{"label", "bbox", ...}]}')
    out: dict[str, list[Box]] = {}
    for view, items in doc.items():
        if not isinstance(items, list):
            raise FormatError(path, "is not a list", field=view, expected="a list of boxes")
        boxes = []
        for i, b in enumerate(items):
            where = f"{view}[{i}]"
            if not isinstance(b, dict):
                raise FormatError(path, "is not an object", field=where)
            bbox = b.get("bbox")
            if (not isinstance(bbox, list) or len(bbox) != 4
                    or not all(isinstance(t, (int, float)) and not isinstance(t, bool) for t in bbox)
                    or not all(np.isfinite(bbox)) or bbox[2] < 0 or bbox[3] < 0):
                raise FormatError(path, f"bbox is {bbox!r}", field=f"{where}.bbox",
                                  expected="[x, y, w, h] with finite numbers, w, h >= 0")
            label = b.get("label")
            if not isinstance(label, str) or (classes is not None and label not in classes):
                raise FormatError(path, f"label is {label!r}", field=f"{where}.label",
                                  expected=f"one of scan.json's classes {classes}" if classes else "a string")
            score = b.get("score", None)
            if need_score:
                if (not isinstance(score, (int, float)) or isinstance(score, bool) or not np.isfinite(score)):
                    raise FormatError(path, f"score is {score!r}", field=f"{where}.score", expected="a finite number")
            boxes.append(Box(label, as_xywh(bbox), float(score) if score is not None else 1.0))
        out[view] = boxes
    return out
