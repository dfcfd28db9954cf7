"""Unit tests of the codebook steps on hand-made arrays."""

import os

import numpy as np
import pytest

from splatscan.codebook.bank import SetBank
from splatscan.codebook.gaga import gaga_associate
from splatscan.codebook.inliers import depth_adaptive_inliers, front_percentage_inliers
from splatscan.codebook.object_filter import (
    drop_single_mask_objects,
    filter_objects,
    object_confidence,
    object_filter_rule,
)
from splatscan.codebook.objects import CodebookObject, MaskEntry
from splatscan.codebook.outliers import OutlierParams, elbow_epsilon, inlier_mask
from splatscan.codebook.projection import project_centres
from splatscan.codebook.semantic_merge import semantic_merge
from splatscan.codebook.spatial_merge import absorb_subsumed, spatial_merge
from splatscan.codebook.voting import vote_label
from splatscan.codebook.weights import filter_low_weight, gaussian_weights
from splatscan.scene import Camera


def cam(w=8, h=8, f=8.0):
    return Camera("v", w, h, f, f, w / 2, h / 2, np.eye(3), np.zeros(3))


def points_at_pixels(camera, px, py, z):
    """World points (camera at origin looking +z) whose centres fall in pixels (px, py) at depth z."""
    px, py, z = (np.asarray(a, np.float64) for a in (px, py, z))
    x = (px + 0.5 - camera.cx) / camera.fx * z
    y = (py + 0.5 - camera.cy) / camera.fy * z
    return np.stack([x, y, z], 1).astype(np.float32)


def entry(view, mid, label, g, score=0.9, depth=2.0):
    return MaskEntry(view, mid, label, score, depth, np.asarray(sorted(set(g)), np.int32))


# ---- 2A -----------------------------------------------------------------------------------

def test_projection_groups_centres_by_pixel():
    c = cam()
    pts = points_at_pixels(c, [0, 7, 3, 3], [0, 7, 2, 2], [1, 2, 3, 4])
    pts = np.vstack([pts, [[0, 0, -1]], [[100, 0, 1]]]).astype(np.float32)  # behind, outside
    p = project_centres(pts, c)
    assert sorted(p.gid.tolist()) == [0, 1, 2, 3]
    pix = 2 * 8 + 3
    assert sorted(p.order[p.start[pix]:p.start[pix + 1]].tolist()) == [2, 3]


def test_depth_adaptive_tolerance_follows_local_depth_variation():
    c = cam()
    depth = np.full((8, 8), 2.0, np.float32)
    depth[:, 4:] = 2.3  # a step of 0.3 m inside the mask: delta = 0.3 near it
    depth[:, 7] = 5.0  # a jump of 2.7 m > T: ignored
    mask = np.ones((8, 8), bool)
    mask[0, :] = False
    # pixel (1, 4) (x=1): neighbours x<=4 -> delta 0.3; pixel (x=0): neighbours x<=3 -> delta 0
    pts = points_at_pixels(c, [1, 1, 0, 0, 6, 6, 3],
                           [4, 4, 4, 4, 4, 4, 0], [2.25, 2.4, 2.0, 2.05, 2.3 + 0.29, 2.3 + 0.31, 2.0])
    p = project_centres(pts, c)
    ids, mean = depth_adaptive_inliers(p, mask, depth, window=7, cap=0.5)
    # 0: |2.25-2| = .25 <= .3 ; 1: .4 > .3 ; 2: exact ; 3: .05 > 0 ; 4: |2.59-2.3| = .29 <= .3 ;
    # 5: .31 > .3 (the 2.7 m jump to x=7 is ignored); 6: pixel outside the mask
    assert ids.tolist() == [0, 2, 4]
    assert mean == pytest.approx(depth[mask].mean(), rel=1e-5)
    ids_floor, _ = depth_adaptive_inliers(p, mask, depth, floor=0.1)
    assert ids_floor.tolist() == [0, 2, 3, 4]
    ids_cap, _ = depth_adaptive_inliers(p, mask, depth, cap=3.0)  # the jump now counts
    assert 5 in ids_cap.tolist()


