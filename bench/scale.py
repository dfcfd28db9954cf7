"""How the codebook's cost grows with the building, unsharded and sharded.

    python bench/scale.py --preset corridor --size full --seed 0 --shards 1,4 --work /tmp/scale
    python bench/scale.py --preset corridor --size medium --shards 1,2,4,8

The scan is generated once under --work (in its own process, so its memory is not counted).
Each configuration then runs in a fresh process from no depth (the depth pass is part of what
is measured): the default codebook, unsharded (K = 1) or in K shards, then the evaluation.
Shards run one at a time in one pool process (SPLATSCAN_CODEBOOK__SHARD_PROCESSES=1), which
takes them in turn: each one's CPU seconds (its own process time) and peak RSS (restarted for
each shard, ``shards.fresh_peak``) are its own; what N machines would take is the
slowest shard plus what runs after the shards.

Per configuration: wall and CPU seconds (all processes), peak RSS (the largest process), the
depth pass and 2A-2F (seconds, CPU seconds per view, peak RSS), per shard its views, Gaussians,
CPU and peak RSS, the merge (reading the partials, stitching, 2C-2F) and what follows it (3A-3B, detections, writing)
and their share of the total, F1 and mAP@0.5. Writes bench/results/scale.json under
"<preset>_<size>_shards" (and, for K = 1, "<preset>_<size>" as before; "full_corridor" and
"full_corridor_shards" with the issue's targets for the full-size corridor), prints a table
and draws bench/results/scale.png (cost against the number of views, for the sizes measured).
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
from pathlib import Path

from _results import write_json  # noqa: E402

RESULTS = Path(__file__).resolve().parent / "results" / "scale.json"

# a shard's peak RSS is its own VmHWM (shards._peak_rss_gib): ru_maxrss of a spawned process
# starts from its parent's RSS at the fork
MEASURE = r"""
import json, resource, sys, time
from splatscan.codebook.build import CodebookParams, run_codebook
from splatscan.evaluate.run import run_evaluation
from splatscan.scene import ScanDir
scan, out, k = sys.argv[1], sys.argv[2], int(sys.argv[3])
rss = lambda who=resource.RUSAGE_SELF: resource.getrusage(who).ru_maxrss / 2 ** 20
marks = {}
def progress(fraction, message=""):  # unsharded: the depth pass ends where 2A starts (0.3)
    if fraction >= 0.3 and "depth_rss" not in marks:
        marks.update(depth_rss=rss(), depth_cpu=time.process_time())
w0, c0 = time.perf_counter(), time.process_time()
s = run_codebook(scan, out, CodebookParams(shards=k), progress, detection_views=ScanDir(scan).detection_views())
wall = time.perf_counter() - w0
own_cpu = time.process_time() - c0
kids = resource.getrusage(resource.RUSAGE_CHILDREN)
m = run_evaluation(scan, out, plot=False)
doc = json.load(open(out + "/codebook.json"))
print(json.dumps({"wall_s": wall, "own_cpu_s": own_cpu, "children_cpu_s": kids.ru_utime + kids.ru_stime,
                  "own_peak_rss_gib": rss(), "children_peak_rss_gib": kids.ru_maxrss / 2 ** 20,
                  "depth_rss_gib": marks.get("depth_rss"), "f1": m["association"]["pooled"]["f1"],
                  "map50": m["detection"].get("map50"), "summary": s, "timings": doc["timings_s"],
                  "shards": doc["choices"].get("shards")}))
