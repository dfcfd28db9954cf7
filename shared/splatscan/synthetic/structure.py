"""Floors, ceilings and walls of a floor plan given as a union of axis-aligned rectangles.

The free space (where the drone can be) is rasterised at 5 cm; every boundary between free and
solid cells becomes a wall face, merged into runs. Walls, floor and ceiling belong to no
object (object id -1).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from splatscan.synthetic.builder import Material, Placement, SceneBuilder

RES = 0.05


@dataclass(frozen=True)
class WallSegment:
    """A straight piece of wall face seen from the free space."""

    start: tuple[float, float]  # xy of the segment's start on the wall face
    along: tuple[float, float]  # unit direction along the wall (local x)
    normal: tuple[float, float]  # unit normal into the room (local y)
    length: float
    z: float = 0.0  # height of the storey's floor the wall stands on

    @property
    def quarter(self) -> int:
        return {(0, 1): 0, (-1, 0): 1, (0, -1): 2, (1, 0): 3}[(round(self.normal[0]), round(self.normal[1]))]

    def placement(self, s: float) -> Placement:
        """Local wall frame at distance s along the segment."""
        x = self.start[0] + self.along[0] * s
        y = self.start[1] + self.along[1] * s
        return Placement((x, y, self.z), self.quarter)


def _snapped(rect: tuple[float, float, float, float]) -> tuple[float, float, float, float]:
    """A rectangle on the plan's raster."""
    x0, y0, x1, y1 = (round(v / RES) * RES for v in rect)
    return x0, y0, x1, y1


