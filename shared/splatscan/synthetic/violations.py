"""Planted violations of the inspection checks, and their ground truth (docs/checks.md).

``splatscan synth ... --violations mounting=N,travel=N,sign=N,obstruction=N`` changes the
finished layout before anything is rendered or sampled:

- ``mounting``: N extinguishers raised so that their top is 1.85 m above the floor (the limit
  for a unit up to 18 kg is 1.53 m);
- ``travel``: a corridor section beyond the travel distance: the corridor is laid out long
  enough (a longer path flown with a longer step, same number of views) and every extinguisher
  within the travel distance + 4 m of its far end is taken away (the corridor preset only: the
  other presets' floors are under 23 m across); N is 0 or 1, one section per storey;
- ``sign``: N doors with an exit sign above them lose the sign;
- ``obstruction``: N extinguishers (fire alarms when there are too few) get an object standing
  on the floor right in front of them (a trash can, or a floor lamp where the preset's classes
  have no trash can).

``gt/violations.json`` lists every violation of the built-in rule set in the true scene, the
planted ones marked ``planted``: the rule engine (``splatscan.checks.engine``) run on the exact
geometry (true boxes, the free floor of the floor plan, no uncertainty). A scan made without
``--violations`` is unchanged (no random number is drawn here then)."""

from __future__ import annotations

import json
from dataclasses import replace
from typing import TYPE_CHECKING

import numpy as np

from splatscan.errors import InputError

if TYPE_CHECKING:
    from splatscan.synthetic.builder import SceneObject
    from splatscan.synthetic.structure import FloorPlan

VIOLATIONS_FORMAT = "splatscan-violations/1"
KINDS = ("mounting", "travel", "sign", "obstruction", "obstacles", "beside", "partition")
RULE_OF_KIND = {"mounting": "extinguisher-mounting-height", "travel": "extinguisher-travel-distance",
                "sign": "exit-sign-at-door", "obstruction": "extinguisher-obstruction",
                "obstacles": "extinguisher-obstruction", "partition": "extinguisher-obstruction"}
RAISED_TOP_M = 1.85
TRAVEL_MARGIN_M = 4.0
GT_CELL_M = 0.1


def parse_violations(text: str | dict | None) -> dict[str, int]:
    """``"mounting=1,travel=1"`` (or a dict) -> {kind: count}; unknown kinds and bad counts are refused."""
    if text is None or text == "" or text == {}:
        return {}
    if isinstance(text, dict):
        pairs = list(text.items())
    else:
        pairs = []
        for part in str(text).split(","):
            if not part.strip():
                continue
            if "=" not in part:
                raise InputError(f"--violations {text!r}: {part!r} is not KIND=N (kinds: {', '.join(KINDS)})")
            k, v = part.split("=", 1)
            pairs.append((k.strip(), v.strip()))
    out = {}
    for k, v in pairs:
        if k not in KINDS:
            raise InputError(f"--violations: unknown kind {k!r}; kinds are {', '.join(KINDS)}")
        try:
            n = int(v)
        except (TypeError, ValueError):
            raise InputError(f"--violations: {k}={v!r} is not a whole number") from None
        if n < 0:
            raise InputError(f"--violations: {k}={n} is negative")
        out[k] = n
    return {k: n for k, n in out.items() if n > 0}


# ----------------------------------------------------------------------------- editing a built scene
def _builder_of(scene):
    from splatscan.synthetic.builder import Material, SceneBuilder, SceneObject

    c = scene.caster
    b = SceneBuilder()
    b.prims = [[float(v) for v in row] for row in c.prims]
    b.prim_obj = [int(v) for v in c.prim_obj]
    b.prim_mat = [int(v) for v in c.prim_mat]
    b.materials = [Material(tuple(float(x) for x in m[:3]), float(m[3]), float(m[4]), int(m[5]), bool(m[6]))
                   for m in c.materials]
    b._mat_index = {}
    for i, m in enumerate(b.materials):
        b._mat_index.setdefault(m, i)
    b.objects = [SceneObject(o.id, o.label, o.parent, list(o.prims)) for o in scene.objects]
    return b


