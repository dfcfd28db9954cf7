"""Writing the result directory (docs/formats.md "A result directory")."""

from __future__ import annotations

import json
from collections.abc import Sequence
from pathlib import Path
from typing import Any, cast

import numpy as np

from splatscan.codebook.boxes import (
    BoxParams,
    Footprints,
    boxes_from_depth,
    boxes_from_index,
    object_members,
    opaque_scale,
)
from splatscan.codebook.objects import CodebookObject, MaskEntry
from splatscan.codebook.params import CodebookParams
from splatscan.scene import MaskRecord, ScanDir, ViewMasks

CODEBOOK_FORMAT = "splatscan-codebook/1"


def _write_json(path: Path, doc: object) -> None:
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = path.with_name(path.name + ".tmp")
    tmp.write_text(json.dumps(doc, indent=1))
    tmp.replace(path)


def compute_detections(scan: ScanDir, views: Sequence[str], objects: Sequence[CodebookObject],
                       means: np.ndarray, params: CodebookParams, keep: np.ndarray | None = None,
                       depth_settings: dict[str, Any] | None = None,
                       members: np.ndarray | None = None) -> dict[str, list[dict[str, Any]]]:
    """Each object rendered into each view: {view: [{label, bbox, score, object}]}, object ids
    being positions + 1 (the ids written to codebook.json). ``keep`` ([N] bool): the cleaned
    splat the codebook saw; box_source "index" renders only those Gaussians, as the depth was.
    ``depth_settings``: the depth tile cache's, read where a view has no depth/<view>.npy;
    ``members``: ``object_members`` of the objects, when the caller has it."""
    from splatscan.render.depth_tiles import read_depth_for

    bp = BoxParams(params.box_visibility_tol, params.box_min_pixels)
    sets = [o.gaussians for o in objects]
    members = object_members(sets) if members is None else members
    out: dict[str, list[dict[str, Any]]] = {}
    index_maps = None
    footprints = None
    if getattr(params, "box_extent", "centre") == "footprint" and getattr(params, "box_source", "depth") == "depth":
        footprints = member_footprints(scan, members, getattr(params, "box_reach_alpha", 0.5))
    if getattr(params, "box_source", "depth") == "index":
        from splatscan.render import rasterize_batch

        scene = scan.gaussians()
        rows = np.arange(len(scene)) if keep is None else np.flatnonzero(keep)
        if keep is not None:
            scene = scene.subset(rows)
        index_maps = rasterize_batch(scene, [scan.cameras[v] for v in views], outputs=("median_index",))
    for view in views:
        if index_maps is not None:
            local = next(index_maps)["median_index"]  # rows of the rendered subset, -1 for none
            index = np.where(local >= 0, rows[np.maximum(local, 0)], -1)
            boxes = boxes_from_index(index, sets, means.shape[0], bp)
        else:
            depth = read_depth_for(scan, view, depth_settings)
            if depth is None:
                out[view] = []
                continue
            boxes = boxes_from_depth(scan.cameras[view], depth, sets, means, bp, members, footprints)
        out[view] = [{"label": objects[k].label, "bbox": [round(v, 2) for v in box],
                      "score": round(float(objects[k].confidence), 6), "object": k + 1}
                     for k, box in sorted(boxes.items())]
    return out


def member_footprints(scan: ScanDir, members: np.ndarray, alpha: float = 0.5) -> Footprints:
    """The ``members``' covariances and reach (``opaque_scale`` at ``alpha``), read from
    gaussians.ply through a memory map."""
    from splatscan.codebook.visible import SplatRows
    from splatscan.render.prepare import covariances_3d

    names = [*(f"rot_{i}" for i in range(4)), *(f"scale_{i}" for i in range(3)), "opacity"]
    cols = SplatRows(scan.path_gaussians).columns(names, members)
    cov, opacity = covariances_3d(np.ascontiguousarray(cols[:, :4]), np.ascontiguousarray(cols[:, 4:7]),
                                  np.ascontiguousarray(cols[:, 7]))
    return Footprints(members, cov, opaque_scale(opacity, alpha))


