"""3D codebook objects -> 2D boxes in a view (the detections the paper scores, §4.2).

Occlusion is handled in one of two ways:
- with a rendered ``median_index`` map ([H, W] int, the Gaussian at the median-depth crossing,
  -1 where none): a pixel shows object o when its median Gaussian belongs to o; o's box
  encloses those pixels (the rendered, visible extent);
- without it, from median depth alone: a Gaussian is visible when its centre lies in front of,
  or within ``visibility_tol`` behind, the median depth at its pixel; o's box encloses the
  pixels of its visible centres.
Boxes are COCO ``[x, y, w, h]`` in pixels, each pixel counting as a 1 x 1 square.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from splatscan import int_sets
from splatscan.scene import Camera


@dataclass(frozen=True)
class BoxParams:
    visibility_tol: float = 0.1  # metres behind the median depth still counted visible
    min_pixels: int = 1  # fewer visible pixels than this: no box


def _group_boxes(obj: np.ndarray, x: np.ndarray, y: np.ndarray, min_pixels: int,
                 reach: tuple[np.ndarray, np.ndarray] | None = None,
                 size: tuple[int, int] | None = None) -> dict[int, list[float]]:
    """Per object, the box of its pixels (x, y); ``reach`` ([M] x, [M] y): pixels each point
    also covers on either side (boxes then clipped to ``size`` = (width, height))."""
    if obj.size == 0:
        return {}
    order = np.argsort(obj, kind="stable")
    obj, x, y = obj[order], x[order], y[order]
    starts = np.flatnonzero(np.r_[True, obj[1:] != obj[:-1]])
    counts = np.diff(np.r_[starts, obj.size])
    rx, ry = (0, 0) if reach is None else (np.floor(r[order]).astype(np.int64) for r in reach)
    x0, x1 = np.minimum.reduceat(x - rx, starts), np.maximum.reduceat(x + rx, starts)
    y0, y1 = np.minimum.reduceat(y - ry, starts), np.maximum.reduceat(y + ry, starts)
    if size is not None:
        x0, x1 = np.maximum(x0, 0), np.minimum(x1, size[0] - 1)
        y0, y1 = np.maximum(y0, 0), np.minimum(y1, size[1] - 1)
    out = {}
    for k, s in enumerate(starts):
        if counts[k] >= min_pixels:
            out[int(obj[s])] = [float(x0[k]), float(y0[k]), float(x1[k] - x0[k] + 1), float(y1[k] - y0[k] + 1)]
    return out


def opaque_scale(opacities: np.ndarray, alpha: float = 0.5) -> np.ndarray:
    """[N]: how many standard deviations from its centre a Gaussian alone is at least ``alpha``
    opaque (o exp(-d^2 / 2) >= alpha -> d <= sqrt(2 ln(o / alpha)); 0 where o <= alpha)."""
    o = np.asarray(opacities, np.float64)
    return np.sqrt(2.0 * np.log(np.maximum(o / alpha, 1.0))).astype(np.float32)


@dataclass(frozen=True)
class Footprints:
    """What a box needs to span its Gaussians' own extent: the members' (ascending ids) 3D
    covariances [M, 6] (xx xy xz yy yz zz) and their reach ``opaque_scale`` [M]."""

    members: np.ndarray
    cov3d: np.ndarray
    k: np.ndarray


def projected_reach(camera: Camera, means: np.ndarray, cov3d: np.ndarray, k: np.ndarray
                    ) -> tuple[np.ndarray, np.ndarray]:
    """(x, y) pixels each Gaussian's half-opaque ellipse reaches from its centre in ``camera``:
    k times the standard deviations of its projected covariance J W Sigma W^T J^T (plus the
    renderer's 0.3 px^2 low-pass)."""
    R = np.asarray(camera.R, np.float64)
    pc = np.asarray(means, np.float64) @ R.T + np.asarray(camera.t, np.float64)
    z = np.maximum(pc[:, 2], 1e-6)
    c = np.asarray(cov3d, np.float64)
    sigma = np.stack([c[:, [0, 1, 2]], c[:, [1, 3, 4]], c[:, [2, 4, 5]]], axis=1)  # [M, 3, 3]
    sc = np.einsum("ij,njk,lk->nil", R, sigma, R)
    jx = np.stack([camera.fx / z, np.zeros_like(z), -camera.fx * pc[:, 0] / z ** 2], 1)
    jy = np.stack([np.zeros_like(z), camera.fy / z, -camera.fy * pc[:, 1] / z ** 2], 1)
    vx = np.einsum("ni,nij,nj->n", jx, sc, jx) + 0.3
    vy = np.einsum("ni,nij,nj->n", jy, sc, jy) + 0.3
    return k * np.sqrt(np.maximum(vx, 0)), k * np.sqrt(np.maximum(vy, 0))


def _membership(objects: Sequence[np.ndarray], n_gaussians: int) -> tuple[np.ndarray, np.ndarray]:
    """CSR Gaussian -> objects: (start [N+1], object ids sorted by Gaussian)."""
    sizes = np.array([len(o) for o in objects], np.int64)
    g = np.concatenate([np.asarray(o, np.int64) for o in objects]) if objects else np.zeros(0, np.int64)
    oid = np.repeat(np.arange(len(objects)), sizes)
    order = np.argsort(g, kind="stable")
    start = np.zeros(n_gaussians + 1, np.int64)
    np.cumsum(np.bincount(g, minlength=n_gaussians), out=start[1:])
    return start, oid[order]


def boxes_from_index(index_map: np.ndarray, objects: Sequence[np.ndarray], n_gaussians: int,
                     params: BoxParams = BoxParams()) -> dict[int, list[float]]:
    """Object position in ``objects`` -> box, from a median-index map [H, W]."""
    start, oid = _membership(objects, n_gaussians)
    flat = index_map.ravel()
    pix = np.flatnonzero((flat >= 0) & (flat < n_gaussians))
    g = flat[pix].astype(np.int64)
    cnt = start[g + 1] - start[g]
    has = cnt > 0
    pix, g, cnt = pix[has], g[has], cnt[has]
    rep_pix = np.repeat(pix, cnt)
    offs = np.arange(rep_pix.size) - np.repeat(np.cumsum(cnt) - cnt, cnt) + np.repeat(start[g], cnt)
    w = index_map.shape[1]
    return _group_boxes(oid[offs], rep_pix % w, rep_pix // w, params.min_pixels)


def object_members(objects: Sequence[np.ndarray]) -> np.ndarray:
    """The sorted Gaussians that belong to any of ``objects`` (all a box needs to project)."""
    return int_sets.unique(np.concatenate([np.asarray(o, np.int64) for o in objects])) if objects \
        else np.zeros(0, np.int64)


def boxes_from_depth(camera: Camera, depth: np.ndarray, objects: Sequence[np.ndarray], means: np.ndarray,
                     params: BoxParams = BoxParams(), members: np.ndarray | None = None,
                     footprints: Footprints | None = None) -> dict[int, list[float]]:
    """Object position in ``objects`` -> box, from projected centres and median depth [H, W]
    (read only at the pixels of the objects' centres: ``centre_tiles`` says which tiles);
    ``members``: ``object_members(objects)``, when the caller has it for many views;
    ``footprints``: each visible Gaussian's half-opaque ellipse is spanned, not only its centre."""
    sizes = np.array([len(o) for o in objects], np.int64)
    g = np.concatenate([np.asarray(o, np.int64) for o in objects]) if objects else np.zeros(0, np.int64)
    oid = np.repeat(np.arange(len(objects)), sizes)
    members = object_members(objects) if members is None else members
    gx, gy, gid, z = _project_members(camera, means, members)
    d = depth[gy, gx]
    vis = z <= np.where(np.isfinite(d) & (d > 0), d, np.inf) + params.visibility_tol
    n = means.shape[0]
    px = np.full(n, -1, np.int64)
    py = np.full(n, -1, np.int64)
    px[gid[vis]] = gx[vis]
    py[gid[vis]] = gy[vis]
    ok = px[g] >= 0
    if footprints is None:
        return _group_boxes(oid[ok], px[g[ok]], py[g[ok]], params.min_pixels)
    seen = gid[vis]
    at = np.searchsorted(footprints.members, seen)
    rx, ry = np.zeros(n, np.float32), np.zeros(n, np.float32)
    rx[seen], ry[seen] = projected_reach(camera, means[seen], footprints.cov3d[at], footprints.k[at])
    return _group_boxes(oid[ok], px[g[ok]], py[g[ok]], params.min_pixels, (rx[g[ok]], ry[g[ok]]),
                        (int(camera.width), int(camera.height)))


def _project_members(camera: Camera, means: np.ndarray, members: np.ndarray
                     ) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """(x, y, Gaussian id, z) of the ``members``' centres that land in the image; only they are
    projected (a box needs nothing else)."""
    from splatscan.codebook.projection import project_centres

    proj = project_centres(means[members], camera)
    flat = proj.flat
    return flat % proj.width, flat // proj.width, members[proj.gid], proj.z


def centre_tiles(camera: Camera, members: np.ndarray, means: np.ndarray, tile: int) -> np.ndarray:
    """bool [ceil(H/tile), ceil(W/tile)]: the tiles ``boxes_from_depth`` reads the depth in, for
    objects of ``members`` (``object_members``)."""
    nty, ntx = (camera.height + tile - 1) // tile, (camera.width + tile - 1) // tile
    out = np.zeros((nty, ntx), bool)
    if members.size:
        gx, gy, _, _ = _project_members(camera, means, members)
        out[gy // tile, gx // tile] = True
    return out
