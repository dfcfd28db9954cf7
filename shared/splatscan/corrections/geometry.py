"""Where a region drawn in a view lands in the splat: the Gaussians visible in it (an added
asset, a split-off piece) and the views that see a new asset.

Visible means what the view shows there: the Gaussians the codebook's step 2A takes for a mask
(``codebook.inliers.depth_adaptive_inliers``: a centre projecting into the region near the
median depth of its pixel, within the depth's local variation or MIN_BAND, whichever is more),
the median depth being the scan's ``depth/<view>.npy`` when it has it, else the rasteriser's
median depth of the Gaussians that make a surface (``render.rasterize``: front-most,
transmittance-weighted, of those at least MIN_OPACITY opaque, so that haze and faint floaters
in front of an object do not pull its surface towards the camera; rendered once per view and
kept). A split also gives the asset's
Gaussians the view does not show (behind the drawn object, out of frame) to the piece when the
nearest shown one in 3D is the piece's and close by, so the door behind a sign stays with the door."""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

import numpy as np
import numpy.typing as npt

from splatscan.errors import InputError
from splatscan.scene.cameras import Camera
from splatscan.scene.gaussians import GaussianScene
from splatscan.scene.scandir import ScanDir

F64 = npt.NDArray[np.float64]
Box2 = tuple[float, float, float, float]
Region = npt.NDArray[np.bool_]
MIN_OPACITY = 0.3  # Gaussians more transparent than this do not make a surface
MIN_SURFACE_SHARE = 0.5  # fewer of the Gaussians opaque: the scene's surfaces are translucent, all make them
MIN_BAND = 0.03  # the depth tolerance of a sighting and of what a view shows, scene units
ATTACH_SPACINGS = 4.0  # a hidden Gaussian this many neighbour spacings from a split's piece goes with it
FOOTPRINT_PX = 1  # an asset's footprint in a view: its centres' pixels, dilated this much


@dataclass(frozen=True)
class Splat:
    """The scene's Gaussians (centres, which are opaque enough to make a surface, the scene to
    render: those that make a surface) and the median depth of the views rendered so far."""

    means: F64
    opaque: npt.NDArray[np.bool_]
    scene: GaussianScene | None = None
    depths: dict[str, F64] = field(default_factory=dict, compare=False, repr=False)

    @classmethod
    def of(cls, scan: ScanDir) -> Splat:
        g = scan.gaussians()
        alpha = 1.0 / (1.0 + np.exp(-np.asarray(g.opacity_logits, np.float64)))
        opaque = alpha >= MIN_OPACITY
        surfaces = g.subset(opaque) if opaque.mean() >= MIN_SURFACE_SHARE else g
        return cls(np.asarray(g.means, np.float64), opaque, surfaces)


def camera(scan: ScanDir, view: str) -> Camera:
    cams = scan.cameras
    if view not in cams:
        raise InputError(f"view: '{view}' is not a view of scan {scan.name} (see its sparse/0)")
    return cams[view]


def render_depths(scan: ScanDir, splat: Splat, views: list[str]) -> None:
    """Render the median depth of the ``views`` without depth/ not rendered yet, in one batch."""
    from splatscan.render import rasterize_batch

    todo = [v for v in dict.fromkeys(views) if v not in splat.depths and not scan.depth_path(v).is_file()]
    if not todo:
        return
    if splat.scene is None:
        raise InputError(f"{scan.root}: depth/ is missing for view '{todo[0]}' and no splat was given to render it")
    cams = [scan.cameras[v] for v in todo]
    for v, out in zip(todo, rasterize_batch(splat.scene, cams, ("median_depth",), backend="cpu"), strict=True):
        d = np.asarray(out["median_depth"], np.float64)
        splat.depths[v] = np.where(np.isfinite(d), d, np.inf)


def surface(scan: ScanDir, cam: Camera, splat: Splat) -> F64:
    """[H, W] the view's median depth: the scan's depth/ when present, else rendered (inf: no surface)."""
    d = scan.read_depth(cam.name)
    if d is not None:
        out = np.asarray(d, np.float64)
        return np.where(np.isfinite(out), out, np.inf)
    render_depths(scan, splat, [cam.name])
    return splat.depths[cam.name]


def box_region(cam: Camera, box: Box2) -> Region:
    """The pixels of a box [x, y, w, h] in the view (an InputError when it lies outside)."""
    x, y, w, h = box
    x0, y0 = max(int(np.floor(x)), 0), max(int(np.floor(y)), 0)
    x1, y1 = min(int(np.ceil(x + w)), cam.width), min(int(np.ceil(y + h)), cam.height)
    if x1 <= x0 or y1 <= y0:
        raise InputError(f"box: {list(box)} lies outside view {cam.name} ({cam.width}x{cam.height} pixels)")
    out = np.zeros((cam.height, cam.width), bool)
    out[y0:y1, x0:x1] = True
    return out


