"""SfM (and a small CPU 3DGS) on a synthetic 360° video: 50 frames -> 400 views.

    python bench/sfm.py [--frames 50] [--width 1024] [--size 256] [--features 2048]
                        [--matcher sequential] [--mapper incremental] [--train-steps 300]

Renders the corridor video (splatscan.synthetic), ingests it, runs pycolmap with the rig and
compares the registered poses with the true ones after a Umeyama similarity. The ratio
column is each step's time against SIFT extraction, measured in the same run. Then trains
3DGS on CPU (small images) and reports held-out PSNR against its initialisation.
Writes bench/results/sfm.json."""

from __future__ import annotations

import argparse
import json
import shutil
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).parents[1]
sys.path.insert(0, str(ROOT / "shared"))
sys.path.insert(0, str(ROOT / "bench"))
from _results import write_json  # noqa: E402


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("--frames", type=int, default=50)
    ap.add_argument("--width", type=int, default=1024)
    ap.add_argument("--size", type=int, default=256)
    ap.add_argument("--features", type=int, default=2048)
    ap.add_argument("--overlap", type=int, default=3)
    ap.add_argument("--peak-threshold", type=float, default=0.002, help="SIFT (COLMAP: 0.0067); the synthetic "
                    "walls are low-contrast")
    ap.add_argument("--matcher", default="sequential")
    ap.add_argument("--mapper", default="incremental")
    ap.add_argument("--train-steps", type=int, default=300)
    ap.add_argument("--keep", type=Path, default=None, help="keep the scan here")
    args = ap.parse_args()
    from _capture_data import corridor_video

    from splatscan.capture.ingest import IngestParams, read_rig, run_ingestion
    from splatscan.reconstruct.align import compare_to_true_poses
    from splatscan.reconstruct.run import ReconstructParams, run_reconstruction
    from splatscan.scene import ScanDir

    video, poses = corridor_video(args.frames, args.width)
    work = args.keep or Path(tempfile.mkdtemp(prefix="bench_sfm_")) / "scan"
    if work.exists():
        shutil.rmtree(work)
    ing = run_ingestion(video, work, IngestParams(fps=3.0, size=args.size))
    t = time.perf_counter()
    sfm = run_reconstruction(work, ReconstructParams(stage="sfm", matcher=args.matcher, mapper=args.mapper,
                                                     overlap=args.overlap, max_num_features=args.features,
                                                     peak_threshold=args.peak_threshold))["sfm"]
    sfm_s = time.perf_counter() - t
    scan = ScanDir(work)
    err = compare_to_true_poses(list(scan.cameras.values()), poses, read_rig(scan))
    out = {"video": str(video), "ingest": ing, "sfm": sfm, "sfm_seconds": sfm_s, "pose_errors": err,
           "args": {k: str(v) for k, v in vars(args).items()}}
    print(json.dumps({"registered": f"{sfm['registered_views']}/{sfm['views_total']}", **err}, indent=1), flush=True)
    if args.train_steps > 0:
        factor = max(1, args.size // 64)
        tr = run_reconstruction(work, ReconstructParams(stage="train", iterations=args.train_steps,
                                                        downscale=factor, sh_degree=1, max_init_points=3000,
                                                        max_gaussians=20_000, threads=1))["train"]
        out["train"] = tr
    res = ROOT / "bench" / "results" / "sfm.json"
    res.parent.mkdir(parents=True, exist_ok=True)
    write_json(res, out, indent=1)
    tm = sfm["timings_s"]
    base = tm["features_s"]
    print(f"{'step':28s} {'s':>9s} {'x features':>11s}")
    for k in ("features_s", "matching_s", "mapping_s"):
        print(f"{k[:-2]:28s} {tm[k]:9.1f} {tm[k] / base:11.2f}")
    print(f"{'SfM total':28s} {sfm_s:9.1f} {sfm_s / base:11.2f}")
    print(f"registered {sfm['registered_views']}/{sfm['views_total']} views "
          f"({100 * sfm['registered_fraction']:.1f} %), reprojection {sfm['mean_reprojection_error_px']:.3f} px")
    print(f"rotation error max {err['rotation_error_deg_max']:.3f} deg, position error max "
          f"{100 * err['position_error_max_rel']:.3f} % of {err['trajectory_length']:.2f} m")
    if "train" in out:
        tr = out["train"]
        print(f"3DGS CPU {tr['iterations']} steps: held-out PSNR {tr.get('psnr_init')} -> {tr.get('psnr')} dB, "
              f"SSIM {tr.get('ssim_init')} -> {tr.get('ssim')}, {tr['n_gaussians']} Gaussians, {tr['seconds']} s")
    if args.keep is None:
        shutil.rmtree(work.parent, ignore_errors=True)


if __name__ == "__main__":
    main()
