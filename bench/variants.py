"""Codebook variants on existing scans, 2A run once per scan: the ablation rows of 2B-3B.

    python bench/variants.py --scan SCAN [--scan SCAN ...] \
        --variant base --variant fold:absorb_same_label=0.6 --variant strict:support_share=0.2,nested_ratio=0.3

Every variant starts from the default preset (``preset=paper`` in a variant starts from the
paper's). Variants that differ only after 2A (2B-3B settings) share one 2A pass per scan, so a
row costs seconds at medium size; a variant that changes the depth or 2A settings gets its own
pass. Each row is scored against the scan's gt/ (``splatscan.evaluate.run``) and written under
--work. Writes bench/results/variants.json ({"runs": {scan name: {variant: row}}}, merged with
what an earlier run wrote) after every scan, and prints a table of F1, ids and mAP@0.5 per scan
with the mean over the scans of each preset.
"""

from __future__ import annotations

import argparse
import json
import sys
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "shared"))
from _results import write_json  # noqa: E402

from splatscan.codebook.build import CodebookParams, build_objects, collect_masks, ensure_depth, ensure_tile_depth  # noqa: E402
from splatscan.codebook.result import compute_detections, write_result  # noqa: E402
from splatscan.evaluate.run import run_evaluation  # noqa: E402
from splatscan.scene import ScanDir  # noqa: E402
from splatscan.scene.cleaning import CleanParams, classify_gaussians, flight_path  # noqa: E402

RESULTS = Path(__file__).resolve().parent / "results" / "variants.json"
# what the depth pass and 2A read: variants equal on these share one 2A pass
FIRST_PASS = ("clean", "depth_min_opacity", "depth_pass", "depth_window", "depth_cap", "depth_floor", "core_jump",
              "core_support", "core_erode", "method", "box_source")


def parse_variant(text: str) -> tuple[str, CodebookParams]:
    name, _, rest = text.partition(":")
    kv = dict(s.split("=", 1) for s in rest.split(",") if "=" in s)
    base = CodebookParams.from_preset(kv.pop("preset", "default"))
    return name, CodebookParams.from_overrides(base, **kv)


def first_pass(scan: ScanDir, params: CodebookParams):
    """Depth (cleaned as ``params`` say; the scan's depth/ must have been made the same way) and
    2A on every mask: -> (entries, keep, tile settings)."""
    gs = scan.gaussians()
    keep, clean = None, None
    if params.cleans:
        clean = CleanParams()
        keep, _, _ = classify_gaussians(gs, clean, flight_path(scan.cameras))
    views = scan.view_names
    test_views = list(scan.detection_views())
    need = sorted(set(v for v in views if scan.has_masks(v)) | set(test_views))
    full = need if params.depth_pass == "full" else sorted(test_views)
    ensure_depth(scan, full, min_opacity=params.depth_min_opacity, opacities=gs.opacities, clean=clean, keep=keep)
    tiles, _ = ensure_tile_depth(scan, sorted(set(need) - set(full)), params, clean=clean, keep=keep,
                                 opacities=gs.opacities)
    return collect_masks(scan, gs.means, params, keep=keep, tile_settings=tiles), keep, tiles


def score(scan: ScanDir, out: Path, params: CodebookParams, entries, keep, tiles) -> dict:
    means = scan.gaussians().means
    t0 = time.perf_counter()
    timings, choices = {}, {}
    objects = build_objects(entries, means, len(scan.classes), params, timings, choices)
    test_views = list(scan.detection_views())
    detections = compute_detections(scan, test_views, objects, means, params, keep, depth_settings=tiles)
    write_result(out, scan, params, entries, objects, means, detections, timings, choices=choices)
    seconds = time.perf_counter() - t0
    m = run_evaluation(scan.root, out, plot=False)
    a, errors = m["association"], m["association"]["errors"]
    return {"f1": round(a["pooled"]["f1"], 4), "ids": a["unique_ids"]["predicted"],
            "gt_ids": a["unique_ids"]["ground_truth"], "map50": round(m["detection"]["map50"], 4),
            "objects": len(objects), "errors": {"gt": errors["gt"], "predicted": errors["predicted"]},
            "seconds_2b_3b": round(seconds, 2), "params": params.to_dict()}


def print_table(doc: dict, names: list[str]) -> None:
    print(f"{'scan':<24}" + "".join(f"{n:>22}" for n in names))
    groups: dict[str, list[dict]] = {}
    for scan, rows in doc["runs"].items():
        groups.setdefault(scan.rsplit("-s", 1)[0], []).append(rows)
        cells = [rows.get(n) for n in names]
        print(f"{scan:<24}" + "".join(f"{c['f1']:>8.3f} {c['ids']:>4}/{c['gt_ids']:<3} {c['map50']:>5.3f}"
                                      if c else f"{'':>22}" for c in cells))
    for group, runs in groups.items():
        means = []
        for n in names:
            vals = [r[n]["f1"] for r in runs if n in r]
            means.append(f"{sum(vals) / len(vals):>22.3f}" if len(vals) == len(runs) else f"{'':>22}")
        print(f"{group + ' mean F1':<24}" + "".join(means))


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--scan", type=Path, action="append", required=True, help="a scan with gt/ (repeatable)")
    ap.add_argument("--variant", action="append", default=[], help="NAME[:k=v,...] (repeatable; default: base)")
    ap.add_argument("--work", type=Path, default=Path("/tmp/splatscan-bench-variants"))
    ap.add_argument("--results", type=Path, default=RESULTS)
    args = ap.parse_args()
    variants = dict(parse_variant(v) for v in (args.variant or ["base"]))
    doc = json.loads(args.results.read_text()) if args.results.is_file() else {}
    doc.setdefault("runs", {})
    for root in args.scan:
        scan = ScanDir(root)
        if not scan.has_gt:
            raise SystemExit(f"{root}: no gt/ folder; this bench scores against ground truth")
        passes: dict[tuple, tuple] = {}
        rows = doc["runs"].setdefault(scan.root.name, {})
        for name, params in variants.items():
            key = tuple(str(getattr(params, f)) for f in FIRST_PASS)
            if key not in passes:
                t0 = time.perf_counter()
                passes[key] = first_pass(scan, params)
                print(f"{scan.root.name}: depth and 2A in {time.perf_counter() - t0:.0f} s", flush=True)
            rows[name] = score(scan, args.work / scan.root.name / name, params, *passes[key])
            print(f"{scan.root.name} {name}: F1 {rows[name]['f1']:.3f}, ids {rows[name]['ids']} for "
                  f"{rows[name]['gt_ids']}, mAP@0.5 {rows[name]['map50']:.3f}", flush=True)
        args.results.parent.mkdir(parents=True, exist_ok=True)
        write_json(args.results, doc, indent=1)  # after every scan: a long run loses nothing
    print_table(doc, list(variants))


if __name__ == "__main__":
    main()
