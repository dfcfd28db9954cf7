"""Making an edit: a validated request, checked against the current corrected inventory, as an
audited record with the states of the assets before and after it."""

from __future__ import annotations

from collections.abc import Sequence
from datetime import datetime
from typing import Any

import numpy as np

from splatscan.corrections.apply import apply_edits, in_effect
from splatscan.corrections.edits import AssetState, Edit, EditRequest, new_edit_id, utc_now
from splatscan.corrections.state import Base, Corrected, EditRejected, fit_box
from splatscan.errors import InputError
from splatscan.scene.scandir import ScanDir


def _splat_of(base: Base, scan: ScanDir | None, kind: str) -> Any:
    from splatscan.corrections.geometry import Splat

    if scan is None:
        raise InputError(f"{kind}: needs the scan (its cameras, depth and splat) to place the box")
    return Splat.of(scan)


def _split_after(req: EditRequest, base: Base, cur: Corrected, scan: ScanDir | None) -> tuple[AssetState, ...]:
    """The tentative after states of a split: the kept piece and the new one (its rows, and the
    views whose sighting holds more of it than of the rest)."""
    from splatscan.corrections.geometry import assign_views, split_rows
    from splatscan.scene.masks import decode_rle

    splat = _splat_of(base, scan, "split")
    assert scan is not None
    aid = req.asset_ids[0]
    a, rows = cur.get(aid), cur.rows(aid)
    if req.payload["view"] not in {s.view for s in a.sightings}:
        raise EditRejected(
            f"view: asset {aid} has no sighting in view '{req.payload['view']}'; split it in one "
            f"of {sorted({s.view for s in a.sightings})}"
        )
    region = decode_rle(req.payload["mask"]) if "mask" in req.payload else None
    box = tuple(req.payload["box"]) if "box" in req.payload else None
    keep, how = split_rows(scan, splat, rows, str(req.payload["view"]), box, region)
    if not keep.any() or keep.all():
        raise EditRejected(
            f"box: the box takes {'none' if not keep.any() else 'all'} of asset {aid}'s "
            f"{len(rows)} Gaussians; draw it around the part to split off"
        )
    piece_pts, rest_pts = splat.means[rows[keep]], splat.means[rows[~keep]]
    views = assign_views(
        scan.cameras, [(s.view, s.bbox) for s in a.sightings if s.source == "mask"], piece_pts, rest_pts
    )
    req.payload.update(found=how)
    zero = (0.0, 0.0, 0.0)
    piece = AssetState(
        cur.max_id + 1, a.label, zero, zero, zero, gaussians=tuple(int(r) for r in rows[keep]), mask_views=tuple(views)
    )
    return (cur.state(aid), piece)


def _add_after(req: EditRequest, base: Base, cur: Corrected, scan: ScanDir | None) -> tuple[AssetState, ...]:
    from splatscan.corrections.geometry import add_rows, sightings

    splat = _splat_of(base, scan, "add")
    assert scan is not None
    from splatscan.scene.masks import decode_rle

    region = decode_rle(req.payload["mask"]) if "mask" in req.payload else None
    rows, how = add_rows(scan, splat, str(req.payload["view"]), tuple(req.payload["box"]), region)
    lo, hi, c = fit_box(splat.means[rows])
    view, box = str(req.payload["view"]), [float(v) for v in req.payload["box"]]
    seen = [s for s in sightings(scan, splat, rows) if s["view"] != view]
    req.payload.update(found=how, sightings=[{"view": view, "bbox": box, "visible": 1.0}, *seen])  # drawn there
    return (
        AssetState(
            cur.max_id + 1,
            str(req.payload["label"]),
            lo,
            hi,
            c,
            gaussians=tuple(int(r) for r in rows),
        ),
    )


def _targets(req: EditRequest, cur: Corrected, edits: Sequence[Edit]) -> tuple[AssetState, ...]:
    """The before states the request names (raises AssetNotFound / AssetRedirected)."""
    if req.kind == "revert":
        ids = {e.id: e for e in edits}
        target = ids.get(str(req.payload["edit"]))
        if target is None:
            raise EditRejected(f"edit: no edit '{req.payload['edit']}' in this scan's edits")
        if not in_effect(edits)[target.id]:
            raise EditRejected(f"edit: '{target.id}' is already reverted")
        return ()
    return tuple(cur.state(i) for i in req.asset_ids)


def _changed(cur: Corrected, new: Corrected) -> tuple[tuple[AssetState, ...], tuple[AssetState, ...]]:
    """(states before, states after) of every asset a step changed, added or removed, by id."""
    old, now = cur.by_id, new.by_id
    before, after = [], []
    for i in sorted(set(old) | set(now)):
        a, b = old.get(i), now.get(i)
        if a is not None and b is not None and a == b:
            r0, r1 = cur.rows(i), new.rows(i)
            if r0 is r1 or np.array_equal(r0, r1):
                continue
        if a is not None:
            before.append(cur.state(i))
        if b is not None:
            after.append(new.state(i))
    return tuple(before), tuple(after)


def new_edit(
    req: EditRequest,
    base: Base,
    edits: Sequence[Edit],
    *,
    scan: ScanDir | None = None,
    author: str,
    comment: str | None = None,
    job: str | None = None,
    edit_id: str | None = None,
    now: datetime | None = None,
) -> Edit:
    """The audited record of ``req`` made on ``base``'s job after ``edits``: checked against the
    corrected inventory (AssetNotFound, AssetRedirected, EditRejected when it does not apply:
    already true, nothing to split...). ``scan`` is needed for split and add."""
    if not author or not isinstance(author, str):
        raise InputError("author: expected who makes the edit (a non-empty string)")
    cur = apply_edits(base, edits)
    req = EditRequest(req.kind, req.asset_ids, dict(req.payload))
    before = _targets(req, cur, edits)
    after: tuple[AssetState, ...] = ()
    if req.kind == "split":
        after = _split_after(req, base, cur, scan)
    elif req.kind == "add":
        after = _add_after(req, base, cur, scan)
    eid = edit_id or new_edit_id()
    created = utc_now(now)
    trial = Edit(eid, req.kind, req.asset_ids, req.payload, before, after, author, created, comment, base.job)
    new = apply_edits(base, [*edits, trial])
    mine = [c for c in new.conflicts if c.edit_id == eid]
    if mine:
        raise EditRejected(f"{req.kind}: {mine[0].detail}")
    changed_before, changed_after = _changed(cur, new)
    if req.kind == "revert":
        before = changed_before
    ids = req.asset_ids or tuple(s.id for s in changed_after)
    return Edit(eid, req.kind, ids, req.payload, before, changed_after, author, created, comment, job or base.job)
