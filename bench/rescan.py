"""Re-scan comparison benchmark: synthetic base + re-scan pairs, the codebook on both,
`splatscan compare` and its evaluation; bench/results/rescan.json and a printed table.

    python bench/rescan.py --presets corridor office --seeds 0 1 2 --size medium --work /tmp/rsb

Each pair: the base scan (preset, size, seed, paper noise), a re-scan of it (seed + 100) with
10 % of its objects changed (at least one of each kind: moved, removed, added, swapped; one move
in three to another room where the building has several), the
default codebook on both, then the comparison (registration included, timed) and its scoring
(splatscan.evaluate.changes). Scans and results already under --work are reused.
Criteria: registration <= 5 cm and <= 0.5°; change precision and recall >= 0.90 per
class with ground truth; unchanged reported as moved <= 3 %; the comparison under 60 s.

``--before FILE``: another implementation of ``splatscan.compare.align`` (a copy of an earlier
commit's file, e.g. ``git show REV:shared/splatscan/compare/align.py > /tmp/align_before.py``) is
timed against the current one on the same pair's static structure in the same process (wall and
CPU seconds, their ratios, and both results' errors against the ground truth), ``registration_ab``
per run. ``--only-ready``: pairs whose scans and results are not all under --work are listed as
not run instead of generated.
"""

from __future__ import annotations

import argparse
import json
import os
import resource
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]


