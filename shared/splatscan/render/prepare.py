"""View-independent preprocessing shared by every view of a scene: activated opacities and the
3D covariances Sigma = R S^2 R^T (INRIA computeCov3D), computed once per scene."""

from __future__ import annotations

from dataclasses import dataclass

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


@nb.njit(parallel=True, cache=True)
def _cov3d(quats, log_scales, opacity_logits):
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
    cov, opac = _cov3d(scene.quats, scene.log_scales, scene.opacity_logits)
    return PreparedScene(scene.means, cov, opac, scene.sh, scene)
