"""The register as GeoJSON: one FeatureCollection per storey (``<storey>.geojson``).

Room polygons and asset footprints (the oriented box's footprint), counter-clockwise and
closed as RFC 7946 asks, in building-frame metres: the coordinates are not longitude and
latitude, which the collection's "note" member says (there is no "crs" member; RFC 7946 has
none). Assets with no storey go to ``unassigned.geojson``."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np

from splatscan.register.model import UNASSIGNED, Register, RegisteredAsset, Room

NOTE = ("coordinates are building-frame metres (x along the dominant wall, y left of it, z up from the lowest "
        "floor; docs/register.md), not WGS 84 longitude/latitude: there is no geographic CRS")


def _ring(points) -> list[list[float]]:
    """A closed counter-clockwise ring."""
    from shapely.geometry import Polygon
    from shapely.geometry.polygon import orient

    poly = orient(Polygon([(float(x), float(y)) for x, y in points]), sign=1.0)
    return [[round(x, 6), round(y, 6)] for x, y in poly.exterior.coords]


def room_feature(r: Room) -> dict:
    return {"type": "Feature", "id": r.id,
            "geometry": {"type": "Polygon", "coordinates": [_ring(r.polygon)]},
            "properties": {"kind": "room", "id": r.id, "name": r.name, "storey": r.storey,
                           "area_m2": r.area_m2, "height": r.height}}


def asset_feature(a: RegisteredAsset) -> dict:
    length, width, height = a.obox.size
    return {"type": "Feature", "id": a.id,
            "geometry": {"type": "Polygon", "coordinates": [_ring(np.asarray(a.obox.footprint()))]},
            "properties": {"kind": "asset", "id": a.id, "label": a.label, "storey": a.storey, "room": a.room,
                           "confidence": a.confidence, "z": a.obox.center[2], "base_z": a.obox.center[2] - height / 2,
                           "height": height, "length": length, "width": width, "yaw_deg": a.obox.yaw_deg,
                           "global_id": a.global_id}}


def geojson_collections(register: Register) -> dict[str, dict]:
    """File stem (storey id, or "unassigned") -> FeatureCollection."""
    out: dict[str, dict] = {}
    groups = [(s.id, {"id": s.id, "index": s.index, "elevation": s.elevation, "height": s.height})
              for s in register.storeys]
    if any(a.storey is None for a in register.assets):
        groups.append((UNASSIGNED, None))
    for key, storey in groups:
        sid = None if storey is None else key
        features = [room_feature(r) for r in register.rooms if r.storey == sid]
        features += [asset_feature(a) for a in register.assets if a.storey == sid]
        out[key] = {"type": "FeatureCollection", "name": key, "scan": register.scan, "storey": storey,
                    "note": NOTE, "features": features}
    return out


def export_geojson(register: Register, result_dir: str | Path, out: str | Path) -> list[Path]:
    folder = Path(out)
    folder.mkdir(parents=True, exist_ok=True)
    paths = []
    for key, doc in geojson_collections(register).items():
        path = folder / f"{key}.geojson"
        tmp = path.with_name(path.name + ".tmp")
        tmp.write_text(json.dumps(doc, indent=1))
        tmp.replace(path)
        paths.append(path)
    return paths
