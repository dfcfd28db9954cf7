"""The codebook stage: scan (Gaussians, cameras, masks, depth) -> result directory.

``run_codebook`` runs, in order: 2A inliers per mask (``inliers``), 2B semantic-constrained
merging (``semantic_merge``), 2C first low-weight filtering, 2D spatial merging, 2E second
low-weight filtering (``weights``, ``spatial_merge``), 2F label voting (``voting``), then 3A
object filtering (``object_filter``: the paper's tau_object above 10 classes, otherwise only
single-mask objects dropped) and 3B spatial outlier
removal (``outliers``), and writes codebook.json, object_gaussians.npz, relabelled masks and
detections.json (``result``).

Ablations (``without``), as the rows of the paper's ablation table:
- ``depth``: step 2A replaced by GAGA's depth processing (per-patch front 20 % of the
  centres in the mask, reference/gaga.md §1), the rest unchanged;
- ``semantic``: 2B compares a mask with every object, whatever its label;
- ``filter1`` / ``spatial`` / ``filter2`` / ``object_filter`` / ``outliers``: that step skipped.
``method="gaga"`` runs GAGA's association instead of 2A-2E (see ``gaga``), then labels each
group by 2F voting.

Its parts, which a sharded run (``shard_merge``) shares: ``params`` (``CodebookParams`` and the
presets), ``depth_prep`` (the depth the steps read, made where missing), ``collect`` (2A over
the views), ``steps`` (2B-3B) and ``run_end`` (the detections, the result directory, the timings).
"""

from __future__ import annotations

import time
from collections.abc import Sequence
from pathlib import Path
from typing import Any

from splatscan.codebook.boxes import centre_tiles, object_members
from splatscan.codebook.collect import collect_masks
from splatscan.codebook.depth_prep import ensure_depth, ensure_tile_depth
from splatscan.codebook.params import METHODS, PRESETS, STEPS, CodebookParams
from splatscan.codebook.run_end import RunState, end_run
from splatscan.codebook.steps import associate, build_objects, finish_objects
from splatscan.errors import InputError
from splatscan.progress import ProgressFn, no_progress, scaled
from splatscan.scene import ScanDir
from splatscan.scene.cleaning import CleanParams, classify_gaussians, flight_path
from splatscan.scene.depth_record import read_depth_record

__all__ = ["METHODS", "PRESETS", "STEPS", "CodebookParams", "associate", "build_objects", "collect_masks",
           "ensure_depth", "ensure_tile_depth", "finish_objects", "run_codebook"]


def run_codebook(scan_root: str | Path, out_root: str | Path, params: CodebookParams | None = None,
                 progress: ProgressFn = no_progress, *, detection_views: Sequence[str] | None = None) -> dict[str, Any]:
    """Build the codebook of ``scan_root`` and write the result directory ``out_root``
    (docs/formats.md "A result directory"). ``detection_views``: the views detections.json covers
    (callers pass ``ScanDir.detection_views()``, the test views where the scan has them; the
    codebook itself never reads gt/); None: every view. Returns a JSON-serialisable summary."""
    params = params or CodebookParams()
    if params.shards != 1:
        from splatscan.codebook.shard_merge import run_sharded

        return run_sharded(scan_root, out_root, params, progress, detection_views=detection_views)
    t_start = time.perf_counter()
    timings: dict[str, float] = {}
    scan = ScanDir(scan_root)
    out_root = Path(out_root)
    if out_root.resolve() == scan.root.resolve():
        raise InputError("--out must differ from the scan folder")
    views = scan.view_names
    test_views = list(views if detection_views is None else detection_views)
    unknown = sorted(set(test_views) - set(views))
    if unknown:
        raise InputError(f"detection views {unknown[:3]} are not views of {scan.root} (sparse/0)")
    need_depth = sorted(set(v for v in views if scan.has_masks(v)) | set(test_views))
    gaussians = scan.gaussians()
    means, opacities = gaussians.means, gaussians.opacities  # [N, 3], [N]
    keep, clean_report, clean, clean_picture = None, None, None, None
    if params.cleans:
        t0 = time.perf_counter()
        clean = CleanParams()
        keep, isolated, clean_report = classify_gaussians(gaussians, clean, flight_path(scan.cameras))
        timings["clean"] = time.perf_counter() - t0
        clean_picture = (keep, isolated)
        progress(0.01, f"cleaning: {clean_report['faint']} faint and {clean_report['isolated']} isolated "
                       f"Gaussians left out of {len(gaussians)}")
    del gaussians  # the depth pass reads its own copy, only when depth is missing
    t0 = time.perf_counter()
    # "tiles": 2A reads the depth under the masks, the detection boxes under the objects' centres
    # (rendered once the objects exist); "full" renders every view whole
    full_views = need_depth if params.depth_pass == "full" else []
    tile_views = sorted(set(need_depth) - set(full_views))
    n_rendered = ensure_depth(scan, full_views, scaled(progress, 0.0, 0.1), min_opacity=params.depth_min_opacity,
                              opacities=opacities, clean=clean, keep=keep)
    tile_settings, tile_summary = ensure_tile_depth(scan, tile_views, params, scaled(progress, 0.1, 0.3), clean=clean,
                                                    keep=keep, opacities=opacities)
    timings["depth"] = time.perf_counter() - t0
    depth_record = read_depth_record(scan)  # None: supplied depth, used as is
    entries = collect_masks(scan, means, params, scaled(progress, 0.3, 0.7), timings, keep=keep,
                            tile_settings=tile_settings)
    choices: dict[str, Any] = {"clean": clean_report,
                               "depth_window": params.depth_window_choice(c.fx for c in scan.cameras.values())}
    objects = build_objects(entries, means, len(scan.classes), params, timings, choices)
    timings["association"] = timings.get("inliers", 0.0) + timings.get("merge", 0.0)
    progress(0.85, "rendering objects into the test views")
    t0 = time.perf_counter()
    det_summary: dict[str, Any] = {"views": 0}
    members = object_members([o.gaussians for o in objects])  # the boxes' tiles and the boxes read them
    if params.box_source == "depth" and params.depth_pass == "tiles":
        t1 = time.perf_counter()
        det_settings, det_summary = ensure_tile_depth(
            scan, test_views, params, scaled(progress, 0.85, 0.95), clean=clean, keep=keep, opacities=opacities,
            wanted_tiles=lambda v, tile: centre_tiles(scan.cameras[v], members, means, tile))
        tile_settings = tile_settings or det_settings
        timings["depth"] += time.perf_counter() - t1
    timings["detections"] = time.perf_counter() - t0  # end_run adds the boxes themselves
    n_views = sum(1 for v in views if scan.has_masks(v))
    steps_2a_2f = sum(timings.get(k, 0.0)
                      for k in ("inliers", "merge", "filter1", "spatial", "filter2", "absorb", "voting"))
    run = RunState(scan, out_root, params, test_views, entries, objects, means, choices)
    return end_run(run, timings, t_start, cleaning=clean_picture, depth_settings=tile_settings, members=members,
                   progress=progress,
                   extra={"n_depth_rendered": n_rendered, "depth_tiles": tile_summary,
                          "depth_tiles_detections": det_summary,
                          "depth_min_opacity_applied": depth_record["min_opacity"] if depth_record else None,
                          "views_per_s_2a_2f": n_views / steps_2a_2f if steps_2a_2f > 0 else None})
