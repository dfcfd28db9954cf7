"""Sharding the codebook (docs/shards.md): the views cut into K spatially coherent
shards, each running the depth pass and 2A on its own views, its depth rendered from the
Gaussians its views reach only (``visible``: occlusion included, exact); the merge
(``shard_merge``) runs 2B-3B once on every shard's masks.

The layout follows the camera trajectory: the views are grouped into *stations* (the views of
one rig position share a camera centre), and the stations are cut into K consecutive runs of
about equal work (the size of their masks files). ``margin_stations`` more on either side of a
cut are shared with the neighbour (processed by both; their masks count once, from the shard
whose run holds the view, its *owner*); the default is none, since the merge does not need them
(docs/shards.md: why the merge runs 2B on all the masks instead of stitching shard codebooks).

``run_shard`` is all a shard does, wherever it runs (a process of the embedded pool, a Celery
codebook worker): it plans the layout again from the scan (the plan is a function of the
scan's cameras and masks files, so every machine finds the same one), takes the splat's
cleaning (computed once by the caller, or here), renders the depth its views need from the
Gaussians they reach (read by rows through a memory map), runs 2A and writes its masks with
their inliers (``write_partial``) for the merge.
"""

from __future__ import annotations

import json
import math
import os
import resource
import shutil
import time
from collections.abc import Iterable, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING, Any, Literal

import numpy as np
import numpy.typing as npt

from splatscan.codebook.objects import MaskEntry
from splatscan.errors import FormatError, InputError
from splatscan.scene import Camera, ScanDir
from splatscan.scene.gaussians import GaussianScene

if TYPE_CHECKING:
    from splatscan.codebook.params import CodebookParams
    from splatscan.codebook.visible import SplatRows
    from splatscan.scene.cleaning import CleanParams

PARTIAL_FORMAT = "splatscan-codebook-shard/2"
MARGIN_STATIONS = 0  # stations shared across each cut (none needed: the merge runs 2B on all the masks)
AUTO_VIEWS_PER_SHARD = 600  # "auto": at most this many views per shard (about 2-3 min of depth pass)
# "auto"'s memory model of one shard, fitted on the full-size corridor (2232 views, 1.96 M
# Gaussians: 2.20 GiB unsharded): a fixed part (libraries, the splat's geometry) plus a part per view
MEMORY_BASE_GIB = 0.6
MEMORY_PER_VIEW_GIB = 0.7e-3
MEMORY_ENV = "SPLATSCAN_CODEBOOK__MAX_WORKER_MEMORY"


@dataclass(frozen=True)
class ShardLayout:
    """K shards: each one's own views (``core``) and the views it shares with its neighbours."""

    core: tuple[tuple[str, ...], ...]  # [K] views owned by each shard, in view order
    views: tuple[tuple[str, ...], ...]  # [K] every view each shard processes (core + margin), in view order
    margin_stations: int

    @property
    def k(self) -> int:
        return len(self.core)

    def owner(self) -> dict[str, int]:
        return {v: k for k, vs in enumerate(self.core) for v in vs}

    def to_dict(self) -> dict[str, Any]:
        """What codebook.json records under choices.shards."""
        return {"k": self.k, "margin_stations": self.margin_stations,
                "views_per_shard": [len(v) for v in self.views], "owned_views_per_shard": [len(c) for c in self.core],
                "shared_views": sum(len(v) for v in self.views) - sum(len(c) for c in self.core),
                "first_view": [c[0] if c else None for c in self.core]}


def parse_shards(value: int | float | str) -> int | Literal["auto"]:
    """``shards`` as given (an int, "K" or "auto") -> a positive int or "auto"."""
    if isinstance(value, str) and value.strip().lower() == "auto":
        return "auto"
    try:
        k = int(value)
    except (TypeError, ValueError):
        raise InputError(f"shards = {value!r}: expected a positive integer or 'auto'") from None
    if k < 1 or (isinstance(value, float) and value != k):
        raise InputError(f"shards = {value!r}: expected a positive integer (1: no sharding) or 'auto'")
    return k


