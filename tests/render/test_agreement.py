"""Every backend against the slow float64 reference compositor (tests/render/reference.py)."""

import numpy as np
import pytest
import torch

from splatscan.render import rasterize, rasterize_batch
from splatscan.scene import Camera, GaussianScene
from tests.render.conftest import ALL, compare
from tests.render.reference import render_reference

BACKENDS = ["cpu", "torch"]


@pytest.mark.parametrize("backend", BACKENDS)
def test_random_scenes_match_reference(random_cases, backend):
    for scene, cam in random_cases:
        ref = render_reference(scene, cam, background=[0.2, 0.3, 0.4])
        out = rasterize(scene, cam, outputs=ALL, backend=backend, background=[0.2, 0.3, 0.4])
        assert out["rgb"].dtype == np.float32 and out["median_index"].dtype == np.int32
        compare(ref, out)


def test_scenes_are_hard_enough(random_cases):
    """The cases must exercise what they claim: empty and covered pixels, pixels without a median,
    and Gaussians culled by the near plane."""
    alphas, medians = [], []
    for scene, cam in random_cases:
        ref = render_reference(scene, cam)
        alphas.append(ref["alpha"].ravel())
        medians.append(np.isnan(ref["median_depth"]).ravel())
        z = cam.to_camera(scene.means)[:, 2]
        assert (z <= 0.2).any() and (z > 0.2).any()
    a, m = np.concatenate(alphas), np.concatenate(medians)
    assert (a > 0.99).mean() > 0.1 and (a < 0.5).mean() > 0.05 and m.mean() > 0.05


def _one(mean, scale, opacity, quat=(1, 0, 0, 0), color=(0.8, 0.4, 0.2)):
    return GaussianScene.from_activated(np.array([mean], float), np.array([scale], float),
                                        np.array([quat], float), np.array([opacity]), np.array([color]))


CAM = Camera("c", 32, 24, 40.0, 40.0, 16.0, 12.0, np.eye(3), np.zeros(3))


@pytest.mark.parametrize("backend", BACKENDS)
def test_single_gaussian_closed_form(backend):
    """An isotropic Gaussian on the optical axis: alpha at a pixel is o * exp(-d^2 / (2 s'^2)) with
    s'^2 = (f s / z)^2 + 0.3; its median depth is its z where alpha > 0.5, NaN elsewhere."""
    z, s, o = 2.0, 0.05, 0.9
    out = rasterize(_one((0, 0, z), (s, s, s), o), CAM, outputs=ALL, backend=backend)
    var = (40.0 * s / z) ** 2 + 0.3
    ys, xs = np.mgrid[0:24, 0:32] + 0.5
    d2 = (xs - 16.0) ** 2 + (ys - 12.0) ** 2
    alpha = np.minimum(0.99, o * np.exp(-0.5 * d2 / var))
    r = np.ceil(3 * np.sqrt(var))
    inside = (np.abs(xs - 16) <= r) & (np.abs(ys - 12) <= r) & (alpha >= 1 / 255)
    alpha = np.where(inside, alpha, 0.0)
    np.testing.assert_allclose(out["alpha"], alpha, atol=2e-6)
    np.testing.assert_allclose(out["rgb"], alpha[..., None] * np.array([0.8, 0.4, 0.2]), atol=2e-6)
    med = alpha > 0.5
    assert med.any() and (~med).any()
    np.testing.assert_allclose(out["median_depth"][med], z, rtol=1e-6)
    assert np.isnan(out["median_depth"][~med]).all()
    assert (out["median_index"][med] == 0).all() and (out["median_index"][~med] == -1).all()
    np.testing.assert_allclose(out["expected_depth"][alpha > 0], z, rtol=1e-5)


@pytest.mark.parametrize("backend", BACKENDS)
def test_median_is_the_front_surface_and_near_plane_culls(backend):
    """Two opaque walls of Gaussians: the median depth is the front wall; a wall at z = 0.15
    (inside the 0.2 near plane) is not drawn at all."""
    g = np.stack(np.meshgrid(np.linspace(-1.5, 1.5, 25), np.linspace(-1.2, 1.2, 21)), -1).reshape(-1, 2)
    walls = []
    for z in (0.15, 1.0, 3.0):
        walls.append(np.column_stack([g * z, np.full(len(g), z)]))
    means = np.concatenate(walls)
    n = len(means)
    scales = np.repeat(np.array([[0.08, 0.08, 0.001]]), n, 0) * means[:, 2:3]
    scene = GaussianScene.from_activated(means, scales, np.tile([1.0, 0, 0, 0], (n, 1)), np.full(n, 0.95),
                                         np.full((n, 3), 0.5))
    out = rasterize(scene, CAM, outputs=("alpha", "median_depth", "median_index"), backend=backend)
    assert (out["alpha"] > 0.99).all()
    np.testing.assert_allclose(out["median_depth"], 1.0, rtol=1e-5)
    assert ((out["median_index"] >= len(g)) & (out["median_index"] < 2 * len(g))).all()


