"""Synthetic truth for the design check: gt/design.ifc and gt/design_deviations.json.

The as-designed model is made from the scene's true objects (gt/objects.json, gt/rooms.json)
in a design frame of its own (a rotation and an offset from the scan's world frame, as an
architect's project origin would be), written by the register's IFC writer, with planted
deviations:

- ``missing``: an element of a class the scene has, at a place the capture saw (gt depth: at
  least 3 views reach it and meet a surface at most 0.3 m beyond its back, the wall or ceiling
  it would be fixed to, not a doorway or the far side of a hall) 1.0 m or more from every true
  object, where nothing was installed; 3.5 m (farther than a displacement) from the objects of
  its class that no element takes at their place (the left-out and the displaced ones: their
  assets are free, and the check would rightly call the element that asset displaced), 1.5 m
  from the others (beyond the installed distance; their own elements take their assets);
  the surface goes on 0.3 m past the element's ends along one of its sides (not by a doorway);
- ``displaced``: a true object's element moved 1.2-2.5 m along its wall (its length axis),
  within its room, 1.2 m clear of other objects of its class, its box (grown by 0.1 m) clear of
  every other true object's (a design draws no desk on a table);
- ``other``: a true object's element with another of the scene's classes, one whose objects are
  about as long (within 2.5 times either way);
- ``extra``: a true object left out of the design (its asset is ``not_in_design``);
- ``unseen`` (optional): an element at a place no view reaches (``not_seen``).

Every other element is a true object, ``installed`` when the capture saw it (its pixels in at
least 3 views) and ``not_seen`` otherwise. Only seen objects without a parent (not a door's
window) are used for the planted changes. Deterministic in the seed."""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

import numpy as np

from splatscan.errors import InputError

TRUTH_FORMAT = "splatscan-design-deviations/1"
KINDS = ("missing", "displaced", "other", "extra", "unseen")
SEEN_VIEWS = 3
CLEARANCE_M = 1.0
SAME_CLASS_CLEARANCE_M = 3.5  # beyond the check's displaced_m: a missing element is not a displaced one
INSTALLED_CLEARANCE_M = 1.5  # beyond the check's installed distance from an object its own element takes
OTHER_SIZE_RATIO = 2.5  # an ``other`` element's class is one whose objects are about as long as the object's
BOX_CLEARANCE_M = 0.1  # a displaced element's designed box, grown by this, overlaps no other true object
WALL_BEHIND_M = 0.3  # a planted missing place has a surface (its wall, ceiling) at most this far behind
END_CLEARANCE_M = 0.3  # ... and that surface goes on this far past the element's ends
MISSING_CLASSES = ("fire extinguisher", "fire alarm", "exit sign", "lamp", "door")


def parse_design_spec(text: str) -> dict[str, int]:
    """``"missing=2,displaced=2,other=1,extra=2"`` -> counts (unnamed kinds 0)."""
    out = dict.fromkeys(KINDS, 0)
    for part in filter(None, (p.strip() for p in text.split(","))):
        key, sep, value = part.partition("=")
        if not sep or key.strip() not in KINDS:
            raise InputError(f"--design {text!r}: '{part}' is not KIND=N with KIND one of {', '.join(KINDS)}")
        try:
            n = int(value)
        except ValueError:
            raise InputError(f"--design {text!r}: '{value}' in '{part}' is not a whole number") from None
        if n < 0 or n > 50:
            raise InputError(f"--design {text!r}: {key.strip()}={n} is outside 0..50")
        out[key.strip()] = n
    return out


def _object_views(scan) -> dict[int, int]:
    """gt object id -> views whose true instances show it."""
    views: dict[int, int] = {}
    for v in scan.view_names:
        for m in scan.gt.instances(v).masks:
            if m.area >= 4:
                views[m.id] = views.get(m.id, 0) + 1
    return views


