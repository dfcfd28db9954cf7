"""On a synthetic corridor (exact ray-cast ground truth), the rendered median depth of the
sampled Gaussians matches the primitives' depth."""

import numpy as np
import pytest

synthetic = pytest.importorskip("splatscan.synthetic.scenes")

from splatscan.render import rasterize_batch  # noqa: E402
from splatscan.scene import Camera  # noqa: E402


def _half(cam: Camera) -> Camera:
    return Camera(cam.name, cam.width // 2, cam.height // 2, cam.fx / 2, cam.fy / 2, cam.cx / 2, cam.cy / 2,
                  cam.R, cam.t)


def test_median_depth_matches_ground_truth_primitives():
    from splatscan.synthetic.gaussians import GaussianConfig, sample_gaussians
    from splatscan.synthetic.generate import render_view

    scene = synthetic.build_scene("corridor", "small", 0)
    gcfg = GaussianConfig(spacing=scene.size.gaussian_spacing, floater_fraction=scene.size.floater_fraction)
    gaussians, _ = sample_gaussians(scene, gcfg, np.random.default_rng([0, 5]))
    cams = [_half(scene.cameras[i]) for i in (3, 41, 90)]
    errors, covered = [], []
    for cam, out in zip(cams, rasterize_batch(gaussians, cams, outputs=("median_depth",), backend="cpu"), strict=False):
        _, gt, _ = render_view(scene, cam)
        ok = np.isfinite(gt)
        md = out["median_depth"]
        covered.append(np.isfinite(md[ok]))
        errors.append(np.abs(md[ok] - gt[ok])[np.isfinite(md[ok])])
    e = np.concatenate(errors)
    assert np.concatenate(covered).mean() > 0.98
    assert (e <= 0.10).mean() > 0.95
    assert (e <= 0.02).mean() > 0.5  # 58% at this half resolution, 76% at full (bench)
