"""``splatscan codebook``: build the 3D object codebook of a scan (paper §3.2-3.3)."""

from __future__ import annotations

import json
from pathlib import Path
from typing import List, Optional

import typer

from splatscan.cli.app import app


@app.command()
def codebook(
    scan: Path = typer.Argument(..., help="Scan directory (gaussians.ply, sparse/0, masks/, optional depth/)."),
    out: Path = typer.Option(..., "--out", help="Result directory to write (codebook.json, masks/, ...)."),
    method: str = typer.Option("ours", "--method", help="ours | gaga (the GAGA association baseline)."),
    preset: str = typer.Option("default", "--preset", help="default (the best measured: the splat cleaned of "
                               "haze and floaters, ...) | paper (the paper's method exactly)."),
    without: Optional[List[str]] = typer.Option(None, "--without", help="Ablation: skip or replace a step "
                                                "(depth | semantic | filter1 | spatial | filter2 | "
                                                "object_filter | outliers); repeatable."),
    set_: Optional[List[str]] = typer.Option(None, "--set", help="Override a parameter, e.g. "
                                             "--set tau_overlap=0.25; repeatable."),
) -> None:
    """Associate every view's 2D masks into 3D objects and write the result directory."""
    from rich.progress import BarColumn, Progress, TextColumn, TimeElapsedColumn

    from splatscan.codebook.build import CodebookParams, run_codebook
    from splatscan.errors import InputError
    from splatscan.scene import ScanDir

    overrides = {}
    for item in set_ or []:
        if "=" not in item:
            raise InputError(f"--set {item}: expected key=value")
        k, v = item.split("=", 1)
        overrides[k.strip()] = v.strip()
    base = CodebookParams.from_preset(preset, method=method, without=tuple(without or ()))
    params = CodebookParams.from_overrides(base, **overrides)
    with Progress(TextColumn("{task.description}"), BarColumn(), TextColumn("{task.percentage:>3.0f}%"),
                  TimeElapsedColumn(), transient=True) as bar:
        task = bar.add_task("codebook", total=1.0)

        def progress(fraction: float, message: str = "") -> None:
            bar.update(task, completed=fraction, description=message or "codebook")

        summary = run_codebook(scan, out, params, progress, detection_views=ScanDir(scan).detection_views())
    typer.echo(json.dumps(summary, indent=1))
