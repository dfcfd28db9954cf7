"""View geometry: a 3D point lands, in every virtual view, where the panorama puts it."""

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from splatscan.capture.ingest import PanoramaSplitter
from splatscan.capture.rig import Rig, dirs_from_equirect, equirect_from_dirs, panorama_rotations
from splatscan.errors import FormatError, InputError
from splatscan.scene import Camera


def test_default_rig_is_colmaps_eight_views():
    rig = Rig.default(8, 64)
    assert [(v.yaw_deg, v.pitch_deg) for v in rig.views] == [
        (0, -35), (90, -35), (180, -35), (270, -35), (45, 35), (135, 35), (225, 35), (315, 35)]
    for v in rig.views:
        R = v.cam_from_pano
        assert np.allclose(R @ R.T, np.eye(3), atol=1e-12) and np.isclose(np.linalg.det(R), 1)
    # the optical axis of a view points at its yaw/pitch in the panorama
    axis = np.array([0, 0, 1.0]) @ rig.views[5].cam_from_pano
    yaw, pitch = np.degrees(np.arctan2(axis[0], axis[2])), np.degrees(-np.arctan2(axis[1], np.hypot(axis[0], axis[2])))
    assert np.isclose(yaw, 135) and np.isclose(pitch, 35)
    assert panorama_rotations()[0].index == 0
    with pytest.raises(InputError, match="4, 8 or 12"):
        Rig.default(5)


def test_equirect_mapping_roundtrip():
    rng = np.random.default_rng(0)
    d = rng.normal(size=(100, 3))
    d /= np.linalg.norm(d, axis=1, keepdims=True)
    uv = equirect_from_dirs(d, 400, 200)
    assert np.allclose(dirs_from_equirect(uv, 400, 200), d, atol=1e-12)
    # forward is the image centre, up is the top row
    assert np.allclose(equirect_from_dirs(np.array([0, 0, 1.0]), 400, 200), [200, 100])
    assert np.isclose(equirect_from_dirs(np.array([0, -1.0, 0]), 400, 200)[1], 0)


def test_rig_json_roundtrip_and_refusal():
    rig = Rig.default(8, 96, 90.0)
    back = Rig.from_json(rig.to_json())
    assert back.size == 96 and len(back.views) == 8
    assert all(np.allclose(a.cam_from_pano, b.cam_from_pano) for a, b in zip(rig.views, back.views, strict=False))
    assert rig.to_json()["fx"] == pytest.approx(48.0)
    with pytest.raises(FormatError, match="rig"):
        Rig.from_json({"width": 96, "views": [{"index": 0}]})


def _blob_panorama(uv, w, h, sigma=1.2):
    """A panorama [h, w] with a Gaussian blob at continuous pixel coords uv (wrapping in u)."""
    jj, ii = np.meshgrid(np.arange(h) + 0.5, np.arange(w) + 0.5, indexing="ij")
    du = (ii - uv[0] + w / 2) % w - w / 2
    return np.exp(-(du ** 2 + (jj - uv[1]) ** 2) / (2 * sigma ** 2)).astype(np.float32)


def test_known_world_point_lands_where_the_panorama_says_in_every_view():
    pano_w, pano_h, size = 1024, 512, 96
    rig = Rig.default(8, size)
    splitter = PanoramaSplitter(rig)
    position = np.array([0.3, -0.2, 1.0])
    pano_from_world = Rotation.from_euler("xyz", [10, 25, -5], degrees=True).as_matrix()
    rng = np.random.default_rng(3)
    f, cx, cy = rig.intrinsics
    hits = np.zeros(len(rig.views), int)
    for _ in range(12):
        point = position + rng.normal(size=3) * 2.0
        d_pano = pano_from_world @ (point - position)
        pano = _blob_panorama(equirect_from_dirs(d_pano, pano_w, pano_h), pano_w, pano_h)
        for view, img in zip(rig.views, splitter.split(pano), strict=False):
            R = view.cam_from_pano @ pano_from_world  # the view's world-to-camera rotation
            cam = Camera("v", size, size, f, f, cx, cy, R, -R @ position)
            (u, v), z = cam.project(point[None])[0][0], cam.project(point[None])[1][0]
            inside = z > 0 and 3 <= u < size - 3 and 3 <= v < size - 3
            if not inside:
                far = z <= 0 or not (-4 <= u < size + 4 and -4 <= v < size + 4)
                assert not far or img.max() < 0.05  # a point the view cannot see leaves no blob
                continue
            j, i = np.unravel_index(np.argmax(img), img.shape)
            # centroid of the blob around the peak, against the projection (pixel centres at +0.5)
            win = img[max(j - 3, 0):j + 4, max(i - 3, 0):i + 4]
            jj, ii = np.mgrid[max(j - 3, 0):j + 4, max(i - 3, 0):i + 4]
            cu, cv = (win * (ii + 0.5)).sum() / win.sum(), (win * (jj + 0.5)).sum() / win.sum()
            assert abs(cu - u) < 0.6 and abs(cv - v) < 0.6, (view.index, (cu, cv), (u, v))
            hits[view.index] += 1
    assert (hits > 0).sum() >= 6  # the random points covered most views
