"""The codebook on a splat an optimiser really made, against the surface splat of the same scan.

    python bench/trained_splat.py --presets corridor,office --sizes small,medium --seeds 0 \\
        --work /tmp/trained --budget-min 60
    python bench/trained_splat.py --scan SCAN --iterations 3000          # an existing synthetic scan
    python bench/trained_splat.py --presets corridor --sizes medium,full --device cuda --iterations 30000

Each scan is generated as ``splatscan synth`` makes it (its gaussians.ply is the generator's
surface splat). A sibling ``NAME+trained`` links the scan's images, masks, sparse/0 and gt/ and
gets its own gaussians.ply from ``splatscan reconstruct --stage train`` (the project's 3DGS
trainer): initialised from sparse/0's points -- for a synthetic scan, 20k points the generator
drew on the true surfaces with their colours, where a real scan has SfM's triangulated points --
on the generator's poses; every 8th frame held out for PSNR. The 2D side (images, masks) and the
ground truth come from the true geometry, so they hold for either splat.

On both splats: the codebook variants (default, paper, GAGA), each rendering its own median depth
from the splat it is given; the per-view detector's mAP once per scan. A trained splat already on
disk (its train_summary.json beside it) is reused.

Writes bench/results/trained_splat.json: {"runs": [{"preset", "size", "seed", "psnr", "train_s",
"trained": {...}, "surface": {...}, "gaga": {"f1"}, "per_view": {"map50"}, ...}], "criteria"} and
prints a table.
"""

from __future__ import annotations

import argparse
import json
import os
import sys
import time
from dataclasses import replace
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "shared"))
sys.path.insert(0, str(Path(__file__).resolve().parent))

from _results import write_json  # noqa: E402
from _scan_args import synthesis_complete  # noqa: E402
from robustness import link_parts, parse_variant, score, variant_scan  # noqa: E402

from splatscan.evaluate.run import run_per_view_evaluation  # noqa: E402
from splatscan.evaluate.splat_artifacts import splat_artifact_stats  # noqa: E402
from splatscan.reconstruct.train import TrainParams, train_gaussians  # noqa: E402
from splatscan.scene import ScanDir  # noqa: E402
from splatscan.synthetic.artifacts import SURFACE_OPACITY, add_artifacts, artifact_spec  # noqa: E402

RESULTS = Path(__file__).resolve().parent / "results" / "trained_splat.json"
TRAIN_SUMMARY = "train_summary.json"
MEDIUM_PSNR_DB, MEDIUM_BUDGET_S = 28.0, 3600.0  # the target: medium trained to 28 dB within 60 min


def trained_copy(scan: ScanDir, params: TrainParams) -> tuple[ScanDir, dict]:
    """``NAME+trained`` beside the scan: its 2D side and ground truth linked, its own trained splat."""
    root = scan.root.parent / f"{scan.root.name}+trained"
    summary_path = root / TRAIN_SUMMARY
    if summary_path.is_file() and (root / "gaussians.ply").is_file():
        print(f"{root.name}: reusing the trained splat", flush=True)
        return ScanDir(root), json.loads(summary_path.read_text())
    link_parts(scan, root)
    last = [0.0]

    def progress(frac: float, msg: str) -> None:
        if time.perf_counter() - last[0] >= 30 or frac >= 1:
            last[0] = time.perf_counter()
            print(f"  {root.name}: {100 * frac:5.1f} % {msg}", flush=True)

    t0 = time.perf_counter()
    summary = train_gaussians(ScanDir(root), params, progress, report_dir=root / "reconstruction")
    summary["wall_s"] = round(time.perf_counter() - t0, 1)
    summary_path.write_text(json.dumps(summary, indent=1))
    return ScanDir(root), summary


def scores(scan: ScanDir, variants: dict) -> dict[str, dict]:
    out = {}
    for name, params in variants.items():
        vscan = variant_scan(scan, params)
        out[name] = score(vscan, vscan.root.parent / f"{scan.root.name}.{name}.out", params)
        r = out[name]
        print(f"  {scan.root.name:<28} {name:<8} F1 {100 * r['f1']:5.1f}  ids {r['ids_predicted']}/"
              f"{r['ids_ground_truth']}  mAP {100 * r['map50']:5.1f}  {r['seconds']} s", flush=True)
    return out


def brief(r: dict) -> dict:
    keys = ("f1", "precision", "recall", "miou", "map50", "ids_predicted", "ids_ground_truth", "seconds")
    return {"ids" if k == "ids_predicted" else k: r[k] for k in keys if k in r}


