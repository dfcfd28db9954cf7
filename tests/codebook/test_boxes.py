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