def _remove(b, ids: set[int]) -> dict[int, int]:
    """Drop objects ``ids`` with their primitives; the others are renumbered 1.. in order.
    Returns old id -> new id."""
    keep_prim = [k for k, o in enumerate(b.prim_obj) if o not in ids]
    new_index = {old: new for new, old in enumerate(keep_prim)}
    remap = {}
    objs: list[SceneObject] = []
    for o in b.objects:
        if o.id in ids:
            continue
        remap[o.id] = len(objs) + 1
        objs.append(o)
    for o in objs:
        o.id = remap[o.id]
        o.parent = remap.get(o.parent) if o.parent is not None else None
        o.prims = [new_index[p] for p in o.prims]
    b.prims = [b.prims[k] for k in keep_prim]
    b.prim_mat = [b.prim_mat[k] for k in keep_prim]
    b.prim_obj = [remap.get(b.prim_obj[k], -1) if b.prim_obj[k] >= 0 else -1 for k in keep_prim]
    b.objects = objs
    return remap


def rebuilt(scene, b):
    from splatscan.synthetic.raycast import RayCaster

    prims, prim_obj, prim_mat, mats = b.arrays()
    return replace(scene, objects=b.objects, caster=RayCaster(prims, prim_obj, prim_mat, mats, salt=int(scene.seed)))


def _obj_box(b, o) -> tuple[np.ndarray, np.ndarray]:
    p = np.asarray([b.prims[k] for k in o.prims])
    return p[:, 1:4].min(axis=0), p[:, 4:7].max(axis=0)


def overlaps(b, lo, hi, skip: set[int], pad: float = 0.03) -> bool:
    for o in b.objects:
        if o.id in skip or not o.prims:
            continue
        olo, ohi = _obj_box(b, o)
        if np.all(olo < hi + pad) and np.all(ohi > lo - pad):
            return True
    return False


# ----------------------------------------------------------------------------- ground truth site
def _storey_plans(scene) -> dict[str, FloorPlan]:
    from splatscan.synthetic.structure import Building

    plan = scene.plan
    plans = plan.storeys if isinstance(plan, Building) else [plan]
    return {s.id: p for s, p in zip(scene.storeys, plans, strict=False)}


def truth_site(scene, cell: float = GT_CELL_M):
    """The checks' Site of the true scene, in the world frame (synthetic world = metres, z up,
    floor at 0): true boxes, the floor plan's free floor."""
    from splatscan.checks.engine import Site, Subject
    from splatscan.checks.walkable import finish_grid
    from splatscan.register.model import OrientedBox
    from splatscan.synthetic.rooms import object_ground_truth

    placed = object_ground_truth(scene.objects, scene.caster.prims, scene.storeys, scene.rooms)
    names = {r.id: r.name for r in scene.rooms}
    subjects = []
    for o in scene.objects:
        g = placed[o.id]
        box = OrientedBox(tuple(g["obox"]["center"]), tuple(g["obox"]["size"]), float(g["obox"]["yaw_deg"]))
        room = names.get(g["room"]) if g["room"] is not None else None
        subjects.append(Subject(o.id, o.label, g["storey"], room, box))
    grids = {}
    for st in scene.storeys:
        p = _storey_plans(scene)[st.id]
        r = np.asarray(p.rects, np.float64)
        lo = r[:, :2].min(axis=0) - 0.5
        hi = r[:, 2:].max(axis=0) + 0.5
        shape = tuple(np.ceil((hi - lo) / cell).astype(int))
        ii, jj = np.meshgrid(np.arange(shape[0]), np.arange(shape[1]), indexing="ij")
        xy = np.column_stack([(lo[0] + (ii.ravel() + 0.5) * cell), (lo[1] + (jj.ravel() + 0.5) * cell)])
        free = p.free_xy(xy).reshape(shape)
        mine = [s for s in subjects if s.storey == st.id]
        grids[st.id] = finish_grid(st.id, st.elevation, st.height, lo, cell, free, np.zeros(shape, bool), mine,
                                   min_piece_m2=0.0)
    rooms = [(r.name, r.storey, r.polygon) for r in scene.rooms]
    return Site(list(scene.storeys), rooms, subjects, grids, 0.0, walls=structure_walls(scene))


