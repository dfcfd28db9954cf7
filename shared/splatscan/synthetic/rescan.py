"""Synthetic re-scans: the same building captured again, with known changes (docs/rescans.md).

``plan_rescan(base_meta, changes, seed)`` rebuilds the base scan's building exactly (the same
layout random stream as ``build_scene``), applies the requested changes to its objects, flies a
new trajectory (the opposite direction, another start along the path, another height and speed)
and draws the random similarity transform that the new reconstruction's world frame gets (as a
fresh SfM run would give: a rotation about any axis, a scale in [0.8, 1.25], a translation).
``generate_scan(..., rescan=plan)`` then renders and writes it like any synthetic scan, with the
Gaussians and the cameras in the new frame (``splatscan.scene.transform``) and
``gt/changes.json`` naming both scans' true object ids.

Changes (objects nested in another, like a window in a door, move and go with their parent):

- ``moved``: along its wall (wall objects), along the ceiling (ceiling lamps) or across the floor
  (free-standing objects), 0.6 to 2.0 m, to a spot that is free, still against the same wall /
  floor / ceiling, 10 cm clear of other objects and of the new camera path. Only objects that
  touch no other object move (a desk carrying a monitor stays).
- ``moved_room``: a move to another room (ground truth class ``moved``, ``move: "room"`` with
  ``from_room`` / ``to_room``): against the same kind of support (a wall facing the same way, the
  floor, the ceiling) next to an object of that kind in another room, wall objects at their own
  mounting height; only in buildings with more than one room (else listed as not placed).
- ``removed``: the object and what is nested in it are gone.
- ``added``: a new object of a class of the scene's list (a copy of an existing object of that
  class, so the model matches the building's) at a free spot against a wall / floor / ceiling.
- ``swapped``: an object replaced by one of another class at the same place (against the same
  support, centred on the old one); the new object gets a new id.

Ids: unchanged and moved objects keep the base's ids; new objects (added, swapped-in) get ids
above the base's largest.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field, replace

import numpy as np
from scipy.spatial.transform import Rotation

from splatscan.errors import InputError

CHANGES_GT_FORMAT = "splatscan-changes-gt/1"
CHANGE_KINDS = ("moved", "moved_room", "removed", "added", "swapped")
SUPPORT_PROBE = 0.03  # metres beyond a face where the support (wall, floor, ceiling) must be
CLEARANCE = 0.10  # metres between a changed object and any other object
CAMERA_CLEARANCE = 0.35  # metres between a changed object and the new camera path


def parse_changes(text: str | None) -> dict[str, int]:
    """``"moved=2,moved_room=1,removed=1,added=1,swapped=1"`` -> counts (missing kinds are 0;
    ``moved_room``: moves to another room of the building, recorded as ``moved``)."""
    out = {k: 0 for k in CHANGE_KINDS}
    if not text:
        return out
    for part in str(text).split(","):
        part = part.strip()
        if not part:
            continue
        if "=" not in part:
            raise InputError(f"--changes: '{part}' is not KIND=N (kinds: {', '.join(CHANGE_KINDS)})")
        k, v = (s.strip() for s in part.split("=", 1))
        if k not in CHANGE_KINDS:
            raise InputError(f"--changes: unknown kind '{k}' (kinds: {', '.join(CHANGE_KINDS)})")
        try:
            n = int(v)
        except ValueError:
            raise InputError(f"--changes: '{k}={v}' needs a whole number") from None
        if n < 0:
            raise InputError(f"--changes: '{k}={v}' must not be negative")
        out[k] = n
    return out


@dataclass
class RescanPlan:
    scene: object  # SyntheticScene (world frame = the base scan's world frame)
    frame_scale: float  # x_new = s·R·x_base + t (the frame the new reconstruction gets)
    frame_R: np.ndarray
    frame_t: np.ndarray
    base_name: str
    base_meta: dict
    seed: int
    requested: dict
    records: list = field(default_factory=list)  # gt change records
    trajectory: dict = field(default_factory=dict)

    def new_from_base(self, p: np.ndarray) -> np.ndarray:
        return np.asarray(p, np.float64) @ (self.frame_scale * self.frame_R).T + self.frame_t

    def transform_doc(self) -> dict:
        """base_from_new (x_base = s·R·x_new + t), as OUT/changes.json writes it, and its inverse."""
        s, R, t = self.frame_scale, self.frame_R, self.frame_t
        inv_s, inv_R = 1.0 / s, R.T
        inv_t = -inv_s * (R.T @ t)
        return {"R": inv_R.tolist(), "t": inv_t.tolist(), "s": inv_s,
                "new_from_base": {"R": R.tolist(), "t": t.tolist(), "s": s},
                "convention": "x_base = s·R·x_new + t; new_from_base: x_new = s·R·x_base + t"}

    def changes_doc(self) -> dict:
        return {"format": CHANGES_GT_FORMAT, "base_scan": self.base_name, "base": self.base_meta,
                "seed": self.seed, "requested": self.requested, "transform": self.transform_doc(),
                "trajectory": self.trajectory, "changes": self.records,
                "conventions": {"ids": "base_id: gt/objects.json id of the base scan; new_id: of this scan",
                                "displacement_m": "new centre - base centre, base world frame, metres",
                                "swapped": "the object at base_id was replaced by new_id of another class"}}


# --------------------------------------------------------------------------------------------- geometry
class _World:
    """The builder's primitives and objects, editable: remove, translate, copy groups."""

    def __init__(self, builder, plan) -> None:
        self.b = builder
        self.plan = plan
        prims, prim_obj, prim_mat, mats = builder.arrays()
        self.prims = prims.copy()
        self.prim_obj = prim_obj.copy()
        self.prim_mat = prim_mat.copy()
        self.mats = mats
        self.alive = np.ones(len(prims), bool)
        self.objects = {o.id: {"label": o.label, "parent": o.parent, "prims": list(o.prims)} for o in builder.objects}
        self.children: dict[int, list[int]] = {}
        for oid, o in self.objects.items():
            if o["parent"] is not None:
                self.children.setdefault(o["parent"], []).append(oid)
        self.next_id = max(self.objects) + 1 if self.objects else 1
        z = prims[:, [3, 6]]
        self.floor_z = float(getattr(plan, "z0", 0.0))
        self.ceiling_z = self.floor_z + float(plan.height)
        del z

    def group(self, oid: int) -> list[int]:
        out = [oid]
        for c in self.children.get(oid, []):
            out += self.group(c)
        return out

    def group_prims(self, oid: int) -> np.ndarray:
        return np.array([p for o in self.group(oid) for p in self.objects[o]["prims"]], np.int64)

    def box(self, prim_idx) -> tuple[np.ndarray, np.ndarray]:
        rows = self.prims[prim_idx]
        return rows[:, 1:4].min(axis=0), rows[:, 4:7].max(axis=0)

    def top_level(self) -> list[int]:
        return [oid for oid, o in self.objects.items() if o["parent"] is None]

    def _solid(self, pts: np.ndarray) -> np.ndarray:
        """True where a point is inside structure: a wall, below the floor, above the ceiling."""
        free = self.plan.is_free(pts)
        return ~free

    def support(self, lo, hi) -> tuple:
        """The faces backed by structure, as sorted (axis, side) pairs (side 0: the low face);
        empty when none is (a free-floating object is never changed)."""
        out = []
        for axis, side in ((0, 0), (0, 1), (1, 0), (1, 1), (2, 0), (2, 1)):
            a, b = [k for k in range(3) if k != axis]
            uu, vv = np.meshgrid(np.linspace(0.2, 0.8, 3), np.linspace(0.2, 0.8, 3), indexing="ij")
            pts = np.empty((9, 3))
            pts[:, a] = lo[a] + uu.ravel() * (hi[a] - lo[a])
            pts[:, b] = lo[b] + vv.ravel() * (hi[b] - lo[b])
            pts[:, axis] = (lo[axis] - SUPPORT_PROBE) if side == 0 else (hi[axis] + SUPPORT_PROBE)
            if self._solid(pts).all():
                out.append((axis, side))
        return tuple(out)

    def touches_other(self, oid: int) -> bool:
        mine = set(self.group(oid))
        lo, hi = self.box(self.group_prims(oid))
        lo, hi = lo - 0.02, hi + 0.02
        for other, o in self.objects.items():
            if other in mine or not o["prims"]:
                continue
            olo, ohi = self.box(np.array(o["prims"]))
            if np.all(olo < hi) and np.all(ohi > lo):
                return True
        return False

    def valid_spot(self, lo, hi, support, skip_prims: np.ndarray, cameras: np.ndarray) -> bool:
        """The box [lo, hi] is in free space, backed by ``support``, clear of every other primitive
        (structure only has to not overlap; objects by CLEARANCE) and of the camera path."""
        shrink = 0.01
        g = np.stack(np.meshgrid(*[np.linspace(lo[k] + shrink, hi[k] - shrink, 4) for k in range(3)],
                                 indexing="ij"), axis=-1).reshape(-1, 3)
        if not self.plan.is_free(g).all():
            return False
        if self.support(lo, hi) != support:
            return False
        mask = self.alive.copy()
        mask[skip_prims] = False
        rows = self.prims[mask]
        objs = self.prim_obj[mask]
        pad = np.where(objs >= 1, CLEARANCE, -0.005)[:, None]
        olo, ohi = rows[:, 1:4] - pad, rows[:, 4:7] + pad
        if np.any(np.all(olo < hi, axis=1) & np.all(ohi > lo, axis=1)):
            return False
        if len(cameras):
            d = np.linalg.norm(np.maximum(np.maximum(lo - cameras, cameras - hi), 0.0), axis=1)
            if d.min() < CAMERA_CLEARANCE:
                return False
        return True

    def remove(self, oid: int) -> list[int]:
        gone = self.group(oid)
        for o in gone:
            self.alive[self.objects[o]["prims"]] = False
            del self.objects[o]
            self.children.pop(o, None)
        for kids in self.children.values():
            kids[:] = [k for k in kids if k not in gone]
        return gone

    def translate(self, oid: int, d: np.ndarray) -> None:
        idx = self.group_prims(oid)
        self.prims[idx, 1:4] += d
        self.prims[idx, 4:7] += d

    def copy(self, oid: int, d: np.ndarray) -> dict[int, int]:
        """Copy a group shifted by ``d``: {old id: new id}."""
        mapping: dict[int, int] = {}
        for o in self.group(oid):
            mapping[o] = self.next_id
            self.next_id += 1
        for o in self.group(oid):
            src = self.objects[o]
            new_idx = []
            for p in src["prims"]:
                row = self.prims[p].copy()
                row[1:4] += d
                row[4:7] += d
                self.prims = np.vstack([self.prims, row[None]])
                self.prim_obj = np.r_[self.prim_obj, mapping[o]]
                self.prim_mat = np.r_[self.prim_mat, self.prim_mat[p]]
                self.alive = np.r_[self.alive, True]
                new_idx.append(len(self.prims) - 1)
            parent = mapping.get(src["parent"]) if src["parent"] is not None else None
            self.objects[mapping[o]] = {"label": src["label"], "parent": parent, "prims": new_idx}
            if parent is not None:
                self.children.setdefault(parent, []).append(mapping[o])
        return mapping

    def centre(self, oid: int) -> np.ndarray:
        lo, hi = self.box(np.array(self.objects[oid]["prims"]))
        return 0.5 * (lo + hi)

    def finish(self):
        """(prims, prim_obj, prim_mat, mats, objects [SceneObject]) with removed primitives dropped."""
        from splatscan.synthetic.builder import SceneObject

        keep = np.flatnonzero(self.alive)
        remap = -np.ones(len(self.alive), np.int64)
        remap[keep] = np.arange(len(keep))
        objs = [SceneObject(oid, o["label"], o["parent"], [int(remap[p]) for p in o["prims"]])
                for oid, o in sorted(self.objects.items())]
        return self.prims[keep], self.prim_obj[keep], self.prim_mat[keep], self.mats, objs


