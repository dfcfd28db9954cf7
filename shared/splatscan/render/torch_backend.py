"""The PyTorch backend (CPU or CUDA). Same rules as the numba backend; differentiable in
``rgb`` and ``alpha`` with respect to means, quaternions, log-scales, opacity logits and SH (the
thresholds -- near plane, 1/255, T < 1e-4, the 3-sigma square -- are piecewise constant and pass
no gradient, as in INRIA's CUDA). Depth outputs are returned detached.

Tiles are processed in batches of similar list length; each batch walks its depth-sorted lists
in chunks of ``chunk`` Gaussians, carrying the transmittance forward, and stops once every pixel
of the batch is done. Memory per step is about ``pixels_per_step`` x 15 floats; under autograd
every step's intermediates are kept for the backward pass.

That dense compositor is pure PyTorch (it runs on CUDA too) but on CPU it is ~100x slower than the
numba kernels, so ``rasterize_torch`` on CPU float32 tensors composites with the numba kernels and
their hand-written backward (``numba_autograd``) by default; projection and SH stay in torch.
``rasterize(..., backend="torch")`` always uses the dense compositor, an independent check.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import torch

from splatscan.render.config import DEFAULT_CONFIG, RasterConfig
from splatscan.render.sh import sh_to_rgb
from splatscan.scene import Camera, GaussianScene


@dataclass(frozen=True, eq=False)
class SceneTensors:
    """A GaussianScene's stored parameters as tensors on one device."""

    means: torch.Tensor  # [N, 3]
    quats: torch.Tensor  # [N, 4] w x y z, unnormalised
    log_scales: torch.Tensor  # [N, 3]
    opacity_logits: torch.Tensor  # [N]
    sh: torch.Tensor  # [N, K, 3]

    @classmethod
    def from_scene(cls, scene: GaussianScene, device=None) -> SceneTensors:
        dev = torch.device(device or "cpu")
        return cls(*(torch.as_tensor(a, dtype=torch.float32).to(dev) for a in
                     (scene.means, scene.quats, scene.log_scales, scene.opacity_logits, scene.sh)))

    def __len__(self) -> int:
        return int(self.means.shape[0])


def quat_to_rotmat(quats: torch.Tensor) -> torch.Tensor:  # [N, 4] -> [N, 3, 3]
    q = torch.nn.functional.normalize(quats, dim=-1)
    w, x, y, z = q.unbind(-1)
    return torch.stack([
        1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y),
        2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x),
        2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y),
    ], -1).reshape(-1, 3, 3)