def structure_walls(scene, spacing: float = 0.1):
    """The vertical faces of the building's structure (walls, partitions: the primitives of no
    object) that face free space, sampled every ``spacing``: the true scene's wall planes."""
    from splatscan.checks.front import WallSamples
    from splatscan.synthetic.raycast import CYLINDER

    prims = np.asarray(scene.caster.prims)
    mine = (np.asarray(scene.caster.prim_obj) == -1) & (prims[:, 0] != CYLINDER)
    pts, nrm = [], []
    for row in prims[mine]:
        lo, hi = row[1:4], row[4:7]
        zs = np.arange(lo[2] + spacing / 2, hi[2], spacing)
        for axis in (0, 1):
            other = 1 - axis
            along = np.arange(lo[other] + spacing / 2, hi[other], spacing)
            if not len(along) or not len(zs):
                continue
            a, z = np.meshgrid(along, zs, indexing="ij")
            for side, x in ((-1.0, lo[axis]), (1.0, hi[axis])):
                p = np.empty((a.size, 3))
                p[:, axis], p[:, other], p[:, 2] = x, a.ravel(), z.ravel()
                probe = p.copy()
                probe[:, axis] += side * 0.01
                keep = scene.plan.is_free(probe)
                n = np.zeros((int(keep.sum()), 2))
                n[:, axis] = 1.0
                pts.append(p[keep])
                nrm.append(n)
    if not pts:
        return None
    xyz = np.concatenate(pts)
    return WallSamples(xyz, np.concatenate(nrm), np.full(len(xyz), spacing * spacing))


# ----------------------------------------------------------------------------- planting
LOW_LAMP_M = 1.1  # the planted floor lamp's height: under the alarm boxes (1.2 m), so it hides neither


def low_lamp(b, at):
    """A short floor lamp ("lamp"): what blocks the clear space in front of an extinguisher or
    alarm without hiding it from the cameras (a 1.75 m lamp's shade would)."""
    from splatscan.synthetic.assets import DARK, STEEL, WHITE

    o = b.new_object("lamp")
    b.cylinder((0, 0), 0.15, 0.0, 0.03, DARK, o, at)
    b.cylinder((0, 0), 0.015, 0.03, LOW_LAMP_M - 0.2, STEEL, o, at)
    b.cylinder((0, 0), 0.2, LOW_LAMP_M - 0.2, LOW_LAMP_M, WHITE, o, at)
    return [o]


def _travel_scene(preset: str, size: str, seed: int, limit: float):
    from splatscan.checks.walkable import geodesic
    from splatscan.synthetic.scenes import build_scene
    from splatscan.synthetic.trajectory import TrajectoryConfig

    if preset != "corridor":
        raise InputError(f"--violations travel=N needs the corridor preset (the {preset!r} preset's floors are "
                         f"under 23 m across, so no point can be beyond the travel distance)")
    step = TrajectoryConfig().step
    for _ in range(30):
        scene = build_scene(preset, size, seed, traj=TrajectoryConfig(step=step))
        site = truth_site(scene)
        grid = site.grids["L0"]
        w = np.argwhere(grid.walkable)
        d0 = geodesic(grid.walkable, grid.cell, w[:1])
        a = np.unravel_index(np.argmax(np.where(np.isfinite(d0), d0, -1)), d0.shape)
        da = geodesic(grid.walkable, grid.cell, np.array([a]))
        if np.nanmax(np.where(np.isfinite(da), da, np.nan)) >= limit + 2 * TRAVEL_MARGIN_M + 2:
            return scene, np.array(a), da
        step *= 1.2
    raise InputError("could not lay out a corridor long enough for a travel-distance violation")


