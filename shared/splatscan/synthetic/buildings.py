"""Seeded multi-room layouts: ``offices`` (a corridor with enclosed offices off it) and
``storeys`` (two storeys joined by a stairwell).

Rooms are separate free-space rectangles with a wall between them; an open doorway is a
rectangle through that wall (0.9-1.2 m wide) that belongs to no room, as in
``layouts.office_layout``. The objects are the office preset's (OFFICE_CLASSES): desks with
their kit, meeting tables, kitchens, and the office wall-items chooser on the walls, plus a
door leaf opened flat against the wall beside every doorway. The layout does not depend on
the size: the drone's tour (``Layout.waypoints``) enters every room, and the scene builder
stretches the step between timesteps so that even a tiny scan flies the whole tour once.
"""

from __future__ import annotations

import numpy as np

from splatscan.synthetic import assets as A
from splatscan.synthetic.builder import Material, Placement, SceneBuilder
from splatscan.synthetic.layouts import Layout, place_desk, place_kitchen, structure_materials, wall_items_open
from splatscan.synthetic.rooms import StoreyInfo
from splatscan.synthetic.structure import RES, Building, FloorPlan, WallSegment

STAIR_MAT = Material((0.55, 0.53, 0.5), 0.25, 3.0, 3)


def _q(v: float) -> float:
    """Snap to the floor plan's 5 cm raster (FloorPlan rounds its rectangles the same way)."""
    return float(round(float(v) / RES) * RES)


def _pack_range(b: SceneBuilder, seg: WallSegment, rng: np.random.Generator, choose, s0: float, s1: float,
                gap=(0.15, 1.0)) -> None:
    """``layouts._pack_wall`` between distances s0 and s1 along the segment."""
    s = s0 + rng.uniform(0, gap[1])
    while True:
        left = s1 - s
        item = choose(rng, left)
        if item is None:
            break
        width, build = item
        if width > left:
            s += 0.5
            if s > s1:
                break
            continue
        build(seg.placement(s))
        s += width + rng.uniform(*gap)


def _seg_end(seg: WallSegment) -> np.ndarray:
    return np.asarray(seg.start) + np.asarray(seg.along) * seg.length


def _in_rect(seg: WallSegment, rect, tol: float = 0.01) -> bool:
    x0, y0, x1, y1 = rect
    mid = np.asarray(seg.start) + np.asarray(seg.along) * seg.length / 2
    return x0 - tol <= mid[0] <= x1 + tol and y0 - tol <= mid[1] <= y1 + tol


def _furnish_walls(b: SceneBuilder, segs: list[WallSegment], plan: FloorPlan, rect, leaves: list, st: A.Style,
                   height: float, counts: dict, rng: np.random.Generator, skip=()) -> None:
    """Door leaves beside the room's doorways, then the office wall-items chooser on every wall
    of the room at least 1 m long (windows on exterior walls: nothing free behind them)."""
    for seg in segs:
        if not _in_rect(seg, rect) or seg.length < 1.0 or any(seg is s for s in skip):
            continue
        lo, hi = 0.5, seg.length - 0.5
        a, e = np.asarray(seg.start), _seg_end(seg)
        for edge, width, pane in leaves:
            if np.linalg.norm(e - edge) < 0.03 and seg.length >= width + 0.3:  # the doorway at the end
                s = seg.length - 0.05 - width
                A.door(b, seg.placement(s), st, width=width, pane=pane)
                hi = min(hi, s - 0.15)
            elif np.linalg.norm(a - edge) < 0.03 and seg.length >= width + 0.3:  # at the start
                A.door(b, seg.placement(0.05), st, width=width, pane=pane)
                lo = max(lo, 0.05 + width + 0.15)
        behind = a + np.asarray(seg.along) * seg.length / 2 - np.asarray(seg.normal) * 0.4
        exterior = not bool(plan.free_xy(behind[None])[0])
        if hi - lo > 0.2:
            _pack_range(b, seg, rng, wall_items_open(b, st, height, exterior, counts), lo, hi)