def test_depth_adaptive_neighbours_must_lie_in_the_mask():
    c = cam()
    depth = np.full((8, 8), 2.0, np.float32)
    depth[:, 5:] = 2.4
    mask = np.zeros((8, 8), bool)
    mask[:, :5] = True  # the 2.4 region is outside: delta 0 everywhere in the mask
    p = project_centres(points_at_pixels(c, [4], [4], [2.2]), c)
    assert depth_adaptive_inliers(p, mask, depth)[0].size == 0
    mask[:, :] = True
    assert depth_adaptive_inliers(p, mask, depth)[0].tolist() == [0]


def test_empty_mask_and_invalid_depth_give_no_inliers():
    c = cam()
    p = project_centres(points_at_pixels(c, [2], [2], [2.0]), c)
    depth = np.zeros((8, 8), np.float32)
    ids, mean = depth_adaptive_inliers(p, np.ones((8, 8), bool), depth)
    assert ids.size == 0 and np.isnan(mean)
    ids, _ = depth_adaptive_inliers(p, np.zeros((8, 8), bool), np.ones((8, 8), np.float32))
    assert ids.size == 0


def test_front_percentage_keeps_nearest_fifth_per_patch():
    c = cam(64, 64, 64.0)
    # 10 centres in patch (0,0) and 3 in patch (1,0) (patch size 2 px for a 32-grid on 64 px)
    z = np.arange(1, 11, dtype=np.float64)
    pts = np.vstack([points_at_pixels(c, [0] * 10, [0] * 10, z), points_at_pixels(c, [2, 3, 3], [0, 1, 1], [5, 4, 6])])
    p = project_centres(pts, c)
    mask = np.zeros((64, 64), bool)
    mask[:2, :4] = True
    ids = front_percentage_inliers(p, mask, n_patch=32, fraction=0.2)
    assert ids.tolist() == [0, 1, 11]  # 2 of 10 nearest; max(floor(0.6), 1) = 1 of 3


def test_inlier_arrays_do_not_pin_the_views_buffers():
    """Each mask's inlier array must own a buffer of its own size: a slice of the view-sized
    scratch buffer kept 12 GB alive over a full-size scan's 8,769 masks. Here 60 small masks
    of a view with 1M projected centres would pin 60 x 4 MB per method."""
    def mapped_mb():  # virtual size: a pinned buffer counts whether or not its pages were touched
        with open("/proc/self/statm") as f:
            return int(f.read().split()[0]) * os.sysconf("SC_PAGE_SIZE") / 2**20

    c = cam(64, 64, 64.0)
    rng = np.random.default_rng(0)
    n = 1_000_000
    p = project_centres(points_at_pixels(c, rng.integers(0, 64, n), rng.integers(0, 64, n), np.full(n, 1.5)), c)
    mask = np.zeros((64, 64), bool)
    mask[:2, :2] = True
    depth = np.full((64, 64), 1.5, np.float32)
    depth_adaptive_inliers(p, mask, depth)  # compiled before measuring
    front_percentage_inliers(p, mask, n_patch=32, fraction=0.2)
    before = mapped_mb()
    kept = [depth_adaptive_inliers(p, mask, depth)[0] for _ in range(60)]
    kept += [front_percentage_inliers(p, mask, n_patch=32, fraction=0.2) for _ in range(60)]
    assert all(k.size > 0 for k in kept)
    assert mapped_mb() - before < 60


# ---- bank, 2B, GAGA -----------------------------------------------------------------------

