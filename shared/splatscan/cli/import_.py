"""``splatscan import``: a COLMAP model + 3DGS PLY made elsewhere -> a scan directory."""

from __future__ import annotations

import json
from pathlib import Path

import typer

from splatscan.cli.app import app


@app.command("import")
def import_(
    colmap: Path = typer.Option(..., "--colmap", help="COLMAP model folder (or a folder with sparse/0); "
                                "PINHOLE / SIMPLE_PINHOLE cameras (undistort first)."),
    ply: Path = typer.Option(..., "--ply", help="3DGS PLY in the INRIA layout, in the model's world frame."),
    out: Path = typer.Option(..., "--out", help="New scan directory."),
    name: str = typer.Option(..., "--name", help="Scan name."),
    classes: Path | None = typer.Option(None, "--classes", help="Target classes: JSON list or one per line "
                                           "(default: the paper's 8 Cory 3rd Floor classes)."),
    images: Path | None = typer.Option(None, "--images", help="Folder with the model's images (copied)."),
    frame_check: bool = typer.Option(True, "--frame-check/--no-frame-check",
                                     help="Refuse a PLY that is not in the COLMAP world frame."),
) -> None:
    """Validate and import a reconstruction (INRIA 3DGS, gsplat, nerfstudio exports)."""
    from splatscan.capture.classes import DEFAULT_CLASSES, read_classes_file
    from splatscan.reconstruct.importer import import_reconstruction

    cls = read_classes_file(classes) if classes else list(DEFAULT_CLASSES)
    summary = import_reconstruction(colmap, ply, out, name=name, classes=cls, images=images,
                                    frame_check=frame_check)
    typer.echo(json.dumps(summary, indent=1))