def parse_memory(text: str) -> float:
    """'4GiB', '512MiB', '2G', '3.5' (GiB) -> GiB."""
    t = str(text).strip().lower().replace(" ", "")
    units = {"gib": 1.0, "gb": 1.0, "g": 1.0, "mib": 1 / 1024, "mb": 1 / 1024, "m": 1 / 1024}
    for suffix, scale in units.items():
        if t.endswith(suffix):
            t, factor = t[: -len(suffix)], scale
            break
    else:
        factor = 1.0
    try:
        value = float(t) * factor
    except ValueError:
        raise InputError(f"{MEMORY_ENV} = {text!r}: expected a size such as 4GiB or 512MiB") from None
    if value <= 0:
        raise InputError(f"{MEMORY_ENV} = {text!r}: must be positive")
    return value


def max_worker_memory_gib() -> float | None:
    """The memory a codebook worker may use (``SPLATSCAN_CODEBOOK__MAX_WORKER_MEMORY``), or None."""
    raw = os.environ.get(MEMORY_ENV, "").strip()
    return parse_memory(raw) if raw else None


def resolve_k(shards: int | float | str, n_views: int, max_memory_gib: float | None = None) -> int:
    """The number of shards: ``shards`` itself, or for "auto" the fewest that keep each shard under
    AUTO_VIEWS_PER_SHARD views and (with ``max_memory_gib``) under the worker's memory."""
    shards = parse_shards(shards)
    if shards != "auto":
        return shards
    k = max(1, math.ceil(n_views / AUTO_VIEWS_PER_SHARD))
    if max_memory_gib is not None:
        room = max_memory_gib - MEMORY_BASE_GIB
        if room <= MEMORY_PER_VIEW_GIB * 8:
            raise InputError(f"{MEMORY_ENV} = {max_memory_gib:g} GiB leaves no room for a shard: a codebook "
                             f"worker needs about {MEMORY_BASE_GIB:g} GiB plus {MEMORY_PER_VIEW_GIB * 1024:.1f} MiB "
                             f"per view; raise it or set shards to a number")
        k = max(k, math.ceil(n_views * MEMORY_PER_VIEW_GIB / room))
    return k


def stations(scan: ScanDir) -> list[list[str]]:
    """The views grouped by rig position: consecutive views (in view order) with one camera centre."""
    out: list[list[str]] = []
    last = None
    for view, cam in scan.cameras.items():
        c = np.round(np.asarray(cam.center, np.float64), 4)
        if out and last is not None and np.array_equal(c, last):
            out[-1].append(view)
        else:
            out.append([view])
        last = c
    return out


def plan_shards(scan: ScanDir, k: int, margin_stations: int = MARGIN_STATIONS) -> ShardLayout:
    """Cut the trajectory's stations into ``k`` runs of about equal work (bytes of masks files;
    a view without masks weighs one), each extended by ``margin_stations`` on both sides."""
    st = stations(scan)
    if k > len(st):
        raise InputError(f"{scan.root}: {k} shards asked for but the scan has only {len(st)} camera "
                         f"positions ({len(scan.cameras)} views); use at most {len(st)} shards")
    weight = np.array([sum(max(scan.mask_path(v).stat().st_size, 1) if scan.has_masks(v) else 1 for v in s)
                       for s in st], np.float64)
    cum = np.cumsum(weight)
    cuts = [0]
    for j in range(1, k):  # the first station past j/k of the work, never an empty run
        c = int(np.searchsorted(cum, cum[-1] * j / k, side="right"))
        cuts.append(min(max(c, cuts[-1] + 1), len(st) - (k - j)))
    cuts.append(len(st))
    core, views = [], []
    for j in range(k):
        a, b = cuts[j], cuts[j + 1]
        lo, hi = max(0, a - margin_stations), min(len(st), b + margin_stations)
        core.append(tuple(v for s in st[a:b] for v in s))
        views.append(tuple(v for s in st[lo:hi] for v in s))
    return ShardLayout(tuple(core), tuple(views), margin_stations)


