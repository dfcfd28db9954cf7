"""Where the codebook's quality goes as a building grows: scans that differ from a medium scan
in one way the full-size scan does (a longer flight, larger views, a denser splat), each scored
with the default codebook and with ablations of its suspect steps.

    python bench/quality_at_scale.py --scan office:medium --scan office:medium:image=768:spacing=0.017 \
        --scan office:medium:frames=300 --variant default --variant spatial_linkage=single --work /tmp/qas

A scan is PRESET:SIZE[:frames=N][:image=PX][:spacing=M][:seed=S] (SIZE's own frames, view size
and Gaussian spacing where not given); it is generated once under --work (paper noise). A
variant is `default` or comma-separated `--set` overrides of the default codebook
(`spatial_linkage=single,tau_spatial=0.5`). Each (scan, variant) runs the codebook and the
evaluation once (an existing row of the same scan and variant in the results is kept unless
--rerun) and records F1, precision, recall, ids against the objects in the test views, mAP@0.5
and the association errors (ground-truth objects held by a larger id, predicted fragments,
wrong labels). Writes bench/results/quality_at_scale.json ("rows") and prints a table.
"""

from __future__ import annotations

import argparse
import json
import platform
import shutil
import sys
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "shared"))

from _results import write_json  # noqa: E402

from splatscan.codebook.build import CodebookParams, run_codebook  # noqa: E402
from splatscan.evaluate.run import run_evaluation  # noqa: E402
from splatscan.scene import ScanDir  # noqa: E402
from splatscan.synthetic.generate import generate_scan  # noqa: E402
from splatscan.synthetic.scenes import SIZES, SizeSpec  # noqa: E402

RESULTS = Path(__file__).resolve().parent / "results" / "quality_at_scale.json"
SCAN_KEYS = {"frames": int, "image": int, "spacing": float, "seed": int}


def parse_scan(text: str) -> dict:
    """PRESET:SIZE[:key=value...] -> {"preset", "size", "seed", "spec": SizeSpec, "name"}."""
    parts = text.split(":")
    if len(parts) < 2:
        raise SystemExit(f"--scan {text!r}: write PRESET:SIZE[:frames=N][:image=PX][:spacing=M][:seed=S]")
    preset, size = parts[0], parts[1]
    if size not in SIZES:
        raise SystemExit(f"--scan {text!r}: size {size!r} is not one of {sorted(SIZES)}")
    given: dict = {}
    for kv in parts[2:]:
        key, _, value = kv.partition("=")
        if key not in SCAN_KEYS or not value:
            raise SystemExit(f"--scan {text!r}: {kv!r} is not one of {', '.join(k + '=' for k in SCAN_KEYS)}")
        given[key] = SCAN_KEYS[key](value)
    base = SIZES[size]
    seed = given.pop("seed", 0)
    if not given:
        return {"preset": preset, "size": size, "seed": seed, "name": f"{preset}-{size}-s{seed}", "spec": base}
    frames = dict(base.frames)
    frames[preset] = given.get("frames", base.frames[preset])
    tag = "-".join(f"{k}{v}" for k, v in sorted(given.items()))
    spec = SizeSpec(f"{size}-{tag}", frames, given.get("image", base.image_size),
                    given.get("spacing", base.gaussian_spacing), base.floater_fraction)
    return {"preset": preset, "size": spec.name, "seed": seed, "name": f"{preset}-{spec.name}-s{seed}", "spec": spec}


def ensure_scan(work: Path, scan: dict) -> tuple[Path, float | None]:
    root = work / scan["name"]
    if (root / "synth_summary.json").is_file():
        return root, None
    SIZES.setdefault(scan["size"], scan["spec"])  # this process only: the scan's meta names it
    t0 = time.perf_counter()
    generate_scan(root, scan["preset"], scan["size"], scan["seed"], "paper", contact_sheet=False, overwrite=True)
    return root, time.perf_counter() - t0


