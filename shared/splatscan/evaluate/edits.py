"""Edits to a correct inventory: how many corrections an inspector needs to turn the predicted
inventory into the truth on the test views, and which.

The truth: every true object seen in the test views is one asset with its label, and there is
no other asset. From the association's pixel overlaps pooled over the test views (the same as
``association.errors``), a predicted id *holds* a true object when it covers most of the
object (|g ∩ p| > 50 % of g) or lies mostly inside it (> 50 % of p). True objects can nest (a
window in a door, a sign on it: most of the inner object's pixels are in the outer one's mask,
in gt/association or gt/instances): an id covering the outer object does not hold the inner one
for covering its pixels too, and an id covering the inner object does not hold the outer one for
lying inside it; an id lying inside two objects it does not cover holds the smaller one. The
true label is the object's own (gt/boxes.json), not the detector's label its masks in
gt/association keep. Then, in this order:

- **delete** every predicted id that holds no true object (a false positive);
- **split** an id that holds k >= 2 objects k - 1 times (it keeps the one it overlaps most);
- **merge** the ids (and split pieces) holding one object into one asset, one merge per
  object held by two or more (``assets_merged`` counts the ids merged away);
- **relabel** the asset of an object when its label (the smallest id's, which a merge keeps)
  is not the object's;
- **add** every true object no id holds.

This is the least number of edits of these kinds when an asset is judged by the objects it
holds: each false positive needs a delete, each extra object in an asset a split, each object
held more than once a merge, a wrong label a relabel, a missing object an add.
``plan`` returns the same edits as corrections a simulated inspector can apply
(``simulate_inspector``); a split or an add needs a view and a box: the true object's gt box
in the test view where it is largest, among the views the id overlaps it in for a split, among
all test views for an add."""

from __future__ import annotations

from collections.abc import Collection, Sequence
from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import Any

import numpy as np

from splatscan.corrections.edits import Edit, EditRequest
from splatscan.evaluate.association import ViewOverlap
from splatscan.scene.scandir import ScanDir

MAJORITY = 0.5
TRUNCATED = 1e-3  # the weight of a view that cuts the object off at the image's border, to outline it in
KINDS = ("relabel", "delete", "merge", "split", "add")
RULE = (
    "an id holds a true object when |g∩p| > 50% of g or of p (pooled over the test views), except an object "
    "nested in one it covers (a door's window) and an object it lies in as the asset of one nested there "
    "(nested: in gt/association or gt/instances), and of two it lies in only the smaller; true labels from "
    "gt/boxes; delete ids holding "
    "none, split an id holding k objects k-1 times, merge the ids holding one object (one merge per object), "
    "relabel the kept asset when its label is wrong, add objects no id holds"
)


@dataclass
class Pooled:
    """Pixel overlaps pooled over the test views; ``views_of[(g, p)]`` the views where they overlap."""

    inter: dict[tuple[int, int], int] = field(default_factory=dict)
    gt_area: dict[int, int] = field(default_factory=dict)
    pred_area: dict[int, int] = field(default_factory=dict)
    gt_labels: dict[int, str] = field(default_factory=dict)
    pred_labels: dict[int, str] = field(default_factory=dict)
    views_of: dict[tuple[int, int], list[str]] = field(default_factory=dict)


def pool(overlaps: Sequence[ViewOverlap]) -> Pooled:
    out = Pooled()
    for o in overlaps:
        for g, a in zip(o.gt_ids.tolist(), o.gt_area.tolist(), strict=True):
            out.gt_area[g] = out.gt_area.get(g, 0) + a
        for p, a in zip(o.pred_ids.tolist(), o.pred_area.tolist(), strict=True):
            out.pred_area[p] = out.pred_area.get(p, 0) + a
        for gi, pi, n in zip(o.pair_gt.tolist(), o.pair_pred.tolist(), o.pair_inter.tolist(), strict=True):
            key = (int(o.gt_ids[gi]), int(o.pred_ids[pi]))
            out.inter[key] = out.inter.get(key, 0) + int(n)
            out.views_of.setdefault(key, []).append(o.view)
        for k, v in o.gt_labels.items():
            out.gt_labels.setdefault(k, v)
        for k, v in o.pred_labels.items():
            out.pred_labels.setdefault(k, v)
    return out


