"""Rasterizer benchmark: time per 768x768 view of alpha + median depth for a 1M-Gaussian
synthetic room, cpu (numba) vs torch (pure PyTorch; and rasterize_torch with the numba
compositor, the trainer's CPU path) vs the float64 reference (on a crop, extrapolated), with
each backend's peak memory; plus, when a synthetic scan is given or can be generated, the
agreement of rendered median depth with the ground-truth primitive depth.

    python bench/render.py [--gaussians 1000000] [--views 4] [--scan DIR | --synth]

Each backend runs in its own subprocess so that its peak RSS is its own. Writes
bench/results/render.json and prints a table (ratios against the cpu backend, same run)."""

from __future__ import annotations

import argparse
import json
import os
import resource
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))
from _results import write_json  # noqa: E402

SIZE = (8.0, 6.0, 3.0)  # room length, width, height (m)


def room_scene(n: int, seed: int = 0):
    """Flat surface Gaussians (spacing-sized discs, INRIA-like) on the walls, floor and ceiling of
    a box room and on the faces of a dozen box objects; SH degree 3."""
    from scipy.spatial.transform import Rotation

    from splatscan.scene import GaussianScene

    rng = np.random.default_rng(seed)
    L, W, H = SIZE
    planes = [((0, 0, 0), (L, 0, 0), (0, W, 0)), ((0, 0, H), (L, 0, 0), (0, W, 0)),
              ((0, 0, 0), (L, 0, 0), (0, 0, H)), ((0, W, 0), (L, 0, 0), (0, 0, H)),
              ((0, 0, 0), (0, W, 0), (0, 0, H)), ((L, 0, 0), (0, W, 0), (0, 0, H))]
    for _ in range(12):
        c = rng.uniform([1, 1, 0], [L - 1, W - 1, 0])
        s = rng.uniform(0.3, 1.2, 3)
        o = np.array([c[0], c[1], 0.0])
        planes += [(o + [0, 0, s[2]], (s[0], 0, 0), (0, s[1], 0)), (o, (s[0], 0, 0), (0, 0, s[2])),
                   (o + [0, s[1], 0], (s[0], 0, 0), (0, 0, s[2])), (o, (0, s[1], 0), (0, 0, s[2])),
                   (o + [s[0], 0, 0], (0, s[1], 0), (0, 0, s[2]))]
    areas = np.array([np.linalg.norm(np.cross(u, v)) for _, u, v in planes])
    counts = rng.multinomial(n, areas / areas.sum())
    means, quats, scales = [], [], []
    for (o, u, v), k in zip(planes, counts, strict=False):
        o, u, v = map(np.asarray, (o, u, v))
        a, b = rng.random((2, k))
        means.append(o + a[:, None] * u + b[:, None] * v)
        normal = np.cross(u, v) / np.linalg.norm(np.cross(u, v))
        base = Rotation.align_vectors([normal], [[0, 0, 1]])[0]
        spin = Rotation.from_rotvec(np.outer(rng.uniform(0, 2 * np.pi, k), [0, 0, 1]))
        quats.append((base * spin).as_quat()[:, [3, 0, 1, 2]])
        spacing = np.sqrt(np.linalg.norm(np.cross(u, v)) / max(k, 1))
        scales.append(np.column_stack([spacing * rng.uniform(0.6, 1.6, k), spacing * rng.uniform(0.6, 1.6, k),
                                       np.full(k, spacing * 0.05)]))
    means, quats, scales = np.concatenate(means), np.concatenate(quats), np.concatenate(scales)
    m = len(means)
    scene = GaussianScene.from_activated(means, scales, quats, rng.uniform(0.5, 0.99, m),
                                         rng.uniform(0.1, 0.9, (m, 3)), sh_degree=3)
    scene.sh[:, 1:] = rng.normal(0, 0.05, (m, 15, 3))
    return scene


