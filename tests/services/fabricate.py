"""Fabricated scans and codebook results (docs/formats.md), for tests that must not depend on the
pipeline's stages: a few pinhole views of box-shaped objects, their masks, a result dir."""

from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np
from PIL import Image

from splatscan.scene import Camera, GaussianScene, MaskRecord, ScanDir, ViewMasks

CLASSES = ["door", "window", "fire extinguisher"]
OBJECTS = [  # id, label, box min, box max, confidence (the mean mask score, in [0, 1])
    (1, "door", (-1.0, -1.0, 4.0), (-0.4, 1.0, 4.3), 0.95),
    (2, "window", (0.3, -0.8, 4.5), (1.1, 0.0, 4.6), 0.8),
    (3, "fire extinguisher", (-0.2, 0.4, 3.5), (0.1, 0.9, 3.7), 0.7),
]
W, H = 96, 72


def cameras(n_views: int = 4) -> list[Camera]:
    cams = []
    for i in range(n_views):
        c = np.array([-0.6 + 0.4 * i, 0.0, 0.0])
        R = np.eye(3)
        cams.append(Camera(f"v{i:02d}", W, H, 60.0, 60.0, W / 2, H / 2, R, -R @ c, f"v{i:02d}.png"))
    return cams


def _box_mask(cam: Camera, lo, hi) -> np.ndarray | None:
    corners = np.array([[x, y, z] for x in (lo[0], hi[0]) for y in (lo[1], hi[1]) for z in (lo[2], hi[2])])
    uv, depth = cam.project(corners)
    if np.any(depth <= 0):
        return None
    x0, y0 = np.clip(np.floor(uv.min(0)), 0, [W, H]).astype(int)
    x1, y1 = np.clip(np.ceil(uv.max(0)), 0, [W, H]).astype(int)
    if x1 - x0 < 2 or y1 - y0 < 2:
        return None
    m = np.zeros((H, W), bool)
    m[y0:y1, x0:x1] = True
    return m


def make_scan(root: Path, n_views: int = 4, seed: int = 0) -> ScanDir:
    """scan.json, sparse/0, gaussians.ply (points inside each object box plus background),
    images/ and masks/ (one mask per visible object, per-view ids)."""
    rng = np.random.default_rng(seed)
    scan = ScanDir.create(root, "fabricated", CLASSES)
    cams = cameras(n_views)
    scan.write_cameras(cams, points=rng.uniform(-1, 1, (20, 3)) + [0, 0, 4])
    means = [rng.uniform(lo, hi, (40, 3)) for _, _, lo, hi, _ in OBJECTS]
    means.append(rng.uniform([-2, -2, 6], [2, 2, 6.5], (60, 3)))
    means = np.concatenate(means)
    n = len(means)
    scene = GaussianScene.from_activated(means, np.full((n, 3), 0.02), np.tile([1.0, 0, 0, 0], (n, 1)),
                                         np.full(n, 0.9), rng.uniform(0, 1, (n, 3)))
    scan.write_gaussians(scene)
    (root / "images").mkdir(exist_ok=True)
    for cam in cams:
        img = np.full((H, W, 3), 200, np.uint8)
        masks = []
        for k, (oid, label, lo, hi, _) in enumerate(OBJECTS):
            m = _box_mask(cam, lo, hi)
            if m is not None:
                img[m] = [(60 * oid) % 255, 100, 255 - 50 * oid]
                masks.append(MaskRecord.from_mask(len(masks) + 1, label, m, 0.9 - 0.1 * k))
        Image.fromarray(img).save(root / "images" / cam.image_name)
        scan.write_masks(ViewMasks(cam.name, W, H, masks))
    return ScanDir(root)


def make_result(scan: ScanDir, out: Path) -> dict:
    """A codebook result for ``scan``: every fabricated object, its Gaussians, relabelled masks
    and rendered boxes. Returns the codebook.json document."""
    out.mkdir(parents=True, exist_ok=True)
    objects, groups = [], {}
    for k, (oid, label, lo, hi, conf) in enumerate(OBJECTS):
        idx = np.arange(40 * k, 40 * (k + 1), dtype=np.int64)
        groups[str(oid)] = idx
        objects.append({"id": oid, "label": label, "label_scores": {label: conf * 2, "door": 0.1} if label != "door"
                        else {"door": conf * 2}, "confidence": conf, "n_masks": 0, "n_gaussians": len(idx),
                        "center": [(a + b) / 2 for a, b in zip(lo, hi, strict=False)],
                        "bbox_min": list(lo), "bbox_max": list(hi)})
    detections = {}
    for view in scan.view_names:
        vm = scan.read_masks(view)
        relabelled = []
        for m in vm.masks:
            oid = next(o[0] for o in OBJECTS if o[1] == m.label)
            relabelled.append(MaskRecord(oid, m.label, m.rle, m.score))
            objects[oid - 1]["n_masks"] += 1
        ViewMasks(view, vm.width, vm.height, relabelled).write(out / "masks" / f"{view}.json")
        detections[view] = [{"label": m.label, "bbox": m.bbox, "score": m.score, "object": m.id} for m in relabelled]
    for o in objects:  # the paper's c_O = ln(n_masks) x the mean mask score
        o["score_aggregate"] = round(math.log(o["n_masks"]) * o["confidence"], 6) if o["n_masks"] > 1 else 0.0
    np.savez(out / "object_gaussians.npz", **groups)
    (out / "detections.json").write_text(json.dumps(detections))
    doc = {"format": "splatscan-codebook/1", "method": "ours", "params": {}, "objects": objects,
           "timings_s": {"total": 0.1}}
    (out / "codebook.json").write_text(json.dumps(doc))
    return doc
