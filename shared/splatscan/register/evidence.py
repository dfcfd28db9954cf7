"""The proof that an asset is there: every sighting, the best view, its crop, and the source
360° frame of a capture ingested from video or panoramas."""

from __future__ import annotations

from collections.abc import Iterable, Sequence
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np
import numpy.typing as npt

from splatscan.register.model import BestView, Sighting, SourceFrame
from splatscan.scene import ScanDir

if TYPE_CHECKING:
    from splatscan.inventory import AssetRecord


def mask_sightings(scan: ScanDir, assets: Iterable[AssetRecord]) -> dict[int, list[Sighting]]:
    """{object id: its relabelled masks (the inventory's "mask" sightings; a relabelled mask's
    id is its object's id) in the scan's view order}."""
    pos = {v: i for i, v in enumerate(scan.view_names)}
    out: dict[int, list[Sighting]] = {}
    for a in assets:
        seen = sorted((s for s in a.sightings if s.source == "mask"), key=lambda s: pos.get(s.view, len(pos)))
        out[a.object_id] = [Sighting(s.view, a.object_id, _box(round(float(v), 2) for v in s.bbox),
                                     round(float(s.score or 0.0), 6)) for s in seen]
    return out


def _box(values: Iterable[float]) -> tuple[float, float, float, float]:
    x, y, w, h = values
    return (x, y, w, h)


def border_share(bbox: Sequence[float], width: int, height: int, tol: float = 1.0) -> float:
    """The share of the box's perimeter lying on the image's edge (a cut-off object)."""
    x, y, w, h = bbox
    on = (h if x <= tol else 0) + (h if x + w >= width - tol else 0) + (w if y <= tol else 0) + \
         (w if y + h >= height - tol else 0)
    return on / max(2 * (w + h), 1e-9)


def best_sighting(sightings: list[Sighting], sizes: dict[str, tuple[int, int]]) -> Sighting | None:
    def worth(s: Sighting) -> float:
        w, h = sizes[s.view]
        return s.bbox[2] * s.bbox[3] * max(s.score, 1e-3) * (1.0 - border_share(s.bbox, w, h))
    return max(sightings, key=worth, default=None)


def write_crop(scan: ScanDir, s: Sighting, path: Path, size: int,
               cache: dict[str, npt.NDArray[np.uint8] | None]) -> bool:
    from PIL import Image

    from splatscan.inventory import crop_thumbnail

    if s.view not in cache:
        cache.clear()  # views come in order; keep one image
        cache[s.view] = scan.image_rgb(s.view)
    img = cache[s.view]
    if img is None:
        return False
    path.parent.mkdir(parents=True, exist_ok=True)
    Image.fromarray(crop_thumbnail(img, s.bbox, size, margin=0.25)).save(path, quality=90)
    return True


class SourceFrames:
    """Maps a view of a 360° capture back to its panorama: the frame, its time, the pixel."""

    def __init__(self, scan: ScanDir) -> None:
        from splatscan.capture.ingest import read_rig

        extra = scan.meta.extra or {}
        capture: dict[str, Any] = extra.get("capture") or {}
        self.rig = read_rig(scan) if "rig" in extra else None
        self.frames: list[str] = list(capture.get("frames") or [])
        self.times: list[float | None] = list(capture.get("frame_times_s") or [])
        size = capture.get("panorama_size")
        self.pano_size = (int(size[0]), int(size[1])) if size else None
        self.index = {f: i for i, f in enumerate(self.frames)}
        self.cameras = scan.cameras

    @property
    def available(self) -> bool:
        return self.rig is not None and bool(self.frames) and bool(self.pano_size)

    def of(self, view: str, center_world: npt.ArrayLike) -> SourceFrame | None:
        from splatscan.capture.rig import equirect_from_dirs

        if self.rig is None or not self.frames or self.pano_size is None or "_c" not in view:
            return None
        frame, _, k = view.rpartition("_c")
        if frame not in self.index or not k.isdigit() or int(k) >= len(self.rig.views):
            return None
        cam = self.cameras[view]
        pano_from_world = self.rig.views[int(k)].cam_from_pano.T @ np.asarray(cam.R)
        d = pano_from_world @ (np.asarray(center_world, np.float64) - cam.center)
        u, v = equirect_from_dirs(d / np.linalg.norm(d), *self.pano_size)
        i = self.index[frame]
        t = self.times[i] if i < len(self.times) else None
        return SourceFrame(frame, i, None if t is None else round(float(t), 4),
                           (round(float(u), 1), round(float(v), 1)), self.pano_size)


def best_view(s: Sighting, crop: str | None) -> BestView:
    return BestView(s.view, s.mask, s.bbox, s.score, crop)
