from splatscan.evaluate.association import association_scores, error_breakdown, view_overlap

from .helpers import rect, view_masks

A, B = rect(0, 0, 8, 8), rect(16, 0, 8, 8)
C, C_LEFT, C_RIGHT = rect(0, 12, 8, 8), rect(0, 12, 4, 8), rect(4, 12, 4, 8)
D, E = rect(16, 12, 8, 8), rect(26, 14, 6, 6)
NOWHERE = rect(10, 18, 4, 4)


def breakdown(gt, pred):
    overlaps = [view_overlap(view_masks(f"v{k}", g, scores=False), view_masks(f"v{k}", p))
                for k, (g, p) in enumerate(zip(gt, pred, strict=False))]
    return error_breakdown(overlaps, association_scores(overlaps)["pooled"])


def test_each_kind_of_error_is_named():
    gt = [[(1, "door", A), (2, "door", B), (3, "window", C), (4, "window", D), (5, "door", E)]] * 2
    pred = [[(10, "door", A), (10, "door", B),  # two doors under one id
             (11, "window", C_LEFT), (12, "window", C_RIGHT),  # one window in two ids
             (13, "window", D),  # right
             (14, "door", NOWHERE)]] * 2  # door E: no id; 14: a false-positive object
    e = breakdown(gt, pred)
    assert e["gt"] == {"matched": 1, "merged": 2, "split": 1, "missed": 1, "other": 0}
    assert e["predicted"] == {"matched": 1, "merge": 1, "fragment": 2, "wrong_label": 0, "off_gt": 1,
                              "mixed": 0}
    assert (e["merging_ids"], e["gt_in_merging_ids"]) == (1, 2)
    assert e["largest_merge"] == {"pred_id": 10, "label": "door", "n_gt": 2, "gt_labels": ["door"]}
    kinds = {r["id"]: r["kind"] for r in e["unmatched_gt"]}
    assert kinds == {1: "merged", 2: "merged", 3: "split", 5: "missed"}
    rows = {r["id"]: r for r in e["unmatched_predicted"]}
    assert rows[10]["kind"] == "merge" and rows[10]["holds_gt"] == [1, 2]
    assert rows[14]["kind"] == "off_gt" and rows[14]["best_gt"] is None
    assert rows[11]["best_gt"] == 3 and rows[11]["share_in_best_gt"] == 1.0


def test_a_merge_that_still_matches_is_counted_as_merging():
    # id 10 holds door A and a small sign: IoU with A stays > 0.5, so A matches, the sign is merged
    sign = rect(8, 0, 2, 2)
    gt = [[(1, "door", A), (2, "exit sign", sign)]]
    e = breakdown(gt, [[(10, "door", A), (10, "door", sign)]])
    assert e["gt"]["matched"] == 1 and e["gt"]["merged"] == 1
    assert e["predicted"] == {"matched": 1, "merge": 0, "fragment": 0, "wrong_label": 0, "off_gt": 0,
                              "mixed": 0}
    assert (e["merging_ids"], e["gt_in_merging_ids"]) == (1, 2)
    assert [r["id"] for r in e["unmatched_predicted"]] == [10]  # listed for holding two objects


def test_perfect_prediction_has_no_errors_and_empty_prediction_misses_all():
    gt = [[(1, "door", A), (2, "door", B)]]
    e = breakdown(gt, [[(5, "door", A), (6, "door", B)]])
    assert e["gt"]["matched"] == 2 and not e["unmatched_gt"] and not e["unmatched_predicted"]
    assert e["merging_ids"] == 0 and e["largest_merge"] is None
    e = breakdown(gt, [[]])
    assert e["gt"]["missed"] == 2 and sum(e["predicted"].values()) == 0


def test_a_nested_object_with_its_own_id_is_no_merge():
    # the door's masks cover its window; the window has its own, matched id
    door, window = rect(0, 0, 10, 16), rect(2, 2, 6, 5)
    gt = [[(1, "door", door), (2, "window", window)]] * 2
    e = breakdown(gt, [[(7, "door", door), (8, "window", window)]] * 2)
    assert e["gt"]["matched"] == 2 and e["merging_ids"] == 0 and not e["unmatched_predicted"]
    e = breakdown(gt, [[(7, "door", door), (7, "window", window)]] * 2)  # the window took the door's id
    assert e["gt"] == {"matched": 1, "merged": 1, "split": 0, "missed": 0, "other": 0}
    assert (e["merging_ids"], e["gt_in_merging_ids"]) == (1, 2)


def test_a_false_positive_on_an_object_is_a_wrong_label_not_a_fragment():
    gt = [[(1, "door", A)]] * 2
    e = breakdown(gt, [[(5, "door", A), (6, "window", rect(1, 1, 3, 3))]] * 2)
    assert e["predicted"]["wrong_label"] == 1 and e["predicted"]["fragment"] == 0
    e = breakdown(gt, [[(5, "door", A), (6, "door", rect(1, 1, 3, 3))]] * 2)
    assert e["predicted"]["fragment"] == 1