# ---- the splat's geometry --------------------------------------------------------------------

def read_geometry(scan: ScanDir) -> GaussianScene:
    """gaussians.ply without its colours (f_dc/f_rest are read by no codebook step): positions,
    rotations, scales, opacities, through a memory map, so a shard's memory is not the whole
    file's. Checks the header and finite values as ``read_ply`` does."""
    from splatscan.scene.gaussians import open_ply

    path = scan.path_gaussians
    vertex, _, _, _ = open_ply(path, mmap=True)
    data = vertex.data

    def cols(names: list[str]) -> np.ndarray:
        out = np.stack([np.asarray(data[n], np.float32) for n in names], axis=1)
        bad = ~np.isfinite(out).all(axis=1)
        if bad.any():
            raise FormatError(path, f"Gaussian(s) with NaN/Inf values, first at row {np.flatnonzero(bad)[0]}",
                              field="/".join(names), expected="finite float32 values")
        return out

    n = len(data)
    return GaussianScene(means=cols(["x", "y", "z"]), quats=cols([f"rot_{i}" for i in range(4)]),
                         log_scales=cols([f"scale_{i}" for i in range(3)]), opacity_logits=cols(["opacity"])[:, 0],
                         sh=np.zeros((n, 1, 3), np.float32))


def frustum_rows(means: np.ndarray, log_scales: np.ndarray, rows: np.ndarray, cameras: Iterable[Camera]) -> np.ndarray:
    """The subset of ``rows`` (ascending) whose Gaussians may show in any of ``cameras``: the
    renderer's own conservative cell culling (``CellIndex.rows_in_view``), with the near plane
    of 2A's projection (every centre in front of a camera), so that the depth rendered and the
    inliers found from this subset are those of the whole splat. ``means`` [N, 3] the splat's;
    ``log_scales`` [len(rows), 3] those of ``rows`` (a cell's reach needs the trace of each
    covariance only: the sum of the squared scales, whatever the rotation)."""
    from splatscan.render.config import DEFAULT_CONFIG
    from splatscan.render.prepare import CellIndex

    rows = np.asarray(rows)
    if rows.size == 0:
        return rows
    diagonal = np.zeros((rows.size, 6), np.float32)  # xx xy xz yy yz zz: the trace's terms only
    diagonal[:, [0, 3, 5]] = np.exp(2.0 * log_scales)
    cells = CellIndex.build(means[rows], diagonal)
    del diagonal
    hit = np.zeros(rows.size, bool)
    for cam in cameras:
        hit[cells.rows_in_view(cam.R, cam.t, cam.fx, cam.fy, cam.cx, cam.cy, int(cam.width), int(cam.height),
                               1e-6, DEFAULT_CONFIG.jacobian_clamp)] = True
    return rows[hit]


class _ShardScan(ScanDir):
    """The scan seen through one shard: its views only (what ``collect_masks`` iterates)."""

    def __init__(self, root: Path, views: tuple[str, ...]):
        super().__init__(root)
        self._views = list(views)

    @property
    def view_names(self) -> list[str]:
        return list(self._views)


# ---- one shard ---------------------------------------------------------------------------------

def shard_threads(n: int) -> None:
    """A shard process's share of the cores: ``n`` views at once (``SPLATSCAN_THREADS``) and
    ``n`` threads for numba's parallel kernels (``NUMBA_NUM_THREADS``; explicit settings are
    kept). Without the second, each process's kernels ran on every core's thread and, with one
    process per core, the OpenMP threads waiting at the end of each short kernel spun on the cores
    the other shards needed: corridor medium's four shards took 1.7x the CPU of one unsharded run."""
    import sys

    from splatscan.threads import THREADS_ENV

    os.environ.setdefault(THREADS_ENV, str(n))
    os.environ.setdefault("NUMBA_NUM_THREADS", str(n))
    if "numba" in sys.modules:  # imported already: its pool is sized, the calling thread's share is not
        import numba

        pool = int(numba.config.NUMBA_NUM_THREADS)  # type: ignore[attr-defined]  # set at import
        numba.set_num_threads(max(1, min(int(os.environ["NUMBA_NUM_THREADS"]), pool)))



