"""7-DoF similarity registration of a re-scan to its baseline (open3d's CPU build).

1. Scale prior: another SfM run has another scale; FPFH features are not scale-invariant, so
   NEW is first brought to BASE's scale by the ratio of the two splats' median Gaussian size
   (both are trained/sampled at the same density per metre of surface) — a prior only; the
   similarity fits below estimate the scale.
2. Global step, no initial guess: FPFH features of the voxel-downsampled Gaussian centres of the
   static structure (walls, floor, ceiling: the opaque Gaussians in no codebook object), mutual
   feature matches, RANSAC (open3d ``registration_ransac_based_on_feature_matching``), a few
   independent trials.
3. Refinement on the static structure: point-to-point ICP with scaling (Umeyama in each step)
   at shrinking correspondence distances, then a point-to-plane ICP with a Tukey robust kernel,
   then a last scaled point-to-point pass; the trial whose refined fit covers most of NEW wins.
4. Quality: the share of NEW's structure within 3 voxels of BASE's (``fitness``), the inlier
   RMSE, and the same share seen from BASE (``overlap_base``); below ``min_overlap`` the scans
   do not overlap and the comparison is refused.
"""

from __future__ import annotations

import time
from dataclasses import dataclass

import numpy as np

from splatscan.compare.params import CompareParams
from splatscan.errors import InputError


@dataclass
class Similarity:
    s: float
    R: np.ndarray  # [3, 3]
    t: np.ndarray  # [3]

    def apply(self, p: np.ndarray) -> np.ndarray:
        return np.asarray(p, np.float64) @ (self.s * self.R).T + self.t

    @property
    def matrix(self) -> np.ndarray:
        m = np.eye(4)
        m[:3, :3] = self.s * self.R
        m[:3, 3] = self.t
        return m

    @classmethod
    def from_matrix(cls, m: np.ndarray) -> "Similarity":
        a = np.asarray(m, np.float64)[:3, :3]
        s = float(np.cbrt(np.linalg.det(a)))
        u, _, vt = np.linalg.svd(a / s)
        r = u @ vt
        if np.linalg.det(r) < 0:
            u[:, -1] *= -1
            r = u @ vt
        return cls(s, r, np.asarray(m, np.float64)[:3, 3].copy())

    @classmethod
    def identity(cls) -> "Similarity":
        return cls(1.0, np.eye(3), np.zeros(3))


def static_points(gaussians, excluded: np.ndarray | None, min_opacity: float = 0.5) -> np.ndarray:
    """Centres of the opaque Gaussians that belong to no object [M, 3]."""
    keep = gaussians.opacities > min_opacity
    if excluded is not None and len(excluded):
        keep[excluded[excluded < len(keep)]] = False
    return np.asarray(gaussians.means[keep], np.float64)


def median_size(gaussians, min_opacity: float = 0.5) -> float:
    """Median of each opaque Gaussian's largest scale (a per-splat length unit)."""
    keep = gaussians.opacities > min_opacity
    return float(np.median(np.exp(gaussians.log_scales[keep]).max(axis=1)))


def _cloud(points: np.ndarray):
    import open3d as o3d

    pc = o3d.geometry.PointCloud()
    pc.points = o3d.utility.Vector3dVector(np.ascontiguousarray(points, np.float64))
    return pc


def _fpfh(pc, voxel: float):
    import open3d as o3d

    down = pc.voxel_down_sample(voxel)
    down.estimate_normals(o3d.geometry.KDTreeSearchParamHybrid(radius=2.5 * voxel, max_nn=30))
    feat = o3d.pipelines.registration.compute_fpfh_feature(
        down, o3d.geometry.KDTreeSearchParamHybrid(radius=5.0 * voxel, max_nn=100))
    return down, feat


def _icp_similarity(src, dst, init: np.ndarray, dists: list[float], iters: int = 40) -> np.ndarray:
    import open3d as o3d

    reg = o3d.pipelines.registration
    m = init
    for d in dists:
        res = reg.registration_icp(src, dst, d, m, reg.TransformationEstimationPointToPoint(with_scaling=True),
                                   reg.ICPConvergenceCriteria(relative_fitness=1e-7, relative_rmse=1e-7,
                                                              max_iteration=iters))
        m = res.transformation
    return m


def _icp_plane(src, dst, init: np.ndarray, dist: float, voxel: float) -> np.ndarray:
    """Rigid point-to-plane ICP with a Tukey kernel, applied around the current scale."""
    import open3d as o3d

    reg = o3d.pipelines.registration
    sim = Similarity.from_matrix(init)
    pts = np.asarray(src.points) * sim.s  # scale fixed here; rigid refinement after it
    scaled = _cloud(pts)
    if not dst.has_normals():
        dst.estimate_normals(o3d.geometry.KDTreeSearchParamHybrid(radius=3 * voxel, max_nn=30))
    rigid0 = np.eye(4)
    rigid0[:3, :3] = sim.R
    rigid0[:3, 3] = sim.t
    res = reg.registration_icp(scaled, dst, dist, rigid0,
                               reg.TransformationEstimationPointToPlane(reg.TukeyLoss(k=dist / 2)),
                               reg.ICPConvergenceCriteria(relative_fitness=1e-7, relative_rmse=1e-7,
                                                          max_iteration=40))
    out = np.eye(4)
    out[:3, :3] = sim.s * res.transformation[:3, :3]
    out[:3, 3] = res.transformation[:3, 3]
    return out