def _tangents(support) -> list[np.ndarray]:
    """Directions an object may slide in without leaving its supports: horizontal axes that no
    support face is across (a wall object slides along its wall; a floor object anywhere)."""
    fixed = {axis for axis, _ in support}
    return [np.eye(3)[k] for k in (0, 1) if k not in fixed]


def _try_shift(w: _World, oid: int, rng, cameras, lo_m: float, hi_m: float, skip=None, tries: int = 60):
    idx = w.group_prims(oid)
    lo, hi = w.box(idx)
    sup = w.support(lo, hi)
    tans = _tangents(sup)
    if not sup or not tans:
        return None
    skip = idx if skip is None else skip
    for _ in range(tries):
        if len(tans) == 2:
            ang = rng.uniform(0, 2 * np.pi)
            direction = np.cos(ang) * tans[0] + np.sin(ang) * tans[1]
        else:
            direction = tans[0] * rng.choice([-1.0, 1.0])
        d = direction * rng.uniform(lo_m, hi_m)
        if w.valid_spot(lo + d, hi + d, sup, skip, cameras):
            return d
    return None


def _room_index(rooms) -> Callable[[np.ndarray], str | None]:
    """``room_of(xyz)``: the name of the gt room whose free rectangles hold the point, else None."""
    def room_of(p):
        for _, name, rects in rooms:
            for x0, y0, x1, y1 in rects:
                if x0 <= p[0] <= x1 and y0 <= p[1] <= y1:
                    return name
        return None
    return room_of


