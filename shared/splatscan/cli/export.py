"""``splatscan export``: the register of a result as IFC4, COBie, GeoJSON, CSV or per-asset PLY."""

from __future__ import annotations

from pathlib import Path

import typer

from splatscan.cli.app import app
from splatscan.errors import InputError

_FORMATS = "ifc|cobie|cobie-csv|geojson|csv|ply"


@app.command()
def export(
    scan: Path = typer.Argument(..., help="scan directory (gaussians.ply is read by --format ply)"),
    result: Path = typer.Argument(..., help="result directory with register/register.json "
                                  "(`splatscan register SCAN RESULT`)"),
    fmt: str = typer.Option(..., "--format", "-f", help=f"{_FORMATS}: IFC4 file, COBie 2.4 workbook, COBie CSV "
                            "folder, GeoJSON folder (one file per storey), inventory CSV, folder of per-asset PLYs"),
    out: Path = typer.Option(..., "--out", "-o", help="the file (ifc, cobie, csv) or folder (cobie-csv, geojson, "
                             "ply) to write; a file format given an existing folder writes <scan><suffix> in it"),
    comparison: Path = typer.Option(None, "--comparison", help="a `splatscan compare` folder of this result (a "
                                    "re-scan): matched assets get the baseline's GlobalIds, IFC/COBie tags the "
                                    "stable ids; default the newest RESULT/comparisons/*/, if any"),
) -> None:
    """Export the asset register (docs/register.md, "Exports")."""
    from rich.console import Console

    from splatscan.register.exports import EXPORT_FORMATS
    from splatscan.register.exports import export as run_export

    fmt = fmt.strip().lower()
    if fmt not in EXPORT_FORMATS:
        raise InputError(f"--format {fmt!r}: expected one of {', '.join(EXPORT_FORMATS)}")
    if not scan.is_dir():
        raise InputError(f"{scan}: scan directory not found")
    if not result.is_dir():
        raise InputError(f"{result}: result directory not found")
    if comparison is not None and not (comparison / "changes.json").is_file():
        raise InputError(f"--comparison {comparison}: no changes.json (run `splatscan compare ... --out {comparison}`)")
    console = Console()
    with console.status(f"writing {fmt}"):
        paths = run_export(fmt, scan, result, out, comparison)
    shown = paths if len(paths) <= 12 else paths[:10]
    for p in shown:
        console.print(str(p), highlight=False)
    if len(paths) > len(shown):
        console.print(f"... and {len(paths) - len(shown)} more files in {out}", highlight=False)
    console.print(f"[green]{fmt}[/]: {len(paths)} file(s) written")
