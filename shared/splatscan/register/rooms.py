"""Storeys from the floors under the cameras; rooms per storey from the free space between
the walls.

A storey is a floor height that many cameras fly above. A room is a piece of a storey's free
space that stays connected when every opening narrower than a doorway is closed: the free
space (floor or ceiling seen, no wall) is eroded by half a doorway, its connected pieces seed
a watershed of the distance to the walls, and each basin, grown back to the walls, is a room
(scikit-image), outlined as a polygon (shapely)."""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np
import numpy.typing as npt

from splatscan.register.floor import choose_floors
from splatscan.register.frame import SurfaceSamples, floor_under_cameras, horizontal, vertical
from splatscan.register.model import Room, Storey

UP = np.array([0.0, 0.0, 1.0])


@dataclass(frozen=True)
class StoreyGrid:
    """The occupancy grid of one storey: cell (i, j) covers x in lo[0] + i·cell, y likewise."""

    lo: npt.NDArray[np.float64]
    cell: float
    interior: npt.NDArray[np.bool_]  # [nx, ny]: a horizontal surface of the storey seen
    wall: npt.NDArray[np.bool_]  # [nx, ny]: wall evidence in the band under the ceiling
    labels: npt.NDArray[np.int32]  # [nx, ny]: room number (1..), 0 none


def find_storeys(samples_b: SurfaceSamples, centres_b: npt.NDArray[np.float64], min_height: float) -> list[Storey]:
    """Storeys bottom to top, in the building frame (z up, metres): the floor layers
    (``splatscan.register.floor``) that many cameras fly over, two closer than ``min_height``
    being one storey (the one more cameras fly over)."""
    choice = choose_floors(samples_b, UP, centres_b)
    _, ceilings = floor_under_cameras(samples_b, centres_b, UP)
    flown = choice.camera_floor >= 0
    if not flown.any():
        return []
    need = max(3, int(0.05 * flown.sum()))
    counts = np.bincount(choice.camera_floor[flown], minlength=len(choice.floors))
    chosen: list[int] = []
    for k in np.argsort(-counts, kind="stable"):
        if counts[k] >= need and all(abs(choice.floors[k].height - choice.floors[c].height) >= min_height
                                     for c in chosen):
            chosen.append(int(k))
    chosen.sort(key=lambda k: choice.floors[k].height)
    storeys = []
    for i, k in enumerate(chosen):
        floor = choice.floors[k]
        mine = choice.camera_floor == k
        ceil = ceilings[mine]
        ceil = ceil[~np.isnan(ceil)]
        height = float(np.median(ceil) - floor.height) if len(ceil) else 2.7
        evidence = choice.evidence(floor)
        evidence["capture_height_median"] = round(float(np.median(centres_b[mine, 2] - floor.height)), 3)
        storeys.append(Storey(f"L{i}", i, round(floor.height, 3), round(height, 3), evidence))
    return storeys


def storey_grid(samples_b: SurfaceSamples, storey: Storey, cell: float) -> StoreyGrid | None:
    from scipy import ndimage

    z = samples_b.means[:, 2]
    hz, vt = horizontal(samples_b, UP), vertical(samples_b, UP)
    top = storey.elevation + storey.height
    # any horizontal surface of the storey: the floor, and where furniture, stairs or lamps hide
    # it, their tops; the ceiling where the floor is out of sight
    inner = hz & (z > storey.elevation - 0.12) & (z < top + 0.15)
    band = vt & (z > storey.elevation + 0.8 * storey.height) & (z < storey.elevation + 0.97 * storey.height)
    if inner.sum() < 20:
        return None
    xy_in = samples_b.means[inner, :2]
    lo = xy_in.min(axis=0) - 4 * cell
    shape = tuple(np.ceil((xy_in.max(axis=0) + 4 * cell - lo) / cell).astype(int))

    def raster(mask: npt.NDArray[np.bool_]) -> npt.NDArray[np.bool_]:
        ij = np.floor((samples_b.means[mask, :2] - lo) / cell).astype(np.int64)
        ok = (ij >= 0).all(axis=1) & (ij[:, 0] < shape[0]) & (ij[:, 1] < shape[1])
        g = np.zeros(shape, bool)
        g[ij[ok, 0], ij[ok, 1]] = True
        return g

    interior = ndimage.binary_closing(raster(inner), structure=np.ones((3, 3)), iterations=2, border_value=0)
    interior = ndimage.binary_fill_holes(interior)
    wall = raster(band)
    return StoreyGrid(lo, cell, interior, wall, np.zeros(shape, np.int32))


