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
from types import ModuleType
from typing import TYPE_CHECKING, Any, TypedDict

import numpy as np
import numpy.typing as npt

from splatscan.compare.params import CompareParams
from splatscan.errors import InputError

if TYPE_CHECKING:
    from scipy.spatial import cKDTree

    from splatscan.scene.gaussians import GaussianScene

F64 = npt.NDArray[np.float64]
PointCloud = Any  # open3d.geometry.PointCloud (open3d has no type information)
Feature = Any  # open3d.pipelines.registration.Feature


@dataclass
class Similarity:
    s: float
    R: F64  # [3, 3]
    t: F64  # [3]

    def apply(self, p: npt.ArrayLike) -> F64:
        out: F64 = np.asarray(p, np.float64) @ (self.s * self.R).T + self.t
        return out

    @property
    def matrix(self) -> F64:
        m = np.eye(4)
        m[:3, :3] = self.s * self.R
        m[:3, 3] = self.t
        return m

    @classmethod
    def from_matrix(cls, m: npt.ArrayLike) -> Similarity:
        a = np.asarray(m, np.float64)[:3, :3]
        s = float(np.cbrt(np.linalg.det(a)))
        u, _, vt = np.linalg.svd(a / s)
        r = u @ vt
        if np.linalg.det(r) < 0:
            u[:, -1] *= -1
            r = u @ vt
        return cls(s, r, np.asarray(m, np.float64)[:3, 3].copy())

    @classmethod
    def identity(cls) -> Similarity:
        return cls(1.0, np.eye(3), np.zeros(3))


def static_points(gaussians: GaussianScene, excluded: npt.NDArray[np.integer[Any]] | None,
                  min_opacity: float = 0.5) -> F64:
    """Centres of the opaque Gaussians that belong to no object [M, 3]."""
    keep = gaussians.opacities > min_opacity
    if excluded is not None and len(excluded):
        keep[excluded[excluded < len(keep)]] = False
    return np.asarray(gaussians.means[keep], np.float64)


def median_size(gaussians: GaussianScene, min_opacity: float = 0.5) -> float:
    """Median of each opaque Gaussian's largest scale (a per-splat length unit)."""
    keep = gaussians.opacities > min_opacity
    return float(np.median(np.exp(gaussians.log_scales[keep]).max(axis=1)))


def _open3d() -> ModuleType:
    """open3d, or a message saying what is missing (its CPU wheel loads libusb-1.0 at import)."""
    try:
        import open3d
    except (ImportError, OSError) as exc:
        hint = (" (Debian/Ubuntu: apt-get install libusb-1.0-0)" if "libusb" in str(exc) else "")
        raise RuntimeError(f"the comparison's registration needs open3d, which does not load here: {exc}{hint}") \
            from exc
    return open3d


def _cloud(points: npt.ArrayLike) -> PointCloud:
    o3d = _open3d()

    pc = o3d.geometry.PointCloud()
    pc.points = o3d.utility.Vector3dVector(np.ascontiguousarray(points, np.float64))
    return pc


def _fpfh(pc: PointCloud, voxel: float) -> tuple[PointCloud, Feature]:
    o3d = _open3d()

    down = pc.voxel_down_sample(voxel)
    down.estimate_normals(o3d.geometry.KDTreeSearchParamHybrid(radius=2.5 * voxel, max_nn=30))
    feat = o3d.pipelines.registration.compute_fpfh_feature(
        down, o3d.geometry.KDTreeSearchParamHybrid(radius=5.0 * voxel, max_nn=100))
    return down, feat


def _icp_similarity(src: PointCloud, dst: PointCloud, init: F64, dists: list[float], iters: int = 30) -> F64:
    o3d = _open3d()

    reg = o3d.pipelines.registration
    m = init
    for d in dists:
        res = reg.registration_icp(src, dst, d, m, reg.TransformationEstimationPointToPoint(with_scaling=True),
                                   reg.ICPConvergenceCriteria(relative_fitness=1e-6, relative_rmse=1e-6,
                                                              max_iteration=iters))
        m = res.transformation
    return m


