"""The simulated detector: deterministic per seed, ordered by noise level, same as synth."""

import json

import numpy as np
import pytest

from splatscan.detect.base import Detector
from splatscan.detect.simulated import SimulatedDetector
from splatscan.errors import InputError
from splatscan.scene import ScanDir
from splatscan.synthetic.detector_noise import NOISE_LEVELS, Instance, noisy_masks, view_rng


def _rates(scan: ScanDir, level: str, views):
    n_true = missed = fp = masks = 0
    for v in views:
        gt = scan.gt.instances(v)
        insts = [Instance(m.id, m.label, m.decode()) for m in gt.masks]
        r = noisy_masks(v, insts, scan.gt.depth(v), scan.classes, NOISE_LEVELS[level], view_rng(0, v, level))
        n_true += r.n_true
        missed += r.n_missed
        fp += r.n_false_positive
        masks += len(r.masks.masks)
    return missed / n_true, fp / max(masks, 1)


def test_noise_levels_order(office_scan):
    root, _ = office_scan
    scan = ScanDir(root)
    views = scan.view_names[::2]
    clean, paper, harsh = (_rates(scan, lv, views) for lv in ("clean", "paper", "harsh"))
    assert clean == (0.0, 0.0)
    assert clean[0] < paper[0] < harsh[0]
    assert clean[1] < paper[1] < harsh[1]


def test_clean_masks_equal_ground_truth(corridor_scan):
    root, _ = corridor_scan
    scan = ScanDir(root)
    v = scan.view_names[3]
    det = SimulatedDetector(root, "clean", 0)
    out = det.detect(v, None, scan.classes)
    gt = scan.gt.instances(v)
    assert sorted(m.rle["counts"] for m in out.masks) == sorted(m.rle["counts"] for m in gt.masks)
    assoc = {m.id: m.rle["counts"] for m in det.last_association.masks}
    assert assoc == {m.id: m.rle["counts"] for m in gt.masks}


def test_detector_matches_synth_and_is_deterministic(corridor_scan):
    root, summary = corridor_scan
    scan = ScanDir(root)
    det = SimulatedDetector(root, "paper", seed=summary["seed"])
    assert isinstance(det, Detector)
    other = SimulatedDetector(root, "paper", seed=summary["seed"] + 1)
    differs = 0
    for v in scan.view_names[:16]:
        a = det.detect(v, None, scan.classes)
        assert a.to_json() == json.loads((root / "masks" / f"{v}.json").read_text())
        assert det.detect(v, None, scan.classes).to_json() == a.to_json()
        differs += other.detect(v, None, scan.classes).to_json() != a.to_json()
        ids = [m.id for m in a.masks]
        assert sorted(ids) == list(range(1, len(ids) + 1))  # per-view ids
        assert all(0 <= m.score <= 1 for m in a.masks)
    assert differs > 0
    v = scan.gt.test_views[0]
    det.detect(v, None, scan.classes)
    assert det.last_association.to_json() == json.loads((root / "gt" / "association" / f"{v}.json").read_text())


def test_scores_fall_with_distance_and_area(office_scan):
    root, _ = office_scan
    scan = ScanDir(root)
    det = SimulatedDetector(root, "paper", 0)
    area, score, depth = [], [], []
    for v in scan.view_names:
        det.detect(v, None, scan.classes)
        d = scan.gt.depth(v)
        for a in det.last_association.masks:
            mk = a.decode()
            area.append(mk.mean())
            score.append(a.score)
            depth.append(np.median(d[mk]))
    area, score, depth = map(np.asarray, (area, score, depth))
    assert np.corrcoef(np.log(area), score)[0, 1] > 0.2
    assert np.corrcoef(depth, score)[0, 1] < 0


def test_detector_needs_ground_truth(tmp_path):
    from splatscan.scene import ScanDir as SD

    SD.create(tmp_path / "s", "x", ["door"])
    with pytest.raises(InputError, match="ground truth"):
        SimulatedDetector(tmp_path / "s")
    with pytest.raises(InputError, match="noise level"):
        from splatscan.synthetic.detector_noise import noise_config
        noise_config("medium")


def test_per_view_map_orders_with_noise(office_scan):
    detection = pytest.importorskip("splatscan.evaluate.detection")
    root, _ = office_scan
    scan = ScanDir(root)
    views = scan.view_names
    gts = {v: [detection.Box(m.label, tuple(m.bbox)) for m in scan.gt.instances(v).masks] for v in views}
    maps = {}
    for level in ("clean", "paper", "harsh"):
        det = SimulatedDetector(scan, level, 0)
        dets = {v: [detection.Box(m.label, tuple(m.bbox), m.score) for m in det.detect(v, None, scan.classes).masks]
                for v in views}
        maps[level] = detection.detection_scores(views, dets, gts, with_coco=False)["map50"]
    assert maps["clean"] == pytest.approx(1.0)
    assert 0.1 < maps["paper"] < 0.6  # bench/synth.py measures ~0.3 on small/medium scans
    assert maps["harsh"] < maps["paper"]
