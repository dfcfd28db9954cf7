"""A differentiable CPU compositor: the numba kernels wrapped in a ``torch.autograd.Function``
with a hand-written backward pass (INRIA's back-to-front recurrence). The projection and the SH
colours stay in torch, so gradients reach means, quaternions, scales, opacities and SH through
torch's autograd; only the per-pixel compositing -- the expensive part -- runs in numba.

Backward, per pixel, walking the composited Gaussians back to front with T_i = T_{i+1} / (1 - a_i)
and R the colour behind (R = background at the back, R <- a_i c_i + (1 - a_i) R):
dL/dc_i = a_i T_i dL/dC,  dL/da_i = T_i (c_i - R) . dL/dC + T_final / (1 - a_i) dL/dA.
Each (tile, list entry) writes its own gradient row, so the tiles run in parallel without races;
the rows are then summed per Gaussian.
"""

from __future__ import annotations

import numba as nb
import numpy as np
import torch

from splatscan.render._tiles import pixel_alpha, row_pixels, tile_bounds, unpack
from splatscan.render.config import RasterConfig


@nb.njit(parallel=True, cache=True)
def _backward(offsets, ids, tile_order, rec, colors, bg, width, height, tile, ntx, alpha_min, alpha_max,
              out_t, out_last, g_rgb, g_alpha, g_inst):
    """g_inst [M_instances, 9]: per list entry dL/d(mx, my, a, b, c, opacity, r, g, b)."""
    npix_max = tile * tile
    for k in nb.prange(tile_order.shape[0]):
        ti = tile_order[k]
        tx0, ty0, tx1, ty1, tw = tile_bounds(ti, ntx, tile, width, height)
        T = np.empty(npix_max, np.float32)
        R = np.empty((npix_max, 3), np.float32)
        last = np.zeros(npix_max, np.int64)
        tfin = np.empty(npix_max, np.float32)
        gc = np.zeros((npix_max, 3), np.float32)
        ga = np.zeros(npix_max, np.float32)
        end = offsets[ti]
        for py in range(ty0, ty1 + 1):
            for px in range(tx0, tx1 + 1):
                p = (py - ty0) * tw + px - tx0
                T[p] = out_t[py, px]
                tfin[p] = out_t[py, px]
                last[p] = out_last[py, px]
                end = max(end, last[p])
                ga[p] = g_alpha[py, px]
                for ch in range(3):
                    R[p, ch] = bg[ch]
                    gc[p, ch] = g_rgb[py, px, ch]
        for s in range(end - 1, offsets[ti] - 1, -1):
            r = ids[s]
            x0, x1, y0, y1, mx, my, ca, cb, cc, o, lim, inv_ca, cdet = unpack(rec, r, tx0, ty0, tx1, ty1)
            acc = np.zeros(9, np.float32)
            for py in range(y0, y1 + 1):
                dy, px0, px1, row = row_pixels(py, mx, my, ca, cb, cdet, lim, inv_ca, x0, x1, tx0, ty0, tw)
                for px in range(px0, px1):
                    p = row + px
                    if s >= last[p]:  # behind this pixel's last composited Gaussian
                        continue
                    alpha, gexp, dx = pixel_alpha(mx, ca, cb, cc, o, lim, px, dy, alpha_min, alpha_max)
                    if alpha < 0:
                        continue
                    one_m = np.float32(1.0) - alpha
                    t_i = T[p] / one_m
                    w = alpha * t_i
                    dl_da = tfin[p] / one_m * ga[p]
                    for ch in range(3):
                        acc[6 + ch] += w * gc[p, ch]
                        dl_da += t_i * (colors[r, ch] - R[p, ch]) * gc[p, ch]
                        R[p, ch] = alpha * colors[r, ch] + one_m * R[p, ch]
                    T[p] = t_i
                    if o * gexp < alpha_max:  # not clamped at alpha_max
                        dl_dp = dl_da * alpha
                        acc[0] += -dl_dp * (ca * dx + cb * dy)
                        acc[1] += -dl_dp * (cc * dy + cb * dx)
                        acc[2] += -0.5 * dl_dp * dx * dx
                        acc[3] += -dl_dp * dx * dy
                        acc[4] += -0.5 * dl_dp * dy * dy
                        acc[5] += dl_da * gexp
            for j in range(9):
                g_inst[s, j] = acc[j]


@nb.njit(cache=True)
def _reduce(ids, g_inst, m):
    out = np.zeros((m, 9), np.float32)
    for s in range(ids.shape[0]):
        r = ids[s]
        for j in range(9):
            out[r, j] += g_inst[s, j]
    return out