def test_set_bank_overlaps_and_growth():
    b = SetBank(20, width=1)
    a = b.new(np.arange(0, 10))
    b.new(np.arange(5, 15))
    b.add(a, np.arange(8, 12))
    assert b.overlaps(np.arange(0, 20)).tolist() == [12, 10]
    assert b.sizes == [12, 10]
    sets = b.sets()
    assert sets[0].tolist() == list(range(12)) and sets[1].tolist() == list(range(5, 15))


def test_a_counted_bank_counts_the_masks_behind_each_member_through_growth():
    b = SetBank(20, width=1, counted=True)
    a = b.new(np.arange(0, 10))
    b.new(np.arange(5, 15))  # rows 5-9 need a second slot: the bank grows, the counts follow
    b.add(a, np.arange(8, 12))  # rows 8, 9 now held twice by a
    q = np.arange(0, 20)
    assert b.overlaps(q).tolist() == [12, 10]
    assert b.overlaps(q, np.array([2, 1])).tolist() == [2, 10]
    assert b.overlaps(q, np.array([1, 2])).tolist() == [12, 0]
    plain = SetBank(5)
    plain.new(np.arange(3))
    with pytest.raises(ValueError, match="counted"):
        plain.overlaps(np.arange(3), np.array([1]))


def test_support_share_keeps_a_lamp_out_of_its_neighbour_joined_through_the_ceiling_between():
    """Lamp A's views select the lamp and, in one view, a patch of ceiling; lamp B's views select
    lamp B and that ceiling patch. Under the paper's I the patch carries B's first view into A;
    counting only A's Gaussians that a fifth of its masks selected, B starts its own object."""
    lamp_a, ceiling, lamp_b = list(range(0, 40)), list(range(40, 100)), list(range(100, 130))
    masks = [entry(v, 1, "lamp", lamp_a) for v in "abcdefg"]
    masks.append(entry("h", 1, "lamp", lamp_a + ceiling))  # one view of A spilling onto the ceiling
    masks += [entry(v, 1, "lamp", ceiling[:40] + lamp_b) for v in "ij"]  # B's views spill onto it too
    paper = semantic_merge(masks, 200, tau_overlap=0.2)
    assert [o.masks for o in paper] == [list(range(10))]
    ours = semantic_merge(masks, 200, tau_overlap=0.2, support_share=0.2)
    assert [o.masks for o in ours] == [list(range(8)), [8, 9]]
    from splatscan.codebook.build import CodebookParams

    assert CodebookParams.from_preset("paper").support_share == 0.0


def test_a_thing_boxed_twice_in_a_view_is_folded_back_into_one_object_and_two_labels_stay():
    door = CodebookObject("door", list(range(0, 30)), np.arange(0, 100))
    lower_half = CodebookObject("door", list(range(30, 50)), np.arange(50, 100))  # 20 masks: > 0.25 x 30
    window = CodebookObject("window", list(range(50, 70)), np.arange(10, 30))  # in the door: another label
    apart = [np.zeros(0, np.int64) for _ in range(70)]
    apart[0], apart[30], apart[50] = np.array([30, 50]), np.array([0]), np.array([0])  # boxed in one view
    objs = [door, lower_half, window]
    assert len(absorb_subsumed(objs, 200, apart, share=0.5, support=0.25)) == 3
    out = absorb_subsumed(objs, 200, apart, share=0.5, support=0.25, same_label_share=0.6)
    assert [(o.label, o.masks) for o in out] == [("door", list(range(0, 50))), ("window", list(range(50, 70)))]
    from splatscan.codebook.build import CodebookParams

    assert (CodebookParams().absorb_same_label, CodebookParams.from_preset("paper").absorb_same_label) == (0.6, 0.0)
    beside = CodebookObject("door", list(range(30, 50)), np.arange(80, 180))  # the next door: 20 % inside
    assert len(absorb_subsumed([door, beside], 200, apart, share=0.5, support=0.25, same_label_share=0.6)) == 2