def run_shard(scan_root: str | Path, work_dir: str | Path, params: CodebookParams, k: int,
              detection_views: Sequence[str] | None = None, *, n_shards: int | None = None,
              backend: str | None = None, cleaning: str | Path | None = None) -> dict[str, Any]:
    """Shard ``k`` of ``n_shards`` (None: ``params.shards`` resolved here): the depth pass and
    2A on its views, its masks with their inliers written to ``work_dir/shard-<k>.npz``.
    ``detection_views`` as for ``run_codebook`` (the views whose full depth the boxes read;
    None: every view); ``backend``: the renderer's, resolved by the caller (None: "auto" here,
    which imports torch to look for a GPU: half a GiB of a small shard's memory);
    ``cleaning``: the splat's cleaning (``write_cleaning``) when the caller computed it once
    for all shards (None: computed here). Returns its summary (views, the Gaussians whose
    geometry its depth pass read and their share of the splat, seconds, CPU seconds, peak RSS
    of this process, the depth files it wrote, relative to the scan)."""
    from splatscan.codebook.collect import collect_masks
    from splatscan.codebook.visible import SplatRows

    fresh_peak()  # a pool process runs shards one after another: this one's peak is its own
    w0, c0 = time.perf_counter(), time.process_time()
    timings: dict[str, float] = {}
    scan = ScanDir(scan_root)
    n_k = n_shards or resolve_k(params.shards, len(scan.cameras), max_worker_memory_gib())
    layout = plan_shards(scan, n_k)
    if not 0 <= k < layout.k:
        raise InputError(f"shard {k} of a {layout.k}-shard layout does not exist")
    views = layout.views[k]
    t0 = time.perf_counter()
    splat = SplatRows(scan.path_gaussians)  # read by rows through a memory map: a shard holds its views' part
    n = splat.n
    means = splat.columns(["x", "y", "z"])  # [N, 3]: 2A projects the centres
    opacities = splat.opacities()
    timings["read"] = time.perf_counter() - t0
    keep, clean, clean_report = np.ones(n, bool), None, None
    if params.cleans:
        from splatscan.scene.cleaning import CleanParams, classify_gaussians, flight_path

        t0 = time.perf_counter()
        clean = CleanParams()
        if cleaning is not None:
            keep, clean_report = read_cleaning(cleaning, n)
        else:  # it needs every Gaussian's neighbours: the whole splat
            keep, _, clean_report = classify_gaussians(splat.scene(np.arange(n)), clean, flight_path(scan.cameras))
        timings["clean"] = time.perf_counter() - t0
    t0 = time.perf_counter()
    detect = set(scan.view_names if detection_views is None else detection_views)
    # the candidates are the cleaned splat: the depth pass reads only those its views reach
    # (the renderer culls each view's frustum itself), 2A indexes their centres as an unsharded run
    rows = np.flatnonzero(keep)
    depth_files, tile_settings, depth_summary, read = _shard_depth(
        scan, splat, means, rows, opacities, layout, k, params, clean, detect, backend, Path(work_dir))
    timings["depth"] = time.perf_counter() - t0
    depth_rss = _peak_rss_gib()
    del rows, opacities
    c1 = time.process_time()
    entries = collect_masks(_ShardScan(scan.root, views), means, params, timings=timings,
                            keep=keep if params.cleans else None, tile_settings=tile_settings)
    cpu_2a = time.process_time() - c1
    path = Path(work_dir) / f"shard-{k}.npz"
    summary = {"shard": k, "n_shards": layout.k, "views": len(views), "owned_views": len(layout.core[k]),
               "gaussians": int(read), "gaussian_share": round(read / n, 4) if n else 0.0,
               "masks": len(entries), "depth": depth_summary, "depth_peak_rss_gib": round(depth_rss, 3),
               "cpu_2a_s": round(cpu_2a, 2), "timings_s": {k2: round(v, 3) for k2, v in timings.items()},
               "clean": clean_report, "depth_files": depth_files}
    summary.update({"wall_s": round(time.perf_counter() - w0, 2), "cpu_s": round(time.process_time() - c0, 2),
                    "peak_rss_gib": round(_peak_rss_gib(), 3)})
    write_partial(path, summary, views, entries)
    summary["partial"] = str(path)
    return summary


