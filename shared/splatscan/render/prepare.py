"""View-independent preprocessing shared by every view of a scene: activated opacities and the
3D covariances Sigma = R S^2 R^T (INRIA computeCov3D), computed once per scene."""

from __future__ import annotations

from dataclasses import dataclass
from functools import cached_property

import numba as nb
import numpy as np

from splatscan.scene import GaussianScene


@dataclass(frozen=True, eq=False)
class PreparedScene:
    means: np.ndarray  # [N, 3] float32
    cov3d: np.ndarray  # [N, 6] float32, upper triangle xx xy xz yy yz zz
    opacities: np.ndarray  # [N] float32, sigmoid(opacity_logits)
    sh: np.ndarray  # [N, K, 3] float32
    scene: GaussianScene

    def __len__(self) -> int:
        return int(self.means.shape[0])

    @cached_property
    def cells(self) -> CellIndex:
        """The Gaussians binned in a coarse grid, for culling whole cells per view."""
        return CellIndex.build(self.means, self.cov3d)


CULL_MIN_GAUSSIANS = 50_000  # below this, projecting everything is as fast as culling


@dataclass(frozen=True, eq=False)
class CellIndex:
    """Cells of a coarse grid (about 48 along the scene's longest side): each cell's centre, its
    half-diagonal and the largest 1-sigma radius of its Gaussians, and the Gaussians sorted by
    cell (``perm``, ``counts`` per cell in that order)."""

    centres: np.ndarray  # [C, 3] float64
    half_diagonal: float
    sigma: np.ndarray  # [C] float64: max sqrt(trace(cov)) of the cell's Gaussians
    perm: np.ndarray  # [N] int64
    counts: np.ndarray  # [C] int64

    @classmethod
    def build(cls, means: np.ndarray, cov3d: np.ndarray) -> CellIndex:
        lo, hi = means.min(axis=0).astype(np.float64), means.max(axis=0).astype(np.float64)
        size = max(float((hi - lo).max()) / 48.0, 1e-6)
        ijk = np.floor((means - lo) / size).astype(np.int64)
        dims = ijk.max(axis=0) + 1
        key = (ijk[:, 0] * dims[1] + ijk[:, 1]) * dims[2] + ijk[:, 2]
        perm = np.argsort(key, kind="stable")
        cell_keys, start, counts = np.unique(key[perm], return_index=True, return_counts=True)
        sig = np.sqrt(np.maximum(cov3d[perm, 0] + cov3d[perm, 3] + cov3d[perm, 5], 0)).astype(np.float64)
        sigma = np.maximum.reduceat(sig, start)
        k = np.stack([cell_keys // (dims[1] * dims[2]), (cell_keys // dims[2]) % dims[1], cell_keys % dims[2]], 1)
        return cls(lo + (k + 0.5) * size, float(size * np.sqrt(3) / 2), sigma, perm, counts)

    def rows_in_view(self, R, t, fx: float, fy: float, cx: float, cy: float, width: int, height: int,
                     near: float, clamp: float, rect: tuple[int, int, int, int] | None = None) -> np.ndarray:
        """Ascending rows of the Gaussians in cells that may reach the view (or only the pixel
        rectangle ``rect`` = (x0, x1, y0, y1), inclusive, of it). Conservative: a cell is left
        out only when each of its Gaussians' centres is behind the near plane, or lies beyond a
        side of the frustum (through the rectangle's edges) widened by 31.25 % of the image on
        each side, by more than the screen reach of its 3-sigma ellipse (the EWA Jacobian is
        clamped at ``clamp`` x the field of view, so that reach is at most
        3·sqrt(1 + (clamp·tan)^2) sigma; 2 sigma more for the low-pass filter and rounding)."""
        p = self.centres @ np.asarray(R, np.float64).T + np.asarray(t, np.float64)
        h = self.half_diagonal
        x0, x1, y0, y1 = rect if rect is not None else (0, width - 1, 0, height - 1)
        sx, sy = 0.3125 * width / fx, 0.3125 * height / fy
        tans = np.array([(x1 + 1 - cx) / fx + sx, (cx - x0) / fx + sx, (y1 + 1 - cy) / fy + sy, (cy - y0) / fy + sy])
        reach = 3.0 * np.sqrt(1.0 + (clamp * max(width / (2 * fx), height / (2 * fy))) ** 2) + 2.0
        rho = h + reach * self.sigma
        keep = p[:, 2] + h > near
        for axis, sign, tan in ((0, 1, tans[0]), (0, -1, tans[1]), (1, 1, tans[2]), (1, -1, tans[3])):
            dist = (sign * p[:, axis] - tan * p[:, 2]) / np.sqrt(1.0 + tan * tan)
            keep &= dist <= rho
        flag = np.zeros(len(self.perm), bool)
        flag[self.perm] = np.repeat(keep, self.counts)
        return np.flatnonzero(flag)


@nb.njit(parallel=True, cache=True)
def covariances_3d(quats, log_scales, opacity_logits):
    """-> cov3d [N, 6] float32 (from normalised w x y z quaternions), opacities [N] float32."""
    n = quats.shape[0]
    cov = np.empty((n, 6), np.float32)
    opac = np.empty(n, np.float32)
    for i in nb.prange(n):
        w, x, y, z = (np.float64(quats[i, 0]), np.float64(quats[i, 1]), np.float64(quats[i, 2]),
                      np.float64(quats[i, 3]))
        norm = max(np.sqrt(w * w + x * x + y * y + z * z), 1e-12)
        w, x, y, z = w / norm, x / norm, y / norm, z / norm
        r = np.empty((3, 3))
        r[0, 0] = 1 - 2 * (y * y + z * z)
        r[0, 1] = 2 * (x * y - w * z)
        r[0, 2] = 2 * (x * z + w * y)
        r[1, 0] = 2 * (x * y + w * z)
        r[1, 1] = 1 - 2 * (x * x + z * z)
        r[1, 2] = 2 * (y * z - w * x)
        r[2, 0] = 2 * (x * z - w * y)
        r[2, 1] = 2 * (y * z + w * x)
        r[2, 2] = 1 - 2 * (x * x + y * y)
        s0 = np.exp(2.0 * log_scales[i, 0])
        s1 = np.exp(2.0 * log_scales[i, 1])
        s2 = np.exp(2.0 * log_scales[i, 2])
        k = 0
        for a in range(3):
            for b in range(a, 3):  # (R S^2 R^T)[a, b]
                cov[i, k] = r[a, 0] * r[b, 0] * s0 + r[a, 1] * r[b, 1] * s1 + r[a, 2] * r[b, 2] * s2
                k += 1
        opac[i] = 1.0 / (1.0 + np.exp(-np.float64(opacity_logits[i])))
    return cov, opac


def prepare_scene(scene: GaussianScene) -> PreparedScene:
    cov, opac = covariances_3d(scene.quats, scene.log_scales, scene.opacity_logits)
    return PreparedScene(scene.means, cov, opac, scene.sh, scene)
