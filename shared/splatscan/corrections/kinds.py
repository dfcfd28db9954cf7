"""What each kind of edit does to the working inventory (:mod:`splatscan.corrections.apply`).

Every function applies one recorded edit, or records a conflict saying why it cannot."""

from __future__ import annotations

from typing import Any

import numpy as np

from splatscan.corrections.apply import (
    Applier,
    Working,
    holder,
    joined_rows,
    resolve,
    same_job,
    set_asset,
    target,
)
from splatscan.corrections.edits import AssetState, Edit, Vec3
from splatscan.corrections.state import CorrectedAsset, Rows
from splatscan.inventory import Sighting


def relabel(w: Working, e: Edit) -> None:
    a = target(w, e)
    if a is None:
        return
    label = str(e.payload["label"])
    if a.label == label:
        w.conflict(e, "already", f"asset {a.object_id} is already '{label}'")
        return
    set_asset(w, a.touched(e.id, label=label))


def delete_or_restore(w: Working, e: Edit) -> None:
    a = target(w, e)
    if a is None:
        return
    deleted = e.kind == "delete"
    if a.deleted == deleted:
        w.conflict(e, "already", f"asset {a.object_id} is already {'deleted' if deleted else 'in the inventory'}")
        return
    set_asset(w, a.touched(e.id, deleted=deleted))


def boxed(a: CorrectedAsset, box: dict[str, Any]) -> tuple[Vec3, Vec3, Vec3]:
    """The box a ``box`` payload gives: ``center`` alone moves the box; bounds alone keep the centre
    when it stays inside them (else the middle of the bounds)."""
    lo, hi, c = np.asarray(a.bbox_min), np.asarray(a.bbox_max), np.asarray(a.center)
    if "bbox_min" in box:
        lo, hi = np.asarray(box["bbox_min"], np.float64), np.asarray(box["bbox_max"], np.float64)
        if "center" not in box and not ((c >= lo) & (c <= hi)).all():
            c = 0.5 * (lo + hi)
    if "center" in box:
        new_c = np.asarray(box["center"], np.float64)
        if "bbox_min" not in box:
            lo, hi = lo + (new_c - c), hi + (new_c - c)
        c = new_c
    return _v(lo), _v(hi), _v(c)


def _v(x: Any) -> Vec3:
    return (float(x[0]), float(x[1]), float(x[2]))


def set_box(w: Working, e: Edit) -> None:
    a = target(w, e)
    if a is None:
        return
    lo, hi, c = boxed(a, dict(e.payload["box"]))
    if np.allclose((lo, hi, c), (a.bbox_min, a.bbox_max, a.center), atol=1e-9):
        w.conflict(e, "already", f"asset {a.object_id} already has that box")
        return
    set_asset(w, a.touched(e.id, bbox_min=lo, bbox_max=hi, center=c))


def set_attributes(w: Working, e: Edit) -> None:
    a = target(w, e)
    if a is None:
        return
    attrs = dict(a.attributes)
    for k, v in dict(e.payload["attributes"]).items():
        if v is None:
            attrs.pop(k, None)
        else:
            attrs[k] = v
    if attrs == a.attributes:
        w.conflict(e, "already", f"asset {a.object_id} already has those attributes")
        return
    set_asset(w, a.touched(e.id, attributes=attrs))


def merged(w: Working, parts: list[CorrectedAsset], e: Edit) -> tuple[CorrectedAsset, Rows]:
    """The asset the parts make: the smallest id, its label and attributes (the others' keys
    added), Gaussians, masks and sightings joined, the box refitted (else the boxes' union)."""
    keep = min(parts, key=lambda a: a.object_id)
    rows = joined_rows([w.rows(a.object_id) for a in parts])
    fit = w.fit(rows)
    if fit is None:
        n = np.array([max(a.n_gaussians, 1) for a in parts], np.float64)
        lo = np.min([a.bbox_min for a in parts], axis=0)
        hi = np.max([a.bbox_max for a in parts], axis=0)
        c = (np.asarray([a.center for a in parts]) * n[:, None]).sum(axis=0) / n.sum()
        fit = (_v(lo), _v(hi), _v(c))
    scores: dict[str, float] = {}
    attrs: dict[str, Any] = {}
    for a in sorted(parts, key=lambda a: -a.object_id):
        attrs.update(a.attributes)
        for k, v in a.label_scores.items():
            scores[k] = scores.get(k, 0.0) + v
    n_masks = sum(a.n_masks for a in parts)
    conf = sum(a.confidence * a.n_masks for a in parts) / n_masks if n_masks else keep.confidence
    sightings = tuple(s for a in parts for s in a.sightings)
    merged_from = tuple(sorted({*keep.merged_from, *(a.object_id for a in parts if a is not keep)}))
    out = keep.touched(
        e.id,
        confidence=conf,
        label_scores=scores,
        n_masks=n_masks,
        n_gaussians=int(len(rows)),
        bbox_min=fit[0],
        bbox_max=fit[1],
        center=fit[2],
        sightings=sightings,
        attributes=attrs,
        merged_from=merged_from,
    )
    return out, rows