def artifact_figures(scan: ScanDir, trained: ScanDir, seed: int) -> dict:
    """The artifact statistics of the trained splat, of the generator's surface splat and of the
    ``trained`` artifact model applied to it, all against the surface splat's opaque Gaussians."""
    surface = scan.gaussians()
    points = surface.means[surface.opacities >= SURFACE_OPACITY]
    centres = np.array([c.center for c in scan.cameras.values()])
    modelled = add_artifacts(surface, centres, artifact_spec("trained"), np.random.default_rng([seed, 31]))[0]
    return {name: splat_artifact_stats(gs, points, centres)
            for name, gs in (("trained_3dgs", trained.gaussians()), ("surface", surface),
                             ("model_trained", modelled))}


def run_one(scan: ScanDir, meta: dict, params: TrainParams, variants: dict) -> dict:
    trained, summary = trained_copy(scan, params)
    on_surface, on_trained = scores(scan, variants), scores(trained, variants)
    per_view = run_per_view_evaluation(scan.root)["detection"]["map50"]
    row = {**meta, "views": len(scan.view_names), "psnr": summary.get("psnr"), "ssim": summary.get("ssim"),
           "psnr_init": summary.get("psnr_init"), "train_s": summary.get("seconds"),
           "train_wall_s": summary.get("wall_s"), "densify_stopped_at": summary.get("densify_stopped_at"),
           "iterations": summary.get("iterations"), "n_gaussians": summary.get("n_gaussians"),
           "n_init": summary.get("n_init"), "downscale": summary.get("downscale"), "device": summary.get("device"),
           "trained": brief(on_trained["default"]), "surface": brief(on_surface["default"]),
           "per_view": {"map50": per_view},
           "artifacts": artifact_figures(scan, trained, int(meta["seed"]))}
    if "gaga" in variants:
        row["gaga"] = {"f1": on_trained["gaga"]["f1"], "f1_surface": on_surface["gaga"]["f1"]}
    for name in variants:
        if name not in ("default", "gaga"):
            row[name] = {"trained": brief(on_trained[name]), "surface": brief(on_surface[name])}
    return row


def criteria(runs: list[dict]) -> list[dict]:
    out = []

    def add(what, value, target, ok):
        out.append({"criterion": what, "value": value, "target": target, "met": bool(ok)})

    for r in runs:
        if r["size"] != "medium":
            continue
        name = f"{r['preset']} medium s{r['seed']}"
        add(f"{name}: held-out PSNR", r["psnr"], f">= {MEDIUM_PSNR_DB} dB", (r["psnr"] or 0) >= MEDIUM_PSNR_DB)
        wall = r.get("train_wall_s") or r["train_s"] or 1e9  # images loaded and held-out views rendered included
        add(f"{name}: training time", wall, f"<= {MEDIUM_BUDGET_S:.0f} s", wall <= MEDIUM_BUDGET_S)
        t, s = r["trained"], r["surface"]
        add(f"{name}: trained F1", t["f1"], ">= 0.88", t["f1"] >= 0.88)
        add(f"{name}: F1 surface - trained", round(s["f1"] - t["f1"], 4), "<= 0.03", s["f1"] - t["f1"] <= 0.03)
        add(f"{name}: mAP surface - trained", round(s["map50"] - t["map50"], 4), "<= 0.05",
            s["map50"] - t["map50"] <= 0.05)
    return out


def print_table(runs: list[dict], checks: list[dict]) -> None:
    print(f"\n{'scan':<22} {'PSNR':>5} {'train':>7} {'n':>7} {'F1 tr/surf':>12} {'mAP tr/surf':>12} "
          f"{'ids tr/surf/gt':>15} {'GAGA':>5} {'per-view':>8}")
    for r in runs:
        t, s = r["trained"], r["surface"]
        print(f"{r['preset'] + '-' + r['size'] + '-s' + str(r['seed']):<22} {r['psnr'] or 0:5.1f} "
              f"{(r['train_s'] or 0) / 60:5.1f}m {r['n_gaussians'] or 0:>7} "
              f"{100 * t['f1']:5.1f}/{100 * s['f1']:5.1f} {100 * t['map50']:5.1f}/{100 * s['map50']:5.1f} "
              f"{t['ids']:>4}/{s['ids']}/{s['ids_ground_truth']:<5} "
              f"{100 * r.get('gaga', {}).get('f1', float('nan')):5.1f} {100 * r['per_view']['map50']:8.1f}")
    for c in checks:
        print(f"{'met ' if c['met'] else 'MISS'} {c['criterion']:<40} {c['value']} (target {c['target']})")