def _try_relocate(w: _World, oid: int, rng, cameras, room_of, anchors_max: int = 40, tries: int = 6):
    """A displacement taking ``oid`` to another room: next to an object of that room with the same
    support (its backed faces put on that object's, 0.4 to 2.5 m beside it along the free axes; a
    wall object keeps its height), at a valid spot. None when no such spot exists."""
    idx = w.group_prims(oid)
    lo, hi = w.box(idx)
    sup = w.support(lo, hi)
    home = room_of(0.5 * (lo + hi))
    if not sup or home is None:
        return None
    backed = dict(sup)
    tans = _tangents(sup)
    anchors = []
    for a in w.top_level():
        if a == oid:
            continue
        alo, ahi = w.box(w.group_prims(a))
        room = room_of(0.5 * (alo + ahi))
        if room is not None and room != home and w.support(alo, ahi) == sup:
            anchors.append((a, alo, ahi, room))
    order = rng.permutation(len(anchors))[:anchors_max]
    for k in order:
        a, alo, ahi, room = anchors[int(k)]
        for _ in range(tries):
            d = np.zeros(3)
            for ax in range(3):
                if ax in backed:
                    d[ax] = (alo[ax] - lo[ax]) if backed[ax] == 0 else (ahi[ax] - hi[ax])
                elif ax != 2:
                    d[ax] = 0.5 * (alo[ax] + ahi[ax]) - 0.5 * (lo[ax] + hi[ax])
            if tans:
                if len(tans) == 2:
                    ang = rng.uniform(0, 2 * np.pi)
                    direction = np.cos(ang) * tans[0] + np.sin(ang) * tans[1]
                else:
                    direction = tans[0] * rng.choice([-1.0, 1.0])
                d = d + direction * rng.uniform(0.4, 2.5)
            if room_of(0.5 * (lo + hi) + d) == room and w.valid_spot(lo + d, hi + d, sup, idx, cameras):
                return d, home, room
    return None


