"""The inspection checks against planted violations (the targets below): precision and
recall of the failures over every true violation, the planted ones' recall, "cannot decide"
counted apart.

    python bench/checks.py --size medium --seeds 0,1,2 --work /tmp/checks

Each scan is generated once under --work (corridor preset, paper detector noise, the
--violations planted), then the default codebook, the register, the checks and the
evaluation run on it; a step whose output is already there is not redone, so an interrupted
run resumes. Writes bench/results/checks.json ("runs" per scan, "pooled" over them,
"criteria" with each target, its figure and whether it is met) and prints a table.
"""

from __future__ import annotations

import argparse
import json
import sys
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "shared"))
sys.path.insert(0, str(Path(__file__).resolve().parent))  # _registered

from _registered import ensure_registered  # noqa: E402

from splatscan.checks.run import CheckParams, run_checks  # noqa: E402
from splatscan.evaluate.run import run_evaluation  # noqa: E402
from splatscan.synthetic.generate import generate_scan  # noqa: E402

RESULTS = Path(__file__).resolve().parent / "results" / "checks.json"
TARGETS = {"precision": (">=", 0.95), "recall": (">=", 0.95), "planted_recall": (">=", 1.0)}
RULE_TARGETS = {"precision": 0.95, "recall": 0.95}  # per rule
LAYOUTS = "mounting=1,sign=2,obstruction=2,obstacles=4,beside=4,partition=2"  # --violations layouts


def run_one(work: Path, preset: str, size: str, seed: int, violations: str) -> dict:
    scan = work / f"{preset}-{size}-s{seed}-v"
    out = work / f"{preset}-{size}-s{seed}-v-out"
    t = {}
    if not (scan / "synth_summary.json").is_file():
        t0 = time.perf_counter()
        generate_scan(scan, preset, size, seed, "paper", contact_sheet=False, overwrite=True, violations=violations)
        t["synth_s"] = time.perf_counter() - t0
    ensure_registered(scan, out, t)
    t0 = time.perf_counter()
    summary = run_checks(scan, out, CheckParams())
    t["checks_s"] = time.perf_counter() - t0
    metrics = run_evaluation(scan, out, plot=False)
    c = metrics["checks"]
    gt = json.loads((scan / "gt" / "violations.json").read_text())
    views = json.loads((scan / "synth_summary.json").read_text())["views"]
    per_rule = {k: {f: v[f] for f in ("n_true", "n_failing", "found", "missed", "false_failures", "cannot_decide",
                                      "planted", "precision", "recall")} | {
                    "missed_objects": v.get("missed_objects", []),
                    "false_failure_assets": v.get("false_failure_assets", [])}
                for k, v in c["per_rule"].items()}
    return {"scan": scan.name, "preset": preset, "size": size, "seed": seed, "views": views,
            "obstruction": obstruction_evidence(out), "by_showing": by_showing(scan, out, gt),
            "violations_requested": violations, "planted": gt["planted"],
            "association_f1": metrics["association"]["pooled"]["f1"], "matched_objects": c["matched_objects"],
            "precision": c["precision"], "recall": c["recall"], "found": c["found"], "missed": c["missed"],
            "false_failures": c["false_failures"], "cannot_decide": c["cannot_decide"], "planted_found": c["planted"],
            "per_rule": per_rule, "checks_summary": summary["items"],
            "timings_s": {**{k: round(v, 1) for k, v in t.items()}, **summary["timings_s"]}}


MIN_VIEWS = 2  # the codebook keeps no object resting on a single mask (its object filter, 3A)


