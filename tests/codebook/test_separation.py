"""Separate detections of one view stay separate objects (``separate_in_view``)."""

import numpy as np
import pytest

from splatscan.codebook.build import CodebookParams
from splatscan.codebook.objects import CodebookObject, MaskEntry
from splatscan.codebook.semantic_merge import semantic_merge
from splatscan.codebook.separation import conflicting_objects, same_label_only, separate_masks
from splatscan.codebook.spatial_merge import spatial_merge
from splatscan.errors import InputError
from splatscan.scene.masks import encode_rle


def rect(x0, w, *, h=20, size=40):
    m = np.zeros((size, size), bool)
    m[5:5 + h, x0:x0 + w] = True
    return encode_rle(m)


def entry(view, mid, label, g, rle):
    return MaskEntry(view, mid, label, 0.9, 2.0, np.asarray(sorted(set(g)), np.int32), rle)


LEFT, RIGHT, LEFT_AGAIN = rect(0, 10), rect(12, 10), rect(1, 10)


def test_separate_masks_are_the_low_iou_same_label_pairs_of_a_view():
    masks = [entry("a", 1, "door", [1], LEFT), entry("a", 2, "door", [2], RIGHT),
             entry("a", 3, "door", [3], LEFT_AGAIN),  # a duplicate of mask 1 (IoU 0.82)
             entry("a", 4, "window", [4], rect(30, 5)),  # another label: never separate
             entry("b", 1, "door", [5], RIGHT)]  # another view: never separate from view a's
    sep = separate_masks(masks, max_iou=0.5)
    assert [s.tolist() for s in sep] == [[1], [0, 2], [1], [], []]
    assert conflicting_objects([[0, 4], [1], [2], [3]], sep) == {(0, 1), (1, 2)}


def test_any_label_separations_cut_to_one_label_are_the_same_label_ones():
    masks = [entry("a", 1, "door", [1], LEFT), entry("a", 2, "door", [2], RIGHT),
             entry("a", 3, "door", [3], LEFT_AGAIN), entry("a", 4, "window", [4], rect(30, 5)),
             entry("b", 1, "door", [5], RIGHT)]
    any_label = separate_masks(masks, max_iou=0.5, same_label=False)
    assert [s.tolist() for s in any_label] == [[1, 3], [0, 2, 3], [1, 3], [0, 1, 2], []]
    assert [s.tolist() for s in same_label_only(any_label, masks)] == \
        [s.tolist() for s in separate_masks(masks, max_iou=0.5)] == [[1], [0, 2], [1], [], []]


def test_neighbouring_doors_seen_together_are_not_merged_in_2b():
    # door B's masks bleed into door A: 40 % of B's first mask is A's Gaussians
    a, b = list(range(0, 100)), list(range(100, 160)) + list(range(0, 40))
    masks = [entry("v1", 1, "door", a, LEFT),
             entry("v2", 1, "door", b, RIGHT), entry("v2", 2, "door", a, LEFT),  # both doors, B's mask first
             entry("v3", 1, "door", range(100, 160), RIGHT)]
    paper = semantic_merge(masks, 200, tau_overlap=0.2)
    assert [o.masks for o in paper] == [[0, 1, 2, 3]]  # B joins A, and so do B's later masks
    sep = semantic_merge(masks, 200, tau_overlap=0.2, separate=separate_masks(masks))
    assert [o.masks for o in sep] == [[0, 2], [1, 3]]  # A's mask claims A first; B is another door


def test_2d_keeps_co_detected_doors_apart_but_merges_label_duplicates():
    door_a = CodebookObject("door", [0], np.arange(0, 100))
    door_b = CodebookObject("door", [1], np.arange(60, 160))  # 40 % shared both ways
    cupboard = CodebookObject("cupboard", [2], np.arange(5, 100))  # door A under another label
    masks = [entry("v", 1, "door", [], LEFT), entry("v", 2, "door", [], RIGHT),
             entry("w", 1, "cupboard", [], LEFT_AGAIN)]
    objs = [door_a, door_b, cupboard]
    assert [o.masks for o in spatial_merge(objs, 200, tau_spatial=0.3)] == [[0, 1, 2]]
    out = spatial_merge(objs, 200, tau_spatial=0.3, separate=separate_masks(masks))
    assert [o.masks for o in out] == [[0, 2], [1]]


def test_2d_does_not_chain_two_separate_objects_through_a_third():
    a, b = CodebookObject("door", [0], np.arange(0, 100)), CodebookObject("door", [1], np.arange(60, 160))
    bridge = CodebookObject("door", [2], np.arange(30, 130))  # overlaps both
    masks = [entry("v", 1, "door", [], LEFT), entry("v", 2, "door", [], RIGHT), entry("w", 1, "door", [], LEFT)]
    out = spatial_merge([a, b, bridge], 200, tau_spatial=0.3, separate=separate_masks(masks))
    assert len(out) == 2 and sorted(len(o.masks) for o in out) == [1, 2]


def test_the_parameter_parses_on_off_and_refuses_other_words():
    assert CodebookParams(separate_in_view="on").separate_in_view is True
    assert CodebookParams(separate_in_view="off").separate_in_view is False
    with pytest.raises(InputError, match="separate_in_view='maybe': expected on or off"):
        CodebookParams(separate_in_view="maybe")
    with pytest.raises(InputError, match="separate_max_iou"):
        CodebookParams(separate_max_iou=1.5)
