"""The depth the codebook reads, made where it is missing: full median-depth renders
(depth/<view>.npy) or the 16x16 tiles where 2A and the boxes read it (depth/tiles/)."""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

import numpy as np

from splatscan.codebook.params import CodebookParams
from splatscan.errors import InputError
from splatscan.progress import ProgressFn, no_progress
from splatscan.scene import ScanDir
from splatscan.scene.cleaning import CleanParams
from splatscan.scene.depth_record import depth_opacity_to_render


def _require_renderer(scan: ScanDir, missing: list[str]) -> None:
    """A clear error when the ``missing`` views' depth must be rendered and no renderer loads."""
    try:
        import splatscan.render  # noqa: F401
    except ImportError as exc:
        raise InputError(f"{scan.root}: depth/<view>.npy is missing for {len(missing)} view(s) (e.g. "
                         f"'{missing[0]}') and the renderer (splatscan.render) is not available") from exc


def ensure_depth(scan: ScanDir, views: list[str], progress: ProgressFn = no_progress, *,
                 min_opacity: float | str = 0.0, opacities: np.ndarray | None = None,
                 clean: CleanParams | None = None, keep: np.ndarray | None = None) -> int:
    """Render median depth for the ``views`` lacking depth/<view>.npy; returns how many. Refuses
    a depth/ made with another ``min_opacity`` or ``clean`` (depth/render.json) rather than mix or
    misuse it; ``opacities`` (the Gaussians', when the caller has them) spare "auto" reading the
    PLY, ``keep`` (the cleaning's result) spares the renderer computing it again."""
    min_opacity = depth_opacity_to_render(scan, min_opacity, list(scan.view_names), opacities,
                                          None if clean is None else clean.to_dict())
    missing = [v for v in views if not scan.depth_path(v).is_file()]
    if not missing:
        return 0
    _require_renderer(scan, missing)
    from splatscan.render import render_depth_files

    render_depth_files(scan, views=missing, progress=progress, min_opacity=min_opacity, clean=clean, keep=keep)
    still = [v for v in missing if not scan.depth_path(v).is_file()]
    if still:
        raise InputError(f"{scan.root}: the renderer wrote no depth for view '{still[0]}'")
    return len(missing)


def ensure_tile_depth(scan: ScanDir, views: list[str], params: CodebookParams, progress: ProgressFn = no_progress,
                      *, clean: CleanParams | None = None, keep: np.ndarray | None = None,
                      opacities: np.ndarray | None = None,
                      wanted_tiles: Callable[[str, int], np.ndarray] | None = None,
                      ) -> tuple[dict[str, Any] | None, dict[str, Any]]:
    """Depth where it is read: by default the tiles under each view's masks (2A;
    ``splatscan.render.depth_tiles``), or ``wanted_tiles(view, tile size)`` (the detection boxes: the tiles
    under the objects' centres), for the ``views`` without depth/<view>.npy. Returns (the
    cache's settings, or None when every view has its depth file; a summary)."""
    clean_doc = None if clean is None else clean.to_dict()
    min_opacity = depth_opacity_to_render(scan, params.depth_min_opacity, list(scan.view_names), opacities, clean_doc)
    todo = [v for v in views if not scan.depth_path(v).is_file()]
    if not todo:
        return None, {"views": 0}
    _require_renderer(scan, todo)
    from splatscan.render.depth_files import depth_scene
    from splatscan.render.depth_tiles import TILE, mask_tiles, render_depth_tiles
    from splatscan.render.rasterize import resolve_backend

    backend = resolve_backend("auto")
    settings = {"min_opacity": float(min_opacity), "clean": clean_doc, "backend": backend, "tile": TILE}
    wanted = {}
    for v in todo:
        if wanted_tiles is not None:
            wanted[v] = wanted_tiles(v, TILE)
            continue
        cam = scan.cameras[v]
        boxes = [m.bbox for m in scan.read_masks(v).masks] if scan.has_masks(v) else []
        wanted[v] = mask_tiles(boxes, cam.width, cam.height, params.depth_window_for(cam.fx) // 2)
    scene, _ = depth_scene(scan, scan.gaussians(), float(min_opacity), clean, keep)
    summary = render_depth_tiles(scan, scene, wanted, settings, backend=backend, progress=progress)
    return settings, summary