def plant(preset: str, size: str, seed: int, counts: dict[str, int]):
    """(scene with the violations, [planted records]) for ``counts`` ({kind: N})."""
    from splatscan.checks.rules import load_rules
    from splatscan.synthetic.scenes import build_scene

    rules = {r.id: r for r in load_rules().rules}
    limit = rules["extinguisher-travel-distance"].value("max_travel")
    rng = np.random.default_rng([int(seed), 4242])
    planted: list[dict] = []
    dist_a = None
    if counts.get("travel"):
        scene, end_ij, dist_a = _travel_scene(preset, size, seed, limit)
    else:
        scene = build_scene(preset, size, seed)
    b = _builder_of(scene)
    remove: set[int] = set()
    if counts.get("travel"):
        remove |= _travel_removals(scene, end_ij, dist_a, limit, planted)
    if counts.get("sign"):
        remove |= _sign_removals(scene, counts["sign"], rng, planted)
    remap = _remove(b, remove) if remove else {o.id: o.id for o in b.objects}
    for p in planted:
        if p["kind"] == "sign":
            p["object"] = remap[p.pop("door_old")]
            p.pop("sign_removed_old")
    scene = rebuilt(scene, b)
    if dist_a is not None:
        scene = _keep_far_extinguisher(scene, b, dist_a, limit, planted)
    cams = np.array([c.center for c in scene.cameras])

    def candidates(label):
        ids = [o.id for o in b.objects if o.label == label]
        rng.shuffle(ids)
        return ids

    taken: set[int] = set()
    if counts.get("mounting"):
        _plant_mounting(scene, b, counts["mounting"], candidates, taken, planted)
    if counts.get("obstruction"):
        scene = _plant_obstruction(scene, b, counts["obstruction"], candidates, taken, cams, planted)
    if any(counts.get(k) for k in LAYOUT_KINDS):
        scene = _plant_layouts(scene, b, counts, taken, cams, rng, candidates, planted)
    scene = rebuilt(scene, b)
    for k in KINDS:
        got = sum(1 for p in planted if p["kind"] == k)
        if counts.get(k, 0) > got:
            planted.append({"kind": k, "shortfall": counts[k] - got,
                            "reason": f"the layout offers only {got} place(s) for a {k} violation"})
    return scene, planted


def _travel_removals(scene, end_ij, dist_a, limit: float, planted: list[dict]) -> set[int]:
    """The extinguishers within the travel distance + margin of the corridor's far end (to be
    taken away); records the travel violation in ``planted``."""
    from splatscan.checks.engine import sources

    site = truth_site(scene)
    grid = site.grids["L0"]
    gone = []
    for s in site.subjects:
        if s.label != "fire extinguisher":
            continue
        src = sources(grid, s)
        d = float(dist_a[src[:, 0], src[:, 1]].min()) if len(src) else np.inf
        if d < limit + TRAVEL_MARGIN_M:
            gone.append(s.id)
    end_xy = grid.centres(end_ij[None])[0]
    planted.append({"kind": "travel", "rule": RULE_OF_KIND["travel"], "storey": "L0",
                    "near": [round(float(v), 3) for v in end_xy], "removed_extinguishers": len(gone)})
    return set(gone)


def _sign_removals(scene, n: int, rng, planted: list[dict]) -> set[int]:
    """The exit signs of ``n`` doors (each sign serving that door only), to be taken away;
    records each in ``planted`` by its door's id before the removal (``door_old``)."""
    site = truth_site(scene)
    signs = [s for s in site.subjects if s.label == "exit sign"]
    doors = [s for s in site.subjects if s.label == "door"]
    pairs = []
    for d in doors:
        for s in signs:
            c, p = np.asarray(d.obox.center), np.asarray(s.obox.center)
            if np.linalg.norm(c[:2] - p[:2]) < max(d.obox.size[0], 0.5) and 0 <= s.bottom - d.top <= 0.5:
                pairs.append((d.id, s.id))
    rng.shuffle(pairs)
    used: set[int] = set()
    for did, sid in pairs:
        if len([x for x in planted if x["kind"] == "sign"]) >= n:
            break
        if sid in used:
            continue
        # the sign must not also serve another door
        others = [p for p in pairs if p[1] == sid and p[0] != did]
        if others:
            continue
        used.add(sid)
        planted.append({"kind": "sign", "rule": RULE_OF_KIND["sign"], "door_old": did, "sign_removed_old": sid})
    return used


