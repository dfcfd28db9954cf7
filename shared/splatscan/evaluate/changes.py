"""Scoring a comparison (OUT/changes.json) against a synthetic re-scan's gt/changes.json.

Registration: ``translation_error_m`` is the distance between where the predicted and the true
transform put the centroid of NEW's Gaussians (in the base frame, metres; an origin-free figure:
a raw ‖t - t_gt‖ grows with the distance of the world origin), ``max_error_m`` the largest such
distance over NEW's camera centres, ``rotation_error_deg`` the angle of R·R_gtᵀ and
``scale_error`` |s / s_gt - 1|.

Changes: each result's predicted ids are mapped to ground-truth object ids the way mask
association maps them (evaluate.run: the pooled-IoU Hungarian matches with IoU > 0.5 on the
test views, as the register metrics use them). A predicted id the association does not match
(no test view shows it, or its masks there overlap their object by IoU <= 0.5) is mapped by its
Gaussians instead: the ground-truth object holding most of them (gt/gaussian_objects.npy) when it
holds at least half; ``mapping`` counts both. An id whose Gaussians are mostly structure or
floaters (an object made of false-positive masks) maps to none: a change reported on it is a
false positive.

Per class (the gt's ``swapped`` is the predicted ``relabelled``): a predicted change is a true
positive when its mapped ground truth is that change (moved / relabelled: both ids map to the
pair's objects; removed: the base id maps to a removed object; added: the new id to an added
one). precision = TP / predicted, recall = gt changes found / support (every gt change of the
class); ``recall_observed`` divides by the gt changes whose objects the results hold (mapped
ids: what a comparison of these codebooks can find at all). ``unchanged_as_moved`` = predicted
moves whose objects did not move / predicted pairs of unmoved objects. A gt swap whose base (new) object no
base (new) codebook holds is, to the two inventories, an addition (a removal) of its other side:
a predicted ``added`` (``removed``) on that side is set aside (``half_swaps_set_aside``), neither
counted right nor wrong. ``moved_by_kind``: the moves found per kind (``along`` a wall / floor /
ceiling, to another ``room``); ``unverified``: the claims the comparison could not check, and
how many of them were true changes. ``missed``: each gt change no prediction found, with what
the detector gave of its object on each side (``detector_evidence``: the views holding it, the
masks over it with IoU > 0.5, their labels).
"""

from __future__ import annotations

import json
import time
from pathlib import Path

import numpy as np

from splatscan.errors import FormatError, InputError

METRICS_FORMAT = "splatscan-change-metrics/1"
GT_TO_PRED = {"moved": "moved", "removed": "removed", "added": "added", "swapped": "relabelled"}


def _id_map(scan_root: Path, result: Path) -> tuple[dict[int, int | None], dict]:
    """{predicted id: gt id or None} for every codebook object, and how each was mapped."""
    from splatscan.evaluate.run import association_metrics, association_overlaps, ordered_test_views
    from splatscan.inventory import read_codebook
    from splatscan.scene import ScanDir, ViewMasks

    scan = ScanDir(scan_root)
    views = ordered_test_views(scan)
    overlaps, _ = association_overlaps(scan, result, views)
    matches = association_metrics(overlaps)["matches"]
    by_assoc = {int(p): int(g) for g, p, v in matches if v > 0.5}
    seen: set[int] = set()
    for v in views:
        path = result / "masks" / f"{v}.json"
        if path.is_file():
            seen.update(m.id for m in ViewMasks.read(path, unique_ids=False).masks)
    ids = [int(o["id"]) for o in read_codebook(result)["objects"]]
    g_obj = None
    groups = None
    out: dict[int, int | None] = {}
    how = {"association": 0, "gaussians": 0, "unmatched_in_test_views": 0, "unmapped": 0}
    for pid in ids:
        if pid in by_assoc:
            out[pid] = by_assoc[pid]
            how["association"] += 1
            continue
        if g_obj is None:
            gpath = scan.root / "gt" / "gaussian_objects.npy"
            g_obj = np.load(gpath) if gpath.is_file() else np.zeros(0, np.int64)
            npz = result / "object_gaussians.npz"
            groups = np.load(npz) if npz.is_file() else {}
        assert groups is not None  # loaded with g_obj
        idx = np.asarray(groups[str(pid)]) if str(pid) in getattr(groups, "files", groups) else np.zeros(0, np.int64)
        idx = idx[idx < len(g_obj)]
        if len(idx):
            vals, counts = np.unique(g_obj[idx], return_counts=True)
            k = int(np.argmax(counts))
            if vals[k] >= 1 and counts[k] >= 0.5 * len(idx):
                out[pid] = int(vals[k])
                how["gaussians"] += 1
                continue
        out[pid] = None
        how["unmatched_in_test_views" if pid in seen else "unmapped"] += 1
    return out, how