# --------------------------------------------------------------------------------------------- planning
def _build_layout(preset: str, size: str, seed: int):
    """The base scan's layout, from the same random stream as ``build_scene``, and that stream
    (positioned where build_scene makes its trajectory)."""
    from splatscan.synthetic.buildings import offices_layout, storeys_layout
    from splatscan.synthetic.layouts import CORRIDOR_CLASSES, OFFICE_CLASSES, corridor_layout, office_layout
    from splatscan.synthetic.scenes import PRESET_STREAM, PRESETS, SIZES
    from splatscan.synthetic.trajectory import TrajectoryConfig

    if preset not in PRESETS or size not in SIZES:
        raise InputError(f"base scan: preset '{preset}' / size '{size}' is not a synthetic preset")
    spec = SIZES[size]
    n_frames = spec.frames[preset]
    rng = np.random.default_rng([int(seed), PRESET_STREAM[preset]])
    length = TrajectoryConfig().step * (n_frames - 1)
    if preset == "corridor":
        layout, classes = corridor_layout(length, rng), CORRIDOR_CLASSES
    elif preset == "office":
        layout, classes = office_layout(length, rng), OFFICE_CLASSES
    elif preset == "offices":
        layout, classes = offices_layout(rng), OFFICE_CLASSES
    else:
        layout, classes = storeys_layout(rng), OFFICE_CLASSES
    return layout, list(classes), spec, n_frames


