"""``splatscan reconstruct``: pycolmap SfM with the panorama rig, then 3DGS training."""

from __future__ import annotations

import json
from pathlib import Path

import typer

from splatscan.cli.app import app
from splatscan.reconstruct.run import ReconstructParams

D = ReconstructParams()


@app.command()
def reconstruct(
    scan: Path = typer.Argument(..., help="Ingested scan directory (scan.json, images/)."),
    matcher: str = typer.Option("sequential", "--matcher", help="sequential (nearby frames; offline, no loop "
                                "detection) | exhaustive."),
    mapper: str = typer.Option("incremental", "--mapper", help="incremental | global (GLOMAP)."),
    overlap: int = typer.Option(3, "--overlap", help="Sequential matching: frames matched after each frame."),
    features: int = typer.Option(8192, "--features", help="SIFT features per view, at most."),
    peak_threshold: float = typer.Option(0.0067, "--peak-threshold", help="SIFT peak threshold (COLMAP's "
                                         "default); lower, e.g. 0.002, for low-contrast scenes."),
    iterations: int | None = typer.Option(None, "--iterations", help="3DGS training steps (default: 30000 on "
                                             "CUDA; on the CPU as many as fit --cpu-budget, stated when it starts)."),
    cpu_budget: float = typer.Option(D.cpu_budget_s / 60, "--cpu-budget", help="CPU training minutes to aim for "
                                     "when --iterations is not given."),
    device: str = typer.Option(D.device, "--device", help="auto (CUDA when present) | cpu (torch rasterizer, "
                               "small scenes) | cuda (gsplat)."),
    stage: str = typer.Option("all", "--stage", help="sfm | train | all."),
    downscale: int | None = typer.Option(None, "--downscale", help="Train 3DGS on images downscaled by this "
                                            "factor (default: 1 on CUDA; on the CPU down to a 640-pixel side)."),
    max_gaussians: int = typer.Option(200_000, "--max-gaussians", help="CPU densification budget."),
    seed: int = typer.Option(0, "--seed"),
    verbose: bool = typer.Option(False, "--verbose", help="Show COLMAP's log."),
) -> None:
    """Write sparse/0 (SfM) and gaussians.ply (3DGS); print registration and held-out PSNR/SSIM."""
    import pycolmap

    from splatscan.cli.ingest import bar_progress
    from splatscan.reconstruct.run import run_reconstruction

    params = ReconstructParams(stage=stage, matcher=matcher, mapper=mapper, overlap=overlap,
                               max_num_features=features, peak_threshold=peak_threshold,
                               iterations=iterations, device=device, cpu_budget_s=cpu_budget * 60,
                               downscale=downscale, max_gaussians=max_gaussians, seed=seed)
    if not verbose:
        pycolmap.logging.minloglevel = 2  # errors only: COLMAP's INFO log would bury the progress bar
    bar, progress = bar_progress("reconstruct")
    with bar:
        summary = run_reconstruction(scan, params, progress)
    typer.echo(json.dumps(summary, indent=1, default=str))
