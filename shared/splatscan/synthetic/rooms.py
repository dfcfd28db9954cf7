"""Ground truth for the asset register: storeys, rooms and each object's oriented box.

``gt/rooms.json`` (docs/register.md, "Ground truth for the register") lists the storeys and
the rooms of a synthetic scene in the world frame; ``gt/objects.json`` entries gain
``storey``, ``room`` and ``obox``. Everything here is computed from the finished layout
(rectangles and primitives) and draws no random numbers, so the scene itself is unchanged.

A room is a union of axis-aligned free-space rectangles of one storey (doorway openings
through walls belong to no room); its polygon is the outline of that union. An object's
``obox`` is the gravity-aligned box of its primitives: all of them are axis-aligned, so the
minimum-area rectangle of the footprint is the axis-aligned one, with ``yaw_deg`` 0 when it is
longer along x and 90 when longer along y (``size`` = [length >= width, width, height]).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

ROOMS_FORMAT = "splatscan-rooms/1"


@dataclass(frozen=True)
class StoreyInfo:
    id: str  # "L0", "L1", ...
    index: int
    elevation: float  # floor height (world z)
    height: float  # floor to ceiling

    def to_dict(self) -> dict:
        return {"id": self.id, "index": self.index, "elevation": _r(self.elevation), "height": _r(self.height)}


@dataclass(frozen=True)
class Room:
    id: int  # >= 1
    storey: str
    name: str
    rects: tuple  # ((x0, y0, x1, y1), ...) free floor rectangles whose union is the room

    @property
    def polygon(self) -> list[list[float]]:
        return union_polygon(self.rects)

    def contains(self, xy) -> bool:
        x, y = float(xy[0]), float(xy[1])
        return any(x0 <= x <= x1 and y0 <= y <= y1 for x0, y0, x1, y1 in self.rects)

    def distance(self, xy) -> float:
        x, y = float(xy[0]), float(xy[1])
        return min(float(np.hypot(max(x0 - x, 0.0, x - x1), max(y0 - y, 0.0, y - y1)))
                   for x0, y0, x1, y1 in self.rects)

    def to_dict(self) -> dict:
        return {"id": self.id, "storey": self.storey, "name": self.name, "polygon": self.polygon}


def _r(v: float) -> float:
    return round(float(v), 6)


def union_polygon(rects) -> list[list[float]]:
    """Outline of a union of axis-aligned rectangles: counter-clockwise, not closed, no
    collinear vertices. The union must be connected and without holes."""
    rects = [tuple(float(v) for v in r) for r in rects]
    xs = sorted({r[0] for r in rects} | {r[2] for r in rects})
    ys = sorted({r[1] for r in rects} | {r[3] for r in rects})
    nx, ny = len(xs) - 1, len(ys) - 1
    cov = np.zeros((nx + 2, ny + 2), bool)  # padded by one cell on every side
    for i in range(nx):
        cx = 0.5 * (xs[i] + xs[i + 1])
        for j in range(ny):
            cy = 0.5 * (ys[j] + ys[j + 1])
            cov[i + 1, j + 1] = any(x0 < cx < x1 and y0 < cy < y1 for x0, y0, x1, y1 in rects)
    nxt: dict[tuple[int, int], tuple[int, int]] = {}  # directed boundary edges, interior on the left

    def edge(a, b):
        if a in nxt:
            raise ValueError("the rectangles' union touches itself at a corner")
        nxt[a] = b

    for i in range(nx):
        for j in range(ny):
            if not cov[i + 1, j + 1]:
                continue
            if not cov[i + 1, j]:
                edge((i, j), (i + 1, j))
            if not cov[i + 2, j + 1]:
                edge((i + 1, j), (i + 1, j + 1))
            if not cov[i + 1, j + 2]:
                edge((i + 1, j + 1), (i, j + 1))
            if not cov[i, j + 1]:
                edge((i, j + 1), (i, j))
    if not nxt:
        return []
    start = min(nxt)  # the lowest x, then lowest y vertex: a corner of the outline
    loop = [start]
    v = nxt[start]
    while v != start:
        loop.append(v)
        v = nxt[v]
    if len(loop) != len(nxt):
        raise ValueError("the rectangles' union is not one simple polygon")
    out = []
    n = len(loop)
    for k in range(n):  # drop vertices in the middle of a straight run
        a, b, c = loop[k - 1], loop[k], loop[(k + 1) % n]
        if (a[0] == b[0] == c[0]) or (a[1] == b[1] == c[1]):
            continue
        out.append([_r(xs[b[0]]), _r(ys[b[1]])])
    return out


def polygon_area(poly) -> float:
    p = np.asarray(poly, np.float64)
    x, y = p[:, 0], p[:, 1]
    return float(0.5 * (np.dot(x, np.roll(y, -1)) - np.dot(y, np.roll(x, -1))))


def object_obox(prim_rows: np.ndarray) -> dict:
    """Gravity-aligned oriented box of an object's primitives [P, 7] (type, lo xyz, hi xyz)."""
    lo = prim_rows[:, 1:4].min(axis=0)
    hi = prim_rows[:, 4:7].max(axis=0)
    c = 0.5 * (lo + hi)
    dx, dy, dz = (hi - lo).tolist()
    if dx >= dy:
        size, yaw = [dx, dy, dz], 0.0
    else:
        size, yaw = [dy, dx, dz], 90.0
    return {"center": [_r(v) for v in c], "size": [_r(v) for v in size], "yaw_deg": yaw}


def storey_of(z: float, storeys: list[StoreyInfo]) -> str | None:
    """The storey whose floor-to-ceiling span holds height z (None: none does)."""
    for s in storeys:
        if s.elevation - 1e-9 <= z <= s.elevation + s.height + 1e-9:
            return s.id
    return None


def room_of(xy, storey: str | None, rooms: list[Room], max_distance: float = 0.75) -> int | None:
    """The room of ``storey`` containing the footprint centre ``xy``; else (an object in a
    doorway) the nearest room of the storey within ``max_distance``; else None."""
    cand = [r for r in rooms if r.storey == storey]
    for r in cand:
        if r.contains(xy):
            return r.id
    if not cand:
        return None
    d, rid = min((r.distance(xy), r.id) for r in cand)
    return rid if d <= max_distance else None


def object_ground_truth(objects, prims: np.ndarray, storeys: list[StoreyInfo], rooms: list[Room]) -> dict[int, dict]:
    """{object id: {"storey", "room", "obox"}} for every object (nested ones get their own box)."""
    out = {}
    for o in objects:
        box = object_obox(prims[o.prims])
        sid = storey_of(box["center"][2], storeys)
        out[o.id] = {"storey": sid, "room": room_of(box["center"][:2], sid, rooms), "obox": box}
    return out


def rooms_document(storeys: list[StoreyInfo], rooms: list[Room]) -> dict:
    return {"format": ROOMS_FORMAT, "storeys": [s.to_dict() for s in storeys], "rooms": [r.to_dict() for r in rooms]}
