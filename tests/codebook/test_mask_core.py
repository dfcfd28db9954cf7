"""The part of a mask 2A trusts: spill behind depth edges and the boundary band left out."""

import numpy as np

from splatscan.codebook.build import CodebookParams
from splatscan.codebook.mask_core import mask_core
from splatscan.codebook.objects import CodebookObject, MaskEntry
from splatscan.codebook.rims import restore_rims


def _scene(h=60, w=80):
    depth = np.full((h, w), 5.0)  # a wall 5 m away
    depth[10:50, 20:50] = 2.0  # an object 2 m away
    return depth


def test_the_spill_onto_the_background_behind_is_left_out():
    depth = _scene()
    mask = np.zeros(depth.shape, bool)
    mask[10:50, 20:50] = True
    mask[10:50, 50:58] = True  # spilled 8 px onto the wall
    core, same = mask_core(mask, depth, erode=0)
    assert same is core
    assert core[10:50, 20:50].all()
    assert not core[:, 50:].any()


def test_a_large_piece_behind_is_kept_and_a_slanted_surface_is_not_cut():
    depth = _scene()
    mask = np.zeros(depth.shape, bool)
    mask[10:50, 20:50] = True
    mask[10:50, 50:80] = True  # as large as the object: not a spill
    assert (mask_core(mask, depth, erode=0)[0] == mask).all()
    ramp = np.tile(np.linspace(2.0, 6.0, 80), (60, 1))  # a wall seen at a grazing angle
    full = np.ones(ramp.shape, bool)
    assert (mask_core(full, ramp, erode=0)[0] == full).all()


def test_pieces_at_the_same_depth_on_both_sides_of_an_occluder_stay():
    depth = np.full((60, 80), 3.0)
    depth[:, 35:45] = 1.0  # a lamp in front of a door
    mask = np.ones(depth.shape, bool)
    mask[:, 35:45] = False
    mask[:, 70:] = False
    assert (mask_core(mask, depth, erode=0)[0] == mask).all()


def test_the_boundary_band_is_eroded_unless_the_object_is_thin():
    depth = np.full((100, 100), 2.0)
    mask = np.zeros(depth.shape, bool)
    mask[20:80, 20:80] = True
    whole, core = mask_core(mask, depth, jump=0, erode=0.02)  # 2 px at 100 px wide
    assert (whole == mask).all()
    assert core.sum() == 56 * 56 and core[22:78, 22:78].all()
    thin = np.zeros(depth.shape, bool)
    thin[50:53, 10:90] = True  # 3 px high: eroding 2 px would leave nothing
    whole, core = mask_core(thin, depth, jump=0, erode=0.02)
    assert core is whole and (core == thin).all()


def test_unknown_depth_and_an_empty_mask():
    depth = _scene()
    depth[30:35, :] = np.nan
    mask = np.zeros(depth.shape, bool)
    assert not any(m.any() for m in mask_core(mask, depth))
    mask[10:50, 20:50] = True
    core, same = mask_core(mask, depth, erode=0)
    assert same is core
    assert core[30:35, 20:50].all()  # no depth there: nothing to cut on


def test_the_paper_preset_selects_from_the_whole_mask():
    paper = CodebookParams.from_preset("paper")
    assert paper.core_jump == 0 and paper.core_erode == 0
    ours = CodebookParams()
    assert ours.core_jump > 0 and ours.core_erode > 0


def _entry(k, core, rim, score=1.0):
    return MaskEntry(f"v{k}", 1, "door", score, 1.0, np.array(core, np.int32), None, np.array(rim, np.int32))


def test_the_outline_the_masks_agree_on_comes_back_and_a_stray_band_does_not():
    masks = [_entry(0, [1, 2, 3], [4, 5]), _entry(1, [1, 2, 3], [4, 9]), _entry(2, [1, 2, 3, 4], [])]
    obj = CodebookObject("door", [0, 1, 2], np.array([1, 2, 3], np.int64))
    [out] = restore_rims([obj], masks, tau=0.5)
    assert out.gaussians.tolist() == [1, 2, 3, 4]  # 4 held by all three masks; 5 and 9 by one
    assert out.masks == [0, 1, 2]
    [low] = restore_rims([obj], masks, tau=0.3)
    assert low.gaussians.tolist() == [1, 2, 3, 4, 5, 9]


def test_an_object_without_bands_is_unchanged():
    masks = [MaskEntry("v", 1, "door", 1.0, 1.0, np.array([1, 2], np.int32))]
    obj = CodebookObject("door", [0], np.array([1, 2], np.int64))
    assert restore_rims([obj], masks, tau=0.3)[0] is obj


def test_a_floater_patch_wider_than_the_object_does_not_make_the_object_spill():
    """A translucent floater near the camera renders as a wide patch of near depth over most
    of a mask; only the object behind has Gaussian centres at its rendered depth."""
    depth = np.full((60, 80), 3.0)  # the object, 3 m away, fills the mask's box
    depth[10:50, 10:55] = 0.8  # a floater's patch over three quarters of the mask
    mask = np.zeros(depth.shape, bool)
    mask[10:50, 10:70] = True
    support = np.zeros(depth.shape, np.int32)
    support[:, 55:] = 1  # the object's Gaussians, one per pixel at 3 m
    support[30, 32] = 1  # the floater's own centre
    by_area, _ = mask_core(mask, depth, erode=0)
    assert not by_area[10:50, 55:70].any()  # taken by area, the object is the floater's "spill"
    whole, _ = mask_core(mask, depth, erode=0, support=support)
    assert whole[10:50, 55:70].all()  # by support the object is the main piece; the patch in front stays


def test_pieces_dense_in_gaussians_are_chosen_by_area_as_without_support():
    """At 768 px a near object has one Gaussian centre per tens of pixels and the wall behind
    one per few: both are surfaces, so the wider (the object) is the main piece and the wall's
    strip is spill, as it is without support."""
    depth = _scene()  # object at 2 m, wall at 5 m
    mask = np.zeros(depth.shape, bool)
    mask[10:50, 20:58] = True  # the object and an 8 px strip of wall
    support = np.zeros(depth.shape, np.int32)
    support[10:50:4, 20:50:4] = 1  # 1 centre per 16 px on the object (2 m)
    support[10:50, 50:58:2] = 1  # 1 per 2 px on the wall (5 m): 8x the centres per pixel
    whole, _ = mask_core(mask, depth, erode=0, support=support)
    assert whole[10:50, 20:50].all() and not whole[:, 50:].any()