def change_counts(n_objects: int) -> dict[str, int]:
    n = max(4, round(0.1 * n_objects))
    kinds = ["moved", "removed", "added", "swapped"]
    out = {k: n // 4 for k in kinds}
    for i in range(n - 4 * (n // 4)):
        out[kinds[i]] += 1
    # one move in three goes to another room (plan_rescan places none in a one-room building)
    out["moved_room"] = out["moved"] // 3
    out["moved"] -= out["moved_room"]
    return out


def pair_tags(preset: str, size: str, seed: int, rescan_seed: int | None = None,
              changes: str | None = None) -> tuple[str, str]:
    """The work-folder names of a pair's base scan and re-scan (the default re-scan: seed + 100 with
    ``change_counts``; another re-scan seed or explicit changes get their own folder)."""
    tag = f"{preset}-s{seed}" if size == "medium" else f"{preset}-{size}-s{seed}"
    if rescan_seed is None and not changes:
        return tag, f"{tag}-rescan"
    rs = seed + 100 if rescan_seed is None else rescan_seed
    ch = "" if not changes else "-" + "-".join(p.strip().replace("=", "") for p in changes.split(",") if p.strip())
    return tag, f"{tag}-rescan-s{rs}{ch}"


def prepare(work: Path, preset: str, size: str, seed: int, rescan_seed: int | None = None,
            changes_text: str | None = None) -> tuple[Path, Path, Path, Path, dict]:
    from splatscan.codebook.build import CodebookParams, run_codebook
    from splatscan.scene import ScanDir
    from splatscan.synthetic.generate import generate_scan
    from splatscan.synthetic.rescan import parse_changes, plan_rescan

    tag, new_tag = pair_tags(preset, size, seed, rescan_seed, changes_text)
    base, new = work / tag, work / new_tag
    if not (base / "synth_summary.json").is_file():
        generate_scan(base, preset=preset, size=size, seed=seed, noise="paper", contact_sheet=False, overwrite=True)
    n_objects = len(json.loads((base / "gt" / "objects.json").read_text()))
    changes = parse_changes(changes_text) if changes_text else change_counts(n_objects)
    rs = seed + 100 if rescan_seed is None else rescan_seed
    if not (new / "synth_summary.json").is_file():
        plan = plan_rescan(base, changes, rs)
        generate_scan(new, preset=preset, size=size, seed=rs, noise="paper", contact_sheet=False,
                      overwrite=True, rescan=plan)
    outs = []
    for scan in (base, new):
        out = Path(str(scan) + "-out")
        if not (out / "codebook.json").is_file():
            run_codebook(scan, out, CodebookParams(), detection_views=ScanDir(scan).detection_views())
        outs.append(out)
    return base, outs[0], new, outs[1], {"objects": n_objects, "requested": changes, "rescan_seed": rs}


def registration_ab(before_file: Path, base: Path, bres: Path, new: Path, nres: Path) -> dict:
    """The registration of ``before_file`` (its own default parameters) and the current one on the
    same static structure: wall / CPU seconds, ratios, errors against gt/changes.json."""
    import importlib.util
    import sys

    import numpy as np

    from splatscan.compare import align
    from splatscan.compare.params import CompareParams
    from splatscan.compare.run import _groups
    from splatscan.scene import ScanDir

    spec = importlib.util.spec_from_file_location("align_before", before_file)
    before = importlib.util.module_from_spec(spec)
    sys.modules["align_before"] = before
    spec.loader.exec_module(before)
    bg, ng = ScanDir(base).gaussians(), ScanDir(new).gaussians()

    def excluded(groups):
        return np.unique(np.concatenate(list(groups.values()))) if groups else None

    bpts = align.static_points(bg, excluded(_groups(bres)))
    npts = align.static_points(ng, excluded(_groups(nres)))
    prior = align.median_size(bg) / align.median_size(ng)
    gt = json.loads((new / "gt" / "changes.json").read_text())["transform"]
    Rg, tg, sg = np.asarray(gt["R"]), np.asarray(gt["t"]), float(gt["s"])
    cams = np.array([c.center for c in ScanDir(new).cameras.values()])
    out = {"points": {"base": int(len(bpts)), "new": int(len(npts))}}
    # the earlier file's own defaults (the fields it reads that this CompareParams changed)
    old_defaults = {"ransac_iterations": 100000, "ransac_trials": 3}
    for name, mod, params in (("before", before, CompareParams(**old_defaults)), ("after", align, CompareParams())):
        w0, c0 = time.perf_counter(), time.process_time()
        try:
            sim, q = mod.register_similarity(bpts, npts, prior, params)
        except Exception as exc:  # the earlier method may refuse a pair; that is a result too
            out[name] = {"wall_s": round(time.perf_counter() - w0, 2), "cpu_s": round(time.process_time() - c0, 2),
                         "error": f"{type(exc).__name__}: {exc}"}
            continue
        err = np.linalg.norm(sim.apply(cams) - (cams @ (sg * Rg).T + tg), axis=1)
        ang = float(np.degrees(np.arccos(np.clip((np.trace(sim.R @ Rg.T) - 1) / 2, -1, 1))))
        out[name] = {"wall_s": round(time.perf_counter() - w0, 2), "cpu_s": round(time.process_time() - c0, 2),
                     "max_camera_error_m": round(float(err.max()), 5), "rotation_error_deg": round(ang, 5),
                     "scale_error": round(abs(sim.s / sg - 1), 6), "fitness": q.get("fitness"),
                     "timings_s": q.get("timings_s")}
    if "error" not in out["after"]:
        out["wall_ratio"] = round(out["before"]["wall_s"] / max(out["after"]["wall_s"], 1e-9), 2)
        out["cpu_ratio"] = round(out["before"]["cpu_s"] / max(out["after"]["cpu_s"], 1e-9), 2)
    return out


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--presets", nargs="+", default=["corridor", "office"])
    ap.add_argument("--seeds", nargs="+", type=int, default=[0, 1, 2])
    ap.add_argument("--size", default="medium")
    ap.add_argument("--work", type=Path, default=Path("/tmp/rsb"))
    ap.add_argument("--out", type=Path, default=ROOT / "bench" / "results" / "rescan.json")
    ap.add_argument("--reuse-registration", action="store_true", help="where --work already holds this pair's "
                    "comparison (cmp-*/changes.json of a full run), reuse its transform and its timings and rerun only "
                    "the matching and verification (recorded per run as registration_reused)")
    ap.add_argument("--only-ready", action="store_true", help="skip the pairs whose scans and results are not all "
                    "under --work yet (listed in the JSON as not run)")
    ap.add_argument("--before", type=Path, default=None, help="an earlier compare/align.py to time against the "
                    "current registration (registration_ab), on the pairs of --before-pairs")
    ap.add_argument("--before-pairs", nargs="+", default=["corridor-s0"], help="PRESET-sSEED tags")
    ap.add_argument("--rescan-seed", type=int, default=None, help="the re-scan's seed (default: each base seed + 100)")
    ap.add_argument("--changes", default=None, help="the re-scan's changes, as splatscan synth --rescan takes them "
                    "(e.g. moved=3,removed=2,added=2; default: 10 %% of the objects, every kind)")
    args = ap.parse_args()
    from splatscan.compare.params import CompareParams
    from splatscan.compare.run import run_comparison
    from splatscan.evaluate.changes import run_change_evaluation

    runs, skipped = [], []
    for seed in args.seeds:
        for preset in args.presets:
            tag, new_tag = pair_tags(preset, args.size, seed, args.rescan_seed, args.changes)
            need = [args.work / f"{t}-out" / "codebook.json" for t in (tag, new_tag)]
            if args.only_ready and not all(p.is_file() for p in need):
                skipped.append({"preset": preset, "seed": seed, "reason": "scans or results not ready in time"})
                continue
            base, bres, new, nres, info = prepare(args.work, preset, args.size, seed, args.rescan_seed, args.changes)
            out = args.work / f"cmp-{preset}-{args.size}-s{seed}" if new_tag.endswith("-rescan") else \
                args.work / f"cmp-{new_tag}"
            reused = ab = None
            if args.reuse_registration and (out / "changes.json").is_file():
                reused = json.loads((out / "changes.json").read_text())
                if "bench" not in reused:
                    reused = None
            if reused is not None:
                import numpy as np

                import splatscan.compare.align as align
                import splatscan.compare.run as crun

                t = reused["transform"]
                real = align.register_similarity

                def fixed(*a, _transform=t, **k):
                    q = {k2: v for k2, v in _transform.items() if k2 not in ("R", "t", "s", "convention")}
                    sim = align.Similarity(_transform["s"], np.asarray(_transform["R"]), np.asarray(_transform["t"]))
                    return sim, q
                crun_align = align
                crun_align.register_similarity = fixed
                summary = run_comparison(base, bres, new, nres, out, CompareParams())
                crun_align.register_similarity = real
                del crun
                wall, cpu = reused["bench"]["compare_wall_s"], reused["bench"]["compare_cpu_s"]
                summary["timings_s"] = reused["timings_s"]
            else:
                ab = registration_ab(args.before, base, bres, new, nres) \
                    if args.before and f"{preset}-s{seed}" in args.before_pairs else None
                r0 = resource.getrusage(resource.RUSAGE_SELF)
                t0 = time.perf_counter()
                summary = run_comparison(base, bres, new, nres, out, CompareParams())
                wall = time.perf_counter() - t0
                r1 = resource.getrusage(resource.RUSAGE_SELF)
                cpu = (r1.ru_utime - r0.ru_utime) + (r1.ru_stime - r0.ru_stime)
            doc_out = json.loads((out / "changes.json").read_text())
            if reused is not None:
                doc_out["timings_s"] = reused["timings_s"]
            doc_out["bench"] = {"compare_wall_s": round(wall, 2), "compare_cpu_s": round(cpu, 2),
                                "registration_reused": reused is not None}
            (out / "changes.json").write_text(json.dumps(doc_out, indent=1))
            m = run_change_evaluation(new, out)
            gt = json.loads((new / "gt" / "changes.json").read_text())
            runs.append({"preset": preset, "size": args.size, "seed": seed, **info,
                         "placed": {k: sum(r["class"] == k for r in gt["changes"]) for k in
                                    ("moved", "removed", "added", "swapped", "unchanged")},
                         "frame_scale": 1 / gt["transform"]["s"],
                         "compare_wall_s": round(wall, 2), "compare_cpu_s": round(cpu, 2),
                         "registration_reused": reused is not None,
                         "load_avg_1min_after": round(os.getloadavg()[0], 2),
                         "timings_s": summary["timings_s"], "registration": m["registration"],
                         "changes": m["changes"], "mapping": m["mapping"], "predicted": m["predicted"],
                         **({"registration_ab": ab} if ab else {})})
            print(f"{preset} s{seed}: reg {m['registration']['translation_error_m'] * 100:.2f} cm "
                  f"{m['registration']['rotation_error_deg']:.3f}°, " + ", ".join(
                      f"{c} P={m['changes'][c]['precision']} R={m['changes'][c]['recall']} "
                      f"Ro={m['changes'][c]['recall_observed']}" for c in ("moved", "removed", "added", "relabelled"))
                  + f", wall {wall:.1f} s (cpu {cpu:.1f} s)", flush=True)
    pooled = {}
    for c in ("moved", "removed", "added", "relabelled"):
        tp = sum(r["changes"][c]["tp"] for r in runs)
        pred = sum(r["changes"][c]["predicted"] for r in runs)
        sup = sum(r["changes"][c]["support"] for r in runs)
        obs = sum(r["changes"][c]["support_observed"] for r in runs)
        found_obs = sum(round((r["changes"][c]["recall_observed"] or 0) * r["changes"][c]["support_observed"])
                        for r in runs)
        pooled[c] = {"precision": round(tp / pred, 4) if pred else None, "recall": round(tp / sup, 4) if sup else None,
                     "recall_observed": round(found_obs / obs, 4) if obs else None, "tp": tp, "predicted": pred,
                     "support": sup, "support_observed": obs}
    by_kind: dict = {}
    for r in runs:
        for k, v in r["changes"].get("moved_by_kind", {}).items():
            agg = by_kind.setdefault(k, {"support": 0, "found": 0})
            agg["support"] += v["support"]
            agg["found"] += v["found"]
    for v in by_kind.values():
        v["recall"] = round(v["found"] / v["support"], 4) if v["support"] else None
    unverified = {"claims": sum(r["changes"].get("unverified", {}).get("claims", 0) for r in runs),
                  "of_gt_changes": sum(r["changes"].get("unverified", {}).get("of_gt_changes", 0) for r in runs)}
    missed = [{"preset": r["preset"], "seed": r["seed"], **m} for r in runs for m in r["changes"].get("missed", [])]
    moved = sum(r["changes"]["unchanged_as_moved"]["moved"] for r in runs)
    pairs = sum(r["changes"]["unchanged_as_moved"]["pairs"] for r in runs)
    worst = {"translation_error_m": max(r["registration"]["translation_error_m"] for r in runs),
             "max_error_m": max(r["registration"]["max_error_m"] for r in runs),
             "rotation_error_deg": max(r["registration"]["rotation_error_deg"] for r in runs),
             "scale_error": max(r["registration"]["scale_error"] for r in runs)}
    criteria = {
        "registration_le_5cm_0.5deg": worst["translation_error_m"] <= 0.05 and worst["max_error_m"] <= 0.05
        and worst["rotation_error_deg"] <= 0.5,
        "precision_recall_ge_0.90_per_class": {c: (v["precision"] is not None and v["precision"] >= 0.9
                                                   and v["recall"] is not None and v["recall"] >= 0.9)
                                               for c, v in pooled.items() if v["support"]},
        "precision_recall_observed_ge_0.90_per_class": {
            c: (v["precision"] is not None and v["precision"] >= 0.9 and v["recall_observed"] is not None
                and v["recall_observed"] >= 0.9) for c, v in pooled.items() if v["support_observed"]},
        "unchanged_as_moved_le_3pct": (moved / pairs if pairs else 0.0) <= 0.03,
        "compare_under_60s_wall": max(r["compare_wall_s"] for r in runs) < 60,
        "compare_under_60s_cpu": max(r["compare_cpu_s"] for r in runs) < 60,
    }
    abs_ = [r["registration_ab"] for r in runs if r.get("registration_ab")]
    if abs_:
        criteria["registration_after_le_5cm_0.5deg"] = all(
            "error" not in a["after"] and a["after"]["max_camera_error_m"] <= 0.05
            and a["after"]["rotation_error_deg"] <= 0.5 for a in abs_)
    doc = {"benchmark": "rescan", "size": args.size, "presets": args.presets, "seeds": args.seeds,
           "noise": "paper", "codebook": "default preset",
           "machine": f"{os.cpu_count()} cores shared with other jobs (load average in each run)",
           "runs": runs, "not_run": skipped, "pooled": pooled,
           "unchanged_as_moved": {"rate": round(moved / pairs, 4) if pairs else None, "moved": moved, "pairs": pairs},
           "moved_by_kind": by_kind, "unverified": unverified, "missed": missed,
           "registration_worst": worst, "criteria": criteria,
           "notes": "recall counts every ground-truth change; recall_observed only those whose objects the two "
                    "codebooks hold (an object the codebook never made cannot be compared). gt 'swapped' is "
                    "scored as the predicted 'relabelled'. missed: each gt change no prediction found, with the "
                    "detector's masks over its object on each side (IoU > 0.5)."}
    args.out.parent.mkdir(parents=True, exist_ok=True)
    args.out.write_text(json.dumps(doc, indent=1))
    print(json.dumps({"pooled": pooled, "unchanged_as_moved": doc["unchanged_as_moved"], "worst": worst,
                      "moved_by_kind": by_kind, "unverified": unverified, "criteria": criteria}, indent=1))
    print("| class | precision | recall | recall (observed) | tp | predicted | support |")
    print("| --- | --- | --- | --- | --- | --- | --- |")
    for c, v in pooled.items():
        print(f"| {c} | {v['precision']} | {v['recall']} | {v['recall_observed']} | {v['tp']} | {v['predicted']} | "
              f"{v['support']} |")
    for m in missed:
        ev = {k: m[k] for k in ("base_detector", "new_detector") if k in m}
        print(f"missed: {m['preset']} s{m['seed']} {m['class']} base {m['base_id']} new {m['new_id']}: "
              f"{json.dumps(ev)}")


if __name__ == "__main__":
    main()
