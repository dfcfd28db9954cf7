"""A corrected result directory: a result with a scan's edits applied, in the layout of any
result directory (codebook.json, object_gaussians.npz, masks/, detections.json), so the
register, the checks, the exports and the evaluation read it unchanged.

codebook.json keeps the run's ``params`` and ``choices`` and carries ``corrections`` (the
summary of :class:`~splatscan.corrections.state.Corrected`: ``n_edits``, ``assets_corrected``,
``conflicts``, ...); each object an edit touched has ``edited``, ``edits`` and ``attributes``.
Deleted assets are left out (their masks too), merged ones are one object whose masks are
united per view, a split asset's masks are cut between its pieces and an added asset gets masks
where it is seen (:mod:`splatscan.corrections.pixels`)."""

from __future__ import annotations

import json
import shutil
import time
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np

from splatscan.corrections.apply import apply_edits
from splatscan.corrections.edits import Edit, write_edits
from splatscan.corrections.geometry import Splat
from splatscan.corrections.pixels import added_masks, split_masks
from splatscan.corrections.state import Corrected, CorrectedAsset, load_base
from splatscan.errors import InputError, read_format_json
from splatscan.inventory import CODEBOOK_FORMAT, score_aggregate
from splatscan.scene.masks import MaskRecord, ViewMasks, encode_rle
from splatscan.scene.scandir import ScanDir


def object_doc(a: CorrectedAsset, original: dict[str, Any] | None) -> dict[str, Any]:
    doc = dict(original or {})
    doc.update(
        id=a.object_id,
        label=a.label,
        label_scores={k: round(v, 6) for k, v in a.label_scores.items()},
        confidence=round(a.confidence, 6),
        score_aggregate=score_aggregate(a.n_masks, a.confidence),
        n_masks=a.n_masks,
        n_gaussians=a.n_gaussians,
        center=[round(v, 5) for v in a.center],
        bbox_min=[round(v, 5) for v in a.bbox_min],
        bbox_max=[round(v, 5) for v in a.bbox_max],
    )
    if a.edited:
        doc.update(edited=True, edits=list(a.edits), attributes=dict(a.attributes))
        for key in ("merged_from", "split_from", "added"):
            if getattr(a, key):
                doc[key] = list(a.merged_from) if key == "merged_from" else getattr(a, key)
    return doc


def mask_owner(c: Corrected) -> dict[tuple[str, tuple[float, ...]], list[int]]:
    """(view, mask box) → the visible assets whose mask sightings are that mask."""
    out: dict[tuple[str, tuple[float, ...]], list[int]] = {}
    for a in c.visible():
        for s in a.sightings:
            if s.source == "mask":
                out.setdefault((s.view, tuple(s.bbox)), []).append(a.object_id)
    return out


def united(masks: list[MaskRecord], oid: int, label: str) -> MaskRecord:
    """One mask per object and view: the union, the best score."""
    best = max(masks, key=lambda m: m.score or 0.0)
    if len(masks) == 1:
        return MaskRecord(oid, label, best.rle, best.score, dict(best.extra))
    union = np.zeros_like(masks[0].decode())
    for m in masks:
        union |= m.decode()
    return MaskRecord(oid, label, encode_rle(union), best.score, dict(best.extra))


def corrected_masks(result_dir: Path, c: Corrected) -> dict[str, ViewMasks]:
    """OUT/masks with the corrected ids and labels (deleted assets' masks left out)."""
    owner = mask_owner(c)
    labels = {a.object_id: a.label for a in c.visible()}
    out: dict[str, ViewMasks] = {}
    folder = result_dir / "masks"
    for path in sorted(folder.rglob("*.json")) if folder.is_dir() else []:
        vm = ViewMasks.read(path, unique_ids=False)
        by_id: dict[int, list[MaskRecord]] = {}
        for m in vm.masks:
            final = c.redirects.get(m.id, m.id)
            holders = owner.get((vm.view, tuple(m.bbox)), [])
            oid = final if final in holders else (holders[0] if holders else None)
            if oid is not None:
                by_id.setdefault(oid, []).append(m)
        out[vm.view] = ViewMasks(
            vm.view, vm.width, vm.height, [united(ms, oid, labels[oid]) for oid, ms in sorted(by_id.items())]
        )
    return out


