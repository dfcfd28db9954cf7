"""What the other capture's own views say about a place (docs/rescans.md, "Checking claims").

A claim "removed" (or "added") says the other capture has no such object there. Its views can
check that: a view *sees the place* when the asset's points project into it and the segments
from the view's camera to them cross no surface of the other capture's own splat (an opaque
Gaussian within the presence radius of a point sampled every radius along the segment; the
last few radii before the point are left out, where its support is); such a view *shows the
label there* when one of its detector masks (``masks/<view>.json``) of that label covers the
projected points. A claim no view of the other capture sees cannot be checked: the comparison reports it
as ``unverified`` rather than as a change.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any

import numpy as np
import numpy.typing as npt

from splatscan.scene.masks import decode_rle

if TYPE_CHECKING:
    from splatscan.scene.scandir import ScanDir

F64 = npt.NDArray[np.float64]
Bools = npt.NDArray[np.bool_]
LabelledRle = tuple[str, dict[str, Any]]  # (a mask's label, its COCO RLE)


@dataclass
class Look:
    views: int  # views that see the place
    shown: int  # of those, views with a mask of the label over it
    checked: int  # views looked at (the place in their frustum)
    names: list[str]

    @property
    def share_shown(self) -> float:
        return self.shown / self.views if self.views else 0.0

    def to_json(self) -> dict[str, Any]:
        return {"views_seeing": self.views, "views_showing_label": self.shown, "views_checked": self.checked,
                "views": self.names[:6]}


class ViewEvidence:
    """One scan's cameras and detector masks, asked about places in its own frame.
    ``occupied(points [N, 3]) -> bool [N]``: whether this scan's splat has a surface there."""

    def __init__(self, scan: ScanDir, occupied: Callable[[F64], Bools], radius: float, max_views: int = 8,
                 max_checked: int = 24, min_visible: float = 0.3, min_cover: float = 0.3, points: int = 24,
                 max_range: float = 0.0) -> None:
        self.scan = scan
        self.occupied, self.radius = occupied, float(radius)
        self.cams = list(scan.cameras.values())
        self.centres = np.array([c.center for c in self.cams]) if self.cams else np.zeros((0, 3))
        self.max_views, self.max_checked = max_views, max_checked
        self.min_visible, self.min_cover, self.points = min_visible, min_cover, points
        self.max_range = max_range
        self._masks: dict[str, list[LabelledRle]] = {}

    def _masks_of(self, view: str) -> list[LabelledRle]:
        if view not in self._masks:
            import json

            path = self.scan.mask_path(view)
            out: list[LabelledRle] = []
            if path.is_file():
                try:
                    doc = json.loads(path.read_text())
                    out = [(str(m.get("label")), m.get("rle")) for m in doc.get("masks", []) if m.get("rle")]
                except (OSError, ValueError):
                    out = []
            self._masks[view] = out
        return self._masks[view]

    def _clear(self, centre: F64, pts: F64) -> Bools:
        """For each point, whether the segment from ``centre`` to it crosses no surface."""
        step = self.radius
        vec = pts - centre
        length = np.linalg.norm(vec, axis=1)
        n = np.maximum(0, np.floor((length - 4 * step) / step).astype(int))
        if n.max(initial=0) == 0:
            return np.ones(len(pts), bool)
        k = np.arange(1, n.max() + 1)
        frac = (k[None, :] * step) / np.maximum(length[:, None], 1e-9)
        valid = k[None, :] <= n[:, None]
        samples = centre + frac[..., None] * vec[:, None, :]
        hit = np.zeros(valid.shape, bool)
        hit[valid] = self.occupied(samples[valid])
        return np.logical_not(hit.any(axis=1))

    def look(self, points: npt.ArrayLike, label: str, seed: int = 0) -> Look:
        """Which of this scan's views see ``points`` (this scan's frame) and show ``label`` there."""
        pts = np.asarray(points, np.float64)
        if len(pts) == 0 or not len(self.cams):
            return Look(0, 0, 0, [])
        if len(pts) > self.points:
            pts = pts[np.random.default_rng(seed).choice(len(pts), self.points, replace=False)]
        centre = np.median(pts, axis=0)
        dist = np.linalg.norm(self.centres - centre, axis=1)
        order = np.argsort(dist)
        seeing = shown = checked = 0
        names: list[str] = []
        for k in order:
            if seeing >= self.max_views or checked >= self.max_checked:
                break
            if self.max_range and dist[k] > self.max_range:
                break
            cam = self.cams[int(k)]
            uv, z = cam.project(pts)
            inside = (z > 0) & np.isfinite(uv).all(axis=1)
            inside &= (uv[:, 0] >= 0) & (uv[:, 0] < cam.width) & (uv[:, 1] >= 0) & (uv[:, 1] < cam.height)
            if inside.mean() < 0.5:
                continue
            checked += 1
            visible = self._clear(self.centres[k], pts[inside])
            if visible.mean() < self.min_visible:
                continue
            seeing += 1
            names.append(cam.name)
            uu = uv[inside][visible, 0].astype(int)
            vv = uv[inside][visible, 1].astype(int)
            for lab, rle in self._masks_of(cam.name):
                if lab != label:
                    continue
                m = decode_rle(rle)
                if m.shape != (cam.height, cam.width):
                    continue
                if m[vv, uu].mean() >= self.min_cover:
                    shown += 1
                    break
        return Look(seeing, shown, checked, names)
