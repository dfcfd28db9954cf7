"""The layouts that test the obstruction check on buildings it was not tuned on (opt-in kinds
of ``--violations``, ``splatscan.synthetic.violations``):

- ``obstacles=N``: N extinguishers (fire alarms when too few) get a floor-standing obstacle in
  their clear space, cycling through those of a drinking fountain, a trash can, a chair, a cart
  and a short floor lamp whose class the scan has (corridor: fountain, lamp; office: trash can,
  chair, lamp), at 0.25, 0.8, 0.6 and 0.45 m in front of the unit's face (planted violations);
- ``beside=N``: N compliant units with close neighbours that are not in front of them: new
  extinguishers hung 0.12-0.3 m beside doors on the same wall, and existing units given a
  trash can or fountain against the wall 0.25-0.4 m beside them;
- ``partition=N``: N free-standing partitions (1.0 m x 1.8 m panels standing in open floor:
  structure, no object, so only the splat's vertical surfaces show them) each with an
  extinguisher on one face; every other one gets an obstacle in front of it (planted).

Each compliant unit is recorded in ``planted`` as ``{"kind", "unit", ...}`` (no ``rule``: not a
violation), each planted violation as ``{"kind", "rule", "object", "obstacle", ...}``."""

from __future__ import annotations

import numpy as np

OBSTACLE_KINDS = ("drinking fountain", "trash can", "chair", "cart", "lamp")
# the scan's classes are never extended: more classes change the detector's false positives and,
# above 10, the codebook's object filter; a preset gets the kinds its classes have


def obstacle_kinds(classes) -> list[str]:
    """The obstacle kinds a scan of these classes can show, in turn (a short floor lamp last)."""
    return [k for k in OBSTACLE_KINDS if k in classes]
OBSTACLE_DEPTHS_M = (0.25, 0.8, 0.6, 0.45)
OBSTACLE_HALF_M = {"drinking fountain": (0.22, 0.17, 0.95), "trash can": (0.16, 0.16, 0.42),
                   "chair": (0.3, 0.3, 1.0), "cart": (0.3, 0.22, 0.9), "lamp": (0.2, 0.2, 1.1)}
# (half width, half depth, height)
BESIDE_DOOR_GAPS_M = (0.12, 0.2, 0.3)
PARTITION_M = (1.0, 0.08, 1.8)  # width, thickness, height


LOCAL_X = np.array([[1, 0], [0, 1], [-1, 0], [0, -1]], np.float64)  # a Placement's local x per quarter


def _quarter(front: np.ndarray) -> int:
    """The Placement quarter whose local y (out of the wall) is ``front``."""
    return {(0, 1): 0, (-1, 0): 1, (0, -1): 2, (1, 0): 3}[(int(round(front[0])), int(round(front[1])))]


def build_obstacle(b, kind: str, at, rng):
    """A floor-standing obstacle centred on ``at``'s origin."""
    from splatscan.synthetic import assets as A

    if kind == "trash can":
        return A.trash_can(b, at, (0.0, 0.0))
    if kind == "chair":
        return A.chair(b, at, A.Style.sample(rng))
    if kind == "lamp":
        from splatscan.synthetic.violations import low_lamp

        return low_lamp(b, at)
    o = b.new_object(kind)
    if kind == "drinking fountain":  # a free-standing water cooler
        b.box((-0.22, -0.17, 0.0), (0.22, 0.17, 0.85), A.STEEL, o, at)
        b.box((-0.04, -0.12, 0.85), (0.04, -0.04, 0.95), A.DARK, o, at)
    else:  # a cart: a box body on four wheels
        b.box((-0.3, -0.22, 0.12), (0.3, 0.22, 0.9), A.STEEL, o, at)
        for x in (-0.25, 0.25):
            for y in (-0.17, 0.17):
                b.cylinder((x, y), 0.05, 0.0, 0.1, A.DARK, o, at)
    return [o]


def unit_zones(site) -> list[tuple[int, np.ndarray, np.ndarray]]:
    """(unit id, lo, hi): the clear space in front of each extinguisher and alarm of the true
    scene (axis-aligned, 1.1 m deep, its width + 0.15 m either side)."""
    from splatscan.checks.engine import facing

    out = []
    for s in site.subjects:
        if s.label not in ("fire extinguisher", "fire alarm"):
            continue
        front = facing(site.grids.get(s.storey), s)
        if front is None:
            continue
        c = np.asarray(s.obox.center[:2])
        rel = s.obox.footprint() - c
        side = np.array([-front[1], front[0]])
        reach, half = float((rel @ front).max()), float(np.abs(rel @ side).max()) + 0.15
        pts = np.array([c + front * a + side * w for a in (reach, reach + 1.1) for w in (-half, half)])
        out.append((s.id, pts.min(axis=0), pts.max(axis=0)))
    return out


