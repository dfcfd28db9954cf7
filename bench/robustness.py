"""Robustness of the codebook to the artifacts of a trained 3DGS: ours (default and paper
presets) vs GAGA, on synthetic scans with their splat made messier.

    python bench/robustness.py --presets corridor,office --size medium --seeds 0,1,2 \\
        --artifacts none,trained,heavy --work /tmp/rob
    python bench/robustness.py --scan SCAN --artifacts trained        # an existing scan
    python bench/robustness.py --scan SCAN --perturb floaters=0.05   # the older perturbations
    python bench/robustness.py --presets corridor --size medium --seeds 0 --sweep --work /tmp/rob

``--artifacts LEVEL`` adds to each scan's Gaussians exactly what ``splatscan synth --artifacts
LEVEL`` adds (``splatscan.synthetic.artifacts``, docs/artifacts.md); images, masks and ground
truth stay as they are (they come from the true geometry), and each method renders its own
median depth from the splat it is given, as the pipeline would. Variants (``--variant``,
repeatable): ``default`` and ``paper`` (the codebook presets), ``gaga``, or
``NAME:preset=P,method=M,k=v,...`` for any other parameters.

``--sweep`` runs the artifact model's parameters over a grid (``_artifact_sweep.CELLS``: floater
placement, opacity, size and share; haze; the doubled layer; worst-case corners) and writes
"sweep" ({scan: rows and the worst cell}).

``--perturb`` (``name=value`` joined by ``+``) is the earlier bench's set: ``thickness=S``
(centres moved along the normal by N(0, S) m), ``scale=K``, ``opacity=K``, ``floaters=F``.

Writes bench/results/robustness.json: "artifact_runs" ({scan: rows}), "summary" (mean and
spread over seeds per preset, artifact level and variant, with the per-view detector's mAP),
"criteria" (the targets of the codebook-robustness issue, each with its figure and whether it
is met); the "runs" of the perturbation bench are kept. Prints the summary table.
"""

from __future__ import annotations

import argparse
import json
import os
import sys
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "shared"))
sys.path.insert(0, str(Path(__file__).resolve().parent))  # _scan_args, also when imported by a test

from _artifact_sweep import CELLS, PLAUSIBLE_PSNR_DROP_DB, cell_spec, print_sweep, render_psnr, worst_cell  # noqa: E402
from _results import write_json  # noqa: E402
from _scan_args import synthesis_complete  # noqa: E402

from splatscan.codebook.build import CodebookParams, run_codebook  # noqa: E402
from splatscan.errors import InputError  # noqa: E402
from splatscan.evaluate.run import run_evaluation, run_per_view_evaluation  # noqa: E402
from splatscan.scene import GaussianScene, ScanDir  # noqa: E402
from splatscan.scene.gaussians import write_ply  # noqa: E402
from splatscan.synthetic.artifacts import ArtifactSpec, add_artifacts, artifact_spec  # noqa: E402

RESULTS = Path(__file__).resolve().parent / "results" / "robustness.json"
SHARED_PARTS = ("scan.json", "sparse", "masks", "images", "gt")
NAMED_VARIANTS = {
    "default": lambda: CodebookParams.from_preset("default"),
    "paper": lambda: CodebookParams.from_preset("paper"),
    "gaga": lambda: CodebookParams(method="gaga"),
}


def parse_variant(text: str) -> tuple[str, CodebookParams]:
    if text in NAMED_VARIANTS:
        return text, NAMED_VARIANTS[text]()
    name, _, rest = text.partition(":")
    kv = dict(s.split("=", 1) for s in rest.split(",") if "=" in s)
    base = CodebookParams.from_preset(kv.pop("preset", "default"), method=kv.pop("method", "ours"))
    return name, CodebookParams.from_overrides(base, **kv)


def parse_perturbation(text: str) -> dict[str, float]:
    out: dict[str, float] = {}
    for part in filter(None, text.split("+")):
        name, _, value = part.partition("=")
        if name not in ("thickness", "scale", "opacity", "floaters") or not value:
            raise SystemExit(f"--perturb {text!r}: expected thickness=S, scale=K, opacity=K or floaters=F "
                             "joined by '+'")
        out[name] = float(value)
    return out


