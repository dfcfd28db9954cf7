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
"""

from __future__ import annotations

import dataclasses
import time
from collections.abc import Callable, Sequence
from dataclasses import asdict, dataclass
from pathlib import Path
from typing import Literal

import numpy as np

from splatscan.codebook import gaga as gaga_mod
from splatscan.codebook.inliers import depth_adaptive_inliers, front_percentage_inliers, mask_mean_depth
from splatscan.codebook.mask_core import depth_support, mask_core
from splatscan.codebook.object_filter import MODES as OBJECT_FILTER_MODES
from splatscan.codebook.object_filter import (
    drop_single_mask_objects,
    filter_objects,
    median_masks,
    object_filter_rule,
    with_confidence,
)
from splatscan.codebook.objects import CodebookObject, MaskEntry
from splatscan.codebook.outliers import OutlierParams, remove_spatial_outliers
from splatscan.codebook.projection import GaussianIndex, project_centres
from splatscan.codebook.rims import restore_rims
from splatscan.codebook.semantic_merge import semantic_merge
from splatscan.codebook.separation import same_label_only, separate_masks
from splatscan.codebook.spatial_merge import absorb_subsumed, gaussian_cells, spatial_merge
from splatscan.codebook.voting import vote_labels
from splatscan.codebook.weights import filter_low_weight
from splatscan.errors import InputError
from splatscan.evaluate.boxes import centre_tiles, object_members
from splatscan.progress import ProgressFn, no_progress, scaled
from splatscan.scene import ScanDir
from splatscan.scene.cleaning import CleanParams, classify_gaussians
from splatscan.scene.depth_record import depth_opacity_to_render, parse_min_opacity, read_depth_record
from splatscan.threads import ordered_map, worker_threads

STEPS = ("depth", "semantic", "filter1", "spatial", "filter2", "object_filter", "outliers")
METHODS = ("ours", "gaga")

# Named parameter sets (``--preset``). "default" is the dataclass's defaults (the best we have
# measured, bench/results/robustness.json); "paper" is the paper's method exactly: Luiten's
# depth, no cleaning, 3A only above 10 classes, 3B on all points without the cluster drop, no
# in-view separation.
PRESETS: dict[str, dict] = {
    "default": {},
    "paper": {"depth_min_opacity": 0.0, "clean": "off", "object_filter": "paper", "separate_in_view": False,
              "spatial_linkage": "single", "absorb_share": 0.0, "core_jump": 0.0, "core_erode": 0.0,
              "nested_ratio": 0.0, "support_share": 0.0, "absorb_same_label": 0.0, "fold_cell": 0.0,
              "outlier_min_cluster_fraction": 0.0, "outlier_max_points": 0},
}


def _parse_bool(text: str) -> bool:
    t = text.strip().lower()
    if t in ("1", "true", "yes", "on"):
        return True
    if t in ("0", "false", "no", "off"):
        return False
    raise ValueError(text)


@dataclass(frozen=True)
class CodebookParams:
    """Codebook parameters. The defaults are the "default" preset: the paper's thresholds (Table 3
    and §3.2-3.3) with our additions on (cleaning, in-view separation, the data-dependent 3A
    rule, 3B's cluster drop); ``from_preset("paper")`` is the paper's method exactly."""

    # -- what runs ---------------------------------------------------------------------------
    preset: Literal["default", "paper"] = "default"
    """The preset these parameters started from (PRESETS); a record only."""
    method: Literal["ours", "gaga"] = "ours"
    """Ours, or GAGA's association (the baseline)."""
    without: tuple[str, ...] = ()
    """Ablations: steps of STEPS skipped (``depth``: 2A replaced by GAGA's selection)."""
    seed: int = 0
    """Seed of 3B's subsampling."""
    shards: int | Literal["auto"] = 1
    """Views cut into this many spatially coherent shards along the trajectory, each running the
    depth pass and 2A on its own views and Gaussians (in parallel: a process pool, or the
    codebook workers); 2B-3B then run once on all the masks, so the codebook is the unsharded
    one (``shards``, ``shard_merge``, docs/shards.md). 1: unsharded; "auto": from the view
    count and SPLATSCAN_CODEBOOK__MAX_WORKER_MEMORY."""
    # -- the splat and its depth (before 2A) ---------------------------------------------------
    clean: Literal["auto", "on", "off"] = "auto"
    """Leave the splat's haze and floaters out of the depth pass and of the inliers
    (``splatscan.scene.cleaning``); "auto": on for ours, off for GAGA (its published method)."""
    depth_min_opacity: float | Literal["auto"] = 0.0
    """Depth pass: leave out Gaussians below this opacity; 0 = Luiten's median depth (the
    paper's); "auto": 0.3 when at most 10 % of the Gaussians are below it, else 0."""
    depth_pass: Literal["tiles", "full"] = "tiles"
    """Depth pass: "tiles" renders just the 16x16 tiles where the depth is read: under each
    view's masks (2A) and, once the objects exist, under their centres in the detection views
    (the boxes); the same values there as a full render, cached in depth/tiles/. "full" renders
    every view whole into depth/<view>.npy."""
    # -- 2A: depth-adaptive inliers (the paper's eqs. 1-4) -------------------------------------
    depth_window: int = 7
    """2A neighbourhood window (odd, pixels)."""
    depth_cap: float = 0.5
    """2A: T, the largest depth difference a neighbour contributes to delta (metres)."""
    depth_floor: float = 0.0
    """2A: lower bound on delta (metres); the paper has none."""
    core_jump: float = 0.05
    """2A (ours; 0 = off, the paper's): the mask's pieces behind a depth jump of more than this
    fraction of the depth (its spill onto the background) are left out (``mask_core``)."""
    core_support: bool = False
    """2A (ours, with ``core_jump``; an option): the mask's main depth piece is the widest of
    those whose Gaussians at the rendered depth tile them (a translucent floater near the camera
    renders as a wide near patch with one Gaussian behind it; ``mask_core``). Off: it changes
    the clean scans' results too and was not measured across them (docs/artifacts.md)."""
    core_erode: float = 0.005
    """2A (ours; 0 = off): inliers from the mask eroded by this fraction of the image width
    (its uncertain boundary band left out; ``mask_core``)."""
    # -- 2B-2E: merging and filtering ----------------------------------------------------------
    tau_overlap: float = 0.2
    """2B: a mask joins the best same-label object above this overlap score."""
    nested_ratio: float = 0.3
    """2B (ours; 0 = off, the paper's): a mask with fewer inliers than this fraction of the
    median of an object's masks does not join it (a window seen inside a door-sized object
    that took the door's views labelled "window"); it joins another or starts its own."""
    support_share: float = 0.0
    """2B (ours; 0 = off, the paper's): the overlap I counts only an object's Gaussians that at
    least this share of its masks selected (not the spill a few masks brought in)."""
    tau_filter1: float = 0.4
    """2C: Gaussians under this fraction of their object's largest weight are dropped."""
    tau_spatial: float = 0.3
    """2D: objects overlapping both ways above this fraction merge."""
    spatial_linkage: Literal["group", "single"] = "group"
    """2D: "single" (the paper) merges every connected component of the overlap graph, so one
    object lying across two chains them; "group" (ours) joins two groups only while their
    pooled Gaussians still overlap both ways above tau_spatial."""
    tau_filter2: float = 0.3
    """2E: as 2C, after the spatial merge."""
    separate_in_view: bool = True
    """2B/2D (ours; off in the paper): masks of one view with 2D IoU below separate_max_iou are
    different objects."""
    separate_max_iou: float = 0.5
    """The 2D IoU under which two same-view masks are separate detections."""
    absorb_share: float = 0.5
    """After 2E (ours; 0 = off, the paper's): an object with more than this share of its
    Gaussians inside another, at most absorb_support times its masks and never detected beside
    it in one view, is folded into it (a label-confused view of the same thing)."""
    absorb_support: float = 0.25
    """The most masks, as a fraction of the container's, that a folded object may hold."""
    absorb_same_label: float = 0.6
    """After 2E (ours; 0 = off, the paper's): an object with more than this share of its Gaussians inside a
    same-label object with more masks is folded into it, even when a view detected both (one
    thing boxed twice, whole and part, split in 2B)."""
    fold_cell: float = 0.2
    """The folding (ours; 0 = on the Gaussians themselves): containment measured on the cubic
    cells of this edge (metres) that the objects' Gaussians occupy. Views of a doubled or
    thickened surface select different Gaussians of it, which share cells."""
    # -- 3A: object filtering ------------------------------------------------------------------
    object_filter: Literal["auto", "paper", "on", "off"] = "auto"
    """"auto": tau_object above object_filter_classes classes or when a typical mask's object has
    at least object_filter_min_masks masks, else only single-mask objects removed; "paper":
    tau_object above object_filter_classes classes, nothing otherwise; "on"; "off"."""
    tau_object: float = 0.8
    """3A: objects with c_O below this are removed."""
    object_filter_classes: int = 10
    """3A applies tau_object to scans of more classes than this (the paper's rule)."""
    object_filter_min_masks: int = 40
    """"auto": tau_object when the mask-weighted median of masks per object reaches this."""
    # -- 3B: spatial outliers ------------------------------------------------------------------
    min_pts: int = 6
    """3B: HDBSCAN's minPts (and the k of the k-dist elbow)."""
    min_membership: float = 0.05
    """3B: points with a lower HDBSCAN membership probability are dropped."""
    knee_sensitivity: float = 1.0
    """3B: kneed's S."""
    outlier_max_points: int = 8000
    """3B: HDBSCAN fits on at most this many centres per object (0: all, the paper's)."""
    outlier_min_cluster_fraction: float = 0.1
    """3B (ours; 0 = the paper's): clusters under this fraction of the largest are dropped."""
    # -- GAGA (the baseline, and --without depth) ----------------------------------------------
    gaga_patches: int = 32
    """GAGA's patch grid (-np)."""
    gaga_front: float = 0.2
    """GAGA's front fraction per patch (-fp)."""
    gaga_tau: float = 0.1
    """GAGA's overlap threshold (-ot)."""
    # -- detections (boxes of the 3D objects in the test views) --------------------------------
    box_visibility_tol: float = 0.1
    """Metres behind the median depth that a centre still counts as visible."""
    box_min_pixels: int = 1
    """Visible centres an object needs in a view to get a box there."""
    box_source: Literal["depth", "index"] = "depth"
    """"depth": centres against the median depth; "index": the rendered median_index."""

    def __post_init__(self) -> None:
        for f in dataclasses.fields(self):  # strings from a command line or a job's JSON
            v, default = getattr(self, f.name), f.default
            if isinstance(v, str) and not isinstance(default, str) and \
                    f.name not in ("without", "depth_min_opacity", "shards"):
                try:
                    v = _parse_bool(v) if isinstance(default, bool) else type(default)(v)
                except ValueError as exc:
                    want = "on or off" if isinstance(default, bool) else f"a {type(default).__name__}"
                    raise InputError(f"codebook parameter {f.name}={v!r}: expected {want}") from exc
                object.__setattr__(self, f.name, v)
            elif isinstance(default, float) and isinstance(v, int) and not isinstance(v, bool):
                object.__setattr__(self, f.name, float(v))
        if isinstance(self.without, str):
            object.__setattr__(self, "without", tuple(s for s in self.without.split(",") if s))
        if self.preset not in PRESETS:
            raise InputError(f"codebook preset {self.preset!r} is unknown; choose one of {list(PRESETS)}")
        if self.method not in METHODS:
            raise InputError(f"codebook method '{self.method}' is unknown; choose one of {list(METHODS)}")
        object.__setattr__(self, "without", tuple(self.without))
        bad = [s for s in self.without if s not in STEPS]
        if bad:
            raise InputError(f"--without {bad[0]}: unknown step; choose from {list(STEPS)}")
        if self.method == "gaga" and self.without:
            raise InputError("--without applies to method 'ours' only")
        for name in ("tau_overlap", "tau_filter1", "tau_spatial", "tau_filter2", "gaga_front", "gaga_tau",
                     "min_membership", "separate_max_iou", "absorb_share", "absorb_support", "core_jump",
                     "core_erode", "nested_ratio", "support_share", "absorb_same_label"):
            v = getattr(self, name)
            if not 0.0 <= v <= 1.0:
                raise InputError(f"{name} = {v}: must be in [0, 1]")
        if self.depth_window < 1 or self.depth_window % 2 == 0:
            raise InputError(f"depth_window = {self.depth_window}: must be an odd positive integer")
        if self.depth_cap < 0 or self.depth_floor < 0 or self.fold_cell < 0:
            raise InputError("depth_cap, depth_floor and fold_cell must be >= 0")
        try:
            object.__setattr__(self, "depth_min_opacity", parse_min_opacity(self.depth_min_opacity))
        except InputError as exc:
            raise InputError(f"depth_min_opacity: {exc}") from None
        if self.object_filter not in OBJECT_FILTER_MODES:
            raise InputError(f"object_filter = {self.object_filter!r}: choose one of "
                             f"{', '.join(OBJECT_FILTER_MODES)}")
        if self.clean not in ("auto", "on", "off"):
            raise InputError(f"clean = {self.clean!r}: choose auto, on or off")
        if self.depth_pass not in ("tiles", "full"):
            raise InputError(f"depth_pass = {self.depth_pass!r}: choose 'tiles' or 'full'")
        if self.spatial_linkage not in ("group", "single"):
            raise InputError(f"spatial_linkage = {self.spatial_linkage!r}: choose 'group' or 'single'")
        if self.box_source not in ("depth", "index"):
            raise InputError(f"box_source = {self.box_source!r}: choose 'depth' or 'index'")
        if self.min_pts < 1 or self.gaga_patches < 1 or self.object_filter_min_masks < 1:
            raise InputError("min_pts and gaga_patches must be >= 1")
        from splatscan.codebook.shards import parse_shards

        object.__setattr__(self, "shards", parse_shards(self.shards))

    @property
    def method_name(self) -> str:
        if self.method == "gaga":
            return "gaga"
        return "ours" if not self.without else "ours-without-" + "+".join(s for s in STEPS if s in self.without)

    @property
    def cleans(self) -> bool:
        """Whether the splat is cleaned before 2A (``clean``, "auto" resolved)."""
        return self.clean == "on" or (self.clean == "auto" and self.method == "ours")

    def object_filter_rule(self, n_classes: int, masks_per_object: float | None = None) -> str:
        """The 3A filter these parameters apply to a scan of ``n_classes`` classes whose objects
        have a median of ``masks_per_object`` masks: "tau_object", "single_mask" or "none"
        (GAGA and ``--without object_filter``: none)."""
        if self.method == "gaga" or "object_filter" in self.without:
            return "none"
        return object_filter_rule(self.object_filter, n_classes, self.object_filter_classes, masks_per_object,
                                  self.object_filter_min_masks)

    def to_dict(self) -> dict:
        d = asdict(self)
        d["without"] = list(self.without)
        return d

    @classmethod
    def field_docs(cls) -> dict[str, str]:
        """{field: its docstring} (the string literal under each field in the source)."""
        import ast
        import inspect
        import textwrap

        tree = ast.parse(textwrap.dedent(inspect.getsource(cls)))
        body = tree.body[0].body
        docs = {}
        for node, nxt in zip(body, body[1:], strict=False):
            if isinstance(node, ast.AnnAssign) and isinstance(nxt, ast.Expr) and isinstance(nxt.value, ast.Constant):
                docs[node.target.id] = " ".join(str(nxt.value.value).split())
        return docs

    @classmethod
    def from_preset(cls, preset: str = "default", **fields) -> CodebookParams:
        """The ``preset``'s parameters (PRESETS) with ``fields`` on top (e.g. method, without)."""
        if preset not in PRESETS:
            raise InputError(f"codebook preset {preset!r} is unknown; choose one of {list(PRESETS)}")
        return cls(**{**PRESETS[preset], **fields, "preset": preset})

    @classmethod
    def from_overrides(cls, base: CodebookParams | None = None, **overrides: str) -> CodebookParams:
        """Parameters with ``--set key=value`` strings converted to the fields' types."""
        base = base or cls()
        fields = {f.name: f for f in dataclasses.fields(cls)}
        values = {}
        for key, raw in overrides.items():
            if key not in fields or key in ("method", "without", "preset"):
                raise InputError(f"--set {key}=...: unknown codebook parameter; known: "
                                 f"{sorted(k for k in fields if k not in ('method', 'without', 'preset'))}")
            values[key] = raw  # converted by __post_init__
        return dataclasses.replace(base, **values)


# ---- inputs ---------------------------------------------------------------------------------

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
                      wanted_tiles: Callable[[str, int], np.ndarray] | None = None) -> tuple[dict | None, dict]:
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
    halo = params.depth_window // 2
    wanted = {}
    for v in todo:
        if wanted_tiles is not None:
            wanted[v] = wanted_tiles(v, TILE)
            continue
        cam = scan.cameras[v]
        boxes = [m.bbox for m in scan.read_masks(v).masks] if scan.has_masks(v) else []
        wanted[v] = mask_tiles(boxes, cam.width, cam.height, halo)
    scene, _ = depth_scene(scan, scan.gaussians(), float(min_opacity), clean, keep)
    summary = render_depth_tiles(scan, scene, wanted, settings, backend=backend, progress=progress)
    return settings, summary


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
                  progress: ProgressFn = no_progress, timings: dict | None = None,
                  keep: np.ndarray | None = None, tile_settings: dict | None = None) -> list[MaskEntry]:
    """Step 2A (or GAGA's selection) for every mask of every view, in view then mask-id order;
    with ``keep`` ([N] bool, the cleaning's result) only those Gaussians can be inliers."""
    from splatscan.render.depth_tiles import read_depth_for

    timings = timings if timings is not None else {}
    gaga_style = params.method == "gaga" or "depth" in params.without
    znear = gaga_mod.ZNEAR if params.method == "gaga" else 1e-6
    rounding = "gaga" if params.method == "gaga" else "floor"
    select = {"window": params.depth_window, "cap": params.depth_cap, "floor": params.depth_floor}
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
        proj = project_centres(index, scan.cameras[view], znear=znear, rounding=rounding, region=region)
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
                g, mean_d = depth_adaptive_inliers(proj, core, depth, **select)
                if core is not whole:
                    rim = np.setdiff1d(depth_adaptive_inliers(proj, whole, depth, **select)[0], g, assume_unique=True)
            out.append(MaskEntry(view, m.id, m.label, float(m.score), mean_d, g, m.rle, rim))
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