@dataclass(frozen=True)
class Correction:
    """One planned edit: ``kind``, the predicted ids it acts on, ``gt`` the true object it is for,
    the label (relabel, add), and for a split or an add the view and the true object's box there.
    ``pieces_from``: the predicted ids whose split-off pieces (for ``gt``) the edit also acts on;
    ``alternatives``: for a split, the other views to draw it in, best first (where the asset is
    no longer seen in ``view``: an earlier split of it took that view's sighting)."""

    kind: str
    asset_ids: tuple[int, ...]
    gt: int | None
    label: str | None = None
    view: str | None = None
    box: tuple[float, float, float, float] | None = None
    pieces_from: tuple[int, ...] = ()
    alternatives: tuple[tuple[str, tuple[float, float, float, float]], ...] = ()


def nested_objects(self_overlaps: Sequence[ViewOverlap]) -> dict[int, set[int]]:
    """True object → the true objects it is nested in (a window in a door, a sign on it): most of
    its pixels lie in the other's mask, which is larger (``self_overlaps``: each test view's truth
    against itself, ``association.view_overlap(gt, gt)``)."""
    p = pool(self_overlaps)
    out: dict[int, set[int]] = {}
    for (g, h), n in p.inter.items():
        if g != h and n > MAJORITY * p.gt_area.get(g, 0) and p.gt_area.get(g, 0) < p.gt_area.get(h, 0):
            out.setdefault(g, set()).add(h)
    return out


def holdings(p: Pooled, nested: dict[int, set[int]] | None = None) -> dict[int, list[int]]:
    """Predicted id → the true objects it holds, the one it overlaps most first. With nested
    objects (``nested``: inner → outers) an id covering the outer object holds it, not the inner
    one inside it (a door's mask covers its window), and an id covering the inner object does
    not hold the outer one for lying inside it."""
    nested = nested or {}
    out: dict[int, list[int]] = {pid: [] for pid in p.pred_area}
    covers: dict[int, set[int]] = {pid: set() for pid in p.pred_area}
    for (g, pid), n in p.inter.items():
        if n > MAJORITY * p.gt_area.get(g, 0):
            covers.setdefault(pid, set()).add(g)
    inside = lies_inside(p, covers)
    for (g, pid), _ in sorted(p.inter.items(), key=lambda kv: -kv[1]):
        if not (g in covers[pid] or inside.get(pid) == g):
            continue
        if g not in covers[pid] and any(g in nested.get(inner, ()) for inner in covers[pid]):
            continue  # the id is the asset of an object nested in g
        if any(outer in covers[pid] for outer in nested.get(g, ())):
            continue  # g is nested in an object the id covers
        out[pid].append(g)
    return out


def lies_inside(p: Pooled, covers: dict[int, set[int]]) -> dict[int, int]:
    """Predicted id → the one true object it lies mostly inside (> 50 % of its pixels) without
    covering it. True objects' masks can overlap (a desk's mask over the headphones on it): an id
    lying inside two of them is the asset of the smaller one, not of both."""
    out: dict[int, int] = {}
    for (g, pid), n in p.inter.items():
        if g in covers.get(pid, set()) or n <= MAJORITY * p.pred_area.get(pid, 0):
            continue
        if pid not in out or p.gt_area.get(g, 0) < p.gt_area.get(out[pid], 0):
            out[pid] = g
    return out


