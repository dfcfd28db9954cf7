"""Similarity alignment (Umeyama 1991) of estimated cameras to reference poses, and the
rotation / position errors after it."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np


@dataclass(frozen=True)
class Sim3:
    """x_ref = scale * R @ x_est + t."""

    scale: float
    R: np.ndarray  # [3, 3]
    t: np.ndarray  # [3]

    def apply(self, points: np.ndarray) -> np.ndarray:  # [N, 3] -> [N, 3]
        return self.scale * np.asarray(points, np.float64) @ self.R.T + self.t


def umeyama(src: np.ndarray, dst: np.ndarray, with_scale: bool = True) -> Sim3:
    """The similarity minimising sum |dst - (s R src + t)|^2. src, dst: [N, 3], N >= 3."""
    src = np.asarray(src, np.float64)
    dst = np.asarray(dst, np.float64)
    if src.shape != dst.shape or src.ndim != 2 or src.shape[1] != 3 or len(src) < 3:
        raise ValueError(f"umeyama needs two [N>=3, 3] arrays, got {src.shape} and {dst.shape}")
    mu_s, mu_d = src.mean(0), dst.mean(0)
    xs, xd = src - mu_s, dst - mu_d
    cov = xd.T @ xs / len(src)
    U, D, Vt = np.linalg.svd(cov)
    S = np.eye(3)
    if np.linalg.det(U) * np.linalg.det(Vt) < 0:
        S[2, 2] = -1
    R = U @ S @ Vt
    var_s = (xs ** 2).sum() / len(src)
    scale = float(np.trace(np.diag(D) @ S) / var_s) if with_scale else 1.0
    return Sim3(scale, R, mu_d - scale * R @ mu_s)


def rotation_angle_deg(Ra: np.ndarray, Rb: np.ndarray) -> np.ndarray:
    """Angle of Ra @ Rb^T, for [..., 3, 3] stacks."""
    rel = np.einsum("...ij,...kj->...ik", Ra, Rb)
    cos = (np.trace(rel, axis1=-2, axis2=-1) - 1.0) / 2.0
    return np.degrees(np.arccos(np.clip(cos, -1.0, 1.0)))


def pose_errors(est_R: np.ndarray, est_C: np.ndarray, ref_R: np.ndarray, ref_C: np.ndarray,
                trajectory_length: float | None = None) -> dict:
    """Errors of estimated world-to-camera rotations est_R [N, 3, 3] and centres est_C [N, 3]
    against reference ones after the Umeyama similarity of the centres; position errors
    also relative to ``trajectory_length`` (reference units) when given."""
    sim = umeyama(est_C, ref_C)
    # x_cam = R_est x_est = R_est R^T (x_ref - t) / s: the estimate's rotation in the ref frame
    R_aligned = np.einsum("nij,kj->nik", np.asarray(est_R, np.float64), sim.R)
    rot_err = rotation_angle_deg(R_aligned, np.asarray(ref_R, np.float64))
    pos_err = np.linalg.norm(sim.apply(est_C) - np.asarray(ref_C, np.float64), axis=1)
    # diagnostic: the best global rotation from the orientations alone (near-straight paths
    # leave the roll about the path poorly fixed by the centres)
    U, _, Vt = np.linalg.svd(np.einsum("nji,njk->ik", np.asarray(ref_R, np.float64), np.asarray(est_R, np.float64)))
    A = U @ np.diag([1, 1, np.sign(np.linalg.det(U @ Vt))]) @ Vt
    rot_err_r = rotation_angle_deg(np.einsum("nij,kj->nik", np.asarray(est_R, np.float64), A),
                                   np.asarray(ref_R, np.float64))
    out = {"n": int(len(est_C)), "scale": float(sim.scale),
           "rotation_error_deg_mean": float(rot_err.mean()), "rotation_error_deg_max": float(rot_err.max()),
           "rotation_error_deg_max_rotation_aligned": float(rot_err_r.max()),
           "position_error_mean": float(pos_err.mean()), "position_error_max": float(pos_err.max())}
    if trajectory_length:
        out["trajectory_length"] = float(trajectory_length)
        out["position_error_max_rel"] = float(pos_err.max() / trajectory_length)
        out["position_error_mean_rel"] = float(pos_err.mean() / trajectory_length)
    return out


def compare_to_true_poses(cameras, poses_doc: dict, rig) -> dict:
    """Errors of a scan's registered views (``ScanDir.cameras`` values, named
    ``<frame>_c<k>``) against true panorama poses: ``poses_doc["frames"]`` entries with
    ``name``, ``position`` [3] and ``pano_from_world`` [3x3] (the synthetic video's JSON).
    The true view pose is cam_from_pano[k] @ pano_from_world, centred at the frame position."""
    truth = {f["name"]: f for f in poses_doc["frames"]}
    est_R, est_C, ref_R, ref_C = [], [], [], []
    for cam in cameras:
        frame, k = cam.name.rsplit("_c", 1)
        if frame not in truth:
            continue
        f = truth[frame]
        est_R.append(np.asarray(cam.R))
        est_C.append(cam.center)
        ref_R.append(np.asarray(rig.views[int(k)].cam_from_pano) @ np.asarray(f["pano_from_world"]))
        ref_C.append(np.asarray(f["position"], np.float64))
    if len(est_R) < 3:
        raise ValueError(f"only {len(est_R)} registered views match the true poses; need at least 3")
    positions = np.asarray([f["position"] for f in poses_doc["frames"]], np.float64)
    used = sorted({c.name.rsplit("_c", 1)[0] for c in cameras} & set(truth))
    idx = [i for i, f in enumerate(poses_doc["frames"]) if f["name"] in used]
    traj = float(np.linalg.norm(np.diff(positions[idx[0]:idx[-1] + 1], axis=0), axis=1).sum())
    return pose_errors(np.stack(est_R), np.stack(est_C), np.stack(ref_R), np.stack(ref_C), traj)
