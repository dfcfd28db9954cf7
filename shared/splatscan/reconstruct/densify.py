"""A simple adaptive density control for the CPU trainer, with gsplat ``DefaultStrategy``'s
interface and thresholds (clone small / split large Gaussians of high screen-space gradient,
prune transparent and huge ones, reset opacities periodically).

The screen-space gradient of a Gaussian is the gradient of the loss with respect to its
projected mean, in NDC units as gsplat measures it: |dL/du| * W/2 with
dL/du = (dL/dx_cam)_xy * z / f (the projection u = f x / z, covariance coupling ignored).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np


@dataclass
class SimpleStrategy:
    prune_opa: float = 0.005
    grow_grad2d: float = 2e-4
    grow_scale3d: float = 0.01
    prune_scale3d: float = 0.1
    refine_start_iter: int = 500
    refine_stop_iter: int = 15_000
    reset_every: int = 3000
    refine_every: int = 100
    max_gaussians: int = 200_000  # CPU budget

    def initialize_state(self, scene_scale: float = 1.0) -> dict:
        return {"grad2d": None, "count": None, "scene_scale": scene_scale}

    def step_pre_backward(self, params, optimizers, state, step, info) -> None:
        pass

    def step_post_backward(self, params, optimizers, state, step, info, packed: bool = False) -> dict:
        import torch

        means = params["means"]
        n = means.shape[0]
        if state["grad2d"] is None or state["grad2d"].shape[0] != n:
            state["grad2d"] = torch.zeros(n)
            state["count"] = torch.zeros(n)
        if step < self.refine_stop_iter and means.grad is not None:
            cam = info["camera"]
            R = torch.as_tensor(np.asarray(cam.R), dtype=means.dtype)
            t = torch.as_tensor(np.asarray(cam.t), dtype=means.dtype)
            with torch.no_grad():
                pc = means @ R.T + t
                z = pc[:, 2]
                u = cam.fx * pc[:, 0] / z.clamp_min(1e-6) + cam.cx
                v = cam.fy * pc[:, 1] / z.clamp_min(1e-6) + cam.cy
                vis = (z > 0.01) & (u >= 0) & (u < cam.width) & (v >= 0) & (v < cam.height)
                g_cam = means.grad @ R.T  # dL/dx_cam
                g_px = torch.stack([g_cam[:, 0] * z / cam.fx, g_cam[:, 1] * z / cam.fy], 1)
                g_ndc = (g_px * torch.tensor([cam.width / 2.0, cam.height / 2.0])).norm(dim=1)
                state["grad2d"][vis] += g_ndc[vis]
                state["count"][vis] += 1
        out = {}
        if self.refine_start_iter < step < self.refine_stop_iter and step % self.refine_every == 0:
            out = self._refine(params, optimizers, state, step)
        if step > 0 and step % self.reset_every == 0 and step < self.refine_stop_iter:
            with torch.no_grad():
                cap = float(np.log(self.prune_opa * 2 / (1 - self.prune_opa * 2)))
                params["opacities"].data.clamp_(max=cap)
            _reset_state(optimizers["opacities"], params["opacities"])
        return out

    def _refine(self, params, optimizers, state, step) -> dict:
        import torch

        scale = state["scene_scale"]
        with torch.no_grad():
            avg = state["grad2d"] / state["count"].clamp_min(1)
            high = avg > self.grow_grad2d
            max_scale = params["scales"].exp().max(dim=1).values
            small = max_scale <= self.grow_scale3d * scale
            room = max(self.max_gaussians - params["means"].shape[0], 0)
            clone = torch.nonzero(high & small).flatten()[:room]
            split = torch.nonzero(high & ~small).flatten()[:max(room - len(clone), 0) // 1]
            n = params["means"].shape[0]
            keep = torch.ones(n, dtype=torch.bool)
            keep[split] = False
            # split: two samples from the Gaussian, scales / 1.6 (INRIA)
            rot = _quat_to_rotmat(params["quats"][split])
            s = params["scales"][split].exp()
            samples = torch.randn(2, len(split), 3) * s[None]
            new_means = (torch.einsum("nij,bnj->bni", rot, samples) + params["means"][split][None]).reshape(-1, 3)
            new = {k: torch.cat([v[clone], v[split].repeat(2, *[1] * (v.dim() - 1))]) for k, v in params.items()}
            new["means"] = torch.cat([params["means"][clone], new_means])
            new["scales"] = torch.cat([params["scales"][clone], (s / 1.6).log().repeat(2, 1)])
            op = torch.sigmoid(params["opacities"]).squeeze()
            prune = (op < self.prune_opa) | (~keep)
            if step > self.reset_every:
                prune |= max_scale > self.prune_scale3d * scale
            survivors = torch.nonzero(~prune).flatten()
        for k in params:
            _resize(params, optimizers, k, survivors, new[k])
        state["grad2d"] = None
        state["count"] = None
        return {"cloned": int(len(clone)), "split": int(len(split)), "pruned": int(prune.sum() - len(split)),
                "n": int(params["means"].shape[0])}


def _quat_to_rotmat(q):
    import torch

    q = q / q.norm(dim=1, keepdim=True).clamp_min(1e-12)
    w, x, y, z = q.unbind(1)
    return torch.stack([1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y),
                        2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x),
                        2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y)], 1).reshape(-1, 3, 3)


def _resize(params, optimizers, key, survivors, appended) -> None:
    """Replace params[key] by rows ``survivors`` + ``appended`` keeping Adam's moments for
    survivors (zeros for new rows)."""
    import torch

    old = params[key]
    data = torch.cat([old.data[survivors], appended.detach()])
    p = torch.nn.Parameter(data)
    opt = optimizers[key]
    st = opt.state.pop(old, None)
    opt.param_groups[0]["params"] = [p]
    if st:
        for name in ("exp_avg", "exp_avg_sq"):
            if name in st:
                st[name] = torch.cat([st[name][survivors], torch.zeros_like(appended)])
        opt.state[p] = st
    params[key] = p


def _reset_state(opt, param) -> None:
    st = opt.state.get(param)
    if st:
        for name in ("exp_avg", "exp_avg_sq"):
            if name in st:
                st[name].zero_()
