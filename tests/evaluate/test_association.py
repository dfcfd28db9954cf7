import numpy as np
import pytest

from splatscan.errors import InputError
from splatscan.evaluate.association import association_scores, unique_ids, view_overlap
from splatscan.evaluate.temporal import temporal_f1, windows

from .helpers import rect, view_masks


def overlaps_of(gt_views, pred_views):
    return [view_overlap(view_masks(f"v{k}", g, scores=False), view_masks(f"v{k}", p))
            for k, (g, p) in enumerate(zip(gt_views, pred_views, strict=False))]


A, B = rect(0, 0, 8, 8), rect(16, 0, 8, 8)


def test_perfect_prediction_scores_one_with_other_id_numbers():
    gt = [[(1, "door", A), (2, "window", B)]] * 3
    pred = [[(7, "door", A), (9, "window", B)]] * 3
    s = association_scores(overlaps_of(gt, pred))
    for v in ("pooled", "gaga"):
        assert (s[v].f1, s[v].precision, s[v].recall, s[v].miou) == (1.0, 1.0, 1.0, 1.0)
    assert sorted(s["pooled"].matches) == [(1, 7, 1.0), (2, 9, 1.0)]


def test_id_swap_between_views_is_penalised():
    gt = [[(1, "door", A), (2, "door", B)]] * 2
    pred = [[(1, "door", A), (2, "door", B)], [(2, "door", A), (1, "door", B)]]
    s = association_scores(overlaps_of(gt, pred))["pooled"]
    assert s.miou == pytest.approx(1 / 3)
    assert s.tp == 0 and s.f1 == 0.0


def test_over_merge_and_split_counted():
    # prediction merges both objects into one id: one match at IoU 0.5 (not > 0.5, strict)
    gt = [[(1, "door", A), (2, "door", B)]]
    s = association_scores(overlaps_of(gt, [[(5, "door", A), (5, "door", B)]]))["pooled"]
    assert s.n_pred == 1 and s.miou == pytest.approx(0.25) and s.tp == 0
    # an extra predicted id (e.g. a false-positive mask) lowers precision only
    s = association_scores(overlaps_of(gt, [[(1, "door", A), (2, "door", B), (3, "window", rect(0, 16, 4, 4))]]))
    assert (s["pooled"].precision, s["pooled"].recall) == (pytest.approx(2 / 3), 1.0)
    assert unique_ids(overlaps_of(gt, [[(1, "door", A), (2, "door", B), (3, "door", rect(0, 16, 4, 4))]])) == \
        {"ground_truth": 2, "predicted": 3}


def test_pooled_matches_dense_brute_force_with_overlapping_masks():
    rng = np.random.default_rng(0)
    gt_views, pred_views = [], []
    for _ in range(3):
        g = [(i, "door", rng.random((24, 32)) < 0.3) for i in (1, 2, 3)]
        p = [(i, "door", rng.random((24, 32)) < 0.3) for i in (1, 2, 3, 4)]
        gt_views.append(g)
        pred_views.append(p)
    s = association_scores(overlaps_of(gt_views, pred_views))["pooled"]
    iou = np.zeros((3, 4))
    for gi in range(3):
        for pi in range(4):
            inter = sum(np.sum(gv[gi][2] & pv[pi][2]) for gv, pv in zip(gt_views, pred_views, strict=False))
            union = sum(np.sum(gv[gi][2] | pv[pi][2]) for gv, pv in zip(gt_views, pred_views, strict=False))
            iou[gi, pi] = inter / union
    from scipy.optimize import linear_sum_assignment

    r, c = linear_sum_assignment(iou, maximize=True)
    assert s.miou == pytest.approx(iou[r, c].sum() / 3)
    got = {(g, p): v for g, p, v in s.matches}
    for gi, pi in zip(r, c, strict=False):
        assert got[(gi + 1, pi + 1)] == pytest.approx(iou[gi, pi])


def test_duplicate_ids_in_a_view_are_one_region():
    gt = [[(1, "door", A)]]
    pred = [[(4, "door", rect(0, 0, 8, 4)), (4, "door", rect(0, 4, 8, 4))]]
    s = association_scores(overlaps_of(gt, pred))["pooled"]
    assert s.f1 == 1.0 and s.miou == 1.0


def test_gaga_variant_differs_from_pooled():
    big, small = rect(0, 0, 10, 10), rect(20, 20, 2, 2)
    gt = [[(1, "door", big)], [(1, "door", small)]]
    pred = [[(1, "door", big)], [(2, "door", small)]]
    s = association_scores(overlaps_of(gt, pred))
    assert s["pooled"].miou == pytest.approx(100 / 104) and s["pooled"].tp == 1
    assert s["gaga"].miou == pytest.approx(0.5) and s["gaga"].tp == 0  # strict > 0.5


def test_empty_prediction_and_empty_gt():
    s = association_scores(overlaps_of([[(1, "door", A)]], [[]]))["pooled"]
    assert (s.f1, s.precision, s.recall, s.miou, s.n_pred) == (0.0, 0.0, 0.0, 0.0, 0)
    with pytest.raises(InputError, match="no ground-truth object"):
        association_scores(overlaps_of([[]], [[(1, "door", A)]]))


def test_windows_and_partial_rule():
    assert windows(25, 10) == [(0, 10, False), (10, 20, False)]
    assert windows(5, 10) == [(0, 5, True)]
    assert windows(0, 10) == []
    with pytest.raises(ValueError):
        windows(5, 0)


def test_temporal_f1_sees_late_over_merging():
    # views 0-1 correct; views 2-3 merge the two objects into id 1 -> full-set F1 below window-2 mean
    gt = [[(1, "door", A), (2, "door", B)]] * 4
    pred = [[(1, "door", A), (2, "door", B)]] * 2 + [[(1, "door", A), (1, "door", B)]] * 2
    ov = overlaps_of(gt, pred)
    t = temporal_f1(ov, sizes=(2, 4))
    assert [w["f1"] for w in t["2"]["windows"]] == [1.0, 0.0]
    assert t["2"]["mean_f1"] == 0.5
    full = association_scores(ov)["pooled"].f1
    assert t["4"]["windows"][0]["f1"] == full


def test_off_ground_truth_ids_diagnostic():
    # id 3 lies entirely on pixels no GT mask covers (a false-positive mask's object)
    gt = [[(1, "door", A), (2, "door", B)]]
    pred = [[(1, "door", A), (2, "door", B), (3, "window", rect(0, 16, 4, 4))]]
    s = association_scores(overlaps_of(gt, pred))
    assert s["pooled"].precision == pytest.approx(2 / 3)
    assert s["ignore_off_gt"].precision == 1.0 and s["ignore_off_gt"].n_pred == 2
    # a predicted id mostly on a GT object but unmatched still counts
    pred = [[(1, "door", A), (2, "door", rect(16, 0, 8, 3)), (3, "door", rect(16, 3, 8, 5))]]
    s = association_scores(overlaps_of(gt, pred))
    assert s["ignore_off_gt"].n_pred == 3