def write_cleaning(path: str | Path, keep: np.ndarray, report: dict[str, Any],
                   isolated: np.ndarray | None = None) -> None:
    """The splat's cleaning (``classify_gaussians``' keep [N] bool, report and, for the merge's
    cleaning.png, isolated [N] bool), for the shards."""
    # Any: savez checks a **dict of arrays against its allow_pickle flag too
    extra: dict[str, Any] = {} if isolated is None else {"isolated": np.packbits(isolated)}
    np.savez(path, keep=np.packbits(keep), n=np.int64(keep.size),
             report=np.frombuffer(json.dumps(report).encode(), np.uint8), **extra)


def read_cleaning(path: str | Path, n: int) -> tuple[npt.NDArray[np.bool_], dict[str, Any]]:
    try:
        z = np.load(path, allow_pickle=False)
        keep = np.unpackbits(z["keep"], count=int(z["n"])).astype(bool)
        report = json.loads(bytes(z["report"]).decode())
    except Exception as exc:
        raise FormatError(Path(path), f"not a readable cleaning ({type(exc).__name__}: {exc})",
                          hint="run the codebook again") from exc
    if keep.size != n:
        raise FormatError(Path(path), f"a cleaning of {keep.size} Gaussians, the splat has {n}",
                          hint="gaussians.ply changed since; run the codebook again")
    return keep, report


def read_cleaning_picture(path: str | Path) -> tuple[np.ndarray, np.ndarray] | None:
    """(keep, isolated) of a ``write_cleaning`` file that holds both; None if it has no
    ``isolated`` or cannot be read (the merge then classifies the splat again)."""
    try:
        with np.load(path, allow_pickle=False) as z:
            if "isolated" not in z.files:
                return None
            n = int(z["n"])
            return (np.unpackbits(z["keep"], count=n).astype(bool),
                    np.unpackbits(z["isolated"], count=n).astype(bool))
    except Exception:  # a picture is not worth failing the merge over: it is made again
        return None


def fresh_peak() -> None:
    """Give the memory freed by a previous shard in this process back to the system (the garbage
    collector, then glibc's ``malloc_trim``) and restart the process's peak RSS (Linux's
    ``clear_refs`` 5), so that ``_peak_rss_gib`` measures what follows. Best effort: elsewhere the
    peak stays the process's."""
    import ctypes
    import gc

    gc.collect()
    try:
        ctypes.CDLL("libc.so.6").malloc_trim(0)
    except (OSError, AttributeError):
        pass
    try:
        with open("/proc/self/clear_refs", "w") as f:
            f.write("5")
    except OSError:
        pass


def _peak_rss_gib() -> float:
    """This process's own peak RSS: Linux's VmHWM, since ru_maxrss carries a spawned child's
    parent's RSS at the fork across the exec."""
    try:
        with open("/proc/self/status") as f:
            for line in f:
                if line.startswith("VmHWM:"):
                    return int(line.split()[1]) / 2 ** 20
    except OSError:
        pass
    return resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 2 ** 20


