"""The evaluation stage: gt/ + a result directory -> metrics.json (and the temporal F1 plot)."""

from __future__ import annotations

import json
import time
from pathlib import Path
from typing import Any

from splatscan.errors import FormatError, InputError
from splatscan.evaluate.association import ViewOverlap, association_scores, error_breakdown, unique_ids, view_overlap
from splatscan.evaluate.association_errors import RULE as ASSOCIATION_ERROR_RULE
from splatscan.evaluate.detection import Box, as_xywh, boxes_from_json, detection_scores
from splatscan.evaluate.temporal import PARTIAL_WINDOW_RULE, WINDOW_SIZES, temporal_f1
from splatscan.progress import ProgressFn, no_progress
from splatscan.scene import ScanDir, ViewMasks
from splatscan.scene.scandir import validate_view_name

METRICS_FORMAT = "splatscan-metrics/1"
CONVENTIONS = {
    "edits_to_correct": "the fewest relabels, deletions, merges, splits and additions that make every true object "
                        "of the test views one asset with its label and leave no other asset (evaluate/edits.py)",
    "association": "gt/association vs OUT/masks on gt/test_views.txt; IoU pooled over all test views' pixels, "
                   "one global Hungarian matching, match when IoU > 0.5; background is no id; "
                   "F1 = 2TP/(|P|+|G|). 'gaga' = GAGA eval.py's per-view-mean IoU (background excluded). "
                   "'ignoring_off_gt_ids' (diagnostic) leaves out of |P| the unmatched predicted ids with "
                   ">= 50% of their pixels outside every GT mask (objects of false-positive masks).",
    "association_errors": ASSOCIATION_ERROR_RULE,
    "temporal": PARTIAL_WINDOW_RULE,
    "detection": "per-class VOC all-point AP at IoU >= 0.5 (greedy best-unmatched matching), mAP = mean over "
                 "classes with GT; LAMR per Dollár 2012 (9 FPPI points in [1e-2, 1], FPPI over all test views, "
                 "lowest miss rate where the curve ends early, 1 with no detection); mLAMR = mean; "
                 "COCO AP@[.5:.95] and AP50 (101-point) via pycocotools.",
}


def ordered_test_views(scan: ScanDir) -> list[str]:
    """Test views in the scan's view (capture) order, which the temporal windows follow."""
    views = scan.gt.test_views
    if not views:
        raise FormatError(scan.root / "gt" / "test_views.txt", "lists no view", expected="one view name per line")
    if len(set(views)) != len(views):
        raise FormatError(scan.root / "gt" / "test_views.txt", "repeats a view", expected="each view once")
    pos = {v: i for i, v in enumerate(scan.view_names)}
    return sorted(views, key=pos.__getitem__)


def _read_relabelled(scan: ScanDir, path: Path, view: str, *, what: str) -> ViewMasks:
    if not path.is_file():
        raise FormatError(path, "file not found", hint=f"{what} needs one file per test view")
    cam = scan.cameras[view]
    return ViewMasks.read(path, classes=scan.classes, need_score=False, expect_view=view,
                          expect_size=(cam.width, cam.height), unique_ids=False)


def association_overlaps(scan: ScanDir, out_root: Path, views: list[str],
                         progress: ProgressFn = no_progress) -> tuple[list[ViewOverlap], list[str]]:
    """Per-view overlaps, and the test views that have no OUT/masks file (scored as views where
    nothing was predicted: the codebook stage writes no file for a view whose masks all went)."""
    if not (out_root / "masks").is_dir():
        raise FormatError(out_root / "masks", "folder not found",
                          hint="a result directory holds masks/<view>.json (run `splatscan codebook`)")
    overlaps, missing = [], []
    for k, v in enumerate(views):
        validate_view_name(v)
        gt = scan.gt.association(v)
        path = out_root / "masks" / f"{v}.json"
        if path.is_file():
            pred = _read_relabelled(scan, path, v, what="the result's masks/")
        else:
            missing.append(v)
            pred = ViewMasks(v, gt.width, gt.height, [])
        overlaps.append(view_overlap(gt, pred))
        progress((k + 1) / len(views), f"association {k + 1}/{len(views)}")
    return overlaps, missing


def _read_json(path: Path, what: str):
    if not path.is_file():
        raise FormatError(path, "file not found", hint=f"{what}")
    try:
        return json.loads(path.read_text())
    except (UnicodeDecodeError, json.JSONDecodeError) as exc:
        raise FormatError(path, f"not valid JSON ({exc})") from exc


def gt_boxes(scan: ScanDir) -> dict[str, list[Box]]:
    path = scan.gt.root / "boxes.json"
    if not path.is_file():
        raise FormatError(path, "file not found", hint="detection metrics need gt/boxes.json")
    return boxes_from_json(scan.gt.boxes, path, classes=scan.classes, need_score=False)


def association_metrics(overlaps: list[ViewOverlap]) -> dict:
    scores = association_scores(overlaps)
    return {"pooled": scores["pooled"].to_dict(), "gaga_per_view_mean": scores["gaga"].to_dict(),
            "pooled_ignoring_off_gt_ids": scores["ignore_off_gt"].to_dict(),
            "unique_ids": unique_ids(overlaps), "temporal_f1": temporal_f1(overlaps, WINDOW_SIZES),
            "errors": error_breakdown(overlaps, scores["pooled"]),
            "matches": [list(m) for m in scores["pooled"].matches]}


