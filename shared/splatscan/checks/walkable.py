"""The walkable floor of a storey and walking (geodesic) distances through it.

Per storey, a grid of floor free space: the register's floor evidence
(``splatscan.register.rooms.storey_grid``: horizontal surfaces seen, the wall band under the
ceiling) minus the walls and what the assets occupy between 5 cm and 1.8 m above the floor
(the cells holding their Gaussians there; a merged object's box would block a corridor that
its Gaussians leave free; the true scene's exact boxes of furniture on the floor), with every
door's footprint opened through its wall (doorways are openings). Distances are shortest paths
on the grid's 16-neighbour graph (steps to the 8 neighbours and the 8 knight moves, each only
where every cell it crosses is walkable): within 2.7 % of the straight-line length in open
floor (an 8-neighbour grid is off by up to 8 %), never cutting a wall's corner."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

# (di, dj, cells that must be walkable besides the two ends)
_MOVES = (
    (1, 0, ()), (0, 1, ()), (-1, 0, ()), (0, -1, ()),
    (1, 1, ((1, 0), (0, 1))), (1, -1, ((1, 0), (0, -1))), (-1, 1, ((-1, 0), (0, 1))), (-1, -1, ((-1, 0), (0, -1))),
    (2, 1, ((1, 0), (1, 1))), (2, -1, ((1, 0), (1, -1))), (-2, 1, ((-1, 0), (-1, 1))), (-2, -1, ((-1, 0), (-1, -1))),
    (1, 2, ((0, 1), (1, 1))), (-1, 2, ((0, 1), (-1, 1))), (1, -2, ((0, -1), (1, -1))), (-1, -2, ((0, -1), (-1, -1))),
)
NOT_WALKABLE_CLASSES = ("door", "window")  # openings and wall parts, never furniture
FLOOR_CLEAR_M, HEAD_M = 0.05, 1.8  # what a walker bumps into: Gaussians between these heights


@dataclass
class WalkGrid:
    """Cell (i, j) covers x in lo[0] + i·cell .. + cell, y likewise (building frame, metres)."""

    storey: str
    elevation: float
    height: float
    lo: np.ndarray
    cell: float
    walkable: np.ndarray  # [nx, ny] bool
    solid: np.ndarray  # [nx, ny] bool: a wall, or outside the storey's seen floor (lines of sight stop)
    furniture: np.ndarray  # [nx, ny] bool: under a piece of furniture standing on the floor

    def centres(self, ij: np.ndarray) -> np.ndarray:
        return self.lo + (np.asarray(ij) + 0.5) * self.cell

    def index(self, xy: np.ndarray) -> np.ndarray:
        return np.floor((np.asarray(xy, np.float64) - self.lo) / self.cell).astype(np.int64)

    def inside(self, ij: np.ndarray) -> np.ndarray:
        ij = np.atleast_2d(ij)
        rows, cols = self.walkable.shape
        return (ij[:, 0] >= 0) & (ij[:, 1] >= 0) & (ij[:, 0] < rows) & (ij[:, 1] < cols)

    @property
    def cell_area(self) -> float:
        return self.cell * self.cell


def grid_graph(walkable: np.ndarray, cell: float):
    """The 16-neighbour graph of the walkable cells: (csr matrix over flat indices, flat index of
    each walkable cell)."""
    from scipy.sparse import coo_matrix

    nx, ny = walkable.shape
    rows, cols, vals = [], [], []
    flat = np.arange(nx * ny).reshape(nx, ny)
    for di, dj, via in _MOVES:
        ok = np.zeros_like(walkable)
        i0, i1 = max(0, -di), nx - max(0, di)
        j0, j1 = max(0, -dj), ny - max(0, dj)
        if i1 <= i0 or j1 <= j0:
            continue
        ok[i0:i1, j0:j1] = walkable[i0:i1, j0:j1] & walkable[i0 + di:i1 + di, j0 + dj:j1 + dj]
        for vi, vj in via:
            ok[i0:i1, j0:j1] &= walkable[i0 + vi:i1 + vi, j0 + vj:j1 + vj]
        src = flat[ok]
        rows.append(src)
        cols.append(src + di * ny + dj)
        vals.append(np.full(len(src), cell * np.hypot(di, dj)))
    n = nx * ny
    if rows:
        r, c, v = np.concatenate(rows), np.concatenate(cols), np.concatenate(vals)
    else:
        r = c = np.zeros(0, np.int64)
        v = np.zeros(0)
    return coo_matrix((v, (r, c)), shape=(n, n)).tocsr()


def geodesic(walkable: np.ndarray, cell: float, sources: np.ndarray) -> np.ndarray:
    """[nx, ny] walking distance (metres) from the nearest of ``sources`` ([K, 2] cell indices,
    walkable) to every cell; inf where unreachable or not walkable."""
    from scipy.sparse.csgraph import dijkstra

    out = np.full(walkable.shape, np.inf)
    sources = np.asarray(sources, np.int64).reshape(-1, 2)
    if len(sources) == 0 or not walkable.any():
        return out
    sources = sources[walkable[sources[:, 0], sources[:, 1]]]
    if len(sources) == 0:
        return out
    g = grid_graph(walkable, cell)
    ny = walkable.shape[1]
    idx = np.unique(sources[:, 0] * ny + sources[:, 1])
    d = dijkstra(g, directed=True, indices=idx, min_only=True)
    out = d.reshape(walkable.shape)
    out[~walkable] = np.inf
    return out


def box_mask(shape, lo, cell, footprint: np.ndarray, grow: float = 0.0) -> np.ndarray:
    """Cells whose centre lies in the (grown) convex footprint polygon [4, 2]."""
    from shapely import contains_xy
    from shapely.geometry import Polygon

    poly = Polygon(footprint)
    if grow:
        poly = poly.buffer(grow, join_style=2)
    x0, y0, x1, y1 = poly.bounds
    i0, j0 = np.floor((np.array([x0, y0]) - lo) / cell).astype(int) - 1
    i1, j1 = np.ceil((np.array([x1, y1]) - lo) / cell).astype(int) + 1
    i0, j0 = max(i0, 0), max(j0, 0)
    i1, j1 = min(i1, shape[0]), min(j1, shape[1])
    m = np.zeros(shape, bool)
    if i1 <= i0 or j1 <= j0:
        return m
    ii, jj = np.meshgrid(np.arange(i0, i1), np.arange(j0, j1), indexing="ij")
    cx, cy = lo[0] + (ii + 0.5) * cell, lo[1] + (jj + 0.5) * cell
    m[i0:i1, j0:j1] = contains_xy(poly, cx, cy)
    return m


def is_furniture(asset, elevation: float, *, max_base_m: float = 0.3, min_height_m: float = 0.25,
                 max_footprint_m2: float = 6.0) -> bool:
    """Standing on the floor (its box starts within ``max_base_m`` of it), not an opening, and
    furniture-sized (a footprint over ``max_footprint_m2`` is a merged object, not a cupboard)."""
    if asset.label in NOT_WALKABLE_CLASSES:
        return False
    c, (length, width, h) = asset.obox.center, asset.obox.size
    base = c[2] - h / 2 - elevation
    return base <= max_base_m and h >= min_height_m and length * width <= max_footprint_m2


def finish_grid(storey: str, elevation: float, height: float, lo: np.ndarray, cell: float, floor: np.ndarray,
                wall: np.ndarray, assets, *, min_piece_m2: float = 1.0) -> WalkGrid:
    """Walkable = floor minus walls minus furniture footprints, with doors opened through the
    walls; walkable pieces smaller than ``min_piece_m2`` (specks of floor seen between
    furniture or behind a wall) are dropped."""
    from scipy import ndimage

    shape = floor.shape
    wall = wall.copy()
    for a in assets:
        if a.label == "door":  # a doorway is an opening: the door's footprint, across the wall
            fp = a.obox.footprint()
            wall &= ~box_mask(shape, lo, cell, fp, grow=cell * 2.5)
    furniture = np.zeros(shape, bool)
    for a in assets:
        pts = getattr(a, "points", None)
        if pts is not None:  # measured: where its Gaussians are, between ankle and head height
            if a.label in NOT_WALKABLE_CLASSES or not len(pts):
                continue
            z = pts[:, 2] - elevation
            low = pts[(z > FLOOR_CLEAR_M) & (z < HEAD_M)]
            if not len(low):
                continue
            ij = np.floor((low[:, :2] - lo) / cell).astype(np.int64)
            ok = (ij >= 0).all(axis=1) & (ij[:, 0] < shape[0]) & (ij[:, 1] < shape[1])
            cnt = np.zeros(shape, np.int32)
            np.add.at(cnt, (ij[ok, 0], ij[ok, 1]), 1)
            occ = ndimage.binary_fill_holes(ndimage.binary_closing(cnt >= 2, structure=np.ones((3, 3))))
            furniture |= occ
        elif is_furniture(a, elevation):
            furniture |= box_mask(shape, lo, cell, a.obox.footprint())
    walkable = floor & ~wall & ~furniture
    lab, n = ndimage.label(walkable, structure=np.ones((3, 3)))
    if n:
        sizes = ndimage.sum(np.ones_like(lab), lab, index=np.arange(1, n + 1)) * cell * cell
        keep = np.flatnonzero(sizes >= min_piece_m2) + 1
        walkable = np.isin(lab, keep)
    solid = wall | ~(floor | furniture)
    return WalkGrid(storey, float(elevation), float(height), np.asarray(lo, np.float64), float(cell), walkable,
                    solid, furniture)


def register_grids(gaussians, register, assets, cell: float = 0.1) -> dict[str, WalkGrid]:
    """The walkable grid of every storey of a register, from the scan's Gaussians
    (``ScanDir.gaussians()``) in the register's building frame (the register's own floor and
    wall evidence)."""
    from scipy import ndimage

    from splatscan.register.frame import SurfaceSamples, surface_samples
    from splatscan.register.rooms import storey_grid

    samples = surface_samples(gaussians)
    frame = register.frame
    samples_b = SurfaceSamples(samples.rows, frame.to_building(samples.means),
                               samples.normals @ (frame.matrix[:3, :3] / frame.scale).T,
                               samples.areas * frame.scale ** 2)
    out = {}
    for s in register.storeys:
        g = storey_grid(samples_b, s, cell)
        if g is None:
            continue
        wall = ndimage.binary_dilation(g.wall, structure=np.ones((3, 3)))
        mine = [a for a in assets if a.storey == s.id]
        out[s.id] = finish_grid(s.id, s.elevation, s.height, g.lo, cell, g.interior, wall, mine)
    return out


def mask_polygons(mask: np.ndarray, lo, cell: float) -> list[list[list[float]]]:
    """Outlines of a cell mask (each piece's exterior), in the grid's coordinates."""
    from shapely.geometry import Polygon
    from skimage.measure import find_contours

    out = []
    for c in find_contours(np.pad(mask, 1).astype(float), 0.5):
        if len(c) < 4:
            continue
        xy = (c - 1 + 0.5) * cell + np.asarray(lo)
        p = Polygon(xy).buffer(0)
        if p.is_empty or p.area < cell * cell:
            continue
        p = max(p.geoms, key=lambda g: g.area) if p.geom_type == "MultiPolygon" else p
        out.append([[round(float(x), 3), round(float(y), 3)] for x, y in list(p.exterior.coords)[:-1]])
    return out
