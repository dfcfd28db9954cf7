"""Project all Gaussian centres into one view once, and index them by pixel."""

from __future__ import annotations

from dataclasses import dataclass

import numba
import numpy as np
import numpy.typing as npt

from splatscan.scene import Camera

F32 = npt.NDArray[np.float32]
F64 = npt.NDArray[np.float64]
I32 = npt.NDArray[np.int32]
I64 = npt.NDArray[np.int64]


@dataclass(frozen=True)
class ViewProjection:
    """The Gaussians whose centres land inside one view's image, grouped by pixel (CSR).

    ``order[start[p]:start[p+1]]`` are the Gaussian indices whose centre falls in flat pixel
    ``p = y * width + x``; ``z_sorted`` holds their view-space depths in the same order.
    """

    width: int
    height: int
    start: I64  # [H*W + 1] int64 CSR offsets into order
    order: I32  # [V] int32 Gaussian indices sorted by flat pixel
    z_sorted: F32  # [V] float32 depths in ``order``'s order

    @property
    def gid(self) -> I32:  # [V] int32 Gaussian index of each in-image centre (pixel order)
        return self.order

    @property
    def z(self) -> F32:  # [V] float32 view-space depth, aligned with gid
        return self.z_sorted

    @property
    def flat(self) -> I64:  # [V] int64 flat pixel index, aligned with gid
        return np.repeat(np.arange(self.width * self.height, dtype=np.int64), np.diff(self.start))

    @property
    def px(self) -> I32:  # [V] pixel column
        return (self.flat % self.width).astype(np.int32)

    @property
    def py(self) -> I32:  # [V] pixel row
        return (self.flat // self.width).astype(np.int32)


class GaussianIndex:
    """Gaussian centres bucketed into a regular grid of blocks, so that a view projects only
    the blocks whose bounding box can reach its region of interest (built once per scene)."""

    def __init__(self, means: np.ndarray, points_per_block: int = 256, rows: np.ndarray | None = None):
        """``rows``: index only these rows of ``means`` (projections still name original rows)."""
        means = np.ascontiguousarray(means if rows is None else means[rows], np.float32)  # [N, 3]
        n = means.shape[0]
        self.n = n
        if n == 0:
            self.means, self.ids = means, np.zeros(0, np.int32)
            self.block_start = np.zeros(1, np.int64)
            self.lo = self.hi = np.zeros((0, 3), np.float32)
            return
        lo, hi = means.min(0), means.max(0)
        ext = np.maximum(hi - lo, 1e-6).astype(np.float64)
        n_blocks = max(n / points_per_block, 1.0)
        cell = float(np.cbrt(np.prod(ext) / n_blocks))
        dims = np.maximum(np.ceil(ext / cell), 1).astype(np.int64)
        cells = np.minimum(((means - lo) / cell).astype(np.int64), dims - 1)
        key = (cells[:, 0] * dims[1] + cells[:, 1]) * dims[2] + cells[:, 2]
        order = np.argsort(key, kind="stable")
        key = key[order]
        self.means = means[order]  # [N, 3] sorted by block
        self.ids = (order if rows is None else np.asarray(rows)[order]).astype(np.int32)  # [N] original row
        starts = np.flatnonzero(np.r_[True, key[1:] != key[:-1]])
        self.block_start = np.r_[starts, n].astype(np.int64)  # [B + 1]
        self.lo = np.minimum.reduceat(self.means, starts, axis=0)  # [B, 3] tight block boxes
        self.hi = np.maximum.reduceat(self.means, starts, axis=0)

    def blocks_reaching(self, camera: Camera, region: tuple[int, int, int, int], znear: float) -> np.ndarray:
        """Indices of the blocks whose box may project into ``region`` = (y0, y1, x0, x1)."""
        y0, y1, x0, x1 = region
        if self.lo.shape[0] == 0 or y1 <= y0 or x1 <= x0:
            return np.zeros(0, np.int64)
        sel = np.array([[i & 1, (i >> 1) & 1, (i >> 2) & 1] for i in range(8)], bool)  # [8, 3]
        corners = np.where(sel[None], self.hi[:, None, :], self.lo[:, None, :]).astype(np.float64)  # [B, 8, 3]
        pc = corners @ np.asarray(camera.R, np.float64).T + np.asarray(camera.t, np.float64)
        z = pc[..., 2]
        front = z > max(znear, 1e-9)
        all_front = front.all(axis=1)
        any_front = front.any(axis=1)
        with np.errstate(divide="ignore", invalid="ignore"):
            u = camera.fx * pc[..., 0] / z + camera.cx
            v = camera.fy * pc[..., 1] / z + camera.cy
        # a box wholly in front projects inside the hull of its corners (1 px margin for rounding)
        hit = ((u.max(1) >= x0 - 1) & (u.min(1) < x1 + 1) & (v.max(1) >= y0 - 1) & (v.min(1) < y1 + 1))
        keep = np.where(all_front, hit, any_front)
        return np.flatnonzero(keep)


@numba.njit(cache=True, nogil=True)
def _project(means: F32, ids: I32, r_start: I64, r_end: I64, R: F64, t: F64,  # pragma: no cover - jit
             fx: float, fy: float, cx: float, cy: float, w: int, h: int, znear: float,
             gaga: bool) -> tuple[I64, I32, F32]:
    total = 0
    for r in range(r_start.shape[0]):
        total += r_end[r] - r_start[r]
    flat = np.empty(total, np.int64)
    zs = np.empty(total, np.float32)
    counts = np.zeros(w * h + 1, np.int64)
    m = 0
    k = 0
    for r in range(r_start.shape[0]):
        for i in range(r_start[r], r_end[r]):
            x, y, zw = means[i, 0], means[i, 1], means[i, 2]
            zc = R[2, 0] * x + R[2, 1] * y + R[2, 2] * zw + t[2]
            flat[k] = -1
            if zc > znear:
                xc = R[0, 0] * x + R[0, 1] * y + R[0, 2] * zw + t[0]
                yc = R[1, 0] * x + R[1, 1] * y + R[1, 2] * zw + t[1]
                u = fx * xc / zc + cx
                v = fy * yc / zc + cy
                if gaga:
                    ui = np.rint(u - 0.5)
                    vi = np.rint(v - 0.5)
                else:
                    ui = np.floor(u)
                    vi = np.floor(v)
                if ui >= 0 and ui < w and vi >= 0 and vi < h:
                    f = int(vi) * w + int(ui)
                    flat[k] = f
                    zs[k] = zc
                    counts[f + 1] += 1
                    m += 1
            k += 1
    start = np.cumsum(counts)
    fill = start[:-1].copy()
    order = np.empty(m, np.int32)
    z_sorted = np.empty(m, np.float32)
    k = 0
    for r in range(r_start.shape[0]):
        for i in range(r_start[r], r_end[r]):
            f = flat[k]
            k += 1
            if f < 0:
                continue
            j = fill[f]
            order[j] = ids[i]
            z_sorted[j] = zs[k - 1]
            fill[f] = j + 1
    return start, order, z_sorted


def project_centres(means: np.ndarray | GaussianIndex, camera: Camera, *, znear: float = 1e-6,
                    rounding: str = "floor", region: tuple[int, int, int, int] | None = None) -> ViewProjection:
    """Project centres into ``camera``: ``means`` [N, 3], or a GaussianIndex of them.

    ``rounding="floor"``: the pixel containing the continuous projection (pixel (i, j) spans
    [i, i+1) x [j, j+1), the COLMAP convention). ``rounding="gaga"``: GAGA's
    ``round(((ndc + 1) * S - 1) / 2)``, i.e. ``round(u - 0.5)`` for a centred principal point
    (reference/gaga.md §1). Centres with z <= znear are dropped. With a GaussianIndex and a
    ``region`` (y0, y1, x0, x1), only blocks that can reach the region are projected, so
    centres outside it may be missing (never centres inside it).
    """
    if rounding not in ("floor", "gaga"):
        raise ValueError(f"rounding must be 'floor' or 'gaga', got {rounding!r}")
    if isinstance(means, GaussianIndex):
        idx = means
        if region is None:
            region = (0, int(camera.height), 0, int(camera.width))
        blocks = idx.blocks_reaching(camera, region, znear)
        pts, ids = idx.means, idx.ids
        r_start, r_end = idx.block_start[blocks], idx.block_start[blocks + 1]
    else:
        pts = np.ascontiguousarray(means, np.float32)
        ids = np.arange(pts.shape[0], dtype=np.int32)
        r_start, r_end = np.zeros(1, np.int64), np.full(1, pts.shape[0], np.int64)
    out = _project(pts, ids, r_start, r_end, np.asarray(camera.R, np.float64),
                   np.asarray(camera.t, np.float64), float(camera.fx), float(camera.fy), float(camera.cx),
                   float(camera.cy), int(camera.width), int(camera.height), float(znear), rounding == "gaga")
    return ViewProjection(int(camera.width), int(camera.height), *out)
