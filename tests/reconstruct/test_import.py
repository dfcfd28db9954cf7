"""`splatscan import`: a COLMAP model + PLY made elsewhere, validated."""

import shutil

import numpy as np
import pycolmap
import pytest

from splatscan.errors import FormatError, InputError
from splatscan.reconstruct.importer import import_reconstruction
from splatscan.scene import GaussianScene, ScanDir, write_ply


def _ply_at(points, path, shift=0.0):
    n = len(points)
    write_ply(GaussianScene(points + shift, np.tile([1.0, 0, 0, 0], (n, 1)), np.full((n, 3), -3.0), np.zeros(n),
                            np.zeros((n, 4, 3))), path)
    return path


def test_import_roundtrip_and_refusals(room_sfm, tmp_path):
    scan, _, _ = room_sfm
    rec = pycolmap.Reconstruction(str(scan.path_sparse))
    pts = np.array([p.xyz for p in rec.points3D.values()])
    ply = _ply_at(pts, tmp_path / "g.ply")
    s = import_reconstruction(scan.path_sparse, ply, tmp_path / "imp", name="imp", classes=["door"],
                              images=scan.images_dir)
    assert s["views"] == len(scan.cameras) and s["gaussians"] == len(pts) and s["sh_degree"] == 1
    imported = ScanDir(tmp_path / "imp")
    assert imported.view_names == scan.view_names
    assert imported.image_path(imported.view_names[0]).is_file()
    # a PLY in a normalised frame is refused
    spread = np.linalg.norm(pts - np.median(pts, 0), axis=1).max()
    with pytest.raises(FormatError, match="world frame"):
        import_reconstruction(scan.path_sparse, _ply_at(pts, tmp_path / "far.ply", 10 * spread), tmp_path / "x1",
                              name="x", classes=["door"])
    # missing images, bad PLY, no model
    few = tmp_path / "few"
    few.mkdir()
    shutil.copy(scan.image_path(scan.view_names[0]), few)
    with pytest.raises(InputError, match="missing"):
        import_reconstruction(scan.path_sparse, ply, tmp_path / "x2", name="x", classes=["door"], images=few)
    (tmp_path / "bad.ply").write_bytes(b"ply\nformat ascii 1.0\nend_header\n")
    with pytest.raises(FormatError):
        import_reconstruction(scan.path_sparse, tmp_path / "bad.ply", tmp_path / "x3", name="x", classes=["door"])
    with pytest.raises(FormatError, match="no COLMAP model"):
        import_reconstruction(tmp_path, ply, tmp_path / "x4", name="x", classes=["door"])
    assert not any((tmp_path / f"x{i}").exists() for i in range(1, 5))
