"""``splatscan design-check``: the scan against the building's IFC design model."""

from __future__ import annotations

from pathlib import Path

import typer

from splatscan.cli.app import app


@app.command("design-check")
def design_check(
    scan: Path = typer.Argument(..., help="scan directory (cameras, gaussians.ply or depth/ for what was seen)"),
    result: Path = typer.Argument(..., help="result directory with register/register.json (`splatscan register`)"),
    design: Path = typer.Option(..., "--design", help="the design model, an IFC STEP file (IFC2X3, IFC4, IFC4X3)"),
    map_file: Path = typer.Option(None, "--map", help="JSON or YAML rules mapping IFC classes and types to the "
                                  "scan's classes, before the default table (docs/design-check.md)"),
    out: Path = typer.Option(None, "--out", "-o", help="output folder (default RESULT/design)"),
    frame: str = typer.Option("auto", help="auto: fit the design's frame to the register's; building: the design "
                              "is already in the register's building frame"),
    max_mb: float = typer.Option(200.0, "--max-mb", help="largest design model read, MB"),
) -> None:
    """Check every designed door, window, extinguisher, alarm, sign and luminaire against the
    scan: installed, displaced, other_type, missing, not_seen; assets not in the design."""
    from rich.console import Console
    from rich.table import Table

    from splatscan.design.params import DesignParams
    from splatscan.design.run import run_design_check
    from splatscan.errors import InputError

    if not scan.is_dir():
        raise InputError(f"{scan}: scan directory not found")
    if not result.is_dir():
        raise InputError(f"{result}: result directory not found")
    console = Console()
    params = DesignParams(max_ifc_mb=max_mb, frame=frame)
    with console.status("design check") as status:
        summary = run_design_check(scan, result, design, params, lambda f, m="": status.update(f"design check: {m}"),
                                   map_path=map_file, out_dir=out)
    table = Table(title=f"design check ({summary['alignment']} alignment)")
    table.add_column("status")
    table.add_column("count", justify="right")
    for k, v in summary["summary"].items():
        table.add_row(k, str(v))
    console.print(table)
    if summary["alignment"] == "untrusted":
        console.print("[yellow]the design could not be aligned to the scan with confidence: nothing was compared; "
                      "design_check.json's alignment.reasons says why[/yellow]")
    console.print(f"written to {summary['out']}: " + ", ".join(summary["files"]), highlight=False)
