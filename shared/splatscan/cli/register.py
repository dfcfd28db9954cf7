"""``splatscan register``: storeys, rooms, oriented boxes and evidence for a codebook result."""

from __future__ import annotations

from pathlib import Path

import typer

from splatscan.cli.app import app


def _floats(text: str | None, n: int, what: str) -> tuple[float, ...] | None:
    from splatscan.errors import InputError

    if text is None:
        return None
    try:
        vals = tuple(float(v) for v in text.split(","))
    except ValueError:
        vals = ()
    if len(vals) != n:
        raise InputError(f"{what} {text!r}: expected {n} comma-separated numbers")
    return vals


@app.command()
def register(
    scan: Path = typer.Argument(..., help="Scan directory (gaussians.ply, sparse/0, images/)."),
    result: Path = typer.Argument(..., help="Its codebook result directory; register/ and labels.npy are added."),
    reference: str | None = typer.Option(None, "--reference", help="Scale from a known distance: "
                                            "AX,AY,AZ,BX,BY,BZ,METRES (two world points and their true distance)."),
    capture_height: float | None = typer.Option(None, "--capture-height", help="Scale from the drone's mean "
                                                   "height above the floor, metres."),
    doorway: float = typer.Option(1.3, "--doorway", help="The widest opening that still separates two rooms, m."),
) -> None:
    """Place every asset in its storey and room, in metres, with an oriented box and its evidence."""
    from rich.console import Console
    from rich.progress import BarColumn, Progress, TextColumn, TimeElapsedColumn
    from rich.table import Table

    from splatscan.register.model import read_register
    from splatscan.register.params import RegisterParams
    from splatscan.register.run import run_register

    params = RegisterParams(reference=_floats(reference, 7, "--reference"), capture_height=capture_height,
                            doorway_m=doorway)
    params.check()
    with Progress(TextColumn("register"), BarColumn(), TextColumn("{task.fields[msg]}"), TimeElapsedColumn()) as bars:
        task = bars.add_task("register", total=1.0, msg="")
        summary = run_register(scan, result, params, lambda f, m="": bars.update(task, completed=f, msg=m))
    reg = read_register(result)
    console = Console()
    t = Table(title=f"{len(reg.storeys)} storey(s), {len(reg.rooms)} room(s), {len(reg.assets)} assets "
                    f"(scale: {reg.frame.scale_source})")
    for col in ("room", "storey", "area m²", "assets"):
        t.add_column(col, justify="left" if col in ("room", "storey") else "right")
    for r in reg.rooms:
        t.add_row(r.name, r.storey, f"{r.area_m2:.1f}", str(len(reg.assets_in(r.id))))
    t.add_row("unassigned", "", "", str(summary["unassigned"]))
    console.print(t)
    console.print(f"register: {summary['register']}\nfloor plan: {Path(result) / 'register' / 'floorplan.png'}")