def plan(
    p: Pooled,
    labels: dict[int, str],
    gt_boxes: dict[int, list[tuple[str, tuple[float, ...]]]],
    nested: dict[int, set[int]] | None = None,
    view_scores: dict[tuple[int, str], float] | None = None,
) -> list[Correction]:
    """The corrections, in the order an inspector can apply them (deletes, splits, merges, relabels,
    adds). ``labels``: predicted id → its asset's label; ``gt_boxes``: true id → (view, box) in
    the test views."""
    held = holdings(p, nested)
    out: list[Correction] = [Correction("delete", (pid,), None) for pid in sorted(held) if not held[pid]]
    owners: dict[int, list[int]] = {}  # gt → predicted ids keeping it
    pieces: dict[int, list[int]] = {}  # gt → predicted ids a piece of which is split off for it
    for pid in sorted(held):
        gs = held[pid]
        if gs:
            owners.setdefault(gs[0], []).append(pid)
        for g in gs[1:]:
            ranked = split_views(p, g, pid, gt_boxes, view_scores)
            view, box = ranked[0] if ranked else (None, None)
            rest = tuple((v, b) for v, b4 in ranked[1:] if (b := _box4(b4)) is not None)
            out.append(Correction("split", (pid,), g, p.gt_labels.get(g), view, _box4(box), alternatives=rest))
            pieces.setdefault(g, []).append(pid)
    for g in sorted(p.gt_area):
        ids, from_ = sorted(owners.get(g, [])), tuple(pieces.get(g, []))
        if len(ids) + len(from_) >= 2:
            out.append(Correction("merge", tuple(ids), g, pieces_from=from_))
    for g in sorted(p.gt_area):
        ids, from_ = sorted(owners.get(g, [])), tuple(pieces.get(g, []))
        truth = p.gt_labels.get(g)
        kept = ids[0] if ids else (from_[0] if from_ else None)
        if kept is None:
            view, box = best_view(g, gt_boxes.get(g, []), view_scores)
            out.append(Correction("add", (), g, truth, view, _box4(box)))
        elif labels.get(kept, p.pred_labels.get(kept)) != truth:  # a piece has the label of the id it came from
            out.append(Correction("relabel", tuple(ids[:1]), g, truth, pieces_from=() if ids else from_[:1]))
    return out


def split_views(
    p: Pooled,
    g: int,
    pid: int,
    gt_boxes: dict[int, list[tuple[str, tuple[float, ...]]]],
    view_scores: dict[tuple[int, str], float] | None = None,
) -> list[tuple[str, tuple[float, ...]]]:
    """The views to split ``g`` off ``pid`` in, best first (``ranked_views``) of the test views
    where they overlap."""
    shared = set(p.views_of.get((g, pid), ()))
    return ranked_views(g, [(v, b) for v, b in gt_boxes.get(g, []) if v in shared], view_scores)


def ranked_views(
    g: int, options: Sequence[tuple[str, tuple[float, ...]]], view_scores: dict[tuple[int, str], float] | None
) -> list[tuple[str, tuple[float, ...]]]:
    """(view, box) ``options`` from the view where ``g`` is most visible and least overlapped
    (``view_scores``, see ``visibility_scores``; unscored ones after) to the least, else by the
    box's size."""
    by_size = sorted(options, key=lambda vb: -vb[1][2] * vb[1][3])
    if not view_scores:
        return by_size
    return sorted(by_size, key=lambda vb: -view_scores.get((g, vb[0]), -1.0))


def best_view(
    g: int, options: Sequence[tuple[str, tuple[float, ...]]], view_scores: dict[tuple[int, str], float] | None
) -> tuple[str | None, tuple[float, ...] | None]:
    """Of (view, box) ``options``, the view where ``g`` is most visible and least overlapped
    (``view_scores``, see ``visibility_scores``), else where its box is largest."""
    if view_scores:
        scored = [vb for vb in options if (g, vb[0]) in view_scores]
        if scored:
            return max(scored, key=lambda vb: view_scores[(g, vb[0])])
    best = max(options, key=lambda vb: vb[1][2] * vb[1][3], default=(None, None))
    return best[0], best[1]


def visibility_scores(scan: ScanDir, views: Sequence[str]) -> dict[tuple[int, str], float]:
    """(true object, view) → how well the view shows it to outline: its visible pixels (its
    instance mask, gt/instances) times the share of its box no other object's mask covers
    outside its own pixels (a view where it is whole and nothing stands over it beats one where
    it is larger but half hidden), and by TRUNCATED when its mask touches the image's border (a
    view that cuts it off is the last choice). Empty when the scan has no instance masks."""
    out: dict[tuple[int, str], float] = {}
    for v in views:
        if not (scan.gt.root / "instances" / f"{v}.json").is_file():
            continue
        decoded: dict[int, np.ndarray] = {}
        for m in scan.gt.instances(v).masks:
            mask = m.decode()
            decoded[m.id] = decoded[m.id] | mask if m.id in decoded else mask
        for g, mask in decoded.items():
            ys, xs = np.nonzero(mask)
            if not len(ys):
                continue
            box = np.zeros_like(mask)
            box[ys.min() : ys.max() + 1, xs.min() : xs.max() + 1] = True
            others = np.zeros_like(mask)
            for h, m2 in decoded.items():
                if h != g:
                    others |= m2 & box & ~mask  # over its own pixels another mask only holds it (a door its window)
            cut = ys.min() == 0 or xs.min() == 0 or ys.max() == mask.shape[0] - 1 or xs.max() == mask.shape[1] - 1
            out[(g, v)] = float(len(ys)) * (1.0 - others.sum() / box.sum()) * (TRUNCATED if cut else 1.0)
    return out