def _lamps(b: SceneBuilder, rect, z: float, height: float, spacing: float) -> None:
    x0, y0, x1, y1 = rect
    nx, ny = max(1, int((x1 - x0) / spacing)), max(1, int((y1 - y0) / spacing))
    for i in range(nx):
        for j in range(ny):
            A.ceiling_lamp(b, Placement((x0 + (i + 0.5) * (x1 - x0) / nx, y0 + (j + 0.5) * (y1 - y0) / ny, z), 0),
                           height, size=(0.6, 0.6))


def _office_room(b: SceneBuilder, rect, z: float, back_north: bool, st: A.Style, rng: np.random.Generator,
                 kit: dict) -> None:
    """One or two desks with their kit, backs 0.9 m from the back wall, chairs towards the door."""
    x0, y0, x1, y1 = rect
    dw = float(rng.choice([1.2, 1.4]))
    n = 2 if (x1 - x0) >= 2 * dw + 1.6 and rng.random() < 0.7 else 1
    xs = 0.5 * (x0 + x1) - n * dw / 2
    for i in range(n):
        if back_north:
            place_desk(b, Placement((xs + i * dw, y1 - 0.9 - 0.7, z), 0), st, dw, rng, kit)
        else:
            place_desk(b, Placement((xs + (i + 1) * dw, y0 + 0.9 + 0.7, z), 2), st, dw, rng, kit)
    if rng.random() < 0.4:
        A.trash_can(b, Placement((x0 + 0.3, (y1 - 0.3) if back_north else (y0 + 0.3), z), 0), (0.0, 0.0))