def _depth_views(scan, point: np.ndarray, max_range: float = 8.0, behind: float | None = None) -> int:
    """Views whose true depth reaches ``point`` (nothing more than 0.15 m in front of it) and,
    with ``behind``, meets a surface at most that far beyond it (the wall, floor or ceiling an
    element there would be fixed to, not a doorway or the far side of a hall)."""
    n = 0
    for cam in scan.cameras.values():
        uv, z = cam.project(point[None])
        u, v = uv[0]
        if not (np.isfinite(u) and 0 <= u < cam.width and 0 <= v < cam.height and 0.2 < z[0] < max_range):
            continue
        depth = scan.gt.depth(cam.name)
        if depth is None:
            continue
        d = depth[int(v), int(u)]
        n += bool(d >= z[0] - 0.15 and (behind is None or d <= z[0] + behind))
    return n


class _Planter:
    def __init__(self, scan, objects, rooms, rng) -> None:
        from shapely.geometry import Point, Polygon

        self.scan, self.objects, self.rng = scan, objects, rng
        self.point = Point
        self.rooms = {r["id"]: Polygon(r["polygon"]) for r in rooms["rooms"]}
        self.taken: list[np.ndarray] = []  # xyz of planted places
        self.free_ids: set[int] = set()  # left out of the design, or displaced: no element at their place

    def clear_of_objects(self, xyz, clearance=CLEARANCE_M) -> bool:
        pts = [np.asarray(o["obox"]["center"]) for o in self.objects] + self.taken
        return all(np.linalg.norm(xyz[:2] - p[:2]) >= clearance or abs(xyz[2] - p[2]) > 1.5 for p in pts)

    def in_room(self, xyz, room) -> bool:
        poly = self.rooms.get(room)
        return poly is not None and poly.buffer(-0.05).contains(self.point(xyz[0], xyz[1]))

    def same_class_clear(self, xyz, label: str, clearance: float, but=None, only=None) -> bool:
        """No object of ``label`` (of the ids ``only``, when given) within ``clearance``."""
        return all(np.linalg.norm(xyz - np.asarray(o["obox"]["center"])) > clearance
                   for o in self.objects if o["label"] == label and o is not but and (only is None or o["id"] in only))

    def missing_clear(self, xyz, label: str) -> bool:
        """A planted missing place: ``SAME_CLASS_CLEARANCE_M`` from the objects of its class whose
        asset no element takes at their place (the ones left out of the design, and the displaced
        ones), else the check would rightly call it that asset, displaced; ``INSTALLED_CLEARANCE_M``
        from the others (their own elements take their assets first)."""
        return (self.same_class_clear(xyz, label, INSTALLED_CLEARANCE_M)
                and self.same_class_clear(xyz, label, SAME_CLASS_CLEARANCE_M, only=self.free_ids))

    @staticmethod
    def _footprint(center, size, yaw, grow):
        """The box's footprint, each side pushed out by ``grow``, as a shapely polygon."""
        from shapely.geometry import Polygon

        from splatscan.register.model import OrientedBox

        grown = (float(size[0]) + 2 * grow, float(size[1]) + 2 * grow, float(size[2]))
        return Polygon(OrientedBox(tuple(center), grown, yaw).footprint())

    def box_clear(self, obox: dict, xyz, but=None, margin: float = BOX_CLEARANCE_M) -> bool:
        """An element of ``obox``'s size and yaw at ``xyz``, grown by ``margin``, overlaps no other
        true object's box (footprints intersecting where their heights overlap): a design does not
        draw a desk on a table, or a chair into a cupboard."""
        size, z = obox["size"], float(xyz[2])
        mine = self._footprint(xyz, size, obox["yaw_deg"], margin)
        for o in self.objects:
            if o is but:
                continue
            b = o["obox"]
            if abs(z - b["center"][2]) >= (size[2] + b["size"][2]) / 2:
                continue
            if mine.intersects(self._footprint(b["center"], b["size"], b["yaw_deg"], 0.0)):
                return False
        return True

    def resting_on(self, obj) -> dict | None:
        """The object ``obj`` stands on (a desk under a mug: its top at ``obj``'s bottom, its
        footprint holding ``obj``'s centre), or None (on the floor, or fixed to a wall)."""
        return self.support_at(np.asarray(obj["obox"]["center"], float), obj)

    def support_at(self, xyz, obj) -> dict | None:
        bottom = float(xyz[2]) - 0.5 * float(obj["obox"]["size"][2])
        for o in self.objects:
            b = o["obox"]
            top = b["center"][2] + 0.5 * b["size"][2]
            if o is obj or abs(top - bottom) > 0.03:
                continue
            if self._footprint(b["center"], b["size"], b["yaw_deg"], 0.0).contains(self.point(xyz[0], xyz[1])):
                return o
        return None

    def displaced_place(self, obj) -> np.ndarray | None:
        """1.2-2.5 m along the object's own wall (its length axis), as built off the drawing, at a
        place no other object stands in (``box_clear``); a thing standing on furniture (a mug on
        a desk) onto furniture of the same height, not into mid-air."""
        c = np.asarray(obj["obox"]["center"], float)
        a = np.radians(obj["obox"]["yaw_deg"])
        along = np.array([np.cos(a), np.sin(a), 0.0])
        for _ in range(40):
            p = c + self.rng.choice([-1, 1]) * self.rng.uniform(1.2, 2.5) * along
            if (self.in_room(p, obj.get("room")) and self.same_class_clear(p, obj["label"], 1.2, but=obj)
                    and all(np.linalg.norm(p - q) > 1.2 for q in self.taken)
                    and self.box_clear(obj["obox"], p, but=obj)
                    and (self.resting_on(obj) is None or self.support_at(p, obj) is not None)):
                self.taken.append(p)
                return p
        return None

    def wall_point(self, template) -> np.ndarray | None:
        from shapely.geometry.polygon import orient

        poly = self.rooms.get(template.get("room"))
        if poly is None:
            return None
        ring = np.asarray(orient(poly).exterior.coords)  # counter-clockwise: the inside is on the left
        i = int(self.rng.integers(len(ring) - 1))
        a, b = ring[i], ring[i + 1]
        edge = b - a
        if np.linalg.norm(edge) < 0.5:
            return None
        inward = np.array([-edge[1], edge[0]]) / np.linalg.norm(edge)
        xy = a + self.rng.uniform(0.1, 0.9) * edge + inward * (template["obox"]["size"][1] / 2 + 0.01)
        return np.array([*xy, template["obox"]["center"][2]])

    def empty_place(self, template, want_seen: bool) -> np.ndarray | None:
        c = np.asarray(template["obox"]["center"], float)
        a = np.radians(template["obox"]["yaw_deg"])
        along = np.array([np.cos(a), np.sin(a), 0.0])
        for k in range(200):
            if want_seen and k % 2:  # on a wall of the template's room, at the template's height
                p = self.wall_point(template)
                if p is None:
                    continue
            elif want_seen:  # along the same wall as the template
                p = c + self.rng.choice([-1, 1]) * self.rng.uniform(1.5, 6.0) * along
            else:
                p = c + np.array([*self.rng.uniform(-8, 8, 2), 0.0])
            if not self.clear_of_objects(p):
                continue
            if not (self.missing_clear(p, template["label"]) if want_seen
                    else self.same_class_clear(p, template["label"], SAME_CLASS_CLEARANCE_M)):
                continue
            if want_seen and not self.in_room(p, template.get("room")):
                continue
            behind = 0.5 * float(template["obox"]["size"][1]) + WALL_BEHIND_M if want_seen else None
            seen = _depth_views(self.scan, p, behind=behind)
            if want_seen and seen >= SEEN_VIEWS:
                # the surface goes on past the element's ends along one of its sides at least (the
                # other may run into the wall it hangs on): not by a doorway or a wall's end, whose
                # reveal makes the place no one bare surface (the check rightly reads such a place
                # unverified: docs/design-check.md, Limits)
                size = template["obox"]["size"]
                across = np.array([-along[1], along[0], 0.0])
                reach = [(0.5 * float(size[k]) + END_CLEARANCE_M) * axis for k, axis in ((0, along), (1, across))]
                seen = min(seen, max(min(_depth_views(self.scan, p + s * r, behind=behind) for s in (-1, 1))
                                     for r in reach))
            if (seen >= SEEN_VIEWS) if want_seen else seen == 0:
                self.taken.append(p)
                return p
        return None


