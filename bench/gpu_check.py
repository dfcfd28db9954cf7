"""The GPU path in one run: every CUDA test, the gsplat depth pass against the CPU
one, a short 3DGS training and OWLv2 + SAM throughput, on a lent CUDA machine in under 8 minutes.

    bash bench/gpu_check.sh            # sets up an environment, then runs this
    python bench/gpu_check.py [--cpu-smoke] [--out bench/results/gpu.json] [--budget 420]

Parts, each in its own process with its own time limit, so that one failing (or hanging, or
crashing the interpreter) never loses the others; each is recorded as
{"status": "ok" | "failed" | "skipped", "seconds", ...figures, "error"}:

- gsplat_build: gsplat's CUDA kernels, JIT-compiled (for this GPU's architecture only) in the
  background while ``prepare`` runs.
- prepare: the medium synthetic corridor (seed 0, as ``generate_scan`` makes it): its 800
  cameras and 487k Gaussians for the depth pass, and every 4th frame's 8 views (200 at 384 px)
  rendered by exact ray casting, with 20k surface points, for the training.
- tests: ``pytest -m gpu`` over the test files that mark tests ``gpu``.
- depth: median depth (the codebook's depth pass) of 200 views through the gsplat backend
  against the numba CPU backend on 24 of them: share of pixels within 1 cm, median and p99
  absolute difference, views/s each and their ratio.
- train: 600 iterations of 3DGS on CUDA (gsplat) on the 200 views: iterations/s and held-out PSNR.
- detect: the paper's OWLv2-L/14 + SAM ViT-H (random weights, full-size architectures) on
  768 px images, 20 boxes per image, at batch 1, 4 and 8: images/s.

``--cpu-smoke`` runs every part tiny on the CPU (small corridor, 48 px views, a few thousand
Gaussians, 5 training steps, tiny OWLv2 and SAM) so that the plumbing can be tested without a
GPU; without it and without CUDA every part is skipped. Writes --out (bench/results/gpu.json)
and prints a table.
"""

from __future__ import annotations

import argparse
import json
import os
import pickle
import platform
import shutil
import signal
import subprocess
import sys
import time
import traceback
from pathlib import Path

import numpy as np
from _results import write_json  # noqa: E402

ROOT = Path(__file__).resolve().parents[1]
sys.path[:0] = [str(ROOT), str(ROOT / "shared")]

ORDER = ("gsplat_build", "prepare", "tests", "depth", "train", "detect")
LIMITS = {"gsplat_build": 330, "prepare": 150, "tests": 100, "depth": 100, "train": 120, "detect": 150}
NEEDS = {"depth": "prepare", "train": "prepare"}
SIZES = {
    "gpu": dict(size="medium", spacing=None, train_every=4, view_px=None, depth_gpu_views=200, depth_cpu_views=24,
                depth_cap_s=40, iterations=600, init_points=20000, test_every=8, eval_views=16, det_views=16,
                det_size=768),
    "smoke": dict(size="small", spacing=0.25, train_every=5, view_px=48, depth_gpu_views=4, depth_cpu_views=2,
                  depth_cap_s=5, iterations=5, init_points=500, test_every=2, eval_views=2, det_views=4, det_size=64),
}
BATCHES = (1, 4, 8)


class Skip(Exception):
    """The part cannot run here (no CUDA, a part it needs did not succeed)."""


# -- parts (each runs in a child process: --part NAME) --------------------------------------

def cuda_ok(ctx) -> bool:
    if ctx["smoke"]:
        return False
    import torch

    return torch.cuda.is_available()


def part_gsplat_build(ctx) -> dict:
    if not cuda_ok(ctx):
        raise Skip("no CUDA")
    import torch

    major, minor = torch.cuda.get_device_capability()
    os.environ.setdefault("TORCH_CUDA_ARCH_LIST", f"{major}.{minor}")
    os.environ.setdefault("MAX_JOBS", str(max(1, (os.cpu_count() or 8) - 2)))
    import gsplat
    from gsplat.cuda._backend import _C

    if _C is None:
        raise RuntimeError("gsplat's CUDA extension did not build (no CUDA toolkit / nvcc found?)")
    return {"gsplat": gsplat.__version__, "arch": os.environ["TORCH_CUDA_ARCH_LIST"],
            "headline": f"gsplat {gsplat.__version__} built for sm_{major}{minor}"}