def read_base_meta(base_scan) -> tuple[str, dict]:
    """(scan name, its synthetic metadata) of a synthetic base scan; refuses anything else."""
    from splatscan.scene import ScanDir

    try:
        scan = ScanDir(base_scan)
        meta = dict((scan.meta.extra or {}).get("synthetic") or {})
        name = scan.name
    except InputError:
        raise
    except Exception as exc:  # FormatError and friends carry their own message
        raise InputError(f"--rescan-of {base_scan}: not a readable scan ({exc})") from exc
    if not meta or "preset" not in meta:
        raise InputError(f"--rescan-of {base_scan}: not a synthetic scan (scan.json has no 'synthetic' block); "
                         "only synthetic scans can be re-captured")
    if meta.get("rescan_of"):
        meta = dict(meta["rescan_of"])  # a re-scan of a re-scan: the same building
    return name, meta


def plan_rescan(base_scan, changes: dict[str, int], seed: int) -> RescanPlan:
    base_name, meta = read_base_meta(base_scan)
    preset, size, base_seed = meta["preset"], meta["size"], int(meta["seed"])
    layout, classes, spec, n_frames = _build_layout(preset, size, base_seed)
    rng = np.random.default_rng([int(seed), 4242, base_seed])
    frames, cfg, offset = _new_flight(layout, preset, n_frames, rng)
    cam_pos = np.array([f.position for f in frames])

    w = _World(layout.builder, layout.plan)
    made = _Changes(w, rng, cam_pos)
    shortfall = made.apply(changes, layout.rooms)
    scene = _rescan_scene(w, layout, preset, spec, base_seed, classes, frames)
    # the new reconstruction's frame: any rotation, a scale in [0.8, 1.25], a translation
    frng = np.random.default_rng([int(seed), 4243, base_seed])
    R = Rotation.random(random_state=frng).as_matrix()
    s = float(np.exp(frng.uniform(np.log(0.8), np.log(1.25))))
    t = frng.uniform(-10.0, 10.0, 3)
    requested = {k: int(changes.get(k, 0)) for k in CHANGE_KINDS}
    traj = {"height_m": round(cfg.height, 4), "step_m": round(float(cfg.step), 4), "start_offset_frames": offset,
            "direction": "reversed"}
    base_doc = {k: meta.get(k) for k in ("preset", "size", "seed", "noise", "artifacts")}
    plan_out = RescanPlan(scene, s, R, t, base_name, base_doc, int(seed), requested, made.records, traj)
    short = {k: v for k, v in shortfall.items() if v > 0}
    if short:
        plan_out.trajectory["changes_not_placed"] = short
    return plan_out