def _plant(scan, objects, rooms, spec, rng) -> tuple[list[dict], list[dict], dict]:
    """(design entries: {label, obox, storey, room, truth, object_id}, extra objects, placed counts)."""
    views = _object_views(scan)
    seen = {o["id"] for o in objects if views.get(o["id"], 0) >= SEEN_VIEWS}
    usable = [o for o in objects if o["id"] in seen and o.get("parent") is None]
    order = [usable[i] for i in rng.permutation(len(usable))]
    planter = _Planter(scan, objects, rooms, rng)
    plan: dict[int, tuple[str, Any]] = {}  # object id -> (what, its new centre / its other class / None)
    counts = dict.fromkeys(KINDS, 0)
    classes = sorted({o["label"] for o in objects})
    lengths = {c: float(np.median([o["obox"]["size"][0] for o in objects if o["label"] == c])) for c in classes}
    for kind in ("extra", "displaced", "other"):
        for o in order:
            if counts[kind] >= spec[kind]:
                break
            if o["id"] in plan:
                continue
            if kind == "displaced":
                p = planter.displaced_place(o)
                if p is None:
                    continue
                plan[o["id"]] = ("displaced", p)
                planter.free_ids.add(o["id"])
            elif kind == "other":
                others = [c for c in classes if c != o["label"] and c != "window"
                          and _similar_size(o, lengths.get(c, 0.0))]
                if not others:
                    continue
                plan[o["id"]] = ("other_type", others[rng.integers(len(others))])
            else:
                plan[o["id"]] = ("extra", None)
                planter.free_ids.add(o["id"])
            counts[kind] += 1
    entries, extra = [], []
    what: str | None
    value: Any
    for o in objects:
        what, value = plan.get(o["id"], (None, None))
        entry = {"label": o["label"], "obox": dict(o["obox"]), "storey": o.get("storey"), "room": o.get("room"),
                 "object_id": o["id"], "truth": "installed" if o["id"] in seen else "not_seen"}
        if what == "extra":
            extra.append({"object_id": o["id"], "class": o["label"]})
            continue
        if what == "displaced":
            entry["obox"]["center"] = [float(v) for v in value]
            entry["planted"] = True
            entry["truth"], entry["offset_m"] = "displaced", round(float(np.linalg.norm(
                value - np.asarray(o["obox"]["center"]))), 3)
        elif what == "other_type":
            entry["label"], entry["truth"], entry["true_class"] = value, "other_type", o["label"]
            entry["planted"] = True
        entries.append(entry)
    templates = [o for o in usable if o["label"] in MISSING_CLASSES] or usable
    for kind, truth in (("missing", "missing"), ("unseen", "not_seen")):
        for _ in range(spec[kind] * 8):
            if counts[kind] >= spec[kind] or not templates:
                break
            t = templates[rng.integers(len(templates))]
            p = planter.empty_place(t, want_seen=kind == "missing")
            if p is None:
                continue
            entries.append({"label": t["label"], "obox": {**t["obox"], "center": [float(v) for v in p]},
                            "storey": t.get("storey"), "room": t.get("room") if kind == "missing" else None,
                            "object_id": None, "truth": truth, "planted": True})
            counts[kind] += 1
    return entries, extra, counts


