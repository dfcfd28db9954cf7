"""Step 2A (or GAGA's selection) over every view: each mask's inlier Gaussians, in view then
mask-id order (``collect_masks``); what an unsharded run and each shard run on their views."""

from __future__ import annotations

import time
from functools import partial
from typing import Any, cast

import numpy as np

from splatscan.codebook import gaga as gaga_mod
from splatscan.codebook.inliers import depth_adaptive_inliers, front_percentage_inliers, mask_mean_depth
from splatscan.codebook.mask_core import depth_support, mask_core
from splatscan.codebook.objects import MaskEntry
from splatscan.codebook.params import CodebookParams
from splatscan.codebook.projection import GaussianIndex, project_centres
from splatscan.errors import InputError
from splatscan.progress import ProgressFn, no_progress
from splatscan.scene import ScanDir
from splatscan.threads import ordered_map, worker_threads


def _union_bbox(masks: list[np.ndarray]) -> tuple[int, int, int, int]:
    """(y0, y1, x0, x1), half-open, of the union of the masks' pixels."""
    rows = np.zeros(masks[0].shape[0], bool)
    cols = np.zeros(masks[0].shape[1], bool)
    for m in masks:
        rows |= m.any(axis=1)
        cols |= m.any(axis=0)
    r, c = np.flatnonzero(rows), np.flatnonzero(cols)
    if r.size == 0:
        return 0, 0, 0, 0
    return int(r[0]), int(r[-1]) + 1, int(c[0]), int(c[-1]) + 1


def collect_masks(scan: ScanDir, means: np.ndarray, params: CodebookParams,
                  progress: ProgressFn = no_progress, timings: dict[str, float] | None = None,
                  keep: np.ndarray | None = None, tile_settings: dict[str, Any] | None = None) -> list[MaskEntry]:
    """Step 2A (or GAGA's selection) for every mask of every view, in view then mask-id order;
    with ``keep`` ([N] bool, the cleaning's result) only those Gaussians can be inliers."""
    from splatscan.render.depth_tiles import read_depth_for

    timings = timings if timings is not None else {}
    gaga_style = params.method == "gaga" or "depth" in params.without
    znear = gaga_mod.ZNEAR if params.method == "gaga" else 1e-6
    rounding = "gaga" if params.method == "gaga" else "floor"
    select_in = {w: partial(depth_adaptive_inliers, window=w, cap=params.depth_cap, floor=params.depth_floor)
                 for w in {params.depth_window_for(c.fx) for c in scan.cameras.values()}}
    t0 = time.perf_counter()
    index = GaussianIndex(means, rows=None if keep is None else np.flatnonzero(keep))
    t_index = time.perf_counter() - t0
    views = [v for v in scan.view_names if scan.has_masks(v)]

    def one_view(view: str) -> tuple[list[MaskEntry], float, float]:
        t0 = time.perf_counter()
        records = sorted(scan.read_masks(view).masks, key=lambda m: m.id)
        if not records:
            return [], time.perf_counter() - t0, 0.0
        depth = read_depth_for(scan, view, tile_settings)
        if depth is None:
            raise InputError(f"{scan.root}: depth/{view}.npy is missing")
        decoded = [m.decode() for m in records]
        t1 = time.perf_counter()
        region = _union_bbox(decoded)
        cam = scan.cameras[view]
        select = select_in[params.depth_window_for(cam.fx)]
        proj = project_centres(index, cam, znear=znear, rounding=rounding, region=region)
        support = None
        if not gaga_style and params.core_jump > 0 and params.core_support:
            support = depth_support(proj, depth, params.core_jump, region)
        out = []
        for m, mask in zip(records, decoded, strict=False):
            rim = None
            if gaga_style:
                g = front_percentage_inliers(proj, mask, n_patch=params.gaga_patches, fraction=params.gaga_front)
                mean_d = mask_mean_depth(mask, depth)
            else:
                whole = core = mask
                if params.core_jump > 0 or params.core_erode > 0:
                    whole, core = mask_core(mask, depth, jump=params.core_jump, erode=params.core_erode,
                                            support=support)
                g, mean_d = select(proj, core, depth)
                if core is not whole:
                    rim = np.setdiff1d(select(proj, whole, depth)[0], g, assume_unique=True)
            score = float(cast(float, m.score))  # read_masks requires every mask's score
            out.append(MaskEntry(view, m.id, m.label, score, mean_d, g, m.rle, rim))
        return out, t1 - t0, time.perf_counter() - t1

    # views side by side (splatscan.threads): the kernels release the GIL; entries stay in view order
    entries: list[MaskEntry] = []
    t_load, t_sel = t_index, t_index
    for k, (found, load_s, select_s) in enumerate(ordered_map(one_view, views, worker_threads())):
        entries.extend(found)
        t_load += load_s
        t_sel += select_s
        if k % 20 == 0:
            progress((k + 1) / len(views), f"2A inliers: view {k + 1}/{len(views)}")
    timings["load_masks"] = t_load  # summed over the views (threads overlap them)
    timings["inliers"] = t_sel
    return entries

