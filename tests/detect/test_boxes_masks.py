"""OWLv2 box geometry, per-class thresholds, per-class NMS and drone-region removal."""

from __future__ import annotations

import numpy as np
import pytest
import torch

from splatscan.detect.classes import ClassSpec
from splatscan.detect.owlv2_sam import Owlv2SamConfig, Owlv2SamDetector
from splatscan.scene.scandir import ScanDir
from tests.detect.conftest import CLASSES, VIEWS, _image

KEEP_ALL = Owlv2SamConfig(nms_iou=1.0, min_confidence=0.0, max_boxes=10_000, min_box_px=0.0)


@pytest.fixture(scope="module")
def loaded(models):
    from splatscan.detect.loading import load_owlv2, load_sam

    proc, owl = load_owlv2(models["owlv2"])
    return proc, owl, load_sam(models["sam"])


def detector(loaded, thresholds=None, config=KEEP_ALL, default=0.0):
    thresholds = thresholds or {}
    specs = [ClassSpec(c, c, thresholds.get(c, default)) for c in CLASSES]
    return Owlv2SamDetector(*loaded, specs, config)


def as_set(b):
    return sorted(tuple(np.round(np.r_[row, s, label], 3))
                  for row, s, label in zip(b.xyxy, b.scores, b.labels, strict=False))


def test_non_square_boxes_are_in_the_view_frame(loaded):
    """OWLv2 pads bottom/right to a square: a view and the same view padded by hand to a square
    must give the same boxes in pixels (once clipped to the view)."""
    det = detector(loaded)
    img = _image(128, 80, 7)
    square = np.zeros((128, 128, 3), np.uint8)
    square[:80] = img
    a, b = det.boxes([img])[0], det.boxes([square])[0]
    b.xyxy[:, 1::2] = b.xyxy[:, 1::2].clip(0, 80)
    assert len(a.scores) > 10 and a.xyxy[:, 2].max() <= 128 and a.xyxy[:, 3].max() <= 80
    assert as_set(a) == as_set(b)
    # and OWLv2's normalised boxes scale by max(H, W), not by H and W separately
    inputs = det.processor(text=[CLASSES], images=[img], return_tensors="pt", padding="max_length", truncation=True)
    with torch.no_grad():
        cx, cy, w, h = det.owlv2(**inputs).pred_boxes[0].unbind(-1)
    i = int(np.argmax(a.scores))
    xyxy = (torch.stack([cx - w / 2, cy - h / 2, cx + w / 2, cy + h / 2], -1) * 128)
    xyxy[:, 1::2] = xyxy[:, 1::2].clamp(0, 80)
    xyxy[:, 0::2] = xyxy[:, 0::2].clamp(0, 128)
    assert np.abs(xyxy.numpy() - a.xyxy[i]).max(1).min() < 1e-3


def test_per_class_thresholds(loaded):
    img = _image(96, 96, 3)
    base = detector(loaded, default=0.2).boxes([img])[0]
    labels, counts = np.unique(base.labels, return_counts=True)
    assert len(labels) >= 2, "the tiny model should fire on at least two classes"
    hi, mid = (int(k) for k in labels[np.argsort(-counts)][:2])
    mid_thr = float(np.median(base.scores[base.labels == mid]))
    thr = {CLASSES[hi]: 0.99, CLASSES[mid]: mid_thr}
    tuned = detector(loaded, thr, default=0.2).boxes([img])[0]
    assert hi not in tuned.labels  # raised out of reach
    names = [CLASSES[i] for i in tuned.labels]
    assert all(s > thr.get(n, 0.2) for s, n in zip(tuned.scores, names, strict=False))
    for k in set(range(len(CLASSES))) - {hi, mid}:  # the untouched classes keep exactly their boxes
        assert as_set_label(base, k) == as_set_label(tuned, k)
    assert 0 < (tuned.labels == mid).sum() == (base.scores[base.labels == mid] > mid_thr).sum()


def as_set_label(b, k):
    sel = b.labels == k
    return sorted(map(tuple, np.round(np.c_[b.xyxy[sel], b.scores[sel]], 4)))


def _iou(a, b):
    x0, y0 = np.maximum(a[:2], b[:2])
    x1, y1 = np.minimum(a[2:], b[2:])
    inter = max(x1 - x0, 0) * max(y1 - y0, 0)
    area = lambda r: (r[2] - r[0]) * (r[3] - r[1])  # noqa: E731
    return inter / (area(a) + area(b) - inter)