def room_cameras(n_views: int, size: int = 768):
    """Views from the middle of the room at eye height, 90 degree field of view, turning."""
    from splatscan.scene import Camera

    L, W, _ = SIZE
    centre = np.array([L * 0.5, W * 0.5, 1.5])
    cams = []
    for i in range(n_views):
        yaw = 0.3 + 2 * np.pi * i / n_views
        fwd = np.array([np.cos(yaw), np.sin(yaw), 0.0])
        down = np.array([0.0, 0.0, -1.0])
        R = np.stack([np.cross(down, fwd), down, fwd])
        cams.append(Camera(f"v{i}", size, size, size / 2, size / 2, size / 2, size / 2, R, -R @ centre))
    return cams


def _peak_rss_mb() -> float:
    return resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024.0


def worker(backend: str, scene_path: str, n_views: int, crop: int, ref_pixels: int) -> dict:
    """Runs in a subprocess: time ``backend`` on the cached scene, return timings and peak RSS."""
    from splatscan.render import rasterize_batch
    from splatscan.scene import read_ply

    scene = read_ply(scene_path)
    cams = room_cameras(n_views)
    base_rss = _peak_rss_mb()
    res: dict = {"backend": backend, "gaussians": len(scene), "rss_after_load_mb": round(base_rss, 1)}
    if backend == "reference":
        from tests.render.reference import render_reference
        rng = np.random.default_rng(0)
        pix = rng.integers(0, 768, (ref_pixels, 2))
        t = time.perf_counter()
        render_reference(scene, cams[0], pixels=pix)
        dt = time.perf_counter() - t
        res.update(pixels=ref_pixels, seconds_crop=round(dt, 3), s_per_view=dt / ref_pixels * 768 * 768,
                   note=f"{ref_pixels} random pixels of view 0, time x {768 * 768 // ref_pixels} (pixels)")
    else:
        if backend == "cpu":  # compile (or load the numba cache) outside the timing
            t = time.perf_counter()
            next(rasterize_batch(scene.subset(np.arange(1000)), cams[:1], ("alpha", "median_depth"), "cpu"))
            res["warmup_s"] = round(time.perf_counter() - t, 3)
        scale = 1.0
        if backend == "torch" and crop < 768:  # a centre crop: same rays, fewer pixels
            from splatscan.scene import Camera
            off = (768 - crop) / 2
            cams = [Camera(c.name, crop, crop, c.fx, c.fy, c.cx - off, c.cy - off, c.R, c.t) for c in cams]
            scale = (768 / crop) ** 2
            res["note"] = f"{crop}x{crop} centre crop, time x {scale:.0f} (area)"
        wall, cpu = [], []
        t0 = time.perf_counter()
        if backend == "torch-numba":
            import torch

            from splatscan.render.torch_backend import SceneTensors, rasterize_torch
            st = SceneTensors.from_scene(scene)

            def views():
                with torch.no_grad():
                    for cam in cams:
                        yield {k: v.numpy() for k, v in rasterize_torch(
                            st.means, st.quats, st.log_scales, st.opacity_logits, st.sh, cam,
                            outputs=("alpha", "median_depth"), compositor="numba").items()}
            it = views()
        else:
            it = rasterize_batch(scene, cams, outputs=("alpha", "median_depth"), backend=backend)
        t, c = time.perf_counter(), time.process_time()
        for out in it:  # the first view also pays the per-scene preprocessing
            wall.append(time.perf_counter() - t)
            cpu.append(time.process_time() - c)
            last = out
            t, c = time.perf_counter(), time.process_time()
        steady = slice(1, None) if len(wall) > 1 else slice(None)
        res.update(s_per_view=float(np.mean(wall[steady])) * scale, cpu_s_per_view=float(np.mean(cpu[steady])) * scale,
                   first_view_s=wall[0] * scale, views=len(wall), total_s=round(time.perf_counter() - t0, 3),
                   median_valid_fraction=float(np.isfinite(last["median_depth"]).mean()))
        if backend == "cpu":
            import numba
            res["numba_threads"] = numba.get_num_threads()
    if backend == "torch-numba":  # the trainer's CPU path: one forward + backward of rgb + alpha
        import torch

        from splatscan.render.torch_backend import SceneTensors, rasterize_torch
        st = SceneTensors.from_scene(scene)
        params = [p.clone().requires_grad_(True) for p in (st.means, st.quats, st.log_scales, st.opacity_logits, st.sh)]
        steps = []
        for cam in cams[:2]:
            t, c = time.perf_counter(), time.process_time()
            out = rasterize_torch(*params, cam, outputs=("rgb", "alpha"), compositor="numba")
            (out["rgb"].sum() + out["alpha"].sum()).backward()
            steps.append((time.perf_counter() - t, time.process_time() - c))
        res["train_step_s"] = steps[-1][0]
        res["train_step_cpu_s"] = steps[-1][1]
    res["peak_rss_mb"] = round(_peak_rss_mb(), 1)
    return res


