"""Whether an edit's effect is on a corrected inventory: what tells a client that an edit
carried onto a re-run is kept (its effect there), rather than only applied."""

from __future__ import annotations

from splatscan.corrections.edits import Edit
from splatscan.corrections.state import Corrected, CorrectedAsset
from splatscan.errors import InputError


def effect_found(c: Corrected, e: Edit) -> bool:
    """Whether edit ``e``'s effect is on ``c``: its assets found through the edit's anchors and
    the merges' redirects, then a relabel's label, a deletion, one asset for a merge's ids, a
    split's or an add's new asset (or the one a later merge took it into), else any asset that
    names the edit. False where an asset it names is gone."""
    anchors = c.anchors.get(e.id, {})

    def asset(i: int) -> CorrectedAsset:
        j = anchors.get(i, i)
        while j in c.redirects:
            j = c.redirects[j]
        return c.get(j)

    try:
        if e.kind == "relabel":
            return bool(asset(e.asset_ids[0]).label == e.payload["label"])
        if e.kind == "delete":
            return asset(e.asset_ids[0]).deleted
        if e.kind == "merge":
            return len({asset(i).object_id for i in e.asset_ids}) == 1
        if e.kind in ("split", "add"):
            if e.after[-1].id in anchors:
                return asset(e.after[-1].id) is not None
            return any(e.id in a.edits for a in c.assets)
        return any(e.id in a.edits for a in c.assets)
    except InputError:
        return False