def _meeting_room(b: SceneBuilder, rect, z: float, st: A.Style, rng: np.random.Generator) -> None:
    """A table with chairs on both long sides in the middle of the room."""
    x0, y0, x1, y1 = rect
    tw = float(min(rng.choice([1.6, 2.0, 2.4]), (x1 - x0) - 2.0))
    tw = max(tw, 1.2)
    td = 0.9
    cx, cy = 0.5 * (x0 + x1), 0.5 * (y0 + y1)
    A.table(b, Placement((cx - tw / 2, cy - td / 2, z), 0), st, w=tw, d=td, label="table")
    for i in range(int(tw // 0.6)):
        x = cx - tw / 2 + 0.3 + i * 0.6
        if rng.random() < 0.85:
            A.chair(b, Placement((x, cy - td / 2 - 0.35, z), 0), st)
        if rng.random() < 0.85:
            A.chair(b, Placement((x, cy + td / 2 + 0.35, z), 2), st)


def _kit(rng: np.random.Generator) -> dict:
    return {"monitor": rng.uniform(0.7, 0.95), "dual": rng.uniform(0.0, 0.4), "chair": rng.uniform(0.75, 0.95)}


# --------------------------------------------------------------------------------------------- offices
def offices_layout(rng: np.random.Generator) -> Layout:
    """A straight corridor along x with 3-6 enclosed offices (3-5 m) on one or both sides, each
    joined to the corridor by an open doorway; the drone flies along the corridor and into and
    out of every office."""
    b = SceneBuilder()
    st = A.Style.sample(rng)
    height = float(rng.uniform(2.6, 3.0))
    cw = float(rng.choice([1.8, 2.0, 2.2]))
    t = float(rng.choice([0.1, 0.15, 0.2]))
    n = int(rng.integers(3, 7))
    both = n >= 4 or rng.random() < 0.5
    sides = ["n"] * (n - n // 2) + ["s"] * (n // 2) if both else ["n"] * n
    offices = []  # (rect, side, doorway rect, gap x0, gap)
    cursor = {"n": _q(rng.uniform(0.4, 1.0)), "s": _q(rng.uniform(0.4, 1.6))}
    for side in sides:
        w, d = _q(rng.uniform(3.0, 5.0)), _q(rng.uniform(3.0, 5.0))
        x0 = cursor[side]
        cursor[side] = _q(x0 + w + t)
        rect = (x0, cw + t, x0 + w, cw + t + d) if side == "n" else (x0, -t - d, x0 + w, -t)
        g = _q(rng.uniform(0.9, 1.2))
        gx = _q(rng.uniform(x0 + 0.5, x0 + w - 0.5 - g))
        door = (gx, cw - 0.05, gx + g, cw + t + 0.05) if side == "n" else (gx, -t - 0.05, gx + g, 0.05)
        offices.append((rect, side, door, gx, g))
    length = _q(max(cursor.values()) - t + rng.uniform(0.4, 1.0))
    corridor = (0.0, 0.0, length, cw)
    plan = FloorPlan([corridor] + [o[0] for o in offices] + [o[2] for o in offices], height)
    wall, floor, ceiling = structure_materials(rng)
    segs = plan.build(b, wall, floor, ceiling)
    rects = plan.rects
    corridor_r = rects[0]
    office_r = rects[1:1 + n]

    counts: dict = {"pane": False}
    kit = _kit(rng)
    meeting = int(rng.integers(n)) if n >= 4 else -1
    for k, ((_, side, _, gx, g), rect) in enumerate(zip(offices, office_r, strict=False)):
        wall_y = rect[1] if side == "n" else rect[3]
        leaf = (np.array([gx, wall_y]) if rng.random() < 0.5 else np.array([gx + g, wall_y]),
                float(min(g - 0.05, 1.0)), bool(rng.random() < 0.5))
        if k == meeting:
            _meeting_room(b, rect, 0.0, st, rng)
        else:
            _office_room(b, rect, 0.0, side == "n", st, rng, kit)
        _furnish_walls(b, segs, plan, rect, [leaf], st, height, counts, rng)
    _furnish_walls(b, segs, plan, corridor_r, [], st, height, counts, rng)

    spacing = float(rng.uniform(2.2, 3.0))
    for rect in office_r:
        _lamps(b, rect, 0.0, height, spacing)
    lamp_n = max(1, int(length / 2.8))
    for i in range(lamp_n):
        A.ceiling_lamp(b, Placement(((i + 0.5) * length / lamp_n, cw / 2, 0.0), 0), height, size=(0.6, 1.2))
    for x in (0.6, length - 0.6):
        if rng.random() < 0.8:
            A.exit_sign(b, Placement((x, cw / 2, 0.0), 1), height)

    # tour: along the corridor, into every office in order of its doorway and out again
    yc = cw / 2
    wp = [(0.7, yc)]
    order = sorted(range(n), key=lambda k: offices[k][3])
    names = []
    for k in order:
        rect, side, _, gx, g = offices[k]
        rect = office_r[k]
        xm = gx + g / 2
        sgn = 1.0 if side == "n" else -1.0
        y_in = (rect[1] + 0.9) if side == "n" else (rect[3] - 0.9)
        y_mid = 0.5 * (rect[1] + rect[3])
        xl, xr = rect[0] + 1.0, rect[2] - 1.0
        wp += [(xm, yc), (xm, y_in), (xl, y_mid + 0.25 * sgn), (xr, y_mid + 0.25 * sgn), (xm, y_in), (xm, yc)]
    wp.append((length - 0.7, yc))
    if rng.random() < 0.5:
        wp = wp[::-1]
    for k, rect in enumerate(office_r):
        names.append(("L0", f"office {k + 1}", [rect]))
    rooms = [("L0", "corridor", [corridor_r])] + names
    return Layout(b, plan, np.asarray(wp, np.float64), rooms=rooms,
                  storeys=[StoreyInfo("L0", 0, 0.0, plan.height)])


# --------------------------------------------------------------------------------------------- storeys
def _chain(x_start: float, y_lo: float, y_hi: float, n: int, t: float, rng: np.random.Generator):
    """n rooms in a row along +x from x_start, each overlapping [y_lo, y_hi] (the doorway band
    of the previous one), with doorways between neighbours: ([rects], [(doorway rect, y of its
    middle)])."""
    rooms: list[tuple[float, float, float, float]] = []
    doors: list[tuple[tuple[float, float, float, float], float, float, float]] = []
    x = x_start
    for k in range(n):
        w, d = _q(rng.uniform(3.5, 5.0)), _q(rng.uniform(4.0, 5.5))
        if k == 0:
            y0 = _q(rng.uniform(y_hi - d, y_lo))
            rooms.append((x, y0, x + w, y0 + d))
        else:
            prev = rooms[-1]  # the room before this one, whose doorway band it overlaps
            y0 = _q(rng.uniform(prev[1] - 1.0, prev[1] + 1.0))
            y0 = min(max(y0, prev[1] - d + 2.2), prev[3] - 2.2)
            rect = (x, y0, x + w, y0 + d)
            lo = max(prev[1], rect[1]) + 0.4
            hi = min(prev[3], rect[3]) - 0.4
            g = _q(rng.uniform(0.9, 1.2))
            gy = _q(rng.uniform(lo, max(lo, hi - g)))
            doors.append(((prev[2] - 0.05, gy, rect[0] + 0.05, gy + g), gy + g / 2, gy, g))
            rooms.append(rect)
        x = _q(x + w + t)
    return rooms, doors


def storeys_layout(rng: np.random.Generator) -> Layout:
    """Two storeys, L0 and L1 (L1's floor on a 0.3 m slab over L0's ceiling), each with a
    stairwell and 2-3 rooms in a row off it; a straight stair in the stairwell rises through an
    opening in the slab. The drone flies through L0's rooms, up the stairs and through L1's."""
    b = SceneBuilder()
    st = A.Style.sample(rng)
    h0, h1 = _q(rng.uniform(2.6, 3.0)), _q(rng.uniform(2.6, 3.0))
    slab = 0.3
    z1 = h0 + slab
    t = float(rng.choice([0.15, 0.2]))
    hw = float(rng.choice([2.2, 2.4, 2.6]))
    n_steps = int(np.ceil(z1 / 0.19))
    rise, going = z1 / n_steps, 0.25
    run = n_steps * going
    entrance, landing = 1.8, 2.0
    hall0 = (0.0, 0.0, hw, entrance + run)  # entrance zone + the stair
    hall1 = (0.0, entrance, hw, entrance + run + landing)  # the void over the stair + the landing
    n0, n1 = int(rng.integers(2, 4)), int(rng.integers(2, 4))
    rooms0, doors0 = _chain(hw + t, 0.2, entrance - 0.2, n0, t, rng)
    rooms1, doors1 = _chain(hw + t, entrance + run + 0.2, hall1[3] - 0.2, n1, t, rng)

    def hall_door(room, y_lo, y_hi):
        g = _q(rng.uniform(0.9, 1.2))
        lo, hi = max(y_lo, room[1] + 0.3), min(y_hi, room[3] - 0.3)
        gy = _q(rng.uniform(lo, max(lo, hi - g)))
        return (hw - 0.05, gy, room[0] + 0.05, gy + g), gy + g / 2, gy, g

    hd0 = hall_door(rooms0[0], 0.2, entrance - 0.2)
    hd1 = hall_door(rooms1[0], entrance + run + 0.2, hall1[3] - 0.2)
    plan0 = FloorPlan([hall0] + rooms0 + [hd0[0]] + [d[0] for d in doors0], h0, z0=0.0)
    plan1 = FloorPlan([hall1] + rooms1 + [hd1[0]] + [d[0] for d in doors1], h1, z0=z1)
    hole = (0.0, entrance, hw, entrance + run)
    building = Building([plan0, plan1], openings=[(0, hole)], slab=slab)
    wall, floor, ceiling = structure_materials(rng)
    segs0, segs1 = building.build(b, wall, floor, ceiling)
    for k in range(n_steps):  # solid steps from the floor up, structure (no object)
        b.box((0.0, entrance + k * going, 0.0), (hw, entrance + (k + 1) * going, (k + 1) * rise), STAIR_MAT)

    counts: dict = {"pane": False}
    kit = _kit(rng)
    spacing = float(rng.uniform(2.2, 3.0))
    storey_rooms = []
    for plan, segs, _hall, rooms, doors, hd, z, h in ((plan0, segs0, hall0, rooms0, doors0, hd0, 0.0, h0),
                                                      (plan1, segs1, hall1, rooms1, doors1, hd1, z1, h1)):
        rr = plan.rects
        hall_r, room_r = rr[0], rr[1:1 + len(rooms)]
        kinds = ["office", "meeting", "kitchen"]
        rng.shuffle(kinds)
        for k, rect in enumerate(room_r):
            # a door leaf beside the doorway on the room's west wall (the way in from the hall)
            d = hd if k == 0 else doors[k - 1]
            _, _, gy, g = d
            edge = np.array([rect[0], gy] if rng.random() < 0.5 else [rect[0], gy + g])
            leaf = (edge, float(min(g - 0.05, 1.0)), bool(rng.random() < 0.5))
            kind = kinds[k % 3]
            kitchen_seg = None
            if kind == "office":
                _office_room(b, rect, z, bool(rng.random() < 0.5), st, rng, kit)
            elif kind == "meeting":
                _meeting_room(b, rect, z, st, rng)
            else:
                cand = [s for s in segs if _in_rect(s, rect) and abs(s.normal[0]) < 0.5 and s.length >= 2.0]
                if cand:
                    kitchen_seg = max(cand, key=lambda s: s.length)
                    place_kitchen(b, kitchen_seg, st, rng)
                A.table(b, Placement((0.5 * (rect[0] + rect[2]) - 0.4, 0.5 * (rect[1] + rect[3]) - 0.4, z), 0), st,
                        w=0.8, d=0.8, label="table")
            _furnish_walls(b, segs, plan, rect, [leaf], st, h, counts, rng,
                           skip=(kitchen_seg,) if kitchen_seg is not None else ())
            _lamps(b, rect, z, h, spacing)
        # the stairwell: safety kit by the way in, an exit sign, lamps
        y_way = 0.0 if z == 0.0 else entrance + run  # where the floor of the stairwell is
        A.fire_extinguisher(b, Placement((0.0, y_way + 0.7, z), 3))
        A.fire_alarm(b, Placement((0.0, y_way + 1.5, z), 3))
        A.exit_sign(b, Placement((hw / 2, hd[1], z), 1), h)
        if z == 0.0:
            _lamps(b, (0.0, 0.0, hw, entrance), z, h, 3.0)
        else:
            _lamps(b, hall_r, z, h, 3.0)
        names = [("stairwell", [hall_r])] + [(f"room {k + 1}", [r]) for k, r in enumerate(room_r)]
        storey_rooms.append((names, hd, doors, room_r, hall_r))

    wp = _storeys_tour(storey_rooms, hw, t, entrance, run, z1)
    rooms = [("L0", n_, r_) for n_, r_ in storey_rooms[0][0]] + [("L1", n_, r_) for n_, r_ in storey_rooms[1][0]]
    storeys = [StoreyInfo("L0", 0, 0.0, h0), StoreyInfo("L1", 1, z1, h1)]
    return Layout(b, building, np.asarray(wp, np.float64), rooms=rooms, storeys=storeys)


def _storeys_tour(storey_rooms: list, hw: float, t: float, entrance: float, run: float,
                  z1: float) -> list[tuple[float, float, float]]:
    """The drone's waypoints: L0's far room -> ... -> stairwell -> up the stairs -> L1's rooms
    to the far one. ``storey_rooms``: per storey (names, hall doorway, doorways, rooms, hall)."""
    (_, hd0_, doors0_, r0, _), (_, hd1_, doors1_, r1, _) = storey_rooms
    xm = hw / 2
    wp = []
    for k in range(len(r0) - 1, -1, -1):  # L0, far room first
        rect = r0[k]
        cy = 0.5 * (rect[1] + rect[3])
        if k + 1 < len(r0):  # in through the doorway from the room east of this one
            wp += [(rect[2] + t / 2, doors0_[k][1], 0.0), (rect[2] - 0.8, doors0_[k][1], 0.0)]
        wp += [(rect[2] - 1.0, cy, 0.0), (rect[0] + 1.0, cy, 0.0)]
        yd = (hd0_ if k == 0 else doors0_[k - 1])[1]
        wp += [(rect[0] + 0.8, yd, 0.0), (rect[0] - t / 2, yd, 0.0)]
    wp += [(xm, hd0_[1], 0.0), (xm, entrance - 0.2, 0.0), (xm, entrance, 0.0), (xm, entrance + run, z1),
           (xm, entrance + run + 0.6, z1)]
    for k, rect in enumerate(r1):
        yd = (hd1_ if k == 0 else doors1_[k - 1])[1]
        cy = 0.5 * (rect[1] + rect[3])
        wp += [(rect[0] - t / 2, yd, z1), (rect[0] + 0.8, yd, z1), (rect[0] + 1.0, cy, z1), (rect[2] - 1.0, cy, z1)]
        if k + 1 < len(r1):
            yn = doors1_[k][1]
            wp += [(rect[2] - 0.8, yn, z1)]
    return wp


# --------------------------------------------------------------------------------------------- dense office
def _desk_rows(b: SceneBuilder, x0: float, x1: float, rows: list[float], st: A.Style, rng: np.random.Generator,
               kit: dict) -> None:
    """Back-to-back rows of 0.76 m desks centred on each of ``rows`` (y), chairs in the aisles."""
    dw = float(rng.choice([1.2, 1.4]))
    n = int((x1 - x0) // dw)
    xs = x0 + ((x1 - x0) - n * dw) / 2
    for pc in rows:
        for i in range(n):
            x = xs + i * dw
            if rng.random() < 0.92:
                place_desk(b, Placement((x, pc - 0.7, 0.0), 0), st, dw, rng, kit, top_m=0.76)
            if rng.random() < 0.92:
                place_desk(b, Placement((x + dw, pc + 0.7, 0.0), 2), st, dw, rng, kit, top_m=0.76)


def dense_office_layout(rng: np.random.Generator) -> Layout:
    """An 18 m x 10 m open-plan office packed with back-to-back desk rows (0.76 m tops: more
    desk top than floor in view around every aisle), a free-standing 1.5 m partition with
    benches along it, and a breakroom behind a wall with a doorway (counter run, table,
    benches): the floor finder's hard case, as 3D scans of working offices are."""
    b = SceneBuilder()
    st = A.Style.sample(rng)
    height = _q(rng.uniform(2.7, 3.0))
    open_r = (0.0, 0.0, 13.9, 10.0)
    break_r = (14.1, 0.0, 18.0, 10.0)
    door_y = _q(rng.uniform(3.5, 5.5))
    gap = (13.85, door_y, 14.15, door_y + 1.2)
    plan = FloorPlan([open_r, break_r, gap], height)
    wall, floor, ceiling = structure_materials(rng)
    segs = plan.build(b, wall, floor, ceiling)
    kit = _kit(rng)
    _desk_rows(b, 1.0, 12.9, [2.6, 5.6], st, rng, kit)
    # the partition: a free-standing panel north of the desks, benches on its south face
    px0, px1, py = 1.5, _q(rng.uniform(7.5, 10.0)), 8.6
    b.box((px0, py, 0.0), (px1, py + 0.06, 1.5), wall)
    x = px0 + 0.3
    while x + 1.5 <= px1 - 0.2:
        if rng.random() < 0.7:
            A.bench(b, Placement((x + 1.5, py, 0.0), 2), st)
        x += 1.9
    kitchen = max((s for s in segs if _in_rect(s, break_r) and abs(s.normal[0]) > 0.5 and s.start[0] > 17.0),
                  key=lambda s: s.length, default=None)
    if kitchen is not None:
        place_kitchen(b, kitchen, st, rng)
    _meeting_room(b, (break_r[0], 2.5, break_r[2] - 0.8, 7.5), 0.0, st, rng)
    A.bench(b, Placement((break_r[0] + 0.4, 0.05, 0.0), 0), st)
    A.trash_can(b, Placement((break_r[0] + 0.3, 9.5, 0.0), 0), (0.0, 0.0))
    counts: dict = {"pane": False}
    for rect in (open_r, break_r):
        _furnish_walls(b, segs, plan, rect, [], st, height, counts, rng, skip=[kitchen] if kitchen else [])
    _lamps(b, open_r, 0.0, height, 2.6)
    _lamps(b, break_r, 0.0, height, 2.6)
    aisles = [1.1, 4.1, 7.1]
    wp = []
    for k, y in enumerate(aisles):
        wp += [(1.0, y), (12.9, y)] if k % 2 == 0 else [(12.9, y), (1.0, y)]
    wp += [(12.9, door_y + 0.6), (15.0, door_y + 0.6), (15.2, 1.5), (16.8, 1.5), (16.8, 8.5), (15.2, 8.5)]
    rooms = [("L0", "open plan", [plan.rects[0]]), ("L0", "breakroom", [plan.rects[1]])]
    return Layout(b, plan, np.asarray(wp, np.float64), rooms=rooms, storeys=[StoreyInfo("L0", 0, 0.0, plan.height)])
