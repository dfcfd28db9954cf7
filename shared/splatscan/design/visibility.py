"""Was a place seen by the capture? From the views' frusta and the splat (or depth/ files).

A designed element with no asset is ``missing`` only when the capture looked at its place;
otherwise it is ``not_seen``. A view has seen a place when one of the place's sample points
(the box centre and six points halfway to its faces) projects inside the view's image
(``Camera.project``), in front of it and within ``max_view_range_m``, and the line of sight to
it is clear up to the place (half the element's thickness plus 0.15 m before the point, more at
a slant to the wall a thin element hangs on, at most 0.8 m; a view grazing that wall at under
17 degrees does not count) while a surface lies at or behind it:

- with the scan's ``depth/<view>.npy`` (the median depth of docs/formats.md): the depth at that pixel is
  no nearer than the point less a margin (``depth`` in the record);
- otherwise against the splat (``splat-rays``): no opaque Gaussians crowd the segment from the
  camera to just before the point, and some lie within 1.5 m beyond it along the same ray (the
  reconstruction has the surface behind the place: a room the capture never entered has none).

The place is seen with at least ``seen_views`` such views. ``MaskEvidence`` counts, among the
views that saw the place, those whose detector masks of the element's class cover it."""

from __future__ import annotations

import numpy as np

MARGIN_M = 0.2  # the element's own surface, or the wall it sits on, may be this much nearer
STEP_M = 0.05
RADIUS_M = 0.06
CROWD = 3  # Gaussians within RADIUS_M that block a line of sight (a lone floater does not)
BEHIND_M = 1.5
MIN_OPACITY = 0.3
MAX_VIEWS_TRIED = 48
MIN_INCIDENCE = 0.3  # under ~17 degrees off the wall a thin element hangs on, a line of sight grazes it
MAX_REACH_M = 0.8
MIN_HALF_M = 0.15
THIN_M = 0.3  # an element thinner than this (its box width) hangs on a wall


def sample_points(center, size, yaw_deg) -> np.ndarray:
    """[7, 3] building-frame points: the centre and halfway to each face of the box."""
    c = np.asarray(center, np.float64)
    a = np.radians(yaw_deg)
    axes = np.array([[np.cos(a), np.sin(a), 0.0], [-np.sin(a), np.cos(a), 0.0], [0.0, 0.0, 1.0]])
    pts = [c] + [c + sign * 0.25 * s * ax for s, ax in zip(size, axes, strict=False) for sign in (-1, 1)]
    return np.array(pts)


def place_reach(origin: np.ndarray, point: np.ndarray, thickness: float, normal: np.ndarray | None) -> float | None:
    """How far before the point a line of sight may meet surfaces of the place itself (its own
    body, or the wall a thin element hangs on); a view grazing that wall (under ``MIN_INCIDENCE``
    off it) gets ``MAX_REACH_M``: the line must be clear of the wall up to 0.8 m before the place,
    so a view along a corridor's wall counts and one nearly in the wall's plane does not."""
    base = 0.5 * thickness + 0.15
    if normal is None:
        return max(MARGIN_M, base)
    ray = point - origin
    incidence = abs(float(ray @ normal)) / max(float(np.linalg.norm(ray)), 1e-9)
    if incidence < MIN_INCIDENCE:
        return MAX_REACH_M
    return max(MARGIN_M, min(MAX_REACH_M, base / incidence))


