"""The paper's Tables 4-7 from per-seed evaluation results, as markdown and JSON, with
mean ± spread over seeds (spread = sample standard deviation; 0 for one seed).

``runs`` is one dict per seed: method name -> {"metrics": <run_evaluation dict>,
"runtime_s": float}; the per-view baseline's metrics hold detection only.
"""

from __future__ import annotations

import math

import numpy as np

ABLATION_STEPS = ("depth", "semantic", "filter1", "spatial", "filter2", "object_filter", "outliers")
ABLATION_NAMES = {
    "depth": "w/o depth processing", "semantic": "w/o semantic constraint", "filter1": "w/o 1st filtering",
    "spatial": "w/o spatial merging", "filter2": "w/o 2nd filtering", "object_filter": "w/o object filtering",
    "outliers": "w/o outlier removal",
}
METHOD_NAMES = {"ours": "Ours", "gaga": "GAGA", "per-view": "Per-view detector"}


def ablation_key(step: str) -> str:
    return f"ours-without-{step}"


def stat(values: list[float | None]) -> dict:
    """{"mean", "spread", "n", "values"} over the non-None values (None when none)."""
    vals = [float(v) for v in values if v is not None and not (isinstance(v, float) and math.isnan(v))]
    if not vals:
        return {"mean": None, "spread": None, "n": 0, "values": []}
    spread = float(np.std(vals, ddof=1)) if len(vals) > 1 else 0.0
    return {"mean": float(np.mean(vals)), "spread": spread, "n": len(vals), "values": vals}


def fmt(s: dict, *, scale: float = 100.0, digits: int = 2) -> str:
    if s["mean"] is None:
        return "—"
    m = f"{s['mean'] * scale:.{digits}f}"
    return m if s["n"] < 2 else f"{m} ± {s['spread'] * scale:.{digits}f}"


def fmt_runtime(s: dict) -> str:
    if s["mean"] is None:
        return "—"
    return f"{s['mean']:.1f} s" if s["n"] < 2 else f"{s['mean']:.1f} ± {s['spread']:.1f} s"


def markdown(headers: list[str], rows: list[list[str]]) -> str:
    out = ["| " + " | ".join(headers) + " |", "|" + "|".join("---" for _ in headers) + "|"]
    out += ["| " + " | ".join(r) + " |" for r in rows]
    return "\n".join(out)


def _get(run: dict | None, *path):
    cur = run
    for p in path:
        if not isinstance(cur, dict) or p not in cur:
            return None
        cur = cur[p]
    return cur


def _collect(runs: list[dict], method: str, *path) -> dict:
    return stat([_get(r.get(method), *path) for r in runs])


ASSOC_COLS = [("mIoU", "miou"), ("Precision", "precision"), ("Recall", "recall"), ("F1", "f1")]


def table_association(runs: list[dict], methods=("ours", "gaga"), variant: str = "pooled") -> dict:
    """Table 4: mask association with runtime."""
    data, rows = {}, []
    for m in methods:
        if not any(m in r for r in runs):
            continue
        d = {k: _collect(runs, m, "metrics", "association", variant, k) for _, k in ASSOC_COLS}
        d["runtime_s"] = _collect(runs, m, "runtime_s")
        d["views_per_s_2a_2f"] = _collect(runs, m, "summary", "views_per_s_2a_2f")
        d["peak_rss_mib"] = _collect(runs, m, "peak_rss_mib")
        data[m] = d
        rows.append([METHOD_NAMES.get(m, m)] + [fmt(d[k]) for _, k in ASSOC_COLS]
                    + [fmt_runtime(d["runtime_s"]), fmt(d["views_per_s_2a_2f"], scale=1, digits=1),
                       fmt(d["peak_rss_mib"], scale=1, digits=0)])
    headers = ["Method"] + [c for c, _ in ASSOC_COLS] + ["Runtime ↓ (depth given)", "association views/s",
                                                         "peak RSS MiB"]
    return {"json": data, "markdown": markdown(headers, rows)}