class FloorPlan:
    """One storey: free space = the union of ``rects``, floor at ``z0``, ceiling at ``z0 + height``."""

    def __init__(self, rects: list[tuple[float, float, float, float]], height: float, z0: float = 0.0):
        self.rects = [_snapped(r) for r in rects]
        self.height = float(height)
        self.z0 = float(z0)
        r = np.asarray(self.rects)
        self.lo = r[:, :2].min(axis=0) - 0.5
        hi = r[:, 2:].max(axis=0) + 0.5
        self.shape = tuple(np.ceil((hi - self.lo) / RES).astype(int))
        free = np.zeros(self.shape, bool)  # [nx, ny]
        for x0, y0, x1, y1 in self.rects:
            i0, j0 = np.round((np.array([x0, y0]) - self.lo) / RES).astype(int)
            i1, j1 = np.round((np.array([x1, y1]) - self.lo) / RES).astype(int)
            free[i0:i1, j0:j1] = True
        self.free = free

    def is_free(self, xyz: np.ndarray, margin_z: float = 0.0) -> np.ndarray:  # xyz [N, 3] -> [N]
        ij = np.floor((xyz[:, :2] - self.lo) / RES).astype(np.int64)
        ok = (ij[:, 0] >= 0) & (ij[:, 1] >= 0) & (ij[:, 0] < self.shape[0]) & (ij[:, 1] < self.shape[1])
        out = np.zeros(len(xyz), bool)
        out[ok] = self.free[ij[ok, 0], ij[ok, 1]]
        if self.z0 == 0.0:  # (the single-storey expression, bit for bit)
            return out & (xyz[:, 2] > margin_z) & (xyz[:, 2] < self.height - margin_z)
        return out & (xyz[:, 2] > self.z0 + margin_z) & (xyz[:, 2] < self.z0 + self.height - margin_z)

    def free_xy(self, xy: np.ndarray) -> np.ndarray:
        """Whether each xy [N, 2] lies in this storey's free floor area."""
        ij = np.floor((xy[:, :2] - self.lo) / RES).astype(np.int64)
        ok = (ij[:, 0] >= 0) & (ij[:, 1] >= 0) & (ij[:, 0] < self.shape[0]) & (ij[:, 1] < self.shape[1])
        out = np.zeros(len(xy), bool)
        out[ok] = self.free[ij[ok, 0], ij[ok, 1]]
        return out

    def clearance(self, xy: np.ndarray) -> np.ndarray:
        """Distance in metres from each xy [N, 2] to the nearest wall (0 outside)."""
        from scipy.ndimage import distance_transform_edt

        if not hasattr(self, "_edt"):
            self._edt = distance_transform_edt(self.free) * RES
        ij = np.clip(np.floor((xy - self.lo) / RES).astype(np.int64), 0, np.array(self.shape) - 1)
        return self._edt[ij[:, 0], ij[:, 1]]

    def wall_segments(self) -> list[WallSegment]:
        segs: list[WallSegment] = []
        f = self.free
        # faces normal to x: between cells (i, j) and (i + 1, j)
        dx = f[1:, :].astype(np.int8) - f[:-1, :].astype(np.int8)  # +1: solid -> free going +x
        for i in range(dx.shape[0]):
            for sign in (1, -1):
                run = np.flatnonzero(dx[i] == sign)
                for a, b in _runs(run):
                    x = self.lo[0] + (i + 1) * RES
                    y0, y1 = self.lo[1] + a * RES, self.lo[1] + (b + 1) * RES
                    if sign == 1:  # free on +x side: normal +x, along -y
                        segs.append(WallSegment((x, y1), (0.0, -1.0), (1.0, 0.0), y1 - y0, self.z0))
                    else:
                        segs.append(WallSegment((x, y0), (0.0, 1.0), (-1.0, 0.0), y1 - y0, self.z0))
        dy = f[:, 1:].astype(np.int8) - f[:, :-1].astype(np.int8)
        for j in range(dy.shape[1]):
            for sign in (1, -1):
                run = np.flatnonzero(dy[:, j] == sign)
                for a, b in _runs(run):
                    y = self.lo[1] + (j + 1) * RES
                    x0, x1 = self.lo[0] + a * RES, self.lo[0] + (b + 1) * RES
                    if sign == 1:  # free on +y side: normal +y, along +x
                        segs.append(WallSegment((x0, y), (1.0, 0.0), (0.0, 1.0), x1 - x0, self.z0))
                    else:
                        segs.append(WallSegment((x1, y), (-1.0, 0.0), (0.0, -1.0), x1 - x0, self.z0))
        return segs

    def build(self, b: SceneBuilder, wall: Material, floor: Material | None, ceiling: Material | None,
              thickness: float = 0.1) -> list[WallSegment]:
        """Floor slab, ceiling slab and walls; ``floor`` / ``ceiling`` None: built elsewhere (a
        slab between storeys, ``Building.build``)."""
        h = self.height
        r = np.asarray(self.rects)
        lo = r[:, :2].min(axis=0) - thickness
        hi = r[:, 2:].max(axis=0) + thickness
        z0 = self.z0
        if floor is not None:
            b.box((lo[0], lo[1], z0 - thickness), (hi[0], hi[1], z0 + 0.0), floor)
        if ceiling is not None:
            b.box((lo[0], lo[1], z0 + h), (hi[0], hi[1], z0 + h + thickness), ceiling)
        segs = self.wall_segments()
        for s in segs:
            b.box((0.0, -thickness, 0.0), (s.length, 0.0, h), wall, at=s.placement(0.0))
        return segs


def _runs(idx: np.ndarray):
    """Consecutive runs [(first, last), ...] of sorted integer indices."""
    if len(idx) == 0:
        return []
    breaks = np.flatnonzero(np.diff(idx) > 1)
    starts = np.r_[idx[0], idx[breaks + 1]]
    ends = np.r_[idx[breaks], idx[-1]]
    return list(zip(starts.tolist(), ends.tolist(), strict=False))


