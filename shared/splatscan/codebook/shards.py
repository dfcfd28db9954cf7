"""Sharding the codebook (docs/shards.md): the views cut into K spatially coherent
shards, each running the depth pass and 2A on its own views and on the Gaussians inside its
views' frustums only; the merge (``shard_merge``) runs 2B-3B once on every shard's masks.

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
Gaussians in their frustums, runs 2A and writes its masks with their inliers
(``write_partial``) for the merge.
"""

from __future__ import annotations

import json
import math
import os
import resource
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


def frustum_rows(scene: GaussianScene, rows: np.ndarray, cameras: Iterable[Camera]) -> np.ndarray:
    """The subset of ``rows`` (ascending) whose Gaussians may show in any of ``cameras``: the
    renderer's own conservative cell culling (``CellIndex.rows_in_view``), with the near plane
    of 2A's projection (every centre in front of a camera), so that the depth rendered and the
    inliers found from this subset are those of the whole splat."""
    from splatscan.render.config import DEFAULT_CONFIG
    from splatscan.render.prepare import CellIndex, covariances_3d

    sub = scene.subset(rows)
    cov, _ = covariances_3d(sub.quats, sub.log_scales, sub.opacity_logits)
    cells = CellIndex.build(sub.means, cov)
    hit = np.zeros(len(rows), bool)
    for cam in cameras:
        hit[cells.rows_in_view(cam.R, cam.t, cam.fx, cam.fy, cam.cx, cam.cy, int(cam.width), int(cam.height),
                               1e-6, DEFAULT_CONFIG.jacobian_clamp)] = True
    return np.asarray(rows)[hit]


class _ShardScan(ScanDir):
    """The scan seen through one shard: its views only (what ``collect_masks`` iterates)."""

    def __init__(self, root: Path, views: tuple[str, ...]):
        super().__init__(root)
        self._views = list(views)

    @property
    def view_names(self) -> list[str]:
        return list(self._views)


# ---- one shard ---------------------------------------------------------------------------------