def test_the_same_label_fold_reads_the_label_the_vote_gives_not_a_merged_objects_first_member():
    """One view called the exit sign a fire alarm: 2D joins that view's object to the sign's, and
    the joined object reads "fire alarm" until 2F votes. A second exit-sign object (eight far
    views, too small to join in 2B) lies wholly inside it and must fold into it."""
    from splatscan.codebook.build import CodebookParams, associate

    sign, wall = list(range(0, 40)), list(range(200, 260))
    masks = [entry("a", 1, "fire alarm", sign)]
    masks += [entry(f"n{k}", 1, "exit sign", sign) for k in range(20)]
    masks += [entry(f"f{k}", 1, "exit sign", sign[:10]) for k in range(8)]  # far views: under 0.3 x 40
    masks += [entry(f"w{k}", 1, "door", wall) for k in range(5)]
    objs = associate(masks, 300, CodebookParams(fold_cell=0.0), {})  # on the Gaussians: no means needed
    assert sorted((o.label, len(o.masks)) for o in objs) == [("door", 5), ("exit sign", 29)]
    unvoted = associate(masks, 300, CodebookParams(absorb_same_label=0.0, fold_cell=0.0), {})
    assert sorted((o.label, len(o.masks)) for o in unvoted) == [("door", 5), ("exit sign", 8), ("exit sign", 21)]


def test_fold_cells_join_two_views_sets_of_one_doubled_surface_and_keep_the_next_door_apart():
    """A door's front copy (z = 0) and back copy (z = 3 cm), as a trained splat doubles a
    surface: some views select one, some the other, so the two objects share no Gaussian. On
    20 cm cells they are one; the next door, 1.2 m along, shares no cell."""
    from splatscan.codebook.spatial_merge import gaussian_cells

    xs, ys = np.meshgrid(np.linspace(0.0, 0.9, 10), np.linspace(0.0, 2.0, 21))
    face = np.stack([xs.ravel(), ys.ravel(), np.zeros(xs.size)], 1)
    means = np.concatenate([face, face + [0.0, 0.0, 0.03], face + [1.2, 0.0, 0.0]]).astype(np.float32)
    n = face.shape[0]
    front = CodebookObject("door", list(range(0, 30)), np.arange(0, n))
    back = CodebookObject("door", list(range(30, 45)), np.arange(n, 2 * n))
    next_door = CodebookObject("door", list(range(45, 60)), np.arange(2 * n, 3 * n))
    apart = [np.zeros(0, np.int64) for _ in range(60)]
    objs = [front, back, next_door]
    kw = dict(share=0.5, support=0.25, same_label_share=0.6)
    assert len(absorb_subsumed(objs, 3 * n, apart, **kw)) == 3
    out = absorb_subsumed(objs, 3 * n, apart, cells=gaussian_cells(means, 0.2), **kw)
    assert [o.masks for o in out] == [list(range(0, 45)), list(range(45, 60))]
    assert out[0].gaussians.tolist() == list(range(2 * n))  # the Gaussians, not the cells, are joined


def test_semantic_merge_keeps_a_window_out_of_its_door():
    door = list(range(0, 100))
    window = list(range(10, 30))  # a subset of the door's Gaussians
    masks = [entry("a", 1, "door", door), entry("a", 2, "window", window),
             entry("b", 1, "door", range(5, 100)), entry("b", 2, "window", range(12, 30)),
             entry("b", 3, "door", [])]
    objs = semantic_merge(masks, 200, tau_overlap=0.2)
    assert [(o.label, o.masks) for o in objs] == [("door", [0, 2]), ("window", [1, 3])]
    merged = semantic_merge(masks, 200, tau_overlap=0.2, semantic=False)
    assert [o.masks for o in merged] == [[0, 1, 2, 3]]