"""

STEPS_2A_2F = ("load_masks", "inliers", "separation", "merge", "filter1", "spatial", "filter2", "voting")
AFTER = ("object_filter", "outliers", "detections", "write")


def measure(scan: Path, out: Path, k: int) -> dict:
    subprocess.run(["rm", "-rf", str(scan / "depth"), str(out)], check=True)
    env = {**os.environ, "SPLATSCAN_CODEBOOK__SHARD_PROCESSES": "1"}
    proc = subprocess.run([sys.executable, "-c", MEASURE, str(scan), str(out), str(k)], check=True,
                          capture_output=True, text=True, env=env)
    raw = json.loads(proc.stdout.strip().splitlines()[-1])
    t, views = raw["timings"], raw["summary"]["n_views"]
    row = {"k": k, "views": views, "wall_s": round(raw["wall_s"], 1),
           "cpu_s": round(raw["own_cpu_s"] + raw["children_cpu_s"], 1),
           "peak_rss_gib": round(raw["own_peak_rss_gib"], 3),  # the shards' own: per shard below
           "f1": raw["f1"], "map50": raw["map50"], "objects": raw["summary"]["n_objects"]}
    if k == 1:
        depth_s = t["depth"] + t.get("clean", 0.0)
        s2a = sum(t.get(s, 0.0) for s in STEPS_2A_2F)
        row.update({"depth": {"s": round(depth_s, 1), "s_per_view": round(depth_s / views, 4),
                              "peak_rss_gib": round(raw["depth_rss_gib"] or 0.0, 3)},
                    "2a_2f": {"s": round(s2a, 1), "s_per_view": round(s2a / views, 4),
                              "peak_rss_gib": row["peak_rss_gib"]}})
        return row
    per = raw["shards"]["per_shard"]
    after = sum(t.get(s, 0.0) for s in AFTER)
    merge = t["shard_merge"]
    shard_cpu = sum(s["cpu_s"] for s in per)
    row.update({
        "shards": [{k2: s[k2] for k2 in ("views", "owned_views", "gaussians", "wall_s", "cpu_s", "peak_rss_gib",
                                         "depth_peak_rss_gib", "cpu_2a_s")} for s in per],
        "shard_cpu_s": round(shard_cpu, 1), "max_shard_peak_rss_gib": max(s["peak_rss_gib"] for s in per),
        "merge_process_peak_rss_gib": row["peak_rss_gib"],
        "depth": {"s": round(sum(s["timings_s"].get("depth", 0) + s["timings_s"].get("clean", 0) for s in per), 1)
                  if "timings_s" in per[0] else None,
                  "peak_rss_gib": max(s["depth_peak_rss_gib"] for s in per)},
        "2a_2f": {"s": round(sum(s["cpu_2a_s"] for s in per) + merge, 1),  # 2A in the shards, 2B-2F in the merge
                  "s_per_view": round((sum(s["cpu_2a_s"] for s in per) + merge) / views, 4),
                  "peak_rss_gib": max(s["peak_rss_gib"] for s in per)},
        "merge_s": round(merge, 2), "after_merge_s": round(after, 2),
        "merge_share": round(merge / raw["wall_s"], 4), "after_shards_share": round((merge + after) / raw["wall_s"], 4),
        "n_machines_wall_s": round(max(s["wall_s"] for s in per) + merge + after, 1),
        "layout": {k2: raw["shards"][k2] for k2 in ("k", "margin_stations", "views_per_shard", "shared_views")}})
    return row


def targets(rows: dict[int, dict], k: int = 4, earlier: dict | None = None) -> dict | None:
    """The issue's done-when figures for K against unsharded (``earlier``: an unsharded run
    measured before, when this one did not measure K = 1)."""
    base = rows.get(1) or earlier
    if base is None or k not in rows:
        return None
    sh = rows[k]
    return {"k": k, "f1_delta_points": round(100 * (sh["f1"] - base["f1"]), 2),
            "shard_cpu_over_unsharded": round(sh["shard_cpu_s"] / base["cpu_s"], 3),
            "max_shard_rss_over_unsharded": round(sh["max_shard_peak_rss_gib"] / base["peak_rss_gib"], 3),
            "merge_share": sh["merge_share"], "after_shards_share": sh["after_shards_share"],
            "met": {"f1_within_1_point": abs(sh["f1"] - base["f1"]) <= 0.01,
                    "cpu_within_10_percent": sh["shard_cpu_s"] / base["cpu_s"] <= 1.10,  # at most 10 % more
                    "rss_at_most_40_percent": sh["max_shard_peak_rss_gib"] <= 0.40 * base["peak_rss_gib"],
                    "merge_at_most_5_percent": sh["merge_share"] <= 0.05}}


def plot(doc: dict, path: Path) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    series: dict[int, list[dict]] = {}
    for key, block in doc.items():
        if key.endswith("_shards") and isinstance(block, dict) and "rows" in block:
            for r in block["rows"]:
                series.setdefault(r["k"], []).append({**r, "gaussians": r.get("gaussians", block.get("gaussians"))})
            plain = doc.get(key[: -len("_shards")], {})
            if all(r["k"] != 1 for r in block["rows"]) and {"views", "cpu_s", "wall_s", "peak_rss_gib"} <= set(plain):
                # an earlier unsharded run
                series.setdefault(1, []).append({**plain, "gaussians": block.get("gaussians")})
    if not series:
        return
    # one row against the views, one against the Gaussians: a building's cost follows both
    fig, axes = plt.subplots(2, 3, figsize=(13, 7.4))
    for row, (xkey, xlabel) in enumerate((("views", "views"), ("gaussians", "Gaussians (millions)"))):
        scale = 1e-6 if xkey == "gaussians" else 1.0
        for k, pts in sorted(series.items()):
            pts = sorted((p for p in pts if p.get(xkey)), key=lambda p: p[xkey])
            x = [p[xkey] * scale for p in pts]
            label = "unsharded" if k == 1 else f"K = {k}"
            axes[row, 0].plot(x, [p["cpu_s"] for p in pts], "o-", label=label)
            axes[row, 1].plot(x, [p.get("n_machines_wall_s", p["wall_s"]) for p in pts], "o-", label=label)
            axes[row, 2].plot(x, [p.get("max_shard_peak_rss_gib", p["peak_rss_gib"]) for p in pts], "o-", label=label)
        for ax, title in zip(axes[row], ("CPU s (all processes)", "wall s (K machines: slowest shard + merge)",
                                         "peak RSS GiB (largest shard)"), strict=False):
            ax.set_xlabel(xlabel)
            ax.set_title(title, fontsize=10)
            ax.grid(alpha=0.3)
    axes[0, 0].legend()
    fig.tight_layout()
    fig.savefig(path, dpi=110)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--preset", default="corridor")
    ap.add_argument("--size", default="full")
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--shards", default="1,2,4,8", help="comma-separated K (1: unsharded)")
    ap.add_argument("--work", type=Path, default=Path("/tmp/splatscan-bench-scale"))
    ap.add_argument("--out", type=Path, default=RESULTS)
    args = ap.parse_args()
    scan = args.work / f"{args.preset}-{args.size}-s{args.seed}"
    if not (scan / "synth_summary.json").is_file():
        subprocess.run([sys.executable, "-m", "splatscan", "synth", "--out", str(scan), "--preset", args.preset,
                        "--size", args.size, "--seed", str(args.seed), "--resume"], check=True)
    gaussians = json.loads((scan / "synth_summary.json").read_text())["gaussians"]
    name = f"{args.preset}_{args.size}"
    doc = json.loads(args.out.read_text()) if args.out.is_file() else {}
    block = doc.get(f"{name}_shards", {"rows": []})
    earlier = doc.get(name) if "cpu_s" in doc.get(name, {}) else None
    rows = {r["k"]: r for r in block["rows"]}
    for k in [int(v) for v in args.shards.split(",") if v.strip()]:
        row = measure(scan, args.work / f"{args.preset}-{args.size}-s{args.seed}-k{k}", k)
        row.update({"gaussians": gaussians, "seed": args.seed})
        rows[k] = row
        print(json.dumps(row), flush=True)
        block = {"preset": args.preset, "size": args.size, "seed": args.seed, "gaussians": gaussians,
                 "rows": [rows[k2] for k2 in sorted(rows)], "k4_against_unsharded": targets(rows, earlier=earlier)}
        if 1 not in rows and earlier is not None:
            block["k4_against_unsharded"]["baseline"] = f"{name} (an earlier unsharded run)"
        doc[f"{name}_shards"] = block
        if k == 1:
            doc[name] = {**doc.get(name, {}), **{k2: row[k2] for k2 in ("wall_s", "cpu_s", "peak_rss_gib", "f1",
                                                                         "map50", "views", "objects")}}
            if (args.preset, args.size) == ("corridor", "full"):
                doc["full_corridor"] = {k2: row[k2] for k2 in ("wall_s", "cpu_s", "peak_rss_gib", "f1")}
        if (args.preset, args.size) == ("corridor", "full"):
            doc["full_corridor_shards"] = block["k4_against_unsharded"]
        args.out.parent.mkdir(parents=True, exist_ok=True)
        write_json(args.out, doc, indent=1)
    plot(doc, args.out.with_suffix(".png"))
    print(f"\n{name}, {gaussians} Gaussians")
    print(f"{'K':>3} {'views':>6} {'wall s':>8} {'K-mach s':>9} {'CPU s':>8} {'shard CPU':>10} {'RSS GiB':>8} "
          f"{'depth RSS':>9} {'merge %':>8} {'after %':>8} {'F1':>6}")
    for k in sorted(rows):
        r = rows[k]
        print(f"{k:>3} {r['views']:>6} {r['wall_s']:>8.1f} {r.get('n_machines_wall_s', r['wall_s']):>9.1f} "
              f"{r['cpu_s']:>8.1f} {r.get('shard_cpu_s', r['cpu_s']):>10.1f} "
              f"{r.get('max_shard_peak_rss_gib', r['peak_rss_gib']):>8.2f} {r['depth']['peak_rss_gib']:>9.2f} "
              f"{100 * r.get('merge_share', 0):>8.2f} {100 * r.get('after_shards_share', 0):>8.2f} {r['f1']:>6.3f}")
    t = block.get("k4_against_unsharded")
    if t:
        print("K = 4 against unsharded:", json.dumps(t))
    print(f"wrote {args.out} and {args.out.with_suffix('.png')}")


if __name__ == "__main__":
    main()