def _icp_plane(src: PointCloud, dst: PointCloud, init: F64, dist: float, iters: int = 30) -> F64:
    """Rigid point-to-plane ICP with a Tukey kernel, applied around the current scale (``dst``
    has normals)."""
    o3d = _open3d()

    reg = o3d.pipelines.registration
    sim = Similarity.from_matrix(init)
    scaled = _cloud(np.asarray(src.points) * sim.s)  # scale fixed here; rigid refinement after it
    rigid0 = np.eye(4)
    rigid0[:3, :3] = sim.R
    rigid0[:3, 3] = sim.t
    res = reg.registration_icp(scaled, dst, dist, rigid0,
                               reg.TransformationEstimationPointToPlane(reg.TukeyLoss(k=dist / 2)),
                               reg.ICPConvergenceCriteria(relative_fitness=1e-6, relative_rmse=1e-6,
                                                          max_iteration=iters))
    out = np.eye(4)
    out[:3, :3] = sim.s * res.transformation[:3, :3]
    out[:3, 3] = res.transformation[:3, 3]
    return out


def _sample(pc: PointCloud, n: int, seed: int) -> PointCloud:
    """At most ``n`` points of a cloud, a fixed random subset (the fine passes need no more)."""
    pts = np.asarray(pc.points)
    if len(pts) <= n:
        return pc
    pick = np.sort(np.random.default_rng(seed).choice(len(pts), size=n, replace=False))
    return _cloud(pts[pick])


class Quality(TypedDict):
    """How well a similarity lays NEW's structure on BASE's (``_quality``)."""

    fitness: float  # share of NEW's points within the radius of BASE's
    inlier_rmse: float  # of those points' distances
    overlap_base: float  # share of BASE's points within the radius of NEW's


def _quality(src_pts: F64, dst_tree: cKDTree, dst_pts: F64, src_tree: cKDTree, sim: Similarity,
             radius: float) -> Quality:
    moved = sim.apply(src_pts)
    d, _ = dst_tree.query(moved, k=1, distance_upper_bound=radius)
    inl = np.isfinite(d)
    back = np.linalg.inv(sim.matrix)
    dst_in_src = dst_pts @ back[:3, :3].T + back[:3, 3]
    d2, _ = src_tree.query(dst_in_src, k=1, distance_upper_bound=radius / max(sim.s, 1e-9))
    return {"fitness": float(inl.mean()) if len(inl) else 0.0,
            "inlier_rmse": float(np.sqrt(np.mean(d[inl] ** 2))) if inl.any() else float("inf"),
            "overlap_base": float(np.isfinite(d2).mean()) if len(d2) else 0.0}


def _angle_deg(a: F64, b: F64) -> float:
    return float(np.degrees(np.arccos(np.clip((np.trace(a @ b.T) - 1) / 2, -1.0, 1.0))))


@dataclass
class _Grids:
    """Both scans' static structure on the registration's grids (NEW brought to BASE's scale by
    ``pre``): the coarse grid (``voxel``) with its FPFH features, the middle one (``mid``), the
    fine one (``fine``; BASE's with normals) and what scores and measures a pose on it."""

    voxel: float
    fine: float
    mid: float
    pre: Similarity  # NEW -> roughly BASE's scale
    base_fine: PointCloud
    new_fine: PointCloud
    base_mid: PointCloud
    new_mid: PointCloud
    base_down: PointCloud  # the coarse grid
    new_down: PointCloud
    base_f: Feature
    new_f: Feature
    new_sample: PointCloud  # at most icp_points of NEW's fine grid
    bf_pts: F64  # BASE's fine grid
    nf_pts: F64  # NEW's fine grid
    base_tree: cKDTree
    new_tree: cKDTree
    radius: float  # the inlier radius, 3 fine voxels
    score_pts: F64  # the sample of NEW's fine grid that scores a hypothesis