def budget_minutes(text: str) -> dict[str, float]:
    """``"25"`` -> {"*": 25}; ``"small=7,medium=25"`` -> {"small": 7, "medium": 25}."""
    try:
        if "=" not in text:
            return {"*": float(text)}
        return {k.strip(): float(v) for k, v in (part.split("=", 1) for part in text.split(","))}
    except ValueError:
        raise SystemExit(f"--budget-min {text!r}: expected minutes, or size=minutes joined by commas") from None


def scans_to_run(args) -> list[tuple[ScanDir, dict]]:
    if args.scan:
        return [(ScanDir(s), {"preset": "scan", "size": "given", "seed": 0, "scan": s.name}) for s in args.scan]
    from splatscan.synthetic.generate import generate_scan

    out = []
    for preset in args.presets.split(","):
        for size in args.sizes.split(","):
            for seed in (int(s) for s in args.seeds.split(",")):
                root = args.work / f"{preset}-{size}-s{seed}"
                if not synthesis_complete(root):
                    print(f"generating {root}", flush=True)
                    generate_scan(root, preset=preset, size=size, seed=seed, noise=args.noise, contact_sheet=False,
                                  resume=True)
                out.append((ScanDir(root), {"preset": preset, "size": size, "seed": seed}))
    return out


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--scan", type=Path, action="append", default=[], help="existing synthetic scan(s)")
    ap.add_argument("--presets", default="corridor,office")
    ap.add_argument("--sizes", default="small,medium")
    ap.add_argument("--seeds", default="0")
    ap.add_argument("--noise", default="paper")
    ap.add_argument("--work", type=Path, default=Path("/tmp/splatscan-bench-trained"))
    ap.add_argument("--device", default="cpu", help="cpu | cuda | auto")
    ap.add_argument("--iterations", type=int, help="training steps (default: as many as fit --budget-min on "
                    "the CPU, 30000 on CUDA)")
    ap.add_argument("--budget-min", default="60", help="CPU training minutes when --iterations is not given: one "
                    "figure, or per size (small=7,medium=25)")
    ap.add_argument("--max-gaussians", type=int, default=TrainParams.max_gaussians)
    ap.add_argument("--threads", type=int, help="torch CPU threads")
    ap.add_argument("--variant", action="append", default=[], help="default | paper | gaga | NAME:k=v,... "
                    "(repeatable; default: default, paper, gaga)")
    ap.add_argument("--results", type=Path, default=RESULTS)
    ap.add_argument("--table", action="store_true", help="only the criteria and the table of the results file")
    args = ap.parse_args()
    if args.table:
        doc = json.loads(args.results.read_text())
        doc["criteria"] = criteria(doc["runs"])
        write_json(args.results, doc)
        print_table(doc["runs"], doc["criteria"])
        return

    variants = dict(parse_variant(v) for v in (args.variant or ["default", "paper", "gaga"]))
    if "default" not in variants:
        raise SystemExit("--variant: the default variant is the one this bench compares; include it")
    budgets = budget_minutes(args.budget_min)
    params = TrainParams(iterations=args.iterations, device=args.device, max_gaussians=args.max_gaussians,
                         threads=args.threads)
    doc = json.loads(args.results.read_text()) if args.results.is_file() else {}
    runs = doc.get("runs", [])
    for scan, meta in scans_to_run(args):
        budget = budgets.get(meta["size"], budgets.get("*"))
        if budget is None and args.iterations is None:
            raise SystemExit(f"--budget-min {args.budget_min!r}: no budget for size {meta['size']!r}")
        row = run_one(scan, meta, replace(params, cpu_budget_s=60 * (budget or 60)), variants)
        runs = [r for r in runs if (r["preset"], r["size"], r["seed"]) != (meta["preset"], meta["size"], meta["seed"])]
        runs.append(row)
        doc.update({"benchmark": "trained_splat", "date_utc": time.strftime("%Y-%m-%d", time.gmtime()),
                    "machine": f"{os.uname().machine}, {os.cpu_count()} cores", "runs": runs,
                    "criteria": criteria(runs)})
        write_json(args.results, doc)
    print_table(runs, doc.get("criteria", []))


if __name__ == "__main__":
    main()
