"""Robustness of the codebook to messier Gaussians than our generator makes: ours vs GAGA.

Synthetic scans put every surface Gaussian exactly on its surface, while a trained 3DGS
spreads centres around surfaces, blurs them, and leaves floaters near the camera path. This
bench rebuilds a scan's 3D side in those ways (the images, masks and ground truth stay as
they are, since they come from the true geometry) and reruns both methods with the median
depth rendered from the perturbed Gaussians, as the pipeline would.

    python bench/robustness.py --scan SCAN [--perturb thickness=0.01 --perturb floaters=0.05 ...]
    python bench/robustness.py --preset corridor --size medium --seed 0 --work /tmp/rob

A variant with ``depth_min_opacity`` gets its own depth/ (a linked sibling folder).

Perturbations (``name=value``, combine with ``+``, e.g. ``thickness=0.01+scale=1.5``):
- ``thickness=S``: each centre moves along its Gaussian's shortest axis (its surface normal)
  by N(0, S) metres.
- ``scale=K``: every Gaussian's scales are multiplied by K (a blurrier reconstruction).
- ``opacity=K``: every opacity is multiplied by K (surfaces made of translucent stacks, as
  trained 3DGS often builds them).
- ``floaters=F``: F x N extra Gaussians (1-5 cm, opacity 0.05-0.5, grey) within 0.2-1.5 m of
  random camera centres, where trained 3DGS leaves its floaters.
Writes bench/results/robustness.json ({"runs": {scan: report}}; rows of earlier runs on the same scan
are kept unless rerun) and prints a table of this run.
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

from splatscan.codebook.build import CodebookParams, run_codebook  # noqa: E402
from splatscan.errors import InputError  # noqa: E402
from splatscan.evaluate.run import run_evaluation  # noqa: E402
from splatscan.scene import GaussianScene, ScanDir  # noqa: E402
from splatscan.scene.gaussians import write_ply  # noqa: E402
from _scan_args import add_scan_arguments, scan_from_arguments  # noqa: E402

RESULTS = Path(__file__).resolve().parent / "results" / "robustness.json"
SHARED_PARTS = ("scan.json", "sparse", "masks", "images", "gt")


def parse_perturbation(text: str) -> dict[str, float]:
    out: dict[str, float] = {}
    for part in filter(None, text.split("+")):
        name, _, value = part.partition("=")
        if name not in ("thickness", "scale", "opacity", "floaters") or not value:
            raise SystemExit(f"--perturb {text!r}: expected thickness=S, scale=K, opacity=K or floaters=F joined by '+'")
        out[name] = float(value)
    return out


def normals_of(gs: GaussianScene) -> np.ndarray:
    """Each Gaussian's shortest axis in world coordinates (its surface normal for a flat disc)."""
    from scipy.spatial.transform import Rotation

    rot = Rotation.from_quat(gs.rotations[:, [1, 2, 3, 0]]).as_matrix()  # [N, 3, 3], columns = axes
    axis = np.argmin(gs.scales, axis=1)
    return rot[np.arange(len(gs)), :, axis]


def perturb(gs: GaussianScene, cam_centres: np.ndarray, spec: dict[str, float], seed: int) -> GaussianScene:
    rng = np.random.default_rng(seed)
    means, log_scales = gs.means.astype(np.float64), gs.log_scales.copy()
    if spec.get("thickness"):
        means = means + normals_of(gs) * rng.normal(0.0, spec["thickness"], (len(gs), 1))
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


def perturbed_copy(scan: ScanDir, work: Path, name: str, spec: dict[str, float], seed: int) -> ScanDir:
    """WORK/NAME: links to the scan's 2D side and ground truth, the perturbed gaussians.ply, no depth/."""
    root = work / name
    if (root / "gaussians.ply").is_file():
        return ScanDir(root)
    root.mkdir(parents=True, exist_ok=True)
    for part in SHARED_PARTS:
        src = scan.root / part
        if src.exists() and not (root / part).exists():
            os.symlink(src.resolve(), root / part)
    centres = np.array([c.center for c in scan.cameras.values()])
    gs = perturb(scan.gaussians(), centres, spec, seed) if spec else scan.gaussians()
    tmp = root / "gaussians.ply.part"
    write_ply(gs, tmp)
    tmp.replace(root / "gaussians.ply")
    return ScanDir(root)


def with_own_depth(scan: ScanDir, min_opacity: float) -> ScanDir:
    """A sibling of ``scan`` linking all but depth/, for depth made with another min_opacity."""
    if not min_opacity:
        return scan
    root = scan.root.parent / f"{scan.root.name}_op{min_opacity}"
    root.mkdir(exist_ok=True)
    for part in (*SHARED_PARTS, "gaussians.ply"):
        if (scan.root / part).exists() and not (root / part).exists():
            os.symlink((scan.root / part).resolve(), root / part)
    return ScanDir(root)