@pytest.mark.parametrize("backend", BACKENDS)
def test_jacobian_clamp_keeps_side_gaussians_small(backend):
    """A large flat Gaussian far beside the optical axis, just in front of the near plane: with
    the 1.3 tan(fov/2) clamp it stays a local blob; without it it would cover the image."""
    scene = _one((3.0, 0.0, 0.3), (0.3, 0.3, 0.3), 0.9)
    out = rasterize(scene, CAM, outputs=("alpha",), backend=backend)
    ref = render_reference(scene, CAM)
    compare(ref, out)
    assert out["alpha"].mean() < 0.5


def test_batch_equals_single_views(random_cases):
    scene, cam = random_cases[1]
    cams = [cam, cam.with_pose(np.eye(3), np.array([0.1, 0.0, 0.2]))]
    for backend in BACKENDS:
        outs = list(rasterize_batch(scene, cams, outputs=ALL, backend=backend))
        assert len(outs) == 2
        for c, o in zip(cams, outs, strict=False):
            single = rasterize(scene, c, outputs=ALL, backend=backend)
            for k in ALL:
                np.testing.assert_array_equal(o[k], single[k])


def test_empty_scene():
    empty = GaussianScene(np.zeros((0, 3)), np.zeros((0, 4)), np.zeros((0, 3)), np.zeros(0), np.zeros((0, 1, 3)))
    for backend in BACKENDS:
        out = rasterize(empty, CAM, outputs=ALL, backend=backend, background=[1, 1, 1])
        assert (out["alpha"] == 0).all() and (out["rgb"] == 1).all() and np.isnan(out["median_depth"]).all()
        assert (out["median_index"] == -1).all()


@pytest.mark.gpu
@pytest.mark.skipif(not torch.cuda.is_available(), reason="needs a CUDA GPU")
def test_gsplat_matches_cpu(random_cases):
    pytest.importorskip("gsplat")
    for scene, cam in random_cases:
        cpu = rasterize(scene, cam, outputs=ALL, backend="cpu")
        gpu = rasterize(scene, cam, outputs=ALL, backend="gsplat")
        # gsplat cuts at whole tiles (INRIA) rather than at the 3-sigma square: tiny differences
        for k in ("rgb", "alpha"):
            torch.testing.assert_close(torch.from_numpy(gpu[k]), torch.from_numpy(cpu[k]), atol=2e-2, rtol=0)
        ok = np.isfinite(cpu["median_depth"]) & np.isfinite(gpu["median_depth"])
        assert ok.mean() > 0.95 * np.isfinite(cpu["median_depth"]).mean()
        torch.testing.assert_close(torch.from_numpy(gpu["median_depth"][ok]), torch.from_numpy(cpu["median_depth"][ok]),
                                   atol=1e-4, rtol=1e-4)


@pytest.mark.gpu
@pytest.mark.skipif(not torch.cuda.is_available(), reason="needs a CUDA GPU")
def test_torch_cuda_matches_reference(random_cases):
    from splatscan.render.torch_backend import rasterize_scene_torch
    for scene, cam in random_cases:
        compare(render_reference(scene, cam), rasterize_scene_torch(scene, cam, ALL, device="cuda"))


def test_nothing_in_front_of_the_camera():
    """Every Gaussian behind the near plane: an empty image from every path, gradients zero."""
    from splatscan.render.torch_backend import rasterize_torch

    scene = _one((0.0, 0.0, 0.1), (0.5, 0.5, 0.5), 0.9)
    for backend in BACKENDS:
        out = rasterize(scene, CAM, outputs=ALL, backend=backend)
        assert (out["alpha"] == 0).all() and (out["median_index"] == -1).all()
    params = [torch.tensor(a, requires_grad=True) for a in
              (scene.means, scene.quats, scene.log_scales, scene.opacity_logits, scene.sh)]
    out = rasterize_torch(*params, CAM, outputs=("rgb", "alpha"), compositor="numba")
    (out["rgb"].sum() + out["alpha"].sum()).backward()
    assert (out["alpha"] == 0).all() and all((p.grad == 0).all() for p in params)
