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
    """A trained splat covers a 20 cm sign 3 m away with four Gaussians of sigma 4 cm whose centres
    span 10 cm: the centre box is half the sign; with each one's half-opaque reach it is the sign."""
    from splatscan.codebook.boxes import half_opaque_radius
    from splatscan.scene import Camera

    cam = Camera("v", 100, 100, 100.0, 100.0, 50.0, 50.0, np.eye(3), np.zeros(3))
    means = np.array([[-0.05, -0.05, 3.0], [0.05, -0.05, 3.0], [-0.05, 0.05, 3.0], [0.05, 0.05, 3.0],
                      [0.5, 0.5, 3.0]])  # the last: not the sign's
    depth = np.full((100, 100), 3.0)
    radius = half_opaque_radius(np.full(5, 0.04), np.full(5, 0.95))
    assert np.allclose(radius, 0.04 * np.sqrt(2 * np.log(1.9)))  # 4.5 cm
    assert half_opaque_radius(np.array([0.04]), np.array([0.4]))[0] == 0.0  # never half opaque alone
    sign = [np.arange(4)]
    centres = boxes_from_depth(cam, depth, sign, means)[0]
    footprint = boxes_from_depth(cam, depth, sign, means, radius=radius)[0]
    assert centres[2] == 4.0  # pixels 48..51: 10 cm at 3 m is 3.3 px
    # 4.5 cm at 3 m: 1.5 px each side -> 1 whole pixel more each side
    assert footprint == [centres[0] - 1, centres[1] - 1, centres[2] + 2, centres[3] + 2]
    edge = boxes_from_depth(cam, depth, [np.array([0])], means - [0.45, 0, 0], radius=np.full(5, 1.0))[0]
    assert edge[0] == 0.0  # clipped to the image


def test_box_extent_is_checked():
    import pytest

    from splatscan.codebook.params import CodebookParams
    from splatscan.errors import InputError

    with pytest.raises(InputError, match="box_extent"):
        CodebookParams(box_extent="halo")