def depth_agreement(scan_dir: Path, backend: str = "cpu", max_views: int = 12) -> dict:
    """Median depth vs the generator's gt/depth/<view>.npy: fraction of pixels (with both
    defined) within 2 cm and 10 cm, and the coverage."""
    from splatscan.render import rasterize_batch
    from splatscan.scene import ScanDir

    scan = ScanDir(scan_dir)
    views = scan.view_names
    views = views[:: max(1, len(views) // max_views)][:max_views]
    scene = scan.gaussians()
    within2 = within10 = both = gt_px = 0
    errs = []
    t = time.perf_counter()
    rendered = rasterize_batch(scene, [scan.cameras[v] for v in views], ("median_depth",), backend)
    for v, out in zip(views, rendered, strict=False):
        gt = scan.gt.depth(v)
        if gt is None:
            raise SystemExit(f"{scan_dir}: no gt/depth/{v}.npy")
        md = out["median_depth"]
        ok_gt = np.isfinite(gt) & (gt > 0)
        ok = ok_gt & np.isfinite(md)
        e = np.abs(md[ok] - gt[ok])
        within2 += int((e <= 0.02).sum())
        within10 += int((e <= 0.10).sum())
        both += int(ok.sum())
        gt_px += int(ok_gt.sum())
        errs.append(e)
    e = np.concatenate(errs)
    return {"scan": str(scan_dir), "views": len(views), "gaussians": len(scene),
            "within_2cm": within2 / max(both, 1), "within_10cm": within10 / max(both, 1),
            "median_abs_error_m": float(np.median(e)) if len(e) else None,
            "coverage": both / max(gt_px, 1), "s_per_view": (time.perf_counter() - t) / max(len(views), 1)}


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--gaussians", type=int, default=1_000_000)
    ap.add_argument("--views", type=int, default=4)
    ap.add_argument("--torch-views", type=int, default=2)
    ap.add_argument("--ref-pixels", type=int, default=12, help="reference: pixels rendered (then extrapolated)")
    ap.add_argument("--torch-crop", type=int, default=256, help="torch: centre crop size (then extrapolated)")
    ap.add_argument("--scan", type=Path, help="a synthetic scan with gt/depth for the depth agreement")
    ap.add_argument("--synth", action="store_true", help="generate a small corridor scan for the agreement")
    ap.add_argument("--backends", default="cpu,torch-numba,torch,reference",
                    help="comma-separated subset of cpu, torch-numba, torch, reference")
    ap.add_argument("--worker", help=argparse.SUPPRESS)
    ap.add_argument("--scene-path", help=argparse.SUPPRESS)
    args = ap.parse_args()
    if args.worker:
        print(json.dumps(worker(args.worker, args.scene_path, args.views, args.torch_crop, args.ref_pixels)))
        return

    from splatscan.scene import write_ply

    results: dict = {"machine": {"cpus": os.cpu_count(), "load_avg": os.getloadavg()},
                     "image": [768, 768], "outputs": ["alpha", "median_depth"]}
    with tempfile.TemporaryDirectory() as tmp:
        scene_path = Path(tmp) / "room.ply"
        t = time.perf_counter()
        write_ply(room_scene(args.gaussians), scene_path)
        results["scene_build_s"] = round(time.perf_counter() - t, 2)
        runs = {}
        wanted = {b.strip() for b in args.backends.split(",")}
        plan = [("cpu", args.views), ("torch-numba", 3), ("torch", args.torch_views), ("reference", 1)]
        for backend, views in [(b, v) for b, v in plan if b in wanted]:
            cmd = [sys.executable, __file__, "--worker", backend, "--scene-path", str(scene_path),
                   "--views", str(views), "--torch-crop", str(args.torch_crop), "--ref-pixels", str(args.ref_pixels)]
            proc = subprocess.run(cmd, capture_output=True, text=True, env={**os.environ, "PYTHONPATH": str(ROOT)})
            if proc.returncode != 0:
                runs[backend] = {"error": proc.stderr.strip().splitlines()[-1] if proc.stderr else "failed"}
                print(proc.stderr[-2000:], file=sys.stderr)
                continue
            runs[backend] = json.loads(proc.stdout.strip().splitlines()[-1])
        results["backends"] = runs
    base = runs.get("cpu", {}).get("s_per_view")
    base_cpu = runs.get("cpu", {}).get("cpu_s_per_view")
    for r in runs.values():
        if base and "s_per_view" in r:
            r["ratio_vs_cpu"] = r["s_per_view"] / base
        if base_cpu and r.get("cpu_s_per_view"):
            r["cpu_time_ratio_vs_cpu"] = r["cpu_s_per_view"] / base_cpu
    if args.scan or args.synth:
        scan_dir = args.scan
        if scan_dir is None:
            scan_dir = Path(tempfile.mkdtemp(prefix="render_bench_")) / "corridor"
            subprocess.run([sys.executable, "-m", "splatscan", "synth", "--preset", "corridor", "--size", "small",
                            "--out", str(scan_dir)], check=True)
        results["depth_agreement"] = depth_agreement(scan_dir, max_views=16)
    out = ROOT / "bench" / "results" / "render.json"
    out.parent.mkdir(parents=True, exist_ok=True)
    write_json(out, results, indent=2)

    print(f"\n{args.gaussians:,} Gaussians, 768x768, alpha + median depth, {os.cpu_count()} CPUs "
          f"(load {results['machine']['load_avg'][0]:.1f})")
    print(f"{'backend':<12}{'s/view':>11}{'cpu-s/view':>12}{'x cpu':>10}{'x cpu (cpu-s)':>15}{'peak RSS MB':>13}  note")
    for name, r in runs.items():
        if "error" in r:
            print(f"{name:<12}{'error':>11}  {r['error']}")
            continue
        note = r.get("note", f"mean of {max(1, r.get('views', 1) - 1)} view(s) after the first")
        cpu_s = r.get("cpu_s_per_view", float("nan"))
        print(f"{name:<12}{r['s_per_view']:>11.3f}{cpu_s:>12.3f}{r.get('ratio_vs_cpu', float('nan')):>10.1f}"
              f"{r.get('cpu_time_ratio_vs_cpu', float('nan')):>15.1f}{r['peak_rss_mb']:>13.0f}  {note}")
        if "train_step_s" in r:
            print(f"{'':<12}forward + backward of rgb + alpha (one training step's render): "
                  f"{r['train_step_s']:.3f} s ({r['train_step_cpu_s']:.3f} cpu-s)")
    if "first_view_s" in runs.get("cpu", {}):
        print(f"cpu first view (with per-scene preprocessing): {runs['cpu']['first_view_s']:.3f} s")
    if "depth_agreement" in results:
        d = results["depth_agreement"]
        print(f"\nmedian depth vs gt ({d['views']} views of {d['scan']}): {d['within_2cm']:.1%} within 2 cm, "
              f"{d['within_10cm']:.1%} within 10 cm (coverage {d['coverage']:.1%})")
    print(f"-> {out}")


if __name__ == "__main__":
    main()