class Occupancy:
    """Is something standing at a seen place? The opaque Gaussians inside the element's box (its
    length and height grown by 5 cm, at least 0.3 m, its width by 0.15 m on each side, so the wall or
    ceiling it hangs on is inside) are split by the building's structure nearest them: each wall
    of the register's rooms (a polygon edge), the storeys' floors and ceilings, and "none within
    ``STRUCTURE_M``" (what stands clear of them). Where nothing is installed each part is one flat
    surface (a bare wall, floor or ceiling has a smallest principal spread of a few millimetres);
    an object has the spread of its own body (1-10 cm) in the part it lies in. The place's spread
    is the largest such spread over the parts of at least ``MIN_PART_POINTS`` Gaussians: a bare
    corner (two walls, or a wall and the floor) is two flat parts, not one thick cloud, and the
    sides of a cabinet standing against the wall are a part of their own. Occupied: at least
    ``MIN_POINTS`` Gaussians there and a spread of at least ``occupied_std_m``."""

    MIN_POINTS = 20  # fewer: the splat cannot tell the place is bare
    MIN_PART_POINTS = 10
    STRUCTURE_M = 0.3
    MIN_WALL_M = 0.25  # shorter edges of a room's outline are no walls of their own
    EDGE_M = 0.05  # the box's length and height grown by this: an object's own sides lie on its box's faces
    OCCUPIED_STD_M = 0.01

    def __init__(self, scan, frame, rooms=(), storeys=()):
        self.scan, self.frame = scan, frame
        self._tree = None
        edges = [(np.asarray(r.polygon[i], float), np.asarray(r.polygon[(i + 1) % len(r.polygon)], float))
                 for r in rooms for i in range(len(r.polygon))]
        # a sliver edge of the room outline (a jog of a few centimetres where two walls meet) is
        # no wall: the points of both walls beside it would make one thick "part" of a bare corner
        self._walls = [(a, b) for a, b in edges if float(np.linalg.norm(b - a)) >= self.MIN_WALL_M]
        self._planes = sorted({float(s.elevation) for s in storeys} | {float(s.elevation + s.height) for s in storeys})

    def _points(self):
        if self._tree is None:
            from scipy.spatial import cKDTree

            g = self.scan.gaussians()
            self._pts = self.frame.to_building(np.asarray(g.means, np.float64)[g.opacities >= MIN_OPACITY])
            self._tree = cKDTree(self._pts)
        return self._tree, self._pts

    def _parts(self, q: np.ndarray) -> np.ndarray:
        """Per point, the index of the nearest structure (walls, then floor and ceiling planes);
        -1: none within ``STRUCTURE_M``."""
        dist = [_segment_distance(q[:, :2], a, b) for a, b in self._walls] + [np.abs(q[:, 2] - z) for z in self._planes]
        if not dist:
            return np.full(len(q), -1)
        d = np.array(dist)
        return np.where(d.min(0) <= self.STRUCTURE_M, d.argmin(0), -1)

    def spread(self, center, size, yaw_deg) -> float | None:
        """The largest smallest principal std (metres) over the parts of the place; None: too few."""
        tree, pts = self._points()
        c = np.asarray(center, np.float64)
        length, width, height = size
        q = pts[tree.query_ball_point(c, 0.5 * float(np.linalg.norm(size)) + 0.3)]
        d = q - c
        a = np.radians(yaw_deg)
        pu = d[:, :2] @ [np.cos(a), np.sin(a)]
        pv = d[:, :2] @ [-np.sin(a), np.cos(a)]
        inside = ((np.abs(pu) < max(0.5 * length + self.EDGE_M, MIN_HALF_M)) & (np.abs(pv) < 0.5 * width + 0.15)
                  & (np.abs(d[:, 2]) < max(0.5 * height + self.EDGE_M, MIN_HALF_M)))
        q = q[inside]
        if len(q) < self.MIN_POINTS:
            return None
        parts = self._parts(q)
        spreads = [smallest_std(q[parts == k]) for k in np.unique(parts) if (parts == k).sum() >= self.MIN_PART_POINTS]
        return max(spreads, default=0.0)


def smallest_std(q: np.ndarray) -> float:
    """The smallest principal standard deviation of points ``q`` [N, 3]: how far they lie off one plane."""
    return float(np.sqrt(max(np.linalg.eigvalsh(np.cov(q.T))[0], 0.0)))


