"""Median depth for every view of a scan: SCAN/depth/<view>.npy (FORMATS.md), resumable.
Pixels where the transmittance never falls below 0.5 are NaN (no surface there)."""

from __future__ import annotations

import time

from splatscan.progress import ProgressFn, no_progress
from splatscan.render.config import DEFAULT_CONFIG, RasterConfig
from splatscan.render.rasterize import rasterize_batch, resolve_backend
from splatscan.scene import ScanDir


def render_depth_files(scan: ScanDir, *, backend: str = "auto", resume: bool = True,
                       progress: ProgressFn | None = None, views: list[str] | None = None,
                       config: RasterConfig = DEFAULT_CONFIG) -> dict:
    """Write depth/<view>.npy for every view (or ``views``), skipping views whose file exists
    when ``resume``. Returns {"views", "rendered", "skipped", "backend", "seconds", "s_per_view"}."""
    progress = progress or no_progress
    t0 = time.perf_counter()
    backend = resolve_backend(backend)
    cams = scan.cameras
    names = list(cams) if views is None else list(views)
    todo = [v for v in names if not (resume and scan.depth_path(v).is_file())]
    skipped = len(names) - len(todo)
    progress(0.0, f"median depth: {len(todo)} view(s) to render, {skipped} already on disk")
    if todo:
        scene = scan.gaussians()
        batches = rasterize_batch(scene, (cams[v] for v in todo), outputs=("median_depth",),
                                  backend=backend, config=config)
        for i, (view, out) in enumerate(zip(todo, batches), start=1):
            scan.write_depth(view, out["median_depth"])
            progress(i / len(todo), f"depth {view}")
    seconds = time.perf_counter() - t0
    progress(1.0, "median depth done")
    return {"views": len(names), "rendered": len(todo), "skipped": skipped, "backend": backend,
            "seconds": round(seconds, 3), "s_per_view": round(seconds / len(todo), 4) if todo else 0.0}
