"""Exact ray casting against the scene's primitives (numba, parallel over rays).

Primitives are axis-aligned boxes and vertical (z-axis) cylinders. A 2D uniform grid over
(x, y) lists the primitives overlapping each cell; a ray walks the cells it crosses in order
(2D DDA) and stops as soon as its nearest hit lies before the exit of the current cell, so
occlusion is exact. Shading is Lambertian with a fixed key light plus ambient, times a
procedural 3D value-noise texture evaluated at the hit point in world coordinates (so a
Gaussian sampled at the same point gets the same colour).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numba as nb
import numpy as np

BOX = 0
CYLINDER = 1

# primitive float columns: type, x0, y0, z0, x1, y1, z1 (AABB; a cylinder fills its xy box)
# material columns: r, g, b, tex_amp, tex_freq, pattern (0 noise, 1 stripes x, 2 stripes z,
#                   3 tiles), emissive, reserved
_LIGHT = np.array([0.35, 0.25, 0.90])
_LIGHT = _LIGHT / np.linalg.norm(_LIGHT)


@dataclass
class Grid:
    origin: np.ndarray  # [2] xy of cell (0, 0)'s corner
    cell: float
    nx: int
    ny: int
    start: np.ndarray  # [nx*ny + 1] CSR offsets into items
    items: np.ndarray  # [K] primitive indices


def build_grid(prims: np.ndarray, cell: float = 0.5) -> Grid:  # prims [P, 7]
    lo = prims[:, 1:3].min(axis=0) - 1e-3
    hi = prims[:, 4:6].max(axis=0) + 1e-3
    nx = max(1, int(math.ceil((hi[0] - lo[0]) / cell)))
    ny = max(1, int(math.ceil((hi[1] - lo[1]) / cell)))
    i0 = np.clip(((prims[:, 1] - lo[0]) / cell).astype(np.int64), 0, nx - 1)
    i1 = np.clip(((prims[:, 4] - lo[0]) / cell).astype(np.int64), 0, nx - 1)
    j0 = np.clip(((prims[:, 2] - lo[1]) / cell).astype(np.int64), 0, ny - 1)
    j1 = np.clip(((prims[:, 5] - lo[1]) / cell).astype(np.int64), 0, ny - 1)
    counts = np.zeros(nx * ny, np.int64)
    for p in range(len(prims)):
        counts[(np.arange(i0[p], i1[p] + 1)[:, None] * ny + np.arange(j0[p], j1[p] + 1)[None, :]).ravel()] += 1
    start = np.zeros(nx * ny + 1, np.int64)
    np.cumsum(counts, out=start[1:])
    items = np.empty(start[-1], np.int64)
    fill = start[:-1].copy()
    for p in range(len(prims)):
        cells = (np.arange(i0[p], i1[p] + 1)[:, None] * ny + np.arange(j0[p], j1[p] + 1)[None, :]).ravel()
        items[fill[cells]] = p
        fill[cells] += 1
    return Grid(lo.astype(np.float64), float(cell), nx, ny, start, items)


@nb.njit(cache=True, inline="always")
def _slab(lo, hi, o, d, tn, tf, face, axis):
    if abs(d) < 1e-12:
        if o < lo or o > hi:
            return 1e30, -1e30, face
        return tn, tf, face
    inv = 1.0 / d
    t1 = (lo - o) * inv
    t2 = (hi - o) * inv
    f = axis * 2
    if t1 > t2:
        t1, t2 = t2, t1
        f = axis * 2 + 1
    if t1 > tn:
        tn = t1
        face = f
    if t2 < tf:
        tf = t2
    return tn, tf, face


@nb.njit(cache=True, inline="always")
def _hit_box(prims, p, ox, oy, oz, dx, dy, dz, tmax):
    """Nearest entry t (> 1e-6) into box p, and the face axis*2+side; (inf, -1) when missed."""
    tn, tf, face = _slab(prims[p, 1], prims[p, 4], ox, dx, -1e30, 1e30, -1, 0)
    tn, tf, face = _slab(prims[p, 2], prims[p, 5], oy, dy, tn, tf, face, 1)
    tn, tf, face = _slab(prims[p, 3], prims[p, 6], oz, dz, tn, tf, face, 2)
    if tn > tf or tn < 1e-6 or tn >= tmax:
        return np.inf, -1
    return tn, face


@nb.njit(cache=True, inline="always")
def _hit_cylinder(prims, q, ox, oy, oz, dx, dy, dz, tmax):
    """Vertical cylinder filling box q: returns (t, face) with face 6 = side, 4/5 = caps."""
    cx = 0.5 * (prims[q, 1] + prims[q, 4])
    cy = 0.5 * (prims[q, 2] + prims[q, 5])
    r = 0.5 * (prims[q, 4] - prims[q, 1])
    z0 = prims[q, 3]
    z1 = prims[q, 6]
    best = np.inf
    face = -1
    a = dx * dx + dy * dy
    fx = ox - cx
    fy = oy - cy
    if a > 1e-12:
        b = 2.0 * (fx * dx + fy * dy)
        c = fx * fx + fy * fy - r * r
        disc = b * b - 4.0 * a * c
        if disc >= 0.0:
            sq = math.sqrt(disc)
            for t in ((-b - sq) / (2.0 * a), (-b + sq) / (2.0 * a)):
                if t > 1e-6 and t < best:
                    z = oz + t * dz
                    if z >= z0 and z <= z1:
                        best = t
                        face = 6
                        break
    if abs(dz) > 1e-12:
        for k in range(2):
            zc = z0 if k == 0 else z1
            t = (zc - oz) / dz
            if t > 1e-6 and t < best:
                x = fx + t * dx
                y = fy + t * dy
                if x * x + y * y <= r * r:
                    best = t
                    face = 4 + k
    if best >= tmax:
        return np.inf, -1
    return best, face


@nb.njit(cache=True)
def _cast_one(prims, gorigin, cell, nx, ny, gstart, gitems, ox, oy, oz, dx, dy, dz):
    """Nearest hit (t, primitive, face) of one ray by 2D DDA over the grid."""
    best_t = np.inf
    best_p = -1
    best_f = -1
    gx = (ox - gorigin[0]) / cell
    gy = (oy - gorigin[1]) / cell
    ix = int(math.floor(gx))
    iy = int(math.floor(gy))
    if ix < 0 or iy < 0 or ix >= nx or iy >= ny:
        return best_t, best_p, best_f
    stepx = 1 if dx > 0 else -1
    stepy = 1 if dy > 0 else -1
    if abs(dx) > 1e-12:
        nxb = (ix + (1 if dx > 0 else 0)) * cell + gorigin[0]
        tmx = (nxb - ox) / dx
        tdx = cell / abs(dx)
    else:
        tmx = np.inf
        tdx = np.inf
    if abs(dy) > 1e-12:
        nyb = (iy + (1 if dy > 0 else 0)) * cell + gorigin[1]
        tmy = (nyb - oy) / dy
        tdy = cell / abs(dy)
    else:
        tmy = np.inf
        tdy = np.inf
    while True:
        c = ix * ny + iy
        for k in range(gstart[c], gstart[c + 1]):
            p = gitems[k]
            if prims[p, 0] == 0:
                t, f = _hit_box(prims, p, ox, oy, oz, dx, dy, dz, best_t)
            else:
                t, f = _hit_cylinder(prims, p, ox, oy, oz, dx, dy, dz, best_t)
            if t < best_t:
                best_t = t
                best_p = p
                best_f = f
        t_exit = min(tmx, tmy)
        if best_t <= t_exit:
            break
        if tmx < tmy:
            ix += stepx
            tmx += tdx
        else:
            iy += stepy
            tmy += tdy
        if ix < 0 or iy < 0 or ix >= nx or iy >= ny:
            break
    return best_t, best_p, best_f


@nb.njit(cache=True, inline="always")
def _hash3(ix, iy, iz, salt):
    h = (ix * 73856093) ^ (iy * 19349663) ^ (iz * 83492791) ^ (salt * 2654435761)
    h = (h ^ (h >> 13)) * 1274126177
    h = h ^ (h >> 16)
    return (h & 0xFFFFFF) / 16777215.0


@nb.njit(cache=True)
def value_noise(x, y, z, salt):
    """Smooth 3D value noise in [0, 1] at integer-lattice frequency 1."""
    ix = int(math.floor(x))
    iy = int(math.floor(y))
    iz = int(math.floor(z))
    fx = x - ix
    fy = y - iy
    fz = z - iz
    ux = fx * fx * (3 - 2 * fx)
    uy = fy * fy * (3 - 2 * fy)
    uz = fz * fz * (3 - 2 * fz)
    acc = 0.0
    for a in range(2):
        wa = ux if a else 1 - ux
        for b in range(2):
            wb = uy if b else 1 - uy
            for c in range(2):
                wc = uz if c else 1 - uz
                acc += wa * wb * wc * _hash3(ix + a, iy + b, iz + c, salt)
    return acc


@nb.njit(cache=True)
def _normal(prims, p, face, x, y):
    if face == 6:
        cx = 0.5 * (prims[p, 1] + prims[p, 4])
        cy = 0.5 * (prims[p, 2] + prims[p, 5])
        vx = x - cx
        vy = y - cy
        r = math.sqrt(vx * vx + vy * vy) + 1e-12
        return vx / r, vy / r, 0.0
    sgn = -1.0 if face % 2 == 0 else 1.0
    a = face // 2
    if a == 0:
        return sgn, 0.0, 0.0
    if a == 1:
        return 0.0, sgn, 0.0
    return 0.0, 0.0, sgn


@nb.njit(cache=True)
def shade_point(materials, m, x, y, z, nx_, ny_, nz_, lx, ly, lz, salt):
    """Shaded, textured RGB of material m at world point (x, y, z) with normal n."""
    freq = materials[m, 4]
    pat = int(materials[m, 5])
    n1 = value_noise(x * freq, y * freq, z * freq, salt + m)
    n2 = value_noise(x * freq * 4.1, y * freq * 4.1, z * freq * 4.1, salt + 7 * m + 3)
    n3 = value_noise(x * freq * 17.3, y * freq * 17.3, z * freq * 17.3, salt + 11 * m + 5)
    tex = 0.5 * n1 + 0.3 * n2 + 0.2 * n3  # three octaves: fine detail gives SfM features
    if pat == 1:  # wood-like stripes along x/y
        tex = 0.5 + 0.5 * math.sin((x + y) * freq * 6.0 + 4.0 * n1)
    elif pat == 2:  # horizontal bands
        tex = 0.5 + 0.5 * math.sin(z * freq * 6.0 + 3.0 * n1)
    elif pat == 3:  # floor / ceiling tiles with grout lines
        gx = (x * freq) % 1.0
        gy = (y * freq) % 1.0
        line = 0.0 if (gx < 0.04 or gy < 0.04) else 1.0
        tex = 0.6 * line + 0.25 * n2 + 0.15 * n3
    f = 1.0 + materials[m, 3] * (tex - 0.5) * 2.0
    if materials[m, 6] > 0:
        light = 1.0
    else:
        ndl = abs(nx_ * lx + ny_ * ly + nz_ * lz)
        light = 0.5 + 0.5 * ndl
    k = f * light
    return (min(max(materials[m, 0] * k, 0.0), 1.0), min(max(materials[m, 1] * k, 0.0), 1.0),
            min(max(materials[m, 2] * k, 0.0), 1.0))


@nb.njit(parallel=True, cache=True)
def _cast_many(prims, prim_obj, prim_mat, materials, gorigin, cell, nx, ny, gstart, gitems,
               origins, dirs, light, salt, rgb, tout, obj, primout):
    m = origins.shape[0]
    for i in nb.prange(m):
        ox, oy, oz = origins[i, 0], origins[i, 1], origins[i, 2]
        dx, dy, dz = dirs[i, 0], dirs[i, 1], dirs[i, 2]
        t, p, f = _cast_one(prims, gorigin, cell, nx, ny, gstart, gitems, ox, oy, oz, dx, dy, dz)
        tout[i] = t
        primout[i] = p
        if p < 0:
            obj[i] = -1
            rgb[i, 0] = 0.0
            rgb[i, 1] = 0.0
            rgb[i, 2] = 0.0
            continue
        obj[i] = prim_obj[p]
        x = ox + t * dx
        y = oy + t * dy
        z = oz + t * dz
        nx_, ny_, nz_ = _normal(prims, p, f, x, y)
        col = shade_point(materials, prim_mat[p], x, y, z, nx_, ny_, nz_, light[0], light[1], light[2], salt)
        rgb[i, 0] = col[0]
        rgb[i, 1] = col[1]
        rgb[i, 2] = col[2]


@nb.njit(parallel=True, cache=True)
def _shade_many(materials, mats, points, normals, light, salt, out):
    for i in nb.prange(points.shape[0]):
        col = shade_point(materials, mats[i], points[i, 0], points[i, 1], points[i, 2],
                          normals[i, 0], normals[i, 1], normals[i, 2], light[0], light[1], light[2], salt)
        out[i, 0] = col[0]
        out[i, 1] = col[1]
        out[i, 2] = col[2]


@nb.njit(parallel=True, cache=True)
def _inside_any(prims, gorigin, cell, nx, ny, gstart, gitems, points, skip, out):
    """out[i] = True when points[i] lies strictly inside a primitive other than skip[i]."""
    for i in nb.prange(points.shape[0]):
        x, y, z = points[i, 0], points[i, 1], points[i, 2]
        ix = int(math.floor((x - gorigin[0]) / cell))
        iy = int(math.floor((y - gorigin[1]) / cell))
        res = False
        if ix >= 0 and iy >= 0 and ix < nx and iy < ny:
            c = ix * ny + iy
            for k in range(gstart[c], gstart[c + 1]):
                p = gitems[k]
                if p == skip[i]:
                    continue
                if not (prims[p, 1] < x < prims[p, 4] and prims[p, 2] < y < prims[p, 5]
                        and prims[p, 3] < z < prims[p, 6]):
                    continue
                if prims[p, 0] == 1:
                    cx = 0.5 * (prims[p, 1] + prims[p, 4])
                    cy = 0.5 * (prims[p, 2] + prims[p, 5])
                    r = 0.5 * (prims[p, 4] - prims[p, 1])
                    if (x - cx) ** 2 + (y - cy) ** 2 >= r * r:
                        continue
                res = True
                break
        else:
            res = True  # outside the building
        out[i] = res


class RayCaster:
    """Casts rays against fixed primitives. All arrays float64 / int64."""

    def __init__(self, prims: np.ndarray, prim_obj: np.ndarray, prim_mat: np.ndarray,
                 materials: np.ndarray, *, salt: int = 0, cell: float = 0.5):
        self.prims = np.ascontiguousarray(prims, np.float64)  # [P, 7]
        self.prim_obj = np.ascontiguousarray(prim_obj, np.int64)  # [P]
        self.prim_mat = np.ascontiguousarray(prim_mat, np.int64)  # [P]
        self.materials = np.ascontiguousarray(materials, np.float64)  # [Mt, 8]
        self.salt = int(salt) & 0xFFFF
        self.grid = build_grid(self.prims, cell)
        self.light = _LIGHT.astype(np.float64)

    def cast(self, origins: np.ndarray, dirs: np.ndarray) -> dict:
        origins = np.ascontiguousarray(np.broadcast_to(origins, np.shape(dirs)), np.float64)  # [M, 3]
        dirs = np.ascontiguousarray(dirs, np.float64)  # [M, 3]
        m = len(dirs)
        rgb = np.empty((m, 3), np.float64)
        t = np.empty(m, np.float64)
        obj = np.empty(m, np.int64)
        prim = np.empty(m, np.int64)
        g = self.grid
        _cast_many(self.prims, self.prim_obj, self.prim_mat, self.materials, g.origin, g.cell, g.nx, g.ny,
                   g.start, g.items, origins, dirs, self.light, self.salt, rgb, t, obj, prim)
        return {"rgb": rgb.astype(np.float32), "t": t, "object_id": obj, "prim": prim}

    def shade(self, mats: np.ndarray, points: np.ndarray, normals: np.ndarray) -> np.ndarray:
        out = np.empty((len(points), 3), np.float64)
        _shade_many(self.materials, np.ascontiguousarray(mats, np.int64), np.ascontiguousarray(points, np.float64),
                    np.ascontiguousarray(normals, np.float64), self.light, self.salt, out)
        return out

    def inside(self, points: np.ndarray, skip: np.ndarray) -> np.ndarray:
        out = np.empty(len(points), np.bool_)
        g = self.grid
        _inside_any(self.prims, g.origin, g.cell, g.nx, g.ny, g.start, g.items,
                    np.ascontiguousarray(points, np.float64), np.ascontiguousarray(skip, np.int64), out)
        return out
