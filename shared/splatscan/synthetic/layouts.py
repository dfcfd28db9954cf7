"""Seeded floor plans and object placement for the two presets.

``corridor`` mirrors the paper's Cory 3rd Floor: three interconnected corridors (a U or a Z,
by seed) lined with rows of identical doors, some with a window in the door, windows, fire
alarms and extinguishers, drinking fountains, televisions, exit signs and ceiling lamps.
``office`` mirrors Cory 307: two open-plan rooms joined by a breakroom, with pods of
identical desks carrying monitors, keyboards and mice (touching objects), chairs, cabinets,
and the breakroom's kitchen run. Sizes scale with the requested path length so that the
trajectory covers the space with a second pass.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from splatscan.synthetic import assets as A
from splatscan.synthetic.builder import Material, Placement, SceneBuilder
from splatscan.synthetic.rooms import StoreyInfo
from splatscan.synthetic.structure import Building, FloorPlan, WallSegment

CORRIDOR_CLASSES = ["door", "drinking fountain", "exit sign", "fire alarm", "fire extinguisher", "lamp",
                    "television", "window"]
OFFICE_CLASSES = ["bench", "bottle", "chair", "computer keyboard", "computer monitor", "computer mouse",
                  "cupboard", "desk", "door", "exit sign", "file cabinet", "fire alarm", "fire extinguisher",
                  "headphones", "ladder", "lamp", "laptop", "microwave", "mug", "oven", "poster", "printer",
                  "refrigerator", "sink", "table", "telephone", "trash can", "whiteboard", "window"]


@dataclass
class Layout:
    builder: SceneBuilder
    plan: FloorPlan | Building
    waypoints: np.ndarray  # [K, 2] xy the drone flies through, in order ([K, 3]: + the floor's z there)
    rooms: list = field(default_factory=list)  # [(storey id, name, [free rects])] (gt/rooms.json)
    storeys: list = field(default_factory=list)  # [StoreyInfo]


def structure_materials(rng: np.random.Generator) -> tuple[Material, Material, Material]:
    wall = Material(tuple((np.array([0.82, 0.8, 0.74]) * rng.uniform(0.85, 1.05)).clip(0, 1).round(3).tolist()),
                    0.22, 2.2, 0)
    floor = Material(tuple((np.array([0.45, 0.42, 0.38]) * rng.uniform(0.7, 1.2)).clip(0, 1).round(3).tolist()),
                     0.35, 1.6, 3)
    ceiling = Material((0.88, 0.88, 0.86), 0.2, 1.65, 3)
    return wall, floor, ceiling


def _pack_wall(b: SceneBuilder, seg: WallSegment, rng: np.random.Generator, choose, margin: float = 0.45,
               gap=(0.15, 1.0)) -> None:
    """Walk along a wall segment, asking ``choose(rng, room_left) -> (width, build(at)) | None``."""
    s = margin + rng.uniform(0, gap[1])
    while True:
        left = seg.length - margin - s
        item = choose(rng, left)
        if item is None:
            break
        width, build = item
        if width > left:
            s += 0.5
            if s > seg.length - margin:
                break
            continue
        build(seg.placement(s))
        s += width + rng.uniform(*gap)


# --------------------------------------------------------------------------------------------- corridor
def corridor_layout(path_length: float, rng: np.random.Generator) -> Layout:
    b = SceneBuilder()
    st = A.Style.sample(rng)
    height = float(rng.uniform(2.6, 3.0))
    width = float(rng.choice([1.8, 2.0, 2.2, 2.4]))
    forward = max(path_length / 1.6, 6.0)
    main = max(float(rng.uniform(6.0, 11.0)), forward * rng.uniform(0.4, 0.55))
    arm_a = max(float(rng.uniform(3.0, 6.0)), (forward - main) * rng.uniform(0.35, 0.65))
    arm_b = max(float(rng.uniform(3.0, 6.0)), forward - main - arm_a)
    shape = "U" if rng.random() < 0.6 else "Z"
    w = width
    # main corridor along x at y in [0, w]; arm A goes -y or +y from x in [0, w]; arm B at the far end
    main_rect = (0.0, 0.0, main, w)
    sa = -1 if rng.random() < 0.5 else 1
    sb = sa if shape == "U" else -sa
    rect_a = (0.0, -arm_a, w, 0.0) if sa < 0 else (0.0, w, w, w + arm_a)
    rect_b = (main - w, -arm_b, main, 0.0) if sb < 0 else (main - w, w, main, w + arm_b)
    plan = FloorPlan([main_rect, rect_a, rect_b], height)
    wall, floor, ceiling = structure_materials(rng)
    segs = plan.build(b, wall, floor, ceiling)

    door_w = float(rng.choice([0.9, 1.0]))
    pane_rate = rng.uniform(0.25, 0.6)
    exterior = set(rng.choice(len(segs), size=max(1, len(segs) // 3), replace=False).tolist())
    counts = {"fountain": 0, "tv": 0}
    max_fountain = int(rng.integers(1, 3 + int(forward // 25)))
    max_tv = int(rng.integers(1, 2 + int(forward // 20)))

    def chooser(seg_index):
        def choose(rng, left):
            if left < 0.2:
                return None
            r = rng.random()
            if seg_index in exterior and r < 0.3:
                ww = float(rng.uniform(1.0, 1.8))
                return ww, lambda at: A.window(b, at, st, width=ww, height=float(rng.uniform(0.9, 1.3)),
                                                sill=float(rng.uniform(0.8, 1.0)))
            if r < 0.62 or not counts.get("pane"):
                pane = bool(rng.random() < pane_rate) or not counts.get("pane")  # at least one nested window
                counts["pane"] = counts.get("pane", False) or pane

                def build_door(at, pane=pane):
                    A.door(b, at, st, width=door_w, pane=pane)
                    if rng.random() < 0.25 and height > 2.5:
                        A.wall_exit_sign(b, _shift(at, door_w / 2 - 0.16), 2.2)
                    if rng.random() < 0.35:  # alarm or extinguisher right next to the door
                        if rng.random() < 0.6:
                            A.fire_alarm(b, _shift(at, door_w + 0.15))
                        else:
                            A.fire_extinguisher(b, _shift(at, door_w + 0.12))
                return door_w + 0.4, build_door
            if r < 0.72:
                return 0.1, lambda at: A.fire_alarm(b, at)
            if r < 0.8:
                return 0.2, lambda at: A.fire_extinguisher(b, at)
            if r < 0.87 and counts["fountain"] < max_fountain:
                counts["fountain"] += 1
                return 0.5, lambda at: A.drinking_fountain(b, at)
            if r < 0.93 and counts["tv"] < max_tv:
                counts["tv"] += 1
                tw = float(rng.choice([0.9, 1.1, 1.3]))
                return tw, lambda at: A.television(b, at, width=tw, z=float(rng.uniform(1.4, 1.7)))
            return float(rng.uniform(0.3, 1.5)), lambda at: None  # bare wall
        return choose

    for k, seg in enumerate(segs):
        if seg.length >= 1.0:
            _pack_wall(b, seg, rng, chooser(k))

    # ceiling lamps along each corridor's centre line, identical and evenly spaced
    spacing = float(rng.uniform(2.4, 3.4))
    lamp_size = (0.6, 1.2) if rng.random() < 0.5 else (0.6, 0.6)
    for x0, y0, x1, y1 in plan.rects:
        along_x = (x1 - x0) >= (y1 - y0)
        length = max(x1 - x0, y1 - y0)
        n = max(1, int(length / spacing))
        for i in range(n):
            s = (i + 0.5) * length / n
            c = (x0 + s, 0.5 * (y0 + y1)) if along_x else (0.5 * (x0 + x1), y0 + s)
            A.ceiling_lamp(b, Placement((c[0], c[1], 0.0), 0 if along_x else 1), height, size=lamp_size)
    # exit signs hung at the two junctions, facing along the main corridor
    for x in (w / 2, main - w / 2):
        if rng.random() < 0.8:
            A.exit_sign(b, Placement((x + rng.uniform(-0.3, 0.3), w / 2 + 0.3, 0.0), 1), height)

    # waypoints: down arm A, along main, up arm B
    ya_end = (-arm_a + 0.8) if sa < 0 else (w + arm_a - 0.8)
    yb_end = (-arm_b + 0.8) if sb < 0 else (w + arm_b - 0.8)
    wp = np.array([[w / 2, ya_end], [w / 2, w / 2], [main - w / 2, w / 2], [main - w / 2, yb_end]])
    if rng.random() < 0.5:  # start from either end
        wp = wp[::-1].copy()
    return Layout(b, plan, wp, rooms=[("L0", "corridor", list(plan.rects))],
                  storeys=[StoreyInfo("L0", 0, 0.0, plan.height)])


def _shift(at: Placement, dx: float) -> Placement:
    c, s = [(1, 0), (0, 1), (-1, 0), (0, -1)][at.quarter % 4]
    o = at.origin
    return Placement((o[0] + c * dx, o[1] + s * dx, o[2]), at.quarter)


def _local(at: Placement, dx: float, dy: float) -> Placement:
    c, s = [(1, 0), (0, 1), (-1, 0), (0, -1)][at.quarter % 4]
    o = at.origin
    return Placement((o[0] + c * dx - s * dy, o[1] + s * dx + c * dy, o[2]), at.quarter)



# --------------------------------------------------------------------------------------------- office
AISLE_PITCH = 3.0  # metres between the centre lines of neighbouring aisles (a desk pod between)
EDGE = 1.1  # aisle distance from the walls


def _room_dims(path: float, rng: np.random.Generator) -> tuple[float, float, int]:
    """(width, depth, aisles) of an open-plan room whose serpentine is about ``path`` long."""
    best: tuple[float, float, float, int] | None = None
    for n_a in range(2, 12):
        depth = 2 * EDGE + (n_a - 1) * AISLE_PITCH
        width = (path - (n_a - 1) * AISLE_PITCH) / n_a + 2 * EDGE
        width = max(width, 5.0)
        score = abs(width / depth - rng.uniform(1.2, 1.6))
        if best is None or score < best[0]:
            best = (score, width, depth, n_a)
    assert best is not None  # the loop ran
    _, width, depth, n_a = best
    return float(np.round(width / 0.05) * 0.05), float(depth), n_a


def place_desk(b: SceneBuilder, at: Placement, st: A.Style, dw: float, rng: np.random.Generator, kit: dict,
          top_m: float | None = None) -> None:
    """A desk with what sits on and around it (touching objects: monitor, keyboard, mouse);
    ``top_m``: its top's height (the table's default when None)."""
    if top_m is None:
        _, h = A.table(b, at, st, w=dw, d=0.7, label="desk")
    else:
        _, h = A.table(b, at, st, w=dw, d=0.7, label="desk", h=top_m)
    spots = [(0.2, 0.5), (dw - 0.2, 0.5), (0.2, 0.2), (dw - 0.2, 0.2)]
    rng.shuffle(spots)
    if rng.random() < kit["monitor"]:
        if rng.random() < kit["dual"]:
            A.monitor(b, at, dw / 2 - 0.3, 0.5, h)
            A.monitor(b, at, dw / 2 + 0.3, 0.5, h)
        else:
            A.monitor(b, at, dw / 2 + rng.uniform(-0.1, 0.1), 0.5, h)
        if rng.random() < 0.92:
            kx = dw / 2 + rng.uniform(-0.08, 0.05)
            A.keyboard(b, at, kx, 0.22, h)
            if rng.random() < 0.85:
                A.mouse(b, at, kx + 0.22 + 0.045 + rng.uniform(0.0, 0.04), 0.22, h)
    elif rng.random() < 0.6:
        A.laptop(b, at, dw / 2, 0.3, h)
    for name, p in (("telephone", 0.3), ("mug", 0.35), ("bottle", 0.25), ("headphones", 0.15)):
        if spots and rng.random() < p:
            x, y = spots.pop()
            {"telephone": lambda x=x, y=y: A.telephone(b, at, x, y, h),
             "mug": lambda x=x, y=y: A.mug(b, at, x, y, h, rng),
             "bottle": lambda x=x, y=y: A.bottle(b, at, x, y, h, rng),
             "headphones": lambda x=x, y=y: A.headphones(b, at, x, y, h)}[name]()
    if rng.random() < kit["chair"]:
        A.chair(b, _local(at, dw / 2 + rng.uniform(-0.25, 0.25), -0.3 - rng.uniform(0.0, 0.25)), st)
    if rng.random() < 0.3:
        A.file_cabinet(b, _local(at, dw - 0.5, 0.05), st, drawers=2)
    elif rng.random() < 0.3:
        A.trash_can(b, at, (0.25, 0.45))


def _open_plan(b: SceneBuilder, rect, n_aisles: int, st: A.Style, rng: np.random.Generator) -> list[float]:
    """Pods of identical desks between the aisles; returns the aisles' y."""
    x0, y0, x1, y1 = rect
    dw = float(rng.choice([1.2, 1.4, 1.6]))
    kit = {"monitor": rng.uniform(0.7, 0.95), "dual": rng.uniform(0.0, 0.4), "chair": rng.uniform(0.7, 0.95)}
    aisles = [y0 + EDGE + k * AISLE_PITCH for k in range(n_aisles)]
    usable = (x1 - x0) - 2 * (EDGE + 0.1)
    n_desks = int(usable // dw)
    gap_at = int(rng.integers(1, n_desks)) if n_desks >= 4 and rng.random() < 0.5 else -1
    for k in range(n_aisles - 1):
        pc = 0.5 * (aisles[k] + aisles[k + 1])
        xs = x0 + EDGE + 0.1 + (usable - n_desks * dw - (0.9 if gap_at > 0 else 0)) / 2
        for i in range(n_desks):
            x = xs + i * dw + (0.9 if 0 < gap_at <= i else 0.0)
            if rng.random() < 0.9:
                place_desk(b, Placement((x, pc - 0.7, 0.0), 0), st, dw, rng, kit)
            if rng.random() < 0.9:
                place_desk(b, Placement((x + dw, pc + 0.7, 0.0), 2), st, dw, rng, kit)
    return aisles


def wall_items_open(b: SceneBuilder, st: A.Style, height: float, windows: bool, counts: dict):
    def choose(rng, left):
        if left < 0.2:
            return None
        r = rng.random()
        if windows and r < 0.35:
            ww = float(rng.uniform(1.2, 2.0))
            return ww, lambda at: A.window(b, at, st, width=ww, height=float(rng.uniform(1.0, 1.4)),
                                            sill=float(rng.uniform(0.85, 1.0)))
        r = rng.random()
        if r < 0.18 or not counts.get("pane"):  # every office has a door with a window in it
            pane = bool(rng.random() < 0.5) or not counts.get("pane")
            counts["pane"] = True

            def build(at, pane=pane):
                A.door(b, at, st, width=0.9, pane=pane)
                if rng.random() < 0.4:
                    A.wall_exit_sign(b, _shift(at, 0.29), 2.2)
                if rng.random() < 0.4:
                    A.fire_alarm(b, _shift(at, 1.05))
            return 1.3, build
        if r < 0.26:
            ww = float(rng.choice([1.2, 1.8, 2.4]))
            return ww, lambda at: A.whiteboard(b, at, st, width=ww)
        if r < 0.4:
            return 0.8, lambda at: A.poster(b, at, rng)
        if r < 0.52:
            ww = float(rng.choice([0.8, 1.2, 1.6]))
            return ww, lambda at: A.cupboard(b, at, st, width=ww, height=float(rng.uniform(1.8, 2.1)))
        if r < 0.62:
            nn = int(rng.integers(1, 4))

            def build_cab(at, nn=nn):
                for i in range(nn):
                    A.file_cabinet(b, _shift(at, 0.44 * i), st, drawers=int(rng.integers(3, 5)))
            return 0.44 * nn, build_cab
        if r < 0.68 and counts.get("printer", 0) < 3:
            counts["printer"] = counts.get("printer", 0) + 1

            def build_printer(at):
                _, h = A.table(b, at, st, w=0.8, d=0.6, label="table", h=0.7)
                A.printer(b, at, 0.4, 0.3, h)
            return 0.8, build_printer
        if r < 0.71 and counts.get("ladder", 0) < 1:
            counts["ladder"] = 1
            return 0.5, lambda at: A.ladder(b, at)
        if r < 0.75 and counts.get("bench", 0) < 2:
            counts["bench"] = counts.get("bench", 0) + 1
            return 1.5, lambda at: A.bench(b, at, st)
        if r < 0.8:
            return 0.1, lambda at: A.fire_alarm(b, at)
        if r < 0.85:
            return 0.2, lambda at: A.fire_extinguisher(b, at)
        if r < 0.88:
            return 0.5, lambda at: A.floor_lamp(b, _local(at, 0.25, 0.3))
        if r < 0.91:
            return 0.35, lambda at: A.trash_can(b, at)
        return float(rng.uniform(0.3, 1.2)), lambda at: None
    return choose


def place_kitchen(b: SceneBuilder, seg: WallSegment, st: A.Style, rng: np.random.Generator) -> None:
    """Lower cupboards under a counter (the counter belongs to no object), sink, oven,
    microwave on the counter, upper cupboards, and a refrigerator at the end."""
    length = seg.length - 0.9
    s = 0.45
    modules: list[str] = []
    used = 0.0
    plan = ["cupboard", "sink", "cupboard", "oven", "cupboard", "cupboard"]
    rng.shuffle(plan)
    for m in plan:
        w = 0.6
        if used + w > length - 0.8:
            break
        modules.append(m)
        used += w
    counter_mat = Material((0.3, 0.3, 0.32), 0.3, 8.0)
    at = seg.placement(s)
    if used > 0:
        b.box((0, 0, 0.88), (used, 0.62, 0.92), counter_mat, at=at)
    micro_done = False
    x = 0.0
    for m in modules:
        if m == "oven":
            A.oven(b, at, x)
        else:
            A.cupboard(b, _shift(at, x), st, width=0.6, height=0.88, depth=0.6)
            if m == "sink":
                A.sink(b, at, x, 0.92)
            elif not micro_done and rng.random() < 0.7:
                A.microwave(b, at, x + 0.05, 0.92)
                micro_done = True
        x += 0.6
    if used > 1.0:
        A.cupboard(b, _shift(at, 0.0), st, width=min(used, 1.8), height=0.7, depth=0.35, z0=1.5)
    if used + 0.8 <= length:
        A.refrigerator(b, _shift(at, used + 0.05))


def office_layout(path_length: float, rng: np.random.Generator) -> Layout:
    b = SceneBuilder()
    st = A.Style.sample(rng)
    height = float(rng.uniform(2.7, 3.1))
    forward = max(path_length / 1.4, 8.0)
    wa, da, na = _room_dims(forward * 0.45, rng)
    wc, dc, nc = _room_dims(forward * 0.45, rng)
    wb, db = float(rng.uniform(4.0, 5.5)), float(rng.uniform(4.0, 5.5))
    wb, db = round(wb / 0.05) * 0.05, round(db / 0.05) * 0.05
    wall_t = 0.2
    ra = (0.0, 0.0, wa, da)
    yb = float(np.round(rng.uniform(-0.5, max(-0.4, da - db + 0.5)) / 0.05) * 0.05)
    rb = (wa + wall_t, yb, wa + wall_t + wb, yb + db)
    xc = wa + wall_t + wb + wall_t
    rc = (xc, 0.0, xc + wc, dc)

    def doorway(left, right):
        lo = max(left[1], right[1]) + 0.6
        hi = min(left[3], right[3]) - 1.8
        y = float(np.round(rng.uniform(lo, max(lo, hi)) / 0.05) * 0.05)
        return (left[2] - 0.05, y, right[0] + 0.05, y + 1.2), y + 0.6

    gab, yab = doorway(ra, rb)
    gbc, ybc = doorway(rb, rc)
    plan = FloorPlan([ra, rb, rc, gab, gbc], height)
    wall, floor, ceiling = structure_materials(rng)
    segs = plan.build(b, wall, floor, ceiling)

    aisles_a = _open_plan(b, ra, na, st, rng)
    aisles_c = _open_plan(b, rc, nc, st, rng)
    # breakroom: a table with chairs in the middle, the kitchen run on its longest free wall
    in_b = [s for s in segs if rb[0] - 0.01 <= s.start[0] <= rb[2] + 0.01 and rb[1] - 0.01 <= s.start[1] <= rb[3] + 0.01
            and abs(s.normal[0]) < 0.5]
    kitchen_seg = max(in_b, key=lambda s: s.length) if in_b else None
    if kitchen_seg is not None:
        place_kitchen(b, kitchen_seg, st, rng)
    tw, td = float(rng.choice([1.2, 1.6])), 0.8
    cx, cy = 0.5 * (rb[0] + rb[2]), 0.5 * (rb[1] + rb[3])
    t_at = Placement((cx - tw / 2, cy - td / 2, 0.0), 0)
    A.table(b, t_at, st, w=tw, d=td, label="table")
    for i in range(int(tw // 0.6)):
        x = cx - tw / 2 + 0.3 + i * 0.6
        if rng.random() < 0.8:
            A.chair(b, Placement((x, cy - td / 2 - 0.35, 0.0), 0), st)
        if rng.random() < 0.8:
            A.chair(b, Placement((x, cy + td / 2 + 0.35, 0.0), 2), st)
    A.trash_can(b, Placement((rb[0] + 0.3, rb[1] + 0.3, 0.0), 0), (0.0, 0.0))

    counts: dict = {}
    win_wall = {0: rng.random() < 0.5}
    for seg in segs:
        if seg is kitchen_seg or seg.length < 1.0:
            continue
        inside_b = rb[0] - 0.01 <= seg.start[0] <= rb[2] + 0.01 and rb[1] - 0.01 <= seg.start[1] <= rb[3] + 0.01
        exterior = (seg.normal == (0.0, 1.0) and abs(seg.start[1]) < 0.01) if win_wall[0] else \
            (seg.normal == (0.0, -1.0) and not inside_b)
        _pack_wall(b, seg, rng, wall_items_open(b, st, height, bool(exterior), counts), margin=0.5)

    spacing = float(rng.uniform(2.2, 3.0))
    for x0, y0, x1, y1 in (ra, rb, rc):
        nx_, ny_ = max(1, int((x1 - x0) / spacing)), max(1, int((y1 - y0) / spacing))
        for i in range(nx_):
            for j in range(ny_):
                at = Placement((x0 + (i + 0.5) * (x1 - x0) / nx_, y0 + (j + 0.5) * (y1 - y0) / ny_, 0.0), 0)
                A.ceiling_lamp(b, at, height, size=(0.6, 0.6))
    for gx, gy in ((gab[0] + 0.15, yab), (gbc[0] + 0.15, ybc)):
        if rng.random() < 0.7:
            A.exit_sign(b, Placement((gx - 0.6, gy, 0.0), 1), height)

    def serpentine(x0, x1, aisles):
        if rng.random() < 0.5:
            aisles = aisles[::-1]
        if rng.random() < 0.5:
            x0, x1 = x1, x0
        out = []
        for k, y in enumerate(aisles):
            out += [(x0, y), (x1, y)] if k % 2 == 0 else [(x1, y), (x0, y)]
        return out

    wp = serpentine(EDGE, wa - EDGE, aisles_a)
    wp.append((wa - EDGE, wp[-1][1]))
    wp += [(wa - EDGE, yab), (rb[0] + 1.0, yab), (cx, cy - td / 2 - 1.0 if yab < cy else cy + td / 2 + 1.0),
           (rb[2] - 1.0, ybc), (xc + EDGE, ybc)]
    wp += serpentine(xc + EDGE, xc + wc - EDGE, aisles_c)
    if rng.random() < 0.5:  # start in either open-plan room
        wp = wp[::-1]
    names = ("open-plan A", "breakroom", "open-plan C")
    rooms = [("L0", name, [r]) for name, r in zip(names, plan.rects[:3], strict=False)]
    return Layout(b, plan, np.asarray(wp, np.float64), rooms=rooms, storeys=[StoreyInfo("L0", 0, 0.0, plan.height)])
