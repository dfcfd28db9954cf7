"""Which way a wall-mounted unit faces, from the evidence a scan holds, in this order:

1. the wall plane behind it: the splat's vertical surface Gaussians (walls, inner walls,
   columns, free-standing partitions: any vertical surface) beside and above/below the unit,
   parallel to one of its sides and lying at that side's back face;
2. the side the cameras saw it from (its sightings' camera centres: a camera cannot see a
   unit through the wall it hangs on);
3. its box and the room outline (the walkable grid: free floor in front, solid behind).

``front_of`` returns the direction and which evidence decided it, for ``measured``."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

WALL_MIN_M2 = 0.01  # wall surface (Gaussian disc area) behind a unit that makes a wall plane
WALL_BEYOND_M = 0.35  # how far beyond the unit's sides (and above, below) the wall is looked for
WALL_SLACK_M = (0.08, 0.12)  # the wall plane this far in front of / behind the unit's back face
PARALLEL_COS = 0.9  # a wall Gaussian's normal this parallel to the candidate direction
CAMERA_AGREE = 0.8  # share of the sightings' cameras that must lie on the front side

WALL_PLANE, CAMERAS, ROOM_OUTLINE = ("wall plane behind it (the splat's vertical surfaces)",
                                     "the side the cameras saw it from", "the room outline (free floor in front)")


@dataclass(frozen=True)
class WallSamples:
    """The splat's vertical surface Gaussians in the building frame: where (x, y, z), their
    horizontal unit normal (sign arbitrary) and disc area."""

    xyz: np.ndarray  # [M, 3]
    normal_xy: np.ndarray  # [M, 2]
    area: np.ndarray  # [M]

    @classmethod
    def from_samples(cls, samples_b) -> WallSamples:
        from splatscan.register.frame import vertical

        vt = vertical(samples_b, np.array([0.0, 0.0, 1.0]))
        n = samples_b.normals[vt][:, :2]
        n = n / np.maximum(np.linalg.norm(n, axis=1, keepdims=True), 1e-9)
        return cls(samples_b.means[vt], n, samples_b.areas[vt])

    def near(self, center: np.ndarray, radius: float) -> WallSamples:
        keep = np.all(np.abs(self.xyz[:, :2] - center[:2]) <= radius, axis=1)
        return WallSamples(self.xyz[keep], self.normal_xy[keep], self.area[keep])


def _candidates(s) -> list[np.ndarray]:
    a = np.radians(s.obox.yaw_deg)
    u, v = np.array([np.cos(a), np.sin(a)]), np.array([-np.sin(a), np.cos(a)])
    out = [u, -u, v, -v]
    for d in (np.array([1.0, 0]), np.array([-1.0, 0]), np.array([0, 1.0]), np.array([0, -1.0])):
        if all(abs(d @ c) < 0.999 for c in out):
            out.append(d)
    return out


def wall_behind(s, walls: WallSamples, d: np.ndarray) -> float:
    """Wall surface (m²) in the plane behind the unit's back face when it faces ``d``."""
    c = np.asarray(s.obox.center, np.float64)
    corners = s.obox.footprint() - c[:2]
    back = float((corners @ d).min())  # the back face's offset along d (negative)
    half = float(np.abs(corners @ np.array([-d[1], d[0]])).max())
    rel = walls.xyz[:, :2] - c[:2]
    t = rel @ d
    lateral = np.abs(rel @ np.array([-d[1], d[0]]))
    z = walls.xyz[:, 2]
    # behind its centre too: a thin unit's (an alarm's) own wall lies within the slack of both faces
    sel = ((t > back - WALL_SLACK_M[1]) & (t < min(back + WALL_SLACK_M[0], 0.0)) & (lateral < half + WALL_BEYOND_M)
           & (z > s.bottom - WALL_BEYOND_M) & (z < s.top + WALL_BEYOND_M)
           & (np.abs(walls.normal_xy @ d) > PARALLEL_COS))
    return float(walls.area[sel].sum())


def cameras_side(s, d: np.ndarray) -> float | None:
    """The share of the unit's sightings' cameras on the ``d`` side of it (None: none known)."""
    seen = getattr(s, "seen_from", None)
    if seen is None or not len(seen):
        return None
    rel = np.asarray(seen, np.float64)[:, :2] - np.asarray(s.obox.center[:2])
    return float(((rel @ d) > 0).mean())


def front_of(s, walls: WallSamples | None, grid) -> tuple[np.ndarray | None, dict]:
    """(unit direction it faces or None, what decided: {"front_from": ..., evidence figures})."""
    from splatscan.checks.engine import facing

    cands = _candidates(s)
    info: dict = {}
    if walls is not None and len(walls.area):
        local = walls.near(np.asarray(s.obox.center), 2.0)
        scores = [wall_behind(s, local, d) for d in cands]
        order = np.argsort(scores)[::-1]
        for k in order:
            if scores[k] < WALL_MIN_M2:
                break
            side = cameras_side(s, cands[k])
            if side is not None and side < 1 - CAMERA_AGREE:
                continue  # the cameras saw it from the other side: that "wall" is in front of it
            info = {"front_from": WALL_PLANE, "wall_behind_m2": round(scores[k], 3)}
            if side is not None:
                info["cameras_in_front_share"] = round(side, 3)
            return cands[k], info
    sides = [x for d in cands if (x := cameras_side(s, d)) is not None]
    if len(sides) == len(cands):
        k = int(np.argmax(sides))
        # the cameras alone: all on one side of the unit, and that side free floor if the grid knows
        if sides[k] >= CAMERA_AGREE and sum(1 for x in sides if x >= CAMERA_AGREE) == 1:
            return cands[k], {"front_from": CAMERAS, "cameras_in_front_share": round(sides[k], 3)}
    d = facing(grid, s)
    if d is not None:
        return d, {"front_from": ROOM_OUTLINE}
    return None, {"front_from": None}