def detector_evidence(scan_root: Path, object_id: int, min_iou: float = 0.5) -> dict:
    """How the scan's detector masks show one ground-truth object: the views holding a true
    instance of it (gt/instances), the masks over it (IoU > ``min_iou`` with that instance) and
    their labels. A change whose object no mask shows is beyond any comparison of inventories
    made from these masks."""
    from splatscan.scene import ScanDir, ViewMasks

    scan = ScanDir(scan_root)
    views = masks = 0
    labels: dict[str, int] = {}
    for path in sorted((scan.root / "gt" / "instances").glob("*.json")):
        inst = [m for m in ViewMasks.read(path, need_score=False).masks if m.id == object_id]
        if not inst:
            continue
        views += 1
        true = inst[0].decode()
        area = int(true.sum())
        if not scan.has_masks(path.stem):
            continue
        for m in scan.read_masks(path.stem).masks:
            pred = m.decode()
            inter = int(np.count_nonzero(pred & true))
            if inter and inter / (area + int(pred.sum()) - inter) > min_iou:
                masks += 1
                labels[m.label] = labels.get(m.label, 0) + 1
    return {"views_with_object": views, "masks_over_it": masks, "mask_labels": labels}


def _rotation_deg(a: np.ndarray, b: np.ndarray) -> float:
    c = (np.trace(a @ b.T) - 1) / 2
    return float(np.degrees(np.arccos(np.clip(c, -1.0, 1.0))))


def registration_errors(doc: dict, gt: dict, new_scan: Path) -> dict:
    from splatscan.scene import ScanDir

    p, g = doc["transform"], gt["transform"]
    R, t, s = np.asarray(p["R"]), np.asarray(p["t"]), float(p["s"])
    Rg, tg, sg = np.asarray(g["R"]), np.asarray(g["t"]), float(g["s"])
    scan = ScanDir(new_scan)
    cams = np.array([c.center for c in scan.cameras.values()])
    centroid = scan.gaussians().means.astype(np.float64).mean(axis=0)

    def err(x):
        return np.linalg.norm((x @ (s * R).T + t) - (x @ (sg * Rg).T + tg), axis=-1)

    return {"translation_error_m": round(float(err(centroid[None])[0]), 5),
            "max_error_m": round(float(err(cams).max()), 5),
            "rotation_error_deg": round(_rotation_deg(R, Rg), 5),
            "scale_error": round(abs(s / sg - 1.0), 6),
            "fitness": p.get("fitness"), "inlier_rmse": p.get("inlier_rmse")}


def change_metrics(doc: dict, gt: dict, base_map: dict, new_map: dict) -> dict:
    gts = {c: [r for r in gt["changes"] if r["class"] == c]
           for c in ("moved", "removed", "added", "swapped", "unchanged")}
    base_objs = {g for g in base_map.values() if g is not None}
    new_objs = {g for g in new_map.values() if g is not None}
    out: dict[str, object] = {}
    preds = doc["changes"]
    # a swap whose one side no codebook holds is, to the inventories, an addition (removal) of the
    # other side: a predicted added (removed) on it is set aside, neither right nor wrong
    half_swaps = {("new", r["new_id"]) for r in gts["swapped"] if r["base_id"] not in base_objs} | \
                 {("base", r["base_id"]) for r in gts["swapped"] if r["new_id"] not in new_objs}
    aside = {"added": 0, "removed": 0}
    missed: list[dict] = []  # gt changes no prediction found
    for gcls, pcls in GT_TO_PRED.items():
        truth = gts[gcls]
        if gcls in ("moved", "swapped"):
            keys = {(r["base_id"], r["new_id"]) for r in truth}
            observed = {k for k in keys if k[0] in base_objs and k[1] in new_objs}
        elif gcls == "removed":
            keys = {(r["base_id"], None) for r in truth}
            observed = {k for k in keys if k[0] in base_objs}
        else:
            keys = {(None, r["new_id"]) for r in truth}
            observed = {k for k in keys if k[1] in new_objs}
        tp, found, n_pred = 0, set(), 0
        for r in preds:
            if r["class"] != pcls or r.get("part_of") is not None:  # a fragment: its object's record counts
                continue
            b = base_map.get(r["base_id"]) if r["base_id"] is not None else None
            n = new_map.get(r["new_id"]) if r["new_id"] is not None else None
            if (pcls == "added" and ("new", n) in half_swaps) or (pcls == "removed" and ("base", b) in half_swaps):
                aside[pcls] += 1
                continue
            n_pred += 1
            if gcls in ("moved", "swapped"):
                key = (b, n)
            elif gcls == "removed":
                key = (b, None)
            else:
                key = (None, n)
            if key in keys and key not in found:
                tp += 1
                found.add(key)
        support = len(keys)
        missed.extend({"class": gcls, "base_id": k[0], "new_id": k[1]} for k in sorted(keys - found, key=str))
        if gcls == "moved":  # along a wall / floor / ceiling, or to another room
            kinds: dict[str, dict[str, int]] = {}
            for r in truth:
                k = kinds.setdefault(r.get("move") or "along", {"support": 0, "found": 0})
                k["support"] += 1
                k["found"] += int((r["base_id"], r["new_id"]) in found)
            out["moved_by_kind"] = kinds
        out[pcls] = {"precision": round(tp / n_pred, 4) if n_pred else None,
                     "recall": round(len(found) / support, 4) if support else None,
                     "recall_observed": round(len(found & observed) / len(observed), 4) if observed else None,
                     "support": support, "support_observed": len(observed), "predicted": n_pred, "tp": tp}
    # unchanged objects reported as moved
    unchanged = {r["base_id"] for r in gts["unchanged"]}
    pairs = moved = 0
    for r in preds:
        if r["base_id"] is None or r["new_id"] is None:
            continue
        b, n = base_map.get(r["base_id"]), new_map.get(r["new_id"])
        if b is not None and b == n and b in unchanged:
            pairs += 1
            moved += int(r["class"] == "moved")
    out["unchanged_as_moved"] = {"rate": round(moved / pairs, 4) if pairs else None, "moved": moved, "pairs": pairs}
    out["half_swaps_set_aside"] = aside
    out["missed"] = missed
    out["unverified"] = {"claims": sum(r["class"] == "unverified" for r in preds),
                         "of_gt_changes": sum(1 for r in preds if r["class"] == "unverified" and (
                             (r.get("claim") == "removed" and base_map.get(r["base_id"]) in
                              {g["base_id"] for g in gts["removed"]}) or
                             (r.get("claim") == "added" and new_map.get(r["new_id"]) in
                              {g["new_id"] for g in gts["added"]})))}
    return out