@dataclass
class _Hypothesis:
    """A distinct pose the RANSAC runs reached."""

    score: float  # share of the score points within the inlier radius of BASE's fine grid
    matrix: F64  # after the middle grid's ICP
    ransac_fitness: float  # of the run that found it first
    runs: int  # runs that reached it
    coarse: F64  # after the coarse grid's ICP (what a later run is compared with)


def _grids(base_pts: F64, new_pts: F64, scale_prior: float, params: CompareParams) -> _Grids:
    """The grids of step 1 below (``register_similarity``); refuses too little structure."""
    o3d = _open3d()
    from scipy.spatial import cKDTree

    if len(base_pts) < 100 or len(new_pts) < 100:
        raise InputError(f"too little static structure to register (base {len(base_pts)}, new {len(new_pts)} "
                         "points in no object): are both results of a whole capture?")
    extent = float(np.linalg.norm(np.percentile(base_pts, 98, axis=0) - np.percentile(base_pts, 2, axis=0)))
    voxel = params.voxel or float(np.clip(extent / 50.0, 0.15, 0.4))
    fine = min(params.icp_voxel, voxel / 3)
    mid = 2 * fine
    centre_new = np.median(new_pts, axis=0)
    pre = Similarity(scale_prior, np.eye(3), -scale_prior * centre_new)  # NEW -> roughly BASE's scale
    base_fine = _cloud(base_pts).voxel_down_sample(fine)
    new_fine = _cloud(pre.apply(new_pts)).voxel_down_sample(fine)
    base_mid, new_mid = base_fine.voxel_down_sample(mid), new_fine.voxel_down_sample(mid)
    base_down, base_f = _fpfh(base_fine, voxel)
    new_down, new_f = _fpfh(new_fine, voxel)
    base_fine.estimate_normals(o3d.geometry.KDTreeSearchParamHybrid(radius=3 * fine, max_nn=30))
    new_sample = _sample(new_fine, int(params.icp_points), params.seed)
    bf_pts = np.asarray(base_fine.points)
    nf_pts = np.asarray(new_fine.points)
    base_tree, new_tree = cKDTree(bf_pts), cKDTree(nf_pts)
    radius = 3 * fine
    score_pts = np.asarray(_sample(new_fine, 5000, params.seed + 1).points)
    return _Grids(voxel, fine, mid, pre, base_fine, new_fine, base_mid, new_mid, base_down, new_down, base_f, new_f,
                  new_sample, bf_pts, nf_pts, base_tree, new_tree, radius, score_pts)


def _hypotheses(g: _Grids, params: CompareParams) -> tuple[list[_Hypothesis], list[float], float]:
    """Step 1 and 2 below (``register_similarity``): the distinct poses, best first, each RANSAC
    run's fitness, and the seconds spent scoring the poses."""
    o3d = _open3d()

    reg = o3d.pipelines.registration
    voxel = g.voxel
    o3d.utility.random.seed(int(params.seed))
    scored: list[_Hypothesis] = []
    runs: list[float] = []
    t_score = 0.0
    for k in range(2 * max(1, params.ransac_trials)):
        ransac = reg.registration_ransac_based_on_feature_matching(
            g.new_down, g.base_down, g.new_f, g.base_f, True, 1.5 * voxel,
            reg.TransformationEstimationPointToPoint(False), 3,
            [reg.CorrespondenceCheckerBasedOnEdgeLength(0.9), reg.CorrespondenceCheckerBasedOnDistance(1.5 * voxel)],
            reg.RANSACConvergenceCriteria(int(params.ransac_iterations), float(params.ransac_confidence)))
        m = _icp_similarity(g.new_down, g.base_down, ransac.transformation, [3 * voxel, 1.5 * voxel])
        runs.append(round(float(ransac.fitness), 4))
        same = _same_pose(m, scored, voxel)
        if same is not None:
            same.runs += 1
        else:
            t4 = time.perf_counter()
            scored.append(_scored_pose(g, m, float(ransac.fitness), 1))
            t_score += time.perf_counter() - t4
        best = max(scored, key=lambda h: h.score)
        # converged: the trials are done and the best pose was reached twice (RANSAC is randomised
        # and multi-threaded: one run can miss the true pose of a nearly symmetric building)
        if k + 1 >= params.ransac_trials and best.runs >= 2:
            break
    t4 = time.perf_counter()
    scored += _half_turns(g, max(scored, key=lambda h: h.score), scored)
    t_score += time.perf_counter() - t4
    scored.sort(key=lambda x: -x.score)
    return scored, runs, t_score