def _quality(src_pts: np.ndarray, dst_tree, dst_pts: np.ndarray, src_tree, sim: Similarity, radius: float) -> dict:
    moved = sim.apply(src_pts)
    d, _ = dst_tree.query(moved, k=1, distance_upper_bound=radius)
    inl = np.isfinite(d)
    back = np.linalg.inv(sim.matrix)
    dst_in_src = dst_pts @ back[:3, :3].T + back[:3, 3]
    d2, _ = src_tree.query(dst_in_src, k=1, distance_upper_bound=radius / max(sim.s, 1e-9))
    return {"fitness": float(inl.mean()) if len(inl) else 0.0,
            "inlier_rmse": float(np.sqrt(np.mean(d[inl] ** 2))) if inl.any() else float("inf"),
            "overlap_base": float(np.isfinite(d2).mean()) if len(d2) else 0.0}


def register_similarity(base_pts: np.ndarray, new_pts: np.ndarray, scale_prior: float,
                        params: CompareParams = CompareParams()) -> tuple[Similarity, dict]:
    """The similarity x_base = s·R·x_new + t and its quality figures. ``base_pts``/``new_pts``:
    the static structure's centres; ``scale_prior``: BASE units per NEW unit, roughly."""
    import open3d as o3d
    from scipy.spatial import cKDTree

    reg = o3d.pipelines.registration
    t0 = time.perf_counter()
    if len(base_pts) < 100 or len(new_pts) < 100:
        raise InputError(f"too little static structure to register (base {len(base_pts)}, new {len(new_pts)} "
                         "points in no object): are both results of a whole capture?")
    extent = float(np.linalg.norm(np.percentile(base_pts, 98, axis=0) - np.percentile(base_pts, 2, axis=0)))
    voxel = params.voxel or float(np.clip(extent / 120.0, 0.08, 0.3))
    fine = min(params.icp_voxel, voxel / 2)
    centre_new = np.median(new_pts, axis=0)
    pre = Similarity(scale_prior, np.eye(3), -scale_prior * centre_new)  # NEW -> roughly BASE's scale
    new_pre = pre.apply(new_pts)
    base_pc, new_pc = _cloud(base_pts), _cloud(new_pre)
    base_down, base_f = _fpfh(base_pc, voxel)
    new_down, new_f = _fpfh(new_pc, voxel)
    base_fine = base_pc.voxel_down_sample(fine)
    new_fine = new_pc.voxel_down_sample(fine)
    base_fine.estimate_normals(o3d.geometry.KDTreeSearchParamHybrid(radius=3 * fine, max_nn=30))
    timings = {"features": time.perf_counter() - t0}
    bf_pts = np.asarray(base_fine.points)
    nf_pts = np.asarray(new_fine.points)
    base_tree, new_tree = cKDTree(bf_pts), cKDTree(nf_pts)
    radius = 3 * fine
    trials = []
    o3d.utility.random.seed(int(params.seed))
    for k in range(max(1, params.ransac_trials)):
        t1 = time.perf_counter()
        ransac = reg.registration_ransac_based_on_feature_matching(
            new_down, base_down, new_f, base_f, True, 1.5 * voxel,
            reg.TransformationEstimationPointToPoint(False), 3,
            [reg.CorrespondenceCheckerBasedOnEdgeLength(0.9), reg.CorrespondenceCheckerBasedOnDistance(1.5 * voxel)],
            reg.RANSACConvergenceCriteria(int(params.ransac_iterations), 0.9999))
        t2 = time.perf_counter()
        m = _icp_similarity(new_down, base_down, ransac.transformation, [3 * voxel, 1.5 * voxel], iters=30)
        m = _icp_similarity(new_fine, base_fine, m, [3 * fine], iters=30)
        m = _icp_plane(new_fine, base_fine, m, 2 * fine, fine)
        m = _icp_similarity(new_fine, base_fine, m, [1.5 * fine], iters=30)
        sim = Similarity.from_matrix(m)
        q = _quality(nf_pts, base_tree, bf_pts, new_tree, sim, radius)
        trials.append((q["fitness"], k, sim, q, ransac.fitness, t2 - t1, time.perf_counter() - t2))
        if q["fitness"] > 0.9:  # converged on the structure: no need for another trial
            break
    trials.sort(key=lambda x: -x[0])
    fit, k, sim, q, ransac_fitness, t_ransac, t_icp = trials[0]
    total = Similarity.from_matrix(sim.matrix @ pre.matrix)
    quality = {"method": "fpfh-ransac + scaled point-to-point / robust point-to-plane ICP (open3d)",
               "fitness": round(q["fitness"], 4), "overlap_base": round(q["overlap_base"], 4),
               "inlier_rmse": round(q["inlier_rmse"], 5), "inlier_radius": round(radius, 4),
               "ransac_fitness": round(float(ransac_fitness), 4), "trials": len(trials), "best_trial": k,
               "trial_fitness": [round(t[0], 4) for t in sorted(trials, key=lambda x: x[1])],
               "voxel": round(voxel, 4), "icp_voxel": round(fine, 4), "scale_prior": round(float(scale_prior), 5),
               "points": {"base": int(len(base_pts)), "new": int(len(new_pts))},
               "timings_s": {"features": round(timings["features"], 3), "ransac": round(t_ransac, 3),
                             "icp": round(t_icp, 3), "total": round(time.perf_counter() - t0, 3)}}
    if q["fitness"] < params.min_overlap:
        raise InputError(
            f"the two scans do not overlap: after the best alignment only {q['fitness']:.0%} of the new scan's "
            f"structure lies within {radius:.2f} of the baseline's (at least {params.min_overlap:.0%} needed; "
            f"{len(trials)} RANSAC trials). Are they captures of the same building and floor?")
    return total, quality