def _new_flight(layout, preset: str, n_frames: int, rng: np.random.Generator):
    """A new flight through the base's building: the other direction, another start, another
    height and speed. -> (frames named f0000.., the trajectory config, start offset in frames)."""
    from splatscan.synthetic.scenes import TOUR_PRESETS
    from splatscan.synthetic.structure import Building
    from splatscan.synthetic.trajectory import Frame, TrajectoryConfig, make_trajectory, path_length

    plan = layout.plan
    if isinstance(plan, Building):
        def is_free(p):
            return plan.is_free(p, 0.2) & (plan.clearance(p) > 0.4)
    else:
        def is_free(p):
            return plan.is_free(p, 0.2) & (plan.clearance(p[:, :2]) > 0.4)

    base_cfg = TrajectoryConfig()
    height = float(np.clip(base_cfg.height + rng.choice([-1, 1]) * rng.uniform(0.12, 0.3), 1.1, 1.9))
    step = float(base_cfg.step * rng.uniform(0.85, 1.15))
    cfg = replace(base_cfg, height=height, step=step)
    if preset in TOUR_PRESETS:
        cfg = replace(cfg, step=max(cfg.step, path_length(layout.waypoints) / max(1, n_frames - 1)))
    waypoints = np.asarray(layout.waypoints)[::-1].copy()
    offset = int(rng.integers(max(1, n_frames // 8), max(2, n_frames // 3)))
    flown = make_trajectory(waypoints, n_frames + offset, rng, cfg=cfg, is_free=is_free)[offset:]
    frames = [Frame(f"f{i:04d}", f.position, f.pano_from_world) for i, f in enumerate(flown)]
    return frames, cfg, offset


def _rescan_scene(w: _World, layout, preset: str, spec, base_seed: int, classes: list[str], frames):
    """The changed building flown by ``frames``, as a SyntheticScene in the base's world frame."""
    from splatscan.capture.rig import panorama_rotations, pinhole_intrinsics, view_name
    from splatscan.scene import Camera
    from splatscan.synthetic.raycast import RayCaster
    from splatscan.synthetic.rooms import Room
    from splatscan.synthetic.scenes import SyntheticScene

    prims, prim_obj, prim_mat, mats, objects = w.finish()
    caster = RayCaster(prims, prim_obj, prim_mat, mats, salt=base_seed)
    f, cx, cy = pinhole_intrinsics(spec.image_size)
    cams = []
    for fr in frames:
        for v in panorama_rotations():
            R = v.cam_from_pano @ fr.pano_from_world
            name = view_name(fr.name, v.index)
            cams.append(Camera(name, spec.image_size, spec.image_size, f, f, cx, cy, R, -R @ fr.position,
                               f"{name}.png"))
    rooms = [Room(k + 1, sid, name, tuple(tuple(float(v) for v in r) for r in rects))
             for k, (sid, name, rects) in enumerate(layout.rooms)]
    return SyntheticScene(preset, spec, base_seed, list(classes), objects, frames, cams, layout.plan, caster,
                          storeys=list(layout.storeys), rooms=rooms)


class _Changes:
    """The requested changes made to ``w``'s objects, each object changed at most once, in
    order: moved, moved to another room, swapped, removed, added; ``records`` are
    gt/changes.json's (with the unchanged objects, sorted)."""

    def __init__(self, w: _World, rng: np.random.Generator, cam_pos: np.ndarray) -> None:
        self.w, self.rng, self.cam_pos = w, rng, cam_pos
        self.records: list[dict] = []
        self.base_labels = {oid: o["label"] for oid, o in w.objects.items()}
        self.changed: set[int] = set()

    def apply(self, changes: dict[str, int], rooms) -> dict[str, int]:
        """Make the changes; -> requested minus made, per kind."""
        shortfall = {}
        shortfall["moved"] = changes.get("moved", 0) - self.move(changes.get("moved", 0))
        shortfall["moved_room"] = changes.get("moved_room", 0) - self.move_to_rooms(changes.get("moved_room", 0),
                                                                                      rooms)
        shortfall["swapped"] = changes.get("swapped", 0) - self.swap(changes.get("swapped", 0))
        shortfall["removed"] = changes.get("removed", 0) - self.remove(changes.get("removed", 0))
        shortfall["added"] = changes.get("added", 0) - self.add(changes.get("added", 0))
        for o in sorted(self.w.objects):
            if o in self.base_labels and o not in self.changed:
                self.records.append({"class": "unchanged", "base_id": o, "new_id": o, "label": self.base_labels[o],
                                     "displacement_m": [0.0, 0.0, 0.0]})
        order = {"moved": 0, "swapped": 1, "removed": 2, "added": 3, "unchanged": 4}
        self.records.sort(key=lambda r: (order[r["class"]], r["base_id"] or 0, r["new_id"] or 0))
        return shortfall

    def candidates(self) -> list[int]:
        w = self.w
        out = [o for o in w.top_level() if o not in self.changed and not w.touches_other(o)]
        self.rng.shuffle(out)
        return out

    def _moved(self, oid: int, d: np.ndarray, **more) -> None:
        for o in self.w.group(oid):
            self.changed.add(o)
            self.records.append({"class": "moved", "base_id": o, "new_id": o, "label": self.base_labels[o],
                                 "displacement_m": [round(float(v), 6) for v in d], **more})

    def move(self, n: int) -> int:
        """Along a wall / the floor / the ceiling; -> how many moved."""
        done = 0
        for oid in self.candidates():
            if done >= n:
                break
            d = _try_shift(self.w, oid, self.rng, self.cam_pos, 0.6, 2.0)
            if d is None:
                continue
            self.w.translate(oid, d)
            self._moved(oid, d, move="along")
            done += 1
        return done

    def move_to_rooms(self, n: int, rooms) -> int:
        """To another room (buildings of more than one room); -> how many moved."""
        done = 0
        room_of = _room_index(rooms)
        if n and len({name for _, name, _ in rooms}) > 1:
            for oid in self.candidates():
                if done >= n:
                    break
                found = _try_relocate(self.w, oid, self.rng, self.cam_pos, room_of)
                if found is None:
                    continue
                d, home, room = found
                self.w.translate(oid, d)
                self._moved(oid, d, move="room", from_room=home, to_room=room)
                done += 1
        return done

    def swap(self, n: int) -> int:
        """A childless object replaced by a childless object of another class, same support;
        -> how many swapped."""
        w, rng = self.w, self.rng
        done = 0
        for oid in self.candidates():
            if done >= n:
                break
            if w.children.get(oid):
                continue
            idx = w.group_prims(oid)
            lo, hi = w.box(idx)
            sup = w.support(lo, hi)
            if not sup:
                continue
            donors = [o for o in w.top_level() if w.objects[o]["label"] != w.objects[oid]["label"]
                      and not w.children.get(o) and o != oid]
            rng.shuffle(donors)
            ok = False
            for dn in donors[:40]:
                dlo, dhi = w.box(w.group_prims(dn))
                if w.support(dlo, dhi) != sup:
                    continue
                d = np.zeros(3)
                backed = dict(sup)
                for k in range(3):
                    if k in backed:  # against the same wall / floor / ceiling
                        d[k] = (lo[k] - dlo[k]) if backed[k] == 0 else (hi[k] - dhi[k])
                    elif k != 2:  # centred on the old one; a wall object keeps its own mounting height
                        d[k] = 0.5 * (lo[k] + hi[k]) - 0.5 * (dlo[k] + dhi[k])
                if w.valid_spot(dlo + d, dhi + d, sup, idx, self.cam_pos):
                    label_old = w.objects[oid]["label"]
                    w.remove(oid)
                    mapping = w.copy(dn, d)
                    nid = mapping[dn]
                    self.changed.update([oid, nid])
                    self.records.append({"class": "swapped", "base_id": oid, "new_id": nid,
                                         "label": w.objects[nid]["label"], "base_label": label_old,
                                         "displacement_m": None})
                    ok = True
                    break
            done += int(ok)
        return done

    def remove(self, n: int) -> int:
        """The object and what is nested in it; -> how many removed."""
        done = 0
        for oid in self.candidates():
            if done >= n:
                break
            for o in self.w.remove(oid):
                self.changed.add(o)
                self.records.append({"class": "removed", "base_id": o, "new_id": None, "label": self.base_labels[o],
                                     "displacement_m": None})
            done += 1
        return done

    def add(self, n: int) -> int:
        """A class from the list, a copy of an existing object of that class somewhere free;
        -> how many added."""
        w, rng = self.w, self.rng
        done = 0
        present = sorted({w.objects[o]["label"] for o in w.top_level()})
        attempts = 0
        while done < n and attempts < 200 and present:
            attempts += 1
            label = present[int(rng.integers(len(present)))]
            pool = [o for o in w.top_level() if w.objects[o]["label"] == label and o in self.base_labels]
            if not pool:
                continue
            src = pool[int(rng.integers(len(pool)))]
            d = _try_shift(w, src, rng, self.cam_pos, 1.0, 8.0, skip=np.zeros(0, np.int64), tries=25)
            if d is None:
                continue
            mapping = w.copy(src, d)
            for _o_old, o_new in mapping.items():
                self.changed.add(o_new)
                self.records.append({"class": "added", "base_id": None, "new_id": o_new,
                                     "label": w.objects[o_new]["label"], "displacement_m": None})
            done += 1
        return done
