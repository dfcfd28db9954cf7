"""A side-by-side preview image of one view: colour | median depth (colour-mapped) | alpha."""

from __future__ import annotations

import numpy as np


def depth_to_rgb(depth: np.ndarray, lo: float | None = None, hi: float | None = None,
                 cmap: str = "turbo") -> np.ndarray:
    """float depth [H, W] -> uint8 [H, W, 3]; near is blue, far is red, NaN is black."""
    from matplotlib import colormaps

    finite = np.isfinite(depth)
    if finite.any():
        lo = float(np.percentile(depth[finite], 1)) if lo is None else lo
        hi = float(np.percentile(depth[finite], 99)) if hi is None else hi
    if lo is None or hi is None:  # no finite depth to take them from: every pixel is black below
        lo, hi = 0.0, 1.0
    x = np.clip((np.nan_to_num(depth, nan=lo) - lo) / max(hi - lo, 1e-6), 0, 1)
    img = (colormaps[cmap](x)[..., :3] * 255).astype(np.uint8)
    img[~finite] = 0
    return img


def preview_image(out: dict[str, np.ndarray], gap: int = 4) -> np.ndarray:
    """uint8 [H, 3W + 2 gap, 3] from rasterize outputs rgb, median_depth and alpha."""
    rgb = (np.clip(out["rgb"], 0, 1) * 255).astype(np.uint8)
    depth = depth_to_rgb(out["median_depth"])
    alpha = np.repeat((np.clip(out["alpha"], 0, 1) * 255).astype(np.uint8)[..., None], 3, -1)
    H = rgb.shape[0]
    sep = np.full((H, gap, 3), 255, np.uint8)
    return np.concatenate([rgb, sep, depth, sep, alpha], axis=1)
