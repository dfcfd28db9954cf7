"""A sharded codebook run: the shards (``shards.run_shard``: the depth pass and 2A on their
views) on a process pool or on Celery workers, then the rest of the codebook once.

The merge, in shard order (so the result does not depend on the order the shards finish in):
every mask once, from the shard that owns its view, in view then mask-id order (the order an
unsharded run collects them in); then 2B-2F and c_O (``associate``), 3A-3B
(``finish_objects``), the detections and the result directory (``run_end``), as ``run_codebook`` runs them.
A shard's depth and inliers are those of an unsharded run (docs/shards.md), so the codebook is
too. 2B-2F are about 1 % of an unsharded run's cost and depend on history (a mask joins the
objects the views before it built), which is why they run here, on all the masks, rather than
per shard and stitched: stitching shard codebooks along shared views lost 11-13 F1 points
(corridor medium, K = 4, one or three shared stations).
"""

from __future__ import annotations

import contextlib
import contextvars
import os
import tempfile
import time
from collections.abc import Callable, Iterator, Sequence
from pathlib import Path
from typing import Any

import numpy as np
import numpy.typing as npt

from splatscan.codebook.boxes import object_members
from splatscan.codebook.objects import MaskEntry
from splatscan.codebook.params import CodebookParams
from splatscan.codebook.run_end import RunState, end_run
from splatscan.codebook.shards import (
    Partial,
    ShardLayout,
    detection_depth,
    max_worker_memory_gib,
    plan_shards,
    read_cleaning_picture,
    read_partial,
    resolve_k,
    run_shard,
    shard_threads,
)
from splatscan.codebook.steps import associate, finish_objects
from splatscan.errors import InputError
from splatscan.progress import ProgressFn, no_progress, scaled
from splatscan.scene import ScanDir

PROCESSES_ENV = "SPLATSCAN_CODEBOOK__SHARD_PROCESSES"

# (scan_root, work_dir, params, n_shards, detection_views, progress) -> the shards' summaries,
# each naming its partial file ("partial"); any order
ShardRunner = Callable[[Path, Path, CodebookParams, int, "Sequence[str] | None", ProgressFn], list[dict[str, Any]]]
_runner: contextvars.ContextVar[ShardRunner | None] = contextvars.ContextVar("shard_runner", default=None)


@contextlib.contextmanager
def use_runner(runner: ShardRunner) -> Iterator[None]:
    """Run the shards of ``run_sharded`` calls in this context with ``runner`` (the Celery
    codebook worker's: partials made by other workers) instead of the local process pool."""
    token = _runner.set(runner)
    try:
        yield
    finally:
        _runner.reset(token)


def shard_processes(n_shards: int) -> int:
    """Local processes for the shards: ``SPLATSCAN_CODEBOOK__SHARD_PROCESSES``, else one per core."""
    raw = os.environ.get(PROCESSES_ENV, "").strip()
    if raw:
        try:
            n = int(raw)
        except ValueError:
            raise InputError(f"{PROCESSES_ENV} = {raw!r}: expected a positive integer") from None
        if n < 1:
            raise InputError(f"{PROCESSES_ENV} = {raw!r}: expected a positive integer")
    else:
        n = os.cpu_count() or 1
    return max(1, min(n, n_shards))


def clean_once(scan: ScanDir, params: CodebookParams, work_dir: Path) -> Path | None:
    """The splat's cleaning, computed once for every shard (the same as an unsharded run's:
    it needs every Gaussian's neighbours) into ``work_dir/clean.npz``; None when not cleaning."""
    if not params.cleans:
        return None
    from splatscan.codebook.shards import read_geometry, write_cleaning
    from splatscan.scene.cleaning import CleanParams, classify_gaussians, flight_path

    keep, isolated, report = classify_gaussians(read_geometry(scan), CleanParams(), flight_path(scan.cameras))
    path = work_dir / "clean.npz"
    write_cleaning(path, keep, report, isolated)
    return path


def _renderer_backend() -> str:
    """The renderer's "auto" for the shards, resolved once: "cpu" on a machine without an NVIDIA
    device, without importing torch (half a GiB of the merging process's memory) to learn it."""
    import glob

    if not glob.glob("/dev/nvidia[0-9]*"):
        return "cpu"
    from splatscan.render.rasterize import resolve_backend

    return resolve_backend("auto")


