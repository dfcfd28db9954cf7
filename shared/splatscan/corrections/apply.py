"""The corrected inventory: a job's assets with a scan's edits applied, in order.

An edit made on this job names its assets by id. An edit made on another job (a re-run of the
codebook, a new job on the same scan) is re-anchored first: each asset it was made on (its
``before`` states) is found among this job's assets by :mod:`splatscan.corrections.anchor`. An
edit that does not apply cleanly becomes a :class:`Conflict` with its reason; none is dropped
silently. Reverted edits (and the reverts undone by a later revert) are skipped."""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass, field

import numpy as np

from splatscan.corrections.anchor import anchor, jaccard
from splatscan.corrections.edits import AssetState, Edit, Vec3
from splatscan.corrections.state import EMPTY_ROWS, Base, Conflict, Corrected, CorrectedAsset, Rows, fit_box
from splatscan.int_sets import union


@dataclass
class Working:
    """The inventory while edits are applied (mutable; ``Corrected`` is its frozen result)."""

    base: Base
    assets: dict[int, CorrectedAsset]
    groups: dict[int, Rows]
    next_id: int
    redirects: dict[int, int] = field(default_factory=dict)
    conflicts: list[Conflict] = field(default_factory=list)
    anchors: dict[str, dict[int, int]] = field(default_factory=dict)
    applied: list[str] = field(default_factory=list)

    def rows(self, asset_id: int) -> Rows:
        return self.groups.get(asset_id, EMPTY_ROWS)

    def fit(self, rows: Rows) -> tuple[Vec3, Vec3, Vec3] | None:
        """(bbox_min, bbox_max, centre) of the Gaussians' centres, when the base has them."""
        means = self.base.means
        if means is None or not len(rows):
            return None
        pts = means[rows[rows < len(means)]]
        if not len(pts):
            return None
        return fit_box(pts)

    def conflict(self, e: Edit, reason: str, detail: str) -> None:
        self.conflicts.append(Conflict(e.id, e.kind, e.asset_ids, reason, detail))

    def new_id(self, recorded: int | None, same_job: bool) -> int:
        """The id of a new asset: the one the edit recorded when it was made on this job and is
        free, else the next unused id."""
        if same_job and recorded is not None and recorded not in self.assets and recorded not in self.redirects:
            out = recorded
        else:
            out = self.next_id
        self.next_id = max(self.next_id, out + 1)
        return out


def in_effect(edits: Sequence[Edit]) -> dict[str, bool]:
    """Per edit id, whether it takes effect: not when a later revert in effect undoes it (a revert
    of a revert puts the first edit back)."""
    effect: dict[str, bool] = {}
    undone: set[str] = set()
    for e in reversed(edits):
        effect[e.id] = e.id not in undone
        if e.kind == "revert" and effect[e.id]:
            undone.add(str(e.payload.get("edit")))
    return effect


def highest_id(base: Base, edits: Sequence[Edit]) -> int:
    """The largest id the base or any edit (reverted ones too) ever gave: new ids go above it, so
    an id is never given twice."""
    ids = [base.max_id, *(s.id for e in edits for s in (*e.before, *e.after)), *(i for e in edits for i in e.asset_ids)]
    return max(ids)


def same_job(base: Base, e: Edit) -> bool:
    return e.job is None or e.job == base.job


def candidates(w: Working, exclude: set[int]) -> list[tuple[CorrectedAsset, Rows]]:
    return [(a, w.rows(i)) for i, a in w.assets.items() if i not in exclude]


def resolve(w: Working, e: Edit, states: Sequence[AssetState], *, containment: bool = False) -> dict[int, int] | None:
    """The edit's ids → this job's ids for ``states``; a conflict is recorded (and None returned)
    when one is gone, merged away, not found or ambiguous."""
    out: dict[int, int] = {}
    if same_job(w.base, e):
        for s in states:
            if s.id in w.assets:
                out[s.id] = s.id
            elif s.id in w.redirects:
                w.conflict(e, "redirected", f"asset {s.id} was merged into asset {w.redirects[s.id]}")
                return None
            else:
                w.conflict(
                    e,
                    "not_found",
                    f"asset {s.id} is not in the inventory (an edit it depended on was reverted or did not apply)",
                )
                return None
        return out
    for s in states:
        pool = candidates(w, set() if containment else set(out.values()))
        if containment:
            pool = [(a, r) for a, r in pool if len(r)]
        found = anchor_contained(s, pool) if containment and s.gaussians else anchor(s, pool)
        if found.asset_id is None:
            w.conflict(e, found.reason, found.detail)
            return None
        out[s.id] = found.asset_id
    w.anchors[e.id] = out
    return out


