"""Synthetic scan generation: time and peak memory per preset and size, and how unreliable the
simulated detector is at each noise level (per-view mAP@0.5, miss and false-positive rates).

    python bench/synth.py [--sizes small,medium] [--presets corridor,office] [--full-corridor] [--keep DIR]

Each generation runs in a fresh subprocess (peak RSS = that process's ru_maxrss). Ratios are
against the ``small`` run of the same preset, measured in this invocation. Writes
bench/results/synth.json.
"""

from __future__ import annotations

import argparse
import json
import shutil
import subprocess
import sys
import tempfile
from pathlib import Path

from _results import write_json  # noqa: E402

CHILD = r"""
import json, resource, sys, time
from splatscan.synthetic import generate_scan
t = time.perf_counter()
s = generate_scan(sys.argv[1], sys.argv[2], sys.argv[3], int(sys.argv[4]), "paper", contact_sheet=False)
s["wall_s"] = time.perf_counter() - t
s["peak_rss_gib"] = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 2**20
print("RESULT" + json.dumps(s))
"""


def detector_quality(scan_root: Path, levels=("clean", "paper", "harsh"), seed: int = 0) -> dict:
    """Per level: mAP@0.5 over all views (gt instances as boxes) and over the test views
    (gt/boxes.json), miss rate, false-positive share."""
    from splatscan.detect.simulated import SimulatedDetector
    from splatscan.evaluate.detection import Box, detection_scores
    from splatscan.scene import ScanDir

    scan = ScanDir(scan_root)
    views = scan.view_names
    gts = {v: [Box(m.label, tuple(m.bbox)) for m in scan.gt.instances(v).masks] for v in views}
    test = scan.gt.test_views
    gt_test = {v: [Box(b["label"], tuple(b["bbox"])) for b in scan.gt.boxes[v]] for v in test}
    out = {}
    for level in levels:
        det = SimulatedDetector(scan, level, seed)
        dets, n_fp, n_masks, n_true, n_hit = {}, 0, 0, 0, 0
        for v in views:
            vm = det.detect(v, None, scan.classes)
            dets[v] = [Box(m.label, tuple(m.bbox), m.score) for m in vm.masks]
            n_masks += len(vm.masks)
            n_fp += len(vm.masks) - len(det.last_association.masks)
            n_true += len(gts[v])
            n_hit += len(det.last_association.masks)
        out[level] = {
            "map50_all_views": detection_scores(views, dets, gts, with_coco=False)["map50"],
            "map50_test_views": detection_scores(test, dets, gt_test, with_coco=False)["map50"],
            "miss_rate": 1 - n_hit / max(n_true, 1),
            "false_positive_share": n_fp / max(n_masks, 1),
        }
    return out


def run_one(root: Path, preset: str, size: str, seed: int) -> dict:
    cmd = [sys.executable, "-c", CHILD, str(root), preset, size, str(seed)]
    res = subprocess.run(cmd, capture_output=True, text=True, check=False)
    line = [ln for ln in res.stdout.splitlines() if ln.startswith("RESULT")]
    if res.returncode != 0 or not line:
        raise RuntimeError(f"{preset}/{size} failed:\n{res.stderr[-3000:]}")
    return json.loads(line[0][6:])


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--sizes", default="small,medium")
    ap.add_argument("--presets", default="corridor,office")
    ap.add_argument("--full-corridor", action="store_true", help="also the paper-scale corridor (long)")
    ap.add_argument("--full-office", action="store_true", help="also the paper-scale office (very long)")
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--keep", type=Path, default=None, help="keep the scans under this folder")
    args = ap.parse_args()
    work = args.keep or Path(tempfile.mkdtemp(prefix="bench_synth_"))
    runs = [(p, s) for p in args.presets.split(",") for s in args.sizes.split(",")]
    if "small" not in args.sizes.split(","):
        runs = [(p, "small") for p in args.presets.split(",")] + runs
    if args.full_corridor:
        runs.append(("corridor", "full"))
    if args.full_office:
        runs.append(("office", "full"))
    results = []
    for preset, size in runs:
        root = work / f"{preset}_{size}"
        shutil.rmtree(root, ignore_errors=True)
        s = run_one(root, preset, size, args.seed)
        row = {k: s[k] for k in ("preset", "size", "views", "image_size", "objects", "gaussians", "masks",
                                 "miss_rate", "false_positive_rate", "wall_s", "peak_rss_gib", "timings_s")}
        row["disk_gib"] = sum(f.stat().st_size for f in root.rglob("*") if f.is_file()) / 2**30
        if size in ("small", "medium"):
            row["detector"] = detector_quality(root, seed=args.seed)
        results.append(row)
        print(f"done {preset}/{size}: {row['wall_s']:.1f}s, {row['peak_rss_gib']:.2f} GiB", flush=True)
        if args.keep is None and size != "small":
            shutil.rmtree(root, ignore_errors=True)
    base = {r["preset"]: r for r in results if r["size"] == "small"}
    for r in results:
        b = base[r["preset"]]
        r["time_ratio_vs_small"] = r["wall_s"] / b["wall_s"]
        r["time_per_view_ratio_vs_small"] = (r["wall_s"] / r["views"]) / (b["wall_s"] / b["views"])
    out = Path(__file__).parent / "results" / "synth.json"
    out.parent.mkdir(parents=True, exist_ok=True)
    kept = []  # runs of other presets/sizes from earlier invocations stay in the file
    if out.is_file():
        done = {(r["preset"], r["size"]) for r in results}
        kept = [r for r in json.loads(out.read_text()).get("runs", []) if (r["preset"], r["size"]) not in done]
    write_json(out, {"runs": kept + results}, indent=1)
    hdr = (f"{'preset':9} {'size':7} {'views':>6} {'px':>4} {'objects':>7} {'gaussians':>10} {'time s':>8} "
           f"{'x small':>8} {'peak GiB':>8} {'disk GiB':>8}")
    print(hdr)
    for r in results:
        print(f"{r['preset']:9} {r['size']:7} {r['views']:6d} {r['image_size']:4d} {r['objects']:7d} "
              f"{r['gaussians']:10,d} {r['wall_s']:8.1f} {r['time_ratio_vs_small']:8.2f} {r['peak_rss_gib']:8.2f} "
              f"{r['disk_gib']:8.2f}")
    print("\nsimulated detector (mAP@0.5 all views / test views, miss rate, false-positive share)")
    for r in results:
        for level, q in r.get("detector", {}).items():
            print(f"{r['preset']:9} {r['size']:7} {level:6} "
                  f"mAP {q['map50_all_views']:.3f} / {q['map50_test_views']:.3f}"
                  f"  miss {q['miss_rate']:.2f}  fp {q['false_positive_share']:.2f}")
    if args.keep is None:
        shutil.rmtree(work, ignore_errors=True)


if __name__ == "__main__":
    main()
