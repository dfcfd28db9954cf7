"""``splatscan evaluate``: score a result directory (or the per-view baseline) against gt/."""

from __future__ import annotations

import json
from pathlib import Path

import typer

from splatscan.cli.app import app
from splatscan.errors import InputError


def _pct(x) -> str:
    return "—" if x is None else f"{100 * x:.2f}"


def print_association_errors(console, errors: dict) -> None:
    from rich.table import Table

    t = Table(title="Association errors (why ids are unmatched)")
    t.add_column("ground-truth objects")
    t.add_column("#", justify="right")
    t.add_column("predicted ids")
    t.add_column("#", justify="right")
    gt_rows = [("matched", "matched"), ("merged into a larger id", "merged"), ("split over several ids", "split"),
               ("missed (no id on most pixels)", "missed"), ("other", "other")]
    pred_rows = [("matched", "matched"), ("holding an object, too large", "merge"),
                 ("fragment of an object", "fragment"), ("inside an object of another label", "wrong_label"),
                 ("off every GT object (false-positive masks)", "off_gt"), ("mixed", "mixed")]
    for k in range(max(len(gt_rows), len(pred_rows))):
        g = gt_rows[k] if k < len(gt_rows) else ("", None)
        p = pred_rows[k] if k < len(pred_rows) else ("", None)
        t.add_row(g[0], "" if g[1] is None else str(errors["gt"][g[1]]),
                  p[0], "" if p[1] is None else str(errors["predicted"][p[1]]))
    console.print(t)
    big = errors.get("largest_merge")
    console.print(f"ids holding most of 2+ objects: {errors['merging_ids']} (holding {errors['gt_in_merging_ids']} "
                  f"objects)" + (f"; the largest holds {big['n_gt']} ({', '.join(big['gt_labels'])})" if big else ""))


def print_metrics(metrics: dict) -> None:
    from rich.console import Console
    from rich.table import Table

    console = Console()
    assoc = metrics.get("association")
    if assoc:
        t = Table(title=f"Mask association ({metrics['n_test_views']} test views)")
        for col in ("variant", "mIoU", "Precision", "Recall", "F1", "TP", "#GT ids", "#pred ids"):
            t.add_column(col, justify="right" if col != "variant" else "left")
        for key, name in (("pooled", "pooled IoU (primary)"), ("gaga_per_view_mean", "GAGA per-view mean IoU"),
                          ("pooled_ignoring_off_gt_ids", "pooled, off-GT ids ignored (diagnostic)")):
            s = assoc.get(key)
            if s is None:
                continue
            t.add_row(name, _pct(s["miou"]), _pct(s["precision"]), _pct(s["recall"]), _pct(s["f1"]),
                      str(s["tp"]), str(s["n_gt"]), str(s["n_pred"]))
        console.print(t)
        if assoc.get("errors"):
            print_association_errors(console, assoc["errors"])
        tf = Table(title="Temporal F1 (mean over windows)")
        tf.add_column("batch size")
        tf.add_column("windows", justify="right")
        tf.add_column("mean F1", justify="right")
        for size, d in assoc["temporal_f1"].items():
            tf.add_row(size, str(len(d["windows"])), _pct(d["mean_f1"]))
        console.print(tf)
    det = metrics["detection"]
    t = Table(title=f"Detection ({det['n_views']} test views, {det['n_gt']} GT boxes, {det['n_det']} detections)")
    for col in ("class", "AP@0.5", "LAMR", "COCO AP", "COCO AP50", "#GT", "#det", "#TP"):
        t.add_column(col, justify="right" if col != "class" else "left")
    coco = det.get("coco") or {"per_class": {}}
    for c in det["classes"]:
        p = det["per_class"][c]
        cc = coco["per_class"].get(c, {})
        t.add_row(c, _pct(p["ap50"]), _pct(p["lamr"]), _pct(cc.get("ap")), _pct(cc.get("ap50")),
                  str(p["n_gt"]), str(p["n_det"]), str(p["n_tp"]))
    t.add_section()
    t.add_row("mean", _pct(det["map50"]), _pct(det["mlamr"]), _pct(coco.get("ap")), _pct(coco.get("ap50")),
              str(det["n_gt"]), str(det["n_det"]), "")
    console.print(t)
    if metrics.get("association_errors_plot"):
        console.print(f"where ids go wrong: {metrics['association_errors_plot']}")
    if det.get("ignored_classes"):
        console.print(f"[yellow]not scored (no ground truth in the test views):[/] {det['ignored_classes']}")
    fix = metrics.get("edits_to_correct")
    if fix:
        console.print(f"edits to a correct inventory: {fix['total']} ({fix['relabel']} relabels, {fix['delete']} "
                      f"deletions, {fix['merge']} merges of {fix['assets_merged']} assets, {fix['split']} splits, "
                      f"{fix['add']} additions) for {fix['n_true_objects']} true objects", highlight=False)