def _keep_far_extinguisher(scene, b, dist_a, limit: float, planted: list[dict]):
    """An extinguisher must remain, at the far end, for the uncovered stretch to be a section:
    one is hung on the wall nearest the far end when none is left beyond the margin."""
    from splatscan.checks.engine import sources
    from splatscan.synthetic import assets as A

    site = truth_site(scene)
    grid = site.grids["L0"]
    left = []
    for s_ in site.subjects:
        if s_.label == "fire extinguisher":
            src = sources(grid, s_)
            left.append(float(dist_a[src[:, 0], src[:, 1]].min()) if len(src) else np.inf)
    if any(np.isfinite(d) and d >= limit + TRAVEL_MARGIN_M for d in left):
        return scene
    far = np.unravel_index(np.argmax(np.where(np.isfinite(dist_a), dist_a, -1)), dist_a.shape)
    far_xy = grid.centres(np.array(far)[None])[0]
    spots = []
    for seg in _storey_plans(scene)["L0"].wall_segments():
        for t in np.arange(0.2, seg.length - 0.35, 0.1):
            at = seg.placement(float(t))
            spots.append((float(np.hypot(at.origin[0] - far_xy[0], at.origin[1] - far_xy[1])), float(t), at))
    spots.sort(key=lambda x: (x[0], x[1]))
    best = next((at for _, _, at in spots
                 if not overlaps(b, *at.box((-0.05, 0, 0.3), (0.21, 0.2, 0.95)), set())), None)
    if best is None:
        return scene
    A.fire_extinguisher(b, best)
    planted[0]["added_extinguisher"] = b.objects[-1].id  # the only one left: at the far end
    return rebuilt(scene, b)


def _plant_mounting(scene, b, n_wanted: int, candidates, taken: set[int], planted: list[dict]) -> None:
    """Raise ``n_wanted`` extinguishers so that their top is ``RAISED_TOP_M`` above their floor."""
    n = 0
    for oid in candidates("fire extinguisher"):
        if n >= n_wanted:
            break
        o = b.objects[oid - 1]
        lo, hi = _obj_box(b, o)
        st = next(s for s in scene.storeys if s.elevation - 0.2 <= lo[2] <= s.elevation + s.height)
        dz = RAISED_TOP_M - (hi[2] - st.elevation)
        if dz <= 0 or overlaps(b, lo + [0, 0, dz], hi + [0, 0, dz], {oid}):
            continue
        for k in o.prims:
            b.prims[k][3] += dz
            b.prims[k][6] += dz
        taken.add(oid)
        n += 1
        planted.append({"kind": "mounting", "rule": RULE_OF_KIND["mounting"], "object": oid,
                        "top_m": round(float(hi[2] + dz - st.elevation), 3)})


def _plant_obstruction(scene, b, n_wanted: int, candidates, taken: set[int], cams, planted: list[dict]):
    """Stand a trash can (or a low floor lamp) on the floor right in front of ``n_wanted``
    extinguishers (fire alarms when there are too few), on walkable floor away from the cameras."""
    from splatscan.checks.engine import facing
    from splatscan.synthetic import assets as A
    from splatscan.synthetic.builder import Placement

    scene = rebuilt(scene, b)
    site = truth_site(scene)
    by_id = {s.id: s for s in site.subjects}
    n = 0
    use_can = "trash can" in scene.classes
    for oid in candidates("fire extinguisher") + candidates("fire alarm"):
        if n >= n_wanted:
            break
        if oid in taken:
            continue
        s = by_id[oid]
        front = facing(site.grids.get(s.storey), s)
        if front is None or abs(front[0]) + abs(front[1]) < 0.99:
            continue
        st = site.storey(s.storey)
        c = np.asarray(s.obox.center[:2])
        reach = float(np.abs((s.obox.footprint() - c) @ front).max())
        centre = c + front * (reach + 0.3)
        half = 0.16 if use_can else 0.2
        lo = np.array([centre[0] - half, centre[1] - half, st.elevation])
        hi = np.array([centre[0] + half, centre[1] + half, st.elevation + (0.42 if use_can else LOW_LAMP_M)])
        if overlaps(b, lo, hi, set(), pad=0.05):
            continue
        near_cam = np.all((cams > lo - 0.3) & (cams < hi + 0.3), axis=1).any()
        grid = site.grids[s.storey]
        ij = grid.index(np.array([[lo[0], lo[1]], [hi[0], hi[1]]]))
        footprint = grid.walkable[ij[0, 0]:ij[1, 0] + 1, ij[0, 1]:ij[1, 1] + 1]
        if near_cam or not grid.inside(ij).all() or not footprint.all():
            continue
        at = Placement((float(centre[0]), float(centre[1]), float(st.elevation)), 0)
        if use_can:
            A.trash_can(b, at, (0.0, 0.0))
        else:
            low_lamp(b, at)
        taken.add(oid)
        n += 1
        planted.append({"kind": "obstruction", "rule": RULE_OF_KIND["obstruction"], "object": oid,
                        "obstacle": b.objects[-1].id, "obstacle_label": b.objects[-1].label})
    return scene