def anchor_contained(s: AssetState, pool: Sequence[tuple[CorrectedAsset, Rows]]) -> AnchorLike:
    """For a merge: the asset holding most of ``s``'s rows (at least half of them)."""
    want = np.asarray(s.gaussians, np.int64)
    scored = sorted(((float(np.isin(want, r).mean()), a.object_id) for a, r in pool), reverse=True)
    if not scored or scored[0][0] < 0.5:
        return AnchorLike(None, "not_found", f"no asset holds half of asset {s.id}'s {len(want)} Gaussians")
    return AnchorLike(scored[0][1], "matched", f"holds {scored[0][0]:.0%} of asset {s.id}'s Gaussians")


@dataclass(frozen=True)
class AnchorLike:
    asset_id: int | None
    reason: str
    detail: str


def target(w: Working, e: Edit) -> CorrectedAsset | None:
    """The one asset a single-asset edit acts on in this job (None: a conflict was recorded)."""
    states = e.before[:1] or _placeholder(e)
    ids = resolve(w, e, states)
    return None if ids is None else w.assets[ids[states[0].id]]


def _placeholder(e: Edit) -> tuple[AssetState, ...]:
    aid = e.asset_ids[0] if e.asset_ids else 0
    return (AssetState(aid, "?", (0.0, 0.0, 0.0), (0.0, 0.0, 0.0), (0.0, 0.0, 0.0)),)


Applier = Callable[[Working, Edit], None]


def apply_edits(base: Base, edits: Sequence[Edit]) -> Corrected:
    """The corrected inventory of ``base``'s job with ``edits`` applied in order."""
    from splatscan.corrections.kinds import APPLIERS

    w = Working(
        base,
        dict(base.initial),
        {a.object_id: base.groups.get(a.object_id, EMPTY_ROWS) for a in base.assets},
        highest_id(base, edits) + 1,
    )
    effect = in_effect(edits)
    known: set[str] = set()
    reverted = []
    for e in edits:
        if e.kind == "revert":
            if str(e.payload.get("edit")) not in known:
                w.conflict(e, "invalid", f"reverts edit '{e.payload.get('edit')}', which no earlier edit is")
        elif not effect[e.id]:
            reverted.append(e.id)
        else:
            n = len(w.conflicts)
            APPLIERS[e.kind](w, e)
            if len(w.conflicts) == n:
                w.applied.append(e.id)
        known.add(e.id)
    return Corrected(
        base.job,
        tuple(w.assets.values()),
        tuple(w.conflicts),
        _followed(w.redirects),
        w.anchors,
        tuple(w.applied),
        tuple(reverted),
        dict(w.groups),
        len(edits),
        w.next_id - 1,
    )


def _followed(redirects: dict[int, int]) -> dict[int, int]:
    out = {}
    for k, v in redirects.items():
        seen = {k}
        while v in redirects and v not in seen:
            seen.add(v)
            v = redirects[v]
        out[k] = v
    return out


def set_asset(w: Working, a: CorrectedAsset, rows: Rows | None = None) -> None:
    w.assets[a.object_id] = a
    if rows is not None:
        w.groups[a.object_id] = rows


def joined_rows(parts: Sequence[Rows]) -> Rows:
    out = EMPTY_ROWS
    for r in parts:
        out = union(out, r)
    return np.asarray(out, np.int64)


def holder(w: Working, rows: Rows, exclude: set[int]) -> int | None:
    """A visible asset that already holds (Jaccard >= 0.5) these rows."""
    for i, a in w.assets.items():
        if i not in exclude and not a.deleted and len(w.rows(i)) and jaccard(rows, w.rows(i)) >= 0.5:
            return i
    return None
