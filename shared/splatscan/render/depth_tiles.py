"""Median depth only where it is read: the 16x16 tiles under a view's masks.

Step 2A reads the depth at mask pixels and their window's neighbours; rendering just the tiles
those touch gives exactly the full render's values there (``rasterize_cpu(tiles=...)``) for a
fraction of the work. The partial renders are a cache, ``SCAN/depth/tiles/<view>.npz``, not
depth files: ``depth`` float32 [H, W] (NaN outside the rendered tiles), ``tiles`` bool
[ceil(H/16), ceil(W/16)], ``settings`` (JSON: min_opacity, clean, backend, tile size). A cache
made with other settings is re-rendered, never mixed; a rerun whose masks need more tiles
renders only the tiles it lacks. ``depth/<view>.npy`` (docs/formats.md), where present, is used
as it is.
"""

from __future__ import annotations

import json
import time

import numpy as np

from splatscan.errors import FormatError
from splatscan.progress import ProgressFn, no_progress
from splatscan.scene import ScanDir

TILE = 16
CACHE_DIR = "tiles"


def cache_path(scan: ScanDir, view: str):
    return scan.root / "depth" / CACHE_DIR / f"{view}.npz"


def mask_tiles(boxes, width: int, height: int, halo: int, tile: int = TILE) -> np.ndarray:
    """bool [ceil(H/tile), ceil(W/tile)]: the tiles that the boxes [x, y, w, h], grown by
    ``halo`` pixels (the 2A window's reach), touch."""
    nty, ntx = (height + tile - 1) // tile, (width + tile - 1) // tile
    out = np.zeros((nty, ntx), bool)
    for x, y, w, h in boxes:
        if w <= 0 or h <= 0:
            continue
        x0, y0 = max(0, int(np.floor(x)) - halo), max(0, int(np.floor(y)) - halo)
        x1, y1 = min(width - 1, int(np.ceil(x + w)) + halo), min(height - 1, int(np.ceil(y + h)) + halo)
        if x0 <= x1 and y0 <= y1:
            out[y0 // tile:y1 // tile + 1, x0 // tile:x1 // tile + 1] = True
    return out


def _read(path, settings: dict):
    if not path.is_file():
        return None
    try:
        with np.load(path, allow_pickle=False) as z:
            if json.loads(str(z["settings"])) != settings:
                return None
            return z["depth"], z["tiles"]
    except (OSError, ValueError, KeyError) as exc:
        raise FormatError(path, f"not a readable depth tile cache ({exc})",
                          hint="delete it; it is re-rendered") from exc


def _write(path, depth: np.ndarray, tiles: np.ndarray, settings: dict) -> None:
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = path.with_name(path.stem + ".tmp.npz")
    np.savez(tmp, depth=depth.astype(np.float32), tiles=tiles, settings=json.dumps(settings, sort_keys=True))
    tmp.replace(path)


def tiles_to_render(scan: ScanDir, wanted: dict[str, np.ndarray], settings: dict
                    ) -> dict[str, tuple[np.ndarray, np.ndarray | None, np.ndarray]]:
    """The views whose cache lacks some of their ``wanted`` tiles: view -> (the missing tiles,
    the cached depth or None, the cached tiles)."""
    todo = {}
    for view, want in wanted.items():
        cached = _read(cache_path(scan, view), settings)
        old_depth, old_tiles = cached if cached is not None else (None, np.zeros_like(want))
        missing = want & ~old_tiles
        if missing.any():
            todo[view] = (missing, old_depth, old_tiles)
    return todo


def store_tiles(scan: ScanDir, view: str, depth: np.ndarray, missing: np.ndarray, old_depth: np.ndarray | None,
                old_tiles: np.ndarray, settings: dict) -> None:
    """Write a view's cache: its ``missing`` tiles from ``depth`` (a render of them), the tiles
    it had (``tiles_to_render``) kept (written into ``depth``)."""
    if old_depth is not None:
        keep = tile_pixels(old_tiles, depth.shape)
        depth[keep] = old_depth[keep]
    _write(cache_path(scan, view), depth, old_tiles | missing, settings)


def tile_summary(wanted: dict[str, np.ndarray], todo: dict, seconds: float) -> dict:
    total_tiles = sum(int(w.sum()) for w in wanted.values())
    n_all = sum(w.size for w in wanted.values())
    return {"views": len(wanted), "views_rendered": len(todo), "tiles_wanted": total_tiles,
            "tiles_rendered": sum(int(m.sum()) for m, _, _ in todo.values()),
            "tile_share": round(total_tiles / n_all, 4) if n_all else 0.0, "seconds": round(seconds, 3)}


def render_depth_tiles(scan: ScanDir, scene, wanted: dict[str, np.ndarray], settings: dict, *,
                       backend: str = "cpu", config=None, progress: ProgressFn = no_progress) -> dict:
    """Complete each view's cache to cover its ``wanted`` tiles; ``scene`` is the splat the
    depth is rendered from (already cleaned / opacity-filtered as ``settings`` say)."""
    from splatscan.render.config import DEFAULT_CONFIG
    from splatscan.render.rasterize import rasterize_batch

    config = config or DEFAULT_CONFIG
    t0 = time.perf_counter()
    todo = tiles_to_render(scan, wanted, settings)
    cams = scan.cameras
    if todo:
        batches = rasterize_batch(scene, (cams[v] for v in todo), outputs=("median_depth",), backend=backend,
                                  config=config, tiles=(m for m, _, _ in todo.values()))
        for i, ((view, (missing, old_depth, old_tiles)), out) in enumerate(zip(todo.items(), batches, strict=False),
                                                                          start=1):
            store_tiles(scan, view, out["median_depth"], missing, old_depth, old_tiles, settings)
            if i % 8 == 0 or i == len(todo):
                progress(i / len(todo), f"depth tiles {view}")
    return tile_summary(wanted, todo, time.perf_counter() - t0)


def tile_pixels(tiles: np.ndarray, shape, tile: int = TILE) -> np.ndarray:
    """The pixels [shape] of the ``tile`` x ``tile`` tiles marked in ``tiles`` [nty, ntx]."""
    return np.repeat(np.repeat(tiles, tile, axis=0), tile, axis=1)[:shape[0], :shape[1]]


def read_depth_for(scan: ScanDir, view: str, settings: dict | None) -> np.ndarray | None:
    """depth/<view>.npy when present, else the view's tile cache (NaN where not rendered)."""
    depth = scan.read_depth(view)
    if depth is not None or settings is None:
        return depth
    cached = _read(cache_path(scan, view), settings)
    return None if cached is None else cached[0]