def params_for(variant: str) -> CodebookParams:
    base = CodebookParams.from_preset("default")
    if variant == "default":
        return base
    overrides = dict(kv.split("=", 1) for kv in variant.split(","))
    return CodebookParams.from_overrides(base, **overrides)


def score(root: Path, out: Path, variant: str) -> dict:
    params = params_for(variant)
    if out.exists():
        shutil.rmtree(out)
    t0 = time.perf_counter()
    summary = run_codebook(root, out, params, detection_views=ScanDir(root).detection_views())
    wall = time.perf_counter() - t0
    m = run_evaluation(root, out, plot=False)
    a, e, ids = m["association"]["pooled"], m["association"]["errors"], m["association"]["unique_ids"]
    errors = {"gt": e["gt"], "predicted": e["predicted"], "merging_ids": e["merging_ids"],
              "gt_in_merging_ids": e["gt_in_merging_ids"], "largest_merge": e["largest_merge"]}
    return {"f1": round(a["f1"], 4), "precision": round(a["precision"], 4), "recall": round(a["recall"], 4),
            "ids": ids["predicted"], "gt_objects": ids["ground_truth"], "codebook_objects": summary["n_objects"],
            "map50": m["detection"].get("map50"), "errors": errors, "codebook_s": round(wall, 1),
            "choices": json.loads((out / "codebook.json").read_text()).get("choices", {})}


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--scan", action="append", required=True)
    ap.add_argument("--variant", action="append", default=None)
    ap.add_argument("--work", type=Path, required=True)
    ap.add_argument("--results", type=Path, default=RESULTS)
    ap.add_argument("--rerun", action="store_true", help="score again rows the results already hold")
    args = ap.parse_args()
    scans = [parse_scan(s) for s in args.scan]
    variants = args.variant or ["default"]
    for v in variants:
        params_for(v)  # a bad override fails before any scan is made
    doc = json.loads(args.results.read_text()) if args.results.is_file() else {"benchmark": "quality_at_scale"}
    rows = {(r["scan"], r["variant"]): r for r in doc.get("rows", [])}
    for scan in scans:
        root, synth_s = ensure_scan(args.work, scan)
        for v in variants:
            if (scan["name"], v) in rows and not args.rerun:
                continue
            print(f"[{scan['name']}] {v} ...", flush=True)
            row = {"scan": scan["name"], "variant": v, "views": len(ScanDir(root).cameras),
                   "image_size": scan["spec"].image_size, "spacing_m": scan["spec"].gaussian_spacing,
                   **score(root, args.work / f"{scan['name']}-out" / v.replace(",", "+"), v),
                   "date_utc": time.strftime("%Y-%m-%d %H:%M", time.gmtime())}
            if synth_s is not None:
                row["synth_s"] = round(synth_s, 1)
            rows[(scan["name"], v)] = row
            doc.update(machine=f"{platform.machine()}, Python {platform.python_version()}", rows=list(rows.values()))
            write_json(args.results, doc)
    print_table(list(rows.values()))


def print_table(rows: list[dict]) -> None:
    print(f"{'scan':<40}{'variant':<34}{'views':>6}{'F1':>7}{'P':>7}{'R':>7}{'ids/gt':>9}{'mAP':>7}"
          f"{'merged':>8}{'frag':>6}{'label':>6}")
    for r in rows:
        e = r.get("errors", {})
        gt, pred = e.get("gt", {}), e.get("predicted", {})
        print(f"{r['scan']:<40}{r['variant']:<34}{r['views']:>6}{r['f1']:>7.3f}{r['precision']:>7.3f}"
              f"{r['recall']:>7.3f}{str(r['ids']) + '/' + str(r['gt_objects']):>9}{(r['map50'] or 0):>7.3f}"
              f"{gt.get('merged', '-')!s:>8}{pred.get('fragment', '-')!s:>6}{pred.get('wrong_label', '-')!s:>6}")


if __name__ == "__main__":
    main()
