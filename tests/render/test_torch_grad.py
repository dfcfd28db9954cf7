"""The torch backend is differentiable in rgb and alpha."""

import numpy as np
import torch

from splatscan.render.torch_backend import rasterize_torch
from splatscan.scene import Camera
from tests.render.reference import random_scene

CAM = Camera("g", 20, 16, 18.0, 18.0, 10.3, 8.1, np.eye(3), np.zeros(3))


def _params(n=6, seed=0, dtype=torch.float64):
    scene, _ = random_scene(n, seed, sh_degree=1)
    rng = np.random.default_rng(seed)
    means = np.column_stack([rng.uniform(-0.4, 0.4, (n, 2)), rng.uniform(1.0, 2.0, n)])
    return [torch.tensor(a, dtype=dtype, requires_grad=True) for a in
            (means, scene.quats, np.full((n, 3), -1.6) + rng.normal(0, 0.2, (n, 3)),
             rng.normal(-0.5, 0.5, n), scene.sh)]


def test_gradcheck_rgb_and_alpha():
    params = _params()

    def f(*p):
        out = rasterize_torch(*p, CAM, outputs=("rgb", "alpha"), background=[0.1, 0.2, 0.3])
        w = torch.linspace(0.5, 1.5, out["alpha"].numel(), dtype=torch.float64).reshape(out["alpha"].shape)
        return (out["rgb"] * w[..., None]).sum() + (out["alpha"] * w).sum()

    assert torch.autograd.gradcheck(f, params, eps=1e-6, atol=1e-5, rtol=1e-3, fast_mode=True)


def test_float32_backward_is_finite_and_reaches_every_parameter():
    params = _params(12, 1, torch.float32)
    out = rasterize_torch(*params, CAM, outputs=("rgb", "alpha", "median_depth"))
    (out["rgb"].sum() + out["alpha"].sum()).backward()
    for p in params:
        assert p.grad is not None and torch.isfinite(p.grad).all() and p.grad.abs().sum() > 0
    assert not out["median_depth"].requires_grad


def test_numba_compositor_matches_torch_compositor_values_and_gradients():
    """rasterize_torch's fast CPU path (numba kernels + hand-written backward) against the dense
    torch compositor: same images, same gradients for every parameter."""
    from tests.render.reference import rotated_camera

    scene, cam = random_scene(150, 2, sh_degree=2)
    cam = rotated_camera(cam, 7)
    grads, outs = {}, {}
    w_rgb = torch.from_numpy(np.random.default_rng(0).uniform(0.5, 1.5, (cam.height, cam.width, 3)).astype(np.float32))
    for comp in ("torch", "numba"):
        params = [torch.tensor(a, requires_grad=True) for a in
                  (scene.means, scene.quats, scene.log_scales, scene.opacity_logits, scene.sh)]
        out = rasterize_torch(*params, cam, outputs=("rgb", "alpha", "median_depth"), background=[0.3, 0.2, 0.1],
                              compositor=comp)
        ((out["rgb"] * w_rgb).sum() + 2.0 * out["alpha"].sum()).backward()
        outs[comp] = {k: v.detach() for k, v in out.items()}
        grads[comp] = [p.grad for p in params]
    for k in ("rgb", "alpha", "median_depth"):
        torch.testing.assert_close(outs["numba"][k], outs["torch"][k], atol=2e-5, rtol=0, equal_nan=True)
    names = ("means", "quats", "log_scales", "opacity", "sh")
    for name, a, b in zip(names, grads["numba"], grads["torch"], strict=False):
        scale = b.abs().max().item()
        assert scale > 0, name
        torch.testing.assert_close(a, b, atol=2e-4 * scale, rtol=1e-3, msg=lambda m, name=name: f"{name}: {m}")
