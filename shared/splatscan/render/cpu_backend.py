"""The numba CPU backend: EWA projection, tile binning with a counting sort, and front-to-back
compositing with early termination, parallel over 16x16 tiles. float32 throughout.

Per view: project every Gaussian (parallel), sort the visible ones by view-space depth once,
then a counting sort by tile (stable, so every tile's list stays depth-ordered) gives the
per-tile lists through prefix sums. Each tile walks its list Gaussian by Gaussian, touching
only the pixels inside that Gaussian's 3-sigma square, and stops once all its pixels are done.
"""

from __future__ import annotations

import math

import numba as nb
import numpy as np

from splatscan.render._tiles import CA as _CA
from splatscan.render._tiles import CB as _CB
from splatscan.render._tiles import CC as _CC
from splatscan.render._tiles import CDET as _CDET
from splatscan.render._tiles import INVCA as _INVCA
from splatscan.render._tiles import LIM as _LIM
from splatscan.render._tiles import MX as _MX
from splatscan.render._tiles import MY as _MY
from splatscan.render._tiles import OP as _OP
from splatscan.render._tiles import REC as _REC
from splatscan.render._tiles import X0 as _X0
from splatscan.render._tiles import X1 as _X1
from splatscan.render._tiles import Y0 as _Y0
from splatscan.render._tiles import Y1 as _Y1
from splatscan.render._tiles import Z as _Z
from splatscan.render._tiles import pixel_alpha, row_pixels, tile_bounds, transmit, unpack
from splatscan.render.config import DEFAULT_CONFIG, RasterConfig
from splatscan.render.prepare import CULL_MIN_GAUSSIANS, PreparedScene
from splatscan.render.sh import sh_to_rgb
from splatscan.scene import Camera