def showing(scan: Path, objects: set[int]) -> dict[int, dict]:
    """How the capture showed each true object of ``objects``: in how many views its true
    instance mask (gt/instances: what the camera sees of it, occlusion included) has any pixel,
    in how many it covers at least the paper detector's ``small_area`` of the image (the size at
    which area alone halves its recall; ``fair_views``), its largest showing in pixels, the
    detections the simulated detector would make of it on average (``expected_detections``:
    its recall model, from distance, occlusion and area) and the detector's masks that cover it
    (intersection over union >= 0.5 with the true mask, by label). ``seen``: fair in at least
    ``MIN_VIEWS`` views (the codebook keeps no object seen by one mask)."""
    from splatscan.scene import ScanDir
    from splatscan.synthetic.detector_noise import _occlusion, noise_config

    cfg = noise_config("paper")
    sd = ScanDir(scan)
    gt = sd.gt
    out = {o: {"views": 0, "fair_views": 0, "max_px": 0, "expected_detections": 0.0, "masked_as": {}}
           for o in objects}
    for view in sd.view_names:
        inst = gt.instances(view)
        recs = [r for r in inst.masks if r.id in objects]
        if not recs:
            continue
        depth = gt.depth(view)
        dets = sd.read_masks(view).masks if sd.has_masks(view) else []
        for r in recs:
            m = r.decode()
            px = int(m.sum())
            if not px:
                continue
            o = out[r.id]
            area = px / float(m.size)
            o["views"] += 1
            o["fair_views"] += area >= cfg.small_area
            o["max_px"] = max(o["max_px"], px)
            if depth is not None:
                dv = depth[m]
                dv = dv[np.isfinite(dv)]
                d = float(np.median(dv)) if len(dv) else 1e3
                occ = _occlusion(m, depth, d)
                o["expected_detections"] += (cfg.recall / (1.0 + (d / cfg.miss_distance) ** 2)
                                             * (1.0 - cfg.occlusion_miss * occ) * area / (area + cfg.small_area))
            for det in dets:
                dm = det.decode()
                inter = int((dm & m).sum())
                if inter and inter / float((dm | m).sum()) >= 0.5:
                    o["masked_as"][det.label] = o["masked_as"].get(det.label, 0) + 1
    for o in out.values():
        o["expected_detections"] = round(o["expected_detections"], 2)
        o["seen"] = o["fair_views"] >= MIN_VIEWS
    return out


def by_showing(scan: Path, out: Path, gt: dict) -> dict:
    """Per asset rule: the true violations split by whether the capture saw the unit
    (``showing``): found / missed / cannot decide over all of them and over the seen ones, each
    miss with how the capture showed it; and, for the obstruction rule, "cannot decide" over
    the units the capture saw (a wall-mounted unit shows only to cameras in front of its wall)."""
    from splatscan.evaluate.checks import match_3d
    from splatscan.register.model import read_register

    doc = json.loads((out / "checks.json").read_text())
    match = match_3d(scan, read_register(out))
    status = {r["id"]: {it["assets"][0]: it["status"] for it in r["items"] if it["assets"]} for r in doc["rules"]}
    rules = [g for g in gt["rules"] if g["check"] != "travel_distance"]
    obstruction = next((g for g in rules if g["check"] == "obstruction"), None)
    units = set()
    if obstruction is not None:
        units = ({v["object"] for v in obstruction["violations"]} | set(obstruction["compliant"])
                 | {a["object"] for a in obstruction["ambiguous"]})
    shown = showing(scan, units | {v["object"] for g in rules for v in g["violations"]})
    planted = {(p["rule"], p["object"]): p for p in gt["planted"] if "rule" in p and "object" in p}
    per_rule = {}
    for g in rules:
        tally = {w: {"found": 0, "missed": 0, "cannot_decide": 0} for w in ("all", "seen")}
        misses = []
        for v in g["violations"]:
            a = match.get(v["object"])
            st = status.get(g["rule"], {}).get(a) if a is not None else None
            k = "found" if st == "fail" else "cannot_decide" if st == "cannot_decide" else "missed"
            sh = shown[v["object"]]
            for w in ("all", "seen") if sh["seen"] else ("all",):
                tally[w][k] += 1
            if k != "found":
                misses.append({"object": v["object"], "asset": a, "status": st, "planted": v.get("planted", False),
                               "layout": planted.get((g["rule"], v["object"]), {}).get("kind"),
                               "obstacle": planted.get((g["rule"], v["object"]), {}).get("obstacle_label"),
                               **sh})
        for t in tally.values():
            t["recall"] = round(t["found"] / (t["found"] + t["missed"]), 4) if t["found"] + t["missed"] else None
        per_rule[g["rule"]] = {**tally, "not_found": misses}
    cd = None
    if obstruction is not None:
        seen_units = [u for u in units if shown[u]["seen"]]
        judged = [u for u in seen_units if match.get(u) in status.get(obstruction["rule"], {})]
        undecided = [u for u in judged if status[obstruction["rule"]][match[u]] == "cannot_decide"]
        cd = {"units": len(units), "seen": len(seen_units), "seen_judged": len(judged),
              "cannot_decide": len(undecided), "objects": sorted(undecided),
              "share": round(len(undecided) / len(judged), 4) if judged else None}
    return {"per_rule": per_rule, "obstruction_cannot_decide_on_seen": cd}


