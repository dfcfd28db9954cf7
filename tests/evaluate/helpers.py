"""Tiny hand-made scans with ground truth and result directories, for the evaluation tests."""

import json

import numpy as np

from splatscan.scene import Camera, MaskRecord, ScanDir, ViewMasks

W, H = 32, 24
CLASSES = ["door", "window"]


def rect(x0, y0, w, h):
    m = np.zeros((H, W), bool)
    m[y0:y0 + h, x0:x0 + w] = True
    return m


def view_masks(view, items, *, scores=True):
    """items: [(id, label, mask)] -> ViewMasks (score 0.9 when ``scores``)."""
    return ViewMasks(view, W, H, [MaskRecord.from_mask(i, lab, m, 0.9 if scores else None) for i, lab, m in items])


def make_scan(root, n_views=4, classes=CLASSES):
    scan = ScanDir.create(root, "tiny-eval", list(classes))
    cams = [Camera(f"v{i:03d}", W, H, 30.0, 30.0, W / 2, H / 2, np.eye(3), np.array([0.1 * i, 0, 0]))
            for i in range(n_views)]
    scan.write_cameras(cams, points=np.zeros((2, 3)))
    return scan


def write_gt(scan, objects, association, boxes, test_views):
    """objects {id: label}; association {view: [(id, label, mask)]}; boxes {view: [(label, bbox, obj)]}."""
    gt = scan.root / "gt"
    (gt / "association").mkdir(parents=True, exist_ok=True)
    (gt / "objects.json").write_text(json.dumps([{"id": i, "label": lab} for i, lab in objects.items()]))
    (gt / "test_views.txt").write_text("\n".join(test_views) + "\n")
    for v, items in association.items():
        view_masks(v, items, scores=False).write(gt / "association" / f"{v}.json")
    (gt / "boxes.json").write_text(json.dumps(
        {v: [{"label": lab, "bbox": list(b), "object": o} for lab, b, o in items] for v, items in boxes.items()}))


def write_result(out, masks, detections):
    """masks {view: [(id, label, mask)]}; detections {view: [(label, bbox, score)]}."""
    (out / "masks").mkdir(parents=True, exist_ok=True)
    for v, items in masks.items():
        view_masks(v, items).write(out / "masks" / f"{v}.json")
    (out / "detections.json").write_text(json.dumps(
        {v: [{"label": lab, "bbox": list(b), "score": s, "object": k + 1} for k, (lab, b, s) in enumerate(items)]
         for v, items in detections.items()}))


def standard_scene(tmp_path):
    """4 views, a door (id 1) and a window (id 2) seen in every view; returns (scan, gt association)."""
    scan = make_scan(tmp_path / "scan")
    views = scan.view_names
    door, window = rect(2, 2, 10, 16), rect(18, 4, 8, 8)
    assoc = {v: [(1, "door", door), (2, "window", window)] for v in views}
    boxes = {v: [("door", (2, 2, 10, 16), 1), ("window", (18, 4, 8, 8), 2)] for v in views}
    write_gt(scan, {1: "door", 2: "window"}, assoc, boxes, views)
    for v in views:  # the input masks the per-view baseline scores
        scan.write_masks(view_masks(v, [(1, "door", door), (2, "window", window)]))
    return scan, assoc, boxes