def _box4(box: Sequence[float] | None) -> tuple[float, float, float, float] | None:
    return None if box is None else (float(box[0]), float(box[1]), float(box[2]), float(box[3]))


def edit_counts(corrections: Sequence[Correction], p: Pooled, labels: dict[int, str]) -> dict[str, Any]:
    """``total``, per kind, and per class (the true object's; a deletion counts for the predicted
    id's label), with ``assets_merged`` and the number of true objects and predicted ids."""
    per_kind = dict.fromkeys(KINDS, 0)
    per_class: dict[str, dict[str, int]] = {}
    for c in corrections:
        per_kind[c.kind] += 1
        cls = (
            labels.get(c.asset_ids[0], p.pred_labels.get(c.asset_ids[0], "?"))
            if c.gt is None
            else p.gt_labels.get(c.gt, "?")
        )
        row = per_class.setdefault(cls, {**dict.fromkeys(KINDS, 0), "total": 0})
        row[c.kind] += 1
        row["total"] += 1
    merged = sum(len(c.asset_ids) + len(c.pieces_from) - 1 for c in corrections if c.kind == "merge")
    return {
        "total": sum(per_kind.values()),
        **per_kind,
        "assets_merged": merged,
        "n_true_objects": len(p.gt_area),
        "n_predicted": len(p.pred_area),
        "per_class": dict(sorted(per_class.items())),
        "rule": RULE,
    }


def gt_boxes_by_object(
    boxes: dict[str, list[dict[str, Any]]], views: Sequence[str]
) -> dict[int, list[tuple[str, tuple[float, ...]]]]:
    out: dict[int, list[tuple[str, tuple[float, ...]]]] = {}
    for v in views:
        for b in boxes.get(v, []):
            if isinstance(b.get("object"), int):
                out.setdefault(int(b["object"]), []).append((v, tuple(float(x) for x in b["bbox"])))
    return out


def true_labels(boxes: dict[str, list[dict[str, Any]]], views: Sequence[str]) -> dict[int, str]:
    """True object → its label in the test views' gt boxes (gt/boxes.json: the object's own
    label; the association's masks, the detector's with their true ids, keep the detector's
    labels, a door called a whiteboard in one view)."""
    out: dict[int, str] = {}
    for v in views:
        for b in boxes.get(v, []):
            if isinstance(b.get("object"), int) and isinstance(b.get("label"), str):
                out.setdefault(int(b["object"]), b["label"])
    return out


def edits_to_correct(
    overlaps: Sequence[ViewOverlap],
    labels: dict[int, str],
    boxes: dict[str, list[dict[str, Any]]],
    views: Sequence[str],
    nested: dict[int, set[int]] | None = None,
    view_scores: dict[tuple[int, str], float] | None = None,
) -> tuple[dict[str, Any], list[Correction]]:
    """(the ``edits_to_correct`` block of metrics.json, the planned corrections); ``nested``:
    ``nested_objects`` of the test views (none nested when not given); ``view_scores``: where a
    split or an add is outlined (``visibility_scores``; the largest box when not given)."""
    p = pool(overlaps)
    p.gt_labels.update({g: label for g, label in true_labels(boxes, views).items() if g in p.gt_area})
    corrections = plan(p, labels, gt_boxes_by_object(boxes, views), nested, view_scores)
    return edit_counts(corrections, p, labels), corrections


def planned_corrections(scan_root: str | Path, result_dir: str | Path) -> tuple[dict[str, Any], list[Correction]]:
    """The ``edits_to_correct`` block and the planned corrections of a result, from its files."""
    from splatscan.evaluate.run import association_overlaps, ordered_test_views
    from splatscan.inventory import read_inventory
    from splatscan.scene.scandir import ScanDir

    scan = ScanDir(scan_root)
    views = ordered_test_views(scan)
    overlaps, _ = association_overlaps(scan, Path(result_dir), views)
    labels = {a.object_id: a.label for a in read_inventory(result_dir)}
    nesting, scores = truth_nesting(scan, views), visibility_scores(scan, views)
    return edits_to_correct(overlaps, labels, scan.gt.boxes, views, nesting, scores)


