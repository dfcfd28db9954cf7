"""Which codebook step joins different objects, and which leaves one object in pieces.

    python bench/merge_trace.py --scan /tmp/qas/office-medium-s0 --out /tmp/qas/trace-office-medium
    python bench/merge_trace.py --scan SCAN --out OUT --set spatial_linkage=single --results trace.json

Runs the default codebook (with --set overrides) on a synthetic scan and, after each step from 2B
on, reads every object's masks against the scan's mask ground truth (gt/association: each input
mask's true object): an object is **mixed** when a second true object holds at least
``MIX_SHARE`` of its true-labelled masks (and at least two), and a true object is **split** when
a second codebook object holds at least ``MIX_SHARE`` of its masks (at least two). Per step: how
many mixed objects and split true objects there are, and the pairs that first appear at that
step (their labels and how far apart the true objects stand), so each merge and fragment is
traced to the step that made it. Writes the JSON (default bench/results/merge_trace.json, one
entry per scan and variant) and prints a table.
"""

from __future__ import annotations

import argparse
import json
import sys
from collections import Counter, defaultdict
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "shared"))

from _results import write_json  # noqa: E402

import splatscan.codebook.steps as steps  # noqa: E402
from splatscan.codebook.build import CodebookParams, run_codebook  # noqa: E402
from splatscan.scene import ScanDir  # noqa: E402

RESULTS = Path(__file__).resolve().parent / "results" / "merge_trace.json"
MIX_SHARE = 0.25
TRACED = ("merge", "filter1", "spatial", "filter2", "absorb", "voting", "rims", "object_filter", "outliers")


def true_ids(scan: ScanDir) -> dict[tuple[str, int], int]:
    """(view, input mask id) -> true object id, for every input mask the truth explains."""
    out: dict[tuple[str, int], int] = {}
    for view in scan.cameras:
        gt_path = scan.root / "gt" / "association" / f"{view}.json"
        in_path = scan.root / "masks" / f"{view}.json"
        if not gt_path.is_file() or not in_path.is_file():
            continue
        by_rle = {m["rle"]["counts"]: int(m["id"]) for m in json.loads(gt_path.read_text())["masks"]}
        for m in json.loads(in_path.read_text())["masks"]:
            oid = by_rle.get(m["rle"]["counts"])
            if oid is not None:
                out[(view, int(m["id"]))] = oid
    return out


def mixed_by_gaussians(objs, gaussian_truth: np.ndarray) -> set:
    """Pairs of true objects one codebook object holds: a second true object owns at least
    ``MIX_SHARE`` of the object's Gaussians that lie on any true object (its masks may all be of
    one object while their spill brought in a neighbour's surface)."""
    mixed = set()
    for o in objs:
        ids = gaussian_truth[o.gaussians]
        ids = ids[ids > 0]
        if ids.size < 10:
            continue
        tid, n = np.unique(ids, return_counts=True)
        order = np.argsort(-n)
        for k in order[1:]:
            if n[k] >= MIX_SHARE * ids.size:
                mixed.add(tuple(sorted((int(tid[order[0]]), int(tid[k])))))
    return mixed


def read_step(objs, entries, truth: dict) -> tuple[set, set]:
    """(mixed pairs, split true objects) of one step's objects, by their masks."""
    mixed, per_true = set(), defaultdict(Counter)
    for k, o in enumerate(objs):
        c = Counter(truth[(entries[i].view, entries[i].mask_id)] for i in o.masks
                    if (entries[i].view, entries[i].mask_id) in truth)
        total = sum(c.values())
        top = c.most_common()
        for tid, n in top:
            per_true[tid][k] += n
        for tid, n in top[1:]:
            if n >= 2 and n >= MIX_SHARE * total:
                mixed.add(tuple(sorted((top[0][0], tid))))
    split = set()
    for tid, c in per_true.items():
        total = sum(c.values())
        parts = [k for k, n in c.items() if n >= 2 and n >= MIX_SHARE * total]
        if len(parts) > 1:
            split.add(tid)
    return mixed, split