def _scaled(cam, px):
    from splatscan.scene import Camera

    if px is None:
        return cam
    s = px / cam.width
    return Camera(cam.name, px, px, cam.fx * s, cam.fy * s, cam.cx * s, cam.cy * s, cam.R, cam.t, cam.image_name)


def part_prepare(ctx) -> dict:
    from PIL import Image

    from splatscan.reconstruct.train import frame_of
    from splatscan.scene import ScanDir
    from splatscan.synthetic.gaussians import GaussianConfig, sample_gaussians
    from splatscan.synthetic.generate import render_view
    from splatscan.synthetic.scenes import build_scene

    cfg, work = ctx["cfg"], ctx["work"]
    scene = build_scene("corridor", cfg["size"], 0)
    spec = scene.size
    gcfg = GaussianConfig(spacing=cfg["spacing"] or spec.gaussian_spacing, floater_fraction=spec.floater_fraction)
    gaussians, _ = sample_gaussians(scene, gcfg, np.random.default_rng([0, 5]))
    cams = [_scaled(c, cfg["view_px"]) for c in scene.cameras]
    np.savez(work / "gaussians.npz", means=gaussians.means, quats=gaussians.quats, log_scales=gaussians.log_scales,
             opacity_logits=gaussians.opacity_logits, sh=gaussians.sh)
    frames = set(sorted({frame_of(c.name) for c in cams})[::cfg["train_every"]])
    train_cams = [c for c in cams if frame_of(c.name) in frames]
    shutil.rmtree(work / "train_scan", ignore_errors=True)
    scan = ScanDir.create(work / "train_scan", "gpu-check-corridor", scene.classes, exist_ok=True)
    (scan.root / "images").mkdir(exist_ok=True)
    for k, cam in enumerate(train_cams):
        img, _, _ = render_view(scene, cam, np.random.default_rng([0, 9, k]))
        Image.fromarray(img).save(scan.images_dir / f"{cam.name}.png", compress_level=1)
    surface = np.flatnonzero(gaussians.opacities > 0.5)
    pick = np.random.default_rng([0, 6]).choice(surface, size=min(cfg["init_points"], len(surface)), replace=False)
    with open(work / "cameras.pkl", "wb") as fh:
        pickle.dump({"depth": cams, "train": train_cams, "xyz": gaussians.means[pick].astype(np.float64),
                     "rgb": gaussians.base_colors[pick].astype(np.float64)}, fh)
    return {"scene": f"corridor {cfg['size']} s0", "gaussians": len(gaussians), "views": len(cams),
            "train_views": len(train_cams), "image_size": cams[0].width,
            "headline": f"{len(gaussians)} Gaussians, {len(cams)} views, {len(train_cams)} rendered"}


def gpu_test_files() -> list[str]:
    return sorted(str(p.relative_to(ROOT)) for p in (ROOT / "tests").rglob("test_*.py")
                  if "mark.gpu" in p.read_text(errors="ignore"))


def part_tests(ctx) -> dict:
    import xml.etree.ElementTree as ET

    cuda = cuda_ok(ctx)
    if not (cuda or ctx["smoke"]):
        raise Skip("no CUDA")
    files = gpu_test_files()
    xml = ctx["work"] / "tests.xml"
    xml.unlink(missing_ok=True)
    build = ctx["work"] / "gsplat_build.json"
    no_gsplat = cuda and (not build.is_file() or json.loads(build.read_text())["status"] != "ok")
    select = ["-k", "not gsplat"] if no_gsplat else []  # it would compile gsplat again, past this part's limit
    env = {**os.environ, "PYTEST_DISABLE_PLUGIN_AUTOLOAD": "1"}  # the GPU tests need none; loading all costs seconds
    proc = subprocess.run([sys.executable, "-m", "pytest", "-m", "gpu", "-p", "no:cacheprovider", "-q", "-rA",
                           f"--junitxml={xml}", *select, *files], cwd=ROOT, env=env, capture_output=True, text=True)
    if not xml.is_file():
        raise RuntimeError(f"pytest exited {proc.returncode} without a report: {(proc.stdout + proc.stderr)[-1500:]}")
    root = ET.parse(xml).getroot()
    suites = [root] if root.tag == "testsuite" else list(root.iter("testsuite"))
    count = {k: sum(int(s.get(k, 0)) for s in suites) for k in ("tests", "failures", "errors", "skipped")}
    bad = [f"{c.get('classname')}::{c.get('name')}" for c in root.iter("testcase")
           if c.find("failure") is not None or c.find("error") is not None]
    res = {"files": files, "passed": count["tests"] - count["failures"] - count["errors"] - count["skipped"],
           "failed": count["failures"] + count["errors"], "skipped": count["skipped"], "failing": bad,
           "pytest_rc": proc.returncode, "deselected": "gsplat tests (gsplat_build failed)" if no_gsplat else None}
    res["headline"] = f"{res['passed']} passed, {res['failed']} failed, {res['skipped']} skipped"
    if res["failed"] or proc.returncode not in (0, 5):
        res["error"] = f"pytest: {res['headline']}; " + (proc.stdout + proc.stderr)[-1500:]
    return res