FLUSH_LABELS = ("door", "window", "exit sign", "fire alarm", "poster", "whiteboard", "television")


def obstruction_evidence(out: Path) -> dict:
    """The obstruction rule's items: which evidence decided each unit's front, how many got
    no front ("cannot decide" for want of one), and failures blamed on a flush wall-mounted
    neighbour (doors, windows, signs, alarms beside the unit: none expected)."""
    doc = json.loads((out / "checks.json").read_text())
    rule = next((r for r in doc["rules"] if r["check"] == "obstruction"), None)
    if rule is None:
        return {}
    fronts: dict[str, int] = {}
    no_front = flush_blamed = 0
    for it in rule["items"]:
        how = it["measured"].get("front_from")
        fronts[str(how)] = fronts.get(str(how), 0) + 1
        if it["status"] == "cannot_decide" and "front" in it["reason"] and "facing" not in it["measured"]:
            no_front += 1
        if it["status"] == "fail":
            flush_blamed += sum(1 for b in it["measured"].get("blocking", []) if b["label"] in FLUSH_LABELS)
    n = len(rule["items"])
    return {"units": n, "front_from": fronts, "no_front": no_front,
            "no_front_share": round(no_front / n, 4) if n else None, "flush_neighbours_blamed": flush_blamed,
            "strays": len(doc.get("strays", []))}


