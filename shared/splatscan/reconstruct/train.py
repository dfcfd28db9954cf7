"""3D Gaussian Splatting training on a scan's SfM model (vanilla 3DGS, gsplat's
``simple_trainer`` recipe): initialised from sparse/0's points, L1 + 0.2 D-SSIM loss, one
SH band added every 1000 steps up to degree 3, adaptive density control.

- ``device="cuda"``: gsplat's ``rasterization`` and its ``DefaultStrategy`` (lazy import).
- ``device="cpu"``: the same loop over splatscan's differentiable torch rasterizer and
  ``SimpleStrategy`` (small scenes; lower ``max_gaussians`` and ``downscale`` the images).

The model stays in the SfM world frame (no normalisation), so gaussians.ply lines up with
sparse/0. Every ``test_every``-th frame (all its rig views) is held out for PSNR/SSIM.
"""

from __future__ import annotations

import logging
import math
import time
from dataclasses import asdict, dataclass, replace
from pathlib import Path
from typing import Any

import numpy as np

from splatscan.devices import resolve_device
from splatscan.errors import InputError
from splatscan.progress import ProgressFn, no_progress
from splatscan.scene import SH_C0, Camera, GaussianScene
from splatscan.scene.scandir import ScanDir

log = logging.getLogger(__name__)


FULL_ITERATIONS = 30_000  # the paper's vanilla 3DGS
CALIBRATION_STEPS = 10    # CPU auto: steps timed before the iteration count is chosen
CPU_MAX_SIDE = 640        # CPU auto: training images are downscaled (powers of 2) to at most this
REPLAN_EVERY = 100        # CPU auto: steps between re-plans of the iteration count
DENSIFY_SHARE = 0.5       # CPU auto: densification stops once this share of the budget is spent


@dataclass(frozen=True)
class TrainParams:
    iterations: int | None = None  # None: 30k on CUDA; on the CPU as many as fit cpu_budget_s
    device: str = "auto"  # auto | cpu | cuda
    cpu_budget_s: float = 3600.0  # CPU auto iterations: the training time to aim for
    sh_degree: int = 3
    sh_degree_interval: int = 1000
    ssim_lambda: float = 0.2
    init_opacity: float = 0.1
    init_scale: float = 1.0
    lr_means: float = 1.6e-4  # times the scene scale; decays to 1 % over the run
    lr_scales: float = 5e-3
    lr_quats: float = 1e-3
    lr_opacities: float = 5e-2
    lr_sh0: float = 2.5e-3
    lr_shN: float = 2.5e-3 / 20
    refine_start: int = 500
    refine_stop: int = 15_000
    refine_every: int = 100
    reset_every: int = 3000
    grow_grad2d: float = 2e-4
    grow_scale3d: float = 0.01
    prune_opacity: float = 0.005
    prune_scale3d: float = 0.1
    max_gaussians: int = 200_000  # CPU densification budget (gsplat on CUDA is unbounded)
    test_every: int = 8  # hold out every 8th frame
    downscale: int | None = None  # train on images downscaled by this factor (None: 1 on CUDA, CPU_MAX_SIDE on CPU)
    background: tuple[float, float, float] = (0.0, 0.0, 0.0)
    max_eval_views: int = 16
    max_init_points: int | None = None  # random subset of the SfM points to start from (None: all)
    threads: int | None = None  # torch CPU threads (None: torch's default). On a busy machine 1 is
    # often fastest: OpenMP threads spin-wait for each other on shared cores
    seed: int = 0

    def to_dict(self) -> dict:
        d = asdict(self)
        d["background"] = list(self.background)
        return d


# -- data ------------------------------------------------------------------------------------

def frame_of(view: str) -> str:
    return view.rsplit("_c", 1)[0] if "_c" in view and view.rsplit("_c", 1)[1].isdigit() else view