def truth_nesting(scan: ScanDir, views: Sequence[str]) -> dict[int, set[int]]:
    """``nested_objects`` of the scan's true objects in ``views``: those nested in their masks in
    gt/association (the detector's masks with their true ids: a desk's mask over the mouse on it)
    and, where every view has them, in their instance masks (gt/instances: a parent's mask holds
    its nested children's pixels, a door its window, where the detector seldom finds both in
    one view)."""
    from splatscan.evaluate.association import view_overlap

    out = nested_objects([view_overlap(scan.gt.association(v), scan.gt.association(v)) for v in views])
    if views and all((scan.gt.root / "instances" / f"{v}.json").is_file() for v in views):
        inst = nested_objects([view_overlap(scan.gt.instances(v), scan.gt.instances(v)) for v in views])
        for g, outers in inst.items():
            out.setdefault(g, set()).update(outers)
    return out


def gt_mask(scan: ScanDir, view: str | None, gt: int | None) -> dict[str, Any] | None:
    """The true object's instance mask in ``view`` (gt/instances), as an RLE, when it has one."""
    from splatscan.scene.masks import encode_rle

    if view is None or gt is None or not (scan.gt.root / "instances" / f"{view}.json").is_file():
        return None
    mine = [m.decode() for m in scan.gt.instances(view).masks if m.id == gt]
    if not mine:
        return None
    union = np.logical_or.reduce(mine)
    return encode_rle(union) if union.any() else None


def drawn_in(c: Correction, seen: Collection[str]) -> Correction:
    """The split ``c`` drawn in the best of its views (``view``, then ``alternatives``) among
    ``seen``, the views where the asset is seen now; ``c`` itself when none is."""
    for view, box in ((c.view, c.box), *c.alternatives):
        if view in seen:
            return replace(c, view=view, box=box)
    return c


def _request(c: Correction, pieces: dict[tuple[int, int], int], scan: ScanDir, masks: bool) -> EditRequest:
    from splatscan.corrections import parse_add, parse_merge, parse_patch, parse_split

    if c.kind == "delete":
        return parse_patch(c.asset_ids[0], {"deleted": True})[0]
    if c.kind == "split":
        rle = gt_mask(scan, c.view, c.gt) if masks else None
        region = {"mask": rle} if rle is not None else {"box": list(c.box or ())}
        return parse_split(c.asset_ids[0], {"view": c.view, **region})
    if c.kind == "merge":
        ids = [*c.asset_ids, *(pieces[(pid, c.gt or 0)] for pid in c.pieces_from if (pid, c.gt or 0) in pieces)]
        return parse_merge({"asset_ids": ids})
    if c.kind == "relabel":
        target = c.asset_ids[0] if c.asset_ids else pieces[(c.pieces_from[0], c.gt or 0)]
        return parse_patch(target, {"label": c.label})[0]
    rle = gt_mask(scan, c.view, c.gt) if masks else None
    region = {"mask": rle} if rle is not None else {"box": list(c.box or ())}
    return parse_add({"label": c.label, "view": c.view, **region})


def holder_of_add(req: EditRequest, scan: ScanDir, base: Any, edits: Sequence[Edit]) -> int | None:
    """The visible asset holding most of the Gaussians an add request would take (an add is
    refused when one holds them already: the object is part of that asset, to split off)."""
    from splatscan.corrections import apply_edits
    from splatscan.corrections.geometry import Splat, add_rows
    from splatscan.scene.masks import decode_rle

    region = decode_rle(req.payload["mask"]) if "mask" in req.payload else None
    rows, _ = add_rows(scan, Splat.of(scan), str(req.payload["view"]), tuple(req.payload["box"]), region)
    cur = apply_edits(base, edits)
    best, most = None, 0
    for a in cur.visible():
        n = int(np.isin(cur.rows(a.object_id), rows).sum())
        if n > most:
            best, most = a.object_id, n
    return best


def split_instead(req: EditRequest, scan: ScanDir, base: Any, edits: Sequence[Edit]) -> EditRequest | None:
    """A refused add as the split of the asset holding its Gaussians, outlined the same way."""
    from splatscan.corrections import parse_split

    aid = holder_of_add(req, scan, base, edits)
    if aid is None:
        return None
    region = {"mask": req.payload["mask"]} if "mask" in req.payload else {"box": req.payload["box"]}
    return parse_split(aid, {"view": req.payload["view"], **region})