def depth_agreement(scan: ScanDir, n_views: int = 40) -> dict:
    """How far the rendered median depth strays from gt/depth on evenly spread views: the share
    of valid pixels within 5 cm, and the share pulled in front by over 20 % (floaters)."""
    views = scan.view_names[:: max(1, len(scan.view_names) // n_views)][:n_views]
    near, close = [], []
    for v in views:
        d, g = scan.read_depth(v), np.load(scan.root / "gt" / "depth" / f"{v}.npy")
        ok = np.isfinite(d) & np.isfinite(g)
        if ok.any():
            close.append(float(np.mean(np.abs(d[ok] - g[ok]) < 0.05)))
            near.append(float(np.mean(d[ok] < 0.8 * g[ok])))
    return {"views": len(views), "within_5cm": round(float(np.mean(close)), 4),
            "pulled_in_front": round(float(np.mean(near)), 4)}


def score(scan: ScanDir, out: Path, params: CodebookParams) -> dict:
    t0 = time.perf_counter()
    summary = run_codebook(scan.root, out, params)
    m = run_evaluation(scan.root, out)
    a, ids, d = m["association"]["pooled"], m["association"]["unique_ids"], m["detection"]
    return {"method": summary["method"], "f1": a["f1"], "precision": a["precision"], "recall": a["recall"],
            "miou": a["miou"], "ids_predicted": ids["predicted"], "ids_ground_truth": ids["ground_truth"],
            "map50": d["map50"], "mlamr": d.get("mlamr"), "seconds": round(time.perf_counter() - t0, 1)}


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    add_scan_arguments(ap, seed=0, work="/tmp/splatscan-bench-robustness")
    ap.add_argument("--perturb", action="append", default=[],
                    help="a perturbation (repeatable); the unperturbed scan runs first")
    ap.add_argument("--skip-unperturbed", action="store_true", help="do not rerun the unperturbed scan")
    ap.add_argument("--variant", action="append", default=[],
                    help="NAME:method[,k=v...] a codebook variant to run (repeatable), e.g. 'floor2cm:ours,depth_floor=0.02'; "
                         "default: ours (defaults: Luiten's depth), ours with depth_min_opacity=auto, gaga")
    args = ap.parse_args()

    scan = ScanDir(scan_from_arguments(args))
    if not scan.has_gt:
        raise SystemExit(f"{scan.root}: no gt/ folder; this bench needs ground truth to score")
    variants = {"ours": CodebookParams(), "ours, depth_min_opacity=auto": CodebookParams(depth_min_opacity="auto"),
                "gaga": CodebookParams(method="gaga")}
    if args.variant:
        variants = {}
        for v in args.variant:
            name, _, rest = v.partition(":")
            method, *sets = rest.split(",")
            variants[name] = CodebookParams.from_overrides(CodebookParams(method=method or "ours"),
                                                           **dict(s.split("=", 1) for s in sets))
    perturbations = ({} if args.skip_unperturbed else {"none": {}}) | {p: parse_perturbation(p) for p in args.perturb}
    rows = []
    for k, (pname, spec) in enumerate(perturbations.items()):
        pscan = perturbed_copy(scan, args.work / "perturbed", pname.replace("=", "").replace("+", "_"), spec, 1000 + k)
        for vname, params in variants.items():
            vscan = with_own_depth(pscan, params.depth_min_opacity)
            try:
                result = score(vscan, pscan.root.parent / f"{pscan.root.name}.{vname}", params)
            except InputError as exc:  # e.g. a min_opacity the depth pass refuses for this scene
                print(f"{pname} / {vname}: refused: {exc}", flush=True)
                rows.append({"perturbation": pname, "variant": vname, "refused": str(exc)})
                continue
            row = {"perturbation": pname, "variant": vname, **result}
            row["depth_vs_gt"] = depth_agreement(vscan) if (scan.root / "gt" / "depth").is_dir() else None
            rows.append(row)
            print(json.dumps(row), flush=True)

    report = {"scan": str(scan.root), "views": len(scan.view_names), "gaussians": len(scan.gaussians()),
              "variants": {k: v.to_dict() for k, v in variants.items()}, "rows": rows}
    doc = json.loads(RESULTS.read_text()) if RESULTS.is_file() else {"runs": {}}
    earlier = doc["runs"].get(scan.root.name, {})
    fresh = {(r["perturbation"], r["variant"]) for r in rows}
    report["rows"] = [r for r in earlier.get("rows", []) if (r["perturbation"], r["variant"]) not in fresh] + rows
    report["variants"] = {**earlier.get("variants", {}), **report["variants"]}
    doc["runs"][scan.root.name] = report
    RESULTS.parent.mkdir(parents=True, exist_ok=True)
    RESULTS.write_text(json.dumps(doc, indent=1))

    print(f"\n{'perturbation':<26} {'depth<5cm':>9} {'variant':<36} {'F1':>6} {'ids':>9} {'mAP50':>6} {'s':>6}")
    for r in rows:
        if "refused" in r:
            print(f"{r['perturbation']:<26} {'-':>9} {r['variant']:<36} refused (see the JSON)")
            continue
        agree = f"{100 * r['depth_vs_gt']['within_5cm']:8.1f}%" if r["depth_vs_gt"] else f"{'-':>9}"
        print(f"{r['perturbation']:<26} {agree} {r['variant']:<36} {100 * r['f1']:6.1f} "
              f"{r['ids_predicted']:>4}/{r['ids_ground_truth']:<4} {100 * r['map50']:6.1f} {r['seconds']:6.1f}")
    for p in perturbations:
        o = next((r for r in rows if r["perturbation"] == p and r["variant"] == "ours" and "f1" in r), None)
        g = next((r for r in rows if r["perturbation"] == p and r["variant"] == "gaga" and "f1" in r), None)
        if o and g and g["f1"] > 0:
            print(f"{p}: ours / GAGA F1 = {o['f1'] / g['f1']:.2f}")


if __name__ == "__main__":
    main()
