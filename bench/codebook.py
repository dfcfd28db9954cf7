"""Codebook benchmark: association speed (2A-2F, depth given) of ours vs our GAGA baseline in
the same process, peak memory, the full stage's timings, and optionally the effect of the
depth-tolerance floor and of the ablations on the quality metrics.

    python bench/codebook.py --scan SCAN            # an existing scan (depth/ or gt/depth used)
    python bench/codebook.py --preset corridor --size medium --seed 1 --work /tmp/cb
    python bench/codebook.py --scan SCAN --floors 0,0.01,0.03 --ablations   # quality (needs gt/)

"Depth given": when SCAN/depth/ is incomplete and gt/depth/ exists (synthetic scans), the
ground-truth depth is copied to depth/ so that only association is timed; --render uses the
renderer instead (its time is reported as "depth").
Writes bench/results/codebook.json ({"runs": {scan name: report}}) and prints a table.
"""

from __future__ import annotations

import argparse
import json
import resource
import sys
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "shared"))

from _results import write_json  # noqa: E402
from _scan_args import add_scan_arguments, scan_from_arguments  # noqa: E402

from splatscan.codebook.build import CodebookParams, build_objects, collect_masks, run_codebook  # noqa: E402
from splatscan.scene import ScanDir  # noqa: E402

RESULTS = Path(__file__).resolve().parent / "results" / "codebook.json"


def rss_mb() -> float:
    with open("/proc/self/statm") as f:
        return int(f.read().split()[1]) * resource.getpagesize() / 2**20


def peak_mb() -> float:
    return resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024


def give_depth(scan: ScanDir) -> str:
    missing = [v for v in scan.view_names if not scan.depth_path(v).is_file()]
    if not missing:
        return "depth/"
    gt = scan.root / "gt" / "depth"
    if not gt.is_dir():
        return "render"
    for v in missing:
        src = gt / f"{v}.npy"
        if src.is_file():
            d = np.load(src).astype(np.float32)
            d[~np.isfinite(d)] = np.nan
            scan.write_depth(v, d)
    return "gt/depth copied to depth/"


def time_association(scan: ScanDir, means: np.ndarray, params: CodebookParams) -> dict:
    """2A-2F only (no 3A/3B, no writing): views/s and step timings."""
    p = CodebookParams.from_overrides(params, object_filter="off")
    if p.method == "ours":
        p = CodebookParams(**{**p.to_dict(), "without": tuple(set(p.without) | {"outliers"})})
    timings: dict = {}
    r0 = rss_mb()
    t0 = time.perf_counter()
    c0 = time.process_time()
    entries = collect_masks(scan, means, p, timings=timings)
    objs = build_objects(entries, means, len(scan.classes), p, timings)
    wall = time.perf_counter() - t0
    cpu = time.process_time() - c0
    n_views = sum(1 for v in scan.view_names if scan.has_masks(v))
    steps = sum(timings.get(k, 0.0) for k in ("inliers", "merge", "filter1", "spatial", "filter2", "voting"))
    return {"method": p.method_name, "views": n_views, "masks": len(entries), "objects": len(objs),
            "seconds_2a_2f": round(steps, 3), "seconds_with_mask_loading": round(wall, 3),
            "views_per_s_2a_2f": round(n_views / steps, 1) if steps else None,
            "views_per_s_with_loading": round(n_views / wall, 1),
            "cpu_s_with_loading": round(cpu, 3), "views_per_cpu_s_with_loading": round(n_views / cpu, 1),
            "timings_s": {k: round(v, 4) for k, v in timings.items()}, "rss_growth_mb": round(rss_mb() - r0, 1)}


def quality(scan_root: Path, out: Path, params: CodebookParams) -> dict:
    summary = run_codebook(scan_root, out, params, detection_views=ScanDir(scan_root).detection_views())
    row = {"method": summary["method"], "objects": summary["n_objects"],
           "total_s": round(summary["timings_s"]["total"], 2)}
    try:
        from splatscan.evaluate.run import run_evaluation
        m = run_evaluation(scan_root, out)
        row["metrics"] = m
    except Exception as exc:  # the metrics stage is optional for this benchmark
        row["metrics_error"] = f"{type(exc).__name__}: {exc}"
    return row