# ---- the pipeline ----------------------------------------------------------------------------

def associate(entries: list[MaskEntry], n_gaussians: int, params: CodebookParams,
              timings: dict, means: np.ndarray | None = None) -> list[CodebookObject]:
    """Steps 2B-2F (or GAGA's association + 2F) on the collected masks, with each object's
    confidence: the part of the codebook that works on one set of views (a shard's, or all)."""
    if params.method == "gaga":
        objs = _timed(timings, "merge", gaga_mod.gaga_associate, entries, n_gaussians, tau=params.gaga_tau)
        objs = _timed(timings, "voting", vote_labels, objs, entries)
        return with_confidence(objs, entries)
    skip = set(params.without)
    # one 2D IoU pass serves both: any-label separations for the folding, same-label for 2B/2D
    apart = _timed(timings, "separation", separate_masks, entries, max_iou=params.separate_max_iou,
                   same_label=False) if params.absorb_share > 0 else None
    if not params.separate_in_view:
        separate = None
    elif apart is not None:
        separate = _timed(timings, "separation", same_label_only, apart, entries)
    else:
        separate = _timed(timings, "separation", separate_masks, entries, max_iou=params.separate_max_iou)
    objs = _timed(timings, "merge", semantic_merge, entries, n_gaussians, tau_overlap=params.tau_overlap,
                  semantic="semantic" not in skip, separate=separate, nested_ratio=params.nested_ratio,
                  support_share=params.support_share)
    if "filter1" not in skip:
        objs = _timed(timings, "filter1", filter_low_weight, objs, entries, tau=params.tau_filter1)
    if "spatial" not in skip:
        objs = _timed(timings, "spatial", spatial_merge, objs, n_gaussians, tau_spatial=params.tau_spatial,
                      separate=separate, linkage=params.spatial_linkage)
    if "filter2" not in skip:
        objs = _timed(timings, "filter2", filter_low_weight, objs, entries, tau=params.tau_filter2)
    if apart is not None:
        # the fold's "same label" is the label 2F will give: a 2D merge keeps its first member's
        # label until then (an exit sign's views joined to one fire-alarm view read "fire alarm")
        objs = _timed(timings, "voting", vote_labels, objs, entries)
        cells = None
        if params.fold_cell > 0:
            if means is None:
                raise ValueError("fold_cell > 0: associate needs the Gaussians' means")
            cells = gaussian_cells(means, params.fold_cell)
        masks_of = {min(o.masks): len(o.masks) for o in objs if o.masks}
        objs = _timed(timings, "absorb", absorb_subsumed, objs, n_gaussians, apart, share=params.absorb_share,
                      support=params.absorb_support, same_label_share=params.absorb_same_label, cells=cells)
        if "filter2" not in skip:  # a folded object brings its spill: weigh the joined masks as 2E does
            # (only the joined ones: 2E's filter leaves an object it already filtered as it is)
            joined = [k for k, o in enumerate(objs) if o.masks and masks_of.get(min(o.masks)) != len(o.masks)]
            weighed = _timed(timings, "filter2", filter_low_weight, [objs[k] for k in joined], entries,
                             tau=params.tau_filter2)
            for k, o in zip(joined, weighed, strict=False):
                objs[k] = o
    objs = _timed(timings, "voting", vote_labels, objs, entries)
    objs = _timed(timings, "rims", restore_rims, objs, entries, tau=params.tau_filter2)
    return with_confidence(objs, entries)


