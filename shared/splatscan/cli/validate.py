"""`splatscan validate SCAN`: read every file of a scan through its reader."""

from pathlib import Path

import typer
from rich.console import Console

from splatscan.cli.app import app


@app.command()
def validate(scan: Path = typer.Argument(..., help="scan directory (docs/formats.md)"),
             skip_gaussians: bool = typer.Option(False, help="do not read gaussians.ply")) -> None:
    """Check a scan directory against docs/formats.md; prints what it holds or the first problem."""
    from splatscan.scene import ScanDir

    s = ScanDir(scan)
    report = s.validate(gaussians=not skip_gaussians)
    con = Console()
    con.print(f"[bold green]ok[/] {scan}: '{s.name}', {len(s.classes)} classes")
    for k, v in report.items():
        con.print(f"  {k}: {v}")
    if s.has_gt:
        con.print(f"  ground truth: {len(s.gt.objects)} objects, {len(s.gt.test_views)} test views")