def table_unique_ids(runs: list[dict], methods=("ours", "gaga")) -> dict:
    """Table 5: number of unique ids in the association test views."""
    def gt_count(r: dict):
        vals = [_get(x, "metrics", "association", "unique_ids", "ground_truth") for x in r.values()]
        return next((v for v in vals if v is not None), None)

    data = {"ground_truth": stat([gt_count(r) for r in runs])}
    rows = [["Ground Truth", fmt(data["ground_truth"], scale=1, digits=1)]]
    for m in methods:
        if any(m in r for r in runs):
            data[m] = _collect(runs, m, "metrics", "association", "unique_ids", "predicted")
            rows.append([METHOD_NAMES.get(m, m), fmt(data[m], scale=1, digits=1)])
    return {"json": data, "markdown": markdown(["", "unique ids"], rows)}


ERROR_COLS = [("GT merged", "gt", "merged"), ("GT split", "gt", "split"), ("GT missed", "gt", "missed"),
              ("GT other", "gt", "other"), ("pred merges", "predicted", "merge"),
              ("pred fragments", "predicted", "fragment"), ("pred wrong label", "predicted", "wrong_label"),
              ("pred off-GT", "predicted", "off_gt"), ("pred mixed", "predicted", "mixed"),
              ("ids holding 2+ objects", "merging_ids"), ("objects in them", "gt_in_merging_ids")]


def table_association_errors(runs: list[dict], methods=("ours", "gaga")) -> dict:
    """Why ids are unmatched (evaluate/association_errors.py), counts per method."""
    data, rows = {}, []
    for m in methods:
        if not any(m in r for r in runs):
            continue
        d = {"_".join(path): _collect(runs, m, "metrics", "association", "errors", *path) for _, *path in ERROR_COLS}
        data[m] = d
        rows.append([METHOD_NAMES.get(m, m)] + [fmt(d["_".join(path)], scale=1, digits=1) for _, *path in ERROR_COLS])
    return {"json": data, "markdown": markdown(["Method"] + [c for c, *_ in ERROR_COLS], rows)}


def table_detection(runs: list[dict], methods=("ours", "per-view", "gaga")) -> dict:
    """Table 6: mAP@0.5 and mLAMR (and COCO AP@[.5:.95] as a second figure)."""
    data, rows = {}, []
    for m in methods:
        if not any(m in r for r in runs):
            continue
        d = {"map50": _collect(runs, m, "metrics", "detection", "map50"),
             "mlamr": _collect(runs, m, "metrics", "detection", "mlamr"),
             "coco_ap": _collect(runs, m, "metrics", "detection", "coco", "ap")}
        data[m] = d
        rows.append([METHOD_NAMES.get(m, m), fmt(d["map50"]), fmt(d["mlamr"]), fmt(d["coco_ap"])])
    return {"json": data, "markdown": markdown(["Method", "mAP@0.5 ↑", "mLAMR ↓", "COCO AP@[.5:.95] ↑"], rows)}


def table_ablation(runs: list[dict], steps=ABLATION_STEPS) -> dict:
    """Table 7: every pipeline step removed in turn."""
    data, rows = {}, []
    for key, name in [("ours", "Full")] + [(ablation_key(s), ABLATION_NAMES[s]) for s in steps]:
        if not any(key in r for r in runs):
            continue
        d = {k: _collect(runs, key, "metrics", "association", "pooled", k) for _, k in ASSOC_COLS}
        d["map50"] = _collect(runs, key, "metrics", "detection", "map50")
        d["mlamr"] = _collect(runs, key, "metrics", "detection", "mlamr")
        data[key] = d
        rows.append([name] + [fmt(d[k]) for _, k in ASSOC_COLS] + [fmt(d["map50"]), fmt(d["mlamr"])])
    return {"json": data, "markdown": markdown(["Pipeline", "mIoU", "Prec.", "Rec.", "F1", "mAP", "mLAMR ↓"], rows)}


def paper_tables(runs: list[dict], variants: tuple[str, ...] = ()) -> dict:
    """All four tables plus GAGA's per-view-mean association variant; ``variants`` (extra runs
    of ours with other parameters) appear after ours."""
    assoc = ("ours", *variants, "gaga")
    return {
        "table4_association": table_association(runs, assoc),
        "table4_association_gaga_iou": table_association(runs, assoc, variant="gaga_per_view_mean"),
        "table4_association_ignoring_off_gt": table_association(runs, assoc, variant="pooled_ignoring_off_gt_ids"),
        "table5_unique_ids": table_unique_ids(runs, assoc),
        "association_errors": table_association_errors(runs, assoc),
        "table6_detection": table_detection(runs, ("ours", *variants, "per-view", "gaga")),
        "table7_ablation": table_ablation(runs),
    }