def _half_turns(g: _Grids, best: _Hypothesis, scored: list[_Hypothesis]) -> list[_Hypothesis]:
    """The best pose turned half a turn about each principal axis of NEW's coarse structure
    (through its centre), each refined and scored like a RANSAC pose: a building that fits itself
    turned end for end (a ring corridor) can send every RANSAC run to the turned pose, and only
    the fine grid's score tells the two apart. Poses already among ``scored`` are left out;
    ``runs`` 0 marks them in the quality figures."""
    pts = np.asarray(g.new_down.points, np.float64)
    if len(pts) < 3:
        return []
    centre = pts.mean(axis=0)
    _, _, axes = np.linalg.svd(pts - centre, full_matrices=False)
    out: list[_Hypothesis] = []
    for axis in axes:
        turn = np.eye(4)
        turn[:3, :3] = 2.0 * np.outer(axis, axis) - np.eye(3)  # 180 degrees about ``axis``
        turn[:3, 3] = centre - turn[:3, :3] @ centre
        m = _icp_similarity(g.new_down, g.base_down, best.coarse @ turn, [3 * g.voxel, 1.5 * g.voxel])
        if _same_pose(m, [*scored, *out], g.voxel) is None:
            out.append(_scored_pose(g, m, best.ransac_fitness, 0))
    return out


def _same_pose(coarse: F64, poses: list[_Hypothesis], voxel: float) -> _Hypothesis | None:
    """The pose of ``poses`` that ``coarse`` (after the coarse grid's ICP) reached again: within
    5 degrees and two coarse voxels; None when it is a new one."""
    sim = Similarity.from_matrix(coarse)
    return next((h for h in poses if _angle_deg(sim.R, Similarity.from_matrix(h.coarse).R) < 5
                 and np.linalg.norm(sim.t - h.coarse[:3, 3]) < 2 * voxel), None)


def _scored_pose(g: _Grids, coarse: F64, ransac_fitness: float, runs: int) -> _Hypothesis:
    """A new pose refined on the middle grid and scored: the share of the score points within
    the inlier radius of BASE's fine grid."""
    mm = _icp_similarity(g.new_mid, g.base_mid, coarse, [3 * g.mid, 1.5 * g.mid])
    d, _ = g.base_tree.query(Similarity.from_matrix(mm).apply(g.score_pts), k=1, distance_upper_bound=g.radius)
    return _Hypothesis(float(np.isfinite(d).mean()), mm, ransac_fitness, runs, coarse)