def _shard_depth(scan: ScanDir, splat: SplatRows, means: np.ndarray, rows: np.ndarray, opacities: np.ndarray,
                 layout: ShardLayout, k: int, params: CodebookParams, clean: CleanParams | None, detect: set[str],
                 backend: str | None, work: Path) -> tuple[list[str], dict[str, Any] | None, dict[str, Any], int]:
    """The depth pass of ``run_codebook`` for this shard's views, rendered from those of ``rows``
    (the cleaned splat's) that its views reach (``visible.render_visible``): the depth tiles
    under the masks (the settings of ``ensure_tile_depth``, so the cache is the one an unsharded
    run reads), or with depth_pass "full" every view whole as ``run_codebook`` renders them
    (those with masks, and the detection views it owns). The detection boxes' tiles are the
    merge's (``detection_depth``: it has the objects). -> (files written, tile settings,
    summary, how many Gaussians' geometry it read)."""
    from splatscan.render.depth_tiles import TILE, cache_path, mask_tiles
    from splatscan.render.rasterize import resolve_backend
    from splatscan.scene.depth_record import depth_opacity_to_render

    clean_doc = None if clean is None else clean.to_dict()
    min_opacity = float(depth_opacity_to_render(scan, params.depth_min_opacity, list(scan.view_names),
                                                opacities, clean_doc))
    views, owned = layout.views[k], set(layout.core[k])
    if params.depth_pass == "full":  # as run_codebook: every view whole
        full = [v for v in views if scan.has_masks(v) or (v in owned and v in detect)]
    else:
        full = []
    full = [v for v in full if not scan.depth_path(v).is_file()]
    tiles = [v for v in views if v not in set(full) and not scan.depth_path(v).is_file() and scan.has_masks(v)]
    backend = resolve_backend(backend or "auto")
    settings = {"min_opacity": min_opacity, "clean": clean_doc, "backend": backend, "tile": TILE}
    cams = scan.cameras
    under_masks = {v: mask_tiles([m.bbox for m in scan.read_masks(v).masks], cams[v].width, cams[v].height,
                                 params.depth_window_for(cams[v].fx) // 2) for v in tiles}
    if min_opacity > 0:  # as depth_scene: the cleaned splat, then without the faint Gaussians
        rows = rows[opacities[rows] >= min_opacity]
    centres = np.array([cams[v].center for v in views], np.float64)
    written, summary, read = render_and_store(scan, splat, means, rows, under_masks, full, settings, centres,
                                              work / f"depth-{k}")
    written += [cache_path(scan, v).relative_to(scan.root).as_posix() for v in tiles if v in owned
                and cache_path(scan, v).is_file()]
    if written:
        written.append((scan.root / "depth" / "render.json").relative_to(scan.root).as_posix())
    return [p for p in written if (scan.root / p).is_file()], settings if tiles else None, summary, read


def render_and_store(scan: ScanDir, splat: SplatRows, means: np.ndarray, rows: np.ndarray,
                     tiles: dict[str, np.ndarray], full: Sequence[str], settings: dict[str, Any], centres: np.ndarray,
                     work: Path) -> tuple[list[str], dict[str, Any], int]:
    """Median depth from the Gaussians of ``rows`` the views reach: each of ``tiles``' views
    (view -> its tiles) completes its tile cache, each of ``full`` is written whole
    (depth/<view>.npy, with depth/render.json). ``centres``: the cameras' centres, whose nearest
    Gaussians are read first. -> (the depth/<view>.npy written, relative to the scan, a summary,
    how many Gaussians' geometry was read)."""
    from splatscan.codebook.visible import render_visible
    from splatscan.render.depth_tiles import TILE, store_tiles, tile_summary, tiles_to_render
    from splatscan.scene.depth_record import write_depth_record

    t0 = time.perf_counter()
    cams = scan.cameras
    todo = tiles_to_render(scan, tiles, settings)  # view -> (tiles missing, cached depth, cached tiles)
    wanted = {v: np.ones(((cams[v].height + TILE - 1) // TILE, (cams[v].width + TILE - 1) // TILE), bool)
              for v in full}
    wanted.update({v: missing for v, (missing, _, _) in todo.items()})
    summary: dict[str, Any] = {"views": 0, "full_views": len(full)}
    if not wanted:
        return [], summary, 0
    files, read, visible = render_visible(splat, means, rows, {v: cams[v] for v in wanted}, wanted,
                                          np.unique(centres, axis=0), work, backend=str(settings["backend"]))
    written: list[str] = []
    if full:
        write_depth_record(scan, float(settings["min_opacity"]), str(settings["backend"]), settings["clean"], None)
        for view in full:
            scan.write_depth(view, np.load(files[view]))
            written.append(scan.depth_path(view).relative_to(scan.root).as_posix())
    for view, (missing, old_depth, old_tiles) in todo.items():
        store_tiles(scan, view, np.load(files[view]), missing, old_depth, old_tiles, settings)
    shutil.rmtree(work, ignore_errors=True)
    if tiles:
        summary = {**tile_summary(tiles, todo, time.perf_counter() - t0), "full_views": len(full)}
    summary["visible"] = visible
    return written, summary, int(read.size)


def detection_depth(scan: ScanDir, params: CodebookParams, test_views: Sequence[str], members: np.ndarray,
                    means: np.ndarray, keep: np.ndarray | None, work: Path, backend: str
                    ) -> tuple[dict[str, Any] | None, dict[str, Any]]:
    """The detection boxes' depth, as ``run_codebook`` renders it once it has the objects: the
    tiles under the objects' centres (``members``: ``object_members``) in each of ``test_views``
    without depth/<view>.npy, rendered from the Gaussians those views reach (``keep``: the
    cleaning's, None: every Gaussian). -> (the tile cache's settings, or None when every view has
    its depth file; a summary)."""
    from splatscan.codebook.boxes import centre_tiles
    from splatscan.codebook.visible import SplatRows
    from splatscan.render.depth_tiles import TILE
    from splatscan.scene.cleaning import CleanParams
    from splatscan.scene.depth_record import depth_opacity_to_render

    views = [v for v in test_views if not scan.depth_path(v).is_file()]
    if not views:
        return None, {"views": 0}
    splat = SplatRows(scan.path_gaussians)
    opacities = splat.opacities()
    clean_doc = CleanParams().to_dict() if params.cleans else None
    min_opacity = float(depth_opacity_to_render(scan, params.depth_min_opacity, list(scan.view_names),
                                                opacities, clean_doc))
    settings = {"min_opacity": min_opacity, "clean": clean_doc, "backend": backend, "tile": TILE}
    rows = np.arange(splat.n) if keep is None else np.flatnonzero(keep)
    if min_opacity > 0:
        rows = rows[opacities[rows] >= min_opacity]
    del opacities
    cams = scan.cameras
    wanted = {v: centre_tiles(cams[v], members, means, TILE) for v in views}
    centres = np.array([cams[v].center for v in views], np.float64)
    _, summary, read = render_and_store(scan, splat, means, rows, wanted, [], settings, centres, work)
    return settings, {**summary, "gaussians": read}


# ---- a shard's result ------------------------------------------------------------------------

def write_partial(path: Path, summary: dict[str, Any], views: tuple[str, ...], entries: list[MaskEntry]) -> None:
    """One shard's masks after 2A, with their inliers, as an .npz (no pickles: it crosses machines)."""
    labels = sorted({e.label for e in entries})
    code = {lab: i for i, lab in enumerate(labels)}
    vix = {v: i for i, v in enumerate(views)}
    rle = [json.dumps(e.rle, separators=(",", ":")).encode() if e.rle is not None else b"" for e in entries]
    meta = {"format": PARTIAL_FORMAT, "summary": summary, "views": list(views), "labels": labels}

    def ragged(arrays: list[np.ndarray], dtype: npt.DTypeLike) -> tuple[npt.NDArray[np.int64], np.ndarray]:
        sizes = np.array([a.size for a in arrays], np.int64)
        flat = np.concatenate(arrays).astype(dtype) if arrays else np.zeros(0, dtype)
        return np.r_[0, np.cumsum(sizes)].astype(np.int64), flat

    e_off, e_g = ragged([e.gaussians for e in entries], np.int32)  # Gaussian indices (< 2^31)
    rim_off, rim_g = ragged([e.rim if e.rim is not None else np.zeros(0, np.int32) for e in entries], np.int32)
    has_rim = np.array([e.rim is not None for e in entries], bool)
    r_off = np.r_[0, np.cumsum([len(r) for r in rle])].astype(np.int64)
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = path.with_name(path.name + ".tmp.npz")
    np.savez(tmp, meta=np.frombuffer(json.dumps(meta).encode(), np.uint8),
             e_view=np.array([vix[e.view] for e in entries], np.int32),
             e_mask_id=np.array([e.mask_id for e in entries], np.int64),
             e_label=np.array([code[e.label] for e in entries], np.int32),
             e_score=np.array([e.score for e in entries], np.float64),
             e_mean_depth=np.array([e.mean_depth for e in entries], np.float64),
             e_off=e_off, e_g=e_g, rim_off=rim_off, rim_g=rim_g, has_rim=has_rim, r_off=r_off,
             r_blob=np.frombuffer(b"".join(rle), np.uint8))
    tmp.replace(path)


@dataclass
class Partial:
    """A shard's result as read back: its summary, views and masks after 2A."""

    summary: dict[str, Any]
    views: list[str]
    entries: list[MaskEntry]


def read_partial(path: str | Path) -> Partial:
    path = Path(path)
    try:
        z = np.load(path, allow_pickle=False)
        meta = json.loads(bytes(z["meta"]).decode())
    except Exception as exc:
        raise FormatError(path, f"not a readable shard result ({type(exc).__name__}: {exc})",
                          hint="run the shard again (its file may be truncated)") from exc
    if not isinstance(meta, dict) or meta.get("format") != PARTIAL_FORMAT:
        raise FormatError(path, f"format {meta.get('format') if isinstance(meta, dict) else meta!r}", field="format",
                          expected=PARTIAL_FORMAT)
    try:
        return _partial_entries(z, meta)
    except Exception as exc:  # arrays of other shapes or types, offsets out of range: not this writer's file
        raise FormatError(path, f"malformed shard result ({type(exc).__name__}: {exc})",
                          hint="run the shard again (its file may be from another version or damaged)") from exc


def _partial_entries(z: np.lib.npyio.NpzFile, meta: dict[str, Any]) -> Partial:
    """The entries of a partial's arrays (``read_partial``)."""
    views, labels = meta["views"], meta["labels"]
    # each z[name] reads its array from the archive again: every array once, before the loop
    e_off, r_off, blob = z["e_off"].tolist(), z["r_off"].tolist(), bytes(z["r_blob"])
    e_g, rim_g = z["e_g"].astype(np.int32), z["rim_g"].astype(np.int32)
    rim_off, has_rim = z["rim_off"].tolist(), z["has_rim"].tolist()
    e_view, e_mask_id, e_label = z["e_view"].tolist(), z["e_mask_id"].tolist(), z["e_label"].tolist()
    e_score, e_mean_depth = z["e_score"].tolist(), z["e_mean_depth"].tolist()
    entries = []
    for i in range(len(e_view)):
        raw = blob[r_off[i]:r_off[i + 1]]
        rim = rim_g[rim_off[i]:rim_off[i + 1]].copy() if has_rim[i] else None
        entries.append(MaskEntry(views[e_view[i]], int(e_mask_id[i]), labels[e_label[i]],
                                 float(e_score[i]), float(e_mean_depth[i]),
                                 e_g[e_off[i]:e_off[i + 1]].copy(), json.loads(raw) if raw else None,
                                 rim))
    return Partial(meta["summary"], list(views), entries)