def pick(m: dict, *path, default=None):
    for p in path:
        if not isinstance(m, dict) or p not in m:
            return default
        m = m[p]
    return m


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    add_scan_arguments(ap, seed=1, work="/tmp/splatscan-bench-codebook")
    ap.add_argument("--render", action="store_true", help="render missing depth instead of copying gt/depth")
    ap.add_argument("--floors", default="", help="comma-separated depth_floor values to compare (quality)")
    ap.add_argument("--ablations", action="store_true", help="also run every --without row and GAGA (quality)")
    ap.add_argument("--no-full", action="store_true", help="skip the full codebook run")
    ap.add_argument("--set", action="append", default=[], help="key=value codebook parameter, repeatable")
    args = ap.parse_args()

    args.scan = scan_from_arguments(args)
    scan = ScanDir(args.scan)
    depth_source = "render (timed in the full run)" if args.render else give_depth(scan)
    overrides = dict(s.split("=", 1) for s in args.set)
    base = CodebookParams.from_overrides(CodebookParams(), **overrides)
    t0 = time.perf_counter()
    means = scan.gaussians().means
    load_s = time.perf_counter() - t0
    report: dict = {"scan": str(args.scan), "gaussians": int(means.shape[0]), "views": len(scan.view_names),
                    "image_size": list(next(iter(scan.cameras.values())).__dict__[k] for k in ("width", "height")),
                    "depth": depth_source, "ply_load_s": round(load_s, 2)}

    if depth_source != "render (timed in the full run)" and depth_source != "render":
        collect_masks(scan, means[:1000], base)  # warm the numba kernels out of the timings
        ours = time_association(scan, means, base)
        gaga = time_association(scan, means, CodebookParams.from_overrides(CodebookParams(method="gaga"), **overrides))
        report["speed"] = {"ours": ours, "gaga": gaga,
                           "ours_vs_gaga_speedup_2a_2f": round(gaga["seconds_2a_2f"] / ours["seconds_2a_2f"], 2)}
    if not args.no_full:
        out = args.work / "out-ours"
        t0 = time.perf_counter()
        full = run_codebook(args.scan, out, base, detection_views=ScanDir(args.scan).detection_views())
        report["full_run"] = {"wall_s": round(time.perf_counter() - t0, 2), "summary": full}

    rows = []
    if args.floors:
        for f in [float(x) for x in args.floors.split(",")]:
            floor_params = CodebookParams.from_overrides(base, depth_floor=str(f))
            rows.append({"variant": f"depth_floor={f}",
                         **quality(args.scan, args.work / f"out-floor-{f}", floor_params)})
    if args.ablations:
        variants = [("ours", base), ("gaga", CodebookParams(method="gaga"))]
        for step in ("depth", "semantic", "filter1", "spatial", "filter2", "object_filter", "outliers"):
            variants.append((f"without {step}", CodebookParams(**{**base.to_dict(), "without": (step,)})))
        for name, p in variants:
            rows.append({"variant": name, **quality(args.scan, args.work / f"out-{name.replace(' ', '-')}", p)})
        try:
            from splatscan.evaluate.run import run_per_view_evaluation
            rows.append({"variant": "per-view detector", "objects": "-", "metrics": run_per_view_evaluation(args.scan)})
        except Exception as exc:
            rows.append({"variant": "per-view detector", "objects": "-", "metrics_error": str(exc)})
    report["quality"] = rows
    report["peak_rss_mb"] = round(peak_mb(), 1)

    RESULTS.parent.mkdir(parents=True, exist_ok=True)
    try:  # one entry per scan, so corridor and office runs sit side by side
        doc = json.loads(RESULTS.read_text())
        if not isinstance(doc.get("runs"), dict):
            doc = {"runs": {}}
    except (OSError, ValueError):
        doc = {"runs": {}}
    doc["runs"][scan.name] = report
    doc["latest"] = scan.name
    write_json(RESULTS, doc, indent=1)
    print(f"scan {report['scan']}: {report['gaussians']} Gaussians, {report['views']} views, depth: {depth_source}")
    if "speed" in report:
        print(f"{'method':<10}{'views/s 2A-2F':>16}{'views/s +load':>16}{'views/cpu-s +load':>19}"
              f"{'2A-2F s':>10}{'objects':>9}")
        for k in ("ours", "gaga"):
            s = report["speed"][k]
            print(f"{k:<10}{s['views_per_s_2a_2f']:>16}{s['views_per_s_with_loading']:>16}"
                  f"{s['views_per_cpu_s_with_loading']:>19}{s['seconds_2a_2f']:>10}{s['objects']:>9}")
        print(f"ours is {report['speed']['ours_vs_gaga_speedup_2a_2f']}x GAGA's speed (2A-2F, same run)")
    if "full_run" in report:
        print(f"full codebook run: {report['full_run']['wall_s']} s")
    print(f"peak RSS {report['peak_rss_mb']} MB")
    if rows:
        print(f"{'variant':<24}{'objects':>8}{'F1':>8}{'P':>8}{'R':>8}{'#pred':>7}{'#gt':>6}{'mAP50':>8}{'mLAMR':>8}")
        for r in rows:
            m = r.get("metrics", {})
            a = pick(m, "association", "pooled", default={})
            d = pick(m, "detection", default={})
            def f(v):
                return f"{100 * v:.1f}" if isinstance(v, (int, float)) else "-"
            print(f"{r['variant']:<24}{r['objects']:>8}{f(a.get('f1')):>8}{f(a.get('precision')):>8}"
                  f"{f(a.get('recall')):>8}{str(a.get('n_pred', '-')):>7}{str(a.get('n_gt', '-')):>6}"
                  f"{f(d.get('map50')):>8}{f(d.get('mlamr')):>8}")


if __name__ == "__main__":
    main()