@nb.njit(parallel=True, cache=True, nogil=True)
def project_gaussians(means, cov3d, rows, R, t, fx, fy, cx, cy, width, height, tan_fovx, tan_fovy,
             near, clamp, lowpass, extent, sat, tile):
    """The Gaussians ``rows`` (ascending) -> depth [M], mean2d [M, 2], conic [M, 3], bbox [M, 4]
    int32 (pixel x0 x1 y0 y1, inclusive; x0 > x1 where the Gaussian is not drawn), M = len(rows).
    ``sat`` [nty + 1, ntx + 1], when it is not [1, 1]: the summed-area table of the tiles to
    render; a Gaussian reaching none of them is not drawn."""
    use_tiles = sat.shape[0] > 1
    n = rows.shape[0]
    depth = np.empty(n, np.float32)
    mean2d = np.empty((n, 2), np.float32)
    conic = np.empty((n, 3), np.float32)
    bbox = np.empty((n, 4), np.int32)
    limx = np.float32(clamp * tan_fovx)
    limy = np.float32(clamp * tan_fovy)
    for g in nb.prange(n):
        bbox[g, 0] = 1
        bbox[g, 1] = 0
        bbox[g, 2] = 1
        bbox[g, 3] = 0
        row = rows[g]
        mx, my, mz = means[row, 0], means[row, 1], means[row, 2]
        vx = R[0, 0] * mx + R[0, 1] * my + R[0, 2] * mz + t[0]
        vy = R[1, 0] * mx + R[1, 1] * my + R[1, 2] * mz + t[1]
        vz = R[2, 0] * mx + R[2, 1] * my + R[2, 2] * mz + t[2]
        depth[g] = vz
        if vz <= near:
            continue
        inv_z = np.float32(1.0) / vz
        txc = min(limx, max(-limx, vx * inv_z)) * vz
        tyc = min(limy, max(-limy, vy * inv_z)) * vz
        # J (2x3) = [[fx/z, 0, -fx tx/z^2], [0, fy/z, -fy ty/z^2]];  T = J R  (2x3)
        j00 = fx * inv_z
        j02 = -fx * txc * inv_z * inv_z
        j11 = fy * inv_z
        j12 = -fy * tyc * inv_z * inv_z
        t00 = j00 * R[0, 0] + j02 * R[2, 0]
        t01 = j00 * R[0, 1] + j02 * R[2, 1]
        t02 = j00 * R[0, 2] + j02 * R[2, 2]
        t10 = j11 * R[1, 0] + j12 * R[2, 0]
        t11 = j11 * R[1, 1] + j12 * R[2, 1]
        t12 = j11 * R[1, 2] + j12 * R[2, 2]
        s00, s01, s02 = cov3d[row, 0], cov3d[row, 1], cov3d[row, 2]
        s11, s12, s22 = cov3d[row, 3], cov3d[row, 4], cov3d[row, 5]
        # rows of T Sigma
        u0 = t00 * s00 + t01 * s01 + t02 * s02
        u1 = t00 * s01 + t01 * s11 + t02 * s12
        u2 = t00 * s02 + t01 * s12 + t02 * s22
        w0 = t10 * s00 + t11 * s01 + t12 * s02
        w1 = t10 * s01 + t11 * s11 + t12 * s12
        w2 = t10 * s02 + t11 * s12 + t12 * s22
        a = u0 * t00 + u1 * t01 + u2 * t02 + lowpass
        b = u0 * t10 + u1 * t11 + u2 * t12
        c = w0 * t10 + w1 * t11 + w2 * t12 + lowpass
        det = a * c - b * b
        if not det > 0:
            continue
        inv_det = np.float32(1.0) / det
        mid = np.float32(0.5) * (a + c)
        lam = mid + math.sqrt(max(np.float32(0.1), mid * mid - det))
        r = math.ceil(extent * math.sqrt(lam))
        u = fx * vx * inv_z + cx
        v = fy * vy * inv_z + cy
        # pixel i is drawn iff |i + 0.5 - u| <= r
        x0 = math.ceil(max(-1.0, min(width + 1.0, u - r - 0.5)))
        x1 = math.floor(max(-1.0, min(width + 1.0, u + r - 0.5)))
        y0 = math.ceil(max(-1.0, min(height + 1.0, v - r - 0.5)))
        y1 = math.floor(max(-1.0, min(height + 1.0, v + r - 0.5)))
        x0 = max(x0, 0)
        x1 = min(x1, width - 1)
        y0 = max(y0, 0)
        y1 = min(y1, height - 1)
        if x0 > x1 or y0 > y1:
            continue
        if use_tiles:
            bx0, bx1, by0, by1 = x0 // tile, x1 // tile + 1, y0 // tile, y1 // tile + 1
            if sat[by1, bx1] - sat[by0, bx1] - sat[by1, bx0] + sat[by0, bx0] == 0:
                continue
        mean2d[g, 0] = u
        mean2d[g, 1] = v
        conic[g, 0] = c * inv_det
        conic[g, 1] = -b * inv_det
        conic[g, 2] = a * inv_det
        bbox[g, 0] = x0
        bbox[g, 1] = x1
        bbox[g, 2] = y0
        bbox[g, 3] = y1
    return depth, mean2d, conic, bbox




@nb.njit(parallel=True, cache=True, nogil=True)
def pack(order, mean2d, conic, opac, depth, bbox, alpha_min):
    """-> rec [M, 16] float32, one row per Gaussian of ``order`` (depth-sorted visible ids)."""
    m = order.shape[0]
    rec = np.zeros((m, _REC), np.float32)
    for k in nb.prange(m):
        g = order[k]
        ca = conic[g, 0]
        rec[k, _MX] = mean2d[g, 0]
        rec[k, _MY] = mean2d[g, 1]
        rec[k, _CA] = ca
        rec[k, _CB] = conic[g, 1]
        rec[k, _CC] = conic[g, 2]
        rec[k, _OP] = opac[g]
        rec[k, _Z] = depth[g]
        rec[k, _X0] = bbox[g, 0]
        rec[k, _X1] = bbox[g, 1]
        rec[k, _Y0] = bbox[g, 2]
        rec[k, _Y1] = bbox[g, 3]
        # alpha >= alpha_min needs power >= lim
        rec[k, _LIM] = math.log(alpha_min / opac[g]) if opac[g] > 0 else np.float32(-1e30)
        rec[k, _INVCA] = np.float32(1.0) / ca
        rec[k, _CDET] = ca * conic[g, 2] - conic[g, 1] * conic[g, 1]
    return rec