def test_nested_ratio_keeps_a_whole_view_of_a_part_out_of_a_container_of_its_label():
    """Views of a door the detector called "window" make a door-sized "window" object; a true
    window mask (a fifth of the door) joins it under the paper's rule, not with nested_ratio."""
    door_as_window = [entry(v, 1, "window", range(0, 100)) for v in "abc"]
    pane = entry("d", 1, "window", range(10, 30))
    partial = entry("e", 1, "window", range(0, 60))  # a partial view of the door: 60 % of it
    masks = [*door_as_window, pane, partial]
    paper = semantic_merge(masks, 200, tau_overlap=0.2)
    assert [o.masks for o in paper] == [[0, 1, 2, 3, 4]]
    ours = semantic_merge(masks, 200, tau_overlap=0.2, nested_ratio=0.3)
    assert [o.masks for o in ours] == [[0, 1, 2, 4], [3]]
    from splatscan.codebook.build import CodebookParams

    assert CodebookParams.from_preset("paper").nested_ratio == 0.0
    assert CodebookParams().nested_ratio == 0.3  # the default since 2026-12-21


def test_semantic_merge_threshold_is_gagas_score():
    obj = list(range(100))
    # I/|G| = 0.25 -> score = 0.2 (not above); 0.3 -> 0.23 (above)
    at = [entry("a", 1, "door", obj), entry("b", 1, "door", list(range(75, 100)) + list(range(200, 275)))]
    assert len(semantic_merge(at, 400, tau_overlap=0.2)) == 2
    above = [entry("a", 1, "door", obj), entry("b", 1, "door", list(range(70, 100)) + list(range(200, 270)))]
    objs = semantic_merge(above, 400, tau_overlap=0.2)
    assert len(objs) == 1 and objs[0].gaussians.size == 170


def test_gaga_bank_update_rules():
    masks = [entry("a", 1, "x", range(0, 10)), entry("a", 2, "x", range(5, 15)),  # seed view: 2 groups
             entry("b", 1, "x", range(12, 30)),  # joins group 1 (I=3 -> 3/21 >= .1), adds only 15..29
             entry("b", 2, "x", range(100, 110)),  # new group with all of G
             entry("c", 1, "x", list(range(0, 2)) + list(range(200, 218)))]  # I/|G| = .1 -> .09 < .1: new
    objs = gaga_associate(masks, 300, tau=0.1)
    assert [o.masks for o in objs] == [[0], [1, 2], [3], [4]]
    assert objs[1].gaussians.tolist() == list(range(5, 30))
    assert objs[0].gaussians.tolist() == list(range(0, 10))
    assert objs[3].gaussians.tolist() == [0, 1] + list(range(200, 218))  # new group: all of G


# ---- 2C/2E, 2D, 2F, 3A, 3B ------------------------------------------------------------------

def test_low_weight_filtering_relative_to_object_max():
    masks = [entry("a", 1, "door", range(0, 10), score=0.9, depth=1.0),  # w = 0.9
             entry("b", 1, "door", range(0, 5), score=0.9, depth=3.0),  # w = 0.3
             entry("c", 1, "door", range(8, 20), score=0.5, depth=5.0)]  # w = 0.1
    obj = CodebookObject("door", [0, 1, 2], np.arange(20))
    w = gaussian_weights(obj, masks)
    assert w[0] == pytest.approx(1.2) and w[9] == pytest.approx(1.0) and w[15] == pytest.approx(0.1)
    kept = filter_low_weight([obj], masks, tau=0.4)[0].gaussians
    assert kept.tolist() == list(range(0, 10))  # 1.2 * .4 = .48 > .1
    assert filter_low_weight([obj], masks, tau=0.05)[0].gaussians.size == 20


def test_spatial_merge_needs_overlap_both_ways():
    objs = [CodebookObject("door", [0], np.arange(0, 100)), CodebookObject("window", [1], np.arange(40, 140)),
            CodebookObject("door", [2], np.arange(130, 1000)),  # 10/870 of itself: no edge
            CodebookObject("chair", [3], np.arange(2000, 2050))]
    out = spatial_merge(objs, 3000, tau_spatial=0.3)
    assert [o.masks for o in out] == [[0, 1], [2], [3]]
    assert out[0].gaussians.tolist() == list(range(0, 140))


