"""Median depth for every view of a scan: SCAN/depth/<view>.npy (docs/formats.md), resumable.
Pixels where the transmittance never falls below 0.5 are NaN (no surface there).

``min_opacity`` leaves the Gaussians below that opacity out of the depth pass (0, the default,
is Luiten's median depth as the paper uses it; "auto" decides from the scene's opacities).
Translucent haze (floaters in front of glass and screens, the fog a trained 3DGS leaves near
the camera path) can add up past half the transmittance and pull the median depth in front of
the surface the masks show; leaving it out keeps the depth on the surfaces. depth/render.json
records the setting. ``clean`` (``CleanParams``) renders from the splat's surface Gaussians only
(``splatscan.scene.cleaning``): haze and floaters left out by opacity and isolation.
"""

from __future__ import annotations

import time

import numpy as np

from splatscan.errors import InputError
from splatscan.progress import ProgressFn, no_progress
from splatscan.render.config import DEFAULT_CONFIG, RasterConfig
from splatscan.render.rasterize import rasterize_batch, resolve_backend
from splatscan.scene import ScanDir
from splatscan.scene.cleaning import CleanParams, flight_path, surface_gaussians
from splatscan.scene.depth_record import (
    AUTO,
    depth_opacity_to_render,
    haze_threshold,
    parse_min_opacity,
    write_depth_record,
)

MIN_KEPT_SHARE = 0.5  # min_opacity is for haze: refuse a value that removes most of the scene


def depth_scene(scan: ScanDir, scene, min_opacity: float, clean: CleanParams | None, keep: np.ndarray | None = None):
    """The splat the depth is rendered from: cleaned (``clean``; ``keep`` when the caller has
    the cleaning's result) and without the Gaussians under ``min_opacity``. -> (scene, report)."""
    report = None
    if clean is not None:
        if keep is None:
            keep, report = surface_gaussians(scene, clean, flight_path(scan.cameras))
        scene = scene.subset(keep)
    if min_opacity > 0:
        keep = scene.opacities >= min_opacity
        if keep.mean() < MIN_KEPT_SHARE:
            raise InputError(f"{scan.path_gaussians}: min_opacity {min_opacity:g} would leave out "
                             f"{1 - keep.mean():.0%} of the Gaussians, so this scene's surfaces are "
                             f"translucent, not just its haze; use a lower min_opacity or 0")
        scene = scene.subset(keep)
    return scene, report


def render_depth_files(scan: ScanDir, *, backend: str = "auto", resume: bool = True,
                       progress: ProgressFn | None = None, views: list[str] | None = None,
                       config: RasterConfig = DEFAULT_CONFIG, min_opacity: float | str = 0.0,
                       clean: CleanParams | None = None, keep: np.ndarray | None = None) -> dict:
    """Write depth/<view>.npy for every view (or ``views``), skipping views whose file exists
    when ``resume`` (which refuses depth/ made with another ``min_opacity``; "auto": see
    ``splatscan.scene.depth_record``).
    ``keep``: the cleaning's result when the caller already computed it for this scene.
    Returns {"views", "rendered", "skipped", "backend", "min_opacity", "clean", "seconds", "s_per_view"}."""
    progress = progress or no_progress
    t0 = time.perf_counter()
    backend = resolve_backend(backend)
    cams = scan.cameras
    names = list(cams) if views is None else list(views)
    todo = [v for v in names if not (resume and scan.depth_path(v).is_file())]
    scene = scan.gaussians() if todo else None  # read once: "auto" resolves from its opacities
    opacities = None if scene is None else scene.opacities
    clean_doc = None if clean is None else clean.to_dict()
    threshold: float  # min_opacity resolved
    if resume or views is not None:  # only a full re-render may change how depth/ is made
        threshold = depth_opacity_to_render(scan, min_opacity, list(cams), opacities, clean_doc)
    elif (parsed := parse_min_opacity(min_opacity)) == AUTO:
        threshold = haze_threshold(opacities) if opacities is not None else 0.0  # nothing to render
    else:
        threshold = float(parsed)  # a float already: parse_min_opacity returns AUTO or a float
    skipped = len(names) - len(todo)
    progress(0.0, f"median depth: {len(todo)} view(s) to render, {skipped} already on disk")
    report = None
    if todo:
        scene, report = depth_scene(scan, scene, threshold, clean, keep)
        write_depth_record(scan, threshold, backend, clean_doc, report)
        batches = rasterize_batch(scene, (cams[v] for v in todo), outputs=("median_depth",),
                                  backend=backend, config=config)
        for i, (view, out) in enumerate(zip(todo, batches, strict=False), start=1):
            scan.write_depth(view, out["median_depth"])
            progress(i / len(todo), f"depth {view}")
    seconds = time.perf_counter() - t0
    progress(1.0, "median depth done")
    return {"views": len(names), "rendered": len(todo), "skipped": skipped, "backend": backend,
            "min_opacity": float(threshold), "clean": clean_doc,
            "seconds": round(seconds, 3), "s_per_view": round(seconds / len(todo), 4) if todo else 0.0}
