"""``splatscan codebook``: build the 3D object codebook of a scan (paper §3.2-3.3)."""

from __future__ import annotations

import json
from pathlib import Path

import typer

from splatscan.cli.app import app


@app.command()
def codebook(
    scan: Path | None = typer.Argument(None, help="Scan directory (gaussians.ply, sparse/0, masks/, "
                                          "optional depth/)."),
    out: Path | None = typer.Option(None, "--out", help="Result directory to write (codebook.json, masks/, ...)."),
    method: str = typer.Option("ours", "--method", help="ours | gaga (the GAGA association baseline)."),
    preset: str = typer.Option("default", "--preset", help="default (the best measured: the splat cleaned of "
                               "haze and floaters, ...) | paper (the paper's method exactly)."),
    without: list[str] | None = typer.Option(None, "--without", help="Ablation: skip or replace a step "
                                                "(depth | semantic | filter1 | spatial | filter2 | "
                                                "object_filter | outliers); repeatable."),
    set_: list[str] | None = typer.Option(None, "--set", help="Override a parameter, e.g. "
                                             "--set tau_overlap=0.25; repeatable (--params lists them)."),
    list_params: bool = typer.Option(False, "--params", help="List every parameter: its value in each preset "
                                     "and what it does; then exit."),
    shards: str | None = typer.Option(None, "--shards", help="K | auto: cut the views into K spatially "
                                         "coherent shards run in parallel and merged (docs/shards.md); "
                                         "= --set shards=K."),
) -> None:
    """Associate every view's 2D masks into 3D objects and write the result directory."""
    if list_params:
        _print_params()
        return
    if scan is None or out is None:
        from splatscan.errors import InputError

        raise InputError("splatscan codebook: give SCAN and --out OUT (or --params to list the parameters)")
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
    if shards is not None:
        overrides["shards"] = shards
    base = CodebookParams.from_preset(preset, method=method, without=tuple(without or ()))
    params = CodebookParams.from_overrides(base, **overrides)
    with Progress(TextColumn("{task.description}"), BarColumn(), TextColumn("{task.percentage:>3.0f}%"),
                  TimeElapsedColumn(), transient=True) as bar:
        task = bar.add_task("codebook", total=1.0)

        def progress(fraction: float, message: str = "") -> None:
            bar.update(task, completed=fraction, description=message or "codebook")

        summary = run_codebook(scan, out, params, progress, detection_views=ScanDir(scan).detection_views())
    typer.echo(json.dumps(summary, indent=1))


def _print_params() -> None:
    import dataclasses

    from rich.console import Console
    from rich.table import Table

    from splatscan.codebook.build import PRESETS, CodebookParams

    presets = {name: CodebookParams.from_preset(name) for name in PRESETS}
    docs = CodebookParams.field_docs()
    t = Table(title="codebook parameters (--set key=value)")
    t.add_column("parameter", style="bold")
    for name in presets:
        t.add_column(name)
    t.add_column("what it does")
    for f in dataclasses.fields(CodebookParams):
        if f.name in ("preset", "method", "without"):
            continue
        t.add_row(f.name, *(str(getattr(p, f.name)) for p in presets.values()), docs.get(f.name, ""))
    Console().print(t)
