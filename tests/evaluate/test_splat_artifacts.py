import numpy as np

from splatscan.evaluate.splat_artifacts import splat_artifact_stats
from splatscan.scene import GaussianScene


def _gaussians(pts, size, opacity):
    n = len(pts)
    return GaussianScene.from_activated(pts, np.full((n, 3), size / 2), np.tile([1.0, 0, 0, 0], (n, 1)),
                                        np.full(n, opacity), np.full((n, 3), 0.5), sh_degree=0)


def test_a_splat_is_sorted_into_surface_doubled_layer_floaters_and_haze():
    rng = np.random.default_rng(0)
    grid = np.stack(np.meshgrid(np.arange(0, 4, 0.02), np.arange(0, 4, 0.02)), -1).reshape(-1, 2)
    wall = np.c_[grid, np.zeros(len(grid))]  # the true surface: z = 0
    cameras = np.array([[2.0, 2.0, 2.0]])
    on = _gaussians(wall[rng.choice(len(wall), 600, replace=False)], 0.02, 0.9)
    doubled = _gaussians(wall[rng.choice(len(wall), 200, replace=False)] + [0, 0, 0.03], 0.02, 0.45)
    near_lens = _gaussians(cameras + rng.uniform(-0.3, 0.3, (100, 3)), 0.04, 0.3)
    haze = _gaussians(np.c_[rng.uniform(1, 3, (100, 2)), np.full(100, 1.2)], 0.4, 0.02)
    splat = on.concatenated(doubled).concatenated(near_lens).concatenated(haze)

    s = splat_artifact_stats(splat, wall, cameras)

    assert s["gaussians"] == 1000
    assert s["by_distance"]["<1cm"] == 0.6
    assert s["doubled_layer"] == 0.2 and s["doubled_layer_solid"] == 0.2
    assert s["free_space"] == 0.2
    assert s["free_space_near_camera"]["<0.5m"] == 0.1  # the floaters crowd the lens, the haze does not
    assert s["free_space_near_camera"]["<2m"] == 0.2
    assert s["haze"] == 0.1
    assert abs(sum(s["by_distance"].values()) - 1.0) < 1e-6
    assert s["opacity"]["doubled"]["p50"] == 0.45
    assert s["size_m"]["on_surface"]["p50"] == 0.02


def test_an_empty_splat_has_no_quantiles():
    empty = _gaussians(np.zeros((0, 3)), 0.02, 0.9)
    s = splat_artifact_stats(empty, np.zeros((4, 3)), np.zeros((1, 3)))
    assert s["gaussians"] == 0 and s["opacity"]["free_space"] is None
