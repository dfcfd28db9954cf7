"""The one rasterizer entry point: ``rasterize`` (one view) and ``rasterize_batch`` (many views
of one scene, sharing the view-independent preprocessing), over the cpu / torch / gsplat backends.

Outputs (any subset, each a numpy array):
- ``rgb`` [H, W, 3] float32: composited SH colour plus T * background (black by default).
- ``alpha`` [H, W] float32: 1 - final transmittance.
- ``median_depth`` [H, W] float32: view-space z of the Gaussian at which the transmittance first
  falls below 0.5 (Luiten et al.). NaN where it never does (Luiten's CUDA writes 15.0 there; a
  made-up depth would be mistaken for a surface, so we return NaN).
- ``expected_depth`` [H, W] float32: sum(w z) / sum(w) with w the compositing weights; NaN where
  alpha is 0.
- ``median_index`` [H, W] int32: row of the Gaussian that gave the median depth, -1 where none.

Rules (INRIA 3DGS + Luiten, gaga.md §5, §6, §8; constants in ``RasterConfig``): Gaussians with
view-space z <= 0.2 are culled; EWA projection with x/z, y/z clamped to 1.3 tan(fov/2) in the
Jacobian and 0.3 px^2 added to the 2D covariance; a Gaussian reaches the pixels whose centres lie
in the square of half-side ceil(3 sqrt(lambda_max)) around its mean (INRIA rounds this out to
16x16 tiles; we cut at the square so results do not depend on the tile size); front to back by
view-space z, alpha = min(0.99, o exp(-d^T Sigma^-1 d / 2)), skipped below 1/255, and a pixel stops
before T would fall below 1e-4. SH colour: INRIA's eval_sh, + 0.5, clamped at 0.

Backends: "cpu" (numba, parallel over tiles; the default without CUDA), "torch" (the dense
PyTorch compositor, CPU or CUDA), "gsplat" (CUDA; median depth through the torch compositor on
the GPU), "auto" (gsplat, else torch with CUDA, else cpu). The float outputs of cpu and torch
agree with the float64 reference in tests/render to 1e-4 on all but 0.2% of pixels.
"""

from __future__ import annotations

from collections.abc import Iterable, Iterator

import numpy as np

from splatscan.errors import InputError
from splatscan.render.config import DEFAULT_CONFIG, RasterConfig, check_outputs
from splatscan.render.prepare import PreparedScene, prepare_scene
from splatscan.scene import Camera, GaussianScene
from splatscan.threads import ordered_map, worker_threads

BACKENDS = ("auto", "cpu", "torch", "gsplat")


def cuda_available() -> bool:
    try:
        import torch
    except ImportError:
        return False
    return bool(torch.cuda.is_available())


def resolve_backend(backend: str) -> str:
    if backend not in BACKENDS:
        raise InputError(f"rasterize: unknown backend '{backend}'; choose from {list(BACKENDS)}")
    if backend == "auto":
        if cuda_available():
            try:
                import gsplat  # noqa: F401
                return "gsplat"
            except ImportError:
                return "torch"
        return "cpu"
    if backend == "gsplat" and not cuda_available():
        raise InputError("rasterize: backend 'gsplat' needs a CUDA GPU; use backend='cpu' or 'torch'")
    return backend


def _check_camera(camera: Camera) -> None:
    if camera.width <= 0 or camera.height <= 0 or not (camera.fx > 0 and camera.fy > 0):
        raise InputError(f"rasterize: camera '{camera.name}' needs width, height, fx, fy > 0 "
                         f"(got {camera.width}x{camera.height}, fx={camera.fx}, fy={camera.fy})")


def _render_one(prep: PreparedScene | None, scene: GaussianScene, camera: Camera, outputs, backend: str,
                background, config, tensors=None, tiles: np.ndarray | None = None) -> dict[str, np.ndarray]:
    _check_camera(camera)
    if len(scene) == 0:
        from splatscan.render.cpu_backend import finish_outputs
        H, W = camera.height, camera.width
        return finish_outputs(outputs, np.ones((H, W), np.float32), np.zeros((H, W, 3), np.float32),
                              np.zeros((H, W), np.float32), np.full((H, W), np.nan, np.float32),
                              np.full((H, W), -1, np.int32), background)
    if backend == "cpu":
        from splatscan.render.cpu_backend import rasterize_cpu
        return rasterize_cpu(prep if prep is not None else prepare_scene(scene), camera, outputs,
                             background, config, tiles=tiles)
    if backend == "torch":
        from splatscan.render.torch_backend import rasterize_scene_torch
        return rasterize_scene_torch(tensors if tensors is not None else scene, camera, outputs,
                                     background, config)
    from splatscan.render.gsplat_backend import rasterize_gsplat
    return rasterize_gsplat(tensors if tensors is not None else scene, camera, outputs, background, config)