def partition(grid: StoreyGrid, doorway_m: float, min_room_m2: float) -> StoreyGrid:
    from scipy import ndimage
    from skimage.segmentation import expand_labels, watershed

    cell = grid.cell
    walls = ndimage.binary_dilation(grid.wall, structure=np.ones((3, 3)))
    free = grid.interior & ~walls
    dist = ndimage.distance_transform_edt(free) * cell
    cores = dist > doorway_m / 2
    markers, n = ndimage.label(cores, structure=np.ones((3, 3)))
    if n:
        sizes = ndimage.sum(np.ones_like(markers), markers, index=np.arange(1, n + 1)) * cell * cell
        keep = np.flatnonzero(sizes >= min(0.25, min_room_m2 / 4)) + 1
        markers = np.where(np.isin(markers, keep), markers, 0)
    labels = watershed(-dist, markers, mask=free)  # type: ignore[no-untyped-call]  # scikit-image has no types
    labels = expand_labels(labels, distance=2) * grid.interior  # type: ignore[no-untyped-call]
    labels = _merge_small(labels, min_room_m2 / (cell * cell))
    return StoreyGrid(grid.lo, cell, grid.interior, grid.wall, labels.astype(np.int32))


def _merge_small(labels: npt.NDArray[np.integer[Any]], min_cells: float) -> npt.NDArray[np.integer[Any]]:
    """Pieces under ``min_cells`` join the neighbour they touch most (or vanish if isolated)."""
    from scipy import ndimage

    labels = labels.copy()
    while True:
        ids, counts = np.unique(labels[labels > 0], return_counts=True)
        small = [(c, i) for i, c in zip(ids, counts, strict=False) if c < min_cells]
        if not small:
            return labels
        _, sid = min(small)
        piece = labels == sid
        ring = ndimage.binary_dilation(piece, structure=np.ones((3, 3))) & ~piece
        neigh = labels[ring]
        neigh = neigh[neigh > 0]
        labels[piece] = np.bincount(neigh).argmax() if len(neigh) else 0


def room_polygons(grid: StoreyGrid, storey: Storey) -> list[Room]:
    """One Room per label, ids ``L<k>-R<nn>`` ordered by their centroid's x, then y."""
    import shapely
    from shapely.geometry import Polygon
    from skimage.measure import find_contours

    polys = []
    for lab in np.unique(grid.labels[grid.labels > 0]):
        mask = np.pad(grid.labels == lab, 1)
        best = None
        for c in find_contours(mask.astype(float), 0.5):  # type: ignore[no-untyped-call]  # scikit-image
            if len(c) < 4:
                continue
            xy = (c - 1 + 0.5) * grid.cell + grid.lo  # contour vertices at cell centres' grid
            p = Polygon(xy).buffer(0)
            if p.is_empty:
                continue
            if p.geom_type == "MultiPolygon":
                p = max(p.geoms, key=lambda g: g.area)
            if best is None or p.area > best.area:
                best = p
        if best is None:
            continue
        best = shapely.geometry.polygon.orient(Polygon(best.exterior).simplify(grid.cell * 0.75), 1.0)
        polys.append(best)
    polys.sort(key=lambda p: (round(p.centroid.x, 1), round(p.centroid.y, 1)))
    rooms = []
    for k, p in enumerate(polys):
        rid = f"{storey.id}-R{k + 1:02d}"
        coords = [(round(float(x), 3), round(float(y), 3)) for x, y in list(p.exterior.coords)[:-1]]
        rooms.append(Room(rid, storey.id, rid, tuple(coords), round(float(p.area), 3), storey.height))
    return rooms


def storey_at(z: float, storeys: list[Storey], tolerance_m: float = 0.3, above_top_m: float = 0.5) -> Storey | None:
    """The storey holding height ``z``: the highest whose floor lies at most ``tolerance_m``
    above it (a storey reaches up to the next storey's floor), the lowest one for anything
    below every floor, and none above the top storey's ceiling by more than ``above_top_m``."""
    if not storeys:
        return None
    ordered = sorted(storeys, key=lambda s: s.elevation)
    under = [s for s in ordered if s.elevation - tolerance_m <= z]
    if not under:
        return ordered[0]
    top = under[-1]
    if top is ordered[-1] and z > top.elevation + top.height + above_top_m:
        return None
    return top


def locate(center: npt.ArrayLike, storeys: list[Storey], rooms: list[Room],
           wall_tolerance_m: float = 0.35) -> tuple[str | None, str | None]:
    """(storey, room) of a point in the building frame: the storey holding its height
    (``storey_at``), the nearest of that storey's rooms when it is inside or within
    ``wall_tolerance_m`` of it (wall-mounted assets sit on a room's boundary)."""
    from shapely.geometry import Point, Polygon

    center = np.asarray(center, np.float64)
    storey = storey_at(float(center[2]), storeys)
    if storey is None:
        return None, None
    pt = Point(float(center[0]), float(center[1]))
    cands = [(Polygon(r.polygon).distance(pt), r.id) for r in rooms if r.storey == storey.id]
    if not cands:
        return storey.id, None
    dist, rid = min(cands)
    return storey.id, (rid if dist <= wall_tolerance_m else None)