LAYOUT_KINDS = ("obstacles", "beside", "partition")  # splatscan.synthetic.check_layouts


def _plant_layouts(scene, b, counts, taken, cams, rng, candidates, planted):
    """The obstruction layouts of ``splatscan.synthetic.check_layouts``, in order: partitions
    (they need open floor), units beside doors and neighbours, obstacles of several kinds."""
    from splatscan.synthetic import check_layouts as L

    for kind in ("partition", "beside", "obstacles"):
        if not counts.get(kind):
            continue
        scene = rebuilt(scene, b)
        site = truth_site(scene)
        if kind == "partition":
            planted += L.plant_partitions(b, scene, site, counts[kind], cams, rng)
        elif kind == "beside":
            planted += L.plant_beside(b, scene, site, counts[kind], taken, cams, rng, candidates)
        else:
            planted += L.plant_obstacles(b, scene, site, counts[kind], taken, cams, rng, candidates)
    return scene


def violations_document(scene, planted: list[dict], counts: dict[str, int]) -> dict:
    """gt/violations.json: every violation of the built-in rule set in the true scene."""
    from splatscan.checks.engine import FAIL, UNDECIDED, evaluate_rules
    from splatscan.checks.rules import load_rules

    ruleset = load_rules()
    site = truth_site(scene)
    results = evaluate_rules(ruleset.rules, site)
    planted_objects = {(p["rule"], p["object"]) for p in planted if "object" in p}
    travel_near = [p for p in planted if p["kind"] == "travel" and "near" in p]
    rules = []
    for res in results:
        viol, ambiguous, compliant = [], [], []
        for it in res.items:
            if res.rule.check == "travel_distance":
                grid = site.grids[it.storey]
                planted_here = any(np.linalg.norm(grid.centres(it.cells) - np.asarray(p["near"]), axis=1).min() < 1.0
                                   for p in travel_near if p["storey"] == it.storey)
                viol.append({"storey": it.storey, "area_m2": it.measured["area_m2"], "where": it.where,
                             "polygons": it.polygons, "planted": bool(planted_here),
                             "reason": it.reason})
                continue
            subject = it.assets[0]
            entry = {"object": subject, "involved": it.assets, "storey": it.storey, "measured": it.measured,
                     "reason": it.reason}
            if it.status == FAIL:
                viol.append({**entry, "planted": (res.rule.id, subject) in planted_objects})
            elif it.status == UNDECIDED:
                ambiguous.append(entry)
            else:
                compliant.append(subject)
        rules.append({"rule": res.rule.id, "check": res.rule.check, "violations": viol, "ambiguous": ambiguous,
                      "compliant": compliant,
                      **({"storeys": res.storeys} if res.storeys else {})})
    return {"format": VIOLATIONS_FORMAT, "frame": "world", "requested": dict(counts), "planted": planted,
            "ruleset": ruleset.to_json(), "rules": rules}


def write_violations(path, doc: dict) -> None:
    path.write_text(json.dumps(doc, indent=1, default=float))
