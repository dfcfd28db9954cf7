import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from splatscan.reconstruct.align import pose_errors, rotation_angle_deg, umeyama


def test_umeyama_recovers_a_similarity():
    rng = np.random.default_rng(0)
    src = rng.normal(size=(20, 3))
    R = Rotation.from_euler("xyz", [20, -40, 70], degrees=True).as_matrix()
    dst = 2.5 * src @ R.T + [1, 2, 3]
    sim = umeyama(src, dst)
    assert sim.scale == pytest.approx(2.5) and np.allclose(sim.R, R) and np.allclose(sim.t, [1, 2, 3])
    assert np.allclose(sim.apply(src), dst)
    with pytest.raises(ValueError):
        umeyama(src[:2], dst[:2])


def test_pose_errors_zero_for_a_transformed_copy_and_detect_a_tilt():
    rng = np.random.default_rng(1)
    n = 10
    ref_R = Rotation.random(n, random_state=2).as_matrix()
    ref_C = np.cumsum(rng.normal(size=(n, 3)), axis=0)
    A = Rotation.from_euler("z", 30, degrees=True).as_matrix()
    s, b = 0.3, np.array([5.0, 0, 1])
    # estimate world: x_est = (A^T (x_ref - b)) / s... i.e. x_ref = s A x_est + b
    est_C = (ref_C - b) @ A / s
    est_R = ref_R @ A  # x_cam = R_ref x_ref = R_ref A (s x_est) + ...
    out = pose_errors(est_R, est_C, ref_R, ref_C, trajectory_length=10.0)
    assert out["rotation_error_deg_max"] < 1e-4 and out["position_error_max"] < 1e-9
    assert out["scale"] == pytest.approx(s)
    tilted = est_R.copy()
    tilted[0] = Rotation.from_euler("x", 3, degrees=True).as_matrix() @ tilted[0]
    assert pose_errors(tilted, est_C, ref_R, ref_C)["rotation_error_deg_max"] == pytest.approx(3.0, abs=1e-6)
    assert rotation_angle_deg(np.eye(3), np.eye(3)) == pytest.approx(0.0)