def run_change_evaluation(new_scan: str | Path, out_root: str | Path, progress=None) -> dict:
    """OUT a comparison of NEW_SCAN (with gt/changes.json) -> OUT/metrics.json."""
    from splatscan.compare.run import read_changes

    t0 = time.perf_counter()
    new_scan, out_root = Path(new_scan), Path(out_root)
    doc = read_changes(out_root)
    gt_path = new_scan / "gt" / "changes.json"
    if not gt_path.is_file():
        raise InputError(f"{new_scan}: no gt/changes.json — a comparison is scored against a synthetic re-scan "
                         "(`splatscan synth --rescan-of BASE ...`)")
    try:
        gt = json.loads(gt_path.read_text())
    except json.JSONDecodeError as exc:
        raise FormatError(gt_path, f"not valid JSON ({exc})") from exc
    if Path(doc["new"]["scan"]).resolve() != new_scan.resolve():
        raise InputError(f"{out_root} compares {doc['new']['scan']}, not {new_scan}")
    base_scan, base_result = Path(doc["base"]["scan"]), Path(doc["base"]["result"])
    new_result = Path(doc["new"]["result"])
    if gt.get("base_scan") and gt["base_scan"] != doc["base"]["name"]:
        raise InputError(f"{new_scan} is a re-scan of {gt['base_scan']}, but {out_root} compares it with "
                         f"{doc['base']['name']}")
    if progress:
        progress(0.1, "mapping the baseline's ids")
    base_map, base_how = _id_map(base_scan, base_result)
    if progress:
        progress(0.5, "mapping the re-scan's ids")
    new_map, new_how = _id_map(new_scan, new_result)
    changes = change_metrics(doc, gt, base_map, new_map)
    for m in changes["missed"]:  # what the detector gave of each missed change, on each side
        if m["base_id"] is not None:
            m["base_detector"] = detector_evidence(base_scan, m["base_id"])
        if m["new_id"] is not None:
            m["new_detector"] = detector_evidence(new_scan, m["new_id"])
    metrics = {"format": METRICS_FORMAT, "scan": str(new_scan), "comparison": str(out_root),
               "base_scan": str(base_scan),
               "registration": registration_errors(doc, gt, new_scan),
               "changes": changes,
               "mapping": {"base": base_how, "new": new_how},
               "gt_changes": {c: sum(r["class"] == c for r in gt["changes"])
                              for c in ("unchanged", "moved", "removed", "added", "swapped")},
               "predicted": doc.get("summary"),
               "conventions": __doc__.split("\n\n", 1)[1].strip()}
    metrics["eval_time_s"] = round(time.perf_counter() - t0, 3)
    tmp = out_root / "metrics.json.tmp"
    tmp.write_text(json.dumps(metrics, indent=1))
    tmp.replace(out_root / "metrics.json")
    if progress:
        progress(1.0, "done")
    return metrics