def _blocks(zones, lo: np.ndarray, hi: np.ndarray, skip=()) -> bool:
    return any(uid not in skip and np.all(lo[:2] < zhi) and np.all(hi[:2] > zlo) for uid, zlo, zhi in zones)


def _clear_of_cameras(cams: np.ndarray, lo: np.ndarray, hi: np.ndarray, margin: float = 0.4) -> bool:
    return not np.all((cams > lo - margin) & (cams < hi + margin), axis=1).any()


def _walkable(grid, lo: np.ndarray, hi: np.ndarray) -> bool:
    ij = grid.index(np.array([[lo[0], lo[1]], [hi[0], hi[1]]]))
    return bool(grid.inside(ij).all() and grid.walkable[ij[0, 0]:ij[1, 0] + 1, ij[0, 1]:ij[1, 1] + 1].all())


def place_in_front(b, s, front, depth: float, kind: str, site, cams, rng, skip=()) -> int | None:
    """An obstacle ``depth`` in front of subject ``s``'s face; its object id, or None where it
    does not fit (another object, a camera, no walkable floor there)."""
    from splatscan.synthetic.builder import Placement
    from splatscan.synthetic.violations import overlaps

    st = site.storey(s.storey)
    c = np.asarray(s.obox.center[:2])
    reach = float(np.abs((s.obox.footprint() - c) @ front).max())
    hw, hd, h = OBSTACLE_HALF_M[kind]
    centre = c + front * (reach + depth + hd)
    q = _quarter(front)
    ext = np.array([hw, hd]) if q in (0, 2) else np.array([hd, hw])
    lo = np.array([centre[0] - ext[0], centre[1] - ext[1], st.elevation])
    hi = np.array([centre[0] + ext[0], centre[1] + ext[1], st.elevation + h])
    if overlaps(b, lo, hi, set(skip), pad=0.05) or not _clear_of_cameras(cams, lo, hi):
        return None
    if not _walkable(site.grids[s.storey], lo, hi):
        return None
    build_obstacle(b, kind, Placement((float(centre[0]), float(centre[1]), float(st.elevation)), q), rng)
    return b.objects[-1].id


def _units_facing_a_wall(site, ids, taken: set):
    """(id, subject, front) of the units among ``ids`` not yet taken whose front is one of the
    building's axes (a unit on a wall the grid sees)."""
    from splatscan.checks.engine import facing

    by_id = {s.id: s for s in site.subjects}
    for oid in ids:
        s = by_id.get(oid)
        if s is None or oid in taken:
            continue
        front = facing(site.grids.get(s.storey), s)
        if front is not None and abs(front[0]) + abs(front[1]) >= 0.99:
            yield oid, s, front


def plant_obstacles(b, scene, site, n: int, taken: set, cams, rng, candidates) -> list[dict]:
    from splatscan.synthetic.violations import RULE_OF_KIND

    out: list[dict] = []
    for oid, s, front in _units_facing_a_wall(site, candidates("fire extinguisher") + candidates("fire alarm"),
                                              taken):
        if len(out) >= n:
            break
        k = len(out)
        kinds = obstacle_kinds(scene.classes)
        kind, depth = kinds[k % len(kinds)], OBSTACLE_DEPTHS_M[k % 4]
        got = place_in_front(b, s, front, depth, kind, site, cams, rng)
        if got is None:
            continue
        taken.add(oid)
        out.append({"kind": "obstacles", "rule": RULE_OF_KIND["obstruction"], "object": oid, "obstacle": got,
                    "obstacle_label": kind, "depth_m": depth})
    return out


