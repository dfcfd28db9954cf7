"""Where a box drawn in a view lands in the splat: the Gaussians under it near the front
surface (an added asset, a split-off piece) and the views that see a new asset.

The front surface is the scan's depth (``depth/<view>.npy``, view-space z) when it has it, else
a z-buffer of the splat's opaque Gaussian centres. The depth band is scaled to the box: the
lateral size the box covers at its median depth (an object is about as deep as it is wide)."""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np
import numpy.typing as npt

from splatscan.errors import InputError
from splatscan.scene.cameras import Camera
from splatscan.scene.scandir import ScanDir

F64 = npt.NDArray[np.float64]
Box2 = tuple[float, float, float, float]
CELL_PX = 2  # the splat z-buffer's cell, pixels
MIN_OPACITY = 0.3  # Gaussians more transparent than this do not make a surface
MIN_BAND = 0.03  # the depth band's least half-width, scene units


@dataclass(frozen=True)
class Splat:
    """The scene's Gaussian centres and which of them are opaque enough to make a surface."""

    means: F64
    opaque: npt.NDArray[np.bool_]

    @classmethod
    def of(cls, scan: ScanDir) -> Splat:
        g = scan.gaussians()
        alpha = 1.0 / (1.0 + np.exp(-np.asarray(g.opacity_logits, np.float64)))
        return cls(np.asarray(g.means, np.float64), alpha >= MIN_OPACITY)


def camera(scan: ScanDir, view: str) -> Camera:
    cams = scan.cameras
    if view not in cams:
        raise InputError(f"view: '{view}' is not a view of scan {scan.name} (see its sparse/0)")
    return cams[view]