def project_torch(means, quats, log_scales, camera: Camera, config: RasterConfig = DEFAULT_CONFIG):
    """EWA projection. -> depth [N], mean2d [N, 2], conic [N, 3] (a, b, c of the inverse 2D
    covariance), bbox [N, 4] long (pixel x0 x1 y0 y1 inclusive, detached), drawn [N] bool.
    Only the Gaussians in front of the near plane are projected (zeros elsewhere)."""
    dev, dt = means.device, means.dtype  # float32 normally; float64 works too (gradcheck)
    n = means.shape[0]
    R = torch.as_tensor(np.asarray(camera.R), dtype=dt, device=dev)
    t = torch.as_tensor(np.asarray(camera.t).reshape(3), dtype=dt, device=dev)
    z = means @ R[2] + t[2]  # [N]
    front = torch.nonzero(z.detach() > config.near).squeeze(1)  # [F]
    pv = means[front] @ R.T + t  # [F, 3]
    zs = pv[:, 2]
    limx = config.jacobian_clamp * camera.width / (2.0 * camera.fx)
    limy = config.jacobian_clamp * camera.height / (2.0 * camera.fy)
    tx = (pv[:, 0] / zs).clamp(-limx, limx) * zs
    ty = (pv[:, 1] / zs).clamp(-limy, limy) * zs
    zero = torch.zeros_like(zs)
    J = torch.stack([camera.fx / zs, zero, -camera.fx * tx / zs**2,
                     zero, camera.fy / zs, -camera.fy * ty / zs**2], -1).reshape(-1, 2, 3)
    M = quat_to_rotmat(quats[front]) * torch.exp(log_scales[front])[:, None, :]  # R S, [F, 3, 3]
    TM = (J @ R) @ M  # [F, 2, 3]
    cov = TM @ TM.transpose(1, 2)  # J W Sigma W^T J^T, [F, 2, 2]
    a = cov[:, 0, 0] + config.lowpass
    b = cov[:, 0, 1]
    c = cov[:, 1, 1] + config.lowpass
    det = a * c - b * b
    ok = det > 0
    det_s = torch.where(ok, det, torch.ones_like(det))
    conic_f = torch.stack([c / det_s, -b / det_s, a / det_s], -1)
    mean2d_f = torch.stack([camera.fx * pv[:, 0] / zs + camera.cx, camera.fy * pv[:, 1] / zs + camera.cy], -1)
    # back to all N rows (out of place, so autograd flows to the front rows)
    conic = torch.zeros(n, 3, dtype=dt, device=dev).index_put((front,), conic_f)
    mean2d = torch.zeros(n, 2, dtype=dt, device=dev).index_put((front,), mean2d_f)
    with torch.no_grad():
        mid = 0.5 * (a + c)
        lam = mid + torch.sqrt(torch.clamp_min(mid * mid - det, 0.1))
        r = torch.ceil(config.sigma_extent * torch.sqrt(lam))
        u, v = mean2d_f[:, 0], mean2d_f[:, 1]
        W, H = float(camera.width), float(camera.height)
        x0 = torch.ceil((u - r - 0.5).clamp(-1.0, W + 1)).clamp_min(0)
        x1 = torch.floor((u + r - 0.5).clamp(-1.0, W + 1)).clamp_max(W - 1)
        y0 = torch.ceil((v - r - 0.5).clamp(-1.0, H + 1)).clamp_min(0)
        y1 = torch.floor((v + r - 0.5).clamp(-1.0, H + 1)).clamp_max(H - 1)
        ok = ok & (x0 <= x1) & (y0 <= y1) & torch.isfinite(u) & torch.isfinite(v)
        drawn = torch.zeros(n, dtype=torch.bool, device=dev)
        drawn[front] = ok
        bbox = torch.zeros(n, 4, dtype=torch.long, device=dev)
        bbox[front] = torch.stack([x0, x1, y0, y1], -1).long()
    return z, mean2d, conic, bbox, drawn