def _wall_spot(b, site, wall_point: np.ndarray, front: np.ndarray, storey, size=(0.16, 0.16, 0.9)) -> bool:
    """Whether a unit of ``size`` (along, out, top) fits with its back at ``wall_point``: a
    wall behind, free floor in front, nothing in the way."""
    from splatscan.synthetic.violations import overlaps

    grid = site.grids[storey.id]
    side = LOCAL_X[_quarter(front)]
    a = wall_point
    bb = a + side * size[0] + front * size[1]
    lo = np.array([min(a[0], bb[0]), min(a[1], bb[1]), storey.elevation + 0.3])
    hi = np.array([max(a[0], bb[0]), max(a[1], bb[1]), storey.elevation + size[2]])
    if overlaps(b, lo, hi, set(), pad=0.04):
        return False
    mid = a + side * size[0] / 2
    behind = grid.index((mid - front * 0.15)[None])
    ahead = grid.index((mid + front * 0.5)[None])
    if not (grid.inside(behind).all() and grid.inside(ahead).all()):
        return False
    return bool(not grid.walkable[behind[0, 0], behind[0, 1]] and grid.walkable[ahead[0, 0], ahead[0, 1]])


def plant_beside(b, scene, site, n: int, taken: set, cams, rng, candidates) -> list[dict]:
    """Compliant units: new extinguishers beside doors, then neighbours beside existing units."""
    from splatscan.checks.engine import facing
    from splatscan.synthetic import assets as A
    from splatscan.synthetic.builder import Placement

    out: list[dict] = []
    doors = [s for s in site.subjects if s.label == "door"]
    rng.shuffle(doors)
    for d in doors:
        if len(out) >= (n + 1) // 2:
            break
        front = facing(site.grids.get(d.storey), d)
        st = site.storey(d.storey)
        if front is None or st is None or abs(front[0]) + abs(front[1]) < 0.99:
            continue
        q = _quarter(front)
        along = LOCAL_X[q]
        c = np.asarray(d.obox.center[:2])
        rel = d.obox.footprint() - c
        back = c + front * float((rel @ front).min())
        gap = BESIDE_DOOR_GAPS_M[len(out) % 3]
        for sign in (1, -1):
            edge = float((rel @ along).max() if sign > 0 else (rel @ along).min())
            start = back + along * (edge + sign * gap) - (along * 0.16 if sign < 0 else 0)
            if _wall_spot(b, site, start, front, st):
                A.fire_extinguisher(b, Placement((float(start[0]), float(start[1]), float(st.elevation)), q))
                taken.add(b.objects[-1].id)
                out.append({"kind": "beside", "unit": b.objects[-1].id, "beside": d.id, "neighbour_label": "door",
                            "gap_m": gap})
                break
    if out:  # the new units' clear space must stay clear of the neighbours placed next
        from splatscan.synthetic.violations import rebuilt, truth_site

        site = truth_site(rebuilt(scene, b))
    for oid, s, front in _units_facing_a_wall(site, candidates("fire extinguisher"), taken):
        if len(out) >= n:
            break
        kinds = [k for k in ("trash can", "drinking fountain") if k in scene.classes] or ["lamp"]
        kind = kinds[len(out) % len(kinds)]
        got = _place_beside(b, s, front, kind, site, cams, rng, 0.25 + 0.15 * rng.random())
        if got is not None:
            taken.add(oid)
            out.append({"kind": "beside", "unit": oid, "beside": got, "neighbour_label": kind})
    return out


def _place_beside(b, s, front, kind, site, cams, rng, gap: float) -> int | None:
    from splatscan.synthetic.builder import Placement
    from splatscan.synthetic.violations import overlaps

    st = site.storey(s.storey)
    c = np.asarray(s.obox.center[:2])
    rel = s.obox.footprint() - c
    back = float((rel @ front).min())
    side = np.array([-front[1], front[0]])
    hw, hd, h = OBSTACLE_HALF_M[kind]
    q = _quarter(front)
    for sign in (1, -1):
        lateral = float(np.abs(rel @ side).max()) + gap + hw
        centre = c + side * sign * lateral + front * (back + 0.03 + hd)
        ext = np.array([hw, hd]) if q in (0, 2) else np.array([hd, hw])
        lo = np.array([centre[0] - ext[0], centre[1] - ext[1], st.elevation])
        hi = np.array([centre[0] + ext[0], centre[1] + ext[1], st.elevation + h])
        if overlaps(b, lo, hi, set(), pad=0.03) or not _clear_of_cameras(cams, lo, hi, 0.25):
            continue
        if _blocks(unit_zones(site), lo, hi):  # beside this unit, in front of no other
            continue
        if not _walkable(site.grids[s.storey], lo + [0.1, 0.1, 0], hi - [0.1, 0.1, 0]):
            continue
        build_obstacle(b, kind, Placement((float(centre[0]), float(centre[1]), float(st.elevation)), q), rng)
        return b.objects[-1].id
    return None