def perturb(gs: GaussianScene, cam_centres: np.ndarray, spec: dict[str, float], seed: int) -> GaussianScene:
    """The earlier bench's perturbations (see the module docstring)."""
    from splatscan.synthetic.artifacts import _normals

    rng = np.random.default_rng(seed)
    means, log_scales = gs.means.astype(np.float64), gs.log_scales.copy()
    if spec.get("thickness"):
        means = means + _normals(gs) * rng.normal(0.0, spec["thickness"], (len(gs), 1))
    if spec.get("scale"):
        log_scales = log_scales + np.float32(np.log(spec["scale"]))
    logits = gs.opacity_logits
    if spec.get("opacity"):
        alpha = np.clip(gs.opacities * spec["opacity"], 1e-4, 1 - 1e-4)
        logits = np.log(alpha / (1 - alpha)).astype(np.float32)
    out = GaussianScene(means, gs.quats, log_scales, logits, gs.sh, extra=dict(gs.extra))
    n_float = int(round(spec.get("floaters", 0.0) * len(gs)))
    if n_float:
        centres = cam_centres[rng.integers(len(cam_centres), size=n_float)]
        direction = rng.normal(size=(n_float, 3))
        direction /= np.linalg.norm(direction, axis=1, keepdims=True)
        pts = centres + direction * rng.uniform(0.2, 1.5, (n_float, 1))
        grey = rng.uniform(0.4, 0.9, (n_float, 1)) * np.ones((1, 3))
        floaters = GaussianScene.from_activated(
            pts, np.repeat(rng.uniform(0.01, 0.05, (n_float, 1)), 3, axis=1),
            np.tile([1.0, 0.0, 0.0, 0.0], (n_float, 1)), rng.uniform(0.05, 0.5, n_float), grey,
            sh_degree=gs.sh_degree)
        out = out.concatenated(floaters)
    return out


def link_parts(scan: ScanDir, root: Path, parts=SHARED_PARTS) -> None:
    """ROOT (made if missing) gets a link to each of the scan's ``parts`` it lacks."""
    root.mkdir(parents=True, exist_ok=True)
    for part in parts:
        src = scan.root / part
        if src.exists() and not (root / part).exists():
            os.symlink(src.resolve(), root / part)


def linked_copy(scan: ScanDir, root: Path, make_splat) -> ScanDir:
    """ROOT: links to the scan's 2D side and ground truth, ``make_splat()``'s gaussians.ply, no depth/."""
    if (root / "gaussians.ply").is_file():
        return ScanDir(root)
    link_parts(scan, root)
    tmp = root / "gaussians.ply.part"
    write_ply(make_splat(), tmp)
    tmp.replace(root / "gaussians.ply")
    return ScanDir(root)


def with_artifacts(scan: ScanDir, work: Path, level: str | ArtifactSpec) -> ScanDir:
    """The scan with an artifact level's (or any spec's) Gaussians added, in WORK/NAME+LEVEL."""
    spec = artifact_spec(level) if isinstance(level, str) else level
    if spec.name == "none":
        return scan
    seed = int(json.loads((scan.root / "scan.json").read_text()).get("synthetic", {}).get("seed", 0))

    def make():
        centres = np.array([c.center for c in scan.cameras.values()])
        gs, _, counts = add_artifacts(scan.gaussians(), centres, spec, np.random.default_rng([seed, 31]))
        print(f"{scan.root.name} + {spec.name}: {counts}", flush=True)
        return gs
    return linked_copy(scan, work / f"{scan.root.name}+{spec.name}", make)


def variant_scan(scan: ScanDir, params: CodebookParams) -> ScanDir:
    """A sibling linking all but depth/, one per way of making depth (cleaned or not, min
    opacity): variants that render the same depth share it."""
    recipe = f"{'clean' if params.cleans else 'raw'}-op{params.depth_min_opacity}"
    root = scan.root.parent / f"{scan.root.name}.depth-{recipe}"
    link_parts(scan, root, (*SHARED_PARTS, "gaussians.ply"))
    return ScanDir(root)


