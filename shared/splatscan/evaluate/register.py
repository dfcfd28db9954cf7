"""Register metrics against gt/rooms.json and gt/objects.json's placements (docs/register.md).

- room IoU: per storey, predicted and true room polygons are matched one to one (Hungarian on
  IoU, in the building frame: the true polygons are mapped through the register's
  ``building_from_world``); the mean is over true rooms, an unmatched true room scoring 0.
- right room / storey: of the assets matched to a true object by the association evaluation
  (pooled IoU > 0.5), the share whose room is the predicted room matched to the object's true
  room (both "no room" also counts as right) and whose storey is the true storey's match.
- oriented-box centre error: the distance between the asset's box centre and the true
  object's, in metres, over the matched assets (median and 90th percentile)."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np

from splatscan.errors import FormatError

RULE = __doc__.split("\n\n", 1)[1].strip()


def _gt(scan_root: Path):
    path = scan_root / "gt" / "rooms.json"
    if not path.is_file():
        return None, None
    try:
        rooms = json.loads(path.read_text())
        objects = json.loads((scan_root / "gt" / "objects.json").read_text())
    except (OSError, json.JSONDecodeError) as exc:
        raise FormatError(path, f"not readable ({exc})") from exc
    if rooms.get("format") != "splatscan-rooms/1":
        raise FormatError(path, f"format is {rooms.get('format')!r}", field="format", expected="'splatscan-rooms/1'")
    return rooms, {o["id"]: o for o in objects}


def _iou_matrix(pred, true) -> np.ndarray:
    out = np.zeros((len(true), len(pred)))
    for i, t in enumerate(true):
        for j, p in enumerate(pred):
            inter = t.intersection(p).area
            out[i, j] = inter / max(t.union(p).area, 1e-12)
    return out


def register_metrics(scan_root: str | Path, out_root: str | Path, matches: list) -> dict | None:
    """None when the scan has no gt/rooms.json or the result no register."""
    from scipy.optimize import linear_sum_assignment
    from shapely.geometry import Polygon

    from splatscan.register.model import has_register, read_register

    scan_root, out_root = Path(scan_root), Path(out_root)
    gt_rooms, gt_objects = _gt(scan_root)
    if gt_rooms is None or not has_register(out_root):
        return None
    reg = read_register(out_root)
    m = reg.frame.matrix
    # storeys: true elevation mapped into the building frame, matched to the nearest predicted
    storey_map: dict[str, str | None] = {}
    for s in gt_rooms["storeys"]:
        z_b = float((m[:3, :3] @ np.array([0.0, 0.0, s["elevation"]]) + m[:3, 3])[2])
        near = min(reg.storeys, key=lambda p: abs(p.elevation - z_b), default=None)
        storey_map[s["id"]] = near.id if near is not None and abs(near.elevation - z_b) < 0.5 else None

    def to_b(poly, elevation):
        xyz = np.array([[x, y, elevation] for x, y in poly], np.float64)
        return Polygon(reg.frame.to_building(xyz)[:, :2]).buffer(0)

    room_map: dict[int, str | None] = {}
    ious: list[float] = []
    per_room = []
    for s in gt_rooms["storeys"]:
        true = [r for r in gt_rooms["rooms"] if r["storey"] == s["id"]]
        pred = [r for r in reg.rooms if r.storey == storey_map[s["id"]]]
        tp = [to_b(r["polygon"], s["elevation"]) for r in true]
        pp = [Polygon(r.polygon).buffer(0) for r in pred]
        iou = _iou_matrix(pp, tp)
        best = {}
        if iou.size:
            rows, cols = linear_sum_assignment(-iou)
            best = {int(i): int(j) for i, j in zip(rows, cols, strict=False) if iou[i, j] > 0}
        for i, r in enumerate(true):
            j = best.get(i)
            room_map[r["id"]] = pred[j].id if j is not None else None
            v = float(iou[i, j]) if j is not None else 0.0
            ious.append(v)
            per_room.append({"true": r.get("name", r["id"]), "predicted": room_map[r["id"]], "iou": round(v, 4)})
    by_id = {a.id: a for a in reg.assets}
    right_room = right_storey = 0
    errors = []
    n = 0
    for g, p, v in matches:
        if v <= 0.5 or p not in by_id or g not in gt_objects or "obox" not in gt_objects[g]:
            continue
        a, o = by_id[p], gt_objects[g]
        n += 1
        want_room = room_map.get(o.get("room")) if o.get("room") is not None else None
        right_room += int(a.room == want_room)
        want_storey = storey_map.get(o.get("storey")) if o.get("storey") is not None else None
        right_storey += int(a.storey == want_storey)
        c_true = reg.frame.to_building(np.asarray([o["obox"]["center"]], np.float64))[0]
        errors.append(float(np.linalg.norm(np.asarray(a.obox.center) - c_true)) / reg.frame.scale)
    return {"rule": RULE, "n_true_rooms": len(ious), "n_predicted_rooms": len(reg.rooms),
            "room_iou_mean": round(float(np.mean(ious)), 4) if ious else None, "rooms": per_room,
            "n_true_storeys": len(gt_rooms["storeys"]), "n_predicted_storeys": len(reg.storeys),
            "matched_assets": n,
            "right_room": round(right_room / n, 4) if n else None,
            "right_storey": round(right_storey / n, 4) if n else None,
            "obox_center_error_m": {"median": round(float(np.median(errors)), 4) if errors else None,
                                    "p90": round(float(np.percentile(errors, 90)), 4) if errors else None}}
