"""What sharding costs in CPU, every process counted, and how much of the splat each shard holds.

    python bench/shard_cost.py --scan /tmp/bench/plain/corridor-medium-s0 --shards 4 --label after

The scan is copied once under --work (the codebook writes depth/ into it). Each configuration
runs from no depth as ``splatscan codebook`` runs (a fresh interpreter; the shards on the
local process pool, ``SPLATSCAN_CODEBOOK__SHARD_PROCESSES`` unset: one process per core), and
its CPU is what the OS counts for the whole process tree: user + system time of every process,
start-up, imports and compilation included (``RUSAGE_CHILDREN`` of this process around the run).
Per configuration: wall, CPU, the objects (they must be the unsharded run's), F1, and per shard
its Gaussians' share of the splat (``choices.shards.per_shard``: held, and the frustum culling's
for comparison). Writes bench/results/shard_cost.json under ``<preset>_<size>`` and the
``--label`` (e.g. "before" / "after"), prints a table. ``--repeat N`` runs each N times,
alternating, and keeps each one's least CPU (every run is listed).
"""

from __future__ import annotations

import argparse
import json
import os
import resource
import shutil
import subprocess
import sys
import time
from pathlib import Path

from _results import write_json  # noqa: E402

RESULTS = Path(__file__).resolve().parent / "results" / "shard_cost.json"

RUN = r"""
import sys
from splatscan.codebook.build import CodebookParams, run_codebook
from splatscan.scene import ScanDir
if __name__ == "__main__":
    scan, out, k = sys.argv[1], sys.argv[2], int(sys.argv[3])
    run_codebook(scan, out, CodebookParams(shards=k), detection_views=ScanDir(scan).detection_views())
"""


def children_cpu() -> float:
    r = resource.getrusage(resource.RUSAGE_CHILDREN)
    return r.ru_utime + r.ru_stime


def measure(scan: Path, out: Path, k: int) -> dict:
    shutil.rmtree(scan / "depth", ignore_errors=True)
    shutil.rmtree(out, ignore_errors=True)
    env = {k2: v for k2, v in os.environ.items() if k2 != "SPLATSCAN_CODEBOOK__SHARD_PROCESSES"}
    c0, w0 = children_cpu(), time.perf_counter()
    subprocess.run([sys.executable, "-c", RUN, str(scan), str(out), str(k)], check=True, env=env)
    wall, cpu = time.perf_counter() - w0, children_cpu() - c0
    from splatscan.evaluate.run import run_evaluation

    metrics = run_evaluation(scan, out, plot=False)
    doc = json.loads((out / "codebook.json").read_text())
    objects = [{f: o[f] for f in ("id", "label", "n_masks", "n_gaussians", "center")} for o in doc["objects"]]
    row = {"k": k, "wall_s": round(wall, 1), "cpu_s": round(cpu, 1), "n_objects": len(objects),
           "f1": metrics["association"]["pooled"]["f1"], "objects": objects}
    rec = doc["choices"].get("shards")
    if rec:
        n = gaussian_count(scan)
        row["per_shard"] = [{f: s.get(f) for f in ("views", "gaussians", "cpu_s", "wall_s", "peak_rss_gib")}
                            for s in rec["per_shard"]]
        frustum = frustum_shares(scan, k)
        for i, s in enumerate(row["per_shard"]):
            s["gaussian_share"] = round(s["gaussians"] / n, 4)  # what the shard read (before: its frustum)
            if frustum is not None:
                s["frustum_share"] = frustum[i]
    return row


def gaussian_count(scan: Path) -> int:
    from splatscan.scene.gaussians import open_ply

    vertex, _, _, _ = open_ply(scan / "gaussians.ply", mmap=True)
    return len(vertex.data)


def frustum_shares(scan: Path, k: int) -> list[float] | None:
    """Each shard's share of the splat by frustum culling alone (the renderer's conservative cell
    culling), for comparison; None with code whose culling takes other arguments."""
    import numpy as np

    from splatscan.codebook import shards

    dirs = shards.ScanDir(scan)
    layout = shards.plan_shards(dirs, k)
    g = dirs.gaussians()
    out = []
    for views in layout.views:
        try:
            rows = shards.frustum_rows(g.means, g.log_scales, np.arange(len(g)), [dirs.cameras[v] for v in views])
        except (TypeError, AttributeError):
            return None
        out.append(round(rows.size / len(g), 4))
    return out


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--scan", type=Path, required=True)
    ap.add_argument("--shards", type=int, default=4)
    ap.add_argument("--label", required=True, help="the code measured, e.g. before / after")
    ap.add_argument("--work", type=Path, default=Path("/tmp/shard_cost"))
    ap.add_argument("--out", type=Path, default=RESULTS)
    ap.add_argument("--repeat", type=int, default=1,
                    help="runs of each, alternating (the CPU of a loaded machine varies from run to run)")
    args = ap.parse_args()
    meta = json.loads((args.scan / "scan.json").read_text()).get("synthetic") or {}
    key = "_".join(str(meta[f]) for f in ("preset", "size", "seed") if f in meta) or args.scan.name
    scan = args.work / args.scan.name
    if not scan.is_dir():
        shutil.copytree(args.scan, scan, ignore=shutil.ignore_patterns("depth"))
    bases, shardeds = [], []
    for _ in range(args.repeat):
        bases.append(measure(scan, args.work / "k1", 1))
        shardeds.append(measure(scan, args.work / f"k{args.shards}", args.shards))
    same = all([r.pop("objects") == bases[0]["objects"] for r in shardeds + bases[1:]])
    for r in bases:
        r.pop("objects", None)
    base, sharded = (min(runs, key=lambda r: r["cpu_s"]) for runs in (bases, shardeds))  # the least disturbed
    entry = {"views": len(list((scan / "masks").glob("*.json"))), "cores": os.cpu_count(),
             "unsharded": base, "sharded": sharded, "same_objects": same,
             "cpu_ratio": round(sharded["cpu_s"] / base["cpu_s"], 3),
             "runs_cpu_s": {"unsharded": [r["cpu_s"] for r in bases], "sharded": [r["cpu_s"] for r in shardeds]},
             "cpu_ratio_per_pair": [round(s["cpu_s"] / b["cpu_s"], 3) for b, s in zip(bases, shardeds, strict=True)]}
    doc = json.loads(args.out.read_text()) if args.out.is_file() else {}
    doc.setdefault(key, {})[args.label] = entry
    write_json(args.out, doc, indent=1)
    print(f"| {key} {args.label} | K | wall s | CPU s (all processes) | vs K = 1 | objects | F1 "
          "| Gaussian share per shard |")
    print("| --- | --- | --- | --- | --- | --- | --- | --- |")
    for row in (base, sharded):
        shares = ", ".join(f"{s['gaussian_share']:.1%}" + (f" (frustum {s['frustum_share']:.1%})"
                                                           if "frustum_share" in s else "")
                           for s in row.get("per_shard", []))
        ratio = f"{row['cpu_s'] / base['cpu_s']:.2f}x" if row is sharded else ""
        print(f"| | {row['k']} | {row['wall_s']} | {row['cpu_s']} | {ratio} | {row['n_objects']} "
              f"| {row['f1']:.3f} | {shares} |")
    print(f"same objects as unsharded: {same}; CPU s per run: {entry['runs_cpu_s']}, "
          f"ratio per pair: {entry['cpu_ratio_per_pair']}")


if __name__ == "__main__":
    main()