def run_shard(scan_root: str | Path, work_dir: str | Path, params: CodebookParams, k: int,
              detection_views: Sequence[str] | None = None, *, n_shards: int | None = None,
              backend: str | None = None, cleaning: str | Path | None = None) -> dict[str, Any]:
    """Shard ``k`` of ``n_shards`` (None: ``params.shards`` resolved here): the depth pass and
    2A on its views, its masks with their inliers written to ``work_dir/shard-<k>.npz``.
    ``detection_views`` as for ``run_codebook`` (the views whose full depth the boxes read;
    None: every view); ``backend``: the renderer's, resolved by the caller (None: "auto" here,
    which imports torch to look for a GPU: half a GiB of a small shard's memory);
    ``cleaning``: the splat's cleaning (``write_cleaning``) when the caller computed it once
    for all shards (None: computed here). Returns its summary (views, Gaussians, seconds, CPU
    seconds, peak RSS of this process, the depth files it wrote, relative to the scan)."""
    from splatscan.codebook.collect import collect_masks
    from splatscan.scene.cleaning import CleanParams, classify_gaussians

    w0, c0 = time.perf_counter(), time.process_time()
    timings: dict[str, float] = {}
    scan = ScanDir(scan_root)
    n_k = n_shards or resolve_k(params.shards, len(scan.cameras), max_worker_memory_gib())
    layout = plan_shards(scan, n_k)
    if not 0 <= k < layout.k:
        raise InputError(f"shard {k} of a {layout.k}-shard layout does not exist")
    views = layout.views[k]
    t0 = time.perf_counter()
    geometry = read_geometry(scan)
    n = len(geometry)
    timings["read"] = time.perf_counter() - t0
    keep, clean, clean_report = np.ones(n, bool), None, None
    if params.cleans:
        t0 = time.perf_counter()
        clean = CleanParams()
        if cleaning is not None:
            keep, clean_report = read_cleaning(cleaning, n)
        else:
            keep, _, clean_report = classify_gaussians(geometry, clean)
        timings["clean"] = time.perf_counter() - t0
    t0 = time.perf_counter()
    cams = scan.cameras
    rows = frustum_rows(geometry, np.flatnonzero(keep), [cams[v] for v in views])
    timings["frustums"] = time.perf_counter() - t0
    t0 = time.perf_counter()
    detect = set(scan.view_names if detection_views is None else detection_views)
    means, opacities, scene = geometry.means, geometry.opacities, geometry.subset(rows)  # [N, 3], [N], the shard's
    del geometry, keep  # a shard holds the whole splat's positions and opacities only
    depth_files, tile_settings, depth_summary = _shard_depth(scan, scene, rows, opacities, layout, k, params, clean,
                                                             detect, backend)
    del scene
    timings["depth"] = time.perf_counter() - t0
    depth_rss = _peak_rss_gib()
    in_shard = np.zeros(n, bool)
    in_shard[rows] = True
    c1 = time.process_time()
    entries = collect_masks(_ShardScan(scan.root, views), means, params, timings=timings, keep=in_shard,
                            tile_settings=tile_settings)
    cpu_2a = time.process_time() - c1
    path = Path(work_dir) / f"shard-{k}.npz"
    summary = {"shard": k, "n_shards": layout.k, "views": len(views), "owned_views": len(layout.core[k]),
               "gaussians": int(rows.size), "masks": len(entries),
               "depth": depth_summary, "depth_peak_rss_gib": round(depth_rss, 3),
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


def _shard_depth(scan: ScanDir, scene: GaussianScene, rows: np.ndarray, opacities: np.ndarray, layout: ShardLayout,
                 k: int, params: CodebookParams, clean: CleanParams | None, detect: set[str],
                 backend: str | None) -> tuple[list[str], dict[str, Any] | None, dict[str, Any]]:
    """The depth pass of ``run_codebook`` for this shard's views, rendered from ``rows`` only:
    full depth/<view>.npy for the detection views it owns (box_source "depth" or depth_pass
    "full"), depth tiles under the masks for the rest (the settings of ``ensure_tile_depth``, so
    the cache is the one an unsharded run reads). -> (files written, tile settings, summary)."""
    from splatscan.render.depth_tiles import cache_path, mask_tiles, render_depth_tiles
    from splatscan.render.rasterize import rasterize_batch, resolve_backend
    from splatscan.scene.depth_record import depth_opacity_to_render, write_depth_record

    clean_doc = None if clean is None else clean.to_dict()
    min_opacity = float(depth_opacity_to_render(scan, params.depth_min_opacity, list(scan.view_names),
                                                opacities, clean_doc))
    views, owned = layout.views[k], set(layout.core[k])
    need = [v for v in views if scan.has_masks(v) or (v in owned and v in detect)]
    if params.depth_pass == "full":  # as run_codebook: every view whole
        full = need
    else:  # full depth where the boxes read it (the owned detection views), tiles under the masks elsewhere
        full = [v for v in need if v in owned and v in detect and params.box_source == "depth"]
    full = [v for v in full if not scan.depth_path(v).is_file()]
    tiles = [v for v in need if v not in set(full) and not scan.depth_path(v).is_file() and scan.has_masks(v)]
    if min_opacity > 0:  # as depth_scene: the cleaned splat, then without the faint Gaussians
        scene = scene.subset(np.flatnonzero(opacities[rows] >= min_opacity))
    backend = resolve_backend(backend or "auto")
    written: list[str] = []
    if full:
        write_depth_record(scan, min_opacity, backend, clean_doc, None)
        cams = scan.cameras
        for view, out in zip(full, rasterize_batch(scene, (cams[v] for v in full), outputs=("median_depth",),
                                                   backend=backend), strict=False):
            scan.write_depth(view, out["median_depth"])
            written.append(scan.depth_path(view).relative_to(scan.root).as_posix())
    settings, summary = None, {"views": 0, "full_views": len(full)}
    if tiles:
        settings = {"min_opacity": min_opacity, "clean": clean_doc, "backend": backend, "tile": 16}
        halo = params.depth_window // 2
        wanted = {}
        for v in tiles:
            cam = scan.cameras[v]
            wanted[v] = mask_tiles([m.bbox for m in scan.read_masks(v).masks], cam.width, cam.height, halo)
        summary = {**render_depth_tiles(scan, scene, wanted, settings, backend=backend), "full_views": len(full)}
        written += [cache_path(scan, v).relative_to(scan.root).as_posix() for v in tiles if v in owned
                    and cache_path(scan, v).is_file()]
    if written:
        written.append((scan.root / "depth" / "render.json").relative_to(scan.root).as_posix())
    return [p for p in written if (scan.root / p).is_file()], settings, summary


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