def _load_gaussians(work: Path):
    from splatscan.scene import GaussianScene

    with np.load(work / "gaussians.npz") as z:
        return GaussianScene(z["means"], z["quats"], z["log_scales"], z["opacity_logits"], z["sh"])


def _timed_views(it, cap_s: float) -> tuple[list[np.ndarray], float]:
    """Depth maps of an iterator of views (stopping after ``cap_s``) and the seconds per view
    after the first (which also pays the per-scene upload)."""
    outs, times, t0 = [], [], time.perf_counter()
    t = t0
    for out in it:
        outs.append(out["median_depth"])
        times.append(time.perf_counter() - t)
        t = time.perf_counter()
        if t - t0 > cap_s:
            break
    return outs, float(np.mean(times[1:] or times))


def _agreement(cpu: list[np.ndarray], gpu: list[np.ndarray]) -> dict:
    """Means over views of: the share of pixels within 1 cm, the median and p99 absolute
    difference (pixels with a depth in both), the share of pixels with a depth in one only."""
    rows = []
    for a, b in zip(cpu, gpu, strict=False):
        both = np.isfinite(a) & np.isfinite(b)
        if not both.any():
            continue
        d = np.abs(a[both] - b[both])
        rows.append(((d < 0.01).mean(), np.median(d), np.percentile(d, 99), (np.isfinite(a) != np.isfinite(b)).mean()))
    m = np.mean(rows, axis=0) if rows else np.full(4, np.nan)
    return {"compared_views": len(rows), "share_within_1cm": float(m[0]), "median_abs_diff_m": float(m[1]),
            "p99_abs_diff_m": float(m[2]), "share_valid_mismatch": float(m[3])}


