"""The design check against planted deviations: precision and recall of ``missing``,
``displaced``, ``other_type`` and ``not_in_design``, and that a place the capture never saw is
never reported ``missing``.

    python bench/design_check.py --presets corridor,office --size small --seeds 0,1 --work /tmp/design

Each scan is generated once under --work (paper detector noise) with --design's deviations
planted in gt/design.ifc, then the default codebook, the register, the design check and the
evaluation run on it; a step whose output is already there is not redone, so an interrupted
run resumes. Writes bench/results/design_check.json ("runs" per scan, "pooled" over them,
"criteria" with each target, its figure and whether it is met) and prints a table.
"""

from __future__ import annotations

import argparse
import json
import platform
import sys
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "shared"))
sys.path.insert(0, str(Path(__file__).resolve().parent))  # _registered

from _registered import ensure_registered  # noqa: E402

from splatscan.design.run import run_design_check  # noqa: E402
from splatscan.design.truth import parse_design_spec, write_design_truth  # noqa: E402
from splatscan.evaluate.run import run_evaluation  # noqa: E402
from splatscan.synthetic.generate import generate_scan  # noqa: E402

RESULTS = Path(__file__).resolve().parent / "results" / "design_check.json"
DEFAULT_DESIGN = "missing=3,displaced=3,other=2,extra=3,unseen=2"
TARGETS = {s: 0.9 for s in ("missing", "displaced", "not_in_design")}
COUNTED = ("installed", "displaced", "other_type", "missing", "not_seen", "not_in_design")


def run_one(work: Path, preset: str, size: str, seed: int, spec: dict) -> dict:
    scan = work / f"{preset}-{size}-s{seed}"
    out = work / f"{preset}-{size}-s{seed}-out"
    t = {}
    if not (scan / "synth_summary.json").is_file():
        t0 = time.perf_counter()
        generate_scan(scan, preset, size, seed, "paper", contact_sheet=False, overwrite=True)
        t["synth_s"] = time.perf_counter() - t0
    if not (scan / "gt" / "design_deviations.json").is_file():
        write_design_truth(scan, spec, seed)
    ensure_registered(scan, out, t)
    t0 = time.perf_counter()
    run_design_check(scan, out, scan / "gt" / "design.ifc")
    t["design_check_s"] = time.perf_counter() - t0
    d = run_evaluation(scan, out, plot=False)["design"]
    truth = json.loads((scan / "gt" / "design_deviations.json").read_text())
    return {"scan": scan.name, "preset": preset, "size": size, "seed": seed, "planted": truth["planted"],
            "alignment": d["alignment"], "alignment_rms_m": d["alignment_rms_m"],
            "per_status": {s: {k: d["per_status"][s][k] for k in ("right", "reported", "true", "precision", "recall")}
                           for s in COUNTED},
            "held": d.get("held"), "unverified": d["unverified"],
            "not_seen_reported_missing": d["not_seen_reported_missing"],
            "planted_not_seen_reported_missing": d["planted_not_seen_reported_missing"],
            "timings_s": {k: round(v, 1) for k, v in t.items()}}


def pooled(runs: list[dict]) -> dict:
    out = {}
    for s in COUNTED:
        c = {k: sum(r["per_status"][s][k] for r in runs) for k in ("right", "reported", "true")}
        c["precision"] = round(c["right"] / c["reported"], 4) if c["reported"] else None
        c["recall"] = round(c["right"] / c["true"], 4) if c["true"] else None
        out[s] = c
    held = [r["held"] for r in runs if r.get("held")]
    if held:
        out["held"] = {}
        for s in ("displaced", "not_in_design"):
            c = {k: sum(h[s][k] for h in held) for k in ("right", "true_held")}
            out["held"][s] = {**c, "recall": round(c["right"] / c["true_held"], 4) if c["true_held"] else None}
    out["unverified"] = sum(r["unverified"] for r in runs)
    out["not_seen_reported_missing"] = sum(r["not_seen_reported_missing"] for r in runs)
    out["planted_not_seen_reported_missing"] = sum(r["planted_not_seen_reported_missing"] for r in runs)
    return out


def criteria(pool: dict) -> list[dict]:
    rows = []
    for s, target in TARGETS.items():
        for k in ("precision", "recall"):
            v = pool[s][k]
            rows.append({"criterion": f"{s} {k} >= {target}", "value": v, "met": v is not None and v >= target})
    v = pool["planted_not_seen_reported_missing"]
    rows.append({"criterion": "planted not_seen never reported missing", "value": v, "met": v == 0})
    return rows


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--presets", default="corridor,office")
    ap.add_argument("--size", default="small")
    ap.add_argument("--seeds", default="0,1")
    ap.add_argument("--design", default=DEFAULT_DESIGN)
    ap.add_argument("--work", type=Path, required=True)
    ap.add_argument("--results", type=Path, default=RESULTS)
    args = ap.parse_args()
    spec = parse_design_spec(args.design)
    runs = [run_one(args.work, p, args.size, int(s), spec)
            for p in args.presets.split(",") for s in args.seeds.split(",")]
    pool = pooled(runs)
    doc = {"benchmark": "design_check", "date_utc": time.strftime("%Y-%m-%d", time.gmtime()),
           "machine": f"{platform.machine()}, {platform.python_implementation()} {platform.python_version()}",
           "setup": {"presets": args.presets, "size": args.size, "seeds": args.seeds, "design": args.design,
                     "noise": "paper", "codebook": "default"},
           "runs": runs, "pooled": pool, "criteria": criteria(pool)}
    args.results.parent.mkdir(parents=True, exist_ok=True)
    args.results.write_text(json.dumps(doc, indent=1) + "\n")
    print(f"{'status':<16}{'right':>7}{'reported':>10}{'true':>6}{'precision':>11}{'recall':>8}")
    for s in COUNTED:
        c = pool[s]
        print(f"{s:<16}{c['right']:>7}{c['reported']:>10}{c['true']:>6}{str(c['precision']):>11}{str(c['recall']):>8}")
    for s, c in pool.get("held", {}).items():
        print(f"{s} recall over the true ones the inventory holds: {c['right']} of {c['true_held']} = {c['recall']}")
    print(f"unverified elements (something at the place, no asset): {pool['unverified']}")
    for r in doc["criteria"]:
        print(f"{'met' if r['met'] else 'NOT met':<8} {r['criterion']}: {r['value']}")


if __name__ == "__main__":
    main()
