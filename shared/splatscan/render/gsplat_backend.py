"""The CUDA backend: rgb, alpha and expected depth through ``gsplat.rasterization`` (imported
lazily; ``pip install gsplat``), median depth and median index through our torch backend on the
same GPU (gsplat 1.5 has no median depth for 3DGS, capture.md §3).

Differences from the cpu/torch backends, all within the stated test tolerance: gsplat assigns a
Gaussian to every pixel of the 16x16 tiles its 3-sigma square touches (INRIA's behaviour) rather
than cutting at the square, and computes in its own float32 order."""

from __future__ import annotations

import numpy as np

from splatscan.errors import InputError
from splatscan.render.config import DEFAULT_CONFIG, RasterConfig
from splatscan.scene import Camera


def rasterize_gsplat(scene, camera: Camera, outputs, background=None,
                     config: RasterConfig = DEFAULT_CONFIG) -> dict[str, np.ndarray]:
    import torch

    from splatscan.render.torch_backend import SceneTensors, rasterize_torch

    try:
        import gsplat
    except ImportError as exc:
        raise InputError("backend 'gsplat' needs the gsplat package (pip install gsplat) and a CUDA GPU; "
                         "use backend='cpu' or 'torch'") from exc
    st = scene if isinstance(scene, SceneTensors) else SceneTensors.from_scene(scene, "cuda")
    res: dict[str, np.ndarray] = {}
    with torch.no_grad():
        if any(o in outputs for o in ("rgb", "alpha", "expected_depth")):
            dev = st.means.device
            viewmat = torch.eye(4, device=dev)
            viewmat[:3, :3] = torch.as_tensor(np.asarray(camera.R), dtype=torch.float32, device=dev)
            viewmat[:3, 3] = torch.as_tensor(np.asarray(camera.t).reshape(3), dtype=torch.float32, device=dev)
            K = torch.as_tensor(camera.K, dtype=torch.float32, device=dev)
            degree = int(round(st.sh.shape[1] ** 0.5)) - 1
            colors, alphas, _ = gsplat.rasterization(
                st.means, torch.nn.functional.normalize(st.quats, dim=-1), torch.exp(st.log_scales),
                torch.sigmoid(st.opacity_logits), st.sh, viewmat[None], K[None], camera.width, camera.height,
                near_plane=config.near, eps2d=config.lowpass, sh_degree=degree, tile_size=config.tile_size,
                render_mode="RGB+ED", packed=False)
            alpha = alphas[0, ..., 0].float().cpu().numpy()
            rgb = colors[0, ..., :3].float().cpu().numpy()
            ed = colors[0, ..., 3].float().cpu().numpy()
            bg = np.zeros(3, np.float32) if background is None else np.asarray(background, np.float32).reshape(3)
            if "rgb" in outputs:
                res["rgb"] = (rgb + (1.0 - alpha)[..., None] * bg).astype(np.float32)
            if "alpha" in outputs:
                res["alpha"] = alpha.astype(np.float32)
            if "expected_depth" in outputs:
                res["expected_depth"] = np.where(alpha > 0, ed, np.nan).astype(np.float32)
        rest = [o for o in outputs if o in ("median_depth", "median_index")]
        if rest:
            out = rasterize_torch(st.means, st.quats, st.log_scales, st.opacity_logits, st.sh, camera,
                                  outputs=tuple(rest), config=config)
            for k, v in out.items():
                res[k] = v.cpu().numpy().astype(np.int32 if k == "median_index" else np.float32)
    return {k: res[k] for k in outputs}