def plant_partitions(b, scene, site, n: int, cams, rng) -> list[dict]:
    """Free-standing panels in open floor, an extinguisher on one face of each; every other one
    obstructed by an obstacle in front."""
    from splatscan.synthetic import assets as A
    from splatscan.synthetic.builder import Placement
    from splatscan.synthetic.violations import RULE_OF_KIND, overlaps

    wall_mat = None
    for k, m in enumerate(b.materials):  # the building's own wall material (walls belong to no object)
        if any(b.prim_mat[p] == k and b.prim_obj[p] == -1 for p in range(min(len(b.prims), 400))):
            wall_mat = m
            break
    wall_mat = wall_mat or b.materials[0]
    out: list[dict] = []
    panels: list[tuple[np.ndarray, np.ndarray]] = []
    zones = unit_zones(site)
    w, t, h = PARTITION_M
    for st in site.storeys:
        grid = site.grids.get(st.id)
        if grid is None:
            continue
        ij = np.argwhere(grid.walkable)
        rng.shuffle(ij)
        for cell in ij:
            if len(out) >= n:
                return out
            xy = grid.centres(cell[None])[0]
            front = np.array([0.0, 1.0]) if rng.random() < 0.5 else np.array([1.0, 0.0])
            if rng.random() < 0.5:
                front = -front
            along = np.array([front[1], -front[0]])
            half = along * w / 2 + front * t / 2
            lo = np.array([min(xy[0] - half[0], xy[0] + half[0]), min(xy[1] - half[1], xy[1] + half[1]), st.elevation])
            hi = np.array([max(xy[0] - half[0], xy[0] + half[0]), max(xy[1] - half[1], xy[1] + half[1]),
                           st.elevation + h])
            # room for the panel, the unit and its clear space in front, and a walker behind
            back_m, front_m = (0.5, 1.15) if front.sum() > 0 else (1.15, 0.5)  # the unit's side gets the clear space
            need_lo = lo[:2] - np.abs(front) * back_m - 0.2 * np.abs(along)
            need_hi = hi[:2] + np.abs(front) * front_m + 0.2 * np.abs(along)
            if not _walkable(grid, np.append(need_lo, 0), np.append(need_hi, 0)):
                continue
            if overlaps(b, np.append(need_lo, st.elevation), np.append(need_hi, st.elevation + h), set(), pad=0.05):
                continue
            if any(np.all(need_lo < p_hi) and np.all(need_hi > p_lo) for p_lo, p_hi in panels):
                continue  # panels belong to no object: overlaps does not see them
            if _blocks(zones, np.append(need_lo, 0), np.append(need_hi, 0)):
                continue  # in front of another unit
            if not _clear_of_cameras(cams, np.append(need_lo, st.elevation), np.append(need_hi, st.elevation + h), 0.3):
                continue
            b.box(tuple(lo), tuple(hi), wall_mat)
            panels.append((need_lo - 0.3, need_hi + 0.3))
            q = _quarter(front)
            origin = xy + front * t / 2 - LOCAL_X[q] * 0.08  # the unit's back on the panel's face, centred
            A.fire_extinguisher(b, Placement((float(origin[0]), float(origin[1]), float(st.elevation)), q))
            unit = b.objects[-1].id
            entry = {"kind": "partition", "unit": unit, "panel": [round(float(v), 3) for v in (*lo, *hi)]}
            if len(out) % 2 == 1:
                ob = build_front_obstacle(b, origin, front, q, st, rng, obstacle_kinds(scene.classes)[0])
                entry.update({"rule": RULE_OF_KIND["obstruction"], "object": unit, "obstacle": ob})
            out.append(entry)
    return out


def build_front_obstacle(b, origin, front, q, st, rng, kind: str) -> int:
    from splatscan.synthetic.builder import Placement

    depth = 0.3
    hd = OBSTACLE_HALF_M[kind][1]
    centre = origin + LOCAL_X[q] * 0.08 + front * (0.16 + depth + hd)
    build_obstacle(b, kind, Placement((float(centre[0]), float(centre[1]), float(st.elevation)), q), rng)
    return b.objects[-1].id
