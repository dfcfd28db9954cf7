"""The register as GeoJSON: one FeatureCollection per storey (``<storey>.geojson``).

Room polygons and asset footprints (the oriented box's footprint), counter-clockwise and
closed as RFC 7946 asks, in building-frame metres: the coordinates are not longitude and
latitude, which the collection's "note" member says (there is no "crs" member; RFC 7946 has
none). Assets with no storey go to ``unassigned.geojson``.

A re-scan's export (``changes`` from ``compare.ids.carry_forward_changes``) gives each asset
feature the properties ``change`` (its class), ``baseline_asset_id`` (null for added),
``displacement_m`` (a moved asset's [dx, dy, dz], building frame, metres; else null) and
``distance_m`` (its length; else null). Without a comparison the properties are absent."""

from __future__ import annotations

import json
from collections.abc import Iterable
from pathlib import Path
from typing import Any

import numpy as np

from splatscan.register.exports.changes import AssetChange, Changes
from splatscan.register.model import UNASSIGNED, Register, RegisteredAsset, Room

NOTE = ("coordinates are building-frame metres (x along the dominant wall, y left of it, z up from the lowest "
        "floor; docs/register.md), not WGS 84 longitude/latitude: there is no geographic CRS")


def _ring(points: Iterable[Iterable[float]]) -> list[list[float]]:
    """A closed counter-clockwise ring."""
    from shapely.geometry import Polygon
    from shapely.geometry.polygon import orient

    poly = orient(Polygon([(float(x), float(y)) for x, y in points]), sign=1.0)
    return [[round(x, 6), round(y, 6)] for x, y in poly.exterior.coords]


def room_feature(r: Room) -> dict[str, Any]:
    return {"type": "Feature", "id": r.id,
            "geometry": {"type": "Polygon", "coordinates": [_ring(r.polygon)]},
            "properties": {"kind": "room", "id": r.id, "name": r.name, "storey": r.storey,
                           "area_m2": r.area_m2, "height": r.height}}


def change_properties(c: AssetChange | None) -> dict[str, Any]:
    """The change properties of one asset's ``AssetChange`` (None: the comparison does not name it)."""
    if c is None:
        return {"change": None, "baseline_asset_id": None, "displacement_m": None, "distance_m": None}
    return {"change": c.change, "baseline_asset_id": c.baseline_asset_id,
            "displacement_m": list(c.displacement_m) if c.displacement_m is not None else None,
            "distance_m": c.distance_m}


def asset_feature(a: RegisteredAsset, changes: Changes | None = None) -> dict[str, Any]:
    length, width, height = a.obox.size
    extra = change_properties(changes.get(a.id)) if changes is not None else {}
    return {"type": "Feature", "id": a.id,
            "geometry": {"type": "Polygon", "coordinates": [_ring(np.asarray(a.obox.footprint()))]},
            "properties": {"kind": "asset", "id": a.id, "label": a.label, "storey": a.storey, "room": a.room,
                           "confidence": a.confidence, "z": a.obox.center[2], "base_z": a.obox.center[2] - height / 2,
                           "height": height, "length": length, "width": width, "yaw_deg": a.obox.yaw_deg,
                           "global_id": a.global_id, **extra}}


def geojson_collections(register: Register, changes: Changes | None = None) -> dict[str, dict[str, Any]]:
    """File stem (storey id, or "unassigned") -> FeatureCollection. ``changes``: {asset id:
    ``compare.ids.AssetChange``} of a re-scan, or None."""
    out: dict[str, dict[str, Any]] = {}
    groups: list[tuple[str, dict[str, Any] | None]] = [
        (s.id, {"id": s.id, "index": s.index, "elevation": s.elevation, "height": s.height}) for s in register.storeys]
    if any(a.storey is None for a in register.assets):
        groups.append((UNASSIGNED, None))
    for key, storey in groups:
        sid = None if storey is None else key
        features = [room_feature(r) for r in register.rooms if r.storey == sid]
        features += [asset_feature(a, changes) for a in register.assets if a.storey == sid]
        out[key] = {"type": "FeatureCollection", "name": key, "scan": register.scan, "storey": storey,
                    "note": NOTE, "features": features}
        if register.corrections is not None:  # a corrected result: how many assets inspectors corrected
            out[key]["corrections"] = register.corrections
    return out


def export_geojson(register: Register, result_dir: str | Path, out: str | Path,
                   changes: Changes | None = None) -> list[Path]:
    folder = Path(out)
    folder.mkdir(parents=True, exist_ok=True)
    paths = []
    for key, doc in geojson_collections(register, changes).items():
        path = folder / f"{key}.geojson"
        tmp = path.with_name(path.name + ".tmp")
        tmp.write_text(json.dumps(doc, indent=1))
        tmp.replace(path)
        paths.append(path)
    return paths
