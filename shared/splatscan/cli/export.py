"""``splatscan export``: the register of a result in one of the export formats
(``splatscan.register.exports.FORMATS``: IFC4, COBie, GeoJSON, CSV, per-asset PLY, …)."""

from __future__ import annotations

from pathlib import Path

import typer

from splatscan.cli.app import app
from splatscan.errors import InputError


def _formats_help() -> str:
    from splatscan.register.exports import FORMATS

    return "; ".join(f"{f.name}: {f.title}" for f in FORMATS.values())


@app.command("export-formats")
def export_formats() -> None:
    """List the export formats of `splatscan export --format` (and of GET /v1/export-formats)."""
    from rich.console import Console
    from rich.table import Table

    from splatscan.register.exports import FORMATS

    t = Table(title="Export formats")
    for column in ("format", "what", "writes", "media type"):
        t.add_column(column)
    for f in FORMATS.values():
        t.add_row(f.name, f.title, f"a folder (served as <name>.{f.download_suffix})" if f.folder else
                  f"a file <name>{f.suffix}", f.media_type)
    Console().print(t)


@app.command()
def export(
    scan: Path = typer.Argument(..., help="scan directory (gaussians.ply is read by --format ply)"),
    result: Path = typer.Argument(..., help="result directory with register/register.json "
                                  "(`splatscan register SCAN RESULT`)"),
    fmt: str = typer.Option(..., "--format", "-f", help="the format: `splatscan export-formats` lists them"),
    out: Path = typer.Option(..., "--out", "-o", help="the file (a file format: ifc, cobie, csv) or folder (a folder "
                             "format: cobie-csv, geojson, ply) to write; a file format given an existing folder "
                             "writes <scan><suffix> in it"),
    comparison: Path = typer.Option(None, "--comparison", help="a `splatscan compare` folder of this result (a "
                                    "re-scan): matched assets get the baseline's GlobalIds, IFC/COBie tags the "
                                    "stable ids; default the newest RESULT/comparisons/*/, if any"),
) -> None:
    """Export the asset register (docs/register.md, "Exports")."""
    from rich.console import Console

    from splatscan.compare.exports import export as run_export
    from splatscan.register.exports import FORMATS

    fmt = fmt.strip().lower()
    if fmt not in FORMATS:
        raise InputError(f"--format {fmt!r}: expected one of {', '.join(FORMATS)} ({_formats_help()})")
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