def depth_agreement(scan: ScanDir, n_views: int = 40) -> dict | None:
    """How far the rendered median depth strays from gt/depth on evenly spread views: the share
    of valid pixels within 5 cm, and the share pulled in front by over 20 % (floaters)."""
    if not (scan.root / "gt" / "depth").is_dir():
        return None
    views = scan.view_names[:: max(1, len(scan.view_names) // n_views)][:n_views]
    near, close = [], []
    for v in views:
        d, g = scan.read_depth(v), np.load(scan.root / "gt" / "depth" / f"{v}.npy")
        if d is None:
            continue
        ok = np.isfinite(d) & np.isfinite(g)
        if ok.any():
            close.append(float(np.mean(np.abs(d[ok] - g[ok]) < 0.05)))
            near.append(float(np.mean(d[ok] < 0.8 * g[ok])))
    if not close:
        return None
    return {"views": len(close), "within_5cm": round(float(np.mean(close)), 4),
            "pulled_in_front": round(float(np.mean(near)), 4)}


def score(scan: ScanDir, out: Path, params: CodebookParams) -> dict:
    t0 = time.perf_counter()
    summary = run_codebook(scan.root, out, params, detection_views=scan.detection_views())
    m = run_evaluation(scan.root, out)
    a, ids, d = m["association"]["pooled"], m["association"]["unique_ids"], m["detection"]
    return {"method": summary["method"], "f1": a["f1"], "precision": a["precision"], "recall": a["recall"],
            "miou": a["miou"], "ids_predicted": ids["predicted"], "ids_ground_truth": ids["ground_truth"],
            "map50": d["map50"], "mlamr": d.get("mlamr"), "clean": summary.get("clean"),
            "object_filter_rule": summary.get("object_filter_rule"), "seconds": round(time.perf_counter() - t0, 1)}


def run_scan(scan: ScanDir, work: Path, levels: dict[str, object], variants: dict[str, CodebookParams]) -> list[dict]:
    """Every variant on every artifact level (or perturbation) of one scan."""
    rows = []
    per_view = run_per_view_evaluation(scan.root)["detection"]["map50"]
    for level, make in levels.items():
        lscan = make()
        for vname, params in variants.items():
            vscan = variant_scan(lscan, params)
            try:
                result = score(vscan, vscan.root.parent / f"{lscan.root.name}.{vname}.out", params)
            except InputError as exc:  # e.g. a min_opacity the depth pass refuses for this scene
                print(f"{scan.root.name} {level} / {vname}: refused: {exc}", flush=True)
                rows.append({"artifacts": level, "variant": vname, "refused": str(exc)})
                continue
            row = {"artifacts": level, "variant": vname, **result, "per_view_map50": per_view,
                   "depth_vs_gt": depth_agreement(vscan)}
            rows.append(row)
            print(f"{scan.root.name:>24} {level:<10} {vname:<10} F1 {100 * row['f1']:5.1f}  ids "
                  f"{row['ids_predicted']}/{row['ids_ground_truth']}  mAP {100 * row['map50']:5.1f} "
                  f"(per-view {100 * per_view:.1f})  {row['seconds']} s", flush=True)
    return rows


def summarise(runs: dict[str, list[dict]]) -> list[dict]:
    """Mean and std over the scans (seeds) of each (scene preset, artifacts, variant)."""
    groups: dict[tuple, list[dict]] = {}
    for scan_name, rows in runs.items():
        preset = scan_name.rsplit("-s", 1)[0]  # corridor-medium-s0 -> corridor-medium
        for r in rows:
            if "f1" in r:
                groups.setdefault((preset, r["artifacts"], r["variant"]), []).append(r)
    out = []
    for (preset, level, variant), rows in sorted(groups.items()):
        def stat(key, rows=rows):
            v = np.array([r[key] for r in rows], float)
            return round(float(v.mean()), 4), round(float(v.std()), 4)
        out.append({"preset": preset, "artifacts": level, "variant": variant, "scans": len(rows),
                    "f1": stat("f1"), "miou": stat("miou"), "map50": stat("map50"),
                    "per_view_map50": stat("per_view_map50"), "ids_predicted": stat("ids_predicted"),
                    "ids_ground_truth": stat("ids_ground_truth")})
    return out


def criteria(summary: list[dict]) -> list[dict]:
    """The codebook-robustness issue's targets, where the summary holds what they need."""
    row = {(s["preset"], s["artifacts"], s["variant"]): s for s in summary}
    out = []

    def add(what, value, target, ok):
        out.append({"criterion": what, "value": value, "target": target, "met": bool(ok)})

    for preset, f1_min, map_gain, gaga_gain in (("corridor-medium", 0.90, 0.40, ("points", 0.25)),
                                                ("office-medium", 0.85, 0.35, ("ratio", 2.0))):
        none = row.get((preset, "none", "default"))
        if none:
            add(f"{preset} none: F1", none["f1"][0], f">= {f1_min}", none["f1"][0] >= f1_min)
            gt = none["ids_ground_truth"][0]
            add(f"{preset} none: ids vs ground truth", round(none["ids_predicted"][0] / gt - 1, 4), "within ±10 %",
                abs(none["ids_predicted"][0] / gt - 1) <= 0.10)
            gain = none["map50"][0] - none["per_view_map50"][0]
            add(f"{preset} none: mAP@0.5 - per-view", round(gain, 4), f">= {map_gain}", gain >= map_gain)
        for level, slack in (("trained", 0.03), ("heavy", 0.10)):
            r = row.get((preset, level, "default"))
            if none and r:
                drop = none["f1"][0] - r["f1"][0]
                add(f"{preset} {level}: F1 drop from none", round(drop, 4), f"<= {slack}", drop <= slack)
        r, g = row.get((preset, "trained", "default")), row.get((preset, "trained", "gaga"))
        if r and g:
            if gaga_gain[0] == "points":
                lead = r["f1"][0] - g["f1"][0]
                add(f"{preset} trained: F1 ahead of GAGA", round(lead, 4), f">= {gaga_gain[1]}", lead >= gaga_gain[1])
            else:
                ratio = r["f1"][0] / max(g["f1"][0], 1e-9)
                add(f"{preset} trained: F1 / GAGA's", round(ratio, 3), f">= {gaga_gain[1]}x", ratio >= gaga_gain[1])
    for level, f1_min in (("none", 0.85), ("trained", 0.82)):
        r = row.get(("corridor-full", level, "default"))
        if r:
            add(f"corridor-full {level}: F1", r["f1"][0], f">= {f1_min}", r["f1"][0] >= f1_min)
    return out


def print_table(summary: list[dict], checks: list[dict]) -> None:
    print(f"\n{'scans':<16} {'artifacts':<9} {'variant':<10} {'n':>2} {'F1':>12} {'mIoU':>6} {'ids':>11} "
          f"{'mAP50':>12} {'per-view':>8}")
    for s in summary:
        print(f"{s['preset']:<16} {s['artifacts']:<9} {s['variant']:<10} {s['scans']:>2} "
              f"{100 * s['f1'][0]:6.1f} ±{100 * s['f1'][1]:4.1f} {100 * s['miou'][0]:6.1f} "
              f"{s['ids_predicted'][0]:5.1f}/{s['ids_ground_truth'][0]:<5.1f} "
              f"{100 * s['map50'][0]:6.1f} ±{100 * s['map50'][1]:4.1f} {100 * s['per_view_map50'][0]:8.1f}")
    if checks:
        print()
        for c in checks:
            print(f"{'met ' if c['met'] else 'MISS'} {c['criterion']:<40} {c['value']:>8} (target {c['target']})")


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--scan", type=Path, action="append", default=[], help="existing scan(s); else synthetic ones")
    ap.add_argument("--presets", default="corridor", help="scene presets of the synthetic scans, comma-separated")
    ap.add_argument("--size", default="medium")
    ap.add_argument("--seeds", default="0", help="comma-separated")
    ap.add_argument("--noise", default="paper")
    ap.add_argument("--work", type=Path, default=Path("/tmp/splatscan-bench-robustness"))
    ap.add_argument("--artifacts", default="none,trained,heavy", help="artifact levels, comma-separated")
    ap.add_argument("--perturb", action="append", default=[], help="an earlier-bench perturbation instead (repeatable)")
    ap.add_argument("--variant", action="append", default=[], help="default | paper | gaga | NAME:k=v,... (repeatable; "
                    "default: default, paper, gaga)")
    ap.add_argument("--sweep", action="store_true", help="the artifact model's parameters over a grid instead of "
                    "--artifacts: one row per cell, the default codebook unless --variant is given")
    ap.add_argument("--sweep-cells", default=",".join(CELLS), help="the cells to run, comma-separated")
    ap.add_argument("--results", type=Path, default=RESULTS)
    args = ap.parse_args()

    default_variants = ["default"] if args.sweep else ["default", "paper", "gaga"]
    variants = dict(parse_variant(v) for v in (args.variant or default_variants))
    scans = [ScanDir(s) for s in args.scan]
    if not scans:
        from splatscan.synthetic.generate import generate_scan

        for preset in args.presets.split(","):
            for seed in (int(s) for s in args.seeds.split(",")):
                root = args.work / f"{preset}-{args.size}-s{seed}"
                if not synthesis_complete(root):
                    print(f"generating {root}", flush=True)
                    generate_scan(root, preset=preset, size=args.size, seed=seed, noise=args.noise, contact_sheet=False,
                                  resume=True)
                scans.append(ScanDir(root))
    doc = json.loads(args.results.read_text()) if args.results.is_file() else {}
    doc.setdefault("runs", {})
    doc.setdefault("artifact_runs", {})
    for scan in scans:
        if not scan.has_gt:
            raise SystemExit(f"{scan.root}: no gt/ folder; this bench needs ground truth to score")
        if args.sweep:
            cells = {c: (lambda c=c, scan=scan: with_artifacts(scan, args.work, cell_spec(c)))
                     for c in args.sweep_cells.split(",")}
            rows = run_scan(scan, args.work, cells, variants)
            base_psnr = render_psnr(scan)
            for r in rows:
                r["render_psnr"] = render_psnr(with_artifacts(scan, args.work, cell_spec(r["artifacts"])))  # made above
                r["render_psnr_drop"] = round(base_psnr - r["render_psnr"], 3)
                r["plausible"] = bool(r["render_psnr_drop"] <= PLAUSIBLE_PSNR_DROP_DB)
            doc = json.loads(args.results.read_text()) if args.results.is_file() else doc
            earlier = doc.setdefault("sweep", {}).get(scan.root.name, {})
            rows = [r for r in earlier.get("rows", []) if r["artifacts"] not in cells] + rows  # a subset of cells
            specs = {**earlier.get("cells", {}), **{c: cell_spec(c).to_dict() for c in cells}}
            worst, plausible = worst_cell(rows), worst_cell(rows, plausible_only=True)
            doc["sweep"][scan.root.name] = {"scan": str(scan.root), "surface_render_psnr": base_psnr, "cells": specs,
                                            "rows": rows, "worst": worst, "worst_plausible": plausible}
            write_json(args.results, doc, indent=1)
            print_sweep(rows, worst, plausible)
            continue
        if args.perturb:
            levels = {p: (lambda p=p, k=k, scan=scan: linked_copy(
                              scan, args.work / f"{scan.root.name}+{p}",
                              lambda: perturb(scan.gaussians(), np.array([c.center for c in scan.cameras.values()]),
                                              parse_perturbation(p), 1000 + k)))
                      for k, p in enumerate(args.perturb)}
        else:
            levels = {lv: (lambda lv=lv, scan=scan: with_artifacts(scan, args.work, lv))
                      for lv in args.artifacts.split(",")}
        rows = run_scan(scan, args.work, levels, variants)
        key = "runs" if args.perturb else "artifact_runs"
        # read again: another run of this bench (another preset or size) may have written since
        doc = json.loads(args.results.read_text()) if args.results.is_file() else doc
        doc.setdefault(key, {})
        earlier = doc[key].get(scan.root.name, {}).get("rows", [])
        fresh = {(r["artifacts"], r["variant"]) for r in rows}
        kept = [r for r in earlier if (r.get("artifacts", r.get("perturbation")), r["variant"]) not in fresh]
        seen = {**doc[key].get(scan.root.name, {}).get("variants", {}), **{k: v.to_dict() for k, v in variants.items()}}
        doc[key][scan.root.name] = {"scan": str(scan.root), "views": len(scan.view_names), "variants": seen,
                                    "rows": kept + rows}
        doc["summary"] = summarise({k: v["rows"] for k, v in doc["artifact_runs"].items()})
        doc["criteria"] = criteria(doc["summary"])
        args.results.parent.mkdir(parents=True, exist_ok=True)
        write_json(args.results, doc, indent=1)  # after every scan: a long run loses nothing
    if not args.sweep:
        print_table(doc.get("summary", []), doc.get("criteria", []))


if __name__ == "__main__":
    main()