def relabelled_masks(entries: Sequence[MaskEntry], objects: Sequence[CodebookObject],
                     sizes: dict[str, tuple[int, int]]) -> dict[str, ViewMasks]:
    """Every kept input mask with ``id`` = its codebook object id. When several masks of one
    view belong to the same object they become one mask (their union, the best score and that
    mask's label), because ids must stay unique within a view."""
    from pycocotools import mask as mask_utils

    owner: dict[int, int] = {}
    for k, o in enumerate(objects):
        for mi in o.masks:
            owner[mi] = k + 1
    by_view: dict[str, dict[int, list[int]]] = {}
    for mi, e in enumerate(entries):
        if mi in owner:
            by_view.setdefault(e.view, {}).setdefault(owner[mi], []).append(mi)
    out: dict[str, ViewMasks] = {}
    for view, groups in by_view.items():
        w, h = sizes[view]
        recs = []
        for oid, mis in sorted(groups.items()):
            best = max(mis, key=lambda i: entries[i].score)
            if len(mis) == 1:
                rle = _rle(entries[best])
            else:
                rles = [{"size": _rle(entries[i])["size"], "counts": _rle(entries[i])["counts"].encode()} for i in mis]
                merged = mask_utils.merge(rles, intersect=False)
                rle = {"size": [int(v) for v in merged["size"]], "counts": merged["counts"].decode()}
            recs.append(MaskRecord(oid, entries[best].label, rle, float(entries[best].score)))
        out[view] = ViewMasks(view, w, h, recs)
    return out


def _rle(entry: MaskEntry) -> dict[str, Any]:
    """The mask's RLE: the masks the codebook keeps were read from masks files, each with its RLE."""
    return cast(dict[str, Any], entry.rle)


def object_doc(k: int, o: CodebookObject, means: np.ndarray, n_masks: int, mean_score: float) -> dict[str, Any]:
    """``confidence``: the mean detector score of the object's masks, in [0, 1]; ``score_aggregate``:
    the paper's c_O = ln(n_masks) x that mean (``object_filter.object_confidence``)."""
    pts = means[o.gaussians].astype(np.float64)
    return {"id": k + 1, "label": o.label,
            "label_scores": {lab: round(v, 6) for lab, v in o.label_scores.items()},
            "confidence": round(min(max(float(mean_score), 0.0), 1.0), 6),
            "score_aggregate": round(float(o.confidence), 6), "n_masks": n_masks, "n_gaussians": int(o.gaussians.size),
            "center": [round(float(v), 5) for v in pts.mean(axis=0)],
            "bbox_min": [round(float(v), 5) for v in pts.min(axis=0)],
            "bbox_max": [round(float(v), 5) for v in pts.max(axis=0)]}


def _mean_score(o: CodebookObject, entries: Sequence[MaskEntry]) -> float:
    """The mean score of the object's masks (0 for an object of none)."""
    return float(np.mean([entries[i].score for i in o.masks])) if o.masks else 0.0


def write_result(out_root: Path, scan: ScanDir, params: CodebookParams, entries: Sequence[MaskEntry],
                 objects: Sequence[CodebookObject], means: np.ndarray, detections: dict[str, list[dict[str, Any]]],
                 timings: dict[str, float], choices: dict[str, Any] | None = None) -> None:
    """``choices``: what the parameters resolved to on this scan (e.g. the cleaning's report),
    written to codebook.json under "choices"."""
    out_root = Path(out_root)
    out_root.mkdir(parents=True, exist_ok=True)
    doc = {"format": CODEBOOK_FORMAT, "method": params.method_name, "params": params.to_dict(),
           "choices": choices or {},
           "objects": [object_doc(k, o, means, len(o.masks), _mean_score(o, entries)) for k, o in enumerate(objects)],
           "timings_s": {k: round(v, 4) for k, v in timings.items()}}
    _write_json(out_root / "codebook.json", doc)
    tmp = out_root / "object_gaussians.tmp.npz"
    # Any: savez checks a **dict of arrays against its allow_pickle flag too
    arrays: dict[str, Any] = {str(k + 1): np.asarray(o.gaussians, np.int64) for k, o in enumerate(objects)}
    np.savez_compressed(tmp, **arrays)
    tmp.replace(out_root / "object_gaussians.npz")
    sizes = {v: (c.width, c.height) for v, c in scan.cameras.items()}
    mask_dir = out_root / "masks"
    if mask_dir.is_dir():  # a re-run must not leave masks of an earlier run behind
        for old in mask_dir.rglob("*.json"):
            old.unlink()
    mask_dir.mkdir(exist_ok=True)  # present even when no object survived, so the result stays readable
    for view, vm in relabelled_masks(entries, objects, sizes).items():
        vm.write(mask_dir / f"{view}.json")
    _write_json(out_root / "detections.json", detections)


def update_timings(out_root: Path, timings: dict[str, float]) -> None:
    path = Path(out_root) / "codebook.json"
    doc = json.loads(path.read_text())
    doc["timings_s"] = {k: round(v, 4) for k, v in timings.items()}
    _write_json(path, doc)