def merge(w: Working, e: Edit) -> None:
    ids = resolve(w, e, e.before, containment=not same_job(w.base, e))
    if ids is None:
        return
    new_ids = sorted(set(ids.values()))
    if len(new_ids) < 2:
        w.conflict(e, "already", f"assets {', '.join(map(str, e.asset_ids))} are already one asset ({new_ids[0]})")
        return
    parts = [w.assets[i] for i in new_ids]
    if any(a.deleted for a in parts):
        w.conflict(e, "invalid", "a deleted asset cannot be merged; restore it first")
        return
    out, rows = merged(w, parts, e)
    for a in parts:
        if a.object_id != out.object_id:
            del w.assets[a.object_id]
            w.groups.pop(a.object_id, None)
            w.redirects[a.object_id] = out.object_id
    set_asset(w, out, rows)


def _sighting_split(a: CorrectedAsset, piece_views: set[str]) -> tuple[tuple[Sighting, ...], tuple[Sighting, ...]]:
    keep = tuple(s for s in a.sightings if s.view not in piece_views)
    piece = tuple(s for s in a.sightings if s.view in piece_views)
    return keep, piece


def piece_box(w: Working, rows: Rows, recorded: AssetState) -> tuple[Vec3, Vec3, Vec3]:
    fit = w.fit(rows)
    return fit if fit is not None else (recorded.bbox_min, recorded.bbox_max, recorded.center)


def split(w: Working, e: Edit) -> None:
    a = target(w, e)
    if a is None:
        return
    if len(e.after) != 2:
        w.conflict(e, "invalid", "a split record needs the kept piece and the new piece in 'after'")
        return
    kept_state, piece_state = e.after
    rows = w.rows(a.object_id)
    want = np.asarray(piece_state.gaussians, np.int64)
    inside = np.isin(rows, want)
    if not inside.any() or inside.all():
        other = holder(w, want, {a.object_id})
        w.conflict(
            e,
            "already" if other is not None else "invalid",
            f"asset {other} already holds the split-off piece"
            if other is not None
            else (
                f"asset {a.object_id} holds none of the piece's Gaussians"
                if not inside.any()
                else f"asset {a.object_id} holds only the piece's Gaussians (nothing would be left)"
            ),
        )
        return
    piece_rows, kept_rows = rows[inside], rows[~inside]
    new_id = w.new_id(piece_state.id, same_job(w.base, e))
    keep_s, piece_s = _sighting_split(a, set(piece_state.mask_views))
    n_piece = len({s.view for s in piece_s if s.source == "mask"})
    klo, khi, kc = piece_box(w, kept_rows, kept_state)
    plo, phi, pc = piece_box(w, piece_rows, piece_state)
    kept = a.touched(
        e.id,
        bbox_min=klo,
        bbox_max=khi,
        center=kc,
        n_gaussians=int(len(kept_rows)),
        sightings=keep_s,
        n_masks=max(a.n_masks - n_piece, 0),
    )
    piece = CorrectedAsset(
        new_id,
        a.label,
        a.confidence,
        dict(a.label_scores),
        n_piece,
        int(len(piece_rows)),
        pc,
        plo,
        phi,
        piece_s,
        edited=True,
        attributes=dict(a.attributes),
        edits=(e.id,),
        split_from=a.object_id,
    )
    set_asset(w, kept, kept_rows)
    set_asset(w, piece, piece_rows)
    w.anchors.setdefault(e.id, {a.object_id: a.object_id})[piece_state.id] = new_id


def add(w: Working, e: Edit) -> None:
    if len(e.after) != 1:
        w.conflict(e, "invalid", "an add record needs the new asset in 'after'")
        return
    s = e.after[0]
    rows = np.asarray(s.gaussians, np.int64)
    other = holder(w, rows, set()) if len(rows) else None
    if other is not None:
        w.conflict(e, "already", f"asset {other} already holds the added asset's Gaussians")
        return
    new_id = w.new_id(s.id, same_job(w.base, e))
    lo, hi, c = piece_box(w, rows, s)
    sightings = tuple(
        Sighting(str(v["view"]), tuple(v["bbox"]), None, "render") for v in e.payload.get("sightings", [])
    )
    a = CorrectedAsset(
        new_id,
        s.label,
        0.0,
        {},
        0,
        int(len(rows)),
        c,
        lo,
        hi,
        sightings,
        edited=True,
        attributes=dict(s.attributes),
        edits=(e.id,),
        added=True,
    )
    set_asset(w, a, rows)
    w.anchors[e.id] = {s.id: new_id}


APPLIERS: dict[str, Applier] = {
    "relabel": relabel,
    "delete": delete_or_restore,
    "restore": delete_or_restore,
    "box": set_box,
    "attributes": set_attributes,
    "merge": merge,
    "split": split,
    "add": add,
}