def trace(scan_root: Path, out: Path, params: CodebookParams) -> dict:
    scan = ScanDir(scan_root)
    truth = true_ids(scan)
    gaussian_truth = np.load(scan.root / "gt" / "gaussian_objects.npy")
    objects = {o["id"]: o for o in json.loads((scan.root / "gt" / "objects.json").read_text())}
    seen: dict[str, tuple] = {}
    state = {"entries": None, "objects": 0}
    original = steps._timed

    def hooked(timings, name, fn, *a, **kw):
        result = original(timings, name, fn, *a, **kw)
        if name == "separation" and state["entries"] is None:
            state["entries"] = a[0]
        # a call on part of the objects (2E again on the folded ones) is read with the next full step
        given = a[0] if a and isinstance(a[0], list) else []
        full = name in TRACED and isinstance(result, list) and (not state["objects"] or len(given) >= state["objects"])
        if full and state["entries"] is not None:
            state["objects"] = len(result)
            mixed, split = read_step(result, state["entries"], truth)  # an object's masks index entries
            seen[f"{len(seen):02d} {name}"] = (mixed, split, mixed_by_gaussians(result, gaussian_truth))
        return result

    steps._timed = hooked
    try:
        run_codebook(scan_root, out, params, detection_views=scan.detection_views())
    finally:
        steps._timed = original
    rows, before_m, before_s, before_g = [], set(), set(), set()
    for key, (mixed, split, by_g) in seen.items():
        new_m, new_s, new_g = sorted(mixed - before_m), sorted(split - before_s), sorted(by_g - before_g)
        rows.append({"step": key.split(" ", 1)[1], "mixed_pairs": len(mixed), "split_objects": len(split),
                     "mixed_pairs_by_gaussians": len(by_g),
                     "new_mixed": [_pair(objects, p) for p in new_m], "new_split": [_one(objects, t) for t in new_s],
                     "new_mixed_by_gaussians": [_pair(objects, p) for p in new_g],
                     "mended_mixed": len(before_m - mixed), "mended_split": len(before_s - split)})
        before_m, before_s, before_g = mixed, split, by_g
    return {"scan": scan.root.name, "views": len(scan.cameras), "steps": rows}


def _centre(o: dict) -> np.ndarray:
    return np.asarray(o["obox"]["center"], np.float64)


def _pair(objects: dict, pair: tuple) -> dict:
    a, b = objects.get(pair[0]), objects.get(pair[1])
    if a is None or b is None:
        return {"ids": list(pair)}
    return {"ids": list(pair), "labels": [a["label"], b["label"]], "same_label": a["label"] == b["label"],
            "apart_m": round(float(np.linalg.norm(_centre(a) - _centre(b))), 2)}


def _one(objects: dict, tid: int) -> dict:
    o = objects.get(tid)
    return {"id": tid, "label": o["label"] if o else None}


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--scan", type=Path, required=True)
    ap.add_argument("--out", type=Path, required=True, help="the result directory the codebook writes")
    ap.add_argument("--set", action="append", default=[], metavar="KEY=VALUE")
    ap.add_argument("--results", type=Path, default=RESULTS)
    args = ap.parse_args()
    overrides = dict(kv.split("=", 1) for kv in args.set)
    params = CodebookParams.from_overrides(CodebookParams.from_preset("default"), **overrides)
    doc = json.loads(args.results.read_text()) if args.results.is_file() else {"benchmark": "merge_trace"}
    row = {**trace(args.scan, args.out, params), "variant": ",".join(args.set) or "default"}
    runs = [r for r in doc.get("runs", []) if (r["scan"], r["variant"]) != (row["scan"], row["variant"])]
    doc["runs"] = [*runs, row]
    write_json(args.results, doc)
    print(f"{row['scan']} ({row['views']} views), {row['variant']}")
    print(f"{'step':<15}{'mixed':>7}{'split':>7}{'+mixed':>8}{'(same label)':>14}{'+split':>8}{'mended':>8}"
          f"{'mixed (Gaussians)':>19}{'+':>5}{'(same label)':>14}")
    for r in row["steps"]:
        same = sum(1 for p in r["new_mixed"] if p.get("same_label"))
        same_g = sum(1 for p in r["new_mixed_by_gaussians"] if p.get("same_label"))
        print(f"{r['step']:<15}{r['mixed_pairs']:>7}{r['split_objects']:>7}{len(r['new_mixed']):>8}{same:>14}"
              f"{len(r['new_split']):>8}{r['mended_mixed'] + r['mended_split']:>8}"
              f"{r['mixed_pairs_by_gaussians']:>19}{len(r['new_mixed_by_gaussians']):>5}{same_g:>14}")


if __name__ == "__main__":
    main()
