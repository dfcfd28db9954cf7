"""3D objects -> 2D boxes, occlusion-aware (splatscan.codebook.boxes)."""

import numpy as np

from splatscan.codebook.boxes import BoxParams, boxes_from_depth, boxes_from_index
from tests.codebook.scenes import Box, look_camera, make_scene, raycast


def test_depth_boxes_enclose_only_the_visible_part():
    boxes = [Box((-3, -2, 6.0), (3, 2, 6.1), None, 800.0),  # wall
             Box((-1.0, -1.0, 5.9), (1.0, 1.0, 6.0), "door", 4000.0),  # door
             Box((0.0, -0.5, 3.0), (1.5, 0.5, 3.2), "chair", 4000.0)]  # covers the door's right half
    scene = make_scene(boxes)
    cam = look_camera("v", (0, 0, 0), size=64, f=40.0)
    depth, ids = raycast(scene, cam)
    objs = [np.flatnonzero(scene.owner == 1), np.flatnonzero(scene.owner == 2)]
    got = boxes_from_depth(cam, depth, objs, scene.means, BoxParams(visibility_tol=0.05))
    for k, box in ((0, 1), (1, 2)):
        ys, xs = np.nonzero(ids == box)
        gt = [xs.min(), ys.min(), xs.max() - xs.min() + 1, ys.max() - ys.min() + 1]
        assert np.allclose(got[k], gt, atol=1.5), (k, got[k], gt)
    # without the occlusion test the door box would reach under the chair
    full = boxes_from_depth(cam, np.full_like(depth, 100.0), objs, scene.means)
    assert full[0][2] > got[0][2] + 3


def test_index_boxes_from_median_index_map():
    idx = np.full((10, 12), -1, np.int32)
    idx[2:5, 3:7] = 0  # Gaussian 0 (objects 0 and 1) covers x 3..6, y 2..4
    idx[7, 10] = 2  # Gaussian 2 (object 1)
    idx[0, 0] = 1  # Gaussian 1: no object
    got = boxes_from_index(idx, [np.array([0]), np.array([0, 2]), np.array([5])], 6)
    assert got[0] == [3.0, 2.0, 4.0, 3.0]
    assert got[1] == [3.0, 2.0, 8.0, 6.0]
    assert 2 not in got
    assert boxes_from_index(idx, [np.array([2])], 6, BoxParams(min_pixels=2)) == {}


def test_a_few_large_gaussians_box_their_footprint_not_their_centres():
    """A trained splat covers a 20 cm sign 3 m away with four round Gaussians of sigma 4 cm
    whose centres span 10 cm: the centre box is half the sign; with each one's half-opaque
    ellipse it is the sign. A needle seen end-on reaches no farther than its thin axes."""
    from splatscan.codebook.boxes import Footprints, opaque_scale, projected_reach
    from splatscan.scene import Camera

    cam = Camera("v", 100, 100, 100.0, 100.0, 50.0, 50.0, np.eye(3), np.zeros(3))
    means = np.array([[-0.05, -0.05, 3.0], [0.05, -0.05, 3.0], [-0.05, 0.05, 3.0], [0.05, 0.05, 3.0],
                      [0.5, 0.5, 3.0]])  # the last: not the sign's
    depth = np.full((100, 100), 3.0)
    k = opaque_scale(np.full(5, 0.95))
    assert np.allclose(k, np.sqrt(2 * np.log(1.9)))  # 1.13 sigma
    assert opaque_scale(np.array([0.4]))[0] == 0.0  # never half opaque alone
    round_cov = np.tile([0.04 ** 2, 0, 0, 0.04 ** 2, 0, 0.04 ** 2], (5, 1))
    sign = [np.arange(4)]
    centres = boxes_from_depth(cam, depth, sign, means)[0]
    footprint = boxes_from_depth(cam, depth, sign, means, footprints=Footprints(np.arange(5), round_cov, k))[0]
    assert centres[2] == 4.0  # pixels 48..51: 10 cm at 3 m is 3.3 px
    # 1.13 x 4 cm at 3 m: 1.5 px each side -> 1 whole pixel more each side
    assert footprint == [centres[0] - 1, centres[1] - 1, centres[2] + 2, centres[3] + 2]
    needle = np.array([[0.01 ** 2, 0, 0, 0.01 ** 2, 0, 0.5 ** 2]])  # 50 cm along the view axis
    rx, ry = projected_reach(cam, np.array([[0.0, 0.0, 3.0]]), needle, np.array([1.0]))
    assert rx[0] < 1 and ry[0] < 1  # 1 cm at 3 m (a third of a pixel) and the renderer's low-pass: no pixel more
    lying = np.array([[0.5 ** 2, 0, 0, 0.01 ** 2, 0, 0.01 ** 2]])  # the same needle across the view
    rx, ry = projected_reach(cam, np.array([[0.0, 0.0, 3.0]]), lying, np.array([1.0]))
    assert 16 < rx[0] < 17 and ry[0] < 1  # 50 cm at 3 m: 16.7 px
    far = Footprints(np.arange(5), np.tile([1.0, 0, 0, 1.0, 0, 1.0], (5, 1)), k)
    edge = boxes_from_depth(cam, depth, [np.array([0])], means - [0.45, 0, 0], footprints=far)[0]
    assert edge[0] == 0.0  # clipped to the image


def test_box_extent_is_checked():
    import pytest

    from splatscan.codebook.params import CodebookParams
    from splatscan.errors import InputError

    with pytest.raises(InputError, match="box_extent"):
        CodebookParams(box_extent="halo")


def test_the_reach_alpha_sets_how_far_a_gaussian_alone_reaches():
    import pytest

    from splatscan.codebook.boxes import opaque_scale
    from splatscan.codebook.params import CodebookParams
    from splatscan.errors import InputError

    o = np.array([0.2, 0.4, 0.9])
    half, quarter = opaque_scale(o), opaque_scale(o, 0.25)
    np.testing.assert_allclose(half, [0.0, 0.0, np.sqrt(2 * np.log(1.8))], rtol=1e-6)
    np.testing.assert_allclose(quarter, [0.0, np.sqrt(2 * np.log(1.6)), np.sqrt(2 * np.log(3.6))], rtol=1e-6)
    with pytest.raises(InputError, match="box_reach_alpha"):
        CodebookParams(box_reach_alpha=1.0)
