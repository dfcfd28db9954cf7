"""The asset register against ground truth on the multi-room layouts: room IoU, assets in
the right room and storey, oriented-box centre error (the register issue's targets).

    python bench/register.py --presets offices,storeys --size medium --seeds 0,1,2 --work /tmp/reg

Each scan is generated once under --work (paper detector noise), then the default codebook,
the register and the evaluation run on it; a step whose output is already there is not
redone, so an interrupted run resumes. ``--artifacts trained`` registers on a splat with the
artifacts of a trained 3DGS. Writes bench/results/register.json ("runs" per scan, "summary"
per preset, "criteria" with each target, its figure and whether it is met) and prints a table.
"""

from __future__ import annotations

import argparse
import json
import sys
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "shared"))
from _results import write_json  # noqa: E402

from splatscan.codebook.build import CodebookParams, run_codebook  # noqa: E402
from splatscan.evaluate.run import run_evaluation  # noqa: E402
from splatscan.register.run import run_register  # noqa: E402
from splatscan.synthetic.generate import generate_scan  # noqa: E402

RESULTS = Path(__file__).resolve().parent / "results" / "register.json"
TARGETS = {"room_iou_mean": (">=", 0.85), "right_room": (">=", 0.95), "right_storey": (">=", 0.95),
           "obox_center_error_median_m": ("<=", 0.10)}


def run_one(work: Path, preset: str, size: str, seed: int, artifacts: str) -> dict:
    scan = work / f"{preset}-{size}-s{seed}-{artifacts}"
    out = work / f"{preset}-{size}-s{seed}-{artifacts}-out"
    t = {}
    if not (scan / "synth_summary.json").is_file():
        t0 = time.perf_counter()
        generate_scan(scan, preset, size, seed, "paper", contact_sheet=False, overwrite=True, artifacts=artifacts)
        t["synth_s"] = time.perf_counter() - t0
    if not (out / "codebook.json").is_file():
        t0 = time.perf_counter()
        run_codebook(scan, out, CodebookParams.from_preset("default"))
        t["codebook_s"] = time.perf_counter() - t0
    t0 = time.perf_counter()
    summary = run_register(scan, out)
    t["register_s"] = time.perf_counter() - t0
    metrics = run_evaluation(scan, out, plot=False)
    reg = metrics["register"]
    views = json.loads((scan / "synth_summary.json").read_text())["views"]
    return {"scan": scan.name, "preset": preset, "seed": seed, "artifacts": artifacts, "views": views,
            "f1": metrics["association"]["pooled"]["f1"], "rooms_true": reg["n_true_rooms"],
            "rooms_predicted": reg["n_predicted_rooms"], "storeys_true": reg["n_true_storeys"],
            "storeys_predicted": reg["n_predicted_storeys"], "room_iou_mean": reg["room_iou_mean"],
            "rooms": reg["rooms"], "matched_assets": reg["matched_assets"], "right_room": reg["right_room"],
            "right_storey": reg["right_storey"],
            "obox_center_error_median_m": reg["obox_center_error_m"]["median"],
            "obox_center_error_p90_m": reg["obox_center_error_m"]["p90"],
            "unassigned": summary["unassigned"], "register_timings_s": summary["timings_s"],
            "timings_s": {k: round(v, 1) for k, v in t.items()}}


def summarise(runs: list[dict]) -> tuple[dict, list[dict]]:
    summary = {}
    for preset in sorted({r["preset"] for r in runs}):
        rows = [r for r in runs if r["preset"] == preset]
        summary[preset] = {k: {"mean": round(float(np.mean([r[k] for r in rows])), 4),
                               "min": round(float(np.min([r[k] for r in rows])), 4)}
                           for k in ("room_iou_mean", "right_room", "right_storey", "obox_center_error_median_m", "f1")}
        summary[preset]["seeds"] = sorted(r["seed"] for r in rows)
    allrows = runs
    criteria = []
    for key, (op, target) in TARGETS.items():
        if key == "obox_center_error_median_m":  # the median over every matched asset of every run
            value = float(np.median([r[key] for r in allrows]))
        else:
            value = float(np.mean([r[key] for r in allrows]))
        met = value >= target if op == ">=" else value <= target
        criteria.append({"metric": key, "target": f"{op} {target}", "value": round(value, 4), "met": bool(met),
                         "over": "mean over every run" if key != "obox_center_error_median_m" else
                         "median of the runs' medians"})
    return summary, criteria


def _write(args, runs: list[dict]) -> tuple[dict, list[dict]]:
    """Written after every run, so an interrupted bench keeps what it measured."""
    summary, criteria = summarise(runs)
    planned = [f"{p}-s{s}" for p in args.presets.split(",") for s in args.seeds.split(",")]
    doc = {"size": args.size, "noise": "paper", "artifacts": args.artifacts, "planned": planned,
           "complete": len(runs) == len(planned), "runs": runs, "summary": summary, "criteria": criteria}
    args.out.parent.mkdir(parents=True, exist_ok=True)
    write_json(args.out, doc, indent=1)
    return summary, criteria


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--presets", default="offices,storeys")
    ap.add_argument("--size", default="medium")
    ap.add_argument("--seeds", default="0,1,2")
    ap.add_argument("--artifacts", default="none")
    ap.add_argument("--work", type=Path, default=Path("/tmp/splatscan-bench-register"))
    ap.add_argument("--out", type=Path, default=RESULTS)
    args = ap.parse_args()
    args.work.mkdir(parents=True, exist_ok=True)
    runs = []
    for seed in (int(s) for s in args.seeds.split(",")):  # seed-major: every preset is measured early
        for preset in args.presets.split(","):
            print(f"[register bench] {preset} {args.size} seed {seed} ({args.artifacts})", flush=True)
            runs.append(run_one(args.work, preset, args.size, seed, args.artifacts))
            _write(args, runs)
            r = runs[-1]
            print(f"  rooms {r['rooms_predicted']}/{r['rooms_true']} IoU {r['room_iou_mean']:.3f}, right room "
                  f"{r['right_room']:.3f}, storey {r['right_storey']:.3f}, "
                  f"box centre {r['obox_center_error_median_m']:.3f} m, F1 {r['f1']:.3f}", flush=True)
    summary, criteria = _write(args, runs)
    print(f"\n{'preset':<10} {'seeds':<8} {'room IoU':>9} {'right room':>11} {'right storey':>13} {'box ctr m':>10} "
          f"{'F1':>6}")
    for preset, s in summary.items():
        print(f"{preset:<10} {','.join(map(str, s['seeds'])):<8} {s['room_iou_mean']['mean']:>9.3f} "
              f"{s['right_room']['mean']:>11.3f} {s['right_storey']['mean']:>13.3f} "
              f"{s['obox_center_error_median_m']['mean']:>10.3f} {s['f1']['mean']:>6.3f}")
    for c in criteria:
        print(f"{c['metric']:<28} {c['target']:>8}  {c['value']:.4f}  {'met' if c['met'] else 'NOT met'}")
    print(f"wrote {args.out}")


if __name__ == "__main__":
    main()