def test_group_linkage_keeps_a_bridging_object_from_chaining_two_objects():
    # a cupboard and the oven in it share nothing; a false-positive mask's object lies across
    # both and overlaps each both ways above 0.3
    cupboard, oven = np.arange(0, 100), np.arange(100, 200)
    bridge = np.arange(60, 140)  # 40 of the cupboard, 40 of the oven: 0.5 of itself, 0.4 of each
    objs = [CodebookObject("cupboard", [0], cupboard), CodebookObject("oven", [1], oven),
            CodebookObject("microwave", [2], bridge)]
    single = spatial_merge(objs, 300, tau_spatial=0.3, linkage="single")
    assert [o.masks for o in single] == [[0, 1, 2]]
    group = spatial_merge(objs, 300, tau_spatial=0.3, linkage="group")
    # the bridge joins one of them (its strongest edge); the pooled pair then overlaps the other
    # by 40/180 of itself: below 0.3, so the other stays apart
    assert sorted(len(o.masks) for o in group) == [1, 2]
    assert sorted(o.gaussians.size for o in group) in ([100, 140], [100, 160])
    # a true duplicate still merges under group linkage
    dup = [CodebookObject("door", [0], np.arange(0, 100)), CodebookObject("window", [1], np.arange(10, 110))]
    assert [o.masks for o in spatial_merge(dup, 200, tau_spatial=0.3, linkage="group")] == [[0, 1]]
    with pytest.raises(ValueError, match="linkage"):
        spatial_merge(dup, 200, linkage="complete")


def test_a_label_confused_view_of_an_object_is_folded_into_it_and_a_neighbour_is_not():
    telephone = CodebookObject("telephone", list(range(0, 20)), np.arange(0, 100))
    headphones = CodebookObject("headphones", [20, 21, 22], np.arange(50, 110))   # 50 of 60 inside
    keyboard = CodebookObject("keyboard", [23, 24, 25], np.arange(60, 120))       # as much inside
    single = CodebookObject("mug", [26], np.arange(0, 10))                        # 3A's to drop
    objs = [telephone, headphones, keyboard, single]
    apart = [np.zeros(0, np.int64) for _ in range(27)]
    apart[23], apart[5] = np.array([5]), np.array([23])  # one view held the keyboard beside the telephone
    out = absorb_subsumed(objs, 200, apart, share=0.5, support=0.25)
    assert [(o.label, o.masks) for o in out] == [
        ("telephone", list(range(0, 23))), ("keyboard", [23, 24, 25]), ("mug", [26])]
    assert out[0].gaussians.tolist() == list(range(0, 110))
    # too well supported to be a confused view: 6 masks > 0.25 x 20
    strong = CodebookObject("headphones", list(range(20, 26)), np.arange(50, 110))
    assert len(absorb_subsumed([telephone, strong], 200, apart, share=0.5, support=0.25)) == 2
    # under half inside: stays
    outside = CodebookObject("headphones", [20, 21], np.arange(80, 200))
    assert len(absorb_subsumed([telephone, outside], 200, apart, share=0.5, support=0.25)) == 2


def test_label_voting_and_object_confidence():
    masks = [entry("a", 1, "door", [1], 0.5), entry("b", 1, "window", [1], 0.9), entry("c", 1, "door", [1], 0.5)]
    label, sums = vote_label([0, 1, 2], masks)
    assert label == "door" and sums == {"door": 1.0, "window": 0.9}
    assert object_confidence([0.9]) == 0.0
    assert object_confidence([0.6, 0.6, 0.9]) == pytest.approx(np.log(3) * 0.7)
    objs = [CodebookObject("door", [0, 1, 2], np.arange(3)), CodebookObject("door", [0], np.arange(3))]
    kept = filter_objects(objs, masks, tau_object=0.6)
    assert len(kept) == 1 and kept[0].confidence == pytest.approx(np.log(3) * 1.9 / 3)
    assert object_filter_rule("auto", 11) == "tau_object" and object_filter_rule("auto", 10) != "tau_object"
    assert object_filter_rule("on", 3) == "tau_object" and object_filter_rule("off", 30) != "tau_object"