def check_region(cam: Camera, region: Region) -> None:
    if region.shape != (cam.height, cam.width):
        raise InputError(f"mask: size {list(region.shape)} is not view {cam.name}'s [{cam.height}, {cam.width}]")
    if not region.any():
        raise InputError(f"mask: has no pixel in view {cam.name}")


def visible_in(
    scan: ScanDir, splat: Splat, cam: Camera, region: Region, rows: npt.NDArray[np.int64] | None = None
) -> npt.NDArray[np.int64]:
    """The Gaussians (of ``rows``, or all) the view shows in ``region``: step 2A's inliers of it
    as a mask (its core: without the spill behind depth edges and the boundary band,
    ``codebook.mask_core``), with the codebook's default settings, on the view's median depth."""
    from splatscan.codebook.inliers import depth_adaptive_inliers
    from splatscan.codebook.mask_core import mask_core
    from splatscan.codebook.params import CodebookParams
    from splatscan.codebook.projection import project_centres

    p = CodebookParams()
    depth = surface(scan, cam, splat).astype(np.float32)
    pts = splat.means if rows is None else splat.means[rows]
    proj = project_centres(pts, cam)
    _, core = mask_core(region, np.where(np.isfinite(depth), depth, np.nan), jump=p.core_jump, erode=p.core_erode)
    # a flat face's Gaussians scatter about its surface by more than its depth varies
    floor = max(p.depth_floor, MIN_BAND)
    ids, _ = depth_adaptive_inliers(proj, core, depth, window=p.depth_window_for(cam.fx), cap=p.depth_cap,
                                    floor=floor)
    local = np.asarray(ids, np.int64)
    return local if rows is None else np.asarray(rows, np.int64)[local]


def footprint(cam: Camera, points: F64) -> Region:
    """The pixels the points' centres project to in the view, dilated by FOOTPRINT_PX."""
    from scipy.ndimage import binary_dilation

    uv, z = cam.project(points)
    with np.errstate(invalid="ignore"):
        on = (z > 0) & (uv[:, 0] >= 0) & (uv[:, 0] < cam.width) & (uv[:, 1] >= 0) & (uv[:, 1] < cam.height)
    out = np.zeros((cam.height, cam.width), bool)
    px = uv[on].astype(np.int64)
    out[px[:, 1], px[:, 0]] = True
    return np.asarray(binary_dilation(out, iterations=FOOTPRINT_PX), bool) if on.any() else out


def under_box(cam: Camera, points: F64, box: Box2) -> tuple[npt.NDArray[np.bool_], F64, F64]:
    """(which points project inside ``box`` in front of the camera, their pixels [N, 2], z [N])."""
    uv, z = cam.project(points)
    x, y, w, h = box
    with np.errstate(invalid="ignore"):
        inside = (z > 0) & (uv[:, 0] >= x) & (uv[:, 0] < x + w) & (uv[:, 1] >= y) & (uv[:, 1] < y + h)
    return inside, uv, z


def region_of(cam: Camera, box: Box2 | None, region: Region | None) -> Region:
    if region is None:
        assert box is not None
        return box_region(cam, box)
    check_region(cam, region)
    return region


def add_rows(
    scan: ScanDir, splat: Splat, view: str, box: Box2 | None, region: Region | None = None
) -> tuple[npt.NDArray[np.int64], dict[str, Any]]:
    """The Gaussians an added asset is made of: those the view shows in the drawn box (or mask
    ``region``); and how they were found."""
    cam = camera(scan, view)
    drawn = region_of(cam, box, region)
    rows = visible_in(scan, splat, cam, drawn)
    if not len(rows):
        where = list(box) if region is None and box is not None else "the mask"
        raise InputError(f"box: view {view} shows no Gaussian of the splat in {where}; draw it over the object")
    return rows, {"visible": int(len(rows)), "depth_source": _source(scan, view)}


def attached_to_piece(
    points: F64, seeded: npt.NDArray[np.bool_], piece: npt.NDArray[np.bool_]
) -> npt.NDArray[np.bool_]:
    """For every point, whether it goes with the piece: its nearest seeded point (in 3D) is the
    piece's and lies within ATTACH_SPACINGS of the points' median neighbour spacing (the hidden
    rim and back of the outlined object, not a door's Gaussians behind a sign or a window's
    pane: those stay with the asset)."""
    from scipy.spatial import cKDTree

    spacing = float(np.median(cKDTree(points).query(points, k=2)[0][:, 1])) if len(points) > 1 else 0.0
    seeds = np.flatnonzero(seeded)
    dist, idx = cKDTree(points[seeds]).query(points, k=1)
    return np.asarray(piece[seeds[np.asarray(idx, np.int64)]] & (dist <= ATTACH_SPACINGS * spacing), bool)


