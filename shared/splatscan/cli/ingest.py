"""``splatscan ingest``: a 360° video (or a folder of panoramas / perspective images) -> a scan."""

from __future__ import annotations

import json
from pathlib import Path

import typer

from splatscan.cli.app import app


def bar_progress(label: str):
    """A rich progress bar and the ``progress(fraction, message)`` callback that drives it."""
    from rich.progress import BarColumn, Progress, TextColumn, TimeElapsedColumn, TimeRemainingColumn

    bar = Progress(TextColumn(f"[bold]{label}[/]"), BarColumn(), TextColumn("{task.percentage:>5.1f}%"),
                   TimeElapsedColumn(), TimeRemainingColumn(), TextColumn("{task.fields[msg]}"))
    task = bar.add_task(label, total=1.0, msg="")

    def progress(fraction: float, message: str = "") -> None:
        bar.update(task, completed=fraction, msg=message)

    return bar, progress


@app.command()
def ingest(
    source: Path = typer.Argument(..., help="Equirectangular 360° video (MP4...), or a folder of equirectangular "
                                  "or of perspective images."),
    out: Path = typer.Option(..., "--out", help="New scan directory."),
    fps: float = typer.Option(3.0, "--fps", help="Frames per second sampled from the video (by timestamp)."),
    size: int = typer.Option(768, "--size", help="Side of each square virtual view, pixels."),
    views: int = typer.Option(8, "--views", help="Virtual views per panorama: 8 (4 yaws x pitch -35/+35, "
                              "COLMAP's default), 4 (pitch 0) or 12 (pitch -35/0/+35)."),
    drone_mask: str = typer.Option("none", "--drone-mask", help="'none' or an equirectangular PNG, non-zero on "
                                   "the drone body (fixed in the panorama frame)."),
    name: str | None = typer.Option(None, "--name", help="Scan name (default: the source's name)."),
    classes: Path | None = typer.Option(None, "--classes", help="Target classes: JSON list or one per line "
                                           "(default: the paper's 8 Cory 3rd Floor classes)."),
    image_format: str = typer.Option("png", "--format", help="png | jpg."),
    max_frames: int | None = typer.Option(None, "--max-frames", help="Stop after this many frames."),
) -> None:
    """Sample the video at --fps and cut every panorama into the rig's pinhole views."""
    from splatscan.capture.classes import DEFAULT_CLASSES, read_classes_file
    from splatscan.capture.ingest import IngestParams, run_ingestion

    params = IngestParams(fps=fps, size=size, views=views, drone_mask=None if drone_mask == "none" else drone_mask,
                          name=name, classes=tuple(read_classes_file(classes) if classes else DEFAULT_CLASSES),
                          image_format=image_format, max_frames=max_frames)
    bar, progress = bar_progress("ingest")
    with bar:
        summary = run_ingestion(source, out, params, progress)
    typer.echo(json.dumps(summary, indent=1))