def test_nms_is_per_class(loaded):
    img = _image(96, 96, 5)
    every = detector(loaded, default=0.0).boxes([img])[0]
    cfg = Owlv2SamConfig(nms_iou=0.3, min_confidence=0.0, max_boxes=10_000, min_box_px=0.0)
    kept = detector(loaded, default=0.0, config=cfg).boxes([img])[0]
    assert 0 < len(kept.scores) < len(every.scores)
    cross = 0
    for i in range(len(kept.scores)):
        for j in range(i + 1, len(kept.scores)):
            iou = _iou(kept.xyxy[i], kept.xyxy[j])
            if kept.labels[i] == kept.labels[j]:
                assert iou <= 0.3 + 1e-6
            elif iou > 0.3:
                cross += 1
    assert cross > 0, "boxes of different classes overlapping beyond nms_iou must survive"
    # every suppressed box overlaps a kept, better box of its class
    kept_rows = {tuple(np.round(r, 4)) for r in kept.xyxy}
    for r, s, lab in zip(every.xyxy, every.scores, every.labels, strict=False):
        if tuple(np.round(r, 4)) in kept_rows:
            continue
        same = kept.labels == lab
        assert any(_iou(r, k) > 0.3 and ks >= s for k, ks in zip(kept.xyxy[same], kept.scores[same], strict=False))
    capped = detector(loaded, default=0.0, config=Owlv2SamConfig(nms_iou=0.3, max_boxes=3)).boxes([img])[0]
    assert np.allclose(capped.scores, kept.scores[:3])


def test_batch_equals_single_views(loaded):
    from splatscan.detect.base import Detector

    det = detector(loaded, default=0.3, config=Owlv2SamConfig(min_confidence=0.05))
    assert isinstance(det, Detector)
    imgs = [_image(96, 96, 1), _image(96, 96, 2)]
    both = det.detect_batch(["a", "b"], imgs)
    for vm, img, name in zip(both, imgs, ["a", "b"], strict=False):
        one = det.detect(name, img, CLASSES)
        assert [m.label for m in one.masks] == [m.label for m in vm.masks]
        assert np.allclose([m.score for m in one.masks], [m.score for m in vm.masks], atol=1e-4)


def test_min_confidence_and_class_subset(loaded):
    img = _image(96, 96, 4)
    all_ = detector(loaded, default=0.2, config=Owlv2SamConfig(min_confidence=0.0)).detect("v", img, CLASSES)
    cut = 0.5 * (min(m.score for m in all_.masks) + max(m.score for m in all_.masks))
    high = detector(loaded, default=0.2, config=Owlv2SamConfig(min_confidence=cut)).detect("v", img, CLASSES)
    assert 0 < len(high.masks) < len(all_.masks) and all(m.score >= cut for m in high.masks)
    only = detector(loaded, default=0.2, config=Owlv2SamConfig(min_confidence=0.0)).detect("v", img, ["window"])
    assert {m.label for m in only.masks} <= {"window"}
    assert len(only.masks) == sum(m.label == "window" for m in all_.masks)


def test_drone_region_is_removed(scan, models):
    from PIL import Image

    from splatscan.detect.run import DetectParams, run_detection

    params = DetectParams(owlv2=str(models["owlv2"]), sam=str(models["sam"]), box_threshold=0.3,
                          min_confidence=0.05)
    run_detection(scan, params)
    s = ScanDir(scan)
    plain = {v: s.read_masks(v) for v, _, _ in VIEWS}
    view, w, h = VIEWS[0]
    drone = np.zeros((h, w), bool)
    drone[h // 2:, :] = True  # the lower half, where the drone body would be
    (scan / "drone_mask").mkdir()
    Image.fromarray(drone.astype(np.uint8) * 255).save(scan / "drone_mask" / f"{view}.png")
    s.meta.extra = {**(s.meta.extra or {}), "drone_mask": "drone_mask/{view}.png"}
    s.save_meta()
    run_detection(scan, params.__class__(**{**params.to_dict(), "overwrite": True}))
    s = ScanDir(scan)
    cut = s.read_masks(view)
    expect = [m.decode() & ~drone for m in plain[view].masks]
    expect = [e for e in expect if e.any()]
    got = [m.decode() for m in cut.masks]
    assert len(got) == len(expect) and all((g == e).all() for g, e in zip(got, expect, strict=False))
    assert not any((g & drone).any() for g in got)
    for v, _, _ in VIEWS[1:]:  # views without a drone file are untouched
        assert [m.rle for m in s.read_masks(v).masks] == [m.rle for m in plain[v].masks]
