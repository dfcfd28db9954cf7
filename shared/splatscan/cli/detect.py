"""``splatscan detect``: the 2D detection stage (OWLv2 boxes + SAM masks, or the simulated detector)."""

from __future__ import annotations

import json
import re
from pathlib import Path

import typer

from splatscan.cli.app import app
from splatscan.detect.run import DetectParams

D = DetectParams()  # the option defaults are the stage's own, so the two cannot drift


@app.command()
def detect(
    scan: Path = typer.Argument(..., help="Scan directory (scan.json, images/, sparse/0)."),
    classes: Path | None = typer.Option(None, "--classes", help="Class file (YAML/JSON/txt) with optional "
                                           "per-class thresholds and prompts; default: scan.json's classes."),
    detector: str = typer.Option(D.detector, "--detector", help="owlv2-sam | simulated (synthetic scans)."),
    owlv2: Path | None = typer.Option(None, "--owlv2", help="OWLv2 model folder "
                                         "(google/owlv2-large-patch14-ensemble, transformers layout)."),
    sam: Path | None = typer.Option(None, "--sam", help="SAM checkpoint, e.g. sam_vit_h_4b8939.pth."),
    sam_type: str = typer.Option(D.sam_type, "--sam-type", help="vit_h | vit_l | vit_b | auto (from the weights, "
                                 "or a <checkpoint>.json config beside the checkpoint)."),
    device: str = typer.Option(D.device, "--device", help="auto (CUDA when present) | cpu | cuda | cuda:N."),
    batch: int = typer.Option(D.batch, "--batch", help="Views per model batch."),
    box_threshold: float = typer.Option(D.box_threshold, "--box-threshold", help="Default OWLv2 box score threshold."),
    nms_iou: float = typer.Option(D.nms_iou, "--nms-iou", help="Per-class NMS IoU threshold."),
    min_confidence: float = typer.Option(D.min_confidence, "--min-confidence",
                                         help="Drop masks with OWLv2 score x SAM IoU below this."),
    max_boxes: int = typer.Option(D.max_boxes, "--max-boxes", help="At most this many boxes per view."),
    noise: str = typer.Option(D.noise, "--noise", help="Simulated detector: noise profile."),
    seed: int = typer.Option(D.seed, "--seed", help="Simulated detector: random seed."),
    overwrite: bool = typer.Option(D.overwrite, "--overwrite", help="Redo views that already have masks."),
) -> None:
    """Detect the scan's classes in every view and write masks/<view>.json (views done are skipped)."""
    from rich.progress import (
        BarColumn,
        MofNCompleteColumn,
        Progress,
        TextColumn,
        TimeElapsedColumn,
        TimeRemainingColumn,
    )

    from splatscan.detect.run import run_detection

    params = DetectParams(detector=detector, owlv2=str(owlv2) if owlv2 else None, sam=str(sam) if sam else None,
                          sam_type=sam_type, device=device, batch=batch, box_threshold=box_threshold,
                          nms_iou=nms_iou, min_confidence=min_confidence, max_boxes=max_boxes,
                          classes_file=str(classes) if classes else None, noise=noise, seed=seed,
                          overwrite=overwrite)
    columns = (TextColumn("[bold]detect[/]"), BarColumn(), MofNCompleteColumn(),
               TextColumn("{task.fields[rate]} views/s"), TimeElapsedColumn(), TextColumn("ETA"),
               TimeRemainingColumn())
    with Progress(*columns, transient=False) as bar:
        task = bar.add_task("detect", total=None, rate="-")

        def progress(fraction: float, message: str = "") -> None:
            m = re.match(r"(\d+)/(\d+) views", message)  # run_detection reports "done/total views"
            if m is None:
                bar.update(task, total=1, completed=fraction)
                return
            bar.update(task, total=int(m[2]), completed=int(m[1]))
            speed = bar.tasks[0].speed
            bar.update(task, rate=f"{speed:.2f}" if speed else "-")

        summary = run_detection(scan, params, progress)
    typer.echo(json.dumps(summary, indent=1))
