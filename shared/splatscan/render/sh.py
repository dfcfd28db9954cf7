"""Spherical-harmonic colour with the INRIA conventions (``utils/sh_utils.py`` eval_sh,
``forward.cu`` computeColorFromSH): colour = max(sum_k c_k Y_k(d) + 0.5, 0), d the unit vector
from the camera centre to the Gaussian mean."""

from __future__ import annotations

import numpy as np

C0 = 0.28209479177387814
C1 = 0.4886025119029199
C2 = (1.0925484305920792, -1.0925484305920792, 0.31539156525252005, -1.0925484305920792,
      0.5462742152960396)
C3 = (-0.5900435899266435, 2.890611442640554, -0.4570457994644658, 0.3731763325901154,
      -0.4570457994644658, 1.445305721320277, -0.5900435899266435)


def sh_basis(dirs, degree: int, xp=np):
    """Real SH basis [..., (degree+1)^2] at unit directions [..., 3] (numpy or torch via ``xp``)."""
    x, y, z = dirs[..., 0], dirs[..., 1], dirs[..., 2]
    out = [xp.ones_like(x) * C0]
    if degree >= 1:
        out += [-C1 * y, C1 * z, -C1 * x]
    if degree >= 2:
        xx, yy, zz, xy, yz, xz = x * x, y * y, z * z, x * y, y * z, x * z
        out += [C2[0] * xy, C2[1] * yz, C2[2] * (2 * zz - xx - yy), C2[3] * xz, C2[4] * (xx - yy)]
    if degree >= 3:
        out += [C3[0] * y * (3 * xx - yy), C3[1] * xy * z, C3[2] * y * (4 * zz - xx - yy),
                C3[3] * z * (2 * zz - 3 * xx - 3 * yy), C3[4] * x * (4 * zz - xx - yy),
                C3[5] * z * (xx - yy), C3[6] * x * (xx - 3 * yy)]
    return xp.stack(out, -1)


def sh_to_rgb(sh, means, campos, degree: int | None = None, xp=np):
    """Colours [N, 3] of Gaussians with SH coefficients sh [N, K, 3] seen from campos [3]."""
    k = sh.shape[1]
    full = int(round(k ** 0.5)) - 1
    degree = full if degree is None else min(degree, full)
    d = means - campos
    if xp is np:
        d = d / np.maximum(np.linalg.norm(d, axis=-1, keepdims=True), 1e-12)
    else:
        d = d / d.norm(dim=-1, keepdim=True).clamp_min(1e-12)
    basis = sh_basis(d, degree, xp)  # [N, (degree+1)^2]
    n_k = (degree + 1) ** 2
    rgb = (basis[:, :n_k, None] * sh[:, :n_k, :]).sum(1) + 0.5
    return xp.maximum(rgb, 0.0) if xp is np else rgb.clamp_min(0.0)