def split_rows(
    scan: ScanDir,
    splat: Splat,
    rows: npt.NDArray[np.int64],
    view: str,
    box: Box2 | None,
    region: Region | None = None,
) -> tuple[npt.NDArray[np.bool_], dict[str, Any]]:
    """Which of an asset's Gaussians ``rows`` the box (or the mask ``region``) in ``view`` takes:
    those the view shows in it, and those of the asset's Gaussians the view does not show whose
    nearest shown Gaussian in 3D is the piece's, close by (``attached_to_piece``); the others
    stay with the asset, all of them when the view shows none of it outside the drawn region."""
    cam = camera(scan, view)
    drawn = region_of(cam, box, region)
    rows = np.asarray(rows, np.int64)
    taken = np.isin(rows, visible_in(scan, splat, cam, drawn, rows))
    uv, z = cam.project(splat.means[rows])
    with np.errstate(invalid="ignore"):
        on = (z > 0) & (uv[:, 0] >= 0) & (uv[:, 0] < cam.width) & (uv[:, 1] >= 0) & (uv[:, 1] < cam.height)
    px = np.clip(np.nan_to_num(uv).astype(np.int64), 0, [cam.width - 1, cam.height - 1])
    in_drawn = on & drawn[px[:, 1], px[:, 0]]
    shown = np.isin(rows, visible_in(scan, splat, cam, footprint(cam, splat.means[rows]), rows))
    kept = shown & ~in_drawn & ~taken
    rest = ~taken & ~kept
    keep = taken.copy()
    if taken.any() and kept.any() and rest.any():
        keep[rest] = attached_to_piece(splat.means[rows], taken | kept, taken)[rest]
    how = {
        "visible": int(taken.sum()),
        "visible_kept": int(kept.sum()),
        "nearest": int((keep & rest).sum()),
        "depth_source": _source(scan, view),
    }
    return keep, how


def _source(scan: ScanDir, view: str) -> str:
    return "depth" if scan.depth_path(view).is_file() else "render"


def box_corners(lo: F64, hi: F64) -> F64:
    return np.array([[x, y, z] for x in (lo[0], hi[0]) for y in (lo[1], hi[1]) for z in (lo[2], hi[2])], np.float64)


def sightings(
    scan: ScanDir, splat: Splat, rows: npt.NDArray[np.int64], *, min_share: float = 0.1, min_points: int = 5
) -> list[dict[str, Any]]:
    """Every view that sees the asset: at least ``min_share`` of its Gaussians (and ``min_points``)
    project into the image in front of the surface; the box is the 3D box's corners projected
    (clipped to the image), or the visible centres' box when a corner is behind the camera."""
    pts = splat.means[rows]
    lo, hi = pts.min(axis=0), pts.max(axis=0)
    out = []
    projected = {}
    for view, cam in scan.cameras.items():
        uv, z = cam.project(pts)
        with np.errstate(invalid="ignore"):
            on = (z > 0) & (uv[:, 0] >= 0) & (uv[:, 0] < cam.width) & (uv[:, 1] >= 0) & (uv[:, 1] < cam.height)
        if on.sum() >= max(min_points, min_share * len(pts)):
            projected[view] = (cam, uv, z, on)
    render_depths(scan, splat, list(projected))
    for view, (cam, uv, z, on) in projected.items():
        depth = surface(scan, cam, splat)
        px = np.clip(uv[on].astype(np.int64), 0, [cam.width - 1, cam.height - 1])
        seen = z[on] <= depth[px[:, 1], px[:, 0]] * 1.05 + MIN_BAND
        if seen.sum() < max(min_points, min_share * len(pts)):
            continue
        cuv, cz = cam.project(box_corners(lo, hi))
        ref = cuv if (cz > 0).all() else uv[on][seen]
        x0, y0 = np.clip(ref.min(axis=0), 0, [cam.width, cam.height])
        x1, y1 = np.clip(ref.max(axis=0), 0, [cam.width, cam.height])
        if x1 > x0 and y1 > y0:
            out.append(
                {
                    "view": view,
                    "bbox": [round(float(v), 2) for v in (x0, y0, x1 - x0, y1 - y0)],
                    "visible": round(float(seen.mean()), 3),
                }
            )
    return out


def assign_views(cam_of: dict[str, Camera], sighting_boxes: list[tuple[str, Box2]], piece: F64, rest: F64) -> list[str]:
    """The views whose sighting (box) holds more of the piece's centres than of the rest's."""
    out = []
    for view, box in sighting_boxes:
        cam = cam_of.get(view)
        if cam is None:
            continue
        a = int(under_box(cam, piece, box)[0].sum())
        b = int(under_box(cam, rest, box)[0].sum())
        if a > b:
            out.append(view)
    return sorted(set(out))
