"""The evaluation's "edits to a correct inventory": the count on hand-made overlaps, and a
simulated inspector making those edits on a tiny corridor leaves fewer to make."""

from __future__ import annotations

import numpy as np

from splatscan.evaluate.association import ViewOverlap
from splatscan.evaluate.edits import edits_to_correct, nested_objects, planned_corrections, simulate_inspector


def _view(name, gt, pred, pairs):
    """gt / pred: {id: (area, label)}; pairs: {(g, p): pixels}."""
    gids, pids = sorted(gt), sorted(pred)
    pg = [gids.index(g) for g, _ in pairs]
    pp = [pids.index(p) for _, p in pairs]
    return ViewOverlap(
        name,
        np.array(gids),
        np.array([gt[g][0] for g in gids]),
        np.array(pids),
        np.array([pred[p][0] for p in pids]),
        np.array(pg, np.int64),
        np.array(pp, np.int64),
        np.array(list(pairs.values()), np.int64),
        None,
        {g: gt[g][1] for g in gids},
        {p: pred[p][1] for p in pids},
    )


def test_each_kind_of_error_costs_its_edit():
    gt = {1: (100, "door"), 2: (100, "door"), 3: (100, "window"), 4: (100, "lamp"), 5: (100, "lamp")}
    pred = {
        10: (100, "door"),  # right
        11: (200, "door"),  # holds 2 and 3: a split (and 3's piece is a door: a relabel)
        12: (60, "lamp"),
        13: (50, "lamp"),  # two halves of 4: a merge
        14: (80, "window"),
    }  # a false positive; 5 is missed: an addition
    pairs = {(1, 10): 90, (2, 11): 95, (3, 11): 90, (4, 12): 55, (4, 13): 45}
    boxes = {"v": [{"object": g, "label": gt[g][1], "bbox": [0, 0, 10 * g, 10]} for g in gt]}
    counts, plan = edits_to_correct([_view("v", gt, pred, pairs)], {p: pred[p][1] for p in pred}, boxes, ["v"])
    assert {k: counts[k] for k in ("total", "relabel", "delete", "merge", "split", "add")} == {
        "total": 5,
        "relabel": 1,
        "delete": 1,
        "merge": 1,
        "split": 1,
        "add": 1,
    }
    assert counts["per_class"]["lamp"]["total"] == 2 and counts["per_class"]["window"]["total"] == 3
    assert [c.kind for c in plan] == ["delete", "split", "merge", "relabel", "add"]
    split = plan[1]
    assert split.asset_ids == (11,) and split.gt == 3 and split.view == "v" and split.box == (0.0, 0.0, 30.0, 10.0)
    assert plan[2].asset_ids == (12, 13) and plan[3].pieces_from == (11,) and plan[4].box == (0.0, 0.0, 50.0, 10.0)


def test_a_perfect_prediction_needs_no_edit():
    gt = {1: (100, "door"), 2: (50, "lamp")}
    pred = {7: (100, "door"), 9: (50, "lamp")}
    counts, plan = edits_to_correct(
        [_view("v", gt, pred, {(1, 7): 100, (2, 9): 50})], {7: "door", 9: "lamp"}, {}, ["v"]
    )
    assert counts["total"] == 0 and plan == []


def test_a_perfect_prediction_of_nested_objects_needs_no_edit():
    """A window in a door: the door's true mask holds the window's pixels too, and so does a right
    door asset's; it holds the door, not the window, and the window's asset holds the window."""
    gt = {1: (1000, "door"), 2: (100, "window")}
    nested = nested_objects(
        [_view("v", gt, {1: (1000, "door"), 2: (100, "window")}, {(1, 1): 1000, (2, 1): 100, (1, 2): 100, (2, 2): 100})]
    )
    assert nested == {2: {1}}
    pred = {7: (1000, "door"), 9: (100, "window")}
    overlaps = [_view("v", gt, pred, {(1, 7): 1000, (2, 7): 100, (1, 9): 100, (2, 9): 100})]
    counts, plan = edits_to_correct(overlaps, {7: "door", 9: "window"}, {}, ["v"], nested)
    assert counts["total"] == 0 and plan == []
    counts, plan = edits_to_correct(overlaps, {7: "door", 9: "window"}, {}, ["v"])  # read without nesting
    assert counts["split"] == 2
    alone = [_view("v", gt, {7: (1000, "door")}, {(1, 7): 1000, (2, 7): 100})]  # the window missed
    counts, plan = edits_to_correct(alone, {7: "door"}, {}, ["v"], nested)
    assert counts["total"] == 1 and [c.kind for c in plan] == ["add"]