def test_object_filter_rule_keeps_the_papers_threshold_and_drops_single_mask_objects_below_it():
    assert [object_filter_rule(m, 29) for m in ("auto", "paper", "on", "off")] == \
        ["tau_object", "tau_object", "tau_object", "none"]
    assert [object_filter_rule(m, 8) for m in ("auto", "paper", "on", "off")] == \
        ["single_mask", "none", "tau_object", "none"]
    with pytest.raises(ValueError, match="object_filter"):
        object_filter_rule("sometimes", 8)
    objs = [CodebookObject("door", [0, 1], np.arange(3)), CodebookObject("lamp", [2], np.arange(2))]
    assert [o.label for o in drop_single_mask_objects(objs)] == ["door"]


def test_outlier_removal_drops_floaters_and_keeps_the_object():
    rng = np.random.default_rng(0)
    blob = rng.random((1500, 3)) * [1.0, 1.0, 0.05]  # a flat panel
    floaters = rng.random((12, 3)) * 8 + [3, 3, 3]
    pts = np.vstack([blob, floaters])
    eps = elbow_epsilon(pts, 6)
    assert 0.0 < eps < 0.5
    keep = inlier_mask(pts, OutlierParams())
    assert keep[:1500].mean() > 0.95
    assert keep[1500:].mean() < 0.2
    clump = np.vstack([blob, rng.normal(0, 0.05, (40, 3)) + [4, 4, 4]])  # a far clump: its own cluster
    assert inlier_mask(clump, OutlierParams(min_cluster_fraction=0.0))[1500:].all()
    assert not inlier_mask(clump, OutlierParams(min_cluster_fraction=0.1))[1500:].any()
    sub = inlier_mask(pts, OutlierParams(max_points=800))  # subsampled fit, the rest by nearest
    assert sub[:1500].mean() > 0.9 and sub[1500:].mean() < 0.4
    assert inlier_mask(pts[:10], OutlierParams()).all()  # too few points: kept as they are