class Building:
    """Several storeys (a FloorPlan each, with its own ``z0``) joined by openings in the slabs.

    ``openings``: ``[(k, (x0, y0, x1, y1)), ...]``: the slab above storey k is open over that
    rectangle (a stairwell), so the free space runs from storey k's floor to storey k + 1's
    ceiling there. Offers what a FloorPlan offers to the sampler and the trajectory
    (``rects``, ``height`` = the top of the building, ``is_free``) and ``clearance`` of xyz
    points (measured in the storey the point's height belongs to).
    """

    def __init__(self, storeys: list[FloorPlan], openings=(), slab: float = 0.3):
        self.storeys = list(storeys)
        self.slab = float(slab)
        self.openings = [(int(k), tuple(round(v / RES) * RES for v in r)) for k, r in openings]
        self.rects = [r for s in self.storeys for r in s.rects]
        self.z0 = self.storeys[0].z0
        self.height = max(s.z0 + s.height for s in self.storeys) - self.z0

    def storey_index(self, z: np.ndarray) -> np.ndarray:
        """The storey each height belongs to: the highest whose floor is at or below it (the
        slab between two storeys belongs to the lower one)."""
        floors = np.array([s.z0 for s in self.storeys])
        return np.clip(np.searchsorted(floors, np.asarray(z, np.float64), side="right") - 1, 0, len(floors) - 1)

    def is_free(self, xyz: np.ndarray, margin_z: float = 0.0) -> np.ndarray:
        out = np.zeros(len(xyz), bool)
        for s in self.storeys:
            out |= s.is_free(xyz, margin_z)
        for k, (x0, y0, x1, y1) in self.openings:
            lo, up = self.storeys[k], self.storeys[k + 1]
            out |= ((xyz[:, 0] > x0) & (xyz[:, 0] < x1) & (xyz[:, 1] > y0) & (xyz[:, 1] < y1)
                    & (xyz[:, 2] > lo.z0 + margin_z) & (xyz[:, 2] < up.z0 + up.height - margin_z))
        return out

    def clearance(self, xyz: np.ndarray) -> np.ndarray:
        """Distance in metres from each point [N, 3] to the nearest wall of its storey."""
        k = self.storey_index(xyz[:, 2])
        out = np.zeros(len(xyz))
        for i, s in enumerate(self.storeys):
            sel = k == i
            if sel.any():
                out[sel] = s.clearance(xyz[sel, :2])
        return out

    def build(self, b: SceneBuilder, wall: Material, floor: Material, ceiling: Material,
              thickness: float = 0.1) -> list[list[WallSegment]]:
        """Walls of every storey, the ground floor, the top ceiling and the slabs between the
        storeys (a ceiling layer under a floor layer) with their openings; the wall segments
        of each storey."""
        segs = []
        last = len(self.storeys) - 1
        for k, s in enumerate(self.storeys):
            segs.append(s.build(b, wall, floor if k == 0 else None, ceiling if k == last else None, thickness))
        for k in range(last):
            lo_s, up_s = self.storeys[k], self.storeys[k + 1]
            r = np.asarray(lo_s.rects + up_s.rects)
            x0, y0 = r[:, :2].min(axis=0) - thickness
            x1, y1 = r[:, 2:].max(axis=0) + thickness
            holes = [o for kk, o in self.openings if kk == k]
            if len(holes) > 1:
                raise ValueError("one opening per slab")
            pieces = [(x0, y0, x1, y1)]
            if holes:
                hx0, hy0, hx1, hy1 = holes[0]
                pieces = [(x0, y0, x1, hy0), (x0, hy1, x1, y1), (x0, hy0, hx0, hy1), (hx1, hy0, x1, hy1)]
            za, zb = lo_s.z0 + lo_s.height, up_s.z0
            zm = za + min(0.05, 0.5 * (zb - za))
            for px0, py0, px1, py1 in pieces:
                if px1 - px0 > 1e-6 and py1 - py0 > 1e-6:
                    b.box((px0, py0, za), (px1, py1, zm), ceiling)
                    b.box((px0, py0, zm), (px1, py1, zb), floor)
        return segs