def detections(result_dir: Path, c: Corrected) -> dict[str, list[dict[str, Any]]]:
    """detections.json: every visible asset's rendered boxes (an asset with two in a view, after a
    merge, gets their union), labelled with its corrected label."""
    path = result_dir / "detections.json"
    views = list(json.loads(path.read_text())) if path.is_file() else []
    out: dict[str, list[dict[str, Any]]] = {v: [] for v in views}
    for a in c.visible():
        boxes: dict[str, list[tuple[float, float, float, float]]] = {}
        for s in a.sightings:
            if s.source == "render":
                boxes.setdefault(s.view, []).append(s.bbox)
        for view, bs in boxes.items():
            x0, y0 = min(b[0] for b in bs), min(b[1] for b in bs)
            x1, y1 = max(b[0] + b[2] for b in bs), max(b[1] + b[3] for b in bs)
            out.setdefault(view, []).append(
                {
                    "label": a.label,
                    "bbox": [x0, y0, x1 - x0, y1 - y0],
                    "score": round(a.confidence, 6),
                    "object": a.object_id,
                }
            )
    return out


def drawn_masks(edits: Sequence[Edit], c: Corrected) -> dict[int, tuple[str, dict[str, Any]]]:
    """Added asset (this job's id) → (view, RLE) of the mask the inspector outlined it with."""
    out: dict[int, tuple[str, dict[str, Any]]] = {}
    for e in edits:
        if e.kind == "add" and "mask" in e.payload and e.after and e.id in c.applied:
            new_id = c.anchors.get(e.id, {}).get(e.after[0].id, e.after[0].id)
            out[new_id] = (str(e.payload["view"]), dict(e.payload["mask"]))
    return out


def materialise(
    scan: ScanDir | str | Path | None,
    result_dir: str | Path,
    edits: Sequence[Edit],
    out: str | Path,
    *,
    job: str | None = None,
) -> dict[str, Any]:
    """Write the corrected result directory ``out`` (replaced when it is a corrected result
    already; refused when it is another non-empty folder) and return its ``corrections`` summary."""
    t0 = time.perf_counter()
    result_dir, out = Path(result_dir), Path(out)
    if out.resolve() == result_dir.resolve():
        raise InputError(f"--out: {out} is the result itself; write the corrected result elsewhere")
    if out.exists() and any(out.iterdir()) and not (out / "edits.json").is_file():
        raise InputError(f"--out: {out} is a non-empty folder that is not a corrected result; give a new folder")
    sd = ScanDir(scan) if isinstance(scan, (str, Path)) else scan
    splat = Splat.of(sd) if sd is not None and sd.path_gaussians.is_file() else None
    base = load_base(result_dir, job=job, means=None if splat is None else splat.means)
    c = apply_edits(base, edits)
    masks = corrected_masks(result_dir, c)
    assets = list(c.visible())
    if sd is not None and splat is not None:
        split_masks(sd, splat, c, masks)
        outlined = drawn_masks(edits, c)
        for k, a in enumerate(assets):
            if a.added:
                scores = added_masks(sd, splat, c, masks, a, outlined.get(a.object_id))
                if scores:
                    assets[k] = a.touched(a.edits[0], n_masks=len(scores), confidence=float(np.mean(scores)))
    _write(out, result_dir, c, assets, masks, edits)
    summary = c.summary()
    summary["seconds"] = round(time.perf_counter() - t0, 3)
    return summary


def _write(
    out: Path,
    result_dir: Path,
    c: Corrected,
    assets: list[CorrectedAsset],
    masks: dict[str, ViewMasks],
    edits: Sequence[Edit],
) -> None:
    doc = read_format_json(result_dir / "codebook.json", CODEBOOK_FORMAT)
    originals = {o.get("id"): o for o in doc["objects"] if isinstance(o, dict)}
    if out.exists():
        shutil.rmtree(out)
    (out / "masks").mkdir(parents=True)
    doc["objects"] = [object_doc(a, originals.get(a.object_id)) for a in sorted(assets, key=lambda a: a.object_id)]
    doc["corrections"] = {**c.summary(), "result": result_dir.name}
    (out / "codebook.json").write_text(json.dumps(doc, indent=1))
    arrays: dict[str, Any] = {str(a.object_id): np.asarray(c.rows(a.object_id), np.int64) for a in assets}
    np.savez_compressed(out / "object_gaussians.npz", **arrays)
    for view, vm in masks.items():
        vm.write(out / "masks" / f"{view}.json")
    (out / "detections.json").write_text(json.dumps(detections(result_dir, c)))
    write_edits(out / "edits.json", edits)
