"""Masks of corrected assets that no input mask gives whole: a split asset's masks cut between
its pieces, and an added asset's masks where the detector had none.

A split piece and the rest of its asset often share one input mask (the detector saw them as
one). In each view where they do, every pixel of the mask goes to the piece whose Gaussian
centres project nearest to it. An added asset takes the scan's input mask that matches its
sighting (box IoU >= 0.5, or a mask of its label whose box holds 80 % of the sighting's: one
view shows a small object's top face, less than the detector outlined) when one is free, else
the mask its visible Gaussian centres cover
(each centre a disc of ``DISC_PX``, holes filled), marked ``"source": "inspector"``."""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

import numpy as np
import numpy.typing as npt

from splatscan.corrections.geometry import Splat, render_depths, surface, visible_in
from splatscan.corrections.state import Corrected, CorrectedAsset
from splatscan.scene.cameras import Camera
from splatscan.scene.masks import MaskRecord, ViewMasks, encode_rle, rle_bbox
from splatscan.scene.scandir import ScanDir

F64 = npt.NDArray[np.float64]
DISC_PX = 2
MIN_PART_PX = 4
MATCH_IOU = 0.5
CONTAINED = 0.8  # a sighting this much inside an input mask of its label's box matches it


def box_iou(a: Sequence[float], b: Sequence[float]) -> float:
    ax, ay, aw, ah = a
    bx, by, bw, bh = b
    iw = max(0.0, min(ax + aw, bx + bw) - max(ax, bx))
    ih = max(0.0, min(ay + ah, by + bh) - max(ay, by))
    inter = iw * ih
    union = aw * ah + bw * bh - inter
    return inter / union if union > 0 else 0.0


def projected(cam: Camera, points: F64) -> F64:
    uv, z = cam.project(points)
    ok = np.isfinite(uv).all(axis=1) & (z > 0)
    return np.asarray(uv[ok], np.float64)


def families(c: Corrected) -> list[list[int]]:
    """Groups of visible assets that were one before a split: the asset and its pieces."""
    root: dict[int, int] = {}
    by_id = {a.object_id: a for a in c.assets}
    for a in c.visible():
        r = a.object_id
        while by_id.get(r) is not None and by_id[r].split_from is not None:
            r = int(by_id[r].split_from)  # type: ignore[arg-type]
        root[a.object_id] = r
    groups: dict[int, list[int]] = {}
    for aid, r in root.items():
        groups.setdefault(r, []).append(aid)
    return [sorted(g) for g in groups.values() if len(g) > 1]


def cut(mask: npt.NDArray[np.bool_], sides: list[F64]) -> list[npt.NDArray[np.bool_]]:
    """The mask's pixels, each given to the side whose projected centres are nearest."""
    from scipy.spatial import cKDTree

    ys, xs = np.nonzero(mask)
    pix = np.stack([xs + 0.5, ys + 0.5], axis=1)
    dist = np.full((len(sides), len(pix)), np.inf)
    for k, pts in enumerate(sides):
        if len(pts):
            dist[k] = cKDTree(pts).query(pix, k=1)[0]
    owner = dist.argmin(axis=0)
    out = []
    for k in range(len(sides)):
        part = np.zeros_like(mask)
        part[ys[owner == k], xs[owner == k]] = True
        out.append(part)
    return out


def split_masks(scan: ScanDir, splat: Splat, c: Corrected, masks: dict[str, ViewMasks]) -> None:
    """Cut the masks the pieces of one split asset share between them (in place): each pixel
    goes to the piece whose Gaussians the view shows there (``geometry.visible_in``) project
    nearest, so a door's Gaussians hidden behind a sign split off it do not claim the sign."""
    cams = scan.cameras
    labels = {a.object_id: a.label for a in c.visible()}
    todo = [
        (fam, view)
        for fam in families(c)
        for view, vm in masks.items()
        if view in cams and any(m.id in fam for m in vm.masks)
    ]
    render_depths(scan, splat, [view for _, view in todo])
    for fam, view in todo:
        vm = masks[view]
        mine = [m for m in vm.masks if m.id in fam]
        whole = np.zeros((vm.height, vm.width), bool)
        for m in mine:
            whole |= m.decode()
        rows = [c.rows(i) for i in fam]
        sides = [projected(cams[view], splat.means[visible_in(scan, splat, cams[view], whole, r)]) for r in rows]
        if not any(len(sd) for sd in sides):
            sides = [projected(cams[view], splat.means[r]) for r in rows]
        best = max(mine, key=lambda m: m.score or 0.0)
        keep = [m for m in vm.masks if m.id not in fam]
        for aid, part in zip(fam, cut(whole, sides), strict=True):
            if part.sum() >= MIN_PART_PX:
                keep.append(MaskRecord(aid, labels[aid], encode_rle(part), best.score, dict(best.extra)))
        vm.masks = sorted(keep, key=lambda m: m.id)