@nb.njit(parallel=True, cache=True, nogil=True)
def bin_tiles(rec, tile, ntx, nty, n_chunks, wanted):
    """Counting sort of (Gaussian, tile) pairs by tile, in parallel over ``n_chunks`` slices of
    the depth-sorted records; chunk-major offsets keep each tile's list depth-sorted. Only the
    tiles with ``wanted`` [ntiles] set get a list (a partial render leaves the others empty).
    -> offsets [ntiles + 1] int64, ids [M] int32 (rows of ``rec``)."""
    m = rec.shape[0]
    nt = ntx * nty
    counts = np.zeros((n_chunks, nt), np.int64)
    step = (m + n_chunks - 1) // n_chunks
    for c in nb.prange(n_chunks):
        for k in range(c * step, min(m, (c + 1) * step)):
            for ty in range(int(rec[k, _Y0]) // tile, int(rec[k, _Y1]) // tile + 1):
                for tx in range(int(rec[k, _X0]) // tile, int(rec[k, _X1]) // tile + 1):
                    if wanted[ty * ntx + tx]:
                        counts[c, ty * ntx + tx] += 1
    offsets = np.zeros(nt + 1, np.int64)
    cursor = np.empty((n_chunks, nt), np.int64)
    run = 0
    for t in range(nt):
        offsets[t] = run
        for c in range(n_chunks):
            cursor[c, t] = run
            run += counts[c, t]
    offsets[nt] = run
    ids = np.empty(run, np.int32)
    for c in nb.prange(n_chunks):
        for k in range(c * step, min(m, (c + 1) * step)):
            for ty in range(int(rec[k, _Y0]) // tile, int(rec[k, _Y1]) // tile + 1):
                for tx in range(int(rec[k, _X0]) // tile, int(rec[k, _X1]) // tile + 1):
                    ti = ty * ntx + tx
                    if wanted[ti]:
                        ids[cursor[c, ti]] = k
                        cursor[c, ti] += 1
    return offsets, ids


@nb.njit(parallel=True, cache=True, fastmath=True, nogil=True)
def composite(offsets, ids, tile_order, rec, colors, want_rgb,
               width, height, tile, ntx, alpha_min, alpha_max, t_min, t_med,
               out_t, out_rgb, out_wz, out_md, out_mi, want_last, out_last, stop_at_median):
    """Writes T [H, W], accumulated colour [H, W, 3] (if want_rgb; ``colors`` [M, 3] by record
    row), sum w z [H, W], median depth [H, W], the record row of the median Gaussian [H, W]
    and (if want_last, for the backward pass of ``numba_autograd``) the list position + 1 of
    each pixel's last composited Gaussian [H, W] int64, for every tile in ``tile_order``.
    ``stop_at_median``: a pixel stops once its transmittance is below ``t_med`` (its median
    is then settled: T only falls), so the median outputs are exactly those of the full
    compositing while T, colour and sum w z are left partial."""
    npix_max = tile * tile
    for k in nb.prange(tile_order.shape[0]):
        ti = tile_order[k]
        tx0, ty0, tx1, ty1, tw = tile_bounds(ti, ntx, tile, width, height)
        npix = tw * (ty1 - ty0 + 1)
        T = np.ones(npix_max, np.float32)
        done = np.zeros(npix_max, np.bool_)
        rgb = np.zeros((npix_max, 3), np.float32)
        wz = np.zeros(npix_max, np.float32)
        md = np.full(npix_max, np.nan, np.float32)
        mi = np.full(npix_max, -1, np.int32)
        last = np.zeros(npix_max, np.int64)
        ndone = 0
        for s in range(offsets[ti], offsets[ti + 1]):
            r = ids[s]
            x0, x1, y0, y1, mx, my, ca, cb, cc, o, lim, inv_ca, cdet = unpack(rec, r, tx0, ty0, tx1, ty1)
            z = rec[r, _Z]
            for py in range(y0, y1 + 1):
                dy, px0, px1, row = row_pixels(py, mx, my, ca, cb, cdet, lim, inv_ca, x0, x1, tx0, ty0, tw)
                for px in range(px0, px1):
                    p = row + px
                    if done[p]:
                        continue
                    alpha, _, _ = pixel_alpha(mx, ca, cb, cc, o, lim, px, dy, alpha_min, alpha_max)
                    if alpha < 0:
                        continue
                    tp = T[p]
                    w, test_t = transmit(tp, alpha, t_min)
                    if test_t < 0:
                        done[p] = True
                        ndone += 1
                        continue
                    if want_rgb:
                        rgb[p, 0] += w * colors[r, 0]
                        rgb[p, 1] += w * colors[r, 1]
                        rgb[p, 2] += w * colors[r, 2]
                    wz[p] += w * z
                    if tp > t_med and test_t < t_med:
                        md[p] = z
                        mi[p] = r
                    T[p] = test_t
                    if want_last:
                        last[p] = s + 1
                    if stop_at_median and test_t < t_med:
                        done[p] = True
                        ndone += 1
            if ndone == npix:
                break
        for py in range(ty0, ty1 + 1):
            for px in range(tx0, tx1 + 1):
                p = (py - ty0) * tw + px - tx0
                out_t[py, px] = T[p]
                out_wz[py, px] = wz[p]
                out_md[py, px] = md[p]
                out_mi[py, px] = mi[p]
                if want_rgb:
                    out_rgb[py, px, 0] = rgb[p, 0]
                    out_rgb[py, px, 1] = rgb[p, 1]
                    out_rgb[py, px, 2] = rgb[p, 2]
                if want_last:
                    out_last[py, px] = last[p]


def camera_arrays(camera: Camera):
    R = np.ascontiguousarray(camera.R, np.float32)
    t = np.ascontiguousarray(camera.t, np.float32).reshape(3)
    tan_fovx = camera.width / (2.0 * camera.fx)
    tan_fovy = camera.height / (2.0 * camera.fy)
    return R, t, tan_fovx, tan_fovy


def tile_table(tiles: np.ndarray) -> np.ndarray:
    """The summed-area table [nty + 1, ntx + 1] of a tile mask [nty, ntx]."""
    sat = np.zeros((tiles.shape[0] + 1, tiles.shape[1] + 1), np.int32)
    sat[1:, 1:] = np.cumsum(np.cumsum(tiles, axis=0), axis=1)
    return sat


def rasterize_cpu(prep: PreparedScene, camera: Camera, outputs, background=None,
                  config: RasterConfig = DEFAULT_CONFIG, tiles: np.ndarray | None = None) -> dict[str, np.ndarray]:
    """One view through the numba kernels. See ``splatscan.render.rasterize`` for the outputs.
    ``tiles`` (bool [ceil(H/16), ceil(W/16)]): render only those tiles; the rest of the view
    is left empty (alpha 0, depths NaN, index -1). A rendered tile is bit-identical to the
    same tile of a full render: only the Gaussians that reach no rendered tile are dropped,
    before the stable depth sort, so every tile's list is the same."""
    W, H, ts = int(camera.width), int(camera.height), int(config.tile_size)
    R, t, tan_fovx, tan_fovy = camera_arrays(camera)
    f32 = np.float32
    ntx, nty = (W + ts - 1) // ts, (H + ts - 1) // ts
    sat = np.zeros((1, 1), np.int32)
    if tiles is not None:
        tiles = np.asarray(tiles, bool)
        if tiles.shape != (nty, ntx):
            raise ValueError(f"tiles must be [{nty}, {ntx}] for a {W}x{H} view, got {list(tiles.shape)}")
        sat = tile_table(tiles)
    if len(prep) >= CULL_MIN_GAUSSIANS:  # whole cells out of the (widened) frustum are not projected
        rect = None
        if tiles is not None and tiles.any():  # only the rendered tiles' rectangle needs its Gaussians
            ty, tx = np.flatnonzero(tiles.any(axis=1)), np.flatnonzero(tiles.any(axis=0))
            rect = (int(tx[0]) * ts, min(W, (int(tx[-1]) + 1) * ts) - 1,
                    int(ty[0]) * ts, min(H, (int(ty[-1]) + 1) * ts) - 1)
        rows = prep.cells.rows_in_view(camera.R, camera.t, camera.fx, camera.fy, camera.cx, camera.cy, W, H,
                                       config.near, config.jacobian_clamp, rect)
    else:
        rows = np.arange(len(prep))
    depth, mean2d, conic, bbox = project_gaussians(
        prep.means, prep.cov3d, rows, R, t, f32(camera.fx), f32(camera.fy), f32(camera.cx), f32(camera.cy),
        W, H, f32(tan_fovx), f32(tan_fovy), f32(config.near), f32(config.jacobian_clamp),
        f32(config.lowpass), f32(config.sigma_extent), sat, ts)
    visible = np.flatnonzero(bbox[:, 0] <= bbox[:, 1]).astype(np.int32)
    # rows ascend, so the stable depth sort orders ties as a full projection would
    local = visible[np.argsort(depth[visible], kind="stable")]
    order = rows[local]
    rec = pack(local, mean2d, conic, prep.opacities[rows], depth, bbox, f32(config.alpha_min))
    n_chunks = max(1, min(4 * nb.get_num_threads(), len(order) // 4096 + 1))
    wanted = np.ones(ntx * nty, np.bool_) if tiles is None else tiles.ravel()
    offsets, ids = bin_tiles(rec, ts, ntx, nty, n_chunks, wanted)
    want_rgb = "rgb" in outputs
    # most pixels of a surface cross T = 0.5 within a few Gaussians but T = 1e-4 only after
    # many more: a median-only render stops each pixel there (the depth pass of 2A)
    median_only = set(outputs) <= {"median_depth", "median_index"}
    if want_rgb and len(order):
        colors = sh_to_rgb(prep.sh[order], prep.means[order], camera.center.astype(np.float32)).astype(np.float32)
    else:
        colors = np.zeros((1, 3), np.float32)
    # longest lists first: the parallel loop hands out work in order, so stragglers come last
    tile_order = np.argsort(-np.diff(offsets), kind="stable").astype(np.int32)
    if tiles is None:
        out_t = np.empty((H, W), np.float32)
        out_rgb = np.empty((H, W, 3) if want_rgb else (1, 1, 3), np.float32)
        out_wz = np.empty((H, W), np.float32)
        out_md = np.empty((H, W), np.float32)
        out_mi = np.empty((H, W), np.int32)
    else:  # the tiles left out stay empty
        tile_order = tile_order[tiles.ravel()[tile_order]]
        out_t = np.ones((H, W), np.float32)
        out_rgb = np.zeros((H, W, 3) if want_rgb else (1, 1, 3), np.float32)
        out_wz = np.zeros((H, W), np.float32)
        out_md = np.full((H, W), np.nan, np.float32)
        out_mi = np.full((H, W), -1, np.int32)
    with nb.parallel_chunksize(1):
        composite(offsets, ids, tile_order, rec, colors, want_rgb, W, H, ts, ntx,
                   f32(config.alpha_min), f32(config.alpha_max), f32(config.transmittance_min),
                   f32(config.median_transmittance),
                   out_t, out_rgb, out_wz, out_md, out_mi, False, np.empty((1, 1), np.int64), median_only)
    if "median_index" in outputs and len(order):  # record rows -> the Gaussians' rows in the scene
        out_mi = np.where(out_mi >= 0, order[np.maximum(out_mi, 0)], -1).astype(np.int32)
    return finish_outputs(outputs, out_t, out_rgb, out_wz, out_md, out_mi, background)


def finish_outputs(outputs, T, rgb, wz, md, mi, background) -> dict[str, np.ndarray]:
    out: dict[str, np.ndarray] = {}
    alpha = (1.0 - T).astype(np.float32)
    for name in outputs:
        if name == "alpha":
            out[name] = alpha
        elif name == "rgb":
            bg = np.zeros(3, np.float32) if background is None else np.asarray(background, np.float32).reshape(3)
            out[name] = (rgb + T[..., None] * bg).astype(np.float32)
        elif name == "expected_depth":
            with np.errstate(divide="ignore", invalid="ignore"):
                out[name] = np.where(alpha > 0, wz / alpha, np.nan).astype(np.float32)
        elif name == "median_depth":
            out[name] = md
        elif name == "median_index":
            out[name] = mi
    return out
