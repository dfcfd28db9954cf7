"""The asset register with a job's corrections, without re-running the register stage: what the
register exports (IFC, COBie, GeoJSON, CSV) read right after an edit.

Deleted and merged-away assets leave it; labels and confidences are the corrected ones; an asset
whose box an edit changed (moved or resized, merged, split) and an added or split-off asset are
placed by their corrected box: the gravity-aligned oriented box of its corners in the building
frame, its storey and room found as the register stage finds them. Everything else keeps the
register's placement, evidence and sightings. The register's ``corrections`` holds the counts."""

from __future__ import annotations

from dataclasses import replace
from typing import Any

import numpy as np

from splatscan.corrections.state import Base, Corrected, CorrectedAsset
from splatscan.register.model import Register, RegisteredAsset


def _placed(register: Register, a: CorrectedAsset) -> dict[str, Any]:
    """Where the corrected box puts the asset: centre, oriented box, storey, room, room position."""
    from splatscan.register.geometry import oriented_box
    from splatscan.register.rooms import locate

    lo, hi = np.asarray(a.bbox_min, np.float64), np.asarray(a.bbox_max, np.float64)
    corners = np.array([[x, y, z] for x in (lo[0], hi[0]) for y in (lo[1], hi[1]) for z in (lo[2], hi[2])])
    box = oriented_box(register.frame.to_building(corners))
    c = box.center
    storey, room = locate(np.asarray(c), list(register.storeys), list(register.rooms))
    pos = None
    r = register.room(room) if room is not None else None
    s = register.storey(storey) if storey is not None else None
    if r is not None and s is not None:
        ox, oy = r.origin
        pos = (round(c[0] - ox, 4), round(c[1] - oy, 4), round(c[2] - s.elevation, 4))
    return {"center": c, "obox": box, "storey": storey, "room": room, "room_position": pos}


def _moved(a: CorrectedAsset, base: Base) -> bool:
    before = base.initial.get(a.object_id)
    return before is None or (before.bbox_min, before.bbox_max) != (a.bbox_min, a.bbox_max)


def correct_register(register: Register, corrected: Corrected, base: Base) -> Register:
    """``register`` (made from ``base``'s result) with ``corrected``'s edits (see the module)."""
    from splatscan.register.ids import stable_global_id

    out: list[RegisteredAsset] = []
    known = {r.id for r in register.assets}
    by_id = {r.id: r for r in register.assets}
    for a in corrected.visible():
        r = by_id.get(a.object_id)
        if r is None:  # added or split off: placed by its box, no evidence of its own yet
            r = RegisteredAsset(
                a.object_id,
                a.label,
                a.confidence,
                None,
                None,
                (0.0, 0.0, 0.0),
                None,
                _placed(register, a)["obox"],
                stable_global_id(register.scan, "asset", a.object_id),
                None,
                (),
                None,
                0.0,
            )
        changes: dict[str, Any] = {"label": a.label, "confidence": round(a.confidence, 6)}
        if a.object_id not in known or _moved(a, base):
            changes.update(_placed(register, a))
        out.append(replace(r, **changes))
    counts = {
        "n_edits": corrected.n_edits,
        "assets_corrected": corrected.assets_corrected,
        "conflicts": len(corrected.conflicts),
    }
    return replace(register, assets=tuple(sorted(out, key=lambda x: x.id)), corrections=counts)