def run_evaluation(scan_root: str | Path, out_root: str | Path, progress: ProgressFn = no_progress,
                   *, plot: bool = True) -> dict:
    """Score the result directory ``out_root`` against ``scan_root``/gt; writes OUT/metrics.json
    (and OUT/temporal_f1.png) and returns the same dict."""
    t0 = time.perf_counter()
    scan = ScanDir(scan_root)
    out_root = Path(out_root)
    if not out_root.is_dir():
        raise InputError(f"{out_root}: result directory not found")
    views = ordered_test_views(scan)
    overlaps, missing = association_overlaps(scan, out_root, views, lambda f, m="": progress(0.8 * f, m))
    assoc = association_metrics(overlaps)
    assoc["views_without_result_masks"] = missing
    progress(0.85, "detection")
    det_path = out_root / "detections.json"
    dets = boxes_from_json(_read_json(det_path, "the codebook stage writes detections.json"), det_path,
                           classes=scan.classes, need_score=True)
    detection = detection_scores(views, dets, gt_boxes(scan))
    codebook: dict[str, Any] = {}
    cb_path = out_root / "codebook.json"
    if cb_path.is_file():
        doc = _read_json(cb_path, "")
        if isinstance(doc, dict):
            codebook = {"method": doc.get("method"), "n_objects": len(doc.get("objects") or []),
                        "timings_s": doc.get("timings_s") or {}}
            if isinstance(doc.get("corrections"), dict):  # a corrected result (splatscan edit ... apply)
                codebook["corrections"] = {k: doc["corrections"].get(k) for k in ("n_edits", "assets_corrected")}
    metrics = {"format": METRICS_FORMAT, "scan": str(scan.root), "result": str(out_root),
               "method": codebook.get("method"), "n_test_views": len(views), "conventions": CONVENTIONS,
               "association": assoc, "detection": detection, "codebook": codebook}
    from splatscan.evaluate.edits import edits_to_correct, truth_nesting
    from splatscan.inventory import read_inventory

    labels = {a.object_id: a.label for a in read_inventory(out_root)} if cb_path.is_file() else {}
    nesting = truth_nesting(scan, views)
    metrics["edits_to_correct"] = edits_to_correct(overlaps, labels, scan.gt.boxes, views, nesting)[0]
    from splatscan.evaluate.register import register_metrics

    register = register_metrics(scan.root, out_root, assoc["matches"])
    if register is not None:
        metrics["register"] = register
    from splatscan.evaluate.checks import checks_metrics

    checks = checks_metrics(scan.root, out_root, assoc["matches"])
    if checks is not None:
        metrics["checks"] = checks
    from splatscan.design.evaluate import design_metrics

    design = design_metrics(scan.root, out_root, assoc["matches"])
    if design is not None:
        metrics["design"] = design
    metrics["eval_time_s"] = round(time.perf_counter() - t0, 3)
    if plot:
        from splatscan.evaluate.plots import plot_temporal

        name = codebook.get("method") or "prediction"
        plot_temporal({name: assoc["temporal_f1"]}, {name: assoc["pooled"]["f1"]}, out_root / "temporal_f1.png",
                      title=f"Temporal F1 — {scan.name}")
        metrics["temporal_plot"] = str(out_root / "temporal_f1.png")
        try:
            figure = error_figure(scan, out_root, assoc["errors"], out_root / "association_errors.png", overlaps)
        except Exception as exc:  # a picture is a by-product: report it, keep the metrics
            metrics["association_errors_plot_error"] = f"{type(exc).__name__}: {exc}"
        else:
            if figure is not None:
                metrics["association_errors_plot"] = str(figure)
    tmp = out_root / "metrics.json.tmp"
    tmp.write_text(json.dumps(metrics, indent=1))
    tmp.replace(out_root / "metrics.json")
    progress(1.0, "done")
    return metrics


def error_figure(scan: ScanDir, out_root: Path, errors: dict, path: Path,
                 overlaps: list[ViewOverlap] | None = None) -> Path | None:
    """Write the association error figure of the result ``out_root`` (its metrics' ``errors``)
    to ``path``; the overlaps are recomputed when not given. None: nothing wrong to show."""
    from splatscan.evaluate.error_figure import plot_association_errors

    if overlaps is None:
        overlaps, _ = association_overlaps(scan, out_root, ordered_test_views(scan))

    def read_view(v: str) -> tuple[ViewMasks, ViewMasks]:
        gt = scan.gt.association(v)
        path = out_root / "masks" / f"{v}.json"
        pred = (_read_relabelled(scan, path, v, what="masks/") if path.is_file()
                else ViewMasks(v, gt.width, gt.height, []))
        return gt, pred

    return plot_association_errors(scan, overlaps, errors, read_view, path)


def per_view_boxes(scan: ScanDir, views: list[str]) -> dict[str, list[Box]]:
    """The per-view detector baseline: each input mask's own box, label and score."""
    out = {}
    for v in views:
        if not scan.has_masks(v):
            raise FormatError(scan.mask_path(v), "file not found", hint="the per-view baseline scores the input masks")
        boxes = []
        for m in scan.read_masks(v).masks:
            if m.area > 0:
                assert m.score is not None  # read_masks needs every mask's score
                boxes.append(Box(m.label, as_xywh(m.bbox), float(m.score)))
        out[v] = boxes
    return out


def run_per_view_evaluation(scan_root: str | Path, progress: ProgressFn = no_progress) -> dict:
    """Detection metrics of the per-view detector baseline (masks/<view>.json) on the test views."""
    scan = ScanDir(scan_root)
    views = ordered_test_views(scan)
    progress(0.1, "reading masks")
    dets = per_view_boxes(scan, views)
    progress(0.6, "detection")
    detection = detection_scores(views, dets, gt_boxes(scan))
    progress(1.0, "done")
    return {"format": METRICS_FORMAT, "scan": str(scan.root), "method": "per-view", "n_test_views": len(views),
            "conventions": {"detection": CONVENTIONS["detection"]}, "detection": detection}
