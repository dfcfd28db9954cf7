"""3D Gaussians sampled on the scene's surfaces, plus floaters, as a trained 3DGS would hold.

Surface Gaussians sit on a jittered grid over every primitive face that faces free space (a
face hidden inside another primitive or behind a wall gets none). They are flat discs aligned
with the face (two tangent scales ~0.6 x spacing, normal scale a tenth of that), coloured by
the same shading and texture as the rendered images, with high opacity. Floaters are small,
low-opacity, isotropic Gaussians in the free space, denser in front of windows (where real
3DGS reconstructions put them to explain view-dependent glare).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy.spatial.transform import Rotation

from splatscan.scene import GaussianScene
from splatscan.synthetic.raycast import CYLINDER


@dataclass(frozen=True)
class GaussianConfig:
    spacing: float = 0.02  # metres between surface samples
    flatness: float = 0.1  # normal scale / tangent scale
    floater_fraction: float = 0.02  # floaters per surface Gaussian
    window_floater_share: float = 0.5  # share of floaters placed in front of windows
    sh_degree: int = 3  # INRIA exporters write degree 3; higher bands are zero here


def _face_samples(lo, hi, axis, side, spacing, rng):
    """Jittered grid on one box face -> (points [n, 3], normal [3], tangents u, v [3])."""
    a, b = [k for k in range(3) if k != axis]
    nu = max(1, int(np.ceil((hi[a] - lo[a]) / spacing)))
    nv = max(1, int(np.ceil((hi[b] - lo[b]) / spacing)))
    gu, gv = np.meshgrid((np.arange(nu) + 0.5) / nu, (np.arange(nv) + 0.5) / nv, indexing="ij")
    gu = (gu.ravel() + rng.uniform(-0.35, 0.35, gu.size) / nu).clip(0, 1)
    gv = (gv.ravel() + rng.uniform(-0.35, 0.35, gv.size) / nv).clip(0, 1)
    pts = np.empty((gu.size, 3))
    pts[:, a] = lo[a] + gu * (hi[a] - lo[a])
    pts[:, b] = lo[b] + gv * (hi[b] - lo[b])
    pts[:, axis] = hi[axis] if side else lo[axis]
    n = np.zeros(3)
    n[axis] = 1.0 if side else -1.0
    u = np.zeros(3)
    u[a] = 1.0
    v = np.cross(n, u)
    return pts, np.broadcast_to(n, pts.shape), np.broadcast_to(u, pts.shape), np.broadcast_to(v, pts.shape)


def _cylinder_samples(lo, hi, spacing, rng):
    cx, cy = 0.5 * (lo[0] + hi[0]), 0.5 * (lo[1] + hi[1])
    r = 0.5 * (hi[0] - lo[0])
    nt = max(6, int(np.ceil(2 * np.pi * r / spacing)))
    nz = max(1, int(np.ceil((hi[2] - lo[2]) / spacing)))
    th, zz = np.meshgrid((np.arange(nt) + rng.uniform(0, 1)) / nt * 2 * np.pi,
                         lo[2] + (np.arange(nz) + 0.5) / nz * (hi[2] - lo[2]), indexing="ij")
    th, zz = th.ravel(), zz.ravel()
    n = np.stack([np.cos(th), np.sin(th), np.zeros_like(th)], axis=1)
    side = np.stack([cx + r * n[:, 0], cy + r * n[:, 1], zz], axis=1)
    up = np.tile([0.0, 0.0, 1.0], (len(th), 1))
    out = [(side, n, up, np.cross(n, up))]
    k = max(1, int(np.ceil(2 * r / spacing)))
    g = (np.arange(k) + 0.5) / k * 2 - 1
    gx, gy = np.meshgrid(g, g, indexing="ij")
    keep = gx ** 2 + gy ** 2 <= 1
    disc = np.stack([cx + r * gx[keep], cy + r * gy[keep]], axis=1)
    for z, s in ((lo[2], -1.0), (hi[2], 1.0)):
        pts = np.concatenate([disc, np.full((len(disc), 1), z)], axis=1)
        nn = np.tile([0.0, 0.0, s], (len(pts), 1))
        uu = np.tile([1.0, 0.0, 0.0], (len(pts), 1))
        out.append((pts, nn, uu, np.cross(nn, uu)))
    return out


def sample_gaussians(scene, cfg: GaussianConfig, rng: np.random.Generator) -> tuple[GaussianScene, np.ndarray]:
    """(GaussianScene, object id per Gaussian [N] int32 with -1 for none)."""
    caster, plan = scene.caster, scene.plan
    pts_l, n_l, u_l, v_l, prim_l = [], [], [], [], []
    for p, row in enumerate(caster.prims):
        lo, hi = row[1:4], row[4:7]
        if int(row[0]) == CYLINDER:
            parts = _cylinder_samples(lo, hi, cfg.spacing, rng)
        else:
            parts = [_face_samples(lo, hi, axis, side, cfg.spacing, rng) for axis in range(3) for side in (0, 1)]
        for pts, n, u, v in parts:
            pts_l.append(pts)
            n_l.append(np.asarray(n))
            u_l.append(np.asarray(u))
            v_l.append(np.asarray(v))
            prim_l.append(np.full(len(pts), p, np.int64))
    pts = np.concatenate(pts_l)  # [N0, 3]
    nrm = np.concatenate(n_l)
    tu = np.concatenate(u_l)
    tv = np.concatenate(v_l)
    prim = np.concatenate(prim_l)
    probe = pts + nrm * 0.004
    keep = plan.is_free(probe) & ~caster.inside(probe, prim)
    pts, nrm, tu, tv, prim = pts[keep], nrm[keep], tu[keep], tv[keep], prim[keep]
    n = len(pts)

    colors = caster.shade(caster.prim_mat[prim], pts, nrm)
    colors = np.clip(colors * rng.normal(1.0, 0.03, (n, 1)), 0.0, 1.0)
    s = cfg.spacing * 0.6
    scales = np.stack([np.full(n, s), np.full(n, s), np.full(n, s * cfg.flatness)], axis=1)
    scales *= rng.uniform(0.85, 1.15, (n, 1))
    quats_xyzw = Rotation.from_matrix(np.stack([tu, tv, nrm], axis=2)).as_quat()
    quats = quats_xyzw[:, [3, 0, 1, 2]]
    opac = rng.uniform(0.85, 0.99, n)
    obj = caster.prim_obj[prim].astype(np.int32)

    f_means, f_scales, f_opac, f_cols = _floaters(scene, int(n * cfg.floater_fraction), cfg, rng)
    m = len(f_means)
    means = np.concatenate([pts, f_means])
    all_scales = np.concatenate([scales, f_scales])
    all_quats = np.concatenate([quats, np.tile([1.0, 0, 0, 0], (m, 1))])
    all_opac = np.concatenate([opac, f_opac])
    all_cols = np.concatenate([colors, f_cols])
    gs = GaussianScene.from_activated(means, all_scales, all_quats, all_opac, all_cols, sh_degree=cfg.sh_degree)
    return gs, np.concatenate([obj, np.full(m, -1, np.int32)])


def _floaters(scene, count: int, cfg: GaussianConfig, rng: np.random.Generator):
    plan = scene.plan
    windows = [o for o in scene.objects if o.label == "window"]
    n_win = int(count * cfg.window_floater_share) if windows else 0
    parts: list[np.ndarray] = []
    r = np.asarray(plan.rects)
    lo = np.r_[r[:, :2].min(axis=0), 0.1]
    hi = np.r_[r[:, 2:].max(axis=0), plan.height - 0.1]
    need = count - n_win
    while need > 0:
        cand = rng.uniform(lo, hi, (need * 3 + 16, 3))
        cand = cand[plan.is_free(cand)][:need]
        parts.append(cand)
        need -= len(cand)
    prims = scene.caster.prims
    for _k in range(n_win):
        w = windows[rng.integers(len(windows))]
        box = prims[w.prims]
        wlo, whi = box[:, 1:4].min(axis=0), box[:, 4:7].max(axis=0)
        c = rng.uniform(wlo, whi)
        parts.append((c + rng.normal(0, 0.35, 3))[None])
    pts = np.concatenate(parts) if parts else np.zeros((0, 3))
    pts = pts[plan.is_free(pts)] if len(pts) else pts
    pts = pts[~scene.caster.inside(pts, np.full(len(pts), -1))] if len(pts) else pts
    m = len(pts)
    scales = np.repeat(rng.uniform(0.01, 0.06, (m, 1)), 3, axis=1)
    opac = rng.uniform(0.03, 0.25, m)
    cols = np.clip(rng.uniform(0.5, 1.0, (m, 1)) * np.array([[0.95, 0.97, 1.0]]), 0, 1)
    return pts, scales, opac, cols
