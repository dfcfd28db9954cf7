import numpy as np
import pytest

from splatscan.errors import FormatError
from splatscan.evaluate.detection import (
    Box,
    average_precision,
    boxes_from_json,
    detection_scores,
    log_average_miss_rate,
    match_view,
)


def test_ap_known_value():
    # 2 GT; detections by score: TP, FP, TP -> recall .5 .5 1, precision 1 .5 .667
    assert average_precision(np.array([1, 0, 1]), 2) == pytest.approx(0.5 * 1 + 0.5 * 2 / 3)
    assert average_precision(np.array([1, 1]), 2) == 1.0
    assert average_precision(np.array([0, 0]), 2) == 0.0
    assert average_precision(np.array([], int), 3) == 0.0
    assert average_precision(np.array([1]), 4) == pytest.approx(0.25)
    with pytest.raises(ValueError):
        average_precision(np.array([1]), 0)


def test_lamr_curve_that_stops_early_uses_its_lowest_miss_rate():
    # 4 GT, 10 images: TP, TP, FP -> the curve ends at FPPI 0.1 with miss rate 0.5
    assert log_average_miss_rate(np.array([1, 1, 0]), 4, 10) == pytest.approx(0.5)


def test_lamr_first_detection_false_positive_with_few_images():
    # 8 images: the FP puts the curve at FPPI 0.125 before any TP; the 5 reference points
    # below 0.125 get miss rate 1 (the -inf sentinel), the 4 above get 0 -> 1e-10
    lamr = log_average_miss_rate(np.array([0, 1]), 1, 8)
    assert lamr == pytest.approx(np.exp(4 * np.log(1e-10) / 9))


def test_lamr_no_detections_is_one_and_perfect_is_tiny():
    assert log_average_miss_rate(np.array([], int), 3, 5) == 1.0
    assert log_average_miss_rate(np.array([1, 1, 1]), 3, 5) == pytest.approx(1e-10)
    # half the objects found, no FP anywhere
    assert log_average_miss_rate(np.array([1]), 2, 5) == pytest.approx(0.5)


def test_greedy_matching_one_gt_once():
    g = [Box("door", (0, 0, 10, 10))]
    s, tp = match_view([Box("door", (0, 0, 10, 10), 0.5), Box("door", (1, 0, 10, 10), 0.9)], g)
    assert list(s) == [0.9, 0.5] and list(tp) == [1, 0]
    # IoU exactly 0.5 counts (>= 0.5, as COCOeval and Dollár)
    _, tp = match_view([Box("door", (0, 0, 10, 5), 0.9)], g)
    assert list(tp) == [1]
    _, tp = match_view([Box("door", (0, 0, 10, 4.9), 0.9)], g)
    assert list(tp) == [0]


def _random_scene(seed, n_views=12):
    rng = np.random.default_rng(seed)
    views = [f"v{i}" for i in range(n_views)]
    gts, dets = {}, {}
    for v in views:
        g, d = [], []
        for _ in range(rng.integers(0, 4)):
            lab = ["door", "window", "chair"][rng.integers(0, 3)]
            x, y, w, h = rng.uniform(0, 200), rng.uniform(0, 200), rng.uniform(10, 60), rng.uniform(10, 60)
            g.append(Box(lab, (x, y, w, h)))
            if rng.random() < 0.8:  # a jittered detection, sometimes mislabelled
                j = rng.normal(0, 4, 4)
                dl = lab if rng.random() < 0.9 else "door"
                d.append(Box(dl, (x + j[0], y + j[1], max(1, w + j[2]), max(1, h + j[3])), float(rng.random())))
        for _ in range(rng.integers(0, 3)):  # false positives
            d.append(Box("window", (rng.uniform(0, 200), rng.uniform(0, 200), 20, 20), float(rng.random())))
        gts[v], dets[v] = g, d
    return views, dets, gts


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_ap50_agrees_with_pycocotools_within_interpolation_difference(seed):
    views, dets, gts = _random_scene(seed)
    out = detection_scores(views, dets, gts)
    coco = out["coco"]
    assert out["classes"]
    for c in out["classes"]:
        # VOC all-point vs COCO 101-point of the same envelope: |difference| <= 1/100
        assert abs(out["per_class"][c]["ap50"] - coco["per_class"][c]["ap50"]) <= 0.01 + 1e-9
        assert coco["per_class"][c]["ap"] <= coco["per_class"][c]["ap50"] + 1e-9
    assert abs(out["map50"] - coco["ap50"]) <= 0.01 + 1e-9
    assert coco["ap50_agrees"] and coco["ap50_max_abs_difference"] > 0  # the two interpolations differ here