def test_block_culling_keeps_every_centre_of_the_region():
    from splatscan.codebook.projection import GaussianIndex
    from tests.codebook.scenes import look_camera

    rng = np.random.default_rng(1)
    pts = (rng.random((20000, 3)) * [8, 4, 12] - [4, 2, -0.5]).astype(np.float32)
    pts[:50] = [0, 0, -3]  # behind the camera
    idx = GaussianIndex(pts, points_per_block=64)
    for _k, c in enumerate([look_camera("a", (0, 0, 0), 0.0, 64), look_camera("b", (0.5, 0.2, 1.0), 25.0, 64)]):
        full = project_centres(pts, c)
        region = (10, 30, 20, 50)
        part = project_centres(idx, c, region=region)
        assert part.order.size < full.order.size
        for p in (full, part):
            assert np.all(np.diff(p.start) >= 0)
        def inside(p):
            return sorted(g for g, f in zip(p.gid.tolist(), p.flat.tolist(), strict=False)
                                          if 10 <= f // 64 < 30 and 20 <= f % 64 < 50)
        assert inside(part) == inside(full) and len(inside(full)) > 0
        whole = project_centres(idx, c)  # no region: the whole image
        assert sorted(whole.gid.tolist()) == sorted(full.gid.tolist())


def test_auto_object_filter_applies_tau_object_when_a_typical_mask_has_many_companions():
    from splatscan.codebook.object_filter import median_masks

    def obj(n):
        return CodebookObject("door", list(range(n)), np.arange(3))

    # 2 real objects of 50 masks and 10 fragments of 2: most masks sit in 50-mask objects
    objs = [obj(50), obj(50)] + [obj(2)] * 10 + [obj(1)] * 5
    assert median_masks(objs) == 50.0  # the plain median of the objects would be 2
    assert object_filter_rule("auto", 8, masks_per_object=50.0) == "tau_object"
    assert object_filter_rule("auto", 8, masks_per_object=26.0) == "single_mask"  # a short capture
    assert object_filter_rule("paper", 8, masks_per_object=500.0) == "none"  # the paper's rule exactly
    assert median_masks([obj(1)]) == 0.0


def test_min_mask_share_drops_the_few_mask_fragments_of_a_long_capture_and_spares_a_short_one():
    from splatscan.codebook.params import CodebookParams
    from splatscan.codebook.steps import finish_objects

    def scene(n_big):
        # two objects of n_big masks each and a fragment of 5, far apart (3B keeps each whole)
        entries, objs = [], []
        for k, n in enumerate((n_big, n_big, 5)):
            first = len(entries)
            entries += [entry(f"v{i}", k, "chair", range(k * 50, k * 50 + 50)) for i in range(n)]
            objs.append(CodebookObject("chair", list(range(first, len(entries))),
                                       np.arange(k * 50, k * 50 + 50, dtype=np.int64)))
        means = np.concatenate([np.random.default_rng(k).normal((x, 0, 0), 0.05, (50, 3))
                                for k, x in enumerate((0.0, 10.0, 20.0))]).astype(np.float32)
        return entries, objs, means

    params = CodebookParams(min_mask_share=0.1, object_filter="off")
    for n_big, kept, least in ((100, 2, 10), (20, 3, 2)):  # a long capture, then a short one
        entries, objs, means = scene(n_big)
        choices = {}
        out = finish_objects(objs, entries, means, 3, params, {}, choices)
        assert len(out) == kept and choices["object_filter"]["min_masks"] == least
    # off (the paper's 3A): the fragment stays
    entries, objs, means = scene(100)
    off = CodebookParams(object_filter="off", min_mask_share=0.0)
    assert len(finish_objects(objs, entries, means, 3, off, {}, {})) == 3
    assert CodebookParams.from_preset("paper").min_mask_share == 0.0


def test_withhold_bridged_keeps_a_mask_spanning_two_desks_from_carrying_one_into_the_other():
    desk_a, desk_b = list(range(0, 40)), list(range(40, 80))
    masks = [entry(v, k, "desk", g) for v in "ab" for k, g in ((1, desk_a), (2, desk_b))]
    masks.append(entry("c", 1, "desk", desk_a + desk_b[:20]))  # bleeds over half of the next desk
    paper = semantic_merge(masks, 100, tau_overlap=0.2)
    assert [o.gaussians.size for o in paper] == [60, 40]  # desk A now holds half of desk B
    # views a and b detected the two desks side by side (separate masks): two things
    apart = [np.array([1]), np.array([0]), np.array([3]), np.array([2]), np.zeros(0, np.int64)]
    ours = semantic_merge(masks, 100, tau_overlap=0.2, withhold_bridged=True, separate=apart)
    assert [o.masks for o in ours] == [[0, 2, 4], [1, 3]] and [o.gaussians.size for o in ours] == [40, 40]
    # never seen apart (two pieces of one thing, perhaps): the bridge is kept, for 2D to join them
    kept = semantic_merge(masks, 100, tau_overlap=0.2, withhold_bridged=True)
    assert [o.gaussians.size for o in kept] == [60, 40]
    # a mask that joins one object only keeps all of its Gaussians
    lone = semantic_merge([entry("a", 1, "desk", desk_a), entry("b", 1, "desk", desk_a + [90, 91])], 100,
                          tau_overlap=0.2, withhold_bridged=True)
    assert lone[0].gaussians.size == 42