def print_change_metrics(metrics: dict) -> None:
    from rich.console import Console
    from rich.table import Table

    console = Console()
    r = metrics["registration"]
    console.print(f"registration: translation error {r['translation_error_m'] * 100:.2f} cm (max over cameras "
                  f"{r['max_error_m'] * 100:.2f} cm), rotation error {r['rotation_error_deg']:.3f}°, "
                  f"scale error {r['scale_error'] * 100:.3f} %")
    t = Table(title="Change detection (gt swapped = predicted relabelled)")
    for col in ("class", "precision", "recall", "recall (observed)", "support", "predicted"):
        t.add_column(col, justify="left" if col == "class" else "right")
    for cls in ("moved", "removed", "added", "relabelled"):
        m = metrics["changes"][cls]
        t.add_row(cls, _pct(m["precision"]), _pct(m["recall"]), _pct(m["recall_observed"]), str(m["support"]),
                  str(m["predicted"]))
    console.print(t)
    u = metrics["changes"]["unchanged_as_moved"]
    console.print(f"unchanged reported as moved: {_pct(u['rate'])} % ({u['moved']} of {u['pairs']})")
    v = metrics["changes"].get("unverified")
    if v and v["claims"]:
        console.print(f"unverified claims (no view of the other capture saw the place): {v['claims']}, "
                      f"{v['of_gt_changes']} of them true changes")


@app.command()
def evaluate(
    scan: Path = typer.Argument(..., help="scan directory with gt/"),
    out: Path | None = typer.Argument(None, help="result directory of `splatscan codebook` (omit with --per-view)"),
    json_path: Path | None = typer.Option(None, "--json", help="also write the metrics to this file"),
    per_view: bool = typer.Option(False, "--per-view", help="score the per-view detector baseline: the input "
                                  "masks' own boxes and scores (masks/<view>.json) on the test views"),
    plot: bool = typer.Option(True, help="write OUT/temporal_f1.png"),
) -> None:
    """Mask association (mIoU, P, R, F1, temporal F1) and detection (AP@0.5, LAMR, COCO AP)
    against gt/; writes OUT/metrics.json."""
    from rich.progress import Progress

    from splatscan.evaluate.run import run_evaluation, run_per_view_evaluation

    if per_view and out is not None:
        raise InputError("--per-view scores the scan's own masks; give no result directory with it")
    if not per_view and out is None:
        raise InputError("give the result directory OUT (or --per-view for the per-view detector baseline)")
    from splatscan.compare.run import is_comparison

    if out is not None and is_comparison(out):  # OUT is a `splatscan compare` folder: score the changes
        from splatscan.evaluate.changes import run_change_evaluation

        metrics = run_change_evaluation(scan, out)
        print_change_metrics(metrics)
        if json_path is not None:
            json_path.parent.mkdir(parents=True, exist_ok=True)
            json_path.write_text(json.dumps(metrics, indent=1))
        return
    with Progress(transient=True) as bar:
        task = bar.add_task("evaluating", total=1.0)

        def progress(fraction: float, message: str = "") -> None:
            bar.update(task, completed=fraction, description=message or "evaluating")

        # the checks above: OUT is given exactly when not --per-view
        metrics = run_per_view_evaluation(scan, progress) if out is None else run_evaluation(scan, out, progress,
                                                                                             plot=plot)
    print_metrics(metrics)
    if json_path is not None:
        json_path.parent.mkdir(parents=True, exist_ok=True)
        json_path.write_text(json.dumps(metrics, indent=1))