def test_detection_scores_perfect_and_empty():
    views = ["a", "b"]
    gts = {"a": [Box("door", (0, 0, 10, 10))], "b": [Box("door", (5, 5, 10, 10)), Box("window", (30, 30, 5, 5))]}
    perfect = {v: [Box(b.label, b.bbox, 0.9) for b in bs] for v, bs in gts.items()}
    out = detection_scores(views, perfect, gts)
    assert out["map50"] == 1.0 and out["mlamr"] == pytest.approx(1e-10)
    assert out["coco"]["ap"] == pytest.approx(1.0)
    out = detection_scores(views, {}, gts)
    assert out["map50"] == 0.0 and out["mlamr"] == 1.0 and out["coco"]["ap"] == 0.0
    # a class with no GT in the test views is not scored
    out = detection_scores(views, {"a": [Box("chair", (0, 0, 3, 3), 0.5)]}, gts)
    assert out["ignored_classes"] == ["chair"] and out["classes"] == ["door", "window"]


def test_boxes_from_json_errors_name_field():
    with pytest.raises(FormatError, match=r"v1\[0\]\.bbox"):
        boxes_from_json({"v1": [{"label": "door", "bbox": [0, 0, -1, 3], "score": 0.5}]}, "d.json",
                        classes=["door"], need_score=True)
    with pytest.raises(FormatError, match=r"v1\[0\]\.score"):
        boxes_from_json({"v1": [{"label": "door", "bbox": [0, 0, 1, 3]}]}, "d.json", classes=["door"], need_score=True)
    with pytest.raises(FormatError, match=r"label"):
        boxes_from_json({"v1": [{"label": "sofa", "bbox": [0, 0, 1, 3], "score": 1}]}, "d.json",
                        classes=["door"], need_score=True)
    with pytest.raises(FormatError, match="top level"):
        boxes_from_json([], "d.json", classes=None, need_score=False)


def test_lamr_on_a_hand_computed_curve():
    # TP, FP, TP, FP over 2 images with 4 objects: FPPI 0, 0.5, 0.5, 1 at recall 1/4, 1/4, 2/4, 2/4.
    # Of the 9 reference FPPI points (1e-2 .. 1), the seven below 0.5 see recall 1/4 (miss rate
    # 0.75), 0.562 and 1 see 2/4 (0.5): LAMR = 0.75^(7/9) * 0.5^(2/9) = 0.68539.
    assert log_average_miss_rate(np.array([1, 0, 1, 0]), 4, 2) == pytest.approx(0.75 ** (7 / 9) * 0.5 ** (2 / 9),
                                                                              rel=1e-12)
    # all four found before any false positive: miss rate 0 everywhere, clamped to 1e-10
    assert log_average_miss_rate(np.array([1, 1, 1, 1, 0]), 4, 2) == pytest.approx(1e-10)
    # one object of two found at FPPI 1 only (after two false positives in 2 images)
    assert log_average_miss_rate(np.array([0, 0, 1]), 2, 2) == pytest.approx(0.5 ** (1 / 9), abs=1e-9)


def test_best_f1_threshold():
    from splatscan.evaluate.detection import best_f1_threshold

    g = {"a": [Box("door", (0, 0, 10, 10)), Box("door", (20, 0, 10, 10))]}
    d = {"a": [Box("door", (0, 0, 10, 10), 0.9), Box("door", (20, 0, 10, 10), 0.6), Box("door", (50, 0, 5, 5), 0.3)]}
    assert best_f1_threshold(["a"], d, g) == 0.6
    assert best_f1_threshold(["a"], {}, g) == float("inf")
