"""``splatscan render``: look at a scan's Gaussians (one view, colour | depth | alpha), or write
the median depth of every view (depth/<view>.npy) for the codebook stage."""

from __future__ import annotations

from pathlib import Path

import typer

from splatscan.cli.app import app


@app.command()
def render(
    scan: Path = typer.Argument(..., help="Scan directory (sparse/0, gaussians.ply)."),
    view: str | None = typer.Option(None, "--view", help="Render this view to --out."),
    out: Path | None = typer.Option(None, "--out", help="PNG path for --view: colour | depth | alpha."),
    depth: bool = typer.Option(False, "--depth", help="Write depth/<view>.npy (median depth) for every view."),
    backend: str = typer.Option("auto", "--backend", help="auto | cpu | torch | gsplat."),
    resume: bool = typer.Option(True, "--resume/--no-resume", help="--depth: skip views whose file exists."),
    min_opacity: str = typer.Option("0", "--min-opacity",
                                    help="--depth: leave Gaussians below this opacity out of the median depth "
                                         "(translucent haze, floaters); 0 = Luiten's median depth; auto = 0.3 "
                                         "when at most 10% of the Gaussians are below it, else 0."),
    clean: str = typer.Option("on", "--clean", help="--depth: on = render from the splat's surface Gaussians "
                              "only (haze and floaters left out, as the codebook's default preset does); off = "
                              "every Gaussian (the paper's preset)."),
    background: str = typer.Option("0,0,0", "--background", help="--view: background colour r,g,b in [0, 1]."),
) -> None:
    """Render one view as a preview PNG (--view NAME --out PNG) or every view's median depth (--depth)."""
    from splatscan.errors import InputError
    from splatscan.scene import ScanDir

    if (view is None) == (not depth):
        raise InputError("splatscan render: give either --view NAME --out PNG or --depth")
    sd = ScanDir(scan)
    if depth:
        from splatscan.scene.depth_record import parse_min_opacity

        if clean not in ("on", "off"):
            raise InputError(f"--clean {clean!r}: choose on or off")
        # a bad value fails before the bar
        _render_depth(sd, backend, resume, parse_min_opacity(min_opacity), clean == "on")
        return
    if out is None:
        raise InputError("splatscan render --view: --out PNG is required")
    cams = sd.cameras
    if view not in cams:
        names = list(cams)
        raise InputError(f"{scan}: view '{view}' is not in sparse/0 ({len(names)} views, e.g. {names[:3]})")
    try:
        bg = [float(v) for v in background.split(",")]
        assert len(bg) == 3
    except (ValueError, AssertionError):
        raise InputError(f"--background: '{background}' is not r,g,b (three numbers in [0, 1])") from None
    import numpy as np
    from PIL import Image

    from splatscan.render import rasterize
    from splatscan.render.preview import preview_image

    res = rasterize(sd.gaussians(), cams[view], outputs=("rgb", "alpha", "median_depth"),
                    backend=backend, background=bg)
    out.parent.mkdir(parents=True, exist_ok=True)
    Image.fromarray(preview_image(res)).save(out)
    md = res["median_depth"]
    finite = np.isfinite(md)
    typer.echo(f"wrote {out} ({cams[view].width}x{cams[view].height}: colour | median depth "
               f"{np.nanmin(md) if finite.any() else float('nan'):.2f}-"
               f"{np.nanmax(md) if finite.any() else float('nan'):.2f} m | alpha; "
               f"{finite.mean():.1%} of pixels have a median depth)")


def _render_depth(sd, backend: str, resume: bool, min_opacity: float | str, clean: bool) -> None:
    from rich.progress import (
        BarColumn,
        MofNCompleteColumn,
        Progress,
        TextColumn,
        TimeElapsedColumn,
        TimeRemainingColumn,
    )

    from splatscan.render import render_depth_files
    from splatscan.scene.cleaning import CleanParams

    with Progress(TextColumn("[bold]depth[/]"), BarColumn(), MofNCompleteColumn(), TextColumn("{task.description}"),
                  TimeElapsedColumn(), TextColumn("ETA"), TimeRemainingColumn()) as bar:
        task = bar.add_task("", total=None)
        state: dict[str, int | None] = {"total": None}

        def progress(fraction: float, message: str = "") -> None:
            if message.startswith("median depth:"):  # "median depth: N view(s) to render, ..."
                state["total"] = int(message.split()[2])
                bar.update(task, total=state["total"], description=message.split(": ", 1)[1])
            elif message.startswith("depth ") and state["total"]:
                bar.update(task, completed=round(fraction * state["total"]), description=message[6:])

        summary = render_depth_files(sd, backend=backend, resume=resume, progress=progress, min_opacity=min_opacity,
                                     clean=CleanParams() if clean else None)
    rate = f", {summary['s_per_view']:.3f} s/view" if summary["rendered"] else ""
    if summary["min_opacity"]:
        rate += f", opacity >= {summary['min_opacity']:g}"
    if summary["clean"]:
        rate += ", haze and floaters left out (--clean on)"
    typer.echo(f"median depth: {summary['rendered']} view(s) rendered, {summary['skipped']} already present "
               f"({summary['backend']} backend{rate}) -> {sd.root / 'depth'}")
