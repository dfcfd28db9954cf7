import numpy as np
import pycolmap
import pytest
from scipy.spatial.transform import Rotation

from splatscan.errors import FormatError
from splatscan.scene import Camera, read_colmap_model, write_colmap_model


def random_cameras(n=5, seed=0):
    rng = np.random.default_rng(seed)
    cams = []
    for i in range(n):
        R = Rotation.random(random_state=seed + i).as_matrix()
        cams.append(Camera(f"pano_camera{i % 2}/f{i:04d}", 64, 48, 55.0 + i, 56.0, 31.5, 24.5, R,
                           rng.normal(size=3)))
    return cams


@pytest.mark.parametrize("binary", [True, False])
def test_colmap_round_trip(tmp_path, binary):
    cams = random_cameras()
    write_colmap_model(cams, tmp_path / "m", points=np.ones((4, 3)), binary=binary)
    back = {c.name: c for c in read_colmap_model(tmp_path / "m")}
    assert set(back) == {c.name for c in cams}  # names with "/" kept
    for c in cams:
        b = back[c.name]
        np.testing.assert_allclose(b.R, c.R, atol=1e-9)
        np.testing.assert_allclose(b.t, c.t, atol=1e-9)
        assert (b.fx, b.fy, b.cx, b.cy, b.width, b.height) == (c.fx, c.fy, c.cx, c.cy, c.width, c.height)
    rec = pycolmap.Reconstruction(str(tmp_path / "m"))
    assert rec.num_images() == len(cams) and rec.num_points3D() == 4


def test_projection_conventions():
    cam = Camera("v", 100, 80, 50.0, 50.0, 50.0, 40.0, np.eye(3), np.zeros(3))
    uv, z = cam.project(np.array([[0.0, 0.0, 2.0], [1.0, 0.0, 1.0], [0.0, 0.0, -1.0]]))
    np.testing.assert_allclose(uv[0], [50.0, 40.0])
    np.testing.assert_allclose(uv[1], [100.0, 40.0])
    assert np.isnan(uv[2]).all() and z[2] == -1
    origin, dirs = cam.pixel_rays()
    # the ray through pixel (0, 0)'s centre lands at (0.5, 0.5)
    uv0, _ = cam.project((origin + dirs[0, 0] * 3)[None])
    np.testing.assert_allclose(uv0[0], [0.5, 0.5], atol=1e-9)


def test_pose_helpers():
    cam = random_cameras(1)[0]
    np.testing.assert_allclose(cam.to_camera(cam.center[None])[0], 0, atol=1e-9)
    np.testing.assert_allclose(cam.world_to_camera[:3, :3], cam.R)


def test_missing_images_file(tmp_path):
    write_colmap_model(random_cameras(), tmp_path / "m")
    (tmp_path / "m" / "images.bin").unlink()
    with pytest.raises(FormatError, match="incomplete COLMAP model"):
        read_colmap_model(tmp_path / "m")


def test_refuses_distorted_camera(tmp_path):
    rec = pycolmap.Reconstruction()
    cam = pycolmap.Camera(model="OPENCV", width=10, height=10, params=[5, 5, 5, 5, 0.1, 0, 0, 0], camera_id=1)
    rec.add_camera_with_trivial_rig(cam)
    img = pycolmap.Image(name="a.png", camera_id=1, image_id=1)
    rec.add_image_with_trivial_frame(img, pycolmap.Rigid3d())
    (tmp_path / "m").mkdir()
    rec.write_binary(str(tmp_path / "m"))
    with pytest.raises(FormatError, match="OPENCV.*PINHOLE"):
        read_colmap_model(tmp_path / "m")
