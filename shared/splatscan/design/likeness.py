"""Does the splat hold, at a designed place, a thing like a given asset?

A designed object the detector missed still stands in the splat. When an asset of its class
stands a few metres off, the comparison would take that asset for the element, displaced; if
the designed place holds a body of Gaussians that no asset explains and whose colours are those
of that asset, the element is there (undetected) and the asset is another one of its kind,
not in the design. A true displacement leaves other things, or bare structure, at the designed
place: on the medium benches their colours shared at most 0.60 of the asset's (a moved desk
beside another desk), against 0.78 and 0.85 where the designed object stood undetected.

The measure: the Gaussians (opacity at least ``MIN_OPACITY``) inside the element's box, less
those in any asset's box grown by ``BOX_MARGIN_M`` and those within ``FLOOR_M`` of a storey's
floor; at least ``MIN_POINTS`` of them, spread off a plane by at least the occupied spread; the
intersection of their colour histogram (base colour, ``BINS`` per channel) with the asset's
Gaussians'."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import numpy.typing as npt

from splatscan.design.visibility import smallest_std

SH_C0 = 0.28209479177387814
MIN_OPACITY = 0.5
MIN_POINTS = 50
BOX_MARGIN_M = 0.05
FLOOR_M = 0.03
BINS = 4
ALIKE = 0.7  # histogram intersection from which the thing at the place is taken for the asset's kind


def _histogram(rgb: npt.NDArray[np.float64]) -> npt.NDArray[np.float64]:
    h = np.histogramdd(rgb, bins=BINS, range=[(0.0, 1.0)] * 3)[0].ravel()
    return h / max(float(h.sum()), 1.0)


def _in_box(pts: npt.NDArray[np.float64], center, size, yaw_deg: float, margin: float) -> npt.NDArray[np.bool_]:
    d = pts - np.asarray(center, np.float64)
    a = np.radians(yaw_deg)
    u, v = d[:, :2] @ [np.cos(a), np.sin(a)], d[:, :2] @ [-np.sin(a), np.cos(a)]
    length, width, height = (float(s) for s in size)
    return (np.abs(u) <= length / 2 + margin) & (np.abs(v) <= width / 2 + margin) & \
        (np.abs(d[:, 2]) <= height / 2 + margin)


class Likeness:
    """``alike(placed, asset)``: the unexplained thing at the element's place looks like ``asset``."""

    def __init__(self, scan, frame, result_dir: str | Path, assets, floors=(), min_spread_m: float = 0.01):
        self.scan, self.frame, self.result_dir = scan, frame, Path(result_dir)
        self.assets, self.floors, self.min_spread = list(assets), [float(z) for z in floors], min_spread_m
        self._tree = None
        self._bodies: dict[tuple[float, ...], npt.NDArray[np.intp] | None] = {}

    def _load(self) -> None:
        from scipy.spatial import cKDTree

        from splatscan.register.geometry import read_object_gaussians

        g = self.scan.gaussians()
        rows = np.flatnonzero(g.opacities >= MIN_OPACITY)
        self._pts = self.frame.to_building(np.asarray(g.means, np.float64)[rows])
        self._tree = cKDTree(self._pts)
        self._rgb_all = np.clip(0.5 + SH_C0 * np.asarray(g.sh[:, 0], np.float64), 0.0, 1.0)
        self._rgb = self._rgb_all[rows]
        # a result without it (a register made elsewhere) gives no likeness: every pairing stays allowed
        has_sets = (self.result_dir / "object_gaussians.npz").is_file()
        self._sets = read_object_gaussians(self.result_dir, len(self._rgb_all)) if has_sets else {}

    def _unexplained(self, center, size, yaw_deg: float) -> npt.NDArray[np.intp] | None:
        assert self._tree is not None  # _load ran
        idx = np.asarray(self._tree.query_ball_point(np.asarray(center, np.float64),
                                                     0.5 * float(np.linalg.norm(size)) + BOX_MARGIN_M), int)
        pts = self._pts[idx]
        keep = _in_box(pts, center, size, yaw_deg, 0.0)
        for a in self.assets:
            keep &= ~_in_box(pts, a.obox.center, a.obox.size, a.obox.yaw_deg, BOX_MARGIN_M)
        for z in self.floors:
            keep &= np.abs(pts[:, 2] - z) > FLOOR_M
        if keep.sum() < MIN_POINTS:
            return None
        return idx[keep] if smallest_std(pts[keep]) >= self.min_spread else None

    def share(self, p, asset) -> float | None:
        """Colour histogram intersection of the unexplained body at ``p``'s place with ``asset``'s
        Gaussians (None: no such body there, or the asset has no Gaussians)."""
        if self._tree is None:
            self._load()
        rows = self._sets.get(asset.id)
        if rows is None or len(rows) < MIN_POINTS:
            return None
        key = (*(float(v) for v in p.center), *(float(v) for v in p.element.size), float(p.yaw_deg))
        if key not in self._bodies:
            self._bodies[key] = self._unexplained(p.center, p.element.size, p.yaw_deg)
        here = self._bodies[key]
        if here is None:
            return None
        return float(np.minimum(_histogram(self._rgb[here]), _histogram(self._rgb_all[rows])).sum())

    def alike(self, p, asset) -> bool:
        share = self.share(p, asset)
        return share is not None and share >= ALIKE