def rasterize(scene: GaussianScene, camera: Camera, outputs: Iterable[str] = ("rgb", "alpha"),
              backend: str = "auto", background=None, config: RasterConfig = DEFAULT_CONFIG,
              ) -> dict[str, np.ndarray]:
    """Render one view of ``scene``.

    Args:
        scene: N Gaussians (means [N, 3], quats [N, 4], log-scales [N, 3], opacity logits [N],
            SH [N, K, 3]; float32).
        camera: a pinhole view of H x W pixels.
        outputs: any of "rgb", "alpha", "median_depth", "expected_depth", "median_index".
        backend: "auto", "cpu", "torch" or "gsplat".
        background: [3] colour behind the Gaussians (black when None).
        config: the rasterization constants (``RasterConfig``).

    Returns:
        {name: array}: rgb [H, W, 3] float32, alpha / median_depth / expected_depth [H, W]
        float32 (depths NaN where undefined), median_index [H, W] int32 (-1 where none).
    """
    outputs = check_outputs(outputs)
    backend = resolve_backend(backend)
    return _render_one(None, scene, camera, outputs, backend, background, config)


def rasterize_batch(scene: GaussianScene, cameras: Iterable[Camera], outputs: Iterable[str] = ("rgb", "alpha"),
                    backend: str = "auto", background=None, config: RasterConfig = DEFAULT_CONFIG,
                    tiles: Iterable[np.ndarray | None] | None = None) -> Iterator[dict[str, np.ndarray]]:
    """Render many views of one scene; the view-independent work is done once: activations and
    3D covariances (cpu), the device copy (torch, gsplat). The cpu backend renders
    ``splatscan.threads.worker_threads()`` views at once, one thread each (outputs are the same either way).

    Args:
        scene, outputs, backend, background, config: as for ``rasterize``.
        cameras: the views, each H_i x W_i pixels.
        tiles: per camera, None (the whole view) or bool [ceil(H/16), ceil(W/16)]: the 16x16
            tiles to render (cpu backend; the others render the view and blank the rest).
            What is rendered is bit-identical to the full render there.

    Returns:
        An iterator of one output dict per camera, in order (arrays as ``rasterize`` returns).
    """
    outputs = check_outputs(outputs)
    backend = resolve_backend(backend)
    prep, tensors = None, None
    if len(scene) and backend == "cpu":
        prep = prepare_scene(scene)
    elif len(scene):
        from splatscan.render.torch_backend import SceneTensors
        tensors = SceneTensors.from_scene(scene, "cuda" if backend == "gsplat" else None)
    tiles = iter(tiles) if tiles is not None else None
    jobs = ((cam, next(tiles) if tiles is not None else None) for cam in cameras)
    if backend == "cpu" and prep is not None:
        yield from _cpu_views(lambda job: _render_one(prep, scene, job[0], outputs, backend, background, config,
                                                      tiles=job[1]), jobs)
        return
    for cam, want in jobs:
        if want is None:
            yield _render_one(prep, scene, cam, outputs, backend, background, config, tensors)
        else:
            yield _blank_outside(_render_one(prep, scene, cam, outputs, backend, background, config, tensors),
                                 want, config.tile_size)


def _one_numba_thread(render):
    def run(job):
        import numba

        numba.set_num_threads(1)  # thread-local: this view's kernels run on this thread alone
        return render(job)
    return run


def _cpu_views(render, jobs: Iterator) -> Iterator[dict[str, np.ndarray]]:
    """``render(job)`` for every job, in order. A view's kernels are many short parallel loops
    with serial numpy work between them, which keeps a second core mostly idle (1.1 cores on
    the full-size corridor); whole views side by side on one thread each use them all
    (``splatscan.threads``). Needs a thread-safe numba threading layer (OpenMP or TBB;
    workqueue is not): otherwise, and with one thread, the views go one after another."""
    n = worker_threads()  # a bad SPLATSCAN_THREADS is refused before any work
    first = next(jobs, None)
    if first is None:
        return
    yield render(first)  # in this thread: compiles the kernels and starts numba's threading layer
    import numba

    if n < 2 or numba.threading_layer() not in ("omp", "tbb"):
        n = 1
    yield from ordered_map(_one_numba_thread(render) if n > 1 else render, jobs, n)


def _blank_outside(out: dict[str, np.ndarray], tiles: np.ndarray, tile: int) -> dict[str, np.ndarray]:
    """A full render cut to ``tiles``, as the cpu backend's partial render leaves the rest."""
    some = next(iter(out.values()))
    h, w = some.shape[:2]
    keep = np.repeat(np.repeat(np.asarray(tiles, bool), tile, axis=0), tile, axis=1)[:h, :w]
    empty = {"alpha": 0.0, "rgb": None, "median_depth": np.nan, "expected_depth": np.nan, "median_index": -1}
    for name, arr in out.items():
        if name == "rgb":
            continue  # the background shows where nothing is rendered; kept as rendered
        arr[~keep] = empty[name]
    return out