def add_as_split(
    c: Correction, refusal: Exception, scan: ScanDir, base: Any, edits: Sequence[Edit], author: str, masks: bool
) -> list[Edit]:
    """When an add is refused because an asset holds the object's Gaussians, the inspector
    splits the object off that asset instead (and relabels the piece when it has another label);
    the edits' comments say why. [] when that is refused too."""
    from splatscan.corrections import new_edit, parse_patch
    from splatscan.errors import InputError

    try:
        req = _request(c, {}, scan, masks)
        split = split_instead(req, scan, base, edits)
        if split is None:
            return []
        why = f"true object {c.gt}: its add was refused ({refusal}), so split off asset {split.asset_ids[0]}"
        e = new_edit(split, base, edits, scan=scan, author=author, comment=why)
        out = [e]
        piece = e.after[-1]
        if c.label is not None and piece.label != c.label:
            relabel = parse_patch(piece.id, {"label": c.label})[0]
            out.append(new_edit(relabel, base, [*edits, e], scan=scan, author=author, comment=why))
        return out
    except (InputError, KeyError):
        return []


def simulate_inspector(
    scan_root: str | Path,
    result_dir: str | Path,
    corrections: Sequence[Correction],
    *,
    author: str = "simulated inspector",
    masks: bool = True,
) -> tuple[list[Edit], list[dict[str, Any]]]:
    """The planned corrections made as edits, one after another on the result (as an inspector
    would: a split's new id is what the split gave, a merge then names it); returns the edits and
    the corrections that could not be made (with the reason: a box that takes none of the asset,
    a merge whose piece did not come about, ...); one refused correction does not stop the rest,
    but a merge or relabel naming an asset whose split was refused is left out (it would spread
    the object the asset still holds). An add refused because an asset holds the object's
    Gaussians is made as a split of that asset (``add_as_split``). ``masks``: a split or an add
    outlines the true object by its instance mask in that view (gt/instances) when there is one,
    else by its box; the view is where the object is most visible and least overlapped."""
    from splatscan.corrections import apply_edits, load_base, new_edit
    from splatscan.errors import InputError

    scan = ScanDir(scan_root)
    base = load_base(result_dir, means=scan.gaussians().means)
    edits: list[Edit] = []
    skipped: list[dict[str, Any]] = []
    pieces: dict[tuple[int, int], int] = {}
    redirects: dict[int, int] = {}
    refused: dict[int, str] = {}  # predicted id → why its planned split was refused
    for c in corrections:
        blocked = [i for i in (*c.asset_ids, *c.pieces_from) if i in refused] if c.kind != "split" else []
        if blocked:  # the asset still holds the object it was to lose: merging or relabelling it would spread that
            why = f"asset {blocked[0]}'s planned split was refused ({refused[blocked[0]]})"
            skipped.append({"kind": c.kind, "asset_ids": list(c.asset_ids), "gt": c.gt, "reason": why})
            continue
        try:
            if c.kind == "split":  # drawn where the asset is still seen (an earlier split may have taken the view)
                aid = redirects.get(c.asset_ids[0], c.asset_ids[0])
                c = drawn_in(c, {s.view for s in apply_edits(base, edits).get(aid).sightings})
            req = _request(c, pieces, scan, masks)
            req = EditRequest(req.kind, tuple(redirects.get(i, i) for i in req.asset_ids), req.payload)
            if req.kind == "merge":
                req = EditRequest("merge", tuple(sorted(set(req.asset_ids))), {"asset_ids": sorted(set(req.asset_ids))})
                if len(req.asset_ids) < 2:
                    raise InputError("merge: fewer than two assets left to merge")
            e = new_edit(req, base, edits, scan=scan, author=author, comment=f"true object {c.gt}")
        except (InputError, KeyError) as exc:
            made = add_as_split(c, exc, scan, base, edits, author, masks) if c.kind == "add" else []
            if not made:
                skipped.append({"kind": c.kind, "asset_ids": list(c.asset_ids), "gt": c.gt, "reason": str(exc)})
            if c.kind == "split":
                refused[c.asset_ids[0]] = str(exc)
            edits.extend(made)
            continue
        edits.append(e)
        if c.kind == "split":
            pieces[(c.asset_ids[0], c.gt or 0)] = e.after[-1].id
        if c.kind == "merge":
            redirects.update({i: min(e.asset_ids) for i in e.asset_ids})
    return edits, skipped