def _segment_distance(p: np.ndarray, a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Distances of points p [N, 2] to the segment a-b."""
    ab = b - a
    t = np.clip(((p - a) @ ab) / max(float(ab @ ab), 1e-12), 0.0, 1.0)
    return np.linalg.norm(p - (a + t[:, None] * ab), axis=1)


class MaskEvidence:
    """Views whose detector masks (SCAN/masks) of a class cover a place (the projected centre is
    one of the mask's pixels) and that no asset holds (a mask among an asset's sightings shows
    that asset, bloated or cut by the image's edge, not another one beside it): the detector saw
    a thing of that class there even though no register asset came of it."""

    def __init__(self, scan, max_range_m: float, sightings=()):
        self.scan = scan
        self.max_range = max_range_m
        # the register's sightings are the codebook's relabelled masks, which keep their
        # detector mask's box: (view, box to the pixel) names the detector mask an asset holds
        self._held = {(s.view, _pixel_box(s.bbox)) for s in sightings}
        self._masks: dict[str, list] = {}

    def _of(self, view: str) -> list:
        if view not in self._masks:
            masks = self.scan.read_masks(view).masks if self.scan.has_masks(view) else []
            self._masks[view] = [m for m in masks if (view, _pixel_box(m.bbox)) not in self._held]
        return self._masks[view]

    def views(self, label: str | None, point_world: np.ndarray, views: list[str]) -> int:
        """How many of ``views`` (those that saw the place) have such a mask over it."""
        n = 0
        for cam in (self.scan.cameras[v] for v in views):
            (u, v), z = (a[0] for a in cam.project(point_world[None]))
            if not (np.isfinite(u) and 0 <= u < cam.width and 0 <= v < cam.height and 0.2 < z < self.max_range):
                continue
            n += any(m.label == label and m.bbox[0] <= u <= m.bbox[0] + m.bbox[2]
                     and m.bbox[1] <= v <= m.bbox[1] + m.bbox[3] and _covers(m, u, v) for m in self._of(cam.name))
        return n


def _pixel_box(bbox) -> tuple[int, ...]:
    return tuple(int(round(float(b))) for b in bbox)


def _covers(mask, u: float, v: float) -> bool:
    """Is pixel (u, v) in the mask itself, not only in its box (the box of a long ceiling lamp's
    mask, seen at a slant, spans the bare ceiling beside it)?"""
    m = mask.decode()
    return bool(m[min(int(v), m.shape[0] - 1), min(int(u), m.shape[1] - 1)])


class Visibility:
    def __init__(self, scan, max_range_m: float, need_views: int):
        self.scan = scan
        self.cameras = list(scan.cameras.values())
        self.max_range = max_range_m
        self.need = need_views
        self._tree = None
        self._depth: dict[str, np.ndarray | None] = {}
        self.method = "depth" if all(scan.depth_path(c.name).is_file() for c in self.cameras) else "splat-rays"

    def tree(self):
        if self._tree is None:
            from scipy.spatial import cKDTree

            g = self.scan.gaussians()
            self._tree = cKDTree(np.asarray(g.means, np.float64)[g.opacities >= MIN_OPACITY])
        return self._tree

    def _in_view(self, cam, pts: np.ndarray) -> np.ndarray:
        uv, z = cam.project(pts)
        with np.errstate(invalid="ignore"):
            return ((z > 0.2) & (z < self.max_range) & (uv[:, 0] >= 0) & (uv[:, 0] < cam.width)
                    & (uv[:, 1] >= 0) & (uv[:, 1] < cam.height))

    def _seen_by_depth(self, cam, pt: np.ndarray) -> bool:
        if cam.name not in self._depth:
            self._depth[cam.name] = self.scan.read_depth(cam.name)
        depth = self._depth[cam.name]
        assert depth is not None  # the "depth" method: every view has its depth/<view>.npy
        (u, v), z = (a[0] for a in cam.project(pt[None]))
        d = depth[int(v), int(u)]
        return bool(np.isfinite(d) and d >= z - MARGIN_M)

    def _seen_by_rays(self, origin: np.ndarray, pt: np.ndarray, reach: float) -> bool:
        ray = pt - origin
        length = float(np.linalg.norm(ray))
        unit = ray / length
        before = origin + unit * np.arange(0.3, max(length - reach, 0.3), STEP_M)[:, None]
        if len(before) and (self.tree().query_ball_point(before, RADIUS_M, return_length=True) >= CROWD).any():
            return False
        behind = pt + unit * np.arange(-reach, BEHIND_M, STEP_M)[:, None]
        return bool((self.tree().query_ball_point(behind, RADIUS_M, return_length=True) >= CROWD).any())

    def seen_views(self, points_world: np.ndarray, thickness: float = 0.0, normal: np.ndarray | None = None,
                   need: int | None = None) -> list[str]:
        """The views that saw any of ``points_world`` [K, 3] (at most ``need``, default the
        ``need_views`` of the constructor).
        ``thickness``: the place's depth along ``normal`` (the world direction off the wall a
        thin element hangs on; None for a free-standing one)."""
        tried = []
        for cam in self.cameras:
            inside = self._in_view(cam, points_world)
            if inside.any():
                tried.append((float(np.linalg.norm(cam.center - points_world[0])), cam, points_world[inside]))
        tried.sort(key=lambda t: t[0])
        step = max(1, len(tried) // MAX_VIEWS_TRIED)
        need = self.need if need is None else need
        seen: list[str] = []
        for _, cam, pts in tried[::step]:
            reach = place_reach(cam.center, points_world[0], thickness, normal)
            if reach is None:
                continue
            if self.method == "depth":
                ok = any(self._seen_by_depth(cam, p) for p in pts)
            else:
                ok = any(self._seen_by_rays(cam.center, p, reach) for p in pts)
            if ok:
                seen.append(cam.name)
            if len(seen) >= need:
                break
        return seen

    def clear_to(self, view: str, point_world: np.ndarray, reach: float) -> bool:
        """Is the line of sight from ``view`` to ``point_world`` clear up to ``reach`` (world
        units) before it (no thing in front of the place, whatever another point of the place
        showed)? With depth/ files: the depth there is no nearer than that."""
        cam = self.scan.cameras[view]
        if not self._in_view(cam, point_world[None])[0]:
            return False
        if self.method == "depth":
            if cam.name not in self._depth:
                self._depth[cam.name] = self.scan.read_depth(cam.name)
            depth = self._depth[cam.name]
            assert depth is not None
            (u, v), z = (a[0] for a in cam.project(point_world[None]))
            return bool(np.isfinite(depth[int(v), int(u)]) and depth[int(v), int(u)] >= z - reach)
        ray = point_world - cam.center
        length = float(np.linalg.norm(ray))
        before = cam.center + ray / length * np.arange(0.3, max(length - reach, 0.3), STEP_M)[:, None]
        return not (len(before) and (self.tree().query_ball_point(before, RADIUS_M, return_length=True) >= CROWD).any())


def box_exit(center, size, yaw_deg, toward) -> float:
    """How far from the box's centre a line towards ``toward`` leaves the box (building frame)."""
    d = np.asarray(toward, np.float64) - np.asarray(center, np.float64)
    d = d / max(float(np.linalg.norm(d)), 1e-9)
    a = np.radians(yaw_deg)
    axes = np.array([[np.cos(a), np.sin(a), 0.0], [-np.sin(a), np.cos(a), 0.0], [0.0, 0.0, 1.0]])
    along = np.abs(axes @ d)
    return float(min(0.5 * s / c for s, c in zip(size, along, strict=True) if c > 1e-9))