def split_views(views: list[str], test_every: int) -> tuple[list[str], list[str]]:
    """(train, test): every ``test_every``-th frame (all its views) is a test frame."""
    frames = sorted({frame_of(v) for v in views})
    if test_every <= 0 or len(frames) < 2:
        return list(views), []
    test_frames = {f for i, f in enumerate(frames) if i % test_every == test_every // 2}
    return [v for v in views if frame_of(v) not in test_frames], [v for v in views if frame_of(v) in test_frames]


def scaled_camera(cam: Camera, factor: int) -> Camera:
    if factor == 1:
        return cam
    w, h = cam.width // factor, cam.height // factor
    sx, sy = w / cam.width, h / cam.height
    return Camera(cam.name, w, h, cam.fx * sx, cam.fy * sy, cam.cx * sx, cam.cy * sy, cam.R, cam.t, cam.image_name)


def load_image(scan: ScanDir, cam: Camera, factor: int):
    """The view's image as a float tensor [H, W, 3] in 0..1, downscaled by ``factor``."""
    import cv2
    import torch

    path = scan.image_path(cam.name)
    if path is None:
        raise InputError(f"{scan.images_dir}: no image for registered view '{cam.name}'")
    img = cv2.imread(str(path), cv2.IMREAD_COLOR)
    if img is None:
        raise InputError(f"{path}: not a readable image")
    img = cv2.cvtColor(img, cv2.COLOR_BGR2RGB)
    if factor != 1:
        img = cv2.resize(img, (cam.width // factor, cam.height // factor), interpolation=cv2.INTER_AREA)
    return torch.from_numpy(img.astype(np.float32) / 255.0)


def sparse_points(scan: ScanDir) -> tuple[np.ndarray, np.ndarray]:
    """(xyz [P, 3], rgb [P, 3] in 0..1) of sparse/0's 3D points."""
    import pycolmap

    rec = pycolmap.Reconstruction(str(scan.path_sparse))
    pts = list(rec.points3D.values())
    if len(pts) < 4:
        raise InputError(f"{scan.path_sparse}: {len(pts)} 3D points; 3DGS needs an SfM point cloud to start from")
    xyz = np.array([p.xyz for p in pts], np.float64)
    rgb = np.array([p.color for p in pts], np.float64) / 255.0
    return xyz, rgb


def init_params(xyz: np.ndarray, rgb: np.ndarray, params: TrainParams, device):
    """gsplat-named parameters: means, scales (log), quats, opacities (logit), sh0, shN."""
    import torch
    from scipy.spatial import cKDTree

    k = min(4, len(xyz))
    d, _ = cKDTree(xyz).query(xyz, k=k)
    dist = np.sqrt(np.mean(d[:, 1:] ** 2, axis=1)).clip(1e-7)  # 3 nearest neighbours (INRIA)
    n = len(xyz)
    K = (params.sh_degree + 1) ** 2
    t = lambda a: torch.nn.Parameter(torch.as_tensor(np.asarray(a, np.float32), device=device))  # noqa: E731
    return {
        "means": t(xyz),
        "scales": t(np.log(dist * params.init_scale)[:, None].repeat(3, 1)),
        "quats": t(np.tile([1.0, 0, 0, 0], (n, 1))),
        "opacities": t(np.full(n, math.log(params.init_opacity / (1 - params.init_opacity)))),
        "sh0": t(((rgb - 0.5) / SH_C0)[:, None, :]),
        "shN": t(np.zeros((n, K - 1, 3))),
    }


def params_to_scene(p) -> GaussianScene:
    import torch

    with torch.no_grad():
        sh = torch.cat([p["sh0"], p["shN"]], 1)
        return GaussianScene(p["means"].cpu().numpy(), p["quats"].cpu().numpy(), p["scales"].cpu().numpy(),
                             p["opacities"].cpu().numpy(), sh.cpu().numpy())


# -- renderers -----------------------------------------------------------------------------

class TorchRenderer:
    """CPU: splatscan's differentiable torch rasterizer (``splatscan.render.torch_backend``)."""

    name = "torch"

    def __init__(self, scene_scale: float = 1.0):
        try:
            from splatscan.render import torch_backend
            from splatscan.render.config import DEFAULT_CONFIG
        except ImportError as exc:
            raise InputError("CPU training needs splatscan.render.torch_backend (the differentiable torch "
                             f"rasterizer), which is not available ({exc}); use --device cuda with gsplat") from exc
        self.backend = torch_backend
        # SfM units are arbitrary: INRIA's 0.2 near plane is scaled to the scene
        self.config = replace(DEFAULT_CONFIG, near=min(DEFAULT_CONFIG.near, 0.01 * scene_scale))

    def __call__(self, p, cam: Camera, sh_degree: int, background):
        import torch

        sh = torch.cat([p["sh0"], p["shN"]], 1)
        out = self.backend.rasterize_torch(p["means"], p["quats"], p["scales"], p["opacities"], sh, cam,
                                           outputs=("rgb",), background=background.detach().cpu().numpy(),
                                           config=self.config, sh_degree=sh_degree)
        return out["rgb"], {"camera": cam, "width": cam.width, "height": cam.height}


class GsplatRenderer:
    """CUDA: gsplat ``rasterization`` (its meta feeds ``DefaultStrategy``)."""

    name = "gsplat"

    def __init__(self):
        try:
            from gsplat import rasterization
        except ImportError as exc:
            raise InputError(f"--device cuda needs gsplat (pip install 'gsplat>=1.5'): {exc}") from exc
        self.rasterization = rasterization

    def __call__(self, p, cam: Camera, sh_degree: int, background):
        import torch

        dev = p["means"].device
        viewmat = torch.as_tensor(cam.world_to_camera, dtype=torch.float32, device=dev)[None]
        K = torch.as_tensor(cam.K, dtype=torch.float32, device=dev)[None]
        colors = torch.cat([p["sh0"], p["shN"]], 1)
        renders, _, info = self.rasterization(
            p["means"], p["quats"], torch.exp(p["scales"]), torch.sigmoid(p["opacities"]), colors, viewmat, K,
            cam.width, cam.height, sh_degree=sh_degree, packed=False, backgrounds=background[None])
        info["camera"] = cam
        return renders[0], info


def make_strategy(params: TrainParams, renderer):
    common: dict[str, Any] = dict(prune_opa=params.prune_opacity, grow_grad2d=params.grow_grad2d,
                                  grow_scale3d=params.grow_scale3d, prune_scale3d=params.prune_scale3d,
                                  refine_start_iter=params.refine_start, refine_stop_iter=params.refine_stop,
                                  reset_every=params.reset_every, refine_every=params.refine_every)
    if renderer.name == "gsplat":
        from gsplat.strategy import DefaultStrategy

        return DefaultStrategy(**common)
    from splatscan.reconstruct.densify import SimpleStrategy

    return SimpleStrategy(**common, max_gaussians=params.max_gaussians)


# -- training ------------------------------------------------------------------------------

def evaluate(scan, p, renderer, views, sh_degree: int, background, factor: int) -> dict:
    import torch

    from splatscan.reconstruct.metrics import psnr, ssim

    out: dict[str, list] = {"psnr": [], "ssim": [], "renders": []}
    with torch.no_grad():
        for cam in views:
            gt = load_image(scan, cam, factor).to(background.device)
            cam_s = scaled_camera(cam, factor)
            pred = renderer(p, cam_s, sh_degree, background)[0].clamp(0, 1)
            out["psnr"].append(psnr(pred, gt))
            out["ssim"].append(float(ssim(pred, gt)))
            out["renders"].append((cam.name, gt.cpu().numpy(), pred.cpu().numpy()))
    return out


def write_side_by_side(path: Path, renders, max_rows: int = 4) -> None:
    """Rows of (ground truth | render) for the first held-out views."""
    import cv2

    rows = [np.hstack([gt, pred]) for _, gt, pred in renders[:max_rows]]
    if not rows:
        return
    w = max(r.shape[1] for r in rows)
    rows = [np.pad(r, ((0, 0), (0, w - r.shape[1]), (0, 0))) for r in rows]
    img = (np.clip(np.vstack(rows), 0, 1) * 255 + 0.5).astype(np.uint8)
    zoom = max(1, 512 // img.shape[1])  # small CPU renders: enlarge, pixels kept sharp
    if zoom > 1:
        img = cv2.resize(img, None, fx=zoom, fy=zoom, interpolation=cv2.INTER_NEAREST)
    path.parent.mkdir(parents=True, exist_ok=True)
    cv2.imwrite(str(path), cv2.cvtColor(img, cv2.COLOR_RGB2BGR))


def cpu_downscale(cams: dict) -> int:
    """The smallest power-of-2 factor that brings every training image to ``CPU_MAX_SIDE``."""
    side = max(max(c.width, c.height) for c in cams.values())
    f = 1
    while side / f > CPU_MAX_SIDE:
        f *= 2
    return f


def train_gaussians(scan: ScanDir, params: TrainParams = TrainParams(), progress: ProgressFn = no_progress,
                    report_dir: Path | None = None) -> dict:
    """Train 3DGS on ``scan`` (sparse/0 + images/) and write gaussians.ply. Returns a summary."""
    import torch

    device = _checked_device(params)
    torch.manual_seed(params.seed)
    if params.threads:
        torch.set_num_threads(params.threads)
    rng = np.random.default_rng(params.seed)
    dev = torch.device(device)
    cams = scan.cameras
    train_names, test_names = split_views(list(cams), params.test_every)
    if not train_names:
        raise InputError(f"{scan.root}: no registered views to train on")
    f = params.downscale or (1 if device == "cuda" else cpu_downscale(cams))
    train = [(scaled_camera(cams[v], f), load_image(scan, cams[v], f).to(dev)) for v in train_names]
    eval_step = max(1, len(test_names) // params.max_eval_views)
    test_cams = [cams[v] for v in test_names[::eval_step][:params.max_eval_views]]

    xyz, rgb = sparse_points(scan)
    if params.max_init_points is not None and len(xyz) > params.max_init_points:
        keep = np.sort(rng.choice(len(xyz), params.max_init_points, replace=False))
        xyz, rgb = xyz[keep], rgb[keep]
    centres = np.stack([c.center for c in cams.values()])
    scene_scale = float(np.linalg.norm(centres - centres.mean(0), axis=1).max() * 1.1) or 1.0
    renderer = GsplatRenderer() if device == "cuda" else TorchRenderer(scene_scale)
    p = init_params(xyz, rgb, params, dev)
    bg = torch.tensor(params.background, dtype=torch.float32, device=dev)

    loop = _TrainLoop(p, renderer, params, scene_scale, bg, f, progress,
                      total=params.iterations or (FULL_ITERATIONS if device == "cuda" else None))
    init_eval = evaluate(scan, p, renderer, test_cams, 0, bg, f) if test_cams else None
    loop.run(train, rng)

    scene = params_to_scene(p)
    scan.write_gaussians(scene)
    total = loop.total or FULL_ITERATIONS
    summary = {"renderer": renderer.name, "device": device, "downscale": f, "iterations": loop.total,
               "n_gaussians": len(scene), "n_init": int(len(xyz)), "train_views": len(train_names),
               "test_views": len(test_names),
               "seconds": round(loop.train_s, 2), "s_per_step": round(loop.train_s / total, 4),
               "final_loss": round(float(np.mean(loop.losses[-20:])), 5), "scene_scale": scene_scale,
               "densify_stopped_at": loop.densify_stopped_at,
               "params": params.to_dict()}
    if test_cams and init_eval is not None:
        final = evaluate(scan, p, renderer, test_cams, min(total // params.sh_degree_interval,
                                                           params.sh_degree), bg, f)
        summary.update({"psnr_init": round(float(np.mean(init_eval["psnr"])), 3),
                        "ssim_init": round(float(np.mean(init_eval["ssim"])), 4),
                        "psnr": round(float(np.mean(final["psnr"])), 3),
                        "ssim": round(float(np.mean(final["ssim"])), 4),
                        "eval_views": [c.name for c in test_cams]})
        if report_dir is not None:
            path = Path(report_dir) / "heldout_side_by_side.png"
            write_side_by_side(path, final["renders"])
            summary["side_by_side"] = str(path)
    return summary


def _checked_device(params: TrainParams) -> str:
    """The device to train on, after refusing impossible settings."""
    device = resolve_device(params.device)
    if device.startswith("cuda:"):
        device = "cuda"  # gsplat renders on the current CUDA device
    if params.iterations is not None and params.iterations < 1:
        raise InputError(f"--iterations must be >= 1, got {params.iterations}")
    if params.downscale is not None and params.downscale < 1:
        raise InputError(f"--downscale must be >= 1, got {params.downscale}")
    if params.cpu_budget_s <= 0:
        raise InputError(f"cpu_budget_s must be > 0, got {params.cpu_budget_s}")
    return device


def replanned_total(step: int, elapsed_s: float, s_per_step: float, budget_s: float) -> int:
    """The iteration count that ends the CPU budget at the latest pace, after ``step`` (0-based) ran."""
    left = max(budget_s - elapsed_s, 0.0)
    more = math.floor(left / max(s_per_step, 1e-9) + 1e-6)  # 50 s / 0.1 s is 500 steps, not 499.99
    return int(min(FULL_ITERATIONS, max(step + 2, step + 1 + more)))


class _TrainLoop:
    """The optimisation: Adam per parameter group, the densification strategy, the means' learning
    rate decay, and on CPU the number of steps chosen after ``CALIBRATION_STEPS`` timed ones."""

    def __init__(self, p: dict, renderer, params: TrainParams, scene_scale: float, bg, f: int,
                 progress: ProgressFn, *, total: int | None) -> None:
        import torch

        from splatscan.reconstruct.metrics import ssim

        self.ssim = ssim
        self.p, self.renderer, self.params, self.bg, self.f, self.progress = p, renderer, params, bg, f, progress
        self.lrs = {"means": params.lr_means * scene_scale, "scales": params.lr_scales, "quats": params.lr_quats,
                    "opacities": params.lr_opacities, "sh0": params.lr_sh0, "shN": params.lr_shN}
        self.optimizers = {k: torch.optim.Adam([{"params": [p[k]], "lr": lr, "name": k}], eps=1e-15)
                           for k, lr in self.lrs.items()}
        self.total = total  # None: chosen after calibration
        self.strategy = make_strategy(params, renderer)
        self.state = self.strategy.initialize_state(scene_scale=scene_scale)
        self.losses: list[float] = []
        self.train_s = 0.0
        self.densify_stopped_at: int | None = None  # CPU budget: the step densification stopped at

    def run(self, train: list, rng: np.random.Generator) -> None:
        t0 = time.perf_counter()
        step = 0
        budgeted = self.total is None
        lap = (0, t0)  # (step, time) at the start of the current re-planning window
        while self.total is None or step < self.total:
            cam, gt = train[int(rng.integers(len(train)))]
            self.losses.append(self.step(step, cam, gt))
            if self.total is None and step + 1 == CALIBRATION_STEPS:
                self.calibrate(step, (time.perf_counter() - t0) / CALIBRATION_STEPS)
            elif budgeted and (step + 1) % REPLAN_EVERY == 0:
                now = time.perf_counter()
                self.replan(step, now - t0, (now - lap[1]) / (step + 1 - lap[0]))
                lap = (step + 1, now)
            # every step: the progress callback is where a cancelled job stops (the service's
            # writer throttles what it stores)
            left = ""
            if self.total is not None:
                left_s = (time.perf_counter() - t0) / (step + 1) * (self.total - step - 1)
                left = f", about {left_s / 60:.0f} min left" if left_s >= 60 else f", {left_s:.0f} s left"
            self.progress((step + 1) / (self.total or FULL_ITERATIONS),
                          f"step {step + 1}/{self.total or '?'} loss {self.losses[-1]:.4f} "
                          f"n={self.p['means'].shape[0]}{left}")
            step += 1
        self.train_s = time.perf_counter() - t0

    def step(self, step: int, cam: Camera, gt) -> float:
        params, p, optimizers = self.params, self.p, self.optimizers
        sh_degree = min(step // params.sh_degree_interval, params.sh_degree)
        pred, info = self.renderer(p, cam, sh_degree, self.bg)
        self.strategy.step_pre_backward(p, optimizers, self.state, step, info)
        l1 = (pred - gt).abs().mean()
        loss = (1 - params.ssim_lambda) * l1 + params.ssim_lambda * (1 - self.ssim(pred, gt))
        loss.backward()
        for opt in optimizers.values():
            opt.step()
        # after the step, as gsplat's simple_trainer; SimpleStrategy reads means.grad, so
        # gradients are cleared only afterwards
        self.strategy.step_post_backward(p, optimizers, self.state, step, info, packed=False)
        for opt in optimizers.values():
            opt.zero_grad(set_to_none=True)
        horizon = self.total or FULL_ITERATIONS
        for g in optimizers["means"].param_groups:  # decays to 1 % over the run
            g["lr"] = self.lrs["means"] * 0.01 ** (min(step + 1, horizon) / horizon)
        return float(loss.item())

    def replan(self, step: int, elapsed_s: float, s_per_step: float) -> None:
        """CPU budget: a step costs more as densification adds Gaussians, so the number of steps
        is chosen again from the latest steps' pace; densification (and its opacity resets)
        stops once half the budget is spent, after which the pace holds and the plan with it."""
        budget = self.params.cpu_budget_s
        if elapsed_s >= DENSIFY_SHARE * budget and self.strategy.refine_stop_iter > step + 1:
            self.strategy.refine_stop_iter = step + 1
            self.densify_stopped_at = step + 1
        self.total = replanned_total(step, elapsed_s, s_per_step, budget)
        self.progress((step + 1) / self.total,
                      f"CPU training: {self.total} iterations (re-planned at step {step + 1}: {s_per_step:.2f} s/step "
                      f"now, {elapsed_s / 60:.1f} of {budget / 60:.0f} min spent, "
                      f"n={self.p['means'].shape[0]})")

    def calibrate(self, step: int, s_per_step: float) -> None:
        params = self.params
        total = int(min(FULL_ITERATIONS, max(CALIBRATION_STEPS, params.cpu_budget_s // s_per_step)))
        self.total = total
        plan = (f"CPU training: {total} iterations at 1/{self.f} resolution, about "
                f"{total * s_per_step / 60:.0f} min ({s_per_step:.2f} s/step measured; "
                f"budget {params.cpu_budget_s / 60:.0f} min, set iterations to choose)")
        log.info(plan)
        self.progress(step / total, plan)
