"""Was a place seen by the capture? From the views' frusta and the splat (or depth/ files).

A designed element with no asset is ``missing`` only when the capture looked at its place;
otherwise it is ``not_seen``. A view has seen a place when one of the place's sample points
(the box centre and six points halfway to its faces) projects inside the view's image
(``Camera.project``), in front of it and within ``max_view_range_m``, and the line of sight to
it is clear up to the place (a ball of half the element's largest size plus 0.2 m around the
point, so a grazing line of sight along the wall the element hangs on is not blocked by that
wall) while a surface lies at or behind it:

- with the scan's ``depth/<view>.npy`` (FORMATS.md median depth): the depth at that pixel is
  no nearer than the point less a margin (``depth`` in the record);
- otherwise against the splat (``splat-rays``): no opaque Gaussians crowd the segment from the
  camera to just before the point, and some lie within 1.5 m beyond it along the same ray (the
  reconstruction has the surface behind the place: a room the capture never entered has none).

The place is seen with at least ``seen_views`` such views."""

from __future__ import annotations

import numpy as np

MARGIN_M = 0.2  # the element's own surface, or the wall it sits on, may be this much nearer
STEP_M = 0.05
RADIUS_M = 0.06
CROWD = 3  # Gaussians within RADIUS_M that block a line of sight (a lone floater does not)
BEHIND_M = 1.5
MIN_OPACITY = 0.3
MAX_VIEWS_TRIED = 48


def sample_points(center, size, yaw_deg) -> np.ndarray:
    """[7, 3] building-frame points: the centre and halfway to each face of the box."""
    c = np.asarray(center, np.float64)
    a = np.radians(yaw_deg)
    axes = np.array([[np.cos(a), np.sin(a), 0.0], [-np.sin(a), np.cos(a), 0.0], [0.0, 0.0, 1.0]])
    pts = [c] + [c + sign * 0.25 * s * ax for s, ax in zip(size, axes) for sign in (-1, 1)]
    return np.array(pts)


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

    def seen_views(self, points_world: np.ndarray, size: float = 0.0) -> int:
        """How many views saw any of ``points_world`` [K, 3] of a place ``size`` metres across
        (stops counting at ``need``)."""
        reach = max(MARGIN_M, 0.5 * size + 0.2)
        tried = []
        for cam in self.cameras:
            inside = self._in_view(cam, points_world)
            if inside.any():
                tried.append((float(np.linalg.norm(cam.center - points_world[0])), cam, points_world[inside]))
        tried.sort(key=lambda t: t[0])
        step = max(1, len(tried) // MAX_VIEWS_TRIED)
        seen = 0
        for _, cam, pts in tried[::step]:
            if self.method == "depth":
                ok = any(self._seen_by_depth(cam, p) for p in pts)
            else:
                ok = any(self._seen_by_rays(cam.center, p, reach) for p in pts)
            seen += ok
            if seen >= self.need:
                break
        return seen
