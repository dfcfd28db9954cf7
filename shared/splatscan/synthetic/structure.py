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

    @property
    def quarter(self) -> int:
        return {(0, 1): 0, (-1, 0): 1, (0, -1): 2, (1, 0): 3}[(round(self.normal[0]), round(self.normal[1]))]

    def placement(self, s: float) -> Placement:
        """Local wall frame at distance s along the segment."""
        x = self.start[0] + self.along[0] * s
        y = self.start[1] + self.along[1] * s
        return Placement((x, y, 0.0), self.quarter)


class FloorPlan:
    def __init__(self, rects: list[tuple[float, float, float, float]], height: float):
        self.rects = [tuple(round(v / RES) * RES for v in r) for r in rects]
        self.height = float(height)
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
        return out & (xyz[:, 2] > margin_z) & (xyz[:, 2] < self.height - margin_z)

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
                        segs.append(WallSegment((x, y1), (0.0, -1.0), (1.0, 0.0), y1 - y0))
                    else:
                        segs.append(WallSegment((x, y0), (0.0, 1.0), (-1.0, 0.0), y1 - y0))
        dy = f[:, 1:].astype(np.int8) - f[:, :-1].astype(np.int8)
        for j in range(dy.shape[1]):
            for sign in (1, -1):
                run = np.flatnonzero(dy[:, j] == sign)
                for a, b in _runs(run):
                    y = self.lo[1] + (j + 1) * RES
                    x0, x1 = self.lo[0] + a * RES, self.lo[0] + (b + 1) * RES
                    if sign == 1:  # free on +y side: normal +y, along +x
                        segs.append(WallSegment((x0, y), (1.0, 0.0), (0.0, 1.0), x1 - x0))
                    else:
                        segs.append(WallSegment((x1, y), (-1.0, 0.0), (0.0, -1.0), x1 - x0))
        return segs

    def build(self, b: SceneBuilder, wall: Material, floor: Material, ceiling: Material,
              thickness: float = 0.1) -> list[WallSegment]:
        h = self.height
        r = np.asarray(self.rects)
        lo = r[:, :2].min(axis=0) - thickness
        hi = r[:, 2:].max(axis=0) + thickness
        b.box((lo[0], lo[1], -thickness), (hi[0], hi[1], 0.0), floor)
        b.box((lo[0], lo[1], h), (hi[0], hi[1], h + thickness), ceiling)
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
    return list(zip(starts.tolist(), ends.tolist()))
