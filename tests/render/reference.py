"""A slow, obviously-correct per-pixel 3DGS compositor in float64, written from the INRIA /
Luiten rules (gaga.md §5, §6, §8) independently of splatscan.render's kernels. Tests and the
benchmark compare every backend against it."""

from __future__ import annotations

import numpy as np
from scipy.spatial.transform import Rotation

from splatscan.render.config import DEFAULT_CONFIG, RasterConfig
from splatscan.render.sh import sh_to_rgb
from splatscan.scene import Camera, GaussianScene


def project_reference(scene: GaussianScene, cam: Camera, cfg: RasterConfig = DEFAULT_CONFIG):
    """-> dict of float64 per-Gaussian arrays: z, uv [N, 2], conic [N, 2, 2], radius, visible."""
    q = scene.quats.astype(np.float64)
    rot = Rotation.from_quat(q[:, [1, 2, 3, 0]]).as_matrix()  # scipy wants x y z w; normalises
    s2 = np.exp(2.0 * scene.log_scales.astype(np.float64))
    sigma = np.einsum("nij,nj,nkj->nik", rot, s2, rot)  # R diag(s^2) R^T
    Rc = np.asarray(cam.R, np.float64)
    pv = scene.means.astype(np.float64) @ Rc.T + np.asarray(cam.t, np.float64)
    z = pv[:, 2]
    visible = z > cfg.near
    zs = np.where(visible, z, 1.0)
    limx = cfg.jacobian_clamp * cam.width / (2 * cam.fx)
    limy = cfg.jacobian_clamp * cam.height / (2 * cam.fy)
    tx = np.clip(pv[:, 0] / zs, -limx, limx) * zs
    ty = np.clip(pv[:, 1] / zs, -limy, limy) * zs
    J = np.zeros((len(z), 2, 3))
    J[:, 0, 0] = cam.fx / zs
    J[:, 0, 2] = -cam.fx * tx / zs**2
    J[:, 1, 1] = cam.fy / zs
    J[:, 1, 2] = -cam.fy * ty / zs**2
    T = J @ Rc
    cov2 = T @ sigma @ T.transpose(0, 2, 1) + cfg.lowpass * np.eye(2)
    det = np.linalg.det(cov2)
    visible &= det > 0
    conic = np.linalg.inv(np.where(visible[:, None, None], cov2, np.eye(2)))
    mid = 0.5 * (cov2[:, 0, 0] + cov2[:, 1, 1])
    lam = mid + np.sqrt(np.maximum(0.1, mid**2 - det))  # INRIA's larger-eigenvalue formula
    radius = np.ceil(cfg.sigma_extent * np.sqrt(lam))
    uv = np.stack([cam.fx * pv[:, 0] / zs + cam.cx, cam.fy * pv[:, 1] / zs + cam.cy], 1)
    return {"z": z, "uv": uv, "conic": conic, "radius": radius, "visible": visible}


def render_reference(scene: GaussianScene, cam: Camera, cfg: RasterConfig = DEFAULT_CONFIG,
                     background=None, pixels: np.ndarray | None = None) -> dict[str, np.ndarray]:
    """Composite every pixel (or only ``pixels`` [P, 2] of (x, y) integer coordinates) with a
    plain Python loop over the depth-sorted Gaussians. Returns rgb, alpha, median_depth,
    expected_depth, median_index, each [H, W(, 3)] (or [P(, 3)] with ``pixels``)."""
    pr = project_reference(scene, cam, cfg)
    colors = sh_to_rgb(scene.sh.astype(np.float64), scene.means.astype(np.float64), cam.center)
    opac = 1.0 / (1.0 + np.exp(-scene.opacity_logits.astype(np.float64)))
    idx = np.flatnonzero(pr["visible"])
    idx = idx[np.argsort(pr["z"][idx].astype(np.float32), kind="stable")]  # front to back
    uv, conic, rad, z = pr["uv"][idx], pr["conic"][idx], pr["radius"][idx], pr["z"][idx]
    op, col = opac[idx], colors[idx]
    if pixels is None:
        ys, xs = np.mgrid[0:cam.height, 0:cam.width]
        pixels = np.stack([xs.ravel(), ys.ravel()], 1)
        shape = (cam.height, cam.width)
    else:
        shape = (len(pixels),)
    bg = np.zeros(3) if background is None else np.asarray(background, np.float64)
    n_pix = len(pixels)
    out_rgb = np.zeros((n_pix, 3))
    out_a = np.zeros(n_pix)
    out_md = np.full(n_pix, np.nan)
    out_ed = np.full(n_pix, np.nan)
    out_mi = np.full(n_pix, -1, np.int64)
    for p, (x, y) in enumerate(pixels):
        d = uv - np.array([x + 0.5, y + 0.5])  # mean minus pixel centre, [M, 2]
        inside = (np.abs(d) <= rad[:, None]).all(1)
        power = -0.5 * np.einsum("mi,mij,mj->m", d, conic, d)
        alpha = np.minimum(cfg.alpha_max, op * np.exp(np.minimum(power, 0.0)))
        ok = inside & (power <= 0) & (alpha >= cfg.alpha_min)
        T, c, wz = 1.0, np.zeros(3), 0.0
        for k in np.flatnonzero(ok):
            a = alpha[k]
            test_T = T * (1.0 - a)
            if test_T < cfg.transmittance_min:
                break
            c += a * T * col[k]
            wz += a * T * z[k]
            if T > cfg.median_transmittance and test_T < cfg.median_transmittance:
                out_md[p] = z[k]
                out_mi[p] = idx[k]
            T = test_T
        out_rgb[p] = c + T * bg
        out_a[p] = 1.0 - T
        if out_a[p] > 0:
            out_ed[p] = wz / out_a[p]
    return {"rgb": out_rgb.reshape(*shape, 3), "alpha": out_a.reshape(shape),
            "median_depth": out_md.reshape(shape), "expected_depth": out_ed.reshape(shape),
            "median_index": out_mi.reshape(shape)}


def random_scene(n: int, seed: int = 0, sh_degree: int = 3) -> tuple[GaussianScene, Camera]:
    """A small hard scene: anisotropic, rotated, overlapping Gaussians, some behind or beside
    the camera, some huge (metres) and some tiny (sub-pixel)."""
    rng = np.random.default_rng(seed)
    means = rng.uniform([-2.0, -1.5, -1.0], [2.0, 1.5, 6.0], (n, 3))  # z < 0.2: behind / culled
    log_s = rng.normal(-2.5, 0.8, (n, 3))
    k = max(1, n // 20)
    log_s[:k] = rng.uniform(-0.5, 0.7, (k, 3))  # huge
    log_s[k:2 * k] = rng.uniform(-8, -6, (k, 3))  # tiny
    log_s[2 * k:3 * k, 2] -= 3.0  # flat discs
    quats = rng.normal(size=(n, 4))
    opac = rng.normal(0.5, 2.0, n)
    sh = rng.normal(0, 0.6, (n, (sh_degree + 1) ** 2, 3))
    sh[:, 1:] *= 0.3
    scene = GaussianScene(means, quats, log_s, opac, sh)
    cam = Camera("rand", 40, 32, 30.0, 31.0, 19.3, 16.6, np.eye(3), np.zeros(3))
    return scene, cam


def rotated_camera(cam: Camera, seed: int) -> Camera:
    rng = np.random.default_rng(seed)
    R = Rotation.from_rotvec(rng.normal(0, 0.15, 3)).as_matrix()
    c = rng.normal(0, 0.2, 3)  # camera centre
    return cam.with_pose(R, -R @ c)