def _similar_size(obj: dict, class_length: float) -> bool:
    """A class whose objects are about as long as ``obj`` (within ``OTHER_SIZE_RATIO`` either way):
    a design may give a place the wrong type, not a desk the size of a keyboard."""
    length = float(obj["obox"]["size"][0])
    return class_length > 0 and max(length, class_length) <= OTHER_SIZE_RATIO * min(length, class_length)


def design_frame(rng) -> np.ndarray:
    """design_from_world: a rotation about z and a horizontal offset (a project origin)."""
    a = rng.uniform(-np.pi, np.pi)
    m = np.eye(4)
    m[:2, :2] = [[np.cos(a), -np.sin(a)], [np.sin(a), np.cos(a)]]
    m[:2, 3] = rng.uniform(-40, 40, 2)
    return m


def _xy(p: np.ndarray) -> tuple[float, float]:
    return float(p[0]), float(p[1])


def _xyz(p: np.ndarray) -> tuple[float, float, float]:
    x, y, z = (float(v) for v in p)
    return x, y, z


def _register(scan_name: str, entries, rooms, m: np.ndarray):
    from shapely.geometry import Polygon

    from splatscan.register.ids import stable_global_id
    from splatscan.register.model import Frame, OrientedBox, Register, RegisteredAsset, Room, Storey

    yaw = np.degrees(np.arctan2(m[1, 0], m[0, 0]))
    to_d = lambda p: (m[:3, :3] @ np.asarray(p, float) + m[:3, 3])  # noqa: E731
    storeys = tuple(Storey(s["id"], s["index"], float(s["elevation"]), float(s["height"])) for s in rooms["storeys"])
    height = {s.id: s.height for s in storeys}
    room_list = []
    for r in rooms["rooms"]:
        poly = [_xy(to_d([x, y, 0.0])) for x, y in r["polygon"]]
        room_list.append(Room(f"R{r['id']}", r["storey"], r.get("name") or f"R{r['id']}", tuple(poly),
                              float(Polygon(poly).area), height.get(r["storey"], 2.5)))
    assets = []
    for k, e in enumerate(entries, start=1):
        c = _xyz(to_d(e["obox"]["center"]))
        length, width, tall = e["obox"]["size"]
        box = OrientedBox(c, (length, width, tall), float((e["obox"]["yaw_deg"] + yaw) % 180.0))
        e["global_id"] = stable_global_id(scan_name, "design-element", k)
        assets.append(RegisteredAsset(k, e["label"], 1.0, e.get("storey"), f"R{e['room']}" if e.get("room") else None,
                                      c, None, box, e["global_id"], None))
    frame = Frame(tuple(map(tuple, np.eye(4))), 1.0, "synthetic-metres", (0.0, 0.0, 1.0), 0, 0.0)
    return Register(f"{scan_name}-design", frame, storeys, tuple(room_list), tuple(assets))