def finish_objects(objs: list[CodebookObject], entries: list[MaskEntry], means: np.ndarray, n_classes: int,
                   params: CodebookParams, timings: dict, choices: dict | None = None) -> list[CodebookObject]:
    """Steps 3A-3B on associated objects (once, on all of them); ``choices`` receives what the
    data-dependent settings resolved to ("object_filter")."""
    choices = choices if choices is not None else {}
    if params.method == "gaga":  # GAGA's published method has neither step
        return list(objs)
    skip = set(params.without)
    per_object = median_masks(objs)
    rule = params.object_filter_rule(n_classes, per_object)
    choices["object_filter"] = {"mode": params.object_filter, "rule": rule, "classes": n_classes,
                                "typical_object_masks": per_object}
    if rule == "tau_object":
        objs = _timed(timings, "object_filter", filter_objects, objs, entries, tau_object=params.tau_object)
    elif rule == "single_mask":
        objs = _timed(timings, "object_filter", drop_single_mask_objects, objs)
    if "outliers" not in skip:
        op = OutlierParams(min_pts=params.min_pts, min_membership=params.min_membership,
                           knee_sensitivity=params.knee_sensitivity, max_points=params.outlier_max_points,
                           min_cluster_fraction=params.outlier_min_cluster_fraction, seed=params.seed)
        objs = _timed(timings, "outliers", remove_spatial_outliers, objs, means, op)
    return [o for o in objs if o.gaussians.size > 0]