def bin_tiles_torch(depth, bbox, drawn, tile: int, ntx: int, nty: int):
    """Depth-sorted per-tile lists. -> offsets [ntiles + 1] long, ids [M] long."""
    with torch.no_grad():
        order = torch.nonzero(drawn).squeeze(1)
        order = order[torch.argsort(depth[order], stable=True)]
        bb = bbox[order] // tile  # tile rect per Gaussian
        nx = bb[:, 1] - bb[:, 0] + 1
        cnt = nx * (bb[:, 3] - bb[:, 2] + 1)
        gid = torch.repeat_interleave(order, cnt)
        start = torch.cumsum(cnt, 0) - cnt
        local = torch.arange(int(cnt.sum()), device=depth.device) - torch.repeat_interleave(start, cnt)
        nx_r = torch.repeat_interleave(nx, cnt)
        tiles = (torch.repeat_interleave(bb[:, 2], cnt) + local // nx_r) * ntx \
            + torch.repeat_interleave(bb[:, 0], cnt) + local % nx_r
        perm = torch.argsort(tiles, stable=True)
        ids = gid[perm]
        offsets = torch.zeros(ntx * nty + 1, dtype=torch.long, device=depth.device)
        offsets[1:] = torch.cumsum(torch.bincount(tiles, minlength=ntx * nty), 0)
    return offsets, ids


def rasterize_torch(means, quats, log_scales, opacity_logits, sh, camera: Camera, *,
                    outputs=("rgb", "alpha"), background=None, config: RasterConfig = DEFAULT_CONFIG,
                    sh_degree: int | None = None, chunk: int = 64, pixels_per_step: int = 1 << 21,
                    compositor: str = "auto") -> dict[str, torch.Tensor]:
    """Render one view from tensors (means [N, 3], quats [N, 4] wxyz, log_scales [N, 3],
    opacity_logits [N], sh [N, K, 3]). Returns tensors: rgb [H, W, 3], alpha [H, W] (both with
    autograd), median_depth / expected_depth [H, W] (NaN where undefined), median_index [H, W]
    long (-1 where none). See ``splatscan.render.rasterize`` for the exact semantics.

    ``compositor``: "torch" (dense tensor ops, any device and dtype), "numba" (CPU float32: the
    numba kernels with a hand-written backward, ``numba_autograd``; tens of times faster), or
    "auto" (numba for CPU float32 tensors, torch otherwise)."""
    dev, dt = means.device, means.dtype
    want_rgb = "rgb" in outputs
    depth, mean2d, conic, bbox, drawn = project_torch(means, quats, log_scales, camera, config)
    opac = torch.sigmoid(opacity_logits)
    colors = None
    if want_rgb:
        campos = torch.as_tensor(camera.center, dtype=dt, device=dev)
        colors = sh_to_rgb(sh, means, campos, sh_degree, xp=torch)  # [N, 3]
    if compositor == "auto":
        compositor = "numba" if dev.type == "cpu" and dt == torch.float32 else "torch"
    if compositor == "numba":
        return _numba_path(outputs, camera, config, background, depth, mean2d, conic, opac, bbox, drawn, colors)
    if compositor != "torch":
        raise ValueError(f"compositor must be auto, torch or numba, got {compositor!r}")
    grid = _TileGrid(int(camera.width), int(camera.height), int(config.tile_size))
    offsets, ids = bin_tiles_torch(depth.detach(), bbox, drawn, grid.ts, grid.ntx, grid.nty)
    splats = _Splats(depth.detach(), mean2d, conic, opac, bbox, colors, ids)
    parts = _composite_tiles(splats, grid, offsets, config, chunk, pixels_per_step)
    return _images(outputs, grid, _gather_tiles(parts, grid, dt, dev, want_rgb), background)


@dataclass(frozen=True)
class _TileGrid:
    """The view cut into ``ts`` x ``ts`` tiles, ``ntx`` x ``nty`` of them."""

    W: int
    H: int
    ts: int

    @property
    def ntx(self) -> int:
        return (self.W + self.ts - 1) // self.ts

    @property
    def nty(self) -> int:
        return (self.H + self.ts - 1) // self.ts

    def to_image(self, x: torch.Tensor) -> torch.Tensor:  # [ntiles, P, ...] -> [H, W, ...]
        x = x.reshape(self.nty, self.ntx, self.ts, self.ts, *x.shape[2:]).transpose(1, 2)
        return x.reshape(self.nty * self.ts, self.ntx * self.ts, *x.shape[4:])[:self.H, :self.W]


@dataclass(frozen=True)
class _Splats:
    """The projected Gaussians the compositor reads, and the tiles' depth-sorted lists (``ids``)."""

    depth: torch.Tensor  # [N], detached
    mean2d: torch.Tensor
    conic: torch.Tensor
    opac: torch.Tensor
    bbox: torch.Tensor
    colors: torch.Tensor | None  # [N, 3] when rgb is wanted
    ids: torch.Tensor


@dataclass
class _Batch:
    """Tiles being composited together: their ids, pixel-centre columns and rows, list starts and
    lengths, and per pixel the transmittance, colour, sum of w z, median depth and index, done."""

    tb: torch.Tensor
    colc: torch.Tensor
    rowc: torch.Tensor
    start: torch.Tensor
    cnt: torch.Tensor
    T: torch.Tensor
    rgb: torch.Tensor | None
    wz: torch.Tensor
    md: torch.Tensor
    mi: torch.Tensor
    done: torch.Tensor

    def select(self, keep: torch.Tensor) -> _Batch:
        return _Batch(self.tb[keep], self.colc[keep], self.rowc[keep], self.start[keep], self.cnt[keep],
                      self.T[keep], self.rgb[keep] if self.rgb is not None else None, self.wz[keep],
                      self.md[keep], self.mi[keep], self.done[keep])

    def finished(self, fin: torch.Tensor) -> tuple:
        return (self.tb[fin], self.T[fin], self.rgb[fin] if self.rgb is not None else None, self.wz[fin],
                self.md[fin], self.mi[fin])


def _composite_tiles(splats: _Splats, grid: _TileGrid, offsets: torch.Tensor, config: RasterConfig, chunk: int,
                     pixels_per_step: int) -> list[tuple]:
    """Every non-empty tile composited, batches of tiles of similar list length at a time:
    (tile ids [b], T [b, P], rgb [b, P, 3], sum w z, median z, median index) per finished group."""
    dev, dt = splats.mean2d.device, splats.mean2d.dtype
    ts, n_pix = grid.ts, grid.ts * grid.ts
    counts = offsets[1:] - offsets[:-1]
    tile_order = torch.argsort(counts, descending=True, stable=True)
    lc = torch.arange(ts, device=dev).to(dt) + 0.5  # pixel-centre offsets in a tile; p = row * ts + col
    per_batch = max(1, pixels_per_step // (n_pix * chunk))
    want_rgb = splats.colors is not None
    parts: list[tuple] = []
    n_nonempty = int((counts > 0).sum())
    for b0 in range(0, n_nonempty, per_batch):
        tb = tile_order[b0:b0 + per_batch]  # [B] tiles of similar list length
        B = len(tb)
        batch = _Batch(
            tb, ((tb % grid.ntx) * ts).to(dt)[:, None] + lc,  # [B, ts] pixel-centre x of each column
            ((tb // grid.ntx) * ts).to(dt)[:, None] + lc,  # [B, ts] pixel-centre y of each row
            offsets[tb], counts[tb], torch.ones(B, n_pix, dtype=dt, device=dev),
            torch.zeros(B, n_pix, 3, dtype=dt, device=dev) if want_rgb else None,
            torch.zeros(B, n_pix, dtype=dt, device=dev), torch.full((B, n_pix), float("nan"), dtype=dt, device=dev),
            torch.full((B, n_pix), -1, dtype=torch.long, device=dev),
            torch.zeros(B, n_pix, dtype=torch.bool, device=dev))
        k0 = 0
        while True:
            _composite_chunk(batch, splats, k0, chunk, n_pix, config)
            k0 += chunk
            # retire tiles whose pixels are all done or whose lists are exhausted
            fin = batch.done.all(-1) | (batch.cnt <= k0)
            if bool(fin.any()):
                parts.append(batch.finished(fin))
                keep = ~fin
                if not bool(keep.any()):
                    break
                batch = batch.select(keep)
    return parts


def _composite_chunk(b: _Batch, splats: _Splats, k0: int, chunk: int, n_pix: int, config: RasterConfig) -> None:
    """Composite the next ``chunk`` Gaussians of each tile's list (from ``k0``) into ``b``."""
    dev = splats.mean2d.device
    ids, colors = splats.ids, splats.colors
    k = k0 + torch.arange(chunk, device=dev)
    valid = k[None, :] < b.cnt[:, None]  # [B, K]
    g = ids[(b.start[:, None] + k[None, :]).clamp_max(max(len(ids) - 1, 0))]  # [B, K]
    bb = splats.bbox[g].to(b.colc.dtype) + 0.5  # [B, K, 4] centres of the first/last pixel drawn
    # x terms depend on the column only, y terms on the row only: [B, ts, K] each
    dx = splats.mean2d[g][:, None, :, 0] - b.colc[:, :, None]
    dy = splats.mean2d[g][:, None, :, 1] - b.rowc[:, :, None]
    in_c = (b.colc[:, :, None] >= bb[:, None, :, 0]) & (b.colc[:, :, None] <= bb[:, None, :, 1])
    in_r = (b.rowc[:, :, None] >= bb[:, None, :, 2]) & (b.rowc[:, :, None] <= bb[:, None, :, 3])
    cg = splats.conic[g]  # [B, K, 3]
    px_term = -0.5 * cg[:, None, :, 0] * dx * dx
    py_term = -0.5 * cg[:, None, :, 2] * dy * dy
    power = (px_term[:, None] + py_term[:, :, None]
             - (cg[:, None, :, 1] * dy)[:, :, None] * dx[:, None]).reshape(len(b.tb), n_pix, -1)  # [B, P, K]
    inside = (in_r[:, :, None] & in_c[:, None]).reshape(len(b.tb), n_pix, -1)
    opac = splats.opac
    o = torch.where(valid, opac[g], torch.zeros_like(opac[g]))  # padding never draws
    alpha = torch.clamp_max(o[:, None, :] * torch.exp(torch.clamp_max(power, 0.0)), config.alpha_max)
    ok = inside & (power <= 0) & (alpha >= config.alpha_min)
    alpha = torch.where(ok, alpha, torch.zeros_like(alpha))
    om = 1.0 - alpha
    t_incl = b.T[:, :, None] * torch.cumprod(om, -1)  # T after each Gaussian
    t_excl = t_incl / om  # T before it (om >= 1 - alpha_max > 0)
    # t_incl only falls along K, so the composited Gaussians are a prefix; the one that
    # would take T below t_min and everything after it are not composited
    incl = (t_incl >= config.transmittance_min) & ~b.done[:, :, None]
    w = torch.where(incl, alpha * t_excl, torch.zeros_like(alpha))
    zg = splats.depth[g][:, None, :]
    if b.rgb is not None and colors is not None:
        b.rgb = b.rgb + (w[..., None] * colors[g][:, None, :, :]).sum(2)
    b.wz = b.wz + (w.detach() * zg).sum(-1)
    med = incl & (t_excl > config.median_transmittance) & (t_incl < config.median_transmittance)
    has = med.any(-1)
    first = torch.argmax(med.to(torch.uint8), -1, keepdim=True)
    b.md = torch.where(has, torch.gather(zg.expand_as(med), -1, first).squeeze(-1), b.md)
    b.mi = torch.where(has, torch.gather(g[:, None, :].expand_as(med), -1, first).squeeze(-1), b.mi)
    b.T = b.T * torch.where(incl, om, torch.ones_like(om)).prod(-1)
    b.done = b.done | (t_incl[..., -1] < config.transmittance_min)


def _gather_tiles(parts: list[tuple], grid: _TileGrid, dt: torch.dtype, dev: torch.device,
                  want_rgb: bool) -> tuple[torch.Tensor, torch.Tensor | None, torch.Tensor, torch.Tensor, torch.Tensor]:
    """(T, rgb, sum w z, median z, median index) of every tile, [n_tiles, P, ...], from the finished parts."""
    n_tiles, n_pix = grid.ntx * grid.nty, grid.ts * grid.ts
    T_all = torch.ones(n_tiles, n_pix, dtype=dt, device=dev)
    rgb_all = torch.zeros(n_tiles, n_pix, 3, dtype=dt, device=dev) if want_rgb else None
    wz_all = torch.zeros(n_tiles, n_pix, dtype=dt, device=dev)
    md_all = torch.full((n_tiles, n_pix), float("nan"), dtype=dt, device=dev)
    mi_all = torch.full((n_tiles, n_pix), -1, dtype=torch.long, device=dev)
    if parts:  # index_put on fresh tensors keeps autograd through T and rgb
        idx = torch.cat([p[0] for p in parts])
        T_all = T_all.index_put((idx,), torch.cat([p[1] for p in parts]))
        if rgb_all is not None:
            rgb_all = rgb_all.index_put((idx,), torch.cat([p[2] for p in parts]))
        with torch.no_grad():
            wz_all[idx] = torch.cat([p[3] for p in parts])
            md_all[idx] = torch.cat([p[4] for p in parts])
            mi_all[idx] = torch.cat([p[5] for p in parts])
    return T_all, rgb_all, wz_all, md_all, mi_all


def _images(outputs, grid: _TileGrid, tiles: tuple[torch.Tensor, torch.Tensor | None, torch.Tensor, torch.Tensor,
                                                   torch.Tensor], background) -> dict[str, torch.Tensor]:
    """The requested outputs as [H, W, ...] images."""
    T_all, rgb_all, wz_all, md_all, mi_all = tiles
    dt, dev = T_all.dtype, T_all.device
    T_img = grid.to_image(T_all)
    alpha_img = 1.0 - T_img
    out: dict[str, torch.Tensor] = {}
    for name in outputs:
        if name == "alpha":
            out[name] = alpha_img
        elif name == "rgb" and rgb_all is not None:
            bg = torch.zeros(3, dtype=dt, device=dev) if background is None else torch.as_tensor(
                np.asarray(background, np.float64).reshape(3), dtype=dt, device=dev)
            out[name] = grid.to_image(rgb_all) + T_img[..., None] * bg
        elif name == "expected_depth":
            a = alpha_img.detach()
            out[name] = torch.where(a > 0, grid.to_image(wz_all) / torch.where(a > 0, a, torch.ones_like(a)),
                                    torch.full_like(a, float("nan")))
        elif name == "median_depth":
            out[name] = grid.to_image(md_all)
        elif name == "median_index":
            out[name] = grid.to_image(mi_all)
    return out


def _numba_path(outputs, camera, config, background, depth, mean2d, conic, opac, bbox, drawn,
                colors) -> dict[str, torch.Tensor]:
    from splatscan.render.numba_autograd import NumbaComposite, depth_outputs, make_plan

    plan = make_plan(depth, bbox, drawn, camera, config, background)
    out: dict[str, torch.Tensor] = {}
    if "rgb" in outputs or "alpha" in outputs:
        col = colors if colors is not None else torch.zeros_like(mean2d[:, :1]).expand(-1, 3)
        rgb, alpha = NumbaComposite.apply(mean2d, conic, opac, col, plan)
        out["rgb"], out["alpha"] = rgb, alpha
    out.update(depth_outputs(plan, mean2d, conic, opac, outputs) if any(
        o in outputs for o in ("median_depth", "expected_depth", "median_index")) else {})
    return {k: out[k] for k in outputs}


def rasterize_scene_torch(scene, camera: Camera, outputs, background=None,
                          config: RasterConfig = DEFAULT_CONFIG, device=None, compositor: str = "torch",
                          ) -> dict[str, np.ndarray]:
    """``rasterize`` through this backend: a GaussianScene (or SceneTensors) in, numpy out. The
    pure-torch compositor by default, so that backend="torch" stays an independent check of the
    numba kernels."""
    st = scene if isinstance(scene, SceneTensors) else SceneTensors.from_scene(scene, device)
    with torch.no_grad():
        out = rasterize_torch(st.means, st.quats, st.log_scales, st.opacity_logits, st.sh, camera,
                              outputs=outputs, background=background, config=config, compositor=compositor)
    res = {}
    for k, v in out.items():
        a = v.cpu().numpy()
        res[k] = a.astype(np.int32) if k == "median_index" else a.astype(np.float32)
    return res