def part_depth(ctx) -> dict:
    import torch

    from splatscan.render import rasterize_batch
    from splatscan.render.torch_backend import SceneTensors, rasterize_scene_torch

    cuda = cuda_ok(ctx)
    if not (cuda or ctx["smoke"]):
        raise Skip("no CUDA")
    cfg, work = ctx["cfg"], ctx["work"]
    scene = _load_gaussians(work)
    with open(work / "cameras.pkl", "rb") as fh:
        cams = pickle.load(fh)["depth"]
    n_gpu, n_cpu = cfg["depth_gpu_views"], cfg["depth_cpu_views"]
    gpu_cams = cams[::max(1, len(cams) // n_gpu)][:n_gpu]
    pick = set(range(0, len(gpu_cams), max(1, len(gpu_cams) // n_cpu))[:n_cpu])
    cpu_cams = [c for i, c in enumerate(gpu_cams) if i in pick]
    gpu_cams = cpu_cams + [c for i, c in enumerate(gpu_cams) if i not in pick]  # the compared views first
    try:
        import gsplat  # noqa: F401
        have_gsplat = cuda
    except ImportError:
        have_gsplat = False
    device = "cuda" if cuda else "cpu"
    if have_gsplat:
        path = "rasterize_batch(backend='gsplat')"
        def gpu_views(cs):
            return rasterize_batch(scene, cs, ("median_depth",), backend="gsplat")
    else:
        path = f"torch compositor on {device} (the gsplat backend's median-depth path; gsplat not importable)"
        def gpu_views(cs):
            st = SceneTensors.from_scene(scene, device)
            return (rasterize_scene_torch(st, c, ("median_depth",)) for c in cs)

    small = scene.subset(np.arange(min(1000, len(scene))))
    next(iter(rasterize_batch(small, cpu_cams[:1], ("median_depth",), backend="cpu")))  # numba compile / cache load
    cap = cfg["depth_cap_s"]
    cpu_out, cpu_s = _timed_views(rasterize_batch(scene, cpu_cams, ("median_depth",), backend="cpu"), cap)
    list(gpu_views(gpu_cams[:1]))
    if cuda:
        torch.cuda.synchronize()
    gpu_out, gpu_s = _timed_views(gpu_views(gpu_cams), cap)
    res = {"gpu_path": path, "gaussians": len(scene), "image_size": gpu_cams[0].width, "gpu_views": len(gpu_out),
           "cpu_views": len(cpu_out), "numba_threads": _numba_threads(), **_agreement(cpu_out, gpu_out),
           "cpu_views_per_s": 1.0 / cpu_s, "gpu_views_per_s": 1.0 / gpu_s, "speedup": cpu_s / gpu_s,
           "note": "agreement on the views both rendered, over the pixels with a depth in both; each side's "
                   f"views/s over its views after the first (at most {cap} s each)"}
    res["headline"] = (f"{res['share_within_1cm']:.1%} within 1 cm, median {res['median_abs_diff_m'] * 1000:.2f} mm;"
                       f" {res['gpu_views_per_s']:.1f} vs {res['cpu_views_per_s']:.1f} views/s ({res['speedup']:.1f}x)")
    return res


def _numba_threads() -> int:
    import numba

    return int(numba.get_num_threads())


def part_train(ctx) -> dict:
    from splatscan.reconstruct import train as T
    from splatscan.scene import ScanDir

    cuda = cuda_ok(ctx)
    if not (cuda or ctx["smoke"]):
        raise Skip("no CUDA")
    cfg, work = ctx["cfg"], ctx["work"]
    with open(work / "cameras.pkl", "rb") as fh:
        d = pickle.load(fh)
    scan = ScanDir(work / "train_scan")
    scan.__dict__["cameras"] = {c.name: c for c in d["train"]}  # no pycolmap needed to read sparse/0
    scan.write_gaussians = lambda gaussians: None
    T.sparse_points = lambda _scan: (d["xyz"], d["rgb"])
    n = cfg["iterations"]
    params = T.TrainParams(iterations=n, device="cuda" if cuda else "cpu", downscale=1,
                           sh_degree_interval=max(1, n // 4), refine_start=max(1, n // 6),
                           refine_every=max(1, n // 6), reset_every=10 * n, test_every=cfg["test_every"],
                           max_eval_views=cfg["eval_views"], seed=0)
    s = T.train_gaussians(scan, params)
    res = {k: s.get(k) for k in ("renderer", "device", "iterations", "n_init", "n_gaussians", "train_views",
                                 "test_views", "psnr_init", "psnr", "ssim", "final_loss")}
    res.update(image_size=d["train"][0].width, eval_views=len(s.get("eval_views", [])), train_seconds=s["seconds"],
               iterations_per_s=s["iterations"] / s["seconds"],
               note=f"cameras and {s['n_init']} SfM points (surface samples) handed over in memory; "
                    "PSNR on the held-out frames' views (every test_every-th frame)")
    res["headline"] = f"{res['iterations_per_s']:.1f} it/s, PSNR {res['psnr_init']} -> {res['psnr']} dB"
    return res


def _detector(ctx):
    from splatscan.detect.classes import ClassSpec
    from splatscan.detect.owlv2_sam import Owlv2SamConfig, Owlv2SamDetector

    if not ctx["smoke"]:
        from bench.detect import OWLV2_L14, full_detector

        return full_detector(OWLV2_L14, "vit_h", "cuda", 20), "owlv2-L/14 + sam vit_h (random weights)"
    from splatscan.detect.tiny import make_tiny_owlv2, make_tiny_sam

    work = ctx["work"]
    owl, sam = make_tiny_owlv2(work / "tiny_owlv2"), make_tiny_sam(work / "tiny_sam.pth")
    specs = [ClassSpec(c, c, 0.0) for c in ("door", "window", "lamp")]
    det = Owlv2SamDetector.from_files(owl, sam, specs, device="cpu",
                                      config=Owlv2SamConfig(min_confidence=0.0, max_boxes=20, nms_iou=1.0))
    return det, "tiny owlv2 + tiny sam (random weights)"


def part_detect(ctx) -> dict:
    import torch

    from splatscan.detect.tiny import blob_image

    cuda = cuda_ok(ctx)
    if not (cuda or ctx["smoke"]):
        raise Skip("no CUDA")
    cfg = ctx["cfg"]
    t0 = time.perf_counter()
    det, models = _detector(ctx)
    build_s = time.perf_counter() - t0
    size = cfg["det_size"]
    imgs = [blob_image(size, size, i) for i in range(max(BATCHES))]
    rows = {}
    for b in BATCHES:
        det.detect_batch([f"w{i}" for i in range(b)], imgs[:b])  # warm-up: kernels, allocator
        if cuda:
            torch.cuda.synchronize()
            torch.cuda.reset_peak_memory_stats()
        n, t = 0, time.perf_counter()
        while n < max(cfg["det_views"], b):
            det.detect_batch([f"v{n + i}" for i in range(b)], imgs[:b])
            n += b
        if cuda:
            torch.cuda.synchronize()
        dt = time.perf_counter() - t
        rows[str(b)] = {"images": n, "seconds": round(dt, 3), "images_per_s": n / dt,
                        "peak_gpu_mb": torch.cuda.max_memory_allocated() / 2**20 if cuda else None}
    return {"models": models, "device": "cuda" if cuda else "cpu", "image_size": size, "boxes_per_image": 20,
            "build_seconds": round(build_s, 2), "batches": rows,
            "headline": ", ".join(f"b{b} {r['images_per_s']:.2f}" for b, r in rows.items()) + " images/s"}


PARTS = {"gsplat_build": part_gsplat_build, "prepare": part_prepare, "tests": part_tests, "depth": part_depth,
         "train": part_train, "detect": part_detect}


def child(name: str, args) -> None:
    t0 = time.perf_counter()
    if args.cpu_smoke:
        os.environ["CUDA_VISIBLE_DEVICES"] = ""
    ctx = {"smoke": args.cpu_smoke, "cfg": SIZES["smoke" if args.cpu_smoke else "gpu"], "work": args.work}
    try:
        if name == args.fail_part:
            raise RuntimeError(f"failure injected into '{name}' (--fail-part)")
        doc = {"status": "ok", **PARTS[name](ctx)}
    except Skip as exc:
        doc = {"status": "skipped", "error": str(exc)}
    except Exception as exc:  # recorded; the driver goes on with the other parts
        doc = {"status": "failed", "error": f"{type(exc).__name__}: {exc}",
               "traceback": traceback.format_exc()[-3000:]}
    if doc.get("error") and doc["status"] == "ok":
        doc["status"] = "failed"
    doc["seconds"] = round(time.perf_counter() - t0, 2)
    write_json(args.work / f"{name}.json", doc, indent=1)


# -- driver ---------------------------------------------------------------------------------

def start(name: str, args) -> dict:
    cmd = [sys.executable, str(Path(__file__).resolve()), "--part", name, "--work", str(args.work)]
    cmd += ["--cpu-smoke"] * args.cpu_smoke + (["--fail-part", args.fail_part] if args.fail_part else [])
    (args.work / f"{name}.json").unlink(missing_ok=True)
    log = open(args.work / f"{name}.log", "w")
    env = {**os.environ, "PYTHONUNBUFFERED": "1"}
    proc = subprocess.Popen(cmd, stdout=log, stderr=subprocess.STDOUT, start_new_session=True, env=env, cwd=ROOT)
    return {"name": name, "proc": proc, "log": log, "t0": time.perf_counter()}


def finish(run: dict, args, limit: float) -> dict:
    name, proc = run["name"], run["proc"]
    try:
        proc.wait(timeout=max(0.0, limit - (time.perf_counter() - run["t0"])))
        timed_out = False
    except subprocess.TimeoutExpired:
        os.killpg(proc.pid, signal.SIGKILL)
        proc.wait()
        timed_out = True
    run["log"].close()
    seconds = round(time.perf_counter() - run["t0"], 2)  # until waited for; the child's own figure when it has one
    tail = (args.work / f"{name}.log").read_text(errors="replace")[-1500:]
    result = args.work / f"{name}.json"
    if timed_out:
        doc = {"status": "failed", "error": f"timed out after {limit:.0f} s", "log_tail": tail}
    elif result.is_file():
        doc = json.loads(result.read_text())
    else:
        doc = {"status": "failed", "error": f"the part's process exited {proc.returncode} without a result",
               "log_tail": tail}
    return {"status": doc.pop("status"), "seconds": doc.pop("seconds", seconds), **doc}


def machine() -> dict:
    info = {"python": platform.python_version(), "executable": sys.executable, "cpu_count": os.cpu_count(),
            "host": platform.node()}
    try:
        import torch

        info.update(torch=torch.__version__, torch_cuda=torch.version.cuda, cuda_available=torch.cuda.is_available())
        if torch.cuda.is_available():
            info["gpu"] = torch.cuda.get_device_name(0)
            info["gpu_capability"] = ".".join(map(str, torch.cuda.get_device_capability(0)))
    except Exception as exc:
        info.update(torch=None, cuda_available=False, torch_error=f"{type(exc).__name__}: {exc}")
    try:
        smi = subprocess.run(["nvidia-smi", "--query-gpu=name,driver_version,memory.total", "--format=csv,noheader"],
                             capture_output=True, text=True, timeout=20)
        info["nvidia_smi"] = smi.stdout.strip() or smi.stderr.strip()
    except (OSError, subprocess.TimeoutExpired) as exc:
        info["nvidia_smi"] = f"unavailable ({exc})"
    return info


def table(doc: dict) -> str:
    m = doc["machine"]
    head = (f"{m.get('gpu') or 'no GPU'} | torch {m.get('torch')} (CUDA {m.get('torch_cuda')}) | {doc['mode']} | "
            f"{doc['total_seconds']:.0f} s in all")
    lines = [head, f"{'part':<13} {'status':<8} {'s':>6}  result"]
    for name, p in doc["parts"].items():
        what = p.get("headline") or (p.get("error") or "").split("\n")[0][:100]
        lines.append(f"{name:<13} {p['status']:<8} {p['seconds']:>6.1f}  {what}")
    return "\n".join(lines)


def drive(args) -> dict:
    t_start = time.perf_counter()
    deadline = t_start + args.budget
    info = machine()
    doc = {"bench": "gpu_check", "mode": "cpu-smoke" if args.cpu_smoke else "gpu",
           "started": time.strftime("%Y-%m-%dT%H:%M:%S%z"), "machine": info,
           "environment": {"how": os.environ.get("SPLATSCAN_GPU_ENV", "as started (not through gpu_check.sh)"),
                           "setup_seconds": float(os.environ.get("SPLATSCAN_GPU_SETUP_S") or 0)},
           "budget_s": args.budget, "parts": {}}
    parts = doc["parts"]
    cuda = bool(info.get("cuda_available")) and not args.cpu_smoke
    if not (cuda or args.cpu_smoke):
        parts.update({name: {"status": "skipped", "seconds": 0.0, "error": "no CUDA"} for name in ORDER})
    else:
        build = start("gsplat_build", args) if cuda else None
        for name in ("prepare", "detect", "gsplat_build", "tests", "depth", "train"):
            left = deadline - time.perf_counter()
            building = build is not None and build["proc"].poll() is None
            if name == "gsplat_build":
                parts[name] = (finish(build, args, min(LIMITS[name], deadline - build["t0"])) if build else
                               {"status": "skipped", "seconds": 0.0, "error": "no CUDA (cpu smoke)"})
            elif name in NEEDS and parts[NEEDS[name]]["status"] != "ok":
                parts[name] = {"status": "skipped", "seconds": 0.0,
                               "error": f"needs '{NEEDS[name]}', which did not succeed"}
            elif left < 10:
                parts[name] = {"status": "skipped", "seconds": 0.0,
                               "error": f"no time left of the {args.budget:.0f} s budget"}
            else:
                parts[name] = finish(start(name, args), args, min(LIMITS[name], left))
            if name == "detect" and building:
                parts[name]["note"] = "ran while gsplat_build compiled on the CPUs"
        parts = doc["parts"] = {k: parts[k] for k in ORDER}
    doc["total_seconds"] = round(time.perf_counter() - t_start + doc["environment"]["setup_seconds"], 2)
    doc["counts"] = {s: sum(p["status"] == s for p in parts.values()) for s in ("ok", "failed", "skipped")}
    args.out.parent.mkdir(parents=True, exist_ok=True)
    write_json(args.out, doc, indent=1)
    return doc


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--cpu-smoke", action="store_true", help="every part tiny on the CPU (tests the plumbing)")
    ap.add_argument("--out", type=Path, default=ROOT / "bench" / "results" / "gpu.json")
    ap.add_argument("--work", type=Path, default=Path(os.environ.get("TMPDIR", "/tmp")) / "splatscan-gpu-check")
    ap.add_argument("--budget", type=float, default=420.0, help="seconds for all parts together")
    ap.add_argument("--fail-part", choices=ORDER, help="make this part fail (to test that the others go on)")
    ap.add_argument("--part", choices=ORDER, help=argparse.SUPPRESS)
    args = ap.parse_args()
    args.work = args.work.resolve()
    args.work.mkdir(parents=True, exist_ok=True)
    if args.part:
        child(args.part, args)
        return
    doc = drive(args)
    print(table(doc))
    print(f"wrote {args.out}")


if __name__ == "__main__":
    main()