def build_objects(entries: list[MaskEntry], means: np.ndarray, n_classes: int, params: CodebookParams,
                  timings: dict, choices: dict | None = None) -> list[CodebookObject]:
    """Steps 2B-3B (or GAGA's association + 2F): ``associate`` then ``finish_objects``."""
    objs = associate(entries, means.shape[0], params, timings, means)
    return finish_objects(objs, entries, means, n_classes, params, timings, choices)


def _timed(timings: dict, name: str, fn, *a, **kw):
    t0 = time.perf_counter()
    out = fn(*a, **kw)
    timings[name] = timings.get(name, 0.0) + time.perf_counter() - t0
    return out


def run_codebook(scan_root: str | Path, out_root: str | Path, params: CodebookParams = CodebookParams(),
                 progress: ProgressFn = no_progress, *, detection_views: Sequence[str] | None = None) -> dict:
    """Build the codebook of ``scan_root`` and write the result directory ``out_root``
    (docs/formats.md "A result directory"). ``detection_views``: the views detections.json covers
    (callers pass ``ScanDir.detection_views()``, the test views where the scan has them; the
    codebook itself never reads gt/); None: every view. Returns a JSON-serialisable summary."""
    from splatscan.codebook.result import compute_detections, update_timings, write_result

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
        keep, isolated, clean_report = classify_gaussians(gaussians, clean)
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
    choices: dict = {"clean": clean_report}
    objects = build_objects(entries, means, len(scan.classes), params, timings, choices)
    timings["association"] = timings.get("inliers", 0.0) + timings.get("merge", 0.0)
    progress(0.85, "rendering objects into the test views")
    t0 = time.perf_counter()
    det_summary = {"views": 0}
    members = object_members([o.gaussians for o in objects])  # the boxes' tiles and the boxes read them
    if params.box_source == "depth" and params.depth_pass == "tiles":
        t1 = time.perf_counter()
        det_settings, det_summary = ensure_tile_depth(
            scan, test_views, params, scaled(progress, 0.85, 0.95), clean=clean, keep=keep, opacities=opacities,
            wanted_tiles=lambda v, tile: centre_tiles(scan.cameras[v], members, means, tile))
        tile_settings = tile_settings or det_settings
        timings["depth"] += time.perf_counter() - t1
    detections = compute_detections(scan, test_views, objects, means, params, keep, depth_settings=tile_settings,
                                    members=members)
    timings["detections"] = time.perf_counter() - t0
    t0 = time.perf_counter()
    write_result(out_root, scan, params, entries, objects, means, detections, timings,
                 choices=choices)
    if clean_picture is not None:  # where a person would rather look: what the cleaning left out
        from splatscan.report.figures import cleaning_plan

        centres = np.array([c.center for c in scan.cameras.values()])
        (out_root / "cleaning.png").write_bytes(cleaning_plan(means, *clean_picture, centres))
    timings["write"] = time.perf_counter() - t0
    timings["total"] = time.perf_counter() - t_start
    update_timings(out_root, timings)
    n_views = sum(1 for v in views if scan.has_masks(v))
    steps_2a_2f = sum(timings.get(k, 0.0)
                      for k in ("inliers", "merge", "filter1", "spatial", "filter2", "absorb", "voting"))
    progress(1.0, f"{len(objects)} objects")
    return {
        "method": params.method_name,
        "n_views": len(views),
        "n_views_with_masks": n_views,
        "n_masks": len(entries),
        "n_masks_without_inliers": int(sum(1 for e in entries if e.gaussians.size == 0)),
        "n_objects": len(objects),
        "object_filter_rule": choices.get("object_filter", {}).get("rule", "none"),
        "n_depth_rendered": n_rendered,
        "depth_tiles": tile_summary,
        "depth_tiles_detections": det_summary,
        "depth_min_opacity_applied": depth_record["min_opacity"] if depth_record else None,
        "clean": clean_report,
        "n_detection_views": len(test_views),
        "views_per_s_2a_2f": n_views / steps_2a_2f if steps_2a_2f > 0 else None,
        "timings_s": timings,
        "out": str(out_root),
    }
