"""How the codebook's cost grows with the building (issue #22). What runs today: the one-worker
codebook on a synthetic scan, depth pass included, measured in a process of its own.

    python bench/scale.py --preset corridor --size full --seed 0 --work /tmp/scale

The scan is generated once under --work (in its own process, so its memory is not counted);
then a fresh process runs the default codebook (depth tiles and cell culling on) and the
evaluation, reporting wall and CPU seconds, peak RSS and F1. Writes
bench/results/scale.json under the key "<preset>_<size>" (and "full_corridor" for the full-size
corridor, the issue's headline figure). Not written yet: the sharded runs (K = 2, 4, 8), the
6500-view office and the cost-against-size plot.
"""

from __future__ import annotations

import argparse
import json
import subprocess
import sys
from pathlib import Path

RESULTS = Path(__file__).resolve().parent / "results" / "scale.json"

MEASURE = r"""
import json, resource, sys, time
from splatscan.codebook.build import CodebookParams, run_codebook
from splatscan.evaluate.run import run_evaluation
from splatscan.scene import ScanDir
scan, out = sys.argv[1], sys.argv[2]
w0, c0 = time.perf_counter(), time.process_time()
s = run_codebook(scan, out, CodebookParams(), detection_views=ScanDir(scan).detection_views())
wall, cpu = time.perf_counter() - w0, time.process_time() - c0
rss = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 2 ** 20
m = run_evaluation(scan, out, plot=False)
print(json.dumps({"wall_s": round(wall, 1), "cpu_s": round(cpu, 1), "peak_rss_gib": round(rss, 3),
                  "f1": m["association"]["pooled"]["f1"], "map50": m["detection"].get("map50"),
                  "depth_s": round(s["timings_s"]["depth"], 1), "depth_tiles": s["depth_tiles"],
                  "views": s["n_views"], "objects": s["n_objects"]}))
"""


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--preset", default="corridor")
    ap.add_argument("--size", default="full")
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--work", type=Path, default=Path("/tmp/splatscan-bench-scale"))
    ap.add_argument("--out", type=Path, default=RESULTS)
    args = ap.parse_args()
    scan = args.work / f"{args.preset}-{args.size}-s{args.seed}"
    out = args.work / f"{args.preset}-{args.size}-s{args.seed}-out"
    if not (scan / "synth_summary.json").is_file():
        subprocess.run([sys.executable, "-m", "splatscan", "synth", "--out", str(scan), "--preset", args.preset,
                        "--size", args.size, "--seed", str(args.seed), "--overwrite"], check=True)
    for sub in ("depth",):  # the depth pass is part of what is measured
        subprocess.run(["rm", "-rf", str(scan / sub), str(out)], check=True)
    proc = subprocess.run([sys.executable, "-c", MEASURE, str(scan), str(out)], check=True, capture_output=True,
                          text=True)
    row = json.loads(proc.stdout.strip().splitlines()[-1])
    row.update({"preset": args.preset, "size": args.size, "seed": args.seed, "gaussians":
                json.loads((scan / "synth_summary.json").read_text())["gaussians"]})
    doc = json.loads(args.out.read_text()) if args.out.is_file() else {}
    doc[f"{args.preset}_{args.size}"] = row
    if (args.preset, args.size) == ("corridor", "full"):
        doc["full_corridor"] = {k: row[k] for k in ("wall_s", "cpu_s", "peak_rss_gib", "f1")}
    args.out.parent.mkdir(parents=True, exist_ok=True)
    args.out.write_text(json.dumps(doc, indent=1))
    print(f"{'scan':<24} {'views':>6} {'wall s':>8} {'cpu s':>8} {'depth s':>8} {'RSS GiB':>8} {'F1':>6}")
    print(f"{scan.name:<24} {row['views']:>6} {row['wall_s']:>8.1f} {row['cpu_s']:>8.1f} {row['depth_s']:>8.1f} "
          f"{row['peak_rss_gib']:>8.2f} {row['f1']:>6.3f}")
    print(f"wrote {args.out}")


if __name__ == "__main__":
    main()