def pool_runner(scan_root: Path, work_dir: Path, params: CodebookParams, n_shards: int,
                detection_views: Sequence[str] | None, progress: ProgressFn) -> list[dict[str, Any]]:
    """The embedded mode: the shards on a pool of ``shard_processes`` fresh processes."""
    import multiprocessing
    from concurrent.futures import ProcessPoolExecutor, as_completed

    backend = _renderer_backend()
    views = None if detection_views is None else list(detection_views)
    cleaning = clean_once(ScanDir(scan_root), params, Path(work_dir))
    out = []
    if n_shards == 1 or multiprocessing.current_process().daemon:
        # a daemonic process (a Celery prefork child) may not start processes: the shards in turn
        for k in range(n_shards):
            out.append(run_shard(scan_root, work_dir, params, k, views, n_shards=n_shards, backend=backend,
                                 cleaning=cleaning))
            progress((k + 1) / n_shards, f"shard {k + 1}/{n_shards} done")
        return out
    ctx = multiprocessing.get_context("spawn")
    n_proc = shard_processes(n_shards)
    # each shard processes its views on threads (splatscan.threads) and runs numba's kernels on
    # as many: the cores shared out. A shard process imports what a shard runs only (run_shard
    # and its initializer live in ``shards``, which imports no 2B-3B step nor numba itself) and
    # runs shards one after another: each process pays the imports and numba's start (about 2 s
    # of CPU) once, not once per shard; a shard gives back what the one before it freed
    # (``shards.fresh_peak``), and all of it goes when the pool ends
    threads = max(1, (os.cpu_count() or 1) // n_proc)
    with ProcessPoolExecutor(n_proc, mp_context=ctx, initializer=shard_threads, initargs=(threads,)) as pool:
        futures = [pool.submit(run_shard, str(scan_root), str(work_dir), params, k, views,
                               n_shards=n_shards, backend=backend, cleaning=cleaning) for k in range(n_shards)]
        for done, fut in enumerate(as_completed(futures), start=1):
            out.append(fut.result())
            progress(done / n_shards, f"shard {out[-1]['shard'] + 1}/{n_shards} done")
    return out


def global_entries(layout: ShardLayout, partials: Sequence[Partial], view_order: Sequence[str]) -> list[MaskEntry]:
    """Every mask once, from the shard that owns its view, in view then mask-id order."""
    owner = layout.owner()
    rows: dict[str, list[MaskEntry]] = {}
    for k, p in enumerate(partials):
        for e in p.entries:
            if owner.get(e.view) == k:
                rows.setdefault(e.view, []).append(e)
    return [e for view in view_order for e in rows.get(view, ())]


def read_means(scan: ScanDir) -> npt.NDArray[np.float32]:
    """[N, 3] float32 Gaussian centres of gaussians.ply, through a memory map."""
    from splatscan.scene.gaussians import open_ply

    vertex, _, _, _ = open_ply(scan.path_gaussians, mmap=True)
    return np.stack([np.asarray(vertex.data[c], np.float32) for c in ("x", "y", "z")], axis=1)


def run_sharded(scan_root: str | Path, out_root: str | Path, params: CodebookParams, progress: ProgressFn = no_progress,
                *, detection_views: Sequence[str] | None = None) -> dict[str, Any]:
    """``run_codebook`` for ``params.shards`` != 1: the shards, then the merge. Same result
    directory (codebook.json's choices.shards has the layout and each shard's figures)."""
    t_start = time.perf_counter()
    scan = ScanDir(scan_root)
    out_root = Path(out_root)
    if out_root.resolve() == scan.root.resolve():
        raise InputError("--out must differ from the scan folder")
    if params.method != "ours":
        raise InputError(f"shards = {params.shards}: sharding applies to method 'ours', not "
                         f"'{params.method}'; run it with shards=1")
    views = scan.view_names
    test_views = list(views if detection_views is None else detection_views)
    unknown = sorted(set(test_views) - set(views))
    if unknown:
        raise InputError(f"detection views {unknown[:3]} are not views of {scan.root} (sparse/0)")
    n_k = resolve_k(params.shards, len(views), max_worker_memory_gib())
    layout = plan_shards(scan, n_k)
    timings: dict[str, float] = {}
    runner = _runner.get() or pool_runner
    with tempfile.TemporaryDirectory(prefix="splatscan-shards-") as work:
        t0 = time.perf_counter()
        summaries = runner(scan.root, Path(work), params, layout.k, detection_views, scaled(progress, 0.0, 0.8))
        timings["shards"] = time.perf_counter() - t0
        t0 = time.perf_counter()
        summaries = sorted(summaries, key=lambda s: s["shard"])
        if [s["shard"] for s in summaries] != list(range(layout.k)):
            raise InputError(f"{scan.root}: the shards returned {[s['shard'] for s in summaries]}, "
                             f"expected one result for each of shards 0..{layout.k - 1}")
        partials = [read_partial(s["partial"]) for s in summaries]
        saved_cleaning = Path(work) / "clean.npz"  # the shards' own cleaning, when the runner made it once
        picture = read_cleaning_picture(saved_cleaning) if params.cleans and saved_cleaning.is_file() else None
    for k, p in enumerate(partials):
        if tuple(p.views) != layout.views[k]:
            raise InputError(f"{summaries[k]['partial']}: shard {k} covered other views than this scan's layout "
                             f"({len(p.views)} views, expected {len(layout.views[k])}): it was made from "
                             f"another version of the scan; run the codebook again")
    progress(0.8, f"merging {layout.k} shards")
    means = read_means(scan)
    entries = global_entries(layout, partials, views)
    objects = associate(entries, means.shape[0], params, timings, means)
    timings["shard_merge"] = time.perf_counter() - t0  # reading the shards' masks, 2B-2F
    choices: dict[str, Any] = {
        "clean": summaries[0].get("clean"),
        "depth_window": params.depth_window_choice(c.fx for c in scan.cameras.values()),
        "shards": {**layout.to_dict(), "requested": params.shards,
                   "per_shard": [{k: s[k] for k in ("views", "owned_views", "gaussians", "gaussian_share", "masks",
                                                    "wall_s", "cpu_s", "peak_rss_gib",
                                                    "depth_peak_rss_gib", "cpu_2a_s", "timings_s")}
                                 for s in summaries]}}
    objects = finish_objects(objects, entries, means, len(scan.classes), params, timings, choices)
    progress(0.9, "rendering objects into the test views")
    t0 = time.perf_counter()
    # (keep, isolated): for the boxes' index source and cleaning.png
    cleaning = picture if picture is not None and picture[0].size == means.shape[0] else None
    if params.cleans and cleaning is None:
        from splatscan.codebook.shards import read_geometry
        from splatscan.scene.cleaning import CleanParams, classify_gaussians, flight_path

        keep, isolated, _ = classify_gaussians(read_geometry(scan), CleanParams(), flight_path(scan.cameras))
        cleaning = keep, isolated
    # the boxes' depth: the tiles under the objects' centres, rendered here as run_codebook does
    # once it has the objects (a shard has none), from the Gaussians the detection views reach
    members = object_members([o.gaussians for o in objects])
    det_settings, det_summary = None, {"views": 0}
    if params.box_source == "depth" and params.depth_pass == "tiles":
        with tempfile.TemporaryDirectory(prefix="splatscan-detections-") as work:
            det_settings, det_summary = detection_depth(scan, params, test_views, members, means,
                                                        cleaning[0] if cleaning is not None else None, Path(work),
                                                        _renderer_backend())
    timings["detections"] = time.perf_counter() - t0  # end_run adds the boxes themselves
    run = RunState(scan, out_root, params, test_views, entries, objects, means, choices)
    extra = {"shards": choices["shards"], "depth_tiles_detections": det_summary,
             "n_depth_files": len({f for s in summaries for f in s.get("depth_files", [])})}
    return end_run(run, timings, t_start, cleaning=cleaning, depth_settings=det_settings, members=members,
                   extra=extra, progress=progress, done=f" from {layout.k} shards")