class NumbaComposite(torch.autograd.Function):
    """(mean2d [N, 2], conic [N, 3], opacity [N], colors [N, 3]) -> (rgb [H, W, 3], alpha [H, W]).
    ``plan`` holds the detached per-view data: order (visible ids, depth-sorted), bbox, depth."""

    @staticmethod
    def forward(ctx, mean2d, conic, opac, colors, plan):
        from splatscan.render.cpu_backend import bin_tiles, composite, pack

        cfg: RasterConfig = plan["config"]
        W, H, ts = plan["width"], plan["height"], cfg.tile_size
        ntx, nty = (W + ts - 1) // ts, (H + ts - 1) // ts
        order = plan["order"]
        f32 = np.float32
        m2 = mean2d.detach().cpu().numpy().astype(f32)
        cn = conic.detach().cpu().numpy().astype(f32)
        op = opac.detach().cpu().numpy().astype(f32)
        rec = pack(order, m2, cn, op, plan["depth"], plan["bbox"], f32(cfg.alpha_min))
        offsets, ids = bin_tiles(rec, ts, ntx, nty, max(1, min(4 * nb.get_num_threads(), len(order) // 4096 + 1)),
                                  np.ones(ntx * nty, np.bool_))
        col = np.ascontiguousarray(colors.detach().cpu().numpy()[order], f32)
        tile_order = np.argsort(-np.diff(offsets), kind="stable").astype(np.int32)
        bg = plan["background"]
        out_rgb = np.empty((H, W, 3), f32)
        out_t = np.empty((H, W), f32)
        out_last = np.empty((H, W), np.int64)
        scratch = [np.empty((H, W), f32), np.empty((H, W), f32), np.empty((H, W), np.int32)]  # depth outputs
        with nb.parallel_chunksize(1):  # the CPU backend's compositor, which also records each pixel's last
            composite(offsets, ids, tile_order, rec, col, True, W, H, ts, ntx, f32(cfg.alpha_min),
                       f32(cfg.alpha_max), f32(cfg.transmittance_min), f32(cfg.median_transmittance),
                       out_t, out_rgb, *scratch, True, out_last, False)
        out_rgb += out_t[..., None] * bg[None, None, :]
        ctx.saved = (offsets, ids, tile_order, rec, col, bg, W, H, ts, ntx, cfg, out_t, out_last, order,
                     mean2d.shape[0], mean2d.dtype, mean2d.device)
        return torch.from_numpy(out_rgb).to(mean2d.device), torch.from_numpy(1.0 - out_t).to(mean2d.device)

    @staticmethod
    def backward(ctx, g_rgb, g_alpha):
        offsets, ids, tile_order, rec, col, bg, W, H, ts, ntx, cfg, out_t, out_last, order, n, dt, dev = ctx.saved
        f32 = np.float32
        g_rgb = np.ascontiguousarray((g_rgb if g_rgb is not None else torch.zeros(H, W, 3)).detach().cpu().numpy(), f32)
        g_a = np.ascontiguousarray((g_alpha if g_alpha is not None else torch.zeros(H, W)).detach().cpu().numpy(), f32)
        g_inst = np.zeros((len(ids), 9), f32)
        with nb.parallel_chunksize(1):
            _backward(offsets, ids, tile_order, rec, col, bg, W, H, ts, ntx, f32(cfg.alpha_min), f32(cfg.alpha_max),
                      out_t, out_last, g_rgb, g_a, g_inst)
        g = _reduce(ids, g_inst, len(order))  # [M, 9] per visible Gaussian
        full = torch.zeros(n, 9, dtype=dt, device=dev)
        full[torch.from_numpy(order.astype(np.int64)).to(dev)] = torch.from_numpy(g).to(dtype=dt, device=dev)
        return full[:, 0:2], full[:, 2:5], full[:, 5], full[:, 6:9], None


def make_plan(depth, bbox, drawn, camera, config: RasterConfig, background) -> dict:
    """The detached per-view data NumbaComposite needs, from ``project_torch``'s outputs."""
    d = depth.detach().cpu().numpy().astype(np.float32)
    vis = np.flatnonzero(drawn.cpu().numpy()).astype(np.int32)
    order = vis[np.argsort(d[vis], kind="stable")]
    bg = np.zeros(3, np.float32) if background is None else np.asarray(background, np.float32).reshape(3)
    return {"order": order, "depth": d, "bbox": np.ascontiguousarray(bbox.cpu().numpy(), np.int32),
            "width": int(camera.width), "height": int(camera.height), "config": config, "background": bg}


def depth_outputs(plan: dict, mean2d, conic, opac, outputs) -> dict[str, torch.Tensor]:
    """median_depth, expected_depth, median_index (no gradient) through the cpu kernel."""
    from splatscan.render.cpu_backend import bin_tiles, composite, pack

    cfg = plan["config"]
    W, H, ts = plan["width"], plan["height"], cfg.tile_size
    ntx, nty = (W + ts - 1) // ts, (H + ts - 1) // ts
    f32 = np.float32
    order = plan["order"]
    rec = pack(order, mean2d.detach().cpu().numpy().astype(f32), conic.detach().cpu().numpy().astype(f32),
                opac.detach().cpu().numpy().astype(f32), plan["depth"], plan["bbox"], f32(cfg.alpha_min))
    offsets, ids = bin_tiles(rec, ts, ntx, nty, max(1, min(4 * nb.get_num_threads(), len(order) // 4096 + 1)),
                              np.ones(ntx * nty, np.bool_))
    tile_order = np.argsort(-np.diff(offsets), kind="stable").astype(np.int32)
    out_t, out_wz, out_md = (np.empty((H, W), f32) for _ in range(3))
    out_mi = np.empty((H, W), np.int32)
    with nb.parallel_chunksize(1):
        composite(offsets, ids, tile_order, rec, np.zeros((1, 3), f32), False, W, H, ts, ntx,
                   f32(cfg.alpha_min), f32(cfg.alpha_max), f32(cfg.transmittance_min),
                   f32(cfg.median_transmittance), out_t, np.empty((1, 1, 3), f32), out_wz, out_md, out_mi,
                   False, np.empty((1, 1), np.int64), False)
    res = {}
    alpha = 1.0 - out_t
    if "median_depth" in outputs:
        res["median_depth"] = torch.from_numpy(out_md)
    if "expected_depth" in outputs:
        with np.errstate(divide="ignore", invalid="ignore"):
            res["expected_depth"] = torch.from_numpy(np.where(alpha > 0, out_wz / alpha, np.nan).astype(f32))
    if "median_index" in outputs:
        rows = order[np.maximum(out_mi, 0)] if len(order) else np.zeros_like(out_mi)
        res["median_index"] = torch.from_numpy(np.where(out_mi >= 0, rows, -1).astype(np.int64))
    return res