def write_design_truth(scan_root: str | Path, spec: dict[str, int], seed: int) -> dict:
    """Write gt/design.ifc and gt/design_deviations.json into a synthetic scan; returns counts."""
    from splatscan.register.exports.ifc import build_ifc
    from splatscan.scene import ScanDir

    scan = ScanDir(scan_root)
    gt = scan.root / "gt"
    objects = json.loads((gt / "objects.json").read_text())
    rooms = json.loads((gt / "rooms.json").read_text())
    rng = np.random.default_rng([int(seed), 1729])
    m = design_frame(rng)
    entries, extra, counts = _plant(scan, objects, rooms, spec, rng)
    f = build_ifc(_register(scan.name, entries, rooms, m))
    for el in f.by_type("IfcElement"):
        el.Name = f"{(el.Description or '').title()}:{el.Tag}"  # as a BIM library names its families
    f.header.file_name.name = "design.ifc"
    f.write(str(gt / "design.ifc"))
    records = [{"global_id": e["global_id"], "class": e["label"], "status": e["truth"],
                "object_id": e["object_id"], **{k: e[k] for k in ("offset_m", "true_class") if k in e},
                "planted": bool(e.get("planted"))}
               for e in entries]
    doc = {"format": TRUTH_FORMAT, "design": "design.ifc", "seed": int(seed), "requested": spec, "planted": counts,
           "design_from_world": np.round(m, 9).tolist(), "elements": records, "extra_objects": extra}
    (gt / "design_deviations.json").write_text(json.dumps(doc, indent=1))
    return {"elements": len(records), "planted": counts, "extra_objects": len(extra)}