def test_the_simulated_inspector_leaves_fewer_edits(tiny, tmp_path):
    from splatscan.corrections import materialise

    scan, out = tiny
    before, plan = planned_corrections(scan, out)
    edits, skipped = simulate_inspector(scan, out, plan)
    assert len(edits) + len(skipped) == len(plan) and edits
    materialise(scan, out, edits, tmp_path / "corrected")
    after, _ = planned_corrections(scan, tmp_path / "corrected")
    assert after["total"] < before["total"]
    assert after["relabel"] == 0 and after["delete"] == 0 and after["add"] <= before["add"]


def test_metrics_json_carries_the_count(tiny, tmp_path):
    import shutil

    import pytest

    from splatscan.evaluate.run import run_evaluation

    scan, out = tiny
    result = tmp_path / "result"
    shutil.copytree(out, result)
    metrics = run_evaluation(scan, result, plot=False)
    fix = metrics["edits_to_correct"]
    assert fix["total"] == sum(fix[k] for k in ("relabel", "delete", "merge", "split", "add"))
    assert sum(row["total"] for row in fix["per_class"].values()) == fix["total"]
    assert fix["total"] == planned_corrections(scan, result)[0]["total"]
    pytest.importorskip("jsonschema")
    from splatscan import schemas

    assert not schemas.errors(metrics, "metrics")


def test_a_refused_split_leaves_out_the_merge_and_relabel_that_name_its_asset(tiny):
    from splatscan.evaluate.edits import Correction
    from splatscan.inventory import read_inventory

    scan, out = tiny
    (a, _), (b, label_b) = [(x.object_id, x.label) for x in read_inventory(out)][:2]
    other = "lamp" if label_b != "lamp" else "door"
    plan = [
        Correction("split", (a,), 99, "door", "no-such-view", (0.0, 0.0, 5.0, 5.0)),
        Correction("merge", (a, b), 98),
        Correction("relabel", (a,), 98, "window"),
        Correction("relabel", (b,), 97, other),
    ]
    edits, skipped = simulate_inspector(scan, out, plan, masks=False)
    assert [s["kind"] for s in skipped] == ["split", "merge", "relabel"]
    assert all(f"asset {a}'s planned split was refused" in s["reason"] for s in skipped[1:])
    assert [e.kind for e in edits] == ["relabel"] and edits[0].asset_ids == (b,)


def test_an_asset_inside_two_overlapping_objects_holds_the_smaller():
    """The headphones' asset lies inside the headphones' mask and the desk's mask over them: it is
    the headphones' asset, not a desk to split off it."""
    gt = {1: (1000, "desk"), 2: (100, "headphones")}
    pred = {10: (950, "desk"), 11: (60, "headphones")}
    pairs = {(1, 10): 900, (1, 11): 60, (2, 11): 45, (2, 10): 40}
    counts, plan = edits_to_correct([_view("v", gt, pred, pairs)], {p: pred[p][1] for p in pred}, {}, ["v"])
    assert counts["total"] == 0, plan


def test_the_truth_is_the_objects_own_label_not_the_detectors():
    """gt/association keeps the detector's label (a door called a whiteboard in the first view);
    the true label is gt/boxes.json's."""
    views = [
        _view("a", {1: (100, "whiteboard")}, {10: (100, "door")}, {(1, 10): 95}),
        _view("b", {1: (100, "door")}, {10: (100, "door")}, {(1, 10): 95}),
    ]
    boxes = {v: [{"object": 1, "label": "door", "bbox": [0, 0, 10, 10]}] for v in ("a", "b")}
    counts, plan = edits_to_correct(views, {10: "door"}, boxes, ["a", "b"])
    assert counts["total"] == 0, plan
    counts, plan = edits_to_correct(views, {10: "whiteboard"}, boxes, ["a", "b"])
    assert [(c.kind, c.label) for c in plan] == [("relabel", "door")]


def test_a_split_is_drawn_in_the_best_view_where_the_asset_is_still_seen():
    """The plan ranks the views a split can be drawn in; where an earlier split of the same asset
    took the best one's sighting, the inspector draws it in the next."""
    from splatscan.evaluate.edits import drawn_in

    gt = {1: (100, "desk"), 2: (100, "desk")}
    views = [_view(v, gt, {10: (200, "desk")}, {(1, 10): 95, (2, 10): 90}) for v in ("a", "b", "c")]
    boxes = {
        v: [{"object": g, "label": "desk", "bbox": [0, 0, 10 * g + k, 10]} for g in gt] for k, v in enumerate("abc")
    }
    scores = {(2, "a"): 5.0, (2, "b"): 50.0, (2, "c"): 20.0}
    _, plan = edits_to_correct(views, {10: "desk"}, boxes, ["a", "b", "c"], None, scores)
    split = next(c for c in plan if c.kind == "split")
    assert split.view == "b" and [v for v, _ in split.alternatives] == ["c", "a"]
    assert drawn_in(split, {"a", "c"}).view == "c" and drawn_in(split, {"a", "c"}).box == (0.0, 0.0, 22.0, 10.0)
    assert drawn_in(split, {"x"}) is split
