"""3D Gaussian Splatting rasterizer: colour, alpha, median depth (Luiten), expected depth and the
median Gaussian's index, with INRIA semantics, on the cpu (numba), torch and gsplat backends.

Entry points: ``rasterize`` (one view), ``rasterize_batch`` (many views of one scene),
``render_depth_files`` (SCAN/depth/<view>.npy for every view). The trainer's differentiable path
is ``splatscan.render.torch_backend.rasterize_torch`` (tensors in, tensors out)."""

from splatscan.render.config import OUTPUTS, RasterConfig
from splatscan.render.depth_files import render_depth_files
from splatscan.render.rasterize import BACKENDS, rasterize, rasterize_batch, resolve_backend

__all__ = ["BACKENDS", "OUTPUTS", "RasterConfig", "rasterize", "rasterize_batch", "render_depth_files",
           "resolve_backend"]