def rendered_mask(cam: Camera, points: F64, box: Sequence[float], depth: F64) -> npt.NDArray[np.bool_]:
    """The pixels the visible centres (not behind the surface ``depth``) cover inside the
    sighting's box (discs, holes filled)."""
    from scipy.ndimage import binary_dilation, binary_fill_holes

    from splatscan.corrections.geometry import MIN_BAND

    uv, z = cam.project(points)
    x, y, w, h = box
    with np.errstate(invalid="ignore"):
        inside = (z > 0) & (uv[:, 0] >= x) & (uv[:, 0] < x + w) & (uv[:, 1] >= y) & (uv[:, 1] < y + h)
        inside &= (uv[:, 0] >= 0) & (uv[:, 0] < cam.width) & (uv[:, 1] >= 0) & (uv[:, 1] < cam.height)
    px0 = np.clip(np.nan_to_num(uv).astype(np.int64), 0, [cam.width - 1, cam.height - 1])
    inside &= z <= depth[px0[:, 1], px0[:, 0]] * 1.05 + MIN_BAND
    mask = np.zeros((cam.height, cam.width), bool)
    px = np.clip(uv[inside].astype(np.int64), 0, [cam.width - 1, cam.height - 1])
    mask[px[:, 1], px[:, 0]] = True
    mask = binary_dilation(mask, iterations=DISC_PX)
    return np.asarray(binary_fill_holes(mask), bool)


def inside_share(inner: Sequence[float], outer: Sequence[float]) -> float:
    """The share of box ``inner`` that lies inside box ``outer``."""
    ix, iy, iw, ih = inner
    ox, oy, ow, oh = outer
    w = max(0.0, min(ix + iw, ox + ow) - max(ix, ox))
    h = max(0.0, min(iy + ih, oy + oh) - max(iy, oy))
    return w * h / (iw * ih) if iw * ih > 0 else 0.0


def match(m: MaskRecord, label: str, box: Sequence[float]) -> float:
    """How well input mask ``m`` is the added asset's (label ``label``, sighting ``box``): the
    boxes' IoU, or, for a mask of its label, the share of the sighting inside the mask's box
    scaled to reach MATCH_IOU at CONTAINED (what one view shows of a small object, its top face,
    is a part of what the detector outlined)."""
    iou = box_iou(m.bbox, box)
    return max(iou, MATCH_IOU * inside_share(box, m.bbox) / CONTAINED) if m.label == label else iou


def added_masks(
    scan: ScanDir,
    splat: Splat,
    c: Corrected,
    masks: dict[str, ViewMasks],
    a: CorrectedAsset,
    outlined: tuple[str, dict[str, Any]] | None = None,
) -> list[float]:
    """Masks for an added asset in the views that see it: the input mask matching its sighting
    (``match``: box IoU >= 0.5, or a mask of its label holding 80 % of the sighting's box; or of
    the outline the inspector drew there, ``outlined``: view, RLE) when free, else that
    outline, else the pixels its visible centres cover (overlapping other assets' masks where it lies in
    front of them or inside them: a window in a door); returns the scores of the input masks taken."""
    scores = []
    cams = scan.cameras
    for s in a.sightings:
        cam = cams.get(s.view)
        if cam is None:
            continue
        vm = masks.setdefault(s.view, ViewMasks(s.view, cam.width, cam.height, []))
        drawn_here = outlined is not None and outlined[0] == s.view
        box = rle_bbox(outlined[1]) if outlined is not None and drawn_here else s.bbox
        taken = [m.bbox for m in vm.masks]
        inputs = scan.read_masks(s.view).masks if scan.has_masks(s.view) else []
        best = max(inputs, key=lambda m: match(m, a.label, box), default=None)
        if (
            best is not None
            and match(best, a.label, box) >= MATCH_IOU
            and all(box_iou(best.bbox, t) < MATCH_IOU for t in taken)
        ):
            vm.masks.append(MaskRecord(a.object_id, a.label, best.rle, best.score, {}))
            scores.append(float(best.score or 0.0))
            continue
        if outlined is not None and drawn_here:
            vm.masks.append(MaskRecord(a.object_id, a.label, outlined[1], 1.0, {"source": "inspector"}))
            continue
        drawn = rendered_mask(cam, splat.means[c.rows(a.object_id)], s.bbox, surface(scan, cam, splat))
        if drawn.sum() >= MIN_PART_PX:
            vm.masks.append(MaskRecord(a.object_id, a.label, encode_rle(drawn), 1.0, {"source": "inspector"}))
    return scores
