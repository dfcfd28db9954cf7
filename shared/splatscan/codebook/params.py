"""The codebook's parameters (``CodebookParams``), its named presets and the steps an ablation
may skip: what a run is asked to do, checked and converted from command-line or JSON strings."""

from __future__ import annotations

import dataclasses
from collections.abc import Iterable
from dataclasses import asdict, dataclass
from typing import Any, Literal, cast

from splatscan.codebook.object_filter import MODES as OBJECT_FILTER_MODES
from splatscan.codebook.object_filter import object_filter_rule
from splatscan.errors import InputError
from splatscan.scene.depth_record import parse_min_opacity

STEPS = ("depth", "semantic", "filter1", "spatial", "filter2", "object_filter", "outliers")
METHODS = ("ours", "gaga")

# Named parameter sets (``--preset``). "default" is the dataclass's defaults (the best we have
# measured, bench/results/robustness.json); "paper" is the paper's method exactly: Luiten's
# depth, no cleaning, 3A only above 10 classes, 3B on all points without the cluster drop, no
# in-view separation.
PRESETS: dict[str, dict[str, Any]] = {
    "default": {},
    "paper": {"depth_min_opacity": 0.0, "clean": "off", "object_filter": "paper", "separate_in_view": False,
              "spatial_linkage": "single", "absorb_share": 0.0, "core_jump": 0.0, "core_erode": 0.0,
              "nested_ratio": 0.0, "support_share": 0.0, "absorb_same_label": 0.0, "fold_cell": 0.0,
              "depth_window_rad": 0.0, "min_mask_share": 0.0,
              "withhold_bridged": False,
              "outlier_min_cluster_fraction": 0.0, "outlier_max_points": 0, "box_extent": "centre"},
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
    """2A neighbourhood window (odd, pixels); with ``depth_window_rad`` the least it is."""
    depth_window_rad: float = 0.035
    """2A (ours; 0 = off, the paper's fixed ``depth_window``): the window spans at least this much
    of the view (radians; 7 px at 384 px and 90°), so it covers the same neighbourhood of the
    surface at any image size: a 7 px window of a 768 px view reads half as far, the inlier
    bands grow thin and views of one object select different Gaussians (office medium s0 at 768
    px, 0.017 m spacing: F1 0.860 at 7 px, 0.903 at 13 px). ``depth_window_for`` resolves it per
    view; codebook.json records it in ``choices.depth_window``."""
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
    withhold_bridged: bool = True
    """2B (ours; off = the paper's): a mask that would join two objects of its label that a view
    detected side by side joins the better one without the other's Gaussians (a desk's mask
    bleeding onto the next desk would carry that desk into it; two pieces of one thing, never
    apart in a view, keep what bridges them for 2D). Office of 2400 views F1 0.807 -> 0.829, its
    seed 1 0.780 -> 0.818, full corridor 0.914 -> 0.918; office medium s0 / s2 0.911 / 0.935 ->
    0.901 / 0.929, corridor medium 1.000 either way."""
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
    min_mask_share: float = 0.1
    """3A (ours; 0 = off, the paper's): objects holding fewer masks than this share of a typical
    object's (``median_masks``, mask-weighted; rounded down) are dropped: on a long capture, where
    a real object gathers a hundred masks, an object of five is a fragment or a stray (office of
    2400 views F1 0.788 -> 0.807, seed 1 0.773 -> 0.780; full corridor 0.891 -> 0.914; medium and
    small scans, whose typical object has 20-60 masks, unchanged). codebook.json's
    ``choices.object_filter`` records the least count it resolved to (``min_masks``)."""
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
    box_extent: Literal["centre", "footprint"] = "footprint"
    """"depth" boxes: "centre" spans the visible centres; "footprint" also each visible
    Gaussian's own reach, the radius within which it alone is over half opaque (a trained splat
    covers a small object with a few large Gaussians, whose centres span a fraction of it)."""
    box_reach_alpha: float = 0.25
    """"footprint": a Gaussian reaches as far as it alone is at least this opaque. A surface is
    covered by overlapping Gaussians, two or three at a pixel, so their union is half opaque
    about where each alone is a quarter opaque (1 - 0.75^2 = 0.44, 1 - 0.75^3 = 0.58)."""

    def __post_init__(self) -> None:
        for f in dataclasses.fields(self):  # strings from a command line or a job's JSON
            v, default = getattr(self, f.name), cast(Any, f.default)  # every field has a default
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
        if not 0.0 < self.box_reach_alpha < 1.0:
            raise InputError(f"box_reach_alpha = {self.box_reach_alpha}: must lie in (0, 1)")
        if self.box_extent not in ("centre", "footprint"):
            raise InputError(f"box_extent = {self.box_extent!r}: choose 'centre' or 'footprint'")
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

    def depth_window_for(self, focal_px: float) -> int:
        """2A's window (odd, pixels) in a view of this focal length (pixels)."""
        if self.depth_window_rad <= 0:
            return self.depth_window
        return max(self.depth_window, 2 * int(round((self.depth_window_rad * focal_px - 1) / 2)) + 1)

    def depth_window_choice(self, focals_px: Iterable[float]) -> dict[str, Any]:
        """What the 2A window resolved to over views of these focal lengths (codebook.json's
        ``choices.depth_window``)."""
        return {"rad": self.depth_window_rad, "min_px": self.depth_window,
                "px": sorted({self.depth_window_for(f) for f in focals_px})}

    def object_filter_rule(self, n_classes: int, masks_per_object: float | None = None) -> str:
        """The 3A filter these parameters apply to a scan of ``n_classes`` classes whose objects
        have a median of ``masks_per_object`` masks: "tau_object", "single_mask" or "none"
        (GAGA and ``--without object_filter``: none)."""
        if self.method == "gaga" or "object_filter" in self.without:
            return "none"
        return object_filter_rule(self.object_filter, n_classes, self.object_filter_classes, masks_per_object,
                                  self.object_filter_min_masks)

    def to_dict(self) -> dict[str, Any]:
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
        body = cast(ast.ClassDef, tree.body[0]).body
        docs = {}
        for node, nxt in zip(body, body[1:], strict=False):
            if isinstance(node, ast.AnnAssign) and isinstance(node.target, ast.Name) and isinstance(nxt, ast.Expr) \
                    and isinstance(nxt.value, ast.Constant):
                docs[node.target.id] = " ".join(str(nxt.value.value).split())
        return docs

    @classmethod
    def from_preset(cls, preset: str = "default", **fields: Any) -> CodebookParams:
        """The ``preset``'s parameters (PRESETS) with ``fields`` on top (e.g. method, without)."""
        if preset not in PRESETS:
            raise InputError(f"codebook preset {preset!r} is unknown; choose one of {list(PRESETS)}")
        return cls(**{**PRESETS[preset], **fields, "preset": preset})

    @classmethod
    def from_overrides(cls, base: CodebookParams | None = None, **overrides: str) -> CodebookParams:
        """Parameters with ``--set key=value`` strings converted to the fields' types."""
        base = base or cls()
        fields = {f.name: f for f in dataclasses.fields(cls)}
        values: dict[str, Any] = {}  # strings, converted by __post_init__
        for key, raw in overrides.items():
            if key not in fields or key in ("method", "without", "preset"):
                raise InputError(f"--set {key}=...: unknown codebook parameter; known: "
                                 f"{sorted(k for k in fields if k not in ('method', 'without', 'preset'))}")
            values[key] = raw
        return dataclasses.replace(base, **values)