def zbuffer(cam: Camera, splat: Splat) -> F64:
    """[H, W] the nearest opaque Gaussian centre's z per pixel (inf: none), from CELL_PX cells
    with their neighbours' minimum filling the gaps between centres."""
    from scipy.ndimage import minimum_filter

    uv, z = cam.project(splat.means[splat.opaque])
    hc, wc = -(-cam.height // CELL_PX), -(-cam.width // CELL_PX)
    ok = np.isfinite(uv).all(axis=1) & (z > 0)
    ok &= (uv[:, 0] >= 0) & (uv[:, 0] < cam.width) & (uv[:, 1] >= 0) & (uv[:, 1] < cam.height)
    ci = (uv[ok, 1] // CELL_PX).astype(np.int64) * wc + (uv[ok, 0] // CELL_PX).astype(np.int64)
    cells = np.full(hc * wc, np.inf)
    np.minimum.at(cells, ci, z[ok])
    grid = minimum_filter(cells.reshape(hc, wc), size=3, mode="nearest")
    full = np.repeat(np.repeat(grid, CELL_PX, axis=0), CELL_PX, axis=1)[: cam.height, : cam.width]
    return np.asarray(full, np.float64)


def surface(scan: ScanDir, cam: Camera, splat: Splat) -> F64:
    """[H, W] front-surface depth: the scan's depth/ when present (NaN → inf), else the z-buffer."""
    d = scan.read_depth(cam.name)
    if d is None:
        return zbuffer(cam, splat)
    out = np.asarray(d, np.float64)
    return np.where(np.isfinite(out), out, np.inf)


def under_box(cam: Camera, points: F64, box: Box2) -> tuple[npt.NDArray[np.bool_], F64, F64]:
    """(which points project inside ``box`` in front of the camera, their pixels [N, 2], z [N])."""
    uv, z = cam.project(points)
    x, y, w, h = box
    with np.errstate(invalid="ignore"):
        inside = (z > 0) & (uv[:, 0] >= x) & (uv[:, 0] < x + w) & (uv[:, 1] >= y) & (uv[:, 1] < y + h)
    return inside, uv, z


def box_band(cam: Camera, depth: F64, box: Box2, *, side: str = "shorter") -> tuple[float, float]:
    """(median front-surface depth inside ``box``, the band's half-width: half the box's
    ``side``, shorter or longer, at that depth) or an InputError when the box covers no surface."""
    x, y, w, h = box
    x0, y0 = max(int(np.floor(x)), 0), max(int(np.floor(y)), 0)
    x1, y1 = min(int(np.ceil(x + w)), cam.width), min(int(np.ceil(y + h)), cam.height)
    if x1 <= x0 or y1 <= y0:
        raise InputError(f"box: {list(box)} lies outside view {cam.name} ({cam.width}x{cam.height} pixels)")
    patch = depth[y0:y1, x0:x1]
    finite = patch[np.isfinite(patch)]
    if not finite.size:
        raise InputError(f"box: {list(box)} in view {cam.name} covers no surface of the splat")
    d = float(np.median(finite))
    sides = (w / cam.fx, h / cam.fy)
    lateral = (min(sides) if side == "shorter" else max(sides)) * d
    return d, max(0.5 * lateral, MIN_BAND)


def add_rows(scan: ScanDir, splat: Splat, view: str, box: Box2) -> tuple[npt.NDArray[np.int64], dict[str, Any]]:
    """The Gaussians an added asset is made of: those under ``box`` in ``view`` within the depth
    band around the median depth of the box's front surface; and how they were found."""
    cam = camera(scan, view)
    depth = surface(scan, cam, splat)
    d, band = box_band(cam, depth, box)
    inside, _, z = under_box(cam, splat.means, box)
    keep = inside & (np.abs(z - d) <= band)
    rows = np.flatnonzero(keep).astype(np.int64)
    if not len(rows):
        raise InputError(f"box: no Gaussian of the splat lies under {list(box)} in view {view} near depth {d:.2f}")
    return rows, {"depth": round(d, 4), "band": round(band, 4), "depth_source": _source(scan, view)}


def region_band(cam: Camera, depth: F64, region: npt.NDArray[np.bool_]) -> tuple[float, float]:
    """(median front-surface depth over a mask's pixels, the band: its box's longer side there)."""
    if region.shape != (cam.height, cam.width):
        raise InputError(f"mask: size {list(region.shape)} is not view {cam.name}'s [{cam.height}, {cam.width}]")
    finite = depth[region & np.isfinite(depth)]
    if not finite.size:
        raise InputError(f"mask: covers no surface of the splat in view {cam.name}")
    d = float(np.median(finite))
    ys, xs = np.nonzero(region)
    lateral = max((xs.max() + 1 - xs.min()) / cam.fx, (ys.max() + 1 - ys.min()) / cam.fy) * d
    return d, max(0.5 * lateral, MIN_BAND)


def split_rows(
    scan: ScanDir,
    splat: Splat,
    rows: npt.NDArray[np.int64],
    view: str,
    box: Box2 | None,
    region: npt.NDArray[np.bool_] | None = None,
) -> tuple[npt.NDArray[np.bool_], dict[str, Any]]:
    """Which of an asset's Gaussians ``rows`` the box (or the mask ``region``) in ``view`` takes:
    those projecting inside it within the band (the box's longer side, twice: the whole piece
    rather than its front) of its surface."""
    cam = camera(scan, view)
    depth = surface(scan, cam, splat)
    if region is None:
        assert box is not None
        d, band = box_band(cam, depth, box, side="longer")
        inside, _, z = under_box(cam, splat.means[rows], box)
    else:
        d, band = region_band(cam, depth, region)
        inside, uv, z = under_box(cam, splat.means[rows], (0.0, 0.0, float(cam.width), float(cam.height)))
        px = np.clip(np.nan_to_num(uv).astype(np.int64), 0, [cam.width - 1, cam.height - 1])
        inside &= region[px[:, 1], px[:, 0]]
    keep = inside & (np.abs(z - d) <= 2.0 * band)
    return keep, {"depth": round(d, 4), "band": round(2.0 * band, 4), "depth_source": _source(scan, view)}


def _source(scan: ScanDir, view: str) -> str:
    return "depth" if scan.depth_path(view).is_file() else "splat"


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
    for view, cam in scan.cameras.items():
        uv, z = cam.project(pts)
        with np.errstate(invalid="ignore"):
            on = (z > 0) & (uv[:, 0] >= 0) & (uv[:, 0] < cam.width) & (uv[:, 1] >= 0) & (uv[:, 1] < cam.height)
        if on.sum() < max(min_points, min_share * len(pts)):
            continue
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
