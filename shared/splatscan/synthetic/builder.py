"""Collects the primitives, materials and objects of a synthetic scene.

Objects are authored in a local wall frame (x along the wall, y out of the wall into the
room, z up, origin at the wall's foot) and placed with a quarter-turn yaw, so every box stays
axis-aligned in the world.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from splatscan.synthetic.raycast import BOX, CYLINDER


@dataclass(frozen=True)
class Material:
    rgb: tuple[float, float, float]
    tex_amp: float = 0.15  # relative brightness modulation of the texture
    tex_freq: float = 4.0  # texture lattice frequency, 1/m
    pattern: int = 0  # 0 noise, 1 stripes, 2 horizontal bands, 3 tiles
    emissive: bool = False


@dataclass
class SceneObject:
    id: int  # >= 1
    label: str
    parent: int | None = None  # the object this one is nested in (a window in a door)
    prims: list[int] = field(default_factory=list)


@dataclass(frozen=True)
class Placement:
    """Local wall frame -> world: rotate by ``quarter`` * 90° about z, then translate."""

    origin: tuple[float, float, float]
    quarter: int = 0

    def box(self, lo, hi) -> tuple[np.ndarray, np.ndarray]:
        corners = np.array([[x, y, z] for x in (lo[0], hi[0]) for y in (lo[1], hi[1]) for z in (lo[2], hi[2])],
                           np.float64)
        c, s = [(1, 0), (0, 1), (-1, 0), (0, -1)][self.quarter % 4]
        rot = np.array([[c, -s, 0], [s, c, 0], [0, 0, 1]], np.float64)
        w = corners @ rot.T + np.asarray(self.origin, np.float64)
        return w.min(axis=0), w.max(axis=0)


class SceneBuilder:
    def __init__(self) -> None:
        self.prims: list[list[float]] = []  # [type, x0, y0, z0, x1, y1, z1]
        self.prim_obj: list[int] = []
        self.prim_mat: list[int] = []
        self.materials: list[Material] = []
        self._mat_index: dict[Material, int] = {}
        self.objects: list[SceneObject] = []

    def material(self, mat: Material) -> int:
        if mat not in self._mat_index:
            self._mat_index[mat] = len(self.materials)
            self.materials.append(mat)
        return self._mat_index[mat]

    def new_object(self, label: str, parent: int | None = None) -> SceneObject:
        obj = SceneObject(len(self.objects) + 1, label, parent)
        self.objects.append(obj)
        return obj

    def add(self, kind: int, lo, hi, mat: Material, obj: SceneObject | None = None,
            at: Placement | None = None) -> int:
        lo = np.asarray(lo, np.float64)
        hi = np.asarray(hi, np.float64)
        if at is not None:
            lo, hi = at.box(lo, hi)
        if np.any(hi - lo <= 0):
            raise ValueError(f"degenerate primitive {lo} {hi}")
        if kind == CYLINDER and abs((hi[0] - lo[0]) - (hi[1] - lo[1])) > 1e-6:
            raise ValueError("a cylinder needs a square xy footprint")
        self.prims.append([float(kind), *lo.tolist(), *hi.tolist()])
        self.prim_obj.append(obj.id if obj is not None else -1)
        self.prim_mat.append(self.material(mat))
        idx = len(self.prims) - 1
        if obj is not None:
            obj.prims.append(idx)
        return idx

    def box(self, lo, hi, mat: Material, obj: SceneObject | None = None, at: Placement | None = None) -> int:
        return self.add(BOX, lo, hi, mat, obj, at)

    def cylinder(self, center_xy, radius: float, z0: float, z1: float, mat: Material,
                 obj: SceneObject | None = None, at: Placement | None = None) -> int:
        cx, cy = center_xy
        return self.add(CYLINDER, (cx - radius, cy - radius, z0), (cx + radius, cy + radius, z1), mat, obj, at)

    def arrays(self) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        prims = np.asarray(self.prims, np.float64).reshape(-1, 7)
        mats = np.array([[*m.rgb, m.tex_amp, m.tex_freq, m.pattern, 1.0 if m.emissive else 0.0, 0.0]
                         for m in self.materials], np.float64).reshape(-1, 8)
        return prims, np.asarray(self.prim_obj, np.int64), np.asarray(self.prim_mat, np.int64), mats