def _quality_doc(g: _Grids, q: Quality, best: _Hypothesis, scored: list[_Hypothesis], runs: list[float],
                 scale_prior: float, base_pts: F64, new_pts: F64) -> dict[str, Any]:
    """The registration's quality figures (the timings are added by ``register_similarity``)."""
    return {"method": "fpfh-ransac hypotheses scored at a fine grid + coarse-to-fine scaled point-to-point / "
                      "robust point-to-plane ICP (open3d)",
            "fitness": round(q["fitness"], 4), "overlap_base": round(q["overlap_base"], 4),
            "inlier_rmse": round(q["inlier_rmse"], 5), "inlier_radius": round(g.radius, 4),
            "ransac_fitness": round(float(best.ransac_fitness), 4), "trials": len(runs),
            "ransac_runs_fitness": runs, "hypotheses": [round(x.score, 4) for x in scored],
            "hypothesis_runs": [int(x.runs) for x in scored],
            "voxel": round(g.voxel, 4), "icp_voxel": round(g.fine, 4), "mid_voxel": round(g.mid, 4),
            "scale_prior": round(float(scale_prior), 5),
            "points": {"base": int(len(base_pts)), "new": int(len(new_pts)),
                       "base_fine": int(len(g.bf_pts)), "new_fine": int(len(g.nf_pts)),
                       "base_coarse": int(len(g.base_down.points)), "new_coarse": int(len(g.new_down.points)),
                       "new_icp": int(len(g.new_sample.points))}}


def register_similarity(base_pts: F64, new_pts: F64, scale_prior: float,
                        params: CompareParams | None = None) -> tuple[Similarity, dict[str, Any]]:
    """The similarity x_base = s·R·x_new + t and its quality figures. ``base_pts``/``new_pts``:
    the static structure's centres; ``scale_prior``: BASE units per NEW unit, roughly.

    Coarse to fine, each level on a voxel grid of the one below it:
    1. hypotheses: RANSAC runs on the FPFH features of the coarse grid (``voxel``), each followed
       by a scaled ICP on that grid; runs that land on the same pose count once; at least
       ``ransac_trials`` runs, and on (at most twice as many) until the best pose was reached
       twice. Buildings are often nearly symmetric (a corridor turned end for end fits its own
       walls at the coarse grid almost as well), so no run is trusted on its own; the best pose
       turned half a turn about each principal axis of NEW's structure joins them (every run can
       land on the turned pose of a ring corridor);
    2. each distinct hypothesis: a scaled ICP on the middle grid (2 x icp_voxel), scored by the
       share of a sample of NEW's fine grid within 3 fine voxels of BASE's (where the symmetric
       impostors fall apart);
    3. the best one: a robust point-to-plane ICP and a last scaled pass with at most
       ``icp_points`` of NEW's fine grid against all of BASE's."""
    params = params or CompareParams()
    t0 = time.perf_counter()
    g = _grids(base_pts, new_pts, scale_prior, params)
    t_features = time.perf_counter() - t0

    t1 = time.perf_counter()
    scored, runs, t_score = _hypotheses(g, params)
    t2 = time.perf_counter() - t_score
    t3 = time.perf_counter()
    best = scored[0]
    m = _icp_plane(g.new_sample, g.base_fine, best.matrix, 2 * g.fine)
    m = _icp_similarity(g.new_sample, g.base_fine, m, [1.5 * g.fine])
    sim = Similarity.from_matrix(m)
    q = _quality(g.nf_pts, g.base_tree, g.bf_pts, g.new_tree, sim, g.radius)
    total = Similarity.from_matrix(sim.matrix @ g.pre.matrix)
    quality = _quality_doc(g, q, best, scored, runs, scale_prior, base_pts, new_pts)
    quality["timings_s"] = {"features": round(t_features, 3), "ransac": round(t2 - t1, 3),
                            "hypotheses": round(t_score, 3), "icp": round(time.perf_counter() - t3, 3),
                            "total": round(time.perf_counter() - t0, 3)}
    if q["fitness"] < params.min_overlap:
        raise InputError(
            f"the two scans do not overlap: after the best alignment only {q['fitness']:.0%} of the new scan's "
            f"structure lies within {g.radius:.2f} of the baseline's (at least {params.min_overlap:.0%} needed; "
            f"{len(runs)} RANSAC runs, {len(scored)} distinct poses). Are they captures of the same building "
            "and floor?")
    return total, quality