def pooled(runs: list[dict]) -> dict:
    f = sum(r["found"] for r in runs)
    m = sum(r["missed"] for r in runs)
    fp = sum(r["false_failures"] for r in runs)
    pn = sum(r["planted_found"]["n"] for r in runs)
    pf = sum(r["planted_found"]["found"] for r in runs)
    rules = sorted({k for r in runs for k in r["per_rule"]})
    per_rule = {}
    for k in rules:
        rs = [r["per_rule"][k] for r in runs if k in r["per_rule"]]
        a, b, c = (sum(x[f] for x in rs) for f in ("found", "missed", "false_failures"))
        per_rule[k] = {"found": a, "missed": b, "false_failures": c,
                       "precision": round(a / (a + c), 4) if a + c else None,
                       "recall": round(a / (a + b), 4) if a + b else None,
                       "cannot_decide_on_violations": sum(x["cannot_decide"]["on_violations"] for x in rs),
                       "cannot_decide_on_compliant": sum(x["cannot_decide"]["on_compliant"] for x in rs),
                       "planted": {"n": sum(x["planted"]["n"] for x in rs),
                                   "found": sum(x["planted"]["found"] for x in rs)}}
    units = sum(r["obstruction"].get("units", 0) for r in runs)
    no_front = sum(r["obstruction"].get("no_front", 0) for r in runs)
    obstruction = {"units": units, "no_front": no_front,
                   "no_front_share": round(no_front / units, 4) if units else None,
                   "flush_neighbours_blamed": sum(r["obstruction"].get("flush_neighbours_blamed", 0) for r in runs)}
    return {"obstruction": obstruction,
            "found": f, "missed": m, "false_failures": fp, "precision": round(f / (f + fp), 4) if f + fp else None,
            "recall": round(f / (f + m), 4) if f + m else None,
            "planted_recall": round(pf / pn, 4) if pn else None, "planted": {"n": pn, "found": pf},
            "cannot_decide": {k: sum(r["cannot_decide"][k] for r in runs) for k in runs[0]["cannot_decide"]},
            "per_rule": per_rule}


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--preset", default="corridor")
    ap.add_argument("--size", default="medium")
    ap.add_argument("--seeds", default="0,1,2")
    ap.add_argument("--violations", default="mounting=1,travel=1,sign=2,obstruction=2",
                    help=f"what to plant; the obstruction layouts that test buildings the checks were not tuned on: "
                         f"--violations {LAYOUTS} (add travel=1 on the corridor)")
    ap.add_argument("--work", type=Path, default=Path("/tmp/splatscan-checks-bench"))
    ap.add_argument("--note", default="")
    ap.add_argument("--results", type=Path, default=RESULTS)
    args = ap.parse_args()
    runs = []
    for seed in [int(s) for s in args.seeds.split(",")]:
        t0 = time.perf_counter()
        runs.append(run_one(args.work, args.preset, args.size, seed, args.violations))
        r = runs[-1]
        print(f"{r['scan']}: P {r['precision']} R {r['recall']} (found {r['found']}, missed {r['missed']}, false "
              f"{r['false_failures']}, cannot decide {r['cannot_decide']}), planted {r['planted_found']} "
              f"[{time.perf_counter() - t0:.0f} s]", flush=True)
    p = pooled(runs)
    criteria = {}
    for k, (op, target) in TARGETS.items():
        v = p[k]
        criteria[k] = {"target": f"{op} {target}", "value": v,
                       "met": v is not None and (v >= target if op == ">=" else v <= target)}
    for rule, v in p["per_rule"].items():
        for k, target in RULE_TARGETS.items():
            criteria[f"{rule}.{k}"] = {"target": f">= {target}", "value": v[k],
                                       "met": v[k] is None or v[k] >= target}
    share = p["obstruction"]["no_front_share"]
    criteria["obstruction.no_front_share"] = {"target": "<= 0.1", "value": share, "met": share is None or share <= 0.1}
    blamed = p["obstruction"]["flush_neighbours_blamed"]
    criteria["obstruction.flush_neighbours_blamed"] = {"target": "== 0", "value": blamed, "met": blamed == 0}
    doc = {"bench": "checks", "preset": args.preset, "size": args.size, "seeds": args.seeds, "noise": "paper",
           "codebook": "default", "violations": args.violations, "note": args.note,
           "criteria": criteria, "pooled": p, "runs": runs}
    args.results.parent.mkdir(parents=True, exist_ok=True)
    args.results.write_text(json.dumps(doc, indent=1))
    print(f"\n{'rule':32s} {'found':>5s} {'missed':>6s} {'false':>5s} {'P':>6s} {'R':>6s} {'cd viol':>7s} "
          f"{'cd ok':>5s} {'planted':>8s}")
    for k, v in p["per_rule"].items():
        print(f"{k:32s} {v['found']:5d} {v['missed']:6d} {v['false_failures']:5d} {str(v['precision']):>6s} "
              f"{str(v['recall']):>6s} {v['cannot_decide_on_violations']:7d} {v['cannot_decide_on_compliant']:5d} "
              f"{v['planted']['found']:>3d}/{v['planted']['n']:<3d}")
    print(f"{'pooled':32s} {p['found']:5d} {p['missed']:6d} {p['false_failures']:5d} {str(p['precision']):>6s} "
          f"{str(p['recall']):>6s}   planted recall {p['planted_recall']}")
    for k, c in criteria.items():
        print(f"{k}: {c['value']} (target {c['target']}) {'met' if c['met'] else 'NOT met'}")
    print(f"wrote {args.results}")


if __name__ == "__main__":
    main()
